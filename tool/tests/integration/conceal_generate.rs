//! The blind generator (`rotormix_tool::conceal`): deterministic cases, the nominal model differs from
//! the truth exactly by the concealed effects, every effect of the catalogue can be concealed at
//! its documented magnitude, and the excitation flight excites each effect's regressor.
//! Run in release mode (a case takes about half a second there; a `battery_sag` case two).
use rotormix::GRAVITY;
use rotormix_tool::conceal::{
    generate, producible, read_answer, write_case, Case, ConcealError, ConcealSpec, Noise, Selection, ANSWER_FILE,
    LONG_FLIGHT_SECONDS, NOMINAL_FILE, RECORDING_FILE,
};
use rotormix_tool::model::{DragSpec, VehicleModel};
use rotormix_tool::physics::effects::{Effect, EffectKind};
use std::path::PathBuf;

fn case(effects: Selection, seed: u64, noise: Noise) -> Case {
    generate(&ConcealSpec::new(effects, seed, noise)).unwrap()
}

fn one(kind: EffectKind, seed: u64) -> Case {
    case(Selection::Effects(vec![kind]), seed, Noise::Clean)
}

fn temp_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("rotormix-conceal-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

fn within(x: f64, lo: f64, hi: f64) -> bool {
    x >= lo - 1e-12 && x <= hi + 1e-12
}

/// The magnitude of `e` lies in the range docs/conceal.md states, relative to the nominal `n`.
fn check_magnitude(e: &Effect, n: &VehicleModel, c: &Case) {
    let v = &c.answer.vehicle;
    let duration = c.answer.flight.duration;
    let ok = match e {
        Effect::RotorDrag { dx, dy, dz } => within(*dx, 0.3, 0.6) && within(*dy, 0.3, 0.6) && within(*dz, 0.0, 0.05),
        Effect::BodyDrag { cd } => within(*cd, 0.005, 0.01),
        Effect::MotorDelay { delay } => within(*delay, 0.005, 0.025),
        Effect::MotorAsymmetry { alpha_up, alpha_down } => {
            within(alpha_down / alpha_up, 1.5, 3.0) && within(*alpha_up, 0.7 * n.motor.alpha_up, n.motor.alpha_up)
        }
        Effect::RotorFitness { fitness } => {
            fitness.iter().filter(|&&g| g == 1.0).count() == 3 && fitness.iter().all(|&g| within(g, 0.85, 1.0))
        }
        Effect::RotorFault { rotor, onset, gamma } => {
            (1..=4).contains(rotor) && within(*onset, 0.25 * duration, 0.75 * duration) && within(*gamma, 0.75, 0.9)
        }
        Effect::BatterySag { v_ref, exponent } => *v_ref == n.motor.v_ref.unwrap() && within(*exponent, 1.3, 2.0),
        Effect::GroundEffect { rotor_radius } => {
            let l = v.arm_length;
            *rotor_radius == v.rotor_radius && within(*rotor_radius, 0.35 * l, 0.45 * l)
        }
        Effect::ComOffset { x, y } => within(x.hypot(*y), 0.005, 0.015),
        Effect::ExternalForce { force, windows } => {
            let f = force[0].hypot(force[1]) / (n.mass * GRAVITY);
            let w_ok = windows.as_ref().is_none_or(|w| w.iter().all(|w| w[0] >= 5.0 && w[1] <= duration - 5.0));
            within(f, 0.05, 0.15) && within(force[2].abs() / (n.mass * GRAVITY), 0.0, 0.02) && w_ok
        }
        Effect::Mass { mass } => within(mass / n.mass, 1.02, 1.15),
        Effect::Inertia { inertia } => {
            (0..3).all(|k| within((inertia[k] / n.inertia[k] - 1.0).abs(), 0.1, 0.3)) && inertia != &n.inertia
        }
        Effect::GyroBias { bias } => bias.iter().all(|b| within(b.abs(), 0.002, 0.02)),
        Effect::AccBias { bias } => bias.iter().all(|b| within(b.abs(), 0.05, 0.3)),
        Effect::RotorInertia { j_rotor } => within(*j_rotor, 1e-6, 7.5e-5),
        Effect::RotorMoment { kx, ky } => within(kx / n.mass, 3e-3, 8e-3) && within(ky / n.mass, 3e-3, 8e-3),
        // Never concealed: what the diagnosis writes for structure outside the catalogue.
        Effect::Discovered { .. } => false,
        Effect::ThrustCurve { thrust } => {
            // ±5–15 % at 20 % and at 100 % of the command range.
            let f = |k: &[f64; 3], u: f64| k[0] * u * u + k[1] * u + k[2];
            let (lo, hi) = (n.motor.u_min, n.motor.u_max);
            let u_lo = lo + 0.2 * (hi - lo);
            [u_lo, hi].iter().all(|&u| within((f(thrust, u) / f(&n.motor.thrust, u) - 1.0).abs(), 0.05, 0.15))
        }
        Effect::DragTorqueCurve { torque } => {
            let truth = VehicleModel { effects: vec![e.clone()], ..n.clone() }.effective().rotor_model().unwrap();
            let nominal = n.rotor_model().unwrap();
            let (lo, hi) = (n.motor.u_min, n.motor.u_max);
            let spread = |r: &rotormix::rotor::RotorModel<f64>| {
                let k = |u: f64| r.kappa(r.thrust(u));
                k(hi) / k(lo + 0.2 * (hi - lo)) - 1.0
            };
            let change = (spread(&truth) - spread(&nominal)).abs();
            matches!(truth.drag_torque_map(), rotormix::rotor::DragTorqueMap::Polynomial(_))
                && torque.iter().all(|k| k.is_finite())
                && within(change, 0.06, 0.2)
        }
    };
    assert!(ok, "{}: magnitude out of range: {e:?}", e.id());
}

/// The nominal model is the truth without its effects; each parameter-replacing effect changes the
/// value it replaces.
fn check_nominal(c: &Case) {
    assert!(c.nominal.effects.is_empty());
    assert_eq!(c.truth.nominal(), c.nominal);
    assert_eq!(c.answer.to_effects().unwrap(), c.truth.effects);
    let eff = c.truth.effective();
    for e in &c.truth.effects {
        let changed = match e {
            Effect::ThrustCurve { .. } => eff.motor.thrust != c.nominal.motor.thrust,
            Effect::DragTorqueCurve { torque } => c.nominal.motor.drag != DragSpec::Torque(*torque),
            Effect::MotorAsymmetry { .. } => eff.motor.alpha_up != c.nominal.motor.alpha_up,
            Effect::RotorFitness { .. } => eff.fitness() != c.nominal.fitness(),
            Effect::Mass { .. } => eff.mass != c.nominal.mass,
            Effect::Inertia { .. } => eff.inertia != c.nominal.inertia,
            _ => true,
        };
        assert!(changed, "{} does not change the truth", e.id());
    }
}

fn percentile(mut xs: Vec<f64>, p: f64) -> f64 {
    xs.sort_by(f64::total_cmp);
    xs[((xs.len() - 1) as f64 * p) as usize]
}

/// The flight excites what the concealed effects act through.
fn check_excitation(c: &Case) {
    let f = &c.answer.flight;
    let log = &c.log;
    // Speed in several body directions (rotor_drag, external_force vs. drag).
    assert!(f.max_body_speed[0] > 5.0 && f.max_body_speed[1] > 5.0, "body speeds {:?}", f.max_body_speed);
    // Yaw turns through more than 180° (external_force, acc_bias against body-fixed offsets).
    let yaw: Vec<f64> = log.iter().map(|r| r.reference.yaw).collect();
    let yaw_span = yaw.iter().cloned().fold(f64::MIN, f64::max) - yaw.iter().cloned().fold(f64::MAX, f64::min);
    assert!(yaw_span > std::f64::consts::PI, "yaw span {yaw_span}");
    // Body rates on every axis (inertia, rotor_inertia) and thrust levels across the range
    // (thrust_curve, drag_torque_curve, battery_sag).
    for k in 0..3 {
        let peak = log.iter().map(|r| r.rate[k].abs()).fold(0.0, f64::max);
        assert!(peak > 1.0, "axis {k} peak rate {peak}");
    }
    let collective: Vec<f64> = log.iter().map(|r| r.rotor_thrusts.iter().sum::<f64>()).collect();
    let hover = c.truth.effective().mass * GRAVITY;
    let (lo, hi) = (percentile(collective.clone(), 0.01), percentile(collective, 0.99));
    assert!(lo < 0.85 * hover && hi > 1.2 * hover, "collective thrust {lo:.2}..{hi:.2} N, hover {hover:.2} N");
    // Fast command changes (motor_delay, motor_asymmetry): commands move by over 15 % of the range
    // within 40 ms somewhere.
    let (u_min, u_max) = (c.nominal.motor.u_min, c.nominal.motor.u_max);
    let u = &c.recording.u[0];
    let jump = u.windows(11).map(|w| (w[10] - w[0]).abs()).fold(0.0, f64::max) / (u_max - u_min);
    assert!(jump > 0.15, "largest command change in 40 ms: {jump}");
    // A low hover between 1 and 3.5 rotor radii for at least 2 s (ground_effect).
    let r = c.answer.vehicle.rotor_radius;
    let low = log.iter().filter(|row| row.position.z > 0.9 * r && row.position.z < 3.5 * r).count();
    assert!(low as f64 / f.record_hz > 2.0, "{low} rows in the low hover (R = {r:.3} m)");
    assert!(f.min_height > 0.5 * r, "min height {} (R = {r})", f.min_height);
    // A hover (rotor_fitness, com_offset): the flight starts and ends with one.
    assert_eq!(f.segments.first().map(|s| s.name.as_str()), Some("hover"));
    for e in &c.truth.effects {
        match e {
            Effect::BodyDrag { .. } => assert!(f.max_speed > 10.0, "max speed {}", f.max_speed),
            Effect::BatterySag { v_ref, .. } => {
                assert!(f.duration >= LONG_FLIGHT_SECONDS);
                assert!(f.vbat[1] < 0.88 * f.vbat[0] && f.vbat[0] < *v_ref, "vbat {:?}", f.vbat);
            }
            Effect::RotorFault { onset, .. } => assert!(*onset > 5.0 && *onset < f.duration - 5.0),
            _ => {}
        }
    }
}

#[test]
fn every_effect_is_concealed_at_its_magnitude_and_excited() {
    assert_eq!(producible(), &EffectKind::CATALOGUE[..], "the simulator produces every effect of the catalogue");
    for (k, kind) in EffectKind::CATALOGUE.into_iter().enumerate() {
        let c = one(kind, 1000 + k as u64);
        println!("{kind}: {} s, vehicle {:.2} kg", c.answer.flight.duration, c.nominal.mass);
        assert_eq!(c.answer.kinds(), vec![kind]);
        assert_eq!(c.truth.effects.len(), 1);
        check_nominal(&c);
        check_magnitude(&c.truth.effects[0], &c.nominal, &c);
        check_excitation(&c);
        let f = &c.answer.flight;
        if kind != EffectKind::BatterySag {
            assert!(f.duration < 150.0, "{kind}: {} s", f.duration);
        }
        assert!((f.rows as f64 - f.duration * 250.0).abs() < 2.0);
    }
}

#[test]
fn same_seed_same_case_other_seed_other_case() {
    let a = case(Selection::Random, 7, Noise::Vibrating);
    let b = case(Selection::Random, 7, Noise::Vibrating);
    assert_eq!(a.recording, b.recording);
    assert_eq!(a.answer, b.answer);
    assert_eq!(a.nominal, b.nominal);
    assert_eq!(a.answer.effects.len(), 1, "a random case conceals one effect");
    let c = case(Selection::Random, 8, Noise::Vibrating);
    assert_ne!(a.recording.acc, c.recording.acc);
    assert_ne!(a.nominal, c.nominal);
}

#[test]
fn null_and_two_effect_cases() {
    let null = case(Selection::Null, 3, Noise::Clean);
    assert!(null.answer.is_null() && null.truth.effects.is_empty());
    assert_eq!(null.truth, null.nominal);
    check_excitation(&null);
    let pair = vec![EffectKind::RotorDrag, EffectKind::MotorDelay];
    let two = case(Selection::Effects(pair.clone()), 4, Noise::Vibrating);
    assert_eq!(two.answer.kinds(), pair);
    check_nominal(&two);
    for e in &two.truth.effects {
        check_magnitude(e, &two.nominal, &two);
    }
}

#[test]
fn noise_levels_differ_as_documented() {
    let rms_hover_noise = |c: &Case| {
        // Accelerometer and gyro minus truth in the first hover, per axis x.
        let rows: Vec<usize> = (0..c.log.len()).filter(|&i| c.log[i].t > 1.0 && c.log[i].t < 3.0).collect();
        let gyro: f64 = rows.iter().map(|&i| (c.recording.gyro[0][i] - c.log[i].rate.x).powi(2)).sum::<f64>();
        (gyro / rows.len() as f64).sqrt()
    };
    let clean = case(Selection::Effects(vec![EffectKind::Mass]), 5, Noise::Clean);
    let vibrating = case(Selection::Effects(vec![EffectKind::Mass]), 5, Noise::Vibrating);
    let (gc, gv) = (rms_hover_noise(&clean), rms_hover_noise(&vibrating));
    assert!((gc - 0.002).abs() < 0.0005 && (gv - 0.02).abs() < 0.005, "gyro noise {gc} {gv}");
    let acc_sd = |c: &Case| {
        let z: Vec<f64> =
            (0..c.log.len()).filter(|&i| c.log[i].t > 1.0 && c.log[i].t < 3.0).map(|i| c.recording.acc[2][i]).collect();
        let m = z.iter().sum::<f64>() / z.len() as f64;
        (z.iter().map(|x| (x - m).powi(2)).sum::<f64>() / z.len() as f64).sqrt()
    };
    assert!(acc_sd(&clean) < 0.05 && acc_sd(&vibrating) > 0.3, "{} {}", acc_sd(&clean), acc_sd(&vibrating));
    assert_eq!(clean.answer.noise, Noise::Clean);
}

fn close(a: &serde_json::Value, b: &serde_json::Value) -> bool {
    use serde_json::Value::{Array, Number, Object};
    match (a, b) {
        (Number(x), Number(y)) => {
            let (x, y) = (x.as_f64().unwrap(), y.as_f64().unwrap());
            (x - y).abs() <= 1e-12 * x.abs().max(y.abs()).max(1.0)
        }
        (Array(x), Array(y)) => x.len() == y.len() && x.iter().zip(y).all(|(x, y)| close(x, y)),
        (Object(x), Object(y)) => x.len() == y.len() && x.iter().all(|(k, v)| y.get(k).is_some_and(|w| close(v, w))),
        _ => a == b,
    }
}

#[test]
fn case_files_read_back_and_are_not_overwritten_without_force() {
    let c = case(Selection::Effects(vec![EffectKind::ExternalForce]), 11, Noise::Clean);
    let dir = temp_dir("files");
    write_case(&dir, &c, false).unwrap();
    let rec = rotormix_tool::recording::csv::read_for_model(&dir.join(RECORDING_FILE), &c.nominal).unwrap();
    assert_eq!(rec.len(), c.recording.len());
    assert!(rec.pos.is_some() && rec.vel.is_some() && rec.vbat.is_some() && rec.w.is_some());
    let nominal = rotormix_tool::model::file::read(&dir.join(NOMINAL_FILE)).unwrap();
    assert_eq!(nominal, c.nominal);
    assert!(nominal.effects.is_empty());
    let answer = read_answer(&dir.join(ANSWER_FILE)).unwrap();
    // serde_json parses floats to within an ulp; compare the JSON trees to 1e-12 relative.
    let tree = |a: &rotormix_tool::conceal::Answer| serde_json::from_str::<serde_json::Value>(&a.to_json()).unwrap();
    assert!(close(&tree(&answer), &tree(&c.answer)), "answer does not read back");
    assert_eq!(answer.kinds(), c.answer.kinds());
    // The recording and the model never name the concealed effect.
    for f in [RECORDING_FILE, NOMINAL_FILE] {
        let head: String = std::fs::read_to_string(dir.join(f)).unwrap().lines().take(30).collect();
        assert!(!head.contains("external_force") && !head.contains("effects"), "{f} leaks the answer");
    }
    match write_case(&dir, &c, false) {
        Err(e @ ConcealError::Exists(_)) => assert!(e.to_string().contains("--force")),
        other => panic!("expected a refusal, got {other:?}"),
    }
    write_case(&dir, &c, true).unwrap();
    let text = std::fs::read_to_string(dir.join(ANSWER_FILE)).unwrap();
    assert!(text.contains("\"format\": \"rotormix-conceal-answer/1\""));
    std::fs::write(dir.join(ANSWER_FILE), text.replace("conceal-answer/1", "conceal-answer/9")).unwrap();
    assert!(read_answer(&dir.join(ANSWER_FILE)).unwrap_err().to_string().contains("format"));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn selections_are_checked() {
    let s = |ids: &[&str]| Selection::parse(&ids.iter().map(|s| s.to_string()).collect::<Vec<_>>());
    assert_eq!(s(&[]).unwrap(), Selection::Random);
    assert_eq!(s(&["none"]).unwrap(), Selection::Null);
    assert_eq!(s(&["mass", "inertia"]).unwrap(), Selection::Effects(vec![EffectKind::Mass, EffectKind::Inertia]));
    let unknown = s(&["wind"]).unwrap_err().to_string();
    assert!(unknown.contains("wind") && EffectKind::CATALOGUE.iter().all(|k| unknown.contains(k.id())), "{unknown}");
    assert!(s(&["mass", "mass"]).unwrap_err().to_string().contains("more than once"));
    assert!(s(&["none", "mass"]).is_err());
    assert!("loud".parse::<Noise>().unwrap_err().contains("clean, vibrating"));
}
