//! PX4 ULog input (std only, feature `tool`).
//!
//! A ULog file is read with PX4's own parser, the [`px4_ulog`] crate (formats with nested types and
//! padding, multi-instance topics, parameters, info messages, appended data and truncated logs);
//! this module keeps the topics it is asked for as columns of `f64` ([`ULogData`]), converts them to
//! a spec recording ([`to_recording`], [`convert`]) in the spec's frames ([`frames`]), and builds a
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

pub use convert::{convert, to_recording, Clock, ConvertOptions, Converted, HeightReference, ImuSource, MotorSource};
pub use params::{
    nominal_model, nominal_model_with, NominalOptions, ASSUMED_ALPHA, ASSUMED_ARM, ASSUMED_MASS, PX4_DEFAULT_KM,
};

use px4_ulog::stream_parser::model::{Completeness, FlattenedFieldType, ParameterMessage};
use px4_ulog::stream_parser::{read_file_with_simple_callback, Message, SimpleCallbackResult};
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
    let path_str = path.to_str().ok_or_else(|| ULogError::new(format!("{name}: path is not valid UTF-8")))?;
    if !path.is_file() {
        return Err(ULogError::new(format!("{name}: no such file")));
    }
    check_magic(path, &name)?;
    let mut data = ULogData::default();
    // (topic, multi id) -> index into data.topics[topic]
    let mut slots: BTreeMap<(String, u8), usize> = BTreeMap::new();
    let mut callback = |m: &Message| {
        match m {
            Message::Data(d) => {
                let topic_name = d.flattened_format.message_name.as_str();
                if keep(topic_name) {
                    let multi = d.multi_id.value();
                    let instances = data.topics.entry(topic_name.to_string()).or_default();
                    let idx = *slots.entry((topic_name.to_string(), multi)).or_insert_with(|| {
                        instances.push(Topic {
                            name: topic_name.to_string(),
                            multi_id: multi,
                            fields: BTreeMap::new(),
                        });
                        instances.len() - 1
                    });
                    let topic = &mut instances[idx];
                    for f in &d.flattened_format.fields {
                        if let Some(v) = decode(&f.field_type, d.data, f.offset as usize) {
                            topic.fields.entry(f.flattened_field_name.clone()).or_default().push(v);
                        }
                    }
                }
            }
            Message::ParameterMessage(p) => {
                let (n, v, initial) = match p {
                    ParameterMessage::Float(n, v, stage) => (*n, *v as f64, is_definitions(stage)),
                    ParameterMessage::Int32(n, v, stage) => (*n, *v as f64, is_definitions(stage)),
                };
                if initial {
                    data.params.insert(n.to_string(), v);
                } else {
                    data.param_changes.push((n.to_string(), v));
                }
            }
            Message::InfoMessage(i) => {
                data.info.insert(i.key.to_string(), info_text(i.type_str, i.value));
            }
            Message::DropoutMessage(d) => {
                data.dropouts.0 += 1;
                data.dropouts.1 += d.duration_ms as f64;
            }
            _ => {}
        }
        SimpleCallbackResult::KeepReading
    };
    // PX4's parser can panic on a malformed record (found by fuzzing: a slice index past a short
    // message); that is a broken file, not a crash of the tool.
    let parsed = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        read_file_with_simple_callback(path_str, &mut callback)
    }))
    .map_err(|_| {
        ULogError::new(format!("{name}: not a readable ULog file: the parser failed on a malformed record"))
    })?;
    let completeness = parsed.map_err(|e| ULogError::new(format!("{name}: not a readable ULog file: {e}")))?;
    data.incomplete = match completeness {
        Completeness::Complete => None,
        Completeness::Truncated => Some("the file ends part-way through a record (a truncated log)".into()),
        Completeness::MalformedRecord(why) => Some(format!("a malformed record: {why}")),
    };
    // Multi-instance topics in multi-id order.
    for instances in data.topics.values_mut() {
        instances.sort_by_key(|t| t.multi_id);
    }
    Ok(data)
}

/// The 7 bytes every ULog file starts with (then a version byte and a 64-bit timestamp).
pub const ULOG_MAGIC: [u8; 7] = [b'U', b'L', b'o', b'g', 0x01, 0x12, 0x35];

/// The 16-byte ULog file header must be there and start with [`ULOG_MAGIC`].
fn check_magic(path: &Path, name: &str) -> Result<(), ULogError> {
    use std::io::Read as _;
    let mut head = Vec::with_capacity(16);
    std::fs::File::open(path)
        .and_then(|f| f.take(16).read_to_end(&mut head))
        .map_err(|e| ULogError::new(format!("{name}: cannot read: {e}")))?;
    if head.is_empty() {
        return Err(ULogError::new(format!(
            "{name}: the file is empty (0 bytes), not a PX4 ULog; was the copy complete?"
        )));
    }
    let n = head.len().min(ULOG_MAGIC.len());
    if head[..n] != ULOG_MAGIC[..n] {
        return Err(ULogError::new(format!(
            "{name}: not a PX4 ULog file: it does not start with the ULog magic bytes `ULog\\x01\\x12\\x35`"
        )));
    }
    if head.len() < 16 {
        return Err(ULogError::new(format!(
            "{name}: a truncated ULog: the 16-byte file header is cut after {} bytes",
            head.len()
        )));
    }
    Ok(())
}

fn is_definitions(stage: &px4_ulog::stream_parser::LogStage) -> bool {
    matches!(stage, px4_ulog::stream_parser::LogStage::Definitions)
}

/// One little-endian field value at `offset` of a data message, as `f64` (`None` for `char`).
fn decode(ty: &FlattenedFieldType, data: &[u8], offset: usize) -> Option<f64> {
    fn bytes<const N: usize>(data: &[u8], offset: usize) -> Option<[u8; N]> {
        data.get(offset..offset + N)?.try_into().ok()
    }
    Some(match ty {
        FlattenedFieldType::Int8 => i8::from_le_bytes(bytes(data, offset)?) as f64,
        FlattenedFieldType::UInt8 => u8::from_le_bytes(bytes(data, offset)?) as f64,
        FlattenedFieldType::Int16 => i16::from_le_bytes(bytes(data, offset)?) as f64,
        FlattenedFieldType::UInt16 => u16::from_le_bytes(bytes(data, offset)?) as f64,
        FlattenedFieldType::Int32 => i32::from_le_bytes(bytes(data, offset)?) as f64,
        FlattenedFieldType::UInt32 => u32::from_le_bytes(bytes(data, offset)?) as f64,
        FlattenedFieldType::Int64 => i64::from_le_bytes(bytes(data, offset)?) as f64,
        FlattenedFieldType::UInt64 => u64::from_le_bytes(bytes(data, offset)?) as f64,
        FlattenedFieldType::Float => f32::from_le_bytes(bytes(data, offset)?) as f64,
        FlattenedFieldType::Double => f64::from_le_bytes(bytes(data, offset)?),
        FlattenedFieldType::Bool => (*data.get(offset)? != 0) as u8 as f64,
        FlattenedFieldType::Char => return None,
    })
}

/// An info message's value as text: `char[n]` as a string, integers and floats in decimal, anything
/// else in hex.
fn info_text(type_str: &str, value: &[u8]) -> String {
    let ty = type_str.trim();
    let num = |n: usize| value.get(..n).map(|b| b.to_vec());
    match ty {
        t if t.starts_with("char") => String::from_utf8_lossy(value).trim_end_matches('\0').to_string(),
        "int32_t" | "uint32_t" | "float" => match num(4) {
            Some(b) => {
                let b: [u8; 4] = b.try_into().unwrap_or([0; 4]);
                match ty {
                    "int32_t" => i32::from_le_bytes(b).to_string(),
                    "uint32_t" => u32::from_le_bytes(b).to_string(),
                    _ => f32::from_le_bytes(b).to_string(),
                }
            }
            None => String::new(),
        },
        "int64_t" | "uint64_t" | "double" => match num(8) {
            Some(b) => {
                let b: [u8; 8] = b.try_into().unwrap_or([0; 8]);
                match ty {
                    "int64_t" => i64::from_le_bytes(b).to_string(),
                    "uint64_t" => u64::from_le_bytes(b).to_string(),
                    _ => f64::from_le_bytes(b).to_string(),
                }
            }
            None => String::new(),
        },
        _ => value.iter().map(|b| format!("{b:02x}")).collect(),
    }
}
