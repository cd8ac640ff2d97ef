//! The fits of a stand table: f(u) and τ(u) (eqs. 3–4), the pure quadratic (Fig. 3), κ(f) (eq. 5,
//! Fig. 4), the battery-sag exponent, and the `[motor]` table for a model file.

use super::{StandError, StandOptions, StandRow, StandTable};
use crate::model::{file, DragSpec, MotorSpec};
use crate::physics::effects::Effect;
use rotormix::rotor::{fit_pure_quadratic, fit_quadratic, fit_rotor, PolynomialFit, Quadratic, StandSample};

/// One bin's visits: (u, V, f).
type Visit = (i64, Vec<(f64, f64, f64)>);

/// The `battery_sag` fit: thrust at a fixed command ∝ (V / v_ref)^exponent.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BatterySagFit {
    /// Reference voltage (median of the rows used), V.
    pub v_ref: f64,
    /// Exponent n.
    pub exponent: f64,
    /// Standard error of n.
    pub std_error: f64,
    /// Command bins used (at least two held steps and a voltage spread each).
    pub bins: usize,
    /// Held steps (or single rows) in those bins.
    pub rows: usize,
}

/// The fits of one stand table.
#[derive(Clone, Debug, PartialEq)]
pub struct StandFit {
    /// f(u), eq. (3), N.
    pub thrust: PolynomialFit<f64>,
    /// Pure quadratic f = k u² (Fig. 3's comparison).
    pub thrust_pure: PolynomialFit<f64>,
    /// τ(u), eq. (4), N m, when torque was measured.
    pub torque: Option<PolynomialFit<f64>>,
    /// Pure quadratic τ = k u².
    pub torque_pure: Option<PolynomialFit<f64>>,
    /// Least-squares constant κ (τ = κ f), m, and its RMS torque residual, N m.
    pub kappa_constant: Option<(f64, f64)>,
    /// The battery-sag exponent, when voltage was recorded and varies at fixed commands.
    pub battery_sag: Option<BatterySagFit>,
    /// Rows used (thrust above [`StandOptions::min_thrust_fraction`] of the largest).
    pub used: Vec<StandRow>,
    /// Rows left out as below spin-up.
    pub dropped: usize,
    /// Range of u of the rows used.
    pub u_span: (f64, f64),
    /// `true` when thrust and torque were scaled to `v_ref` by the battery-sag fit before the
    /// polynomial fits (only for a positive exponent at least twice its standard error).
    pub voltage_normalised: bool,
}

impl StandFit {
    /// κ(f) = τ(u(f)) / f of the fitted polynomials (eq. 5), m.
    pub fn kappa(&self, f: f64) -> Option<f64> {
        let tau = self.torque?.poly;
        let u = self.thrust.poly.increasing_root(f);
        Some(tau.eval(u) / f)
    }

    /// Checks that the `[motor]` table of these fits is a rotor model the model reader accepts
    /// (thrust increasing and positive over u ∈ [0, 1], drag torque valid), with placeholder time
    /// constants (a static stand cannot measure them) and κ = 0.01 m without a torque column.
    pub fn motor_check(&self) -> Result<(), String> {
        rotor_model_of(self.motor_spec(0.02, 0.02, 0.01))
    }

    /// `true` when the fitted τ(u) makes a valid rotor model with the fitted f(u) (drag torque
    /// positive over the thrust range); otherwise the `[motor]` table uses the constant κ.
    pub fn torque_usable(&self) -> bool {
        self.torque.is_some_and(|t| self.torque_usable_with(t))
    }

    /// The `[motor]` table of these fits (u in [0, 1]); the time constants are not measurable by a
    /// static stand and must be given. Without a torque column `kappa` is used; with a τ(u) fit
    /// that is not positive over the thrust range ([`StandFit::torque_usable`]), the fitted constant κ.
    pub fn motor_spec(&self, alpha_up: f64, alpha_down: f64, kappa: f64) -> MotorSpec {
        MotorSpec {
            thrust: self.thrust.poly.to_array(),
            drag: match (self.torque, self.kappa_constant) {
                (Some(t), _) if self.torque_usable_with(t) => DragSpec::Torque(t.poly.to_array()),
                (Some(_), Some((k, _))) => DragSpec::Kappa(k),
                _ => DragSpec::Kappa(kappa),
            },
            alpha_up,
            alpha_down,
            u_min: 0.0,
            u_max: 1.0,
            fitness: None,
            v_ref: self.battery_sag.filter(|_| self.voltage_normalised).map(|b| b.v_ref),
        }
    }

    fn torque_usable_with(&self, t: PolynomialFit<f64>) -> bool {
        let spec = MotorSpec {
            thrust: self.thrust.poly.to_array(),
            drag: DragSpec::Torque(t.poly.to_array()),
            alpha_up: 0.02,
            alpha_down: 0.02,
            u_min: 0.0,
            u_max: 1.0,
            fitness: None,
            v_ref: None,
        };
        rotor_model_of(spec).is_ok()
    }

    /// The `[motor]` table (and `[effects.battery_sag]` when fitted) as TOML text for a model file
    /// (spec section 2), written by the model writer ([`file::motor_table`]), with the fit quality
    /// as comments. What a static stand cannot measure (the time constants; `kappa` without a
    /// torque column) is left as `# key = ?` lines to fill in.
    pub fn motor_toml(&self, source: &str) -> String {
        let mut s = format!("# fitted by `rotormix fit-rotor` from {source}\n");
        s += &format!(
            "# thrust RMS residual {:.4} N over {} rows, u in [{:.3}, {:.3}]\n",
            self.thrust.rms, self.thrust.samples, self.u_span.0, self.u_span.1
        );
        if let Some(t) = self.torque {
            s += &format!("# drag torque RMS residual {:.3e} N m\n", t.rms);
            if !self.torque_usable() {
                s += "# the fitted tau(u) is not positive over the thrust range: the constant kappa is used instead\n";
            }
        }
        const STATIC: &str = "not measurable on a static stand, give it";
        let mut unknown = vec![("alpha_up", STATIC), ("alpha_down", STATIC)];
        if self.torque.is_none() {
            unknown.push(("kappa", "no torque measured, give it (or torque = [k2, k1, k0] in N m)"));
        }
        s += &file::motor_table(&self.motor_spec(0.0, 0.0, 0.0), &unknown);
        if let Some(b) = self.battery_sag.filter(|_| self.voltage_normalised) {
            s += &format!("\n# battery_sag exponent ± {:.3} (1 s.e.), {} command bins\n", b.std_error, b.bins);
            s += &file::effect_table(&Effect::BatterySag { v_ref: b.v_ref, exponent: b.exponent });
        }
        s
    }
}

/// Fits a stand table: eqs. (3)–(5), the pure quadratic and the battery-sag exponent.
pub fn fit(table: &StandTable, opts: &StandOptions) -> Result<StandFit, StandError> {
    let err = |m: String| StandError { file: table.source.clone(), line: None, column: None, message: m };
    let fmax = table.rows.iter().map(|r| r.thrust).fold(f64::MIN, f64::max);
    let mut used: Vec<StandRow> =
        table.rows.iter().copied().filter(|r| r.thrust >= opts.min_thrust_fraction * fmax && r.thrust > 0.0).collect();
    let dropped = table.rows.len() - used.len();
    if used.len() < 3 {
        return Err(err(format!(
            "only {} rows with thrust above {} of the largest",
            used.len(),
            opts.min_thrust_fraction
        )));
    }
    check_distinct_commands(&used, 3).map_err(err)?;
    let battery_sag = if used.iter().all(|r| r.voltage.is_some_and(|v| v > 0.0)) { sag(&used) } else { None };
    // Only a physical (positive, significant) sag is used to refer the data to v_ref.
    let voltage_normalised = battery_sag.is_some_and(|b| b.exponent > 0.0 && b.exponent > 2.0 * b.std_error);
    if let Some(b) = battery_sag.filter(|_| voltage_normalised) {
        for r in used.iter_mut() {
            let k = (b.v_ref / r.voltage.unwrap_or(b.v_ref)).powf(b.exponent);
            r.thrust *= k;
            r.torque = r.torque.map(|q| q * k);
        }
    }
    let pts = || used.iter().map(|r| (r.u, r.thrust));
    let e = |x: rotormix::Error| err(format!("fit failed: {x}"));
    let thrust_pure = fit_pure_quadratic(pts()).map_err(e)?;
    let has_torque = used.iter().all(|r| r.torque.is_some());
    let (thrust, torque, torque_pure, kappa_constant) = if has_torque {
        let samples: Vec<StandSample<f64>> = used
            .iter()
            .map(|r| StandSample { command: r.u, thrust: r.thrust, torque: r.torque.unwrap_or(0.0) })
            .collect();
        let rf = fit_rotor(&samples).map_err(e)?;
        let tp = fit_pure_quadratic(used.iter().map(|r| (r.u, r.torque.unwrap_or(0.0)))).map_err(e)?;
        let (stf, sff) =
            used.iter().fold((0.0, 0.0), |(a, b), r| (a + r.torque.unwrap_or(0.0) * r.thrust, b + r.thrust * r.thrust));
        let k = stf / sff;
        let rms = (used.iter().map(|r| (r.torque.unwrap_or(0.0) - k * r.thrust).powi(2)).sum::<f64>()
            / used.len() as f64)
            .sqrt();
        (rf.thrust, Some(rf.torque), Some(tp), Some((k, rms)))
    } else {
        (fit_quadratic(pts()).map_err(e)?, None, None, None)
    };
    let u_span = used.iter().fold((f64::MAX, f64::MIN), |(a, b), r| (a.min(r.u), b.max(r.u)));
    check_increasing(&used, &thrust.poly, u_span).map_err(err)?;
    let fit = StandFit {
        thrust,
        thrust_pure,
        torque,
        torque_pure,
        kappa_constant,
        battery_sag,
        used,
        dropped,
        u_span,
        voltage_normalised,
    };
    fit.motor_check().map_err(|e| err(format!("the fitted [motor] table is not a usable rotor model: {e}")))?;
    Ok(fit)
}

/// The core's rotor-model check of a `[motor]` table (what the model reader applies).
fn rotor_model_of(spec: MotorSpec) -> Result<(), String> {
    let mut m = crate::model::VehicleModel::paper_reference();
    m.motor = spec;
    m.rotor_model().map(drop).map_err(|e| e.describe().to_string())
}

/// Distinct commands each fitted coefficient needs, so that a fit is tested by the data and not
/// merely interpolated through it (a quadratic through 3 commands fits exactly, whatever the rotor).
pub const COMMANDS_PER_COEFFICIENT: usize = 3;

/// Refuses fewer than [`COMMANDS_PER_COEFFICIENT`] distinct commands per coefficient.
fn check_distinct_commands(rows: &[StandRow], coefficients: usize) -> Result<(), String> {
    let mut u: Vec<f64> = rows.iter().map(|r| r.raw_command).collect();
    u.sort_by(f64::total_cmp);
    u.dedup();
    let need = COMMANDS_PER_COEFFICIENT * coefficients;
    if u.len() < need {
        return Err(format!(
            "only {} distinct commands above spin-up: f(u) = k2 u² + k1 u + k0 has {coefficients} coefficients and \
             needs at least {need} distinct commands to be tested rather than fitted exactly; measure more command steps",
            u.len()
        ));
    }
    Ok(())
}

/// Refuses a thrust that decreases with the command: the fit falls from the lower to the upper
/// end of the measured span, or the mean thrust of the top quarter of commands is below that of
/// the bottom quarter (a reversed command or thrust column).
fn check_increasing(rows: &[StandRow], poly: &Quadratic<f64>, (u0, u1): (f64, f64)) -> Result<(), String> {
    let mut by_u: Vec<&StandRow> = rows.iter().collect();
    by_u.sort_by(|a, b| a.u.total_cmp(&b.u));
    let q = (by_u.len() / 4).max(1);
    let mean = |rs: &[&StandRow]| rs.iter().map(|r| r.thrust).sum::<f64>() / rs.len() as f64;
    let (low, high) = (mean(&by_u[..q]), mean(&by_u[by_u.len() - q..]));
    if high <= low || poly.eval(u1) <= poly.eval(u0) {
        return Err(format!(
            "thrust decreases with the command ({high:.4} N in the top quarter of commands, {low:.4} N in the bottom \
             quarter): is the command column reversed, or the wrong column taken as thrust? (see --columns)"
        ));
    }
    Ok(())
}

/// The battery-sag exponent from thrust at equal commands and different voltages.
///
/// Consecutive rows with the same command (a held step) are first averaged over their second half
/// (the settled part), so that the load-induced voltage dip and the spin-up within a step do not
/// masquerade as sag. Steps are then binned by command (exactly, when commands repeat; else in
/// bins 0.01 wide in u, with a within-bin slope on u), and ln f is regressed on ln V within the bins
/// (pooled, bin means removed). Each bin's points are its visits (maximal runs of consecutive
/// steps in the bin, averaged), so a bin compares one command at different states of charge, not
/// neighbouring commands of one sweep. Bins need two visits and a 0.5 % voltage spread; only steps above
/// 10 % of the largest thrust are used. `None` when the data cannot tell (e.g. one monotone sweep,
/// where voltage is a function of the command).
fn sag(rows: &[StandRow]) -> Option<BatterySagFit> {
    let fmax = rows.iter().map(|r| r.thrust).fold(f64::MIN, f64::max);
    // Held steps, in file order.
    let mut sorted: Vec<&StandRow> = rows.iter().collect();
    sorted.sort_by_key(|r| r.line);
    let mut steps: Vec<(f64, f64, f64, f64)> = Vec::new(); // (raw, u, V, f)
    let mut k = 0;
    while k < sorted.len() {
        let mut j = k + 1;
        while j < sorted.len() && sorted[j].raw_command == sorted[k].raw_command {
            j += 1;
        }
        let settled = &sorted[k + (j - k) / 2..j];
        let m = settled.len() as f64;
        let v = settled.iter().map(|r| r.voltage.unwrap_or(0.0)).sum::<f64>() / m;
        let f = settled.iter().map(|r| r.thrust).sum::<f64>() / m;
        steps.push((sorted[k].raw_command, sorted[k].u, v, f));
        k = j;
    }
    let mut distinct: Vec<f64> = steps.iter().map(|s| s.0).collect();
    distinct.sort_by(f64::total_cmp);
    distinct.dedup();
    let exact = distinct.len() * 2 <= steps.len();
    // Visits: maximal runs of consecutive steps in the same bin, averaged to one point each, so
    // that a bin compares the same command at different times (states of charge), not neighbouring
    // commands of one sweep.
    let mut bins: std::collections::BTreeMap<i64, Vec<(f64, f64, f64)>> = Default::default();
    let mut current: Option<Visit> = None;
    let flush = |cur: Option<Visit>, bins: &mut std::collections::BTreeMap<i64, Vec<(f64, f64, f64)>>| {
        if let Some((key, pts)) = cur {
            let m = pts.len() as f64;
            let mean = |i: usize| pts.iter().map(|p| [p.0, p.1, p.2][i]).sum::<f64>() / m;
            bins.entry(key).or_default().push((mean(0), mean(1), mean(2)));
        }
    };
    for &(raw, u, v, f) in steps.iter().filter(|s| s.3 > 0.1 * fmax && s.2 > 0.0) {
        let key = if exact { (raw * 1e6).round() as i64 } else { (u * 100.0).round() as i64 };
        match &mut current {
            Some((k, pts)) if *k == key => pts.push((u, v, f)),
            _ => {
                flush(current.take(), &mut bins);
                current = Some((key, vec![(u, v, f)]));
            }
        }
    }
    flush(current, &mut bins);
    let (mut sxx, mut sxu, mut suu, mut sxy, mut suy, mut n, mut nb) = (0.0, 0.0, 0.0, 0.0, 0.0, 0usize, 0usize);
    let mut used: Vec<(f64, f64, f64)> = Vec::new();
    let mut volts = Vec::new();
    for b in bins.values() {
        let (vmin, vmax) = b.iter().fold((f64::MAX, f64::MIN), |(a, c), p| (a.min(p.1), c.max(p.1)));
        if b.len() < 2 || vmax - vmin < 0.005 * vmax {
            continue;
        }
        let m = b.len() as f64;
        let xm = b.iter().map(|p| p.1.ln()).sum::<f64>() / m;
        let ym = b.iter().map(|p| p.2.ln()).sum::<f64>() / m;
        let um = b.iter().map(|p| p.0).sum::<f64>() / m;
        for p in b {
            let (x, y, u) = (p.1.ln() - xm, p.2.ln() - ym, p.0 - um);
            sxx += x * x;
            sxu += x * u;
            suu += u * u;
            sxy += x * y;
            suy += u * y;
            used.push((x, u, y));
            volts.push(p.1);
        }
        n += b.len();
        nb += 1;
    }
    if nb < 3 || n < 8 || sxx <= 0.0 {
        return None;
    }
    let det = sxx * suu - sxu * sxu;
    let with_slope = !exact && suu > 1e-12 && det > 1e-12 * sxx * suu;
    let (exponent, slope) =
        if with_slope { ((sxy * suu - suy * sxu) / det, (sxx * suy - sxu * sxy) / det) } else { (sxy / sxx, 0.0) };
    let ssr: f64 = used.iter().map(|(x, u, y)| (y - exponent * x - slope * u).powi(2)).sum();
    let params = if with_slope { 2 } else { 1 };
    let dof = n.saturating_sub(nb + params).max(1) as f64;
    let var_n = if with_slope { ssr / dof * suu / det } else { ssr / dof / sxx };
    volts.sort_by(f64::total_cmp);
    let v_ref = volts[volts.len() / 2];
    (exponent.is_finite() && var_n.is_finite()).then_some(BatterySagFit {
        v_ref,
        exponent,
        std_error: var_n.sqrt(),
        bins: nb,
        rows: n,
    })
}
