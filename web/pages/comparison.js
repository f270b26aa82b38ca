// A comparison (paper C Table 7 style): one row per (robot, mode) run with mean power,
// energy, mean |I| and cost, each row's reduction of mean power relative to the first,
// the reductions of every metric, live progress while runs are going, the total power of
// every run overlaid on one time plot, and the server's comparison figures.
import { followRun, get } from '../lib/api.js';
import { emptyState, errorState, h, pageHeader, progressBar, setProgress } from '../lib/dom.js';
import { formatNumber, formatReduction, formatTimestamp, shortId } from '../lib/format.js';
import { timePlot } from '../lib/plot.js';
import { serverFigure } from '../lib/runfigures.js';
import { windowQuery } from '../lib/series.js';
import { mergeSeries } from '../lib/comparisonplot.js';

export const name = 'comparison';

const SETTINGS = { model: 'model', friction: 'friction law', mode: 'driving mode', sample_hz: 'sample rate' };

function modelName(model) {
  return model === 'quasi_static' ? 'quasi-static' : model ?? '—';
}

/**
 * The settings in which the rows differ (the server's `differs`, else computed from the
 * rows), said above the table; the rows that fell back to another friction law too.
 */
export function differsNotice(c) {
  const differs = Array.isArray(c.differs) ? c.differs
    : Object.keys(SETTINGS).filter((k) => c.rows.some((r) => r[k] !== c.rows[0]?.[k]));
  const fallbacks = c.rows.filter((r) => r.friction_note);
  if (!differs.length && !fallbacks.length) {
    const first = c.rows[0] || {};
    return h('p', { class: 'ok', id: 'comparison-same' },
      `Every row runs the same model (${modelName(first.model)}), friction law (${first.friction ?? '—'}), driving mode (${first.mode}) and sample rate (${formatNumber(first.sample_hz, 6)} Hz).`);
  }
  const values = (k) => [...new Set(c.rows.map((r) => (k === 'model' ? modelName(r[k]) : k === 'sample_hz' ? `${formatNumber(r[k], 6)} Hz` : r[k])))].join(', ');
  return h('div', { class: 'warnings-box', id: 'comparison-differs', role: 'note' },
    differs.length ? h('p', {}, h('strong', {}, 'These rows are not like for like: '),
      `they differ in ${differs.map((k) => `${SETTINGS[k] || k} (${values(k)})`).join('; ')}. A difference in power may come from that, not from the architecture.`) : null,
    fallbacks.length ? h('p', {}, fallbacks.map((r) => `${r.robot} · ${r.mode}: ${r.friction_note}.`).join(' ')) : null);
}

/**
 * One sentence on top: each row's mean input power against the first row's, on this path
 * ("mecanum draws 22.6 % less power than omni on this path").
 */
export function verdict(c) {
  const [first, ...others] = (c.rows || []).filter((r) => Number.isFinite(r.total_mean_power_w));
  if (!first || !others.length) return null;
  const name = (r) => `${r.architecture}${c.rows.filter((x) => x.architecture === r.architecture).length > 1 ? ` (${r.robot}, ${r.mode})` : ''}`;
  const parts = others.map((r) => {
    const pct = ((first.total_mean_power_w - r.total_mean_power_w) / first.total_mean_power_w) * 100;
    const words = formatReduction(pct, 1);
    return words === 'the same' ? `${name(r)} draws the same power as ${name(first)}` : `${name(r)} draws ${words} power than ${name(first)}`;
  });
  return h('p', { class: 'comparison-verdict', id: 'comparison-verdict' }, `${parts.join('; ')} on this path.`);
}

const FIGURES = [['power', 'Total input power'], ['currents', 'Motor currents'], ['energy', 'Cumulative energy'], ['path', 'Path']];
const FINAL = ['done', 'failed', 'cancelled'];

export default async function render(main, { params, signal }) {
  const [id] = params;
  const url = `/api/comparisons/${encodeURIComponent(id)}`;
  let comparison;
  try {
    comparison = await get(url, { signal });
  } catch (err) {
    if (err.name === 'AbortError') return undefined;
    main.append(pageHeader('Comparison'), errorState(err.status === 404 ? `There is no comparison ${id}.` : `Could not load the comparison: ${err.message}`,
      h('a', { href: '#/runs' }, 'Back to the runs')));
    return undefined;
  }
  const closers = [];
  const statusBadge = h('span', { class: `status status-${comparison.status}`, id: 'comparison-status', text: comparison.status });
  main.append(pageHeader(`Comparison ${shortId(id)}`, h('a', { class: 'button', href: '#/new?kind=comparison' }, 'New comparison')),
    h('p', { class: 'muted' }, statusBadge, ` · created ${formatTimestamp(comparison.created_at)}`, comparison.label ? ` · ${comparison.label}` : ''));
  const live = h('section', { id: 'comparison-progress', 'aria-live': 'polite' });
  const tableBox = h('section', { id: 'comparison-table' });
  const plots = h('section', { id: 'comparison-plots' });
  main.append(live, tableBox, plots);

  if (!comparison.rows.length) {
    tableBox.append(emptyState('This comparison has no runs: no robot could drive any of the requested modes.', h('a', { href: '#/new?kind=comparison' }, 'Start another comparison')));
    return undefined;
  }

  drawTable(comparison);
  if (comparison.rows.some((r) => !FINAL.includes(r.status))) {
    // The page is ready with the table and the bars; the plots follow when all runs end.
    plots.append(h('p', { class: 'loading' }, 'The plots appear when every run has finished.'));
    followAll(comparison, () => { if (!signal.aborted) drawPlots(comparison).catch(showPlotError); });
  } else {
    await drawPlots(comparison).catch(showPlotError);
  }
  return () => closers.forEach((c) => c());

  function showPlotError(err) {
    if (err.name !== 'AbortError') plots.append(errorState(`Could not draw the plots: ${err.message}`));
  }

  /** A progress bar per unfinished run; refreshes the comparison each time one ends. */
  function followAll(initial, resolve) {
    const list = h('ul', { class: 'launch-list' });
    live.replaceChildren(h('h2', {}, 'Runs in progress'), list);
    let pending = initial.rows.filter((r) => !FINAL.includes(r.status)).length;
    for (const row of initial.rows) {
      const done = FINAL.includes(row.status);
      const bar = progressBar(done ? 1 : 0, `progress of ${row.robot} ${row.mode}`);
      list.append(h('li', { dataset: { runId: row.run_id } }, h('a', { href: `#/runs/${row.run_id}` }, `${row.robot} · ${row.mode}`),
        h('span', { class: `status status-${row.status}`, text: row.status }), bar, h('span')));
      if (done) continue;
      let settled = false;
      const settle = async () => {
        if (settled) return;
        settled = true;
        setProgress(bar, 1);
        try {
          comparison = await get(url, { signal });
          drawTable(comparison);
        } catch { /* keep the last table */ }
        if (--pending === 0) {
          live.replaceChildren();
          resolve();
        }
      };
      const onEvent = (kind, data) => {
        if (kind === 'error') {
          // The stream broke: poll the run instead.
          const timer = setInterval(async () => {
            const run = await get(`/api/runs/${row.run_id}`, { signal }).catch(() => null);
            if (run && FINAL.includes(run.status)) { clearInterval(timer); settle(); }
          }, 500);
          closers.push(() => clearInterval(timer));
          return;
        }
        if (!data) return;
        setProgress(bar, data.status === 'done' ? 1 : data.progress);
        const badge = bar.previousElementSibling;
        badge.textContent = data.status;
        badge.className = `status status-${data.status}`;
        if (kind !== 'progress') settle();
      };
      closers.push(followRun(row.run_id, onEvent));
    }
  }

  function drawTable(c) {
    statusBadge.textContent = c.status;
    statusBadge.className = `status status-${c.status}`;
    const metrics = [
      ['total_mean_power_w', 'Mean power [W]'], ['energy_j', 'Energy [J]'],
      ['total_mean_abs_current_a', 'Mean |I| [A]'], ['cost', 'Cost [–]'],
    ];
    const head = h('tr', {}, ['Robot (its run)', 'Architecture', 'Mode', 'Model', 'Friction law', 'Sample rate [Hz]', 'Status'].map((t) => h('th', { scope: 'col', class: 'left' }, t)),
      metrics.map(([, t]) => h('th', { scope: 'col' }, t)), h('th', { scope: 'col' }, 'Mean power vs the first'));
    const body = c.rows.map((row, k) => h('tr', { dataset: { runId: row.run_id } },
      // The run's link first in the row: never scrolled out of sight.
      h('td', { class: 'left wrap', dataset: { col: 'robot' } }, h('a', { href: `#/runs/${row.run_id}`, title: `run ${row.run_id}`, 'aria-label': `${row.robot}: run ${shortId(row.run_id)}` }, row.robot)),
      h('td', { class: 'left', dataset: { col: 'architecture' } }, row.architecture),
      h('td', { class: 'left', dataset: { col: 'mode' } }, row.mode),
      h('td', { class: 'left', dataset: { col: 'model' } }, modelName(row.model)),
      h('td', { class: `left${row.friction_note ? ' fallback' : ''}`, dataset: { col: 'friction' }, title: row.friction_note || null },
        row.friction ?? '—', row.friction_note ? h('span', { class: 'fallback-note' }, ` (fell back from ${row.requested_friction})`) : null),
      h('td', { class: 'left', dataset: { col: 'sample_hz' } }, formatNumber(row.sample_hz, 6)),
      h('td', { class: 'left' }, h('span', { class: `status status-${row.status}`, text: row.status })),
      metrics.map(([key]) => h('td', { dataset: { col: key } }, formatNumber(row[key], 4))),
      h('td', { dataset: { col: 'reduction_pct' } }, k === 0 ? 'baseline' : formatReduction(row.reduction_pct, 1))));
    const main = h('table', { class: 'data comparison-table', id: 'architecture-table' },
      h('caption', {}, 'Architectures on the same path. Mean input power against the first row: (first row − row) / first row, said as “less” or “more”.'),
      h('thead', {}, head), h('tbody', {}, body));

    // Every metric's change relative to the baseline (top-level reduction_pct).
    const red = c.reduction_pct || {};
    const baseline = red.baseline_run_id;
    const redTable = baseline ? h('table', { class: 'data', id: 'reduction-table' },
      h('caption', {}, `Each metric against the first row (${c.rows.find((r) => r.run_id === baseline)?.robot || shortId(baseline)})`),
      h('thead', {}, h('tr', {}, h('th', { scope: 'col', class: 'left' }, 'Robot · mode'), metrics.map(([, t]) => h('th', { scope: 'col' }, t.replace(/ \[.*\]/, ''))))),
      h('tbody', {}, c.rows.map((row) => h('tr', { dataset: { runId: row.run_id } },
        h('td', { class: 'left' }, `${row.robot} · ${row.mode}`),
        metrics.map(([key]) => h('td', { dataset: { col: key } }, row.run_id === baseline ? 'baseline' : formatReduction(red[key]?.[row.run_id], 1))))))) : null;
    tableBox.replaceChildren(h('h2', {}, 'Architecture table'), verdict(c), differsNotice(c), h('div', { class: 'table-scroll' }, main), redTable ? h('div', { class: 'table-scroll' }, redTable) : null);
  }

  async function drawPlots(c) {
    plots.replaceChildren(h('h2', {}, 'Total input power of each run'));
    const finished = c.rows.filter((r) => r.status === 'done');
    if (!finished.length) {
      plots.append(emptyState('No run finished, so there is nothing to plot.'));
      return;
    }
    const labels = finished.map((r) => `${r.robot} · ${r.mode} [W]`);
    await timePlot(plots, {
      title: 'Total input power', yLabel: 'power [W]', labels, id: 'plot-power-overlay',
      figureUrl: `${url}/figures/power`,
      fetchData: async ({ fromS, toS, widthPx, signal: s }) => {
        // Each run gets the budget of a whole plot: the merge adds interpolated points only.
        const query = windowQuery({ fromS, toS, widthPx });
        query.set('columns', 't_s,p_w');
        const answers = await Promise.all(finished.map(async (r) => {
          const b = await get(`/api/runs/${r.run_id}/series?${query}`, { signal: s }).catch((err) => {
            throw err.name === 'AbortError' ? err : new Error(`series of ${shortId(r.run_id)}: ${err.message}`);
          });
          let x = b.data.t_s || [];
          let y = b.data.p_w || [];
          // Servers without windowed series send everything: cut the window here.
          if (Number.isFinite(fromS) && Number.isFinite(toS)) {
            const keep = x.map((t, k) => (t >= fromS && t <= toS ? k : -1)).filter((k) => k >= 0);
            x = keep.map((k) => x[k]);
            y = keep.map((k) => y[k]);
          }
          return { x, y, total: b.total_samples ?? b.samples };
        }));
        const merged = mergeSeries(answers);
        return { ...merged, totalSamples: answers.reduce((s, a) => s + (a.total || 0), 0) };
      },
    });
    plots.append(h('h2', {}, 'Server figures'), h('div', { class: 'figures-grid' }, FIGURES.map(([fig, title]) => serverFigure(`${url}/figures/${fig}`, title))));
  }
}
