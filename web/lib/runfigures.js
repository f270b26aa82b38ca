// Server-rendered figures (plotters) on the run and comparison pages.
import { h } from './dom.js';
import { figureLinks } from './plot.js';

/**
 * A figure element: the server's SVG of `figUrl` with SVG/PNG download links; if the
 * image fails, a note, and `fallback()` (an element) drawn in its place if given. With
 * `after` (a promise), the image is asked for once it settles: the run page renders its
 * plots first, so that the server renders the figure after their series answers.
 */
export function serverFigure(figUrl, title, { fallback, className = 'server-figure', after } = {}) {
  const figure = h('figure', { class: className, dataset: { figure: title } });
  const note = (text) => h('p', { class: 'figure-note' }, text);
  const showFallback = (reason) => {
    figure.replaceChildren(h('figcaption', {}, h('span', {}, title)), note(reason));
    if (fallback) {
      try { figure.append(fallback()); } catch (err) { figure.append(note(`Could not draw it here: ${err.message}`)); }
    }
  };
  const src = `${figUrl}?format=svg`;
  const img = h('img', { class: 'figure-img', src: after ? undefined : src, alt: `${title} (server figure)` });
  img.addEventListener('error', () => showFallback(`The server could not render “${title}”.${fallback ? ' Drawn in the browser instead:' : ''}`));
  if (after) Promise.resolve(after).finally(() => { img.src = src; }).catch(() => {});
  figure.append(h('figcaption', {}, h('span', {}, title), figureLinks(figUrl)), img);
  return figure;
}
