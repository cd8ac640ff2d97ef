//! The plant: one evaluation of rotor thrusts, force, torque, angular acceleration and specific
//! force ([`Plant::evaluate`]) for a vehicle model with its effects, shared by the simulator's RK4
//! (`sim::plant::Simulator`), the diagnosis' equation-error prediction and its Jacobians
//! (`diagnose::predict`) and the re-simulation (`sim::resim`).
//!
//! Per rotor i, from its lag state f_i (the thrust of eq. (7) in free air at the reference
//! voltage, fitness included; [`super::motors`]):
//! 1. thrust T_i = f_i Π_e s_e,i and drag torque Q_i = γ_i τ(u(f_i/γ_i)) Π_e q_e,i with the
//!    [`Effect::rotor_scale`] multipliers (`battery_sag`, `ground_effect`, `rotor_fault`; eqs. 3–5);
//! 2. torque (body, eq. 1) η = Σ (y_i T_i, −x_i T_i, s_i Q_i) + Σ_e [`Effect::torque_body`]
//!    (`com_offset`, `rotor_inertia`, `rotor_moment`, `discovered`) + disturbance, and Euler's equation ω̇ = J⁻¹(η − ω × Jω);
//! 3. force (world) F = R (0, 0, Σ T_i) + Σ_e [`Effect::force_world`] (`rotor_drag`, `body_drag`,
//!    `external_force`, `discovered`) + disturbance, and the specific force (Σ T_i / m) e_z + Rᵀ (F − R Σ T_i e_z)/m
//!    (body, without gravity: what an ideal accelerometer at the centre of mass reads).
//!
//! Parameter-replacing effects (thrust and drag-torque curves, motor asymmetry, fitness, mass,
//! inertia) are already in the [`Vehicle`] (a model file's plant is `model::VehicleModel::plant`,
//! which applies them first); `motor_delay` becomes the delay of the [`MotorLag`]; `gyro_bias` /
//! `acc_bias` are sensor offsets ([`Plant::gyro_offset`], [`Plant::acc_offset`]).
//!
//! Frames and units: SI; world z up; body x forward, y left, z up; attitude rotates body into world.

use super::effects::{Effect, EffectState, RotorScale};
use super::motors::MotorLag;
use super::vehicle::Vehicle;
use nalgebra::{UnitQuaternion, Vector3};

/// The state a plant evaluation needs besides the rotor lag states (and the state the effects'
/// hooks read, [`EffectState`]).
#[derive(Clone, Copy, Debug)]
pub struct PlantState<'a> {
    /// Time, s.
    pub t: f64,
    /// Attitude, body into world.
    pub attitude: UnitQuaternion<f64>,
    /// Velocity, m/s, world.
    pub velocity: Vector3<f64>,
    /// True body rates, rad/s.
    pub rate: Vector3<f64>,
    /// Height above the ground plane z = 0, m (`f64::INFINITY` when unknown: no ground effect).
    pub height: f64,
    /// Battery voltage under load, V, if known.
    pub vbat: Option<f64>,
    /// Rotor speeds Ω_i, rad/s (for `rotor_inertia`; empty when unknown).
    pub rotor_speeds: &'a [f64],
    /// Rotor accelerations Ω̇_i, rad/s² (for `rotor_inertia`; empty when unknown).
    pub rotor_accelerations: &'a [f64],
    /// Rates of the rotor lag states df_i/dt of eq. (7), N/s (for the `c_dot` feature of
    /// discovered terms; empty when unknown, which makes c_dot 0).
    pub thrust_rates: &'a [f64],
}

/// A force and torque acting on the vehicle besides the catalogue's effects (hits, turbulence).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Disturbance {
    /// Force, N, world.
    pub force_world: Vector3<f64>,
    /// Torque about the centre of mass, N m, body.
    pub torque_body: Vector3<f64>,
}

/// What the plant produces at one instant.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PlantOutput {
    /// Total force except gravity, N, world.
    pub force: Vector3<f64>,
    /// Specific force, m/s², body (without the accelerometer offset).
    pub specific_force: Vector3<f64>,
    /// Angular acceleration ω̇, rad/s², body.
    pub angular_acceleration: Vector3<f64>,
    /// Collective thrust Σ T_i, N.
    pub collective_thrust: f64,
}

/// A vehicle model with its effects, ready to evaluate.
#[derive(Clone, Debug)]
pub struct Plant {
    vehicle: Vehicle,
    effects: Vec<Effect>,
    /// The effects that may scale a rotor's thrust or drag torque ([`Effect::scales_rotors`]):
    /// the others' scale is one, which the evaluation need not multiply by.
    scaling: Vec<Effect>,
    delay: f64,
    v_ref: Option<f64>,
    gyro_offset: Vector3<f64>,
    acc_offset: Vector3<f64>,
}

impl Plant {
    /// The plant of `vehicle` (its parameters with the parameter-replacing effects already
    /// applied) and `effects` (acting through their hooks, delay and sensor offsets).
    pub fn new(vehicle: Vehicle, effects: Vec<Effect>) -> Plant {
        let sum = |f: fn(&Effect) -> Vector3<f64>| effects.iter().map(f).sum::<Vector3<f64>>();
        Plant {
            vehicle,
            delay: effects.iter().map(Effect::motor_delay).sum(),
            v_ref: None,
            gyro_offset: sum(Effect::gyro_offset),
            acc_offset: sum(Effect::acc_offset),
            scaling: effects.iter().filter(|e| e.scales_rotors()).cloned().collect(),
            effects,
        }
    }

    /// The same plant with the battery voltage at which its thrust map holds, V (what the
    /// `dvbat` feature of discovered terms is measured from).
    pub fn with_reference_voltage(mut self, v_ref: Option<f64>) -> Plant {
        self.v_ref = v_ref;
        self
    }

    /// The same plant with its commands acting `delay` s after they are recorded (negative:
    /// before), instead of its `motor_delay`.
    pub fn with_delay(mut self, delay: f64) -> Plant {
        self.delay = delay;
        self
    }

    /// The (effect-corrected) vehicle.
    pub fn vehicle(&self) -> &Vehicle {
        &self.vehicle
    }

    /// The effects acting through hooks.
    pub fn effects(&self) -> &[Effect] {
        &self.effects
    }

    /// Number of rotors.
    pub fn rotors(&self) -> usize {
        self.vehicle.rotors()
    }

    /// The command transport delay (`motor_delay`), s.
    pub fn delay(&self) -> f64 {
        self.delay
    }

    /// Gyro offset, rad/s (measured = true + offset).
    pub fn gyro_offset(&self) -> Vector3<f64> {
        self.gyro_offset
    }

    /// The battery voltage at which the thrust map holds, V, if known (see
    /// [`Plant::with_reference_voltage`]).
    pub fn reference_voltage(&self) -> Option<f64> {
        self.v_ref
    }

    /// Accelerometer offset, m/s².
    pub fn acc_offset(&self) -> Vector3<f64> {
        self.acc_offset
    }

    /// The steady thrusts γ_i f(u_i) of commands `u` (one per rotor; a missing or non-finite one
    /// idles at u_min), N.
    pub fn steady_thrusts(&self, u: &[f64]) -> Vec<f64> {
        (0..self.rotors()).map(|i| self.vehicle.steady_thrust(i, u.get(i).copied().unwrap_or(f64::NAN))).collect()
    }

    /// The motor lag of this plant (its time constants and delay) with `desired` thrusts (N) in
    /// effect.
    pub fn motor_lag(&self, desired: Vec<f64>) -> MotorLag {
        MotorLag::new(*self.vehicle.motor(), self.delay, desired)
    }

    /// Evaluates the plant at state `s` with rotor lag states `lag` (N, one per rotor) and an
    /// external `disturbance`; writes the rotor thrusts after the effects' scales to `thrusts` (N,
    /// one per rotor).
    pub fn evaluate(
        &self,
        s: &PlantState<'_>,
        lag: &[f64],
        disturbance: &Disturbance,
        thrusts: &mut [f64],
    ) -> PlantOutput {
        let v = &self.vehicle;
        let pre = self.effect_state(s, lag);
        let mut torque = Vector3::zeros();
        // The free-air drag torques first, in `thrusts` (each rotor's is read before its thrust
        // is written): independent square roots and divisions, which then overlap.
        v.drag_torques(lag, thrusts);
        for (i, thrust) in thrusts.iter_mut().enumerate() {
            let drag_torque = *thrust;
            let scale = self.scaling.iter().fold(RotorScale::ONE, |a, e| {
                let k = e.rotor_scale(&pre, i);
                RotorScale { thrust: a.thrust * k.thrust, torque: a.torque * k.torque }
            });
            *thrust = lag[i] * scale.thrust;
            let [x, y] = v.positions()[i];
            let drag = v.directions()[i] * drag_torque * scale.torque;
            torque += Vector3::new(y * *thrust, -x * *thrust, drag);
        }
        let collective: f64 = thrusts.iter().sum();
        let post = self.effect_state(s, thrusts);
        let mut external = disturbance.force_world;
        for e in &self.effects {
            external += e.force_world(&post);
            torque += e.torque_body(&post);
        }
        torque += disturbance.torque_body;
        let (m, j, w) = (v.mass(), v.inertia(), s.rate);
        let angular_acceleration = (torque - w.cross(&j.component_mul(&w))).component_div(&j);
        let force = s.attitude.transform_vector(&(Vector3::z() * collective)) + external;
        let specific_force =
            Vector3::new(0.0, 0.0, collective / m) + s.attitude.inverse_transform_vector(&external) / m;
        PlantOutput { force, specific_force, angular_acceleration, collective_thrust: collective }
    }

    fn effect_state<'a>(&'a self, s: &'a PlantState<'a>, thrusts: &'a [f64]) -> EffectState<'a> {
        EffectState {
            state: s,
            mass: self.vehicle.mass(),
            thrusts,
            directions: self.vehicle.directions(),
            inertia: self.vehicle.inertia(),
            v_ref: self.v_ref,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::physics::vehicle::{Layout, VehicleParts};
    use approx::assert_relative_eq;
    use rotormix::GRAVITY;

    fn reference() -> Plant {
        let parts = VehicleParts {
            mass: 0.503,
            inertia: [2.5e-3, 2.5e-3, 4.0e-3],
            rotors: 4,
            layout: rotormix::airframe::Airframe::quad_x(0.17).map(|a| Layout::Quad(Box::new(a))),
            rotor: rotormix::reference::paper_rotor_model(),
            fitness: vec![1.0; 4],
            alpha: [0.011, 0.027],
        };
        Plant::new(Vehicle::new(parts).unwrap(), Vec::new())
    }

    fn at_rest<'a>() -> PlantState<'a> {
        PlantState {
            t: 0.0,
            attitude: UnitQuaternion::identity(),
            velocity: Vector3::zeros(),
            rate: Vector3::zeros(),
            height: f64::INFINITY,
            vbat: None,
            rotor_speeds: &[],
            rotor_accelerations: &[],
            thrust_rates: &[],
        }
    }

    #[test]
    fn hover_thrust_balances_gravity_without_rotation() {
        let p = reference();
        let hover = 0.503 * GRAVITY / 4.0;
        let mut thrusts = [0.0; 4];
        let o = p.evaluate(&at_rest(), &[hover; 4], &Disturbance::default(), &mut thrusts);
        assert_relative_eq!(o.specific_force, Vector3::new(0.0, 0.0, GRAVITY), epsilon = 1e-12);
        assert_relative_eq!(o.angular_acceleration, Vector3::zeros(), epsilon = 1e-12);
        assert_eq!(thrusts, [hover; 4]);
    }

    #[test]
    fn a_thrust_difference_and_a_disturbance_give_eq_1_torques_and_forces() {
        let p = reference();
        let a = 0.17 * core::f64::consts::FRAC_1_SQRT_2;
        let lag = [1.3, 1.2, 1.2, 1.3];
        let d = Disturbance { force_world: Vector3::new(0.2, 0.0, 0.0), torque_body: Vector3::new(0.0, 0.0, 1e-3) };
        let mut thrusts = [0.0; 4];
        let o = p.evaluate(&at_rest(), &lag, &d, &mut thrusts);
        // Roll torque y_i T_i: rotors 1 and 4 at +a, 2 and 3 at −a.
        assert_relative_eq!(o.angular_acceleration.x, a * 0.2 / 2.5e-3, epsilon = 1e-9);
        let v = p.vehicle();
        let yaw: f64 = (0..4).map(|i| v.directions()[i] * v.drag_torque(i, lag[i])).sum::<f64>() + 1e-3;
        assert_relative_eq!(o.angular_acceleration.z, yaw / 4.0e-3, epsilon = 1e-9);
        assert_relative_eq!(o.force, Vector3::new(0.2, 0.0, 5.0), epsilon = 1e-12);
        assert_relative_eq!(o.specific_force, Vector3::new(0.2, 0.0, 5.0) / 0.503, epsilon = 1e-12);
    }
}
