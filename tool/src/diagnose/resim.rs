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
/// (rad/s) and velocity error (m/s, NaN without recorded velocity), and when the attitude error
/// first passed [`DIVERGED_ATTITUDE`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StateErrors {
    /// Attitude error angle, rad.
    pub attitude: f64,
    /// Body-rate error, rad/s.
    pub rate: f64,
    /// Velocity error, m/s.
    pub velocity: f64,
    /// Time from the window start at which the attitude error first exceeded
    /// [`DIVERGED_ATTITUDE`], s; NaN when it never did.
    pub diverged_after: f64,
}

/// An open-loop attitude error beyond this has diverged, rad (30°): past it the RMS over the
/// window measures how far an unstable open loop drifts, not how good the model is.
pub const DIVERGED_ATTITUDE: f64 = std::f64::consts::PI / 6.0;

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
    ///
    /// A model whose open-loop attitude diverged ([`DIVERGED_ATTITUDE`]) in more than half of the
    /// windows gets "diverges within X s" (the median time to divergence over those windows) in
    /// place of its attitude number.
    pub fn rows(&self) -> Vec<(&'static str, String, String)> {
        let deg = 180.0 / std::f64::consts::PI;
        let (n, c) = (&self.nominal, &self.corrected);
        let cell = |v: f64| format!("{v:.4}");
        let attitude = |e: &StateErrors, of: fn(&ResimWindow) -> StateErrors| match self.divergence(of) {
            Some(t) => format!("diverges within {t:.2} s"),
            None => cell(e.attitude * deg),
        };
        [
            ("attitude [°]", n.attitude, attitude(n, |w| w.nominal), attitude(c, |w| w.corrected)),
            ("body rate [rad/s]", n.rate.max(c.rate), cell(n.rate), cell(c.rate)),
            ("velocity [m/s]", n.velocity.max(c.velocity), cell(n.velocity), cell(c.velocity)),
        ]
        .into_iter()
        .filter(|(_, v, _, _)| v.is_finite())
        .map(|(name, _, a, b)| (name, a, b))
        .collect()
    }

    /// The median time to divergence of the windows whose attitude diverged, s, when more than
    /// half of them did, for the errors `of` (nominal or corrected).
    pub fn divergence(&self, of: fn(&ResimWindow) -> StateErrors) -> Option<f64> {
        let times: Vec<f64> = self.windows.iter().map(|w| of(w).diverged_after).filter(|t| t.is_finite()).collect();
        (2 * times.len() > self.windows.len()).then(|| median(times.into_iter()))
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
        // Every window is an independent pair of simulations.
        let spans = window_starts(s, window_s, max_windows);
        let windows = super::engine::par_map(&spans, |&(a, b)| {
            Ok(ResimWindow {
                window: [s.t[a], s.t[b]],
                nominal: errors(nominal, a, b)?,
                corrected: errors(corrected, a, b)?,
            })
        })
        .into_iter()
        .collect::<Result<Vec<_>, DiagnoseError>>()?;
        let med = |f: &dyn Fn(&ResimWindow) -> StateErrors| StateErrors {
            attitude: median(windows.iter().map(|w| f(w).attitude)),
            rate: median(windows.iter().map(|w| f(w).rate)),
            velocity: median(windows.iter().map(|w| f(w).velocity)),
            diverged_after: median(windows.iter().map(|w| f(w).diverged_after)),
        };
        Ok(Resimulation { window_s, nominal: med(&|w| w.nominal), corrected: med(&|w| w.corrected), windows })
    }
}

/// RMS errors of a window re-simulated from row `a` against the recorded rows after it.
fn state_errors(s: &Samples, p: &Resimulated, a: usize) -> StateErrors {
    let (mut ea, mut er, mut ev) = (0.0, 0.0, 0.0);
    let mut diverged_after = f64::NAN;
    for j in 1..p.t.len() {
        let k = a + j;
        let angle = (p.attitude[j].inverse() * s.q[k]).angle();
        if angle > DIVERGED_ATTITUDE && diverged_after.is_nan() {
            diverged_after = s.t[k] - s.t[a];
        }
        ea += angle.powi(2);
        er += (p.gyro[j] - s.gyro_at(k)).norm_squared();
        ev += if s.vel.is_some() { (p.velocity[j] - s.velocity(k)).norm_squared() } else { f64::NAN };
    }
    let n = (p.t.len() - 1).max(1) as f64;
    StateErrors { attitude: (ea / n).sqrt(), rate: (er / n).sqrt(), velocity: (ev / n).sqrt(), diverged_after }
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

#[cfg(test)]
mod tests {
    use super::*;

    fn errors(attitude: f64, diverged_after: f64) -> StateErrors {
        StateErrors { attitude, rate: 0.1, velocity: f64::NAN, diverged_after }
    }

    fn resim(nominal_diverged: &[f64]) -> Resimulation {
        let windows: Vec<ResimWindow> = nominal_diverged
            .iter()
            .enumerate()
            .map(|(i, &t)| ResimWindow {
                window: [i as f64, i as f64 + 0.5],
                nominal: errors(1.2, t),
                corrected: errors(0.01, f64::NAN),
            })
            .collect();
        Resimulation { window_s: 0.5, windows, nominal: errors(1.2, f64::NAN), corrected: errors(0.01, f64::NAN) }
    }

    #[test]
    fn an_attitude_that_diverges_in_most_windows_is_reported_as_a_divergence_time() {
        let r = resim(&[0.1, 0.2, 0.3, f64::NAN]);
        let rows = r.rows();
        assert_eq!(rows[0].1, "diverges within 0.20 s");
        // The corrected model never diverged: its RMS, in degrees.
        assert_eq!(rows[0].2, format!("{:.4}", 0.01_f64.to_degrees()));
        // No recorded velocity: no velocity row.
        assert_eq!(rows.len(), 2);
    }

    #[test]
    fn an_attitude_that_diverges_in_half_the_windows_or_fewer_keeps_its_number() {
        let r = resim(&[0.1, 0.2, f64::NAN, f64::NAN]);
        assert_eq!(r.rows()[0].1, format!("{:.4}", 1.2_f64.to_degrees()));
    }
}
