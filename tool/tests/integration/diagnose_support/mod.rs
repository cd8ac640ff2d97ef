//! Synthetic system-identification flights for the diagnosis tests: the diagnosis's own plant
//! (equation-error truth, effects injected through the `Effect` hooks) flown in closed loop by a
//! simple position/attitude/rate controller designed on the *nominal* model, through an
//! excitation a system-identification flight would have (hover with yaw turns, a low hover near
//! the ground, figure-eights at rising speed with continuous yaw, vertical bobbing, rate and thrust
//! doublets, a slowly dropping battery), sampled with jitter and white sensor noise.
#![allow(dead_code)]

use nalgebra::{Matrix3, Matrix4, Quaternion, UnitQuaternion, Vector3, Vector4};
use rotormix::GRAVITY;
use rotormix_tool::diagnose::predict::{MotorLag, Plant, PlantState};
use rotormix_tool::diagnose::{diagnose, Diagnosis, Finding, NoProgress, Options};
use rotormix_tool::model::VehicleModel;
use rotormix_tool::physics::effects::{Effect, ParamValue};
use rotormix_tool::recording::Recording;

/// Sensor noise levels (standard deviations).
#[derive(Clone, Copy, Debug)]
pub struct Noise {
    /// m/s²
    pub acc: f64,
    /// rad/s
    pub gyro: f64,
}

/// Motion-capture-grade lab flight.
pub const CLEAN: Noise = Noise { acc: 0.02, gyro: 0.002 };
/// A vibrating airframe.
pub const VIBRATING: Noise = Noise { acc: 0.4, gyro: 0.02 };

/// Flight settings.
#[derive(Clone, Debug)]
pub struct Flight {
    /// s
    pub duration: f64,
    /// Hz
    pub rate: f64,
    /// Relative sampling jitter (uniform ±).
    pub jitter: f64,
    /// Insert a logging gap of this length (s) at 40 % of the flight.
    pub gap: Option<f64>,
    /// Seed.
    pub seed: u64,
    /// Noise.
    pub noise: Noise,
    /// Figure-eight amplitude at the end, m (speed ≈ 0.7 × 1.4 × amplitude).
    pub amplitude: f64,
    /// The manoeuvres flown.
    pub plan: Plan,
}

/// What the flight does.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Plan {
    /// The system-identification flight (see the module docs).
    SysId,
    /// A still hover at 1.5 m, nothing else.
    Hover,
    /// Accelerate along world x to 4 m/s and hold it: one straight leg, no yaw, no doublets.
    StraightLeg,
}

impl Flight {
    /// A 60 s flight at 250 Hz.
    pub fn new(noise: Noise, seed: u64) -> Flight {
        Flight {
            duration: 60.0,
            rate: 250.0,
            jitter: 0.15,
            gap: Some(0.04),
            seed,
            noise,
            amplitude: 6.0,
            plan: Plan::SysId,
        }
    }
}

/// The test vehicle: the paper's reference quadrotor with a 16.8 V battery reference.
pub fn nominal() -> VehicleModel {
    let mut m = VehicleModel::paper_reference();
    m.motor.v_ref = Some(16.8);
    m
}

struct Rng(u64);

impl Rng {
    fn next(&mut self) -> f64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
    fn gauss(&mut self) -> f64 {
        let (a, b) = (self.next().max(1e-300), self.next());
        (-2.0 * a.ln()).sqrt() * (2.0 * std::f64::consts::PI * b).cos()
    }
}

fn smoothstep(a: f64, b: f64, t: f64) -> f64 {
    let x = ((t - a) / (b - a)).clamp(0.0, 1.0);
    x * x * (3.0 - 2.0 * x)
}

/// Reference position (world) and yaw at time t.
fn reference(f: &Flight, t: f64) -> (Vector3<f64>, f64) {
    match f.plan {
        Plan::Hover => return (Vector3::new(0.0, 0.0, 1.5), 0.0),
        Plan::StraightLeg => {
            // Smooth acceleration to 4 m/s over 4 s, then constant speed.
            let s = (t / 4.0).min(1.0);
            let x = 16.0 * (s.powi(3) - 0.5 * s.powi(4)) + 4.0 * (t - 4.0).max(0.0);
            return (Vector3::new(x, 0.0, 1.5), 0.0);
        }
        Plan::SysId => {}
    }
    let tt = f.duration;
    let low = smoothstep(8.0, 10.5, t) - smoothstep(13.5, 16.0, t);
    let z0 = 1.5 - 1.3 * low;
    let amp = smoothstep(15.0, 19.0, t) * (1.0 + (f.amplitude - 1.0) * ((t - 17.0) / (tt - 20.0)).clamp(0.0, 1.0));
    let w = 0.7;
    let bob = 0.4 * smoothstep(16.0, 18.0, t) * (1.3 * t).sin();
    let hover = 0.3 * (1.0 - smoothstep(15.0, 19.0, t)) * (0.8 * t).sin();
    let p = Vector3::new(amp * (w * t).sin() + hover, 0.5 * amp * (2.0 * w * t).sin(), z0 + bob);
    let yaw = 0.9 * (0.5 * t).sin() + 0.25 * (t - 16.0).max(0.0);
    (p, yaw)
}

fn reference_derivs(f: &Flight, t: f64) -> (Vector3<f64>, Vector3<f64>, Vector3<f64>, f64) {
    let h = 1e-3;
    let (p0, yaw) = reference(f, t);
    let (pp, _) = reference(f, t + h);
    let (pm, _) = reference(f, t - h);
    (p0, (pp - pm) / (2.0 * h), (pp - 2.0 * p0 + pm) / (h * h), yaw)
}

/// Body-rate doublets and thrust doublets (fraction of thrust) on top of the controller.
fn excitation(t: f64) -> (Vector3<f64>, f64) {
    let slot = (t / 2.0).floor() as i64;
    let s = t - 2.0 * slot as f64;
    let sq = if (0.5..0.8).contains(&s) {
        1.0
    } else if (0.8..1.1).contains(&s) {
        -1.0
    } else {
        0.0
    };
    let axis = slot.rem_euclid(3) as usize;
    let mut w = Vector3::zeros();
    w[axis] = sq * if axis == 2 { 0.8 } else { 1.5 };
    let thrust = if (1.3..1.5).contains(&s) && slot % 2 == 0 {
        0.15
    } else if (1.5..1.7).contains(&s) && slot % 2 == 0 {
        -0.15
    } else {
        0.0
    };
    (w, thrust)
}

struct Controller {
    mass: f64,
    inertia: Vector3<f64>,
    alloc_inv: Matrix4<f64>,
    model: VehicleModel,
}

impl Controller {
    fn new(m: &VehicleModel) -> Controller {
        let v = m.vehicle().expect("valid model");
        let hover = m.mass * GRAVITY / 4.0;
        let kappa = v.rotors.kappa(&[hover; 4]);
        let a = v.airframe.allocation(&kappa);
        Controller {
            mass: m.mass,
            inertia: Vector3::from(m.inertia),
            alloc_inv: a.try_inverse().unwrap(),
            model: m.clone(),
        }
    }

    /// Motor commands for the state.
    fn commands(
        &self,
        f: &Flight,
        t: f64,
        q: &UnitQuaternion<f64>,
        w: &Vector3<f64>,
        v: &Vector3<f64>,
        p: &Vector3<f64>,
    ) -> Vec<f64> {
        let (pr, vr, ar, yaw) = reference_derivs(f, t);
        let mut acc = ar + (pr - p) * 4.0 + (vr - v) * 3.5 + Vector3::new(0.0, 0.0, GRAVITY);
        acc.z = acc.z.max(2.0);
        let z = acc.normalize();
        let xc = Vector3::new(yaw.cos(), yaw.sin(), 0.0);
        let y = z.cross(&xc).normalize();
        let x = y.cross(&z);
        let rd = Matrix3::from_columns(&[x, y, z]);
        let r = q.to_rotation_matrix().into_inner();
        let e = rd.transpose() * r - r.transpose() * rd;
        let e_r = 0.5 * Vector3::new(e[(2, 1)], e[(0, 2)], e[(1, 0)]);
        let (exc, dthrust) = if f.plan == Plan::SysId { excitation(t) } else { (Vector3::zeros(), 0.0) };
        let w_des = -e_r * 8.0 + exc;
        let j = self.inertia;
        let gain = Vector3::new(25.0, 25.0, 10.0);
        let eta = j.component_mul(&(w_des - w).component_mul(&gain)) + w.cross(&j.component_mul(w));
        let thrust = self.mass * acc.dot(&(r * Vector3::z())) * (1.0 + dthrust);
        let fr = self.alloc_inv * Vector4::new(eta.x, eta.y, eta.z, thrust);
        let rotor = self.model.rotor_model().unwrap();
        (0..4).map(|i| rotor.command(fr[i].clamp(rotor.thrust_min(), rotor.thrust_max()))).collect()
    }
}

#[derive(Clone, Copy)]
struct X {
    q: Quaternion<f64>,
    w: Vector3<f64>,
    v: Vector3<f64>,
    p: Vector3<f64>,
}

impl X {
    fn add(&self, d: &X, h: f64) -> X {
        X { q: self.q + d.q * h, w: self.w + d.w * h, v: self.v + d.v * h, p: self.p + d.p * h }
    }
}

const KF: f64 = 3.4e-6;

fn vbat(f: &Flight, t: f64) -> f64 {
    16.8 - 2.0 * t / f.duration
}

fn speeds(phi: &[f64], dphi: &[f64]) -> (Vec<f64>, Vec<f64>) {
    let w: Vec<f64> = phi.iter().map(|p| (p.max(1e-6) / KF).sqrt()).collect();
    let wd = phi.iter().zip(dphi).map(|(p, d)| d / (2.0 * (KF * p.max(1e-6)).sqrt())).collect();
    (w, wd)
}

fn deriv(plant: &Plant, x: &X, t: f64, f: &Flight, phi: &[f64], dphi: &[f64], out: &mut Vec<f64>) -> (X, Vector3<f64>) {
    let att = UnitQuaternion::from_quaternion(x.q);
    let (sp, ac) = speeds(phi, dphi);
    let st = PlantState {
        t,
        attitude: att,
        velocity: x.v,
        rate: x.w,
        height: x.p.z,
        vbat: Some(vbat(f, t)),
        rotor_speeds: &sp,
        rotor_accelerations: &ac,
    };
    let o = plant.evaluate(&st, phi, out);
    let d = X {
        q: x.q * Quaternion::new(0.0, x.w.x, x.w.y, x.w.z) * 0.5,
        w: o.angular_acceleration,
        v: att.transform_vector(&o.specific_force) - Vector3::new(0.0, 0.0, GRAVITY),
        p: x.v,
    };
    (d, o.specific_force)
}

/// Flies the nominal controller with `truth_effects` added to the nominal model.
pub fn fly(truth_effects: &[Effect], f: &Flight) -> Recording {
    let nominal = nominal();
    let mut truth = nominal.clone();
    truth.effects = truth_effects.to_vec();
    let plant = Plant::new(&truth).expect("valid truth");
    let ctl = Controller::new(&nominal);
    let mut rng = Rng(0x9E37_79B9_7F4A_7C15 ^ f.seed.wrapping_mul(0x2545_F491_4F6C_DD1D));
    let (p0, yaw0) = reference(f, 0.0);
    let mut x = X {
        q: *UnitQuaternion::from_euler_angles(0.0, 0.0, yaw0).quaternion(),
        w: Vector3::zeros(),
        v: Vector3::zeros(),
        p: p0,
    };
    let hover = nominal.mass * GRAVITY / 4.0;
    let mut lag = MotorLag::new(&plant, 0.0, vec![hover; 4]);
    let mut rec = Recording {
        u: vec![Vec::new(); 4],
        pos: Some(Default::default()),
        vel: Some(Default::default()),
        vbat: Some(Vec::new()),
        w: Some(vec![Vec::new(); 4]),
        ..Default::default()
    };
    let dt0 = 1.0 / f.rate;
    let mut t = 0.0;
    let mut scratch = Vec::new();
    let gap_at = 0.4 * f.duration;
    let mut gap_done = false;
    while t < f.duration {
        lag.advance(t);
        let phi = lag.thrusts().to_vec();
        let dphi = lag.rates();
        let (_, sf) = deriv(&plant, &x, t, f, &phi, &dphi, &mut scratch);
        record(&mut rec, &mut rng, f, &plant, &x, t, sf, &phi);
        let att = UnitQuaternion::from_quaternion(x.q);
        let u = ctl.commands(f, t, &att, &x.w, &x.v, &x.p);
        for (col, &ui) in rec.u.iter_mut().zip(&u) {
            col.push(ui);
        }
        lag.command(t, u.iter().map(|&u| plant.desired_thrust(u)).collect());
        let mut h = dt0 * (1.0 + f.jitter * (2.0 * rng.next() - 1.0));
        if let (Some(g), false) = (f.gap, gap_done) {
            if t >= gap_at {
                h = g;
                gap_done = true;
            }
        }
        x = rk4(&plant, &x, t, h, f, &lag, &mut scratch);
        t += h;
    }
    rec
}

fn rk4(plant: &Plant, x: &X, t: f64, h: f64, f: &Flight, lag: &MotorLag, scratch: &mut Vec<f64>) -> X {
    let at = |dt: f64| {
        let mut l = lag.clone();
        l.advance(t + dt);
        (l.thrusts().to_vec(), l.rates())
    };
    // The command issued at t is pending until the lag advances: stage 1 must see it, or the
    // rotor acceleration of the previous command leaks into the step (an O(h/6) lag of Ω̇).
    let (p0, d0) = at(0.0);
    let (pm, dm) = at(0.5 * h);
    let (p1, d1) = at(h);
    let k1 = deriv(plant, x, t, f, &p0, &d0, scratch).0;
    let k2 = deriv(plant, &x.add(&k1, 0.5 * h), t + 0.5 * h, f, &pm, &dm, scratch).0;
    let k3 = deriv(plant, &x.add(&k2, 0.5 * h), t + 0.5 * h, f, &pm, &dm, scratch).0;
    let k4 = deriv(plant, &x.add(&k3, h), t + h, f, &p1, &d1, scratch).0;
    let mut n = x.add(&k1.add(&k2, 2.0).add(&k3, 2.0).add(&k4, 1.0), h / 6.0);
    n.q = n.q.normalize();
    n
}

#[allow(clippy::too_many_arguments)]
fn record(rec: &mut Recording, rng: &mut Rng, f: &Flight, plant: &Plant, x: &X, t: f64, sf: Vector3<f64>, phi: &[f64]) {
    rec.t.push(t);
    let acc = sf + plant.acc_offset;
    let gyro = x.w + plant.gyro_offset;
    for c in 0..3 {
        rec.acc[c].push(acc[c] + f.noise.acc * rng.gauss());
        rec.gyro[c].push(gyro[c] + f.noise.gyro * rng.gauss());
    }
    let qn = UnitQuaternion::from_quaternion(x.q)
        * UnitQuaternion::from_scaled_axis(Vector3::new(rng.gauss(), rng.gauss(), rng.gauss()) * 5e-4);
    for (c, v) in [qn.w, qn.i, qn.j, qn.k].into_iter().enumerate() {
        rec.q[c].push(v);
    }
    let (pos, vel) = (rec.pos.as_mut().unwrap(), rec.vel.as_mut().unwrap());
    for c in 0..3 {
        pos[c].push(x.p[c] + 0.002 * rng.gauss());
        vel[c].push(x.v[c] + 0.01 * rng.gauss());
    }
    rec.vbat.as_mut().unwrap().push(vbat(f, t));
    let (w, _) = speeds(phi, &vec![0.0; phi.len()]);
    for (i, wi) in w.iter().enumerate() {
        rec.w.as_mut().unwrap()[i].push(*wi);
    }
}

/// Flies and diagnoses.
pub fn run(truth: &[Effect], noise: Noise, seed: u64) -> Diagnosis {
    run_flight(truth, &Flight::new(noise, seed))
}

/// Flies `f` and diagnoses.
pub fn run_flight(truth: &[Effect], f: &Flight) -> Diagnosis {
    let rec = fly(truth, f);
    run_recording(&rec)
}

/// Diagnoses a recording against the nominal model.
pub fn run_recording(rec: &Recording) -> Diagnosis {
    let v = rec.vel.as_ref().unwrap();
    let vmax = (0..rec.len()).map(|k| (v[0][k].powi(2) + v[1][k].powi(2) + v[2][k].powi(2)).sqrt()).fold(0.0, f64::max);
    let zmin = rec.pos.as_ref().unwrap()[2].iter().copied().fold(f64::INFINITY, f64::min);
    let umax = rec.u.iter().flatten().copied().fold(f64::NEG_INFINITY, f64::max);
    let umin = rec.u.iter().flatten().copied().fold(f64::INFINITY, f64::min);
    eprintln!("flight: top speed {vmax:.2} m/s, lowest height {zmin:.3} m, commands [{umin:.3}, {umax:.3}]");
    let t = std::time::Instant::now();
    let d = diagnose(rec, &nominal(), &Options::default(), &mut NoProgress).expect("diagnosis runs");
    eprintln!("diagnosis of {} rows: {:.2} s", rec.len(), t.elapsed().as_secs_f64());
    print(&d);
    d
}

/// Prints a diagnosis compactly (visible with --nocapture).
pub fn print(d: &Diagnosis) {
    eprintln!("verdict {}", d.verdict.as_str());
    for c in &d.channels {
        eprintln!("  {:5} noise {:.4} before {:.4} after {:.4}", c.channel.name(), c.noise, c.rms_before, c.rms_after);
    }
    for f in &d.findings {
        eprintln!(
            "  FINDING {} {:?} ± {:?} explains {:.3} ch {:?} win {:?}",
            f.effect.id(),
            f.parameters,
            f.uncertainty,
            f.explains,
            f.channels,
            f.windows
        );
        eprintln!("    {}", f.summary);
    }
    for u in &d.unexplained {
        eprintln!("  UNEXPLAINED {:?} {:?} {}", u.channels, u.windows, u.summary);
    }
    for c in &d.confounded {
        eprintln!("  CONFOUNDED {:?}: {}", c.effects, c.summary);
    }
    for s in d.hypotheses.iter().take(6) {
        eprintln!(
            "  screen {:40} gain {:12.1} thr {:8.1} folds {} {:?}",
            s.label, s.gain, s.threshold, s.folds_improved, s.rejected
        );
    }
    for g in &d.located.groups {
        eprintln!("  located: {}", g.summary);
    }
    if let Some(r) = &d.resim {
        eprintln!("  resim nominal {:?}\n  resim corrected {:?}", r.nominal, r.corrected);
    }
    for n in &d.notes {
        eprintln!("  note: {n}");
    }
}

/// The finding of effect `id`, if any.
pub fn finding<'a>(d: &'a Diagnosis, id: &str) -> Option<&'a Finding> {
    d.findings.iter().find(|f| f.effect.id() == id)
}

/// A number parameter of a finding.
pub fn number(f: &Finding, name: &str) -> f64 {
    match &f.parameters[name] {
        ParamValue::Number(x) => *x,
        other => panic!("{name} is {other:?}"),
    }
}

/// An array parameter of a finding.
pub fn array(f: &Finding, name: &str) -> Vec<f64> {
    match &f.parameters[name] {
        ParamValue::Array(x) => x.clone(),
        other => panic!("{name} is {other:?}"),
    }
}
