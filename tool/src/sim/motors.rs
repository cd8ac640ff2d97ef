//! The rotors as actuators: command limits, the transport delay of `motor_delay` (a command FIFO),
//! the asymmetric first-order thrust lag of eq. (7), and the drag torque of the polynomial (4) at
//! the thrust the lag has reached, so that κ = τ/f varies with thrust as in Fig. 4.
//!
//! Rotor i's lag state f_i is the thrust the rotor produces in free air at the reference battery
//! voltage, rotor fitness included: its target is f_des,i = γ_i f(u_i(t − d)), and its drag
//! torque is τ_i = γ_i τ(u_eff,i) with u_eff,i = f⁻¹(f_i / γ_i). Effects that scale thrust or
//! torque (battery sag, ground effect, rotor fault) act on top of these in the plant.

use crate::model::VehicleModel;
use rotormix::rotor::RotorModel;
use std::collections::VecDeque;

/// The rotors of a vehicle: maps, fitness, time constants, delay and the command in effect.
#[derive(Clone, Debug)]
pub struct MotorBank {
    map: RotorModel<f64>,
    fitness: Vec<f64>,
    alpha_up: f64,
    alpha_down: f64,
    delay: f64,
    fifo: VecDeque<(f64, Vec<f64>)>,
    applied: Vec<f64>,
    started: bool,
}

impl MotorBank {
    /// The rotors of `model` (use the effective model: thrust/torque maps, fitness and time
    /// constants already replaced by their effects); `delay` is the transport delay, s.
    pub fn new(model: &VehicleModel, delay: f64) -> Result<Self, rotormix::Error> {
        let map = model.rotor_model()?;
        let n = model.rotor_count();
        let fitness = model.fitness();
        if fitness.len() != n || fitness.iter().any(|g| !(g.is_finite() && *g > 0.0)) {
            return Err(rotormix::Error::InvalidFitness);
        }
        let m = &model.motor;
        if !(m.alpha_up > 0.0 && m.alpha_down > 0.0) {
            return Err(rotormix::Error::InvalidTimeConstant);
        }
        let idle = vec![map.command_range().0; n];
        Ok(Self {
            map,
            fitness,
            alpha_up: m.alpha_up,
            alpha_down: m.alpha_down,
            delay: delay.max(0.0),
            fifo: VecDeque::new(),
            applied: idle,
            started: false,
        })
    }

    /// Number of rotors.
    pub fn len(&self) -> usize {
        self.fitness.len()
    }

    /// `true` for a vehicle without rotors (never for a valid model).
    pub fn is_empty(&self) -> bool {
        self.fitness.is_empty()
    }

    /// The transport delay, s.
    pub fn delay(&self) -> f64 {
        self.delay
    }

    /// Sends commands at time `t` (s); they are clamped to `[u_min, u_max]` and act from
    /// `t + delay` on. The very first command also acts before that (the vehicle is taken to have
    /// been flying with it); until then the motors idle at `u_min`.
    pub fn command(&mut self, t: f64, u: &[f64]) {
        let (lo, hi) = self.map.command_range();
        let u: Vec<f64> = u.iter().map(|&x| if x.is_finite() { x.clamp(lo, hi) } else { lo }).collect();
        if !self.started {
            self.started = true;
            self.applied = u.clone();
        }
        if self.delay == 0.0 {
            self.fifo.clear();
            self.applied = u;
        } else {
            self.fifo.push_back((t + self.delay, u));
        }
    }

    /// Makes the commands due at time `t` (s) the ones in effect.
    pub fn advance_to(&mut self, t: f64) {
        while self.fifo.front().is_some_and(|(due, _)| *due <= t + 1e-12) {
            self.applied = self.fifo.pop_front().map(|(_, u)| u).unwrap_or_default();
        }
    }

    /// When the next delayed command falls due, s (`None`: none pending).
    pub fn next_due(&self) -> Option<f64> {
        self.fifo.front().map(|(due, _)| *due)
    }

    /// The commands in effect.
    pub fn applied(&self) -> &[f64] {
        &self.applied
    }

    /// Sets the commands in effect directly (bypassing the delay), e.g. when starting a
    /// re-simulation from a recorded row.
    pub fn set_applied(&mut self, u: &[f64]) {
        self.started = true;
        self.fifo.clear();
        self.applied = u.to_vec();
    }

    /// The steady-state thrust γ_i f(u_i) of rotor `i` (0-based) at command `u`, N.
    pub fn steady_thrust(&self, i: usize, u: f64) -> f64 {
        self.fitness[i] * self.map.thrust(u)
    }

    /// The thrust rates ḟ_i of eq. (7) at lag states `f` (N) under the commands in effect, N/s.
    pub fn thrust_rates(&self, f: &[f64], out: &mut [f64]) {
        for i in 0..self.len() {
            let target = self.steady_thrust(i, self.applied[i]);
            let alpha = if target >= f[i] { self.alpha_up } else { self.alpha_down };
            out[i] = (target - f[i]) / alpha;
        }
    }

    /// The drag torque magnitude γ_i τ(f⁻¹(f_i / γ_i)) of rotor `i` at lag state `f_i` (N m).
    pub fn drag_torque(&self, i: usize, f_i: f64) -> f64 {
        let g = self.fitness[i];
        g * self.map.drag_torque(self.map.command(f_i / g))
    }

    /// Advances lag states `f` (N) by `dt` s under the commands in effect, exactly for a held
    /// command (f ← f_des + (f − f_des) e^{−dt/α}).
    pub fn advance_exact(&self, f: &mut [f64], dt: f64) {
        for (i, fi) in f.iter_mut().enumerate() {
            let target = self.steady_thrust(i, self.applied[i]);
            let alpha = if target >= *fi { self.alpha_up } else { self.alpha_down };
            *fi = target + (*fi - target) * (-dt / alpha).exp();
        }
    }
}
