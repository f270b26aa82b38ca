// Starts a run page's first requests while the dashboard's modules load (issue 15: the run
// page drawn in 0.5 s; the modules take ~0.2 s to arrive and compile, and the requests
// waited for them). An async module (index.html): it runs as soon as it and lib/series.js
// have arrived, ahead of the router's module graph, and takes the point budget and the
// plots' inset from lib/series.js instead of copies (issue 28 item 8): the run, and once it
// is known to be done its two series requests at the budget of the width the plots will
// have (the plots' shared window, and the energy curve's `t_s,e_j`). pages/run.js takes an
// answer only if it is the one it would ask for, and asks itself otherwise (an error, a
// 401 before a token is given, another width, or this module not run yet). Nothing here
// changes what is drawn.
import { PLOT_INSET_PX, pointBudget } from './lib/series.js';

const match = /^#\/runs\/([^/?]+)$/.exec(location.hash);
if (match && window.fetch) {
  const url = `/api/runs/${encodeURIComponent(decodeURIComponent(match[1]))}`;
  const get = (u) => fetch(u, { headers: { Accept: 'application/json' } }).then((res) => {
    if (!res.ok) throw new Error(`HTTP ${res.status}`);
    return res.json();
  });
  // main's content box (style.css: max-width 1280px, padding 1.5rem each side, border-box)
  // less a plot's inset, before any layout.
  const rem = 16; // style.css :root
  const widthPx = Math.floor(Math.min(document.documentElement.clientWidth, 1280) - 3 * rem) - PLOT_INSET_PX;
  const points = pointBudget(widthPx);
  const prefetch = { url, run: get(url), shared: null, energy: null };
  prefetch.requests = prefetch.run.then((run) => {
    if (run.status !== 'done' || !run.summary) return;
    const series = `${url}/series?format=json&max_points=${points}`;
    prefetch.shared = { maxPoints: points, promise: get(series) };
    prefetch.shared.promise.catch(() => {});
    prefetch.energy = { maxPoints: points, promise: get(`${series}&columns=t_s,e_j`) };
    prefetch.energy.promise.catch(() => {});
  });
  prefetch.run.catch(() => {});
  prefetch.requests.catch(() => {});
  window.omnisimPrefetch = prefetch;
}
