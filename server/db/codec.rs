//! A run's series in the `run_series` table: one BLOB per channel. The codec
//! `f64le-xor-shuffle-lz4` is lossless: each f64's bits are XORed with the previous
//! sample's (smooth signals share sign, exponent and leading mantissa bits, so the high
//! bytes become zero), the eight byte planes are laid one after the other, and the result
//! is LZ4-compressed. A 10 000-sample, 17-channel run takes ~1.4 MB raw, a fraction of it so.

use anyhow::{Context, bail};
use sqlx::FromRow;

use super::{Conn, Placeholders, Pool};

use crate::model::series::Series;

pub const CODEC: &str = "f64le-xor-shuffle-lz4";

/// One channel ready to store.
#[derive(Debug, Clone)]
pub struct Channel {
    pub name: String,
    pub samples: usize,
    pub data: Vec<u8>,
}

/// A series as stored: column names and values, API.md order.
#[derive(Debug, Clone, PartialEq)]
pub struct StoredSeries {
    pub names: Vec<String>,
    pub columns: Vec<Vec<f64>>,
}

impl StoredSeries {
    pub fn len(&self) -> usize {
        self.columns.first().map_or(0, Vec::len)
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

pub fn encode_column(values: &[f64]) -> Vec<u8> {
    let n = values.len();
    let mut xored = Vec::with_capacity(n);
    let mut previous = 0u64;
    for v in values {
        let bits = v.to_bits();
        xored.push(bits ^ previous);
        previous = bits;
    }
    // Plane by plane, so each pass is a simple, vectorisable loop.
    let mut planes = vec![0u8; n * 8];
    for (plane, out) in planes.chunks_exact_mut(n.max(1)).enumerate().take(8) {
        let shift = 8 * plane as u32;
        for (byte, x) in out.iter_mut().zip(&xored) {
            *byte = (x >> shift) as u8;
        }
    }
    lz4_flex::compress_prepend_size(&planes)
}

pub fn decode_column(data: &[u8], samples: usize) -> anyhow::Result<Vec<f64>> {
    decode_column_with(data, samples, &mut Vec::new())
}

/// [`decode_column`] into a caller's scratch buffer for the byte planes: decoding a whole
/// series reuses one, instead of touching fresh memory for every column (page faults cost
/// as much as the decompression itself).
fn decode_column_with(
    data: &[u8],
    samples: usize,
    planes: &mut Vec<u8>,
) -> anyhow::Result<Vec<f64>> {
    let (size, compressed) =
        lz4_flex::block::uncompressed_size(data).context("corrupt series channel")?;
    if size != samples * 8 {
        bail!(
            "series channel holds {size} bytes, expected {}",
            samples * 8
        );
    }
    planes.clear();
    planes.resize(size, 0);
    let written =
        lz4_flex::block::decompress_into(compressed, planes).context("corrupt series channel")?;
    if written != size {
        bail!("series channel holds {written} bytes, expected {size}");
    }
    // Block by block, so that the eight plane passes over a block stay in the cache
    // (eight passes over a whole 1 M-sample column cost more than the decompression), and
    // the XOR chain is undone in the same block.
    const BLOCK: usize = 4096;
    let plane_of = |p: usize| &planes[p * samples..(p + 1) * samples];
    let mut out = Vec::with_capacity(samples);
    let mut xored = [0u64; BLOCK];
    let mut previous = 0u64;
    for start in (0..samples).step_by(BLOCK) {
        let len = BLOCK.min(samples - start);
        let block = &mut xored[..len];
        block.fill(0);
        for p in 0..8 {
            let shift = 8 * p as u32;
            for (x, &byte) in block.iter_mut().zip(&plane_of(p)[start..start + len]) {
                *x |= u64::from(byte) << shift;
            }
        }
        out.extend(block.iter().map(|&x| {
            previous ^= x;
            f64::from_bits(previous)
        }));
    }
    Ok(out)
}

/// Encodes every column of a series (CPU work: call it on a blocking thread).
pub fn encode(series: &Series) -> Vec<Channel> {
    series
        .column_names()
        .into_iter()
        .zip(series.columns())
        .map(|(name, values)| Channel {
            name,
            samples: values.len(),
            data: encode_column(values),
        })
        .collect()
}

/// Stores the channels of a run in one statement.
pub async fn insert(conn: &mut Conn, run_seq: i64, channels: &[Channel]) -> sqlx::Result<()> {
    if channels.is_empty() {
        return Ok(());
    }
    let sql = format!(
        "INSERT INTO run_series (run_seq, idx, name, codec, samples, data) VALUES {}",
        Placeholders::default().rows(channels.len(), 6)
    );
    let mut q = sqlx::query(sqlx::AssertSqlSafe(sql));
    for (idx, ch) in channels.iter().enumerate() {
        q = q
            .bind(run_seq)
            .bind(idx as i64)
            .bind(ch.name.as_str())
            .bind(CODEC)
            .bind(ch.samples as i64)
            .bind(ch.data.as_slice());
    }
    q.execute(conn).await?;
    Ok(())
}

#[derive(FromRow)]
struct ChannelRow {
    name: String,
    codec: String,
    samples: i64,
    data: Vec<u8>,
}

/// The raw channels of a run (decode them off the async threads with `decode`).
pub async fn load_raw(
    pool: &Pool,
    run_seq: i64,
) -> sqlx::Result<Vec<(String, String, i64, Vec<u8>)>> {
    let rows: Vec<ChannelRow> = sqlx::query_as(
        "SELECT name, codec, samples, data FROM run_series WHERE run_seq = $1 ORDER BY idx",
    )
    .bind(run_seq)
    .fetch_all(pool)
    .await?;
    Ok(rows
        .into_iter()
        .map(|r| (r.name, r.codec, r.samples, r.data))
        .collect())
}

/// Decodes stored channels (CPU work: call it off the async threads). A large series is
/// decoded on two threads, a share of the columns each.
pub fn decode(raw: Vec<(String, String, i64, Vec<u8>)>) -> anyhow::Result<StoredSeries> {
    if let Some((_, codec, _, _)) = raw.iter().find(|(_, codec, _, _)| codec != CODEC) {
        bail!("unknown series codec `{codec}`");
    }
    let decode_all = |channels: &[(String, String, i64, Vec<u8>)]| {
        let mut planes = Vec::new();
        channels
            .iter()
            .map(|(_, _, samples, data)| decode_column_with(data, *samples as usize, &mut planes))
            .collect::<anyhow::Result<Vec<_>>>()
    };
    let values: usize = raw.iter().map(|(_, _, samples, _)| *samples as usize).sum();
    let threads = std::thread::available_parallelism().map_or(1, |t| t.get());
    let columns = if threads < 2 || raw.len() < 2 || values < 100_000 {
        decode_all(&raw)?
    } else {
        let (first, second) = raw.split_at(raw.len() / 2);
        let (a, b) = std::thread::scope(|scope| {
            let other = scope.spawn(|| decode_all(second));
            let a = decode_all(first);
            (a, other.join().expect("decoding does not panic"))
        });
        let mut columns = a?;
        columns.extend(b?);
        columns
    };
    let names = raw.into_iter().map(|(name, ..)| name).collect();
    Ok(StoredSeries { names, columns })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_column_survives_encoding_bit_for_bit() {
        let values: Vec<f64> = (0..10_001)
            .map(|k| (k as f64 * 1e-3).sin() * 3.0 + if k % 97 == 0 { f64::NAN } else { 0.0 })
            .chain([0.0, -0.0, f64::INFINITY, f64::MIN_POSITIVE, 1e300])
            .collect();
        let back = decode_column(&encode_column(&values), values.len()).unwrap();
        let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        assert_eq!(bits(&back), bits(&values));
    }

    #[test]
    fn an_empty_column_encodes() {
        assert!(decode_column(&encode_column(&[]), 0).unwrap().is_empty());
    }

    #[test]
    fn a_truncated_blob_is_an_error_not_a_panic() {
        let data = encode_column(&[1.0, 2.0, 3.0]);
        assert!(decode_column(&data[..data.len() - 2], 3).is_err());
        assert!(decode_column(&data, 4).is_err());
    }

    #[test]
    fn a_large_series_decodes_in_column_order_on_two_threads() {
        // 17 columns of 10 001 samples: past the two-thread threshold.
        let columns: Vec<Vec<f64>> = (0..17)
            .map(|c| (0..10_001).map(|k| (k * (c + 1)) as f64 * 1e-3).collect())
            .collect();
        let raw = columns
            .iter()
            .enumerate()
            .map(|(c, v)| {
                (
                    format!("c{c}"),
                    CODEC.to_string(),
                    v.len() as i64,
                    encode_column(v),
                )
            })
            .collect();
        let back = decode(raw).unwrap();
        assert_eq!(
            back.names,
            (0..17).map(|c| format!("c{c}")).collect::<Vec<_>>()
        );
        assert_eq!(back.columns, columns);
    }

    #[test]
    fn an_unknown_codec_or_a_bad_channel_is_an_error() {
        let good = (
            String::from("a"),
            CODEC.to_string(),
            3,
            encode_column(&[1.0, 2.0, 3.0]),
        );
        let mut other = good.clone();
        other.1 = "f32-raw".into();
        assert!(decode(vec![good.clone(), other]).is_err());
        let mut short = good.clone();
        short.2 = 2;
        assert!(decode(vec![good, short]).is_err());
    }
}
