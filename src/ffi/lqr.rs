//! LQR gain synthesis (eqs. 9-11).

use super::*;
use crate::lqr as lq;
use crate::rate_control as rc;
use nalgebra::{SMatrix, Vector3};

/// The weights of the LQR cost (10), diagonal: Q = diag(q_rate, q_torque), R = diag(r).
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct LqrWeights {
    /// Weights on the body-rate error (x, y, z), >= 0.
    pub q_rate: [f32; 3],
    /// Weights on the torque error (x, y, z), >= 0.
    pub q_torque: [f32; 3],
    /// Input weights (x, y, z), > 0.
    pub r: [f32; 3],
}

/// The LQR gain K_lqr of eq. (11), row-major: row i is the torque axis (x, y, z); columns 0-2
/// multiply the rate error (rad/s), columns 3-5 the torque error (N m).
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct LqrGain {
    /// K_lqr, 3 rows by 6 columns.
    pub k: [[f32; 6]; 3],
}

pub(super) fn to_core_weights(w: &LqrWeights) -> Result<lq::LqrWeights<f32>, Status> {
    check_finite(&w.q_rate).and(check_finite(&w.q_torque)).and(check_finite(&w.r)).map_err(core_err)?;
    Ok(lq::LqrWeights { q_rate: vec3(w.q_rate), q_torque: vec3(w.q_torque), r: vec3(w.r) })
}

pub(super) fn from_core_gain(k: &SMatrix<f32, 3, 6>) -> LqrGain {
    LqrGain { k: core::array::from_fn(|r| core::array::from_fn(|c| k[(r, c)])) }
}

pub(super) fn to_core_gain(g: &LqrGain) -> SMatrix<f32, 3, 6> {
    SMatrix::<f32, 3, 6>::from_fn(|r, c| g.k[r][c])
}

/// Checks and converts the inputs of a gain synthesis (the inertia, the weights, the other scalars
/// `finite`), runs `synth` on them and writes its K_lqr into `gain`.
///
/// # Safety
/// As the callers: `inertia` points at 3 values, `weights` and `gain` are valid or NULL.
unsafe fn synthesize(
    inertia: *const f32,
    weights: *const LqrWeights,
    gain: *mut LqrGain,
    finite: &[f32],
    synth: impl FnOnce(&Vector3<f32>, &lq::LqrWeights<f32>) -> Result<SMatrix<f32, 3, 6>, crate::Error>,
) -> Status {
    run(|| {
        let j = vec3(read_array(inertia)?);
        let w = read(weights)?;
        let o = out(gain)?;
        rc::validate_inertia(&j).map_err(core_err)?;
        check_finite(finite).map_err(core_err)?;
        let k = synth(&j, &to_core_weights(w)?).map_err(core_err)?;
        o.write(from_core_gain(&k));
        Ok(())
    })
}

/// K_lqr of eq. (11) from the continuous-time Riccati equation for the body-rate system (9) with
/// diagonal inertia J (3 values, kg m^2), motor time constant alpha (s, eq. 8) and weights (10).
///
/// Errors: NULL_POINTER; NON_FINITE_PARAMETER; INVALID_INERTIA; and the core's INVALID_WEIGHTS,
/// INVALID_TIME_CONSTANT, SINGULAR, RICCATI_NO_CONVERGENCE.
#[no_mangle]
pub unsafe extern "C" fn rotormix_lqr_gain_continuous(
    inertia: *const f32,
    alpha: f32,
    weights: *const LqrWeights,
    gain: *mut LqrGain,
) -> Status {
    synthesize(inertia, weights, gain, &[alpha], |j, w| lq::body_rate_gain_continuous(j, alpha, w))
}

/// As `rotormix_lqr_gain_continuous`, from the discrete-time Riccati equation of system (9)
/// sampled with zero-order hold at `sample_time` s.
///
/// Errors: as `rotormix_lqr_gain_continuous`, and the core's INVALID_SAMPLE_TIME.
#[no_mangle]
pub unsafe extern "C" fn rotormix_lqr_gain_discrete(
    inertia: *const f32,
    alpha: f32,
    weights: *const LqrWeights,
    sample_time: f32,
    gain: *mut LqrGain,
) -> Status {
    synthesize(inertia, weights, gain, &[alpha, sample_time], |j, w| {
        lq::body_rate_gain_discrete(j, alpha, w, sample_time)
    })
}

// ---------------------------------------------------------------------------------------------
