//! The rotor geometry of eqs. (1)–(2) for any number of rotors N, with one constant drag-torque
//! coefficient κ (m):
//!
//! [η_x, η_y, η_z, F]ᵀ = A(κ) f,  rows of A(κ): (y_i), (−x_i), (s_i κ), (1),
//!
//! f the rotor thrusts (N), η the body torque (N m), F the collective thrust (N). The core's
//! [`rotormix::airframe::Airframe`] covers N = 4 (its mixers solve the 4×4 system exactly); this
//! type serves the tool for N ≠ 4: the physical check of a model file and the simulator's allocator
//! ([`crate::sim::multirotor`]), until the core gains an N-rotor allocator.

use nalgebra::{DMatrix, Vector4};
use rotormix::airframe::Wrench;
use rotormix::Error;

/// Smallest singular value of A(1), relative to its largest, below which roll, pitch, yaw and
/// collective thrust are taken as not independent.
const RANK_TOLERANCE: f64 = 1e-9;

/// N rotor positions and directions with the minimum-norm inverse of their allocation.
#[derive(Clone, Debug, PartialEq)]
pub struct MultirotorGeometry {
    positions: Vec<[f64; 2]>,
    directions: Vec<f64>,
    /// A(1)⁺ = A(1)ᵀ (A(1) A(1)ᵀ)⁻¹, N×4: thrusts per unit of η_x, η_y, η_z / κ and F.
    inverse: DMatrix<f64>,
}

impl MultirotorGeometry {
    /// Rotor positions (x_i, y_i) in m (body frame, relative to the centre of mass) and drag-torque
    /// directions s_i (±1) about body z, in the paper's numbering.
    ///
    /// Refused ([`Error::InvalidGeometry`]) unless roll, pitch, yaw torque and collective thrust are
    /// independent (A has rank 4, so N ≥ 4) and raising the collective thrust alone raises every
    /// rotor's thrust (every entry of A⁺'s thrust column > 0, so hover needs no rotor at zero);
    /// non-finite values give [`Error::NonFiniteParameter`].
    pub fn new(positions: Vec<[f64; 2]>, directions: Vec<f64>) -> Result<Self, Error> {
        if positions.iter().flatten().chain(&directions).any(|x| !x.is_finite()) {
            return Err(Error::NonFiniteParameter);
        }
        let n = positions.len();
        if n < 4 || directions.len() != n || directions.iter().any(|&s| s != 1.0 && s != -1.0) {
            return Err(Error::InvalidGeometry);
        }
        let a = allocation(&positions, &directions, 1.0);
        let sv = a.clone().svd(false, false).singular_values;
        let (lo, hi) = (sv.min(), sv.max());
        if lo <= RANK_TOLERANCE * hi {
            return Err(Error::InvalidGeometry);
        }
        let inverse = a.transpose() * (&a * a.transpose()).try_inverse().ok_or(Error::InvalidGeometry)?;
        if !inverse.column(3).iter().all(|&h| h > 0.0) {
            return Err(Error::InvalidGeometry);
        }
        Ok(Self { positions, directions, inverse })
    }

    /// N, the number of rotors.
    pub fn len(&self) -> usize {
        self.positions.len()
    }

    /// Always `false`: a geometry has at least four rotors.
    pub fn is_empty(&self) -> bool {
        self.positions.is_empty()
    }

    /// The wrench that thrusts `f` (N) produce with the constant κ (m), eqs. (1)–(2).
    pub fn wrench(&self, thrusts: &[f64], kappa: f64) -> Wrench<f64> {
        let mut w = Wrench::new(nalgebra::Vector3::zeros(), 0.0);
        for ((p, s), &f) in self.positions.iter().zip(&self.directions).zip(thrusts) {
            w.torque += nalgebra::Vector3::new(p[1] * f, -p[0] * f, s * kappa * f);
            w.collective_thrust += f;
        }
        w
    }

    /// The minimum-norm thrusts (N) that produce `w` with the constant κ (m):
    /// f = A(κ)⁺ w = A(1)⁺ diag(1, 1, 1/κ, 1) w (A has full row rank).
    pub fn minimum_norm(&self, w: &Wrench<f64>, kappa: f64) -> Vec<f64> {
        let v = Vector4::new(w.torque.x, w.torque.y, w.torque.z / kappa, w.collective_thrust);
        (&self.inverse * v).iter().copied().collect()
    }
}

/// A(κ) of eqs. (1)–(2), 4×N.
fn allocation(positions: &[[f64; 2]], directions: &[f64], kappa: f64) -> DMatrix<f64> {
    DMatrix::from_fn(4, positions.len(), |r, c| match r {
        0 => positions[c][1],
        1 => -positions[c][0],
        2 => directions[c] * kappa,
        _ => 1.0,
    })
}

/// A hexarotor X of arm length `arm` m for tests: rotors every 60° counter-clockwise from 30°,
/// directions alternating.
#[cfg(test)]
pub(crate) fn hexa_x(arm: f64) -> MultirotorGeometry {
    let positions = (0..6)
        .map(|i| {
            let a = (30.0 + 60.0 * i as f64).to_radians();
            [arm * a.cos(), arm * a.sin()]
        })
        .collect();
    MultirotorGeometry::new(positions, alternating(6)).unwrap()
}

#[cfg(test)]
fn alternating(n: usize) -> Vec<f64> {
    (0..n).map(|i| if i.is_multiple_of(2) { 1.0 } else { -1.0 }).collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;
    use nalgebra::Vector3;

    #[test]
    fn minimum_norm_thrusts_produce_the_wrench() {
        let g = hexa_x(0.2);
        let w = Wrench::new(Vector3::new(0.05, -0.03, 0.01), 12.0);
        let f = g.minimum_norm(&w, 0.016);
        let back = g.wrench(&f, 0.016);
        assert_relative_eq!(back.torque, w.torque, epsilon = 1e-12);
        assert_relative_eq!(back.collective_thrust, w.collective_thrust, epsilon = 1e-12);
        // Hover alone: equal thrusts on a symmetric frame.
        let h = g.minimum_norm(&Wrench::new(Vector3::zeros(), 6.0), 0.016);
        for fi in h {
            assert_relative_eq!(fi, 1.0, epsilon = 1e-12);
        }
    }

    #[test]
    fn quad_x_agrees_with_the_core_airframe() {
        let a = 0.17 * std::f64::consts::FRAC_1_SQRT_2;
        let pos = [[a, a], [a, -a], [-a, -a], [-a, a]];
        let g = MultirotorGeometry::new(pos.to_vec(), vec![1.0, -1.0, 1.0, -1.0]).unwrap();
        let core = rotormix::airframe::Airframe::quad_x(0.17).unwrap();
        let f = [1.1, 1.3, 1.2, 1.25];
        let (ours, theirs) = (g.wrench(&f, 0.02), core.wrench(&f, &[0.02; 4]));
        assert_relative_eq!(ours.torque, theirs.torque, epsilon = 1e-15);
        assert_relative_eq!(ours.collective_thrust, theirs.collective_thrust, epsilon = 1e-15);
    }

    #[test]
    fn degenerate_geometries_are_refused() {
        // Fewer than four rotors; all rotors on one line (no roll torque); equal directions (no yaw).
        assert_eq!(MultirotorGeometry::new(vec![[0.1, 0.0]; 3], vec![1.0; 3]), Err(Error::InvalidGeometry));
        let line: Vec<[f64; 2]> = (0..6).map(|i| [0.1 * i as f64 - 0.25, 0.0]).collect();
        let alt = alternating(6);
        assert_eq!(MultirotorGeometry::new(line, alt.clone()), Err(Error::InvalidGeometry));
        let g = hexa_x(0.2);
        assert_eq!(MultirotorGeometry::new(g.positions.clone(), vec![1.0; 6]), Err(Error::InvalidGeometry));
        assert_eq!(MultirotorGeometry::new(g.positions.clone(), vec![1.0; 5]), Err(Error::InvalidGeometry));
        let mut nan = g.positions.clone();
        nan[2][0] = f64::NAN;
        assert_eq!(MultirotorGeometry::new(nan, alt.clone()), Err(Error::NonFiniteParameter));
        // All rotors on one side of the centre of mass: hovering needs a rotor below zero thrust.
        let shifted: Vec<[f64; 2]> = g.positions.iter().map(|p| [p[0] + 0.5, p[1]]).collect();
        assert_eq!(MultirotorGeometry::new(shifted, alt), Err(Error::InvalidGeometry));
    }
}
