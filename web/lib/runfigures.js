// Server-rendered figures (plotters) on the run and comparison pages. Whether this
// server has the figure routes is read once from its OpenAPI document, so a build that
// predates them shows a note instead of requesting images that 404.
import { h } from './dom.js';
import { figureLinks } from './plot.js';

let routes = null;

/** The set of route templates the server serves (`/api/runs/{id}/figures/{name}`, ...). */
export function serverRoutes() {
  routes ||= fetch('/api/openapi.json', { headers: { Accept: 'application/json' } })
    .then((r) => (r.ok ? r.json() : { paths: {} }))
    .then((doc) => new Set(Object.keys(doc.paths || {})))
    .catch(() => new Set());
  return routes;
}

/** True when the server documents `template` (e.g. `/api/runs/{id}/figures/{name}`). */
export async function hasRoute(template) {
  return (await serverRoutes()).has(template);
}

/**
 * A figure element: the server's SVG of `figUrl` with SVG/PNG download links when
 * `available`, otherwise (or if the image fails) a note, and `fallback()` (an element)
 * drawn in its place if given.
 */
export function serverFigure(figUrl, title, { available, fallback, className = 'server-figure' } = {}) {
  const figure = h('figure', { class: className, dataset: { figure: title } });
  const note = (text) => h('p', { class: 'figure-note' }, text);
  const showFallback = (reason) => {
    figure.replaceChildren(h('figcaption', {}, h('span', {}, title)), note(reason));
    if (fallback) {
      try { figure.append(fallback()); } catch (err) { figure.append(note(`Could not draw it here: ${err.message}`)); }
    }
  };
  if (!available) {
    showFallback(`This server build has no figure routes yet, so there is no server-rendered “${title}”.${fallback ? ' Drawn in the browser instead:' : ''}`);
    return figure;
  }
  const img = h('img', { class: 'figure-img', src: `${figUrl}?format=svg`, alt: `${title} (server figure)` });
  img.addEventListener('error', () => showFallback(`The server could not render “${title}”.${fallback ? ' Drawn in the browser instead:' : ''}`));
  figure.append(h('figcaption', {}, h('span', {}, title), figureLinks(figUrl)), img);
  return figure;
}
