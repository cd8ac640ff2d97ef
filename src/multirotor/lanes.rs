//! Per-rotor values in groups of four lanes ([`crate::scalar::lanes`], the quad hot path's lane
//! code): the vector arithmetic of the N-rotor allocation, without branches. `V<T, G>` holds the
//! first 4 G rotor slots (G = ⌈N / 4⌉ groups hold every rotor; entries ≥ N stay 0, since every row
//! of eq. (1N) is 0 there).

use super::{PerRotor, MAX_ROTORS};
use crate::scalar::lanes::Lanes;
use crate::Real;

/// The most groups of four lanes ([`MAX_ROTORS`] / 4).
pub(super) const GROUPS: usize = MAX_ROTORS / 4;

/// The first 4 G per-rotor values of `T` (G ≤ [`GROUPS`]).
#[derive(Clone, Copy)]
pub(super) struct V<T: Real, const G: usize = GROUPS>(pub(super) [T::X4; G]);

impl<T: Real, const G: usize> V<T, G> {
    /// All entries 0.
    #[inline(always)]
    pub(super) fn zero() -> Self {
        Self::splat(T::zero())
    }

    /// All entries `x`.
    #[inline(always)]
    pub(super) fn splat(x: T) -> Self {
        Self([T::X4::splat(x); G])
    }

    /// The first 4 G entries of `a`.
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

    /// The entries as an array (0 beyond the first 4 G).
    #[inline(always)]
    pub(super) fn store(self) -> PerRotor<T> {
        let mut out = [T::zero(); MAX_ROTORS];
        for (chunk, lanes) in out.chunks_exact_mut(4).zip(self.0) {
            chunk.copy_from_slice(&lanes.store());
        }
        out
    }

    /// The entries as an array, `fill` beyond the first 4 G.
    #[inline(always)]
    pub(super) fn store_filled(self, fill: T) -> PerRotor<T> {
        let mut out = [fill; MAX_ROTORS];
        for (chunk, lanes) in out.chunks_exact_mut(4).zip(self.0) {
            chunk.copy_from_slice(&lanes.store());
        }
        out
    }

    /// `f` applied to each group of four lanes.
    #[inline(always)]
    pub(super) fn map(self, f: impl Fn(T::X4) -> T::X4) -> Self {
        Self(self.0.map(f))
    }

    /// `f` applied to the first `groups` groups of four lanes (the others 0): the groups that hold
    /// rotors.
    #[inline(always)]
    pub(super) fn map_groups(self, groups: usize, f: impl Fn(T::X4) -> T::X4) -> Self {
        let zero = T::X4::splat(T::zero());
        Self(core::array::from_fn(|k| if k < groups { f(self.0[k]) } else { zero }))
    }

    /// 1 where bit i of `bits` is set, 0 elsewhere.
    #[inline(always)]
    pub(super) fn from_bits(bits: u16) -> Self {
        Self(core::array::from_fn(|k| T::X4::from_bits((bits as u32) >> (4 * k))))
    }

    #[inline(always)]
    fn map2(self, o: Self, f: impl Fn(T::X4, T::X4) -> T::X4) -> Self {
        Self(core::array::from_fn(|k| f(self.0[k], o.0[k])))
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

    /// Entry-wise `if self > other { a } else { b }` (`b` where unordered).
    #[inline(always)]
    pub(super) fn select_gt(self, other: Self, a: Self, b: Self) -> Self {
        Self(core::array::from_fn(|k| self.0[k].select_gt(other.0[k], a.0[k], b.0[k])))
    }

    /// Entry-wise square root ([`Real::sqrt_hw`]).
    #[inline(always)]
    pub(super) fn sqrt(self) -> Self {
        self.map(|x| x.sqrt())
    }

    /// Bit i set where entry i is greater than that of `o` (not where unordered).
    #[inline(always)]
    pub(super) fn gt(self, o: Self) -> u16 {
        (0..G).fold(0, |bits, k| bits | (self.0[k].gt_bits(o.0[k]) as u16) << (4 * k))
    }

    /// Bit i set where entry i equals that of `o` (not where unordered).
    #[inline(always)]
    pub(super) fn eq(self, o: Self) -> u16 {
        (0..G).fold(0, |bits, k| bits | (self.0[k].eq_bits(o.0[k]) as u16) << (4 * k))
    }

    /// Entry-wise absolute value.
    #[inline(always)]
    pub(super) fn abs(self) -> Self {
        self.map(|x| x.abs())
    }

    /// The groups folded into one by `f`.
    #[inline(always)]
    fn fold(self, f: impl Fn(T::X4, T::X4) -> T::X4) -> T::X4 {
        let mut acc = self.0[0];
        for &x in self.0.iter().skip(1) {
            acc = f(acc, x);
        }
        acc
    }

    /// Σ_i a_i b_i (the groups summed first, then the lanes).
    #[inline(always)]
    pub(super) fn dot(self, o: Self) -> T {
        self.mul(o).fold(|a, b| a + b).sum()
    }

    /// max_i |a_i|.
    #[inline(always)]
    pub(super) fn max_abs(self) -> T {
        self.abs().max_entry()
    }

    /// The smallest entry.
    #[inline(always)]
    pub(super) fn min_entry(self) -> T {
        self.fold(|a, b| a.min(b)).min_lane()
    }

    /// The largest entry.
    #[inline(always)]
    pub(super) fn max_entry(self) -> T {
        self.fold(|a, b| a.max(b)).max_lane()
    }

    /// `true` when every entry lies in `[lo, hi]` (a NaN entry does not).
    #[inline(always)]
    pub(super) fn all_within(self, lo: Self, hi: Self) -> bool {
        (0..G).fold(true, |all, k| all & self.0[k].all_within(lo.0[k], hi.0[k]))
    }

    /// `true` when every entry is finite.
    #[inline(always)]
    pub(super) fn all_finite(self) -> bool {
        (0..G).fold(true, |all, k| all & self.0[k].all_finite())
    }

    /// Bit i set where entry i is greater than `x` (not where unordered).
    #[inline(always)]
    pub(super) fn gt_bits(self, x: T) -> u16 {
        let s = T::X4::splat(x);
        (0..G).fold(0, |bits, k| bits | (self.0[k].gt_bits(s) as u16) << (4 * k))
    }

    /// The first entry equal to `x`, if any.
    #[inline(always)]
    pub(super) fn first_eq(self, x: T) -> Option<usize> {
        let s = T::X4::splat(x);
        let bits = (0..G).fold(0u16, |bits, k| bits | (self.0[k].eq_bits(s) as u16) << (4 * k));
        (bits != 0).then(|| bits.trailing_zeros() as usize)
    }

    /// Entry i (0 beyond the first 4 G).
    #[inline(always)]
    pub(super) fn get(self, i: usize) -> T {
        self.0.get(i / 4).map_or(T::zero(), |lanes| lanes.store()[i % 4])
    }
}
