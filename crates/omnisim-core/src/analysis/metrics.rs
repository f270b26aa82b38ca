//! Simulated vs measured currents (MODEL.md section 7): alignment (interpolation onto the
//! measured time stamps, lag by cross-correlation, offset removal, moving average) and the
//! per-motor RMSE, MAE, Pearson r, bias and current/power balance of paper C Tables 3-6,
//! and the architecture table of Table 7.

use serde::{Deserialize, Serialize};

/// Linear interpolation of (t, y) at `at` (t strictly increasing); None outside [t0, tn].
pub fn interpolate(t: &[f64], y: &[f64], at: &[f64]) -> Vec<Option<f64>> {
    let mut out = Vec::with_capacity(at.len());
    let mut k = 0;
    for &x in at {
        if t.is_empty() || x < t[0] || x > t[t.len() - 1] {
            out.push(None);
            continue;
        }
        // `at` is usually increasing: walk forward, restart if it is not.
        if k >= t.len() || t[k] > x {
            k = 0;
        }
        while k + 1 < t.len() && t[k + 1] < x {
            k += 1;
        }
        if k + 1 >= t.len() {
            out.push(Some(y[t.len() - 1]));
            continue;
        }
        let (t0, t1) = (t[k], t[k + 1]);
        let w = if t1 > t0 {
            ((x - t0) / (t1 - t0)).clamp(0.0, 1.0)
        } else {
            0.0
        };
        out.push(Some(y[k] + w * (y[k + 1] - y[k])));
    }
    out
}

/// Where each of the points `at` falls in the increasing time stamps `t`: the left
/// neighbour and the weight of the right one. Computed once, applied to many channels.
pub struct InterpolationPlan {
    left: Vec<usize>,
    weight: Vec<f64>,
}

impl InterpolationPlan {
    /// Points outside [t0, tn] are clamped to the ends.
    pub fn new(t: &[f64], at: &[f64]) -> InterpolationPlan {
        InterpolationPlan::from_points(t, at.iter().copied())
    }

    /// [`new`](Self::new) for points computed on the fly (no array of them).
    pub fn from_points(t: &[f64], at: impl ExactSizeIterator<Item = f64>) -> InterpolationPlan {
        let last = t.len().saturating_sub(1);
        let mut left = Vec::with_capacity(at.len());
        let mut weight = Vec::with_capacity(at.len());
        let mut k = 0;
        for x in at {
            if k > last || (k > 0 && t[k] > x) {
                k = 0;
            }
            while k + 1 < last && t[k + 1] < x {
                k += 1;
            }
            let (t0, t1) = (t[k], t[(k + 1).min(last)]);
            let w = if t1 > t0 {
                ((x - t0) / (t1 - t0)).clamp(0.0, 1.0)
            } else {
                0.0
            };
            left.push(k);
            weight.push(w);
        }
        InterpolationPlan { left, weight }
    }

    pub fn apply(&self, y: &[f64]) -> Vec<f64> {
        let mut out = Vec::new();
        self.apply_into(y, &mut out);
        out
    }

    /// [`apply`](Self::apply) into a buffer that is reused from channel to channel.
    pub fn apply_into(&self, y: &[f64], out: &mut Vec<f64>) {
        let last = y.len().saturating_sub(1);
        out.clear();
        out.extend(
            self.left
                .iter()
                .zip(&self.weight)
                .map(|(&k, &w)| y[k] + w * (y[(k + 1).min(last)] - y[k])),
        );
    }

    /// For every channel c, [`compare`] of `sims[c]` interpolated by this plan with
    /// `meas[c]` (at least as long as the plan; `sims` and `meas` pair up): the same
    /// figures to the last bit, without the interpolated series. Up to four channels share
    /// each of the two passes over the plan, each channel in its own accumulators adding
    /// the same terms in the same order as `compare`; the interpolated value is computed
    /// as [`apply`](Self::apply) does, once per pass. The passes are bound by memory, so
    /// reading the plan and the data twice instead of writing and reading an interpolated
    /// copy of every channel is what saves the time.
    pub fn compare(&self, sims: &[&[f64]], meas: &[&[f64]]) -> Vec<Comparison> {
        const CH: usize = 4;
        let n = self.left.len();
        let mut out = Vec::with_capacity(sims.len().min(meas.len()));
        for (sg, mg) in sims.chunks(CH).zip(meas.chunks(CH)) {
            let count = sg.len().min(mg.len());
            if n == 0 {
                out.extend((0..count).map(|_| compare(&[], &[])));
                continue;
            }
            // Spare lanes repeat the group's last channel and are dropped.
            let y: [&[f64]; CH] = std::array::from_fn(|c| sg[c.min(count - 1)]);
            let m: [&[f64]; CH] = std::array::from_fn(|c| &mg[c.min(count - 1)][..n]);
            let last: [usize; CH] = std::array::from_fn(|c| y[c].len().saturating_sub(1));
            let at =
                |c: usize, k: usize, w: f64| y[c][k] + w * (y[c][(k + 1).min(last[c])] - y[c][k]);

            let (mut se, mut ae, mut bias) = ([0.0; CH], [0.0; CH], [0.0; CH]);
            let (mut ss, mut sm, mut sss, mut smm) =
                ([-0.0; CH], [-0.0; CH], [-0.0; CH], [-0.0; CH]);
            let (mut abs_s, mut abs_m) = ([-0.0; CH], [-0.0; CH]);
            for (i, (&k, &w)) in self.left.iter().zip(&self.weight).enumerate() {
                for c in 0..CH {
                    let (s, mv) = (at(c, k, w), m[c][i]);
                    let d = s - mv;
                    se[c] += d * d;
                    ae[c] += d.abs();
                    bias[c] += d;
                    ss[c] += s;
                    sm[c] += mv;
                    sss[c] += s * s;
                    smm[c] += mv * mv;
                    abs_s[c] += s.abs();
                    abs_m[c] += mv.abs();
                }
            }
            let nf = n as f64;
            let (ms, mm): ([f64; CH], [f64; CH]) = (
                std::array::from_fn(|c| ss[c] / nf),
                std::array::from_fn(|c| sm[c] / nf),
            );
            let (mut sxy, mut dxx, mut dyy) = ([0.0; CH], [0.0; CH], [0.0; CH]);
            if n >= 2 {
                for (i, (&k, &w)) in self.left.iter().zip(&self.weight).enumerate() {
                    for c in 0..CH {
                        let (dx, dy) = (at(c, k, w) - ms[c], m[c][i] - mm[c]);
                        sxy[c] += dx * dy;
                        dxx[c] += dx * dx;
                        dyy[c] += dy * dy;
                    }
                }
            }
            for c in 0..count {
                let sums = Sums {
                    a: ss[c],
                    b: sm[c],
                    aa: sss[c],
                    bb: smm[c],
                };
                out.push(Comparison {
                    agreement: Agreement {
                        rmse_a: (se[c] / nf).sqrt(),
                        mae_a: ae[c] / nf,
                        pearson: (n >= 2)
                            .then(|| sums.finish(sxy[c], dxx[c], dyy[c]))
                            .flatten(),
                        bias_a: bias[c] / nf,
                    },
                    simulated_mean_abs_a: abs_s[c] / nf,
                    measured_mean_abs_a: abs_m[c] / nf,
                });
            }
        }
        out
    }

    /// Points in the plan.
    pub fn len(&self) -> usize {
        self.left.len()
    }

    pub fn is_empty(&self) -> bool {
        self.left.is_empty()
    }
}

/// `y` linearly interpolated at the uniform grid `start + k·dt`, k = 0..count, with 0
/// outside [t0, tn]: what [`interpolate`] gives for that grid with `None` read as 0,
/// without materialising the grid or the options. `y(k)` is the value at `t[k]`, so a
/// derived channel (a sum of |I|) needs no array of its own.
pub fn interpolate_uniform(
    t: &[f64],
    y: impl Fn(usize) -> f64,
    start: f64,
    dt: f64,
    count: usize,
) -> Vec<f64> {
    let mut out = Vec::with_capacity(count);
    if t.is_empty() {
        out.resize(count, 0.0);
        return out;
    }
    let (first, last) = (t[0], t[t.len() - 1]);
    let mut k = 0;
    // y at the last interval's ends: the next point usually falls in the same interval or
    // the next one, so most points evaluate `y` once.
    let mut ends: Option<(usize, f64, f64)> = None;
    for j in 0..count {
        let x = start + j as f64 * dt;
        if x < first || x > last {
            out.push(0.0);
            continue;
        }
        if t[k] > x {
            k = 0;
        }
        while k + 1 < t.len() && t[k + 1] < x {
            k += 1;
        }
        if k + 1 >= t.len() {
            out.push(y(t.len() - 1));
            continue;
        }
        let (t0, t1) = (t[k], t[k + 1]);
        let w = if t1 > t0 {
            ((x - t0) / (t1 - t0)).clamp(0.0, 1.0)
        } else {
            0.0
        };
        let (y0, y1) = match ends {
            Some((e, y0, y1)) if e == k => (y0, y1),
            Some((e, _, y1)) if e + 1 == k => (y1, y(k + 1)),
            _ => (y(k), y(k + 1)),
        };
        ends = Some((k, y0, y1));
        out.push(y0 + w * (y1 - y0));
    }
    out
}

/// Centred moving average over `window` samples (odd; 1 = none), shrinking at the ends.
pub fn moving_average(x: &[f64], window: usize) -> Vec<f64> {
    if window <= 1 || x.is_empty() {
        return x.to_vec();
    }
    let half = window / 2;
    let mut prefix = Vec::with_capacity(x.len() + 1);
    prefix.push(0.0);
    for v in x {
        prefix.push(prefix[prefix.len() - 1] + v);
    }
    (0..x.len())
        .map(|k| {
            let lo = k.saturating_sub(half);
            let hi = (k + half + 1).min(x.len());
            (prefix[hi] - prefix[lo]) / (hi - lo) as f64
        })
        .collect()
}

/// Waveform agreement of one channel.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Agreement {
    pub rmse_a: f64,
    pub mae_a: f64,
    /// None when either series is constant (undefined).
    pub pearson: Option<f64>,
    /// mean(sim − meas), A.
    pub bias_a: f64,
}

/// Everything the validation reports of one channel: the [`Agreement`] and mean |I| of
/// both sides.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Comparison {
    pub agreement: Agreement,
    pub simulated_mean_abs_a: f64,
    pub measured_mean_abs_a: f64,
}

/// RMSE = sqrt(mean((s−m)²)), MAE = mean|s−m|, Pearson r, bias = mean(s−m).
pub fn agreement(sim: &[f64], meas: &[f64]) -> Agreement {
    compare(sim, meas).agreement
}

/// [`agreement`], [`mean_abs`] of both sides, in two passes over the data instead of
/// eight. Every sum is accumulated in the same order as the separate formulas do, so the
/// figures are the same to the last bit: the first pass gathers the error sums, the sums
/// and the sums of squares; the second, Pearson's centred products (a second pass
/// because the centred form does not lose the variance of a signal with a large mean to
/// round-off, as Σxy − n·x̄·ȳ would).
pub fn compare(sim: &[f64], meas: &[f64]) -> Comparison {
    let n = sim.len().min(meas.len());
    let (sim, meas) = (&sim[..n], &meas[..n]);
    if n == 0 {
        return Comparison {
            agreement: Agreement {
                rmse_a: f64::NAN,
                mae_a: f64::NAN,
                pearson: None,
                bias_a: f64::NAN,
            },
            simulated_mean_abs_a: 0.0,
            measured_mean_abs_a: 0.0,
        };
    }
    let nf = n as f64;
    let (mut se, mut ae, mut bias) = (0.0, 0.0, 0.0);
    // `Iterator::sum` of f64 starts from −0.0: so do these, for the same signed zeros.
    let mut sums = Sums::default();
    let (mut abs_s, mut abs_m) = (-0.0, -0.0);
    for (&s, &m) in sim.iter().zip(meas) {
        let d = s - m;
        se += d * d;
        ae += d.abs();
        bias += d;
        sums.add(s, m);
        abs_s += s.abs();
        abs_m += m.abs();
    }
    Comparison {
        agreement: Agreement {
            rmse_a: (se / nf).sqrt(),
            mae_a: ae / nf,
            pearson: sums.pearson(sim, meas),
            bias_a: bias / nf,
        },
        simulated_mean_abs_a: abs_s / nf,
        measured_mean_abs_a: abs_m / nf,
    }
}

/// First-pass sums of Pearson's r: Σa, Σb, Σa², Σb².
struct Sums {
    a: f64,
    b: f64,
    aa: f64,
    bb: f64,
}

impl Default for Sums {
    fn default() -> Sums {
        Sums {
            a: -0.0,
            b: -0.0,
            aa: -0.0,
            bb: -0.0,
        }
    }
}

impl Sums {
    #[inline(always)]
    fn add(&mut self, a: f64, b: f64) {
        self.a += a;
        self.b += b;
        self.aa += a * a;
        self.bb += b * b;
    }

    /// The second pass over the same `a`, `b` (n ≥ 2 samples).
    fn pearson(&self, a: &[f64], b: &[f64]) -> Option<f64> {
        let n = a.len().min(b.len());
        if n < 2 {
            return None;
        }
        let nf = n as f64;
        let (ma, mb) = (self.a / nf, self.b / nf);
        let (mut sab, mut saa, mut sbb) = (0.0, 0.0, 0.0);
        for (&x, &y) in a[..n].iter().zip(&b[..n]) {
            let (da, db) = (x - ma, y - mb);
            sab += da * db;
            saa += da * da;
            sbb += db * db;
        }
        self.finish(sab, saa, sbb)
    }

    /// r from the centred sums Σ(a−ā)(b−b̄), Σ(a−ā)², Σ(b−b̄)².
    fn finish(&self, sab: f64, saa: f64, sbb: f64) -> Option<f64> {
        // Relative to the signal's own scale, a variance this small is round-off.
        let scale_a = self.aa.max(f64::MIN_POSITIVE);
        let scale_b = self.bb.max(f64::MIN_POSITIVE);
        if saa <= 1e-24 * scale_a || sbb <= 1e-24 * scale_b {
            return None;
        }
        Some((sab / (saa.sqrt() * sbb.sqrt())).clamp(-1.0, 1.0))
    }
}

/// Pearson's r, or None when either series has no variance. Two passes (see [`compare`]).
pub fn pearson(a: &[f64], b: &[f64]) -> Option<f64> {
    let n = a.len().min(b.len());
    if n < 2 {
        return None;
    }
    let (a, b) = (&a[..n], &b[..n]);
    let mut sums = Sums::default();
    for (&x, &y) in a.iter().zip(b) {
        sums.add(x, y);
    }
    sums.pearson(a, b)
}

/// mean |x|.
pub fn mean_abs(x: &[f64]) -> f64 {
    if x.is_empty() {
        0.0
    } else {
        x.iter().map(|v| v.abs()).sum::<f64>() / x.len() as f64
    }
}

/// (a − b) / a · 100, the papers' error and reduction; None when a = 0.
pub fn percent_drop(a: f64, b: f64) -> Option<f64> {
    (a != 0.0).then(|| (a - b) / a * 100.0)
}

/// Paper C Tables 5-6 for one motor (or the total): mean |I| both ways, the current error
/// `(meas − sim)/meas · 100 %`, the power U·mean|I| both ways and its error.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Balance {
    pub measured_mean_abs_a: f64,
    pub simulated_mean_abs_a: f64,
    pub current_error_pct: Option<f64>,
    pub measured_power_w: f64,
    pub simulated_power_w: f64,
    pub power_error_pct: Option<f64>,
}

pub fn balance(measured_mean_abs_a: f64, simulated_mean_abs_a: f64, supply_v: f64) -> Balance {
    let (pm, ps) = (
        supply_v * measured_mean_abs_a,
        supply_v * simulated_mean_abs_a,
    );
    Balance {
        measured_mean_abs_a,
        simulated_mean_abs_a,
        current_error_pct: percent_drop(measured_mean_abs_a, simulated_mean_abs_a),
        measured_power_w: pm,
        simulated_power_w: ps,
        power_error_pct: percent_drop(pm, ps),
    }
}

/// Finds the lag τ (s) in [−max_lag, +max_lag] that maximises the correlation between
/// `sim(t − τ)` and the measurement, both sampled on the uniform step `dt` (s).
/// Coarse to fine: the whole range is searched on block means (blocks of about
/// √max_shift samples), then the block halves and only ±2 blocks around the best shift
/// are searched again, down to single samples. A 1 M-sample log with ±0.5 s at 1 kHz
/// then costs some 2·10⁷ operations instead of 10⁹.
pub fn find_lag(sim: &[f64], meas: &[f64], dt: f64, max_lag_s: f64) -> (f64, Option<f64>) {
    let n = sim.len().min(meas.len());
    let max_shift = ((max_lag_s / dt).round() as i64).clamp(0, n as i64 / 2);
    if max_shift == 0 || n < 4 {
        return (0.0, pearson(&sim[..n], &meas[..n]));
    }
    let block_means = |x: &[f64], block: usize| -> Vec<f64> {
        x[..n]
            .chunks(block)
            .map(|c| c.iter().sum::<f64>() / c.len() as f64)
            .collect()
    };
    // The best shift in [lo, hi] (in samples of the given block size); ties go to the
    // smaller |shift|.
    let best_in = |a: &[f64], b: &[f64], lo: i64, hi: i64| -> (i64, f64) {
        (lo..=hi)
            .zip(shift_scores(a, b, lo, hi))
            .fold((0i64, f64::NEG_INFINITY), |m, c| {
                if c.1 > m.1 || (c.1 == m.1 && c.0.abs() < m.0.abs()) {
                    c
                } else {
                    m
                }
            })
    };
    let mut block = (max_shift as f64).sqrt().floor().max(1.0) as usize;
    let (a, b) = (block_means(sim, block), block_means(meas, block));
    let coarse_max = max_shift / block as i64;
    let (mut best, mut r) = best_in(&a, &b, -coarse_max, coarse_max);
    let mut best_samples = best * block as i64;
    while block > 1 {
        block = (block / 2).max(1);
        let (a, b);
        let (sa, sb): (&[f64], &[f64]) = if block == 1 {
            (&sim[..n], &meas[..n])
        } else {
            a = block_means(sim, block);
            b = block_means(meas, block);
            (&a, &b)
        };
        let centre = (best_samples as f64 / block as f64).round() as i64;
        let limit = max_shift / block as i64;
        let span = 3;
        (best, r) = best_in(
            sa,
            sb,
            (centre - span).max(-limit),
            (centre + span).min(limit),
        );
        best_samples = best * block as i64;
    }
    (best_samples as f64 * dt, r.is_finite().then_some(r))
}

/// Shifts correlated side by side in one pass over the data.
const LANES: usize = 8;
/// Samples per step of that pass: fixed-size blocks let the lanes' loads go unchecked.
const BLOCK: usize = 64;

/// For every shift s in lo..=hi, the correlation of a[k − s] with b[k] over their overlap
/// (−∞ when undefined): `pearson` of the two overlapping slices, to the last bit. Up to
/// [`LANES`] shifts share each pass over the data, each in its own accumulators, which
/// add the same terms in the same order as `pearson` does; the overlaps differ only in
/// their last |s| samples, which each shift then adds on its own.
fn shift_scores(a: &[f64], b: &[f64], lo: i64, hi: i64) -> Vec<f64> {
    fn block(v: &[f64], k: usize) -> &[f64; BLOCK] {
        v[k * BLOCK..(k + 1) * BLOCK]
            .try_into()
            .expect("a whole block")
    }
    let m = a.len().min(b.len());
    let mut out = Vec::with_capacity((hi - lo + 1).max(0) as usize);
    let mut first = lo;
    while first <= hi {
        let count = ((hi - first + 1) as usize).min(LANES);
        // Spare lanes repeat the group's last shift and are dropped.
        let shift: [i64; LANES] = std::array::from_fn(|l| first + l.min(count - 1) as i64);
        let len: [usize; LANES] =
            std::array::from_fn(|l| m.saturating_sub(shift[l].unsigned_abs() as usize));
        // Lane l pairs xs[l][j] = a[j + max(0, −s)] with ys[l][j] = b[j + max(0, s)].
        let xs: [&[f64]; LANES] = std::array::from_fn(|l| {
            let o = (-shift[l]).max(0) as usize;
            &a[o.min(m)..o.min(m) + len[l]]
        });
        let ys: [&[f64]; LANES] = std::array::from_fn(|l| {
            let o = shift[l].max(0) as usize;
            &b[o.min(m)..o.min(m) + len[l]]
        });
        let common = len.iter().copied().min().unwrap_or(0);
        let blocks = common / BLOCK;
        // Pass 1: Σx, Σy, Σx², Σy² (from −0.0, as `Iterator::sum`).
        let (mut sx, mut sy, mut sxx, mut syy) =
            ([-0.0; LANES], [-0.0; LANES], [-0.0; LANES], [-0.0; LANES]);
        for k in 0..blocks {
            let bx: [&[f64; BLOCK]; LANES] = std::array::from_fn(|l| block(xs[l], k));
            let by: [&[f64; BLOCK]; LANES] = std::array::from_fn(|l| block(ys[l], k));
            for j in 0..BLOCK {
                for l in 0..LANES {
                    let (x, y) = (bx[l][j], by[l][j]);
                    sx[l] += x;
                    sy[l] += y;
                    sxx[l] += x * x;
                    syy[l] += y * y;
                }
            }
        }
        for l in 0..count {
            for (&x, &y) in xs[l][blocks * BLOCK..].iter().zip(&ys[l][blocks * BLOCK..]) {
                sx[l] += x;
                sy[l] += y;
                sxx[l] += x * x;
                syy[l] += y * y;
            }
        }

        // Pass 2: the centred products.
        let nf: [f64; LANES] = std::array::from_fn(|l| len[l] as f64);
        let mx: [f64; LANES] = std::array::from_fn(|l| sx[l] / nf[l]);
        let my: [f64; LANES] = std::array::from_fn(|l| sy[l] / nf[l]);
        let (mut sxy, mut dxx, mut dyy) = ([0.0; LANES], [0.0; LANES], [0.0; LANES]);
        for k in 0..blocks {
            let bx: [&[f64; BLOCK]; LANES] = std::array::from_fn(|l| block(xs[l], k));
            let by: [&[f64; BLOCK]; LANES] = std::array::from_fn(|l| block(ys[l], k));
            for j in 0..BLOCK {
                for l in 0..LANES {
                    let (dx, dy) = (bx[l][j] - mx[l], by[l][j] - my[l]);
                    sxy[l] += dx * dy;
                    dxx[l] += dx * dx;
                    dyy[l] += dy * dy;
                }
            }
        }
        for l in 0..count {
            for (&x, &y) in xs[l][blocks * BLOCK..].iter().zip(&ys[l][blocks * BLOCK..]) {
                let (dx, dy) = (x - mx[l], y - my[l]);
                sxy[l] += dx * dy;
                dxx[l] += dx * dx;
                dyy[l] += dy * dy;
            }
        }
        for l in 0..count {
            let sums = Sums {
                a: sx[l],
                b: sy[l],
                aa: sxx[l],
                bb: syy[l],
            };
            let r = (len[l] >= 2)
                .then(|| sums.finish(sxy[l], dxx[l], dyy[l]))
                .flatten();
            out.push(r.unwrap_or(f64::NEG_INFINITY));
        }
        first += count as i64;
    }
    out
}

/// One row of paper C Table 7.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ArchitectureRow {
    pub validation_id: String,
    pub architecture: String,
    pub measured_w: f64,
    pub simulated_w: f64,
    /// (measured − simulated) / measured · 100.
    pub deviation_pct: Option<f64>,
    /// Against the first row: (P_first − P_this) / P_first · 100, measured and simulated.
    pub reduction_measured_pct: Option<f64>,
    pub reduction_simulated_pct: Option<f64>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Reduction {
    pub measured: Option<f64>,
    pub simulated: Option<f64>,
}

/// Builds Table 7 from (id, architecture, measured W, simulated W) rows; the first row is
/// the baseline and `reduction_pct` is that of the last row against it.
pub fn architecture_table(
    rows: &[(String, String, f64, f64)],
) -> (Vec<ArchitectureRow>, Reduction) {
    let base = rows.first().map(|r| (r.2, r.3));
    let out: Vec<ArchitectureRow> = rows
        .iter()
        .map(|(id, arch, m, s)| ArchitectureRow {
            validation_id: id.clone(),
            architecture: arch.clone(),
            measured_w: *m,
            simulated_w: *s,
            deviation_pct: percent_drop(*m, *s),
            reduction_measured_pct: base.and_then(|b| percent_drop(b.0, *m)),
            reduction_simulated_pct: base.and_then(|b| percent_drop(b.1, *s)),
        })
        .collect();
    let reduction = match out.last() {
        Some(last) if out.len() >= 2 => Reduction {
            measured: last.reduction_measured_pct,
            simulated: last.reduction_simulated_pct,
        },
        _ => Reduction {
            measured: None,
            simulated: None,
        },
    };
    (out, reduction)
}
