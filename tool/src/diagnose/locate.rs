//! Locate: where a channel's residual departs from its noise floor (smoothed residual against the
//! floor, nearby windows merged, short ones dropped), and what the residual is structured in
//! (correlation against the regressors of the catalogue's signatures).

use super::lsq::CH;
use super::samples::Samples;
use super::signal::{correlation, moving_average};
use super::{Channel, Options};
use crate::physics::effects::Window;

/// What a residual is structured in: the regressor it follows best.
#[derive(Clone, Debug, PartialEq)]
pub struct Structure {
    /// Residual channel.
    pub channel: Channel,
    /// Regressor name, e.g. "body velocity x".
    pub regressor: &'static str,
    /// Pearson correlation of the smoothed residual with the regressor.
    pub correlation: f64,
}

/// The located departures of one residual.
#[derive(Clone, Debug, PartialEq)]
pub struct Located {
    /// Per channel (spec order), the windows [start, end] s where the residual departs.
    pub windows: [Vec<Window>; CH],
    /// Fraction of the valid time each channel departs.
    pub fraction: [f64; CH],
    /// The best regressor of each departing channel (|ρ| ≥ 0.4).
    pub structure: Vec<Structure>,
    /// Departing channels grouped by the regressor they follow.
    pub groups: Vec<Group>,
}

/// Departing channels that follow the same regressor.
#[derive(Clone, Debug, PartialEq)]
pub struct Group {
    /// Channels.
    pub channels: Vec<Channel>,
    /// Union of their windows, s.
    pub windows: Vec<Window>,
    /// The regressor they follow, if any.
    pub regressor: Option<&'static str>,
    /// A sentence a flight engineer reads.
    pub summary: String,
}

/// Time windows where `flags` holds, merging gaps shorter than `merge` s and dropping windows
/// shorter than `min_len` s.
pub fn runs(t: &[f64], flags: &[bool], merge: f64, min_len: f64) -> Vec<Window> {
    let mut out: Vec<Window> = Vec::new();
    let mut start: Option<usize> = None;
    for k in 0..=t.len() {
        let on = k < t.len() && flags[k];
        match (on, start) {
            (true, None) => start = Some(k),
            (false, Some(a)) => {
                let w = [t[a], t[k - 1]];
                match out.last_mut() {
                    Some(last) if w[0] - last[1] < merge => last[1] = w[1],
                    _ => out.push(w),
                }
                start = None;
            }
            _ => {}
        }
    }
    out.retain(|w| w[1] - w[0] >= min_len);
    out
}

/// Per-row regressors named as in the report.
pub fn regressors(s: &Samples, collective: &[f64]) -> Vec<(&'static str, Vec<f64>)> {
    let n = s.len();
    let mut out: Vec<(&'static str, Vec<f64>)> = Vec::new();
    if s.vel.is_some() {
        let vb: Vec<_> = (0..n).map(|k| s.body_velocity(k)).collect();
        out.push(("body velocity x", vb.iter().map(|v| v.x).collect()));
        out.push(("body velocity y", vb.iter().map(|v| v.y).collect()));
        out.push(("body velocity z", vb.iter().map(|v| v.z).collect()));
        out.push(("speed²", vb.iter().map(|v| v.norm_squared()).collect()));
    }
    if let Some(h) = &s.height {
        out.push(("1/height²", h.iter().map(|h| 1.0 / h.max(0.02).powi(2)).collect()));
    }
    out.push(("thrust level", collective.to_vec()));
    let dc = super::samples::central_difference(&s.t, collective, &s.segments);
    let dc = moving_average(&s.t, &dc, &s.segments, 0.05);
    out.push(("sign of the thrust change", dc.iter().map(|d| d.signum()).collect()));
    if let Some(v) = &s.vbat {
        out.push(("battery voltage", v.clone()));
    }
    for (c, name) in ["body rate x", "body rate y", "body rate z"].into_iter().enumerate() {
        out.push((name, s.gyro.iter().map(|g| g[c]).collect()));
    }
    out.push(("time", s.t.clone()));
    out
}

/// The noise of a residual: floor σ and correlation times (rows) of the noise and of its square.
#[derive(Clone, Copy, Debug)]
pub struct NoiseModel<'a> {
    /// σ per channel.
    pub sigma: &'a [f64; CH],
    /// Correlation time of the noise, rows.
    pub tau: &'a [f64; CH],
    /// Correlation time of the squared noise, rows.
    pub tau_power: &'a [f64; CH],
}

/// Finds the departures of a per-row residual (NaN on rows not used) against its noise model.
/// Windows whose mean square exceeds the noise variance by less than (`min_excess` σ)² are dropped.
pub fn locate(
    s: &Samples,
    resid: &[Vec<f64>; CH],
    nm: NoiseModel<'_>,
    regs: &[(&'static str, Vec<f64>)],
    opts: &Options,
    min_excess: f64,
) -> Located {
    let (noise, tau) = (nm.sigma, nm.tau);
    let rate = s.len() as f64 / s.duration().max(1e-9);
    let m = (rate * opts.locate_window_s).max(1.0);
    let valid_time = resid[0].iter().filter(|v| v.is_finite()).count() as f64 / rate;
    let mut windows: [Vec<Window>; CH] = Default::default();
    let mut fraction = [0.0; CH];
    let mut structure = Vec::new();
    for c in 0..CH {
        // A departure in the mean (bias-like) or in the power (oscillations, transients).
        let ma = moving_average(&s.t, &resid[c], &s.segments, opts.locate_window_s);
        let sq: Vec<f64> = resid[c].iter().map(|r| r * r).collect();
        let ms = moving_average(&s.t, &sq, &s.segments, opts.locate_window_s);
        let var = noise[c] * noise[c];
        let sigma_s = noise[c] * (tau[c] / m).sqrt();
        let thr = (opts.locate_sigmas * sigma_s).max(opts.locate_floor * noise[c]);
        // Mean square of ν = m / τ_power effective samples: var χ²_ν / ν under noise alone; its
        // upper tail at `locate_sigmas` by the Wilson–Hilferty approximation.
        let nu = (m / nm.tau_power[c]).max(1.0);
        let h = 2.0 / (9.0 * nu);
        let q = (1.0 - h + opts.locate_sigmas * h.sqrt()).powi(3);
        let thr_p = (q * var).max((1.0 + opts.locate_floor.powi(2)) * var);
        let flags: Vec<bool> =
            (0..s.len()).map(|k| resid[c][k].is_finite() && (ma[k].abs() > thr || ms[k] > thr_p)).collect();
        windows[c] = runs(&s.t, &flags, opts.merge_gap_s, opts.min_window_s);
        windows[c].retain(|w| mean_square(s, &resid[c], w) - noise[c].powi(2) >= (min_excess * noise[c]).powi(2));
        fraction[c] = windows[c].iter().map(|w| w[1] - w[0]).sum::<f64>() / valid_time.max(1e-9);
        if windows[c].is_empty() {
            continue;
        }
        let smooth = moving_average(&s.t, &resid[c], &s.segments, 0.1);
        let best = regs
            .iter()
            .map(|(name, x)| (*name, correlation(&smooth, x)))
            .max_by(|a, b| a.1.abs().total_cmp(&b.1.abs()));
        if let Some((name, rho)) = best.filter(|b| b.1.abs() >= 0.4) {
            structure.push(Structure { channel: Channel::ALL[c], regressor: name, correlation: rho });
        }
    }
    let groups = describe(&windows, &fraction, &structure, resid, noise);
    Located { windows, fraction, structure, groups }
}

fn mean_square(s: &Samples, x: &[f64], w: &Window) -> f64 {
    let (a, b) = (s.t.partition_point(|&t| t < w[0]), s.t.partition_point(|&t| t <= w[1]));
    let v: Vec<f64> = x[a..b].iter().copied().filter(|v| v.is_finite()).collect();
    v.iter().map(|v| v * v).sum::<f64>() / v.len().max(1) as f64
}

fn rms(x: &[f64]) -> f64 {
    let v: Vec<f64> = x.iter().copied().filter(|v| v.is_finite()).collect();
    (v.iter().map(|v| v * v).sum::<f64>() / v.len().max(1) as f64).sqrt()
}

/// One sentence per group of departing channels that follow the same regressor.
fn describe(
    windows: &[Vec<Window>; CH],
    fraction: &[f64; CH],
    structure: &[Structure],
    resid: &[Vec<f64>; CH],
    noise: &[f64; CH],
) -> Vec<Group> {
    let mut groups: Vec<(Option<&'static str>, Vec<usize>)> = Vec::new();
    for c in (0..CH).filter(|&c| !windows[c].is_empty()) {
        let reg = structure.iter().find(|s| s.channel == Channel::ALL[c]).map(|s| s.regressor);
        match groups.iter_mut().find(|g| g.0 == reg) {
            Some(g) => g.1.push(c),
            None => groups.push((reg, vec![c])),
        }
    }
    groups
        .iter()
        .map(|(reg, chans)| {
            let names: Vec<&str> = chans.iter().map(|&c| Channel::ALL[c].name()).collect();
            let unit = Channel::ALL[chans[0]].unit();
            let c0 = chans[0];
            let frac = chans.iter().map(|&c| fraction[c]).fold(0.0, f64::max);
            let mut s = format!(
                "{} {} from the model (rms {:.3} {unit} against a noise floor of {:.3}) during {:.0} % of the flight",
                join(&names),
                if names.len() > 1 { "depart" } else { "departs" },
                rms(&resid[c0]),
                noise[c0],
                100.0 * frac
            );
            if let Some(r) = reg {
                s.push_str(&format!(", {}, following {r}", during(r)));
            }
            let mut all: Vec<Window> = chans.iter().flat_map(|&c| windows[c].iter().copied()).collect();
            all.sort_by(|a, b| a[0].total_cmp(&b[0]));
            let mut merged: Vec<Window> = Vec::new();
            for w in all {
                match merged.last_mut() {
                    Some(last) if w[0] <= last[1] => last[1] = last[1].max(w[1]),
                    _ => merged.push(w),
                }
            }
            Group {
                channels: chans.iter().map(|&c| Channel::ALL[c]).collect(),
                windows: merged,
                regressor: *reg,
                summary: s,
            }
        })
        .collect()
}

/// "a, b and c".
pub fn join(names: &[&str]) -> String {
    match names.len() {
        0 => String::new(),
        1 => names[0].to_string(),
        n => format!("{} and {}", names[..n - 1].join(", "), names[n - 1]),
    }
}

fn during(regressor: &str) -> &'static str {
    match regressor {
        "body velocity x" => "during fast forward or backward flight",
        "body velocity y" => "during fast sideways flight",
        "body velocity z" => "while climbing or descending",
        "speed²" => "at high speed",
        "1/height²" => "close to the ground",
        "thrust level" => "at high thrust",
        "sign of the thrust change" => "when the thrust changes",
        "battery voltage" => "as the battery voltage changes",
        "time" => "progressively over the flight",
        _ => "while rotating",
    }
}
