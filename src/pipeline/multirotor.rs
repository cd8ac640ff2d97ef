//! The low-level pipeline for N rotors (4 ≤ N ≤ [`MAX_ROTORS`]) in one call per control tick:
//! (ω_des, ω̇_des, c_des, ω̂) → body-rate controller (eq. 12) → the N-rotor allocation
//! ([`MultirotorAllocator`]: the iterative mixer of eq. 13 for N rotors, then Algorithm 1
//! generalized with strict priorities: roll/pitch, collective thrust, yaw) → motor commands
//! u_i = u(f_i / γ_i) (eq. 3 inverted), optionally with the rotor-health estimator in the loop.
//!
//! The same stages as the quadrotor [`super::Pipeline`], with these differences:
//! * the torque estimate η̂ of eq. (6) is eq. (1N) at the estimated thrusts f̂_i (eq. 7 stepped
//!   exactly by [`LagDecay::relax`]) with κ_i = κ(f̂_i);
//! * the output reports the axes that gave way (for anti-windup: the unallocated wrench) instead of
//!   the quadrotor's stage bits;
//! * with a [`HealthConfig`], each tick steps a [`RotorHealthEstimator`] with the gyro, the
//!   accelerometer's specific force along body z and the commands sent. From its first detection
//!   on a rotor, that rotor's estimated fitness γ̂_i goes to the allocation every tick; once γ̂_i is
//!   below the estimator's `failed_below` the rotor is marked failed for good (the allocation then
//!   drops the axes it can no longer reach, yaw first). The other rotors keep their configured
//!   fitness, so estimation noise on healthy rotors never reaches the motors.
//!
//! Non-finite inputs never reach the motors: [`MultirotorPipeline::step`] returns a
//! [`MultirotorFault`] carrying the safe commands (the last commands that passed every check;
//! `u_min` before the first) and leaves the torque estimate untouched; the health estimator still
//! sees the commands that were sent.
//!
//! Frames and units: body frame x forward, y left, z up; rates rad/s, torques N m, thrusts N,
//! c_des and the specific force m/s². No heap: every per-rotor quantity is a [`PerRotor`] array
//! (entries ≥ N are 0 or `u_min`).

use crate::airframe::Wrench;
use crate::error::{check_finite, Error};
use crate::health::{Detection, HealthConfig, HealthInput, RotorHealthEstimator};
use crate::multirotor::{Multirotor, MultirotorAllocation, MultirotorAllocator, PerRotor, MAX_ROTORS};
use crate::pipeline::PipelineInput;
use crate::rate_control::{LagDecay, MotorTimeConstants, RateController};
use crate::scalar::all_finite;
use crate::Real;
use nalgebra::Vector3;

/// Everything an N-rotor pipeline needs, validated by [`MultirotorPipeline::new`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MultirotorPipelineConfig<T: Real> {
    /// Vehicle mass m, kg (converts c to collective thrust m c, eq. 2).
    pub mass: T,
    /// The airframe: rotor positions, spin directions, rotor model, per-rotor fitness, limits and
    /// failed flags (eqs. 1N, 3–5).
    pub frame: Multirotor<T>,
    /// The allocation: mixer iterations, prioritized saturation or clipping.
    pub allocator: MultirotorAllocator,
    /// Motor time constants for the torque estimate (eq. 7).
    pub motor: MotorTimeConstants<T>,
    /// Control period, s.
    pub sample_time: T,
    /// Body-rate controller (eq. 12 or the proportional one; both output body torques).
    pub controller: RateController<T>,
    /// The rotor-health estimator's parameters; `None`: no estimator, the fitness stays as given.
    pub health: Option<HealthConfig<T>>,
}

/// One tick's outputs.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MultirotorPipelineOutput<T: Real> {
    /// The allocation: commands (finite, in the command range), thrusts, the allocated and
    /// unallocated wrench, the axes that gave way or are unreachable.
    pub allocation: MultirotorAllocation<T>,
    /// The allocation's input: η_des (N m) from the rate controller and m c_des (N).
    pub desired: Wrench<T>,
    /// A sudden rotor loss the health estimator detected at this tick.
    pub detection: Option<Detection<T>>,
}

/// A tick refused because of non-finite inputs or a non-finite result.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MultirotorFault<T: Real> {
    /// Why the tick was refused.
    pub error: Error,
    /// The safe commands sent instead (the last valid ones; `u_min` before the first valid tick).
    pub commands: PerRotor<T>,
    /// A sudden rotor loss the health estimator detected at this tick (it still saw the commands).
    pub detection: Option<Detection<T>>,
}

/// The rotor-health estimator in the loop and the rotors it has detected.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Health<T: Real> {
    estimator: RotorHealthEstimator<T>,
    tracked: [bool; MAX_ROTORS],
}

/// The N-rotor low-level controller: owns the thrust estimate, the airframe's fitness as estimated
/// in flight, and the last safe commands. Never allocates.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MultirotorPipeline<T: Real> {
    config: MultirotorPipelineConfig<T>,
    decay: LagDecay<T>,
    estimate: PerRotor<T>,
    safe: PerRotor<T>,
    health: Option<Health<T>>,
}

impl<T: Real> MultirotorPipeline<T> {
    /// Validates the configuration and starts the thrust estimate at the allocation of a hover
    /// (zero torque, collective thrust m g) on the configured airframe.
    pub fn new(config: MultirotorPipelineConfig<T>) -> Result<Self, Error> {
        check_finite(&[config.mass, config.sample_time])?;
        if config.mass <= T::zero() {
            return Err(Error::InvalidMass);
        }
        if config.sample_time <= T::zero() {
            return Err(Error::InvalidSampleTime);
        }
        let estimate = Self::hover(&config)?;
        let health = match config.health {
            Some(h) => {
                Some(Health { estimator: RotorHealthEstimator::new(&config.frame, h)?, tracked: [false; MAX_ROTORS] })
            }
            None => None,
        };
        let decay = config.motor.decay(config.sample_time);
        let safe = [config.frame.model().command_range().0; MAX_ROTORS];
        Ok(Self { config, decay, estimate, safe, health })
    }

    /// The rotor thrusts of a hover on the configured airframe, N.
    fn hover(config: &MultirotorPipelineConfig<T>) -> Result<PerRotor<T>, Error> {
        let weight = config.mass * T::lit(crate::GRAVITY);
        Ok(config.allocator.allocate(&config.frame, &Wrench::new(Vector3::zeros(), weight))?.thrusts)
    }

    /// The airframe as the allocation sees it now (fitness and failed flags included).
    pub fn frame(&self) -> &Multirotor<T> {
        &self.config.frame
    }

    /// The configuration, with the airframe as it is now.
    pub fn config(&self) -> &MultirotorPipelineConfig<T> {
        &self.config
    }

    /// The estimated rotor thrusts f̂_i (eq. 7), N.
    pub fn estimated_thrusts(&self) -> &PerRotor<T> {
        &self.estimate
    }

    /// The rotor-health estimator, if configured.
    pub fn health(&self) -> Option<&RotorHealthEstimator<T>> {
        self.health.as_ref().map(|h| &h.estimator)
    }

    /// Restarts the thrust estimate from the given thrusts (N), e.g. after the motors were off. A
    /// non-finite thrust is refused with [`Error::NonFiniteInput`] and changes nothing.
    pub fn reset(&mut self, thrusts: &PerRotor<T>) -> Result<(), Error> {
        if !all_finite(thrusts) {
            return Err(Error::NonFiniteInput);
        }
        self.estimate = *thrusts;
        Ok(())
    }

    /// Sets rotor `rotor`'s fitness γ by hand (e.g. from a ground test), [`Multirotor::set_fitness`].
    pub fn set_fitness(&mut self, rotor: usize, fitness: T) -> Result<(), Error> {
        self.config.frame.set_fitness(rotor, fitness)
    }

    /// Marks rotor `rotor` failed (or working again), [`Multirotor::set_failed`].
    pub fn set_failed(&mut self, rotor: usize, failed: bool) -> Result<(), Error> {
        self.config.frame.set_failed(rotor, failed)
    }

    /// One control tick with the accelerometer's specific force along body z, m/s² (`None`: not
    /// measured; only the health estimator reads it). See the module documentation.
    pub fn step(
        &mut self,
        input: &PipelineInput<T>,
        specific_force_z: Option<T>,
    ) -> Result<MultirotorPipelineOutput<T>, MultirotorFault<T>> {
        match self.allocate(input) {
            Ok((allocation, desired)) => {
                let n = self.config.frame.len();
                for (e, &f) in self.estimate.iter_mut().zip(&allocation.thrusts).take(n) {
                    *e = self.decay.relax(*e, f);
                }
                self.safe = allocation.commands;
                let detection = self.observe(input.rate, specific_force_z, &allocation.commands);
                Ok(MultirotorPipelineOutput { allocation, desired, detection })
            }
            Err(error) => {
                let commands = self.safe;
                let detection = self.observe(input.rate, specific_force_z, &commands);
                Err(MultirotorFault { error, commands, detection })
            }
        }
    }

    /// Rate controller and allocation of one tick.
    fn allocate(&self, input: &PipelineInput<T>) -> Result<(MultirotorAllocation<T>, Wrench<T>), Error> {
        let sp = &input.setpoint;
        let values = [sp.rate, sp.rate_derivative, input.rate];
        if !values.iter().all(|v| all_finite(v.as_slice())) || !input.collective_thrust.is_finite() {
            return Err(Error::NonFiniteInput);
        }
        let c = &self.config;
        let estimate = c.frame.wrench(&self.estimate, &c.frame.kappa(&self.estimate)).torque;
        let torque = c.controller.torque(sp, &input.rate, &estimate);
        let desired = Wrench::new(torque, c.mass * input.collective_thrust);
        Ok((c.allocator.allocate(&c.frame, &desired)?, desired))
    }

    /// Steps the health estimator with the tick's gyro `rate`, `specific_force_z` and the
    /// `commands` sent, and hands the estimates of the detected rotors to the airframe (module
    /// documentation). A skipped (non-finite) sample changes nothing.
    fn observe(
        &mut self,
        rate: Vector3<T>,
        specific_force_z: Option<T>,
        commands: &PerRotor<T>,
    ) -> Option<Detection<T>> {
        let h = self.health.as_mut()?;
        let input = HealthInput { rate, specific_force_z, commands: *commands };
        let detection = h.estimator.step(&input).ok().flatten();
        if let Some(tracked) = detection.and_then(|d| h.tracked.get_mut(d.rotor)) {
            *tracked = true;
        }
        let frame = &mut self.config.frame;
        let n = frame.len();
        for (i, (&tracked, &gamma)) in h.tracked.iter().zip(h.estimator.gamma()).enumerate().take(n) {
            if !tracked || !frame.working(i) {
                continue;
            }
            // Both calls fail only for an index ≥ N or γ outside [0, 2]; the estimator keeps γ̂ in
            // [0, GAMMA_MAX] and i < N.
            let _ = if h.estimator.failed(i) { frame.set_failed(i, true) } else { frame.set_fitness(i, gamma) };
        }
        detection
    }
}

#[cfg(test)]
mod tests;
