//! The high-level controller the paper assumes (its ref. \[3\]): position and velocity feedback plus
//! the reference acceleration give the desired acceleration, whose direction is the desired thrust
//! direction; the attitude error between the current attitude and the one with that thrust
//! direction and the reference yaw gives desired body rates; the reference's jerk and snap give
//! feed-forward body rates and angular accelerations through differential flatness.
//!
//! * a_des = a_ref + K_p (p_ref − p) + K_v (v_ref − v) + g e_z (world, m/s²)
//! * z_des = a_des / |a_des|; c_des = a_des · z_B (mass-normalized collective thrust, m/s²)
//! * R_des = [x_des, y_des, z_des] with y_des ∥ z_des × (cos ψ_ref, sin ψ_ref, 0)
//! * q_e = q⁻¹ q_des; ω_des = ω_ff + 2 sign(q_e,w) diag(k_xy, k_xy, k_z) q_e,xyz
//! * flatness on the reference (z_r = (a_ref + g e_z)/c_r, c_r = |a_ref + g e_z|):
//!   ċ = z_r·j, h_ω = (j − ċ z_r)/c_r, ω_ff = (−h_ω·y_r, h_ω·x_r, ψ̇ z_r·e_z);
//!   c̈ = z_r·s − c_r z_r·(ω×(ω×z_r)), h_α = (s − c̈ z_r − 2ċ ω×z_r − c_r ω×(ω×z_r))/c_r,
//!   ω̇_ff = (−h_α·y_r, h_α·x_r, ψ̈ z_r·e_z) (ω = R_r ω_ff in the world frame).

use super::trajectory::RefPoint;
use nalgebra::{Matrix3, Rotation3, UnitQuaternion, Vector3};
use rotormix::GRAVITY;

/// Gains of the high-level controller.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HighLevelGains {
    /// Position gains K_p (x, y, z), 1/s² (default 6, 6, 10).
    pub position: Vector3<f64>,
    /// Velocity gains K_v (x, y, z), 1/s (default 4, 4, 6).
    pub velocity: Vector3<f64>,
    /// Attitude gain on roll and pitch, 1/s (default 8).
    pub attitude_xy: f64,
    /// Attitude gain on yaw, 1/s (default 3).
    pub attitude_z: f64,
}

impl Default for HighLevelGains {
    fn default() -> Self {
        Self {
            position: Vector3::new(6.0, 6.0, 10.0),
            velocity: Vector3::new(4.0, 4.0, 6.0),
            attitude_xy: 8.0,
            attitude_z: 3.0,
        }
    }
}

/// The state estimate the high-level controller uses (world frame).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StateEstimate {
    /// m
    pub position: Vector3<f64>,
    /// m/s
    pub velocity: Vector3<f64>,
    /// body → world
    pub attitude: UnitQuaternion<f64>,
}

/// The high-level controller's output: the low level's inputs and what they came from.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HighLevelOutput {
    /// ω_des, rad/s, body.
    pub rate: Vector3<f64>,
    /// ω̇_des, rad/s², body.
    pub rate_derivative: Vector3<f64>,
    /// c_des, m/s².
    pub collective_thrust: f64,
    /// Desired thrust direction z_des (unit, world).
    pub thrust_direction: Vector3<f64>,
    /// Desired attitude.
    pub attitude: UnitQuaternion<f64>,
}

/// The attitude with body z along `z` (unit, world) and heading `yaw` (rad).
pub fn attitude_from_thrust(z: &Vector3<f64>, yaw: f64) -> UnitQuaternion<f64> {
    let x_c = Vector3::new(yaw.cos(), yaw.sin(), 0.0);
    let y = z.cross(&x_c);
    let y = if y.norm() > 1e-6 { y.normalize() } else { Vector3::new(-yaw.sin(), yaw.cos(), 0.0) };
    let x = y.cross(z);
    UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(Matrix3::from_columns(&[x, y, *z])))
}

/// Feed-forward body rates and angular accelerations (body, rad/s and rad/s²) of a reference.
pub fn flatness_feed_forward(r: &RefPoint) -> (Vector3<f64>, Vector3<f64>) {
    let a = r.acceleration + Vector3::z() * GRAVITY;
    let c = a.norm().max(1e-3);
    let z = a / c;
    let rot = attitude_from_thrust(&z, r.yaw).to_rotation_matrix();
    let (x, y) = (rot.matrix().column(0).into_owned(), rot.matrix().column(1).into_owned());
    let c_dot = z.dot(&r.jerk);
    let h_w = (r.jerk - z * c_dot) / c;
    let w_body = Vector3::new(-h_w.dot(&y), h_w.dot(&x), r.yaw_rate * z.z);
    let w = rot * w_body;
    let wwz = w.cross(&w.cross(&z));
    let c_ddot = z.dot(&r.snap) - c * z.dot(&wwz);
    let h_a = (r.snap - z * c_ddot - w.cross(&z) * (2.0 * c_dot) - wwz * c) / c;
    let a_body = Vector3::new(-h_a.dot(&y), h_a.dot(&x), r.yaw_acceleration * z.z);
    (w_body, a_body)
}

/// The position/attitude controller.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HighLevelController {
    /// Its gains.
    pub gains: HighLevelGains,
}

impl HighLevelController {
    /// One update from the reference and the state estimate.
    pub fn update(&self, r: &RefPoint, s: &StateEstimate) -> HighLevelOutput {
        let g = &self.gains;
        let a_des = r.acceleration
            + g.position.component_mul(&(r.position - s.position))
            + g.velocity.component_mul(&(r.velocity - s.velocity))
            + Vector3::z() * GRAVITY;
        let z_des = if a_des.norm() > 1e-6 { a_des.normalize() } else { Vector3::z() };
        let z_body = s.attitude.transform_vector(&Vector3::z());
        let q_des = attitude_from_thrust(&z_des, r.yaw);
        let q_e = s.attitude.inverse() * q_des;
        let sign = if q_e.w >= 0.0 { 2.0 } else { -2.0 };
        let k = Vector3::new(g.attitude_xy, g.attitude_xy, g.attitude_z);
        let feedback = k.component_mul(&Vector3::new(q_e.i, q_e.j, q_e.k)) * sign;
        let (w_ff, a_ff) = flatness_feed_forward(r);
        HighLevelOutput {
            rate: w_ff + feedback,
            rate_derivative: a_ff,
            collective_thrust: a_des.dot(&z_body).max(0.0),
            thrust_direction: z_des,
            attitude: q_des,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::trajectory::{Reference, Trajectory};
    use approx::assert_relative_eq;

    #[test]
    fn hover_on_reference_asks_for_gravity_and_no_rates() {
        let c = HighLevelController { gains: HighLevelGains::default() };
        let r = RefPoint { position: Vector3::new(0.0, 0.0, 1.0), yaw: 0.3, ..RefPoint::default() };
        let s = StateEstimate {
            position: r.position,
            velocity: Vector3::zeros(),
            attitude: UnitQuaternion::from_euler_angles(0.0, 0.0, 0.3),
        };
        let o = c.update(&r, &s);
        assert_relative_eq!(o.collective_thrust, GRAVITY, epsilon = 1e-12);
        assert_relative_eq!(o.rate, Vector3::zeros(), epsilon = 1e-12);
    }

    #[test]
    fn feed_forward_rates_are_the_derivative_of_the_reference_attitude() {
        let tr = Trajectory::hover(Vector3::new(0.0, 0.0, 1.0), 0.0, 0.2).back_and_forth(5.7, 12.0, 0.2, 1);
        let at = |t: f64| {
            let r = tr.sample(t);
            attitude_from_thrust(&(r.acceleration + Vector3::z() * GRAVITY).normalize(), r.yaw)
        };
        for t in [0.5, 0.9, 1.3, 2.2] {
            let h = 1e-5;
            let dq = at(t).inverse() * at(t + h);
            let w_num = dq.scaled_axis() / h;
            let (w, a) = flatness_feed_forward(&tr.sample(t));
            assert_relative_eq!(w, w_num, epsilon = 1e-3);
            let (w2, _) = flatness_feed_forward(&tr.sample(t + h));
            assert_relative_eq!(a, (w2 - w) / h, epsilon = 2e-2);
        }
    }
}
