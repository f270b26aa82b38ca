// One sweep (issue 18 item 3), `#/sweeps/ID`: its status and counts, a progress bar while
// it runs (GET /api/sweeps/ID?rows=false, polled: sweeps have no event stream), Cancel,
// Delete, and the results so far on demand; once it has ended, the results table (GET
// /api/sweeps/ID/table?format=json) in its own scroll box with the CSV link, and the plot
// of any summary column (y) against any varied parameter (x), points only, one series per
// value of another parameter. Failed runs are listed with their error, not plotted.
// "New sweep from this one" opens the form filled from its request.
import { del, get, post } from '../lib/api.js';
import { emptyState, errorState, field, h, pageHeader, progressBar, setProgress } from '../lib/dom.js';
import { formatNumber, formatTimestamp, shortId } from '../lib/format.js';
import { timePlot } from '../lib/plot.js';
import {
  axisLabel, defaultY, groupablePaths, isFinal, numericPaths, scatterData, tableParts,
} from '../lib/sweeps.js';

export const name = 'sweep';

/** Rows of the results table drawn at a time (the CSV has them all). */
const TABLE_PAGE = 200;

export default async function render(main, { params, signal }) {
  const [id] = params;
  const url = `/api/sweeps/${encodeURIComponent(id)}`;
  const cleanups = [];
  let sweep;
  try {
    sweep = await get(`${url}?rows=false`, { signal });
  } catch (err) {
    if (err.name === 'AbortError') throw err;
    main.append(pageHeader(`Sweep ${shortId(id)}`),
      errorState(err.status === 404 ? `There is no sweep ${id}.` : `Could not load the sweep: ${err.message}`, h('a', { href: '#/sweeps' }, 'All sweeps')));
    return undefined;
  }
  main.append(pageHeader(sweep.label ? `Sweep: ${sweep.label}` : `Sweep ${shortId(id)}`,
    h('a', { class: 'button', href: '#/sweeps' }, 'All sweeps'),
    h('a', { class: 'button', href: `#/sweeps/new?from=${encodeURIComponent(id)}`, id: 'sweep-again' }, 'New sweep from this one'),
    h('a', { class: 'button', href: '#/sweeps/new' }, 'New sweep')));

  const badge = h('span', { class: `status status-${sweep.status}`, id: 'sweep-status', text: sweep.status });
  const counts = h('span', { id: 'sweep-counts' });
  const bar = progressBar(sweep.progress, 'progress of the sweep');
  bar.id = 'sweep-progress';
  const cancel = h('button', { type: 'button', class: 'danger', id: 'sweep-cancel' }, 'Cancel');
  const remove = h('button', { type: 'button', class: 'danger', id: 'sweep-delete' }, 'Delete');
  const partial = h('button', { type: 'button', id: 'sweep-partial' }, 'Show the results so far');
  const note = h('p', { id: 'sweep-note', class: 'muted', 'aria-live': 'polite' });
  const results = h('section', { id: 'sweep-results', 'aria-labelledby': 'sweep-results-title' });
  main.append(
    h('p', { class: 'muted' }, badge, ` · created ${formatTimestamp(sweep.created_at)} · varied: `,
      sweep.paths.map((p, k) => [k ? ', ' : '', h('code', {}, p)]), ` · ${sweep.store_series ? 'series stored' : 'summaries only'}`),
    h('div', { class: 'actions sweep-live' }, bar, counts, cancel, partial, remove),
    note, results);

  const show = (s) => {
    sweep = s;
    badge.textContent = s.status;
    badge.className = `status status-${s.status}`;
    setProgress(bar, s.progress);
    counts.textContent = `${s.done + s.failed + s.cancelled} of ${s.runs} finished: ${s.done} done, ${s.failed} failed, ${s.cancelled} cancelled`
      + (s.running ? `, ${s.running} running` : '') + (s.queued ? `, ${s.queued} queued` : '');
    cancel.hidden = isFinal(s.status);
    partial.hidden = isFinal(s.status);
  };
  show(sweep);

  cancel.addEventListener('click', async () => {
    cancel.disabled = true;
    try {
      show(await post(`${url}/cancel`, {}));
      note.textContent = 'Cancelled: its queued runs will not run; running ones stop at their next step.';
    } catch (err) {
      note.textContent = err.code === 'sweep_finished' ? 'Every run had already finished.' : `Could not cancel: ${err.message}`;
    } finally {
      cancel.disabled = false;
    }
  });
  // Deleting drops every run of the sweep: the button asks once more.
  let armed = false;
  remove.addEventListener('click', async () => {
    if (!armed) {
      armed = true;
      remove.textContent = `Delete the sweep and its ${sweep.runs} runs`;
      note.textContent = 'Click again to delete; the runs and their series go too.';
      return;
    }
    remove.disabled = true;
    try {
      await del(url);
      location.hash = '#/sweeps';
    } catch (err) {
      remove.disabled = false;
      note.textContent = `Could not delete: ${err.message}`;
    }
  });

  // Polled until it ends; then the results. The page is ready with the live part drawn.
  let timer = null;
  let stopped = false;
  cleanups.push(() => { stopped = true; clearTimeout(timer); });
  // Drawn one at a time (the results so far, then the final ones), the plot's choices kept.
  const owner = { destroy: null, choice: {} };
  cleanups.push(() => owner.destroy?.());
  let drawing = Promise.resolve();
  const drawn = () => {
    drawing = drawing.then(() => drawResults(results, url, sweep, { signal, owner })).catch((err) => {
      if (err.name !== 'AbortError') results.replaceChildren(errorState(`Could not load the results: ${err.message}`));
    });
    return drawing;
  };
  partial.addEventListener('click', () => { partial.textContent = 'Refresh the results so far'; drawn(); });
  if (isFinal(sweep.status)) {
    await drawn();
  } else {
    results.append(emptyState('The results table and the plot appear when every run has finished (or now: “Show the results so far”).'));
    const poll = async () => {
      if (stopped) return;
      try {
        show(await get(`${url}?rows=false`, { signal }));
      } catch (err) {
        if (err.name === 'AbortError' || stopped) return;
        if (err.status === 404) { note.textContent = 'The sweep was deleted.'; return; }
      }
      if (isFinal(sweep.status)) drawn();
      else timer = setTimeout(poll, 700);
    };
    timer = setTimeout(poll, 500);
  }
  return () => { for (const c of cleanups) c(); };
}

async function drawResults(box, url, sweep, { signal, owner }) {
  const table = await get(`${url}/table?format=json`, { signal });
  owner.destroy?.();
  owner.destroy = null;
  // The errors of failed runs come with the sweep's rows (the table has no error column).
  let errors = new Map();
  if (sweep.failed > 0) {
    const full = await get(url, { signal });
    errors = new Map(full.rows.filter((r) => r.error).map((r) => [r.run_id, r.error]));
  }
  const paths = sweep.paths;
  const { summary } = tableParts(table, paths);
  box.replaceChildren(h('h2', { id: 'sweep-results-title' }, 'Results'));
  if (!table.rows.length) {
    box.append(emptyState('The sweep has no runs left.'));
    return;
  }

  // --- the plot -------------------------------------------------------------------------
  const xs = numericPaths(table, paths);
  const plotBox = h('div', { id: 'sweep-plot-box' });
  const plotNote = h('p', { id: 'sweep-plot-note', class: 'hint' });
  if (!summary.length || !xs.length) {
    box.append(emptyState(summary.length ? 'No varied parameter is a number: nothing to plot against.' : 'No run has finished: nothing to plot.'));
  } else {
    const ySelect = h('select', { id: 'sweep-y', name: 'y' }, summary.map((c) => h('option', { value: c }, axisLabel(c))));
    ySelect.value = summary.includes(owner.choice.y) ? owner.choice.y : defaultY(summary);
    const xSelect = h('select', { id: 'sweep-x', name: 'x' }, xs.map((p) => h('option', { value: p }, axisLabel(p))));
    if (xs.includes(owner.choice.x)) xSelect.value = owner.choice.x;
    const bySelect = h('select', { id: 'sweep-by', name: 'by' });
    // `keep`: the choice of an earlier drawing of these results ('' = one series).
    const fillBy = (keep) => {
      const options = groupablePaths(table, paths, xSelect.value);
      const was = keep !== undefined ? keep : bySelect.value;
      bySelect.replaceChildren(h('option', { value: '' }, 'one series'), ...options.map((p) => h('option', { value: p }, p)));
      // Two varied parameters: one series per value of the other, unless asked otherwise.
      bySelect.value = options.includes(was) || keep === '' ? was : paths.length === 2 && options.length === 1 ? options[0] : '';
    };
    fillBy(owner.choice.by);
    box.append(h('div', { class: 'grid sweep-plot-controls' },
      field('Plot (y)', ySelect), field('against (x)', xSelect), field('one series per value of', bySelect)), plotBox, plotNote);
    let current = null;
    let drawing = Promise.resolve();
    const draw = () => {
      owner.choice = { y: ySelect.value, x: xSelect.value, by: bySelect.value };
      drawing = drawing.then(async () => {
        current?.destroy();
        current = null;
        plotBox.replaceChildren();
        const data = scatterData(table, { x: xSelect.value, y: ySelect.value, by: bySelect.value || undefined });
        const left = Object.entries(data.left).map(([s, n]) => `${n} ${s}`).join(', ');
        plotNote.textContent = `${data.plotted} run${data.plotted === 1 ? '' : 's'} plotted${left ? `; not plotted: ${left} (see the table)` : ''}.`;
        current = await timePlot(plotBox, {
          id: 'sweep-plot',
          title: `${ySelect.value} against ${xSelect.value}`,
          xLabel: axisLabel(xSelect.value),
          yLabel: axisLabel(ySelect.value),
          labels: data.labels,
          scatter: true,
          noun: 'runs',
          fetchData: async ({ fromS, toS }) => {
            if (fromS === undefined) return { x: data.x, ys: data.ys };
            const keep = data.x.map((x) => x >= fromS && x <= toS);
            return { x: data.x.filter((_, k) => keep[k]), ys: data.ys.map((ys) => ys.filter((_, k) => keep[k])) };
          },
        });
        const el = document.getElementById('sweep-plot');
        if (el) el.dataset.y = ySelect.value;
      }).catch((err) => { plotBox.replaceChildren(errorState(`Could not draw the plot: ${err.message}`)); });
      return drawing;
    };
    ySelect.addEventListener('change', draw);
    xSelect.addEventListener('change', () => { fillBy(); draw(); });
    bySelect.addEventListener('change', draw);
    owner.destroy = () => { current?.destroy(); current = null; };
    await draw();
  }

  // --- the table ----------------------------------------------------------------------
  const csv = `${url}/table?format=csv`;
  const tbody = h('tbody');
  const more = h('button', { type: 'button', id: 'sweep-more-rows' }, `Show ${TABLE_PAGE} more rows`);
  const failed = table.rows.filter((r) => r[1] === 'failed').length;
  const errorColumn = errors.size > 0;
  box.append(
    h('h3', {}, 'Table'),
    h('p', { class: 'actions' },
      h('a', { class: 'button', id: 'sweep-csv', href: csv, download: `sweep-${sweep.id}.csv` }, 'Download the table (CSV)'),
      h('span', { class: 'muted' }, `${table.rows.length} runs × ${table.columns.length} columns${failed ? `; ${failed} failed, with their error` : ''}`)),
    // Dozens of columns and up to 100 000 rows: the table scrolls in its own box, both ways.
    h('div', { class: 'sweep-table-box', tabindex: 0, role: 'region', 'aria-label': 'Results table (scrolls)' },
      h('table', { class: 'data', id: 'sweep-table' },
        h('caption', { text: 'One row per run, in the order the sweep expanded; a run not done has no summary.' }),
        h('thead', {}, h('tr', {}, table.columns.map((c, k) => h('th', { scope: 'col', class: k < 2 ? 'left' : null }, c)),
          errorColumn ? h('th', { scope: 'col', class: 'left' }, 'error') : null)),
        tbody)),
    h('p', {}, more));
  let shown = 0;
  const addRows = () => {
    const upto = Math.min(table.rows.length, shown + TABLE_PAGE);
    for (; shown < upto; shown++) tbody.append(tableRow(table, table.rows[shown], errorColumn ? errors : null));
    more.hidden = shown >= table.rows.length;
  };
  more.addEventListener('click', addRows);
  addRows();
  // Which state of the sweep these results show (the tests wait for the final one).
  box.dataset.drawn = sweep.status;
}

function tableRow(table, row, errors) {
  const [runId, status] = row;
  return h('tr', { dataset: { runId, status } },
    row.map((v, k) => {
      if (k === 0) return h('td', { class: 'left', dataset: { col: 'run_id' } }, h('a', { href: `#/runs/${v}`, title: v }, shortId(v)));
      if (k === 1) return h('td', { class: 'left', dataset: { col: 'status' } }, h('span', { class: `status status-${v}`, text: v }));
      const text = typeof v === 'number' ? formatNumber(v, 6) : v === null ? '—' : String(v);
      // The exact value for whoever reads the page's data (the tests compare the plot with it).
      return h('td', { dataset: { col: table.columns[k], value: JSON.stringify(v) } }, text);
    }),
    errors ? h('td', { class: 'left wrap sweep-error', dataset: { col: 'error' } }, errors.get(runId)?.message || '') : null);
}
