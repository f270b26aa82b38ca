// Pure helpers of the experiments page (measured logs): column roles and their units,
// the upload's `meta` from the form, and the text of a CSV error. Unit-tested in Node.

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
export function mappingProblems(mapping, { sampleHz } = {}) {
  const m = cleanMapping(mapping);
  const problems = [];
  // A file without a time column is read at the sample rate given (row k at k / rate).
  if (!m.time && !(Number(sampleHz) > 0)) problems.push('Choose the time column, or give the sample rate above (a file without one).');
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
  // The server's message may begin with the same location: say it once.
  const message = String(error?.message || 'the file could not be read').replace(/^line \d+(, column \d+)?: /, '');
  return `${head}${message}${expected}`;
}


/**
 * The reading options of an upload from the form's texts (API.md Experiments): `skip_rows`
 * (lines before the header) and `header_rows` (names, units, short names; 0 = none), both
 * whole numbers ≥ 0, and `sample_hz` (Hz, > 0) for a file without a time column; blank
 * leaves them to detection. Returns `{options, errors: [{path, message}]}`.
 */
export function readingOptions({ skipRows, headerRows, sampleHz } = {}) {
  const options = {};
  const errors = [];
  for (const [text, key, what] of [[skipRows, 'skip_rows', 'lines to skip'], [headerRows, 'header_rows', 'header rows']]) {
    const s = String(text ?? '').trim();
    if (s === '') continue;
    const v = Number(s);
    if (!Number.isInteger(v) || v < 0) errors.push({ path: `meta.${key}`, message: `${what} must be a whole number ≥ 0` });
    else options[key] = v;
  }
  // The rate of a file without a time column (row k at k / sample_hz).
  const hz = String(sampleHz ?? '').trim();
  if (hz !== '') {
    const v = Number(hz);
    if (!Number.isFinite(v) || v <= 0) errors.push({ path: 'meta.sample_hz', message: 'the sample rate must be a number > 0 (Hz)' });
    else options.sample_hz = v;
  }
  return { options, errors };
}
