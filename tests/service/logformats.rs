//! The robot log formats (server/analysis/logformats) on files written here: ROS 1 bags
//! (uncompressed, lz4 and bz2 chunks), MCAP (ros2msg/CDR, ros1msg, JSON), PX4 ULog, JSON
//! lines and columns, gzip; hostile and broken files; the table and the roles.

use std::io::Write;

use omnisim::analysis::logformats::{
    DecodeOptions, DecodedLog, Format, FormatError, NamedSeries, decode, detect, info_text,
    suggest_roles, to_table,
};

// ---------------------------------------------------------------------------------------
// Helpers.

fn series<'a>(log: &'a DecodedLog, name: &str) -> &'a NamedSeries {
    log.series
        .iter()
        .find(|s| s.name == name)
        .unwrap_or_else(|| {
            let names: Vec<&str> = log.series.iter().map(|s| s.name.as_str()).collect();
            panic!("no series {name}; have {names:?}")
        })
}

fn topic<'a>(log: &'a DecodedLog, name: &str) -> &'a omnisim::analysis::logformats::TopicInfo {
    log.topics
        .iter()
        .find(|t| t.name == name)
        .unwrap_or_else(|| panic!("no topic {name}"))
}

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() < 1e-9
}

/// A FormatError that names the format, is short and has no control characters.
fn assert_clean_error(err: &FormatError, format: &Format) {
    let text = err.to_string();
    assert_eq!(&err.format, format, "{text}");
    assert!(text.starts_with(&format.name()), "{text}");
    assert!(text.chars().count() < 400, "{text}");
    assert!(!text.chars().any(char::is_control), "{text:?}");
}

fn opts() -> DecodeOptions {
    DecodeOptions::default()
}

// ---------------------------------------------------------------------------------------
// ROS 1 serialisation and a small bag writer.

#[derive(Default)]
struct Ser(Vec<u8>);

impl Ser {
    fn u8(&mut self, v: u8) -> &mut Self {
        self.0.push(v);
        self
    }
    fn u32(&mut self, v: u32) -> &mut Self {
        self.0.extend(v.to_le_bytes());
        self
    }
    fn f32(&mut self, v: f32) -> &mut Self {
        self.0.extend(v.to_le_bytes());
        self
    }
    fn f64(&mut self, v: f64) -> &mut Self {
        self.0.extend(v.to_le_bytes());
        self
    }
    fn str(&mut self, s: &str) -> &mut Self {
        self.u32(s.len() as u32);
        self.0.extend(s.as_bytes());
        self
    }
    fn time(&mut self, ns: u64) -> &mut Self {
        self.u32((ns / 1_000_000_000) as u32);
        self.u32((ns % 1_000_000_000) as u32)
    }
    fn header(&mut self, seq: u32, ns: u64, frame: &str) -> &mut Self {
        self.u32(seq).time(ns).str(frame)
    }
    fn f64s(&mut self, v: &[f64]) -> &mut Self {
        self.u32(v.len() as u32);
        for x in v {
            self.f64(*x);
        }
        self
    }
}

const SEP: &str =
    "================================================================================\n";

fn header_def() -> String {
    format!(
        "{SEP}MSG: std_msgs/Header\n# Standard metadata\nuint32 seq\ntime stamp\nstring frame_id\n"
    )
}

fn twist_stamped_def() -> String {
    format!(
        "Header header\nTwist twist\n\n{}{SEP}MSG: geometry_msgs/Twist\n# linear and angular\nVector3  linear\nVector3  angular\n{SEP}MSG: geometry_msgs/Vector3\nfloat64 x\nfloat64 y\nfloat64 z\n",
        header_def()
    )
}

fn battery_def() -> String {
    format!(
        "uint8 POWER_SUPPLY_STATUS_UNKNOWN = 0\nuint8 POWER_SUPPLY_STATUS_CHARGING = 1\n\
         Header  header\nfloat32 voltage          # Voltage in Volts (Mandatory)\n\
         float32 temperature\nfloat32 current          # Negative when discharging (A)\n\
         float32 charge\nfloat32 capacity\nfloat32 design_capacity\nfloat32 percentage\n\
         uint8   power_supply_status\nuint8   power_supply_health\nuint8   power_supply_technology\n\
         bool    present\nfloat32[] cell_voltage\nfloat32[] cell_temperature\n\
         string  location\nstring  serial_number\n{}",
        header_def()
    )
}

fn joint_state_def() -> String {
    format!(
        "Header header\n\nstring[] name\nfloat64[] position\nfloat64[] velocity\nfloat64[] effort\n{}",
        header_def()
    )
}

fn odometry_def() -> String {
    format!(
        "Header header\nstring child_frame_id\ngeometry_msgs/PoseWithCovariance pose\ngeometry_msgs/TwistWithCovariance twist\n{}\
         {SEP}MSG: geometry_msgs/PoseWithCovariance\nPose pose\nfloat64[36] covariance\n\
         {SEP}MSG: geometry_msgs/Pose\nPoint position\nQuaternion orientation\n\
         {SEP}MSG: geometry_msgs/Point\nfloat64 x\nfloat64 y\nfloat64 z\n\
         {SEP}MSG: geometry_msgs/Quaternion\nfloat64 x\nfloat64 y\nfloat64 z\nfloat64 w\n\
         {SEP}MSG: geometry_msgs/TwistWithCovariance\nTwist twist\nfloat64[36] covariance\n\
         {SEP}MSG: geometry_msgs/Twist\nVector3  linear\nVector3  angular\n\
         {SEP}MSG: geometry_msgs/Vector3\nfloat64 x\nfloat64 y\nfloat64 z\n",
        header_def()
    )
}

fn field(name: &str, value: &[u8]) -> Vec<u8> {
    let mut out = ((name.len() + 1 + value.len()) as u32)
        .to_le_bytes()
        .to_vec();
    out.extend(name.as_bytes());
    out.push(b'=');
    out.extend(value);
    out
}

fn record(fields: &[(&str, &[u8])], data: &[u8]) -> Vec<u8> {
    let header: Vec<u8> = fields.iter().flat_map(|(n, v)| field(n, v)).collect();
    let mut out = (header.len() as u32).to_le_bytes().to_vec();
    out.extend(header);
    out.extend((data.len() as u32).to_le_bytes());
    out.extend(data);
    out
}

struct Conn {
    id: u32,
    topic: &'static str,
    type_name: &'static str,
    definition: String,
}

fn connection_record(c: &Conn) -> Vec<u8> {
    let data: Vec<u8> = [
        field("topic", c.topic.as_bytes()),
        field("type", c.type_name.as_bytes()),
        field("md5sum", b"0123456789abcdef0123456789abcdef"),
        field("message_definition", c.definition.as_bytes()),
    ]
    .concat();
    record(
        &[
            ("op", &[7]),
            ("conn", &c.id.to_le_bytes()),
            ("topic", c.topic.as_bytes()),
        ],
        &data,
    )
}

fn message_record(conn: u32, ns: u64, data: &[u8]) -> Vec<u8> {
    let mut time = ((ns / 1_000_000_000) as u32).to_le_bytes().to_vec();
    time.extend(((ns % 1_000_000_000) as u32).to_le_bytes());
    record(
        &[("op", &[2]), ("conn", &conn.to_le_bytes()), ("time", &time)],
        data,
    )
}

/// A bag: each chunk is (compression, messages as (conn, record time ns, data)); the
/// connections go into the first chunk that uses them and again after the chunks.
/// A chunk's compression and its messages: (connection, record time ns, data).
type Chunk<'a> = (&'a str, Vec<(u32, u64, Vec<u8>)>);

fn write_bag(conns: &[Conn], chunks: &[Chunk<'_>]) -> Vec<u8> {
    let mut body = Vec::new();
    let mut seen = std::collections::HashSet::new();
    for (compression, messages) in chunks {
        let mut inner = Vec::new();
        for (conn, ns, data) in messages {
            if seen.insert(*conn) {
                inner.extend(connection_record(
                    conns.iter().find(|c| c.id == *conn).unwrap(),
                ));
            }
            inner.extend(message_record(*conn, *ns, data));
        }
        let packed = match *compression {
            "none" => inner.clone(),
            "lz4" => {
                let mut enc = lz4_flex::frame::FrameEncoder::new(Vec::new());
                enc.write_all(&inner).unwrap();
                enc.finish().unwrap()
            }
            "bz2" => {
                let mut enc =
                    bzip2::write::BzEncoder::new(Vec::new(), bzip2::Compression::default());
                enc.write_all(&inner).unwrap();
                enc.finish().unwrap()
            }
            other => panic!("{other}"),
        };
        body.extend(record(
            &[
                ("op", &[5]),
                ("compression", compression.as_bytes()),
                ("size", &(inner.len() as u32).to_le_bytes()),
            ],
            &packed,
        ));
        // One index data record per chunk (skipped by the reader).
        body.extend(record(
            &[
                ("op", &[4]),
                ("ver", &1u32.to_le_bytes()),
                ("conn", &0u32.to_le_bytes()),
                ("count", &0u32.to_le_bytes()),
            ],
            &[],
        ));
    }
    let header_len = 4096usize;
    let magic = b"#ROSBAG V2.0\n";
    let index_pos = (magic.len() + header_len + body.len()) as u64;
    for c in conns {
        body.extend(connection_record(c));
    }
    body.extend(record(
        &[
            ("op", &[6]),
            ("ver", &1u32.to_le_bytes()),
            ("chunk_pos", &0u64.to_le_bytes()),
            ("count", &0u32.to_le_bytes()),
        ],
        &[],
    ));
    let mut head = record(
        &[
            ("op", &[3]),
            ("index_pos", &index_pos.to_le_bytes()),
            ("conn_count", &(conns.len() as u32).to_le_bytes()),
            ("chunk_count", &(chunks.len() as u32).to_le_bytes()),
        ],
        &[],
    );
    // Pad the bag header record to 4096 bytes with spaces in its data.
    let pad = header_len - head.len();
    head.truncate(head.len() - 4);
    head.extend((pad as u32).to_le_bytes());
    head.extend(std::iter::repeat_n(b' ', pad));
    let mut out = magic.to_vec();
    out.extend(head);
    out.extend(body);
    out
}

const T0: u64 = 1_700_000_000_000_000_000;

fn sample_bag(second_chunk: &str) -> Vec<u8> {
    let conns = [
        Conn {
            id: 0,
            topic: "/cmd_vel",
            type_name: "geometry_msgs/TwistStamped",
            definition: twist_stamped_def(),
        },
        Conn {
            id: 1,
            topic: "/battery",
            type_name: "sensor_msgs/BatteryState",
            definition: battery_def(),
        },
        Conn {
            id: 2,
            topic: "/joint_states",
            type_name: "sensor_msgs/JointState",
            definition: joint_state_def(),
        },
        Conn {
            id: 3,
            topic: "/wheel_odom",
            type_name: "nav_msgs/Odometry",
            definition: odometry_def(),
        },
        Conn {
            id: 4,
            topic: "/motor_current",
            type_name: "std_msgs/Float64",
            definition: "float64 data\n".into(),
        },
    ];
    let mut chunks: Vec<Chunk<'_>> = vec![("none", Vec::new()), (second_chunk, Vec::new())];
    // /cmd_vel: 10 Hz for 1 s (11 messages), stamps T0 + k*0.1 s; recorded 5 ms later.
    for k in 0..11u64 {
        let stamp = T0 + k * 100_000_000;
        let mut s = Ser::default();
        s.header(k as u32, stamp, "base_link");
        s.f64(0.1 * k as f64)
            .f64(-0.5)
            .f64(0.0)
            .f64(0.0)
            .f64(0.0)
            .f64(0.25 * k as f64);
        chunks[(k >= 6) as usize]
            .1
            .push((0, stamp + 5_000_000, s.0));
    }
    // /battery: 2 Hz, 3 messages at 0, 0.5, 1.0 s.
    for k in 0..3u64 {
        let stamp = T0 + k * 500_000_000;
        let mut s = Ser::default();
        s.header(k as u32, stamp, "");
        s.f32(24.0 - k as f32)
            .f32(30.0)
            .f32(-2.5 - k as f32)
            .f32(1.0)
            .f32(2.0)
            .f32(2.0)
            .f32(0.5);
        s.u8(2).u8(1).u8(3).u8(1);
        s.u32(2).f32(3.5).f32(3.25); // cell_voltage
        s.u32(0); // cell_temperature
        s.str("slot").str("SN1");
        chunks[(k >= 2) as usize].1.push((1, stamp, s.0));
    }
    // /joint_states: 4 messages, 5 Hz.
    for k in 0..4u64 {
        let stamp = T0 + k * 200_000_000;
        let mut s = Ser::default();
        s.header(k as u32, stamp, "");
        s.u32(2).str("left_wheel").str("right_wheel");
        s.f64s(&[k as f64, 2.0 * k as f64]);
        s.f64s(&[1.5, -1.5]);
        s.f64s(&[0.25, 0.75]);
        chunks[(k >= 2) as usize].1.push((2, stamp, s.0));
    }
    // /wheel_odom: 2 messages.
    for k in 0..2u64 {
        let stamp = T0 + k * 1_000_000_000;
        let mut s = Ser::default();
        s.header(k as u32, stamp, "odom").str("base_link");
        s.f64(1.0 + k as f64).f64(2.0).f64(0.0);
        s.f64(0.0).f64(0.0).f64(0.0).f64(1.0);
        for i in 0..36 {
            s.f64(i as f64);
        }
        s.f64(0.3).f64(0.1).f64(0.0).f64(0.0).f64(0.0).f64(0.2);
        for _ in 0..36 {
            s.f64(0.0);
        }
        chunks[k as usize].1.push((3, stamp, s.0));
    }
    // /motor_current: no header, so the record time: 0.2 s and 0.7 s.
    for (k, ns) in [(0u64, 200_000_000u64), (1, 700_000_000)] {
        let mut s = Ser::default();
        s.f64(1.25 + k as f64);
        chunks[k as usize].1.push((4, T0 + ns, s.0));
    }
    write_bag(&conns, &chunks)
}

#[test]
fn ros1_bag_with_uncompressed_and_lz4_chunks() {
    let bag = sample_bag("lz4");
    assert_eq!(detect(&bag), Format::Ros1Bag);
    let log = decode(&bag, &opts()).unwrap();
    assert_eq!(log.format, Format::Ros1Bag);
    assert_eq!(log.start_time_abs_s, Some(1.7e9));

    let cmd = topic(&log, "/cmd_vel");
    assert_eq!(cmd.type_name, "geometry_msgs/TwistStamped");
    assert_eq!(cmd.messages, 11);
    assert!(close(cmd.duration_s, 1.0), "{}", cmd.duration_s);
    assert!(close(cmd.rate_hz.unwrap(), 10.0));
    assert_eq!(topic(&log, "/battery").messages, 3);
    assert!(close(topic(&log, "/battery").rate_hz.unwrap(), 2.0));
    assert_eq!(topic(&log, "/joint_states").messages, 4);
    assert_eq!(topic(&log, "/wheel_odom").messages, 2);
    assert_eq!(topic(&log, "/motor_current").rate_hz, Some(2.0));

    // Nested types, header stamps (not the record time, 5 ms later).
    let vx = series(&log, "/cmd_vel/twist/linear/x");
    assert_eq!(vx.t_s.len(), 11);
    assert_eq!(vx.t_s[3], 0.3);
    assert_eq!(vx.values[3], 0.1 * 3.0);
    assert_eq!(
        series(&log, "/cmd_vel/twist/linear/y").values,
        vec![-0.5; 11]
    );
    assert_eq!(series(&log, "/cmd_vel/twist/angular/z").values[10], 2.5);
    assert_eq!(series(&log, "/cmd_vel/header/seq").values[10], 10.0);
    assert_eq!(series(&log, "/cmd_vel/header/stamp").values[0], 1.7e9);

    // Constants skipped, strings skipped, bools as 0/1, variable arrays.
    let current = series(&log, "/battery/current");
    assert_eq!(current.values, vec![-2.5, -3.5, -4.5]);
    assert_eq!(current.t_s, vec![0.0, 0.5, 1.0]);
    assert_eq!(
        series(&log, "/battery/voltage").values,
        vec![24.0, 23.0, 22.0]
    );
    assert_eq!(series(&log, "/battery/present").values, vec![1.0; 3]);
    assert_eq!(
        series(&log, "/battery/power_supply_technology").values,
        vec![3.0; 3]
    );
    assert_eq!(
        series(&log, "/battery/cell_voltage[1]").values,
        vec![3.25; 3]
    );
    assert!(
        !log.series
            .iter()
            .any(|s| s.name.contains("location") || s.name.contains("frame_id"))
    );

    // JointState by index and by joint name.
    assert_eq!(
        series(&log, "/joint_states/position[1]").values,
        vec![0.0, 2.0, 4.0, 6.0]
    );
    assert_eq!(
        series(&log, "/joint_states/effort[0]").values,
        vec![0.25; 4]
    );
    assert_eq!(
        series(&log, "/joint_states/right_wheel/position").values,
        vec![0.0, 2.0, 4.0, 6.0]
    );
    assert_eq!(
        series(&log, "/joint_states/left_wheel/velocity").values,
        vec![1.5; 4]
    );
    assert_eq!(
        series(&log, "/joint_states/right_wheel/effort").values,
        vec![0.75; 4]
    );

    // Deep nesting and fixed arrays.
    assert_eq!(
        series(&log, "/wheel_odom/pose/pose/position/x").values,
        vec![1.0, 2.0]
    );
    assert_eq!(
        series(&log, "/wheel_odom/pose/pose/orientation/w").values,
        vec![1.0, 1.0]
    );
    assert_eq!(
        series(&log, "/wheel_odom/pose/covariance[35]").values,
        vec![35.0, 35.0]
    );
    assert_eq!(
        series(&log, "/wheel_odom/twist/twist/angular/z").values,
        vec![0.2, 0.2]
    );
    assert_eq!(
        series(&log, "/wheel_odom/pose/pose/position/x").t_s,
        vec![0.0, 1.0]
    );

    // No header: the record time.
    let m = series(&log, "/motor_current/data");
    assert_eq!(m.t_s, vec![0.2, 0.7]);
    assert_eq!(m.values, vec![1.25, 2.25]);

    let info = info_text(&log);
    assert!(info.contains("ROS 1 bag"), "{info}");
    assert!(
        info.contains("/cmd_vel") && info.contains("geometry_msgs/TwistStamped"),
        "{info}"
    );
    assert!(info.contains("10.00 Hz"), "{info}");
    assert!(info.lines().count() < 20, "{info}");
    assert!(!info.chars().any(|c| c.is_control() && c != '\n'));
}

#[test]
fn ros1_bag_with_a_bz2_chunk_reads_the_same() {
    let a = decode(&sample_bag("lz4"), &opts()).unwrap();
    let b = decode(&sample_bag("bz2"), &opts()).unwrap();
    assert_eq!(a.series, b.series);
    assert_eq!(a.topics, b.topics);
}

#[test]
fn ros1_bag_only_keeps_the_selection() {
    let only = DecodeOptions {
        max_series: 100,
        only: Some(vec![
            "/battery/current".into(),
            "/joint_states/left_wheel/effort".into(),
        ]),
        ..DecodeOptions::default()
    };
    let log = decode(&sample_bag("lz4"), &only).unwrap();
    let names: Vec<&str> = log.series.iter().map(|s| s.name.as_str()).collect();
    assert_eq!(names.len(), 2, "{names:?}");
    assert!(names.contains(&"/battery/current"));
    assert_eq!(
        series(&log, "/joint_states/left_wheel/effort").values,
        vec![0.25; 4]
    );
    // Every topic is still counted.
    assert_eq!(log.topics.len(), 5);
    assert_eq!(topic(&log, "/cmd_vel").messages, 11);

    let few = DecodeOptions {
        max_series: 3,
        ..DecodeOptions::default()
    };
    let log = decode(&sample_bag("none"), &few).unwrap();
    assert_eq!(log.series.len(), 3);
    assert!(
        log.warnings.iter().any(|w| w.contains("max_series")),
        "{:?}",
        log.warnings
    );

    // The upload's selection: the recognised types' topics, and the mapped ones; the
    // std_msgs/Float64 topic is counted, not decoded, unless a mapping names it.
    let everything = decode(&sample_bag("none"), &opts()).unwrap();
    let recognised = DecodeOptions {
        recognised_and: Some(Vec::new()),
        ..DecodeOptions::default()
    };
    let log = decode(&sample_bag("none"), &recognised).unwrap();
    assert!(
        !log.series
            .iter()
            .any(|s| s.name.starts_with("/motor_current")),
        "not decoded"
    );
    assert_eq!(topic(&log, "/motor_current").messages, 2);
    assert_eq!(
        log.series.len() + 1,
        everything.series.len(),
        "only /motor_current/data is left out"
    );
    assert_eq!(
        series(&log, "/battery/current"),
        series(&everything, "/battery/current")
    );
    let mapped = DecodeOptions {
        recognised_and: Some(vec!["/motor_current/data".into()]),
        ..DecodeOptions::default()
    };
    let log = decode(&sample_bag("none"), &mapped).unwrap();
    assert_eq!(log.series.len(), everything.series.len());
}

#[test]
fn ros1_bag_truncated_or_corrupt_is_a_clean_error() {
    let bag = sample_bag("lz4");
    // Cut inside the bag header or the first chunk: nothing read, an error.
    for cut in [20, 3000, 4200, 4700] {
        let err = decode(&bag[..cut], &opts()).unwrap_err();
        assert_clean_error(&err, &Format::Ros1Bag);
    }
    // Cut inside the second chunk: the first chunk's messages, and a warning.
    let cut = find(&bag, b"compression=lz4").unwrap() + 100;
    let log = decode(&bag[..cut], &opts()).unwrap();
    assert!(
        log.warnings.iter().any(|w| w.contains("ends inside")),
        "{:?}",
        log.warnings
    );
    assert_eq!(topic(&log, "/cmd_vel").messages, 6);

    // A chunk's compressed bytes garbled.
    let mut bad = bag.clone();
    let chunk2 = find(&bad, b"compression=lz4").unwrap();
    for b in &mut bad[chunk2 + 40..chunk2 + 80] {
        *b ^= 0x5a;
    }
    assert_clean_error(&decode(&bad, &opts()).unwrap_err(), &Format::Ros1Bag);

    // A chunk claiming 4 GB uncompressed: refused before allocating.
    let mut huge = bag.clone();
    let size = find(&huge, b"size=").unwrap() + 5;
    huge[size..size + 4].copy_from_slice(&u32::MAX.to_le_bytes());
    let err = decode(&huge, &opts()).unwrap_err();
    assert_clean_error(&err, &Format::Ros1Bag);
    assert!(err.message.contains("claims"), "{err}");

    // A record length of 4 GB.
    let mut len = bag.clone();
    len[13 + 4096..13 + 4096 + 4].copy_from_slice(&u32::MAX.to_le_bytes());
    assert_clean_error(&decode(&len, &opts()).unwrap_err(), &Format::Ros1Bag);

    // A connection whose definition is not understood: counted, warned, not decoded.
    let conns = [Conn {
        id: 0,
        topic: "/x",
        type_name: "p/X",
        definition: "Unknown thing\n".into(),
    }];
    let bag = write_bag(&conns, &[("none", vec![(0, T0, vec![1, 2, 3])])]);
    let log = decode(&bag, &opts()).unwrap();
    assert_eq!(topic(&log, "/x").messages, 1);
    assert!(log.series.is_empty());
    assert!(
        log.warnings.iter().any(|w| w.contains("not understood")),
        "{:?}",
        log.warnings
    );
}

fn find(hay: &[u8], needle: &[u8]) -> Option<usize> {
    hay.windows(needle.len()).position(|w| w == needle)
}

#[test]
fn ros1_bag_roles_of_common_types() {
    let log = decode(&sample_bag("lz4"), &opts()).unwrap();
    let roles = suggest_roles(&log);
    let role = |r: &str| roles.iter().find(|(k, _)| k == r).map(|(_, v)| v.as_str());
    assert_eq!(role("total"), Some("/battery/current"));
    assert_eq!(role("voltage"), Some("/battery/voltage"));
    assert_eq!(role("vx"), Some("/cmd_vel/twist/linear/x"));
    assert_eq!(role("vy"), Some("/cmd_vel/twist/linear/y"));
    assert_eq!(role("omega"), Some("/cmd_vel/twist/angular/z"));
    assert_eq!(role("odom_vx"), Some("/wheel_odom/twist/twist/linear/x"));
    assert_eq!(
        role("odom_omega"),
        Some("/wheel_odom/twist/twist/angular/z")
    );
    assert_eq!(
        role("wheel_speed:left_wheel"),
        Some("/joint_states/left_wheel/velocity")
    );
    assert_eq!(
        role("effort:right_wheel"),
        Some("/joint_states/right_wheel/effort")
    );
    // Effort is a torque: never a current role.
    for (r, s) in &roles {
        if s.contains("effort") {
            assert!(r.starts_with("effort:"), "{r} -> {s}");
        }
    }
    assert!(!roles.iter().any(|(r, _)| r.starts_with('M')), "{roles:?}");
}

#[test]
fn table_of_two_topics_at_different_rates() {
    let log = decode(&sample_bag("none"), &opts()).unwrap();
    let (headers, t, columns) = to_table(&log, None);
    assert_eq!(headers.len(), log.series.len());
    // The fastest topic is /cmd_vel (10 Hz): its stamps.
    assert_eq!(t.len(), 11);
    assert_eq!(t[3], 0.3);
    let col = |name: &str| &columns[headers.iter().position(|h| h == name).unwrap()];
    let vx = col("/cmd_vel/twist/linear/x");
    assert_eq!(vx[4], 0.1 * 4.0);
    // /battery/current at 2 Hz: -2.5, -3.5, -4.5 at 0, 0.5, 1.0 s.
    let current = col("/battery/current");
    assert!(
        (current[3] - (-2.5 - 0.3 / 0.5)).abs() < 1e-12,
        "{}",
        current[3]
    );
    assert!(
        (current[7] - (-3.5 - 0.2 / 0.5)).abs() < 1e-12,
        "{}",
        current[7]
    );
    assert_eq!(current[5], -3.5);
    assert_eq!(current[10], -4.5);
    // /motor_current/data only spans 0.2..0.7 s: NaN outside.
    let m = col("/motor_current/data");
    assert!(m[1].is_nan() && m[8].is_nan());
    assert_eq!(m[2], 1.25);
    assert!((m[3] - 1.45).abs() < 1e-12, "{}", m[3]);
    assert_eq!(m[7], 2.25);

    // A named time base.
    let (_, t, columns) = to_table(&log, Some("/battery/current"));
    assert_eq!(t, vec![0.0, 0.5, 1.0]);
    let i = log
        .series
        .iter()
        .position(|s| s.name == "/cmd_vel/twist/angular/z")
        .unwrap();
    assert_eq!(columns[i], vec![0.0, 1.25, 2.5]);
}

// ---------------------------------------------------------------------------------------
// MCAP: ros2msg schemas with CDR payloads serialised here, a ros1msg channel, JSON.

use crate::cdr;
use cdr::Cdr;

fn ros2_header_def() -> String {
    format!(
        "{SEP}MSG: std_msgs/Header\n# Standard metadata\nbuiltin_interfaces/Time stamp\nstring frame_id\n\
         {SEP}MSG: builtin_interfaces/Time\nint32 sec\nuint32 nanosec\n"
    )
}

fn write_mcap(compression: Option<mcap::Compression>) -> Vec<u8> {
    let mut w = mcap::WriteOptions::new()
        .compression(compression)
        .chunk_size(Some(2048))
        .create(std::io::Cursor::new(Vec::new()))
        .unwrap();
    let no_meta = Default::default();
    let battery = w
        .add_schema(
            "sensor_msgs/msg/BatteryState",
            "ros2msg",
            format!(
                "uint8 POWER_SUPPLY_STATUS_UNKNOWN = 0\nstd_msgs/Header  header\nfloat32 voltage\nfloat32 temperature\n\
                 float32 current\nfloat32 charge\nfloat32 capacity\nfloat32 design_capacity\nfloat32 percentage\n\
                 uint8   power_supply_status\nuint8   power_supply_health\nuint8   power_supply_technology\n\
                 bool    present\nfloat32[] cell_voltage\nfloat32[] cell_temperature\nstring  location\nstring  serial_number\n{}",
                ros2_header_def()
            )
            .as_bytes(),
        )
        .unwrap();
    let joints = w
        .add_schema(
            "sensor_msgs/msg/JointState",
            "ros2msg",
            format!(
                "std_msgs/Header header\nstring[] name\nfloat64[] position\nfloat64[] velocity\nfloat64[] effort\n{}",
                ros2_header_def()
            )
            .as_bytes(),
        )
        .unwrap();
    let twist = w
        .add_schema(
            "geometry_msgs/msg/TwistStamped",
            "ros2msg",
            format!(
                "std_msgs/Header header\nTwist twist\n{}{SEP}MSG: geometry_msgs/Twist\nVector3  linear\nVector3  angular\n\
                 {SEP}MSG: geometry_msgs/Vector3\nfloat64 x 0\nfloat64 y\nfloat64 z\n",
                ros2_header_def()
            )
            .as_bytes(),
        )
        .unwrap();
    // Strings before numbers, a bounded string, a fixed array, a nested array.
    let mixed = w
        .add_schema(
            "lab_msgs/msg/Mixed",
            "ros2msg",
            b"string<=8 label\nint8 flag\nfloat64 value\nuint8[] blob\nfloat32[3] xyz\nPair[] pairs\n\
              ================================================================================\n\
              MSG: lab_msgs/Pair\nstring key\nfloat64 v\n",
        )
        .unwrap();
    let float1 = w
        .add_schema("std_msgs/Float64", "ros1msg", b"float64 data\n")
        .unwrap();
    let json = w
        .add_schema("Esc", "jsonschema", b"{\"type\": \"object\"}")
        .unwrap();
    let ch_battery = w.add_channel(battery, "/battery", "cdr", &no_meta).unwrap();
    let ch_joints = w
        .add_channel(joints, "/joint_states", "cdr", &no_meta)
        .unwrap();
    let ch_twist = w.add_channel(twist, "/cmd_vel", "cdr", &no_meta).unwrap();
    let ch_mixed = w.add_channel(mixed, "/mixed", "cdr", &no_meta).unwrap();
    let ch_float = w
        .add_channel(float1, "/ros1_current", "ros1", &no_meta)
        .unwrap();
    let ch_json = w.add_channel(json, "/esc", "json", &no_meta).unwrap();
    let ch_proto = w.add_channel(0, "/camera", "protobuf", &no_meta).unwrap();
    let mut seq = 0;
    let mut put =
        |w: &mut mcap::Writer<std::io::Cursor<Vec<u8>>>, ch: u16, ns: u64, data: &[u8]| {
            seq += 1;
            w.write_to_known_channel(
                &mcap::records::MessageHeader {
                    channel_id: ch,
                    sequence: seq,
                    log_time: ns,
                    publish_time: ns,
                },
                data,
            )
            .unwrap();
        };
    for k in 0..21u64 {
        // /cmd_vel at 20 Hz for 1 s, stamped; logged 1 ms later.
        let stamp = T0 + k * 50_000_000;
        let mut c = Cdr::new();
        c.header(stamp as i64, "base_link");
        c.f64(0.05 * k as f64)
            .f64(0.0)
            .f64(0.0)
            .f64(0.0)
            .f64(0.0)
            .f64(-0.5);
        put(&mut w, ch_twist, stamp + 1_000_000, &c.0);
        if k % 4 == 0 {
            // /battery at 5 Hz.
            let mut c = Cdr::new();
            c.header(stamp as i64, "");
            c.f32(12.5)
                .f32(25.0)
                .f32(-1.0 - k as f32 / 4.0)
                .f32(0.0)
                .f32(0.0)
                .f32(0.0)
                .f32(0.9);
            c.u8(2).u8(1).u8(3).u8(0);
            c.u32(1).f32(4.125).u32(0).str("").str("SN");
            put(&mut w, ch_battery, stamp, &c.0);
            // /joint_states: names (strings) then float64 arrays (aligned to 8).
            let mut c = Cdr::new();
            c.header(stamp as i64, "x");
            c.u32(2).str("left").str("right_w");
            c.f64s(&[0.5, 0.25])
                .f64s(&[k as f64, -(k as f64)])
                .f64s(&[0.125, 0.0625]);
            put(&mut w, ch_joints, stamp, &c.0);
        }
    }
    for k in 0..2u64 {
        let mut c = Cdr::new();
        c.str("abc").u8((-3i8) as u8).f64(6.5 + k as f64);
        c.u32(3).u8(1).u8(2).u8(3);
        c.f32(1.0).f32(2.0).f32(3.0);
        c.u32(1).str("k").f64(9.75);
        put(&mut w, ch_mixed, T0 + k * 500_000_000, &c.0);
        put(
            &mut w,
            ch_float,
            T0 + k * 500_000_000,
            &(0.5 + k as f64).to_le_bytes(),
        );
        let esc = format!(
            "{{\"esc_count\": 2, \"esc\": [{{\"esc_current\": {}}}, {{\"esc_current\": 2.5}}], \"ok\": true, \"name\": \"x\"}}",
            1.5 + k as f64
        );
        put(&mut w, ch_json, T0 + k * 500_000_000, esc.as_bytes());
        put(&mut w, ch_proto, T0 + k * 500_000_000, &[1, 2, 3]);
    }
    w.finish().unwrap();
    w.into_inner().into_inner()
}

#[test]
fn mcap_with_ros2_cdr_ros1_and_json_channels() {
    for compression in [
        Some(mcap::Compression::Zstd),
        Some(mcap::Compression::Lz4),
        None,
    ] {
        let file = write_mcap(compression);
        assert_eq!(detect(&file), Format::Mcap);
        let log = decode(&file, &opts()).unwrap();
        assert_eq!(log.format, Format::Mcap);
        assert_eq!(log.start_time_abs_s, Some(1.7e9));

        let cmd = topic(&log, "/cmd_vel");
        assert_eq!(cmd.type_name, "geometry_msgs/msg/TwistStamped");
        assert_eq!(cmd.messages, 21);
        assert!(close(cmd.rate_hz.unwrap(), 20.0));
        assert!(close(topic(&log, "/battery").rate_hz.unwrap(), 5.0));
        assert_eq!(topic(&log, "/camera").messages, 2);

        // Header stamps, not log times (1 ms later).
        let vx = series(&log, "/cmd_vel/twist/linear/x");
        assert_eq!(vx.t_s[2], 0.1);
        assert_eq!(vx.values[20], 0.05 * 20.0);
        assert_eq!(
            series(&log, "/cmd_vel/twist/angular/z").values,
            vec![-0.5; 21]
        );
        assert_eq!(series(&log, "/cmd_vel/header/stamp").values[0], 1.7e9);

        let current = series(&log, "/battery/current");
        assert_eq!(current.values, vec![-1.0, -2.0, -3.0, -4.0, -5.0, -6.0]);
        assert_eq!(current.t_s[1], 0.2);
        assert_eq!(series(&log, "/battery/voltage").values[0], 12.5);
        assert_eq!(series(&log, "/battery/present").values[0], 0.0);
        assert_eq!(series(&log, "/battery/cell_voltage[0]").values[0], 4.125);

        // Strings before float64 arrays: the alignment holds.
        assert_eq!(series(&log, "/joint_states/position[1]").values[0], 0.25);
        assert_eq!(
            series(&log, "/joint_states/right_w/velocity").values[1],
            -4.0
        );
        assert_eq!(series(&log, "/joint_states/left/effort").values[0], 0.125);
        assert_eq!(series(&log, "/joint_states/effort[1]").values[0], 0.0625);

        assert_eq!(series(&log, "/mixed/flag").values, vec![-3.0, -3.0]);
        assert_eq!(series(&log, "/mixed/value").values, vec![6.5, 7.5]);
        assert_eq!(series(&log, "/mixed/xyz[2]").values, vec![3.0, 3.0]);
        assert_eq!(series(&log, "/mixed/pairs[0]/v").values, vec![9.75, 9.75]);
        assert!(
            !log.series
                .iter()
                .any(|s| s.name.contains("blob") || s.name.contains("label"))
        );

        assert_eq!(series(&log, "/ros1_current/data").values, vec![0.5, 1.5]);
        assert_eq!(
            series(&log, "/esc/esc[0]/esc_current").values,
            vec![1.5, 2.5]
        );
        assert_eq!(series(&log, "/esc/ok").values, vec![1.0, 1.0]);
        assert_eq!(series(&log, "/esc/esc_count").t_s, vec![0.0, 0.5]);
        assert!(
            log.warnings
                .iter()
                .any(|w| w.contains("/camera") && w.contains("protobuf")),
            "{:?}",
            log.warnings
        );

        let roles = suggest_roles(&log);
        let role = |r: &str| roles.iter().find(|(k, _)| k == r).map(|(_, v)| v.as_str());
        assert_eq!(role("total"), Some("/battery/current"));
        assert_eq!(role("vx"), Some("/cmd_vel/twist/linear/x"));
        assert_eq!(role("omega"), Some("/cmd_vel/twist/angular/z"));
        assert_eq!(
            role("wheel_speed:left"),
            Some("/joint_states/left/velocity")
        );
    }
}

#[test]
fn mcap_truncated_or_corrupt_is_a_clean_error() {
    let file = write_mcap(Some(mcap::Compression::Zstd));
    for cut in [8, 12, 40, 300] {
        let err = decode(&file[..cut], &opts()).unwrap_err();
        assert_clean_error(&err, &Format::Mcap);
    }
    // Cut late: what was read, and a warning.
    let log = decode(&file[..file.len() * 2 / 3], &opts()).unwrap();
    assert!(
        log.warnings.iter().any(|w| w.contains("ends early")),
        "{:?}",
        log.warnings
    );
    assert!(topic(&log, "/cmd_vel").messages > 0);

    // A chunk claiming 4 GB uncompressed: refused, not allocated. The first chunk record
    // (op 0x06) follows the header record; its uncompressed size is at +1+8+16.
    let mut huge = file.clone();
    let chunk = find(&huge, &[0x06]).unwrap();
    let mut at = 8;
    while huge[at] != 0x06 {
        let len = u64::from_le_bytes(huge[at + 1..at + 9].try_into().unwrap()) as usize;
        at += 9 + len;
    }
    assert!(chunk <= at);
    huge[at + 9 + 16..at + 9 + 24].copy_from_slice(&(4u64 << 30).to_le_bytes());
    let err = decode(&huge, &opts()).unwrap_err();
    assert_clean_error(&err, &Format::Mcap);
    assert!(err.message.contains("limit"), "{err}");

    // A record length of 2^60.
    let mut len = file.clone();
    len[9..17].copy_from_slice(&(1u64 << 60).to_le_bytes());
    assert_clean_error(&decode(&len, &opts()).unwrap_err(), &Format::Mcap);
}

// ---------------------------------------------------------------------------------------
// PX4 ULog: a header, B flag bits, F formats, I info, A subscriptions, D data, L logs.

fn ulog_msg(kind: u8, body: &[u8]) -> Vec<u8> {
    let mut out = (body.len() as u16).to_le_bytes().to_vec();
    out.push(kind);
    out.extend(body);
    out
}

fn ulog_sub(multi: u8, id: u16, name: &str) -> Vec<u8> {
    let mut b = vec![multi];
    b.extend(id.to_le_bytes());
    b.extend(name.as_bytes());
    ulog_msg(b'A', &b)
}

fn ulog_data(id: u16, data: &[u8]) -> Vec<u8> {
    let mut b = id.to_le_bytes().to_vec();
    b.extend(data);
    ulog_msg(b'D', &b)
}

/// (the whole log, the byte where the data section starts)
fn write_ulog() -> (Vec<u8>, usize) {
    let mut out = b"ULog\x01\x12\x35".to_vec();
    out.push(1);
    out.extend(1_000_000u64.to_le_bytes());
    let mut flags = vec![0u8; 16];
    flags.extend([0u8; 24]);
    out.extend(ulog_msg(b'B', &flags));
    for f in [
        "battery_status:uint64_t timestamp;float voltage_v;float current_a;float remaining;uint8_t connected;uint8_t[3] _padding0;",
        "esc_report:uint64_t timestamp;int32_t esc_rpm;float esc_voltage;float esc_current;uint8_t esc_address;uint8_t[3] _padding0;",
        "esc_status:uint64_t timestamp;uint16_t counter;uint8_t esc_count;uint8_t esc_connectiontype;uint8_t[4] _padding0;esc_report[4] esc;",
        "vehicle_attitude:uint64_t timestamp;float[4] q;char[8] name;bool ok;",
        "huge:uint64_t timestamp;double[100000000] x;",
    ] {
        out.extend(ulog_msg(b'F', f.as_bytes()));
    }
    let mut info = vec![13u8];
    info.extend(b"char[4] ver_x");
    info.extend(b"v1.2");
    out.extend(ulog_msg(b'I', &info));
    let data_start = out.len();
    out.extend(ulog_sub(0, 0, "battery_status"));
    out.extend(ulog_sub(0, 1, "esc_status"));
    out.extend(ulog_sub(0, 2, "vehicle_attitude"));
    out.extend(ulog_sub(1, 3, "battery_status"));
    out.extend(ulog_sub(0, 4, "huge"));
    for k in 0..21u64 {
        let us = 1_000_000 + k * 50_000;
        // esc_status at 20 Hz: two ESCs of four.
        let mut d = us.to_le_bytes().to_vec();
        d.extend((k as u16).to_le_bytes());
        d.push(2);
        d.push(1);
        d.extend([0u8; 4]);
        for e in 0..4u32 {
            d.extend(us.to_le_bytes());
            d.extend((1000 * e as i32).to_le_bytes());
            d.extend(16.0f32.to_le_bytes());
            d.extend((0.5 * (e + 1) as f32 + k as f32).to_le_bytes());
            d.push(e as u8);
            d.extend([0u8; 3]);
        }
        out.extend(ulog_data(1, &d));
        if k % 2 == 0 {
            // battery_status at 10 Hz, the trailing padding left out (as PX4 does).
            let mut d = us.to_le_bytes().to_vec();
            d.extend(15.5f32.to_le_bytes());
            d.extend((2.0 + k as f32 / 2.0).to_le_bytes());
            d.extend(0.75f32.to_le_bytes());
            d.push(1);
            out.extend(ulog_data(0, &d));
        }
        if k == 10 {
            let mut l = vec![b'6'];
            l.extend(us.to_le_bytes());
            l.extend(b"armed");
            out.extend(ulog_msg(b'L', &l));
        }
    }
    for k in 0..2u64 {
        let us = 1_200_000 + k * 500_000;
        let mut d = us.to_le_bytes().to_vec();
        for q in [1.0f32, 0.0, 0.0, 0.5] {
            d.extend(q.to_le_bytes());
        }
        d.extend(b"imu\0\0\0\0\0");
        d.push(1);
        out.extend(ulog_data(2, &d));
        let mut d = us.to_le_bytes().to_vec();
        d.extend(16.0f32.to_le_bytes());
        d.extend(9.0f32.to_le_bytes());
        d.extend(0.5f32.to_le_bytes());
        d.extend([1u8, 0, 0, 0]);
        out.extend(ulog_data(3, &d));
    }
    (out, data_start)
}

#[test]
fn ulog_formats_nested_arrays_padding_and_instances() {
    let (log_bytes, _) = write_ulog();
    assert_eq!(detect(&log_bytes), Format::ULog);
    let log = decode(&log_bytes, &opts()).unwrap();
    assert_eq!(log.format, Format::ULog);
    assert_eq!(log.start_time_abs_s, Some(1.0));

    let esc = topic(&log, "esc_status");
    assert_eq!(esc.messages, 21);
    assert!(close(esc.rate_hz.unwrap(), 20.0));
    assert!(close(topic(&log, "battery_status").rate_hz.unwrap(), 10.0));
    assert_eq!(topic(&log, "battery_status.01").messages, 2);
    assert_eq!(topic(&log, "battery_status.01").type_name, "battery_status");

    let current = series(&log, "battery_status/current_a");
    assert_eq!(current.t_s.len(), 11);
    assert_eq!(current.t_s[1], 0.1);
    assert_eq!(current.values[2], 4.0);
    assert_eq!(series(&log, "battery_status/voltage_v").values[0], 15.5);
    assert_eq!(series(&log, "battery_status/connected").values[0], 1.0);
    assert_eq!(
        series(&log, "battery_status.01/current_a").values,
        vec![9.0, 9.0]
    );
    assert_eq!(
        series(&log, "battery_status.01/current_a").t_s,
        vec![0.2, 0.7]
    );
    assert_eq!(
        series(&log, "esc_status/esc[1]/esc_current").values[3],
        1.0 + 3.0
    );
    assert_eq!(series(&log, "esc_status/esc[3]/esc_rpm").values[0], 3000.0);
    assert_eq!(series(&log, "esc_status/esc[2]/esc_address").values[0], 2.0);
    assert_eq!(series(&log, "esc_status/esc_count").values[0], 2.0);
    assert_eq!(series(&log, "vehicle_attitude/q[3]").values, vec![0.5, 0.5]);
    assert_eq!(series(&log, "vehicle_attitude/ok").values, vec![1.0, 1.0]);
    assert!(!log.series.iter().any(|s| s.name.contains("_padding")
        || s.name.contains("name")
        || s.name == "battery_status/timestamp"));
    assert!(
        log.warnings.iter().any(|w| w.contains("huge")),
        "{:?}",
        log.warnings
    );

    let roles = suggest_roles(&log);
    let role = |r: &str| roles.iter().find(|(k, _)| k == r).map(|(_, v)| v.as_str());
    assert_eq!(role("total"), Some("battery_status/current_a"));
    assert_eq!(role("voltage"), Some("battery_status/voltage_v"));
    assert_eq!(role("M1"), Some("esc_status/esc[0]/esc_current"));
    assert_eq!(role("M2"), Some("esc_status/esc[1]/esc_current"));
    // Only esc_count (2) ESCs.
    assert_eq!(role("M3"), None);

    let info = info_text(&log);
    assert!(
        info.contains("PX4 ULog") && info.contains("esc_status"),
        "{info}"
    );
}

#[test]
fn ulog_truncated_or_corrupt_is_a_clean_error() {
    let (bytes, data_start) = write_ulog();
    for cut in [3, 10, 20, 100, data_start - 5] {
        let err = decode(&bytes[..cut], &opts()).unwrap_err();
        assert_clean_error(&err, &if cut < 7 { Format::Csv } else { Format::ULog });
    }
    // Cut in the data: what came before, and a warning.
    let log = decode(&bytes[..bytes.len() - 30], &opts()).unwrap();
    assert!(
        log.warnings.iter().any(|w| w.contains("ends inside")),
        "{:?}",
        log.warnings
    );
    // Unknown incompatible flags: refused.
    let mut bad = bytes.clone();
    bad[16 + 3 + 8] = 0x02;
    assert_clean_error(&decode(&bad, &opts()).unwrap_err(), &Format::ULog);
    // A format that is not text.
    let mut bad = bytes.clone();
    let f = find(&bad, b"battery_status:").unwrap();
    bad[f + 3] = 0xff;
    assert_clean_error(&decode(&bad, &opts()).unwrap_err(), &Format::ULog);
}

// ---------------------------------------------------------------------------------------
// JSON, gzip, CSV, detection.

#[test]
fn json_lines_flatten_nested_objects_by_slash() {
    let text = "{\"t\": 0.0, \"current\": 1.5, \"motors\": {\"m1\": 0.5, \"m2\": 0.25}, \"ok\": true, \"mode\": \"auto\"}\n\
                {\"t\": 0.1, \"current\": 1.75, \"motors\": {\"m1\": 0.75, \"m2\": 0.5}, \"ok\": false, \"mode\": \"auto\"}\n\
                \n{\"t\": 0.2, \"current\": 2.0, \"motors\": {\"m1\": 1.0, \"m2\": 0.75}, \"ok\": true, \"arr\": [1, 2]}\n";
    assert_eq!(detect(text.as_bytes()), Format::JsonLines);
    let log = decode(text.as_bytes(), &opts()).unwrap();
    assert_eq!(log.format, Format::JsonLines);
    assert_eq!(series(&log, "current").values, vec![1.5, 1.75, 2.0]);
    assert_eq!(series(&log, "current").t_s, vec![0.0, 0.1, 0.2]);
    assert_eq!(series(&log, "motors/m2").values, vec![0.25, 0.5, 0.75]);
    assert_eq!(series(&log, "ok").values, vec![1.0, 0.0, 1.0]);
    assert_eq!(series(&log, "arr[1]").values, vec![2.0]);
    assert!(!log.series.iter().any(|s| s.name == "mode" || s.name == "t"));
    assert!(close(log.topics[0].rate_hz.unwrap(), 10.0));

    // Unix ms stamps, a `topic` key.
    let text = "{\"timestamp\": 1700000000000, \"topic\": \"/battery\", \"current\": 3}\n\
                {\"timestamp\": 1700000000250, \"topic\": \"/battery\", \"current\": 4}\n\
                {\"timestamp\": 1700000000500, \"topic\": \"/odom\", \"vx\": 0.5}\n";
    let log = decode(text.as_bytes(), &opts()).unwrap();
    assert_eq!(log.start_time_abs_s, Some(1.7e9));
    assert_eq!(series(&log, "/battery/current").t_s, vec![0.0, 0.25]);
    assert_eq!(series(&log, "/odom/vx").t_s, vec![0.5]);
    assert_eq!(topic(&log, "/battery").messages, 2);
    assert!(
        log.warnings.iter().any(|w| w.contains("ms")),
        "{:?}",
        log.warnings
    );

    // A bad line in the middle: an error naming the line; the last line cut: a warning.
    let bad = "{\"t\": 0, \"a\": 1}\n{\"t\": 1, \"a\": \u{1b}oops}\n{\"t\": 2, \"a\": 3}\n";
    let err = decode(bad.as_bytes(), &opts()).unwrap_err();
    assert_clean_error(&err, &Format::JsonLines);
    assert!(err.message.contains("line 2"), "{err}");
    let cut = "{\"t\": 0, \"a\": 1}\n{\"t\": 1, \"a\": 2}\n{\"t\": 2, \"a\"";
    let log = decode(cut.as_bytes(), &opts()).unwrap();
    assert_eq!(series(&log, "a").values, vec![1.0, 2.0]);
    assert!(!log.warnings.is_empty());
    let no_time = "{\"x\": 0, \"a\": 1}\n{\"x\": 1, \"a\": 2}\n";
    assert_clean_error(
        &decode(no_time.as_bytes(), &opts()).unwrap_err(),
        &Format::JsonLines,
    );
}

#[test]
fn column_json_in_its_three_shapes() {
    let doc =
        br#"{"t": [0, 0.5, 1.0], "a": [1, 2, 3], "nested": {"b": [4, null, 6]}, "units": "SI"}"#;
    assert_eq!(detect(doc), Format::JsonColumns);
    let log = decode(doc, &opts()).unwrap();
    assert_eq!(series(&log, "a").values, vec![1.0, 2.0, 3.0]);
    assert_eq!(series(&log, "a").t_s, vec![0.0, 0.5, 1.0]);
    assert_eq!(series(&log, "nested/b").values, vec![4.0, 6.0]);
    assert_eq!(series(&log, "nested/b").t_s, vec![0.0, 1.0]);
    assert_eq!(log.topics[0].messages, 3);

    let doc = b"{\n  \"columns\": {\n    \"time\": [10, 11],\n    \"x\": [0.5, 0.25],\n    \"short\": [1]\n  }\n}\n";
    assert_eq!(detect(doc), Format::JsonColumns);
    let log = decode(doc, &opts()).unwrap();
    assert_eq!(log.start_time_abs_s, Some(10.0));
    assert_eq!(series(&log, "x").t_s, vec![0.0, 1.0]);
    assert!(
        log.warnings.iter().any(|w| w.contains("short")),
        "{:?}",
        log.warnings
    );

    let doc = br#"[{"t_s": 0, "a": 1}, {"t_s": 2, "a": 5}]"#;
    assert_eq!(detect(doc), Format::JsonColumns);
    let log = decode(doc, &opts()).unwrap();
    assert_eq!(series(&log, "a").values, vec![1.0, 5.0]);

    let err = decode(&doc[..20], &opts()).unwrap_err();
    assert_clean_error(&err, &Format::JsonColumns);
    let err = decode(br#"{"a": [1, 2]}"#, &opts()).unwrap_err();
    assert_clean_error(&err, &Format::JsonColumns);
}

fn gzip(bytes: &[u8]) -> Vec<u8> {
    let mut enc = flate2::write::GzEncoder::new(Vec::new(), flate2::Compression::fast());
    enc.write_all(bytes).unwrap();
    enc.finish().unwrap()
}

#[test]
fn gzip_of_each_format_round_trips() {
    let bag = sample_bag("lz4");
    let gz = gzip(&bag);
    assert_eq!(detect(&gz), Format::Gzip(Box::new(Format::Ros1Bag)));
    let plain = decode(&bag, &opts()).unwrap();
    let log = decode(&gz, &opts()).unwrap();
    assert_eq!(log.format, Format::Gzip(Box::new(Format::Ros1Bag)));
    assert_eq!(log.series, plain.series);
    assert_eq!(log.topics, plain.topics);
    assert!(info_text(&log).contains("gzip (ROS 1 bag)"));

    let mcap = write_mcap(None);
    assert_eq!(detect(&gzip(&mcap)), Format::Gzip(Box::new(Format::Mcap)));
    assert_eq!(
        decode(&gzip(&mcap), &opts()).unwrap().series,
        decode(&mcap, &opts()).unwrap().series
    );
    let (ulog, _) = write_ulog();
    assert_eq!(
        decode(&gzip(&ulog), &opts()).unwrap().series,
        decode(&ulog, &opts()).unwrap().series
    );
    let lines = b"{\"t\": 0, \"a\": 1}\n{\"t\": 1, \"a\": 2}\n";
    assert_eq!(
        detect(&gzip(lines)),
        Format::Gzip(Box::new(Format::JsonLines))
    );
    assert_eq!(
        series(&decode(&gzip(lines), &opts()).unwrap(), "a").values,
        vec![1.0, 2.0]
    );
    // gzip of gzip.
    assert_eq!(
        detect(&gzip(&gzip(lines))),
        Format::Gzip(Box::new(Format::Gzip(Box::new(Format::JsonLines))))
    );

    // Cut short or garbled: an error naming gzip and what is inside.
    let err = decode(&gz[..gz.len() / 2], &opts()).unwrap_err();
    assert!(matches!(err.format, Format::Gzip(_)), "{err}");
    assert!(err.to_string().starts_with("gzip"), "{err}");
    assert!(
        err.to_string().chars().count() < 400 && !err.to_string().chars().any(char::is_control)
    );
    let mut bad = gz.clone();
    let n = bad.len();
    for b in &mut bad[n - 8..] {
        *b ^= 0xff;
    }
    let err = decode(&bad, &opts()).unwrap_err();
    assert!(err.to_string().starts_with("gzip"), "{err}");
}

#[test]
fn csv_goes_through_the_csv_parser() {
    let text = b"time_s,I1 [A],I2 [A],speed\n0,1.5,2.5,0.1\n0.5,1.75,2.25,0.2\n1.0,2,2,0.3\n";
    assert_eq!(detect(text), Format::Csv);
    let log = decode(text, &opts()).unwrap();
    assert_eq!(log.format, Format::Csv);
    assert_eq!(series(&log, "I1 [A]").values, vec![1.5, 1.75, 2.0]);
    assert_eq!(series(&log, "speed").t_s, vec![0.0, 0.5, 1.0]);
}

#[test]
fn detect_by_magic_bytes_only() {
    assert_eq!(detect(b"#ROSBAG V2.0\nrest"), Format::Ros1Bag);
    assert_eq!(detect(b"\x89MCAP0\r\n\x01"), Format::Mcap);
    assert_eq!(detect(b"SQLite format 3\0\x10\x00"), Format::Ros2Db3);
    assert_eq!(detect(b"ULog\x01\x12\x35\x01"), Format::ULog);
    assert_eq!(detect(b"  \n{\"t\": 1}\n{\"t\": 2}\n"), Format::JsonLines);
    assert_eq!(detect(b"{\"t\": 1}"), Format::JsonLines);
    assert_eq!(detect(b"{\n \"t\": [1]\n}"), Format::JsonColumns);
    assert_eq!(detect(b"[{\"t\": 1}]"), Format::JsonColumns);
    assert_eq!(detect(b"t;I1\n0;1\n"), Format::Csv);
    assert_eq!(detect(b"\x00\x00\x00\x01\xff"), Format::Unknown);
    assert_eq!(detect(b"#ROSBAG V1.2\n\x00\x01"), Format::Unknown);
    assert_eq!(detect(&[0x1f, 0x8b, 0, 0]), Format::Unknown);
    let db3 = decode(b"SQLite format 3\0\x10\x00", &opts()).unwrap_err();
    assert_clean_error(&db3, &Format::Ros2Db3);
    // The bytes alone are not decoded here: the service reads the SQLite tables
    // (`omnisim::rosbag2`, tests/logformats_db3.rs).
    assert!(db3.message.contains("by the service"), "{db3}");
    let unknown = decode(b"\x00\x00\x00\x01\xff\x1b[31m", &opts()).unwrap_err();
    assert_clean_error(&unknown, &Format::Unknown);
}

#[test]
fn hostile_bytes_never_panic() {
    // Every prefix and a sweep of single-byte corruptions of each binary format: an error
    // or a log, never a panic.
    let (ulog, _) = write_ulog();
    let files = [
        sample_bag("lz4"),
        sample_bag("bz2"),
        write_mcap(Some(mcap::Compression::Zstd)),
        ulog,
    ];
    for file in &files {
        for cut in (0..file.len()).step_by(97) {
            let _ = decode(&file[..cut], &opts());
        }
        for at in (0..file.len()).step_by(61) {
            let mut bad = file.clone();
            bad[at] ^= 0xa5;
            if let Err(e) = decode(&bad, &opts()) {
                let text = e.to_string();
                assert!(
                    text.chars().count() < 400 && !text.chars().any(char::is_control),
                    "{text:?}"
                );
            }
        }
    }
}

#[test]
fn info_text_is_short_and_readable() {
    let log = decode(&sample_bag("lz4"), &opts()).unwrap();
    let text = info_text(&log);
    println!("{text}");
    assert!(
        text.starts_with("Format:    ROS 1 bag\nDuration:  1.000 s\n"),
        "{text}"
    );
    assert!(text.contains("/battery"), "{text}");
}

// ---------------------------------------------------------------------------------------
// Over HTTP (issue 25): a bag is uploaded as it is, read by its magic bytes whatever its
// content type, and gives the same experiment as its own CSV export; the preview names the
// format and lists the topics; a file of no known format, or a bag with no current, is a
// 422 that names the format and never echoes bytes.

use crate::common;

/// The sample bag's currents as a CSV export: the battery current (2 Hz, on its own
/// stamps) and the cmd_vel twist interpolated onto them, as the bridge puts them.
fn sample_bag_export() -> String {
    let mut csv = String::from("time_s,/battery/current,/battery/voltage\n");
    for k in 0..3 {
        let t = 0.5 * k as f64;
        csv.push_str(&format!("{t},{},{}\n", -2.5 - k as f64, 24.0 - k as f64));
    }
    csv
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_bag_uploaded_as_it_is_gives_the_same_experiment_as_its_csv_export() {
    let app = common::spawn_app();
    let bag = sample_bag("lz4");
    let preview = app
        .post_raw(
            "/api/experiments/preview",
            "application/octet-stream",
            bag.clone(),
        )
        .await;
    assert_eq!(preview.status, 200, "{}", preview.text);
    let p = preview.json();
    assert_eq!(p["format"], "ROS 1 bag");
    let topics: Vec<&str> = p["topics"]
        .as_array()
        .unwrap()
        .iter()
        .map(|t| t["name"].as_str().unwrap())
        .collect();
    assert!(
        topics.contains(&"/battery") && topics.contains(&"/cmd_vel"),
        "{topics:?}"
    );
    assert_eq!(p["columns"]["total"], "/battery/current", "{p}");
    assert_eq!(p["columns"]["voltage"], "/battery/voltage");
    // The bag, whatever it is called, and its export.
    let from_bag = app
        .post_raw("/api/experiments?name=robot.csv", "text/csv", bag.clone())
        .await;
    assert_eq!(from_bag.status, 201, "{}", from_bag.text);
    let from_csv = app
        .post_raw(
            "/api/experiments?name=export.csv",
            "text/csv",
            sample_bag_export().into_bytes(),
        )
        .await;
    assert_eq!(from_csv.status, 201, "{}", from_csv.text);
    let series = |id: &str| {
        let app = &app;
        let id = id.to_string();
        async move {
            app.get(&format!("/api/experiments/{id}/series?format=json"))
                .await
                .json()
        }
    };
    let a = series(from_bag.json()["id"].as_str().unwrap()).await;
    let b = series(from_csv.json()["id"].as_str().unwrap()).await;
    for column in ["t_s", "total_a", "voltage_v"] {
        assert_eq!(a["data"][column], b["data"][column], "{column}: {a} vs {b}");
    }
    assert_eq!(a["data"]["t_s"], serde_json::json!([0.0, 0.5, 1.0]));
    // The twist of cmd_vel is kept for a trajectory from the log.
    let stored = app
        .get(&format!(
            "/api/experiments/{}",
            from_bag.json()["id"].as_str().unwrap()
        ))
        .await
        .json();
    let kept = stored["kept_columns"].to_string();
    assert!(kept.contains("/cmd_vel/twist/linear/x"), "{kept}");

    // A mapping names the series for a role, as it names CSV headers.
    let mapped = app
        .post_raw(
            "/api/experiments/preview?columns=%7B%22M1%22%3A%22%2Fmotor_current%2Fdata%22%7D",
            "application/octet-stream",
            bag.clone(),
        )
        .await;
    assert_eq!(mapped.status, 200, "{}", mapped.text);
    assert_eq!(mapped.json()["columns"]["M1"], "/motor_current/data");

    // No known format: a short refusal, no bytes echoed.
    let mut junk = vec![0u8, 159, 146, 150, 1, 2, 3, 255];
    junk.extend(std::iter::repeat_n(7u8, 4000));
    let refused = app
        .post_raw("/api/experiments", "application/octet-stream", junk)
        .await;
    assert_eq!(refused.status, 422, "{}", refused.text);
    assert!(refused.text.len() < 1000, "{}", refused.text);
    assert_eq!(refused.error_path(), "file");
    // A bag whose topics hold no current: the refusal lists what there is.
    let no_current = app
        .post_raw(
            "/api/experiments/preview?columns=%7B%22M1%22%3A%22%2Fno%2Fsuch%22%7D",
            "application/octet-stream",
            bag,
        )
        .await;
    assert_eq!(no_current.status, 422, "{}", no_current.text);
    let message = no_current.json()["error"]["message"]
        .as_str()
        .unwrap()
        .to_string();
    assert!(
        message.contains("ROS 1 bag") && message.contains("/battery"),
        "{message}"
    );
    assert!(
        !message.chars().any(|c| c.is_control() && c != '\n'),
        "{message}"
    );
}

/// A bag over the 8 MiB at which an upload is spooled to disk: `/motor_current`
/// (std_msgs/Float64, 50 Hz for 10 s) and an unrecognised `/imu` (`float64[64]`, 2 kHz)
/// that makes the bulk, in uncompressed and lz4 chunks.
fn big_bag() -> Vec<u8> {
    let conns = [
        Conn {
            id: 0,
            topic: "/motor_current",
            type_name: "std_msgs/Float64",
            definition: "float64 data\n".into(),
        },
        Conn {
            id: 1,
            topic: "/imu",
            type_name: "lab_msgs/Raw",
            definition: "float64[64] v\n".into(),
        },
    ];
    let mut chunks: Vec<Chunk<'_>> = Vec::new();
    for second in 0..10u64 {
        let mut messages = Vec::new();
        for k in 0..2000u64 {
            let ns = T0 + second * 1_000_000_000 + k * 500_000;
            if k % 40 == 0 {
                let i = second * 50 + k / 40;
                messages.push((0, ns, (0.5 + 0.25 * i as f64).to_le_bytes().to_vec()));
            }
            let data: Vec<u8> = (0..64).flat_map(|j| (j as f64).to_le_bytes()).collect();
            messages.push((1, ns, data));
        }
        chunks.push((if second == 3 { "lz4" } else { "none" }, messages));
    }
    write_bag(&conns, &chunks)
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_bag_past_the_spool_size_is_read_from_disk_and_stored_whole() {
    let bag = big_bag();
    assert!(bag.len() > 9 << 20, "{} bytes", bag.len());
    // Streamed or from bytes, the same log.
    let from_bytes = decode(&bag, &opts()).unwrap();
    let streamed = omnisim::analysis::logformats::decode_ros1_stream(&bag[..], &opts()).unwrap();
    assert_eq!(from_bytes, streamed);

    let app = common::spawn_app();
    let columns = "%7B%22M1%22%3A%22%2Fmotor_current%2Fdata%22%7D";
    let raw = app
        .post_raw(
            &format!("/api/experiments?columns={columns}"),
            "application/octet-stream",
            bag.clone(),
        )
        .await;
    assert_eq!(raw.status, 201, "{}", raw.text);
    let meta = serde_json::json!({"columns": {"M1": "/motor_current/data"}});
    let multipart = app.upload_multipart("run.bag", &bag, Some(&meta)).await;
    assert_eq!(multipart.status, 201, "{}", multipart.text);
    for up in [raw, multipart] {
        let id = up.json()["id"].as_str().unwrap().to_string();
        assert_eq!(up.json()["samples"], 500, "{}", up.text);
        let s = app
            .get(&format!("/api/experiments/{id}/series?format=json"))
            .await
            .json();
        let t = common::numbers(&s["data"]["t_s"]);
        let m1 = common::numbers(&s["data"]["M1_a"]);
        assert_eq!(t.len(), 500);
        for i in [0usize, 1, 199, 499] {
            assert!((t[i] - 0.02 * i as f64).abs() < 1e-9, "{}", t[i]);
            assert_eq!(m1[i], 0.5 + 0.25 * i as f64);
        }
        // The unselected topic is listed, not decoded (no column of it is kept).
        let stored = app.get(&format!("/api/experiments/{id}")).await.json();
        assert!(
            !stored["kept_columns"].to_string().contains("/imu"),
            "{}",
            stored["kept_columns"]
        );
        // The original file, stored from the spool a chunk at a time, byte for byte.
        let file = app.get_bytes(&format!("/api/experiments/{id}/file")).await;
        assert_eq!(file.status, 200);
        assert!(file.body == bag, "the stored file differs from the upload");
    }
    // The preview reads it from disk too, and lists both topics.
    let preview = app
        .post_raw(
            &format!("/api/experiments/preview?columns={columns}"),
            "application/octet-stream",
            bag.clone(),
        )
        .await;
    assert_eq!(preview.status, 200, "{}", preview.text);
    let p = preview.json();
    assert_eq!(p["format"], "ROS 1 bag");
    assert_eq!(p["size_bytes"], bag.len());
    let imu = p["topics"]
        .as_array()
        .unwrap()
        .iter()
        .find(|t| t["name"] == "/imu")
        .unwrap();
    assert_eq!(imu["messages"], 20_000);
    // Cut inside its last chunk: the messages up to there, and a warning.
    let cut = &bag[..bag.len() - 300_000];
    assert!(cut.len() > 9 << 20, "past the spool size");
    let short = app
        .post_raw(
            &format!("/api/experiments/preview?columns={columns}"),
            "application/octet-stream",
            cut.to_vec(),
        )
        .await;
    assert_eq!(short.status, 200, "{}", short.text);
    assert!(short.text.contains("ends inside"), "{}", short.text);
}

#[test]
fn omnisim_inspect_reads_a_bag_from_its_file() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("robot.bag");
    std::fs::write(&path, big_bag()).unwrap();
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_omnisim"))
        .arg("inspect")
        .arg(&path)
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{text}{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(text.contains("Format:    ROS 1 bag"), "{text}");
    assert!(
        text.contains("/imu") && text.contains("20000 msgs"),
        "{text}"
    );
    assert!(text.contains("/motor_current"), "{text}");
    // Cut short: what was read, and the warning.
    let bag = big_bag();
    std::fs::write(&path, &bag[..bag.len() - 300_000]).unwrap();
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_omnisim"))
        .arg("inspect")
        .arg(&path)
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success());
    assert!(text.contains("ends inside"), "{text}");
}

/// [`big_bag`]'s two topics as an MCAP file (ros1msg channels, uncompressed chunks).
fn big_mcap() -> Vec<u8> {
    let mut w = mcap::WriteOptions::new()
        .compression(None)
        .create(std::io::Cursor::new(Vec::new()))
        .unwrap();
    let no_meta = Default::default();
    let float = w
        .add_schema("std_msgs/Float64", "ros1msg", b"float64 data\n")
        .unwrap();
    let raw = w
        .add_schema("lab_msgs/Raw", "ros1msg", b"float64[64] v\n")
        .unwrap();
    let current = w
        .add_channel(float, "/motor_current", "ros1", &no_meta)
        .unwrap();
    let imu = w.add_channel(raw, "/imu", "ros1", &no_meta).unwrap();
    let mut seq = 0;
    for k in 0..20_000u64 {
        let ns = T0 + k * 500_000;
        let mut put = |ch: u16, data: &[u8]| {
            seq += 1;
            w.write_to_known_channel(
                &mcap::records::MessageHeader {
                    channel_id: ch,
                    sequence: seq,
                    log_time: ns,
                    publish_time: ns,
                },
                data,
            )
            .unwrap();
        };
        if k % 40 == 0 {
            put(current, &(0.5 + 0.25 * (k / 40) as f64).to_le_bytes());
        }
        let data: Vec<u8> = (0..64).flat_map(|j| (j as f64).to_le_bytes()).collect();
        put(imu, &data);
    }
    w.finish().unwrap();
    w.into_inner().into_inner()
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn an_mcap_past_the_spool_size_is_read_from_disk_and_stored_whole() {
    let file = big_mcap();
    assert!(file.len() > 9 << 20, "{} bytes", file.len());
    let from_bytes = decode(&file, &opts()).unwrap();
    let streamed = omnisim::analysis::logformats::decode_mcap_stream(&file[..], &opts()).unwrap();
    assert_eq!(from_bytes, streamed);
    let app = common::spawn_app();
    let columns = "%7B%22M1%22%3A%22%2Fmotor_current%2Fdata%22%7D";
    let up = app
        .post_raw(
            &format!("/api/experiments?columns={columns}"),
            "application/octet-stream",
            file.clone(),
        )
        .await;
    assert_eq!(up.status, 201, "{}", up.text);
    let id = up.json()["id"].as_str().unwrap().to_string();
    assert_eq!(up.json()["samples"], 500, "{}", up.text);
    let s = app
        .get(&format!("/api/experiments/{id}/series?format=json"))
        .await
        .json();
    let m1 = common::numbers(&s["data"]["M1_a"]);
    assert_eq!(m1[499], 0.5 + 0.25 * 499.0);
    let stored = app.get_bytes(&format!("/api/experiments/{id}/file")).await;
    assert!(
        stored.body == file,
        "the stored file differs from the upload"
    );
    // Cut short in the middle: the messages up to there, and a warning.
    let cut = &file[..file.len() - 500_000];
    assert!(cut.len() > 9 << 20, "past the spool size");
    let short = app
        .post_raw(
            &format!("/api/experiments/preview?columns={columns}"),
            "application/octet-stream",
            cut.to_vec(),
        )
        .await;
    assert_eq!(short.status, 200, "{}", short.text);
    assert!(short.text.contains("ends early"), "{}", short.text);
}
