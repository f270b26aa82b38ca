//! The CSV shapes of issue 25 items 5 and 6, each on a file of that shape
//! (`tests/data/csv-shapes/`, or written here): asynchronous logs with NaN cells, device
//! words in current headers, numpy.savetxt's `# ` header, `%` legends, pandas' index,
//! headerless records, `rostopic echo -p`'s `field.` prefix, current scales, quoted line
//! breaks, calendar dates, and what a current cannot be.

use omnisim::analysis::csvlog::{
    CsvError, CurrentUnit, LogOptions, ParsedLog, parse_log, preview_log,
};

fn data(name: &str) -> String {
    let path = format!(
        "{}/tests/data/csv-shapes/{name}",
        env!("CARGO_MANIFEST_DIR")
    );
    std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{path}: {e}"))
}

fn parse(text: &str) -> ParsedLog {
    parse_log(text.as_bytes(), &LogOptions::default()).unwrap_or_else(|e| panic!("{e}\n{text}"))
}

fn error(text: &str) -> CsvError {
    match parse_log(text.as_bytes(), &LogOptions::default()) {
        Ok(log) => panic!("accepted: {log:?}"),
        Err(e) => e,
    }
}

fn motor(log: &ParsedLog, n: usize) -> &[f64] {
    &log.motors
        .iter()
        .find(|(m, _)| *m == n)
        .unwrap_or_else(|| panic!("no M{n} in {:?}", log.columns))
        .1
}

fn warned(log: &ParsedLog, part: &str) -> bool {
    log.warnings.iter().any(|w| w.contains(part))
}

/// The file's column `k` by a plain split (no parser), NaN for a `NaN` cell.
fn column(text: &str, k: usize) -> Vec<f64> {
    text.lines()
        .skip(1)
        .map(|l| l.split(',').nth(k).unwrap().parse::<f64>().unwrap())
        .collect()
}

#[test]
fn an_odrive_log_polled_per_device_fills_each_channel_between_its_own_samples() {
    let text = data("odrive-polled-per-device.csv");
    let log = parse(&text);
    assert_eq!(log.columns["M1"], "ODrive 0 Current");
    assert_eq!(log.columns["M2"], "ODrive 1 Current");
    assert!(warned(&log, "numbered from 0"), "{:?}", log.warnings);
    let t = column(&text, 0);
    let (i0, i1) = (column(&text, 1), column(&text, 2));
    // Device 1 answers first on row 2 and device 0 last on row 11 (0-based 1 and 10):
    // the rows outside a channel's span are dropped, not extrapolated.
    assert_eq!(log.time_s, t[1..11]);
    for (k, &tk) in log.time_s.iter().enumerate() {
        let row = k + 1;
        for (series, file) in [(motor(&log, 1), &i0), (motor(&log, 2), &i1)] {
            let expected = if file[row].is_finite() {
                file[row]
            } else {
                // Its neighbours are this channel's own samples, one row each side.
                let (a, b) = (row - 1, row + 1);
                file[a] + (tk - t[a]) / (t[b] - t[a]) * (file[b] - file[a])
            };
            assert!(
                (series[k] - expected).abs() < 1e-12,
                "row {row}: {} vs {expected}",
                series[k]
            );
        }
    }
    let w = log.warnings.join(" | ");
    assert!(
        w.contains("missing samples") && w.contains("2 current column"),
        "{w}"
    );
    assert!(
        w.contains("`ODrive 0 Current` 5") && w.contains("`ODrive 1 Current` 5"),
        "{w}"
    );
    assert!(w.contains("2 row(s) outside"), "{w}");
    // The voltage, sampled by turns too, is held.
    assert!(
        log.voltage_v
            .as_ref()
            .unwrap()
            .iter()
            .all(|v| v.is_finite())
    );
}

#[test]
fn a_missing_cell_is_a_missing_sample_and_only_a_channel_without_any_is_refused() {
    // Empty and NaN cells alike; the time of a missing row is interpolated in time.
    let log = parse("t,M1,M2\n0,1,2\n1,NaN,4\n3,5,\n4,7,8\n");
    assert_eq!(log.time_s, [0.0, 1.0, 3.0, 4.0]);
    // M1 between (0 s, 1) and (3 s, 5); M2 between (1 s, 4) and (4 s, 8).
    let m1_at_1 = 1.0 + (1.0 / 3.0) * 4.0;
    let m2_at_3 = 4.0 + (2.0 / 3.0) * 4.0;
    assert_eq!(motor(&log, 1), [1.0, m1_at_1, 5.0, 7.0]);
    assert_eq!(motor(&log, 2), [2.0, 4.0, m2_at_3, 8.0]);
    let e = error("t,M1,M2\n0,1,NaN\n1,2,\n2,3,NaN\n");
    assert_eq!((e.line, e.column), (1, Some(3)));
    assert!(e.message.contains("no sample"), "{e}");
    // A row without a time cannot be placed: skipped and counted.
    let log = parse("t,M1\n0,1\n,2\n1,3\n2,4\n");
    assert_eq!(log.time_s, [0.0, 1.0, 2.0]);
    assert!(warned(&log, "1 row(s) with no time"), "{:?}", log.warnings);
    // Infinity is still no sample but a bad cell.
    let e = error("t,M1\n0,1\n1,inf\n");
    assert_eq!((e.line, e.column), (3, Some(2)));
}

#[test]
fn device_words_in_current_headers_name_the_motors() {
    for (text, roles) in [
        (
            "time,ODrive 0 Current,ODrive 1 Current\n0,1,2\n1,1,2\n",
            &[("M1", "ODrive 0 Current"), ("M2", "ODrive 1 Current")][..],
        ),
        (
            "time,RoboClaw M1 Current,RoboClaw M2 Current\n0,1,2\n1,1,2\n",
            &[("M1", "RoboClaw M1 Current"), ("M2", "RoboClaw M2 Current")],
        ),
        (
            "time,Talon 1 Current,Talon 2 Current,Talon 3 Current\n0,1,2,3\n1,1,2,3\n",
            &[("M1", "Talon 1 Current"), ("M3", "Talon 3 Current")],
        ),
        (
            "time,SparkMax Current\n0,1\n1,1\n",
            &[("M1", "SparkMax Current")],
        ),
        ("time,VESC Current\n0,1\n1,1\n", &[("M1", "VESC Current")]),
        (
            "time,Drive Motor Current,Drive Motor Speed\n0,1,5\n1,1,5\n",
            &[("M1", "Drive Motor Current")],
        ),
    ] {
        let log = parse(text);
        for (role, header) in roles {
            assert_eq!(
                log.columns.get(*role).map(String::as_str),
                Some(*header),
                "{text}: {:?}",
                log.columns
            );
        }
    }
    // A SparkMax's `max` is no limit word, and a speed stays no current.
    let log = parse("time,SparkMax Current,SparkMax Velocity\n0,1,300\n1,1,300\n");
    assert!(!log.columns.values().any(|h| h == "SparkMax Velocity"));
}

#[test]
fn numpy_savetxt_header_line_names_the_columns() {
    let text = data("numpy-savetxt.txt");
    let log = parse(&text);
    assert_eq!(log.delimiter, ' ');
    assert_eq!(log.columns["time"], "time");
    assert_eq!(log.columns["M2"], "m2");
    let m2: Vec<f64> = text
        .lines()
        .skip(1)
        .map(|l| l.split(' ').nth(2).unwrap().parse().unwrap())
        .collect();
    assert_eq!(motor(&log, 2), m2);
    assert!(warned(&log, "comment on line 1"), "{:?}", log.warnings);
    // A remark as wide as the data names no time: the data stay headerless.
    let log = parse("# robot run fast\n0 1.5 1.6\n0.01 1.7 1.8\n");
    assert_eq!(log.columns["time"], "time");
    assert!(warned(&log, "no header row"), "{:?}", log.warnings);
    // With numpy's delimiter=',' too.
    let log = parse("# t,I1 [mA],I2 [mA]\n0,100,200\n0.01,110,210\n");
    assert_eq!(motor(&log, 1), [0.1, 0.11]);
}

#[test]
fn a_percent_legend_names_the_columns_of_headerless_data() {
    let log = parse(&data("percent-legend.tsv"));
    assert_eq!(log.columns["time"], "time [s]");
    assert_eq!(log.columns["M1"], "left motor current [A]");
    assert_eq!(log.columns["M2"], "right motor current [A]");
    assert_eq!(log.columns["voltage"], "battery voltage [V]");
    assert_eq!(motor(&log, 2)[4], 0.94);
    assert!(
        warned(&log, "legend in the comments, lines 2-5"),
        "{:?}",
        log.warnings
    );
    // `%time` is rostopic's header, no comment.
    let log = parse("%time,field.current_m1\n1500000000000000000,1\n1500000000010000000,2\n");
    assert_eq!(log.columns["time"], "%time");
}

#[test]
fn pandas_unnamed_index_column_is_not_data() {
    let log = parse(&data("pandas-index.csv"));
    assert_eq!(log.columns["time"], "time");
    assert_eq!(log.columns["M1"], "current_m1");
    assert!(
        log.extras.iter().all(|(h, _)| !h.is_empty()),
        "{:?}",
        log.extras
    );
    assert!(warned(&log, "pandas' index"), "{:?}", log.warnings);
    assert_eq!(log.time_s, [0.0, 0.02, 0.04, 0.06, 0.08, 0.1]);
    // An empty first name over values that are not 0, 1, 2, … stays a column.
    let log = parse(",time,current_m1\n5,0,1\n9,1,2\n");
    assert!(!warned(&log, "pandas"), "{:?}", log.warnings);
}

#[test]
fn headerless_records_say_the_roles_assumed_or_are_refused_with_a_hint() {
    let log = parse("0,1.5,1.6\n0.01,1.7,1.8\n0.02,1.9,2.0\n");
    assert_eq!(motor(&log, 2), [1.6, 1.8, 2.0]);
    assert!(
        warned(
            &log,
            "column 1 is read as time in seconds, columns 2-3 as M1..M2"
        ),
        "{:?}",
        log.warnings
    );
    // A first column that does not increase is no time.
    let e = error("1.5,1.6\n1.2,1.8\n1.9,2.0\n");
    assert_eq!((e.line, e.column), (2, Some(1)));
    assert!(
        e.expected.contains("header row") && e.expected.contains("sample_hz"),
        "{e:?}"
    );
    // With sample_hz every column is a current.
    let options = LogOptions {
        sample_hz: Some(10.0),
        ..LogOptions::default()
    };
    let log = parse_log("1.5,1.6\n1.2,1.8\n1.9,2.0\n".as_bytes(), &options).unwrap();
    assert_eq!(log.time_s, [0.0, 0.1, 0.2]);
    assert_eq!(motor(&log, 1), [1.5, 1.2, 1.9]);
}

#[test]
fn rostopic_field_prefix_keeps_a_kobuki_battery_a_voltage_and_its_current_counts() {
    let text = data("rostopic-kobuki-core.csv");
    let options = LogOptions {
        current_unit: Some(CurrentUnit::parse("0.01 A").unwrap()),
        ..LogOptions::default()
    };
    let log = parse_log(text.as_bytes(), &options).unwrap();
    assert_eq!(log.columns["voltage"], "field.battery");
    assert!(!log.columns.contains_key("total"), "{:?}", log.columns);
    assert_eq!(log.columns["M1"], "field.current0");
    assert_eq!(log.columns["M2"], "field.current1");
    // 10 mA counts: 30 is 0.30 A; 0.1 V counts: 165 is 16.5 V.
    assert!((motor(&log, 1)[0] - 0.30).abs() < 1e-12);
    assert!((log.voltage_v.as_ref().unwrap()[0] - 16.5).abs() < 1e-12);
    assert!(warned(&log, "0.1 V"), "{:?}", log.warnings);
    assert!(!log.columns.values().any(|h| h == "field.over_current"));
}

/// The 0.1 V reading is for counts of 100 to 300 only: a 72 V pack (large AGVs, mowers)
/// without a unit stays in volts.
#[test]
fn a_unitless_72_v_battery_stays_in_volts() {
    let log = parse("t,M1,battery\n0,1.0,72.4\n0.1,1.1,72.3\n0.2,1.2,72.1\n");
    assert_eq!(log.columns["voltage"], "battery");
    assert_eq!(log.voltage_v.as_deref(), Some(&[72.4, 72.3, 72.1][..]));
    assert!(!warned(&log, "0.1 V"), "{:?}", log.warnings);
}

#[test]
fn current_unit_takes_a_scale() {
    assert_eq!(CurrentUnit::parse("A"), Some(CurrentUnit::A));
    assert_eq!(CurrentUnit::parse("mA"), Some(CurrentUnit::MA));
    assert_eq!(CurrentUnit::parse("µA"), Some(CurrentUnit::UA));
    assert_eq!(CurrentUnit::parse("0.01 A"), Some(CurrentUnit::Scale(0.01)));
    assert_eq!(CurrentUnit::parse("1000 mA"), Some(CurrentUnit::A));
    for bad in ["", "V", "0 A", "-1 A", "x A", "NaN A"] {
        assert_eq!(CurrentUnit::parse(bad), None, "{bad}");
    }
    let json: CurrentUnit = serde_json::from_str("\"0.01 A\"").unwrap();
    assert_eq!(serde_json::to_string(&json).unwrap(), "\"0.01 A\"");
    assert!(serde_json::from_str::<CurrentUnit>("\"furlong\"").is_err());
    let options = LogOptions {
        current_unit: Some(CurrentUnit::Scale(0.01)),
        ..LogOptions::default()
    };
    let log = parse_log("t,M1\n0,250\n1,-50\n".as_bytes(), &options).unwrap();
    assert_eq!(motor(&log, 1), [2.5, -0.5]);
}

#[test]
fn a_quoted_field_may_hold_a_line_break_and_errors_count_physical_lines() {
    let text = "\"time\n(s)\",\"M1\n[A]\"\n0,1\n1,\"2\"\n2,x\n";
    let e = error(text);
    assert_eq!((e.line, e.column), (6, Some(2)));
    let log = parse("t,note,M1\n0,\"a\nb\",1\n1,c,2\n2,d,3\n");
    assert_eq!(motor(&log, 1), [1.0, 2.0, 3.0]);
    // A cell after a quoted line break in the same record is on its own line.
    let e = error("t,note,M1\n0,a,1\n1,\"x\ny\",abc\n");
    assert_eq!((e.line, e.column), (4, Some(3)));
}

#[test]
fn a_date_that_the_calendar_has_not_is_refused_at_its_line_and_column() {
    let e = error("time,M1\n2026-02-27 10:00:00,1\n2026-02-28 10:00:00,1\n2026-02-31 10:00:00,1\n");
    assert_eq!((e.line, e.column), (4, Some(1)));
    assert!(e.message.contains("2026-02-31"), "{e}");
    let log =
        parse("time,M1\n2024-02-28 10:00:00,1\n2024-02-29 10:00:00,1\n2024-03-01 10:00:00,1\n");
    // 2024 is a leap year: the days follow each other.
    let days: Vec<f64> = log.time_s.windows(2).map(|w| w[1] - w[0]).collect();
    assert_eq!(days, [86_400.0, 86_400.0]);
}

#[test]
fn all_zero_current_channels_are_dropped_and_a_log_of_only_zeros_refused() {
    let log = parse("time,esc[0].esc_current,esc[1].esc_current\n0,1.5,0\n1,1.6,0\n2,1.7,0\n");
    assert_eq!(log.motors.len(), 1, "{:?}", log.columns);
    assert!(!log.columns.contains_key("M2"));
    assert!(warned(&log, "0 on every row"), "{:?}", log.warnings);
    assert!(log.extras.iter().any(|(h, _)| h == "esc[1].esc_current"));
    let e = error("time,esc_count,esc[0].esc_current\n0,0,0\n1,0,0\n");
    assert!(e.message.contains("every current column is 0"), "{e}");
}

#[test]
fn a_current_beyond_what_motors_draw_or_following_a_set_point_is_named() {
    let log = parse("t,M1,M2\n0,1.0,950\n1,1.2,1020\n2,1.1,990\n");
    let w = log.warnings.join(" | ");
    assert!(w.contains("`M2`") && w.contains("200 A"), "{w}");
    assert!(!w.contains("`M1` is read"), "{w}");
    let log = parse(
        "TIME,DESIRED_SPEED,CURRENT\n0,0.0,0.01\n1,0.5,0.52\n2,1.0,0.99\n3,1.5,1.51\n4,1.0,1.02\n",
    );
    assert_eq!(log.columns["total"], "CURRENT");
    assert!(
        warned(&log, "follows the set-point column `DESIRED_SPEED`"),
        "{:?}",
        log.warnings
    );
    // A current following a current set-point is a current loop doing its work.
    let log = parse(
        "TIME,DESIRED_CURRENT,M1\n0,0.0,0.01\n1,0.5,0.52\n2,1.0,0.99\n3,1.5,1.51\n4,1.0,1.02\n",
    );
    assert!(!warned(&log, "set-point"), "{:?}", log.warnings);
}

#[test]
fn voltage_columns_named_volt_battery_vbat() {
    for name in ["VOLT", "battery", "vbat", "Vbat", "field.battery"] {
        let log = parse(&format!("t,M1,{name}\n0,1,12.1\n1,1,12.0\n"));
        assert_eq!(
            log.columns.get("voltage").map(String::as_str),
            Some(name),
            "{:?}",
            log.columns
        );
        assert_eq!(log.voltage_v.as_deref(), Some(&[12.1, 12.0][..]));
    }
    // A battery current stays a current.
    let log = parse("t,battery current\n0,1\n1,2\n");
    assert_eq!(log.columns["total"], "battery current");
}

#[test]
fn a_preview_of_an_async_log_has_its_rows_and_warnings() {
    let text = data("odrive-polled-per-device.csv");
    let log = preview_log(text.as_bytes(), &LogOptions::default()).unwrap();
    assert!(log.unmapped.is_none());
    assert_eq!(log.first_rows[0][2], "NaN");
}

/// A typed table (a decoded bag's series, issue 25 item 7) and its own CSV export go
/// through the same stages and give the same log, missing samples included.
#[test]
fn a_typed_table_and_its_csv_export_give_the_same_log() {
    use omnisim::analysis::csvlog::{TypedTable, parse_table};
    let nan = f64::NAN;
    let table = TypedTable {
        time_header: "time_s".into(),
        time_s: vec![0.0, 0.1, 0.2, 0.3, 0.4],
        headers: vec![
            "/esc/0/current".into(),
            "/esc/1/current".into(),
            "/battery/voltage".into(),
            "/cmd_vel/linear/x".into(),
        ],
        columns: vec![
            vec![1.0, nan, 1.2, 1.3, 1.4],
            vec![2.0, 2.1, 2.2, nan, 2.4],
            vec![24.0, nan, nan, 23.9, nan],
            vec![0.0, 0.1, 0.2, 0.3, 0.4],
        ],
    };
    let mut csv = String::from("time_s");
    for h in &table.headers {
        csv.push(',');
        csv.push_str(h);
    }
    csv.push('\n');
    for k in 0..table.time_s.len() {
        csv.push_str(&format!("{}", table.time_s[k]));
        for c in &table.columns {
            csv.push(',');
            if c[k].is_finite() {
                csv.push_str(&format!("{}", c[k]));
            }
        }
        csv.push('\n');
    }
    let options = LogOptions::default();
    let typed = parse_table(&table, &options).unwrap();
    let text = parse_log(csv.as_bytes(), &options).unwrap();
    assert_eq!(typed.columns["M1"], "/esc/0/current");
    assert!((motor(&typed, 1)[1] - 1.1).abs() < 1e-12);
    assert_eq!(typed.time_s, text.time_s);
    assert_eq!(typed.motors, text.motors);
    assert_eq!(typed.voltage_v, text.voltage_v);
    assert_eq!(typed.columns, text.columns);
    assert_eq!(typed.column_info, text.column_info);
    assert_eq!(typed.warnings, text.warnings);
    assert_eq!(typed.first_rows, text.first_rows);
    let extra = |log: &ParsedLog| log.extras.clone();
    assert_eq!(
        format!("{:?}", extra(&typed)),
        format!("{:?}", extra(&text))
    );
}
