//! Times the diagnosis of a long synthetic recording (default: 10 minutes at 250 Hz, 150 000 rows)
//! with rotor drag and a motor delay concealed in it.
//!
//! ```text
//! cargo run --release --example diagnose_timing [-- MINUTES]
//! ```
#[path = "../tests/integration/flight_support/mod.rs"]
mod support;

use rotormix_tool::diagnose::{diagnose, Options, Stage};
use rotormix_tool::physics::effects::Effect;
use std::time::Instant;

fn main() {
    let minutes: f64 = std::env::args().nth(1).and_then(|a| a.parse().ok()).unwrap_or(10.0);
    let mut f = support::Flight::new(support::VIBRATING, 7);
    f.duration = 60.0 * minutes;
    let t = Instant::now();
    let rec =
        support::fly(&[Effect::RotorDrag { dx: 0.4, dy: 0.35, dz: 0.0 }, Effect::MotorDelay { delay: 0.012 }], &f);
    println!("simulated {} rows in {:.2} s", rec.len(), t.elapsed().as_secs_f64());
    if std::env::var("TIME_PREDICT").is_ok() {
        time_predict(&rec);
    }
    let t = Instant::now();
    let mut last = (Stage::Prepare, t.elapsed());
    let mut progress = |s: Stage, _f: f64| {
        if s != last.0 {
            println!("  {:?} done at {:.2} s", last.0, t.elapsed().as_secs_f64());
            last = (s, t.elapsed());
        }
    };
    let d = diagnose(&rec, &support::nominal(), &Options::default(), &mut progress).expect("diagnosis");
    println!("diagnosed {} rows in {:.2} s", rec.len(), t.elapsed().as_secs_f64());
    support::print(&d);
}

#[allow(dead_code)]
fn time_predict(rec: &rotormix_tool::recording::Recording) {
    use rotormix_tool::diagnose::predict::predict;
    let s = rotormix_tool::diagnose::samples::Samples::new(rec, 4, &Options::default()).unwrap();
    let p = support::nominal().plant().unwrap();
    let t = Instant::now();
    for _ in 0..5 {
        std::hint::black_box(predict(&p, &s));
    }
    println!("one prediction: {:.1} ms", t.elapsed().as_secs_f64() * 200.0);
    let t = Instant::now();
    for _ in 0..5 {
        std::hint::black_box(rotormix_tool::diagnose::predict::lag_run(&p, &s));
    }
    println!("one lag run: {:.1} ms", t.elapsed().as_secs_f64() * 200.0);
}
