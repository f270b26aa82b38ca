// The sweeps pages (issue 18 item 3): a grid sweep submitted from the form runs to the
// end; its table has one row per combination, the plot draws one series per value of the
// other parameter with exactly the table's values, another y column redraws it, the CSV
// link answers the table; the list shows the sweep; a bad value is named at its grid row;
// a larger sweep cancelled from its page ends cancelled and can be deleted; the list follows
// a running sweep until it ends and pages by 20.
import assert from 'node:assert/strict';
import { after, before, test } from 'node:test';
import { api, launchBrowser, newPage, openPage, screenshot, startServer, waitFor } from '../harness.mjs';

// Quasi-static (the scenario's model), paper C's omni robot on its square.
const SCENARIO = 'paperC-omni-square';
let server;
let browser;
/**
 * A sweep that is still running seconds after it is queued, on a debug or a release
 * binary: 2000 runs of 200 000 samples (the 10 s square at 20 kHz), about 100 s of work on
 * two workers even in release (the sweeps bench does ~400 runs/s of 10 000 samples).
 */
const SLOW_SWEEP = { base: { scenario: SCENARIO, sample_hz: 20_000 }, grid: { supply_v: Array.from({ length: 2000 }, (_, k) => 10 + k * 0.005) } };

before(async () => {
  server = await startServer();
  browser = await launchBrowser();
});

after(async () => {
  await browser?.close();
  await server?.stop();
});

/** Types a grid row: the k-th row's path and values (rows are added as needed). */
async function fillRow(page, k, path, values) {
  const rows = page.locator('#sweep-grid .sweep-row');
  while (await rows.count() <= k) await page.locator('#sweep-add-row').click();
  await rows.nth(k).locator('input.sweep-path').fill(path);
  await rows.nth(k).locator('input.sweep-values').fill(values);
}

/** The results table as the page shows it: each row's status and exact values by column. */
async function shownTable(page) {
  return page.locator('#sweep-table tbody tr').evaluateAll((trs) => trs.map((tr) => ({
    run: tr.dataset.runId,
    status: tr.dataset.status,
    values: Object.fromEntries([...tr.querySelectorAll('td[data-value]')].map((td) => [td.dataset.col, JSON.parse(td.dataset.value)])),
  })));
}

/** What the plot draws: each series' label and its (x, y) points, every one inside the axes. */
async function plotted(page) {
  const { series, scales } = await page.evaluate(() => {
    const u = document.getElementById('sweep-plot').uplot;
    return {
      scales: { x: [u.scales.x.min, u.scales.x.max], y: [u.scales.y.min, u.scales.y.max] },
      series: u.series.slice(1).map((s, k) => ({
        label: s.label,
        points: u.data[0].map((x, i) => [x, u.data[k + 1][i]]).filter(([, y]) => y !== null && y !== undefined),
        // Issue 29 item 4: the points uPlot draws are those between its index range's
        // ends (`idxs`); a point outside it is in the data but not on the canvas.
        undrawn: u.data[0].map((x, i) => i).filter((i) => u.data[k + 1][i] != null && (i < s.idxs[0] || i > s.idxs[1])).length,
      })),
    };
  });
  for (const s of series) assert.equal(s.undrawn, 0, `${s.label}: ${s.undrawn} points in the data are not drawn`);
  for (const s of series) {
    for (const [x, y] of s.points) {
      assert.ok(x >= scales.x[0] && x <= scales.x[1] && y >= scales.y[0] && y <= scales.y[1], `${s.label}: (${x}, ${y}) outside ${JSON.stringify(scales)}`);
    }
  }
  return series;
}

/** The points the page's table says the plot must show: y against x, one set per `by` value. */
function expectedPoints(rows, x, y, by) {
  const groups = new Map();
  for (const r of rows.filter((row) => row.status === 'done')) {
    const key = r.values[by];
    if (!groups.has(key)) groups.set(key, []);
    groups.get(key).push([r.values[x], r.values[y]]);
  }
  return groups;
}

const byX = (a, b) => a[0] - b[0] || a[1] - b[1];

test('a 3 × 2 grid from the form: 6 rows, 2 series with the table’s values, another y redraws, CSV, listed', async () => {
  const page = await newPage(browser.context);
  await openPage(page, server.base, '#/sweeps/new');
  await page.locator('select[data-path="base.scenario"]').selectOption(SCENARIO);
  await page.locator('input[data-path="base.sample_hz"]').fill('100');
  await page.locator('input[data-path="label"]').fill('e2e grid');
  await fillRow(page, 0, 'robot.mass_kg', '20, 25, 30');
  await fillRow(page, 1, 'supply_v', '12, 24');
  await page.locator('#sweep-planned').filter({ hasText: '3 × 2 = 6 runs' }).waitFor();
  // The suggestions hold the paths the API takes for this robot.
  const suggested = await page.locator('#sweep-paths option').evaluateAll((os) => os.map((o) => o.value));
  for (const p of ['robot.mass_kg', 'supply_v', 'robot.layout.wheel_radius_m']) assert.ok(suggested.includes(p), suggested.join(' '));
  await screenshot(page, 'sweep-form');

  const answered = page.waitForResponse((r) => r.url().endsWith('/api/sweeps') && r.request().method() === 'POST');
  await page.locator('#sweep-submit').click();
  const response = await answered;
  assert.equal(response.status(), 202, await response.text());
  const sent = JSON.parse(response.request().postData());
  assert.equal(JSON.stringify(sent.grid), '{"robot.mass_kg":[20,25,30],"supply_v":[12,24]}');
  assert.deepEqual(sent.base, { scenario: SCENARIO, sample_hz: 100 });
  const { id } = await response.json();
  await page.waitForURL((url) => url.hash === `#/sweeps/${id}`);
  await page.locator('#sweep-status').filter({ hasText: /^done$/ }).waitFor({ timeout: 120_000 });
  await page.locator('#sweep-plot canvas').first().waitFor({ timeout: 30_000 });
  assert.equal(await page.locator('#sweep-cancel').isVisible(), false, 'no Cancel once done');

  // The table: one row per combination, the first path varying slowest.
  const rows = await shownTable(page);
  assert.equal(rows.length, 6);
  assert.deepEqual(rows.map((r) => [r.values['robot.mass_kg'], r.values.supply_v]), [[20, 12], [20, 24], [25, 12], [25, 24], [30, 12], [30, 24]]);
  assert.ok(rows.every((r) => r.status === 'done'));
  // What the page shows is what the API's table holds, cell for cell.
  const { json: table } = await api(server.base, 'GET', `/api/sweeps/${id}/table?format=json`);
  for (const [k, r] of rows.entries()) {
    assert.equal(r.run, table.rows[k][0]);
    for (const [c, v] of Object.entries(r.values)) assert.equal(v, table.rows[k][table.columns.indexOf(c)], c);
  }

  // The plot: y = the energy against the mass, one series per supply voltage.
  const y0 = await page.locator('#sweep-y').inputValue();
  assert.equal(y0, 'total.energy_j');
  assert.equal(await page.locator('#sweep-x').inputValue(), 'robot.mass_kg');
  assert.equal(await page.locator('#sweep-by').inputValue(), 'supply_v');
  const axes = await page.evaluate(() => document.getElementById('sweep-plot').uplot.axes.map((a) => a.label));
  assert.deepEqual(axes, ['robot.mass_kg [kg]', 'total.energy_j [J]']);
  const check = async (y) => {
    const series = await plotted(page);
    assert.equal(series.length, 2);
    const expected = expectedPoints(rows, 'robot.mass_kg', y, 'supply_v');
    assert.deepEqual(series.map((s) => s.label), [...expected.keys()].map((v) => `supply_v = ${v} V`));
    for (const [k, v] of [...expected.keys()].entries()) {
      assert.deepEqual(series[k].points.sort(byX), expected.get(v).sort(byX), `${y} at supply_v = ${v}`);
    }
    return series;
  };
  const before = await check(y0);
  // Physics that must hold (MODEL.md 4, steps 5-6): the quasi-static current does not
  // depend on the supply, and the input energy is U·∫Σ|I| dt, so at one mass the charge is
  // the same at 12 and 24 V and every row's energy is its supply times its charge.
  for (const r of rows) {
    const v = r.values;
    assert.ok(Math.abs(v['total.energy_j'] - v.supply_v * v['total.charge_as']) <= 1e-9 * v['total.energy_j'], JSON.stringify(v));
    const twin = rows.find((o) => o.values['robot.mass_kg'] === v['robot.mass_kg'] && o.values.supply_v !== v.supply_v);
    assert.ok(Math.abs(twin.values['total.charge_as'] - v['total.charge_as']) <= 1e-12 * v['total.charge_as']);
  }
  // And at one voltage, a heavier robot needs more energy on the same path.
  for (const s of before) {
    const ys = s.points.sort(byX).map(([, e]) => e);
    assert.ok(ys[0] < ys[1] && ys[1] < ys[2], `${s.label}: ${ys}`);
  }
  // Another y column: the plot follows it.
  const y1 = 'M1.peak_current_a';
  await page.locator('#sweep-y').selectOption(y1);
  await page.waitForFunction((y) => document.getElementById('sweep-plot')?.dataset.y === y, y1);
  const after1 = await check(y1);
  assert.notDeepEqual(after1.map((s) => s.points), before.map((s) => s.points));
  assert.equal(await page.evaluate(() => document.getElementById('sweep-plot').uplot.axes[1].label), 'M1.peak_current_a [A]');
  await screenshot(page, 'sweep-done');

  // The CSV link answers the same table as text/csv: a header and 6 rows.
  const href = await page.locator('#sweep-csv').getAttribute('href');
  const csv = await page.evaluate(async (u) => { const r = await fetch(u); return { type: r.headers.get('content-type'), text: await r.text() }; }, href);
  assert.match(csv.type, /^text\/csv/);
  const lines = csv.text.split('\n').filter((l) => l !== '');
  assert.equal(lines.length, 7);
  assert.deepEqual(lines[0].split(','), table.columns);

  // "New sweep from this one": the form holds this sweep's request again.
  await page.locator('#sweep-again').click();
  await page.waitForURL((url) => url.hash === `#/sweeps/new?from=${id}`);
  await page.locator('#sweep-from').waitFor();
  assert.equal(await page.locator('select[data-path="base.scenario"]').inputValue(), SCENARIO);
  assert.equal(await page.locator('input[data-path="base.sample_hz"]').inputValue(), '100');
  assert.equal(await page.locator('input[data-path="label"]').inputValue(), 'e2e grid');
  const again = await page.locator('#sweep-grid .sweep-row').evaluateAll((rs) => rs.map((r) => [r.querySelector('.sweep-path').value, r.querySelector('.sweep-values').value]));
  assert.deepEqual(again, [['robot.mass_kg', '20, 25, 30'], ['supply_v', '12, 24']]);
  await page.locator('#sweep-planned').filter({ hasText: '3 × 2 = 6 runs' }).waitFor();

  // The list shows it, done, with its counts.
  await openPage(page, server.base, '#/sweeps');
  const listed = page.locator(`#sweeps-table tr[data-sweep-id="${id}"]`);
  await listed.waitFor();
  assert.equal(await listed.getAttribute('data-status'), 'done');
  assert.equal(await listed.locator('td[data-col="counts"]').textContent(), '6 / 0 / 6');
  assert.equal(await listed.locator('td[data-col="label"]').textContent(), 'e2e grid');
  assert.equal(await listed.locator('td[data-col="paths"]').textContent(), 'robot.mass_kg, supply_v');
  await listed.locator('a').click();
  await page.waitForURL((url) => url.hash === `#/sweeps/${id}`);
  page.assertNoErrors();
});

test('a random sample from the form: n runs inside the range, one series', async () => {
  const page = await newPage(browser.context);
  await openPage(page, server.base, '#/sweeps/new');
  await page.locator('select[data-path="base.scenario"]').selectOption(SCENARIO);
  await page.locator('input[data-path="base.sample_hz"]').fill('100');
  await page.locator('input[name="sweep-mode"][value="random"]').check();
  await page.locator('input[data-path="random.n"]').fill('5');
  await page.locator('input[data-path="random.seed"]').fill('3');
  const range = page.locator('#sweep-random .sweep-row').first();
  await range.locator('input.sweep-path').fill('robot.mass_kg');
  await range.locator('input.sweep-lo').fill('20');
  await range.locator('input.sweep-hi').fill('30');
  await page.locator('#sweep-planned').filter({ hasText: /^5 runs$/ }).waitFor();
  const answered = page.waitForResponse((r) => r.url().endsWith('/api/sweeps') && r.request().method() === 'POST');
  await page.locator('#sweep-submit').click();
  const response = await answered;
  assert.equal(response.status(), 202, await response.text());
  assert.deepEqual(JSON.parse(response.request().postData()).random, { n: 5, seed: 3, ranges: { 'robot.mass_kg': [20, 30] } });
  const { id } = await response.json();
  await page.waitForURL((url) => url.hash === `#/sweeps/${id}`);
  await page.locator('#sweep-status').filter({ hasText: /^done$/ }).waitFor({ timeout: 120_000 });
  await page.locator('#sweep-plot canvas').first().waitFor({ timeout: 30_000 });
  const rows = await shownTable(page);
  assert.equal(rows.length, 5);
  const { json: sweep } = await api(server.base, 'GET', `/api/sweeps/${id}`);
  assert.deepEqual(rows.map((r) => r.values['robot.mass_kg']), sweep.rows.map((r) => r.values['robot.mass_kg']));
  for (const r of rows) assert.ok(r.values['robot.mass_kg'] >= 20 && r.values['robot.mass_kg'] <= 30, String(r.values['robot.mass_kg']));
  assert.equal(await page.locator('#sweep-by').inputValue(), '');
  const series = await plotted(page);
  assert.equal(series.length, 1);
  assert.deepEqual(series[0].points.sort(byX), rows.map((r) => [r.values['robot.mass_kg'], r.values['total.energy_j']]).sort(byX));
  page.assertNoErrors();
});

test('a bad value is named at its grid row and nothing is stored; a path given twice is caught before sending', async () => {
  const page = await newPage(browser.context);
  const before = (await api(server.base, 'GET', '/api/sweeps')).json.items.length;
  await openPage(page, server.base, '#/sweeps/new');
  await fillRow(page, 0, 'supply_v', '12');
  await fillRow(page, 1, 'robot.mass_kg', '20, -1');
  await page.locator('#sweep-planned').filter({ hasText: '1 × 2 = 2 runs' }).waitFor();
  const answered = page.waitForResponse((r) => r.url().endsWith('/api/sweeps') && r.request().method() === 'POST');
  await page.locator('#sweep-submit').click();
  assert.equal((await answered).status(), 422);
  const massRow = page.locator('#sweep-grid .sweep-row').nth(1);
  const message = massRow.locator('.field-error');
  await message.waitFor();
  assert.equal(await message.getAttribute('data-path'), 'grid.robot.mass_kg[1]');
  assert.match(await message.textContent(), /mass_kg/);
  assert.equal(await massRow.locator('input.sweep-values').getAttribute('aria-invalid'), 'true');
  assert.equal(await page.locator('#sweep-grid .sweep-row').nth(0).locator('.field-error').count(), 0, 'the other row is not blamed');
  assert.equal(await page.locator('.form-error').count(), 0);
  assert.equal((await api(server.base, 'GET', '/api/sweeps')).json.items.length, before, 'nothing stored');
  await screenshot(page, 'sweep-form-error');

  // The same path twice: said at the second row, and nothing is sent.
  await fillRow(page, 1, 'supply_v', '24');
  let posted = 0;
  page.on('request', (r) => { if (r.url().endsWith('/api/sweeps') && r.method() === 'POST') posted++; });
  await page.locator('#sweep-submit').click();
  const twice = page.locator('#sweep-grid .sweep-row').nth(1).locator('.field-error');
  await twice.waitFor();
  assert.match(await twice.textContent(), /given twice/);
  assert.equal(await page.locator('#sweep-grid .sweep-row').nth(1).locator('input.sweep-path').getAttribute('aria-invalid'), 'true');
  assert.equal(posted, 0);

  // A random range the wrong way round: said at its range row.
  await page.locator('input[name="sweep-mode"][value="random"]').check();
  await page.locator('input[data-path="random.n"]').fill('4');
  const range = page.locator('#sweep-random .sweep-row').first();
  await range.locator('input.sweep-path').fill('supply_v');
  await range.locator('input.sweep-lo').fill('14');
  await range.locator('input.sweep-hi').fill('10');
  await page.locator('#sweep-submit').click();
  const wrong = range.locator('.field-error');
  await wrong.waitFor();
  assert.equal(await wrong.getAttribute('data-path'), 'random.ranges.supply_v');
  assert.equal(await range.locator('input.sweep-lo').getAttribute('aria-invalid'), 'true');
  // A missing high end: at the high field.
  await range.locator('input.sweep-lo').fill('10');
  await range.locator('input.sweep-hi').fill('');
  await page.locator('#sweep-submit').click();
  await range.locator('input.sweep-hi[aria-invalid="true"]').waitFor();
  assert.equal(await range.locator('.field-error').getAttribute('data-path'), 'random.ranges.supply_v[1]');
  assert.equal(posted, 2);
  assert.equal((await api(server.base, 'GET', '/api/sweeps')).json.items.length, before, 'nothing stored');
  page.assertNoErrors([/422/]);
});

test('a failed run is listed with its error and not plotted', async () => {
  // A checked run rarely fails (a worker lost past --max-attempts does): the page is shown
  // a real finished sweep whose second run the answers mark failed, with an error.
  const created = await api(server.base, 'POST', '/api/sweeps', { base: { scenario: SCENARIO, sample_hz: 100 }, grid: { 'robot.mass_kg': [20, 30], supply_v: [12, 24] } });
  assert.equal(created.status, 202, created.text);
  const { id } = created.json;
  await waitFor(server.base, `/api/sweeps/${id}?rows=false`, (x) => x.status === 'done', 120_000);
  const error = { code: 'worker_lost', message: 'the run was claimed 3 times by instances that died' };
  const page = await newPage(browser.context);
  let failedId;
  await page.route((url) => url.pathname.startsWith(`/api/sweeps/${id}`), async (route) => {
    const url = new URL(route.request().url());
    const response = await route.fetch();
    const body = await response.json();
    if (url.pathname.endsWith('/table')) {
      failedId = body.rows[1][0];
      body.rows[1] = body.rows[1].map((v, k) => (k === 1 ? 'failed' : k < 2 + 2 ? v : null));
    } else {
      body.done -= 1;
      body.failed += 1;
      if (body.rows) body.rows[1] = { ...body.rows[1], status: 'failed', summary: null, error };
    }
    await route.fulfill({ response, json: body });
  });
  await openPage(page, server.base, `#/sweeps/${id}`);
  await page.locator('#sweep-plot canvas').first().waitFor({ timeout: 30_000 });
  const row = page.locator(`#sweep-table tr[data-run-id="${failedId}"]`);
  assert.equal(await row.getAttribute('data-status'), 'failed');
  assert.equal(await row.locator('td[data-col="error"]').textContent(), error.message);
  assert.equal(await page.locator('#sweep-table tbody td[data-col="error"]').filter({ hasText: /./ }).count(), 1, 'only the failed row has an error');
  assert.match(await page.locator('#sweep-plot-note').textContent(), /^3 runs plotted; not plotted: 1 failed/);
  const rows = await shownTable(page);
  const failed = rows.find((r) => r.run === failedId);
  const series = await plotted(page);
  assert.equal(series.reduce((n, s) => n + s.points.length, 0), 3);
  const series24 = series.find((s) => s.label === `supply_v = ${failed.values.supply_v} V`);
  assert.ok(series24.points.every(([x]) => x !== failed.values['robot.mass_kg']), 'the failed run is not plotted');
  page.assertNoErrors();
});

test('a larger sweep cancelled from its page ends cancelled; Delete removes it', async () => {
  const created = await api(server.base, 'POST', '/api/sweeps', { ...SLOW_SWEEP, label: 'e2e cancel' });
  assert.equal(created.status, 202, created.text);
  const { id } = created.json;
  const page = await newPage(browser.context);
  await openPage(page, server.base, `#/sweeps/${id}`);
  const cancel = page.locator('#sweep-cancel');
  await cancel.waitFor();
  await page.locator('#sweep-progress').waitFor();
  // The results so far, while it runs: every run has its row, those not done yet without a summary.
  await page.locator('#sweep-partial').click();
  await page.locator('#sweep-table').waitFor({ timeout: 30_000 });
  assert.equal(await page.locator('#sweep-table tbody tr').count(), 200);
  const early = await shownTable(page);
  assert.ok(early.some((r) => r.status !== 'done'), 'some runs are not done yet');
  for (const r of early) assert.equal(r.values['total.energy_j'] === undefined || r.values['total.energy_j'] === null, r.status !== 'done', JSON.stringify(r));
  await cancel.click();
  // The server's word first, then the page's: a failure says which of the two lagged,
  // what the page showed and what it said under the buttons (a cancel that failed).
  const pageState = async () => `the page says ${await page.locator('#sweep-status').textContent()}, `
    + `its note "${await page.locator('#sweep-note').textContent()}"`;
  let s;
  try {
    s = await waitFor(server.base, `/api/sweeps/${id}?rows=false`, (x) => x.status === 'cancelled', 60_000);
  } catch (err) {
    throw new Error(`${err.message}; ${await pageState()}`);
  }
  try {
    await page.locator('#sweep-status').filter({ hasText: /^cancelled$/ }).waitFor({ timeout: 60_000 });
  } catch (err) {
    throw new Error(`the server says cancelled but ${await pageState()}: ${err.message}`);
  }
  assert.ok(s.cancelled > 0, JSON.stringify(s));
  assert.equal(s.queued + s.running, 0);
  assert.equal(await cancel.isVisible(), false);
  // The results: every row in the table (the first rows drawn), the cancelled ones not plotted.
  await page.locator('#sweep-results[data-drawn="cancelled"] #sweep-table').waitFor({ timeout: 30_000 });
  assert.match(await page.locator('#sweep-results').textContent(), new RegExp(`${s.runs} runs ×`));
  // The first 200 rows are drawn; the rest come 200 at a time.
  assert.equal(await page.locator('#sweep-table tbody tr').count(), 200);
  await page.locator('#sweep-more-rows').click();
  assert.equal(await page.locator('#sweep-table tbody tr').count(), 400);
  if (s.done > 0) assert.match(await page.locator('#sweep-plot-note').textContent(), new RegExp(`not plotted: .*${s.cancelled} cancelled`));
  await screenshot(page, 'sweep-cancelled');

  // Delete asks once more, then the sweep and its runs are gone.
  await page.locator('#sweep-delete').click();
  await page.locator('#sweep-delete').filter({ hasText: `its ${s.runs} runs` }).waitFor();
  await page.locator('#sweep-delete').click();
  await page.waitForURL((url) => url.hash === '#/sweeps');
  assert.equal((await api(server.base, 'GET', `/api/sweeps/${id}`)).status, 404);
  page.assertNoErrors();
});

test('the list follows a running sweep until it ends', async () => {
  const created = await api(server.base, 'POST', '/api/sweeps', { ...SLOW_SWEEP, label: 'e2e list' });
  assert.equal(created.status, 202, created.text);
  const { id } = created.json;
  const page = await newPage(browser.context);
  await openPage(page, server.base, '#/sweeps');
  const row = page.locator(`#sweeps-table tr[data-sweep-id="${id}"]`);
  await row.waitFor();
  assert.match(await row.getAttribute('data-status'), /^(queued|running)$/);
  // Cancelled elsewhere (the API): the row says so without a reload.
  const cancelled = await api(server.base, 'POST', `/api/sweeps/${id}/cancel`, {});
  assert.equal(cancelled.status, 200, cancelled.text);
  await page.locator(`#sweeps-table tr[data-sweep-id="${id}"][data-status="cancelled"]`).waitFor({ timeout: 30_000 });
  const s = (await api(server.base, 'GET', `/api/sweeps/${id}?rows=false`)).json;
  assert.equal(await page.locator(`#sweeps-table tr[data-sweep-id="${id}"] td[data-col="counts"]`).textContent(), `${s.done} / ${s.failed} / ${s.runs}`);
  await api(server.base, 'DELETE', `/api/sweeps/${id}`);
  page.assertNoErrors();
});

test('the list pages by 20, newest first, as the API lists them', async () => {
  const listed = async () => {
    const ids = [];
    let cursor = null;
    do {
      const { json } = await api(server.base, 'GET', `/api/sweeps?limit=500${cursor ? `&cursor=${cursor}` : ''}`);
      ids.push(...json.items.map((s) => s.id));
      cursor = json.next_cursor;
    } while (cursor);
    return ids;
  };
  for (let k = (await listed()).length; k < 23; k++) {
    const created = await api(server.base, 'POST', '/api/sweeps', { base: { scenario: SCENARIO, sample_hz: 10 }, grid: { supply_v: [12] }, label: `e2e page ${k}` });
    assert.equal(created.status, 202, created.text);
  }
  const all = await listed();
  const page = await newPage(browser.context);
  await openPage(page, server.base, '#/sweeps');
  const ids = () => page.locator('#sweeps-table tbody tr').evaluateAll((trs) => trs.map((tr) => tr.dataset.sweepId));
  assert.deepEqual(await ids(), all.slice(0, 20));
  await page.getByRole('button', { name: 'Show older sweeps' }).click();
  await page.waitForFunction((n) => document.querySelectorAll('#sweeps-table tbody tr').length === n, Math.min(all.length, 40));
  assert.deepEqual(await ids(), all.slice(0, 40));
  if (all.length <= 40) assert.equal(await page.getByRole('button', { name: 'Show older sweeps' }).count(), 0);
  page.assertNoErrors();
});
