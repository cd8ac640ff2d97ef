//! The linear algebra of the N-rotor allocation: the rows of eq. (1N), their rank-revealing
//! orthonormalization in priority order, and the primal active-set method of the prioritized
//! saturation (levels 1–4 of the module documentation of [`super`]).

// Several per-rotor arrays are indexed side by side over 0..N with N provably at most 12, so
// no index check (and no panic path, which the firmware's link test forbids) remains.
#![allow(clippy::needless_range_loop)]

use super::{Multirotor, PerRotor, MAX_ROTORS};
use crate::scalar::{clamp, max};
use crate::Real;

/// Number of rows of eq. (1N): roll, pitch, collective thrust, yaw (the priority order).
const AXES: usize = 4;

/// The rows of B(κ) of eq. (1N), zero on rotors that do not work.
#[derive(Clone, Copy, Debug)]
pub(super) struct Rows<T> {
    r: [PerRotor<T>; AXES],
    kappa: PerRotor<T>,
    /// Each row's norm over all N rotors of the healthy frame (the yaw row's with the largest κ_i
    /// for every rotor): the scale the rank tolerance is relative to, so that a row that vanishes
    /// for the healthy frame too (the pitch row of two rotors on the y axis) counts as dependent.
    reference: [T; AXES],
}

impl<T: Real> Rows<T> {
    /// The rows for coefficients κ_i (m).
    pub(super) fn new(frame: &Multirotor<T>, kappa: &PerRotor<T>) -> Self {
        let n = frame.n();
        let mut r = [[T::zero(); MAX_ROTORS]; AXES];
        for i in 0..n {
            if frame.working[i] {
                r[0][i] = frame.y[i];
                r[1][i] = -frame.x[i];
                r[2][i] = T::one();
            }
        }
        let mut reference = [T::zero(); AXES];
        for i in 0..n {
            reference[0] += frame.y[i] * frame.y[i];
            reference[1] += frame.x[i] * frame.x[i];
            reference[2] += T::one();
        }
        let mut rows = Self { r, kappa: [T::zero(); MAX_ROTORS], reference };
        rows.set_yaw(frame, kappa);
        rows
    }

    /// Replaces κ, and with it the yaw row s_i κ_i.
    pub(super) fn set_yaw(&mut self, frame: &Multirotor<T>, kappa: &PerRotor<T>) {
        for i in 0..frame.n() {
            let k = if frame.working[i] { kappa[i] } else { T::zero() };
            self.kappa[i] = k;
            self.r[3][i] = frame.directions[i] * k;
        }
        let largest = self.kappa.iter().fold(T::zero(), |m, &k| max(m, k));
        self.reference[3] = largest * largest * T::lit(frame.count as f64);
    }

    /// The κ_i of the yaw row, m.
    pub(super) fn kappa(&self) -> PerRotor<T> {
        self.kappa
    }

    /// Row `k` (taken modulo the row count: indices are always in range) times `f`.
    fn dot(&self, k: usize, f: &PerRotor<T>, n: usize) -> T {
        self.r[k % AXES].iter().zip(f).take(n).fold(T::zero(), |acc, (&r, &x)| acc + r * x)
    }

    fn row(&self, k: usize) -> &PerRotor<T> {
        &self.r[k % AXES]
    }
}

/// An orthonormal basis of the first rows of (1N) restricted to a set of rotors (the mask),
/// built row by row in priority order (modified Gram–Schmidt).
///
/// Each basis vector is kept as the full-length linear combination of the rows (`q`); restricted to
/// the mask these are orthonormal. `l[k][j]` is row k's coordinate along basis vector j on the
/// mask, so that row k = Σ_j l[k][j] q_j there (up to a dependent residual below the tolerance).
#[derive(Clone, Copy, Debug)]
pub(super) struct Basis<T> {
    q: [PerRotor<T>; AXES],
    l: [[T; AXES]; AXES],
    own: [usize; AXES],
    pub(super) independent: [bool; AXES],
    count: usize,
    rows: usize,
}

/// The basis of rows `0..rows` on the rotors where `mask` is set (of the first `n`).
pub(super) fn orthonormalize<T: Real>(rows: &Rows<T>, count: usize, mask: &[bool; MAX_ROTORS], n: usize) -> Basis<T> {
    let mut b = Basis {
        q: [[T::zero(); MAX_ROTORS]; AXES],
        l: [[T::zero(); AXES]; AXES],
        own: [0; AXES],
        independent: [false; AXES],
        count: 0,
        rows: 0,
    };
    for k in 0..count {
        b.push(rows, k, mask, n);
    }
    b
}

impl<T: Real> Basis<T> {
    /// Adds row `k` (the next row: `k` must equal the rows taken so far).
    pub(super) fn push(&mut self, rows: &Rows<T>, k: usize, mask: &[bool; MAX_ROTORS], n: usize) {
        debug_assert_eq!(k, self.rows);
        let k = k % AXES;
        let row = rows.row(k);
        let mut v = *row;
        for (q, l) in self.q.iter().zip(self.l[k].iter_mut()).take(self.count) {
            let c = masked_dot(q, &v, mask, n);
            *l = c;
            axpy(&mut v, -c, q, n);
        }
        let reference = rows.reference[k].sqrt();
        let norm = masked_dot(&v, &v, mask, n).sqrt();
        self.rows += 1;
        let j = self.count;
        if j < AXES && reference > T::zero() && norm > super::rank_tolerance::<T>() * reference {
            let inv = T::one() / norm;
            for x in v.iter_mut().take(n) {
                *x *= inv;
            }
            self.q[j] = v;
            self.l[k][j] = norm;
            self.own[k] = j;
            self.independent[k] = true;
            self.count += 1;
        }
    }

    /// The minimum-norm thrusts (on the mask, 0 elsewhere) that meet the independent rows exactly:
    /// forward substitution of the triangular `l`, then f = Σ_j y_j q_j. `target` is in row order.
    pub(super) fn solve(&self, target: &[T; AXES], n: usize) -> PerRotor<T> {
        let mut y = [T::zero(); AXES];
        for k in 0..self.rows.min(AXES) {
            if self.independent[k] {
                let j = self.own[k] % AXES;
                let known = self.l[k].iter().zip(&y).take(j).fold(T::zero(), |acc, (&l, &y)| acc + l * y);
                y[j] = (target[k] - known) / self.l[k][j];
            }
        }
        self.combine(&y, 0, n)
    }

    /// Σ_{j ≥ first} y_j q_j.
    fn combine(&self, y: &[T; AXES], first: usize, n: usize) -> PerRotor<T> {
        let mut f = [T::zero(); MAX_ROTORS];
        for (q, &yj) in self.q.iter().zip(y).take(self.count).skip(first) {
            axpy(&mut f, yj, q, n);
        }
        f
    }

    /// `v` minus its part along the first `count` basis vectors, on the mask.
    fn reject(&self, v: &PerRotor<T>, count: usize, mask: &[bool; MAX_ROTORS], n: usize) -> PerRotor<T> {
        let mut out = *v;
        for q in self.q.iter().take(count) {
            axpy(&mut out, -masked_dot(q, v, mask, n), q, n);
        }
        out
    }

    /// The axes whose rows were dependent ([`super::Axes`] bits).
    pub(super) fn dropped_axes(&self) -> u8 {
        let taken = self.independent.iter().zip(super::AXIS_FLAGS).take(self.rows);
        taken.filter(|(&independent, _)| !independent).fold(0, |acc, (_, flag)| acc | flag)
    }
}

fn masked_dot<T: Real>(a: &PerRotor<T>, b: &PerRotor<T>, mask: &[bool; MAX_ROTORS], n: usize) -> T {
    let terms = a.iter().zip(b).zip(mask).take(n);
    terms.fold(T::zero(), |acc, ((&a, &b), &m)| if m { acc + a * b } else { acc })
}

/// `y += a x` on the first `n` entries.
fn axpy<T: Real>(y: &mut PerRotor<T>, a: T, x: &PerRotor<T>, n: usize) {
    for (y, &x) in y.iter_mut().zip(x).take(n) {
        *y += a * x;
    }
}

/// One level's objective.
#[derive(Clone, Copy, Debug)]
enum Objective {
    /// Minimize Σ (row_k · f − target_k)² over rows `first..first + count`.
    Rows { first: usize, count: usize },
    /// Minimize Σ f_i² (least thrust spread at the kept collective thrust).
    MinimumNorm,
}

/// The prioritized saturation: levels 1–4 by a primal active-set method. Rotors not free are at a
/// bound (`at_upper` says which); every iterate is within the limits.
pub(super) struct Levels<'a, T: Real> {
    frame: &'a Multirotor<T>,
    rows: &'a Rows<T>,
    f: PerRotor<T>,
    free: [bool; MAX_ROTORS],
    at_upper: [bool; MAX_ROTORS],
    budget: u8,
    used: u8,
    /// Steps shorter than this (max norm, N) count as zero.
    step_tolerance: T,
    authority: [T; AXES],
}

/// Tolerances of the active-set method in units of rounding: a step below `PRECISION` ε times the
/// largest thrust limit is zero, and so is a Lagrange multiplier below `PRECISION` ε times its scale.
const PRECISION: f64 = 1e3;

impl<'a, T: Real> Levels<'a, T> {
    /// Starts from `thrusts` clipped to the limits; clipped rotors start at their bound.
    pub(super) fn new(frame: &'a Multirotor<T>, rows: &'a Rows<T>, thrusts: &PerRotor<T>, budget: u8) -> Self {
        let mut f = [T::zero(); MAX_ROTORS];
        let mut free = [false; MAX_ROTORS];
        let mut at_upper = [false; MAX_ROTORS];
        let mut largest = T::zero();
        for i in 0..frame.n() {
            if !frame.working[i] {
                continue;
            }
            let (lo, hi) = (frame.lower[i], frame.upper[i]);
            largest = max(largest, hi);
            // A NaN thrust (never expected) starts at the lower bound.
            f[i] = clamp(thrusts[i], lo, hi);
            let above = thrusts[i] > hi;
            free[i] = !above && thrusts[i] >= lo;
            at_upper[i] = above;
        }
        let eps = T::default_epsilon() * T::lit(PRECISION);
        Self {
            frame,
            rows,
            f,
            free,
            at_upper,
            budget,
            used: 0,
            step_tolerance: eps * largest,
            authority: frame.authority(&rows.kappa),
        }
    }

    /// Runs levels 1–4 for `target` (row order: η_x, η_y, F, η_z); `false` when the budget ran out.
    pub(super) fn run(&mut self, target: &[T; AXES]) -> bool {
        self.level(0, Objective::Rows { first: 0, count: 2 }, target)
            && self.level(2, Objective::Rows { first: 2, count: 1 }, target)
            && self.level(3, Objective::Rows { first: 3, count: 1 }, target)
            && self.level(4, Objective::MinimumNorm, target)
    }

    /// The thrusts, N.
    pub(super) fn thrusts(&self) -> PerRotor<T> {
        self.f
    }

    /// Active-set iterations run.
    pub(super) fn iterations(&self) -> u8 {
        self.used
    }

    /// One level: the objective with rows `0..kept` held at their current values. `true` once the
    /// level is optimal (KKT conditions up to the tolerances), `false` when the budget ran out.
    fn level(&mut self, kept: usize, objective: Objective, target: &[T; AXES]) -> bool {
        let n = self.frame.n();
        let objective_rows = match objective {
            Objective::Rows { first, count } => first..first + count,
            Objective::MinimumNorm => kept..kept,
        };
        // Every level starts with all rotors free (those at a bound are fixed again as soon as a
        // step would take them out): the kept rows, new at each level, and the bounds in the working
        // set then stay linearly independent (a blocking bound's normal is never in their span), which
        // makes the one-rotor-at-a-time test of `release` the exact KKT test.
        for i in 0..n {
            self.free[i] = self.frame.working[i];
        }
        // After a full (unblocked) least-squares step the point is the face's optimum: recomputing
        // the step there would only chase rounding.
        let mut face_optimum = false;
        loop {
            if self.used >= self.budget {
                return false;
            }
            self.used += 1;
            if !face_optimum {
                let step = self.step(kept, objective, objective_rows.clone(), target);
                let longest = (0..n).filter(|&i| self.free[i]).fold(T::zero(), |m, i| max(m, step[i].abs()));
                if longest > self.step_tolerance {
                    face_optimum = !self.advance(&step, T::one());
                    continue;
                }
            }
            // At the optimum of this face: leave the bound along which the objective falls most.
            if !self.release(kept, objective, objective_rows.clone(), target) {
                return true;
            }
            face_optimum = false;
        }
    }

    /// The step to the optimum of the current face: the objective on the free rotors with the kept
    /// rows (`0..kept`) unchanged.
    fn step(
        &self,
        kept: usize,
        objective: Objective,
        objective_rows: core::ops::Range<usize>,
        target: &[T; AXES],
    ) -> PerRotor<T> {
        let n = self.frame.n();
        let mut basis = orthonormalize(self.rows, kept, &self.free, n);
        let kept_count = basis.count;
        for k in objective_rows.clone() {
            basis.push(self.rows, k, &self.free, n);
        }
        match objective {
            Objective::Rows { .. } => self.rows_step(&basis, kept_count, objective_rows, target),
            Objective::MinimumNorm => {
                let mut p = basis.reject(&self.f, kept_count, &self.free, n);
                for x in p.iter_mut() {
                    *x = -*x;
                }
                p
            }
        }
    }

    /// The KKT test at a face's optimum, and the step off a bound where it fails. For each rotor at
    /// a bound, d is the least-norm direction that moves it off the bound by one unit (times
    /// 1 − its share of the kept rows) with the kept rows unchanged, and g·d the objective's slope
    /// along it (its Lagrange multiplier). If the most negative slope is below the tolerance, the
    /// rotor is freed and f moves along d to the objective's minimum on that line or the first
    /// blocking limit, and `true` is returned; else the level is optimal (`false`).
    ///
    /// Moving along d rather than taking the next least-squares step keeps the method from cycling
    /// where the objective is only semidefinite (the least-norm step may not move the freed rotor
    /// off its bound); every release strictly lowers the objective.
    fn release(
        &mut self,
        kept: usize,
        objective: Objective,
        objective_rows: core::ops::Range<usize>,
        target: &[T; AXES],
    ) -> bool {
        let n = self.frame.n();
        let (gradient, scale) = self.gradient(objective, objective_rows.clone(), target);
        let mut best: Option<(usize, PerRotor<T>)> = None;
        let mut steepest = -(T::default_epsilon() * T::lit(PRECISION) * scale);
        for i in 0..n {
            if !self.frame.working[i] || self.free[i] {
                continue;
            }
            let mut mask = self.free;
            mask[i] = true;
            let basis = orthonormalize(self.rows, kept, &mask, n);
            let sigma = if self.at_upper[i] { -T::one() } else { T::one() };
            let mut d = [T::zero(); MAX_ROTORS];
            d[i] = sigma;
            for q in basis.q.iter().take(basis.count) {
                axpy(&mut d, -sigma * q[i], q, n);
            }
            for (x, &m) in d.iter_mut().zip(&mask) {
                if !m {
                    *x = T::zero();
                }
            }
            let slope = masked_dot(&gradient, &d, &mask, n);
            if slope < steepest {
                steepest = slope;
                best = Some((i, d));
            }
        }
        let Some((i, d)) = best else { return false };
        let curvature = match objective {
            Objective::Rows { .. } => objective_rows.fold(T::zero(), |acc, k| {
                let v = self.rows.dot(k, &d, n);
                acc + v * v
            }),
            Objective::MinimumNorm => masked_dot(&d, &d, &[true; MAX_ROTORS], n),
        };
        let alpha = if curvature > T::zero() { -steepest / curvature } else { T::max_value().unwrap_or(T::one()) };
        if let Some(free) = self.free.get_mut(i) {
            *free = true;
        }
        self.advance(&d, alpha);
        true
    }

    /// The least-squares step of the objective rows on the free rotors, with the kept rows (the
    /// first `kept_count` basis vectors) unchanged.
    fn rows_step(
        &self,
        basis: &Basis<T>,
        kept_count: usize,
        objective_rows: core::ops::Range<usize>,
        target: &[T; AXES],
    ) -> PerRotor<T> {
        let n = self.frame.n();
        let mut residual = [T::zero(); AXES];
        for k in objective_rows.clone() {
            residual[k % AXES] = target[k % AXES] - self.rows.dot(k, &self.f, n);
        }
        let mut y = [T::zero(); AXES];
        let l = &basis.l;
        let j = kept_count % AXES;
        match basis.count - kept_count {
            0 => return [T::zero(); MAX_ROTORS],
            1 => {
                let (num, den) = objective_rows
                    .map(|k| k % AXES)
                    .fold((T::zero(), T::zero()), |(a, b), k| (a + l[k][j] * residual[k], b + l[k][j] * l[k][j]));
                y[j] = num / den;
            }
            _ => {
                // Two objective rows, both independent: the 2×2 lower-triangular system.
                let (a, b, j1) = (objective_rows.start % AXES, (objective_rows.start + 1) % AXES, (j + 1) % AXES);
                y[j] = residual[a] / l[a][j];
                y[j1] = (residual[b] - l[b][j] * y[j]) / l[b][j1];
            }
        }
        let mut p = basis.combine(&y, kept_count, n);
        for (x, &free) in p.iter_mut().zip(self.free.iter()) {
            if !free {
                *x = T::zero();
            }
        }
        p
    }

    /// The objective's gradient (full length) and the scale of its entries for the tolerance.
    fn gradient(
        &self,
        objective: Objective,
        objective_rows: core::ops::Range<usize>,
        target: &[T; AXES],
    ) -> (PerRotor<T>, T) {
        let n = self.frame.n();
        match objective {
            Objective::MinimumNorm => (self.f, self.step_tolerance / (T::default_epsilon() * T::lit(PRECISION))),
            Objective::Rows { .. } => {
                let mut g = [T::zero(); MAX_ROTORS];
                let mut scale = T::zero();
                for k in objective_rows.map(|k| k % AXES) {
                    let row = self.rows.row(k);
                    let r = self.rows.dot(k, &self.f, n) - target[k];
                    let width = row.iter().take(n).fold(T::zero(), |m, x| max(m, x.abs()));
                    scale += width * (r.abs() + self.authority[k]);
                    axpy(&mut g, r, row, n);
                }
                (g, scale)
            }
        }
    }

    /// Moves along `step` as far as the limits allow (at most `longest` times the step); a rotor that blocks
    /// the step is fixed at its bound (`true` when one did).
    fn advance(&mut self, step: &PerRotor<T>, longest: T) -> bool {
        let frame = self.frame;
        let n = frame.n();
        let mut alpha = longest;
        let mut blocking = None;
        for i in 0..n {
            if !self.free[i] || step[i] == T::zero() {
                continue;
            }
            let (bound, upper) = if step[i] > T::zero() { (frame.upper[i], true) } else { (frame.lower[i], false) };
            let room = (bound - self.f[i]) / step[i];
            if room < alpha {
                alpha = max(room, T::zero());
                blocking = Some((i, upper));
            }
        }
        for i in 0..n {
            if self.free[i] {
                self.f[i] = clamp(self.f[i] + alpha * step[i], frame.lower[i], frame.upper[i]);
            }
        }
        // The blocking rotor exactly at its bound (`get` only to keep index checks off the path).
        let fixed = blocking.and_then(|(i, upper)| {
            let bound = if upper { frame.upper.get(i) } else { frame.lower.get(i) };
            Some((self.f.get_mut(i)?, self.free.get_mut(i)?, self.at_upper.get_mut(i)?, *bound?, upper))
        });
        if let Some((f, free, at_upper, bound, upper)) = fixed {
            (*f, *free, *at_upper) = (bound, false, upper);
        }
        blocking.is_some()
    }
}
