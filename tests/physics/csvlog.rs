//! The measured-log parser on the variants people export, and its errors.

use omnisim::analysis::csvlog::{
    CsvError, CurrentUnit, LogOptions, ParsedLog, TimeUnit, parse_log,
};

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
    &log.motors.iter().find(|(m, _)| *m == n).unwrap().1
}

#[test]
fn plain_comma_separated_with_units_in_names() {
    let log = parse("time_s,M1_A,M2_A,M3_A,M4_A\n0.000,0.1,0.2,0.3,0.4\n0.001,0.5,0.6,0.7,0.8\n");
    assert_eq!(log.time_s, [0.0, 0.001]);
    assert_eq!(motor(&log, 4), [0.4, 0.8]);
    assert_eq!(log.columns["M1"], "M1_A");
    assert_eq!(log.delimiter, ',');
    assert!(log.warnings.is_empty(), "{:?}", log.warnings);
}

#[test]
fn european_spreadsheet_semicolons_decimal_commas_bom_and_crlf() {
    let log = parse(
        "\u{feff}t [ms];I1 [mA];I2 [mA];I3 [mA];I4 [mA]\r\n0;580,5;500;480;600\r\n1;1.234,5;-12,25;0;1\r\n",
    );
    assert!(log.decimal_comma);
    assert_eq!(log.delimiter, ';');
    assert_eq!(log.time_s, [0.0, 0.001]);
    assert!((motor(&log, 1)[0] - 0.5805).abs() < 1e-12);
    assert!(
        (motor(&log, 1)[1] - 1.2345).abs() < 1e-12,
        "thousands separator"
    );
    assert!((motor(&log, 2)[1] + 0.01225).abs() < 1e-12);
    assert_eq!(log.time_unit, Some(TimeUnit::Ms));
    assert_eq!(log.current_unit, Some(CurrentUnit::MA));
}

#[test]
fn tabs_quotes_comments_trailing_empty_columns_and_parenthesised_units() {
    let text = "# logged by the lab rig\n// 1 kHz\n\"Time (s)\"\t\"M1 (A)\"\t\"M2 (A)\"\t\t\n0.0\t\"0,25\"\t0.5\t\t\n# pause\n0.5\t0.75\t1.0\t\t\n";
    let log = parse(text);
    assert_eq!(log.delimiter, '\t');
    assert_eq!(log.time_s, [0.0, 0.5]);
    assert_eq!(motor(&log, 1), [0.25, 0.75]);
    assert_eq!(motor(&log, 2), [0.5, 1.0]);
}

#[test]
fn a_single_total_current_and_a_voltage_column() {
    let log = parse("t,current_total,U [V]\n0,1.2,12.1\n0.01,1.4,11.9\n");
    assert!(log.motors.is_empty());
    assert_eq!(log.total_a.as_deref(), Some(&[1.2, 1.4][..]));
    assert_eq!(log.voltage_v.as_deref(), Some(&[12.1, 11.9][..]));
    assert!(
        log.warnings.iter().any(|w| w.contains("no unit")),
        "{:?}",
        log.warnings
    );
}

#[test]
fn a_preamble_a_headerless_file_and_clock_times() {
    let log = parse("Device: ACS712 x4\nRate: 100 Hz\ntime,M1,M2\n0,1,2\n0.01,3,4\n0.02,5,6\n");
    assert_eq!(log.samples(), 3);
    assert!(log.warnings.iter().any(|w| w.contains("preamble")));
    let log = parse("0.0,0.1,0.2\n0.1,0.3,0.4\n0.2,0.5,0.6\n");
    assert_eq!(log.motors.len(), 2);
    assert!(log.warnings.iter().any(|w| w.contains("no header")));
    let log =
        parse("Time;M1;M2\n12:00:00,000;0,1;0,2\n12:00:00,500;0,3;0,4\n12:00:01,000;0,5;0,6\n");
    assert!((log.time_s[1] - log.time_s[0] - 0.5).abs() < 1e-9);
    assert!((log.duration_s() - 1.0).abs() < 1e-9);
}

#[test]
fn the_mapping_and_units_can_be_overridden() {
    let options = LogOptions {
        columns: Some(
            [
                ("time".to_string(), "stamp".to_string()),
                ("M1".to_string(), "left front".to_string()),
            ]
            .into(),
        ),
        time_unit: Some(TimeUnit::Ms),
        current_unit: Some(CurrentUnit::MA),
        ..LogOptions::default()
    };
    let log = parse_log(
        "stamp,left front,other\n0,100,1\n10,200,2\n".as_bytes(),
        &options,
    )
    .unwrap();
    assert_eq!(log.time_s, [0.0, 0.01]);
    assert_eq!(motor(&log, 1), [0.1, 0.2]);
    assert_eq!(log.columns["time"], "stamp");
    let bad = LogOptions {
        columns: Some([("M1".to_string(), "nope".to_string())].into()),
        ..LogOptions::default()
    };
    let e = parse_log("t,M1\n0,1\n1,2\n".as_bytes(), &bad).unwrap_err();
    assert!(e.message.contains("nope"), "{e}");
}

#[test]
fn warnings_for_blank_trailing_lines_and_dropped_samples() {
    let log = parse(
        "t,M1,M2\n0,1,2\n0.001,1,2\n0.002,,2\n0.003,1,2\n0.004,1,2\n0.006,1,2\n0.007,1,2\n\n\n",
    );
    // The empty cell is a missing sample of M1 (issue 25): the row is kept and M1 filled
    // between its own samples at 0.001 s and 0.003 s.
    assert_eq!(log.samples(), 7);
    assert!((motor(&log, 1)[2] - 1.0).abs() < 1e-12);
    let w = log.warnings.join(" | ");
    assert!(w.contains("blank line(s) skipped: line 9, 10"), "{w}");
    assert!(w.contains("missing samples") && w.contains("`M1` 1"), "{w}");
    assert!(w.contains("gap"), "{w}");
}

#[test]
fn bad_files_name_the_line_and_column() {
    let e = error("t,M1,M2\n0,1,2\n0.1,1,abc\n");
    assert_eq!((e.line, e.column), (3, Some(3)));
    assert!(
        e.message.contains("abc") && e.expected.contains("number"),
        "{e}"
    );
    assert_eq!(e.column_name.as_deref(), Some("M2"));
    let e = error("t,M1,M2\n0,1,2\n0.1,1\n");
    assert_eq!(e.line, 3);
    assert!(
        e.message.contains("2 fields") && e.message.contains("3"),
        "{e}"
    );
    let e = error("");
    assert_eq!(e.line, 1);
    assert!(e.message.contains("empty"));
    let e = error("t,M1\n");
    assert!(e.message.contains("no data"), "{e}");
    let e = error("x,M1\n0,1\n1,2\n");
    assert_eq!(e.line, 1);
    assert!(e.message.contains("no time column"), "{e}");
    let e = error("t,M1\n0,1\n0.2,1\n0.1,1\n");
    assert_eq!((e.line, e.column), (4, Some(1)));
    assert!(e.message.contains("back"), "{e}");
    let e = error("t,M1\n0,1\n0,1\n");
    assert!(e.message.contains("repeats"), "{e}");
    // A `NaN` cell is a missing sample (issue 25); a channel with none at all is refused
    // at its column.
    let e = error("t,M1\n0,NaN\n1,NaN\n");
    assert_eq!((e.line, e.column), (1, Some(2)));
    assert!(e.message.contains("no sample"), "{e}");
    let e = error("t,M1\n0,inf\n1,1\n");
    assert!(e.message.contains("finite"), "{e}");
    assert_eq!((e.line, e.column), (2, Some(2)));
    let e = error("t,speed\n0,1\n1,2\n");
    assert!(e.message.contains("no current column"), "{e}");
    let e = error("# only a comment\n\n");
    assert!(e.message.contains("comment"), "{e}");
}

#[test]
fn current_columns_named_in_other_languages_are_motors() {
    let log = parse(
        "Zeit [ms];Strom M1 [mA];Strom M2 [mA];Motorstrom 3 [mA];corriente M4 [mA]\n0;100;200;300;400\n1;110;210;310;410\n",
    );
    assert_eq!(log.columns["time"], "Zeit [ms]");
    assert_eq!(log.columns["M1"], "Strom M1 [mA]");
    assert_eq!(log.columns["M2"], "Strom M2 [mA]");
    assert_eq!(log.columns["M3"], "Motorstrom 3 [mA]");
    assert_eq!(log.columns["M4"], "corriente M4 [mA]");
    assert_eq!(motor(&log, 3), [0.3, 0.31]);
    // A voltage stays a voltage, and words that are not currents do not become motors.
    let log =
        parse("time_s,courant moteur 1 (A),Spannung (V),Temperatur 2\n0,1,12,30\n1,1,12,31\n");
    assert_eq!(log.columns["M1"], "courant moteur 1 (A)");
    assert_eq!(log.columns["voltage"], "Spannung (V)");
    assert!(!log.columns.contains_key("M2"), "{:?}", log.columns);
}

// ---- Real labs' shapes (issue 12): header rows, logger names, units that are not currents.

use omnisim::analysis::csvlog::preview_log;

fn fixture(name: &str) -> String {
    let path = format!("{}/tests/data/logs/{name}", env!("CARGO_MANIFEST_DIR"));
    std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{path}: {e}"))
}

/// The file's cells by a plain split (no parser): rows after `skip` lines, column `k`.
fn cells(text: &str, delimiter: char, skip: usize, k: usize) -> Vec<f64> {
    text.lines()
        .skip(skip)
        .map(|l| l.trim_end_matches('\r').split(delimiter).nth(k).unwrap())
        .map(|c| c.parse::<f64>().unwrap())
        .collect()
}

fn extra<'a>(log: &'a ParsedLog, header: &str) -> &'a [f64] {
    &log.extras
        .iter()
        .find(|(h, _)| h == header)
        .unwrap_or_else(|| {
            panic!(
                "no kept column {header}: {:?}",
                log.extras.iter().map(|e| &e.0).collect::<Vec<_>>()
            )
        })
        .1
}

#[test]
fn three_header_rows_with_a_units_row_short_names_and_trailing_semicolons() {
    let text = fixture("omni3-three-header-rows.csv");
    let log = parse(&text);
    assert_eq!(log.delimiter, ';');
    assert_eq!(log.header_rows.len(), 3, "{:?}", log.header_rows);
    assert_eq!(log.header_rows[1][0], "ms");
    assert_eq!(log.columns["time"], "time");
    assert_eq!(log.columns["M1"], "1st motor current");
    assert_eq!(log.columns["M2"], "2nd motor current");
    assert_eq!(log.columns["M3"], "3rd motor current");
    assert_eq!(log.motors.len(), 3, "{:?}", log.columns);
    assert!(
        log.total_a.is_none() && log.voltage_v.is_none(),
        "{:?}",
        log.columns
    );
    assert_eq!(log.time_unit, Some(TimeUnit::Ms));
    assert_eq!(log.current_unit, Some(CurrentUnit::A));
    assert_eq!(log.samples(), 300);
    // Values against the file's own cells (time in ms → s).
    let t_ms = cells(&text, ';', 3, 0);
    for (a, b) in log.time_s.iter().zip(&t_ms) {
        assert!((a - b * 1e-3).abs() < 1e-12);
    }
    assert_eq!(motor(&log, 2), cells(&text, ';', 3, 17).as_slice());
    // Every other column is kept, in its own unit, under its long name.
    assert_eq!(
        log.extras.len(),
        15,
        "{:?}",
        log.extras.iter().map(|e| &e.0).collect::<Vec<_>>()
    );
    assert_eq!(
        extra(&log, "x set speed"),
        cells(&text, ';', 3, 1).as_slice()
    );
    assert_eq!(extra(&log, "heading"), cells(&text, ';', 3, 15).as_slice());
    let info = &log.column_info;
    assert_eq!(info.len(), 19);
    assert_eq!(info[1].unit.as_deref(), Some("m/s"));
    assert_eq!(info[1].aliases, ["xsetspeed"]);
    assert_eq!(info[10].unit.as_deref(), Some("ticks"));
    assert_eq!(info[16].unit.as_deref(), Some("A"));
    assert_eq!(info[16].role.as_deref(), Some("M1"));
    assert_eq!(info[4].role, None, "a set-point is never a current");
    assert!(
        !log.warnings.iter().any(|w| w.contains("no unit")),
        "{:?}",
        log.warnings
    );
}

#[test]
fn short_names_and_a_unitless_millisecond_clock_are_read_as_ms_with_a_warning() {
    let text = fixture("omni3-short-names-ms-no-unit.csv");
    let log = parse(&text);
    assert_eq!(log.columns["M1"], "m1cur");
    assert_eq!(log.columns["M3"], "m3cur");
    assert_eq!(log.motors.len(), 3, "{:?}", log.columns);
    assert_eq!(log.time_unit, Some(TimeUnit::Ms));
    assert!(
        log.warnings.iter().any(|w| w.contains("milliseconds")),
        "{:?}",
        log.warnings
    );
    // ~30 Hz: a step of 33.3 ms, 300 samples ≈ 10 s.
    assert!(
        (log.duration_s() - 299.0 * 0.0334).abs() < 0.05,
        "{}",
        log.duration_s()
    );
    for set_point in ["m1setspeed", "m1speed", "xsetspeed", "setvel", "m1ticks"] {
        assert!(
            log.extras.iter().any(|(h, _)| h == set_point),
            "{set_point} not kept"
        );
    }
    // A step of 0.1 s is seconds; a step of 1 (a sample index?) stays seconds too.
    let log = parse("t,m1cur\n0,1\n0.1,2\n0.2,3\n");
    assert_eq!(log.time_unit, None);
    assert!((log.duration_s() - 0.2).abs() < 1e-12);
}

#[test]
fn two_motor_currents_named_by_side_with_an_epoch_clock() {
    let text = fixture("skid-curL-curR-epoch.csv");
    let log = parse(&text);
    assert_eq!(log.columns["M1"], "curL");
    assert_eq!(log.columns["M2"], "curR");
    assert_eq!(log.motors.len(), 2, "{:?}", log.columns);
    assert_eq!(log.motor_labels[&1], "left");
    assert_eq!(log.motor_labels[&2], "right");
    assert_eq!(log.samples(), 3600);
    assert!(log.time_s[0] > 1.7e9, "epoch seconds stay seconds");
    assert!(
        (log.duration_s() - 3599.0 / 6.0).abs() < 1.0,
        "{}",
        log.duration_s()
    );
    assert_eq!(extra(&log, "velL"), cells(&text, ',', 1, 3).as_slice());
    assert_eq!(motor(&log, 2), cells(&text, ',', 1, 2).as_slice());
}

#[test]
fn logger_names_of_currents_are_recognised_and_set_points_never_are() {
    for (header, n) in [
        ("m1cur", 1),
        ("m3cur", 3),
        ("curL", 1),
        ("curR", 2),
        ("cur_left", 1),
        ("cur_right", 2),
        ("current left", 1),
        ("I_M1", 1),
        ("I_M4", 4),
        ("motor current 1", 1),
        ("motor current 6", 6),
        ("1st motor current", 1),
        ("2nd motor current", 2),
        ("3rd motor current", 3),
        ("MotorCurrent2", 2),
        ("iFrontLeft", 1),
        ("I_rr", 4),
    ] {
        let log = parse(&format!("time,{header}\n0,1\n0.1,2\n"));
        assert_eq!(
            log.columns.get(&format!("M{n}")).map(String::as_str),
            Some(header),
            "{header}: {:?}",
            log.columns
        );
    }
    for header in [
        "m1setcur",
        "m1setspeed",
        "m1speed",
        "velL",
        "vel_left",
        "xsetspeed",
        "setvel",
        "motor 1 speed",
        "1st motor set speed",
        "m1ticks",
        "M1 rpm",
        "m1pwm",
        "enc1",
        "target current 1",
        "I1 ref",
        "current_cmd_2",
    ] {
        let e = error(&format!("time,{header}\n0,1\n0.1,2\n"));
        assert!(e.message.contains("no current column"), "{header}: {e}");
    }
}

#[test]
fn a_unit_that_is_not_a_current_is_never_a_current_whatever_the_name() {
    let log = parse("t;I1;I2;I3;M4;I5\ns;A;m/s;rad/s;ticks;mA\n0;1;2;3;4;5\n0.1;1;2;3;4;5\n");
    assert_eq!(
        log.columns.keys().collect::<Vec<_>>(),
        ["M1", "M5", "time"],
        "{:?}",
        log.columns
    );
    assert_eq!(motor(&log, 5), [0.005, 0.005]);
    // In brackets too, and a `V` column is the voltage, not a motor.
    let log = parse("t [s],I1 [A],I2 [deg],M3 [V]\n0,1,2,12\n1,1,2,12\n");
    assert_eq!(log.motors.len(), 1, "{:?}", log.columns);
    assert!(!log.columns.contains_key("M3"), "{:?}", log.columns);
}

#[test]
fn a_partial_mapping_maps_only_what_it_names_by_long_or_short_name() {
    let text = fixture("omni3-three-header-rows.csv");
    let only = |pairs: &[(&str, &str)]| LogOptions {
        columns: Some(
            pairs
                .iter()
                .map(|(r, h)| (r.to_string(), h.to_string()))
                .collect(),
        ),
        ..LogOptions::default()
    };
    // Short names are accepted as well as long ones; the detected M2, M3 are not added.
    let log = parse_log(text.as_bytes(), &only(&[("M1", "m2cur")])).unwrap();
    assert_eq!(log.motors.len(), 1, "{:?}", log.columns);
    assert_eq!(log.columns["M1"], "2nd motor current");
    assert_eq!(log.columns["time"], "time", "time still detected");
    assert_eq!(motor(&log, 1), cells(&text, ';', 3, 17).as_slice());
    let log = parse_log(
        text.as_bytes(),
        &only(&[("M1", "1st motor current"), ("M2", "m3cur")]),
    )
    .unwrap();
    assert_eq!(log.motors.len(), 2, "{:?}", log.columns);
    // A column mapped away from detection is kept as an extra (not lost).
    assert!(log.extras.iter().any(|(h, _)| h == "2nd motor current"));
}

#[test]
fn a_file_without_a_current_column_previews_with_its_headers_units_and_rows() {
    let text = "time;speed;angle\nms;m/s;deg\n0;0.1;3\n33;0.2;4\n66;0.3;5\n";
    let e = error(text);
    assert!(e.message.contains("no current column"), "{e}");
    let log = preview_log(text.as_bytes(), &LogOptions::default()).unwrap();
    let unmapped = log.unmapped.as_ref().expect("unmapped");
    assert!(unmapped.message.contains("no current column"), "{unmapped}");
    assert_eq!(log.columns["time"], "time");
    assert_eq!(log.header_rows.len(), 2);
    assert_eq!(log.column_info[1].unit.as_deref(), Some("m/s"));
    assert_eq!(log.first_rows.len(), 3);
    assert_eq!(log.first_rows[1], ["33", "0.2", "4"]);
    assert_eq!(log.samples(), 0);
    // A bad cell is still the error it is.
    let bad = "time;cur1\n0;1\n1;x\n";
    let e = preview_log(bad.as_bytes(), &LogOptions::default()).unwrap_err();
    assert_eq!((e.line, e.column), (3, Some(2)));
}

#[test]
fn header_rows_and_skip_rows_options() {
    // A preamble of two lines and a header of two name rows: said by hand.
    let text = "logger v2\nsession 7, 2 rows of names\nTime;Strom links;Strom rechts\nt;I1;I2\n0;1;2\n1;3;4\n";
    let options = LogOptions {
        skip_rows: Some(2),
        header_rows: Some(2),
        ..LogOptions::default()
    };
    let log = parse_log(text.as_bytes(), &options).unwrap();
    assert_eq!(log.header_rows.len(), 2);
    assert_eq!(log.samples(), 2);
    assert_eq!(log.columns["M1"], "Strom links");
    assert_eq!(log.columns["M2"], "Strom rechts");
    // Without the options, the second names row is detected as such too.
    let log = parse("Time;Strom links;Strom rechts\nt;I1;I2\n0;1;2\n1;3;4\n");
    assert_eq!(log.header_rows.len(), 2);
    assert_eq!(log.samples(), 2);
    // header_rows = 0: no header at all.
    let log = parse_log(
        "0,1,2\n1,3,4\n".as_bytes(),
        &LogOptions {
            header_rows: Some(0),
            ..LogOptions::default()
        },
    )
    .unwrap();
    assert_eq!(log.motors.len(), 2);
    // More header rows than the file has: a line-located error.
    let e = parse_log(
        "t,I1\n0,1\n".as_bytes(),
        &LogOptions {
            header_rows: Some(5),
            ..LogOptions::default()
        },
    )
    .unwrap_err();
    assert!(e.line >= 1 && e.message.contains("header_rows"), "{e}");
}

#[test]
fn any_number_of_channels_with_a_total_and_a_voltage() {
    for n in [2usize, 3, 4, 6, 8] {
        let mut text = String::from("t [s]");
        for m in 1..=n {
            text.push_str(&format!(",I{m} [A]"));
        }
        text.push_str(",I_total [A],U_bat [V]\n");
        for k in 0..5 {
            text.push_str(&format!("{}", k as f64 * 0.01));
            for m in 1..=n {
                text.push_str(&format!(",{}", (m * 10 + k) as f64 / 100.0));
            }
            text.push_str(&format!(",{},12.{k}\n", n + k));
        }
        let log = parse(&text);
        assert_eq!(log.motors.len(), n, "{n}: {:?}", log.columns);
        assert_eq!(motor(&log, n)[4], (n * 10 + 4) as f64 / 100.0);
        assert_eq!(log.total_a.as_ref().unwrap()[0], n as f64);
        assert_eq!(log.voltage_v.as_ref().unwrap()[2], 12.2);
    }
}

#[test]
fn the_current_unit_a_is_accepted_as_documented() {
    let o: LogOptions = serde_json::from_str(r#"{"current_unit": "A"}"#).unwrap();
    assert_eq!(o.current_unit, Some(CurrentUnit::A));
    let o: LogOptions = serde_json::from_str(r#"{"current_unit": "mA"}"#).unwrap();
    assert_eq!(o.current_unit, Some(CurrentUnit::MA));
    assert!(serde_json::from_str::<LogOptions>(r#"{"current_unit": "kA"}"#).is_err());
}

/// `rostopic echo -p` output: a `%time` column of Unix nanoseconds and `field.` before
/// every message field. The time is read as ns (as seconds it would lie past the year
/// 5000) and said so; the steps are the 20 ms the logger wrote, to within the 256 ns an
/// f64 resolves at 1.7e18.
#[test]
fn rostopic_csv_with_nanosecond_unix_time_and_field_prefixes() {
    let log = parse(
        "%time,field.header.seq,field.current_m1,field.current_m2\n\
         1734300000000000000,1,0.5,0.6\n1734300000020000000,2,0.51,0.61\n1734300000040000000,3,0.52,0.62\n",
    );
    assert_eq!(log.columns["M1"], "field.current_m1");
    assert_eq!(log.columns["M2"], "field.current_m2");
    assert_eq!(log.time_unit, Some(TimeUnit::Ns));
    for w in log.time_s.windows(2) {
        assert!((w[1] - w[0] - 0.02).abs() < 1e-6, "{:?}", log.time_s);
    }
    assert_eq!(motor(&log, 2), [0.6, 0.61, 0.62]);
    assert!(
        log.warnings
            .iter()
            .any(|w| w.contains("Unix time in nanoseconds")),
        "{:?}",
        log.warnings
    );
}

/// Unix milliseconds from a 1 kHz logger (steps of 1, which the ms-step rule alone would
/// read as seconds) and Unix microseconds: the magnitude of the first stamp tells the unit.
#[test]
fn unix_millisecond_and_microsecond_stamps_without_a_unit() {
    let ms =
        parse("stamp,I1,I2\n1734300000000,0.1,0.2\n1734300000001,0.1,0.2\n1734300000002,0.1,0.2\n");
    assert_eq!(ms.time_unit, Some(TimeUnit::Ms));
    assert!(
        (ms.time_s[2] - ms.time_s[0] - 0.002).abs() < 1e-6,
        "{:?}",
        ms.time_s
    );
    let us = parse("t,I1,I2\n1734300000000000,0.1,0.2\n1734300000000500,0.1,0.2\n");
    assert_eq!(us.time_unit, Some(TimeUnit::Us));
    assert!(
        (us.time_s[1] - us.time_s[0] - 0.0005).abs() < 1e-6,
        "{:?}",
        us.time_s
    );
    // Unix seconds stay seconds.
    let s = parse("t,I1,I2\n1734300000.00,0.1,0.2\n1734300000.02,0.1,0.2\n");
    assert_eq!(s.time_unit, None);
    assert!((s.time_s[1] - s.time_s[0] - 0.02).abs() < 1e-6);
}

/// ISO 8601 date-times as pandas and loggers write them (`T` or a space, with or without
/// a zone, fractional seconds) are time stamps: the steps are the logger's, a zone shifts
/// every stamp alike, and the day boundary is crossed without a jump.
#[test]
fn iso_8601_date_times_are_time_stamps() {
    let zulu = parse(
        "timestamp,m1,m2\n2024-12-15T23:59:59.980Z,0.5,0.6\n2024-12-16T00:00:00.000Z,0.5,0.6\n2024-12-16T00:00:00.020Z,0.5,0.6\n",
    );
    for w in zulu.time_s.windows(2) {
        assert!((w[1] - w[0] - 0.02).abs() < 1e-6, "{:?}", zulu.time_s);
    }
    // 2024-12-16T00:00:00Z is 20 073 days after 1970-01-01.
    assert!(
        (zulu.time_s[1] - 20_073.0 * 86_400.0).abs() < 1e-6,
        "{:?}",
        zulu.time_s
    );
    let spaced = parse(
        "time,I1,I2\n2024-12-16 01:00:00.000+01:00,0.5,0.6\n2024-12-16 01:00:00.020+01:00,0.5,0.6\n",
    );
    assert!(
        (spaced.time_s[0] - zulu.time_s[1]).abs() < 1e-6,
        "the zone is applied"
    );
    assert!((spaced.time_s[1] - spaced.time_s[0] - 0.02).abs() < 1e-6);
    let bad = error("time,I1\n2024-13-01T00:00:00,0.5\n2024-13-01T00:00:01,0.5\n");
    assert_eq!((bad.line, bad.column), (2, Some(1)), "{bad:?}");
}

// Files as other tools write them (16 Dec 2026): a LabVIEW `.lvm`, a PicoScope export,
// VESC Tool's and ArduPilot's time columns, a PX4 battery log.

#[test]
fn a_labview_measurement_file_skips_both_headers_and_the_comment_column() {
    let text = "LabVIEW Measurement\t\nWriter_Version\t2\nReader_Version\t2\nSeparator\tTab\nDecimal_Separator\t.\nMulti_Headings\tNo\nX_Columns\tOne\nTime_Pref\tRelative\nOperator\tlab\nDate\t2026/12/16\nTime\t10:00:00.000\n***End_of_Header***\t\n\nChannels\t2\t\nSamples\t3\t3\t\nDate\t2026/12/16\t2026/12/16\t\nX_Dimension\tTime\tTime\t\nX0\t0.0000000000000000E+0\t0.0000000000000000E+0\t\nDelta_X\t0.001000\t0.001000\t\n***End_of_Header***\t\t\t\nX_Value\tCurrent_M1\tCurrent_M2\tComment\n0.000000\t0.500000\t0.600000\n0.001000\t0.510000\t0.610000\n0.002000\t0.520000\t0.620000\n";
    let log = parse(text);
    assert_eq!(log.time_s, [0.0, 0.001, 0.002]);
    assert_eq!(motor(&log, 1), [0.5, 0.51, 0.52]);
    assert_eq!(motor(&log, 2), [0.6, 0.61, 0.62]);
    assert_eq!(log.columns["time"], "X_Value");
    assert!(
        log.warnings
            .iter()
            .any(|w| w.contains("lines 1-20") && w.contains("LabVIEW")),
        "{:?}",
        log.warnings
    );
}

#[test]
fn oscilloscope_channels_by_letter_with_a_current_unit_are_motors_in_letter_order() {
    // PicoScope: names, a units row, a blank line, then the data.
    let text = "Time,Channel A,Channel B,Channel C,Channel D\r\n(ms),(A),(A),(mA),(A)\r\n\r\n0.0,0.512,0.498,505,0.501\r\n1.0,0.515,0.501,506,0.502\r\n";
    let log = parse(text);
    assert_eq!(log.time_s, [0.0, 0.001]);
    assert_eq!(motor(&log, 1), [0.512, 0.515]);
    assert_eq!(motor(&log, 2), [0.498, 0.501]);
    assert!((motor(&log, 3)[0] - 0.505).abs() < 1e-12, "mA column");
    assert_eq!(motor(&log, 4), [0.501, 0.502]);
    // A letter without a current unit names nothing: it could be a voltage probe.
    let volts = parse_log(
        "Time,Channel A,Channel B\n(ms),(V),(V)\n0,1,2\n".as_bytes(),
        &LogOptions::default(),
    );
    assert!(volts.is_err(), "{volts:?}");
}

#[test]
fn time_columns_named_in_their_unit_vesc_ms_today_and_ardupilot_time_us() {
    let vesc = parse("ms_today;current_m1;current_m2\n36000000;1.5;1.4\n36000010;1.6;1.5\n");
    assert_eq!(vesc.time_unit, Some(TimeUnit::Ms));
    assert!(
        (vesc.time_s[1] - vesc.time_s[0] - 0.010).abs() < 1e-9,
        "{:?}",
        vesc.time_s
    );
    let ardupilot = parse("TimeUS,M1,M2\n120000000,0.5,0.6\n120020000,0.5,0.6\n");
    assert_eq!(ardupilot.time_unit, Some(TimeUnit::Us));
    assert!((ardupilot.time_s[1] - ardupilot.time_s[0] - 0.020).abs() < 1e-9);
}

#[test]
fn a_battery_log_has_its_only_current_read_as_the_total_and_microsecond_steps_read_as_such() {
    // PX4's battery_status as ulog2csv writes it: `timestamp` in µs since boot, no unit.
    let mut text = String::from("timestamp,voltage_v,current_a,current_average_a,discharged_mah\n");
    for k in 0..200 {
        text.push_str(&format!(
            "{},{:.2},{:.3},2.4,{}\n",
            5_000_000 + 10_000 * k,
            16.1,
            2.5 + 0.001 * k as f64,
            k
        ));
    }
    let log = parse(&text);
    assert_eq!(log.columns["total"], "current_a");
    assert!(log.motors.is_empty());
    let total = log.total_a.as_ref().unwrap();
    assert!((total[1] - 2.501).abs() < 1e-12);
    assert_eq!(log.voltage_v.as_ref().unwrap()[0], 16.1);
    assert_eq!(log.time_unit, Some(TimeUnit::Us));
    assert!(
        (log.time_s[1] - log.time_s[0] - 0.01).abs() < 1e-9,
        "10 ms steps"
    );
    assert!(
        log.warnings
            .iter()
            .any(|w| w.contains("read as the total current")),
        "{:?}",
        log.warnings
    );
    assert!(
        log.warnings.iter().any(|w| w.contains("microseconds")),
        "{:?}",
        log.warnings
    );
    // Two currents that name no motor: neither is taken for the total.
    let two = parse_log(
        "t,current,strom\n0,1,2\n1,1,2\n".as_bytes(),
        &LogOptions::default(),
    );
    assert!(two.is_err(), "{two:?}");
}

#[test]
fn a_file_without_a_time_column_is_read_at_the_sample_rate_given() {
    // An Arduino's serial monitor dump: currents only, 100 rows a second.
    let text = "I1(mA),I2(mA),I3(mA),I4(mA)\n512,498,505,501\n515,,506,502\n520,499,507,503\n";
    let unmapped = parse_log(text.as_bytes(), &LogOptions::default()).unwrap_err();
    assert!(unmapped.message.contains("no time column"), "{unmapped}");
    assert!(unmapped.expected.contains("sample_hz"), "{unmapped:?}");
    let options = LogOptions {
        sample_hz: Some(100.0),
        ..LogOptions::default()
    };
    let log = parse_log(text.as_bytes(), &options).unwrap();
    // Row 2 has an empty cell, a missing sample filled between rows 1 and 3 (issue 25),
    // and every row keeps its own time slot.
    assert_eq!(log.time_s, [0.0, 0.01, 0.02]);
    assert!((motor(&log, 1)[2] - 0.520).abs() < 1e-12);
    assert_eq!(log.time_unit, Some(TimeUnit::S));
    assert!(
        log.warnings.iter().any(|w| w.contains("k / 100 Hz")),
        "{:?}",
        log.warnings
    );
    // A file with a time column keeps it: the rate is not used.
    let timed = parse_log("t [s],M1\n0,1\n0.5,2\n".as_bytes(), &options).unwrap();
    assert_eq!(timed.time_s, [0.0, 0.5]);
}

#[test]
fn a_charge_used_is_no_current_and_motors_numbered_from_zero_are_all_kept() {
    // ArduPilot's BAT: `Curr` is the current, `CurrTot` the charge used (mAh).
    let bat = parse("time_s,Curr,CurrTot\n0,2.5,0.0\n0.1,2.6,0.07\n0.2,2.7,0.14\n");
    assert_eq!(bat.columns["total"], "Curr");
    assert_eq!(bat.total_a.as_deref(), Some(&[2.5, 2.6, 2.7][..]));
    // As mavlogdump writes it, with the battery's instance number beside it.
    let full = parse(
        "timestamp,TimeUS,Inst,Volt,VoltR,Curr,CurrTot,EnrgTot,Temp,Res,RemPct
1765879200.0,60000000,0,15.8,15.9,2.827,0.00,0.00,0,0.01,95
1765879200.1,60100000,0,15.8,15.9,2.745,0.10,0.01,0,0.01,95
",
    );
    assert_eq!(full.columns["total"], "Curr", "{:?}", full.columns);
    assert_eq!(full.total_a.as_deref(), Some(&[2.827, 2.745][..]));
    let px4 = parse("t,current_a,discharged_mah\n0,2.5,0\n1,2.6,1\n");
    assert_eq!(px4.columns["total"], "current_a");
    // `current0, current1`: M1 and M2, in that order, said so; none is dropped.
    let zero = parse("time_s,current0,current1\n0,0.40,0.50\n0.01,0.41,0.51\n");
    assert_eq!(motor(&zero, 1), [0.40, 0.41]);
    assert_eq!(motor(&zero, 2), [0.50, 0.51]);
    assert_eq!(zero.columns["M1"], "current0");
    assert!(
        zero.warnings.iter().any(|w| w.contains("numbered from 0")),
        "{:?}",
        zero.warnings
    );
    // Numbered from 1, nothing moves.
    let one = parse("time_s,current1,current2\n0,0.40,0.50\n0.01,0.41,0.51\n");
    assert_eq!(one.columns["M1"], "current1");
}

#[test]
fn a_short_px4_clip_has_its_timestamp_in_microseconds() {
    let log = parse(
        "timestamp,voltage_v,current_a,remaining\n25000000,15.8,2.827,0.9\n25020000,15.8,2.745,0.9\n25040000,15.8,2.653,0.9\n",
    );
    assert_eq!(log.time_unit, Some(TimeUnit::Us));
    assert!(
        (log.time_s[1] - log.time_s[0] - 0.02).abs() < 1e-9,
        "{:?}",
        log.time_s
    );
}

#[test]
fn spreadsheet_date_times_in_their_locale() {
    // A German Excel: `;`, decimal commas, day first with dots, `Zeitstempel`.
    let de = parse(
        "\u{feff}Zeitstempel;Strom M1 [A];Strom M2 [A]\n16.12.2026 10:00:00,000;0,668;0,782\n16.12.2026 10:00:00,020;0,69;0,756\n",
    );
    assert_eq!(de.columns["time"], "Zeitstempel");
    assert!(
        (de.time_s[1] - de.time_s[0] - 0.020).abs() < 1e-6,
        "{:?}",
        de.time_s
    );
    assert!((motor(&de, 1)[1] - 0.69).abs() < 1e-12);
    // A US Excel: month first, 12-hour clock across noon (11:59:59 AM → 12:00:00 PM).
    let us = parse(
        "Timestamp,Motor 1 Current (A),Motor 2 Current (A)\n12/16/2026 11:59:59 AM,0.668,0.782\n12/16/2026 12:00:00 PM,0.69,0.756\n12/16/2026 12:00:01 PM,0.7,0.75\n",
    );
    assert_eq!(us.time_s[1] - us.time_s[0], 1.0);
    assert_eq!(us.time_s[2] - us.time_s[0], 2.0);
    // The two readings of one moment agree: 16 Dec 2026 10:00, day first or month first.
    let dmy = parse("Date Time, GMT+01:00;I1 [A]\n16/12/2026 10:00:00;1\n17/12/2026 10:00:00;1\n");
    let mdy = parse("Date Time, GMT+01:00,I1 [A]\n12/16/2026 10:00:00,1\n12/17/2026 10:00:00,1\n");
    assert_eq!(dmy.time_s, mdy.time_s);
    assert_eq!(dmy.time_s[1] - dmy.time_s[0], 86_400.0, "a day apart");
    // 12 AM is midnight; BenchLink's fraction after a fourth colon.
    let night = parse("Time,I1\n12/16/26 12:00:00 AM,1\n12/16/26 1:00:00 AM,1\n").time_s;
    assert_eq!(night[1] - night[0], 3600.0);
    let benchlink =
        parse("Time,I1 [A]\n12/16/2026 10:00:00:346,1\n12/16/2026 10:00:01:346,1\n").time_s;
    assert!((benchlink[1] - benchlink[0] - 1.0).abs() < 1e-9);
    // Separate date and time columns: the time column is the time, as before.
    let split = parse("Date,Time,I1 [A]\n16.12.2026,10:00:00,1\n16.12.2026,10:00:01,2\n");
    assert_eq!(split.columns["time"], "Time");
    // Not dates: a month 13 both ways round, a 25 o'clock.
    for bad in [
        "13/13/2026 10:00:00",
        "12/16/2026 25:00:00",
        "16.12.2026 10:61:00",
    ] {
        let e = parse_log(
            format!("Time,I1\n{bad},1\n{bad},2\n").as_bytes(),
            &LogOptions::default(),
        );
        assert!(e.is_err(), "{bad}: {e:?}");
    }
}

#[test]
fn plotjuggler_topic_paths_and_a_voltage_logged_less_often() {
    // PlotJuggler's export of a ROS 2 bag: `__time`, topic paths, the voltage topic
    // published once in five rows (its other cells empty, a trailing delimiter each).
    let mut text = String::from(
        "__time,/motors/front_left/current,/motors/front_right/current,/motors/rear_left/current,/motors/rear_right/current,/battery/voltage\n",
    );
    for k in 0..20 {
        let volts = if k % 5 == 0 {
            format!("{:.1}", 12.0 - 0.1 * (k / 5) as f64)
        } else {
            String::new()
        };
        text.push_str(&format!(
            "{:.6},0.{},0.7,0.6,0.5,{volts}\n",
            1_765_879_200.0 + 0.01 * k as f64,
            10 + k
        ));
    }
    let log = parse(&text);
    assert_eq!(log.samples(), 20, "no row dropped: {:?}", log.warnings);
    assert_eq!(log.columns["M1"], "/motors/front_left/current");
    assert_eq!(log.columns["M4"], "/motors/rear_right/current");
    assert!((motor(&log, 1)[3] - 0.13).abs() < 1e-12);
    let v = log.voltage_v.as_ref().unwrap();
    assert_eq!(v[0..5], [12.0; 5], "held until the next value");
    assert!((v[5] - 11.9).abs() < 1e-12 && (v[9] - 11.9).abs() < 1e-12);
    assert!(
        log.warnings
            .iter()
            .any(|w| w.contains("16 empty cell(s) of the voltage column")),
        "{:?}",
        log.warnings
    );
    // A notes column filled once: the header is still the first line, every row kept.
    let notes = parse("time_s,I1,Note\n0.00,0.5,start\n0.02,0.6,\n0.04,0.7,\n0.06,0.7,\n");
    assert_eq!(notes.samples(), 4);
    assert_eq!(notes.columns["M1"], "I1");
}

#[test]
fn the_plainest_of_several_unnamed_currents_is_the_total_and_a_leading_bracket_is_a_label() {
    // PX4 v1.14's battery_status: current_a beside current_filtered_a and current_average_a.
    let px4 = parse(
        "timestamp,voltage_v,current_a,current_filtered_a,current_average_a,discharged_mah\n0,16.1,2.5,2.4,2.4,0\n100000,16.1,2.6,2.5,2.4,1\n",
    );
    assert_eq!(px4.columns["total"], "current_a");
    assert!(
        px4.warnings.iter().any(|w| w.contains("plainest")),
        "{:?}",
        px4.warnings
    );
    // Dynamixel Wizard: `[ID:001] Present Current(mA)`, the unit in the last brackets.
    let dxl = parse(
        "Time(ms),[ID:001] Present Current(mA),[ID:002] Present Current(mA),[ID:001] Present Velocity(rpm)\n0,668.00,782.00,45.8\n32,690.00,756.00,45.8\n",
    );
    assert_eq!(dxl.columns["M1"], "[ID:001] Present Current(mA)");
    assert_eq!(dxl.columns["M2"], "[ID:002] Present Current(mA)");
    assert!((motor(&dxl, 1)[1] - 0.690).abs() < 1e-12, "mA");
    assert!((dxl.time_s[1] - 0.032).abs() < 1e-12);
    assert!(
        !dxl.columns.contains_key("M3"),
        "the velocity is no current"
    );
}

#[test]
fn a_french_excel_csv_in_windows_1252_is_read_with_a_warning() {
    // `Horodatage;Intensité moteur 1 (A);…` as Excel FR saves it: é is the byte 0xE9.
    let mut bytes = b"Horodatage;Intensit\xe9 moteur 1 (A);Intensit\xe9 moteur 2 (A)\r\n".to_vec();
    bytes.extend_from_slice(
        b"16/12/2026 10:00:00,000;0,668;0,782\r\n16/12/2026 10:00:00,020;0,69;0,756\r\n",
    );
    let log = parse_log(&bytes[..], &LogOptions::default()).unwrap();
    assert_eq!(log.columns["M1"], "Intensité moteur 1 (A)");
    assert!((log.time_s[1] - log.time_s[0] - 0.02).abs() < 1e-6);
    assert!((motor(&log, 2)[1] - 0.756).abs() < 1e-12);
    assert!(
        log.warnings
            .iter()
            .any(|w| w.contains("Windows-1252") && w.contains("line 1")),
        "{:?}",
        log.warnings
    );
    // Valid UTF-8 says nothing of the kind.
    let utf8 = parse(
        "Horodatage;Intensité moteur 1 (A)\n16/12/2026 10:00:00,000;0,5\n16/12/2026 10:00:01,000;0,5\n",
    );
    assert!(!utf8.warnings.iter().any(|w| w.contains("Windows-1252")));
}

#[test]
fn a_footer_after_the_data_is_skipped_and_a_repeated_header_is_named() {
    // Statistics rows and an end marker after a blank line, as a logger's export ends.
    let log = parse(
        "t [s],I1 [A],I2 [A]\n0,0.5,0.6\n0.1,0.6,0.7\n0.2,0.7,0.8\n\nMean,0.6,0.7\nMax,0.7,0.8\nEnd of data\n",
    );
    assert_eq!(log.time_s, [0.0, 0.1, 0.2]);
    assert_eq!(motor(&log, 2), [0.6, 0.7, 0.8]);
    assert!(
        log.warnings
            .iter()
            .any(|w| w.contains("lines 6-8 after the data")),
        "{:?}",
        log.warnings
    );
    // Not data with data after it is still the error it was, at its line.
    let e = error("t [s],I1 [A]\n0,0.5\n0.1,0.6\nMean,0.6\n0.2,0.7\n");
    assert_eq!(e.line, 4, "{e}");
    assert!(e.message.contains("`Mean` is not a time"), "{e}");
    // Two logs joined (`cat a.csv b.csv`): the repeated header is named.
    let e = error("t_ms,I1\n0,0.5\n10,0.6\nt_ms,I1\n0,0.5\n10,0.6\n");
    assert_eq!(e.line, 4, "{e}");
    assert!(e.message.contains("header repeats"), "{e}");
}

#[test]
fn motor_controllers_and_current_sensors_by_their_own_names() {
    // ODrive: axis0/axis1 Iq, numbered from 0.
    let odrive = parse(
        "time,axis0.motor.foc.Iq_measured,axis1.motor.foc.Iq_measured,axis0.vel_estimate,vbus_voltage\n18234.512,0.668,-0.782,2.5,24.0\n18234.522,0.69,-0.756,2.5,24.0\n",
    );
    assert_eq!(odrive.columns["M1"], "axis0.motor.foc.Iq_measured");
    assert_eq!(odrive.columns["M2"], "axis1.motor.foc.Iq_measured");
    assert_eq!(odrive.columns["voltage"], "vbus_voltage");
    // PX4 esc_status: esc[0..1].esc_current among the ESCs' other fields.
    let esc = parse(
        "timestamp,esc_count,esc[0].esc_rpm,esc[0].esc_current,esc[1].esc_rpm,esc[1].esc_current\n25000000,2,3000,0.668,3000,0.782\n25100000,2,3000,0.69,3000,0.756\n",
    );
    assert_eq!(esc.columns["M1"], "esc[0].esc_current");
    assert_eq!(motor(&esc, 2), [0.782, 0.756]);
    // VESC Tool: the controller's input current is its total.
    let vesc = parse(
        "ms_today;input_voltage;current_motor;current_in;d_axis_current;amp_hours_used\n36000000;24.1;0.668;0.267;0.01;0.001\n36000050;24.1;0.69;0.276;0.01;0.001\n",
    );
    assert_eq!(vesc.columns["total"], "current_in");
    assert!(!vesc.columns.contains_key("M1"));
    // An INA219 per motor, in mA by the name's suffix.
    let ina = parse("millis,ina1_mA,ina2_mA\n0,668.0,782.0\n10,690.0,756.0\n");
    assert!((motor(&ina, 2)[1] - 0.756).abs() < 1e-12);
    // Four columns all named `Current [A]`: M1..M4 in column order, said so.
    let same =
        parse("Time [s],Current [A],Current [A],Current [A],Current [A]\n0,1,2,3,4\n0.1,1,2,3,4\n");
    for n in 1..=4 {
        assert_eq!(motor(&same, n)[0], n as f64);
    }
    assert!(
        same.warnings.iter().any(|w| w.contains("all named")),
        "{:?}",
        same.warnings
    );
}

#[test]
fn a_32_bit_microsecond_counter_that_wraps_is_unwrapped() {
    // A Teensy's micros() passes 2^32 − 1 between two rows, 10 ms apart:
    // (4 294 957 296 + 10 000) mod 2^32 = 0, then 10 000.
    let log = parse("micros,ina1_mA\n4294947296,668\n4294957296,690\n0,699\n10000,700\n");
    let t = &log.time_s;
    for k in 1..t.len() {
        assert!((t[k] - t[k - 1] - 0.01).abs() < 1e-9, "{t:?}");
    }
    assert!(
        log.warnings.iter().any(|w| w.contains("wrapped around")),
        "{:?}",
        log.warnings
    );
    // Going back anywhere else is still an error.
    let e = error("micros,ina1_mA\n2000000000,1\n1000000000,2\n");
    assert!(e.message.contains("goes back"), "{e}");
}

#[test]
fn an_old_mac_csv_with_carriage_returns_alone_is_read_line_by_line() {
    let log =
        parse("\u{feff}time [s],FL [A],FR [A],RL [A],RR [A]\r0,1,2,3,4\r0.1,1.5,2.5,3.5,4.5\r");
    assert_eq!(log.time_s, [0.0, 0.1]);
    assert_eq!(motor(&log, 4), [4.0, 4.5]);
    assert!(
        log.warnings.iter().any(|w| w.contains("CR alone")),
        "{:?}",
        log.warnings
    );
    // A bad cell is still named at its line, counted by those line ends.
    let e = error("time [s],I1 [A]\r0,1\r0.1,x\r");
    assert_eq!((e.line, e.column), (3, Some(2)), "{e}");
    // CRLF is as before: no such warning.
    let crlf = parse("time [s],I1 [A]\r\n0,1\r\n0.1,2\r\n");
    assert!(!crlf.warnings.iter().any(|w| w.contains("CR alone")));
}
