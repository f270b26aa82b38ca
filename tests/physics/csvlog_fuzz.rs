//! The log parser on arbitrary bytes and on mutated real-shaped files (issue 12): it never
//! panics, and every rejection names a line of the file (the API answers it as a 422 with
//! that line, `error.rs`).

use omnisim::analysis::csvlog::{CsvError, LogOptions, parse_log, preview_log};
use proptest::prelude::*;

fn fixture_head(name: &str, lines: usize) -> Vec<u8> {
    let path = format!("{}/tests/data/logs/{name}", env!("CARGO_MANIFEST_DIR"));
    let text = std::fs::read_to_string(&path).unwrap();
    let mut out = String::new();
    for l in text.split_inclusive('\n').take(lines) {
        out.push_str(l);
    }
    out.into_bytes()
}

fn shapes() -> Vec<Vec<u8>> {
    vec![
        fixture_head("omni3-three-header-rows.csv", 40),
        fixture_head("omni3-short-names-ms-no-unit.csv", 40),
        fixture_head("skid-curL-curR-epoch.csv", 40),
        b"Zeit [ms];I1 [mA];I2 [mA]\r\n0;1,5;2\r\n1;3;4,25\r\n".to_vec(),
        b"# rig\ntime,M1,M2,total,U\n0,1,2,3,12\n0.1,1,2,3,12\n".to_vec(),
        // A LabVIEW .lvm: two headers, then the names with their `Comment` column.
        b"LabVIEW Measurement\t\nWriter_Version\t2\nSeparator\tTab\n***End_of_Header***\t\n\nChannels\t2\t\nSamples\t3\t3\t\n***End_of_Header***\t\t\t\nX_Value\tCurrent_M1\tCurrent_M2\tComment\n0.000\t0.5\t0.6\n0.001\t0.51\t0.61\n0.002\t0.52\t0.62\n".to_vec(),
        // A PicoScope export: a units row, a blank line, channels by letter.
        b"Time,Channel A,Channel B\r\n(ms),(A),(mA)\r\n\r\n0.0,0.512,498\r\n1.0,0.515,501\r\n2.0,0.52,499\r\n".to_vec(),
        // A battery log: its only current is the total.
        b"timestamp,voltage_v,current_a,current_average_a\n0.00,16.1,2.5,2.4\n0.01,16.1,2.6,2.4\n".to_vec(),
    ]
}

/// A rejection must point into the file: a line between 1 and one past the last.
fn check(bytes: &[u8], result: Result<omnisim::analysis::csvlog::ParsedLog, CsvError>) {
    // Lines end with LF, or with CR alone in an old Mac's file (read so by the parser).
    let lines = bytes
        .split(|&b| b == b'\n')
        .count()
        .max(bytes.split(|&b| b == b'\r').count()) as u64;
    match result {
        Ok(log) => {
            assert!(log.time_s.windows(2).all(|w| w[0] < w[1]));
            for (_, v) in &log.motors {
                assert_eq!(v.len(), log.time_s.len());
                assert!(v.iter().all(|x| x.is_finite()));
            }
            for (_, v) in &log.extras {
                assert_eq!(v.len(), log.time_s.len());
            }
        }
        Err(e) => {
            assert!(
                e.line >= 1 && e.line <= lines + 2,
                "line {} of {lines}: {e}",
                e.line
            );
            assert!(!e.message.is_empty() && !e.expected.is_empty(), "{e:?}");
            let text = e.to_string();
            assert_eq!(
                text.matches("line ").count(),
                1 + e.message.matches("line ").count(),
                "the location once: {text}"
            );
        }
    }
}

#[derive(Debug, Clone)]
enum Mutation {
    Replace(usize, u8),
    Delete(usize, usize),
    Insert(usize, Vec<u8>),
    DuplicateLine(usize),
}

fn mutation() -> impl Strategy<Value = Mutation> {
    prop_oneof![
        (any::<usize>(), any::<u8>()).prop_map(|(p, b)| Mutation::Replace(p, b)),
        (any::<usize>(), 1usize..40).prop_map(|(p, n)| Mutation::Delete(p, n)),
        (
            any::<usize>(),
            prop::collection::vec(
                prop_oneof![
                    Just(b';'),
                    Just(b','),
                    Just(b'\n'),
                    Just(b'"'),
                    Just(b'-'),
                    Just(b'.'),
                    Just(b'e'),
                    any::<u8>()
                ],
                1..6
            )
        )
            .prop_map(|(p, b)| Mutation::Insert(p, b)),
        any::<usize>().prop_map(Mutation::DuplicateLine),
    ]
}

fn apply(mut bytes: Vec<u8>, m: &Mutation) -> Vec<u8> {
    let n = bytes.len().max(1);
    match m {
        Mutation::Replace(p, b) => {
            if !bytes.is_empty() {
                bytes[p % n] = *b;
            }
        }
        Mutation::Delete(p, len) => {
            let start = p % n;
            let end = (start + len).min(bytes.len());
            bytes.drain(start.min(end)..end);
        }
        Mutation::Insert(p, b) => {
            let at = p % (bytes.len() + 1);
            bytes.splice(at..at, b.iter().copied());
        }
        Mutation::DuplicateLine(p) => {
            let lines: Vec<&[u8]> = bytes.split_inclusive(|&b| b == b'\n').collect();
            if !lines.is_empty() {
                let k = p % lines.len();
                let mut out = Vec::new();
                for (i, l) in lines.iter().enumerate() {
                    out.extend_from_slice(l);
                    if i == k {
                        out.extend_from_slice(l);
                    }
                }
                bytes = out;
            }
        }
    }
    bytes
}

fn options(header_rows: Option<usize>, skip_rows: Option<usize>) -> LogOptions {
    LogOptions {
        header_rows,
        skip_rows,
        // A rate for files that lose their time column to a mutation (or never had one).
        sample_hz: header_rows.map(|_| 100.0),
        ..LogOptions::default()
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(400))]

    #[test]
    fn arbitrary_bytes_never_panic_and_every_rejection_has_a_line(
        bytes in prop::collection::vec(any::<u8>(), 0..600),
        header_rows in prop::option::of(0usize..5),
        skip_rows in prop::option::of(0usize..4),
    ) {
        let o = options(header_rows, skip_rows);
        check(&bytes, parse_log(&bytes[..], &o));
        check(&bytes, preview_log(&bytes[..], &o));
    }

    #[test]
    fn mutated_real_shaped_files_never_panic_and_every_rejection_has_a_line(
        shape in 0usize..8,
        mutations in prop::collection::vec(mutation(), 1..6),
        header_rows in prop::option::of(0usize..5),
        skip_rows in prop::option::of(0usize..4),
    ) {
        let mut bytes = shapes()[shape].clone();
        for m in &mutations {
            bytes = apply(bytes, m);
        }
        for o in [LogOptions::default(), options(header_rows, skip_rows)] {
            check(&bytes, parse_log(&bytes[..], &o));
            check(&bytes, preview_log(&bytes[..], &o));
        }
    }
}

#[test]
fn the_unmutated_shapes_parse() {
    for (k, bytes) in shapes().iter().enumerate() {
        let log = parse_log(&bytes[..], &LogOptions::default())
            .unwrap_or_else(|e| panic!("shape {k}: {e}"));
        assert!(log.samples() >= 2, "shape {k}");
    }
}
