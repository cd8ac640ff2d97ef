//! The criterion suite of issue 4: every kernel of the low-level pipeline in f32 and f64, on inputs
//! from realistic flight (see `common/mod.rs`), cycled through a table and `black_box`ed.
//!
//! `cargo bench --bench core` runs it all (a few minutes); `cargo bench --bench core -- f32/` runs
//! only the f32 half, `-- algorithm1` one group. The deterministic counterpart is
//! `scripts/icount.sh` (instructions per call under callgrind).

mod common;

use common::{lqr_problem, Fixture, Scenario, TABLE};
use criterion::{criterion_group, criterion_main, Bencher, Criterion};
use rotormix::lqr::{body_rate_gain_continuous, body_rate_gain_discrete};
use rotormix::mixer::IterativeMixer;
use rotormix::saturation::{collective_thrust_saturation, thrust_clipping, yaw_torque_saturation, Saturation};
use rotormix::Real;
use std::hint::black_box;
use std::time::Duration;

/// Runs `f` on the table's entries in turn; the entry is `black_box`ed so nothing is folded away,
/// and the masked index needs no bounds check (`N` is a power of two).
fn cycle<X, R, const N: usize>(b: &mut Bencher, table: &[X; N], mut f: impl FnMut(&X) -> R) {
    let mut i = 0usize;
    b.iter(|| {
        let x = black_box(&table[i & (N - 1)]);
        i = i.wrapping_add(1);
        f(x)
    });
}

fn assured_yaw_torque<T: Real>(s: &Saturation<T>) -> T {
    match *s {
        Saturation::Prioritizing { assured_yaw_torque } => assured_yaw_torque,
        Saturation::Clipping => T::zero(),
    }
}

/// Rotor model: f(u) (eq. 3), u(f) (eq. 3 inverted), κ(f) (eq. 5).
fn rotor<T: Real>(c: &mut Criterion, fx: &Fixture<T>, ty: &str) {
    let mut g = c.benchmark_group("rotor");
    let m = *fx.model();
    g.bench_function(format!("{ty}/thrust_f(u)"), |b| cycle(b, &fx.commands, |&u| m.thrust(u)));
    g.bench_function(format!("{ty}/command_u(f)"), |b| cycle(b, &fx.thrusts, |&f| m.command(f)));
    g.bench_function(format!("{ty}/kappa(f)"), |b| cycle(b, &fx.thrusts, |&f| m.kappa(f)));
    g.finish();
}

/// One-shot mixer (constant κ, precomputed inverse) and the iterative mixer at 1, 2, 3, 5 iterations.
fn mixers<T: Real>(c: &mut Criterion, fx: &Fixture<T>, ty: &str) {
    let mut g = c.benchmark_group("mixer");
    let (frame, rotors) = (fx.airframe(), &fx.configs[0].rotors);
    let one_shot = fx.one_shot;
    g.bench_function(format!("{ty}/one_shot"), |b| cycle(b, &fx.unsaturated, |w| one_shot.thrusts(w)));
    for n in [1u8, 2, 3, 5] {
        let mixer = IterativeMixer::new(n).expect("iterations").always_iterate();
        g.bench_function(format!("{ty}/iterative_{n}"), |b| {
            cycle(b, &fx.unsaturated, |w| mixer.solve(frame, rotors, w))
        });
    }
    g.finish();
}

/// Each stage of Algorithm 1 on inputs that make it act, and the whole of it (3-iteration mix +
/// `Saturation::apply`) per scenario.
fn algorithm1<T: Real>(c: &mut Criterion, fx: &Fixture<T>, ty: &str) {
    let mut g = c.benchmark_group("algorithm1");
    let cfg = &fx.configs[Scenario::Fig9 as usize];
    let (frame, rotors) = (&cfg.airframe, &cfg.rotors);
    let assured = assured_yaw_torque(&cfg.saturation);
    let st = &fx.stages;
    g.bench_function(format!("{ty}/stage1_yaw_torque_saturation"), |b| {
        cycle(b, &st.yaw, |(mix, yaw)| yaw_torque_saturation(frame, rotors, *yaw, assured, mix))
    });
    g.bench_function(format!("{ty}/stage2_collective_thrust_saturation"), |b| {
        cycle(b, &st.collective, |f| collective_thrust_saturation(frame, rotors, f))
    });
    g.bench_function(format!("{ty}/stage3_thrust_clipping"), |b| {
        cycle(b, &st.clipping, |f| thrust_clipping(rotors, f))
    });
    for s in Scenario::ALL {
        let cfg = fx.configs[s as usize];
        g.bench_function(format!("{ty}/mix3_and_saturation/{}", s.name()), |b| {
            cycle(b, &fx.wrenches[s as usize], |w| {
                let mix = cfg.mixer.solve(&cfg.airframe, &cfg.rotors, w);
                cfg.saturation.apply(&cfg.airframe, &cfg.rotors, w, &mix)
            })
        });
    }
    g.finish();
}

/// The body-rate controller step (eq. 12) and the torque estimator (eq. 7 + eq. 1) it uses.
fn rate_control<T: Real>(c: &mut Criterion, fx: &Fixture<T>, ty: &str) {
    let mut g = c.benchmark_group("rate_control");
    let lqr = fx.lqr();
    let inputs = &fx.inputs[Scenario::Aggressive as usize];
    let torques = fx.wrenches[Scenario::Aggressive as usize].map(|w| w.torque);
    let table: [_; TABLE] = core::array::from_fn(|k| (inputs[k], torques[(k + 1) & (TABLE - 1)]));
    g.bench_function(format!("{ty}/lqr_torque"), |b| {
        cycle(b, &table, |(i, eta)| lqr.torque(&i.setpoint, &i.rate, eta))
    });
    let (frame, rotors) = (fx.airframe(), &fx.configs[0].rotors);
    let mut est = fx.estimator();
    g.bench_function(format!("{ty}/estimator_step_and_torque"), |b| {
        cycle(b, &fx.estimator_states, |f| {
            est.step(f);
            est.torque(frame, rotors)
        })
    });
    g.finish();
}

/// The whole low-level step: estimator torque, LQR rate controller, 3-iteration mixer, Algorithm 1,
/// motor commands, finiteness checks.
fn pipeline<T: Real>(c: &mut Criterion, fx: &Fixture<T>, ty: &str) {
    let mut g = c.benchmark_group("pipeline");
    for s in Scenario::ALL {
        let mut p = fx.pipeline(s);
        g.bench_function(format!("{ty}/step/{}", s.name()), |b| cycle(b, &fx.inputs[s as usize], |i| p.step(i)));
    }
    g.finish();
}

/// The pipeline step through the C ABI (`src/ffi/`, feature `ffi`; f32, the ABI's type): the same
/// configurations and inputs as `pipeline`, built and stepped only through `extern "C"` functions.
/// `cargo bench --features ffi --bench core -- ffi`.
#[cfg(feature = "ffi")]
mod ffi_bench {
    use super::*;
    use common::c_abi::{config, input, ok};
    use rotormix::ffi::*;

    pub fn pipeline(c: &mut Criterion, fx: &Fixture<f32>) {
        let mut g = c.benchmark_group("pipeline");
        for s in Scenario::ALL {
            let table: [PipelineInput; TABLE] = core::array::from_fn(|k| input(&fx.inputs[s as usize][k]));
            // SAFETY: the pipeline object is initialized by rotormix_pipeline_init before any step;
            // every pointer passed is to a live local.
            unsafe {
                let cfg = config(s);
                let mut p: Pipeline = core::mem::MaybeUninit::zeroed().assume_init();
                ok(rotormix_pipeline_init(&mut p, &cfg));
                let mut out = PipelineOutput::default();
                g.bench_function(format!("f32/ffi_step/{}", s.name()), |b| {
                    cycle(b, &table, |i| rotormix_pipeline_step(&mut p, i, &mut out))
                });
            }
        }
        g.finish();
    }
}

/// The PX4-comparison setup (`common::hotpath`: quad X at (±1, ±1) m, 1 N linear rotors, constant
/// κ or κ(f), 3-iteration mixer, Algorithm 1): one allocation per call through the Rust API, and
/// (feature `ffi`) through the one C call, on the unsaturated and the saturating set. The
/// allocator is `black_box`ed on every call and the C function called through a `black_box`ed
/// pointer, as in `examples/icount.rs`. Ids `hotpath/{rust,c}/{const,kappa}/{unsat,sat}`.
fn hotpath(c: &mut Criterion) {
    use common::hotpath::{allocator, demands, Kappa};
    let mut g = c.benchmark_group("hotpath");
    let sets = demands();
    for kappa in Kappa::ALL {
        for (set, name) in sets.iter().zip(["unsat", "sat"]) {
            let a = allocator(kappa);
            g.bench_function(format!("rust/{}/{name}", kappa.name()), |b| cycle(b, set, |w| black_box(&a).allocate(w)));
            #[cfg(feature = "ffi")]
            {
                use rotormix::ffi::{rotormix_allocate, Allocation};
                let table = set.map(|w| common::c_abi::wrench(&w));
                let allocate = black_box(rotormix_allocate as common::c_abi::AllocateFn);
                // SAFETY: the allocator is initialized before use; all pointers are to live locals.
                let a = unsafe { common::c_abi::allocator(kappa) };
                let mut out = Allocation::default();
                g.bench_function(format!("c/{}/{name}", kappa.name()), |b| {
                    cycle(b, &table, |w| unsafe { allocate(black_box(&a), w, &mut out) })
                });
            }
        }
    }
    g.finish();
}

/// LQR gain synthesis (eqs. 9–11): continuous (as in the paper) and discrete (1 ms ZOH).
fn lqr<T: Real>(c: &mut Criterion, ty: &str) {
    let mut g = c.benchmark_group("lqr");
    let (j, alpha, w) = lqr_problem::<T>();
    g.bench_function(format!("{ty}/gain_continuous"), |b| {
        b.iter(|| body_rate_gain_continuous(black_box(&j), black_box(alpha), black_box(&w)))
    });
    let ts = T::lit(common::SAMPLE_TIME);
    g.bench_function(format!("{ty}/gain_discrete_1ms"), |b| {
        b.iter(|| body_rate_gain_discrete(black_box(&j), black_box(alpha), black_box(&w), black_box(ts)))
    });
    g.finish();
}

fn suite<T: Real>(c: &mut Criterion, ty: &str) {
    let fx = Fixture::<T>::new();
    rotor(c, &fx, ty);
    mixers(c, &fx, ty);
    algorithm1(c, &fx, ty);
    rate_control(c, &fx, ty);
    pipeline(c, &fx, ty);
    lqr::<T>(c, ty);
}

fn all(c: &mut Criterion) {
    hotpath(c);
    suite::<f32>(c, "f32");
    #[cfg(feature = "ffi")]
    ffi_bench::pipeline(c, &Fixture::<f32>::new());
    suite::<f64>(c, "f64");
}

fn config() -> Criterion {
    Criterion::default()
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(2))
        .sample_size(50)
        .noise_threshold(0.05)
}

criterion_group! {
    name = benches;
    config = config();
    targets = all
}
criterion_main!(benches);
