// Calibration (MODEL.md 10, issue 14): `#/calibrations` chooses the cases (a stored log
// or published per-motor means, a robot, a path), ticks the parameters with their bounds,
// and launches `POST /api/calibrations`; `#/calibrations/ID` follows the fit (cost per
// iteration over SSE, Cancel), then shows the values ± standard error with their 95 %
// intervals, the warnings, the correlation matrix as a heat map, each case's metrics
// before and after, overlays of measured and simulated current (and the residual) per
// motor, and "Use these parameters", which runs the fitted robot.
import { ApiError, del, get, pollUntil, post } from '../lib/api.js';
import { clearFieldErrors, docLink, emptyState, errorState, field, h, pageHeader, showFieldErrors } from '../lib/dom.js';
import { formatNumber, formatTimestamp, shortId } from '../lib/format.js';
import { PALETTE, timePlot, uPlotReady } from '../lib/plot.js';
import { windowQuery } from '../lib/series.js';
import { mergeSeries } from '../lib/comparisonplot.js';
import { overlayColumns, overlayMotors } from '../lib/validation.js';
import {
  PARAMETERS, belongsText, buildRequest, defaultStart, heatColour, heatText, isRobotPath, labelOf, parameterNames, runBodyFor, startRobot, unitOf, verdictOf,
} from '../lib/calibration.js';

export const name = 'calibration';

const FINAL = ['done', 'failed', 'cancelled'];
const RUN_FINAL = ['done', 'failed', 'cancelled'];

export default async function render(main, { params, signal }) {
  const [id] = params;
  const cleanups = [];
  if (id) {
    main.append(pageHeader(`Calibration ${shortId(id)}`, h('a', { class: 'button', href: '#/calibrations' }, 'New calibration')));
    await renderCalibration(main, id, { signal, cleanups });
  } else {
    main.append(pageHeader('Calibrate: fit the model to what a robot drew'),
      h('p', { class: 'hint' }, 'Levenberg–Marquardt on the ticked parameters within their bounds; uncertainties from the Jacobian at the optimum (', docLink('calibration', 'how the fit works'), ').'));
    await renderForm(main, { signal });
  }
  const list = h('section', { id: 'cal-list', 'aria-labelledby': 'cal-list-title' });
  main.append(list);
  const refreshList = () => renderList(list, { current: id, signal }).catch((err) => {
    if (err.name !== 'AbortError') list.replaceChildren(errorState(`Could not list the calibrations: ${err.message}`));
  });
  listRefreshers.add(refreshList);
  cleanups.push(() => listRefreshers.delete(refreshList));
  await refreshList();
  return () => { for (const c of cleanups) c(); };
}

/** The list's redraw, called when a followed calibration ends (its status changes). */
const listRefreshers = new Set();

// ---------------------------------------------------------------------------------------
// The form

async function renderForm(main, { signal }) {
  let scenarios;
  let experiments;
  let runs;
  try {
    [scenarios, experiments, runs] = await Promise.all([
      get('/api/scenarios', { signal }),
      get('/api/experiments?limit=200', { signal }),
      get('/api/runs?status=done&limit=100', { signal }),
    ]);
  } catch (err) {
    if (err.name === 'AbortError') throw err;
    main.append(errorState(`Could not load the scenarios, logs and runs: ${err.message}`));
    return;
  }
  const scenarioByName = new Map(scenarios.map((s) => [s.name, s]));
  const runById = new Map(runs.items.map((r) => [r.id, r]));

  /** The robot document a robot choice stands for (`scenario:NAME` or `run:ID`). */
  const robotOf = (choice) => {
    const [kind, ref] = splitChoice(choice);
    if (kind === 'scenario') return scenarioByName.get(ref)?.robot;
    if (kind === 'run') return runById.get(ref)?.request?.robot;
    return undefined;
  };

  const casesBox = h('div', { id: 'cal-cases' });
  const addCase = h('button', { type: 'button', id: 'cal-add-case' }, 'Add a case');
  const cases = [];

  function makeCase(initial = {}) {
    const k = cases.length;
    const source = h('select', { id: `case-${k}-source`, class: 'case-source' },
      h('option', { value: 'log' }, 'a stored measured log'),
      h('option', { value: 'measured' }, 'published per-motor means'));
    const experiment = h('select', { id: `case-${k}-experiment`, class: 'case-experiment' },
      experiments.items.length ? experiments.items.map((e) => h('option', { value: e.id }, `${e.name} · ${Number(e.samples).toLocaleString()} samples · ${shortId(e.id)}`))
        : h('option', { value: '' }, 'no stored log yet: add one on the Experiments page'));
    const means = h('input', { type: 'text', id: `case-${k}-means`, class: 'case-means', placeholder: 'e.g. 0.58, 0.50, 0.48, 0.60', size: 28 });
    const uncertainty = h('input', { type: 'number', id: `case-${k}-uncertainty`, class: 'case-uncertainty', step: 'any', min: 0, value: '0.02' });
    const robot = h('select', { id: `case-${k}-robot`, class: 'case-robot' },
      h('optgroup', { label: 'Bundled scenarios (robot, path, model, friction)' }, scenarios.map((s) => h('option', { value: `scenario:${s.name}` }, s.name))),
      runs.items.length ? h('optgroup', { label: 'The robot of a finished run' }, runs.items.map((r) => h('option', { value: `run:${r.id}` },
        `${r.scenario || r.label || 'inline robot'} · run ${shortId(r.id)}`))) : null);
    const trajectory = h('select', { id: `case-${k}-trajectory`, class: 'case-trajectory' },
      h('option', { value: '' }, 'the robot’s own (its scenario’s or run’s path)'),
      h('optgroup', { label: 'A bundled scenario’s path' }, scenarios.map((s) => h('option', { value: `scenario:${s.name}` }, s.name))),
      h('option', { value: 'from_experiment' }, 'from the log'));
    const sampleHz = h('input', { type: 'number', id: `case-${k}-sample-hz`, class: 'case-sample-hz', step: 'any', min: 0, placeholder: 'the scenario’s or the log’s' });
    const holdout = h('input', { type: 'checkbox', id: `case-${k}-holdout`, class: 'case-holdout' });
    const remove = h('button', { type: 'button', class: 'danger', title: 'Remove this case' }, 'Remove');
    const logFields = h('div', { class: 'grid case-log' }, field('Measured log', experiment));
    const meansFields = h('div', { class: 'grid case-means-fields', hidden: true },
      field('Mean |I| per motor (M1, M2, …)', means, { unit: 'A', hint: 'as papers publish them (paper C Tables 5–6)' }),
      field('Uncertainty of each mean', uncertainty, { unit: 'A' }));
    const box = h('fieldset', { class: 'cal-case' }, h('legend', {}, `Case ${k + 1}`),
      h('div', { class: 'grid' }, field('Measured data', source), field('Robot', robot), field('Path', trajectory),
        field('Sample rate', sampleHz, { unit: 'Hz', hint: 'of the simulation; blank: the scenario’s (a log: its own)' })),
      logFields, meansFields,
      h('label', { for: holdout.id, class: 'inline' }, holdout, ' Hold out: predict this case with the fitted values, do not fit it'),
      h('div', { class: 'actions' }, remove));
    const entry = { box, source, experiment, means, uncertainty, robot, trajectory, sampleHz, holdout };
    source.addEventListener('change', () => {
      logFields.hidden = source.value !== 'log';
      meansFields.hidden = source.value !== 'measured';
      trajectory.querySelector('option[value="from_experiment"]').disabled = source.value !== 'log';
      if (source.value !== 'log' && trajectory.value === 'from_experiment') trajectory.value = '';
      suggestObjective();
    });
    robot.addEventListener('change', () => refreshStarts());
    remove.addEventListener('click', () => {
      cases.splice(cases.indexOf(entry), 1);
      box.remove();
      renumber();
      suggestObjective();
      refreshStarts();
    });
    if (initial.source) source.value = initial.source;
    if (initial.robot) robot.value = initial.robot;
    cases.push(entry);
    casesBox.append(box);
    source.dispatchEvent(new Event('change'));
    renumber();
    return entry;
  }

  /** Legends and `data-path`s follow the cases' order (server errors name `cases[i]…`). */
  function renumber() {
    cases.forEach((c, i) => {
      c.box.querySelector('legend').textContent = `Case ${i + 1}`;
      c.box.dataset.path = `cases[${i}]`;
      c.experiment.dataset.path = `cases[${i}].experiment_id`;
      c.means.dataset.path = `cases[${i}].measured.mean_abs_current_a`;
      c.uncertainty.dataset.path = `cases[${i}].measured.uncertainty_a`;
      c.robot.dataset.path = `cases[${i}].robot`;
      c.trajectory.dataset.path = `cases[${i}].trajectory`;
      c.sampleHz.dataset.path = `cases[${i}].sample_hz`;
      c.holdout.dataset.path = `cases[${i}].holdout`;
      c.box.querySelector('button.danger').hidden = cases.length < 2;
    });
  }

  // Parameters: one row per offered path, plus one free path.
  const paramRows = PARAMETERS.map((p) => parameterRow(p));
  const custom = parameterRow({ path: '', label: 'Another number of the robot document', unit: '', min: 0, max: 1, custom: true });
  paramRows.push(custom);

  function parameterRow(p) {
    const slug = p.custom ? 'custom' : p.path.replace(/[^a-z0-9]+/gi, '-');
    const tick = h('input', { type: 'checkbox', id: `param-${slug}`, class: 'param-tick', value: p.path });
    const path = p.custom ? h('input', { type: 'text', id: 'param-custom-path', 'aria-label': 'path of the custom parameter in the robot document', placeholder: 'e.g. mass_kg or motor.gear_efficiency', size: 26 }) : null;
    const min = h('input', { type: 'number', step: 'any', id: `param-${slug}-min`, class: 'param-min', value: String(p.min) });
    const max = h('input', { type: 'number', step: 'any', id: `param-${slug}-max`, class: 'param-max', value: String(p.max) });
    const start = h('input', { type: 'number', step: 'any', id: `param-${slug}-start`, class: 'param-start' });
    // What one value is shared by (MODEL.md 10): by default the thing the parameter
    // belongs to, so two robots on one floor share μr and each wheel type has its μroller.
    const shared = h('select', { id: `param-${slug}-shared`, class: 'param-shared' },
      h('option', { value: 'default' }, `its ${ownerOf(p.path)}`),
      h('option', { value: 'shared' }, 'one value for every case'),
      h('option', { value: 'case' }, 'one value per case'));
    const priorMean = h('input', { type: 'number', step: 'any', id: `param-${slug}-prior-mean`, class: 'param-prior-mean', placeholder: 'none' });
    const priorSd = h('input', { type: 'number', step: 'any', min: 0, id: `param-${slug}-prior-sd`, class: 'param-prior-sd', placeholder: '±' });
    const unit = p.unit && p.unit !== '–' ? ` [${p.unit}]` : p.unit === '–' ? ' [–]' : '';
    const label = (what) => `${p.custom ? 'custom parameter' : p.label}: ${what}${unit}`;
    const row = h('tr', { dataset: { param: p.custom ? 'custom' : p.path } },
      h('th', { scope: 'row', class: 'left' }, h('label', { for: tick.id }, tick, ` ${p.label}${unit}`), p.custom ? h('div', {}, path) : h('div', { class: 'hint', text: p.path })),
      h('td', {}, labelled(label('min'), min)), h('td', {}, labelled(label('max'), max)), h('td', {}, labelled(label('start'), start)),
      h('td', {}, labelled(label('one value per'), shared)),
      h('td', {}, h('div', { class: 'prior-pair' }, labelled(label('prior mean'), priorMean), labelled(label('prior standard deviation'), priorSd))));
    const entry = { p, row, tick, path, min, max, start, shared, priorMean, priorSd, touched: false };
    start.addEventListener('input', () => { entry.touched = true; });
    const enable = () => { for (const el of [min, max, start, shared, priorMean, priorSd]) el.disabled = !tick.checked; };
    tick.addEventListener('change', enable);
    enable();
    return entry;
  }

  /** Start values: the first case's robot's own value when inside the bounds (until edited). */
  function refreshStarts() {
    const robot = cases.length ? robotOf(cases[0].robot.value) : undefined;
    for (const r of paramRows) {
      if (r.touched) continue;
      const path = r.p.custom ? r.path.value.trim() : r.p.path;
      const min = Number(r.min.value);
      const max = Number(r.max.value);
      if (!path || !Number.isFinite(min) || !Number.isFinite(max) || !(max > min)) continue;
      const v = isRobotPath(path) ? defaultStart(robot, path, min, max) : (path === 'lag_s' ? 0 : (min + max) / 2);
      r.start.value = String(+v.toPrecision(6));
    }
  }
  for (const r of paramRows) {
    r.min.addEventListener('change', refreshStarts);
    r.max.addEventListener('change', refreshStarts);
  }
  custom.path.addEventListener('change', refreshStarts);

  const objective = h('select', { id: 'cal-objective', 'data-path': 'objective' },
    h('option', { value: 'waveform' }, 'waveform: least squares on the aligned samples'),
    h('option', { value: 'means' }, 'means: per-motor mean |I| (paper C Tables 5–6)'),
    h('option', { value: 'both' }, 'both, weighted'));
  let objectiveTouched = false;
  objective.addEventListener('change', () => { objectiveTouched = true; weights.hidden = objective.value !== 'both'; });
  const weightWaveform = h('input', { type: 'number', id: 'cal-weight-waveform', step: 'any', min: 0, value: '1', 'data-path': 'objective.waveform' });
  const weightMeans = h('input', { type: 'number', id: 'cal-weight-means', step: 'any', min: 0, value: '1', 'data-path': 'objective.means' });
  const weights = h('div', { class: 'grid', hidden: true }, field('Weight of the waveform residuals', weightWaveform, { unit: '–' }), field('Weight of the means', weightMeans, { unit: '–' }));
  function suggestObjective() {
    if (objectiveTouched) return;
    objective.value = cases.length && cases.every((c) => c.source.value === 'measured') ? 'means' : 'waveform';
  }
  const model = h('select', { id: 'cal-model', 'data-path': 'model' },
    h('option', { value: 'quasi_static' }, 'quasi-static (the papers’ method, fast)'),
    h('option', { value: 'dynamic' }, 'dynamic (motors and control in time, slower)'),
    h('option', { value: '' }, 'each case’s scenario’s'));
  const friction = h('select', { id: 'cal-friction', 'data-path': 'friction' },
    h('option', { value: 'contact' }, 'contact (one law for every architecture)'),
    h('option', { value: 'seed' }, 'seed (the papers’ table; omni falls back to contact)'),
    h('option', { value: '' }, 'each case’s scenario’s'));
  const maxLag = h('input', { type: 'number', id: 'cal-max-lag', step: 'any', min: 0, value: '0.5', 'data-path': 'options.validation.max_lag_s' });
  const maxIterations = h('input', { type: 'number', id: 'cal-max-iterations', step: 1, min: 1, value: '100', 'data-path': 'options.max_iterations' });
  const label = h('input', { type: 'text', id: 'cal-label', 'data-path': 'label', placeholder: 'optional' });
  const tieKe = h('input', { type: 'checkbox', id: 'cal-tie-ke', checked: true, 'data-path': 'ties' });
  const submit = h('button', { type: 'submit', class: 'primary', id: 'cal-launch' }, 'Launch the calibration');
  const status = h('div', { id: 'cal-form-status', 'aria-live': 'polite' });
  const paramTable = h('table', { class: 'data param-table', id: 'cal-parameters-form', 'data-path': 'parameters' },
    h('caption', {}, 'Tick the parameters to fit; the start value defaults to the first robot’s own.'),
    h('thead', {}, h('tr', {}, ['Parameter [unit]', 'Minimum', 'Maximum', 'Start', 'One value per', 'Prior: mean ± sd'].map((t, k) => h('th', { scope: 'col', class: k === 0 ? 'left' : null }, t)))),
    h('tbody', {}, paramRows.map((r) => r.row)));
  const form = h('form', { id: 'calibration-form', novalidate: true },
    h('h2', {}, 'Cases'), h('p', { class: 'hint', text: 'Each case is one robot on one path with what was measured. Several cases share the ticked parameters (the same floor under two robots) unless a parameter is per case.' }),
    casesBox, h('div', { class: 'actions', 'data-path': 'cases' }, addCase),
    h('h2', {}, 'Parameters'), h('div', { class: 'table-scroll' }, paramTable),
    h('h2', {}, 'Fit'),
    h('div', { class: 'grid' },
      field('Objective', objective), field('Model', model), field('Friction law', friction),
      field('Maximum lag of a log', maxLag, { unit: 's', hint: 'searched at the start values; 0 = none' }),
      field('Maximum iterations', maxIterations, { unit: '–' }), field('Label', label)),
    h('label', { for: tieKe.id, class: 'inline' }, tieKe, ' Ke follows a fitted Kt (in SI they are one constant)'),
    weights,
    h('div', { class: 'actions' }, submit), status);
  main.append(form);

  addCase.addEventListener('click', () => { makeCase({ source: experiments.items.length ? 'log' : 'measured' }); refreshStarts(); });
  makeCase({ source: experiments.items.length ? 'log' : 'measured', robot: experiments.items[0]?.scenario ? `scenario:${experiments.items[0].scenario}` : undefined });
  refreshStarts();

  form.addEventListener('submit', async (e) => {
    e.preventDefault();
    clearFieldErrors(form);
    // The ticked rows, in order, name `parameters[i]`.
    const ticked = paramRows.filter((r) => r.tick.checked);
    for (const r of paramRows) for (const el of [r.tick, r.min, r.max, r.start, r.shared, r.path].filter(Boolean)) delete el.dataset.path;
    ticked.forEach((r, i) => {
      (r.path || r.tick).dataset.path = `parameters[${i}].path`;
      r.tick.dataset.path = r.path ? `parameters[${i}]` : `parameters[${i}].path`;
      r.min.dataset.path = `parameters[${i}].min`;
      r.max.dataset.path = `parameters[${i}].max`;
      r.start.dataset.path = `parameters[${i}].start`;
      r.shared.dataset.path = `parameters[${i}].shared`;
      r.priorMean.dataset.path = `parameters[${i}].prior.mean`;
      r.priorSd.dataset.path = `parameters[${i}].prior.sd`;
    });
    const fitsKt = ticked.some((r) => (r.path ? r.path.value.trim() : r.p.path) === 'motor.kt_nm_per_a');
    const fitsKe = ticked.some((r) => (r.path ? r.path.value.trim() : r.p.path) === 'motor.ke_v_s_per_rad');
    const { body, errors } = buildRequest({
      cases: cases.map((c) => {
        const [kind, ref] = splitChoice(c.robot.value);
        const run = kind === 'run' ? runById.get(ref) : null;
        let trajectory;
        if (c.trajectory.value === 'from_experiment') trajectory = 'from_experiment';
        else if (c.trajectory.value) trajectory = splitChoice(c.trajectory.value)[1];
        else if (run) trajectory = run.request.trajectory;
        return {
          source: c.source.value, experimentId: c.experiment.value, means: c.means.value, uncertainty: c.uncertainty.value,
          robot: run ? run.request.robot : ref, trajectory, sampleHz: c.sampleHz.value, holdout: c.holdout.checked,
        };
      }),
      parameters: ticked.map((r) => ({
        path: r.path ? r.path.value.trim() : r.p.path, min: r.min.value, max: r.max.value, start: r.start.value,
        across: r.shared.value, priorMean: r.priorMean.value, priorSd: r.priorSd.value,
      })),
      ties: tieKe.checked && fitsKt && !fitsKe ? ['motor.ke_v_s_per_rad = motor.kt_nm_per_a'] : [],
      objective: objective.value, weights: { waveform: weightWaveform.value, means: weightMeans.value },
      model: model.value, friction: friction.value, maxLagS: maxLag.value, maxIterations: maxIterations.value, label: label.value.trim(),
    });
    if (ticked.some((r) => r.path && !r.path.value.trim())) errors.push({ path: `parameters[${ticked.findIndex((r) => r.path)}].path`, message: 'give the path of a number of the robot document' });
    if (errors.length) {
      showFieldErrors(form, { message: errors[0].message, details: { errors } });
      return;
    }
    submit.disabled = true;
    status.replaceChildren(h('p', { class: 'loading', text: 'Submitting…' }));
    try {
      const created = await post('/api/calibrations', body);
      location.hash = `#/calibrations/${created.id}`;
    } catch (err) {
      submit.disabled = false;
      status.replaceChildren();
      if (err instanceof ApiError) showFieldErrors(form, err);
      else status.append(errorState(err.message));
    }
  });
}

/** What a parameter belongs to by default, in the form's words (MODEL.md 10). */
function ownerOf(path) {
  if (path === 'lag_s' || /^offset\./.test(path)) return 'log (per case)';
  if (path === 'friction.mu_roller' || path === 'friction.viscous_nm_s_per_rad') return 'wheel type';
  if (/^friction\./.test(path)) return 'floor';
  if (/^motor\./.test(path)) return 'motor';
  return 'robot';
}

function labelled(text, control) {
  control.setAttribute('aria-label', text);
  return h('div', { class: 'control' }, control);
}

function splitChoice(value) {
  const s = String(value || '');
  const at = s.indexOf(':');
  return at < 0 ? [s, ''] : [s.slice(0, at), s.slice(at + 1)];
}

// ---------------------------------------------------------------------------------------
// One calibration

async function renderCalibration(main, id, { signal, cleanups }) {
  const url = `/api/calibrations/${encodeURIComponent(id)}`;
  let cal;
  try {
    cal = await get(url, { signal });
  } catch (err) {
    if (err.name === 'AbortError') throw err;
    main.append(errorState(err.status === 404 ? `There is no calibration ${id}.` : `Could not load the calibration: ${err.message}`,
      h('a', { href: '#/calibrations' }, 'Start a calibration')));
    return;
  }
  const badge = h('span', { class: `status status-${cal.status}`, id: 'cal-status', text: cal.status });
  main.append(h('p', { class: 'muted' }, badge, ` · created ${formatTimestamp(cal.created_at)}`, cal.label ? ` · ${cal.label}` : '',
    ` · ${(cal.request?.cases || []).length} case(s), ${(cal.request?.parameters || []).length} parameter(s)`));
  const live = h('section', { id: 'cal-live', 'aria-labelledby': 'cal-live-title' });
  const result = h('section', { id: 'cal-result' });
  main.append(live, result);

  const setBadge = (status) => {
    badge.textContent = status;
    badge.className = `status status-${status}`;
  };

  if (FINAL.includes(cal.status)) {
    live.append(costSummary(cal));
    await drawResult(result, cal, { signal, cleanups });
    return;
  }
  // Live: the cost per iteration, the progress line and Cancel.
  const line = h('p', { id: 'cal-progress', 'aria-live': 'polite' }, 'Waiting for the first iteration…');
  const cancel = h('button', { type: 'button', class: 'danger', id: 'cal-cancel' }, 'Cancel');
  const plotBox = h('div', { id: 'cost-plot', class: 'plot-area' });
  live.append(h('h2', { id: 'cal-live-title' }, 'Cost as the fit goes'), h('div', { class: 'actions' }, line, cancel), plotBox);
  const costPlot = makeCostPlot(plotBox);
  cleanups.push(() => costPlot.destroy());
  if (cal.progress) costPlot.add(cal.progress.iteration, cal.progress.cost);
  cancel.addEventListener('click', async () => {
    cancel.disabled = true;
    try {
      await post(`${url}/cancel`, {});
      line.textContent = 'Cancelling: the fit stops at its next model evaluation…';
    } catch (err) {
      cancel.disabled = false;
      line.textContent = `Could not cancel: ${err.message}`;
    }
  });
  // Followed in the background: the page is ready with the live section drawn.
  new Promise((resolve) => {
    const source = new EventSource(`${url}/events`);
    let finished = false;
    const finish = async (data) => {
      if (finished) return;
      finished = true;
      source.close();
      let final = data;
      if (!final || !FINAL.includes(final.status)) final = await pollUntil(url, (c) => FINAL.includes(c.status), { signal }).catch(() => null);
      if (!final || signal.aborted) { resolve(); return; }
      cal = final;
      setBadge(cal.status);
      cancel.remove();
      line.textContent = progressText(cal.progress, cal.status);
      live.append(costSummary(cal));
      for (const refresh of listRefreshers) refresh();
      await drawResult(result, cal, { signal, cleanups }).catch((err) => {
        if (err.name !== 'AbortError') result.append(errorState(`Could not draw the result: ${err.message}`));
      });
      resolve();
    };
    source.addEventListener('progress', (event) => {
      let data;
      try { data = JSON.parse(event.data); } catch { return; }
      setBadge('running');
      line.textContent = progressText(data, 'running');
      if (Number.isFinite(data.iteration) && Number.isFinite(data.cost)) costPlot.add(data.iteration, data.cost);
    });
    for (const kind of FINAL) {
      source.addEventListener(kind, (event) => {
        let data = null;
        try { data = JSON.parse(event.data); } catch { /* poll instead */ }
        finish(data);
      });
    }
    source.onerror = () => { if (source.readyState === EventSource.CLOSED) finish(null); };
    cleanups.push(() => { source.close(); resolve(); });
    signal.addEventListener('abort', () => { source.close(); resolve(); });
  });
}

function progressText(p, status) {
  if (!p || p.iteration == null) return status === 'running' ? 'Running: waiting for the first iteration…' : `Status: ${status}.`;
  const head = status === 'done' ? 'Done' : status === 'cancelled' ? 'Cancelled' : status === 'failed' ? 'Failed' : 'Running';
  return `${head}: iteration ${p.iteration} · cost Σr² ${formatNumber(p.cost, 4)} · ${p.evaluations ?? '—'} model evaluations`;
}

/** A uPlot of the cost (log scale) against the iteration; `add(i, cost)` appends a point. */
function makeCostPlot(box) {
  const xs = [];
  const ys = [];
  let plot = null;
  const width = () => Math.max(320, Math.floor(box.getBoundingClientRect().width || 640));
  const draw = () => {
    if (!window.uPlot) { uPlotReady().then(draw, () => {}); return; }
    if (!plot) {
      plot = new window.uPlot({
        width: width(), height: 220,
        scales: { x: { time: false }, y: { distr: 3 } },
        axes: [{ label: 'iteration [–]', stroke: '#333', grid: { stroke: '#e4e4e4' } }, { label: 'cost Σr² [–]', stroke: '#333', grid: { stroke: '#e4e4e4' }, size: 70 }],
        series: [{ label: 'iteration' }, { label: 'cost Σr²', stroke: PALETTE[0], width: 2, points: { show: true } }],
      }, [xs, ys], box);
    } else {
      plot.setData([xs, ys]);
    }
    box.dataset.points = String(xs.length);
  };
  const resize = new ResizeObserver(() => { if (plot) plot.setSize({ width: width(), height: 220 }); });
  resize.observe(box);
  return {
    add(iteration, cost) {
      const y = Math.max(cost, 1e-300);
      const at = xs.indexOf(iteration);
      if (at >= 0) ys[at] = Math.min(ys[at], y);
      else { xs.push(iteration); ys.push(y); }
      draw();
    },
    destroy() { resize.disconnect(); if (plot) plot.destroy(); },
  };
}

function costSummary(cal) {
  if (cal.status === 'failed') return errorState(`The calibration failed: ${cal.error?.message || 'no reason given'}`);
  if (cal.status === 'cancelled') return emptyState('The calibration was cancelled: nothing was fitted.', h('a', { href: '#/calibrations' }, 'Start another'));
  if (!cal.cost) return h('p', { class: 'muted', text: progressText(cal.progress, cal.status) });
  return h('div', { class: 'cards', id: 'cal-facts' },
    fact('Cost Σr², start → end', `${formatNumber(cal.cost.start, 4)} → ${formatNumber(cal.cost.end, 4)}`, 'cost'),
    fact('Iterations', String(cal.iterations), 'iterations'),
    fact('Model evaluations', String(cal.evaluations), 'evaluations'),
    fact('Residuals fitted', Number(cal.residuals).toLocaleString(), 'residuals'),
    fact('σ̂ of a residual', formatNumber(cal.sigma, 3), 'sigma'),
    fact('Condition number of JᵀJ (scaled)', formatNumber(cal.condition_number, 3), 'condition_number'),
    fact('The optimiser stopped (not the verdict)', cal.termination || '—', 'termination'));
}

function fact(label, value, key) {
  return h('div', { class: 'card', dataset: { key } }, h('div', { class: 'value', text: value }), h('div', { class: 'label', text: label }));
}

async function drawResult(box, cal, { signal, cleanups }) {
  box.replaceChildren();
  const actions = h('div', { class: 'actions' });
  if (FINAL.includes(cal.status)) {
    const remove = h('button', { type: 'button', class: 'danger', id: 'cal-delete' }, 'Delete this calibration');
    remove.addEventListener('click', async () => {
      remove.disabled = true;
      try {
        await del(`/api/calibrations/${encodeURIComponent(cal.id)}`);
        location.hash = '#/calibrations';
      } catch (err) {
        remove.disabled = false;
        actions.append(errorState(`Could not delete: ${err.message}`));
      }
    });
    actions.append(remove);
  }
  if (cal.status !== 'done') {
    box.append(actions);
    return;
  }
  const names = parameterNames(cal.parameters);
  const warnings = [...(cal.warnings || [])];
  const verdict = verdictOf(cal);
  box.append(
    h('div', { id: 'cal-verdict', class: `verdict ${verdict.ok === false ? 'verdict-failed' : verdict.ok ? 'verdict-ok' : ''}`, role: verdict.ok === false ? 'alert' : 'status', dataset: { verdict: cal.verdict || '' } },
      h('strong', { text: verdict.text }),
      verdict.reasons.length ? h('ul', {}, verdict.reasons.map((r) => h('li', { text: r }))) : null),
    fitAndPrediction(cal),
    h('h2', {}, 'Fitted values'),
    warnings.length || (cal.combinations || []).length
      ? h('div', { class: 'warnings-box', id: 'cal-warnings', role: 'note' },
        h('h3', {}, 'What the data do not determine'),
        warnings.length ? h('ul', { class: 'warnings' }, warnings.map((w) => h('li', { text: w }))) : null,
        (cal.combinations || []).length ? h('div', {}, h('p', { text: 'Combinations the data do determine:' }),
          h('ul', { id: 'cal-combinations' }, cal.combinations.map((c) => h('li', {},
            `${c.expression || c.parameters.map((n, k) => `${formatNumber(c.coefficients[k], 3)} · ${labelOf(n)}`).join(' + ')} = ${formatNumber(c.value, 4)} ± ${formatNumber(c.std_error, 2)}${c.correlation != null ? ` (ρ = ${formatNumber(c.correlation, 3)})` : ''}`)))) : null)
      : h('p', { class: 'ok', id: 'cal-no-warnings', text: 'No identifiability warning: every parameter is determined by the data, none at a bound.' }),
    h('div', { class: 'table-scroll' }, parameterTable(cal, names)),
    h('h2', {}, 'Correlation of the estimates'),
    heatMap(cal.correlation || [], names),
  );
  const casesBox = h('section', { id: 'cal-cases-result' }, h('h2', {}, 'Cases: before and after'));
  box.append(casesBox, actions);
  for (let i = 0; i < (cal.cases || []).length; i++) {
    const section = h('section', { class: 'cal-case-result', id: `cal-case-${i}`, dataset: { case: String(i) } });
    casesBox.append(section);
    drawCase(section, cal, i, { signal, cleanups });
  }
  // The overlays are drawn after the tables: each log case runs its robots first.
  for (let i = 0; i < (cal.cases || []).length; i++) {
    const c = cal.cases[i];
    if (!c.experiment_id) continue;
    const overlays = box.querySelector(`#cal-case-${i} .cal-overlays`);
    await caseOverlays(overlays, cal, i, { signal, cleanups }).catch((err) => {
      if (err.name === 'AbortError') throw err;
      overlays.append(errorState(`Could not draw the overlays: ${err.message}`));
    });
  }
}

function parameterTable(cal, names) {
  return h('table', { class: 'data', id: 'cal-parameters' },
    h('caption', {}, 'Value ± standard error (σ̂² (JᵀJ)⁻¹ at the optimum) and its 95 % interval (± 1.96 σ)'),
    h('thead', {}, h('tr', {}, ['Parameter [unit]', 'Belongs to', 'Start', 'Value ± std. error', '95 % interval', 'Prior', 'Bounds', 'At a bound'].map((t, k) =>
      h('th', { scope: 'col', class: k === 0 ? 'left' : null }, t)))),
    h('tbody', {}, cal.parameters.map((p, k) => {
      const unit = unitOf(p.path);
      const u = unit && unit !== '–' ? `\u00a0${unit}` : '';
      const value = p.std_error == null
        ? `${formatNumber(p.value, 4)}${u} ± — (not determined)`
        : `${formatNumber(p.value, 4)} ± ${formatNumber(p.std_error, 2)}${u}`;
      return h('tr', { dataset: { path: p.path, case: p.case ?? '' }, class: p.at_bound ? 'at-bound' : null },
        h('th', { scope: 'row', class: 'left', dataset: { col: 'path' } }, names[k]),
        h('td', { dataset: { col: 'belongs_to' }, 'data-belongs-to': p.belongs_to || '', 'data-of': p.of || '' }, belongsText(p)),
        h('td', { dataset: { col: 'start' } }, `${formatNumber(p.start, 4)}${u}`),
        h('td', { dataset: { col: 'value' }, 'data-value': p.value, 'data-std-error': p.std_error ?? '' }, value),
        h('td', { dataset: { col: 'ci95' } }, p.ci95 ? `${formatNumber(p.ci95[0], 4)} … ${formatNumber(p.ci95[1], 4)}${u}` : '—'),
        h('td', { dataset: { col: 'prior' } }, p.prior ? `${formatNumber(p.prior.mean, 4)} ± ${formatNumber(p.prior.sd, 2)}${u}${p.prior.source ? ` (${p.prior.source})` : ''}` : 'none'),
        h('td', { dataset: { col: 'bounds' } }, `${formatNumber(p.min, 4)} … ${formatNumber(p.max, 4)}${u}`),
        h('td', { dataset: { col: 'at_bound' } }, p.at_bound ? 'yes: the data want beyond it' : 'no'));
    })));
}

/** (RMSE [A], |mean-current error| [%]) of a case's metrics, as the server's verdict reads them. */
function scoreOf(m) {
  if (!m) return [NaN, NaN];
  const motors = m.motors || [];
  const rmse = motors.length && motors[0].rmse_a != null
    ? Math.sqrt(motors.reduce((s, x) => s + x.rmse_a * x.rmse_a, 0) / motors.length)
    : m.total?.rmse_a ?? (motors.length ? Math.sqrt(motors.reduce((s, x) => s + (x.simulated_mean_abs_a - x.measured_mean_abs_a) ** 2, 0) / motors.length) : NaN);
  return [rmse, Math.abs(m.total?.current_error_pct ?? NaN)];
}

/** Fit and prediction side by side: each case, fitted or held out, before → after. */
function fitAndPrediction(cal) {
  const cases = cal.cases || [];
  if (!cases.length) return null;
  const rows = cases.map((c, i) => {
    const [rb, eb] = scoreOf(c.before);
    const [ra, ea] = scoreOf(c.after);
    const better = ra <= rb;
    return h('tr', { dataset: { case: String(i), role: c.holdout ? 'prediction' : 'fit' } },
      h('th', { scope: 'row', class: 'left' }, `Case ${i + 1}${c.name ? `: ${c.name}` : ''}`),
      h('td', { text: c.holdout ? 'held out: prediction' : 'fitted' }),
      h('td', { text: `${formatNumber(rb, 4)} → ${formatNumber(ra, 4)}`, class: better ? 'ok' : 'worse' }),
      h('td', { text: `${formatNumber(eb, 3)} → ${formatNumber(ea, 3)}`, class: ea <= eb + 0.05 ? 'ok' : 'worse' }));
  });
  return h('div', { class: 'table-scroll' }, h('table', { class: 'data', id: 'cal-fit-vs-prediction' },
    h('caption', {}, 'Fit and prediction: the fitted cases, and the held-out cases simulated with the fitted values (not fitted), before → after'),
    h('thead', {}, h('tr', {}, ['Case', 'Role', 'RMSE before → after [A]', '|Mean-current error| before → after [%]'].map((t, k) => h('th', { scope: 'col', class: k === 0 ? 'left' : null }, t)))),
    h('tbody', {}, rows)));
}

/** The correlation matrix as a table whose cells are coloured by value (numbers in them). */
function heatMap(matrix, names) {
  if (!matrix.length) return emptyState('No correlation matrix.');
  return h('div', { class: 'table-scroll' }, h('table', { class: 'heatmap', id: 'cal-correlation' },
    h('caption', {}, 'Correlation ρ of each pair of estimates: red +1, white 0, blue −1; grey: not determined. |ρ| > 0.95 means the data determine only a combination.'),
    h('thead', {}, h('tr', {}, h('th', { scope: 'col' }, ''), names.map((n) => h('th', { scope: 'col' }, n)))),
    h('tbody', {}, matrix.map((row, i) => h('tr', {}, h('th', { scope: 'row', class: 'left' }, names[i]),
      row.map((rho, j) => h('td', {
        class: 'heat-cell', dataset: { row: String(i), col: String(j) }, 'data-value': rho ?? '',
        style: { background: heatColour(rho), color: heatText(rho) },
        title: `${names[i]} · ${names[j]}: ρ = ${rho == null ? 'not determined' : rho.toFixed(3)}`,
      }, rho == null ? '—' : rho.toFixed(2))))))));
}

function drawCase(section, cal, i, { signal }) {
  const c = cal.cases[i];
  const reqCase = cal.request?.cases?.[i] || {};
  const robotName = typeof reqCase.robot === 'string' ? reqCase.robot : reqCase.robot?.name || 'inline robot';
  section.append(h('h3', {}, `Case ${i + 1}: ${c.experiment_id ? `log ${shortId(c.experiment_id)}` : 'published means'} · ${robotName}${c.holdout ? ' · held out: a prediction, not fitted' : ''}`));
  if (c.warnings?.length) section.append(h('ul', { class: 'warnings case-warnings' }, c.warnings.map((w) => h('li', { text: w }))));
  const motors = (x) => [...(x?.motors || []), ...(x?.total ? [{ ...x.total, motor: 'total' }] : [])];
  const before = motors(c.before);
  const after = motors(c.after);
  const isLog = Boolean(c.experiment_id);
  const cols = [
    ['measured_mean_abs_a', 'Measured mean |I| [A]', 3, 'm'],
    ['simulated_mean_abs_a', 'Simulated before [A]', 3, 'b'], ['simulated_mean_abs_a', 'Simulated after [A]', 3, 'a'],
    ['residual', 'Residual before [A]', 3, 'b'], ['residual', 'Residual after [A]', 3, 'a'],
    ['current_error_pct', 'Error before [%]', 1, 'b'], ['current_error_pct', 'Error after [%]', 1, 'a'],
  ];
  if (isLog) cols.push(['rmse_a', 'RMSE before [A]', 3, 'b'], ['rmse_a', 'RMSE after [A]', 3, 'a'], ['pearson', 'Pearson r before [–]', 3, 'b'], ['pearson', 'Pearson r after [–]', 3, 'a']);
  const value = (row, key) => (key === 'residual' ? (row ? row.measured_mean_abs_a - row.simulated_mean_abs_a : null) : row?.[key]);
  section.append(h('div', { class: 'table-scroll' }, h('table', { class: 'data case-metrics', id: `cal-case-${i}-metrics` },
    h('caption', {}, 'Before: the start values; after: the fitted ones. Residual = measured − simulated mean |I|; error = residual / measured.'),
    h('thead', {}, h('tr', {}, h('th', { scope: 'col', class: 'left' }, 'Motor'), cols.map(([, t]) => h('th', { scope: 'col' }, t)))),
    h('tbody', {}, after.map((row, k) => h('tr', { dataset: { motor: row.motor }, class: row.motor === 'total' ? 'total-row' : null },
      h('th', { scope: 'row', class: 'left' }, row.motor),
      cols.map(([key, , d, which]) => h('td', { dataset: { col: `${key}_${which}` } }, fixed(value(which === 'b' ? before[k] : row, key), d)))))))));
  // The means as bars: measured, before, after per motor.
  section.append(meansBars(before, after, i));
  const use = h('button', { type: 'button', class: 'primary use-params', id: i === 0 ? 'use-params' : `use-params-${i}` }, 'Use these parameters');
  const useStatus = h('span', { 'aria-live': 'polite' });
  use.addEventListener('click', async () => {
    use.disabled = true;
    useStatus.textContent = 'Starting a run with the fitted robot…';
    try {
      const run = await post('/api/runs', runBodyFor(cal.request, i, c.robot, `calibration ${shortId(cal.id)}`), { signal });
      location.hash = `#/runs/${run.id}`;
    } catch (err) {
      use.disabled = false;
      useStatus.textContent = `Could not start the run: ${err.message}`;
    }
  });
  section.append(h('div', { class: 'actions' }, use, h('span', { class: 'hint', text: 'runs this case’s path with the fitted robot document' }), useStatus));
  if (isLog) section.append(h('div', { class: 'cal-overlays' }, h('h4', {}, 'Measured and simulated current per motor')));
}

function fixed(v, d) {
  if (typeof v !== 'number' || !Number.isFinite(v)) return '—';
  const t = v.toFixed(d);
  return Number(t) === 0 ? (0).toFixed(d) : t;
}

function meansBars(before, after, i) {
  const rows = after.filter((r) => r.motor !== 'total');
  const top = Math.max(1e-9, ...rows.flatMap((r, k) => [r.measured_mean_abs_a, r.simulated_mean_abs_a, before[k]?.simulated_mean_abs_a]).filter(Number.isFinite).map(Math.abs));
  const bar = (v, kind, text) => h('div', { class: `mbar mbar-${kind}`, title: `${text}: ${fixed(v, 3)} A` },
    h('span', { class: 'mbar-fill', style: { width: `${Math.min(100, (Math.abs(v || 0) / top) * 100)}%` } }), h('span', { class: 'mbar-text', text: `${text} ${fixed(v, 3)} A` }));
  return h('figure', { class: 'means-bars', id: `cal-case-${i}-bars` },
    h('figcaption', {}, 'Mean |I| per motor: measured, simulated at the start values, simulated with the fitted ones'),
    rows.map((r, k) => h('div', { class: 'mbar-group', dataset: { motor: r.motor } }, h('div', { class: 'mbar-motor', text: r.motor }),
      bar(r.measured_mean_abs_a, 'measured', 'measured'), bar(before[k]?.simulated_mean_abs_a, 'before', 'before'), bar(r.simulated_mean_abs_a, 'after', 'after'))));
}

/**
 * Overlays of a log case: the start robot and the fitted robot run on the case's path and
 * are validated against the log with the calibration's options (their ids are kept per
 * browser, so a revisit does not run them again); then per motor measured vs simulated
 * before and after, and the residual measured − simulated of both.
 */
async function caseOverlays(box, cal, i, { signal, cleanups }) {
  const c = cal.cases[i];
  const key = `omnisim.calibration.${cal.id}.${i}`;
  const note = h('p', { class: 'loading', text: 'Running the start and the fitted robot on this path to draw the overlays…' });
  box.append(note);
  let ids = null;
  try { ids = JSON.parse(localStorage.getItem(key) || 'null'); } catch { ids = null; }
  if (ids) {
    const ok = await Promise.all([ids.before, ids.after].map((v) => get(`/api/validations/${encodeURIComponent(v)}`, { signal }).then(() => true, () => false)));
    if (!ok.every(Boolean)) ids = null;
  }
  if (!ids) {
    const reqCase = cal.request.cases[i];
    const base = typeof reqCase.robot === 'string' ? (await get(`/api/scenarios/${encodeURIComponent(reqCase.robot)}`, { signal })).robot : reqCase.robot;
    const robots = { before: startRobot(base, cal, i), after: c.robot };
    const options = { ...(cal.request.options?.validation || {}) };
    // A fitted lag: let the validation search as far as its bounds.
    const lag = cal.parameters.find((p) => p.path === 'lag_s');
    if (lag) options.max_lag_s = Math.max(options.max_lag_s || 0, Math.abs(lag.min), Math.abs(lag.max));
    ids = {};
    for (const which of ['before', 'after']) {
      const run = await post('/api/runs', runBodyFor(cal.request, i, robots[which], `calibration ${shortId(cal.id)} case ${i + 1} ${which}`), { signal });
      const done = await pollUntil(`/api/runs/${run.id}`, (r) => RUN_FINAL.includes(r.status), { signal, intervalMs: 200 });
      if (done.status !== 'done') throw new Error(`the ${which} run ${done.status}`);
      const v = await post('/api/validations', { run_id: run.id, experiment_id: c.experiment_id, options }, { signal });
      ids[which] = v.id;
    }
    localStorage.setItem(key, JSON.stringify(ids));
  }
  note.remove();
  box.append(h('p', { class: 'hint' }, 'From the validations of the start robot (',
    h('a', { href: `#/validations/${ids.before}` }, shortId(ids.before)), ') and of the fitted robot (',
    h('a', { href: `#/validations/${ids.after}` }, shortId(ids.after)), ') against the log.'));
  const urls = { before: `/api/validations/${encodeURIComponent(ids.before)}/series`, after: `/api/validations/${encodeURIComponent(ids.after)}/series` };
  const fetchBoth = async ({ fromS, toS, widthPx, signal: s }) => {
    const query = windowQuery({ fromS, toS, widthPx });
    const [b, a] = await Promise.all(['before', 'after'].map(async (which) => {
      try {
        return await get(`${urls[which]}?${query}`, { signal: s });
      } catch (err) {
        if (err.name === 'AbortError') throw err;
        throw new Error(`series of the ${which} validation: ${err.message}`);
      }
    }));
    return { b, a };
  };
  // The first draw of every plot shares one fetch; zooms fetch their own window.
  const first = fetchBoth({ widthPx: 900, signal });
  const initial = await first;
  const motors = overlayMotors(initial.a.columns || Object.keys(initial.a.data || {}));
  const grid = h('div', { class: 'overlay-grid cal-overlay-grid' });
  box.append(grid);
  let firstDraws = motors.length * 2;
  const take = (args) => (firstDraws-- > 0 && args.fromS === undefined ? first : fetchBoth(args));
  for (const motor of motors) {
    const [mCol, sCol] = overlayColumns(motor);
    const series = (body, col) => ({ x: body.data.t_s || [], y: body.data[col] || [] });
    const residual = (body) => {
      const m = body.data[mCol] || [];
      const s = body.data[sCol] || [];
      return { x: body.data.t_s || [], y: m.map((v, k) => (v == null || s[k] == null ? null : v - s[k])) };
    };
    const title = motor === 'total' ? 'Total current' : `Motor ${motor}`;
    const overlay = await timePlot(grid, {
      title: `${title}: measured and simulated`, yLabel: 'current [A]', id: `cal-overlay-${i}-${motor}`, height: 220,
      labels: ['measured', 'simulated, start values', 'simulated, fitted'],
      fetchData: async (args) => {
        const { a, b } = await take(args);
        const merged = mergeSeries([series(a, mCol), series(b, sCol), series(a, sCol)]);
        return { ...merged, totalSamples: a.total_samples ?? a.samples };
      },
    });
    const res = await timePlot(grid, {
      title: `${title}: residual measured − simulated`, yLabel: 'residual [A]', id: `cal-residual-${i}-${motor}`, height: 180,
      labels: ['residual, start values', 'residual, fitted'],
      fetchData: async (args) => {
        const { a, b } = await take(args);
        const merged = mergeSeries([residual(b), residual(a)]);
        return { ...merged, totalSamples: a.total_samples ?? a.samples };
      },
    });
    cleanups.push(() => overlay.destroy(), () => res.destroy());
  }
}

// ---------------------------------------------------------------------------------------
// Past calibrations

async function renderList(section, { current, signal }) {
  const page = await get('/api/calibrations?limit=50', { signal });
  section.replaceChildren(h('h2', { id: 'cal-list-title' }, 'Past calibrations'));
  if (!page.items.length) {
    section.append(emptyState('No calibration yet.'));
    return;
  }
  section.append(h('div', { class: 'table-scroll' }, h('table', { class: 'data', id: 'calibration-list' },
    h('thead', {}, h('tr', {}, ['Calibration', 'Created', 'Label', 'Status', 'Parameters', 'Cases', 'Cost Σr², end'].map((t, k) => h('th', { scope: 'col', class: k < 5 ? 'left' : null }, t)))),
    h('tbody', {}, page.items.map((c) => h('tr', { dataset: { id: c.id }, 'aria-current': c.id === current ? 'true' : null },
      h('td', { class: 'left' }, h('a', { href: `#/calibrations/${c.id}` }, shortId(c.id))),
      h('td', { class: 'left' }, formatTimestamp(c.created_at)),
      h('td', { class: 'left' }, c.label || '—'),
      h('td', { class: 'left' }, h('span', { class: `status status-${c.status}`, text: c.status })),
      h('td', { class: 'left' }, (c.request?.parameters || []).map((p) => p.path).join(', ') || '—'),
      h('td', {}, String((c.request?.cases || []).length)),
      h('td', {}, formatNumber(c.cost?.end, 4))))))));
}
