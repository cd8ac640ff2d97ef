//! The hot-path form of κ(f) (eq. 5), built with the rotor model.
//!
//! Eq. (5) gives κ(f) = τ(u(f)) / f through the inverse of the thrust map: a square root for u(f)
//! (eq. 3 inverted) and a division, per rotor. The iterative mixer of section IV needs κ for four
//! rotors per iteration, and each iteration waits for the previous one, so on the hot path that
//! chain of square roots and divisions is what a control tick waits for. [`KappaFit`] replaces it
//! by polynomials in f fitted to eq. (5) when the model is built, with their maximum error over the
//! thrust range measured against eq. (5) and stated ([`KappaFit::max_error`]). Three forms, the
//! first that meets [`KAPPA_FIT_TOLERANCE`] is used:
//!
//! * **polynomial**: κ̃(f) = a0 + a1 f + … + a_d f^d, d ≤ 4, over the whole range (eq. 5f). With a
//!   linear thrust map and a quadratic τ(u), κ is exactly linear in f (d = 1): one multiply-add.
//! * **segmented**: one polynomial of degree 4 per interval, κ̃(f) = Σ a_jk (f − c_j)^k (eq. 5s),
//!   with intervals that shrink towards the singular point f_s below the range: the thrust map's
//!   vertex f* = k0 − k1² / (4 k2) (a quadratic map with k2 > 0), where u(f) has a square-root
//!   branch point, or else f = 0, where eq. (5) divides by zero. Each octave of f − f_s is one, two,
//!   four or eight intervals, and the interval of an f is read off the floating-point representation of
//!   f − f_s ([`Real::octave_key`]): no search, no logarithm. A map whose vertex lies just below the
//!   command range needs this (the reference rotor: f'(u_min) = 0.1 N, f* only 5 mN below f_min).
//! * **exact**: when neither meets the tolerance with at most [`KAPPA_FIT_MAX_SEGMENTS`] intervals
//!   (a command range that starts at the vertex itself), eq. (5) as it stands.
//!
//! All fitting is done in `f64` from the model's coefficients; the stated error is measured with
//! the fit evaluated in the model's own scalar type (so it includes that type's rounding) against
//! eq. (5) in `f64`, at 64 points per interval, and enlarged by a quarter plus two units of
//! rounding for the points in between. The exact form stays available as
//! [`super::RotorModel::kappa`]: it is the reference, and what the paper describes.

use super::{kappa_eq5, Quadratic};
use crate::scalar::{finite, max};
use crate::Real;
use nalgebra::ComplexField;

/// The largest relative error |κ̃(f) − κ(f)| / κ(f) over `[kappa_floor, f_max]` a fit may have to be
/// used (10⁻⁶, well below the iterative mixer's own yaw-torque error of a few 10⁻⁴).
pub const KAPPA_FIT_TOLERANCE: f64 = 1e-6;

/// The highest degree of a fitted polynomial.
pub const KAPPA_FIT_MAX_DEGREE: usize = 4;

/// The most intervals of a segmented fit.
pub const KAPPA_FIT_MAX_SEGMENTS: usize = 32;

/// Coefficients per polynomial.
pub(crate) const COEFFS: usize = KAPPA_FIT_MAX_DEGREE + 1;

/// Values per table row: the centre c_j and the coefficients a_j0 to a_j4.
pub(crate) const ROW: usize = COEFFS + 1;

/// Intervals per octave of the segmented fit: 2^0 to 2^3, the fewest that meet the tolerance (a
/// pole needs more than a square-root branch point).
const MAX_SUB_OCTAVE_BITS: u32 = 3;

/// Check points per interval (the whole-range polynomial is one interval checked 16 times as densely).
const CHECKS: usize = 64;

/// Chebyshev nodes per fit.
const NODES: usize = 16;

/// [`KappaFit::index`].
#[derive(Clone, Copy, Debug)]
pub(crate) struct SegmentIndex<T> {
    base: T,
    shift: u32,
    first: i32,
}

/// How the hot path evaluates κ(f).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum KappaForm {
    /// The constant-κ model: nothing to evaluate.
    Constant,
    /// One polynomial of this degree in f over the whole range (eq. 5f).
    Polynomial {
        /// Degree, 1 to [`KAPPA_FIT_MAX_DEGREE`].
        degree: u8,
    },
    /// Degree-4 polynomials on graded intervals (eq. 5s).
    Segmented {
        /// Number of intervals, at most [`KAPPA_FIT_MAX_SEGMENTS`].
        segments: u8,
        /// Intervals per octave of f − f_s: 1, 2, 4 or 8.
        per_octave: u8,
    },
    /// Eq. (5) itself (no fit met [`KAPPA_FIT_TOLERANCE`]).
    Exact,
}

/// The hot-path form of κ(f) of one rotor model and its stated maximum error (see the module
/// documentation). Built by [`super::RotorModel::new`]; evaluated by
/// [`super::RotorModel::fitted_kappa`] and [`super::RotorSet::kappa`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct KappaFit<T> {
    form: KappaForm,
    /// Row j: the centre c_j (N) and a_j0 to a_j4 of (f − c_j)^k (segmented); row 0 with centre 0
    /// holds a_k of f^k (polynomial).
    rows: [[T; ROW]; KAPPA_FIT_MAX_SEGMENTS],
    /// Segmented: the singular point f_s, N; the interval of f is numbered by the key of f − f_s.
    base: T,
    /// Segmented: the interval number of row 0 (which also takes every lower one).
    first: i32,
    /// Segmented: the last row.
    last: i32,
    /// Segmented: key shift, [`Real::OCTAVE_KEY_MANTISSA`] minus the sub-octave bits.
    shift: u32,
    /// The stated maximum relative error.
    max_error: T,
}

impl<T: Real> KappaFit<T> {
    /// The fit for a constant κ (nothing to fit; error 0).
    pub(crate) fn constant() -> Self {
        Self::empty(KappaForm::Constant, T::zero())
    }

    /// The hot-path form of κ(f) = τ(u(f)) / f for the thrust map `thrust` and the drag-torque
    /// polynomial `torque` over `[floor, f_max]` N: the first of the forms of the module
    /// documentation that meets [`KAPPA_FIT_TOLERANCE`].
    pub(crate) fn build(thrust: &Quadratic<T>, torque: &Quadratic<T>, floor: T, f_max: T) -> Self {
        let widen = |q: &Quadratic<T>| Quadratic::new(q.k2.to_f64(), q.k1.to_f64(), q.k0.to_f64());
        let (t, p) = (widen(thrust), widen(torque));
        let exact = |f: f64| kappa_eq5(&t, &p, f, Quadratic::increasing_root_fraction);
        let (a, b) = (floor.to_f64(), f_max.to_f64());
        (1..=KAPPA_FIT_MAX_DEGREE as u8)
            .find_map(|d| Self::polynomial(d, a, b, &exact))
            .or_else(|| (0..=MAX_SUB_OCTAVE_BITS).find_map(|s| Self::graded(s, &t, floor, f_max, &exact)))
            .unwrap_or_else(|| Self::empty(KappaForm::Exact, T::zero()))
    }

    /// The form in use.
    pub fn form(&self) -> KappaForm {
        self.form
    }

    /// The stated maximum relative error |κ̃(f) − κ(f)| / κ(f) of the fit against eq. (5) over the
    /// thrust range (0 for the constant and exact forms).
    pub fn max_error(&self) -> T {
        self.max_error
    }

    /// The whole-range polynomial's coefficients a_0..a_4 of f^k (eq. 5f).
    #[inline(always)]
    pub(crate) fn polynomial_coeffs(&self) -> [T; COEFFS] {
        core::array::from_fn(|k| self.rows[0][k + 1])
    }

    /// Eq. (5s) at a load-cell thrust `f` already clamped to the fitted range.
    #[inline(always)]
    pub(crate) fn segmented(&self, f: T) -> T {
        let row = self.row(f);
        horner_row::<T, KAPPA_FIT_MAX_DEGREE>(row, f - row[0])
    }

    /// The row of eq. (5s) for a load-cell thrust `f` already clamped to the fitted range.
    #[inline(always)]
    pub(crate) fn row(&self, f: T) -> &[T; ROW] {
        self.row_by(self.index(), f)
    }

    /// What [`KappaFit::row`] reads besides the rows: the singular point, the key shift and the
    /// interval number of row 0 (copied once per call where rows are looked up repeatedly).
    #[inline(always)]
    pub(crate) fn index(&self) -> SegmentIndex<T> {
        SegmentIndex { base: self.base, shift: self.shift, first: self.first }
    }

    /// [`KappaFit::row`] with this fit's [`KappaFit::index`] `ix`.
    #[inline(always)]
    pub(crate) fn row_by(&self, ix: SegmentIndex<T>, f: T) -> &[T; ROW] {
        // Within the fitted range the key is at most the last row's (the key grows with f); below
        // the first row it is clamped to it, and the upper clamp keeps any index in bounds (one
        // saturating instruction on ARM).
        let key = (f - ix.base).octave_key().wrapping_shr(ix.shift);
        &self.rows[key.wrapping_sub(ix.first).clamp(0, KAPPA_FIT_MAX_SEGMENTS as i32 - 1) as usize]
    }

    fn empty(form: KappaForm, max_error: T) -> Self {
        Self {
            form,
            rows: [[T::zero(); ROW]; KAPPA_FIT_MAX_SEGMENTS],
            base: T::zero(),
            first: 0,
            last: 0,
            shift: 0,
            max_error,
        }
    }

    /// Eq. (5f) of degree `d` on `[a, b]`, if it meets the tolerance.
    fn polynomial(d: u8, a: f64, b: f64, exact: &impl Fn(f64) -> f64) -> Option<Self> {
        let mut fit = Self::empty(KappaForm::Polynomial { degree: d }, T::zero());
        fit.rows[0] = row(0.0, chebyshev_fit(exact, a, b, d as usize, 0.0));
        let eval = |f: T| horner_row::<T, KAPPA_FIT_MAX_DEGREE>(&fit.rows[0], f);
        let error = worst_error(&eval, exact, a, b, 16 * CHECKS);
        fit.accept(error)
    }

    /// Eq. (5s) with `2^sub` intervals per octave of f − f_s on `[floor, f_max]`, if it meets the
    /// tolerance with at most [`KAPPA_FIT_MAX_SEGMENTS`] intervals.
    fn graded(sub: u32, thrust: &Quadratic<f64>, floor: T, f_max: T, exact: &impl Fn(f64) -> f64) -> Option<Self> {
        // The singular point: the vertex thrust of a convex map (below every thrust it produces),
        // else f = 0 (eq. 5 divides by f).
        let vertex = if thrust.k2 > 0.0 { thrust.k0 - thrust.k1 * thrust.k1 / (4.0 * thrust.k2) } else { 0.0 };
        let base = T::lit(max(vertex, 0.0));
        if base >= floor || !finite(base) {
            return None; // the range starts at the singular point: no graded table reaches it
        }
        let shift = T::OCTAVE_KEY_MANTISSA - sub;
        let key = |x: T| x.octave_key() >> shift;
        let (lowest, highest) = (key(floor - base), key(f_max - base));
        let first = lowest.max(highest - (KAPPA_FIT_MAX_SEGMENTS as i32 - 1));
        let mut fit = Self::empty(
            KappaForm::Segmented { segments: (highest - first + 1) as u8, per_octave: 1 << sub },
            T::zero(),
        );
        fit.base = base;
        fit.first = first;
        fit.last = highest - first;
        fit.shift = shift;
        let rows = (fit.last + 1) as usize;
        let starts: [f64; KAPPA_FIT_MAX_SEGMENTS + 1] =
            core::array::from_fn(|row| fit.row_start(row as i32, floor, f_max));
        let intervals = starts.windows(2).take(rows);
        for (lo_hi, r) in intervals.clone().zip(fit.rows.iter_mut()) {
            let centre = T::lit(0.5 * (lo_hi[0] + lo_hi[1])).to_f64();
            *r = row(centre, chebyshev_fit(exact, lo_hi[0], lo_hi[1], KAPPA_FIT_MAX_DEGREE, centre));
        }
        let segment = |f| fit.segmented(f);
        let error = intervals.fold(0.0, |e, lo_hi| max(e, worst_error(&segment, exact, lo_hi[0], lo_hi[1], CHECKS)));
        fit.accept(error)
    }

    /// Where row `row` starts, `f64`: row 0 (which also takes every interval below it) at
    /// `floor`, the row after the last at `f_max`.
    fn row_start(&self, row: i32, floor: T, f_max: T) -> f64 {
        match row {
            0 => floor.to_f64(),
            r if r > self.last => f_max.to_f64(),
            r => (self.base + T::from_octave_key((self.first + r) << self.shift)).to_f64(),
        }
    }

    /// The fit with its stated error, if that is within the tolerance: the measured worst error
    /// plus a quarter, plus two units of rounding of `T`.
    fn accept(mut self, measured: f64) -> Option<Self> {
        let stated = 1.25 * measured + 2.0 * T::default_epsilon().to_f64();
        (stated <= KAPPA_FIT_TOLERANCE).then(|| {
            self.max_error = T::lit(stated);
            self
        })
    }
}

/// A table row from a centre and the coefficients about it.
fn row<T: Real>(centre: f64, a: [f64; COEFFS]) -> [T; ROW] {
    core::array::from_fn(|k| T::lit(if k == 0 { centre } else { a[k - 1] }))
}

/// Σ row[k + 1] x^k for k ≤ `D` (Horner's scheme on a table row).
#[inline(always)]
pub(crate) fn horner_row<T: Real, const D: usize>(row: &[T; ROW], x: T) -> T {
    let mut acc = row[D + 1];
    let mut k = D;
    while k > 0 {
        k -= 1;
        acc = acc * x + row[k + 1];
    }
    acc
}

/// Σ a_k x^k for k ≤ `D` (Horner's scheme).
#[inline(always)]
pub(crate) fn horner<T: Real, const D: usize>(a: &[T; COEFFS], x: T) -> T {
    let mut acc = a[D];
    let mut k = D;
    while k > 0 {
        k -= 1;
        acc = acc * x + a[k];
    }
    acc
}

/// The worst relative error of `eval` (in `T`) against `exact` (in `f64`) at `n + 1` evenly spaced
/// points of `[a, b]` (NaN or an error at any point counts as infinite).
fn worst_error<T: Real>(eval: &impl Fn(T) -> T, exact: &impl Fn(f64) -> f64, a: f64, b: f64, n: usize) -> f64 {
    (0..=n).fold(0.0_f64, |worst, k| {
        let f = T::lit(a + (b - a) * k as f64 / n as f64);
        let (got, want) = (eval(f).to_f64(), exact(f.to_f64()));
        let e = ((got - want) / want).abs();
        if e.is_finite() {
            max(worst, e)
        } else {
            f64::INFINITY
        }
    })
}

/// The degree-`d` truncated Chebyshev series of `g` on `[a, b]` (from [`NODES`] nodes), as
/// coefficients of (f − c)^k.
fn chebyshev_fit(g: &impl Fn(f64) -> f64, a: f64, b: f64, d: usize, c: f64) -> [f64; COEFFS] {
    let angle = |j: usize, k: usize| core::f64::consts::PI * j as f64 * (k as f64 + 0.5) / NODES as f64;
    let y: [f64; NODES] = core::array::from_fn(|k| g(0.5 * (a + b) + 0.5 * (b - a) * ComplexField::cos(angle(1, k))));
    let cheb: [f64; COEFFS] = core::array::from_fn(|j| {
        let sum = (0..NODES).fold(0.0, |s, k| s + y[k] * ComplexField::cos(angle(j, k)));
        let c_j = 2.0 / NODES as f64 * sum;
        match j {
            0 => 0.5 * c_j,
            _ if j > d => 0.0,
            _ => c_j,
        }
    });
    // Σ c_j T_j(s) in powers of s (T_0 = 1, T_1 = s, T_2 = 2s² − 1, T_3 = 4s³ − 3s, T_4 = 8s⁴ − 8s² + 1).
    let s = [
        cheb[0] - cheb[2] + cheb[4],
        cheb[1] - 3.0 * cheb[3],
        2.0 * cheb[2] - 8.0 * cheb[4],
        4.0 * cheb[3],
        8.0 * cheb[4],
    ];
    // s = α (f − c) + β.
    let (alpha, beta) = (2.0 / (b - a), (2.0 * c - a - b) / (b - a));
    core::array::from_fn(|k| {
        (k..COEFFS).fold(0.0, |sum, m| sum + s[m] * binomial(m, k) * powi(alpha, k) * powi(beta, m - k))
    })
}

fn binomial(n: usize, k: usize) -> f64 {
    (0..k).fold(1.0, |b, i| b * (n - i) as f64 / (i + 1) as f64)
}

fn powi(x: f64, n: usize) -> f64 {
    (0..n).fold(1.0, |p, _| p * x)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rotor::{DragTorqueMap, RotorModel, RotorSet};

    fn model<T: Real>(thrust: [f64; 3], torque: [f64; 3], u: (f64, f64)) -> Result<RotorModel<T>, crate::Error> {
        let q = |k: [f64; 3]| Quadratic::new(T::lit(k[0]), T::lit(k[1]), T::lit(k[2]));
        RotorModel::on_increasing_part(q(thrust), DragTorqueMap::Polynomial(q(torque)), T::lit(u.0), T::lit(u.1))
    }

    /// Eq. (5) in f64 for the coefficients of `m`.
    fn exact<T: Real>(m: &RotorModel<T>, f: f64) -> f64 {
        let widen = |q: Quadratic<T>| Quadratic::new(q.k2.to_f64(), q.k1.to_f64(), q.k0.to_f64());
        let DragTorqueMap::Polynomial(p) = m.drag_torque_map() else { unreachable!() };
        kappa_eq5(&widen(m.thrust_map()), &widen(p), f, Quadratic::increasing_root_fraction)
    }

    /// The worst relative error of `fitted_kappa` against eq. (5) at `n` points inside the range,
    /// and the stated bound.
    fn measured<T: Real>(m: &RotorModel<T>, n: usize) -> (f64, f64) {
        let (lo, hi) = (m.kappa_floor.to_f64(), m.thrust_max().to_f64());
        let worst = (0..=n).fold(0.0_f64, |w, k| {
            let f = T::lit(lo + (hi - lo) * (k as f64 + 0.37) / (n as f64 + 1.0));
            let e = exact(m, f.to_f64());
            max(w, ((m.fitted_kappa(f).to_f64() - e) / e).abs())
        });
        (worst, m.kappa_fit().max_error().to_f64())
    }

    #[test]
    fn reference_rotors_get_the_form_they_need() {
        // The paper's rotor: f'(u_min) = 0.1 N, the vertex thrust 5 mN below f_min.
        let paper = model::<f32>([0.5, 1.1, 1.2], [0.00903, 0.01929, 0.01956], (-1.0, 1.0)).unwrap();
        assert!(matches!(paper.kappa_fit().form(), KappaForm::Segmented { .. }), "{:?}", paper.kappa_fit().form());
        // A linear thrust map with a quadratic τ(u): κ is linear in f.
        let linear = model::<f32>([0.0, 1.0, 0.0], [0.01, 0.045, 0.0], (0.0, 1.0)).unwrap();
        assert_eq!(linear.kappa_fit().form(), KappaForm::Polynomial { degree: 1 });
        // A range that starts at the vertex: no fit reaches the branch point; eq. (5) is used.
        let at_vertex = model::<f32>([0.22725, -0.08345, 0.03429], [0.0015, -0.0002, 0.0003], (0.0, 1.0)).unwrap();
        assert_eq!(at_vertex.kappa_fit().form(), KappaForm::Exact);
        assert_eq!(at_vertex.fitted_kappa(0.1), at_vertex.kappa(0.1));
        for m in [paper, linear] {
            let (worst, stated) = measured(&m, 20_000);
            assert!(
                stated <= KAPPA_FIT_TOLERANCE && worst <= stated,
                "{:?}: {worst:e} vs {stated:e}",
                m.kappa_fit().form()
            );
        }
        let constant =
            RotorModel::new(Quadratic::new(0.5_f64, 1.1, 1.2), DragTorqueMap::ConstantKappa(0.016), -1.0, 1.0).unwrap();
        assert_eq!((constant.kappa_fit().form(), constant.fitted_kappa(2.0)), (KappaForm::Constant, 0.016));
    }

    #[test]
    fn fitted_kappa_is_held_outside_the_range_and_nan_safe() {
        let m = model::<f32>([0.5, 1.1, 1.2], [0.00903, 0.01929, 0.01956], (-1.0, 1.0)).unwrap();
        let (lo, hi) = (m.kappa_floor, m.thrust_max());
        assert_eq!(m.fitted_kappa(lo - 0.3), m.fitted_kappa(lo));
        assert_eq!(m.fitted_kappa(hi + 5.0), m.fitted_kappa(hi));
        assert_eq!(m.fitted_kappa(f32::NAN), m.fitted_kappa(lo));
        assert_eq!(m.fitted_kappa(f32::INFINITY), m.fitted_kappa(hi));
        // Narrowed limits (Fig. 9): held at the new f_max, still within the stated error inside.
        let narrow = m.with_thrust_limits(0.8, 1.6).unwrap();
        assert_eq!(narrow.fitted_kappa(2.5), narrow.fitted_kappa(1.6));
        let e = exact(&narrow, 1.2);
        assert!(((narrow.fitted_kappa(1.2) as f64 - e) / e).abs() <= narrow.kappa_fit().max_error() as f64);
    }

    proptest::proptest! {
        #![proptest_config(proptest::prelude::ProptestConfig::with_cases(64))]
        /// For any accepted rotor model, the fit stays within its stated error of eq. (5) over the
        /// thrust range, in f32 and f64, and the four-rotor form with fitness factors agrees with
        /// it to rounding.
        #[test]
        fn fit_stays_within_its_stated_error(
            k2 in 0.0..2.0f64, k1 in -0.5..2.0f64, k0 in 0.0..0.5f64,
            p2 in 0.0..0.05f64, p1 in 0.0..0.05f64, p0 in 0.0005..0.02f64,
            signed in proptest::bool::ANY,
            gamma in proptest::array::uniform4(0.7..1.0f64),
            w in proptest::array::uniform4(0.0..1.0f64),
        ) {
            let u = if signed { (-1.0, 1.0) } else { (0.0, 1.0) };
            let (Ok(m32), Ok(m64)) = (model::<f32>([k2, k1, k0], [p2, p1, p0], u), model::<f64>([k2, k1, k0], [p2, p1, p0], u))
            else {
                return Err(proptest::test_runner::TestCaseError::reject("model refused"));
            };
            for (m, (worst, stated)) in [(m32.kappa_fit().form(), measured(&m32, 3000)), (m64.kappa_fit().form(), measured(&m64, 3000))] {
                if m == KappaForm::Exact {
                    continue; // eq. (5) itself (checked below)
                }
                proptest::prop_assert!(stated <= KAPPA_FIT_TOLERANCE);
                proptest::prop_assert!(worst <= stated, "{worst:e} > {stated:e} ({m:?})");
            }
            if m32.kappa_fit().form() == KappaForm::Exact {
                let f = m32.kappa_floor + 0.3 * (m32.thrust_max() - m32.kappa_floor);
                proptest::prop_assert_eq!(m32.fitted_kappa(f), m32.kappa(f));
            }
            let set = RotorSet::new(m64, gamma).unwrap();
            let (lo, hi) = (m64.kappa_floor, m64.thrust_max());
            let thrusts: [f64; 4] = core::array::from_fn(|i| gamma[i] * (lo + w[i] * (hi - lo)));
            let kappa = set.kappa(&thrusts);
            for i in 0..4 {
                let single = m64.fitted_kappa(thrusts[i] / gamma[i]);
                proptest::prop_assert!((kappa[i] - single).abs() <= 1e-12 * single, "{} vs {}", kappa[i], single);
            }
        }
    }
}
