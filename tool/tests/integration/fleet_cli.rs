//! `rotormix fleet` end to end: two simulated flights of one vehicle, the SITL ULog fixture and
//! two broken logs of another. Every flight gets a row; the broken ones become error rows naming
//! their file; the Parquet table holds the same findings as the CSV; a rerun diagnoses nothing;
//! a changed recording is diagnosed again.
use std::path::{Path, PathBuf};
use std::process::Command;

fn rotormix(args: &[&str]) -> (bool, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_rotormix")).args(args).output().unwrap();
    (
        out.status.success(),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

fn fixture(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/ulog").join(name)
}

fn csv_rows(path: &Path) -> Vec<String> {
    std::fs::read_to_string(path).unwrap().lines().skip(1).map(str::to_string).collect()
}

#[test]
fn fleet_diagnoses_every_flight_reports_broken_ones_and_reruns_as_a_no_op() {
    let root = std::env::temp_dir().join(format!("rotormix-fleet-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&root);
    let (input, out) = (root.join("logs"), root.join("out"));
    for (seed, case) in [(21, "cf1/a"), (22, "cf1/b")] {
        let dir = input.join(case);
        let (ok, _, err) = rotormix(&[
            "conceal",
            "--out",
            dir.to_str().unwrap(),
            "--effect",
            "rotor_fitness",
            "--seed",
            &seed.to_string(),
        ]);
        assert!(ok, "{err}");
    }
    std::fs::create_dir_all(input.join("px4")).unwrap();
    std::fs::copy(fixture("sample_px4_events.ulg"), input.join("px4/sitl.ulg")).unwrap();
    std::fs::write(input.join("px4/empty.ulg"), b"").unwrap();
    std::fs::write(input.join("px4/broken.csv"), "t,gyro_x\n0,1\n").unwrap();
    std::fs::copy(input.join("cf1/a/nominal.toml"), input.join("px4/broken.toml")).unwrap();

    let (ok, stdout, err) = rotormix(&["fleet", input.to_str().unwrap(), "--out", out.to_str().unwrap()]);
    assert!(ok, "{err}");
    assert!(stdout.contains("5 flights:"), "{stdout}");
    let flights = csv_rows(&out.join("flights.csv"));
    assert_eq!(flights.len(), 5, "{flights:?}");
    let errors = csv_rows(&out.join("errors.csv"));
    assert_eq!(errors.len(), 2, "{errors:?}");
    assert!(errors.iter().any(|e| e.starts_with("px4__empty,px4,") && e.contains("empty.ulg")), "{errors:?}");
    assert!(errors.iter().any(|e| e.starts_with("px4__broken,px4,") && e.contains("u1")), "{errors:?}");
    // Each simulated flight's concealed weak rotor is a finding of vehicle cf1.
    let findings = csv_rows(&out.join("findings.csv"));
    for case in ["cf1__a__recording", "cf1__b__recording"] {
        assert!(findings.iter().any(|f| f.starts_with(&format!("{case},cf1,rotor_fitness,"))), "{case}: {findings:?}");
    }
    // The Parquet table: the same rows and effects as the CSV.
    use parquet::file::reader::{FileReader, SerializedFileReader};
    use parquet::record::RowAccessor;
    let reader = SerializedFileReader::new(std::fs::File::open(out.join("findings.parquet")).unwrap()).unwrap();
    assert_eq!(reader.metadata().file_metadata().num_rows() as usize, findings.len());
    let effects: Vec<String> =
        reader.get_row_iter(None).unwrap().map(|r| r.unwrap().get_string(2).unwrap().clone()).collect();
    let csv_effects: Vec<String> = findings.iter().map(|f| f.split(',').nth(2).unwrap().to_string()).collect();
    assert_eq!(effects, csv_effects);
    // The discovered table: one row per `discovered` entry of the reports, counted from them.
    let discovered = csv_rows(&out.join("discovered.csv"));
    let mut entries = 0;
    for dir in std::fs::read_dir(out.join("flights")).unwrap() {
        let report = dir.unwrap().path().join("report.json");
        if let Ok(text) = std::fs::read_to_string(&report) {
            let r: serde_json::Value = serde_json::from_str(&text).unwrap();
            entries += r.get("discovered").and_then(|d| d.as_array()).map_or(0, Vec::len);
        }
    }
    assert_eq!(discovered.len(), entries, "{discovered:?}");
    let channels = ["acc_x", "acc_y", "acc_z", "dw_x", "dw_y", "dw_z"];
    assert!(discovered.iter().all(|d| channels.contains(&d.split(',').nth(2).unwrap())), "{discovered:?}");
    assert!(stdout.contains(&format!("{entries} discovered")), "{stdout}");
    // Trends: rotor fitness of cf1 across its two flights.
    let trends = std::fs::read_to_string(out.join("trends.csv")).unwrap();
    assert_eq!(trends.lines().filter(|l| l.starts_with("cf1,rotor_fitness.fitness[1],")).count(), 2, "{trends}");
    assert!(out.join("trends/cf1.svg").is_file());

    // A rerun diagnoses nothing and leaves the reports as they were.
    let report = out.join("flights/cf1__a__recording/report.json");
    let before = std::fs::metadata(&report).unwrap().modified().unwrap();
    let (ok, stdout, err) = rotormix(&["fleet", input.to_str().unwrap(), "--out", out.to_str().unwrap()]);
    assert!(ok, "{err}");
    assert!(stdout.contains("0 diagnosed, 0 failed, 5 already done"), "{stdout}");
    assert_eq!(std::fs::metadata(&report).unwrap().modified().unwrap(), before);
    assert_eq!(csv_rows(&out.join("findings.csv")), findings);

    // A changed recording is diagnosed again (here: the broken CSV, still broken).
    std::fs::write(input.join("px4/broken.csv"), "t,gyro_x\n0,1\n1,2\n").unwrap();
    let (ok, stdout, _) = rotormix(&["fleet", input.to_str().unwrap(), "--out", out.to_str().unwrap()]);
    assert!(ok && stdout.contains("0 diagnosed, 1 failed, 4 already done"), "{stdout}");
    std::fs::remove_dir_all(&root).unwrap();
}
