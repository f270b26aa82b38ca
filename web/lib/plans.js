// Helpers of the energy-plan pages (issue 27 item 5, MODEL.md 11): pure functions the
// browser tests also run in node (common time grids, the fronts with each robot's T*
// marked, the profile as CSV), and the path drawn from above with the heading along it.
import { h } from './dom.js';
import { formatNumber } from './format.js';

const SVG = 'http://www.w3.org/2000/svg';

/** The value of the piecewise-linear (t, y) at `x` (clamped at the ends). */
export function interpolate(t, y, x) {
  if (!t.length) return null;
  if (x <= t[0]) return y[0];
  if (x >= t[t.length - 1]) return y[y.length - 1];
  let lo = 0;
  let hi = t.length - 1;
  while (hi - lo > 1) {
    const mid = (lo + hi) >> 1;
    if (t[mid] <= x) lo = mid; else hi = mid;
  }
  const span = t[hi] - t[lo];
  return span > 0 ? y[lo] + ((y[hi] - y[lo]) * (x - t[lo])) / span : y[lo];
}

/** Sorted union of several time grids (stamps within 1e-9 s merged). */
export function unionGrid(...grids) {
  const all = grids.flat().sort((a, b) => a - b);
  const out = [];
  for (const t of all) if (!out.length || t - out[out.length - 1] > 1e-9) out.push(t);
  return out;
}

/**
 * Series of two profiles (`plan`, `baseline` of `profiles`) on one time axis for timePlot:
 * `pick(profile)` gives the list of columns to draw of each (e.g. every motor's current),
 * the plan's first. Each column is interpolated onto the union of both grids.
 */
export function pairData(profiles, pick) {
  const { plan, baseline } = profiles;
  const x = unionGrid(plan.t_s, baseline.t_s);
  const ys = [];
  for (const p of [plan, baseline]) for (const col of pick(p)) ys.push(x.map((t) => interpolate(p.t_s, col, t)));
  return { x, ys };
}

/**
 * The energy-time fronts of several plans on one x for a scatter plot, each with its T*
 * marked: series k is plan k's front, series n + k one point at (T*, E(T*)), E from the
 * front's point nearest T* (the front ends there).
 */
export function frontsWithTStar(plans) {
  const points = [];
  const n = plans.length;
  plans.forEach((p, k) => {
    const front = p.front || [];
    for (const f of front) points.push({ x: f.time_s, y: f.energy_j, k });
    if (front.length && Number.isFinite(p.t_star_s)) {
      const near = front.reduce((a, b) => (Math.abs(b.time_s - p.t_star_s) < Math.abs(a.time_s - p.t_star_s) ? b : a));
      points.push({ x: p.t_star_s, y: near.energy_j, k: n + k });
    }
  });
  points.sort((a, b) => a.x - b.x);
  return { x: points.map((p) => p.x), ys: Array.from({ length: 2 * n }, (_, k) => points.map((p) => (p.k === k ? p.y : null))) };
}

/** The commanded profile as CSV, the columns `POST /api/runs` reads (`omnisim optimize --csv`'s). */
export function profileCsv(trajectory) {
  const rows = trajectory?.commanded || [];
  return ['t_s,vx_m_s,vy_m_s,omega_rad_s', ...rows.map((r) => [r.t_s, r.vx_m_s ?? 0, r.vy_m_s ?? 0, r.omega_rad_s ?? 0].join(','))].join('\n') + '\n';
}

/** Indices of `count` samples spread evenly in time over a profile (first and last included). */
export function markIndices(t, count) {
  if (!t.length) return [];
  const out = [];
  const t0 = t[0];
  const t1 = t[t.length - 1];
  let j = 0;
  for (let i = 0; i < count; i++) {
    const at = count === 1 ? t0 : t0 + ((t1 - t0) * i) / (count - 1);
    while (j < t.length - 1 && t[j] < at) j++;
    if (!out.includes(j)) out.push(j);
  }
  return out;
}

function svg(tag, attrs = {}) {
  const el = document.createElementNS(SVG, tag);
  for (const [k, v] of Object.entries(attrs)) if (v != null) el.setAttribute(k, String(v));
  return el;
}

/**
 * The path seen from above (x right, y up, metres): the plan's track, the trapezoid's
 * dashed beneath it, and arrows of the plan's heading θ at `marks` instants spread in time
 * (each arrow `data-t`, `data-theta`). Scales to its box's width.
 */
export function pathFigure(profiles, { marks = 16, id = 'plan-path-figure' } = {}) {
  const { plan, baseline } = profiles;
  const xs = [...plan.x_m, ...baseline.x_m];
  const ys = [...plan.y_m, ...baseline.y_m];
  const [x0, x1] = [Math.min(...xs), Math.max(...xs)];
  const [y0, y1] = [Math.min(...ys), Math.max(...ys)];
  const size = Math.max(x1 - x0, y1 - y0, 0.1);
  const pad = 0.12 * size;
  const arrow = 0.08 * size;
  const root = svg('svg', {
    id, role: 'img', class: 'plan-path',
    viewBox: `${x0 - pad} ${-(y1 + pad)} ${x1 - x0 + 2 * pad} ${y1 - y0 + 2 * pad}`,
    'aria-label': `The path from above: ${formatNumber(x1 - x0, 3)} m by ${formatNumber(y1 - y0, 3)} m, with the heading along it`,
  });
  const stroke = size / 150;
  const defs = svg('defs');
  const head = svg('marker', { id: `${id}-arrow`, viewBox: '0 0 10 10', refX: 8, refY: 5, markerWidth: 5, markerHeight: 5, orient: 'auto-start-reverse' });
  head.append(svg('path', { d: 'M 0 0 L 10 5 L 0 10 z', fill: '#D55E00' }));
  defs.append(head);
  root.append(defs);
  const line = (p, attrs) => svg('polyline', { points: p.x_m.map((x, i) => `${x},${-p.y_m[i]}`).join(' '), fill: 'none', 'stroke-width': stroke, ...attrs });
  root.append(line(baseline, { class: 'baseline-track', stroke: '#999', 'stroke-dasharray': `${4 * stroke} ${3 * stroke}` }));
  root.append(line(plan, { class: 'plan-track', stroke: '#0072B2', 'stroke-width': 1.5 * stroke }));
  for (const i of markIndices(plan.t_s, marks)) {
    const [x, y, th] = [plan.x_m[i], plan.y_m[i], plan.theta_rad[i]];
    root.append(svg('line', {
      class: 'heading', 'data-t': plan.t_s[i], 'data-theta': th,
      x1: x, y1: -y, x2: x + arrow * Math.cos(th), y2: -(y + arrow * Math.sin(th)),
      stroke: '#D55E00', 'stroke-width': stroke, 'marker-end': `url(#${id}-arrow)`,
    }));
  }
  const title = svg('title');
  title.textContent = 'Blue: the optimal plan\'s track; dashed grey: the trapezoid\'s; orange arrows: the heading θ along the plan.';
  root.append(title);
  return h('figure', { class: 'plan-path-box' }, root,
    h('figcaption', { class: 'hint', text: 'Seen from above (x to the right, y up). Blue: the plan\'s track, dashed grey: the trapezoid\'s; the orange arrows are the robot\'s heading θ at evenly spaced times.' }));
}
