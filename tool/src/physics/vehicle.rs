//! The vehicle as the plant evaluates it: mass, inertia, the rotor model of eqs. (3)–(5), rotor
//! positions and drag-torque directions of eq. (1), rotor fitness and the motor time constants of
//! eq. (7), for any number N of rotors, validated once by the core's rules ([`Vehicle::new`]; a
//! model file's tables become [`VehicleParts`] in `model::VehicleModel::validated`). For N = 4 the
//! same validation yields the core's [`rotormix::reference::Vehicle`] (airframe, rotor set) that
//! the pipeline flies ([`Vehicle::core`]).

use nalgebra::Vector3;
use rotormix::airframe::Airframe;
use rotormix::rate_control::{validate_inertia, MotorTimeConstants};
use rotormix::rotor::{RotorModel, RotorSet, ROTORS};
use rotormix::Error;

/// Where the rotors are.
#[derive(Clone, Debug, PartialEq)]
pub enum Layout {
    /// Four rotors, validated by the core's [`Airframe`] (eqs. 1–2).
    Quad(Box<Airframe<f64>>),
    /// Any other number of rotors: positions (x_i, y_i), m, body, and drag-torque directions s_i.
    Rotors {
        /// (x_i, y_i), m, body frame, relative to the centre of mass.
        positions: Vec<[f64; 2]>,
        /// s_i, ±1.
        directions: Vec<f64>,
    },
}

/// A vehicle's values as a model gives them, the conversions of its geometry and motor tables to the
/// core's types kept with their errors so that [`Vehicle::new`] reports the first problem in the
/// core's order.
#[derive(Clone, Debug, PartialEq)]
pub struct VehicleParts {
    /// Mass, kg.
    pub mass: f64,
    /// Diagonal inertia [Jxx, Jyy, Jzz], kg m².
    pub inertia: [f64; 3],
    /// The number of rotors N the model declares.
    pub rotors: usize,
    /// Fitness factors γ_i, one per rotor.
    pub fitness: Vec<f64>,
    /// The rotor layout, or why it is invalid.
    pub layout: Result<Layout, Error>,
    /// The rotor model (eqs. 3–5), or why it is invalid.
    pub rotor: Result<RotorModel<f64>, Error>,
    /// α_up and α_down of eq. (7), s.
    pub alpha: [f64; 2],
}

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
    /// Validates `parts` in the core's order: inertia ([`validate_inertia`]), mass, one fitness
    /// factor per rotor, each in (0, 2] ([`RotorSet::new`]'s rule), the layout (N rotors with
    /// finite positions and directions ±1), the rotor model and the time constants
    /// ([`MotorTimeConstants::new`]).
    pub fn new(parts: VehicleParts) -> Result<Vehicle, Error> {
        let inertia = Vector3::from(parts.inertia);
        validate_inertia(&inertia)?;
        if !(parts.mass.is_finite() && parts.mass > 0.0) {
            return Err(Error::InvalidMass);
        }
        let fitness = parts.fitness;
        if fitness.len() != parts.rotors || !fitness.iter().all(|&g| g > 0.0 && g <= 2.0) {
            return Err(Error::InvalidFitness);
        }
        let (positions, directions, airframe) = match parts.layout? {
            Layout::Quad(a) => (a.positions().to_vec(), a.directions().to_vec(), Some(*a)),
            Layout::Rotors { positions, directions } => {
                let ok = |p: &[f64; 2], s: f64| p.iter().all(|x| x.is_finite()) && (s == 1.0 || s == -1.0);
                if directions.len() != positions.len() || !positions.iter().zip(&directions).all(|(p, &s)| ok(p, s)) {
                    return Err(Error::InvalidGeometry);
                }
                (positions, directions, None)
            }
        };
        if positions.len() != parts.rotors {
            return Err(Error::InvalidGeometry);
        }
        let rotor = parts.rotor?;
        let motor = MotorTimeConstants::new(parts.alpha[0], parts.alpha[1])?;
        let core = match (airframe, <[f64; ROTORS]>::try_from(fitness.as_slice())) {
            (Some(airframe), Ok(g)) => Some(rotormix::reference::Vehicle {
                mass: parts.mass,
                inertia,
                airframe,
                rotors: RotorSet::new(rotor, g)?,
                motor,
            }),
            _ => None,
        };
        Ok(Vehicle { mass: parts.mass, inertia, rotor, positions, directions, fitness, motor, core })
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
        let mut out = [0.0];
        self.drag_torques_of(&self.fitness[i..i + 1], &[f_i], &mut out);
        out[0]
    }

    /// [`Vehicle::drag_torque`] of every rotor, thrusts `lag` (N) in, torques (N m) to `out`.
    #[inline]
    pub fn drag_torques(&self, lag: &[f64], out: &mut [f64]) {
        self.drag_torques_of(&self.fitness, lag, out)
    }

    #[inline(always)]
    fn drag_torques_of(&self, fitness: &[f64], lag: &[f64], out: &mut [f64]) {
        for ((o, &f), &g) in out.iter_mut().zip(lag).zip(fitness) {
            *o = f / g;
        }
        match self.rotor.drag_torque_map() {
            rotormix::rotor::DragTorqueMap::ConstantKappa(k) => {
                out.iter_mut().zip(fitness).for_each(|(o, &g)| *o = g * (k * *o));
            }
            rotormix::rotor::DragTorqueMap::Polynomial(p) => {
                self.rotor.commands_in_place(out);
                out.iter_mut().zip(fitness).for_each(|(o, &g)| *o = g * p.eval(*o));
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parts(layout: Layout, fitness: Vec<f64>) -> VehicleParts {
        let rotors = match &layout {
            Layout::Quad(_) => ROTORS,
            Layout::Rotors { positions, .. } => positions.len(),
        };
        VehicleParts {
            mass: 0.503,
            inertia: [2.5e-3, 2.5e-3, 4.0e-3],
            rotors,
            layout: Ok(layout),
            rotor: rotormix::reference::paper_rotor_model(),
            fitness,
            alpha: [0.011, 0.027],
        }
    }

    #[test]
    fn the_reference_quadrotor_is_the_core_reference_vehicle() {
        let v = Vehicle::new(parts(Layout::Quad(Box::new(Airframe::quad_x(0.17).unwrap())), vec![1.0; 4])).unwrap();
        assert_eq!(v.core().unwrap(), rotormix::reference::paper_quadrotor::<f64>().unwrap());
        assert_eq!(v.rotors(), 4);
        assert_eq!(v.directions(), &[1.0, -1.0, 1.0, -1.0]);
    }

    #[test]
    fn other_rotor_counts_are_validated_but_have_no_core_vehicle() {
        let hexa = |k: usize| {
            let a = k as f64 * std::f64::consts::FRAC_PI_3;
            ([0.2 * a.cos(), 0.2 * a.sin()], if k.is_multiple_of(2) { 1.0 } else { -1.0 })
        };
        let layout = |d2: f64| Layout::Rotors {
            positions: (0..6).map(|k| hexa(k).0).collect(),
            directions: (0..6).map(|k| if k == 2 { d2 } else { hexa(k).1 }).collect(),
        };
        let v = Vehicle::new(parts(layout(1.0), vec![1.0; 6])).unwrap();
        assert_eq!(v.rotors(), 6);
        assert_eq!(v.core(), Err(Error::InvalidGeometry));
        assert_eq!(Vehicle::new(parts(layout(1.0), vec![1.0, 1.0, 3.0, 1.0, 1.0, 1.0])), Err(Error::InvalidFitness));
        assert_eq!(Vehicle::new(parts(layout(1.0), vec![1.0; 4])), Err(Error::InvalidFitness));
        let wrong_count = VehicleParts { rotors: 4, ..parts(layout(1.0), vec![1.0; 4]) };
        assert_eq!(Vehicle::new(wrong_count), Err(Error::InvalidGeometry));
        assert_eq!(Vehicle::new(parts(layout(0.5), vec![1.0; 6])), Err(Error::InvalidGeometry));
        let massless = VehicleParts { mass: 0.0, ..parts(layout(1.0), vec![1.0; 6]) };
        assert_eq!(Vehicle::new(massless), Err(Error::InvalidMass));
    }
}
