//! A streaming, bounds-checked reader of PX4 ULog files, after PX4's "ULog File Format"
//! specification (<https://docs.px4.io/main/en/dev_log/ulog_file_format.html>).
//!
//! A file is a 16-byte header (the magic [`ULOG_MAGIC`], a version byte, a 64-bit start time) and
//! then messages, each a 3-byte header (`u16` payload size, little-endian, and a type byte) and its
//! payload. The definitions section ('B' flag bits, 'F' formats, 'I' info, 'P' initial parameters,
//! 'Q' parameter defaults) ends at the first data-section message ('A' subscription, 'D' data,
//! 'L'/'C' log text, 'O' dropout, 'S' sync, 'R' unsubscription); 'P' there is a parameter change.
//!
//! What the reader guarantees, on any input: no panic; no allocation sized by a field of the file
//! beyond what the file itself holds (a message is at most 65535 bytes by its 16-bit size; a format
//! nests at most [`MAX_NESTING`] deep, without cycles, and flattens to at most one message's bytes);
//! each kept topic's columns have one entry per accepted data message. A file cut inside a message
//! keeps what came before it and says "truncated"; a malformed message in the data section keeps
//! what came before it and says "a malformed record: ..."; a malformed header or definitions section
//! refuses the file with what is wrong.

use super::{Topic, ULogData, ULOG_MAGIC};
use std::collections::{BTreeMap, HashMap};
use std::io::{self, Read};
use std::rc::Rc;

/// Deepest nesting of message types a format may use (PX4's own formats nest 2 deep).
pub const MAX_NESTING: usize = 8;
/// Longest topic or field name accepted in a format definition, bytes (PX4's are C identifiers of
/// at most a few dozen characters).
pub const MAX_NAME: usize = 255;
/// The largest payload a message can have (its size is a `u16`).
const MAX_PAYLOAD: usize = u16::MAX as usize;
/// Bound on the total length of the flattened field names of one format, bytes.
const MAX_FLAT_NAMES: usize = 1 << 22;

/// Why a file was refused as a whole (a bad header or definitions section, or an I/O error).
pub(crate) type Refusal = String;

/// Reads a ULog stream, keeping the topics for which `keep(name)` is true.
pub(crate) fn read_stream(input: &mut dyn Read, keep: &dyn Fn(&str) -> bool) -> Result<ULogData, Refusal> {
    check_header(input)?;
    let mut state = State::new(keep);
    let mut source = Source { input, at: HEADER_LEN, payload: vec![0u8; MAX_PAYLOAD] };
    loop {
        let at = source.at;
        let (ty, body) = match source.next_message(&mut state.appended)? {
            Next::Message(ty, body) => (ty, body),
            Next::End => break,
            Next::Cut(why) => {
                state.data.incomplete = Some(why);
                break;
            }
        };
        if let Err(why) = state.message(ty, body) {
            let why = format!("{why} (the {} record at byte {at})", record_kind(ty));
            if !state.in_data {
                return Err(format!("not a readable ULog file: {why}"));
            }
            state.data.incomplete = Some(format!("a malformed record: {why}"));
            break;
        }
    }
    Ok(state.finish())
}

/// Bytes in the file header.
const HEADER_LEN: u64 = 16;

/// The message stream of a file after its header, with its position.
struct Source<'r> {
    input: &'r mut dyn Read,
    /// Bytes of the file read so far.
    at: u64,
    /// Room for the largest payload.
    payload: Vec<u8>,
}

/// What [`Source::next_message`] found.
enum Next<'p> {
    /// A whole message: its type byte and payload.
    Message(u8, &'p [u8]),
    /// The clean end of the file, between two messages.
    End,
    /// The end of the file part-way through a message, or an appended-data offset that cannot be
    /// followed: why.
    Cut(String),
}

impl Source<'_> {
    /// The next message. `appended` are the offsets of the appended-data sections not reached yet
    /// (from the flag-bits message): a section ends where the next one starts, and a message cut
    /// by that boundary (the logger stopped part-way through it) is skipped, as PX4's readers do.
    fn next_message(&mut self, appended: &mut Vec<u64>) -> Result<Next<'_>, Refusal> {
        loop {
            let boundary = appended.first().copied();
            if let Some(b) = boundary.filter(|&b| b < self.at + 3) {
                if let Some(cut) = self.skip_to(b)? {
                    return Ok(cut);
                }
                appended.remove(0);
                continue;
            }
            let mut head = [0u8; 3];
            match read_full(self.input, &mut head)? {
                0 => return Ok(Next::End),
                3 => {}
                _ => return Ok(Next::Cut(TRUNCATED.into())),
            }
            self.at += 3;
            let size = usize::from(u16::from_le_bytes([head[0], head[1]]));
            if let Some(b) = boundary.filter(|&b| self.at + size as u64 > b) {
                if let Some(cut) = self.skip_to(b)? {
                    return Ok(cut);
                }
                appended.remove(0);
                continue;
            }
            let Some(body) = self.payload.get_mut(..size) else { return Ok(Next::Cut(TRUNCATED.into())) };
            let n = read_full(self.input, body)?;
            self.at += n as u64;
            if n < size {
                return Ok(Next::Cut(TRUNCATED.into()));
            }
            return Ok(Next::Message(head[2], body));
        }
    }

    /// Reads and drops the bytes up to the appended-data section at byte `b`; why not, if it cannot.
    fn skip_to(&mut self, b: u64) -> Result<Option<Next<'static>>, Refusal> {
        let Some(n) = b.checked_sub(self.at) else {
            return Ok(Some(Next::Cut(format!(
                "a malformed flag-bits record: its appended-data offset {b} lies before byte {}, already read",
                self.at
            ))));
        };
        let skipped =
            io::copy(&mut (&mut *self.input).take(n), &mut io::sink()).map_err(|e| format!("cannot read: {e}"))?;
        self.at += skipped;
        if skipped < n {
            return Ok(Some(Next::Cut(format!("the file ends before its appended data at byte {b}"))));
        }
        Ok(None)
    }
}

const TRUNCATED: &str = "the file ends part-way through a record (a truncated log)";

/// The 16-byte file header: [`ULOG_MAGIC`], version, start time.
fn check_header(input: &mut dyn Read) -> Result<(), Refusal> {
    let mut head = [0u8; 16];
    let n = read_full(input, &mut head)?;
    if n == 0 {
        return Err("the file is empty (0 bytes), not a PX4 ULog; was the copy complete?".into());
    }
    let m = n.min(ULOG_MAGIC.len());
    if head.get(..m) != ULOG_MAGIC.get(..m) {
        return Err("not a PX4 ULog file: it does not start with the ULog magic bytes `ULog\\x01\\x12\\x35`".into());
    }
    if n < head.len() {
        return Err(format!("a truncated ULog: the 16-byte file header is cut after {n} bytes"));
    }
    Ok(())
}

/// Fills `buf` as far as the input goes; the number of bytes read (less than `buf.len()` only at
/// the end of the input).
fn read_full(input: &mut dyn Read, buf: &mut [u8]) -> Result<usize, Refusal> {
    let mut n = 0;
    while let Some(rest) = buf.get_mut(n..).filter(|r| !r.is_empty()) {
        match input.read(rest) {
            Ok(0) => break,
            Ok(k) => n += k,
            Err(e) if e.kind() == io::ErrorKind::Interrupted => {}
            Err(e) => return Err(format!("cannot read: {e}")),
        }
    }
    Ok(n)
}

fn record_kind(ty: u8) -> String {
    if ty.is_ascii_graphic() {
        format!("'{}'", ty as char)
    } else {
        format!("type-0x{ty:02x}")
    }
}

// ---- formats ------------------------------------------------------------------------------------

/// A ULog base type.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Base {
    I8,
    U8,
    I16,
    U16,
    I32,
    U32,
    I64,
    U64,
    F32,
    F64,
    Bool,
    Char,
}

impl Base {
    fn parse(name: &str) -> Option<Base> {
        Some(match name {
            "int8_t" => Base::I8,
            "uint8_t" => Base::U8,
            "int16_t" => Base::I16,
            "uint16_t" => Base::U16,
            "int32_t" => Base::I32,
            "uint32_t" => Base::U32,
            "int64_t" => Base::I64,
            "uint64_t" => Base::U64,
            "float" => Base::F32,
            "double" => Base::F64,
            "bool" => Base::Bool,
            "char" => Base::Char,
            _ => return None,
        })
    }

    fn size(self) -> usize {
        match self {
            Base::I8 | Base::U8 | Base::Bool | Base::Char => 1,
            Base::I16 | Base::U16 => 2,
            Base::I32 | Base::U32 | Base::F32 => 4,
            Base::I64 | Base::U64 | Base::F64 => 8,
        }
    }

    /// The little-endian value at `at` of `data` as `f64` (`None` past the end).
    fn decode(self, data: &[u8], at: usize) -> Option<f64> {
        fn le<const N: usize>(data: &[u8], at: usize) -> Option<[u8; N]> {
            data.get(at..at.checked_add(N)?)?.try_into().ok()
        }
        Some(match self {
            Base::I8 => i8::from_le_bytes(le(data, at)?) as f64,
            Base::U8 | Base::Char => u8::from_le_bytes(le(data, at)?) as f64,
            Base::I16 => i16::from_le_bytes(le(data, at)?) as f64,
            Base::U16 => u16::from_le_bytes(le(data, at)?) as f64,
            Base::I32 => i32::from_le_bytes(le(data, at)?) as f64,
            Base::U32 => u32::from_le_bytes(le(data, at)?) as f64,
            Base::I64 => i64::from_le_bytes(le(data, at)?) as f64,
            Base::U64 => u64::from_le_bytes(le(data, at)?) as f64,
            Base::F32 => f32::from_le_bytes(le(data, at)?) as f64,
            Base::F64 => f64::from_le_bytes(le(data, at)?),
            Base::Bool => (*data.get(at)? != 0) as u8 as f64,
        })
    }
}

/// The type of one field of a format: a base type or another format (nested message).
#[derive(Clone, Debug, PartialEq)]
enum FieldType {
    Base(Base),
    Nested(String),
}

/// One field of an 'F' format definition: `type name` or `type[count] name`.
#[derive(Clone, Debug, PartialEq)]
struct FieldDef {
    name: String,
    ty: FieldType,
    /// Array length; `None` for a scalar.
    count: Option<usize>,
}

impl FieldDef {
    fn is_padding(&self) -> bool {
        self.name.starts_with("_padding")
    }

    fn copies(&self) -> usize {
        self.count.unwrap_or(1)
    }
}

/// A C-identifier-like name of bounded length (topic, field or nested type).
fn is_name(s: &str) -> bool {
    !s.is_empty() && s.len() <= MAX_NAME && s.bytes().all(|b| b.is_ascii_alphanumeric() || b == b'_')
}

/// Parses an 'F' payload `name:type field;type[n] field;...`.
fn parse_format(body: &[u8]) -> Result<(String, Vec<FieldDef>), String> {
    let text = std::str::from_utf8(body).map_err(|_| "a format definition that is not UTF-8 text".to_string())?;
    let (name, fields) =
        text.split_once(':').ok_or_else(|| format!("a format definition without `:`: `{}`", clip(text)))?;
    if !is_name(name) {
        return Err(format!("a format definition with the invalid message name `{}`", clip(name)));
    }
    let mut defs: Vec<FieldDef> = Vec::new();
    for item in fields.split(';').filter(|s| !s.is_empty()) {
        let def = parse_field(item).map_err(|why| format!("format `{name}`: {why}"))?;
        if defs.iter().any(|d| d.name == def.name) {
            return Err(format!("format `{name}`: the field `{}` is defined twice", def.name));
        }
        defs.push(def);
    }
    Ok((name.to_string(), defs))
}

/// Parses one `type name` / `type[n] name` item of a format.
fn parse_field(item: &str) -> Result<FieldDef, String> {
    let (ty, name) = item.split_once(' ').ok_or_else(|| format!("the field `{}` is not `type name`", clip(item)))?;
    if !is_name(name) {
        return Err(format!("the invalid field name `{}`", clip(name)));
    }
    let (base, count) = match ty.split_once('[') {
        None => (ty, None),
        Some((base, rest)) => {
            let n = rest
                .strip_suffix(']')
                .and_then(|n| n.parse::<usize>().ok())
                .ok_or_else(|| format!("field `{name}`: the array type `{}` is not `type[length]`", clip(ty)))?;
            if n > MAX_PAYLOAD {
                return Err(format!(
                    "field `{name}`: the array length {n} is larger than a ULog message can hold ({MAX_PAYLOAD} bytes)"
                ));
            }
            (base, Some(n))
        }
    };
    let ty = match Base::parse(base) {
        Some(b) => FieldType::Base(b),
        None if is_name(base) => FieldType::Nested(base.to_string()),
        None => return Err(format!("field `{name}`: the invalid type name `{}`", clip(base))),
    };
    Ok(FieldDef { name: name.to_string(), ty, count })
}

/// The first 64 characters of a piece of the file quoted in an error.
fn clip(s: &str) -> String {
    let mut c: String = s.chars().take(64).collect();
    if c.len() < s.len() {
        c.push('…');
    }
    c
}

/// The formats of a log and their sizes.
#[derive(Default)]
struct Formats {
    defs: BTreeMap<String, Vec<FieldDef>>,
    /// Byte size of each checked format as a nested type (all fields, padding included).
    nested_size: HashMap<String, usize>,
    /// Nesting depth of each checked format: 1 for base-type fields only, else 1 + the deepest
    /// type it uses.
    depth: HashMap<String, usize>,
}

impl Formats {
    /// Checks a format (its types known, no cycle, at most [`MAX_NESTING`] deep, at most one
    /// message large) and records its size and depth and those of the types it uses.
    fn check(&mut self, name: &str, stack: &mut Vec<String>) -> Result<usize, String> {
        if let Some(&s) = self.nested_size.get(name) {
            return Ok(s);
        }
        if stack.iter().any(|s| s == name) {
            return Err(format!("the format `{name}` contains itself ({} → {name})", stack.join(" → ")));
        }
        if stack.len() >= MAX_NESTING {
            return Err(format!(
                "the format `{}` nests types more than {MAX_NESTING} deep ({} → {name})",
                stack.first().map_or(name, String::as_str),
                stack.join(" → ")
            ));
        }
        let fields = self.defs.get(name).cloned().unwrap_or_default();
        stack.push(name.to_string());
        let (mut total, mut depth) = (0usize, 1usize);
        for f in &fields {
            let one = match &f.ty {
                FieldType::Base(b) => b.size(),
                FieldType::Nested(n) if self.defs.contains_key(n) => {
                    let size = self.check(n, stack)?;
                    depth = depth.max(1 + self.depth.get(n).copied().unwrap_or(MAX_NESTING));
                    size
                }
                FieldType::Nested(n) => {
                    return Err(format!(
                        "format `{name}`: the field `{}` has the unknown type `{n}` (neither a ULog base type nor a format defined in the log)",
                        f.name
                    ))
                }
            };
            if depth > MAX_NESTING {
                return Err(format!(
                    "the format `{name}` nests types more than {MAX_NESTING} deep (through `{}`)",
                    f.name
                ));
            }
            total = one.checked_mul(f.copies()).and_then(|s| total.checked_add(s)).unwrap_or(usize::MAX);
            if total > MAX_PAYLOAD {
                return Err(format!(
                    "the format `{name}` is larger than a ULog message can hold ({MAX_PAYLOAD} bytes)"
                ));
            }
        }
        stack.pop();
        self.nested_size.insert(name.to_string(), total);
        self.depth.insert(name.to_string(), depth);
        Ok(total)
    }

    /// Payload size of a data message of topic `name`: the message id, then the format without a
    /// trailing padding field (PX4 does not write it).
    fn message_size(&self, name: &str) -> Option<usize> {
        let fields = self.defs.get(name)?;
        let mut size = *self.nested_size.get(name)?;
        if let Some(last) = fields.last().filter(|f| f.is_padding()) {
            size = size.checked_sub(self.field_size(last)?)?;
        }
        Some(2 + size)
    }

    fn field_size(&self, f: &FieldDef) -> Option<usize> {
        let one = match &f.ty {
            FieldType::Base(b) => b.size(),
            FieldType::Nested(n) => *self.nested_size.get(n)?,
        };
        Some(one * f.copies())
    }

    /// The flattened fields of a checked top-level format: `timestamp`, `gyro_rad[0]`,
    /// `esc[3].esc_rpm`, ... at their byte offsets in a data message; padding and `char` fields
    /// left out.
    fn flatten(&self, name: &str) -> Result<Decoder, String> {
        let mut out = Decoder::default();
        let mut budget = MAX_FLAT_NAMES;
        self.flatten_into(name, "", 2, true, &mut out, &mut budget, 0)?;
        Ok(out)
    }

    #[allow(clippy::too_many_arguments)]
    fn flatten_into(
        &self,
        name: &str,
        prefix: &str,
        mut at: usize,
        top: bool,
        out: &mut Decoder,
        budget: &mut usize,
        depth: usize,
    ) -> Result<usize, String> {
        let fields = self.defs.get(name).ok_or_else(|| format!("no format `{name}`"))?;
        if depth > MAX_NESTING {
            return Err(format!("the format `{name}` nests too deep"));
        }
        for (i, f) in fields.iter().enumerate() {
            let size = self.field_size(f).ok_or_else(|| format!("the format `{name}` was not checked"))?;
            if f.is_padding() && top && i + 1 == fields.len() {
                break;
            }
            // Padding and text take their bytes and give no column.
            if f.is_padding() || f.ty == FieldType::Base(Base::Char) {
                at += size;
                continue;
            }
            for k in 0..f.copies() {
                let leaf = match f.count {
                    Some(_) => format!("{prefix}{}[{k}]", f.name),
                    None => format!("{prefix}{}", f.name),
                };
                match &f.ty {
                    FieldType::Base(b) => {
                        *budget = budget
                            .checked_sub(leaf.len())
                            .ok_or_else(|| format!("the format `{name}` flattens to too many field names"))?;
                        out.fields.push((*b, at));
                        out.names.push(leaf);
                        at += b.size();
                    }
                    // A type without bytes has no fields; skipping it keeps `x[65535]` of it cheap.
                    FieldType::Nested(_) if size == 0 => break,
                    FieldType::Nested(n) => {
                        at = self.flatten_into(n, &format!("{leaf}."), at, false, out, budget, depth + 1)?;
                    }
                }
            }
        }
        Ok(at)
    }
}

/// How to decode the kept fields of one topic's data messages.
#[derive(Debug, Default)]
struct Decoder {
    /// (type, byte offset in the data message payload), in format order.
    fields: Vec<(Base, usize)>,
    /// The flattened name of each field.
    names: Vec<String>,
}

// ---- the message stream -------------------------------------------------------------------------

/// One subscription ('A'): msg_id → topic.
struct Subscription {
    name: Rc<str>,
    /// Payload size of its data messages.
    size: usize,
    /// Index into `State::columns` when the topic is kept.
    kept: Option<usize>,
}

/// The columns of one kept topic instance.
struct Columns {
    name: Rc<str>,
    multi_id: u8,
    decoder: Rc<Decoder>,
    values: Vec<Vec<f64>>,
    messages: usize,
}

struct State<'k> {
    keep: &'k dyn Fn(&str) -> bool,
    data: ULogData,
    formats: Formats,
    in_data: bool,
    messages_seen: bool,
    /// Offsets of the appended-data sections not reached yet, in file order.
    appended: Vec<u64>,
    subscriptions: Vec<Option<Subscription>>,
    decoders: HashMap<Rc<str>, Rc<Decoder>>,
    instances: HashMap<(Rc<str>, u8), usize>,
    columns: Vec<Columns>,
}

impl<'k> State<'k> {
    fn new(keep: &'k dyn Fn(&str) -> bool) -> Self {
        State {
            keep,
            data: ULogData::default(),
            formats: Formats::default(),
            in_data: false,
            messages_seen: false,
            appended: Vec::new(),
            subscriptions: Vec::new(),
            decoders: HashMap::new(),
            instances: HashMap::new(),
            columns: Vec::new(),
        }
    }

    /// Handles one message; an error is what is malformed about it.
    fn message(&mut self, ty: u8, body: &[u8]) -> Result<(), String> {
        let first = !std::mem::replace(&mut self.messages_seen, true);
        match ty {
            b'B' => {
                self.appended = flag_bits(body, first)?;
                Ok(())
            }
            b'F' => self.format(body),
            b'I' => self.info(body),
            b'P' => self.parameter(body),
            b'A' => self.subscribe(body),
            b'R' => self.unsubscribe(body),
            b'D' => self.data_message(body),
            b'O' => {
                self.enter_data()?;
                let ms = le_u16(body, 0).ok_or("a dropout record shorter than 2 bytes")?;
                self.data.dropouts.0 += 1;
                self.data.dropouts.1 += f64::from(ms);
                Ok(())
            }
            b'L' | b'C' | b'S' => self.enter_data(),
            // 'M' multi-part info, 'Q' parameter defaults and message types this reader does not
            // know are skipped, as the specification asks of readers.
            _ => Ok(()),
        }
    }

    /// The first data-section message: the formats are checked once, all of them.
    fn enter_data(&mut self) -> Result<(), String> {
        if !self.in_data {
            let names: Vec<String> = self.formats.defs.keys().cloned().collect();
            for n in &names {
                self.formats.check(n, &mut Vec::new())?;
            }
            self.in_data = true;
        }
        Ok(())
    }

    fn format(&mut self, body: &[u8]) -> Result<(), String> {
        let (name, fields) = parse_format(body)?;
        if self.formats.defs.contains_key(&name) {
            return Err(format!("the format `{name}` is defined twice"));
        }
        self.formats.defs.insert(name.clone(), fields);
        if self.in_data {
            self.formats.check(&name, &mut Vec::new())?;
        }
        Ok(())
    }

    fn info(&mut self, body: &[u8]) -> Result<(), String> {
        let (key, value) = key_and_value(body, "an info record")?;
        let (ty, key) = key.split_once(' ').unwrap_or(("", key));
        self.data.info.insert(key.to_string(), info_text(ty, value));
        Ok(())
    }

    fn parameter(&mut self, body: &[u8]) -> Result<(), String> {
        let (key, value) = key_and_value(body, "a parameter record")?;
        let value: [u8; 4] = value
            .try_into()
            .map_err(|_| format!("the parameter `{}` has a {}-byte value (4 expected)", clip(key), value.len()))?;
        let v = match key.split_once(' ') {
            Some(("int32_t", n)) if is_name(n) => (n, f64::from(i32::from_le_bytes(value))),
            Some(("float", n)) if is_name(n) => (n, f64::from(f32::from_le_bytes(value))),
            _ => return Err(format!("the parameter key `{}` is not `int32_t NAME` or `float NAME`", clip(key))),
        };
        if self.in_data {
            self.data.param_changes.push((v.0.to_string(), v.1));
        } else {
            self.data.params.insert(v.0.to_string(), v.1);
        }
        Ok(())
    }

    fn subscribe(&mut self, body: &[u8]) -> Result<(), String> {
        self.enter_data()?;
        let (multi_id, msg_id) = match (body.first(), le_u16(body, 1)) {
            (Some(&m), Some(id)) => (m, id),
            _ => return Err("a subscription record shorter than 3 bytes".into()),
        };
        let name = body.get(3..).and_then(|n| std::str::from_utf8(n).ok()).filter(|n| is_name(n));
        let name = name.ok_or("a subscription to a message name that is not a name")?;
        let size = self.formats.message_size(name).ok_or_else(|| {
            format!("a subscription (msg_id {msg_id}) to `{}`, which has no format definition", clip(name))
        })?;
        let slot = usize::from(msg_id);
        if self.subscriptions.len() <= slot {
            self.subscriptions.resize_with(slot + 1, || None);
        }
        if self.subscriptions.get(slot).is_some_and(Option::is_some) {
            return Err(format!("msg_id {msg_id} is subscribed twice without an unsubscription"));
        }
        let name: Rc<str> = Rc::from(name);
        let kept = if (self.keep)(&name) { Some(self.instance(&name, multi_id)?) } else { None };
        if let Some(s) = self.subscriptions.get_mut(slot) {
            *s = Some(Subscription { name, size, kept });
        }
        Ok(())
    }

    /// The columns of one kept topic instance, made on its first subscription.
    fn instance(&mut self, name: &Rc<str>, multi_id: u8) -> Result<usize, String> {
        if let Some(&i) = self.instances.get(&(name.clone(), multi_id)) {
            return Ok(i);
        }
        let decoder = match self.decoders.get(name) {
            Some(d) => d.clone(),
            None => {
                let d = Rc::new(self.formats.flatten(name)?);
                self.decoders.insert(name.clone(), d.clone());
                d
            }
        };
        let values = vec![Vec::new(); decoder.fields.len()];
        self.columns.push(Columns { name: name.clone(), multi_id, decoder, values, messages: 0 });
        self.instances.insert((name.clone(), multi_id), self.columns.len() - 1);
        Ok(self.columns.len() - 1)
    }

    fn unsubscribe(&mut self, body: &[u8]) -> Result<(), String> {
        self.enter_data()?;
        let msg_id = le_u16(body, 0).ok_or("an unsubscription record shorter than 2 bytes")?;
        if let Some(s) = self.subscriptions.get_mut(usize::from(msg_id)) {
            *s = None;
        }
        Ok(())
    }

    fn data_message(&mut self, body: &[u8]) -> Result<(), String> {
        let msg_id = le_u16(body, 0).ok_or("a data record shorter than 2 bytes")?;
        let sub = self
            .subscriptions
            .get(usize::from(msg_id))
            .and_then(Option::as_ref)
            .ok_or_else(|| format!("a data record for msg_id {msg_id}, which no subscription record defined"))?;
        if body.len() != sub.size {
            return Err(format!(
                "a data record of `{}` (msg_id {msg_id}) of {} bytes; its format has {}",
                sub.name,
                body.len(),
                sub.size
            ));
        }
        if let Some(c) = sub.kept.and_then(|i| self.columns.get_mut(i)) {
            for (&(ty, at), column) in c.decoder.fields.iter().zip(&mut c.values) {
                // Every offset lies inside the record: its length equals its format's size.
                column.push(ty.decode(body, at).unwrap_or(f64::NAN));
            }
            c.messages += 1;
        }
        Ok(())
    }

    /// The kept topics as [`ULogData`] (instances in multi-id order).
    fn finish(mut self) -> ULogData {
        for c in self.columns.into_iter().filter(|c| c.messages > 0) {
            let fields = c
                .decoder
                .names
                .iter()
                .cloned()
                .zip(c.values.into_iter().map(|mut v| {
                    v.shrink_to_fit();
                    v
                }))
                .collect();
            let topic = Topic { name: c.name.to_string(), multi_id: c.multi_id, fields };
            self.data.topics.entry(topic.name.clone()).or_default().push(topic);
        }
        for instances in self.data.topics.values_mut() {
            instances.sort_by_key(|t| t.multi_id);
        }
        self.data
    }
}

/// 'B': must be the first message; refuses incompatibility flags other than "data appended" and
/// gives the offsets of the appended-data sections (the non-zero ones, which must increase).
fn flag_bits(body: &[u8], first: bool) -> Result<Vec<u64>, String> {
    if !first {
        return Err("a flag-bits record that is not the first record".into());
    }
    if body.len() < 40 {
        return Err(format!("a flag-bits record of {} bytes (40 expected)", body.len()));
    }
    const DATA_APPENDED: u8 = 1;
    for (i, &b) in body.iter().skip(8).take(8).enumerate() {
        let unknown = if i == 0 { b & !DATA_APPENDED } else { b };
        if unknown != 0 {
            return Err(format!(
                "the log sets incompatibility flag bits this reader does not know (byte {i}: 0x{unknown:02x}): it needs a newer ULog reader"
            ));
        }
    }
    let offsets: Vec<u64> = (0..3).filter_map(|k| le_u64(body, 16 + 8 * k)).filter(|&o| o != 0).collect();
    if offsets.windows(2).any(|w| w[1] <= w[0]) {
        return Err(format!("a flag-bits record whose appended-data offsets {offsets:?} do not increase"));
    }
    Ok(offsets)
}

/// `key_len: u8`, the key (UTF-8), then the value: the layout of 'I' and 'P'.
fn key_and_value<'b>(body: &'b [u8], what: &str) -> Result<(&'b str, &'b [u8]), String> {
    let len = usize::from(*body.first().ok_or_else(|| format!("{what} of 0 bytes"))?);
    let key = body.get(1..1 + len).ok_or_else(|| format!("{what} whose key ({len} bytes) runs past its end"))?;
    let key = std::str::from_utf8(key).map_err(|_| format!("{what} whose key is not UTF-8 text"))?;
    Ok((key, body.get(1 + len..).unwrap_or_default()))
}

fn le_u16(body: &[u8], at: usize) -> Option<u16> {
    Some(u16::from_le_bytes(body.get(at..at.checked_add(2)?)?.try_into().ok()?))
}

fn le_u64(body: &[u8], at: usize) -> Option<u64> {
    Some(u64::from_le_bytes(body.get(at..at.checked_add(8)?)?.try_into().ok()?))
}

/// An info message's value as text: `char[n]` as a string, integers and floats in decimal, anything
/// else in hex.
fn info_text(ty: &str, value: &[u8]) -> String {
    let ty = ty.trim();
    let base =
        Base::parse(ty).filter(|b| !matches!(b, Base::Char | Base::Bool | Base::I8 | Base::U8 | Base::I16 | Base::U16));
    match base {
        _ if ty.starts_with("char") => String::from_utf8_lossy(value).trim_end_matches('\0').to_string(),
        Some(b) => match b.decode(value, 0) {
            Some(v) if matches!(b, Base::F32) => (v as f32).to_string(),
            Some(v) if matches!(b, Base::F64) => v.to_string(),
            Some(_) => int_text(b, value),
            None => String::new(),
        },
        None => value.iter().map(|b| format!("{b:02x}")).collect(),
    }
}

/// A 32- or 64-bit integer in decimal, exactly (not through `f64`).
fn int_text(b: Base, value: &[u8]) -> String {
    let v4 = || value.get(..4).and_then(|v| <[u8; 4]>::try_from(v).ok()).unwrap_or_default();
    let v8 = || value.get(..8).and_then(|v| <[u8; 8]>::try_from(v).ok()).unwrap_or_default();
    match b {
        Base::I32 => i32::from_le_bytes(v4()).to_string(),
        Base::U32 => u32::from_le_bytes(v4()).to_string(),
        Base::I64 => i64::from_le_bytes(v8()).to_string(),
        _ => u64::from_le_bytes(v8()).to_string(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn header() -> Vec<u8> {
        let mut v = ULOG_MAGIC.to_vec();
        v.push(1);
        v.extend(123_456u64.to_le_bytes());
        v
    }

    fn msg(ty: u8, body: &[u8]) -> Vec<u8> {
        let mut v = u16::try_from(body.len()).unwrap().to_le_bytes().to_vec();
        v.push(ty);
        v.extend(body);
        v
    }

    /// A flag-bits record with the "data appended" flag and offset when `appended` is not 0.
    fn flags(appended: u64) -> Vec<u8> {
        let mut b = vec![0u8; 40];
        b[8] = u8::from(appended != 0);
        b[16..24].copy_from_slice(&appended.to_le_bytes());
        msg(b'B', &b)
    }

    fn format(text: &str) -> Vec<u8> {
        msg(b'F', text.as_bytes())
    }

    fn subscribe(multi_id: u8, msg_id: u16, name: &str) -> Vec<u8> {
        let mut b = vec![multi_id];
        b.extend(msg_id.to_le_bytes());
        b.extend(name.as_bytes());
        msg(b'A', &b)
    }

    fn data(msg_id: u16, fields: &[&[u8]]) -> Vec<u8> {
        let mut b = msg_id.to_le_bytes().to_vec();
        fields.iter().for_each(|f| b.extend(*f));
        msg(b'D', &b)
    }

    fn param(key: &str, value: f32) -> Vec<u8> {
        let mut b = vec![u8::try_from(key.len()).unwrap()];
        b.extend(key.as_bytes());
        b.extend(value.to_le_bytes());
        msg(b'P', &b)
    }

    fn read(parts: &[Vec<u8>]) -> Result<ULogData, Refusal> {
        let bytes = parts.concat();
        read_stream(&mut bytes.as_slice(), &|_| true)
    }

    /// A log of topic `t` (`uint64_t timestamp; float x`) with `n` messages, x = 0.5·k.
    fn simple(n: u64) -> Vec<Vec<u8>> {
        let mut parts =
            vec![header(), flags(0), format("t:uint64_t timestamp;float x;"), param("float MPC_THR_HOVER", 0.4)];
        parts.push(subscribe(0, 3, "t"));
        for k in 0..n {
            parts.push(data(3, &[&(1000 * k).to_le_bytes(), &(0.5 * k as f32).to_le_bytes()]));
        }
        parts
    }

    #[test]
    fn a_whole_log_reads_completely() {
        let log = read(&simple(4)).unwrap();
        assert_eq!(log.incomplete, None);
        let t = log.topic("t", 0).unwrap();
        assert_eq!(t.field("timestamp").unwrap(), [0.0, 1000.0, 2000.0, 3000.0]);
        assert_eq!(t.field("x").unwrap(), [0.0, 0.5, 1.0, 1.5]);
        assert_eq!(log.param("MPC_THR_HOVER"), Some(f64::from(0.4f32)));
    }

    #[test]
    fn a_truncated_file_keeps_the_messages_before_the_cut() {
        let bytes = simple(4).concat();
        for cut in [1, 5, 13] {
            let log = read_stream(&mut &bytes[..bytes.len() - cut], &|_| true).unwrap();
            assert!(log.incomplete.as_deref().is_some_and(|w| w.contains("truncated")), "{:?}", log.incomplete);
            assert_eq!(log.topic("t", 0).unwrap().field("x").unwrap(), [0.0, 0.5, 1.0]);
        }
        let e = read_stream(&mut &bytes[..9], &|_| true).unwrap_err();
        assert!(e.contains("header is cut after 9 bytes"), "{e}");
    }

    #[test]
    fn bad_magic_and_empty_input_are_refused() {
        let mut bytes = simple(1).concat();
        bytes[3] = b'G';
        let e = read_stream(&mut bytes.as_slice(), &|_| true).unwrap_err();
        assert!(e.contains("not a PX4 ULog file") && e.contains("magic"), "{e}");
        let e = read_stream(&mut &b""[..], &|_| true).unwrap_err();
        assert!(e.contains("empty (0 bytes)"), "{e}");
    }

    #[test]
    fn nested_formats_flatten_with_padding_and_arrays() {
        // `inner` is 8 bytes: a float, 2 uint8, 2 padding bytes (kept inside a nested type); the
        // trailing padding of `outer` is not logged.
        let parts = vec![
            header(),
            flags(0),
            format("inner:float a;uint8_t[2] b;uint8_t[2] _padding0;"),
            format("outer:uint64_t timestamp;char[3] name;inner[2] v;uint8_t[5] _padding0;"),
            subscribe(1, 0, "outer"),
            data(
                0,
                &[
                    &7u64.to_le_bytes(),
                    b"abc",
                    &1.5f32.to_le_bytes(),
                    &[3, 4, 0, 0],
                    &(-2.0f32).to_le_bytes(),
                    &[5, 6, 0, 0],
                ],
            ),
        ];
        let log = read(&parts).unwrap();
        assert_eq!(log.incomplete, None);
        let t = log.topic("outer", 1).unwrap();
        let names: Vec<&str> = t.fields.keys().map(String::as_str).collect();
        assert_eq!(names, ["timestamp", "v[0].a", "v[0].b[0]", "v[0].b[1]", "v[1].a", "v[1].b[0]", "v[1].b[1]"]);
        assert_eq!(t.field("v[1].a").unwrap(), [-2.0]);
        assert_eq!(t.field("v[1].b[1]").unwrap(), [6.0]);
        assert_eq!(t.field("v[0].b[0]").unwrap(), [3.0]);
    }

    #[test]
    fn a_format_naming_an_unknown_type_is_refused() {
        let e =
            read(&[header(), flags(0), format("t:uint64_t timestamp;vector3 v;"), subscribe(0, 0, "t")]).unwrap_err();
        assert!(e.contains("unknown type `vector3`") && e.contains("'A' record"), "{e}");
        let e = read(&[header(), flags(0), format("t:uint64_t timestamp;float[x] v;")]).unwrap_err();
        assert!(e.contains("not `type[length]`"), "{e}");
    }

    #[test]
    fn a_format_cycle_and_too_deep_nesting_are_refused() {
        let cycle = [format("a:uint8_t x;b y;"), format("b:uint8_t x;a y;")];
        let e = read(&[vec![header(), flags(0)], cycle.to_vec(), vec![subscribe(0, 0, "a")]].concat()).unwrap_err();
        assert!(e.contains("contains itself"), "{e}");
        let mut deep = vec![header(), flags(0), format("n0:uint8_t x;")];
        for k in 1..=MAX_NESTING + 1 {
            deep.push(format(&format!("n{k}:n{} inner;", k - 1)));
        }
        deep.push(subscribe(0, 0, "n1"));
        let e = read(&deep).unwrap_err();
        assert!(e.contains(&format!("more than {MAX_NESTING} deep")), "{e}");
        // A chain met from its top, MAX_NESTING + 1 deep (`a1` uses `a2` ... uses `a9`).
        let mut deep = vec![header(), flags(0), format("a9:uint8_t x;")];
        for k in 9 - MAX_NESTING..9 {
            deep.push(format(&format!("a{k}:a{} inner;", k + 1)));
        }
        deep.push(subscribe(0, 0, "a9"));
        let e = read(&deep).unwrap_err();
        assert!(e.contains(&format!("more than {MAX_NESTING} deep")), "{e}");
        // One level less is accepted.
        deep.retain(|m| m != &format(&format!("a{}:a{} inner;", 9 - MAX_NESTING, 10 - MAX_NESTING)));
        assert!(read(&deep).is_ok());
    }

    #[test]
    fn an_array_larger_than_a_message_is_refused() {
        let e = read(&[header(), flags(0), format("t:uint8_t[65536] x;")]).unwrap_err();
        assert!(e.contains("array length 65536") && e.contains("larger than a ULog message"), "{e}");
        // Each array fits, their sum (and a nested type's copies) does not.
        let e = read(&[header(), flags(0), format("t:double[9000] x;"), subscribe(0, 0, "t")]).unwrap_err();
        assert!(e.contains("the format `t` is larger than a ULog message"), "{e}");
        let parts = [header(), flags(0), format("i:uint8_t[60000] x;"), format("t:i[2] x;"), subscribe(0, 0, "t")];
        assert!(read(&parts).unwrap_err().contains("larger than a ULog message"));
    }

    #[test]
    fn a_message_shorter_than_its_format_ends_the_log_with_a_note() {
        let mut parts = simple(2);
        parts.push(data(3, &[&9u64.to_le_bytes(), &[1, 2]]));
        parts.extend(simple(2).split_off(5));
        let log = read(&parts).unwrap();
        let why = log.incomplete.as_deref().unwrap();
        assert!(why.contains("malformed record") && why.contains("of 12 bytes; its format has 14"), "{why}");
        assert_eq!(log.topic("t", 0).unwrap().field("x").unwrap(), [0.0, 0.5]);
    }

    #[test]
    fn unknown_message_types_are_skipped_and_data_without_subscription_is_malformed() {
        let mut parts = simple(1);
        parts.insert(4, msg(b'Z', b"a record type from a newer logger"));
        parts.push(msg(0x07, &[1, 2, 3]));
        parts.push(param("float MPC_THR_HOVER", 0.5));
        parts.push(data(9, &[&[0; 12]]));
        let log = read(&parts).unwrap();
        assert_eq!(log.param_changes, [("MPC_THR_HOVER".to_string(), 0.5)]);
        assert!(log.incomplete.as_deref().unwrap().contains("msg_id 9, which no subscription"), "{:?}", log.incomplete);
    }

    #[test]
    fn a_record_cut_by_the_appended_data_offset_is_skipped() {
        let mut parts = simple(2);
        let before: usize = parts.iter().map(Vec::len).sum();
        // The logger stopped 5 bytes into a data record; the appended section starts right after.
        let cut = data(3, &[&5u64.to_le_bytes(), &9.0f32.to_le_bytes()]);
        parts.push(cut[..5].to_vec());
        let appended = (before + 5) as u64;
        parts[1] = flags(appended);
        parts.push(param("float MPC_THR_HOVER", 0.6));
        parts.push(data(3, &[&5000u64.to_le_bytes(), &2.5f32.to_le_bytes()]));
        let log = read(&parts).unwrap();
        assert_eq!(log.incomplete, None);
        assert_eq!(log.topic("t", 0).unwrap().field("x").unwrap(), [0.0, 0.5, 2.5]);
        assert_eq!(log.param_changes.len(), 1);
        // An offset past the end of the file: the file is read to its end.
        let mut parts = simple(2);
        parts[1] = flags(1 << 40);
        assert_eq!(read(&parts).unwrap().topic("t", 0).unwrap().len(), 2);
    }

    #[test]
    fn info_values_read_as_text() {
        let info = |key: &str, value: &[u8]| {
            let mut b = vec![u8::try_from(key.len()).unwrap()];
            b.extend(key.as_bytes());
            b.extend(value);
            msg(b'I', &b)
        };
        let parts = vec![
            header(),
            flags(0),
            info("char[5] sys_name", b"PX4\0\0"),
            info("uint32_t ver_sw_release", &0x010c_00ffu32.to_le_bytes()),
            info("int64_t big", &(-(1i64 << 60)).to_le_bytes()),
            info("uint8_t[2] raw", &[0xab, 0x01]),
        ];
        let log = read(&parts).unwrap();
        assert_eq!(log.info["sys_name"], "PX4");
        assert_eq!(log.info["ver_sw_release"], 0x010c_00ffu32.to_string());
        assert_eq!(log.info["big"], (-(1i64 << 60)).to_string());
        assert_eq!(log.info["raw"], "ab01");
    }
}
