//! Measured versus predicted: the six residual channels, the rows they are trusted on, their
//! noise floors, and the fit design (rows, folds, weights) built from them.

use super::lsq::{Design, CH};
use super::predict::{predict, Prediction};
use super::samples::Samples;
use super::signal::{correlation_time, high_pass, power_correlation_time, robust_sd};
use super::Options;
use crate::physics::plant::Plant;

/// Residuals of one model along a recording.
#[derive(Clone, Debug)]
pub struct Residuals {
    /// Measured minus predicted per row ([`measured`]; accelerometer, m/s², and zero-phase
    /// derivative of the gyro, rad/s², body); NaN on rows not trusted.
    pub residual: [Vec<f64>; CH],
    /// Rows the residual is trusted on (away from gaps and recording ends).
    pub valid: Vec<bool>,
    /// Noise floor per channel (robust SD of the high-passed residual), channel unit.
    pub noise: [f64; CH],
    /// Correlation time of the noise per channel, rows.
    pub tau: [f64; CH],
    /// Correlation time of the squared noise per channel, rows (for tests on the power).
    pub tau_power: [f64; CH],
    /// Collective thrust over mass of the prediction, m/s², per row.
    pub collective: Vec<f64>,
}

/// Measured channels: accelerometer (read from the samples, not copied) and the zero-phase
/// derivative of the gyro.
pub struct Measured<'a> {
    acc: &'a [Vec<f64>; 3],
    dw: [Vec<f64>; 3],
}

impl Measured<'_> {
    /// Channel `c` (acc_x..z, then dw_x..z) at row `k`.
    #[inline]
    pub fn at(&self, c: usize, k: usize) -> f64 {
        if c < 3 {
            self.acc[c][k]
        } else {
            self.dw[c - 3][k]
        }
    }
}

/// The measured channels of `s`.
pub fn measured<'a>(s: &Samples<'a>) -> Measured<'a> {
    let dw = s.derivative.apply_all([&s.gyro[0], &s.gyro[1], &s.gyro[2]]);
    Measured { acc: s.acc, dw }
}

/// Rows away from segment ends by the derivative half-window, and after each segment start by the
/// motor settling time (3 α_max + delay + half-window), where the motor state is not known.
pub fn valid_rows(s: &Samples, plant: &Plant, opts: &Options) -> Vec<bool> {
    let mut v = vec![false; s.len()];
    let half = opts.derivative_half_window_s;
    let motor = plant.vehicle().motor();
    let settle = 3.0 * motor.alpha_up.max(motor.alpha_down) + plant.delay() + half + opts.settle_extra_s;
    for seg in &s.segments {
        let (t0, t1) = (s.t[seg.start], s.t[seg.end - 1]);
        for (k, v) in v.iter_mut().enumerate().take(seg.end).skip(seg.start) {
            *v = s.t[k] - t0 >= settle && t1 - s.t[k] >= half;
        }
    }
    // Rows whose derivative window reaches a repaired glitch.
    for &g in &s.glitch_rows {
        let reach = half + opts.settle_extra_s;
        let lo = s.t.partition_point(|&t| t < s.t[g] - reach);
        let hi = s.t.partition_point(|&t| t <= s.t[g] + reach);
        v[lo..hi].fill(false);
    }
    if let Some(contact) = ground_contact(s) {
        for (v, c) in v.iter_mut().zip(contact) {
            *v &= !c;
        }
    }
    v
}

/// Lowest height below which a recording is taken to start from, or land on, the floor, m.
pub const FLOOR_HEIGHT: f64 = 0.1;
/// Band above the lowest height counted as sitting on the floor, m.
pub const CONTACT_BAND: f64 = 0.015;
/// Margin around floor contact (lift-off and touch-down, partly supported), s.
pub const CONTACT_MARGIN: f64 = 0.15;

/// Rows on which the vehicle sits on the floor, `None` when it never does: a recording whose
/// lowest height is below [`FLOOR_HEIGHT`] rests on the floor within [`CONTACT_BAND`] of it (and
/// [`CONTACT_MARGIN`] around that). There the floor carries part of the weight, a force no model
/// contains (take-off and landing in real logs, a landed simulator).
pub fn ground_contact(s: &Samples) -> Option<Vec<bool>> {
    let h = s.height.as_ref()?;
    let low = h.iter().copied().filter(|x| x.is_finite()).fold(f64::INFINITY, f64::min);
    if low >= FLOOR_HEIGHT || !low.is_finite() {
        return None;
    }
    let mut out = vec![false; h.len()];
    let (mut a, n) = (0, h.len());
    for (k, _) in h.iter().enumerate().filter(|(_, &x)| x <= low + CONTACT_BAND) {
        while s.t[a] < s.t[k] - CONTACT_MARGIN {
            a += 1;
        }
        let mut b = k;
        while b < n && s.t[b] <= s.t[k] + CONTACT_MARGIN {
            b += 1;
        }
        out[a..b].iter_mut().for_each(|o| *o = true);
    }
    Some(out)
}

/// Residuals of `plant` along the recording.
pub fn residuals(s: &Samples, plant: &Plant, meas: &Measured<'_>, valid: &[bool], opts: &Options) -> Residuals {
    let p: Prediction = predict(plant, s);
    let residual: [Vec<f64>; CH] = core::array::from_fn(|c| {
        let predicted = p.channel(c);
        (0..s.len()).map(|k| if valid[k] { meas.at(c, k) - predicted[k] } else { f64::NAN }).collect()
    });
    let mut noise = [0.0; CH];
    let mut tau = [1.0; CH];
    let mut tau_power = [1.0; CH];
    for c in 0..CH {
        (noise[c], tau[c], tau_power[c]) = noise_floor(s, &residual[c], opts);
    }
    Residuals { residual, valid: valid.to_vec(), noise, tau, tau_power, collective: p.collective }
}

/// Noise floor and correlation times (rows; of the residual and of its square) of a residual. The residual minus its centred moving
/// average over `noise_window_s` (structure slower than that removed) is cut into blocks of
/// `2 × noise_window_s`; the floor is the median over blocks of each block's robust SD, so fast
/// structure confined to fewer than half of the blocks (transients, doublets) does not inflate it.
/// The correlation time is measured on the quieter half of the blocks.
pub fn noise_floor(s: &Samples, r: &[f64], opts: &Options) -> (f64, f64, f64) {
    let hp = high_pass(s.t, r, &s.segments, opts.noise_window_s);
    let blocks = blocks(s, 2.0 * opts.noise_window_s);
    let mut sds: Vec<(f64, usize)> = blocks
        .iter()
        .enumerate()
        .filter_map(|(i, &(a, b))| {
            let n = hp[a..b].iter().filter(|v| v.is_finite()).count();
            (n >= 8).then(|| (robust_sd(hp[a..b].iter().copied()), i))
        })
        .collect();
    if sds.is_empty() {
        return (robust_sd(hp.iter().copied()).max(1e-9), 1.0, 1.0);
    }
    sds.sort_by(|x, y| x.0.total_cmp(&y.0));
    // The 30th percentile of the block SDs, corrected for its bias under pure noise (the robust SD
    // of n samples scatters by about 1.17 σ / √n; the 30th percentile lies 0.52 of that below σ).
    let per_block = (opts.noise_window_s * 2.0 * s.len() as f64 / s.duration().max(1e-9)).max(8.0);
    let med = sds[(sds.len() * 3) / 10].0 / (1.0 - 0.52 * 1.17 / per_block.sqrt()).max(0.5);
    let quiet: Vec<f64> = sds[..sds.len().div_ceil(2)]
        .iter()
        .flat_map(|&(_, i)| {
            let (a, b) = blocks[i];
            hp[a..b].iter().copied().chain(std::iter::once(f64::NAN))
        })
        .collect();
    let tau = correlation_time(&quiet, 60);
    let tau_power = power_correlation_time(&quiet, 60);
    let m = opts.noise_window_s * s.len() as f64 / s.duration().max(1e-9);
    let sd = med / (1.0 - tau / m).max(0.5).sqrt();
    (sd.max(1e-9), tau, tau_power)
}

/// Row ranges of consecutive blocks of `width` s within segments.
fn blocks(s: &Samples, width: f64) -> Vec<(usize, usize)> {
    let mut out = Vec::new();
    for seg in &s.segments {
        let mut a = seg.start;
        while a < seg.end {
            let mut b = a + 1;
            while b < seg.end && s.t[b] - s.t[a] < width {
                b += 1;
            }
            out.push((a, b));
            a = b;
        }
    }
    out
}

/// Fit rows (valid rows thinned to at most `max_fit_rows`, in blocks on a recording longer than
/// `max_predicted_rows`: [`fit_blocks`]), contiguous time folds, weights 1/σ_c.
pub fn design(s: &Samples, res: &Residuals, opts: &Options) -> Design {
    let clock = s.covered_time();
    let (in_block, share) = fit_blocks(s, &clock, opts);
    let valid: Vec<usize> = (0..s.len()).filter(|&k| res.valid[k] && in_block(k)).collect();
    let stride = valid.len().div_ceil(opts.max_fit_rows.max(1)).max(1);
    let rows: Vec<usize> = valid.iter().step_by(stride).copied().collect();
    // Folds are contiguous blocks of recorded time (logging gaps cut out).
    let span = s.duration().max(1e-9);
    let folds = opts.folds.max(2);
    let fold = rows.iter().map(|&k| (((clock[k] / span) * folds as f64) as usize).min(folds - 1)).collect();
    let tau = res.tau.map(|t| (t / stride as f64).max(1.0));
    Design { rows, fold, folds, weight: res.noise.map(|n| 1.0 / n), tau, share, block: opts.fit_block_s }
}

/// Whether row `k` may be a fit row: every row of a recording of at most `max_predicted_rows`
/// rows; on a longer one, the rows in blocks of `fit_block_s` of covered time, one per period of
/// `fit_block_s` × rows / `max_predicted_rows`, so that they cover that share of the flight
/// evenly. Within a block every row may be a fit row, so a prediction evaluates each block and
/// the derivative windows at its ends; thinning every row instead would need every row
/// evaluated, because those windows overlap. Also returns that share.
fn fit_blocks<'a>(s: &Samples, clock: &'a [f64], opts: &Options) -> (impl Fn(usize) -> bool + 'a, f64) {
    let share = (opts.max_predicted_rows as f64 / s.len().max(1) as f64).min(1.0);
    let (block, period) = (opts.fit_block_s, opts.fit_block_s / share);
    (move |k: usize| share >= 1.0 || clock[k] % period < block, share)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::diagnose::predict::Runs;
    use crate::model::VehicleModel;
    use crate::recording::Recording;

    /// A hover at 250 Hz, `n` rows.
    fn hover(n: usize) -> Recording {
        let m = VehicleModel::paper_reference();
        let u = m.plant().unwrap().vehicle().rotor().command(m.mass * rotormix::GRAVITY / 4.0);
        let mut r = Recording { u: vec![vec![u; n]; 4], ..Default::default() };
        for k in 0..n {
            r.t.push(k as f64 * 0.004);
            for c in 0..3 {
                r.gyro[c].push(1e-3 * ((k * (c + 3)) as f64).sin());
                r.acc[c].push(if c == 2 { rotormix::GRAVITY } else { 0.0 } + 0.05 * ((k * (c + 7)) as f64).sin());
            }
            r.q[0].push(1.0);
            for c in 1..4 {
                r.q[c].push(0.0);
            }
        }
        r
    }

    #[test]
    fn a_long_recording_is_fitted_on_even_blocks_and_only_their_windows_are_predicted() {
        let opts = Options { max_predicted_rows: 2_000, ..Options::default() };
        let model = VehicleModel::paper_reference();
        let plant = model.plant().unwrap();
        let rec = hover(10_000);
        let s = Samples::new(&rec, 4, &opts).unwrap();
        let valid = valid_rows(&s, &plant, &opts);
        let res = residuals(&s, &plant, &measured(&s), &valid, &opts);
        let d = design(&s, &res, &opts);
        // A fifth of the flight, in 0.25 s blocks one per 1.25 s: 1 s between blocks.
        assert!((d.share - 0.2).abs() < 1e-12 && (d.block_gap() - 1.0).abs() < 1e-9, "{} {}", d.share, d.block_gap());
        assert!((1_900..=2_000).contains(&d.len()), "{} fit rows", d.len());
        let clock = s.covered_time();
        assert!(d.rows.iter().all(|&k| clock[k] % 1.25 < 0.25));
        // Every fold holds its share of them.
        for f in 0..d.folds {
            let n = d.fold.iter().filter(|&&x| x == f).count() as f64;
            assert!((n / d.len() as f64 - 1.0 / d.folds as f64).abs() < 0.03, "fold {f}: {n}");
        }
        // A prediction evaluates the blocks and their derivative windows' margins only.
        let runs = Runs::windows(&s, &d.rows);
        assert!(runs.len() > d.len() && runs.len() < 2_700, "{} rows predicted", runs.len());
        // The same recording within the budget: every valid row, no blocks.
        let whole = design(&s, &res, &Options::default());
        assert_eq!((whole.share, whole.block_gap()), (1.0, 0.0));
        assert_eq!(whole.len(), valid.iter().filter(|&&v| v).count());
        assert_eq!(whole.merge_gap(1.0), 1.0);
        assert!((d.merge_gap(1.0) - 3.25).abs() < 1e-9);
    }
}
