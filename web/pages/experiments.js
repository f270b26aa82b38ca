// Experiments: measured current logs. Drop a CSV (or choose it), see what the parser
// reads (`POST /api/experiments/preview`: roles, units, delimiter, first rows), correct
// the column mapping and units, store it (multipart `file` + `meta`), and browse the
// stored logs with their currents plotted on a windowed series.
import { ApiError, del, get, post } from '../lib/api.js';
import { clearFieldErrors, emptyState, errorState, field, fieldForPath, h, pageHeader, showFieldErrors } from '../lib/dom.js';
import { formatBytes, formatDuration, formatNumber, formatTimestamp } from '../lib/format.js';
import { figureLinks, seriesFetcher, timePlot } from '../lib/plot.js';
import {
  buildMeta, channelLabel, cleanMapping, currentChannels, describeCsvError, headerUnit,
  mappingProblems, readingOptions, roleLabel, roleUnit, roles, sameMapping,
} from '../lib/experiments.js';
import { windowOf } from '../lib/runview.js';
import {
  buildLogTrajectory, classifyColumns, guessMotorColumns, guessSources, motorGroupsOf, SOURCES, SPEED_UNITS, speedUnitKind,
} from '../lib/logsources.js';

export const name = 'experiments';

const NONE = '';

export default async function render(main, { query, signal }) {
  const selectedId = query.get('id');
  const uploadSection = h('section', { id: 'upload', 'aria-labelledby': 'upload-title' });
  const listSection = h('section', { id: 'stored', 'aria-labelledby': 'stored-title' },
    h('h2', { id: 'stored-title', text: 'Stored logs' }));
  const list = h('div', { id: 'experiments-list' });
  const detail = h('section', { id: 'experiment-detail', 'aria-live': 'polite' });
  listSection.append(list);
  main.append(pageHeader('Measured logs'), uploadSection, listSection, detail);

  const cleanups = [];
  let scenarios = [];
  let catalogue = [];
  try {
    scenarios = await get('/api/scenarios', { signal });
  } catch (err) {
    if (err.name === 'AbortError') throw err;
    // The optional scenario select stays a free text field.
  }
  try {
    // The catalogue of real robots (issue 26): "Simulate this log" offers them too.
    catalogue = await get('/api/robots', { signal });
  } catch (err) {
    if (err.name === 'AbortError') throw err;
  }
  buildUpload(uploadSection, { scenarios, onStored: (id) => { location.hash = `#/experiments?id=${encodeURIComponent(id)}`; } });
  await loadList();
  if (selectedId) await showExperiment(selectedId);
  return () => { for (const c of cleanups) c(); };

  async function loadList(cursor) {
    let page;
    try {
      const q = new URLSearchParams({ limit: '50' });
      if (cursor) q.set('cursor', cursor);
      page = await get(`/api/experiments?${q}`, { signal });
    } catch (err) {
      if (err.name === 'AbortError') return;
      list.replaceChildren(errorState(`Could not load the stored logs: ${err.message}`));
      return;
    }
    if (!cursor) list.replaceChildren();
    if (!page.items.length && !cursor) {
      list.append(emptyState('No measured logs yet. Drop a CSV log above (a time column and motor currents) to store one.'));
      return;
    }
    let tbody = list.querySelector('tbody');
    if (!tbody) {
      tbody = h('tbody');
      list.append(h('div', { class: 'table-scroll' }, h('table', { class: 'data', id: 'experiments-table' },
        h('caption', { text: 'Stored logs, newest first' }),
        h('thead', {}, h('tr', {}, [['Name', 'left'], ['Samples'], ['Duration [s]'], ['File size'], ['Created'], ['Columns', 'left'], ['Downloads', 'left'], ['']].map(([t, cls]) =>
          h('th', { scope: 'col', class: cls || null }, t)))),
        tbody)));
    }
    for (const e of page.items) tbody.append(row(e));
    list.querySelector('.more')?.remove();
    if (page.next_cursor) list.append(h('p', { class: 'more' }, h('button', { type: 'button', onclick: () => loadList(page.next_cursor) }, 'Show older logs')));
  }

  function row(e) {
    const remove = h('button', { type: 'button', class: 'danger', 'aria-label': `Delete log ${e.name}` }, 'Delete');
    const message = h('div', { class: 'row-message', 'aria-live': 'polite' });
    const tr = h('tr', { dataset: { experimentId: e.id }, 'aria-current': e.id === selectedId ? 'true' : null },
      h('td', { class: 'left' }, h('a', { href: `#/experiments?id=${encodeURIComponent(e.id)}` }, e.name)),
      h('td', { dataset: { col: 'samples' } }, e.samples.toLocaleString()),
      h('td', { dataset: { col: 'duration_s' } }, formatNumber(e.duration_s, 5)),
      h('td', { dataset: { col: 'size_bytes' }, title: `${e.size_bytes} bytes` }, formatBytes(e.size_bytes)),
      h('td', {}, formatTimestamp(e.created_at)),
      h('td', { class: 'left' }, Object.keys(e.columns || {}).join(', ')),
      h('td', { class: 'left' },
        h('a', { href: `/api/experiments/${e.id}/file`, download: e.filename || '' }, 'original file'), ' · ',
        h('a', { href: `/api/experiments/${e.id}/series?format=csv`, download: `${e.id}-series.csv` }, 'series (CSV, SI)')),
      h('td', {}, remove, message));
    remove.addEventListener('click', async () => {
      if (!confirm(`Delete the log “${e.name}” with its file and series?`)) return;
      await remove_(false);
    });
    async function remove_(cascade) {
      message.replaceChildren();
      try {
        await del(`/api/experiments/${e.id}${cascade ? '?cascade=true' : ''}`);
        tr.remove();
        if (e.id === selectedId) detail.replaceChildren();
        if (!list.querySelector('tbody tr')) loadList();
      } catch (err) {
        if (err instanceof ApiError && err.status === 409) {
          const n = (err.details.validations || []).length;
          const cascadeButton = h('button', { type: 'button', class: 'danger' }, `Delete with its ${n} validation${n === 1 ? '' : 's'}`);
          cascadeButton.addEventListener('click', () => {
            if (confirm(`Delete the log “${e.name}” and the ${n} validation(s) that use it?`)) remove_(true);
          });
          message.append(h('p', { class: 'field-error', role: 'alert' }, err.message), cascadeButton);
        } else {
          message.append(h('p', { class: 'field-error', role: 'alert' }, `Could not delete: ${err.message}`));
        }
      }
    }
    return tr;
  }

  async function showExperiment(id) {
    detail.replaceChildren(h('p', { class: 'loading', text: 'Loading the log…' }));
    let e;
    try {
      e = await get(`/api/experiments/${encodeURIComponent(id)}`, { signal });
    } catch (err) {
      if (err.name === 'AbortError') return;
      detail.replaceChildren(errorState(err.status === 404 ? `There is no stored log ${id}.` : `Could not load the log: ${err.message}`));
      return;
    }
    const channels = currentChannels(e.channels);
    const figureUrl = `/api/experiments/${e.id}/figures/currents`;
    detail.replaceChildren(...[
      h('h2', { text: `Log “${e.name}”` }),
      h('div', { class: 'cards' },
        card('Samples', e.samples.toLocaleString()),
        card('Duration', formatDuration(e.duration_s)),
        card('File size', formatBytes(e.size_bytes)),
        card(`Delimiter${e.decimal_comma ? ', decimal comma' : ''}`, e.delimiter === '\t' ? 'tab' : `“${e.delimiter}”`),
        card('Units read (time, current)', `${e.units?.time}, ${e.units?.current}`),
        e.supply_v ? card('Supply voltage', `${formatNumber(e.supply_v)} V`) : null,
        e.scenario ? card('Scenario', e.scenario) : null),
      table2('Column mapping', ['Role', 'Header in the file'], Object.entries(e.columns || {}).map(([role, header]) => [role, header]), 'stored-mapping'),
      e.warnings?.length ? h('ul', { class: 'warnings' }, e.warnings.map((w) => h('li', { text: w }))) : null,
      h('p', {}, 'Server figure of the currents: ', figureLinks(figureUrl)),
      h('p', {}, h('a', { class: 'button', href: `#/validations?experiment=${encodeURIComponent(e.id)}` }, 'Validate against a run')),
      (e.kept_columns || []).length ? simulateForm(e, scenarios, catalogue) : null].filter(Boolean));
    if (!channels.length) {
      detail.append(emptyState('This log has no current columns to plot.'));
      return;
    }
    const loading = h('p', { class: 'loading', text: `Loading the currents (${e.samples.toLocaleString()} samples)…` });
    const plotBox = h('div', { id: 'experiment-plot' }, loading);
    detail.append(plotBox);
    // The plot loads after the page is ready: a long log must not hold the page.
    let destroyed = false;
    let plot = null;
    cleanups.push(() => { destroyed = true; plot?.destroy(); });
    timePlot(plotBox, {
      title: 'Measured currents', yLabel: 'current [A]', labels: channels.map(channelLabel),
      fetchData: seriesFetcher(`/api/experiments/${e.id}/series`, channels), figureUrl, id: 'currents-plot',
    }).then((p) => {
      loading.remove();
      if (destroyed) p.destroy(); else plot = p;
    }, (err) => {
      if (err.name === 'AbortError' || destroyed) return;
      plotBox.replaceChildren(errorState(`Could not plot the currents: ${err.message}`));
    });
  }
}

/**
 * “Simulate this log” (issues 26 item 4, 29 item 3): a run of a catalogue robot or a
 * bundled scenario's robot driven by the log's own motion, from any trajectory source
 * the API has (`trajectory.from_experiment`: the commanded twist, the odometry's twist,
 * motor set-points or motor/wheel speeds with their unit, where they are measured and the
 * gear ratio); the API's errors land next to the control they name.
 */
function simulateForm(e, scenarios, catalogue) {
  const guess = guessSources(e);
  const classified = new Map(classifyColumns(e).map((c) => [c.header, c]));
  const unitOf = (hd) => classified.get(hd)?.unit || null;
  const robots = new Map();
  for (const r of catalogue) robots.set(`catalogue:${r.name}`, { request: r.name, robot: r.robot, text: `${r.robot?.name || r.name} (catalogue)`, title: r.title || r.name });
  for (const sc of scenarios) robots.set(`scenario:${sc.name}`, { request: sc.name, robot: sc.robot, text: `${sc.robot?.name || sc.name} (scenario ${sc.name})` });
  const robot = h('select', { id: 'sim-log-robot', 'data-path': 'robot' },
    catalogue.length ? h('optgroup', { label: 'Catalogue robots (sourced values)' },
      catalogue.map((r) => h('option', { value: `catalogue:${r.name}`, title: r.title || r.name }, robots.get(`catalogue:${r.name}`).text))) : null,
    scenarios.length ? h('optgroup', { label: 'Bundled scenarios’ robots' },
      scenarios.map((sc) => h('option', { value: `scenario:${sc.name}` }, robots.get(`scenario:${sc.name}`).text))) : null);
  const tagged = catalogue.find((r) => [r.name, r.title, r.robot?.name].some((n) => n && e.robot && n.toLowerCase() === String(e.robot).toLowerCase()));
  if (e.scenario && robots.has(`scenario:${e.scenario}`)) robot.value = `scenario:${e.scenario}`;
  else if (tagged) robot.value = `catalogue:${tagged.name}`;
  else if (scenarios.length) robot.value = `scenario:${scenarios[0].name}`;
  const source = h('select', { id: 'sim-log-source', 'data-path': 'trajectory.source' },
    Object.entries(SOURCES).filter(([k]) => k !== 'odometry' || guess.odometry).map(([k, text]) => h('option', { value: k }, text)));
  source.value = guess.preferred;
  const columnsBox = h('div', { class: 'grid', id: 'sim-log-columns' });
  const speedUnit = h('select', { id: 'sim-log-speed-unit', 'data-path': 'trajectory.speed_unit' });
  const at = h('select', { id: 'sim-log-at', 'data-path': 'trajectory.at' },
    h('option', { value: 'motor' }, 'at the motor (÷ gear)'), h('option', { value: 'wheel' }, 'at the wheel'));
  const gear = h('input', { type: 'text', inputmode: 'decimal', id: 'sim-log-gear', 'data-path': 'trajectory.gear_ratio', size: 8 });
  const speedBox = h('div', { class: 'grid', id: 'sim-log-speed-options' },
    field('Speed unit', speedUnit, { hint: 'm/s: the wheel’s tangential speed, divided by the wheel radius; rpm, rad/s, deg/s: a rotation rate.' }),
    field('Angular speeds measured', at, { hint: 'For rpm, rad/s and deg/s only.' }),
    field('Gear ratio', gear, { unit: 'motor : wheel', hint: 'Empty: the robot’s motor.gear_ratio.' }));
  const model = h('select', { id: 'sim-log-model', 'data-path': 'model' }, h('option', { value: 'dynamic' }, 'dynamic'), h('option', { value: 'quasi_static' }, 'quasi-static'));
  const go = h('button', { type: 'submit', class: 'primary', id: 'simulate-log' }, 'Simulate this log');
  const status = h('div', { 'aria-live': 'polite', id: 'simulate-log-status' });
  const form = h('form', { id: 'simulate-log-form', novalidate: true, 'aria-labelledby': 'simulate-log-title' },
    h('h3', { id: 'simulate-log-title', text: 'Simulate this log' }),
    h('p', { class: 'hint', text: 'A run of the chosen robot driven by the log’s own motion (units from the log’s units row or header, or stated below); then validate it against this log.' }),
    h('div', { class: 'grid sim-log-main' }, field('Robot', robot), field('Trajectory from', source), field('Model', model)),
    h('fieldset', {}, h('legend', { id: 'sim-log-columns-title' }, 'Columns of the log'), columnsBox, speedBox),
    h('div', { class: 'actions' }, go), status);
  let selects = {};

  const unitText = (hd) => (hd ? unitOf(hd) || 'no unit in the log' : '');
  function columnSelect(role, label, value, hint) {
    const sel = h('select', { id: `sim-log-${role}`, 'data-path': `trajectory.columns.${role}`, dataset: { role } },
      h('option', { value: '' }, role in { vx: 1, vy: 1, omega: 1 } ? '— zero —' : '— choose —'), e.kept_columns.map((c) => h('option', { value: c }, c)));
    sel.value = value || '';
    const unit = h('span', { class: 'muted column-unit', dataset: { role } }, unitText(sel.value));
    sel.addEventListener('change', () => { unit.textContent = unitText(sel.value); drawSpeedOptions(); });
    selects[role] = sel;
    const f = field(label, sel, { hint });
    f.querySelector('.control').append(' ', unit);
    return f;
  }
  function drawColumns() {
    clearFieldErrors(form);
    selects = {};
    const src = source.value;
    if (src === 'commanded_twist' || src === 'odometry') {
      const picked = src === 'odometry' ? guess.odometry || {} : guess.commanded_twist;
      columnsBox.replaceChildren(...['vx', 'vy', 'omega'].map((role) => columnSelect(role, { vx: 'vx [m/s]', vy: 'vy [m/s]', omega: 'ω [rad/s]' }[role], picked[role],
        src === 'odometry' ? 'the odometry’s body velocity' : null)));
    } else {
      const groups = motorGroupsOf(robots.get(robot.value)?.robot);
      const candidates = src === 'motor_setpoints' ? guess.motor_setpoints : guess.motor_speeds;
      const picked = guessMotorColumns(candidates.length ? candidates : [], groups);
      columnsBox.replaceChildren(...(groups.length ? groups.map((g) => columnSelect(g.label, g.name === g.label ? g.label : `${g.label} (${g.name})`, picked[g.label]))
        : [h('p', { class: 'hint' }, 'This robot has no driven wheels.')]));
    }
    drawSpeedOptions();
  }
  function drawSpeedOptions() {
    const perMotor = !(source.value === 'commanded_twist' || source.value === 'odometry');
    speedBox.hidden = !perMotor;
    if (!perMotor) return;
    const chosen = Object.values(selects).map((s) => s.value).filter(Boolean);
    const stated = [...new Set(chosen.map(unitOf).filter(Boolean))];
    const unstated = chosen.filter((hd) => !speedUnitKind(unitOf(hd)));
    const was = speedUnit.value;
    speedUnit.replaceChildren(
      h('option', { value: '' }, unstated.length ? '— choose (not in the log) —' : `as the log says (${stated.join(', ') || '—'})`),
      ...SPEED_UNITS.map((u) => h('option', { value: u }, u)));
    speedUnit.value = SPEED_UNITS.includes(was) ? was : '';
    speedUnit.disabled = chosen.length > 0 && unstated.length === 0;
    const r = robots.get(robot.value)?.robot;
    const g = r?.motor?.gear_ratio;
    gear.placeholder = Number.isFinite(g) ? `robot’s: ${g}` : 'robot’s';
  }
  robot.addEventListener('change', () => { if (!['commanded_twist', 'odometry'].includes(source.value)) drawColumns(); else drawSpeedOptions(); });
  source.addEventListener('change', drawColumns);
  drawColumns();

  form.addEventListener('submit', async (ev) => {
    ev.preventDefault();
    clearFieldErrors(form);
    const columns = Object.fromEntries(Object.entries(selects).map(([role, sel]) => [role, sel.value]));
    const units = Object.fromEntries(Object.values(columns).filter(Boolean).map((hd) => [hd, unitOf(hd)]));
    const { trajectory, errors } = buildLogTrajectory(e.id, {
      source: source.value, columns, units, speedUnit: speedUnit.value, at: at.value, gearRatio: gear.value,
    });
    if (errors.length) {
      showFieldErrors(form, { message: errors[0].message, details: { errors } });
      form.querySelector('[aria-invalid="true"]')?.focus();
      return;
    }
    const chosen = robots.get(robot.value);
    go.disabled = true;
    status.replaceChildren(h('p', { class: 'loading', text: 'Starting the run…' }));
    try {
      const run = await post('/api/runs', { robot: chosen.request, model: model.value, label: `log ${e.name}`, trajectory });
      status.replaceChildren(h('p', { class: 'ok', role: 'status', id: 'simulate-log-started', dataset: { runId: run.id } },
        'Run started: ', h('a', { href: `#/runs/${run.id}` }, 'follow it'), ', then ',
        h('a', { href: `#/validations?experiment=${encodeURIComponent(e.id)}&run=${encodeURIComponent(run.id)}` }, 'validate it against this log'), '.'));
    } catch (err) {
      status.replaceChildren();
      if (err instanceof ApiError) {
        showFieldErrors(form, err);
        form.querySelector('[aria-invalid="true"]')?.focus();
      } else {
        status.append(h('p', { class: 'field-error', role: 'alert' }, `Could not start the run: ${err.message}`));
      }
    } finally {
      go.disabled = false;
    }
  });
  return form;
}

function card(label, value) {
  return h('div', { class: 'card' }, h('div', { class: 'value', text: value }), h('div', { class: 'label', text: label }));
}

function table2(caption, headers, rows, id) {
  return h('table', { class: 'data', id },
    h('caption', { text: caption }),
    h('thead', {}, h('tr', {}, headers.map((t) => h('th', { scope: 'col', class: 'left' }, t)))),
    h('tbody', {}, rows.map((r) => h('tr', {}, r.map((c) => h('td', { class: 'left' }, c))))));
}

/**
 * Issue 29: whether every current channel of the preview is ≥ 0 (an unsigned sensor: the
 * validation compares such a log with |simulated|), said before the log is stored.
 */
export function unsignedNote(p) {
  const data = p.plot?.data || {};
  const channels = (p.plot?.columns || []).filter((c) => /^M\d+_a$/.test(c) || c === 'total_a');
  if (!channels.length) return null;
  const nonNegative = channels.every((c) => (data[c] || []).every((v) => v == null || !(v < 0)));
  if (!nonNegative) return null;
  return h('p', { class: 'hint', id: 'unsigned-note', role: 'note' },
    `Currents look unsigned: every channel (${channels.map((c) => c.replace(/_a$/, '')).join(', ')}) is ≥ 0. A validation or calibration then compares this log with |simulated| (current sign "auto").`);
}

/** A binary log's topics (ROS bag, MCAP, ULog), as `ros2 bag info` lists them. */
function topicsTable(p) {
  if (!p.topics?.length) return null;
  return h('div', { class: 'table-scroll' }, h('table', { class: 'data', id: 'preview-topics' },
    h('caption', { text: `Topics of the ${p.format}: series are named topic/field (e.g. /battery/current); map one below` }),
    h('thead', {}, h('tr', {}, ['Topic', 'Type', 'Messages', 'Rate [Hz]', 'Duration [s]'].map((t, k) => h('th', { scope: 'col', class: k < 2 ? 'left' : null }, t)))),
    h('tbody', {}, p.topics.map((t) => h('tr', { dataset: { topic: t.name } },
      h('td', { class: 'left', text: t.name }), h('td', { class: 'left', text: t.type_name }),
      h('td', { text: Number(t.messages).toLocaleString() }),
      h('td', { text: t.rate_hz == null ? '—' : formatNumber(t.rate_hz, 3) }),
      h('td', { text: formatNumber(t.duration_s, 3) }))))));
}

/** The upload form: drop zone and file input → preview → corrected mapping → store. */
function buildUpload(section, { scenarios, onStored }) {
  const input = h('input', { type: 'file', id: 'log-file', name: 'file', accept: '.csv,.txt,.tsv,.lvm,.dat,.bag,.mcap,.ulg,.json,.jsonl,.ndjson,.gz,text/csv,text/plain,application/json,application/octet-stream,application/gzip' });
  const zone = h('div', { class: 'dropzone', id: 'dropzone', 'aria-describedby': 'dropzone-hint' },
    h('p', {}, h('strong', { text: 'Drop a CSV log here' })),
    h('p', {}, h('label', { for: 'log-file' }, 'or choose a file: '), input),
    h('p', { class: 'hint', id: 'dropzone-hint', text: 'A time column and per-motor currents (M1..M4, or a total), any of , ; or tab as delimiter, decimal commas, units in the headers ([mA], (s)). Nothing is stored before you press Store.' }));
  const status = h('div', { id: 'upload-status', 'aria-live': 'polite' });
  const previewBox = h('div', { id: 'preview' });
  // How to read the top of the file: outside the preview, so that a file the detection
  // gets wrong (a preamble, an odd header) can be read again with them.
  const skipRows = h('input', { type: 'number', id: 'log-skip-rows', name: 'skip_rows', min: 0, step: 1, placeholder: '0', inputmode: 'numeric', 'data-path': 'meta.skip_rows' });
  const headerRows = h('input', { type: 'number', id: 'log-header-rows', name: 'header_rows', min: 0, step: 1, placeholder: 'detected', inputmode: 'numeric', 'data-path': 'meta.header_rows' });
  const sampleHz = h('input', { type: 'number', id: 'log-sample-hz', name: 'sample_hz', min: 0, step: 'any', placeholder: 'from the time column', inputmode: 'decimal', 'data-path': 'meta.sample_hz' });
  const reread = h('button', { type: 'button', id: 'reread-log', disabled: true }, 'Read the file again');
  const reading = h('form', { id: 'reading-form', class: 'reading', novalidate: true, 'aria-label': 'How to read the file' },
    h('div', { class: 'grid' },
      field('Lines to skip at the top', skipRows, { hint: 'a preamble before the header (default 0)' }),
      field('Header rows', headerRows, { hint: 'names, then units and/or short names; blank = detected, 0 = none' }),
      field('Sample rate [Hz]', sampleHz, { hint: 'for a file without a time column: row k at k / rate' }),
      h('div', { class: 'field' }, reread)));
  section.append(h('h2', { id: 'upload-title', text: 'Add a measured log' }), zone, reading, status, previewBox);

  let file = null;
  let preview = null;
  let detected = null;
  let previewPlot = null;
  let drawn = 0;

  /** The reading options, or null (with the errors shown next to their fields). */
  function readOptions() {
    clearFieldErrors(reading);
    const { options, errors } = readingOptions({ skipRows: skipRows.value, headerRows: headerRows.value, sampleHz: sampleHz.value });
    if (errors.length) {
      showFieldErrors(reading, { message: errors[0].message, details: { errors } });
      return null;
    }
    return options;
  }
  reading.addEventListener('submit', (e) => e.preventDefault());
  reread.addEventListener('click', () => {
    if (!file) return;
    detected = null;
    runPreview({});
  });

  zone.addEventListener('dragover', (e) => { e.preventDefault(); zone.classList.add('dragover'); });
  zone.addEventListener('dragenter', (e) => { e.preventDefault(); zone.classList.add('dragover'); });
  zone.addEventListener('dragleave', () => zone.classList.remove('dragover'));
  zone.addEventListener('drop', (e) => {
    e.preventDefault();
    zone.classList.remove('dragover');
    const dropped = e.dataTransfer?.files?.[0];
    if (dropped) choose(dropped);
  });
  input.addEventListener('change', () => { if (input.files?.[0]) choose(input.files[0]); });

  async function choose(f) {
    file = f;
    preview = null;
    detected = null;
    reread.disabled = false;
    previewPlot?.destroy();
    previewPlot = null;
    previewBox.replaceChildren();
    status.replaceChildren(h('p', { class: 'loading', text: `Reading ${f.name} (${formatBytes(f.size)})…` }));
    await runPreview({});
  }

  function formData(meta) {
    const data = new FormData();
    data.append('file', file, file.name);
    if (meta && Object.keys(meta).length) data.append('meta', new Blob([JSON.stringify(meta)], { type: 'application/json' }));
    return data;
  }

  async function runPreview(meta) {
    const read = readOptions();
    if (!read) return;
    try {
      const answer = await post('/api/experiments/preview', formData({ ...meta, ...read }));
      preview = answer;
      if (!detected) detected = answer;
      status.replaceChildren();
      renderPreview(meta);
    } catch (err) {
      showError(err, 'The file could not be read');
    }
  }

  function showError(err, what) {
    // An option the server refused (`meta.sample_hz` above its limit, `meta.supply_v`, a
    // column): said under its own field, announced there (issue 29 item 10: the sample
    // rate's error showed in the box above the preview, away from its field).
    const path = err instanceof ApiError ? err.details?.path : null;
    const home = typeof path === 'string' && path
      ? [reading, previewBox.querySelector('#preview-form')].find((f) => f && fieldForPath(f, path))
      : null;
    if (home) {
      status.replaceChildren();
      showFieldErrors(home, err);
      home.querySelector('[aria-invalid="true"]')?.focus();
      return;
    }
    const text = err instanceof ApiError && err.code === 'invalid_csv' ? describeCsvError(err)
      : err instanceof ApiError && err.status === 404 && err.code === 'no_route' ? 'This server has no preview route (POST /api/experiments/preview); store the file directly to see how it is read.'
        : err.message;
    status.replaceChildren(h('div', { class: 'error-state upload-error', role: 'alert', id: 'upload-error' },
      h('p', {}, h('strong', { text: `${what}: ` }), text),
      err instanceof ApiError && err.details?.line ? h('p', { class: 'hint', text: `HTTP ${err.status} ${err.code}` }) : null));
  }

  function renderPreview(meta) {
    const p = preview;
    const motorCount = Math.max(4, ...Object.keys(p.columns).filter((r) => /^M\d+$/.test(r)).map((r) => Number(r.slice(1))));
    const allRoles = roles(motorCount);
    const selects = {};
    // A column's unit as the server read it (units row first, then the header).
    const info = new Map((p.column_info || []).map((c) => [c.header, c]));
    const unitOf = (hd) => (info.has(hd) ? info.get(hd).unit || '' : headerUnit(hd));
    const mappingRows = allRoles.map((role) => {
      const select = h('select', { id: `role-${role}`, name: `role-${role}`, 'data-path': `meta.columns.${role}`, 'aria-label': `Column for ${roleLabel(role)}` },
        h('option', { value: NONE }, '— none —'),
        p.headers.map((hd) => h('option', { value: hd }, hd)));
      select.value = p.columns[role] || NONE;
      selects[role] = select;
      const unitCell = h('td', { class: 'left', dataset: { col: 'unit' } }, unitOf(select.value) || (select.value ? h('span', { class: 'muted' }, 'none in header') : '—'));
      select.addEventListener('change', () => {
        unitCell.textContent = unitOf(select.value) || (select.value ? 'none in header' : '—');
        markChanged();
      });
      const detectedHeader = detected?.columns?.[role];
      return h('tr', { dataset: { role } },
        h('th', { scope: 'row', class: 'left' }, `${role}`, h('span', { class: 'muted' }, ` (${roleLabel(role)})`)),
        h('td', { class: 'left' }, select),
        unitCell,
        h('td', { class: 'left muted' }, detectedHeader ? `detected: ${detectedHeader}` : 'not detected'));
    });
    const unmapped = p.headers.filter((hd) => !Object.values(p.columns).includes(hd));

    const timeUnit = h('select', { id: 'time-unit', name: 'time_unit', 'data-path': 'meta.time_unit' },
      h('option', { value: '' }, `as detected (${detected?.units?.time || p.units.time})`), h('option', { value: 's' }, 's'), h('option', { value: 'ms' }, 'ms'),
      h('option', { value: 'us' }, 'µs'), h('option', { value: 'ns' }, 'ns'));
    timeUnit.value = meta.time_unit || '';
    const currentUnit = h('select', { id: 'current-unit', name: 'current_unit', 'data-path': 'meta.current_unit' },
      h('option', { value: '' }, `as detected (${detected?.units?.current || p.units.current})`), h('option', { value: 'A' }, 'A'), h('option', { value: 'mA' }, 'mA'), h('option', { value: 'µA' }, 'µA'),
      // Counts of a driver that reports in steps (Kobuki: 10 mA): the API takes any scale.
      h('option', { value: '0.01 A' }, '0.01 A counts (10 mA)'), h('option', { value: '0.1 A' }, '0.1 A counts'));
    if (meta.current_unit && ![...currentUnit.options].some((o) => o.value === meta.current_unit)) {
      currentUnit.append(h('option', { value: meta.current_unit }, meta.current_unit));
    }
    currentUnit.value = meta.current_unit || '';
    const nameInput = h('input', { type: 'text', id: 'log-name', name: 'name', value: meta.name ?? (file.name || ''), maxlength: 200, 'data-path': 'meta.name', required: true });
    const robotInput = h('input', { type: 'text', id: 'log-robot', name: 'robot', value: meta.robot || '', 'data-path': 'meta.robot', placeholder: 'e.g. mecanum test platform' });
    const scenarioInput = scenarios.length
      ? h('select', { id: 'log-scenario', name: 'scenario', 'data-path': 'meta.scenario' }, h('option', { value: '' }, '— none —'), scenarios.map((s) => h('option', { value: s.name }, `${s.name}${s.title ? ` — ${s.title}` : ''}`)))
      : h('input', { type: 'text', id: 'log-scenario', name: 'scenario', 'data-path': 'meta.scenario' });
    scenarioInput.value = meta.scenario || '';
    const supplyInput = h('input', { type: 'number', id: 'log-supply', name: 'supply_v', step: 'any', min: 0, value: meta.supply_v ?? '', 'data-path': 'meta.supply_v', placeholder: 'from the validation' });
    const problems = h('div', { id: 'mapping-problems', 'aria-live': 'polite' });
    const refresh = h('button', { type: 'button', id: 'refresh-preview' }, 'Update preview');
    const store = h('button', { type: 'submit', class: 'primary', id: 'store-log' }, 'Store');
    const changedNote = h('span', { class: 'hint', id: 'changed-note' });

    const form = h('form', { id: 'preview-form', 'aria-labelledby': 'preview-title', novalidate: true },
      h('h3', { id: 'preview-title', text: `Preview of ${file.name}` }),
      h('div', { class: 'cards', id: 'preview-facts' },
        card('Format', p.format || 'CSV'),
        card('Delimiter', p.delimiter === '\t' ? 'tab' : `“${p.delimiter}”`),
        card('Decimal comma', p.decimal_comma ? 'yes' : 'no'),
        card('Samples', p.samples.toLocaleString()),
        card('Duration', formatDuration(p.duration_s)),
        card('Units read', `time ${p.units.time}, current ${p.units.current}`)),
      p.unmapped ? h('div', { class: 'error-state', role: 'alert', id: 'unmapped-error' },
        h('p', {}, h('strong', { text: 'Not every column could be mapped: ' }), p.unmapped.message),
        h('p', { class: 'hint', text: 'Choose the time and current columns below, then update the preview.' })) : null,
      p.warnings?.length ? h('ul', { class: 'warnings', id: 'preview-warnings' }, p.warnings.map((w) => h('li', { text: w }))) : null,
      unsignedNote(p),
      topicsTable(p),
      unmapped.length ? h('p', { class: 'warnings', id: 'unmapped' }, `Columns not used: ${unmapped.join(', ')}. Map them below if they hold a current.`) : null,
      h('table', { class: 'data', id: 'mapping-table' },
        h('caption', { text: 'Column mapping: the file’s column for each role' }),
        h('thead', {}, h('tr', {}, ['Role', 'Column in the file', 'Unit in the header', 'Detected'].map((t) => h('th', { scope: 'col', class: 'left' }, t)))),
        h('tbody', {}, mappingRows)),
      problems,
      h('fieldset', {}, h('legend', { text: 'Units and details' }),
        h('div', { class: 'grid' },
          field('Time unit', timeUnit, { hint: 'overrides the header' }),
          field('Current unit', currentUnit, { hint: 'overrides the headers' }),
          field('Name', nameInput),
          field('Robot (optional)', robotInput),
          field('Scenario (optional)', scenarioInput),
          field('Supply voltage (optional)', supplyInput, { unit: 'V' }))),
      h('div', { id: 'preview-plot' }),
      rowsTable(p),
      h('div', { class: 'actions' }, refresh, store, changedNote));
    previewPlot?.destroy();
    previewPlot = null;
    previewBox.replaceChildren(form);
    drawPreview(form.querySelector('#preview-plot'), p);

    function currentMeta() {
      const columns = {};
      for (const [role, select] of Object.entries(selects)) columns[role] = select.value;
      return buildMeta({
        name: nameInput.value, robot: robotInput.value, scenario: scenarioInput.value, supplyV: supplyInput.value,
        columns, timeUnit: timeUnit.value, currentUnit: currentUnit.value,
      });
    }
    function checkMapping() {
      const columns = {};
      for (const [role, select] of Object.entries(selects)) columns[role] = select.value;
      const list = mappingProblems(columns, { sampleHz: sampleHz.value.trim() });
      problems.replaceChildren(...list.map((m) => h('p', { class: 'field-error', role: 'alert', text: m })));
      return list.length === 0;
    }
    function markChanged() {
      checkMapping();
      const m = currentMeta();
      const shown = sameMapping(m.columns, preview.columns) && (m.time_unit || '') === (meta.time_unit || '') && (m.current_unit || '') === (meta.current_unit || '');
      changedNote.textContent = shown ? '' : 'Changed: the first rows below are from the previous mapping until you update the preview.';
    }
    timeUnit.addEventListener('change', markChanged);
    currentUnit.addEventListener('change', markChanged);
    refresh.addEventListener('click', () => {
      if (!checkMapping()) return;
      const m = currentMeta();
      runPreview({ ...m, columns: cleanMapping(m.columns) });
    });
    form.addEventListener('submit', async (e) => {
      e.preventDefault();
      if (!checkMapping()) return;
      const read = readOptions();
      if (!read) return;
      const m = { ...currentMeta(), ...read };
      store.disabled = true;
      status.replaceChildren(h('p', { class: 'loading', text: 'Storing…' }));
      try {
        const stored = await post('/api/experiments', formData(m));
        status.replaceChildren(h('p', { class: 'ok', role: 'status', id: 'stored-note', dataset: { experimentId: stored.id } },
          `Stored “${stored.name}”: ${stored.samples.toLocaleString()} samples, ${formatDuration(stored.duration_s)}.`));
        onStored(stored.id);
      } catch (err) {
        store.disabled = false;
        showError(err, 'Not stored');
      }
    });
    checkMapping();
  }

  /** The whole log's channels as read, before anything is stored (the preview's `plot`). */
  async function drawPreview(box, p) {
    const plot = p.plot;
    const channels = currentChannels(plot?.columns || []);
    if (!plot || !channels.length || !(plot.data.t_s || []).length) return;
    const x = plot.data.t_s;
    const ys = channels.map((c) => plot.data[c]);
    const mine = ++drawn;
    const shown = await timePlot(box, {
      title: 'The log’s currents as read (nothing stored yet)', yLabel: 'current [A]', labels: channels.map(channelLabel),
      id: 'preview-currents', height: 220,
      // The preview's series is already downsampled (extremes kept): a zoom cuts it here.
      fetchData: async ({ fromS, toS }) => ({ ...windowOf(x, ys, { fromS, toS, maxPoints: x.length }), totalSamples: plot.total_samples }),
    });
    // A newer preview replaced this one while it was drawn.
    if (mine !== drawn || !box.isConnected) shown.destroy();
    else previewPlot = shown;
  }
}

/** The preview's first rows in SI units, one column per role read. */
function rowsTable(p) {
  const order = roles(16).filter((r) => p.rows.some((row) => r in row));
  if (!p.rows.length && p.first_rows?.length) {
    // Nothing mapped yet: the file's own cells, so the columns can be recognised.
    return h('div', { class: 'table-scroll' }, h('table', { class: 'data', id: 'preview-raw-rows' },
      h('caption', { text: `First ${p.first_rows.length} rows of the file as written` }),
      h('thead', {}, h('tr', {}, p.headers.map((hd) => h('th', { scope: 'col' }, hd)))),
      h('tbody', {}, p.first_rows.map((r) => h('tr', {}, r.map((c) => h('td', {}, c)))))));
  }
  if (!p.rows.length) return emptyState('The file has no data rows.');
  return h('table', { class: 'data', id: 'preview-rows' },
    h('caption', { text: `First ${p.rows.length} rows as read (SI units)` }),
    h('thead', {}, h('tr', {}, order.map((r) => h('th', { scope: 'col', dataset: { role: r } }, `${r} [${roleUnit(r)}]`)))),
    h('tbody', {}, p.rows.map((row) => h('tr', {}, order.map((r) => h('td', { dataset: { role: r } }, formatNumber(row[r], 6)))))));
}
