//! Airframe geometry: where the rotors sit and which way their drag torque acts, and the map from
//! rotor thrusts to body torques and collective thrust, eqs. (1)–(2).
//!
//! Body frame x forward, y left, z up (the paper's Fig. 2). A rotor at `(x_i, y_i)` with thrust
//! `f_i` along body +z produces the torque `(y_i f_i, -x_i f_i, s_i κ_i f_i)`, where `s_i = ±1` is
//! the sign of its drag torque about body z. For the paper's quad X of arm length `l`, eq. (1):
//! rotor 1 at (+l/√2, +l/√2), 2 at (+l/√2, −l/√2), 3 at (−l/√2, −l/√2), 4 at (−l/√2, +l/√2), and
//! `s = (+1, −1, +1, −1)`.
//!
//! Every solution of the roll, pitch and collective-thrust rows of (1)–(2) is
//! `f = f_p + λ n`: a particular solution `f_p = P [η_x, η_y, F]` plus a multiple of the null vector
//! `n` of those rows. Only the yaw row depends on κ, and it fixes λ. The mixers and Algorithm 1 work
//! in this form, which turns every 4×4 solve of the paper into a dot product.

use crate::error::{check_finite, Error};
use crate::rotor::ROTORS;
use crate::scalar::lanes::Lanes;
use crate::Real;
use nalgebra::{Matrix3, Matrix3x4, Matrix4, Vector3};

/// Body torque η (N m, body frame) and collective thrust F = m c (N) of eqs. (1)–(2).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Wrench<T: Real> {
    /// η = (η_x, η_y, η_z), N m.
    pub torque: Vector3<T>,
    /// Collective thrust F = m c, N (c is the mass-normalized collective thrust, m/s²).
    pub collective_thrust: T,
}

impl<T: Real> Wrench<T> {
    /// A wrench from its body torque (N m) and collective thrust (N).
    pub fn new(torque: Vector3<T>, collective_thrust: T) -> Self {
        Self { torque, collective_thrust }
    }

    /// `true` when all four components are finite.
    pub fn is_finite(&self) -> bool {
        crate::scalar::all_finite(&[self.torque.x, self.torque.y, self.torque.z, self.collective_thrust])
    }
}

/// The geometry of a quadrotor and the structure of its allocation, precomputed once.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Airframe<T: Real> {
    /// Rotor positions x_i and y_i, m (four rotors side by side, as the hot path reads them).
    x: [T; ROTORS],
    y: [T; ROTORS],
    directions: [T; ROTORS],
    /// Particular solution map f_p = P [η_x, η_y, F] (minimum-norm, 4×3), by columns.
    particular: [[T; ROTORS]; 3],
    /// Null vector n of the roll, pitch and thrust rows, signed so that s_i n_i > 0.
    null: [T; ROTORS],
    /// s_i n_i: the yaw row's weights on λ (times κ_i).
    yaw_null: [T; ROTORS],
    /// 1 / n_i (every n_i is nonzero, since s_i n_i > 0).
    inv_null: [T; ROTORS],
    /// 1 / P_i,F (every one is positive).
    inv_thrust_direction: [T; ROTORS],
}

impl<T: Real> Airframe<T> {
    /// The paper's quad X with arm length `l` m (centre to rotor axis), numbered and signed as in eq. (1).
    pub fn quad_x(arm_length: T) -> Result<Self, Error> {
        check_finite(&[arm_length])?;
        if arm_length <= T::zero() {
            return Err(Error::InvalidGeometry);
        }
        let a = arm_length * T::lit(core::f64::consts::FRAC_1_SQRT_2);
        let one = T::one();
        Self::from_rotors([[a, a], [a, -a], [-a, -a], [-a, a]], [one, -one, one, -one])
    }

    /// Any quadrotor: rotor positions `(x_i, y_i)` in m in the body frame relative to the centre of
    /// mass, and drag-torque directions `s_i` (±1) about body z, in the paper's numbering.
    ///
    /// Refused ([`Error::InvalidGeometry`]) unless roll, pitch, yaw and collective thrust are
    /// independent for every positive κ: the roll/pitch/thrust rows must have rank 3, their null
    /// vector n must satisfy `s_i n_i > 0` for all rotors (so that the yaw row never vanishes), and
    /// raising the collective thrust alone must raise every rotor's thrust.
    pub fn from_rotors(positions: [[T; 2]; ROTORS], directions: [T; ROTORS]) -> Result<Self, Error> {
        check_finite(positions.as_flattened())?;
        check_finite(&directions)?;
        if directions.iter().any(|&s| s != T::one() && s != -T::one()) {
            return Err(Error::InvalidGeometry);
        }
        let b = Matrix3x4::from_fn(|r, c| match r {
            0 => positions[c][1],
            1 => -positions[c][0],
            _ => T::one(),
        });
        let null = null_vector(&b);
        let scale = null.iter().fold(T::zero(), |m, v| crate::scalar::max(m, v.abs()));
        if scale <= T::lit(1e-12) * (T::one() + b.norm_squared()) {
            return Err(Error::InvalidGeometry);
        }
        let orient = if null[0] * directions[0] > T::zero() { T::one() } else { -T::one() };
        let null = null.map(|v| orient * v / scale);
        let yaw_null: [T; ROTORS] = core::array::from_fn(|i| directions[i] * null[i]);
        if yaw_null.iter().any(|&w| w <= T::zero()) {
            return Err(Error::InvalidGeometry);
        }
        let bbt: Matrix3<T> = b * b.transpose();
        let p = b.transpose() * bbt.try_inverse().ok_or(Error::InvalidGeometry)?;
        let particular: [[T; ROTORS]; 3] = core::array::from_fn(|c| core::array::from_fn(|i| p[(i, c)]));
        if particular[2].iter().any(|&p| p <= T::zero()) {
            return Err(Error::InvalidGeometry);
        }
        let inv_null = null.map(|v| T::one() / v);
        let inv_thrust_direction = particular[2].map(|p| T::one() / p);
        let (x, y) = (positions.map(|p| p[0]), positions.map(|p| p[1]));
        Ok(Self { x, y, directions, particular, null, yaw_null, inv_null, inv_thrust_direction })
    }

    /// Rotor positions (x_i, y_i), m, body frame.
    pub fn positions(&self) -> [[T; 2]; ROTORS] {
        core::array::from_fn(|i| [self.x[i], self.y[i]])
    }

    /// Drag-torque directions s_i (±1) of eq. (1).
    pub fn directions(&self) -> &[T; ROTORS] {
        &self.directions
    }

    /// The allocation matrix of eqs. (1)–(2) for drag-torque coefficients κ_i (m): rows η_x, η_y,
    /// η_z and F, so that `[η; F] = A(κ) f`.
    pub fn allocation(&self, kappa: &[T; ROTORS]) -> Matrix4<T> {
        Matrix4::from_fn(|r, c| match r {
            0 => self.y[c],
            1 => -self.x[c],
            2 => self.directions[c] * kappa[c],
            _ => T::one(),
        })
    }

    /// The wrench that thrusts `f_i` (N) produce with coefficients κ_i (m), eqs. (1)–(2).
    #[inline]
    pub fn wrench(&self, thrusts: &[T; ROTORS], kappa: &[T; ROTORS]) -> Wrench<T> {
        let f = T::X4::load(thrusts);
        let (x, y, s) = (T::X4::load(&self.x), T::X4::load(&self.y), T::X4::load(&self.directions));
        let w = T::X4::sums(y * f, -(x * f), s * T::X4::load(kappa) * f, f).store();
        Wrench::new(Vector3::new(w[0], w[1], w[2]), w[3])
    }

    /// Yaw torque η_z = Σ s_i κ_i f_i (N m), the third row of eq. (1).
    #[inline(always)]
    pub fn yaw_torque(&self, thrusts: &[T; ROTORS], kappa: &[T; ROTORS]) -> T {
        (0..ROTORS).fold(T::zero(), |acc, i| acc + self.directions[i] * kappa[i] * thrusts[i])
    }

    /// The particular solution f_p = P [η_x, η_y, F] of the roll, pitch and thrust rows (N).
    #[inline(always)]
    pub(crate) fn particular(&self, w: &Wrench<T>) -> [T; ROTORS] {
        let (p, s) = (&self.particular, T::X4::splat);
        let (px, py, pf) = (T::X4::load(&p[0]), T::X4::load(&p[1]), T::X4::load(&p[2]));
        (px * s(w.torque.x) + py * s(w.torque.y) + pf * s(w.collective_thrust)).store()
    }

    /// f_p + λ n (N).
    #[inline(always)]
    pub(crate) fn along_null(&self, fp: &[T; ROTORS], lambda: T) -> [T; ROTORS] {
        self.along_null_lanes(T::X4::load(fp), T::X4::splat(lambda)).store()
    }

    /// [`Airframe::along_null`] in lanes, with λ in every lane (N).
    #[inline(always)]
    pub(crate) fn along_null_lanes(&self, fp: T::X4, lambda: T::X4) -> T::X4 {
        fp + lambda * T::X4::load(&self.null)
    }

    /// The null vector n (the yaw direction of thrust space, roll, pitch and F unchanged).
    #[inline(always)]
    pub(crate) fn null(&self) -> &[T; ROTORS] {
        &self.null
    }

    /// 1 / n_i.
    #[inline(always)]
    pub(crate) fn inv_null(&self) -> &[T; ROTORS] {
        &self.inv_null
    }

    /// 1 / P_i,F per rotor, where P_i,F (the column of P for F) is the change of f_i per newton of
    /// collective thrust with roll and pitch kept: the direction of Algorithm 1's collective-thrust
    /// shift, 1/4 each for a symmetric quad X.
    #[inline(always)]
    pub(crate) fn inv_thrust_direction(&self) -> &[T; ROTORS] {
        &self.inv_thrust_direction
    }

    /// `thrusts + shift P_F`: the thrusts with the collective thrust changed by `shift` N (in every
    /// lane), roll and pitch kept (N).
    #[inline(always)]
    pub(crate) fn along_thrust(&self, thrusts: T::X4, shift: T::X4) -> T::X4 {
        thrusts + shift * T::X4::load(&self.particular[2])
    }

    /// The yaw row's weights on λ, s_i n_i (each > 0).
    #[inline(always)]
    pub(crate) fn yaw_null(&self) -> &[T; ROTORS] {
        &self.yaw_null
    }

    /// The λ interval on which every f_p,i + λ n_i lies in `[lower_i, upper_i]` (empty, lower end
    /// above upper end, when there is none). For a NaN f_p,i the ends are not reliable (a NaN
    /// thrust is clipped by Algorithm 1's last stage).
    #[inline(always)]
    pub(crate) fn null_interval(&self, fp: &[T; ROTORS], lower: &[T; ROTORS], upper: &[T; ROTORS]) -> (T, T) {
        let (fp, inv) = (T::X4::load(fp), T::X4::load(&self.inv_null));
        let a = (T::X4::load(lower) - fp) * inv;
        let b = (T::X4::load(upper) - fp) * inv;
        (a.min(b).max_lane(), a.max(b).min_lane())
    }

    /// The yaw torque along the line f_p + λ n is `c0 + λ d` with c0 = Σ s_i κ_i f_p,i and
    /// d = Σ s_i κ_i n_i > 0; returns (c0, d).
    ///
    /// Written as κ_i (s_i f_p,i) so that s_i f_p,i, constant over the mixer's iterations, is
    /// computed once, and summed pairwise so that the four products reduce as a tree.
    #[inline(always)]
    pub(crate) fn yaw_line(&self, fp: &[T; ROTORS], kappa: &[T; ROTORS]) -> (T, T) {
        self.yaw_line_weighted(self.yaw_weights(fp), kappa)
    }

    /// s_i f_p,i, the weights of κ_i in c0 of [`Airframe::yaw_line`].
    #[inline(always)]
    pub(crate) fn yaw_weights(&self, fp: &[T; ROTORS]) -> T::X4 {
        T::X4::load(&self.directions) * T::X4::load(fp)
    }

    /// [`Airframe::yaw_line`] from the weights [`Airframe::yaw_weights`] (computed once per call).
    #[inline(always)]
    pub(crate) fn yaw_line_weighted(&self, sfp: T::X4, kappa: &[T; ROTORS]) -> (T, T) {
        let k = T::X4::load(kappa);
        T::X4::sum2(k * sfp, k * T::X4::load(&self.yaw_null))
    }

    /// [`Airframe::yaw_line`] for κ_i = κ on every rotor: (κ Σ s_i f_p,i, κ Σ s_i n_i), the sums
    /// taken before κ is known.
    #[inline(always)]
    pub(crate) fn yaw_line_equal(&self, fp: &[T; ROTORS], kappa: T) -> (T, T) {
        let sfp = T::X4::load(&self.directions) * T::X4::load(fp);
        let (c, d) = T::X4::sum2(sfp, T::X4::load(&self.yaw_null));
        (kappa * c, kappa * d)
    }
}

/// The null vector of a 3×4 matrix from its signed 3×3 minors (zero when the rank is below 3).
fn null_vector<T: Real>(b: &Matrix3x4<T>) -> [T; ROTORS] {
    core::array::from_fn(|j| {
        let cols: [usize; 3] = match j {
            0 => [1, 2, 3],
            1 => [0, 2, 3],
            2 => [0, 1, 3],
            _ => [0, 1, 2],
        };
        let m = Matrix3::from_fn(|r, c| b[(r, cols[c])]);
        let sign = if j % 2 == 0 { T::one() } else { -T::one() };
        sign * m.determinant()
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn quad_x_reproduces_eq_1_and_2_coefficients() {
        let l = 0.17_f64;
        let frame = Airframe::quad_x(l).unwrap();
        let kappa = [0.016, 0.017, 0.018, 0.019];
        let f = [1.1, 1.3, 1.2, 1.4];
        let w = frame.wrench(&f, &kappa);
        let h = core::f64::consts::SQRT_2 / 2.0 * l;
        assert_relative_eq!(w.torque.x, h * (f[0] - f[1] - f[2] + f[3]), epsilon = 1e-15);
        assert_relative_eq!(w.torque.y, h * (-f[0] - f[1] + f[2] + f[3]), epsilon = 1e-15);
        assert_relative_eq!(
            w.torque.z,
            kappa[0] * f[0] - kappa[1] * f[1] + kappa[2] * f[2] - kappa[3] * f[3],
            epsilon = 1e-15
        );
        assert_relative_eq!(w.collective_thrust, f.iter().sum::<f64>(), epsilon = 1e-15);
        let a = frame.allocation(&kappa);
        let v = a * nalgebra::Vector4::from(f);
        assert_relative_eq!(v[2], w.torque.z, epsilon = 1e-15);
    }

    #[test]
    fn structure_splits_the_allocation_for_quad_x() {
        let frame = Airframe::quad_x(0.2_f64).unwrap();
        assert_eq!(*frame.null(), [1.0, -1.0, 1.0, -1.0]);
        for i in 0..4 {
            assert_relative_eq!(frame.inv_thrust_direction()[i], 4.0, epsilon = 1e-13);
        }
        let w = Wrench::new(Vector3::new(0.1, -0.05, 0.0), 5.0);
        let fp = frame.particular(&w);
        let back = frame.wrench(&fp, &[0.0; 4]);
        assert_relative_eq!(back.torque.x, 0.1, epsilon = 1e-14);
        assert_relative_eq!(back.torque.y, -0.05, epsilon = 1e-14);
        assert_relative_eq!(back.collective_thrust, 5.0, epsilon = 1e-14);
    }

    #[test]
    fn general_geometry_is_accepted_and_degenerate_ones_refused() {
        // A wide "H" frame with a centre-of-mass offset.
        let pos = [[0.12, 0.2], [0.1, -0.2], [-0.14, -0.18], [-0.1, 0.22]];
        let frame = Airframe::from_rotors(pos, [1.0, -1.0, 1.0, -1.0]).unwrap();
        let w = Wrench::new(Vector3::new(0.2, 0.1, 0.0), 8.0);
        let back = frame.wrench(&frame.particular(&w), &[0.0; 4]);
        assert_relative_eq!(back.torque.x, 0.2, epsilon = 1e-13);
        // All rotors on one line: no pitch authority.
        let line = [[0.0, 0.1], [0.0, -0.1], [0.0, 0.2], [0.0, -0.2]];
        assert_eq!(Airframe::from_rotors(line, [1.0, -1.0, 1.0, -1.0]), Err(Error::InvalidGeometry));
        // Same spin direction on adjacent rotors of a quad X: yaw and roll couple, no yaw authority.
        let x = Airframe::quad_x(0.2_f64).unwrap();
        assert_eq!(Airframe::from_rotors(x.positions(), [1.0, 1.0, -1.0, -1.0]), Err(Error::InvalidGeometry));
        assert_eq!(Airframe::from_rotors(x.positions(), [1.0, 2.0, -1.0, -1.0]), Err(Error::InvalidGeometry));
        assert_eq!(Airframe::quad_x(0.0_f64), Err(Error::InvalidGeometry));
        assert_eq!(Airframe::quad_x(f64::NAN), Err(Error::NonFiniteParameter));
    }
}
