//! `diagnose --out DIR` writes a report.html that a real browser loads without errors and that
//! shows the verdict and the findings: headless Chromium dumps the DOM and takes a screenshot.
//! Skipped, with a visible notice, when no Chromium binary is found (set `CHROMIUM` to choose one).
use nalgebra::Vector3;
use rotormix_tool::cli::diagnose::{run, DiagnoseArgs};
use rotormix_tool::model::VehicleModel;
use rotormix_tool::physics::effects::Effect;
use rotormix_tool::sim::{fly, FlightConfig, Trajectory};
use std::path::{Path, PathBuf};
use std::process::Command;

fn chromium() -> Option<PathBuf> {
    if let Some(p) = std::env::var_os("CHROMIUM") {
        return Some(PathBuf::from(p));
    }
    let path = std::env::var_os("PATH")?;
    ["chromium", "chromium-browser", "google-chrome", "google-chrome-stable"]
        .iter()
        .flat_map(|name| std::env::split_paths(&path).map(move |dir| dir.join(name)))
        .find(|p| p.is_file())
}

fn headless(browser: &Path, profile: &Path, extra: &[String], url: &str) -> std::process::Output {
    Command::new(browser)
        .args(["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run"])
        .args(["--disable-background-networking", "--disable-component-update", "--disable-sync"])
        .arg(format!("--user-data-dir={}", profile.display()))
        .args(["--enable-logging=stderr", "--v=0"])
        .args(extra)
        .arg(url)
        .output()
        .expect("chromium runs")
}

#[test]
fn report_html_loads_in_headless_chromium_and_shows_the_findings() {
    let Some(browser) = chromium() else {
        println!("NOTICE: html_report skipped: no chromium binary found (apt-get install chromium, or set CHROMIUM)");
        eprintln!("NOTICE: html_report skipped: no chromium binary found (apt-get install chromium, or set CHROMIUM)");
        return;
    };
    let dir = std::env::temp_dir().join(format!("rotormix-html-report-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();

    // A 30 s flight with rotor drag the model leaves out: fast dashes along x and y.
    let mut truth = VehicleModel::paper_reference();
    truth.effects = vec![Effect::RotorDrag { dx: 0.35, dy: 0.45, dz: 0.0 }];
    let mut tr = Trajectory::hover(Vector3::new(0.0, 0.0, 1.5), 0.0, 2.0);
    for v in [
        Vector3::new(5.0, 0.0, 0.0),
        Vector3::new(-5.0, 0.0, 0.0),
        Vector3::new(0.0, 4.0, 0.0),
        Vector3::new(0.0, -4.0, 0.0),
    ] {
        tr = tr.dash(v, 1.5, 2.0).hold(1.5);
    }
    let mut cfg = FlightConfig::new(truth.clone());
    cfg.record_every = 4;
    cfg.seed = 11;
    let flight = fly(&cfg, &tr).unwrap();
    let (rec, model, out) = (dir.join("flight.csv"), dir.join("nominal.toml"), dir.join("out"));
    rotormix_tool::recording::csv::write(&rec, &flight.recording).unwrap();
    rotormix_tool::model::file::write(&model, &truth.nominal()).unwrap();
    let args = DiagnoseArgs { out: Some(out.clone()), ..DiagnoseArgs::new(rec, Some(model)) };
    run(&args).unwrap();
    let html = out.join("report.html");
    let url = format!("file://{}", html.canonicalize().unwrap().display());

    let profile = dir.join("profile");
    let dom = headless(&browser, &profile, &["--dump-dom".into()], &url);
    let (stdout, stderr) = (String::from_utf8_lossy(&dom.stdout), String::from_utf8_lossy(&dom.stderr));
    assert!(dom.status.success(), "chromium failed: {stderr}");
    for problem in ["Failed to load resource", "Uncaught", "Refused to", "ERR_FILE_NOT_FOUND", "net::ERR"] {
        assert!(!stderr.contains(problem), "the page did not load cleanly ({problem}): {stderr}");
    }
    // The browser parsed the page: the verdict, the finding with its parameters, the plots.
    assert!(stdout.contains("<title>rotormix diagnosis: flight.csv — mismatch</title>"), "no title in the DOM");
    assert!(stdout.contains("id=\"verdict-value\">mismatch</span>"), "no verdict in the DOM");
    assert!(stdout.contains("id=\"finding-1\""), "no finding in the DOM");
    assert!(stdout.contains("<code class=\"effect\">rotor_drag</code>"), "rotor_drag not shown");
    for p in ["dx", "dy", "dz"] {
        assert!(stdout.contains(&format!("<code>{p}</code>")), "parameter {p} not shown");
    }
    assert!(stdout.matches("<svg").count() >= 3, "plots not embedded");
    assert!(stdout.contains("[effects.rotor_drag]"), "corrected model not shown");

    let shot = dir.join("report.png");
    let png = headless(
        &browser,
        &profile,
        &["--hide-scrollbars".into(), "--window-size=1200,2400".into(), format!("--screenshot={}", shot.display())],
        &url,
    );
    assert!(png.status.success(), "screenshot failed: {}", String::from_utf8_lossy(&png.stderr));
    let bytes = std::fs::read(&shot).unwrap();
    assert!(bytes.starts_with(b"\x89PNG") && bytes.len() > 20_000, "screenshot empty or blank");
    println!("screenshot: {}", shot.display());
    let _ = std::fs::remove_dir_all(&profile);
}
