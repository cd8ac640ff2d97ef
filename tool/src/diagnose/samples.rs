//! The recording prepared for the diagnosis: typed per-row values, optional channels with their
//! missing cells filled, logging gaps found, and the zero-phase derivative operator built once.

use super::signal::{segment_of, segments, RowFilter, Segment};
use super::{DiagnoseError, Options};
use crate::recording::Recording;
use nalgebra::{Quaternion, UnitQuaternion, Vector3};
use std::borrow::Cow;

/// A recording in the form the diagnosis stages use. Frames as in the spec: body x forward, y
/// left, z up; world z up; quaternions rotate body into world.
///
/// The columns the diagnosis reads as recorded are the recording's own (borrowed, not copied);
/// only the attitude (normalised) and the optional channels with missing cells (filled) are new.
#[derive(Clone, Debug)]
pub struct Samples<'r> {
    /// Sample times, s.
    pub t: &'r [f64],
    /// Motor commands `u[rotor][row]`.
    pub u: &'r [Vec<f64>],
    /// Gyro, rad/s, body: `gyro[axis][row]` ([`Samples::gyro_at`]).
    pub gyro: &'r [Vec<f64>; 3],
    /// Accelerometer specific force, m/s², body: `acc[axis][row]` ([`Samples::acc_at`]).
    pub acc: &'r [Vec<f64>; 3],
    /// Attitude, body into world.
    pub q: Vec<UnitQuaternion<f64>>,
    /// Velocity, m/s, world: `vel[axis][row]` (missing cells interpolated), if recorded
    /// ([`Samples::velocity`]).
    pub vel: Option<[Cow<'r, [f64]>; 3]>,
    /// Height above ground (pos_z), m, if recorded.
    pub height: Option<Cow<'r, [f64]>>,
    /// Battery voltage, V, if recorded.
    pub vbat: Option<Cow<'r, [f64]>>,
    /// Rotor speeds `w[rotor][row]`, rad/s, if recorded.
    pub w: Option<Vec<Cow<'r, [f64]>>>,
    /// Runs of rows without logging gaps.
    pub segments: Vec<Segment>,
    /// The zero-phase derivative (local quadratic) operator.
    pub derivative: RowFilter,
    /// Rows holding a repaired single-sample glitch ([`crate::recording::glitch`]): kept out of
    /// every fit and noise floor, with the rows whose derivative reaches them.
    pub glitch_rows: Vec<usize>,
    /// Notes for the report (channels dropped, gaps found).
    pub notes: Vec<String>,
}

impl<'r> Samples<'r> {
    /// Number of rows.
    pub fn len(&self) -> usize {
        self.t.len()
    }

    /// `true` without rows.
    pub fn is_empty(&self) -> bool {
        self.t.is_empty()
    }

    /// Covered duration, s: the time inside the segments, logging gaps left out, so that every
    /// rate, block and fold counts only the time that was recorded.
    pub fn duration(&self) -> f64 {
        self.segments.iter().map(|g| self.t[g.end - 1] - self.t[g.start]).sum()
    }

    /// The segments of a subset of rows (`rows` increasing, e.g. a design's): runs of `rows` that
    /// lie in one segment of the recording, as index ranges into `rows`. A window over the subset
    /// then never spans a logging gap.
    pub fn segments_of(&self, rows: &[usize]) -> Vec<Segment> {
        super::signal::subset_segments(&self.segments, rows)
    }

    /// Covered time of each row, s: the time since the first row with the logging gaps cut out
    /// (what folds are laid out on).
    pub fn covered_time(&self) -> Vec<f64> {
        let mut out = vec![0.0; self.len()];
        let mut offset = 0.0;
        for g in &self.segments {
            let t0 = self.t[g.start];
            for (o, &t) in out[g.start..g.end].iter_mut().zip(&self.t[g.start..g.end]) {
                *o = offset + (t - t0);
            }
            offset += self.t[g.end - 1] - t0;
        }
        out
    }

    /// Row `k`'s rotor accelerations, rad/s² (the central differences of the recorded speeds
    /// within its segment, [`central_difference`]), written to `out`; nothing without speeds.
    pub fn rotor_accelerations(&self, k: usize, out: &mut [f64]) {
        let Some(w) = &self.w else { return };
        let seg = self.segments[segment_of(&self.segments, k)];
        for (o, x) in out.iter_mut().zip(w) {
            *o = central_difference_at(self.t, x, &seg, k);
        }
    }

    /// Number of rotors.
    pub fn rotors(&self) -> usize {
        self.u.len()
    }

    /// Prepares a recording for `rotors` rotors.
    pub fn new(rec: &'r Recording, rotors: usize, opts: &Options) -> Result<Samples<'r>, DiagnoseError> {
        check_shape(rec, rotors)?;
        let n = rec.len();
        let q = (0..n)
            .map(|k| {
                UnitQuaternion::from_quaternion(Quaternion::new(rec.q[0][k], rec.q[1][k], rec.q[2][k], rec.q[3][k]))
            })
            .collect();
        let segments = segments(&rec.t, opts.gap_factor);
        let mut notes = Vec::new();
        if segments.len() > 1 {
            let gaps: f64 = segments.windows(2).map(|w| rec.t[w[1].start] - rec.t[w[0].end - 1]).sum();
            notes.push(format!(
                "{} logging gaps ({gaps:.1} s in all): no derivative or fit across them; rates, noise blocks and \
                 folds count only the recorded time",
                segments.len() - 1
            ));
        }
        let glitch_rows: Vec<usize> = {
            let mut rows: Vec<usize> = rec.glitches.iter().map(|g| g.row).filter(|&k| k < n).collect();
            rows.dedup();
            rows
        };
        if !rec.glitches.is_empty() {
            let list: Vec<String> = rec
                .glitches
                .iter()
                .take(5)
                .map(|g| {
                    format!("{} = {:e} at t = {:.3} s (row {})", g.column, g.value, rec.t[g.row.min(n - 1)], g.row)
                })
                .collect();
            notes.push(format!(
                "{} single-sample glitch{} repaired and kept out of the fits and noise floors: {}{}",
                rec.glitches.len(),
                if rec.glitches.len() == 1 { "" } else { "es" },
                list.join("; "),
                if rec.glitches.len() > 5 { "; …" } else { "" }
            ));
        }
        let mut optional = |name: &str, col: &'r [f64]| {
            let filled = fill_missing(col);
            if filled.is_none() {
                notes.push(format!("`{name}` is missing on more than half of the rows: not used"));
            }
            filled
        };
        let vel = match &rec.vel {
            Some(c) => match (optional("vel_x", &c[0]), optional("vel_y", &c[1]), optional("vel_z", &c[2])) {
                (Some(x), Some(y), Some(z)) => Some([x, y, z]),
                _ => None,
            },
            None => None,
        };
        let height = rec.pos.as_ref().and_then(|p| optional("pos_z", &p[2]));
        let vbat = rec.vbat.as_ref().and_then(|v| optional("vbat", v));
        let w: Option<Vec<Cow<'r, [f64]>>> = rec
            .w
            .as_ref()
            .and_then(|w| w.iter().enumerate().map(|(i, c)| optional(&format!("w{}", i + 1), c)).collect());
        let min_side = opts.derivative_min_side;
        let derivative = RowFilter::derivative(&rec.t, &segments, opts.derivative_half_window_s, min_side);
        Ok(Samples {
            t: &rec.t,
            u: &rec.u,
            gyro: &rec.gyro,
            acc: &rec.acc,
            q,
            vel,
            height,
            vbat,
            w,
            segments,
            derivative,
            glitch_rows,
            notes,
        })
    }

    /// The options with the cross-validation folds this recording supports: `opts.folds`, or
    /// fewer (at least 2) so that each fold spans `opts.min_fold_s`; with fewer folds, the folds
    /// allowed not to improve shrink in proportion (to none below 5 folds by default). The
    /// second value is `true` when the folds were reduced.
    pub fn fold_options(&self, opts: &Options) -> (Options, bool) {
        let supported = (self.duration() / opts.min_fold_s.max(1e-9)).floor() as usize;
        let folds = supported.clamp(2, opts.folds.max(2));
        if folds >= opts.folds {
            return (opts.clone(), false);
        }
        let mut short = opts.clone();
        short.folds = folds;
        short.folds_allowed_worse = opts.folds_allowed_worse * folds / opts.folds.max(1);
        (short, true)
    }

    /// Gyro at row `k`, rad/s, body.
    pub fn gyro_at(&self, k: usize) -> Vector3<f64> {
        column_vector(self.gyro, k)
    }

    /// Accelerometer specific force at row `k`, m/s², body.
    pub fn acc_at(&self, k: usize) -> Vector3<f64> {
        column_vector(self.acc, k)
    }

    /// World-frame velocity at row `k`, m/s (zero without velocity).
    pub fn velocity(&self, k: usize) -> Vector3<f64> {
        self.vel.as_ref().map_or(Vector3::zeros(), |v| column_vector(v, k))
    }

    /// Body-frame velocity at row `k`, m/s (zero without velocity).
    pub fn body_velocity(&self, k: usize) -> Vector3<f64> {
        match &self.vel {
            Some(v) => self.q[k].inverse_transform_vector(&column_vector(v, k)),
            None => Vector3::zeros(),
        }
    }
}

/// Row `k` of three columns as a vector.
fn column_vector<C: AsRef<[f64]>>(c: &[C; 3], k: usize) -> Vector3<f64> {
    Vector3::new(c[0].as_ref()[k], c[1].as_ref()[k], c[2].as_ref()[k])
}

fn check_shape(rec: &Recording, rotors: usize) -> Result<(), DiagnoseError> {
    let n = rec.len();
    let bad = |what: &str| Err(DiagnoseError::InvalidRecording(what.to_string()));
    if rec.u.len() != rotors {
        return Err(DiagnoseError::InvalidRecording(format!(
            "{} motor command columns for a model with {rotors} rotors",
            rec.u.len()
        )));
    }
    let cols = rec.u.iter().chain(&rec.gyro).chain(&rec.acc).chain(&rec.q);
    if cols.clone().any(|c| c.len() != n) {
        return bad("columns of unequal length");
    }
    if cols.flat_map(|c| c.iter()).any(|x| !x.is_finite()) {
        return bad("a required column holds a non-finite value");
    }
    if rec.t.windows(2).any(|w| w[1].partial_cmp(&w[0]) != Some(std::cmp::Ordering::Greater))
        || rec.t.iter().any(|t| !t.is_finite())
    {
        return bad("time is not strictly increasing");
    }
    Ok(())
}

/// Linear interpolation over missing (non-finite) cells, holding the first and last values
/// (`x` itself when none is missing); `None` when more than half of the cells are missing.
pub fn fill_missing(x: &[f64]) -> Option<Cow<'_, [f64]>> {
    if !x.is_empty() && x.iter().all(|v| v.is_finite()) {
        return Some(Cow::Borrowed(x));
    }
    let known: Vec<usize> = (0..x.len()).filter(|&k| x[k].is_finite()).collect();
    if known.len() * 2 < x.len() || known.is_empty() {
        return None;
    }
    let mut out = x.to_vec();
    let mut prev: Option<usize> = None;
    for &k in &known {
        match prev {
            None => out[..k].fill(x[k]),
            Some(p) => {
                for (j, o) in out.iter_mut().enumerate().take(k).skip(p + 1) {
                    *o = x[p] + (x[k] - x[p]) * (j - p) as f64 / (k - p) as f64;
                }
            }
        }
        prev = Some(k);
    }
    let last = *known.last()?;
    let v = x[last];
    out[last..].fill(v);
    Some(Cow::Owned(out))
}

/// Central differences within segments (one-sided at segment ends), per second.
pub fn central_difference(t: &[f64], x: &[f64], segs: &[Segment]) -> Vec<f64> {
    let mut out = vec![0.0; x.len()];
    for s in segs {
        for (k, o) in out.iter_mut().enumerate().take(s.end).skip(s.start) {
            *o = central_difference_at(t, x, s, k);
        }
    }
    out
}

/// The central difference of [`central_difference`] at row `k` of segment `s` (0 in a segment of
/// one row).
fn central_difference_at(t: &[f64], x: &[f64], s: &Segment, k: usize) -> f64 {
    if s.len() < 2 {
        return 0.0;
    }
    let a = if k > s.start { k - 1 } else { k };
    let b = if k + 1 < s.end { k + 1 } else { k };
    (x[b] - x[a]) / (t[b] - t[a])
}
