//! `rotormix diagnose` end to end: a simulated flight with rotor drag the model leaves out, written
//! as CSV + TOML, diagnosed by the binary; the JSON against the spec, the corrected model, the
//! plots and HTML, exit codes and messages for bad inputs, the ULog path, and inputs untouched.
use nalgebra::Vector3;
use rotormix_tool::model::VehicleModel;
use rotormix_tool::physics::effects::Effect;
use rotormix_tool::report::{Report, Verdict, CHANNELS};
use rotormix_tool::sim::{fly, FlightConfig, Reference, Trajectory};
use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::sync::OnceLock;

fn temp_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("rotormix-cli-diagnose-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// The reference quadrotor with rotor drag in the truth.
fn truth() -> VehicleModel {
    let mut m = VehicleModel::paper_reference();
    m.effects = vec![Effect::RotorDrag { dx: 0.4, dy: 0.4, dz: 0.0 }];
    m
}

/// A 45 s flight at 250 Hz: hover, fast dashes along x and y and diagonally, yaw turns between.
fn flight() -> Trajectory {
    let mut tr = Trajectory::hover(Vector3::new(0.0, 0.0, 1.5), 0.0, 3.0);
    let legs = [
        (Vector3::new(5.0, 0.0, 0.0), 0.0),
        (Vector3::new(-5.0, 0.0, 0.0), 0.6),
        (Vector3::new(0.0, 4.0, 0.5), 1.2),
        (Vector3::new(0.0, -4.0, -0.5), 0.3),
        (Vector3::new(3.5, 3.5, 0.0), -0.5),
        (Vector3::new(-3.5, -3.5, 0.0), 0.0),
    ];
    for (v, yaw) in legs {
        tr = tr.dash(v, 1.5, 2.0).hold(1.0);
        let p = tr.sample(tr.duration()).position;
        tr = tr.move_to(p, yaw, 1.5).hold(0.5);
    }
    tr.hold(2.0)
}

/// The simulated case, written once: (dir, recording.csv, nominal.toml).
fn case() -> &'static (PathBuf, PathBuf, PathBuf) {
    static CASE: OnceLock<(PathBuf, PathBuf, PathBuf)> = OnceLock::new();
    CASE.get_or_init(|| {
        let dir = temp_dir("case");
        let mut cfg = FlightConfig::new(truth());
        cfg.record_every = 4;
        cfg.seed = 7;
        let f = fly(&cfg, &flight()).unwrap();
        assert!(f.crash.is_none(), "the test flight crashed");
        let rec = dir.join("recording.csv");
        let model = dir.join("nominal.toml");
        rotormix_tool::recording::csv::write(&rec, &f.recording).unwrap();
        rotormix_tool::model::file::write(&model, &truth().nominal()).unwrap();
        (dir, rec, model)
    })
}

fn rotormix(args: &[&dyn AsRef<std::ffi::OsStr>]) -> Output {
    let mut c = Command::new(env!("CARGO_BIN_EXE_rotormix"));
    c.arg("diagnose").env("CI", "1");
    for a in args {
        c.arg(a);
    }
    c.output().unwrap()
}

fn text(o: &Output) -> (String, String) {
    (String::from_utf8_lossy(&o.stdout).into_owned(), String::from_utf8_lossy(&o.stderr).into_owned())
}

fn temp_leftovers(dir: &Path) -> Vec<String> {
    std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.contains(".tmp-"))
        .collect()
}

#[test]
fn diagnoses_a_simulated_flight_end_to_end() {
    let (dir, rec, model) = case();
    let (rec_bytes, model_bytes) = (std::fs::read(rec).unwrap(), std::fs::read(model).unwrap());
    let out = dir.join("out");
    let json = dir.join("report.json");
    let fixed = dir.join("fixed.toml");
    let o = rotormix(&[rec, &"--model", model, &"--json", &json, &"--write-model", &fixed, &"--out", &out]);
    let (stdout, stderr) = text(&o);
    println!("{stdout}");
    eprintln!("{stderr}");
    assert!(o.status.success(), "exit {:?}: {stderr}", o.status);
    for needle in ["verdict: MISMATCH", "rms before", "rms after", "rotor_drag", "dx = ", "±", "re-simulation"] {
        assert!(stdout.contains(needle), "terminal report lacks {needle:?}");
    }
    // The screening table: best first, so the concealed rotor_drag heads it as significant, and
    // the hypotheses that were not kept say why.
    let table: Vec<&str> = stdout
        .lines()
        .skip_while(|l| !l.starts_with("hypotheses screened"))
        .skip(1)
        .take_while(|l| l.starts_with("  "))
        .collect();
    assert!(
        table.first().is_some_and(|l| l.trim_start().starts_with("rotor_drag") && l.ends_with("significant")),
        "{table:?}"
    );
    assert!(table.iter().any(|l| l.contains("rejected: ") || l.ends_with("below the threshold")), "{table:?}");

    // The JSON report: spec names, validates, finds the rotor drag.
    let r = Report::read(&json).unwrap();
    r.validate().unwrap();
    assert_eq!(r.format, "rotormix-diagnosis/1");
    assert_eq!((r.recording.as_str(), r.model.as_str()), ("recording.csv", "nominal.toml"));
    assert_eq!(r.verdict, Verdict::Mismatch);
    assert_eq!(r.channels.keys().map(String::as_str).collect::<Vec<_>>(), {
        let mut c = CHANNELS.to_vec();
        c.sort();
        c
    });
    let drag = r.findings.iter().find(|f| f.effect == "rotor_drag").expect("rotor_drag found");
    let keys: Vec<&str> = drag.parameters.keys().map(String::as_str).collect();
    assert_eq!(keys, ["dx", "dy", "dz"]);
    assert_eq!(drag.uncertainty.keys().collect::<Vec<_>>(), drag.parameters.keys().collect::<Vec<_>>());
    let raw: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    let top: Vec<&str> = raw.as_object().unwrap().keys().map(String::as_str).collect();
    for k in ["format", "recording", "model", "verdict", "channels", "findings", "unexplained", "confounded"] {
        assert!(top.contains(&k), "JSON lacks {k}");
    }
    for k in ["effect", "parameters", "uncertainty", "channels", "windows", "explains", "summary"] {
        assert!(raw["findings"][0].get(k).is_some(), "finding lacks {k}");
    }
    let acc_x = &r.channels["acc_x"];
    assert!(acc_x.rms_after < 0.7 * acc_x.rms_before, "acc_x not improved: {acc_x:?}");

    // The corrected model carries the finding and reads back.
    let m = rotormix_tool::model::file::read(&fixed).unwrap();
    assert!(m.effects.iter().any(|e| e.id() == "rotor_drag"));
    assert_eq!(std::fs::read(&fixed).unwrap(), std::fs::read(out.join("corrected.toml")).unwrap());
    Report::read(&out.join("report.json")).unwrap().validate().unwrap();

    // Plots and one self-contained HTML page.
    for f in ["residuals.svg", "resimulation.svg", "report.html"] {
        assert!(out.join(f).exists(), "{f} not written");
    }
    assert!(std::fs::read_dir(&out).unwrap().any(|e| e.unwrap().file_name().to_string_lossy().contains("rotor_drag")));
    let html = std::fs::read_to_string(out.join("report.html")).unwrap();
    assert!(html.contains("<svg") && html.contains("rotor_drag") && html.contains("[effects.rotor_drag]"));
    assert!(html.contains("id=\"screening\"") && html.contains("<td>significant</td>"), "no screening table");
    for external in ["src=\"http", "href=\"http", "<script", "<link", "@import", "url(http"] {
        assert!(!html.contains(external), "report.html is not self-contained: {external}");
    }

    // Atomic writes leave no temporary files; the inputs are untouched.
    assert!(temp_leftovers(dir).is_empty() && temp_leftovers(&out).is_empty());
    assert_eq!(std::fs::read(rec).unwrap(), rec_bytes);
    assert_eq!(std::fs::read(model).unwrap(), model_bytes);
}

#[test]
fn bad_inputs_fail_with_clear_messages() {
    let (dir, rec, model) = case();
    let fail = |o: Output, needles: &[&str]| {
        let (stdout, stderr) = text(&o);
        assert!(!o.status.success(), "should fail: {stdout}");
        for n in needles {
            assert!(stderr.contains(n), "message lacks {n:?}: {stderr}");
        }
    };
    // A CSV recording needs --model.
    fail(rotormix(&[rec]), &["recording.csv", "--model"]);
    // A file that does not exist.
    fail(rotormix(&[&dir.join("nope.csv"), &"--model", model]), &["nope.csv", "cannot read"]);
    fail(rotormix(&[rec, &"--model", &dir.join("nope.toml")]), &["nope.toml"]);
    // A non-numeric cell: file, line and column.
    let text = std::fs::read_to_string(rec).unwrap();
    let mut lines: Vec<String> = text.lines().map(String::from).collect();
    let header = lines.iter().position(|l| !l.starts_with('#')).unwrap();
    let row = header + 11;
    let mut cells: Vec<String> = lines[row].split(',').map(String::from).collect();
    cells[2] = "abc".into();
    lines[row] = cells.join(",");
    let bad = dir.join("bad.csv");
    std::fs::write(&bad, lines.join("\n") + "\n").unwrap();
    // Line and column (the field number, 1-based) of the bad cell.
    fail(rotormix(&[&bad, &"--model", model]), &[&format!("bad.csv:{}:3", row + 1), "not a number"]);
    // Too short to say anything.
    let short = dir.join("short.csv");
    std::fs::write(&short, lines[..header + 300].join("\n") + "\n").unwrap();
    fail(rotormix(&[&short, &"--model", model]), &["short.csv"]);
    // Outputs may not overwrite the inputs.
    let before = std::fs::read(model).unwrap();
    fail(rotormix(&[rec, &"--model", model, &"--write-model", model]), &["refusing to write over the input"]);
    assert_eq!(std::fs::read(model).unwrap(), before);
}

#[test]
fn a_px4_ulog_runs_against_its_nominal_model_and_says_what_it_assumed() {
    // A real (SITL) flight: take-off, flight, landing. The diagnosis keeps the airborne rows, runs
    // against the nominal model from the log's parameters and says what it assumed.
    let log = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/ulog/sample_px4_events.ulg");
    let dir = temp_dir("ulog");
    let json = dir.join("report.json");
    let before = std::fs::read(&log).unwrap();
    let o = rotormix(&[&log, &"--json", &json]);
    let (stdout, stderr) = text(&o);
    println!("{stdout}");
    assert!(o.status.success(), "exit {:?}: {stderr}", o.status);
    assert!(stdout.contains("nominal model from the log's parameters; assumed:"), "no assumptions: {stdout}");
    assert!(stdout.contains("mass 1 kg"), "the assumed mass is not printed: {stdout}");
    assert!(stdout.contains("resampled on a uniform 250 Hz clock"), "the resampling is not said: {stdout}");
    assert!(stdout.contains("airborne rows only"), "the ground cut is not said: {stdout}");
    assert!(stdout.contains("verdict: "));
    let r = Report::read(&json).unwrap();
    r.validate().unwrap();
    assert_eq!(r.recording, "sample_px4_events.ulg");
    assert!(r.model.contains("sample_px4_events.ulg"));
    assert_eq!(std::fs::read(&log).unwrap(), before);

    // A log armed on the ground (0.5 s with the land detector clear) is refused, and the output
    // says how much of it was airborne.
    let ground = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/ulog/sample_log_small.ulg");
    let o = rotormix(&[&ground]);
    let (stdout, stderr) = text(&o);
    assert!(!o.status.success(), "a ground log was diagnosed: {stdout}");
    assert!(stdout.contains("kept 0.5 of 6.2 s"), "the airborne share is not said: {stdout}");
    assert!(stderr.contains("too short"), "unclear refusal: {stderr}");
}
