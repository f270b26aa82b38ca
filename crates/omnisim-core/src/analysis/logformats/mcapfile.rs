//! MCAP (mcap.dev), read front to back with the `mcap` crate's sans-I/O linear reader so
//! that chunks are decompressed one at a time and no record or chunk may claim more than
//! a bounded size. Channels are decoded by their message encoding and schema encoding:
//! `ros1` + `ros1msg` (ROS 1 serialisation), `cdr` + `ros2msg` (ROS 2 CDR), `json` (any
//! schema or none). Other encodings (protobuf, flatbuffer, ros2idl, …) are counted, not
//! decoded, with a warning. Time is the message's `header.stamp` when it has one, else its
//! log time. Read from bytes or from any `Read` (an upload spooled to disk).

use std::collections::HashMap;
use std::io::Read;
use std::panic::{AssertUnwindSafe, catch_unwind};

use mcap::McapError;
use mcap::records::Record;
use mcap::sans_io::{LinearReadEvent, LinearReader, LinearReaderOptions};

use super::rosmsg::{Dialect, Leaves, Schema};
use super::{Sink, clean};

enum Decoder {
    Ros(Box<Schema>),
    Json,
    None,
}

struct Channel {
    topic: String,
    topic_index: usize,
    decoder: Decoder,
}

struct SchemaRecord {
    name: String,
    encoding: String,
    data: Vec<u8>,
}

pub(crate) fn read(bytes: &[u8], sink: &mut Sink) -> Result<(), String> {
    let limit = bytes.len().saturating_mul(4).clamp(256 << 20, 1 << 30);
    check_chunk_sizes(bytes, limit)?;
    read_stream(bytes, limit, sink)
}

/// Reads an MCAP file front to back from `input` (an upload spooled to disk): the reader
/// asks for bytes as it needs them, so a chunk at a time is in memory, and no record or
/// chunk (compressed or not) may claim more than `limit` bytes.
pub(crate) fn read_stream(input: impl Read, limit: usize, sink: &mut Sink) -> Result<(), String> {
    match catch_unwind(AssertUnwindSafe(|| read_inner(input, limit, sink))) {
        Ok(result) => result,
        Err(_) => Err("the MCAP reader failed on this file (malformed records)".into()),
    }
}

fn read_inner(mut input: impl Read, limit: usize, sink: &mut Sink) -> Result<(), String> {
    let mut reader = LinearReader::new_with_options(
        LinearReaderOptions::default()
            .with_record_length_limit(limit)
            .with_skip_end_magic(false),
    );
    let mut schemas: HashMap<u16, SchemaRecord> = HashMap::new();
    let mut channels: HashMap<u16, Channel> = HashMap::new();
    let mut leaves = Leaves::default();
    while let Some(event) = reader.next_event() {
        let event = match event {
            Ok(e) => e,
            Err(e) => return stopped(e, sink),
        };
        match event {
            LinearReadEvent::ReadRequest(need) => {
                let buf = reader.insert(need);
                let n = loop {
                    match input.read(buf) {
                        Ok(n) => break n,
                        Err(e) if e.kind() == std::io::ErrorKind::Interrupted => continue,
                        Err(e) => return Err(format!("the file cannot be read ({e})")),
                    }
                };
                reader.notify_read(n);
            }
            LinearReadEvent::Record { data, opcode } => {
                let record = match mcap::read::parse_record(opcode, data) {
                    Ok(r) => r,
                    Err(e) => return stopped(e, sink),
                };
                match record {
                    Record::Schema { header, data } => {
                        schemas.entry(header.id).or_insert_with(|| SchemaRecord {
                            name: header.name,
                            encoding: header.encoding,
                            data: data.into_owned(),
                        });
                    }
                    Record::Channel(ch) => {
                        if channels.contains_key(&ch.id) {
                            continue;
                        }
                        let topic = clean(&ch.topic, 200);
                        let schema = schemas.get(&ch.schema_id);
                        let type_name = schema.map(|s| clean(&s.name, 200)).unwrap_or_default();
                        let topic_index = sink.topic(&topic, &type_name);
                        let decoder = if !sink.wants_topic(&topic) {
                            Decoder::None
                        } else {
                            decoder_for(&ch.message_encoding, schema, &topic, sink)
                        };
                        channels.insert(
                            ch.id,
                            Channel {
                                topic,
                                topic_index,
                                decoder,
                            },
                        );
                    }
                    Record::Message { header, data } => {
                        let Some(ch) = channels.get(&header.channel_id) else {
                            sink.warn(format!(
                                "messages of channel {} come before its channel record; skipped",
                                header.channel_id
                            ));
                            continue;
                        };
                        let t = i64::try_from(header.log_time).unwrap_or(i64::MAX);
                        let stamp = match &ch.decoder {
                            Decoder::None => Ok(t),
                            Decoder::Ros(schema) => {
                                schema.emit(&data, &mut leaves, sink, &ch.topic, t)
                            }
                            Decoder::Json => super::json::emit_message(&data, sink, &ch.topic, t),
                        };
                        match stamp {
                            Ok(s) => sink.message(ch.topic_index, s),
                            Err(m) => {
                                sink.message(ch.topic_index, t);
                                sink.warn(format!(
                                    "topic {}: a message does not match its schema ({m}); skipped",
                                    ch.topic
                                ));
                            }
                        }
                    }
                    _ => {}
                }
            }
        }
    }
    Ok(())
}

/// Walks the top-level records by their lengths and refuses a chunk that claims more
/// uncompressed bytes than `limit`, before the reader sees it. A cut record ends the walk
/// (the reader reports it).
fn check_chunk_sizes(bytes: &[u8], limit: usize) -> Result<(), String> {
    let mut r = super::Bytes::new(bytes);
    r.skip(super::MCAP_MAGIC.len())?;
    while r.remaining() >= 9 {
        let op = r.array::<1>()?[0];
        let len = u64::from_le_bytes(r.array()?);
        let Ok(len) = usize::try_from(len) else {
            return Ok(());
        };
        if len > r.remaining() {
            return Ok(());
        }
        let body = r.take(len)?;
        if op == 0x06 && body.len() >= 24 {
            let size = u64::from_le_bytes(body[16..24].try_into().unwrap_or_default());
            if size > limit as u64 {
                return Err(format!(
                    "a chunk claims {size} uncompressed bytes, over the limit of {limit} read here"
                ));
            }
        }
        if op == 0x02 {
            break;
        }
    }
    Ok(())
}

fn decoder_for(
    message_encoding: &str,
    schema: Option<&SchemaRecord>,
    topic: &str,
    sink: &mut Sink,
) -> Decoder {
    let schema_encoding = schema.map(|s| s.encoding.as_str()).unwrap_or("");
    let dialect = match (message_encoding, schema_encoding) {
        ("json", _) => return Decoder::Json,
        ("ros1", "ros1msg") => Dialect::Ros1,
        ("cdr", "ros2msg") => Dialect::Ros2,
        (m, s) => {
            sink.warn(format!(
                "topic {topic}: message encoding `{}` with schema encoding `{}` is not decoded \
                 here (ros1/ros1msg, cdr/ros2msg and json are); its messages are counted",
                clean(m, 30),
                clean(s, 30)
            ));
            return Decoder::None;
        }
    };
    let Some(schema) = schema else {
        return Decoder::None;
    };
    let text = String::from_utf8_lossy(&schema.data);
    match Schema::parse(&schema.name, &text, dialect) {
        Ok(s) => Decoder::Ros(Box::new(s)),
        Err(m) => {
            sink.warn(format!(
                "topic {topic} ({}): its schema is not understood, messages counted but not \
                 decoded: {m}",
                clean(&schema.name, 80)
            ));
            Decoder::None
        }
    }
}

/// An error from the reader: a warning when the file was merely cut short after some
/// messages (a recorder that was killed), an error otherwise.
fn stopped(e: McapError, sink: &mut Sink) -> Result<(), String> {
    let text = clean(&e.to_string(), 160);
    match e {
        McapError::UnexpectedEof | McapError::UnexpectedEoc if sink.messages() > 0 => {
            sink.warn(format!(
                "the file ends early ({text}); the messages up to there are read"
            ));
            Ok(())
        }
        McapError::UnexpectedEof => Err(format!("the file is cut short ({text})")),
        _ => Err(text),
    }
}
