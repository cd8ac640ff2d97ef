//! TEMPORARY stub (replaced by the real solver).
#![allow(missing_docs)]
use crate::{Error, Real};
use nalgebra::{SMatrix, Vector3};
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LqrWeights<T> { pub q_rate: Vector3<T>, pub q_torque: Vector3<T>, pub r: Vector3<T> }
pub fn body_rate_gain_continuous<T: Real>(inertia: &Vector3<T>, _alpha: T, w: &LqrWeights<T>) -> Result<SMatrix<T, 3, 6>, Error> {
    let mut k = SMatrix::<T, 3, 6>::zeros();
    for i in 0..3 { k[(i, i)] = w.q_rate[i].sqrt(); k[(i, i + 3)] = inertia[i] * T::zero(); }
    Ok(k)
}
pub fn body_rate_gain_discrete<T: Real>(inertia: &Vector3<T>, alpha: T, w: &LqrWeights<T>, _ts: T) -> Result<SMatrix<T, 3, 6>, Error> {
    body_rate_gain_continuous(inertia, alpha, w)
}
