//! The vehicle model of `../shared/spec/formats.md` section 2 as plain data, and its conversion to
//! the core's validated types. Reading and writing the TOML file lives in [`mod@file`].
//!
//! The model builds on [`crate::physics`] (its `[effects.*]` tables are [`Effect`]s, and the
//! effects that replace a model value are applied here, in [`VehicleModel::effective`]); physics
//! never refers to the model.

pub mod file;
pub mod multirotor;
pub mod plausible;

pub use plausible::{check_ranges, plausibility, Implausible};

use crate::physics::effects::{Effect, EffectKind};
use crate::physics::plant::Plant;
use crate::physics::vehicle::{Layout, VehicleParts};
use multirotor::MultirotorGeometry;
use rotormix::airframe::Airframe;
use rotormix::reference::Vehicle;
use rotormix::rotor::{DragTorqueMap, Quadratic, RotorModel, ROTORS};

/// How the drag torque is given: `torque = [k2, k1, k0]` (N m, eq. 4) or `kappa` (m).
#[derive(Clone, Debug, PartialEq)]
pub enum DragSpec {
    /// τ(u) polynomial [k2, k1, k0], N m.
    Torque([f64; 3]),
    /// Constant drag-torque coefficient κ, m.
    Kappa(f64),
}

/// The `[motor]` table.
#[derive(Clone, Debug, PartialEq)]
pub struct MotorSpec {
    /// Thrust map f(u) = [k2, k1, k0], N (eq. 3).
    pub thrust: [f64; 3],
    /// Drag torque.
    pub drag: DragSpec,
    /// α_up, s (eq. 7).
    pub alpha_up: f64,
    /// α_down, s.
    pub alpha_down: f64,
    /// Lowest motor command.
    pub u_min: f64,
    /// Highest motor command.
    pub u_max: f64,
    /// Rotor fitness factors γ_i, if given.
    pub fitness: Option<Vec<f64>>,
    /// Battery voltage at which `thrust` and `torque` hold, V, if given.
    pub v_ref: Option<f64>,
}

/// One `[[rotor]]` table.
#[derive(Clone, Debug, PartialEq)]
pub struct RotorSpec {
    /// (x, y), m, body frame, relative to the centre of mass.
    pub position: [f64; 2],
    /// Sign of this rotor's drag torque about body z in eq. (1): +1 or −1.
    pub direction: f64,
}

/// Geometry: the paper's quad X from its arm length, or one table per rotor.
#[derive(Clone, Debug, PartialEq)]
pub enum Geometry {
    /// Arm length l, m: rotors at (±l/√2, ±l/√2) numbered and signed as in eq. (1).
    ArmLength(f64),
    /// Per-rotor positions and directions, in the paper's numbering.
    Rotors(Vec<RotorSpec>),
}

/// A vehicle model file: the nominal model plus optional `[effects.*]` tables.
#[derive(Clone, Debug, PartialEq)]
pub struct VehicleModel {
    /// Mass, kg.
    pub mass: f64,
    /// Diagonal inertia [Jxx, Jyy, Jzz], kg m².
    pub inertia: [f64; 3],
    /// The `[motor]` table.
    pub motor: MotorSpec,
    /// Geometry.
    pub geometry: Geometry,
    /// The `[effects.<id>]` tables, in file order.
    pub effects: Vec<Effect>,
}

impl VehicleModel {
    /// N, the number of rotors (4 with `arm_length`).
    pub fn rotor_count(&self) -> usize {
        match &self.geometry {
            Geometry::ArmLength(_) => ROTORS,
            Geometry::Rotors(r) => r.len(),
        }
    }

    /// The rotors' distances from the centre of mass, m (one, `arm_length`, for a quadrotor given
    /// by it).
    pub fn rotor_distances(&self) -> Vec<f64> {
        match &self.geometry {
            Geometry::ArmLength(l) => vec![*l],
            Geometry::Rotors(r) => r.iter().map(|r| r.position[0].hypot(r.position[1])).collect(),
        }
    }

    /// The largest distance of a rotor from the centre of mass, m (the arm length of a symmetric
    /// frame).
    pub fn arm_length(&self) -> f64 {
        self.rotor_distances().into_iter().fold(0.0, f64::max)
    }

    /// The model without its effect tables.
    pub fn nominal(&self) -> VehicleModel {
        VehicleModel { effects: Vec::new(), ..self.clone() }
    }

    /// The model with every parameter-replacing effect (thrust and torque maps, time constants,
    /// fitness, mass, inertia) applied; force, torque, rotor-scale, delay and sensor effects stay
    /// in `effects`.
    pub fn effective(&self) -> VehicleModel {
        let mut m = self.clone();
        for e in &self.effects {
            m.apply(e);
        }
        m
    }

    /// Replaces the value `e` overrides (the effects the registry says act on the model); the
    /// others act through their hooks and leave the model's values alone.
    fn apply(&mut self, e: &Effect) {
        match e {
            Effect::ThrustCurve { thrust } => self.motor.thrust = *thrust,
            Effect::DragTorqueCurve { torque } => self.motor.drag = DragSpec::Torque(*torque),
            Effect::MotorAsymmetry { alpha_up, alpha_down } => {
                self.motor.alpha_up = *alpha_up;
                self.motor.alpha_down = *alpha_down;
            }
            Effect::RotorFitness { fitness } => self.motor.fitness = Some(fitness.clone()),
            Effect::Mass { mass } => self.mass = *mass,
            Effect::Inertia { inertia } => self.inertia = *inertia,
            Effect::RotorDrag { .. }
            | Effect::BodyDrag { .. }
            | Effect::MotorDelay { .. }
            | Effect::RotorFault { .. }
            | Effect::BatterySag { .. }
            | Effect::GroundEffect { .. }
            | Effect::ComOffset { .. }
            | Effect::ExternalForce { .. }
            | Effect::GyroBias { .. }
            | Effect::AccBias { .. }
            | Effect::RotorInertia { .. }
            | Effect::RotorMoment { .. }
            | Effect::Discovered { .. } => {}
        }
    }

    /// The effect of this kind, if the model carries it.
    pub fn effect(&self, kind: EffectKind) -> Option<&Effect> {
        self.effects.iter().find(|e| e.kind() == kind)
    }

    /// The core's rotor model (eqs. 3–5) of the `[motor]` table. A thrust fit that dips below its
    /// vertex near idle is used on its increasing part ([`RotorModel::on_increasing_part`]).
    pub fn rotor_model(&self) -> Result<RotorModel<f64>, rotormix::Error> {
        let m = &self.motor;
        let drag = match m.drag {
            DragSpec::Torque(t) => DragTorqueMap::Polynomial(Quadratic::from_array(t)),
            DragSpec::Kappa(k) => DragTorqueMap::ConstantKappa(k),
        };
        RotorModel::on_increasing_part(Quadratic::from_array(m.thrust), drag, m.u_min, m.u_max)
    }

    /// The core's airframe (eqs. 1–2); the core's mixers take quadrotors only, so any N ≠ 4 is
    /// [`rotormix::Error::InvalidGeometry`] here (see [`VehicleModel::multirotor_geometry`]).
    pub fn airframe(&self) -> Result<Airframe<f64>, rotormix::Error> {
        match &self.geometry {
            Geometry::ArmLength(l) => Airframe::quad_x(*l),
            Geometry::Rotors(r) if r.len() == ROTORS => {
                Airframe::from_rotors(core::array::from_fn(|i| r[i].position), core::array::from_fn(|i| r[i].direction))
            }
            Geometry::Rotors(_) => Err(rotormix::Error::InvalidGeometry),
        }
    }

    /// The geometry of eqs. (1)–(2) for any N with a constant κ ([`MultirotorGeometry`]).
    pub fn multirotor_geometry(&self) -> Result<MultirotorGeometry, rotormix::Error> {
        let (positions, directions) = match &self.geometry {
            Geometry::ArmLength(_) => {
                let a = self.airframe()?;
                (a.positions().to_vec(), a.directions().to_vec())
            }
            Geometry::Rotors(r) => (r.iter().map(|r| r.position).collect(), r.iter().map(|r| r.direction).collect()),
        };
        MultirotorGeometry::new(positions, directions)
    }

    /// Fitness factors γ_i (1 where the model gives none).
    pub fn fitness(&self) -> Vec<f64> {
        self.motor.fitness.clone().unwrap_or_else(|| vec![1.0; self.rotor_count()])
    }

    /// The vehicle of the model's own values (apply [`VehicleModel::effective`] first for the
    /// effect-corrected ones) for any number of rotors, validated once by the core's rules
    /// ([`crate::physics::vehicle::Vehicle::new`]): the geometry as the core's [`Airframe`] for
    /// four rotors, as a [`MultirotorGeometry`] otherwise.
    pub fn validated(&self) -> Result<crate::physics::vehicle::Vehicle, rotormix::Error> {
        let layout = match &self.geometry {
            Geometry::Rotors(r) if r.len() != ROTORS => self.multirotor_geometry().map(|_| Layout::Rotors {
                positions: r.iter().map(|r| r.position).collect(),
                directions: r.iter().map(|r| r.direction).collect(),
            }),
            _ => self.airframe().map(|a| Layout::Quad(Box::new(a))),
        };
        crate::physics::vehicle::Vehicle::new(VehicleParts {
            mass: self.mass,
            inertia: self.inertia,
            rotors: self.rotor_count(),
            fitness: self.fitness(),
            layout,
            rotor: self.rotor_model(),
            alpha: [self.motor.alpha_up, self.motor.alpha_down],
        })
    }

    /// The whole quadrotor as the core's validated types (nominal values; apply
    /// [`VehicleModel::effective`] first for the effect-corrected ones): [`VehicleModel::validated`],
    /// N = 4 only.
    pub fn vehicle(&self) -> Result<Vehicle<f64>, rotormix::Error> {
        self.validated()?.core()
    }

    /// The physical check of a model with any number of rotors ([`VehicleModel::validated`]).
    pub fn validate(&self) -> Result<(), rotormix::Error> {
        self.validated().map(drop)
    }

    /// The plant of the model: its parameter-replacing effects applied
    /// ([`VehicleModel::effective`]), the result validated ([`VehicleModel::validated`]), the other
    /// effects acting through their hooks.
    pub fn plant(&self) -> Result<Plant, rotormix::Error> {
        let m = self.effective();
        let v_ref = m.reference_voltage();
        Ok(Plant::new(m.validated()?, m.effects).with_reference_voltage(v_ref))
    }

    /// The battery voltage at which the thrust map holds, V: `battery_sag`'s `v_ref` when the model
    /// carries it, else `[motor]` `v_ref`, else unknown.
    pub fn reference_voltage(&self) -> Option<f64> {
        let sag = self.effects.iter().find_map(|e| match e {
            Effect::BatterySag { v_ref, .. } => Some(*v_ref),
            _ => None,
        });
        sag.or(self.motor.v_ref)
    }

    /// The paper's reference vehicle ([`rotormix::reference`]) as a model file.
    pub fn paper_reference() -> VehicleModel {
        VehicleModel {
            mass: 0.503,
            inertia: [2.5e-3, 2.5e-3, 4.0e-3],
            motor: MotorSpec {
                thrust: [0.5, 1.1, 1.2],
                drag: DragSpec::Torque([0.00903, 0.01929, 0.01956]),
                alpha_up: 0.011,
                alpha_down: 0.027,
                u_min: -1.0,
                u_max: 1.0,
                fitness: None,
                v_ref: None,
            },
            geometry: Geometry::ArmLength(0.17),
            effects: Vec::new(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paper_reference_matches_the_core_reference_vehicle() {
        let v = VehicleModel::paper_reference().vehicle().unwrap();
        let r = rotormix::reference::paper_quadrotor::<f64>().unwrap();
        assert_eq!(v, r);
    }

    #[test]
    fn effective_model_applies_parameter_effects_only() {
        let mut m = VehicleModel::paper_reference();
        m.effects = vec![Effect::Mass { mass: 0.6 }, Effect::BodyDrag { cd: 0.01 }];
        let e = m.effective();
        assert_eq!(e.mass, 0.6);
        assert_eq!(e.effects.len(), 2);
        assert_eq!(m.nominal().effects.len(), 0);
        assert!(m.effect(EffectKind::BodyDrag).is_some());
    }

    #[test]
    fn exactly_the_effects_that_act_on_the_model_change_it() {
        let nominal = VehicleModel::paper_reference();
        for e in crate::physics::effects::samples() {
            let changed = VehicleModel { effects: vec![e.clone()], ..nominal.clone() }.effective().nominal() != nominal;
            assert_eq!(changed, e.kind().spec().acts.contains(&crate::physics::registry::Acts::Model), "{}", e.id());
        }
    }
}
