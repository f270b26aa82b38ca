//! ROS 2 bags in rosbag2's SQLite storage (`.db3`): the tables `topics(id, name, type,
//! serialization_format, offered_qos_profiles[, type_description_hash])`,
//! `messages(id, topic_id, timestamp, data)` and, since ROS 2 Iron,
//! `message_definitions(topic_type, encoding, encoded_message_definition,
//! type_description_hash)`.
//!
//! Reading SQLite is the service layer's (it owns sqlx; the analysis knows no database):
//! it opens the file read-only and hands this decoder the table names, then each topic
//! with its stored definition, then each message row, in any order. Messages are CDR
//! (`serialization_format` `cdr`), decoded from the file's own `ros2msg` definition where
//! it stores one (the same text as an MCAP `ros2msg` schema: the type's fields, then each
//! dependency after a line of `=` and `MSG: pkg/Type`), else from the built-in
//! definitions of the common types below. A topic of another type without a stored
//! definition is counted, not decoded, with a warning naming it.

use std::collections::HashMap;

use super::rosmsg::{Dialect, Leaves, Schema};
use super::{DecodeOptions, DecodedLog, Format, FormatError, Sink, clean};

/// The tables that make a SQLite file a ROS 2 bag.
pub const REQUIRED_TABLES: [&str; 2] = ["topics", "messages"];

/// Whether a SQLite file with these tables is a ROS 2 bag; the error names what it holds.
pub fn check_tables(tables: &[String]) -> Result<(), FormatError> {
    let missing: Vec<&str> = REQUIRED_TABLES
        .iter()
        .copied()
        .filter(|t| !tables.iter().any(|have| have == t))
        .collect();
    if missing.is_empty() {
        return Ok(());
    }
    let mut held: Vec<String> = tables.iter().take(10).map(|t| clean(t, 40)).collect();
    if tables.len() > 10 {
        held.push(format!("… {} more", tables.len() - 10));
    }
    Err(FormatError::new(
        Format::Ros2Db3,
        format!(
            "a SQLite file, but not a ROS 2 bag: it has no `{}` table (a bag has `topics` and \
             `messages`); its tables: {}",
            missing.join("`, `"),
            if held.is_empty() {
                "none".to_string()
            } else {
                held.join(", ")
            }
        ),
    ))
}

/// An error reading the SQLite file itself (named as the db3 format, never echoing bytes).
pub fn sqlite_error(message: impl std::fmt::Display) -> FormatError {
    FormatError::new(
        Format::Ros2Db3,
        format!("the SQLite file cannot be read: {message}"),
    )
}

struct Topic {
    name: String,
    index: usize,
    schema: Option<Schema>,
}

/// Decodes a ROS 2 bag's rows into the same [`DecodedLog`] the other readers give.
pub struct Db3Decoder {
    sink: Sink,
    topics: HashMap<i64, Topic>,
    leaves: Leaves,
    unknown_topic_rows: u64,
}

impl Db3Decoder {
    pub fn new(options: &DecodeOptions) -> Self {
        Db3Decoder {
            sink: Sink::new(options),
            topics: HashMap::new(),
            leaves: Leaves::default(),
            unknown_topic_rows: 0,
        }
    }

    /// Whether any series of this topic is wanted (a reader may skip its rows' data).
    pub fn wants_topic(&self, name: &str) -> bool {
        self.sink.wants_topic(name)
    }

    /// One row of `topics`, with the `message_definitions` row of its type if the file has
    /// one: `(encoding, encoded_message_definition)`.
    pub fn topic(
        &mut self,
        id: i64,
        name: &str,
        type_name: &str,
        serialization_format: &str,
        definition: Option<(&str, &str)>,
    ) {
        let name = clean(name, 200);
        let type_name = clean(type_name, 200);
        let index = self.sink.topic(&name, &type_name);
        let schema = if self.sink.wants_topic(&name) {
            self.schema_for(&name, &type_name, serialization_format, definition)
        } else {
            None
        };
        self.topics.insert(
            id,
            Topic {
                name,
                index,
                schema,
            },
        );
    }

    fn schema_for(
        &mut self,
        topic: &str,
        type_name: &str,
        serialization_format: &str,
        definition: Option<(&str, &str)>,
    ) -> Option<Schema> {
        if serialization_format.trim() != "cdr" {
            self.sink.warn(format!(
                "topic {topic}: serialization format `{}` is not decoded here (cdr is); its \
                 messages are counted",
                clean(serialization_format, 30)
            ));
            return None;
        }
        let text = match definition {
            Some((encoding, text)) if encoding.trim() == "ros2msg" && !text.trim().is_empty() => {
                text.to_string()
            }
            stored => match builtin_definition(type_name) {
                Some(text) => text,
                None => {
                    let why = match stored {
                        Some((encoding, _)) if encoding.trim() != "ros2msg" => format!(
                            "its stored definition is `{}`, not ros2msg",
                            clean(encoding, 30)
                        ),
                        _ => "the file stores no definition of its type".to_string(),
                    };
                    self.sink.warn(format!(
                        "topic {topic} ({type_name}): {why}, and it is not one of the common \
                         types known here; its messages are counted, not decoded"
                    ));
                    return None;
                }
            },
        };
        match Schema::parse(type_name, &text, Dialect::Ros2) {
            Ok(s) => Some(s),
            Err(m) => {
                self.sink.warn(format!(
                    "topic {topic} ({type_name}): its definition is not understood, messages \
                     counted but not decoded: {m}"
                ));
                None
            }
        }
    }

    /// One row of `messages`: its topic id, `timestamp` (ns, the record time) and CDR data
    /// (None when the reader skipped it for a topic not wanted).
    pub fn message(&mut self, topic_id: i64, timestamp_ns: i64, data: Option<&[u8]>) {
        let Some(topic) = self.topics.get(&topic_id) else {
            self.unknown_topic_rows += 1;
            return;
        };
        let (Some(schema), Some(data)) = (&topic.schema, data) else {
            self.sink.message(topic.index, timestamp_ns);
            return;
        };
        match schema.emit(
            data,
            &mut self.leaves,
            &mut self.sink,
            &topic.name,
            timestamp_ns,
        ) {
            Ok(t) => self.sink.message(topic.index, t),
            Err(m) => {
                self.sink.message(topic.index, timestamp_ns);
                let text = format!(
                    "topic {}: a message does not match its definition ({m}); skipped",
                    topic.name
                );
                self.sink.warn(text);
            }
        }
    }

    pub fn finish(mut self) -> DecodedLog {
        if self.unknown_topic_rows > 0 {
            self.sink.warn(format!(
                "{} messages name a topic id that is not in `topics`; skipped",
                self.unknown_topic_rows
            ));
        }
        if self.sink.messages() == 0 {
            self.sink.warn("the bag holds no messages");
        }
        self.sink.finish(Format::Ros2Db3)
    }
}

/// The line rosbag2 and MCAP put between a definition and each of its dependencies.
const SEP: &str =
    "================================================================================\n";

/// Fields of the common message types, as in ROS 2's `common_interfaces` and
/// `rcl_interfaces` (Humble to Jazzy: `std_msgs/msg/Header.msg`,
/// `geometry_msgs/msg/{Twist,TwistStamped,TwistWithCovariance,Pose,PoseWithCovariance,
/// Point,Quaternion,Vector3}.msg`, `nav_msgs/msg/Odometry.msg`,
/// `sensor_msgs/msg/{JointState,BatteryState}.msg`, `builtin_interfaces/msg/Time.msg`,
/// `std_msgs/msg/Float64.msg` and `Float32.msg`), without their comments and constants
/// (constants are not on the wire). Used for a topic whose file stores no definition
/// (bags recorded before ROS 2 Iron).
const COMMON_TYPES: &[(&str, &str)] = &[
    ("builtin_interfaces/Time", "int32 sec\nuint32 nanosec\n"),
    (
        "std_msgs/Header",
        "builtin_interfaces/Time stamp\nstring frame_id\n",
    ),
    ("std_msgs/Float64", "float64 data\n"),
    ("std_msgs/Float32", "float32 data\n"),
    ("geometry_msgs/Vector3", "float64 x\nfloat64 y\nfloat64 z\n"),
    ("geometry_msgs/Point", "float64 x\nfloat64 y\nfloat64 z\n"),
    (
        "geometry_msgs/Quaternion",
        "float64 x 0\nfloat64 y 0\nfloat64 z 0\nfloat64 w 1\n",
    ),
    (
        "geometry_msgs/Pose",
        "Point position\nQuaternion orientation\n",
    ),
    (
        "geometry_msgs/PoseWithCovariance",
        "Pose pose\nfloat64[36] covariance\n",
    ),
    ("geometry_msgs/Twist", "Vector3 linear\nVector3 angular\n"),
    (
        "geometry_msgs/TwistStamped",
        "std_msgs/Header header\nTwist twist\n",
    ),
    (
        "geometry_msgs/TwistWithCovariance",
        "Twist twist\nfloat64[36] covariance\n",
    ),
    (
        "nav_msgs/Odometry",
        "std_msgs/Header header\nstring child_frame_id\n\
         geometry_msgs/PoseWithCovariance pose\ngeometry_msgs/TwistWithCovariance twist\n",
    ),
    (
        "sensor_msgs/JointState",
        "std_msgs/Header header\nstring[] name\nfloat64[] position\nfloat64[] velocity\n\
         float64[] effort\n",
    ),
    (
        "sensor_msgs/BatteryState",
        "std_msgs/Header header\nfloat32 voltage\nfloat32 temperature\nfloat32 current\n\
         float32 charge\nfloat32 capacity\nfloat32 design_capacity\nfloat32 percentage\n\
         uint8 power_supply_status\nuint8 power_supply_health\nuint8 power_supply_technology\n\
         bool present\nfloat32[] cell_voltage\nfloat32[] cell_temperature\nstring location\n\
         string serial_number\n",
    ),
];

/// The built-in definition of a common type (`pkg/msg/Type` or `pkg/Type`) in `ros2msg`
/// form: its fields, then every other common type as a dependency.
pub fn builtin_definition(type_name: &str) -> Option<String> {
    let name = super::normalise_type(type_name);
    let (_, fields) = COMMON_TYPES.iter().find(|(n, _)| *n == name)?;
    let mut text = fields.to_string();
    for (dep, dep_fields) in COMMON_TYPES {
        if *dep != name {
            text.push_str(SEP);
            text.push_str("MSG: ");
            text.push_str(dep);
            text.push('\n');
            text.push_str(dep_fields);
        }
    }
    Some(text)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_builtin_definition_parses() {
        for (name, _) in COMMON_TYPES {
            let text = builtin_definition(name).unwrap();
            Schema::parse(name, &text, Dialect::Ros2).unwrap_or_else(|e| panic!("{name}: {e}"));
        }
        assert!(builtin_definition("sensor_msgs/msg/JointState").is_some());
        assert!(builtin_definition("lab_msgs/msg/Mine").is_none());
    }

    #[test]
    fn other_sqlite_files_are_named_as_such() {
        let e = check_tables(&["users".into(), "orders".into()]).unwrap_err();
        let text = e.to_string();
        assert!(text.starts_with("ROS 2 bag (db3, SQLite): a SQLite file, but not a ROS 2 bag"));
        assert!(text.contains("users, orders"), "{text}");
        assert!(check_tables(&["messages".into(), "topics".into(), "metadata".into()]).is_ok());
    }
}
