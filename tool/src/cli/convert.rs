//! `rotormix convert FLIGHT.ulg -o recording.csv [--model-out nominal.toml]`: a PX4 ULog to a spec
//! recording (and a nominal model from the log's parameters).

use crate::model::VehicleModel;
use crate::recording::Recording;
use crate::ulog::{self, Clock, ConvertOptions, HeightReference, ImuSource, MotorSource, NominalOptions};
use std::path::{Path, PathBuf};

/// The arguments of `rotormix convert` as plain data (the binary parses them from the command line).
#[derive(Clone, Debug)]
pub struct ConvertArgs {
    /// The PX4 ULog file.
    pub input: PathBuf,
    /// The recording CSV to write (spec section 1).
    pub output: PathBuf,
    /// Also write a nominal model built from the log's parameters (spec section 2).
    pub model_out: Option<PathBuf>,
    /// Resample on a uniform clock, Hz (default: the motor-command timestamps).
    pub rate: Option<f64>,
    /// Number of rotors (default: CA_ROTOR_COUNT, else the channels of actuator_motors, else 4).
    pub rotors: Option<usize>,
    /// Take motor commands from these actuator_outputs channels (1-based, rotor order), e.g. 5,6,7,8.
    pub motor_channels: Option<Vec<usize>>,
    /// actuator_outputs instance to read the commands from (with --motor-channels).
    pub outputs_instance: u8,
    /// IMU source: auto, sensor-combined or vehicle (vehicle_angular_velocity / vehicle_acceleration).
    pub imu: String,
    /// pos_z reference: takeoff (height above the take-off point), dist-bottom or origin.
    pub height: String,
    /// Vehicle mass for the nominal model, kg (PX4 has no mass parameter).
    pub mass: Option<f64>,
    /// Keep only the airborne rows (land detector, else arming state; every motor near idle with
    /// a still IMU is on the ground); `rotormix diagnose` always does.
    pub airborne: bool,
}

impl ConvertArgs {
    /// The conversion `rotormix diagnose` makes of `input`: airborne rows only, the motor-command
    /// clock, the automatic IMU source, heights above the take-off point, nothing written.
    pub fn airborne(input: PathBuf) -> Self {
        Self {
            input,
            output: PathBuf::new(),
            model_out: None,
            rate: None,
            rotors: None,
            motor_channels: None,
            outputs_instance: 0,
            imu: "auto".into(),
            height: "takeoff".into(),
            mass: None,
            airborne: true,
        }
    }
}

/// The conversion options these arguments ask for.
pub fn options(args: &ConvertArgs) -> Result<ConvertOptions, String> {
    let imu = match args.imu.as_str() {
        "auto" => ImuSource::Auto,
        "sensor-combined" => ImuSource::SensorCombined,
        "vehicle" => ImuSource::VehicleTopics,
        other => return Err(format!("--imu: `{other}` is not auto, sensor-combined or vehicle")),
    };
    let height = match args.height.as_str() {
        "takeoff" => HeightReference::Takeoff,
        "dist-bottom" => HeightReference::DistBottom,
        "origin" => HeightReference::Origin,
        other => return Err(format!("--height: `{other}` is not takeoff, dist-bottom or origin")),
    };
    check_mass(args.mass)?;
    let motors = match &args.motor_channels {
        Some(ch) => {
            if ch.contains(&0) {
                return Err("--motor-channels are 1-based".into());
            }
            if let Some(n) = args.rotors.filter(|&n| n != ch.len()) {
                return Err(format!(
                    "--motor-channels gives {} channels for {n} rotors: give one channel per rotor, in the paper's \
                     rotor order",
                    ch.len()
                ));
            }
            MotorSource::ActuatorOutputs {
                instance: args.outputs_instance,
                channels: Some(ch.iter().map(|c| c - 1).collect()),
            }
        }
        None if args.outputs_instance != 0 => {
            MotorSource::ActuatorOutputs { instance: args.outputs_instance, channels: None }
        }
        None => MotorSource::Auto,
    };
    Ok(ConvertOptions {
        clock: args.rate.map_or(Clock::Motors, Clock::Uniform),
        height,
        imu,
        motors,
        rotors: args.rotors,
        airborne_only: args.airborne,
        ..ConvertOptions::default()
    })
}

/// Refuses a `--mass` that is not a vehicle mass (finite, within the model reader's range).
pub fn check_mass(mass: Option<f64>) -> Result<(), String> {
    let (lo, hi) = crate::model::plausible::MASS_RANGE;
    match mass {
        Some(m) if !(m >= lo && m <= hi) => {
            Err(format!("--mass: {m} is not a vehicle mass; give it in kilograms, between {lo} and {hi}"))
        }
        _ => Ok(()),
    }
}

/// The rotor count a log declares (`CA_ROTOR_COUNT`), if any.
fn declared_rotors(data: &ulog::ULogData) -> Option<usize> {
    data.param("CA_ROTOR_COUNT").filter(|&n| n >= 1.0).map(|n| n as usize)
}

/// Reads, converts and reports; the recording and model are returned for callers (the diagnosis
/// path) that do not write files.
pub fn convert_file(args: &ConvertArgs) -> Result<(ulog::Converted, VehicleModel, Vec<String>), String> {
    let data = ulog::read(&args.input).map_err(|e| e.to_string())?;
    if let (Some(ch), None, Some(n)) = (&args.motor_channels, args.rotors, declared_rotors(&data)) {
        if ch.len() != n {
            return Err(format!(
                "{}: --motor-channels gives {} channels but the log declares {n} rotors (CA_ROTOR_COUNT): give one \
                 channel per rotor, or --rotors if the parameter is wrong",
                args.input.display(),
                ch.len()
            ));
        }
    }
    let converted = ulog::convert(&data, &options(args)?).map_err(|e| format!("{}: {e}", args.input.display()))?;
    let nominal = NominalOptions {
        mass: args.mass,
        hover_thrust: hover_thrust_estimate(&data),
        rotors: Some(converted.recording.u.len()),
    };
    let (model, assumed) = ulog::nominal_model_with(&data.params, &nominal);
    Ok((converted, model, assumed))
}

/// The median of PX4's in-flight hover-thrust estimate (`hover_thrust_estimate.hover_thrust`
/// where `valid`), which is better than the `MPC_THR_HOVER` parameter when logged.
pub fn hover_thrust_estimate(data: &ulog::ULogData) -> Option<f64> {
    let t = data.topic("hover_thrust_estimate", 0)?;
    let h = t.field("hover_thrust")?;
    let valid = t.field("valid");
    let mut v: Vec<f64> = h
        .iter()
        .enumerate()
        .filter(|(k, x)| x.is_finite() && **x > 0.0 && **x < 1.0 && valid.is_none_or(|ok| ok[*k] != 0.0))
        .map(|(_, &x)| x)
        .collect();
    if v.is_empty() {
        return None;
    }
    v.sort_by(f64::total_cmp);
    Some(v[v.len() / 2])
}

/// `rotormix convert`.
pub fn run(args: &ConvertArgs) -> Result<(), String> {
    let outputs: Vec<&Path> = std::iter::once(args.output.as_path()).chain(args.model_out.as_deref()).collect();
    crate::io::check_outputs(&[&args.input], &outputs, &[]).map_err(|e| e.to_string())?;
    let (c, model, assumed) = convert_file(args)?;
    let r = &c.recording;
    println!("{}: {} rows, {:.2} s, {} rotors", args.input.display(), r.len(), r.duration(), r.u.len());
    for n in &c.notes {
        println!("  {n}");
    }
    let mut comments = vec![format!("converted by rotormix convert from {}", args.input.display())];
    comments.extend(c.notes.iter().cloned());
    let comment_refs: Vec<&str> = comments.iter().map(String::as_str).collect();
    write_recording(&args.output, r, &comment_refs)?;
    println!("wrote {}", args.output.display());
    if let Some(path) = &args.model_out {
        println!("nominal model from the log's parameters; assumed:");
        for a in &assumed {
            println!("  {a}");
        }
        let mut mc = vec![format!("nominal model from the parameters of {}", args.input.display())];
        mc.extend(assumed.iter().map(|a| format!("assumed: {a}")));
        let mc_refs: Vec<&str> = mc.iter().map(String::as_str).collect();
        write_model(path, &model, &mc_refs)?;
        println!("wrote {}", path.display());
    }
    Ok(())
}

/// Writes the recording CSV (atomically, with the conversion notes as comment lines).
fn write_recording(path: &Path, rec: &Recording, comments: &[&str]) -> Result<(), String> {
    crate::recording::csv::write_with_comments(path, rec, comments).map_err(|e| e.to_string())
}

/// Writes the model TOML (atomically, with the assumptions as comment lines).
fn write_model(path: &Path, model: &VehicleModel, comments: &[&str]) -> Result<(), String> {
    crate::model::file::write_with_comments(path, model, comments).map_err(|e| e.to_string())
}
