//! The C ABI (feature `ffi`): a thin `extern "C"` layer over the core, in `f32` (what the
//! Cortex-M4F computes). The generated header is `include/rotormix.h`; see `docs/c-api.md`.
//!
//! This layer only converts and checks; every computation is the core's. One file per core module
//! (`rotor`, `airframe`, `mixer`, `saturation`, `lqr`, `rate_control`, `pipeline`, `multirotor`, `health`) holds that
//! module's C types and functions; this file holds the contract and the shared checks.
//!
//! # Contract of every function
//! * Every function returns a [`Status`] (`uint32_t`), `ROTORMIX_STATUS_OK` (0) on success, except
//!   the two status-naming functions, which return static strings.
//! * Every pointer is checked: a NULL pointer gives `ROTORMIX_STATUS_NULL_POINTER`. Array
//!   parameters (`const float *thrusts`, ...) must point to the number of elements their
//!   documentation gives (4 for per-rotor values of a quadrotor, the rotor count for a
//!   `rotormix_multirotor`, 3 for body-axis vectors).
//! * On any status other than OK, nothing is written to the outputs, with one exception:
//!   `rotormix_pipeline_step` writes the safe motor commands on `ROTORMIX_STATUS_NON_FINITE_INPUT`
//!   (and on `ROTORMIX_STATUS_NULL_POINTER` for the input, when the output pointer is valid).
//! * Configuration is validated by the `_init` functions, with the reason in the status. An object
//!   whose `_init` failed is marked uninitialized (`ROTORMIX_STATUS_NOT_INITIALIZED` on use).
//! * Objects (`rotormix_rotor_model`, `rotormix_rotor_set`, `rotormix_airframe`, `rotormix_mixer`,
//!   `rotormix_rate_controller`, `rotormix_torque_estimator`, `rotormix_pipeline`,
//!   `rotormix_multirotor`, `rotormix_health_estimator`) are opaque
//!   caller-owned storage of published size and 8-byte alignment: allocate them anywhere (static,
//!   stack, inside your own structs), initialize them with their `_init` function, copy them by
//!   assignment or `memcpy`, and never write their bytes otherwise. They hold no pointers and need
//!   no cleanup. Functions are reentrant; one object must not be used from two threads at once
//!   when one of them modifies it.
//! * Nothing panics across the boundary (the firmware build proves the absence of panic paths at
//!   link time, see the `firmware/` crate).
#![allow(clippy::missing_safety_doc)] // The safety contract is the module-level one above.

#[macro_use]
mod opaque;

mod airframe;
mod health;
mod lqr;
mod mixer;
mod multirotor;
mod multirotor_pipeline;
mod pipeline;
mod rate_control;
mod rotor;
mod saturation;
mod status;
#[cfg(test)]
mod tests;

pub use airframe::*;
pub use health::*;
pub use lqr::*;
pub use mixer::*;
pub use multirotor::*;
pub use multirotor_pipeline::*;
pub use pipeline::*;
pub use rate_control::*;
pub use rotor::*;
pub use saturation::*;
pub use status::{rotormix_status_describe, rotormix_status_name, Status};

use crate::error::check_finite;
use crate::scalar::all_finite;
use crate::Error;
use nalgebra::Vector3;
use opaque::Opaque;

/// The initialized core value in `p`.
unsafe fn get<'a, O: Opaque>(p: *const O) -> Result<&'a O::Inner, Status> {
    let p = nonnull(p)?;
    if p.cast::<u64>().read() != O::MAGIC {
        return Err(Status::NotInitialized);
    }
    Ok(&*p.cast::<u64>().add(1).cast::<O::Inner>())
}

/// The initialized core value in `p`, mutably.
unsafe fn get_mut<'a, O: Opaque>(p: *mut O) -> Result<&'a mut O::Inner, Status> {
    get::<O>(p)?;
    Ok(&mut *p.cast::<u64>().add(1).cast::<O::Inner>())
}

/// Stores `value` in `p` (non-null, checked by the caller) and marks it initialized.
unsafe fn put<O: Opaque>(p: *mut O, value: O::Inner) {
    p.cast::<u64>().add(1).cast::<O::Inner>().write(value);
    p.cast::<u64>().write(O::MAGIC);
}

/// Marks `p` (non-null) uninitialized.
unsafe fn clear<O: Opaque>(p: *mut O) {
    p.cast::<u64>().write(0);
}

/// Runs an `_init`: on error the object is marked uninitialized.
unsafe fn init<O: Opaque>(p: *mut O, make: impl FnOnce() -> Result<O::Inner, Status>) -> Status {
    if p.is_null() {
        return Status::NullPointer;
    }
    match make() {
        Ok(v) => {
            put(p, v);
            Status::Ok
        }
        Err(s) => {
            clear(p);
            s
        }
    }
}

fn nonnull<T>(p: *const T) -> Result<*const T, Status> {
    if p.is_null() {
        Err(Status::NullPointer)
    } else {
        Ok(p)
    }
}

unsafe fn read<'a, T>(p: *const T) -> Result<&'a T, Status> {
    p.as_ref().ok_or(Status::NullPointer)
}

/// The input at `p` and `false`, or for a NULL `p` the input `refused` (one the core refuses as
/// non-finite, so that a NULL input takes the core's fault path: the safe commands, the state
/// untouched) and `true`.
unsafe fn read_or_refused<T: Copy>(p: *const T, refused: T) -> (T, bool) {
    match read(p) {
        Ok(i) => (*i, false),
        Err(_) => (refused, true),
    }
}

unsafe fn read_array<const N: usize>(p: *const f32) -> Result<[f32; N], Status> {
    Ok(nonnull(p)?.cast::<[f32; N]>().read())
}

/// The first `n` (≤ N) values at `p`, the rest 0.
unsafe fn read_values<const N: usize>(p: *const f32, n: usize) -> Result<[f32; N], Status> {
    let p = nonnull(p)?;
    let mut out = [0.0; N];
    for (i, o) in out.iter_mut().enumerate().take(n.min(N)) {
        *o = p.add(i).read();
    }
    Ok(out)
}

fn out<T>(p: *mut T) -> Result<*mut T, Status> {
    if p.is_null() {
        Err(Status::NullPointer)
    } else {
        Ok(p)
    }
}

fn run(f: impl FnOnce() -> Result<(), Status>) -> Status {
    match f() {
        Ok(()) => Status::Ok,
        Err(s) => s,
    }
}

fn input_finite(values: &[f32]) -> Result<(), Status> {
    if all_finite(values) {
        Ok(())
    } else {
        Err(Status::NonFiniteInput)
    }
}

fn core_err(e: Error) -> Status {
    e.into()
}

fn vec3(a: [f32; 3]) -> Vector3<f32> {
    Vector3::new(a[0], a[1], a[2])
}

fn arr3(v: &Vector3<f32>) -> [f32; 3] {
    [v.x, v.y, v.z]
}
