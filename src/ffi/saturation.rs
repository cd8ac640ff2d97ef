//! Algorithm 1 (section V): prioritizing saturation, or plain clipping.

use super::airframe::{from_core_wrench, to_core_wrench, wrench_finite};
use super::mixer::to_core_mix;
use super::*;
use crate::saturation as sa;

/// The saturation scheme (the `scheme` field of `rotormix_saturation_config`).
#[repr(u32)]
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SaturationScheme {
    /// Algorithm 1 (section V): yaw torque gives way first (down to the assured yaw torque), then
    /// collective thrust, and thrusts are clipped only as the last resort.
    Prioritizing = 0,
    /// Plain thrust clipping (the paper's comparison in Fig. 9).
    Clipping = 1,
}

/// How rotor thrusts are brought inside their limits.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct SaturationConfig {
    /// A `rotormix_saturation_scheme` value.
    pub scheme: u32,
    /// eta_z,assured, N m, >= 0 (PRIORITIZING only; 0 lets yaw give way entirely).
    pub assured_yaw_torque: f32,
}

/// Algorithm 1 acted with stage 1, yaw-torque saturation (section V-A).
pub const STAGE_YAW: u8 = 1;
/// Within stage 1, the yaw torque was raised to the assured yaw torque.
pub const STAGE_ASSURED_YAW: u8 = 2;
/// Algorithm 1 acted with stage 2, collective-thrust saturation (section V-B).
pub const STAGE_COLLECTIVE_THRUST: u8 = 4;
/// Thrusts were clipped (stage 3, section V-C): roll and pitch are not met exactly.
pub const STAGE_CLIPPING: u8 = 8;
const _: () = assert!(
    STAGE_YAW == sa::Stages::YAW
        && STAGE_ASSURED_YAW == sa::Stages::ASSURED_YAW
        && STAGE_COLLECTIVE_THRUST == sa::Stages::COLLECTIVE_THRUST
        && STAGE_CLIPPING == sa::Stages::CLIPPING
);

/// The thrusts after Algorithm 1, which stages acted, and the wrench the thrusts achieve.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct SaturationOutput {
    /// Rotor thrusts, N, each inside its rotor's [gamma_i f_min, gamma_i f_max].
    pub thrusts: [f32; 4],
    /// The wrench of eqs. (1)-(2) at `thrusts` with the kappa_i of the mix (N m, N).
    pub achieved: Wrench,
    /// `ROTORMIX_STAGE_*` bits of the stages that acted (0: the mix was feasible).
    pub stages: u8,
}

pub(super) fn to_core_saturation(c: &SaturationConfig) -> Result<sa::Saturation<f32>, Status> {
    match c.scheme {
        0 => sa::Saturation::prioritizing(c.assured_yaw_torque).map_err(core_err),
        1 => Ok(sa::Saturation::Clipping),
        _ => Err(Status::InvalidArgument),
    }
}

/// Brings a mix inside the rotor limits with Algorithm 1 (or plain clipping); `desired` is the
/// wrench the mix was solved for. The output's `stages` holds ROTORMIX_STAGE_* bits.
///
/// Errors: NULL_POINTER; NOT_INITIALIZED; INVALID_ARGUMENT (unknown scheme);
/// NON_FINITE_PARAMETER / INVALID_ASSURED_YAW_TORQUE (assured yaw torque NaN or < 0);
/// NON_FINITE_INPUT (desired wrench or mix).
#[no_mangle]
pub unsafe extern "C" fn rotormix_saturate(
    config: *const SaturationConfig,
    airframe: *const Airframe,
    rotors: *const RotorSet,
    desired: *const Wrench,
    mix: *const Mix,
    output: *mut SaturationOutput,
) -> Status {
    run(|| {
        let c = read(config)?;
        let (a, s, w, m) = (get(airframe)?, get(rotors)?, read(desired)?, read(mix)?);
        let o = out(output)?;
        let sat = to_core_saturation(c)?;
        wrench_finite(w)?;
        input_finite(&m.thrusts)?;
        input_finite(&m.kappa)?;
        input_finite(&m.particular)?;
        let r = sat.apply(a, s, &to_core_wrench(w), &to_core_mix(m));
        o.write(SaturationOutput { thrusts: r.thrusts, achieved: from_core_wrench(&r.achieved), stages: r.stages.0 });
        Ok(())
    })
}

// ---------------------------------------------------------------------------------------------
