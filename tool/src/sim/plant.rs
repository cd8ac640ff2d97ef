//! The simulated vehicle: a 6-DOF rigid body with quaternion attitude (body → world) driven by the
//! one plant evaluation ([`crate::physics::plant::Plant::evaluate`]: rotor thrusts, every effect of
//! the catalogue that acts on the vehicle, force, torque, ω̇), the rotors' lag states of eq. (7)
//! behind the command delay ([`MotorLag`]), a battery ([`BatteryParams`]) and ground contact.
//! Integrated with classical RK4 at a fixed step, the lag states in the RK4 state by their rate
//! [`MotorLag::rates`].
//!
//! Frames and units: world z up, gravity (0, 0, −9.81) m/s²; body x forward, y left, z up; SI.
//!
//! Rotor speeds are Ω_i = √(f_i / k_F) of the lag states and Ω̇_i = ḟ_i / (2 √(k_F f_i)) (for
//! `rotor_inertia` and the `w1..wN` columns, [`PlantOptions::k_f`]) unless given
//! ([`Simulator::set_rotor_speeds`]).
//!
//! Ground contact: the plane z = 0 is solid (unless [`PlantOptions::solid_ground`] is off). When a
//! step ends below it the vehicle is put on it with its velocity and body rates zeroed (a landed
//! state it leaves as soon as the thrust lifts it).
//! Touching down faster than [`PlantOptions::crash_speed`] or more tilted than
//! [`PlantOptions::crash_tilt`] is a [`Crash`] (the first one is kept).

use super::battery::BatteryParams;
use crate::model::VehicleModel;
use crate::physics::motors::MotorLag;
use crate::physics::plant::{Disturbance, Plant, PlantState};
use nalgebra::{Quaternion, UnitQuaternion, Vector3};
use rotormix::GRAVITY;

/// Options of the simulated vehicle that the model file does not carry.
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
    /// `true` (default): the plane z = 0 is solid ground; `false`: the vehicle flies through it
    /// (the plant's equations alone, e.g. as the truth for testing the diagnosis).
    pub solid_ground: bool,
    /// Physics outside the catalogue flown on top of the plant (default none; the blind suite's
    /// un-catalogued cases, [`super::unmodelled`]).
    pub unmodelled: super::unmodelled::Unmodelled,
}

impl Default for PlantOptions {
    fn default() -> Self {
        Self {
            k_f: 1.85e-5,
            battery: BatteryParams::default(),
            crash_speed: 1.5,
            crash_tilt: 60f64.to_radians(),
            solid_ground: true,
            unmodelled: Default::default(),
        }
    }
}

/// The simulated vehicle's state.
#[derive(Clone, Debug, PartialEq)]
pub struct SimState {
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
    /// Rotor lag states f_i, N (see [`crate::physics::motors`]).
    pub thrusts: Vec<f64>,
    /// Charge drawn from the battery, A s.
    pub charge: f64,
}

impl SimState {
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

/// What the simulated vehicle produces at its current state (for sensors and recordings).
#[derive(Clone, Debug, PartialEq)]
pub struct SimOutputs {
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

const NX: usize = 14; // p(3) v(3) q(4) ω(3) charge(1), then f_i

/// Buffers of one RK4 step, kept between steps.
#[derive(Clone, Debug, Default)]
struct Scratch {
    x0: Vec<f64>,
    x: Vec<f64>,
    k: [Vec<f64>; 4],
    rotors: RotorBuffers,
}

/// Per-rotor values of one derivative evaluation.
#[derive(Clone, Debug, Default)]
struct RotorBuffers {
    speeds: Vec<f64>,
    accelerations: Vec<f64>,
    thrusts: Vec<f64>,
}

/// The simulated vehicle.
#[derive(Clone, Debug)]
pub struct Simulator {
    plant: Plant,
    motors: MotorLag,
    commanded: bool,
    options: PlantOptions,
    state: SimState,
    disturbance: Disturbance,
    landed: bool,
    crash: Option<Crash>,
    vbat_override: Option<f64>,
    speeds_override: Option<(Vec<f64>, Vec<f64>)>,
    scratch: Scratch,
}

impl Simulator {
    /// The vehicle `model` with all its effects ([`VehicleModel::plant`]), starting from `state`, its motors
    /// idling at u_min until the first command.
    pub fn new(model: &VehicleModel, options: PlantOptions, state: SimState) -> Result<Self, rotormix::Error> {
        let plant = model.plant()?;
        if state.thrusts.len() != plant.rotors() {
            return Err(rotormix::Error::InvalidGeometry);
        }
        let idle = plant.vehicle().rotor().command_range().0;
        let motors = plant.motor_lag(plant.steady_thrusts(&vec![idle; plant.rotors()]));
        let mut options = options;
        if let Some(v) = model.reference_voltage() {
            options.battery = options.battery.with_cells_for(v);
        }
        Ok(Self {
            plant,
            motors,
            commanded: false,
            options,
            state,
            disturbance: Disturbance::default(),
            landed: false,
            crash: None,
            vbat_override: None,
            speeds_override: None,
            scratch: Scratch::default(),
        })
    }

    /// The plant (vehicle and effects) it integrates.
    pub fn plant(&self) -> &Plant {
        &self.plant
    }

    /// The current state.
    pub fn state(&self) -> &SimState {
        &self.state
    }

    /// Replaces the state (e.g. from a recorded row); clears the landed flag.
    pub fn set_state(&mut self, state: SimState) {
        self.state = state;
        self.landed = false;
    }

    /// The motors (desired thrusts in effect and in the delay line).
    pub fn motors(&self) -> &MotorLag {
        &self.motors
    }

    /// Replaces the motors (desired thrusts in effect and in the delay line), e.g. when starting a
    /// re-simulation from a recorded row; later commands are delayed as usual.
    pub fn set_motors(&mut self, motors: MotorLag) {
        self.motors = motors;
        self.commanded = true;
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

    /// Sends motor commands at the current time (clamped to the command range, delayed by
    /// `motor_delay`). The very first command also acts before its delay has passed (the vehicle
    /// is taken to have been flying with it).
    pub fn command(&mut self, u: &[f64]) {
        let desired = self.plant.steady_thrusts(u);
        if !self.commanded {
            self.commanded = true;
            self.motors.set_desired(&desired);
        }
        self.motors.command(self.state.t, desired);
    }

    /// Uses this battery voltage (V) instead of the battery model's from now on (`None`: the
    /// model's), e.g. a recorded `vbat` during a re-simulation; meanwhile the battery model draws
    /// no charge.
    pub fn set_vbat(&mut self, vbat: Option<f64>) {
        self.vbat_override = vbat.filter(|v| v.is_finite() && *v > 0.0);
    }

    /// Uses these rotor speeds Ω_i (rad/s) and accelerations Ω̇_i (rad/s²) instead of the lag
    /// states' from now on (`None`: the lag states'), e.g. recorded `w1..wN` during a
    /// re-simulation.
    pub fn set_rotor_speeds(&mut self, speeds: Option<(Vec<f64>, Vec<f64>)>) {
        self.speeds_override = speeds;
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
        let mut w = std::mem::take(&mut self.scratch);
        self.pack(&mut w.x0);
        let Scratch { x0, x, k, rotors } = &mut w;
        for ki in k.iter_mut() {
            ki.resize(x0.len(), 0.0);
        }
        self.derivative(t, x0, &mut k[0], rotors, None);
        for (stage, h) in [(1, 0.5 * dt), (2, 0.5 * dt), (3, dt)] {
            x.clear();
            x.extend(x0.iter().zip(&k[stage - 1]).map(|(a, b)| a + h * b));
            self.derivative(t + h, x, &mut k[stage], rotors, None);
        }
        let [k1, k2, k3, k4] = &*k;
        x.clear();
        x.extend((0..x0.len()).map(|j| x0[j] + dt / 6.0 * (k1[j] + 2.0 * k2[j] + 2.0 * k3[j] + k4[j])));
        self.unpack(x, t + dt);
        self.scratch = w;
    }

    /// The outputs at the current state.
    pub fn outputs(&self) -> SimOutputs {
        let mut x = Vec::new();
        self.pack(&mut x);
        let mut dx = vec![0.0; x.len()];
        let n = self.plant.rotors();
        let mut out = SimOutputs {
            specific_force: Vector3::zeros(),
            angular_acceleration: Vector3::zeros(),
            rotor_thrusts: vec![0.0; n],
            rotor_speeds: vec![0.0; n],
            vbat: 0.0,
        };
        self.derivative(self.state.t, &x, &mut dx, &mut RotorBuffers::default(), Some(&mut out));
        if self.landed {
            out.specific_force = self.state.attitude.inverse_transform_vector(&(Vector3::z() * GRAVITY));
            out.angular_acceleration = Vector3::zeros();
        }
        out
    }

    fn pack(&self, x: &mut Vec<f64>) {
        let s = &self.state;
        let q = s.attitude.quaternion();
        x.clear();
        x.extend_from_slice(s.position.as_slice());
        x.extend_from_slice(s.velocity.as_slice());
        x.extend_from_slice(&[q.w, q.i, q.j, q.k]);
        x.extend_from_slice(s.rate.as_slice());
        x.push(s.charge);
        x.extend_from_slice(&s.thrusts);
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

    /// dx/dt at time `t` and packed state `x`; fills `out` (specific force, angular acceleration,
    /// rotor thrusts, speeds, vbat) when given.
    fn derivative(&self, t: f64, x: &[f64], dx: &mut [f64], buf: &mut RotorBuffers, out: Option<&mut SimOutputs>) {
        let f = &x[NX..];
        let velocity = Vector3::new(x[3], x[4], x[5]);
        let q = UnitQuaternion::from_quaternion(Quaternion::new(x[6], x[7], x[8], x[9]));
        let rate = Vector3::new(x[10], x[11], x[12]);
        self.motors.rates(f, &mut dx[NX..]);
        let RotorBuffers { speeds, accelerations, thrusts } = buf;
        let (speeds, accel) = self.rotor_speeds(f, &dx[NX..], speeds, accelerations);
        let (vbat, current) = self.battery(x[13], f);
        let state = PlantState {
            t,
            attitude: q,
            velocity,
            rate,
            height: x[2],
            vbat: Some(vbat),
            rotor_speeds: speeds,
            rotor_accelerations: accel,
            thrust_rates: &dx[NX..],
        };
        thrusts.resize(f.len(), 0.0);
        let mut o = self.plant.evaluate(&state, f, &self.disturbance, thrusts);
        if !self.options.unmodelled.is_none() {
            let c = o.collective_thrust / self.plant.vehicle().mass();
            let (sf, dw) = self.options.unmodelled.accelerations(&q.inverse_transform_vector(&velocity), &rate, c);
            o.force += q.transform_vector(&sf) * self.plant.vehicle().mass();
            o.specific_force += sf;
            o.angular_acceleration += dw;
        }
        let acc = o.force / self.plant.vehicle().mass() - Vector3::z() * GRAVITY;
        let qd = q.quaternion() * Quaternion::new(0.0, rate.x, rate.y, rate.z) * 0.5;
        dx[..3].copy_from_slice(velocity.as_slice());
        dx[3..6].copy_from_slice(acc.as_slice());
        dx[6..10].copy_from_slice(&[qd.w, qd.i, qd.j, qd.k]);
        dx[10..13].copy_from_slice(o.angular_acceleration.as_slice());
        dx[13] = current;
        if let Some(out) = out {
            out.specific_force = o.specific_force;
            out.angular_acceleration = o.angular_acceleration;
            out.rotor_thrusts = thrusts.clone();
            out.rotor_speeds = speeds.to_vec();
            out.vbat = vbat;
        }
    }

    /// Rotor speeds Ω_i (rad/s) and accelerations Ω̇_i (rad/s²): the given ones, else those of
    /// lag states `f` (N) with rates `df` (N/s), written to `speeds` and `accelerations`.
    fn rotor_speeds<'a>(
        &'a self,
        f: &[f64],
        df: &[f64],
        speeds: &'a mut Vec<f64>,
        accelerations: &'a mut Vec<f64>,
    ) -> (&'a [f64], &'a [f64]) {
        if let Some((w, w_dot)) = &self.speeds_override {
            return (w, w_dot);
        }
        let kf = self.options.k_f;
        speeds.clear();
        speeds.extend(f.iter().map(|fi| (fi.max(0.0) / kf).sqrt()));
        accelerations.clear();
        accelerations.extend(f.iter().zip(df).map(|(fi, d)| d / (2.0 * (kf * fi.max(1e-6)).sqrt())));
        (speeds, accelerations)
    }

    /// Battery voltage (V) and current (A) at drawn charge `charge` (A s) and lag states `f` (N):
    /// the given voltage without current, else the battery model's.
    fn battery(&self, charge: f64, f: &[f64]) -> (f64, f64) {
        match self.vbat_override {
            Some(v) => (v, 0.0),
            None => {
                let battery = &self.options.battery;
                let current = battery.current(f);
                (battery.voltage(charge, current), current)
            }
        }
    }

    fn resolve_ground(&mut self) {
        let s = &mut self.state;
        if s.position.z >= 0.0 || !self.options.solid_ground {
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
