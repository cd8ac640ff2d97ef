//! Show the fit improve in the states: open-loop re-simulation over short windows, re-initialised
//! from the recording at each window start (attitude, body rates, velocity, height) and driven by
//! the recorded commands through the model's motor dynamics, with the nominal and the corrected
//! model. RK4 at the recorded time steps, using the same plant evaluation as the residuals.
//!
//! (The simulator's own plant can replace this integrator later: it needs only a model, the
//! recorded commands and an initial state; see `docs/diagnosis.md`.)

use super::predict::{lag_run, Plant, PlantState};
use super::samples::Samples;
use super::DiagnoseError;
use crate::model::VehicleModel;
use nalgebra::{Quaternion, UnitQuaternion, Vector3};
use rotormix::GRAVITY;

/// State errors of one window: RMS over the window of the attitude error (rad), body-rate error
/// (rad/s) and velocity error (m/s, NaN without recorded velocity).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StateErrors {
    /// Attitude error angle, rad.
    pub attitude: f64,
    /// Body-rate error, rad/s.
    pub rate: f64,
    /// Velocity error, m/s.
    pub velocity: f64,
}

/// One re-simulated window.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ResimWindow {
    /// Start and end, s.
    pub window: [f64; 2],
    /// Errors of the nominal model.
    pub nominal: StateErrors,
    /// Errors of the corrected model.
    pub corrected: StateErrors,
}

/// All re-simulated windows and their medians.
#[derive(Clone, Debug, PartialEq)]
pub struct Resimulation {
    /// Window length, s.
    pub window_s: f64,
    /// Per window.
    pub windows: Vec<ResimWindow>,
    /// Median errors of the nominal model.
    pub nominal: StateErrors,
    /// Median errors of the corrected model.
    pub corrected: StateErrors,
}

impl Resimulation {
    /// The table both reports print: per state, its label with unit and the median error of the
    /// nominal and of the corrected model (attitude in degrees); states no window measured are left
    /// out.
    pub fn rows(&self) -> Vec<(&'static str, f64, f64)> {
        let deg = 180.0 / std::f64::consts::PI;
        let (n, c) = (&self.nominal, &self.corrected);
        [
            ("attitude [°]", n.attitude * deg, c.attitude * deg),
            ("body rate [rad/s]", n.rate, c.rate),
            ("velocity [m/s]", n.velocity, c.velocity),
        ]
        .into_iter()
        .filter(|(_, a, b)| a.is_finite() || b.is_finite())
        .collect()
    }
}

#[derive(Clone, Copy)]
struct State {
    q: Quaternion<f64>,
    w: Vector3<f64>,
    v: Vector3<f64>,
    z: f64,
}

impl State {
    fn add(&self, d: &State, h: f64) -> State {
        State { q: self.q + d.q * h, w: self.w + d.w * h, v: self.v + d.v * h, z: self.z + d.z * h }
    }
}

/// Re-simulates up to `max_windows` windows of `window_s` s spread over the recording.
pub fn resimulate(
    s: &Samples,
    nominal: &VehicleModel,
    corrected: &VehicleModel,
    window_s: f64,
    max_windows: usize,
) -> Result<Resimulation, DiagnoseError> {
    let pn = Plant::new(nominal)?;
    let pc = Plant::new(corrected)?;
    let (ln, lc) = (lag_run(&pn, s), lag_run(&pc, s));
    let starts = window_starts(s, window_s, max_windows);
    let windows: Vec<ResimWindow> = starts
        .iter()
        .map(|&(a, b)| ResimWindow {
            window: [s.t[a], s.t[b]],
            nominal: run(s, &pn, &ln, a, b),
            corrected: run(s, &pc, &lc, a, b),
        })
        .collect();
    let med = |f: &dyn Fn(&ResimWindow) -> StateErrors| StateErrors {
        attitude: median(windows.iter().map(|w| f(w).attitude)),
        rate: median(windows.iter().map(|w| f(w).rate)),
        velocity: median(windows.iter().map(|w| f(w).velocity)),
    };
    Ok(Resimulation { window_s, nominal: med(&|w| w.nominal), corrected: med(&|w| w.corrected), windows })
}

fn median(x: impl Iterator<Item = f64>) -> f64 {
    let mut v: Vec<f64> = x.filter(|v| v.is_finite()).collect();
    if v.is_empty() {
        return f64::NAN;
    }
    super::signal::median(&mut v)
}

/// Row ranges [a, b] of whole windows inside segments, evenly thinned to at most `max` windows.
fn window_starts(s: &Samples, window_s: f64, max: usize) -> Vec<(usize, usize)> {
    let mut all = Vec::new();
    for seg in &s.segments {
        let mut a = seg.start;
        loop {
            let mut b = a;
            while b + 1 < seg.end && s.t[b] - s.t[a] < window_s {
                b += 1;
            }
            if s.t[b] - s.t[a] < 0.9 * window_s {
                break;
            }
            all.push((a, b));
            a = b;
        }
    }
    let step = (all.len() as f64 / max.max(1) as f64).max(1.0);
    (0..all.len().min(max)).map(|i| all[(i as f64 * step) as usize]).collect()
}

/// Integrates one window and returns its RMS state errors.
fn run(s: &Samples, p: &Plant, lag: &(Vec<f64>, Vec<f64>), a: usize, b: usize) -> StateErrors {
    let nr = p.rotors();
    let mut x = State {
        q: *s.q[a].quaternion(),
        w: s.gyro[a] - p.gyro_offset,
        v: s.vel.as_ref().map_or(Vector3::zeros(), |v| v[a]),
        z: s.height.as_ref().map_or(f64::INFINITY, |h| h[a]),
    };
    let mut scratch = Vec::new();
    let (mut ea, mut er, mut ev) = (0.0, 0.0, 0.0);
    for k in a..b {
        let h = s.t[k + 1] - s.t[k];
        let thr = |j: usize| &lag.0[j * nr..(j + 1) * nr];
        let mid = &lag.1[k * nr..(k + 1) * nr];
        let f = |x: &State, t: f64, phi: &[f64], row: usize, scratch: &mut Vec<f64>| {
            derivative(s, p, x, t, phi, row, scratch)
        };
        let k1 = f(&x, s.t[k], thr(k), k, &mut scratch);
        let k2 = f(&x.add(&k1, 0.5 * h), s.t[k] + 0.5 * h, mid, k, &mut scratch);
        let k3 = f(&x.add(&k2, 0.5 * h), s.t[k] + 0.5 * h, mid, k, &mut scratch);
        let k4 = f(&x.add(&k3, h), s.t[k + 1], thr(k + 1), k + 1, &mut scratch);
        let sum = k1.add(&k2, 2.0).add(&k3, 2.0).add(&k4, 1.0);
        x = x.add(&sum, h / 6.0);
        x.q = x.q.normalize();
        let rec = s.q[k + 1];
        ea += (UnitQuaternion::from_quaternion(x.q).inverse() * rec).angle().powi(2);
        er += (x.w + p.gyro_offset - s.gyro[k + 1]).norm_squared();
        ev += s.vel.as_ref().map_or(f64::NAN, |v| (x.v - v[k + 1]).norm_squared());
    }
    let n = (b - a).max(1) as f64;
    StateErrors { attitude: (ea / n).sqrt(), rate: (er / n).sqrt(), velocity: (ev / n).sqrt() }
}

fn derivative(s: &Samples, p: &Plant, x: &State, t: f64, phi: &[f64], row: usize, scratch: &mut Vec<f64>) -> State {
    let att = UnitQuaternion::from_quaternion(x.q);
    let speeds: Vec<f64> = s.w.as_ref().map_or(Vec::new(), |w| w.iter().map(|c| c[row]).collect());
    let accels: Vec<f64> = s.w_dot.as_ref().map_or(Vec::new(), |w| w.iter().map(|c| c[row]).collect());
    let st = PlantState {
        t,
        attitude: att,
        velocity: x.v,
        rate: x.w,
        height: x.z,
        vbat: s.vbat.as_ref().map(|v| v[row]),
        rotor_speeds: &speeds,
        rotor_accelerations: &accels,
    };
    let out = p.evaluate(&st, phi, scratch);
    let wq = Quaternion::new(0.0, x.w.x, x.w.y, x.w.z);
    State {
        q: x.q * wq * 0.5,
        w: out.angular_acceleration,
        v: att.transform_vector(&out.specific_force) - Vector3::new(0.0, 0.0, GRAVITY),
        z: x.v.z,
    }
}
