// Server-rendered figures (plotters) on the run and comparison pages.
import { h } from './dom.js';
import { figureLinks } from './plot.js';

/**
 * A figure element: the server's SVG of `figUrl` with SVG/PNG download links; if the
 * image fails, a note, and `fallback()` (an element) drawn in its place if given.
 */
export function serverFigure(figUrl, title, { fallback, className = 'server-figure' } = {}) {
  const figure = h('figure', { class: className, dataset: { figure: title } });
  const note = (text) => h('p', { class: 'figure-note' }, text);
  const showFallback = (reason) => {
    figure.replaceChildren(h('figcaption', {}, h('span', {}, title)), note(reason));
    if (fallback) {
      try { figure.append(fallback()); } catch (err) { figure.append(note(`Could not draw it here: ${err.message}`)); }
    }
  };
  const img = h('img', { class: 'figure-img', src: `${figUrl}?format=svg`, alt: `${title} (server figure)` });
  img.addEventListener('error', () => showFallback(`The server could not render “${title}”.${fallback ? ' Drawn in the browser instead:' : ''}`));
  figure.append(h('figcaption', {}, h('span', {}, title), figureLinks(figUrl)), img);
  return figure;
}
