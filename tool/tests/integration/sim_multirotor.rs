//! A hexarotor model file (`tests/fixtures/formats/hexarotor.toml`) loads, flies in the simulator
//! (the simulator's N-rotor low-level controller, `sim::multirotor`), writes a recording, and
//! `rotormix diagnose` finds it consistent with its own model and finds a concealed weak rotor.
use nalgebra::Vector3;
use rotormix_tool::model::file::{parse, read, to_toml_string};
use rotormix_tool::model::VehicleModel;
use rotormix_tool::physics::effects::Effect;
use rotormix_tool::report::{Param, Report, Verdict};
use rotormix_tool::sim::experiments::lqr_weights_for;
use rotormix_tool::sim::{fly, Flight, FlightConfig, RateControl, Reference, Trajectory};
use std::path::{Path, PathBuf};
use std::process::Command;

fn hexarotor() -> VehicleModel {
    read(&Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/formats/hexarotor.toml")).unwrap()
}

fn temp_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("rotormix-hexarotor-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// Hover at 1 m, then steps in position and yaw, and a few dashes to excite every axis.
fn reference() -> Trajectory {
    let mut tr = Trajectory::hover(Vector3::new(0.0, 0.0, 1.0), 0.0, 3.0)
        .move_to(Vector3::new(1.0, 0.5, 1.5), 0.8, 1.5)
        .hold(2.0);
    for (v, yaw) in
        [(Vector3::new(3.0, 0.0, 0.0), -0.4), (Vector3::new(0.0, -3.0, 0.3), 0.4), (Vector3::new(-2.0, 2.0, -0.3), 0.0)]
    {
        tr = tr.dash(v, 1.0, 1.0).hold(0.5);
        let p = tr.sample(tr.duration()).position;
        tr = tr.move_to(p, yaw, 1.0).hold(0.5);
    }
    tr.hold(1.0)
}

/// Flies `truth` along [`reference`] with a 500 Hz low level, every tick recorded (a logger that
/// keeps every command, as the diagnosis assumes), the LQR weighted for the hexarotor's inertia.
fn flight(truth: &VehicleModel, seed: u64) -> Flight {
    let mut cfg = FlightConfig::new(truth.clone());
    cfg.controller.rate_control = RateControl::Lqr(lqr_weights_for(truth, [20.0, 20.0, 10.0]));
    cfg.timing.low_level_hz = 500.0;
    cfg.seed = seed;
    fly(&cfg, &reference()).unwrap()
}

#[test]
fn hexarotor_model_file_loads_and_reads_back() {
    let m = hexarotor();
    assert_eq!(m.rotor_count(), 6);
    m.validate().unwrap();
    assert_eq!(parse(&to_toml_string(&m), "again.toml").unwrap(), m);
    // Per-rotor effect tables are checked against N = 6.
    let text =
        std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/formats/hexarotor.toml"))
            .unwrap();
    let fitness = |f: &str| parse(&format!("{text}\n[effects.rotor_fitness]\nfitness = {f}\n"), "h.toml");
    assert!(fitness("[1, 1, 0.85, 1, 1, 1]").is_ok());
    let e = fitness("[1, 1, 0.85, 1]").unwrap_err().to_string();
    assert!(e.contains("effects.rotor_fitness.fitness") && e.contains("needs 6 values"), "{e}");
    let fault =
        |r: u32| parse(&format!("{text}\n[effects.rotor_fault]\nrotor = {r}\nonset = 1.0\ngamma = 0.5\n"), "h.toml");
    assert!(fault(6).is_ok());
    assert!(fault(7).unwrap_err().to_string().contains("must be a rotor number 1..6"));
}

#[test]
fn hexarotor_tracks_hover_and_steps() {
    let m = hexarotor();
    let f = flight(&m, 3);
    assert!(f.crash.is_none(), "crashed: {:?}", f.crash);
    assert_eq!(f.faults, 0);
    assert_eq!(f.recording.u.len(), 6);
    let err = |t0: f64, t1: f64| {
        f.log
            .iter()
            .filter(|r| r.t >= t0 && r.t <= t1)
            .map(|r| (r.position - r.reference.position).norm())
            .fold(0.0, f64::max)
    };
    let hover = err(1.0, 3.0);
    let step_end = err(5.5, 6.5);
    let worst = err(0.0, reference().end());
    println!(
        "hexarotor: hover error {hover:.4} m, after the step {step_end:.4} m, worst {worst:.4} m, saturated ticks {}",
        f.saturated_ticks
    );
    assert!(hover < 0.02, "hover error {hover} m");
    assert!(step_end < 0.05, "error after the step {step_end} m");
    assert!(worst < 0.5, "worst tracking error {worst} m");
    let yaw_end = f.log.iter().find(|r| r.t >= 6.0).map(|r| (r.yaw() - 0.8).abs()).unwrap();
    assert!(yaw_end < 0.05, "yaw error after the step {yaw_end} rad");
    assert!(f.recording.u.iter().flatten().all(|u| u.is_finite() && (0.0..=1.0).contains(u)));
}

fn diagnose(dir: &Path, truth: &VehicleModel, seed: u64) -> Report {
    let f = flight(truth, seed);
    assert!(f.crash.is_none(), "crashed: {:?}", f.crash);
    let (rec, model, json) = (dir.join("recording.csv"), dir.join("nominal.toml"), dir.join("report.json"));
    rotormix_tool::recording::csv::write(&rec, &f.recording).unwrap();
    rotormix_tool::model::file::write(&model, &truth.nominal()).unwrap();
    let o = Command::new(env!("CARGO_BIN_EXE_rotormix"))
        .arg("diagnose")
        .arg(&rec)
        .arg("--model")
        .arg(&model)
        .arg("--json")
        .arg(&json)
        .env("CI", "1")
        .output()
        .unwrap();
    println!("{}", String::from_utf8_lossy(&o.stdout));
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let r = Report::read(&json).unwrap();
    r.validate().unwrap();
    r
}

#[test]
fn diagnose_finds_the_hexarotor_consistent_with_its_own_model() {
    let r = diagnose(&temp_dir("own"), &hexarotor(), 11);
    assert_eq!(r.verdict, Verdict::Consistent, "{:?}", r.findings.iter().map(|f| &f.effect).collect::<Vec<_>>());
}

#[test]
fn diagnose_finds_a_weak_rotor_of_the_hexarotor() {
    let mut truth = hexarotor();
    truth.effects = vec![Effect::RotorFitness { fitness: vec![1.0, 1.0, 0.85, 1.0, 1.0, 1.0] }];
    let r = diagnose(&temp_dir("weak"), &truth, 12);
    assert_eq!(r.verdict, Verdict::Mismatch);
    let finding = r.findings.iter().find(|f| f.effect == "rotor_fitness").expect("rotor_fitness found");
    let Some(Param::Array(gamma)) = finding.parameters.get("fitness") else { panic!("{:?}", finding.parameters) };
    assert_eq!(gamma.len(), 6);
    for (i, &g) in gamma.iter().enumerate() {
        let want = if i == 2 { 0.85 } else { 1.0 };
        assert!((g - want).abs() < 0.02, "rotor {}: fitness {g}, concealed {want}", i + 1);
    }
}

#[test]
fn diagnose_finds_a_failing_rotor_of_the_hexarotor() {
    let mut truth = hexarotor();
    truth.effects = vec![Effect::RotorFault { rotor: 5, onset: 8.0, gamma: 0.8 }];
    let r = diagnose(&temp_dir("fault"), &truth, 13);
    assert_eq!(r.verdict, Verdict::Mismatch);
    let finding = r.findings.iter().find(|f| f.effect == "rotor_fault").expect("rotor_fault found");
    let number = |k: &str| match finding.parameters.get(k) {
        Some(Param::Number(x)) => *x,
        other => panic!("{k}: {other:?}"),
    };
    assert_eq!(number("rotor"), 5.0);
    assert!((number("gamma") - 0.8).abs() < 0.03, "gamma {}", number("gamma"));
    assert!((number("onset") - 8.0).abs() < 0.5, "onset {}", number("onset"));
}
