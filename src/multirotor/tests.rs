//! Unit tests of the N-rotor allocation; the property tests against an independent solver are in
//! `tests/multirotor.rs`.

use super::*;
use crate::mixer::IterativeMixer;
use crate::reference;
use approx::assert_relative_eq;

fn frame(p: Preset) -> Multirotor<f64> {
    Multirotor::preset(p, 0.17, reference::paper_rotor_model().unwrap()).unwrap()
}

#[test]
fn quad_x_preset_is_eq_1_and_matches_the_quad_mixer_unsaturated() {
    let v = reference::paper_quadrotor::<f64>().unwrap();
    let q = frame(Preset::QuadX);
    for i in 0..4 {
        let [x, y] = q.position(i).unwrap();
        assert_relative_eq!(x, v.airframe.positions()[i][0], epsilon = 1e-15);
        assert_relative_eq!(y, v.airframe.positions()[i][1], epsilon = 1e-15);
        assert_eq!(q.directions()[i], v.airframe.directions()[i]);
    }
    let w = Wrench::new(Vector3::new(0.05, -0.03, 0.004), 5.2);
    let quad = IterativeMixer::new(3).unwrap().solve(&v.airframe, &v.rotors, &w);
    let out = MultirotorAllocator::default().allocate(&q, &w).unwrap();
    assert!(out.gave_way.none() && out.unreachable.none(), "{out:?}");
    assert_eq!(out.mixer_iterations, 3);
    for i in 0..4 {
        assert_relative_eq!(out.thrusts[i], quad.thrusts[i], epsilon = 1e-9);
    }
}

/// A rotor whose idle command gives zero thrust: f(u) = 2u² + 2u N on [0, 1] (4 N at full command),
/// τ(u) = 0.04u² + 0.03u N m, so κ rises from 0.015 m to 0.0175 m.
fn zero_idle_model() -> RotorModel<f64> {
    use crate::rotor::{DragTorqueMap, Quadratic};
    RotorModel::new(Quadratic::new(2.0, 2.0, 0.0), DragTorqueMap::Polynomial(Quadratic::new(0.04, 0.03, 0.0)), 0.0, 1.0)
        .unwrap()
}

#[test]
fn hexa_hovers_on_equal_thrusts_and_a_failed_rotor_idles() {
    let mut h = frame(Preset::HexaX);
    let w = Wrench::new(Vector3::zeros(), 7.2);
    let out = MultirotorAllocator::default().allocate(&h, &w).unwrap();
    for i in 0..6 {
        assert_relative_eq!(out.thrusts[i], 1.2, epsilon = 1e-12);
    }
    h.set_failed(2, true).unwrap();
    let out = MultirotorAllocator::default().allocate(&h, &w).unwrap();
    assert_eq!(out.thrusts[2], 0.0);
    assert_eq!(out.commands[2], -1.0);
    // The alternating hexa keeps roll, pitch and thrust without rotor 3; yaw may give way.
    assert_relative_eq!(out.allocated.collective_thrust, 7.2, epsilon = 1e-9);
    assert!(out.allocated.torque.xy().norm() < 1e-9, "{:?}", out.allocated);
    assert!(Axes(out.gave_way.0 & !Axes::YAW).none(), "{out:?}");
}

#[test]
fn quad_with_a_failed_rotor_drops_yaw_as_unreachable() {
    let mut q = Multirotor::preset(Preset::QuadX, 0.17, zero_idle_model()).unwrap();
    q.set_failed(0, true).unwrap();
    let w = Wrench::new(Vector3::new(0.0, 0.0, 0.01), 2.0);
    let out = MultirotorAllocator::default().allocate(&q, &w).unwrap();
    assert_eq!(out.unreachable, Axes(Axes::YAW));
    assert!(out.gave_way.has(Axes::YAW));
    // Roll and pitch balanced by rotors 2 and 4 alone, rotor 3 at zero (f3 = 0 is forced by eq. 1).
    assert!(out.allocated.torque.xy().norm() < 1e-9);
    assert_relative_eq!(out.allocated.collective_thrust, 2.0, epsilon = 1e-9);
    assert_relative_eq!(out.thrusts[2], 0.0, epsilon = 1e-9);
}

#[test]
fn saturated_yaw_gives_way_first() {
    let h = frame(Preset::HexaX);
    let w = Wrench::new(Vector3::new(0.0, 0.0, 0.3), 7.2);
    let out = MultirotorAllocator::default().allocate(&h, &w).unwrap();
    assert!(out.converged);
    assert_eq!(out.gave_way, Axes(Axes::YAW), "{out:?}");
    assert!(out.allocated.torque.z > 0.0 && out.allocated.torque.z < 0.3);
    for i in 0..6 {
        assert!(out.thrusts[i] >= h.lower()[i] && out.thrusts[i] <= h.upper()[i]);
    }
}

#[test]
fn bad_input_is_refused() {
    let mut h = frame(Preset::HexaX);
    let nan = Wrench::new(Vector3::new(f64::NAN, 0.0, 0.0), 1.0);
    assert_eq!(MultirotorAllocator::default().allocate(&h, &nan), Err(Error::NonFiniteInput));
    assert_eq!(h.set_failed(6, true), Err(Error::InvalidRotor));
    assert_eq!(h.set_fitness(0, 2.5), Err(Error::InvalidFitness));
    assert_eq!(h.set_fitness(0, f64::NAN), Err(Error::NonFiniteParameter));
    assert_eq!(MultirotorAllocator::new(0), Err(Error::InvalidIterations));
    let m = reference::paper_rotor_model::<f64>().unwrap();
    assert_eq!(Multirotor::new(&[[0.1, 0.0]; 3], &[1.0; 3], m), Err(Error::InvalidRotor));
    let line: [[f64; 2]; 6] = core::array::from_fn(|i| [0.1 * i as f64 - 0.25, 0.0]);
    assert_eq!(Multirotor::new(&line, &[1.0, -1.0, 1.0, -1.0, 1.0, -1.0], m), Err(Error::InvalidGeometry));
    let p: [[f64; 2]; 6] = core::array::from_fn(|i| h.position(i).unwrap());
    assert_eq!(Multirotor::new(&p, &[1.0; 6], m), Err(Error::InvalidGeometry));
}

#[test]
fn every_preset_builds_in_f32_and_f64() {
    for p in Preset::ALL {
        let f = frame(p);
        assert_eq!(f.len(), p.rotors());
        let m32 = reference::paper_rotor_model::<f32>().unwrap();
        assert!(Multirotor::preset(p, 0.17f32, m32).is_ok(), "{p:?}");
    }
}

/// The lane forms of κ (eq. 5s, 5f or 5) and of the commands (eq. 3 inverted) give the scalar
/// model's values bit for bit, rotor by rotor, for every fit form, fitness and failed rotor.
fn lanes_match_the_scalar_model<T: crate::Real>(model: RotorModel<T>) {
    let mut h = Multirotor::preset(Preset::OctoX, T::lit(0.17), model).unwrap();
    h.set_fitness(1, T::lit(0.8)).unwrap();
    h.set_fitness(4, T::lit(1.3)).unwrap();
    h.set_failed(6, true).unwrap();
    let (lo, hi) = (model.thrust_min(), model.thrust_max());
    for step in 0..=40 {
        // From below the lower limit to beyond the upper one, each rotor at a different thrust.
        let thrusts: PerRotor<T> = core::array::from_fn(|i| {
            let x = T::lit(((step * 7 + i * 3) % 41) as f64 / 40.0 * 1.2 - 0.1);
            lo + (hi - lo) * x
        });
        let (kappa, commands) = (h.kappa(&thrusts), h.commands(&thrusts));
        for i in 0..MAX_ROTORS {
            let (want_k, want_u) = if h.working(i) {
                let f = thrusts[i] / h.fitness()[i];
                (model.fitted_kappa(f), model.command(f))
            } else {
                (T::zero(), model.command_range().0)
            };
            assert!(kappa[i] == want_k && commands[i] == want_u, "rotor {i}: {:?} {:?}", kappa[i], commands[i]);
        }
    }
}

#[test]
fn lane_kappa_and_commands_are_the_scalar_ones() {
    use crate::rotor::{DragTorqueMap, Quadratic};
    lanes_match_the_scalar_model(reference::paper_rotor_model::<f32>().unwrap());
    lanes_match_the_scalar_model(reference::paper_rotor_model::<f64>().unwrap());
    lanes_match_the_scalar_model(zero_idle_model());
    // κ linear and cubic in f (the polynomial forms of the fit, eq. 5f).
    for thrust in [Quadratic::new(0.0, 1.0, 0.0), Quadratic::new(0.02, 1.0, 0.0)] {
        let m = RotorModel::new(thrust, DragTorqueMap::Polynomial(Quadratic::new(0.01, 0.045, 0.0)), 0.0, 1.0).unwrap();
        assert!(matches!(m.kappa_fit().form(), crate::rotor::kappa::KappaForm::Polynomial { .. }));
        lanes_match_the_scalar_model(m);
    }
    let linear = Quadratic::new(0.0, 2.0, 1.0);
    for torque in [DragTorqueMap::ConstantKappa(0.016), DragTorqueMap::Polynomial(Quadratic::new(0.04, 0.03, 0.01))] {
        lanes_match_the_scalar_model(RotorModel::new(linear, torque, 0.0, 1.0).unwrap());
        lanes_match_the_scalar_model(RotorModel::new(Quadratic::new(2.0, -0.5, 1.0), torque, 0.2, 1.0).unwrap());
    }
}
