// Pure helpers of the validation page: paper C's tables from a validation (Tables 3-6)
// and from an architectures report (Table 7), the request's options from the form, and
// the ids of validations kept for the architectures table. Unit-tested in Node.

/** `(measured − simulated) / measured · 100`, MODEL.md 7; null when undefined. */
export function errorPct(measured, simulated) {
  if (!Number.isFinite(measured) || !Number.isFinite(simulated) || measured === 0) return null;
  return ((measured - simulated) / measured) * 100;
}

/** A number from an input's text ('' → undefined; a decimal comma is accepted). */
export function parseInput(text) {
  const s = String(text ?? '').trim().replace(',', '.');
  if (s === '') return undefined;
  const v = Number(s);
  return Number.isFinite(v) ? v : NaN;
}

/**
 * The `options` of `POST /api/validations` from the form's texts: what is blank is left
 * to the server's defaults (supply voltage: the experiment's, else the run's).
 * Returns `{options, errors: [{path, message}]}`.
 */
export function buildOptions({ maxLagS, removeOffset, idleFromS, idleToS, filterWindowS, supplyV } = {}) {
  const options = {};
  const errors = [];
  const number = (text, path, { min = 0, strict = false } = {}) => {
    const v = parseInput(text);
    if (v === undefined) return undefined;
    if (Number.isNaN(v) || v < min || (strict && v <= min)) {
      errors.push({ path, message: `must be a number ${strict ? '>' : '≥'} ${min}` });
      return undefined;
    }
    return v;
  };
  const lag = number(maxLagS, 'options.max_lag_s');
  if (lag !== undefined) options.max_lag_s = lag;
  options.remove_offset = Boolean(removeOffset);
  if (removeOffset) {
    const a = number(idleFromS, 'options.idle_window_s');
    const b = number(idleToS, 'options.idle_window_s');
    if (a !== undefined && b !== undefined) {
      if (b > a) options.idle_window_s = [a, b];
      else errors.push({ path: 'options.idle_window_s', message: 'the idle window must end after it starts' });
    } else if ((a === undefined) !== (b === undefined)) {
      errors.push({ path: 'options.idle_window_s', message: 'give both the start and the end of the idle window, or neither' });
    }
  }
  const filter = number(filterWindowS, 'options.filter_window_s');
  if (filter !== undefined) options.filter_window_s = filter;
  const supply = number(supplyV, 'options.supply_v', { strict: true });
  if (supply !== undefined) options.supply_v = supply;
  return { options, errors };
}

/** Paper C Tables 3-4: per motor RMSE, MAE, Pearson r and bias. */
export function agreementRows(validation) {
  return (validation?.motors || []).map((m) => ({
    motor: m.motor, rmse_a: m.rmse_a, mae_a: m.mae_a, pearson: m.pearson, bias_a: m.bias_a,
  }));
}

/**
 * Paper C Tables 5-6: per motor and in total, mean |I| measured and simulated, the
 * current error %, power measured and simulated and the power error %. The API gives
 * per-motor powers but only the total's power error, so the motors' is computed here.
 */
export function balanceRows(validation) {
  const rows = (validation?.motors || []).map((m) => ({
    motor: m.motor,
    measured_mean_abs_a: m.measured_mean_abs_a,
    simulated_mean_abs_a: m.simulated_mean_abs_a,
    current_error_pct: m.current_error_pct ?? errorPct(m.measured_mean_abs_a, m.simulated_mean_abs_a),
    measured_power_w: m.measured_power_w,
    simulated_power_w: m.simulated_power_w,
    power_error_pct: m.power_error_pct ?? errorPct(m.measured_power_w, m.simulated_power_w),
  }));
  const t = validation?.total;
  if (t) {
    rows.push({
      motor: 'total',
      measured_mean_abs_a: t.measured_mean_abs_a,
      simulated_mean_abs_a: t.simulated_mean_abs_a,
      current_error_pct: t.current_error_pct ?? errorPct(t.measured_mean_abs_a, t.simulated_mean_abs_a),
      measured_power_w: t.measured_power_w,
      simulated_power_w: t.simulated_power_w,
      power_error_pct: t.power_error_pct ?? errorPct(t.measured_power_w, t.simulated_power_w),
    });
  }
  return rows;
}

/** Paper C Table 7 rows from `GET /api/reports/architectures`. */
export function architectureRows(report) {
  return (report?.rows || []).map((r, k) => ({
    validation_id: r.validation_id,
    architecture: r.architecture,
    measured_w: r.measured_w,
    simulated_w: r.simulated_w,
    deviation_pct: r.deviation_pct,
    reduction_measured_pct: k === 0 ? null : r.reduction_measured_pct,
    reduction_simulated_pct: k === 0 ? null : r.reduction_simulated_pct,
  }));
}

/** The overlay columns of one motor in a validation series (`M1_measured_a`, `M1_simulated_a`). */
export function overlayColumns(motor) {
  return [`${motor}_measured_a`, `${motor}_simulated_a`];
}

/** The motors (and `total`) a validation series has columns for, in order. */
export function overlayMotors(columns) {
  const out = [];
  for (const c of columns || []) {
    const m = /^(.+)_measured_a$/.exec(c);
    if (m && (columns || []).includes(`${m[1]}_simulated_a`)) out.push(m[1]);
  }
  return out;
}

/** Ids pasted by a person: separated by commas, spaces or new lines, each once, in order. */
export function parseIds(text) {
  const seen = new Set();
  for (const id of String(text ?? '').split(/[\s,;]+/)) if (id) seen.add(id);
  return [...seen];
}

/** `ids` with `id` added at the end (once). */
export function addId(ids, id) {
  return ids.includes(id) ? ids.slice() : [...ids, id];
}

/**
 * A run as the validation form lists it, so that runs can be told apart: scenario (or
 * the inline robot's name), robot, model, friction, label, time and short id.
 */
export function runOptionLabel(r) {
  const q = r.request || {};
  const used = r.result || {};
  const robot = q.robot?.name || (typeof q.robot === 'string' ? q.robot : '');
  const parts = [r.scenario || robot || 'inline robot'];
  if (robot && robot !== r.scenario) parts.push(robot);
  parts.push(q.model || used.model || 'model?', q.friction || used.friction || 'friction?');
  if (r.label) parts.push(`“${r.label}”`);
  parts.push(r.created_at ? String(r.created_at).replace('T', ' ').replace(/\.\d+/, '').replace(/Z$/, ' UTC') : '', r.id ? String(r.id).slice(0, 8) : '');
  return parts.filter(Boolean).join(' · ');
}

/**
 * Warnings when a log's recorded robot or scenario differs from the run's (a log of
 * another robot compared with this run); none when the log says nothing.
 */
export function mismatchWarnings(run, experiment) {
  const out = [];
  if (!run || !experiment) return out;
  const runRobot = run.request?.robot?.name || null;
  const logRobot = typeof experiment.robot === 'string' ? experiment.robot : experiment.robot?.name || null;
  if (experiment.scenario && run.scenario && experiment.scenario !== run.scenario) {
    out.push(`The log was recorded for scenario “${experiment.scenario}”, the run is of “${run.scenario}”.`);
  }
  if (logRobot && runRobot && logRobot !== runRobot && logRobot !== run.scenario) {
    out.push(`The log names robot “${logRobot}”, the run's robot is “${runRobot}”.`);
  }
  return out;
}

/**
 * Pearson's r of paired samples (MODEL.md 7: the agreement metrics), skipping pairs with a
 * non-finite member; null when fewer than two pairs or either series is constant.
 */
export function pearson(xs, ys) {
  let n = 0; let sx = 0; let sy = 0;
  for (let k = 0; k < Math.min(xs.length, ys.length); k++) {
    if (!Number.isFinite(xs[k]) || !Number.isFinite(ys[k])) continue;
    n++; sx += xs[k]; sy += ys[k];
  }
  if (n < 2) return null;
  const mx = sx / n; const my = sy / n;
  let cxy = 0; let cxx = 0; let cyy = 0;
  for (let k = 0; k < Math.min(xs.length, ys.length); k++) {
    if (!Number.isFinite(xs[k]) || !Number.isFinite(ys[k])) continue;
    const dx = xs[k] - mx; const dy = ys[k] - my;
    cxy += dx * dy; cxx += dx * dx; cyy += dy * dy;
  }
  if (cxx === 0 || cyy === 0) return null;
  return cxy / Math.sqrt(cxx * cyy);
}

/** Measured − simulated, sample by sample (null where either is missing): the residual. */
export function residuals(measured, simulated) {
  return measured.map((m, k) => (Number.isFinite(m) && Number.isFinite(simulated[k]) ? m - simulated[k] : null));
}

/**
 * The square data range of a measured-vs-simulated scatter, both axes the same so that
 * the y = x line is the diagonal: [lo, hi] over every finite value, padded by 5 %.
 */
export function scatterRange(series) {
  let lo = Infinity; let hi = -Infinity;
  for (const s of series) for (const v of s) if (Number.isFinite(v)) { if (v < lo) lo = v; if (v > hi) hi = v; }
  if (!Number.isFinite(lo)) return [-1, 1];
  if (hi === lo) return [lo - 1, hi + 1];
  const pad = (hi - lo) * 0.05;
  return [lo - pad, hi + pad];
}

/** At most `max` indices spread evenly over `n` samples (the first and last kept). */
export function evenIndices(n, max) {
  if (n <= max) return Array.from({ length: n }, (_, k) => k);
  const out = [];
  for (let k = 0; k < max; k++) out.push(Math.round((k * (n - 1)) / (max - 1)));
  return out;
}

/**
 * One loader of time windows for all the plots of a validation page. The overlays (one
 * per motor and the total), the residual and the scatter show the same window, and one
 * answer of `GET /api/validations/{id}/series?from_s&to_s&max_points` holds every column;
 * a zoom moves the whole page's plots at once, so their requests are the same and share
 * one fetch. `fetchWindow(query, signal)` resolves to the answer of one query string;
 * `first` is the answer already loaded for `firstQuery` (the whole series), which a reset
 * draws again without a request. `onAnswer(body, window)` is told each answer drawn
 * (window `null`: the whole series).
 * `load({ fromS, toS, signal })` resolves to the answer; a new window aborts the fetch
 * of the one before (its plots asked for the new one too); one caller's abort leaves the
 * others waiting.
 */
export function sharedWindows({ fetchWindow, query, first, onAnswer = () => {} }) {
  const firstKey = query({}).toString();
  let current = { key: firstKey, promise: Promise.resolve(first), window: null, told: true };
  let controller = null;
  return function load({ fromS, toS, signal } = {}) {
    const window = fromS === undefined && toS === undefined ? null : [fromS, toS];
    const key = query(window ? { fromS, toS } : {}).toString();
    if (key !== current.key) {
      controller?.abort();
      if (key === firstKey) {
        controller = null;
        current = { key, promise: Promise.resolve(first), window, told: false };
      } else {
        controller = new AbortController();
        const entry = { key, window, told: false };
        entry.promise = fetchWindow(key, controller.signal).catch((err) => {
          // Not kept: the same window asked for again is fetched again.
          if (current === entry) current = { key: null };
          throw err;
        });
        current = entry;
      }
    }
    const entry = current;
    const answer = entry.promise.then((body) => {
      if (!entry.told) {
        entry.told = true;
        onAnswer(body, entry.window);
      }
      return body;
    });
    if (!signal) return answer;
    return new Promise((resolve, reject) => {
      const aborted = () => reject(new DOMException('aborted', 'AbortError'));
      if (signal.aborted) { aborted(); return; }
      signal.addEventListener('abort', aborted, { once: true });
      answer.then(resolve, reject);
    });
  };
}
