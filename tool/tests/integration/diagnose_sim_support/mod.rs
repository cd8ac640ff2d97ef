//! Closed-loop flights of the real simulator (`rotormix_tool::sim::fly`, the paper's pipeline) with one
//! effect added to the truth, diagnosed against the nominal model.
#![allow(dead_code)]
use nalgebra::Vector3;
use rotormix_tool::diagnose::{diagnose, Diagnosis, Finding, NoProgress, Options};
use rotormix_tool::model::VehicleModel;
use rotormix_tool::physics::effects::Effect;
use rotormix_tool::sim::sensors::SensorNoise;
use rotormix_tool::sim::{fly, FlightConfig, Trajectory};
use std::f64::consts::FRAC_PI_2;

/// Sensor noise of a flight.
#[derive(Clone, Copy, Debug)]
pub struct Level {
    pub acc: f64,
    pub gyro: f64,
}

/// Low sensor noise.
pub const CLEAN: Level = Level { acc: 0.02, gyro: 0.002 };
/// A vibrating airframe.
pub const VIBRATING: Level = Level { acc: 0.4, gyro: 0.02 };

/// The nominal model: the paper's vehicle with a 3-cell pack's reference voltage.
pub fn nominal() -> VehicleModel {
    let mut m = VehicleModel::paper_reference();
    m.motor.v_ref = Some(12.6);
    m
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

/// Flies `truth` effects on the nominal vehicle along [`excitation`] at 500 Hz.
pub fn fly_truth(truth: &[Effect], level: Level, seed: u64, laps: usize) -> rotormix_tool::recording::Recording {
    let mut model = nominal();
    model.effects = truth.to_vec();
    let mut cfg = FlightConfig::new(model);
    cfg.timing.low_level_hz = 500.0;
    cfg.noise = SensorNoise { gyro: level.gyro, acc: level.acc, ..SensorNoise::default() };
    // A small pack so that one flight sweeps a good part of its voltage range.
    cfg.plant.battery.capacity_as = 1200.0 * laps as f64;
    cfg.seed = seed;
    let f = fly(&cfg, &excitation(laps)).expect("flight");
    let zmin = f.log.iter().map(|r| r.position.z).fold(f64::INFINITY, f64::min);
    eprintln!("flight: {} rows, lowest height {zmin:.3} m", f.recording.len());
    assert!(f.crash.is_none(), "crash: {:?}", f.crash);
    f.recording
}

/// Flies and diagnoses against the nominal model.
pub fn run(truth: &[Effect], level: Level, seed: u64, laps: usize) -> Diagnosis {
    let rec = fly_truth(truth, level, seed, laps);
    let t = std::time::Instant::now();
    let d = diagnose(&rec, &nominal(), &Options::default(), &mut NoProgress).expect("diagnosis runs");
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
        eprintln!("  FINDING {:?} explains {:.3}", f.effect, f.explains);
    }
    for u in &d.unexplained {
        eprintln!("  UNEXPLAINED {}", u.summary);
    }
    for c in &d.confounded {
        eprintln!("  CONFOUNDED {:?}", c.effects);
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
    for n in &d.notes {
        eprintln!("  note: {n}");
    }
}

/// Flies `truth` and checks that the diagnosis names it first, alone, with nothing unexplained,
/// and recovers its parameters within the tolerances of docs/diagnosis.md.
pub fn check(truth: &Effect, level: Level, seed: u64) {
    let d = run(std::slice::from_ref(truth), level, seed, 1);
    let id = truth.id();
    assert_eq!(d.verdict, rotormix_tool::diagnose::Verdict::Mismatch);
    let f = finding(&d, id).unwrap_or_else(|| panic!("{id} not found: {:?}", d.findings));
    assert_eq!(d.findings[0].effect.id(), id, "top finding");
    assert!(d.findings.len() <= 1, "spurious findings: {:?}", d.findings);
    assert!(d.unexplained.is_empty(), "unexplained left: {:?}", d.unexplained);
    if let Err(e) = within_tolerance(&f.effect, truth) {
        panic!("{id}: {e}");
    }
}

fn close(what: &str, got: f64, want: f64, rel: f64, abs: f64) -> Result<(), String> {
    let tol = (rel * want.abs()).max(abs);
    if (got - want).abs() <= tol {
        Ok(())
    } else {
        Err(format!("{what}: got {got}, want {want} ± {tol}"))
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

/// The finding of effect `id`.
pub fn finding<'a>(d: &'a Diagnosis, id: &str) -> Option<&'a Finding> {
    d.findings.iter().find(|f| f.effect.id() == id)
}
