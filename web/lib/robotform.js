// The new-run page's pure helpers: walking a robot or trajectory document into form
// fields (each with its JSON path and unit), writing an edited value back, and mapping a
// comparison's error paths (`robots[1].mass_kg`) onto the fields of the edited robot.
// Pure functions (unit-tested in Node).
import { unitOfField } from './format.js';

/**
 * Compound units the documents use that `unitOfField` does not know (it would read
 * `kt_nm_per_a` as amperes). Longest suffix first.
 */
const COMPOUND = [
  ['_nm_s_per_rad', 'N·m·s/rad'], ['_v_s_per_rad', 'V·s/rad'], ['_nm_per_a', 'N·m/A'],
  ['_rad_s2', 'rad/s²'], ['_kgm2', 'kg·m²'], ['_ohm', 'Ω'], ['_h', 'H'],
];

/** The unit of a document field: `mass_kg` → `kg`, `kt_nm_per_a` → `N·m/A`, `mu_roller` → ``. */
export function unitOfParam(name) {
  const lower = String(name).toLowerCase();
  for (const [suffix, unit] of COMPOUND) if (lower.endsWith(suffix)) return unit;
  return unitOfField(lower);
}

/** `robot.layout` + `wheel_radius_m` → `robot.layout.wheel_radius_m`; indices as `[2]`. */
export function joinPath(prefix, key) {
  if (typeof key === 'number') return `${prefix}[${key}]`;
  return prefix ? `${prefix}.${key}` : String(key);
}

/**
 * The document as a tree the form draws: `{kind: 'group', path, key, children}` for
 * objects and arrays, `{kind: 'number'|'string'|'boolean'|'null', path, key, value, unit}`
 * for leaves. Object keys keep the document's order.
 */
export function describe(value, path, key = path) {
  if (Array.isArray(value)) {
    return { kind: 'group', array: true, path, key, children: value.map((v, k) => describe(v, joinPath(path, k), k)) };
  }
  if (value && typeof value === 'object') {
    return { kind: 'group', array: false, path, key, children: Object.entries(value).map(([k, v]) => describe(v, joinPath(path, k), k)) };
  }
  const kind = value === null ? 'null' : typeof value;
  return { kind: ['number', 'string', 'boolean'].includes(kind) ? kind : 'null', path, key, value, unit: typeof key === 'string' ? unitOfParam(key) : '' };
}

/** Splits `robot.layout.wheels[2].radius_m` into `['robot', 'layout', 'wheels', 2, 'radius_m']`. */
export function splitPath(path) {
  const parts = [];
  for (const piece of String(path).split('.')) {
    const re = /([^[\]]+)|\[(\d+)\]/g;
    let m;
    while ((m = re.exec(piece))) parts.push(m[2] !== undefined ? Number(m[2]) : m[1]);
  }
  return parts;
}

/** The value at `path` in `root` (`{robot, trajectory}`), or undefined. */
export function getPath(root, path) {
  let node = root;
  for (const part of splitPath(path)) {
    if (node === null || node === undefined) return undefined;
    node = node[part];
  }
  return node;
}

/** Sets the value at `path` in `root` (which must exist up to the parent). */
export function setPath(root, path, value) {
  const parts = splitPath(path);
  let node = root;
  for (const part of parts.slice(0, -1)) node = node[part];
  node[parts[parts.length - 1]] = value;
  return root;
}

/**
 * What a number input's text becomes in the document: a number when it reads as one;
 * otherwise the text itself (empty → null), so the API names the field in its answer
 * instead of the page guessing.
 */
export function parseNumberText(text) {
  const trimmed = String(text).trim();
  if (trimmed === '') return null;
  const n = Number(trimmed);
  return Number.isFinite(n) ? n : trimmed;
}

/**
 * A comparison's API error path (`robots[2].layout.wheel_radius_m`) as the path of the
 * form's edited robot (`robot.layout.wheel_radius_m`) when index 2 is the edited robot;
 * other paths unchanged.
 */
export function comparisonPathToForm(path, editedIndex) {
  if (typeof path !== 'string' || editedIndex === null || editedIndex === undefined || editedIndex < 0) return path;
  const prefix = `robots[${editedIndex}]`;
  if (path === prefix) return 'robot';
  if (path.startsWith(`${prefix}.`) || path.startsWith(`${prefix}[`)) return `robot${path.slice(prefix.length)}`;
  return path;
}

/** An API error with every path of `details` mapped by `map(path)` (a new object). */
export function mapErrorPaths(error, map) {
  const details = { ...(error.details || {}) };
  if (typeof details.path === 'string') details.path = map(details.path);
  if (Array.isArray(details.errors)) details.errors = details.errors.map((e) => ({ ...e, path: typeof e.path === 'string' ? map(e.path) : e.path }));
  return { code: error.code, message: error.message, details };
}

/** A human label for a document key: `wheel_radius_m` → `wheel radius`, `3` → `#4`. */
export function labelOfKey(key) {
  if (typeof key === 'number') return `#${key + 1}`;
  const unit = unitOfParam(key);
  let name = String(key);
  if (unit) {
    for (const suffix of ['_nm_s_per_rad', '_v_s_per_rad', '_nm_per_a', '_rad_s2', '_kgm2', '_ohm', '_rad_s', '_m_s2', '_m_s',
      '_rad', '_deg', '_pct', '_as', '_ma', '_a', '_w', '_j', '_v', '_kg', '_nm', '_n', '_ms', '_s', '_m', '_hz', '_h']) {
      if (name.toLowerCase().endsWith(suffix)) { name = name.slice(0, -suffix.length); break; }
    }
  }
  return name.replace(/_/g, ' ');
}

/** The values a field of a robot or trajectory document can take (a select in the form). */
export const CHOICES = {
  layoutType: ['mecanum_rect', 'skid_rect', 'omni_x', 'omni_ring'],
  segmentType: ['line', 'rotate', 'arc', 'hold'],
  mode: ['omni', 'differential'],
  motors: ['per_wheel', 'per_side'],
};

/**
 * The choices of the field at `path`, or null for a free field: `robot.layout.type`,
 * `robot.layout.motors`, `trajectory.mode`, `trajectory.modes[k]`, `trajectory.segments[k].type`.
 */
export function choicesFor(path) {
  if (path === 'robot.layout.type') return CHOICES.layoutType;
  if (path === 'robot.layout.motors') return CHOICES.motors;
  if (path === 'trajectory.mode' || /^trajectory\.modes\[\d+\]$/.test(path)) return CHOICES.mode;
  if (/^trajectory\.segments\[\d+\]\.type$/.test(path)) return CHOICES.segmentType;
  return null;
}

/**
 * A layout of another `type` that keeps what the two share: the wheel radius and mass, and
 * the wheels' distance from the centre (a rectangle's corner at (lx, ly) is at
 * √(lx² + ly²) = the ring's mount radius; a ring becomes a square of that diagonal).
 */
export function retypeLayout(layout, type) {
  const l = layout || {};
  if (l.type === type) return { ...l };
  const common = { wheel_radius_m: l.wheel_radius_m ?? 0.05 };
  if (l.wheel_mass_kg !== undefined) common.wheel_mass_kg = l.wheel_mass_kg;
  const reach = l.mount_radius_m ?? (Number.isFinite(l.lx_m) && Number.isFinite(l.ly_m) ? Math.hypot(l.lx_m, l.ly_m) : 0.25);
  if (type === 'mecanum_rect' || type === 'skid_rect') {
    const rect = Number.isFinite(l.lx_m) && Number.isFinite(l.ly_m) ? { lx_m: l.lx_m, ly_m: l.ly_m } : { lx_m: reach / Math.SQRT2, ly_m: reach / Math.SQRT2 };
    return { type, ...rect, ...common, ...(l.motors ? { motors: l.motors } : {}) };
  }
  if (type === 'omni_x') return { type, mount_radius_m: reach, ...common };
  return { type: 'omni_ring', count: l.count ?? 3, mount_radius_m: reach, ...common, first_angle_deg: l.first_angle_deg ?? 0 };
}

/** A segment of another `type` with that type's fields (a line keeps its own, the rest get examples). */
export function retypeSegment(segment, type) {
  if (segment?.type === type) return { ...segment };
  if (type === 'line') return { type, dx_m: 1.0, dy_m: 0.0 };
  if (type === 'rotate') return { type, angle_deg: 90.0 };
  if (type === 'arc') return { type, radius_m: 0.5, angle_deg: 90.0 };
  return { type: 'hold', duration_s: 1.0 };
}
