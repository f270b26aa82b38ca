//! PX4 ULog (docs.px4.io, ULog file format): a 16-byte header (`ULog\x01\x12\x35`, version,
//! start time in µs), then messages of a u16 size, a u8 type and the body. Read here: `B`
//! flag bits (a log with unknown incompatible flags is refused), `F` formats
//! (`name:type field;type[n] field;...`, nested formats by name, `_padding` fields skipped
//! but sized), `A` subscriptions (multi-instance ids), `R` unsubscriptions, `D` data
//! (packed, little-endian, each with its `timestamp` in µs), `O` dropouts (counted in a
//! warning). `I`, `M`, `P`, `Q`, `L`, `C` and `S` are skipped. PX4 leaves trailing padding
//! out of a data message, so a message may end inside its format's last padding.
//!
//! Series are `message/field` (`battery_status/current_a`), arrays `field[i]`, nested
//! types `esc_status/esc[0]/esc_current`; a second instance of a message is
//! `battery_status.01/...`. The top-level `timestamp` is the time, not a series; char
//! arrays (strings) are skipped.

use std::collections::HashMap;
use std::fmt::Write;

use super::rosmsg::MAX_ARRAY_LEAVES;
use super::{Bytes, Sink};

#[derive(Clone, Copy, Debug, PartialEq)]
enum Prim {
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

impl Prim {
    fn parse(name: &str) -> Option<Prim> {
        Some(match name {
            "int8_t" => Prim::I8,
            "uint8_t" => Prim::U8,
            "int16_t" => Prim::I16,
            "uint16_t" => Prim::U16,
            "int32_t" => Prim::I32,
            "uint32_t" => Prim::U32,
            "int64_t" => Prim::I64,
            "uint64_t" => Prim::U64,
            "float" => Prim::F32,
            "double" => Prim::F64,
            "bool" => Prim::Bool,
            "char" => Prim::Char,
            _ => return None,
        })
    }

    fn size(self) -> usize {
        match self {
            Prim::I8 | Prim::U8 | Prim::Bool | Prim::Char => 1,
            Prim::I16 | Prim::U16 => 2,
            Prim::I32 | Prim::U32 | Prim::F32 => 4,
            Prim::I64 | Prim::U64 | Prim::F64 => 8,
        }
    }

    fn read(self, b: &[u8]) -> f64 {
        let a = |n: usize| -> [u8; 8] {
            let mut out = [0u8; 8];
            out[..n].copy_from_slice(&b[..n]);
            out
        };
        match self {
            Prim::I8 => f64::from(b[0] as i8),
            Prim::U8 | Prim::Char => f64::from(b[0]),
            Prim::Bool => f64::from(u8::from(b[0] != 0)),
            Prim::I16 => f64::from(i16::from_le_bytes([b[0], b[1]])),
            Prim::U16 => f64::from(u16::from_le_bytes([b[0], b[1]])),
            Prim::I32 => f64::from(i32::from_le_bytes([b[0], b[1], b[2], b[3]])),
            Prim::U32 => f64::from(u32::from_le_bytes([b[0], b[1], b[2], b[3]])),
            Prim::F32 => f64::from(f32::from_le_bytes([b[0], b[1], b[2], b[3]])),
            Prim::I64 => i64::from_le_bytes(a(8)) as f64,
            Prim::U64 => u64::from_le_bytes(a(8)) as f64,
            Prim::F64 => f64::from_le_bytes(a(8)),
        }
    }
}

#[derive(Clone, Debug)]
enum FieldType {
    Prim(Prim),
    Nested(String),
}

#[derive(Clone, Debug)]
struct Field {
    name: String,
    ty: FieldType,
    count: Option<usize>,
}

impl Field {
    fn padding(&self) -> bool {
        self.name.starts_with("_padding")
    }
}

fn valid_name(name: &str) -> bool {
    !name.is_empty()
        && name.len() <= 100
        && name.chars().all(|c| c.is_ascii_alphanumeric() || c == '_')
}

/// `name:type field;type[n] field;...`
fn parse_format(text: &str) -> Result<(String, Vec<Field>), String> {
    let (name, rest) = text
        .split_once(':')
        .ok_or("a format message has no `name:`")?;
    if !valid_name(name) {
        return Err("a format message's name is not valid".into());
    }
    let mut fields = Vec::new();
    for part in rest.split(';') {
        let part = part.trim();
        if part.is_empty() {
            continue;
        }
        let (ty, fname) = part
            .split_once(' ')
            .ok_or_else(|| format!("format `{name}` has a field without a name"))?;
        let fname = fname.trim();
        let (base, count) = match ty.split_once('[') {
            Some((b, n)) => {
                let n = n
                    .strip_suffix(']')
                    .and_then(|n| n.parse::<usize>().ok())
                    .ok_or_else(|| format!("format `{name}` has a bad array size"))?;
                (b, Some(n))
            }
            None => (ty, None),
        };
        if !valid_name(fname) || !valid_name(base) {
            return Err(format!("format `{name}` has a field that is not valid"));
        }
        let ty = match Prim::parse(base) {
            Some(p) => FieldType::Prim(p),
            None => FieldType::Nested(base.to_string()),
        };
        fields.push(Field {
            name: fname.to_string(),
            ty,
            count,
        });
    }
    Ok((name.to_string(), fields))
}

struct Formats {
    fields: HashMap<String, Vec<Field>>,
    sizes: HashMap<String, usize>,
}

impl Formats {
    /// The packed size of a format, or why it has none (undefined, recursive, too big).
    fn size(&mut self, name: &str, depth: usize) -> Result<usize, String> {
        if let Some(&s) = self.sizes.get(name) {
            return Ok(s);
        }
        if depth > 16 {
            return Err(format!(
                "format `{name}` is nested too deeply (or contains itself)"
            ));
        }
        let fields = self
            .fields
            .get(name)
            .cloned()
            .ok_or_else(|| format!("format `{name}` is used but not defined"))?;
        let mut total = 0usize;
        for f in &fields {
            let one = match &f.ty {
                FieldType::Prim(p) => p.size(),
                FieldType::Nested(n) => self.size(n, depth + 1)?,
            };
            total = f
                .count
                .unwrap_or(1)
                .checked_mul(one)
                .and_then(|s| s.checked_add(total))
                .filter(|&s| s <= 1 << 16)
                .ok_or_else(|| format!("format `{name}` is larger than a message can be"))?;
        }
        self.sizes.insert(name.to_string(), total);
        Ok(total)
    }
}

struct Subscription {
    format: String,
    prefix: String,
    topic_index: usize,
    wanted: bool,
    timestamp_offset: usize,
}

struct Decoder<'f> {
    formats: &'f Formats,
    path: String,
    leaves: Vec<(String, f64)>,
}

impl Decoder<'_> {
    /// Walks `fields` over `data` from `pos`; returns the new position. At the top level a
    /// message may end inside trailing padding.
    fn walk(
        &mut self,
        fields: &[Field],
        data: &[u8],
        mut pos: usize,
        top: bool,
        emit: bool,
    ) -> Result<usize, String> {
        for (i, f) in fields.iter().enumerate() {
            let n = f.count.unwrap_or(1);
            let one = match &f.ty {
                FieldType::Prim(p) => p.size(),
                FieldType::Nested(name) => self.formats.sizes.get(name).copied().unwrap_or(0),
            };
            let size = n * one;
            if pos + size > data.len() {
                if top && fields[i..].iter().all(Field::padding) {
                    return Ok(data.len());
                }
                return Err(format!(
                    "a data message is shorter than its format (at field `{}`)",
                    f.name
                ));
            }
            let skip = f.padding()
                || (top && f.name == "timestamp")
                || matches!(f.ty, FieldType::Prim(Prim::Char));
            if skip || !emit {
                pos += size;
                continue;
            }
            let mark = self.path.len();
            if !self.path.is_empty() {
                self.path.push('/');
            }
            self.path.push_str(&f.name);
            let emit_items = n <= MAX_ARRAY_LEAVES;
            for k in 0..n {
                let m2 = self.path.len();
                if f.count.is_some() {
                    let _ = write!(self.path, "[{k}]");
                }
                match &f.ty {
                    FieldType::Prim(p) => {
                        if emit_items {
                            self.leaves.push((self.path.clone(), p.read(&data[pos..])));
                        }
                        pos += one;
                    }
                    FieldType::Nested(name) => {
                        let nested = self
                            .formats
                            .fields
                            .get(name)
                            .map(Vec::as_slice)
                            .unwrap_or(&[]);
                        pos = self.walk(nested, data, pos, false, emit_items)?;
                    }
                }
                self.path.truncate(m2);
            }
            self.path.truncate(mark);
        }
        Ok(pos)
    }
}

pub(crate) fn read(bytes: &[u8], sink: &mut Sink) -> Result<(), String> {
    let mut r = Bytes::new(bytes);
    r.skip(super::ULOG_MAGIC.len())
        .map_err(|_| "the file is shorter than its header")?;
    let _version = r
        .array::<1>()
        .map_err(|_| "the file is shorter than its header")?;
    let _start_us = r
        .array::<8>()
        .map_err(|_| "the file is shorter than its header")?;
    let mut formats = Formats {
        fields: HashMap::new(),
        sizes: HashMap::new(),
    };
    let mut subs: HashMap<u16, Subscription> = HashMap::new();
    let mut dropouts = 0u64;
    let mut dropout_ms = 0u64;
    let mut first = true;
    let mut decoder_path = String::new();
    let mut leaves = Vec::new();
    while !r.is_empty() {
        let at = r.pos();
        let head = match r.array::<3>() {
            Ok(h) => h,
            Err(_) => {
                cut(sink, at)?;
                break;
            }
        };
        let size = usize::from(u16::from_le_bytes([head[0], head[1]]));
        let kind = head[2];
        let Ok(body) = r.take(size) else {
            cut(sink, at)?;
            break;
        };
        let was_first = first;
        first = false;
        match kind {
            b'B' => {
                if !was_first {
                    continue;
                }
                if body.len() < 16 {
                    return Err("the flag bits message is too short".into());
                }
                let incompat = &body[8..16];
                if incompat[0] & !1 != 0 || incompat[1..].iter().any(|&b| b != 0) {
                    return Err(
                        "the log sets incompatible flag bits this reader does not know".into(),
                    );
                }
            }
            b'F' => {
                let text = std::str::from_utf8(body)
                    .map_err(|_| format!("the format message at byte {at} is not text"))?;
                let (name, fields) = parse_format(text)?;
                formats.sizes.clear();
                formats.fields.insert(name, fields);
            }
            b'A' => {
                if body.len() < 3 {
                    return Err(format!("the subscription at byte {at} is too short"));
                }
                let multi_id = body[0];
                let msg_id = u16::from_le_bytes([body[1], body[2]]);
                let name = String::from_utf8_lossy(&body[3..])
                    .trim_end_matches('\0')
                    .to_string();
                if !valid_name(&name) {
                    return Err(format!("the subscription at byte {at} has no valid name"));
                }
                let size = match formats.size(&name, 0) {
                    Ok(s) => s,
                    Err(m) => {
                        sink.warn(format!("message `{name}` is not read: {m}"));
                        continue;
                    }
                };
                let fields = &formats.fields[&name];
                let mut offset = None;
                let mut pos = 0;
                for f in fields {
                    let one = match &f.ty {
                        FieldType::Prim(p) => p.size(),
                        FieldType::Nested(n) => formats.sizes.get(n).copied().unwrap_or(0),
                    };
                    if f.name == "timestamp"
                        && f.count.is_none()
                        && matches!(f.ty, FieldType::Prim(Prim::U64))
                    {
                        offset = Some(pos);
                        break;
                    }
                    pos += one * f.count.unwrap_or(1);
                }
                let Some(timestamp_offset) = offset.filter(|o| o + 8 <= size) else {
                    sink.warn(format!(
                        "message `{name}` has no uint64_t timestamp; not read"
                    ));
                    continue;
                };
                let prefix = if multi_id == 0 {
                    name.clone()
                } else {
                    format!("{name}.{multi_id:02}")
                };
                let topic_index = sink.topic(&prefix, &name);
                let wanted = sink.wants_topic(&prefix);
                subs.insert(
                    msg_id,
                    Subscription {
                        format: name,
                        prefix,
                        topic_index,
                        wanted,
                        timestamp_offset,
                    },
                );
            }
            b'R' if body.len() >= 2 => {
                subs.remove(&u16::from_le_bytes([body[0], body[1]]));
            }
            b'D' => {
                if body.len() < 2 {
                    return Err(format!("the data message at byte {at} is too short"));
                }
                let msg_id = u16::from_le_bytes([body[0], body[1]]);
                let data = &body[2..];
                let Some(sub) = subs.get(&msg_id) else {
                    sink.warn("data of a message id that has no subscription was skipped");
                    continue;
                };
                let o = sub.timestamp_offset;
                let Some(ts) = data.get(o..o + 8) else {
                    sink.warn(format!(
                        "`{}`: a data message too short was skipped",
                        sub.prefix
                    ));
                    continue;
                };
                let us = u64::from_le_bytes(ts.try_into().unwrap_or_default());
                let t_ns = i64::try_from(us.saturating_mul(1000)).unwrap_or(i64::MAX);
                sink.message(sub.topic_index, t_ns);
                if !sub.wanted {
                    continue;
                }
                let mut dec = Decoder {
                    formats: &formats,
                    path: std::mem::take(&mut decoder_path),
                    leaves: std::mem::take(&mut leaves),
                };
                dec.path.clear();
                dec.leaves.clear();
                let fields = formats
                    .fields
                    .get(&sub.format)
                    .map(Vec::as_slice)
                    .unwrap_or(&[]);
                match dec.walk(fields, data, 0, true, true) {
                    Ok(_) => {
                        for (name, v) in &dec.leaves {
                            sink.push(&sub.prefix, name, t_ns, *v);
                        }
                    }
                    Err(m) => sink.warn(format!("`{}`: {m}; skipped", sub.prefix)),
                }
                decoder_path = dec.path;
                leaves = dec.leaves;
            }
            b'O' => {
                dropouts += 1;
                if body.len() >= 2 {
                    dropout_ms += u64::from(u16::from_le_bytes([body[0], body[1]]));
                }
            }
            _ => {}
        }
    }
    if dropouts > 0 {
        sink.warn(format!(
            "the logger dropped data {dropouts} times ({dropout_ms} ms in all)"
        ));
    }
    if formats.fields.is_empty() {
        return Err("the log defines no message formats".into());
    }
    Ok(())
}

/// The file ends inside a message: a warning once data was read, an error before.
fn cut(sink: &mut Sink, at: usize) -> Result<(), String> {
    if sink.messages() > 0 {
        sink.warn(format!(
            "the log ends inside a message at byte {at} (cut short while logging?); read up to there"
        ));
        Ok(())
    } else {
        Err(format!(
            "the file is cut short at byte {at}, before any data"
        ))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn formats_parse_and_size() {
        let (name, fields) =
            parse_format("esc_report:uint64_t timestamp;float esc_current;uint8_t[3] _padding0;")
                .unwrap();
        assert_eq!(name, "esc_report");
        assert_eq!(fields.len(), 3);
        let mut f = Formats {
            fields: HashMap::from([(name, fields)]),
            sizes: HashMap::new(),
        };
        assert_eq!(f.size("esc_report", 0).unwrap(), 15);
        f.fields.insert(
            "loop".into(),
            parse_format("loop:uint64_t timestamp;loop[2] again;")
                .unwrap()
                .1,
        );
        assert!(f.size("loop", 0).is_err());
        f.fields.insert(
            "big".into(),
            parse_format("big:uint64_t timestamp;double[100000000000] x;")
                .unwrap()
                .1,
        );
        assert!(f.size("big", 0).is_err());
        assert!(parse_format("bad name:int8_t x;").is_err());
    }
}
