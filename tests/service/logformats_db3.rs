//! ROS 2 `.db3` bags (issue 25) written here: the SQLite schema of rosbag2 created with
//! sqlx, CDR messages serialised by a small writer of this file. Decoded with and without
//! a `message_definitions` table, in WAL mode, with definitions of several shapes (nested,
//! arrays, strings); other SQLite files and broken ones are clean errors. Over HTTP: a bag
//! and its own CSV export give the same series, and a `from_experiment` run follows a
//! bag's `cmd_vel`.

use crate::common;

use std::time::Duration;

use omnisim::analysis::logformats::{
    DecodeOptions, DecodedLog, Format, NamedSeries, detect, info_text, suggest_roles,
};
use omnisim::rosbag2::read_db3_async;
use serde_json::{Value, json};
use sqlx::sqlite::{SqliteConnectOptions, SqliteJournalMode};
use sqlx::{Connection, SqliteConnection};

// ---------------------------------------------------------------------------------------
// CDR and a small rosbag2 SQLite writer.

use crate::cdr;
use cdr::Cdr;

const SEP: &str =
    "================================================================================\n";
const T0: i64 = 1_700_000_000_000_000_000;

/// rosbag2's `message_definitions` text (`ros2msg`): the type, then its dependencies.
fn header_deps() -> String {
    format!(
        "{SEP}MSG: std_msgs/msg/Header\n# Standard metadata\nbuiltin_interfaces/Time stamp\nstring frame_id\n\
         {SEP}MSG: builtin_interfaces/msg/Time\nint32 sec\nuint32 nanosec\n"
    )
}

fn vector3_deps() -> String {
    format!("{SEP}MSG: geometry_msgs/msg/Vector3\nfloat64 x\nfloat64 y\nfloat64 z\n")
}

struct Topic {
    id: i64,
    name: &'static str,
    type_name: &'static str,
    definition: String,
}

#[derive(Default)]
struct Bag {
    topics: Vec<Topic>,
    messages: Vec<(i64, i64, Vec<u8>)>,
}

/// How the file is written: Iron and later (`message_definitions`, the topics'
/// `type_description_hash`) or Humble (neither), and its journal mode.
#[derive(Clone, Copy)]
struct Shape {
    definitions: bool,
    wal: bool,
}

async fn write_db3(bag: &Bag, shape: Shape) -> Vec<u8> {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("bag_0.db3");
    let options = SqliteConnectOptions::new()
        .filename(&path)
        .create_if_missing(true)
        .journal_mode(if shape.wal {
            SqliteJournalMode::Wal
        } else {
            SqliteJournalMode::Delete
        });
    let mut conn = SqliteConnection::connect_with(&options).await.unwrap();
    let hash = if shape.definitions {
        ", type_description_hash TEXT NOT NULL"
    } else {
        ""
    };
    for sql in [
        "CREATE TABLE schema(schema_version INTEGER PRIMARY KEY, ros_distro TEXT NOT NULL)".to_string(),
        "CREATE TABLE metadata(id INTEGER PRIMARY KEY, metadata_version INTEGER NOT NULL, metadata TEXT NOT NULL)".to_string(),
        format!(
            "CREATE TABLE topics(id INTEGER PRIMARY KEY, name TEXT NOT NULL, type TEXT NOT NULL, \
             serialization_format TEXT NOT NULL, offered_qos_profiles TEXT NOT NULL{hash})"
        ),
        "CREATE TABLE messages(id INTEGER PRIMARY KEY, topic_id INTEGER NOT NULL, timestamp INTEGER NOT NULL, data BLOB NOT NULL)".to_string(),
        "CREATE INDEX timestamp_idx ON messages (timestamp ASC)".to_string(),
    ] {
        sqlx::query(sqlx::AssertSqlSafe(sql)).execute(&mut conn).await.unwrap();
    }
    if shape.definitions {
        sqlx::query(
            "CREATE TABLE message_definitions(id INTEGER PRIMARY KEY, topic_type TEXT NOT NULL, \
             encoding TEXT NOT NULL, encoded_message_definition TEXT NOT NULL, \
             type_description_hash TEXT NOT NULL)",
        )
        .execute(&mut conn)
        .await
        .unwrap();
    }
    for t in &bag.topics {
        let sql = if shape.definitions {
            "INSERT INTO topics VALUES (?, ?, ?, 'cdr', '- history: 3', 'RIHS01_00')"
        } else {
            "INSERT INTO topics VALUES (?, ?, ?, 'cdr', '- history: 3')"
        };
        sqlx::query(sql)
            .bind(t.id)
            .bind(t.name)
            .bind(t.type_name)
            .execute(&mut conn)
            .await
            .unwrap();
        if shape.definitions {
            sqlx::query(
                "INSERT INTO message_definitions (topic_type, encoding, encoded_message_definition, type_description_hash) VALUES (?, 'ros2msg', ?, 'RIHS01_00')",
            )
            .bind(t.type_name)
            .bind(&t.definition)
            .execute(&mut conn)
            .await
            .unwrap();
        }
    }
    let mut tx = conn.begin().await.unwrap();
    for (topic, ts, data) in &bag.messages {
        sqlx::query("INSERT INTO messages (topic_id, timestamp, data) VALUES (?, ?, ?)")
            .bind(topic)
            .bind(ts)
            .bind(data)
            .execute(&mut *tx)
            .await
            .unwrap();
    }
    tx.commit().await.unwrap();
    conn.close().await.unwrap();
    std::fs::read(&path).unwrap()
}

/// A robot's bag: `/cmd_vel` (geometry_msgs/Twist, no header: record time) at 10 Hz,
/// `/battery` (BatteryState, stamped) at 2 Hz, `/joint_states` with names, `/odom`
/// (nested covariance arrays, a string before the numbers) and `/lab/status`, a type
/// of the lab's own (a string, a nested array of a nested type, a fixed array) that only
/// the file's definitions describe.
fn sample_bag() -> Bag {
    let mut bag = Bag::default();
    bag.topics.push(Topic {
        id: 1,
        name: "/cmd_vel",
        type_name: "geometry_msgs/msg/Twist",
        definition: format!("Vector3  linear\nVector3  angular\n{}", vector3_deps()),
    });
    bag.topics.push(Topic {
        id: 2,
        name: "/battery",
        type_name: "sensor_msgs/msg/BatteryState",
        definition: format!(
            "uint8 POWER_SUPPLY_STATUS_UNKNOWN = 0\nstd_msgs/Header  header\nfloat32 voltage\nfloat32 temperature\n\
             float32 current\nfloat32 charge\nfloat32 capacity\nfloat32 design_capacity\nfloat32 percentage\n\
             uint8   power_supply_status\nuint8   power_supply_health\nuint8   power_supply_technology\n\
             bool    present\nfloat32[] cell_voltage\nfloat32[] cell_temperature\nstring  location\nstring  serial_number\n{}",
            header_deps()
        ),
    });
    bag.topics.push(Topic {
        id: 3,
        name: "/joint_states",
        type_name: "sensor_msgs/msg/JointState",
        definition: format!(
            "std_msgs/Header header\nstring[] name\nfloat64[] position\nfloat64[] velocity\nfloat64[] effort\n{}",
            header_deps()
        ),
    });
    bag.topics.push(Topic {
        id: 4,
        name: "/odom",
        type_name: "nav_msgs/msg/Odometry",
        definition: format!(
            "std_msgs/Header header\nstring child_frame_id\ngeometry_msgs/PoseWithCovariance pose\n\
             geometry_msgs/TwistWithCovariance twist\n{}{SEP}MSG: geometry_msgs/msg/PoseWithCovariance\n\
             Pose pose\nfloat64[36] covariance\n{SEP}MSG: geometry_msgs/msg/Pose\nPoint position\nQuaternion orientation\n\
             {SEP}MSG: geometry_msgs/msg/Point\nfloat64 x\nfloat64 y\nfloat64 z\n\
             {SEP}MSG: geometry_msgs/msg/Quaternion\nfloat64 x 0\nfloat64 y 0\nfloat64 z 0\nfloat64 w 1\n\
             {SEP}MSG: geometry_msgs/msg/TwistWithCovariance\nTwist twist\nfloat64[36] covariance\n\
             {SEP}MSG: geometry_msgs/msg/Twist\nVector3 linear\nVector3 angular\n{}",
            header_deps(),
            vector3_deps()
        ),
    });
    bag.topics.push(Topic {
        id: 5,
        name: "/lab/status",
        type_name: "lab_msgs/msg/Status",
        definition: format!(
            "string<=16 label\nint32 mode\nPair[] pairs\nfloat32[3] temperatures\n\
             {SEP}MSG: lab_msgs/msg/Pair\nstring key\nfloat64 value\n"
        ),
    });
    for k in 0..11i64 {
        // /cmd_vel: vx = 0.1 k m/s, ω = −0.5 rad/s, recorded at T0 + k·0.1 s.
        let mut c = Cdr::new();
        c.f64(0.1 * k as f64)
            .f64(0.0)
            .f64(0.0)
            .f64(0.0)
            .f64(0.0)
            .f64(-0.5);
        bag.messages.push((1, T0 + k * 100_000_000, c.0));
        if k % 5 == 0 {
            // /battery: stamped T0 + j·0.5 s, recorded 3 ms later.
            let j = k / 5;
            let stamp = T0 + j * 500_000_000;
            let mut c = Cdr::new();
            c.header(stamp, "battery");
            c.f32(24.0 - j as f32)
                .f32(25.0)
                .f32(-2.5 - j as f32)
                .f32(0.0)
                .f32(0.0)
                .f32(0.0)
                .f32(0.9);
            c.u8(2).u8(1).u8(3).u8(1);
            c.u32(2).f32(4.125).f32(4.0).u32(0).str("base").str("SN-1");
            bag.messages.push((2, stamp + 3_000_000, c.0));
            // /joint_states: names (strings) then the float64 arrays.
            let mut c = Cdr::new();
            c.header(stamp, "base_link");
            c.strs(&["left_wheel", "right_wheel"]);
            c.f64s(&[0.5, 0.25])
                .f64s(&[j as f64, -(j as f64)])
                .f64s(&[0.125 * j as f64, 0.0625]);
            bag.messages.push((3, stamp + 1_000_000, c.0));
            // /odom: a child frame string, then covariance arrays of 36.
            let mut c = Cdr::new();
            c.header(stamp, "odom").str("base_link");
            c.f64(1.5 * j as f64).f64(-0.25).f64(0.0);
            c.f64(0.0).f64(0.0).f64(0.0).f64(1.0);
            for i in 0..36 {
                c.f64(if i == 0 { 0.01 } else { 0.0 });
            }
            c.f64(0.3).f64(0.0).f64(0.0).f64(0.0).f64(0.0).f64(0.7);
            for i in 0..36 {
                c.f64(if i == 35 { 0.02 } else { 0.0 });
            }
            bag.messages.push((4, stamp + 2_000_000, c.0));
        }
    }
    for k in 0..2i64 {
        let mut c = Cdr::new();
        c.str("run-A").i32(3 - 5 * k as i32);
        c.u32(2).str("kp").f64(1.5).str("ki").f64(0.25 + k as f64);
        c.f32(30.0).f32(31.5).f32(-2.0);
        bag.messages.push((5, T0 + k * 500_000_000, c.0));
    }
    bag
}

fn series<'a>(log: &'a DecodedLog, name: &str) -> &'a NamedSeries {
    log.series
        .iter()
        .find(|s| s.name == name)
        .unwrap_or_else(|| {
            let names: Vec<&str> = log.series.iter().map(|s| s.name.as_str()).collect();
            panic!("no series {name}; have {names:?}")
        })
}

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() < 1e-9
}

// ---------------------------------------------------------------------------------------
// Decoding.

/// What every shape of the sample bag must decode to: the common types' values.
fn check_common_types(log: &DecodedLog) {
    assert_eq!(log.format, Format::Ros2Db3);
    assert_eq!(log.format.name(), "ROS 2 bag (db3, SQLite)");
    assert!(close(log.start_time_abs_s.unwrap(), T0 as f64 / 1e9));
    let vx = series(log, "/cmd_vel/linear/x");
    assert_eq!(vx.t_s.len(), 11);
    for (k, (&t, &v)) in vx.t_s.iter().zip(&vx.values).enumerate() {
        assert!(close(t, 0.1 * k as f64), "{t}");
        assert!(close(v, 0.1 * k as f64), "{v}");
    }
    assert!(
        series(log, "/cmd_vel/angular/z")
            .values
            .iter()
            .all(|&v| v == -0.5)
    );
    // Stamped topics are on their header stamps, not their record times.
    let current = series(log, "/battery/current");
    assert_eq!(current.t_s, vec![0.0, 0.5, 1.0]);
    assert_eq!(current.values, vec![-2.5, -3.5, -4.5]);
    assert_eq!(
        series(log, "/battery/voltage").values,
        vec![24.0, 23.0, 22.0]
    );
    assert_eq!(series(log, "/battery/cell_voltage[1]").values[0], 4.0);
    assert_eq!(series(log, "/battery/present").values[0], 1.0);
    assert_eq!(
        series(log, "/battery/power_supply_technology").values[2],
        3.0
    );
    // JointState by index and by joint name.
    assert_eq!(
        series(log, "/joint_states/velocity[0]").values,
        vec![0.0, 1.0, 2.0]
    );
    assert_eq!(
        series(log, "/joint_states/left_wheel/effort").values,
        vec![0.0, 0.125, 0.25]
    );
    assert_eq!(
        series(log, "/joint_states/right_wheel/velocity").values,
        vec![0.0, -1.0, -2.0]
    );
    // Odometry: nested types after a string, fixed arrays of 36.
    let odom = series(log, "/odom/pose/pose/position/x");
    assert_eq!(odom.t_s, vec![0.0, 0.5, 1.0]);
    assert_eq!(odom.values, vec![0.0, 1.5, 3.0]);
    assert_eq!(series(log, "/odom/pose/pose/orientation/w").values[1], 1.0);
    assert_eq!(series(log, "/odom/pose/covariance[0]").values[0], 0.01);
    assert_eq!(series(log, "/odom/twist/covariance[35]").values[0], 0.02);
    assert_eq!(series(log, "/odom/twist/twist/angular/z").values[2], 0.7);
    // The topics as `ros2 bag info` lists them.
    let topic = |name: &str| log.topics.iter().find(|t| t.name == name).unwrap();
    let cmd = topic("/cmd_vel");
    assert_eq!(cmd.type_name, "geometry_msgs/msg/Twist");
    assert_eq!(cmd.messages, 11);
    assert!((cmd.rate_hz.unwrap() - 10.0).abs() < 1e-9);
    assert!(close(cmd.duration_s, 1.0));
    assert_eq!(topic("/battery").messages, 3);
    assert_eq!(topic("/lab/status").messages, 2);
    // The common types are recognised without a mapping.
    let roles = suggest_roles(log);
    let role = |r: &str| {
        roles
            .iter()
            .find(|(k, _)| k == r)
            .map(|(_, s)| s.as_str())
            .unwrap_or("")
    };
    assert_eq!(role("total"), "/battery/current");
    assert_eq!(role("voltage"), "/battery/voltage");
    assert_eq!(role("vx"), "/cmd_vel/linear/x");
    assert_eq!(role("omega"), "/cmd_vel/angular/z");
    assert_eq!(role("odom_vx"), "/odom/twist/twist/linear/x");
    assert_eq!(role("effort:left_wheel"), "/joint_states/left_wheel/effort");
    let info = info_text(log);
    assert!(info.contains("ROS 2 bag (db3, SQLite)"), "{info}");
    assert!(info.contains("/lab/status"), "{info}");
}

#[tokio::test]
async fn db3_with_message_definitions_decodes_every_shape() {
    for wal in [false, true] {
        let bytes = write_db3(
            &sample_bag(),
            Shape {
                definitions: true,
                wal,
            },
        )
        .await;
        assert_eq!(&bytes[..16], b"SQLite format 3\0");
        assert_eq!(bytes[18] == 2, wal, "the file's journal mode is as written");
        assert_eq!(detect(&bytes), Format::Ros2Db3);
        let log = read_db3_async(&bytes, &DecodeOptions::default())
            .await
            .unwrap();
        check_common_types(&log);
        // The lab's own type, from the file's definition: a bounded string, an int, a
        // nested array of (string, float64), a fixed float32[3].
        assert_eq!(series(&log, "/lab/status/mode").values, vec![3.0, -2.0]);
        assert_eq!(
            series(&log, "/lab/status/pairs[1]/value").values,
            vec![0.25, 1.25]
        );
        assert_eq!(series(&log, "/lab/status/pairs[0]/value").values[0], 1.5);
        assert_eq!(
            series(&log, "/lab/status/temperatures[2]").values,
            vec![-2.0, -2.0]
        );
        assert_eq!(
            series(&log, "/lab/status/temperatures[1]").t_s,
            vec![0.0, 0.5]
        );
        assert!(log.warnings.is_empty(), "{:?}", log.warnings);
    }
}

#[tokio::test]
async fn db3_without_definitions_decodes_the_common_types_from_built_in_ones() {
    let bytes = write_db3(
        &sample_bag(),
        Shape {
            definitions: false,
            wal: false,
        },
    )
    .await;
    let log = read_db3_async(&bytes, &DecodeOptions::default())
        .await
        .unwrap();
    check_common_types(&log);
    // The lab's type has no definition anywhere: counted, named in a warning, no series.
    assert!(!log.series.iter().any(|s| s.name.starts_with("/lab/")));
    let warning = log.warnings.join("\n");
    assert!(
        warning.contains("/lab/status") && warning.contains("no definition"),
        "{warning}"
    );
}

#[tokio::test]
async fn db3_only_keeps_the_selection_and_counts_the_rest() {
    let bytes = write_db3(
        &sample_bag(),
        Shape {
            definitions: true,
            wal: false,
        },
    )
    .await;
    let options = DecodeOptions {
        only: Some(vec!["/battery/current".into()]),
        ..DecodeOptions::default()
    };
    let log = read_db3_async(&bytes, &options).await.unwrap();
    let names: Vec<&str> = log.series.iter().map(|s| s.name.as_str()).collect();
    assert_eq!(names, vec!["/battery/current"]);
    assert_eq!(
        series(&log, "/battery/current").values,
        vec![-2.5, -3.5, -4.5]
    );
    let cmd = log.topics.iter().find(|t| t.name == "/cmd_vel").unwrap();
    assert_eq!(cmd.messages, 11, "an unselected topic is still counted");
}

#[tokio::test]
async fn other_sqlite_files_and_broken_bags_are_clean_errors() {
    // A SQLite file that is not a bag: named as such, with its tables.
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("shop.sqlite");
    let mut conn = SqliteConnection::connect_with(
        &SqliteConnectOptions::new()
            .filename(&path)
            .create_if_missing(true),
    )
    .await
    .unwrap();
    sqlx::query("CREATE TABLE orders(id INTEGER PRIMARY KEY, item TEXT)")
        .execute(&mut conn)
        .await
        .unwrap();
    sqlx::query("INSERT INTO orders (item) VALUES ('\u{1b}[31mred')")
        .execute(&mut conn)
        .await
        .unwrap();
    conn.close().await.unwrap();
    let shop = std::fs::read(&path).unwrap();
    assert_eq!(detect(&shop), Format::Ros2Db3);
    let e = read_db3_async(&shop, &DecodeOptions::default())
        .await
        .unwrap_err();
    let text = e.to_string();
    assert!(
        text.starts_with("ROS 2 bag (db3, SQLite): a SQLite file, but not a ROS 2 bag"),
        "{text}"
    );
    assert!(text.contains("orders"), "{text}");

    // A bag cut short, and one with bytes overwritten in the middle: errors (or, where
    // SQLite still reads the pages it has, a log), never a panic, short and clean.
    let bag = write_db3(
        &sample_bag(),
        Shape {
            definitions: true,
            wal: false,
        },
    )
    .await;
    let head = read_db3_async(&bag[..100], &DecodeOptions::default())
        .await
        .unwrap_err();
    assert!(
        head.to_string()
            .starts_with("ROS 2 bag (db3, SQLite): the SQLite file cannot be read"),
        "{head}"
    );
    let mut broken = vec![bag[..bag.len() / 2].to_vec(), bag[..100].to_vec()];
    let mut scribbled = bag.clone();
    for b in &mut scribbled[4096..8192] {
        *b = 0xa5;
    }
    broken.push(scribbled);
    for bytes in broken {
        match read_db3_async(&bytes, &DecodeOptions::default()).await {
            Ok(log) => assert_eq!(log.format, Format::Ros2Db3),
            Err(e) => {
                let text = e.to_string();
                assert_eq!(e.format, Format::Ros2Db3);
                assert!(text.starts_with("ROS 2 bag (db3, SQLite): "), "{text}");
                assert!(text.chars().count() < 400, "{text}");
                assert!(!text.chars().any(char::is_control), "{text:?}");
            }
        }
    }
    // A message whose bytes do not match its definition is skipped with a warning.
    let mut bad = sample_bag();
    bad.messages
        .push((2, T0 + 2_000_000_000, vec![0, 1, 0, 0, 7]));
    let bytes = write_db3(
        &bad,
        Shape {
            definitions: true,
            wal: false,
        },
    )
    .await;
    let log = read_db3_async(&bytes, &DecodeOptions::default())
        .await
        .unwrap();
    assert_eq!(series(&log, "/battery/current").values.len(), 3);
    assert!(
        log.warnings
            .iter()
            .any(|w| w.contains("/battery") && w.contains("does not match")),
        "{:?}",
        log.warnings
    );
}

// ---------------------------------------------------------------------------------------
// Over HTTP.

/// The sample bag as its own CSV export: the battery's current and voltage on their
/// stamps (the time base of a bag with a recognised current), and the cmd_vel twist at
/// those times (linear x = t, angular z = −0.5).
fn sample_bag_export() -> String {
    let mut csv = String::from(
        "time_s,/battery/current,/battery/voltage,/cmd_vel/linear/x,/cmd_vel/angular/z\n",
    );
    for j in 0..3 {
        let t = 0.5 * j as f64;
        csv.push_str(&format!(
            "{t},{},{},{t},-0.5\n",
            -2.5 - j as f64,
            24.0 - j as f64
        ));
    }
    csv
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_db3_bag_previews_uploads_and_matches_its_csv_export() {
    let app = common::spawn_app();
    let bag = write_db3(
        &sample_bag(),
        Shape {
            definitions: true,
            wal: false,
        },
    )
    .await;
    let preview = app
        .post_raw(
            "/api/experiments/preview",
            "application/octet-stream",
            bag.clone(),
        )
        .await;
    assert_eq!(preview.status, 200, "{}", preview.text);
    let p = preview.json();
    assert_eq!(p["format"], "ROS 2 bag (db3, SQLite)");
    let topics: Vec<&str> = p["topics"]
        .as_array()
        .unwrap()
        .iter()
        .map(|t| t["name"].as_str().unwrap())
        .collect();
    assert_eq!(
        topics,
        vec![
            "/cmd_vel",
            "/battery",
            "/joint_states",
            "/odom",
            "/lab/status"
        ]
    );
    assert_eq!(p["columns"]["total"], "/battery/current", "{p}");

    let from_bag = app
        .post_raw(
            "/api/experiments?name=bag.db3",
            "application/octet-stream",
            bag.clone(),
        )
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
    let series = |id: Value| {
        let app = &app;
        async move {
            app.get(&format!(
                "/api/experiments/{}/series?format=json&kept_columns=true",
                id.as_str().unwrap()
            ))
            .await
            .json()
        }
    };
    let a = series(from_bag.json()["id"].clone()).await;
    let b = series(from_csv.json()["id"].clone()).await;
    assert_eq!(a["data"]["t_s"], json!([0.0, 0.5, 1.0]), "{a}");
    for column in [
        "t_s",
        "total_a",
        "voltage_v",
        "col:/cmd_vel/linear/x",
        "col:/cmd_vel/angular/z",
    ] {
        assert!(!a["data"][column].is_null(), "{column}: {a}");
        assert_eq!(a["data"][column], b["data"][column], "{column}: {a} vs {b}");
    }

    // gzip of a .db3 reads the same.
    let mut gz = flate2::write::GzEncoder::new(Vec::new(), flate2::Compression::fast());
    std::io::Write::write_all(&mut gz, &bag).unwrap();
    let gz = gz.finish().unwrap();
    let zipped = app
        .post_raw("/api/experiments/preview", "application/gzip", gz)
        .await;
    assert_eq!(zipped.status, 200, "{}", zipped.text);
    assert_eq!(zipped.json()["format"], "gzip (ROS 2 bag (db3, SQLite))");

    // Another SQLite file: a 422 at `file` that says what it is.
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("other.sqlite");
    let mut conn = SqliteConnection::connect_with(
        &SqliteConnectOptions::new()
            .filename(&path)
            .create_if_missing(true),
    )
    .await
    .unwrap();
    sqlx::query("CREATE TABLE readings(t REAL, amps REAL)")
        .execute(&mut conn)
        .await
        .unwrap();
    conn.close().await.unwrap();
    let other = app
        .post_raw(
            "/api/experiments",
            "application/octet-stream",
            std::fs::read(&path).unwrap(),
        )
        .await;
    assert_eq!(other.status, 422, "{}", other.text);
    assert_eq!(other.error_path(), "file");
    let message = other.json()["error"]["message"]
        .as_str()
        .unwrap()
        .to_string();
    assert!(
        message.contains("not a ROS 2 bag") && message.contains("readings"),
        "{message}"
    );
    assert!(other.text.len() < 1000, "{}", other.text);
}

/// A smooth commanded twist: forward and sideways, turning slowly; zero at both ends.
fn twist_at(t: f64) -> (f64, f64, f64) {
    let s = (std::f64::consts::PI * t / 4.0).sin().powi(2);
    (0.3 * s, 0.1 * s, 0.4 * s)
}

/// A bag of a four-wheel robot: `/cmd_vel` at 20 Hz for 4 s, and `/joint_states` at
/// 50 Hz whose efforts are the motor currents (as some drivers publish them).
fn motion_bag() -> Bag {
    let mut bag = Bag::default();
    bag.topics.push(Topic {
        id: 1,
        name: "/cmd_vel",
        type_name: "geometry_msgs/msg/Twist",
        definition: format!("Vector3 linear\nVector3 angular\n{}", vector3_deps()),
    });
    bag.topics.push(Topic {
        id: 2,
        name: "/joint_states",
        type_name: "sensor_msgs/msg/JointState",
        definition: format!(
            "std_msgs/Header header\nstring[] name\nfloat64[] position\nfloat64[] velocity\nfloat64[] effort\n{}",
            header_deps()
        ),
    });
    for k in 0..=80i64 {
        let t = k as f64 * 0.05;
        let (vx, vy, w) = twist_at(t);
        let mut c = Cdr::new();
        c.f64(vx).f64(vy).f64(0.0).f64(0.0).f64(0.0).f64(w);
        bag.messages.push((1, T0 + k * 50_000_000, c.0));
    }
    for k in 0..=200i64 {
        let stamp = T0 + k * 20_000_000;
        let t = k as f64 * 0.02;
        let i = 0.2 + twist_at(t).0;
        let mut c = Cdr::new();
        c.header(stamp, "base_link");
        c.strs(&["fl", "fr", "rl", "rr"]);
        c.f64s(&[]).f64s(&[]).f64s(&[i, i * 1.1, i * 0.9, i]);
        bag.messages.push((2, stamp, c.0));
    }
    bag
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_run_from_a_db3_bags_cmd_vel_follows_the_commanded_twist() {
    let app = common::spawn_app();
    let bag = write_db3(
        &motion_bag(),
        Shape {
            definitions: false,
            wal: false,
        },
    )
    .await;
    let columns = json!({
        "M1": "/joint_states/fl/effort", "M2": "/joint_states/fr/effort",
        "M3": "/joint_states/rl/effort", "M4": "/joint_states/rr/effort"
    });
    let query = format!(
        "/api/experiments?name=motion.db3&columns={}",
        form_urlencoded::byte_serialize(columns.to_string().as_bytes()).collect::<String>()
    );
    let up = app.post_raw(&query, "application/octet-stream", bag).await;
    assert_eq!(up.status, 201, "{}", up.text);
    let experiment = up.json()["id"].as_str().unwrap().to_string();
    let stored = app
        .get(&format!("/api/experiments/{experiment}/series?format=json"))
        .await
        .json();
    let t = common::numbers(&stored["data"]["t_s"]);
    assert_eq!(t.len(), 201, "the currents' 50 Hz stamps are the time base");
    let m2 = common::numbers(&stored["data"]["M2_a"]);
    assert!((m2[100] - 1.1 * (0.2 + twist_at(2.0).0)).abs() < 1e-9);

    let run = app
        .create_run(&json!({
            "robot": common::inline_robot(),
            "trajectory": {
                "from_experiment": experiment, "source": "commanded_twist",
                "columns": {"vx": "/cmd_vel/linear/x", "vy": "/cmd_vel/linear/y",
                            "omega": "/cmd_vel/angular/z"}
            }
        }))
        .await;
    let done = app.wait_finished(&run, Duration::from_secs(120)).await;
    assert!(done.contains("\"status\":\"done\""), "{done}");
    let s = app.get(&format!("/api/runs/{run}/series")).await;
    assert_eq!(s.status, 200, "{}", s.text);
    let s = s.json();
    let (rt, x, y, th) = (
        common::numbers(&s["data"]["t_s"]),
        common::numbers(&s["data"]["x_m"]),
        common::numbers(&s["data"]["y_m"]),
        common::numbers(&s["data"]["theta_rad"]),
    );
    // The pose the commanded twist gives (body-frame velocities rotated by θ), integrated
    // finely here.
    let (mut ex, mut ey, mut eth) = (0.0f64, 0.0f64, 0.0f64);
    let dt = 1e-4;
    let end = rt[rt.len() - 1];
    assert!((end - 4.0).abs() < 0.05, "the run spans the log: {end} s");
    let mut tt = 0.0;
    while tt < end {
        let (vx, vy, w) = twist_at(tt + dt / 2.0);
        let mid = eth + w * dt / 2.0;
        ex += (vx * mid.cos() - vy * mid.sin()) * dt;
        ey += (vx * mid.sin() + vy * mid.cos()) * dt;
        eth += w * dt;
        tt += dt;
    }
    let last = rt.len() - 1;
    assert!(
        ex > 0.4 && ey > 0.3 && eth > 0.7,
        "a motion worth checking: {ex} {ey} {eth}"
    );
    assert!((x[last] - ex).abs() < 0.02 * ex, "x {} vs {ex}", x[last]);
    assert!((y[last] - ey).abs() < 0.02 * ex, "y {} vs {ey}", y[last]);
    assert!(
        (th[last] - eth).abs() < 0.02 * eth,
        "θ {} vs {eth}",
        th[last]
    );
    // Halfway too.
    let half = rt.partition_point(|&v| v < 2.0);
    assert!(x[half] > 0.1 * ex && x[half] < 0.9 * ex, "{}", x[half]);
    let i1 = common::numbers(&s["data"]["i1"]);
    assert!(i1.iter().any(|v| v.abs() > 0.05), "the motors draw current");
}

#[tokio::test]
async fn omnisim_inspect_prints_a_db3_bags_topics() {
    let bag = write_db3(
        &sample_bag(),
        Shape {
            definitions: false,
            wal: false,
        },
    )
    .await;
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("robot_0.db3");
    std::fs::write(&path, &bag).unwrap();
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
    assert!(
        text.contains("Format:    ROS 2 bag (db3, SQLite)"),
        "{text}"
    );
    assert!(
        text.contains("/cmd_vel") && text.contains("geometry_msgs/msg/Twist"),
        "{text}"
    );
    assert!(text.contains("recognised total"), "{text}");
    assert!(text.contains("/battery/current"), "{text}");
    // Not a bag: the CLI fails and says why.
    std::fs::write(&path, &bag[..100]).unwrap();
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_omnisim"))
        .arg("inspect")
        .arg(&path)
        .output()
        .unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("ROS 2 bag (db3, SQLite)"), "{err}");
}
