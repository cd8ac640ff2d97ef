//! The linear algebra of the N-rotor allocation: the rows of eq. (1N), their rank-revealing
//! orthonormalization in priority order, and the primal active-set method of the prioritized
//! saturation (levels 1–4 of the module documentation of [`super`]).
//!
//! Vectors are [`V`]: all [`MAX_ROTORS`] entries in four-wide lanes, masks as 0/1 entries, so that
//! dot products and updates have no per-rotor branches.

// Several per-rotor arrays are indexed side by side over 0..N with N provably at most 12, so
// no index check (and no panic path, which the firmware's link test forbids) remains.
#![allow(clippy::needless_range_loop)]

use super::lanes::{GROUPS, V};
use super::{Multirotor, PerRotor, MAX_ROTORS};
use crate::scalar::max;
use crate::Real;

/// Number of rows of eq. (1N): roll, pitch, collective thrust, yaw (the priority order).
const AXES: usize = 4;

/// The rows of B(κ) of eq. (1N), zero on rotors that do not work.
#[derive(Clone, Copy)]
pub(super) struct Rows<T: Real, const G: usize = GROUPS> {
    r: [V<T, G>; AXES],
    kappa: PerRotor<T>,
    /// Each row's squared norm over all N rotors of the healthy frame (the yaw row's with the
    /// largest κ_i for every rotor): the scale the rank tolerance is relative to, so that a row that
    /// vanishes for the healthy frame too (the pitch row of two rotors on the y axis) counts as
    /// dependent.
    reference: [T; AXES],
}

impl<T: Real, const G: usize> Rows<T, G> {
    /// The rows for coefficients κ_i (m).
    pub(super) fn new(frame: &Multirotor<T>, kappa: &PerRotor<T>) -> Self {
        let (x, y) = (V::load(&frame.x), V::load(&frame.y));
        let working = V::load(&frame.on);
        let r = [y.mul(working), V::zero().sub(x).mul(working), working, V::zero()];
        let reference = [y.dot(y), x.dot(x), T::lit(frame.n() as f64), T::zero()];
        let mut rows = Self { r, kappa: [T::zero(); MAX_ROTORS], reference };
        rows.set_yaw(frame, kappa);
        rows
    }

    /// Replaces κ, and with it the yaw row s_i κ_i.
    pub(super) fn set_yaw(&mut self, frame: &Multirotor<T>, kappa: &PerRotor<T>) {
        let k = V::load(kappa).mul(V::load(&frame.on));
        self.kappa = k.store();
        self.r[3] = V::load(&frame.directions).mul(k);
        let largest = max(k.max_entry(), T::zero());
        self.reference[3] = largest * largest * T::lit(frame.count as f64);
    }

    /// The κ_i of the yaw row, m.
    pub(super) fn kappa(&self) -> PerRotor<T> {
        self.kappa
    }

    /// Row `k` (taken modulo the row count: indices are always in range).
    fn row(&self, k: usize) -> V<T, G> {
        self.r[k % AXES]
    }

    /// Row `k` times `f`.
    fn dot(&self, k: usize, f: V<T, G>) -> T {
        self.row(k).dot(f)
    }
}

/// An orthonormal basis of the first rows of (1N) restricted to a set of rotors (the mask),
/// built row by row in priority order (modified Gram–Schmidt).
///
/// Each basis vector is kept as the full-length linear combination of the rows (`q`, its value at
/// every rotor); restricted to the mask these are orthonormal (their products with a vector on
/// the mask are taken as `q · (v ∘ mask)`: no masked copy is kept). `l[k][j]` is row k's
/// coordinate along basis vector j on the mask, so that row k = Σ_j l[k][j] q_j there (up to a
/// dependent residual below the tolerance).
#[derive(Clone, Copy)]
pub(super) struct Basis<T: Real, const G: usize = GROUPS> {
    q: [V<T, G>; AXES],
    mask: V<T, G>,
    l: [[T; AXES]; AXES],
    own: [u8; AXES],
    pub(super) independent: [bool; AXES],
    count: usize,
    rows: usize,
}

/// The basis of the roll, pitch and collective thrust rows on the working rotors, which do not
/// depend on κ: kept in the airframe ([`Multirotor`]) and rebuilt when its working rotors change.
/// Plain arrays, so that the airframe keeps the alignment of its scalars.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) struct FixedBasis<T> {
    q: [PerRotor<T>; 3],
    l: [[T; 3]; 3],
    independent: [bool; 3],
}

impl<T: Real> FixedBasis<T> {
    /// Nothing yet (before the first [`FixedBasis::new`]).
    pub(super) fn empty() -> Self {
        Self { q: [[T::zero(); MAX_ROTORS]; 3], l: [[T::zero(); 3]; 3], independent: [false; 3] }
    }

    /// The basis of the first three rows of `rows` on the rotors where `mask` is 1.
    pub(super) fn new(rows: &Rows<T>, mask: V<T>) -> Self {
        let b = orthonormalize(rows, 3, mask);
        let mut out = Self::empty();
        for k in 0..3 {
            out.q[k] = b.q[k].store();
            out.l[k] = [b.l[k][0], b.l[k][1], b.l[k][2]];
            out.independent[k] = b.independent[k];
        }
        out
    }
}

/// The mixer's solve on the fixed basis of the roll, pitch and thrust rows on the working rotors,
/// read in place rather than copied into a [`Basis`]: the operations of [`Basis::coordinates`],
/// [`Basis::combine`] and [`Basis::push`] of the yaw row on that basis, in the same order.
impl<T: Real> FixedBasis<T> {
    /// The number of basis vectors (independent rows among roll, pitch and thrust).
    fn count(&self) -> usize {
        let [i0, i1, i2] = self.independent;
        i0 as usize + i1 as usize + i2 as usize
    }

    /// The coordinates y_j of the minimum-norm solution of the roll, pitch and thrust rows along
    /// the basis vectors (forward substitution of the triangular `l`).
    pub(super) fn coordinates(&self, target: &[T; AXES]) -> [T; AXES] {
        let mut y = [T::zero(); AXES];
        let mut j = 0;
        for k in 0..3 {
            if self.independent[k] {
                let known = self.l[k].iter().zip(&y).take(j).fold(T::zero(), |acc, (&l, &y)| acc + l * y);
                y[j % AXES] = (target[k] - known) / self.l[k][j % 3];
                j += 1;
            }
        }
        y
    }

    /// Σ_j y_j q_j: the minimum-norm thrusts of the roll, pitch and thrust rows for coordinates `y`.
    pub(super) fn combine<const G: usize>(&self, y: &[T; AXES]) -> V<T, G> {
        let terms = self.q.iter().zip(y).take(self.count());
        terms.fold(V::zero(), |f, (q, &yj)| f.axpy(yj, V::load(q)))
    }

    /// The minimum-norm solution of all four rows on the working rotors (`mask`), given the
    /// solution `partial` of the first three and its coordinates `y`: the yaw row's part
    /// orthogonal to the basis and its coordinate. Also `true` when the yaw row is independent.
    pub(super) fn complete<const G: usize>(
        &self,
        rows: &Rows<T, G>,
        mask: V<T, G>,
        partial: V<T, G>,
        y: &[T; AXES],
        target: &[T; AXES],
    ) -> (V<T, G>, bool) {
        let Yaw { v, l, norm, independent } = self.yaw(rows, mask);
        let mut f = partial;
        if independent {
            let q = v.scale(T::one() / norm);
            let known = l.iter().zip(y).take(self.count()).fold(T::zero(), |acc, (&l, &y)| acc + l * y);
            f = f.axpy((target[3] - known) / norm, q);
        }
        (f.mul(mask), independent)
    }

    /// The yaw row s_i κ_i orthogonalized against the basis on the working rotors (`mask`):
    /// v = r_yaw − Σ_j l_j q_j with l_j = q_j · r_yaw, its norm |v| on the mask, and whether it
    /// is independent (|v| above the rank tolerance times the row's reference norm).
    pub(super) fn yaw<const G: usize>(&self, rows: &Rows<T, G>, mask: V<T, G>) -> Yaw<T, G> {
        let mut v = rows.row(3);
        let mut l = [T::zero(); 3];
        for (q, l) in self.q.iter().zip(l.iter_mut()).take(self.count()) {
            let q = V::load(q);
            let c = q.dot(v);
            *l = c;
            v = v.axpy(-c, q);
        }
        let reference = rows.reference[3].sqrt_hw();
        let norm = v.mul(mask).dot(v).sqrt_hw();
        let independent = reference > T::zero() && norm > super::rank_tolerance::<T>() * reference;
        Yaw { v, l, norm, independent }
    }

    /// [`FixedBasis::yaw`]'s independence for `rows` at κ_i = 1 on every working rotor (`mask`), as
    /// it holds for any one κ > 0 on every working rotor (the yaw row, its residual and its
    /// reference norm all scale with κ): 1 when the residual's norm is above twice the rank
    /// tolerance times the reference norm, 0 when it is below half of it, else 2 (too close to the
    /// tolerance for the rounding at another κ to be sure to agree: taken per call then).
    pub(super) fn yaw_at_equal_kappa(&self, rows: &Rows<T>, mask: V<T>) -> u8 {
        let Yaw { norm, .. } = self.yaw(rows, mask);
        let limit = super::rank_tolerance::<T>() * rows.reference[3].sqrt_hw();
        let positive = limit > T::zero();
        if positive && norm > limit + limit {
            1
        } else if positive && norm + norm < limit {
            0
        } else {
            2
        }
    }

    /// `true` when the roll and pitch rows are independent on the working rotors.
    pub(super) fn roll_pitch_independent(&self) -> bool {
        self.independent[0] && self.independent[1]
    }

    /// The axes whose rows are dependent ([`super::Axes`] bits), the yaw row's as given.
    pub(super) fn dropped_axes(&self, yaw_independent: bool) -> u8 {
        let independent = [self.independent[0], self.independent[1], self.independent[2], yaw_independent];
        let taken = independent.iter().zip(super::AXIS_FLAGS);
        taken.filter(|(&independent, _)| !independent).fold(0, |acc, (_, flag)| acc | flag)
    }
}

/// The working rotors b (`working`) without which the yaw row stays independent of the roll,
/// pitch and thrust rows of `rows` (at one κ on every working rotor), with the margin of
/// [`FixedBasis::yaw_at_equal_kappa`]: those where [`Levels::yaw_step_without`] is tried. (Only
/// a guess of where it applies at the κ of an allocation: that function tests it again.)
pub(super) fn yaw_without<T: Real>(rows: &Rows<T>, working: u16) -> u16 {
    let tolerance = super::rank_tolerance::<T>();
    let limit = (tolerance + tolerance) * rows.reference[3].sqrt_hw();
    (0..MAX_ROTORS).filter(|&b| working >> b & 1 != 0).fold(0, |bits, b| {
        let basis = orthonormalize(rows, AXES, V::from_bits(working & !(1 << b)));
        let clear = basis.independent == [true; AXES] && basis.l[3][3] > limit;
        bits | (clear as u16) << b
    })
}

/// The yaw row's part orthogonal to the fixed basis ([`FixedBasis::yaw`]).
pub(super) struct Yaw<T: Real, const G: usize> {
    /// The residual v at every rotor.
    v: V<T, G>,
    /// Its coordinates l_j along the basis vectors.
    l: [T; 3],
    /// |v| on the working rotors.
    norm: T,
    /// The yaw row is independent of roll, pitch and thrust.
    pub(super) independent: bool,
}

/// The basis of rows `0..count` on the rotors where `mask` is 1.
pub(super) fn orthonormalize<T: Real, const G: usize>(rows: &Rows<T, G>, count: usize, mask: V<T, G>) -> Basis<T, G> {
    let mut b = Basis::empty(mask);
    for k in 0..count {
        b.push(rows, k);
    }
    b
}

impl<T: Real, const G: usize> Basis<T, G> {
    /// No basis vectors yet, on the rotors where `mask` is 1.
    fn empty(mask: V<T, G>) -> Self {
        Basis {
            q: [V::zero(); AXES],
            mask,
            l: [[T::zero(); AXES]; AXES],
            own: [0; AXES],
            independent: [false; AXES],
            count: 0,
            rows: 0,
        }
    }

    /// Empties the basis and sets its mask.
    fn reset(&mut self, mask: V<T, G>) {
        self.mask = mask;
        self.l = [[T::zero(); AXES]; AXES];
        self.independent = [false; AXES];
        self.count = 0;
        self.rows = 0;
    }

    /// Adds row `k` (the next row: `k` must equal the rows taken so far).
    pub(super) fn push(&mut self, rows: &Rows<T, G>, k: usize) {
        debug_assert_eq!(k, self.rows);
        let k = k % AXES;
        let mut v = rows.row(k);
        // (Over all AXES vectors with a test each, which unrolls, rather than a loop of `count`.)
        for (j, (q, l)) in self.q.iter().zip(self.l[k].iter_mut()).enumerate() {
            if j < self.count {
                let c = q.dot(v.mul(self.mask));
                *l = c;
                v = v.axpy(-c, *q);
            }
        }
        let reference = rows.reference[k].sqrt_hw();
        let norm = v.mul(self.mask).dot(v).sqrt_hw();
        self.rows += 1;
        let j = self.count;
        if j < AXES && reference > T::zero() && norm > super::rank_tolerance::<T>() * reference {
            let q = v.scale(T::one() / norm);
            self.q[j] = q;
            self.l[k][j] = norm;
            self.own[k] = j as u8;
            self.independent[k] = true;
            self.count += 1;
        }
    }

    /// The minimum-norm thrusts (on the mask, 0 elsewhere) that meet the independent rows exactly:
    /// forward substitution of the triangular `l`, then f = Σ_j y_j q_j. `target` is in row order.
    pub(super) fn solve(&self, target: &[T; AXES]) -> V<T, G> {
        self.combine(&self.coordinates(target), 0).mul(self.mask)
    }

    /// The coordinates y_j of the minimum-norm solution along the basis vectors (forward
    /// substitution of the triangular `l`).
    pub(super) fn coordinates(&self, target: &[T; AXES]) -> [T; AXES] {
        let mut y = [T::zero(); AXES];
        for k in 0..self.rows.min(AXES) {
            if self.independent[k] {
                let j = self.own[k] as usize % AXES;
                let known = self.l[k].iter().zip(&y).take(j).fold(T::zero(), |acc, (&l, &y)| acc + l * y);
                y[j] = (target[k] - known) / self.l[k][j];
            }
        }
        y
    }

    /// Σ_{j ≥ first} y_j q_j.
    pub(super) fn combine(&self, y: &[T; AXES], first: usize) -> V<T, G> {
        let terms = self.q.iter().zip(y).take(self.count).skip(first);
        terms.fold(V::zero(), |f, (q, &yj)| f.axpy(yj, *q))
    }

    /// Σ_{j < count} (q_j · v on the mask) q_j: the part of `v` in the span of the first `count`
    /// basis vectors, at every rotor.
    fn project(&self, v: V<T, G>, count: usize) -> V<T, G> {
        let masked = v.mul(self.mask);
        let count = count.min(self.count);
        // (Over all AXES vectors with a test each, which unrolls, rather than a loop of `count`.)
        let mut p = V::zero();
        for (j, q) in self.q.iter().enumerate() {
            if j < count {
                p = p.axpy(q.dot(masked), *q);
            }
        }
        p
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

/// How a level ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Outcome {
    /// Optimal (KKT conditions up to the tolerances).
    Optimal,
    /// Optimal, and the current point is the level's only optimum: every rotor at a bound has a
    /// Lagrange multiplier clearly above zero (so every optimum has it at that bound) and the kept
    /// and objective rows determine the free rotors. The levels below it cannot move it.
    Unique,
    /// The iteration budget ran out.
    OutOfBudget,
}

/// What the KKT test at a face's optimum found.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Release {
    /// A rotor left its bound along a descent direction.
    Released,
    /// The face's optimum is the level's. `clear`: the rotors at a bound whose multiplier is above
    /// the rank tolerance times the objective's scale, which are at that bound in every optimum of
    /// the level (empty unless every rotor at a bound was tested).
    Optimal { clear: u16 },
}

/// For every column j of the roll and pitch rows (A_j = (y_j, −x_j) on the working rotors, 0
/// elsewhere): |A_j| times the support Σ_i |n_j·A_i| h_i of the roll/pitch zonotope along the unit
/// normal n_j = A_j⊥ / |A_j| (h_i the half-width of rotor i's thrust range), plus |A_j| times the
/// margin beyond which [`nearest_edge`] takes the desired torques as clearly outside
/// (the rank tolerance times the roll and pitch authority). It depends on the airframe only, which
/// keeps it.
pub(super) fn edge_reach<T: Real>(rows: &Rows<T>, lower: V<T>, upper: V<T>, authority: &[T; 3]) -> V<T> {
    let (roll, pitch) = (rows.r[0], rows.r[1]);
    let (rolls, pitches, halves) = (roll.store(), pitch.store(), upper.sub(lower).scale(T::lit(0.5)).store());
    let mut support = V::zero();
    for i in 0..MAX_ROTORS {
        let cross = roll.scale(pitches[i]).sub(pitch.scale(rolls[i]));
        support = support.axpy(halves[i], cross.abs());
    }
    let norms = roll.mul(roll).add(pitch.mul(pitch));
    let margin = super::rank_tolerance::<T>() * (authority[0] + authority[1]);
    support.add(norms.sqrt().scale(margin))
}

/// Level 1's optimum on an edge of the roll/pitch zonotope ([`nearest_edge`]).
pub(super) struct Edge<T: Real, const G: usize> {
    /// The thrusts, N.
    f: V<T, G>,
    /// The fixed rotors at their upper bound (the other fixed ones at their lower bound).
    at_upper: u16,
    /// The edge's group when it is left free for levels 2–4 ([`Levels::start_on_edge`]); 0 when
    /// `f` is the only optimum of levels 1–4.
    pub(super) free: u16,
    /// The rotors fixed at their bounds.
    fixed: u16,
    /// The desired roll and pitch torques are so far outside the zonotope that the mixer's
    /// thrusts, which meet them, are outside the limits even up to their rounding tolerance
    /// ([`mix_margin`]): the mixer stops after its first solve and the saturation runs.
    pub(super) mix_outside: bool,
}

/// How far beyond [`nearest_edge`]'s margin the desired roll and pitch torques must lie (N m)
/// for thrusts that meet them to violate the limits by more than their rounding tolerance
/// (`within_limits` of [`super`]: [`crate::rotor::LIMIT_TOLERANCE`] times each upper limit).
///
/// Thrusts within f_i ∈ [f_min,i − t_i, f_max,i + t_i] reach at most Σ_i |n·A_i| t_i beyond the
/// edge normal to n, and |n·A_i| t_i ≤ (|x_i| + |y_i|) LIMIT_TOLERANCE γ_i f_max,i, whose sum is at
/// most LIMIT_TOLERANCE times the roll plus pitch authority. Twice that (for the rounding of the
/// mix) minus the margin already in the edge distances: negative in `f32` (√ε = 3.5·10⁻⁴ ≫ 10⁻⁶),
/// 2·10⁻⁶ − 1.5·10⁻⁸ times the authority in `f64`.
fn mix_margin<T: Real>(frame: &Multirotor<T>) -> T {
    let limit = T::lit(2.0 * crate::rotor::LIMIT_TOLERANCE) - super::rank_tolerance::<T>();
    limit * (frame.authority[0] + frame.authority[1])
}

impl<T: Real, const G: usize> Edge<T, G> {
    /// The thrusts, N.
    pub(super) fn thrusts(&self) -> PerRotor<T> {
        self.f.store()
    }
}

/// The desired roll and pitch torques against the edges of the roll/pitch zonotope
/// ([`nearest_edge`]).
#[derive(Clone, Copy)]
pub(super) struct Outside<T: Real, const G: usize> {
    /// d = (η_x, η_y) − c, N m.
    d: [T; 2],
    /// For every column j, |A_j| n_j·d (N m²).
    offset: V<T, G>,
    /// The working rotors j whose edge pair the demand is clearly outside of.
    pub(super) violated: u16,
}

/// For every column j at once: |A_j| n_j·d (2-D cross products of the columns with d), against
/// the airframe's |A_j| times the support of n_j plus the margin ([`edge_reach`]).
pub(super) fn outside<T: Real, const G: usize>(
    frame: &Multirotor<T>,
    rows: &Rows<T, G>,
    target: &[T; AXES],
) -> Outside<T, G> {
    let (roll, pitch) = (rows.r[0], rows.r[1]);
    let (lower, upper) = (V::load(&frame.lower), V::load(&frame.upper));
    let middle = lower.add(upper.sub(lower).scale(T::lit(0.5)));
    let d = [target[0] - roll.dot(middle), target[1] - pitch.dot(middle)];
    let offset = roll.scale(d[1]).sub(pitch.scale(d[0]));
    // (A NaN offset violates nothing.)
    let violated = offset.abs().gt(V::load(&frame.edge_reach)) & frame.on_bits;
    Outside { d, offset, violated }
}

/// Level 1 in closed form when the desired roll and pitch torques lie clearly outside the set
/// the thrust box can produce. That set is a zonotope: the centre c = Σ_i A_i m_i plus the
/// segments A_i [−h_i, h_i] (A_i = (y_i, −x_i) rotor i's roll/pitch column, m_i and h_i the
/// middle and half-width of its range). Its edges are normal to the columns: for the unit
/// normal n of column j, the edge on side σ = ±1 is where n·(p − c) = σ Σ_i |n·A_i| h_i. The
/// rotors whose column is not parallel to A_j are at the bound of sign σ n·A_i there, and those
/// parallel to it (the edge's group) sweep the edge. The closest point of the zonotope to the
/// desired torques is on the nearest edge whose side they violate.
///
/// On that edge every rotor outside the group is at its bound in every optimum of level 1 (its
/// multiplier is |d − p| |n·A_i| > 0), so it is fixed for the levels below. The group rotors
/// take the point at the same fraction of their ranges. At an end of the edge (a vertex of the
/// zonotope) or for a group of one rotor, that point is the only optimum (the edge leaves no
/// rotor free); for a group of two rotors, levels 2–4 on the segment they sweep are one clamp each
/// ([`segment`]), which is again the only optimum.
///
/// `None` (the active-set method runs level 1) unless roll and pitch are independent on the
/// working rotors (`roll_pitch_independent`) and the desired torques are outside every edge's line
/// by more than the rank tolerance times the roll and pitch authority.
#[cfg(test)]
pub(super) fn nearest_edge<T: Real, const G: usize>(
    frame: &Multirotor<T>,
    rows: &Rows<T, G>,
    target: &[T; AXES],
    roll_pitch_independent: bool,
) -> Option<Edge<T, G>> {
    if !roll_pitch_independent {
        return None;
    }
    edge_outside(frame, rows, target, &outside(frame, rows, target))
}

/// [`nearest_edge`] from the test of the desired torques against the edges ([`outside`], with the
/// same roll and pitch rows), taken once per allocation: `None` also when it found no violated
/// edge.
pub(super) fn edge_outside<T: Real, const G: usize>(
    frame: &Multirotor<T>,
    rows: &Rows<T, G>,
    target: &[T; AXES],
    outside: &Outside<T, G>,
) -> Option<Edge<T, G>> {
    let tolerance = super::rank_tolerance::<T>();
    let (roll, pitch) = (rows.r[0], rows.r[1]);
    let (lower, upper, working) = (V::load(&frame.lower), V::load(&frame.upper), frame.on_bits);
    let zero = V::zero();
    let half = upper.sub(lower).scale(T::lit(0.5));
    let Outside { d, offset, violated } = *outside;
    if violated == 0 {
        return None;
    }
    let norms = roll.mul(roll).add(pitch.mul(pitch));
    // The nearest point is on the edge whose line the demand violates by the largest distance
    // |n_j·d| − Σ_i |n_j·A_i| h_i: every edge's line bounds the distance from below, the
    // nearest edge's attains it, and at a vertex of the zonotope the largest is that of one of
    // its two edges (the directions from the vertex to the points it is nearest to lie between
    // their normals). (The margin in the airframe's distances is the same for every column.)
    // (The violated edges as lanes: `violated` without its working-rotor mask, which the
    // others do not need since their edge distance and offset are both 0.)
    let reach_j = V::load(&frame.edge_reach);
    let excess = offset.abs().sub(reach_j).div(norms.sqrt());
    let excess = offset.abs().select_gt(reach_j, excess, V::splat(-T::max_value().unwrap_or(T::one())));
    let largest = excess.max_entry();
    let j = excess.first_eq(largest)? % MAX_ROTORS;
    // Column j's unit direction a, |A_j| n_j·A_i for every rotor, and the rotors whose column
    // is parallel to A_j.
    let (a0, a1) = (roll.get(j), pitch.get(j));
    let w = pitch.scale(a0).sub(roll.scale(a1));
    let across = w.mul(w).sub(norms.scale(tolerance * tolerance * (a0 * a0 + a1 * a1)));
    let parallel = !across.gt_bits(T::zero()) & working;
    // The same as lanes: 1 on the working rotors outside the group, and on those in it.
    let on = V::load(&frame.on);
    let others_on = across.select_gt(zero, on, zero);
    let parallel_on = on.sub(others_on);
    let length = (a0 * a0 + a1 * a1).sqrt_hw();
    let (u0, u1) = (a0 / length, a1 / length);
    let sigma = if offset.get(j) > T::zero() { T::one() } else { -T::one() };
    // The middle of the edge relative to c: Σ_{i outside the group} sign(σ n·A_i) h_i A_i.
    let signs = w.scale(sigma).select_gt(zero, V::splat(T::one()), V::splat(-T::one()));
    let sh = signs.mul(half).mul(others_on);
    let e = [d[0] - roll.dot(sh), d[1] - pitch.dot(sh)];
    let reach = roll.scale(u0).add(pitch.scale(u1)).mul(parallel_on).abs().dot(half);
    let t = crate::scalar::clamp(u0 * e[0] + u1 * e[1], -reach, reach);
    // The group at the same fraction τ of their ranges, from the end of the edge where
    // a·A_i f_i is least.
    let tau = if reach > T::zero() {
        crate::scalar::clamp((t + reach) / (reach + reach), T::zero(), T::one())
    } else {
        T::lit(0.5)
    };
    let along = roll.scale(u0).add(pitch.scale(u1));
    let width = upper.sub(lower).scale(tau);
    let group = along.select_gt(zero, lower.add(width), upper.sub(width));
    let others = working & !parallel;
    let at_upper = w.scale(sigma).gt_bits(T::zero()) & others;
    // (On the rotors outside the group, which alone take it, `fixed` is at the bounds of
    // `at_upper`.)
    let fixed = w.scale(sigma).select_gt(zero, upper, lower);
    let f = others_on.select_gt(zero, fixed, group).clamp(lower, upper);
    let mix_outside = largest > mix_margin(frame);
    let mut edge = Edge { f, at_upper, free: 0, fixed: others, mix_outside };
    let end = tau <= T::zero() || tau >= T::one();
    // (Bit tricks rather than counts: x86-64 has no population count in its baseline.)
    let beyond_first = parallel & parallel.wrapping_sub(1);
    if end || beyond_first == 0 {
        return Some(edge);
    }
    if beyond_first & beyond_first.wrapping_sub(1) == 0 {
        edge.f = segment(rows, target, f, (lower, upper), parallel, along);
        return Some(edge);
    }
    edge.free = parallel;
    Some(edge)
}

/// Levels 2–4 when level 1 left two rotors a, b free on an edge of the roll/pitch zonotope
/// ([`nearest_edge`]) and fixed the others (thrusts `f`, limits `bounds`): the optimum of level 1 is then the
/// segment f + t v, v = (β_b, −β_a) / |β| on rotors a and b (β_i = `along` at rotor i, their
/// columns being β_i times the edge's direction), with t in the range the two rotors' limits
/// allow. Each level is one-dimensional along it: the collective thrust, if its row is
/// independent of the roll and pitch rows on a and b (its slope along v above the rank
/// tolerance times the row's reference norm), decides t; else the yaw torque, if its row is;
/// else the least thrust spread. Either way t is the level's optimum clamped to its range, a
/// single point: the thrusts returned.
fn segment<T: Real, const G: usize>(
    rows: &Rows<T, G>,
    target: &[T; AXES],
    f: V<T, G>,
    bounds: (V<T, G>, V<T, G>),
    pair: u16,
    along: V<T, G>,
) -> V<T, G> {
    let a = pair.trailing_zeros() as usize % MAX_ROTORS;
    let b = (pair & pair.wrapping_sub(1)).trailing_zeros() as usize % MAX_ROTORS;
    let betas = along.store();
    let (beta_a, beta_b) = (betas[a], betas[b]);
    let length = (beta_a * beta_a + beta_b * beta_b).sqrt_hw();
    let v = [beta_b / length, -beta_a / length];
    let (start, mut f) = (f, f.store());
    let (lower, upper) = (bounds.0.store(), bounds.1.store());
    let (mut first, mut last) = (-T::max_value().unwrap_or(T::one()), T::max_value().unwrap_or(T::one()));
    for (vk, i) in v.into_iter().zip([a, b]) {
        let i = i % MAX_ROTORS;
        if vk != T::zero() {
            let (p, q) = ((lower[i] - f[i]) / vk, (upper[i] - f[i]) / vk);
            let (p, q) = if vk > T::zero() { (p, q) } else { (q, p) };
            first = max(first, p);
            last = crate::scalar::min(last, q);
        }
    }
    let tolerance = super::rank_tolerance::<T>();
    let slope = |k: usize| {
        let row = rows.row(k).store();
        row[a] * v[0] + row[b] * v[1]
    };
    let independent = |k: usize, s: T| s.abs() > tolerance * rows.reference[k % AXES].sqrt_hw();
    let (thrust, yaw) = (slope(2), slope(3));
    let t = if independent(2, thrust) {
        (target[2] - rows.dot(2, start)) / thrust
    } else if independent(3, yaw) {
        (target[3] - rows.dot(3, start)) / yaw
    } else {
        -(f[a] * v[0] + f[b] * v[1])
    };
    let t = crate::scalar::clamp(t, first, last);
    for (vk, i) in v.into_iter().zip([a, b]) {
        let i = i % MAX_ROTORS;
        f[i] = crate::scalar::clamp(f[i] + t * vk, lower[i], upper[i]);
    }
    V::load(&f)
}

/// The prioritized saturation: levels 1–4 by a primal active-set method. Rotors not free are at a
/// bound (`at_upper` says which); every iterate is within the limits.
pub(super) struct Levels<'a, T: Real, const G: usize> {
    frame: &'a Multirotor<T>,
    rows: &'a Rows<T, G>,
    f: V<T, G>,
    lower: V<T, G>,
    upper: V<T, G>,
    /// Bit sets over the rotors: working, free, at the upper bound (the others not free at the
    /// lower one).
    working: u16,
    free: u16,
    at_upper: u16,
    /// The face the method is on: the basis of the kept rows (its first `kept` vectors), then of
    /// the objective rows, on the free rotors.
    basis: Basis<T, G>,
    kept: usize,
    /// `false` when the free rotors changed since the basis was built.
    current: bool,
    budget: u8,
    used: u8,
    /// Steps shorter than this (max norm, N) count as zero.
    step_tolerance: T,
    /// Each axis' authority (set when the active-set method runs).
    authority: [T; AXES],
    /// `rank[k]`: how many of rows `0..k` are independent on all working rotors, when `ranked`
    /// (rotors fixed for the levels below leave the working ones and make it stale: it can then
    /// only be too high, and [`Levels::restore_rank`] lowers it where a kept row turns out to be
    /// dependent on every working rotor).
    rank: [usize; AXES + 1],
    ranked: bool,
    /// The first level to run: 0, 2 after [`Levels::start_on_edge`], or 3 after
    /// [`Levels::start_at_yaw`].
    first: usize,
}

/// The least p_b of [`Levels::yaw_step_without`] (1 minus the share of rotor b in the roll, pitch
/// and thrust rows' basis), below which the face's basis is built instead.
const MIN_PIVOT: f64 = 1.0 / 16.0;

/// Tolerances of the active-set method in units of rounding: a step below `PRECISION` ε times the
/// largest thrust limit is zero, and so is a Lagrange multiplier below `PRECISION` ε times its scale.
const PRECISION: f64 = 1e3;

impl<'a, T: Real, const G: usize> Levels<'a, T, G> {
    /// Starts from `thrusts` clipped to the limits; clipped rotors start at their bound. `independent`
    /// says which rows are independent on the working rotors (the mixer's rank-revealing solve).
    pub(super) fn new(
        frame: &'a Multirotor<T>,
        rows: &'a Rows<T, G>,
        thrusts: &PerRotor<T>,
        independent: [bool; AXES],
        budget: u8,
    ) -> Self {
        let (lower, upper) = (V::load(&frame.lower), V::load(&frame.upper));
        let thrusts = V::load(thrusts);
        let working = frame.on_bits;
        // A NaN thrust (never expected) starts at the lower bound; free are the rotors within
        // their limits.
        let f = thrusts.clamp(lower, upper);
        let (free, at_upper) = (f.eq(thrusts) & working, thrusts.gt(upper) & working);
        let largest = upper.max_entry();
        let mut rank = [0; AXES + 1];
        for k in 0..AXES {
            rank[k + 1] = rank[k] + independent[k] as usize;
        }
        let eps = T::default_epsilon() * T::lit(PRECISION);
        Self {
            frame,
            rows,
            f,
            lower,
            upper,
            working,
            free,
            at_upper,
            basis: Basis::empty(V::zero()),
            kept: 0,
            current: false,
            budget,
            used: 0,
            step_tolerance: eps * largest,
            authority: [T::zero(); AXES],
            rank,
            ranked: true,
            first: 0,
        }
    }

    /// Starts at level 3 from `kept`, thrusts within the limits that meet the roll, pitch and
    /// collective thrust rows exactly (an optimum of levels 1 and 2, whose objectives are zero
    /// there), with every working rotor free. Nothing changes unless those rows are independent
    /// on the working rotors.
    ///
    /// `mix` is the minimum-norm solution of all four rows on the working rotors: `mix − kept` is
    /// level 3's first step (the least-squares step of the yaw row with the other three kept, on
    /// every working rotor), taken here as one iteration without building that face's basis.
    /// Where a rotor blocks it, the next step is taken the same way ([`Levels::yaw_step_without`]).
    pub(super) fn start_at_yaw(&mut self, kept: V<T, G>, mix: V<T, G>, target: &[T; AXES]) {
        if self.rank[3] < 3 {
            return;
        }
        self.f = kept;
        self.free = self.working;
        self.at_upper = 0;
        self.current = false;
        self.first = 3;
        let step = mix.sub(kept).mul(V::from_bits(self.working));
        if step.max_abs() > self.step_tolerance {
            self.used += 1;
            let free = self.free;
            if self.advance(step, T::one()) {
                let b = (free & !self.free).trailing_zeros() as usize % MAX_ROTORS;
                if self.frame.yaw_without >> b & 1 != 0 {
                    self.yaw_step_without(step, b, target);
                }
            }
        }
    }

    /// Level 3's step on the face with every working rotor free but `b` (at its bound), after the
    /// first step `d0` (the mix minus the kept thrusts) blocked there, without that face's basis:
    /// the step the level would take first (its least-squares step of the yaw row y with the
    /// roll, pitch and thrust rows kept), taken as one iteration.
    ///
    /// With P the projector onto the thrust changes on the working rotors that keep those three
    /// rows (from the airframe's orthonormal basis q_j of them, `FixedBasis`), d0 is a multiple of
    /// P y, and fixing rotor b as well projects with P' = P − p pᵀ / p_b, p = P e_b
    /// (= e_b − Σ_j q_j,b q_j, with p_b = 1 − Σ_j q_j,b²). So P' y is a multiple of
    /// u = d0 − p d0_b / p_b, and the step is u (y_des − y·f) / (y·u).
    ///
    /// Nothing is done (the level then builds the face's basis as it would) unless the three rows
    /// and the yaw row stay clearly independent on the face: p_b at least [`MIN_PIVOT`], every
    /// row's coordinate along its own basis vector (at least √p_b times what it is on every
    /// working rotor) above twice the rank tolerance times its reference norm, and
    /// |P' y|² = (y·u)(y·d0) / |d0|² above four times the square of that for the yaw row.
    ///
    /// (Out of line: it runs on some of the allocations that start at level 3 only.)
    #[inline(never)]
    fn yaw_step_without(&mut self, d0: V<T, G>, b: usize, target: &[T; AXES]) {
        if let Some(step) = self.yaw_step(d0, b, target) {
            if step.max_abs() > self.step_tolerance {
                self.used += 1;
                self.advance(step, T::one());
            }
        }
    }

    /// The step of [`Levels::yaw_step_without`], `None` where it does not apply.
    fn yaw_step(&self, d0: V<T, G>, b: usize, target: &[T; AXES]) -> Option<V<T, G>> {
        let b = b % MAX_ROTORS;
        let fixed = &self.frame.fixed;
        let mut p = V::from_bits(1 << b);
        let mut pivot = T::one();
        for q in &fixed.q {
            let q = V::<T, G>::load(q);
            let at = q.get(b);
            p = p.axpy(-at, q);
            pivot -= at * at;
        }
        let tolerance = super::rank_tolerance::<T>();
        let twice = tolerance + tolerance;
        let floor = pivot.sqrt_hw();
        let clear = (0..3).all(|k| fixed.l[k][k] * floor > twice * self.rows.reference[k].sqrt_hw());
        let independent = pivot >= T::lit(MIN_PIVOT) && clear;
        if !independent {
            return None;
        }
        let u = d0.sub(p.scale(d0.get(b) / pivot)).mul(V::from_bits(self.free));
        // (Where the yaw row is dependent on the face, u is rounding.)
        let rounding = T::default_epsilon() * T::lit(PRECISION) * d0.max_abs() / pivot;
        if u.max_abs() <= rounding {
            return None;
        }
        let y = self.rows.row(3);
        let (yu, yd, dd) = (y.dot(u), y.dot(d0), d0.dot(d0));
        let yaw_independent = yu * yd > twice * twice * self.rows.reference[3] * dd;
        yaw_independent.then(|| u.scale((target[3] - y.dot(self.f)) / yu))
    }

    /// Starts at level 2 on the edge of the roll/pitch zonotope that [`nearest_edge`] found when
    /// its optimum of level 1 is not a single point: the edge's thrusts, its group free and the
    /// other rotors fixed at their bounds for the levels below. The closed form counts as one
    /// iteration.
    pub(super) fn start_on_edge(&mut self, edge: &Edge<T, G>) {
        self.f = edge.f;
        self.at_upper = edge.at_upper;
        self.free = edge.free;
        self.fix(edge.fixed);
        self.current = false;
        self.first = 2;
        self.used += 1;
    }

    /// Runs levels 1–4 for `target` (row order: η_x, η_y, F, η_z); `false` when the budget ran out.
    pub(super) fn run(&mut self, target: &[T; AXES]) -> bool {
        // Each level with its row indices as constants (no index check survives).
        let mut outcome = Outcome::Optimal;
        // The scales of the active-set method's tolerances (not needed by the closed forms).
        self.authority = self.frame.authority::<G>(&self.rows.kappa);
        if self.first == 0 {
            outcome = self.level(0, Objective::Rows { first: 0, count: 2 }, target);
        }
        if self.first <= 2 && outcome == Outcome::Optimal {
            outcome = self.level(2, Objective::Rows { first: 2, count: 1 }, target);
        }
        if outcome == Outcome::Optimal {
            outcome = self.level(3, Objective::Rows { first: 3, count: 1 }, target);
        }
        if outcome == Outcome::Optimal {
            outcome = self.level(4, Objective::MinimumNorm, target);
        }
        // A unique optimum of a level is what the levels below would return.
        outcome != Outcome::OutOfBudget
    }

    /// The thrusts, N.
    pub(super) fn thrusts(&self) -> PerRotor<T> {
        self.f.store()
    }

    /// Active-set iterations run.
    pub(super) fn iterations(&self) -> u8 {
        self.used
    }

    /// Rebuilds the face's basis: the kept rows `0..kept`, then the objective rows, on the free
    /// rotors.
    fn refresh(&mut self, kept: usize, objective_rows: core::ops::Range<usize>) {
        let rows = self.rows;
        self.current = true;
        self.basis.reset(V::from_bits(self.free));
        for k in 0..kept {
            self.basis.push(rows, k);
        }
        self.kept = self.basis.count;
        for k in objective_rows {
            self.basis.push(rows, k);
        }
    }

    /// For each rotor, the squared norm of kept row k's residual (its part outside the basis of
    /// the kept rows on the free rotors) on the free rotors and that rotor, taken at that rotor:
    /// ρ_i² / (1 + |v|²) with v = (q_j,i)_j (see [`Levels::release`]).
    fn residual_at(&self, k: usize, share: V<T, G>) -> V<T, G> {
        let k = k % AXES;
        let mut residual = self.rows.row(k);
        for (q, &l) in self.basis.q.iter().zip(&self.basis.l[k]).take(self.kept) {
            residual = residual.axpy(-l, *q);
        }
        residual.mul(residual).div(share)
    }

    /// 1 + Σ_j q_j,i² for each rotor i, over the basis of the kept rows.
    fn share(&self) -> V<T, G> {
        let mut s = V::splat(T::one());
        for (j, q) in self.basis.q.iter().enumerate() {
            if j < self.kept {
                s = s.add(q.mul(*q));
            }
        }
        s
    }

    /// Makes the kept rows independent on the free rotors again when the previous level left them
    /// dependent (its objective row met on a face too small for it): frees, one at a time, the
    /// bound rotor at which the first dependent kept row's residual is largest, until the kept
    /// rows have their rank on all working rotors. The freed rotors stay at their bound: the bounds
    /// left in the working set and the kept rows are then independent and imply the freed ones.
    /// `false` when no rotor can restore the rank.
    ///
    /// With stale ranks (not `ranked`), a dependent kept row whose residual vanishes (up to the
    /// rank tolerance) at every bound working rotor as well is dependent on all working rotors:
    /// its rank is lowered instead of orthonormalizing the rows on the working rotors again.
    fn restore_rank(&mut self, kept: usize, objective_rows: core::ops::Range<usize>) -> bool {
        // The kept rows have their rank on the free rotors when those are all the working ones
        // (or when their rank there is that of all working rotors, which it cannot exceed).
        if self.working & !self.free == 0 || self.kept == self.rank[kept % (AXES + 1)] {
            return true;
        }
        let limit_scale = super::rank_tolerance::<T>() * super::rank_tolerance::<T>();
        for _ in 0..AXES {
            if self.kept == self.rank[kept % (AXES + 1)] {
                return true;
            }
            let Some(k) = (0..kept.min(AXES)).find(|&k| !self.basis.independent[k] && self.rank[k + 1] > self.rank[k])
            else {
                return false;
            };
            let bound = V::from_bits(self.working & !self.free);
            let squared = self.residual_at(k, self.share()).mul(bound);
            let largest = squared.max_entry();
            // (A NaN residual restores nothing.)
            let restores = largest > limit_scale * self.rows.reference[k];
            if !restores {
                if self.ranked {
                    return false;
                }
                // The ranks are stale (rotors were fixed since they were taken): row k is
                // dependent on the free rotors, and its residual against the rows above it vanishes
                // at every working rotor at a bound too, so it is dependent on all the working
                // rotors. It counts as such from here on.
                for r in self.rank.iter_mut().skip(k + 1) {
                    *r = r.saturating_sub(1);
                }
                continue;
            }
            let Some(i) = squared.first_eq(largest) else { return false };
            self.free |= 1 << (i % MAX_ROTORS);
            self.refresh(kept, objective_rows.clone());
        }
        self.kept == self.rank[kept % (AXES + 1)]
    }

    /// One level: the objective with rows `0..kept` held at their current values, until it is
    /// optimal (KKT conditions up to the tolerances) or the budget runs out ([`Outcome`]).
    ///
    /// The level starts on the previous level's face (the rotors it left at a bound stay there),
    /// with the kept rows made independent on the free rotors ([`Levels::restore_rank`]), so that
    /// the kept rows and the bounds of the working set are linearly independent constraints; if
    /// that fails, with every rotor free (those at a bound are fixed again as soon as a step would
    /// take them out). Either way the constraints stay independent during the level (a blocking
    /// bound's normal is never in their span), which makes the one-rotor-at-a-time test of
    /// `release` the exact KKT test.
    fn level(&mut self, kept: usize, objective: Objective, target: &[T; AXES]) -> Outcome {
        let objective_rows = match objective {
            Objective::Rows { first, count } => first..first + count,
            Objective::MinimumNorm => kept..kept,
        };
        if self.basis.rows == kept && self.current {
            // The previous level ended on this face: its basis holds the kept rows already.
            self.kept = self.basis.count;
            for k in objective_rows.clone() {
                self.basis.push(self.rows, k);
            }
        } else {
            self.refresh(kept, objective_rows.clone());
        }
        if !self.restore_rank(kept, objective_rows.clone()) && self.free != self.working {
            self.free = self.working;
            self.refresh(kept, objective_rows.clone());
        }
        // After a full (unblocked) least-squares step the point is the face's optimum: recomputing
        // the step there would only chase rounding.
        let mut face_optimum = false;
        loop {
            if self.used >= self.budget {
                return Outcome::OutOfBudget;
            }
            self.used += 1;
            if !face_optimum {
                let step = self.step(objective, objective_rows.clone(), target);
                if step.max_abs() > self.step_tolerance {
                    let blocked = self.advance(step, T::one());
                    if blocked {
                        self.refresh(kept, objective_rows.clone());
                    }
                    face_optimum = !blocked;
                    continue;
                }
            }
            // At the optimum of this face. An objective met exactly is the level's optimum (every
            // multiplier is zero), without the KKT test.
            if self.met(objective, objective_rows.clone(), target) {
                return Outcome::Optimal;
            }
            // Else leave the bound along which the objective falls most.
            match self.release(kept, objective, objective_rows.clone(), target) {
                Release::Released => {}
                Release::Optimal { clear } => {
                    if !matches!(objective, Objective::Rows { .. }) {
                        return Outcome::Optimal;
                    }
                    let bound = self.working & !self.free;
                    if clear == bound && self.basis.count == self.free.count_ones() as usize {
                        return Outcome::Unique;
                    }
                    if clear != 0 {
                        self.fix(clear);
                    }
                    return Outcome::Optimal;
                }
            }
            self.refresh(kept, objective_rows.clone());
            face_optimum = false;
        }
    }

    /// The step to the optimum of the current face: the objective on the free rotors with the kept
    /// rows unchanged.
    fn step(&self, objective: Objective, objective_rows: core::ops::Range<usize>, target: &[T; AXES]) -> V<T, G> {
        let basis = &self.basis;
        match objective {
            Objective::Rows { .. } => {
                let mut residual = [T::zero(); AXES];
                for k in objective_rows.clone() {
                    residual[k % AXES] = target[k % AXES] - self.rows.dot(k, self.f);
                }
                let l = &basis.l;
                let j = self.kept % AXES;
                // The objective's basis vectors times their coordinates y_j (the terms of
                // `Basis::combine` from the first objective vector on, one or two of them).
                let step = match basis.count - self.kept {
                    0 => return V::zero(),
                    1 => {
                        let (num, den) = objective_rows.map(|k| k % AXES).fold((T::zero(), T::zero()), |(a, b), k| {
                            (a + l[k][j] * residual[k], b + l[k][j] * l[k][j])
                        });
                        basis.q[j].scale(num / den)
                    }
                    _ => {
                        // Two objective rows, both independent: the 2×2 lower-triangular system.
                        let (a, b, j1) =
                            (objective_rows.start % AXES, (objective_rows.start + 1) % AXES, (j + 1) % AXES);
                        let y = residual[a] / l[a][j];
                        let y1 = (residual[b] - l[b][j] * y) / l[b][j1];
                        basis.q[j].scale(y).axpy(y1, basis.q[j1])
                    }
                };
                step.mul(basis.mask)
            }
            // −(f minus its part along the kept rows) on the free rotors.
            Objective::MinimumNorm => basis.project(self.f, self.kept).sub(self.f).mul(basis.mask),
        }
    }

    /// The KKT test at a face's optimum, and the step off a bound where it fails. For each rotor i
    /// at a bound, d is the least-norm direction that moves it off the bound by one unit (times
    /// 1 − its share of the kept rows) with the kept rows unchanged, and g·d the objective's slope
    /// along it. If the most negative slope is below the tolerance, the rotor is freed and f moves
    /// along d to the objective's minimum on that line or the first blocking limit, and `true` is
    /// returned; else the level is optimal (`false`).
    ///
    /// All from the face's basis Q of the kept rows on the free rotors F (no factorization per
    /// rotor): with v = (q_j,i)_j the basis at rotor i, the basis on F ∪ {i} has the Gram matrix
    /// I + v vᵀ, so d = σ (e_i − Σ_j v_j q_j|F) / (1 + |v|²) (σ = +1 off a lower bound, −1 off an
    /// upper one) and g·d = σ μ_i / (1 + |v|²), where μ_i = g_i − Σ_j v_j (q_j · g)_F is rotor i's
    /// Lagrange multiplier. A kept row dependent on F whose residual at rotor i is above the rank
    /// tolerance would become independent on F ∪ {i}: then d = 0 and rotor i is no candidate.
    ///
    /// Moving along d rather than taking the next least-squares step keeps the method from cycling
    /// where the objective is only semidefinite (the least-norm step may not move the freed rotor
    /// off its bound); a release lowers the objective unless another rotor blocks it at once (a
    /// free rotor already at its bound, such as one [`Levels::restore_rank`] freed).
    fn release(
        &mut self,
        kept: usize,
        objective: Objective,
        objective_rows: core::ops::Range<usize>,
        target: &[T; AXES],
    ) -> Release {
        let bound = self.working & !self.free;
        let mut candidates = bound;
        if candidates == 0 {
            return Release::Optimal { clear: 0 };
        }
        let (gradient, scale) = self.gradient(objective, objective_rows.clone(), target);
        let share = self.share();
        // σ_i: −1 at an upper bound, +1 at a lower one.
        let sigma = V::splat(T::one()).sub(V::from_bits(self.at_upper).scale(T::lit(2.0)));
        let slopes = gradient.sub(self.basis.project(gradient, self.kept)).div(share).mul(sigma);
        let tolerance = super::rank_tolerance::<T>();
        for k in 0..kept.min(AXES) {
            if self.basis.independent[k] || self.rows.reference[k] <= T::zero() {
                continue;
            }
            let limit = tolerance * tolerance * self.rows.reference[k];
            candidates &= !self.residual_at(k, share).gt_bits(limit);
        }
        let slopes =
            V::from_bits(candidates).select_gt(V::zero(), slopes, V::splat(T::max_value().unwrap_or(T::one())));
        let steepest = slopes.min_entry();
        let descends = steepest < -(T::default_epsilon() * T::lit(PRECISION) * scale);
        if !descends {
            // The multipliers are the level's only when every rotor at a bound was a candidate.
            let clear = if candidates == bound { slopes.gt_bits(tolerance * scale) & bound } else { 0 };
            return Release::Optimal { clear };
        }
        let Some(i) = slopes.first_eq(steepest) else { return Release::Optimal { clear: 0 } };
        let i = i % MAX_ROTORS;
        let mut w = V::zero();
        let mut norm = T::one();
        for q in self.basis.q.iter().take(self.kept) {
            let v = q.get(i);
            w = w.axpy(-v, *q);
            norm += v * v;
        }
        let sigma = if self.at_upper >> i & 1 != 0 { -T::one() } else { T::one() };
        let d = w.mul(self.basis.mask).add(V::from_bits(1 << i)).scale(sigma / norm);
        let curvature = match objective {
            Objective::Rows { .. } => objective_rows.fold(T::zero(), |acc, k| {
                let v = self.rows.dot(k, d);
                acc + v * v
            }),
            Objective::MinimumNorm => d.dot(d),
        };
        let alpha = if curvature > T::zero() { -steepest / curvature } else { T::max_value().unwrap_or(T::one()) };
        self.free |= 1 << i;
        self.current = false;
        self.advance(d, alpha);
        Release::Released
    }

    /// Keeps the rotors of `clear` (at a bound) where they are for the levels below: they leave the
    /// working rotors, and the ranks of the rows are taken again on the rotors left.
    fn fix(&mut self, clear: u16) {
        self.working &= !clear;
        self.ranked = false;
    }

    /// `true` when every objective row is met up to a residual at which [`Levels::release`]
    /// could find no descent (a quarter of its tolerance, relative to the axis' authority).
    fn met(&self, objective: Objective, objective_rows: core::ops::Range<usize>, target: &[T; AXES]) -> bool {
        if matches!(objective, Objective::MinimumNorm) {
            return false;
        }
        let tolerance = T::default_epsilon() * T::lit(PRECISION * 0.25);
        objective_rows.map(|k| k % AXES).all(|k| {
            let r = self.rows.dot(k, self.f) - target[k];
            r.abs() <= tolerance * self.authority[k]
        })
    }

    /// The objective's gradient (at every rotor) and the scale of its entries for the tolerance.
    fn gradient(
        &self,
        objective: Objective,
        objective_rows: core::ops::Range<usize>,
        target: &[T; AXES],
    ) -> (V<T, G>, T) {
        match objective {
            Objective::MinimumNorm => (self.f, self.step_tolerance / (T::default_epsilon() * T::lit(PRECISION))),
            Objective::Rows { .. } => {
                let mut g = V::zero();
                let mut scale = T::zero();
                for k in objective_rows.map(|k| k % AXES) {
                    let r = self.rows.dot(k, self.f) - target[k];
                    // (The row's largest entry in magnitude, taken only here.)
                    scale += self.rows.row(k).max_abs() * (r.abs() + self.authority[k]);
                    g = g.axpy(r, self.rows.row(k));
                }
                (g, scale)
            }
        }
    }

    /// Moves along `step` (0 on the rotors that are not free) as far as the limits allow (at most
    /// `longest` times the step); a rotor that blocks the step is fixed at its bound (`true` when
    /// one did). The first rotor (lowest index) of the shortest room blocks.
    fn advance(&mut self, step: V<T, G>, longest: T) -> bool {
        let zero = V::zero();
        let bound = step.select_gt(zero, self.upper, self.lower);
        let room = bound.sub(self.f).div(step);
        let room = step.abs().select_gt(zero, room, V::splat(T::max_value().unwrap_or(T::one())));
        let shortest = room.min_entry();
        let blocking = if shortest < longest { room.first_eq(shortest) } else { None };
        let alpha = if blocking.is_some() { max(shortest, T::zero()) } else { longest };
        self.f = self.f.axpy(alpha, step).clamp(self.lower, self.upper);
        let Some(i) = blocking else { return false };
        // The blocking rotor exactly at its bound.
        let i = i % MAX_ROTORS;
        let upper = step.get(i) > T::zero();
        let at = V::from_bits(1 << i);
        self.f = at.select_gt(zero, V::splat(bound.get(i)), self.f);
        self.free &= !(1 << i);
        self.at_upper = (self.at_upper & !(1 << i)) | ((upper as u16) << i);
        self.current = false;
        true
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::multirotor::Preset;
    use proptest::prelude::*;

    /// Every preset with every single failure and every opposite pair failed, reference rotor.
    fn frames() -> std::vec::Vec<Multirotor<f64>> {
        let model = crate::reference::paper_rotor_model::<f64>().unwrap();
        let mut out = std::vec![];
        for preset in Preset::ALL {
            let healthy = Multirotor::preset(preset, 0.17, model).unwrap();
            let n = healthy.len();
            out.push(healthy);
            for i in 0..n {
                let mut f = healthy;
                f.set_failed(i, true).unwrap();
                out.push(f);
                for j in i + 1..n {
                    let (a, b) = (healthy.position(i).unwrap(), healthy.position(j).unwrap());
                    if (a[0] + b[0]).hypot(a[1] + b[1]) < 1e-9 {
                        let mut f = f;
                        f.set_failed(j, true).unwrap();
                        out.push(f);
                    }
                }
            }
        }
        out
    }

    /// Levels 1–4 from `start` (clipped), with or without the closed forms; with `at_yaw`, from
    /// level 3 at the minimum-norm thrusts of the roll, pitch and collective thrust rows when those
    /// are within the limits (`None` when they are not).
    fn levels(
        frame: &Multirotor<f64>,
        target: &[f64; AXES],
        start: &PerRotor<f64>,
        closed: bool,
        at_yaw: bool,
    ) -> Option<PerRotor<f64>> {
        let rows: Rows<f64> = Rows::new(frame, &frame.kappa(&[1.5; MAX_ROTORS]));
        let working = V::load(&frame.on);
        let basis = orthonormalize(&rows, AXES, working);
        let mut l = Levels::new(frame, &rows, start, basis.independent, 255);
        if closed {
            match nearest_edge(frame, &rows, target, l.rank[2] == 2) {
                Some(edge) if edge.free == 0 => return Some(edge.thrusts()),
                Some(edge) => l.start_on_edge(&edge),
                None => {}
            }
        }
        if at_yaw {
            let kept = orthonormalize(&rows, 3, working).solve(target);
            if !kept.all_within(V::load(&frame.lower), V::load(&frame.upper)) || l.rank[3] < 3 {
                return None;
            }
            l.start_at_yaw(kept, orthonormalize(&rows, AXES, working).solve(target), target);
            assert_eq!(l.first, 3);
        }
        assert!(l.run(target));
        Some(l.thrusts())
    }

    proptest! {
        #![proptest_config(ProptestConfig { cases: 64, ..ProptestConfig::default() })]

        /// The closed forms, and the start at level 3 where roll, pitch and thrust are met within
        /// the limits, give the active-set method's thrusts (levels 1–4 have one optimum, level
        /// 4's least thrust spread being strictly convex), from any start.
        #[test]
        fn closed_forms_agree_with_the_active_set_method(
            roll in -1.5f64..1.5, pitch in -1.5f64..1.5, yaw in -1.0f64..1.0, thrust in 0.0f64..1.2,
            start in proptest::collection::vec(0.0f64..3.0, MAX_ROTORS),
        ) {
            for frame in frames() {
                let target = demand(&frame, [roll, pitch, thrust, yaw]);
                let start: PerRotor<f64> = core::array::from_fn(|i| start[i]);
                let active = levels(&frame, &target, &start, false, false).unwrap();
                let closed = levels(&frame, &target, &start, true, false).unwrap();
                // Started at level 3 where roll, pitch and thrust can be met within the limits.
                let at_yaw = levels(&frame, &target, &start, false, true);
                for other in core::iter::once(closed).chain(at_yaw) {
                    agree(&other, &active, &target, &frame)?;
                }
            }
        }

        /// The start at level 3 where roll, pitch and thrust are met within the limits gives the
        /// active-set method's thrusts from the clipped mix, on demands of small roll and pitch
        /// and large yaw torques (the saturating hexa's typical case), where that start applies.
        #[test]
        fn starting_at_level_3_agrees_with_the_active_set_method(
            roll in -0.3f64..0.3, pitch in -0.3f64..0.3, yaw in -3.0f64..3.0, thrust in 0.2f64..0.8,
            start in proptest::collection::vec(0.0f64..3.0, MAX_ROTORS),
        ) {
            for frame in frames() {
                let target = demand(&frame, [roll, pitch, thrust, yaw]);
                let start: PerRotor<f64> = core::array::from_fn(|i| start[i]);
                if let Some(at_yaw) = levels(&frame, &target, &start, false, true) {
                    agree(&at_yaw, &levels(&frame, &target, &start, false, false).unwrap(), &target, &frame)?;
                }
            }
        }
    }

    proptest! {
        #![proptest_config(ProptestConfig { cases: 64, ..ProptestConfig::default() })]

        /// Level 3's step after the first step of its start blocked, taken without the face's
        /// basis (`Levels::yaw_step`), is the step the level takes from the rebuilt basis of that
        /// face, at any κ (thrusts `at`), wherever it applies; and it applies wherever the yaw row
        /// is clearly independent on that face.
        #[test]
        fn yaw_step_without_the_basis_is_the_levels_step(
            roll in -0.3f64..0.3, pitch in -0.3f64..0.3, yaw in -3.0f64..3.0, thrust in 0.2f64..0.8,
            at in proptest::collection::vec(0.6f64..2.8, MAX_ROTORS),
        ) {
            let at: PerRotor<f64> = core::array::from_fn(|i| at[i]);
            for frame in frames() {
                let target = demand(&frame, [roll, pitch, thrust, yaw]);
                let rows: Rows<f64> = Rows::new(&frame, &frame.kappa(&at));
                let working = V::load(&frame.on);
                let basis = orthonormalize(&rows, AXES, working);
                let kept = orthonormalize(&rows, 3, working).solve(&target);
                let (lower, upper) = (V::load(&frame.lower), V::load(&frame.upper));
                if basis.independent != [true; AXES] || !kept.all_within(lower, upper) {
                    continue;
                }
                let mut l = Levels::new(&frame, &rows, &kept.store(), basis.independent, 255);
                (l.f, l.free, l.at_upper) = (kept, l.working, 0);
                let d0 = basis.solve(&target).sub(kept).mul(V::from_bits(l.working));
                let free = l.free;
                if d0.max_abs() <= l.step_tolerance || !l.advance(d0, 1.0) {
                    continue;
                }
                let b = (free & !l.free).trailing_zeros() as usize;
                let shortcut = l.yaw_step(d0, b, &target);
                // Rotor b's share of the roll, pitch and thrust rows' basis on the working rotors.
                let share: f64 = frame.fixed.q.iter().map(|q| q[b] * q[b]).sum();
                l.refresh(3, 3..4);
                let yaw_independent = l.basis.count == AXES;
                let clearly = yaw_independent && l.basis.l[3][3] > 1e-3 * rows.reference[3].sqrt();
                let applies = clearly && 1.0 - share >= 2.0 * MIN_PIVOT;
                prop_assert!(shortcut.is_some() || !applies, "rotor {b}: not taken, {:?}", l.basis.l[3]);
                if let Some(shortcut) = shortcut {
                    prop_assert!(yaw_independent);
                    // Near a dependent yaw row both solve the same nearly singular system: the
                    // step is long and their rounding grows with the system's condition, which
                    // the step's length measures (an error of about ε κ |step|, κ ∝ |step|).
                    let step = l.step(Objective::Rows { first: 3, count: 1 }, 3..4, &target);
                    let tolerance = if clearly { 1e-9 } else { 1e-5 } * (1.0 + step.max_abs()).powi(2);
                    let (a, b) = (shortcut.store(), step.store());
                    prop_assert!(shortcut.sub(step).max_abs() <= tolerance, "{a:?} vs {b:?}");
                }
            }
        }
    }

    /// The demanded wrench (roll, pitch N m; thrust N; yaw N m) of scaled roll, pitch, thrust and
    /// yaw for a frame of N reference rotors (2.8 N full thrust, arm 0.17 m, κ 0.017 m).
    fn demand(frame: &Multirotor<f64>, [roll, pitch, thrust, yaw]: [f64; 4]) -> [f64; 4] {
        let n = frame.len() as f64;
        let torque = 0.17 * 2.8 * n / 4.0;
        [roll * torque, pitch * torque, thrust * 2.8 * n, yaw * 0.017 * 2.8 * n / 4.0]
    }

    /// The thrusts agree with the active-set method's up to 10⁻⁷ of the frame's largest thrust.
    fn agree(
        other: &PerRotor<f64>,
        active: &PerRotor<f64>,
        target: &[f64; AXES],
        frame: &Multirotor<f64>,
    ) -> Result<(), TestCaseError> {
        let n = frame.len() as f64;
        for i in 0..MAX_ROTORS {
            prop_assert!(
                (other[i] - active[i]).abs() <= 1e-7 * 2.8 * n,
                "rotor {i}: {other:?} vs {active:?}, target {target:?}, working {:?}",
                frame.on_bits
            );
        }
        Ok(())
    }
}
