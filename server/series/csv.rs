//! CSV answers of series (runs, experiments, validations): a header row, then one row per
//! sample, numbers in the shortest form that reads back to the same f64 (zmij, as
//! serde_json uses: the same digits as the JSON answer).
//!
//! Two things make a 10 000-sample, 17-column answer (2.7 MB) fast to serve:
//! - Each column remembers its last number's text. Simulated series are piecewise
//!   constant in most columns (a segment at constant speed keeps the wheel speeds,
//!   torques and currents; paper C's square repeats 79 % of its numbers from the row
//!   before), and copying a remembered text costs a fraction of formatting it again.
//! - [`stream`] sends the rows in blocks while it formats the next ones, so formatting
//!   overlaps the transfer instead of preceding it.

use std::convert::Infallible;
use std::sync::Arc;

use axum::body::Body;
use bytes::Bytes;

use crate::db::codec::StoredSeries;

/// Longest shortest-round-trip f64 (`-2.2250738585072014e-308`, 24 bytes) and its comma.
const CELL: usize = 25;

/// A block of rows is sent once it holds about this many bytes.
const BLOCK_BYTES: usize = 256 * 1024;

/// What a number takes on average, with its comma: to size buffers and blocks.
const TYPICAL_CELL: usize = 16;

/// Formats rows of columns, remembering each column's last number.
struct RowWriter {
    buffer: zmij::Buffer,
    /// Per column: the bits of the last number, its text and comma, and the text's length
    /// with the comma (0: nothing remembered yet).
    memo: Vec<(u64, usize, [u8; CELL])>,
    /// One row, assembled in place: fixed-size copies instead of one growth check per cell.
    row: Vec<u8>,
}

impl RowWriter {
    fn new(columns: usize) -> RowWriter {
        RowWriter {
            buffer: zmij::Buffer::new(),
            memo: vec![(0, 0, [0; CELL]); columns],
            row: vec![0; columns * CELL + 1],
        }
    }

    fn write_row(&mut self, out: &mut Vec<u8>, columns: &[Vec<f64>], k: usize) {
        let mut end = 0;
        for (memo, column) in self.memo.iter_mut().zip(columns) {
            let v = column[k];
            let bits = v.to_bits();
            if memo.1 == 0 || memo.0 != bits {
                let text = self.buffer.format(v).as_bytes();
                memo.0 = bits;
                memo.1 = text.len() + 1;
                memo.2[..text.len()].copy_from_slice(text);
                memo.2[text.len()] = b',';
            }
            self.row[end..end + CELL].copy_from_slice(&memo.2);
            end += memo.1;
        }
        if end == 0 {
            // No columns: an empty line per row.
            out.push(b'\n');
            return;
        }
        // The last cell's comma becomes the line's end.
        self.row[end - 1] = b'\n';
        out.extend_from_slice(&self.row[..end]);
    }
}

/// The rows of an answer: all samples, or the ones downsampling picked.
#[derive(Debug, Clone)]
pub enum Rows {
    All(usize),
    Picked(Vec<usize>),
}

impl Rows {
    pub fn new(samples: usize, picked: Option<Vec<usize>>) -> Rows {
        picked.map_or(Rows::All(samples), Rows::Picked)
    }

    fn len(&self) -> usize {
        match self {
            Rows::All(n) => *n,
            Rows::Picked(rows) => rows.len(),
        }
    }

    fn get(&self, i: usize) -> usize {
        match self {
            Rows::All(_) => i,
            Rows::Picked(rows) => rows[i],
        }
    }
}

/// The answer cut in blocks of `rows_per_block` rows (about [`BLOCK_BYTES`]); block `b`
/// is `format_block(b)`, the header at the head of block 0.
struct Blocks {
    series: Arc<StoredSeries>,
    rows: Rows,
    rows_per_block: usize,
}

impl Blocks {
    fn new(series: Arc<StoredSeries>, rows: Rows) -> Blocks {
        let rows_per_block = (BLOCK_BYTES / (series.columns.len() * TYPICAL_CELL + 1)).max(1);
        Blocks {
            series,
            rows,
            rows_per_block,
        }
    }

    /// Blocks in the answer: at least one, for the header.
    fn count(&self) -> usize {
        self.rows.len().div_ceil(self.rows_per_block).max(1)
    }

    fn format_block(&self, b: usize) -> Vec<u8> {
        let start = b * self.rows_per_block;
        let range = start..(start + self.rows_per_block).min(self.rows.len());
        let mut block = if b == 0 {
            header(&self.series.names)
        } else {
            Vec::new()
        };
        write_rows(&mut block, &self.series.columns, &self.rows, range);
        block
    }
}

/// The whole answer in one buffer. Large answers are formatted in row ranges on several
/// threads (for a whole 1 M-sample log, say).
pub fn write(names: &[String], columns: &[Vec<f64>], rows: &Rows) -> Vec<u8> {
    let n = rows.len();
    let mut out = header(names);
    let threads = std::thread::available_parallelism()
        .map_or(1, |t| t.get())
        .min(8);
    if threads < 2 || n < 50_000 {
        write_rows(&mut out, columns, rows, 0..n);
        return out;
    }
    let chunk = n.div_ceil(threads);
    let parts: Vec<Vec<u8>> = std::thread::scope(|scope| {
        let handles: Vec<_> = (0..n)
            .step_by(chunk)
            .map(|start| {
                scope.spawn(move || {
                    let mut part = Vec::new();
                    write_rows(&mut part, columns, rows, start..(start + chunk).min(n));
                    part
                })
            })
            .collect();
        handles
            .into_iter()
            .map(|h| h.join().expect("CSV formatting does not panic"))
            .collect()
    });
    out.reserve(parts.iter().map(Vec::len).sum());
    for part in parts {
        out.extend_from_slice(&part);
    }
    out
}

/// The header row: the column names.
fn header(names: &[String]) -> Vec<u8> {
    let mut line = names.join(",").into_bytes();
    line.push(b'\n');
    line
}

fn write_rows(out: &mut Vec<u8>, columns: &[Vec<f64>], rows: &Rows, range: std::ops::Range<usize>) {
    // One growth of the buffer, not a dozen.
    out.reserve(range.len() * (columns.len() * TYPICAL_CELL + 1));
    let mut writer = RowWriter::new(columns.len());
    for i in range {
        writer.write_row(out, columns, rows.get(i));
    }
}

/// Blocks formatted ahead of the client, per thread. More would not be faster: threads
/// formatting ahead take the CPU from the transfer they are feeding (a 10 000-sample
/// answer took ~1 ms longer formatted all at once on this 2-core machine), and they bound
/// the memory of a large answer (up to 6 M samples, 1.6 GB).
const AHEAD_BLOCKS: usize = 2;

/// A body that is sent block by block as it is formatted, on up to two blocking threads
/// (one formats the even blocks, the other the odd ones). When the last block is sent,
/// `complete` receives them all (to cache the answer) if they are at most `keep_bytes`;
/// if the client goes away first, formatting stops and `complete` is not called.
pub fn stream(
    series: Arc<StoredSeries>,
    rows: Rows,
    keep_bytes: usize,
    complete: impl FnOnce(Vec<Bytes>) + Send + 'static,
) -> Body {
    let blocks = Arc::new(Blocks::new(series, rows));
    let count = blocks.count();
    let threads = std::thread::available_parallelism()
        .map_or(1, |t| t.get())
        .clamp(1, 2)
        .min(count);
    let receivers: Vec<_> = (0..threads)
        .map(|first| {
            let (tx, rx) = tokio::sync::mpsc::channel::<Bytes>(AHEAD_BLOCKS);
            let blocks = blocks.clone();
            tokio::task::spawn_blocking(move || {
                for b in (first..count).step_by(threads) {
                    if tx
                        .blocking_send(Bytes::from(blocks.format_block(b)))
                        .is_err()
                    {
                        return;
                    }
                }
            });
            rx
        })
        .collect();
    struct Merge<F> {
        receivers: Vec<tokio::sync::mpsc::Receiver<Bytes>>,
        next: usize,
        count: usize,
        /// The blocks sent so far, while they fit in `keep_bytes`.
        sent: Vec<Bytes>,
        sent_bytes: usize,
        keep_bytes: usize,
        complete: Option<F>,
    }
    let merge = Merge {
        receivers,
        next: 0,
        count,
        sent: Vec::new(),
        sent_bytes: 0,
        keep_bytes,
        complete: Some(complete),
    };
    let body = futures_util::stream::unfold(merge, |mut m| async move {
        if m.next == m.count {
            if let Some(complete) = m.complete.take() {
                complete(std::mem::take(&mut m.sent));
            }
            return None;
        }
        let threads = m.receivers.len();
        let block = m.receivers[m.next % threads].recv().await?;
        m.next += 1;
        if m.complete.is_some() {
            m.sent_bytes += block.len();
            if m.sent_bytes <= m.keep_bytes {
                m.sent.push(block.clone());
            } else {
                // Too large to keep: let each block go once it is sent.
                m.complete = None;
                m.sent = Vec::new();
            }
        }
        Some((Ok::<_, Infallible>(block), m))
    });
    // Fused: `unfold` panics when polled after its end, and the compression layer polls
    // once more (a gzip or br CSV answer was cut short by that panic; found by the
    // Python client's tests).
    Body::from_stream(futures_util::StreamExt::fuse(body))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn reference(names: &[String], columns: &[Vec<f64>], rows: &[usize]) -> String {
        let mut out = names.join(",");
        out.push('\n');
        for &k in rows {
            let cells: Vec<String> = columns
                .iter()
                .map(|c| {
                    let v = c[k];
                    // serde_json's digits for finite numbers (the JSON answer's).
                    if v.is_finite() {
                        serde_json::to_string(&v).unwrap()
                    } else {
                        zmij::Buffer::new().format(v).to_string()
                    }
                })
                .collect();
            out.push_str(&cells.join(","));
            out.push('\n');
        }
        out
    }

    fn sample_columns(n: usize) -> (Vec<String>, Vec<Vec<f64>>) {
        let names = ["t_s", "flat", "step", "wild"].map(String::from).to_vec();
        let columns = vec![
            (0..n).map(|k| k as f64 * 1e-3).collect(),
            vec![0.2975; n],
            (0..n).map(|k| if k < n / 2 { 1.0 } else { -0.0 }).collect(),
            (0..n)
                .map(|k| match k % 7 {
                    0 => f64::MIN_POSITIVE,
                    1 => -f64::MAX,
                    2 => f64::NAN,
                    3 => f64::INFINITY,
                    4 => 1e-300 * k as f64,
                    _ => (k as f64).sin() * 1e6,
                })
                .collect(),
        ];
        (names, columns)
    }

    #[test]
    fn every_number_reads_back_to_the_same_f64_with_the_json_digits() {
        let (names, columns) = sample_columns(100_003);
        let all: Vec<usize> = (0..100_003).collect();
        let text = String::from_utf8(write(&names, &columns, &Rows::All(100_003))).unwrap();
        assert_eq!(text, reference(&names, &columns, &all));
        for (k, line) in text.lines().skip(1).enumerate() {
            let cells: Vec<f64> = line.split(',').map(|c| c.parse().unwrap()).collect();
            assert_eq!(cells.len(), columns.len(), "row {k}");
            for (cell, column) in cells.iter().zip(&columns) {
                let stored = column[k];
                assert!(
                    cell.to_bits() == stored.to_bits() || (cell.is_nan() && stored.is_nan()),
                    "row {k}: {cell} read back, {stored} stored"
                );
            }
        }
    }

    #[test]
    fn picked_rows_and_blocks_give_the_same_text() {
        let (names, columns) = sample_columns(20_000);
        let picked = vec![0, 1, 2, 9_999, 10_000, 19_999];
        let rows = Rows::Picked(picked.clone());
        let text = write(&names, &columns, &rows);
        assert_eq!(
            String::from_utf8(text.clone()).unwrap(),
            reference(&names, &columns, &picked)
        );
        let series = StoredSeries {
            names: names.clone(),
            columns: columns.clone(),
        };
        let cut = Blocks::new(Arc::new(series), Rows::All(20_000));
        let blocks: Vec<Vec<u8>> = (0..cut.count()).map(|b| cut.format_block(b)).collect();
        assert!(
            blocks.len() > 3,
            "a 20 000-row answer comes in several blocks"
        );
        assert_eq!(blocks.concat(), write(&names, &columns, &Rows::All(20_000)));
    }

    #[test]
    fn an_empty_series_is_its_header() {
        let names = vec!["t_s".to_string(), "p_w".to_string()];
        let columns = vec![Vec::new(), Vec::new()];
        assert_eq!(write(&names, &columns, &Rows::All(0)), b"t_s,p_w\n");
    }

    #[tokio::test(flavor = "multi_thread", worker_threads = 2)]
    async fn a_streamed_answer_is_the_whole_answer_and_is_handed_over_to_cache() {
        let (names, columns) = sample_columns(50_001);
        let whole = write(&names, &columns, &Rows::All(50_001));
        let (tx, rx) = tokio::sync::oneshot::channel();
        let series = Arc::new(StoredSeries { names, columns });
        let body = stream(series, Rows::All(50_001), usize::MAX, move |blocks| {
            let _ = tx.send(blocks);
        });
        let sent = axum::body::to_bytes(body, usize::MAX).await.unwrap();
        assert_eq!(sent, whole);
        let blocks = rx
            .await
            .expect("the blocks are handed over once all are sent");
        assert!(blocks.len() > 2);
        assert_eq!(blocks.concat(), whole);
    }

    #[tokio::test(flavor = "multi_thread", worker_threads = 2)]
    async fn a_client_that_goes_away_stops_the_formatting_and_caches_nothing() {
        let (names, columns) = sample_columns(200_000);
        let (tx, rx) = tokio::sync::oneshot::channel::<Vec<Bytes>>();
        let series = Arc::new(StoredSeries { names, columns });
        let body = stream(series, Rows::All(200_000), usize::MAX, move |blocks| {
            let _ = tx.send(blocks);
        });
        let mut frames = body.into_data_stream();
        use futures_util::StreamExt;
        assert!(frames.next().await.is_some());
        drop(frames);
        assert!(rx.await.is_err(), "an answer cut off is not cached");
    }

    #[tokio::test(flavor = "multi_thread", worker_threads = 2)]
    async fn a_large_answer_is_sent_whole_but_not_kept() {
        // 200 000 rows: 50 blocks, far more than are formatted ahead of the client.
        let (names, columns) = sample_columns(200_000);
        let whole = write(&names, &columns, &Rows::All(200_000));
        let (tx, rx) = tokio::sync::oneshot::channel::<Vec<Bytes>>();
        let series = Arc::new(StoredSeries { names, columns });
        let body = stream(series, Rows::All(200_000), 1 << 20, move |blocks| {
            let _ = tx.send(blocks);
        });
        let sent = axum::body::to_bytes(body, usize::MAX).await.unwrap();
        assert!(sent.len() > 1 << 20);
        assert_eq!(sent, whole);
        assert!(
            rx.await.is_err(),
            "an answer over keep_bytes is not handed over"
        );
    }
}
