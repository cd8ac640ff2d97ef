//! Single-sample glitches and physically impossible values in a recording.
//!
//! Loggers sometimes write one corrupted sample: a bit flip (1e20), the float-max sentinel
//! (3.4e38) or a stale register. One such cell is enough to wreck a least-squares fit or a noise
//! floor, so every sensor column is screened with robust statistics before anything uses it: the
//! deviation of each sample from the mean of its two neighbours, e_k = x_k − (x_{k−1} + x_{k+1})/2,
//! is compared with the column's robust scale σ = 1.4826 × median|e − median e| (the MAD, which
//! a few glitches cannot move). A sample is a glitch when |e_k| > [`GLITCH_SIGMAS`] σ (and more
//! than the column's robust span and [`GLITCH_STEPS`] typical steps) and its two
//! neighbours agree with each other and with their own outer neighbours (|x_{k+1} − x_{k−1}|,
//! |x_{k+2} − x_{k+1}|, |x_{k−1} − x_{k−2}| < [`NEIGHBOUR_AGREEMENT`] |e_k|): the shape of a
//! spike, not of a step, a fast manoeuvre or an oscillation at the Nyquist rate. A glitch is replaced by the mean of its
//! neighbours and listed ([`Glitch`]); the diagnosis keeps its rows out of every fit and noise
//! floor. Values that remain outside [`limit`] after the repair are refused.

use super::Recording;

/// A sample departing from its neighbours by more than this many robust SDs can be a glitch.
pub const GLITCH_SIGMAS: f64 = 30.0;
/// … if its two neighbours differ from each other by less than this fraction of the departure.
pub const NEIGHBOUR_AGREEMENT: f64 = 0.2;
/// … and by more than this multiple of the column's robust span (0.5 % to 99.5 % quantiles) and
/// [`GLITCH_STEPS`] typical steps, so that quantised or piecewise-linear signals (a MAD of 0)
/// never make a 1-LSB blip a glitch.
pub const GLITCH_SPAN: f64 = 1.0;
/// … and by more than this many typical steps (the median non-zero |x_{k+1} − x_k|, one quantum of
/// a quantised signal).
pub const GLITCH_STEPS: f64 = 10.0;
/// More glitches than this fraction of the rows in one column is not a few corrupted samples: the
/// recording is refused.
pub const MAX_GLITCH_FRACTION: f64 = 0.01;

/// The largest step between two consecutive timestamps, s (11.6 days): a recording is one flight
/// (or one session); a larger jump is a corrupted timestamp, not a logging gap.
pub const MAX_TIME_STEP: f64 = 1e6;

/// Why [`screen`] refused a recording.
#[derive(Clone, Debug, PartialEq)]
pub enum Refusal {
    /// `t` jumps by more than [`MAX_TIME_STEP`] into `row`.
    TimeJump {
        /// The row after the jump.
        row: usize,
        /// `t` of the row before, s.
        from: f64,
        /// `t` of `row`, s.
        to: f64,
    },
    /// A column has more than [`MAX_GLITCH_FRACTION`] of its rows as glitches.
    TooManyGlitches {
        /// Column name.
        column: String,
        /// The glitch rows.
        rows: Vec<usize>,
    },
    /// A cell is outside its column's physical [`limit`] (and not an isolated glitch).
    Impossible {
        /// Column name.
        column: String,
        /// Row.
        row: usize,
        /// The value.
        value: f64,
    },
}

impl Refusal {
    /// The row and column the refusal is about.
    pub fn place(&self) -> (usize, &str) {
        match self {
            Refusal::TimeJump { row, .. } => (*row, "t"),
            Refusal::TooManyGlitches { column, rows } => (rows.first().copied().unwrap_or(0), column),
            Refusal::Impossible { column, row, .. } => (*row, column),
        }
    }
}

impl std::fmt::Display for Refusal {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Refusal::TimeJump { from, to, .. } => write!(
                f,
                "time jumps from {from:?} s to {to:?} s: a corrupted timestamp (a step above {MAX_TIME_STEP:e} s); \
                 remove or fix the row"
            ),
            Refusal::TooManyGlitches { column, rows } => write!(
                f,
                "{} single-sample spikes in `{column}` (more than {} % of the rows, first at rows {}): not a few \
                 corrupted samples; check the logger or the column's unit",
                rows.len(),
                MAX_GLITCH_FRACTION * 100.0,
                rows.iter().take(5).map(|r| r.to_string()).collect::<Vec<_>>().join(", ")
            ),
            Refusal::Impossible { column, value, .. } => write!(
                f,
                "`{column}` = {value:?} is physically impossible (|{column}| ≤ {}{}); a corrupted cell or a unit \
                 mistake: fix or remove the row",
                limit(column).unwrap_or(f64::INFINITY),
                if column == "vbat" { ", ≥ 0" } else { "" }
            ),
        }
    }
}

/// Screens a recording before anything uses it: refuses corrupted timestamps, repairs isolated
/// glitches (listed in [`Recording::glitches`]) and refuses the physically impossible values that
/// remain.
pub fn screen(rec: &mut Recording) -> Result<(), Refusal> {
    if let Some(k) = (1..rec.len()).find(|&k| rec.t[k] - rec.t[k - 1] > MAX_TIME_STEP) {
        return Err(Refusal::TimeJump { row: k, from: rec.t[k - 1], to: rec.t[k] });
    }
    let glitches = repair(rec).map_err(|(column, rows)| Refusal::TooManyGlitches { column, rows })?;
    if let Some((column, row, value)) = first_impossible(rec) {
        return Err(Refusal::Impossible { column, row, value });
    }
    rec.glitches = glitches;
    Ok(())
}

/// One repaired sample.
#[derive(Clone, Debug, PartialEq)]
pub struct Glitch {
    /// Row (0-based) in the recording.
    pub row: usize,
    /// Column name, e.g. `gyro_x`.
    pub column: String,
    /// The value the file held.
    pub value: f64,
}

/// The largest magnitude a column's values can have physically (SI units): body rates 1000 rad/s,
/// specific force 2000 m/s² (200 g), position 10⁶ m, velocity 1000 m/s, battery voltage 1000 V
/// (and ≥ 0), rotor speeds 10⁵ rad/s. `None` for columns without a limit.
pub fn limit(column: &str) -> Option<f64> {
    Some(match column {
        c if c.starts_with("gyro_") => 1e3,
        c if c.starts_with("acc_") => 2e3,
        c if c.starts_with("pos_") => 1e6,
        c if c.starts_with("vel_") => 1e3,
        "vbat" => 1e3,
        c if c.starts_with('w') => 1e5,
        _ => return None,
    })
}

fn median(v: &mut [f64]) -> f64 {
    if v.is_empty() {
        return 0.0;
    }
    let mid = v.len() / 2;
    *v.select_nth_unstable_by(mid, f64::total_cmp).1
}

/// The spread of the finite values of `x` between their 0.5 % and 99.5 % quantiles.
fn robust_span(x: &[f64]) -> f64 {
    let mut v: Vec<f64> = x.iter().copied().filter(|v| v.is_finite()).collect();
    if v.len() < 2 {
        return 0.0;
    }
    v.sort_by(f64::total_cmp);
    let q = |p: f64| v[((v.len() - 1) as f64 * p).round() as usize];
    q(0.995) - q(0.005)
}

/// The median of the non-zero steps between consecutive finite values.
fn typical_step(x: &[f64]) -> f64 {
    let mut d: Vec<f64> = x.windows(2).map(|w| (w[1] - w[0]).abs()).filter(|d| d.is_finite() && *d > 0.0).collect();
    median(&mut d)
}

/// Rows of the single-sample glitches of one column (non-finite cells are missing, not glitches).
pub fn find(x: &[f64]) -> Vec<usize> {
    let e: Vec<(usize, f64)> = (1..x.len().saturating_sub(1))
        .filter(|&k| x[k - 1].is_finite() && x[k].is_finite() && x[k + 1].is_finite())
        .map(|k| (k, x[k] - 0.5 * x[k - 1] - 0.5 * x[k + 1]))
        .filter(|(_, e)| e.is_finite())
        .collect();
    let mut v: Vec<f64> = e.iter().map(|p| p.1).collect();
    let centre = median(&mut v);
    let mut dev: Vec<f64> = e.iter().map(|p| (p.1 - centre).abs()).collect();
    let sigma = 1.4826 * median(&mut dev);
    let floor = (GLITCH_SPAN * robust_span(x)).max(GLITCH_STEPS * typical_step(x));
    e.iter()
        .filter(|&&(k, ek)| {
            let d = (ek - centre).abs();
            let agree = |a: usize, b: usize| x.get(b).is_none_or(|xb| (xb - x[a]).abs() < NEIGHBOUR_AGREEMENT * d);
            d > GLITCH_SIGMAS * sigma
                && d > floor
                && agree(k - 1, k + 1)
                && agree(k + 1, k + 2)
                && (k < 2 || agree(k - 1, k - 2))
        })
        .map(|p| p.0)
        .collect()
}

/// Finds and repairs the glitches of every sensor column (gyro, acc, pos, vel, vbat, w) in place,
/// returning them. `Err(column, rows)` when a column has more than [`MAX_GLITCH_FRACTION`] of
/// its rows as glitches.
fn repair(rec: &mut Recording) -> Result<Vec<Glitch>, (String, Vec<usize>)> {
    let n = rec.len();
    let mut found = Vec::new();
    for (name, col) in sensor_columns(rec) {
        let rows = find(col);
        if rows.len() as f64 > (MAX_GLITCH_FRACTION * n as f64).max(3.0) {
            return Err((name, rows));
        }
        for &k in &rows {
            found.push(Glitch { row: k, column: name.clone(), value: col[k] });
            col[k] = 0.5 * (col[k - 1] + col[k + 1]);
        }
    }
    found.sort_by_key(|g| g.row);
    Ok(found)
}

/// The first cell outside its column's physical [`limit`]: (column, row, value).
fn first_impossible(rec: &mut Recording) -> Option<(String, usize, f64)> {
    for (name, col) in sensor_columns(rec) {
        let Some(lim) = limit(&name) else { continue };
        let lo = if name == "vbat" { 0.0 } else { -lim };
        if let Some(k) = col.iter().position(|&x| x.is_finite() && !(lo..=lim).contains(&x)) {
            return Some((name, k, col[k]));
        }
    }
    None
}

/// The sensor columns with their spec names.
fn sensor_columns(rec: &mut Recording) -> Vec<(String, &mut Vec<f64>)> {
    const XYZ: [&str; 3] = ["x", "y", "z"];
    let mut out: Vec<(String, &mut Vec<f64>)> = Vec::new();
    out.extend(rec.gyro.iter_mut().zip(XYZ).map(|(c, a)| (format!("gyro_{a}"), c)));
    out.extend(rec.acc.iter_mut().zip(XYZ).map(|(c, a)| (format!("acc_{a}"), c)));
    if let Some(p) = &mut rec.pos {
        out.extend(p.iter_mut().zip(XYZ).map(|(c, a)| (format!("pos_{a}"), c)));
    }
    if let Some(v) = &mut rec.vel {
        out.extend(v.iter_mut().zip(XYZ).map(|(c, a)| (format!("vel_{a}"), c)));
    }
    if let Some(v) = &mut rec.vbat {
        out.push(("vbat".into(), v));
    }
    if let Some(w) = &mut rec.w {
        out.extend(w.iter_mut().enumerate().map(|(i, c)| (format!("w{}", i + 1), c)));
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn wave(n: usize) -> Vec<f64> {
        let mut state: u64 = 7;
        let mut noise = move || {
            state = state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            (state >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        };
        (0..n).map(|k| (k as f64 * 0.05).sin() + 0.02 * noise()).collect()
    }

    #[test]
    fn a_spike_is_found_but_a_step_and_a_fast_wave_are_not() {
        let mut x = wave(500);
        assert!(find(&x).is_empty());
        x[200] = 1e20;
        x[300] = 3.4e38;
        assert_eq!(find(&x), vec![200, 300]);
        // An oscillation at the Nyquist rate (each sample departs from its agreeing neighbours).
        let nyquist: Vec<f64> = (0..500).map(|k| if k % 2 == 0 { 0.46 } else { -0.46 }).collect();
        assert!(find(&nyquist).is_empty());
        let step: Vec<f64> = (0..500).map(|k| if k < 250 { 0.0 } else { 5.0 } + 0.01 * (k % 3) as f64).collect();
        assert!(find(&step).is_empty());
        // A quantised, mostly constant signal: one-step blips are data, not glitches.
        let mut q = vec![12.0; 500];
        q[100] = 12.01;
        q[400] = 11.99;
        assert!(find(&q).is_empty());
        q[250] = 3.4e38;
        assert_eq!(find(&q), vec![250]);
    }
}
