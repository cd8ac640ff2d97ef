//! Short flights and PX4 logs as they come: a flight from 2 s on is diagnosed with fewer folds and
//! a stated loss of power (null flights stay `consistent`); a PX4 log is cut to its airborne rows,
//! says what it cut and where the thrust scale came from; a log that never flew says so.

use crate::flight_support::{self as sup, CLEAN, VIBRATING};
use rotormix_tool::cli::diagnose::{read_inputs, DiagnoseArgs};
use rotormix_tool::diagnose::{diagnose, DiagnoseError, Diagnosis, NoProgress, Options, Verdict};
use rotormix_tool::model::file as model_file;
use rotormix_tool::recording::{csv, Recording};
use rotormix_tool::ulog::{self, ConvertOptions};
use std::path::{Path, PathBuf};

fn short_note(d: &Diagnosis) -> &str {
    d.notes.iter().find(|n| n.starts_with("short flight")).map_or("", String::as_str)
}

/// The first `seconds` of a recording.
fn first(rec: &Recording, seconds: f64) -> Recording {
    let keep: Vec<bool> = rec.t.iter().map(|&t| t - rec.t[0] <= seconds).collect();
    let mut out = rec.clone();
    ulog::airborne::retain_rows(&mut out, &keep);
    out
}

#[test]
fn short_null_flights_stay_consistent_and_state_the_loss_of_power() {
    for (noise, seed) in [(CLEAN, 41), (VIBRATING, 42), (CLEAN, 43)] {
        let mut f = sup::Flight::new(noise, seed);
        f.duration = 3.5;
        let d = sup::run_flight(&[], &f);
        sup::print(&d);
        assert_eq!(d.verdict, Verdict::Consistent, "seed {seed}: {:?} {:?}", d.findings, d.unexplained);
        let note = short_note(&d);
        assert!(note.contains("3 folds instead of 5") && note.contains("not detectable"), "{:?}", d.notes);
    }
}

#[test]
fn under_two_seconds_is_refused() {
    let mut f = sup::Flight::new(CLEAN, 44);
    f.duration = 3.0;
    let rec = first(&sup::fly(&[], &f), 1.5);
    let e = diagnose(&rec, &sup::nominal(), &Options::default(), &mut NoProgress).unwrap_err();
    assert!(matches!(e, DiagnoseError::TooShort(_)), "{e}");
}

fn real_data() -> Option<PathBuf> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    root.ancestors().skip(1).map(|a| a.join("shared/data/real")).find(|p| p.is_dir())
}

/// The first 3.9 s of a real flight (the length that used to be refused) are diagnosed; every
/// located fraction is at most 1, and every unexplained entry is stronger than its floor.
#[test]
fn first_seconds_of_a_real_flight_are_diagnosed() {
    let Some(dir) = real_data() else {
        eprintln!("NOTICE: shared/data/real not found beside the crate; short real-flight test skipped");
        return;
    };
    let dir = dir.join("cf21bl_eckart00");
    let model = model_file::read(&dir.join("model.toml")).unwrap();
    let rec = first(&csv::read_for_model(&dir.join("recording.csv"), &model).unwrap(), 3.9);
    let d = diagnose(&rec, &model, &Options::default(), &mut NoProgress).unwrap_or_else(|e| panic!("{e}"));
    sup::print(&d);
    assert!(short_note(&d).contains("3 folds instead of 5"), "{:?}", d.notes);
    assert!(d.located.fraction.iter().all(|&f| (0.0..=1.0).contains(&f)), "{:?}", d.located.fraction);
    for u in &d.unexplained {
        let num = |key: &str| -> f64 {
            let t = u.summary.split(key).nth(1).unwrap();
            t.trim_start().split([' ', ')']).next().unwrap().parse().unwrap()
        };
        assert!(num("rms ") > num("noise floor of "), "{}", u.summary);
    }
}

fn fixture(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/ulog").join(name)
}

#[test]
fn px4_log_is_cut_to_its_airborne_rows() {
    let data = ulog::read(&fixture("sample_px4_events.ulg")).unwrap();
    let all = ulog::convert(&data, &ConvertOptions::default()).unwrap();
    let air = ulog::convert(&data, &ConvertOptions { airborne_only: true, ..ConvertOptions::default() }).unwrap();
    let (t_all, t_air) = (all.recording.duration(), air.recording.duration());
    assert!(t_all > 30.0 && t_air > 5.0 && t_air < 0.5 * t_all, "{t_all} s, airborne {t_air} s");
    assert!(air.notes.iter().any(|n| n.starts_with("airborne rows only (vehicle_land_detected")), "{:?}", air.notes);
    // Off the ground the rotors carry the weight: no kept row has every motor idle.
    let r = &air.recording;
    assert!((0..r.len()).all(|k| r.u.iter().any(|c| c[k] > 0.15)), "a kept row with idle motors");
}

#[test]
fn px4_diagnosis_states_the_cut_and_the_thrust_scale() {
    let args = DiagnoseArgs::new(fixture("sample_px4_events.ulg"), None);
    let inputs = read_inputs(&args).unwrap();
    assert!(inputs.conversion_notes.iter().any(|n| n.contains("cut")), "{:?}", inputs.conversion_notes);
    assert!(
        inputs
            .assumptions
            .iter()
            .any(|a| a.starts_with("thrust scale: hover thrust 0.49") && a.contains("hover_thrust_estimate")),
        "{:?}",
        inputs.assumptions
    );
    assert!(inputs.recording.duration() < 12.0, "{} s", inputs.recording.duration());
}

/// The flight fixture with its land detector reporting `landed` throughout: a log that never
/// flew (the motors still run, so only the detector can tell).
#[test]
fn a_log_that_never_flew_says_so() {
    let mut data = ulog::read(&fixture("sample_px4_events.ulg")).unwrap();
    let ld = data.topics.get_mut("vehicle_land_detected").unwrap();
    ld[0].fields.get_mut("landed").unwrap().iter_mut().for_each(|l| *l = 1.0);
    let opts = ConvertOptions { airborne_only: true, ..ConvertOptions::default() };
    let e = ulog::convert(&data, &opts).unwrap_err().to_string();
    assert!(e.contains("never flew") && e.contains("vehicle_land_detected"), "{e}");
}
