//! Reading a stand export into SI rows ([`StandTable`]): separators, header names and units,
//! command normalisation, signs.

use super::{ColumnChoice, CommandUnit, Quantity, StandError, StandOptions, StandRow, StandTable, G0};
use std::path::Path;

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

/// The header row of a stand file: separator, decimal mark and the columns' names and units.
struct Header<'t> {
    /// File name, for messages.
    name: &'t str,
    /// 1-based line of the header row (of the first row when there is none).
    line: usize,
    sep: Option<char>,
    decimal_comma: bool,
    /// No header row: the first line is data and columns are given by 1-based index.
    headerless: bool,
    /// The raw header fields.
    fields: Vec<&'t str>,
    /// Per column: lower-case base name and unit.
    columns: Vec<(String, String)>,
}

impl<'t> Header<'t> {
    fn new(name: &'t str, line: usize, header: &'t str) -> Self {
        let sep = [';', '\t', ','].into_iter().find(|c| header.contains(*c));
        let decimal_comma = sep == Some(';');
        let fields = split(header, sep);
        let headerless = fields.iter().all(|f| number(f, decimal_comma).is_some());
        let columns = if headerless {
            (1..=fields.len()).map(|i| (i.to_string(), String::new())).collect()
        } else {
            fields.iter().map(|h| split_header(h)).collect()
        };
        Self { name, line, sep, decimal_comma, headerless, fields, columns }
    }

    fn error(&self, line: Option<usize>, column: Option<String>, message: String) -> StandError {
        StandError { file: self.name.to_string(), line, column, message }
    }

    /// The note on the separator and the header row.
    fn note(&self) -> String {
        let sep = match self.sep {
            Some('\t') => "tab".to_string(),
            Some(c) => format!("`{c}`"),
            None => "blanks".to_string(),
        };
        let header = if self.headerless { "no header row (columns by 1-based index)" } else { "header on line 1" };
        format!("separator {sep}, {header}")
    }

    /// The index of the column a choice names (1-based index or header text).
    fn index_of(&self, c: &ColumnChoice) -> Result<usize, StandError> {
        let at = |message: String| self.error(Some(self.line), Some(c.column.clone()), message);
        match c.column.parse::<usize>() {
            Ok(i) if i >= 1 && i <= self.columns.len() => Ok(i - 1),
            Ok(i) => Err(at(format!("column index {i} out of range 1..={}", self.columns.len()))),
            Err(_) => {
                let want = split_header(&c.column);
                let full = c.column.trim().replace(['µ', 'μ'], "u").to_lowercase();
                self.columns
                    .iter()
                    .zip(&self.fields)
                    .position(|((b, _), raw)| {
                        raw.trim().replace(['µ', 'μ'], "u").to_lowercase() == full || *b == want.0
                    })
                    .ok_or_else(|| at("no column of that name in the header".into()))
            }
        }
    }

    /// The column of quantity `q`: as chosen, else found by name; `None` if absent and not required.
    fn column(&self, q: Quantity, choice: &Option<ColumnChoice>, required: bool) -> Result<Option<Column>, StandError> {
        let index = match choice {
            Some(c) => Some(self.index_of(c)?),
            None if self.headerless => None,
            None => detect(&self.columns, q),
        };
        let Some(index) = index else {
            if !required {
                return Ok(None);
            }
            let message = if self.headerless {
                format!("no header row: give the {q:?} column by index (e.g. --columns u=1:us,thrust=3:N,torque=2:Nm)")
            } else {
                format!("no {q:?} column found in the header (give it with --columns)")
            };
            return Err(self.error(Some(self.line), None, message));
        };
        let unit = choice.as_ref().and_then(|c| c.unit.clone()).map(|u| u.replace(['µ', 'μ'], "u").to_lowercase());
        let label = if self.headerless { format!("#{}", index + 1) } else { self.fields[index].trim().to_string() };
        Ok(Some(Column { index, label, unit: unit.unwrap_or_else(|| self.columns[index].1.clone()) }))
    }

    /// The SI factor of a column's unit; an empty unit is `default` (with a note when `what` says
    /// what was assumed), an unknown one an error.
    fn factor(
        &self,
        c: &Column,
        quantity: &str,
        known: fn(&str) -> Option<f64>,
        default: (f64, Option<&str>),
        notes: &mut Vec<String>,
    ) -> Result<f64, StandError> {
        match known(&c.unit) {
            Some(k) => Ok(k),
            None if c.unit.is_empty() => {
                if let Some(what) = default.1 {
                    notes.push(format!("{quantity} column `{}` has no unit: {what} assumed", c.label));
                }
                Ok(default.0)
            }
            None => {
                Err(self.error(Some(self.line), Some(c.label.clone()), format!("unknown {quantity} unit `{}`", c.unit)))
            }
        }
    }
}

/// The columns used and their SI factors.
struct Columns {
    command: Column,
    thrust: (Column, f64),
    torque: Option<(Column, f64)>,
    voltage: Option<(Column, f64)>,
}

impl Columns {
    fn find(h: &Header<'_>, opts: &StandOptions, notes: &mut Vec<String>) -> Result<Self, StandError> {
        let command = h.column(Quantity::Command, &opts.command, true)?.expect("required");
        let thrust = h.column(Quantity::Thrust, &opts.thrust, true)?.expect("required");
        let weight = h.columns[thrust.index].0.starts_with("weight");
        let thrust_default = if weight { (G0 * 1e-3, Some("gf")) } else { (1.0, Some("N")) };
        let thrust_k = h.factor(&thrust, "thrust", thrust_factor, thrust_default, notes)?;
        let torque = match h.column(Quantity::Torque, &opts.torque, false)? {
            Some(c) => Some((h.factor(&c, "torque", torque_factor, (1.0, Some("N m")), notes)?, c)),
            None => None,
        };
        let voltage = match h.column(Quantity::Voltage, &opts.voltage, false)? {
            Some(c) => Some((h.factor(&c, "voltage", voltage_factor, (1.0, None), notes)?, c)),
            None => None,
        };
        Ok(Self {
            command,
            thrust: (thrust, thrust_k),
            torque: torque.map(|(k, c)| (c, k)),
            voltage: voltage.map(|(k, c)| (c, k)),
        })
    }

    /// One past the largest column index used.
    fn width(&self) -> usize {
        [
            Some(&self.command),
            Some(&self.thrust.0),
            self.torque.as_ref().map(|c| &c.0),
            self.voltage.as_ref().map(|c| &c.0),
        ]
        .into_iter()
        .flatten()
        .map(|c| c.index)
        .max()
        .unwrap_or(0)
            + 1
    }
}

/// The rows with a command and a thrust, as read; the count of rows skipped for lacking either.
fn read_rows<'t>(
    h: &Header<'t>,
    c: &Columns,
    lines: impl Iterator<Item = (usize, &'t str)>,
) -> Result<(Vec<RawRow>, usize), StandError> {
    let width = c.width();
    let (mut raw, mut skipped) = (Vec::new(), 0usize);
    for (ln, line) in lines {
        let f = split(line, h.sep);
        if f.len() < width {
            let message = format!("{} fields, but the columns used need {width} (is the separator right?)", f.len());
            return Err(h.error(Some(ln), None, message));
        }
        let cell = |c: &Column| -> Result<Option<f64>, StandError> {
            let s = f[c.index].trim();
            if s.is_empty() || s.eq_ignore_ascii_case("nan") {
                return Ok(None);
            }
            number(s, h.decimal_comma)
                .map(Some)
                .ok_or_else(|| h.error(Some(ln), Some(c.label.clone()), format!("`{s}` is not a number")))
        };
        let (Some(u), Some(t)) = (cell(&c.command)?, cell(&c.thrust.0)?) else {
            skipped += 1;
            continue;
        };
        let q = c.torque.as_ref().map(|(col, _)| cell(col)).transpose()?.flatten();
        let v = c.voltage.as_ref().map(|(col, _)| cell(col)).transpose()?.flatten();
        raw.push((ln, u, t, q, v));
    }
    Ok((raw, skipped))
}

/// The raw command values that map to u = 0 and u = 1: from the options, else from the command
/// unit (given, or guessed from the values with a note).
fn command_range(
    h: &Header<'_>,
    cmd: &Column,
    raw: &[RawRow],
    opts: &StandOptions,
    notes: &mut Vec<String>,
) -> Result<(f64, f64), StandError> {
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
            return Err(h.error(Some(h.line), Some(cmd.label.clone()), format!("unknown command unit `{}`", cmd.unit)))
        }
    };
    let (lo, hi) = opts.u_range.unwrap_or(match cunit {
        CommandUnit::Microseconds => (1000.0, 2000.0),
        CommandUnit::Percent => (0.0, 100.0),
        CommandUnit::Pwm16 => (0.0, 65535.0),
        CommandUnit::Normalized => (0.0, 1.0),
    });
    if hi.partial_cmp(&lo) != Some(std::cmp::Ordering::Greater) {
        return Err(h.error(None, Some(cmd.label.clone()), format!("command range {lo}..{hi} is empty")));
    }
    notes.push(format!("command `{}` ({cunit:?}): u = (c − {lo}) / ({hi} − {lo})", cmd.label));
    Ok((lo, hi))
}

/// A raw command may lie outside the command range by this fraction of it (ESC calibration
/// overshoot); further out it is refused.
pub const COMMAND_RANGE_TOLERANCE: f64 = 0.02;

/// Parses a stand file's text (`name` is used in messages).
pub fn parse(text: &str, name: &str, opts: &StandOptions) -> Result<StandTable, StandError> {
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    let mut lines = text
        .lines()
        .enumerate()
        .map(|(i, l)| (i + 1, l.trim_start_matches('\u{feff}')))
        .filter(|(_, l)| !l.trim().is_empty() && !l.trim_start().starts_with('#'));
    let Some((header_line, header)) = lines.next() else {
        return Err(StandError {
            file: name.to_string(),
            line: None,
            column: None,
            message: "the file has no rows".into(),
        });
    };
    let h = Header::new(name, header_line, header);
    let mut notes = vec![h.note()];
    let c = Columns::find(&h, opts, &mut notes)?;
    let (raw, skipped) = if h.headerless {
        read_rows(&h, &c, std::iter::once((header_line, header)).chain(lines))?
    } else {
        read_rows(&h, &c, lines)?
    };
    if raw.len() < 3 {
        return Err(h.error(None, None, format!("only {} rows with a command and a thrust", raw.len())));
    }
    if skipped > 0 {
        notes.push(format!("{skipped} rows without a command or thrust value skipped"));
    }
    let (lo, hi) = command_range(&h, &c.command, &raw, opts, &mut notes)?;
    let tol = COMMAND_RANGE_TOLERANCE * (hi - lo);
    if let Some(r) = raw.iter().find(|r| r.1 < lo - tol || r.1 > hi + tol) {
        let msg = format!(
            "command {} outside the command range {lo}..{hi} (give the ESC's range with --u-range a,b, or the \
             column's unit with --columns u=NAME:UNIT)",
            r.1
        );
        return Err(h.error(Some(r.0), Some(c.command.label.clone()), msg));
    }
    let rows = si_rows(&c, raw, (lo, hi), opts.rotors, &mut notes);
    Ok(StandTable { source: name.to_string(), rows, notes })
}

/// The rows in SI units, one rotor's share, thrust positive (pusher stands log negative thrust)
/// and torque positive on average.
fn si_rows(c: &Columns, raw: Vec<RawRow>, (lo, hi): (f64, f64), rotors: f64, notes: &mut Vec<String>) -> Vec<StandRow> {
    let median = |mut v: Vec<f64>| {
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    };
    let (thr, thrust_k) = (&c.thrust.0, c.thrust.1);
    let thrust_sign = if median(raw.iter().map(|r| r.2).collect()) < 0.0 {
        notes.push(format!("thrust `{}` is negative (pusher mounting): sign flipped", thr.label));
        -1.0
    } else {
        1.0
    };
    let torques: Vec<f64> = raw.iter().filter_map(|r| r.3).collect();
    let torque_sign = if !torques.is_empty() && median(torques) < 0.0 { -1.0 } else { 1.0 };
    if let Some((col, k)) = &c.torque {
        notes.push(format!(
            "torque `{}` × {k}{} → N m",
            col.label,
            if torque_sign < 0.0 { ", sign flipped (negative on average)" } else { "" }
        ));
    }
    notes.push(format!("thrust `{}` × {thrust_k} → N", thr.label));
    if let Some((col, _)) = &c.voltage {
        notes.push(format!("voltage `{}`", col.label));
    }
    let per = if rotors > 0.0 { rotors } else { 1.0 };
    if per != 1.0 {
        notes.push(format!("thrust and torque ÷ {per} (rotors measured together)"));
    }
    let (torque_k, volt_k) = (c.torque.as_ref().map(|t| t.1), c.voltage.as_ref().map(|v| v.1));
    raw.into_iter()
        .map(|(line, cmd, t, q, v)| StandRow {
            line,
            raw_command: cmd,
            u: (cmd - lo) / (hi - lo),
            thrust: thrust_sign * t * thrust_k / per,
            torque: q.zip(torque_k).map(|(q, k)| torque_sign * q * k / per),
            voltage: v.zip(volt_k).map(|(v, k)| v * k),
        })
        .collect()
}
