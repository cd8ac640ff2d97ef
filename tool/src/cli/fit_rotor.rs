//! `rotormix fit-rotor STAND.csv [--columns ...] [--u-range a,b] [--plot DIR] [--model-out motor.toml]`:
//! f(u), τ(u) and κ(f) from thrust-stand data (the paper's Figs. 3–4).

use crate::autopilot::{self, RotorSetup, Spin, ThrustCurve};
use crate::stand::{self, ColumnChoice, StandFit, StandOptions, StandTable};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// The arguments of `rotormix fit-rotor` as plain data (the binary parses them from the command line).
#[derive(Clone, Debug)]
pub struct FitRotorArgs {
    /// The stand file (RCbenchmark/Tyto CSV, Crazyflie system-id CSV, or a whitespace table).
    pub stand: PathBuf,
    /// Columns, as `u=NAME[:UNIT],thrust=...,torque=...,voltage=...` (NAME: header text or
    /// 1-based index; UNIT e.g. us, %, pwm16, N, gf, kgf, Nm, kgfcm, V).
    pub columns: Option<String>,
    /// Raw command values that map to u = 0 and u = 1, e.g. 1000,2000 (µs).
    pub u_range: Option<String>,
    /// Rotors measured together (thrust and torque are divided by it), e.g. 4 for a whole Crazyflie.
    pub rotors: f64,
    /// Leave out rows below this fraction of the largest thrust (motor stopped / spin-up).
    pub min_thrust: f64,
    /// Write thrust and κ(f) figures (SVG) into this folder.
    pub plot: Option<PathBuf>,
    /// Write the `[motor]` table (and `[effects.battery_sag]`) to this TOML file.
    pub model_out: Option<PathBuf>,
    /// Write the autopilot parameter files ([`autopilot::files::file_name`]) into this folder.
    pub params_out: Option<PathBuf>,
    /// The vehicle's rotor directions in the autopilot's order (`ccw,ccw,cw,cw`), for PX4's
    /// per-rotor `CA_ROTORn_KM` and `CA_ROTORn_CT`.
    pub spin: Option<String>,
}

/// The rotors of `--spin` (healthy: fitness 1).
pub fn spins(spec: &str) -> Result<Vec<RotorSetup>, String> {
    spec.split(',')
        .map(|s| {
            let spin = Spin::parse(s).ok_or_else(|| format!("--spin: `{}` is neither ccw nor cw", s.trim()))?;
            Ok(RotorSetup { spin, fitness: 1.0 })
        })
        .collect()
}

/// The autopilot settings of a stand fit, as text, and the parameter files written into `dir`
/// (already checked against the inputs by [`run`]).
pub fn autopilot_settings(
    fit: &StandFit,
    source: &str,
    spin: Option<&str>,
    dir: Option<&Path>,
) -> Result<String, String> {
    let spins = spin.map(spins).transpose()?;
    let all = autopilot::settings(&ThrustCurve::from_stand(fit), spins.as_deref())
        .ok_or("autopilot settings: fewer than three stand rows in the commands an autopilot's form spans")?;
    let mut text = autopilot::report(&all);
    if let Some(dir) = dir {
        text += &autopilot::files::write_all(&all, source, dir)?;
    }
    Ok(text)
}

/// The stand options these arguments ask for.
pub fn options(args: &FitRotorArgs) -> Result<StandOptions, String> {
    let mut o = StandOptions { rotors: args.rotors, min_thrust_fraction: args.min_thrust, ..StandOptions::default() };
    if let Some(spec) = &args.columns {
        for part in spec.split(',').map(str::trim).filter(|p| !p.is_empty()) {
            let (key, val) = part.split_once('=').ok_or_else(|| format!("--columns: `{part}` is not KEY=COLUMN"))?;
            let choice = Some(ColumnChoice::parse(val));
            match key.trim() {
                "u" | "command" | "esc" => o.command = choice,
                "thrust" | "f" => o.thrust = choice,
                "torque" | "tau" => o.torque = choice,
                "voltage" | "v" | "vbat" => o.voltage = choice,
                k => return Err(format!("--columns: unknown key `{k}` (u, thrust, torque, voltage)")),
            }
        }
    }
    if let Some(r) = &args.u_range {
        let (a, b) = r.split_once(',').ok_or_else(|| format!("--u-range: `{r}` is not a,b"))?;
        let p = |s: &str| s.trim().parse::<f64>().map_err(|_| format!("--u-range: `{s}` is not a number"));
        o.u_range = Some((p(a)?, p(b)?));
    }
    Ok(o)
}

/// Reads and fits a stand file.
pub fn fit_file(args: &FitRotorArgs) -> Result<(StandTable, StandFit), String> {
    let opts = options(args)?;
    let table = stand::read(&args.stand, &opts).map_err(|e| e.to_string())?;
    let fit = stand::fit(&table, &opts).map_err(|e| e.to_string())?;
    Ok((table, fit))
}

/// The fit report: rows, polynomials, residuals, κ, battery sag.
pub fn report(table: &StandTable, fit: &StandFit) -> String {
    let mut s = String::new();
    let k = |p: [f64; 3]| format!("[{:.5e}, {:.5e}, {:.5e}]", p[0], p[1], p[2]);
    let _ = writeln!(
        s,
        "{}: {} rows used ({} below spin-up left out), u in [{:.3}, {:.3}]",
        table.source,
        fit.used.len(),
        fit.dropped,
        fit.u_span.0,
        fit.u_span.1
    );
    for n in &table.notes {
        let _ = writeln!(s, "  {n}");
    }
    if fit.voltage_normalised {
        let _ = writeln!(s, "  thrust and torque scaled to v_ref by the battery-sag fit before the polynomial fits");
    }
    let t = fit.thrust;
    let _ = writeln!(
        s,
        "  f(u) = k2 u² + k1 u + k0 = {} N, RMS {:.4} N, max {:.4} N",
        k(t.poly.to_array()),
        t.rms,
        t.max_abs
    );
    let p = fit.thrust_pure;
    let _ = writeln!(
        s,
        "  pure quadratic f = k u²: k = {:.5e} N, RMS {:.4} N ({:.1}× the full fit's)",
        p.poly.k2,
        p.rms,
        p.rms / t.rms
    );
    if let (Some(q), Some(qp)) = (fit.torque, fit.torque_pure) {
        let _ = writeln!(
            s,
            "  τ(u) = {} N m, RMS {:.3e} N m; pure k u²: RMS {:.3e} N m",
            k(q.poly.to_array()),
            q.rms,
            qp.rms
        );
    }
    if let Some((kc, rms)) = fit.kappa_constant {
        let fmax = fit.used.iter().map(|r| r.thrust).fold(0.0, f64::max);
        let (f0, f1) = (0.1 * fmax, fmax);
        let (k0, k1) = (fit.kappa(f0).unwrap_or(f64::NAN), fit.kappa(f1).unwrap_or(f64::NAN));
        let _ = writeln!(
            s,
            "  κ constant (τ = κ f): {kc:.5} m, torque RMS {rms:.3e} N m; κ(f) of eq. 5: {k0:.5} m at f = {f0:.3} N → {k1:.5} m at f = {f1:.3} N"
        );
    }
    match fit.battery_sag {
        Some(b) => {
            let _ = writeln!(
                s,
                "  battery_sag: thrust ∝ (V/{:.3} V)^{:.3} ± {:.3} ({} command bins, {} visits){}",
                b.v_ref,
                b.exponent,
                b.std_error,
                b.bins,
                b.rows,
                if fit.voltage_normalised {
                    ""
                } else {
                    " - not a physical sag (negative or insignificant: voltage compensation, hysteresis or drift?), not applied"
                }
            );
        }
        None if table.has_voltage() => {
            let _ = writeln!(
                s,
                "  battery_sag: not estimable (no command held at clearly different voltages, e.g. a single sweep)"
            );
        }
        None => {}
    }
    s
}

/// The fit as JSON: f(u) and τ(u) of eqs. (3)-(4) ([k2, k1, k0], N and N m, u in [0, 1]) with their
/// RMS residuals, the constant κ (m), the battery-sag exponent, the rows used and the command span,
/// and every autopilot's settings (name and value) with the largest deviation of its form, N.
pub fn fit_json(fit: &StandFit) -> String {
    let poly =
        |p: &rotormix::rotor::PolynomialFit<f64>| serde_json::json!({"coefficients": p.poly.to_array(), "rms": p.rms});
    let autopilots = autopilot::settings(&ThrustCurve::from_stand(fit), None).unwrap_or_default();
    let settings: Vec<serde_json::Value> = autopilots
        .iter()
        .map(|a| {
            let params: serde_json::Map<String, serde_json::Value> =
                a.settings.iter().map(|s| (s.name.clone(), serde_json::json!(s.value))).collect();
            serde_json::json!({
                "autopilot": a.autopilot.name(),
                "parameters": params,
                "max_deviation": a.agreement.max_deviation.0,
                "follows": a.agreement.outside.is_none(),
            })
        })
        .collect();
    serde_json::json!({
        "thrust": poly(&fit.thrust),
        "torque": fit.torque.as_ref().map(poly),
        "kappa": fit.kappa_constant.map(|(k, _)| k),
        "battery_sag_exponent": fit.battery_sag.filter(|_| fit.voltage_normalised).map(|b| b.exponent),
        "rows": fit.used.len(),
        "u_span": [fit.u_span.0, fit.u_span.1],
        "autopilots": settings,
    })
    .to_string()
}

/// `rotormix fit-rotor`.
pub fn run(args: &FitRotorArgs) -> Result<(), String> {
    let stem = args.stand.file_stem().map_or("stand".to_string(), |s| s.to_string_lossy().into_owned());
    let plots: Vec<PathBuf> = args.plot.iter().flat_map(|d| stand::plot_files(d, &stem)).collect();
    let params: Vec<PathBuf> = args.params_out.iter().flat_map(|d| autopilot::files::paths(d)).collect();
    let files: Vec<&Path> = args.model_out.iter().chain(&plots).chain(&params).map(PathBuf::as_path).collect();
    let dirs: Vec<&Path> = args.plot.iter().chain(&args.params_out).map(PathBuf::as_path).collect();
    crate::io::check_outputs(&[&args.stand], &files, &dirs).map_err(|e| e.to_string())?;
    let (table, fit) = fit_file(args)?;
    print!("{}", report(&table, &fit));
    let source = args.stand.display().to_string();
    print!("{}", autopilot_settings(&fit, &source, args.spin.as_deref(), args.params_out.as_deref())?);
    if let Some(dir) = &args.plot {
        for p in stand::plot(&fit, &stem, dir, &stem)? {
            println!("wrote {}", p.display());
        }
    }
    if let Some(path) = &args.model_out {
        crate::io::write_atomic(path, fit.motor_toml(&args.stand.display().to_string()).as_bytes())
            .map_err(|e| e.to_string())?;
        println!("wrote {}", path.display());
    }
    Ok(())
}
