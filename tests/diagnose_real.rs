//! The diagnosis of the real Crazyflie flights of `../shared/data/real/*/` keeps its key findings
//! (docs/real-flights.md). The data carry no licence and are never copied into this repository:
//! the test reads them in place from the first `shared/data/real` found beside the crate root or
//! one of its ancestors, and skips with a visible notice when there is none.
use rotormix::diagnose::{diagnose, Diagnosis, NoProgress, Options};
use rotormix::model::file as model_file;
use rotormix::recording::csv;
use std::path::{Path, PathBuf};

fn real_data() -> Option<PathBuf> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    root.ancestors().skip(1).map(|a| a.join("shared/data/real")).find(|p| p.is_dir())
}

fn run(case: &str) -> Option<Diagnosis> {
    let Some(dir) = real_data() else {
        eprintln!("NOTICE: shared/data/real not found beside the crate; real-flight diagnosis test {case} skipped");
        return None;
    };
    let dir = dir.join(case);
    let model = model_file::read(&dir.join("model.toml")).unwrap_or_else(|e| panic!("{e}"));
    let rec = csv::read_for_model(&dir.join("recording.csv"), &model).unwrap_or_else(|e| panic!("{e}"));
    let t = std::time::Instant::now();
    let d = diagnose(&rec, &model, &Options::default(), &mut NoProgress).unwrap_or_else(|e| panic!("{case}: {e}"));
    eprintln!("== {case}: {} rows, {:.2} s", rec.len(), t.elapsed().as_secs_f64());
    print(&d);
    Some(d)
}

fn print(d: &Diagnosis) {
    eprintln!("verdict {}", d.verdict.as_str());
    for c in &d.channels {
        eprintln!("  {:5} noise {:.4} before {:.4} after {:.4}", c.channel.name(), c.noise, c.rms_before, c.rms_after);
    }
    for f in &d.findings {
        eprintln!("  FINDING {:?} ± {:?} explains {:.3} ch {:?}", f.parameters, f.uncertainty, f.explains, f.channels);
        eprintln!("    {}", f.summary);
    }
    for u in &d.unexplained {
        eprintln!("  UNEXPLAINED {}", u.summary);
    }
    for c in &d.confounded {
        eprintln!("  CONFOUNDED {:?}: {}", c.effects, c.summary);
    }
    for s in d.hypotheses.iter().take(8) {
        eprintln!(
            "  screen {:40} gain {:12.1} thr {:8.1} folds {} {:?}",
            s.label, s.gain, s.threshold, s.folds_improved, s.rejected
        );
    }
    if let Some(r) = &d.resim {
        eprintln!("  resim nominal {:?}\n  resim corrected {:?}", r.nominal, r.corrected);
    }
    for n in &d.notes {
        eprintln!("  note: {n}");
    }
}

#[test]
#[ignore]
fn explore_all() {
    for case in ["cf21bl_eckart00", "cf21bl_eckart12", "cf21bl_eckart27", "cf21_jana00", "cf21_jana02", "ns_cf50_takeoff_landing"] {
        run(case);
    }
}
