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
