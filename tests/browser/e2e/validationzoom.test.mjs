// A zoom of a validation page asks the server once (issue 15): the overlays (one per motor
// and the total), the residual and the scatter all draw the one window answer of
// `GET /api/validations/{id}/series?from_s&to_s&max_points`, which holds every column. A
// burst of wheel events (over a clicked plot) makes one request when it pauses, and Reset redraws the answer
// the page loaded first, without a request.
import assert from 'node:assert/strict';
import { after, before, test } from 'node:test';
import { api, launchBrowser, newPage, openPage, startServer, waitFor } from '../harness.mjs';

const OMNI = 'paperC-omni-square';
const PLOTS = ['overlay-M1', 'overlay-M2', 'overlay-M3', 'overlay-M4', 'overlay-total', 'residual-plot', 'scatter-plot'];
let server;
let browser;
let validation;

before(async () => {
  server = await startServer();
  browser = await launchBrowser();
  const created = await api(server.base, 'POST', '/api/runs', { scenario: OMNI });
  assert.equal(created.status, 202, created.text);
  await waitFor(server.base, `/api/runs/${created.json.id}`, (r) => r.status === 'done', 120_000);
  // A log of the run's own currents × 1.05 with a ripple, at every second sample.
  const series = await api(server.base, 'GET', `/api/runs/${created.json.id}/series?format=json`);
  assert.equal(series.status, 200, series.text);
  const d = series.json.data;
  const lines = ['t_s,M1 [A],M2 [A],M3 [A],M4 [A]'];
  for (let k = 0; k < d.t_s.length; k += 2) {
    const cells = [d.t_s[k].toFixed(4)];
    for (let m = 1; m <= 4; m++) cells.push((d[`i${m}`][k] * 1.05 + 0.01 * Math.sin(k / 5 + m)).toFixed(5));
    lines.push(cells.join(','));
  }
  const response = await fetch(`${server.base}/api/experiments?name=zoom`, { method: 'POST', headers: { 'Content-Type': 'text/csv' }, body: `${lines.join('\n')}\n` });
  const experiment = await response.json();
  assert.equal(response.status, 201, JSON.stringify(experiment));
  const v = await api(server.base, 'POST', '/api/validations', { run_id: created.json.id, experiment_id: experiment.id });
  assert.equal(v.status, 201, v.text);
  validation = v.json;
});

after(async () => {
  await browser?.close();
  await server?.stop();
});

/** The series requests the page makes from now on, with their answers. */
function countRequests(page) {
  const seen = [];
  page.on('request', (r) => {
    if (new URL(r.url()).pathname === `/api/validations/${validation.id}/series`) seen.push(r);
  });
  return seen;
}

/** Waits until every plot shows the window [from, to] (the scatter included), and the
 * network has been quiet for a while, so a late request would have been seen. */
async function allShowSameWindow(page, previousFrom) {
  await page.waitForFunction(([ids, prev]) => {
    const els = ids.map((id) => document.getElementById(id));
    if (els.some((el) => !el || el.dataset.from === undefined)) return false;
    const { from, to } = els[0].dataset;
    return from !== prev && els.every((el) => el.dataset.from === from && el.dataset.to === to);
  }, [PLOTS, previousFrom === undefined ? null : String(previousFrom)], { timeout: 20_000 });
  await page.waitForTimeout(600);
  return page.evaluate((ids) => {
    const el = document.getElementById(ids[0]);
    return { from: Number(el.dataset.from), to: Number(el.dataset.to) };
  }, PLOTS);
}

/** The time stamps each uPlot draws, and the scatter's points per motor. */
async function drawn(page) {
  return page.evaluate((ids) => {
    const out = {};
    for (const id of ids) {
      const u = document.getElementById(id).uplot;
      if (u) out[id] = { t: Array.from(u.data[0]), ys: u.data.slice(1).map((y) => Array.from(y)) };
    }
    out.scatter = Object.fromEntries([...document.querySelectorAll('#scatter-plot g[data-motor]')].map((g) => [g.dataset.motor, g.querySelectorAll('circle').length]));
    return out;
  }, PLOTS);
}

test('one zoom of a validation overlay makes one request, and every plot shows its window', async () => {
  const page = await newPage(browser.context);
  const requests = countRequests(page);
  await openPage(page, server.base, `#/validations/${validation.id}`);
  for (const id of PLOTS.slice(0, 6)) await page.locator(`#${id} canvas`).first().waitFor();
  await page.locator('#scatter-plot circle').first().waitFor();
  await page.waitForTimeout(600);
  assert.equal(requests.length, 1, `loading the page: ${requests.map((r) => r.url()).join('\n')}`);
  const full = await drawn(page);

  // The button: one request, for a window, and all plots show it.
  requests.length = 0;
  await page.locator('#overlay-M2').getByRole('button', { name: 'Zoom in' }).click();
  const zoomed = await allShowSameWindow(page);
  assert.equal(requests.length, 1, `one zoom: ${requests.map((r) => r.url()).join('\n')}`);
  const query = new URL(requests[0].url()).searchParams;
  assert.equal(Number(query.get('from_s')).toFixed(6), zoomed.from.toFixed(6));
  assert.equal(Number(query.get('to_s')).toFixed(6), zoomed.to.toFixed(6));
  const answer = await (await requests[0].response()).json();
  assert.ok(answer.data.t_s[0] >= zoomed.from - 1e-6 && answer.data.t_s.at(-1) <= zoomed.to + 1e-6, 'the answer holds the window only');
  const now = await drawn(page);
  // Every time plot draws exactly the answer's time stamps; the overlays its columns, the
  // residual their difference; the scatter one point per sample and motor.
  for (const id of PLOTS.slice(0, 6)) assert.deepEqual(now[id].t, answer.data.t_s, id);
  for (const m of ['M1', 'M2', 'M3', 'M4', 'total']) {
    assert.deepEqual(now[`overlay-${m}`].ys, [answer.data[`${m}_measured_a`], answer.data[`${m}_simulated_a`]], m);
  }
  now['residual-plot'].ys.forEach((res, k) => {
    const m = ['M1', 'M2', 'M3', 'M4', 'total'][k];
    res.forEach((r, i) => assert.ok(Math.abs(r - (answer.data[`${m}_measured_a`][i] - answer.data[`${m}_simulated_a`][i])) < 1e-12, `${m} residual ${i}`));
  });
  const expectedPoints = Math.min(answer.data.t_s.length, 800);
  for (const m of ['M1', 'M2', 'M3', 'M4', 'total']) assert.equal(now.scatter[m], expectedPoints, `scatter ${m}`);
  assert.notDeepEqual(now['overlay-M1'].t, full['overlay-M1'].t, 'the window differs from the whole series');

  // A burst of wheel events over one overlay: one request when the wheel pauses.
  requests.length = 0;
  await page.locator('#overlay-M3 .u-over').scrollIntoViewIfNeeded();
  const over = await page.locator('#overlay-M3 .u-over').boundingBox();
  // Clicked first: the wheel zooms a plot the user has clicked (else it scrolls the page).
  await page.mouse.click(over.x + over.width * 0.4, over.y + over.height / 2);
  for (let k = 0; k < 8; k++) await page.mouse.wheel(0, -100);
  const wheeled = await allShowSameWindow(page, zoomed.from);
  assert.ok(wheeled.to - wheeled.from < zoomed.to - zoomed.from, `the wheel zoomed in: ${JSON.stringify(wheeled)}`);
  assert.equal(requests.length, 1, `one wheel burst: ${requests.map((r) => r.url()).join('\n')}`);
  const wheelAnswer = await (await requests[0].response()).json();
  const afterWheel = await drawn(page);
  for (const id of PLOTS.slice(0, 6)) assert.deepEqual(afterWheel[id].t, wheelAnswer.data.t_s, id);

  // Reset: the whole series again, as first loaded, without asking the server.
  requests.length = 0;
  await page.locator('#residual-plot').getByRole('button', { name: 'Reset' }).click();
  await allShowSameWindow(page, wheeled.from);
  assert.equal(requests.length, 0, `reset: ${requests.map((r) => r.url()).join('\n')}`);
  const reset = await drawn(page);
  for (const id of PLOTS.slice(0, 6)) assert.deepEqual(reset[id].t, full['overlay-M1'].t, id);
  assert.deepEqual(reset.scatter, full.scatter);
  page.assertNoErrors();
});
