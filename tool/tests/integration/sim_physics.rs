//! The plant conserves what physics says it must.
use approx::assert_relative_eq;
use nalgebra::{UnitQuaternion, Vector3};
use rotormix::GRAVITY;
use rotormix_tool::model::{DragSpec, VehicleModel};
use rotormix_tool::sim::{PlantOptions, SimState, Simulator};

/// A vehicle whose motors give exactly zero thrust and torque at command 0.
fn unpowered(inertia: [f64; 3]) -> VehicleModel {
    let mut m = VehicleModel::paper_reference();
    m.inertia = inertia;
    m.motor.thrust = [1.0, 1.0, 0.0];
    m.motor.drag = DragSpec::Kappa(0.016);
    m.motor.u_min = 0.0;
    m
}

#[test]
fn free_fall_follows_gravity() {
    let m = unpowered([2.5e-3, 2.5e-3, 4.0e-3]);
    let mut s = SimState::at_rest(Vector3::new(0.0, 0.0, 50.0), 0.3, vec![0.0; 4]);
    s.velocity = Vector3::new(1.0, -2.0, 3.0);
    let mut p = Simulator::new(&m, PlantOptions::default(), s).unwrap();
    p.command(&[0.0; 4]);
    for _ in 0..2000 {
        p.step(0.001);
    }
    let s = p.state();
    let t = 2.0;
    assert_relative_eq!(s.position, Vector3::new(t, -2.0 * t, 50.0 + 3.0 * t - 0.5 * GRAVITY * t * t), epsilon = 1e-9);
    assert_relative_eq!(s.velocity.z, 3.0 - GRAVITY * t, epsilon = 1e-9);
    assert_relative_eq!(p.outputs().specific_force.norm(), 0.0, epsilon = 1e-12);
}

#[test]
fn hover_is_an_equilibrium() {
    let m = VehicleModel::paper_reference();
    let rotor = m.rotor_model().unwrap();
    let f = m.mass * GRAVITY / 4.0;
    let mut p =
        Simulator::new(&m, PlantOptions::default(), SimState::at_rest(Vector3::new(0.0, 0.0, 1.0), 0.7, vec![f; 4]))
            .unwrap();
    p.command(&[rotor.command(f); 4]);
    for _ in 0..3000 {
        p.step(0.001);
    }
    let s = p.state();
    assert!((s.position - Vector3::new(0.0, 0.0, 1.0)).norm() < 1e-9, "drifted to {}", s.position);
    assert!(s.rate.norm() < 1e-12);
    let o = p.outputs();
    assert_relative_eq!(o.specific_force, Vector3::new(0.0, 0.0, GRAVITY), epsilon = 1e-9);
    assert!(o.vbat < 12.6 && o.vbat > 11.5, "vbat {}", o.vbat);
}

#[test]
fn torque_free_rotation_conserves_angular_momentum_and_energy() {
    let j = Vector3::new(2.0e-3, 3.0e-3, 4.0e-3);
    let m = unpowered([j.x, j.y, j.z]);
    let mut s = SimState::at_rest(Vector3::new(0.0, 0.0, 1000.0), 0.0, vec![0.0; 4]);
    s.rate = Vector3::new(3.0, 0.2, 1.0); // near the unstable intermediate axis: a demanding case
    s.attitude = UnitQuaternion::from_euler_angles(0.2, -0.1, 0.5);
    let momentum = |s: &SimState| s.attitude.transform_vector(&j.component_mul(&s.rate));
    let energy = |s: &SimState| 0.5 * s.rate.dot(&j.component_mul(&s.rate));
    let mut p = Simulator::new(&m, PlantOptions::default(), s.clone()).unwrap();
    p.command(&[0.0; 4]);
    let (l0, e0) = (momentum(&s), energy(&s));
    for _ in 0..5000 {
        p.step(0.001);
    }
    let s1 = p.state();
    assert!((momentum(s1) - l0).norm() / l0.norm() < 1e-7, "momentum {} vs {}", momentum(s1), l0);
    assert!((energy(s1) - e0).abs() / e0 < 1e-7);
    assert!((s1.rate - s.rate).norm() > 0.1, "the rotation must actually tumble");
}

#[test]
fn the_ground_is_solid_and_hard_landings_are_crashes() {
    let m = unpowered([2.5e-3, 2.5e-3, 4.0e-3]);
    let mut p =
        Simulator::new(&m, PlantOptions::default(), SimState::at_rest(Vector3::new(0.0, 0.0, 0.02), 0.0, vec![0.0; 4]))
            .unwrap();
    p.command(&[0.0; 4]);
    for _ in 0..500 {
        p.step(0.001);
    }
    assert_eq!(p.state().position.z, 0.0);
    assert!(p.landed() && p.crash().is_none(), "a 2 cm drop is no crash");
    assert_relative_eq!(p.outputs().specific_force.z, GRAVITY, epsilon = 1e-12);
    let mut p =
        Simulator::new(&m, PlantOptions::default(), SimState::at_rest(Vector3::new(0.0, 0.0, 2.0), 0.0, vec![0.0; 4]))
            .unwrap();
    for _ in 0..1000 {
        p.step(0.001);
    }
    let c = p.crash().expect("a 2 m fall is a crash");
    assert!(c.vertical_speed > 6.0 && c.t < 0.7);
}

#[test]
fn a_slower_controller_holds_each_command_between_its_ticks() {
    use rotormix_tool::sim::{fly, FlightConfig, Reference, Trajectory};
    let mut cfg = FlightConfig::new(VehicleModel::paper_reference());
    cfg.command_every = 4;
    let tr = Trajectory::hover(Vector3::new(0.0, 0.0, 1.5), 0.0, 0.5);
    let p = tr.sample(tr.duration()).position;
    let tr = tr.move_to(p + Vector3::new(0.5, 0.0, 0.2), 0.5, 1.0);
    let f = fly(&cfg, &tr).unwrap();
    assert!(f.crash.is_none());
    let u = &f.recording.u;
    let rows = u[0].len();
    let same = |k: usize| (0..u.len()).all(|i| u[i][k] == u[i][k - 1]);
    // Every tick between two controller ticks repeats the command; the controller ticks change it.
    assert!((1..rows).filter(|k| k % 4 != 0).all(same));
    let changed = (4..rows).step_by(4).filter(|&k| !same(k)).count();
    assert!(changed * 4 > rows * 9 / 10 - 4, "{changed} of {} controller ticks changed the command", rows / 4);
}
