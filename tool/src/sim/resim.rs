//! Open-loop re-simulation for the diagnosis: start the plant from a recorded row (attitude, rates,
//! velocity, position and rotor thrusts) and drive it with the recorded motor commands over a short
//! window, returning what the model predicts the sensors would have read.
//!
//! * Initial rates are the recorded gyro minus the model's `gyro_bias`.
//! * Missing `pos_*` start at (0, 0, 100) m (above any ground effect) and missing `vel_*` at rest.
//! * Rotor lag states come from running the motor model (eq. 7, fitness, `motor_delay`) through the
//!   recorded command history of the [`ResimOptions::motor_history`] seconds before the window,
//!   starting from the steady state of the first command there.
//! * Commands are held from their row's time to the next row's; the plant step is at most
//!   [`ResimOptions::max_step`].

use super::motors::MotorBank;
use super::plant::{Plant, PlantOptions, PlantState};
use super::SimError;
use crate::model::VehicleModel;
use crate::recording::Recording;
use nalgebra::{Quaternion, UnitQuaternion, Vector3};
use std::ops::Range;

/// Options of a re-simulation.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ResimOptions {
    /// Plant options.
    pub plant: PlantOptions,
    /// Largest integration step, s (default 0.001).
    pub max_step: f64,
    /// Command history run through the motor model before the window, s (default 0.25: ten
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
pub struct Prediction {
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

fn optional3(col: &Option<[Vec<f64>; 3]>, row: usize, missing: Vector3<f64>) -> Vector3<f64> {
    match col {
        Some(c) if c.iter().all(|v| v[row].is_finite()) => Vector3::new(c[0][row], c[1][row], c[2][row]),
        _ => missing,
    }
}

/// The plant state at recorded row `row`, with rotor lag states `thrusts` (N) and the model's
/// gyro bias removed from the recorded rates.
pub fn state_from_row(model: &VehicleModel, rec: &Recording, row: usize, thrusts: Vec<f64>) -> PlantState {
    let q =
        UnitQuaternion::from_quaternion(Quaternion::new(rec.q[0][row], rec.q[1][row], rec.q[2][row], rec.q[3][row]));
    let bias: Vector3<f64> = model.effects.iter().map(|e| e.gyro_offset()).sum();
    PlantState {
        t: rec.t[row],
        position: optional3(&rec.pos, row, Vector3::new(0.0, 0.0, 100.0)),
        velocity: optional3(&rec.vel, row, Vector3::zeros()),
        attitude: q,
        rate: Vector3::new(rec.gyro[0][row], rec.gyro[1][row], rec.gyro[2][row]) - bias,
        thrusts,
        charge: 0.0,
    }
}

/// The motors at the start of row `row`: the motor bank with its delay line filled from the
/// recording and the rotor lag states (N), from `history` s of recorded commands.
pub fn motors_at(
    model: &VehicleModel,
    rec: &Recording,
    row: usize,
    history: f64,
) -> Result<(MotorBank, Vec<f64>), SimError> {
    let eff = model.effective();
    let delay = eff.effects.iter().map(|e| e.motor_delay()).sum();
    let mut bank = MotorBank::new(&eff, delay)?;
    let t_row = rec.t[row];
    let first = rec.t[..row].partition_point(|&t| t < t_row - history - delay);
    let u0 = commands_at(rec, first);
    bank.set_applied(&u0);
    let mut f: Vec<f64> = (0..bank.len()).map(|i| bank.steady_thrust(i, u0[i])).collect();
    for k in first..row {
        bank.command(rec.t[k], &commands_at(rec, k));
        let (mut t, t_next) = (rec.t[k], rec.t[k + 1]);
        while t < t_next - 1e-12 {
            bank.advance_to(t);
            let h = (t_next - t).min(0.001);
            bank.advance_exact(&mut f, h);
            t += h;
        }
    }
    bank.advance_to(t_row);
    Ok((bank, f))
}

/// Re-simulates `rows` of `rec` open loop with `model` (and all its effects).
pub fn resimulate(
    model: &VehicleModel,
    rec: &Recording,
    rows: Range<usize>,
    opt: &ResimOptions,
) -> Result<Prediction, SimError> {
    if rows.start >= rows.end || rows.end > rec.len() || rec.u.len() != model.rotor_count() {
        return Err(SimError::Recording(format!(
            "window {rows:?} does not fit a recording of {} rows / {} rotors",
            rec.len(),
            rec.u.len()
        )));
    }
    let (bank, f) = motors_at(model, rec, rows.start, opt.motor_history)?;
    let mut plant = Plant::new(model, opt.plant, state_from_row(model, rec, rows.start, f))?;
    *plant.motors_mut() = bank;
    let (g_off, a_off) = (plant.gyro_offset(), plant.acc_offset());
    let mut p = Prediction::default();
    for k in rows.clone() {
        plant.set_vbat(rec.vbat.as_ref().map(|v| v[k]));
        let out = plant.outputs();
        let s = plant.state();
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
        plant.command(&commands_at(rec, k));
        let dt = rec.t[k + 1] - rec.t[k];
        let steps = (dt / opt.max_step).ceil().max(1.0) as usize;
        for _ in 0..steps {
            plant.step(dt / steps as f64);
        }
    }
    Ok(p)
}
