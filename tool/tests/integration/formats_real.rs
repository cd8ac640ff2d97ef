//! The real flights of `../shared/data/real/*/` (recording.csv + model.toml) read without error.
//!
//! Those files carry no licence and are never copied into this repository: the test reads them in
//! place from the first `shared/data/real` found beside the crate root or one of its ancestors
//! (`../shared/...` from the main checkout, `../../shared/...` from a worktree), and skips with a
//! visible notice when there is none.

use rotormix_tool::model::file as model_file;
use rotormix_tool::recording::csv;
use std::path::{Path, PathBuf};

fn real_data() -> Option<PathBuf> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    root.ancestors().skip(1).map(|a| a.join("shared/data/real")).find(|p| p.is_dir())
}

#[test]
fn real_recordings_and_models_parse() {
    let Some(dir) = real_data() else {
        eprintln!("NOTICE: shared/data/real not found beside the crate; real-data format test skipped");
        return;
    };
    let mut cases: Vec<PathBuf> =
        std::fs::read_dir(&dir).unwrap().map(|e| e.unwrap().path()).filter(|p| p.is_dir()).collect();
    cases.sort();
    assert!(!cases.is_empty(), "no cases in {}", dir.display());
    for case in cases {
        let model = model_file::read(&case.join("model.toml")).unwrap_or_else(|e| panic!("{e}"));
        let rec = csv::read_for_model(&case.join("recording.csv"), &model).unwrap_or_else(|e| panic!("{e}"));
        assert!(rec.len() > 1000 && rec.duration() > 5.0, "{}", case.display());
        assert!(rec.pos.is_some() && rec.vel.is_some() && rec.vbat.is_some());
        assert!(rec.ignored_columns.is_empty());
        let back = model_file::parse(&model_file::to_toml_string(&model), "back.toml").unwrap();
        assert_eq!(back, model);
        eprintln!("{}: {} rows, {:.2} s", case.display(), rec.len(), rec.duration());
    }
}
