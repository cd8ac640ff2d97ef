//! Conclude: the selection becomes findings (parameters by spec name with uncertainties, channels,
//! windows, held-out share explained, a sentence), the remaining departures become `unexplained`,
//! near-equal alternatives `confounded`; per-channel RMS before and after on held-out folds.

use super::discover::Discovery;
use super::engine::{effects_of, Engine};
use super::hypotheses::{catalogue, flatten, gyro_bias, Context};
use super::locate::{locate, regressors, Located};
use super::lsq::CH;
use super::residuals::{design, measured, residuals, valid_rows, Residuals};
use super::samples::Samples;
use super::select::{explain, LinState, Selection};
use super::*;
use crate::physics::effects::{EffectKind, ParamValue};
use crate::physics::plant::Plant;

/// [`diagnose`] on an already prepared recording, without the re-simulation (which needs the
/// recording itself).
pub fn diagnose_samples(
    s: &Samples,
    model: &VehicleModel,
    opts: &Options,
    progress: &mut dyn Progress,
) -> Result<Diagnosis, DiagnoseError> {
    let requested = opts.folds;
    let (opts, short) = s.fold_options(opts);
    let opts = &opts;
    let nominal_plant = model.plant().map_err(DiagnoseError::InvalidModel)?;
    let meas = measured(s);
    let valid = valid_rows(s, &nominal_plant, opts);
    if valid.iter().filter(|&&v| v).count() < 100 {
        return Err(DiagnoseError::TooShort("fewer than 100 rows away from gaps and ends".into()));
    }
    let before = residuals(s, &nominal_plant, &meas, &valid, opts);
    progress.update(Stage::Residuals, 1.0);
    // The regressors (a dozen series per row) only while they are correlated against.
    let regs = regressors(s, &before.collective, rotor_radius(model, &nominal_plant));
    let located = locate(s, &before.residual, noise_model(&before), &regs, opts, 0.0);
    drop(regs);
    progress.update(Stage::Locate, 1.0);
    let eng = Engine::new(s, model, &meas, design(s, &before, opts));
    let effective = model.effective();
    let ctx = Context::new(&effective, s, arm_length(&nominal_plant));
    let (mut hyps, mut notes) = catalogue(&ctx);
    notes.extend(s.notes.iter().cloned());
    if short {
        notes.push(short_flight_note(s, &eng, opts, requested));
    }
    if let Some(c) = super::residuals::ground_contact(s) {
        let n = c.iter().filter(|&&x| x).count();
        notes.push(format!(
            "floor contact: {n} rows within {} m of the lowest height (and {} s around them) left out",
            super::residuals::CONTACT_BAND,
            super::residuals::CONTACT_MARGIN
        ));
    }
    hyps.retain(|h| {
        let present = model.effect(h.kind).is_some();
        if present {
            notes.push(format!("the model already carries `{}`: not refitted", h.kind));
        }
        !present
    });
    let mut explain_progress = |f: f64| progress.update(Stage::Explain, f);
    let sel = explain(&eng, &ctx, &hyps, &before.collective, opts, &mut explain_progress)
        .ok_or_else(|| DiagnoseError::InvalidRecording("the nominal model cannot be evaluated on it".into()))?;
    let mut out = conclude(&eng, &ctx, &before, &sel, located, opts)?;
    out.notes.extend(notes);
    out.notes.push(format!(
        "{} model evaluations over {} fit rows",
        eng.predictions.load(std::sync::atomic::Ordering::Relaxed),
        eng.design.len()
    ));
    progress.update(Stage::Conclude, 1.0);
    Ok(out)
}

/// The loss of power of a short flight: fewer folds, and the smallest effect the significance
/// test can still accept: a held-out gain of `significance` ln n_eff for one parameter is a
/// signature of rms √(significance ln n_eff / n_c) noise floors in one channel, n_c = n_eff / 6
/// its effective samples.
fn short_flight_note(s: &Samples, eng: &Engine<'_>, opts: &Options, requested: usize) -> String {
    let n_eff = eng.design.effective_samples().max(2.0);
    let floors = (opts.significance * n_eff.ln() / (n_eff / CH as f64)).sqrt();
    format!(
        "short flight ({:.1} s): {} folds instead of {} (each at least {:.1} s), every fold must improve; \
         effects whose signature is below about {:.2} of the noise floor (rms) are not detectable",
        s.duration(),
        opts.folds,
        requested,
        opts.min_fold_s,
        floors
    )
}

fn noise_model(r: &Residuals) -> super::locate::NoiseModel<'_> {
    super::locate::NoiseModel { sigma: &r.noise, tau: &r.tau, tau_power: &r.tau_power }
}

/// The rotor radius, m: the model's ground-effect radius when it carries one, else the largest
/// radius at which the rotors do not overlap, arm × sin(π/N) (an upper bound, so a regressor is
/// never ruled out that could be active).
fn rotor_radius(model: &VehicleModel, p: &Plant) -> f64 {
    match model.effect(EffectKind::GroundEffect) {
        Some(Effect::GroundEffect { rotor_radius }) => *rotor_radius,
        _ => arm_length(p) * (std::f64::consts::PI / p.rotors().max(2) as f64).sin(),
    }
}

fn arm_length(p: &Plant) -> f64 {
    p.vehicle().positions().iter().map(|[x, y]| x.hypot(*y)).fold(0.0, f64::max)
}

fn conclude(
    eng: &Engine<'_>,
    ctx: &Context<'_>,
    before: &Residuals,
    sel: &Selection,
    located: Located,
    opts: &Options,
) -> Result<Diagnosis, DiagnoseError> {
    let st = &sel.state;
    let r0 = eng.residual_fit(&[]).unwrap_or_default();
    let cv_final = eng.cv_state(st);
    let nominal_sse = channel_sse(eng, &r0);
    let is_term = |i: &usize| st.sel[*i].hyp.kind == EffectKind::Discovered;
    let mut findings: Vec<Finding> = (0..st.sel.len())
        .filter(|i| !is_term(i))
        .filter_map(|i| finding(eng, ctx, st, i, &cv_final, &nominal_sse))
        .collect();
    let selected_terms: Vec<Discovery> =
        (0..st.sel.len()).filter(is_term).filter_map(|i| selected_discovery(eng, st, i, &cv_final)).collect();
    let mut corrected = eng.model_with(&effects_of(&st.sel));
    merge_discovered_effects(&mut corrected);
    if let Some(f) = gyro_finding(ctx, opts) {
        corrected.effects.push(f.effect.clone());
        findings.push(f);
    }
    findings.sort_by(|a, b| b.explains.total_cmp(&a.explains));
    let mut strict = opts.clone();
    strict.locate_floor = opts.unexplained_floor;
    // The corrected model's residual, what still departs in it, and the regressors.
    type Remaining = (Residuals, Located, Vec<(&'static str, Vec<f64>)>);
    let remaining = |model: &VehicleModel| -> Result<Remaining, DiagnoseError> {
        let plant = model.plant().map_err(DiagnoseError::InvalidModel)?;
        let after = residuals(ctx.samples, &plant, eng.measured, &before.valid, opts);
        let regs = regressors(ctx.samples, &before.collective, rotor_radius(eng.nominal, &plant));
        let left = locate(ctx.samples, &after.residual, noise_model(before), &regs, &strict, opts.unexplained_excess);
        Ok((after, left, regs))
    };
    let (mut after, mut left, mut regs) = remaining(&corrected)?;
    // Channels that still depart and have no selected term yet get the sparse fit of `discover`.
    let departing: Vec<Channel> = Channel::ALL
        .into_iter()
        .filter(|c| left.groups.iter().any(|g| g.channels.contains(c)))
        .filter(|c| !selected_terms.iter().any(|d| d.channel == *c))
        .collect();
    let plant = corrected.plant().map_err(DiagnoseError::InvalidModel)?;
    let more = super::discover::discover(eng, &plant, &after, &departing, opts);
    let mut discovered = merge_by_channel(selected_terms);
    if !more.is_empty() {
        let terms: Vec<_> = more.iter().flat_map(|d| d.terms.iter().copied()).collect();
        add_discovered(&mut corrected, &terms);
        (after, left, regs) = remaining(&corrected)?;
        discovered.extend(more);
    }
    let mut channels = channel_reports(eng, &before.noise, &r0, &cv_final);
    for d in &discovered {
        channels[d.channel as usize].rms_after = d.rms_after;
    }
    let unexplained = unexplained(&left);
    let confounded = sel.confounded.iter().map(|&(a, b)| confound(a, b)).collect();
    let verdict = if findings.is_empty() && unexplained.is_empty() && discovered.is_empty() {
        Verdict::Consistent
    } else {
        Verdict::Mismatch
    };
    Ok(Diagnosis {
        verdict,
        channels,
        findings,
        unexplained,
        confounded,
        discovered,
        corrected,
        located,
        hypotheses: sel.screening.clone(),
        resim: None,
        series: Series {
            t: ctx.samples.t.to_vec(),
            before: before.residual.clone(),
            after: after.residual,
            regressors: regs,
        },
        notes: Vec::new(),
    })
}

/// The discovery of selection entry `i` (a single discovered term): its coefficient's LS
/// uncertainty, and its channel's held-out SSE without it (the others refitted) and with it.
fn selected_discovery(eng: &Engine<'_>, st: &LinState, i: usize, cv_final: &select::Cv) -> Option<Discovery> {
    let Effect::Discovered { terms } = st.sel[i].effect() else { return None };
    let c = terms.first()?.channel as usize;
    let a = st.param_range(i).start;
    let cov = st.stats(&eng.design).covariance(&eng.design, &vec![0.0; st.cols.len()])?;
    let (without, _) = eng.cv_without(st, i)?;
    let sse = |cv: &select::Cv| cv.sse.iter().map(|s| s[c]).sum::<f64>();
    Some(Discovery::new(eng, terms, vec![cov[(a, a)].max(0.0).sqrt()], sse(&without), sse(cv_final)))
}

/// Discoveries on the same channel joined into one (terms in order; the held-out numbers those
/// of the first, which was selected first and explains most).
fn merge_by_channel(list: Vec<Discovery>) -> Vec<Discovery> {
    let mut out: Vec<Discovery> = Vec::new();
    for d in list {
        match out.iter_mut().find(|o| o.channel == d.channel) {
            Some(o) => {
                o.terms.extend(d.terms);
                o.uncertainty.extend(d.uncertainty);
                o.rms_after = o.rms_after.min(d.rms_after);
            }
            None => out.push(d),
        }
    }
    out
}

/// One `discovered` effect in `model` with the terms of all of them (the selection adds one per
/// term; a model file has at most one `[effects.discovered]`).
fn merge_discovered_effects(model: &mut VehicleModel) {
    let terms: Vec<crate::physics::features::Term> = model
        .effects
        .iter()
        .flat_map(|e| match e {
            Effect::Discovered { terms } => terms.clone(),
            _ => Vec::new(),
        })
        .collect();
    if terms.is_empty() {
        return;
    }
    model.effects.retain(|e| !matches!(e, Effect::Discovered { .. }));
    add_discovered(model, &terms);
}

/// `model` with discovered `terms` added: to its `discovered` effect when it carries one (a term
/// on the same channel and feature adds to the coefficient there), else as a new one.
fn add_discovered(model: &mut VehicleModel, terms: &[crate::physics::features::Term]) {
    use crate::physics::features::merge_terms;
    match model.effects.iter_mut().find_map(|e| match e {
        Effect::Discovered { terms } => Some(terms),
        _ => None,
    }) {
        Some(existing) => *existing = merge_terms(existing, terms),
        None => model.effects.push(Effect::Discovered { terms: merge_terms(&[], terms) }),
    }
}

/// Whitened SSE per channel of a fit-row residual.
fn channel_sse(eng: &Engine<'_>, r: &[f64]) -> [f64; CH] {
    let mut out = [0.0; CH];
    for (i, v) in r.iter().enumerate() {
        let c = i % CH;
        out[c] += (v * eng.design.weight[c]).powi(2);
    }
    out
}

fn channel_reports(eng: &Engine<'_>, noise: &[f64; CH], r0: &[f64], cv: &select::Cv) -> Vec<ChannelReport> {
    let n = eng.design.len().max(1) as f64;
    let before = channel_sse(eng, r0);
    (0..CH)
        .map(|c| {
            let after: f64 = cv.sse.iter().map(|s| s[c]).sum();
            ChannelReport {
                channel: Channel::ALL[c],
                noise: noise[c],
                rms_before: (before[c] / n).sqrt() / eng.design.weight[c],
                rms_after: (after / n).sqrt() / eng.design.weight[c],
            }
        })
        .collect()
}

/// The finding of selection entry `i`: leave-one-out held-out share, channels, uncertainty.
fn finding(
    eng: &Engine<'_>,
    ctx: &Context<'_>,
    st: &LinState,
    i: usize,
    cv_final: &select::Cv,
    nominal_sse: &[f64; CH],
) -> Option<Finding> {
    let s = &st.sel[i];
    let (without, r_without) = eng.cv_without(st, i)?;
    // A signature confined to one fold was tested in sample; its share is measured so too.
    let std::ops::Range { start: a, end: b } = st.param_range(i);
    let in_sample = s.hyp.windows.is_none() && eng.signature_in_one_fold(&st.cols[a..b]);
    let sse = |cv: &select::Cv, c: usize| -> f64 {
        if in_sample { cv.fitted.iter() } else { cv.sse.iter() }.map(|x| x[c]).sum()
    };
    let diff: [f64; CH] = core::array::from_fn(|c| sse(&without, c) - sse(cv_final, c));
    let mut chans: Vec<usize> =
        (0..CH).filter(|&c| diff[c] >= 0.02 * nominal_sse[c] && diff[c] >= 25.0 * eng.design.tau[c]).collect();
    if chans.is_empty() {
        chans.push((0..CH).max_by(|&x, &y| diff[x].total_cmp(&diff[y]))?);
    }
    let gained: f64 = chans.iter().map(|&c| diff[c]).sum();
    let total: f64 = chans.iter().map(|&c| nominal_sse[c]).sum();
    let effect = s.effect();
    // A finding whose parameters the data cannot bound is not a finding.
    let mut uncertainty = uncertainty(eng, st, i, cv_final)?;
    if let Effect::RotorFault { .. } = effect {
        // The onset is located to the half-interval of the recording.
        let dt = super::signal::median_interval(ctx.samples.t);
        uncertainty.insert("onset", ParamValue::Number(0.5 * dt));
    }
    let contribution: Vec<f64> = r_without.iter().zip(&st.r).map(|(w, r)| w - r).collect();
    Some(Finding {
        parameters: effect.parameters(),
        uncertainty,
        channels: chans.iter().map(|&c| Channel::ALL[c]).collect(),
        windows: s.hyp.windows.clone().or_else(|| signature_windows(eng, ctx, &contribution)),
        explains: (gained / total.max(1e-300)).clamp(0.0, 1.0),
        in_sample,
        summary: super::conclude_text::summary(&effect, ctx),
        effect,
    })
}

/// One-sigma uncertainties by spec name: the LS covariance (scaled by the residual variance and
/// the noise correlation time) plus the spread of the fold solutions, propagated through θ → spec;
/// `None` when the information matrix has no usable inverse.
fn uncertainty(
    eng: &Engine<'_>,
    st: &LinState,
    i: usize,
    cv: &select::Cv,
) -> Option<BTreeMap<&'static str, ParamValue>> {
    let std::ops::Range { start: a, end: b } = st.param_range(i);
    let p = b - a;
    let cov = eng.parameter_covariance(st, a..b, cv)?;
    let s = &st.sel[i];
    let base = flatten(&s.effect());
    let jac: Vec<Vec<f64>> = (0..p)
        .map(|j| {
            let h = s.hyp.step[j] * 1e-3;
            let mut th = s.theta.clone();
            th[j] += h;
            flatten(&(s.hyp.build)(&th)).iter().zip(&base).map(|(x, y)| (x.2 - y.2) / h).collect()
        })
        .collect();
    let sd: Vec<f64> = (0..base.len())
        .map(|m| {
            let v: f64 = (0..p)
                .flat_map(|x| (0..p).map(move |y| (x, y)))
                .map(|(x, y)| jac[x][m] * cov[(x, y)] * jac[y][m])
                .sum();
            v.max(0.0).sqrt()
        })
        .collect();
    Some(regroup(&base, &sd))
}

/// Reassembles flattened values into the parameter map shape.
fn regroup(shape: &[(&'static str, Option<usize>, f64)], values: &[f64]) -> BTreeMap<&'static str, ParamValue> {
    let mut out: BTreeMap<&'static str, ParamValue> = BTreeMap::new();
    for ((name, idx, _), &v) in shape.iter().zip(values) {
        match idx {
            None => {
                out.insert(name, ParamValue::Number(v));
            }
            Some(_) => match out.entry(name).or_insert_with(|| ParamValue::Array(Vec::new())) {
                ParamValue::Array(a) => a.push(v),
                other => *other = ParamValue::Array(vec![v]),
            },
        }
    }
    out
}

/// Windows where a finding's contribution (whitened, smoothed) exceeds half the noise floor;
/// `None` when that covers most of the flight.
fn signature_windows(eng: &Engine<'_>, ctx: &Context<'_>, contribution: &[f64]) -> Option<Vec<Window>> {
    let d = &eng.design;
    let times: Vec<f64> = d.rows.iter().map(|&k| ctx.samples.t[k]).collect();
    let mag: Vec<f64> = (0..d.len())
        .map(|row| (0..CH).map(|c| (contribution[row * CH + c] * d.weight[c]).powi(2)).fold(0.0, f64::max).sqrt())
        .collect();
    let segs = ctx.samples.segments_of(&d.rows);
    let smooth = super::signal::moving_average(&times, &mag, &segs, 0.3);
    let flags: Vec<bool> = smooth.iter().map(|&m| m > 0.5).collect();
    let w = locate::runs(&times, &flags, d.merge_gap(1.0), 0.2);
    let covered: f64 = w.iter().map(|w| w[1] - w[0]).sum();
    (covered < 0.8 * ctx.samples.duration()).then_some(w)
}

/// The gyro-bias finding from attitude drift, when significant and plausible.
fn gyro_finding(ctx: &Context<'_>, opts: &Options) -> Option<Finding> {
    if ctx.model.effect(EffectKind::GyroBias).is_some() {
        return None;
    }
    let fit = gyro_bias::fit(ctx.samples, opts.drift_window_s, opts.folds)?;
    let largest = fit.bias.iter().fold(0.0f64, |m, b| m.max(b.abs()));
    let ok = fit.gain > fit.threshold && fit.folds_improved + 1 >= opts.folds && (0.0005..=0.06).contains(&largest);
    if !ok {
        return None;
    }
    let effect = Effect::GyroBias { bias: fit.bias };
    let channels = (0..3).filter(|&i| fit.bias[i].abs() > 3.0 * fit.sd[i]).map(|i| Channel::ALL[3 + i]).collect();
    let mut uncertainty = BTreeMap::new();
    uncertainty.insert("bias", ParamValue::Array(fit.sd.to_vec()));
    Some(Finding {
        parameters: effect.parameters(),
        uncertainty,
        channels,
        windows: None,
        explains: fit.explains,
        in_sample: false,
        summary: super::conclude_text::summary(&effect, ctx),
        effect,
    })
}

/// The remaining departures, one entry per group of channels.
fn unexplained(left: &Located) -> Vec<Unexplained> {
    left.groups
        .iter()
        .map(|g| Unexplained {
            channels: g.channels.clone(),
            windows: g.windows.clone(),
            summary: format!("{}; no effect of the catalogue explains it", g.summary),
        })
        .collect()
}

fn confound(kept: EffectKind, other: EffectKind) -> Confounded {
    Confounded { effects: vec![kept, other], summary: super::conclude_text::separating_manoeuvre(kept, other) }
}

/// All hypotheses of a recording (for tools that list them).
pub fn hypothesis_labels(s: &Samples, model: &VehicleModel) -> Result<Vec<String>, DiagnoseError> {
    let plant = model.plant().map_err(DiagnoseError::InvalidModel)?;
    let effective = model.effective();
    let ctx = Context::new(&effective, s, arm_length(&plant));
    Ok(catalogue(&ctx).0.into_iter().map(|h| h.label).collect())
}
