//! Parse throughput of the ULog reader: reads one `.ulg` file (every topic, `ulog::read_all`)
//! `REPEATS` times and prints each pass and the best and median rate, MB/s (10⁶ bytes per second
//! of wall time; the file is in the page cache after the first pass).
//!
//! ```text
//! cargo run --release -p rotormix-tool --example ulog_read_speed -- FILE.ulg [REPEATS]
//! ```
use rotormix_tool::ulog;
use std::path::PathBuf;
use std::time::Instant;

fn main() {
    let mut args = std::env::args().skip(1);
    let Some(path) = args.next().map(PathBuf::from) else {
        eprintln!("usage: ulog_read_speed FILE.ulg [REPEATS]");
        std::process::exit(2);
    };
    let repeats: usize = args.next().and_then(|a| a.parse().ok()).unwrap_or(20).max(1);
    let bytes = std::fs::metadata(&path).map(|m| m.len() as f64).unwrap_or_else(|e| fail(&format!("{e}")));
    let mut rates = Vec::with_capacity(repeats);
    for pass in 0..repeats {
        let t = Instant::now();
        let log = ulog::read_all(&path).unwrap_or_else(|e| fail(&e.message));
        let s = t.elapsed().as_secs_f64();
        let values: usize = log.topics.values().flatten().map(|t| t.fields.values().map(Vec::len).sum::<usize>()).sum();
        rates.push(bytes / s / 1e6);
        if pass == 0 {
            println!("{}: {:.0} bytes, {} topics, {values} values", path.display(), bytes, log.topics.len());
        }
        println!("pass {pass}: {:.2} ms, {:.1} MB/s", 1e3 * s, bytes / s / 1e6);
    }
    rates.sort_by(f64::total_cmp);
    let best = rates.last().copied().unwrap_or_default();
    println!("best {best:.1} MB/s, median {:.1} MB/s over {repeats} passes", rates[rates.len() / 2]);
}

fn fail(why: &str) -> ! {
    eprintln!("{why}");
    std::process::exit(1)
}
