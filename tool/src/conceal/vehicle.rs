//! The random vehicle of a case: a quad X drawn from realistic ranges (see `docs/conceal.md`), with
//! the plant options (rotor speed constant, battery) that go with it.

use crate::model::{DragSpec, Geometry, MotorSpec, VehicleModel};
use crate::sim::battery::BatteryParams;
use crate::sim::noise::Rng;
use rotormix::rotor::Quadratic;
use rotormix::GRAVITY;
use serde::{Deserialize, Serialize};
use std::f64::consts::TAU;

/// Uniform in [lo, hi).
pub(crate) fn uniform(rng: &mut Rng, lo: f64, hi: f64) -> f64 {
    lo + (hi - lo) * rng.uniform()
}

/// +1 or −1 with equal probability.
pub(crate) fn sign(rng: &mut Rng) -> f64 {
    if rng.uniform() < 0.5 {
        -1.0
    } else {
        1.0
    }
}

/// Air density, kg/m³.
const RHO: f64 = 1.2;

/// The drawn vehicle: everything in the nominal model plus what the model file does not carry.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct VehicleDraw {
    /// kg
    pub mass: f64,
    /// m
    pub arm_length: f64,
    /// Maximum total thrust over weight.
    pub thrust_to_weight: f64,
    /// Propeller radius, m.
    pub rotor_radius: f64,
    /// Thrust coefficient C_T of f = C_T ρ n² D⁴ (n in rev/s).
    pub thrust_coefficient: f64,
    /// k_F of f = k_F Ω², N/(rad/s)² (the plant's rotor-speed constant).
    pub k_f: f64,
    /// The command range [u_min, u_max].
    pub command_range: [f64; 2],
    /// Thrust map [k2, k1, k0], N.
    pub thrust: [f64; 3],
    /// Constant drag-torque coefficient κ, m, when the nominal uses one.
    pub kappa: Option<f64>,
    /// Drag-torque polynomial [k2, k1, k0], N m, when the nominal uses one.
    pub torque: Option<[f64; 3]>,
    /// s
    pub alpha_up: f64,
    /// s
    pub alpha_down: f64,
    /// Diagonal inertia, kg m².
    pub inertia: [f64; 3],
    /// LiPo cells of the pack.
    pub cells: u32,
    /// Full pack voltage (the nominal model's `v_ref`), V.
    pub v_ref: f64,
    /// Pack capacity, A s.
    pub capacity_as: f64,
    /// Battery current per N^1.5 of Σ f_i^1.5, A/N^1.5.
    pub current_per_thrust15: f64,
    /// Internal resistance, Ω.
    pub internal_resistance: f64,
    /// Current drawn in hover, A.
    pub hover_current: f64,
}

impl VehicleDraw {
    /// The nominal model (no effects).
    pub fn model(&self) -> VehicleModel {
        VehicleModel {
            mass: self.mass,
            inertia: self.inertia,
            motor: MotorSpec {
                thrust: self.thrust,
                drag: match (self.torque, self.kappa) {
                    (Some(t), _) => DragSpec::Torque(t),
                    (None, k) => DragSpec::Kappa(k.unwrap_or(0.015)),
                },
                alpha_up: self.alpha_up,
                alpha_down: self.alpha_down,
                u_min: self.command_range[0],
                u_max: self.command_range[1],
                fitness: None,
                v_ref: Some(self.v_ref),
            },
            geometry: Geometry::ArmLength(self.arm_length),
            effects: Vec::new(),
        }
    }

    /// The battery of the plant.
    pub fn battery(&self) -> BatteryParams {
        BatteryParams {
            cells: self.cells,
            capacity_as: self.capacity_as,
            current_per_thrust15: self.current_per_thrust15,
            internal_resistance: self.internal_resistance,
        }
    }

    /// Hover thrust per rotor, N.
    pub fn hover_thrust(&self) -> f64 {
        self.mass * GRAVITY / 4.0
    }

    /// Idle thrust per rotor, f(u_min) (at least 0), N.
    pub fn idle_thrust(&self) -> f64 {
        Quadratic::from_array(self.thrust).eval(self.command_range[0]).max(0.0)
    }

    /// Largest thrust per rotor, N.
    pub fn max_thrust(&self) -> f64 {
        Quadratic::from_array(self.thrust).eval(self.command_range[1])
    }
}

/// A quadratic through three points (u_i, y_i), as [k2, k1, k0].
pub(crate) fn quadratic_through(p: [(f64, f64); 3]) -> [f64; 3] {
    let [(x0, y0), (x1, y1), (x2, y2)] = p;
    let d0 = y0 / ((x0 - x1) * (x0 - x2));
    let d1 = y1 / ((x1 - x0) * (x1 - x2));
    let d2 = y2 / ((x2 - x0) * (x2 - x1));
    let k2 = d0 + d1 + d2;
    let k1 = -(d0 * (x1 + x2) + d1 * (x0 + x2) + d2 * (x0 + x1));
    let k0 = d0 * x1 * x2 + d1 * x0 * x2 + d2 * x0 * x1;
    [k2, k1, k0]
}

/// Three commands across the range where curve shapes are pinned: 20 %, 55 % and 100 % of it.
pub(crate) fn shape_points(range: [f64; 2]) -> [f64; 3] {
    let span = range[1] - range[0];
    [range[0] + 0.2 * span, range[0] + 0.55 * span, range[1]]
}

/// Draws a vehicle. Its pack lasts 6–10 minutes of hover; a flight that must drain it (for
/// `battery_sag`) sets [`VehicleDraw::capacity_as`] from its own duration.
pub fn draw(rng: &mut Rng) -> VehicleDraw {
    let mass = uniform(rng, 0.3, 2.0);
    let arm_length = (0.17 * (mass / 0.75).sqrt() * uniform(rng, 0.75, 1.25)).clamp(0.08, 0.3);
    let thrust_to_weight = uniform(rng, 2.0, 4.0);
    let rotor_radius = arm_length * uniform(rng, 0.35, 0.45);
    let thrust_coefficient = uniform(rng, 0.09, 0.12);
    let d = 2.0 * rotor_radius;
    let k_f = thrust_coefficient * RHO * d.powi(4) / (TAU * TAU);
    let f_max = thrust_to_weight * mass * GRAVITY / 4.0;
    let symmetric = rng.uniform() < 0.5;
    let command_range = if symmetric { [-1.0, 1.0] } else { [0.0, 1.0] };
    // f(s) = f_max (a s² + b s + c) on s = (u - u_min) / span ∈ [0, 1], convex and increasing.
    // Idle thrust at most half the hover thrust (f_min / f_max ≤ 0.5 / TW), so that the vehicle
    // can always pull down and tilt.
    let c = if symmetric { uniform(rng, 0.05, 0.25f64.min(0.5 / thrust_to_weight)) } else { uniform(rng, 0.0, 0.03) };
    let b = uniform(rng, 0.1, 0.5);
    let a = 1.0 - b - c;
    let thrust = if symmetric {
        // s = (u + 1) / 2.
        [f_max * a / 4.0, f_max * (a + b) / 2.0, f_max * (a / 4.0 + b / 2.0 + c)]
    } else {
        [f_max * a, f_max * b, f_max * c]
    };
    let kappa = uniform(rng, 0.01, 0.02);
    let (kappa, torque) = if rng.uniform() < 0.5 {
        (Some(kappa), None)
    } else {
        // A drag-torque polynomial whose κ varies by about ±5 % over the range.
        let f = Quadratic::from_array(thrust);
        let w = 0.05 * sign(rng);
        let u = shape_points(command_range);
        let k = [1.0 - w, 1.0 + uniform(rng, -0.01, 0.01), 1.0 + w];
        let pts = [
            (u[0], kappa * k[0] * f.eval(u[0])),
            (u[1], kappa * k[1] * f.eval(u[1])),
            (u[2], kappa * k[2] * f.eval(u[2])),
        ];
        (None, Some(quadratic_through(pts)))
    };
    let alpha_up = uniform(rng, 0.010, 0.040);
    let alpha_down = (alpha_up * uniform(rng, 1.0, 1.5)).min(0.060);
    let jx = mass * arm_length * arm_length * uniform(rng, 0.3, 0.6);
    let jy = jx * uniform(rng, 0.9, 1.15);
    let jz = 0.5 * (jx + jy) * uniform(rng, 1.6, 2.0);
    let cells = ((2.0 + 2.5 * mass + uniform(rng, -0.5, 0.5)).round() as u32).clamp(2, 6);
    let v_ref = 42.0 * cells as f64 / 10.0;
    let hover_power = mass * uniform(rng, 150.0, 220.0);
    let hover_current = hover_power / (3.8 * cells as f64);
    let hover_f = mass * GRAVITY / 4.0;
    let current_per_thrust15 = hover_current / (4.0 * hover_f.powf(1.5));
    let internal_resistance = uniform(rng, 0.03, 0.05) * v_ref / hover_current;
    let capacity_as = hover_current * 60.0 * uniform(rng, 6.0, 10.0);
    VehicleDraw {
        mass,
        arm_length,
        thrust_to_weight,
        rotor_radius,
        thrust_coefficient,
        k_f,
        command_range,
        thrust,
        kappa,
        torque,
        alpha_up,
        alpha_down,
        inertia: [jx, jy, jz],
        cells,
        v_ref,
        capacity_as,
        current_per_thrust15,
        internal_resistance,
        hover_current,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quadratic_through_three_points() {
        let k = quadratic_through([(0.0, 1.0), (1.0, 3.0), (2.0, 7.0)]);
        assert!((k[0] - 1.0).abs() < 1e-12 && (k[1] - 1.0).abs() < 1e-12 && (k[2] - 1.0).abs() < 1e-12);
    }

    #[test]
    fn drawn_vehicles_are_valid_models_in_range() {
        let mut rng = Rng::new(3);
        for _ in 0..200 {
            let v = draw(&mut rng);
            let m = v.model();
            m.vehicle().unwrap();
            assert!((0.3..=2.0).contains(&v.mass) && (0.08..=0.3).contains(&v.arm_length));
            assert!((v.max_thrust() * 4.0 / (v.mass * GRAVITY) - v.thrust_to_weight).abs() < 1e-9);
            assert!(v.idle_thrust() <= 0.5 * v.hover_thrust() + 1e-9);
            let b = v.battery();
            let i = b.current(&[v.hover_thrust(); 4]);
            assert!((i - v.hover_current).abs() < 1e-9);
        }
    }
}
