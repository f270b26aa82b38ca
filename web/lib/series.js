// How plots ask for data: a time window and a point budget, so the server sends a
// downsampled series that keeps the peaks (`max_points`), never the raw 1 kHz log.
// Pure functions (unit-tested in Node).

/** A plot's border and padding on both sides (style.css `.plot`): its drawing area is this
 * much narrower than the page's content (the run page and web/boot.js size by it). */
export const PLOT_INSET_PX = 26;

/** Points to ask for: about two per horizontal pixel, within sane bounds. */
export function pointBudget(widthPx, { perPixel = 2, min = 200, max = 8000 } = {}) {
  const width = Number.isFinite(widthPx) && widthPx > 0 ? widthPx : 800;
  return Math.max(min, Math.min(max, Math.round(width * perPixel)));
}

/**
 * The query of a windowed series request: `max_points`, and `from_s` / `to_s` unless
 * the window covers the whole series. Returns a `URLSearchParams`.
 */
export function windowQuery({ fromS, toS, fullFromS, fullToS, widthPx, format = 'json' }) {
  const query = new URLSearchParams({ format, max_points: String(pointBudget(widthPx)) });
  const whole = !(Number.isFinite(fromS) && Number.isFinite(toS))
    || (Number.isFinite(fullFromS) && Number.isFinite(fullToS) && fromS <= fullFromS && toS >= fullToS);
  if (!whole) {
    const lo = Math.min(fromS, toS);
    const hi = Math.max(fromS, toS);
    query.set('from_s', lo.toFixed(6));
    query.set('to_s', hi.toFixed(6));
  }
  return query;
}

/** A zoomed window moved by `fraction` of its width, kept inside the full range. */
export function panWindow([from, to], fraction, [fullFrom, fullTo]) {
  const width = to - from;
  let lo = from + fraction * width;
  let hi = lo + width;
  if (lo < fullFrom) { lo = fullFrom; hi = Math.min(fullTo, lo + width); }
  if (hi > fullTo) { hi = fullTo; lo = Math.max(fullFrom, hi - width); }
  return [lo, hi];
}

/** A window scaled by `factor` about its centre (2 = zoom out), kept inside the full range. */
export function zoomWindow([from, to], factor, [fullFrom, fullTo]) {
  const centre = (from + to) / 2;
  const half = ((to - from) * factor) / 2;
  return [Math.max(fullFrom, centre - half), Math.min(fullTo, centre + half)];
}

/**
 * A window scaled by `factor` about the time `at` (the pointer: it stays where it is on
 * the axis), kept inside the full range; `at` outside the window scales about the centre.
 */
export function wheelZoom([from, to], at, factor, [fullFrom, fullTo]) {
  const pivot = Number.isFinite(at) && at >= from && at <= to ? at : (from + to) / 2;
  let lo = pivot - (pivot - from) * factor;
  let hi = pivot + (to - pivot) * factor;
  if (hi - lo >= fullTo - fullFrom) return [fullFrom, fullTo];
  if (lo < fullFrom) { hi += fullFrom - lo; lo = fullFrom; }
  if (hi > fullTo) { lo -= hi - fullTo; hi = fullTo; }
  return [lo, hi];
}
