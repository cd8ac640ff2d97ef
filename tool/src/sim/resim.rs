//! Open-loop re-simulation: start the simulated vehicle ([`Simulator`], the one plant evaluation)
//! from a recorded row and drive it with the recorded motor commands over a short window,
//! returning what the model predicts at every row. The diagnosis re-simulates its windows with it
//! ([`crate::diagnose::resim`]) and its HTML report plots the same re-simulation.
//!
//! * Initial attitude, rates (the recorded gyro minus the model's `gyro_bias`), velocity and height
//!   are the recorded ones; a missing velocity starts at rest and a missing height at
//!   `f64::INFINITY` (no ground effect; the horizontal position, which nothing depends on, at 0).
//! * Rotor lag states come from running the motor lag (eq. 7, fitness, `motor_delay`) exactly
//!   through the recorded command history of the [`ResimOptions::motor_history`] seconds before the
//!   window, starting from the steady state of the first command there.
//! * Commands are held from their row's time to the next row's; so are the recorded battery voltage
//!   and, when recorded, the rotor speeds (with their rate of change over the interval as the rotor
//!   accelerations). The plant step is at most [`ResimOptions::max_step`].

use super::plant::{PlantOptions, SimState, Simulator};
use super::SimError;
use crate::model::VehicleModel;
use crate::physics::motors::MotorLag;
use crate::physics::plant::Plant;
use crate::recording::Recording;
use nalgebra::{Quaternion, UnitQuaternion, Vector3};
use std::ops::Range;

/// Options of a re-simulation.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ResimOptions {
    /// Options of the simulated vehicle.
    pub plant: PlantOptions,
    /// Largest integration step, s (default 0.001).
    pub max_step: f64,
    /// Command history run through the motor lag before the window, s (default 0.25: ten
    /// α_down of the reference motors).
    pub motor_history: f64,
}

impl Default for ResimOptions {
    fn default() -> Self {
        Self { plant: PlantOptions::default(), max_step: 0.001, motor_history: 0.25 }
    }
}

/// The model's prediction at each row of a window, in the recording's terms (body frame for the
/// IMU channels, world for position and velocity).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Resimulated {
    /// Row times, s.
    pub t: Vec<f64>,
    /// Predicted gyro (true rates plus `gyro_bias`), rad/s.
    pub gyro: Vec<Vector3<f64>>,
    /// Predicted accelerometer (specific force plus `acc_bias`), m/s².
    pub acc: Vec<Vector3<f64>>,
    /// Predicted angular acceleration, rad/s².
    pub angular_acceleration: Vec<Vector3<f64>>,
    /// Predicted attitude, body → world.
    pub attitude: Vec<UnitQuaternion<f64>>,
    /// Predicted position, m.
    pub position: Vec<Vector3<f64>>,
    /// Predicted velocity, m/s.
    pub velocity: Vec<Vector3<f64>>,
    /// Predicted rotor thrusts (after effect scales), N.
    pub rotor_thrusts: Vec<Vec<f64>>,
    /// Predicted rotor speeds, rad/s.
    pub rotor_speeds: Vec<Vec<f64>>,
    /// Predicted battery voltage, V.
    pub vbat: Vec<f64>,
}

fn commands_at(rec: &Recording, row: usize) -> Vec<f64> {
    rec.u.iter().map(|c| c[row]).collect()
}

fn optional3(col: &Option<[Vec<f64>; 3]>, row: usize) -> Option<Vector3<f64>> {
    match col {
        Some(c) if c.iter().all(|v| v[row].is_finite()) => Some(Vector3::new(c[0][row], c[1][row], c[2][row])),
        _ => None,
    }
}

/// The simulator state at recorded row `row`, with rotor lag states `thrusts` (N) and the plant's
/// gyro offset removed from the recorded rates.
pub fn state_from_row(plant: &Plant, rec: &Recording, row: usize, thrusts: Vec<f64>) -> SimState {
    let q =
        UnitQuaternion::from_quaternion(Quaternion::new(rec.q[0][row], rec.q[1][row], rec.q[2][row], rec.q[3][row]));
    SimState {
        t: rec.t[row],
        position: optional3(&rec.pos, row).unwrap_or(Vector3::new(0.0, 0.0, f64::INFINITY)),
        velocity: optional3(&rec.vel, row).unwrap_or_else(Vector3::zeros),
        attitude: q,
        rate: Vector3::new(rec.gyro[0][row], rec.gyro[1][row], rec.gyro[2][row]) - plant.gyro_offset(),
        thrusts,
        charge: 0.0,
    }
}

/// The motors at the start of row `row`: the motor lag with its delay line filled from the
/// recording and the rotor lag states (N), from `history` s of recorded commands.
pub fn motors_at(plant: &Plant, rec: &Recording, row: usize, history: f64) -> (MotorLag, Vec<f64>) {
    let t_row = rec.t[row];
    let first = rec.t[..row].partition_point(|&t| t < t_row - history - plant.delay());
    let mut f = plant.steady_thrusts(&commands_at(rec, first));
    let mut lag = plant.motor_lag(f.clone());
    for k in first..row {
        lag.command(rec.t[k], plant.steady_thrusts(&commands_at(rec, k)));
        lag.advance(&mut f, rec.t[k], rec.t[k + 1]);
    }
    (lag, f)
}

/// The recorded rotor speeds at row `k` and their rate of change to row `k + 1`, when recorded
/// for every rotor.
fn recorded_speeds(rec: &Recording, k: usize) -> Option<(Vec<f64>, Vec<f64>)> {
    let w = rec.w.as_ref()?;
    let dt = rec.t[k + 1] - rec.t[k];
    let speeds: Vec<f64> = w.iter().map(|c| c[k]).collect();
    let accel: Vec<f64> = w.iter().map(|c| (c[k + 1] - c[k]) / dt).collect();
    (w.len() == rec.u.len() && speeds.iter().chain(&accel).all(|x| x.is_finite())).then_some((speeds, accel))
}

/// Re-simulates `rows` of `rec` open loop with `model` (and all its effects).
pub fn resimulate(
    model: &VehicleModel,
    rec: &Recording,
    rows: Range<usize>,
    opt: &ResimOptions,
) -> Result<Resimulated, SimError> {
    if rows.start >= rows.end || rows.end > rec.len() || rec.u.len() != model.rotor_count() {
        return Err(SimError::Recording(format!(
            "window {rows:?} does not fit a recording of {} rows / {} rotors",
            rec.len(),
            rec.u.len()
        )));
    }
    let rest = SimState::at_rest(Vector3::zeros(), 0.0, vec![0.0; rec.u.len()]);
    let mut sim = Simulator::new(model, opt.plant, rest)?;
    let plant = sim.plant().clone();
    let (lag, f) = motors_at(&plant, rec, rows.start, opt.motor_history);
    sim.set_state(state_from_row(&plant, rec, rows.start, f));
    sim.set_motors(lag);
    let (g_off, a_off) = (plant.gyro_offset(), plant.acc_offset());
    let mut p = Resimulated::default();
    for k in rows.clone() {
        sim.set_vbat(rec.vbat.as_ref().map(|v| v[k]));
        if k + 1 < rec.len() {
            sim.set_rotor_speeds(recorded_speeds(rec, k));
        }
        let out = sim.outputs();
        let s = sim.state();
        p.t.push(s.t);
        p.gyro.push(s.rate + g_off);
        p.acc.push(out.specific_force + a_off);
        p.angular_acceleration.push(out.angular_acceleration);
        p.attitude.push(s.attitude);
        p.position.push(s.position);
        p.velocity.push(s.velocity);
        p.rotor_thrusts.push(out.rotor_thrusts);
        p.rotor_speeds.push(out.rotor_speeds);
        p.vbat.push(out.vbat);
        if k + 1 == rows.end {
            break;
        }
        sim.command(&commands_at(rec, k));
        let dt = rec.t[k + 1] - rec.t[k];
        let steps = (dt / opt.max_step).ceil().max(1.0) as usize;
        for _ in 0..steps {
            sim.step(dt / steps as f64);
        }
    }
    Ok(p)
}
