// Comparisons: every stored comparison, newest first (GET /api/comparisons, paged by
// cursor), with what it compared, its status, whether its rows are like for like and which
// row draws the least power; each links to its page (#/comparisons/ID).
import { get } from '../lib/api.js';
import { emptyState, errorState, h, pageHeader } from '../lib/dom.js';
import { formatQuantity, formatTimestamp, shortId } from '../lib/format.js';

export const name = 'comparisons';

const SETTINGS = { model: 'model', friction: 'friction law', mode: 'driving mode', sample_hz: 'sample rate' };

/** A row as the list names it: its architecture, with robot and mode when they tell rows apart. */
function rowName(c, r) {
  const same = c.rows.filter((x) => x.architecture === r.architecture).length > 1;
  return same ? `${r.architecture} (${r.robot}, ${r.mode})` : r.architecture;
}

/** The row with the lowest mean input power among the finished ones, or null. */
export function leastPower(c) {
  let best = null;
  for (const r of c.rows || []) {
    if (Number.isFinite(r.total_mean_power_w) && (!best || r.total_mean_power_w < best.total_mean_power_w)) best = r;
  }
  return best;
}

export default async function render(main, { signal }) {
  const list = h('div', { id: 'comparisons-list' });
  main.append(pageHeader('Comparisons', h('a', { class: 'button primary', href: '#/new?kind=comparison' }, 'New comparison')), list);

  async function load(cursor) {
    let page;
    try {
      const q = new URLSearchParams({ limit: '20' });
      if (cursor) q.set('cursor', cursor);
      page = await get(`/api/comparisons?${q}`, { signal });
    } catch (err) {
      if (err.name === 'AbortError') return;
      list.replaceChildren(errorState(`Could not load the comparisons: ${err.message}`));
      return;
    }
    if (!cursor && !page.items.length) {
      list.replaceChildren(emptyState('No comparisons yet. A comparison runs one path with several robots and driving modes.',
        h('a', { class: 'button primary', href: '#/new?kind=comparison' }, 'New comparison')));
      return;
    }
    let tbody = list.querySelector('tbody');
    if (!tbody) {
      tbody = h('tbody');
      list.replaceChildren(h('div', { class: 'table-scroll' }, h('table', { class: 'data', id: 'comparisons-table' },
        h('caption', { text: 'Comparisons, newest first' }),
        h('thead', {}, h('tr', {}, ['Comparison', 'Label', 'Status', 'Rows (architecture)', 'Like for like', 'Least power', 'Created'].map((t, k) =>
          h('th', { scope: 'col', class: k !== 5 ? 'left' : null }, t)))),
        tbody)));
    }
    for (const c of page.items) tbody.append(row(c));
    list.querySelector('.more')?.remove();
    if (page.next_cursor) {
      list.append(h('p', { class: 'more' }, h('button', { type: 'button', onclick: () => load(page.next_cursor) }, 'Show older comparisons')));
    }
  }

  function row(c) {
    const best = leastPower(c);
    const differs = c.differs || [];
    return h('tr', { dataset: { comparisonId: c.id, status: c.status } },
      h('td', { class: 'left' }, h('a', { href: `#/comparisons/${c.id}` }, shortId(c.id))),
      h('td', { class: 'left wrap', dataset: { col: 'label' } }, c.label || h('span', { class: 'muted' }, '—')),
      h('td', { class: 'left' }, h('span', { class: `status status-${c.status}`, text: c.status })),
      h('td', { class: 'left wrap', dataset: { col: 'rows' } }, c.rows.map((r) => rowName(c, r)).join(', ')),
      h('td', { class: 'left wrap', dataset: { col: 'differs' } }, differs.length ? `no: ${differs.map((k) => SETTINGS[k] || k).join(', ')} differ` : 'yes'),
      h('td', { dataset: { col: 'least_power' } }, best ? `${rowName(c, best)}: ${formatQuantity(best.total_mean_power_w, 'W')}` : '—'),
      h('td', { class: 'left' }, formatTimestamp(c.created_at)));
  }

  await load();
}
