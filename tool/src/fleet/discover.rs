//! The flights of a fleet: every PX4 ULog (`.ulg`) and recording CSV under the given folders, files
//! or patterns, each with an id, its vehicle and, for a CSV, the model beside it.

use std::path::{Path, PathBuf};

/// One flight to diagnose.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct FlightSource {
    /// A file-name-safe id, unique in the fleet: the path below its input root.
    pub id: String,
    /// The vehicle: the first folder below the input root (the input folder's own name for a log
    /// directly in it, the parent folder's for a file given by name).
    pub vehicle: String,
    /// The recording (`.ulg` or `.csv`).
    pub recording: PathBuf,
    /// For a CSV: the model beside it (`nominal.toml`, `model.toml` or the CSV's stem with `.toml`),
    /// if there is one.
    pub model: Option<PathBuf>,
}

/// The flights of `inputs` (folders searched recursively, files, or a pattern with `*` and `?` in
/// its last component), sorted by id, leaving out anything inside `skip` (the fleet's own output).
pub fn discover(inputs: &[PathBuf], skip: &Path) -> Result<Vec<FlightSource>, String> {
    let skip = skip.canonicalize().ok();
    let mut flights = Vec::new();
    for input in inputs {
        let text = input.to_string_lossy();
        if text.contains('*') || text.contains('?') {
            let dir = input.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new("."));
            let pattern = input.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
            let entries = std::fs::read_dir(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
            let mut matched: Vec<PathBuf> = entries
                .filter_map(|e| e.ok().map(|e| e.path()))
                .filter(|p| p.file_name().is_some_and(|n| glob_match(&pattern, &n.to_string_lossy())))
                .collect();
            matched.sort();
            for p in matched {
                add(&p, dir, &skip, &mut flights)?;
            }
        } else if input.is_dir() {
            add(input, input, &skip, &mut flights)?;
        } else if input.is_file() {
            add(input, input.parent().unwrap_or(Path::new(".")), &skip, &mut flights)?;
        } else {
            return Err(format!("{}: no such file or folder", input.display()));
        }
    }
    flights.sort_by(|a, b| a.id.cmp(&b.id));
    flights.dedup_by(|a, b| a.recording == b.recording);
    for w in flights.windows(2) {
        if w[0].id == w[1].id {
            return Err(format!(
                "{} and {} have the same fleet id {}",
                w[0].recording.display(),
                w[1].recording.display(),
                w[0].id
            ));
        }
    }
    Ok(flights)
}

/// Adds `path` (a file, or every file below a folder) as flights relative to `root`.
fn add(path: &Path, root: &Path, skip: &Option<PathBuf>, out: &mut Vec<FlightSource>) -> Result<(), String> {
    if skip.as_ref().is_some_and(|s| path.canonicalize().is_ok_and(|p| p.starts_with(s))) {
        return Ok(());
    }
    if path.is_dir() {
        let mut entries: Vec<PathBuf> = std::fs::read_dir(path)
            .map_err(|e| format!("{}: {e}", path.display()))?
            .filter_map(|e| e.ok().map(|e| e.path()))
            .collect();
        entries.sort();
        for e in entries {
            add(&e, root, skip, out)?;
        }
        return Ok(());
    }
    let ext = path.extension().map(|e| e.to_string_lossy().to_ascii_lowercase());
    let csv = match ext.as_deref() {
        Some("ulg") => false,
        Some("csv") => true,
        _ => return Ok(()),
    };
    let rel = path.strip_prefix(root).unwrap_or(path);
    let canonical_root = root.canonicalize().unwrap_or_else(|_| root.to_path_buf());
    let vehicle = match rel.components().count() {
        0 | 1 => canonical_root.file_name(),
        _ => rel.components().next().map(|c| c.as_os_str()),
    }
    .map_or("fleet".to_string(), |n| n.to_string_lossy().into_owned());
    out.push(FlightSource {
        id: safe_id(&rel.with_extension("").to_string_lossy()),
        vehicle,
        recording: path.to_path_buf(),
        model: if csv { model_beside(path) } else { None },
    });
    Ok(())
}

/// The model file beside a CSV recording.
fn model_beside(csv: &Path) -> Option<PathBuf> {
    let dir = csv.parent()?;
    [dir.join("nominal.toml"), dir.join("model.toml"), csv.with_extension("toml")].into_iter().find(|p| p.is_file())
}

/// The path as an id: separators become `__`, anything but letters, digits, `-` and `.` `_`.
fn safe_id(path: &str) -> String {
    path.replace(['/', '\\'], "__")
        .chars()
        .map(|c| if c.is_ascii_alphanumeric() || c == '-' || c == '.' || c == '_' { c } else { '_' })
        .collect()
}

/// Matches a file name against a pattern of literal characters, `*` (any run) and `?` (any one).
fn glob_match(pattern: &str, name: &str) -> bool {
    let (p, n): (Vec<char>, Vec<char>) = (pattern.chars().collect(), name.chars().collect());
    let (mut pi, mut ni, mut star, mut mark) = (0, 0, None, 0);
    while ni < n.len() {
        if pi < p.len() && (p[pi] == '?' || p[pi] == n[ni]) {
            pi += 1;
            ni += 1;
        } else if pi < p.len() && p[pi] == '*' {
            star = Some(pi);
            mark = ni;
            pi += 1;
        } else if let Some(s) = star {
            pi = s + 1;
            mark += 1;
            ni = mark;
        } else {
            return false;
        }
    }
    p[pi..].iter().all(|&c| c == '*')
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn glob_matches_stars_and_question_marks() {
        assert!(glob_match("*.ulg", "log_1.ulg"));
        assert!(glob_match("log_?.ulg", "log_1.ulg"));
        assert!(!glob_match("log_?.ulg", "log_12.ulg"));
        assert!(glob_match("a*b*c", "axxbyyc"));
        assert!(!glob_match("*.ulg", "log.csv"));
    }

    #[test]
    fn ids_are_file_name_safe() {
        assert_eq!(safe_id("vehicle 1/2024-01-02/log:3"), "vehicle_1__2024-01-02__log_3");
    }

    #[test]
    fn folders_give_vehicles_and_csvs_their_models() {
        let root = std::env::temp_dir().join(format!("rotormix-discover-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&root);
        for d in ["cf1/case_a", "cf2", "out"] {
            std::fs::create_dir_all(root.join(d)).unwrap();
        }
        for f in [
            "cf1/case_a/recording.csv",
            "cf1/case_a/nominal.toml",
            "cf2/f.ulg",
            "cf2/notes.txt",
            "out/x.ulg",
            "top.ulg",
        ] {
            std::fs::write(root.join(f), b"").unwrap();
        }
        let flights = discover(std::slice::from_ref(&root), &root.join("out")).unwrap();
        let ids: Vec<_> = flights.iter().map(|f| (f.id.as_str(), f.vehicle.as_str())).collect();
        let top = root.file_name().unwrap().to_string_lossy().into_owned();
        assert_eq!(ids, [("cf1__case_a__recording", "cf1"), ("cf2__f", "cf2"), ("top", top.as_str())]);
        assert_eq!(flights[0].model.as_deref(), Some(root.join("cf1/case_a/nominal.toml").as_path()));
        let by_pattern = discover(&[root.join("cf2/*.ulg")], &root.join("out")).unwrap();
        assert_eq!(by_pattern.len(), 1);
        assert!(discover(&[root.join("missing")], &root).is_err());
        std::fs::remove_dir_all(&root).unwrap();
    }
}
