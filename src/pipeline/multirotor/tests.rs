use super::*;
use crate::multirotor::{Axes, Preset};
use crate::rate_control::{GainSynthesis, LqrRateController, RateSetpoint};
use crate::rotor::{DragTorqueMap, Quadratic, RotorModel};

const MASS: f64 = 1.5;
const TS: f64 = 0.002;

fn inertia() -> Vector3<f64> {
    Vector3::new(0.02, 0.02, 0.035)
}

fn motor() -> MotorTimeConstants<f64> {
    MotorTimeConstants::new(0.02, 0.03).unwrap()
}

/// A preset of arm 0.2 m, f(u) = 4u + 4u² on u ∈ [0, 1] (8 N per rotor), κ 0.016 m.
fn frame(preset: Preset) -> Multirotor<f64> {
    let rotor = RotorModel::new(Quadratic::new(4.0, 4.0, 0.0), DragTorqueMap::ConstantKappa(0.016), 0.0, 1.0).unwrap();
    Multirotor::preset(preset, 0.2, rotor).unwrap()
}

fn hexa_frame() -> Multirotor<f64> {
    frame(Preset::HexaX)
}

fn config(health: bool) -> MultirotorPipelineConfig<f64> {
    let lqr =
        LqrRateController::new(inertia(), &motor(), &crate::reference::paper_lqr_weights(), GainSynthesis::Continuous)
            .unwrap();
    MultirotorPipelineConfig {
        mass: MASS,
        frame: hexa_frame(),
        allocator: MultirotorAllocator::default(),
        motor: motor(),
        sample_time: TS,
        controller: RateController::Lqr(lqr),
        health: health.then(|| HealthConfig::new(MASS, inertia(), motor(), TS, 1e-3, 1e-2)),
    }
}

fn input(rate_des: Vector3<f64>, c: f64, rate: Vector3<f64>) -> PipelineInput<f64> {
    PipelineInput {
        setpoint: RateSetpoint { rate: rate_des, rate_derivative: Vector3::zeros() },
        collective_thrust: c,
        rate,
    }
}

#[test]
fn hover_gives_the_hover_thrust_on_every_rotor() {
    let mut p = MultirotorPipeline::new(config(false)).unwrap();
    let out = p.step(&input(Vector3::zeros(), crate::GRAVITY, Vector3::zeros()), None).unwrap();
    let a = &out.allocation;
    assert!(a.gave_way.none());
    for i in 0..6 {
        approx::assert_relative_eq!(a.thrusts[i], MASS * crate::GRAVITY / 6.0, max_relative = 1e-9);
    }
    approx::assert_relative_eq!(out.desired.collective_thrust, MASS * crate::GRAVITY, max_relative = 1e-12);
    assert!(a.commands[6..].iter().all(|&u| u == 0.0), "entries >= N are u_min");
}

#[test]
fn the_allocation_is_the_allocators_on_the_desired_wrench() {
    let mut p = MultirotorPipeline::new(config(false)).unwrap();
    let allocator = MultirotorAllocator::default();
    for rate in [Vector3::new(0.0, 0.0, 0.5), Vector3::new(0.0, 0.0, 40.0), Vector3::new(300.0, 0.0, 0.0)] {
        let out = p.step(&input(rate, crate::GRAVITY, Vector3::zeros()), None).unwrap();
        let direct = allocator.allocate(p.frame(), &out.desired).unwrap();
        assert_eq!(out.allocation, direct, "{rate:?}");
    }
    // A violent yaw step gives way on yaw only; a violent roll step is bounded by the limits.
    let mut p = MultirotorPipeline::new(config(false)).unwrap();
    let out = p.step(&input(Vector3::new(0.0, 0.0, 40.0), crate::GRAVITY, Vector3::zeros()), None).unwrap();
    assert!(out.allocation.gave_way.has(Axes::YAW) && !out.allocation.gave_way.has(Axes::ROLL));
}

#[test]
fn non_finite_inputs_never_reach_the_motors() {
    let mut p = MultirotorPipeline::new(config(false)).unwrap();
    let fault = p.step(&input(Vector3::new(f64::NAN, 0.0, 0.0), crate::GRAVITY, Vector3::zeros()), None).unwrap_err();
    assert_eq!((fault.error, fault.commands), (Error::NonFiniteInput, [0.0; MAX_ROTORS]));
    let good = p.step(&input(Vector3::zeros(), crate::GRAVITY, Vector3::zeros()), None).unwrap();
    let before = *p.estimated_thrusts();
    for bad in [f64::NAN, f64::INFINITY] {
        let fault = p.step(&input(Vector3::zeros(), bad, Vector3::zeros()), None).unwrap_err();
        assert_eq!(fault.commands, good.allocation.commands);
        let fault = p.step(&input(Vector3::zeros(), crate::GRAVITY, Vector3::new(0.0, bad, 0.0)), None).unwrap_err();
        assert_eq!(fault.commands, good.allocation.commands);
    }
    assert_eq!(*p.estimated_thrusts(), before, "a refused tick leaves the estimate");
    let mut bad = before;
    bad[2] = f64::NAN;
    assert_eq!(p.reset(&bad), Err(Error::NonFiniteInput));
    assert_eq!(*p.estimated_thrusts(), before);
    p.reset(&[1.0; MAX_ROTORS]).unwrap();
    assert_eq!(*p.estimated_thrusts(), [1.0; MAX_ROTORS]);
}

#[test]
fn invalid_configuration_is_rejected() {
    for (mass, ts, e) in [
        (0.0, TS, Error::InvalidMass),
        (MASS, -1.0, Error::InvalidSampleTime),
        (f64::NAN, TS, Error::NonFiniteParameter),
    ] {
        let c = MultirotorPipelineConfig { mass, sample_time: ts, ..config(false) };
        assert_eq!(MultirotorPipeline::new(c).unwrap_err(), e);
    }
}

/// Rate setpoints and collective thrust that excite every axis (in a steady hover the six γ_i are
/// not observable from four rows: the estimator needs the thrusts to differ between rotors).
fn excitation(t: f64) -> (Vector3<f64>, f64) {
    let s = |f: f64| nalgebra::ComplexField::sin(2.0 * core::f64::consts::PI * f * t);
    (Vector3::new(0.5 * s(0.7), 0.5 * s(1.1), 0.8 * s(0.5)), crate::GRAVITY + 1.5 * s(0.3))
}

/// The rotational dynamics of `preset` (attitude left out: the thrust stays along body z) flown by
/// the pipeline with its health estimator through [`excitation`]; rotor `lossy` drops to fitness
/// `gamma` at `onset` s. Returns the pipeline, the detections and the largest body-rate tracking
/// error |ω − ω_des| from 2 s after the onset on (after the recovery), rad/s.
fn fly_with(
    health: bool,
    preset: Preset,
    lossy: usize,
    gamma: f64,
    onset: f64,
    seconds: f64,
) -> (MultirotorPipeline<f64>, usize, f64) {
    let truth = frame(preset);
    let mut p = MultirotorPipeline::new(MultirotorPipelineConfig { frame: truth, ..config(health) }).unwrap();
    let n = truth.len();
    let (j, decay) = (inertia(), motor().decay(TS));
    let mut thrust = *p.estimated_thrusts();
    let mut rate = Vector3::zeros();
    let (mut detections, mut worst) = (0, 0.0_f64);
    for k in 0..(seconds / TS) as usize {
        let t = k as f64 * TS;
        let specific_force_z = thrust.iter().sum::<f64>() / MASS;
        let (rate_des, c) = excitation(t);
        if t >= onset + 2.0 {
            worst = worst.max((rate - rate_des).norm());
        }
        let out = p.step(&input(rate_des, c, rate), Some(specific_force_z)).expect("no fault");
        let commands = out.allocation.commands;
        detections += usize::from(out.detection.is_some());
        let before = thrust;
        for (i, f) in thrust.iter_mut().enumerate().take(n) {
            let fitness = if i == lossy && t >= onset { gamma } else { 1.0 };
            *f = decay.relax(*f, fitness * truth.model().thrust(commands[i]));
        }
        // The torque of the mean thrust over the interval (trapezoidal in the thrusts).
        let mean: PerRotor<f64> = core::array::from_fn(|i| 0.5 * (before[i] + thrust[i]));
        let torque = truth.wrench(&mean, &truth.kappa(&mean)).torque;
        let jw = j.component_mul(&rate);
        rate += (torque - rate.cross(&jw)).component_div(&j) * TS;
    }
    (p, detections, worst)
}

/// [`fly_with`] the health estimator.
fn fly(preset: Preset, lossy: usize, gamma: f64, onset: f64, seconds: f64) -> (MultirotorPipeline<f64>, usize, f64) {
    fly_with(true, preset, lossy, gamma, onset, seconds)
}

#[test]
fn a_sudden_rotor_loss_is_detected_handed_to_the_allocation_and_flown_out() {
    // The quad X: four rows for four γ_i, so the estimate converges (on six rotors and more, a
    // partial loss is observable only as far as the flight excites it; docs/multirotor.md).
    let (p, detections, worst) = fly(Preset::QuadX, 1, 0.75, 1.0, 6.0);
    let (_, _, healthy) = fly(Preset::QuadX, 1, 1.0, 1.0, 6.0);
    let h = p.health().unwrap();
    let d = h.detection().expect("a detection");
    assert_eq!((d.rotor, detections), (1, 1));
    assert!(d.time > 1.0 && d.time < 1.2, "detected at {} s", d.time);
    // The allocation flies with the estimator's γ̂ of the detected rotor, and the configured
    // fitness of the others.
    let fitness = p.frame().fitness();
    assert_eq!(fitness[1], h.gamma()[1]);
    assert!((fitness[1] - 0.75).abs() < 0.05, "γ̂ {}", fitness[1]);
    assert!(fitness.iter().enumerate().all(|(i, &g)| i == 1 || i >= 4 || g == 1.0), "{fitness:?}");
    // After the recovery the body rates follow their setpoints as well as without the loss, and
    // far better than with the nominal fitness (no estimator).
    let (_, _, blind) = fly_with(false, Preset::QuadX, 1, 0.75, 1.0, 6.0);
    assert!(worst < 1.1 * healthy, "largest rate error {worst} rad/s, healthy {healthy} rad/s");
    assert!(blind > 3.0 * worst, "without the estimator {blind} rad/s, with it {worst} rad/s");
}

#[test]
fn a_healthy_flight_raises_no_alarm_and_keeps_the_configured_fitness() {
    for preset in [Preset::QuadX, Preset::HexaX, Preset::OctoX] {
        let (p, detections, _) = fly(preset, 0, 1.0, 0.0, 6.0);
        assert_eq!(detections, 0, "{preset:?}");
        assert!(p.frame().fitness().iter().all(|&g| g == 1.0), "{preset:?}");
    }
}

#[test]
fn a_stopped_rotor_is_marked_failed_and_the_hexa_flies_on() {
    let (p, detections, worst) = fly(Preset::HexaPpnnpn, 3, 0.0, 1.0, 6.0);
    let (_, _, healthy) = fly(Preset::HexaPpnnpn, 3, 1.0, 1.0, 6.0);
    assert_eq!(p.health().unwrap().detection().map(|d| d.rotor), Some(3));
    assert!(detections >= 1 && !p.frame().working(3), "rotor 4 marked failed");
    // Five rotors hold the rates nearly as well as six (yaw has less authority); with the rotor
    // still believed working, the hexa spins up.
    let (_, _, blind) = fly_with(false, Preset::HexaPpnnpn, 3, 0.0, 1.0, 6.0);
    assert!(worst < 1.5 * healthy, "largest rate error {worst} rad/s, healthy {healthy} rad/s");
    assert!(blind > 5.0 * worst, "without the estimator {blind} rad/s, with it {worst} rad/s");
}
