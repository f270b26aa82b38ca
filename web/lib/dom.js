// Small DOM helpers: element building, empty/error states and placing an API error next
// to the form field it names.

/**
 * Builds an element. `props`: `class`, `text`, `dataset`, `on*` listeners, `style`
 * (an object), booleans as present/absent attributes, anything else as an attribute.
 */
export function h(tag, props = {}, ...children) {
  const el = document.createElement(tag);
  for (const [key, value] of Object.entries(props || {})) {
    if (value === undefined || value === null || value === false) continue;
    if (key === 'class') el.className = value;
    else if (key === 'text') el.textContent = value;
    else if (key === 'dataset') Object.assign(el.dataset, value);
    else if (key === 'style' && typeof value === 'object') Object.assign(el.style, value);
    else if (key.startsWith('on') && typeof value === 'function') el.addEventListener(key.slice(2), value);
    else if (key === 'value' && 'value' in el) el.value = value;
    else if (value === true) el.setAttribute(key, '');
    else el.setAttribute(key, String(value));
  }
  append(el, children);
  return el;
}

function append(el, children) {
  for (const child of children.flat(Infinity)) {
    if (child === undefined || child === null || child === false) continue;
    el.append(child instanceof Node ? child : document.createTextNode(String(child)));
  }
}

/** A page heading with optional actions on the right. */
export function pageHeader(title, ...actions) {
  return h('div', { class: 'page-header' }, h('h1', { text: title }), h('div', { class: 'actions' }, actions));
}

/** What a page shows when there is nothing yet, with what to do about it. */
export function emptyState(message, ...actions) {
  return h('div', { class: 'empty-state', role: 'status' }, h('p', { text: message }), actions);
}

/** What a page shows when loading failed. */
export function errorState(message, ...actions) {
  return h('div', { class: 'error-state', role: 'alert' }, h('p', {}, h('strong', { text: 'Error: ' }), message), actions);
}

/** A table from rows: `columns` = [{ key, label, format?(value, row), align? }]. */
export function table(columns, rows, { caption, className = 'data' } = {}) {
  return h('table', { class: className },
    caption ? h('caption', { text: caption }) : null,
    h('thead', {}, h('tr', {}, columns.map((c) => h('th', { scope: 'col', class: c.align === 'left' ? 'left' : null }, c.label)))),
    h('tbody', {}, rows.map((row) => h('tr', {}, columns.map((c) => {
      const value = typeof c.key === 'function' ? c.key(row) : row[c.key];
      const shown = c.format ? c.format(value, row) : value;
      return h('td', { class: c.align === 'left' ? 'left' : null, dataset: { col: typeof c.key === 'string' ? c.key : c.label } }, shown ?? '—');
    })))));
}

/** Removes the messages `showFieldErrors` placed. */
export function clearFieldErrors(form) {
  for (const el of form.querySelectorAll('.field-error, .form-error')) el.remove();
  for (const el of form.querySelectorAll('[aria-invalid]')) {
    el.removeAttribute('aria-invalid');
    el.removeAttribute('aria-describedby');
  }
}

/**
 * The form control whose `data-path` is the longest prefix of an API error's JSON path
 * (`robot.wheels[2].radius_m` lands on `robot.wheels` if there is no finer field).
 */
export function fieldForPath(form, path) {
  let best = null;
  let bestLength = -1;
  for (const el of form.querySelectorAll('[data-path]')) {
    const p = el.dataset.path;
    const matches = path === p || path.startsWith(p + '.') || path.startsWith(p + '[');
    if (matches && p.length > bestLength) {
      best = el;
      bestLength = p.length;
    }
  }
  return best;
}

let errorIds = 0;

/**
 * Shows an API error (`{code, message, details}`) next to the field it names: every
 * entry of `details.errors`, or `details.path`. What names no field goes on top of the
 * form. Returns the number of messages placed next to fields.
 */
export function showFieldErrors(form, error) {
  clearFieldErrors(form);
  const details = error.details || {};
  const entries = Array.isArray(details.errors) && details.errors.length
    ? details.errors
    : [{ path: details.path, message: error.message }];
  const unplaced = [];
  let placed = 0;
  for (const entry of entries) {
    const field = typeof entry.path === 'string' ? fieldForPath(form, entry.path) : null;
    if (!field) {
      unplaced.push(entry);
      continue;
    }
    const id = `field-error-${++errorIds}`;
    const message = h('p', { class: 'field-error', id, role: 'alert', dataset: { path: entry.path } }, fieldMessage(form, field, entry, error));
    field.setAttribute('aria-invalid', 'true');
    field.setAttribute('aria-describedby', id);
    (field.closest('.field') || field).after(message);
    placed++;
  }
  if (unplaced.length || placed === 0) {
    const text = unplaced.length
      ? unplaced.map((e) => withPath(e.path, e.message || error.message)).join(' · ')
      : error.message;
    form.prepend(h('div', { class: 'form-error', role: 'alert' }, text));
  }
  return placed;
}

/**
 * A message that names its field once: `robot.mass_kg` + `must be a number` →
 * `robot.mass_kg: must be a number`; one that already starts with its path (the API's
 * top-level messages do) is left as it is.
 */
export function withPath(path, message) {
  const text = String(message ?? '');
  if (!path || text.startsWith(path)) return text;
  return `${path}: ${text}`;
}

/**
 * The text put next to a field: the entry's message without a repeated location (the
 * field is right there), and a message with no subject (`must be a number`) given the
 * field's label as one (`Mass must be a number`).
 */
function fieldMessage(form, field, entry, error) {
  let text = String(entry.message || error.message || '');
  const path = entry.path || '';
  if (path && text.startsWith(path)) text = text.slice(path.length).replace(/^[:\s]+/, '');
  if (/^must\b/.test(text)) {
    const label = form.querySelector(`label[for="${CSS.escape(field.id || '')}"]`)?.textContent?.trim();
    if (label) text = `${label} ${text}`;
  }
  return text;
}

/** A labelled form control: `h('input')` or a select, with its unit beside it. */
export function field(label, control, { unit, hint } = {}) {
  const id = control.id || `f-${Math.random().toString(36).slice(2, 9)}`;
  control.id = id;
  return h('div', { class: 'field' },
    h('label', { for: id }, label),
    h('div', { class: 'control' }, control, unit ? h('span', { class: 'unit', text: unit }) : null),
    hint ? h('p', { class: 'hint' }, hint) : null);
}

/**
 * A link to a section of the model's description the binary serves (`/docs/model`,
 * web/docs/model.html), opened beside the page so a form keeps what was typed.
 */
export function docLink(section, text = 'how the model works') {
  return h('a', { href: `/docs/model#${section}`, class: 'doc-link', target: '_blank', rel: 'noopener' }, text);
}

/** A progress bar with an accessible value. */
export function progressBar(fraction, label) {
  const pct = Math.round(Math.max(0, Math.min(1, fraction || 0)) * 100);
  return h('div', { class: 'progress', role: 'progressbar', 'aria-valuemin': 0, 'aria-valuemax': 100, 'aria-valuenow': pct, 'aria-label': label || 'progress' },
    h('div', { class: 'track' }, h('div', { class: 'bar', style: { width: `${pct}%` } })),
    h('span', { class: 'pct', text: `${pct} %` }));
}

/** Updates a bar made by `progressBar`. */
export function setProgress(el, fraction) {
  const pct = Math.round(Math.max(0, Math.min(1, fraction || 0)) * 100);
  el.setAttribute('aria-valuenow', pct);
  el.querySelector('.bar').style.width = `${pct}%`;
  el.querySelector('.pct').textContent = `${pct} %`;
}
