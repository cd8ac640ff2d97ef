//! Four values side by side, one per rotor: the per-rotor work of the hot path written once for
//! all four rotors.
//!
//! [`Lanes`] is what that code computes with. For `f32` on x86-64 it is [`F32x4`], one SSE
//! register (SSE2 is part of the x86-64 baseline, so no feature detection is needed); everywhere
//! else it is [`Arr4`], four scalars the compiler vectorizes where it can (the Cortex-M4F's FPU is
//! scalar anyway). Both give the same results: every operation is the scalar one lane by lane,
//! with the NaN behaviour of [`super::min`] and [`super::max`] (the second operand when unordered),
//! and sums are taken in one fixed order, (x0 + x2) + (x1 + x3).

use super::{finite, Real};
use core::ops::{Add, Div, Mul, Neg, Sub};

/// Four values of `T`, one per rotor (see the module documentation).
pub trait Lanes<T: Copy>:
    Copy + Add<Output = Self> + Sub<Output = Self> + Mul<Output = Self> + Div<Output = Self> + Neg<Output = Self>
{
    /// The lanes are four separate scalars ([`Arr4`]): on a scalar FPU every select or mask of a
    /// lane is a compare, a flag transfer and a conditional move, so code that needs one lane
    /// (which rotor violates its limits the most) is cheaper as a branch per rotor there.
    const SCALAR: bool;
    /// All four lanes `x`.
    fn splat(x: T) -> Self;
    /// The lanes of an array.
    fn load(a: &[T; 4]) -> Self;
    /// The lanes as an array.
    fn store(self) -> [T; 4];
    /// Lane-wise [`super::min`].
    fn min(self, other: Self) -> Self;
    /// Lane-wise [`super::max`].
    fn max(self, other: Self) -> Self;
    /// Lane-wise `if self > 0 { if_positive } else { 0 }`.
    fn where_positive(self, if_positive: Self) -> Self;
    /// Lane-wise [`Real::sqrt_hw`].
    fn sqrt(self) -> Self;
    /// Lane-wise `if self > other { a } else { b }` (`b` where unordered).
    fn select_gt(self, other: Self, a: Self, b: Self) -> Self;
    /// Bit i set where lane i of `self` is greater than that of `other` (not where unordered).
    fn gt_bits(self, other: Self) -> u32;
    /// Bit i set where lane i of `self` equals that of `other` (not where unordered).
    fn eq_bits(self, other: Self) -> u32;
    /// Bit i set where lane i of `self` is at most that of `other` (not where unordered).
    fn le_bits(self, other: Self) -> u32;
    /// Four rows of six values transposed: lane i of output k is `rows[i][k]`.
    fn rows6(rows: [&[T; 6]; 4]) -> [Self; 6];
    /// The lanes with lane `j & 3` taken from `other`, as a mask rather than a store into memory
    /// (which a following vector load would have to wait for).
    fn replace_lane(self, j: usize, other: Self) -> Self;
    /// Lane i is 1 where bit i of `bits` is set, else 0.
    fn from_bits(bits: u32) -> Self;
    /// One of the four lanes: its index, or with SIMD lanes a mask of it, so that finding it
    /// ([`Lanes::first_max`]) and using it ([`Lanes::broadcast`], [`Lanes::replace`]) need no
    /// transfer out of the vector registers and no store into memory.
    type Lane: Copy;
    /// The lane with index `j & 3`.
    fn lane(j: usize) -> Self::Lane;
    /// The index of lane `j`.
    fn index(j: Self::Lane) -> usize;
    /// The first lane equal to [`Lanes::max_lane`] of `self`, if that is positive, and whether it
    /// is (lane 0 when it is not).
    fn first_max(self) -> (Self::Lane, bool);
    /// Lane `j` of `self` in every lane.
    fn broadcast(self, j: Self::Lane) -> Self;
    /// `self` with lane `j` taken from `other` ([`Lanes::replace_lane`]).
    fn replace(self, j: Self::Lane, other: Self) -> Self;
    /// Lane-wise absolute value.
    fn abs(self) -> Self;
    /// The sum of the lanes, (x0 + x2) + (x1 + x3).
    fn sum(self) -> T;
    /// The smallest lane, by [`super::min`] in the order of [`Lanes::sum`].
    fn min_lane(self) -> T;
    /// The largest lane, by [`super::max`] in the order of [`Lanes::sum`].
    fn max_lane(self) -> T;
    /// `[a.sum(), b.sum(), c.sum(), d.sum()]`, computed together.
    fn sums(a: Self, b: Self, c: Self, d: Self) -> Self;
    /// `true` when every lane is finite.
    fn all_finite(self) -> bool;
    /// `true` when every lane lies in `[lo, hi]` (a NaN lane does not).
    fn all_within(self, lo: Self, hi: Self) -> bool;
    /// `true` when some lane lies outside `[lo, hi]` (a NaN lane does not).
    fn any_outside(self, lo: Self, hi: Self) -> bool;
    /// `lo <= x && x <= hi` (`false` for a NaN). With SIMD lanes the two outcomes are combined
    /// so that a branch on the result is one branch, not one per end.
    fn in_range(x: T, lo: T, hi: T) -> bool;

    /// Lane-wise [`super::clamp`]: `lo` for a NaN lane.
    #[inline(always)]
    fn clamp(self, lo: Self, hi: Self) -> Self {
        self.max(lo).min(hi)
    }

    /// `(a.sum(), b.sum())`.
    #[inline(always)]
    fn sum2(a: Self, b: Self) -> (T, T) {
        let s = Self::sums(a, b, a, b).store();
        (s[0], s[1])
    }
}

/// Four scalars as [`Lanes`]: the portable form.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Arr4<T>(pub [T; 4]);

macro_rules! lanewise {
    ($ty:ident, $trait:ident, $fn:ident, $op:tt) => {
        impl<T: Real> $trait for $ty<T> {
            type Output = Self;
            #[inline(always)]
            fn $fn(self, o: Self) -> Self {
                Self(core::array::from_fn(|i| self.0[i] $op o.0[i]))
            }
        }
    };
}
lanewise!(Arr4, Add, add, +);
lanewise!(Arr4, Sub, sub, -);
lanewise!(Arr4, Mul, mul, *);
lanewise!(Arr4, Div, div, /);

impl<T: Real> Neg for Arr4<T> {
    type Output = Self;
    #[inline(always)]
    fn neg(self) -> Self {
        Self(self.0.map(|x| -x))
    }
}

impl<T: Real> Lanes<T> for Arr4<T> {
    const SCALAR: bool = true;
    #[inline(always)]
    fn splat(x: T) -> Self {
        Self([x; 4])
    }
    #[inline(always)]
    fn load(a: &[T; 4]) -> Self {
        Self(*a)
    }
    #[inline(always)]
    fn store(self) -> [T; 4] {
        self.0
    }
    #[inline(always)]
    fn min(self, o: Self) -> Self {
        Self(core::array::from_fn(|i| super::min(self.0[i], o.0[i])))
    }
    #[inline(always)]
    fn max(self, o: Self) -> Self {
        Self(core::array::from_fn(|i| super::max(self.0[i], o.0[i])))
    }
    #[inline(always)]
    fn where_positive(self, p: Self) -> Self {
        Self(core::array::from_fn(|i| if self.0[i] > T::zero() { p.0[i] } else { T::zero() }))
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        Self(self.0.map(T::sqrt_hw))
    }
    #[inline(always)]
    fn select_gt(self, o: Self, a: Self, b: Self) -> Self {
        Self(core::array::from_fn(|i| if self.0[i] > o.0[i] { a.0[i] } else { b.0[i] }))
    }
    #[inline(always)]
    fn gt_bits(self, o: Self) -> u32 {
        (0..4).fold(0, |bits, i| bits | (((self.0[i] > o.0[i]) as u32) << i))
    }
    #[inline(always)]
    fn eq_bits(self, o: Self) -> u32 {
        (0..4).fold(0, |bits, i| bits | (((self.0[i] == o.0[i]) as u32) << i))
    }
    #[inline(always)]
    fn le_bits(self, o: Self) -> u32 {
        (0..4).fold(0, |bits, i| bits | (((self.0[i] <= o.0[i]) as u32) << i))
    }
    #[inline(always)]
    fn abs(self) -> Self {
        Self(self.0.map(|x| x.abs()))
    }
    #[inline(always)]
    fn rows6(rows: [&[T; 6]; 4]) -> [Self; 6] {
        core::array::from_fn(|k| Self(rows.map(|r| r[k])))
    }
    #[inline(always)]
    fn replace_lane(self, j: usize, other: Self) -> Self {
        // A select per lane: a store into the element numbered `j` would put the array in memory.
        Self(core::array::from_fn(|i| if i == j & 3 { other.0[i] } else { self.0[i] }))
    }
    #[inline(always)]
    fn from_bits(bits: u32) -> Self {
        Self(core::array::from_fn(|i| if bits >> i & 1 != 0 { T::one() } else { T::zero() }))
    }
    type Lane = usize;
    #[inline(always)]
    fn lane(j: usize) -> usize {
        j & 3
    }
    #[inline(always)]
    fn index(j: usize) -> usize {
        j
    }
    #[inline(always)]
    fn first_max(self) -> (usize, bool) {
        let most = self.gt_bits(Self::splat(T::zero())) & self.eq_bits(Self::splat(self.max_lane()));
        ((most.trailing_zeros() & 3) as usize, most != 0)
    }
    #[inline(always)]
    fn broadcast(self, j: usize) -> Self {
        Self::splat(self.0[j & 3])
    }
    #[inline(always)]
    fn replace(self, j: usize, other: Self) -> Self {
        self.replace_lane(j, other)
    }
    #[inline(always)]
    fn sum(self) -> T {
        let x = self.0;
        (x[0] + x[2]) + (x[1] + x[3])
    }
    #[inline(always)]
    fn min_lane(self) -> T {
        let x = self.0;
        super::min(super::min(x[0], x[2]), super::min(x[1], x[3]))
    }
    #[inline(always)]
    fn max_lane(self) -> T {
        let x = self.0;
        super::max(super::max(x[0], x[2]), super::max(x[1], x[3]))
    }
    #[inline(always)]
    fn sums(a: Self, b: Self, c: Self, d: Self) -> Self {
        Self([a.sum(), b.sum(), c.sum(), d.sum()])
    }
    #[inline(always)]
    fn sum2(a: Self, b: Self) -> (T, T) {
        (a.sum(), b.sum())
    }
    #[inline(always)]
    fn all_finite(self) -> bool {
        self.0.iter().fold(true, |all, &x| all & finite(x))
    }
    #[inline(always)]
    fn all_within(self, lo: Self, hi: Self) -> bool {
        // Short-circuit: on a scalar FPU each comparison is a compare and a flag transfer, and
        // the first lane outside can end the test.
        let [x0, x1, x2, x3] = self.0;
        let ([l0, l1, l2, l3], [h0, h1, h2, h3]) = (lo.0, hi.0);
        x0 >= l0 && x0 <= h0 && x1 >= l1 && x1 <= h1 && x2 >= l2 && x2 <= h2 && x3 >= l3 && x3 <= h3
    }
    #[inline(always)]
    fn any_outside(self, lo: Self, hi: Self) -> bool {
        (0..4).fold(false, |any, i| any | (self.0[i] < lo.0[i]) | (self.0[i] > hi.0[i]))
    }
    #[inline(always)]
    fn in_range(x: T, lo: T, hi: T) -> bool {
        (lo <= x) & (x <= hi)
    }
}

#[cfg(target_arch = "x86_64")]
pub use sse::F32x4;

/// Four `f32` in one SSE register.
#[cfg(target_arch = "x86_64")]
mod sse {
    use super::Lanes;
    use core::arch::x86_64::*;
    use core::ops::{Add, Div, Mul, Neg, Sub};

    /// Four `f32` in one SSE register ([`Lanes`] for `f32` on x86-64).
    #[derive(Clone, Copy, Debug)]
    pub struct F32x4(__m128);

    // SAFETY (every `unsafe` block below): the intrinsics used are SSE and SSE2, which every x86-64
    // processor has (they are enabled for the target by default); loads and stores go through
    // references to `[f32; 4]`, so they are in bounds (the unaligned forms are used).

    macro_rules! sse_op {
        ($trait:ident, $fn:ident, $intrinsic:ident) => {
            impl $trait for F32x4 {
                type Output = Self;
                #[inline(always)]
                fn $fn(self, o: Self) -> Self {
                    Self(unsafe { $intrinsic(self.0, o.0) })
                }
            }
        };
    }
    sse_op!(Add, add, _mm_add_ps);
    sse_op!(Sub, sub, _mm_sub_ps);
    sse_op!(Mul, mul, _mm_mul_ps);
    sse_op!(Div, div, _mm_div_ps);

    impl Neg for F32x4 {
        type Output = Self;
        #[inline(always)]
        fn neg(self) -> Self {
            Self(unsafe { _mm_xor_ps(self.0, _mm_set1_ps(-0.0)) })
        }
    }

    /// `[a + c, b + d, a + c, b + d]` of `[a, b, c, d]` (the first half of a horizontal sum).
    #[inline(always)]
    fn fold_halves(x: __m128) -> __m128 {
        unsafe { _mm_add_ps(x, _mm_movehl_ps(x, x)) }
    }

    impl Lanes<f32> for F32x4 {
        const SCALAR: bool = false;
        #[inline(always)]
        fn splat(x: f32) -> Self {
            Self(unsafe { _mm_set1_ps(x) })
        }
        #[inline(always)]
        fn load(a: &[f32; 4]) -> Self {
            Self(unsafe { _mm_loadu_ps(a.as_ptr()) })
        }
        #[inline(always)]
        fn store(self) -> [f32; 4] {
            let mut a = [0.0; 4];
            unsafe { _mm_storeu_ps(a.as_mut_ptr(), self.0) };
            a
        }
        #[inline(always)]
        fn min(self, o: Self) -> Self {
            // minps returns its second operand when the two are unordered, as `scalar::min` does.
            Self(unsafe { _mm_min_ps(self.0, o.0) })
        }
        #[inline(always)]
        fn max(self, o: Self) -> Self {
            Self(unsafe { _mm_max_ps(self.0, o.0) })
        }
        #[inline(always)]
        fn where_positive(self, p: Self) -> Self {
            Self(unsafe { _mm_and_ps(_mm_cmpgt_ps(self.0, _mm_setzero_ps()), p.0) })
        }
        #[inline(always)]
        fn sqrt(self) -> Self {
            // sqrtps is correctly rounded, as f32::sqrt is.
            Self(unsafe { _mm_sqrt_ps(self.0) })
        }
        #[inline(always)]
        fn select_gt(self, o: Self, a: Self, b: Self) -> Self {
            unsafe {
                let m = _mm_cmpgt_ps(self.0, o.0);
                Self(_mm_or_ps(_mm_and_ps(m, a.0), _mm_andnot_ps(m, b.0)))
            }
        }
        #[inline(always)]
        fn gt_bits(self, o: Self) -> u32 {
            unsafe { _mm_movemask_ps(_mm_cmpgt_ps(self.0, o.0)) as u32 }
        }
        #[inline(always)]
        fn eq_bits(self, o: Self) -> u32 {
            unsafe { _mm_movemask_ps(_mm_cmpeq_ps(self.0, o.0)) as u32 }
        }
        #[inline(always)]
        fn le_bits(self, o: Self) -> u32 {
            unsafe { _mm_movemask_ps(_mm_cmple_ps(self.0, o.0)) as u32 }
        }
        #[inline(always)]
        fn abs(self) -> Self {
            Self(unsafe { _mm_andnot_ps(_mm_set1_ps(-0.0), self.0) })
        }
        #[inline(always)]
        fn replace_lane(self, j: usize, other: Self) -> Self {
            unsafe {
                let m = _mm_castsi128_ps(_mm_cmpeq_epi32(_mm_set_epi32(3, 2, 1, 0), _mm_set1_epi32((j & 3) as i32)));
                Self(_mm_or_ps(_mm_and_ps(m, other.0), _mm_andnot_ps(m, self.0)))
            }
        }
        #[inline(always)]
        fn from_bits(bits: u32) -> Self {
            unsafe {
                let lane = _mm_and_si128(_mm_set1_epi32(bits as i32), _mm_set_epi32(8, 4, 2, 1));
                let clear = _mm_castsi128_ps(_mm_cmpeq_epi32(lane, _mm_setzero_si128()));
                Self(_mm_andnot_ps(clear, _mm_set1_ps(1.0)))
            }
        }
        /// All bits set in the lane, clear in the other three.
        type Lane = F32x4;
        #[inline(always)]
        fn lane(j: usize) -> F32x4 {
            unsafe {
                Self(_mm_castsi128_ps(_mm_cmpeq_epi32(_mm_set_epi32(3, 2, 1, 0), _mm_set1_epi32((j & 3) as i32))))
            }
        }
        #[inline(always)]
        fn index(j: F32x4) -> usize {
            unsafe { (_mm_movemask_ps(j.0) as u32).trailing_zeros() as usize & 3 }
        }
        #[inline(always)]
        fn first_max(self) -> (F32x4, bool) {
            unsafe {
                let largest = _mm_cmpeq_ps(self.0, _mm_set1_ps(self.max_lane()));
                let most = _mm_castps_si128(_mm_and_ps(largest, _mm_cmpgt_ps(self.0, _mm_setzero_ps())));
                // The first of those lanes: clear every lane above a set one (lanes shifted up by
                // one, two and three).
                let above = _mm_or_si128(
                    _mm_slli_si128::<4>(most),
                    _mm_or_si128(_mm_slli_si128::<8>(most), _mm_slli_si128::<12>(most)),
                );
                let first = Self(_mm_castsi128_ps(_mm_andnot_si128(above, most)));
                (first, _mm_movemask_ps(_mm_castsi128_ps(most)) != 0)
            }
        }
        #[inline(always)]
        fn broadcast(self, j: F32x4) -> Self {
            unsafe {
                // The other lanes cleared, then the lanes or-ed across halves and pairs.
                let x = _mm_and_ps(j.0, self.0);
                let x = _mm_or_ps(x, _mm_shuffle_ps::<0b01_00_11_10>(x, x));
                Self(_mm_or_ps(x, _mm_shuffle_ps::<0b10_11_00_01>(x, x)))
            }
        }
        #[inline(always)]
        fn replace(self, j: F32x4, other: Self) -> Self {
            unsafe { Self(_mm_or_ps(_mm_and_ps(j.0, other.0), _mm_andnot_ps(j.0, self.0))) }
        }
        #[inline(always)]
        fn rows6(rows: [&[f32; 6]; 4]) -> [Self; 6] {
            unsafe {
                // Values 0-3 and 2-5 of every row (two in-bounds unaligned loads), each four
                // transposed; of the second four only 4 and 5 are new.
                let lo = rows.map(|r| _mm_loadu_ps(r.as_ptr()));
                let hi = rows.map(|r| _mm_loadu_ps(r.as_ptr().add(2)));
                let (t0, t1) = (_mm_unpacklo_ps(lo[0], lo[1]), _mm_unpacklo_ps(lo[2], lo[3]));
                let (t2, t3) = (_mm_unpackhi_ps(lo[0], lo[1]), _mm_unpackhi_ps(lo[2], lo[3]));
                let (u0, u1) = (_mm_unpackhi_ps(hi[0], hi[1]), _mm_unpackhi_ps(hi[2], hi[3]));
                [
                    Self(_mm_movelh_ps(t0, t1)),
                    Self(_mm_movehl_ps(t1, t0)),
                    Self(_mm_movelh_ps(t2, t3)),
                    Self(_mm_movehl_ps(t3, t2)),
                    Self(_mm_movelh_ps(u0, u1)),
                    Self(_mm_movehl_ps(u1, u0)),
                ]
            }
        }
        #[inline(always)]
        fn sum(self) -> f32 {
            unsafe {
                let h = fold_halves(self.0);
                _mm_cvtss_f32(_mm_add_ss(h, _mm_shuffle_ps::<0b01>(h, h)))
            }
        }
        #[inline(always)]
        fn min_lane(self) -> f32 {
            unsafe {
                let h = _mm_min_ps(self.0, _mm_movehl_ps(self.0, self.0));
                _mm_cvtss_f32(_mm_min_ss(h, _mm_shuffle_ps::<0b01>(h, h)))
            }
        }
        #[inline(always)]
        fn max_lane(self) -> f32 {
            unsafe {
                let h = _mm_max_ps(self.0, _mm_movehl_ps(self.0, self.0));
                _mm_cvtss_f32(_mm_max_ss(h, _mm_shuffle_ps::<0b01>(h, h)))
            }
        }
        #[inline(always)]
        fn sums(a: Self, b: Self, c: Self, d: Self) -> Self {
            unsafe {
                // [a0 + a2, b0 + b2, a1 + a3, b1 + b3] and the same for c, d; then add the pairs.
                let ab = _mm_add_ps(_mm_unpacklo_ps(a.0, b.0), _mm_unpackhi_ps(a.0, b.0));
                let cd = _mm_add_ps(_mm_unpacklo_ps(c.0, d.0), _mm_unpackhi_ps(c.0, d.0));
                Self(_mm_add_ps(_mm_movelh_ps(ab, cd), _mm_movehl_ps(cd, ab)))
            }
        }
        #[inline(always)]
        fn all_finite(self) -> bool {
            unsafe { _mm_movemask_ps(_mm_cmpeq_ps(_mm_sub_ps(self.0, self.0), _mm_setzero_ps())) == 0b1111 }
        }
        #[inline(always)]
        fn all_within(self, lo: Self, hi: Self) -> bool {
            unsafe { _mm_movemask_ps(_mm_and_ps(_mm_cmpge_ps(self.0, lo.0), _mm_cmple_ps(self.0, hi.0))) == 0b1111 }
        }
        #[inline(always)]
        fn any_outside(self, lo: Self, hi: Self) -> bool {
            unsafe { _mm_movemask_ps(_mm_or_ps(_mm_cmplt_ps(self.0, lo.0), _mm_cmpgt_ps(self.0, hi.0))) != 0 }
        }
        #[inline(always)]
        fn in_range(x: f32, lo: f32, hi: f32) -> bool {
            // Two scalar comparisons whose outcomes (0 or 1, 0 when unordered) are combined as
            // integers: the optimizer does not split a test of that into a branch per end.
            unsafe {
                let (x, lo, hi) = (_mm_set1_ps(x), _mm_set1_ps(lo), _mm_set1_ps(hi));
                _mm_ucomile_ss(lo, x) & _mm_ucomile_ss(x, hi) != 0
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The SSE form gives the portable form's results, NaN and infinities included.
    #[cfg(target_arch = "x86_64")]
    #[test]
    fn sse_lanes_are_the_portable_lanes() {
        let cases: [[f32; 4]; 5] = [
            [1.5, -2.25, 3.0e-3, 7.0e5],
            [f32::NAN, 1.0, -1.0, 0.0],
            [f32::INFINITY, -0.0, 2.0, f32::NEG_INFINITY],
            [0.1, 0.2, 0.3, 0.4],
            [-5.0, 5.0, f32::NAN, 1e-30],
        ];
        let bits = |a: [f32; 4]| a.map(f32::to_bits);
        for a in cases {
            for b in cases {
                let (p, q) = (Arr4(a), Arr4(b));
                let (x, y) = (F32x4::load(&a), F32x4::load(&b));
                assert_eq!(bits((x + y).store()), bits((p + q).store()));
                assert_eq!(bits((x * y - x / y).store()), bits((p * q - p / q).store()));
                assert_eq!(bits(x.min(y).store()), bits(p.min(q).store()), "{a:?} {b:?}");
                assert_eq!(bits(x.max(y).store()), bits(p.max(q).store()));
                assert_eq!(
                    bits(x.clamp(y, y + F32x4::splat(1.0)).store()),
                    bits(p.clamp(q, q + Arr4::splat(1.0)).store())
                );
                assert_eq!(bits(x.where_positive(y).store()), bits(p.where_positive(q).store()));
                assert_eq!(bits((-x).store()), bits((-p).store()));
                assert_eq!(bits(x.sqrt().store()), bits(p.sqrt().store()));
                assert_eq!(bits(x.select_gt(y, x + y, x - y).store()), bits(p.select_gt(q, p + q, p - q).store()));
                assert_eq!((x.gt_bits(y), x.eq_bits(y)), (p.gt_bits(q), p.eq_bits(q)));
                assert_eq!(x.le_bits(y), p.le_bits(q));
                assert_eq!(bits(x.abs().store()), bits(p.abs().store()));
                for j in 0..6 {
                    assert_eq!(bits(x.replace_lane(j, y).store()), bits(p.replace_lane(j, q).store()));
                }
                let rows: [[f32; 6]; 4] =
                    core::array::from_fn(|i| core::array::from_fn(|k| a[k % 4] + (i * 10 + k) as f32));
                let refs = [&rows[0], &rows[1], &rows[2], &rows[3]];
                for (sse, portable) in F32x4::rows6(refs).iter().zip(Arr4::rows6(refs)) {
                    assert_eq!(bits(sse.store()), bits(portable.store()));
                }
                assert_eq!(x.sum().to_bits(), p.sum().to_bits());
                assert_eq!(x.min_lane().to_bits(), p.min_lane().to_bits());
                assert_eq!(x.max_lane().to_bits(), p.max_lane().to_bits());
                assert_eq!(bits(F32x4::sums(x, y, y, x).store()), bits(Arr4::sums(p, q, q, p).store()));
                assert_eq!(x.all_finite(), p.all_finite());
                assert_eq!(x.all_within(y, y + F32x4::splat(2.0)), p.all_within(q, q + Arr4::splat(2.0)));
                assert_eq!(x.any_outside(y, y + F32x4::splat(2.0)), p.any_outside(q, q + Arr4::splat(2.0)));
                let (first, any) = (x - y).first_max();
                assert_eq!((F32x4::index(first), any), (p - q).first_max(), "{a:?} {b:?}");
                for j in 0..4 {
                    let (sj, pj) = (F32x4::lane(j), Arr4::<f32>::lane(j));
                    assert_eq!(F32x4::index(sj), j);
                    assert_eq!(bits(x.broadcast(sj).store()), bits(p.broadcast(pj).store()));
                    assert_eq!(bits(x.replace(sj, y).store()), bits(p.replace(pj, q).store()));
                }
                for (u, v, w) in [(a[0], b[0], b[1]), (a[1], a[2], b[3]), (b[2], a[3], a[0])] {
                    assert_eq!(F32x4::in_range(u, v, w), Arr4::in_range(u, v, w), "{u} in [{v}, {w}]");
                    assert_eq!(F32x4::in_range(u, u, w), Arr4::in_range(u, u, w));
                    assert_eq!(F32x4::in_range(u, v, u), Arr4::in_range(u, v, u));
                }
            }
        }
        for ties in [[1.0, 2.0, 2.0, 0.0], [3.0, 1.0, 3.0, 3.0], [-1.0, 2.0, f32::NAN, 2.0], [0.0, -0.0, 0.0, -1.0]] {
            let (first, any) = F32x4::load(&ties).first_max();
            assert_eq!((F32x4::index(first), any), Arr4(ties).first_max(), "{ties:?}");
        }
        assert_eq!(Arr4([1.0_f32, 2.0, 2.0, 0.0]).first_max(), (1, true));
        for b in [0u32, 1, 2, 5, 8, 15, 16, 0xffff_fff0, 0xffff_ffff] {
            assert_eq!(bits(F32x4::from_bits(b).store()), bits(Arr4::<f32>::from_bits(b).store()), "{b:#x}");
        }
        assert_eq!(Arr4::<f32>::from_bits(0b1010).store(), [0.0, 1.0, 0.0, 1.0]);
    }
}
