// Pure helpers of the Decision page: membership functions of the fuzzy system of
// `GET /api/decisions/system` as polylines and SVG paths, rules in words, firings sorted
// by strength, and the percentage difference of the cost table. Unit-tested in Node.

/** μ(x) of a `triangle` / `trapezoid` membership function (`{type, points}`). */
export function grade(mf, x) {
  const p = mf.points;
  let [a, b, c, d] = [0, 0, 0, 0];
  if (mf.type === 'triangle') [a, b, c, d] = [p[0], p[1], p[1], p[2]];
  else if (mf.type === 'trapezoid') [a, b, c, d] = p;
  else return NaN;
  // Rising edge: 0 below a, 1 from b on (a = b is a step, 1 at a).
  const up = x >= b ? 1 : x < a ? 0 : (x - a) / (b - a);
  // Falling edge: 1 up to c, 0 from d on (c = d is a step, 1 at d).
  const down = x <= c ? 1 : x >= d ? 0 : (d - x) / (d - c);
  return Math.min(up, down);
}

/**
 * The corner points `[x, μ]` of a membership function over `universe` [lo, hi], left to
 * right, clipped to the universe: enough to draw it exactly (it is piecewise linear).
 */
export function membershipPolyline(mf, universe) {
  const [lo, hi] = universe;
  const p = mf.type === 'triangle' ? [mf.points[0], mf.points[1], mf.points[1], mf.points[2]] : mf.points.slice();
  const corners = [[p[0], 0], [p[1], 1], [p[2], 1], [p[3], 0]];
  const out = [[lo, grade(mf, lo)]];
  for (const [x, y] of corners) {
    if (x > lo && x < hi) out.push([x, y]);
  }
  out.push([hi, grade(mf, hi)]);
  // Drop repeated points (a triangle's peak appears twice).
  return out.filter((pt, i) => i === 0 || pt[0] !== out[i - 1][0] || pt[1] !== out[i - 1][1]);
}

/**
 * An SVG path `d` of a polyline of `[x, μ]` in a `width` × `height` box: x over `universe`
 * left to right, μ = 1 at the top (`pad` pixels inside every edge).
 */
export function polylinePath(points, universe, width, height, pad = 4) {
  const [sx, sy] = scales(universe, width, height, pad);
  return points.map(([x, y], i) => `${i ? 'L' : 'M'}${round(sx(x))} ${round(sy(y))}`).join(' ');
}

/** The pixel x of a value over `universe` in a box of `width` (same mapping as the paths). */
export function valueToPx(value, universe, width, pad = 4) {
  return round(scales(universe, width, 1, pad)[0](value));
}

function scales([lo, hi], width, height, pad) {
  const span = hi - lo || 1;
  return [
    (x) => pad + ((x - lo) / span) * (width - 2 * pad),
    (y) => pad + (1 - y) * (height - 2 * pad),
  ];
}

function round(v) {
  return Math.round(v * 100) / 100;
}

/** `differential_drive` → `differential drive`; terms in lower case (`HIGH` → `high`). */
export function words(name) {
  return String(name).replace(/_/g, ' ');
}

function clauseText(clause) {
  return `${words(clause.variable)} is ${clause.not ? 'not ' : ''}${String(clause.term).toLowerCase()}`;
}

/**
 * A rule of the system in words: `IF precision is high AND maneuverability is low THEN
 * differential drive is high, omni drive is low` (with `OR`, `is not`, and the weight
 * when it is not 1).
 */
export function ruleText(rule) {
  const connective = (rule.connective || 'and').toUpperCase();
  const ifPart = (rule.if || []).map(clauseText).join(` ${connective} `);
  const thenPart = (rule.then || []).map(clauseText).join(', ');
  const weight = rule.weight !== undefined && rule.weight !== 1 ? ` (weight ${rule.weight})` : '';
  return `IF ${ifPart} THEN ${thenPart}${weight}`;
}

/**
 * The firings `[{id, strength}]` joined with the system's rules (text), strongest first,
 * ties in rule order; `fired` says whether the strength is above 0.
 */
export function rankFirings(firings, rules = []) {
  const byId = new Map(rules.map((r) => [r.id, r]));
  return firings
    .map((f, order) => ({
      id: f.id,
      strength: f.strength,
      fired: f.strength > 0,
      text: byId.has(f.id) ? ruleText(byId.get(f.id)) : `rule ${f.id}`,
      order,
    }))
    .sort((a, b) => b.strength - a.strength || a.order - b.order);
}

/** `(value − base) / base · 100`, or null when there is no base to compare with. */
export function percentDifference(value, base) {
  if (typeof value !== 'number' || typeof base !== 'number' || !Number.isFinite(value) || !Number.isFinite(base) || base === 0) return null;
  return ((value - base) / base) * 100;
}

/** A decision input value from text: a number in [lo, hi], or null. */
export function parseInput(text, [lo, hi] = [0, 1]) {
  if (typeof text !== 'string' || text.trim() === '') return null;
  const v = Number(text);
  if (!Number.isFinite(v) || v < lo || v > hi) return null;
  return v;
}
