//! Vehicle model TOML (spec section 2): every input error names file, key and (where TOML gives a
//! span) line and column; a written model reads back equal.

use rotormix_tool::model::file::{parse, read, to_toml_string, write};
use rotormix_tool::model::{DragSpec, Geometry, VehicleModel};
use rotormix_tool::physics::effects::Effect;
use std::path::PathBuf;

fn fixture(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/formats").join(name)
}

fn paper_text() -> String {
    std::fs::read_to_string(fixture("paper.toml")).unwrap()
}

/// The error message for the paper model with `from` replaced by `to`.
fn error_with(from: &str, to: &str) -> String {
    let text = paper_text();
    assert!(text.contains(from), "fixture lacks {from:?}");
    parse(&text.replacen(from, to, 1), "nominal.toml").unwrap_err().to_string()
}

#[test]
fn fixtures_parse() {
    let m = read(&fixture("paper.toml")).unwrap();
    assert_eq!(m, VehicleModel::paper_reference());
    let m = read(&fixture("rotors_effects.toml")).unwrap();
    assert_eq!(m.mass, 1.0);
    assert_eq!(m.motor.drag, DragSpec::Kappa(0.016));
    assert_eq!(m.motor.v_ref, Some(16.8));
    assert_eq!(m.motor.fitness, Some(vec![1.0, 1.0, 0.95, 1.0]));
    assert!(matches!(&m.geometry, Geometry::Rotors(r) if r.len() == 4 && r[0].direction == -1.0));
    // Effects in file order, windows as windows, integers as numbers.
    let ids: Vec<_> = m.effects.iter().map(Effect::id).collect();
    assert_eq!(ids, ["rotor_drag", "external_force", "battery_sag"]);
    assert_eq!(
        m.effects[1],
        Effect::ExternalForce { force: [0.5, 0.0, 0.0], windows: Some(vec![[1.0, 2.5], [4.0, 5.0]]) }
    );
}

#[test]
fn missing_keys_are_named() {
    assert_eq!(error_with("alpha_up = 0.011\n", ""), "nominal.toml:6:1: motor.alpha_up: missing");
    assert!(error_with("mass = 0.503", "").contains(": mass: missing"));
    assert!(error_with("[motor]", "[motorr]").contains("motorr: unknown key (expected one of: mass,"));
    assert!(error_with("arm_length = 0.17\n", "").contains("arm_length: missing (give `arm_length` or one [[rotor]]"));
    assert!(error_with("torque = [0.00903, 0.01929, 0.01956]\n", "").contains("motor.torque: missing (give"));
}

#[test]
fn wrong_values_give_line_column_and_key() {
    assert_eq!(
        error_with("alpha_up = 0.011", "alpha_up = \"fast\""),
        "nominal.toml:9:12: motor.alpha_up: must be a number, got string"
    );
    assert_eq!(
        error_with("inertia = [2.5e-3, 2.5e-3, 4.0e-3]", "inertia = [1, 2]"),
        "nominal.toml:3:11: inertia: needs 3 values, got 2"
    );
    assert!(error_with("mass = 0.503", "mass = inf").starts_with("nominal.toml:2:8: mass: must be a finite number"));
    assert!(
        error_with("u_max = 1.0", "u_max = 1.0\nv_reff = 3").contains("nominal.toml:13:1: motor.v_reff: unknown key")
    );
    assert!(error_with("u_min = -1.0", "u_min = -1.0\nkappa = 0.01")
        .contains("motor.kappa: give exactly one of `torque` and `kappa`"));
    assert!(error_with("arm_length = 0.17", "arm_length = 0.17\n[[rotor]]\nposition = [0.1, 0.1]\ndirection = 1")
        .contains("give exactly one of `arm_length` and [[rotor]]"));
}

#[test]
fn toml_syntax_errors_have_line_and_column() {
    let e = error_with("mass = 0.503", "mass = = 0.503");
    assert!(e.starts_with("nominal.toml:2:"), "{e}");
    assert!(e.contains("invalid TOML"), "{e}");
    let e = error_with("mass = 0.503", "mass = 0.503\nmass = 0.6");
    assert!(e.starts_with("nominal.toml:3:") && e.contains("duplicate key"), "{e}");
}

#[test]
fn physically_impossible_models_are_refused_with_the_reason() {
    let e = error_with("mass = 0.503", "mass = -0.5");
    assert_eq!(e, "nominal.toml:2:8: mass: physically impossible: mass must be strictly positive (kg)");
    let e = error_with("thrust = [0.5, 1.1, 1.2]", "thrust = [-0.5, 0.0, 1.2]");
    assert!(
        e.contains("motor.thrust: physically impossible: thrust polynomial f(u) (eq. 3) is not strictly increasing"),
        "{e}"
    );
    let e = error_with("inertia = [2.5e-3, 2.5e-3, 4.0e-3]", "inertia = [1e-3, 1e-3, 4.0e-3]");
    assert!(e.contains("inertia: physically impossible: inertia must be strictly positive"), "{e}");
    let e = error_with("alpha_down = 0.027", "alpha_down = 0");
    assert!(e.contains("nominal.toml:10:14: motor.alpha_down: physically impossible"), "{e}");
    let e = error_with("u_min = -1.0", "u_min = 2.0");
    assert!(e.contains("motor.u_max: physically impossible: motor command range is empty"), "{e}");
}

#[test]
fn effect_tables_are_checked() {
    let e = error_with("u_max = 1.0", "u_max = 1.0\n[effects.wind]\nspeed = 3");
    assert!(e.contains("nominal.toml:13:1: effects.wind: unknown effect (known: rotor_drag,"), "{e}");
    let e = error_with("u_max = 1.0", "u_max = 1.0\n[effects.body_drag]\ncd = -1");
    assert_eq!(e, "nominal.toml:14:6: effects.body_drag.cd: must be >= 0, got -1");
    let e = error_with("u_max = 1.0", "u_max = 1.0\n[effects.body_drag]\ncdd = 1");
    assert!(e.starts_with("nominal.toml:13:") && e.contains("effects.body_drag.cd: missing"), "{e}");
    let e = error_with("u_max = 1.0", "u_max = 1.0\n[effects.mass]\nmass = 0.5\nextra = 1");
    assert!(e.contains("effects.mass.extra: unknown parameter"), "{e}");
    let e = error_with("u_max = 1.0", "u_max = 1.0\n[effects.thrust_curve]\nthrust = [-0.5, 0.0, 1.2]");
    assert!(
        e.contains("effects.thrust_curve: physically impossible with the effects applied: thrust polynomial"),
        "{e}"
    );
    let e =
        error_with("u_max = 1.0", "u_max = 1.0\n[effects.external_force]\nforce = [1, 0, 0]\nwindows = [[1, 2, 3]]");
    assert!(e.contains("effects.external_force.windows: must be a number or an array"), "{e}");
}

#[test]
fn rotor_tables_are_checked() {
    let rotors = |n: usize, dir: &str| {
        let table = format!("\n[[rotor]]\nposition = [0.1, 0.1]\ndirection = {dir}\n");
        paper_text().replace("arm_length = 0.17\n", "") + &table.repeat(n)
    };
    // Any N is read; six rotors on one spot cannot roll, pitch or yaw.
    let e = parse(&rotors(6, "1"), "hexa.toml").unwrap_err().to_string();
    assert!(e.contains("hexa.toml:13:1: rotor: physically impossible: rotor geometry cannot"), "{e}");
    let three = parse(&rotors(3, "1"), "tri.toml").unwrap_err().to_string();
    assert!(three.contains("rotor: physically impossible: rotor geometry cannot"), "{three}");
    let e = parse(&rotors(4, "2"), "m.toml").unwrap_err().to_string();
    assert_eq!(e, "m.toml:15:13: rotor[1].direction: must be 1 or -1, got 2");
    let e = parse(&rotors(4, "1"), "m.toml").unwrap_err().to_string();
    assert!(e.contains("rotor: physically impossible: rotor geometry cannot"), "{e}");
    let e = error_with("u_max = 1.0", "u_max = 1.0\nfitness = [1.0, 0.9]");
    assert!(e.contains("motor.fitness: needs 4 values, got 2"), "{e}");
    let hexa = std::fs::read_to_string(fixture("hexarotor.toml")).unwrap();
    let e = parse(&hexa.replace("u_max = 1\n", "u_max = 1\nfitness = [1, 1, 1, 1]\n"), "hexa.toml").unwrap_err();
    assert!(e.to_string().contains("motor.fitness: needs 6 values, got 4"), "{e}");
}

#[test]
fn written_models_read_back_equal() {
    let dir = std::env::temp_dir().join(format!("rotormix-formats-model-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    for m in [VehicleModel::paper_reference(), read(&fixture("rotors_effects.toml")).unwrap()] {
        let path = dir.join("out.toml");
        write(&path, &m).unwrap();
        let back = read(&path).unwrap();
        assert_eq!(back, m, "{}", to_toml_string(&m));
        assert!(std::fs::read_to_string(&path).unwrap().starts_with("# rotormix vehicle model"));
    }
    let mut all = read(&fixture("rotors_effects.toml")).unwrap();
    all.effects = vec![
        Effect::RotorFault { rotor: 2, onset: 3.0, gamma: 0.8 },
        Effect::Mass { mass: 1.1 },
        Effect::ExternalForce { force: [0.1, 0.2, 0.0], windows: None },
        Effect::RotorFitness { fitness: vec![1.0, 0.9, 1.0, 1.0] },
        Effect::MotorDelay { delay: 1.5e-5 },
    ];
    assert_eq!(parse(&to_toml_string(&all), "all.toml").unwrap(), all);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_thrust_fit_that_dips_only_near_idle_is_accepted() {
    // The real Crazyflie fits: f decreases below u* = 0.18 (idle), increases above.
    let text = paper_text()
        .replace("thrust = [0.5, 1.1, 1.2]", "thrust = [0.227247, -0.0834473, 0.0342869]")
        .replace("u_min = -1.0", "u_min = 0.0");
    assert!(parse(&text, "cf.toml").is_ok());
    // Falling at u_max too: refused.
    let e = parse(&text.replace("0.227247, -0.0834473", "0.227247, -0.6"), "cf.toml").unwrap_err().to_string();
    assert!(e.contains("motor.thrust: physically impossible"), "{e}");
}

#[test]
fn discovered_terms_read_write_and_are_checked() {
    use rotormix_tool::physics::features::{Channel, Feature, Term};
    let table = "\n[effects.discovered]\nterms = [\n  { channel = \"dw_y\", feature = \"v_x\", coefficient = -12.3 },\n  { channel = \"acc_z\", feature = \"c_v_z\", coefficient = -0.05 },\n]\n";
    let m = parse(&(paper_text() + table), "m.toml").unwrap();
    let terms = vec![
        Term { channel: Channel::DwY, feature: Feature::VX, coefficient: -12.3 },
        Term { channel: Channel::AccZ, feature: Feature::CVZ, coefficient: -0.05 },
    ];
    assert_eq!(m.effects, vec![Effect::Discovered { terms }]);
    assert_eq!(parse(&to_toml_string(&m), "back.toml").unwrap(), m, "{}", to_toml_string(&m));
    let err = |t: &str| parse(&(paper_text() + t), "m.toml").unwrap_err().to_string();
    let e = err("\n[effects.discovered]\nterms = [{ channel = \"dw_y\", feature = \"v_q\", coefficient = 1.0 }]\n");
    assert!(
        e.starts_with("m.toml:")
            && e.contains("effects.discovered.terms[1].feature")
            && e.contains("unknown feature `v_q`"),
        "{e}"
    );
    let e = err("\n[effects.discovered]\nterms = [{ channel = \"dw_q\", feature = \"v_x\", coefficient = 1.0 }]\n");
    assert!(e.contains("terms[1].channel") && e.contains("unknown channel"), "{e}");
    let e = err("\n[effects.discovered]\nterms = [{ channel = \"dw_y\", feature = \"v_x\" }]\n");
    assert!(e.contains("terms[1].coefficient") && e.contains("missing"), "{e}");
    let e = err("\n[effects.discovered]\nterms = []\n");
    assert!(e.contains("effects.discovered") && e.contains("non-empty"), "{e}");
    // dvbat is measured from a reference voltage the paper model does not give.
    let e = err("\n[effects.discovered]\nterms = [{ channel = \"acc_z\", feature = \"dvbat\", coefficient = 0.3 }]\n");
    assert!(e.contains("effects.discovered") && e.contains("v_ref"), "{e}");
}
