//! Sensors and timing: an IMU (gyro and accelerometer with white noise and the model's
//! `gyro_bias` / `acc_bias`), motion capture (position, velocity and attitude with white noise),
//! the latencies between measuring and the controllers seeing a measurement, and the controller
//! rates (low level at a fixed rate with the high-level output held in between).

use super::noise::Rng;
use nalgebra::{UnitQuaternion, Vector3};
use std::collections::VecDeque;

/// Standard deviations of the sensors' white noise, per sample and axis.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SensorNoise {
    /// Gyro, rad/s (default 0.01).
    pub gyro: f64,
    /// Accelerometer, m/s² (default 0.05).
    pub acc: f64,
    /// Motion-capture position, m (default 0.001).
    pub position: f64,
    /// Motion-capture velocity, m/s (default 0.01).
    pub velocity: f64,
    /// Motion-capture attitude, rad, as a small random rotation per axis (default 0.003 ≈ 0.17°).
    pub attitude: f64,
}

impl Default for SensorNoise {
    fn default() -> Self {
        Self { gyro: 0.01, acc: 0.05, position: 0.001, velocity: 0.01, attitude: 0.003 }
    }
}

impl SensorNoise {
    /// Perfect sensors.
    pub fn none() -> Self {
        Self { gyro: 0.0, acc: 0.0, position: 0.0, velocity: 0.0, attitude: 0.0 }
    }
}

/// Rates, step and latencies of the closed loop.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Timing {
    /// Low-level (body-rate controller, pipeline) rate, Hz (default 1000).
    pub low_level_hz: f64,
    /// High-level (position/attitude controller) rate, Hz (default 100); must divide the
    /// low-level rate.
    pub high_level_hz: f64,
    /// Plant integration steps per low-level tick (default 1: a 1 ms RK4 step).
    pub substeps: usize,
    /// Time from an IMU sample to the low-level controller using it, s (default 0).
    pub imu_latency: f64,
    /// Time from a motion-capture sample to the high-level controller using it, s (default 0.005).
    pub mocap_latency: f64,
}

impl Default for Timing {
    fn default() -> Self {
        Self { low_level_hz: 1000.0, high_level_hz: 100.0, substeps: 1, imu_latency: 0.0, mocap_latency: 0.005 }
    }
}

impl Timing {
    /// Low-level period, s.
    pub fn low_level_period(&self) -> f64 {
        1.0 / self.low_level_hz
    }

    /// Plant integration step, s.
    pub fn plant_step(&self) -> f64 {
        self.low_level_period() / self.substeps.max(1) as f64
    }

    /// Low-level ticks per high-level tick (at least 1).
    pub fn ticks_per_high_level(&self) -> usize {
        ((self.low_level_hz / self.high_level_hz).round() as usize).max(1)
    }
}

/// One IMU sample, body frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ImuSample {
    /// Measured body rates, rad/s.
    pub gyro: Vector3<f64>,
    /// Measured specific force, m/s².
    pub acc: Vector3<f64>,
}

/// One motion-capture sample, world frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MocapSample {
    /// Position, m.
    pub position: Vector3<f64>,
    /// Velocity, m/s.
    pub velocity: Vector3<f64>,
    /// Attitude, body → world.
    pub attitude: UnitQuaternion<f64>,
}

/// A pure delay: values pushed at time t are returned from t + delay on.
#[derive(Clone, Debug)]
pub struct DelayLine<T: Copy> {
    delay: f64,
    buffer: VecDeque<(f64, T)>,
}

impl<T: Copy> DelayLine<T> {
    /// A delay of `delay` s.
    pub fn new(delay: f64) -> Self {
        Self { delay: delay.max(0.0), buffer: VecDeque::new() }
    }

    /// Pushes `value` measured at `t` and returns the newest value measured at or before
    /// `t − delay` (the oldest one while the line fills).
    pub fn push(&mut self, t: f64, value: T) -> T {
        self.buffer.push_back((t, value));
        while self.buffer.len() > 1 && self.buffer[1].0 <= t - self.delay + 1e-12 {
            self.buffer.pop_front();
        }
        self.buffer[0].1
    }
}

/// The vehicle's sensors with their noise, offsets and a seeded random stream.
#[derive(Clone, Debug)]
pub struct Sensors {
    noise: SensorNoise,
    gyro_offset: Vector3<f64>,
    acc_offset: Vector3<f64>,
    rng: Rng,
}

impl Sensors {
    /// Sensors with `noise`, constant offsets (from the model's sensor effects) and a seed.
    pub fn new(noise: SensorNoise, gyro_offset: Vector3<f64>, acc_offset: Vector3<f64>, seed: u64) -> Self {
        Self { noise, gyro_offset, acc_offset, rng: Rng::new(seed) }
    }

    /// An IMU sample of the true body rates (rad/s) and specific force (m/s²), body frame.
    pub fn imu(&mut self, rate: &Vector3<f64>, specific_force: &Vector3<f64>) -> ImuSample {
        let (g, a) = (Vector3::repeat(self.noise.gyro), Vector3::repeat(self.noise.acc));
        ImuSample {
            gyro: rate + self.gyro_offset + self.rng.normal3(&g),
            acc: specific_force + self.acc_offset + self.rng.normal3(&a),
        }
    }

    /// A motion-capture sample of the true position (m), velocity (m/s) and attitude.
    pub fn mocap(&mut self, position: &Vector3<f64>, velocity: &Vector3<f64>, q: &UnitQuaternion<f64>) -> MocapSample {
        let n = self.noise;
        let tilt = self.rng.normal3(&Vector3::repeat(n.attitude));
        MocapSample {
            position: position + self.rng.normal3(&Vector3::repeat(n.position)),
            velocity: velocity + self.rng.normal3(&Vector3::repeat(n.velocity)),
            attitude: q * UnitQuaternion::from_scaled_axis(tilt),
        }
    }

    /// The random stream (for other seeded processes of the same flight).
    pub fn rng(&mut self) -> &mut Rng {
        &mut self.rng
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn delay_line_delays_by_whole_samples() {
        let mut d = DelayLine::new(0.0025);
        let out: Vec<i32> = (0..6).map(|k| d.push(k as f64 * 0.001, k)).collect();
        assert_eq!(out, vec![0, 0, 0, 0, 1, 2]);
        let mut z = DelayLine::new(0.0);
        assert_eq!(z.push(0.0, 1), 1);
        assert_eq!(z.push(0.001, 2), 2);
    }

    #[test]
    fn biases_reach_the_measurements() {
        let mut s = Sensors::new(SensorNoise::none(), Vector3::new(0.01, 0.0, 0.0), Vector3::new(0.0, 0.2, 0.0), 1);
        let m = s.imu(&Vector3::zeros(), &Vector3::new(0.0, 0.0, 9.81));
        assert_eq!(m.gyro.x, 0.01);
        assert_eq!(m.acc, Vector3::new(0.0, 0.2, 9.81));
    }
}
