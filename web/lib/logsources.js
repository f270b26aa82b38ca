// "Simulate this log" (issues 26 item 4, 29 item 3): which of a stored log's kept columns
// can drive a run, as each trajectory source of `trajectory.from_experiment` takes them
// (README "Validations", API.md Runs): the commanded twist (vx, vy, ω), the odometry's
// body velocity (the same twist source, measured), per-motor set-points and per-motor or
// wheel speeds (one column per motor group, MODEL.md 1, with their unit: m/s over the
// wheel radius, or rad/s · rpm · deg/s at the wheel or at the motor through the gear);
// the request a choice makes; and how much of a log a validation covered. Pure functions
// (unit-tested in Node).

/** The sources the form offers, in the API's names (`odometry` posts as a twist). */
export const SOURCES = {
  commanded_twist: 'Commanded twist (vx, vy, ω)',
  odometry: 'Odometry (measured vx, vy, ω)',
  motor_setpoints: 'Motor set-points',
  motor_speeds: 'Motor or wheel speeds',
};

/** Units a per-motor speed column may be in (the server's `linear_scale`/`angular_scale`). */
export const SPEED_UNITS = ['m/s', 'mm/s', 'rpm', 'rad/s', 'deg/s'];

/** `linear` (m/s, converted with the wheel radius), `angular` (rad/s, rpm, …) or null. */
export function speedUnitKind(unit) {
  const u = String(unit ?? '').trim().replace(/^[[({]|[\])}]$/g, '').toLowerCase().replace(/\s+/g, '');
  if (!u) return null;
  if (['m/s', 'mps', 'mm/s', 'cm/s', 'km/h', 'kph'].includes(u)) return 'linear';
  if (['rad/s', 'deg/s', '°/s', 'rpm', '1/min', 'rps', 'hz'].includes(u)) return 'angular';
  return null;
}

/** A header without a unit written after it: `n1 [rpm]` → `n1`, `vx (m/s)` → `vx`. */
export function bareName(header) {
  return String(header).replace(/\s*[[({][^\])}]*[\])}]\s*$/, '').trim();
}

/** The names a kept column goes by (its header and short names), unit-free, lower-case. */
function namesOf(c) {
  return [c.header, ...(c.aliases || [])].map((n) => bareName(n).toLowerCase());
}

const ODOMETRY = /odom/;
/** A body-twist component from a column name: `vx`, `vy`, `omega`, or null. */
function twistPart(name) {
  if (/linear[/._]?x$|(^|[/_.\s])v_?x$|x.?set.?speed|cmd.?vx|^vx/.test(name)) return 'vx';
  if (/linear[/._]?y$|(^|[/_.\s])v_?y$|y.?set.?speed|cmd.?vy|^vy/.test(name)) return 'vy';
  if (/angular[/._]?z$|omega$|^omega|(^|[/_.\s])w_?z$|set.?vel$|^setvel|rot.*set|yaw.?rate/.test(name)) return 'omega';
  return null;
}
const SETPOINT = /set|cmd|command|target|ref|desired|goal|demand/;
const SPEED = /vel|speed|rpm|omega|rate|(^|[/_.\s])w[_ ]?([lr1-9]|left|right)?($|[_\s])|^w[lr1-9]$|^n[lr1-9]?$/;

/**
 * The kept columns of an experiment (`GET /api/experiments/{id}`), each with its unit
 * and what it can be: `{header, unit, kind: 'odometry'|'twist'|'setpoint'|'speed'|null,
 * part: 'vx'|'vy'|'omega'|null}`. Odometry is a column of an odometry topic or header
 * (`/odom/twist/twist/linear/x`, `odom_vx`); its pose is not a velocity and is left out.
 */
export function classifyColumns(experiment) {
  const kept = new Set(experiment?.kept_columns || []);
  const info = new Map((experiment?.column_info || []).map((c) => [c.header, c]));
  return [...kept].map((header) => {
    const c = info.get(header) || { header };
    const names = namesOf(c);
    const unit = c.unit || null;
    const odometry = names.some((n) => ODOMETRY.test(n));
    const pose = names.some((n) => /pose|position|orientation/.test(n));
    const part = names.map(twistPart).find(Boolean) || null;
    let kind = null;
    if (odometry) kind = pose || !part ? null : 'odometry';
    else if (part && !names.some((n) => /joint|wheel|motor|[lr]$|left|right|\d$/.test(n) && !/set.?vel$|setvel/.test(n))) kind = 'twist';
    else if (names.some((n) => SETPOINT.test(n))) kind = 'setpoint';
    else if (names.some((n) => SPEED.test(n)) || speedUnitKind(unit)) kind = 'speed';
    return { header, unit, kind, part: kind === 'twist' || kind === 'odometry' ? part : null };
  });
}

/**
 * What each source would use: `{commanded_twist: {vx, vy, omega}, odometry: {…} | null,
 * motor_setpoints: [headers], motor_speeds: [headers], preferred}`: the source to
 * preselect is the commanded twist when the log has one, else the set-points, the
 * speeds, then the odometry.
 */
export function guessSources(experiment) {
  const cols = classifyColumns(experiment);
  const twist = (kind) => {
    const out = {};
    for (const part of ['vx', 'vy', 'omega']) {
      const hit = cols.find((c) => c.kind === kind && c.part === part);
      if (hit) out[part] = hit.header;
    }
    return out;
  };
  const commanded = twist('twist');
  const odometry = twist('odometry');
  const setpoints = cols.filter((c) => c.kind === 'setpoint').map((c) => c.header);
  const speeds = cols.filter((c) => c.kind === 'speed').map((c) => c.header);
  const has = (o) => Object.keys(o).length > 0;
  const preferred = has(commanded) ? 'commanded_twist' : setpoints.length ? 'motor_setpoints'
    : speeds.length ? 'motor_speeds' : has(odometry) ? 'odometry' : 'commanded_twist';
  return { commanded_twist: commanded, odometry: has(odometry) ? odometry : null, motor_setpoints: setpoints, motor_speeds: speeds, preferred };
}

/**
 * The motor groups of a robot document in series order (MODEL.md 1): `motors`, the
 * rectangle's `per_side` shorthand (left = wheels 0, 2; right = 1, 3), else one per
 * driven wheel. `[{name, label}]`, `label` the `M<k>` a trajectory column maps.
 */
export function motorGroupsOf(robot) {
  const named = (names) => names.map((name, k) => ({ name, label: `M${k + 1}` }));
  if (Array.isArray(robot?.motors) && robot.motors.length) return named(robot.motors.map((m, k) => m?.name || `M${k + 1}`));
  const l = robot?.layout;
  if (l && (l.type === 'mecanum_rect' || l.type === 'skid_rect') && l.motors === 'per_side') return named(['left', 'right']);
  let n = 0;
  if (Array.isArray(robot?.wheels)) n = robot.wheels.filter((w) => !w?.passive).length;
  else if (l?.type === 'omni_ring') n = Math.max(0, Math.floor(l.count || 0));
  else if (l) n = 4;
  return named(Array.from({ length: n }, (_, k) => `M${k + 1}`));
}

/** Whether a column name says a side: `left`/`right`, or a trailing `L`/`R` (`velL`, `w_r`). */
function sideOf(header) {
  const s = bareName(header);
  if (/left/i.test(s) || /(^|[^a-z])l$|[a-z0-9_]L$|_l($|[_/])/.test(s)) return 'left';
  if (/right/i.test(s) || /(^|[^a-z])r$|[a-z0-9_]R$|_r($|[_/])/.test(s)) return 'right';
  return null;
}

/**
 * The column each motor group takes from `candidates` (file order): a group named by
 * a side takes the column of that side (`velL` → left), `M<k>` the column numbered k
 * (`rpm2`, `/joint_states/wheel_2/velocity`), the rest in order. `{M1: header, …}`.
 */
export function guessMotorColumns(candidates, groups) {
  const left = [...candidates];
  const out = {};
  const take = (pred) => {
    const k = left.findIndex(pred);
    return k < 0 ? null : left.splice(k, 1)[0];
  };
  for (const g of groups) {
    const side = /^(left|right)$/i.test(g.name) ? g.name.toLowerCase() : null;
    const index = g.label.slice(1);
    const hit = side ? take((c) => sideOf(c) === side)
      : take((c) => new RegExp(`(^|[^0-9])${index}([^0-9]|$)`).test(bareName(c)) && !new RegExp(`(^|[^0-9])${index}\\.\\d`).test(bareName(c)));
    if (hit) out[g.label] = hit;
  }
  for (const g of groups) if (!out[g.label] && left.length) out[g.label] = left.shift();
  return out;
}

/**
 * The `trajectory` of a run from the log, or the errors with the form's paths:
 * `{source, columns: {role: header}, units: {header: unit | null}, speedUnit, at, gearRatio}`.
 * A per-motor speed column whose unit the log does not state needs `speedUnit` (no
 * unit would be read as rad/s at the motor: said, not guessed); `at` matters for an
 * angular unit only; an empty gear ratio leaves the robot's.
 */
export function buildLogTrajectory(experimentId, choice) {
  const errors = [];
  const { source, columns = {}, units = {}, speedUnit = '', at = 'motor', gearRatio = '' } = choice;
  const mapped = Object.fromEntries(Object.entries(columns).filter(([, v]) => v));
  const twist = source === 'commanded_twist' || source === 'odometry';
  const trajectory = { from_experiment: experimentId, source: twist ? 'commanded_twist' : source, columns: mapped };
  if (twist) {
    if (!Object.keys(mapped).length) errors.push({ path: 'trajectory.columns.vx', message: 'choose at least one of vx, vy and ω' });
    return { trajectory, errors };
  }
  for (const [role, header] of Object.entries(columns)) {
    if (!header) errors.push({ path: `trajectory.columns.${role}`, message: `choose the column of ${role}` });
  }
  for (const [role, header] of Object.entries(mapped)) {
    if (units[header] && !speedUnitKind(units[header])) errors.push({ path: `trajectory.columns.${role}`, message: `${header} is in ${units[header]}, not a speed (m/s, rpm, rad/s)` });
  }
  const unstated = Object.values(mapped).filter((hd) => !units[hd]);
  if (unstated.length && !speedUnitKind(speedUnit)) {
    errors.push({ path: 'trajectory.speed_unit', message: `the log does not say the unit of ${unstated.join(', ')}: choose m/s, rpm or rad/s` });
  }
  if (unstated.length && speedUnitKind(speedUnit)) trajectory.speed_unit = speedUnit;
  const kinds = Object.values(mapped).map((hd) => speedUnitKind(units[hd]) || speedUnitKind(speedUnit));
  if (kinds.includes('angular')) trajectory.at = at === 'wheel' ? 'wheel' : 'motor';
  const gear = String(gearRatio).trim();
  if (gear !== '') {
    const g = Number(gear);
    if (!(Number.isFinite(g) && g > 0)) errors.push({ path: 'trajectory.gear_ratio', message: 'the gear ratio must be a number above 0' });
    else trajectory.gear_ratio = g;
  }
  return { trajectory, errors };
}

/** The server's rule (analysis/validation.rs `MIN_OVERLAP_FRACTION`): a warning below it. */
export const MIN_OVERLAP_FRACTION = 0.8;

/**
 * How much a validation compared: `{text: "18 s of 256 s", fraction, longer_s, short}`
 * against the longer of log and run (what the server warns on), or the bare overlap when
 * neither span is known.
 */
export function overlapOf(overlapS, logSpanS, runSpanS) {
  const spans = [logSpanS, runSpanS].filter((s) => Number.isFinite(s) && s > 0);
  const fmt = (s) => (Math.abs(s) >= 100 ? s.toFixed(0) : Math.abs(s) >= 10 ? s.toFixed(1) : s.toFixed(2)).replace(/\.0+$|(\.\d*?)0+$/, '$1');
  if (!Number.isFinite(overlapS)) return { text: '—', fraction: null, longer_s: null, short: false };
  if (!spans.length) return { text: `${fmt(overlapS)} s`, fraction: null, longer_s: null, short: false };
  const longer = Math.max(...spans);
  const fraction = overlapS / longer;
  return { text: `${fmt(overlapS)} s of ${fmt(longer)} s`, fraction, longer_s: longer, short: fraction < MIN_OVERLAP_FRACTION };
}
