//! Tests of the rotor-health estimator on a rigid body simulated here with the core's own models:
//! the rotor model (eqs. 3–5), the motor lag (eq. 7, stepped exactly), eq. (1N) and Euler's
//! equation J ω̇ = η − ω × Jω, in a rate loop that allocates with [`MultirotorAllocator`].

use super::*;
use crate::airframe::Wrench;
use crate::multirotor::{MultirotorAllocator, Preset};
use crate::reference;
use nalgebra::ComplexField;
use proptest::prelude::*;

/// Control and estimator sample time, s (1 kHz, the simulator's low-level rate).
const TS: f64 = 0.001;
/// Plant integration steps per sample.
const SUBSTEPS: usize = 10;
/// Gyro and accelerometer white noise per sample (the simulator's defaults), rad/s and m/s².
const GYRO_NOISE: f64 = 0.01;
const ACC_NOISE: f64 = 0.05;

/// A seeded Gaussian stream (xorshift64*, Box–Muller).
struct Gauss(u64);

impl Gauss {
    fn uniform(&mut self) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        let bits = self.0.wrapping_mul(0x2545_F491_4F6C_DD1D) >> 11;
        (bits as f64 + 0.5) / (1u64 << 53) as f64
    }

    fn next(&mut self) -> f64 {
        let (a, b) = (self.uniform(), self.uniform());
        ComplexField::sqrt(-2.0 * ComplexField::ln(a)) * ComplexField::cos(core::f64::consts::TAU * b)
    }
}

/// The simulated vehicle: the true fitness γ_i, the healthy (nominal) lagged thrusts φ_i (the rotor
/// gives γ_i φ_i and the drag torque γ_i κ(φ_i) φ_i), the body rates, and the frame the controller
/// allocates with (which learns γ only from the estimator).
struct Vehicle {
    mass: f64,
    inertia: Vector3<f64>,
    gamma: PerRotor<f64>,
    nominal: PerRotor<f64>,
    rate: Vector3<f64>,
    control: Multirotor<f64>,
    noise: Gauss,
}

/// A sudden change of the true fitness of one rotor at a time, s.
#[derive(Clone, Copy, Debug)]
struct Loss {
    time: f64,
    rotor: usize,
    gamma: f64,
}

/// What a flight produced.
struct Flown {
    /// Every detection (the estimator restarts nothing between them).
    detections: std::vec::Vec<Detection<f64>>,
    estimator: RotorHealthEstimator<f64>,
}

fn motor() -> MotorTimeConstants<f64> {
    reference::paper_quadrotor::<f64>().unwrap().motor
}

/// The paper's quad, or a hexa X of the same rotors and arm carrying the same thrust per rotor.
fn vehicle(preset: Preset, seed: u64) -> Vehicle {
    let model = reference::paper_rotor_model().unwrap();
    let frame = Multirotor::preset(preset, 0.17, model).unwrap();
    let n = preset.rotors() as f64;
    let scale = n / 4.0;
    let paper = reference::paper_quadrotor::<f64>().unwrap();
    let mass = paper.mass * scale;
    let hover = model.thrust(model.command(mass * crate::GRAVITY / n));
    Vehicle {
        mass,
        inertia: paper.inertia * scale,
        gamma: [1.0; MAX_ROTORS],
        nominal: [hover; MAX_ROTORS],
        rate: Vector3::zeros(),
        control: frame,
        noise: Gauss(seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1),
    }
}

impl Vehicle {
    fn config(&self) -> HealthConfig<f64> {
        HealthConfig::new(self.mass, self.inertia, motor(), TS, GYRO_NOISE, ACC_NOISE)
    }

    fn estimator(&self) -> RotorHealthEstimator<f64> {
        RotorHealthEstimator::new(&self.control, self.config()).unwrap()
    }

    /// A rich, zero-mean excitation: sums of sines of incommensurate frequencies on every axis, N m
    /// and N (about 10 % of the hover thrust on the collective thrust).
    fn demand(&self, t: f64) -> Wrench<f64> {
        let s = |f: f64, p: f64| ComplexField::sin(core::f64::consts::TAU * f * t + p);
        let w = self.mass * crate::GRAVITY;
        let arm = 0.02 * w * 0.17;
        Wrench::new(
            Vector3::new(
                arm * (s(1.3, 0.0) + s(3.7, 1.0)),
                arm * (s(1.9, 2.0) + s(4.3, 0.5)),
                0.3 * arm * (s(0.7, 1.5) + s(2.9, 0.2)),
            ),
            w * (1.0 + 0.05 * (s(0.5, 0.3) + s(2.3, 2.2))),
        )
    }

    /// The commands of one control tick: a proportional rate loop (20 1/s) on the measured rate
    /// plus the excitation, allocated on the controller's frame.
    fn control(&self, t: f64, measured: &Vector3<f64>) -> PerRotor<f64> {
        let mut desired = self.demand(t);
        desired.torque -= self.inertia.component_mul(measured) * 20.0;
        MultirotorAllocator::default().allocate(&self.control, &desired).unwrap().commands
    }

    /// The true thrusts γ_i φ_i, N.
    fn thrusts(&self) -> PerRotor<f64> {
        core::array::from_fn(|i| self.gamma[i] * self.nominal[i])
    }

    /// The sensors at this instant: gyro, accelerometer z (Σ γ_i φ_i / m).
    fn sense(&mut self) -> (Vector3<f64>, f64) {
        let n = self.control.len();
        let g = Vector3::new(self.noise.next(), self.noise.next(), self.noise.next()) * GYRO_NOISE;
        let force: f64 = self.thrusts()[..n].iter().sum();
        (self.rate + g, force / self.mass + ACC_NOISE * self.noise.next())
    }

    /// Integrates one sample with the commands held (eq. 7 exact over each substep, Euler's
    /// equation by explicit Euler).
    fn fly_sample(&mut self, commands: &PerRotor<f64>) {
        let n = self.control.len();
        let model = *self.control.model();
        let h = TS / SUBSTEPS as f64;
        let decay = motor().decay(h);
        for _ in 0..SUBSTEPS {
            let mut torque = Vector3::zeros();
            for i in 0..n {
                let [x, y] = self.control.position(i).unwrap();
                let phi = self.nominal[i];
                let f = self.gamma[i] * phi;
                torque += Vector3::new(y * f, -x * f, self.control.directions()[i] * model.kappa(phi) * f);
                self.nominal[i] = decay.relax(phi, model.thrust(commands[i]));
            }
            let jw = self.inertia.component_mul(&self.rate);
            self.rate += (torque - self.rate.cross(&jw)).component_div(&self.inertia) * h;
        }
    }

    /// Flies `seconds` with the estimator in the loop; at the loss the true fitness changes; on a
    /// detection the controller's frame takes the estimate (failed below `failed_below`).
    fn fly(&mut self, seconds: f64, loss: Option<Loss>, mut estimator: RotorHealthEstimator<f64>) -> Flown {
        let mut detections = std::vec::Vec::new();
        let ticks = (seconds / TS).round() as usize;
        for k in 0..ticks {
            let t = k as f64 * TS;
            if let Some(l) = loss.filter(|l| k == (l.time / TS).round() as usize) {
                self.gamma[l.rotor] = l.gamma;
            }
            let (rate, acc) = self.sense();
            let commands = self.control(t, &rate);
            let input = HealthInput { rate, specific_force_z: Some(acc), commands };
            if let Some(d) = estimator.step(&input).unwrap() {
                detections.push(d);
                self.hand_over(&estimator, d.rotor);
            }
            self.fly_sample(&commands);
        }
        Flown { detections, estimator }
    }

    fn hand_over(&mut self, estimator: &RotorHealthEstimator<f64>, rotor: usize) {
        if estimator.failed(rotor) {
            self.control.set_failed(rotor, true).unwrap();
        } else {
            self.control.set_fitness(rotor, estimator.gamma()[rotor]).unwrap();
        }
    }
}

fn assert_bounded(e: &RotorHealthEstimator<f64>) {
    let n = e.len();
    let v = e.variance();
    for i in 0..n {
        assert!((0.0..=GAMMA_MAX).contains(&e.gamma()[i]), "γ̂_{i} = {}", e.gamma()[i]);
        assert!(v[i].is_finite() && (P_MIN..=P_MAX).contains(&v[i]), "P_{i}{i} = {}", v[i]);
        assert!(e.cusum()[i].is_finite() && e.cusum()[i] >= 0.0);
    }
    assert!(e.gamma()[n..].iter().all(|&g| g == 0.0));
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 8, ..ProptestConfig::default() })]

    /// The quad with the accelerometer observes every γ_i: from the prior 1, the estimates reach
    /// the true fitness factors of an excited flight.
    #[test]
    fn gamma_converges_to_the_true_fitness_on_an_excited_quad(
        gamma in proptest::array::uniform4(0.8f64..1.05),
        seed in any::<u64>(),
    ) {
        let mut v = vehicle(Preset::QuadX, seed);
        v.gamma[..4].copy_from_slice(&gamma);
        let e = v.estimator();
        let flown = v.fly(20.0, None, e);
        for i in 0..4 {
            let g = flown.estimator.gamma()[i];
            prop_assert!((g - gamma[i]).abs() < 0.03, "rotor {i}: γ̂ {g}, γ {}", gamma[i]);
        }
        assert_bounded(&flown.estimator);
    }

    /// A sudden loss on one rotor of a quad (to 0.5–0.8) or a hexa (to 0–0.8) is detected within
    /// 0.2 s and names that rotor; nothing is raised before. The fitness estimated at the alarm
    /// registers a loss (the jump is underestimated while the filtered signals still ramp up), and
    /// with the controller flying on it the Kalman filter brings it within 0.1 of the truth 1 s
    /// after the loss.
    #[test]
    fn a_sudden_loss_is_detected_and_named_quickly(
        hexa in any::<bool>(),
        rotor in 0usize..6,
        fraction in 0.0f64..1.0,
        seed in any::<u64>(),
    ) {
        let (preset, lowest) = if hexa { (Preset::HexaX, 0.0) } else { (Preset::QuadX, 0.5) };
        let rotor = rotor % preset.rotors();
        let gamma = lowest + fraction * (0.8 - lowest);
        let mut v = vehicle(preset, seed);
        let e = v.estimator();
        let loss = Loss { time: 3.0, rotor, gamma };
        let flown = v.fly(4.0, Some(loss), e);
        let first = flown.detections.first().copied();
        prop_assert!(first.is_some(), "{preset:?} rotor {rotor} to γ = {gamma}: not detected");
        let d = first.unwrap();
        let delay = d.time - loss.time;
        prop_assert!(d.rotor == rotor, "{preset:?}: named rotor {} for rotor {rotor}", d.rotor);
        prop_assert!((0.0..0.2).contains(&delay), "{preset:?} rotor {rotor} γ {gamma}: delay {delay} s");
        prop_assert!(d.gamma < 1.0 - 0.5 * v.config().smallest_loss, "{preset:?}: γ̂ {} at the alarm", d.gamma);
        let late = flown.estimator.gamma()[rotor];
        prop_assert!((late - gamma).abs() < 0.1, "{preset:?} rotor {rotor}: γ̂ {late} for {gamma} after 1 s");
        assert_bounded(&flown.estimator);
    }

    /// Whatever the inputs (huge, out of the command range, non-finite), the estimates stay in
    /// [0, GAMMA_MAX] and the variances in [P_MIN, P_MAX].
    #[test]
    fn estimates_stay_bounded_for_any_input(
        samples in proptest::collection::vec(
            (proptest::array::uniform3(-1e3f64..1e3), -1e3f64..1e3, proptest::array::uniform6(-5.0f64..5.0), 0u8..20),
            1..300,
        ),
    ) {
        let v = vehicle(Preset::HexaX, 1);
        let mut e = v.estimator();
        for (rate, acc, u, kind) in samples {
            let mut commands = [0.0; MAX_ROTORS];
            commands[..6].copy_from_slice(&u);
            let mut input = HealthInput { rate: Vector3::from(rate), specific_force_z: Some(acc), commands };
            match kind {
                0 => input.rate.y = f64::NAN,
                1 => input.specific_force_z = Some(f64::INFINITY),
                2 => input.commands[5] = f64::NEG_INFINITY,
                3 => input.specific_force_z = None,
                _ => {}
            }
            let r = e.step(&input);
            prop_assert_eq!(r.is_err(), kind < 3);
            assert_bounded(&e);
        }
    }
}

#[test]
fn a_healthy_noisy_vehicle_raises_no_alarm_over_a_long_flight() {
    for (preset, seed) in [(Preset::QuadX, 7), (Preset::HexaX, 8)] {
        let mut v = vehicle(preset, seed);
        let e = v.estimator();
        let flown = v.fly(60.0, None, e);
        assert!(flown.detections.is_empty(), "{preset:?}: {:?}", flown.detections);
        let worst = flown.estimator.gamma()[..preset.rotors()].iter().map(|g| (g - 1.0).abs()).fold(0.0, f64::max);
        assert!(worst < 0.05, "{preset:?}: γ̂ off by {worst}");
        assert_bounded(&flown.estimator);
    }
}

#[test]
fn non_finite_inputs_are_skipped_and_change_no_estimate() {
    let mut v = vehicle(Preset::QuadX, 3);
    v.gamma[1] = 0.9;
    let e = v.estimator();
    let mut e = v.fly(2.0, None, e).estimator;
    let good =
        HealthInput { rate: Vector3::zeros(), specific_force_z: Some(crate::GRAVITY), commands: [0.03; MAX_ROTORS] };
    let mut bad = [good; 4];
    bad[0].rate.x = f64::NAN;
    bad[1].specific_force_z = Some(f64::NAN);
    bad[2].commands[3] = f64::INFINITY;
    bad[3].rate.z = f64::NEG_INFINITY;
    for (k, input) in bad.iter().enumerate() {
        let (gamma, variance, cusum) = (*e.gamma(), e.variance(), *e.cusum());
        assert_eq!(e.step(input), Err(Error::NonFiniteInput));
        assert_eq!((*e.gamma(), e.variance(), *e.cusum()), (gamma, variance, cusum));
        assert_eq!(e.skipped(), k as u64 + 1);
    }
    // Commands of rotors ≥ N are not read.
    let mut beyond = good;
    beyond.commands[4] = f64::NAN;
    assert_eq!(e.step(&beyond), Ok(None));
    assert_eq!(e.step(&good), Ok(None));
    assert_eq!(e.skipped(), 4);
    assert!(e.ticks() > 2000);
}

#[test]
fn a_skipped_sample_does_not_look_like_a_loss() {
    // Without the restart of the rate difference, the two-sample gap would be read as a torque
    // of J Δω / Ts; with it, a flight with a NaN sample every 50 ms raises nothing.
    let mut v = vehicle(Preset::QuadX, 11);
    let mut e = v.estimator();
    for k in 0..20_000 {
        let t = k as f64 * TS;
        let (mut rate, acc) = v.sense();
        let commands = v.control(t, &rate);
        if k % 50 == 49 {
            rate.x = f64::NAN;
        }
        let input = HealthInput { rate, specific_force_z: Some(acc), commands };
        if let Ok(d) = e.step(&input) {
            assert_eq!(d, None, "at {t} s");
        }
        v.fly_sample(&commands);
    }
    assert_eq!(e.skipped(), 400);
}

#[test]
fn a_failed_frame_rotor_starts_at_zero_and_is_never_raised() {
    let mut v = vehicle(Preset::HexaX, 5);
    v.control.set_failed(2, true).unwrap();
    v.gamma[2] = 0.0;
    let e = v.estimator();
    assert_eq!(e.gamma()[2], 0.0);
    assert!(e.failed(2) && !e.failed(0) && !e.failed(6));
    let flown = v.fly(10.0, None, e);
    assert!(flown.detections.is_empty(), "{:?}", flown.detections);
}

#[test]
fn invalid_parameters_are_refused() {
    let v = vehicle(Preset::QuadX, 1);
    let good = v.config();
    type Change = fn(&mut HealthConfig<f64>);
    let cases: [(Change, Error); 7] = [
        (|c| c.mass = 0.0, Error::InvalidMass),
        (|c| c.inertia.z = 1.0, Error::InvalidInertia),
        (|c| c.sample_time = 0.0, Error::InvalidSampleTime),
        (|c| c.gyro_noise = -1.0, Error::InvalidGain),
        (|c| c.smallest_loss = 0.0, Error::InvalidGain),
        (|c| c.failed_below = 1.5, Error::InvalidGain),
        (|c| c.random_walk = f64::NAN, Error::NonFiniteParameter),
    ];
    for (change, error) in cases {
        let mut c = good;
        change(&mut c);
        assert_eq!(RotorHealthEstimator::new(&v.control, c).unwrap_err(), error, "{c:?}");
    }
}

#[test]
fn f32_estimator_steps_and_stays_bounded() {
    let model = reference::paper_rotor_model::<f32>().unwrap();
    let frame = Multirotor::preset(Preset::QuadX, 0.17f32, model).unwrap();
    let m = MotorTimeConstants::new(0.011f32, 0.027).unwrap();
    let config = HealthConfig::new(0.503f32, Vector3::new(2.5e-3, 2.5e-3, 4e-3), m, 1e-3, 0.01, 0.05);
    let mut e = RotorHealthEstimator::new(&frame, config).unwrap();
    for k in 0..5000 {
        let s = ComplexField::sin(k as f32 * 0.01);
        let input = HealthInput {
            rate: Vector3::new(s, -s, 0.1 * s),
            specific_force_z: Some(9.81),
            commands: [0.03 + 0.1 * s; MAX_ROTORS],
        };
        e.step(&input).unwrap();
        for i in 0..4 {
            assert!((0.0..=GAMMA_MAX as f32).contains(&e.gamma()[i]));
            assert!(e.variance()[i].is_finite());
        }
    }
}

#[test]
fn the_start_up_transient_is_not_accumulated_into_an_alarm_at_arming() {
    // A hexa started 1.5 % off its hover command: the filters and the Kalman filter settle while
    // the detector is not armed; the CUSUMs stay at zero until then and nothing is raised after.
    for seed in 0..8 {
        let mut v = vehicle(Preset::HexaX, seed);
        for phi in v.nominal.iter_mut() {
            *phi *= 0.985;
        }
        let e = v.estimator();
        let armed = (5.0 * e.config().filter_time / TS) as usize;
        let mut early = v.estimator();
        let mut probe = vehicle(Preset::HexaX, seed);
        probe.nominal = v.nominal;
        for k in 0..armed {
            let (rate, acc) = probe.sense();
            let commands = probe.control(k as f64 * TS, &rate);
            early.step(&HealthInput { rate, specific_force_z: Some(acc), commands }).unwrap();
            probe.fly_sample(&commands);
            assert!(early.cusum().iter().all(|&g| g == 0.0), "tick {k}");
        }
        let flown = v.fly(2.0, None, e);
        assert!(flown.detections.is_empty(), "seed {seed}: {:?}", flown.detections);
    }
}

/// The start-up: the vehicle's motors sit at hover while the estimator starts its nominal thrusts
/// at the steady state of the first (excited) commands. Over many noise seeds, healthy quads and
/// hexas raise nothing in their first second, and no estimate leaves 1 by more than 0.05.
#[test]
fn a_healthy_start_up_raises_nothing() {
    let seeds = (0..40u64).map(|k| k.wrapping_mul(7919).wrapping_add(11840361280316965238));
    for seed in seeds {
        for preset in [Preset::QuadX, Preset::HexaX] {
            let mut v = vehicle(preset, seed);
            let e = v.estimator();
            let flown = v.fly(1.0, None, e);
            assert!(flown.detections.is_empty(), "{preset:?} seed {seed}: {:?}", flown.detections);
            let g = &flown.estimator.gamma()[..preset.rotors()];
            assert!(g.iter().all(|g| (g - 1.0).abs() < 0.05), "{preset:?} seed {seed}: γ̂ {g:?}");
        }
    }
}
