//! `rotormix conceal` on the command line: writes the three files, never prints the concealed
//! effect, refuses to overwrite a case without --force, and refuses bad arguments clearly.
use std::path::PathBuf;
use std::process::Command;

fn rotormix(args: &[&str]) -> (bool, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_rotormix")).args(args).output().unwrap();
    (
        out.status.success(),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

fn temp_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("rotormix-conceal-cli-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

#[test]
fn conceal_writes_the_three_files_and_keeps_the_answer_sealed() {
    let dir = temp_dir("write");
    let d = dir.to_str().unwrap();
    let (ok, out, err) =
        rotormix(&["conceal", "--out", d, "--effect", "com_offset", "--seed", "5", "--noise", "vibrating"]);
    assert!(ok, "{err}");
    for f in ["recording.csv", "nominal.toml", "answer.json"] {
        assert!(dir.join(f).is_file(), "{f} missing");
        assert!(out.contains(f), "{out}");
    }
    assert!(!out.contains("com_offset"), "stdout gives the effect away: {out}");
    let answer = rotormix_tool::conceal::read_answer(&dir.join("answer.json")).unwrap();
    assert_eq!(answer.kinds(), vec![rotormix_tool::physics::effects::EffectKind::ComOffset]);
    assert_eq!(answer.seed, 5);
    assert_eq!(answer.noise, rotormix_tool::conceal::Noise::Vibrating);
    // A second run into the same directory is refused, with --force it replaces the case.
    let (ok, _, err) = rotormix(&["conceal", "--out", d, "--effect", "none", "--seed", "6"]);
    assert!(!ok && err.contains("--force") && err.contains("answer.json"), "{err}");
    let (ok, _, err) = rotormix(&["conceal", "--out", d, "--effect", "none", "--seed", "6", "--force"]);
    assert!(ok, "{err}");
    assert!(rotormix_tool::conceal::read_answer(&dir.join("answer.json")).unwrap().is_null());
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn conceal_refuses_bad_arguments() {
    let dir = temp_dir("bad");
    let d = dir.to_str().unwrap();
    let (ok, _, err) = rotormix(&["conceal", "--out", d, "--effect", "wind"]);
    assert!(!ok);
    assert!(
        err.contains("unknown effect `wind`") && err.contains("rotor_drag") && err.contains("rotor_inertia"),
        "{err}"
    );
    let (ok, _, err) = rotormix(&["conceal", "--out", d, "--effect", "mass,mass"]);
    assert!(!ok && err.contains("more than once"), "{err}");
    let (ok, _, err) = rotormix(&["conceal", "--out", d, "--effect", "none", "--effect", "mass"]);
    assert!(!ok && err.contains("none"), "{err}");
    let (ok, _, err) = rotormix(&["conceal", "--out", d, "--noise", "loud"]);
    assert!(!ok && err.contains("clean, vibrating"), "{err}");
    let (ok, _, err) = rotormix(&["conceal", "--out", d, "--seed", "x3"]);
    assert!(!ok && err.contains("--seed"), "{err}");
    let (ok, _, err) = rotormix(&["conceal", "--effect", "mass"]);
    assert!(!ok && err.contains("--out"), "{err}");
    assert!(!dir.exists(), "a refused run must not create the directory");
}
