// The comparison page's pure helpers: several runs' downsampled series (each with its
// own time stamps, because the server keeps each run's own peaks) put on one time axis
// for one uPlot chart. Pure functions (unit-tested in Node).

/**
 * Merges `[{x, y}, ...]` onto the sorted union of their time stamps. Each series keeps
 * its own points and is linearly interpolated at the others' (so its line looks the
 * same), and is `null` outside its own time range (a shorter run stops, not flat-lines).
 * Returns `{x, ys}`.
 */
export function mergeSeries(list) {
  const all = [];
  for (const s of list) for (const t of s.x) all.push(t);
  all.sort((a, b) => a - b);
  const x = [];
  for (const t of all) if (!x.length || t !== x[x.length - 1]) x.push(t);
  const ys = list.map((s) => interpolateAt(s.x, s.y, x));
  return { x, ys };
}

/** `ys` over sorted `xs`, read at the sorted times `at` (linear; null outside, or where y is null). */
export function interpolateAt(xs, ys, at) {
  const out = new Array(at.length).fill(null);
  if (!xs.length) return out;
  let k = 0;
  for (let j = 0; j < at.length; j++) {
    const t = at[j];
    if (t < xs[0] || t > xs[xs.length - 1]) continue;
    while (k < xs.length - 2 && xs[k + 1] < t) k++;
    if (xs[k] === t) { out[j] = ys[k]; continue; }
    if (xs[k + 1] === t) { out[j] = ys[k + 1]; continue; }
    const a = ys[k];
    const b = ys[k + 1];
    if (a === null || b === null || a === undefined || b === undefined) continue;
    const span = xs[k + 1] - xs[k];
    out[j] = span > 0 ? a + ((b - a) * (t - xs[k])) / span : a;
  }
  return out;
}

/**
 * The displayed row of a comparison: what the page shows for each metric, so the test
 * and the page agree on the precision. `digits` significant digits.
 */
export const COMPARISON_METRICS = [
  { key: 'total_mean_power_w', label: 'Mean power [W]' },
  { key: 'energy_j', label: 'Energy [J]' },
  { key: 'total_mean_abs_current_a', label: 'Mean |I| [A]' },
  { key: 'cost', label: 'Cost' },
];
