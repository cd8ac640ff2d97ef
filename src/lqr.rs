//! LQR design of the body-rate controller of Faessler, Falanga & Scaramuzza (RA-L 2017), section III.
//!
//! The linearised body-rate/torque model (eq. 9) has state `s = [ω; η]` (ω in rad/s, η in N m) and
//! input `u = η_des` (N m). Minimising the cost (eq. 10) `∫ sᵀQs + uᵀRu dt` gives the gain
//! `K_lqr` (3×6) of eq. (11); the control law is `u = −K s`, i.e. `η_des = K [ω_err; η_err]` in eq. (12).
//!
//! Everything here is `no_std` and heap-free: only statically sized nalgebra matrices are used, so the
//! Riccati solvers work on N×N blocks only (no 2N×2N Hamiltonian is ever formed):
//!
//! * CARE: the structure-preserving doubling algorithm (SDA, Chu, Fan & Lin 2005) after a Cayley
//!   transform, polished by Newton–Kleinman steps whose Lyapunov equations are solved by Cayley
//!   transform + Smith doubling.
//! * DARE: SDA started from `(A, B R⁻¹ Bᵀ, Q)`, polished by Hewer (Newton) steps whose Stein
//!   equations are solved by Smith doubling.
//! * Zero-order-hold discretisation by scaling and squaring of a Taylor series.
//!
//! Every iteration count is bounded, every result is checked to be finite, and a solution is only
//! returned when its closed loop is verified stable (Hurwitz for the CARE, Schur for the DARE).

use nalgebra::{SMatrix, Vector3};

use crate::error::check_finite;
use crate::scalar::{finite, max};
use crate::{Error, Real};

/// Maximum number of SDA doubling steps (convergence is quadratic; 64 covers a contraction factor
/// of 1 − 1e-17 per step).
const SDA_MAX_ITERATIONS: usize = 64;
/// Maximum number of Smith doubling steps of a Lyapunov/Stein solve or a stability test.
const SMITH_MAX_ITERATIONS: usize = 64;
/// Maximum number of Newton refinement steps after the SDA (a step is kept only if it lowers the
/// residual; refinement stops at the first one that does not).
const REFINE_STEPS: usize = 4;
/// Taylor order of the zero-order-hold series (on `‖A h‖_F ≤ 1/2`: truncation error < 1e-21).
const TAYLOR_ORDER: usize = 18;
/// Maximum number of squarings of the zero-order-hold discretisation.
const MAX_SQUARINGS: usize = 64;

type Square<T, const N: usize> = SMatrix<T, N, N>;
/// A standard symplectic form `(E, G, H)` of the SDA.
type Symplectic<T, const N: usize> = (Square<T, N>, Square<T, N>, Square<T, N>);

fn check_matrix<T: Real, const R: usize, const C: usize>(m: &SMatrix<T, R, C>) -> Result<(), Error> {
    check_finite(m.as_slice())
}

/// Machine epsilon of `T`.
fn eps<T: Real>() -> T {
    T::default_epsilon()
}

/// A positive floor that avoids division by zero in `f32` and `f64` alike.
fn tiny<T: Real>() -> T {
    T::lit(1.0e-30)
}

/// `(m + mᵀ) / 2`.
fn sym<T: Real, const N: usize>(m: &Square<T, N>) -> Square<T, N> {
    (m + m.transpose()) * T::lit(0.5)
}

/// `a⁻¹`; `Err(Singular)` if `a` is singular or the inverse is not finite.
///
/// Gauss–Jordan elimination with partial pivoting done by successive row swaps, so that every
/// index comes straight from a `0..N` range: the optimizer removes all bounds checks and no panic
/// path remains in firmware builds (nalgebra's general LU keeps bounds-checked pivot swaps).
fn inverse<T: Real, const N: usize>(a: &Square<T, N>) -> Result<Square<T, N>, Error> {
    let mut m: [[T; N]; N] = core::array::from_fn(|i| core::array::from_fn(|j| a[(i, j)]));
    let mut inv: [[T; N]; N] =
        core::array::from_fn(|i| core::array::from_fn(|j| if i == j { T::one() } else { T::zero() }));
    for k in 0..N {
        for r in (k + 1)..N {
            if m[r][k].abs() > m[k][k].abs() {
                m.swap(k, r);
                inv.swap(k, r);
            }
        }
        let pivot = m[k][k];
        if !(pivot.abs() > T::zero()) {
            return Err(Error::Singular);
        }
        let scale = T::one() / pivot;
        for j in 0..N {
            m[k][j] *= scale;
            inv[k][j] *= scale;
        }
        for r in 0..N {
            let f = m[r][k];
            if r != k && f != T::zero() {
                for j in 0..N {
                    let (mk, ik) = (m[k][j], inv[k][j]);
                    m[r][j] -= f * mk;
                    inv[r][j] -= f * ik;
                }
            }
        }
    }
    let x = Square::from_fn(|i, j| inv[i][j]);
    check_matrix(&x).map_err(|_| Error::Singular)?;
    Ok(x)
}

/// `a⁻¹ b`; `Err(Singular)` if `a` is singular or the result is not finite.
fn solve<T: Real, const N: usize, const K: usize>(
    a: &Square<T, N>,
    b: &SMatrix<T, N, K>,
) -> Result<SMatrix<T, N, K>, Error> {
    let x = inverse(a)? * b;
    check_matrix(&x).map_err(|_| Error::Singular)?;
    Ok(x)
}

/// Validates a Riccati problem and returns `(G, Q)` with `G = B R⁻¹ Bᵀ` and `Q` symmetrised.
/// `R` must be symmetric positive definite (`InvalidWeights` otherwise).
fn prepare<T: Real, const N: usize, const M: usize>(
    a: &Square<T, N>,
    b: &SMatrix<T, N, M>,
    q: &Square<T, N>,
    r: &Square<T, M>,
) -> Result<(Square<T, N>, Square<T, N>), Error> {
    check_matrix(a)?;
    check_matrix(b)?;
    check_matrix(q)?;
    check_matrix(r)?;
    let chol = sym(r).cholesky().ok_or(Error::InvalidWeights)?;
    let g = sym(&(b * chol.solve(&b.transpose())));
    check_matrix(&g).map_err(|_| Error::InvalidWeights)?;
    Ok((g, sym(q)))
}

/// `true` if the powers `a^(2^j)` reach Frobenius norm < 1 within the iteration bound, which proves
/// the spectral radius of `a` is < 1 (Schur stability).
fn powers_vanish<T: Real, const N: usize>(a: &Square<T, N>) -> bool {
    let mut p = *a;
    for _ in 0..SMITH_MAX_ITERATIONS {
        let n = p.norm();
        if !finite(n) {
            return false;
        }
        if n < T::one() {
            return true;
        }
        p = p * p;
    }
    false
}

/// Cayley transform `(A + pI)(A − pI)⁻¹` with `p = max(‖A‖_F, tiny)`, and `(A − pI)⁻¹`.
/// Maps the open left half-plane onto the open unit disk.
fn cayley<T: Real, const N: usize>(a: &Square<T, N>) -> Result<(Square<T, N>, Square<T, N>, T), Error> {
    let p = max(a.norm(), tiny());
    let i = Square::<T, N>::identity();
    let u = inverse(&(a - i * p))?;
    Ok(((a + i * p) * u, u, p))
}

/// Hurwitz test of a continuous closed loop via its Cayley transform.
fn check_hurwitz<T: Real, const N: usize>(ac: &Square<T, N>) -> Result<(), Error> {
    let (c, _, _) = cayley(ac).map_err(|_| Error::RiccatiNoConvergence)?;
    if powers_vanish(&c) {
        Ok(())
    } else {
        Err(Error::RiccatiNoConvergence)
    }
}

/// Solves the Stein equation `X = aᵀ X a + m` by Smith doubling (`X = Σ (aᵀ)^k m a^k`).
/// `Err(RiccatiNoConvergence)` unless `a` is Schur stable (the series converges in the bound).
fn stein<T: Real, const N: usize>(a: &Square<T, N>, m: &Square<T, N>) -> Result<Square<T, N>, Error> {
    let (mut ak, mut x) = (*a, *m);
    for _ in 0..SMITH_MAX_ITERATIONS {
        x += ak.transpose() * x * ak;
        ak = ak * ak;
        let n = ak.norm();
        if !finite(n) || check_matrix(&x).is_err() {
            return Err(Error::RiccatiNoConvergence);
        }
        if n <= eps() {
            return Ok(sym(&x));
        }
    }
    Err(Error::RiccatiNoConvergence)
}

/// Solves the Lyapunov equation `acᵀ X + X ac + m = 0` for Hurwitz `ac` by Cayley transform and
/// Smith doubling: `X = ÃᵀXÃ + M̃`, `Ã = (ac + pI)(ac − pI)⁻¹`, `M̃ = 2p (ac − pI)⁻ᵀ m (ac − pI)⁻¹`.
fn lyapunov<T: Real, const N: usize>(ac: &Square<T, N>, m: &Square<T, N>) -> Result<Square<T, N>, Error> {
    let (c, u, p) = cayley(ac).map_err(|_| Error::RiccatiNoConvergence)?;
    stein(&c, &(u.transpose() * m * u * (p + p)))
}

/// The SDA doubling loop shared by the CARE and the DARE: from a standard symplectic form
/// `(E₀, G₀, H₀)` iterate `E ← E(I+GH)⁻¹E`, `G ← G + E(I+GH)⁻¹GEᵀ`, `H ← H + Eᵀ(I+HG)⁻¹HE`;
/// `H` converges (quadratically) to the stabilizing Riccati solution.
fn sda<T: Real, const N: usize>(e0: Square<T, N>, g0: Square<T, N>, h0: Square<T, N>) -> Result<Square<T, N>, Error> {
    let (mut e, mut g, mut h) = (e0, g0, h0);
    let mut previous = T::lit(f64::INFINITY);
    for _ in 0..SDA_MAX_ITERATIONS {
        let w = Square::<T, N>::identity() + g * h;
        let w_e = solve(&w, &e)?;
        let w_ge = solve(&w, &(g * e.transpose()))?;
        let increment = e.transpose() * h * w_e;
        g = sym(&(g + e * w_ge));
        h = sym(&(h + increment));
        e *= w_e;
        check_matrix(&h).map_err(|_| Error::RiccatiNoConvergence)?;
        let (inc, size) = (increment.norm(), h.norm());
        let stalled = inc >= previous && inc <= eps::<T>().sqrt() * size;
        if inc <= T::lit(64.0) * eps::<T>() * size || stalled {
            return Ok(h);
        }
        previous = inc;
    }
    Err(Error::RiccatiNoConvergence)
}

/// Standard symplectic form of the CARE after the Cayley transform with parameter `γ > 0`
/// (derived from `Z (H_am ± γI)` with the Hamiltonian `H_am = [[A, −G], [−Q, −Aᵀ]]`):
/// `A_γ = A − γI`, `W = A_γᵀ + Q A_γ⁻¹ G`, `E₀ = I + 2γ W⁻ᵀ`, `G₀ = 2γ W⁻ᵀ G A_γ⁻ᵀ`,
/// `H₀ = 2γ W⁻¹ Q A_γ⁻¹`.
fn care_initial<T: Real, const N: usize>(
    a: &Square<T, N>,
    g: &Square<T, N>,
    q: &Square<T, N>,
    gamma: T,
) -> Result<Symplectic<T, N>, Error> {
    let i = Square::<T, N>::identity();
    let ag_inv = inverse(&(a - i * gamma))?;
    let w_inv = inverse(&(a.transpose() - i * gamma + q * ag_inv * g))?;
    let two_gamma = gamma + gamma;
    let e0 = i + w_inv.transpose() * two_gamma;
    let g0 = sym(&(w_inv.transpose() * g * ag_inv.transpose() * two_gamma));
    let h0 = sym(&(w_inv * q * ag_inv * two_gamma));
    Ok((e0, g0, h0))
}

/// SDA for the CARE, trying a few Cayley parameters around a scale estimate of the spectrum.
fn care_sda<T: Real, const N: usize>(
    a: &Square<T, N>,
    g: &Square<T, N>,
    q: &Square<T, N>,
) -> Result<Square<T, N>, Error> {
    let base = max(max(a.norm(), (g.norm() * q.norm()).sqrt()), T::lit(1.0e-6));
    for scale in [1.0, 1.9, 0.37, 4.3] {
        let attempt = care_initial(a, g, q, base * T::lit(scale)).and_then(|(e, g0, h)| sda(e, g0, h));
        if let Ok(x) = attempt {
            return Ok(x);
        }
    }
    Err(Error::RiccatiNoConvergence)
}

/// CARE residual `AᵀX + XA − XGX + Q` and its scale `max(‖Q‖_F, ‖AᵀX + XA‖_F, tiny)`.
fn care_residual_g<T: Real, const N: usize>(
    a: &Square<T, N>,
    g: &Square<T, N>,
    q: &Square<T, N>,
    x: &Square<T, N>,
) -> (Square<T, N>, T) {
    let lin = a.transpose() * x + x * a;
    let scale = max(max(q.norm(), lin.norm()), tiny());
    (lin - x * g * x + q, scale)
}

/// DARE gain `K = (R + BᵀXB)⁻¹BᵀXA` by Cholesky of `R + BᵀXB` (`Err(Singular)` unless it is
/// positive definite).
fn dare_gain_unchecked<T: Real, const N: usize, const M: usize>(
    a: &Square<T, N>,
    b: &SMatrix<T, N, M>,
    r: &Square<T, M>,
    x: &Square<T, N>,
) -> Result<SMatrix<T, M, N>, Error> {
    let bt_x = b.transpose() * x;
    let chol = sym(&(r + bt_x * b)).cholesky().ok_or(Error::Singular)?;
    let k = chol.solve(&(bt_x * a));
    check_matrix(&k).map_err(|_| Error::Singular)?;
    Ok(k)
}

/// DARE residual in the symmetric form `A_cᵀXA_c + KᵀRK + Q − X` with `K` the gain of `X` and
/// `A_c = A − BK` (identical to `AᵀXA − AᵀXB(R+BᵀXB)⁻¹BᵀXA + Q − X`), its scale
/// `max(‖Q‖_F, ‖X‖_F, ‖AᵀXA‖_F, tiny)`, and `A_c`.
fn dare_residual_parts<T: Real, const N: usize, const M: usize>(
    a: &Square<T, N>,
    b: &SMatrix<T, N, M>,
    q: &Square<T, N>,
    r: &Square<T, M>,
    x: &Square<T, N>,
) -> Result<(Square<T, N>, T, Square<T, N>), Error> {
    let k = dare_gain_unchecked(a, b, r, x)?;
    let ac = a - b * k;
    let scale = max(max(q.norm(), x.norm()), max((a.transpose() * x * a).norm(), tiny()));
    let res = sym(&(ac.transpose() * x * ac + k.transpose() * r * k + q - x));
    Ok((res, scale, ac))
}

/// The relative DARE residual of `X` (`+∞` if it cannot be evaluated).
fn dare_relative<T: Real, const N: usize, const M: usize>(
    a: &Square<T, N>,
    b: &SMatrix<T, N, M>,
    q: &Square<T, N>,
    r: &Square<T, M>,
    x: &Square<T, N>,
) -> T {
    relative(dare_residual_parts(a, b, q, r, x).map(|(res, scale, _)| (res, scale)))
}

/// Relative residual `‖res‖_F / scale`, `+∞` when it cannot be evaluated or is not finite.
fn relative<T: Real, const N: usize>(res: Result<(Square<T, N>, T), Error>) -> T {
    match res {
        Ok((r, s)) if finite(r.norm() / s) => r.norm() / s,
        _ => T::lit(f64::INFINITY),
    }
}

/// Applies up to [`REFINE_STEPS`] Newton corrections `X ← X + step(X)`, keeping a step only if it
/// lowers the relative residual, then accepts the result only if the residual is small.
fn refine<T: Real, const N: usize>(
    x0: Square<T, N>,
    step: impl Fn(&Square<T, N>) -> Result<Square<T, N>, Error>,
    residual: impl Fn(&Square<T, N>) -> T,
) -> Result<Square<T, N>, Error> {
    let (mut x, mut res) = (x0, residual(&x0));
    for _ in 0..REFINE_STEPS {
        let candidate = sym(&(x + step(&x)?));
        let res_c = residual(&candidate);
        // `relative` never returns NaN, so `>=` is a total comparison here.
        if res_c >= res {
            break;
        }
        (x, res) = (candidate, res_c);
    }
    if res <= eps::<T>().sqrt() * T::lit(10.0) {
        Ok(x)
    } else {
        Err(Error::RiccatiNoConvergence)
    }
}

/// Stabilizing solution `X` (N×N, symmetric, ≥ 0) of the continuous algebraic Riccati equation
/// `AᵀX + XA − X B R⁻¹ Bᵀ X + Q = 0`, the LQR problem of eqs. (9)-(10) for the cost
/// `∫ sᵀQs + uᵀRu dt`.
///
/// Units: if `s` has units `[s]` and `u` units `[u]`, `Q` has `1/[s]²`, `R` `1/[u]²` and `X` is in
/// cost units·s per `[s]²`. `A` is in 1/s.
///
/// Algorithm: Cayley transform + structure-preserving doubling (N×N blocks only), then Newton–Kleinman
/// refinement (Lyapunov equations by Cayley transform + Smith doubling). A may be unstable or
/// marginally stable (system (9) has eigenvalues 0 and −1/α); `(A, B)` must be stabilizable and
/// `(A, Q)` detectable.
///
/// # Errors
/// `NonFiniteParameter` for NaN/∞ entries, `InvalidWeights` if `R` is not positive definite,
/// `RiccatiNoConvergence` if the iteration does not converge within its bound, the residual stays
/// large or the closed loop `A − B R⁻¹BᵀX` is not Hurwitz.
pub fn solve_care<T: Real, const N: usize, const M: usize>(
    a: &SMatrix<T, N, N>,
    b: &SMatrix<T, N, M>,
    q: &SMatrix<T, N, N>,
    r: &SMatrix<T, M, M>,
) -> Result<SMatrix<T, N, N>, Error> {
    let (g, q) = prepare(a, b, q, r)?;
    let x0 = care_sda(a, &g, &q)?;
    let newton = |x: &Square<T, N>| lyapunov(&(a - g * x), &care_residual_g(a, &g, &q, x).0);
    let x = refine(x0, newton, |x| relative(Ok(care_residual_g(a, &g, &q, x))))?;
    check_hurwitz(&(a - g * x))?;
    Ok(x)
}

/// Stabilizing solution `X` of the discrete algebraic Riccati equation
/// `X = AᵀXA − AᵀXB(R + BᵀXB)⁻¹BᵀXA + Q` (discrete LQR of the sampled eq. (9) system).
///
/// Algorithm: SDA from `(A₀, G₀, H₀) = (A, B R⁻¹ Bᵀ, Q)`, then Hewer/Newton refinement (Stein
/// equations by Smith doubling). `(A, B)` must be stabilizable and `(A, Q)` detectable.
///
/// # Errors
/// As [`solve_care`]; the closed loop `A − B K` must be Schur stable.
pub fn solve_dare<T: Real, const N: usize, const M: usize>(
    a: &SMatrix<T, N, N>,
    b: &SMatrix<T, N, M>,
    q: &SMatrix<T, N, N>,
    r: &SMatrix<T, M, M>,
) -> Result<SMatrix<T, N, N>, Error> {
    let (g, q) = prepare(a, b, q, r)?;
    let r = sym(r);
    let x0 = sda(*a, g, q).map_err(|_| Error::RiccatiNoConvergence)?;
    let hewer = |x: &Square<T, N>| {
        let (res, _, ac) = dare_residual_parts(a, b, &q, &r, x)?;
        stein(&ac, &res)
    };
    let x = refine(x0, hewer, |x| dare_relative(a, b, &q, &r, x))?;
    let (_, _, ac) = dare_residual_parts(a, b, &q, &r, &x).map_err(|_| Error::RiccatiNoConvergence)?;
    if powers_vanish(&ac) {
        Ok(x)
    } else {
        Err(Error::RiccatiNoConvergence)
    }
}

/// Continuous LQR gain `K = R⁻¹ Bᵀ X` (M×N) from the CARE solution `X`; with system (9) this is the
/// `K_lqr` of eq. (11), in N m per (rad/s) (rate columns) and N m per N m (torque columns).
///
/// # Errors
/// `NonFiniteParameter` for NaN/∞ inputs, `Singular` if `R` is singular.
pub fn care_gain<T: Real, const N: usize, const M: usize>(
    b: &SMatrix<T, N, M>,
    r: &SMatrix<T, M, M>,
    x: &SMatrix<T, N, N>,
) -> Result<SMatrix<T, M, N>, Error> {
    check_matrix(b)?;
    check_matrix(r)?;
    check_matrix(x)?;
    solve(r, &(b.transpose() * x))
}

/// Discrete LQR gain `K = (R + BᵀXB)⁻¹ BᵀXA` (M×N) from the DARE solution `X`; for the sampled
/// system (9) it approximates eq. (11) and has the same units.
///
/// # Errors
/// `NonFiniteParameter` for NaN/∞ inputs, `Singular` if `R + BᵀXB` is not positive definite.
pub fn dare_gain<T: Real, const N: usize, const M: usize>(
    a: &SMatrix<T, N, N>,
    b: &SMatrix<T, N, M>,
    r: &SMatrix<T, M, M>,
    x: &SMatrix<T, N, N>,
) -> Result<SMatrix<T, M, N>, Error> {
    check_matrix(a)?;
    check_matrix(b)?;
    check_matrix(r)?;
    check_matrix(x)?;
    dare_gain_unchecked(a, b, r, x)
}

/// Relative CARE residual `‖AᵀX + XA − XBR⁻¹BᵀX + Q‖_F / max(‖Q‖_F, ‖AᵀX + XA‖_F, 1e-30)`
/// (dimensionless) for the LQR problem of eqs. (9)-(10). Returns `+∞` when it cannot be evaluated
/// (non-finite input, `R` not positive definite).
pub fn care_residual<T: Real, const N: usize, const M: usize>(
    a: &SMatrix<T, N, N>,
    b: &SMatrix<T, N, M>,
    q: &SMatrix<T, N, N>,
    r: &SMatrix<T, M, M>,
    x: &SMatrix<T, N, N>,
) -> T {
    let res = prepare(a, b, q, r).and_then(|(g, q)| check_matrix(x).map(|_| care_residual_g(a, &g, &q, x)));
    relative(res)
}

/// Relative DARE residual `‖AᵀXA − AᵀXB(R+BᵀXB)⁻¹BᵀXA + Q − X‖_F / max(‖Q‖_F, ‖X‖_F, ‖AᵀXA‖_F,
/// 1e-30)` (dimensionless; the scale uses the terms that cancel in the DARE). Returns `+∞` when it
/// cannot be evaluated.
pub fn dare_residual<T: Real, const N: usize, const M: usize>(
    a: &SMatrix<T, N, N>,
    b: &SMatrix<T, N, M>,
    q: &SMatrix<T, N, N>,
    r: &SMatrix<T, M, M>,
    x: &SMatrix<T, N, N>,
) -> T {
    match prepare(a, b, q, r).and_then(|(_, q)| check_matrix(x).map(|_| q)) {
        Ok(q) => dare_relative(a, b, &q, &sym(r), x),
        Err(_) => T::lit(f64::INFINITY),
    }
}

/// Exact zero-order-hold discretisation of `ṡ = A s + B u` with sample time `ts` (s):
/// `Φ = e^{A ts}`, `Γ = ∫₀^ts e^{Aτ} dτ B`, used to sample system (9).
///
/// Scaling and squaring: a Taylor series (order 18, Horner) of `Ψ(h) = ∫₀^h e^{Aτ}dτ` on
/// `h = ts/2^s` with `‖A h‖_F ≤ 1/2`, `Φ(h) = I + AΨ(h)`, then `Ψ(2h) = (I + Φ(h))Ψ(h)`,
/// `Φ(2h) = Φ(h)²`.
///
/// # Errors
/// `NonFiniteParameter` for NaN/∞ in `A`, `B` or `ts`; `InvalidSampleTime` if `ts ≤ 0`, or if
/// `‖A‖ ts` is so large that more than 64 squarings would be needed or the result overflows.
#[allow(clippy::type_complexity)]
pub fn discretize_zoh<T: Real, const N: usize, const M: usize>(
    a: &SMatrix<T, N, N>,
    b: &SMatrix<T, N, M>,
    ts: T,
) -> Result<(SMatrix<T, N, N>, SMatrix<T, N, M>), Error> {
    check_finite(&[ts])?;
    check_matrix(a)?;
    check_matrix(b)?;
    if ts <= T::zero() {
        return Err(Error::InvalidSampleTime);
    }
    let (mut h, mut squarings) = (ts, 0);
    while a.norm() * h > T::lit(0.5) {
        if squarings == MAX_SQUARINGS {
            return Err(Error::InvalidSampleTime);
        }
        h *= T::lit(0.5);
        squarings += 1;
    }
    let i = Square::<T, N>::identity();
    let ah = a * h;
    let mut series = i;
    for k in (0..TAYLOR_ORDER).rev() {
        series = i + ah * series / T::lit((k + 2) as f64);
    }
    let (mut phi, mut psi) = (i + ah * series, series * h);
    for _ in 0..squarings {
        psi = (i + phi) * psi;
        phi = phi * phi;
    }
    let gamma = psi * b;
    check_matrix(&phi).map_err(|_| Error::InvalidSampleTime)?;
    check_matrix(&gamma).map_err(|_| Error::InvalidSampleTime)?;
    Ok((phi, gamma))
}

/// Validates the diagonal inertia (kg m²) and the motor time constant α (s) of eq. (9).
fn validate_model<T: Real>(inertia: &Vector3<T>, alpha: T) -> Result<(), Error> {
    check_finite(inertia.as_slice())?;
    check_finite(&[alpha])?;
    if inertia.iter().any(|&j| j <= T::zero()) {
        return Err(Error::InvalidInertia);
    }
    if alpha <= T::zero() {
        return Err(Error::InvalidTimeConstant);
    }
    Ok(())
}

/// The linearised body-rate/torque system of eq. (9): `ṡ = A s + B η_des` with `s = [ω; η]`
/// (rad/s, N m), `A = [[0, J⁻¹], [0, −I/α]]`, `B = [0; I/α]`.
///
/// `inertia` holds the diagonal `Jxx, Jyy, Jzz` (kg m²); `alpha` is the motor time constant
/// `α = (α_up + α_down)/2` of eqs. (7)-(8) (s).
///
/// # Errors
/// `NonFiniteParameter` for NaN/∞, `InvalidInertia` if an inertia is ≤ 0, `InvalidTimeConstant` if
/// `alpha ≤ 0`.
#[allow(clippy::type_complexity)]
pub fn body_rate_system<T: Real>(
    inertia: &Vector3<T>,
    alpha: T,
) -> Result<(SMatrix<T, 6, 6>, SMatrix<T, 6, 3>), Error> {
    validate_model(inertia, alpha)?;
    let inv_alpha = T::one() / alpha;
    let inv_j = inertia.map(|j| T::one() / j);
    let a = SMatrix::<T, 6, 6>::from_fn(|row, col| match (row, col) {
        (r, c) if r < 3 && c == r + 3 => inv_j.get(r).copied().unwrap_or_else(T::zero),
        (r, c) if r >= 3 && c == r => -inv_alpha,
        _ => T::zero(),
    });
    let b = SMatrix::<T, 6, 3>::from_fn(|row, col| if row == col + 3 { inv_alpha } else { T::zero() });
    check_matrix(&a)?;
    check_matrix(&b)?;
    Ok((a, b))
}

/// Diagonal LQR weights of the cost (eq. 10): `Q = diag(q_rate, q_torque)`, `R = diag(r)`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LqrWeights<T> {
    /// Weights on the body-rate states ω_x, ω_y, ω_z, in 1/(rad/s)²; must be ≥ 0 (> 0 for a
    /// stabilizing solution to exist).
    pub q_rate: Vector3<T>,
    /// Weights on the torque states η_x, η_y, η_z, in 1/(N m)²; must be ≥ 0.
    pub q_torque: Vector3<T>,
    /// Weights on the inputs η_des,x..z, in 1/(N m)²; must be > 0 (the paper uses R = I).
    pub r: Vector3<T>,
}

impl<T: Real> LqrWeights<T> {
    /// Weights with the given `Q` diagonal and `R = I`, the paper's choice (eq. 10).
    pub fn new(q_rate: Vector3<T>, q_torque: Vector3<T>) -> Self {
        Self { q_rate, q_torque, r: Vector3::repeat(T::one()) }
    }

    /// Checks the weights of eq. (10).
    ///
    /// # Errors
    /// `NonFiniteParameter` for NaN/∞, `InvalidWeights` if a `Q` entry is < 0 or an `R` entry ≤ 0.
    pub fn validate(&self) -> Result<(), Error> {
        check_finite(self.q_rate.as_slice())?;
        check_finite(self.q_torque.as_slice())?;
        check_finite(self.r.as_slice())?;
        let q_negative = self.q_rate.iter().chain(self.q_torque.iter()).any(|&q| q < T::zero());
        if q_negative || self.r.iter().any(|&r| r <= T::zero()) {
            return Err(Error::InvalidWeights);
        }
        Ok(())
    }

    /// `(Q·scale, R·scale)` as 6×6 and 3×3 diagonal matrices.
    fn matrices(&self, scale: T) -> (SMatrix<T, 6, 6>, SMatrix<T, 3, 3>) {
        let diagonal = SMatrix::<T, 6, 1>::from_iterator(self.q_rate.iter().chain(self.q_torque.iter()).copied());
        (SMatrix::from_diagonal(&(diagonal * scale)), SMatrix::from_diagonal(&(self.r * scale)))
    }
}

/// Continuous LQR gain `K_lqr` (3×6) of eq. (11) for system (9) and cost (10), from the CARE.
/// Control law `η_des = −K s`, i.e. `η_des = K [ω_des − ω̂; η_ref − η̂]` in eq. (12).
/// Rate columns in N m/(rad/s), torque columns dimensionless (N m/N m).
///
/// # Errors
/// Those of [`body_rate_system`], [`LqrWeights::validate`] and [`solve_care`] (e.g.
/// `RiccatiNoConvergence` if a `q_rate` entry is 0: the rate integrator is then undetectable).
pub fn body_rate_gain_continuous<T: Real>(
    inertia: &Vector3<T>,
    alpha: T,
    weights: &LqrWeights<T>,
) -> Result<SMatrix<T, 3, 6>, Error> {
    weights.validate()?;
    let (a, b) = body_rate_system(inertia, alpha)?;
    let (q, r) = weights.matrices(T::one());
    let x = solve_care(&a, &b, &q, &r)?;
    care_gain(&b, &r, &x)
}

/// Discrete LQR gain (3×6) for system (9) sampled with zero-order hold at `ts` (s), from the DARE
/// with weights `Q·ts`, `R·ts` (the rectangle-rule discretisation of the cost (10)), so that it
/// converges to the continuous gain of eq. (11) as `ts → 0`. Same units and sign convention as
/// [`body_rate_gain_continuous`].
///
/// # Errors
/// Those of [`body_rate_gain_continuous`] and [`discretize_zoh`] (`InvalidSampleTime` if `ts ≤ 0`).
pub fn body_rate_gain_discrete<T: Real>(
    inertia: &Vector3<T>,
    alpha: T,
    weights: &LqrWeights<T>,
    ts: T,
) -> Result<SMatrix<T, 3, 6>, Error> {
    weights.validate()?;
    let (a, b) = body_rate_system(inertia, alpha)?;
    let (phi, gamma) = discretize_zoh(&a, &b, ts)?;
    let (q, r) = weights.matrices(ts);
    let x = solve_dare(&phi, &gamma, &q, &r)?;
    dare_gain(&phi, &gamma, &r, &x)
}

/// Closed-form continuous LQR gain `(k_ω, k_η)` of one axis of system (9): state `[ω; η]`,
/// `A = [[0, 1/J], [0, −1/α]]`, `B = [0; 1/α]`, `Q = diag(q_rate, q_torque)`, `R = r`; these are the
/// entries of eq. (11) (`k_ω` in N m/(rad/s), `k_η` dimensionless).
///
/// Derivation: write `X = [[x₁, x₂], [x₂, x₃]]`. Then `XB = [x₂; x₃]/α`, and the CARE
/// `AᵀX + XA − XBR⁻¹BᵀX + Q = 0` reads entry by entry
///
/// * (1,1): `q_rate − x₂²/(r α²) = 0` ⇒ `x₂ = α √(r q_rate)` (positive root for `X > 0`);
/// * (2,2): `2x₂/J − 2x₃/α − x₃²/(r α²) + q_torque = 0`;
/// * (1,2): `x₁/J − x₂/α − x₂x₃/(r α²) = 0` ⇒ `x₁ = J x₂ (1/α + x₃/(r α²))` (only fixes `x₁`).
///
/// The gain is `K = R⁻¹BᵀX = [x₂, x₃]/(r α)`, so `k_ω = x₂/(rα) = √(q_rate/r)`. Substituting
/// `x₃ = r α k_η` in (2,2) gives `k_η² + 2k_η − z = 0` with `z = q_torque/r + 2α k_ω/J`, whose
/// stabilizing (positive) root is `k_η = √(1 + z) − 1`, evaluated as `z / (√(1 + z) + 1)` to avoid
/// cancellation. The closed loop `s² + (1 + k_η)s/α + k_ω/(αJ)` is then Hurwitz for `q_rate > 0`.
///
/// Preconditions (not checked; this function cannot fail): `j > 0` (kg m²), `alpha > 0` (s),
/// `q_rate ≥ 0` (1/(rad/s)²), `q_torque ≥ 0` (1/(N m)²), `r > 0` (1/(N m)²), all finite. Outside
/// them the result may be NaN; validated callers should use [`body_rate_gain_continuous`].
pub fn axis_gain_closed_form<T: Real>(j: T, alpha: T, q_rate: T, q_torque: T, r: T) -> (T, T) {
    let k_rate = (q_rate / r).sqrt();
    let z = q_torque / r + (alpha + alpha) * k_rate / j;
    let k_torque = z / ((T::one() + z).sqrt() + T::one());
    (k_rate, k_torque)
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;
    use nalgebra::{Matrix2, Vector2};
    use proptest::prelude::*;

    const ALPHA: f64 = (0.011 + 0.027) / 2.0;

    fn inertia() -> Vector3<f64> {
        Vector3::new(2.5e-3, 2.5e-3, 4.0e-3)
    }

    fn weight_sets() -> [LqrWeights<f64>; 5] {
        [
            // Small weights: k_ω/J of 20, 20, 10 1/s (the crate's reference vehicle choice).
            LqrWeights::new(Vector3::new(2.5e-3, 2.5e-3, 1.6e-3), Vector3::repeat(1.0e-6)),
            LqrWeights::new(Vector3::repeat(1.0), Vector3::repeat(1.0)),
            LqrWeights::new(Vector3::new(20.0, 20.0, 5.0), Vector3::new(1.0e-3, 1.0e-3, 1.0e-3)),
            LqrWeights::new(Vector3::new(1.0e-2, 1.0e-2, 1.0e-2), Vector3::new(100.0, 100.0, 10.0)),
            LqrWeights {
                q_rate: Vector3::new(3.0, 4.0, 0.5),
                q_torque: Vector3::new(0.0, 2.0, 0.0),
                r: Vector3::new(0.5, 2.0, 1.0),
            },
        ]
    }

    fn assert_hurwitz<const N: usize>(ac: &SMatrix<f64, N, N>) {
        for l in nalgebra::DMatrix::from_column_slice(N, N, ac.as_slice()).complex_eigenvalues().iter() {
            assert!(l.re < 0.0, "closed-loop eigenvalue {l} not in the open left half-plane");
        }
    }

    fn assert_schur<const N: usize>(ac: &SMatrix<f64, N, N>) {
        for l in nalgebra::DMatrix::from_column_slice(N, N, ac.as_slice()).complex_eigenvalues().iter() {
            assert!(l.re.hypot(l.im) < 1.0, "closed-loop eigenvalue {l} not inside the unit disk");
        }
    }

    fn rel_diff<const R: usize, const C: usize>(a: &SMatrix<f64, R, C>, b: &SMatrix<f64, R, C>) -> f64 {
        (a - b).norm() / b.norm()
    }

    #[test]
    fn care_on_paper_system() {
        let (a, b) = body_rate_system(&inertia(), ALPHA).unwrap();
        for w in weight_sets() {
            let (q, r) = w.matrices(1.0);
            let x = solve_care(&a, &b, &q, &r).unwrap();
            let res = care_residual(&a, &b, &q, &r, &x);
            println!("paper CARE residual {res:e}");
            assert!(res < 1e-9, "residual {res}");
            let k = care_gain(&b, &r, &x).unwrap();
            assert_hurwitz(&(a - b * k));
        }
    }

    #[test]
    fn gain_has_block_structure_and_matches_closed_form() {
        let j = inertia();
        for w in weight_sets() {
            let k = body_rate_gain_continuous(&j, ALPHA, &w).unwrap();
            let scale = k.abs().max();
            for row in 0..3 {
                for col in 0..6 {
                    if col != row && col != row + 3 {
                        assert!(k[(row, col)].abs() < 1e-9 * scale, "K[{row},{col}] = {}", k[(row, col)]);
                    }
                }
                let (kw, ke) = axis_gain_closed_form(j[row], ALPHA, w.q_rate[row], w.q_torque[row], w.r[row]);
                assert_relative_eq!(k[(row, row)], kw, max_relative = 1e-9);
                assert_relative_eq!(k[(row, row + 3)], ke, max_relative = 1e-9, epsilon = 1e-12);
            }
        }
        let w = weight_sets()[2];
        let k = body_rate_gain_continuous(&j, ALPHA, &w).unwrap();
        assert_relative_eq!(k[(0, 0)], k[(1, 1)], max_relative = 1e-9);
        assert_relative_eq!(k[(0, 3)], k[(1, 4)], max_relative = 1e-9);
    }

    #[test]
    fn closed_form_satisfies_scalar_riccati() {
        let (j, al, q1, q2, r) = (2.5e-3, ALPHA, 3.0, 0.7, 1.3);
        let (kw, ke) = axis_gain_closed_form(j, al, q1, q2, r);
        let a = Matrix2::new(0.0, 1.0 / j, 0.0, -1.0 / al);
        let b = Vector2::new(0.0, 1.0 / al);
        let x = solve_care(&a, &b, &Matrix2::new(q1, 0.0, 0.0, q2), &SMatrix::<f64, 1, 1>::new(r)).unwrap();
        let k = care_gain(&b, &SMatrix::<f64, 1, 1>::new(r), &x).unwrap();
        assert_relative_eq!(k[0], kw, max_relative = 1e-10);
        assert_relative_eq!(k[1], ke, max_relative = 1e-10);
    }

    #[test]
    fn dare_and_discrete_gain_converge_to_continuous() {
        let j = inertia();
        for (set, w) in weight_sets().iter().enumerate() {
            let kc = body_rate_gain_continuous(&j, ALPHA, w).unwrap();
            let (a, b) = body_rate_system(&j, ALPHA).unwrap();
            let mut previous = f64::INFINITY;
            for ts in [1e-2, 1e-3, 1e-4, 1e-5] {
                let (phi, gamma) = discretize_zoh(&a, &b, ts).unwrap();
                let (q, r) = w.matrices(ts);
                let x = solve_dare(&phi, &gamma, &q, &r).unwrap();
                let res = dare_residual(&phi, &gamma, &q, &r, &x);
                assert!(res < 1e-9, "DARE residual {res} at ts {ts}");
                let kd = dare_gain(&phi, &gamma, &r, &x).unwrap();
                assert_schur(&(phi - gamma * kd));
                assert_eq!(kd, body_rate_gain_discrete(&j, ALPHA, w, ts).unwrap());
                let d = rel_diff(&kd, &kc);
                println!("weights {set}, ts={ts:e}: DARE residual {res:e}, |Kd-Kc|/|Kc| = {d:e}");
                // First-order convergence in ts: below 1 ms each decade shrinks the gap about tenfold.
                assert!(ts > 5e-4 || d < previous * 0.2, "no convergence: {d} after {previous}");
                previous = d;
            }
            assert!(previous < 5e-3, "ts = 1e-5: discrete gain off by {previous}");
        }
        // The paper-like default weights (Q = I) are within 1 % already at ts = 1e-4.
        let w = weight_sets()[1];
        let kd = body_rate_gain_discrete(&j, ALPHA, &w, 1e-4).unwrap();
        let kc = body_rate_gain_continuous(&j, ALPHA, &w).unwrap();
        assert!(rel_diff(&kd, &kc) < 1e-2);
    }

    #[test]
    fn zoh_matches_closed_forms() {
        let ts = 0.37;
        let (phi, gamma) = discretize_zoh(&Matrix2::new(0.0, 1.0, 0.0, 0.0), &Vector2::new(0.0, 1.0), ts).unwrap();
        assert_relative_eq!(phi, Matrix2::new(1.0, ts, 0.0, 1.0), epsilon = 1e-14);
        assert_relative_eq!(gamma, Vector2::new(ts * ts / 2.0, ts), epsilon = 1e-14);
        for ts in [1e-4_f64, 0.3, 3.0] {
            let a = Matrix2::new(-1.0, 0.0, 0.0, 2.0);
            let (phi, gamma) = discretize_zoh(&a, &Vector2::new(1.0, 1.0), ts).unwrap();
            let e = Matrix2::new((-ts).exp(), 0.0, 0.0, (2.0 * ts).exp());
            assert_relative_eq!(phi, e, max_relative = 1e-13);
            let g = Vector2::new(1.0 - (-ts).exp(), ((2.0 * ts).exp() - 1.0) / 2.0);
            assert_relative_eq!(gamma, g, max_relative = 1e-13);
        }
        // Rotation: A = [[0, w], [-w, 0]].
        let (w, ts) = (5.0_f64, 1.3_f64);
        let (phi, _) = discretize_zoh(&Matrix2::new(0.0, w, -w, 0.0), &Vector2::new(0.0, 1.0), ts).unwrap();
        let (s, c) = (w * ts).sin_cos();
        assert_relative_eq!(phi, Matrix2::new(c, s, -s, c), epsilon = 1e-13);
    }

    #[test]
    fn f32_agrees_with_f64() {
        let j = inertia();
        for w in weight_sets() {
            let k64 = body_rate_gain_continuous(&j, ALPHA, &w).unwrap();
            let w32 = LqrWeights { q_rate: w.q_rate.cast::<f32>(), q_torque: w.q_torque.cast(), r: w.r.cast() };
            let k32 = body_rate_gain_continuous(&j.cast::<f32>(), ALPHA as f32, &w32).unwrap();
            let d = rel_diff(&k32.cast::<f64>(), &k64);
            println!("f32 vs f64 continuous: {d:e}");
            assert!(d < 1e-3, "f32 gain off by {d}");
            for ts in [2.5e-3, 1e-3, 1e-4] {
                let kd64 = body_rate_gain_discrete(&j, ALPHA, &w, ts).unwrap();
                let kd32 = body_rate_gain_discrete(&j.cast::<f32>(), ALPHA as f32, &w32, ts as f32).unwrap();
                let d = rel_diff(&kd32.cast::<f64>(), &kd64);
                println!("f32 vs f64 discrete, ts={ts:e}: {d:e}");
                assert!(d < 1e-3, "f32 discrete gain off by {d}");
            }
        }
    }

    #[test]
    fn bad_inputs_are_errors() {
        let j = inertia();
        let w = weight_sets()[1];
        let gain = |j: Vector3<f64>, al: f64, w: LqrWeights<f64>| body_rate_gain_continuous(&j, al, &w);
        assert_eq!(gain(Vector3::new(0.0, 1e-3, 1e-3), ALPHA, w), Err(Error::InvalidInertia));
        assert_eq!(gain(Vector3::new(-1.0, 1e-3, 1e-3), ALPHA, w), Err(Error::InvalidInertia));
        assert_eq!(gain(Vector3::new(f64::NAN, 1e-3, 1e-3), ALPHA, w), Err(Error::NonFiniteParameter));
        assert_eq!(gain(j, 0.0, w), Err(Error::InvalidTimeConstant));
        assert_eq!(gain(j, f64::INFINITY, w), Err(Error::NonFiniteParameter));
        let mut bad = w;
        bad.q_rate.x = -1.0;
        assert_eq!(gain(j, ALPHA, bad), Err(Error::InvalidWeights));
        let mut bad = w;
        bad.r.z = 0.0;
        assert_eq!(gain(j, ALPHA, bad), Err(Error::InvalidWeights));
        let mut bad = w;
        bad.q_torque.y = f64::NAN;
        assert_eq!(gain(j, ALPHA, bad), Err(Error::NonFiniteParameter));
        let mut undetectable = w;
        undetectable.q_rate.y = 0.0;
        assert_eq!(gain(j, ALPHA, undetectable), Err(Error::RiccatiNoConvergence));
        for ts in [0.0, -1e-3] {
            assert_eq!(body_rate_gain_discrete(&j, ALPHA, &w, ts), Err(Error::InvalidSampleTime));
        }
        assert_eq!(body_rate_gain_discrete(&j, ALPHA, &w, f64::NAN), Err(Error::NonFiniteParameter));
        let (a, b) = body_rate_system(&j, ALPHA).unwrap();
        assert_eq!(discretize_zoh(&a, &b, 1e30), Err(Error::InvalidSampleTime));
        let (q, r) = w.matrices(1.0);
        let mut a_nan = a;
        a_nan[(0, 3)] = f64::NAN;
        assert_eq!(solve_care(&a_nan, &b, &q, &r), Err(Error::NonFiniteParameter));
        assert_eq!(solve_dare(&a_nan, &b, &q, &r), Err(Error::NonFiniteParameter));
        assert_eq!(solve_care(&a, &b, &q, &(-r)), Err(Error::InvalidWeights));
        assert!(care_residual(&a_nan, &b, &q, &r, &q).is_infinite());
        // Unstabilizable: an unstable mode that B cannot reach.
        let a2 = Matrix2::new(1.0, 0.0, 0.0, -1.0);
        let b2 = Vector2::new(0.0, 1.0);
        let (q2, r2) = (Matrix2::identity(), SMatrix::<f64, 1, 1>::identity());
        assert!(solve_care(&a2, &b2, &q2, &r2).is_err());
        assert!(solve_dare(&(a2 * 2.0), &b2, &q2, &r2).is_err());
        assert_eq!(care_gain(&b2, &SMatrix::<f64, 1, 1>::zeros(), &q2), Err(Error::Singular));
    }

    fn random_system<const N: usize, const M: usize>(
        entries: &[f64],
        weights: &[f64],
    ) -> (SMatrix<f64, N, N>, SMatrix<f64, N, M>, SMatrix<f64, N, N>, SMatrix<f64, M, M>) {
        let a = SMatrix::<f64, N, N>::from_iterator(entries.iter().copied());
        let b = SMatrix::<f64, N, M>::from_iterator(entries[N * N..].iter().copied());
        let q = SMatrix::<f64, N, N>::from_diagonal(&SMatrix::<f64, N, 1>::from_iterator(weights.iter().copied()));
        let r = SMatrix::<f64, M, M>::from_diagonal(&SMatrix::<f64, M, 1>::from_iterator(weights[N..].iter().copied()));
        (a, b, q, r)
    }

    fn check_random_care<const N: usize, const M: usize>(entries: &[f64], weights: &[f64]) {
        let (a, b, q, r) = random_system::<N, M>(entries, weights);
        let x = solve_care(&a, &b, &q, &r).unwrap();
        let res = care_residual(&a, &b, &q, &r, &x);
        assert!(res < 1e-9, "CARE residual {res}");
        assert_hurwitz(&(a - b * care_gain(&b, &r, &x).unwrap()));
    }

    fn check_random_dare<const N: usize, const M: usize>(entries: &[f64], weights: &[f64]) {
        let (a, b, q, r) = random_system::<N, M>(entries, weights);
        let x = solve_dare(&a, &b, &q, &r).unwrap();
        let res = dare_residual(&a, &b, &q, &r, &x);
        assert!(res < 1e-9, "DARE residual {res}");
        assert_schur(&(a - b * dare_gain(&a, &b, &r, &x).unwrap()));
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(256))]

        #[test]
        fn care_random_4x2(e in prop::collection::vec(-2.0..2.0f64, 24), w in prop::collection::vec(0.1..10.0f64, 6)) {
            check_random_care::<4, 2>(&e, &w);
        }

        #[test]
        fn care_random_6x3(e in prop::collection::vec(-2.0..2.0f64, 54), w in prop::collection::vec(0.1..10.0f64, 9)) {
            check_random_care::<6, 3>(&e, &w);
        }

        #[test]
        fn dare_random_4x2(e in prop::collection::vec(-1.5..1.5f64, 24), w in prop::collection::vec(0.1..10.0f64, 6)) {
            check_random_dare::<4, 2>(&e, &w);
        }

        #[test]
        fn random_inputs_never_panic(j in prop::collection::vec(-1.0..1.0f64, 3), al in -1.0..1.0f64,
                                     q in prop::collection::vec(-1.0..100.0f64, 6), ts in -1e-2..1e-1f64) {
            let w = LqrWeights { q_rate: Vector3::new(q[0], q[1], q[2]), q_torque: Vector3::new(q[3], q[4], q[5]), r: Vector3::repeat(1.0) };
            let jv = Vector3::new(j[0], j[1], j[2]);
            if let Ok(k) = body_rate_gain_continuous(&jv, al, &w) {
                prop_assert!(k.iter().all(|v| v.is_finite()));
            }
            if let Ok(k) = body_rate_gain_discrete(&jv, al, &w, ts) {
                prop_assert!(k.iter().all(|v| v.is_finite()));
            }
        }
    }
}
