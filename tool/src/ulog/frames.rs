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

/// FRD body vector → FLU body vector (also NED world → NWU world): `(x, −y, −z)`.
pub fn frd_to_flu(v: [f64; 3]) -> [f64; 3] {
    [v[0], -v[1], -v[2]]
}

/// NED world vector → NWU world vector: `(x, −y, −z)`.
pub fn ned_to_nwu(v: [f64; 3]) -> [f64; 3] {
    frd_to_flu(v)
}

/// PX4 attitude `(w, x, y, z)` (FRD body into NED) → spec attitude `(w, x, y, z)` (FLU body into
/// NWU), normalised, with `w ≥ 0`. Returns `None` for a non-finite or zero quaternion.
pub fn px4_attitude_to_spec(q: [f64; 4]) -> Option<[f64; 4]> {
    normalize([q[0], q[1], -q[2], -q[3]])
}

/// The unit quaternion along `q` with `w ≥ 0` (`None` when `q` is zero or not finite).
pub fn normalize(q: [f64; 4]) -> Option<[f64; 4]> {
    let n = q.iter().map(|c| c * c).sum::<f64>().sqrt();
    if !(n.is_finite() && n > 1e-9) {
        return None;
    }
    let s = if q[0] < 0.0 { -1.0 / n } else { 1.0 / n };
    Some(q.map(|c| c * s))
}

/// Rotates `v` by the unit quaternion `q = (w, x, y, z)`: `R(q) v`.
pub fn rotate(q: [f64; 4], v: [f64; 3]) -> [f64; 3] {
    let [w, x, y, z] = q;
    // t = 2 (q_vec × v); v' = v + w t + q_vec × t
    let t = [2.0 * (y * v[2] - z * v[1]), 2.0 * (z * v[0] - x * v[2]), 2.0 * (x * v[1] - y * v[0])];
    [
        v[0] + w * t[0] + (y * t[2] - z * t[1]),
        v[1] + w * t[1] + (z * t[0] - x * t[2]),
        v[2] + w * t[2] + (x * t[1] - y * t[0]),
    ]
}

/// Rotates `v` by the inverse of the unit quaternion `q`: `R(q)ᵀ v`.
pub fn rotate_inverse(q: [f64; 4], v: [f64; 3]) -> [f64; 3] {
    rotate([q[0], -q[1], -q[2], -q[3]], v)
}

/// Normalised linear interpolation between unit quaternions (along the shorter arc), `s ∈ [0, 1]`.
pub fn nlerp(q0: [f64; 4], q1: [f64; 4], s: f64) -> [f64; 4] {
    let dot: f64 = q0.iter().zip(&q1).map(|(a, b)| a * b).sum();
    let sign = if dot < 0.0 { -1.0 } else { 1.0 };
    let q = core::array::from_fn(|i| (1.0 - s) * q0[i] + s * sign * q1[i]);
    normalize(q).unwrap_or(q0)
}

/// The quaternion of a rotation by `angle` (rad) about the unit `axis`.
pub fn from_axis_angle(axis: [f64; 3], angle: f64) -> [f64; 4] {
    let (s, c) = (0.5 * angle).sin_cos();
    [c, axis[0] * s, axis[1] * s, axis[2] * s]
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: &[f64], b: &[f64], tol: f64) -> bool {
        a.iter().zip(b).all(|(x, y)| (x - y).abs() < tol)
    }

    #[test]
    fn conversion_commutes_with_rotation() {
        // R_spec (Rx v) == Rx (R_px4 v) for arbitrary attitude and vector.
        let q = normalize([0.8, 0.3, -0.4, 0.2]).unwrap();
        let v = [0.3, -1.2, 2.5];
        let lhs = rotate(px4_attitude_to_spec(q).unwrap(), frd_to_flu(v));
        let rhs = ned_to_nwu(rotate(q, v));
        assert!(close(&lhs, &rhs, 1e-12), "{lhs:?} {rhs:?}");
    }
}
