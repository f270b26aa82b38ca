//! A series in the `run_series` and `experiment_series` tables: one BLOB per channel,
//! its codec named beside it (the `codec` column), so that a store written by an earlier
//! build is read as it was written.
//!
//! - `col-v2` ([`COLUMNS_V2`], runs since issue 31): a tag byte, then whichever of three
//!   forms the column fits. A regular time grid (`k / rate` or `start + k·step`, with the
//!   few samples off it, e.g. the trajectory's end time, kept exactly) takes 22 bytes and
//!   is exact to the bit. Positions (`x_m`, `y_m`, `x_ref_m`, `y_ref_m`) are rounded to
//!   whole multiples of 0.1 µm and stored as integers less their first or second
//!   difference's prediction (a steadily moving robot's second differences are 0 or ±1).
//!   Every other column is lossless: each sample's bits less those of its prediction (the
//!   previous sample, or the line through the two before it, whichever is smaller over the
//!   column). Residuals are zigzagged, laid out as byte planes, the all-zero planes left
//!   out, and the rest LZ4-compressed. A paper C square run (10 001 samples, 17 channels)
//!   takes ~X kB instead of 66 kB.
//! - `f64le-xor-shuffle-lz4` ([`XOR_LZ4`], every run before issue 31, and uploaded logs,
//!   which are stored exactly as measured): each f64's bits XORed with the previous
//!   sample's, the eight byte planes one after the other, LZ4. Lossless.

use anyhow::{Context, bail};
use sqlx::FromRow;

use super::{Conn, Placeholders, Pool};

use crate::model::series::Series;

/// The codec of uploaded logs, and of runs stored before issue 31.
pub const XOR_LZ4: &str = "f64le-xor-shuffle-lz4";

/// One channel ready to store.
#[derive(Debug, Clone)]
pub struct Channel {
    pub name: String,
    /// Its codec: [`COLUMNS_V2`] or [`XOR_LZ4`].
    pub codec: &'static str,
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

/// Encodes one column as `f64le-xor-shuffle-lz4` (lossless; uploaded logs).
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

/// Encodes every column of a run's series as `col-v2` (CPU work: call it on a blocking
/// thread), and gives back the series as it will be served: its positions rounded as
/// stored, so that the run answers the same numbers kept in memory as read from the store.
pub fn encode_run(series: Series) -> (Vec<Channel>, StoredSeries) {
    let names = series.column_names();
    let mut columns = series.into_columns();
    let channels = names
        .iter()
        .zip(&mut columns)
        .map(|(name, values)| Channel {
            name: name.clone(),
            codec: COLUMNS_V2,
            samples: values.len(),
            data: encode_v2(values, is_position(name)),
        })
        .collect();
    (channels, StoredSeries { names, columns })
}

/// A run's series as [`encode_run`] would serve it, without encoding it: its positions
/// rounded as stored (a summary-only sweep run's series, recomputed on demand, answers
/// what the same run with its series stored answers).
pub fn as_stored(series: Series) -> StoredSeries {
    let names = series.column_names();
    let mut columns = series.into_columns();
    for (name, values) in names.iter().zip(&mut columns) {
        if is_position(name) {
            round_as_stored(values);
        }
    }
    StoredSeries { names, columns }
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
            .bind(ch.codec)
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

/// Decodes stored channels, whichever codec each was written with (CPU work: call it off
/// the async threads). A large series is decoded on two threads, a share of the columns
/// each.
pub fn decode(raw: Vec<(String, String, i64, Vec<u8>)>) -> anyhow::Result<StoredSeries> {
    if let Some((_, codec, _, _)) = raw
        .iter()
        .find(|(_, codec, _, _)| codec != XOR_LZ4 && codec != COLUMNS_V2)
    {
        bail!("unknown series codec `{codec}`");
    }
    let decode_all = |channels: &[(String, String, i64, Vec<u8>)]| {
        let mut planes = Vec::new();
        channels
            .iter()
            .map(|(_, codec, samples, data)| {
                let samples = usize::try_from(*samples).context("corrupt series channel")?;
                if codec == COLUMNS_V2 {
                    decode_v2(data, samples)
                } else {
                    decode_column_with(data, samples, &mut planes)
                }
            })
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

// `col-v2`: one tagged blob per channel, its form chosen by what the column holds.

/// The codec of the series runs store since issue 31 (one byte of tag, then the column).
pub const COLUMNS_V2: &str = "col-v2";

/// Positions stored as whole multiples of 0.1 µm (`x_m`, `y_m` and their references).
pub const POSITION_SCALE: f64 = 1e7;

const TAG_GRID: u8 = 1;
const TAG_PREDICTED: u8 = 2;
const TAG_QUANTISED: u8 = 3;

/// Grid formulas: `k / a` (a sample rate: the models' `k / sample_hz`) or `a + k·b`.
const GRID_OVER_RATE: u8 = 0;
const GRID_STEP: u8 = 1;

/// Predictors of a lossless column: the previous sample, or the line through the two
/// before it.
const PREDICT_PREVIOUS: u8 = 0;
const PREDICT_LINEAR: u8 = 1;

/// Whether a run's column is a position, stored to [`POSITION_SCALE`].
pub fn is_position(name: &str) -> bool {
    matches!(name, "x_m" | "y_m" | "x_ref_m" | "y_ref_m")
}

/// Encodes one column as `col-v2`: `[tag][u32 samples]` and the form's own bytes. A position column (`quantise`) is rounded to whole
/// multiples of 1/[`POSITION_SCALE`] in place: `values` is then what decoding gives back,
/// the numbers a run serves whether it is read from the store or kept in memory. A
/// column that cannot be so rounded (a value not finite or beyond 10⁸ m) stays exact.
pub fn encode_v2(values: &mut [f64], quantise: bool) -> Vec<u8> {
    let mut out = if let Some(grid) = encode_grid(values) {
        grid
    } else if quantise && let Some(ints) = quantums(values, POSITION_SCALE) {
        encode_quantised(values, &ints, POSITION_SCALE)
    } else {
        encode_predicted(values)
    };
    // The sample count after the tag: a blob checks itself against its row.
    let count = u32::try_from(values.len()).expect("a series of fewer than 2^32 samples");
    out.splice(1..1, count.to_le_bytes());
    out
}

/// What [`encode_v2`] leaves in a position column: rounded to whole multiples of
/// 1/[`POSITION_SCALE`], unless it is a regular grid (stored exactly) or holds a value
/// that cannot be rounded.
fn round_as_stored(values: &mut [f64]) {
    if encode_grid(values).is_none()
        && let Some(ints) = quantums(values, POSITION_SCALE)
    {
        for (v, k) in values.iter_mut().zip(&ints) {
            *v = *k as f64 / POSITION_SCALE;
        }
    }
}

/// Every value's [`quantum`], or None if one does not have one.
fn quantums(values: &[f64], scale: f64) -> Option<Vec<i64>> {
    values.iter().map(|&x| quantum(x, scale)).collect()
}

/// The integer `x·scale` rounds to, when it is exact in an f64 (below 2^53).
fn quantum(x: f64, scale: f64) -> Option<i64> {
    let k = (x * scale).round();
    (k.is_finite() && k.abs() < 9_007_199_254_740_992.0).then_some(k as i64)
}

fn zigzag(v: i64) -> u64 {
    ((v << 1) ^ (v >> 63)) as u64
}

fn unzigzag(u: u64) -> i64 {
    ((u >> 1) as i64) ^ -((u & 1) as i64)
}

/// Bytes a residual needs (its significant bytes): what choosing a predictor minimises.
fn cost(r: u64) -> u64 {
    u64::from((64 - r.leading_zeros()).div_ceil(8))
}

/// `[mask][lz4(planes)]`: the byte planes of the residuals that are not all zero, one
/// after the other (bit p of the mask: plane p is stored), LZ4-compressed.
fn put_planes(out: &mut Vec<u8>, residuals: &[u64]) {
    let all = residuals.iter().fold(0u64, |a, r| a | r);
    let mask = (0..8).fold(0u8, |m, p| {
        if (all >> (8 * p)) & 0xff != 0 {
            m | (1 << p)
        } else {
            m
        }
    });
    out.push(mask);
    if mask == 0 {
        return;
    }
    let n = residuals.len();
    let mut planes = Vec::with_capacity(n * mask.count_ones() as usize);
    for p in (0..8).filter(|p| mask & (1 << p) != 0) {
        let shift = 8 * p;
        planes.extend(residuals.iter().map(|r| (r >> shift) as u8));
    }
    out.extend(lz4_flex::compress_prepend_size(&planes));
}

/// The residuals [`put_planes`] wrote, block by block to `each` (so that the passes over
/// one block stay in the cache).
fn take_planes(data: &[u8], samples: usize, mut each: impl FnMut(&[u64])) -> anyhow::Result<()> {
    let (&mask, rest) = data.split_first().context("corrupt series channel")?;
    let stored = mask.count_ones() as usize;
    let planes = if stored == 0 {
        if !rest.is_empty() {
            bail!("corrupt series channel: bytes after an empty plane mask");
        }
        Vec::new()
    } else {
        let planes = lz4_flex::decompress_size_prepended(rest).context("corrupt series channel")?;
        if planes.len() != stored * samples {
            bail!(
                "series channel holds {} bytes of residuals, expected {}",
                planes.len(),
                stored * samples
            );
        }
        planes
    };
    const BLOCK: usize = 4096;
    let mut block = [0u64; BLOCK];
    for start in (0..samples).step_by(BLOCK) {
        let len = BLOCK.min(samples - start);
        let block = &mut block[..len];
        block.fill(0);
        for (i, p) in (0..8).filter(|p| mask & (1 << p) != 0).enumerate() {
            let shift = 8 * p;
            let plane = &planes[i * samples + start..i * samples + start + len];
            for (r, &byte) in block.iter_mut().zip(plane) {
                *r |= u64::from(byte) << shift;
            }
        }
        each(block);
    }
    Ok(())
}

/// A regular time grid: `k / rate` or `start + k·step` for every sample but a few (the
/// models' last sample is the trajectory's end time), each exception kept exactly. None
/// when the column is no such grid (more than 1 % of exceptions).
fn encode_grid(values: &[f64]) -> Option<Vec<u8>> {
    let n = values.len();
    if n < 3 {
        return None;
    }
    let allowed = n / 100 + 1;
    let exceptions = |formula: &dyn Fn(usize) -> f64| -> Option<Vec<(u32, u64)>> {
        let mut out = Vec::new();
        for (k, v) in values.iter().enumerate() {
            if formula(k).to_bits() != v.to_bits() {
                out.push((u32::try_from(k).ok()?, v.to_bits()));
                if out.len() > allowed {
                    return None;
                }
            }
        }
        Some(out)
    };
    let mut candidates: Vec<(u8, f64, f64)> = Vec::new();
    if values[0].to_bits() == 0 && values[1] > 0.0 {
        let rate = 1.0 / values[1];
        candidates.push((GRID_OVER_RATE, rate, 0.0));
        if rate.round() != rate && (rate.round() - rate).abs() < 1e-9 * rate {
            candidates.push((GRID_OVER_RATE, rate.round(), 0.0));
        }
    }
    candidates.push((GRID_STEP, values[0], values[1] - values[0]));
    // (formula, a, b, exceptions)
    type Grid = (u8, f64, f64, Vec<(u32, u64)>);
    let mut best: Option<Grid> = None;
    for (formula, a, b) in candidates {
        let found = match formula {
            GRID_OVER_RATE => exceptions(&|k| k as f64 / a),
            _ => exceptions(&|k| a + k as f64 * b),
        };
        if let Some(found) = found
            && best.as_ref().is_none_or(|(.., e)| found.len() < e.len())
        {
            best = Some((formula, a, b, found));
        }
    }
    let (formula, a, b, exceptions) = best?;
    let mut out = Vec::with_capacity(22 + 12 * exceptions.len());
    out.push(TAG_GRID);
    out.push(formula);
    out.extend(a.to_le_bytes());
    out.extend(b.to_le_bytes());
    out.extend((exceptions.len() as u32).to_le_bytes());
    for (k, bits) in exceptions {
        out.extend(k.to_le_bytes());
        out.extend(bits.to_le_bytes());
    }
    Some(out)
}

fn decode_grid(data: &[u8], samples: usize) -> anyhow::Result<Vec<f64>> {
    let mut r = Reader(data);
    let formula = r.u8()?;
    let a = f64::from_bits(r.u64()?);
    let b = f64::from_bits(r.u64()?);
    let count = r.u32()? as usize;
    let mut out: Vec<f64> = match formula {
        GRID_OVER_RATE => (0..samples).map(|k| k as f64 / a).collect(),
        GRID_STEP => (0..samples).map(|k| a + k as f64 * b).collect(),
        other => bail!("corrupt series channel: unknown grid formula {other}"),
    };
    for _ in 0..count {
        let k = r.u32()? as usize;
        let bits = r.u64()?;
        *out.get_mut(k)
            .context("corrupt series channel: a grid exception past the end")? =
            f64::from_bits(bits);
    }
    if !r.0.is_empty() {
        bail!("corrupt series channel: bytes after the grid");
    }
    Ok(out)
}

/// The bits a lossless column's sample `k` is predicted as, from the samples before it
/// (decoding computes the same from the same values: IEEE arithmetic, no NaN payloads,
/// whose bits differ between CPUs, ever reach the prediction).
fn predict(predictor: u8, before: &[f64]) -> u64 {
    match (predictor, before) {
        (_, []) => 0,
        (PREDICT_LINEAR, [.., a, b]) => {
            let p = 2.0 * b - a;
            if p.is_finite() {
                p.to_bits()
            } else {
                b.to_bits()
            }
        }
        (_, [.., b]) => b.to_bits(),
    }
}

/// Lossless: each sample's bits minus its prediction's (zigzag), in byte planes, LZ4. For
/// smooth signals the residuals are a few units in the last place.
fn encode_predicted(values: &[f64]) -> Vec<u8> {
    let residuals = |predictor: u8| -> Vec<u64> {
        (0..values.len())
            .map(|k| {
                let p = predict(predictor, &values[k.saturating_sub(2)..k]);
                zigzag(values[k].to_bits().wrapping_sub(p) as i64)
            })
            .collect()
    };
    let previous = residuals(PREDICT_PREVIOUS);
    let linear = residuals(PREDICT_LINEAR);
    let size = |r: &[u64]| r.iter().map(|&x| cost(x)).sum::<u64>();
    let (predictor, chosen) = if size(&linear) < size(&previous) {
        (PREDICT_LINEAR, linear)
    } else {
        (PREDICT_PREVIOUS, previous)
    };
    let mut out = vec![TAG_PREDICTED, predictor];
    put_planes(&mut out, &chosen);
    out
}

fn decode_predicted(data: &[u8], samples: usize) -> anyhow::Result<Vec<f64>> {
    let (&predictor, rest) = data.split_first().context("corrupt series channel")?;
    if predictor > PREDICT_LINEAR {
        bail!("corrupt series channel: unknown predictor {predictor}");
    }
    let mut out: Vec<f64> = Vec::with_capacity(samples);
    take_planes(rest, samples, |block| {
        for &r in block {
            let k = out.len();
            let p = predict(predictor, &out[k.saturating_sub(2)..k]);
            out.push(f64::from_bits(p.wrapping_add(unzigzag(r) as u64)));
        }
    })?;
    Ok(out)
}

/// Positions: `round(x·scale)` (`ints`) as integers, less their first or second
/// difference's prediction (a robot moving steadily has second differences of 0 or ±1),
/// zigzag, byte planes, LZ4. Rounds `values` in place.
fn encode_quantised(values: &mut [f64], ints: &[i64], scale: f64) -> Vec<u8> {
    let residuals = |order: u8| -> Vec<u64> {
        (0..ints.len())
            .map(|k| {
                zigzag(ints[k].wrapping_sub(predict_int(order, &ints[k.saturating_sub(2)..k])))
            })
            .collect()
    };
    let first = residuals(1);
    let second = residuals(2);
    let size = |r: &[u64]| r.iter().map(|&x| cost(x)).sum::<u64>();
    let (order, chosen) = if size(&second) < size(&first) {
        (2, second)
    } else {
        (1, first)
    };
    for (v, k) in values.iter_mut().zip(ints) {
        *v = *k as f64 / scale;
    }
    let mut out = vec![TAG_QUANTISED];
    out.extend(scale.to_le_bytes());
    out.push(order);
    put_planes(&mut out, &chosen);
    out
}

fn predict_int(order: u8, before: &[i64]) -> i64 {
    match (order, before) {
        (_, []) => 0,
        (2, [a, b]) => b.wrapping_mul(2).wrapping_sub(*a),
        (_, [.., b]) => *b,
    }
}

fn decode_quantised(data: &[u8], samples: usize) -> anyhow::Result<Vec<f64>> {
    let mut r = Reader(data);
    let scale = f64::from_bits(r.u64()?);
    let order = r.u8()?;
    if !(scale.is_finite() && scale > 0.0 && (1..=2).contains(&order)) {
        bail!("corrupt series channel: scale {scale}, order {order}");
    }
    let mut ints: [i64; 2] = [0, 0];
    let mut seen = 0usize;
    let mut out = Vec::with_capacity(samples);
    take_planes(r.0, samples, |block| {
        for &res in block {
            let before = &ints[2usize.saturating_sub(seen.min(2))..];
            let k = predict_int(order, before).wrapping_add(unzigzag(res));
            ints = [ints[1], k];
            seen += 1;
            out.push(k as f64 / scale);
        }
    })?;
    Ok(out)
}

/// Decodes one `col-v2` channel of `samples` values.
pub fn decode_v2(data: &[u8], samples: usize) -> anyhow::Result<Vec<f64>> {
    let (&tag, rest) = data
        .split_first()
        .context("corrupt series channel: empty")?;
    let mut header = Reader(rest);
    let count = header.u32()? as usize;
    if count != samples {
        bail!("series channel holds {count} samples, expected {samples}");
    }
    let rest = header.0;
    let out = match tag {
        TAG_GRID => decode_grid(rest, samples)?,
        TAG_PREDICTED => decode_predicted(rest, samples)?,
        TAG_QUANTISED => decode_quantised(rest, samples)?,
        other => bail!("corrupt series channel: unknown column tag {other}"),
    };
    if out.len() != samples {
        bail!(
            "series channel holds {} samples, expected {samples}",
            out.len()
        );
    }
    Ok(out)
}

/// Little-endian fields off the front of a blob.
struct Reader<'a>(&'a [u8]);

impl Reader<'_> {
    fn take<const N: usize>(&mut self) -> anyhow::Result<[u8; N]> {
        if self.0.len() < N {
            bail!("corrupt series channel: truncated");
        }
        let (head, rest) = self.0.split_at(N);
        self.0 = rest;
        Ok(head.try_into().expect("N bytes"))
    }

    fn u8(&mut self) -> anyhow::Result<u8> {
        Ok(self.take::<1>()?[0])
    }

    fn u32(&mut self) -> anyhow::Result<u32> {
        Ok(u32::from_le_bytes(self.take()?))
    }

    fn u64(&mut self) -> anyhow::Result<u64> {
        Ok(u64::from_le_bytes(self.take()?))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn bits(v: &[f64]) -> Vec<u64> {
        v.iter().map(|x| x.to_bits()).collect()
    }

    fn awkward() -> Vec<f64> {
        (0..10_001)
            .map(|k| (k as f64 * 1e-3).sin() * 3.0 + if k % 97 == 0 { f64::NAN } else { 0.0 })
            .chain([0.0, -0.0, f64::INFINITY, f64::MIN_POSITIVE, 1e300, -1e300])
            .chain([
                f64::from_bits(0x7ff8_dead_beef_0001),
                f64::NEG_INFINITY,
                5e-324,
            ])
            .collect()
    }

    #[test]
    fn a_lossless_v2_column_survives_bit_for_bit_whatever_it_holds() {
        let values = awkward();
        let mut kept = values.clone();
        let data = encode_v2(&mut kept, false);
        assert_eq!(
            bits(&kept),
            bits(&values),
            "a lossless column is not changed"
        );
        assert_eq!(
            bits(&decode_v2(&data, values.len()).unwrap()),
            bits(&values)
        );
        // A position column holding what cannot be rounded stays exact too.
        let mut kept = values.clone();
        let data = encode_v2(&mut kept, true);
        assert_eq!(bits(&kept), bits(&values));
        assert_eq!(
            bits(&decode_v2(&data, values.len()).unwrap()),
            bits(&values)
        );
        for short in [vec![], vec![1.5], vec![-2.0, 3.0]] {
            let mut kept = short.clone();
            let data = encode_v2(&mut kept, false);
            assert_eq!(bits(&decode_v2(&data, short.len()).unwrap()), bits(&short));
        }
    }

    #[test]
    fn a_regular_time_grid_is_its_rate_and_the_samples_off_it() {
        // The models' grid: k / sample_hz, the last sample the trajectory's end time.
        for hz in [1000.0, 333.0, 20.0, 0.7] {
            let mut t: Vec<f64> = (0..5_000).map(|k| k as f64 / hz).collect();
            *t.last_mut().unwrap() = 4999.5 / hz;
            let values = t.clone();
            let data = encode_v2(&mut t, false);
            assert_eq!(data[0], TAG_GRID, "{hz} Hz");
            assert!(data.len() <= 40, "{hz} Hz: {} bytes", data.len());
            assert_eq!(
                bits(&decode_v2(&data, values.len()).unwrap()),
                bits(&values)
            );
        }
        // start + k·step, e.g. a log's clock.
        let mut t: Vec<f64> = (0..1000).map(|k| 17.25 + k as f64 * 0.5).collect();
        let values = t.clone();
        let data = encode_v2(&mut t, false);
        assert_eq!(data[0], TAG_GRID);
        assert_eq!(
            bits(&decode_v2(&data, values.len()).unwrap()),
            bits(&values)
        );
        // Jittered stamps are no grid: stored exactly all the same.
        let mut t: Vec<f64> = (0..1000)
            .map(|k| k as f64 * 1e-3 + if k % 3 == 0 { 1e-6 } else { 0.0 })
            .collect();
        let values = t.clone();
        let data = encode_v2(&mut t, false);
        assert_ne!(data[0], TAG_GRID);
        assert_eq!(
            bits(&decode_v2(&data, values.len()).unwrap()),
            bits(&values)
        );
    }

    #[test]
    fn positions_are_kept_within_a_tenth_of_a_micrometre_and_served_as_stored() {
        // A robot driving a circle of 1.7 m at 1 kHz, far from the origin too.
        for offset in [0.0, -12_345.678_9, 9.9e7] {
            let values: Vec<f64> = (0..10_001)
                .map(|k| offset + 1.7 * (k as f64 * 1e-3 * 0.8).cos())
                .collect();
            let mut served = values.clone();
            let data = encode_v2(&mut served, true);
            assert_eq!(data[0], TAG_QUANTISED, "offset {offset}");
            for (a, b) in values.iter().zip(&served) {
                assert!((a - b).abs() < 1e-7, "offset {offset}: {a} stored as {b}");
            }
            // What is served in memory is what the store gives back, to the bit.
            assert_eq!(
                bits(&decode_v2(&data, values.len()).unwrap()),
                bits(&served)
            );
            // Shortest decimals: a position reads as at most 7 decimals.
            if offset == 0.0 {
                assert!(served.iter().all(|x| {
                    let text = x.to_string();
                    text.split('.').nth(1).is_none_or(|d| d.len() <= 7)
                }));
                // Far smaller than the exact column.
                let exact = encode_v2(&mut values.clone(), false);
                assert!(
                    data.len() * 4 < exact.len(),
                    "{} vs {}",
                    data.len(),
                    exact.len()
                );
            }
        }
        // Beyond 2^53 tenths of a micrometre (about 9·10⁸ m) it is stored exactly.
        let mut far = vec![1e9, 1e9 + 0.5, 1e9 + 1.0];
        let data = encode_v2(&mut far, true);
        assert_ne!(data[0], TAG_QUANTISED);
        assert_eq!(far, vec![1e9, 1e9 + 0.5, 1e9 + 1.0]);
    }

    #[test]
    fn a_recomputed_series_is_rounded_as_a_stored_one() {
        let request = crate::scenarios::find("paperC-omni-square")
            .unwrap()
            .request();
        let series = crate::simulation::simulate(&request).unwrap().series;
        let (channels, served) = encode_run(series.clone());
        let recomputed = as_stored(series.clone());
        assert_eq!(recomputed.names, served.names);
        for ((a, b), exact) in recomputed
            .columns
            .iter()
            .zip(&served.columns)
            .zip(series.columns())
        {
            assert_eq!(bits(a), bits(b));
            assert!(a.iter().zip(exact).all(|(x, y)| (x - y).abs() <= 0.5e-7));
        }
        // And both are what the store gives back.
        let raw = channels
            .into_iter()
            .map(|c| (c.name, c.codec.to_string(), c.samples as i64, c.data))
            .collect();
        assert_eq!(decode(raw).unwrap(), served);
    }

    #[test]
    fn a_damaged_v2_blob_is_an_error_not_a_panic() {
        let mut columns = [
            (0..300).map(|k| k as f64 / 100.0).collect::<Vec<f64>>(),
            (0..300).map(|k| (k as f64 * 0.01).sin()).collect(),
        ];
        let mut position: Vec<f64> = (0..300).map(|k| k as f64 * 1e-3).collect();
        let blobs = [
            encode_v2(&mut columns[0], false),
            encode_v2(&mut columns[1], false),
            encode_v2(&mut position, true),
        ];
        for data in &blobs {
            assert!(decode_v2(data, 300).is_ok());
            for cut in 0..data.len() {
                let _ = decode_v2(&data[..cut], 300);
            }
            assert!(decode_v2(&data[..data.len() - 1], 300).is_err());
            assert!(decode_v2(data, 301).is_err());
            let mut flipped = data.clone();
            for k in 0..flipped.len() {
                flipped[k] ^= 0x5a;
                let _ = decode_v2(&flipped, 300);
                flipped[k] ^= 0x5a;
            }
        }
        assert!(decode_v2(&[9, 0, 0, 0, 0], 0).is_err());
    }

    #[test]
    fn a_series_of_old_and_new_channels_decodes_each_by_its_codec() {
        let a: Vec<f64> = (0..20_000).map(|k| k as f64 / 1000.0).collect();
        let b: Vec<f64> = (0..20_000).map(|k| (k as f64 * 1e-3).cos()).collect();
        let raw = vec![
            (
                "t_s".to_string(),
                XOR_LZ4.to_string(),
                20_000,
                encode_column(&a),
            ),
            (
                "x_m".to_string(),
                COLUMNS_V2.to_string(),
                20_000,
                encode_v2(&mut b.clone(), false),
            ),
            (
                "y_m".to_string(),
                XOR_LZ4.to_string(),
                20_000,
                encode_column(&b),
            ),
        ];
        let back = decode(raw).unwrap();
        assert_eq!(back.columns, vec![a, b.clone(), b]);
    }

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
                    XOR_LZ4.to_string(),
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
            XOR_LZ4.to_string(),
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
