//! Thrust mixers: one-shot and iterative (eq. 13, section IV).

use super::airframe::{from_core_wrench, to_core_wrench, wrench_finite};
use super::*;
use crate::mixer as mx;

/// Rotor thrusts that solve eqs. (1)-(2), in the form Algorithm 1 continues from.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct Mix {
    /// Rotor thrusts f_i, N (may lie outside the rotor limits: saturation comes next).
    pub thrusts: [f32; 4],
    /// The kappa_i (m) used in the last solve (eq. 5).
    pub kappa: [f32; 4],
    /// Particular solution f_p of the roll, pitch and thrust rows, N.
    pub particular: [f32; 4],
    /// Mixer iterations run (1 for the one-shot mixer).
    pub iterations: u8,
}

/// A mix and the wrench its thrusts actually achieve with kappa evaluated at them (eq. 5).
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct MixerOutput {
    /// The mix.
    pub mix: Mix,
    /// The wrench of eqs. (1)-(2) at the mixed thrusts with kappa_i = kappa(f_i).
    pub achieved: Wrench,
}

/// Largest iteration count of the iterative mixer.
pub const MAX_ITERATIONS: u8 = 16;
const _: () = assert!(MAX_ITERATIONS == mx::MAX_ITERATIONS);

/// A thrust mixer: one-shot (constant kappa) or iterative (section IV, eq. 13). Opaque storage:
/// initialize with `rotormix_mixer_init_one_shot` or `rotormix_mixer_init_iterative`.
#[repr(C)]
pub struct Mixer {
    _tag: u64,
    _data: [u64; 12],
}

opaque!(Mixer, mx::MixerKind<f32>, 0x524d_4d49_5845_5204);

pub(super) fn to_core_mix(m: &Mix) -> mx::Mix<f32> {
    mx::Mix { thrusts: m.thrusts, kappa: m.kappa, particular: m.particular, iterations: m.iterations }
}

pub(super) fn from_core_mix(m: &mx::Mix<f32>) -> Mix {
    Mix { thrusts: m.thrusts, kappa: m.kappa, particular: m.particular, iterations: m.iterations }
}

/// The one-shot mixer: constant kappa (m, e.g. kappa at hover thrust), A(kappa)^-1 precomputed.
///
/// Errors: NULL_POINTER; NOT_INITIALIZED (airframe); NON_FINITE_PARAMETER; INVALID_DRAG_TORQUE
/// (kappa <= 0); SINGULAR.
#[no_mangle]
pub unsafe extern "C" fn rotormix_mixer_init_one_shot(
    mixer: *mut Mixer,
    airframe: *const Airframe,
    kappa: f32,
) -> Status {
    init(mixer, || Ok(mx::MixerKind::OneShot(mx::OneShotMixer::new(get(airframe)?, kappa).map_err(core_err)?)))
}

/// The iterative mixer of section IV: `iterations` (1 to ROTORMIX_MAX_ITERATIONS; the paper uses 3)
/// kappa/solve steps starting from equal thrusts (eq. 13). It stops early when a solution
/// saturates (section V-A) unless `always_iterate` is true.
///
/// Errors: NULL_POINTER; INVALID_ITERATIONS.
#[no_mangle]
pub unsafe extern "C" fn rotormix_mixer_init_iterative(
    mixer: *mut Mixer,
    iterations: u8,
    always_iterate: bool,
) -> Status {
    init(mixer, || {
        let m = mx::IterativeMixer::new(iterations).map_err(core_err)?;
        Ok(mx::MixerKind::Iterative(if always_iterate { m.always_iterate() } else { m }))
    })
}

/// Solves eqs. (1)-(2) for the desired wrench (torque N m, collective thrust N) with this mixer.
///
/// Errors: NULL_POINTER; NOT_INITIALIZED; NON_FINITE_INPUT.
#[no_mangle]
pub unsafe extern "C" fn rotormix_mixer_solve(
    mixer: *const Mixer,
    airframe: *const Airframe,
    rotors: *const RotorSet,
    desired: *const Wrench,
    mix: *mut Mix,
) -> Status {
    run(|| {
        let (m, a, s, w) = (get(mixer)?, get(airframe)?, get(rotors)?, read(desired)?);
        let o = out(mix)?;
        wrench_finite(w)?;
        o.write(from_core_mix(&m.solve(a, s, &to_core_wrench(w))));
        Ok(())
    })
}

/// Like `rotormix_mixer_solve`, and also the wrench the mixed thrusts actually achieve with
/// kappa_i = kappa(f_i) (eq. 5), which shows the one-shot mixer's yaw-torque error.
///
/// Errors: NULL_POINTER; NOT_INITIALIZED; NON_FINITE_INPUT.
#[no_mangle]
pub unsafe extern "C" fn rotormix_mixer_mix(
    mixer: *const Mixer,
    airframe: *const Airframe,
    rotors: *const RotorSet,
    desired: *const Wrench,
    output: *mut MixerOutput,
) -> Status {
    run(|| {
        let (m, a, s, w) = (get(mixer)?, get(airframe)?, get(rotors)?, read(desired)?);
        let o = out(output)?;
        wrench_finite(w)?;
        let w = to_core_wrench(w);
        let r = match m {
            mx::MixerKind::OneShot(m) => m.mix(a, s, &w),
            mx::MixerKind::Iterative(m) => m.mix(a, s, &w),
        };
        o.write(MixerOutput { mix: from_core_mix(&r.mix), achieved: from_core_wrench(&r.achieved) });
        Ok(())
    })
}

// ---------------------------------------------------------------------------------------------
