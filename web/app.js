// The dashboard's router: hash routes (`#/runs/ID`) so the server serves one page and a
// reload or a shared link lands on the same view. Each page is a module whose default
// export renders into <main> and may return a cleanup function (closing event streams,
// timers) that runs when the user navigates away.
import './lib/auth.js';
import { markDown } from './lib/reachability.js';
import { h, errorState } from './lib/dom.js';

const ROUTES = [
  { pattern: /^\/runs$/, nav: 'runs', load: () => import('./pages/runs.js') },
  { pattern: /^\/runs\/compare$/, nav: 'runs', load: () => import('./pages/runcompare.js') },
  { pattern: /^\/runs\/([^/]+)$/, nav: 'runs', load: () => import('./pages/run.js') },
  { pattern: /^\/new$/, nav: 'new', load: () => import('./pages/new.js') },
  { pattern: /^\/comparisons$/, nav: 'comparisons', load: () => import('./pages/comparisons.js') },
  { pattern: /^\/comparisons\/([^/]+)$/, nav: 'comparisons', load: () => import('./pages/comparison.js') },
  { pattern: /^\/sweeps$/, nav: 'sweeps', load: () => import('./pages/sweeps.js') },
  { pattern: /^\/sweeps\/(new)$/, nav: 'sweeps', load: () => import('./pages/sweeps.js') },
  { pattern: /^\/sweeps\/([^/]+)$/, nav: 'sweeps', load: () => import('./pages/sweep.js') },
  { pattern: /^\/experiments$/, nav: 'experiments', load: () => import('./pages/experiments.js') },
  { pattern: /^\/validations$/, nav: 'validations', load: () => import('./pages/validation.js') },
  { pattern: /^\/validations\/([^/]+)$/, nav: 'validations', load: () => import('./pages/validation.js') },
  { pattern: /^\/decision$/, nav: 'decision', load: () => import('./pages/decision.js') },
  { pattern: /^\/plans$/, nav: 'plans', load: () => import('./pages/plans.js') },
  { pattern: /^\/mode-plans$/, nav: 'decision', load: () => import('./pages/modeplan.js') },
  { pattern: /^\/mode-plans\/([^/]+)$/, nav: 'decision', load: () => import('./pages/modeplan.js') },
  { pattern: /^\/plans\/([^/]+)$/, nav: 'plans', load: () => import('./pages/plans.js') },
  { pattern: /^\/calibrations$/, nav: 'calibrations', load: () => import('./pages/calibration.js') },
  { pattern: /^\/calibrations\/([^/]+)$/, nav: 'calibrations', load: () => import('./pages/calibration.js') },
];

const main = document.getElementById('main');
let cleanup = null;
let controller = null;
let generation = 0;

/** Splits `#/path?a=1` into the path and its query parameters. */
export function parseHash(hash) {
  const raw = hash.replace(/^#/, '') || '/runs';
  const [path, query = ''] = raw.split('?');
  return { path: path || '/runs', query: new URLSearchParams(query) };
}

async function navigate() {
  const mine = ++generation;
  if (cleanup) {
    try { cleanup(); } catch (e) { console.error(e); }
    cleanup = null;
  }
  if (controller) controller.abort();
  controller = new AbortController();
  const { path, query } = parseHash(location.hash);
  const route = ROUTES.find((r) => r.pattern.test(path));
  document.body.dataset.ready = 'false';
  for (const a of document.querySelectorAll('[data-nav]')) {
    if (route && a.dataset.nav === route.nav) a.setAttribute('aria-current', 'page');
    else a.removeAttribute('aria-current');
  }
  main.replaceChildren();
  if (!route) {
    main.append(errorState(`There is no page ${path}.`, h('a', { href: '#/runs' }, 'Go to the runs')));
    main.dataset.page = 'not-found';
    document.body.dataset.ready = 'true';
    return;
  }
  const params = path.match(route.pattern).slice(1).map(decodeURIComponent);
  try {
    const page = await route.load();
    if (mine !== generation) return;
    main.dataset.page = page.name || route.nav;
    const result = await page.default(main, { params, query, signal: controller.signal });
    if (mine !== generation) {
      if (typeof result === 'function') result();
      return;
    }
    if (typeof result === 'function') cleanup = result;
  } catch (err) {
    if (err.name === 'AbortError' || mine !== generation) return;
    // The page's module could not be fetched (the server is away): load it again once
    // the server answers, instead of "Failed to fetch dynamically imported module".
    if (err instanceof TypeError && /import|fetch/i.test(err.message || '')) {
      main.replaceChildren(errorState('omnisim is not answering: this page loads as soon as it is back.'));
      markDown().then(() => { if (mine === generation) navigate(); });
      return;
    }
    console.error(err);
    main.replaceChildren(errorState(err.message || String(err)));
  }
  if (mine === generation) document.body.dataset.ready = 'true';
  // uPlot (preloaded by index.html) runs once the page is drawn and the browser idle.
  (window.requestIdleCallback || setTimeout)(() => import('./lib/plot.js').then((m) => m.uPlotReady()).catch(() => {}));
}

window.addEventListener('hashchange', navigate);
if (!location.hash) history.replaceState(null, '', '#/runs');
navigate();
