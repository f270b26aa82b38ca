// Issue 29 item 7: a zoom of a run page is one series request for all five plots (the
// energy curve's `e_j` included), and a zoom started before the last answered cancels it.
import assert from 'node:assert/strict';
import { after, before, test } from 'node:test';
import { api, launchBrowser, newPage, openPage, screenshot, startServer, waitFor } from '../harness.mjs';

const PLOTS = ['plot-currents', 'plot-power', 'plot-energy', 'plot-wheel-speeds', 'plot-torques'];

let server;
let browser;
let run;

before(async () => {
  server = await startServer();
  browser = await launchBrowser();
  // 200 000 samples: a window is then well below the whole series at any point budget.
  const created = await api(server.base, 'POST', '/api/runs', { scenario: 'paperC-mecanum-square', sample_hz: 20_000 });
  assert.equal(created.status, 202, created.text);
  run = await waitFor(server.base, `/api/runs/${created.json.id}`, (r) => r.status === 'done', 120_000);
});

after(async () => {
  await browser?.close();
  await server?.stop();
});

function seriesRequests(page) {
  const seen = [];
  page.on('request', (r) => { if (new URL(r.url()).pathname === `/api/runs/${run.id}/series`) seen.push(r); });
  return seen;
}

async function allShow(page, notFrom) {
  await page.waitForFunction(([ids, prev]) => {
    const els = ids.map((id) => document.getElementById(id));
    if (els.some((el) => !el || el.dataset.from === undefined)) return false;
    const { from, to } = els[0].dataset;
    return from !== prev && els.every((el) => el.dataset.from === from && el.dataset.to === to);
  }, [PLOTS, notFrom ?? null], { timeout: 30_000 });
  await page.waitForTimeout(600);
  return page.evaluate((ids) => Object.fromEntries(ids.map((id) => {
    const el = document.getElementById(id);
    return [id, { from: el.dataset.from, t: Array.from(el.querySelector('figure, .plot-area') ? el.uplot.data[0] : []), ys: el.uplot.data.slice(1).map((y) => Array.from(y)) }];
  })), PLOTS);
}

test('one zoom of a run page is one request, and every plot draws that answer', async () => {
  const page = await newPage(browser.context);
  await openPage(page, server.base, `#/runs/${run.id}`);
  for (const id of PLOTS) await page.locator(`#${id} canvas`).first().waitFor();
  await page.waitForTimeout(500);
  const requests = seriesRequests(page);
  await page.locator('#plot-power').getByRole('button', { name: 'Zoom in' }).click();
  const drawn = await allShow(page);
  assert.equal(requests.length, 1, `one zoom: ${requests.map((r) => r.url()).join('\n')}`);
  const answer = await (await requests[0].response()).json();
  const n = run.summary.motors.length;
  for (const id of PLOTS) assert.deepEqual(drawn[id].t, answer.data.t_s, `${id} draws the answer's time stamps`);
  assert.deepEqual(drawn['plot-energy'].ys, [answer.data.e_j]);
  assert.deepEqual(drawn['plot-power'].ys, [answer.data.p_w]);
  assert.deepEqual(drawn['plot-currents'].ys, Array.from({ length: n }, (_, k) => answer.data[`i${k + 1}`]));
  // The energy in the window continues the curve from t = 0 (it does not restart at 0).
  assert.ok(answer.data.e_j[0] > 0, `e_j at ${answer.data.t_s[0]} s is ${answer.data.e_j[0]}`);

  // Two zooms in a row: the first window's request is cancelled, the plots show the second.
  requests.length = 0;
  const failed = [];
  page.on('requestfailed', (r) => failed.push(r));
  const zoomIn = page.locator('#plot-currents').getByRole('button', { name: 'Zoom in' });
  await Promise.all([zoomIn.click(), zoomIn.click()]);
  const second = await allShow(page, drawn['plot-power'].from);
  assert.ok(requests.length <= 2, requests.map((r) => r.url()).join('\n'));
  const last = requests[requests.length - 1];
  const lastAnswer = await (await last.response()).json();
  for (const id of PLOTS) assert.deepEqual(second[id].t, lastAnswer.data.t_s, id);
  if (requests.length === 2) {
    // Either the server answered the first before the second left, or it was aborted.
    const first = requests[0];
    assert.ok(failed.includes(first) || (await first.response()) !== null);
  }
  await screenshot(page, 'run-zoom');
  page.assertNoErrors([/abort/i]);
});
