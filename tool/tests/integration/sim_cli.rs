//! `rotormix experiments --quick` writes its tables and plots (the plots need a system font for
//! their labels; `.ci/run` installs one).
#[test]
fn quick_experiments_write_tables_and_plots() {
    let dir = std::env::temp_dir().join(format!("rotormix-experiments-{}", std::process::id()));
    let report = rotormix_tool::cli::experiments::run(&dir, true, rotormix::multirotor::Preset::QuadX).unwrap();
    for needle in ["Table I", "Table II", "Fig. 9", "paper (a)", "paper one-shot"] {
        assert!(report.contains(needle), "missing {needle}");
    }
    for f in ["fig6_back_and_forth.svg", "fig7_tracking_errors.svg", "fig9_prioritizing.svg", "fig9_clipping.svg"] {
        assert!(dir.join(f).exists(), "{f} not written");
    }
    let _ = std::fs::remove_dir_all(&dir);
}
