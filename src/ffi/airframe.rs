//! Airframe geometry and the wrench of eqs. (1)-(2).

use super::*;
use crate::airframe as af;
use crate::rotor::ROTORS;

/// Body torque eta (N m, body frame x forward, y left, z up) and collective thrust F = m c (N) of
/// eqs. (1)-(2).
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct Wrench {
    /// eta = (eta_x, eta_y, eta_z), N m.
    pub torque: [f32; 3],
    /// Collective thrust F, N.
    pub collective_thrust: f32,
}

/// Rotor geometry and drag-torque directions (eqs. 1-2). Opaque storage: initialize with
/// `rotormix_airframe_init_quad_x` or `rotormix_airframe_init_rotors`.
#[repr(C)]
pub struct Airframe {
    _tag: u64,
    _data: [u64; 20],
}

opaque!(Airframe, af::Airframe<f32>, 0x524d_4149_5246_5203);

pub(super) fn to_core_wrench(w: &Wrench) -> af::Wrench<f32> {
    af::Wrench::new(vec3(w.torque), w.collective_thrust)
}

pub(super) fn from_core_wrench(w: &af::Wrench<f32>) -> Wrench {
    Wrench { torque: arr3(&w.torque), collective_thrust: w.collective_thrust }
}

pub(super) fn wrench_finite(w: &Wrench) -> Result<(), Status> {
    input_finite(&[w.torque[0], w.torque[1], w.torque[2], w.collective_thrust])
}

/// The paper's quad X with arm length `arm_length` m, numbered and signed as in eq. (1): rotor 1
/// front left (+x, +y), 2 front right, 3 rear right, 4 rear left; drag-torque signs (+1, -1, +1, -1).
///
/// Errors: NULL_POINTER; NON_FINITE_PARAMETER; INVALID_GEOMETRY (arm_length <= 0).
#[no_mangle]
pub unsafe extern "C" fn rotormix_airframe_init_quad_x(airframe: *mut Airframe, arm_length: f32) -> Status {
    init(airframe, || af::Airframe::quad_x(arm_length).map_err(core_err))
}

/// Any quadrotor: rotor positions x_i, y_i (4 values each, m, body frame relative to the centre of
/// mass) and drag-torque directions s_i (4 values, +1 or -1) about body z.
///
/// Errors: NULL_POINTER; NON_FINITE_PARAMETER; INVALID_GEOMETRY (roll, pitch, yaw and collective
/// thrust not independent, or a direction other than +1/-1).
#[no_mangle]
pub unsafe extern "C" fn rotormix_airframe_init_rotors(
    airframe: *mut Airframe,
    x: *const f32,
    y: *const f32,
    directions: *const f32,
) -> Status {
    if x.is_null() || y.is_null() || directions.is_null() {
        return Status::NullPointer;
    }
    init(airframe, || {
        let (x, y) = (read_array::<4>(x)?, read_array::<4>(y)?);
        let positions: [[f32; 2]; ROTORS] = core::array::from_fn(|i| [x[i], y[i]]);
        af::Airframe::from_rotors(positions, read_array(directions)?).map_err(core_err)
    })
}

/// The wrench of eqs. (1)-(2) that 4 thrusts (N) produce with coefficients kappa_i (4 values, m).
///
/// Errors: NULL_POINTER; NOT_INITIALIZED; NON_FINITE_INPUT.
#[no_mangle]
pub unsafe extern "C" fn rotormix_airframe_wrench(
    airframe: *const Airframe,
    thrusts: *const f32,
    kappa: *const f32,
    wrench: *mut Wrench,
) -> Status {
    run(|| {
        let a = get(airframe)?;
        let (f, k) = (read_array::<4>(thrusts)?, read_array::<4>(kappa)?);
        let o = out(wrench)?;
        input_finite(&f)?;
        input_finite(&k)?;
        o.write(from_core_wrench(&a.wrench(&f, &k)));
        Ok(())
    })
}

/// The allocation matrix A(kappa) of eqs. (1)-(2), 16 values row-major (rows eta_x, eta_y, eta_z,
/// F; columns rotors 1-4), so that [eta; F] = A f.
///
/// Errors: NULL_POINTER; NOT_INITIALIZED; NON_FINITE_INPUT.
#[no_mangle]
pub unsafe extern "C" fn rotormix_airframe_allocation(
    airframe: *const Airframe,
    kappa: *const f32,
    matrix: *mut f32,
) -> Status {
    run(|| {
        let a = get(airframe)?;
        let k = read_array::<4>(kappa)?;
        let o = out(matrix)?;
        input_finite(&k)?;
        let m = a.allocation(&k);
        o.cast::<[f32; 16]>().write(core::array::from_fn(|i| m[(i / 4, i % 4)]));
        Ok(())
    })
}

// ---------------------------------------------------------------------------------------------
