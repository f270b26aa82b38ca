// Sweeps (issue 18 item 3): `#/sweeps` lists every parameter sweep, newest first (GET
// /api/sweeps, paged by cursor), with its status and progress; `#/sweeps/new` is the form:
// a bundled scenario as the base run request with optional overrides, then a grid (rows
// of a path and its comma-separated values: one run per combination) or a seeded random
// sample of ranges. The planned run count shows as it is typed; the API's 422 lands next
// to the row it names (`grid.robot.mass_kg[2]` on the row of robot.mass_kg).
import { get, post } from '../lib/api.js';
import { clearFieldErrors, emptyState, errorState, field, h, pageHeader, progressBar, showFieldErrors } from '../lib/dom.js';
import { formatTimestamp, shortId } from '../lib/format.js';
import { parseNumberText } from '../lib/robotform.js';
import {
  baseNumberProblems, formFromRequest, gridProblems, isFinal, isNumericPath, parseValues, plannedRuns, plannedText, suggestedPaths, sweepBody, unitOfPath,
} from '../lib/sweeps.js';

export const name = 'sweeps';

const DEFAULT_SCENARIO = 'paperC-omni-square';

export default async function render(main, { params, query, signal }) {
  if (params[0] === 'new') return renderForm(main, { query, signal });
  return renderList(main, { signal });
}

// ---------------------------------------------------------------------------------------
// The list

async function renderList(main, { signal }) {
  const list = h('div', { id: 'sweeps-list' });
  main.append(pageHeader('Sweeps', h('a', { class: 'button primary', href: '#/sweeps/new' }, 'New sweep')),
    h('p', { class: 'hint' }, 'A sweep runs one scenario over a grid of parameter values (or a random sample of ranges) and tabulates every run’s summary.'),
    list);
  let timer = null;
  const shown = new Map();

  async function load(cursor) {
    let page;
    try {
      const q = new URLSearchParams({ limit: '20' });
      if (cursor) q.set('cursor', cursor);
      page = await get(`/api/sweeps?${q}`, { signal });
    } catch (err) {
      if (err.name === 'AbortError') return;
      list.replaceChildren(errorState(`Could not load the sweeps: ${err.message}`));
      return;
    }
    if (!cursor && !page.items.length) {
      list.replaceChildren(emptyState('No sweeps yet. A sweep varies robot or run parameters over a grid and tabulates the results.',
        h('a', { class: 'button primary', href: '#/sweeps/new' }, 'New sweep')));
      return;
    }
    let tbody = list.querySelector('tbody');
    if (!tbody) {
      tbody = h('tbody');
      list.replaceChildren(h('div', { class: 'table-scroll' }, h('table', { class: 'data', id: 'sweeps-table' },
        h('caption', { text: 'Sweeps, newest first' }),
        h('thead', {}, h('tr', {}, ['Sweep', 'Label', 'Status', 'Progress', 'Runs: done / failed / all', 'Varied', 'Created'].map((t, k) =>
          h('th', { scope: 'col', class: k === 3 || k === 4 ? null : 'left' }, t)))),
        tbody)));
    }
    for (const s of page.items) {
      const tr = row(s);
      shown.set(s.id, tr);
      tbody.append(tr);
    }
    list.querySelector('.more')?.remove();
    if (page.next_cursor) {
      list.append(h('p', { class: 'more' }, h('button', { type: 'button', onclick: () => load(page.next_cursor) }, 'Show older sweeps')));
    }
    watch();
  }

  function row(s) {
    return h('tr', { dataset: { sweepId: s.id, status: s.status } },
      h('td', { class: 'left' }, h('a', { href: `#/sweeps/${s.id}` }, shortId(s.id))),
      h('td', { class: 'left wrap', dataset: { col: 'label' } }, s.label || h('span', { class: 'muted' }, '—')),
      h('td', { class: 'left', dataset: { col: 'status' } }, h('span', { class: `status status-${s.status}`, text: s.status })),
      h('td', { dataset: { col: 'progress' } }, progressBar(s.progress, `progress of sweep ${shortId(s.id)}`)),
      h('td', { dataset: { col: 'counts' } }, `${s.done} / ${s.failed} / ${s.runs}`),
      h('td', { class: 'left wrap', dataset: { col: 'paths' } }, s.paths.join(', ')),
      h('td', { class: 'left' }, formatTimestamp(s.created_at)));
  }

  /** Sweeps still running are refreshed every two seconds until they end. */
  function watch() {
    clearTimeout(timer);
    const live = [...shown.entries()].filter(([, tr]) => !isFinal(tr.dataset.status));
    if (!live.length) return;
    timer = setTimeout(async () => {
      for (const [id, tr] of live) {
        try {
          const s = await get(`/api/sweeps/${encodeURIComponent(id)}?rows=false`, { signal });
          const next = row(s);
          tr.replaceWith(next);
          shown.set(id, next);
        } catch (err) {
          if (err.name === 'AbortError') return;
          if (err.status === 404) { tr.remove(); shown.delete(id); }
        }
      }
      watch();
    }, 2000);
  }

  await load();
  return () => clearTimeout(timer);
}

// ---------------------------------------------------------------------------------------
// The form

async function renderForm(main, { query, signal }) {
  main.append(pageHeader('New sweep', h('a', { class: 'button', href: '#/sweeps' }, 'All sweeps')));
  let scenarios;
  try {
    scenarios = await get('/api/scenarios', { signal });
  } catch (err) {
    if (err.name === 'AbortError') return undefined;
    main.append(errorState(`Could not load the bundled scenarios: ${err.message}`));
    return undefined;
  }
  if (!scenarios.length) {
    main.append(emptyState('The server ships no scenarios, so there is no base run to sweep.'));
    return undefined;
  }
  const byName = new Map(scenarios.map((s) => [s.name, s]));
  const wanted = query.get('scenario');
  const form = h('form', { id: 'sweep-form', class: 'new-form sweep-form', novalidate: true, 'aria-label': 'New sweep' });
  main.append(form);

  // --- the base run -------------------------------------------------------------------
  const scenario = h('select', { name: 'scenario', 'data-path': 'base.scenario' },
    scenarios.map((s) => h('option', { value: s.name }, `${s.name} — ${s.title}`)));
  scenario.value = byName.has(wanted) ? wanted : byName.has(DEFAULT_SCENARIO) ? DEFAULT_SCENARIO : scenarios[0].name;
  const model = h('select', { name: 'model', 'data-path': 'base.model' },
    h('option', { value: '' }, 'as the scenario'), h('option', { value: 'quasi_static' }, 'quasi_static'), h('option', { value: 'dynamic' }, 'dynamic'));
  const friction = h('select', { name: 'friction', 'data-path': 'base.friction' },
    h('option', { value: '' }, 'as the scenario'), h('option', { value: 'seed' }, 'seed'), h('option', { value: 'contact' }, 'contact'));
  const supply = h('input', { type: 'text', inputmode: 'decimal', name: 'supply_v', 'data-path': 'base.supply_v', placeholder: "robot's" });
  const sampleHz = h('input', { type: 'text', inputmode: 'decimal', name: 'sample_hz', 'data-path': 'base.sample_hz', placeholder: "scenario's" });
  const label = h('input', { type: 'text', name: 'label', maxlength: '200', 'data-path': 'label' });
  const storeSeries = h('input', { type: 'checkbox', name: 'store_series', 'data-path': 'store_series' });
  form.append(h('fieldset', {}, h('legend', {}, 'Base run'),
    field('Bundled scenario', scenario, { hint: 'Its robot, path and options are the base every run of the sweep starts from.' }),
    h('div', { class: 'grid' },
      field('Model', model),
      field('Friction', friction),
      field('Supply voltage', supply, { unit: 'V', hint: "Empty: the robot's supply_v." }),
      field('Sample rate', sampleHz, { unit: 'Hz' }),
      field('Label', label, { hint: 'Free text to find the sweep again.' })),
    h('div', { class: 'field checkbox' }, h('label', {}, storeSeries, ' Store every run’s series'),
      h('p', { class: 'hint' }, 'Off (the default): each run keeps its summary; a run’s series is recomputed exactly when you open it.'))));

  // --- what varies --------------------------------------------------------------------
  const datalist = h('datalist', { id: 'sweep-paths' });
  const modeGrid = h('input', { type: 'radio', name: 'sweep-mode', value: 'grid', checked: true });
  const modeRandom = h('input', { type: 'radio', name: 'sweep-mode', value: 'random' });
  const gridBox = h('div', { id: 'sweep-grid', 'data-path': 'grid' });
  const addRow = h('button', { type: 'button', id: 'sweep-add-row' }, 'Add a parameter');
  const randomBox = h('div', { id: 'sweep-random', 'data-path': 'random.ranges' });
  const addRange = h('button', { type: 'button', id: 'sweep-add-range' }, 'Add a range');
  const randomN = h('input', { type: 'text', inputmode: 'numeric', name: 'random-n', 'data-path': 'random.n', value: '100' });
  const randomSeed = h('input', { type: 'text', inputmode: 'numeric', name: 'random-seed', 'data-path': 'random.seed', value: '0' });
  const gridPart = h('div', { class: 'sweep-grid-part' },
    h('p', { class: 'hint' }, 'One run per combination of the values (the first row varies slowest); a row with one value sets that field for every run. Values are separated by commas: numbers, or words such as quasi_static, dynamic.'),
    gridBox, h('p', {}, addRow));
  const randomPart = h('div', { class: 'sweep-random-part', hidden: true },
    h('div', { class: 'grid' }, field('Runs', randomN, { hint: '1 to 100 000.' }), field('Seed', randomSeed, { hint: 'The same seed draws the same values.' })),
    h('p', { class: 'hint' }, 'Each run draws every parameter uniformly between its low and high value.'),
    randomBox, h('p', {}, addRange));
  const planned = h('p', { id: 'sweep-planned', class: 'sweep-planned', 'aria-live': 'polite' });
  form.append(h('fieldset', {}, h('legend', {}, 'What varies'),
    h('div', { class: 'choice', role: 'radiogroup', 'aria-label': 'How the values are chosen' },
      h('label', { class: 'inline' }, modeGrid, ' Grid of values'),
      h('label', { class: 'inline' }, modeRandom, ' Random sample of ranges')),
    gridPart, randomPart, planned, datalist));
  const submit = h('button', { type: 'submit', class: 'primary', id: 'sweep-submit' }, 'Launch the sweep');
  form.append(h('p', {}, submit));

  let keys = 0;
  const rows = [];
  const ranges = [];

  function pathInput(value, prefix, key) {
    return h('input', { type: 'text', list: 'sweep-paths', class: 'sweep-path', value, spellcheck: 'false', autocomplete: 'off',
      placeholder: 'robot.mass_kg', 'data-path': `${prefix}.#${key}` });
  }

  function makeRow(path = '', values = '') {
    const key = ++keys;
    const p = pathInput(path, 'grid', key);
    const v = h('input', { type: 'text', class: 'sweep-values', value: values, placeholder: 'e.g. 20, 25, 30', spellcheck: 'false', autocomplete: 'off' });
    const count = h('span', { class: 'sweep-count muted' });
    const remove = h('button', { type: 'button', class: 'danger', 'aria-label': 'Remove this parameter', title: 'Remove this parameter' }, 'Remove');
    const unit = h('span', { class: 'unit' });
    const valuesField = field('Values', v);
    valuesField.querySelector('.control').append(unit);
    const box = h('div', { class: 'sweep-row', dataset: { key } },
      field('Path', p), valuesField, h('div', { class: 'sweep-row-side' }, count, remove));
    const entry = { key, box, p, v, count, get path() { return p.value; }, get values() { return v.value; } };
    const sync = () => {
      const path = p.value.trim();
      // The API names a value as grid.PATH[k] and a path as grid.PATH: both land here.
      v.dataset.path = `grid.${path}`;
      if (!path) delete v.dataset.path;
      const values = parseValues(v.value);
      // A number's path counts its numbers only (`a, b` is not 2 values of a mass).
      const n = isNumericPath(path) ? values.filter((x) => typeof x === 'number').length : values.length;
      count.textContent = `${n} value${n === 1 ? '' : 's'}`;
      unit.textContent = unitOfPath(path);
      update();
    };
    p.addEventListener('input', sync);
    v.addEventListener('input', sync);
    remove.addEventListener('click', () => {
      rows.splice(rows.indexOf(entry), 1);
      box.remove();
      clearFieldErrors(form);
      update();
    });
    rows.push(entry);
    gridBox.append(box);
    sync();
    return entry;
  }

  function makeRange(path = '', lo = '', hi = '') {
    const key = ++keys;
    const p = pathInput(path, 'random.ranges', key);
    const low = h('input', { type: 'text', inputmode: 'decimal', class: 'sweep-lo', value: lo, size: 8 });
    const high = h('input', { type: 'text', inputmode: 'decimal', class: 'sweep-hi', value: hi, size: 8 });
    const remove = h('button', { type: 'button', class: 'danger', 'aria-label': 'Remove this range', title: 'Remove this range' }, 'Remove');
    const box = h('div', { class: 'sweep-row', dataset: { key } }, field('Path', p), field('Low', low), field('High', high), h('div', { class: 'sweep-row-side' }, remove));
    const entry = { key, box, p, get path() { return p.value; }, get lo() { return low.value; }, get hi() { return high.value; } };
    const sync = () => {
      const path = p.value.trim();
      // The API names the range (`random.ranges.PATH`: lo > hi, a bad path, a value the
      // core refuses) or one end of it (`…[0]`, `…[1]`).
      if (path) {
        low.dataset.path = `random.ranges.${path}`;
        high.dataset.path = `random.ranges.${path}[1]`;
      } else {
        delete low.dataset.path;
        delete high.dataset.path;
      }
      update();
    };
    p.addEventListener('input', sync);
    remove.addEventListener('click', () => { ranges.splice(ranges.indexOf(entry), 1); box.remove(); clearFieldErrors(form); update(); });
    ranges.push(entry);
    randomBox.append(box);
    sync();
    return entry;
  }

  const random = () => modeRandom.checked;
  function update() {
    if (random()) {
      const n = parseNumberText(randomN.value);
      planned.textContent = Number.isInteger(n) && n > 0 ? `${n.toLocaleString('en')} run${n === 1 ? '' : 's'}` : 'Give the number of runs.';
    } else {
      planned.textContent = plannedText(plannedRuns(rows));
    }
    planned.dataset.runs = String(random() ? parseNumberText(randomN.value) : plannedRuns(rows).runs);
  }

  function fillPaths() {
    const s = byName.get(scenario.value);
    datalist.replaceChildren(...suggestedPaths(s.robot, s.trajectory).map((p) => h('option', { value: p })));
  }

  modeGrid.addEventListener('change', () => { gridPart.hidden = false; randomPart.hidden = true; clearFieldErrors(form); update(); });
  modeRandom.addEventListener('change', () => { gridPart.hidden = true; randomPart.hidden = false; clearFieldErrors(form); update(); });
  randomN.addEventListener('input', update);
  addRow.addEventListener('click', () => makeRow().p.focus());
  addRange.addEventListener('click', () => makeRange().p.focus());
  scenario.addEventListener('change', fillPaths);

  form.addEventListener('submit', async (e) => {
    e.preventDefault();
    clearFieldErrors(form);
    const mode = random() ? 'random' : 'grid';
    const problems = [
      ...baseNumberProblems({ supply_v: supply.value, sample_hz: sampleHz.value }, { supply_v: 'The supply voltage', sample_hz: 'The sample rate' }),
      ...(mode === 'grid' ? gridProblems(rows, 'grid') : gridProblems(ranges, 'random.ranges')),
    ];
    if (problems.length) {
      showFieldErrors(form, { message: problems[0].message, details: { errors: problems } });
      (form.querySelector('[aria-invalid="true"]') || form.querySelector('.form-error'))?.focus?.();
      return;
    }
    const overrides = {
      model: model.value || undefined,
      friction: friction.value || undefined,
      supply_v: supply.value.trim() === '' ? undefined : parseNumberText(supply.value),
      sample_hz: sampleHz.value.trim() === '' ? undefined : parseNumberText(sampleHz.value),
    };
    const body = sweepBody({
      scenario: scenario.value,
      overrides,
      extraBase,
      mode,
      rows,
      random: {
        n: parseNumberText(randomN.value),
        seed: randomSeed.value.trim() === '' ? undefined : parseNumberText(randomSeed.value),
        ranges: ranges.map((r) => ({ path: r.path, lo: parseNumberText(r.lo), hi: parseNumberText(r.hi) })),
      },
      label: label.value.trim(),
      storeSeries: storeSeries.checked,
    });
    submit.disabled = true;
    submit.textContent = 'Checking every run…';
    let created;
    try {
      created = await post('/api/sweeps', body, { signal });
    } catch (err) {
      submit.disabled = false;
      submit.textContent = 'Launch the sweep';
      if (err.name === 'AbortError') return;
      showFieldErrors(form, err);
      (form.querySelector('[aria-invalid="true"]') || form.querySelector('.form-error'))?.focus?.();
      return;
    }
    location.hash = `#/sweeps/${created.id}`;
  });

  // `?from=ID`: the form filled from that sweep's request, to change and launch again.
  let extraBase = {};
  const from = query.get('from');
  let earlier = null;
  if (from) {
    try {
      earlier = formFromRequest((await get(`/api/sweeps/${encodeURIComponent(from)}?rows=false`, { signal })).request);
    } catch (err) {
      if (err.name === 'AbortError') return undefined;
      form.prepend(h('div', { class: 'form-error', role: 'alert' }, `Could not load sweep ${from} to start from: ${err.message}`));
    }
  }
  if (earlier && byName.has(earlier.scenario)) {
    scenario.value = earlier.scenario;
    extraBase = earlier.extraBase;
    const o = earlier.overrides;
    if (o.model !== undefined) model.value = o.model;
    if (o.friction !== undefined) friction.value = o.friction;
    if (o.supply_v !== undefined) supply.value = String(o.supply_v);
    if (o.sample_hz !== undefined) sampleHz.value = String(o.sample_hz);
    label.value = earlier.label;
    storeSeries.checked = earlier.storeSeries;
    const kept = Object.keys(extraBase);
    const notes = [`Filled from sweep ${shortId(from)}.`];
    if (kept.length) notes.push(`Its base's ${kept.join(', ')} ${kept.length === 1 ? 'is' : 'are'} sent as they were (not editable here).`);
    if (earlier.dropped.length) notes.push(`Left out (values this form cannot show): ${earlier.dropped.join(', ')}.`);
    form.prepend(h('p', { class: 'hint', id: 'sweep-from' }, notes.join(' ')));
  } else if (earlier) {
    form.prepend(h('div', { class: 'form-error', role: 'alert' }, `Sweep ${shortId(from)} has no bundled scenario as its base: this form starts from a scenario.`));
    earlier = null;
  }
  fillPaths();
  if (earlier?.rows.length) for (const r of earlier.rows) makeRow(r.path, r.values);
  else makeRow('robot.mass_kg', '');
  if (earlier?.random) {
    randomN.value = String(earlier.random.n);
    randomSeed.value = String(earlier.random.seed ?? 0);
    for (const r of earlier.random.ranges) makeRange(r.path, String(r.lo), String(r.hi));
    modeRandom.checked = true;
    modeRandom.dispatchEvent(new Event('change'));
  } else {
    makeRange('robot.mass_kg', '', '');
  }
  update();
  return undefined;
}
