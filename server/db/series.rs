//! A run's series in the `run_series` table: one BLOB per channel. The codec
//! `f64le-xor-shuffle-lz4` is lossless: each f64's bits are XORed with the previous
//! sample's (smooth signals share sign, exponent and leading mantissa bits, so the high
//! bytes become zero), the eight byte planes are laid one after the other, and the result
//! is LZ4-compressed. A 10 000-sample, 17-channel run takes ~1.4 MB raw, a fraction of it so.

use anyhow::{Context, bail};
use sqlx::{FromRow, Sqlite, SqliteConnection};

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
    let planes = lz4_flex::decompress_size_prepended(data).context("corrupt series channel")?;
    if planes.len() != samples * 8 {
        bail!(
            "series channel holds {} bytes, expected {}",
            planes.len(),
            samples * 8
        );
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
pub async fn insert(
    conn: &mut SqliteConnection,
    run_seq: i64,
    channels: &[Channel],
) -> sqlx::Result<()> {
    if channels.is_empty() {
        return Ok(());
    }
    let mut builder = sqlx::QueryBuilder::<Sqlite>::new(
        "INSERT INTO run_series (run_seq, idx, name, codec, samples, data) ",
    );
    builder.push_values(channels.iter().enumerate(), |mut b, (idx, ch)| {
        b.push_bind(run_seq)
            .push_bind(idx as i64)
            .push_bind(ch.name.as_str())
            .push_bind(CODEC)
            .push_bind(ch.samples as i64)
            .push_bind(ch.data.as_slice());
    });
    builder.build().execute(conn).await?;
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
    pool: &sqlx::SqlitePool,
    run_seq: i64,
) -> sqlx::Result<Vec<(String, String, i64, Vec<u8>)>> {
    let rows: Vec<ChannelRow> = sqlx::query_as(
        "SELECT name, codec, samples, data FROM run_series WHERE run_seq = ? ORDER BY idx",
    )
    .bind(run_seq)
    .fetch_all(pool)
    .await?;
    Ok(rows
        .into_iter()
        .map(|r| (r.name, r.codec, r.samples, r.data))
        .collect())
}

pub fn decode(raw: Vec<(String, String, i64, Vec<u8>)>) -> anyhow::Result<StoredSeries> {
    let mut names = Vec::with_capacity(raw.len());
    let mut columns = Vec::with_capacity(raw.len());
    for (name, codec, samples, data) in raw {
        if codec != CODEC {
            bail!("unknown series codec `{codec}`");
        }
        columns.push(decode_column(&data, samples as usize)?);
        names.push(name);
    }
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
}
