//! The catalogue of physical effects that simulations leave out (`../shared/spec/formats.md`
//! section 4, `../shared/physics/effects.md`): one definition of each, with its spec id, its
//! parameters and what it does to forces, torques, rotor thrusts, motor dynamics and sensors.
//!
//! The simulator applies these definitions and the diagnosis fits them, so a corrected model means
//! exactly the same thing to both. Frames: body x forward, y left, z up; world z up. SI units.
//!
//! What is fixed per effect (id, parameter names, units, shapes, bounds, scoreboard tolerances, the
//! hook it acts through) is in the registry, [`super::registry`]; this module holds the effects
//! with their values and the hooks. How each effect acts (its registry [`super::registry::Acts`]
//! and the hook that implements it):
//!
//! | id | acts | hook |
//! |---|---|---|
//! | `rotor_drag` | force | [`Effect::force_world`]: −m R diag(dx, dy, dz) Rᵀ v |
//! | `body_drag` | force | [`Effect::force_world`]: −cd \|v\| v |
//! | `external_force` | force | [`Effect::force_world`]: F within its windows |
//! | `com_offset` | torque | [`Effect::torque_body`]: −r_c × (Σ f_i) e_z |
//! | `rotor_inertia` | torque | [`Effect::torque_body`]: −J_r Σ σ_i Ω_i (ω × e_z) − J_r Σ σ_i Ω̇_i e_z, spin direction σ_i = −s_i |
//! | `rotor_moment` | torque | [`Effect::torque_body`]: −diag(kx, ky, 0)(e_z × v_b), v_b = Rᵀ v |
//! | `discovered` | force, torque | [`Effect::force_world`]: R m (a_x, a_y, a_z) and [`Effect::torque_body`]: J (ω̇_x, ω̇_y, ω̇_z), each the sum of its channel's terms coefficient × feature ([`super::features`]) |
//! | `battery_sag` | rotor scale | [`Effect::rotor_scale`]: thrust and torque × (vbat / v_ref)^n |
//! | `ground_effect` | rotor scale | [`Effect::rotor_scale`]: thrust × 1 / (1 − (R / 4z)²) |
//! | `rotor_fault` | rotor scale | [`Effect::rotor_scale`]: thrust and torque of one rotor × γ from `onset` |
//! | `thrust_curve`, `drag_torque_curve`, `motor_asymmetry`, `rotor_fitness`, `mass`, `inertia` | model | `model::VehicleModel::effective` replaces the model's value (the model applies them: `physics` does not depend on `model`) |
//! | `motor_delay` | motor delay | [`Effect::motor_delay`]: commands act `delay` s late |
//! | `gyro_bias`, `acc_bias` | sensor | [`Effect::gyro_offset`], [`Effect::acc_offset`] |

use super::features::{FeatureInputs, Term};
use super::plant::PlantState;
use nalgebra::Vector3;
use std::collections::BTreeMap;

use super::registry::Reader;
pub use super::registry::{EffectError, EffectKind, ParamValue, Window};

/// Heights below this multiple of the rotor radius use the ground-effect factor at this height
/// (the Cheeseman–Bennett formula diverges at z = R/4). At z = R/2 the factor is 4/3.
pub const GROUND_EFFECT_MIN_HEIGHT_RADII: f64 = 0.5;

/// One effect of the catalogue with its parameters (names and units as in the spec).
#[derive(Clone, Debug, PartialEq)]
pub enum Effect {
    /// Rotor drag, a = −R diag(dx, dy, dz) Rᵀ v; dx, dy, dz in 1/s.
    RotorDrag {
        /// 1/s
        dx: f64,
        /// 1/s
        dy: f64,
        /// 1/s
        dz: f64,
    },
    /// Quadratic body drag F = −cd |v| v; cd in kg/m.
    BodyDrag {
        /// kg/m
        cd: f64,
    },
    /// The drag torque map τ(u) = [k2, k1, k0] (N m) differs from the model's.
    DragTorqueCurve {
        /// [k2, k1, k0], N m
        torque: [f64; 3],
    },
    /// The thrust map f(u) = [k2, k1, k0] (N) differs from the model's.
    ThrustCurve {
        /// [k2, k1, k0], N
        thrust: [f64; 3],
    },
    /// Spin-up and spin-down time constants (s) of eq. (7) differ from the model's.
    MotorAsymmetry {
        /// s
        alpha_up: f64,
        /// s
        alpha_down: f64,
    },
    /// Pure transport delay between command and rotor, s.
    MotorDelay {
        /// s
        delay: f64,
    },
    /// True rotor fitness factors γ_i.
    RotorFitness {
        /// γ_1 … γ_N
        fitness: Vec<f64>,
    },
    /// Rotor `rotor` (1-based) loses thrust to `gamma` × f from `onset` (s) on.
    RotorFault {
        /// 1-based rotor number
        rotor: usize,
        /// s
        onset: f64,
        /// remaining thrust fraction
        gamma: f64,
    },
    /// Thrust at a fixed command scales as (vbat / v_ref)^exponent.
    BatterySag {
        /// V
        v_ref: f64,
        /// dimensionless, ≈ 1.7
        exponent: f64,
    },
    /// Cheeseman–Bennett ground effect with rotor radius R (m).
    GroundEffect {
        /// m
        rotor_radius: f64,
    },
    /// Centre of mass displaced by (x, y) m from where the rotor positions assume it.
    ComOffset {
        /// m, body x
        x: f64,
        /// m, body y
        y: f64,
    },
    /// A force fixed in the world frame (N), within `windows` or throughout when `None`.
    ExternalForce {
        /// [Fx, Fy, Fz], N, world
        force: [f64; 3],
        /// intervals where it acts; `None` = always
        windows: Option<Vec<Window>>,
    },
    /// The true mass, kg.
    Mass {
        /// kg
        mass: f64,
    },
    /// The true diagonal inertia, kg m².
    Inertia {
        /// [Jxx, Jyy, Jzz], kg m²
        inertia: [f64; 3],
    },
    /// Constant gyro offset, rad/s (body).
    GyroBias {
        /// rad/s
        bias: [f64; 3],
    },
    /// Constant accelerometer offset, m/s² (body).
    AccBias {
        /// m/s²
        bias: [f64; 3],
    },
    /// Rotor inertia J_r (kg m²): reaction and gyroscopic torques of the rotors.
    RotorInertia {
        /// kg m²
        j_rotor: f64,
    },
    /// Roll/pitch moment proportional to the body-frame velocity v_b, from the rotors' in-plane
    /// drag acting at the rotor plane above the centre of mass and from blade flapping:
    /// τ = −diag(kx, ky, 0)(e_z × v_b), i.e. τx = kx v_by, τy = −ky v_bx (N m).
    RotorMoment {
        /// N m s/m
        kx: f64,
        /// N m s/m
        ky: f64,
    },
    /// Terms outside the catalogue (spec section 5): each adds coefficient × feature to its
    /// residual channel, flown as the body force m·coefficient·feature (`acc_*`) or the body torque
    /// J·(coefficient·feature) (`dw_*`).
    Discovered {
        /// The terms.
        terms: Vec<Term>,
    },
}

/// What an effect's force, torque and rotor-scale hooks may depend on: the plant's state and the
/// vehicle's mass, rotor thrusts and directions.
#[derive(Clone, Copy, Debug)]
pub struct EffectState<'a> {
    /// Time, attitude, velocity, rates, height, battery voltage, rotor speeds and accelerations.
    pub state: &'a PlantState<'a>,
    /// Vehicle mass, kg (the true one in a simulation, the model's in a prediction).
    pub mass: f64,
    /// Rotor thrusts f_i, N (the lag states for [`Effect::rotor_scale`], after the rotor scales
    /// for the force and torque hooks).
    pub thrusts: &'a [f64],
    /// Drag-torque directions s_i of eq. (1).
    pub directions: &'a [f64],
    /// Diagonal inertia, kg m² (for discovered torque terms).
    pub inertia: Vector3<f64>,
    /// The model's reference battery voltage, V (for the `dvbat` feature).
    pub v_ref: Option<f64>,
}

impl EffectState<'_> {
    /// The feature vocabulary's inputs at this state (spec section 5): body velocity, rates,
    /// c = Σ f_i / m and its rate, height and vbat − v_ref.
    pub fn features(&self) -> FeatureInputs {
        let s = self.state;
        let c: f64 = self.thrusts.iter().sum::<f64>() / self.mass;
        let c_dot: f64 = s.thrust_rates.iter().sum::<f64>() / self.mass;
        let dvbat = match (s.vbat, self.v_ref) {
            (Some(v), Some(r)) => v - r,
            _ => 0.0,
        };
        FeatureInputs {
            v_body: s.attitude.inverse_transform_vector(&s.velocity),
            rate: s.rate,
            c,
            c_dot,
            height: s.height,
            dvbat,
        }
    }
}

/// Per-rotor multipliers an effect applies at a fixed command.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RotorScale {
    /// Thrust multiplier.
    pub thrust: f64,
    /// Drag-torque multiplier.
    pub torque: f64,
}

impl RotorScale {
    /// No change.
    pub const ONE: RotorScale = RotorScale { thrust: 1.0, torque: 1.0 };
}

fn in_windows(t: f64, windows: &Option<Vec<Window>>) -> bool {
    windows.as_ref().is_none_or(|ws| ws.iter().any(|w| t >= w[0] && t <= w[1]))
}

/// The Cheeseman–Bennett factor 1 / (1 − (R / 4z)²), with z floored at
/// [`GROUND_EFFECT_MIN_HEIGHT_RADII`] R.
pub fn ground_effect_factor(rotor_radius: f64, height: f64) -> f64 {
    let z = height.max(GROUND_EFFECT_MIN_HEIGHT_RADII * rotor_radius);
    let r = rotor_radius / (4.0 * z);
    1.0 / (1.0 - r * r)
}

impl Effect {
    /// The effect's kind (its entry in the registry).
    pub fn kind(&self) -> EffectKind {
        match self {
            Effect::RotorDrag { .. } => EffectKind::RotorDrag,
            Effect::BodyDrag { .. } => EffectKind::BodyDrag,
            Effect::DragTorqueCurve { .. } => EffectKind::DragTorqueCurve,
            Effect::ThrustCurve { .. } => EffectKind::ThrustCurve,
            Effect::MotorAsymmetry { .. } => EffectKind::MotorAsymmetry,
            Effect::MotorDelay { .. } => EffectKind::MotorDelay,
            Effect::RotorFitness { .. } => EffectKind::RotorFitness,
            Effect::RotorFault { .. } => EffectKind::RotorFault,
            Effect::BatterySag { .. } => EffectKind::BatterySag,
            Effect::GroundEffect { .. } => EffectKind::GroundEffect,
            Effect::ComOffset { .. } => EffectKind::ComOffset,
            Effect::ExternalForce { .. } => EffectKind::ExternalForce,
            Effect::Mass { .. } => EffectKind::Mass,
            Effect::Inertia { .. } => EffectKind::Inertia,
            Effect::GyroBias { .. } => EffectKind::GyroBias,
            Effect::AccBias { .. } => EffectKind::AccBias,
            Effect::RotorInertia { .. } => EffectKind::RotorInertia,
            Effect::RotorMoment { .. } => EffectKind::RotorMoment,
            Effect::Discovered { .. } => EffectKind::Discovered,
        }
    }

    /// The spec id.
    pub fn id(&self) -> &'static str {
        self.kind().id()
    }

    /// The parameters with their spec names (a model's `[effects.<id>]` table, a report's
    /// `parameters`). Windows of `external_force` appear as `windows`.
    pub fn parameters(&self) -> BTreeMap<&'static str, ParamValue> {
        use ParamValue::{Array, Number};
        let mut p = BTreeMap::new();
        let arr = |a: &[f64]| Array(a.to_vec());
        match self {
            Effect::RotorDrag { dx, dy, dz } => {
                p.insert("dx", Number(*dx));
                p.insert("dy", Number(*dy));
                p.insert("dz", Number(*dz));
            }
            Effect::BodyDrag { cd } => {
                p.insert("cd", Number(*cd));
            }
            Effect::DragTorqueCurve { torque } => {
                p.insert("torque", arr(torque));
            }
            Effect::ThrustCurve { thrust } => {
                p.insert("thrust", arr(thrust));
            }
            Effect::MotorAsymmetry { alpha_up, alpha_down } => {
                p.insert("alpha_up", Number(*alpha_up));
                p.insert("alpha_down", Number(*alpha_down));
            }
            Effect::MotorDelay { delay } => {
                p.insert("delay", Number(*delay));
            }
            Effect::RotorFitness { fitness } => {
                p.insert("fitness", arr(fitness));
            }
            Effect::RotorFault { rotor, onset, gamma } => {
                p.insert("rotor", Number(*rotor as f64));
                p.insert("onset", Number(*onset));
                p.insert("gamma", Number(*gamma));
            }
            Effect::BatterySag { v_ref, exponent } => {
                p.insert("v_ref", Number(*v_ref));
                p.insert("exponent", Number(*exponent));
            }
            Effect::GroundEffect { rotor_radius } => {
                p.insert("rotor_radius", Number(*rotor_radius));
            }
            Effect::ComOffset { x, y } => {
                p.insert("x", Number(*x));
                p.insert("y", Number(*y));
            }
            Effect::ExternalForce { force, windows } => {
                p.insert("force", arr(force));
                if let Some(w) = windows {
                    p.insert("windows", ParamValue::Windows(w.clone()));
                }
            }
            Effect::Mass { mass } => {
                p.insert("mass", Number(*mass));
            }
            Effect::Inertia { inertia } => {
                p.insert("inertia", arr(inertia));
            }
            Effect::GyroBias { bias } | Effect::AccBias { bias } => {
                p.insert("bias", arr(bias));
            }
            Effect::RotorInertia { j_rotor } => {
                p.insert("j_rotor", Number(*j_rotor));
            }
            Effect::RotorMoment { kx, ky } => {
                p.insert("kx", Number(*kx));
                p.insert("ky", Number(*ky));
            }
            Effect::Discovered { terms } => {
                p.insert("terms", ParamValue::Terms(terms.clone()));
            }
        }
        p
    }

    /// Reads an effect from its id and parameter table, checking names, shapes and physical
    /// bounds as the registry gives them ([`EffectKind::spec`]; `rotors` is the model's rotor
    /// count, for `rotor_fitness` and `rotor_fault`). Unknown parameters are refused so that a
    /// typo is not silently ignored.
    pub fn from_parameters(
        id: &str,
        params: &BTreeMap<String, ParamValue>,
        rotors: usize,
    ) -> Result<Effect, EffectError> {
        let kind = EffectKind::from_id(id).ok_or_else(|| EffectError::UnknownEffect(id.to_string()))?;
        let r = Reader::new(kind, params, rotors);
        let e = match kind {
            EffectKind::RotorDrag => {
                Effect::RotorDrag { dx: r.number("dx")?, dy: r.number("dy")?, dz: r.number("dz")? }
            }
            EffectKind::BodyDrag => Effect::BodyDrag { cd: r.number("cd")? },
            EffectKind::DragTorqueCurve => Effect::DragTorqueCurve { torque: r.three("torque")? },
            EffectKind::ThrustCurve => Effect::ThrustCurve { thrust: r.three("thrust")? },
            EffectKind::MotorAsymmetry => {
                Effect::MotorAsymmetry { alpha_up: r.number("alpha_up")?, alpha_down: r.number("alpha_down")? }
            }
            EffectKind::MotorDelay => Effect::MotorDelay { delay: r.number("delay")? },
            EffectKind::RotorFitness => Effect::RotorFitness { fitness: r.per_rotor("fitness")? },
            EffectKind::RotorFault => {
                Effect::RotorFault { rotor: r.rotor("rotor")?, gamma: r.number("gamma")?, onset: r.number("onset")? }
            }
            EffectKind::BatterySag => Effect::BatterySag { v_ref: r.number("v_ref")?, exponent: r.number("exponent")? },
            EffectKind::GroundEffect => Effect::GroundEffect { rotor_radius: r.number("rotor_radius")? },
            EffectKind::ComOffset => Effect::ComOffset { x: r.number("x")?, y: r.number("y")? },
            EffectKind::ExternalForce => {
                Effect::ExternalForce { force: r.three("force")?, windows: r.windows("windows")? }
            }
            EffectKind::Mass => Effect::Mass { mass: r.number("mass")? },
            EffectKind::Inertia => Effect::Inertia { inertia: r.three("inertia")? },
            EffectKind::GyroBias => Effect::GyroBias { bias: r.three("bias")? },
            EffectKind::AccBias => Effect::AccBias { bias: r.three("bias")? },
            EffectKind::RotorInertia => Effect::RotorInertia { j_rotor: r.number("j_rotor")? },
            EffectKind::RotorMoment => Effect::RotorMoment { kx: r.number("kx")?, ky: r.number("ky")? },
            EffectKind::Discovered => Effect::Discovered { terms: r.terms("terms")? },
        };
        r.refuse_unknown()?;
        Ok(e)
    }

    /// Force on the vehicle in the world frame, N (rotor drag, body drag, external force).
    pub fn force_world(&self, s: &EffectState<'_>) -> Vector3<f64> {
        match self {
            Effect::RotorDrag { dx, dy, dz } => {
                let (q, v) = (s.state.attitude, s.state.velocity);
                let v_body = q.inverse_transform_vector(&v);
                let a_body = -Vector3::new(dx * v_body.x, dy * v_body.y, dz * v_body.z);
                q.transform_vector(&a_body) * s.mass
            }
            Effect::BodyDrag { cd } => -s.state.velocity * (cd * s.state.velocity.norm()),
            Effect::ExternalForce { force, windows } if in_windows(s.state.t, windows) => Vector3::from(*force),
            Effect::Discovered { terms } => {
                let x = s.features();
                let a_body: Vector3<f64> = terms.iter().map(|t| t.contribution(&x).0).sum();
                s.state.attitude.transform_vector(&a_body) * s.mass
            }
            _ => Vector3::zeros(),
        }
    }

    /// Torque about the centre of mass in the body frame, N m (com offset, rotor inertia, rotor
    /// moment).
    pub fn torque_body(&self, s: &EffectState<'_>) -> Vector3<f64> {
        match self {
            Effect::ComOffset { x, y } => {
                let thrust: f64 = s.thrusts.iter().sum();
                // Rotor arms shrink by r_c: Σ (p_i − r_c) × f_i e_z − Σ p_i × f_i e_z = −r_c × F e_z.
                Vector3::new(-y * thrust, x * thrust, 0.0)
            }
            Effect::RotorInertia { j_rotor } if !s.state.rotor_speeds.is_empty() => {
                // The spec's τ = −J_r Σ s_i Ω_i (ω × e_z) − J_r Σ s_i Ω̇_i e_z takes s_i as the spin
                // direction (rotor angular momentum J_r s_i Ω_i e_z, from Euler's equation with the
                // rotors' momentum). A rotor's drag torque on the body opposes its spin, so the spin
                // direction is minus the eq. (1) direction: the reaction to spinning up adds to the
                // drag torque, as effects.md says (RAA z leads the drag torque).
                let spin = |v: &[f64]| -v.iter().zip(s.directions).map(|(a, d)| a * d).sum::<f64>();
                let (speeds, accelerations) = (s.state.rotor_speeds, s.state.rotor_accelerations);
                let momentum = spin(speeds);
                let momentum_rate = if accelerations.is_empty() { 0.0 } else { spin(accelerations) };
                let gyro = s.state.rate.cross(&Vector3::z()) * (-j_rotor * momentum);
                gyro - Vector3::z() * (j_rotor * momentum_rate)
            }
            Effect::RotorMoment { kx, ky } => {
                let v_body = s.state.attitude.inverse_transform_vector(&s.state.velocity);
                Vector3::new(kx * v_body.y, -ky * v_body.x, 0.0)
            }
            Effect::Discovered { terms } => {
                let x = s.features();
                let dw: Vector3<f64> = terms.iter().map(|t| t.contribution(&x).1).sum();
                dw.component_mul(&s.inertia)
            }
            _ => Vector3::zeros(),
        }
    }

    /// Whether [`Effect::rotor_scale`] can be anything but [`RotorScale::ONE`]: the effects whose
    /// registry entry acts through the rotor scale (test
    /// `every_effect_acts_through_the_hook_the_registry_names`).
    pub fn scales_rotors(&self) -> bool {
        self.kind().spec().acts.contains(&super::registry::Acts::RotorScale)
    }

    /// Multipliers on rotor `i`'s (0-based) thrust and drag torque at a fixed command.
    pub fn rotor_scale(&self, s: &EffectState<'_>, i: usize) -> RotorScale {
        match self {
            Effect::BatterySag { v_ref, exponent } => match s.state.vbat {
                Some(v) if v > 0.0 => {
                    let k = (v / v_ref).powf(*exponent);
                    RotorScale { thrust: k, torque: k }
                }
                _ => RotorScale::ONE,
            },
            Effect::GroundEffect { rotor_radius } => {
                RotorScale { thrust: ground_effect_factor(*rotor_radius, s.state.height), torque: 1.0 }
            }
            Effect::RotorFault { rotor, onset, gamma } if i + 1 == *rotor && s.state.t >= *onset => {
                RotorScale { thrust: *gamma, torque: *gamma }
            }
            _ => RotorScale::ONE,
        }
    }

    /// The motor transport delay, s (`motor_delay`), else 0.
    pub fn motor_delay(&self) -> f64 {
        match self {
            Effect::MotorDelay { delay } => *delay,
            _ => 0.0,
        }
    }

    /// Offset added to the true body rates by the gyro, rad/s.
    pub fn gyro_offset(&self) -> Vector3<f64> {
        match self {
            Effect::GyroBias { bias } => Vector3::from(*bias),
            _ => Vector3::zeros(),
        }
    }

    /// Offset added to the true specific force by the accelerometer, m/s².
    pub fn acc_offset(&self) -> Vector3<f64> {
        match self {
            Effect::AccBias { bias } => Vector3::from(*bias),
            _ => Vector3::zeros(),
        }
    }
}

#[cfg(test)]
use super::features::{Channel, Feature};

/// One effect of every kind, in the spec's order, each with values that make its hook act in
/// the tests' states (t = 5 s, 1 m high, 14 V, moving, rotors spinning).
#[cfg(test)]
pub(crate) fn samples() -> [Effect; 19] {
    [
        Effect::RotorDrag { dx: 0.4, dy: 0.35, dz: 0.0 },
        Effect::BodyDrag { cd: 0.007 },
        Effect::DragTorqueCurve { torque: [0.01, 0.02, 0.02] },
        Effect::ThrustCurve { thrust: [0.5, 1.1, 1.3] },
        Effect::MotorAsymmetry { alpha_up: 0.012, alpha_down: 0.03 },
        Effect::MotorDelay { delay: 0.01 },
        Effect::RotorFitness { fitness: vec![1.0, 0.9, 1.0, 1.0] },
        Effect::RotorFault { rotor: 2, onset: 3.0, gamma: 0.8 },
        Effect::BatterySag { v_ref: 16.8, exponent: 1.7 },
        Effect::GroundEffect { rotor_radius: 0.1 },
        Effect::ComOffset { x: 0.005, y: -0.003 },
        Effect::ExternalForce { force: [0.5, 0.0, 0.0], windows: Some(vec![[4.0, 6.0]]) },
        Effect::Mass { mass: 0.55 },
        Effect::Inertia { inertia: [3e-3, 3e-3, 5e-3] },
        Effect::GyroBias { bias: [0.01, 0.0, -0.01] },
        Effect::AccBias { bias: [0.1, 0.0, 0.0] },
        Effect::RotorInertia { j_rotor: 2e-5 },
        Effect::RotorMoment { kx: 2e-4, ky: 3e-4 },
        Effect::Discovered {
            terms: vec![
                Term { channel: Channel::DwY, feature: Feature::VX, coefficient: -12.3 },
                Term { channel: Channel::AccZ, feature: Feature::C, coefficient: -0.05 },
            ],
        },
    ]
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::physics::registry::Acts;
    use approx::assert_relative_eq;

    fn plant_state<'a>(speeds: &'a [f64]) -> PlantState<'a> {
        PlantState {
            t: 5.0,
            attitude: nalgebra::UnitQuaternion::from_euler_angles(0.0, 0.0, core::f64::consts::FRAC_PI_2),
            velocity: Vector3::new(2.0, 0.0, 0.0),
            rate: Vector3::new(0.0, 0.0, 0.0),
            height: 1.0,
            vbat: Some(14.0),
            rotor_speeds: speeds,
            rotor_accelerations: &[],
            thrust_rates: &[],
        }
    }

    fn state<'a>(p: &'a PlantState<'a>, thrusts: &'a [f64], dirs: &'a [f64]) -> EffectState<'a> {
        EffectState {
            state: p,
            mass: 1.0,
            thrusts,
            directions: dirs,
            inertia: Vector3::new(2e-3, 3e-3, 4e-3),
            v_ref: Some(16.8),
        }
    }

    #[test]
    fn every_effect_round_trips_through_its_parameters() {
        let all = samples();
        assert_eq!(all.each_ref().map(Effect::kind), EffectKind::ALL);
        for e in &all {
            let params: BTreeMap<String, ParamValue> =
                e.parameters().into_iter().map(|(k, v)| (k.to_string(), v)).collect();
            let names: Vec<&str> = e.kind().params().iter().map(|p| p.name).collect();
            assert!(params.keys().all(|k| names.contains(&k.as_str())) && params.len() == names.len(), "{names:?}");
            assert_eq!(&Effect::from_parameters(e.id(), &params, 4).unwrap(), e);
        }
    }

    #[test]
    fn bad_tables_say_what_is_wrong() {
        let mut p = BTreeMap::new();
        assert_eq!(Effect::from_parameters("wind", &p, 4), Err(EffectError::UnknownEffect("wind".into())));
        assert_eq!(
            Effect::from_parameters("body_drag", &p, 4),
            Err(EffectError::Missing { effect: EffectKind::BodyDrag, parameter: "cd" })
        );
        p.insert("cd".to_string(), ParamValue::Number(-1.0));
        let e = Effect::from_parameters("body_drag", &p, 4).unwrap_err().to_string();
        assert_eq!(e, "effects.body_drag.cd: must be >= 0, got -1");
        p.insert("cd".to_string(), ParamValue::Number(0.01));
        p.insert("cdd".to_string(), ParamValue::Number(0.01));
        assert!(Effect::from_parameters("body_drag", &p, 4).unwrap_err().to_string().contains("unknown parameter"));
        let error = |id: &str, table: &[(&str, ParamValue)]| {
            let t = table.iter().map(|(k, v)| (k.to_string(), v.clone())).collect();
            Effect::from_parameters(id, &t, 4).unwrap_err().to_string()
        };
        use ParamValue::{Array, Number};
        let fitness = error("rotor_fitness", &[("fitness", Array(vec![1.0, 1.0]))]);
        assert_eq!(fitness, "effects.rotor_fitness.fitness: needs 4 values in (0, 2]");
        let fault = [("rotor", Number(5.0)), ("onset", Number(1.0)), ("gamma", Number(0.5))];
        assert_eq!(error("rotor_fault", &fault), "effects.rotor_fault.rotor: must be a rotor number 1..4");
        let fault = [("rotor", Number(2.0)), ("onset", Number(1.0)), ("gamma", Number(2.5))];
        assert_eq!(error("rotor_fault", &fault), "effects.rotor_fault.gamma: must lie in [0, 2]");
        let inertia = error("inertia", &[("inertia", Array(vec![1e-3, 0.0, 1e-3]))]);
        assert_eq!(inertia, "effects.inertia.inertia: every entry must be > 0");
        assert_eq!(error("mass", &[("mass", Number(0.0))]), "effects.mass.mass: must be > 0, got 0");
        let short = error("acc_bias", &[("bias", Array(vec![0.1, 0.0]))]);
        assert_eq!(short, "effects.acc_bias.bias: needs 3 values, got 2");
    }

    #[test]
    fn every_effect_acts_through_the_hook_the_registry_names() {
        let dirs = [1.0, -1.0, 1.0, -1.0];
        let thrusts = [2.0; 4];
        let speeds = [1000.0, 900.0, 1000.0, 900.0];
        let mut p = plant_state(&speeds);
        p.rate = Vector3::new(1.0, 0.5, 0.0);
        let s = state(&p, &thrusts, &dirs);
        for e in samples() {
            let hooks = [
                (Acts::Force, e.force_world(&s) != Vector3::zeros()),
                (Acts::Torque, e.torque_body(&s) != Vector3::zeros()),
                (Acts::RotorScale, (0..4).any(|i| e.rotor_scale(&s, i) != RotorScale::ONE)),
                (Acts::MotorDelay, e.motor_delay() != 0.0),
                (Acts::Sensor, e.gyro_offset() != Vector3::zeros() || e.acc_offset() != Vector3::zeros()),
            ];
            let acting: Vec<Acts> = hooks.iter().filter(|(_, on)| *on).map(|(a, _)| *a).collect();
            let declared: Vec<Acts> = e.kind().spec().acts.iter().copied().filter(|&a| a != Acts::Model).collect();
            assert_eq!(acting, declared, "{}", e.id());
        }
    }

    #[test]
    fn forces_and_torques_follow_their_formulas() {
        let dirs = [1.0, -1.0, 1.0, -1.0];
        let thrusts = [2.0; 4];
        let p = plant_state(&[]);
        let s = state(&p, &thrusts, &dirs);
        // Yawed 90°: world x velocity is body -y velocity, so only dy acts, along world -x.
        let f = Effect::RotorDrag { dx: 0.4, dy: 0.3, dz: 0.0 }.force_world(&s);
        assert_relative_eq!(f, Vector3::new(-0.6, 0.0, 0.0), epsilon = 1e-12);
        let f = Effect::BodyDrag { cd: 0.01 }.force_world(&s);
        assert_relative_eq!(f.x, -0.04, epsilon = 1e-12);
        let out = Effect::ExternalForce { force: [1.0, 0.0, 0.0], windows: Some(vec![[0.0, 1.0]]) };
        assert_eq!(out.force_world(&s), Vector3::zeros());
        let t = Effect::ComOffset { x: 0.01, y: 0.0 }.torque_body(&s);
        assert_relative_eq!(t, Vector3::new(0.0, 0.08, 0.0), epsilon = 1e-12);
        assert_relative_eq!(ground_effect_factor(0.1, 0.1), 1.0 / (1.0 - 1.0 / 16.0));
        assert_relative_eq!(ground_effect_factor(0.1, 0.0), 4.0 / 3.0);
        let sag = Effect::BatterySag { v_ref: 16.8, exponent: 1.7 }.rotor_scale(&s, 0);
        assert_relative_eq!(sag.thrust, (14.0_f64 / 16.8).powf(1.7));
        let fault = Effect::RotorFault { rotor: 2, onset: 4.0, gamma: 0.8 };
        assert_eq!(fault.rotor_scale(&s, 1).thrust, 0.8);
        assert_eq!(fault.rotor_scale(&s, 0), RotorScale::ONE);
        let speeds = [1000.0, 900.0, 1000.0, 900.0];
        let mut spinning = plant_state(&speeds);
        spinning.rate = Vector3::new(1.0, 0.0, 0.0);
        let t = Effect::RotorInertia { j_rotor: 1e-5 }.torque_body(&state(&spinning, &thrusts, &dirs));
        // Spin directions −s_i: Σ (−s_i) Ω_i = −200; ω × e_z = (0, −1, 0); τ = −J_r (−200) (0, −1, 0).
        assert_relative_eq!(t, Vector3::new(0.0, -2e-3, 0.0), epsilon = 1e-12);
        // Spinning up the rotors with positive drag-torque direction adds positive yaw torque.
        let accel = [100.0, 0.0, 0.0, 0.0];
        spinning.rotor_accelerations = &accel;
        spinning.rate = Vector3::zeros();
        let t = Effect::RotorInertia { j_rotor: 1e-5 }.torque_body(&state(&spinning, &thrusts, &dirs));
        assert_relative_eq!(t, Vector3::new(0.0, 0.0, 1e-3), epsilon = 1e-12);
        // Yawed 90° with world x velocity 2 m/s: body velocity (0, −2, 0), so τx = kx v_by = −2 kx.
        let t = Effect::RotorMoment { kx: 1e-3, ky: 5e-4 }.torque_body(&s);
        assert_relative_eq!(t, Vector3::new(-2e-3, 0.0, 0.0), epsilon = 1e-12);
        // Discovered terms: dw_x = 3 v_by (−6 rad/s²) is the torque Jxx × (−6); acc_z = 0.1 c
        // (c = 8 N / 1 kg) is the body force m × 0.8 N along body z, world z after a yaw.
        let terms =
            |channel, feature, coefficient| Effect::Discovered { terms: vec![Term { channel, feature, coefficient }] };
        let t = terms(Channel::DwX, Feature::VY, 3.0).torque_body(&s);
        assert_relative_eq!(t, Vector3::new(-6.0 * 2e-3, 0.0, 0.0), epsilon = 1e-12);
        let f = terms(Channel::AccZ, Feature::C, 0.1).force_world(&s);
        assert_relative_eq!(f, Vector3::new(0.0, 0.0, 0.8), epsilon = 1e-12);
        let f = terms(Channel::AccX, Feature::Dvbat, 1.0).force_world(&s);
        // Body x is world y after the 90° yaw; vbat − v_ref = 14 − 16.8.
        assert_relative_eq!(f, Vector3::new(0.0, 14.0 - 16.8, 0.0), epsilon = 1e-12);
    }
}
