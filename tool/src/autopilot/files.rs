//! Parameter files: PX4's `.params` (QGroundControl's tab-separated format: vehicle id, component
//! id, name, value, MAVLink type; 9 = REAL32, 6 = INT32), ArduPilot's `.parm` (Mission Planner's
//! `NAME,VALUE` lines, `#` comments) and a Betaflight CLI snippet (`set name = value`).

use super::{Autopilot, AutopilotSettings};
use crate::io;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// Every autopilot a file is written for.
pub const ALL: [Autopilot; 3] = [Autopilot::Px4, Autopilot::ArduPilot, Autopilot::Betaflight];

/// The file name each autopilot's parameters are written to.
pub fn file_name(autopilot: Autopilot) -> &'static str {
    match autopilot {
        Autopilot::Px4 => "px4.params",
        Autopilot::ArduPilot => "ardupilot.parm",
        Autopilot::Betaflight => "betaflight.txt",
    }
}

/// The file text for one autopilot's settings, `source` named in its header comment.
pub fn text(a: &AutopilotSettings, source: &str) -> String {
    let mut s = format!("# {} parameters fitted by `rotormix` from {source}\n", a.autopilot.name());
    for r in &a.remarks {
        let _ = writeln!(s, "# note: {r}");
    }
    match a.autopilot {
        Autopilot::Px4 => {
            s += "# Vehicle-Id\tComponent-Id\tName\tValue\tType\n";
            // Rows without a rotor index (CA_ROTORn_...) cannot be set as they stand: comments.
            for set in &a.settings {
                let kind = if set.decimals == 0 { 6 } else { 9 };
                let prefix = if set.name.contains("ROTORn") { "# " } else { "" };
                let _ = writeln!(s, "{prefix}1\t1\t{}\t{}\t{kind}", set.name, set.value_text());
            }
        }
        Autopilot::ArduPilot => {
            for set in &a.settings {
                let _ = writeln!(s, "{},{}", set.name, set.value_text());
            }
        }
        Autopilot::Betaflight => {
            for set in &a.settings {
                let _ = writeln!(s, "set {} = {}", set.name, set.value_text());
            }
        }
    }
    s
}

/// Every file [`write_all`] writes into `dir`, for the check of a command's outputs before it starts.
pub fn paths(dir: &Path) -> Vec<PathBuf> {
    ALL.iter().map(|&a| dir.join(file_name(a))).collect()
}

/// Writes every autopilot's file into `dir` (created if needed), each atomically; returns the
/// `wrote PATH` lines. The command checked the paths ([`paths`]) against its inputs before it started.
pub fn write_all(all: &[AutopilotSettings], source: &str, dir: &Path) -> Result<String, String> {
    std::fs::create_dir_all(dir).map_err(|e| format!("{}: cannot create the folder: {e}", dir.display()))?;
    let mut wrote = String::new();
    for a in all {
        let p = dir.join(file_name(a.autopilot));
        io::write_atomic(&p, text(a, source).as_bytes()).map_err(|e| e.to_string())?;
        let _ = writeln!(wrote, "wrote {}", p.display());
    }
    Ok(wrote)
}

#[cfg(test)]
mod tests {
    use super::super::{settings, RotorSetup, Spin, ThrustCurve};
    use super::*;
    use rotormix::rotor::Quadratic;

    fn all(rotors: Option<&[RotorSetup]>) -> Vec<AutopilotSettings> {
        let reference = Quadratic::new(3.2, 4.8, 0.0);
        let samples = (0..=20).map(|i| i as f64 / 20.0).map(|u| (u, reference.eval(u))).collect();
        let curve = ThrustCurve {
            samples,
            reference,
            residual: Some(0.01),
            span: (0.05, 1.0),
            kappa: Some(0.0125),
            voltage: None,
        };
        settings(&curve, rotors).unwrap()
    }

    #[test]
    fn px4_file_has_tab_separated_rows_and_comments_out_unindexed_rotors() {
        let t = text(&all(None)[0], "stand.csv");
        let row = t.lines().find(|l| l.contains("THR_MDL_FAC")).unwrap();
        assert_eq!(row.split('\t').collect::<Vec<_>>(), ["1", "1", "THR_MDL_FAC", "0.400", "9"]);
        assert!(t.lines().filter(|l| l.contains("ROTORn")).all(|l| l.starts_with('#')));
        let rotors = [Spin::CounterClockwise, Spin::Clockwise].map(|spin| RotorSetup { spin, fitness: 1.0 });
        let t = text(&all(Some(&rotors))[0], "stand.csv");
        assert!(t.contains("1\t1\tCA_ROTOR1_KM\t-0.0125\t9"), "{t}");
    }

    #[test]
    fn ardupilot_and_betaflight_lines() {
        let a = all(None);
        let parm = text(&a[1], "stand.csv");
        assert!(parm.lines().any(|l| l.starts_with("MOT_THST_EXPO,0.")), "{parm}");
        assert!(parm.lines().any(|l| l == "MOT_SPIN_MIN,0.00"), "{parm}");
        let bf = text(&a[2], "stand.csv");
        assert!(bf.lines().any(|l| l.starts_with("set thrust_linear = ")), "{bf}");
    }
}
