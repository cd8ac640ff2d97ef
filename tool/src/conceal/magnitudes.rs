//! Drawing each effect of the catalogue at a realistic magnitude for the drawn vehicle
//! (`../shared/physics/effects.md`; the ranges are listed in `docs/conceal.md`).

use super::vehicle::{quadratic_through, shape_points, sign, uniform, VehicleDraw};
use crate::model::{DragSpec, VehicleModel};
use crate::physics::effects::{Effect, EffectKind, Window};
use crate::sim::noise::Rng;
use crate::sim::unmodelled::{Unmodelled, UnmodelledKind};
use rotormix::rotor::Quadratic;
use rotormix::GRAVITY;
use std::f64::consts::TAU;

/// Reference propeller diameter of the `rotor_inertia` range, m (8").
pub const ROTOR_INERTIA_REFERENCE_DIAMETER: f64 = 0.2;

/// The effect `kind` drawn for vehicle `v` on a flight of `duration` s.
pub fn draw(kind: EffectKind, v: &VehicleDraw, duration: f64, rng: &mut Rng) -> Effect {
    use EffectKind as K;
    let nominal = v.model();
    match kind {
        K::RotorDrag => {
            Effect::RotorDrag { dx: uniform(rng, 0.3, 0.6), dy: uniform(rng, 0.3, 0.6), dz: uniform(rng, 0.0, 0.05) }
        }
        K::BodyDrag => Effect::BodyDrag { cd: uniform(rng, 0.005, 0.01) },
        K::DragTorqueCurve => drag_torque_curve(&nominal, rng),
        K::ThrustCurve => thrust_curve(&nominal, rng),
        K::MotorAsymmetry => {
            let alpha_up = v.alpha_up * uniform(rng, 0.7, 1.0);
            Effect::MotorAsymmetry { alpha_up, alpha_down: alpha_up * uniform(rng, 1.5, 3.0) }
        }
        K::MotorDelay => Effect::MotorDelay { delay: uniform(rng, 0.005, 0.025) },
        K::RotorFitness => {
            let mut fitness = vec![1.0; 4];
            fitness[pick(rng, 4)] = uniform(rng, 0.85, 0.95);
            Effect::RotorFitness { fitness }
        }
        K::RotorFault => Effect::RotorFault {
            rotor: pick(rng, 4) + 1,
            onset: uniform(rng, 0.25, 0.75) * duration,
            gamma: 1.0 - uniform(rng, 0.10, 0.25),
        },
        K::BatterySag => Effect::BatterySag { v_ref: v.v_ref, exponent: uniform(rng, 1.3, 2.0) },
        K::GroundEffect => Effect::GroundEffect { rotor_radius: v.rotor_radius },
        K::ComOffset => {
            let (r, a) = (uniform(rng, 0.005, 0.015), uniform(rng, 0.0, TAU));
            Effect::ComOffset { x: r * a.cos(), y: r * a.sin() }
        }
        K::ExternalForce => {
            let (f, a) = (uniform(rng, 0.05, 0.15) * v.mass * GRAVITY, uniform(rng, 0.0, TAU));
            let fz = uniform(rng, -0.02, 0.02) * v.mass * GRAVITY;
            let windows = (rng.uniform() < 0.5).then(|| force_windows(duration, rng));
            Effect::ExternalForce { force: [f * a.cos(), f * a.sin(), fz], windows }
        }
        K::Mass => Effect::Mass { mass: v.mass * (1.0 + uniform(rng, 0.02, 0.15)) },
        K::Inertia => inertia(v.inertia, rng),
        K::GyroBias => Effect::GyroBias { bias: [0; 3].map(|_| sign(rng) * uniform(rng, 0.002, 0.02)) },
        K::AccBias => Effect::AccBias { bias: [0; 3].map(|_| sign(rng) * uniform(rng, 0.05, 0.3)) },
        K::RotorInertia => {
            // J_r ∝ m_prop D² with m_prop ∝ D²: the effects table's range holds for 8" propellers.
            let scale = ((2.0 * v.rotor_radius) / ROTOR_INERTIA_REFERENCE_DIAMETER).powi(4).clamp(0.1, 1.5);
            Effect::RotorInertia { j_rotor: uniform(rng, 1e-5, 5e-5) * scale }
        }
        K::RotorMoment => {
            // effects.md: 0.5–3e-4 N m s/m at 30–70 g, 0.002–0.01 at 0.5–1.3 kg, i.e. about
            // 7e-4–2e-2 N m s/m per kg of vehicle over both classes; drawn within 3e-3–8e-3.
            let per_kg = [0; 2].map(|_| uniform(rng, ROTOR_MOMENT_PER_KG[0], ROTOR_MOMENT_PER_KG[1]));
            Effect::RotorMoment { kx: per_kg[0] * v.mass, ky: per_kg[1] * v.mass }
        }
        // Not physics: what the diagnosis writes for structure outside the catalogue. The
        // generator's un-catalogued physics is drawn by `draw_unmodelled`.
        K::Discovered => Effect::Discovered { terms: Vec::new() },
    }
}

/// The un-catalogued physics `kinds` drawn at realistic magnitudes (`docs/conceal.md`): axial
/// inflow k in 0.04–0.08 s/m (4–8 % of thrust per m/s of climb along the thrust axis), rate
/// damping 1–2.5 1/s about x and y and 0.3–1 1/s about z. Draws nothing when `kinds` is empty
/// (so the cases without them are unchanged).
pub fn draw_unmodelled(kinds: &[UnmodelledKind], rng: &mut Rng) -> Unmodelled {
    let mut u = Unmodelled::default();
    for k in kinds {
        match k {
            UnmodelledKind::AxialInflow => u.axial_inflow = uniform(rng, 0.04, 0.08),
            UnmodelledKind::RateDamping => {
                u.rate_damping = [uniform(rng, 1.0, 2.5), uniform(rng, 1.0, 2.5), uniform(rng, 0.3, 1.0)]
            }
        }
    }
    u
}

/// The drawn `rotor_moment` coefficients per kg of vehicle mass, N m s/m/kg.
const ROTOR_MOMENT_PER_KG: [f64; 2] = [3e-3, 8e-3];

fn pick(rng: &mut Rng, n: usize) -> usize {
    ((rng.uniform() * n as f64) as usize).min(n - 1)
}

/// One or two windows of 6–15 s within [5 s, duration − 5 s], not overlapping.
fn force_windows(duration: f64, rng: &mut Rng) -> Vec<Window> {
    let count = if rng.uniform() < 0.5 { 1 } else { 2 };
    let span = (duration - 10.0) / count as f64;
    (0..count)
        .map(|k| {
            let length = uniform(rng, 6.0, 15.0).min(0.8 * span);
            let start = 5.0 + k as f64 * span + uniform(rng, 0.0, span - length);
            [start, start + length]
        })
        .collect()
}

fn inertia(j: [f64; 3], rng: &mut Rng) -> Effect {
    loop {
        let t = j.map(|x| x * (1.0 + sign(rng) * uniform(rng, 0.1, 0.3)));
        if t[0] < t[1] + t[2] && t[1] < t[0] + t[2] && t[2] < t[0] + t[1] {
            return Effect::Inertia { inertia: t };
        }
    }
}

fn valid_with(nominal: &VehicleModel, e: &Effect) -> bool {
    let mut m = nominal.clone();
    m.effects = vec![e.clone()];
    m.effective().vehicle().is_ok()
}

/// A thrust map that departs from the nominal one by ±5–15 % at 20 % and at 100 % of the command
/// range (independent signs: U or S shapes) and by at most ±2 % at 55 %, and that increases over
/// the whole command range, as a rotor's thrust does (a quadratic's least slope is at an end of
/// the range).
fn thrust_curve(nominal: &VehicleModel, rng: &mut Rng) -> Effect {
    let f = Quadratic::from_array(nominal.motor.thrust);
    let u = shape_points([nominal.motor.u_min, nominal.motor.u_max]);
    for _ in 0..100 {
        let e = [sign(rng) * uniform(rng, 0.05, 0.15), uniform(rng, -0.02, 0.02), sign(rng) * uniform(rng, 0.05, 0.15)];
        let thrust = quadratic_through([0, 1, 2].map(|i| (u[i], f.eval(u[i]) * (1.0 + e[i]))));
        let effect = Effect::ThrustCurve { thrust };
        let t = Quadratic::from_array(thrust);
        let increasing = t.slope(nominal.motor.u_min) > 0.0 && t.slope(nominal.motor.u_max) > 0.0;
        if t.eval(nominal.motor.u_min) >= 0.0 && increasing && valid_with(nominal, &effect) {
            return effect;
        }
    }
    // Always reachable: a uniform scale of the map.
    Effect::ThrustCurve { thrust: nominal.motor.thrust.map(|k| k * 0.9) }
}

/// A drag-torque map whose κ = τ/f varies by 8–15 % more over the range than the nominal's.
fn drag_torque_curve(nominal: &VehicleModel, rng: &mut Rng) -> Effect {
    let f = Quadratic::from_array(nominal.motor.thrust);
    let tau = |u: f64| match nominal.motor.drag {
        DragSpec::Torque(t) => Quadratic::from_array(t).eval(u),
        DragSpec::Kappa(k) => k * f.eval(u),
    };
    let u = shape_points([nominal.motor.u_min, nominal.motor.u_max]);
    for _ in 0..100 {
        let spread = sign(rng) * uniform(rng, 0.08, 0.15);
        let v = [-spread / 2.0, uniform(rng, -0.02, 0.02), spread / 2.0];
        let torque = quadratic_through([0, 1, 2].map(|i| (u[i], tau(u[i]) * (1.0 + v[i]))));
        let effect = Effect::DragTorqueCurve { torque };
        if valid_with(nominal, &effect) {
            return effect;
        }
    }
    // Never reached for the drawn vehicles: κ f(u) with κ at mid-range, 10 % higher.
    let k = tau(u[1]) / f.eval(u[1]);
    Effect::DragTorqueCurve { torque: nominal.motor.thrust.map(|c| 1.1 * k * c) }
}
