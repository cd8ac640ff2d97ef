//! Show the fit improve in the states: open-loop re-simulation over short windows with the nominal
//! and the corrected model ([`crate::sim::resimulate`], the simulated vehicle started from the
//! recorded state at each window start and driven by the recorded commands), scored by the RMS
//! error of the re-simulated attitude, body rates and velocity against the recorded ones. The HTML
//! report plots some of the same windows with the same re-simulation.

use super::samples::Samples;
use super::DiagnoseError;
use crate::model::VehicleModel;
use crate::recording::Recording;
use crate::sim::{resimulate, ResimOptions, Resimulated, SimError};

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

impl Resimulation {
    /// Re-simulates up to `max_windows` windows of `window_s` s spread over the recording `rec`
    /// (prepared as `s`) with both models.
    pub fn run(
        rec: &Recording,
        s: &Samples,
        nominal: &VehicleModel,
        corrected: &VehicleModel,
        window_s: f64,
        max_windows: usize,
    ) -> Result<Resimulation, DiagnoseError> {
        let errors = |m: &VehicleModel, a: usize, b: usize| -> Result<StateErrors, DiagnoseError> {
            let p = resimulate(m, rec, a..b + 1, &ResimOptions::default()).map_err(|e| match e {
                SimError::Model(e) => DiagnoseError::InvalidModel(e),
                SimError::Recording(r) => DiagnoseError::InvalidRecording(r),
            })?;
            Ok(state_errors(s, &p, a))
        };
        let windows = window_starts(s, window_s, max_windows)
            .into_iter()
            .map(|(a, b)| {
                Ok(ResimWindow {
                    window: [s.t[a], s.t[b]],
                    nominal: errors(nominal, a, b)?,
                    corrected: errors(corrected, a, b)?,
                })
            })
            .collect::<Result<Vec<_>, DiagnoseError>>()?;
        let med = |f: &dyn Fn(&ResimWindow) -> StateErrors| StateErrors {
            attitude: median(windows.iter().map(|w| f(w).attitude)),
            rate: median(windows.iter().map(|w| f(w).rate)),
            velocity: median(windows.iter().map(|w| f(w).velocity)),
        };
        Ok(Resimulation { window_s, nominal: med(&|w| w.nominal), corrected: med(&|w| w.corrected), windows })
    }
}

/// RMS errors of a window re-simulated from row `a` against the recorded rows after it.
fn state_errors(s: &Samples, p: &Resimulated, a: usize) -> StateErrors {
    let (mut ea, mut er, mut ev) = (0.0, 0.0, 0.0);
    for j in 1..p.t.len() {
        let k = a + j;
        ea += (p.attitude[j].inverse() * s.q[k]).angle().powi(2);
        er += (p.gyro[j] - s.gyro[k]).norm_squared();
        ev += s.vel.as_ref().map_or(f64::NAN, |v| (p.velocity[j] - v[k]).norm_squared());
    }
    let n = (p.t.len() - 1).max(1) as f64;
    StateErrors { attitude: (ea / n).sqrt(), rate: (er / n).sqrt(), velocity: (ev / n).sqrt() }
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
