//! The command line of the `rotormix` binary: the clap argument structs, one per subcommand, each
//! turned into the library's plain argument struct of `rotormix_tool::cli` (this module belongs to
//! the binary, not to the library's API).

use rotormix_tool::cli;
use std::path::PathBuf;

/// Arguments of `rotormix conceal`.
#[derive(clap::Args)]
pub struct Conceal {
    /// Directory for recording.csv, nominal.toml and the sealed answer.json (created if needed).
    #[arg(long)]
    pub out: PathBuf,
    /// Effect to conceal (repeatable, or comma separated); `none` for a null case. Default: one
    /// drawn at random.
    #[arg(long = "effect", value_name = "ID", value_delimiter = ',')]
    pub effects: Vec<String>,
    /// Seed fixing the whole case (default: drawn from the clock and printed).
    #[arg(long)]
    pub seed: Option<u64>,
    /// Sensor noise: clean (motion-capture grade) or vibrating.
    #[arg(long, default_value = "clean")]
    pub noise: String,
    /// Replace a case already in DIR (an existing answer.json).
    #[arg(long)]
    pub force: bool,
}

impl From<Conceal> for cli::conceal::ConcealArgs {
    fn from(a: Conceal) -> Self {
        Self { out: a.out, effects: a.effects, seed: a.seed, noise: a.noise, force: a.force }
    }
}

/// Arguments of `rotormix convert`.
#[derive(clap::Args)]
pub struct Convert {
    /// The PX4 ULog file.
    pub input: PathBuf,
    /// The recording CSV to write (spec section 1).
    #[arg(short, long)]
    pub output: PathBuf,
    /// Also write a nominal model built from the log's parameters (spec section 2).
    #[arg(long)]
    pub model_out: Option<PathBuf>,
    /// Resample on a uniform clock, Hz (default: the motor-command timestamps).
    #[arg(long)]
    pub rate: Option<f64>,
    /// Number of rotors (default: CA_ROTOR_COUNT, else the channels of actuator_motors, else 4).
    #[arg(long)]
    pub rotors: Option<usize>,
    /// Take motor commands from these actuator_outputs channels (1-based, rotor order), e.g. 5,6,7,8.
    #[arg(long, value_delimiter = ',')]
    pub motor_channels: Option<Vec<usize>>,
    /// actuator_outputs instance to read the commands from (with --motor-channels).
    #[arg(long, default_value_t = 0)]
    pub outputs_instance: u8,
    /// IMU source: auto, sensor-combined or vehicle (vehicle_angular_velocity / vehicle_acceleration).
    #[arg(long, default_value = "auto")]
    pub imu: String,
    /// pos_z reference: takeoff (height above the take-off point), dist-bottom or origin.
    #[arg(long, default_value = "takeoff")]
    pub height: String,
    /// Vehicle mass for the nominal model, kg (PX4 has no mass parameter).
    #[arg(long)]
    pub mass: Option<f64>,
    /// Keep only the airborne rows (land detector, else arming state; every motor near idle with
    /// a still IMU is on the ground); `rotormix diagnose` always does.
    #[arg(long)]
    pub airborne: bool,
}

impl From<Convert> for cli::convert::ConvertArgs {
    fn from(a: Convert) -> Self {
        Self {
            input: a.input,
            output: a.output,
            model_out: a.model_out,
            rate: a.rate,
            rotors: a.rotors,
            motor_channels: a.motor_channels,
            outputs_instance: a.outputs_instance,
            imu: a.imu,
            height: a.height,
            mass: a.mass,
            airborne: a.airborne,
        }
    }
}

/// Arguments of `rotormix diagnose`.
#[derive(clap::Args)]
pub struct Diagnose {
    /// The recording: a spec CSV, or a PX4 ULog (`.ulg`, converted in memory).
    pub recording: PathBuf,
    /// The vehicle model the simulation uses (TOML, spec section 2); required for a CSV recording.
    /// Without it a ULog is diagnosed against the nominal model built from its parameters.
    #[arg(long)]
    pub model: Option<PathBuf>,
    /// Write the diagnosis report (JSON, spec section 3).
    #[arg(long)]
    pub json: Option<PathBuf>,
    /// Write the corrected model: the nominal model plus the findings' `[effects.*]` tables.
    #[arg(long)]
    pub write_model: Option<PathBuf>,
    /// Write plots (SVG), report.html, report.json and corrected.toml into this directory.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// ULog without --model only: the vehicle mass for the nominal model, kg (PX4 has none).
    #[arg(long)]
    pub mass: Option<f64>,
    /// ULog only: resample on a uniform clock, Hz (default: the motor-command timestamps, or a
    /// uniform 250 Hz when the motor commands are logged slower than 100 Hz).
    #[arg(long)]
    pub rate: Option<f64>,
    /// ULog only: take the motor commands from these actuator_outputs channels (1-based, rotor
    /// order), e.g. 5,6,7,8.
    #[arg(long, value_delimiter = ',')]
    pub motor_channels: Option<Vec<usize>>,
    /// Write autopilot parameter files (px4.params, ardupilot.parm, betaflight.txt) into this
    /// folder when a finding changes the thrust map, the drag torque or the rotor fitness.
    #[arg(long)]
    pub params_out: Option<PathBuf>,
}

impl From<Diagnose> for cli::diagnose::DiagnoseArgs {
    fn from(a: Diagnose) -> Self {
        Self {
            recording: a.recording,
            model: a.model,
            json: a.json,
            write_model: a.write_model,
            out: a.out,
            mass: a.mass,
            rate: a.rate,
            motor_channels: a.motor_channels,
            params_out: a.params_out,
        }
    }
}

/// Arguments of `rotormix fit-rotor`.
#[derive(clap::Args)]
pub struct FitRotor {
    /// The stand file (RCbenchmark/Tyto CSV, Crazyflie system-id CSV, or a whitespace table).
    pub stand: PathBuf,
    /// Columns, as `u=NAME[:UNIT],thrust=...,torque=...,voltage=...` (NAME: header text or
    /// 1-based index; UNIT e.g. us, %, pwm16, N, gf, kgf, Nm, kgfcm, V).
    #[arg(long)]
    pub columns: Option<String>,
    /// Raw command values that map to u = 0 and u = 1, e.g. 1000,2000 (µs).
    #[arg(long)]
    pub u_range: Option<String>,
    /// Rotors measured together (thrust and torque are divided by it), e.g. 4 for a whole Crazyflie.
    #[arg(long, default_value_t = 1.0)]
    pub rotors: f64,
    /// Leave out rows below this fraction of the largest thrust (motor stopped / spin-up).
    #[arg(long, default_value_t = 0.02)]
    pub min_thrust: f64,
    /// Write thrust and κ(f) figures (SVG) into this folder.
    #[arg(long)]
    pub plot: Option<PathBuf>,
    /// Write the `[motor]` table (and `[effects.battery_sag]`) to this TOML file.
    #[arg(long)]
    pub model_out: Option<PathBuf>,
    /// Write the autopilot parameter files (px4.params, ardupilot.parm, betaflight.txt) into this folder.
    #[arg(long)]
    pub params_out: Option<PathBuf>,
    /// The vehicle's rotor directions in the autopilot's rotor order, e.g. ccw,ccw,cw,cw (PX4's quad
    /// X), for PX4's per-rotor CA_ROTORn_KM and CA_ROTORn_CT.
    #[arg(long)]
    pub spin: Option<String>,
}

impl From<FitRotor> for cli::fit_rotor::FitRotorArgs {
    fn from(a: FitRotor) -> Self {
        Self {
            stand: a.stand,
            columns: a.columns,
            u_range: a.u_range,
            rotors: a.rotors,
            min_thrust: a.min_thrust,
            plot: a.plot,
            model_out: a.model_out,
            params_out: a.params_out,
            spin: a.spin,
        }
    }
}

/// Arguments of `rotormix score`.
#[derive(clap::Args)]
pub struct Score {
    /// Case directories written by `rotormix conceal` (recording.csv, nominal.toml, answer.json).
    #[arg(required = true)]
    pub dirs: Vec<PathBuf>,
}

impl From<Score> for cli::score::ScoreArgs {
    fn from(a: Score) -> Self {
        Self { dirs: a.dirs }
    }
}

/// Arguments of `rotormix suite`.
#[derive(clap::Args)]
pub struct Suite {
    /// Directory for the generated cases (one sub-directory per case).
    #[arg(long, default_value = "target/blind-suite")]
    pub out: PathBuf,
    /// The full suite (every effect at both noise levels, null and two-effect cases); without it,
    /// the fast subset CI runs.
    #[arg(long)]
    pub full: bool,
}

impl From<Suite> for cli::score::SuiteArgs {
    fn from(a: Suite) -> Self {
        Self { out: a.out, full: a.full }
    }
}

/// Arguments of `rotormix fleet`.
#[derive(clap::Args)]
pub struct Fleet {
    /// Folders (searched recursively for .ulg and .csv), files, or patterns with * and ? in the
    /// last component. A CSV is diagnosed against nominal.toml, model.toml or STEM.toml beside it.
    #[arg(required = true)]
    pub inputs: Vec<PathBuf>,
    /// Output folder: flights/ID/report.json, flights.csv, findings.csv, findings.parquet,
    /// errors.csv, trends.csv, trends/VEHICLE.svg.
    #[arg(long)]
    pub out: PathBuf,
    /// Threads (default: every core).
    #[arg(long)]
    pub jobs: Option<usize>,
}

impl From<Fleet> for cli::fleet::FleetArgs {
    fn from(a: Fleet) -> Self {
        Self { inputs: a.inputs, out: a.out, jobs: a.jobs }
    }
}
