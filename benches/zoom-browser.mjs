// Not a test: a run page's zoom timed in headless Chromium (issue 29 item 7), a 10 s run
// (10 001 samples) against a 1 M-sample one, pages alternated; it asserts nothing.
//   OMNISIM_BIN=$PWD/target/release/omnisim node benches/zoom-browser.mjs [rounds]
// (tests/browser's node_modules installed: `npm ci` there).
import { api, launchBrowser, newPage, openPage, startServer, waitFor } from '../tests/browser/harness.mjs';
const rounds = Number(process.argv[2] || 5);
const server = await startServer();
const ids = [];
for (const body of [{ scenario: 'paperC-omni-square' }, { scenario: 'paperC-omni-square', sample_hz: 100_000 }]) {
  const c = await api(server.base, 'POST', '/api/runs', body);
  await waitFor(server.base, `/api/runs/${c.json.id}`, (r) => r.status === 'done', 120_000);
  ids.push(c.json.id);
}
const browser = await launchBrowser();
const out = [[], []];
try {
  for (let k = 0; k < rounds; k++) for (const [i, id] of ids.entries()) {
    const page = await newPage(browser.context);
    await openPage(page, server.base, `#/runs/${id}`);
    for (const p of ['plot-currents', 'plot-power', 'plot-energy', 'plot-wheel-speeds', 'plot-torques']) await page.locator(`#${p} canvas`).first().waitFor({ timeout: 60_000 });
    await page.waitForTimeout(800);
    await page.evaluate(() => { window.omnisimPerf = []; });
    await page.locator('#plot-currents').getByRole('button', { name: 'Zoom in' }).click();
    await page.waitForFunction(() => (window.omnisimPerf || []).filter((e) => e.what === 'zoom').length >= 5, null, { timeout: 30_000 });
    await page.waitForTimeout(300);
    const perf = await page.evaluate(() => window.omnisimPerf.filter((e) => e.what === 'zoom'));
    out[i].push(Math.max(...perf.map((p) => p.total_ms)));
    await page.close();
  }
} finally { await browser.close(); await server.stop(); }
const med = (v) => [...v].sort((a, b) => a - b)[Math.floor(v.length / 2)];
console.log('10 s run zoom total_ms', JSON.stringify(out[0].map(Math.round)), 'median', med(out[0]));
console.log('1 M run zoom total_ms', JSON.stringify(out[1].map(Math.round)), 'median', med(out[1]));
console.log('ratio', (med(out[1]) / med(out[0])).toFixed(2));
