//! Flights for the diagnosis tests and the helpers to diagnose and inspect them. A flight flies
//! the truth (the nominal model plus effects) on one of two closed loops around the simulated
//! vehicle ([`Simulator`], the one plant evaluation), the plant option [`Loop`]:
//!
//! * [`Loop::SysId`]: the simulated vehicle under a simple position/attitude/rate controller
//!   designed on the *nominal* model, through an excitation a system-identification flight would
//!   have (hover with yaw turns, a low hover near the ground, figure-eights at rising speed with
//!   continuous yaw, vertical bobbing, rate and thrust doublets, a slowly dropping battery given
//!   as the recorded voltage), sampled with jitter; the IMU is the plant's output plus white noise.
//! * [`Loop::Pipeline`]: the real simulator's closed loop ([`rotormix_tool::sim::fly`], the paper's
//!   pipeline, sensor noise fed back through the rate controller, the battery model) along
//!   [`excitation`], at 500 Hz.
#![allow(dead_code)]

use nalgebra::{Matrix3, Matrix4, UnitQuaternion, Vector3, Vector4};
use rotormix::GRAVITY;
use rotormix_tool::diagnose::{diagnose, Diagnosis, Finding, NoProgress, Options, Verdict};
use rotormix_tool::model::VehicleModel;
use rotormix_tool::physics::effects::{Effect, ParamValue};
use rotormix_tool::recording::Recording;
use rotormix_tool::sim::sensors::SensorNoise;
use rotormix_tool::sim::{FlightConfig, PlantOptions, SimState, Simulator, Trajectory};
use std::f64::consts::FRAC_PI_2;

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

/// The closed loop a flight is flown on.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Loop {
    /// The system-identification flight of [`Flight::plan`] under the nominal controller.
    SysId,
    /// The simulator's closed loop along [`excitation`] repeated `laps` times.
    Pipeline {
        /// Repetitions of the excitation (one lap ≈ 27 s).
        laps: usize,
    },
}

/// What a [`Loop::SysId`] flight flies.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Plan {
    /// The system-identification flight (see the module docs).
    SysId,
    /// A still hover at 1.5 m, nothing else.
    Hover,
    /// Accelerate along world x to 4 m/s and hold it: one straight leg, no yaw, no doublets.
    StraightLeg,
}

/// Flight settings (all but `closed_loop`, `seed` and `noise` apply to [`Loop::SysId`] only).
#[derive(Clone, Debug)]
pub struct Flight {
    /// The closed loop.
    pub closed_loop: Loop,
    /// The manoeuvres flown.
    pub plan: Plan,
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
}

impl Flight {
    /// A 60 s system-identification flight at 250 Hz.
    pub fn new(noise: Noise, seed: u64) -> Flight {
        Flight {
            closed_loop: Loop::SysId,
            plan: Plan::SysId,
            duration: 60.0,
            rate: 250.0,
            jitter: 0.15,
            gap: Some(0.04),
            seed,
            noise,
            amplitude: 6.0,
        }
    }

    /// `laps` laps of [`excitation`] on the simulator's closed loop.
    pub fn pipeline(noise: Noise, seed: u64, laps: usize) -> Flight {
        Flight { closed_loop: Loop::Pipeline { laps }, ..Flight::new(noise, seed) }
    }

    /// The nominal model: the paper's reference quadrotor with a 16.8 V battery reference for the
    /// system-identification flights, a 3-cell pack's 12.6 V for the simulator's closed loop.
    pub fn nominal(&self) -> VehicleModel {
        let mut m = VehicleModel::paper_reference();
        m.motor.v_ref = Some(match self.closed_loop {
            Loop::SysId => 16.8,
            Loop::Pipeline { .. } => 12.6,
        });
        m
    }
}

/// The nominal model of the system-identification flights.
pub fn nominal() -> VehicleModel {
    Flight::new(CLEAN, 0).nominal()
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
fn doublets(t: f64) -> (Vector3<f64>, f64) {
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
    rotor: rotormix::rotor::RotorModel<f64>,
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
            rotor: m.rotor_model().expect("valid rotor model"),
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
        let (exc, dthrust) = if f.plan == Plan::SysId { doublets(t) } else { (Vector3::zeros(), 0.0) };
        let w_des = -e_r * 8.0 + exc;
        let j = self.inertia;
        let gain = Vector3::new(25.0, 25.0, 10.0);
        let eta = j.component_mul(&(w_des - w).component_mul(&gain)) + w.cross(&j.component_mul(w));
        let thrust = self.mass * acc.dot(&(r * Vector3::z())) * (1.0 + dthrust);
        let fr = self.alloc_inv * Vector4::new(eta.x, eta.y, eta.z, thrust);
        let rotor = &self.rotor;
        (0..4).map(|i| rotor.command(fr[i].clamp(rotor.thrust_min(), rotor.thrust_max()))).collect()
    }
}

/// Rotor thrust coefficient of the system-identification vehicle, N/(rad/s)² (rotor speeds).
const KF: f64 = 3.4e-6;

fn vbat(f: &Flight, t: f64) -> f64 {
    16.8 - 2.0 * t / f.duration
}

/// Flies `truth` effects on the nominal vehicle on `f`'s closed loop.
pub fn fly(truth: &[Effect], f: &Flight) -> Recording {
    let mut model = f.nominal();
    model.effects = truth.to_vec();
    let mut rec = match f.closed_loop {
        Loop::SysId => fly_sysid(&model, f),
        Loop::Pipeline { laps } => fly_pipeline(model, f, laps),
    };
    rec.shrink_to_fit();
    rec
}

fn fly_sysid(truth: &VehicleModel, f: &Flight) -> Recording {
    let nominal = f.nominal();
    let ctl = Controller::new(&nominal);
    let mut rng = Rng(0x9E37_79B9_7F4A_7C15 ^ f.seed.wrapping_mul(0x2545_F491_4F6C_DD1D));
    let (p0, yaw0) = reference(f, 0.0);
    // Every rotor at the nominal hover thrust times its fitness, held until the first command acts.
    let hover = nominal.mass * GRAVITY / 4.0;
    let lag0: Vec<f64> = truth.effective().fitness().iter().map(|g| g * hover).collect();
    // No floor: the low hover of a heavier truth may sag below z = 0.
    let options = PlantOptions { k_f: KF, solid_ground: false, ..PlantOptions::default() };
    let mut sim = Simulator::new(truth, options, SimState::at_rest(p0, yaw0, lag0.clone())).expect("valid truth");
    sim.set_motors(sim.plant().motor_lag(lag0));
    let (gyro_offset, acc_offset) = (sim.plant().gyro_offset(), sim.plant().acc_offset());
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
    let gap_at = 0.4 * f.duration;
    let mut gap_done = false;
    while t < f.duration {
        sim.set_vbat(Some(vbat(f, t)));
        let out = sim.outputs();
        let x = sim.state().clone();
        rec.t.push(t);
        let acc = out.specific_force + acc_offset;
        let gyro = x.rate + gyro_offset;
        for c in 0..3 {
            rec.acc[c].push(acc[c] + f.noise.acc * rng.gauss());
            rec.gyro[c].push(gyro[c] + f.noise.gyro * rng.gauss());
        }
        let qn =
            x.attitude * UnitQuaternion::from_scaled_axis(Vector3::new(rng.gauss(), rng.gauss(), rng.gauss()) * 5e-4);
        for (c, v) in [qn.w, qn.i, qn.j, qn.k].into_iter().enumerate() {
            rec.q[c].push(v);
        }
        let (pos, vel) = (rec.pos.as_mut().unwrap(), rec.vel.as_mut().unwrap());
        for c in 0..3 {
            pos[c].push(x.position[c] + 0.002 * rng.gauss());
            vel[c].push(x.velocity[c] + 0.01 * rng.gauss());
        }
        rec.vbat.as_mut().unwrap().push(vbat(f, t));
        for (col, w) in rec.w.as_mut().unwrap().iter_mut().zip(&out.rotor_speeds) {
            col.push(*w);
        }
        let u = ctl.commands(f, t, &x.attitude, &x.rate, &x.velocity, &x.position);
        for (col, &ui) in rec.u.iter_mut().zip(&u) {
            col.push(ui);
        }
        sim.command(&u);
        let mut h = dt0 * (1.0 + f.jitter * (2.0 * rng.next() - 1.0));
        if let (Some(g), false) = (f.gap, gap_done) {
            if t >= gap_at {
                h = g;
                gap_done = true;
            }
        }
        // Steps of at most 1 ms, each with the battery voltage of its midpoint.
        let n = (h / 1e-3).ceil();
        for j in 0..n as usize {
            sim.set_vbat(Some(vbat(f, t + (j as f64 + 0.5) * h / n)));
            sim.step(h / n);
        }
        t += h;
    }
    rec
}

/// The excitation: hover with yaw turns, dashes in several body directions, vertical bobbing, a
/// low hover at 0.15 m, repeated `laps` times (one lap ≈ 27 s).
pub fn excitation(laps: usize) -> Trajectory {
    let h = 2.0;
    let mut tr = Trajectory::hover(Vector3::new(0.0, 0.0, h), 0.0, 1.5);
    for lap in 0..laps {
        let yaw0 = lap as f64 * 0.7;
        let p = |x: f64, y: f64, z: f64| Vector3::new(x, y, z);
        tr = tr
            .move_to(p(0.0, 0.0, h), yaw0 + FRAC_PI_2, 1.0)
            .move_to(p(0.0, 0.0, h), yaw0 - FRAC_PI_2, 1.4)
            .move_to(p(0.0, 0.0, h), yaw0, 1.0)
            .dash(Vector3::new(4.0, 0.0, 0.0), 1.0, 0.8)
            .dash(Vector3::new(-4.0, 0.0, 0.0), 1.0, 0.8)
            .move_to(p(0.0, 0.0, h), yaw0 + 0.8, 0.8)
            .dash(Vector3::new(0.0, 4.0, 0.0), 1.0, 0.8)
            .dash(Vector3::new(0.0, -4.0, 0.0), 1.0, 0.8)
            .dash(Vector3::new(2.8, 2.8, 0.0), 1.0, 0.5)
            .dash(Vector3::new(-2.8, -2.8, 0.0), 1.0, 0.5)
            .move_to(p(0.0, 0.0, h + 0.6), yaw0, 1.2)
            .move_to(p(0.0, 0.0, h - 0.5), yaw0, 1.4)
            .move_to(p(0.0, 0.0, h + 0.4), yaw0, 1.2)
            .move_to(p(0.0, 0.0, h), yaw0, 1.0)
            .move_to(p(0.0, 0.0, 0.15), yaw0, 2.0)
            .hold(1.5)
            .move_to(p(0.0, 0.0, 0.3), yaw0 + 0.5, 0.8)
            .move_to(p(0.0, 0.0, 0.15), yaw0, 0.8)
            .move_to(p(0.0, 0.0, h), yaw0, 2.0)
            .hold(0.5);
    }
    tr
}

fn fly_pipeline(model: VehicleModel, f: &Flight, laps: usize) -> Recording {
    let mut cfg = FlightConfig::new(model);
    cfg.timing.low_level_hz = 500.0;
    cfg.noise = SensorNoise { gyro: f.noise.gyro, acc: f.noise.acc, ..SensorNoise::default() };
    // A small pack so that one flight sweeps a good part of its voltage range.
    cfg.plant.battery.capacity_as = 1200.0 * laps as f64;
    cfg.seed = f.seed;
    let flight = rotormix_tool::sim::fly(&cfg, &excitation(laps)).expect("flight");
    let zmin = flight.log.iter().map(|r| r.position.z).fold(f64::INFINITY, f64::min);
    eprintln!("flight: {} rows, lowest height {zmin:.3} m", flight.recording.len());
    assert!(flight.crash.is_none(), "crash: {:?}", flight.crash);
    flight.recording
}

/// Flies and diagnoses a system-identification flight.
pub fn run(truth: &[Effect], noise: Noise, seed: u64) -> Diagnosis {
    run_flight(truth, &Flight::new(noise, seed))
}

/// Flies `f` and diagnoses.
pub fn run_flight(truth: &[Effect], f: &Flight) -> Diagnosis {
    let rec = fly(truth, f);
    run_recording(&rec, f)
}

/// Diagnoses a recording of flight `f` against its nominal model.
pub fn run_recording(rec: &Recording, f: &Flight) -> Diagnosis {
    let v = rec.vel.as_ref().unwrap();
    let vmax = (0..rec.len()).map(|k| (v[0][k].powi(2) + v[1][k].powi(2) + v[2][k].powi(2)).sqrt()).fold(0.0, f64::max);
    let zmin = rec.pos.as_ref().unwrap()[2].iter().copied().fold(f64::INFINITY, f64::min);
    let umax = rec.u.iter().flatten().copied().fold(f64::NEG_INFINITY, f64::max);
    let umin = rec.u.iter().flatten().copied().fold(f64::INFINITY, f64::min);
    eprintln!("flight: top speed {vmax:.2} m/s, lowest height {zmin:.3} m, commands [{umin:.3}, {umax:.3}]");
    let t = std::time::Instant::now();
    let d = diagnose(rec, &f.nominal(), &Options::default(), &mut NoProgress).expect("diagnosis runs");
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
    for x in &d.discovered {
        eprintln!("  DISCOVERED {}", x.summary);
    }
    for c in &d.confounded {
        eprintln!("  CONFOUNDED {:?}: {}", c.effects, c.summary);
    }
    for s in d.hypotheses.iter().take(6) {
        eprintln!(
            "  screen {:40} gain {:12.1} thr {:8.1} folds {} {:?} {:?}",
            s.label,
            s.gain,
            s.threshold,
            s.folds_improved,
            s.fold_gains.iter().map(|g| g.round()).collect::<Vec<_>>(),
            s.rejected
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

/// The finding of effect `id`, which the diagnosis names first and alone, with nothing left
/// unexplained (panics otherwise).
pub fn named<'a>(d: &'a Diagnosis, id: &str) -> &'a Finding {
    assert_eq!(d.verdict, Verdict::Mismatch);
    let f = finding(d, id).unwrap_or_else(|| panic!("{id} not found: {:?}", d.findings));
    assert_eq!(d.findings[0].effect.id(), id, "top finding");
    assert!(d.findings.len() <= 1, "spurious findings: {:?}", d.findings);
    assert!(d.unexplained.is_empty(), "unexplained left: {:?}", d.unexplained);
    f
}

/// Flies `truth` on `f` and checks that the diagnosis names it first, alone, with nothing
/// unexplained, and recovers its parameters within the tolerances of docs/diagnosis.md.
pub fn check(truth: &Effect, f: &Flight) {
    let d = run_flight(std::slice::from_ref(truth), f);
    let id = truth.id();
    if let Err(e) = within_tolerance(&named(&d, id).effect, truth) {
        panic!("{id}: {e}");
    }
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

/// `got` within max(`rel` |want|, `abs`) of `want`.
pub fn close(what: &str, got: f64, want: f64, rel: f64, abs: f64) -> Result<(), String> {
    let tol = (rel * want.abs()).max(abs);
    if (got - want).abs() <= tol {
        Ok(())
    } else {
        Err(format!("{what}: got {got}, want {want} ± {tol}"))
    }
}

/// [`close`], or panic.
pub fn assert_close(what: &str, got: f64, want: f64, rel: f64, abs: f64) {
    if let Err(e) = close(what, got, want, rel, abs) {
        panic!("{e}");
    }
}

/// The tolerances of docs/diagnosis.md (recovery table).
pub fn within_tolerance(got: &Effect, want: &Effect) -> Result<(), String> {
    use rotormix::rotor::Quadratic;
    match (got, want) {
        (Effect::RotorDrag { dx, dy, dz }, Effect::RotorDrag { dx: a, dy: b, dz: c }) => {
            close("dx", *dx, *a, 0.2, 0.0)?;
            close("dy", *dy, *b, 0.2, 0.0)?;
            close("dz", *dz, *c, 0.0, 0.05)
        }
        (Effect::BodyDrag { cd }, Effect::BodyDrag { cd: c }) => close("cd", *cd, *c, 0.2, 0.0),
        (Effect::DragTorqueCurve { torque: g }, Effect::DragTorqueCurve { torque: w }) => {
            for u in [-0.3, 0.0, 0.3] {
                close("dtau/du", 2.0 * g[0] * u + g[1], 2.0 * w[0] * u + w[1], 0.1, 0.0)?;
            }
            Ok(())
        }
        (Effect::ThrustCurve { thrust: g }, Effect::ThrustCurve { thrust: w }) => {
            let (g, w) = (Quadratic::new(g[0], g[1], g[2]), Quadratic::new(w[0], w[1], w[2]));
            for k in 0..=8 {
                let u = -0.4 + 0.1 * k as f64;
                close("f(u)", g.eval(u), w.eval(u), 0.02, 0.0)?;
            }
            Ok(())
        }
        (
            Effect::MotorAsymmetry { alpha_up: u, alpha_down: d },
            Effect::MotorAsymmetry { alpha_up: a, alpha_down: b },
        ) => {
            close("alpha_up", *u, *a, 0.25, 0.0)?;
            close("alpha_down", *d, *b, 0.25, 0.0)
        }
        (Effect::MotorDelay { delay: g }, Effect::MotorDelay { delay: w }) => close("delay", *g, *w, 0.3, 0.003),
        (Effect::RotorFitness { fitness: g }, Effect::RotorFitness { fitness: w }) => {
            g.iter().zip(w).try_for_each(|(a, b)| close("gamma", *a, *b, 0.0, 0.03))
        }
        (Effect::RotorFault { rotor, onset, gamma }, Effect::RotorFault { rotor: r, onset: o, gamma: g }) => {
            if rotor != r {
                return Err(format!("rotor {rotor}, want {r}"));
            }
            close("onset", *onset, *o, 0.0, 1.0)?;
            close("gamma", *gamma, *g, 0.0, 0.03)
        }
        (Effect::BatterySag { exponent, .. }, Effect::BatterySag { exponent: e, .. }) => {
            close("exponent", *exponent, *e, 0.15, 0.0)
        }
        (Effect::GroundEffect { rotor_radius: g }, Effect::GroundEffect { rotor_radius: w }) => {
            close("rotor_radius", *g, *w, 0.2, 0.0)
        }
        (Effect::ComOffset { x, y }, Effect::ComOffset { x: a, y: b }) => {
            close("x", *x, *a, 0.2, 0.001)?;
            close("y", *y, *b, 0.2, 0.001)
        }
        (Effect::ExternalForce { force: g, .. }, Effect::ExternalForce { force: w, .. }) => {
            g.iter().zip(w).try_for_each(|(a, b)| close("force", *a, *b, 0.2, 0.03))
        }
        (Effect::Mass { mass: g }, Effect::Mass { mass: w }) => close("mass", *g, *w, 0.03, 0.0),
        (Effect::Inertia { inertia: g }, Effect::Inertia { inertia: w }) => {
            g.iter().zip(w).try_for_each(|(a, b)| close("inertia", *a, *b, 0.15, 0.0))
        }
        (Effect::GyroBias { bias: g }, Effect::GyroBias { bias: w }) => {
            g.iter().zip(w).try_for_each(|(a, b)| close("gyro bias", *a, *b, 0.2, 0.002))
        }
        (Effect::AccBias { bias: g }, Effect::AccBias { bias: w }) => {
            g.iter().zip(w).try_for_each(|(a, b)| close("acc bias", *a, *b, 0.0, 0.03))
        }
        (Effect::RotorInertia { j_rotor: g }, Effect::RotorInertia { j_rotor: w }) => {
            close("j_rotor", *g, *w, 0.25, 0.0)
        }
        (Effect::RotorMoment { kx, ky }, Effect::RotorMoment { kx: a, ky: b }) => {
            close("kx", *kx, *a, 0.25, 0.0)?;
            close("ky", *ky, *b, 0.25, 0.0)
        }
        _ => Err(format!("{} is not {}", got.id(), want.id())),
    }
}
