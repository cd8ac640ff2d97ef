//! The whole catalogue on the real simulator's closed loop (slow; the fast subset is
//! tests/diagnose_sim_closed_loop.rs): prints one table row per effect × noise level and fails
//! if any is not named alone or misses the tolerances of docs/diagnosis.md.
//! `cargo test --release --test diagnose_sim_catalogue -- --ignored --nocapture` (ONLY=id,id… and
//! LEVEL=clean|vib select).
use super::flight_support;
use flight_support::*;
use rotormix_tool::physics::effects::Effect;

fn catalogue() -> Vec<Vec<Effect>> {
    vec![
        vec![],
        vec![Effect::RotorDrag { dx: 0.4, dy: 0.35, dz: 0.0 }],
        vec![Effect::DragTorqueCurve { torque: [0.012, 0.0235, 0.01956] }],
        vec![Effect::ThrustCurve { thrust: [0.6, 1.25, 1.2] }],
        vec![Effect::MotorAsymmetry { alpha_up: 0.02, alpha_down: 0.045 }],
        vec![Effect::MotorDelay { delay: 0.015 }],
        vec![Effect::RotorFitness { fitness: vec![1.0, 0.9, 1.0, 1.0] }],
        vec![Effect::RotorFault { rotor: 3, onset: 14.0, gamma: 0.8 }],
        vec![Effect::BatterySag { v_ref: 12.6, exponent: 1.7 }],
        vec![Effect::GroundEffect { rotor_radius: 0.12 }],
        vec![Effect::ComOffset { x: 0.01, y: -0.006 }],
        vec![Effect::ExternalForce { force: [0.3, -0.2, 0.0], windows: None }],
        vec![Effect::Mass { mass: 0.55 }],
        vec![Effect::Inertia { inertia: [3.0e-3, 2.2e-3, 4.8e-3] }],
        vec![Effect::GyroBias { bias: [0.01, -0.006, 0.004] }],
        vec![Effect::AccBias { bias: [0.15, -0.1, 0.1] }],
        vec![Effect::RotorInertia { j_rotor: 5e-6 }],
        vec![Effect::BodyDrag { cd: 0.01 }],
        vec![Effect::RotorMoment { kx: 0.004, ky: 0.003 }],
    ]
}

#[test]
#[ignore]
fn catalogue_on_the_simulator() {
    let only: Option<String> = std::env::var("ONLY").ok();
    let lv: Vec<(&str, Noise)> = match std::env::var("LEVEL").as_deref() {
        Ok("clean") => vec![("clean", CLEAN)],
        Ok("vib") => vec![("vib", VIBRATING)],
        _ => vec![("clean", CLEAN), ("vib", VIBRATING)],
    };
    let laps: usize = std::env::var("LAPS").map(|s| s.parse().unwrap()).unwrap_or(1);
    let mut failures = Vec::new();
    for truth in catalogue() {
        let id = truth.first().map_or("null", |e| e.id());
        if only.as_deref().is_some_and(|o| !o.split(',').any(|x| x == id)) {
            continue;
        }
        for (name, l) in &lv {
            eprintln!("==== {id} {name}");
            let d = run_flight(&truth, &Flight::pipeline(*l, 7, laps));
            let ids: Vec<&str> = d.findings.iter().map(|f| f.effect.id()).collect();
            let verdict = match truth.first() {
                None if d.verdict == rotormix_tool::diagnose::Verdict::Consistent => Ok(()),
                None => Err("not consistent".to_string()),
                Some(t) => match finding(&d, id) {
                    None => Err("not named".into()),
                    Some(_) if ids.len() > 1 || !d.unexplained.is_empty() => {
                        Err("spurious finding or unexplained".into())
                    }
                    Some(f) => within_tolerance(&f.effect, t),
                },
            };
            let got = d.findings.first().map_or("-".to_string(), |f| format!("{:?}", f.effect));
            eprintln!("#### | {id} | {name} | {:?} | {got} | {:?} |", ids, verdict);
            if let Err(e) = verdict {
                failures.push(format!("{id} {name}: {e}"));
            }
        }
    }
    assert!(failures.is_empty(), "{failures:?}");
}
