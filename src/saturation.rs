//! Rotor-thrust saturation with input priorities: Algorithm 1 of section V.
//!
//! When a mixed thrust leaves its rotor's range `[γ_i f_min, γ_i f_max]`, the mixer inputs give way
//! in order of their importance for stabilization and tracking: first the yaw torque (down to the
//! optional *assured yaw torque* η_z,assured), then the collective thrust, and only as the last
//! resort are the thrusts clipped, which gives up roll and pitch torque too.
//!
//! 1. **Yaw-torque saturation** (V-A): if a rotor is saturated and |η_z,des| > η_z,assured, the rotor
//!    j that violates its limits the most is set to γ_j f_limit and (1)–(2) are solved for the other
//!    three thrusts and η_z. If sign(η_z,des) η_z < η_z,assured, η_z is set to
//!    sign(η_z,des) η_z,assured and (1)–(2) are solved for all four thrusts.
//! 2. **Collective-thrust saturation** (V-B): if a rotor is still saturated and not both an upper and
//!    a lower limit are violated, all thrusts are shifted equally so that the most violating rotor
//!    sits at its limit (for a general geometry: along the direction that changes collective thrust
//!    with roll and pitch kept, which is the equal shift for the symmetric quad X).
//! 3. **Thrust clipping** (V-C).
//!
//! As in the paper, the saturated stages use the κ_i of the mix they start from (the iterative
//! mixer is not rerun once saturation is active), and every rotor's individual range, including its
//! fitness factor, is used in full.

use crate::airframe::{Airframe, Wrench};
use crate::error::{check_finite, Error};
use crate::mixer::Mix;
use crate::rotor::{RotorSet, ROTORS};
use crate::scalar::lanes::Lanes;
use crate::scalar::sign;
use crate::Real;

/// Which stages of Algorithm 1 acted on a mix, as bit flags (stable values, shared with the C ABI).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, Hash)]
pub struct Stages(pub u8);

impl Stages {
    /// The yaw torque gave way (stage 1).
    pub const YAW: u8 = 1;
    /// Within stage 1, the yaw torque was raised to the assured yaw torque.
    pub const ASSURED_YAW: u8 = 2;
    /// The collective thrust gave way (stage 2).
    pub const COLLECTIVE_THRUST: u8 = 4;
    /// Thrusts were clipped (stage 3): roll and pitch are not met exactly.
    pub const CLIPPING: u8 = 8;

    /// `true` when no stage acted (the mix was feasible).
    pub fn none(self) -> bool {
        self.0 == 0
    }

    /// `true` when the given flag is set.
    pub fn has(self, flag: u8) -> bool {
        self.0 & flag != 0
    }
}

/// The thrusts after Algorithm 1, which stages acted, and the wrench the thrusts achieve.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SaturationOutput<T: Real> {
    /// Rotor thrusts, N, each inside its rotor's `[γ_i f_min, γ_i f_max]`.
    pub thrusts: [T; ROTORS],
    /// The stages that acted.
    pub stages: Stages,
    /// The wrench of eqs. (1)–(2) at `thrusts`, with the κ_i of the mix (N m, N).
    pub achieved: Wrench<T>,
}

/// How rotor thrusts are brought inside their limits.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Saturation<T: Real> {
    /// Algorithm 1 with the assured yaw torque η_z,assured (N m, ≥ 0; 0 lets yaw give way entirely).
    Prioritizing {
        /// η_z,assured, N m.
        assured_yaw_torque: T,
    },
    /// Plain thrust clipping (the paper's comparison in Fig. 9).
    Clipping,
}

impl<T: Real> Saturation<T> {
    /// Algorithm 1 with the assured yaw torque `assured_yaw_torque` N m
    /// ([`Error::InvalidAssuredYawTorque`] if negative).
    pub fn prioritizing(assured_yaw_torque: T) -> Result<Self, Error> {
        check_finite(&[assured_yaw_torque])?;
        if assured_yaw_torque < T::zero() {
            return Err(Error::InvalidAssuredYawTorque);
        }
        Ok(Saturation::Prioritizing { assured_yaw_torque })
    }

    /// Brings the mix inside the rotor limits; `desired` is the wrench the mix was solved for.
    #[inline(always)]
    pub fn apply(
        &self,
        frame: &Airframe<T>,
        rotors: &RotorSet<T>,
        desired: &Wrench<T>,
        mix: &Mix<T>,
    ) -> SaturationOutput<T> {
        let mut thrusts = mix.thrusts;
        let mut stages = 0u8;
        if rotors.within_limits(&thrusts) {
            // No stage can act on a feasible mix (the common case in flight): yaw-torque and
            // collective-thrust saturation would find no violating rotor and clipping would change
            // nothing. Skip their searches.
            return SaturationOutput { thrusts, stages: Stages(0), achieved: frame.wrench(&thrusts, &mix.kappa) };
        }
        if let Saturation::Prioritizing { assured_yaw_torque } = *self {
            if let Some((f, assured)) = yaw_torque_saturation(frame, rotors, desired.torque.z, assured_yaw_torque, mix)
            {
                thrusts = f;
                stages |= Stages::YAW | if assured { Stages::ASSURED_YAW } else { 0 };
            }
            if let Some(f) = collective_thrust_saturation(frame, rotors, &thrusts) {
                thrusts = f;
                stages |= Stages::COLLECTIVE_THRUST;
            }
        }
        let (clipped, acted) = thrust_clipping(rotors, &thrusts);
        thrusts = clipped;
        stages |= acted as u8 * Stages::CLIPPING;
        SaturationOutput { thrusts, stages: Stages(stages), achieved: frame.wrench(&thrusts, &mix.kappa) }
    }
}

/// One rotor's lane ([`Lanes::Lane`]: an index, or with SIMD lanes a mask).
type Lane<T> = <<T as Real>::X4 as Lanes<T>>::Lane;

/// The limit violations of a set of thrusts, beyond rounding ([`RotorSet::limit_tolerance`]).
#[derive(Clone, Copy)]
struct Violations<T: Real> {
    /// The rotor that violates its limits the most (the first of equal ones), if `any`.
    worst: Lane<T>,
    /// Per rotor, the limit it violates or comes closest to violating (N).
    limit: T::X4,
    /// Some rotor violates a limit beyond rounding.
    any: bool,
    /// Some rotor lies above its upper limit.
    upper: bool,
    /// Some rotor lies below its lower limit.
    lower: bool,
}

/// One pass over the four rotors side by side, without a branch per rotor: which limits are
/// violated beyond rounding, and by whom the most (the first of equal ones; a NaN thrust
/// violates nothing).
#[inline(always)]
fn violations<T: Real>(rotors: &RotorSet<T>, f: T::X4) -> Violations<T> {
    let l = T::X4::load;
    let (lo, hi, tol) = (l(rotors.lower()), l(rotors.upper()), l(rotors.limit_tolerance()));
    let zero = T::X4::splat(T::zero());
    let (above, below) = (f - hi, lo - f);
    let violation = above.select_gt(zero, above, below);
    // Violations beyond rounding, 0 elsewhere (the tolerance is positive).
    let beyond = violation.select_gt(tol, violation, zero);
    let (worst, any) = beyond.first_max();
    Violations {
        worst,
        limit: above.select_gt(zero, hi, lo),
        any,
        upper: above.gt_bits(tol) != 0,
        lower: below.gt_bits(tol) != 0,
    }
}

/// [`Violations`] rotor by rotor, with a branch per comparison (for [`Lanes::SCALAR`] lanes, where
/// the selects and masks of [`violations`] cost a compare, a flag transfer and a conditional move
/// each): the same worst rotor, limit and flags. `at(i, limit)` is evaluated for each rotor that
/// becomes the worst so far (with its limit), and its value for the worst rotor is returned.
#[derive(Clone, Copy, Debug)]
struct Scan<T> {
    /// The worst rotor (0 when none violates).
    worst: usize,
    /// Its violation beyond rounding (0 when none).
    most: T,
    /// The limit it violates.
    limit: T,
    /// `at(worst, limit)`.
    value: T,
    /// Some rotor lies above its upper limit beyond rounding.
    upper: bool,
    /// Some rotor lies below its lower limit beyond rounding.
    lower: bool,
}

/// The [`Scan`] of the thrusts `f`: each rotor's two limit tests with a branch, in rotor order.
#[inline(always)]
fn scan<T: Real>(rotors: &RotorSet<T>, f: &[T; ROTORS], at: impl Fn(usize, T) -> T) -> Scan<T> {
    let (lo, hi, tol) = (rotors.lower(), rotors.upper(), rotors.limit_tolerance());
    let zero = T::zero();
    let mut s = Scan { worst: 0, most: zero, limit: zero, value: zero, upper: false, lower: false };
    // Which limits are violated, as bits (1 upper, 2 lower) in one register rather than two flags
    // in memory.
    let mut sides = 0u32;
    // As in `violations`: a rotor above its upper limit cannot be below its lower one (the lower
    // limit is the smaller), a violation within the tolerance counts as none, a NaN thrust
    // violates nothing, and of equal violations the first rotor's is taken.
    let mut rotor = |i: usize| {
        if T::BITS32 && rotors.within_limits_bits_one(f, i) {
            // Inside [lo, hi]: no violation at all. One integer comparison instead of two
            // floating-point ones (the usual case for most rotors of a saturated mix).
            return;
        }
        let above = f[i] - hi[i];
        let (violation, limit) = if above > tol[i] {
            sides |= 1;
            (above, hi[i])
        } else {
            let below = lo[i] - f[i];
            if below > tol[i] {
                sides |= 2;
                (below, lo[i])
            } else {
                return;
            }
        };
        if violation > s.most {
            s.worst = i;
            s.most = violation;
            s.limit = limit;
            s.value = at(i, limit);
        }
    };
    // Called with constant indices (not a loop), so that the arrays stay in registers.
    rotor(0);
    rotor(1);
    rotor(2);
    rotor(3);
    s.upper = sides & 1 != 0;
    s.lower = sides & 2 != 0;
    s
}

/// The rotor that violates its thrust limits the most, and the limit it violates (N); `None` when
/// every thrust is inside its limits (up to rounding).
#[inline(always)]
pub fn most_violating<T: Real>(rotors: &RotorSet<T>, thrusts: &[T; ROTORS]) -> Option<(usize, T)> {
    let v = violations(rotors, T::X4::load(thrusts));
    let worst = T::X4::index(v.worst);
    v.any.then(|| (worst, v.limit.store()[worst]))
}

/// Stage 1, yaw-torque saturation (section V-A). Returns the new thrusts and whether the assured yaw
/// torque was imposed, or `None` when the stage does not act (no saturation, or |η_z,des| ≤
/// η_z,assured).
#[inline(always)]
pub fn yaw_torque_saturation<T: Real>(
    frame: &Airframe<T>,
    rotors: &RotorSet<T>,
    desired_yaw_torque: T,
    assured_yaw_torque: T,
    mix: &Mix<T>,
) -> Option<([T; ROTORS], bool)> {
    if desired_yaw_torque.abs() <= assured_yaw_torque {
        return None;
    }
    let (l, s) = (T::X4::load, T::X4::splat);
    let fp = &mix.particular;
    // f_j = f_p,j + λ n_j = γ_j f_limit fixes λ; the yaw row then gives η_z.
    let (worst, limit, lambda) = if T::X4::SCALAR {
        let inv_null = frame.inv_null();
        let v = scan(rotors, &mix.thrusts, |i, limit| (limit - fp[i]) * inv_null[i]);
        if v.most <= T::zero() {
            return None;
        }
        (T::X4::lane(v.worst), s(v.limit), s(v.value))
    } else {
        let v = violations(rotors, l(&mix.thrusts));
        if !v.any {
            return None;
        }
        // λ computed for every rotor side by side, then rotor j's taken into every lane.
        (v.worst, v.limit, ((v.limit - l(fp)) * l(frame.inv_null())).broadcast(v.worst))
    };
    Some(yaw_given_way(frame, desired_yaw_torque, assured_yaw_torque, mix, lambda, worst, limit))
}

/// The end of stage 1: the thrusts at the λ (in every lane of `lambda`) that puts rotor `worst` at
/// its limit (lane `worst` of `limit`), or at the assured yaw torque if that λ falls short of it.
#[inline(always)]
fn yaw_given_way<T: Real>(
    frame: &Airframe<T>,
    desired_yaw_torque: T,
    assured_yaw_torque: T,
    mix: &Mix<T>,
    lambda: T::X4,
    worst: Lane<T>,
    limit: T::X4,
) -> ([T; ROTORS], bool) {
    let fp = &mix.particular;
    let (c0, d) = frame.yaw_line(fp, &mix.kappa);
    let s = sign(desired_yaw_torque);
    if s * (c0 + lambda.store()[0] * d) < assured_yaw_torque {
        (frame.along_null(fp, (s * assured_yaw_torque - c0) / d), true)
    } else {
        // f_j = the limit exactly, not up to rounding (set as a lane, not stored into memory).
        (frame.along_null_lanes(T::X4::load(fp), lambda).replace(worst, limit).store(), false)
    }
}

/// Stage 2, collective-thrust saturation (section V-B): `None` when no rotor is saturated or when
/// upper and lower limits are both violated.
#[inline(always)]
pub fn collective_thrust_saturation<T: Real>(
    frame: &Airframe<T>,
    rotors: &RotorSet<T>,
    thrusts: &[T; ROTORS],
) -> Option<[T; ROTORS]> {
    let (l, s) = (T::X4::load, T::X4::splat);
    let f = l(thrusts);
    // The shift that puts rotor j at its limit, in every lane.
    let (worst, limit, shift) = if T::X4::SCALAR {
        let inv_direction = frame.inv_thrust_direction();
        let v = scan(rotors, thrusts, |i, limit| (limit - thrusts[i]) * inv_direction[i]);
        if v.most <= T::zero() || (v.upper && v.lower) {
            return None;
        }
        (T::X4::lane(v.worst), s(v.limit), s(v.value))
    } else {
        let v = violations(rotors, f);
        if !v.any || (v.upper && v.lower) {
            return None;
        }
        // Computed for every rotor side by side, then rotor j's taken into every lane.
        (v.worst, v.limit, ((v.limit - f) * l(frame.inv_thrust_direction())).broadcast(v.worst))
    };
    // f_j exactly.
    Some(frame.along_thrust(f, shift).replace(worst, limit).store())
}

/// Stage 3, thrust clipping (section V-C). Returns the clipped thrusts and whether the clipping
/// was more than rounding (only then does it count as the stage acting). A NaN thrust is clipped
/// to the rotor's lower limit.
#[inline]
pub fn thrust_clipping<T: Real>(rotors: &RotorSet<T>, thrusts: &[T; ROTORS]) -> ([T; ROTORS], bool) {
    if T::X4::SCALAR {
        return clip_rotor_by_rotor(rotors, thrusts);
    }
    let l = T::X4::load;
    let f = l(thrusts);
    let clipped = f.clamp(l(rotors.lower()), l(rotors.upper()));
    // A NaN thrust (clipped to its lower limit) leaves a NaN difference, which is not within the
    // tolerance either: no separate finiteness test.
    let acted = (clipped - f).abs().le_bits(l(rotors.limit_tolerance())) != 0b1111;
    (clipped.store(), acted)
}

/// [`thrust_clipping`] with a branch per comparison (for [`Lanes::SCALAR`] lanes): the same
/// thrusts, bit for bit, and the same flag. [`crate::scalar::clamp`] gives `lo` unless `x > lo`,
/// then `hi` unless `x < hi`; a thrust clipped to a limit differs from it by `limit − f` or
/// `f − limit` exactly.
#[inline(always)]
fn clip_rotor_by_rotor<T: Real>(rotors: &RotorSet<T>, thrusts: &[T; ROTORS]) -> ([T; ROTORS], bool) {
    if T::BITS32 && rotors.within_limits_bits_strict(thrusts) {
        // Every thrust in [lo, hi] (−0 excepted, which clipping turns into a +0 limit): clipping
        // would return each one as it is, and nothing acted. One integer test per rotor instead
        // of two floating-point comparisons (usual after the collective-thrust shift).
        return (*thrusts, false);
    }
    let (lo, hi, tol) = (rotors.lower(), rotors.upper(), rotors.limit_tolerance());
    let mut acted = false;
    // Within rounding: not for a NaN difference (a NaN thrust).
    let rounding = |difference: T, tol: T| difference <= tol;
    let mut rotor = |i: usize| {
        let f = thrusts[i];
        if f > lo[i] {
            if f < hi[i] {
                return f;
            }
            acted |= !rounding(f - hi[i], tol[i]);
            hi[i]
        } else {
            acted |= !rounding(lo[i] - f, tol[i]);
            lo[i]
        }
    };
    // Constant indices (not a loop), so that the arrays stay in registers.
    let out = [rotor(0), rotor(1), rotor(2), rotor(3)];
    (out, acted)
}

#[cfg(test)]
mod tests;
