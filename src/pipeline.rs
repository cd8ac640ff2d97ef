//! The low-level pipeline of sections II–V in one call per control tick:
//! (ω_des, ω̇_des, c_des, ω̂) → body-rate controller (eq. 12) → thrust mixer (eq. 13) →
//! Algorithm 1 → motor commands u_i = u(f_i / γ_i) (eq. 3 inverted), with a status that says which
//! saturation stage acted.
//!
//! Non-finite inputs never reach the motors: [`Pipeline::step`] returns a [`Fault`] carrying the
//! safe commands, which are the last commands that passed every check (at start-up, `u_min` on all
//! rotors: motors idle), and leaves the torque estimator untouched.
//!
//! [`Allocator`] is the allocation half of a tick on its own (desired wrench → mixer → Algorithm 1
//! → motor commands), for a flight stack that keeps its own rate controller.
//!
//! [`multirotor::MultirotorPipeline`] is the same tick for N rotors (4 to 12), with the rotor-health
//! estimator in the loop.

pub mod multirotor;

use crate::airframe::{Airframe, Wrench};
use crate::error::{check_finite, Error};
use crate::mixer::MixerKind;
use crate::rate_control::{MotorTimeConstants, RateController, RateSetpoint, TorqueEstimator};
use crate::rotor::{RotorSet, ROTORS};
use crate::saturation::{Saturation, Stages};
use crate::scalar::all_finite;
use crate::Real;
use nalgebra::Vector3;

/// Everything a pipeline needs, validated by [`Pipeline::new`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PipelineConfig<T: Real> {
    /// Vehicle mass m, kg (converts c to collective thrust m c, eq. 2).
    pub mass: T,
    /// Rotor geometry and directions (eq. 1).
    pub airframe: Airframe<T>,
    /// Rotor model, fitness factors and limits (eqs. 3–5).
    pub rotors: RotorSet<T>,
    /// Motor time constants for the torque estimator (eq. 7).
    pub motor: MotorTimeConstants<T>,
    /// Control period, s.
    pub sample_time: T,
    /// Body-rate controller.
    pub controller: RateController<T>,
    /// Thrust mixer.
    pub mixer: MixerKind<T>,
    /// Saturation scheme.
    pub saturation: Saturation<T>,
}

/// Control allocation in one call per tick: the desired wrench (body torque η_des N m, collective
/// thrust F = m c N) → thrust mixer (eq. 13, section IV) → Algorithm 1 (section V) → motor commands
/// u_i = u(f_i / γ_i) (eq. 3 inverted). The same path as [`Pipeline::step`] after its rate
/// controller. The parts are validated by their own constructors.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Allocator<T: Real> {
    /// Rotor geometry and directions (eq. 1).
    pub airframe: Airframe<T>,
    /// Rotor model, fitness factors and limits (eqs. 3–5).
    pub rotors: RotorSet<T>,
    /// Thrust mixer.
    pub mixer: MixerKind<T>,
    /// Saturation scheme.
    pub saturation: Saturation<T>,
}

/// What one allocation produced.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Allocation<T: Real> {
    /// Motor commands u_i in `[u_min, u_max]`, finite.
    pub commands: [T; ROTORS],
    /// The rotor thrusts the commands are meant to produce, N.
    pub thrusts: [T; ROTORS],
    /// The wrench the thrusts achieve (κ of the mix), N m and N.
    pub achieved: Wrench<T>,
    /// What the saturation gave up: the desired minus the achieved wrench, N m and N.
    pub unallocated: Wrench<T>,
    /// Which stages of Algorithm 1 acted.
    pub stages: Stages,
    /// Mixer iterations run.
    pub iterations: u8,
}

impl<T: Real> Allocator<T> {
    /// An allocator from its validated parts.
    pub fn new(airframe: Airframe<T>, rotors: RotorSet<T>, mixer: MixerKind<T>, saturation: Saturation<T>) -> Self {
        Self { airframe, rotors, mixer, saturation }
    }

    /// Allocates the desired wrench `desired` (N m, N). A non-finite wrench (or result) is refused
    /// with [`Error::NonFiniteInput`].
    #[inline]
    pub fn allocate(&self, desired: &Wrench<T>) -> Result<Allocation<T>, Error> {
        allocate(&self.airframe, &self.rotors, &self.mixer, &self.saturation, desired)
    }
}

/// Mixer, Algorithm 1 and motor commands for `desired`, the parts of an [`Allocator`] or a
/// [`PipelineConfig`].
#[inline(always)]
fn allocate<T: Real>(
    frame: &Airframe<T>,
    rotors: &RotorSet<T>,
    mixer: &MixerKind<T>,
    saturation: &Saturation<T>,
    desired: &Wrench<T>,
) -> Result<Allocation<T>, Error> {
    if !desired.is_finite() {
        return Err(Error::NonFiniteInput);
    }
    let mix = mixer.solve(frame, rotors, desired);
    let sat = saturation.apply(frame, rotors, desired, &mix);
    let commands = rotors.commands(&sat.thrusts);
    if !all_finite(&commands) || !all_finite(&sat.thrusts) {
        return Err(Error::NonFiniteInput);
    }
    let (a, d) = (&sat.achieved, desired);
    let unallocated = Wrench::new(d.torque - a.torque, d.collective_thrust - a.collective_thrust);
    Ok(Allocation {
        commands,
        thrusts: sat.thrusts,
        achieved: sat.achieved,
        unallocated,
        stages: sat.stages,
        iterations: mix.iterations,
    })
}

/// One tick's inputs.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PipelineInput<T: Real> {
    /// ω_des and ω̇_des from the high-level controller, body frame.
    pub setpoint: RateSetpoint<T>,
    /// Desired mass-normalized collective thrust c_des, m/s².
    pub collective_thrust: T,
    /// Measured body rates ω̂ (gyro), rad/s.
    pub rate: Vector3<T>,
}

/// One tick's outputs.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PipelineOutput<T: Real> {
    /// Motor commands u_i in `[u_min, u_max]`, finite.
    pub commands: [T; ROTORS],
    /// The rotor thrusts the commands are meant to produce, N.
    pub thrusts: [T; ROTORS],
    /// The mixer inputs: η_des (N m) from the rate controller and m c_des (N).
    pub desired: Wrench<T>,
    /// The wrench the thrusts achieve (κ of the mix), N m and N.
    pub achieved: Wrench<T>,
    /// Which stages of Algorithm 1 acted.
    pub stages: Stages,
    /// Mixer iterations run.
    pub iterations: u8,
}

/// A tick refused because of non-finite inputs or a non-finite result; `commands` are the safe
/// commands that were sent instead.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Fault<T: Real> {
    /// Why the tick was refused.
    pub error: Error,
    /// The safe commands (the last valid ones; `u_min` before the first valid tick).
    pub commands: [T; ROTORS],
}

/// The low-level controller: owns the torque-estimator state between ticks. Never allocates.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Pipeline<T: Real> {
    config: PipelineConfig<T>,
    estimator: TorqueEstimator<T>,
    safe: [T; ROTORS],
}

impl<T: Real> Pipeline<T> {
    /// Validates the configuration and starts the torque estimate at hover thrust (m g / 4 each).
    pub fn new(config: PipelineConfig<T>) -> Result<Self, Error> {
        check_finite(&[config.mass, config.sample_time])?;
        if config.mass <= T::zero() {
            return Err(Error::InvalidMass);
        }
        let hover = [config.mass * T::lit(crate::GRAVITY / ROTORS as f64); ROTORS];
        let estimator = TorqueEstimator::new(&config.motor, config.sample_time, hover)?;
        let safe = [config.rotors.model().command_range().0; ROTORS];
        Ok(Self { config, estimator, safe })
    }

    /// The configuration.
    pub fn config(&self) -> &PipelineConfig<T> {
        &self.config
    }

    /// The torque estimator (its thrust estimates f̂_i).
    pub fn estimator(&self) -> &TorqueEstimator<T> {
        &self.estimator
    }

    /// Restarts the torque estimate from the given rotor thrusts (N), e.g. after the motors were off.
    pub fn reset(&mut self, thrusts: [T; ROTORS]) {
        self.estimator.reset(thrusts);
    }

    /// One control tick. See the module documentation for the stages and the fault behaviour.
    #[inline]
    pub fn step(&mut self, input: &PipelineInput<T>) -> Result<PipelineOutput<T>, Fault<T>> {
        let sp = &input.setpoint;
        let values = [
            sp.rate.x,
            sp.rate.y,
            sp.rate.z,
            sp.rate_derivative.x,
            sp.rate_derivative.y,
            sp.rate_derivative.z,
            input.collective_thrust,
            input.rate.x,
            input.rate.y,
            input.rate.z,
        ];
        if !all_finite(&values) {
            return Err(self.fault(Error::NonFiniteInput));
        }
        let c = &self.config;
        let torque_estimate = self.estimator.torque(&c.airframe, &c.rotors);
        let torque = c.controller.torque(sp, &input.rate, &torque_estimate);
        let desired = Wrench::new(torque, c.mass * input.collective_thrust);
        let a = match allocate(&c.airframe, &c.rotors, &c.mixer, &c.saturation, &desired) {
            Ok(a) => a,
            Err(e) => return Err(self.fault(e)),
        };
        self.estimator.step(&a.thrusts);
        self.safe = a.commands;
        Ok(PipelineOutput {
            commands: a.commands,
            thrusts: a.thrusts,
            desired,
            achieved: a.achieved,
            stages: a.stages,
            iterations: a.iterations,
        })
    }

    fn fault(&self, error: Error) -> Fault<T> {
        Fault { error, commands: self.safe }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::reference;

    fn pipeline() -> Pipeline<f64> {
        Pipeline::new(reference::paper_pipeline_config(0.001).unwrap()).unwrap()
    }

    fn hover_input() -> PipelineInput<f64> {
        PipelineInput {
            setpoint: RateSetpoint { rate: Vector3::zeros(), rate_derivative: Vector3::zeros() },
            collective_thrust: crate::GRAVITY,
            rate: Vector3::zeros(),
        }
    }

    #[test]
    fn hover_gives_equal_commands_at_hover_thrust() {
        let mut p = pipeline();
        let out = p.step(&hover_input()).unwrap();
        let hover = 0.503 * crate::GRAVITY / 4.0;
        for i in 0..4 {
            approx::assert_relative_eq!(out.thrusts[i], hover, max_relative = 1e-9);
            approx::assert_relative_eq!(p.config().rotors.model().thrust(out.commands[i]), hover, max_relative = 1e-9);
        }
        assert!(out.stages.none());
    }

    #[test]
    fn non_finite_inputs_never_reach_the_motors() {
        let mut p = pipeline();
        let good = p.step(&hover_input()).unwrap();
        for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
            let mut i = hover_input();
            i.rate.y = bad;
            let fault = p.step(&i).unwrap_err();
            assert_eq!(fault.error, Error::NonFiniteInput);
            assert_eq!(fault.commands, good.commands);
            let mut i = hover_input();
            i.collective_thrust = bad;
            assert_eq!(p.step(&i).unwrap_err().commands, good.commands);
        }
        let fresh = pipeline().step(&PipelineInput { collective_thrust: f64::NAN, ..hover_input() }).unwrap_err();
        assert_eq!(fresh.commands, [-1.0; 4]);
    }

    #[test]
    fn invalid_configuration_is_rejected() {
        let mut c = reference::paper_pipeline_config::<f64>(0.001).unwrap();
        c.mass = 0.0;
        assert_eq!(Pipeline::new(c).unwrap_err(), Error::InvalidMass);
        let mut c = reference::paper_pipeline_config::<f64>(0.001).unwrap();
        c.sample_time = -1.0;
        assert_eq!(Pipeline::new(c).unwrap_err(), Error::InvalidSampleTime);
        let mut c = reference::paper_pipeline_config::<f64>(0.001).unwrap();
        c.mass = f64::NAN;
        assert_eq!(Pipeline::new(c).unwrap_err(), Error::NonFiniteParameter);
    }

    #[test]
    fn allocator_is_the_pipeline_after_its_rate_controller() {
        let c = reference::paper_pipeline_config::<f64>(0.001).unwrap();
        let allocator = Allocator::new(c.airframe, c.rotors, c.mixer, c.saturation);
        let mut p = pipeline();
        let mut i = hover_input();
        for yaw_rate in [0.0, 0.2, 50.0] {
            i.setpoint.rate.z = yaw_rate;
            let out = p.step(&i).unwrap();
            let a = allocator.allocate(&out.desired).unwrap();
            assert_eq!((a.commands, a.thrusts, a.achieved), (out.commands, out.thrusts, out.achieved));
            assert_eq!((a.stages, a.iterations), (out.stages, out.iterations));
            assert_eq!(a.unallocated.torque, out.desired.torque - out.achieved.torque);
            assert_eq!(a.stages.has(Stages::YAW), yaw_rate > 10.0, "{:?}", a.stages);
        }
        let nan = Wrench::new(Vector3::new(0.0, f64::NAN, 0.0), 5.0);
        assert_eq!(allocator.allocate(&nan), Err(Error::NonFiniteInput));
    }

    #[test]
    fn saturating_request_reports_the_stage_and_stays_in_limits() {
        let mut p = pipeline();
        let mut i = hover_input();
        i.setpoint.rate.z = 50.0; // a violent yaw-rate step
        let out = p.step(&i).unwrap();
        assert!(out.stages.has(Stages::YAW), "stages {:?}", out.stages);
        let r = &p.config().rotors;
        for k in 0..4 {
            assert!(out.thrusts[k] <= r.upper()[k] && out.thrusts[k] >= r.lower()[k]);
        }
    }
}
