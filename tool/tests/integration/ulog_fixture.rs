//! ULog parsing and conversion on the committed pyulog fixture (BSD-3-Clause, see
//! `tests/fixtures/ulog/`): a real CubeOrange (PX4 v1.11, standard VTOL) armed on the ground for
//! 6.5 s. It is a parser fixture, not flight physics: the checks are about layout, units and frames.

use nalgebra::{Quaternion, UnitQuaternion, Vector3};
use rotormix_tool::ulog::{self, Clock, ConvertOptions, MotorSource};
use std::path::PathBuf;

fn fixture() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/ulog/sample_log_small.ulg")
}

#[test]
fn reads_topics_instances_parameters_and_info() {
    let d = ulog::read(&fixture()).unwrap();
    assert_eq!(d.incomplete, None);
    assert_eq!(d.topics["actuator_outputs"].len(), 2, "two actuator_outputs instances");
    assert_eq!(d.topics["battery_status"].len(), 2, "two battery_status instances");
    assert_eq!(d.topic("sensor_combined", 0).unwrap().len(), 1298);
    assert_eq!(d.topic("vehicle_attitude", 0).unwrap().len(), 1298);
    assert_eq!(d.topic("actuator_outputs", 0).unwrap().len(), 65);
    assert_eq!(d.topic("actuator_outputs", 1).unwrap().len(), 65);
    assert!(d.topic("vehicle_local_position", 0).unwrap().len() > 600);
    assert!(!d.topics.contains_key("cpuload"), "read() keeps only the mapped topics");
    assert!(d.params.len() > 900, "{} parameters", d.params.len());
    assert_eq!(d.param("PWM_MIN"), Some(950.0));
    assert_eq!(d.param("PWM_MAX"), Some(2000.0));
    assert_eq!(d.param("SYS_AUTOSTART"), Some(13014.0));
    assert!((d.param("MPC_THR_HOVER").unwrap() - 0.45).abs() < 1e-6);
    assert_eq!(d.info.get("ver_hw").map(String::as_str), Some("CUBEPILOT_CUBEORANGE"));
    assert_eq!(d.info.get("sys_name").map(String::as_str), Some("PX4"));
    // Timestamps are µs since boot, increasing.
    let ts = d.topic("sensor_combined", 0).unwrap().field("timestamp").unwrap();
    assert!(ts.windows(2).all(|w| w[1] > w[0]));
    assert!(ts[0] > 1e7 && ts[ts.len() - 1] - ts[0] > 6e6);
}

#[test]
fn nested_types_and_padding() {
    let d = ulog::read_all(&fixture()).unwrap();
    let pst = d.topic("position_setpoint_triplet", 0).unwrap();
    assert!(pst.field("previous.x").is_some() && pst.field("current.lat").is_some());
    let tel = d.topic("telemetry_status", 0).unwrap();
    assert!(tel.field("heartbeats[0].timestamp").is_some());
    assert_eq!(d.topics["telemetry_status"].len(), 2);
    for t in d.topics.values().flatten() {
        assert!(t.fields.keys().all(|k| !k.contains("_padding")), "{}: padding field kept", t.name);
    }
    // A value that must decode exactly: the battery cell count.
    let b = d.topic("battery_status", 0).unwrap();
    assert!(b.field("cell_count").unwrap().iter().all(|&c| c == 6.0));
}

fn converted() -> ulog::Converted {
    let d = ulog::read(&fixture()).unwrap();
    let opts = ConvertOptions {
        clock: Clock::Uniform(100.0),
        // The standard VTOL's multicopter motors are main outputs 5-8 (900 µs when disarmed).
        motors: MotorSource::ActuatorOutputs { instance: 0, channels: Some(vec![4, 5, 6, 7]) },
        ..ConvertOptions::default()
    };
    ulog::convert(&d, &opts).unwrap()
}

#[test]
fn converts_to_the_spec_frames() {
    let c = converted();
    let r = &c.recording;
    for n in &c.notes {
        eprintln!("note: {n}");
    }
    eprintln!("{} rows, {:.2} s", r.len(), r.duration());
    assert!(r.len() > 500, "{} rows", r.len());
    assert!(r.duration() > 5.5 && r.duration() < 7.0, "{} s", r.duration());
    assert!(r.t.windows(2).all(|w| w[1] > w[0]));
    assert_eq!(c.command_range, (0.0, 1.0));
    assert_eq!(r.u.len(), 4);
    assert!(r.u.iter().flatten().all(|u| (0.0..=1.0).contains(u)));
    // Armed on the ground: some motor above idle at some point, all at 0 at the end (disarmed 900 µs).
    assert!(r.u.iter().flatten().any(|&u| u > 0.2));
    // At rest the accelerometer reads +g along body z (FLU), small x, y.
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
    let (ax, ay, az) = (mean(&r.acc[0]), mean(&r.acc[1]), mean(&r.acc[2]));
    eprintln!("mean acc FLU ({ax:.3}, {ay:.3}, {az:.3}) m/s^2");
    assert!(az > 9.3 && az < 10.2, "acc_z {az}");
    assert!(ax.abs() < 0.5 && ay.abs() < 0.5);
    // Attitude consistent with the accelerometer: R(q) acc points up in the world, on every row.
    let mut worst = 0.0f64;
    for k in 0..r.len() {
        let q = UnitQuaternion::new_normalize(Quaternion::new(r.q[0][k], r.q[1][k], r.q[2][k], r.q[3][k]));
        let w = q * Vector3::new(r.acc[0][k], r.acc[1][k], r.acc[2][k]);
        worst = worst.max((w.z / w.norm()).clamp(-1.0, 1.0).acos().to_degrees());
    }
    eprintln!("largest angle between R(q) acc and world up: {worst:.2} deg");
    assert!(worst < 5.0, "{worst} deg");
    // Gyro at rest: small.
    assert!(r.gyro.iter().flatten().all(|g| g.abs() < 0.2));
    // Battery (6S) and local position are optional channels, present here.
    let vb = r.vbat.as_ref().unwrap();
    let vbm = mean(&vb.iter().copied().filter(|v| v.is_finite()).collect::<Vec<_>>());
    assert!(vbm > 22.0 && vbm < 25.5, "vbat {vbm}");
    let pos = r.pos.as_ref().unwrap();
    assert!(pos[2].iter().filter(|z| z.is_finite()).all(|z| z.abs() < 2.0), "baro noise only");
    assert!(r.vel.is_some());
    assert!(r.w.is_none(), "no esc_status in this log");
}

#[test]
fn default_conversion_uses_the_motor_clock_and_says_what_it_assumed() {
    let d = ulog::read(&fixture()).unwrap();
    let c = ulog::convert(&d, &ConvertOptions::default()).unwrap();
    assert!(c.recording.len() >= 60 && c.recording.len() <= 66, "{} rows at 10 Hz", c.recording.len());
    let notes = c.notes.join("\n");
    assert!(notes.contains("rotor count: 4 assumed"), "{notes}");
    assert!(notes.contains("PWM_MIN/PWM_MAX"), "{notes}");
    assert!(notes.contains("sensor_combined"), "{notes}");
    // to_recording is the same conversion.
    let r = ulog::to_recording(&d).unwrap();
    assert_eq!(
        (r.t.clone(), r.u.clone(), r.gyro.clone()),
        (c.recording.t.clone(), c.recording.u.clone(), c.recording.gyro.clone())
    );
    assert_eq!(r.t[0], 0.0);
}

#[test]
fn nominal_model_from_the_fixture_lists_its_assumptions() {
    let d = ulog::read(&fixture()).unwrap();
    let (m, assumed) = ulog::nominal_model(&d.params);
    for a in &assumed {
        eprintln!("assumed: {a}");
    }
    assert_eq!(m.rotor_count(), 4);
    let all = assumed.join("\n");
    for what in ["rotor count", "rotor positions", "rotor directions", "mass", "inertia", "alpha_up"] {
        assert!(all.contains(what), "missing assumption about {what}: {all}");
    }
    // MPC_THR_HOVER = 0.45 and THR_MDL_FAC = 0: 4 · f(0.45) = m g.
    let f = m.motor.thrust;
    let hover = 0.45f64;
    let total = 4.0 * (f[0] * hover * hover + f[1] * hover + f[2]);
    assert!((total - m.mass * rotormix::GRAVITY).abs() < 1e-3 * m.mass, "{total}");
    m.vehicle().expect("the nominal model is a valid vehicle");
}

#[test]
fn refuses_what_is_not_a_ulog() {
    let dir = std::env::temp_dir().join(format!("rotormix-ulog-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let p = dir.join("not.ulg");
    std::fs::write(&p, b"this is not a ulog file at all, just text").unwrap();
    let e = ulog::read(&p).unwrap_err();
    assert!(e.message.contains("not.ulg"), "{e}");
    let e = ulog::read(&dir.join("missing.ulg")).unwrap_err();
    assert!(e.message.contains("no such file"), "{e}");
}
