// A stored mode plan, reopened (issue 29 item 8): `GET /api/mode-plans/{id}` drawn as
// the decision page draws a new one, with each segment's reason; a queued or running plan
// shows its progress until it is done.
import { get } from '../lib/api.js';
import { emptyState, errorState, h, pageHeader, progressBar, setProgress } from '../lib/dom.js';
import { formatNumber, formatTimestamp, shortId } from '../lib/format.js';
import { planView } from '../lib/modeplan.js';

export const name = 'mode-plan';

const FINAL = ['done', 'failed', 'cancelled'];

/** The stored mode plans, newest first, as a table of links (`GET /api/mode-plans`). */
export async function modePlanList(signal) {
  const box = h('section', { id: 'mode-plan-list', 'aria-labelledby': 'mode-plan-list-title' },
    h('h2', { id: 'mode-plan-list-title' }, 'Stored mode plans (paper B, per segment)'));
  let page;
  try {
    page = await get('/api/mode-plans?limit=50', { signal });
  } catch (err) {
    if (err.name === 'AbortError') return box;
    box.append(errorState(`Could not list the mode plans: ${err.message}`));
    return box;
  }
  if (!page.items.length) {
    box.append(emptyState('No mode plan yet: plan one on the decision page.', h('a', { class: 'button', href: '#/decision' }, 'Decision')));
    return box;
  }
  box.append(h('div', { class: 'table-scroll' }, h('table', { class: 'data', id: 'mode-plans-table' },
    h('caption', {}, 'Mode plans, newest first'),
    h('thead', {}, h('tr', {}, ['Plan', 'Status', 'Robot', 'Segments', 'Precision [0–1]', 'Maneuverability [0–1]', 'Created'].map((t, k) => h('th', { scope: 'col', class: k < 3 ? 'left' : null }, t)))),
    h('tbody', {}, page.items.map((p) => h('tr', { dataset: { planId: p.id } },
      h('td', { class: 'left' }, h('a', { href: `#/mode-plans/${p.id}` }, shortId(p.id))),
      h('td', { class: 'left' }, h('span', { class: `status status-${p.status}`, text: p.status })),
      h('td', { class: 'left' }, p.architecture || '—'),
      h('td', {}, p.segments ?? '—'),
      h('td', {}, formatNumber(p.precision, 3)),
      h('td', {}, formatNumber(p.maneuverability, 3)),
      h('td', {}, formatTimestamp(p.created_at))))))));
  return box;
}

export default async function render(main, { params, signal }) {
  const [id] = params;
  if (!id) {
    main.append(pageHeader('Mode plans', h('a', { class: 'button primary', href: '#/decision' }, 'Plan on the decision page')));
    main.append(await modePlanList(signal));
    return undefined;
  }
  const url = `/api/mode-plans/${encodeURIComponent(id)}`;
  main.append(pageHeader(`Mode plan ${shortId(id)}`, h('a', { class: 'button', href: '#/mode-plans' }, 'All mode plans')));
  let plan;
  try {
    plan = await get(url, { signal });
  } catch (err) {
    if (err.name === 'AbortError') return undefined;
    main.append(errorState(err.status === 404 ? `There is no mode plan ${id}.` : `Could not load the mode plan: ${err.message}`,
      h('a', { href: '#/mode-plans' }, 'All mode plans')));
    return undefined;
  }
  if (plan.status && !FINAL.includes(plan.status) && !plan.segments) {
    const bar = progressBar(plan.progress || 0, 'progress of the mode plan');
    const live = h('p', { role: 'status' }, `${plan.status}… `, bar);
    main.append(live);
    try {
      while (!plan.segments && !FINAL.includes(plan.status)) {
        await new Promise((resolve) => setTimeout(resolve, 300));
        plan = await get(url, { signal });
        setProgress(bar, plan.segments ? 1 : plan.progress || 0);
      }
    } catch (err) {
      if (err.name !== 'AbortError') main.append(errorState(`Could not follow the mode plan: ${err.message}`));
      return undefined;
    }
    live.remove();
  }
  if (!plan.segments) {
    main.append(errorState(`The mode plan ${plan.status}${plan.error ? `: ${plan.error.message || plan.error}` : '.'}`));
    return undefined;
  }
  main.append(h('p', { class: 'muted' }, plan.created_at ? `Created ${formatTimestamp(plan.created_at)}. ` : '',
    'Each segment was simulated in both modes (quasi-static); the fuzzy system chose per segment. The mixed trajectory can be run as it is: ',
    h('code', {}, 'POST /api/runs'), '.'));
  main.append(planView({ ...plan, id }));
  return undefined;
}
