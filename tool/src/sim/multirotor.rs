//! The simulator's low-level controller for vehicles with N ≠ 4 rotors, until the core gains an
//! N-rotor allocator (the core's [`rotormix::pipeline::Pipeline`], with its iterative mixer and
//! Algorithm 1, solves the quadrotor's 4×4 system only).
//!
//! Per tick, given ω_des, ω̇_des, c_des and the gyro ω̂:
//! 1. η̂, the body torque of the estimated rotor thrusts f̂_i (eq. 7, as the core's torque
//!    estimator does, for N rotors) by eq. (1) with a constant κ;
//! 2. η_des from the core's body-rate controller (eq. 12, or the proportional one; both output body
//!    torques and do not depend on the rotor count);
//! 3. the thrusts of the minimum-norm solution of eqs. (1)–(2) with the constant κ = κ(m g / N)
//!    ([`MultirotorGeometry::minimum_norm`]), then this saturation rule, in the priority order of
//!    Algorithm 1 (roll and pitch torque last):
//!    * every f_i in [γ_i f_min, γ_i f_max]: done;
//!    * else the yaw torque gives way: η_z is scaled by the largest λ in [0, 1] that meets every
//!      limit ([`Stages::YAW`]; there is no assured yaw torque here);
//!    * if even η_z = 0 breaks a limit, the collective thrust gives way (η_z = 0): F is moved to
//!      the nearest value at which roll and pitch torque fit ([`Stages::COLLECTIVE_THRUST`]);
//!    * if no collective thrust fits, the thrusts (η_z = 0, F as desired) are clipped to their
//!      limits ([`Stages::CLIPPING`]): roll and pitch are not met exactly;
//! 4. the commands u_i = u(f_i / γ_i) (eq. 3 inverted, clamped to the command range).
//!
//! With [`SaturationMode::Clipping`] the thrusts of step 3 are clipped directly. The mixer choice
//! ([`super::flight::Mixing`]) does not apply: κ is constant. Non-finite inputs or results never
//! reach the motors: the tick is a fault and the last valid commands are sent (`u_min` before the
//! first), as the core pipeline does.

use super::flight::SaturationMode;
use crate::model::multirotor::MultirotorGeometry;
use nalgebra::Vector3;
use rotormix::airframe::Wrench;
use rotormix::pipeline::PipelineInput;
use rotormix::rate_control::{MotorTimeConstants, RateController};
use rotormix::rotor::RotorModel;
use rotormix::saturation::Stages;
use rotormix::GRAVITY;

/// One tick's result: the motor commands and the stages of the saturation rule that acted.
#[derive(Clone, Debug, PartialEq)]
pub struct MultirotorOutput {
    /// u_i in the command range, finite.
    pub commands: Vec<f64>,
    /// The thrusts the commands are meant to produce, N.
    pub thrusts: Vec<f64>,
    /// Which stages acted ([`Stages`] bits).
    pub stages: Stages,
}

/// The N-rotor low-level controller of the simulator (see the module documentation).
#[derive(Clone, Debug)]
pub struct MultirotorController {
    mass: f64,
    geometry: MultirotorGeometry,
    rotor: RotorModel<f64>,
    fitness: Vec<f64>,
    kappa: f64,
    controller: RateController<f64>,
    saturation: SaturationMode,
    /// e^{−ts/α_up}, e^{−ts/α_down}.
    decay: (f64, f64),
    estimate: Vec<f64>,
    safe: Vec<f64>,
}

/// The parameters of a [`MultirotorController`].
#[derive(Clone, Debug)]
pub struct MultirotorConfig {
    /// Mass, kg.
    pub mass: f64,
    /// Rotor geometry (eqs. 1–2).
    pub geometry: MultirotorGeometry,
    /// The shared rotor model (eqs. 3–5), with any thrust limits.
    pub rotor: RotorModel<f64>,
    /// γ_i, one per rotor.
    pub fitness: Vec<f64>,
    /// Motor time constants (eq. 7), for the torque estimate.
    pub motor: MotorTimeConstants<f64>,
    /// Control period, s.
    pub sample_time: f64,
    /// Body-rate controller.
    pub controller: RateController<f64>,
    /// Saturation.
    pub saturation: SaturationMode,
}

impl MultirotorController {
    /// The controller, its thrust estimate starting at the hover thrusts.
    pub fn new(c: MultirotorConfig) -> Result<Self, rotormix::Error> {
        if !(c.sample_time.is_finite() && c.sample_time > 0.0) {
            return Err(rotormix::Error::InvalidSampleTime);
        }
        if c.fitness.len() != c.geometry.len() {
            return Err(rotormix::Error::InvalidFitness);
        }
        let n = c.geometry.len();
        let kappa = c.rotor.kappa(c.mass * GRAVITY / n as f64);
        let hover = c.geometry.minimum_norm(&Wrench::new(Vector3::zeros(), c.mass * GRAVITY), kappa);
        let decay = ((-c.sample_time / c.motor.alpha_up).exp(), (-c.sample_time / c.motor.alpha_down).exp());
        let safe = vec![c.rotor.command_range().0; n];
        Ok(Self {
            mass: c.mass,
            geometry: c.geometry,
            rotor: c.rotor,
            fitness: c.fitness,
            kappa,
            controller: c.controller,
            saturation: c.saturation,
            decay,
            estimate: hover,
            safe,
        })
    }

    /// One control tick; `Err` carries the safe commands sent instead of a non-finite result.
    pub fn step(&mut self, input: &PipelineInput<f64>) -> Result<MultirotorOutput, Vec<f64>> {
        let sp = &input.setpoint;
        let values = [sp.rate, sp.rate_derivative, input.rate];
        if !values.iter().flat_map(|v| v.iter()).chain([&input.collective_thrust]).all(|x| x.is_finite()) {
            return Err(self.safe.clone());
        }
        let estimate = self.geometry.wrench(&self.estimate, self.kappa).torque;
        let torque = self.controller.torque(sp, &input.rate, &estimate);
        let desired = Wrench::new(torque, self.mass * input.collective_thrust);
        let (thrusts, stages) = self.allocate(&desired);
        let commands: Vec<f64> = thrusts.iter().zip(&self.fitness).map(|(&f, &g)| self.rotor.command(f / g)).collect();
        if !commands.iter().chain(&thrusts).all(|x| x.is_finite()) {
            return Err(self.safe.clone());
        }
        for (e, &f) in self.estimate.iter_mut().zip(&thrusts) {
            let decay = if f >= *e { self.decay.0 } else { self.decay.1 };
            *e = f + (*e - f) * decay;
        }
        self.safe.clone_from(&commands);
        Ok(MultirotorOutput { commands, thrusts, stages: Stages(stages) })
    }

    /// Per rotor, the thrust limits [γ_i f_min, γ_i f_max], N.
    fn limits(&self) -> impl Iterator<Item = (f64, f64)> + '_ {
        self.fitness.iter().map(|&g| (g * self.rotor.thrust_min(), g * self.rotor.thrust_max()))
    }

    /// Step 3 of the module documentation: the thrusts and the [`Stages`] bits that acted.
    fn allocate(&self, w: &Wrench<f64>) -> (Vec<f64>, u8) {
        let solve =
            |torque: Vector3<f64>, thrust: f64| self.geometry.minimum_norm(&Wrench::new(torque, thrust), self.kappa);
        let full = solve(w.torque, w.collective_thrust);
        if self.within_limits(&full) {
            return (full, 0);
        }
        if self.saturation == SaturationMode::Clipping {
            return (self.clip(&full), Stages::CLIPPING);
        }
        let roll_pitch = Vector3::new(w.torque.x, w.torque.y, 0.0);
        let no_yaw = solve(roll_pitch, w.collective_thrust);
        // f(λ) = no_yaw + λ (full − no_yaw): the largest λ in [0, 1] inside the limits.
        let yaw: Vec<f64> = full.iter().zip(&no_yaw).map(|(a, b)| a - b).collect();
        if let Some((_, hi)) = self.feasible(&no_yaw, &yaw).filter(|&(lo, hi)| hi >= 0.0 && lo <= 1.0) {
            let lambda = hi.min(1.0);
            return (no_yaw.iter().zip(&yaw).map(|(a, b)| a + lambda * b).collect(), Stages::YAW);
        }
        // f(F) = roll_pitch_only + F h, h the thrusts per newton of collective thrust.
        let base = solve(roll_pitch, 0.0);
        let per_newton = solve(Vector3::zeros(), 1.0);
        if let Some((lo, hi)) = self.feasible(&base, &per_newton) {
            let f = w.collective_thrust.clamp(lo, hi);
            return (
                base.iter().zip(&per_newton).map(|(a, h)| a + f * h).collect(),
                Stages::YAW | Stages::COLLECTIVE_THRUST,
            );
        }
        (self.clip(&no_yaw), Stages::YAW | Stages::CLIPPING)
    }

    fn within_limits(&self, f: &[f64]) -> bool {
        f.iter().zip(self.limits()).all(|(&x, (lo, hi))| x >= lo && x <= hi)
    }

    fn clip(&self, f: &[f64]) -> Vec<f64> {
        f.iter().zip(self.limits()).map(|(&x, (lo, hi))| x.clamp(lo, hi)).collect()
    }

    /// The interval of s for which every a_i + s b_i lies in its rotor's limits, if not empty.
    fn feasible(&self, a: &[f64], b: &[f64]) -> Option<(f64, f64)> {
        let (mut lo, mut hi) = (f64::NEG_INFINITY, f64::INFINITY);
        for ((&a, &b), (f_lo, f_hi)) in a.iter().zip(b).zip(self.limits()) {
            if b.abs() > 1e-12 {
                let (s0, s1) = ((f_lo - a) / b, (f_hi - a) / b);
                lo = lo.max(s0.min(s1));
                hi = hi.min(s0.max(s1));
            } else if a < f_lo || a > f_hi {
                return None;
            }
        }
        (lo <= hi).then_some((lo, hi))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rotormix::rate_control::{GainSynthesis, LqrRateController, RateSetpoint};
    use rotormix::rotor::{DragTorqueMap, Quadratic};

    fn hexa() -> MultirotorController {
        let rotor =
            RotorModel::new(Quadratic::new(4.0, 4.0, 0.0), DragTorqueMap::ConstantKappa(0.016), 0.0, 1.0).unwrap();
        let inertia = Vector3::new(0.02, 0.02, 0.035);
        let motor = MotorTimeConstants::new(0.02, 0.03).unwrap();
        let lqr = LqrRateController::new(
            inertia,
            &motor,
            &rotormix::reference::paper_lqr_weights(),
            GainSynthesis::Continuous,
        )
        .unwrap();
        MultirotorController::new(MultirotorConfig {
            mass: 1.5,
            geometry: crate::model::multirotor::hexa_x(0.2),
            rotor,
            fitness: vec![1.0, 1.0, 0.9, 1.0, 1.0, 1.0],
            motor,
            sample_time: 0.002,
            controller: RateController::Lqr(lqr),
            saturation: SaturationMode::Prioritizing(0.0),
        })
        .unwrap()
    }

    fn input(rate: Vector3<f64>, c: f64) -> PipelineInput<f64> {
        PipelineInput {
            setpoint: RateSetpoint { rate, rate_derivative: Vector3::zeros() },
            collective_thrust: c,
            rate: Vector3::zeros(),
        }
    }

    #[test]
    fn hover_needs_no_stage_and_commands_the_hover_thrust() {
        let mut c = hexa();
        let out = c.step(&input(Vector3::zeros(), GRAVITY)).unwrap();
        assert!(out.stages.none());
        let total: f64 = out.thrusts.iter().sum();
        assert!((total - 1.5 * GRAVITY).abs() < 1e-9, "{total}");
        // The less fit rotor gets a larger command for the same thrust.
        assert!(out.commands[2] > out.commands[0]);
    }

    #[test]
    fn saturation_gives_up_yaw_first_then_thrust_and_stays_in_limits() {
        let cases = [
            (Vector3::new(0.0, 0.0, 40.0), GRAVITY, Stages::YAW),
            (Vector3::new(0.0, 0.0, 40.0), 3.0 * GRAVITY, Stages::COLLECTIVE_THRUST),
            (Vector3::new(400.0, 0.0, 0.0), GRAVITY, Stages::CLIPPING),
        ];
        for (rate, thrust, flag) in cases {
            let mut c = hexa();
            let out = c.step(&input(rate, thrust)).unwrap();
            assert!(out.stages.has(flag), "{rate:?} {thrust}: {:?}", out.stages);
            for (f, (lo, hi)) in out.thrusts.iter().zip(c.limits()) {
                assert!(*f >= lo - 1e-12 && *f <= hi + 1e-12, "{f} outside [{lo}, {hi}]");
            }
            assert!(out.commands.iter().all(|u| (0.0..=1.0).contains(u)));
        }
    }

    #[test]
    fn yaw_saturation_keeps_roll_pitch_and_thrust() {
        let mut c = hexa();
        let out = c.step(&input(Vector3::new(0.0, 0.0, 40.0), GRAVITY)).unwrap();
        let w = c.geometry.wrench(&out.thrusts, c.kappa);
        assert!((w.collective_thrust - 1.5 * GRAVITY).abs() < 1e-9);
        assert!(w.torque.x.abs() < 1e-9 && w.torque.y.abs() < 1e-9);
        assert!(w.torque.z > 0.0, "the yaw torque keeps its sign: {}", w.torque.z);
    }

    #[test]
    fn non_finite_inputs_never_reach_the_motors() {
        let mut c = hexa();
        assert_eq!(c.step(&input(Vector3::new(f64::NAN, 0.0, 0.0), GRAVITY)).unwrap_err(), vec![0.0; 6]);
        let good = c.step(&input(Vector3::zeros(), GRAVITY)).unwrap();
        assert_eq!(c.step(&input(Vector3::zeros(), f64::INFINITY)).unwrap_err(), good.commands);
    }
}
