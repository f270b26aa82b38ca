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
    assert_eq!(log.samples(), 6, "the row with an empty cell is dropped");
    let w = log.warnings.join(" | ");
    assert!(w.contains("blank line(s) skipped: line 9, 10"), "{w}");
    assert!(w.contains("empty cell") && w.contains("line 4"), "{w}");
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
    let e = error("t,M1\n0,1\n1,NaN\n");
    assert_eq!((e.line, e.column), (3, Some(2)));
    assert!(e.message.contains("finite"), "{e}");
    let e = error("t,M1\n0,inf\n1,1\n");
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
