//! Every catalogue effect, injected alone into the truth through its `Effect` hooks, is named and
//! recovered within the tolerances of `docs/diagnosis.md`, at both noise levels.
use super::flight_support;
use flight_support::*;
use rotormix::rotor::Quadratic;
use rotormix_tool::diagnose::Diagnosis;
use rotormix_tool::physics::effects::Effect;

fn improved(d: &Diagnosis) {
    let before: f64 = d.channels.iter().map(|c| (c.rms_before / c.noise).powi(2)).sum();
    let after: f64 = d.channels.iter().map(|c| (c.rms_after / c.noise).powi(2)).sum();
    assert!(after < before, "held-out residual did not improve: {before} -> {after}");
}

macro_rules! both_levels {
    ($clean:ident, $vib:ident, $body:expr) => {
        #[test]
        fn $clean() {
            ($body)(CLEAN, 101)
        }
        #[test]
        fn $vib() {
            ($body)(VIBRATING, 202)
        }
    };
}

both_levels!(rotor_drag_clean, rotor_drag_vibrating, |n, s| {
    let d = run(&[Effect::RotorDrag { dx: 0.4, dy: 0.35, dz: 0.0 }], n, s);
    let f = named(&d, "rotor_drag");
    assert_close("dx", number(f, "dx"), 0.4, 0.2, 0.0);
    assert_close("dy", number(f, "dy"), 0.35, 0.2, 0.0);
    assert_close("dz", number(f, "dz"), 0.0, 0.0, 0.05);
    improved(&d);
});

both_levels!(body_drag_clean, body_drag_vibrating, |n, s| {
    let d = run(&[Effect::BodyDrag { cd: 0.01 }], n, s);
    assert_close("cd", number(named(&d, "body_drag"), "cd"), 0.01, 0.2, 0.0);
});

both_levels!(drag_torque_curve_clean, drag_torque_curve_vibrating, |n, s| {
    let truth = [0.012, 0.0235, 0.01956];
    let d = run(&[Effect::DragTorqueCurve { torque: truth }], n, s);
    let got = Quadratic::from_array(<[f64; 3]>::try_from(array(named(&d, "drag_torque_curve"), "torque")).unwrap());
    let want = Quadratic::from_array(truth);
    for u in [-0.3, 0.0, 0.3] {
        assert_close("dτ/du", got.slope(u), want.slope(u), 0.1, 0.0);
    }
});

both_levels!(thrust_curve_clean, thrust_curve_vibrating, |n, s| {
    let truth = [0.6, 1.25, 1.2];
    let d = run(&[Effect::ThrustCurve { thrust: truth }], n, s);
    let got = Quadratic::from_array(<[f64; 3]>::try_from(array(named(&d, "thrust_curve"), "thrust")).unwrap());
    let want = Quadratic::from_array(truth);
    for u in [-0.4, -0.2, 0.0, 0.2, 0.4] {
        assert_close("f(u)", got.eval(u), want.eval(u), 0.02, 0.0);
    }
});

both_levels!(motor_asymmetry_clean, motor_asymmetry_vibrating, |n, s| {
    let d = run(&[Effect::MotorAsymmetry { alpha_up: 0.02, alpha_down: 0.045 }], n, s);
    let f = named(&d, "motor_asymmetry");
    assert_close("alpha_up", number(f, "alpha_up"), 0.02, 0.25, 0.0);
    assert_close("alpha_down", number(f, "alpha_down"), 0.045, 0.25, 0.0);
});

both_levels!(motor_delay_clean, motor_delay_vibrating, |n, s| {
    let d = run(&[Effect::MotorDelay { delay: 0.015 }], n, s);
    assert_close("delay", number(named(&d, "motor_delay"), "delay"), 0.015, 0.3, 0.003);
});

both_levels!(rotor_fitness_clean, rotor_fitness_vibrating, |n, s| {
    let truth = [1.0, 0.9, 1.0, 1.0];
    let d = run(&[Effect::RotorFitness { fitness: truth.to_vec() }], n, s);
    let got = array(named(&d, "rotor_fitness"), "fitness");
    for i in 0..4 {
        assert_close("fitness", got[i], truth[i], 0.0, 0.03);
    }
});

both_levels!(rotor_fault_clean, rotor_fault_vibrating, |n, s| {
    let d = run(&[Effect::RotorFault { rotor: 3, onset: 35.0, gamma: 0.8 }], n, s);
    let f = named(&d, "rotor_fault");
    assert_eq!(number(f, "rotor"), 3.0);
    assert_close("onset", number(f, "onset"), 35.0, 0.0, 1.0);
    assert_close("gamma", number(f, "gamma"), 0.8, 0.0, 0.03);
});

both_levels!(battery_sag_clean, battery_sag_vibrating, |n, s| {
    let d = run(&[Effect::BatterySag { v_ref: 16.8, exponent: 1.7 }], n, s);
    let f = named(&d, "battery_sag");
    assert_close("exponent", number(f, "exponent"), 1.7, 0.15, 0.0);
    assert_close("v_ref", number(f, "v_ref"), 16.8, 1e-9, 0.0);
});

both_levels!(ground_effect_clean, ground_effect_vibrating, |n, s| {
    let d = run(&[Effect::GroundEffect { rotor_radius: 0.12 }], n, s);
    assert_close("rotor_radius", number(named(&d, "ground_effect"), "rotor_radius"), 0.12, 0.2, 0.0);
});

both_levels!(com_offset_clean, com_offset_vibrating, |n, s| {
    let d = run(&[Effect::ComOffset { x: 0.01, y: -0.006 }], n, s);
    let f = named(&d, "com_offset");
    assert_close("x", number(f, "x"), 0.01, 0.2, 0.001);
    assert_close("y", number(f, "y"), -0.006, 0.2, 0.001);
});

both_levels!(external_force_clean, external_force_vibrating, |n, s| {
    let d = run(&[Effect::ExternalForce { force: [0.3, -0.2, 0.0], windows: None }], n, s);
    let f = named(&d, "external_force");
    let got = array(f, "force");
    for (g, w) in got.iter().zip([0.3, -0.2, 0.0]) {
        assert_close("force", *g, w, 0.2, 0.03);
    }
});

both_levels!(external_force_windowed_clean, external_force_windowed_vibrating, |n, s| {
    let truth = Effect::ExternalForce { force: [0.4, 0.0, 0.0], windows: Some(vec![[22.0, 34.0]]) };
    let d = run(&[truth], n, s);
    let f = named(&d, "external_force");
    assert_close("force x", array(f, "force")[0], 0.4, 0.2, 0.03);
    let w = f.windows.as_ref().expect("windows");
    assert!(w.iter().any(|w| w[0] < 34.0 && w[1] > 22.0), "{w:?}");
});

both_levels!(mass_clean, mass_vibrating, |n, s| {
    let d = run(&[Effect::Mass { mass: 0.55 }], n, s);
    assert_close("mass", number(named(&d, "mass"), "mass"), 0.55, 0.03, 0.0);
});

both_levels!(inertia_clean, inertia_vibrating, |n, s| {
    let truth = [3.0e-3, 2.2e-3, 4.8e-3];
    let d = run(&[Effect::Inertia { inertia: truth }], n, s);
    let got = array(named(&d, "inertia"), "inertia");
    for i in 0..3 {
        assert_close("inertia", got[i], truth[i], 0.15, 0.0);
    }
});

both_levels!(gyro_bias_clean, gyro_bias_vibrating, |n, s| {
    let truth = [0.01, -0.006, 0.004];
    let d = run(&[Effect::GyroBias { bias: truth }], n, s);
    let got = array(named(&d, "gyro_bias"), "bias");
    for i in 0..3 {
        assert_close("bias", got[i], truth[i], 0.2, 0.002);
    }
});

both_levels!(acc_bias_clean, acc_bias_vibrating, |n, s| {
    let truth = [0.15, -0.1, 0.1];
    let d = run(&[Effect::AccBias { bias: truth }], n, s);
    let got = array(named(&d, "acc_bias"), "bias");
    for i in 0..3 {
        assert_close("bias", got[i], truth[i], 0.0, 0.03);
    }
});

both_levels!(rotor_inertia_clean, rotor_inertia_vibrating, |n, s| {
    let d = run(&[Effect::RotorInertia { j_rotor: 5e-6 }], n, s);
    assert_close("j_rotor", number(named(&d, "rotor_inertia"), "j_rotor"), 5e-6, 0.25, 0.0);
});

both_levels!(rotor_moment_clean, rotor_moment_vibrating, |n, s| {
    let d = run(&[Effect::RotorMoment { kx: 0.004, ky: 0.003 }], n, s);
    let f = named(&d, "rotor_moment");
    assert_close("kx", number(f, "kx"), 0.004, 0.25, 0.0);
    assert_close("ky", number(f, "ky"), 0.003, 0.25, 0.0);
    improved(&d);
});
