//! Thrust mixing: the rotor thrusts that achieve the desired body torques and collective thrust
//! (the *mixer inputs*), by solving eqs. (1)–(2) for f_i.
//!
//! * [`OneShotMixer`]: constant κ, one precomputed 4×4 inverse, as in the earlier literature.
//! * [`IterativeMixer`]: section IV. κ depends on thrust (eq. 5), so it starts from equal thrusts
//!   f_i = m c / 4 (eq. 13) and alternates i) κ_i = κ(f_i) and ii) the solve of (1)–(2).
//!
//! The solve uses the split of [`crate::airframe`]: the roll, pitch and thrust rows do not involve
//! κ, so their particular solution f_p is computed once per call, and each iteration only sets the
//! multiple λ of the null vector from the yaw row: λ = (η_z − Σ s_i κ_i f_p,i) / Σ s_i κ_i n_i.
//!
//! κ is the hot-path form of eq. (5), the rotor model's [`crate::rotor::kappa::KappaFit`] (within its
//! stated error of eq. 5; eq. 5 itself where no fit met the tolerance). Along the line f_p + λ n
//! the fit's polynomial form (eq. 5f) makes both sums polynomials in λ,
//! Σ s_i κ_i f_p,i = C(λ) and Σ s_i κ_i n_i = D(λ) (eq. 13λ), whose coefficients are computed once
//! per call; every iteration after the first is then λ ← (η_z − C(λ)) / D(λ), one scalar division,
//! as long as no rotor's κ is held at a limit (else that iteration evaluates κ rotor by rotor).
//! Whether a solution saturates is λ leaving the interval on which every f_i is within its
//! limits, also computed once per call. [`MixerOutput::achieved`] uses eq. (5) itself.

use crate::airframe::{Airframe, Wrench};
use crate::error::{check_finite, Error};
use crate::rotor::kappa::{horner, COEFFS};
use crate::rotor::{Kappa4, KappaJob, PolynomialKappa, RotorSet, ROTORS};
use crate::scalar::lanes::Lanes;
use crate::Real;
use nalgebra::{Matrix4, Vector4};

/// Largest accepted iteration count of the iterative mixer.
pub const MAX_ITERATIONS: u8 = 16;

/// Default iteration count: after the third iteration the yaw-torque error is negligible
/// (section VI-C).
pub const DEFAULT_ITERATIONS: u8 = 3;

/// Rotor thrusts that solve eqs. (1)–(2), in the form Algorithm 1 continues from.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Mix<T: Real> {
    /// Rotor thrusts f_i, N (may lie outside the rotor limits: saturation comes next).
    pub thrusts: [T; ROTORS],
    /// The κ_i (m) used in the last solve.
    pub kappa: [T; ROTORS],
    /// Particular solution f_p of the roll, pitch and thrust rows, N.
    pub particular: [T; ROTORS],
    /// Iterations run (1 for the one-shot mixer).
    pub iterations: u8,
}

/// A mix and the wrench its thrusts actually achieve, with κ evaluated at those thrusts by eq. (5).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MixerOutput<T: Real> {
    /// The mix.
    pub mix: Mix<T>,
    /// The wrench of eqs. (1)–(2) at the mixed thrusts with κ_i = κ(f_i) of eq. (5).
    pub achieved: Wrench<T>,
}

fn achieved<T: Real>(frame: &Airframe<T>, rotors: &RotorSet<T>, mix: Mix<T>) -> MixerOutput<T> {
    MixerOutput { mix, achieved: frame.wrench(&mix.thrusts, &rotors.kappa_exact(&mix.thrusts)) }
}

/// The one-shot mixer: κ constant for all rotors, the inverse of A(κ) of eqs. (1)–(2) precomputed.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OneShotMixer<T: Real> {
    inverse: Matrix4<T>,
    kappa: T,
}

impl<T: Real> OneShotMixer<T> {
    /// Precomputes A(κ)⁻¹ for a constant κ (m), e.g. κ at hover thrust.
    pub fn new(frame: &Airframe<T>, kappa: T) -> Result<Self, Error> {
        check_finite(&[kappa])?;
        if kappa <= T::zero() {
            return Err(Error::InvalidDragTorque);
        }
        let inverse = frame.allocation(&[kappa; ROTORS]).try_inverse().ok_or(Error::Singular)?;
        Ok(Self { inverse, kappa })
    }

    /// The constant κ, m.
    pub fn kappa(&self) -> T {
        self.kappa
    }

    /// Rotor thrusts f = A(κ)⁻¹ [η; F], N.
    #[inline(always)]
    pub fn thrusts(&self, w: &Wrench<T>) -> [T; ROTORS] {
        let v = self.inverse * Vector4::new(w.torque.x, w.torque.y, w.torque.z, w.collective_thrust);
        [v[0], v[1], v[2], v[3]]
    }

    /// The mix in the form Algorithm 1 continues from.
    #[inline(always)]
    pub fn solve(&self, frame: &Airframe<T>, w: &Wrench<T>) -> Mix<T> {
        Mix { thrusts: self.thrusts(w), kappa: [self.kappa; ROTORS], particular: frame.particular(w), iterations: 1 }
    }

    /// The mix and the wrench it actually achieves with the rotors' true κ(f).
    pub fn mix(&self, frame: &Airframe<T>, rotors: &RotorSet<T>, w: &Wrench<T>) -> MixerOutput<T> {
        achieved(frame, rotors, self.solve(frame, w))
    }
}

/// The iterative mixer of section IV (eq. 13 and the κ/solve alternation).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct IterativeMixer {
    iterations: u8,
    stop_when_saturated: bool,
}

impl Default for IterativeMixer {
    fn default() -> Self {
        Self { iterations: DEFAULT_ITERATIONS, stop_when_saturated: true }
    }
}

impl IterativeMixer {
    /// A mixer running `iterations` (1 to [`MAX_ITERATIONS`]) κ/solve steps.
    ///
    /// As in the paper (section V-A), it stops iterating as soon as a solution violates a rotor's
    /// thrust limits: Algorithm 1 will then give up the desired yaw torque anyway, so refining κ
    /// for it is wasted time. [`IterativeMixer::always_iterate`] turns that off.
    pub fn new(iterations: u8) -> Result<Self, Error> {
        if iterations == 0 || iterations > MAX_ITERATIONS {
            return Err(Error::InvalidIterations);
        }
        Ok(Self { iterations, stop_when_saturated: true })
    }

    /// The same mixer, but running all iterations even when a solution saturates.
    pub fn always_iterate(self) -> Self {
        Self { stop_when_saturated: false, ..self }
    }

    /// The configured iteration count.
    pub fn iterations(&self) -> u8 {
        self.iterations
    }

    /// Solves (1)–(2) iteratively for the desired wrench `w` (torque N m, collective thrust N).
    #[inline]
    pub fn solve<T: Real>(&self, frame: &Airframe<T>, rotors: &RotorSet<T>, w: &Wrench<T>) -> Mix<T> {
        struct Solve<'a, T: Real>(&'a IterativeMixer, &'a Airframe<T>, &'a RotorSet<T>, &'a Wrench<T>);
        impl<T: Real> KappaJob<T> for Solve<'_, T> {
            type Output = Mix<T>;
            // Inlined into the caller (one function per κ form there): the mix stays in
            // registers for Algorithm 1, and the caller's prologue is the only one.
            #[inline(always)]
            fn run(self, kappa: impl Kappa4<T>) -> Mix<T> {
                self.0.iterate::<T, 1, false>(self.1, self.2, self.3, kappa)
            }
            #[inline(always)]
            fn run_polynomial<const D: usize>(self) -> Mix<T> {
                self.0.iterate::<T, D, true>(self.1, self.2, self.3, PolynomialKappa::<T, D>(self.2))
            }
        }
        rotors.with_kappa(Solve(self, frame, rotors, w))
    }

    /// The iteration of section IV with the four-rotor κ `kappa_of`; with `POLY` that κ is eq. (5f)
    /// of degree `D` and the iterations along the null line use eq. (13λ).
    #[inline(always)]
    fn iterate<T: Real, const D: usize, const POLY: bool>(
        &self,
        frame: &Airframe<T>,
        rotors: &RotorSet<T>,
        w: &Wrench<T>,
        kappa_of: impl Kappa4<T>,
    ) -> Mix<T> {
        let fp = frame.particular(w);
        let yaw = w.torque.z;
        // Eq. (13): equal thrusts achieving the desired collective thrust, only used for κ. With
        // unit fitness factors their κ_i are equal: one evaluation, and the yaw line is that κ
        // times sums that do not wait for it.
        let equal = w.collective_thrust * T::lit(0.25);
        let (mut kappa, (c0, d)) = if kappa_of.unit_fitness(rotors) {
            let k = kappa_of.one(equal);
            ([k; ROTORS], frame.yaw_line_equal(&fp, k))
        } else {
            let k = kappa_of.at(&[equal; ROTORS]);
            (k, frame.yaw_line(&fp, &k))
        };
        let mut lambda = (yaw - c0) / d;
        let mut done = 1;
        if POLY {
            // Along the line, whether a solution saturates is λ leaving the interval on which every
            // rotor is within its limits. Both ends are tested together (`Lanes::in_range`): one
            // branch on the outcome, not one per end, whose first would go either way from call
            // to call when solutions saturate on both sides.
            let feasible = frame.null_interval(&fp, rotors.lower(), rotors.upper());
            let feasible_at = |l: T| T::X4::in_range(l, feasible.0, feasible.1);
            let within = |l: T, (lo, hi): (T, T)| (lo <= l) & (l <= hi);
            // Eq. (13λ), built at the first iteration along the line that can use it; and the λ at
            // which the κ of the last solve is still to be evaluated (it used eq. 13λ).
            let mut line: Option<(LinePolynomial<T>, (T, T))> = None;
            let mut kappa_at = None;
            while done < self.iterations && (!self.stop_when_saturated || feasible_at(lambda)) {
                let (p, unclamped) = *line.get_or_insert_with(|| LinePolynomial::new::<D>(frame, rotors, &fp));
                let (c0, d) = if within(lambda, unclamped) {
                    if D == 1 && done + 1 < self.iterations {
                        // Two iterations whose λ stay on the polynomial part: the second λ from
                        // the first by one division (eq. 13λ of degree 1 is a Möbius map).
                        let (next, after) = p.two_steps(yaw, lambda);
                        if (!self.stop_when_saturated || within(next, feasible)) && within(next, unclamped) {
                            kappa_at = Some(next);
                            lambda = after;
                            done += 2;
                            continue;
                        }
                    }
                    kappa_at = Some(lambda);
                    p.at::<D>(lambda)
                } else {
                    kappa_at = None;
                    kappa = kappa_of.at(&frame.along_null(&fp, lambda));
                    frame.yaw_line(&fp, &kappa)
                };
                lambda = (yaw - c0) / d;
                done += 1;
            }
            if let Some(l) = kappa_at {
                kappa = kappa_of.at(&frame.along_null(&fp, l));
            }
        } else {
            // Rotor by rotor: κ needs the thrusts at λ anyway, so their limits are tested on them.
            // (The limit test only branches, so that on a scalar FPU it can stop at the first
            // rotor outside its limits.)
            let sfp = frame.yaw_weights(&fp);
            while done < self.iterations {
                let f = frame.along_null(&fp, lambda);
                // One limit test: thrusts within their limits go straight on to κ, and only a
                // saturated solution asks whether to stop.
                kappa = if kappa_of.within_limits(rotors, &f) {
                    kappa_of.within(&f)
                } else if self.stop_when_saturated {
                    break;
                } else {
                    kappa_of.at(&f)
                };
                let (c0, d) = frame.yaw_line_weighted(sfp, &kappa);
                lambda = (yaw - c0) / d;
                done += 1;
            }
        }
        Mix { thrusts: frame.along_null(&fp, lambda), kappa, particular: fp, iterations: done }
    }

    /// The mix and the wrench it actually achieves with κ evaluated at the final thrusts.
    pub fn mix<T: Real>(&self, frame: &Airframe<T>, rotors: &RotorSet<T>, w: &Wrench<T>) -> MixerOutput<T> {
        achieved(frame, rotors, self.solve(frame, rotors, w))
    }
}

/// Eq. (13λ): the yaw line's sums along f_p + λ n as polynomials in λ,
/// C(λ) = Σ s_i κ_i(f_p,i + λ n_i) f_p,i and D(λ) = Σ s_i κ_i(f_p,i + λ n_i) n_i, for the polynomial
/// κ fit (eq. 5f), valid while no κ_i is held at a limit.
#[derive(Clone, Copy, Debug)]
struct LinePolynomial<T> {
    c: [T; COEFFS],
    d: [T; COEFFS],
}

impl<T: Real> LinePolynomial<T> {
    /// The coefficients for the particular solution `fp`, and the λ interval on which every rotor's
    /// κ_i is its polynomial (no clamp).
    #[inline(always)]
    fn new<const D: usize>(frame: &Airframe<T>, rotors: &RotorSet<T>, fp: &[T; ROTORS]) -> (Self, (T, T)) {
        let (a, lower, upper) = rotors.kappa_polynomial();
        let l = T::X4::load;
        let (x, n) = (l(fp), l(frame.null()));
        // Per rotor, κ_i(f_p,i + λ n_i) = Σ_m b_m λ^m: the Taylor coefficients of κ_i at f_p,i
        // (repeated synthetic division), times n_i^m.
        let mut b: [T::X4; COEFFS] = core::array::from_fn(|k| l(&a[k]));
        for m in 0..D {
            for k in (m..D).rev() {
                b[k] = b[k] + x * b[k + 1];
            }
        }
        let mut scale = T::X4::splat(T::one());
        for bm in b.iter_mut().take(D + 1) {
            *bm = *bm * scale;
            scale = scale * n;
        }
        // C_m = Σ_i s_i f_p,i b_m,i and D_m = Σ_i s_i n_i b_m,i, two m at a time.
        let (w, v) = (l(frame.directions()) * x, l(frame.yaw_null()));
        let (mut c, mut d) = ([T::zero(); COEFFS], [T::zero(); COEFFS]);
        let zero = T::X4::splat(T::zero());
        let mut m = 0;
        while m <= D {
            let next = if m < D { b[m + 1] } else { zero };
            let s = T::X4::sums(b[m] * w, next * w, b[m] * v, next * v).store();
            c[m] = s[0];
            d[m] = s[2];
            if m < D {
                c[m + 1] = s[1];
                d[m + 1] = s[3];
            }
            m += 2;
        }
        (Self { c, d }, frame.null_interval(fp, lower, upper))
    }

    /// (C(λ), D(λ)).
    #[inline(always)]
    fn at<const D: usize>(&self, lambda: T) -> (T, T) {
        (horner::<T, D>(&self.c, lambda), horner::<T, D>(&self.d, lambda))
    }

    /// Degree 1 only: the iteration's λ ↦ M(λ) = (η_z − C(λ)) / D(λ) twice from `lambda`, as
    /// (M(λ), M(M(λ))). M is the Möbius map (β + α λ) / (δ + γ λ) with β = η_z − C_0, α = −C_1,
    /// δ = D_0, γ = D_1, so M(M(λ)) = (β (δ + α) + (β γ + α²) λ) / ((δ² + γ β) + γ (δ + α) λ):
    /// its coefficients do not wait for λ, and it needs one division after λ, not two.
    #[inline(always)]
    fn two_steps(&self, yaw: T, lambda: T) -> (T, T) {
        let (c, d) = self.at::<1>(lambda);
        let next = (yaw - c) / d;
        let (beta, alpha, delta, gamma) = (yaw - self.c[0], -self.c[1], self.d[0], self.d[1]);
        let sum = delta + alpha;
        let num = beta * sum + (beta * gamma + alpha * alpha) * lambda;
        let den = (delta * delta + gamma * beta) + gamma * sum * lambda;
        (next, num / den)
    }
}

/// Which mixer a pipeline uses.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum MixerKind<T: Real> {
    /// Constant κ (m): [`OneShotMixer`].
    OneShot(OneShotMixer<T>),
    /// [`IterativeMixer`].
    Iterative(IterativeMixer),
}

impl<T: Real> MixerKind<T> {
    /// Solves (1)–(2) with this mixer.
    #[inline(always)]
    pub fn solve(&self, frame: &Airframe<T>, rotors: &RotorSet<T>, w: &Wrench<T>) -> Mix<T> {
        match self {
            MixerKind::OneShot(m) => m.solve(frame, w),
            MixerKind::Iterative(m) => m.solve(frame, rotors, w),
        }
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::reference;
    use crate::rotor::kappa::KappaForm;
    use crate::rotor::{DragTorqueMap, Quadratic, RotorModel, RotorSet};
    use approx::assert_relative_eq;
    use nalgebra::Vector3;

    fn rel_err(a: f64, b: f64) -> f64 {
        (a - b).abs() / b.abs()
    }

    #[test]
    fn unsaturated_mix_reproduces_eq_1_and_2() {
        let v = reference::paper_quadrotor::<f64>().unwrap();
        let w = Wrench::new(Vector3::new(0.05, -0.03, 0.004), 5.2);
        let out = IterativeMixer::new(8).unwrap().mix(&v.airframe, &v.rotors, &w);
        assert!(!v.rotors.saturated(&out.mix.thrusts));
        assert_relative_eq!(out.achieved.torque.x, w.torque.x, max_relative = 1e-5);
        assert_relative_eq!(out.achieved.torque.y, w.torque.y, max_relative = 1e-5);
        assert_relative_eq!(out.achieved.torque.z, w.torque.z, max_relative = 1e-5);
        assert_relative_eq!(out.achieved.collective_thrust, w.collective_thrust, max_relative = 1e-5);
    }

    #[test]
    fn one_shot_inverse_solves_the_constant_kappa_system() {
        let v = reference::paper_quadrotor::<f64>().unwrap();
        let k = 0.0163;
        let m = OneShotMixer::new(&v.airframe, k).unwrap();
        let w = Wrench::new(Vector3::new(0.02, 0.01, -0.003), 4.9);
        let f = m.thrusts(&w);
        let back = v.airframe.wrench(&f, &[k; 4]);
        assert_relative_eq!(back.torque.z, w.torque.z, max_relative = 1e-12);
        assert_relative_eq!(back.torque.x, w.torque.x, max_relative = 1e-12);
    }

    #[test]
    fn iterative_mixer_meets_yaw_where_one_shot_errs() {
        let v = reference::paper_quadrotor::<f64>().unwrap();
        let hover_kappa = v.rotors.model().kappa(v.hover_thrust_per_rotor());
        let one_shot = OneShotMixer::new(&v.airframe, hover_kappa).unwrap();
        let iterative = IterativeMixer::default();
        // Strongly differing rotor thrusts: large roll and pitch torques, moderate yaw torque.
        for (tx, ty, tz) in [(0.12, 0.0, 0.01), (0.1, -0.08, -0.008), (0.0, 0.15, 0.012)] {
            let w = Wrench::new(Vector3::new(tx, ty, tz), 5.0);
            let it = iterative.mix(&v.airframe, &v.rotors, &w);
            let os = one_shot.mix(&v.airframe, &v.rotors, &w);
            assert!(!v.rotors.saturated(&it.mix.thrusts), "case must stay unsaturated");
            let e_it = rel_err(it.achieved.torque.z, tz);
            let e_os = rel_err(os.achieved.torque.z, tz);
            println!("yaw torque error: iterative (3 it.) {:.4} %, one-shot {:.4} %", 100.0 * e_it, 100.0 * e_os);
            assert!(e_it < 0.01, "iterative yaw error {e_it}");
            assert!(e_os > 2.0 * e_it, "one-shot {e_os} should err more than iterative {e_it}");
        }
    }

    proptest::proptest! {
        /// The iterative mixer inverts eqs. (1)–(2): unsaturated mixes achieve the requested wrench
        /// with κ evaluated at the mixed thrusts, for any fitness factors.
        #[test]
        fn iterative_mixer_inverts_eq_1_and_2(
            gamma in proptest::array::uniform4(0.85f64..1.1),
            tx in -0.15f64..0.15, ty in -0.15f64..0.15, tz in -0.02f64..0.02, thrust in 3.0f64..8.0,
        ) {
            let v = reference::paper_quadrotor::<f64>().unwrap();
            let rotors = RotorSet::new(*v.rotors.model(), gamma).unwrap();
            let w = Wrench::new(Vector3::new(tx, ty, tz), thrust);
            let out = IterativeMixer::new(8).unwrap().mix(&v.airframe, &rotors, &w);
            proptest::prop_assume!(!rotors.saturated(&out.mix.thrusts));
            let a = out.achieved;
            let tol = |x: f64| 1e-5 * x.abs().max(1e-3);
            proptest::prop_assert!((a.torque.x - tx).abs() <= tol(tx) && (a.torque.y - ty).abs() <= tol(ty));
            proptest::prop_assert!((a.torque.z - tz).abs() <= tol(tz), "yaw {} vs {}", a.torque.z, tz);
            proptest::prop_assert!((a.collective_thrust - thrust).abs() <= tol(thrust));
        }
    }

    /// The paper's iteration literally (section IV): from equal thrusts (eq. 13), κ_i = κ(f_i) with
    /// the rotors' hot-path κ, then the 4×4 system A(κ) f = [η; F] of eqs. (1)–(2) solved anew.
    fn literal_iteration(frame: &Airframe<f64>, rotors: &RotorSet<f64>, w: &Wrench<f64>, n: u8) -> [f64; 4] {
        let mut f = [w.collective_thrust / 4.0; 4];
        for _ in 0..n {
            let a = frame.allocation(&rotors.kappa(&f)).try_inverse().unwrap();
            let v = a * Vector4::new(w.torque.x, w.torque.y, w.torque.z, w.collective_thrust);
            f = [v[0], v[1], v[2], v[3]];
        }
        f
    }

    proptest::proptest! {
        /// The structured solve (null line, eq. 13λ where the fit is a polynomial) is the paper's
        /// iteration, for every form of the κ fit, fitness factors and geometry included.
        #[test]
        fn structured_solve_is_the_literal_iteration(
            gamma in proptest::array::uniform4(0.8f64..1.0),
            tx in -0.3f64..0.3, ty in -0.3f64..0.3, tz in -0.02f64..0.02, thrust in 0.5f64..4.0,
            n in 1u8..6,
        ) {
            let q = Quadratic::new;
            let linear_torque = q(0.01, 0.045, 0.0);
            let rotors = [
                (q(0.0, 1.0, 0.0), linear_torque, 0.0, KappaForm::Polynomial { degree: 1 }),
                (q(0.02, 1.0, 0.0), linear_torque, 0.0, KappaForm::Polynomial { degree: 3 }),
                (q(0.5, 1.1, 1.2), q(0.00903, 0.01929, 0.01956), -1.0, KappaForm::Segmented { segments: 19, per_octave: 2 }),
                (q(0.22725, -0.08345, 0.03429), q(0.0015, -0.0002, 0.0003), 0.0, KappaForm::Exact),
            ];
            let frame = Airframe::from_rotors([[0.12, 0.2], [0.1, -0.2], [-0.14, -0.18], [-0.1, 0.22]], [1.0, -1.0, 1.0, -1.0]).unwrap();
            for (t, torque, u_min, form) in rotors {
                let m = RotorModel::on_increasing_part(t, DragTorqueMap::Polynomial(torque), u_min, 1.0).unwrap();
                proptest::prop_assert_eq!(m.kappa_fit().form(), form);
                let set = RotorSet::new(m, gamma).unwrap();
                let w = Wrench::new(Vector3::new(tx, ty, tz), thrust * m.thrust_max());
                let mix = IterativeMixer::new(n).unwrap().always_iterate().solve(&frame, &set, &w);
                let literal = literal_iteration(&frame, &set, &w, n);
                for i in 0..4 {
                    proptest::prop_assert!((mix.thrusts[i] - literal[i]).abs() <= 1e-9 * (1.0 + literal[i].abs()),
                        "{:?}: {:?} vs {:?}", m.kappa_fit().form(), mix.thrusts, literal);
                }
            }
        }
    }

    proptest::proptest! {
        /// The eq. (5s) job for rotors that share their limits with κ not held within them (the one
        /// the Cortex-M4F runs for the reference vehicle, f32 on scalar lanes) gives the general
        /// eq. (5s) job's mix bit for bit, saturated or not, in any number of iterations.
        #[test]
        fn uniform_segmented_job_is_the_segmented_job(
            tx in -0.3f32..0.3, ty in -0.3f32..0.3, tz in -0.05f32..0.05, thrust in 1.0f32..12.0,
            n in 1u8..6, fig9 in proptest::bool::ANY, always in proptest::bool::ANY,
        ) {
            use crate::rotor::{SegmentedKappa, UniformSegmentedKappa};
            let v = reference::paper_quadrotor::<f32>().unwrap();
            let model = if fig9 { v.rotors.model().with_thrust_limits(0.8, 1.6).unwrap() } else { *v.rotors.model() };
            let rotors = RotorSet::uniform(model);
            let segmented = matches!(model.kappa_fit().form(), KappaForm::Segmented { .. });
            proptest::prop_assert!(segmented);
            let w = Wrench::new(Vector3::new(tx, ty, tz), thrust);
            let mixer = if always { IterativeMixer::new(n).unwrap().always_iterate() } else { IterativeMixer::new(n).unwrap() };
            let general = mixer.iterate::<f32, 1, false>(&v.airframe, &rotors, &w, SegmentedKappa(&rotors));
            let uniform = mixer.iterate::<f32, 1, false>(&v.airframe, &rotors, &w, UniformSegmentedKappa::new(&rotors));
            let bits = |m: &Mix<f32>| (m.thrusts.map(f32::to_bits), m.kappa.map(f32::to_bits), m.iterations);
            proptest::prop_assert_eq!(bits(&general), bits(&uniform));
        }
    }

    #[test]
    fn iterations_are_validated_and_stop_on_saturation() {
        assert_eq!(IterativeMixer::new(0), Err(Error::InvalidIterations));
        assert_eq!(IterativeMixer::new(MAX_ITERATIONS + 1), Err(Error::InvalidIterations));
        let v = reference::paper_quadrotor::<f64>().unwrap();
        let w = Wrench::new(Vector3::new(0.0, 0.0, 0.5), 5.0);
        let m = IterativeMixer::new(5).unwrap();
        assert_eq!(m.solve(&v.airframe, &v.rotors, &w).iterations, 1);
        assert_eq!(m.always_iterate().solve(&v.airframe, &v.rotors, &w).iterations, 5);
    }
}
