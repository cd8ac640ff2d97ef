//! PX4 ULog input (std only, feature `tool`).
//!
//! A ULog file is read by this module's own bounds-checked streaming reader (`reader.rs`: formats
//! with nested types and padding, multi-instance topics, parameters, info messages, appended data
//! and truncated logs; a malformed file is an error or a note, never a panic). The topics asked for
//! are kept as columns of `f64` ([`ULogData`]), converted to a spec recording ([`to_recording`], [`convert`]) in the spec's frames ([`frames`]), and builds a
//! nominal vehicle model from the log's parameters ([`nominal_model`]).
//!
//! Frames: PX4 logs body vectors in FRD (x forward, y right, z down) and world vectors in NED
//! (x north, y east, z down); the spec uses FLU body and a z-up world. The world chosen here is
//! **NWU** (x north, y west, z up), the 180° rotation of NED about north, so that one rotation,
//! (x, y, z) ↦ (x, −y, −z), maps both FRD → FLU and NED → NWU, and the attitude quaternion maps as
//! (w, x, y, z) ↦ (w, x, −y, −z) (see [`frames`] and `docs/real-data.md`).

pub mod airborne;
mod convert;
pub mod frames;
mod params;
mod reader;

pub use convert::{convert, to_recording, Clock, ConvertOptions, Converted, HeightReference, ImuSource, MotorSource};
pub use params::{
    nominal_model, nominal_model_with, NominalOptions, ASSUMED_ALPHA, ASSUMED_ARM, ASSUMED_MASS, PX4_DEFAULT_KM,
};

use std::collections::BTreeMap;
use std::fmt;
use std::path::Path;

/// The topics [`read`] keeps: everything [`convert`] maps, plus the ones that help explain a log.
pub const MAPPED_TOPICS: &[&str] = &[
    "actuator_motors",
    "actuator_outputs",
    "sensor_combined",
    "vehicle_angular_velocity",
    "vehicle_acceleration",
    "vehicle_attitude",
    "vehicle_local_position",
    "battery_status",
    "esc_status",
    "vehicle_land_detected",
    "actuator_armed",
    "hover_thrust_estimate",
];

/// An error reading or converting a ULog file.
#[derive(Clone, Debug, PartialEq)]
pub struct ULogError {
    /// What went wrong, naming the file, topic or field.
    pub message: String,
}

impl ULogError {
    fn new(message: impl Into<String>) -> Self {
        ULogError { message: message.into() }
    }
}

impl fmt::Display for ULogError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.message)
    }
}

impl std::error::Error for ULogError {}

/// One instance of one logged topic (uORB message), as columns.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Topic {
    /// Topic name, e.g. `sensor_combined`.
    pub name: String,
    /// Multi-instance id (0 for the first instance).
    pub multi_id: u8,
    /// One column per flattened field (`timestamp`, `gyro_rad[0]`, `esc[3].esc_rpm`, ...), one entry
    /// per logged message, in log order. Integers and booleans are converted to `f64` (timestamps
    /// in µs stay exact below 2⁵³ µs); `char` fields are not kept.
    pub fields: BTreeMap<String, Vec<f64>>,
}

impl Topic {
    /// Number of logged messages.
    pub fn len(&self) -> usize {
        self.fields.get("timestamp").or_else(|| self.fields.values().next()).map_or(0, Vec::len)
    }

    /// `true` when no message was logged.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The column of one flattened field.
    pub fn field(&self, name: &str) -> Option<&[f64]> {
        self.fields.get(name).map(Vec::as_slice)
    }

    /// The column of one field, or an error naming the topic and field.
    pub fn require(&self, name: &str) -> Result<&[f64], ULogError> {
        self.field(name)
            .ok_or_else(|| ULogError::new(format!("topic {}[{}] has no field `{name}`", self.name, self.multi_id)))
    }

    /// Sample times in µs since boot: `timestamp_sample` where the topic has it (the time of the
    /// sensor data the message is based on), else `timestamp` (publication time).
    pub fn sample_time_us(&self) -> Result<&[f64], ULogError> {
        self.field("timestamp_sample").map_or_else(|| self.require("timestamp"), Ok)
    }
}

/// The content of a ULog file that rotormix uses.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ULogData {
    /// Kept topics by name, each with its instances in multi-id order.
    pub topics: BTreeMap<String, Vec<Topic>>,
    /// Parameter values at the start of the log (the definitions section), by name. Integer
    /// parameters are converted to `f64`.
    pub params: BTreeMap<String, f64>,
    /// Parameters changed during the log, in log order (name, new value).
    pub param_changes: Vec<(String, f64)>,
    /// Info messages (`sys_name`, `ver_hw`, `ver_sw_branch`, ...): strings as text, numbers in
    /// decimal.
    pub info: BTreeMap<String, String>,
    /// Logging dropouts: count and total lost time, ms.
    pub dropouts: (usize, f64),
    /// `None` when the file ended cleanly, else how it ended (truncated or a malformed record); the
    /// data before that point are kept.
    pub incomplete: Option<String>,
}

impl ULogData {
    /// One instance of a topic.
    pub fn topic(&self, name: &str, multi_id: u8) -> Option<&Topic> {
        self.topics.get(name)?.iter().find(|t| t.multi_id == multi_id)
    }

    /// A parameter's value at the start of the log.
    pub fn param(&self, name: &str) -> Option<f64> {
        self.params.get(name).copied()
    }
}

/// Reads the topics of [`MAPPED_TOPICS`], all parameters and info messages of a ULog file.
pub fn read(path: &Path) -> Result<ULogData, ULogError> {
    read_filtered(path, &|name| MAPPED_TOPICS.contains(&name))
}

/// Reads every topic of a ULog file (memory grows with the log: 8 bytes per logged field value).
pub fn read_all(path: &Path) -> Result<ULogData, ULogError> {
    read_filtered(path, &|_| true)
}

/// Reads the topics for which `keep(name)` is true, all parameters and info messages.
pub fn read_filtered(path: &Path, keep: &dyn Fn(&str) -> bool) -> Result<ULogData, ULogError> {
    let name = path.display().to_string();
    if !path.is_file() {
        return Err(ULogError::new(format!("{name}: no such file")));
    }
    let file = std::fs::File::open(path).map_err(|e| ULogError::new(format!("{name}: cannot read: {e}")))?;
    let mut input = std::io::BufReader::with_capacity(1 << 20, file);
    reader::read_stream(&mut input, keep).map_err(|why| ULogError::new(format!("{name}: {why}")))
}

/// The 7 bytes every ULog file starts with (then a version byte and a 64-bit timestamp).
pub const ULOG_MAGIC: [u8; 7] = [b'U', b'L', b'o', b'g', 0x01, 0x12, 0x35];
