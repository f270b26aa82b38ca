//! ROS 1 bags, format 2.0 (wiki.ros.org/Bags/Format/2.0): after the `#ROSBAG V2.0\n`
//! line, records of a header (length-prefixed `name=value` fields, `op` among them) and
//! data. Read front to back, so a bag that was never closed (no index) reads too: the bag
//! header (op 3), chunks (op 5, compression `none`, `bz2` or `lz4`, the LZ4 frame format)
//! holding connection (op 7) and message data (op 2) records; index data (op 4) and chunk
//! info (op 6) are skipped. Messages are decoded from the definition text each connection
//! carries. The file is read from any `Read` one top-level record at a time, so an upload
//! spooled to disk is decoded without being loaded.

use std::collections::HashMap;
use std::io::Read;

use super::rosmsg::{Dialect, Leaves, Schema};
use super::{Bytes, Sink, clean};

/// A chunk may claim at most this many uncompressed bytes.
const MAX_CHUNK: usize = 512 << 20;

struct Connection {
    topic: String,
    topic_index: usize,
    /// Parsed on first use; None when the definition is not understood (warned once).
    schema: Option<Option<Schema>>,
    type_name: String,
    definition: String,
    wanted: bool,
}

struct Reader<'s> {
    sink: &'s mut Sink,
    connections: HashMap<u32, Connection>,
    leaves: Leaves,
}

/// One record: its header fields and data.
struct Record<'a> {
    fields: Fields<'a>,
    data: &'a [u8],
}

impl<'a> Record<'a> {
    fn field(&self, name: &str) -> Option<&'a [u8]> {
        self.fields
            .iter()
            .find(|(n, _)| *n == name.as_bytes())
            .map(|(_, v)| *v)
    }

    fn op(&self) -> Result<u8, String> {
        match self.field("op") {
            Some([op]) => Ok(*op),
            _ => Err("a record has no one-byte `op` field".into()),
        }
    }

    fn u32(&self, name: &str) -> Result<u32, String> {
        match self.field(name) {
            Some(v) if v.len() == 4 => Ok(u32::from_le_bytes([v[0], v[1], v[2], v[3]])),
            _ => Err(format!("a record has no 4-byte `{name}` field")),
        }
    }

    fn text(&self, name: &str) -> Result<String, String> {
        self.field(name)
            .map(|v| String::from_utf8_lossy(v).into_owned())
            .ok_or_else(|| format!("a record has no `{name}` field"))
    }
}

/// Why reading stopped: the file ended inside a record, or the record is wrong.
enum Stop {
    Truncated(String),
    Corrupt(String),
}

/// A record header's `name=value` fields.
type Fields<'a> = Vec<(&'a [u8], &'a [u8])>;

fn header_fields(bytes: &[u8]) -> Result<Fields<'_>, String> {
    let mut r = Bytes::new(bytes);
    let mut out = Vec::new();
    while !r.is_empty() {
        let len = r.u32()? as usize;
        let field = r.take(len)?;
        let eq = field
            .iter()
            .position(|&b| b == b'=')
            .ok_or("a header field has no `=`")?;
        out.push((&field[..eq], &field[eq + 1..]));
    }
    Ok(out)
}

fn next_record<'a>(r: &mut Bytes<'a>) -> Result<Record<'a>, Stop> {
    let header_len = r.u32().map_err(Stop::Truncated)? as usize;
    let header = r.take(header_len).map_err(Stop::Truncated)?;
    let data_len = r.u32().map_err(Stop::Truncated)? as usize;
    let data = r.take(data_len).map_err(Stop::Truncated)?;
    let fields = header_fields(header).map_err(Stop::Corrupt)?;
    Ok(Record { fields, data })
}

fn time_ns(bytes: Option<&[u8]>) -> Result<i64, String> {
    match bytes {
        Some(v) if v.len() == 8 => {
            let sec = u32::from_le_bytes([v[0], v[1], v[2], v[3]]);
            let nsec = u32::from_le_bytes([v[4], v[5], v[6], v[7]]);
            Ok(i64::from(sec) * 1_000_000_000 + i64::from(nsec))
        }
        _ => Err("a message record has no 8-byte `time` field".into()),
    }
}

/// Decompresses at most `size` bytes (plus one, to tell a lie), never allocating more
/// than what actually comes out.
fn decompress(mut reader: impl Read, size: usize, what: &str) -> Result<Vec<u8>, String> {
    let mut out = Vec::with_capacity(size.min(16 << 20));
    (&mut reader)
        .take(size as u64 + 1)
        .read_to_end(&mut out)
        .map_err(|e| format!("{what} chunk does not decompress ({e})"))?;
    if out.len() != size {
        return Err(format!(
            "{what} chunk decompresses to {}{} bytes, its header says {size}",
            out.len().min(size),
            if out.len() > size { "+" } else { "" }
        ));
    }
    Ok(out)
}

pub(crate) fn read(bytes: &[u8], sink: &mut Sink) -> Result<(), String> {
    read_stream(bytes, sink)
}

/// Reads one top-level record's bytes (its lengths included) from `input` into `buf`:
/// Ok(false) at the end of the file between records. Only what arrives is allocated, so
/// a length that lies costs nothing.
fn read_top_record(input: &mut impl Read, buf: &mut Vec<u8>) -> Result<bool, Stop> {
    buf.clear();
    let io = |e: std::io::Error| Stop::Corrupt(format!("the file cannot be read ({e})"));
    for part in 0..2 {
        let start = buf.len();
        input.by_ref().take(4).read_to_end(buf).map_err(io)?;
        let got = buf.len() - start;
        if got == 0 && part == 0 {
            return Ok(false);
        }
        if got < 4 {
            return Err(Stop::Truncated(format!(
                "4 bytes wanted for a length but only {got} remain (truncated?)"
            )));
        }
        let len = u32::from_le_bytes([buf[start], buf[start + 1], buf[start + 2], buf[start + 3]]);
        let wanted = len as usize;
        if wanted > MAX_CHUNK + (1 << 20) {
            return Err(Stop::Corrupt(format!(
                "a record claims {wanted} bytes, more than the {MAX_CHUNK} read here"
            )));
        }
        let before = buf.len();
        input
            .by_ref()
            .take(u64::from(len))
            .read_to_end(buf)
            .map_err(io)?;
        let got = buf.len() - before;
        if got < wanted {
            return Err(Stop::Truncated(format!(
                "{wanted} bytes wanted but only {got} remain (truncated?)"
            )));
        }
    }
    Ok(true)
}

/// Reads a bag front to back from `input` (after its version line), one top-level record
/// (a chunk, typically under 1 MB) in memory at a time: memory is bounded by a chunk and
/// the series kept, not by the file (issue 25).
pub(crate) fn read_stream(mut input: impl Read, sink: &mut Sink) -> Result<(), String> {
    let mut magic = [0u8; super::ROSBAG_MAGIC.len()];
    input
        .read_exact(&mut magic)
        .map_err(|_| "the file is cut short inside its version line".to_string())?;
    if magic != super::ROSBAG_MAGIC {
        return Err("not a ROS 1 bag (no `#ROSBAG V2.0` line)".into());
    }
    let mut reader = Reader {
        sink,
        connections: HashMap::new(),
        leaves: Leaves::default(),
    };
    let mut saw_header = false;
    let mut chunks = 0usize;
    let mut buf = Vec::new();
    let mut pos = magic.len();
    loop {
        let at = pos;
        let stop = match read_top_record(&mut input, &mut buf) {
            Ok(false) => break,
            Ok(true) => {
                pos += buf.len();
                let mut r = Bytes::new(&buf);
                match next_record(&mut r) {
                    Ok(record) => match reader.record(&record, &mut saw_header, &mut chunks) {
                        Ok(()) => continue,
                        Err(Stop::Corrupt(m)) => Stop::Corrupt(format!("record at byte {at}: {m}")),
                        Err(Stop::Truncated(m)) => {
                            Stop::Truncated(format!("record at byte {at}: {m}"))
                        }
                    },
                    Err(Stop::Truncated(m)) | Err(Stop::Corrupt(m)) => {
                        Stop::Corrupt(format!("record at byte {at}: {m}"))
                    }
                }
            }
            Err(Stop::Truncated(m)) => Stop::Truncated(format!("record at byte {at}: {m}")),
            Err(Stop::Corrupt(m)) => Stop::Corrupt(format!("record at byte {at}: {m}")),
        };
        match stop {
            Stop::Truncated(m) if reader.sink.messages() > 0 => {
                reader.sink.warn(format!(
                    "the bag ends inside a record (cut short while recording?); read up to \
                     there. {m}"
                ));
                break;
            }
            Stop::Truncated(m) => return Err(format!("the file is cut short: {m}")),
            Stop::Corrupt(m) => return Err(m),
        }
    }
    if !saw_header {
        return Err("no bag header record (op 3) after the version line".into());
    }
    if reader.sink.messages() == 0 && chunks == 0 {
        reader.sink.warn("the bag holds no messages");
    }
    Ok(())
}

impl Reader<'_> {
    fn record(
        &mut self,
        record: &Record<'_>,
        saw_header: &mut bool,
        chunks: &mut usize,
    ) -> Result<(), Stop> {
        match record.op().map_err(Stop::Corrupt)? {
            0x03 => {
                *saw_header = true;
                if let Some(pos) = record.field("index_pos")
                    && pos == [0u8; 8]
                {
                    self.sink
                        .warn("the bag was not closed (no index); its records are read in order");
                }
                Ok(())
            }
            0x05 => {
                if !*saw_header {
                    return Err(Stop::Corrupt("a chunk comes before the bag header".into()));
                }
                *chunks += 1;
                let compression = record.text("compression").map_err(Stop::Corrupt)?;
                let size = record.u32("size").map_err(Stop::Corrupt)? as usize;
                if size > MAX_CHUNK {
                    return Err(Stop::Corrupt(format!(
                        "a chunk claims {size} uncompressed bytes, more than the {MAX_CHUNK} \
                         read here"
                    )));
                }
                let owned;
                let data: &[u8] = match compression.as_str() {
                    "none" => record.data,
                    "bz2" => {
                        owned = decompress(bzip2::read::BzDecoder::new(record.data), size, "bz2")
                            .map_err(Stop::Corrupt)?;
                        &owned
                    }
                    "lz4" => {
                        owned = decompress(
                            lz4_flex::frame::FrameDecoder::new(record.data),
                            size,
                            "lz4",
                        )
                        .map_err(Stop::Corrupt)?;
                        &owned
                    }
                    other => {
                        return Err(Stop::Corrupt(format!(
                            "chunk compression `{}` is not known (none, bz2 and lz4 are)",
                            clean(other, 20)
                        )));
                    }
                };
                let mut inner = Bytes::new(data);
                while !inner.is_empty() {
                    let rec = next_record(&mut inner).map_err(|s| match s {
                        Stop::Truncated(m) | Stop::Corrupt(m) => {
                            Stop::Corrupt(format!("inside a chunk: {m}"))
                        }
                    })?;
                    match rec.op().map_err(Stop::Corrupt)? {
                        0x07 => self.connection(&rec).map_err(Stop::Corrupt)?,
                        0x02 => self.message(&rec).map_err(Stop::Corrupt)?,
                        _ => {}
                    }
                }
                Ok(())
            }
            0x07 => self.connection(record).map_err(Stop::Corrupt),
            0x02 => self.message(record).map_err(Stop::Corrupt),
            0x04 | 0x06 => Ok(()),
            op => {
                self.sink.warn(format!(
                    "records of op {op:#04x} are not known and were skipped"
                ));
                Ok(())
            }
        }
    }

    fn connection(&mut self, record: &Record<'_>) -> Result<(), String> {
        let id = record.u32("conn")?;
        if self.connections.contains_key(&id) {
            return Ok(());
        }
        let topic = clean(&record.text("topic")?, 200);
        let fields =
            header_fields(record.data).map_err(|m| format!("connection {id} ({topic}): {m}"))?;
        let get = |name: &str| {
            fields
                .iter()
                .find(|(n, _)| *n == name.as_bytes())
                .map(|(_, v)| String::from_utf8_lossy(v).into_owned())
        };
        let type_name = clean(&get("type").unwrap_or_default(), 200);
        let definition = get("message_definition").unwrap_or_default();
        let topic_index = self.sink.topic(&topic, &type_name);
        let wanted = self.sink.wants_topic(&topic);
        self.connections.insert(
            id,
            Connection {
                topic,
                topic_index,
                schema: None,
                type_name,
                definition,
                wanted,
            },
        );
        Ok(())
    }

    fn message(&mut self, record: &Record<'_>) -> Result<(), String> {
        let id = record.u32("conn")?;
        let t = time_ns(record.field("time"))?;
        let Some(conn) = self.connections.get_mut(&id) else {
            self.sink.warn(format!(
                "messages of connection {id} come before its connection record; skipped"
            ));
            return Ok(());
        };
        if !conn.wanted {
            self.sink.message(conn.topic_index, t);
            return Ok(());
        }
        let schema = conn.schema.get_or_insert_with(|| {
            match Schema::parse(&conn.type_name, &conn.definition, Dialect::Ros1) {
                Ok(s) => Some(s),
                Err(m) => {
                    self.sink.warn(format!(
                        "topic {} ({}): its message definition is not understood, messages \
                         counted but not decoded: {m}",
                        conn.topic, conn.type_name
                    ));
                    None
                }
            }
        });
        let Some(schema) = schema else {
            self.sink.message(conn.topic_index, t);
            return Ok(());
        };
        match schema.emit(record.data, &mut self.leaves, self.sink, &conn.topic, t) {
            Ok(stamp) => self.sink.message(conn.topic_index, stamp),
            Err(m) => {
                self.sink.message(conn.topic_index, t);
                self.sink.warn(format!(
                    "topic {}: a message does not match its definition ({m}); skipped",
                    conn.topic
                ));
            }
        }
        Ok(())
    }
}
