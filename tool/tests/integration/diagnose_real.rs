//! The diagnosis of the real Crazyflie flights of `../shared/data/real/*/` keeps its key findings
//! (docs/real-flights.md). The data carry no licence and are never copied into this repository:
//! the test reads them in place from the first `shared/data/real` found beside the crate root or
//! one of its ancestors, and skips with a visible notice when there is none.
use rotormix_tool::diagnose::{diagnose, Diagnosis, NoProgress, Options};
use rotormix_tool::model::file as model_file;
use rotormix_tool::recording::csv;
use std::path::{Path, PathBuf};

fn real_data() -> Option<PathBuf> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    root.ancestors().skip(1).map(|a| a.join("shared/data/real")).find(|p| p.is_dir())
}

fn run(case: &str) -> Option<Diagnosis> {
    let Some(dir) = real_data() else {
        eprintln!("NOTICE: shared/data/real not found beside the crate; real-flight diagnosis test {case} skipped");
        return None;
    };
    let dir = dir.join(case);
    let model = model_file::read(&dir.join("model.toml")).unwrap_or_else(|e| panic!("{e}"));
    let rec = csv::read_for_model(&dir.join("recording.csv"), &model).unwrap_or_else(|e| panic!("{e}"));
    let t = std::time::Instant::now();
    let d = diagnose(&rec, &model, &Options::default(), &mut NoProgress).unwrap_or_else(|e| panic!("{case}: {e}"));
    eprintln!("== {case}: {} rows, {:.2} s", rec.len(), t.elapsed().as_secs_f64());
    print(&d);
    Some(d)
}

fn print(d: &Diagnosis) {
    eprintln!("verdict {}", d.verdict.as_str());
    for c in &d.channels {
        eprintln!("  {:5} noise {:.4} before {:.4} after {:.4}", c.channel.name(), c.noise, c.rms_before, c.rms_after);
    }
    for f in &d.findings {
        eprintln!("  FINDING {:?} ± {:?} explains {:.3} ch {:?}", f.parameters, f.uncertainty, f.explains, f.channels);
        eprintln!("    {}", f.summary);
    }
    for u in &d.unexplained {
        eprintln!("  UNEXPLAINED {}", u.summary);
    }
    for x in &d.discovered {
        eprintln!("  DISCOVERED {} (explains {:.3})", x.summary, x.explains);
    }
    for c in &d.confounded {
        eprintln!("  CONFOUNDED {:?}: {}", c.effects, c.summary);
    }
    for s in d.hypotheses.iter().take(8) {
        eprintln!(
            "  screen {:40} gain {:12.1} thr {:8.1} folds {} {:?}",
            s.label, s.gain, s.threshold, s.folds_improved, s.rejected
        );
    }
    if let Some(r) = &d.resim {
        eprintln!("  resim nominal {:?}\n  resim corrected {:?}", r.nominal, r.corrected);
    }
    for n in &d.notes {
        eprintln!("  note: {n}");
    }
}

fn number(d: &Diagnosis, id: &str, name: &str) -> f64 {
    let f = d.findings.iter().find(|f| f.effect.id() == id).unwrap_or_else(|| panic!("no {id}: {:?}", d.findings));
    match &f.parameters[name] {
        rotormix_tool::physics::effects::ParamValue::Number(x) => *x,
        other => panic!("{name} is {other:?}"),
    }
}

fn has(d: &Diagnosis, id: &str) -> bool {
    d.findings.iter().any(|f| f.effect.id() == id)
}

/// Held-out residual RMS does not grow on the specific-force channels and drops on those named.
fn improves(d: &Diagnosis, must_drop: &[&str]) {
    for c in &d.channels {
        let name = c.channel.name();
        if name.starts_with("acc") {
            assert!(c.rms_after <= c.rms_before * 1.02, "{name}: {} -> {}", c.rms_before, c.rms_after);
        }
        if must_drop.contains(&name) {
            assert!(c.rms_after < 0.7 * c.rms_before, "{name}: {} -> {}", c.rms_before, c.rms_after);
        }
    }
}

/// Brushless figure-eights: rotor drag dx, dy ≈ 0.3–0.4 1/s, the horizontal residual mostly gone.
#[test]
fn brushless_figure_eights_show_rotor_drag() {
    for case in ["cf21bl_eckart00", "cf21bl_eckart12", "cf21bl_eckart27"] {
        let Some(d) = run(case) else { return };
        assert_eq!(d.verdict, rotormix_tool::diagnose::Verdict::Mismatch);
        for k in ["dx", "dy"] {
            let x = number(&d, "rotor_drag", k);
            assert!((0.2..=0.55).contains(&x), "{case} {k} = {x}");
        }
        improves(&d, &["acc_x", "acc_y"]);
        assert!(!has(&d, "rotor_fault"), "{case}: {:?}", d.findings);
    }
}

/// The velocity-proportional roll/pitch moment on the two slower brushless figure-eights: kx, ky
/// of a few 1e-4 N m s/m, and the held-out roll/pitch residual at least halved.
#[test]
fn brushless_figure_eights_show_the_rotor_moment() {
    for case in ["cf21bl_eckart00", "cf21bl_eckart12"] {
        let Some(d) = run(case) else { return };
        for k in ["kx", "ky"] {
            let x = number(&d, "rotor_moment", k);
            assert!((5e-5..=1e-3).contains(&x), "{case} {k} = {x}");
        }
        for c in d.channels.iter().filter(|c| ["dw_x", "dw_y"].contains(&c.channel.name())) {
            assert!(
                c.rms_after < 0.5 * c.rms_before,
                "{case} {}: {} -> {}",
                c.channel.name(),
                c.rms_before,
                c.rms_after
            );
        }
    }
}

/// Brushed figure-eights: rotor drag, and a thrust-over-mass deficit (vbat far below v_ref) named
/// as one of the confounded z explanations.
#[test]
fn brushed_figure_eights_show_drag_and_a_thrust_deficit() {
    for case in ["cf21_jana00", "cf21_jana02"] {
        let Some(d) = run(case) else { return };
        for k in ["dx", "dy"] {
            let x = number(&d, "rotor_drag", k);
            assert!((0.2..=0.7).contains(&x), "{case} {k} = {x}");
        }
        assert!(
            ["mass", "thrust_curve", "battery_sag", "acc_bias"].iter().any(|id| has(&d, id)),
            "{case}: no z explanation in {:?}",
            d.findings
        );
        improves(&d, &["acc_x", "acc_z"]);
        assert!(!has(&d, "rotor_fault") && !has(&d, "rotor_fitness"), "{case}: {:?}", d.findings);
    }
}

/// Take-off and landing: floor contact left out, no drag tested (vertical flight only), the
/// vertical and yaw residuals reduced on held-out data.
#[test]
fn neural_swarm_take_off_and_landing() {
    let Some(d) = run("ns_cf50_takeoff_landing") else { return };
    assert!(d.notes.iter().any(|n| n.starts_with("floor contact")), "{:?}", d.notes);
    assert!(!has(&d, "rotor_drag") && !has(&d, "body_drag"));
    improves(&d, &["acc_z", "dw_z"]);
}

#[test]
#[ignore]
fn explore_all() {
    for case in [
        "cf21bl_eckart00",
        "cf21bl_eckart12",
        "cf21bl_eckart27",
        "cf21_jana00",
        "cf21_jana02",
        "ns_cf50_takeoff_landing",
    ] {
        run(case);
    }
}
