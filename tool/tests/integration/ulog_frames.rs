//! PX4 → spec frame conversion on synthetic quaternions and vectors, and the ULog → recording
//! mapping (timestamps, interpolation, gaps, PWM ranges, nominal model) on synthetic logs.

use nalgebra::{Quaternion, Unit, UnitQuaternion, Vector3};
use rotormix::GRAVITY;
use rotormix_tool::ulog::frames::{frd_to_flu, ned_to_nwu, px4_attitude_to_spec};
use rotormix_tool::ulog::{self, Clock, ConvertOptions, MotorSource, Topic, ULogData};
use std::collections::BTreeMap;
use std::f64::consts::FRAC_PI_2;

fn close(a: Vector3<f64>, b: [f64; 3], tol: f64) {
    for i in 0..3 {
        assert!((a[i] - b[i]).abs() < tol, "{a:?} vs {b:?}");
    }
}

/// PX4's quaternion of a rotation by `angle` (rad) about `axis` (FRD/NED).
fn px4_rotation(axis: [f64; 3], angle: f64) -> UnitQuaternion<f64> {
    UnitQuaternion::from_axis_angle(&Unit::new_normalize(Vector3::from(axis)), angle)
}

fn rotate(q: UnitQuaternion<f64>, v: [f64; 3]) -> Vector3<f64> {
    q * Vector3::from(v)
}

fn spec(q: UnitQuaternion<f64>) -> UnitQuaternion<f64> {
    px4_attitude_to_spec(q.quaternion()).unwrap()
}

#[test]
fn identity_attitude_stays_identity() {
    let q = px4_attitude_to_spec(&Quaternion::new(1.0, 0.0, 0.0, 0.0)).unwrap();
    assert_eq!(q, UnitQuaternion::identity());
}

#[test]
fn yaw_90_nose_east() {
    // PX4: yaw +90° about NED down = nose east.
    let q_px4 = px4_rotation([0.0, 0.0, 1.0], FRAC_PI_2);
    close(rotate(q_px4, [1.0, 0.0, 0.0]), [0.0, 1.0, 0.0], 1e-12); // east in NED
    let q = spec(q_px4);
    // Spec (NWU): nose points east = −y; body left (FLU +y) points north.
    close(rotate(q, [1.0, 0.0, 0.0]), [0.0, -1.0, 0.0], 1e-12);
    close(rotate(q, [0.0, 1.0, 0.0]), [1.0, 0.0, 0.0], 1e-12);
    close(rotate(q, [0.0, 0.0, 1.0]), [0.0, 0.0, 1.0], 1e-12);
}

#[test]
fn roll_30_right_wing_down() {
    let a = 30f64.to_radians();
    let q = spec(px4_rotation([1.0, 0.0, 0.0], a));
    // The right wing (FLU −y) goes down, the left wing up.
    close(rotate(q, [0.0, -1.0, 0.0]), [0.0, -a.cos(), -a.sin()], 1e-12);
    close(rotate(q, [0.0, 1.0, 0.0]), [0.0, a.cos(), a.sin()], 1e-12);
}

#[test]
fn pitch_20_nose_up() {
    let a = 20f64.to_radians();
    let q = spec(px4_rotation([0.0, 1.0, 0.0], a));
    close(rotate(q, [1.0, 0.0, 0.0]), [a.cos(), 0.0, a.sin()], 1e-12);
}

#[test]
fn accelerometer_at_rest_reads_up_in_the_world_for_any_attitude() {
    for (axis, angle) in
        [([1.0, 0.0, 0.0], 0.4), ([0.0, 1.0, 0.0], -0.7), ([0.6, 0.0, 0.8], 2.0), ([0.0, 0.0, 1.0], 1.0)]
    {
        let q_px4 = px4_rotation(axis, angle);
        // PX4 accelerometer at rest: specific force = R^T (−g e_down) in FRD.
        let acc_frd = q_px4.inverse_transform_vector(&Vector3::new(0.0, 0.0, -GRAVITY));
        let acc = frd_to_flu(&acc_frd);
        close(spec(q_px4) * acc, [0.0, 0.0, GRAVITY], 1e-9);
        // World vectors: NED down is NWU −z.
        close(ned_to_nwu(&Vector3::z()), [0.0, 0.0, -1.0], 1e-15);
    }
}

fn topic(name: &str, cols: Vec<(&str, Vec<f64>)>) -> Topic {
    Topic { name: name.into(), multi_id: 0, fields: cols.into_iter().map(|(k, v)| (k.to_string(), v)).collect() }
}

/// A 2 s synthetic log: actuator_motors at 100 Hz, angular velocity and acceleration at 400 Hz
/// with timestamp_sample 3 ms before timestamp, attitude at 100 Hz (constant yaw 90°), local
/// position at 50 Hz.
fn synthetic() -> ULogData {
    let t0 = 10e6;
    let motors_t: Vec<f64> = (0..200).map(|k| t0 + k as f64 * 1e4).collect();
    let mut motors = vec![("timestamp", motors_t.clone())];
    let names = ["control[0]", "control[1]", "control[2]", "control[3]", "control[4]"];
    for (i, n) in names.iter().enumerate() {
        let v = if i < 4 {
            motors_t.iter().map(|t| 0.4 + 0.1 * i as f64 + 1e-8 * (t - t0)).collect()
        } else {
            vec![f64::NAN; 200]
        };
        motors.push((n, v));
    }
    let imu_ts: Vec<f64> = (0..820).map(|k| t0 - 5e3 + k as f64 * 2.5e3).collect();
    let sample: Vec<f64> = imu_ts.iter().map(|t| t - 3e3).collect();
    // gyro_frd(t) = (a t, b t, c t) with t in s: linear, so interpolation is exact.
    let s = |t: &f64| (t - t0) * 1e-6;
    let gyro = topic(
        "vehicle_angular_velocity",
        vec![
            ("timestamp", imu_ts.clone()),
            ("timestamp_sample", sample.clone()),
            ("xyz[0]", sample.iter().map(|t| 1.0 * s(t)).collect()),
            ("xyz[1]", sample.iter().map(|t| 2.0 * s(t)).collect()),
            ("xyz[2]", sample.iter().map(|t| 3.0 * s(t)).collect()),
        ],
    );
    let acc = topic(
        "vehicle_acceleration",
        vec![
            ("timestamp", imu_ts.clone()),
            ("timestamp_sample", sample.clone()),
            ("xyz[0]", vec![0.0; 820]),
            ("xyz[1]", vec![0.0; 820]),
            ("xyz[2]", vec![-GRAVITY; 820]),
        ],
    );
    let att_t: Vec<f64> = (0..210).map(|k| t0 - 5e4 + k as f64 * 1e4).collect();
    let q = px4_rotation([0.0, 0.0, 1.0], FRAC_PI_2);
    let q = [q.w, q.i, q.j, q.k];
    let att = topic(
        "vehicle_attitude",
        vec![
            ("timestamp", att_t.clone()),
            ("q[0]", vec![q[0]; 210]),
            ("q[1]", vec![q[1]; 210]),
            ("q[2]", vec![q[2]; 210]),
            ("q[3]", vec![q[3]; 210]),
        ],
    );
    let lp_t: Vec<f64> = (0..110).map(|k| t0 - 1e5 + k as f64 * 2e4).collect();
    let lp = topic(
        "vehicle_local_position",
        vec![
            ("timestamp", lp_t.clone()),
            ("x", lp_t.iter().map(s).collect()),
            ("y", vec![2.0; 110]),
            ("z", vec![-5.0; 110]),
            ("vx", vec![1.0; 110]),
            ("vy", vec![0.5; 110]),
            ("vz", vec![-0.25; 110]),
            ("xy_valid", vec![1.0; 110]),
            ("z_valid", vec![1.0; 110]),
            ("v_xy_valid", vec![1.0; 110]),
            ("v_z_valid", vec![1.0; 110]),
        ],
    );
    let mut d = ULogData::default();
    for t in [topic("actuator_motors", motors), gyro, acc, att, lp] {
        d.topics.insert(t.name.clone(), vec![t]);
    }
    d
}

#[test]
fn synthetic_log_maps_units_frames_and_sample_times() {
    let d = synthetic();
    let c = ulog::convert(&d, &ConvertOptions::default()).unwrap();
    let r = &c.recording;
    assert_eq!(r.len(), 200, "{:?}", c.notes);
    assert_eq!(r.u.len(), 4, "the NaN-only fifth channel is not a rotor");
    assert_eq!(c.command_range, (0.0, 1.0));
    assert!((r.t[1] - 0.01).abs() < 1e-12 && r.t[0] == 0.0);
    for k in [0, 57, 199] {
        let t = r.t[k];
        assert!((r.u[2][k] - (0.6 + 1e-2 * t)).abs() < 1e-12);
        // Gyro value at the motor time from timestamp_sample: FRD (t, 2t, 3t) -> FLU (t, -2t, -3t).
        close(Vector3::new(r.gyro[0][k], r.gyro[1][k], r.gyro[2][k]), [t, -2.0 * t, -3.0 * t], 1e-9);
        close(Vector3::new(r.acc[0][k], r.acc[1][k], r.acc[2][k]), [0.0, 0.0, GRAVITY], 1e-12);
        let q = UnitQuaternion::new_normalize(Quaternion::new(r.q[0][k], r.q[1][k], r.q[2][k], r.q[3][k]));
        close(rotate(q, [1.0, 0.0, 0.0]), [0.0, -1.0, 0.0], 1e-9);
        let pos = r.pos.as_ref().unwrap();
        // No land detector: height relative to the first sample (z = −5 NED throughout).
        close(Vector3::new(pos[0][k], pos[1][k], pos[2][k]), [t, -2.0, 0.0], 1e-9);
        let vel = r.vel.as_ref().unwrap();
        close(Vector3::new(vel[0][k], vel[1][k], vel[2][k]), [1.0, -0.5, 0.25], 1e-12);
    }
    assert!(r.vbat.is_none() && r.w.is_none());
    assert!(c.notes.iter().any(|n| n.contains("timestamp_sample")));
}

#[test]
fn gaps_drop_rows_instead_of_interpolating_across_them() {
    let mut d = synthetic();
    // Remove 100 ms of attitude samples in the middle.
    let att = &mut d.topics.get_mut("vehicle_attitude").unwrap()[0];
    let t = att.fields["timestamp"].clone();
    let keep: Vec<usize> = (0..t.len()).filter(|&k| !(t[k] > 10.5e6 && t[k] < 10.6e6)).collect();
    for col in att.fields.values_mut() {
        *col = keep.iter().map(|&k| col[k]).collect();
    }
    let c = ulog::convert(&d, &ConvertOptions::default()).unwrap();
    assert!(c.recording.len() < 195 && c.recording.len() > 180, "{}", c.recording.len());
    assert!(c.recording.t.windows(2).any(|w| w[1] - w[0] > 0.09));
    assert!(c.notes.iter().any(|n| n.contains("dropped")));
}

#[test]
fn uniform_clock_holds_commands() {
    let d = synthetic();
    let opts = ConvertOptions { clock: Clock::Uniform(250.0), ..ConvertOptions::default() };
    let r = ulog::convert(&d, &opts).unwrap().recording;
    assert!(r.len() > 490 && r.len() <= 500, "{}", r.len());
    // Zero-order hold: the command at t is the last one sent at or before t.
    for k in [3, 101, 400] {
        let t = r.t[k];
        let sent = (t / 0.01 + 1e-9).floor() * 0.01;
        assert!((r.u[0][k] - (0.4 + 1e-2 * sent)).abs() < 1e-9, "{t}");
    }
}

#[test]
fn pwm_outputs_use_the_parameter_range() {
    let mut d = synthetic();
    let t = d.topics["actuator_motors"][0].fields["timestamp"].clone();
    d.topics.remove("actuator_motors");
    let pwm = |v: f64| vec![v; t.len()];
    d.topics.insert(
        "actuator_outputs".into(),
        vec![topic(
            "actuator_outputs",
            vec![
                ("timestamp", t.clone()),
                ("output[0]", pwm(1500.0)),
                ("output[1]", pwm(1100.0)),
                ("output[2]", pwm(900.0)),
                ("output[3]", pwm(2000.0)),
            ],
        )],
    );
    d.params =
        BTreeMap::from([("PWM_MIN".into(), 1000.0), ("PWM_MAX".into(), 2000.0), ("PWM_MAIN_MIN2".into(), 1100.0)]);
    let c = ulog::convert(&d, &ConvertOptions { rotors: Some(4), ..ConvertOptions::default() }).unwrap();
    let u: Vec<f64> = c.recording.u.iter().map(|c| c[10]).collect();
    assert_eq!(u, vec![0.5, 0.0, 0.0, 1.0], "channel 2 has its own minimum; 900 µs (disarmed) clamps to 0");
    // Explicit channels in rotor order.
    let opts = ConvertOptions {
        motors: MotorSource::ActuatorOutputs { instance: 0, channels: Some(vec![3, 0]) },
        ..ConvertOptions::default()
    };
    let c = ulog::convert(&d, &opts).unwrap();
    assert_eq!(c.recording.u.iter().map(|c| c[0]).collect::<Vec<_>>(), vec![1.0, 0.5]);
    // PX4 >= 1.13 output functions: motor m on the channel whose PWM_MAIN_FUNCn = 100 + m.
    d.params.insert("PWM_MAIN_FUNC1".into(), 102.0);
    d.params.insert("PWM_MAIN_FUNC4".into(), 101.0);
    let c = ulog::convert(&d, &ConvertOptions::default()).unwrap();
    assert_eq!(c.recording.u.iter().map(|c| c[0]).collect::<Vec<_>>(), vec![1.0, 0.5]);
}

#[test]
fn missing_required_topics_are_named() {
    let mut d = synthetic();
    d.topics.remove("vehicle_attitude");
    let e = ulog::to_recording(&d).unwrap_err();
    assert!(e.message.contains("vehicle_attitude"), "{e}");
    let mut d = synthetic();
    d.topics.remove("actuator_motors");
    let e = ulog::to_recording(&d).unwrap_err();
    assert!(e.message.contains("actuator_outputs"), "{e}");
}

#[test]
fn nominal_model_from_control_allocation_parameters() {
    // A PX4 >= 1.13 quad X (the generic quadcopter's CA_ROTOR* values), FRD positions.
    let mut p = BTreeMap::new();
    let rotors = [(0.15, 0.25, 0.05), (-0.15, -0.25, 0.05), (0.15, -0.25, -0.05), (-0.15, 0.25, -0.05)];
    p.insert("CA_ROTOR_COUNT".to_string(), 4.0);
    for (i, (x, y, km)) in rotors.iter().enumerate() {
        p.insert(format!("CA_ROTOR{i}_PX"), *x);
        p.insert(format!("CA_ROTOR{i}_PY"), *y);
        p.insert(format!("CA_ROTOR{i}_KM"), *km);
    }
    p.insert("THR_MDL_FAC".into(), 0.3);
    p.insert("MPC_THR_HOVER".into(), 0.4);
    let opts = ulog::NominalOptions { mass: Some(1.2), ..Default::default() };
    let (m, assumed) = ulog::nominal_model_with(&p, &opts);
    let rs = match &m.geometry {
        rotormix_tool::model::Geometry::Rotors(r) => r.clone(),
        g => panic!("{g:?}"),
    };
    // FRD y → FLU −y; KM > 0 (counter-clockwise) → direction −1.
    assert_eq!(rs[0].position, [0.15, -0.25]);
    assert_eq!(rs[1].position, [-0.15, 0.25]);
    assert_eq!(rs.iter().map(|r| r.direction).collect::<Vec<_>>(), vec![-1.0, -1.0, 1.0, 1.0]);
    assert_eq!(m.motor.drag, rotormix_tool::model::DragSpec::Kappa(0.05));
    assert_eq!(m.mass, 1.2);
    // f(u) = F (0.3 u² + 0.7 u); at normalised thrust 0.4 the model's u gives m g / 4 per rotor.
    let f = m.motor.thrust;
    assert!((f[0] / f[1] - 0.3 / 0.7).abs() < 1e-12 && f[2] == 0.0);
    let fmax = f[0] + f[1];
    assert!((4.0 * fmax * 0.4 - 1.2 * GRAVITY).abs() < 1e-9);
    let all = assumed.join("\n");
    assert!(!all.contains("rotor positions: PX4 quad X") && !all.contains("mass 1 kg"), "{all}");
    assert!(all.contains("PX4's default CA_ROTORi_KM"), "{all}");
    assert!(all.contains("inertia"));
    // The yaw-torque sign: raising a counter-clockwise rotor's thrust yaws the body clockwise
    // (negative about FLU z), as the airframe's allocation says.
    let af = m.airframe().unwrap();
    let yaw = af.yaw_torque(&[1.0, 0.0, 0.0, 0.0], &[0.05; 4]);
    assert!(yaw < 0.0, "{yaw}");
    m.vehicle().unwrap();
}

#[test]
fn nominal_model_of_a_hexarotor_has_six_rotors() {
    // A hexarotor X in PX4's control-allocation parameters (FRD positions, KM signs alternating).
    let mut p = BTreeMap::new();
    let rotors = [
        (0.0, 0.275, -0.05),
        (0.0, -0.275, 0.05),
        (0.238, -0.1375, -0.05),
        (-0.238, 0.1375, 0.05),
        (0.238, 0.1375, 0.05),
        (-0.238, -0.1375, -0.05),
    ];
    p.insert("CA_ROTOR_COUNT".to_string(), 6.0);
    for (i, (x, y, km)) in rotors.iter().enumerate() {
        p.insert(format!("CA_ROTOR{i}_PX"), *x);
        p.insert(format!("CA_ROTOR{i}_PY"), *y);
        p.insert(format!("CA_ROTOR{i}_KM"), *km);
    }
    p.insert("MPC_THR_HOVER".into(), 0.35);
    let (m, assumed) = ulog::nominal_model(&p);
    assert_eq!(m.rotor_count(), 6);
    let rs = match &m.geometry {
        rotormix_tool::model::Geometry::Rotors(r) => r.clone(),
        g => panic!("{g:?}"),
    };
    assert_eq!(rs[2].position, [0.238, 0.1375]);
    assert_eq!(rs.iter().map(|r| r.direction).collect::<Vec<_>>(), vec![1.0, -1.0, 1.0, -1.0, -1.0, 1.0]);
    // Six rotors at normalised thrust 0.35 carry the weight.
    let f = m.motor.thrust;
    assert!((6.0 * (f[0] + f[1]) * 0.35 - m.mass * GRAVITY).abs() < 1e-9);
    assert!(!assumed.join("\n").contains("rotor positions:"), "{assumed:?}");
    m.validate().unwrap();
    // The model file reads back as the same six-rotor model.
    let text = rotormix_tool::model::file::to_toml_string(&m);
    assert_eq!(rotormix_tool::model::file::parse(&text, "hexa.toml").unwrap(), m);

    // Without positions (an older log with --rotors 6): a regular hexagon, said so.
    let opts = ulog::NominalOptions { rotors: Some(6), ..Default::default() };
    let (m, assumed) = ulog::nominal_model_with(&BTreeMap::new(), &opts);
    assert_eq!(m.rotor_count(), 6);
    let all = assumed.join("\n");
    assert!(all.contains("6 rotors evenly on a circle") && all.contains("directions: alternating"), "{all}");
    m.validate().unwrap();
}
