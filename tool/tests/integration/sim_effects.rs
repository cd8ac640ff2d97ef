//! Each `[effects.*]` table changes the simulated dynamics exactly as its formula in the spec says.
use approx::assert_relative_eq;
use nalgebra::Vector3;
use rotormix::rotor::Quadratic;
use rotormix::GRAVITY;
use rotormix_tool::model::VehicleModel;
use rotormix_tool::physics::effects::{ground_effect_factor, Effect};
use rotormix_tool::sim::sensors::SensorNoise;
use rotormix_tool::sim::{fly, FlightConfig, PlantOptions, SimOutputs, SimState, Simulator, Trajectory};

const DIRS: [f64; 4] = [1.0, -1.0, 1.0, -1.0];

fn hover_thrust() -> f64 {
    0.503 * GRAVITY / 4.0
}

fn model(effects: Vec<Effect>) -> VehicleModel {
    VehicleModel { effects, ..VehicleModel::paper_reference() }
}

/// A plant with `effects`, its lag states at `thrusts` and commands holding them there.
fn plant(effects: Vec<Effect>, thrusts: [f64; 4], edit: impl FnOnce(&mut SimState)) -> Simulator {
    let m = model(effects);
    let mut s = SimState::at_rest(Vector3::new(0.0, 0.0, 100.0), 0.0, thrusts.to_vec());
    edit(&mut s);
    let mut p = Simulator::new(&m, PlantOptions::default(), s).unwrap();
    let rotor = m.effective().rotor_model().unwrap();
    let fit = m.effective().fitness();
    let u: Vec<f64> = (0..4).map(|i| rotor.command(thrusts[i] / fit[i])).collect();
    p.command(&u);
    p
}

fn outputs(
    effects: Vec<Effect>,
    thrusts: [f64; 4],
    edit: impl FnOnce(&mut SimState) + Clone,
) -> (SimOutputs, SimOutputs) {
    (plant(effects, thrusts, edit.clone()).outputs(), plant(vec![], thrusts, edit).outputs())
}

fn run(p: &mut Simulator, seconds: f64) {
    for _ in 0..(seconds / 1e-3).round() as usize {
        p.step(1e-3);
    }
}

fn f(u: f64) -> f64 {
    Quadratic::new(0.5, 1.1, 1.2).eval(u)
}

#[test]
fn rotor_drag_is_minus_r_d_rt_v() {
    let e = Effect::RotorDrag { dx: 0.4, dy: 0.3, dz: 0.1 };
    let (w, wo) = outputs(vec![e], [hover_thrust(); 4], |s| {
        s.attitude = nalgebra::UnitQuaternion::from_euler_angles(0.0, 0.0, core::f64::consts::FRAC_PI_2);
        s.velocity = Vector3::new(2.0, 0.0, 1.0);
    });
    // Body velocity (0, -2, 1): a_drag,body = -(0, 0.3·(-2), 0.1·1).
    assert_relative_eq!(w.specific_force - wo.specific_force, Vector3::new(0.0, 0.6, -0.1), epsilon = 1e-12);
}

#[test]
fn body_drag_is_quadratic_in_speed() {
    let (w, wo) =
        outputs(vec![Effect::BodyDrag { cd: 0.01 }], [hover_thrust(); 4], |s| s.velocity = Vector3::new(3.0, 0.0, 0.0));
    assert_relative_eq!((w.specific_force - wo.specific_force).x, -0.01 * 9.0 / 0.503, epsilon = 1e-12);
}

#[test]
fn drag_torque_curve_replaces_tau_of_u() {
    let tau = [0.012, 0.02, 0.02];
    let thrusts = [1.5, 1.0, 1.5, 1.0];
    let (w, wo) = outputs(vec![Effect::DragTorqueCurve { torque: tau }], thrusts, |_| {});
    let rotor = VehicleModel::paper_reference().rotor_model().unwrap();
    let q = Quadratic::from_array(tau);
    let yaw: f64 = (0..4).map(|i| DIRS[i] * q.eval(rotor.command(thrusts[i]))).sum();
    assert_relative_eq!(w.angular_acceleration.z, yaw / 4.0e-3, max_relative = 1e-9);
    assert!((w.angular_acceleration.z - wo.angular_acceleration.z).abs() > 0.1);
}

#[test]
fn thrust_curve_replaces_f_of_u() {
    let e = Effect::ThrustCurve { thrust: [0.4, 1.0, 1.25] };
    let mut p = plant(vec![], [f(0.2); 4], |_| {});
    let m = model(vec![e]);
    let mut q = Simulator::new(&m, PlantOptions::default(), p.state().clone()).unwrap();
    q.command(&[0.2; 4]);
    p.command(&[0.2; 4]);
    run(&mut q, 0.5);
    run(&mut p, 0.5);
    let target = Quadratic::new(0.4, 1.0, 1.25).eval(0.2);
    assert_relative_eq!(q.outputs().rotor_thrusts[0], target, epsilon = 1e-6);
    assert_relative_eq!(p.outputs().rotor_thrusts[0], f(0.2), epsilon = 1e-6);
}

#[test]
fn motor_asymmetry_sets_the_up_and_down_time_constants() {
    let e = Effect::MotorAsymmetry { alpha_up: 0.02, alpha_down: 0.05 };
    let mut p = plant(vec![e.clone()], [f(0.0); 4], |_| {});
    p.command(&[0.5; 4]);
    run(&mut p, 0.02);
    let up = p.outputs().rotor_thrusts[0];
    assert_relative_eq!(up, f(0.5) - (f(0.5) - f(0.0)) * (-1.0f64).exp(), epsilon = 1e-6);
    let mut p = plant(vec![e], [f(0.5); 4], |_| {});
    p.command(&[0.0; 4]);
    run(&mut p, 0.05);
    let down = p.outputs().rotor_thrusts[1];
    assert_relative_eq!(down, f(0.0) + (f(0.5) - f(0.0)) * (-1.0f64).exp(), epsilon = 1e-6);
}

#[test]
fn motor_delay_holds_the_old_command_for_the_delay() {
    let mut p = plant(vec![Effect::MotorDelay { delay: 0.015 }], [f(0.0); 4], |_| {});
    run(&mut p, 0.002);
    assert_relative_eq!(p.outputs().rotor_thrusts[0], f(0.0), epsilon = 1e-9);
    p.command(&[0.5; 4]); // at t = 2 ms: acts from 17 ms
    run(&mut p, 0.015);
    assert_relative_eq!(p.outputs().rotor_thrusts[0], f(0.0), epsilon = 1e-9);
    run(&mut p, 0.003);
    assert!(p.outputs().rotor_thrusts[0] > f(0.0) + 0.05);
}

#[test]
fn rotor_fitness_scales_thrust_and_drag_torque() {
    let fit = Effect::RotorFitness { fitness: vec![1.0, 0.9, 1.0, 1.0] };
    let m = model(vec![fit]);
    let u = 0.2;
    let mut p = Simulator::new(
        &m,
        PlantOptions::default(),
        SimState::at_rest(Vector3::new(0.0, 0.0, 100.0), 0.0, vec![f(u); 4]),
    )
    .unwrap();
    p.command(&[u; 4]);
    run(&mut p, 0.5);
    let o = p.outputs();
    assert_relative_eq!(o.rotor_thrusts[1], 0.9 * f(u), epsilon = 1e-6);
    assert_relative_eq!(o.rotor_thrusts[0], f(u), epsilon = 1e-6);
    let tau = Quadratic::new(0.00903, 0.01929, 0.01956).eval(u);
    // Σ s_i γ_i τ(u) = τ(u) (1 − 0.9 + 1 − 1).
    assert_relative_eq!(o.angular_acceleration.z, 0.1 * tau / 4.0e-3, max_relative = 1e-4);
}

#[test]
fn rotor_fault_cuts_one_rotor_from_its_onset() {
    let e = Effect::RotorFault { rotor: 3, onset: 0.5, gamma: 0.7 };
    let h = hover_thrust();
    let before = plant(vec![e.clone()], [h; 4], |s| s.t = 0.4).outputs();
    let after = plant(vec![e], [h; 4], |s| s.t = 0.6).outputs();
    assert_eq!(before.rotor_thrusts[2], h);
    assert_relative_eq!(after.rotor_thrusts[2], 0.7 * h, epsilon = 1e-12);
    assert_eq!(after.rotor_thrusts[1], h);
}

#[test]
fn battery_sag_scales_thrust_with_the_voltage() {
    let e = Effect::BatterySag { v_ref: 12.6, exponent: 1.7 };
    let h = hover_thrust();
    let mut p = plant(vec![e], [h; 4], |s| s.charge = 1800.0); // half the pack used
    p.set_vbat(None);
    let o = p.outputs();
    assert!(o.vbat < 11.5, "vbat {}", o.vbat);
    assert_relative_eq!(o.rotor_thrusts[0], h * (o.vbat / 12.6).powf(1.7), epsilon = 1e-12);
}

#[test]
fn ground_effect_follows_cheeseman_bennett() {
    let e = Effect::GroundEffect { rotor_radius: 0.1 };
    let h = hover_thrust();
    let low = plant(vec![e.clone()], [h; 4], |s| s.position.z = 0.1).outputs();
    assert_relative_eq!(low.rotor_thrusts[0], h / (1.0 - (0.1f64 / 0.4).powi(2)), epsilon = 1e-12);
    assert_relative_eq!(ground_effect_factor(0.1, 0.1), low.rotor_thrusts[0] / h, epsilon = 1e-12);
    let high = plant(vec![e], [h; 4], |s| s.position.z = 5.0).outputs();
    assert!((high.rotor_thrusts[0] / h - 1.0) < 1e-3);
}

#[test]
fn com_offset_adds_a_thrust_proportional_torque_without_yaw() {
    let h = hover_thrust();
    let (w, wo) = outputs(vec![Effect::ComOffset { x: 0.01, y: -0.004 }], [h; 4], |_| {});
    let d = w.angular_acceleration - wo.angular_acceleration;
    assert_relative_eq!(d, Vector3::new(0.004 * 4.0 * h / 2.5e-3, 0.01 * 4.0 * h / 2.5e-3, 0.0), epsilon = 1e-9);
}

#[test]
fn rotor_moment_follows_the_body_velocity() {
    let h = hover_thrust();
    let e = Effect::RotorMoment { kx: 4e-3, ky: 3e-3 };
    // Yawed 90°: world velocity (1, 2, 0) is body velocity (2, −1, 0).
    let (w, wo) = outputs(vec![e], [h; 4], |s| {
        s.velocity = Vector3::new(1.0, 2.0, 0.0);
        s.attitude = nalgebra::UnitQuaternion::from_euler_angles(0.0, 0.0, core::f64::consts::FRAC_PI_2);
    });
    // τ = (kx v_by, −ky v_bx, 0) = (−4e-3, −6e-3, 0) N m on J = diag(2.5e-3, 2.5e-3, ·).
    let d = w.angular_acceleration - wo.angular_acceleration;
    assert_relative_eq!(d, Vector3::new(-4e-3 / 2.5e-3, -6e-3 / 2.5e-3, 0.0), epsilon = 1e-9);
    assert_eq!(w.specific_force, wo.specific_force);
}

#[test]
fn external_force_acts_in_the_world_frame_within_its_windows() {
    let e = Effect::ExternalForce { force: [0.5, 0.0, 0.0], windows: Some(vec![[1.0, 2.0]]) };
    let h = hover_thrust();
    let (w, wo) = outputs(vec![e.clone()], [h; 4], |s| {
        s.t = 1.5;
        s.attitude = nalgebra::UnitQuaternion::from_euler_angles(0.0, 0.0, core::f64::consts::FRAC_PI_2);
    });
    // World +x is body −y after a 90° yaw.
    assert_relative_eq!(w.specific_force - wo.specific_force, Vector3::new(0.0, -0.5 / 0.503, 0.0), epsilon = 1e-12);
    let (w, wo) = outputs(vec![e], [h; 4], |s| s.t = 2.5);
    assert_eq!(w.specific_force, wo.specific_force);
}

#[test]
fn mass_and_inertia_replace_the_models() {
    let h = hover_thrust();
    let (w, _) = outputs(vec![Effect::Mass { mass: 0.6 }], [h; 4], |_| {});
    assert_relative_eq!(w.specific_force.z, 4.0 * h / 0.6, epsilon = 1e-12);
    let thrusts = [1.3, 1.2, 1.2, 1.3]; // a roll torque
    let (w, wo) = outputs(vec![Effect::Inertia { inertia: [5e-3, 5e-3, 8e-3] }], thrusts, |_| {});
    assert_relative_eq!(w.angular_acceleration.x, wo.angular_acceleration.x * 2.5e-3 / 5e-3, max_relative = 1e-12);
}

#[test]
fn rotor_inertia_adds_gyroscopic_and_reaction_torques() {
    let j_r = 2e-5;
    let e = Effect::RotorInertia { j_rotor: j_r };
    let thrusts = [1.5, 1.0, 1.5, 1.0];
    let (w, wo) = outputs(vec![e.clone()], thrusts, |s| s.rate = Vector3::new(1.0, 0.0, 0.0));
    let k_f = PlantOptions::default().k_f;
    // Spin directions are minus the drag-torque directions s_i of eq. (1).
    let spin: f64 = (0..4).map(|i| -DIRS[i] * (thrusts[i] / k_f).sqrt()).sum();
    // −J_r Σ σ_i Ω_i (ω × e_z), ω × e_z = (0, −1, 0).
    assert_relative_eq!((w.angular_acceleration - wo.angular_acceleration).y, j_r * spin / 2.5e-3, max_relative = 1e-9);
    // Reaction torque of a spinning-up rotor 1: +J_r s_1 Ω̇_1 about z (adds to its drag torque).
    let mut p = plant(vec![e], [f(0.0); 4], |_| {});
    let mut q = plant(vec![], [f(0.0); 4], |_| {});
    p.command(&[0.5, 0.0, 0.0, 0.0]);
    q.command(&[0.5, 0.0, 0.0, 0.0]);
    p.step(1e-9);
    q.step(1e-9);
    let f_dot = (f(0.5) - f(0.0)) / 0.011;
    let omega_dot = f_dot / (2.0 * (k_f * f(0.0)).sqrt());
    let d = p.outputs().angular_acceleration.z - q.outputs().angular_acceleration.z;
    assert_relative_eq!(d, DIRS[0] * j_r * omega_dot / 4.0e-3, max_relative = 1e-4);
}

#[test]
fn sensor_biases_offset_the_recorded_imu_only() {
    let fly_with = |effects: Vec<Effect>| {
        let mut cfg = FlightConfig::new(model(effects));
        cfg.noise = SensorNoise::none();
        fly(&cfg, &Trajectory::hover(Vector3::new(0.0, 0.0, 1.0), 0.0, 0.05)).unwrap()
    };
    let plain = fly_with(vec![]);
    let biased = fly_with(vec![Effect::AccBias { bias: [0.1, -0.2, 0.3] }]);
    for k in [0, 20, 50] {
        for (a, b) in [(0, 0.1), (1, -0.2), (2, 0.3)] {
            assert_relative_eq!(biased.recording.acc[a][k] - plain.recording.acc[a][k], b, epsilon = 1e-9);
        }
    }
    let g = fly_with(vec![Effect::GyroBias { bias: [0.01, 0.0, -0.02] }]);
    for (k, row) in g.log.iter().enumerate().step_by(10) {
        assert_relative_eq!(g.recording.gyro[0][k] - row.rate.x, 0.01, epsilon = 1e-12);
        assert_relative_eq!(g.recording.gyro[2][k] - row.rate.z, -0.02, epsilon = 1e-12);
    }
}
