// Runs: every simulation with its status, live progress (SSE) for queued and running
// work, filters by status and label, paging, delete. A sweep's runs are hidden unless
// asked for (issue 29 item 9: 11 000 sweep runs must not bury a user's own), and runs can
// be ticked and compared side by side (`#/runs/compare?ids=…`).
import { del, followRun, get } from '../lib/api.js';
import { emptyState, errorState, field, h, pageHeader, progressBar, setProgress } from '../lib/dom.js';
import { formatDuration, formatQuantity, formatTimestamp, shortId } from '../lib/format.js';

export const name = 'runs';

/** At most this many live event streams (browsers allow ~6 connections per host). */
const MAX_STREAMS = 4;

/** At most this many runs compared side by side (one plot's palette). */
export const MAX_COMPARED = 8;

export default async function render(main, { query, signal }) {
  const status = h('select', { name: 'status' },
    ['', 'queued', 'running', 'done', 'failed', 'cancelled'].map((s) => h('option', { value: s }, s || 'any')));
  status.value = query.get('status') || '';
  const label = h('input', { type: 'search', name: 'label', value: query.get('label') || '', placeholder: 'part of a label' });
  const sweeps = h('input', { type: 'checkbox', name: 'sweeps', id: 'show-sweep-runs' });
  sweeps.checked = query.get('sweeps') === 'include';
  const filters = h('form', { class: 'filters grid', role: 'search', 'aria-label': 'Filter runs' },
    field('Status', status), field('Label', label),
    h('div', { class: 'field checkbox' }, h('label', { for: 'show-sweep-runs' }, sweeps, ' Show the runs of sweeps')),
    h('div', { class: 'field' }, h('button', { type: 'submit' }, 'Filter')));
  const compare = h('button', { type: 'button', id: 'compare-selected', disabled: true }, 'Compare selected');
  const compareHint = h('span', { class: 'muted', id: 'compare-hint' }, `Tick 2 to ${MAX_COMPARED} runs to compare them side by side.`);
  const list = h('div', { id: 'runs-list' });
  main.append(pageHeader('Runs', h('a', { class: 'button primary', href: '#/new' }, 'New run or comparison')), filters,
    h('p', { class: 'compare-bar' }, compare, ' ', compareHint), list);

  filters.addEventListener('submit', (e) => {
    e.preventDefault();
    const q = new URLSearchParams();
    if (status.value) q.set('status', status.value);
    if (label.value.trim()) q.set('label', label.value.trim());
    if (sweeps.checked) q.set('sweeps', 'include');
    location.hash = `#/runs${q.toString() ? `?${q}` : ''}`;
  });

  // The ticked runs, in the order they were ticked (the first is the comparison's baseline).
  const selected = [];
  const updateCompare = () => {
    compare.disabled = selected.length < 2 || selected.length > MAX_COMPARED;
    compare.textContent = selected.length ? `Compare selected (${selected.length})` : 'Compare selected';
    compareHint.textContent = selected.length > MAX_COMPARED ? `At most ${MAX_COMPARED} runs at once: untick ${selected.length - MAX_COMPARED}.`
      : `Tick 2 to ${MAX_COMPARED} runs to compare them side by side.`;
  };
  compare.addEventListener('click', () => {
    location.hash = `#/runs/compare?ids=${selected.map(encodeURIComponent).join(',')}`;
  });

  const streams = new Map();
  const closeAll = () => { for (const close of streams.values()) close(); streams.clear(); };
  let pollTimer = null;

  // The label filter matches any part of a label, in any case (the API's `label` is an
  // exact match): the pages of runs are filtered here, up to PAGES_PER_LOAD pages a load.
  const needle = label.value.trim().toLowerCase();
  const matches = (run) => !needle || String(run.label || '').toLowerCase().includes(needle);

  async function load(cursor) {
    let page = { items: [], next_cursor: cursor };
    try {
      for (let n = 0; n < (needle ? 10 : 1); n++) {
        const q = new URLSearchParams({ limit: '50', sweeps: sweeps.checked ? 'include' : 'exclude' });
        if (status.value) q.set('status', status.value);
        if (page.next_cursor) q.set('cursor', page.next_cursor);
        const next = await get(`/api/runs?${q}`, { signal });
        page = { items: [...page.items, ...next.items.filter(matches)], next_cursor: next.next_cursor };
        if (!page.next_cursor || page.items.length >= 50) break;
      }
    } catch (err) {
      if (err.name === 'AbortError') return;
      list.replaceChildren(errorState(`Could not load the runs: ${err.message}`));
      return;
    }
    if (!cursor) list.replaceChildren();
    if (!page.items.length && !cursor) {
      // Only sweep runs hidden: say so; a store with no run at all gets the first-visit state.
      const onlySweeps = !needle && !status.value && !sweeps.checked
        && (await get('/api/runs?limit=1', { signal }).catch(() => ({ items: [] }))).items.length > 0;
      if (needle || status.value || onlySweeps) {
        const what = [needle ? `the label “${label.value.trim()}”` : '', status.value ? `the status ${status.value}` : ''].filter(Boolean).join(' and ');
        list.append(emptyState(what ? `No run matches ${what}${sweeps.checked ? '' : ' outside sweeps'}.` : 'No run outside sweeps yet: every stored run belongs to a sweep.',
          h('a', { class: 'button', href: '#/runs?sweeps=include' }, 'Show every run, with the sweeps’')));
        if (page.next_cursor) list.append(h('p', { class: 'more' }, h('button', { type: 'button', onclick: () => load(page.next_cursor) }, 'Search older runs')));
        return;
      }
      list.append(emptyState('No runs yet. Launch one from a bundled scenario, or compare robots on a path.',
        h('a', { class: 'button primary', href: '#/new' }, 'New run or comparison')));
      return;
    }
    let tbody = list.querySelector('tbody');
    if (!tbody) {
      tbody = h('tbody');
      // The table scrolls in its own box: long labels never widen the page (issue 15).
      list.append(h('div', { class: 'table-scroll' }, h('table', { class: 'data', id: 'runs-table' },
        h('caption', { text: 'Runs, newest first' }),
        h('thead', {}, h('tr', {}, h('th', { scope: 'col' }, h('span', { class: 'visually-hidden' }, 'Select')), ['Run', 'Scenario / label', 'Status', 'Progress', 'Created', 'Compute', 'Energy', 'Mean power', ''].map((t, k) =>
          h('th', { scope: 'col', class: k < 3 ? 'left' : null }, t)))),
        tbody)));
    }
    for (const run of page.items) tbody.append(row(run));
    list.querySelector('.more')?.remove();
    if (page.next_cursor) {
      list.append(h('p', { class: 'more' }, h('button', { type: 'button', onclick: () => load(page.next_cursor) }, 'Show older runs')));
    }
  }

  function row(run) {
    const bar = progressBar(run.status === 'done' ? 1 : run.progress, `progress of run ${run.id}`);
    const badge = h('span', { class: `status status-${run.status}`, text: run.status });
    const energy = h('td', {}, formatQuantity(run.summary?.total?.energy_j, 'J'));
    const power = h('td', {}, formatQuantity(run.summary?.total?.mean_power_w, 'W'));
    const remove = h('button', { type: 'button', class: 'danger', 'aria-label': `Delete run ${run.id}` }, 'Delete');
    const tick = h('input', { type: 'checkbox', class: 'select-run', 'aria-label': `Select run ${run.id} to compare` });
    tick.checked = selected.includes(run.id);
    tick.addEventListener('change', () => {
      const at = selected.indexOf(run.id);
      if (tick.checked && at < 0) selected.push(run.id);
      if (!tick.checked && at >= 0) selected.splice(at, 1);
      updateCompare();
    });
    const tr = h('tr', { dataset: { runId: run.id, status: run.status } },
      h('td', {}, tick),
      h('td', { class: 'left' }, h('a', { href: `#/runs/${run.id}` }, shortId(run.id)),
        run.comparison_id ? h('span', {}, ' · ', h('a', { href: `#/comparisons/${run.comparison_id}` }, 'comparison')) : null,
        run.sweep_id ? h('span', {}, ' · ', h('a', { href: `#/sweeps/${run.sweep_id}` }, 'sweep')) : null),
      h('td', { class: 'left wrap' }, run.scenario || h('span', { class: 'muted' }, 'inline robot'), run.label ? ` · ${run.label}` : ''),
      h('td', { class: 'left' }, badge),
      h('td', {}, bar),
      h('td', {}, formatTimestamp(run.created_at)),
      h('td', {}, run.compute_ms != null ? formatDuration(run.compute_ms / 1000) : '—'),
      energy, power,
      h('td', {}, remove));
    remove.addEventListener('click', async () => {
      if (!confirm(`Delete run ${shortId(run.id)} and its series?`)) return;
      try {
        await del(`/api/runs/${run.id}`);
        streams.get(run.id)?.();
        tr.remove();
      } catch (err) {
        alert(`Could not delete: ${err.message}`);
      }
    });
    const live = run.status === 'queued' || run.status === 'running';
    if (live && streams.size < MAX_STREAMS) {
      streams.set(run.id, followRun(run.id, (kind, data) => {
        if (!data) return;
        if (kind === 'progress') {
          setProgress(bar, data.progress);
          badge.textContent = data.status;
          badge.className = `status status-${data.status}`;
          tr.dataset.status = data.status;
          return;
        }
        streams.delete(run.id);
        tr.replaceWith(row(data));
      }));
    } else if (live && !pollTimer) {
      // Beyond the stream budget, refresh the page of runs every second.
      pollTimer = setInterval(() => { if (!streams.size) { clearInterval(pollTimer); pollTimer = null; load(); } }, 1000);
    }
    return tr;
  }

  await load();
  return () => { closeAll(); if (pollTimer) clearInterval(pollTimer); };
}

