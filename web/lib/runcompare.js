// The compare-runs page's pure helpers (issue 29 item 9): which request settings differ
// between runs. Pure functions (unit-tested in Node).

/**
 * A run request flattened to `path → value` (`robot.mass_kg → 20`); arrays of numbers are
 * kept whole so a trajectory's samples count as one setting.
 */
export function flatten(value, prefix = '', out = new Map()) {
  if (value && typeof value === 'object' && !Array.isArray(value)) {
    for (const [k, v] of Object.entries(value)) flatten(v, prefix ? `${prefix}.${k}` : k, out);
  } else if (Array.isArray(value) && value.some((v) => v && typeof v === 'object')) {
    value.forEach((v, k) => flatten(v, `${prefix}[${k}]`, out));
  } else {
    out.set(prefix, value);
  }
  return out;
}

/** The settings of several requests split into those that differ and those all share. */
export function settingsDiff(requests) {
  const flats = requests.map((r) => flatten(r ?? {}));
  const paths = [...new Set(flats.flatMap((f) => [...f.keys()]))].sort();
  const differ = [];
  const same = [];
  for (const path of paths) {
    const values = flats.map((f) => (f.has(path) ? JSON.stringify(f.get(path)) : undefined));
    (values.every((v) => v === values[0]) ? same : differ).push({ path, values: flats.map((f) => f.get(path)) });
  }
  return { differ, same };
}
