//! The rotormix pipeline step on an emulated Cortex-M4F (see `scripts/m4.sh`).
//!
//! Normal build: counts executed instructions per call with SysTick under `qemu -icount shift=0`
//! (every guest instruction advances virtual time by 1 ns, so SysTick ticks are instructions times
//! a constant, calibrated on a loop of known length), for the pipeline step and Algorithm 1 on the
//! same deterministic inputs as the x86 benchmarks (`benches/common/mod.rs`).
//!
//! Feature `trace`: runs every kernel once over its table between `trace_begin` and `trace_end`,
//! so that a single-stepped QEMU execution log gives the dynamic instruction mix that
//! `scripts/m4_cycles.py` converts to Cortex-M4F cycles.
#![no_std]
#![no_main]

#[path = "../../benches/common/mod.rs"]
mod common;
#[macro_use]
mod rt;

use common::{desired_wrenches, inputs, Scenario, TABLE};
use core::hint::black_box;
use core::sync::atomic::AtomicU32;

#[panic_handler]
fn panic(info: &core::panic::PanicInfo) -> ! {
    println!("m4 panic: {}", info.message());
    rt::exit(false)
}

/// Passes over a table per measurement.
const PASSES: usize = if cfg!(feature = "trace") { 1 } else { 4 };

/// Written by the markers (volatile, so that neither is optimized away nor folded into the other).
static MARK: AtomicU32 = AtomicU32::new(0);

fn mark(v: u32) {
    // SAFETY: a valid, aligned pointer to a static; atomics make the write race-free.
    unsafe { core::ptr::write_volatile(MARK.as_ptr(), v) };
}

/// Start of a traced kernel region (the trace parser looks for this function's address).
#[no_mangle]
#[inline(never)]
pub extern "C" fn trace_begin() {
    mark(1);
}

/// End of a traced kernel region.
#[no_mangle]
#[inline(never)]
pub extern "C" fn trace_end() {
    mark(2);
}

/// Runs `f` over the table `PASSES` times; returns SysTick ticks.
#[inline(never)]
fn run<X, R>(table: &[X; TABLE], mut f: impl FnMut(&X) -> R) -> u32 {
    // Called through a black-boxed pointer so that they are never inlined and keep their symbols.
    black_box(trace_begin as extern "C" fn())();
    let start = rt::systick();
    for _ in 0..PASSES {
        for x in table.iter() {
            black_box(f(black_box(x)));
        }
    }
    let end = rt::systick();
    black_box(trace_end as extern "C" fn())();
    rt::elapsed(start, end)
}

struct Meter {
    ticks_per_insn: f32,
    loop_ticks: u32,
}

impl Meter {
    fn report(&self, name: &str, ticks: u32) {
        if cfg!(feature = "trace") {
            return; // no -icount in the traced run: SysTick does not measure anything there
        }
        let calls = (PASSES * TABLE) as f32;
        let net = ticks.saturating_sub(self.loop_ticks) as f32;
        println!("m4 kernel={} calls={} insn_per_call={:.1}", name, PASSES * TABLE, net / self.ticks_per_insn / calls);
    }
}

#[no_mangle]
pub extern "C" fn m4_main() -> ! {
    rt::systick_start();
    // Calibration: ticks per instruction from a loop of exactly 2n instructions.
    let n = if cfg!(feature = "trace") { 16 } else { 1 << 18 };
    let (a, _) = (rt::systick(), rt::known_loop(n));
    let ticks = rt::elapsed(a, rt::systick());
    let ticks_per_insn = ticks as f32 / (2 * n) as f32;
    println!("m4 calibration ticks={} instructions={} ticks_per_insn={:.5}", ticks, 2 * n, ticks_per_insn);
    if ticks == 0 && !cfg!(feature = "trace") {
        println!("m4 error: SysTick does not advance (run QEMU with -icount shift=0)");
        rt::exit(false);
    }
    if !cfg!(feature = "trace") {
        check_sqrt();
    }
    let dummy = [0.0f32; TABLE];
    let loop_ticks = run(&dummy, |&x| x);
    let meter = Meter { ticks_per_insn, loop_ticks };
    meter.report("noop", loop_ticks + loop_ticks);
    // Feature `quick`: only the Algorithm 1 kernels of hover and fig9 (a shorter trace while
    // working on them; scripts/m4_cycles.py --quick knows the order).
    let quick = cfg!(feature = "quick");
    for s in Scenario::ALL {
        if quick && s == Scenario::Aggressive {
            continue;
        }
        let table = inputs::<f32>(s);
        let wrenches = desired_wrenches(s, &table);
        let cfg = common::config::<f32>(s);
        let fit = cfg.rotors.model().kappa_fit();
        println!("m4 scenario={} kappa_fit={:?} max_error={:e}", s.name(), fit.form(), fit.max_error());
        if !quick {
            let mut p = rotormix::pipeline::Pipeline::new(cfg).expect("pipeline");
            let t = run(&table, |i| p.step(i));
            meter.report(&format_name("pipeline/step/", s), t);
        }
        let t = run(&wrenches, |w| {
            let mix = cfg.mixer.solve(&cfg.airframe, &cfg.rotors, w);
            cfg.saturation.apply(&cfg.airframe, &cfg.rotors, w, &mix)
        });
        meter.report(&format_name("algorithm1/mix3_and_saturation/", s), t);
        if s == Scenario::Aggressive && !quick {
            let hover = 0.503 * rotormix::GRAVITY as f32 / 4.0;
            let one_shot = rotormix::mixer::OneShotMixer::new(&cfg.airframe, cfg.rotors.model().kappa(hover))
                .expect("one-shot mixer");
            let t = run(&wrenches, |w| one_shot.thrusts(w));
            meter.report("mixer/one_shot", t);
        }
    }
    if quick {
        println!("m4 done");
        rt::exit(true)
    }
    // The PX4-comparison setup (the first 256 demands of each set of benches/common, module hotpath).
    let sets = common::hotpath::first_demands::<TABLE>();
    for kappa in common::hotpath::Kappa::ALL {
        let a = common::hotpath::allocator(kappa);
        for (set, name) in sets.iter().zip(["unsat", "sat"]) {
            let t = run(set, |w| a.allocate(w));
            let mut n = Name { buf: [0; 64], len: 0 };
            for part in ["hotpath/rust/", kappa.name(), "/", name] {
                for &b in part.as_bytes() {
                    if let Some(slot) = n.buf.get_mut(n.len) {
                        *slot = b;
                        n.len += 1;
                    }
                }
            }
            meter.report(&n, t);
        }
    }
    println!("m4 done");
    rt::exit(true)
}

/// `Real::sqrt_hw` (`vsqrt.f32`) must equal libm's correctly rounded `sqrtf` bit for bit.
fn check_sqrt() {
    use rotormix::Real;
    let mut mismatches = 0u32;
    let mut bits = 0x0000_0001u32; // from the smallest subnormal up through +inf, in ~3000 steps
    while bits < 0x7F80_0001 {
        let x = f32::from_bits(bits);
        if x.sqrt_hw().to_bits() != nalgebra::ComplexField::sqrt(x).to_bits() {
            mismatches += 1;
        }
        bits += 0x000A_AAAB;
    }
    println!("m4 sqrt_check mismatches={}", mismatches);
    if mismatches != 0 {
        rt::exit(false);
    }
}

/// `prefix` + scenario name, in a fixed buffer.
fn format_name(prefix: &str, s: Scenario) -> Name {
    let mut n = Name { buf: [0; 64], len: 0 };
    for &b in prefix.as_bytes().iter().chain(s.name().as_bytes()) {
        if let Some(slot) = n.buf.get_mut(n.len) {
            *slot = b;
            n.len += 1;
        }
    }
    n
}

struct Name {
    buf: [u8; 64],
    len: usize,
}

impl core::ops::Deref for Name {
    type Target = str;
    fn deref(&self) -> &str {
        core::str::from_utf8(self.buf.get(..self.len).unwrap_or(&[])).unwrap_or("?")
    }
}
