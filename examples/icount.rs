//! Instruction-count driver for `scripts/icount.sh`: runs one kernel of the benchmark suite `N` times
//! on the same tables as `benches/core.rs`, so that callgrind's instruction total of a run with
//! `N` calls minus that of a run with `M` calls, divided by `N - M`, is the cost of one call.
//!
//! ```text
//! cargo run --release --example icount -- <kernel> <f32|f64> <calls>
//! cargo run --release --example icount -- list
//! ```

#[path = "../benches/common/mod.rs"]
mod common;

use common::{Fixture, Scenario, TABLE};
use rotormix::mixer::IterativeMixer;
use rotormix::saturation::{collective_thrust_saturation, thrust_clipping, yaw_torque_saturation, Saturation};
use rotormix::Real;
use std::hint::black_box;

/// The kernels, named as in the criterion suite (without the scalar type).
const KERNELS: &[&str] = &[
    "noop",
    "rotor/thrust_f(u)",
    "rotor/command_u(f)",
    "rotor/kappa(f)",
    "mixer/one_shot",
    "mixer/iterative_1",
    "mixer/iterative_2",
    "mixer/iterative_3",
    "mixer/iterative_5",
    "algorithm1/stage1_yaw_torque_saturation",
    "algorithm1/stage2_collective_thrust_saturation",
    "algorithm1/stage3_thrust_clipping",
    "algorithm1/mix3_and_saturation/hover",
    "algorithm1/mix3_and_saturation/aggressive",
    "algorithm1/mix3_and_saturation/fig9",
    "rate_control/lqr_torque",
    "rate_control/estimator_step_and_torque",
    "pipeline/step/hover",
    "pipeline/step/aggressive",
    "pipeline/step/fig9",
    #[cfg(feature = "ffi")]
    "pipeline/ffi_step/hover",
    #[cfg(feature = "ffi")]
    "pipeline/ffi_step/aggressive",
    #[cfg(feature = "ffi")]
    "pipeline/ffi_step/fig9",
    "lqr/gain_continuous",
    "lqr/gain_discrete_1ms",
    "hotpath/rust/const/unsat",
    "hotpath/rust/const/sat",
    "hotpath/rust/kappa/unsat",
    "hotpath/rust/kappa/sat",
    #[cfg(feature = "ffi")]
    "hotpath/c/const/unsat",
    #[cfg(feature = "ffi")]
    "hotpath/c/const/sat",
    #[cfg(feature = "ffi")]
    "hotpath/c/kappa/unsat",
    #[cfg(feature = "ffi")]
    "hotpath/c/kappa/sat",
    "multirotor/n4/unsat/healthy",
    "multirotor/n4/unsat/failed",
    "multirotor/n4/sat/healthy",
    "multirotor/n4/sat/failed",
    "multirotor/n6/unsat/healthy",
    "multirotor/n6/unsat/failed",
    "multirotor/n6/sat/healthy",
    "multirotor/n6/sat/failed",
    "multirotor/n8/unsat/healthy",
    "multirotor/n8/unsat/failed",
    "multirotor/n8/sat/healthy",
    "multirotor/n8/sat/failed",
    "multirotor/n12/unsat/healthy",
    "multirotor/n12/unsat/failed",
    "multirotor/n12/sat/healthy",
    "multirotor/n12/sat/failed",
];

/// Calls `f` on the table's entries in turn, `calls` times; the same loop as the criterion suite
/// (`N` is a power of two).
#[inline(never)]
fn cycle<X, R, const N: usize>(calls: usize, table: &[X; N], mut f: impl FnMut(&X) -> R) {
    for i in 0..calls {
        black_box(f(black_box(&table[i & (N - 1)])));
    }
}

fn assured<T: Real>(s: &Saturation<T>) -> T {
    match *s {
        Saturation::Prioritizing { assured_yaw_torque } => assured_yaw_torque,
        Saturation::Clipping => T::zero(),
    }
}

fn run<T: Real>(kernel: &str, calls: usize) -> Result<(), String> {
    let fx = Fixture::<T>::new();
    let m = *fx.model();
    let (frame, rotors) = (*fx.airframe(), fx.configs[0].rotors);
    let fig9 = fx.configs[Scenario::Fig9 as usize];
    let scenario = |name: &str| Scenario::ALL.into_iter().find(|s| name.ends_with(s.name()));
    match kernel {
        "noop" => cycle(calls, &fx.thrusts, |&f| f),
        "rotor/thrust_f(u)" => cycle(calls, &fx.commands, |&u| m.thrust(u)),
        "rotor/command_u(f)" => cycle(calls, &fx.thrusts, |&f| m.command(f)),
        "rotor/kappa(f)" => cycle(calls, &fx.thrusts, |&f| m.kappa(f)),
        "mixer/one_shot" => cycle(calls, &fx.unsaturated, |w| fx.one_shot.thrusts(w)),
        k if k.starts_with("mixer/iterative_") => {
            let n: u8 = k.trim_start_matches("mixer/iterative_").parse().map_err(|_| k.to_string())?;
            let mixer = IterativeMixer::new(n).map_err(|e| e.to_string())?.always_iterate();
            cycle(calls, &fx.unsaturated, |w| mixer.solve(&frame, &rotors, w))
        }
        "algorithm1/stage1_yaw_torque_saturation" => {
            let a = assured(&fig9.saturation);
            cycle(calls, &fx.stages.yaw, |(mix, yaw)| yaw_torque_saturation(&fig9.airframe, &fig9.rotors, *yaw, a, mix))
        }
        "algorithm1/stage2_collective_thrust_saturation" => {
            cycle(calls, &fx.stages.collective, |f| collective_thrust_saturation(&fig9.airframe, &fig9.rotors, f))
        }
        "algorithm1/stage3_thrust_clipping" => cycle(calls, &fx.stages.clipping, |f| thrust_clipping(&fig9.rotors, f)),
        k if k.starts_with("algorithm1/mix3_and_saturation/") => {
            let s = scenario(k).ok_or_else(|| k.to_string())?;
            let c = fx.configs[s as usize];
            cycle(calls, &fx.wrenches[s as usize], |w| {
                let mix = c.mixer.solve(&c.airframe, &c.rotors, w);
                c.saturation.apply(&c.airframe, &c.rotors, w, &mix)
            })
        }
        "rate_control/lqr_torque" => {
            let lqr = fx.lqr();
            let a = Scenario::Aggressive as usize;
            let table: [_; TABLE] =
                core::array::from_fn(|k| (fx.inputs[a][k], fx.wrenches[a][(k + 1) & (TABLE - 1)].torque));
            cycle(calls, &table, |(i, eta)| lqr.torque(&i.setpoint, &i.rate, eta))
        }
        "rate_control/estimator_step_and_torque" => {
            let mut est = fx.estimator();
            cycle(calls, &fx.estimator_states, |f| {
                est.step(f);
                est.torque(&frame, &rotors)
            })
        }
        k if k.starts_with("pipeline/step/") => {
            let s = scenario(k).ok_or_else(|| k.to_string())?;
            let mut p = fx.pipeline(s);
            cycle(calls, &fx.inputs[s as usize], |i| p.step(i))
        }
        #[cfg(feature = "ffi")]
        k if k.starts_with("pipeline/ffi_step/") => {
            ffi_step::<T>(&fx, scenario(k).ok_or_else(|| k.to_string())?, calls)?
        }
        "lqr/gain_continuous" | "lqr/gain_discrete_1ms" => {
            let (j, alpha, w) = common::lqr_problem::<T>();
            let ts = T::lit(common::SAMPLE_TIME);
            let continuous = kernel == "lqr/gain_continuous";
            cycle(calls, &[(); TABLE], |_| {
                if continuous {
                    rotormix::lqr::body_rate_gain_continuous(&j, alpha, &w)
                } else {
                    rotormix::lqr::body_rate_gain_discrete(&j, alpha, &w, ts)
                }
            })
        }
        k if k.starts_with("hotpath/") => hotpath::<T>(k, calls)?,
        k if k.starts_with("multirotor/") => multirotor::<T>(k, calls)?,
        other => return Err(format!("unknown kernel {other:?}; `list` shows them")),
    }
    Ok(())
}

/// `hotpath/{rust,c}/{const,kappa}/{unsat,sat}`: one allocation (mixer, Algorithm 1, commands) per
/// call on the PX4-comparison setup (`common::hotpath`), through the Rust API or the one C call
/// (f32 only).
fn hotpath<T: Real>(kernel: &str, calls: usize) -> Result<(), String> {
    use common::hotpath::{allocator, demands, Kappa};
    if core::any::type_name::<T>() != "f32" {
        return Err("the hot-path comparison is f32 only".into());
    }
    let parts: Vec<&str> = kernel.split('/').collect();
    let kappa = Kappa::ALL.into_iter().find(|k| parts.get(2) == Some(&k.name())).ok_or(kernel)?;
    let set = match parts.get(3) {
        Some(&"unsat") => 0,
        Some(&"sat") => 1,
        _ => return Err(kernel.into()),
    };
    let table = demands()[set];
    // The allocator is black_box'ed on every call, as a control loop's state is between ticks, so
    // that nothing of a call is hoisted out of the loop; the C function is called through a
    // black_box'ed pointer, as a C caller calls it (never inlined).
    match parts.get(1) {
        Some(&"rust") => {
            let a = allocator(kappa);
            cycle(calls, &table, |w| black_box(&a).allocate(w));
        }
        #[cfg(feature = "ffi")]
        Some(&"c") => {
            let table = table.map(|w| common::c_abi::wrench(&w));
            let allocate = black_box(rotormix::ffi::rotormix_allocate as common::c_abi::AllocateFn);
            // SAFETY: the allocator is initialized before use; all pointers are to live locals.
            unsafe {
                let a = common::c_abi::allocator(kappa);
                let mut out = rotormix::ffi::Allocation::default();
                cycle(calls, &table, |w| allocate(black_box(&a), w, &mut out));
            }
        }
        _ => return Err(kernel.into()),
    }
    Ok(())
}

/// The pipeline step through the C ABI (f32 only: the ABI's type).
#[cfg(feature = "ffi")]
fn ffi_step<T: Real>(_: &Fixture<T>, s: Scenario, calls: usize) -> Result<(), String> {
    use rotormix::ffi::*;
    if core::any::type_name::<T>() != "f32" {
        return Err("the C ABI is f32 only".into());
    }
    let fx = Fixture::<f32>::new();
    let table: [PipelineInput; TABLE] = core::array::from_fn(|k| common::c_abi::input(&fx.inputs[s as usize][k]));
    // SAFETY: the pipeline is initialized by rotormix_pipeline_init before any step; all pointers
    // are to live locals.
    unsafe {
        let cfg = common::c_abi::config(s);
        let mut p: Pipeline = core::mem::MaybeUninit::zeroed().assume_init();
        common::c_abi::ok(rotormix_pipeline_init(&mut p, &cfg));
        let mut out = PipelineOutput::default();
        cycle(calls, &table, |i| rotormix_pipeline_step(&mut p, i, &mut out));
    }
    Ok(())
}

/// `multirotor/n<N>/<unsat|sat>/<healthy|failed>`: the N-rotor allocation on the tables of
/// `benches/multirotor.rs`.
fn multirotor<T: Real>(kernel: &str, calls: usize) -> Result<(), String> {
    let parts: Vec<&str> = kernel.split('/').collect();
    let (Some(n), Some(&load), Some(&health)) =
        (parts.get(1).and_then(|p| p.trim_start_matches('n').parse().ok()), parts.get(2), parts.get(3))
    else {
        return Err(kernel.into());
    };
    let frame = common::multirotor::frame::<T>(n, health == "failed");
    let table = common::multirotor::demands::<T>(n, load == "sat");
    let allocator = rotormix::multirotor::MultirotorAllocator::default();
    cycle(calls, &table, |w| allocator.allocate(&frame, w));
    Ok(())
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    if args.first().map(String::as_str) == Some("list") {
        KERNELS.iter().for_each(|k| println!("{k}"));
        return;
    }
    let usage = "usage: icount <kernel> <f32|f64> <calls>  |  icount list";
    let (Some(kernel), Some(ty), Some(calls)) = (args.first(), args.get(1), args.get(2).and_then(|n| n.parse().ok()))
    else {
        eprintln!("{usage}");
        std::process::exit(2);
    };
    let result = match ty.as_str() {
        "f32" => run::<f32>(kernel, calls),
        "f64" => run::<f64>(kernel, calls),
        _ => Err(usage.to_string()),
    };
    if let Err(e) = result {
        eprintln!("{e}");
        std::process::exit(2);
    }
}
