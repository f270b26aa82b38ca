// Interactive time plots on the vendored uPlot (web/vendor/uplot, MIT). A plot owns a
// `fetchData` callback and asks it again for every zoom or pan, with the visible window
// and a point budget from its width: the server downsamples (`max_points`, peaks kept),
// so a 10-minute 1 kHz log stays smooth. Drag to zoom, double-click or "Reset" to see
// everything; the buttons zoom and pan from the keyboard.
import { h } from './dom.js';
import { formatCount, formatTick } from './format.js';
import { panWindow, wheelZoom, zoomWindow } from './series.js';

/** Okabe-Ito: distinguishable with the common colour-vision deficiencies. */
export const PALETTE = ['#0072B2', '#D55E00', '#009E73', '#CC79A7', '#E69F00', '#56B4E9', '#000000', '#F0E442'];

/** The uPlot script (web/vendor/uplot, MIT), preloaded by index.html. */
const UPLOT_SRC = '/vendor/uplot/uPlot.iife.min.js';
let uPlotLoading = null;

/**
 * uPlot once its script has run. index.html only preloads it: the first page to plot
 * adds the script, so that its evaluation (the largest script, ~60 ms on the loaded test
 * machine) does not hold up the router and the page's first requests (issue 15: the run
 * page drawn in 0.5 s). The run page starts it once its series requests are sent.
 */
export function uPlotReady() {
  if (window.uPlot) return Promise.resolve(window.uPlot);
  if (!uPlotLoading) {
    uPlotLoading = new Promise((resolve, reject) => {
      const script = document.createElement('script');
      script.src = UPLOT_SRC;
      script.addEventListener('load', () => resolve(window.uPlot), { once: true });
      script.addEventListener('error', () => { uPlotLoading = null; reject(new Error('the uPlot script did not load')); }, { once: true });
      document.head.append(script);
    });
  }
  return uPlotLoading;
}

/** Redraw timings the browser tests read (`window.omnisimPerf`). */
function record(entry) {
  (window.omnisimPerf ||= []).push(entry);
}

/** Links that download a server-rendered figure (plotters) as SVG and PNG. */
export function figureLinks(url) {
  if (!url) return null;
  const sep = url.includes('?') ? '&' : '?';
  return h('span', { class: 'figure-links' },
    h('a', { href: `${url}${sep}format=svg&download=1`, download: '' }, 'SVG'),
    ' · ',
    h('a', { href: `${url}${sep}format=png&download=1`, download: '' }, 'PNG'));
}

/**
 * Appends a plot to `container` and draws it.
 * - `fetchData({ fromS, toS, widthPx, signal })` resolves to `{ x: number[], ys: number[][],
 *   totalSamples?, reduction? }` (`fromS`/`toS` undefined for the whole series; `reduction`
 *   says how a shortened series was made, "peaks kept" when absent).
 * - `labels`: one per `ys` entry; `yLabel`/`xLabel` carry units (`current [A]`).
 * - `figureUrl`: the server figure of the same plot, for the SVG/PNG links.
 * - `width`: the width to draw at first, when the caller knows it (no layout forced to
 *   measure it; the plot follows its real width as it changes).
 * Returns `{ element, plot, zoomTo(from, to), reset(), destroy() }`.
 */
/** Plots sharing a `group`: one zoom moves them all, one cursor shows on all (uPlot cursor.sync). */
const GROUPS = new Map();

/** Dash patterns by series index: lines that coincide (M1 = M4) stay visible. */
export const DASHES = [[], [7, 4], [2, 3], [10, 3, 2, 3], [4, 4], [1, 2], [12, 4], [6, 2, 1, 2]];

export async function timePlot(container, { title, xLabel = 'time [s]', yLabel, labels, fetchData, figureUrl, height = 280, id, group, width, scatter = false, noun = 'samples' }) {
  const area = h('div', { class: 'plot-area' });
  const status = h('span', { class: 'plot-status', 'aria-live': 'polite' });
  const buttons = {
    zoomIn: h('button', { type: 'button', title: `Zoom in (${scatter ? 'x axis' : 'time'})` }, 'Zoom in'),
    zoomOut: h('button', { type: 'button', title: `Zoom out (${scatter ? 'x axis' : 'time'})` }, 'Zoom out'),
    left: h('button', { type: 'button', title: 'Pan left', 'aria-label': 'Pan left' }, '←'),
    right: h('button', { type: 'button', title: 'Pan right', 'aria-label': 'Pan right' }, '→'),
    reset: h('button', { type: 'button', title: scatter ? 'Show every point' : 'Show the whole series' }, 'Reset'),
    png: h('button', { type: 'button', title: 'Download the plot as shown (the zoomed window) as PNG' }, 'PNG'),
  };
  const element = h('figure', { class: 'plot', id, dataset: { plot: title } },
    h('figcaption', {}, h('span', { class: 'plot-title', text: title }), figureLinks(figureUrl)),
    h('div', { class: 'plot-toolbar', role: 'toolbar', 'aria-label': `${title}: zoom and pan` }, Object.values(buttons), status),
    area);
  container.append(element);

  let controller = new AbortController();
  // Measured once, after a microtask: plots created together (the run page's five) first
  // all append their elements, so one layout serves every measurement; measuring right
  // after each append forced a layout per plot (~70 ms on the run page).
  await Promise.resolve();
  const width0 = Number.isFinite(width) && width > 0 ? Math.max(320, Math.floor(width)) : widthOf(area);
  const [first] = await Promise.all([fetchData({ widthPx: width0, signal: controller.signal }), uPlotReady()]);
  if (!first.x.length) {
    area.append(h('p', { class: 'empty-state', text: 'No samples to plot.' }));
    return { element, plot: null, zoomTo() {}, reset() {}, destroy() {} };
  }
  const full = [first.x[0], first.x[first.x.length - 1]];
  const pointSize = first.x.length > 2000 ? 4 : first.x.length > 300 ? 7 : 11;
  let view = full.slice();

  const opts = {
    width: width0,
    height,
    // A scatter's y range is that of every point in the x window: uPlot's own looks
    // between the first indices of the window's ends, and points share x values there.
    // Its x range has a margin too: uPlot draws the indices between the first points at
    // the range's ends, so with the range ending exactly on a shared x (25 runs at one
    // mass) only the first of them was drawn (issue 29 item 4).
    scales: { x: { time: false, ...(scatter ? { range: scatterXRange } : {}) }, ...(scatter ? { y: { range: scatterRange } } : {}) },
    axes: [
      { label: xLabel, stroke: '#333', grid: { stroke: '#e4e4e4' }, values: tickLabels },
      { label: yLabel, stroke: '#333', grid: { stroke: '#e4e4e4' }, size: 60, values: tickLabels },
    ],
    series: [
      { label: xLabel },
      ...labels.map((label, k) => ({ label, stroke: PALETTE[k % PALETTE.length], width: 1.5, dash: DASHES[k % DASHES.length],
        // `scatter`: points only (a sweep's runs), never a line joining them.
        // Later series draw smaller points, so a point on top of another leaves a ring;
        // thousands of points are drawn small.
        ...(scatter ? { paths: () => null, points: { show: true, size: Math.max(3, pointSize - 2 * (k % 4)), width: 1, fill: PALETTE[k % PALETTE.length] } } : {}) })),
    ],
    cursor: { drag: { x: true, y: false, setScale: false }, ...(group ? { sync: { key: `omnisim-${group}`, scales: ['x', null] } } : {}) },
    hooks: {
      // A series shown or hidden (by mouse or keyboard): its legend entry says which.
      setSeries: [(u, k) => legendState(u, k)],
      setSelect: [(u) => {
        if (u.select.width < 4) return;
        const lo = u.posToVal(u.select.left, 'x');
        const hi = u.posToVal(u.select.left + u.select.width, 'x');
        u.setSelect({ left: 0, top: 0, width: 0, height: 0 }, false);
        zoomTo(lo, hi);
      }],
    },
  };
  const plot = new window.uPlot(opts, [first.x, ...first.ys], area);
  // The browser tests read what is drawn (`element.uplot.data`).
  element.uplot = plot;
  showStatus(first);
  area.addEventListener('dblclick', () => reset());

  // Legend entries are switches a keyboard reaches (Tab) and toggles (Enter or Space),
  // as a click does.
  const legendRows = [...element.querySelectorAll('.u-legend .u-series')];
  legendRows.forEach((tr, k) => {
    if (k === 0) return;
    tr.tabIndex = 0;
    tr.setAttribute('role', 'switch');
    tr.setAttribute('aria-label', `${labels[k - 1]}`);
    tr.addEventListener('keydown', (e) => {
      if (e.key !== 'Enter' && e.key !== ' ') return;
      e.preventDefault();
      plot.setSeries(k, { show: !plot.series[k].show });
    });
    legendState(plot, k);
  });
  function legendState(u, k) {
    const tr = (legendRows || [])[k];
    if (tr && k > 0) tr.setAttribute('aria-checked', String(Boolean(u.series[k].show)));
  }

  // The mouse wheel zooms the time axis about the pointer (up: in, down: out) once the
  // plot has been clicked, until the pointer leaves it: on its way up or down the page
  // the wheel scrolls the page, as a reader expects, and the status line says how to
  // zoom. The windows of a quick spin of the wheel are fetched once, when it pauses.
  let wheelTimer = null;
  let wheelView = null;
  let wheelZooms = false;
  let hintTimer = null;
  plot.over.addEventListener('pointerdown', () => { wheelZooms = true; });
  plot.over.addEventListener('pointerleave', () => { wheelZooms = false; });
  plot.over.addEventListener('wheel', (e) => {
    if (e.deltaY === 0 || e.ctrlKey) return;
    if (!wheelZooms) {
      if (!hintTimer) {
        const shown = status.textContent;
        status.textContent = 'Click the plot, then the wheel zooms';
        hintTimer = setTimeout(() => {
          hintTimer = null;
          if (status.textContent === 'Click the plot, then the wheel zooms') status.textContent = shown;
        }, 2000);
      }
      return;
    }
    e.preventDefault();
    const base = wheelView || view;
    const at = plot.posToVal(e.clientX - plot.over.getBoundingClientRect().left, 'x');
    const [lo, hi] = wheelZoom(base, at, e.deltaY < 0 ? 0.8 : 1.25, full);
    wheelView = [lo, hi];
    plot.setScale('x', { min: lo, max: hi });
    clearTimeout(wheelTimer);
    wheelTimer = setTimeout(() => { const w = wheelView; wheelView = null; zoomTo(w[0], w[1]); }, 120);
  }, { passive: false });

  const member = { zoomTo: (lo, hi) => zoomTo(lo, hi, { propagate: false }) };
  if (group) {
    if (!GROUPS.has(group)) GROUPS.set(group, new Set());
    GROUPS.get(group).add(member);
  }

  async function zoomTo(lo, hi, { propagate = true } = {}) {
    // The other plots of the group follow the same time window.
    if (group && propagate) for (const other of GROUPS.get(group) || []) if (other !== member) other.zoomTo(lo, hi);
    lo = Math.max(full[0], lo);
    hi = Math.min(full[1], hi);
    if (!(hi > lo)) return;
    controller.abort();
    controller = new AbortController();
    const started = performance.now();
    let data;
    try {
      const whole = lo <= full[0] && hi >= full[1];
      data = await fetchData({ fromS: whole ? undefined : lo, toS: whole ? undefined : hi, widthPx: widthOf(area), signal: controller.signal });
    } catch (err) {
      if (err.name !== 'AbortError') status.textContent = `Could not load: ${err.message}`;
      return;
    }
    const fetched = performance.now();
    view = [lo, hi];
    plot.batch(() => {
      plot.setData([data.x, ...data.ys], false);
      // A scatter keeps a margin so that points sharing the window's end x are drawn.
      const [min, max] = scatter ? scatterXRange(null, lo, hi) : [lo, hi];
      plot.setScale('x', { min, max });
    });
    const drawn = performance.now();
    record({ what: 'zoom', plot: title, points: data.x.length * data.ys.length, fetch_ms: fetched - started, redraw_ms: drawn - fetched, total_ms: drawn - started });
    showStatus(data);
    element.dataset.from = String(lo);
    element.dataset.to = String(hi);
  }

  function reset() { return zoomTo(full[0], full[1]); }

  function showStatus(data) {
    const n = data.x.length;
    status.textContent = data.totalSamples && data.totalSamples > n
      ? `${formatCount(n)} of ${formatCount(data.totalSamples)} ${noun} shown (${data.reduction || 'peaks kept'})`
      : `${formatCount(n)} ${noun}`;
  }

  buttons.zoomIn.addEventListener('click', () => zoomTo(...zoomWindow(view, 0.5, full)));
  buttons.zoomOut.addEventListener('click', () => zoomTo(...zoomWindow(view, 2, full)));
  buttons.left.addEventListener('click', () => zoomTo(...panWindow(view, -0.5, full)));
  buttons.right.addEventListener('click', () => zoomTo(...panWindow(view, 0.5, full)));
  buttons.reset.addEventListener('click', () => reset());
  buttons.png.addEventListener('click', () => {
    // The canvas as drawn: the zoomed window, with the legend's series.
    const a = h('a', { href: plot.ctx.canvas.toDataURL('image/png'), download: `${(id || title).replace(/[^\w.-]+/g, '_')}_${view[0].toFixed(3)}-${view[1].toFixed(3)}${scatter ? '' : 's'}.png` });
    document.body.append(a);
    a.click();
    a.remove();
  });

  // Redrawn only when the width really changed (the observer also reports the first size,
  // which the plot was drawn at), read from the observer's entry without forcing a layout.
  const resize = new ResizeObserver((entries) => {
    const w = Math.max(320, Math.floor(entries[entries.length - 1].contentRect.width || 0));
    if (w !== plot.width) plot.setSize({ width: w, height });
  });
  resize.observe(area);

  return {
    element, plot, zoomTo, reset,
    destroy() { clearTimeout(wheelTimer); GROUPS.get(group)?.delete(member); resize.disconnect(); controller.abort(); plot.destroy(); },
  };
}

/** uPlot's `axes[].values`: tick labels with the decimals of their spacing, without Intl. */
function tickLabels(u, splits, axisIdx, space, step) {
  return splits.map((v) => (v == null ? '' : formatTick(v, step)));
}

/** A scatter's x range: the data's, with a 3 % margin (1 either side of a single x). */
export function scatterXRange(u, min, max) {
  if (min == null || max == null || !Number.isFinite(min) || !Number.isFinite(max)) return [min, max];
  const pad = max > min ? 0.03 * (max - min) : Math.max(1, Math.abs(min) * 0.03);
  return [min - pad, max + pad];
}

/** The y range of a scatter's shown points within the x scale, with a margin. */
function scatterRange(u) {
  const xs = u.data[0];
  const lo = u.scales.x?.min ?? -Infinity;
  const hi = u.scales.x?.max ?? Infinity;
  let min = Infinity;
  let max = -Infinity;
  for (let s = 1; s < u.data.length; s++) {
    if (u.series[s]?.show === false) continue;
    const ys = u.data[s];
    for (let i = 0; i < xs.length; i++) {
      const y = ys[i];
      if (y === null || y === undefined || xs[i] < lo || xs[i] > hi) continue;
      if (y < min) min = y;
      if (y > max) max = y;
    }
  }
  if (!(min <= max)) return [0, 1];
  const pad = (max - min) * 0.08 || Math.abs(max) * 0.05 || 1;
  return [min - pad, max + pad];
}

function widthOf(el) {
  return Math.max(320, Math.floor(el.getBoundingClientRect().width || el.parentElement?.getBoundingClientRect().width || 800));
}

/**
 * `fetchData` for a stored series route (`/api/runs/ID/series`, `/api/experiments/ID/series`):
 * picks `columns` from the JSON answer, converted with `transform(values, column)` if given.
 */
export function seriesFetcher(url, columns, { transform, timeColumn = 't_s' } = {}) {
  return async ({ fromS, toS, widthPx, signal }) => {
    const { windowQuery } = await import('./series.js');
    const query = windowQuery({ fromS, toS, widthPx });
    const { get } = await import('./api.js');
    const body = await get(`${url}?${query}`, { signal });
    const x = body.data[timeColumn] || [];
    const ys = columns.map((c) => {
      const values = body.data[c] || new Array(x.length).fill(null);
      return transform ? transform(values, c, x) : values;
    });
    return { x, ys, totalSamples: body.total_samples ?? body.samples };
  };
}
