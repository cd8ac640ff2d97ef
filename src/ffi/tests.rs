//! Rust-side tests of the C layer (`cargo test --features ffi`): the C functions called from Rust
//! and compared with the core API. The C and C++ programs in `tests/c/` test the same functions
//! through the generated header.
use super::status::CORE_ERRORS;
use super::*;
use crate::reference;
use core::ffi::CStr;
use core::mem::MaybeUninit;
use core::ptr::{null, null_mut};

fn name(code: u32) -> &'static str {
    unsafe { CStr::from_ptr(rotormix_status_name(code)) }.to_str().unwrap()
}

fn describe(code: u32) -> &'static str {
    unsafe { CStr::from_ptr(rotormix_status_describe(code)) }.to_str().unwrap()
}

#[test]
fn status_codes_map_one_to_one_onto_core_errors() {
    for (i, e) in CORE_ERRORS.iter().enumerate() {
        let code = Status::from(*e) as u32;
        assert_eq!(code, i as u32 + 1, "{e:?}");
        assert_eq!(describe(code), e.describe());
        assert!(name(code).starts_with("ROTORMIX_STATUS_") && name(code) != "ROTORMIX_STATUS_UNKNOWN");
    }
    assert_eq!(Status::Ok as u32, 0);
    assert_eq!(name(0), "ROTORMIX_STATUS_OK");
    assert_eq!(name(19), "ROTORMIX_STATUS_NON_FINITE_INPUT");
    assert_eq!(
        (Status::NullPointer as u32, Status::InvalidArgument as u32, Status::NotInitialized as u32),
        (100, 101, 102)
    );
    assert_eq!(name(102), "ROTORMIX_STATUS_NOT_INITIALIZED");
    assert_eq!(name(20), "ROTORMIX_STATUS_INVALID_ROTOR");
    assert_eq!(name(21), "ROTORMIX_STATUS_UNKNOWN");
    assert_eq!(describe(99), "unknown status code");
}

#[test]
fn published_sizes_are_pinned() {
    // The ABI: changing one of these is a breaking change of the C interface.
    assert_eq!(size_of::<RotorModel>(), 1024);
    assert_eq!(size_of::<RotorSet>(), 1280);
    assert_eq!(size_of::<Airframe>(), 168);
    assert_eq!(size_of::<Mixer>(), 104);
    assert_eq!(size_of::<RateController>(), 120);
    assert_eq!(size_of::<TorqueEstimator>(), 48);
    assert_eq!(size_of::<Pipeline>(), 1664);
    assert_eq!(size_of::<PipelineConfig>(), 1704);
    assert_eq!(size_of::<Allocator>(), 1536);
    assert_eq!(size_of::<Allocation>(), 68);
    assert_eq!(size_of::<Multirotor>(), 1608);
    assert_eq!(size_of::<MultirotorAllocation>(), 184);
    assert_eq!(size_of::<MultirotorPipeline>(), 4808);
    assert_eq!(size_of::<MultirotorPipelineOutput>(), 224);
    assert_eq!(align_of::<Pipeline>(), 8);
    assert_eq!(size_of::<Status>(), 4);
}

fn paper_params() -> RotorParams {
    RotorParams {
        thrust: Quadratic { k2: 0.5, k1: 1.1, k0: 1.2 },
        torque_model: TorqueModel::Polynomial as u32,
        torque: Quadratic { k2: 0.00903, k1: 0.01929, k0: 0.01956 },
        kappa: 0.0,
        u_min: -1.0,
        u_max: 1.0,
    }
}

unsafe fn uninit<T>() -> T {
    MaybeUninit::<T>::zeroed().assume_init()
}

/// The reference pipeline configuration built through the C functions.
unsafe fn reference_config() -> PipelineConfig {
    let mut model: RotorModel = uninit();
    assert_eq!(rotormix_rotor_model_init(&mut model, &paper_params()), Status::Ok);
    let mut c: PipelineConfig = uninit();
    c.mass = 0.503;
    assert_eq!(rotormix_airframe_init_quad_x(&mut c.airframe, 0.17), Status::Ok);
    assert_eq!(rotormix_rotor_set_init_uniform(&mut c.rotors, &model), Status::Ok);
    c.motor = MotorTimeConstants { alpha_up: 0.011, alpha_down: 0.027 };
    c.sample_time = 0.001;
    let w: crate::lqr::LqrWeights<f32> = reference::paper_lqr_weights();
    let weights = LqrWeights { q_rate: arr3(&w.q_rate), q_torque: arr3(&w.q_torque), r: arr3(&w.r) };
    let s = rotormix_rate_controller_init_lqr(
        &mut c.controller,
        [2.5e-3, 2.5e-3, 4.0e-3].as_ptr(),
        &c.motor,
        &weights,
        0,
        0.0,
    );
    assert_eq!(s, Status::Ok);
    assert_eq!(rotormix_mixer_init_iterative(&mut c.mixer, 3, false), Status::Ok);
    c.saturation = SaturationConfig { scheme: SaturationScheme::Prioritizing as u32, assured_yaw_torque: 0.01 };
    c
}

#[test]
fn rotor_functions_match_the_core_and_check_their_arguments() {
    unsafe {
        let core_model = reference::paper_rotor_model::<f32>().unwrap();
        let mut m: RotorModel = uninit();
        assert_eq!(rotormix_rotor_model_init(&mut m, &paper_params()), Status::Ok);
        let mut x = 0.0_f32;
        assert_eq!(rotormix_rotor_thrust(&m, 0.3, &mut x), Status::Ok);
        assert_eq!(x, core_model.thrust(0.3));
        assert_eq!(rotormix_rotor_command(&m, 1.4, &mut x), Status::Ok);
        assert_eq!(x, core_model.command(1.4));
        assert_eq!(rotormix_rotor_kappa(&m, 1.4, &mut x), Status::Ok);
        assert_eq!(x, core_model.kappa(1.4));
        assert_eq!(rotormix_rotor_drag_torque(&m, 0.3, &mut x), Status::Ok);
        assert_eq!(x, core_model.drag_torque(0.3));
        x = 7.0;
        assert_eq!(rotormix_rotor_thrust(&m, f32::NAN, &mut x), Status::NonFiniteInput);
        assert_eq!(x, 7.0, "outputs are not written on error");
        assert_eq!(rotormix_rotor_thrust(null(), 0.3, &mut x), Status::NullPointer);
        assert_eq!(rotormix_rotor_thrust(&m, 0.3, null_mut()), Status::NullPointer);
        let zero: RotorModel = uninit();
        assert_eq!(rotormix_rotor_thrust(&zero, 0.3, &mut x), Status::NotInitialized);
        // A failed init marks the object uninitialized and names the reason.
        let mut p = paper_params();
        p.u_max = -1.0;
        assert_eq!(rotormix_rotor_model_init(&mut m, &p), Status::InvalidCommandRange);
        assert_eq!(rotormix_rotor_thrust(&m, 0.3, &mut x), Status::NotInitialized);
        p.torque_model = 5;
        assert_eq!(rotormix_rotor_model_init(&mut m, &p), Status::InvalidArgument);
        // f(u) = 1e-30 u + 1e30 is increasing, but f(u_min) == f(u_max) in f32: an empty range,
        // refused by the core.
        let flat = RotorParams {
            thrust: Quadratic { k2: 0.0, k1: 1e-30, k0: 1e30 },
            torque_model: TorqueModel::ConstantKappa as u32,
            kappa: 0.01,
            ..paper_params()
        };
        assert_eq!(rotormix_rotor_model_init(&mut m, &flat), Status::InvalidThrustRange);
        // A map that dips near idle is used on its increasing part, as the model file's is.
        let dip = RotorParams { thrust: Quadratic { k2: 0.22725, k1: -0.08345, k0: 0.03429 }, u_min: 0.0, ..flat };
        let t = crate::rotor::Quadratic::new(0.22725, -0.08345, 0.03429);
        let core_dip =
            crate::rotor::RotorModel::on_increasing_part(t, crate::rotor::DragTorqueMap::ConstantKappa(0.01), 0.0, 1.0)
                .unwrap();
        assert_eq!(rotormix_rotor_model_init(&mut m, &dip), Status::Ok);
        let mut lim = RotorLimits::default();
        assert_eq!(rotormix_rotor_model_limits(&m, &mut lim), Status::Ok);
        assert_eq!((lim.u_min, lim.u_max), core_dip.command_range());
        assert!(lim.u_min > 0.18);
        assert_eq!(rotormix_rotor_model_init(null_mut(), &p), Status::NullPointer);
        assert_eq!(rotormix_rotor_model_init(&mut m, null()), Status::NullPointer);
    }
}

#[test]
fn pipeline_step_matches_the_core_pipeline_and_faults_safely() {
    unsafe {
        let c = reference_config();
        let mut p: Pipeline = uninit();
        assert_eq!(rotormix_pipeline_init(&mut p, &c), Status::Ok);
        let mut core = crate::pipeline::Pipeline::new(reference::paper_pipeline_config::<f32>(0.001).unwrap()).unwrap();
        let mut out = PipelineOutput::default();
        for k in 0..30 {
            let yaw = if (5..15).contains(&k) { 40.0 } else { 0.3 };
            let input = PipelineInput {
                setpoint: RateSetpoint { rate: [0.1, -0.2, yaw], rate_derivative: [0.0, 1.0, 0.0] },
                collective_thrust: 9.81 + 0.1 * k as f32,
                rate: [0.01 * k as f32, 0.0, 0.1],
            };
            let expected = core
                .step(&crate::pipeline::PipelineInput {
                    setpoint: to_core_setpoint(&input.setpoint),
                    collective_thrust: input.collective_thrust,
                    rate: vec3(input.rate),
                })
                .unwrap();
            assert_eq!(rotormix_pipeline_step(&mut p, &input, &mut out), Status::Ok);
            assert_eq!(out.commands, expected.commands);
            assert_eq!(out.thrusts, expected.thrusts);
            assert_eq!(out.stages, expected.stages.0);
            assert_eq!(out.iterations, expected.iterations);
        }
        let good = out.commands;
        let mut bad = PipelineInput { collective_thrust: f32::NAN, ..PipelineInput::default() };
        assert_eq!(rotormix_pipeline_step(&mut p, &bad, &mut out), Status::NonFiniteInput);
        assert_eq!(out.commands, good);
        assert_eq!((out.stages, out.thrusts), (0, [0.0; 4]));
        bad.collective_thrust = 9.81;
        bad.rate[2] = f32::INFINITY;
        assert_eq!(rotormix_pipeline_step(&mut p, &bad, &mut out), Status::NonFiniteInput);
        assert_eq!(rotormix_pipeline_step(&mut p, null(), &mut out), Status::NullPointer);
        assert_eq!(out.commands, good, "a NULL input still yields the safe commands");
        assert_eq!(rotormix_pipeline_step(&mut p, &bad, null_mut()), Status::NullPointer);
        assert_eq!(rotormix_pipeline_step(null_mut(), &bad, &mut out), Status::NullPointer);
        let mut est = [0.0_f32; 4];
        assert_eq!(rotormix_pipeline_estimated_thrusts(&p, est.as_mut_ptr()), Status::Ok);
        assert_eq!(est, *core.estimator().thrusts(), "faults leave the estimator untouched");
    }
}

#[test]
fn pipeline_init_reports_the_reason_for_invalid_configuration() {
    unsafe {
        let good = reference_config();
        let mut p: Pipeline = uninit();
        let mut c = reference_config();
        c.mass = -1.0;
        assert_eq!(rotormix_pipeline_init(&mut p, &c), Status::InvalidMass);
        c = reference_config();
        c.sample_time = 0.0;
        assert_eq!(rotormix_pipeline_init(&mut p, &c), Status::InvalidSampleTime);
        c = reference_config();
        c.mixer = uninit();
        assert_eq!(rotormix_pipeline_init(&mut p, &c), Status::NotInitialized);
        c = reference_config();
        c.saturation.scheme = 2;
        assert_eq!(rotormix_pipeline_init(&mut p, &c), Status::InvalidArgument);
        let mut out = PipelineOutput::default();
        assert_eq!(rotormix_pipeline_step(&mut p, &PipelineInput::default(), &mut out), Status::NotInitialized);
        assert_eq!(rotormix_pipeline_init(&mut p, &good), Status::Ok);
        assert_eq!(rotormix_pipeline_init(null_mut(), &good), Status::NullPointer);
        assert_eq!(rotormix_pipeline_init(&mut p, null()), Status::NullPointer);
    }
}

#[test]
fn mixing_saturation_and_gains_match_the_core() {
    unsafe {
        let v = reference::paper_quadrotor::<f32>().unwrap();
        let c = reference_config();
        let w = Wrench { torque: [0.1, 0.05, 0.2], collective_thrust: 6.0 };
        let mut mix = Mix::default();
        assert_eq!(rotormix_mixer_solve(&c.mixer, &c.airframe, &c.rotors, &w, &mut mix), Status::Ok);
        let core_w = to_core_wrench(&w);
        let core_mix = crate::mixer::IterativeMixer::default().solve(&v.airframe, &v.rotors, &core_w);
        assert_eq!(mix.thrusts, core_mix.thrusts);
        let mut so = SaturationOutput::default();
        assert_eq!(rotormix_saturate(&c.saturation, &c.airframe, &c.rotors, &w, &mix, &mut so), Status::Ok);
        let core_sat = crate::saturation::Saturation::prioritizing(0.01).unwrap().apply(
            &v.airframe,
            &v.rotors,
            &core_w,
            &core_mix,
        );
        assert_eq!(so.thrusts, core_sat.thrusts);
        assert_eq!(so.stages, core_sat.stages.0);
        assert!(so.stages & STAGE_YAW != 0);
        let w_nan = Wrench { collective_thrust: f32::NAN, ..w };
        assert_eq!(rotormix_mixer_solve(&c.mixer, &c.airframe, &c.rotors, &w_nan, &mut mix), Status::NonFiniteInput);

        let weights: crate::lqr::LqrWeights<f32> = reference::paper_lqr_weights();
        let cw = LqrWeights { q_rate: arr3(&weights.q_rate), q_torque: arr3(&weights.q_torque), r: arr3(&weights.r) };
        let mut g = LqrGain::default();
        let j = [2.5e-3_f32, 2.5e-3, 4.0e-3];
        assert_eq!(rotormix_lqr_gain_continuous(j.as_ptr(), 0.019, &cw, &mut g), Status::Ok);
        let k = from_core_gain(&crate::lqr::body_rate_gain_continuous(&vec3(j), 0.019, &weights).unwrap());
        // The same computation through two call paths agrees to the last bits (1 ulp observed).
        assert_gains_close(&g, &k);
        assert_eq!(rotormix_lqr_gain_discrete(j.as_ptr(), 0.019, &cw, 0.001, null_mut()), Status::NullPointer);
        let bad_j = [1.0_f32, 1e-3, 1e-3];
        assert_eq!(rotormix_lqr_gain_continuous(bad_j.as_ptr(), 0.019, &cw, &mut g), Status::InvalidInertia);
        let mut gain = LqrGain::default();
        assert_eq!(rotormix_rate_controller_gain(&c.controller, &mut gain), Status::Ok);
        // The controller's α is (α_up + α_down)/2 computed in f32, within an ulp of 0.019.
        assert_gains_close(&gain, &g);
    }

    fn assert_gains_close(a: &LqrGain, b: &LqrGain) {
        for (x, y) in a.k.iter().flatten().zip(b.k.iter().flatten()) {
            assert!((x - y).abs() <= 4.0 * f32::EPSILON * y.abs().max(1e-6), "{x} vs {y}");
        }
    }
}

#[test]
fn fit_rotor_is_the_core_fit() {
    let m = reference::paper_rotor_model::<f32>().unwrap();
    let samples: [StandSample; 9] = core::array::from_fn(|k| {
        let u = -1.0 + 0.25 * k as f32;
        let e = if k % 2 == 0 { 1e-3 } else { -1e-3 };
        StandSample { command: u, thrust: m.thrust(u) + e, torque: m.drag_torque(u) - 0.02 * e }
    });
    let core_samples =
        samples.map(|s| crate::rotor::StandSample { command: s.command, thrust: s.thrust, torque: s.torque });
    let expected = crate::rotor::fit_rotor(&core_samples).unwrap();
    let mut fit = RotorFit::default();
    unsafe {
        assert_eq!(rotormix_fit_rotor(samples.as_ptr(), samples.len() as u32, &mut fit), Status::Ok);
        assert_eq!(fit.thrust.poly, from_core_quadratic(expected.thrust.poly));
        assert_eq!(fit.torque.poly, from_core_quadratic(expected.torque.poly));
        assert_eq!((fit.thrust.rms, fit.torque.max_abs), (expected.thrust.rms, expected.torque.max_abs));
        assert_eq!(fit.thrust.samples, 9);
        assert_eq!(rotormix_fit_rotor(samples.as_ptr(), 0, &mut fit), Status::NotEnoughSamples);
        assert_eq!(rotormix_fit_rotor(null(), 3, &mut fit), Status::NullPointer);
    }
}

/// The paper's rotor model and a hexa X of arm 0.17 m of it, through the C ABI.
unsafe fn paper_hexa() -> (RotorModel, Multirotor) {
    let mut model: RotorModel = uninit();
    assert_eq!(rotormix_rotor_model_init(&mut model, &paper_params()), Status::Ok);
    let mut hexa: Multirotor = uninit();
    assert_eq!(rotormix_multirotor_init_preset(&mut hexa, MultirotorPreset::HexaX as u32, 0.17, &model), Status::Ok);
    (model, hexa)
}

#[test]
fn multirotor_functions_match_the_core_for_a_hexa_with_a_failed_motor() {
    use crate::multirotor as mr;
    unsafe {
        let (model, mut hexa) = paper_hexa();
        assert_eq!(rotormix_multirotor_set_failed(&mut hexa, 2, true), Status::Ok);
        let mut core = mr::Multirotor::preset(mr::Preset::HexaX, 0.17_f32, *get(&model).unwrap()).unwrap();
        core.set_failed(2, true).unwrap();
        let w = Wrench { torque: [0.05, -0.02, 0.08], collective_thrust: 7.4 };
        let mut out: MultirotorAllocation = uninit();
        assert_eq!(rotormix_multirotor_allocate(&hexa, 3, 48, &w, &mut out), Status::Ok);
        let want = mr::MultirotorAllocator::default().allocate(&core, &super::airframe::to_core_wrench(&w)).unwrap();
        assert_eq!(out.thrusts, want.thrusts);
        assert_eq!(out.commands, want.commands);
        assert_eq!((out.gave_way, out.rotor_count, out.converged), (want.gave_way.0, 6, true));
        assert!(out.gave_way & AXIS_YAW != 0);
        assert_eq!(rotormix_multirotor_set_failed(&mut hexa, 6, true), Status::InvalidRotor);
        assert_eq!(rotormix_multirotor_init_preset(&mut hexa, 7, 0.17, &model), Status::InvalidArgument);
        assert_eq!(rotormix_multirotor_allocate(&hexa, 3, 48, &w, &mut out), Status::NotInitialized);
        assert_eq!(rotormix_multirotor_init(&mut hexa, 3, null(), null(), null(), &model), Status::InvalidRotor);
    }
}

#[test]
fn the_multirotor_pipeline_matches_the_core_tick_by_tick() {
    use crate::pipeline::multirotor as mp;
    unsafe {
        let (_, hexa) = paper_hexa();
        let j = [3.75e-3_f32, 3.75e-3, 6.0e-3];
        let motor = MotorTimeConstants { alpha_up: 0.011, alpha_down: 0.027 };
        let mut config: MultirotorPipelineConfig = core::mem::zeroed();
        config.mass = 0.7545;
        config.frame = hexa;
        config.iterations = 3;
        config.budget = 96;
        config.motor = motor;
        config.sample_time = 1e-3;
        config.use_health = true;
        assert_eq!(
            rotormix_rate_controller_init_proportional(&mut config.controller, j.as_ptr(), [20.0_f32; 3].as_ptr()),
            Status::Ok
        );
        assert_eq!(
            rotormix_health_config_default(&mut config.health, 0.7545, j.as_ptr(), &motor, 1e-3, 0.01, 0.05),
            Status::Ok
        );
        let mut pipe: MultirotorPipeline = uninit();
        assert_eq!(rotormix_multirotor_pipeline_init(&mut pipe, &config), Status::Ok);
        let mut core = mp::MultirotorPipeline::new(mp::MultirotorPipelineConfig {
            mass: 0.7545,
            frame: *get(&config.frame).unwrap(),
            allocator: crate::multirotor::MultirotorAllocator::default(),
            motor: super::rate_control::to_core_motor(&motor).unwrap(),
            sample_time: 1e-3,
            controller: *get(&config.controller).unwrap(),
            health: Some(super::health::to_core_config(&config.health).unwrap()),
        })
        .unwrap();
        for k in 0..50 {
            let rate = [0.01 * k as f32, -0.02, 0.3];
            let input = MultirotorPipelineInput {
                collective_thrust: 9.81 + 0.1 * k as f32,
                rate,
                specific_force_z: 9.7,
                has_specific_force: true,
                ..MultirotorPipelineInput::default()
            };
            let mut out: MultirotorPipelineOutput = uninit();
            assert_eq!(rotormix_multirotor_pipeline_step(&mut pipe, &input, &mut out), Status::Ok);
            let core_input = crate::pipeline::PipelineInput {
                setpoint: super::rate_control::to_core_setpoint(&input.setpoint),
                collective_thrust: input.collective_thrust,
                rate: super::vec3(rate),
            };
            let want = core.step(&core_input, Some(9.7)).unwrap();
            assert_eq!(out.allocation, super::multirotor::from_core_allocation(&want.allocation, 6), "tick {k}");
            assert_eq!(out.detection, super::health::from_core_detection(want.detection));
        }
        let mut fitness = [0.0_f32; 12];
        assert_eq!(rotormix_multirotor_pipeline_fitness(&pipe, fitness.as_mut_ptr(), null_mut()), Status::Ok);
        assert_eq!(&fitness, core.frame().fitness());
    }
}

#[test]
fn health_functions_match_the_core_and_detect_a_lost_hexa_motor() {
    use crate::health as h;
    use crate::multirotor as mr;
    unsafe {
        let (model, hexa) = paper_hexa();
        let motor = MotorTimeConstants { alpha_up: 0.011, alpha_down: 0.027 };
        let j = [3.75e-3_f32, 3.75e-3, 6e-3];
        let mut config: HealthConfig = uninit();
        assert_eq!(
            rotormix_health_config_default(&mut config, 0.7545, j.as_ptr(), &motor, 1e-3, 0.01, 0.05),
            Status::Ok
        );
        let mut e: HealthEstimator = uninit();
        assert_eq!(rotormix_health_init(&mut e, &hexa, &config), Status::Ok);
        let frame = mr::Multirotor::preset(mr::Preset::HexaX, 0.17_f32, *get(&model).unwrap()).unwrap();
        let m = crate::rate_control::MotorTimeConstants::new(0.011_f32, 0.027).unwrap();
        let core_config = h::HealthConfig::new(0.7545_f32, Vector3::new(j[0], j[1], j[2]), m, 1e-3, 0.01, 0.05);
        assert_eq!(super::health::to_core_config(&config).unwrap(), core_config);
        let mut core = h::RotorHealthEstimator::new(&frame, core_config).unwrap();
        // Rotor 4's thrust is gone from tick 100 on while its command stays: the body rolls and
        // pitches by the missing 1.85 N at its arm, and both estimators see the same samples.
        let mut rate = Vector3::<f32>::zeros();
        let [x, y] = frame.position(3).unwrap();
        let mut detection: HealthDetection = uninit();
        let mut found = None;
        for k in 0..400u64 {
            if k >= 100 {
                rate += Vector3::new(-y / j[0], x / j[1], 0.0) * 1.85 * 1e-3;
            }
            let input = HealthInput {
                rate: [rate.x, rate.y, rate.z],
                specific_force_z: if k >= 100 { 7.4 * 5.0 / 6.0 / 0.7545 } else { 7.4 / 0.7545 },
                has_specific_force: true,
                commands: [frame.model().command(7.4 / 6.0); 12],
            };
            assert_eq!(rotormix_health_step(&mut e, &input, &mut detection), Status::Ok);
            let want = core
                .step(&h::HealthInput {
                    rate,
                    specific_force_z: Some(input.specific_force_z),
                    commands: input.commands,
                })
                .unwrap();
            assert_eq!(detection, super::health::from_core_detection(want), "tick {k}");
            if detection.detected && found.is_none() {
                found = Some(detection);
            }
        }
        let d = found.expect("the lost motor is detected");
        assert_eq!(d.rotor, 3);
        assert!(d.tick >= 100 && d.tick < 200, "{d:?}");
        let (mut gamma, mut variance, mut failed) = ([0.0_f32; 12], [0.0_f32; 12], [false; 12]);
        assert_eq!(
            rotormix_health_gamma(&e, gamma.as_mut_ptr(), variance.as_mut_ptr(), failed.as_mut_ptr()),
            Status::Ok
        );
        assert_eq!((gamma, variance), (*core.gamma(), core.variance()));
        assert_eq!(failed[3], core.failed(3));
        let mut last: HealthDetection = uninit();
        assert_eq!(rotormix_health_last_detection(&e, &mut last), Status::Ok);
        assert_eq!(last, super::health::from_core_detection(core.detection()));
        // Errors: nothing is written, the estimate is unchanged.
        let bad = HealthInput { rate: [f32::NAN, 0.0, 0.0], ..HealthInput::default() };
        detection.rotor = 42;
        assert_eq!(rotormix_health_step(&mut e, &bad, &mut detection), Status::NonFiniteInput);
        assert_eq!(detection.rotor, 42);
        assert_eq!(rotormix_health_gamma(&e, gamma.as_mut_ptr(), null_mut(), null_mut()), Status::Ok);
        assert_eq!(gamma, *core.gamma());
        assert_eq!(rotormix_health_reset(&mut e, [1.0_f32; 12].as_ptr()), Status::Ok);
        assert_eq!(rotormix_health_last_detection(&e, &mut last), Status::Ok);
        assert!(!last.detected);
        assert_eq!(rotormix_health_gamma(&e, null_mut(), null_mut(), null_mut()), Status::NullPointer);
        config.mass = -1.0;
        assert_eq!(rotormix_health_init(&mut e, &hexa, &config), Status::InvalidMass);
        assert_eq!(rotormix_health_step(&mut e, &bad, &mut detection), Status::NotInitialized);
        assert_eq!(rotormix_health_init(&mut e, null(), &config), Status::NullPointer);
    }
}
