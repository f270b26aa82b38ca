// Where each value of the robot being edited comes from (issue 26 item 5): a URDF import
// (values it read, and the defaults it listed in `to_fill`), a catalogue entry (its
// `sources`: data sheet, manual, paper, ROS description, guess), a bundled scenario, or a
// default. Paths are the robot document's own (`layout.wheel_radius_m`, `wheels[2].x_m`),
// as the catalogue and the import write them. Pure functions (unit-tested in Node).

/** Every leaf of a document with its path: `[{path, value}]`, in document order. */
export function leafPaths(doc, prefix = '') {
  if (Array.isArray(doc)) return doc.flatMap((v, k) => leafPaths(v, `${prefix}[${k}]`));
  if (doc && typeof doc === 'object') return Object.entries(doc).flatMap(([k, v]) => leafPaths(v, prefix ? `${prefix}.${k}` : k));
  return prefix ? [{ path: prefix, value: doc }] : [];
}

/** Whether `path` is `of` or lies under it (`motor.kt_nm_per_a` under `motor`). */
export function isUnder(path, of) {
  return path === of || path.startsWith(`${of}.`) || path.startsWith(`${of}[`);
}

/**
 * The source of the value at `path`: `{kind: 'urdf'|'default'|'catalogue'|'scenario',
 * label, detail}`. A URDF import's `to_fill` paths hold defaults; a catalogue value
 * without a source in its entry is said as a default too.
 */
export function valueSource(path, { urdf = null, catalogue = null, scenario = null } = {}) {
  if (urdf) {
    const filled = (urdf.toFill || []).find((p) => isUnder(path, p));
    return filled ? { kind: 'default', label: 'default', detail: `URDF does not say ${filled}: a default to fill in` } : { kind: 'urdf', label: 'URDF', detail: `read from ${urdf.file}` };
  }
  if (catalogue) {
    const src = (catalogue.sources || []).find((s) => s.path === path) || (catalogue.sources || []).find((s) => isUnder(path, s.path));
    return src ? { kind: 'catalogue', label: src.kind || 'catalogue', detail: src.source } : { kind: 'default', label: 'default', detail: `no source for ${path} in ${catalogue.name}` };
  }
  if (scenario) return { kind: 'scenario', label: 'scenario', detail: `the bundled scenario ${scenario}` };
  return { kind: 'default', label: 'default', detail: null };
}
