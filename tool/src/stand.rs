//! Thrust-stand import and fitting (std only, feature `tool`): the paper's Figs. 3–4 from a user's
//! own load-cell data.
//!
//! [`parse`] / [`read`] take a stand export (RCbenchmark / Tyto CSV, the Crazyflie system-id
//! tables, whitespace-separated tables, `,` `;` tab or blank separated, decimal commas with `;`),
//! find the command, thrust, torque and voltage columns by name (or as given), convert their units
//! to SI and normalise the command to u ∈ [0, 1]. [`fit`] fits f(u) and τ(u) (eqs. 3–4, core
//! [`fit_rotor`]), compares them with the pure quadratic of the earlier literature (Fig. 3),
//! computes κ(f) = τ(u(f))/f (eq. 5) against the measured τ/f (Fig. 4) and, where voltage was
//! recorded, the `battery_sag` exponent. [`plot`] draws both figures as SVG.

use crate::model::{DragSpec, MotorSpec};
use rotormix::rotor::{fit_pure_quadratic, fit_quadratic, fit_rotor, PolynomialFit, Quadratic, StandSample};
use std::fmt;
use std::path::{Path, PathBuf};

/// Standard gravity for kgf / gf conversions, m/s².
pub const G0: f64 = 9.80665;

/// An error in a stand file, with its place.
#[derive(Clone, Debug, PartialEq)]
pub struct StandError {
    /// File name as given.
    pub file: String,
    /// 1-based line, when the error is on one.
    pub line: Option<usize>,
    /// Column (header name or 1-based index), when the error is in one.
    pub column: Option<String>,
    /// What is wrong.
    pub message: String,
}

impl fmt::Display for StandError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.file)?;
        if let Some(l) = self.line {
            write!(f, ":{l}")?;
        }
        if let Some(c) = &self.column {
            write!(f, ": column `{c}`")?;
        }
        write!(f, ": {}", self.message)
    }
}

impl std::error::Error for StandError {}

/// The four quantities a stand file provides.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Quantity {
    /// Motor command (ESC signal).
    Command,
    /// Thrust.
    Thrust,
    /// Drag (yaw) torque.
    Torque,
    /// Battery / supply voltage.
    Voltage,
}

/// Units of the command column.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum CommandUnit {
    /// ESC pulse width, µs (normalised by [`StandOptions::u_range`], default 1000–2000 µs).
    Microseconds,
    /// Throttle, % (÷ 100).
    Percent,
    /// 16-bit PWM duty, 0–65535 (Crazyflie; ÷ 65535).
    Pwm16,
    /// Already normalised.
    Normalized,
}

/// One column choice: a header name or a 1-based index, with an optional unit overriding the
/// header's (e.g. `us`, `%`, `pwm16`, `N`, `gf`, `kgf`, `Nm`, `kgfcm`, `V`).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ColumnChoice {
    /// Header name (case-insensitive) or 1-based index.
    pub column: String,
    /// Unit, if not the header's.
    pub unit: Option<String>,
}

impl ColumnChoice {
    /// Parses `NAME`, `NAME:UNIT`, `3` or `3:UNIT`.
    pub fn parse(s: &str) -> ColumnChoice {
        match s.rsplit_once(':') {
            Some((c, u)) if !u.is_empty() && !c.is_empty() => {
                ColumnChoice { column: c.trim().to_string(), unit: Some(u.trim().to_string()) }
            }
            _ => ColumnChoice { column: s.trim().to_string(), unit: None },
        }
    }
}

/// How to read a stand file.
#[derive(Clone, Debug, PartialEq)]
pub struct StandOptions {
    /// Column of the command (auto-detected when `None`).
    pub command: Option<ColumnChoice>,
    /// Column of the thrust.
    pub thrust: Option<ColumnChoice>,
    /// Column of the torque (`None`: auto-detected, may be absent).
    pub torque: Option<ColumnChoice>,
    /// Column of the voltage (`None`: auto-detected, may be absent).
    pub voltage: Option<ColumnChoice>,
    /// Raw command values mapped to u = 0 and u = 1 (µs: default 1000, 2000; %: 0, 100; 16-bit
    /// PWM: 0, 65535).
    pub u_range: Option<(f64, f64)>,
    /// Rotors that produced the measured thrust and torque together (a whole Crazyflie on a load
    /// cell: 4); values are divided by it to get one rotor's.
    pub rotors: f64,
    /// Rows with thrust below this fraction of the largest thrust are left out of the fits (motor
    /// stopped or below spin-up).
    pub min_thrust_fraction: f64,
}

impl Default for StandOptions {
    fn default() -> Self {
        StandOptions {
            command: None,
            thrust: None,
            torque: None,
            voltage: None,
            u_range: None,
            rotors: 1.0,
            min_thrust_fraction: 0.02,
        }
    }
}

/// One stand measurement in SI units.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StandRow {
    /// 1-based line of the file.
    pub line: usize,
    /// Command as recorded.
    pub raw_command: f64,
    /// Normalised command u.
    pub u: f64,
    /// One rotor's thrust, N.
    pub thrust: f64,
    /// One rotor's drag torque (sign chosen so that it is positive on average), N m.
    pub torque: Option<f64>,
    /// Voltage, V.
    pub voltage: Option<f64>,
}

/// A stand file read into SI rows, with how each column was understood.
#[derive(Clone, Debug, PartialEq)]
pub struct StandTable {
    /// File name as given.
    pub source: String,
    /// The rows with command and thrust (rows with an empty command or thrust cell are skipped).
    pub rows: Vec<StandRow>,
    /// One line per mapping decision (column, unit, conversion, sign, skipped rows).
    pub notes: Vec<String>,
}

impl StandTable {
    /// `true` when every row has a torque.
    pub fn has_torque(&self) -> bool {
        !self.rows.is_empty() && self.rows.iter().all(|r| r.torque.is_some())
    }

    /// `true` when every row has a voltage.
    pub fn has_voltage(&self) -> bool {
        !self.rows.is_empty() && self.rows.iter().all(|r| r.voltage.is_some())
    }
}

/// Reads a stand file.
pub fn read(path: &Path, opts: &StandOptions) -> Result<StandTable, StandError> {
    let name = path.display().to_string();
    let text = std::fs::read_to_string(path).map_err(|e| StandError {
        file: name.clone(),
        line: None,
        column: None,
        message: e.to_string(),
    })?;
    parse(&text, &name, opts)
}

/// A column's header split into a lower-case base name and its unit (the text in `(...)` or
/// `[...]`), with µ/μ written `u`.
fn split_header(h: &str) -> (String, String) {
    let h = h.trim().replace(['µ', 'μ'], "u").to_lowercase();
    let open = h.find(['(', '[']);
    match open {
        Some(i) => {
            let close = h[i..].find([')', ']']).map_or(h.len(), |j| i + j);
            (h[..i].trim().to_string(), h[i + 1..close].trim().to_string())
        }
        None => (h.trim().to_string(), String::new()),
    }
}

fn detect(headers: &[(String, String)], q: Quantity) -> Option<usize> {
    let prefixes: &[&str] = match q {
        Quantity::Command => &["esc signal", "esc", "pwm", "throttle", "command", "input", "u"],
        Quantity::Thrust => &["thrust", "weight", "force", "load"],
        Quantity::Torque => &["torque", "moment"],
        Quantity::Voltage => &["voltage", "vbat", "v"],
    };
    for p in prefixes {
        let exact_only = p.len() <= 3; // "u", "v", "esc", "pwm" must be the whole base name
        if let Some(i) = headers.iter().position(|(b, _)| if exact_only { b == p } else { b.starts_with(p) }) {
            return Some(i);
        }
    }
    None
}

struct Column {
    index: usize,
    label: String,
    unit: String,
}

/// Thrust unit → N per unit.
fn thrust_factor(unit: &str) -> Option<f64> {
    Some(match unit.replace(' ', "").as_str() {
        "n" => 1.0,
        "gf" | "g" | "grams" => G0 * 1e-3,
        "kgf" | "kg" => G0,
        "lbf" | "lb" => 4.448_221_615,
        "ozf" | "oz" => 0.278_013_85,
        "mn" => 1e-3,
        _ => return None,
    })
}

/// Torque unit → N m per unit.
fn torque_factor(unit: &str) -> Option<f64> {
    let u: String = unit.chars().filter(|c| !matches!(c, ' ' | '·' | '*' | '.' | '⋅' | '-')).collect();
    Some(match u.as_str() {
        "nm" => 1.0,
        "nmm" => 1e-3,
        "ncm" => 1e-2,
        "kgfcm" | "kgcm" => G0 * 1e-2,
        "kgfm" | "kgm" => G0,
        "gfcm" | "gcm" => G0 * 1e-5,
        "lbfin" => 0.112_984_829,
        "ozfin" | "ozin" => 7.061_552e-3,
        _ => return None,
    })
}

fn voltage_factor(unit: &str) -> Option<f64> {
    match unit {
        "v" => Some(1.0),
        "mv" => Some(1e-3),
        _ => None,
    }
}

fn command_unit(unit: &str) -> Option<CommandUnit> {
    Some(match unit.replace(' ', "").as_str() {
        "us" | "microseconds" => CommandUnit::Microseconds,
        "%" | "percent" => CommandUnit::Percent,
        "pwm16" | "0-65535" => CommandUnit::Pwm16,
        "1" | "normalized" | "normalised" | "-" => CommandUnit::Normalized,
        _ => return None,
    })
}

/// Splits one line into fields.
fn split(line: &str, sep: Option<char>) -> Vec<&str> {
    match sep {
        Some(c) => {
            let mut f: Vec<&str> = line.split(c).map(str::trim).collect();
            while f.last().is_some_and(|s| s.is_empty()) && f.len() > 1 {
                f.pop();
            }
            f
        }
        None => line.split_whitespace().collect(),
    }
}

fn number(s: &str, decimal_comma: bool) -> Option<f64> {
    let s = s.trim().trim_matches('"');
    let v = if decimal_comma { s.replace(',', ".").parse::<f64>().ok()? } else { s.parse::<f64>().ok()? };
    v.is_finite().then_some(v)
}

/// (line, command, thrust, torque, voltage) as read.
type RawRow = (usize, f64, f64, Option<f64>, Option<f64>);
/// One bin's visits: (u, V, f).
type Visit = (i64, Vec<(f64, f64, f64)>);

/// Parses a stand file's text (`name` is used in messages).
pub fn parse(text: &str, name: &str, opts: &StandOptions) -> Result<StandTable, StandError> {
    let err = |line: Option<usize>, column: Option<String>, message: String| StandError {
        file: name.to_string(),
        line,
        column,
        message,
    };
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    let mut lines = text
        .lines()
        .enumerate()
        .map(|(i, l)| (i + 1, l.trim_start_matches('\u{feff}')))
        .filter(|(_, l)| !l.trim().is_empty() && !l.trim_start().starts_with('#'));
    let Some((header_line, header)) = lines.next() else {
        return Err(err(None, None, "the file has no rows".into()));
    };
    let sep = [';', '\t', ','].into_iter().find(|c| header.contains(*c));
    let decimal_comma = sep == Some(';');
    let head_fields = split(header, sep);
    let headerless = head_fields.iter().all(|f| number(f, decimal_comma).is_some());
    let headers: Vec<(String, String)> = if headerless {
        (1..=head_fields.len()).map(|i| (i.to_string(), String::new())).collect()
    } else {
        head_fields.iter().map(|h| split_header(h)).collect()
    };
    let mut notes = Vec::new();
    notes.push(format!(
        "separator {}, {}",
        match sep {
            Some('\t') => "tab".to_string(),
            Some(c) => format!("`{c}`"),
            None => "blanks".to_string(),
        },
        if headerless { "no header row (columns by 1-based index)" } else { "header on line 1" }
    ));

    let choose = |q: Quantity, choice: &Option<ColumnChoice>, required: bool| -> Result<Option<Column>, StandError> {
        let index = match choice {
            Some(c) => {
                let i = match c.column.parse::<usize>() {
                    Ok(i) if i >= 1 && i <= headers.len() => i - 1,
                    Ok(i) => {
                        return Err(err(
                            Some(header_line),
                            Some(c.column.clone()),
                            format!("column index {i} out of range 1..={}", headers.len()),
                        ))
                    }
                    Err(_) => {
                        let want = split_header(&c.column);
                        let full = c.column.trim().replace(['µ', 'μ'], "u").to_lowercase();
                        headers
                            .iter()
                            .zip(&head_fields)
                            .position(|((b, _), raw)| {
                                raw.trim().replace(['µ', 'μ'], "u").to_lowercase() == full || *b == want.0
                            })
                            .ok_or_else(|| {
                                err(
                                    Some(header_line),
                                    Some(c.column.clone()),
                                    "no column of that name in the header".into(),
                                )
                            })?
                    }
                };
                Some(i)
            }
            None if headerless => None,
            None => detect(&headers, q),
        };
        let Some(index) = index else {
            if required {
                return Err(err(
                    Some(header_line),
                    None,
                    if headerless {
                        format!("no header row: give the {q:?} column by index (e.g. --columns u=1:us,thrust=3:N,torque=2:Nm)")
                    } else {
                        format!("no {q:?} column found in the header (give it with --columns)")
                    },
                ));
            }
            return Ok(None);
        };
        let unit = choice.as_ref().and_then(|c| c.unit.clone()).map(|u| u.replace(['µ', 'μ'], "u").to_lowercase());
        let label = if headerless { format!("#{}", index + 1) } else { head_fields[index].trim().to_string() };
        Ok(Some(Column { index, label, unit: unit.unwrap_or_else(|| headers[index].1.clone()) }))
    };
    let cmd = choose(Quantity::Command, &opts.command, true)?.expect("required");
    let thr = choose(Quantity::Thrust, &opts.thrust, true)?.expect("required");
    let tor = choose(Quantity::Torque, &opts.torque, false)?;
    let volt = choose(Quantity::Voltage, &opts.voltage, false)?;

    // Units.
    let thrust_k = match thrust_factor(&thr.unit) {
        Some(k) => k,
        None if thr.unit.is_empty() => {
            let (k, what) = if headers[thr.index].0.starts_with("weight") { (G0 * 1e-3, "gf") } else { (1.0, "N") };
            notes.push(format!("thrust column `{}` has no unit: {what} assumed", thr.label));
            k
        }
        None => {
            return Err(err(Some(header_line), Some(thr.label.clone()), format!("unknown thrust unit `{}`", thr.unit)));
        }
    };
    let torque_k = match &tor {
        Some(c) => Some(match torque_factor(&c.unit) {
            Some(k) => k,
            None if c.unit.is_empty() => {
                notes.push(format!("torque column `{}` has no unit: N m assumed", c.label));
                1.0
            }
            None => {
                return Err(err(Some(header_line), Some(c.label.clone()), format!("unknown torque unit `{}`", c.unit)))
            }
        }),
        None => None,
    };
    let volt_k = match &volt {
        Some(c) => Some(match voltage_factor(&c.unit) {
            Some(k) => k,
            None if c.unit.is_empty() => 1.0,
            None => {
                return Err(err(Some(header_line), Some(c.label.clone()), format!("unknown voltage unit `{}`", c.unit)))
            }
        }),
        None => None,
    };

    // Rows.
    let width_needed =
        [Some(cmd.index), Some(thr.index), tor.as_ref().map(|c| c.index), volt.as_ref().map(|c| c.index)]
            .into_iter()
            .flatten()
            .max()
            .unwrap_or(0)
            + 1;
    let mut raw: Vec<RawRow> = Vec::new();
    let mut skipped = 0usize;
    let all_lines: Vec<(usize, &str)> =
        if headerless { std::iter::once((header_line, header)).chain(lines).collect() } else { lines.collect() };
    for (ln, line) in all_lines {
        let f = split(line, sep);
        if f.len() < width_needed {
            return Err(err(
                Some(ln),
                None,
                format!("{} fields, but the columns used need {width_needed} (is the separator right?)", f.len()),
            ));
        }
        let cell = |c: &Column| -> Result<Option<f64>, StandError> {
            let s = f[c.index].trim();
            if s.is_empty() || s.eq_ignore_ascii_case("nan") {
                return Ok(None);
            }
            number(s, decimal_comma)
                .map(Some)
                .ok_or_else(|| err(Some(ln), Some(c.label.clone()), format!("`{s}` is not a number")))
        };
        let (Some(u), Some(t)) = (cell(&cmd)?, cell(&thr)?) else {
            skipped += 1;
            continue;
        };
        let q = match &tor {
            Some(c) => cell(c)?,
            None => None,
        };
        let v = match &volt {
            Some(c) => cell(c)?,
            None => None,
        };
        raw.push((ln, u, t, q, v));
    }
    if raw.len() < 3 {
        return Err(err(None, None, format!("only {} rows with a command and a thrust", raw.len())));
    }
    if skipped > 0 {
        notes.push(format!("{skipped} rows without a command or thrust value skipped"));
    }

    // Command normalisation.
    let cmin = raw.iter().map(|r| r.1).fold(f64::MAX, f64::min);
    let cmax = raw.iter().map(|r| r.1).fold(f64::MIN, f64::max);
    let cunit = match command_unit(&cmd.unit) {
        Some(u) => u,
        None if cmd.unit.is_empty() => {
            let guess = if cmin >= 500.0 && cmax <= 2500.0 {
                CommandUnit::Microseconds
            } else if cmax > 2500.0 && cmax <= 65535.0 {
                CommandUnit::Pwm16
            } else if cmax <= 1.0 {
                CommandUnit::Normalized
            } else {
                CommandUnit::Percent
            };
            notes.push(format!(
                "command column `{}` has no unit: {guess:?} assumed from its values {cmin}–{cmax}",
                cmd.label
            ));
            guess
        }
        None => {
            return Err(err(Some(header_line), Some(cmd.label.clone()), format!("unknown command unit `{}`", cmd.unit)))
        }
    };
    let (lo, hi) = opts.u_range.unwrap_or(match cunit {
        CommandUnit::Microseconds => (1000.0, 2000.0),
        CommandUnit::Percent => (0.0, 100.0),
        CommandUnit::Pwm16 => (0.0, 65535.0),
        CommandUnit::Normalized => (0.0, 1.0),
    });
    if hi.partial_cmp(&lo) != Some(std::cmp::Ordering::Greater) {
        return Err(err(None, Some(cmd.label.clone()), format!("command range {lo}..{hi} is empty")));
    }
    notes.push(format!("command `{}` ({cunit:?}): u = (c − {lo}) / ({hi} − {lo})", cmd.label));

    // Signs: thrust positive (pusher stands log negative thrust), torque positive on average.
    let median = |mut v: Vec<f64>| {
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    };
    let thrust_sign = if median(raw.iter().map(|r| r.2).collect()) < 0.0 {
        notes.push(format!("thrust `{}` is negative (pusher mounting): sign flipped", thr.label));
        -1.0
    } else {
        1.0
    };
    let torques: Vec<f64> = raw.iter().filter_map(|r| r.3).collect();
    let torque_sign = if !torques.is_empty() && median(torques) < 0.0 { -1.0 } else { 1.0 };
    if let (Some(c), Some(k)) = (&tor, torque_k) {
        notes.push(format!(
            "torque `{}` × {k}{} → N m",
            c.label,
            if torque_sign < 0.0 { ", sign flipped (negative on average)" } else { "" }
        ));
    }
    notes.push(format!("thrust `{}` × {thrust_k} → N", thr.label));
    if let Some(c) = &volt {
        notes.push(format!("voltage `{}`", c.label));
    }
    let per = if opts.rotors > 0.0 { opts.rotors } else { 1.0 };
    if per != 1.0 {
        notes.push(format!("thrust and torque ÷ {per} (rotors measured together)"));
    }
    let rows = raw
        .into_iter()
        .map(|(line, c, t, q, v)| StandRow {
            line,
            raw_command: c,
            u: (c - lo) / (hi - lo),
            thrust: thrust_sign * t * thrust_k / per,
            torque: q.zip(torque_k).map(|(q, k)| torque_sign * q * k / per),
            voltage: v.zip(volt_k).map(|(v, k)| v * k),
        })
        .collect();
    Ok(StandTable { source: name.to_string(), rows, notes })
}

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

    /// The `[motor]` table of these fits (u in [0, 1]); the time constants are not measurable by a
    /// static stand and must be given. Without a torque column `kappa` is used.
    pub fn motor_spec(&self, alpha_up: f64, alpha_down: f64, kappa: f64) -> MotorSpec {
        MotorSpec {
            thrust: self.thrust.poly.to_array(),
            drag: match self.torque {
                Some(t) => DragSpec::Torque(t.poly.to_array()),
                None => DragSpec::Kappa(kappa),
            },
            alpha_up,
            alpha_down,
            u_min: 0.0,
            u_max: 1.0,
            fitness: None,
            v_ref: self.battery_sag.filter(|_| self.voltage_normalised).map(|b| b.v_ref),
        }
    }

    /// The `[motor]` table (and `[effects.battery_sag]` when fitted) as TOML text for a model file
    /// (spec section 2), with the fit quality as comments.
    pub fn motor_toml(&self, source: &str) -> String {
        let arr = |k: [f64; 3]| format!("[{:.6e}, {:.6e}, {:.6e}]", k[0], k[1], k[2]);
        let mut s = format!("# fitted by `rotormix fit-rotor` from {source}\n");
        s += &format!(
            "# thrust RMS residual {:.4} N over {} rows, u in [{:.3}, {:.3}]\n",
            self.thrust.rms, self.thrust.samples, self.u_span.0, self.u_span.1
        );
        s += "[motor]\n";
        s += &format!("thrust = {}   # f(u) = k2 u² + k1 u + k0, N (eq. 3)\n", arr(self.thrust.poly.to_array()));
        match self.torque {
            Some(t) => {
                s += &format!("torque = {}   # tau(u), N m (eq. 4), RMS {:.3e} N m\n", arr(t.poly.to_array()), t.rms)
            }
            None => s += "# no torque measured: give `kappa = ...` (m) or `torque = [...]`\n",
        }
        s += "# alpha_up, alpha_down: not measurable on a static stand; give them (s)\n";
        s += "u_min = 0.0\nu_max = 1.0\n";
        if let Some(b) = self.battery_sag.filter(|_| self.voltage_normalised) {
            s += &format!("v_ref = {:.3}\n\n[effects.battery_sag]\nv_ref = {:.3}\nexponent = {:.3}   # ± {:.3} (1 s.e.), {} command bins\n", b.v_ref, b.v_ref, b.exponent, b.std_error, b.bins);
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
    Ok(StandFit {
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
    })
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

/// Draws `<stem>-thrust.svg` (measured thrust vs u with the full and the pure-quadratic fit, like
/// the paper's Fig. 3) and, with torque, `<stem>-kappa.svg` (measured τ/f vs f with κ(f) of eq. 5
/// and the constant κ, like Fig. 4) into `dir`. Returns the files written.
pub fn plot(fit: &StandFit, title: &str, dir: &Path, stem: &str) -> Result<Vec<PathBuf>, String> {
    use plotters::prelude::*;
    std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    let mut written = Vec::new();
    let e = |x: &dyn fmt::Display| x.to_string();

    let path = dir.join(format!("{stem}-thrust.svg"));
    {
        let root = SVGBackend::new(&path, (720, 480)).into_drawing_area();
        root.fill(&WHITE).map_err(|x| e(&x))?;
        let (u0, u1) = (fit.u_span.0.min(0.0), fit.u_span.1.max(fit.u_span.0 + 1e-6));
        let fmax = fit.used.iter().map(|r| r.thrust).fold(0.0, f64::max) * 1.1;
        let mut chart = ChartBuilder::on(&root)
            .caption(format!("{title}: thrust f(u)"), ("sans-serif", 20))
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(60)
            .build_cartesian_2d(u0..u1, 0.0..fmax)
            .map_err(|x| e(&x))?;
        chart
            .configure_mesh()
            .x_desc("u (normalised command)")
            .y_desc("thrust per rotor [N]")
            .draw()
            .map_err(|x| e(&x))?;
        chart
            .draw_series(fit.used.iter().map(|r| Circle::new((r.u, r.thrust), 2, BLUE.mix(0.4).filled())))
            .map_err(|x| e(&x))?
            .label("measured")
            .legend(|(x, y)| Circle::new((x, y), 3, BLUE.filled()));
        let curve =
            |p: Quadratic<f64>| (0..=200).map(move |k| u0 + (u1 - u0) * k as f64 / 200.0).map(move |u| (u, p.eval(u)));
        let t = fit.thrust;
        chart
            .draw_series(LineSeries::new(curve(t.poly), RED.stroke_width(2)))
            .map_err(|x| e(&x))?
            .label(format!("k2 u² + k1 u + k0 (RMS {:.3} N)", t.rms))
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], RED.stroke_width(2)));
        let p = fit.thrust_pure;
        chart
            .draw_series(LineSeries::new(curve(p.poly), BLACK.stroke_width(1)))
            .map_err(|x| e(&x))?
            .label(format!("k u² (RMS {:.3} N)", p.rms))
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], BLACK));
        chart
            .configure_series_labels()
            .border_style(BLACK)
            .background_style(WHITE.mix(0.8))
            .position(SeriesLabelPosition::UpperLeft)
            .draw()
            .map_err(|x| e(&x))?;
        root.present().map_err(|x| e(&x))?;
    }
    written.push(path);

    if let (Some(_), Some((kc, _))) = (fit.torque, fit.kappa_constant) {
        let path = dir.join(format!("{stem}-kappa.svg"));
        let root = SVGBackend::new(&path, (720, 480)).into_drawing_area();
        root.fill(&WHITE).map_err(|x| e(&x))?;
        let fmax = fit.used.iter().map(|r| r.thrust).fold(0.0, f64::max);
        let pts: Vec<(f64, f64)> = fit
            .used
            .iter()
            .filter(|r| r.thrust > 0.05 * fmax)
            .map(|r| (r.thrust, r.torque.unwrap_or(0.0) / r.thrust))
            .collect();
        let mut ks: Vec<f64> = pts.iter().map(|p| p.1).collect();
        ks.sort_by(f64::total_cmp);
        let (klo, khi) = (ks[ks.len() / 50], ks[ks.len() - 1 - ks.len() / 50]);
        let pad = 0.15 * (khi - klo).max(0.1 * kc.abs());
        let (kmin, kmax) = ((klo - pad).min(kc - pad), (khi + pad).max(kc + pad));
        let fmin = fit.thrust.poly.eval(fit.u_span.0).max(0.05 * fmax);
        let mut chart = ChartBuilder::on(&root)
            .caption(format!("{title}: κ(f) = τ(u(f))/f"), ("sans-serif", 20))
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(70)
            .build_cartesian_2d(0.0..fmax * 1.05, kmin..kmax)
            .map_err(|x| e(&x))?;
        chart.configure_mesh().x_desc("thrust per rotor f [N]").y_desc("κ [m]").draw().map_err(|x| e(&x))?;
        chart
            .draw_series(
                pts.iter().filter(|p| p.1 > kmin && p.1 < kmax).map(|&p| Circle::new(p, 2, BLUE.mix(0.4).filled())),
            )
            .map_err(|x| e(&x))?
            .label("measured τ/f")
            .legend(|(x, y)| Circle::new((x, y), 3, BLUE.filled()));
        let curve: Vec<(f64, f64)> = (0..=200)
            .map(|k| fmin + (fmax - fmin) * k as f64 / 200.0)
            .filter_map(|f| fit.kappa(f).map(|k| (f, k)))
            .filter(|p| p.1 > kmin && p.1 < kmax)
            .collect();
        chart
            .draw_series(LineSeries::new(curve, RED.stroke_width(2)))
            .map_err(|x| e(&x))?
            .label("κ(f) from the fitted f(u), τ(u) (eq. 5)")
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], RED.stroke_width(2)));
        chart
            .draw_series(LineSeries::new(vec![(0.0, kc), (fmax * 1.05, kc)], BLACK))
            .map_err(|x| e(&x))?
            .label(format!("constant κ = {kc:.4} m"))
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], BLACK));
        chart
            .configure_series_labels()
            .border_style(BLACK)
            .background_style(WHITE.mix(0.8))
            .draw()
            .map_err(|x| e(&x))?;
        root.present().map_err(|x| e(&x))?;
        drop(chart);
        drop(root);
        written.push(path);
    }
    Ok(written)
}
