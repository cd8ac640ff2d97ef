//! `rotormix diagnose RECORDING.(csv|ulg) [--model MODEL.toml] [--json REPORT.json]
//! [--write-model FIXED.toml] [--out DIR]`: where a recording departs from its vehicle model, which
//! physics the model left out, the fitted effects and how much better the corrected model does.
//!
//! A CSV recording (spec section 1) needs its model (`--model`). A PX4 ULog is converted in memory
//! (as `rotormix convert` would) and, without `--model`, diagnosed against the nominal model built
//! from the log's parameters; what had to be assumed is printed. The report goes to the terminal;
//! `--json` writes the spec's JSON report, `--write-model` the corrected model (nominal plus
//! `[effects.*]`), `--out DIR` the plots, `report.html`, `report.json` and `corrected.toml`. Every
//! output is written atomically and none may name an input. The command succeeds whenever the
//! diagnosis ran, whatever its verdict.

use crate::autopilot::ThrustCurve;
use crate::diagnose::report::{number_text, param_text, to_report, windows_text};
use crate::diagnose::{self, html, plots, Diagnosis, Options, Stage};
use crate::io;
use crate::model::VehicleModel;
use crate::physics::registry::EffectKind;
use crate::recording::Recording;
use crate::report::Report;
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use std::fmt::Write as _;
use std::io::IsTerminal as _;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

/// The arguments of `rotormix diagnose` as plain data (the binary parses them from the command line).
#[derive(Clone, Debug)]
pub struct DiagnoseArgs {
    /// The recording: a spec CSV, or a PX4 ULog (`.ulg`, converted in memory).
    pub recording: PathBuf,
    /// The vehicle model the simulation uses (TOML, spec section 2); required for a CSV recording.
    /// Without it a ULog is diagnosed against the nominal model built from its parameters.
    pub model: Option<PathBuf>,
    /// Write the diagnosis report (JSON, spec section 3).
    pub json: Option<PathBuf>,
    /// Write the corrected model: the nominal model plus the findings' `[effects.*]` tables.
    pub write_model: Option<PathBuf>,
    /// Write plots (SVG), report.html, report.json and corrected.toml into this directory.
    pub out: Option<PathBuf>,
    /// ULog without --model only: the vehicle mass for the nominal model, kg (PX4 has none).
    pub mass: Option<f64>,
    /// ULog only: resample on a uniform clock, Hz (default: the motor-command timestamps, or a
    /// uniform 250 Hz when the motor commands are logged slower than 100 Hz).
    pub rate: Option<f64>,
    /// ULog only: take the motor commands from these actuator_outputs channels (1-based, rotor
    /// order), e.g. 5,6,7,8.
    pub motor_channels: Option<Vec<usize>>,
    /// Write autopilot parameter files (px4.params, ardupilot.parm, betaflight.txt) into this
    /// folder when a finding changes the thrust map, the drag torque or the rotor fitness.
    pub params_out: Option<PathBuf>,
}

impl DiagnoseArgs {
    /// Diagnose `recording` against `model` (or a ULog's own nominal model), writing nothing, with
    /// every option at its default.
    pub fn new(recording: PathBuf, model: Option<PathBuf>) -> Self {
        Self {
            recording,
            model,
            json: None,
            write_model: None,
            out: None,
            mass: None,
            rate: None,
            motor_channels: None,
            params_out: None,
        }
    }
}

/// The uniform clock a ULog is resampled on when its motor commands are logged slower than
/// [`SLOW_MOTOR_CLOCK_HZ`] and no `--rate` is given, Hz.
pub const SLOW_LOG_RATE_HZ: f64 = 250.0;

/// Motor-command clocks slower than this (median, Hz) are replaced by [`SLOW_LOG_RATE_HZ`].
pub const SLOW_MOTOR_CLOCK_HZ: f64 = 100.0;

/// The median sample rate of a recording, Hz.
fn median_rate(rec: &Recording) -> f64 {
    let mut dt: Vec<f64> = rec.t.windows(2).map(|w| w[1] - w[0]).collect();
    if dt.is_empty() {
        return 0.0;
    }
    dt.sort_by(f64::total_cmp);
    1.0 / dt[dt.len() / 2]
}

/// The inputs of a diagnosis, read and checked.
#[derive(Clone, Debug)]
pub struct Inputs {
    /// The recording.
    pub recording: Recording,
    /// The nominal model.
    pub model: VehicleModel,
    /// The model's name in the report (file name, or where the nominal model came from).
    pub model_name: String,
    /// What was assumed to build the nominal model (ULog without `--model`).
    pub assumptions: Vec<String>,
    /// Notes of the ULog conversion.
    pub conversion_notes: Vec<String>,
}

fn file_name(p: &Path) -> String {
    p.file_name().map_or_else(|| p.display().to_string(), |n| n.to_string_lossy().into_owned())
}

fn is_ulog(p: &Path) -> bool {
    p.extension().is_some_and(|e| e.eq_ignore_ascii_case("ulg"))
}

/// Reads the recording and the model (converting a ULog, building its nominal model if needed).
pub fn read_inputs(args: &DiagnoseArgs) -> Result<Inputs, String> {
    let model = match &args.model {
        Some(m) => Some(crate::model::file::read(m).map_err(|e| e.to_string())?),
        None => None,
    };
    if is_ulog(&args.recording) {
        let mut convert = super::convert::ConvertArgs {
            rate: args.rate,
            rotors: model.as_ref().map(VehicleModel::rotor_count),
            motor_channels: args.motor_channels.clone(),
            mass: args.mass,
            ..super::convert::ConvertArgs::airborne(args.recording.clone())
        };
        let (mut converted, mut nominal, mut assumed) = super::convert::convert_file(&convert)?;
        let motor_rate = median_rate(&converted.recording);
        if args.rate.is_none() && motor_rate < SLOW_MOTOR_CLOCK_HZ {
            convert.rate = Some(SLOW_LOG_RATE_HZ);
            (converted, nominal, assumed) = super::convert::convert_file(&convert)?;
            converted.notes.push(format!(
                "the motor commands are logged at {motor_rate:.1} Hz: resampled on a uniform {SLOW_LOG_RATE_HZ:.0} Hz \
                 clock instead (give --rate to choose)"
            ));
        }
        let (model, model_name, assumptions) = match (model, &args.model) {
            (Some(m), Some(path)) => (m, file_name(path), Vec::new()),
            _ => (nominal, format!("nominal model from the parameters of {}", file_name(&args.recording)), assumed),
        };
        return Ok(Inputs {
            recording: converted.recording,
            model,
            model_name,
            assumptions,
            conversion_notes: converted.notes,
        });
    }
    let (Some(model), Some(path)) = (model, &args.model) else {
        return Err(format!(
            "{}: a CSV recording needs the vehicle model it is compared with: add --model MODEL.toml \
             (only a PX4 ULog, .ulg, can be diagnosed against the nominal model from its own parameters)",
            args.recording.display()
        ));
    };
    let recording = crate::recording::csv::read_for_model(&args.recording, &model).map_err(|e| e.to_string())?;
    Ok(Inputs { recording, model, model_name: file_name(path), assumptions: Vec::new(), conversion_notes: Vec::new() })
}

/// Every file the command will write, for the check that none is an input.
fn outputs(args: &DiagnoseArgs) -> Vec<PathBuf> {
    let mut out: Vec<PathBuf> = args.json.iter().chain(args.write_model.iter()).cloned().collect();
    if let Some(dir) = &args.out {
        for f in ["report.html", "report.json", "corrected.toml", "residuals.svg", "resimulation.svg"] {
            out.push(dir.join(f));
        }
    }
    if let Some(dir) = &args.params_out {
        out.extend(crate::autopilot::files::paths(dir));
    }
    out
}

/// Runs the diagnosis with a progress bar on stderr that appears once the run has taken a second
/// (never when stderr is not a terminal or `CI` is set).
pub fn run_diagnosis(inputs: &Inputs, opts: &Options) -> Result<Diagnosis, String> {
    let bar = ProgressBar::hidden();
    bar.set_style(
        ProgressStyle::with_template("{spinner} diagnosing [{bar:30}] {percent:>3}% {msg}")
            .map_err(|e| e.to_string())?
            .progress_chars("=> "),
    );
    bar.set_length(1000);
    let interactive = std::io::stderr().is_terminal() && std::env::var_os("CI").is_none();
    let start = Instant::now();
    let mut shown = false;
    let mut progress = |stage: Stage, fraction: f64| {
        // Share of the whole run each stage takes (roughly, measured on simulated flights).
        let (before, share, label) = match stage {
            Stage::Prepare => (0.0, 0.05, "reading"),
            Stage::Residuals => (0.05, 0.1, "residuals"),
            Stage::Locate => (0.15, 0.05, "locating departures"),
            Stage::Explain => (0.2, 0.6, "fitting hypotheses"),
            Stage::Conclude => (0.8, 0.1, "held-out scores"),
            Stage::Resimulate => (0.9, 0.1, "re-simulating"),
        };
        if interactive && !shown && start.elapsed() > Duration::from_secs(1) {
            bar.set_draw_target(ProgressDrawTarget::stderr());
            bar.enable_steady_tick(Duration::from_millis(120));
            shown = true;
        }
        bar.set_position((1000.0 * (before + share * fraction.clamp(0.0, 1.0))) as u64);
        bar.set_message(label);
    };
    let result = diagnose::diagnose(&inputs.recording, &inputs.model, opts, &mut progress);
    bar.finish_and_clear();
    result.map_err(|e| e.to_string())
}

/// The terminal report: verdict, per-channel table, where the residual departs, findings,
/// unexplained, confounded, re-simulation, ignored columns and notes.
pub fn terminal_report(report: &Report, d: &Diagnosis, recording_summary: &str) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "rotormix diagnose: {} against {}", report.recording, report.model);
    let _ = writeln!(s, "  {recording_summary}");
    let verdict = match report.verdict {
        crate::report::Verdict::Consistent => "CONSISTENT",
        crate::report::Verdict::Mismatch => "MISMATCH",
    };
    let _ = writeln!(
        s,
        "\nverdict: {verdict} ({} finding{}, {} discovered, {} unexplained, {} confounded)",
        report.findings.len(),
        if report.findings.len() == 1 { "" } else { "s" },
        report.discovered.len(),
        report.unexplained.len(),
        report.confounded.len()
    );
    let _ = writeln!(s, "\nresidual per channel (rms on held-out data):");
    let _ =
        writeln!(s, "  {:<7} {:>8} {:>11} {:>10} {:>8}  unit", "channel", "noise", "rms before", "rms after", "change");
    for c in &d.channels {
        let change = if c.rms_before > 0.0 { (100.0 * (c.rms_after / c.rms_before - 1.0)).round() + 0.0 } else { 0.0 };
        let _ = writeln!(
            s,
            "  {:<7} {:>8.4} {:>11.4} {:>10.4} {:>7.0}%  {}",
            c.channel.name(),
            c.noise,
            c.rms_before,
            c.rms_after,
            change,
            c.channel.unit()
        );
    }
    let _ = writeln!(s, "\nwhat differs and where (nominal model):");
    if d.located.groups.is_empty() {
        let _ = writeln!(s, "  no channel departs from its noise floor");
    }
    for g in &d.located.groups {
        let _ = writeln!(s, "  - {}", g.summary);
        let _ = writeln!(s, "    windows: {}", windows_text(&Some(g.windows.clone()), 4));
    }
    let _ = writeln!(s, "\nfindings:");
    if report.findings.is_empty() {
        let _ = writeln!(s, "  none");
    }
    for (i, f) in report.findings.iter().enumerate() {
        let _ = writeln!(
            s,
            "  {}. {} — explains {:.0}% of the {} residual variance in {}{}",
            i + 1,
            f.effect,
            100.0 * f.explains,
            f.share_measured().0,
            f.channels.join(", "),
            f.share_measured().1
        );
        for (k, v) in &f.parameters {
            let unit = f.unit(k);
            let _ = writeln!(s, "     {k} = {} {unit}", param_text(v, f.uncertainty.get(k)));
        }
        let _ = writeln!(s, "     windows: {}", windows_text(&f.windows, 4));
        let _ = writeln!(s, "     {}", f.summary);
    }
    let _ = writeln!(s, "\ndiscovered (outside the catalogue):");
    if report.discovered.is_empty() {
        let _ = writeln!(s, "  none");
    }
    for x in &report.discovered {
        let _ = writeln!(
            s,
            "  - {}: explains {:.0}% of its held-out residual variance (rms {:.4} → {:.4})",
            x.channel,
            100.0 * x.explains,
            x.rms_before,
            x.rms_after
        );
        for t in &x.terms {
            let _ = writeln!(s, "     {} × {}", number_text(t.coefficient, Some(t.uncertainty)), t.feature);
        }
        let _ = writeln!(s, "     {}", x.interpretation);
    }
    let _ = writeln!(s, "\nunexplained:");
    if report.unexplained.is_empty() {
        let _ = writeln!(s, "  none");
    }
    for u in &report.unexplained {
        let _ = writeln!(s, "  - {} ({}; windows: {})", u.summary, u.channels.join(", "), windows_text(&u.windows, 4));
    }
    let _ = writeln!(s, "\nconfounded:");
    if report.confounded.is_empty() {
        let _ = writeln!(s, "  none");
    }
    for c in &report.confounded {
        let _ = writeln!(s, "  - {}: {}", c.effects.join(" or "), c.summary);
    }
    hypotheses_text(&mut s, d);
    if let Some(rs) = &d.resim {
        let _ = writeln!(
            s,
            "\nre-simulation ({} open-loop windows of {:.1} s; median rms error):",
            rs.windows.len(),
            rs.window_s
        );
        let _ = writeln!(s, "  {:<18} {:>22} {:>22}", "", "nominal", "corrected");
        for (name, a, b) in rs.rows() {
            let _ = writeln!(s, "  {name:<18} {a:>22} {b:>22}");
        }
    }
    if !report.ignored_columns.is_empty() {
        let _ = writeln!(s, "\nignored columns: {}", report.ignored_columns.join(", "));
    }
    if !d.notes.is_empty() {
        let _ = writeln!(s, "\nnotes:");
        for n in &d.notes {
            let _ = writeln!(s, "  - {n}");
        }
    }
    s
}

/// Hypotheses shown in the terminal report's screening table (the rest are counted).
const SCREENING_SHOWN: usize = 8;

/// The first round of the explain stage: every hypothesis scored against the nominal model, best
/// first, with why it was not kept.
fn hypotheses_text(s: &mut String, d: &Diagnosis) {
    if d.hypotheses.is_empty() {
        return;
    }
    let _ = writeln!(s, "\nhypotheses screened against the nominal model (held-out gain / threshold, best first):");
    for h in d.hypotheses.iter().take(SCREENING_SHOWN) {
        let _ = writeln!(
            s,
            "  {:<26} {:>10.1} / {:<6.1} folds {}/{}  {}",
            h.label,
            h.gain,
            h.threshold,
            h.folds_improved,
            h.fold_gains.len(),
            h.outcome()
        );
    }
    if d.hypotheses.len() > SCREENING_SHOWN {
        let _ = writeln!(s, "  ... and {} more below these", d.hypotheses.len() - SCREENING_SHOWN);
    }
}

/// The report of one recording, diagnosed quietly (no progress, nothing printed or written): what
/// `rotormix fleet` and the Python bindings return.
pub fn report_of(args: &DiagnoseArgs) -> Result<Report, String> {
    let inputs = read_inputs(args)?;
    let d = diagnose::diagnose(&inputs.recording, &inputs.model, &Options::default(), &mut |_, _| {})
        .map_err(|e| format!("{}: {e}", args.recording.display()))?;
    Ok(to_report(&d, &file_name(&args.recording), &inputs.model_name, &inputs.recording.ignored_columns))
}

/// `rotormix diagnose`.
pub fn run(args: &DiagnoseArgs) -> Result<(), String> {
    run_and_keep(args).map(drop)
}

/// The effects whose findings change what an autopilot is told about its rotors.
const AUTOPILOT_EFFECTS: [EffectKind; 3] =
    [EffectKind::ThrustCurve, EffectKind::DragTorqueCurve, EffectKind::RotorFitness];

/// Autopilot settings of the corrected model ([`crate::autopilot`]) when one of its findings is a
/// thrust map, drag torque or fitness, in the model's rotor order (PX4's `CA_ROTORn` order for a
/// model from `rotormix convert`), and the parameter files written into `dir`.
fn autopilot_settings(d: &Diagnosis, dir: Option<&Path>) -> Result<Option<String>, String> {
    if !AUTOPILOT_EFFECTS.iter().any(|k| d.corrected.effect(*k).is_some()) {
        return Ok(None);
    }
    let (curve, rotors) = ThrustCurve::from_model(&d.corrected).map_err(|e| format!("autopilot settings: {e}"))?;
    let Some(all) = crate::autopilot::settings(&curve, Some(&rotors)) else { return Ok(None) };
    let mut text = crate::autopilot::report(&all);
    if let Some(dir) = dir {
        text += &crate::autopilot::files::write_all(&all, "the corrected model of a flight", dir)?;
    }
    Ok(Some(text))
}

/// `rotormix diagnose`, returning the diagnosis (for the demo, which compares it with a sealed
/// answer afterwards).
pub fn run_and_keep(args: &DiagnoseArgs) -> Result<Diagnosis, String> {
    let mut inputs_paths: Vec<&Path> = vec![&args.recording];
    if let Some(m) = &args.model {
        inputs_paths.push(m);
    }
    if args.mass.is_some() && (args.model.is_some() || !is_ulog(&args.recording)) {
        return Err("--mass is used only for a ULog diagnosed without --model (the nominal model's mass); \
                    give the mass in the model file instead"
            .into());
    }
    super::convert::check_mass(args.mass)?;
    if args.motor_channels.is_some() && !is_ulog(&args.recording) {
        return Err("--motor-channels is used only for a PX4 ULog (a CSV recording names its u1..uN columns)".into());
    }
    let files = outputs(args);
    let file_refs: Vec<&Path> = files.iter().map(PathBuf::as_path).collect();
    let dirs: Vec<&Path> = args.out.iter().map(PathBuf::as_path).collect();
    io::check_outputs(&inputs_paths, &file_refs, &dirs).map_err(|e| e.to_string())?;
    let inputs = read_inputs(args)?;
    if !inputs.conversion_notes.is_empty() {
        println!("converted {} in memory:", args.recording.display());
        for n in &inputs.conversion_notes {
            println!("  {n}");
        }
    }
    if !inputs.assumptions.is_empty() {
        println!("nominal model from the log's parameters; assumed:");
        for a in &inputs.assumptions {
            println!("  {a}");
        }
    }
    let rec = &inputs.recording;
    let warnings = crate::model::plausibility(&inputs.model);
    for w in &warnings {
        eprintln!("warning: {}: {}: {}", inputs.model_name, w.key, w.message);
    }
    let mut d =
        run_diagnosis(&inputs, &Options::default()).map_err(|e| format!("{}: {e}", args.recording.display()))?;
    d.notes.extend(warnings.iter().map(|w| format!("implausible model value {}: {}", w.key, w.message)));
    let report = to_report(&d, &file_name(&args.recording), &inputs.model_name, &rec.ignored_columns);
    // Validate before anything is printed as final or written.
    report.validate().map_err(|e| format!("internal error: the diagnosis report is invalid ({e})"))?;
    let summary = format!("{} rows over {:.1} s, {} rotors", rec.len(), rec.duration(), rec.u.len());
    print!("{}", terminal_report(&report, &d, &summary));
    if let Some(text) = autopilot_settings(&d, args.params_out.as_deref())? {
        print!("\n{text}");
    }
    let mut comments =
        vec![format!("corrected by rotormix diagnose: {} against {}", file_name(&args.recording), inputs.model_name)];
    if report.findings.is_empty() {
        comments.push("no finding: this is the nominal model".into());
    }
    for f in &report.findings {
        comments.push(format!("{}: {}", f.effect, f.summary));
    }
    comments.extend(inputs.assumptions.iter().map(|a| format!("assumed: {a}")));
    let comment_refs: Vec<&str> = comments.iter().map(String::as_str).collect();
    let write_model = |path: &Path| {
        crate::model::file::write_with_comments(path, &d.corrected, &comment_refs).map_err(|e| e.to_string())
    };
    let mut wrote = Vec::new();
    if let Some(p) = &args.json {
        report.write(p).map_err(|e| e.to_string())?;
        wrote.push(p.display().to_string());
    }
    if let Some(p) = &args.write_model {
        write_model(p)?;
        wrote.push(p.display().to_string());
    }
    if let Some(dir) = &args.out {
        std::fs::create_dir_all(dir).map_err(|e| format!("{}: cannot create directory: {e}", dir.display()))?;
        let (plots, errors) = plots::all(&d, rec, &inputs.model);
        for e in errors {
            eprintln!("warning: a plot was not drawn ({e})");
        }
        for p in &plots {
            let path = dir.join(&p.file);
            io::check_not_input(&path, &inputs_paths).map_err(|e| e.to_string())?;
            io::write_atomic(&path, p.svg.as_bytes()).map_err(|e| e.to_string())?;
        }
        let toml = crate::model::file::to_toml_string_with_comments(&d.corrected, &comment_refs);
        let page = html::Page {
            report: &report,
            diagnosis: &d,
            corrected_toml: &toml,
            plots: &plots,
            recording_summary: &summary,
            assumptions: &inputs.assumptions,
        };
        report.write(&dir.join("report.json")).map_err(|e| e.to_string())?;
        write_model(&dir.join("corrected.toml"))?;
        io::write_atomic(&dir.join("report.html"), html::render(&page).as_bytes()).map_err(|e| e.to_string())?;
        wrote.push(format!(
            "{}/{{report.html, report.json, corrected.toml, {}}}",
            dir.display(),
            plots.iter().map(|p| p.file.as_str()).collect::<Vec<_>>().join(", ")
        ));
    }
    if !wrote.is_empty() {
        println!("\nwrote {}", wrote.join(", "));
    }
    Ok(d)
}
