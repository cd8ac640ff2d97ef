//! The simulator's low-level controller for vehicles with N ≠ 4 rotors, on the core's N-rotor
//! allocation ([`rotormix::multirotor`]: the iterative mixer for N rotors and Algorithm 1
//! generalized with strict priorities).
//!
//! Per tick, given ω_des, ω̇_des, c_des and the gyro ω̂:
//! 1. η̂, the body torque of the estimated rotor thrusts f̂_i (eq. 7 stepped exactly by the core's
//!    [`LagDecay::relax`], as the core's torque estimator does) by eq. (1) with κ_i = κ(f̂_i);
//! 2. η_des from the core's body-rate controller (eq. 12, or the proportional one; both output body
//!    torques and do not depend on the rotor count);
//! 3. the core's [`MultirotorAllocator`]: the iterative mixer (eq. 13 for N rotors, minimum thrust
//!    spread), then, if a rotor is out of its limits, roll and pitch, collective thrust and yaw in
//!    strict priority, each the best achievable given the ones above it; its report of the axes
//!    that gave way becomes the [`Stages`] bits: yaw → [`Stages::YAW`], collective thrust →
//!    [`Stages::COLLECTIVE_THRUST`], roll or pitch → [`Stages::CLIPPING`] (there is no assured yaw
//!    torque here);
//! 4. the commands u_i = u(f_i / γ_i) (eq. 3 inverted, clamped to the command range).
//!
//! With a rotor-health estimator ([`MultirotorConfig::health`], [`rotormix::health`]), each tick
//! also steps it with the gyro, the accelerometer's z axis and the commands just sent. From the
//! first detection on a rotor, that rotor's estimated fitness γ̂_i goes to the allocator every tick
//! ([`Multirotor::set_fitness`]; once γ̂_i is below the estimator's `failed_below` the rotor is
//! marked failed for good, [`Multirotor::set_failed`]); the other rotors keep their configured
//! fitness, so estimation noise on healthy rotors never reaches the allocation.
//!
//! With [`SaturationMode::Clipping`] the mix is clipped to the limits instead
//! ([`MultirotorAllocator::clipping`]), and any axis that gave way is [`Stages::CLIPPING`]. The
//! mixer choice ([`super::flight::Mixing`]) does not apply: the N-rotor mixer always iterates κ(f).
//! Non-finite inputs or results never reach the motors: the tick is a fault and the last valid
//! commands are sent (`u_min` before the first), as the core pipeline does.

use super::flight::SaturationMode;
use crate::model::multirotor::MultirotorGeometry;
use nalgebra::Vector3;
use rotormix::airframe::Wrench;
use rotormix::health::{Detection, HealthConfig, HealthInput, RotorHealthEstimator};
use rotormix::multirotor::{Axes, Multirotor, MultirotorAllocator, PerRotor, MAX_ROTORS};
use rotormix::pipeline::PipelineInput;
use rotormix::rate_control::{LagDecay, MotorTimeConstants, RateController};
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
    frame: Multirotor<f64>,
    allocator: MultirotorAllocator,
    controller: RateController<f64>,
    saturation: SaturationMode,
    decay: LagDecay<f64>,
    estimate: PerRotor<f64>,
    safe: Vec<f64>,
    health: Option<Health>,
}

/// The rotor-health estimator in the loop, the rotors it has detected and its detections.
#[derive(Clone, Debug)]
struct Health {
    estimator: RotorHealthEstimator<f64>,
    tracked: [bool; MAX_ROTORS],
    detections: Vec<Detection<f64>>,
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
    /// The rotor-health estimator's parameters; `None`: no estimator, the fitness stays as given.
    pub health: Option<HealthConfig<f64>>,
}

/// The core airframe of `geometry`: rotor i's position and drag-torque sign are read off its column
/// of eq. (1) (the wrench of one newton on rotor i alone with κ = 1 m is (y_i, −x_i, s_i, 1)).
fn core_frame(geometry: &MultirotorGeometry, rotor: RotorModel<f64>) -> Result<Multirotor<f64>, rotormix::Error> {
    let n = geometry.len();
    if n > MAX_ROTORS {
        return Err(rotormix::Error::InvalidRotor);
    }
    let mut positions = Vec::with_capacity(n);
    let mut directions = Vec::with_capacity(n);
    for i in 0..n {
        let mut unit = vec![0.0; n];
        unit[i] = 1.0;
        let column = geometry.wrench(&unit, 1.0).torque;
        positions.push([-column.y, column.x]);
        directions.push(column.z);
    }
    Multirotor::new(&positions, &directions, rotor)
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
        let mut frame = core_frame(&c.geometry, c.rotor)?;
        for (i, &g) in c.fitness.iter().enumerate() {
            frame.set_fitness(i, g)?;
        }
        let prioritizing = MultirotorAllocator::default();
        let allocator = match c.saturation {
            SaturationMode::Clipping => prioritizing.clipping(),
            SaturationMode::Prioritizing(_) => prioritizing,
        };
        let hover = allocator.allocate(&frame, &Wrench::new(Vector3::zeros(), c.mass * GRAVITY))?;
        let safe = vec![c.rotor.command_range().0; frame.len()];
        let health = match c.health {
            Some(h) => Some(Health {
                estimator: RotorHealthEstimator::new(&frame, h)?,
                tracked: [false; MAX_ROTORS],
                detections: Vec::new(),
            }),
            None => None,
        };
        Ok(Self {
            mass: c.mass,
            frame,
            allocator,
            controller: c.controller,
            saturation: c.saturation,
            decay: c.motor.decay(c.sample_time),
            estimate: hover.thrusts,
            safe,
            health,
        })
    }

    /// The rotor-health estimator's detections so far (empty without an estimator).
    pub fn detections(&self) -> &[Detection<f64>] {
        self.health.as_ref().map_or(&[], |h| &h.detections)
    }

    /// The rotor-health estimator, if any.
    pub fn health(&self) -> Option<&RotorHealthEstimator<f64>> {
        self.health.as_ref().map(|h| &h.estimator)
    }

    /// Steps the estimator with this tick's gyro `rate`, accelerometer z `specific_force_z` and the
    /// `commands` sent, and hands the estimates of the detected rotors to the allocator (module
    /// documentation). A skipped (non-finite) sample changes nothing.
    fn observe(&mut self, rate: Vector3<f64>, specific_force_z: Option<f64>, commands: &PerRotor<f64>) {
        let Some(h) = &mut self.health else { return };
        let input = HealthInput { rate, specific_force_z, commands: *commands };
        if let Ok(Some(d)) = h.estimator.step(&input) {
            h.tracked[d.rotor] = true;
            h.detections.push(d);
        }
        for i in 0..self.frame.len() {
            if !h.tracked[i] || !self.frame.working(i) {
                continue;
            }
            let g = h.estimator.gamma()[i];
            // Both calls only fail for an index ≥ N or γ outside [0, 2]; neither can happen here.
            let _ = if h.estimator.failed(i) { self.frame.set_failed(i, true) } else { self.frame.set_fitness(i, g) };
        }
    }

    /// One control tick with the accelerometer's specific force along body z, m/s² (`None`: not
    /// given; only the rotor-health estimator reads it); `Err` carries the safe commands sent
    /// instead of a non-finite result.
    pub fn step(
        &mut self,
        input: &PipelineInput<f64>,
        specific_force_z: Option<f64>,
    ) -> Result<MultirotorOutput, Vec<f64>> {
        let sp = &input.setpoint;
        let values = [sp.rate, sp.rate_derivative, input.rate];
        if !values.iter().flat_map(|v| v.iter()).chain([&input.collective_thrust]).all(|x| x.is_finite()) {
            return Err(self.refuse(input, specific_force_z));
        }
        let estimate = self.frame.wrench(&self.estimate, &self.frame.kappa(&self.estimate)).torque;
        let torque = self.controller.torque(sp, &input.rate, &estimate);
        let desired = Wrench::new(torque, self.mass * input.collective_thrust);
        let Ok(a) = self.allocator.allocate(&self.frame, &desired) else {
            return Err(self.refuse(input, specific_force_z));
        };
        let n = self.frame.len();
        for (e, &f) in self.estimate.iter_mut().zip(&a.thrusts).take(n) {
            *e = self.decay.relax(*e, f);
        }
        self.safe.clone_from(&a.commands[..n].to_vec());
        self.observe(input.rate, specific_force_z, &a.commands);
        Ok(MultirotorOutput {
            commands: a.commands[..n].to_vec(),
            thrusts: a.thrusts[..n].to_vec(),
            stages: self.stages(a.gave_way),
        })
    }

    /// The safe commands of a refused tick; the estimator still sees them (they are sent).
    fn refuse(&mut self, input: &PipelineInput<f64>, specific_force_z: Option<f64>) -> Vec<f64> {
        let safe = self.safe.clone();
        let sent: PerRotor<f64> = core::array::from_fn(|i| safe.get(i).copied().unwrap_or(0.0));
        self.observe(input.rate, specific_force_z, &sent);
        safe
    }

    /// The [`Stages`] bits of the axes that gave way (see the module documentation).
    fn stages(&self, gave_way: Axes) -> Stages {
        if gave_way.none() {
            return Stages(0);
        }
        if self.saturation == SaturationMode::Clipping {
            return Stages(Stages::CLIPPING);
        }
        let mut s = 0;
        if gave_way.has(Axes::YAW) {
            s |= Stages::YAW;
        }
        if gave_way.has(Axes::COLLECTIVE_THRUST) {
            s |= Stages::COLLECTIVE_THRUST;
        }
        if gave_way.has(Axes::ROLL) || gave_way.has(Axes::PITCH) {
            s |= Stages::CLIPPING;
        }
        Stages(s)
    }

    /// Per rotor, the thrust limits [γ_i f_min, γ_i f_max], N.
    #[cfg(test)]
    fn limits(&self) -> impl Iterator<Item = (f64, f64)> + '_ {
        (0..self.frame.len()).map(|i| (self.frame.lower()[i], self.frame.upper()[i]))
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
            health: None,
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
        let out = c.step(&input(Vector3::zeros(), GRAVITY), None).unwrap();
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
            // 3.5 g of 1.5 kg is 51.5 N, beyond the 47.2 N the six rotors (one at γ = 0.9) give.
            (Vector3::new(0.0, 0.0, 40.0), 3.5 * GRAVITY, Stages::COLLECTIVE_THRUST),
            (Vector3::new(400.0, 0.0, 0.0), GRAVITY, Stages::CLIPPING),
        ];
        for (rate, thrust, flag) in cases {
            let mut c = hexa();
            let out = c.step(&input(rate, thrust), None).unwrap();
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
        let out = c.step(&input(Vector3::new(0.0, 0.0, 40.0), GRAVITY), None).unwrap();
        let f: PerRotor<f64> = core::array::from_fn(|i| out.thrusts.get(i).copied().unwrap_or(0.0));
        let w = c.frame.wrench(&f, &c.frame.kappa(&f));
        assert!((w.collective_thrust - 1.5 * GRAVITY).abs() < 1e-9);
        assert!(w.torque.x.abs() < 1e-9 && w.torque.y.abs() < 1e-9);
        assert!(w.torque.z > 0.0, "the yaw torque keeps its sign: {}", w.torque.z);
    }

    #[test]
    fn non_finite_inputs_never_reach_the_motors() {
        let mut c = hexa();
        assert_eq!(c.step(&input(Vector3::new(f64::NAN, 0.0, 0.0), GRAVITY), None).unwrap_err(), vec![0.0; 6]);
        let good = c.step(&input(Vector3::zeros(), GRAVITY), None).unwrap();
        assert_eq!(c.step(&input(Vector3::zeros(), f64::INFINITY), None).unwrap_err(), good.commands);
    }
}
