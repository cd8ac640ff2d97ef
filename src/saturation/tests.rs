//! Tests of Algorithm 1: a hand-computed walk-through and property tests against an independent
//! oracle (the line of thrusts that meet roll, pitch and collective thrust, computed here from a
//! general 4×4 inverse rather than from the airframe's precomputed split).

use super::*;
use crate::mixer::{IterativeMixer, OneShotMixer};
use crate::reference;
use crate::rotor::{DragTorqueMap, Quadratic, RotorModel};
use approx::assert_relative_eq;
use nalgebra::{Vector3, Vector4};
use proptest::prelude::*;

const EPS: f64 = 1e-9;

/// A quad X with constant κ = 0.016 m and the Fig. 9 thrust limits 0.8 N and 1.6 N.
fn fig9_constant_kappa() -> (Airframe<f64>, RotorSet<f64>) {
    let model = RotorModel::new(Quadratic::new(0.5, 1.1, 1.2), DragTorqueMap::ConstantKappa(0.016), -1.0, 1.0)
        .unwrap()
        .with_thrust_limits(0.8, 1.6)
        .unwrap();
    (Airframe::quad_x(0.17).unwrap(), RotorSet::uniform(model))
}

#[test]
fn yaw_gives_way_first_hand_computed() {
    // Hover thrust m g / 4 = 1.2336 N per rotor; a yaw torque of 0.05 N m needs ±0.05/(4κ) = ±0.78125 N.
    let (frame, rotors) = fig9_constant_kappa();
    let hover = 0.503 * crate::GRAVITY;
    let desired = Wrench::new(Vector3::new(0.0, 0.0, 0.05), hover);
    let mix = OneShotMixer::new(&frame, 0.016).unwrap().solve(&frame, &desired);
    assert_relative_eq!(mix.thrusts[0], hover / 4.0 + 0.78125, epsilon = 1e-12);
    let out = Saturation::prioritizing(0.01).unwrap().apply(&frame, &rotors, &desired, &mix);
    // Rotor 1 (the first of the two most violating) is set to 1.6 N; λ = 1.6 − F/4, η_z = 4 κ λ.
    let lambda = 1.6 - hover / 4.0;
    let expected = [1.6, hover / 4.0 - lambda, 1.6, hover / 4.0 - lambda];
    for i in 0..4 {
        assert_relative_eq!(out.thrusts[i], expected[i], epsilon = 1e-12);
    }
    assert_eq!(out.stages, Stages(Stages::YAW));
    assert_relative_eq!(out.achieved.torque.z, 4.0 * 0.016 * lambda, epsilon = 1e-12);
    assert_relative_eq!(out.achieved.collective_thrust, hover, epsilon = 1e-12);
}

#[test]
fn assured_yaw_torque_then_collective_thrust_hand_computed() {
    // A large roll torque leaves no room for yaw: the assured 0.01 N m is imposed, the thrusts then
    // exceed 1.6 N on one side only, and collective thrust gives way by an equal shift.
    let (frame, rotors) = fig9_constant_kappa();
    let a = 0.17 * core::f64::consts::FRAC_1_SQRT_2;
    let desired = Wrench::new(Vector3::new(4.0 * a * 0.2, 0.0, 0.02), 6.0);
    let mix = OneShotMixer::new(&frame, 0.016).unwrap().solve(&frame, &desired);
    let out = Saturation::prioritizing(0.01).unwrap().apply(&frame, &rotors, &desired, &mix);
    assert!(out.stages.has(Stages::YAW) && out.stages.has(Stages::ASSURED_YAW));
    assert!(out.stages.has(Stages::COLLECTIVE_THRUST) && !out.stages.has(Stages::CLIPPING));
    assert_relative_eq!(out.achieved.torque.x, desired.torque.x, epsilon = 1e-12);
    assert_relative_eq!(out.achieved.torque.z, 0.01, epsilon = 1e-12);
    assert!(out.achieved.collective_thrust < desired.collective_thrust);
    assert_relative_eq!(out.thrusts.iter().cloned().fold(f64::MIN, f64::max), 1.6, epsilon = 1e-12);
}

#[test]
fn clipping_acts_alone_in_clipping_mode() {
    let (frame, rotors) = fig9_constant_kappa();
    let desired = Wrench::new(Vector3::new(0.0, 0.0, 0.05), 0.503 * crate::GRAVITY);
    let mix = OneShotMixer::new(&frame, 0.016).unwrap().solve(&frame, &desired);
    let out = Saturation::Clipping.apply(&frame, &rotors, &desired, &mix);
    assert_eq!(out.stages, Stages(Stages::CLIPPING));
    assert_eq!(out.thrusts[0], 1.6);
    assert_eq!(out.thrusts[1], 0.8);
}

#[test]
fn nan_thrusts_are_clipped_to_the_lower_limit() {
    let (_, rotors) = fig9_constant_kappa();
    let (out, acted) = thrust_clipping(&rotors, &[f64::NAN, 1.0, 1.0, 1.0]);
    assert!(acted);
    assert_eq!(out[0], 0.8);
}

#[test]
fn negative_assured_yaw_torque_is_rejected() {
    assert_eq!(Saturation::prioritizing(-0.01_f64), Err(Error::InvalidAssuredYawTorque));
    assert_eq!(Saturation::prioritizing(f64::NAN), Err(Error::NonFiniteParameter));
}

/// The oracle: with κ fixed, the thrusts meeting the desired roll, pitch and collective thrust form
/// the line p + λ n (from A(κ)⁻¹ at two yaw torques); returns p, n and the feasible λ interval.
struct Line {
    p: [f64; 4],
    n: [f64; 4],
    lo: f64,
    hi: f64,
}

fn oracle(frame: &Airframe<f64>, rotors: &RotorSet<f64>, w: &Wrench<f64>, kappa: &[f64; 4]) -> Line {
    let inv = frame.allocation(kappa).try_inverse().unwrap();
    let solve = |yaw: f64| inv * Vector4::new(w.torque.x, w.torque.y, yaw, w.collective_thrust);
    let p0 = solve(0.0);
    let n = solve(1.0) - p0; // thrust change per N m of yaw
    let (mut lo, mut hi) = (f64::NEG_INFINITY, f64::INFINITY);
    for i in 0..4 {
        let (a, b) = ((rotors.lower()[i] - p0[i]) / n[i], (rotors.upper()[i] - p0[i]) / n[i]);
        lo = lo.max(a.min(b));
        hi = hi.min(a.max(b));
    }
    Line { p: [p0[0], p0[1], p0[2], p0[3]], n: [n[0], n[1], n[2], n[3]], lo, hi }
}

fn setup(gamma: [f64; 4], f_lo: f64, f_hi: f64) -> (Airframe<f64>, RotorSet<f64>) {
    let model = reference::paper_rotor_model::<f64>().unwrap().with_thrust_limits(f_lo, f_hi).unwrap();
    (Airframe::quad_x(0.17).unwrap(), RotorSet::new(model, gamma).unwrap())
}

/// Whether some thrust violates its limits by more than [`RotorSet::limit_tolerance`] (what a stage
/// of Algorithm 1 acts on).
fn saturated_beyond_rounding(rotors: &RotorSet<f64>, f: &[f64; 4]) -> bool {
    let tol = rotors.limit_tolerance();
    (0..4).any(|i| f[i] < rotors.lower()[i] - tol[i] || f[i] > rotors.upper()[i] + tol[i])
}

fn inside(rotors: &RotorSet<f64>, f: &[f64; 4]) -> bool {
    (0..4).all(|i| f[i] >= rotors.lower()[i] - EPS && f[i] <= rotors.upper()[i] + EPS)
}

prop_compose! {
    /// Random limits, fitness factors and mixer inputs, about half of them saturating.
    fn case()(gamma in prop::array::uniform4(0.8f64..1.1), f_lo in 0.6f64..1.0, f_hi in 1.3f64..2.8,
              tx in -0.3f64..0.3, ty in -0.3f64..0.3, tz in -0.06f64..0.06, thrust in 2.0f64..10.0,
              assured in 0.0f64..0.02)
        -> ([f64; 4], f64, f64, Wrench<f64>, f64) {
        (gamma, f_lo, f_hi, Wrench::new(Vector3::new(tx, ty, tz), thrust), assured)
    }
}

prop_compose! {
    /// Saturating cases where roll and pitch are moderate and the yaw torque asks too much.
    fn yaw_heavy()(gamma in prop::array::uniform4(0.85f64..1.05), f_lo in 0.6f64..0.9, f_hi in 1.5f64..2.8,
                   tx in -0.1f64..0.1, ty in -0.1f64..0.1, tz in prop_oneof![-0.12f64..-0.02, 0.02f64..0.12],
                   thrust in 3.5f64..8.0, assured in 0.0f64..0.015)
        -> ([f64; 4], f64, f64, Wrench<f64>, f64) {
        (gamma, f_lo, f_hi, Wrench::new(Vector3::new(tx, ty, tz), thrust), assured)
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 2000, max_global_rejects: 20_000, ..ProptestConfig::default() })]

    #[test]
    fn outputs_always_inside_each_rotors_limits((gamma, f_lo, f_hi, w, assured) in case()) {
        let (frame, rotors) = setup(gamma, f_lo, f_hi);
        let mix = IterativeMixer::default().solve(&frame, &rotors, &w);
        for sat in [Saturation::prioritizing(assured).unwrap(), Saturation::Clipping] {
            let out = sat.apply(&frame, &rotors, &w, &mix);
            prop_assert!(inside(&rotors, &out.thrusts), "{:?}", out);
        }
    }

    #[test]
    fn feasible_mixes_pass_unchanged((gamma, f_lo, f_hi, w, assured) in case()) {
        let (frame, rotors) = setup(gamma, f_lo, f_hi);
        let mix = IterativeMixer::default().solve(&frame, &rotors, &w);
        let out = Saturation::prioritizing(assured).unwrap().apply(&frame, &rotors, &w, &mix);
        if !rotors.saturated(&mix.thrusts) {
            prop_assert!(out.stages.none());
            prop_assert_eq!(out.thrusts, mix.thrusts);
        }
    }

    /// Whenever roll, pitch and collective thrust are feasible with a yaw torque at least as large
    /// as the assured one (in the desired direction), they are met exactly, only yaw gives way, and
    /// the assured yaw torque is met.
    #[test]
    fn only_yaw_gives_way_when_roll_pitch_thrust_are_feasible((gamma, f_lo, f_hi, w, assured) in yaw_heavy()) {
        let (frame, rotors) = setup(gamma, f_lo, f_hi);
        let mix = IterativeMixer::default().solve(&frame, &rotors, &w);
        // Saturated beyond rounding: a violation within `limit_tolerance` is clamped without a stage.
        prop_assume!(saturated_beyond_rounding(&rotors, &mix.thrusts) && w.torque.z.abs() > assured);
        let line = oracle(&frame, &rotors, &w, &mix.kappa);
        prop_assume!(line.lo <= line.hi - 1e-9);
        // Yaw torque is the λ of the oracle's line itself; the best yaw in the desired direction:
        let s = w.torque.z.signum();
        let best = if s > 0.0 { line.hi } else { line.lo };
        prop_assume!(s * best >= assured + 1e-9);
        let out = Saturation::prioritizing(assured).unwrap().apply(&frame, &rotors, &w, &mix);
        prop_assert_eq!(out.stages, Stages(Stages::YAW));
        let a = &out.achieved;
        prop_assert!((a.torque.x - w.torque.x).abs() < EPS && (a.torque.y - w.torque.y).abs() < EPS);
        prop_assert!((a.collective_thrust - w.collective_thrust).abs() < EPS);
        prop_assert!(s * a.torque.z >= assured - EPS, "yaw {} assured {}", a.torque.z, assured);
        // The thrusts lie on the oracle's line.
        let lambda = a.torque.z;
        for i in 0..4 {
            prop_assert!((out.thrusts[i] - (line.p[i] + lambda * line.n[i])).abs() < 1e-7);
        }
    }

    /// Collective thrust gives way before roll and pitch, and clipping acts only when no equal
    /// shift of the thrusts left by the yaw stage fits inside the limits.
    #[test]
    fn clipping_is_the_last_resort((gamma, f_lo, f_hi, w, assured) in case()) {
        let (frame, rotors) = setup(gamma, f_lo, f_hi);
        let mix = IterativeMixer::default().solve(&frame, &rotors, &w);
        let after_yaw = yaw_torque_saturation(&frame, &rotors, w.torque.z, assured, &mix).map_or(mix.thrusts, |r| r.0);
        let above = (0..4).map(|i| after_yaw[i] - rotors.upper()[i]).fold(f64::NEG_INFINITY, f64::max);
        let below = (0..4).map(|i| after_yaw[i] - rotors.lower()[i]).fold(f64::INFINITY, f64::min);
        let out = Saturation::prioritizing(assured).unwrap().apply(&frame, &rotors, &w, &mix);
        // Decided away from the rounding slack of the implementation (1e-6 of the limit).
        prop_assume!((above - below).abs() > 1e-5);
        let shift_fits = above <= below;
        let saturated = (0..4).any(|i| after_yaw[i] > rotors.upper()[i] + 1e-5 || after_yaw[i] < rotors.lower()[i] - 1e-5);
        prop_assume!(saturated || !rotors.saturated(&after_yaw));
        prop_assert_eq!(out.stages.has(Stages::CLIPPING), !shift_fits && saturated);
        if !out.stages.has(Stages::CLIPPING) {
            let a = &out.achieved;
            prop_assert!((a.torque.x - w.torque.x).abs() < EPS && (a.torque.y - w.torque.y).abs() < EPS);
        }
    }
}

/// On scalar lanes the violation scan, its λ and shift, and the clipping run rotor by rotor with
/// branches; they give the lane forms' results bit for bit (here in f32, where the lane forms
/// are SSE on x86-64): every combination of thrusts inside, within rounding of, beyond and far
/// beyond each limit, equal violations, ±∞, NaN and ±0, for fitness factors that differ per rotor
/// and a zero lower limit.
#[test]
fn rotor_by_rotor_paths_are_the_lane_paths() {
    let model = reference::paper_rotor_model::<f32>().unwrap();
    let frame = Airframe::quad_x(0.17_f32).unwrap();
    // A zero lower limit too (the comparison's linear rotor): −0 and +0 thrusts at it.
    let from_zero =
        RotorModel::new(Quadratic::new(0.0_f32, 1.0, 0.0), DragTorqueMap::ConstantKappa(0.05), 0.0, 1.0).unwrap();
    for rotors in [
        RotorSet::uniform(model.with_thrust_limits(0.8, 1.6).unwrap()),
        RotorSet::new(model, [1.0, 0.9, 0.8, 1.1]).unwrap(),
        RotorSet::new(from_zero, [1.0, 0.9, 0.8, 1.1]).unwrap(),
    ] {
        let (lo, hi, tol) = (*rotors.lower(), *rotors.upper(), *rotors.limit_tolerance());
        let candidates = |i: usize| {
            [
                0.5 * (lo[i] + hi[i]),
                lo[i],
                hi[i],
                lo[i] - 0.5 * tol[i],
                hi[i] + 3.0 * tol[i],
                lo[i] - 0.25,
                hi[i] + 0.25,
                hi[i] + 0.5,
                f32::NAN,
                f32::INFINITY,
                f32::NEG_INFINITY,
                0.0,
                -0.0,
            ]
        };
        let fp = [1.1_f32, 1.3, 0.9, 1.2];
        let n = candidates(0).len();
        for code in 0..n.pow(4) {
            let f: [f32; 4] = core::array::from_fn(|i| candidates(i)[code / n.pow(i as u32) % n]);
            let l = <f32 as Real>::X4::load;
            let lanes = violations(&rotors, l(&f));
            let inv_null = *frame.inv_null();
            let s = scan(&rotors, &f, |i, limit| (limit - fp[i]) * inv_null[i]);
            assert_eq!(s.most > 0.0, lanes.any, "{f:?}");
            assert_eq!((s.upper, s.lower), (lanes.upper, lanes.lower), "{f:?}");
            if lanes.any {
                let worst = <f32 as Real>::X4::index(lanes.worst);
                assert_eq!(s.worst, worst, "{f:?}");
                assert_eq!(s.limit.to_bits(), lanes.limit.store()[worst].to_bits(), "{f:?}");
                let lambda = ((lanes.limit - l(&fp)) * l(frame.inv_null())).broadcast(lanes.worst);
                assert_eq!([s.value.to_bits(); 4], lambda.store().map(f32::to_bits), "{f:?}");
            }
            let (clipped, acted) = clip_rotor_by_rotor(&rotors, &f);
            let clipped_lanes = l(&f).clamp(l(&lo), l(&hi)).store();
            let acted_lanes = (l(&clipped_lanes) - l(&f)).abs().le_bits(l(&tol)) != 0b1111;
            assert_eq!(clipped.map(f32::to_bits), clipped_lanes.map(f32::to_bits), "{f:?}");
            assert_eq!(acted, acted_lanes, "{f:?}");
        }
    }
}
