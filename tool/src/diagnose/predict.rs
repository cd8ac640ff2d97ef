//! The model's prediction: what a vehicle model says the accelerometer and the angular
//! acceleration should be, for the recorded commands and states.
//!
//! The chain, per rotor i (the one definition shared by the equation-error residuals, the
//! re-simulation and the synthetic recordings of the tests):
//! 1. desired thrust f(u_i) from the thrust map (eq. 3), commands held between samples and acting
//!    `delay` s late (`motor_delay`);
//! 2. the asymmetric first-order lag of eq. (7) on that thrust, run exactly through the command
//!    history (α_up while the thrust rises, α_down while it falls) — the same form as the core's
//!    torque estimator;
//! 3. the lagged thrust φ_i scaled by the rotor fitness γ_i and the effects' rotor scales
//!    (`battery_sag`, `ground_effect`, `rotor_fault`): f_i = γ_i s_i φ_i; the drag torque follows
//!    the lagged thrust through the torque map at the command that produces it, τ_i = γ_i s_i^τ
//!    τ(u(φ_i)) (eqs. 4–5);
//! 4. geometry (eq. 1): η = Σ (y_i f_i, −x_i f_i, s_i τ_i) + effect torques (`com_offset`,
//!    `rotor_inertia`); Euler's equation ω̇ = J⁻¹(η − ω × Jω);
//! 5. specific force (Σ f_i / m) e_z + Rᵀ F_effects / m (`rotor_drag`, `body_drag`,
//!    `external_force`), plus the accelerometer offset (`acc_bias`).
//!
//! Effects act only through the hooks of [`crate::physics::effects::Effect`].

use super::samples::Samples;
use super::DiagnoseError;
use crate::model::{Geometry, VehicleModel};
use crate::physics::effects::{Effect, EffectState};
use nalgebra::{UnitQuaternion, Vector3};
use rotormix::airframe::Airframe;
use rotormix::rotor::RotorModel;

/// The physical model of one vehicle (nominal plus effects), ready to evaluate.
#[derive(Clone, Debug)]
pub struct Plant {
    /// Mass, kg.
    pub mass: f64,
    /// Diagonal inertia, kg m².
    pub inertia: Vector3<f64>,
    /// Rotor positions (x, y), m, body.
    pub positions: Vec<[f64; 2]>,
    /// Drag-torque directions s_i (±1).
    pub directions: Vec<f64>,
    /// Rotor fitness γ_i.
    pub fitness: Vec<f64>,
    /// Motor time constants α_up, α_down, s (eq. 7).
    pub alpha: [f64; 2],
    /// Command transport delay, s.
    pub delay: f64,
    /// Gyro offset, rad/s (measured = true + offset).
    pub gyro_offset: Vector3<f64>,
    /// Accelerometer offset, m/s².
    pub acc_offset: Vector3<f64>,
    rotor: RotorModel<f64>,
    effects: Vec<Effect>,
}

/// The state a plant evaluation needs, besides the lagged rotor thrusts.
#[derive(Clone, Copy, Debug)]
pub struct PlantState<'a> {
    /// Time, s.
    pub t: f64,
    /// Attitude, body into world.
    pub attitude: UnitQuaternion<f64>,
    /// Velocity, m/s, world.
    pub velocity: Vector3<f64>,
    /// True body rates, rad/s.
    pub rate: Vector3<f64>,
    /// Height above ground, m (`f64::INFINITY` when unknown).
    pub height: f64,
    /// Battery voltage, V.
    pub vbat: Option<f64>,
    /// Rotor speeds, rad/s (empty when unknown).
    pub rotor_speeds: &'a [f64],
    /// Rotor accelerations, rad/s² (empty when unknown).
    pub rotor_accelerations: &'a [f64],
}

/// What the plant produces at one instant.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PlantOutput {
    /// True specific force, m/s², body (without the accelerometer offset).
    pub specific_force: Vector3<f64>,
    /// Angular acceleration ω̇, rad/s², body.
    pub angular_acceleration: Vector3<f64>,
    /// Collective thrust Σ f_i, N.
    pub collective_thrust: f64,
}

/// Rotor positions and directions of a model, in the paper's numbering.
pub fn rotor_layout(model: &VehicleModel) -> Result<(Vec<[f64; 2]>, Vec<f64>), DiagnoseError> {
    match &model.geometry {
        Geometry::ArmLength(l) => {
            let a = Airframe::quad_x(*l).map_err(DiagnoseError::InvalidModel)?;
            Ok((a.positions().to_vec(), a.directions().to_vec()))
        }
        Geometry::Rotors(r) => Ok((r.iter().map(|r| r.position).collect(), r.iter().map(|r| r.direction).collect())),
    }
}

impl Plant {
    /// The plant of a model: parameter-replacing effects applied ([`VehicleModel::effective`]),
    /// the others kept for their hooks.
    pub fn new(model: &VehicleModel) -> Result<Plant, DiagnoseError> {
        let m = model.effective();
        let rotor = m.rotor_model().map_err(DiagnoseError::InvalidModel)?;
        let (positions, directions) = rotor_layout(&m)?;
        let fitness = m.fitness();
        if fitness.len() != positions.len() {
            return Err(DiagnoseError::InvalidModel(rotormix::Error::InvalidFitness));
        }
        rotormix::rate_control::validate_inertia(&Vector3::from(m.inertia)).map_err(DiagnoseError::InvalidModel)?;
        if !(m.mass > 0.0 && m.mass.is_finite()) {
            return Err(DiagnoseError::InvalidModel(rotormix::Error::InvalidMass));
        }
        if !(m.motor.alpha_up > 0.0 && m.motor.alpha_down > 0.0) {
            return Err(DiagnoseError::InvalidModel(rotormix::Error::InvalidTimeConstant));
        }
        let sum = |f: &dyn Fn(&Effect) -> Vector3<f64>| m.effects.iter().map(f).sum::<Vector3<f64>>();
        Ok(Plant {
            mass: m.mass,
            inertia: Vector3::from(m.inertia),
            positions,
            directions,
            fitness,
            alpha: [m.motor.alpha_up, m.motor.alpha_down],
            delay: m.effects.iter().map(Effect::motor_delay).sum(),
            gyro_offset: sum(&|e| e.gyro_offset()),
            acc_offset: sum(&|e| e.acc_offset()),
            rotor,
            effects: m.effects,
        })
    }

    /// Number of rotors.
    pub fn rotors(&self) -> usize {
        self.positions.len()
    }

    /// The desired (steady-state) thrust f(u) of one rotor for command `u`, N, before fitness and
    /// rotor scales; the command is clamped to the model's range.
    #[inline]
    pub fn desired_thrust(&self, u: f64) -> f64 {
        let (lo, hi) = self.rotor.command_range();
        self.rotor.thrust(u.clamp(lo, hi))
    }

    /// Drag torque magnitude of a rotor whose (lagged) thrust is `phi` N: τ(u(φ)), N m.
    #[inline]
    fn unit_torque(&self, phi: f64) -> f64 {
        match self.rotor.drag_torque_map() {
            rotormix::rotor::DragTorqueMap::ConstantKappa(k) => k * phi,
            rotormix::rotor::DragTorqueMap::Polynomial(p) => p.eval(self.rotor.command(phi)),
        }
    }

    /// Evaluates the plant for lagged rotor thrusts `phi` (N, one per rotor, before fitness and
    /// scales). `scratch` must hold at least 2 × rotors values (reused to avoid allocation).
    pub fn evaluate(&self, s: &PlantState<'_>, phi: &[f64], scratch: &mut Vec<f64>) -> PlantOutput {
        let n = self.rotors();
        scratch.clear();
        scratch.extend_from_slice(phi);
        scratch.resize(2 * n, 0.0);
        let (thrusts, torques) = scratch.split_at_mut(n);
        let pre = self.effect_state(s, phi);
        for i in 0..n {
            let (mut a, mut b) = (self.fitness[i], self.fitness[i]);
            for e in &self.effects {
                let sc = e.rotor_scale(&pre, i);
                a *= sc.thrust;
                b *= sc.torque;
            }
            torques[i] = b * self.unit_torque(phi[i]);
            thrusts[i] = a * phi[i];
        }
        let st = self.effect_state(s, thrusts);
        let collective: f64 = thrusts.iter().sum();
        let mut eta = Vector3::zeros();
        for i in 0..n {
            let [x, y] = self.positions[i];
            eta += Vector3::new(y * thrusts[i], -x * thrusts[i], self.directions[i] * torques[i]);
        }
        let mut force_world = Vector3::zeros();
        for e in &self.effects {
            eta += e.torque_body(&st);
            force_world += e.force_world(&st);
        }
        let j = self.inertia;
        let w = s.rate;
        let gyro = w.cross(&j.component_mul(&w));
        let angular_acceleration = (eta - gyro).component_div(&j);
        let specific_force = Vector3::new(0.0, 0.0, collective / self.mass)
            + s.attitude.inverse_transform_vector(&force_world) / self.mass;
        PlantOutput { specific_force, angular_acceleration, collective_thrust: collective }
    }

    fn effect_state<'a>(&'a self, s: &PlantState<'a>, thrusts: &'a [f64]) -> EffectState<'a> {
        EffectState {
            t: s.t,
            attitude: s.attitude,
            velocity: s.velocity,
            rate: s.rate,
            height: s.height,
            vbat: s.vbat,
            mass: self.mass,
            thrusts,
            rotor_speeds: s.rotor_speeds,
            rotor_accelerations: s.rotor_accelerations,
            directions: &self.directions,
        }
    }
}

/// One step of eq. (7) for a command held for `dt` s: φ ← f_des + (φ − f_des) e^{−dt/α}, with
/// α = α_up when f_des ≥ φ, else α_down (exact: the approach is monotone within the step).
#[inline]
pub fn relax(phi: f64, f_des: f64, dt: f64, alpha: [f64; 2]) -> f64 {
    let a = if f_des >= phi { alpha[0] } else { alpha[1] };
    f_des + (phi - f_des) * (-dt / a).exp()
}

/// The motor lag run incrementally (for a simulation loop): commands are registered when they are
/// issued and act `delay` s later; [`MotorLag::advance`] moves the rotor thrusts to a later time.
#[derive(Clone, Debug)]
pub struct MotorLag {
    alpha: [f64; 2],
    delay: f64,
    time: f64,
    phi: Vec<f64>,
    f_des: Vec<f64>,
    pending: std::collections::VecDeque<(f64, Vec<f64>)>,
}

impl MotorLag {
    /// Rotors at steady thrust `phi` (N) at time `t`.
    pub fn new(plant: &Plant, t: f64, phi: Vec<f64>) -> MotorLag {
        MotorLag {
            alpha: plant.alpha,
            delay: plant.delay,
            time: t,
            f_des: phi.clone(),
            phi,
            pending: Default::default(),
        }
    }

    /// Registers desired thrusts f(u_i) (N) commanded at time `t` (they act from `t + delay`).
    pub fn command(&mut self, t: f64, f_des: Vec<f64>) {
        self.pending.push_back((t + self.delay, f_des));
    }

    /// Advances to time `t` (not earlier than the current time).
    pub fn advance(&mut self, t: f64) {
        while let Some((te, _)) = self.pending.front() {
            if *te > t {
                break;
            }
            let (te, f) = self.pending.pop_front().unwrap_or_default();
            self.relax_to(te);
            self.f_des = f;
        }
        self.relax_to(t);
    }

    fn relax_to(&mut self, t: f64) {
        let dt = t - self.time;
        if dt > 0.0 {
            for (p, &f) in self.phi.iter_mut().zip(&self.f_des) {
                *p = relax(*p, f, dt, self.alpha);
            }
            self.time = t;
        }
    }

    /// The lagged thrusts φ_i, N.
    pub fn thrusts(&self) -> &[f64] {
        &self.phi
    }

    /// The desired thrusts currently acting (after the delay), N.
    pub fn desired(&self) -> &[f64] {
        &self.f_des
    }

    /// dφ_i/dt now, N/s (eq. 7).
    pub fn rates(&self) -> Vec<f64> {
        self.phi
            .iter()
            .zip(&self.f_des)
            .map(|(&p, &f)| (f - p) / if f >= p { self.alpha[0] } else { self.alpha[1] })
            .collect()
    }
}

/// Lagged thrusts of every rotor at every row and at the midpoint after every row:
/// `(at_rows[row * N + i], at_mid[row * N + i])` (N = rotors; the last midpoint repeats the last row).
///
/// The command of row j acts from t_j + delay until t_{j+1} + delay; between consecutive event
/// and query times every rotor relaxes by [`relax`], with the two decay factors computed once per
/// interval for all rotors.
pub fn lag_run(plant: &Plant, s: &Samples) -> (Vec<f64>, Vec<f64>) {
    let (n, nr) = (s.len(), plant.rotors());
    let mut rows = vec![0.0; n * nr];
    let mut mid = vec![0.0; n * nr];
    let f_des: Vec<f64> = (0..n * nr).map(|k| plant.desired_thrust(s.u[k % nr][k / nr])).collect();
    let mut phi: Vec<f64> = f_des[..nr].to_vec();
    let (mut cur, mut time) = (0usize, s.t[0] + plant.delay);
    let advance = |tq: f64, phi: &mut [f64], cur: &mut usize, time: &mut f64| loop {
        let next_event = if *cur + 1 < n { s.t[*cur + 1] + plant.delay } else { f64::INFINITY };
        let until = next_event.min(tq);
        let dt = until - *time;
        if dt > 0.0 {
            let (up, down) = ((-dt / plant.alpha[0]).exp(), (-dt / plant.alpha[1]).exp());
            for (p, &f) in phi.iter_mut().zip(&f_des[*cur * nr..(*cur + 1) * nr]) {
                *p = f + (*p - f) * if f >= *p { up } else { down };
            }
            *time = until;
        }
        if next_event <= tq {
            *cur += 1;
        } else {
            break;
        }
    };
    for k in 0..n {
        advance(s.t[k], &mut phi, &mut cur, &mut time);
        rows[k * nr..(k + 1) * nr].copy_from_slice(&phi);
        let tm = if k + 1 < n { 0.5 * (s.t[k] + s.t[k + 1]) } else { s.t[k] };
        advance(tm, &mut phi, &mut cur, &mut time);
        mid[k * nr..(k + 1) * nr].copy_from_slice(&phi);
    }
    (rows, mid)
}

/// The model's prediction along a recording.
#[derive(Clone, Debug)]
pub struct Prediction {
    /// Predicted accelerometer reading (specific force plus offset), m/s², body, per row.
    pub acc: [Vec<f64>; 3],
    /// Predicted angular acceleration passed through the same zero-phase derivative as the gyro
    /// (derivative of its Simpson integral), rad/s², body, per row.
    pub dw: [Vec<f64>; 3],
    /// Predicted angular acceleration at each row, unfiltered, rad/s².
    pub dw_raw: [Vec<f64>; 3],
    /// Collective thrust over mass, m/s², per row.
    pub collective: Vec<f64>,
    /// Lagged thrusts φ (before fitness and scales), N: `[row * N + i]`.
    pub lagged: Vec<f64>,
    /// Simpson integral of the predicted angular acceleration within each segment, rad/s.
    pub integral: [Vec<f64>; 3],
}

/// The plant state at row `k` of the recording (the true rate removes the plant's gyro offset).
pub fn state_at<'a>(plant: &Plant, s: &Samples, k: usize, speeds: &'a [f64], accels: &'a [f64]) -> PlantState<'a> {
    PlantState {
        t: s.t[k],
        attitude: s.q[k],
        velocity: s.vel.as_ref().map_or(Vector3::zeros(), |v| v[k]),
        rate: s.gyro[k] - plant.gyro_offset,
        height: s.height.as_ref().map_or(f64::INFINITY, |h| h[k]),
        vbat: s.vbat.as_ref().map(|v| v[k]),
        rotor_speeds: speeds,
        rotor_accelerations: accels,
    }
}

/// The state halfway between rows `k` and `k + 1`.
fn state_mid<'a>(plant: &Plant, s: &Samples, k: usize, speeds: &'a [f64], accels: &'a [f64]) -> PlantState<'a> {
    let (a, b) = (k, k + 1);
    let avg = |x: f64, y: f64| 0.5 * (x + y);
    PlantState {
        t: avg(s.t[a], s.t[b]),
        attitude: nlerp(&s.q[a], &s.q[b]),
        velocity: s.vel.as_ref().map_or(Vector3::zeros(), |v| 0.5 * (v[a] + v[b])),
        rate: 0.5 * (s.gyro[a] + s.gyro[b]) - plant.gyro_offset,
        height: s.height.as_ref().map_or(f64::INFINITY, |h| avg(h[a], h[b])),
        vbat: s.vbat.as_ref().map(|v| avg(v[a], v[b])),
        rotor_speeds: speeds,
        rotor_accelerations: accels,
    }
}

/// The normalised average of two nearby attitudes (halfway, to second order).
pub fn nlerp(a: &UnitQuaternion<f64>, b: &UnitQuaternion<f64>) -> UnitQuaternion<f64> {
    let (qa, qb) = (a.quaternion(), b.quaternion());
    let qb = if qa.dot(qb) < 0.0 { -*qb } else { *qb };
    UnitQuaternion::new_normalize(qa + qb)
}

/// Runs the plant along the recording: the equation-error prediction of every channel.
pub fn predict(plant: &Plant, s: &Samples) -> Prediction {
    predict_with(plant, s, true)
}

/// As [`predict`]; without `with_dw` the filtered angular acceleration `dw` is left empty (apply
/// the sample's derivative to `integral` at the rows needed).
pub fn predict_with(plant: &Plant, s: &Samples, with_dw: bool) -> Prediction {
    let (n, nr) = (s.len(), plant.rotors());
    let (rows, mid) = lag_run(plant, s);
    let mut acc: [Vec<f64>; 3] = Default::default();
    let mut raw: [Vec<f64>; 3] = Default::default();
    let mut integral: [Vec<f64>; 3] = Default::default();
    for c in 0..3 {
        acc[c] = vec![0.0; n];
        raw[c] = vec![0.0; n];
        integral[c] = vec![0.0; n];
    }
    let mut collective = vec![0.0; n];
    let mut scratch = Vec::with_capacity(2 * nr);
    let (mut speeds, mut accels) = (vec![0.0; nr], vec![0.0; nr]);
    let has_w = s.w.is_some();
    let mut prev_mid = Vector3::zeros();
    for seg in &s.segments {
        for k in seg.start..seg.end {
            rotor_speeds_at(s, k, None, &mut speeds, &mut accels);
            let (sp, ac) = if has_w { (&speeds[..], &accels[..]) } else { (&[][..], &[][..]) };
            let st = state_at(plant, s, k, sp, ac);
            let out = plant.evaluate(&st, &rows[k * nr..(k + 1) * nr], &mut scratch);
            let a = out.specific_force + plant.acc_offset;
            for c in 0..3 {
                acc[c][k] = a[c];
                raw[c][k] = out.angular_acceleration[c];
            }
            collective[k] = out.collective_thrust / plant.mass;
            if k > seg.start {
                let dt = s.t[k] - s.t[k - 1];
                for c in 0..3 {
                    integral[c][k] = integral[c][k - 1] + dt / 6.0 * (raw[c][k - 1] + 4.0 * prev_mid[c] + raw[c][k]);
                }
            }
            if k + 1 < seg.end {
                rotor_speeds_at(s, k, Some(k + 1), &mut speeds, &mut accels);
                let (sp, ac) = if has_w { (&speeds[..], &accels[..]) } else { (&[][..], &[][..]) };
                let st = state_mid(plant, s, k, sp, ac);
                prev_mid = plant.evaluate(&st, &mid[k * nr..(k + 1) * nr], &mut scratch).angular_acceleration;
            }
        }
    }
    let dw = if with_dw { integral.clone().map(|i| s.derivative.apply(&i)) } else { Default::default() };
    Prediction { acc, dw, dw_raw: raw, collective, lagged: rows, integral }
}

/// Rotor speeds and accelerations at row `k`, or halfway to row `next`.
fn rotor_speeds_at(s: &Samples, k: usize, next: Option<usize>, speeds: &mut [f64], accels: &mut [f64]) {
    let (Some(w), Some(wd)) = (&s.w, &s.w_dot) else { return };
    for i in 0..speeds.len().min(w.len()) {
        match next {
            None => {
                speeds[i] = w[i][k];
                accels[i] = wd[i][k];
            }
            Some(b) => {
                speeds[i] = 0.5 * (w[i][k] + w[i][b]);
                accels[i] = (w[i][b] - w[i][k]) / (s.t[b] - s.t[k]);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::diagnose::Options;
    use crate::recording::Recording;

    fn recording(n: usize) -> Recording {
        let mut r = Recording { u: vec![Vec::new(); 4], ..Default::default() };
        let mut t = 0.0;
        for k in 0..n {
            r.t.push(t);
            t += 0.004 * (1.0 + 0.3 * ((k * 7919 % 17) as f64 / 17.0 - 0.5));
            for i in 0..4 {
                r.u[i].push(0.6 * (((k / 9 + 3 * i) % 5) as f64 / 4.0 - 0.5));
            }
            for c in 0..3 {
                r.gyro[c].push(0.0);
                r.acc[c].push(0.0);
            }
            r.q[0].push(1.0);
            for c in 1..4 {
                r.q[c].push(0.0);
            }
        }
        r
    }

    #[test]
    fn batch_lag_run_matches_the_incremental_motor_lag_with_delay() {
        let mut m = VehicleModel::paper_reference();
        m.effects.push(Effect::MotorDelay { delay: 0.007 });
        let plant = Plant::new(&m).unwrap();
        let rec = recording(300);
        let s = Samples::new(&rec, 4, &Options::default()).unwrap();
        let (rows, _) = lag_run(&plant, &s);
        let f0: Vec<f64> = (0..4).map(|i| plant.desired_thrust(rec.u[i][0])).collect();
        let mut lag = MotorLag::new(&plant, rec.t[0] + plant.delay, f0);
        for k in 0..rec.len() {
            lag.advance(rec.t[k]);
            for i in 0..4 {
                assert!((lag.thrusts()[i] - rows[k * 4 + i]).abs() < 1e-12, "row {k} rotor {i}");
            }
            lag.command(rec.t[k], (0..4).map(|i| plant.desired_thrust(rec.u[i][k])).collect());
        }
    }

    #[test]
    fn hover_prediction_is_one_g_and_no_rotation() {
        let m = VehicleModel::paper_reference();
        let plant = Plant::new(&m).unwrap();
        let u = plant.rotor.command(m.mass * rotormix::GRAVITY / 4.0);
        let mut rec = recording(200);
        rec.u = vec![vec![u; 200]; 4];
        let s = Samples::new(&rec, 4, &Options::default()).unwrap();
        let p = predict(&plant, &s);
        assert!((p.acc[2][100] - rotormix::GRAVITY).abs() < 1e-9);
        assert!(p.dw_raw.iter().all(|c| c[100].abs() < 1e-9));
    }
}
