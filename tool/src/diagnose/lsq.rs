//! The shared least-squares machinery: weighted, fold-blocked normal equations over the six
//! residual channels, bounded solves, held-out (cross-validated) errors, covariances and the
//! information criterion. Every hypothesis and every combination is scored with these functions.
//!
//! Vectors over "fit rows" are flattened `[row * 6 + channel]`; each channel is weighted by
//! 1/σ_c (its noise floor), so sums of squares are in units of the noise variance ("whitened").

use nalgebra::{DMatrix, DVector};

/// Number of residual channels.
pub const CH: usize = 6;

/// Which rows the fits use and how each channel is weighted.
#[derive(Clone, Debug)]
pub struct Design {
    /// Recording row of each fit row.
    pub rows: Vec<usize>,
    /// Fold (0..folds) of each fit row: contiguous blocks of time.
    pub fold: Vec<usize>,
    /// Number of folds.
    pub folds: usize,
    /// 1/σ_c per channel.
    pub weight: [f64; CH],
    /// Correlation time of each channel's noise, in fit rows (≥ 1).
    pub tau: [f64; CH],
    /// The share of the covered time in which the fit rows lie (1 when they span the whole
    /// recording; blocks of fit rows on a long one, `residuals::design`).
    pub share: f64,
    /// The length of a block of fit rows, s (when `share` < 1).
    pub block: f64,
}

impl Design {
    /// Number of fit rows.
    pub fn len(&self) -> usize {
        self.rows.len()
    }

    /// `true` without fit rows.
    pub fn is_empty(&self) -> bool {
        self.rows.is_empty()
    }

    /// The gap between flagged fit rows that corresponds to a gap of `gap` s on every row: with
    /// blocks of fit rows, one block with nothing flagged between two with something is within
    /// the design's resolution, so `gap` plus the block and the covered time on each side of it.
    pub fn merge_gap(&self, gap: f64) -> f64 {
        if self.share < 1.0 {
            gap + self.block + 2.0 * self.block_gap()
        } else {
            gap
        }
    }

    /// The covered time between two blocks of fit rows, s (0 without blocks): each block of
    /// `block` s stands for `block / share` s of the recording.
    pub fn block_gap(&self) -> f64 {
        if self.share < 1.0 {
            self.block / self.share - self.block
        } else {
            0.0
        }
    }

    /// Effective number of independent whitened observations, Σ_c n / τ_c.
    pub fn effective_samples(&self) -> f64 {
        self.tau.iter().map(|t| self.len() as f64 / t).sum()
    }
}

/// A column over the fit rows (a Jacobian column, a regressor), standing for the flattened
/// vector `[row * CH + channel]`: kept per channel, and only in the channels where it is not zero
/// throughout (an effect acts in some channels only, a discovered term in one). The values of a
/// channel kept are those of the vector, to the bit.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Column {
    channels: [Option<Vec<f64>>; CH],
}

impl Column {
    /// The column whose value at fit row `row` in channel `c` is `x(row, c)`, over `rows` rows.
    pub fn from_fn(rows: usize, x: impl Fn(usize, usize) -> f64) -> Column {
        Column { channels: core::array::from_fn(|c| kept((0..rows).map(|row| x(row, c)).collect())) }
    }

    /// The column with each value x at fit row `row` of a channel kept replaced by `f(row, x)`;
    /// `f(row, 0)` must be 0 (the channels not kept stay so).
    pub fn map(&self, f: impl Fn(usize, f64) -> f64) -> Column {
        let channels = core::array::from_fn(|c| {
            kept(self.channels[c].as_ref()?.iter().enumerate().map(|(row, &x)| f(row, x)).collect())
        });
        Column { channels }
    }

    /// The column of a flattened vector `[row * CH + channel]`.
    pub fn from_flat(x: &[f64]) -> Column {
        Column::from_fn(x.len() / CH, |row, c| x[row * CH + c])
    }

    /// The value at fit row `row` in channel `c` (0 in a channel not kept).
    #[inline]
    pub fn at(&self, row: usize, c: usize) -> f64 {
        self.channels[c].as_ref().map_or(0.0, |v| v[row])
    }

    /// Channel `c`'s values per fit row, `None` when it is zero throughout.
    pub fn channel(&self, c: usize) -> Option<&[f64]> {
        self.channels[c].as_deref()
    }
}

/// A channel's values, kept when not zero throughout.
fn kept(values: Vec<f64>) -> Option<Vec<f64>> {
    values.iter().any(|&x| x != 0.0).then_some(values)
}

/// Normal equations per fold and channel for a set of columns X and a target r:
/// G = Xᵀ W X, b = Xᵀ W r, rr = rᵀ W r.
#[derive(Clone, Debug)]
pub struct FoldStats {
    /// Number of columns.
    pub p: usize,
    g: Vec<[DMatrix<f64>; CH]>,
    b: Vec<[DVector<f64>; CH]>,
    rr: Vec<[f64; CH]>,
    n: Vec<[usize; CH]>,
}

/// A fitted linear model: the solution, whether each parameter is held at a bound.
#[derive(Clone, Debug, PartialEq)]
pub struct Solve {
    /// δ, the fitted column coefficients.
    pub delta: Vec<f64>,
    /// `true` where δ_j sits on its bound.
    pub at_bound: Vec<bool>,
}

/// Bounds on δ, per column.
#[derive(Clone, Debug, PartialEq)]
pub struct Bounds {
    /// Lower bounds.
    pub lo: Vec<f64>,
    /// Upper bounds.
    pub hi: Vec<f64>,
}

impl Bounds {
    /// No bounds on `p` columns.
    pub fn free(p: usize) -> Bounds {
        Bounds { lo: vec![f64::NEG_INFINITY; p], hi: vec![f64::INFINITY; p] }
    }

    /// Concatenation.
    pub fn join(&self, other: &Bounds) -> Bounds {
        Bounds { lo: [&self.lo[..], &other.lo[..]].concat(), hi: [&self.hi[..], &other.hi[..]].concat() }
    }
}

impl FoldStats {
    /// Accumulates the statistics of columns `cols` and target `r` (flattened over fit rows;
    /// entries where `r` is not finite are left out; a zero in column a adds nothing to row a).
    ///
    /// Channel by channel, over the columns kept in the channel ([`Column`]): the others are zero
    /// throughout it and add nothing to its sums.
    pub fn new(d: &Design, cols: &[&Column], r: &[f64]) -> FoldStats {
        let mut stats = FoldStats::zeros(d.folds, cols.len());
        // A channel without a finite target (a one-channel fit) adds nothing.
        for c in (0..CH).filter(|&c| r.iter().skip(c).step_by(CH).any(|y| y.is_finite())) {
            let (index, active): (Vec<usize>, Vec<&[f64]>) =
                cols.iter().enumerate().filter_map(|(j, col)| Some((j, col.channel(c)?))).unzip();
            stats.accumulate(d, c, &index, |row| r[row * CH + c], |row, a| active[a][row]);
        }
        stats
    }

    /// [`FoldStats::new`] for a fit in channel `c` alone, with the columns and the target given
    /// per fit row (`cols[j][row]`, `r[row]`): the same sums, without the other channels' zeros.
    pub fn in_channel(d: &Design, cols: &[&[f64]], r: &[f64], c: usize) -> FoldStats {
        let mut stats = FoldStats::zeros(d.folds, cols.len());
        let index: Vec<usize> = (0..cols.len()).filter(|&j| cols[j].iter().any(|&v| v != 0.0)).collect();
        let active: Vec<&[f64]> = index.iter().map(|&j| cols[j]).collect();
        stats.accumulate(d, c, &index, |row| r[row], |row, a| active[a][row]);
        stats
    }

    fn zeros(folds: usize, p: usize) -> FoldStats {
        FoldStats {
            p,
            g: (0..folds).map(|_| core::array::from_fn(|_| DMatrix::zeros(p, p))).collect(),
            b: (0..folds).map(|_| core::array::from_fn(|_| DVector::zeros(p))).collect(),
            rr: vec![[0.0; CH]; folds],
            n: vec![[0; CH]; folds],
        }
    }

    /// Adds channel `c`'s sums over the fit rows in row order: target `y(row)`, and the columns
    /// `index` (those not zero throughout the channel) through `x(row, a)` for the a-th of them.
    fn accumulate(
        &mut self,
        d: &Design,
        c: usize,
        index: &[usize],
        y: impl Fn(usize) -> f64,
        x_of: impl Fn(usize, usize) -> f64,
    ) {
        let q = index.len();
        // Per fold: the upper triangle of G (row-major q × q), then b.
        let mut sums = vec![0.0; d.folds * (q * q + q)];
        let mut x = vec![0.0; q];
        let w2 = d.weight[c] * d.weight[c];
        for (row, &f) in d.fold.iter().enumerate() {
            let y = y(row);
            if !y.is_finite() {
                continue;
            }
            self.rr[f][c] += w2 * y * y;
            self.n[f][c] += 1;
            for (a, x) in x.iter_mut().enumerate() {
                *x = x_of(row, a);
            }
            let (gs, bs) = sums[f * (q * q + q)..][..q * q + q].split_at_mut(q * q);
            for a in (0..q).filter(|&a| x[a] != 0.0) {
                let wx = w2 * x[a];
                bs[a] += wx * y;
                for (g, xb) in gs[a * q + a..(a + 1) * q].iter_mut().zip(&x[a..]) {
                    *g += wx * xb;
                }
            }
        }
        for f in 0..d.folds {
            let (gs, bs) = sums[f * (q * q + q)..][..q * q + q].split_at(q * q);
            for (a, &ja) in index.iter().enumerate() {
                self.b[f][c][ja] = bs[a];
                for (bb, &jb) in index.iter().enumerate().skip(a) {
                    self.g[f][c][(ja, jb)] = gs[a * q + bb];
                    self.g[f][c][(jb, ja)] = gs[a * q + bb];
                }
            }
        }
    }

    /// G and b summed over the folds where `use_fold` is true and all channels, each channel's
    /// contribution divided by `scale[c]` (1 for plain sums, τ_c for effective-sample weighting).
    pub fn summed(&self, use_fold: &dyn Fn(usize) -> bool, scale: &[f64; CH]) -> (DMatrix<f64>, DVector<f64>) {
        let mut g = DMatrix::zeros(self.p, self.p);
        let mut b = DVector::zeros(self.p);
        for f in (0..self.g.len()).filter(|&f| use_fold(f)) {
            for (c, sc) in scale.iter().enumerate() {
                g += &self.g[f][c] / *sc;
                b += &self.b[f][c] / *sc;
            }
        }
        (g, b)
    }

    /// Least-squares solution on the folds where `use_fold` holds, within `bounds`.
    pub fn fit(&self, use_fold: &dyn Fn(usize) -> bool, bounds: &Bounds) -> Solve {
        let (g, b) = self.summed(use_fold, &[1.0; CH]);
        solve_bounded(&g, &b, bounds)
    }

    /// Whitened sum of squares per channel on fold `f` of r − X δ.
    pub fn sse(&self, f: usize, delta: &[f64]) -> [f64; CH] {
        let d = DVector::from_column_slice(delta);
        core::array::from_fn(|c| {
            let v = self.rr[f][c] - 2.0 * d.dot(&self.b[f][c]) + (d.transpose() * &self.g[f][c] * &d)[0];
            v.max(0.0)
        })
    }

    /// Number of finite residual values per channel on fold `f`.
    pub fn count(&self, f: usize) -> [usize; CH] {
        self.n[f]
    }

    /// Blocked cross-validation: for every fold, fit on the others and sum the held-out whitened
    /// squares per channel. Returns per-fold, per-channel SSE and the per-fold solutions.
    pub fn cross_validate(&self, bounds: &Bounds) -> (Vec<[f64; CH]>, Vec<Solve>) {
        let folds = self.g.len();
        let mut sse = Vec::with_capacity(folds);
        let mut sols = Vec::with_capacity(folds);
        for f in 0..folds {
            let s = self.fit(&|k| k != f, bounds);
            sse.push(self.sse(f, &s.delta));
            sols.push(s);
        }
        (sse, sols)
    }

    /// In-sample whitened SSE per channel of r − X δ over all folds.
    pub fn sse_all(&self, delta: &[f64]) -> [f64; CH] {
        let mut out = [0.0; CH];
        for f in 0..self.g.len() {
            let s = self.sse(f, delta);
            for c in 0..CH {
                out[c] += s[c];
            }
        }
        out
    }

    /// Parameter covariance of the all-fold solution: (Σ_c G_c / τ_c)⁻¹ scaled by the residual
    /// variance ratio max(1, SSE / dof) (the noise floors may be optimistic). `None` when the
    /// information matrix has no usable inverse (see [`pseudo_inverse`]): the parameters are then
    /// unknown, not certain.
    pub fn covariance(&self, d: &Design, delta: &[f64]) -> Option<DMatrix<f64>> {
        let (info, _) = self.summed(&|_| true, &d.tau);
        let sse: f64 = self.sse_all(delta).iter().sum();
        let n: usize = (0..self.g.len()).map(|f| self.n[f].iter().sum::<usize>()).sum();
        let ratio = (sse / (n.saturating_sub(self.p).max(1)) as f64).max(1.0);
        let cov = pseudo_inverse(&info)? * ratio;
        cov.iter().all(|x| x.is_finite()).then_some(cov)
    }
}

/// Solves G δ = b in the least-squares sense (scaled pseudo-inverse), with an active set for the
/// bounds: a violated bound is fixed and the rest re-solved, until none is violated.
pub fn solve_bounded(g: &DMatrix<f64>, b: &DVector<f64>, bounds: &Bounds) -> Solve {
    let p = b.len();
    let mut fixed: Vec<Option<f64>> = vec![None; p];
    for _ in 0..=p {
        let free: Vec<usize> = (0..p).filter(|&j| fixed[j].is_none()).collect();
        let mut rhs = DVector::from_iterator(free.len(), free.iter().map(|&j| b[j]));
        for (a, &j) in free.iter().enumerate() {
            for (k, v) in fixed.iter().enumerate() {
                if let Some(v) = v {
                    rhs[a] -= g[(j, k)] * v;
                }
            }
        }
        let sub = DMatrix::from_fn(free.len(), free.len(), |a, c| g[(free[a], free[c])]);
        // No usable inverse: the data says nothing about the free parameters, none moves.
        let x = pseudo_inverse(&sub).map_or_else(|| DVector::zeros(free.len()), |inv| inv * rhs);
        let mut delta: Vec<f64> = fixed.iter().map(|v| v.unwrap_or(0.0)).collect();
        for (a, &j) in free.iter().enumerate() {
            delta[j] = x[a];
        }
        let worst = free
            .iter()
            .map(|&j| (j, (bounds.lo[j] - delta[j]).max(delta[j] - bounds.hi[j])))
            .filter(|&(_, v)| v > 0.0)
            .max_by(|a, b| a.1.total_cmp(&b.1));
        match worst {
            Some((j, _)) => fixed[j] = Some(delta[j].clamp(bounds.lo[j], bounds.hi[j])),
            None => {
                let at_bound = fixed.iter().map(Option::is_some).collect();
                return Solve { delta, at_bound };
            }
        }
    }
    let delta: Vec<f64> = (0..p).map(|j| fixed[j].unwrap_or(0.0)).collect();
    Solve { delta, at_bound: fixed.iter().map(Option::is_some).collect() }
}

/// The most sweeps the SVD of [`pseudo_inverse`] may take (a well-posed matrix of the sizes here
/// converges in a few dozen).
pub const MAX_SVD_ITERATIONS: usize = 10_000;

/// Pseudo-inverse of a symmetric positive semi-definite matrix, Jacobi-scaled, dropping
/// directions below 1e-10 of the largest singular value.
///
/// Bounded: the SVD stops after [`MAX_SVD_ITERATIONS`]. A matrix holding a non-finite entry (which
/// the readers' range checks keep out), one whose SVD does not converge, or one whose inverse
/// overflows has no usable inverse: `None`, never NaN (a caller must not read that as "certain").
pub fn pseudo_inverse(g: &DMatrix<f64>) -> Option<DMatrix<f64>> {
    let p = g.nrows();
    if p == 0 {
        return Some(DMatrix::zeros(0, 0));
    }
    let s: Vec<f64> = (0..p).map(|j| if g[(j, j)] > 0.0 { 1.0 / g[(j, j)].sqrt() } else { 0.0 }).collect();
    let scaled = DMatrix::from_fn(p, p, |i, j| g[(i, j)] * s[i] * s[j]);
    if scaled.iter().any(|x| !x.is_finite()) {
        return None;
    }
    let svd = scaled.try_svd(true, true, f64::EPSILON, MAX_SVD_ITERATIONS)?;
    let tol = svd.singular_values.max() * 1e-10;
    let inv = svd.pseudo_inverse(tol.max(1e-300)).ok()?;
    let out = DMatrix::from_fn(p, p, |i, j| inv[(i, j)] * s[i] * s[j]);
    out.iter().all(|x| x.is_finite()).then_some(out)
}

/// The Bayesian information criterion in effective samples: n_eff ln(SSE_eff / n_eff) + k ln n_eff.
pub fn bic(sse_eff: f64, n_eff: f64, k: usize) -> f64 {
    n_eff * (sse_eff.max(1e-300) / n_eff).ln() + k as f64 * n_eff.ln()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bounded_solve_clamps_and_refits() {
        // y = 2 x1 - 1 x2 with x2 bounded below by 0.
        let g = DMatrix::from_row_slice(2, 2, &[1.0, 0.5, 0.5, 1.0]);
        let truth = DVector::from_column_slice(&[2.0, -1.0]);
        let b = &g * &truth;
        let free = solve_bounded(&g, &b, &Bounds::free(2));
        assert!((free.delta[0] - 2.0).abs() < 1e-9 && (free.delta[1] + 1.0).abs() < 1e-9);
        let bounded = solve_bounded(&g, &b, &Bounds { lo: vec![f64::NEG_INFINITY, 0.0], hi: vec![f64::INFINITY; 2] });
        assert_eq!(bounded.delta[1], 0.0);
        assert!(bounded.at_bound[1] && !bounded.at_bound[0]);
        assert!((bounded.delta[0] - 1.5).abs() < 1e-9);
    }

    #[test]
    fn pseudo_inverse_of_non_finite_matrices_is_none_at_once() {
        for bad in [f64::INFINITY, f64::NAN, 1e300] {
            let g = DMatrix::from_row_slice(2, 2, &[bad, 1.0, 1.0, bad * bad]);
            assert!(pseudo_inverse(&g).is_none(), "{bad}");
        }
        // A well-posed matrix still inverts: diag(4, 0.25) -> diag(0.25, 4).
        let inv = pseudo_inverse(&DMatrix::from_row_slice(2, 2, &[4.0, 0.0, 0.0, 0.25])).unwrap();
        assert!((inv[(0, 0)] - 0.25).abs() < 1e-12 && (inv[(1, 1)] - 4.0).abs() < 1e-12);
    }

    #[test]
    fn fold_statistics_are_the_weighted_normal_equations_of_each_fold() {
        // 60 fit rows in 3 folds; column 0 acts in every channel, column 1 only in acc_y, column 2
        // in dw_z and is zero on some rows; the target is missing in a few entries and in all of dw_x.
        let n = 60;
        let d = Design {
            rows: (0..n).collect(),
            fold: (0..n).map(|i| i * 3 / n).collect(),
            folds: 3,
            weight: [1.0, 2.0, 0.5, 1.5, 3.0, 0.25],
            tau: [1.0; CH],
            share: 1.0,
            block: 0.0,
        };
        let wave = |i: usize, k: f64| ((i as f64) * k).sin();
        let mut cols = vec![vec![0.0; n * CH]; 3];
        let mut r = vec![0.0; n * CH];
        for i in 0..n {
            for c in 0..CH {
                cols[0][i * CH + c] = wave(i, 0.3 + c as f64);
                r[i * CH + c] = if c == 3 || (i * 7 + c) % 11 == 0 { f64::NAN } else { wave(i, 1.7 + 0.2 * c as f64) };
            }
            cols[1][i * CH + 1] = wave(i, 0.9);
            cols[2][i * CH + 5] = if i % 4 == 0 { 0.0 } else { wave(i, 2.3) };
        }
        let kept: Vec<Column> = cols.iter().map(|c| Column::from_flat(c)).collect();
        for (col, flat) in kept.iter().zip(&cols) {
            assert_eq!(&(0..n * CH).map(|k| col.at(k / CH, k % CH)).collect::<Vec<f64>>(), flat);
        }
        assert!(kept[1].channel(0).is_none() && kept[1].channel(1).is_some(), "only the channels it acts in");
        let refs: Vec<&Column> = kept.iter().collect();
        let stats = FoldStats::new(&d, &refs, &r);
        for f in 0..3 {
            let (g, b) = stats.summed(&|k| k == f, &[1.0; CH]);
            let (mut g0, mut b0) = (DMatrix::<f64>::zeros(3, 3), DVector::<f64>::zeros(3));
            for i in (0..n).filter(|&i| d.fold[i] == f) {
                for c in (0..CH).filter(|&c| r[i * CH + c].is_finite()) {
                    let w2 = d.weight[c] * d.weight[c];
                    let x = DVector::from_fn(3, |j, _| cols[j][i * CH + c]);
                    g0 += &x * x.transpose() * w2;
                    b0 += &x * (w2 * r[i * CH + c]);
                }
            }
            assert!((&g - &g0).abs().max() < 1e-12 && (&b - &b0).abs().max() < 1e-12, "fold {f}");
            assert_eq!(g[(1, 2)], 0.0, "columns in different channels do not meet");
        }
        // One channel alone, from values per fit row: the same statistics as its six-channel
        // columns and target with the other channels left out, to the bit.
        for c in [1, 5] {
            let per_row = |v: &[f64]| (0..n).map(|i| v[i * CH + c]).collect::<Vec<f64>>();
            let compact: Vec<Vec<f64>> = cols.iter().map(|v| per_row(v)).collect();
            let crefs: Vec<&[f64]> = compact.iter().map(Vec::as_slice).collect();
            let one = FoldStats::in_channel(&d, &crefs, &per_row(&r), c);
            let only_c: Vec<f64> = (0..n * CH).map(|k| if k % CH == c { r[k] } else { f64::NAN }).collect();
            let all = FoldStats::new(&d, &refs, &only_c);
            let bounds = Bounds::free(3);
            assert_eq!(one.cross_validate(&bounds).0, all.cross_validate(&bounds).0, "channel {c}");
            assert_eq!((one.g, one.b, one.rr, one.n), (all.g, all.b, all.rr, all.n), "channel {c}");
        }
    }

    #[test]
    fn bounded_solve_of_unusable_matrix_moves_nothing() {
        let g = DMatrix::from_row_slice(2, 2, &[f64::NAN, 0.0, 0.0, 1.0]);
        let s = solve_bounded(&g, &DVector::from_column_slice(&[1.0, 1.0]), &Bounds::free(2));
        assert_eq!(s.delta, vec![0.0, 0.0]);
    }
}
