// Decision (paper B, MODEL.md 8): the fuzzy driving-mode choice live (four inputs, both
// outputs, the recommendation, every rule's firing strength, the membership functions),
// the cost of the omni and differential modes on a bundled trajectory, and the
// per-segment mode plan.
//
// Which API for the cost table: the page queues one run per mode (`POST /api/runs` with
// `mode`) and prices each finished run with `POST /api/cost`, rather than reading the pure
// plans of `POST /api/mode-plans`, because (1) the mode planner refuses every robot that is
// not holonomic, while a skid-steer scenario can still be priced in differential mode and
// its omni refusal is the API's own `not_drivable` message; (2) `/api/cost` offers both
// forms of the current term (integral, and paper B's sample sum) and returns the terms;
// (3) runs use the scenario's own model, friction and sample rate (the planner is always
// quasi-static) and stay in the store, linked from the table. The mode plan below uses
// `POST /api/mode-plans`, the only route that chooses a mode per segment.
import { ApiError, get, pollUntil, post } from '../lib/api.js';
import { clearFieldErrors, docLink, emptyState, errorState, field, h, pageHeader, showFieldErrors } from '../lib/dom.js';
import { formatChange, formatNumber, formatPercent, shortId } from '../lib/format.js';
import { planView } from '../lib/modeplan.js';
import { grade, membershipPolyline, parseInput, percentDifference, polylinePath, rankFirings, valueToPx, words } from '../lib/fuzzy.js';

export const name = 'decision';

const SVG_NS = 'http://www.w3.org/2000/svg';
const INPUTS = [
  { name: 'precision', label: 'Precision', hint: 'Desired precision of the motion: 0 unimportant, 1 essential.' },
  { name: 'energy', label: 'Energy', hint: 'Energy consumption: 0 little energy, 1 much.' },
  { name: 'maneuverability', label: 'Maneuverability', hint: 'Desired maneuverability: 0 none needed, 1 essential.' },
  { name: 'time', label: 'Time', hint: 'Driving time: 0 short, 1 long.' },
];
const TERM_COLORS = ['#0b57a4', '#b3261e', '#1b6e2e', '#8a5300', '#5b3d99'];
const MODES = ['omni', 'differential'];
const DEBOUNCE_MS = 50;
/** Decimals of the decision's outputs and strengths as shown. */
const DECIMALS = 3;
/** The inputs the page opens with: rules 1, 3, 5 and 7 fire and omni drive wins. */
export const EXAMPLE_INPUTS = { precision: 0.2, energy: 0.1, maneuverability: 0.9, time: 0.3 };

export default async function render(main, { query, signal }) {
  const page = new AbortController();
  const onAbort = () => page.abort();
  signal.addEventListener('abort', onAbort);
  const timers = new Set();

  main.append(pageHeader('Driving-mode decision'),
    h('p', { class: 'muted' }, 'Paper B chooses between omnidirectional and differential driving with a Mamdani fuzzy system ',
      '(', docLink('cost', 'the rules and the cost'), ') and compares the modes by the cost C = w', h('sub', {}, 'I'), ' ΣQ + w', h('sub', {}, 'R'), ' Σn + w', h('sub', {}, 'T'), ' T.'));

  const fuzzySection = h('section', { class: 'decision-fuzzy', 'aria-labelledby': 'decision-fuzzy-title' },
    h('h2', { id: 'decision-fuzzy-title' }, 'Fuzzy decision'));
  const costSection = h('section', { class: 'decision-cost', 'aria-labelledby': 'decision-cost-title' },
    h('h2', { id: 'decision-cost-title' }, 'Cost of the driving modes on a trajectory'));
  main.append(fuzzySection, costSection);

  const [system, scenarios] = await Promise.all([
    get('/api/decisions/system', { signal }).catch((err) => err),
    get('/api/scenarios', { signal }).catch((err) => err),
  ]);
  if (signal.aborted) return undefined;

  await buildFuzzy(fuzzySection, system instanceof Error ? null : system, system instanceof Error ? system : null);
  buildCost(costSection, scenarios);

  return () => {
    page.abort();
    signal.removeEventListener('abort', onAbort);
    for (const t of timers) clearTimeout(t);
  };

  // ---- The fuzzy system, live -------------------------------------------------------

  async function buildFuzzy(section, sys, loadError) {
    if (loadError) {
      section.append(errorState(`Could not load the fuzzy system (GET /api/decisions/system): ${loadError.message}. The sliders still ask the server for decisions; rules show by number.`));
    }
    // Opens on an example where rules fire (at 0.5 everywhere every term is 0 and no rule
    // fires): little need of precision, energy and time, much of maneuverability.
    const values = { ...EXAMPLE_INPUTS };
    for (const i of INPUTS) if (!(i.name in values)) values[i.name] = 0.5;
    for (const input of INPUTS) {
      const v = parseInput(query.get(input.name) || '');
      if (v !== null) values[input.name] = v;
    }
    const variable = (n) => sys?.inputs?.find((v) => v.name === n);

    const form = h('form', { class: 'decision-inputs', 'aria-label': 'Inputs of the fuzzy system', novalidate: true });
    form.addEventListener('submit', (e) => e.preventDefault());
    const redraws = [];
    for (const input of INPUTS) {
      const v = variable(input.name);
      const universe = v?.universe || [0, 1];
      const step = (universe[1] - universe[0]) / 100;
      const range = h('input', { type: 'range', name: input.name, min: universe[0], max: universe[1], step, value: values[input.name], 'aria-describedby': `decision-hint-${input.name}` });
      const number = h('input', { type: 'number', name: `${input.name}-value`, class: 'decision-number', min: universe[0], max: universe[1], step, value: values[input.name], dataset: { path: input.name } });
      const numberId = `decision-number-${input.name}`;
      number.id = numberId;
      const chart = h('div', { class: 'decision-mf' });
      const wrap = field(input.label, range, { hint: input.hint });
      wrap.querySelector('.hint').id = `decision-hint-${input.name}`;
      wrap.querySelector('.control').append(
        h('label', { for: numberId, class: 'decision-sr-only' }, `${input.label} value`),
        number,
        h('span', { class: 'unit', text: `${universe[0]}–${universe[1]}` }));
      wrap.append(chart);
      wrap.classList.add('decision-field');
      form.append(wrap);
      const redraw = () => chart.replaceChildren(v ? membershipChart(v, values[input.name], input.label) : h('p', { class: 'hint' }, 'Membership functions unavailable.'));
      redraws.push(redraw);
      redraw();
      range.addEventListener('input', () => {
        values[input.name] = Number(range.value);
        number.value = range.value;
        redraw();
        schedule();
      });
      number.addEventListener('input', () => {
        if (number.value.trim() === '' || !Number.isFinite(Number(number.value))) return;
        // Out-of-range numbers go to the server as typed: its 422 lands next to this field.
        values[input.name] = Number(number.value);
        const inside = parseInput(number.value, universe);
        if (inside !== null) range.value = String(inside);
        redraw();
        schedule();
      });
    }

    const recommendation = h('p', { class: 'decision-recommendation', id: 'decision-recommendation', dataset: { recommendation: '' } });
    const explanation = h('p', { class: 'hint decision-notes' });
    const live = h('div', { class: 'decision-live', role: 'status', 'aria-live': 'polite', 'aria-atomic': 'true' },
      h('div', { class: 'label' }, 'Recommendation'), recommendation, explanation);
    const outputValue = {};
    const outputCharts = {};
    const outputCards = ['differential_drive', 'omni_drive'].map((o) => {
      outputValue[o] = h('div', { class: 'value', dataset: { output: o } }, '…');
      outputCharts[o] = h('div', { class: 'decision-mf' });
      return h('div', { class: 'card decision-output' }, h('div', { class: 'label' }, `${words(o)} (output, 0–1)`), outputValue[o], outputCharts[o]);
    });
    const result = h('div', { class: 'decision-result' }, live, h('div', { class: 'cards decision-outputs' }, outputCards));
    const errorBox = h('div', { class: 'decision-error' });
    const rulesBox = h('div', { class: 'decision-rules' });
    section.append(h('div', { class: 'columns-2' }, form, h('div', {}, errorBox, result)), rulesBox);

    let inflight = null;
    let timer = null;
    let seq = 0;
    page.signal.addEventListener('abort', () => inflight?.abort(), { once: true });

    function schedule() {
      // Pending from the change on, so the shown result is never taken for the new inputs;
      // an answer still on its way is for the old ones, and is dropped (it used to be shown
      // and mark the page settled while the new request waited for its debounce).
      section.dataset.pending = 'true';
      seq += 1;
      if (timer) { clearTimeout(timer); timers.delete(timer); }
      timer = setTimeout(() => { timers.delete(timer); timer = null; decide(); }, DEBOUNCE_MS);
      timers.add(timer);
    }

    async function decide() {
      if (inflight) inflight.abort();
      const controller = new AbortController();
      inflight = controller;
      const mine = ++seq;
      const body = Object.fromEntries(INPUTS.map((i) => [i.name, values[i.name]]));
      section.dataset.pending = 'true';
      try {
        const d = await post('/api/decisions', body, { signal: controller.signal });
        if (mine !== seq) return;
        clearFieldErrors(form);
        errorBox.replaceChildren();
        result.classList.remove('stale');
        result.dataset.inputs = JSON.stringify(body);
        show(d, body);
      } catch (err) {
        if (err.name === 'AbortError' || mine !== seq) return;
        result.classList.add('stale');
        if (err instanceof ApiError && err.status >= 400 && err.status < 500) {
          errorBox.replaceChildren();
          showFieldErrors(form, err);
        } else {
          clearFieldErrors(form);
          errorBox.replaceChildren(errorState(`The decision could not be computed (POST /api/decisions): ${err.message}`));
        }
      } finally {
        if (mine === seq) {
          section.dataset.pending = 'false';
          if (inflight === controller) inflight = null;
        }
      }
    }

    function show(d, inputs) {
      const rec = d.recommendation;
      recommendation.dataset.recommendation = rec;
      recommendation.className = `decision-recommendation rec-${rec}`;
      recommendation.textContent = rec === 'omni' ? 'Omni drive' : rec === 'differential' ? 'Differential drive' : 'Undecided';
      const notes = Array.isArray(d.notes) ? d.notes : [];
      const because = rec === 'undecided'
        ? notes.join('; ') || 'the outputs are too close'
        : `${rec === 'omni' ? 'omni' : 'differential'} drive scores higher, by ${Number.isFinite(d.omni_drive) && Number.isFinite(d.differential_drive) ? Math.abs(d.omni_drive - d.differential_drive).toFixed(DECIMALS) : '—'}: more than the decision margin ${d.margin} (outputs closer than the margin are "undecided").`;
      explanation.textContent = because;
      for (const o of ['differential_drive', 'omni_drive']) {
        const v = d[o];
        outputValue[o].textContent = v === null || v === undefined ? 'no rule fired' : v.toFixed(DECIMALS);
        outputValue[o].dataset.value = v === null || v === undefined ? 'null' : String(v);
        outputValue[o].classList.toggle('muted', v === null || v === undefined);
        const ov = sys?.outputs?.find((x) => x.name === o);
        outputCharts[o].replaceChildren(ov ? membershipChart(ov, v, words(o)) : '');
      }
      const ranked = rankFirings(d.rules || [], sys?.rules || []);
      const fired = ranked.filter((r) => r.fired).length;
      rulesBox.replaceChildren(h('table', { class: 'data decision-rule-table', id: 'decision-rules' },
        h('caption', {}, `Rules by firing strength (${fired} of ${ranked.length} fired; inputs ${INPUTS.map((i) => `${i.name} ${inputs[i.name]}`).join(', ')})`),
        h('thead', {}, h('tr', {},
          h('th', { scope: 'col', class: 'left' }, 'Rule'),
          h('th', { scope: 'col', class: 'left' }, 'IF … THEN …'),
          h('th', { scope: 'col', class: 'left' }, 'Firing strength [0–1]'))),
        h('tbody', {}, ranked.map((r) => h('tr', { class: r.fired ? 'fired' : 'not-fired', dataset: { ruleId: r.id, strength: r.strength } },
          h('td', { class: 'left', dataset: { col: 'id' } }, String(r.id)),
          h('td', { class: 'left rule-text', dataset: { col: 'text' } }, r.text),
          h('td', { class: 'left', dataset: { col: 'strength' } },
            h('span', { class: 'strength-bar', 'aria-hidden': 'true' }, h('span', { style: { width: `${Math.max(0, Math.min(1, r.strength)) * 100}%` } })),
            h('span', { class: 'strength-value' }, r.strength.toFixed(DECIMALS)),
            r.fired ? null : h('span', { class: 'decision-sr-only' }, ' (did not fire)')))))));
    }

    await decide();
  }

  // ---- Cost of the modes -------------------------------------------------------------

  function buildCost(section, scenarios) {
    if (scenarios instanceof Error) {
      section.append(errorState(`Could not load the scenarios (GET /api/scenarios): ${scenarios.message}`,
        h('button', { type: 'button', onclick: () => location.reload() }, 'Retry')));
      return;
    }
    const select = h('select', { name: 'scenario', dataset: { path: 'scenario' } },
      h('option', { value: '' }, 'choose a scenario…'),
      scenarios.map((s) => h('option', { value: s.name }, `${s.name}: ${s.title}`)));
    const weight = (key, value) => h('input', { type: 'number', name: `w_${key}`, min: 0, step: 'any', value, dataset: { path: `weights.${key}` }, class: 'decision-weight' });
    const wCurrent = weight('current', 1);
    const wRotations = weight('rotations', 1);
    const wTime = weight('time', 1);
    const costForm = h('select', { name: 'form', dataset: { path: 'form' } },
      h('option', { value: 'integral' }, 'integral: Σ∫|I| dt (A·s)'),
      h('option', { value: 'sample_sum' }, 'sample sum: Σ|I| samples (A, paper B)'));
    const runButton = h('button', { type: 'submit', class: 'primary', disabled: true }, 'Run both modes and compare');
    const form = h('form', { class: 'decision-cost-form', 'aria-label': 'Cost comparison', novalidate: true },
      field('Scenario (robot and trajectory)', select),
      h('div', { class: 'grid' },
        // Each field in its own cell, so an error placed after it stays under it.
        h('div', {}, field('Current weight w_I', wCurrent, { unit: '1/(A·s)', hint: 'multiplies ΣQ_i = Σ∫|I_i| dt' })),
        h('div', {}, field('Rotation weight w_R', wRotations, { unit: '1/rev', hint: 'multiplies Σn_i, wheel revolutions' })),
        h('div', {}, field('Time weight w_T', wTime, { unit: '1/s', hint: 'multiplies the duration T' })),
        h('div', {}, field('Current term', costForm, { hint: 'paper B summed samples (grows with the sample rate)' }))),
      h('div', { class: 'actions' }, runButton));
    const about = h('div', { class: 'decision-scenario' });
    const status = h('p', { class: 'decision-cost-status', role: 'status', 'aria-live': 'polite' });
    const out = h('div', { class: 'decision-cost-result' });
    section.append(form, about, status, out);

    // The mode plan: same scenario and weights, its own two inputs.
    const planPrecision = h('input', { type: 'number', name: 'plan_precision', min: 0, max: 1, step: 0.05, value: 0.5, dataset: { path: 'precision' } });
    const planManeuver = h('input', { type: 'number', name: 'plan_maneuverability', min: 0, max: 1, step: 0.05, value: 0.5, dataset: { path: 'maneuverability' } });
    const planButton = h('button', { type: 'submit', disabled: true }, 'Plan the mode of each segment');
    const planForm = h('form', { class: 'decision-plan-form', 'aria-label': 'Mode plan', novalidate: true },
      h('p', { class: 'hint' }, 'POST /api/mode-plans simulates each segment in both modes (quasi-static), lets the fuzzy system choose per segment ',
        '(its energy and time inputs are the omni mode\u2019s over the larger of the two), and prices the pure and mixed plans with the weights above ',
        '(current term: integral).'),
      h('div', { class: 'grid' },
        h('div', {}, field('Desired precision', planPrecision, { unit: '0–1' })),
        h('div', {}, field('Desired maneuverability', planManeuver, { unit: '0–1' }))),
      h('div', { class: 'actions' }, planButton));
    const planOut = h('div', { class: 'decision-plan-result' });
    const planSection = h('section', { class: 'decision-plan', 'aria-labelledby': 'decision-plan-title' },
      h('h2', { id: 'decision-plan-title' }, 'Mode plan per segment'), planForm, planOut);
    section.after(planSection);

    /** Finished runs by `scenario|mode`, so new weights only re-price them. */
    const runs = new Map();
    let busy = null;

    const weightsOf = () => ({ current: numberOrText(wCurrent.value), rotations: numberOrText(wRotations.value), time: numberOrText(wTime.value) });

    function onScenario() {
      busy?.abort();
      const s = scenarios.find((x) => x.name === select.value);
      runButton.disabled = !s;
      planButton.disabled = !s;
      out.replaceChildren();
      planOut.replaceChildren();
      status.textContent = '';
      clearFieldErrors(form);
      clearFieldErrors(planForm);
      const q = new URLSearchParams(location.hash.split('?')[1] || '');
      if (s) q.set('scenario', s.name); else q.delete('scenario');
      history.replaceState(null, '', `#/decision${q.toString() ? `?${q}` : ''}`);
      if (!s) {
        about.replaceChildren(emptyState('Choose a scenario to compare the omni and differential modes on its trajectory.'));
        planOut.append(emptyState('Choose a scenario above to plan its modes.'));
        return;
      }
      const layout = s.robot?.layout?.type || '';
      const holonomic = !/skid|diff/i.test(layout);
      about.replaceChildren(...[h('p', {}, h('strong', {}, s.title), ' ', h('span', { class: 'muted' }, `· robot ${s.robot?.name || ''} (${layout}) · ${s.source || ''}`)),
        holonomic ? null : h('p', { class: 'warnings' }, 'This robot has conventional wheels (skid-steer): it cannot drive sideways, so the server refuses the omni mode.')].filter(Boolean));
    }
    select.addEventListener('change', onScenario);
    const wanted = query.get('scenario');
    if (wanted && scenarios.some((s) => s.name === wanted)) select.value = wanted;
    onScenario();

    form.addEventListener('submit', async (e) => {
      e.preventDefault();
      if (!select.value || busy) return;
      busy = new AbortController();
      const stop = busy;
      page.signal.addEventListener('abort', () => stop.abort(), { once: true });
      runButton.disabled = true;
      clearFieldErrors(form);
      out.replaceChildren();
      try {
        await compare(select.value, weightsOf(), costForm.value, stop.signal);
      } catch (err) {
        if (err.name !== 'AbortError') {
          status.textContent = '';
          out.replaceChildren(errorState(`The comparison failed: ${err.message}`));
        }
      } finally {
        busy = null;
        runButton.disabled = !select.value;
      }
    });

    async function compare(scenario, weights, costFormValue, sig) {
      const rows = [];
      const refusals = [];
      // Queue both modes first so they compute side by side.
      const queued = [];
      for (const mode of MODES) {
        const key = `${scenario}|${mode}`;
        if (runs.has(key)) { queued.push({ mode, id: runs.get(key).id, cached: true }); continue; }
        try {
          const r = await post('/api/runs', { scenario, mode, label: `decision page: ${mode}` }, { signal: sig });
          queued.push({ mode, id: r.id });
        } catch (err) {
          if (err.name === 'AbortError') throw err;
          if (err instanceof ApiError && (err.status === 422 || err.status === 400)) refusals.push({ mode, error: err });
          else throw err;
        }
      }
      for (const q of queued) {
        status.textContent = `Simulating the ${q.mode} mode…`;
        const run = q.cached ? runs.get(`${scenario}|${q.mode}`) : await pollUntil(`/api/runs/${encodeURIComponent(q.id)}`,
          (r) => ['done', 'failed', 'cancelled'].includes(r.status), { signal: sig, intervalMs: 150 });
        if (run.status !== 'done') {
          refusals.push({ mode: q.mode, error: new Error(`the ${q.mode} run ${run.status}${run.error?.message ? `: ${run.error.message}` : ''}`), runId: run.id });
          continue;
        }
        runs.set(`${scenario}|${q.mode}`, run);
        status.textContent = `Pricing the ${q.mode} mode…`;
        let cost;
        try {
          cost = await post('/api/cost', { run_id: run.id, weights, form: costFormValue }, { signal: sig });
        } catch (err) {
          if (err instanceof ApiError && err.status >= 400 && err.status < 500) {
            status.textContent = '';
            showFieldErrors(form, err);
            return;
          }
          throw err;
        }
        rows.push({ mode: q.mode, run, cost });
      }
      status.textContent = rows.length ? `Compared ${rows.map((r) => r.mode).join(' and ')} on ${scenario}.` : '';
      out.replaceChildren(costTable(rows, refusals, costFormValue));
    }

    planForm.addEventListener('submit', async (e) => {
      e.preventDefault();
      if (!select.value) return;
      clearFieldErrors(planForm);
      planButton.disabled = true;
      planOut.replaceChildren(h('p', { class: 'loading', role: 'status' }, 'Planning…'));
      try {
        const plan = await post('/api/mode-plans', {
          scenario: select.value,
          precision: numberOrText(planPrecision.value),
          maneuverability: numberOrText(planManeuver.value),
          weights: weightsOf(),
        }, { signal: page.signal });
        planOut.replaceChildren(planView(plan),
          plan.id ? h('p', {}, 'Stored: ', h('a', { href: `#/mode-plans/${plan.id}`, id: 'mode-plan-link' }, `reopen plan ${shortId(plan.id)}`), ' · ', h('a', { href: '#/mode-plans' }, 'every stored mode plan')) : null);
      } catch (err) {
        if (err.name === 'AbortError') return;
        planOut.replaceChildren();
        if (err instanceof ApiError && err.status >= 400 && err.status < 500) {
          // `weights.*` errors name fields of the cost form above.
          if (String(err.details?.path || '').startsWith('weights')) showFieldErrors(form, err);
          else showFieldErrors(planForm, err);
        } else {
          planOut.append(errorState(`The mode plan failed (POST /api/mode-plans): ${err.message}`));
        }
      } finally {
        planButton.disabled = !select.value;
      }
    });
  }
}


/** A number input's value as a number, or as typed (so the API names what is wrong). */
function numberOrText(value) {
  const v = Number(value);
  return value.trim() !== '' && Number.isFinite(v) ? v : value;
}

/** The modes' cost table, differences against the first mode that ran. */
function costTable(rows, refusals, costFormValue) {
  const base = rows[0];
  const currentUnit = costFormValue === 'sample_sum' ? 'A' : 'A·s';
  const body = rows.map((r) => {
    const s = r.run.summary || {};
    const t = s.total || {};
    const dCost = r === base ? null : percentDifference(r.cost.value, base.cost.value);
    const dEnergy = r === base ? null : percentDifference(t.energy_j, base.run.summary?.total?.energy_j);
    return h('tr', { dataset: { mode: r.mode, runId: r.run.id, cost: r.cost.value } },
      h('th', { scope: 'row', class: 'left', dataset: { col: 'mode' } }, r.mode),
      h('td', { dataset: { col: 'cost' } }, h('strong', {}, formatNumber(r.cost.value, 5))),
      h('td', { dataset: { col: 'current' } }, formatNumber(r.cost.terms?.current, 4)),
      h('td', { dataset: { col: 'rotations' } }, formatNumber(r.cost.terms?.rotations, 4)),
      h('td', { dataset: { col: 'energy_j' } }, formatNumber(t.energy_j, 4)),
      h('td', { dataset: { col: 'duration_s' } }, formatNumber(s.duration_s, 4)),
      h('td', { dataset: { col: 'mean_power_w' } }, formatNumber(t.mean_power_w, 4)),
      h('td', { dataset: { col: 'cost_diff_pct' } }, r === base ? 'baseline' : formatChange(dCost)),
      h('td', { dataset: { col: 'energy_diff_pct' } }, r === base ? 'baseline' : formatChange(dEnergy)),
      h('td', { class: 'left' }, h('a', { href: `#/runs/${r.run.id}`, title: r.run.id }, shortId(r.run.id))));
  });
  const refused = refusals.map((x) => h('tr', { class: 'refused', dataset: { mode: x.mode, refused: 'true' } },
    h('th', { scope: 'row', class: 'left' }, x.mode),
    h('td', { class: 'left decision-refusal', colspan: 9 }, h('span', { role: 'note' },
      x.error.code === 'not_drivable' ? 'Refused by the server (this robot cannot drive this mode): ' : 'Not available: ', x.error.message))));
  const parts = [];
  if (rows.length) {
    parts.push(h('div', { class: 'decision-scroll' }, h('table', { class: 'data decision-cost-table', id: 'decision-cost-table' },
      h('caption', {}, `Cost of each driving mode (C = w_I·ΣQ + w_R·Σn + w_T·T; weights w_I ${rows[0].cost.weights.current}, w_R ${rows[0].cost.weights.rotations}, w_T ${rows[0].cost.weights.time}; current term ${costFormValue})`),
      h('thead', {}, h('tr', {},
        ['Mode', 'Cost C [weighted]', `ΣQ [${currentUnit}]`, 'Σn [rev]', 'Energy [J]', 'Time [s]', 'Mean power [W]', `Cost vs ${base.mode} [%]`, `Energy vs ${base.mode} [%]`, 'Run']
          .map((label, k) => h('th', { scope: 'col', class: k === 0 || k === 9 ? 'left' : null }, label)))),
      h('tbody', {}, body, refused))));
    if (rows.length > 1) {
      const cheapest = rows.reduce((a, b) => (b.cost.value < a.cost.value ? b : a));
      const others = rows.filter((r) => r !== cheapest);
      parts.push(h('p', { class: 'decision-verdict', dataset: { cheapest: cheapest.mode } },
        `${cheapest.mode} is the cheaper mode: `,
        others.map((o) => `${o.mode} costs ${formatPercent(Math.abs(percentDifference(o.cost.value, cheapest.cost.value)))} more`).join(', '), '.'));
    }
  } else {
    parts.push(h('table', { class: 'data decision-cost-table' }, h('caption', {}, 'No mode could be run'), h('tbody', {}, refused)));
  }
  return h('div', {}, parts);
}

/** An SVG of a variable's membership functions with the current value as a vertical line. */
function membershipChart(variable, value, label) {
  const width = 260;
  const height = 64;
  const pad = 4;
  const svg = document.createElementNS(SVG_NS, 'svg');
  svg.setAttribute('viewBox', `0 0 ${width} ${height + 14}`);
  svg.setAttribute('width', String(width));
  svg.setAttribute('height', String(height + 14));
  svg.setAttribute('class', 'mf-chart');
  svg.setAttribute('role', 'img');
  const has = typeof value === 'number' && Number.isFinite(value);
  const grades = variable.terms.map((t) => `${t.name.toLowerCase()} ${has ? formatNumber(grade(t.mf, value), 3) : '—'}`);
  svg.setAttribute('aria-label', `${label}: membership functions ${variable.terms.map((t) => t.name.toLowerCase()).join(', ')}${has ? `; at ${value}: ${grades.join(', ')}` : ''}`);
  const el = (tag, attrs, text) => {
    const node = document.createElementNS(SVG_NS, tag);
    for (const [k, v] of Object.entries(attrs)) node.setAttribute(k, String(v));
    if (text !== undefined) node.textContent = text;
    svg.append(node);
    return node;
  };
  el('line', { x1: pad, y1: height - pad, x2: width - pad, y2: height - pad, class: 'axis' });
  variable.terms.forEach((t, k) => {
    const d = polylinePath(membershipPolyline(t.mf, variable.universe), variable.universe, width, height, pad);
    el('path', { d, fill: 'none', stroke: TERM_COLORS[k % TERM_COLORS.length], 'stroke-width': 2, class: 'mf-term' });
  });
  if (has) {
    const x = valueToPx(Math.max(variable.universe[0], Math.min(variable.universe[1], value)), variable.universe, width, pad);
    el('line', { x1: x, y1: 0, x2: x, y2: height, class: 'mf-value' });
  }
  // A legend under the axis: term name and its grade at the value.
  variable.terms.forEach((t, k) => {
    el('text', { x: pad + k * 120, y: height + 11, fill: TERM_COLORS[k % TERM_COLORS.length], class: 'mf-legend' },
      `${t.name.toLowerCase()}${has ? ` μ=${formatNumber(grade(t.mf, value), 3)}` : ''}`);
  });
  return svg;
}
