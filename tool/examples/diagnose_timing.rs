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
    let (t, cpu) = (Instant::now(), cpu_seconds());
    let mut last = (Stage::Prepare, t.elapsed());
    let mut progress = |s: Stage, _f: f64| {
        if s != last.0 {
            println!("  {:?} done at {:.2} s", last.0, t.elapsed().as_secs_f64());
            last = (s, t.elapsed());
        }
    };
    let d = diagnose(&rec, &support::nominal(), &Options::default(), &mut progress).expect("diagnosis");
    let wall = t.elapsed().as_secs_f64();
    match (cpu, cpu_seconds()) {
        (Some(a), Some(b)) => println!("diagnosed {} rows in {wall:.2} s ({:.2} s of CPU)", rec.len(), b - a),
        _ => println!("diagnosed {} rows in {wall:.2} s", rec.len()),
    }
    support::print(&d);
}

/// User + system CPU time of this process so far, s (Linux: `/proc/self/stat`, in clock ticks of
/// 10 ms), `None` elsewhere.
fn cpu_seconds() -> Option<f64> {
    let stat = std::fs::read_to_string("/proc/self/stat").ok()?;
    // Fields after the command name (which is in parentheses): utime and stime are the 12th and 13th.
    let rest = &stat[stat.rfind(')')? + 2..];
    let ticks: Vec<f64> = rest.split(' ').skip(11).take(2).filter_map(|x| x.parse().ok()).collect();
    (ticks.len() == 2).then(|| (ticks[0] + ticks[1]) / 100.0)
}

#[allow(dead_code)]
fn time_predict(rec: &rotormix_tool::recording::Recording) {
    use rotormix_tool::diagnose::predict::{predict, RotorRun, Runs};
    let s = rotormix_tool::diagnose::samples::Samples::new(rec, 4, &Options::default()).unwrap();
    let p = support::nominal().plant().unwrap();
    let t = Instant::now();
    for _ in 0..5 {
        std::hint::black_box(predict(&p, &s));
    }
    println!("one prediction: {:.1} ms", t.elapsed().as_secs_f64() * 200.0);
    let t = Instant::now();
    for _ in 0..5 {
        std::hint::black_box(RotorRun::new(&p, &s, &Runs::every_row(&s)));
    }
    println!("one rotor run (lag states): {:.1} ms", t.elapsed().as_secs_f64() * 200.0);
}
