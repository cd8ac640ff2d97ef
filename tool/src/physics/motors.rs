//! The rotors as actuators: the transport delay of `motor_delay` (a FIFO of commanded thrusts) and
//! the asymmetric first-order thrust lag of eq. (7), in the core's two forms: the thrust rate
//! ḟ = (f_des − f)/α for an integrator ([`MotorLag::rates`]) and the exact step over a held command
//! ([`MotorLag::advance`], [`rotormix::rate_control::LagDecay`]).
//!
//! A rotor's lag state f_i is the thrust it produces in free air at the reference battery voltage,
//! rotor fitness included: its target is the steady thrust f_des,i = γ_i f(u_i(t − d))
//! ([`super::vehicle::Vehicle::steady_thrust`]). Effects that scale thrust or torque (battery sag,
//! ground effect, rotor fault) act on top of it in the plant ([`super::plant::Plant::evaluate`]).

use rotormix::rate_control::MotorTimeConstants;
use std::collections::VecDeque;

/// Commands due within this time of a query count as due (rounding of summed step times), s.
const DUE_SLACK: f64 = 1e-12;

/// The desired thrusts in effect, those still in the delay line, and the time constants.
#[derive(Clone, Debug, PartialEq)]
pub struct MotorLag {
    motor: MotorTimeConstants<f64>,
    delay: f64,
    pending: VecDeque<(f64, Vec<f64>)>,
    desired: Vec<f64>,
}

impl MotorLag {
    /// Rotors with time constants `motor`, transport delay `delay` s (negative counts as 0), and
    /// the desired thrusts `desired` (N) in effect.
    pub fn new(motor: MotorTimeConstants<f64>, delay: f64, desired: Vec<f64>) -> MotorLag {
        MotorLag { motor, delay: delay.max(0.0), pending: VecDeque::new(), desired }
    }

    /// Number of rotors.
    pub fn len(&self) -> usize {
        self.desired.len()
    }

    /// `true` without rotors.
    pub fn is_empty(&self) -> bool {
        self.desired.is_empty()
    }

    /// The transport delay, s.
    pub fn delay(&self) -> f64 {
        self.delay
    }

    /// Desired thrusts (N) commanded at time `t` s: they act from `t + delay` on.
    pub fn command(&mut self, t: f64, desired: Vec<f64>) {
        if self.delay == 0.0 {
            self.pending.clear();
            self.desired = desired;
        } else {
            self.pending.push_back((t + self.delay, desired));
        }
    }

    /// Puts desired thrusts (N) in effect now, bypassing and clearing the delay line.
    pub fn set_desired(&mut self, desired: &[f64]) {
        self.pending.clear();
        self.desired = desired.to_vec();
    }

    /// Puts the commands due by time `t` (s) in effect.
    pub fn advance_to(&mut self, t: f64) {
        while self.pending.front().is_some_and(|(due, _)| *due <= t + DUE_SLACK) {
            self.desired = self.pending.pop_front().map(|(_, f)| f).unwrap_or_default();
        }
    }

    /// When the next delayed command falls due, s (`None`: none pending).
    pub fn next_due(&self) -> Option<f64> {
        self.pending.front().map(|(due, _)| *due)
    }

    /// The desired thrusts in effect, N.
    pub fn desired(&self) -> &[f64] {
        &self.desired
    }

    /// The thrust rates ḟ_i of eq. (7) at lag states `f` (N) under the desired thrusts in effect,
    /// N/s.
    pub fn rates(&self, f: &[f64], out: &mut [f64]) {
        for ((o, &f), &f_des) in out.iter_mut().zip(f).zip(&self.desired) {
            *o = self.motor.thrust_rate(f, f_des);
        }
    }

    /// Moves lag states `f` (N) from time `from` to `to` (s) exactly: eq. (7) solved over each
    /// interval between the commands falling due, which are put in effect on the way.
    pub fn advance(&mut self, f: &mut [f64], from: f64, to: f64) {
        let mut t = from;
        while let Some(due) = self.next_due().filter(|&d| d <= to + DUE_SLACK) {
            self.relax(f, due - t);
            t = t.max(due);
            self.advance_to(due);
        }
        self.relax(f, to - t);
    }

    /// Eq. (7) solved over `dt` s with the desired thrusts in effect held (nothing for dt ≤ 0).
    fn relax(&self, f: &mut [f64], dt: f64) {
        if dt > 0.0 {
            let decay = self.motor.decay(dt);
            for (f, &f_des) in f.iter_mut().zip(&self.desired) {
                *f = decay.relax(*f, f_des);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn a_delayed_step_follows_eq_7_from_its_due_time() {
        let motor = MotorTimeConstants::new(0.011, 0.027).unwrap();
        let mut lag = MotorLag::new(motor, 0.01, vec![1.0, 2.0]);
        lag.command(0.0, vec![2.0, 1.0]);
        let mut f = vec![1.0, 2.0];
        lag.advance(&mut f, 0.0, 0.005);
        assert_eq!(f, vec![1.0, 2.0]);
        lag.advance(&mut f, 0.005, 0.03);
        assert_relative_eq!(f[0], 2.0 - (-0.02f64 / 0.011).exp(), epsilon = 1e-12);
        assert_relative_eq!(f[1], 1.0 + (-0.02f64 / 0.027).exp(), epsilon = 1e-12);
        let mut rates = vec![0.0; 2];
        lag.rates(&f, &mut rates);
        assert_relative_eq!(rates[0], (2.0 - f[0]) / 0.011, epsilon = 1e-12);
        assert_relative_eq!(rates[1], (1.0 - f[1]) / 0.027, epsilon = 1e-12);
    }
}
