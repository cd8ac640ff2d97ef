//! The fitting engine: predictions of a candidate model at the fit rows, finite-difference
//! Jacobians through the full prediction (so a fitted parameter means exactly what the effect
//! hooks make of it), and a bounded Levenberg–Marquardt refinement shared by every hypothesis.

use super::hypotheses::Hypothesis;
use super::lsq::{solve_bounded, Bounds, Column, Design, FoldStats, CH};
use super::predict::{predict_rows, DecayCache, Runs};
use super::residuals::Measured;
use super::samples::Samples;
use crate::model::VehicleModel;
use crate::physics::effects::Effect;
use std::sync::atomic::{AtomicUsize, Ordering};

/// Everything a fit needs: the prepared recording, the measured channels, the fit design.
pub struct Engine<'a> {
    /// The prepared recording.
    pub samples: &'a Samples<'a>,
    /// The nominal model (its own effect tables, if any, are kept: they are part of the nominal).
    pub nominal: &'a VehicleModel,
    /// Measured channels per row: acc_x..z, then the derivative of the gyro.
    pub measured: &'a Measured<'a>,
    /// Measured channels at the fit rows (flattened `[fit_row * 6 + c]`).
    measured_fit: Vec<f64>,
    /// Fit rows, folds, weights.
    pub design: Design,
    /// The rows a prediction at the fit rows evaluates ([`Runs::windows`]).
    pub runs: Runs,
    /// The lag run's decay factors of the last predictions along those rows.
    decays: DecayCache,
    /// Number of full predictions run (for timing and progress).
    pub predictions: AtomicUsize,
}

/// One selected hypothesis with its parameters.
#[derive(Clone)]
pub struct Selected {
    /// The hypothesis.
    pub hyp: Hypothesis,
    /// Its parameters θ.
    pub theta: Vec<f64>,
}

impl Selected {
    /// The effect these parameters describe.
    pub fn effect(&self) -> Effect {
        (self.hyp.build)(&self.theta)
    }
}

/// The effects of a selection.
pub fn effects_of(sel: &[Selected]) -> Vec<Effect> {
    sel.iter().map(Selected::effect).collect()
}

impl<'a> Engine<'a> {
    /// The engine on the prepared recording `samples` with its `measured` channels and fit
    /// `design`, for models built on `nominal`.
    pub fn new(
        samples: &'a Samples<'a>,
        nominal: &'a VehicleModel,
        measured: &'a Measured<'a>,
        design: Design,
    ) -> Engine<'a> {
        let runs = Runs::windows(samples, &design.rows);
        let mut measured_fit = Vec::with_capacity(design.len() * CH);
        for &k in &design.rows {
            for c in 0..CH {
                measured_fit.push(measured.at(c, k));
            }
        }
        Engine {
            samples,
            nominal,
            measured,
            measured_fit,
            design,
            runs,
            decays: DecayCache::default(),
            predictions: AtomicUsize::new(0),
        }
    }
}

impl Engine<'_> {
    /// The nominal model plus `effects`.
    pub fn model_with(&self, effects: &[Effect]) -> VehicleModel {
        let mut m = self.nominal.clone();
        m.effects.extend(effects.iter().cloned());
        m
    }

    /// Predicted channels at the fit rows (flattened `[fit_row * 6 + c]`), or `None` when the
    /// effects make an invalid model.
    pub fn predict_fit(&self, effects: &[Effect]) -> Option<Vec<f64>> {
        let plant = self.model_with(effects).plant().ok()?;
        self.predictions.fetch_add(1, Ordering::Relaxed);
        Some(predict_rows(&plant, self.samples, &self.runs, &self.decays))
    }

    /// Measured minus predicted at the fit rows.
    pub fn residual_fit(&self, effects: &[Effect]) -> Option<Vec<f64>> {
        let p = self.predict_fit(effects)?;
        Some(self.measured_fit().iter().zip(&p).map(|(m, p)| m - p).collect())
    }

    /// Measured channels at the fit rows.
    pub fn measured_fit(&self) -> &[f64] {
        &self.measured_fit
    }

    /// Whitened sum of squares of a fit-row residual.
    pub fn wsse(&self, r: &[f64]) -> f64 {
        r.iter().enumerate().map(|(i, v)| (v * self.design.weight[i % CH]).powi(2)).filter(|v| v.is_finite()).sum()
    }

    /// Jacobian columns (∂ prediction / ∂ θ_j at the fit rows) of the hypotheses in `sel`
    /// (concatenated parameters), by one-sided finite differences, with `base` the prediction at
    /// the current parameters.
    pub fn jacobian(&self, sel: &[Selected], base: &[f64]) -> Vec<Column> {
        self.jacobian_from(sel, 0, base)
    }

    /// Jacobian columns of the entries of `sel` from `from` on, at prediction `base` (that of the
    /// whole selection): the columns to append when entries join a selection whose own columns
    /// are known.
    pub fn jacobian_from(&self, sel: &[Selected], from: usize, base: &[f64]) -> Vec<Column> {
        (from..sel.len()).flat_map(|h| self.jacobian_of(sel, h, base)).collect()
    }

    /// Jacobian columns of `sel` at prediction `base`, recomputing only the hypotheses that need
    /// re-linearising (nonlinear ones) when `reuse` holds columns from a nearby point.
    pub fn jacobian_update(&self, sel: &[Selected], base: &[f64], reuse: Option<&[Column]>) -> Vec<Column> {
        let Some(old) = reuse else { return self.jacobian(sel, base) };
        let mut cols = Vec::new();
        let mut k = 0;
        for (h, s) in sel.iter().enumerate() {
            let p = s.theta.len();
            if s.hyp.relinearise {
                let one = self.jacobian_of(sel, h, base);
                cols.extend(one);
            } else {
                cols.extend(old[k..k + p].iter().cloned());
            }
            k += p;
        }
        cols
    }

    /// Jacobian columns of hypothesis `h` of the selection.
    fn jacobian_of(&self, sel: &[Selected], h: usize, base: &[f64]) -> Vec<Column> {
        let s = &sel[h];
        let params: Vec<usize> = (0..s.theta.len()).collect();
        par_map(&params, |&j| {
            let mut trial: Vec<Selected> = sel.to_vec();
            let step = signed_step(&s.hyp, &s.theta, j);
            trial[h].theta[j] += step;
            match self.predict_fit(&effects_of(&trial)) {
                Some(p) => Column::from_fn(base.len() / CH, |row, c| (p[row * CH + c] - base[row * CH + c]) / step),
                None => Column::default(),
            }
        })
    }

    /// Bounded Levenberg–Marquardt on the concatenated parameters of `sel` (at most `iters`
    /// Jacobians; `cols`, when given, is the Jacobian at a nearby point and saves the first one).
    /// Returns the refined selection, its fit-row residual and a Jacobian there (linear
    /// hypotheses' columns reused from the last iteration).
    pub fn refine(&self, mut sel: Vec<Selected>, iters: usize, cols: Option<Vec<Column>>) -> Option<Refined> {
        let meas = self.measured_fit();
        let mut pred = self.predict_fit(&effects_of(&sel))?;
        let resid = |p: &[f64]| -> Vec<f64> { meas.iter().zip(p).map(|(m, p)| m - p).collect() };
        let mut r = resid(&pred);
        let mut sse = self.wsse(&r);
        let mut lambda = 1e-4;
        let mut cols = cols.unwrap_or_else(|| self.jacobian(&sel, &pred));
        let mut fresh = true;
        for it in 0..iters {
            if it > 0 {
                cols = self.jacobian_update(&sel, &pred, Some(&cols));
                fresh = true;
            }
            let stats = FoldStats::new(&self.design, &cols.iter().collect::<Vec<_>>(), &r);
            let (g, b) = stats.summed(&|_| true, &[1.0; CH]);
            let bounds = delta_bounds(&sel);
            let mut improved = false;
            for _ in 0..5 {
                let mut damped = g.clone();
                for j in 0..damped.nrows() {
                    damped[(j, j)] *= 1.0 + lambda;
                }
                let step = solve_bounded(&damped, &b, &bounds);
                let trial = apply_step(&sel, &step.delta);
                if let Some(p) = self.predict_fit(&effects_of(&trial)) {
                    let rt = resid(&p);
                    let st = self.wsse(&rt);
                    if st < sse {
                        let gain = (sse - st) / sse.max(1e-300);
                        sel = trial;
                        pred = p;
                        r = rt;
                        sse = st;
                        lambda = (lambda / 4.0).max(1e-7);
                        improved = gain > 1e-4;
                        fresh = false;
                        break;
                    }
                }
                lambda *= 8.0;
            }
            if !improved {
                break;
            }
        }
        if !fresh {
            cols = self.jacobian_update(&sel, &pred, Some(&cols));
        }
        Some(Refined { sel, r, cols })
    }
}

/// Threads beyond the caller's that a parallel section may still start: one on a machine with
/// two or more cores (this machine's two), none on one. A section inside another one (the
/// prediction inside a screen) runs on its caller's thread when the helper is taken, so the
/// cores are never oversubscribed; the results never depend on where the work ran.
fn spare_threads() -> &'static AtomicUsize {
    static SPARE: std::sync::OnceLock<AtomicUsize> = std::sync::OnceLock::new();
    SPARE.get_or_init(|| AtomicUsize::new(std::thread::available_parallelism().map_or(1, |n| n.get()).min(2) - 1))
}

/// A helper thread taken from [`spare_threads`], given back when dropped.
struct Helper;

impl Helper {
    fn take() -> Option<Helper> {
        spare_threads().fetch_update(Ordering::AcqRel, Ordering::Acquire, |n| n.checked_sub(1)).ok().map(|_| Helper)
    }
}

impl Drop for Helper {
    fn drop(&mut self) {
        spare_threads().fetch_add(1, Ordering::AcqRel);
    }
}

/// A thread's own core lent to [`spare_threads`] while it only waits for a helper to finish (the
/// helper's sections may then run on it); taken back when dropped, after the helper has joined.
struct Lent;

impl Lent {
    fn lend() -> Lent {
        spare_threads().fetch_add(1, Ordering::AcqRel);
        Lent
    }
}

impl Drop for Lent {
    fn drop(&mut self) {
        spare_threads().fetch_sub(1, Ordering::AcqRel);
    }
}

/// `f` over `items`, on a helper thread as well when one is free ([`spare_threads`]; the items are
/// independent predictions or fits), results in the order of `items`. The thread that runs out of
/// items first frees its core for the sections inside the other's last item.
pub fn par_map<T: Sync, R: Send>(items: &[T], f: impl Fn(&T) -> R + Sync) -> Vec<R> {
    let helper = if items.len() < 2 { None } else { Helper::take() };
    let Some(helper) = helper else {
        return items.iter().map(f).collect();
    };
    let next = AtomicUsize::new(0);
    let work = || {
        let mut out = Vec::new();
        loop {
            let i = next.fetch_add(1, Ordering::Relaxed);
            let Some(x) = items.get(i) else { break };
            out.push((i, f(x)));
        }
        out
    };
    let mut all = std::thread::scope(|scope| {
        let other = scope.spawn(|| {
            let out = work();
            drop(helper);
            out
        });
        let mut all = work();
        let _lent = Lent::lend();
        all.extend(other.join().unwrap_or_else(|e| std::panic::resume_unwind(e)));
        all
    });
    all.sort_by_key(|(i, _)| *i);
    all.into_iter().map(|(_, r)| r).collect()
}

/// `f` over the rows `0..n`: on two halves at once when a helper thread is free
/// ([`spare_threads`]), else on all of them; results in row order.
pub fn par_ranges<R: Send>(n: usize, f: impl Fn(std::ops::Range<usize>) -> R + Sync) -> Vec<R> {
    let helper = if n < 2 { None } else { Helper::take() };
    let Some(_helper) = helper else {
        return vec![f(0..n)];
    };
    let half = n / 2;
    std::thread::scope(|scope| {
        let second = scope.spawn(|| f(half..n));
        let first = f(0..half);
        vec![first, second.join().unwrap_or_else(|e| std::panic::resume_unwind(e))]
    })
}

/// The result of a refinement.
pub struct Refined {
    /// Refined selection.
    pub sel: Vec<Selected>,
    /// Fit-row residual.
    pub r: Vec<f64>,
    /// Jacobian columns at (or next to) the refined parameters.
    pub cols: Vec<Column>,
}

/// A finite-difference step for θ_j that stays within the hypothesis's bounds.
fn signed_step(h: &Hypothesis, theta: &[f64], j: usize) -> f64 {
    let s = h.step[j];
    if theta[j] + s <= h.bounds.hi[j] {
        s
    } else {
        -s
    }
}

/// Bounds on the step δ that keep every parameter of `sel` within its hypothesis's bounds.
pub fn delta_bounds(sel: &[Selected]) -> Bounds {
    let mut b = Bounds { lo: Vec::new(), hi: Vec::new() };
    for s in sel {
        for j in 0..s.theta.len() {
            b.lo.push(s.hyp.bounds.lo[j] - s.theta[j]);
            b.hi.push(s.hyp.bounds.hi[j] - s.theta[j]);
        }
    }
    b
}

/// The selection with its concatenated parameters moved by `delta`.
pub fn apply_step(sel: &[Selected], delta: &[f64]) -> Vec<Selected> {
    let mut out = sel.to_vec();
    let mut k = 0;
    for s in &mut out {
        for th in &mut s.theta {
            *th += delta[k];
            k += 1;
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nested_parallel_sections_give_their_results_in_order() {
        // Items of uneven cost, each with a section inside it, so that one thread runs out of
        // items while the other's sections may take the freed core.
        let busy = |k: u64| (0..k * 20_000).fold(k, |a, i| a.wrapping_mul(6364136223846793005).wrapping_add(i));
        let items: Vec<u64> = vec![9, 1, 1, 1, 7, 1, 3, 1];
        let out = par_map(&items, |&k| par_ranges(4, |r| r.map(|j| busy(k + j as u64)).collect::<Vec<u64>>()));
        for (o, &k) in out.iter().zip(&items) {
            let flat: Vec<u64> = o.iter().flatten().copied().collect();
            assert_eq!(flat, (0..4).map(|j| busy(k + j)).collect::<Vec<u64>>(), "item {k}");
        }
    }
}
