//! Rotor health in flight, closed loop: the two failure flights of the multirotor issue and their
//! healthy twins, flown by the simulator with the core's rotor-health estimator
//! ([`rotormix::health`]) in the loop, its estimates handed to the allocator
//! ([`super::multirotor`]).
//!
//! * the paper's quad whose rotor 2 keeps 75 % of its thrust and drag torque from `ONSET` s on;
//! * a PPNNPN hexa (the hexa X positions, signs + + − − + −) of the paper's rotors and arm (mass
//!   and inertia × 1.5) whose rotor 4 stops. The alternating hexa X of these rotors cannot hold
//!   yaw on five rotors (rotor 1 would have to go below its 0.6 N idle thrust): the loss is
//!   detected as quickly, but the vehicle spins up in yaw and crashes, so the flight uses the
//!   frame built to survive a single loss.
//!
//! Both hover at 1 m (the sensors' default noise, motion capture in the loop), the event at
//! `ONSET` s, and are measured: the detection delay, the rotor named, the estimated fitness at the
//! end, the alarms on any other rotor or before the event (false alarms), and the position error
//! before, right after and after the recovery. The healthy twin is the same flight without the
//! event. `cargo run --release -p rotormix-tool --example health_flights` prints them.

use super::{fly, ControllerConfig, FlightConfig, RateControl, RotorHealth, SimError, Trajectory};
use crate::model::{Geometry, RotorSpec, VehicleModel};
use crate::physics::effects::Effect;
use crate::sim::experiments::lqr_weights_for;
use crate::sim::sensors::SensorNoise;
use nalgebra::Vector3;

/// The time of the loss, s.
pub const ONSET: f64 = 5.0;
/// The flight's length, s.
pub const DURATION: f64 = 12.0;
/// The position error after the recovery is measured from this long after the event, s.
pub const RECOVERY: f64 = 3.0;

const SIGNS: [f64; 6] = [1.0, 1.0, -1.0, -1.0, 1.0, -1.0];

/// The two failure flights.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Failure {
    /// The paper's quad, rotor 2 to γ = 0.75.
    QuadRotor2Weak,
    /// A PPNNPN hexa, rotor 4 lost (γ = 0).
    HexaMotorLost,
}

impl Failure {
    /// Both flights.
    pub const ALL: [Failure; 2] = [Failure::QuadRotor2Weak, Failure::HexaMotorLost];

    /// The failing rotor (1-based) and its fitness from [`ONSET`] on.
    pub fn loss(self) -> (usize, f64) {
        match self {
            Failure::QuadRotor2Weak => (2, 0.75),
            Failure::HexaMotorLost => (4, 0.0),
        }
    }

    /// A short name.
    pub fn label(self) -> &'static str {
        match self {
            Failure::QuadRotor2Weak => "quad, rotor 2 to γ = 0.75",
            Failure::HexaMotorLost => "hexa PPNNPN, rotor 4 lost (γ = 0)",
        }
    }

    /// The healthy vehicle.
    pub fn vehicle(self) -> VehicleModel {
        let quad = VehicleModel::paper_reference();
        match self {
            Failure::QuadRotor2Weak => quad,
            Failure::HexaMotorLost => {
                // Rotors clockwise from 30°, the core's HexaPpnnpn preset.
                let rotors = (0..6)
                    .map(|i| {
                        let a = (30.0 - 60.0 * i as f64).to_radians();
                        RotorSpec { position: [0.17 * a.cos(), 0.17 * a.sin()], direction: SIGNS[i] }
                    })
                    .collect();
                VehicleModel {
                    mass: quad.mass * 1.5,
                    inertia: quad.inertia.map(|j| j * 1.5),
                    geometry: Geometry::Rotors(rotors),
                    ..quad
                }
            }
        }
    }
}

/// What one flight measured.
#[derive(Clone, Debug, PartialEq)]
pub struct HealthFlight {
    /// The flight.
    pub failure: Failure,
    /// Whether the loss happened (false: the healthy twin).
    pub failing: bool,
    /// The first detection of the failing rotor after the event minus [`ONSET`], s.
    pub delay: Option<f64>,
    /// The estimated fitness of the failing rotor at its detection.
    pub gamma_at_detection: Option<f64>,
    /// The estimated fitness of the failing rotor at the end.
    pub gamma_at_end: f64,
    /// Detections before the event or of another rotor (all of them on the healthy twin).
    pub false_alarms: usize,
    /// Largest position error over the 2 s before the event, m.
    pub error_before: f64,
    /// Largest position error from the event to [`RECOVERY`] s after it, m.
    pub error_transient: f64,
    /// Largest position error from [`RECOVERY`] s after the event to the end, m.
    pub error_recovered: f64,
    /// Whether the vehicle crashed.
    pub crashed: bool,
}

/// Flies `failure` (or its healthy twin when `failing` is false) with seed `seed`.
pub fn health_flight(failure: Failure, failing: bool, seed: u64) -> Result<HealthFlight, SimError> {
    let (rotor, gamma) = failure.loss();
    let healthy = failure.vehicle();
    let mut truth = healthy.clone();
    if failing {
        truth.effects.push(Effect::RotorFault { rotor, onset: ONSET, gamma });
    }
    let mut cfg = FlightConfig::new(truth);
    let noise = SensorNoise::default();
    cfg.noise = noise;
    cfg.seed = seed;
    cfg.record_every = 10;
    cfg.duration = Some(DURATION);
    cfg.controller = ControllerConfig {
        rate_control: RateControl::Lqr(lqr_weights_for(&healthy, [20.0, 20.0, 10.0])),
        rotor_health: Some(RotorHealth { gyro_noise: noise.gyro, acc_noise: noise.acc }),
        ..ControllerConfig::default()
    };
    let reference = Trajectory::hover(Vector3::new(0.0, 0.0, 1.0), 0.0, DURATION);
    let flight = fly(&cfg, &reference)?;
    let index = rotor - 1;
    let named = flight.detections.iter().find(|d| failing && d.rotor == index && d.time >= ONSET);
    let false_alarms = flight.detections.iter().filter(|d| !failing || d.rotor != index || d.time < ONSET).count();
    let error = |t0: f64, t1: f64| {
        flight
            .log
            .iter()
            .filter(|r| r.t >= t0 && r.t < t1)
            .map(|r| (r.position - r.reference.position).norm())
            .fold(0.0, f64::max)
    };
    let end = flight.log.last().map_or(0.0, |r| r.t) + 1.0;
    let gamma_at_end = flight.health_gamma.get(index).copied().unwrap_or(f64::NAN);
    Ok(HealthFlight {
        failure,
        failing,
        delay: named.map(|d| d.time - ONSET),
        gamma_at_detection: named.map(|d| d.gamma),
        gamma_at_end,
        false_alarms,
        error_before: error(ONSET - 2.0, ONSET),
        error_transient: error(ONSET, ONSET + RECOVERY),
        error_recovered: error(ONSET + RECOVERY, end),
        crashed: flight.crash.is_some(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Each failure flight: the failing rotor named within 0.2 s, no false alarm, the estimate
    /// within 0.1 of the truth at the end, no crash, and after the recovery the position error back
    /// within 5 cm and at most twice the error before the event plus 2 cm. Its healthy twin raises
    /// no alarm.
    #[test]
    fn failure_flights_are_detected_and_recovered_and_healthy_flights_raise_nothing() {
        for failure in Failure::ALL {
            let f = health_flight(failure, true, 1).unwrap();
            println!("{f:?}");
            let (_, gamma) = failure.loss();
            assert!(!f.crashed, "{f:?}");
            assert!(f.delay.is_some_and(|d| (0.0..0.2).contains(&d)), "{f:?}");
            assert_eq!(f.false_alarms, 0, "{f:?}");
            assert!((f.gamma_at_end - gamma).abs() < 0.1, "{f:?}");
            assert!(f.error_recovered < 0.05 && f.error_recovered < 2.0 * f.error_before + 0.02, "{f:?}");
            let h = health_flight(failure, false, 2).unwrap();
            println!("{h:?}");
            assert_eq!(h.false_alarms, 0, "{h:?}");
            assert!(!h.crashed && h.error_recovered < 0.05, "{h:?}");
        }
    }
}
