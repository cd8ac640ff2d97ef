//! Feeds arbitrary floats (any bit pattern: NaN, ±∞, subnormals, huge values) to the C entry
//! points and checks the C contract: no panic (a panic aborts the fuzzer), motor commands always
//! finite and inside [u_min, u_max], thrusts inside the rotor limits, only documented statuses.
#![no_main]

use libfuzzer_sys::fuzz_target;
use rotormix::ffi::*;
use std::mem::MaybeUninit;

struct Floats<'a>(&'a [u8]);

impl Floats<'_> {
    fn next(&mut self) -> f32 {
        if self.0.len() < 4 {
            return 0.0;
        }
        let (head, tail) = self.0.split_at(4);
        self.0 = tail;
        f32::from_le_bytes([head[0], head[1], head[2], head[3]])
    }
    fn byte(&mut self) -> u8 {
        match self.0.split_first() {
            Some((b, tail)) => {
                self.0 = tail;
                *b
            }
            None => 0,
        }
    }
    fn arr<const N: usize>(&mut self) -> [f32; N] {
        core::array::from_fn(|_| self.next())
    }
}

unsafe fn zeroed<T>() -> T {
    MaybeUninit::<T>::zeroed().assume_init()
}

fn documented(s: Status) -> bool {
    (s as u32) <= 19
        || matches!(
            s,
            Status::NullPointer | Status::InvalidArgument | Status::NotInitialized
        )
}

fuzz_target!(|data: &[u8]| {
    let mut f = Floats(data);
    unsafe {
        // A configuration that is sometimes the reference vehicle and sometimes fuzzed.
        let fuzz_config = f.byte() & 1 == 1;
        let mut params = RotorParams {
            thrust: Quadratic {
                k2: 0.5,
                k1: 1.1,
                k0: 1.2,
            },
            torque_model: 0,
            torque: Quadratic {
                k2: 0.00903,
                k1: 0.01929,
                k0: 0.01956,
            },
            kappa: 0.016,
            u_min: -1.0,
            u_max: 1.0,
        };
        let mut fitness = [1.0_f32; 4];
        let mut assured = 0.01_f32;
        let mut iterations = 3_u8;
        if fuzz_config {
            params.thrust = Quadratic {
                k2: f.next(),
                k1: f.next(),
                k0: f.next(),
            };
            params.torque = Quadratic {
                k2: f.next(),
                k1: f.next(),
                k0: f.next(),
            };
            params.torque_model = f.byte() as u32 % 3;
            params.kappa = f.next();
            params.u_min = f.next();
            params.u_max = f.next();
            fitness = f.arr();
            assured = f.next();
            iterations = f.byte();
        }
        let mut model: RotorModel = zeroed();
        let s = rotormix_rotor_model_init(&mut model, &params);
        assert!(documented(s));
        if s != Status::Ok {
            return;
        }
        let mut limits = RotorLimits::default();
        assert_eq!(rotormix_rotor_model_limits(&model, &mut limits), Status::Ok);
        let mut x = 0.0_f32;
        let probe = f.next();
        if rotormix_rotor_command(&model, probe, &mut x) == Status::Ok {
            assert!(x.is_finite() && x >= limits.u_min && x <= limits.u_max);
        }
        assert!(documented(rotormix_rotor_kappa(&model, probe, &mut x)));
        let mut c: PipelineConfig = zeroed();
        c.mass = if fuzz_config { f.next() } else { 0.503 };
        let inertia: [f32; 3] = if fuzz_config {
            f.arr()
        } else {
            [2.5e-3, 2.5e-3, 4.0e-3]
        };
        c.motor = MotorTimeConstants {
            alpha_up: 0.011,
            alpha_down: 0.027,
        };
        c.sample_time = 0.001;
        if rotormix_airframe_init_quad_x(&mut c.airframe, 0.17) != Status::Ok
            || rotormix_rotor_set_init(&mut c.rotors, &model, fitness.as_ptr()) != Status::Ok
        {
            return;
        }
        let weights = LqrWeights {
            q_rate: [2.5e-3, 2.5e-3, 1.6e-3],
            q_torque: [1e-6; 3],
            r: [1.0; 3],
        };
        let kind = f.byte();
        let s = match kind % 3 {
            0 => rotormix_rate_controller_init_lqr(
                &mut c.controller,
                inertia.as_ptr(),
                &c.motor,
                &weights,
                0,
                0.0,
            ),
            1 => rotormix_rate_controller_init_lqr(
                &mut c.controller,
                inertia.as_ptr(),
                &c.motor,
                &weights,
                1,
                0.001,
            ),
            _ => rotormix_rate_controller_init_proportional(
                &mut c.controller,
                inertia.as_ptr(),
                [20.0_f32, 20.0, 10.0].as_ptr(),
            ),
        };
        assert!(documented(s));
        let s = if kind & 4 == 0 {
            rotormix_mixer_init_iterative(&mut c.mixer, iterations, kind & 8 != 0)
        } else {
            rotormix_mixer_init_one_shot(&mut c.mixer, &c.airframe, 0.0165)
        };
        assert!(documented(s));
        c.saturation = SaturationConfig {
            scheme: (kind as u32 >> 4) % 2,
            assured_yaw_torque: assured,
        };
        let mut p: Pipeline = zeroed();
        let s = rotormix_pipeline_init(&mut p, &c);
        assert!(documented(s));
        if s != Status::Ok {
            return;
        }
        let mut lower = [0.0_f32; 4];
        let mut upper = [0.0_f32; 4];
        assert_eq!(
            rotormix_rotor_set_limits(&c.rotors, lower.as_mut_ptr(), upper.as_mut_ptr()),
            Status::Ok
        );
        // Ticks of arbitrary inputs.
        while f.0.len() >= 40 {
            let input = PipelineInput {
                setpoint: RateSetpoint {
                    rate: f.arr(),
                    rate_derivative: f.arr(),
                },
                collective_thrust: f.next(),
                rate: f.arr(),
            };
            let mut out = PipelineOutput::default();
            let s = rotormix_pipeline_step(&mut p, &input, &mut out);
            assert!(
                s == Status::Ok || s == Status::NonFiniteInput,
                "status {s:?}"
            );
            for i in 0..4 {
                let u = out.commands[i];
                assert!(
                    u.is_finite() && u >= limits.u_min && u <= limits.u_max,
                    "command {u}"
                );
                if s == Status::Ok {
                    let t = out.thrusts[i];
                    assert!(
                        t.is_finite() && t >= lower[i] && t <= upper[i],
                        "thrust {t} not in [{}, {}]",
                        lower[i],
                        upper[i]
                    );
                }
            }
        }
    }
});
