//! File I/O shared by the interchange formats (`../shared/spec/formats.md`): the one error type of
//! the readers and writers, reading a text file, and writing a file atomically.
//!
//! Every writer goes through [`write_atomic`]: the bytes go to a temporary file in the target's
//! directory, which is flushed to disk and then renamed over the target, so a reader (or a crash)
//! never sees a half-written file. [`check_outputs`] is the one output policy of every command,
//! checked before any work starts: no output names an input or another output, and every output
//! directory exists or can be created, so inputs are never modified and no run fails half-way
//! through writing.

use std::fmt;
use std::fs;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

/// What part of a file an error points at, besides its line and column.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Field {
    /// A CSV column, by its header name.
    Column(String),
    /// A TOML or JSON key path such as `motor.alpha_up`.
    Key(String),
}

/// Why a recording, model or report could not be read or written: the file, where in it (1-based
/// line and column where known; the column is the CSV column index or the TOML/JSON character
/// column), the column name or key path, and what is wrong.
///
/// Displayed like `flight.csv:1234:5 (column acc_z): not a number: "abc"` or
/// `nominal.toml:14:12: motor.alpha_up: must be > 0, got -0.01`.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct FormatError {
    /// The file as the caller named it.
    pub file: String,
    /// 1-based line number in the file, if the error has one.
    pub line: Option<usize>,
    /// 1-based column, if the error has one.
    pub column: Option<usize>,
    /// The column name or key path, if the error has one.
    pub field: Option<Field>,
    /// What is wrong, in words.
    pub message: String,
}

impl FormatError {
    /// An error about the file as a whole.
    pub fn file(file: &str, message: impl Into<String>) -> FormatError {
        FormatError { file: file.to_string(), line: None, column: None, field: None, message: message.into() }
    }

    /// Adds a 1-based line number.
    pub fn at_line(mut self, line: usize) -> FormatError {
        self.line = Some(line);
        self
    }

    /// Adds a 1-based column.
    pub fn at_column(mut self, column: usize) -> FormatError {
        self.column = Some(column);
        self
    }

    /// Adds the line and column of a byte offset into `text`, the file's contents.
    pub fn at_offset(self, text: &str, offset: usize) -> FormatError {
        let (line, column) = line_column(text, offset);
        self.at_line(line).at_column(column)
    }

    /// Adds a field (column name or key path).
    pub fn with_field(mut self, field: Field) -> FormatError {
        self.field = Some(field);
        self
    }

    /// Adds a key path.
    pub fn with_key(self, key: impl Into<String>) -> FormatError {
        self.with_field(Field::Key(key.into()))
    }
}

impl fmt::Display for FormatError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.file)?;
        if let Some(line) = self.line {
            write!(f, ":{line}")?;
        }
        if let Some(column) = self.column {
            write!(f, ":{column}")?;
        }
        match &self.field {
            Some(Field::Column(name)) => write!(f, " (column {name})")?,
            Some(Field::Key(key)) => write!(f, ": {key}")?,
            None => {}
        }
        write!(f, ": {}", self.message)
    }
}

impl std::error::Error for FormatError {}

/// 1-based (line, character column) of a byte offset into `text` (clamped to its length).
pub fn line_column(text: &str, offset: usize) -> (usize, usize) {
    let mut offset = offset.min(text.len());
    while !text.is_char_boundary(offset) {
        offset -= 1;
    }
    let before = &text[..offset];
    let line_start = before.rfind('\n').map_or(0, |i| i + 1);
    (before.matches('\n').count() + 1, before[line_start..].chars().count() + 1)
}

/// Reads a UTF-8 text file; an I/O failure or invalid UTF-8 becomes a [`FormatError`] naming the
/// file (and, for invalid UTF-8, the line and column of the first bad byte).
pub fn read_text(path: &Path) -> Result<String, FormatError> {
    let name = path.display().to_string();
    let bytes = fs::read(path).map_err(|e| FormatError::file(&name, format!("cannot read: {e}")))?;
    String::from_utf8(bytes).map_err(|e| {
        let valid = e.utf8_error().valid_up_to();
        let text = String::from_utf8_lossy(&e.as_bytes()[..valid]).into_owned();
        FormatError::file(&name, "not UTF-8 text").at_offset(&text, valid)
    })
}

static TEMP_COUNTER: AtomicU64 = AtomicU64::new(0);

/// Writes `bytes` to `path` atomically: into a new temporary file in the same directory, flushed to
/// disk, then renamed over `path`. On any failure the temporary file is removed and `path` is left
/// as it was (absent or with its old contents).
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), FormatError> {
    let name = path.display().to_string();
    let fail = |what: &str, e: std::io::Error| FormatError::file(&name, format!("cannot write ({what}): {e}"));
    let temp = temp_path(path).ok_or_else(|| FormatError::file(&name, "cannot write: not a file path"))?;
    let result = (|| {
        let mut file =
            fs::OpenOptions::new().write(true).create_new(true).open(&temp).map_err(|e| fail("create", e))?;
        file.write_all(bytes).map_err(|e| fail("write", e))?;
        file.sync_all().map_err(|e| fail("sync", e))?;
        fs::rename(&temp, path).map_err(|e| fail("rename", e))
    })();
    if result.is_err() {
        let _ = fs::remove_file(&temp);
        return result;
    }
    // Make the rename itself durable; not every platform can open a directory, so best effort.
    if let Ok(dir) = fs::File::open(parent_dir(path)) {
        let _ = dir.sync_all();
    }
    Ok(())
}

fn parent_dir(path: &Path) -> &Path {
    match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    }
}

fn next_temp() -> u64 {
    TEMP_COUNTER.fetch_add(1, Ordering::Relaxed)
}

/// A fresh temporary file name next to `path`: `.<name>.tmp-<pid>-<n>`.
fn temp_path(path: &Path) -> Option<PathBuf> {
    let file_name = path.file_name()?.to_string_lossy();
    let n = next_temp();
    Some(parent_dir(path).join(format!(".{file_name}.tmp-{}-{n}", std::process::id())))
}

/// Refuses an output path that names one of the inputs (the same file, also through another path
/// or a link), so that a command never modifies its inputs.
pub fn check_not_input(output: &Path, inputs: &[&Path]) -> Result<(), FormatError> {
    match inputs.iter().find(|i| same_file(output, i)) {
        Some(input) => Err(FormatError::file(
            &output.display().to_string(),
            format!("refusing to write over the input {}: choose another output path", input.display()),
        )),
        None => Ok(()),
    }
}

/// The one output policy of every command, checked before any work starts: no output names an
/// input (same path, link or inode) or another output of the same run; no output file is an
/// existing directory and no output directory an existing file; the directory of every output
/// exists or can be created, and is writable. `files` are the files the run writes (those inside
/// an output directory included), `dirs` the directories it creates.
pub fn check_outputs(inputs: &[&Path], files: &[&Path], dirs: &[&Path]) -> Result<(), FormatError> {
    let err = |p: &Path, m: String| FormatError::file(&p.display().to_string(), m);
    for (k, file) in files.iter().enumerate() {
        check_not_input(file, inputs)?;
        if let Some(other) = files[..k].iter().find(|o| same_file(file, o)) {
            return Err(err(
                file,
                format!("also given as the output {}: give each output its own path", other.display()),
            ));
        }
        if file.is_dir() {
            return Err(err(file, "is a directory; an output file path is needed here".into()));
        }
        check_creatable_dir(parent_dir(file))?;
    }
    for dir in dirs {
        if let Some(input) = inputs.iter().find(|i| same_file(dir, i)) {
            return Err(err(dir, format!("is the input {}: choose another output directory", input.display())));
        }
        check_creatable_dir(dir)?;
    }
    Ok(())
}

/// `dir` is a directory, or can be created: its nearest existing ancestor is a writable directory.
fn check_creatable_dir(dir: &Path) -> Result<(), FormatError> {
    let name = dir.display().to_string();
    let mut existing = dir;
    while !existing.exists() {
        existing = match existing.parent() {
            Some(p) if !p.as_os_str().is_empty() => p,
            _ => Path::new("."),
        };
    }
    if !existing.is_dir() {
        let why = if existing == dir {
            "exists but is not a directory: choose another output directory or remove the file".to_string()
        } else {
            format!("cannot be created: {} is not a directory", existing.display())
        };
        return Err(FormatError::file(&name, why));
    }
    // Writable: create and remove a probe file (the only reliable test across platforms).
    let probe = existing.join(format!(".rotormix-probe-{}-{}", std::process::id(), next_temp()));
    match fs::OpenOptions::new().write(true).create_new(true).open(&probe) {
        Ok(_) => {
            let _ = fs::remove_file(&probe);
            Ok(())
        }
        Err(e) => Err(FormatError::file(&name, format!("cannot write into {}: {e}", existing.display()))),
    }
}

/// `true` when `a` and `b` name the same file: the same canonical path (links resolved; for a
/// file that does not exist yet, its nearest existing ancestor resolved) or the same inode.
pub fn same_file(a: &Path, b: &Path) -> bool {
    if canonical(a) == canonical(b) {
        return true;
    }
    #[cfg(unix)]
    {
        use std::os::unix::fs::MetadataExt as _;
        if let (Ok(x), Ok(y)) = (fs::metadata(a), fs::metadata(b)) {
            return x.dev() == y.dev() && x.ino() == y.ino();
        }
    }
    false
}

/// The canonical form of `path`: its nearest existing ancestor canonicalized, then the components
/// that do not exist yet.
fn canonical(path: &Path) -> PathBuf {
    let absolute =
        if path.is_absolute() { path.to_path_buf() } else { std::env::current_dir().unwrap_or_default().join(path) };
    let mut rest = Vec::new();
    let mut head = absolute.as_path();
    loop {
        if let Ok(c) = fs::canonicalize(head) {
            return rest.iter().rev().fold(c, |acc: PathBuf, part| acc.join(part));
        }
        match (head.parent(), head.file_name()) {
            (Some(parent), Some(name)) => {
                rest.push(name.to_os_string());
                head = parent;
            }
            _ => return absolute,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn line_column_counts_from_one() {
        let text = "ab\ncdé\nf";
        assert_eq!(line_column(text, 0), (1, 1));
        assert_eq!(line_column(text, 3), (2, 1));
        assert_eq!(line_column(text, text.find('f').unwrap()), (3, 1));
        assert_eq!(line_column(text, 6), (2, 3)); // inside é: its start
        assert_eq!(line_column(text, 7), (2, 4));
    }

    #[test]
    fn display_names_file_line_column_and_field() {
        let e = FormatError::file("f.csv", "bad").at_line(3).at_column(5).with_field(Field::Column("acc_z".into()));
        assert_eq!(e.to_string(), "f.csv:3:5 (column acc_z): bad");
        assert_eq!(
            FormatError::file("m.toml", "missing").with_key("motor.u_min").to_string(),
            "m.toml: motor.u_min: missing"
        );
    }
}
