//! Thrust-stand import and fits on synthetic files: the fits reproduce known polynomials within
//! their residuals, units and separators are understood, and malformed files are refused with
//! file, line and column.

use rotormix_tool::model::{DragSpec, VehicleModel};
use rotormix_tool::physics::effects::Effect;
use rotormix_tool::stand::{self, ColumnChoice, StandOptions};

/// Deterministic noise in [-1, 1].
fn noise(k: usize) -> f64 {
    let x = (k as f64 * 12.9898).sin() * 43758.5453;
    2.0 * (x - x.floor()) - 1.0
}

const THRUST: [f64; 3] = [8.0, 2.0, 0.1]; // N
const TORQUE: [f64; 3] = [0.12, 0.02, 0.001]; // N m
fn eval(k: [f64; 3], u: f64) -> f64 {
    k[0] * u * u + k[1] * u + k[2]
}

/// An RCbenchmark-style export: µs, torque N·m, thrust gf, `;` separated with decimal commas.
fn rcbenchmark_semicolon(sigma_n: f64) -> String {
    let mut s = String::from("\u{feff}Time (s);ESC signal (µs);Torque (N·m);Thrust (gf);Voltage (V);\n");
    for k in 0..121 {
        let us = 1150.0 + 5.0 * k as f64;
        let u = (us - 1000.0) / 1000.0;
        let f = eval(THRUST, u) + sigma_n * noise(k);
        let q = eval(TORQUE, u) + 1e-4 * noise(k + 1000);
        let gf = f / (stand::G0 * 1e-3);
        s += &format!(
            "{};{us};{};{};16,8;\n",
            k,
            format!("{q:.7}").replace('.', ","),
            format!("{gf:.5}").replace('.', ",")
        );
    }
    s
}

#[test]
fn fits_reproduce_the_polynomials_within_their_residuals() {
    let sigma = 0.02;
    let t = stand::parse(&rcbenchmark_semicolon(sigma), "synthetic.csv", &StandOptions::default()).unwrap();
    assert_eq!(t.rows.len(), 121);
    assert!(t.has_torque() && t.has_voltage());
    let fit = stand::fit(&t, &StandOptions::default()).unwrap();
    // RMS residual ≈ the noise (uniform on [-σ, σ]: σ/√3).
    let expected = sigma / 3f64.sqrt();
    assert!((fit.thrust.rms - expected).abs() < 0.3 * expected, "rms {}", fit.thrust.rms);
    // The fitted curve is within the residual of the true one over the measured range.
    for k in 0..=20 {
        let u = 0.15 + 0.75 * k as f64 / 20.0;
        let d = (fit.thrust.poly.eval(u) - eval(THRUST, u)).abs();
        assert!(d < fit.thrust.rms, "u = {u}: {d}");
        let dq = (fit.torque.unwrap().poly.eval(u) - eval(TORQUE, u)).abs();
        assert!(dq < 2.0 * fit.torque.unwrap().rms, "u = {u}: {dq}");
    }
    // The pure quadratic cannot follow k1 u + k0: a larger residual (Fig. 3).
    assert!(fit.thrust_pure.rms > 3.0 * fit.thrust.rms);
    // κ(f) of eq. 5 at the thrust of u = 0.5 is τ(0.5)/f(0.5).
    let f = eval(THRUST, 0.5);
    let k = fit.kappa(f).unwrap();
    assert!((k - eval(TORQUE, 0.5) / f).abs() < 2e-4, "{k}");
    // Constant voltage: no battery sag to estimate.
    assert!(fit.battery_sag.is_none());
    let toml = fit.motor_toml("synthetic.csv");
    assert!(toml.contains("[motor]") && toml.contains("thrust = [") && toml.contains("torque = ["), "{toml}");
    // With the time constants filled in, the table is a model file's `[motor]` table.
    let m = model_with(&toml);
    assert_eq!(m.motor.thrust, fit.thrust.poly.to_array());
    assert_eq!(m.motor.drag, DragSpec::Torque(fit.torque.unwrap().poly.to_array()));
    let spec = fit.motor_spec(0.02, 0.03, 0.0);
    assert_eq!(spec.thrust, fit.thrust.poly.to_array());
}

/// A model file around a fitted `[motor]` table, its time constants filled in.
fn model_with(motor_toml: &str) -> VehicleModel {
    let filled =
        motor_toml.replace("# alpha_up = ?", "alpha_up = 0.02").replace("# alpha_down = ?", "alpha_down = 0.03");
    let text = format!("mass = 1.0\ninertia = [0.01, 0.01, 0.02]\narm_length = 0.2\n{filled}");
    rotormix_tool::model::file::parse(&text, "fitted.toml").unwrap_or_else(|e| panic!("{e}\n{text}"))
}

#[test]
fn battery_sag_exponent_is_recovered_from_revisited_commands() {
    // A Crazyflie-style table (16-bit pwm, total thrust of 4 rotors in grams): the same commands
    // swept up and down five times over a discharge from 4.1 V to 3.5 V; thrust ∝ (V/3.8)^1.6.
    let mut s = String::from("pwm,vbat[V],thrust[g]\n");
    let mut line = 0;
    for sweep in 0..5 {
        for j in 0..20 {
            let step = if sweep % 2 == 0 { j } else { 19 - j };
            let pwm = 20000.0 + 2000.0 * step as f64;
            for _ in 0..5 {
                let v = 4.1 - 0.6 * line as f64 / 500.0;
                let u: f64 = pwm / 65535.0;
                let per_rotor = eval([0.2, 0.05, 0.0], u) * (v / 3.8).powf(1.6);
                let grams = 4.0 * per_rotor / (stand::G0 * 1e-3) * (1.0 + 0.002 * noise(line));
                s += &format!("{pwm},{v:.4},{grams:.4}\n");
                line += 1;
            }
        }
    }
    let opts = StandOptions { rotors: 4.0, ..StandOptions::default() };
    let t = stand::parse(&s, "cf.csv", &opts).unwrap();
    assert!(t.notes.iter().any(|n| n.contains("Pwm16")), "{:?}", t.notes);
    let fit = stand::fit(&t, &opts).unwrap();
    let b = fit.battery_sag.expect("sag");
    assert!((b.exponent - 1.6).abs() < 0.1, "{b:?}");
    assert!(fit.voltage_normalised);
    // Referred to v_ref the polynomial is the per-rotor one times (v_ref/3.8)^1.6.
    let scale = (b.v_ref / 3.8).powf(1.6);
    for u in [0.35, 0.5, 0.8] {
        let want = eval([0.2, 0.05, 0.0], u) * scale;
        assert!((fit.thrust.poly.eval(u) - want).abs() < 0.01 * want, "u = {u}");
    }
    let toml = fit.motor_toml("cf.csv");
    assert!(toml.contains("[effects.battery_sag]") && toml.contains("# kappa = ?"), "{toml}");
    let m = model_with(&toml.replace("# kappa = ?", "kappa = 0.01"));
    assert_eq!(m.motor.v_ref, Some(b.v_ref));
    assert_eq!(m.effects, vec![Effect::BatterySag { v_ref: b.v_ref, exponent: b.exponent }]);
}

#[test]
fn headerless_whitespace_table_with_columns_given() {
    let mut s = String::new();
    for k in 0..19 {
        let us = 1100.0 + 50.0 * k as f64;
        let u = (us - 1000.0) / 1000.0;
        s += &format!("{us} {:.6} {:.5} 1000 1.0\n", eval(TORQUE, u), eval(THRUST, u));
    }
    let opts = StandOptions {
        command: Some(ColumnChoice::parse("1:us")),
        torque: Some(ColumnChoice::parse("2:Nm")),
        thrust: Some(ColumnChoice::parse("3:N")),
        ..StandOptions::default()
    };
    let t = stand::parse(&s, "kde.txt", &opts).unwrap();
    let fit = stand::fit(&t, &opts).unwrap();
    for (a, b) in fit.thrust.poly.to_array().iter().zip(THRUST) {
        assert!((a - b).abs() < 1e-3, "{a} vs {b}");
    }
    // Without the columns it says what to do.
    let e = stand::parse(&s, "kde.txt", &StandOptions::default()).unwrap_err();
    assert!(e.to_string().contains("--columns"), "{e}");
}

#[test]
fn units_kgf_and_kgf_cm_and_percent() {
    let mut s = String::from("Throttle (%),Thrust (kgf),Torque (kgf·cm)\n");
    for k in 0..11 {
        let p = 20.0 + 8.0 * k as f64;
        let u = p / 100.0;
        s += &format!("{p},{},{}\n", eval(THRUST, u) / stand::G0, eval(TORQUE, u) / (stand::G0 * 0.01));
    }
    let t = stand::parse(&s, "units.csv", &StandOptions::default()).unwrap();
    let r = t.rows[5];
    assert!((r.u - 0.6).abs() < 1e-12);
    assert!((r.thrust - eval(THRUST, 0.6)).abs() < 1e-9);
    assert!((r.torque.unwrap() - eval(TORQUE, 0.6)).abs() < 1e-9);
}

#[test]
fn pusher_stand_negative_thrust_is_flipped() {
    let mut s = String::from("ESC signal (µs),Torque (N·m),Thrust (N)\n");
    for k in 0..10 {
        let u = 0.2 + 0.08 * k as f64;
        s += &format!("{},{},{}\n", 1000.0 + 1000.0 * u, -eval(TORQUE, u), -eval(THRUST, u));
    }
    let t = stand::parse(&s, "pusher.csv", &StandOptions::default()).unwrap();
    assert!(t.rows.iter().all(|r| r.thrust > 0.0 && r.torque.unwrap() > 0.0));
    assert!(t.notes.iter().any(|n| n.contains("pusher")));
}

#[test]
fn malformed_files_are_refused_with_file_line_and_column() {
    let opts = StandOptions::default();
    // A word in a number cell.
    let s = "ESC signal (µs),Thrust (gf)\n1100,10\n1200,abc\n1300,30\n";
    let e = stand::parse(s, "bad.csv", &opts).unwrap_err();
    assert_eq!((e.file.as_str(), e.line, e.column.as_deref()), ("bad.csv", Some(3), Some("Thrust (gf)")));
    assert!(e.to_string().starts_with("bad.csv:3: column `Thrust (gf)`: `abc` is not a number"), "{e}");
    // A short row.
    let s = "ESC signal (µs),Torque (N·m),Thrust (gf)\n1100,0.1,10\n1200\n";
    let e = stand::parse(s, "short.csv", &opts).unwrap_err();
    assert_eq!(e.line, Some(3), "{e}");
    // No thrust column.
    let e = stand::parse("ESC signal (µs),Current (A)\n1100,1\n", "nothrust.csv", &opts).unwrap_err();
    assert!(e.to_string().contains("no Thrust column"), "{e}");
    // Unknown unit.
    let e = stand::parse("ESC signal (µs),Thrust (stone)\n1,1\n2,2\n3,3\n", "unit.csv", &opts).unwrap_err();
    assert_eq!(e.column.as_deref(), Some("Thrust (stone)"), "{e}");
    // A named column that is not there.
    let o = StandOptions { torque: Some(ColumnChoice::parse("Yaw (N m)")), ..StandOptions::default() };
    let e = stand::parse("ESC signal (µs),Thrust (N)\n1,1\n", "named.csv", &o).unwrap_err();
    assert_eq!((e.line, e.column.as_deref()), (Some(1), Some("Yaw (N m)")), "{e}");
    // Empty file.
    assert!(stand::parse("# only a comment\n", "empty.csv", &opts).is_err());
}
