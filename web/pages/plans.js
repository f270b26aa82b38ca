// Energy-optimal motion (MODEL.md 11, issue 27): one path, one or more robots, a time
// budget → each robot's least bus energy and the speed profile that reaches it
// (`POST /api/plans/energy`), the saving against the section-6 trapezoid at the same
// time in words, the energy-time front of every robot on one plot with each one's T*
// marked, and the optimal speed profiles; below, the stored plans. `#/plans/ID` is one
// stored plan: its speed against the trapezoid, the path from above with the heading,
// each motor's current and power on both profiles, the fronts of every robot planned on
// the same path, "Simulate this profile" and the profile as CSV.
import { ApiError, del, get, post } from '../lib/api.js';
import { clearFieldErrors, emptyState, errorState, field, h, pageHeader, progressBar, setProgress, showFieldErrors } from '../lib/dom.js';
import { formatNumber, formatTimestamp, shortId } from '../lib/format.js';
import { frontsWithTStar, pairData, pathFigure, profileCsv } from '../lib/plans.js';
import { timePlot } from '../lib/plot.js';

export const name = 'plans';

/** The sentence a plan's saving reads as (`12 % less energy than the trapezoid at the same 9.6 s`). */
export function savingText(plan) {
  const pct = plan.saving_pct;
  const at = `${formatNumber(plan.time_s, 3)} s`;
  if (!(Math.abs(pct) >= 0.05)) return `as much energy as the trapezoid at the same ${at}: no other profile is feasible, or none is better`;
  return pct > 0 ? `${formatNumber(pct, 2)} % less energy than the trapezoid at the same ${at}` : `${formatNumber(-pct, 2)} % more energy than the trapezoid at the same ${at}`;
}

/** |v| of a commanded trajectory, as plot series: t and the speed, m/s. */
export function speedOf(trajectory) {
  const rows = trajectory?.commanded || [];
  return { t: rows.map((r) => r.t_s), v: rows.map((r) => Math.hypot(r.vx_m_s, r.vy_m_s)) };
}

/** The fronts of several plans on one x: every point its own x (sorted), null elsewhere. */
export function frontData(plans) {
  const points = [];
  plans.forEach((p, k) => { for (const f of p.front || []) points.push({ x: f.time_s, y: f.energy_j, k }); });
  points.sort((a, b) => a.x - b.x);
  return { x: points.map((p) => p.x), ys: plans.map((_, k) => points.map((p) => (p.k === k ? p.y : null))) };
}

export default async function render(main, { params = [], signal }) {
  if (params[0]) return renderPlan(main, params[0], signal);
  main.append(pageHeader('Energy-optimal motion'),
    h('p', { class: 'muted' }, 'Each robot\'s least bus energy on a path within a time, the speed profile that reaches it, and the energy-time front (MODEL.md 11). The papers compare robots on one imposed trapezoid; here each drives at its own best.'));
  let scenarios;
  try {
    scenarios = await get('/api/scenarios', { signal });
  } catch (err) {
    if (err.name === 'AbortError') throw err;
    main.append(errorState(`Could not load the scenarios: ${err.message}`));
    return undefined;
  }
  if (!scenarios.length) {
    main.append(emptyState('The server ships no scenarios to take a path from.'));
    return undefined;
  }
  const pathSelect = h('select', { id: 'plan-path', 'data-path': 'scenario' }, scenarios.map((s) => h('option', { value: s.name }, `${s.name} — ${s.title}`)));
  pathSelect.value = scenarios.some((s) => s.name === 'paperC-omni-square') ? 'paperC-omni-square' : scenarios[0].name;
  const robotBoxes = scenarios.map((s) => h('label', { class: 'inline' },
    h('input', { type: 'checkbox', name: 'robots', value: s.name, checked: s.name.startsWith('paperC-') }), ` ${s.name}`));
  const timeInput = h('input', { type: 'number', id: 'plan-time', step: 'any', min: 0, placeholder: 'none: each robot\'s T*', 'data-path': 'time_s' });
  const pointsInput = h('input', { type: 'number', id: 'plan-front-points', step: 1, min: 2, max: 200, value: '10', 'data-path': 'front.points' });
  const submit = h('button', { type: 'submit', class: 'primary', id: 'plan-launch' }, 'Plan');
  const status = h('div', { id: 'plan-status', 'aria-live': 'polite' });
  const form = h('form', { id: 'plan-form', novalidate: true },
    h('div', { class: 'grid' },
      field('Path (a scenario\'s trajectory)', pathSelect),
      field('Time budget', timeInput, { unit: 's', hint: 'Empty: each robot at its energy-optimal time T*.' }),
      field('Front points', pointsInput, { unit: '–' })),
    h('fieldset', {}, h('legend', {}, 'Robots (each scenario\'s robot on the chosen path)'), h('div', { class: 'robot-choices' }, robotBoxes)),
    h('div', { class: 'actions' }, submit), status);
  const result = h('section', { id: 'plan-result', 'aria-live': 'polite' });
  const stored = h('section', { id: 'plan-list' });
  // Paper B's driving-mode plans are plans too (issue 29 item 8): listed below, each
  // reopened at #/mode-plans/ID.
  const modePlans = h('section', { id: 'plan-mode-plans' });
  main.append(form, result, stored, modePlans);
  const listed = drawList(stored, signal);
  import('./modeplan.js').then(({ modePlanList }) => modePlanList(signal)).then((box) => modePlans.replaceWith(box)).catch(() => {});
  const plots = [];
  form.addEventListener('submit', async (e) => {
    e.preventDefault();
    clearFieldErrors(form);
    const robots = robotBoxes.map((l) => l.querySelector('input')).filter((i) => i.checked).map((i) => i.value);
    if (!robots.length) {
      showFieldErrors(form, { message: 'Choose at least one robot.', details: { errors: [{ path: 'scenario', message: 'choose at least one robot' }] } });
      return;
    }
    const path = scenarios.find((s) => s.name === pathSelect.value);
    const time = timeInput.value.trim() === '' ? undefined : Number(timeInput.value);
    submit.disabled = true;
    status.replaceChildren(h('p', { class: 'loading', text: `Planning ${robots.length} robot(s)…` }));
    for (const p of plots.splice(0)) p.destroy();
    result.replaceChildren();
    try {
      const plans = [];
      for (const robot of robots) {
        const body = { scenario: robot, path: path.trajectory, front: { points: Number(pointsInput.value) || 10 }, sample_hz: 200, dynamic_check: false };
        if (time !== undefined) body.time_s = time;
        const plan = await post('/api/plans/energy', body, { signal });
        plans.push({ ...plan, robot });
        status.replaceChildren(h('p', { class: 'loading', text: `Planned ${plans.length} of ${robots.length}…` }));
      }
      status.replaceChildren();
      await drawResult(result, plans, plots);
      drawList(stored, signal);
    } catch (err) {
      if (err.name === 'AbortError') return;
      status.replaceChildren();
      if (err instanceof ApiError) showFieldErrors(form, err);
      else status.append(errorState(err.message));
    } finally {
      submit.disabled = false;
    }
  });
  await listed;
  return () => { for (const p of plots) p.destroy(); };
}

/** The stored plans, newest first, each a link to its page. */
async function drawList(box, signal) {
  let page;
  try {
    page = await get('/api/plans/energy?limit=100', { signal });
  } catch (err) {
    if (err.name === 'AbortError') return;
    box.replaceChildren(h('h2', {}, 'Stored plans'), errorState(`Could not load the stored plans: ${err.message}`));
    return;
  }
  const rows = page.items.map((p) => h('tr', { dataset: { id: p.id } },
    h('th', { scope: 'row', class: 'left' }, h('a', { href: `#/plans/${p.id}` }, p.robot || shortId(p.id))),
    h('td', { class: 'left' }, p.status),
    h('td', {}, p.energy_j == null ? '–' : formatNumber(p.energy_j, 4)),
    h('td', {}, p.time_s == null ? '–' : formatNumber(p.time_s, 4)),
    h('td', {}, p.t_star_s == null ? '–' : formatNumber(p.t_star_s, 4)),
    h('td', {}, p.saving_pct == null ? '–' : formatNumber(p.saving_pct, 2)),
    h('td', { class: 'left' }, formatTimestamp(p.created_at))));
  box.replaceChildren(h('h2', {}, 'Stored plans'),
    page.items.length
      ? h('div', { class: 'table-scroll' }, h('table', { class: 'data', id: 'plan-list-table' },
        h('caption', {}, 'Every plan the server keeps, newest first: open one for its profiles, path, currents and powers'),
        h('thead', {}, h('tr', {}, ['Robot', 'Status', 'Least energy [J]', 'Time [s]', 'T* [s]', 'Saving [%]', 'Created'].map((t, k) => h('th', { scope: 'col', class: k < 2 || k === 6 ? 'left' : null }, t)))),
        h('tbody', {}, rows)))
      : emptyState('No plan stored yet: plan one above.'));
}

const ENDED = ['done', 'failed', 'cancelled'];

/** `#/plans/ID`: one stored plan; a queued or running one shows its progress (SSE) first. */
async function renderPlan(main, id, signal) {
  const plots = [];
  let source = null;
  const cleanup = () => { source?.close(); for (const p of plots) p.destroy(); };
  main.append(pageHeader('Energy plan', h('a', { href: '#/plans' }, 'All plans')));
  const body = h('section', { id: 'plan-page', dataset: { id } });
  main.append(body);
  let plan;
  try {
    plan = await get(`/api/plans/energy/${encodeURIComponent(id)}`, { signal });
  } catch (err) {
    if (err.name === 'AbortError') throw err;
    body.append(errorState(err.status === 404 ? `There is no energy plan ${id}.` : `Could not load the plan: ${err.message}`, h('a', { href: '#/plans' }, 'All plans')));
    return cleanup;
  }
  if (ENDED.includes(plan.status)) {
    await drawEnded(body, plan, plots, signal);
    return cleanup;
  }
  // Queued or running: the page is ready with the progress; the plan is drawn when the
  // stream says it is done.
  const bar = progressBar(plan.progress || 0, 'Optimising');
  const cancel = h('button', { type: 'button', id: 'plan-cancel' }, 'Cancel');
  const line = h('p', { id: 'plan-progress-text', class: 'loading', text: `The plan is ${plan.status}…` });
  body.append(line, bar, h('div', { class: 'actions' }, cancel));
  cancel.addEventListener('click', async () => {
    cancel.disabled = true;
    try { await del(`/api/plans/energy/${encodeURIComponent(id)}`); } catch (err) { line.textContent = `Could not cancel: ${err.message}`; }
  });
  let ended = false;
  const finish = (final) => {
    if (ended || signal.aborted) return;
    ended = true;
    source?.close();
    body.replaceChildren();
    drawEnded(body, final, plots, signal).catch((err) => { if (err.name !== 'AbortError') body.append(errorState(err.message)); });
  };
  source = new EventSource(`/api/plans/energy/${encodeURIComponent(id)}/events`);
  source.addEventListener('progress', (e) => {
    const data = JSON.parse(e.data);
    setProgress(bar, data.progress || 0);
    line.textContent = `The plan is ${data.status}: ${Math.round(100 * (data.progress || 0))} %`;
  });
  for (const kind of ENDED) source.addEventListener(kind, (e) => finish(JSON.parse(e.data)));
  source.onerror = () => {
    if (source.readyState === EventSource.CLOSED && !ended) get(`/api/plans/energy/${encodeURIComponent(id)}`, { signal }).then(finish, () => {});
  };
  return cleanup;
}

async function drawEnded(body, plan, plots, signal) {
  if (plan.status !== 'done') {
    const message = plan.error?.message ? `: ${plan.error.message}` : '';
    body.append(errorState(`The plan ${plan.status === 'cancelled' ? 'was cancelled' : 'failed'}${message}`, h('a', { href: '#/plans' }, 'All plans')));
    return;
  }
  await drawPlan(body, plan, plots, signal);
}

async function drawPlan(box, plan, plots, signal) {
  const robot = plan.robot?.name || 'the robot';
  const csv = profileCsv(plan.trajectory);
  const csvUrl = URL.createObjectURL(new Blob([csv], { type: 'text/csv' }));
  plots.push({ destroy: () => URL.revokeObjectURL(csvUrl) });
  const simulate = h('button', { type: 'button', class: 'primary', id: 'plan-simulate', disabled: !plan.robot }, 'Simulate this profile');
  const simStatus = h('span', { id: 'plan-simulate-status', 'aria-live': 'polite' });
  const figures = [
    ['Least energy (bus, MODEL.md 5)', `${formatNumber(plan.energy_j, 4)} J`, 'energy_j'],
    ['Time', `${formatNumber(plan.time_s, 4)} s`, 'time_s'],
    ['Trapezoid (section 6) at the same time', `${formatNumber(plan.baseline.energy_j, 4)} J`, 'baseline'],
    ['Energy-optimal time T*', `${formatNumber(plan.t_star_s, 4)} s`, 't_star_s'],
    ['Fastest feasible time', `${formatNumber(plan.fastest_s, 4)} s`, 'fastest_s'],
    ['Papers\' U·Σ|I| estimate (never optimised)', `${formatNumber(plan.papers_estimate_j, 4)} J`, 'papers'],
  ];
  if (plan.heading) {
    const words = { omni: 'held', differential: 'facing the motion' };
    const changed = plan.heading.modes.some((m, i) => m !== plan.heading.path_modes[i]);
    figures.push(['Heading per segment (chosen by least energy)', `${plan.heading.modes.map((m, i) => `${i}: ${words[m] || m}`).join(', ')}${changed ? ' (not the path\'s)' : ' (the path\'s)'}; ${plan.heading.candidates.length} tried`, 'heading']);
  }
  if (plan.dynamic_check) figures.push(['Dynamic model\'s bus energy (check)', `${formatNumber(plan.dynamic_check.energy_j, 4)} J (${formatNumber(plan.dynamic_check.deviation_pct, 2)} %)`, 'dynamic']);
  box.append(
    h('h2', { id: 'plan-robot' }, robot),
    h('p', { class: 'plan-saving', id: 'plan-saving', text: `${savingText(plan)}.` }),
    h('dl', { class: 'plan-figures', id: 'plan-figures' }, figures.flatMap(([k, v, col]) => [h('dt', {}, k), h('dd', { dataset: { col } }, v)])),
    h('div', { class: 'actions' }, simulate,
      h('a', { href: csvUrl, download: `energy-plan-${shortId(plan.id)}.csv`, id: 'plan-csv', class: 'button' }, 'Download the profile (CSV)'), simStatus),
    plan.warnings?.length ? h('ul', { class: 'warnings', id: 'plan-warnings' }, plan.warnings.map((w) => h('li', { text: w }))) : null);
  simulate.addEventListener('click', async () => {
    simulate.disabled = true;
    simStatus.textContent = 'Starting the run…';
    try {
      // The plan's own friction model and rate: the run is the quasi-static model's run the
      // plan's figures come from.
      const body = { robot: plan.robot, trajectory: plan.trajectory, model: 'quasi_static', label: `energy plan ${shortId(plan.id)}` };
      if (plan.friction) body.friction = plan.friction;
      if (plan.sample_hz) body.sample_hz = plan.sample_hz;
      const run = await post('/api/runs', body);
      location.hash = `#/runs/${run.id}`;
    } catch (err) {
      simStatus.textContent = `Could not start the run: ${err.message}`;
      simulate.disabled = false;
    }
  });
  const group = `plan-${plan.id}`;
  if (plan.profiles) {
    const pr = plan.profiles;
    const motors = pr.motors;
    const both = (what) => [...motors.map((m) => `${m} ${what} optimal`), ...motors.map((m) => `${m} ${what} trapezoid`)];
    const speedBox = h('div', { id: 'plan-speed-box' });
    const currentBox = h('div', { id: 'plan-current-box' });
    const powerBox = h('div', { id: 'plan-power-box' });
    box.append(h('h2', {}, 'Speed: the optimum against the trapezoid'), speedBox,
      h('h2', {}, 'The path from above, with the heading'), pathFigure(pr),
      h('h2', {}, 'Current per motor, both profiles'), currentBox,
      h('h2', {}, 'Bus power per motor, both profiles'), h('p', { class: 'hint', text: 'Ke φ̇ I + R I² per motor (MODEL.md 5): what the energies integrate.' }), powerBox);
    plots.push(await timePlot(speedBox, {
      id: 'plan-speed-vs-trapezoid', title: 'speed |v| along the path', yLabel: 'speed [m/s]', group,
      labels: ['optimal', 'trapezoid (section 6)'], fetchData: async () => pairData(pr, (p) => [p.speed_m_s]),
    }));
    plots.push(await timePlot(currentBox, {
      id: 'plan-current', title: 'motor current', yLabel: 'current [A]', group,
      labels: both('current'), fetchData: async () => pairData(pr, (p) => p.current_a),
    }));
    plots.push(await timePlot(powerBox, {
      id: 'plan-power', title: 'motor bus power', yLabel: 'power [W]', group,
      labels: both('power'), fetchData: async () => pairData(pr, (p) => p.power_w),
    }));
  } else {
    box.append(h('p', { class: 'hint', text: 'This plan was stored before plans kept their profiles: plan it again for the speed, path, current and power figures.' }));
  }
  await drawFronts(box, plan, plots, signal);
}

/** The fronts of every done plan on the same path (one per robot, newest), T* marked. */
async function drawFronts(box, plan, plots, signal) {
  const frontBox = h('div', { id: 'plan-fronts-box' });
  const words = h('p', { class: 'hint', id: 'plan-fronts-tstar' });
  box.append(h('h2', {}, 'Energy-time front of every robot on this path'), words, frontBox);
  let others = [];
  try {
    const page = await get('/api/plans/energy?limit=100', { signal });
    const mine = page.items.find((p) => p.id === plan.id);
    const seen = new Set([plan.robot?.name || plan.id]);
    for (const item of page.items) {
      if (!mine || item.id === plan.id || item.status !== 'done' || item.path_key !== mine.path_key || seen.has(item.robot || item.id)) continue;
      seen.add(item.robot || item.id);
      others.push(get(`/api/plans/energy/${encodeURIComponent(item.id)}`, { signal }));
    }
    others = await Promise.all(others);
  } catch (err) {
    if (err.name === 'AbortError') throw err;
    others = [];
  }
  const plans = [plan, ...others];
  const names = plans.map((p) => p.robot?.name || shortId(p.id));
  words.replaceChildren(...plans.map((p, k) => h('span', { class: 'tstar', dataset: { robot: names[k] } },
    `${names[k]}: T* = ${formatNumber(p.t_star_s, 4)} s${k < plans.length - 1 ? '; ' : ''}`)));
  plots.push(await timePlot(frontBox, {
    id: 'plan-fronts', title: 'least energy against the time', xLabel: 'time [s]', yLabel: 'bus energy [J]',
    labels: [...names, ...names.map((n) => `${n} T*`)], scatter: true, noun: 'points',
    fetchData: async () => frontsWithTStar(plans),
  }));
}

async function drawResult(box, plans, plots) {
  const rows = plans.map((p) => h('tr', { dataset: { robot: p.robot } },
    h('th', { scope: 'row', class: 'left' }, h('a', { href: `#/plans/${p.id}` }, p.robot)),
    h('td', { dataset: { col: 'energy_j' } }, formatNumber(p.energy_j, 4)),
    h('td', { dataset: { col: 'time_s' } }, formatNumber(p.time_s, 4)),
    h('td', { dataset: { col: 'baseline' } }, formatNumber(p.baseline.energy_j, 4)),
    h('td', { dataset: { col: 't_star_s' } }, formatNumber(p.t_star_s, 4)),
    h('td', { dataset: { col: 'papers' } }, formatNumber(p.papers_estimate_j, 4)),
    h('td', { class: 'left', dataset: { col: 'saving' } }, savingText(p))));
  box.append(h('h2', {}, 'Least energy'),
    h('div', { class: 'table-scroll' }, h('table', { class: 'data', id: 'plan-table' },
      h('caption', {}, 'Bus energy (MODEL.md 5) of each robot\'s optimal profile, against the section-6 trapezoid at the same time; the papers\' U·Σ|I| estimate beside it, never optimised'),
      h('thead', {}, h('tr', {}, ['Robot', 'Least energy [J]', 'Time [s]', 'Trapezoid [J]', 'T* [s]', 'U·Σ|I| estimate [J]', 'Saving'].map((t, k) => h('th', { scope: 'col', class: k === 0 || k === 6 ? 'left' : null }, t)))),
      h('tbody', {}, rows))),
    plans.some((p) => p.warnings?.length) ? h('ul', { class: 'warnings', id: 'plan-warnings' }, plans.flatMap((p) => (p.warnings || []).map((w) => h('li', { text: `${p.robot}: ${w}` })))) : null);
  const frontBox = h('div', { id: 'plan-front-plot' });
  const speedBox = h('div', { id: 'plan-speed-plot' });
  box.append(h('h2', {}, 'Energy-time front'),
    h('p', { class: 'hint', id: 'plan-tstar' }, plans.map((p) => `${p.robot}: T* = ${formatNumber(p.t_star_s, 4)} s`).join('; ')),
    frontBox, h('h2', {}, 'Speed along the path'), speedBox);
  const front = frontsWithTStar(plans);
  plots.push(await timePlot(frontBox, {
    id: 'plan-front', title: 'least energy against the time budget', xLabel: 'time [s]', yLabel: 'bus energy [J]',
    labels: [...plans.map((p) => p.robot), ...plans.map((p) => `${p.robot} T*`)], scatter: true, noun: 'points',
    fetchData: async () => front,
  }));
  // Every profile is sampled from t = 0 at the same rate: the longest one's stamps serve all.
  const speeds = plans.map((p) => speedOf(p.trajectory));
  const t = speeds.reduce((a, s) => (s.t.length > a.length ? s.t : a), []);
  plots.push(await timePlot(speedBox, {
    id: 'plan-speed', title: 'optimal speed |v|', xLabel: 'time [s]', yLabel: 'speed [m/s]',
    labels: plans.map((p) => p.robot),
    fetchData: async () => ({ x: t, ys: speeds.map((s) => t.map((_, k) => s.v[k] ?? null)) }),
  }));
}
