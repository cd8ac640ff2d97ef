//! The experiments' qualitative claims, at `--quick` size (run in release mode, as CI does).
//! Where a claim of the paper does not reproduce in simulation, the test pins the documented
//! finding instead (docs/experiments.md explains each).
use rotormix::multirotor::Preset;
use rotormix_tool::sim::experiments::{
    experiment_vehicle, experiment_vehicle_on, figure_nine, figure_nine_with, hover_vehicle, one_shot_yaw_torque_gain,
    sensitivity_vehicles, table_one, table_one_with, table_two, FigureNine, Scale, TableOne,
};

fn scale() -> Scale {
    Scale::quick()
}

fn row(t: &TableOne, k: usize) -> &rotormix_tool::sim::experiments::TableOneRow {
    &t.rows[k]
}

#[test]
fn prioritizing_saturation_keeps_xy_closer_than_clipping_and_yaw_gives_way() {
    let f9 = figure_nine(&scale(), &mut |_| {}).unwrap();
    let (p, c) = (FigureNine::summary(&f9.prioritizing), FigureNine::summary(&f9.clipping));
    println!("prioritizing {p:?}\nclipping {c:?}");
    assert!(p.max_dev_x < 0.5 * c.max_dev_x && p.max_dev_y < 0.5 * c.max_dev_y);
    assert!(p.yaw_settle > c.yaw_settle, "yaw has the lowest priority, so it settles later");
    assert_eq!(p.crashes, 0);
    // On a vehicle with unequal rotor fitness and a CoM offset the difference is the paper's:
    // clipped thrusts leave the asymmetry's torque uncorrected and the vehicle crashes.
    let f9 = figure_nine_with(&hover_vehicle(), &scale(), &mut |_| {}).unwrap();
    let (p, c) = (FigureNine::summary(&f9.prioritizing), FigureNine::summary(&f9.clipping));
    println!("asymmetric prioritizing {p:?}\nasymmetric clipping {c:?}");
    assert!(p.max_dev_x + p.max_dev_y < 0.25 * (c.max_dev_x + c.max_dev_y));
    assert!(c.crashes > p.crashes);
}

#[test]
fn lqr_tracks_rates_and_thrust_direction_better_than_low_gain() {
    let t = table_one(&scale(), &mut |_| {}).unwrap();
    let (a, b, c) = (row(&t, 0), row(&t, 1), row(&t, 2));
    assert!(c.theta.mean < 0.7 * a.theta.mean && c.e_wy.mean < 0.7 * a.e_wy.mean);
    assert!(b.e_wy.mean <= c.e_wy.mean * 1.05, "high-gain P tracks rates at least about as well as LQR");
    // Finding: e_x does not follow. It is dominated by the motion-capture latency (5 ms + the 10 ms
    // high-level hold at 5.7 m/s), the same for all three controllers.
    for r in [a, b] {
        assert!((r.e_x.mean - c.e_x.mean).abs() < 0.25 * c.e_x.mean, "e_x {:?} vs {:?}", r.e_x, c.e_x);
    }
    // Disturbance rejection: LQR settles faster than low-gain P, but (finding) with the paper's
    // first-order motor model alone the well-damped high-gain P settles faster still.
    assert!(c.settle.mean < a.settle.mean);
    assert!(b.settle.mean < c.settle.mean);
}

#[test]
fn with_a_transport_delay_lqr_rejects_disturbances_better_than_high_gain() {
    let (name, v) = sensitivity_vehicles().into_iter().next().unwrap();
    assert!(name.contains("motor_delay"));
    let t = table_one_with(&v, &scale(), &mut |_| {}).unwrap();
    let (a, b, c) = (row(&t, 0), row(&t, 1), row(&t, 2));
    println!("settle a {:?} b {:?} c {:?}", a.settle, b.settle, c.settle);
    assert!(c.settle.mean < 0.75 * b.settle.mean, "LQR {:?} vs high-gain {:?}", c.settle, b.settle);
    assert!(c.settle.mean < a.settle.mean);
}

#[test]
fn one_shot_and_iterative_mixers_in_hover() {
    let t = table_two(&scale(), &mut |_| {}).unwrap();
    println!("one-shot {:?} iterative {:?}", t.one_shot, t.iterative);
    // Finding: the paper's claim (iterative < one-shot) does not reproduce. In hover the one-shot
    // mixer's error is a yaw-torque gain of 1.07 (it over-applies yaw torque), which inside the yaw
    // feedback loop slightly *reduces* the steady yaw error; the two differ by about that factor.
    let gain = one_shot_yaw_torque_gain();
    assert!(gain > 1.05 && gain < 1.1, "gain {gain}");
    let ratio = t.iterative.mean / t.one_shot.mean;
    assert!(ratio > 1.0 && ratio < gain + 0.03, "iterative/one-shot mean yaw error {ratio}");
}

#[test]
fn the_presets_have_the_quadrotors_thrust_range_and_fly_fig_nine() {
    let quad = experiment_vehicle();
    let total = |m: &rotormix_tool::model::VehicleModel, n: f64| {
        let r = m.rotor_model().unwrap();
        n * r.thrust(r.command_range().1)
    };
    for preset in [Preset::QuadPlus, Preset::HexaX, Preset::HexaPpnnpn, Preset::OctoX, Preset::CoaxialX8] {
        let m = experiment_vehicle_on(preset).unwrap();
        assert_eq!(m.multirotor_geometry().unwrap().len(), preset.rotors());
        let (want, got) = (total(&quad, 4.0), total(&m, preset.rotors() as f64));
        assert!((got - want).abs() < 1e-9 * want, "{preset:?}: {got} N against {want} N");
        assert_eq!((m.mass, m.inertia), (quad.mass, quad.inertia));
        assert!((m.arm_length() - quad.arm_length()).abs() < 1e-12, "{preset:?}: arm {} m", m.arm_length());
    }
    // The hexa flies the Fig. 9 step: prioritizing keeps x and y closer than clipping, no crash.
    let one = Scale { step_runs: 1, ..scale() };
    let f9 = figure_nine_with(&experiment_vehicle_on(Preset::HexaX).unwrap(), &one, &mut |_| {}).unwrap();
    let (p, c) = (FigureNine::summary(&f9.prioritizing), FigureNine::summary(&f9.clipping));
    println!("hexa prioritizing {p:?}\nhexa clipping {c:?}");
    assert!(p.max_dev_x + p.max_dev_y < 0.5 * (c.max_dev_x + c.max_dev_y));
    assert_eq!((p.crashes, c.crashes), (0, 0));
}
