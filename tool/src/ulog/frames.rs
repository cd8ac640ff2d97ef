//! PX4 frames to the spec's frames.
//!
//! PX4: body FRD (x forward, y right, z down), world NED (x north, y east, z down); its attitude
//! quaternion `q = (w, x, y, z)` rotates FRD body vectors into NED (`v_ned = R(q) v_frd`).
//!
//! Spec: body FLU (x forward, y left, z up), world z up. The world used here is NWU (x north,
//! y west, z up). With `Rx = diag(1, −1, −1)`, the rotation by 180° about x:
//! * body vectors: `v_flu = Rx v_frd = (x, −y, −z)`;
//! * world vectors: `v_nwu = Rx v_ned = (x, −y, −z)`;
//! * attitude: `R_spec = Rx R(q) Rx`, i.e. `q_spec = q_x180 ⊗ q ⊗ q_x180⁻¹ = (w, x, −y, −z)`: the
//!   same rotation angle about the axis mapped by `Rx`.

use nalgebra::{Quaternion, UnitQuaternion, Vector3};

/// FRD body vector → FLU body vector (also NED world → NWU world): `(x, −y, −z)`.
pub fn frd_to_flu(v: &Vector3<f64>) -> Vector3<f64> {
    Vector3::new(v.x, -v.y, -v.z)
}

/// NED world vector → NWU world vector: `(x, −y, −z)`.
pub fn ned_to_nwu(v: &Vector3<f64>) -> Vector3<f64> {
    frd_to_flu(v)
}

/// PX4 attitude (FRD body into NED) → spec attitude (FLU body into NWU): `(w, x, −y, −z)`,
/// normalised, with `w ≥ 0`. `None` for a non-finite or zero quaternion.
pub fn px4_attitude_to_spec(q: &Quaternion<f64>) -> Option<UnitQuaternion<f64>> {
    normalize(Quaternion::new(q.w, q.i, -q.j, -q.k))
}

/// The unit quaternion along `q` with `w ≥ 0` (`None` when `q` is zero or not finite).
pub fn normalize(q: Quaternion<f64>) -> Option<UnitQuaternion<f64>> {
    let n = q.norm();
    if !(n.is_finite() && n > 1e-9) {
        return None;
    }
    Some(UnitQuaternion::new_normalize(if q.w < 0.0 { -q } else { q }))
}

/// Normalised linear interpolation between unit quaternions along the shorter arc, `s ∈ [0, 1]`.
pub fn nlerp(q0: &UnitQuaternion<f64>, q1: &UnitQuaternion<f64>, s: f64) -> UnitQuaternion<f64> {
    let q1 = if q0.coords.dot(&q1.coords) < 0.0 { -q1.into_inner() } else { q1.into_inner() };
    normalize(q0.into_inner().lerp(&q1, s)).unwrap_or(*q0)
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn conversion_commutes_with_rotation() {
        // R_spec (Rx v) == Rx (R_px4 v) for arbitrary attitude and vector.
        let q = normalize(Quaternion::new(0.8, 0.3, -0.4, 0.2)).unwrap();
        let v = Vector3::new(0.3, -1.2, 2.5);
        let lhs = px4_attitude_to_spec(&q).unwrap() * frd_to_flu(&v);
        let rhs = ned_to_nwu(&(q * v));
        assert_relative_eq!(lhs, rhs, epsilon = 1e-12);
    }

    #[test]
    fn nlerp_takes_the_shorter_arc_and_keeps_w_positive() {
        let a = UnitQuaternion::from_euler_angles(0.0, 0.0, 0.2);
        let b = UnitQuaternion::from_euler_angles(0.0, 0.0, 0.6);
        let minus_b = UnitQuaternion::new_unchecked(-b.into_inner());
        let mid = nlerp(&a, &minus_b, 0.5);
        assert_relative_eq!(mid.angle_to(&UnitQuaternion::from_euler_angles(0.0, 0.0, 0.4)), 0.0, epsilon = 1e-12);
        assert!(mid.w >= 0.0);
        assert!(normalize(Quaternion::new(0.0, 0.0, 0.0, 0.0)).is_none());
        assert!(normalize(Quaternion::new(f64::NAN, 0.0, 0.0, 1.0)).is_none());
    }
}
