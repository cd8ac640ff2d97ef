//! Reading and writing recordings as CSV (`../shared/spec/formats.md` section 1).
//!
//! The reader checks everything the spec says and a little more (see `docs/formats.md`): every
//! violation is a [`FormatError`] naming the file, the 1-based line and the column (header name and
//! 1-based index), e.g. `flight.csv:1234:5 (column acc_z): not a number: "abc"`.
//!
//! Parsing is hand-written (`split(',')` and `str::parse::<f64>`): 150 000 rows of 26 columns (37 MB)
//! read in 0.3–0.4 s in a release build on a loaded 2-core machine (see `docs/formats.md`).

use super::Recording;
use crate::io::{self, Field, FormatError};
use std::fmt::Write as _;
use std::path::Path;

/// A recording must span at least this long, s.
pub const MIN_DURATION: f64 = 2.0;
/// A recording must have at least this many rows.
pub const MIN_ROWS: usize = 200;
/// The median sampling rate must be at least this, Hz.
pub const MIN_MEDIAN_RATE: f64 = 50.0;
/// A command may exceed `[u_min, u_max]` by this fraction of `u_max − u_min` (rounding in a
/// converter); such values are clamped into the range. Anything further out is an error.
pub const COMMAND_TOLERANCE: f64 = 1e-9;
/// A quaternion whose norm differs from 1 by more than this is refused.
pub const QUATERNION_NORM_TOLERANCE: f64 = 0.01;
/// A quaternion whose norm differs from 1 by more than this (and at most
/// [`QUATERNION_NORM_TOLERANCE`]) is renormalised; closer ones are kept as they are.
pub const QUATERNION_RENORMALISE_ABOVE: f64 = 1e-9;

/// Where a CSV column goes in a [`Recording`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Slot {
    T,
    U(usize),
    Gyro(usize),
    Acc(usize),
    Q(usize),
    Pos(usize),
    Vel(usize),
    Vbat,
    W(usize),
}

impl Slot {
    fn required(self) -> bool {
        matches!(self, Slot::T | Slot::U(_) | Slot::Gyro(_) | Slot::Acc(_) | Slot::Q(_))
    }

    fn name(self) -> String {
        const XYZ: [&str; 3] = ["x", "y", "z"];
        const WXYZ: [&str; 4] = ["w", "x", "y", "z"];
        match self {
            Slot::T => "t".into(),
            Slot::U(i) => format!("u{}", i + 1),
            Slot::Gyro(k) => format!("gyro_{}", XYZ[k]),
            Slot::Acc(k) => format!("acc_{}", XYZ[k]),
            Slot::Q(k) => format!("q_{}", WXYZ[k]),
            Slot::Pos(k) => format!("pos_{}", XYZ[k]),
            Slot::Vel(k) => format!("vel_{}", XYZ[k]),
            Slot::Vbat => "vbat".into(),
            Slot::W(i) => format!("w{}", i + 1),
        }
    }

    /// Every slot of a vehicle with `rotors` rotors, in the order the writer uses.
    fn all(rotors: usize) -> Vec<Slot> {
        let mut s = vec![Slot::T];
        s.extend((0..rotors).map(Slot::U));
        s.extend((0..3).map(Slot::Gyro));
        s.extend((0..3).map(Slot::Acc));
        s.extend((0..4).map(Slot::Q));
        s.extend((0..3).map(Slot::Pos));
        s.extend((0..3).map(Slot::Vel));
        s.push(Slot::Vbat);
        s.extend((0..rotors).map(Slot::W));
        s
    }
}

/// The header row: for each column, its name and slot (`None` = ignored).
struct Header {
    names: Vec<String>,
    slots: Vec<Option<Slot>>,
}

impl Header {
    fn column_error(&self, file: &str, line: usize, col: usize, message: impl Into<String>) -> FormatError {
        let e = FormatError::file(file, message).at_line(line).at_column(col + 1);
        match self.names.get(col) {
            Some(name) => e.with_field(Field::Column(name.clone())),
            None => e,
        }
    }

    fn position(&self, slot: Slot) -> Option<usize> {
        self.slots.iter().position(|s| *s == Some(slot))
    }
}

/// `u<i>` / `w<i>` with a canonical 1-based number: `Some(i)`.
fn rotor_number(name: &str, prefix: char) -> Option<usize> {
    let digits = name.strip_prefix(prefix)?;
    let i: usize = digits.parse().ok()?;
    (i >= 1 && digits == i.to_string()).then_some(i)
}

fn parse_header(file: &str, line: usize, text: &str, rotors: usize) -> Result<Header, FormatError> {
    if !text.contains(',') {
        if let Some(sep) = [';', '\t', '|'].into_iter().find(|&c| text.contains(c)) {
            let shown = if sep == '\t' { "tab".to_string() } else { format!("`{sep}`") };
            let e = FormatError::file(
                file,
                format!(
                    "the header is separated by {shown}, but a recording CSV is comma-separated (spec section 1): \
                     re-export it with `,` as the separator (and `.` as the decimal mark)"
                ),
            );
            return Err(e.at_line(line));
        }
    }
    let known = Slot::all(rotors);
    let mut header = Header { names: Vec::new(), slots: Vec::new() };
    for (col, raw) in text.split(',').enumerate() {
        let name = raw.trim().to_string();
        header.names.push(name.clone());
        let err = |m: String| header.column_error(file, line, col, m);
        if name.is_empty() {
            return Err(err("empty column name".into()));
        }
        if header.names[..col].contains(&name) {
            return Err(err(format!("duplicate column `{name}`")));
        }
        if let Some(i) = rotor_number(&name, 'u').or_else(|| rotor_number(&name, 'w')).filter(|&i| i > rotors) {
            return Err(err(format!("column `{name}` names rotor {i}, but the model has {rotors} rotors")));
        }
        header.slots.push(known.iter().copied().find(|s| s.name() == name));
    }
    if let Some(missing) = known.iter().find(|s| s.required() && header.position(**s).is_none()) {
        let e = FormatError::file(file, format!("missing required column `{}`", missing.name()));
        return Err(e.at_line(line).with_field(Field::Column(missing.name())));
    }
    Ok(header)
}

/// The text lines that are neither comments nor blank, with their 1-based line numbers.
fn data_lines(text: &str) -> impl Iterator<Item = (usize, &str)> {
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    text.lines().enumerate().map(|(i, l)| (i + 1, l)).filter(|(_, l)| !l.starts_with('#') && !l.trim().is_empty())
}

/// Parses one cell: `Ok(None)` when empty, `nan` or infinite; `Err` when not a number.
fn parse_cell(cell: &str) -> Result<Option<f64>, ()> {
    let x = match cell.parse::<f64>() {
        Ok(x) => x,
        Err(_) if cell.trim().is_empty() => return Ok(None),
        Err(_) => cell.trim().parse::<f64>().map_err(|_| ())?,
    };
    Ok(x.is_finite().then_some(x))
}

/// The columns read so far, one vector per header column (empty for ignored ones).
struct Columns<'h> {
    header: &'h Header,
    file: &'h str,
    command_range: (f64, f64),
    data: Vec<Vec<f64>>,
    lines: Vec<usize>,
    t_col: usize,
}

impl Columns<'_> {
    fn push_row(&mut self, line: usize, row: &str) -> Result<(), FormatError> {
        let n = self.header.names.len();
        let mut count = 0;
        for (col, cell) in row.split(',').enumerate() {
            count = col + 1;
            if col >= n {
                break;
            }
            if let Some(slot) = self.header.slots[col] {
                let x = self.value(line, col, slot, cell)?;
                self.data[col].push(x);
            }
        }
        if count != n {
            let found = if count > n { row.split(',').count() } else { count };
            let e =
                self.header.column_error(self.file, line, count.min(n), format!("expected {n} cells, found {found}"));
            return Err(e);
        }
        self.lines.push(line);
        Ok(())
    }

    fn value(&self, line: usize, col: usize, slot: Slot, cell: &str) -> Result<f64, FormatError> {
        let err = |m: String| self.header.column_error(self.file, line, col, m);
        let x = match parse_cell(cell) {
            Ok(Some(x)) => x,
            Ok(None) if slot.required() => {
                let what = if cell.trim().is_empty() { "empty cell" } else { "not a finite number" };
                return Err(err(format!("{what} in a required column: {cell:?}")));
            }
            Ok(None) => f64::NAN,
            Err(()) => return Err(err(format!("not a number: {cell:?}"))),
        };
        match slot {
            Slot::T => self.check_time(x, err),
            Slot::U(_) => self.check_command(x, err),
            _ => Ok(x),
        }
    }

    fn check_time(&self, t: f64, err: impl Fn(String) -> FormatError) -> Result<f64, FormatError> {
        match self.data[self.t_col].last() {
            Some(&prev) if t <= prev => Err(err(format!("time {t} s does not increase (previous row: {prev} s)"))),
            _ => Ok(t),
        }
    }

    fn check_command(&self, u: f64, err: impl Fn(String) -> FormatError) -> Result<f64, FormatError> {
        let (lo, hi) = self.command_range;
        let tol = COMMAND_TOLERANCE * (hi - lo);
        if u < lo - tol || u > hi + tol {
            return Err(err(format!("command {u} outside the model's range [{lo}, {hi}]")));
        }
        Ok(u.clamp(lo, hi))
    }
}

/// Reads a recording from a CSV file for a vehicle with `rotors` rotors and the command range
/// `(u_min, u_max)` of its model. See [`parse`].
pub fn read(path: &Path, rotors: usize, command_range: (f64, f64)) -> Result<Recording, FormatError> {
    let text = io::read_text(path)?;
    parse(&text, &path.display().to_string(), rotors, command_range)
}

/// Reads a recording for the vehicle `model` (its rotor count and command range).
pub fn read_for_model(path: &Path, model: &crate::model::VehicleModel) -> Result<Recording, FormatError> {
    read(path, model.rotor_count(), (model.motor.u_min, model.motor.u_max))
}

/// Parses the CSV text of a recording; `name` is the file name used in error messages.
///
/// Checks the header (required columns present, no duplicates, no `u<i>`/`w<i>` beyond `rotors`),
/// every cell (a number; finite in required columns; empty, `nan` or `inf` in an optional column is
/// stored as NaN), strictly increasing `t`, commands within `command_range` (±
/// [`COMMAND_TOLERANCE`]), unit quaternions (renormalised within [`QUATERNION_NORM_TOLERANCE`]),
/// and that there is enough data ([`MIN_ROWS`], [`MIN_DURATION`], [`MIN_MEDIAN_RATE`]).
pub fn parse(text: &str, name: &str, rotors: usize, command_range: (f64, f64)) -> Result<Recording, FormatError> {
    let mut lines = data_lines(text);
    let Some((header_line, header_text)) = lines.next() else {
        return Err(FormatError::file(name, "no header row (the file is empty or only comments)"));
    };
    let header = parse_header(name, header_line, header_text, rotors)?;
    let t_col = header.position(Slot::T).unwrap_or_default();
    let rows = text.len() / (8 * header.names.len()).max(1);
    let data = header.slots.iter().map(|s| Vec::with_capacity(if s.is_some() { rows } else { 0 })).collect();
    let mut cols = Columns { header: &header, file: name, command_range, data, lines: Vec::new(), t_col };
    for (line, row) in lines {
        cols.push_row(line, row)?;
    }
    let mut rec = assemble(&header, cols.data, rotors);
    check_quaternions(&header, name, &cols.lines, &mut rec)?;
    check_sufficient(name, &rec)?;
    super::glitch::screen(&mut rec).map_err(|r| {
        let (row, column) = r.place();
        let col = header.names.iter().position(|n| n == column).unwrap_or_default();
        header.column_error(name, cols.lines[row], col, r.to_string())
    })?;
    rec.shrink_to_fit();
    Ok(rec)
}

/// Moves the parsed columns into a [`Recording`]; absent optional columns of a present group are NaN.
fn assemble(header: &Header, mut data: Vec<Vec<f64>>, rotors: usize) -> Recording {
    let rows = header.position(Slot::T).map_or(0, |c| data[c].len());
    let mut take = |slot: Slot| header.position(slot).map(|c| std::mem::take(&mut data[c]));
    let mut group = |slots: Vec<Slot>| {
        let cols: Vec<Option<Vec<f64>>> = slots.into_iter().map(&mut take).collect();
        let any = cols.iter().any(Option::is_some);
        any.then(|| cols.into_iter().map(|c| c.unwrap_or_else(|| vec![f64::NAN; rows])).collect::<Vec<_>>())
    };
    let arr3 = |v: Vec<Vec<f64>>| -> [Vec<f64>; 3] { v.try_into().unwrap_or_default() };
    let req = |g: Option<Vec<Vec<f64>>>| g.unwrap_or_default();
    let t = req(group(vec![Slot::T])).pop().unwrap_or_default();
    let u = req(group((0..rotors).map(Slot::U).collect()));
    let gyro = arr3(req(group((0..3).map(Slot::Gyro).collect())));
    let acc = arr3(req(group((0..3).map(Slot::Acc).collect())));
    let q: [Vec<f64>; 4] = req(group((0..4).map(Slot::Q).collect())).try_into().unwrap_or_default();
    let pos = group((0..3).map(Slot::Pos).collect()).map(arr3);
    let vel = group((0..3).map(Slot::Vel).collect()).map(arr3);
    let vbat = group(vec![Slot::Vbat]).and_then(|mut g| g.pop());
    let w = group((0..rotors).map(Slot::W).collect());
    let ignored_columns =
        header.names.iter().zip(&header.slots).filter(|(_, s)| s.is_none()).map(|(n, _)| n.clone()).collect();
    Recording { t, u, gyro, acc, q, pos, vel, vbat, w, ignored_columns, glitches: Vec::new() }
}

fn check_quaternions(header: &Header, name: &str, lines: &[usize], rec: &mut Recording) -> Result<(), FormatError> {
    for row in 0..rec.len() {
        let norm = rec.q.iter().map(|c| c[row] * c[row]).sum::<f64>().sqrt();
        let dev = (norm - 1.0).abs();
        if dev > QUATERNION_NORM_TOLERANCE {
            let col = header.position(Slot::Q(0)).unwrap_or_default();
            let msg = format!(
                "quaternion (q_w, q_x, q_y, q_z) has norm {norm:.6}; a unit quaternion is needed (tolerance {} %)",
                QUATERNION_NORM_TOLERANCE * 100.0
            );
            return Err(header.column_error(name, lines[row], col, msg));
        }
        if dev > QUATERNION_RENORMALISE_ABOVE {
            rec.q.iter_mut().for_each(|c| c[row] /= norm);
        }
    }
    Ok(())
}

/// The median of the sample intervals, s.
fn median_interval(t: &[f64]) -> f64 {
    let mut dt: Vec<f64> = t.windows(2).map(|w| w[1] - w[0]).collect();
    if dt.is_empty() {
        return f64::INFINITY;
    }
    let mid = dt.len() / 2;
    *dt.select_nth_unstable_by(mid, f64::total_cmp).1
}

fn check_sufficient(name: &str, rec: &Recording) -> Result<(), FormatError> {
    let too = |m: String| Err(FormatError::file(name, m));
    if rec.len() < MIN_ROWS {
        return too(format!("too few rows to say anything: {} (at least {MIN_ROWS} needed)", rec.len()));
    }
    if rec.duration() < MIN_DURATION {
        return too(format!("too short to say anything: {:.3} s (at least {MIN_DURATION} s needed)", rec.duration()));
    }
    let rate = 1.0 / median_interval(&rec.t);
    if rate < MIN_MEDIAN_RATE {
        return too(format!(
            "too sparse to say anything: median rate {rate:.1} Hz (at least {MIN_MEDIAN_RATE} Hz needed)"
        ));
    }
    Ok(())
}

/// The columns a recording has, in the writer's order, with their values.
fn present_columns(rec: &Recording) -> Vec<(Slot, &[f64])> {
    let mut cols: Vec<(Slot, &[f64])> = vec![(Slot::T, &rec.t)];
    cols.extend(rec.u.iter().enumerate().map(|(i, c)| (Slot::U(i), c.as_slice())));
    cols.extend(rec.gyro.iter().enumerate().map(|(k, c)| (Slot::Gyro(k), c.as_slice())));
    cols.extend(rec.acc.iter().enumerate().map(|(k, c)| (Slot::Acc(k), c.as_slice())));
    cols.extend(rec.q.iter().enumerate().map(|(k, c)| (Slot::Q(k), c.as_slice())));
    cols.extend(rec.pos.iter().flatten().enumerate().map(|(k, c)| (Slot::Pos(k), c.as_slice())));
    cols.extend(rec.vel.iter().flatten().enumerate().map(|(k, c)| (Slot::Vel(k), c.as_slice())));
    cols.extend(rec.vbat.iter().map(|c| (Slot::Vbat, c.as_slice())));
    cols.extend(rec.w.iter().flatten().enumerate().map(|(i, c)| (Slot::W(i), c.as_slice())));
    cols
}

/// The CSV text of a recording: `comments` as leading `# ` lines, the header, one row per sample.
/// Values are written in Rust's shortest round-trip form; NaN (missing) as an empty cell.
/// Ignored columns are not written (their values were never kept).
pub fn to_csv_string(rec: &Recording, comments: &[&str]) -> String {
    let cols = present_columns(rec);
    let mut out = String::with_capacity(rec.len() * cols.len() * 12 + 256);
    for c in comments {
        let _ = writeln!(out, "# {c}");
    }
    out.push_str(&cols.iter().map(|(s, _)| s.name()).collect::<Vec<_>>().join(","));
    out.push('\n');
    for row in 0..rec.len() {
        for (j, (_, c)) in cols.iter().enumerate() {
            if j > 0 {
                out.push(',');
            }
            if c[row].is_finite() {
                let _ = write!(out, "{:?}", c[row]);
            }
        }
        out.push('\n');
    }
    out
}

/// Writes a recording to a CSV file atomically (see [`to_csv_string`]).
pub fn write(path: &Path, rec: &Recording) -> Result<(), FormatError> {
    write_with_comments(path, rec, &[])
}

/// Writes a recording to a CSV file atomically, with leading `#` comment lines.
pub fn write_with_comments(path: &Path, rec: &Recording, comments: &[&str]) -> Result<(), FormatError> {
    io::write_atomic(path, to_csv_string(rec, comments).as_bytes())
}
