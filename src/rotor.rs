//! Rotor model: thrust and drag-torque polynomials (eqs. 3–4), the drag-torque coefficient κ(f)
//! (eq. 5), rotor fitness factors γ_i, thrust limits, and the least-squares fit of the polynomials
//! from thrust-stand samples (the paper's Figs. 3–4).
//!
//! Units: motor command `u` dimensionless in `[u_min, u_max]` (the paper's normalized ESC input,
//! `[-1, 1]` there); thrust `f` in N along body +z; drag torque `τ` in N m (magnitude; its sign about
//! body z is the rotor's direction in eq. (1)); κ in m (τ = κ f).

pub mod kappa;

use crate::error::{check_finite, Error};
use crate::scalar::lanes::Lanes;
use crate::scalar::{clamp, finite, max};
use crate::Real;
use kappa::{horner, KappaFit, KappaForm, COEFFS};
use nalgebra::{Matrix3, Vector3};

/// A quadratic polynomial `p(u) = k2 u² + k1 u + k0`: the thrust map f(u) of eq. (3) in N, or the
/// drag-torque map τ(u) of eq. (4) in N m.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Quadratic<T> {
    /// Coefficient of u².
    pub k2: T,
    /// Coefficient of u.
    pub k1: T,
    /// Constant term.
    pub k0: T,
}

impl<T: Real> Quadratic<T> {
    /// `k2 u² + k1 u + k0`.
    pub const fn new(k2: T, k1: T, k0: T) -> Self {
        Self { k2, k1, k0 }
    }

    /// From `[k2, k1, k0]`, the order the model file uses (`thrust = [k2, k1, k0]`).
    pub const fn from_array(k: [T; 3]) -> Self {
        Self::new(k[0], k[1], k[2])
    }

    /// `[k2, k1, k0]`.
    pub const fn to_array(self) -> [T; 3] {
        [self.k2, self.k1, self.k0]
    }

    /// p(u).
    #[inline(always)]
    pub fn eval(&self, u: T) -> T {
        (self.k2 * u + self.k1) * u + self.k0
    }

    /// dp/du at `u`.
    #[inline(always)]
    pub fn slope(&self, u: T) -> T {
        (self.k2 + self.k2) * u + self.k1
    }

    /// The smallest value of p on `[lo, hi]` (endpoints and, if inside, the vertex).
    pub fn min_on(&self, lo: T, hi: T) -> T {
        let mut m = crate::scalar::min(self.eval(lo), self.eval(hi));
        if self.k2 > T::zero() {
            let vertex = -self.k1 / (self.k2 + self.k2);
            if vertex > lo && vertex < hi {
                m = crate::scalar::min(m, self.eval(vertex));
            }
        }
        m
    }

    /// The increasing root of `p(u) = y`: the `u` with `p(u) = y` and `p'(u) > 0`.
    ///
    /// Numerically robust when `k2 → 0` (it uses the conjugate form `u = -2c / (k1 + √D)` whenever
    /// `k1 ≥ 0`, so it tends to the linear solution `(y - k0)/k1`). A negative discriminant (a `y`
    /// below the vertex) is treated as zero. The caller clamps the result to the command range.
    #[inline(always)]
    pub fn increasing_root(&self, y: T) -> T {
        root_of(self.increasing_root_fraction(y))
    }

    /// The increasing root of `p(u) = y` as a fraction `num / den`, without the division: the
    /// conjugate form [`Quadratic::conjugate_root_fraction`] when `k1 ≥ 0`, else the direct form
    /// [`Quadratic::direct_root_fraction`].
    #[inline(always)]
    pub fn increasing_root_fraction(&self, y: T) -> (T, T) {
        if self.conjugate_form() {
            self.conjugate_root_fraction(y)
        } else {
            self.direct_root_fraction(y)
        }
    }

    /// `true` when the increasing root is computed in the conjugate form (`k1 ≥ 0`).
    #[inline(always)]
    pub fn conjugate_form(&self) -> bool {
        self.k1 >= T::zero()
    }

    /// D = max(k1² − 4 k2 (k0 − y), 0), the discriminant of `p(u) = y` (a `y` below the vertex
    /// counts as the vertex).
    #[inline(always)]
    fn discriminant(&self, y: T) -> T {
        max(self.k1 * self.k1 - T::lit(4.0) * self.k2 * (self.k0 - y), T::zero())
    }

    /// The increasing root of `p(u) = y` in the conjugate form `(2 (y − k0), k1 + √D)`, accurate
    /// for `k1 ≥ 0` (it tends to the linear solution `(y − k0)/k1` as `k2 → 0`).
    #[inline(always)]
    pub fn conjugate_root_fraction(&self, y: T) -> (T, T) {
        let rise = y - self.k0;
        (rise + rise, self.k1 + self.discriminant(y).sqrt_hw())
    }

    /// The increasing root of `p(u) = y` in the direct form `(√D − k1, 2 k2)`, accurate for `k1 < 0`
    /// (a strictly increasing range with `k1 < 0` implies `k2 > 0`, bounded away from 0 there).
    #[inline(always)]
    pub fn direct_root_fraction(&self, y: T) -> (T, T) {
        (self.discriminant(y).sqrt_hw() - self.k1, self.k2 + self.k2)
    }
}

/// `num / den`, or 0 where `den` is not positive: den = k1 + √D > 0 unless k1 = D = 0 (the map is
/// flat there: no root), den = 2 k2 > 0 otherwise. Both are computed, so four of them run as one
/// vector select.
#[inline(always)]
fn root_of<T: Real>((num, den): (T, T)) -> T {
    let q = num / den;
    if den > T::zero() {
        q
    } else {
        T::zero()
    }
}

/// How the drag torque of a rotor depends on its command: the polynomial of eq. (4) (κ varies with
/// thrust, Fig. 4), or the constant-κ model of the earlier literature (τ = κ f).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum DragTorqueMap<T> {
    /// τ(u) = k2 u² + k1 u + k0 in N m (eq. 4).
    Polynomial(Quadratic<T>),
    /// τ = κ f(u), with κ in m.
    ConstantKappa(T),
}

/// The thrust and drag-torque model of one motor with propeller, as identified on a load cell
/// (eqs. 3–5), with its command range and the resulting thrust limits.
///
/// The thrust limits are `f_min = max(f(u_min), 0)` and `f_max = f(u_max)` unless narrowed with
/// [`RotorModel::with_thrust_limits`] (as the paper does for Fig. 9: 0.8 N and 1.6 N).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RotorModel<T> {
    thrust: Quadratic<T>,
    torque: DragTorqueMap<T>,
    u_min: T,
    u_max: T,
    f_min: T,
    f_max: T,
    /// κ is evaluated at `max(f, kappa_floor)`: below it eq. (5) divides by a vanishing thrust.
    kappa_floor: T,
    /// The hot-path form of κ(f) on `[kappa_floor, f_max]` ([`kappa`]).
    kappa_fit: KappaFit<T>,
}

/// Fraction of `f_max` below which κ(f) is held constant (see [`RotorModel::kappa`]).
const KAPPA_FLOOR_FRACTION: f64 = 0.02;

impl<T: Real> RotorModel<T> {
    /// Builds and validates a rotor model.
    ///
    /// Rejected: non-finite coefficients ([`Error::NonFiniteParameter`]); `u_min >= u_max`
    /// ([`Error::InvalidCommandRange`]); a thrust map that is not strictly increasing on
    /// `[u_min, u_max]` ([`Error::ThrustNotMonotonic`]); no positive thrust at `u_max`
    /// ([`Error::InvalidThrustRange`]); a drag torque that is not strictly positive wherever the
    /// thrust is, or a κ that is not positive ([`Error::InvalidDragTorque`]).
    pub fn new(thrust: Quadratic<T>, torque: DragTorqueMap<T>, u_min: T, u_max: T) -> Result<Self, Error> {
        check_finite(&[thrust.k2, thrust.k1, thrust.k0, u_min, u_max])?;
        match torque {
            DragTorqueMap::Polynomial(p) => check_finite(&[p.k2, p.k1, p.k0])?,
            DragTorqueMap::ConstantKappa(k) => check_finite(&[k])?,
        }
        if u_min >= u_max {
            return Err(Error::InvalidCommandRange);
        }
        // f'(u) is linear in u, so positive at both ends means positive on the whole range.
        if thrust.slope(u_min) <= T::zero() || thrust.slope(u_max) <= T::zero() {
            return Err(Error::ThrustNotMonotonic);
        }
        let f_max = thrust.eval(u_max);
        if f_max <= T::zero() {
            return Err(Error::InvalidThrustRange);
        }
        let f_min = max(thrust.eval(u_min), T::zero());
        if f_min >= f_max {
            // Possible only through rounding of extreme coefficients (found by fuzzing in f32).
            return Err(Error::InvalidThrustRange);
        }
        let kappa_floor = max(f_min, f_max * T::lit(KAPPA_FLOOR_FRACTION));
        let kappa_fit = KappaFit::constant();
        let mut model = Self { thrust, torque, u_min, u_max, f_min, f_max, kappa_floor, kappa_fit };
        model.check_drag_torque()?;
        if let DragTorqueMap::Polynomial(p) = torque {
            model.kappa_fit = KappaFit::build(&thrust, &p, kappa_floor, f_max);
        }
        Ok(model)
    }

    /// Like [`RotorModel::new`], but a thrust map that decreases only below its vertex
    /// u* = −k1 / (2 k2) inside `[u_min, u_max]` (as real thrust-stand fits do near idle) is
    /// accepted on its increasing part: the command range becomes `[u* + 10⁻⁶ (u_max − u_min),
    /// u_max]`, so the mixer never commands the falling branch. Any other failure is returned as by
    /// [`RotorModel::new`].
    pub fn on_increasing_part(
        thrust: Quadratic<T>,
        torque: DragTorqueMap<T>,
        u_min: T,
        u_max: T,
    ) -> Result<Self, Error> {
        match Self::new(thrust, torque, u_min, u_max) {
            Err(Error::ThrustNotMonotonic) if thrust.k2 > T::zero() => {
                let vertex = -thrust.k1 / (thrust.k2 + thrust.k2);
                if vertex > u_min && vertex < u_max {
                    Self::new(thrust, torque, vertex + (u_max - u_min) * T::lit(1e-6), u_max)
                } else {
                    Err(Error::ThrustNotMonotonic)
                }
            }
            other => other,
        }
    }

    /// The drag torque must be strictly positive wherever κ is evaluated: on `[u(kappa_floor), u_max]`.
    fn check_drag_torque(&self) -> Result<(), Error> {
        let ok = match self.torque {
            DragTorqueMap::ConstantKappa(k) => k > T::zero(),
            DragTorqueMap::Polynomial(p) => p.min_on(self.command(self.kappa_floor), self.u_max) > T::zero(),
        };
        if ok && finite(self.kappa(self.kappa_floor)) && finite(self.kappa(self.f_max)) {
            Ok(())
        } else {
            Err(Error::InvalidDragTorque)
        }
    }

    /// The same rotor with its usable thrust narrowed to `[f_min, f_max]` N (e.g. the paper's Fig. 9
    /// experiment: 0.8 N and 1.6 N). The limits must lie within what the rotor can produce. κ is
    /// then held at its value at the new f_max above it; the κ fit keeps its range (which contains
    /// the new one) and its stated error.
    pub fn with_thrust_limits(mut self, f_min: T, f_max: T) -> Result<Self, Error> {
        check_finite(&[f_min, f_max])?;
        let lo = max(self.thrust.eval(self.u_min), T::zero());
        if f_min < lo || f_max > self.thrust.eval(self.u_max) || f_min >= f_max {
            return Err(Error::InvalidThrustRange);
        }
        self.f_min = f_min;
        self.f_max = f_max;
        Ok(self)
    }

    /// Thrust f(u) of eq. (3), N, for a command `u` (not clamped).
    #[inline(always)]
    pub fn thrust(&self, u: T) -> T {
        self.thrust.eval(u)
    }

    /// Drag torque τ(u) of eq. (4), N m, for a command `u` (not clamped). For the constant-κ model
    /// it is κ f(u).
    #[inline(always)]
    pub fn drag_torque(&self, u: T) -> T {
        match self.torque {
            DragTorqueMap::Polynomial(p) => p.eval(u),
            DragTorqueMap::ConstantKappa(k) => k * self.thrust.eval(u),
        }
    }

    /// The command `u(f)` that produces thrust `f` N: the increasing root of eq. (3), clamped to
    /// `[u_min, u_max]` (for a linear map, u = (f − k0) (1 / k1)). A NaN thrust gives `u_min`.
    #[inline(always)]
    pub fn command(&self, f: T) -> T {
        let t = &self.thrust;
        let u = if t.k2 == T::zero() { (f - t.k0) * (T::one() / t.k1) } else { t.increasing_root(f) };
        clamp(u, self.u_min, self.u_max)
    }

    /// [`RotorModel::command`] of every thrust in `x` (N), written over it: the same values, with
    /// the form of the root chosen once for all, so that the loop has no branch (its square roots
    /// and divisions overlap, and vectorise).
    #[inline]
    pub fn commands_in_place(&self, x: &mut [T]) {
        let (t, lo, hi) = (&self.thrust, self.u_min, self.u_max);
        if t.k2 == T::zero() {
            x.iter_mut().for_each(|f| *f = clamp((*f - t.k0) * (T::one() / t.k1), lo, hi));
        } else if t.conjugate_form() {
            x.iter_mut().for_each(|f| *f = clamp(root_of(t.conjugate_root_fraction(*f)), lo, hi));
        } else {
            x.iter_mut().for_each(|f| *f = clamp(root_of(t.direct_root_fraction(*f)), lo, hi));
        }
    }

    /// The drag-torque coefficient κ(f) of eq. (5), in m: τ(u(f)) / f.
    ///
    /// Below `kappa_floor` = max(f_min, 2 % of f_max) eq. (5) divides by a vanishing thrust, so κ is
    /// held at its value there (its torque contribution κ f still goes to zero with f).
    /// For the constant-κ model it returns κ.
    #[inline(always)]
    pub fn kappa(&self, f: T) -> T {
        match self.torque {
            DragTorqueMap::ConstantKappa(k) => k,
            DragTorqueMap::Polynomial(p) => self.polynomial_kappa(&p, f, Quadratic::increasing_root_fraction),
        }
    }

    /// κ(f) as the hot path evaluates it: the model's [`KappaFit`] (eq. 5f or 5s, within
    /// [`KappaFit::max_error`] of eq. 5), or eq. (5) itself where no fit met the tolerance; held
    /// constant outside `[kappa_floor, f_max]` as [`RotorModel::kappa`] is. m.
    #[inline(always)]
    pub fn fitted_kappa(&self, f: T) -> T {
        let fit = &self.kappa_fit;
        let x = clamp(f, self.kappa_floor, self.f_max);
        match (fit.form(), self.torque) {
            (KappaForm::Polynomial { .. }, _) => {
                horner::<T, { kappa::KAPPA_FIT_MAX_DEGREE }>(&fit.polynomial_coeffs(), x)
            }
            (KappaForm::Segmented { .. }, _) => fit.segmented(x),
            _ => self.kappa(f),
        }
    }

    /// [`RotorModel::fitted_kappa`] for four load-cell thrusts side by side (the same values, lane
    /// by lane), m.
    #[inline(always)]
    pub(crate) fn fitted_kappa_lanes(&self, f: T::X4) -> T::X4 {
        let fit = &self.kappa_fit;
        let s = T::X4::splat;
        let x = f.clamp(s(self.kappa_floor), s(self.f_max));
        match (fit.form(), self.torque) {
            (KappaForm::Segmented { .. }, _) => {
                let xs = x.store();
                let r = T::X4::rows6([fit.row(xs[0]), fit.row(xs[1]), fit.row(xs[2]), fit.row(xs[3])]);
                let t = x - r[0];
                (((r[5] * t + r[4]) * t + r[3]) * t + r[2]) * t + r[1]
            }
            (KappaForm::Polynomial { .. }, _) => {
                let a = fit.polynomial_coeffs();
                let mut acc = s(a[COEFFS - 1]);
                for &c in a.iter().rev().skip(1) {
                    acc = acc * x + s(c);
                }
                acc
            }
            _ => T::X4::load(&f.store().map(|f| self.kappa(f))),
        }
    }

    /// [`RotorModel::command`] for four load-cell thrusts side by side (the same values, lane by
    /// lane).
    #[inline(always)]
    pub(crate) fn command_lanes(&self, f: T::X4) -> T::X4 {
        let (t, s) = (&self.thrust, T::X4::splat);
        let u = if t.k2 == T::zero() {
            (f - s(t.k0)) * s(T::one() / t.k1)
        } else {
            // Quadratic::increasing_root: D = max(k1² − 4 k2 (k0 − f), 0).
            let sqrt_d = (s(t.k1 * t.k1) - s(T::lit(4.0) * t.k2) * (s(t.k0) - f)).max(s(T::zero())).sqrt();
            let (num, den) = if t.conjugate_form() {
                let rise = f - s(t.k0);
                (rise + rise, s(t.k1) + sqrt_d)
            } else {
                (sqrt_d - s(t.k1), s(t.k2 + t.k2))
            };
            den.where_positive(num / den)
        };
        u.clamp(s(self.u_min), s(self.u_max))
    }

    /// The hot-path form of κ(f) and its stated error ([`kappa`]).
    pub fn kappa_fit(&self) -> &KappaFit<T> {
        &self.kappa_fit
    }

    /// κ(f) = τ(u(f)) / f (eq. 5) for the polynomial drag torque `p`, held constant outside
    /// `[kappa_floor, f_max]`, with u(f) = n / d from `root` (one of the forms of
    /// [`Quadratic::increasing_root_fraction`]).
    #[inline(always)]
    fn polynomial_kappa(&self, p: &Quadratic<T>, f: T, root: impl Fn(&Quadratic<T>, T) -> (T, T)) -> T {
        kappa_eq5(&self.thrust, p, clamp(f, self.kappa_floor, self.f_max), root)
    }

    /// The thrust map of eq. (3).
    pub fn thrust_map(&self) -> Quadratic<T> {
        self.thrust
    }

    /// The drag-torque map of eq. (4) or the constant κ.
    pub fn drag_torque_map(&self) -> DragTorqueMap<T> {
        self.torque
    }

    /// Lower thrust limit f_min, N (γ = 1).
    pub fn thrust_min(&self) -> T {
        self.f_min
    }

    /// Upper thrust limit f_max, N (γ = 1).
    pub fn thrust_max(&self) -> T {
        self.f_max
    }

    /// The command range `(u_min, u_max)`.
    pub fn command_range(&self) -> (T, T) {
        (self.u_min, self.u_max)
    }
}

/// κ(f) = τ(u(f)) / f (eq. 5) for the thrust map `thrust` and the drag-torque polynomial `p`, at a
/// thrust `f` inside the thrust range, with u(f) = n / d from `root` (one of the forms of
/// [`Quadratic::increasing_root_fraction`]).
///
/// τ(n/d) / f = (n (k2 n + k1 d) + k0 d²) / (d² f): one division instead of two. On the thrust range
/// the root lies inside the command range, so no clamp is needed.
#[inline(always)]
pub(crate) fn kappa_eq5<T: Real>(
    thrust: &Quadratic<T>,
    p: &Quadratic<T>,
    f: T,
    root: impl Fn(&Quadratic<T>, T) -> (T, T),
) -> T {
    let (n, d) = root(thrust, f);
    let dd = d * d;
    (n * (p.k2 * n + p.k1 * d) + p.k0 * dd) / (dd * f)
}

/// Number of rotors of a quadrotor; the mixers solve eqs. (1)–(2) for exactly four thrusts.
pub const ROTORS: usize = 4;

/// Work that needs the four-rotor κ of a [`RotorSet`] in the form its model's κ fit resolved to
/// ([`RotorSet::with_kappa`]).
pub(crate) trait KappaJob<T> {
    /// The job's result.
    type Output;
    /// The job with `kappa`, κ_i(f_i) for four thrusts.
    fn run(self, kappa: impl Kappa4<T>) -> Self::Output;
    /// The job with eq. (5f) of degree `D` ([`RotorSet::polynomial_kappa`], [`RotorSet::kappa_polynomial`]).
    fn run_polynomial<const D: usize>(self) -> Self::Output;
}

/// κ_i(f_i) for four thrusts in one of the forms [`RotorSet::with_kappa`] chooses from (always
/// inlined into the job, which calls it once per mixer iteration).
pub(crate) trait Kappa4<T>: Copy {
    /// κ_i(f_i), each held constant outside its rotor's `[γ_i kappa_floor, γ_i f_max]`.
    fn at(&self, thrusts: &[T; ROTORS]) -> [T; ROTORS];
    /// κ(f) of one rotor of unit fitness (the value every lane of [`Kappa4::at`] gives for equal
    /// thrusts `f` when every γ_i is 1).
    fn one(&self, f: T) -> T;
    /// [`Kappa4::at`] for thrusts known to lie within their rotors' limits `[γ_i f_min, γ_i f_max]`
    /// (a NaN thrust does not): where those limits lie inside the range on which κ is not held,
    /// the hold is skipped.
    #[inline(always)]
    fn within(&self, thrusts: &[T; ROTORS]) -> [T; ROTORS] {
        self.at(thrusts)
    }
    /// [`RotorSet::unit_fitness`] of `rotors` (the set this κ belongs to).
    #[inline(always)]
    fn unit_fitness(&self, rotors: &RotorSet<T>) -> bool
    where
        T: Real,
    {
        rotors.unit_fitness()
    }
    /// [`RotorSet::within_limits`] of `rotors` (the set this κ belongs to).
    #[inline(always)]
    fn within_limits(&self, rotors: &RotorSet<T>, thrusts: &[T; ROTORS]) -> bool
    where
        T: Real,
    {
        rotors.within_limits(thrusts)
    }
}

/// A constant κ for every rotor.
#[derive(Clone, Copy)]
pub(crate) struct ConstantKappa<T>(T);

impl<T: Real> Kappa4<T> for ConstantKappa<T> {
    #[inline(always)]
    fn at(&self, _: &[T; ROTORS]) -> [T; ROTORS] {
        [self.0; ROTORS]
    }
    #[inline(always)]
    fn one(&self, _: T) -> T {
        self.0
    }
}

/// Eq. (5s) for every rotor ([`RotorSet::segmented_kappa`]).
#[derive(Clone, Copy)]
pub(crate) struct SegmentedKappa<'a, T>(pub(crate) &'a RotorSet<T>);

impl<T: Real> Kappa4<T> for SegmentedKappa<'_, T> {
    #[inline(always)]
    fn at(&self, thrusts: &[T; ROTORS]) -> [T; ROTORS] {
        self.0.segmented_kappa(thrusts)
    }
    #[inline(always)]
    fn one(&self, f: T) -> T {
        self.0.model.fitted_kappa(f)
    }
    #[inline(always)]
    fn within(&self, thrusts: &[T; ROTORS]) -> [T; ROTORS] {
        if self.0.hold_free_within {
            // Unit fitness and [f_min, f_max] ⊂ [kappa_floor, f_max]: the thrusts are the
            // load-cell thrusts and the hold would return them unchanged.
            self.0.segmented_kappa_unheld(T::X4::load(thrusts))
        } else {
            self.0.segmented_kappa(thrusts)
        }
    }
}

/// Eq. (5s) for a set whose rotors share their limits and whose κ is not held within them
/// (`hold_free_within`): the hold and the per-rotor limits are known to be no-ops
/// when the job is compiled, so that its iteration reads neither the flag nor four limit pairs.
#[derive(Clone, Copy)]
pub(crate) struct UniformSegmentedKappa<'a, T>(&'a RotorSet<T>, kappa::SegmentIndex<T>);

impl<'a, T: Real> UniformSegmentedKappa<'a, T> {
    /// The job's κ for `rotors`, with the row lookup's parameters copied once per call (values
    /// the iteration can keep in registers rather than read from the fit each time).
    #[inline(always)]
    pub(crate) fn new(rotors: &'a RotorSet<T>) -> Self {
        Self(rotors, rotors.model.kappa_fit.index())
    }
}

impl<T: Real> Kappa4<T> for UniformSegmentedKappa<'_, T> {
    #[inline(always)]
    fn at(&self, thrusts: &[T; ROTORS]) -> [T; ROTORS] {
        self.0.segmented_kappa(thrusts)
    }
    #[inline(always)]
    fn one(&self, f: T) -> T {
        let [lo, span] = [self.0.limit_bits[0][0], self.0.limit_bits[1][0]];
        if f.bits32().wrapping_sub(lo) <= span {
            // f in [f_min, f_max] ⊂ [kappa_floor, f_max] (−0 excepted): its own clamp, so the hold
            // and its two floating-point comparisons are skipped.
            let fit = &self.0.model.kappa_fit;
            let row = fit.row_by(self.1, f);
            return kappa::horner_row::<T, { kappa::KAPPA_FIT_MAX_DEGREE }>(row, f - row[0]);
        }
        self.0.model.fitted_kappa(f)
    }
    #[inline(always)]
    fn within(&self, thrusts: &[T; ROTORS]) -> [T; ROTORS] {
        let fit = &self.0.model.kappa_fit;
        let f = T::X4::load(thrusts);
        let r = T::X4::rows6(f.store().map(|x| fit.row_by(self.1, x)));
        let t = f - r[0];
        ((((r[5] * t + r[4]) * t + r[3]) * t + r[2]) * t + r[1]).store()
    }
    #[inline(always)]
    fn unit_fitness(&self, _: &RotorSet<T>) -> bool {
        true
    }
    #[inline(always)]
    fn within_limits(&self, rotors: &RotorSet<T>, thrusts: &[T; ROTORS]) -> bool {
        rotors.within_uniform_limits(thrusts)
    }
}

/// Eq. (5f) of degree `D` for every rotor ([`RotorSet::polynomial_kappa`]).
#[derive(Clone, Copy)]
pub(crate) struct PolynomialKappa<'a, T, const D: usize>(pub(crate) &'a RotorSet<T>);

impl<T: Real, const D: usize> Kappa4<T> for PolynomialKappa<'_, T, D> {
    #[inline(always)]
    fn at(&self, thrusts: &[T; ROTORS]) -> [T; ROTORS] {
        self.0.polynomial_kappa::<D>(thrusts)
    }
    #[inline(always)]
    fn one(&self, f: T) -> T {
        // Degree D, not the table's full degree: the coefficients above D are zero, so the value
        // is the same, with D multiply-adds.
        let m = &self.0.model;
        horner::<T, D>(&m.kappa_fit.polynomial_coeffs(), clamp(f, m.kappa_floor, m.f_max))
    }
}

/// Eq. (5) itself for every rotor, with the conjugate (`CONJUGATE`) or the direct root form of
/// u(f).
#[derive(Clone, Copy)]
pub(crate) struct ExactKappa<'a, T, const CONJUGATE: bool>(&'a RotorSet<T>, Quadratic<T>);

impl<T: Real, const CONJUGATE: bool> Kappa4<T> for ExactKappa<'_, T, CONJUGATE> {
    #[inline(always)]
    fn at(&self, thrusts: &[T; ROTORS]) -> [T; ROTORS] {
        let (m, p) = (&self.0.model, &self.1);
        if CONJUGATE {
            self.0.per_rotor(thrusts, |f| m.polynomial_kappa(p, f, Quadratic::conjugate_root_fraction))
        } else {
            self.0.per_rotor(thrusts, |f| m.polynomial_kappa(p, f, Quadratic::direct_root_fraction))
        }
    }
    #[inline(always)]
    fn one(&self, f: T) -> T {
        self.0.model.fitted_kappa(f)
    }
}

/// The four rotors of a quadrotor: one [`RotorModel`] (all rotors share the motor type) and a rotor
/// fitness factor γ_i per rotor, relating the true thrust to the load-cell thrust, f_i = γ_i f̃(u_i)
/// (section II). A less fit rotor is modelled as the load-cell rotor scaled by γ_i in thrust and in
/// drag torque, so κ_i(f) = κ(f / γ_i) and its limits are `[γ_i f_min, γ_i f_max]`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RotorSet<T> {
    model: RotorModel<T>,
    fitness: [T; ROTORS],
    inv_fitness: [T; ROTORS],
    lower: [T; ROTORS],
    upper: [T; ROTORS],
    /// [`LIMIT_TOLERANCE`] γ_i f_max, N.
    tolerance: [T; ROTORS],
    /// γ_i kappa_floor, N: below it κ_i is held (above γ_i f_max too).
    kappa_lower: [T; ROTORS],
    /// Eq. (5f) with each rotor's fitness folded in, κ_i(f) = κ̃(f / γ_i) = Σ_k lanes[k][i] f^k, for
    /// the polynomial form of the model's κ fit (zero otherwise).
    kappa_lanes: [[T; ROTORS]; COEFFS],
    /// Every γ_i is 1: equal thrusts give equal κ_i, which are then one evaluation.
    unit_fitness: bool,
    /// Every γ_i is 1 and `kappa_floor <= f_min`: κ is not held anywhere within the thrust limits
    /// ([`Kappa4::within`]).
    hold_free_within: bool,
    /// Per rotor, for [`RotorSet::within_limits`] on 32-bit representations ([`Real::bits32`]):
    /// that of the lower limit (of +0 for a zero limit), its distance to that of the upper limit,
    /// and the one representation outside that range that is within the limits (that of −0 for a
    /// zero lower limit, else that of the lower limit itself).
    limit_bits: [[u32; ROTORS]; 3],
}

/// Thrust-limit violations up to this fraction of a rotor's upper limit count as rounding, not
/// saturation (1 µN on a 1 N rotor): Algorithm 1's final clamp removes them without flagging a stage.
pub const LIMIT_TOLERANCE: f64 = 1e-6;

impl<T: Real> RotorSet<T> {
    /// Four rotors of `model` with fitness factors γ_i, each in (0, 2] ([`Error::InvalidFitness`]).
    pub fn new(model: RotorModel<T>, fitness: [T; ROTORS]) -> Result<Self, Error> {
        check_finite(&fitness)?;
        if fitness.iter().any(|&g| g <= T::zero() || g > T::lit(2.0)) {
            return Err(Error::InvalidFitness);
        }
        Ok(Self::with_fitness(model, fitness))
    }

    /// Four identical rotors (γ_i = 1).
    pub fn uniform(model: RotorModel<T>) -> Self {
        Self::with_fitness(model, [T::one(); ROTORS])
    }

    /// The set for validated fitness factors; the per-rotor limits are precomputed here.
    fn with_fitness(model: RotorModel<T>, fitness: [T; ROTORS]) -> Self {
        let upper = fitness.map(|g| g * model.thrust_max());
        let inv_fitness = fitness.map(|g| T::one() / g);
        let unit_fitness = fitness.iter().all(|&g| g == T::one());
        let a = model.kappa_fit.polynomial_coeffs();
        // a_k (f / γ)^k = (a_k / γ^k) f^k.
        let kappa_lanes = core::array::from_fn(|k| inv_fitness.map(|inv| (0..k).fold(a[k], |c, _| c * inv)));
        // +0 for a zero limit (−0 + 0 is +0): the limit tests and clipping then agree on the sign of
        // zero.
        let lower = fitness.map(|g| g * model.thrust_min() + T::zero());
        // Limits satisfy 0 <= lower < upper < ∞; −0 + 0 is +0.
        let lo_bits = lower.map(|l| (l + T::zero()).bits32());
        let limit_bits = [
            lo_bits,
            core::array::from_fn(|i| upper[i].bits32().wrapping_sub(lo_bits[i])),
            core::array::from_fn(|i| if lower[i] == T::zero() { (-T::zero()).bits32() } else { lo_bits[i] }),
        ];
        Self {
            model,
            fitness,
            inv_fitness,
            lower,
            upper,
            tolerance: upper.map(|hi| hi * T::lit(LIMIT_TOLERANCE)),
            kappa_lower: fitness.map(|g| g * model.kappa_floor),
            kappa_lanes,
            unit_fitness,
            hold_free_within: unit_fitness && model.kappa_floor <= model.thrust_min(),
            limit_bits,
        }
    }

    /// The shared motor model.
    pub fn model(&self) -> &RotorModel<T> {
        &self.model
    }

    /// The fitness factors γ_i.
    pub fn fitness(&self) -> [T; ROTORS] {
        self.fitness
    }

    /// `true` when every γ_i is 1: equal thrusts then give equal κ_i ([`Kappa4::one`]).
    #[inline(always)]
    pub(crate) fn unit_fitness(&self) -> bool {
        self.unit_fitness
    }

    /// Lower thrust limits γ_i f_min, N.
    #[inline(always)]
    pub fn lower(&self) -> &[T; ROTORS] {
        &self.lower
    }

    /// Upper thrust limits γ_i f_max, N.
    #[inline(always)]
    pub fn upper(&self) -> &[T; ROTORS] {
        &self.upper
    }

    /// Per rotor, the limit violation (N) that still counts as rounding: [`LIMIT_TOLERANCE`] γ_i f_max.
    #[inline(always)]
    pub fn limit_tolerance(&self) -> &[T; ROTORS] {
        &self.tolerance
    }

    /// κ_i(f_i) = κ(f_i / γ_i) for every rotor as the hot path evaluates it (the model's κ fit,
    /// [`RotorModel::fitted_kappa`]), m.
    #[inline(always)]
    pub fn kappa(&self, thrusts: &[T; ROTORS]) -> [T; ROTORS] {
        struct Evaluate<'a, T>(&'a RotorSet<T>, &'a [T; ROTORS]);
        impl<T: Real> KappaJob<T> for Evaluate<'_, T> {
            type Output = [T; ROTORS];
            fn run(self, kappa: impl Kappa4<T>) -> [T; ROTORS] {
                kappa.at(self.1)
            }
            fn run_polynomial<const D: usize>(self) -> [T; ROTORS] {
                self.0.polynomial_kappa::<D>(self.1)
            }
        }
        self.with_kappa(Evaluate(self, thrusts))
    }

    /// Runs `job` with the four-rotor κ of the model's form, chosen here once, so that the job's
    /// code is compiled for that form alone: eq. (5f) of each degree (through
    /// [`KappaJob::run_polynomial`]), eq. (5s), eq. (5) in either root form, or a constant.
    #[inline(always)]
    pub(crate) fn with_kappa<J: KappaJob<T>>(&self, job: J) -> J::Output {
        let m = &self.model;
        if T::X4::SCALAR {
            // On scalar lanes (the Cortex-M4F) dispatched on the form alone, eq. (5s) first: a
            // constant-κ model has the constant form and only it (`RotorModel::new` fits every
            // polynomial τ), so the fitted forms are reached without testing the torque map.
            // (With SIMD lanes the order below gives fewer instructions.)
            return match m.kappa_fit.form() {
                KappaForm::Segmented { .. } if self.hold_free_within && T::BITS32 => {
                    job.run(UniformSegmentedKappa::new(self))
                }
                KappaForm::Segmented { .. } => job.run(SegmentedKappa(self)),
                KappaForm::Polynomial { degree: 1 } => job.run_polynomial::<1>(),
                KappaForm::Polynomial { degree: 2 } => job.run_polynomial::<2>(),
                KappaForm::Polynomial { degree: 3 } => job.run_polynomial::<3>(),
                KappaForm::Polynomial { .. } => job.run_polynomial::<4>(),
                KappaForm::Constant | KappaForm::Exact => self.with_exact_or_constant_kappa(job),
            };
        }
        match (m.kappa_fit.form(), m.torque) {
            (_, DragTorqueMap::ConstantKappa(k)) => job.run(ConstantKappa(k)),
            (KappaForm::Polynomial { degree: 1 }, _) => job.run_polynomial::<1>(),
            (KappaForm::Polynomial { degree: 2 }, _) => job.run_polynomial::<2>(),
            (KappaForm::Polynomial { degree: 3 }, _) => job.run_polynomial::<3>(),
            (KappaForm::Polynomial { .. }, _) => job.run_polynomial::<4>(),
            (KappaForm::Segmented { .. }, _) => job.run(SegmentedKappa(self)),
            (_, DragTorqueMap::Polynomial(p)) if m.thrust.conjugate_form() => job.run(ExactKappa::<T, true>(self, p)),
            (_, DragTorqueMap::Polynomial(p)) => job.run(ExactKappa::<T, false>(self, p)),
        }
    }

    /// [`RotorSet::with_kappa`] on scalar lanes for a model without a fit: a constant κ, or eq. (5)
    /// in the root form of its thrust map.
    #[inline(always)]
    fn with_exact_or_constant_kappa<J: KappaJob<T>>(&self, job: J) -> J::Output {
        let m = &self.model;
        match m.torque {
            DragTorqueMap::ConstantKappa(k) => job.run(ConstantKappa(k)),
            DragTorqueMap::Polynomial(p) if m.thrust.conjugate_form() => job.run(ExactKappa::<T, true>(self, p)),
            DragTorqueMap::Polynomial(p) => job.run(ExactKappa::<T, false>(self, p)),
        }
    }

    /// Eq. (5s) for every rotor, κ_i clamped as [`RotorModel::kappa`] holds it: the four rows are
    /// looked up, transposed into lanes and evaluated side by side.
    #[inline(always)]
    fn segmented_kappa(&self, thrusts: &[T; ROTORS]) -> [T; ROTORS] {
        let (m, l, s) = (&self.model, T::X4::load, T::X4::splat);
        let f = (l(thrusts) * l(&self.inv_fitness)).clamp(s(m.kappa_floor), s(m.f_max));
        self.segmented_kappa_unheld(f)
    }

    /// Eq. (5s) at four load-cell thrusts already within the fitted range.
    #[inline(always)]
    fn segmented_kappa_unheld(&self, f: T::X4) -> [T; ROTORS] {
        let m = &self.model;
        let r = T::X4::rows6(f.store().map(|x| m.kappa_fit.row(x)));
        let t = f - r[0];
        ((((r[5] * t + r[4]) * t + r[3]) * t + r[2]) * t + r[1]).store()
    }

    /// Eq. (5f) of degree `D` for every rotor, κ_i clamped as [`RotorModel::kappa`] holds it.
    #[inline(always)]
    pub(crate) fn polynomial_kappa<const D: usize>(&self, thrusts: &[T; ROTORS]) -> [T; ROTORS] {
        let (l, a) = (T::X4::load, &self.kappa_lanes);
        let f = l(thrusts).clamp(l(&self.kappa_lower), l(&self.upper));
        let mut acc = l(&a[D]);
        let mut k = D;
        while k > 0 {
            k -= 1;
            acc = acc * f + l(&a[k]);
        }
        acc.store()
    }

    /// The polynomial form of the κ fit with the fitness folded in, if the model uses it: its
    /// coefficients per rotor (`[k][i]` multiplies f_i^k) and, per rotor, the thrusts between which
    /// it holds without a clamp (γ_i kappa_floor, γ_i f_max).
    #[inline(always)]
    pub(crate) fn kappa_polynomial(&self) -> (&[[T; ROTORS]; COEFFS], &[T; ROTORS], &[T; ROTORS]) {
        (&self.kappa_lanes, &self.kappa_lower, &self.upper)
    }

    /// κ_i(f_i) = κ(f_i / γ_i) for every rotor by eq. (5) itself (the reference), m.
    #[inline(always)]
    pub fn kappa_exact(&self, thrusts: &[T; ROTORS]) -> [T; ROTORS] {
        // The torque map and the root form are chosen once for all four rotors, which then run as
        // one straight-line (vectorizable) block without per-lane selects.
        let m = &self.model;
        match m.torque {
            DragTorqueMap::ConstantKappa(k) => [k; ROTORS],
            DragTorqueMap::Polynomial(p) if m.thrust.conjugate_form() => {
                self.per_rotor(thrusts, |f| m.polynomial_kappa(&p, f, Quadratic::conjugate_root_fraction))
            }
            DragTorqueMap::Polynomial(p) => {
                self.per_rotor(thrusts, |f| m.polynomial_kappa(&p, f, Quadratic::direct_root_fraction))
            }
        }
    }

    /// Motor commands u_i = u(f_i / γ_i), each clamped to the command range (the same values as
    /// [`RotorModel::command`], with the root form of eq. (3)'s inverse chosen once for all four:
    /// for a linear map, u = (f − k0) / k1 without the square root).
    #[inline(always)]
    pub fn commands(&self, thrusts: &[T; ROTORS]) -> [T; ROTORS] {
        let f = T::X4::load(thrusts) * T::X4::load(&self.inv_fitness);
        self.model.command_lanes(f).store()
    }

    /// `[g(f_1 / γ_1), …, g(f_4 / γ_4)]`: a rotor function of the load-cell thrust, for every rotor.
    #[inline(always)]
    fn per_rotor(&self, thrusts: &[T; ROTORS], g: impl Fn(T) -> T) -> [T; ROTORS] {
        let mut out = [T::zero(); ROTORS];
        for ((o, &f), &inv) in out.iter_mut().zip(thrusts.iter()).zip(self.inv_fitness.iter()) {
            *o = g(f * inv);
        }
        out
    }

    /// True thrusts f_i = γ_i f(u_i), N, for motor commands u_i.
    pub fn thrusts(&self, commands: &[T; ROTORS]) -> [T; ROTORS] {
        core::array::from_fn(|i| self.fitness[i] * self.model.thrust(commands[i]))
    }

    /// `true` when any thrust lies outside its rotor's `[γ_i f_min, γ_i f_max]` (a NaN thrust does
    /// not count as saturated; see [`RotorSet::within_limits`]).
    ///
    /// The four tests are combined with `|`, not short-circuited, so they run as one vector compare.
    #[inline(always)]
    pub fn saturated(&self, thrusts: &[T; ROTORS]) -> bool {
        T::X4::load(thrusts).any_outside(T::X4::load(&self.lower), T::X4::load(&self.upper))
    }

    /// `true` when every thrust lies in its rotor's `[γ_i f_min, γ_i f_max]` (a NaN thrust does not).
    ///
    /// On scalar lanes in `f32`, each rotor is one unsigned comparison of representations,
    /// `bits(f) − bits(lo) <= bits(hi) − bits(lo)` (wrapping), in place of two floating-point
    /// comparisons with their flag transfers: non-negative values order as their representations,
    /// and a negative value, a NaN or +∞ lands outside. Only −0 with a zero lower limit (within,
    /// but outside that range) takes a second comparison. The outcome is that of the
    /// floating-point comparisons for every thrust.
    #[inline(always)]
    pub fn within_limits(&self, thrusts: &[T; ROTORS]) -> bool {
        if T::X4::SCALAR && T::BITS32 {
            if self.unit_fitness {
                return self.within_uniform_limits(thrusts);
            }
            return self.within_limits_bits(thrusts);
        }
        T::X4::load(thrusts).all_within(T::X4::load(&self.lower), T::X4::load(&self.upper))
    }

    /// [`RotorSet::within_limits_bits`] without −0 at a zero lower limit: every representation
    /// lies in `[bits(lo), bits(hi)]`, so the thrusts are their own clamps to the limits, bit for bit.
    #[inline(always)]
    pub(crate) fn within_limits_bits_strict(&self, thrusts: &[T; ROTORS]) -> bool {
        (0..ROTORS).all(|i| self.within_limits_bits_one(thrusts, i))
    }

    /// Rotor `i` of [`RotorSet::within_limits_bits_strict`].
    #[inline(always)]
    pub(crate) fn within_limits_bits_one(&self, thrusts: &[T; ROTORS], i: usize) -> bool {
        let [lo, span, _] = &self.limit_bits;
        thrusts[i].bits32().wrapping_sub(lo[i]) <= span[i]
    }

    /// [`RotorSet::within_limits`] for a set with unit fitness (every rotor has rotor 0's limits),
    /// on 32-bit representations (for `T` with [`Real::BITS32`]).
    #[inline(always)]
    pub(crate) fn within_uniform_limits(&self, thrusts: &[T; ROTORS]) -> bool {
        debug_assert!(self.unit_fitness && T::BITS32);
        let [lo, span, alias] = self.limit_bits.map(|b| b[0]);
        let inside = |i: usize| {
            let b = thrusts[i].bits32();
            if b.wrapping_sub(lo) <= span {
                return true;
            }
            unlikely(); // outside, or −0
            b == alias
        };
        inside(0) && inside(1) && inside(2) && inside(3)
    }

    /// [`RotorSet::within_limits`] on 32-bit representations (for `T` with [`Real::BITS32`]).
    #[inline(always)]
    pub(crate) fn within_limits_bits(&self, thrusts: &[T; ROTORS]) -> bool {
        let [lo, span, alias] = &self.limit_bits;
        let inside = |i: usize| {
            let b = thrusts[i].bits32();
            if b.wrapping_sub(lo[i]) <= span[i] {
                return true;
            }
            unlikely(); // outside, or −0
            b == alias[i]
        };
        // Short-circuit: the first rotor outside ends the test.
        inside(0) && inside(1) && inside(2) && inside(3)
    }
}

/// Marks the path that calls it as the unlikely one, so that the likely one is laid out straight
/// through (`core::hint::cold_path`, stable only from Rust 1.95).
#[cold]
#[inline(always)]
fn unlikely() {}

/// One thrust-stand measurement: a command and the thrust and drag torque it produced.
///
/// `repr(C)`, so that the C ABI's array of samples is this type's slice without a copy.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StandSample<T> {
    /// Motor command u.
    pub command: T,
    /// Measured thrust, N.
    pub thrust: T,
    /// Measured drag torque magnitude, N m.
    pub torque: T,
}

/// A least-squares polynomial fit and its residuals (measured minus fitted).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PolynomialFit<T> {
    /// The fitted polynomial.
    pub poly: Quadratic<T>,
    /// Root-mean-square residual, in the measured quantity's unit.
    pub rms: T,
    /// Largest absolute residual.
    pub max_abs: T,
    /// Number of samples used.
    pub samples: usize,
}

/// The fit of both rotor polynomials, eqs. (3) and (4), from thrust-stand samples.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RotorFit<T> {
    /// f(u) of eq. (3), N.
    pub thrust: PolynomialFit<T>,
    /// τ(u) of eq. (4), N m.
    pub torque: PolynomialFit<T>,
}

impl<T: Real> RotorFit<T> {
    /// The rotor model these fits define over the command range `[u_min, u_max]`, validated as by
    /// [`RotorModel::new`].
    pub fn model(&self, u_min: T, u_max: T) -> Result<RotorModel<T>, Error> {
        RotorModel::new(self.thrust.poly, DragTorqueMap::Polynomial(self.torque.poly), u_min, u_max)
    }
}

/// Fits f(u) (eq. 3) and τ(u) (eq. 4) to thrust-stand samples by linear least squares, as the
/// paper does from its load-cell data (Figs. 3–4). Needs at least three distinct commands.
pub fn fit_rotor<T: Real>(samples: &[StandSample<T>]) -> Result<RotorFit<T>, Error> {
    let thrust = fit_quadratic(samples.iter().map(|s| (s.command, s.thrust)))?;
    let torque = fit_quadratic(samples.iter().map(|s| (s.command, s.torque)))?;
    Ok(RotorFit { thrust, torque })
}

/// Least-squares fit of `y = k2 u² + k1 u + k0` to `(u, y)` points (normal equations in a centred
/// and scaled variable, for conditioning). Needs three distinct `u`; non-finite points are refused.
pub fn fit_quadratic<T: Real, I>(points: I) -> Result<PolynomialFit<T>, Error>
where
    I: Iterator<Item = (T, T)> + Clone,
{
    let (n, mean, scale) = centre_and_scale(points.clone())?;
    let mut normal = Matrix3::<T>::zeros();
    let mut rhs = Vector3::<T>::zeros();
    for (u, y) in points.clone() {
        let x = (u - mean) / scale;
        let basis = Vector3::new(x * x, x, T::one());
        normal += basis * basis.transpose();
        rhs += basis * y;
    }
    let a = normal.try_inverse().ok_or(Error::NotEnoughSamples)? * rhs;
    // p(u) = a0 x² + a1 x + a2 with x = (u - mean)/scale, expanded in u.
    let s2 = scale * scale;
    let poly = Quadratic::new(
        a[0] / s2,
        a[1] / scale - (a[0] + a[0]) * mean / s2,
        a[0] * mean * mean / s2 - a[1] * mean / scale + a[2],
    );
    finish_fit(poly, points, n)
}

/// Least-squares fit of the purely quadratic map `y = k2 u²` of the earlier literature (the paper's
/// Fig. 3 comparison).
pub fn fit_pure_quadratic<T: Real, I>(points: I) -> Result<PolynomialFit<T>, Error>
where
    I: Iterator<Item = (T, T)> + Clone,
{
    let (n, _, _) = centre_and_scale(points.clone())?;
    let (mut suu, mut suy) = (T::zero(), T::zero());
    for (u, y) in points.clone() {
        let u2 = u * u;
        suu += u2 * u2;
        suy += u2 * y;
    }
    if suu <= T::zero() {
        return Err(Error::NotEnoughSamples);
    }
    finish_fit(Quadratic::new(suy / suu, T::zero(), T::zero()), points, n)
}

/// Count, mean and spread of the `u` values; refuses non-finite points and fewer than three
/// distinct commands.
fn centre_and_scale<T: Real, I: Iterator<Item = (T, T)>>(points: I) -> Result<(usize, T, T), Error> {
    let (mut n, mut sum, mut lo, mut hi) = (0usize, T::zero(), T::zero(), T::zero());
    for (u, y) in points {
        if !finite(u) || !finite(y) {
            return Err(Error::NonFiniteParameter);
        }
        if n == 0 {
            lo = u;
            hi = u;
        }
        lo = crate::scalar::min(lo, u);
        hi = max(hi, u);
        sum += u;
        n += 1;
    }
    if n < 3 || hi <= lo {
        return Err(Error::NotEnoughSamples);
    }
    Ok((n, sum / T::lit(n as f64), (hi - lo) * T::lit(0.5)))
}

/// Residual statistics of `poly` on the points.
fn finish_fit<T: Real, I: Iterator<Item = (T, T)>>(
    poly: Quadratic<T>,
    points: I,
    n: usize,
) -> Result<PolynomialFit<T>, Error> {
    let (mut ss, mut max_abs) = (T::zero(), T::zero());
    for (u, y) in points {
        let r = y - poly.eval(u);
        ss += r * r;
        max_abs = max(max_abs, r.abs());
    }
    let rms = (ss / T::lit(n as f64)).sqrt();
    check_finite(&[poly.k2, poly.k1, poly.k0, rms])?;
    Ok(PolynomialFit { poly, rms, max_abs, samples: n })
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    /// An AR.Drone-like rotor: 503 g vehicle, hover 1.23 N per rotor near u = 0, κ varying ~10 %.
    pub(crate) fn ardrone() -> RotorModel<f64> {
        RotorModel::new(
            Quadratic::new(0.5, 1.1, 1.2),
            DragTorqueMap::Polynomial(Quadratic::new(0.00903, 0.01929, 0.01956)),
            -1.0,
            1.0,
        )
        .unwrap()
    }

    #[test]
    fn inverse_undoes_the_thrust_map_over_the_range() {
        let m = ardrone();
        for k in 0..=100 {
            let u = -1.0 + 2.0 * k as f64 / 100.0;
            assert_relative_eq!(m.command(m.thrust(u)), u, epsilon = 1e-12);
        }
    }

    #[test]
    fn inverse_is_clamped_and_nan_safe() {
        let m = ardrone();
        assert_eq!(m.command(100.0), 1.0);
        assert_eq!(m.command(-5.0), -1.0);
        assert_eq!(m.command(f64::NAN), -1.0);
    }

    #[test]
    fn inverse_is_robust_as_k2_vanishes() {
        for k2 in [1e-3, 1e-9, 1e-15, 0.0] {
            let m =
                RotorModel::new(Quadratic::new(k2, 2.0, 1.0), DragTorqueMap::ConstantKappa(0.01), 0.0, 1.0).unwrap();
            let u = m.command(2.0);
            assert_relative_eq!(m.thrust(u), 2.0, epsilon = 1e-9);
        }
        // k1 < 0 but increasing on the range (a real brushed Crazyflie fit).
        let m =
            RotorModel::new(Quadratic::new(0.22725, -0.08345, 0.03429), DragTorqueMap::ConstantKappa(0.006), 0.3, 1.0)
                .unwrap();
        assert_relative_eq!(m.thrust(m.command(0.1)), 0.1, epsilon = 1e-12);
    }

    #[test]
    fn commands_in_place_are_the_commands_of_each_thrust() {
        let maps = [
            (Quadratic::new(0.4, 1.0, 1.0), -1.0),             // conjugate form
            (Quadratic::new(0.22725, -0.08345, 0.03429), 0.3), // direct form (k1 < 0)
            (Quadratic::new(0.0, 2.0, 0.5), 0.0),              // linear
        ];
        for (t, u_min) in maps {
            let m = RotorModel::new(t, DragTorqueMap::ConstantKappa(0.01), u_min, 1.0).unwrap();
            let f = [-1.0, 0.0, 0.02, 0.1, 0.7, 1.3, 2.0, 50.0, f64::NAN, f64::INFINITY, f64::NEG_INFINITY];
            let mut x = f;
            m.commands_in_place(&mut x);
            for (f, u) in f.iter().zip(x) {
                assert_eq!(u.to_bits(), m.command(*f).to_bits(), "{t:?} at f = {f}");
            }
        }
    }

    #[test]
    fn kappa_is_torque_over_thrust_as_in_eq_5() {
        let m = ardrone();
        for u in [-0.8, -0.2, 0.0, 0.5, 1.0] {
            let f = m.thrust(u);
            // Eq. (5) literally: u = (-k1 + sqrt(k1² - 4 k2 (k0 - f))) / (2 k2).
            let t = m.thrust_map();
            let u5 = (-t.k1 + (t.k1 * t.k1 - 4.0 * t.k2 * (t.k0 - f)).sqrt()) / (2.0 * t.k2);
            assert_relative_eq!(m.kappa(f), m.drag_torque(u5) / f, max_relative = 1e-12);
        }
        // Varies by about 10 % over the range, as Fig. 4.
        let (lo, hi) = (m.kappa(m.thrust_min()), m.kappa(m.thrust_max()));
        let variation = (hi - lo).abs() / hi.max(lo);
        assert!(variation > 0.05 && variation < 0.2, "kappa variation {variation}");
    }

    /// A rotor whose thrust map has k1 < 0 (the direct root form), with a polynomial drag torque.
    fn direct_form_rotor() -> RotorModel<f64> {
        RotorModel::new(
            Quadratic::new(0.22725, -0.08345, 0.03429),
            DragTorqueMap::Polynomial(Quadratic::new(0.0015, -0.0002, 0.0003)),
            0.3,
            1.0,
        )
        .unwrap()
    }

    proptest::proptest! {
        /// The four-rotor exact κ (root form chosen once per call) is eq. (5) literally, rotor by rotor,
        /// for both root forms; below the floor it holds κ there.
        #[test]
        fn rotor_set_kappa_is_eq_5_for_both_root_forms(
            w in proptest::array::uniform4(0.0..1.0f64),
            gamma in proptest::array::uniform4(0.7..1.0f64),
        ) {
            for m in [ardrone(), direct_form_rotor()] {
                let set = RotorSet::new(m, gamma).unwrap();
                let thrusts: [f64; 4] = core::array::from_fn(|i| gamma[i] * (m.thrust_min() + w[i] * (m.thrust_max() - m.thrust_min())));
                let kappa = set.kappa_exact(&thrusts);
                for i in 0..4 {
                    let f = (thrusts[i] / gamma[i]).max(m.kappa_floor);
                    let t = m.thrust_map();
                    let u5 = (-t.k1 + (t.k1 * t.k1 - 4.0 * t.k2 * (t.k0 - f)).max(0.0).sqrt()) / (2.0 * t.k2);
                    approx::assert_relative_eq!(kappa[i], m.drag_torque(u5) / f, max_relative = 1e-9);
                    approx::assert_relative_eq!(kappa[i], m.kappa(thrusts[i] / gamma[i]), max_relative = 1e-12);
                }
            }
        }

        /// `within_limits` and `saturated` (non-short-circuit forms) agree with the per-rotor
        /// definition; a NaN thrust is neither within the limits nor saturated.
        #[test]
        fn limit_tests_match_their_definition(
            w in proptest::array::uniform4(-0.5..1.5f64),
            nan in proptest::option::of(0usize..4),
        ) {
            let set = RotorSet::new(ardrone(), [1.0, 0.9, 0.8, 1.0]).unwrap();
            let (lo, hi) = (*set.lower(), *set.upper());
            let mut f: [f64; 4] = core::array::from_fn(|i| lo[i] + w[i] * (hi[i] - lo[i]));
            if let Some(k) = nan {
                f[k] = f64::NAN;
            }
            let within = (0..4).all(|i| f[i] >= lo[i] && f[i] <= hi[i]);
            let saturated = (0..4).any(|i| f[i] > hi[i] || f[i] < lo[i]);
            proptest::prop_assert_eq!(set.within_limits(&f), within);
            proptest::prop_assert_eq!(set.saturated(&f), saturated);
        }
    }

    /// The test on 32-bit representations is the floating-point one for every kind of thrust:
    /// limits with a zero or a positive lower end, fitness factors, ±0, subnormals, ±∞, NaN.
    #[test]
    fn limit_test_on_representations_is_the_float_test() {
        let q = |a: f32, b: f32, c: f32| Quadratic::new(a, b, c);
        let zero_min = RotorModel::new(q(0.0, 1.0, 0.0), DragTorqueMap::ConstantKappa(0.05), 0.0, 1.0).unwrap();
        let paper = RotorModel::new(q(0.5, 1.1, 1.2), DragTorqueMap::ConstantKappa(0.016), -1.0, 1.0).unwrap();
        let specials =
            [0.0, -0.0, f32::MIN_POSITIVE, 1e-40, -1e-40, f32::INFINITY, f32::NEG_INFINITY, f32::NAN, -f32::NAN];
        for set in [
            RotorSet::uniform(zero_min),
            RotorSet::new(zero_min, [1.0, 0.9, 0.8, 0.7]).unwrap(),
            RotorSet::uniform(paper),
            RotorSet::new(paper, [1.0, 0.9, 0.8, 1.1]).unwrap(),
            RotorSet::uniform(paper.with_thrust_limits(0.8, 1.6).unwrap()),
            RotorSet::uniform(zero_min.with_thrust_limits(-0.0, 0.5).unwrap()),
        ] {
            let (lo, hi) = (*set.lower(), *set.upper());
            let mut values: std::vec::Vec<f32> = specials.to_vec();
            for i in 0..4 {
                for x in [lo[i], hi[i]] {
                    values.extend([
                        x,
                        -x,
                        f32::from_bits(x.to_bits() + 1),
                        f32::from_bits(x.to_bits().wrapping_sub(1)),
                    ]);
                }
                values.extend((0..=20).map(|k| lo[i] + (hi[i] - lo[i]) * (k as f32 / 10.0 - 0.5)));
            }
            for &a in &values {
                for k in 0..4 {
                    let mut f: [f32; 4] = core::array::from_fn(|i| 0.5 * (lo[i] + hi[i]));
                    f[k] = a;
                    let float = (0..4).all(|i| f[i] >= lo[i] && f[i] <= hi[i]);
                    assert_eq!(set.within_limits_bits(&f), float, "{f:?} in [{lo:?}, {hi:?}]");
                    if set.unit_fitness() {
                        assert_eq!(set.within_uniform_limits(&f), float, "{f:?} in [{lo:?}, {hi:?}]");
                    }
                }
            }
        }
    }

    #[test]
    fn constant_kappa_is_a_special_case() {
        let m = RotorModel::new(Quadratic::new(0.4, 1.0, 1.0), DragTorqueMap::ConstantKappa(0.016), -1.0, 1.0).unwrap();
        assert_eq!(m.kappa(0.7), 0.016);
        assert_relative_eq!(m.drag_torque(0.3), 0.016 * m.thrust(0.3));
    }

    #[test]
    fn unusable_models_are_rejected_with_the_reason() {
        let kappa = DragTorqueMap::ConstantKappa(0.01);
        let q = Quadratic::new;
        assert_eq!(RotorModel::new(q(-1.0, 0.5, 1.0), kappa, -1.0, 1.0), Err(Error::ThrustNotMonotonic));
        assert_eq!(RotorModel::new(q(1.0, 0.0, 0.0), kappa, -1.0, 1.0), Err(Error::ThrustNotMonotonic));
        assert_eq!(RotorModel::new(q(0.0, 1.0, -2.0), kappa, 0.0, 1.0), Err(Error::InvalidThrustRange));
        assert_eq!(RotorModel::new(q(0.5, 1.0, 1.0), kappa, 1.0, 1.0), Err(Error::InvalidCommandRange));
        assert_eq!(RotorModel::new(q(f64::NAN, 1.0, 1.0), kappa, 0.0, 1.0), Err(Error::NonFiniteParameter));
        assert_eq!(
            RotorModel::new(q(0.5, 1.0, 1.0), DragTorqueMap::ConstantKappa(-0.01), 0.0, 1.0),
            Err(Error::InvalidDragTorque)
        );
        assert_eq!(
            RotorModel::new(q(0.5, 1.0, 1.0), DragTorqueMap::Polynomial(q(0.0, -0.02, 0.01)), 0.0, 1.0),
            Err(Error::InvalidDragTorque)
        );
        let m = ardrone();
        assert_eq!(m.with_thrust_limits(1.6, 0.8), Err(Error::InvalidThrustRange));
        assert_eq!(m.with_thrust_limits(0.0, 100.0), Err(Error::InvalidThrustRange));
        assert!(m.with_thrust_limits(0.8, 1.6).is_ok());
        assert_eq!(RotorSet::new(m, [1.0, 0.0, 1.0, 1.0]), Err(Error::InvalidFitness));
    }

    #[test]
    fn a_fit_that_dips_near_idle_is_used_on_its_increasing_part() {
        // The brushed Crazyflie fit of the shared data: vertex at u = 0.0834 / (2 * 0.22725) = 0.184.
        let t = Quadratic::new(0.22725_f64, -0.08345, 0.03429);
        let k = DragTorqueMap::ConstantKappa(0.006);
        assert_eq!(RotorModel::new(t, k, 0.0, 1.0).unwrap_err(), Error::ThrustNotMonotonic);
        let m = RotorModel::on_increasing_part(t, k, 0.0, 1.0).unwrap();
        let (lo, hi) = m.command_range();
        assert!((lo - 0.08345 / (2.0 * 0.22725)).abs() < 1e-5 && hi == 1.0);
        assert_relative_eq!(m.thrust(m.command(0.05)), 0.05, epsilon = 1e-12);
        // A map falling at the top of the range is still refused.
        let falling = Quadratic::new(-1.0, 1.0, 0.5);
        assert_eq!(RotorModel::on_increasing_part(falling, k, 0.0, 1.0).unwrap_err(), Error::ThrustNotMonotonic);
    }

    #[test]
    fn fitness_scales_limits_commands_and_kappa() {
        let m = ardrone();
        let set = RotorSet::new(m, [1.0, 0.9, 1.0, 1.1]).unwrap();
        assert_relative_eq!(set.upper()[1], 0.9 * m.thrust_max());
        assert_relative_eq!(set.lower()[3], 1.1 * m.thrust_min());
        let f = [1.2, 0.9 * 1.2, 1.2, 1.1 * 1.2];
        let u = set.commands(&f);
        assert_relative_eq!(u[1], u[0], epsilon = 1e-12);
        assert_relative_eq!(set.thrusts(&u)[3], f[3], epsilon = 1e-12);
        let k = set.kappa(&f);
        assert_relative_eq!(k[1], k[0], epsilon = 1e-12);
    }

    #[test]
    fn fit_recovers_known_polynomials() {
        let t = Quadratic::new(0.5, 1.1, 1.2);
        let d = Quadratic::new(0.00903, 0.01929, 0.01956);
        let samples: [StandSample<f64>; 21] = core::array::from_fn(|k| {
            let u = -1.0 + 0.1 * k as f64;
            // Deterministic ±1 mN / ±0.02 mN m "noise" with zero mean over the set.
            let e = if k % 2 == 0 { 1.0 } else { -1.0 } * if k == 20 { 0.0 } else { 1.0 };
            StandSample { command: u, thrust: t.eval(u) + 1e-3 * e, torque: d.eval(u) + 2e-5 * e }
        });
        let fit = fit_rotor(&samples).unwrap();
        assert_relative_eq!(fit.thrust.poly.k2, t.k2, epsilon = 5e-3);
        assert_relative_eq!(fit.thrust.poly.k1, t.k1, epsilon = 5e-3);
        assert_relative_eq!(fit.thrust.poly.k0, t.k0, epsilon = 5e-3);
        assert!(fit.thrust.rms <= 1.0e-3 + 1e-12 && fit.thrust.rms > 5e-4, "rms {}", fit.thrust.rms);
        assert!(fit.torque.max_abs <= 2.5e-5);
        let pure = fit_pure_quadratic(samples.iter().map(|s| (s.command, s.thrust))).unwrap();
        assert!(pure.rms > 10.0 * fit.thrust.rms, "the full polynomial must fit better (Fig. 3)");
        assert!(fit.model(-1.0, 1.0).is_ok());
    }

    #[test]
    fn fit_refuses_degenerate_data() {
        let same = [(0.5_f64, 1.0), (0.5, 1.1), (0.5, 0.9)];
        assert_eq!(fit_quadratic(same.iter().copied()).unwrap_err(), Error::NotEnoughSamples);
        let two = [(0.1_f64, 1.0), (0.5, 1.1)];
        assert_eq!(fit_quadratic(two.iter().copied()).unwrap_err(), Error::NotEnoughSamples);
        let nan = [(0.1_f64, 1.0), (0.5, f64::NAN), (0.7, 1.0)];
        assert_eq!(fit_quadratic(nan.iter().copied()).unwrap_err(), Error::NonFiniteParameter);
    }
}
