//! Discovery beyond the catalogue (`../shared/spec/formats.md` sections 3 and 5): a residual
//! channel that stays structured after the findings is fitted as a sparse sum of features of the
//! vocabulary ([`Feature`]), chosen and validated on the held-out folds like a finding.
//!
//! Per departing channel (the channels the locate stage still finds departing with the corrected
//! model), forward stepwise selection: each round tries every feature the recording can evaluate
//! that is not chosen yet, keeps the one with the smallest held-out (blocked cross-validated) sum
//! of squares, and accepts it only when, like a finding's hypothesis ([`super::select`]), its
//! held-out gain over the terms before it exceeds `significance × ln n_eff` (one parameter) and
//! at most `folds_allowed_worse` folds get worse. At most [`MAX_TERMS`] terms per channel.
//! Coefficients are the all-fold least-squares solution, their one-sigma uncertainties from the
//! parameter covariance ([`FoldStats::covariance`]: the noise correlation time and the residual
//! variance ratio included).
//!
//! A feature is evaluated on the recorded state the way the plant evaluates it for the simulator
//! ([`crate::physics::features`]): body velocity from the recorded velocity and attitude, body
//! rates less the model's gyro offset, c the corrected model's collective specific thrust, c_dot
//! its central difference, height, vbat − v_ref. For the `dw_*` channels the feature goes through
//! the same zero-phase derivative of its integral as the gyro, so that a term fitted here is the
//! term the corrected model predicts. The diagnosis never learns what physics produced the
//! structure: it reports the terms, the channel and the catalogue effect they most resemble.

use super::engine::{par_map, Engine};
use super::hypotheses::Hypothesis;
use super::lsq::{Bounds, Column, FoldStats, CH};
use super::residuals::Residuals;
use super::samples::{central_difference, Samples};
use super::{Channel, Options};
use crate::physics::effects::{Effect, EffectKind};
use crate::physics::features::{Feature, FeatureInputs, Term, INV_H2_MIN_HEIGHT};
use crate::physics::plant::Plant;

/// Most terms fitted per channel.
pub const MAX_TERMS: usize = 3;

/// Structure in one channel outside the catalogue, fitted.
#[derive(Clone, Debug, PartialEq)]
pub struct Discovery {
    /// The residual channel.
    pub channel: Channel,
    /// The terms, in the order they were chosen (most explaining first).
    pub terms: Vec<Term>,
    /// One-sigma uncertainty of each coefficient (channel unit per feature unit).
    pub uncertainty: Vec<f64>,
    /// Fraction of the channel's residual variance (after the findings) the terms remove, held out.
    pub explains: f64,
    /// The channel's residual RMS after the findings, channel unit.
    pub rms_before: f64,
    /// The channel's held-out residual RMS with the terms, channel unit.
    pub rms_after: f64,
    /// The physics it most resembles, or that it resembles nothing in the catalogue.
    pub interpretation: String,
    /// One sentence.
    pub summary: String,
}

/// The features evaluable on this recording, with their values per recording row.
pub struct FeatureTable {
    features: Vec<Feature>,
    /// `values[j][i]`: feature `features[j]` at fit row `i`.
    values: Vec<Vec<f64>>,
    /// The same through the gyro's derivative (for the `dw_*` channels), at the fit rows.
    filtered: Vec<Vec<f64>>,
}

/// Fits the departing channels `channels` of the residual `after` (the corrected model's, with
/// `plant` its plant) as sparse sums of vocabulary features. Channels without a significant term
/// are left out.
pub fn discover(
    eng: &Engine<'_>,
    plant: &Plant,
    after: &Residuals,
    channels: &[Channel],
    opts: &Options,
) -> Vec<Discovery> {
    if channels.is_empty() || eng.design.is_empty() {
        return Vec::new();
    }
    let table = FeatureTable::new(eng, plant, &after.collective);
    channels.iter().filter_map(|&c| discover_channel(eng, &table, after, c, opts)).collect()
}

/// A single discovered term as a hypothesis of the selection ([`super::select`]), competing with
/// the catalogue's: one parameter, the coefficient (channel unit per feature unit), linear; its
/// finite-difference step gives a change of about one channel unit (`scale` is the feature's rms).
pub fn term_hypothesis(channel: Channel, feature: Feature, scale: f64) -> Hypothesis {
    let step = 1.0 / scale.max(1e-9);
    Hypothesis::new(EffectKind::Discovered, vec![0.0], vec![step], vec![f64::NEG_INFINITY], vec![f64::INFINITY])
        .build(move |t| Effect::Discovered { terms: vec![Term { channel, feature, coefficient: t[0] }] })
        .labelled(format!("discovered {channel} ~ {feature}"))
}

/// The one term (channel, feature, column, feature rms) that, alone, explains most of the held-out
/// residual `r` (flattened fit rows) in any channel; `taken` terms are skipped. A cheap screen: the
/// chosen term is then scored jointly with the selection like any candidate.
pub fn best_term(
    eng: &Engine<'_>,
    table: &FeatureTable,
    r: &[f64],
    taken: &[(Channel, Feature)],
) -> Option<(Channel, Feature, Column, f64)> {
    let d = &eng.design;
    // The channels are independent: each one's best feature (the first of equal gains), then the
    // best channel (the first of equal gains), as one loop over both would choose.
    let best_in = |&c: &Channel| -> Option<(f64, Channel, usize)> {
        let ci = c as usize;
        let target: Vec<f64> = (0..d.len()).map(|i| r[i * CH + ci]).collect();
        let none = FoldStats::in_channel(d, &[], &target, ci);
        let start: f64 = (0..d.folds).map(|f| none.sse(f, &[])[ci]).sum();
        let mut best: Option<(f64, Channel, usize)> = None;
        for j in (0..table.features.len()).filter(|&j| !taken.contains(&(c, table.features[j]))) {
            let (sse, _) = held_out(eng, &[table.values_for(j, c)], &target, c);
            let gain = (start - sse.iter().sum::<f64>()) / d.tau[ci];
            if best.is_none_or(|b| gain > b.0) {
                best = Some((gain, c, j));
            }
        }
        best
    };
    let per_channel = par_map(&Channel::ALL, best_in);
    let (_, c, j) = per_channel.into_iter().flatten().reduce(|a, b| if b.0 > a.0 { b } else { a })?;
    let values = table.values_for(j, c);
    let rms = (values.iter().map(|x| x * x).sum::<f64>() / d.len().max(1) as f64).sqrt();
    Some((c, table.features[j], column(eng, table, j, c), rms))
}

/// The features this recording can evaluate: velocity features need recorded velocity, `inv_h2`
/// a recorded height above [`INV_H2_MIN_HEIGHT`] on every fit row, `dvbat` a battery voltage and
/// the model's reference voltage.
fn available(s: &Samples, plant: &Plant, rows: &[usize]) -> Vec<Feature> {
    use Feature::*;
    Feature::ALL
        .into_iter()
        .filter(|f| match f {
            VX | VY | VZ | SpeedVX | SpeedVY | SpeedVZ | CVX | CVY | CVZ => s.vel.is_some(),
            InvH2 => s.height.as_ref().is_some_and(|h| rows.iter().all(|&k| h[k] > INV_H2_MIN_HEIGHT)),
            Dvbat => s.vbat.is_some() && plant.reference_voltage().is_some(),
            _ => true,
        })
        .collect()
}

impl FeatureTable {
    /// The table of the features this recording can evaluate, for the plant `plant` with
    /// collective specific thrust `collective` (m/s², per row).
    pub fn new(eng: &Engine<'_>, plant: &Plant, collective: &[f64]) -> FeatureTable {
        feature_table(eng, plant, collective)
    }
}

fn feature_table(eng: &Engine<'_>, plant: &Plant, collective: &[f64]) -> FeatureTable {
    let s = eng.samples;
    let rows = &eng.design.rows;
    let features = available(s, plant, rows);
    let c_dot = central_difference(s.t, collective, &s.segments);
    // Each feature at every row only while its integral is taken: the table keeps the fit rows.
    // The inputs are recomputed per feature rather than kept for every row (80 bytes a row).
    let (values, filtered) = features
        .iter()
        .map(|f| {
            let v: Vec<f64> = (0..s.len()).map(|k| f.value(&inputs_at(s, plant, collective, &c_dot, k))).collect();
            let integral = integrate(s, &v);
            let at_rows = rows.iter().map(|&k| v[k]).collect();
            (at_rows, eng.runs.derivative(&integral))
        })
        .unzip();
    FeatureTable { features, values, filtered }
}

/// The feature inputs at recording row `k` (see the module documentation).
fn inputs_at(s: &Samples, plant: &Plant, collective: &[f64], c_dot: &[f64], k: usize) -> FeatureInputs {
    let dvbat = match (s.vbat.as_ref(), plant.reference_voltage()) {
        (Some(v), Some(r)) => v[k] - r,
        _ => 0.0,
    };
    FeatureInputs {
        v_body: s.body_velocity(k),
        rate: s.gyro_at(k) - plant.gyro_offset(),
        c: collective[k],
        c_dot: c_dot[k],
        height: s.height.as_ref().map_or(f64::INFINITY, |h| h[k]),
        dvbat,
    }
}

/// Trapezoidal integral of `x` within each segment (restarting at 0), per row.
fn integrate(s: &Samples, x: &[f64]) -> Vec<f64> {
    let mut out = vec![0.0; x.len()];
    for g in &s.segments {
        for k in g.start + 1..g.end {
            out[k] = out[k - 1] + 0.5 * (s.t[k] - s.t[k - 1]) * (x[k - 1] + x[k]);
        }
    }
    out
}

/// The fit-row column of feature `j` in channel `c` (kept in that channel only).
fn column(eng: &Engine<'_>, table: &FeatureTable, j: usize, c: Channel) -> Column {
    let values = table.values_for(j, c);
    Column::from_fn(eng.design.len(), |row, ch| if ch == c as usize { values[row] } else { 0.0 })
}

impl FeatureTable {
    /// Feature `j` at the fit rows as it enters channel `c`: through the gyro's derivative for the
    /// `dw_*` channels.
    fn values_for(&self, j: usize, c: Channel) -> &[f64] {
        if c.is_acc() {
            &self.values[j]
        } else {
            &self.filtered[j]
        }
    }
}

/// Held-out whitened SSE per fold in channel `c` with columns `cols` and target `target` (both per
/// fit row, channel `c` only), and the statistics.
fn held_out(eng: &Engine<'_>, cols: &[&[f64]], target: &[f64], c: Channel) -> (Vec<f64>, FoldStats) {
    let stats = FoldStats::in_channel(&eng.design, cols, target, c as usize);
    let (sse, _) = stats.cross_validate(&Bounds::free(cols.len()));
    (sse.iter().map(|s| s[c as usize]).collect(), stats)
}

fn discover_channel(
    eng: &Engine<'_>,
    table: &FeatureTable,
    after: &Residuals,
    c: Channel,
    opts: &Options,
) -> Option<Discovery> {
    let d = &eng.design;
    let ci = c as usize;
    // The channel's residual alone (the other channels are not fitted here).
    let target: Vec<f64> = d.rows.iter().map(|&k| after.residual[ci][k]).collect();
    let none = FoldStats::in_channel(d, &[], &target, ci);
    let start: Vec<f64> = (0..d.folds).map(|f| none.sse(f, &[])[ci]).collect();
    let threshold = opts.significance * d.effective_samples().max(2.0).ln();
    let mut chosen: Vec<usize> = Vec::new();
    let mut cols: Vec<&[f64]> = Vec::new();
    let mut current = start.clone();
    while chosen.len() < MAX_TERMS {
        let best = (0..table.features.len())
            .filter(|j| !chosen.contains(j))
            .map(|j| {
                let mut trial = cols.clone();
                trial.push(table.values_for(j, c));
                let (sse, _) = held_out(eng, &trial, &target, c);
                (j, trial, sse)
            })
            .min_by(|a, b| a.2.iter().sum::<f64>().total_cmp(&b.2.iter().sum::<f64>()));
        let Some((j, trial, sse)) = best else { break };
        let gains: Vec<f64> = current.iter().zip(&sse).map(|(b, w)| (b - w) / d.tau[ci]).collect();
        let worse = gains.iter().filter(|&&g| g < 0.0).count();
        if gains.iter().sum::<f64>() <= threshold || worse > opts.folds_allowed_worse {
            break;
        }
        chosen.push(j);
        cols = trial;
        current = sse;
    }
    if chosen.is_empty() {
        return None;
    }
    let (_, stats) = held_out(eng, &cols, &target, c);
    let fit = stats.fit(&|_| true, &Bounds::free(cols.len()));
    let cov = stats.covariance(d, &fit.delta)?;
    let terms: Vec<Term> = chosen
        .iter()
        .zip(&fit.delta)
        .map(|(&j, &coefficient)| Term { channel: c, feature: table.features[j], coefficient })
        .collect();
    let uncertainty: Vec<f64> = (0..terms.len()).map(|a| cov[(a, a)].max(0.0).sqrt()).collect();
    if !terms.iter().all(|t| t.coefficient.is_finite()) {
        return None;
    }
    Some(Discovery::new(eng, terms, uncertainty, start.iter().sum(), current.iter().sum()))
}

impl Discovery {
    /// The discovery of `terms` (all on one channel) with their uncertainties, from the channel's
    /// held-out whitened SSE without (`sse_before`) and with them (`sse_after`) over the fit rows.
    pub fn new(
        eng: &Engine<'_>,
        terms: Vec<Term>,
        uncertainty: Vec<f64>,
        sse_before: f64,
        sse_after: f64,
    ) -> Discovery {
        let d = &eng.design;
        let channel = terms.first().map_or(Channel::AccX, |t| t.channel);
        let rms = |sse: f64| (sse.max(0.0) / d.len().max(1) as f64).sqrt() / d.weight[channel as usize];
        let mut out = Discovery {
            channel,
            explains: ((sse_before - sse_after) / sse_before.max(1e-300)).clamp(0.0, 1.0),
            rms_before: rms(sse_before),
            rms_after: rms(sse_after),
            interpretation: interpretation(&terms),
            summary: String::new(),
            uncertainty,
            terms,
        };
        out.summary = summary(&out);
        out
    }
}

/// The catalogue physics the terms resemble, most explaining term first, or that they resemble
/// nothing in the catalogue.
fn interpretation(terms: &[Term]) -> String {
    let mut seen: Vec<&'static str> = Vec::new();
    for t in terms {
        if let Some(r) = t.feature.resembles(t.channel) {
            if !seen.contains(&r) {
                seen.push(r);
            }
        }
    }
    if seen.is_empty() {
        "resembles nothing in the catalogue".to_string()
    } else {
        format!("resembles {}", seen.join("; or "))
    }
}

fn summary(d: &Discovery) -> String {
    let terms: Vec<String> = d
        .terms
        .iter()
        .zip(&d.uncertainty)
        .map(|(t, u)| {
            let unit = t.feature.unit();
            let per = if unit.is_empty() { String::new() } else { format!(" per {unit}") };
            format!("{:.4} ± {:.4} {}{per} × {}", t.coefficient, u, t.channel.unit(), t.feature)
        })
        .collect();
    format!(
        "{} follows structure outside the catalogue: {} (rms {:.3} → {:.3} {} on held-out data); it {}",
        d.channel,
        terms.join(" + "),
        d.rms_before,
        d.rms_after,
        d.channel.unit(),
        d.interpretation
    )
}
