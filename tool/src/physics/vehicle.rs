//! The vehicle as the plant evaluates it: mass, inertia, the rotor model of eqs. (3)–(5), rotor
//! positions and drag-torque directions of eq. (1), rotor fitness and the motor time constants of
//! eq. (7), for any number N of rotors, validated once by the core's rules. For N = 4 the same
//! validation yields the core's [`rotormix::reference::Vehicle`] (airframe, rotor set) that the
//! pipeline flies ([`Vehicle::core`]).

use crate::model::{Geometry, VehicleModel};
use nalgebra::Vector3;
use rotormix::rate_control::{validate_inertia, MotorTimeConstants};
use rotormix::rotor::{RotorModel, RotorSet, ROTORS};
use rotormix::Error;

/// A validated vehicle (SI units; body x forward, y left, z up; rotors numbered and signed as in
/// eq. (1)).
#[derive(Clone, Debug, PartialEq)]
pub struct Vehicle {
    mass: f64,
    inertia: Vector3<f64>,
    rotor: RotorModel<f64>,
    positions: Vec<[f64; 2]>,
    directions: Vec<f64>,
    fitness: Vec<f64>,
    motor: MotorTimeConstants<f64>,
    core: Option<rotormix::reference::Vehicle<f64>>,
}

impl Vehicle {
    /// The vehicle of `model`'s own values (apply [`VehicleModel::effective`] first for the
    /// effect-corrected ones). Checked in this order, each by the core: inertia
    /// ([`validate_inertia`]), mass, one fitness factor per rotor, geometry
    /// ([`rotormix::airframe::Airframe`] for four rotors; finite positions and directions ±1 for
    /// other counts), the rotor model ([`VehicleModel::rotor_model`]), the fitness factors
    /// ([`RotorSet::new`]) and the time constants ([`MotorTimeConstants::new`]).
    pub fn new(model: &VehicleModel) -> Result<Vehicle, Error> {
        let inertia = Vector3::from(model.inertia);
        validate_inertia(&inertia)?;
        if !(model.mass.is_finite() && model.mass > 0.0) {
            return Err(Error::InvalidMass);
        }
        let fitness = model.fitness();
        if fitness.len() != model.rotor_count() {
            return Err(Error::InvalidFitness);
        }
        let quad = match &model.geometry {
            Geometry::Rotors(r) if r.len() != ROTORS => None,
            _ => Some(model.airframe()?),
        };
        let (positions, directions) = match (&quad, &model.geometry) {
            (Some(a), _) => (a.positions().to_vec(), a.directions().to_vec()),
            (None, Geometry::Rotors(r)) => {
                let ok = |p: &[f64; 2], s: f64| p.iter().all(|x| x.is_finite()) && (s == 1.0 || s == -1.0);
                if r.is_empty() || !r.iter().all(|r| ok(&r.position, r.direction)) {
                    return Err(Error::InvalidGeometry);
                }
                (r.iter().map(|r| r.position).collect(), r.iter().map(|r| r.direction).collect())
            }
            (None, Geometry::ArmLength(_)) => return Err(Error::InvalidGeometry),
        };
        let rotor = model.rotor_model()?;
        let rotors = match <[f64; ROTORS]>::try_from(fitness.as_slice()) {
            Ok(g) => Some(RotorSet::new(rotor, g)?),
            Err(_) => {
                for &g in &fitness {
                    RotorSet::new(rotor, [g; ROTORS])?;
                }
                None
            }
        };
        let motor = MotorTimeConstants::new(model.motor.alpha_up, model.motor.alpha_down)?;
        let core = match (quad, rotors) {
            (Some(airframe), Some(rotors)) => {
                Some(rotormix::reference::Vehicle { mass: model.mass, inertia, airframe, rotors, motor })
            }
            _ => None,
        };
        Ok(Vehicle { mass: model.mass, inertia, rotor, positions, directions, fitness, motor, core })
    }

    /// The core's vehicle (quadrotors only, [`Error::InvalidGeometry`] otherwise).
    pub fn core(&self) -> Result<rotormix::reference::Vehicle<f64>, Error> {
        self.core.ok_or(Error::InvalidGeometry)
    }

    /// Number of rotors N.
    pub fn rotors(&self) -> usize {
        self.positions.len()
    }

    /// Mass, kg.
    pub fn mass(&self) -> f64 {
        self.mass
    }

    /// Diagonal inertia, kg m².
    pub fn inertia(&self) -> Vector3<f64> {
        self.inertia
    }

    /// The rotor model (thrust and drag-torque maps, command range; eqs. 3–5).
    pub fn rotor(&self) -> &RotorModel<f64> {
        &self.rotor
    }

    /// Rotor positions (x_i, y_i), m, body.
    pub fn positions(&self) -> &[[f64; 2]] {
        &self.positions
    }

    /// Drag-torque directions s_i (±1) of eq. (1).
    pub fn directions(&self) -> &[f64] {
        &self.directions
    }

    /// Rotor fitness factors γ_i.
    pub fn fitness(&self) -> &[f64] {
        &self.fitness
    }

    /// The motor time constants of eq. (7).
    pub fn motor(&self) -> &MotorTimeConstants<f64> {
        &self.motor
    }

    /// The steady-state thrust γ_i f(u) of rotor `i` (0-based) at command `u` (clamped to the
    /// command range; a non-finite command idles at u_min), N (eq. 3).
    pub fn steady_thrust(&self, i: usize, u: f64) -> f64 {
        let (lo, hi) = self.rotor.command_range();
        self.fitness[i] * self.rotor.thrust(if u.is_finite() { u.clamp(lo, hi) } else { lo })
    }

    /// The drag-torque magnitude γ_i τ(u(f_i / γ_i)) of rotor `i` producing thrust `f_i` N in free
    /// air, N m: the torque map at the command that produces that thrust (eqs. 4–5; κ f_i for the
    /// constant-κ model).
    pub fn drag_torque(&self, i: usize, f_i: f64) -> f64 {
        let g = self.fitness[i];
        let f = f_i / g;
        g * match self.rotor.drag_torque_map() {
            rotormix::rotor::DragTorqueMap::ConstantKappa(k) => k * f,
            rotormix::rotor::DragTorqueMap::Polynomial(p) => p.eval(self.rotor.command(f)),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::RotorSpec;

    #[test]
    fn the_reference_quadrotor_is_the_core_reference_vehicle() {
        let v = Vehicle::new(&VehicleModel::paper_reference()).unwrap();
        assert_eq!(v.core().unwrap(), rotormix::reference::paper_quadrotor::<f64>().unwrap());
        assert_eq!(v.rotors(), 4);
        assert_eq!(v.directions(), &[1.0, -1.0, 1.0, -1.0]);
    }

    #[test]
    fn other_rotor_counts_are_validated_but_have_no_core_vehicle() {
        let mut m = VehicleModel::paper_reference();
        let hexa = |k: usize| {
            let a = k as f64 * std::f64::consts::FRAC_PI_3;
            RotorSpec {
                position: [0.2 * a.cos(), 0.2 * a.sin()],
                direction: if k.is_multiple_of(2) { 1.0 } else { -1.0 },
            }
        };
        m.geometry = Geometry::Rotors((0..6).map(hexa).collect());
        let v = Vehicle::new(&m).unwrap();
        assert_eq!(v.rotors(), 6);
        assert_eq!(v.core(), Err(Error::InvalidGeometry));
        m.motor.fitness = Some(vec![1.0, 1.0, 3.0, 1.0, 1.0, 1.0]);
        assert_eq!(Vehicle::new(&m), Err(Error::InvalidFitness));
        m.motor.fitness = None;
        if let Geometry::Rotors(r) = &mut m.geometry {
            r[2].direction = 0.5;
        }
        assert_eq!(Vehicle::new(&m), Err(Error::InvalidGeometry));
        m.mass = 0.0;
        assert_eq!(Vehicle::new(&m), Err(Error::InvalidMass));
    }
}
