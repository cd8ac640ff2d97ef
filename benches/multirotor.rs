//! Criterion benchmarks of the N-rotor allocation (`rotormix::multirotor`): N = 4, 6, 8, 12, the
//! unsaturated and the saturating table of `common/multirotor.rs`, healthy or with rotor 1 failed,
//! in f32 and f64. Before measuring, each case prints how many of its 256 entries ran the
//! prioritized saturation and the most active-set iterations one needed.
//!
//! `cargo bench --bench multirotor` runs it all; `cargo bench --bench multirotor -- f32/n6` one N.
//! The instruction counts are `TYPES=f32 scripts/icount.sh multirotor/`.

mod common;

use common::multirotor::{demands, frame, ROTOR_COUNTS};
use common::TABLE;
use criterion::{criterion_group, criterion_main, Criterion};
use rotormix::multirotor::MultirotorAllocator;
use rotormix::Real;
use std::hint::black_box;
use std::time::Duration;

fn allocation<T: Real>(c: &mut Criterion, ty: &str) {
    let mut g = c.benchmark_group("multirotor");
    let allocator = MultirotorAllocator::default();
    for n in ROTOR_COUNTS {
        for saturating in [false, true] {
            for failed in [false, true] {
                let f = frame::<T>(n, failed);
                let table = demands::<T>(n, saturating);
                let runs: Vec<_> = table.iter().map(|w| allocator.allocate(&f, w).expect("allocation")).collect();
                let saturated = runs.iter().filter(|a| a.saturation_iterations > 0).count();
                let most = runs.iter().map(|a| a.saturation_iterations).max().unwrap_or(0);
                assert!(runs.iter().all(|a| a.converged));
                let name = format!(
                    "{ty}/n{n}/{}/{}",
                    if saturating { "sat" } else { "unsat" },
                    if failed { "failed" } else { "healthy" }
                );
                println!("{name}: {saturated} of {TABLE} entries saturate, at most {most} active-set iterations");
                let mut i = 0usize;
                g.bench_function(name, |b| {
                    b.iter(|| {
                        let w = black_box(&table[i & (TABLE - 1)]);
                        i = i.wrapping_add(1);
                        allocator.allocate(&f, w)
                    })
                });
            }
        }
    }
    g.finish();
}

fn benches(c: &mut Criterion) {
    allocation::<f32>(c, "f32");
    allocation::<f64>(c, "f64");
}

criterion_group! {
    name = multirotor;
    config = Criterion::default().warm_up_time(Duration::from_millis(500)).measurement_time(Duration::from_secs(2));
    targets = benches
}
criterion_main!(multirotor);
