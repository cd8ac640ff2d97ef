//! The simulator's low-level controller for vehicles with N ≠ 4 rotors: the core's N-rotor pipeline
//! ([`rotormix::pipeline::multirotor`]: the body-rate controller, the torque estimate, the N-rotor
//! allocation with strict priorities and, optionally, the rotor-health estimator in the loop),
//! built from a model file's geometry.
//!
//! The allocation's report of the axes that gave way becomes the [`Stages`] bits: yaw →
//! [`Stages::YAW`], collective thrust → [`Stages::COLLECTIVE_THRUST`], roll or pitch →
//! [`Stages::CLIPPING`] (there is no assured yaw torque here). With [`SaturationMode::Clipping`]
//! the mix is clipped to the limits instead ([`MultirotorAllocator::clipping`]), and any axis that
//! gave way is [`Stages::CLIPPING`]. The mixer choice ([`super::flight::Mixing`]) does not apply:
//! the N-rotor mixer always iterates κ(f). A refused tick (non-finite inputs or result) sends the
//! last valid commands (`u_min` before the first), as the core pipeline does.

use super::flight::SaturationMode;
use crate::model::multirotor::MultirotorGeometry;
use rotormix::health::{Detection, HealthConfig, RotorHealthEstimator};
use rotormix::multirotor::{Axes, Multirotor, MultirotorAllocator, MAX_ROTORS};
use rotormix::pipeline::multirotor::{MultirotorPipeline, MultirotorPipelineConfig};
use rotormix::pipeline::PipelineInput;
use rotormix::rate_control::{MotorTimeConstants, RateController};
use rotormix::rotor::RotorModel;
use rotormix::saturation::Stages;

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
    pipeline: MultirotorPipeline<f64>,
    saturation: SaturationMode,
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
        let pipeline = MultirotorPipeline::new(MultirotorPipelineConfig {
            mass: c.mass,
            frame,
            allocator,
            motor: c.motor,
            sample_time: c.sample_time,
            controller: c.controller,
            health: c.health,
        })?;
        Ok(Self { pipeline, saturation: c.saturation, detections: Vec::new() })
    }

    /// The rotor-health estimator's detections so far (empty without an estimator).
    pub fn detections(&self) -> &[Detection<f64>] {
        &self.detections
    }

    /// The rotor-health estimator, if any.
    pub fn health(&self) -> Option<&RotorHealthEstimator<f64>> {
        self.pipeline.health()
    }

    /// One control tick with the accelerometer's specific force along body z, m/s² (`None`: not
    /// given; only the rotor-health estimator reads it); `Err` carries the safe commands sent
    /// instead of a non-finite result.
    pub fn step(
        &mut self,
        input: &PipelineInput<f64>,
        specific_force_z: Option<f64>,
    ) -> Result<MultirotorOutput, Vec<f64>> {
        let n = self.pipeline.frame().len();
        match self.pipeline.step(input, specific_force_z) {
            Ok(out) => {
                self.detections.extend(out.detection);
                let a = &out.allocation;
                Ok(MultirotorOutput {
                    commands: a.commands[..n].to_vec(),
                    thrusts: a.thrusts[..n].to_vec(),
                    stages: self.stages(a.gave_way),
                })
            }
            Err(fault) => {
                self.detections.extend(fault.detection);
                Err(fault.commands[..n].to_vec())
            }
        }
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
        let frame = self.pipeline.frame();
        (0..frame.len()).map(|i| (frame.lower()[i], frame.upper()[i]))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Vector3;
    use rotormix::multirotor::PerRotor;
    use rotormix::rate_control::{GainSynthesis, LqrRateController, RateSetpoint};
    use rotormix::rotor::{DragTorqueMap, Quadratic};
    use rotormix::GRAVITY;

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
        let frame = c.pipeline.frame();
        let w = frame.wrench(&f, &frame.kappa(&f));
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
