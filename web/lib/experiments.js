// Pure helpers of the experiments page (measured logs): column roles and their units,
// the upload's `meta` from the form, and a client-side window + min/max downsampling for
// servers whose series route has no `max_points` yet. Unit-tested in Node.

/** The roles a log's columns can take (API.md Experiments), for a robot of `motors` motors. */
export function roles(motors = 4) {
  return ['time', ...Array.from({ length: motors }, (_, k) => `M${k + 1}`), 'total', 'voltage'];
}

/** What a role holds, for labels. */
export function roleLabel(role) {
  if (role === 'time') return 'time';
  if (role === 'total') return 'total current';
  if (role === 'voltage') return 'supply voltage';
  return `motor ${role.slice(1)} current`;
}

/** The SI unit a role's values are stored in. */
export function roleUnit(role) {
  if (role === 'time') return 's';
  if (role === 'voltage') return 'V';
  return 'A';
}

/** The unit written in a header: `I1 [mA]` → `mA`, `t (s)` → `s`, `time_ms` → `ms`; '' if none. */
export function headerUnit(header) {
  const h = String(header ?? '').trim();
  const bracket = /[[({]\s*([^\])}]*?)\s*[\])}]\s*$/.exec(h);
  if (bracket) return bracket[1];
  const suffix = /[_ /](s|ms|us|µs|a|ma|v|mv|sec|msec)$/i.exec(h);
  if (suffix && suffix.index > 0) {
    const u = suffix[1].toLowerCase();
    return { a: 'A', ma: 'mA', v: 'V', mv: 'mV', sec: 's', msec: 'ms' }[u] || u;
  }
  return '';
}

/** A mapping without empty choices: `{time: 'Zeit [ms]', M1: '', …}` → `{time: 'Zeit [ms]'}`. */
export function cleanMapping(mapping) {
  const out = {};
  for (const [role, header] of Object.entries(mapping || {})) if (header) out[role] = header;
  return out;
}

/**
 * What is wrong with a mapping before it is sent: no time column, no current column, or
 * one header under two roles. Returns a list of messages (empty when fine).
 */
export function mappingProblems(mapping) {
  const m = cleanMapping(mapping);
  const problems = [];
  if (!m.time) problems.push('Choose the time column.');
  if (!Object.keys(m).some((r) => /^M\d+$/.test(r) || r === 'total')) problems.push('Choose at least one current column (a motor or the total).');
  const seen = new Map();
  for (const [role, header] of Object.entries(m)) {
    if (seen.has(header)) problems.push(`“${header}” is chosen for both ${seen.get(header)} and ${role}.`);
    else seen.set(header, role);
  }
  return problems;
}

/** True when two mappings name the same header for every role. */
export function sameMapping(a, b) {
  const x = cleanMapping(a);
  const y = cleanMapping(b);
  const keys = new Set([...Object.keys(x), ...Object.keys(y)]);
  for (const k of keys) if (x[k] !== y[k]) return false;
  return true;
}

/**
 * The upload's `meta` part from the form's values: only what is set. `supplyV` is a
 * string from an input ('' = not given); units are sent only when chosen.
 */
export function buildMeta({ name, robot, scenario, supplyV, columns, timeUnit, currentUnit } = {}) {
  const meta = {};
  if (name && name.trim()) meta.name = name.trim();
  if (robot && robot.trim()) meta.robot = robot.trim();
  if (scenario && scenario.trim()) meta.scenario = scenario.trim();
  const v = typeof supplyV === 'number' ? supplyV : String(supplyV ?? '').trim() === '' ? NaN : Number(String(supplyV).replace(',', '.'));
  if (Number.isFinite(v)) meta.supply_v = v;
  const mapping = cleanMapping(columns);
  if (Object.keys(mapping).length) meta.columns = mapping;
  if (timeUnit) meta.time_unit = timeUnit;
  if (currentUnit) meta.current_unit = currentUnit;
  return meta;
}

/** The current channels of a stored experiment to plot (`M1_a`…, `total_a`). */
export function currentChannels(channels) {
  return (channels || []).filter((c) => /^M\d+_a$/.test(c) || c === 'total_a');
}

/** A channel's legend label: `M1_a` → `M1`, `total_a` → `total`. */
export function channelLabel(channel) {
  return channel.replace(/_a$/, '').replace(/_v$/, '');
}

/** How an `invalid_csv` error reads: `line 6, column 3 (“M2 [mA]”): … Expected …`. */
export function describeCsvError(error) {
  const d = (error && error.details) || {};
  const where = [];
  if (Number.isFinite(d.line)) where.push(`line ${d.line}`);
  if (Number.isFinite(d.column)) where.push(`column ${d.column}${d.column_name ? ` (“${d.column_name}”)` : ''}`);
  const head = where.length ? `${where.join(', ')}: ` : '';
  const expected = d.expected ? ` Expected: ${d.expected}.` : '';
  return `${head}${error?.message || 'the file could not be read'}${expected}`;
}

/** Index of the first sample ≥ `t` in sorted `xs` (binary search). */
export function lowerBound(xs, t) {
  let lo = 0;
  let hi = xs.length;
  while (lo < hi) {
    const mid = (lo + hi) >>> 1;
    if (xs[mid] < t) lo = mid + 1; else hi = mid;
  }
  return lo;
}

/**
 * The samples of `[fromS, toS]` (all when undefined) cut to about `maxPoints`: in
 * `maxPoints / 2` equal buckets, each column's minimum and maximum are kept (in time
 * order), plus the first and last samples, so peaks survive. Returns `{x, ys}`.
 */
export function windowDownsample(x, ys, { fromS, toS, maxPoints = 2000 } = {}) {
  const start = Number.isFinite(fromS) ? lowerBound(x, fromS) : 0;
  const end = Number.isFinite(toS) ? Math.min(x.length, lowerBound(x, toS) + 1) : x.length;
  const n = end - start;
  if (n <= maxPoints) {
    return { x: Array.prototype.slice.call(x, start, end), ys: ys.map((y) => Array.prototype.slice.call(y, start, end)) };
  }
  const buckets = Math.max(1, Math.floor(maxPoints / 2));
  const keep = new Uint8Array(n);
  keep[0] = 1;
  keep[n - 1] = 1;
  for (let b = 0; b < buckets; b++) {
    const lo = start + Math.floor((b * n) / buckets);
    const hi = start + Math.floor(((b + 1) * n) / buckets);
    if (hi <= lo) continue;
    for (const y of ys) {
      let iMin = lo;
      let iMax = lo;
      for (let i = lo + 1; i < hi; i++) {
        if (y[i] < y[iMin]) iMin = i;
        if (y[i] > y[iMax]) iMax = i;
      }
      keep[iMin - start] = 1;
      keep[iMax - start] = 1;
    }
  }
  const outX = [];
  const outYs = ys.map(() => []);
  for (let i = 0; i < n; i++) {
    if (!keep[i]) continue;
    outX.push(x[start + i]);
    for (let c = 0; c < ys.length; c++) outYs[c].push(ys[c][start + i]);
  }
  return { x: outX, ys: outYs };
}
