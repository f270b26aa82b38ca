// New run or comparison: a bundled scenario as shipped, or its robot and trajectory
// edited in a generated form (units beside every number, `data-path` = the JSON path, so
// the API's 4xx lands next to the field it names) or as JSON; options; then one progress
// bar per queued run, fed by the runs' event streams, and a link to the result.
import { ApiError, followRun, get, post } from '../lib/api.js';
import { shortId } from '../lib/format.js';
import { clearFieldErrors, docLink, emptyState, errorState, field, h, pageHeader, progressBar, setProgress, showFieldErrors } from '../lib/dom.js';
import {
  choicesFor, comparisonPathToForm, describe, getPath, labelOfKey, mapErrorPaths, parseNumberText, retypeLayout, retypeSegment, setPath,
} from '../lib/robotform.js';
import { pathSvg, robotSvg, wheelsOf } from '../lib/robotdraw.js';
import { leafPaths, valueSource } from '../lib/robotsources.js';

export const name = 'new';

const DEFAULT_SCENARIO = 'paperC-omni-square';
const DEFAULT_COMPARISON_ROBOTS = ['paperC-omni-square', 'paperC-mecanum-square'];
/** Browsers allow ~6 connections per host: beyond this many runs, poll instead of SSE. */
const MAX_STREAMS = 4;

export default async function render(main, { query, signal }) {
  main.append(pageHeader('New run or comparison'));
  let scenarios;
  try {
    scenarios = await get('/api/scenarios', { signal });
  } catch (err) {
    if (err.name === 'AbortError') return undefined;
    main.append(errorState(`Could not load the bundled scenarios: ${err.message}`));
    return undefined;
  }
  if (!scenarios.length) {
    main.append(emptyState('The server ships no scenarios, so there is nothing to start from.'));
    return undefined;
  }
  // The catalogue of real robots (issue 26); the form works without it.
  let catalogue = null;
  try {
    catalogue = await get('/api/robots', { signal });
  } catch (err) {
    if (err.name === 'AbortError') throw err;
  }
  const byName = new Map(scenarios.map((s) => [s.name, s]));
  const wanted = query.get('scenario');
  const state = {
    kind: query.get('kind') === 'comparison' ? 'comparison' : 'single',
    scenario: byName.has(wanted) ? wanted : byName.has(DEFAULT_SCENARIO) ? DEFAULT_SCENARIO : scenarios[0].name,
    edited: false,
    view: 'form',
    docs: null, // {robot, trajectory} being edited (copies of the scenario's)
    detail: null, // GET /api/scenarios/{name}: model, friction, sample_hz
    robots: new Set(DEFAULT_COMPARISON_ROBOTS.filter((n) => byName.has(n))), // a Set keeps insertion order
    includeEdited: true,
    modes: new Set(['omni']),
  };
  const closers = [];

  const form = h('form', { id: 'new-form', class: 'new-form', novalidate: true, 'aria-label': 'New run or comparison' });
  const progress = h('section', { id: 'launch-progress', 'aria-live': 'polite' });
  main.append(form, progress);

  // --- what to launch -----------------------------------------------------------------
  const kindSet = h('fieldset', { class: 'kind' }, h('legend', {}, 'What to launch'),
    ['single', 'comparison'].map((k) => h('label', { class: 'inline' },
      h('input', { type: 'radio', name: 'kind', value: k, checked: state.kind === k, onchange: () => { state.kind = k; redraw(); } }),
      k === 'single' ? ' Single run' : ' Comparison (one path, several robots and modes)')));

  // --- scenario ---------------------------------------------------------------------------
  const scenarioSelect = h('select', { name: 'scenario', 'data-path': 'scenario' },
    scenarios.map((s) => h('option', { value: s.name }, `${s.name} — ${s.title}`)));
  scenarioSelect.value = state.scenario;
  const sourceNote = h('p', { class: 'hint scenario-source' });
  const scenarioSet = h('fieldset', {}, h('legend', {}, 'Scenario'),
    field('Bundled scenario', scenarioSelect, { hint: 'Its trajectory is the path; its robot is the one you can edit.' }), sourceNote);
  scenarioSelect.addEventListener('change', () => loadScenario(scenarioSelect.value));

  // --- robot and trajectory -------------------------------------------------------------
  const editorSet = h('fieldset', { class: 'editor' }, h('legend', {}, 'Robot and trajectory'));
  // --- comparison -------------------------------------------------------------------------
  const comparisonSet = h('fieldset', { class: 'comparison-options' }, h('legend', {}, 'Comparison'));
  // --- options ----------------------------------------------------------------------------
  const model = h('select', { name: 'model', 'data-path': 'model' });
  const friction = h('select', { name: 'friction', 'data-path': 'friction' });
  const supply = h('input', { type: 'number', name: 'supply_v', step: 'any', min: '0', 'data-path': 'supply_v', placeholder: "robot's" });
  const sampleHz = h('input', { type: 'number', name: 'sample_hz', step: 'any', min: '0', 'data-path': 'sample_hz' });
  const label = h('input', { type: 'text', name: 'label', maxlength: '200', 'data-path': 'label' });
  const optionsSet = h('fieldset', {}, h('legend', {}, 'Options'), h('div', { class: 'grid' },
    field('Model', model, { hint: ['quasi_static: the papers\' method (', docLink('quasi-static', 'model'), '); dynamic: motor and body dynamics with tracking (', docLink('dynamic', 'model'), ').'] }),
    field('Friction', friction, { hint: ['seed: the papers\' law; contact: per-wheel contact forces (', docLink('friction', 'both laws'), ').'] }),
    field('Supply voltage', supply, { unit: 'V', hint: "Empty: the robot's supply_v." }),
    field('Sample rate', sampleHz, { unit: 'Hz' }),
    field('Label', label, { hint: 'Free text to find the run(s) again.' })));
  const submit = h('button', { type: 'submit', class: 'primary' }, 'Launch');
  form.append(kindSet, scenarioSet, editorSet, comparisonSet, optionsSet, h('p', {}, submit));

  async function loadScenario(nameToLoad) {
    state.scenario = nameToLoad;
    state.catalogue = null;
    state.urdf = null;
    const summary = byName.get(nameToLoad);
    sourceNote.textContent = `Source: ${summary.source}`;
    try {
      state.detail = await get(`/api/scenarios/${encodeURIComponent(nameToLoad)}`, { signal });
    } catch (err) {
      if (err.name === 'AbortError') return;
      state.detail = { robot: summary.robot, trajectory: summary.trajectory };
      sourceNote.textContent += ` (details unavailable: ${err.message})`;
    }
    state.docs = {
      robot: structuredClone(state.detail.robot ?? summary.robot),
      trajectory: structuredClone(state.detail.trajectory ?? summary.trajectory),
    };
    fillOptions();
    redraw();
  }

  function fillOptions() {
    const d = state.detail || {};
    const keep = (select) => select.value;
    const was = { model: keep(model), friction: keep(friction) };
    model.replaceChildren(h('option', { value: '' }, `as the scenario (${d.model || 'quasi_static'})`),
      h('option', { value: 'quasi_static' }, 'quasi_static'), h('option', { value: 'dynamic' }, 'dynamic'));
    friction.replaceChildren(h('option', { value: '' }, `as the scenario (${d.friction || 'seed'})`),
      h('option', { value: 'seed' }, 'seed'), h('option', { value: 'contact' }, 'contact'));
    model.value = was.model || '';
    friction.value = was.friction || '';
    sampleHz.placeholder = d.sample_hz ? `scenario's: ${d.sample_hz}` : '1000';
  }

  /** Re-draws the editor and the comparison block from `state` (only what is visible carries data-path). */
  function redraw() {
    clearFieldErrors(form);
    drawEditor();
    drawComparison();
    submit.textContent = state.kind === 'comparison' ? 'Launch the comparison' : 'Launch the run';
  }

  function drawEditor() {
    const choice = h('div', { class: 'choice', role: 'radiogroup', 'aria-label': 'Robot and trajectory source' },
      h('label', { class: 'inline' }, h('input', { type: 'radio', name: 'source', value: 'scenario', checked: !state.edited, onchange: () => { state.edited = false; redraw(); } }), ' As shipped with the scenario'),
      h('label', { class: 'inline' }, h('input', { type: 'radio', name: 'source', value: 'edited', checked: state.edited, onchange: () => { state.edited = true; redraw(); } }), ' Edited below'));
    editorSet.replaceChildren(h('legend', {}, 'Robot and trajectory'), choice);
    if (!state.edited && state.docs) editorSet.append(drawing());
    if (!state.edited || !state.docs) return;
    const tabs = h('div', { class: 'tabs', role: 'tablist', 'aria-label': 'Editor view' },
      ['form', 'json'].map((v) => h('button', {
        type: 'button', role: 'tab', 'aria-selected': String(state.view === v), id: `editor-tab-${v}`,
        onclick: () => switchView(v),
      }, v === 'form' ? 'Form' : 'JSON')));
    const panel = h('div', { role: 'tabpanel', 'aria-labelledby': `editor-tab-${state.view}`, class: `editor-${state.view}` });
    editorSet.append(catalogueChooser(), urdfChooser(), tabs, panel);
    if (state.catalogue) editorSet.append(sourcesTable(state.catalogue));
    if (state.urdf) editorSet.append(urdfReport(state.urdf));
    editorSet.append(h('div', { class: 'scenario-drawing' }, h('figure', { id: 'edited-robot-drawing' }, robotSvg(state.docs.robot),
      h('figcaption', {}, 'The edited robot from above: driven wheels M1..Mn, passive wheels dashed, the centre of mass in green.'))));
    if (state.view === 'form') {
      panel.append(h('div', { class: 'columns-2' },
        documentFields(describe(state.docs.robot, 'robot'), 'Robot'),
        documentFields(describe(state.docs.trajectory, 'trajectory'), 'Trajectory')),
      h('p', { class: 'hint' }, 'To add or remove segments, wheels or fields, use the JSON view.'));
    } else {
      panel.append(h('div', { class: 'columns-2' },
        jsonArea('robot', 'Robot (JSON)'), jsonArea('trajectory', 'Trajectory (JSON)')));
    }
  }

  /**
   * Issue 26: start the robot from a catalogue entry (`GET /api/robots`): its document
   * replaces the robot being edited, and its sources are listed under it.
   */
  function catalogueChooser() {
    const select = h('select', { id: 'catalogue-robot', 'aria-label': 'Start from a catalogue robot' },
      h('option', { value: '' }, state.catalogue ? `— ${state.catalogue.name} loaded —` : '— the scenario’s robot —'),
      (catalogue || []).map((r) => h('option', { value: r.name }, `${r.name} (${r.architecture}) — ${r.title}`)));
    select.addEventListener('change', () => {
      const entry = (catalogue || []).find((r) => r.name === select.value);
      if (!entry) return;
      if (!readJson()) return;
      state.docs.robot = structuredClone(entry.robot);
      state.catalogue = entry;
      state.urdf = null;
      redraw();
    });
    return field('Start from a catalogue robot', select, {
      hint: catalogue === null ? 'The catalogue could not be loaded.' : 'A real robot with every value sourced (GET /api/robots); edit it below.',
    });
  }

  /**
   * Issue 26 item 5: a new robot from a URDF file (`POST /api/robots/from-urdf`): the
   * answer's robot replaces the one being edited; what URDF could not say (`to_fill`)
   * and the guesses are listed under it; a refusal (xacro, not XML) sits next to the file
   * control.
   */
  function urdfChooser() {
    const input = h('input', { type: 'file', id: 'urdf-file', accept: '.urdf,.xml,application/xml,text/xml', 'data-path': 'urdf' });
    const box = field('New robot from a URDF file', input, {
      hint: state.urdf ? `${state.urdf.file} loaded. Plain URDF only: expand xacro first (xacro FILE > robot.urdf).` : 'Wheels, radii and masses from a URDF (plain XML; expand xacro first with xacro FILE > robot.urdf).',
    });
    const message = h('div', { id: 'urdf-status', 'aria-live': 'polite' });
    input.addEventListener('change', async () => {
      const file = input.files?.[0];
      if (!file) return;
      if (!readJson()) return;
      clearFieldErrors(form);
      message.replaceChildren(h('p', { class: 'loading', text: `Reading ${file.name}…` }));
      let answer;
      try {
        answer = await post('/api/robots/from-urdf', file, { signal });
      } catch (err) {
        if (err.name === 'AbortError') return;
        message.replaceChildren();
        const where = err instanceof ApiError && err.details?.line ? ` (line ${err.details.line}${err.details.column ? `, column ${err.details.column}` : ''})` : '';
        showFieldErrors(form, { message: err.message, details: { path: 'urdf', message: err.message } });
        const shown = form.querySelector('.field-error[data-path="urdf"]');
        if (shown) shown.textContent = `${file.name} was not imported${where}: ${err.message}`;
        input.focus();
        return;
      }
      state.docs.robot = answer.robot;
      state.catalogue = null;
      state.urdf = { file: file.name, toFill: answer.to_fill || [], guesses: answer.guesses || [] };
      redraw();
      editorSet.querySelector('#urdf-file')?.focus();
    });
    return h('div', { class: 'urdf-chooser' }, box, message);
  }

  /** What a URDF import could not say and what it guessed, and every value's source. */
  function urdfReport(urdf) {
    const robot = state.docs.robot;
    return h('section', { id: 'urdf-import', 'aria-labelledby': 'urdf-import-title' },
      h('h3', { id: 'urdf-import-title', text: `Imported from ${urdf.file}` }),
      urdf.toFill.length ? h('div', { id: 'urdf-to-fill' }, h('p', {}, h('strong', { text: `To fill in (${urdf.toFill.length}): ` }), 'URDF does not say these; they hold defaults until you give them.'),
        h('ul', {}, urdf.toFill.map((p) => h('li', { dataset: { path: p } }, h('code', { text: `robot.${p}` }))))) : null,
      urdf.guesses.length ? h('div', { id: 'urdf-guesses' }, h('p', {}, h('strong', { text: `Guessed (${urdf.guesses.length}):` })),
        h('ul', {}, urdf.guesses.map((g) => h('li', { text: g })))) : null,
      h('details', { id: 'urdf-sources' }, h('summary', {}, `Where each of the ${leafPaths(robot).length} values comes from (also beside each field)`),
        h('div', { class: 'table-scroll' }, h('table', { class: 'data' },
          h('thead', {}, h('tr', {}, ['Field', 'Value', 'Source'].map((t) => h('th', { scope: 'col', class: 'left' }, t)))),
          h('tbody', {}, leafPaths(robot).map(({ path, value }) => {
            const src = valueSource(path, { urdf });
            return h('tr', { dataset: { path, source: src.label } },
              h('td', { class: 'left' }, path), h('td', { class: 'left' }, String(value)), h('td', { class: 'left' }, src.label));
          }))))));
  }

  /** Every value of a catalogue robot with where it comes from. */
  function sourcesTable(entry) {
    const kinds = { guess: 'guess', derived: 'derived' };
    return h('details', { id: 'catalogue-sources' }, h('summary', {}, `Where ${entry.title}'s values come from (${entry.sources.length})`),
      h('div', { class: 'table-scroll' }, h('table', { class: 'data' },
        h('thead', {}, h('tr', {}, ['Field', 'Value', 'Kind', 'Source', 'Prior'].map((t) => h('th', { scope: 'col', class: 'left' }, t)))),
        h('tbody', {}, entry.sources.map((src) => {
          const prior = entry.priors?.[src.path];
          return h('tr', { dataset: { path: src.path }, class: kinds[src.kind] ? 'muted' : null },
            h('td', { class: 'left' }, src.path), h('td', { class: 'left' }, String(src.value)), h('td', { class: 'left' }, src.kind),
            h('td', { class: 'left' }, src.source), h('td', { class: 'left' }, prior ? `${prior.mean} ± ${prior.sd}` : '—'));
        })))));
  }

  /** The scenario's robot from above and its path: what "as shipped" runs. */
  function drawing() {
    const { robot, trajectory } = state.docs;
    const wheels = wheelsOf(robot);
    const kinds = [...new Set(wheels.map((w) => (w.gammaDeg === 0 ? 'conventional' : Math.abs(w.gammaDeg) === 90 ? 'omni (90° rollers)' : `Mecanum (${Math.abs(w.gammaDeg)}° rollers)`)))];
    const segments = trajectory?.segments?.length ? `${trajectory.segments.length} segments` : trajectory?.commanded ? `${trajectory.commanded.length} commanded twists` : 'no segments';
    return h('div', { class: 'scenario-drawing', id: 'scenario-drawing' },
      h('figure', { id: 'robot-drawing' }, robotSvg(robot),
        h('figcaption', {}, `${robot?.name || 'robot'}: ${wheels.length} ${kinds.join(', ')} wheels; forward is up, rollers in orange (the roller axis at the contact).`)),
      h('figure', { id: 'path-drawing' }, pathSvg(trajectory),
        h('figcaption', {}, `The path from above (x right, y up), ${trajectory?.mode || 'omni'} mode, ${segments}; green: the start.`)));
  }

  function jsonArea(which, text) {
    const area = h('textarea', { name: `${which}-json`, rows: 24, spellcheck: 'false', 'data-path': which, dataset: { doc: which } });
    area.value = JSON.stringify(state.docs[which], null, 2);
    return field(text, area);
  }

  /** Reads the JSON view back into `state.docs`; shows the parse error on its textarea. */
  function readJson() {
    if (!(state.edited && state.view === 'json')) return true;
    for (const area of editorSet.querySelectorAll('textarea[data-doc]')) {
      try {
        state.docs[area.dataset.doc] = JSON.parse(area.value);
      } catch (err) {
        showFieldErrors(form, { message: `${area.dataset.doc}: not valid JSON (${err.message})`, details: { errors: [{ path: area.dataset.doc, message: `Not valid JSON: ${err.message}` }] } });
        area.focus();
        return false;
      }
    }
    return true;
  }

  function switchView(view) {
    if (view === state.view) return;
    if (!readJson()) return;
    state.view = view;
    redraw();
    editorSet.querySelector(`#editor-tab-${view}`)?.focus();
  }

  function documentFields(node, title) {
    const set = h('fieldset', { class: 'doc', 'data-path': node.path }, h('legend', {}, title));
    set.append(...node.children.map(drawNode));
    return set;
  }

  function drawNode(node) {
    if (node.kind === 'group') {
      const title = typeof node.key === 'number' ? `${labelOfKey(node.key)}${node.children.find((c) => c.key === 'type') ? ` (${node.children.find((c) => c.key === 'type').value})` : ''}` : labelOfKey(node.key);
      const set = h('fieldset', { class: node.array ? 'doc-array' : 'doc-group', 'data-path': node.path }, h('legend', {}, title));
      set.append(...node.children.map(drawNode));
      if (!node.children.length) set.append(h('p', { class: 'hint' }, 'empty'));
      return set;
    }
    let control;
    if (node.kind === 'number') {
      control = h('input', { type: 'text', inputmode: 'decimal', name: node.path, value: String(node.value), 'data-path': node.path, size: 10 });
      control.addEventListener('input', () => setPath(state.docs, node.path, parseNumberText(control.value)));
    } else if (node.kind === 'boolean') {
      control = h('input', { type: 'checkbox', name: node.path, checked: node.value, 'data-path': node.path });
      control.addEventListener('change', () => setPath(state.docs, node.path, control.checked));
    } else if (node.kind === 'string' && choicesFor(node.path)) {
      const options = choicesFor(node.path);
      control = h('select', { name: node.path, 'data-path': node.path },
        (options.includes(node.value) ? options : [node.value, ...options]).map((v) => h('option', { value: v }, v)));
      control.value = node.value;
      control.addEventListener('change', () => {
        const parent = node.path.replace(/\.type$/, '');
        // Another layout or segment type has other fields: the document gets them.
        if (node.path === 'robot.layout.type') setPath(state.docs, parent, retypeLayout(getPath(state.docs, parent), control.value));
        else if (/\.segments\[\d+\]\.type$/.test(node.path)) setPath(state.docs, parent, retypeSegment(getPath(state.docs, parent), control.value));
        else setPath(state.docs, node.path, control.value);
        redraw();
        editorSet.querySelector(`select[data-path="${node.path}"]`)?.focus();
      });
    } else {
      control = h('input', { type: 'text', name: node.path, value: node.value ?? '', 'data-path': node.path });
      control.addEventListener('input', () => setPath(state.docs, node.path, node.kind === 'null' ? parseNumberText(control.value) : control.value));
    }
    control.title = node.path;
    const box = field(labelOfKey(node.key), control, { unit: node.unit || (node.kind === 'number' ? '–' : undefined) });
    // Issue 26 item 5: each robot value says where it comes from (URDF, the catalogue's
    // source, the scenario, or a default).
    if (node.path.startsWith('robot.')) {
      const src = valueSource(node.path.slice('robot.'.length), { catalogue: state.catalogue, urdf: state.urdf, scenario: state.scenario });
      box.querySelector('.control').append(h('span', { class: `value-source source-${src.kind}`, dataset: { source: src.label }, title: src.detail || src.label }, src.label));
    }
    return box;
  }

  function drawComparison() {
    comparisonSet.hidden = state.kind !== 'comparison';
    comparisonSet.replaceChildren(h('legend', {}, 'Comparison'));
    if (state.kind !== 'comparison') return;
    // A robot that cannot drive sideways (skid-steer) drives only `differential`: with
    // modes checked that leave it out it has nothing to run, and the form does not offer it.
    const drivable = (robot) => !(state.modes.size && !state.modes.has('differential') && !canDriveOmni(robot));
    for (const s of scenarios) if (!drivable(s.robot)) state.robots.delete(s.name);
    if (state.edited && !drivable(state.docs.robot)) state.includeEdited = false;
    const onlyDifferential = h('span', { class: 'muted' }, ' — drives only differential: check that mode to compare it');
    const robots = h('fieldset', { class: 'robot-list', 'data-path': 'robots' }, h('legend', {}, 'Robots to compare (on the scenario\'s path; the first checked is the baseline)'),
      scenarios.map((s) => h('label', { class: 'check', dataset: { robot: s.name } },
        h('input', { type: 'checkbox', name: 'robots', value: s.name, checked: state.robots.has(s.name), disabled: !drivable(s.robot),
          onchange: (e) => { if (e.target.checked) state.robots.add(s.name); else state.robots.delete(s.name); } }),
        ` ${s.name}`, h('span', { class: 'muted' }, ` — ${s.robot?.name || ''}`), drivable(s.robot) ? null : onlyDifferential.cloneNode(true))),
      state.edited ? h('label', { class: 'check' },
        h('input', { type: 'checkbox', name: 'robots-edited', checked: state.includeEdited, disabled: !drivable(state.docs.robot), onchange: (e) => { state.includeEdited = e.target.checked; } }),
        ' the edited robot above', drivable(state.docs.robot) ? null : onlyDifferential.cloneNode(true)) : null);
    const modes = h('fieldset', { class: 'mode-list', 'data-path': 'modes' }, h('legend', {}, 'Driving modes'),
      ['omni', 'differential'].map((m) => h('label', { class: 'check' },
        h('input', { type: 'checkbox', name: 'modes', value: m, checked: state.modes.has(m),
          onchange: (e) => { if (e.target.checked) state.modes.add(m); else state.modes.delete(m); drawComparison(); comparisonSet.querySelector(`input[name="modes"][value="${m}"]`)?.focus(); } }), ` ${m}`)),
      h('p', { class: 'hint' }, 'None checked: the trajectory\'s mode (differential for robots that cannot drive omni). A robot runs only the modes it can drive.'));
    comparisonSet.append(h('div', { class: 'columns-2' }, robots, modes));
  }

  /** The request body the form describes, and where the edited robot sits in `robots`. */
  function body() {
    const options = {};
    if (model.value) options.model = model.value;
    if (friction.value) options.friction = friction.value;
    if (supply.value.trim() !== '') options.supply_v = parseNumberText(supply.value);
    if (sampleHz.value.trim() !== '') options.sample_hz = parseNumberText(sampleHz.value);
    if (label.value.trim() !== '') options.label = label.value.trim();
    if (state.kind === 'single') {
      const b = { scenario: state.scenario };
      if (state.edited) { b.robot = state.docs.robot; b.trajectory = state.docs.trajectory; }
      return { url: '/api/runs', body: { ...b, ...options }, editedIndex: -1 };
    }
    // In the order they were checked: the first robot is the comparison's baseline
    // (paper C Table 7: omni first, so the Mecanum row shows the reduction).
    const robots = [...state.robots];
    let editedIndex = -1;
    if (state.edited && state.includeEdited) { editedIndex = robots.length; robots.push(state.docs.robot); }
    const b = state.edited ? { trajectory: state.docs.trajectory } : { scenario: state.scenario };
    if (state.edited) {
      // Without `scenario` the comparison would not take the scenario's model, friction
      // and sample rate: send them, so "as the scenario" means the same either way.
      const d = state.detail || {};
      if (!options.model && d.model) options.model = d.model;
      if (!options.friction && d.friction) options.friction = d.friction;
      if (options.sample_hz === undefined && d.sample_hz) options.sample_hz = d.sample_hz;
    }
    b.robots = robots;
    if (state.modes.size) b.modes = ['omni', 'differential'].filter((m) => state.modes.has(m));
    return { url: '/api/comparisons', body: { ...b, ...options }, editedIndex };
  }

  form.addEventListener('submit', async (e) => {
    e.preventDefault();
    clearFieldErrors(form);
    if (!readJson()) return;
    const request = body();
    submit.disabled = true;
    let created;
    try {
      created = await post(request.url, request.body, { signal });
    } catch (err) {
      submit.disabled = false;
      if (err.name === 'AbortError') return;
      const mapped = request.url === '/api/comparisons' ? mapErrorPaths(err, (p) => comparisonPathToForm(p, request.editedIndex)) : err;
      showFieldErrors(form, mapped);
      (form.querySelector('[aria-invalid="true"]') || form.querySelector('.form-error'))?.focus?.();
      return;
    }
    submit.disabled = false;
    if (request.url === '/api/runs') await track([{ id: created.id, label: state.edited ? `${state.docs.robot?.name || 'edited robot'}` : state.scenario }], `#/runs/${created.id}`, 'Open the run');
    else await trackComparison(created);
  });

  async function trackComparison(created) {
    let rows = [];
    try {
      rows = (await get(`/api/comparisons/${created.id}`, { signal })).rows || [];
    } catch { /* labels fall back to the run ids */ }
    const items = created.runs.map((id, k) => {
      const row = rows.find((r) => r.run_id === id) || rows[k];
      return { id, label: row ? `${row.robot} · ${row.architecture} · ${row.mode}` : shortId(id) };
    });
    await track(items, `#/comparisons/${created.id}`, 'Open the comparison');
  }

  /** One progress bar per run, fed by its events; a link to `href` when all are finished. */
  async function track(items, href, linkText) {
    const list = h('ul', { class: 'launch-list' });
    const done = h('p', { class: 'launch-done' });
    const heading = h('h2', { id: 'launch-heading' }, items.length > 1 ? `${items.length} runs queued` : 'Run queued');
    progress.replaceChildren(heading, list, done);
    let left = items.length;
    let failed = 0;
    const finish = () => {
      if (--left > 0) return;
      // The heading says what happened, not "queued" any more (issue 29 item 10).
      heading.textContent = items.length > 1 ? `${items.length} runs finished${failed ? `, ${failed} not done` : ''}`
        : failed ? 'The run did not finish' : 'Run done';
      done.replaceChildren(
        failed ? h('span', { class: 'warnings' }, `${failed} of ${items.length} did not finish. `) : 'All finished. ',
        h('a', { class: 'button primary', href, id: 'open-result' }, linkText));
      done.querySelector('a').focus();
    };
    items.forEach((item, k) => {
      const bar = progressBar(0, `progress of ${item.label}`);
      const badge = h('span', { class: 'status status-queued', text: 'queued' });
      const note = h('span', { class: 'run-note' });
      list.append(h('li', { dataset: { runId: item.id } }, h('a', { href: `#/runs/${item.id}` }, item.label), ' ', badge, bar, note));
      let settled = false;
      const update = (run) => {
        if (!run || settled) return;
        badge.textContent = run.status;
        badge.className = `status status-${run.status}`;
        setProgress(bar, run.status === 'done' ? 1 : run.progress);
        if (['done', 'failed', 'cancelled'].includes(run.status)) {
          settled = true;
          if (run.status !== 'done') { failed++; note.textContent = ` ${run.error?.message || run.status}`; }
          finish();
        }
      };
      const poll = () => {
        const timer = setInterval(async () => {
          try { update(await get(`/api/runs/${item.id}`, { signal })); } catch { /* try again */ }
          if (settled) clearInterval(timer);
        }, 500);
        closers.push(() => clearInterval(timer));
      };
      if (k < MAX_STREAMS) {
        closers.push(followRun(item.id, (kind, data) => {
          if (kind === 'error') { if (!settled) poll(); return; }
          update(data);
        }));
      } else {
        poll();
      }
    });
  }

  await loadScenario(state.scenario);
  return () => { for (const close of closers) close(); };
}

/** Whether a robot document can drive omni mode (every layout but skid-steer can). */
export function canDriveOmni(robot) {
  return robot?.layout?.type !== 'skid_rect';
}
