//! Hostile but realistic input (issue: no hangs, no lost files, no confident answers from broken
//! data): one test per probe. Every case is a clear error naming the file (and line, column or
//! key), or a correct answer with a note. Inputs are small and synthetic; nothing here runs a full
//! diagnosis.

use crate::flight_support::{self as sup, VIBRATING};
use rotormix_tool::cli::convert::{check_mass, ConvertArgs};
use rotormix_tool::diagnose::lsq::pseudo_inverse;
use rotormix_tool::diagnose::residuals::{design, measured, residuals, valid_rows};
use rotormix_tool::diagnose::samples::Samples;
use rotormix_tool::diagnose::Options;
use rotormix_tool::model::{file as model_file, plausibility, VehicleModel};
use rotormix_tool::recording::{csv, Recording};
use rotormix_tool::stand::{self, StandOptions};
use rotormix_tool::ulog;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::time::{Duration, Instant};

fn temp_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("rotormix-hostile-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn rotormix(args: &[&dyn AsRef<std::ffi::OsStr>]) -> Output {
    let mut c = Command::new(env!("CARGO_BIN_EXE_rotormix"));
    c.env("CI", "1");
    for a in args {
        c.arg(a);
    }
    c.output().unwrap()
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn ulog_fixture() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/ulog/sample_log_small.ulg")
}

/// A 4 s system-identification flight with vibration noise, as CSV text, and its nominal model.
fn flight(seed: u64) -> (Recording, VehicleModel) {
    let mut f = sup::Flight::new(VIBRATING, seed);
    f.duration = 4.0;
    f.gap = None;
    (sup::fly(&[], &f), f.nominal())
}

fn reparse(rec: &Recording) -> Result<Recording, String> {
    csv::parse(&csv::to_csv_string(rec, &[]), "flight.csv", 4, (-1.0, 1.0)).map_err(|e| e.to_string())
}

/// Noise floors of the nominal residual, and the rows per cross-validation fold.
fn floors(rec: &Recording, model: &VehicleModel) -> ([f64; 6], Vec<usize>) {
    let opts = Options::default();
    let s = Samples::new(rec, 4, &opts).unwrap();
    let plant = model.plant().unwrap();
    let meas = measured(&s);
    let valid = valid_rows(&s, &plant, &opts);
    let res = residuals(&s, &plant, &meas, &valid, &opts);
    let d = design(&s, &res, &opts);
    let mut per_fold = vec![0; d.folds];
    for &f in &d.fold {
        per_fold[f] += 1;
    }
    (res.noise, per_fold)
}

// ---- the hangs -------------------------------------------------------------------------------

#[test]
fn huge_cells_are_repaired_glitches_or_refused_never_a_hang() {
    let (rec, _) = flight(1);
    for (col, value) in [("gyro_x", 1e160), ("vel_x", 1e160), ("acc_z", 1e308)] {
        let mut bad = rec.clone();
        let row = 400;
        match col {
            "gyro_x" => bad.gyro[0][row] = value,
            "vel_x" => bad.vel.as_mut().unwrap()[0][row] = value,
            _ => bad.acc[2][row] = value,
        }
        let back = reparse(&bad).unwrap_or_else(|e| panic!("{col}: {e}"));
        assert_eq!(back.glitches.len(), 1, "{col}: {:?}", back.glitches);
        let g = &back.glitches[0];
        assert_eq!((g.row, g.column.as_str(), g.value), (row, col, value));
        let all = back.gyro.iter().chain(&back.acc).chain(back.vel.iter().flatten()).flatten();
        assert!(all.clone().all(|x| x.is_finite() && x.abs() < 1e3), "{col}: a huge value survived");
        // Two neighbouring cells are not an isolated glitch: refused with line and column.
        bad = rec.clone();
        bad.gyro[0][row] = value;
        bad.gyro[0][row + 1] = value;
        let e = reparse(&bad).unwrap_err();
        assert!(e.contains("(column gyro_x)") && e.contains("physically impossible"), "{e}");
        assert!(e.starts_with(&format!("flight.csv:{}:", row + 2)), "{e}");
    }
}

#[test]
fn absurd_model_values_are_refused_with_their_key() {
    let base = model_file::to_toml_string(&VehicleModel::paper_reference());
    for mass in ["1e308", "1e-300"] {
        let text = base.replace("mass = 0.503", &format!("mass = {mass}"));
        let e = model_file::parse(&text, "m.toml").unwrap_err().to_string();
        assert!(e.starts_with("m.toml:") && e.contains(": mass: ") && e.contains("physical range"), "{e}");
        // The value is quoted as written (`1e308 kg`), not spelled out in hundreds of digits.
        assert!(e.contains(&format!(": mass: {mass} kg ")) && e.len() < 200, "{e}");
    }
}

#[test]
fn the_least_squares_solve_returns_on_non_finite_normal_equations() {
    let start = Instant::now();
    for bad in [f64::INFINITY, f64::NAN, 1e200] {
        let g = nalgebra::DMatrix::from_row_slice(3, 3, &[bad, 1.0, 0.0, 1.0, bad * bad, 0.0, 0.0, 0.0, 1.0]);
        // No usable inverse: `None` (the caller treats the parameters as unknown), at once.
        assert!(pseudo_inverse(&g).is_none(), "{bad}");
    }
    assert!(start.elapsed() < Duration::from_secs(5));
}

// ---- no lost files ---------------------------------------------------------------------------

/// Runs `args`, expects a failure whose message contains `says`, and checks that `kept` are
/// byte-for-byte unchanged and no temporary file is left in `dir`.
fn refused(dir: &Path, args: &[&dyn AsRef<std::ffi::OsStr>], says: &str, kept: &[&Path]) {
    let before: Vec<Vec<u8>> = kept.iter().map(|p| std::fs::read(p).unwrap()).collect();
    let o = rotormix(args);
    assert!(!o.status.success(), "succeeded: {}", String::from_utf8_lossy(&o.stdout));
    assert!(stderr(&o).contains(says), "{}", stderr(&o));
    for (p, b) in kept.iter().zip(before) {
        assert_eq!(std::fs::read(p).unwrap(), b, "{} changed", p.display());
    }
    let left: Vec<_> = std::fs::read_dir(dir)
        .unwrap()
        .flatten()
        .filter(|e| e.file_name().to_string_lossy().contains(".tmp-"))
        .collect();
    assert!(left.is_empty(), "{left:?}");
}

#[test]
fn no_command_writes_over_its_input_or_another_output() {
    let dir = temp_dir("outputs");
    let log = dir.join("f.ulg");
    std::fs::copy(ulog_fixture(), &log).unwrap();
    let x = dir.join("x.csv");
    refused(&dir, &[&"convert", &log, &"-o", &log], "refusing to write over the input", &[&log]);
    refused(&dir, &[&"convert", &log, &"-o", &x, &"--model-out", &log], "refusing to write over the input", &[&log]);
    refused(&dir, &[&"convert", &log, &"-o", &x, &"--model-out", &x], "also given as the output", &[&log]);
    assert!(!x.exists(), "convert wrote before refusing");
    // A hard link to the input is the input.
    let link = dir.join("link.ulg");
    std::fs::hard_link(&log, &link).unwrap();
    refused(&dir, &[&"convert", &log, &"-o", &link], "refusing to write over the input", &[&log]);

    let s = dir.join("s.csv");
    std::fs::write(&s, "u,thrust_N\n0.1,0.1\n0.5,1.0\n0.9,3.0\n").unwrap();
    refused(&dir, &[&"fit-rotor", &s, &"--model-out", &s], "refusing to write over the input", &[&s]);

    let (rec, m) = (dir.join("r.csv"), dir.join("m.toml"));
    std::fs::write(&rec, "not read: the outputs are checked first").unwrap();
    std::fs::write(&m, "not read either").unwrap();
    let report = dir.join("X");
    std::fs::write(&report, "an earlier report").unwrap();
    let args: [&dyn AsRef<std::ffi::OsStr>; 8] =
        [&"diagnose", &rec, &"--model", &m, &"--json", &report, &"--write-model", &report];
    refused(&dir, &args, "also given as the output", &[&report]);
    let existing = dir.join("existing-file");
    std::fs::write(&existing, "a file, not a directory").unwrap();
    let json = dir.join("new.json");
    let args: [&dyn AsRef<std::ffi::OsStr>; 8] =
        [&"diagnose", &rec, &"--model", &m, &"--json", &json, &"--out", &existing];
    let start = Instant::now();
    refused(&dir, &args, "not a directory", &[&existing]);
    assert!(start.elapsed() < Duration::from_secs(20) && !json.exists(), "diagnose ran or wrote before refusing");
    std::fs::remove_dir_all(&dir).unwrap();
}

// ---- no confident answers from broken data ---------------------------------------------------

#[test]
fn a_gyro_glitch_never_sets_the_noise_floor() {
    let (rec, model) = flight(2);
    let row = 500;
    // The reference: the clean flight with the same row marked as repaired (its neighbourhood kept
    // out), so the only difference left is the glitch itself.
    let mut reference = reparse(&rec).unwrap();
    reference.gyro[0][row] = 0.5 * (reference.gyro[0][row - 1] + reference.gyro[0][row + 1]);
    reference.glitches =
        vec![rotormix_tool::recording::Glitch { row, column: "gyro_x".into(), value: rec.gyro[0][row] }];
    let clean = floors(&reference, &model).0;
    for value in [1e20, 3.4e38] {
        let mut bad = rec.clone();
        bad.gyro[0][row] = value;
        let back = reparse(&bad).unwrap();
        assert_eq!(back.glitches.len(), 1);
        assert_eq!((back.glitches[0].row, back.glitches[0].value), (row, value));
        let noisy = floors(&back, &model).0;
        for c in 0..6 {
            assert!(
                noisy[c] > 0.0 && (noisy[c] / clean[c] - 1.0).abs() < 1e-9,
                "channel {c}: {} vs {}",
                noisy[c],
                clean[c]
            );
        }
    }
}

#[test]
fn an_absurd_last_timestamp_is_refused() {
    let (mut rec, _) = flight(3);
    let last = rec.len() - 1;
    rec.t[last] = 1e308;
    let e = reparse(&rec).unwrap_err();
    assert!(
        e.starts_with(&format!("flight.csv:{}:1 (column t)", last + 2)) && e.contains("corrupted timestamp"),
        "{e}"
    );
    // The value is printed as it was written, not as 309 digits.
    assert!(e.contains("to 1e308 s"), "{e}");
}

#[test]
fn a_logging_gap_counts_only_recorded_time() {
    let (rec, model) = flight(4);
    let (clean, clean_folds) = floors(&rec, &model);
    let mut gap = rec.clone();
    let half = gap.len() / 2;
    gap.t[half..].iter_mut().for_each(|t| *t += 3600.0);
    let (floor, folds) = floors(&gap, &model);
    for c in 0..6 {
        let r = floor[c] / clean[c];
        assert!(r > 0.9 && r < 1.1, "channel {c}: floor {} with a one-hour gap vs {}", floor[c], clean[c]);
    }
    // Folds are equal blocks of recorded time, as without the gap.
    let (lo, hi) = (folds.iter().min().unwrap(), folds.iter().max().unwrap());
    assert!(*lo as f64 > 0.7 * *hi as f64, "rows per fold {folds:?} (without the gap {clean_folds:?})");
}

#[test]
fn a_zero_or_negative_v_ref_is_refused() {
    let base = model_file::to_toml_string(&sup::nominal());
    assert!(base.contains("v_ref = 16.8"), "{base}");
    for v in ["0.0", "-12.6"] {
        let e = model_file::parse(&base.replace("v_ref = 16.8", &format!("v_ref = {v}")), "m.toml").unwrap_err();
        assert!(e.to_string().contains("motor.v_ref: must be a battery voltage > 0 V"), "{e}");
    }
    let sag = format!("{base}\n[effects.battery_sag]\nv_ref = 0.0\nexponent = 1.0\n");
    let e = model_file::parse(&sag, "m.toml").unwrap_err().to_string();
    assert!(e.starts_with("m.toml:") && e.contains("effects.battery_sag.v_ref: must be > 0"), "{e}");
}

#[test]
fn motor_channels_must_match_the_rotor_count() {
    let args = ConvertArgs {
        input: ulog_fixture(),
        output: PathBuf::from("unused.csv"),
        model_out: None,
        rate: None,
        rotors: Some(4),
        motor_channels: Some(vec![1, 2, 3]),
        outputs_instance: 0,
        imu: "auto".into(),
        height: "takeoff".into(),
        mass: None,
        airborne: false,
    };
    let e = rotormix_tool::cli::convert::options(&args).unwrap_err();
    assert!(e.contains("3 channels for 4 rotors"), "{e}");
    // Against the log's own rotor count (the SITL flight declares CA_ROTOR_COUNT = 4).
    let events = ulog_fixture().with_file_name("sample_px4_events.ulg");
    let n = ulog::read(&events).unwrap().param("CA_ROTOR_COUNT").expect("the SITL log declares its rotors");
    let args = ConvertArgs { input: events, rotors: None, ..args };
    let e = rotormix_tool::cli::convert::convert_file(&args).unwrap_err();
    assert!(e.contains(&format!("gives 3 channels but the log declares {n} rotors")), "{e}");
}

/// A stand table: `u` in µs and thrust in N per row.
fn stand_text(rows: &[(f64, f64)]) -> String {
    let mut s = String::from("ESC signal (µs),Thrust (N)\n");
    for (u, f) in rows {
        s += &format!("{u},{f}\n");
    }
    s
}

fn sweep(n: usize, f: impl Fn(f64) -> f64) -> Vec<(f64, f64)> {
    (0..n).map(|k| 1000.0 + 1000.0 * k as f64 / (n - 1) as f64).map(|u| (u, f((u - 1000.0) / 1000.0))).collect()
}

fn fit(text: &str, opts: &StandOptions) -> Result<stand::StandFit, String> {
    let t = stand::parse(text, "s.csv", opts).map_err(|e| e.to_string())?;
    stand::fit(&t, opts).map_err(|e| e.to_string())
}

#[test]
fn fit_rotor_refuses_exact_fits_decreasing_thrust_and_commands_out_of_range() {
    let opts = StandOptions { u_range: Some((1000.0, 2000.0)), ..StandOptions::default() };
    // Two distinct commands, repeated: a quadratic would pass through them exactly.
    let two: Vec<(f64, f64)> = (0..20).map(|k| if k % 2 == 0 { (1300.0, 1.0) } else { (1800.0, 4.0) }).collect();
    let e = fit(&stand_text(&two), &opts).unwrap_err();
    assert!(e.contains("only 2 distinct commands") && e.contains("at least 9"), "{e}");
    let e = fit(&stand_text(&sweep(12, |u| 5.0 - 4.0 * u)), &opts).unwrap_err();
    assert!(e.contains("thrust decreases with the command"), "{e}");
    let mut rows = sweep(12, |u| 0.5 + 4.0 * u * u);
    rows[5].0 = 5000.0;
    let e = fit(&stand_text(&rows), &opts).unwrap_err();
    assert!(e.starts_with("s.csv:7: column `ESC signal") && e.contains("command 5000 outside"), "{e}");
    // A good sweep fits, and its [motor] table is one the model reader accepts.
    let good = fit(&stand_text(&sweep(12, |u| 0.5 + 4.0 * u * u)), &opts).unwrap();
    assert!(good.motor_check().is_ok());
    assert!(good.thrust.rms <= good.thrust_pure.rms * 1.0001);
    let toml = good.motor_toml("s.csv").replace("# alpha_up = ?", "alpha_up = 0.02");
    let toml = toml.replace("# alpha_down = ?", "alpha_down = 0.03").replace("# kappa = ?", "kappa = 0.01");
    let text = format!("mass = 1.0\ninertia = [0.01, 0.01, 0.02]\narm_length = 0.2\n{toml}");
    model_file::parse(&text, "fitted.toml").unwrap_or_else(|e| panic!("{e}\n{text}"));
}

#[test]
fn a_mass_that_is_not_a_mass_is_refused() {
    for m in [0.0, f64::NAN, -1.0, 1e9] {
        let e = check_mass(Some(m)).unwrap_err();
        assert!(e.starts_with("--mass:") && e.contains("kilograms"), "{e}");
    }
    assert!(check_mass(Some(0.8)).is_ok() && check_mass(None).is_ok());
    let o = rotormix(&[&"diagnose", &ulog_fixture(), &"--mass", &"0"]);
    assert!(!o.status.success() && stderr(&o).contains("--mass: 0 is not a vehicle mass"), "{}", stderr(&o));
}

#[test]
fn unit_slips_in_a_model_are_warned_about_by_key() {
    let mut m = VehicleModel::paper_reference();
    m.inertia = m.inertia.map(|i| i * 1e7);
    let text = model_file::to_toml_string(&m);
    let read = model_file::parse(&text, "m.toml").unwrap();
    let w = plausibility(&read);
    assert!(w.iter().any(|w| w.key == "inertia" && w.message.contains("g·cm²")), "{w:?}");
    let mut m = VehicleModel::paper_reference();
    m.mass = 4.0 * 2.8 / (9.81 * 0.003); // 4 rotors of 2.8 N at full command: thrust-to-weight 0.003
    let w = plausibility(&m);
    assert!(w.iter().any(|w| w.key == "motor.thrust" && w.message.contains("cannot hover")), "{w:?}");
}

// ---- errors that point the right way ---------------------------------------------------------

#[test]
fn empty_and_truncated_ulogs_say_so() {
    let dir = temp_dir("ulog");
    let empty = dir.join("empty.ulg");
    std::fs::write(&empty, b"").unwrap();
    let e = ulog::read(&empty).unwrap_err().to_string();
    assert!(e.contains("empty.ulg") && e.contains("empty (0 bytes)"), "{e}");
    let bytes = std::fs::read(ulog_fixture()).unwrap();
    let magic = dir.join("magic.ulg");
    std::fs::write(&magic, &bytes[..5]).unwrap();
    let e = ulog::read(&magic).unwrap_err().to_string();
    assert!(e.contains("truncated") && e.contains("header"), "{e}");
    let other = dir.join("other.ulg");
    std::fs::write(&other, b"PK\x03\x04 a zip file, not a log").unwrap();
    let e = ulog::read(&other).unwrap_err().to_string();
    assert!(e.contains("not a PX4 ULog file") && e.contains("magic"), "{e}");
    // A parameter record whose key runs past its end, in the definitions section (found by the
    // ulog_convert fuzz target: px4-ulog 0.6.1 panicked on it): refused, naming the record.
    let crash = ulog_fixture().with_file_name("fuzz-crash-parser-slice.ulg");
    let e = ulog::read(&crash).unwrap_err().to_string();
    assert!(
        e.contains("fuzz-crash-parser-slice.ulg")
            && e.contains("not a readable ULog file")
            && e.contains("key (47 bytes) runs past its end (the 'P' record at byte 29870)"),
        "{e}"
    );
    // The same record in the data section (a parameter change): the log before it is kept, with a
    // note naming it.
    let bad_param = [&[12u8, 0, b'P', 200][..], b"float X\0\0\0\0"].concat();
    let mid = dir.join("bad-param.ulg");
    std::fs::write(&mid, [&bytes[..], &bad_param[..]].concat()).unwrap();
    let log = ulog::read(&mid).unwrap();
    let why = log.incomplete.as_deref().unwrap_or_default();
    assert!(why.contains("malformed record") && why.contains("'P' record"), "{why}");
    let whole = ulog::read(&ulog_fixture()).unwrap();
    let sizes = |d: &ulog::ULogData| d.topics.values().flatten().map(|t| (t.name.clone(), t.len())).collect::<Vec<_>>();
    assert_eq!(sizes(&log), sizes(&whole));
    // Cut inside its data: read, said in words (not in Rust's Debug form).
    let cut = dir.join("cut.ulg");
    std::fs::write(&cut, &bytes[..bytes.len() / 2 + 3]).unwrap();
    let log = ulog::read(&cut).unwrap();
    if let Some(why) = &log.incomplete {
        assert!(!why.contains("Truncated") && !why.contains("MalformedRecord("), "{why}");
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_semicolon_separated_csv_is_named_as_such() {
    let (rec, _) = flight(5);
    let text = csv::to_csv_string(&rec, &[]).replace(',', ";");
    let e = csv::parse(&text, "flight.csv", 4, (-1.0, 1.0)).unwrap_err().to_string();
    assert!(e.starts_with("flight.csv:1:") && e.contains("separated by `;`") && e.contains("comma-separated"), "{e}");
}

#[test]
fn too_short_names_the_file_and_agrees_with_the_docs() {
    let (rec, _) = flight(6);
    let keep: Vec<bool> = rec.t.iter().map(|&t| t < 1.9).collect();
    let mut short = rec.clone();
    ulog::airborne::retain_rows(&mut short, &keep);
    let e = csv::parse(&csv::to_csv_string(&short, &[]), "short.csv", 4, (-1.0, 1.0)).unwrap_err().to_string();
    assert!(e.starts_with("short.csv: too short") && e.contains(&format!("at least {} s", csv::MIN_DURATION)), "{e}");
    let docs = std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("../docs/formats.md")).unwrap();
    assert!(docs.contains(&format!("`MIN_DURATION` = {} s", csv::MIN_DURATION)));
}

#[test]
fn an_unusable_optional_battery_topic_never_refuses_the_log() {
    let events = ulog_fixture().with_file_name("sample_px4_events.ulg");
    let log = ulog::read(&events).unwrap();
    assert!(log.topic("battery_status", 0).is_some(), "the SITL log has a battery topic");
    let opts = ulog::ConvertOptions::default();
    // Without its voltage field, with a single message, or absent: converted, vbat left out, said.
    let mut no_voltage = log.clone();
    no_voltage.topics.get_mut("battery_status").unwrap()[0].fields.remove("voltage_v");
    let mut one_message = log.clone();
    for col in one_message.topics.get_mut("battery_status").unwrap()[0].fields.values_mut() {
        col.truncate(1);
    }
    let mut absent = log.clone();
    absent.topics.remove("battery_status");
    for (what, data) in [("no voltage_v", no_voltage), ("one message", one_message), ("absent", absent)] {
        let c = ulog::convert(&data, &opts).unwrap_or_else(|e| panic!("{what}: {e}"));
        assert!(c.recording.vbat.is_none(), "{what}");
        assert!(c.notes.iter().any(|n| n.starts_with("vbat:")), "{what}: {:?}", c.notes);
    }
}
