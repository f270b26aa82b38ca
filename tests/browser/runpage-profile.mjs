// Where the run page's draw time goes (issue 15): opens a done 10 s run's page in a cold
// Chromium, like the test "transfers at most 400 kB" of e2e/labtool.test.mjs, and prints
// a breakdown: the navigation's phases, every request's start, wait (server) and download,
// when the test's conditions first held seen from inside the page (a MutationObserver),
// the page's own marks (performance.mark `run:drawn`), the main thread's script/layout/
// style time (CDP Performance.getMetrics) and the long tasks.
//   OMNISIM_BIN=$PWD/../../target/release/omnisim node runpage-profile.mjs [repeats]
// WEB_DIRS=dirA,dirB serves each of these dashboards (OMNISIM_WEB_DIR) from a server of
// its own and alternates between them (a before/after on a noisy machine). MODE=poll
// waits as the test did before 16 Dec 2026 (locators, polling) instead of for the mark;
// VERBOSE=1 prints every request, mark and long task of each load.
// Columns: drawn_ms = when the waiting ended (the test's old figure with MODE=poll);
// drawn_in_page_ms = when every plot's canvas and the energy note existed (a plot's
// canvas exists just before uPlot draws on it, so this is earlier than drawn);
// mark_ms = the page's `run:drawn` (the test's figure now).
// Not a test: it asserts nothing; it measures.
import { api, launchBrowser, newPage, startServer, waitFor } from './harness.mjs';

const repeats = Number(process.argv[2] || 1);
const dirs = process.env.WEB_DIRS ? process.env.WEB_DIRS.split(',') : [null];
const servers = [];
for (const dir of dirs) {
  if (dir) process.env.OMNISIM_WEB_DIR = dir;
  const server = await startServer();
  const created = await api(server.base, 'POST', '/api/runs', { scenario: 'paperC-omni-square' });
  await waitFor(server.base, `/api/runs/${created.json.id}`, (r) => r.status === 'done', 120_000);
  servers.push({ dir, server, id: created.json.id, rows: [] });
}
try {
  for (let k = 0; k < repeats; k++) for (const { dir, server, id, rows } of servers) {
    const cold = await launchBrowser();
    try {
      const page = await newPage(cold.context);
      await page.addInitScript(() => {
        // When each condition of the test first holds, seen from inside the page.
        const seen = {};
        window.omnisimSeen = seen;
        const ids = ['plot-currents', 'plot-power', 'plot-energy', 'plot-wheel-speeds', 'plot-torques'];
        const check = () => {
          const now = performance.now();
          for (const i of ids) if (!seen[i] && document.querySelector(`#${i} canvas`)) seen[i] = now;
          if (!seen.note && document.querySelector('#energy-note')) seen.note = now;
          if (!seen.main && document.querySelector('#run-summary')) seen.main = now;
        };
        new MutationObserver(check).observe(document, { childList: true, subtree: true });
        window.omnisimLong = [];
        try {
          new PerformanceObserver((l) => { for (const e of l.getEntries()) window.omnisimLong.push([Math.round(e.startTime), Math.round(e.duration)]); })
            .observe({ type: 'longtask', buffered: true });
        } catch { /* no long tasks */ }
      });
      const cdp = await cold.context.newCDPSession(page);
      await cdp.send('Performance.enable');
      await page.goto(`${server.base}/#/runs/${id}`);
      // As the test does: the page's mark waited for inside the page (MODE=poll: the
      // test's way before, polling each condition with locators first).
      const markWait = () => page.evaluate(() => new Promise((resolve) => {
        const seen = () => { const m = performance.getEntriesByName('run:drawn', 'mark')[0]; if (m) resolve(m.startTime); return Boolean(m); };
        if (seen()) return;
        const o = new PerformanceObserver(() => { if (seen()) o.disconnect(); });
        o.observe({ type: 'mark' });
        setTimeout(() => resolve(NaN), 10_000);
      }));
      if (process.env.MODE !== 'poll') await markWait();
      for (const p of ['plot-currents', 'plot-power', 'plot-energy', 'plot-wheel-speeds', 'plot-torques']) {
        await page.locator(`#${p} canvas`).first().waitFor({ timeout: 30_000 });
      }
      await page.locator('#energy-note').waitFor();
      const drawnMs = await page.evaluate(() => performance.now());
      const metrics = Object.fromEntries((await cdp.send('Performance.getMetrics')).metrics.map((m) => [m.name, m.value]));
      const m = await page.evaluate(() => {
        const nav = performance.getEntriesByType('navigation')[0];
        const r = (x) => Math.round(x);
        return {
          nav: { requestStart: r(nav.requestStart), responseStart: r(nav.responseStart), responseEnd: r(nav.responseEnd), domInteractive: r(nav.domInteractive), dcl: r(nav.domContentLoadedEventEnd), load: r(nav.loadEventEnd) },
          requests: performance.getEntriesByType('resource').map((e) => ({ url: e.name.replace(location.origin, '').slice(0, 70), start: r(e.startTime), req: r(e.requestStart), wait: r(e.responseStart - e.requestStart), end: r(e.responseEnd), bytes: e.transferSize })),
          marks: performance.getEntriesByType('mark').map((e) => [e.name, r(e.startTime)]),
          seen: Object.fromEntries(Object.entries(window.omnisimSeen).map(([a, b]) => [a, r(b)])),
          long: window.omnisimLong,
        };
      });
      const drawnInPage = Math.max(...['plot-currents', 'plot-power', 'plot-energy', 'plot-wheel-speeds', 'plot-torques', 'note'].map((x) => m.seen[x]));
      const row = {
        drawn_ms: Math.round(drawnMs), drawn_in_page_ms: drawnInPage,
        script_ms: Math.round(metrics.ScriptDuration * 1000), layout_ms: Math.round(metrics.LayoutDuration * 1000),
        style_ms: Math.round(metrics.RecalcStyleDuration * 1000), task_ms: Math.round(metrics.TaskDuration * 1000),
        mark_ms: m.marks.find(([name]) => name === 'run:drawn')?.[1],
        run_json_end: m.requests.find((q) => /\/api\/runs\/[^/]+$/.test(q.url))?.end,
        series_end: Math.max(...m.requests.filter((q) => q.url.includes('/series?')).map((q) => q.end)),
      };
      rows.push(row);
      if (process.env.VERBOSE) {
        console.log(JSON.stringify(m.nav));
        for (const q of m.requests) console.log(JSON.stringify(q));
        console.log('marks', JSON.stringify(m.marks));
        console.log('seen', JSON.stringify(m.seen));
        console.log('long tasks [start, ms]', JSON.stringify(m.long));
      }
      console.log(dir || 'embedded', JSON.stringify(row));
    } finally {
      await cold.close();
    }
  }
  for (const { dir, rows } of servers) {
    const stat = (key) => {
      const v = rows.map((r) => r[key]).filter(Number.isFinite).sort((a, b) => a - b);
      return `${key}: min ${v[0]} median ${v[Math.floor(v.length / 2)]} max ${v[v.length - 1]} (n=${v.length})`;
    };
    console.log(`== ${dir || 'embedded'}`);
    for (const key of Object.keys(rows[0])) console.log(stat(key));
  }
} finally {
  for (const { server } of servers) await server.stop();
}
