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
    /// Fraction of the covered time (rows where the residual is defined) each channel departs, 0..1.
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
    /// Union of their windows, s, strongest departure first.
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

/// Ground effect is physically active below this many rotor radii (Cheeseman–Bennett: the thrust
/// gain 1/(1 − (R/4z)²) − 1 is under 0.3 % at z = 5 R).
pub const GROUND_EFFECT_RADII: f64 = 5.0;

/// Per-row regressors named as in the report. `1/height²` is offered only when the vehicle comes
/// within [`GROUND_EFFECT_RADII`] rotor radii (`rotor_radius`, m) of the ground, where it is
/// physically active.
pub fn regressors(s: &Samples, collective: &[f64], rotor_radius: f64) -> Vec<(&'static str, Vec<f64>)> {
    let n = s.len();
    let mut out: Vec<(&'static str, Vec<f64>)> = Vec::new();
    if s.vel.is_some() {
        let vb: Vec<_> = (0..n).map(|k| s.body_velocity(k)).collect();
        out.push(("body velocity x", vb.iter().map(|v| v.x).collect()));
        out.push(("body velocity y", vb.iter().map(|v| v.y).collect()));
        out.push(("body velocity z", vb.iter().map(|v| v.z).collect()));
        out.push(("speed²", vb.iter().map(|v| v.norm_squared()).collect()));
    }
    if let Some(h) = s.height.as_ref().filter(|h| h.iter().any(|&h| h <= GROUND_EFFECT_RADII * rotor_radius)) {
        out.push(("1/height²", h.iter().map(|h| 1.0 / h.max(0.02).powi(2)).collect()));
    }
    out.push(("thrust level", collective.to_vec()));
    let dc = super::samples::central_difference(s.t, collective, &s.segments);
    let dc = moving_average(s.t, &dc, &s.segments, 0.05);
    out.push(("sign of the thrust change", dc.iter().map(|d| d.signum()).collect()));
    if let Some(v) = &s.vbat {
        out.push(("battery voltage", v.to_vec()));
    }
    for (c, name) in ["body rate x", "body rate y", "body rate z"].into_iter().enumerate() {
        out.push((name, s.gyro[c].clone()));
    }
    out.push(("time", s.t.to_vec()));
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
/// A window is kept only if its mean square exceeds the noise variance significantly (the upper
/// tail of var χ²_ν / ν at `locate_sigmas`, ν the window's effective samples) and by at least
/// (`min_excess` σ)².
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
    let mut windows: [Vec<Window>; CH] = Default::default();
    let mut fraction = [0.0; CH];
    let mut structure = Vec::new();
    for c in 0..CH {
        // A departure in the mean (bias-like) or in the power (oscillations, transients).
        let ma = moving_average(s.t, &resid[c], &s.segments, opts.locate_window_s);
        let sq: Vec<f64> = resid[c].iter().map(|r| r * r).collect();
        let ms = moving_average(s.t, &sq, &s.segments, opts.locate_window_s);
        let var = noise[c] * noise[c];
        let sigma_s = noise[c] * (tau[c] / m).sqrt();
        let thr = (opts.locate_sigmas * sigma_s).max(opts.locate_floor * noise[c]);
        let thr_p =
            (chi2_upper(m / nm.tau_power[c], opts.locate_sigmas) * var).max((1.0 + opts.locate_floor.powi(2)) * var);
        let flags: Vec<bool> =
            (0..s.len()).map(|k| resid[c][k].is_finite() && (ma[k].abs() > thr || ms[k] > thr_p)).collect();
        windows[c] = runs(s.t, &flags, opts.merge_gap_s, opts.min_window_s);
        windows[c].retain(|w| {
            let (ms_w, rows) = mean_square(s, &resid[c], w);
            let floor = chi2_upper(rows as f64 / nm.tau_power[c], opts.locate_sigmas) * var;
            ms_w > floor && ms_w - var >= (min_excess * noise[c]).powi(2)
        });
        fraction[c] = covered_fraction(s, &resid[c], &windows[c]);
        if windows[c].is_empty() {
            continue;
        }
        let smooth = moving_average(s.t, &resid[c], &s.segments, 0.1);
        let best = regs
            .iter()
            .map(|(name, x)| (*name, correlation(&smooth, x)))
            .max_by(|a, b| a.1.abs().total_cmp(&b.1.abs()));
        if let Some((name, rho)) = best.filter(|b| b.1.abs() >= 0.4) {
            structure.push(Structure { channel: Channel::ALL[c], regressor: name, correlation: rho });
        }
    }
    let groups = describe(s, &windows, &structure, resid, noise);
    Located { windows, fraction, structure, groups }
}

/// Upper tail at `sigmas` of χ²_ν / ν (Wilson–Hilferty approximation); ν at least 1.
pub fn chi2_upper(nu: f64, sigmas: f64) -> f64 {
    let h = 2.0 / (9.0 * nu.max(1.0));
    (1.0 - h + sigmas * h.sqrt()).powi(3)
}

/// Row range `[a, b)` of a window.
fn rows_of(s: &Samples, w: &Window) -> (usize, usize) {
    (s.t.partition_point(|&t| t < w[0]), s.t.partition_point(|&t| t <= w[1]))
}

/// Mean square of the finite values of `x` within a window, and how many there are.
fn mean_square(s: &Samples, x: &[f64], w: &Window) -> (f64, usize) {
    let (a, b) = rows_of(s, w);
    let v: Vec<f64> = x[a..b].iter().copied().filter(|v| v.is_finite()).collect();
    (v.iter().map(|v| v * v).sum::<f64>() / v.len().max(1) as f64, v.len())
}

/// The time a row stands for, s: half the intervals to its neighbours within its segment.
fn row_time(s: &Samples, k: usize) -> f64 {
    let seg = s.segments.iter().find(|g| g.start <= k && k < g.end);
    let (a, b) = seg.map_or((k, k + 1), |g| (g.start, g.end));
    let before = if k > a { s.t[k] - s.t[k - 1] } else { 0.0 };
    let after = if k + 1 < b { s.t[k + 1] - s.t[k] } else { 0.0 };
    0.5 * (before + after)
}

/// Share of the covered time (rows where `x` is finite) that lies within `windows`; at most 1.
pub fn covered_fraction(s: &Samples, x: &[f64], windows: &[Window]) -> f64 {
    let mut inside = vec![false; s.len()];
    for w in windows {
        let (a, b) = rows_of(s, w);
        inside[a..b].fill(true);
    }
    let (mut total, mut within) = (0.0, 0.0);
    for k in (0..s.len()).filter(|&k| x[k].is_finite()) {
        let dt = row_time(s, k);
        total += dt;
        if inside[k] {
            within += dt;
        }
    }
    if total > 0.0 {
        within / total
    } else {
        0.0
    }
}

/// How far a window departs: the mean over channels of its mean-square excess over the noise
/// variance, in variances.
fn strength(s: &Samples, w: &Window, chans: &[usize], resid: &[Vec<f64>; CH], noise: &[f64; CH]) -> f64 {
    let excess = |c: usize| mean_square(s, &resid[c], w).0 / noise[c].powi(2) - 1.0;
    chans.iter().map(|&c| excess(c)).sum::<f64>() / chans.len().max(1) as f64
}

/// One sentence per group of departing channels that follow the same regressor; the group's
/// windows are ordered by strength, strongest first.
fn describe(
    s: &Samples,
    windows: &[Vec<Window>; CH],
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
            let frac = chans.iter().map(|&c| covered_fraction(s, &resid[c], &windows[c])).fold(0.0, f64::max);
            let (sq, rows) = windows[c0]
                .iter()
                .map(|w| mean_square(s, &resid[c0], w))
                .fold((0.0, 0), |(a, n), (m, k)| (a + m * k as f64, n + k));
            let mut text = format!(
                "{} {} from the model (rms {:.3} {unit} within its windows against a noise floor of {:.3}) during {:.0} % of the covered flight time",
                join(&names),
                if names.len() > 1 { "depart" } else { "departs" },
                (sq / rows.max(1) as f64).sqrt(),
                noise[c0],
                100.0 * frac
            );
            if let Some(r) = reg {
                text.push_str(&format!(", {}, following {r}", during(r)));
            }
            let mut merged = union(chans.iter().flat_map(|&c| windows[c].iter().copied()).collect());
            let key = |w: &Window| strength(s, w, chans, resid, noise);
            merged.sort_by(|a, b| key(b).total_cmp(&key(a)));
            Group {
                channels: chans.iter().map(|&c| Channel::ALL[c]).collect(),
                windows: merged,
                regressor: *reg,
                summary: text,
            }
        })
        .collect()
}

/// The union of windows, in time order.
fn union(mut all: Vec<Window>) -> Vec<Window> {
    all.sort_by(|a, b| a[0].total_cmp(&b[0]));
    let mut merged: Vec<Window> = Vec::new();
    for w in all {
        match merged.last_mut() {
            Some(last) if w[0] <= last[1] => last[1] = last[1].max(w[1]),
            _ => merged.push(w),
        }
    }
    merged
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::recording::Recording;

    /// A still hover recording of `n` rows at 100 Hz at height `h`, m.
    fn hover(n: usize, h: f64) -> Recording {
        let col = |v: f64| vec![v; n];
        Recording {
            t: (0..n).map(|k| k as f64 * 0.01).collect(),
            u: vec![col(0.5); 4],
            gyro: [col(0.0), col(0.0), col(0.0)],
            acc: [col(0.0), col(0.0), col(9.81)],
            q: [col(1.0), col(0.0), col(0.0), col(0.0)],
            pos: Some([col(0.0), col(0.0), col(h)]),
            ..Recording::default()
        }
    }

    fn samples(rec: &Recording) -> Samples<'_> {
        Samples::new(rec, 4, &Options::default()).unwrap()
    }

    /// Deterministic unit-variance noise (a linear congruential generator through Box–Muller).
    fn noise(n: usize) -> Vec<f64> {
        let mut x: u64 = 12345;
        let mut uniform = || {
            x = x.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            ((x >> 11) as f64 + 0.5) / (1u64 << 53) as f64
        };
        (0..n).map(|_| (-2.0 * uniform().ln()).sqrt() * (std::f64::consts::TAU * uniform()).cos()).collect()
    }

    #[test]
    fn one_over_height_squared_only_within_five_rotor_radii() {
        let names = |rec: &Recording| {
            regressors(&samples(rec), &[0.5; 300], 0.0325).into_iter().map(|r| r.0).collect::<Vec<_>>()
        };
        assert!(!names(&hover(300, 0.3)).contains(&"1/height²"), "0.3 m is over 9 radii of 32.5 mm");
        assert!(names(&hover(300, 0.1)).contains(&"1/height²"));
    }

    #[test]
    fn fraction_is_over_covered_time_and_never_above_one() {
        let rec = hover(1000, 1.0);
        let s = samples(&rec);
        let mut x = vec![1.0; 1000];
        x[..300].fill(f64::NAN);
        assert_eq!(covered_fraction(&s, &x, &[[0.0, 9.99]]), 1.0);
        let half = covered_fraction(&s, &x, &[[3.0, 6.495]]);
        assert!((half - 0.5).abs() < 0.01, "{half}");
    }

    fn located(resid: Vec<f64>, min_excess: f64) -> Located {
        let rec = hover(resid.len(), 1.0);
        let s = samples(&rec);
        let zeros = vec![0.0; resid.len()];
        let r = [resid, zeros.clone(), zeros.clone(), zeros.clone(), zeros.clone(), zeros];
        let nm = NoiseModel { sigma: &[1.0; CH], tau: &[1.0; CH], tau_power: &[1.0; CH] };
        let mut opts = Options::default();
        opts.locate_floor = opts.unexplained_floor;
        locate(&s, &r, nm, &[], &opts, min_excess)
    }

    #[test]
    fn noise_at_its_floor_is_not_a_departure() {
        let l = located(noise(3000), 1.0);
        assert!(l.groups.is_empty(), "{:?}", l.groups);
    }

    #[test]
    fn windows_strongest_first_with_their_own_rms() {
        let mut r = noise(3000);
        r[500..600].iter_mut().for_each(|x| *x *= 3.0);
        r[2000..2100].iter_mut().for_each(|x| *x *= 6.0);
        let l = located(r, 1.0);
        let g = &l.groups[0];
        assert_eq!(g.windows.len(), 2, "{:?}", g.windows);
        assert!(g.windows[0][0] > 19.0 && g.windows[0][1] < 21.5, "strongest first: {:?}", g.windows);
        let rms: f64 = g.summary.split("rms ").nth(1).and_then(|t| t.split(' ').next()).unwrap().parse().unwrap();
        assert!(rms > 3.0, "rms within the windows, not over the flight: {}", g.summary);
        assert!(l.fraction[0] <= 1.0);
    }
}
