// Validation: a finished run against a measured log (MODEL.md 7, paper C). `#/validations`
// picks the run, the log and the options and runs it; `#/validations/ID` shows paper C's
// Tables 3-6 for it with the measured-vs-simulated overlays per motor; both show Table 7
// (architectures) built from validations of this browser session or pasted ids.
import { ApiError, get, post } from '../lib/api.js';
import { clearFieldErrors, docLink, emptyState, errorState, field, h, pageHeader, showFieldErrors } from '../lib/dom.js';
import { formatNumber, shortId } from '../lib/format.js';
import { DASHES, PALETTE, figureLinks, timePlot } from '../lib/plot.js';
import { windowQuery } from '../lib/series.js';
import { MIN_OVERLAP_FRACTION, overlapOf } from '../lib/logsources.js';
import {
  addId, agreementRows, architectureRows, balanceRows, buildOptions, evenIndices, mismatchWarnings, overlayColumns, overlayMotors, parseIds, pearson,
  residuals, runOptionLabel, scatterRange, sharedWindows,
} from '../lib/validation.js';

export const name = 'validation';

const SESSION_KEY = 'omnisim.validations';

/** Fixed decimals per quantity: what the tables show (and the tests read back). */
const DECIMALS = { a: 3, pearson: 3, w: 2, pct: 1, s: 3 };

function fixed(value, decimals) {
  if (typeof value !== 'number' || !Number.isFinite(value)) return '—';
  // No "-0.000": a value that rounds to zero is zero.
  const text = value.toFixed(decimals);
  return Number(text) === 0 ? (0).toFixed(decimals) : text;
}

function sessionIds() {
  try {
    const ids = JSON.parse(sessionStorage.getItem(SESSION_KEY) || '[]');
    return Array.isArray(ids) ? ids.filter((x) => typeof x === 'string') : [];
  } catch {
    return [];
  }
}

function remember(id, label) {
  const ids = addId(sessionIds(), id);
  sessionStorage.setItem(SESSION_KEY, JSON.stringify(ids));
  if (label) sessionStorage.setItem(`${SESSION_KEY}.${id}`, label);
}

export default async function render(main, { params, query, signal }) {
  const [id] = params;
  const cleanups = [];
  if (id) {
    main.append(pageHeader('Validation', h('a', { class: 'button', href: '#/validations' }, 'New validation')));
    await renderValidation(main, id, { signal, cleanups });
  } else {
    main.append(pageHeader('Validation: simulated vs measured'));
    await renderForm(main, { query, signal });
  }
  await renderArchitectures(main, { current: id, signal });
  return () => { for (const c of cleanups) c(); };
}

async function renderForm(main, { query, signal }) {
  let runs;
  let experiments;
  try {
    [runs, experiments] = await Promise.all([
      get('/api/runs?status=done&limit=200', { signal }),
      get('/api/experiments?limit=200', { signal }),
    ]);
  } catch (err) {
    if (err.name === 'AbortError') throw err;
    main.append(errorState(`Could not load the runs and logs: ${err.message}`));
    return;
  }
  if (!runs.items.length || !experiments.items.length) {
    main.append(emptyState(
      !runs.items.length && !experiments.items.length ? 'A validation needs a finished run and a stored measured log: there are neither yet.'
        : !runs.items.length ? 'A validation needs a finished run: there is none yet.' : 'A validation needs a stored measured log: there is none yet.',
      h('a', { class: 'button', href: '#/new' }, 'New run'), ' ', h('a', { class: 'button', href: '#/experiments' }, 'Add a measured log')));
    return;
  }
  const run = h('select', { id: 'val-run', name: 'run_id', 'data-path': 'run_id', required: true },
    runs.items.map((r) => h('option', { value: r.id }, runOptionLabel(r))));
  const experiment = h('select', { id: 'val-experiment', name: 'experiment_id', 'data-path': 'experiment_id', required: true },
    experiments.items.map((e) => h('option', { value: e.id }, `${e.name} · ${e.samples.toLocaleString()} samples · ${shortId(e.id)}`)));
  if (query.get('run')) run.value = query.get('run');
  if (query.get('experiment')) experiment.value = query.get('experiment');
  // A log of another robot or scenario than the run's: said before it is compared.
  const mismatch = h('div', { id: 'val-mismatch', class: 'warnings', role: 'status' });
  const checkMatch = () => {
    const notes = mismatchWarnings(runs.items.find((r) => r.id === run.value), experiments.items.find((x) => x.id === experiment.value));
    mismatch.replaceChildren(...notes.map((t) => h('p', {}, t)));
  };
  run.addEventListener('change', checkMatch);
  experiment.addEventListener('change', checkMatch);
  checkMatch();
  const maxLag = h('input', { type: 'number', id: 'val-max-lag', step: 'any', min: 0, value: '0.5', 'data-path': 'options.max_lag_s' });
  const removeOffset = h('input', { type: 'checkbox', id: 'val-remove-offset', 'data-path': 'options.remove_offset' });
  const idleFrom = h('input', { type: 'number', id: 'val-idle-from', step: 'any', min: 0, placeholder: '0', disabled: true, 'data-path': 'options.idle_window_s' });
  const idleTo = h('input', { type: 'number', id: 'val-idle-to', step: 'any', min: 0, placeholder: '0.1', disabled: true, 'data-path': 'options.idle_window_s' });
  const filter = h('input', { type: 'number', id: 'val-filter', step: 'any', min: 0, value: '0', 'data-path': 'options.filter_window_s' });
  const supply = h('input', { type: 'number', id: 'val-supply', step: 'any', min: 0, placeholder: 'the log’s, else the run’s, else 12', 'data-path': 'options.supply_v' });
  const currentSign = h('select', { id: 'val-current-sign', 'data-path': 'options.current_sign' },
    h('option', { value: 'auto' }, 'auto (|simulated| against a |I| sensor)'), h('option', { value: 'signed' }, 'signed'), h('option', { value: 'magnitude' }, 'magnitude (|I| both)'));
  const motorMap = h('input', { type: 'text', id: 'val-motor-map', 'data-path': 'options.motor_map', placeholder: 'e.g. left=M1+M3, right=M2+M4' });
  removeOffset.addEventListener('change', () => { idleFrom.disabled = idleTo.disabled = !removeOffset.checked; });
  const submit = h('button', { type: 'submit', class: 'primary', id: 'run-validation' }, 'Run the validation');
  const status = h('div', { 'aria-live': 'polite', id: 'validation-status' });
  const form = h('form', { id: 'validation-form', novalidate: true },
    h('div', { class: 'columns-2' }, field('Simulation run (done)', run), field('Measured log', experiment)), mismatch,
    h('fieldset', {}, h('legend', { text: 'Options' }),
      h('div', { class: 'grid' },
        field('Maximum lag', maxLag, { unit: 's', hint: 'the lag is searched within ± this; 0 = none' }),
        h('div', { class: 'field checkbox' }, h('label', { for: removeOffset.id }, removeOffset, ' Remove the sensor offset'),
          h('p', { class: 'hint', text: 'subtracts each channel’s mean over an idle window' })),
        field('Idle window start', idleFrom, { unit: 's', hint: 'default: detected (the robot at rest, the current flat)' }),
        field('Idle window end', idleTo, { unit: 's' }),
        field('Filter window', filter, { unit: 's', hint: 'centred moving average; 0 = none' }),
        field('Supply voltage', supply, { unit: 'V', hint: 'for the power U·mean|I|' }),
        field('Current sign', currentSign, { hint: 'many drivers report |I| only' }),
        field('Log channel → motors', motorMap, { hint: 'when the log has fewer channels than the robot motors' }))),
    h('div', { class: 'actions' }, submit), status);
  main.append(form);
  form.addEventListener('submit', async (e) => {
    e.preventDefault();
    clearFieldErrors(form);
    const { options, errors } = buildOptions({
      maxLagS: maxLag.value, removeOffset: removeOffset.checked, idleFromS: idleFrom.value, idleToS: idleTo.value,
      filterWindowS: filter.value, supplyV: supply.value,
    });
    options.current_sign = currentSign.value;
    const map = motorMap.value.trim();
    if (map) {
      // `left=M1+M3, right=M2+M4` → {"left": ["M1", "M3"], "right": ["M2", "M4"]}.
      options.motor_map = {};
      for (const pair of map.split(',').map((x) => x.trim()).filter(Boolean)) {
        const [channel, motors] = pair.split('=').map((x) => (x || '').trim());
        if (!channel || !motors) {
          errors.push({ path: 'options.motor_map', message: `“${pair}” is not channel=M1+M3` });
          break;
        }
        options.motor_map[channel] = motors.split('+').map((x) => x.trim()).filter(Boolean);
      }
    }
    if (errors.length) {
      showFieldErrors(form, { message: errors[0].message, details: { errors } });
      return;
    }
    submit.disabled = true;
    status.replaceChildren(h('p', { class: 'loading', text: 'Comparing…' }));
    try {
      const v = await post('/api/validations', { run_id: run.value, experiment_id: experiment.value, options });
      const e = experiments.items.find((x) => x.id === experiment.value);
      remember(v.id, `${v.architecture || ''} · ${e ? e.name : shortId(v.experiment_id)}`);
      location.hash = `#/validations/${v.id}`;
    } catch (err) {
      submit.disabled = false;
      status.replaceChildren();
      if (err instanceof ApiError) showFieldErrors(form, err);
      else status.append(errorState(err.message));
    }
  });
}

async function renderValidation(main, id, { signal, cleanups }) {
  let v;
  try {
    v = await get(`/api/validations/${encodeURIComponent(id)}`, { signal });
  } catch (err) {
    if (err.name === 'AbortError') throw err;
    main.append(errorState(err.status === 404 ? `There is no validation ${id}.` : `Could not load the validation: ${err.message}`,
      h('a', { href: '#/validations' }, 'Run a validation')));
    return;
  }
  remember(v.id, sessionStorage.getItem(`${SESSION_KEY}.${v.id}`) || `${v.architecture || ''} · ${shortId(v.experiment_id)}`);
  // Issue 29 item 3: the overlap against the longer of log and run ("18 s of 256 s"),
  // from the log's and the run's own durations; without them, the bare overlap.
  const span = async (url, pick) => {
    try { return pick(await get(url, { signal })); } catch (err) { if (err.name === 'AbortError') throw err; return null; }
  };
  const [logSpanS, runSpanS] = await Promise.all([
    span(`/api/experiments/${encodeURIComponent(v.experiment_id)}`, (e) => e.duration_s),
    span(`/api/runs/${encodeURIComponent(v.run_id)}`, (r) => r.summary?.duration_s),
  ]);
  const overlap = overlapOf(v.overlap_s, logSpanS, runSpanS);
  const section = h('section', { id: 'validation-result', dataset: { validationId: v.id } });
  main.append(section);
  section.append(...[
    h('p', {}, 'Run ', h('a', { href: `#/runs/${v.run_id}` }, shortId(v.run_id)), ' against log ',
      h('a', { href: `#/experiments?id=${encodeURIComponent(v.experiment_id)}` }, shortId(v.experiment_id)),
      v.architecture ? ` · ${v.architecture}` : ''),
    h('div', { class: 'cards', id: 'validation-facts' },
      card('Lag found', `${fixed(v.lag_s, DECIMALS.s)} s`, 'lag_s'),
      card('Overlap', `${fixed(v.overlap_s, DECIMALS.s)} s${overlap.longer_s ? ` of ${formatNumber(overlap.longer_s, 4)} s` : ''}`, 'overlap_s'),
      v.samples != null ? card('Samples compared', Number(v.samples).toLocaleString(), 'samples') : null,
      v.lag_correlation != null ? card('Correlation at the lag', fixed(v.lag_correlation, 3), 'lag_correlation') : null,
      card('Supply voltage', `${formatNumber(v.options?.supply_v)} V`, 'supply_v'),
      v.current_sign ? card('Currents compared', v.current_sign === 'magnitude' ? '|I| (unsigned sensor)' : v.current_sign, 'current_sign') : null,
      v.offset ? card('Offset taken from', `${fixed(v.offset.window_s[0], 3)}–${fixed(v.offset.window_s[1], 3)} s (${fixed(v.offset.length_s, 3)} s, ${v.offset.samples} samples)`, 'offset') : null),
    overlap.short ? h('p', { class: 'warnings overlap-warning', id: 'overlap-warning', role: 'note' },
      `Only ${Math.round(100 * overlap.fraction)} % compared: overlap ${formatNumber(v.overlap_s, 4)} s of ${formatNumber(overlap.longer_s, 4)} s (log ${formatNumber(logSpanS, 4)} s, run ${formatNumber(runSpanS, 4)} s); every figure below is of the overlap. A warning below ${Math.round(100 * MIN_OVERLAP_FRACTION)} % of the longer. `,
      h('a', { href: `#/experiments?id=${encodeURIComponent(v.experiment_id)}` }, 'Simulate the log’s own motion'), ' to compare all of it.') : null,
    v.warnings?.length ? h('ul', { class: 'warnings', id: 'validation-warnings' }, v.warnings.map((w) => h('li', { text: w }))) : null,
    // A log with only a total current is compared on the total: no empty per-motor table.
    !v.motors?.length ? h('p', { id: 'agreement-total-only', class: 'hint' }, 'The log has only a total current: it is compared on the total (the balance table below), so there is no per-motor agreement table.') : numbersTable('agreement-table', 'Agreement per motor (paper C Tables 3–4)', [
      ['motor', 'Motor', null],
      ['rmse_a', 'RMSE [A]', DECIMALS.a],
      ['mae_a', 'MAE [A]', DECIMALS.a],
      ['pearson', 'Pearson r [–]', DECIMALS.pearson],
      ['bias_a', 'Bias [A]', DECIMALS.a],
    ], agreementRows(v)),
    numbersTable('balance-table', 'Current and power balance (paper C Tables 5–6)', [
      ['motor', 'Motor', null],
      ['measured_mean_abs_a', 'Measured mean |I| [A]', DECIMALS.a],
      ['simulated_mean_abs_a', 'Simulated mean |I| [A]', DECIMALS.a],
      ['current_error_pct', 'Current error [%]', DECIMALS.pct],
      ['measured_power_w', 'Measured power [W]', DECIMALS.w],
      ['simulated_power_w', 'Simulated power [W]', DECIMALS.w],
      ['power_error_pct', 'Power error [%]', DECIMALS.pct],
    ], balanceRows(v)),
    h('p', { class: 'hint' }, 'Errors are (measured − simulated) / measured · 100 %; power is U · mean|I|. Pearson r is “—” when a series is constant (see the warnings). ', docLink('validation', 'How a log is compared'), '.')].filter(Boolean));
  const overlays = h('div', { id: 'overlays' }, h('h2', { text: 'Simulated vs measured current per motor (paper C Figures 12, 17)' }));
  section.append(overlays);
  await renderOverlays(overlays, v, { signal, cleanups });
}

function card(label, value, key) {
  return h('div', { class: 'card', dataset: { key } }, h('div', { class: 'value', text: value }), h('div', { class: 'label', text: label }));
}

function numbersTable(id, caption, columns, rows) {
  return h('table', { class: 'data', id },
    h('caption', { text: caption }),
    h('thead', {}, h('tr', {}, columns.map(([, label, d]) => h('th', { scope: 'col', class: d == null ? 'left' : null }, label)))),
    h('tbody', {}, rows.map((r) => h('tr', { dataset: { motor: r.motor }, class: r.motor === 'total' ? 'total-row' : null },
      columns.map(([key, , d]) => (d == null
        ? h('th', { scope: 'row', class: 'left', dataset: { col: key } }, r[key])
        : h('td', { dataset: { col: key } }, fixed(r[key], d))))))));
}

async function renderOverlays(box, v, { signal, cleanups }) {
  const url = `/api/validations/${encodeURIComponent(v.id)}/series`;
  // One point budget for every plot of the page, from the widest (the residual spans the
  // box): the plots share each answer (sharedWindows), so they ask for the same thing.
  const widthPx = Math.max(900, Math.floor(box.getBoundingClientRect().width || 0));
  const query = (w) => windowQuery({ ...w, widthPx });
  let first;
  try {
    first = await get(`${url}?${query({})}`, { signal });
  } catch (err) {
    if (err.name === 'AbortError') throw err;
    // A 404: the run it compared was deleted; the tables stay, the overlays cannot be drawn.
    if (err.status === 404) box.append(emptyState(`No series for this validation: ${err.message || 'not found'}.`));
    else box.append(errorState(`Could not load the aligned series: ${err.message}`));
    return;
  }
  const motors = overlayMotors(first.columns || Object.keys(first.data || {}));
  if (!motors.length) {
    box.append(emptyState('The aligned series has no measured/simulated pairs to draw.'));
    return;
  }
  if (first.lag_s != null) box.append(h('p', { class: 'hint', text: `Aligned after a lag of ${fixed(first.lag_s, DECIMALS.s)} s${first.downsampled ? `; ${Number(first.samples).toLocaleString()} of ${Number(first.total_samples).toLocaleString()} samples shown, peaks kept` : ''}.` }));
  const figures = `/api/validations/${encodeURIComponent(v.id)}/figures`;
  box.append(h('p', { class: 'hint' }, 'Figures for a paper: per motor ', figureLinks(`${figures}/currents`), '; total ', figureLinks(`${figures}/total`), '.'));
  // A zoom moves every plot of the page to one window: one request serves them all, and
  // the scatter is redrawn from the same answer.
  let scatter = null;
  const full = [first.data.t_s?.[0], first.data.t_s?.at(-1)];
  const load = sharedWindows({
    query,
    first,
    fetchWindow: (q, s) => get(`${url}?${q}`, { signal: s }),
    onAnswer: (body, window) => {
      if (!scatter) return;
      const next = scatterPlot(v, body, motors, window ? { window, zoomed: true } : { window: full, zoomed: false });
      scatter.replaceWith(next);
      scatter = next;
    },
  });
  const grid = h('div', { class: 'overlay-grid' });
  box.append(grid);
  for (const motor of motors) {
    const cols = overlayColumns(motor);
    const fetchData = async ({ fromS, toS, signal: s }) => {
      const body = await load({ fromS, toS, signal: s });
      const x = body.data.t_s || [];
      return { x, ys: cols.map((c) => body.data[c] || []), totalSamples: body.total_samples ?? body.samples };
    };
    try {
      const plot = await timePlot(grid, {
        title: motor === 'total' ? 'Total current' : `Motor ${motor}`, yLabel: 'current [A]',
        labels: ['measured', 'simulated'], fetchData, height: 220, id: `overlay-${motor}`, group: `validation-${v.id}`,
      });
      cleanups.push(() => plot.destroy());
    } catch (err) {
      if (err.name === 'AbortError') throw err;
      grid.append(errorState(`Could not draw ${motor}: ${err.message}`));
    }
  }
  await renderResiduals(box, v, { load, motors, cleanups });
  scatter = scatterPlot(v, first, motors, { window: full, zoomed: false });
  box.append(scatter);
}

/**
 * Measured − simulated current per motor over time, in the overlays' time window (the same
 * zoom group, the same answers): where the model misses, and whether the miss is an
 * offset, a lag or a gain.
 */
async function renderResiduals(box, v, { load, motors, cleanups }) {
  const fetchData = async ({ fromS, toS, signal: s }) => {
    const body = await load({ fromS, toS, signal: s });
    const ys = motors.map((m) => {
      const [measured, simulated] = overlayColumns(m).map((c) => body.data[c] || []);
      return residuals(measured, simulated);
    });
    return { x: body.data.t_s || [], ys, totalSamples: body.total_samples ?? body.samples };
  };
  box.append(h('h2', { text: 'Residual: measured − simulated current' }));
  try {
    const plot = await timePlot(box, {
      title: 'Residual per motor', yLabel: 'measured − simulated [A]', labels: motors.map((m) => (m === 'total' ? 'total' : m)),
      fetchData, height: 240, id: 'residual-plot', group: `validation-${v.id}`,
    });
    cleanups.push(() => plot.destroy());
  } catch (err) {
    if (err.name === 'AbortError') throw err;
    box.append(errorState(`Could not draw the residual: ${err.message}`));
  }
}

/**
 * Measured against simulated current, one point per shown sample, every motor in its
 * colour, on equal axes with the y = x line (perfect agreement). Pearson r per motor is
 * the validation's (all aligned samples, MODEL.md 7); a total-only log's r is computed
 * here from the points drawn and says so. `body` is the answer the overlays draw, of the
 * time window `[from, to]` (s); a zoomed scatter also gives r of the points it shows.
 */
function scatterPlot(v, body, motors, { window: [from, to], zoomed }) {
  const NS = 'http://www.w3.org/2000/svg';
  const svg = (tag, attrs = {}) => {
    const el = document.createElementNS(NS, tag);
    for (const [k, val] of Object.entries(attrs)) if (val != null) el.setAttribute(k, String(val));
    return el;
  };
  const pairs = motors.map((m) => overlayColumns(m).map((c) => body.data[c] || []));
  const [lo, hi] = scatterRange(pairs.flat());
  const size = 360; const left = 56; const bottom = 40; const top = 10; const right = 10;
  const span = size - left - right;
  const px = (x) => left + ((x - lo) / (hi - lo)) * span;
  const py = (y) => top + span - ((y - lo) / (hi - lo)) * span;
  const root = svg('svg', { viewBox: `0 0 ${size} ${span + top + bottom}`, role: 'img', class: 'scatter', 'aria-labelledby': 'scatter-title', 'data-lo': lo, 'data-hi': hi });
  root.append(svg('rect', { x: left, y: top, width: span, height: span, fill: '#fff', stroke: '#999' }));
  // Ticks: five per axis, the same on both.
  for (let k = 0; k <= 4; k++) {
    const val = lo + ((hi - lo) * k) / 4;
    root.append(svg('line', { x1: px(val), y1: top, x2: px(val), y2: top + span, stroke: '#e4e4e4' }));
    root.append(svg('line', { x1: left, y1: py(val), x2: left + span, y2: py(val), stroke: '#e4e4e4' }));
    const tx = svg('text', { x: px(val), y: top + span + 14, 'text-anchor': 'middle', 'font-size': 10 }); tx.textContent = val.toFixed(2);
    const ty = svg('text', { x: left - 4, y: py(val) + 3, 'text-anchor': 'end', 'font-size': 10 }); ty.textContent = val.toFixed(2);
    root.append(tx, ty);
  }
  const xl = svg('text', { x: left + span / 2, y: top + span + 32, 'text-anchor': 'middle', 'font-size': 11 }); xl.textContent = 'simulated current [A]';
  const yl = svg('text', { x: 12, y: top + span / 2, 'text-anchor': 'middle', 'font-size': 11, transform: `rotate(-90 12 ${top + span / 2})` }); yl.textContent = 'measured current [A]';
  root.append(xl, yl);
  const legend = h('ul', { class: 'scatter-legend', id: 'scatter-r' });
  pairs.forEach(([measured, simulated], k) => {
    const motor = motors[k];
    const g = svg('g', { 'data-motor': motor, fill: PALETTE[k % PALETTE.length], 'fill-opacity': 0.55 });
    for (const i of evenIndices(Math.min(measured.length, simulated.length), 800)) {
      if (!Number.isFinite(measured[i]) || !Number.isFinite(simulated[i])) continue;
      g.append(svg('circle', { cx: px(simulated[i]).toFixed(1), cy: py(measured[i]).toFixed(1), r: 1.6 }));
    }
    root.append(g);
    const stored = v.motors?.find((m) => m.motor === motor);
    const r = stored ? stored.pearson : pearson(simulated, measured);
    const n = Math.min(measured.length, simulated.length);
    const how = stored ? 'all aligned samples' : `the ${n.toLocaleString()} points drawn`;
    // Zoomed: also r of this window's points (a stored r covers every aligned sample).
    const here = zoomed && stored ? pearson(simulated, measured) : null;
    legend.append(h('li', { dataset: { motor, r: r == null ? '' : String(r), windowR: here == null ? '' : String(here) } },
      h('span', { class: 'swatch', style: { background: PALETTE[k % PALETTE.length] } }), ` ${motor}: r = ${fixed(r, DECIMALS.pearson)} (${how})`,
      zoomed && stored ? `; ${fixed(here, DECIMALS.pearson)} in this window (${n.toLocaleString()} points)` : ''));
  });
  root.append(svg('line', { id: 'scatter-identity', x1: px(lo), y1: py(lo), x2: px(hi), y2: py(hi), stroke: '#000', 'stroke-width': 1.2, 'stroke-dasharray': DASHES[1].join(' ') }));
  const title = `Measured vs simulated current${zoomed ? `, ${fixed(from, DECIMALS.s)}–${fixed(to, DECIMALS.s)} s` : ''} (dashed: y = x, perfect agreement)`;
  // `data-from`/`data-to`: the window shown, as the time plots of the page say theirs.
  return h('figure', { class: 'plot scatter-figure', id: 'scatter-plot', dataset: { from: String(from), to: String(to) } },
    h('figcaption', {}, h('span', { class: 'plot-title', id: 'scatter-title', text: title })),
    h('div', { class: 'scatter-body' }, root, legend));
}

/** What a validation compared, in words: its run's scenario (or robot) and its log's name. */
async function rowName(validationId) {
  try {
    const v = await get(`/api/validations/${encodeURIComponent(validationId)}`);
    const [run, log] = await Promise.all([
      get(`/api/runs/${encodeURIComponent(v.run_id)}`).catch(() => null),
      get(`/api/experiments/${encodeURIComponent(v.experiment_id)}`).catch(() => null),
    ]);
    const what = run ? (run.scenario || run.request?.robot?.name || shortId(v.run_id)) : `run ${shortId(v.run_id)} (deleted)`;
    return log?.name ? `${what} · log “${log.name}”` : what;
  } catch {
    return '—';
  }
}

/** Paper C Table 7 from two or more validations (the stored ones, or pasted ids). */
async function renderArchitectures(main, { current, signal }) {
  // The stored validations, newest first; then any of this tab's the list does not show.
  let ids = [];
  try {
    const page = await get('/api/validations?limit=50', { signal });
    for (const v of page.items) {
      ids = addId(ids, v.id);
      if (!sessionStorage.getItem(`${SESSION_KEY}.${v.id}`)) {
        sessionStorage.setItem(`${SESSION_KEY}.${v.id}`, `${v.architecture || ''} · ${shortId(v.experiment_id)}`);
      }
    }
  } catch (err) {
    if (err.name === 'AbortError') throw err;
  }
  for (const id of sessionIds()) ids = addId(ids, id);
  const section = h('section', { id: 'architectures', 'aria-labelledby': 'arch-title' },
    h('h2', { id: 'arch-title', text: 'Architectures: measured vs simulated power (paper C Table 7)' }),
    h('p', { class: 'hint', text: 'Pick two or more stored validations, or paste ids. The first one is the baseline of the reductions.' }));
  const form = h('form', { id: 'arch-form', novalidate: true });
  const checks = ids.map((id) => {
    const box = h('input', { type: 'checkbox', value: id, id: `arch-${id}`, checked: id === current || ids.length <= 2 });
    const label = sessionStorage.getItem(`${SESSION_KEY}.${id}`) || '';
    return h('div', { class: 'field checkbox' }, h('label', { for: box.id }, box, ` ${shortId(id)}`, label ? h('span', { class: 'muted' }, ` ${label}`) : null));
  });
  const pasted = h('input', { type: 'text', id: 'arch-ids', name: 'validations', 'data-path': 'validations', placeholder: 'id, id, …', size: 60 });
  // The baseline of the reductions: the user's choice (the report takes its first row).
  const baseline = h('select', { id: 'arch-baseline', name: 'baseline' },
    h('option', { value: '' }, 'the first one chosen'),
    ids.map((id) => h('option', { value: id }, `${shortId(id)} ${sessionStorage.getItem(`${SESSION_KEY}.${id}`) || ''}`.trim())));
  const build = h('button', { type: 'submit', class: 'primary', id: 'build-architectures' }, 'Build the table');
  const out = h('div', { id: 'architectures-result', 'aria-live': 'polite' });
  form.append(
    checks.length ? h('fieldset', {}, h('legend', { text: 'Stored validations' }), checks) : h('p', { class: 'muted', text: 'No validations stored yet.' }),
    field('More validation ids (comma separated)', pasted),
    field('Baseline of the reductions', baseline),
    h('div', { class: 'actions' }, build));
  section.append(form, out);
  main.append(section);
  form.addEventListener('submit', async (e) => {
    e.preventDefault();
    clearFieldErrors(form);
    let chosen = [...form.querySelectorAll('input[type=checkbox]:checked')].map((b) => b.value);
    for (const id of parseIds(pasted.value)) chosen = addId(chosen, id);
    if (baseline.value) chosen = [baseline.value, ...chosen.filter((id) => id !== baseline.value)];
    if (chosen.length < 2) {
      showFieldErrors(form, { message: 'Choose or paste two or more validations.', details: { path: 'validations' } });
      return;
    }
    out.replaceChildren(h('p', { class: 'loading', text: 'Building…' }));
    let report;
    try {
      report = await get(`/api/reports/architectures?validations=${chosen.map(encodeURIComponent).join(',')}`);
    } catch (err) {
      out.replaceChildren(errorState(`Could not build the table: ${err.message}`));
      return;
    }
    for (const id of parseIds(pasted.value)) remember(id);
    const rows = architectureRows(report);
    // Each row named by what was validated: the run's scenario or robot (its run may be gone).
    const names = await Promise.all(rows.map((r) => rowName(r.validation_id)));
    out.replaceChildren(...[
      h('div', { class: 'table-scroll' }, h('table', { class: 'data', id: 'architectures-table' },
        h('caption', { text: `Total power per architecture; reductions against ${rows[0]?.architecture || 'the first'} (${shortId(report.baseline_validation_id || rows[0]?.validation_id || '')})` }),
        h('thead', {}, h('tr', {}, ['Architecture', 'Robot / scenario', 'Validation', 'Measured [W]', 'Simulated [W]', 'Deviation [%]', 'Reduction, measured [%]', 'Reduction, simulated [%]'].map((t, k) =>
          h('th', { scope: 'col', class: k < 3 ? 'left' : null }, t)))),
        h('tbody', {}, rows.map((r, k) => h('tr', { dataset: { validationId: r.validation_id } },
          h('th', { scope: 'row', class: 'left', dataset: { col: 'architecture' } }, r.architecture || '—'),
          h('td', { class: 'left wrap', dataset: { col: 'name' } }, names[k]),
          h('td', { class: 'left' }, h('a', { href: `#/validations/${r.validation_id}` }, shortId(r.validation_id))),
          h('td', { dataset: { col: 'measured_w' } }, fixed(r.measured_w, DECIMALS.w)),
          h('td', { dataset: { col: 'simulated_w' } }, fixed(r.simulated_w, DECIMALS.w)),
          h('td', { dataset: { col: 'deviation_pct' } }, fixed(r.deviation_pct, DECIMALS.pct)),
          h('td', { dataset: { col: 'reduction_measured_pct' } }, r.reduction_measured_pct == null ? 'baseline' : fixed(r.reduction_measured_pct, DECIMALS.pct)),
          h('td', { dataset: { col: 'reduction_simulated_pct' } }, r.reduction_simulated_pct == null ? 'baseline' : fixed(r.reduction_simulated_pct, DECIMALS.pct))))))),
      report.reduction_pct ? h('p', { id: 'architectures-reduction' }, `Reduction of the last against the first: measured ${fixed(report.reduction_pct.measured, DECIMALS.pct)} %, simulated ${fixed(report.reduction_pct.simulated, DECIMALS.pct)} %.`) : null].filter(Boolean));
  });
}
