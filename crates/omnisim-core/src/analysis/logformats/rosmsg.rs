//! ROS message definitions (`.msg` text, as a ROS 1 bag's connection or an MCAP schema
//! carries it) and the two wire formats that use them: ROS 1 serialisation (little-endian,
//! packed) and ROS 2 CDR (XCDR1 with its 4-byte encapsulation header, each primitive
//! aligned to its size from the end of that header).
//!
//! A definition is the main message's fields, then each nested type after a line of `=`
//! and a `MSG: pkg/Type` line. Fields are `type name` (a ROS 2 default value after the name
//! is ignored), constants `type NAME=value` are skipped, `Header` is `std_msgs/Header`, a
//! type without a package is looked up in the package of the message using it. Arrays are
//! `T[]` (a u32 count first), `T[N]` (no count) and ROS 2's bounded `T[<=N]` and
//! `string<=N`. `time` and `duration` (ROS 1) and `builtin_interfaces/Time`/`Duration`
//! (ROS 2) are one leaf each, in seconds.

use std::collections::HashMap;
use std::fmt::Write;

use super::Sink;

/// Arrays longer than this are not made into series (like PlotJuggler's maximum array
/// size); they are still read past.
pub(crate) const MAX_ARRAY_LEAVES: usize = 256;
const MAX_DEPTH: usize = 32;

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Dialect {
    Ros1,
    Ros2,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Prim {
    Bool,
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
    Str,
    WStr,
    /// ROS 1 `time`: u32 sec, u32 nsec.
    Time1,
    /// ROS 1 `duration`: i32 sec, i32 nsec.
    Dur1,
    /// ROS 2 `builtin_interfaces/Time` and `Duration`: i32 sec, u32 nanosec.
    Time2,
}

impl Prim {
    /// Bytes on the wire (0 for strings, whose size varies) and CDR alignment.
    fn size(self) -> usize {
        match self {
            Prim::Bool | Prim::I8 | Prim::U8 => 1,
            Prim::I16 | Prim::U16 => 2,
            Prim::I32 | Prim::U32 | Prim::F32 => 4,
            Prim::I64 | Prim::U64 | Prim::F64 => 8,
            Prim::Time1 | Prim::Dur1 | Prim::Time2 => 8,
            Prim::Str | Prim::WStr => 0,
        }
    }

    fn align(self) -> usize {
        match self {
            Prim::Time1 | Prim::Dur1 | Prim::Time2 | Prim::Str | Prim::WStr => 4,
            p => p.size(),
        }
    }

    fn min_size(self) -> usize {
        match self {
            Prim::Str | Prim::WStr => 4,
            p => p.size(),
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Ty {
    Prim(Prim),
    Msg(usize),
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Len {
    One,
    Fixed(usize),
    Var,
}

#[derive(Clone, Debug)]
struct Field {
    name: String,
    ty: Ty,
    len: Len,
    /// `uint8[]`, `byte[]`, `char[]`: bytes, not series.
    bytes: bool,
}

#[derive(Clone, Debug)]
struct Def {
    name: String,
    fields: Vec<Field>,
    /// The least bytes one value takes on the wire (alignment aside).
    min_size: usize,
}

/// A parsed definition, ready to decode messages of its root type.
#[derive(Clone, Debug)]
pub(crate) struct Schema {
    defs: Vec<Def>,
    root: usize,
    dialect: Dialect,
    joint_state: bool,
}

/// A type name as written: `pkg/Type`, `pkg/msg/Type` or `Type`; only word characters.
fn valid_type_name(name: &str) -> bool {
    !name.is_empty()
        && name.len() <= 200
        && name
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '/')
}

fn valid_field_name(name: &str) -> bool {
    !name.is_empty()
        && name.len() <= 100
        && name.chars().all(|c| c.is_ascii_alphanumeric() || c == '_')
}

fn primitive(name: &str, dialect: Dialect) -> Option<Prim> {
    Some(match name {
        "bool" => Prim::Bool,
        "int8" => Prim::I8,
        "byte" if dialect == Dialect::Ros1 => Prim::I8,
        "byte" | "char" | "uint8" | "octet" => Prim::U8,
        "int16" => Prim::I16,
        "uint16" => Prim::U16,
        "int32" => Prim::I32,
        "uint32" => Prim::U32,
        "int64" => Prim::I64,
        "uint64" => Prim::U64,
        "float32" => Prim::F32,
        "float64" => Prim::F64,
        "string" => Prim::Str,
        "wstring" => Prim::WStr,
        "time" if dialect == Dialect::Ros1 => Prim::Time1,
        "duration" if dialect == Dialect::Ros1 => Prim::Dur1,
        "builtin_interfaces/Time" | "builtin_interfaces/Duration" => Prim::Time2,
        _ => return None,
    })
}

struct RawField {
    type_name: String,
    name: String,
    len: Len,
    bytes: bool,
}

/// `float64[3]` → (`float64`, Fixed(3)); `string<=10` → `string`; `int32[<=5]` → Var.
fn split_type(token: &str) -> Result<(String, Len), String> {
    let (base, len) = match token.find('[') {
        None => (token, Len::One),
        Some(open) => {
            let inner = token[open + 1..].strip_suffix(']').ok_or_else(|| {
                format!(
                    "array type `{}` has no closing `]`",
                    super::clean(token, 60)
                )
            })?;
            let len = if inner.is_empty() || inner.starts_with("<=") {
                Len::Var
            } else {
                Len::Fixed(inner.parse().map_err(|_| {
                    format!("array size `{}` is not a number", super::clean(inner, 30))
                })?)
            };
            (&token[..open], len)
        }
    };
    let base = base.split("<=").next().unwrap_or(base);
    Ok((base.replace("/msg/", "/"), len))
}

fn parse_fields(lines: &[&str]) -> Result<Vec<RawField>, String> {
    let mut out = Vec::new();
    for line in lines {
        let line = line.trim();
        if line.is_empty() || line.starts_with('#') {
            continue;
        }
        let mut parts = line.splitn(2, char::is_whitespace);
        let type_token = parts.next().unwrap_or_default();
        let rest = parts.next().unwrap_or_default().trim_start();
        // A constant: `type NAME=value` (a string constant's value may hold '#').
        let hash = rest.find('#').unwrap_or(rest.len());
        if rest[..hash].contains('=') {
            continue;
        }
        let name = rest[..hash].split_whitespace().next().unwrap_or_default();
        if !valid_field_name(name) {
            return Err(format!(
                "field `{}` of type `{}` has no valid name",
                super::clean(name, 40),
                super::clean(type_token, 40)
            ));
        }
        let (type_name, len) = split_type(type_token)?;
        if !valid_type_name(&type_name) {
            return Err(format!("field `{name}` has no valid type"));
        }
        let bytes = len != Len::One && matches!(type_name.as_str(), "uint8" | "byte" | "char");
        out.push(RawField {
            type_name,
            name: name.to_string(),
            len,
            bytes,
        });
    }
    Ok(out)
}

fn builtin(name: &str, dialect: Dialect) -> Option<&'static str> {
    match (name, dialect) {
        ("std_msgs/Header", Dialect::Ros1) => Some("uint32 seq\ntime stamp\nstring frame_id\n"),
        ("std_msgs/Header", Dialect::Ros2) => {
            Some("builtin_interfaces/Time stamp\nstring frame_id\n")
        }
        _ => None,
    }
}

impl Schema {
    /// Parses `text`, the definition of `root_type` and the types it uses.
    pub(crate) fn parse(root_type: &str, text: &str, dialect: Dialect) -> Result<Schema, String> {
        let root_type = root_type.trim().replace("/msg/", "/");
        if !valid_type_name(&root_type) {
            return Err("the message type name is not valid".into());
        }
        // Sections: the root, then `MSG: pkg/Type` after each line of '='.
        let mut sections: Vec<(String, Vec<&str>)> = vec![(root_type.clone(), Vec::new())];
        let mut expect_name = false;
        for line in text.lines() {
            let trimmed = line.trim();
            if trimmed.len() >= 3 && trimmed.chars().all(|c| c == '=') {
                expect_name = true;
                continue;
            }
            if expect_name {
                if trimmed.is_empty() || trimmed.starts_with('#') {
                    continue;
                }
                let name = trimmed
                    .strip_prefix("MSG:")
                    .ok_or("a nested type after a `===` line has no `MSG: pkg/Type` line")?
                    .trim()
                    .replace("/msg/", "/");
                if !valid_type_name(&name) {
                    return Err("a nested type's name is not valid".into());
                }
                sections.push((name, Vec::new()));
                expect_name = false;
                continue;
            }
            if let Some(last) = sections.last_mut() {
                last.1.push(line);
            }
        }
        let mut raw: Vec<(String, Vec<RawField>)> = Vec::new();
        let mut by_name: HashMap<String, usize> = HashMap::new();
        for (name, lines) in &sections {
            if by_name.contains_key(name) {
                continue;
            }
            by_name.insert(name.clone(), raw.len());
            raw.push((name.clone(), parse_fields(lines)?));
        }
        // Types used but not defined: the builtins.
        let mut i = 0;
        while i < raw.len() {
            let pkg = package(&raw[i].0).to_string();
            let used: Vec<String> = raw[i].1.iter().map(|f| f.type_name.clone()).collect();
            for t in used {
                if primitive(&t, dialect).is_some() {
                    continue;
                }
                let full = qualify(&t, &pkg);
                if !by_name.contains_key(&full)
                    && let Some(text) = builtin(&full, dialect)
                {
                    by_name.insert(full.clone(), raw.len());
                    raw.push((full, parse_fields(&text.lines().collect::<Vec<_>>())?));
                }
            }
            i += 1;
        }
        // Resolve.
        let mut defs = Vec::with_capacity(raw.len());
        for (name, fields) in &raw {
            let pkg = package(name);
            let mut out = Vec::with_capacity(fields.len());
            for f in fields {
                let ty = match primitive(&f.type_name, dialect) {
                    Some(p) => Ty::Prim(p),
                    None => {
                        let full = qualify(&f.type_name, pkg);
                        let idx = by_name.get(&full).copied().or_else(|| {
                            // A bare name from another package: unique by its short name.
                            let mut hits = raw.iter().enumerate().filter(|(_, (n, _))| {
                                n.rsplit('/').next() == Some(f.type_name.as_str())
                            });
                            match (hits.next(), hits.next()) {
                                (Some((i, _)), None) => Some(i),
                                _ => None,
                            }
                        });
                        match idx {
                            Some(i) => Ty::Msg(i),
                            None => {
                                return Err(format!(
                                    "type `{}` (field `{}` of `{}`) is not defined in the \
                                     message definition",
                                    super::clean(&full, 80),
                                    f.name,
                                    super::clean(name, 80)
                                ));
                            }
                        }
                    }
                };
                out.push(Field {
                    name: f.name.clone(),
                    ty,
                    len: f.len,
                    bytes: f.bytes,
                });
            }
            defs.push(Def {
                name: name.clone(),
                fields: out,
                min_size: 0,
            });
        }
        // No type may contain itself; then the least sizes, leaves first.
        let mut state = vec![0u8; defs.len()];
        let mut order = Vec::new();
        for i in 0..defs.len() {
            visit(&defs, i, &mut state, &mut order, 0)?;
        }
        for &i in &order {
            let mut size = 0usize;
            for f in &defs[i].fields {
                let one = match f.ty {
                    Ty::Prim(p) => p.min_size(),
                    Ty::Msg(m) => defs[m].min_size,
                };
                size = size.saturating_add(match f.len {
                    Len::One => one,
                    Len::Fixed(n) => one.saturating_mul(n),
                    Len::Var => 4,
                });
            }
            if defs[i].fields.is_empty() && dialect == Dialect::Ros2 {
                size = 1;
            }
            defs[i].min_size = size;
        }
        Ok(Schema {
            joint_state: root_type == "sensor_msgs/JointState",
            defs,
            root: 0,
            dialect,
        })
    }

    /// Decodes one message into `out` (cleared first).
    pub(crate) fn decode(&self, data: &[u8], out: &mut Leaves) -> Result<(), String> {
        out.clear();
        let mut dec = Decoder {
            schema: self,
            buf: data,
            pos: 0,
            origin: 0,
            cdr: self.dialect == Dialect::Ros2,
            big: false,
            max_align: 8,
            path: String::new(),
            out,
        };
        if dec.cdr {
            if data.len() < 4 {
                return Err("CDR message shorter than its 4-byte encapsulation header".into());
            }
            match (data[0], data[1]) {
                (0, 0) => dec.big = true,
                (0, 1) => {}
                (0, 6) => {
                    dec.big = true;
                    dec.max_align = 4;
                }
                (0, 7) => dec.max_align = 4,
                (a, b) => {
                    return Err(format!(
                        "CDR encapsulation {a:#04x} {b:#04x} is not supported (only plain CDR \
                         and final XCDR2)"
                    ));
                }
            }
            dec.pos = 4;
            dec.origin = 4;
        }
        dec.message(self.root, true, 0)
    }

    /// Decodes one message and gives its leaves to `sink` as series of `topic` at the
    /// message's time: its `header.stamp` when set, else `record_ns`. Returns that time.
    pub(crate) fn emit(
        &self,
        data: &[u8],
        leaves: &mut Leaves,
        sink: &mut Sink,
        topic: &str,
        record_ns: i64,
    ) -> Result<i64, String> {
        self.decode(data, leaves)?;
        let t = leaves.stamp_ns.filter(|&s| s > 0).unwrap_or(record_ns);
        for &(a, b, v) in &leaves.items {
            sink.push(topic, &leaves.names[a as usize..b as usize], t, v);
        }
        if self.joint_state && !leaves.joint_names.is_empty() {
            let mut alias = String::new();
            for &(a, b, v) in &leaves.items {
                let rel = &leaves.names[a as usize..b as usize];
                let Some((field, index)) = rel.strip_suffix(']').and_then(|r| r.split_once('['))
                else {
                    continue;
                };
                if !matches!(field, "position" | "velocity" | "effort") {
                    continue;
                }
                let Some(joint) = index
                    .parse::<usize>()
                    .ok()
                    .and_then(|i| leaves.joint_names.get(i))
                else {
                    continue;
                };
                if joint.is_empty() {
                    continue;
                }
                alias.clear();
                let _ = write!(alias, "{joint}/{field}");
                sink.push(topic, &alias, t, v);
            }
        }
        Ok(t)
    }
}

fn package(name: &str) -> &str {
    name.split('/').next().unwrap_or_default()
}

fn qualify(type_name: &str, pkg: &str) -> String {
    if type_name == "Header" {
        "std_msgs/Header".into()
    } else if type_name.contains('/') {
        type_name.to_string()
    } else {
        format!("{pkg}/{type_name}")
    }
}

fn visit(
    defs: &[Def],
    i: usize,
    state: &mut [u8],
    order: &mut Vec<usize>,
    depth: usize,
) -> Result<(), String> {
    match state[i] {
        2 => return Ok(()),
        1 => {
            return Err(format!(
                "type `{}` contains itself",
                super::clean(&defs[i].name, 80)
            ));
        }
        _ => {}
    }
    if depth > MAX_DEPTH {
        return Err("message types are nested too deeply".into());
    }
    state[i] = 1;
    for f in &defs[i].fields {
        if let Ty::Msg(m) = f.ty {
            visit(defs, m, state, order, depth + 1)?;
        }
    }
    state[i] = 2;
    order.push(i);
    Ok(())
}

/// One message's numeric leaves: relative paths in one string, and the values.
#[derive(Default)]
pub(crate) struct Leaves {
    pub(crate) names: String,
    pub(crate) items: Vec<(u32, u32, f64)>,
    /// The top-level `header.stamp`, ns.
    pub(crate) stamp_ns: Option<i64>,
    /// `sensor_msgs/JointState`'s `name` array.
    pub(crate) joint_names: Vec<String>,
}

impl Leaves {
    fn clear(&mut self) {
        self.names.clear();
        self.items.clear();
        self.stamp_ns = None;
        self.joint_names.clear();
    }
}

struct Decoder<'s, 'a, 'o> {
    schema: &'s Schema,
    buf: &'a [u8],
    pos: usize,
    origin: usize,
    cdr: bool,
    big: bool,
    max_align: usize,
    path: String,
    out: &'o mut Leaves,
}

impl Decoder<'_, '_, '_> {
    fn remaining(&self) -> usize {
        self.buf.len() - self.pos
    }

    fn align(&mut self, n: usize) -> Result<(), String> {
        if self.cdr {
            let n = n.min(self.max_align);
            if n > 1 {
                let rel = self.pos - self.origin;
                let pad = (n - rel % n) % n;
                self.take(pad)?;
            }
        }
        Ok(())
    }

    fn take(&mut self, n: usize) -> Result<&[u8], String> {
        if n > self.remaining() {
            return Err(format!(
                "message is shorter than its definition says (at field `{}`)",
                super::clean(&self.path, 80)
            ));
        }
        let s = &self.buf[self.pos..self.pos + n];
        self.pos += n;
        Ok(s)
    }

    fn bytes<const N: usize>(&mut self) -> Result<[u8; N], String> {
        let mut out = [0u8; N];
        out.copy_from_slice(self.take(N)?);
        if self.big {
            out.reverse();
        }
        Ok(out)
    }

    fn u32(&mut self) -> Result<u32, String> {
        Ok(u32::from_le_bytes(self.bytes()?))
    }

    fn leaf(&mut self, value: f64) {
        let a = self.out.names.len() as u32;
        self.out.names.push_str(&self.path);
        let b = self.out.names.len() as u32;
        self.out.items.push((a, b, value));
    }

    fn message(&mut self, def: usize, emit: bool, depth: usize) -> Result<(), String> {
        let schema = self.schema;
        let d = &schema.defs[def];
        if d.fields.is_empty() {
            if self.cdr {
                self.take(1)?;
            }
            return Ok(());
        }
        for f in &d.fields {
            let mark = self.path.len();
            if !self.path.is_empty() {
                self.path.push('/');
            }
            self.path.push_str(&f.name);
            let capture = depth == 0 && schema.joint_state && f.name == "name";
            self.field(f, emit, depth, capture)?;
            self.path.truncate(mark);
        }
        Ok(())
    }

    fn field(&mut self, f: &Field, emit: bool, depth: usize, capture: bool) -> Result<(), String> {
        let n = match f.len {
            Len::One => return self.value(f.ty, emit, depth, capture),
            Len::Fixed(n) => n,
            Len::Var => {
                self.align(4)?;
                self.u32()? as usize
            }
        };
        let (min, size, align) = match f.ty {
            Ty::Prim(p) => (p.min_size(), p.size(), p.align()),
            Ty::Msg(m) => (self.schema.defs[m].min_size, 0, 1),
        };
        if n.saturating_mul(min) > self.remaining() {
            return Err(format!(
                "array `{}` claims {n} elements, more than the message holds",
                super::clean(&self.path, 80)
            ));
        }
        if n == 0 || min == 0 {
            return Ok(());
        }
        let emit_items = emit && !f.bytes && n <= MAX_ARRAY_LEAVES;
        if size > 0 && !emit_items && !capture {
            // Fixed-size elements: one jump (CDR aligns the first, the rest follow).
            self.align(align)?;
            self.take(n * size)?;
            return Ok(());
        }
        for i in 0..n {
            let mark = self.path.len();
            let _ = write!(self.path, "[{i}]");
            self.value(f.ty, emit_items, depth, capture)?;
            self.path.truncate(mark);
        }
        Ok(())
    }

    fn value(&mut self, ty: Ty, emit: bool, depth: usize, capture: bool) -> Result<(), String> {
        let p = match ty {
            Ty::Msg(m) => {
                if depth >= MAX_DEPTH {
                    return Err("message nested too deeply".into());
                }
                return self.message(m, emit, depth + 1);
            }
            Ty::Prim(p) => p,
        };
        self.align(p.align())?;
        let v = match p {
            Prim::Bool => f64::from(u8::from(self.bytes::<1>()?[0] != 0)),
            Prim::I8 => f64::from(self.bytes::<1>()?[0] as i8),
            Prim::U8 => f64::from(self.bytes::<1>()?[0]),
            Prim::I16 => f64::from(i16::from_le_bytes(self.bytes()?)),
            Prim::U16 => f64::from(u16::from_le_bytes(self.bytes()?)),
            Prim::I32 => f64::from(i32::from_le_bytes(self.bytes()?)),
            Prim::U32 => f64::from(u32::from_le_bytes(self.bytes()?)),
            Prim::I64 => i64::from_le_bytes(self.bytes()?) as f64,
            Prim::U64 => u64::from_le_bytes(self.bytes()?) as f64,
            Prim::F32 => f64::from(f32::from_le_bytes(self.bytes()?)),
            Prim::F64 => f64::from_le_bytes(self.bytes()?),
            Prim::Str => {
                let len = self.u32()? as usize;
                let text = self.take(len)?;
                if capture {
                    let text = text.strip_suffix(&[0]).unwrap_or(text);
                    let name = super::clean(&String::from_utf8_lossy(text), 80);
                    self.out.joint_names.push(name);
                }
                return Ok(());
            }
            Prim::WStr => {
                return Err(format!(
                    "wstring field `{}` is not supported",
                    super::clean(&self.path, 80)
                ));
            }
            Prim::Time1 | Prim::Dur1 | Prim::Time2 => {
                let sec_bits: [u8; 4] = self.bytes()?;
                let nsec_bits: [u8; 4] = self.bytes()?;
                let sec = match p {
                    Prim::Time1 => i64::from(u32::from_le_bytes(sec_bits)),
                    _ => i64::from(i32::from_le_bytes(sec_bits)),
                };
                let nsec = match p {
                    Prim::Dur1 => i64::from(i32::from_le_bytes(nsec_bits)),
                    _ => i64::from(u32::from_le_bytes(nsec_bits)),
                };
                let ns = sec * 1_000_000_000 + nsec;
                if depth == 1 && self.path == "header/stamp" {
                    self.out.stamp_ns = Some(ns);
                }
                sec as f64 + nsec as f64 * 1e-9
            }
        };
        if emit {
            self.leaf(v);
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const TWIST_STAMPED: &str = "std_msgs/Header header\ngeometry_msgs/Twist twist\n\
        ================================================================================\n\
        MSG: std_msgs/Header\nuint32 seq\ntime stamp\nstring frame_id\n\
        ================================================================================\n\
        MSG: geometry_msgs/Twist\nVector3  linear\nVector3  angular\n\
        ================================================================================\n\
        MSG: geometry_msgs/Vector3\nfloat64 x\nfloat64 y\nfloat64 z\n";

    fn names(l: &Leaves) -> Vec<(&str, f64)> {
        l.items
            .iter()
            .map(|&(a, b, v)| (&l.names[a as usize..b as usize], v))
            .collect()
    }

    #[test]
    fn ros1_nested_with_header() {
        let s = Schema::parse("geometry_msgs/TwistStamped", TWIST_STAMPED, Dialect::Ros1).unwrap();
        let mut data = Vec::new();
        data.extend(7u32.to_le_bytes());
        data.extend(10u32.to_le_bytes());
        data.extend(500_000_000u32.to_le_bytes());
        data.extend(4u32.to_le_bytes());
        data.extend(b"base");
        for v in [1.0f64, 2.0, 3.0, 4.0, 5.0, 6.0] {
            data.extend(v.to_le_bytes());
        }
        let mut l = Leaves::default();
        s.decode(&data, &mut l).unwrap();
        assert_eq!(l.stamp_ns, Some(10_500_000_000));
        assert_eq!(
            names(&l),
            vec![
                ("header/seq", 7.0),
                ("header/stamp", 10.5),
                ("twist/linear/x", 1.0),
                ("twist/linear/y", 2.0),
                ("twist/linear/z", 3.0),
                ("twist/angular/x", 4.0),
                ("twist/angular/y", 5.0),
                ("twist/angular/z", 6.0),
            ]
        );
        // Short data is an error, not a panic.
        assert!(s.decode(&data[..data.len() - 1], &mut l).is_err());
    }

    #[test]
    fn constants_comments_and_defaults_are_not_fields() {
        let text = "int32 A=1\nstring S=a#b=c\nfloat64 x # x = y\nint32 y 5\n";
        let s = Schema::parse("p/M", text, Dialect::Ros2).unwrap();
        assert_eq!(s.defs[0].fields.len(), 2);
    }

    #[test]
    fn cdr_aligns_after_strings() {
        let text = "string name\nfloat64 value\nint16[] small\nuint8[] blob\nfloat32[2] pair\n";
        let s = Schema::parse("p/M", text, Dialect::Ros2).unwrap();
        let mut d = vec![0, 1, 0, 0];
        d.extend(3u32.to_le_bytes());
        d.extend(b"ab\0");
        d.push(0); // pad to 8 (relative 7 -> 8)
        d.extend(2.5f64.to_le_bytes());
        d.extend(2u32.to_le_bytes());
        d.extend(1i16.to_le_bytes());
        d.extend((-2i16).to_le_bytes());
        d.extend(3u32.to_le_bytes());
        d.extend([9, 9, 9]);
        d.push(0); // pad to 4
        d.extend(1.5f32.to_le_bytes());
        d.extend(0.25f32.to_le_bytes());
        let mut l = Leaves::default();
        s.decode(&d, &mut l).unwrap();
        assert_eq!(
            names(&l),
            vec![
                ("value", 2.5),
                ("small[0]", 1.0),
                ("small[1]", -2.0),
                ("pair[0]", 1.5),
                ("pair[1]", 0.25)
            ]
        );
    }

    #[test]
    fn hostile_definitions_and_counts() {
        assert!(Schema::parse("p/A", "B b\n===\nMSG: p/B\nA a\n", Dialect::Ros1).is_err());
        assert!(Schema::parse("p/A", "Missing m\n", Dialect::Ros1).is_err());
        let s = Schema::parse("p/A", "float64[] v\n", Dialect::Ros1).unwrap();
        let mut l = Leaves::default();
        // Claims 4 G elements in 4 bytes.
        assert!(s.decode(&u32::MAX.to_le_bytes(), &mut l).is_err());
    }

    #[test]
    fn cdr_big_endian_and_ros2_time() {
        let text = "builtin_interfaces/Time stamp\nint16 a\nfloat64 b\n";
        let s = Schema::parse("p/M", text, Dialect::Ros2).unwrap();
        let mut d = vec![0, 0, 0, 0];
        d.extend(5i32.to_be_bytes());
        d.extend(250_000_000u32.to_be_bytes());
        d.extend((-7i16).to_be_bytes());
        d.extend([0u8; 6]);
        d.extend(0.5f64.to_be_bytes());
        let mut l = Leaves::default();
        s.decode(&d, &mut l).unwrap();
        assert_eq!(names(&l), vec![("stamp", 5.25), ("a", -7.0), ("b", 0.5)]);
        // An unknown encapsulation is an error, not a guess.
        d[1] = 0x03;
        assert!(s.decode(&d, &mut l).is_err());
    }
}
