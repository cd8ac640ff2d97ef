//! Thrust-stand fits on the real stand sets of `../shared/data/raw/` (read in place: most carry no
//! licence and are never copied here). Skips with a notice when the folder is absent.
//!
//! With `ROTORMIX_STAND_DOCS=DIR` set, also writes the figures and `[motor]` tables of
//! `docs/real-data.md` into DIR (the same code path as `rotormix fit-rotor --plot DIR --model-out`).

use rotormix_tool::cli::fit_rotor::{autopilot_settings, fit_file, report, run, FitRotorArgs};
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

/// PX4's curve rebuilt from the written `px4.params` alone (THR_MDL_FAC and CT) against the stand's
/// eq. (3) fit: within twice the fit's residual over the measured commands, or else the settings
/// say where it cannot follow, and the largest deviation they state is the one found here.
fn px4_file_reproduces_the_stand(name: &str, fit: &rotormix_tool::stand::StandFit) {
    let dir = std::env::temp_dir().join(format!("rotormix-params-{}-{name}", std::process::id()));
    let text = autopilot_settings(fit, name, Some("ccw,ccw,cw,cw"), Some(&dir)).unwrap();
    eprintln!("{text}");
    let params = std::fs::read_to_string(dir.join("px4.params")).unwrap();
    std::fs::remove_dir_all(&dir).unwrap();
    let value = |key: &str| -> f64 {
        let row = params.lines().find(|l| l.split('\t').nth(2) == Some(key)).unwrap_or_else(|| panic!("{name}: {key}"));
        row.split('\t').nth(3).unwrap().parse().unwrap()
    };
    let (f, ct) = (value("THR_MDL_FAC"), value("CA_ROTOR0_CT"));
    assert!((0.0..=1.0).contains(&f), "{name}: THR_MDL_FAC {f}");
    // The output minimum: where eq. (3) crosses zero (its vertex if it stays above zero), at most
    // the lowest command measured (3 decimals).
    let (k2, k1, k0) = (fit.thrust.poly.k2, fit.thrust.poly.k1, fit.thrust.poly.k0);
    let d = (k1 * k1 - 4.0 * k2 * k0).max(0.0);
    let root = if k2.abs() < 1e-12 { -k0 / k1 } else { (-k1 + d.sqrt()) / (2.0 * k2) };
    let start = (root.clamp(0.0, fit.u_span.0) * 1000.0 + 1e-9).floor() / 1000.0;
    let worst = (0..=200)
        .map(|k| fit.u_span.0.max(start) + (fit.u_span.1 - fit.u_span.0.max(start)) * k as f64 / 200.0)
        .map(|u| {
            let s = (u - start) / (1.0 - start);
            (ct * ((1.0 - f) * s + f * s * s) - fit.thrust.poly.eval(u)).abs()
        })
        .fold(0.0, f64::max);
    let px4 = text.split("  ArduPilot").next().unwrap();
    if worst <= 2.0 * fit.thrust.rms {
        assert!(px4.contains("follows the eq. (3) fit"), "{name}: {worst} within the band but:\n{px4}");
    } else {
        assert!(px4.contains("cannot follow the measured curve"), "{name}: {worst} beyond the band but:\n{px4}");
    }
    // The printed values are rounded (3 decimals): the deviation they imply agrees to that.
    let after = |marker: &str| px4.split_once(marker).map(|(_, rest)| rest);
    let stated: f64 =
        after("up to ").or_else(|| after("at most ")).unwrap().split(' ').next().unwrap().parse().unwrap();
    assert!((stated - worst).abs() <= 0.002 * ct + 1e-4, "{name}: stated {stated}, rebuilt {worst}");
    if fit.kappa_constant.is_some() {
        assert!(value("CA_ROTOR0_KM") > 0.0 && value("CA_ROTOR2_KM") < 0.0, "{name}: KM signs");
    }
}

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
            params_out: None,
            spin: None,
        };
        let (table, fit) = fit_file(&args).unwrap_or_else(|e| panic!("{name}: {e}"));
        eprintln!("== {name}\n{}", report(&table, &fit));
        px4_file_reproduces_the_stand(name, &fit);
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
