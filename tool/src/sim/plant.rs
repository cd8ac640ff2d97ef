//! The vehicle: a 6-DOF rigid body with quaternion attitude (body → world), per-rotor thrust dynamics
//! ([`MotorBank`]), a battery ([`BatteryParams`]), ground contact, and every effect of the catalogue
//! that acts on the vehicle (spec section 4), applied through the hooks of
//! [`crate::physics::effects`]. Integrated with classical RK4 at a fixed step.
//!
//! Frames and units: world z up, gravity (0, 0, −9.81) m/s²; body x forward, y left, z up; SI.
//!
//! Per step, with the motor commands held:
//! * rotor lag states f_i follow eq. (7) toward γ_i f(u_i(t − d)) ([`MotorBank`]);
//! * rotor thrust T_i = f_i Π_e s_e,i and drag torque Q_i = γ_i τ(f⁻¹(f_i/γ_i)) Π_e q_e,i with the
//!   [`Effect::rotor_scale`] multipliers (battery sag, ground effect, rotor fault);
//! * force (world) R (0, 0, Σ T_i) + Σ_e [`Effect::force_world`] + disturbance + m g;
//! * torque (body) Σ (y_i T_i, −x_i T_i, s_i Q_i) + Σ_e [`Effect::torque_body`] + disturbance
//!   − ω × Jω (`com_offset` and `rotor_inertia` through the torque hook);
//! * rotor speeds Ω_i = √(f_i / k_F) and Ω̇_i = ḟ_i / (2 √(k_F f_i)) for `rotor_inertia` and the
//!   `w1..wN` columns ([`PlantOptions::k_f`]).
//!
//! Parameter-replacing effects (thrust and drag-torque curves, motor asymmetry, fitness, mass,
//! inertia) are applied once by [`VehicleModel::effective`]; `motor_delay` becomes the command FIFO
//! of the [`MotorBank`]; `gyro_bias` / `acc_bias` are sensor effects ([`Plant::gyro_offset`],
//! [`Plant::acc_offset`]).
//!
//! Ground contact: the plane z = 0 is solid. When a step ends below it the vehicle is put on it with
//! its velocity and body rates zeroed (a landed state it leaves as soon as the thrust lifts it).
//! Touching down faster than [`PlantOptions::crash_speed`] or more tilted than
//! [`PlantOptions::crash_tilt`] is a [`Crash`] (the first one is kept).

use super::battery::BatteryParams;
use super::motors::MotorBank;
use crate::model::{Geometry, VehicleModel};
use crate::physics::effects::{Effect, EffectState};
use nalgebra::{Quaternion, UnitQuaternion, Vector3};
use rotormix::GRAVITY;

/// Options of the plant that the model file does not carry.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PlantOptions {
    /// Rotor thrust coefficient k_F of f = k_F Ω², N/(rad/s)² (for rotor speeds only). Default
    /// 1.85e-5: the reference hover thrust 1.23 N at Ω ≈ 258 rad/s (≈ 2500 rpm, AR.Drone propeller).
    pub k_f: f64,
    /// The battery.
    pub battery: BatteryParams,
    /// Touch-down speed above which ground contact is a crash, m/s (default 1.5).
    pub crash_speed: f64,
    /// Tilt at touch-down above which ground contact is a crash, rad (default 60°).
    pub crash_tilt: f64,
}

impl Default for PlantOptions {
    fn default() -> Self {
        Self { k_f: 1.85e-5, battery: BatteryParams::default(), crash_speed: 1.5, crash_tilt: 60f64.to_radians() }
    }
}

/// The plant's state.
#[derive(Clone, Debug, PartialEq)]
pub struct PlantState {
    /// Time, s.
    pub t: f64,
    /// Position of the centre of mass, m, world.
    pub position: Vector3<f64>,
    /// Velocity, m/s, world.
    pub velocity: Vector3<f64>,
    /// Attitude, body → world.
    pub attitude: UnitQuaternion<f64>,
    /// Body rates, rad/s, body.
    pub rate: Vector3<f64>,
    /// Rotor lag states f_i, N (see [`MotorBank`]).
    pub thrusts: Vec<f64>,
    /// Charge drawn from the battery, A s.
    pub charge: f64,
}

impl PlantState {
    /// At rest at `position` with yaw `yaw` (rad), rotors at `thrusts` N.
    pub fn at_rest(position: Vector3<f64>, yaw: f64, thrusts: Vec<f64>) -> Self {
        Self {
            t: 0.0,
            position,
            velocity: Vector3::zeros(),
            attitude: UnitQuaternion::from_euler_angles(0.0, 0.0, yaw),
            rate: Vector3::zeros(),
            thrusts,
            charge: 0.0,
        }
    }
}

/// A ground contact beyond the crash thresholds.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Crash {
    /// Time of the contact, s.
    pub t: f64,
    /// Downward speed at contact, m/s.
    pub vertical_speed: f64,
    /// Tilt (angle of body z from world z) at contact, rad.
    pub tilt: f64,
}

/// What the plant produces at its current state (for sensors and recordings).
#[derive(Clone, Debug, PartialEq)]
pub struct PlantOutputs {
    /// True specific force (acceleration minus gravity), m/s², body (what an ideal accelerometer
    /// at the centre of mass reads; +9.81 on z in hover).
    pub specific_force: Vector3<f64>,
    /// True angular acceleration, rad/s², body.
    pub angular_acceleration: Vector3<f64>,
    /// Rotor thrusts after the effects' scales, N.
    pub rotor_thrusts: Vec<f64>,
    /// Rotor speeds Ω_i, rad/s.
    pub rotor_speeds: Vec<f64>,
    /// Battery voltage under load, V.
    pub vbat: f64,
}

/// A force and torque that act on the vehicle besides the catalogue's effects (hits, turbulence).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Disturbance {
    /// Force, N, world.
    pub force_world: Vector3<f64>,
    /// Torque about the centre of mass, N m, body.
    pub torque_body: Vector3<f64>,
}

const NX: usize = 14; // p(3) v(3) q(4) ω(3) charge(1), then f_i

fn axpy(x: &[f64], h: f64, k: &[f64]) -> Vec<f64> {
    x.iter().zip(k).map(|(a, b)| a + h * b).collect()
}

/// The simulated vehicle.
#[derive(Clone, Debug)]
pub struct Plant {
    mass: f64,
    inertia: Vector3<f64>,
    positions: Vec<[f64; 2]>,
    directions: Vec<f64>,
    motors: MotorBank,
    effects: Vec<Effect>,
    options: PlantOptions,
    state: PlantState,
    disturbance: Disturbance,
    landed: bool,
    crash: Option<Crash>,
    vbat_override: Option<f64>,
}

/// Rotor positions (m, body) and drag-torque directions of a model's geometry.
pub fn rotor_layout(model: &VehicleModel) -> (Vec<[f64; 2]>, Vec<f64>) {
    match &model.geometry {
        Geometry::ArmLength(l) => {
            let a = l * core::f64::consts::FRAC_1_SQRT_2;
            (vec![[a, a], [a, -a], [-a, -a], [-a, a]], vec![1.0, -1.0, 1.0, -1.0])
        }
        Geometry::Rotors(r) => (r.iter().map(|r| r.position).collect(), r.iter().map(|r| r.direction).collect()),
    }
}

impl Plant {
    /// A plant flying `model` with all its effects, starting from `state`.
    pub fn new(model: &VehicleModel, options: PlantOptions, state: PlantState) -> Result<Self, rotormix::Error> {
        let m = model.effective();
        if !(m.mass.is_finite() && m.mass > 0.0) {
            return Err(rotormix::Error::InvalidMass);
        }
        rotormix::rate_control::validate_inertia(&Vector3::from(m.inertia))?;
        let delay = m.effects.iter().map(Effect::motor_delay).sum();
        let motors = MotorBank::new(&m, delay)?;
        let (positions, directions) = rotor_layout(&m);
        if state.thrusts.len() != motors.len() {
            return Err(rotormix::Error::InvalidGeometry);
        }
        let v_ref = m.effects.iter().find_map(|e| match e {
            Effect::BatterySag { v_ref, .. } => Some(*v_ref),
            _ => None,
        });
        let mut options = options;
        if let Some(v) = v_ref.or(m.motor.v_ref) {
            options.battery = options.battery.with_cells_for(v);
        }
        Ok(Self {
            mass: m.mass,
            inertia: Vector3::from(m.inertia),
            positions,
            directions,
            motors,
            effects: m.effects,
            options,
            state,
            disturbance: Disturbance::default(),
            landed: false,
            crash: None,
            vbat_override: None,
        })
    }

    /// The true mass, kg.
    pub fn mass(&self) -> f64 {
        self.mass
    }

    /// The current state.
    pub fn state(&self) -> &PlantState {
        &self.state
    }

    /// Replaces the state (e.g. from a recorded row); clears the landed flag.
    pub fn set_state(&mut self, state: PlantState) {
        self.state = state;
        self.landed = false;
    }

    /// The motors (commands in effect, delay).
    pub fn motors(&self) -> &MotorBank {
        &self.motors
    }

    /// The motors, mutable (to set the commands in effect directly).
    pub fn motors_mut(&mut self) -> &mut MotorBank {
        &mut self.motors
    }

    /// The options (the battery's cell count adapted to the model's reference voltage).
    pub fn options(&self) -> &PlantOptions {
        &self.options
    }

    /// The first crash, if any.
    pub fn crash(&self) -> Option<Crash> {
        self.crash
    }

    /// `true` while resting on the ground.
    pub fn landed(&self) -> bool {
        self.landed
    }

    /// The gyro offset of the model's sensor effects, rad/s.
    pub fn gyro_offset(&self) -> Vector3<f64> {
        self.effects.iter().map(Effect::gyro_offset).sum()
    }

    /// The accelerometer offset of the model's sensor effects, m/s².
    pub fn acc_offset(&self) -> Vector3<f64> {
        self.effects.iter().map(Effect::acc_offset).sum()
    }

    /// Sends motor commands at the current time (clamped to the command range, delayed by
    /// `motor_delay`).
    pub fn command(&mut self, u: &[f64]) {
        self.motors.command(self.state.t, u);
    }

    /// Uses this battery voltage (V) instead of the battery model's from now on (`None`: the
    /// model's), e.g. a recorded `vbat` during a re-simulation.
    pub fn set_vbat(&mut self, vbat: Option<f64>) {
        self.vbat_override = vbat.filter(|v| v.is_finite() && *v > 0.0);
    }

    /// Sets the disturbance acting from now on.
    pub fn set_disturbance(&mut self, d: Disturbance) {
        self.disturbance = d;
    }

    /// Advances by `dt` s (RK4, commands held), then resolves ground contact. A delayed command
    /// (`motor_delay`) that falls due inside the step splits it, so the delay acts at its exact value
    /// rather than rounded up to the next step (the diagnosis holds command j from t_j + d).
    pub fn step(&mut self, dt: f64) {
        let end = self.state.t + dt;
        loop {
            self.motors.advance_to(self.state.t);
            let t = self.state.t;
            let h = match self.motors.next_due() {
                Some(due) if due > t + 1e-9 && due < end - 1e-9 => due - t,
                _ => end - t,
            };
            self.rk4(h);
            if self.state.t >= end - 1e-9 {
                break;
            }
        }
        self.state.t = end;
        self.resolve_ground();
    }

    fn rk4(&mut self, dt: f64) {
        let t = self.state.t;
        let x0 = self.pack();
        let k1 = self.eval(t, &x0);
        let k2 = self.eval(t + 0.5 * dt, &axpy(&x0, 0.5 * dt, &k1));
        let k3 = self.eval(t + 0.5 * dt, &axpy(&x0, 0.5 * dt, &k2));
        let k4 = self.eval(t + dt, &axpy(&x0, dt, &k3));
        let x1: Vec<f64> =
            (0..x0.len()).map(|j| x0[j] + dt / 6.0 * (k1[j] + 2.0 * k2[j] + 2.0 * k3[j] + k4[j])).collect();
        self.unpack(&x1, t + dt);
    }

    fn eval(&self, t: f64, x: &[f64]) -> Vec<f64> {
        let mut dx = vec![0.0; x.len()];
        self.derivative(t, x, &mut dx, None);
        dx
    }

    /// The outputs at the current state.
    pub fn outputs(&self) -> PlantOutputs {
        let x = self.pack();
        let mut dx = vec![0.0; x.len()];
        let mut out = PlantOutputs {
            specific_force: Vector3::zeros(),
            angular_acceleration: Vector3::zeros(),
            rotor_thrusts: vec![0.0; self.motors.len()],
            rotor_speeds: vec![0.0; self.motors.len()],
            vbat: 0.0,
        };
        self.derivative(self.state.t, &x, &mut dx, Some(&mut out));
        let acc = Vector3::new(dx[3], dx[4], dx[5]);
        let acc = if self.landed { Vector3::zeros() } else { acc };
        out.specific_force = self.state.attitude.inverse_transform_vector(&(acc + Vector3::z() * GRAVITY));
        if self.landed {
            out.angular_acceleration = Vector3::zeros();
        }
        out
    }

    fn pack(&self) -> Vec<f64> {
        let s = &self.state;
        let q = s.attitude.quaternion();
        let mut x = Vec::with_capacity(NX + s.thrusts.len());
        x.extend_from_slice(s.position.as_slice());
        x.extend_from_slice(s.velocity.as_slice());
        x.extend_from_slice(&[q.w, q.i, q.j, q.k]);
        x.extend_from_slice(s.rate.as_slice());
        x.push(s.charge);
        x.extend_from_slice(&s.thrusts);
        x
    }

    fn unpack(&mut self, x: &[f64], t: f64) {
        let s = &mut self.state;
        s.t = t;
        s.position = Vector3::new(x[0], x[1], x[2]);
        s.velocity = Vector3::new(x[3], x[4], x[5]);
        s.attitude = UnitQuaternion::from_quaternion(Quaternion::new(x[6], x[7], x[8], x[9]));
        s.rate = Vector3::new(x[10], x[11], x[12]);
        s.charge = x[13];
        s.thrusts.copy_from_slice(&x[NX..]);
    }

    /// dx/dt at time `t` and packed state `x`; fills `out` (rotor thrusts, speeds, vbat, angular
    /// acceleration) when given.
    fn derivative(&self, t: f64, x: &[f64], dx: &mut [f64], out: Option<&mut PlantOutputs>) {
        let nr = self.motors.len();
        let f = &x[NX..];
        let velocity = Vector3::new(x[3], x[4], x[5]);
        let q = UnitQuaternion::from_quaternion(Quaternion::new(x[6], x[7], x[8], x[9]));
        let rate = Vector3::new(x[10], x[11], x[12]);
        let (df, speeds, accel) = {
            let mut df = vec![0.0; nr];
            self.motors.thrust_rates(f, &mut df);
            let kf = self.options.k_f;
            let speeds: Vec<f64> = f.iter().map(|fi| (fi.max(0.0) / kf).sqrt()).collect();
            let accel: Vec<f64> = f.iter().zip(&df).map(|(fi, d)| d / (2.0 * (kf * fi.max(1e-6)).sqrt())).collect();
            (df, speeds, accel)
        };
        let battery = &self.options.battery;
        let current = battery.current(f);
        let vbat = self.vbat_override.unwrap_or_else(|| battery.voltage(x[13], current));
        let mut es = EffectState {
            t,
            attitude: q,
            velocity,
            rate,
            height: x[2],
            vbat: Some(vbat),
            mass: self.mass,
            thrusts: f,
            rotor_speeds: &speeds,
            rotor_accelerations: &accel,
            directions: &self.directions,
        };
        let mut thrust = vec![0.0; nr];
        let mut torque = Vector3::zeros();
        for i in 0..nr {
            let (mut st, mut sq) = (1.0, 1.0);
            for e in &self.effects {
                let s = e.rotor_scale(&es, i);
                st *= s.thrust;
                sq *= s.torque;
            }
            thrust[i] = f[i] * st;
            let p = self.positions[i];
            torque += Vector3::new(
                p[1] * thrust[i],
                -p[0] * thrust[i],
                self.directions[i] * self.motors.drag_torque(i, f[i]) * sq,
            );
        }
        es.thrusts = &thrust;
        let total: f64 = thrust.iter().sum();
        let mut force = q.transform_vector(&(Vector3::z() * total)) + self.disturbance.force_world;
        for e in &self.effects {
            force += e.force_world(&es);
            torque += e.torque_body(&es);
        }
        torque += self.disturbance.torque_body - rate.cross(&self.inertia.component_mul(&rate));
        let acc = force / self.mass - Vector3::z() * GRAVITY;
        let alpha = torque.component_div(&self.inertia);
        let qd = q.quaternion() * Quaternion::new(0.0, rate.x, rate.y, rate.z) * 0.5;
        dx[..3].copy_from_slice(velocity.as_slice());
        dx[3..6].copy_from_slice(acc.as_slice());
        dx[6..10].copy_from_slice(&[qd.w, qd.i, qd.j, qd.k]);
        dx[10..13].copy_from_slice(alpha.as_slice());
        dx[13] = current;
        dx[NX..].copy_from_slice(&df);
        if let Some(o) = out {
            o.rotor_thrusts = thrust;
            o.rotor_speeds = speeds;
            o.vbat = vbat;
            o.angular_acceleration = alpha;
        }
    }

    fn resolve_ground(&mut self) {
        let s = &mut self.state;
        if s.position.z >= 0.0 {
            self.landed = false;
            return;
        }
        if !self.landed && self.crash.is_none() {
            let tilt = s.attitude.transform_vector(&Vector3::z()).z.clamp(-1.0, 1.0).acos();
            let vertical_speed = -s.velocity.z;
            if vertical_speed > self.options.crash_speed || tilt > self.options.crash_tilt {
                self.crash = Some(Crash { t: s.t, vertical_speed, tilt });
            }
        }
        s.position.z = 0.0;
        s.velocity = Vector3::zeros();
        s.rate = Vector3::zeros();
        self.landed = true;
    }
}
