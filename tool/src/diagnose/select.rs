//! Explain: screen every hypothesis on the current residual, add the best by forward selection
//! (refitting the whole selection jointly through the full prediction after each addition), and
//! keep an addition only if it is significant on held-out data, physically plausible and not
//! pinned at a bound. Near-equal alternatives are recorded as confounded.

use super::discover::FeatureTable;
use super::engine::{apply_step, delta_bounds, effects_of, par_map, Engine, Selected};
use super::hypotheses::{aero, rotors, Context, Hypothesis};
use super::lsq::{Bounds, Column, FoldStats, CH};
use super::Options;
use crate::physics::effects::{Effect, EffectKind, Window};
use crate::physics::features::{Channel, Feature};
use std::borrow::Cow;

/// A hypothesis linearised at its own best fit on the current residual: r_new ≈ r − offset − X δ.
#[derive(Clone)]
pub struct Candidate {
    /// Hypothesis and linearisation point θ*.
    pub sel: Selected,
    /// Change of the prediction from θ0 to θ* at the fit rows (empty when θ* = θ0).
    pub offset: Vec<f64>,
    /// Jacobian columns at θ*.
    pub cols: Vec<Column>,
}

/// The selection at a fitted point, linearised for held-out scoring.
#[derive(Clone)]
pub struct LinState {
    /// Selected hypotheses.
    pub sel: Vec<Selected>,
    /// Fit-row residual at the selection's parameters.
    pub r: Vec<f64>,
    /// Jacobian columns of the selection's parameters.
    pub cols: Vec<Column>,
}

impl LinState {
    /// Index range of entry `i`'s parameters in the concatenated θ (and in `cols`).
    pub fn param_range(&self, i: usize) -> std::ops::Range<usize> {
        let a: usize = self.sel[..i].iter().map(|s| s.theta.len()).sum();
        a..a + self.sel[i].theta.len()
    }

    /// The normal equations of the selection's columns for its residual.
    pub fn stats(&self, d: &super::lsq::Design) -> FoldStats {
        FoldStats::new(d, &self.cols.iter().collect::<Vec<_>>(), &self.r)
    }
}

/// Held-out whitened SSE per fold and channel, and the fold solutions.
#[derive(Clone, Debug)]
pub struct Cv {
    /// `sse[fold][channel]`.
    pub sse: Vec<[f64; CH]>,
    /// Fold solutions δ (selection columns first, then the candidate's).
    pub delta: Vec<Vec<f64>>,
    /// The solution on all folds.
    pub full: Vec<f64>,
    /// `fitted[fold][channel]`: in-sample whitened SSE of each fold at the all-fold solution.
    pub fitted: Vec<[f64; CH]>,
    /// Whether the candidate's signature lies in one fold ([`CONFINED_SHARE`]): then no fold can
    /// hold it out, and it is tested in sample ([`Engine::score`]).
    pub confined: bool,
}

/// A candidate with at least this share of its signature's whitened energy in one fold is
/// confined to that fold (a low hover for `ground_effect`): blocked cross-validation fits it on
/// folds where it is absent and so cannot test it. When its support follows from a physical
/// regressor and not from a search of the residual, it is tested in sample instead, against the
/// same threshold (2 ln n_eff per parameter), the test of an information criterion. A windowed
/// force, whose windows were found in the residual, stays held out.
pub const CONFINED_SHARE: f64 = 0.9;

/// The score of a hypothesis against the current selection.
#[derive(Clone, Debug, PartialEq)]
pub struct Score {
    /// Label of the hypothesis.
    pub label: String,
    /// Held-out improvement, whitened and divided by each channel's correlation time.
    pub gain: f64,
    /// Significance threshold the gain must beat.
    pub threshold: f64,
    /// Change of the information criterion (negative favours the hypothesis).
    pub delta_bic: f64,
    /// Folds whose held-out error improved (or did not change: a fold in which the hypothesis'
    /// regressor is not excited, e.g. no low flight for `ground_effect`, neither testifies for nor
    /// against it).
    pub folds_improved: usize,
    /// The held-out gain of each fold.
    pub fold_gains: Vec<f64>,
    /// Why it was not kept, if it was not.
    pub rejected: Option<String>,
}

impl Score {
    /// What became of the hypothesis, in words: "significant", "below the threshold", or
    /// "rejected: " and the reason.
    pub fn outcome(&self) -> String {
        match (&self.rejected, self.gain > self.threshold) {
            (Some(r), _) => format!("rejected: {r}"),
            (None, false) => "below the threshold".to_string(),
            (None, true) => "significant".to_string(),
        }
    }
}

/// A fold whose held-out gain is above −max(this, 1 % of the total gain) (in the units of
/// [`Score::gain`]: whitened squared error over τ, about one unit per parameter under pure noise)
/// is not counted as worse: the hypothesis left it (nearly) unchanged, e.g. a fold without low
/// flight for `ground_effect`.
const UNTOUCHED_FOLD: f64 = 1.0;

/// The outcome of the explain stage.
pub struct Selection {
    /// Final linearised state of the selection.
    pub state: LinState,
    /// Scores of every hypothesis in the first round (against the nominal model).
    pub screening: Vec<Score>,
    /// Pairs of hypotheses that explain the data about equally well: (kept, alternative).
    pub confounded: Vec<(EffectKind, EffectKind)>,
}

impl Engine<'_> {
    fn cv(&self, cols: &[&Column], target: &[f64], bounds: &Bounds) -> Cv {
        let stats = FoldStats::new(&self.design, cols, target);
        let (sse, sols) = stats.cross_validate(bounds);
        let full = stats.fit(&|_| true, bounds).delta;
        let fitted = (0..self.design.folds).map(|f| stats.sse(f, &full)).collect();
        Cv { sse, delta: sols.into_iter().map(|s| s.delta).collect(), full, fitted, confined: false }
    }

    /// Covariance of the selection's parameters `range` (indices into its concatenated θ): the
    /// least-squares covariance ([`FoldStats::covariance`]) plus the jackknife spread of the fold
    /// solutions of `cv` (the held-out scores of `st`), which a misfit between folds widens.
    pub fn parameter_covariance(
        &self,
        st: &LinState,
        range: std::ops::Range<usize>,
        cv: &Cv,
    ) -> Option<nalgebra::DMatrix<f64>> {
        let cov_ls = st.stats(&self.design).covariance(&self.design, &vec![0.0; st.cols.len()])?;
        let a = range.start;
        let k = cv.delta.len() as f64;
        let mean: Vec<f64> = range.clone().map(|j| cv.delta.iter().map(|d| d[j]).sum::<f64>() / k).collect();
        Some(nalgebra::DMatrix::from_fn(range.len(), range.len(), |x, y| {
            let jack =
                (k - 1.0) / k * cv.delta.iter().map(|d| (d[a + x] - mean[x]) * (d[a + y] - mean[y])).sum::<f64>();
            cov_ls[(a + x, a + y)] + jack
        }))
    }

    /// The held-out scores of the selection without entry `i` (the others' parameters and columns
    /// kept), and its fit-row residual.
    pub fn cv_without(&self, st: &LinState, i: usize) -> Option<(Cv, Vec<f64>)> {
        let (sel, cols) = without(&st.sel, &st.cols, &[i]);
        let r = self.residual_fit(&effects_of(&sel))?;
        Some((self.cv_state(&LinState { sel, r: r.clone(), cols }), r))
    }

    /// Held-out SSE of the selection alone.
    pub fn cv_state(&self, st: &LinState) -> Cv {
        self.cv(&st.cols.iter().collect::<Vec<_>>(), &st.r, &delta_bounds(&st.sel))
    }

    /// Held-out SSE of the selection plus a candidate (linearised).
    fn cv_with(&self, st: &LinState, c: &Candidate) -> Cv {
        let target: Vec<f64> =
            if c.offset.is_empty() { st.r.clone() } else { st.r.iter().zip(&c.offset).map(|(r, o)| r - o).collect() };
        let cols: Vec<&Column> = st.cols.iter().chain(&c.cols).collect();
        let bounds = delta_bounds(&st.sel).join(&delta_bounds(std::slice::from_ref(&c.sel)));
        let mut cv = self.cv(&cols, &target, &bounds);
        // A support chosen from the residual (windows) has no valid in-sample test: the search
        // itself fits the noise. Only a physical regressor's support (height, ...) is tested so.
        cv.confined = c.sel.hyp.windows.is_none() && self.signature_in_one_fold(&c.cols);
        cv
    }

    /// Whether columns `cols` put at least [`CONFINED_SHARE`] of their whitened energy in one fold.
    pub fn signature_in_one_fold(&self, cols: &[Column]) -> bool {
        let d = &self.design;
        let mut energy = vec![0.0; d.folds];
        for (row, &f) in d.fold.iter().enumerate() {
            for c in 0..CH {
                let w2 = d.weight[c] * d.weight[c];
                energy[f] += cols.iter().map(|col| w2 * col.at(row, c).powi(2)).sum::<f64>();
            }
        }
        let total: f64 = energy.iter().sum();
        total > 0.0 && energy.iter().any(|&e| e >= CONFINED_SHARE * total)
    }

    /// The significance threshold for `p` added parameters.
    fn threshold(&self, p: usize, opts: &Options) -> f64 {
        opts.significance * p as f64 * self.design.effective_samples().max(2.0).ln()
    }

    /// The score of `with` against `base` for `p` added parameters: held-out, or in sample when
    /// the addition is `confined` to one fold ([`CONFINED_SHARE`]).
    fn score(&self, label: &str, p: usize, base: &Cv, with: &Cv, confined: bool, opts: &Options) -> Score {
        let pick = |cv: &Cv| -> Vec<[f64; CH]> {
            if confined {
                cv.fitted.clone()
            } else {
                cv.sse.clone()
            }
        };
        let (b, w) = (pick(base), pick(with));
        let g: Vec<f64> =
            b.iter().zip(&w).map(|(b, w)| (0..CH).map(|c| (b[c] - w[c]) / self.design.tau[c]).sum()).collect();
        let gain: f64 = g.iter().sum();
        let n = self.design.effective_samples().max(2.0);
        let sse = |s: &[[f64; CH]]| -> f64 {
            s.iter().map(|s| (0..CH).map(|c| s[c] / self.design.tau[c]).sum::<f64>()).sum()
        };
        let (with, base) = (&w[..], &b[..]);
        let delta_bic = super::lsq::bic(sse(with), n, p) - super::lsq::bic(sse(base), n, 0);
        Score {
            label: label.to_string(),
            gain,
            threshold: self.threshold(p, opts),
            delta_bic,
            folds_improved: g.iter().filter(|&&x| x > -UNTOUCHED_FOLD.max(0.01 * gain.abs())).count(),
            fold_gains: g,
            rejected: None,
        }
    }

    /// The prediction change from the no-effect point to θ, and the Jacobian at θ.
    fn linearise(&self, base_sel: &[Selected], cand: Selected, base_pred: &[f64]) -> Option<Candidate> {
        let mut all = base_sel.to_vec();
        all.push(cand.clone());
        let at_zero = cand.theta == cand.hyp.theta0;
        let pred = if at_zero { base_pred.to_vec() } else { self.predict_fit(&effects_of(&all))? };
        let offset = if at_zero { Vec::new() } else { pred.iter().zip(base_pred).map(|(a, b)| a - b).collect() };
        let cols = self.jacobian(&all[all.len() - 1..], &pred);
        Some(Candidate { sel: cand, offset, cols })
    }

    /// Screens one hypothesis against the nominal: linear ones at θ0, nonlinear ones from the best
    /// of their starting points refined by Levenberg–Marquardt.
    fn screen(&self, h: &Hypothesis, base_pred: &[f64], r0_sse: f64) -> Option<Candidate> {
        let mut start = Selected { hyp: h.clone(), theta: h.theta0.clone() };
        if h.nonlinear {
            let mut best = r0_sse;
            for s in &h.starts {
                let trial = Selected { hyp: h.clone(), theta: s.clone() };
                if let Some(r) = self.residual_fit(&effects_of(std::slice::from_ref(&trial))) {
                    let sse = self.wsse(&r);
                    if sse < best {
                        best = sse;
                        start = trial;
                    }
                }
            }
            start = self.refine(vec![start.clone()], 3, None).map(|x| x.sel[0].clone()).unwrap_or(start);
        }
        self.linearise(&[], start, base_pred)
    }
}

/// Runs the explain stage; `collective` is the nominal model's collective thrust over mass per row
/// (m/s², [`super::residuals::Residuals::collective`]), the input of the feature terms.
pub fn explain(
    eng: &Engine<'_>,
    ctx: &Context<'_>,
    hyps: &[Hypothesis],
    collective: &[f64],
    opts: &Options,
    progress: &mut dyn FnMut(f64),
) -> Option<Selection> {
    let base_pred = eng.predict_fit(&[])?;
    let meas = eng.measured_fit();
    let r0: Vec<f64> = meas.iter().zip(&base_pred).map(|(m, p)| m - p).collect();
    let r0_sse = eng.wsse(&r0);
    let cands = screen_all(eng, hyps, &base_pred, r0_sse);
    let nominal = eng.nominal.plant().ok()?;
    let features = FeatureTable::new(eng, &nominal, collective);
    progress(0.6);
    let start = LinState { sel: Vec::new(), r: r0, cols: Vec::new() };
    let greedy = grow(eng, ctx, &cands, &features, start.clone(), None, opts, progress);
    let chosen = match greedy.alternative {
        None => greedy.selection,
        Some(first) => {
            let route = Some((first, greedy.history.as_slice()));
            let other = grow(eng, ctx, &cands, &features, start, route, opts, &mut |_| {});
            better_path(eng, greedy.selection, other, opts)
        }
    };
    Some(beyond_torque_gain_floor(eng, ctx, chosen, opts))
}

/// The better of the greedy path's selection and the other path's.
fn better_path(eng: &Engine<'_>, greedy: Selection, other: Path, opts: &Options) -> Selection {
    // The same effects by another route: the first path's record (its confounded pairs) stands.
    if other.merged || labels(&other.selection.state) == labels(&greedy.state) {
        return greedy;
    }
    let (g, o) = (eng.penalized_held_out(&greedy.state, opts), eng.penalized_held_out(&other.selection.state, opts));
    let folds_better = eng.folds_better(&other.selection.state, &greedy.state);
    // Both paths end with backward elimination, so every entry of each is significant.
    let better = o < g && folds_better + opts.folds_allowed_worse >= eng.design.folds;
    if better {
        other.selection
    } else {
        greedy
    }
}

/// The selection without the entries that the recording's torque-gain floor
/// ([`super::hypotheses::body::torque_gain_floor`]) explains as well: with the floor's apparent
/// inertia (three axes, within its ±6 % band) fitted beside the selection, every entry must stay
/// significant ([`entry_margin`]); while the least significant does not, it leaves and the rest
/// are refitted with the floor. A thrust scale that took the floor's torque gain, and the mass
/// that then put acc_z back, leave so. A selection that holds an inertia already carries the
/// floor; one from which nothing leaves is returned as it was, otherwise the rest is refitted
/// without the floor.
fn beyond_torque_gain_floor(eng: &Engine<'_>, ctx: &Context<'_>, sel: Selection, opts: &Options) -> Selection {
    let st = &sel.state;
    if st.sel.is_empty() || st.sel.iter().any(|s| s.hyp.kind == EffectKind::Inertia) {
        return sel;
    }
    let floor = super::hypotheses::body::torque_gain_floor(ctx);
    let mut with_floor = st.sel.clone();
    with_floor.push(Selected { theta: floor.theta0.clone(), hyp: floor });
    // The floor enters linearly at the nominal inertia (its columns beside the selection's): the
    // held-out tests fit it within its bounds, and only what leaves is refitted.
    let Some(pred) = eng.predict_fit(&effects_of(&with_floor)) else { return sel };
    let mut cols = st.cols.clone();
    cols.extend(eng.jacobian_from(&with_floor, st.sel.len(), &pred));
    let kept = without_redundant(eng, LinState { sel: with_floor, r: st.r.clone(), cols }, 1, opts);
    if kept.sel.len() == st.sel.len() + 1 {
        return sel;
    }
    let (rest, _) = without(&kept.sel, &kept.cols, &[kept.sel.len() - 1]);
    let state = match eng.refine(rest, opts.refine_iterations, None) {
        Some(r) => LinState { sel: r.sel, r: r.r, cols: r.cols },
        None => return sel,
    };
    Selection { state, ..sel }
}

/// Entry `i`'s significance margin against the rest of the selection: the held-out gain of the
/// selection over the selection without it (the others refitted), less the threshold for its
/// parameters, tested in sample when its signature is confined to one fold as at its acceptance.
fn entry_margin(eng: &Engine<'_>, st: &LinState, with: &Cv, i: usize, opts: &Options) -> Option<f64> {
    let (without, _) = eng.cv_without(st, i)?;
    let s = &st.sel[i];
    let confined = s.hyp.windows.is_none() && eng.signature_in_one_fold(&st.cols[st.param_range(i)]);
    let score = eng.score(&s.hyp.label, s.theta.len(), &without, with, confined, opts);
    Some(score.gain - score.threshold)
}

/// Backward elimination after the forward path: while some entry no longer passes the
/// significance test against the others ([`entry_margin`] ≤ 0), the least significant leaves and
/// the rest are refitted. An entry accepted early may have become redundant once later ones took
/// what it explained (a catalogue effect that shared a feature's signature before the discovered
/// term for that feature entered, or one effect of a pair that a third one covers). The last
/// `kept_last` entries are never tested and never leave (the recording's floor in
/// [`beyond_torque_gain_floor`]).
fn without_redundant(eng: &Engine<'_>, mut state: LinState, kept_last: usize, opts: &Options) -> LinState {
    while state.sel.len() > 1 + kept_last {
        let with = eng.cv_state(&state);
        let margins: Vec<(usize, f64)> = (0..state.sel.len() - kept_last)
            .map(|i| (i, entry_margin(eng, &state, &with, i, opts).unwrap_or(f64::INFINITY)))
            .collect();
        let Some(&(worst, margin)) = margins.iter().min_by(|a, b| a.1.total_cmp(&b.1)) else { break };
        if margin > 0.0 {
            break;
        }
        let (sel, cols) = without(&state.sel, &state.cols, &[worst]);
        match eng.refine(sel, opts.refine_iterations, Some(cols)) {
            Some(r) => state = LinState { sel: r.sel, r: r.r, cols: r.cols },
            None => break,
        }
    }
    state
}

/// A first effect whose screening gain is at least this share of the one forward selection
/// accepts first starts a second selection path ([`explain`]).
pub const ALTERNATIVE_FIRST: f64 = 0.5;

/// One forward-selection path and the first effect of the other path worth trying.
struct Path {
    selection: Selection,
    /// The kind of the best other first effect, when its gain is at least [`ALTERNATIVE_FIRST`]
    /// of the accepted one's (only on the unforced path).
    alternative: Option<EffectKind>,
    /// The selection's effects ([`labels`]) after each round.
    history: Vec<Vec<String>>,
    /// `true` when a forced path reached effects the first path held after one of its rounds:
    /// from there on it is the first path, and it stopped.
    merged: bool,
}

/// The labels of a selection's effects, sorted.
fn labels(st: &LinState) -> Vec<String> {
    let mut k: Vec<String> = st.sel.iter().map(|s| s.hyp.label.clone()).collect();
    k.sort();
    k
}

impl Engine<'_> {
    /// The number of folds in which selection `a` has the lower held-out whitened SSE than `b`.
    fn folds_better(&self, a: &LinState, b: &LinState) -> usize {
        let (ca, cb) = (self.cv_state(a), self.cv_state(b));
        let fold = |s: &[f64; CH]| (0..CH).map(|c| s[c] / self.design.tau[c]).sum::<f64>();
        ca.sse.iter().zip(&cb.sse).filter(|(x, y)| fold(x) < fold(y)).count()
    }

    /// The held-out whitened SSE of a selection (over τ_c, as [`Score::gain`]) plus the
    /// significance threshold for all its parameters: the criterion that compares two selection
    /// paths with the same units and penalty as each addition's test.
    fn penalized_held_out(&self, st: &LinState, opts: &Options) -> f64 {
        let cv = self.cv_state(st);
        let sse: f64 = cv.sse.iter().map(|s| (0..CH).map(|c| s[c] / self.design.tau[c]).sum::<f64>()).sum();
        let p: usize = st.sel.iter().map(|s| s.theta.len()).sum();
        sse + self.threshold(p, opts)
    }
}

/// Forward selection from `state`: each round scores every candidate against the current
/// selection, adds the best that passes [`try_add`] (or a discovered term instead), until none
/// does. With `route` = (kind, the first path's history), the first round considers only that
/// kind of effect, and the path stops as soon as it holds effects the first path held.
#[allow(clippy::too_many_arguments)]
fn grow(
    eng: &Engine<'_>,
    ctx: &Context<'_>,
    cands: &[Candidate],
    features: &FeatureTable,
    mut state: LinState,
    route: Option<(EffectKind, &[Vec<String>])>,
    opts: &Options,
    progress: &mut dyn FnMut(f64),
) -> Path {
    let first = route.map(|r| r.0);
    let mut history = Vec::new();
    let mut merged = false;
    let mut screening = Vec::new();
    let mut confounded = Vec::new();
    let mut alternative = None;
    for round in 0..opts.max_effects {
        let base_cv = eng.cv_state(&state);
        // The screened candidates are borrowed (their Jacobian columns are most of the memory);
        // only the time-limited ones built for this round are owned.
        let mut pool: Vec<Cow<'_, Candidate>> = cands
            .iter()
            .filter(|c| !state.sel.iter().any(|s| s.hyp.kind == c.sel.hyp.kind))
            .map(Cow::Borrowed)
            .collect();
        pool.extend(time_limited(eng, ctx, &state, cands, opts).into_iter().map(Cow::Owned));
        // Each candidate's joint linear fit is independent of the others'.
        let fits = par_map(&pool, |c| {
            let cv = eng.cv_with(&state, c);
            let mut score = eng.score(&c.sel.hyp.label, c.sel.theta.len(), &base_cv, &cv, cv.confined, opts);
            score.rejected = surrogate_check(&state, c, &cv);
            (score, cv)
        });
        let mut scored: Vec<(Score, Cow<'_, Candidate>, Cv)> =
            pool.into_iter().zip(fits).map(|(c, (score, cv))| (score, c, cv)).collect();
        scored.sort_by(|a, b| (b.0.gain - b.0.threshold).total_cmp(&(a.0.gain - a.0.threshold)));
        if round == 0 {
            screening = scored.iter().map(|(s, _, _)| s.clone()).collect();
        }
        let forced = if round == 0 { first } else { None };
        let mut accepted = None;
        let mut tries = 0;
        for (s, c, cv) in scored.iter().filter(|(_, c, _)| forced.is_none_or(|k| c.sel.hyp.kind == k)) {
            if s.gain <= s.threshold || tries >= opts.tries_per_round {
                break;
            }
            if s.rejected.is_some() {
                continue;
            }
            tries += 1;
            if let Some((next, score)) = try_add(eng, &state, c, cv, &base_cv, opts) {
                if score.rejected.is_none() {
                    accepted = Some((next, s.clone(), c.clone()));
                    break;
                }
                mark(&mut screening, &score);
            }
        }
        if round == 0 && first.is_none() {
            alternative = accepted.as_ref().and_then(|(_, a, c)| {
                scored
                    .iter()
                    .filter(|(s, o, _)| {
                        o.sel.hyp.kind != c.sel.hyp.kind
                            && o.sel.hyp.kind != EffectKind::Discovered
                            && s.rejected.is_none()
                            && s.gain > s.threshold
                            && s.gain >= ALTERNATIVE_FIRST * a.gain
                    })
                    .map(|(_, o, _)| o.sel.hyp.kind)
                    .next()
            });
        }
        let best_named = accepted.as_ref().map_or(0.0, |(_, s, _)| s.gain);
        if forced.is_none() {
            if let Some(next) = discovered_instead(eng, features, &state, &base_cv, best_named, opts) {
                state = next;
                progress(0.6 + 0.4 * (round + 1) as f64 / opts.max_effects as f64);
                history.push(labels(&state));
                continue;
            }
        }
        let Some((next, s, c)) = accepted else { break };
        confounded.extend(confounds(eng, &next, &s, &c, &scored, opts));
        state = next;
        progress(0.6 + 0.4 * (round + 1) as f64 / opts.max_effects as f64);
        history.push(labels(&state));
        if route.is_some_and(|(_, h)| h.contains(history.last().unwrap_or(&Vec::new()))) {
            merged = true;
            break;
        }
    }
    let state = without_redundant(eng, without_indistinct(eng, state, opts), 0, opts);
    Path { selection: Selection { state, screening, confounded }, alternative, history, merged }
}

/// The selection without the entries that, at the final joint fit, cannot be told from an
/// artefact of the recording ([`Hypothesis::indistinct`]; later additions move earlier entries'
/// parameters), refitted when any leave.
fn without_indistinct(eng: &Engine<'_>, state: LinState, opts: &Options) -> LinState {
    if state.sel.iter().all(|s| s.hyp.indistinct.is_none()) {
        return state;
    }
    let cv = eng.cv_state(&state);
    let drop: Vec<usize> = (0..state.sel.len()).filter(|&i| indistinct_entry(eng, &state, i, &cv).is_some()).collect();
    if drop.is_empty() {
        return state;
    }
    let (sel, cols) = without(&state.sel, &state.cols, &drop);
    match eng.refine(sel, opts.refine_iterations, Some(cols)) {
        Some(r) => LinState { sel: r.sel, r: r.r, cols: r.cols },
        None => state,
    }
}

/// How much more held-out gain a discovered term (structure outside the catalogue) must have than
/// the best catalogue effect of the round to enter the selection instead: a named effect wins
/// unless the data clearly follow something else. A catalogue effect with a feature's signature
/// (rotor drag, ground effect, mass) ties with that feature at best, and one acting in several
/// channels gains more than a one-channel term.
pub const DISCOVERY_MARGIN: f64 = 1.5;

/// The selection with the best single discovered term added, when that term's held-out gain is
/// significant and above [`DISCOVERY_MARGIN`] × `best_named` (the gain of the catalogue effect
/// this round would otherwise accept, 0 if none); `None` otherwise. Without this, structure the
/// catalogue lacks is taken by whatever catalogue effect correlates with it best, and further
/// effects pile on to repair the damage.
fn discovered_instead(
    eng: &Engine<'_>,
    table: &FeatureTable,
    state: &LinState,
    base_cv: &Cv,
    best_named: f64,
    opts: &Options,
) -> Option<LinState> {
    let taken: Vec<(Channel, Feature)> = state
        .sel
        .iter()
        .filter_map(|s| match s.effect() {
            Effect::Discovered { terms } => terms.first().map(|t| (t.channel, t.feature)),
            _ => None,
        })
        .collect();
    let (channel, feature, col, rms) = super::discover::best_term(eng, table, &state.r, &taken)?;
    let hyp = super::discover::term_hypothesis(channel, feature, rms);
    let cand = Candidate { sel: Selected { theta: hyp.theta0.clone(), hyp }, offset: Vec::new(), cols: vec![col] };
    let cv = eng.cv_with(state, &cand);
    let score = eng.score(&cand.sel.hyp.label, 1, base_cv, &cv, false, opts);
    if score.gain <= score.threshold || score.gain <= DISCOVERY_MARGIN * best_named {
        return None;
    }
    let (next, score) = try_add(eng, state, &cand, &cv, base_cv, opts)?;
    score.rejected.is_none().then_some(next)
}

/// Screens every hypothesis against the nominal model (in parallel: the screens are
/// independent, each runs its own predictions); candidates in the order of `hyps`.
fn screen_all(eng: &Engine<'_>, hyps: &[Hypothesis], base_pred: &[f64], r0_sse: f64) -> Vec<Candidate> {
    // The costliest first (a nonlinear one refines from several starts), so that the two threads
    // of `par_map` end together; the candidates keep the catalogue's order.
    let cost = |h: &Hypothesis| if h.nonlinear { 4 * h.starts.len().max(1) + 8 } else { 1 } * (h.theta0.len() + 1);
    let mut order: Vec<usize> = (0..hyps.len()).collect();
    order.sort_by_key(|&i| std::cmp::Reverse(cost(&hyps[i])));
    let mut screened: Vec<(usize, Option<Candidate>)> =
        order.iter().copied().zip(par_map(&order, |&i| eng.screen(&hyps[i], base_pred, r0_sse))).collect();
    screened.sort_by_key(|(i, _)| *i);
    screened.into_iter().filter_map(|(_, c)| c).collect()
}

/// Plausibility of a candidate at its surrogate (linearised, all-fold) solution, checked before
/// the expensive joint refit.
fn surrogate_check(st: &LinState, c: &Candidate, cv: &Cv) -> Option<String> {
    let k: usize = st.sel.iter().map(|s| s.theta.len()).sum();
    let theta: Vec<f64> = c.sel.theta.iter().zip(&cv.full[k..]).map(|(t, d)| t + d).collect();
    if let Err(e) = (c.sel.hyp.check)(&theta) {
        return Some(e);
    }
    c.sel.hyp.pinned(&theta).then(|| "pinned at a bound of the search".to_string())
}

fn mark(screening: &mut [Score], s: &Score) {
    if let Some(x) = screening.iter_mut().find(|x| x.label == s.label) {
        x.rejected = s.rejected.clone();
    }
}

/// Adds a candidate, refits the selection jointly, and scores the result exactly.
fn try_add(
    eng: &Engine<'_>,
    st: &LinState,
    c: &Candidate,
    joint: &Cv,
    base_cv: &Cv,
    opts: &Options,
) -> Option<(LinState, Score)> {
    let mut sel = st.sel.clone();
    sel.push(c.sel.clone());
    // Start from the joint linear solution, with the Jacobian it was computed from.
    let mut sel = apply_step(&sel, &joint.full);
    if c.sel.hyp.kind == EffectKind::RotorFault {
        sel = refine_onset(eng, sel);
    }
    let cols: Vec<Column> = st.cols.iter().chain(&c.cols).cloned().collect();
    let mut refined = eng.refine(sel, opts.refine_iterations, Some(cols))?;
    // Backward elimination: earlier effects the new one makes negligible or implausible leave.
    for _ in 0..2 {
        let last = refined.sel.len() - 1;
        let drop: Vec<usize> =
            (0..last).filter(|&i| (refined.sel[i].hyp.check)(&refined.sel[i].theta).is_err()).collect();
        if drop.is_empty() {
            break;
        }
        let (sel, cols) = without(&refined.sel, &refined.cols, &drop);
        refined = eng.refine(sel, opts.refine_iterations, Some(cols))?;
    }
    let next = LinState { sel: refined.sel, r: refined.r, cols: refined.cols };
    let cv = eng.cv_state(&next);
    let added = next.sel.last()?;
    let p_old: usize = st.sel.iter().map(|s| s.theta.len()).sum();
    let p_new: usize = next.sel.iter().map(|s| s.theta.len()).sum();
    let mut score = eng.score(&added.hyp.label, p_new.saturating_sub(p_old).max(1), base_cv, &cv, joint.confined, opts);
    score.rejected = acceptance(eng, &next, &cv, &score, opts);
    Some((next, score))
}

/// The selection and its Jacobian columns without the entries `drop`.
fn without(sel: &[Selected], cols: &[Column], drop: &[usize]) -> (Vec<Selected>, Vec<Column>) {
    let (mut s, mut c) = (Vec::new(), Vec::new());
    let mut k = 0;
    for (i, x) in sel.iter().enumerate() {
        let p = x.theta.len();
        if !drop.contains(&i) {
            s.push(x.clone());
            c.extend(cols[k..k + p].iter().cloned());
        }
        k += p;
    }
    (s, c)
}

/// Moves the onset of the rotor fault (last in `sel`) to the row or half-row instant, near the
/// scanned onset, that explains the data best (the scan works on the thinned fit rows).
fn refine_onset(eng: &Engine<'_>, mut sel: Vec<Selected>) -> Vec<Selected> {
    let Some(last) = sel.last() else { return sel };
    let Effect::RotorFault { rotor, onset, .. } = last.effect() else { return sel };
    let t = &eng.samples.t;
    // The scan's resolution is the spacing of the fit rows around the onset: the candidates lie
    // between the fit rows before and after it (never across a stretch of untrusted rows, which
    // would make the number of candidates grow with the length of that stretch).
    let rows = &eng.design.rows;
    let i = rows.partition_point(|&r| t[r] < onset);
    let before = rows[i.saturating_sub(1).min(rows.len() - 1)];
    let after = rows[(i + 1).min(rows.len() - 1)];
    let (a, b) = (before.max(1), (after + 1).min(t.len() - 1).max(before.max(1)));
    let mut candidates = Vec::new();
    for j in a..=b {
        candidates.push(t[j - 1] + 1e-9);
        candidates.push(0.5 * (t[j - 1] + t[j]) + 1e-9);
    }
    let theta = last.theta.clone();
    let t_end = t[t.len() - 1];
    let best = candidates
        .into_iter()
        .filter_map(|o| {
            let mut trial = sel.clone();
            let n = trial.len() - 1;
            trial[n] = Selected { hyp: rotors::rotor_fault(rotor, o, t_end), theta: theta.clone() };
            let r = eng.residual_fit(&effects_of(&trial))?;
            Some((eng.wsse(&r), trial))
        })
        .min_by(|x, y| x.0.total_cmp(&y.0));
    if let Some((_, trial)) = best {
        sel = trial;
    }
    sel
}

/// Why the last hypothesis of a refitted selection must not be kept, if it must not.
fn acceptance(eng: &Engine<'_>, st: &LinState, cv: &Cv, score: &Score, opts: &Options) -> Option<String> {
    if score.gain <= score.threshold {
        return Some(format!("held-out gain {:.1} below the threshold {:.1}", score.gain, score.threshold));
    }
    if score.delta_bic >= 0.0 {
        return Some("the information criterion does not improve".into());
    }
    let time_limited = st.sel.last().is_some_and(|s| s.hyp.windows.is_some());
    if score.folds_improved + opts.folds_allowed_worse < eng.design.folds && !time_limited {
        return Some(format!("improves only {} of {} held-out folds", score.folds_improved, eng.design.folds));
    }
    for s in &st.sel {
        if let Err(e) = (s.hyp.check)(&s.theta) {
            return Some(format!("{}: {e}", s.hyp.label));
        }
        if s.hyp.pinned(&s.theta) {
            return Some(format!("{}: pinned at a bound of the search", s.hyp.label));
        }
    }
    indistinct(eng, st, cv)
}

/// Why the last hypothesis of a selection cannot be told from an artefact of the recording
/// ([`Hypothesis::indistinct`]), with the uncertainties of its parameters from the selection's
/// joint covariance; `None` when it can (or has no such test).
fn indistinct(eng: &Engine<'_>, st: &LinState, cv: &Cv) -> Option<String> {
    let last = st.sel.last()?;
    indistinct_entry(eng, st, st.sel.len() - 1, cv).map(|e| format!("{}: {e}", last.hyp.label))
}

/// [`Hypothesis::indistinct`] of selection entry `i`, with the uncertainties of its parameters.
fn indistinct_entry(eng: &Engine<'_>, st: &LinState, i: usize, cv: &Cv) -> Option<String> {
    let s = &st.sel[i];
    let test = s.hyp.indistinct.as_ref()?;
    let cov = eng.parameter_covariance(st, st.param_range(i), cv)?;
    let sigma: Vec<f64> = (0..s.theta.len()).map(|j| cov[(j, j)].max(0.0).sqrt()).collect();
    test(&s.theta, &sigma)
}

/// Alternatives that explained the data nearly as well as the accepted candidate but add
/// nothing after it.
fn confounds(
    eng: &Engine<'_>,
    next: &LinState,
    s: &Score,
    c: &Candidate,
    scored: &[(Score, Cow<'_, Candidate>, Cv)],
    opts: &Options,
) -> Vec<(EffectKind, EffectKind)> {
    let after = eng.cv_state(next);
    let mut out = Vec::new();
    for (o, oc, _) in scored {
        let same = oc.sel.hyp.kind == c.sel.hyp.kind || next.sel.iter().any(|x| x.hyp.kind == oc.sel.hyp.kind);
        if same || o.gain < opts.confound_ratio * s.gain || o.rejected.is_some() {
            continue;
        }
        let cv = eng.cv_with(next, oc);
        let extra = eng.score(&o.label, oc.sel.theta.len(), &after, &cv, cv.confined, opts);
        if extra.gain < extra.threshold {
            out.push((c.sel.hyp.kind, oc.sel.hyp.kind));
        }
    }
    out
}

/// Time-limited candidates found on the current residual: a rotor fault (a step in one rotor's
/// thrust) and an external force acting within windows.
fn time_limited(
    eng: &Engine<'_>,
    ctx: &Context<'_>,
    st: &LinState,
    cands: &[Candidate],
    opts: &Options,
) -> Vec<Candidate> {
    let mut out = Vec::new();
    let selected = |kind: EffectKind| st.sel.iter().any(|s| s.hyp.kind == kind);
    if let Some(fit) = cands.iter().find(|c| c.sel.hyp.kind == EffectKind::RotorFitness) {
        if !selected(EffectKind::RotorFault) {
            out.extend(fault_candidate(eng, ctx, st, fit));
        }
    }
    // The force acting throughout, whose windowed variant this is.
    if let Some(force) =
        cands.iter().find(|c| c.sel.hyp.kind == EffectKind::ExternalForce && c.sel.hyp.windows.is_none())
    {
        if !selected(EffectKind::ExternalForce) {
            out.extend(windowed_force(eng, ctx, st, force, opts));
        }
    }
    out
}

fn fault_candidate(eng: &Engine<'_>, ctx: &Context<'_>, st: &LinState, fit: &Candidate) -> Option<Candidate> {
    let d = &eng.design;
    let (t0, t1) = (ctx.samples.t[0], ctx.samples.t[ctx.samples.len() - 1]);
    let margin = 0.05 * (t1 - t0);
    let mut best: Option<(f64, usize, usize)> = None;
    for (i, col) in fit.cols.iter().enumerate() {
        let sums = |row: usize| {
            let (mut xr, mut xx) = (0.0, 0.0);
            for c in 0..CH {
                let w2 = d.weight[c] * d.weight[c] / d.tau[c];
                let (x, r) = (col.at(row, c), st.r[row * CH + c]);
                if r.is_finite() {
                    xr += w2 * x * r;
                    xx += w2 * x * x;
                }
            }
            (xr, xx)
        };
        let (total_xr, total_xx) = (0..d.len()).map(sums).fold((0.0, 0.0), |a, b| (a.0 + b.0, a.1 + b.1));
        let (mut sxr, mut sxx) = (0.0, 0.0);
        for row in (0..d.len()).rev() {
            let (xr, xx) = sums(row);
            sxr += xr;
            sxx += xx;
            let t = ctx.samples.t[d.rows[row]];
            let changed = shows_a_change((total_xr - sxr, total_xx - sxx), (sxr, sxx));
            if sxx > 0.0 && t > t0 + margin && t < t1 - margin && sxr < 0.0 && changed {
                let gain = sxr * sxr / sxx;
                if best.is_none_or(|b| gain > b.0) {
                    best = Some((gain, i, row));
                }
            }
        }
    }
    let (_, i, row) = best?;
    let onset = ctx.samples.t[d.rows[row]];
    let g0 = ctx.model.fitness()[i];
    let hyp = rotors::rotor_fault(i + 1, onset, t1);
    let after = |row: usize| ctx.samples.t[d.rows[row]] >= onset;
    let cols = vec![fit.cols[i].map(|row, x| if after(row) { g0 * x } else { 0.0 })];
    Some(Candidate { sel: Selected { theta: hyp.theta0.clone(), hyp }, offset: Vec::new(), cols })
}

/// Whether one rotor's fitness column shows a change at an onset, from the weighted normal
/// equations (Σ x r, Σ x x) of the rows before and after it: a fault needs evidence of a change,
/// not only of a loss. The rows before the onset must resolve the loss found after it (its
/// estimate's standard error at most a third of the loss), must be closer to the nominal model
/// than to that loss, and the change must stand out from both estimates' errors (3σ). A rotor that
/// is weak from the start fails the second test at every onset: that is a fitness, not a fault.
fn shows_a_change(before: (f64, f64), after: (f64, f64)) -> bool {
    if before.1 <= 0.0 || after.1 <= 0.0 {
        return false;
    }
    let (b0, b1) = (before.0 / before.1, after.0 / after.1);
    let (s0, s1) = (before.1.sqrt().recip(), after.1.sqrt().recip());
    s0 <= b1.abs() / 3.0 && b0.abs() < 0.5 * b1.abs() && (b1 - b0).abs() >= 3.0 * s0.hypot(s1)
}

fn windowed_force(
    eng: &Engine<'_>,
    ctx: &Context<'_>,
    st: &LinState,
    force: &Candidate,
    opts: &Options,
) -> Option<Candidate> {
    let d = &eng.design;
    let s = ctx.samples;
    let times: Vec<f64> = d.rows.iter().map(|&k| s.t[k]).collect();
    let world: Vec<[f64; 3]> = d
        .rows
        .iter()
        .enumerate()
        .map(|(row, &k)| {
            let r = nalgebra::Vector3::new(st.r[row * CH], st.r[row * CH + 1], st.r[row * CH + 2]);
            let w = s.q[k].transform_vector(&r);
            [w.x, w.y, w.z]
        })
        .collect();
    let windows = force_windows(&times, &world, eng, ctx)?;
    let windows = refine_windows(eng, &times, &force.cols, &st.r, windows);
    let inside = |t: f64| windows.iter().any(|w| t >= w[0] && t <= w[1]);
    if torque_departs_within(eng, &st.r, &times, &inside, opts.locate_sigmas) {
        return None;
    }
    let hyp = aero::external_force(ctx, Some(windows.clone()));
    let cols = force.cols.iter().map(|c| c.map(|row, x| if inside(times[row]) { x } else { 0.0 })).collect();
    Some(Candidate { sel: Selected { theta: hyp.theta0.clone(), hyp }, offset: Vec::new(), cols })
}

/// Whether the angular-acceleration residual `r` (fit rows) is larger at the rows `inside` a
/// windowed force's windows than at the others, beyond `sigmas` of the χ² spread of their mean
/// square (the rows divided by each channel's correlation time). A force through the centre of
/// mass moves only the accelerometer channels; when the torque channels depart within the same
/// windows, the windows hold a transient of the manoeuvre (a step of the excitation whose
/// prediction the recording's command sampling blurs), not wind or a tether.
fn torque_departs_within(
    eng: &Engine<'_>,
    r: &[f64],
    times: &[f64],
    inside: &dyn Fn(f64) -> bool,
    sigmas: f64,
) -> bool {
    let d = &eng.design;
    let (mut sums, mut counts) = ([0.0f64; 2], [0usize; 2]);
    for (row, &t) in times.iter().enumerate() {
        let at = usize::from(inside(t));
        for c in 3..CH {
            let x = d.weight[c] * r[row * CH + c];
            if x.is_finite() {
                sums[at] += x * x / d.tau[c];
                counts[at] += 1;
            }
        }
    }
    if counts[0] == 0 || counts[1] == 0 {
        return false;
    }
    let tau = (3..CH).map(|c| d.tau[c]).sum::<f64>() / 3.0;
    let (ms_in, ms_out) = (sums[1] / counts[1] as f64, sums[0] / counts[0] as f64);
    ms_in > super::locate::chi2_upper(counts[1] as f64 / tau, sigmas) * ms_out
}

/// Windows where the world-frame residual acceleration, averaged over 0.5 s, stands out.
fn force_windows(times: &[f64], world: &[[f64; 3]], eng: &Engine<'_>, ctx: &Context<'_>) -> Option<Vec<Window>> {
    let segs = ctx.samples.segments_of(&eng.design.rows);
    let avg: Vec<Vec<f64>> = (0..3)
        .map(|c| super::signal::moving_average(times, &world.iter().map(|w| w[c]).collect::<Vec<_>>(), &segs, 0.5))
        .collect();
    let mag: Vec<f64> =
        (0..times.len()).map(|k| (avg[0][k].powi(2) + avg[1][k].powi(2) + avg[2][k].powi(2)).sqrt()).collect();
    // Fit rows per 0.5 s of covered time (logging gaps and the time between blocks of fit rows
    // left out).
    let covered_span: f64 = segs.iter().map(|g| times[g.end - 1] - times[g.start]).sum();
    let per = times.len() as f64 / (covered_span * eng.design.share).max(1e-9) * 0.5;
    let sigma = (0..3).map(|c| 1.0 / eng.design.weight[c]).fold(0.0, f64::max) * (eng.design.tau[0] / per).sqrt();
    let peak = mag.iter().copied().fold(0.0, f64::max);
    let thr = (6.0 * sigma).max(0.3 * peak);
    let windows = super::locate::runs(
        times,
        &mag.iter().map(|&m| m > thr).collect::<Vec<_>>(),
        eng.design.merge_gap(0.5),
        FORCE_WINDOW_MIN_S,
    );
    let covered: f64 = windows.iter().map(|w| w[1] - w[0]).sum();
    let span = ctx.samples.duration();
    (!windows.is_empty() && covered < 0.85 * span).then_some(windows)
}

/// Shortest window of a windowed external force, s: the shortest the search finds (a departure of
/// the residual averaged over 0.5 s) and the shortest the edge refinement may leave. A wind gust
/// or a tether acts for longer; a shorter window would fit single transients of the manoeuvre.
const FORCE_WINDOW_MIN_S: f64 = 0.3;

/// Moves each window edge (within ±0.6 s, the window kept at least [`FORCE_WINDOW_MIN_S`] long)
/// to where a constant force inside the window explains the residual best, using prefix sums of
/// the per-row normal equations.
fn refine_windows(eng: &Engine<'_>, times: &[f64], cols: &[Column], r: &[f64], windows: Vec<Window>) -> Vec<Window> {
    let d = &eng.design;
    let n = times.len();
    let mut pg = vec![[0.0f64; 9]; n + 1];
    let mut pb = vec![[0.0f64; 3]; n + 1];
    for row in 0..n {
        let (mut g, mut b) = (pg[row], pb[row]);
        for c in 0..CH {
            let w2 = d.weight[c] * d.weight[c];
            let (x, y): ([f64; 3], f64) = (core::array::from_fn(|a| cols[a].at(row, c)), r[row * CH + c]);
            for a in 0..3 {
                b[a] += w2 * x[a] * y;
                for e in 0..3 {
                    g[a * 3 + e] += w2 * x[a] * x[e];
                }
            }
        }
        pg[row + 1] = g;
        pb[row + 1] = b;
    }
    let gain = |a: usize, b: usize| -> f64 {
        if b <= a {
            return 0.0;
        }
        let g = nalgebra::Matrix3::from_fn(|i, j| pg[b][i * 3 + j] - pg[a][i * 3 + j]);
        let v = nalgebra::Vector3::from_fn(|i, _| pb[b][i] - pb[a][i]);
        g.try_inverse().map_or(0.0, |gi| v.dot(&(gi * v)))
    };
    let idx = |t: f64| times.partition_point(|&x| x < t);
    windows
        .into_iter()
        .map(|w| {
            let (mut a, mut b) = (idx(w[0]), idx(w[1]).min(n - 1) + 1);
            for _ in 0..2 {
                // Each edge moves within ±0.6 s, keeping the window at least FORCE_WINDOW_MIN_S long.
                let latest_start = idx(times[b - 1] - FORCE_WINDOW_MIN_S).min(b - 1);
                let (lo, hi) = (idx(w[0] - 0.6).min(latest_start), idx(w[0] + 0.6).min(latest_start));
                a = (lo..=hi).max_by(|&x, &y| gain(x, b).total_cmp(&gain(y, b))).unwrap_or(a);
                let earliest_end = (idx(times[a] + FORCE_WINDOW_MIN_S) + 1).min(n);
                let (lo, hi) = (idx(w[1] - 0.6).max(earliest_end), (idx(w[1] + 0.6) + 1).min(n).max(earliest_end));
                b = (lo..=hi).max_by(|&x, &y| gain(a, x).total_cmp(&gain(a, y))).unwrap_or(b);
            }
            [times[a], times[b.saturating_sub(1).max(a)]]
        })
        .collect()
}

/// Applies a solution δ to a linearised state's selection (used for fold-wise corrected models).
pub fn shifted(st: &LinState, delta: &[f64]) -> Vec<Selected> {
    apply_step(&st.sel, delta)
}
