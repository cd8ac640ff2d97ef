//! Signal processing on irregularly sampled recordings: segments between logging gaps, the
//! zero-phase local-polynomial derivative, centred moving averages, robust statistics.
//!
//! Nothing here works across a gap: every window stays inside one [`Segment`].

/// A run of rows `[start, end)` with no logging gap inside.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Segment {
    /// First row.
    pub start: usize,
    /// One past the last row.
    pub end: usize,
}

impl Segment {
    /// Number of rows.
    pub fn len(&self) -> usize {
        self.end - self.start
    }

    /// `true` when the segment has no rows.
    pub fn is_empty(&self) -> bool {
        self.end == self.start
    }
}

/// The index of the segment of `segments` (in row order, covering the rows) that holds row `k`.
pub fn segment_of(segments: &[Segment], k: usize) -> usize {
    segments.partition_point(|g| g.end <= k)
}

/// Median of the sample intervals, s (0 for fewer than two rows).
pub fn median_interval(t: &[f64]) -> f64 {
    let mut dt: Vec<f64> = t.windows(2).map(|w| w[1] - w[0]).collect();
    median(&mut dt)
}

/// Splits the rows at logging gaps: an interval longer than `gap_factor` × the median interval
/// starts a new segment.
pub fn segments(t: &[f64], gap_factor: f64) -> Vec<Segment> {
    if t.is_empty() {
        return Vec::new();
    }
    let limit = gap_factor * median_interval(t);
    let mut out = Vec::new();
    let mut start = 0;
    for k in 1..t.len() {
        if t[k] - t[k - 1] > limit {
            out.push(Segment { start, end: k });
            start = k;
        }
    }
    out.push(Segment { start, end: t.len() });
    out
}

/// The segments of a subset of rows: runs of `rows` (increasing row numbers) that lie in one of
/// `segments`, as index ranges into `rows`.
pub fn subset_segments(segments: &[Segment], rows: &[usize]) -> Vec<Segment> {
    let seg_of = |k: usize| segment_of(segments, k);
    let mut out = Vec::new();
    let mut start = 0;
    for i in 1..rows.len() {
        if seg_of(rows[i]) != seg_of(rows[i - 1]) {
            out.push(Segment { start, end: i });
            start = i;
        }
    }
    if !rows.is_empty() {
        out.push(Segment { start, end: rows.len() });
    }
    out
}

/// The zero-phase derivative of a local quadratic fitted by least squares to the samples within
/// a half-window on each side of a row (Savitzky–Golay on irregular samples), never across a
/// segment boundary: `y[k] = Σ_j w_k[j] x[a_k + j]` over the row's window `[a_k, b_k)`. Rows whose
/// weights could not be formed give NaN. Output unit: input unit per second.
///
/// The weights of a row are computed where the row is filtered and not kept (a window of them per
/// row would be 15 f64 at 250 Hz); [`RowFilter::at_rows`] keeps those of rows filtered again and
/// again (the fit rows).
#[derive(Clone, Debug)]
pub struct RowFilter {
    /// Sample times, s.
    t: Vec<f64>,
    /// The segment of each row is looked up here.
    segs: Vec<Segment>,
    /// Half-width of the window, s.
    half_window: f64,
    /// At least this many samples on each side.
    min_side: usize,
}

impl RowFilter {
    /// The derivative over the samples within `half_window` s on each side, never across a
    /// segment boundary. At least `min_side` samples on each side are used (more on the other
    /// side near a segment edge, which keeps the estimate unbiased for quadratic signals).
    pub fn derivative(t: &[f64], segs: &[Segment], half_window: f64, min_side: usize) -> RowFilter {
        RowFilter { t: t.to_vec(), segs: segs.to_vec(), half_window, min_side }
    }

    /// Applies the filter to `x` (one value per row).
    pub fn apply(&self, x: &[f64]) -> Vec<f64> {
        let [y] = self.apply_all([x]);
        y
    }

    /// Applies the filter to each of the signals `xs` (one value per row each), computing each
    /// row's weights once for all of them; on two halves of the rows at once when a core is free.
    pub fn apply_all<const N: usize>(&self, xs: [&[f64]; N]) -> [Vec<f64>; N] {
        let parts = super::engine::par_ranges(self.t.len(), |rows| {
            let mut out: [Vec<f64>; N] = core::array::from_fn(|_| Vec::with_capacity(rows.len()));
            let mut w = Vec::new();
            for k in rows {
                let a = self.weights_into(k, &mut w).start;
                for (o, x) in out.iter_mut().zip(&xs) {
                    o.push(dot(&w, &x[a..a + w.len()]));
                }
            }
            out
        });
        let mut all: [Vec<f64>; N] = core::array::from_fn(|_| Vec::with_capacity(self.t.len()));
        for part in parts {
            for (a, p) in all.iter_mut().zip(part) {
                a.extend(p);
            }
        }
        all
    }

    /// The filtered value at row `k`.
    pub fn apply_at(&self, x: &[f64], k: usize) -> f64 {
        let mut w = Vec::new();
        let a = self.weights_into(k, &mut w).start;
        dot(&w, &x[a..a + w.len()])
    }

    /// The rows `[a, b)` the filtered value at row `k` reads.
    pub fn window(&self, k: usize) -> std::ops::Range<usize> {
        let seg = &self.segs[segment_of(&self.segs, k)];
        let (a, b) = window(&self.t, seg, k, self.half_window, self.min_side);
        a..b
    }

    /// Row `k`'s weights, written to `w` (NaN when they cannot be formed), and its window.
    pub fn weights_into(&self, k: usize, w: &mut Vec<f64>) -> std::ops::Range<usize> {
        let r = self.window(k);
        w.clear();
        if !quadratic_slope_weights(&self.t[r.clone()], self.t[k], w) {
            w.clear();
            w.resize(r.len(), f64::NAN);
        }
        r
    }

    /// The weights of `rows`, kept, to filter signals at those rows again and again.
    pub fn at_rows(&self, rows: &[usize]) -> RowWeights {
        let mut f = RowWeights { first: Vec::with_capacity(rows.len()), offset: vec![0], weights: Vec::new() };
        let mut w = Vec::new();
        for &k in rows {
            f.first.push(self.weights_into(k, &mut w).start);
            f.weights.extend_from_slice(&w);
            f.offset.push(f.weights.len());
        }
        f.weights.shrink_to_fit();
        f
    }

    /// Σ w² at row `k`: the factor by which white noise variance is multiplied.
    pub fn noise_gain(&self, k: usize) -> f64 {
        let mut w = Vec::new();
        self.weights_into(k, &mut w);
        w.iter().map(|w| w * w).sum()
    }
}

/// Σ w_j x_j, in order.
#[inline]
fn dot(w: &[f64], x: &[f64]) -> f64 {
    w.iter().zip(x).map(|(w, x)| w * x).sum()
}

/// The weights of a [`RowFilter`] at some rows, kept: `y_i = Σ_j w_i[j] x[first_i + j]` for the
/// i-th of those rows.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct RowWeights {
    first: Vec<usize>,
    offset: Vec<usize>,
    weights: Vec<f64>,
}

impl RowWeights {
    /// The filtered value at the i-th row of a signal known on the rows `base..base + x.len()`
    /// only (`x[j - base]` is row j; they must include that row's window).
    #[inline]
    pub fn apply_in(&self, x: &[f64], base: usize, i: usize) -> f64 {
        let w = &self.weights[self.offset[i]..self.offset[i + 1]];
        let a = self.first[i] - base;
        dot(w, &x[a..a + w.len()])
    }

    /// The filtered values at the rows of a signal known on every row.
    pub fn apply(&self, x: &[f64]) -> Vec<f64> {
        (0..self.first.len()).map(|i| self.apply_in(x, 0, i)).collect()
    }
}

/// Rows `[a, b)` of the window around `k` in segment `s`.
fn window(t: &[f64], s: &Segment, k: usize, half: f64, min_side: usize) -> (usize, usize) {
    let mut a = k;
    while a > s.start && (t[k] - t[a - 1] <= half || k - a < min_side) {
        a -= 1;
    }
    let mut b = k + 1;
    while b < s.end && (t[b] - t[k] <= half || b - k - 1 < min_side) {
        b += 1;
    }
    // Near an edge, borrow from the other side to keep 2 min_side + 1 samples.
    let want = 2 * min_side + 1;
    while b - a < want && b < s.end {
        b += 1;
    }
    while b - a < want && a > s.start {
        a -= 1;
    }
    (a, b)
}

/// Weights w_j with Σ w_j y_j = the slope at `tc` of the least-squares quadratic through (t_j, y_j),
/// appended to `w`; `false` when there are none (fewer than three samples, a singular fit).
fn quadratic_slope_weights(t: &[f64], tc: f64, w: &mut Vec<f64>) -> bool {
    if t.len() < 3 {
        return false;
    }
    let scale = t.iter().map(|&x| (x - tc).abs()).fold(0.0, f64::max).max(1e-9);
    let mut m = [[0.0f64; 3]; 3];
    for &x in t {
        let s = (x - tc) / scale;
        let b = [1.0, s, s * s];
        for i in 0..3 {
            for j in 0..3 {
                m[i][j] += b[i] * b[j];
            }
        }
    }
    let Some(inv) = invert3(&m) else { return false };
    w.extend(t.iter().map(|&x| {
        let s = (x - tc) / scale;
        (inv[1][0] + inv[1][1] * s + inv[1][2] * s * s) / scale
    }));
    true
}

fn invert3(m: &[[f64; 3]; 3]) -> Option<[[f64; 3]; 3]> {
    let mat = nalgebra::Matrix3::from_fn(|i, j| m[i][j]);
    let inv = mat.try_inverse()?;
    if !inv.iter().all(|x| x.is_finite()) {
        return None;
    }
    Some(core::array::from_fn(|i| core::array::from_fn(|j| inv[(i, j)])))
}

/// `x` less its [`moving_average`] over `width` s: the structure faster than that.
pub fn high_pass(t: &[f64], x: &[f64], segs: &[Segment], width: f64) -> Vec<f64> {
    let ma = moving_average(t, x, segs, width);
    x.iter().zip(&ma).map(|(a, b)| a - b).collect()
}

/// The centred moving average of `x` over `width` s within each segment (rows with a NaN value
/// are skipped; a window with no value gives NaN).
pub fn moving_average(t: &[f64], x: &[f64], segs: &[Segment], width: f64) -> Vec<f64> {
    let mut out = vec![f64::NAN; x.len()];
    let half = 0.5 * width;
    for s in segs {
        let (mut sum, mut cnt) = (0.0, 0usize);
        let (mut a, mut b) = (s.start, s.start);
        for k in s.start..s.end {
            while b < s.end && t[b] <= t[k] + half {
                if x[b].is_finite() {
                    sum += x[b];
                    cnt += 1;
                }
                b += 1;
            }
            while t[a] < t[k] - half {
                if x[a].is_finite() {
                    sum -= x[a];
                    cnt -= 1;
                }
                a += 1;
            }
            if cnt > 0 {
                out[k] = sum / cnt as f64;
            }
        }
    }
    out
}

/// Median of the values (reorders them); 0 for none.
pub fn median(x: &mut [f64]) -> f64 {
    if x.is_empty() {
        return 0.0;
    }
    let n = x.len();
    let (_, m, _) = x.select_nth_unstable_by(n / 2, f64::total_cmp);
    *m
}

/// The robust standard deviation 1.4826 × median absolute deviation of the finite values.
pub fn robust_sd(x: impl Iterator<Item = f64>) -> f64 {
    let mut v: Vec<f64> = x.filter(|v| v.is_finite()).collect();
    if v.is_empty() {
        return 0.0;
    }
    let m = median(&mut v);
    let mut dev: Vec<f64> = v.iter().map(|x| (x - m).abs()).collect();
    1.4826 * median(&mut dev)
}

/// Autocorrelation ρ_k of the finite values of `x` at lags 1 .. min(`max_lag`, n/4), or `None`
/// when there are fewer than 8 finite values or they do not vary.
fn autocorrelations(x: &[f64], max_lag: usize) -> Option<impl Iterator<Item = f64>> {
    let v: Vec<f64> = x.iter().copied().filter(|v| v.is_finite()).collect();
    let n = v.len();
    if n < 8 {
        return None;
    }
    let mean = v.iter().sum::<f64>() / n as f64;
    let var = v.iter().map(|x| (x - mean) * (x - mean)).sum::<f64>();
    if var <= 0.0 {
        return None;
    }
    Some(
        (1..max_lag.min(n / 4))
            .map(move |lag| (lag..n).map(|k| (v[k] - mean) * (v[k - lag] - mean)).sum::<f64>() / var),
    )
}

/// Integrated autocorrelation time of a sequence, in samples (1 for white noise): 1 + 2 Σ ρ_k,
/// summed while ρ_k > 0.05, at most `max_lag` lags, clamped to [1, max_lag].
pub fn correlation_time(x: &[f64], max_lag: usize) -> f64 {
    let Some(rho) = autocorrelations(x, max_lag) else { return 1.0 };
    let tau = 1.0 + 2.0 * rho.take_while(|&c| c > 0.05).sum::<f64>();
    tau.clamp(1.0, max_lag as f64)
}

/// Correlation time of the *squared* sequence of a Gaussian process with the autocorrelation of
/// `x`, in samples: 1 + 2 Σ ρ_k² over `max_lag` lags (negative lobes count too).
pub fn power_correlation_time(x: &[f64], max_lag: usize) -> f64 {
    let Some(rho) = autocorrelations(x, max_lag) else { return 1.0 };
    let tau = 1.0 + 2.0 * rho.map(|c| c * c).sum::<f64>();
    tau.clamp(1.0, max_lag as f64)
}

/// Pearson correlation of the pairs where both values are finite (0 when undefined).
pub fn correlation(x: &[f64], y: &[f64]) -> f64 {
    let (mut n, mut sx, mut sy) = (0.0, 0.0, 0.0);
    for (a, b) in x.iter().zip(y) {
        if a.is_finite() && b.is_finite() {
            n += 1.0;
            sx += a;
            sy += b;
        }
    }
    if n < 3.0 {
        return 0.0;
    }
    let (mx, my) = (sx / n, sy / n);
    let (mut sxy, mut sxx, mut syy) = (0.0, 0.0, 0.0);
    for (a, b) in x.iter().zip(y) {
        if a.is_finite() && b.is_finite() {
            sxy += (a - mx) * (b - my);
            sxx += (a - mx) * (a - mx);
            syy += (b - my) * (b - my);
        }
    }
    if sxx <= 0.0 || syy <= 0.0 {
        0.0
    } else {
        sxy / (sxx * syy).sqrt()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn subset_segments_split_where_the_rows_cross_a_gap() {
        // Recording rows 0..10 and 10..20 (a gap between 9 and 10); a design keeps every 3rd row.
        let segs = [Segment { start: 0, end: 10 }, Segment { start: 10, end: 20 }];
        let rows = [0, 3, 6, 9, 12, 15, 18];
        assert_eq!(subset_segments(&segs, &rows), vec![Segment { start: 0, end: 4 }, Segment { start: 4, end: 7 }]);
        assert_eq!(subset_segments(&segs, &[11, 12]), vec![Segment { start: 0, end: 2 }]);
        assert!(subset_segments(&segs, &[]).is_empty());
    }

    #[test]
    fn derivative_is_exact_for_quadratics_on_irregular_samples_and_stops_at_gaps() {
        let mut t = Vec::new();
        let mut x = 0.0;
        for k in 0..200 {
            x += 0.004 + 0.001 * ((k * 7919) % 13) as f64 / 13.0;
            if k == 100 {
                x += 0.2;
            }
            t.push(x);
        }
        let segs = segments(&t, 3.0);
        assert_eq!(segs.len(), 2);
        let d = RowFilter::derivative(&t, &segs, 0.03, 2);
        let y: Vec<f64> = t.iter().map(|&s| 1.0 + 2.0 * s - 3.0 * s * s).collect();
        let dy = d.apply(&y);
        for (k, &s) in t.iter().enumerate() {
            assert!((dy[k] - (2.0 - 6.0 * s)).abs() < 1e-6, "row {k}: {} vs {}", dy[k], 2.0 - 6.0 * s);
        }
    }

    #[test]
    fn robust_statistics() {
        let x: Vec<f64> = (0..1001).map(|k| k as f64).collect();
        assert_eq!(median(&mut x.clone()), 500.0);
        assert!((robust_sd(x.iter().copied()) - 1.4826 * 250.0).abs() < 1.0);
        let t: Vec<f64> = (0..100).map(|k| k as f64 * 0.01).collect();
        let segs = segments(&t, 3.0);
        let ma = moving_average(&t, &vec![2.0; 100], &segs, 0.1);
        assert!(ma.iter().all(|&v| (v - 2.0).abs() < 1e-12));
        assert!((correlation(&x, &x) - 1.0).abs() < 1e-12);
    }
}
