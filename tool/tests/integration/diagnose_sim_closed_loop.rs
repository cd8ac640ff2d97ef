//! The diagnosis on the real simulator's closed-loop flights (`rotormix_tool::sim::fly`, the paper's
//! pipeline, sensor noise fed back through the rate controller): one effect added to the truth is
//! named and recovered within the tolerances of docs/diagnosis.md, and null flights come out
//! `consistent`, at both noise levels. One ~33 s lap of hover, yaw turns, dashes in several body
//! directions, bobbing and a low hover at 0.15 m, 500 Hz. The whole catalogue:
//! `cargo test --release --test diagnose_sim_catalogue -- --ignored --nocapture`.
use super::flight_support;
use flight_support::*;
use rotormix_tool::diagnose::Verdict;
use rotormix_tool::physics::effects::Effect;

fn null(level: Noise, seed: u64) {
    let d = run_flight(&[], &Flight::pipeline(level, seed, 1));
    assert_eq!(d.verdict, Verdict::Consistent, "findings {:?} unexplained {:?}", d.findings, d.unexplained);
}

#[test]
fn null_clean() {
    null(CLEAN, 11);
}

#[test]
fn null_vibrating() {
    null(VIBRATING, 12);
}

macro_rules! both_levels {
    ($clean:ident, $vib:ident, $truth:expr) => {
        #[test]
        fn $clean() {
            check(&$truth, &Flight::pipeline(CLEAN, 21, 1));
        }
        #[test]
        fn $vib() {
            check(&$truth, &Flight::pipeline(VIBRATING, 22, 1));
        }
    };
}

both_levels!(rotor_drag_clean, rotor_drag_vibrating, Effect::RotorDrag { dx: 0.4, dy: 0.35, dz: 0.0 });
both_levels!(motor_delay_clean, motor_delay_vibrating, Effect::MotorDelay { delay: 0.015 });
both_levels!(battery_sag_clean, battery_sag_vibrating, Effect::BatterySag { v_ref: 12.6, exponent: 1.7 });
both_levels!(ground_effect_clean, ground_effect_vibrating, Effect::GroundEffect { rotor_radius: 0.12 });
both_levels!(rotor_inertia_clean, rotor_inertia_vibrating, Effect::RotorInertia { j_rotor: 5e-6 });
