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
        let mut out = Self::zero();
        for (lanes, chunk) in out.0.iter_mut().zip(a.chunks_exact(4)) {
            if let Ok(chunk) = <&[T; 4]>::try_from(chunk) {
                *lanes = T::X4::load(chunk);
            }
        }
        out
    }

    /// `f` applied to each group of four lanes.
    #[inline(always)]
    pub(super) fn map(self, f: impl Fn(T::X4) -> T::X4) -> Self {
        Self([f(self.0[0]), f(self.0[1]), f(self.0[2])])
    }

    /// `f` applied to the first `groups` groups of four lanes (the others 0): the groups that hold
    /// rotors.
    #[inline(always)]
    pub(super) fn map_groups(self, groups: usize, f: impl Fn(T::X4) -> T::X4) -> Self {
        let zero = T::X4::splat(T::zero());
        let first = f(self.0[0]);
        let second = if groups > 1 { f(self.0[1]) } else { zero };
        let third = if groups > 2 { f(self.0[2]) } else { zero };
        Self([first, second, third])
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
        self.abs().max_entry()
    }

    /// Entry-wise `if self > other { a } else { b }` (`b` where unordered).
    #[inline(always)]
    pub(super) fn select_gt(self, other: Self, a: Self, b: Self) -> Self {
        let g = |k: usize| self.0[k].select_gt(other.0[k], a.0[k], b.0[k]);
        Self([g(0), g(1), g(2)])
    }

    /// Entry-wise absolute value.
    #[inline(always)]
    pub(super) fn abs(self) -> Self {
        self.map(|x| x.abs())
    }

    /// The smallest entry.
    #[inline(always)]
    pub(super) fn min_entry(self) -> T {
        self.0[0].min(self.0[1]).min(self.0[2]).min_lane()
    }

    /// The largest entry.
    #[inline(always)]
    pub(super) fn max_entry(self) -> T {
        self.0[0].max(self.0[1]).max(self.0[2]).max_lane()
    }

    /// Bit i set where entry i is greater than `x` (not where unordered).
    #[inline(always)]
    pub(super) fn gt_bits(self, x: T) -> u16 {
        let s = T::X4::splat(x);
        let b = |k: usize| self.0[k].gt_bits(s) as u16;
        b(0) | b(1) << 4 | b(2) << 8
    }

    /// The first entry equal to `x`, if any.
    #[inline(always)]
    pub(super) fn first_eq(self, x: T) -> Option<usize> {
        let s = T::X4::splat(x);
        let b = |k: usize| self.0[k].eq_bits(s) as u16;
        let bits = b(0) | b(1) << 4 | b(2) << 8;
        (bits != 0).then(|| bits.trailing_zeros() as usize)
    }

    /// `true` when every entry lies in `[lo, hi]` (a NaN entry does not).
    #[inline(always)]
    pub(super) fn all_within(self, lo: Self, hi: Self) -> bool {
        let w = |k: usize| self.0[k].all_within(lo.0[k], hi.0[k]);
        w(0) & w(1) & w(2)
    }

    /// Entry i.
    #[inline(always)]
    pub(super) fn get(self, i: usize) -> T {
        self.0[(i / 4) % 3].store()[i % 4]
    }

    /// 1 where bit i of `bits` is set, 0 elsewhere.
    #[inline(always)]
    pub(super) fn from_bits(bits: u16) -> Self {
        let b = bits as u32;
        Self([T::X4::from_bits(b), T::X4::from_bits(b >> 4), T::X4::from_bits(b >> 8)])
    }
}
