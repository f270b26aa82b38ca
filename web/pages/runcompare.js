// Runs side by side (issue 29 item 9, like MLflow's "compare runs"): the runs ticked on
// the runs page, one column each, with their settings (only those that differ, and the
// common ones folded), their summaries with each figure against the first run, and their
// total power and cumulative energy overlaid on one time axis. `#/runs/compare?ids=a,b`.
import { get } from '../lib/api.js';
import { emptyState, errorState, h, pageHeader } from '../lib/dom.js';
import { formatChange, formatNumber, shortId } from '../lib/format.js';
import { timePlot } from '../lib/plot.js';
import { windowQuery } from '../lib/series.js';
import { mergeSeries } from '../lib/comparisonplot.js';
import { MAX_COMPARED } from './runs.js';
import { settingsDiff } from '../lib/runcompare.js';

export const name = 'run-compare';

/** The summary's figures compared, with their units (MODEL.md 4 and 5). */
export const COMPARED_FIGURES = [
  { label: 'Duration [s]', of: (r) => r.summary?.duration_s },
  { label: 'Distance [m]', of: (r) => r.summary?.distance_m },
  { label: 'Energy, U·∫Σ|I| dt [J]', of: (r) => r.summary?.total?.energy_j },
  { label: 'Bus energy, ∫U·I dt [J]', of: (r) => r.summary?.supply?.bus_energy_j },
  { label: 'Mean power [W]', of: (r) => r.summary?.total?.mean_power_w },
  { label: 'Peak power [W]', of: (r) => r.summary?.total?.peak_power_w },
  { label: 'Mean |I| [A]', of: (r) => r.summary?.total?.mean_abs_current_a },
  { label: 'Charge [A·s]', of: (r) => r.summary?.total?.charge_as },
  { label: 'Cost [–]', of: (r) => r.summary?.cost?.value },
];

function shown(value) {
  if (value === undefined) return '—';
  if (typeof value === 'number') return formatNumber(value, 6);
  if (typeof value === 'string') return value.length > 60 ? `${value.slice(0, 57)}…` : value;
  const text = JSON.stringify(value);
  return text.length > 60 ? `${text.slice(0, 57)}…` : text;
}

export default async function render(main, { query, signal }) {
  const ids = (query.get('ids') || '').split(',').map((s) => s.trim()).filter(Boolean);
  main.append(pageHeader('Compare runs', h('a', { class: 'button', href: '#/runs' }, 'Back to the runs')));
  if (ids.length < 2 || ids.length > MAX_COMPARED) {
    main.append(emptyState(`Tick 2 to ${MAX_COMPARED} runs on the runs page to compare them (${ids.length} given).`,
      h('a', { class: 'button primary', href: '#/runs' }, 'Choose runs')));
    return undefined;
  }
  let runs;
  try {
    runs = await Promise.all(ids.map((id) => get(`/api/runs/${encodeURIComponent(id)}`, { signal })));
  } catch (err) {
    if (err.name === 'AbortError') return undefined;
    main.append(errorState(err.status === 404 ? `One of the runs is gone: ${err.message}` : `Could not load the runs: ${err.message}`,
      h('a', { href: '#/runs' }, 'Back to the runs')));
    return undefined;
  }
  const name = (r) => `${shortId(r.id)} · ${r.label || r.scenario || 'inline robot'}`;
  const head = h('tr', {}, h('th', { scope: 'col', class: 'left' }, ''),
    runs.map((r, k) => h('th', { scope: 'col', dataset: { runId: r.id } }, h('a', { href: `#/runs/${r.id}` }, name(r)), k === 0 ? ' (baseline)' : '')));
  const statusRow = h('tr', {}, h('th', { scope: 'row', class: 'left' }, 'Status'),
    runs.map((r) => h('td', {}, h('span', { class: `status status-${r.status}`, text: r.status }))));
  const metaRows = [
    ['Model', (r) => r.result?.model],
    ['Architecture', (r) => r.result?.architecture],
    ['Supply [V]', (r) => r.result?.supply_v],
    ['Sample rate [Hz]', (r) => r.result?.sample_hz],
  ].map(([label, of]) => h('tr', {}, h('th', { scope: 'row', class: 'left' }, label), runs.map((r) => h('td', {}, shown(of(r) ?? undefined)))));
  const figureRows = COMPARED_FIGURES.filter((f) => runs.some((r) => Number.isFinite(f.of(r)))).map((f) => {
    const base = f.of(runs[0]);
    return h('tr', { dataset: { figure: f.label } }, h('th', { scope: 'row', class: 'left' }, f.label),
      runs.map((r, k) => {
        const v = f.of(r);
        const change = k > 0 && Number.isFinite(v) && Number.isFinite(base) && base !== 0 ? ((v - base) / Math.abs(base)) * 100 : null;
        return h('td', {}, Number.isFinite(v) ? formatNumber(v, 4) : '—', change !== null ? h('span', { class: 'muted' }, ` (${formatChange(change, 1)})`) : null);
      }));
  });
  main.append(h('section', { id: 'compare-summary' }, h('h2', {}, 'Summaries'),
    h('div', { class: 'table-scroll' }, h('table', { class: 'data', id: 'compare-table' },
      h('caption', {}, 'Each run’s figures; in brackets the change against the first run (the baseline).'),
      h('thead', {}, head), h('tbody', {}, statusRow, metaRows, figureRows)))));

  const { differ, same } = settingsDiff(runs.map((r) => r.request));
  const settingRow = ({ path, values }) => h('tr', { dataset: { path } }, h('th', { scope: 'row', class: 'left' }, h('code', {}, path)),
    values.map((v) => h('td', {}, shown(v))));
  main.append(h('section', { id: 'compare-settings' }, h('h2', {}, 'Settings'),
    differ.length ? h('div', { class: 'table-scroll' }, h('table', { class: 'data', id: 'settings-differ' },
      h('caption', {}, `${differ.length} setting${differ.length === 1 ? '' : 's'} in which the runs differ`),
      h('thead', {}, head.cloneNode(true)), h('tbody', {}, differ.map(settingRow))))
      : h('p', { id: 'settings-same' }, 'The runs were requested with the same settings.'),
    same.length ? h('details', {}, h('summary', {}, `${same.length} setting${same.length === 1 ? '' : 's'} all runs share`),
      h('div', { class: 'table-scroll' }, h('table', { class: 'data' }, h('tbody', {}, same.map(({ path, values }) => h('tr', {},
        h('th', { scope: 'row', class: 'left' }, h('code', {}, path)), h('td', {}, shown(values[0])))))))) : null));

  const plots = h('section', { id: 'compare-plots' }, h('h2', {}, 'Overlaid'));
  main.append(plots);
  const done = runs.filter((r) => r.status === 'done');
  if (done.length < 1) {
    plots.append(emptyState('No run is done, so there is nothing to plot.'));
    return undefined;
  }
  const labels = (unit) => done.map((r) => `${name(r)} [${unit}]`);
  // One request per run per zoom; each run's own time stamps merged on one axis.
  const overlay = (column) => async ({ fromS, toS, widthPx, signal: s }) => {
    const q = windowQuery({ fromS, toS, widthPx });
    q.set('columns', `t_s,${column}`);
    const answers = await Promise.all(done.map(async (r) => {
      const b = await get(`/api/runs/${r.id}/series?${q}`, { signal: s });
      return { x: b.data.t_s || [], y: b.data[column] || [], total: b.total_samples ?? b.samples };
    }));
    return { ...mergeSeries(answers), totalSamples: answers.reduce((sum, a) => sum + (a.total || 0), 0) };
  };
  try {
    await timePlot(plots, { title: 'Total input power', yLabel: 'power [W]', labels: labels('W'), id: 'compare-power', fetchData: overlay('p_w') });
    await timePlot(plots, { title: 'Cumulative energy', yLabel: 'energy [J]', labels: labels('J'), id: 'compare-energy', fetchData: overlay('e_j') });
  } catch (err) {
    if (err.name !== 'AbortError') plots.append(errorState(`Could not draw the plots: ${err.message}`));
  }
  return undefined;
}
