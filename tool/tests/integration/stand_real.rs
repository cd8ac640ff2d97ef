//! Thrust-stand fits on the real stand sets of `../shared/data/raw/` (read in place: most carry no
//! licence and are never copied here). Skips with a notice when the folder is absent.
//!
//! With `ROTORMIX_STAND_DOCS=DIR` set, also writes the figures and `[motor]` tables of
//! `docs/real-data.md` into DIR (the same code path as `rotormix fit-rotor --plot DIR --model-out`).

use rotormix_tool::cli::fit_rotor::{fit_file, report, run, FitRotorArgs};
use std::path::{Path, PathBuf};

fn raw_data() -> Option<PathBuf> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    root.ancestors().skip(1).map(|a| a.join("shared/data/raw")).find(|p| p.is_dir())
}

/// (case name, file under raw/, --columns, --u-range, --rotors, redistributable)
pub const CASES: &[(&str, &str, &str, &str, f64, bool)] = &[
    ("xnova_sr", "thruststand-xnova-aerostack2/thrust_stand/data/single_rotor/xNova-TM-SR.csv", "", "", 1.0, false),
    ("xnova_mr", "thruststand-xnova-aerostack2/thrust_stand/data/multirotor/xNova-TM-MR.csv", "", "", 1.0, false),
    ("fpv_rs1108_3s", "thruststand-fpv-diegosdantonio/datasets/StepsTest_2020-06-16_220513.csv", "", "", 1.0, true),
    ("fpv_rs1108_2s", "thruststand-fpv-diegosdantonio/datasets/StepsTest_2020-06-16_214944.csv", "", "", 1.0, true),
    ("fpv_1105_2s", "thruststand-fpv-diegosdantonio/datasets/StepsTest_2020-05-22_102946.csv", "", "", 1.0, true),
    (
        "kde_10in",
        "thruststand-kde-mitgfx/resources/measurement/motor_10inch_prop.txt",
        "u=1:us,torque=2:Nm,thrust=3:N",
        "",
        1.0,
        true,
    ),
    (
        "kde_14in",
        "thruststand-kde-mitgfx/resources/measurement/motor_14inch_prop.txt",
        "u=1:us,torque=2:Nm,thrust=3:N",
        "",
        1.0,
        true,
    ),
    (
        "cf21_bitcraze_stock",
        "crazyflie-imrclab/system-id/data/cf21_bitcraze2021/cf2.1-stock-prop.csv",
        "u=pwm:pwm16,thrust=weight:g,voltage=vbat",
        "",
        4.0,
        true,
    ),
    (
        "cf21_bitcraze_stock2",
        "crazyflie-imrclab/system-id/data/cf21_bitcraze2021/cf21_stock2.csv",
        "u=pwm:pwm16,thrust=weight:g,voltage=vbat",
        "",
        4.0,
        true,
    ),
    (
        "cf21_eckart1",
        "crazyflie-imrclab/system-id/data/cf21_eckart1/data.csv",
        "u=pwm:pwm16,thrust=weight:g,voltage=vbat",
        "",
        4.0,
        false,
    ),
    (
        "cf21plus_350_b1",
        "crazyflie-imrclab/system-id/data/cf21plus/data_feb_24_2026_350mah_battery1.csv",
        "u=pwm:pwm16,thrust=thrust:g,voltage=vbat",
        "",
        4.0,
        false,
    ),
    (
        "cf21bl_manual",
        "crazyflie-imrclab/brushless_calibration/data/manual_data_calib_brushless.csv",
        "u=rpm:pwm16,thrust=weight:g",
        "",
        4.0,
        false,
    ),
];

#[test]
fn real_stand_sets_fit() {
    let Some(raw) = raw_data() else {
        eprintln!("NOTICE: shared/data/raw not found beside the crate; real thrust-stand test skipped");
        return;
    };
    let docs = std::env::var_os("ROTORMIX_STAND_DOCS").map(PathBuf::from);
    for (name, file, columns, u_range, rotors, redistributable) in CASES {
        let path = raw.join(file);
        let args = FitRotorArgs {
            stand: path.clone(),
            columns: (!columns.is_empty()).then(|| columns.to_string()),
            u_range: (!u_range.is_empty()).then(|| u_range.to_string()),
            rotors: *rotors,
            min_thrust: 0.02,
            plot: None,
            model_out: None,
        };
        let (table, fit) = fit_file(&args).unwrap_or_else(|e| panic!("{name}: {e}"));
        eprintln!("== {name}\n{}", report(&table, &fit));
        // The full polynomial reproduces the data at least as well as the pure quadratic.
        assert!(fit.thrust.rms <= fit.thrust_pure.rms * 1.0001, "{name}");
        // And within 10 % of the largest thrust (the Crazyflie stand's load cell is the noisiest).
        let fmax = fit.used.iter().map(|r| r.thrust).fold(0.0, f64::max);
        assert!(fit.thrust.rms < 0.1 * fmax, "{name}: rms {} of {fmax}", fit.thrust.rms);
        // Independent quick checks of the data MANIFESTs (κ = Q/T by hand): within 3 %.
        let expect = match *name {
            "fpv_rs1108_3s" => Some(0.0068),
            "kde_10in" => Some(0.0147),
            "kde_14in" => Some(0.0169),
            _ => None,
        };
        if let (Some(want), Some((k, _))) = (expect, fit.kappa_constant) {
            assert!((k - want).abs() < 0.03 * want, "{name}: kappa {k} vs {want}");
        }
        if let Some((k, _)) = fit.kappa_constant {
            assert!(k > 0.002 && k < 0.03, "{name}: kappa {k}");
        }
        if name.starts_with("xnova") {
            // |Q|/T rises from ≈ 0.0097 to ≈ 0.012 m with thrust (MANIFEST): κ(f) increasing.
            let (lo, hi) = (fit.kappa(0.15 * fmax).unwrap(), fit.kappa(0.6 * fmax).unwrap());
            assert!(lo < hi && hi > 0.0105 && hi < 0.013, "{name}: kappa {lo} -> {hi}");
            let b = fit.battery_sag.expect("the 6S discharge shows battery sag");
            assert!(fit.voltage_normalised && b.exponent > 0.5 && b.exponent < 3.0, "{name}: {b:?}");
        }
        if let Some(dir) = &docs {
            let out = dir.join(name);
            let args = FitRotorArgs {
                plot: redistributable.then(|| dir.join("figures/stand")),
                model_out: Some(out.with_extension("toml")),
                stand: path.clone(),
                ..args
            };
            std::fs::create_dir_all(dir).unwrap();
            run(&args).unwrap();
        }
    }
}
