//! Criterion benchmark of one rotor-health estimator step (`rotormix::health`): the paper's quad
//! and a hexa X of its rotors, with the accelerometer row, in f32 and f64. The inputs are a table
//! of 256 samples around hover (commands and rates varying as sines), stepped in order, so every
//! step runs the filter, the Kalman update of all four rows and the CUSUMs.
//!
//! `cargo bench --bench health`; one case: `cargo bench --bench health -- f32/n6`.

use criterion::{criterion_group, criterion_main, Criterion};
use nalgebra::Vector3;
use rotormix::health::{HealthConfig, HealthInput, RotorHealthEstimator};
use rotormix::multirotor::{Multirotor, Preset, MAX_ROTORS};
use rotormix::reference;
use rotormix::Real;
use std::hint::black_box;
use std::time::Duration;

const TABLE: usize = 256;

fn estimator<T: Real>(preset: Preset) -> RotorHealthEstimator<T> {
    let v = reference::paper_quadrotor::<T>().expect("reference vehicle");
    let scale = T::lit(preset.rotors() as f64 / 4.0);
    let frame = Multirotor::preset(preset, T::lit(0.17), *v.rotors.model()).expect("preset");
    let config =
        HealthConfig::new(v.mass * scale, v.inertia * scale, v.motor, T::lit(1e-3), T::lit(0.01), T::lit(0.05));
    RotorHealthEstimator::new(&frame, config).expect("estimator")
}

fn inputs<T: Real>(n: usize) -> Vec<HealthInput<T>> {
    (0..TABLE)
        .map(|k| {
            let s = |f: f64| T::lit((core::f64::consts::TAU * f * k as f64 / TABLE as f64).sin());
            let mut commands = [T::zero(); MAX_ROTORS];
            for (i, u) in commands.iter_mut().take(n).enumerate() {
                *u = T::lit(0.03) + T::lit(0.05) * s(1.0 + i as f64);
            }
            HealthInput {
                rate: Vector3::new(T::lit(0.2) * s(2.0), T::lit(-0.2) * s(3.0), T::lit(0.1) * s(5.0)),
                specific_force_z: Some(T::lit(9.81) + s(7.0)),
                commands,
            }
        })
        .collect()
}

fn step<T: Real>(c: &mut Criterion, ty: &str) {
    let mut g = c.benchmark_group("health");
    for preset in [Preset::QuadX, Preset::HexaX] {
        let n = preset.rotors();
        let table = inputs::<T>(n);
        let mut e = estimator::<T>(preset);
        let mut i = 0usize;
        g.bench_function(format!("{ty}/n{n}"), |b| {
            b.iter(|| {
                let input = black_box(&table[i & (TABLE - 1)]);
                i = i.wrapping_add(1);
                e.step(input)
            })
        });
    }
    g.finish();
}

fn benches(c: &mut Criterion) {
    step::<f32>(c, "f32");
    step::<f64>(c, "f64");
}

criterion_group! {
    name = health;
    config = Criterion::default().warm_up_time(Duration::from_millis(500)).measurement_time(Duration::from_secs(2));
    targets = benches
}
criterion_main!(health);
