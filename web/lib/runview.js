// The run page's pure helpers: a to-scale view box for the path drawn in the browser,
// and windows of an in-memory full-resolution series (the cumulative energy).
// Pure functions (unit-tested in Node).

/**
 * An SVG view box around the points with equal scale on both axes (metres), `pad` of
 * the larger span on every side; y is flipped by the caller (SVG y grows downwards).
 */
export function equalAspectBox(xs, ys, pad = 0.08) {
  let minX = Infinity; let maxX = -Infinity; let minY = Infinity; let maxY = -Infinity;
  for (let k = 0; k < xs.length; k++) {
    const x = xs[k]; const y = ys[k];
    if (!Number.isFinite(x) || !Number.isFinite(y)) continue;
    if (x < minX) minX = x; if (x > maxX) maxX = x;
    if (y < minY) minY = y; if (y > maxY) maxY = y;
  }
  if (!Number.isFinite(minX)) return { minX: -0.5, minY: -0.5, width: 1, height: 1 };
  const span = Math.max(maxX - minX, maxY - minY, 0.1);
  const margin = span * pad;
  return { minX: minX - margin, minY: minY - margin, width: maxX - minX + 2 * margin, height: maxY - minY + 2 * margin };
}

/**
 * The samples of `x`/`ys` (sorted `x`) inside [fromS, toS] (everything when undefined),
 * thinned by a stride to at most `maxPoints`, always keeping the window's last sample.
 * For smooth series (a cumulative integral); peaks of raw series need the server's
 * peak-keeping downsampling instead.
 */
export function windowOf(x, ys, { fromS, toS, maxPoints = 2000 } = {}) {
  let lo = 0;
  let hi = x.length;
  if (Number.isFinite(fromS)) while (lo < x.length && x[lo] < fromS) lo++;
  if (Number.isFinite(toS)) while (hi > lo && x[hi - 1] > toS) hi--;
  const n = hi - lo;
  if (n <= 0) return { x: [], ys: ys.map(() => []) };
  const stride = Math.max(1, Math.ceil(n / Math.max(2, maxPoints)));
  const idx = [];
  for (let k = lo; k < hi; k += stride) idx.push(k);
  if (idx[idx.length - 1] !== hi - 1) idx.push(hi - 1);
  return { x: idx.map((k) => x[k]), ys: ys.map((y) => idx.map((k) => y[k])) };
}

/**
 * A SUMMARY motor's label: its group's name with its position when they differ
 * (`left (M1)`, MODEL.md 1), else the position (`M1`).
 */
export function motorName(m, k) {
  const pos = m?.motor || `M${k + 1}`;
  return m?.name && m.name !== pos ? `${m.name} (${pos})` : pos;
}

/** `[i1, ..., in]`-style column names for `n` motors. */
export function motorColumns(prefix, n) {
  return Array.from({ length: n }, (_, k) => `${prefix}${k + 1}`);
}
