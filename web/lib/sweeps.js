// The sweep pages' pure helpers (issue 18 item 3): the grid editor's values and planned
// run count, the request body, the paths worth offering, and the plot of a results table
// (any summary column against any varied parameter, one series per value of another).
// Pure functions, unit-tested in Node (tests/browser/unit/sweeps.test.mjs).
import { unitOfField } from './format.js';
import { parseNumberText } from './robotform.js';

/** Most series the plot splits into: a parameter with more values is not offered as "series by". */
export const MAX_SERIES = 12;
/** The API's bounds (server/routes/param_sweeps.rs), checked before sending. */
export const MAX_SWEEP_RUNS = 100_000;
export const MAX_SWEEP_PATHS = 16;

/**
 * A grid row's values as typed: `20, 25, 30` → [20, 25, 30]; `quasi_static, dynamic` →
 * strings; `true`/`false` → booleans. Blank items (a trailing comma) are dropped; anything
 * that is not a number stays text, so the API names the bad value (`grid.PATH[k]`).
 */
export function parseValues(text) {
  return String(text ?? '')
    .split(',')
    .map((s) => s.trim())
    .filter((s) => s !== '')
    .map((s) => {
      if (s === 'true') return true;
      if (s === 'false') return false;
      const n = Number(s);
      return /^[+-]?(\d+\.?\d*|\.\d+)(e[+-]?\d+)?$/i.test(s) && Number.isFinite(n) ? n : s;
    });
}

/** Whether a document path holds a number: its unit in the name, or a coefficient. */
export function isNumericPath(path) {
  const last = String(path ?? '').split('.').pop();
  return /^mu_/.test(last) || /(_kg|_m|_m_s|_m_s2|_v|_a|_hz|_s|_ohm|_h|_deg|_rad_s|_rad_s2|_kgm2|_nm_per_a|_v_s_per_rad|_nm_s_per_rad|ratio|efficiency|count)$/.test(last);
}

/**
 * The run count a grid plans (the product of its value counts), and its factors. A
 * number's path counts its numbers only: `a, b` for robot.mass_kg plans no run (issue 29
 * item 10: it counted as 2), and `notNumbers` names the first such value.
 */
export function plannedRuns(rows) {
  const notNumbers = [];
  const sizes = rows.filter((r) => r.path.trim() !== '').map((r) => {
    const values = parseValues(r.values);
    if (!isNumericPath(r.path.trim())) return values.length;
    const bad = values.filter((v) => typeof v !== 'number');
    if (bad.length) notNumbers.push({ path: r.path.trim(), value: bad[0] });
    return values.length - bad.length;
  });
  const runs = sizes.length ? sizes.reduce((a, b) => a * b, 1) : 0;
  return notNumbers.length ? { sizes, runs, notNumbers } : { sizes, runs };
}

/** `3 × 2 = 6 runs` (or `6 runs` for one parameter). */
export function plannedText({ sizes, runs, notNumbers }) {
  if (!sizes.length) return 'No parameter yet: add a path and its values.';
  if (notNumbers?.length) {
    const { path, value } = notNumbers[0];
    return `${path.split('.').pop()} must be a number (not “${value}”): no runs planned until it is.`;
  }
  const count = `${runs.toLocaleString('en')} run${runs === 1 ? '' : 's'}`;
  const text = sizes.length > 1 ? `${sizes.join(' × ')} = ${count}` : count;
  return runs > MAX_SWEEP_RUNS ? `${text}: more than the ${MAX_SWEEP_RUNS.toLocaleString('en')} one sweep may hold` : text;
}

/**
 * Problems the form can see before sending, as `{path, message}` at the path the form
 * marks: `PREFIX.#KEY` (the path input of the row with that key) for a row with values but
 * no path and for the second row of a path given twice; `PREFIX.PATH` (the row's values)
 * for a number's path with a value that is not a number; `PREFIX` for no path or too many.
 */
export function gridProblems(rows, prefix = 'grid') {
  const problems = [];
  const seen = new Set();
  const used = rows.filter((r) => r.path.trim() !== '' || String(r.values ?? r.lo ?? '').trim() !== '');
  used.forEach((r) => {
    const path = r.path.trim();
    if (!path) {
      problems.push({ path: `${prefix}.#${r.key}`, message: 'Give the path of the parameter (e.g. robot.mass_kg).' });
    } else if (seen.has(path)) {
      problems.push({ path: `${prefix}.#${r.key}`, message: `The path ${path} is given twice: put all its values in one row.` });
    }
    seen.add(path);
  });
  // A number's path (its unit says so) with a value that is not a number: said here, in
  // words, not as the server's type error (issue 29: "invalid type: string "a"").
  used.forEach((r) => {
    const path = r.path.trim();
    if (!path || !isNumericPath(path) || r.values === undefined) return;
    const bad = parseValues(r.values).filter((v) => typeof v !== 'number');
    if (bad.length) {
      const name = path.split('.').pop();
      // At the row's values (their field's path is PREFIX.PATH), not at its path.
      problems.push({ path: `${prefix}.${path}`, message: `${name} must be a number (not “${bad[0]}”): give numbers separated by commas, e.g. 20, 25, 30.` });
    }
  });
  if (seen.size > MAX_SWEEP_PATHS) problems.push({ path: prefix, message: `At most ${MAX_SWEEP_PATHS} parameters, got ${seen.size}.` });
  if (!seen.size) problems.push({ path: prefix, message: 'Give at least one parameter to vary.' });
  return problems;
}

/**
 * The body of `POST /api/sweeps`: `base` (the scenario and the overrides given), then the
 * grid (path → values, in the rows' order: the first varies slowest) or the random sample.
 */
export function sweepBody({ scenario, overrides = {}, extraBase = {}, mode = 'grid', rows = [], random = {}, label, storeSeries }) {
  const base = { ...extraBase, scenario };
  for (const [k, v] of Object.entries(overrides)) if (v !== undefined && v !== '') base[k] = v;
  const body = { base };
  if (mode === 'grid') {
    body.grid = {};
    for (const r of rows) if (r.path.trim()) body.grid[r.path.trim()] = parseValues(r.values);
  } else {
    body.random = { n: random.n, ranges: {} };
    if (random.seed !== undefined && random.seed !== '') body.random.seed = random.seed;
    for (const r of random.ranges || []) if (r.path.trim()) body.random.ranges[r.path.trim()] = [r.lo, r.hi];
  }
  if (label) body.label = label;
  if (storeSeries) body.store_series = true;
  return body;
}

/**
 * The base run's typed numbers (`supply_v`, `sample_hz`: `{name: text}`) that are not
 * numbers, as problems at `base.NAME` in words (not the server's "invalid type: string").
 */
export function baseNumberProblems(texts, labels = {}) {
  const problems = [];
  for (const [name, text] of Object.entries(texts)) {
    const s = String(text ?? '').trim();
    if (s === '' || Number.isFinite(parseNumberText(s))) continue;
    problems.push({ path: `base.${name}`, message: `${labels[name] || name} must be a number (not “${s}”)` });
  }
  return problems;
}

/** The base fields the form edits; any other (`robot`, `trajectory`, …) is sent along as it was. */
export const FORM_BASE_FIELDS = ['scenario', 'model', 'friction', 'supply_v', 'sample_hz'];

/**
 * The form's contents for an earlier sweep's request (`GET /api/sweeps/ID` `request`), to
 * start a new sweep from it: `{ scenario, overrides, extraBase, mode, rows, random, label,
 * storeSeries, dropped }`. A grid value the text cannot hold (a document, a list) drops its
 * row, named in `dropped`.
 */
export function formFromRequest(request) {
  const base = request?.base || {};
  const overrides = {};
  const extraBase = {};
  for (const [k, v] of Object.entries(base)) {
    if (k === 'scenario') continue;
    if (FORM_BASE_FIELDS.includes(k)) overrides[k] = v;
    else extraBase[k] = v;
  }
  const dropped = [];
  const rows = [];
  for (const [path, values] of Object.entries(request?.grid || {})) {
    if (values.some((v) => v === null || typeof v === 'object')) dropped.push(path);
    else rows.push({ path, values: values.map(String).join(', ') });
  }
  const random = request?.random
    ? { n: request.random.n, seed: request.random.seed, ranges: Object.entries(request.random.ranges || {}).map(([path, [lo, hi]]) => ({ path, lo, hi })) }
    : null;
  return {
    scenario: base.scenario, overrides, extraBase, mode: random ? 'random' : 'grid', rows, random,
    label: request?.label || '', storeSeries: Boolean(request?.store_series), dropped,
  };
}

/** The paths most sweeps vary, offered first in the editor's suggestions. */
export const COMMON_PATHS = ['robot.mass_kg', 'supply_v', 'robot.layout.wheel_radius_m', 'robot.motor.resistance_ohm', 'robot.friction.mu_roller',
  'trajectory.limits.v_max_m_s', 'sample_hz', 'model', 'friction'];

/**
 * Every path a sweep may vary in a scenario: its robot's and trajectory's numeric and
 * text fields (`robot.layout.wheel_radius_m`, `robot.wheels[0].radius_m`,
 * `trajectory.limits.v_max_m_s`) and the run options, the common ones first; a common
 * path the scenario's documents do not have (a robot given wheel by wheel has no
 * `robot.layout`) is left out.
 */
export function suggestedPaths(robot, trajectory) {
  const found = [];
  const walk = (value, path) => {
    if (Array.isArray(value)) value.forEach((v, k) => walk(v, `${path}[${k}]`));
    else if (value && typeof value === 'object') for (const [k, v] of Object.entries(value)) walk(v, `${path}.${k}`);
    else if (typeof value === 'number' || typeof value === 'string') found.push(path);
  };
  walk(robot, 'robot');
  walk(trajectory, 'trajectory');
  const options = ['supply_v', 'sample_hz', 'model', 'friction', 'mode'];
  const all = new Set([...found, ...options]);
  all.delete('robot.name');
  const common = COMMON_PATHS.filter((p) => all.has(p));
  return [...common, ...[...all].filter((p) => !common.includes(p))];
}

/**
 * The unit a path's or column's last name carries (`robot.mass_kg` → kg,
 * `total.energy_j` → J, `robot.motor.resistance_ohm` → Ω); none for a compound unit
 * (`kt_nm_per_a`) or a name without one.
 */
export function unitOfPath(path) {
  const last = String(path ?? '').split('.').pop();
  if (last.includes('_per_')) return '';
  if (last.endsWith('_ohm')) return 'Ω';
  return unitOfField(last);
}

/** An axis label with the unit its name carries: `total.energy_j` → `total.energy_j [J]`. */
export function axisLabel(name) {
  return `${name} [${unitOfPath(name) || '–'}]`;
}

/** A value as a legend names it: `supply_v = 12 V`. */
export function seriesLabel(path, value) {
  const unit = unitOfPath(path);
  return `${path} = ${typeof value === 'number' ? value : String(value)}${unit && typeof value === 'number' ? ` ${unit}` : ''}`;
}

/** The table's columns split: the varied paths and the summary columns after them. */
export function tableParts(table, paths) {
  const index = Object.fromEntries(table.columns.map((c, k) => [c, k]));
  const summary = table.columns.slice(2 + paths.length);
  return { index, summary };
}

/** The varied paths that can be an x axis: numbers in every done row. */
export function numericPaths(table, paths) {
  const { index } = tableParts(table, paths);
  const done = table.rows.filter((r) => r[index.status] === 'done');
  return paths.filter((p) => done.length > 0 && done.every((r) => typeof r[index[p]] === 'number'));
}

/** The distinct values of a column among the done rows, in first-seen order. */
export function distinctValues(table, column) {
  const k = table.columns.indexOf(column);
  const s = table.columns.indexOf('status');
  const out = [];
  const seen = new Set();
  for (const r of table.rows) {
    if (r[s] !== 'done') continue;
    const key = JSON.stringify(r[k]);
    if (!seen.has(key)) { seen.add(key); out.push(r[k]); }
  }
  return out;
}

/** The paths that can split the plot into series: other than x, at most MAX_SERIES values. */
export function groupablePaths(table, paths, x) {
  return paths.filter((p) => p !== x && distinctValues(table, p).length <= MAX_SERIES);
}

/** The summary column shown first: the energy when there is one. */
export function defaultY(summary) {
  return ['total.energy_j', 'total.mean_power_w'].find((c) => summary.includes(c)) || summary[0];
}

/**
 * The points of `y` against `x` as uPlot's aligned data, one series per value of `by`
 * (or one series): only done rows with numbers at x and y. Every point keeps its own x
 * entry (sorted; equal x kept), and each series has its y there and null elsewhere, so no
 * point is merged with another or interpolated.
 * Returns `{ x, ys, labels, values, plotted, left }` (`values`: the `by` value of each
 * series; `left`: rows not plotted, by status).
 */
export function scatterData(table, { x, y, by }) {
  const col = Object.fromEntries(table.columns.map((c, k) => [c, k]));
  const left = {};
  const points = [];
  for (const r of table.rows) {
    const status = r[col.status];
    const px = r[col[x]];
    const py = r[col[y]];
    if (status !== 'done' || typeof px !== 'number' || typeof py !== 'number' || !Number.isFinite(px) || !Number.isFinite(py)) {
      left[status] = (left[status] || 0) + 1;
      continue;
    }
    points.push({ x: px, y: py, g: by ? JSON.stringify(r[col[by]]) : '' });
  }
  const groups = by ? distinctValues(table, by) : [null];
  const keys = groups.map((g) => (by ? JSON.stringify(g) : ''));
  points.sort((a, b) => a.x - b.x);
  const xs = points.map((p) => p.x);
  const ys = keys.map((key) => points.map((p) => (p.g === key ? p.y : null)));
  const labels = by ? groups.map((g) => seriesLabel(by, g)) : [y];
  return { x: xs, ys, labels, values: groups, plotted: points.length, left };
}

/** Whether a sweep's status is final (nothing of it will run any more). */
export function isFinal(status) {
  return ['done', 'failed', 'cancelled'].includes(status);
}
