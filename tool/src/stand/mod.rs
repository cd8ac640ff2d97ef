//! Thrust-stand import and fitting: the paper's Figs. 3–4 from a user's own load-cell data.
//!
//! [`parse`] / [`read`] ([`mod@import`]) take a stand export (RCbenchmark / Tyto CSV, the
//! Crazyflie system-id tables, whitespace-separated tables, `,` `;` tab or blank separated, decimal
//! commas with `;`), find the command, thrust, torque and voltage columns by name (or as given),
//! convert their units to SI and normalise the command to u ∈ [0, 1]. [`fit()`] ([`mod@fit`]) fits
//! f(u) and τ(u) (eqs. 3–4, core [`rotormix::rotor::fit_rotor`]), compares them with the pure
//! quadratic of the earlier literature (Fig. 3), computes κ(f) = τ(u(f))/f (eq. 5) against the
//! measured τ/f (Fig. 4) and, where voltage was recorded, the `battery_sag` exponent, and writes the
//! `[motor]` table through the model writer. [`plot()`] ([`mod@plot`]) draws both figures as SVG.

pub mod fit;
pub mod import;
pub mod plot;

pub use fit::{fit, BatterySagFit, StandFit};
pub use import::{parse, read};
pub use plot::{plot, plot_files};

use std::fmt;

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
