// One run: status (live while it is queued or running), the summary (per motor and in
// total, cost, tracking), the options it ran with, the path to scale, and time plots of
// currents, power, cumulative energy, wheel speeds and torques that refetch a
// downsampled window on every zoom.
import { followRun, get, post } from '../lib/api.js';
import { docLink, emptyState, errorState, h, pageHeader, progressBar, setProgress } from '../lib/dom.js';
import { formatCount, formatDuration, formatNumber, formatQuantity, formatTimestamp, shortId } from '../lib/format.js';
import { timePlot, uPlotReady } from '../lib/plot.js';
import { PLOT_INSET_PX, pointBudget, windowQuery } from '../lib/series.js';
import { serverFigure } from '../lib/runfigures.js';
import { equalAspectBox, motorColumns, motorName } from '../lib/runview.js';

export const name = 'run';

const FINAL = ['done', 'failed', 'cancelled'];

/** The per-motor columns of the summary table: key, header (with unit). */
export const MOTOR_COLUMNS = [
  ['mean_abs_current_a', 'Mean |I| [A]'], ['rms_current_a', 'RMS [A]'], ['peak_current_a', 'Peak [A]'],
  ['charge_as', 'Charge [A·s]'], ['revolutions', 'Revolutions [–]'], ['mean_power_w', 'Mean power [W]'], ['energy_j', 'Energy [J]'],
];

export default async function render(main, { params, signal }) {
  const [id] = params;
  const url = `/api/runs/${encodeURIComponent(id)}`;
  let run;
  // The requests web/boot.js started while the modules loaded, if they are this run's.
  const prefetched = takePrefetch(url);
  try {
    run = prefetched
      ? await prefetched.run.catch(() => get(url, { signal }))
      : await get(url, { signal });
    if (prefetched) await prefetched.requests.catch(() => {});
  } catch (err) {
    if (err.name === 'AbortError') return undefined;
    main.append(pageHeader('Run'), errorState(err.status === 404 ? `There is no run ${id}.` : `Could not load the run: ${err.message}`,
      h('a', { href: '#/runs' }, 'Back to the runs')));
    return undefined;
  }
  const closers = [];
  const plots = [];
  const csv = h('a', { class: 'button', href: `${url}/series?format=csv`, download: `run-${id}.csv`, hidden: run.status !== 'done' }, 'Download the series (CSV)');
  main.append(pageHeader(`Run ${shortId(id)}`,
    run.comparison_id ? h('a', { class: 'button', href: `#/comparisons/${run.comparison_id}` }, 'Its comparison') : null,
    h('a', { class: 'button', href: `#/new${run.scenario ? `?scenario=${encodeURIComponent(run.scenario)}` : ''}` }, 'New run'),
    csv));
  const statusBox = h('section', { id: 'run-status' });
  const content = h('div', { id: 'run-content' });
  main.append(statusBox, content);

  // A done run's series requests leave before anything else is drawn (issue 15: they left
  // after the status line, the summary and the plots' layout, 0.1-0.2 s later on the
  // loaded test machine).
  const requests = hasPlots(run) ? seriesRequests(run) : null;
  drawStatus(run);
  if (FINAL.includes(run.status)) {
    await drawContent(run, requests);
  } else {
    csv.hidden = true;
    content.append(h('p', { class: 'loading' }, 'The summary and the plots appear when the run has finished.'));
    const bar = progressBar(run.progress, 'progress of the run');
    // A dynamic run stops at its next sample; a queued one never starts. The stream then
    // says `cancelled` and the page redraws.
    const cancel = h('button', { type: 'button', class: 'danger', id: 'run-cancel' }, 'Cancel the run');
    cancel.addEventListener('click', async () => {
      cancel.disabled = true;
      try {
        await post(`${url}/cancel`, undefined, { signal });
      } catch (err) {
        // 409: it finished meanwhile, and the stream brings that news.
        if (err.name !== 'AbortError' && err.status !== 409) {
          cancel.disabled = false;
          statusBox.append(errorState(`Could not cancel the run: ${err.message}`));
        }
      }
    });
    statusBox.append(bar, cancel);
    closers.push(followRun(id, async (kind, data) => {
      if (kind === 'error') {
        // The stream broke: read the run once more and show what it is now.
        const now = await get(url, { signal }).catch(() => null);
        if (now) { drawStatus(now); if (FINAL.includes(now.status)) finished(now); }
        return;
      }
      if (!data) return;
      if (kind === 'progress') {
        setProgress(bar, data.progress);
        statusBox.querySelector('.status').textContent = data.status;
        return;
      }
      finished(data);
    }));
  }
  return () => { closers.forEach((c) => c()); plots.forEach((p) => p.destroy()); };

  async function finished(done) {
    run = done;
    drawStatus(run);
    csv.hidden = run.status !== 'done';
    content.replaceChildren();
    await drawContent(run).catch((err) => { if (err.name !== 'AbortError') content.append(errorState(err.message)); });
  }

  function drawStatus(r) {
    const times = [`created ${formatTimestamp(r.created_at)}`];
    if (r.finished_at) times.push(`finished ${formatTimestamp(r.finished_at)}`);
    if (r.compute_ms != null) times.push(`computed in ${formatDuration(r.compute_ms / 1000)}`);
    statusBox.replaceChildren(h('p', {},
      h('span', { class: `status status-${r.status}`, id: 'run-status-badge', text: r.status }),
      ' ', h('span', { class: 'muted' }, times.join(' · ')),
      r.label ? h('span', {}, ` · label “${r.label}”`) : null));
    if (r.status === 'failed' || r.status === 'cancelled') {
      statusBox.append(errorState(r.status === 'failed'
        ? `The run failed: ${r.error?.message || 'no message'}`
        : `The run was cancelled${r.error?.message ? `: ${r.error.message}` : '.'}`));
    }
  }

  async function drawContent(r, requests) {
    if (hasPlots(r)) return drawDone(r, requests || seriesRequests(r));
    content.append(optionsSection(r));
    if (r.status === 'done') content.append(emptyState('This run has no summary.'));
    return undefined;
  }

  /**
   * The series requests of a done run's plots, sent now: one for the four plots of stored
   * columns, one for the energy curve. uPlot's script runs while they are on their way.
   */
  function seriesRequests(r) {
    const s = r.summary;
    const series = `${url}/series`;
    // The point budget of the first draw, from the width the plots will have (the page's
    // content box less a plot's border and padding): the page is not built yet, and a
    // few pixels either way change nothing drawn.
    const widthPx = Math.floor(content.getBoundingClientRect().width) - PLOT_INSET_PX;
    const early = r === run ? prefetched : null;
    // A zoom window is one request for every plot, the energy curve's `e_j` included
    // (issue 29 item 7), so the union of the plots' columns is asked for by name.
    const n = s.motors.length;
    const wheels = Number.isInteger(r.result?.wheels) ? r.result.wheels : n;
    const windowColumns = ['t_s', ...motorColumns('i', n), 'p_w', ...motorColumns('w', wheels), ...motorColumns('tau', n), 'e_j'];
    const shared = sharedSeries(series, widthPx, early?.shared, windowColumns);
    const energy = energyFetcher(series, s.supply ? s.supply.bus_energy_j : s.total.energy_j, widthPx, early?.energy, shared(['e_j']));
    uPlotReady().catch(() => {});
    return { shared, energy, widthPx };
  }

  /**
   * A done run: the summary, the options and the plots, built while the series requests
   * are on their way (issue 15: the page drawn in 0.5 s; they left after this work and its
   * forced layout before). The path figure is asked for once the plots are drawn, so that
   * the server renders it after the series answers, not beside them.
   * `performance.mark('run:drawn')` says when every plot is on screen.
   */
  async function drawDone(r, { shared, energy, widthPx }) {
    const s = r.summary;
    const n = s.motors.length;
    content.append(summarySection(s), optionsSection(r));
    const fig = (nm) => `${url}/figures/${nm}`;

    // The path, to scale: the server's figure, or drawn here from the series if it fails.
    let plotsDrawn;
    const drawn = new Promise((resolve) => { plotsDrawn = resolve; });
    const pathBox = h('section', { id: 'run-path' }, h('h2', {}, 'Path'));
    pathBox.append(serverFigure(`${url}/figures/path`, 'Path (to scale)', {
      className: 'path-figure',
      fallback: () => pathFallback(r),
      after: drawn,
    }));
    content.append(pathBox);

    const plotBox = h('section', { id: 'run-plots' }, h('h2', {}, 'Time series'));
    content.append(plotBox);
    // Currents and torques are per motor (named by its group, MODEL.md 1), wheel speeds
    // per wheel: a two-motor skid-steer robot has i1, i2 and w1..w4.
    const wheels = Number.isInteger(r.result?.wheels) ? r.result.wheels : n;
    const labels = (prefix, unit) => Array.from({ length: n }, (_, k) => `${motorName(s.motors[k], k)} ${prefix}[${unit}]`);
    const wheelLabels = Array.from({ length: wheels }, (_, k) => `w${k + 1} ω [rad/s]`);
    // One request for all four plots of stored columns on first draw (and per zoom window
    // after), drawn in parallel; timePlot appends its element before fetching, so the
    // order on the page stays the one written here. The five are first drawn together,
    // once both answers are in: one layout and paint for all (the plots drawn from the
    // first answer cost a frame of their own, ~70 ms on the loaded test machine).
    const both = Promise.allSettled([shared.first, energy.loading]);
    const together = (fetchData) => {
      let first = true;
      return async (args) => {
        if (first) { first = false; await both; }
        return fetchData(args);
      };
    };
    try {
      plots.push(...await Promise.all([
        timePlot(plotBox, {
          title: 'Motor currents', yLabel: 'current [A]', id: 'plot-currents', group: 'run', width: widthPx, labels: labels('', 'A'),
          fetchData: together(shared(motorColumns('i', n))), figureUrl: fig('currents'),
        }),
        timePlot(plotBox, {
          title: 'Total input power', yLabel: 'power [W]', id: 'plot-power', group: 'run', width: widthPx, labels: ['p [W]'],
          fetchData: together(shared(['p_w'])), figureUrl: fig('power'),
        }),
        timePlot(plotBox, {
          title: s.supply ? 'Cumulative bus energy ∫p dt (signed)' : 'Cumulative energy', yLabel: 'energy [J]', id: 'plot-energy', group: 'run', width: widthPx, labels: ['E [J]'],
          fetchData: together(energy.fetchData), figureUrl: fig('energy'),
        }),
        timePlot(plotBox, {
          title: 'Wheel speeds', yLabel: 'wheel speed [rad/s]', id: 'plot-wheel-speeds', group: 'run', width: widthPx, labels: wheelLabels,
          fetchData: together(shared(motorColumns('w', wheels))), figureUrl: fig('wheel_speeds'),
        }),
        timePlot(plotBox, {
          title: 'Motor torques', yLabel: 'torque [N·m]', id: 'plot-torques', group: 'run', width: widthPx, labels: labels('τ ', 'N·m'),
          fetchData: together(shared(motorColumns('tau', n))), figureUrl: fig('torques'),
        }),
      ]));
    } catch (err) {
      plotsDrawn();
      throw err;
    }
    // uPlot draws in a microtask; the frame after it is the page drawn. Then the path
    // figure is asked for, and the legends' Intl (they format with it on the first
    // hover) loads its locale data.
    requestAnimationFrame(() => setTimeout(() => {
      performance.mark('run:drawn');
      plotsDrawn();
      (window.requestIdleCallback || setTimeout)(() => new Intl.NumberFormat().format(0));
    }));
  }

  /**
   * The cumulative energy: the series' derived `e_j` column, ∫ p_w dt from t = 0 over every
   * sample, integrated on the server by the summary's own rule (its last value is the
   * summary's energy, and a zoom window's energy does not restart at 0), downsampled
   * like the other columns (issue 15: the full-resolution power is not downloaded to
   * draw one curve). The whole curve is asked for at once (or taken from web/boot.js).
   */
  function energyFetcher(series, summaryEnergy, widthPx, prefetchedEnergy, windowFetch) {
    const note = h('p', { class: 'hint', id: 'energy-note' });
    const ask = (query, signal) => {
      query.set('columns', 't_s,e_j');
      return get(`${series}?${query}`, { signal });
    };
    const withNote = (body) => {
      const e = body.data.e_j;
      note.textContent = `∫ p dt over all ${formatCount(body.total_samples)} samples, on the server: ${formatQuantity(e[e.length - 1], 'J')} (summary: ${formatQuantity(summaryEnergy, 'J')}).`;
      return body;
    };
    const wholeAnswer = () => ask(windowQuery({ widthPx })).then(withNote);
    let loading = prefetchedOr(prefetchedEnergy, widthPx, () => ask(windowQuery({ widthPx }))).then(withNote);
    const first = loading;
    loading.catch(() => {}); // the plot reports the error when it asks
    const fetchData = async ({ fromS, toS, widthPx: plotWidth, signal: s }) => {
      const isWhole = fromS === undefined && toS === undefined;
      let body;
      if (isWhole) {
        // The first draw and every reset: the answer asked for at once (again if it failed).
        body = await loading.catch(() => { loading = wholeAnswer(); return loading; });
      } else {
        // A zoom window: the other plots' request, which carries `e_j` too.
        const answer = await windowFetch({ fromS, toS, widthPx: plotWidth, signal: s });
        return { ...answer, ys: [answer.ys[0]] };
      }
      if (s?.aborted) throw new DOMException('aborted', 'AbortError');
      if (!note.isConnected) document.getElementById('plot-energy')?.append(note);
      return { x: body.data.t_s, ys: [body.data.e_j], totalSamples: body.total_samples };
    };
    return { fetchData, note, loading: first };
  }
}

/**
 * The requests web/boot.js started for `url` before the modules loaded, taken once (a
 * later visit of the page asks afresh); null for another page or run.
 */
function takePrefetch(url) {
  const p = window.omnisimPrefetch;
  if (!p || p.url !== url) return null;
  window.omnisimPrefetch = null;
  return p;
}

/**
 * web/boot.js's answer for a whole series, if it was asked at the point budget of
 * `widthPx` (from the viewport, before any layout; within 10 %: a few pixels change
 * nothing drawn), with `ask()` if it failed; otherwise `ask()`.
 */
function prefetchedOr(prefetched, widthPx, ask) {
  const budget = pointBudget(widthPx);
  if (prefetched && Math.abs(prefetched.maxPoints - budget) <= 0.1 * budget) return prefetched.promise.catch(ask);
  return ask();
}

/** Whether the run page plots this run: done, with a summary. */
function hasPlots(r) {
  return r.status === 'done' && Boolean(r.summary);
}

/**
 * Like `seriesFetcher`, but plots asking for the same window share one request: the
 * series answer carries every column, so the run page's four plots of stored columns
 * cost one request per window instead of four. The whole series is asked for at once,
 * with the budget of `widthPx` (the plots' width, known before they exist), and serves
 * every plot's first draw; a zoom window is asked for with the plot's own width. Only
 * the latest answer is kept.
 */
function sharedSeries(url, widthPx, prefetched, windowColumns) {
  let last = null; // the latest zoom window: { key, promise, controller }
  const ask = (key) => {
    // Not tied to one plot's abort signal: another plot may be waiting on the same answer.
    // A newer window aborts it (its plots have moved on to the newer one).
    const controller = new AbortController();
    const promise = get(`${url}?${key}`, { signal: controller.signal });
    const entry = { key, promise, controller };
    promise.catch(() => { if (last === entry) last = null; });
    return entry;
  };
  const wholeKey = windowQuery({ widthPx }).toString();
  let whole = { key: wholeKey, promise: prefetchedOr(prefetched, widthPx, () => ask(wholeKey).promise) };
  const fetcher = (columns) => async ({ fromS, toS, widthPx: plotWidth, signal }) => {
    const isWhole = fromS === undefined && toS === undefined;
    let entry;
    if (isWhole) {
      // The first draw and every reset: the answer asked for at once (again if it failed).
      whole = whole || ask(wholeKey);
      whole.promise.catch(() => { whole = null; });
      entry = whole;
    } else {
      const query = windowQuery({ fromS, toS, widthPx: plotWidth });
      if (windowColumns) query.set('columns', windowColumns.join(','));
      const key = query.toString();
      if (!last || last.key !== key) {
        last?.controller.abort();
        last = ask(key);
      }
      entry = last;
    }
    const body = await entry.promise;
    if (signal?.aborted) throw new DOMException('aborted', 'AbortError');
    const x = body.data.t_s || [];
    return { x, ys: columns.map((c) => body.data[c] || new Array(x.length).fill(null)), totalSamples: body.total_samples ?? body.samples };
  };
  /** The answer asked for at once. */
  fetcher.first = whole.promise;
  return fetcher;
}

function summarySection(s) {
  const t = s.total;
  const card = (label, value) => h('div', { class: 'card' }, h('div', { class: 'value', text: value }), h('div', { class: 'label', text: label }));
  const cards = h('div', { class: 'cards', id: 'summary-cards' },
    card('Duration', formatQuantity(s.duration_s, 's')),
    card('Distance', formatQuantity(s.distance_m, 'm')),
    card('Energy U·∫Σ|I| dt', formatQuantity(t.energy_j, 'J')),
    s.supply ? card('Bus energy (signed)', formatQuantity(s.supply.bus_energy_j, 'J')) : null,
    // The papers' estimate U·Σ|I| (every run), and for a dynamic run what the bus really
    // delivered, U_bus·Σ d·I (MODEL.md 5): named apart, never one for the other.
    card('Mean power U·Σ mean|I|', formatQuantity(t.mean_power_w, 'W')),
    card('Peak power U·Σ|I|', formatQuantity(t.peak_power_w, 'W')),
    s.supply ? card('Mean input power (bus)', formatQuantity(s.supply.mean_input_power_w, 'W')) : null,
    s.supply ? card('Peak input power (bus)', formatQuantity(s.supply.peak_input_power_w, 'W')) : null,
    card('Total mean |I|', formatQuantity(t.mean_abs_current_a, 'A')),
    card('Cost (paper B)', formatNumber(s.cost?.value)));
  const head = h('tr', {}, h('th', { scope: 'col', class: 'left' }, 'Motor'), MOTOR_COLUMNS.map(([, label]) => h('th', { scope: 'col' }, label)));
  const rows = s.motors.map((m, k) => h('tr', { dataset: { motor: m.motor } }, h('th', { scope: 'row', class: 'left' }, motorName(m, k)),
    MOTOR_COLUMNS.map(([key]) => h('td', { dataset: { col: key } }, formatNumber(m[key], 4)))));
  const totals = h('tr', { dataset: { motor: 'total' } }, h('th', { scope: 'row', class: 'left' }, 'Total'),
    MOTOR_COLUMNS.map(([key]) => h('td', { dataset: { col: key } }, key in t ? formatNumber(t[key], 4) : '—')));
  const table = h('table', { class: 'data summary-table', id: 'summary-table' },
    h('caption', {}, 'Per motor (mean power = supply voltage · mean |I|, ', docLink('quasi-static', 'the model'), ')'), h('thead', {}, head), h('tbody', {}, rows), h('tfoot', {}, totals));
  const extra = [];
  if (s.cost) {
    const w = s.cost.weights || {};
    extra.push(h('p', { id: 'summary-cost' }, h('strong', {}, 'Cost: '), formatNumber(s.cost.value, 6),
      h('span', { class: 'muted' }, ` (weights: current ${formatNumber(w.current)}, rotations ${formatNumber(w.rotations)}, time ${formatNumber(w.time)})`)));
  }
  if (s.tracking) {
    const tr = s.tracking;
    extra.push(h('table', { class: 'data', id: 'tracking-table' }, h('caption', {}, 'Tracking (dynamic model)'),
      h('thead', {}, h('tr', {}, ['RMS error [m]', 'Max error [m]', 'Final error [m]', 'Max heading error [rad]'].map((l) => h('th', { scope: 'col' }, l)))),
      h('tbody', {}, h('tr', {}, ['rms_error_m', 'max_error_m', 'final_error_m', 'max_heading_error_rad'].map((k) => h('td', { dataset: { col: k } }, formatNumber(tr[k], 4)))))));
  }
  return h('section', { id: 'run-summary' }, h('h2', {}, 'Summary'), cards, h('div', { class: 'table-scroll' }, table), extra);
}

function optionsSection(r) {
  const q = r.request || {};
  const used = r.result || {};
  const robot = q.robot || {};
  const items = [
    ['Scenario', r.scenario || 'inline robot and trajectory'],
    ['Robot', `${robot.name || '—'}${robot.layout?.type ? ` (${robot.layout.type})` : ''}${used.architecture ? `, ${used.architecture}` : ''}`],
    ['Model', q.model || used.model || '—'],
    ['Friction', q.friction || used.friction || '—'],
    ['Driving mode', q.mode || q.trajectory?.mode || '—'],
    ['Supply voltage', q.supply_v != null ? formatQuantity(q.supply_v, 'V') : `${formatQuantity(used.supply_v ?? robot.supply_v, 'V')} (the robot's)`],
    ['Sample rate', formatQuantity(q.sample_hz ?? used.sample_hz, 'Hz')],
    ['Samples', used.samples != null ? formatCount(used.samples) : '—'],
  ];
  if (q.label) items.push(['Label', q.label]);
  const warnings = used.warnings || [];
  return h('section', { id: 'run-options' }, h('h2', {}, 'Options'),
    h('dl', { class: 'options-list' }, items.flatMap(([k, v]) => [h('dt', {}, k), h('dd', { dataset: { option: k } }, v)])),
    warnings.length ? h('ul', { class: 'warnings' }, warnings.map((w) => h('li', {}, typeof w === 'string' ? w : JSON.stringify(w)))) : null,
    h('details', {}, h('summary', {}, 'The request as JSON'), h('pre', { class: 'request-json' }, JSON.stringify(q, null, 2))));
}

/** The path drawn in the browser, to scale, from the downsampled series (if the server figure fails). */
function pathFallback(r) {
  const box = h('div', { class: 'path-fallback' }, h('p', { class: 'loading' }, 'Loading the path…'));
  get(`/api/runs/${encodeURIComponent(r.id)}/series?format=json&max_points=2000`)
    .then((body) => {
      const d = body.data;
      const refs = d.x_ref_m && d.y_ref_m;
      const b = equalAspectBox([...d.x_m, ...(refs ? d.x_ref_m : [])], [...d.y_m, ...(refs ? d.y_ref_m : [])]);
      const ns = 'http://www.w3.org/2000/svg';
      const svg = document.createElementNS(ns, 'svg');
      svg.setAttribute('viewBox', `${b.minX} ${-(b.minY + b.height)} ${b.width} ${b.height}`);
      svg.setAttribute('width', '480');
      svg.setAttribute('role', 'img');
      svg.setAttribute('aria-label', `Path of the robot, ${formatNumber(b.width)} m × ${formatNumber(b.height)} m view, equal scale`);
      const line = (xs, ys, color, dash) => {
        const p = document.createElementNS(ns, 'polyline');
        p.setAttribute('points', xs.map((x, k) => `${x},${-ys[k]}`).join(' '));
        p.setAttribute('fill', 'none');
        p.setAttribute('stroke', color);
        p.setAttribute('stroke-width', String(b.width / 250));
        if (dash) p.setAttribute('stroke-dasharray', `${b.width / 60} ${b.width / 90}`);
        svg.append(p);
      };
      if (refs) line(d.x_ref_m, d.y_ref_m, '#D55E00', true);
      line(d.x_m, d.y_m, '#0072B2', false);
      box.replaceChildren(svg, h('p', { class: 'hint' }, `x to the right, y up, equal scale; ${refs ? 'dashed: the reference; ' : ''}view ${formatQuantity(b.width, 'm', 3)} × ${formatQuantity(b.height, 'm', 3)}.`));
    })
    .catch((err) => box.replaceChildren(h('p', { class: 'figure-note' }, `Could not draw the path: ${err.message}`)));
  return box;
}
