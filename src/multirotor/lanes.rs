//! Twelve per-rotor values as three groups of four lanes ([`crate::scalar::lanes`], the quad hot
//! path's lane code): the vector arithmetic of the N-rotor allocation, without branches, on all
//! [`MAX_ROTORS`] entries (entries ≥ N stay 0, since every row of eq. (1N) is 0 there).

use super::{PerRotor, MAX_ROTORS};
use crate::scalar::lanes::Lanes;
use crate::Real;

/// Twelve values of `T`, one per rotor slot.
#[derive(Clone, Copy)]
pub(super) struct V<T: Real>(pub(super) [T::X4; 3]);

impl<T: Real> V<T> {
    /// All entries 0.
    #[inline(always)]
    pub(super) fn zero() -> Self {
        Self::splat(T::zero())
    }

    /// All entries `x`.
    #[inline(always)]
    pub(super) fn splat(x: T) -> Self {
        let s = T::X4::splat(x);
        Self([s, s, s])
    }

    /// The entries of `a`.
    #[inline(always)]
    pub(super) fn load(a: &PerRotor<T>) -> Self {
        let lanes = |k: usize| T::X4::load(&[a[4 * k], a[4 * k + 1], a[4 * k + 2], a[4 * k + 3]]);
        Self([lanes(0), lanes(1), lanes(2)])
    }

    /// The entries as an array.
    #[inline(always)]
    pub(super) fn store(self) -> PerRotor<T> {
        let mut out = [T::zero(); MAX_ROTORS];
        for (chunk, lanes) in out.chunks_exact_mut(4).zip(self.0) {
            chunk.copy_from_slice(&lanes.store());
        }
        out
    }

    /// 1 where `mask` is set, 0 elsewhere.
    #[inline(always)]
    pub(super) fn indicator(mask: &[bool; MAX_ROTORS]) -> Self {
        Self::load(&core::array::from_fn(|i| if mask[i] { T::one() } else { T::zero() }))
    }

    #[inline(always)]
    fn map2(self, o: Self, f: impl Fn(T::X4, T::X4) -> T::X4) -> Self {
        Self([f(self.0[0], o.0[0]), f(self.0[1], o.0[1]), f(self.0[2], o.0[2])])
    }

    /// Entry-wise sum.
    #[inline(always)]
    pub(super) fn add(self, o: Self) -> Self {
        self.map2(o, |a, b| a + b)
    }

    /// Entry-wise difference.
    #[inline(always)]
    pub(super) fn sub(self, o: Self) -> Self {
        self.map2(o, |a, b| a - b)
    }

    /// Entry-wise product.
    #[inline(always)]
    pub(super) fn mul(self, o: Self) -> Self {
        self.map2(o, |a, b| a * b)
    }

    /// Entry-wise quotient.
    #[inline(always)]
    pub(super) fn div(self, o: Self) -> Self {
        self.map2(o, |a, b| a / b)
    }

    /// Every entry times `a`.
    #[inline(always)]
    pub(super) fn scale(self, a: T) -> Self {
        self.mul(Self::splat(a))
    }

    /// `self + a x`.
    #[inline(always)]
    pub(super) fn axpy(self, a: T, x: Self) -> Self {
        self.add(x.scale(a))
    }

    /// Entry-wise [`crate::scalar::clamp`].
    #[inline(always)]
    pub(super) fn clamp(self, lo: Self, hi: Self) -> Self {
        self.map2(lo, |a, l| a.max(l)).map2(hi, |a, h| a.min(h))
    }

    /// Σ_i a_i b_i (lanes summed first, then the groups).
    #[inline(always)]
    pub(super) fn dot(self, o: Self) -> T {
        let p = self.mul(o);
        (p.0[0] + p.0[1] + p.0[2]).sum()
    }

    /// max_i |a_i|.
    #[inline(always)]
    pub(super) fn max_abs(self) -> T {
        let a = self.0.map(|x| x.abs());
        a[0].max(a[1]).max(a[2]).max_lane()
    }
}
