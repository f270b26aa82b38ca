// The dashboard as a lab tool (issue 15): a validation overlay zooms (its window comes
// from the server, not an HTTP 400); the CSV download is offered only for a done run;
// messages in plain words; pages at 420 px and 1440 px without page-wide scrolling.
import assert from 'node:assert/strict';
import { after, before, test } from 'node:test';
import { api, launchBrowser, newPage, openPage, recordPerf, screenshot, startServer, waitFor } from '../harness.mjs';

const OMNI = 'paperC-omni-square';
let server;
let browser;
let doneRun;

before(async () => {
  server = await startServer();
  browser = await launchBrowser();
  const created = await api(server.base, 'POST', '/api/runs', { scenario: OMNI });
  assert.equal(created.status, 202, created.text);
  doneRun = created.json.id;
  await waitFor(server.base, `/api/runs/${doneRun}`, (r) => r.status === 'done', 120_000);
});

after(async () => {
  await browser?.close();
  await server?.stop();
});

/** A log of a run's own currents × 1.05 with a small ripple, as a plain CSV. */
async function logOf(runId) {
  const series = await api(server.base, 'GET', `/api/runs/${runId}/series?format=json`);
  assert.equal(series.status, 200, series.text);
  const d = series.json.data;
  const lines = ['t_s,M1 [A],M2 [A],M3 [A],M4 [A]'];
  for (let k = 0; k < d.t_s.length; k += 2) {
    const cells = [d.t_s[k].toFixed(4)];
    for (let m = 1; m <= 4; m++) cells.push((d[`i${m}`][k] * 1.05 + 0.01 * Math.sin(k / 5 + m)).toFixed(5));
    lines.push(cells.join(','));
  }
  return `${lines.join('\n')}\n`;
}

async function validationOf(runId) {
  const response = await fetch(`${server.base}/api/experiments?name=lab`, { method: 'POST', headers: { 'Content-Type': 'text/csv' }, body: await logOf(runId) });
  const experiment = await response.json();
  assert.equal(response.status, 201, JSON.stringify(experiment));
  const v = await api(server.base, 'POST', '/api/validations', { run_id: runId, experiment_id: experiment.id });
  assert.equal(v.status, 201, v.text);
  return v.json;
}

/** No page-wide horizontal scroll at 420 px and 1440 px; a screenshot of each. */
async function fitsBothWidths(page, name) {
  for (const width of [420, 1440]) {
    await page.setViewportSize({ width, height: 900 });
    await page.waitForTimeout(150);
    const { scroll, inner } = await page.evaluate(() => ({ scroll: document.scrollingElement.scrollWidth, inner: window.innerWidth }));
    assert.ok(scroll <= inner, `${name} at ${width} px: scrollWidth ${scroll} > innerWidth ${inner}`);
    await screenshot(page, `${name}-${width}`);
  }
  await page.setViewportSize({ width: 1280, height: 900 });
}

test('a validation overlay zooms to a window the server cuts, and Reset shows everything again', async () => {
  const v = await validationOf(doneRun);
  const page = await newPage(browser.context);
  const windowed = [];
  page.on('response', (r) => {
    if (r.url().includes(`/api/validations/${v.id}/series`) && r.url().includes('from_s=')) windowed.push(r);
  });
  await openPage(page, server.base, `#/validations/${v.id}`);
  const plot = page.locator('#overlay-M1');
  await plot.locator('canvas').first().waitFor();
  const full = await api(server.base, 'GET', `/api/validations/${v.id}/series?max_points=10`);
  const t = full.json.data.t_s;
  const [t0, t1] = [t[0], t[t.length - 1]];
  await plot.getByRole('button', { name: 'Zoom in' }).click();
  await page.waitForFunction(() => document.querySelector('#overlay-M1')?.dataset.from !== undefined);
  const from = Number(await plot.getAttribute('data-from'));
  const to = Number(await plot.getAttribute('data-to'));
  // Zoom in halves the window about its centre.
  assert.ok(Math.abs((to - from) - (t1 - t0) / 2) < 1e-6 * (t1 - t0), `${from}..${to} of ${t0}..${t1}`);
  assert.ok(windowed.length >= 1, 'the zoom asked the server for a window');
  assert.ok(windowed.every((r) => r.status() === 200), windowed.map((r) => `${r.status()} ${r.url()}`).join('\n'));
  const body = await windowed[0].json();
  assert.ok(body.data.t_s[0] >= from - 1e-6 && body.data.t_s.at(-1) <= to + 1e-6, 'the answer holds only the window');
  const status = await plot.locator('.plot-status').textContent();
  assert.doesNotMatch(status, /Could not load/);
  // Drag-zoom on the canvas goes the same way.
  const box = await plot.locator('.u-over').boundingBox();
  await page.mouse.move(box.x + box.width * 0.3, box.y + box.height / 2);
  await page.mouse.down();
  await page.mouse.move(box.x + box.width * 0.6, box.y + box.height / 2, { steps: 5 });
  await page.mouse.up();
  await page.waitForFunction((f) => Number(document.querySelector('#overlay-M1').dataset.from) > f, from);
  await plot.getByRole('button', { name: 'Reset' }).click();
  await page.waitForFunction((a) => Number(document.querySelector('#overlay-M1').dataset.from) <= a, t0 + 1e-9);
  assert.ok(Number(await plot.getAttribute('data-to')) >= t1 - 1e-9);
  await fitsBothWidths(page, 'validation-result');
  page.assertNoErrors();
});

test('the CSV download is offered for a done run only', async () => {
  const page = await newPage(browser.context);
  await openPage(page, server.base, `#/runs/${doneRun}`);
  const csv = page.getByRole('link', { name: 'Download the series (CSV)' });
  assert.equal(await csv.isVisible(), true, 'a done run offers its series');
  const href = await csv.getAttribute('href');
  assert.equal((await fetch(`${server.base}${href}`)).status, 200);
  await fitsBothWidths(page, 'run-done');

  // A dynamic run of 300 s of holding: running for long enough to be seen, then cancelled.
  const trajectory = {
    mode: 'omni', limits: { v_max_m_s: 0.5, a_max_m_s2: 1.0 },
    segments: [{ type: 'line', dx_m: 0.5, dy_m: 0.0 }, { type: 'hold', duration_s: 300.0 }],
  };
  const { json: slow } = await api(server.base, 'POST', '/api/runs', { scenario: OMNI, trajectory, model: 'dynamic' });
  await openPage(page, server.base, `#/runs/${slow.id}`);
  const status = await page.locator('#run-status-badge').textContent();
  assert.ok(['queued', 'running'].includes(status), status);
  assert.equal(await page.locator('a[download]').count(), 1, 'the link exists, hidden');
  assert.equal(await csv.isVisible(), false, `a ${status} run offers no series`);
  assert.equal(await page.locator('a[download]').evaluate((a) => getComputedStyle(a).display), 'none');
  await api(server.base, 'POST', `/api/runs/${slow.id}/cancel`);
  await page.getByRole('alert').filter({ hasText: 'The run was cancelled' }).waitFor();
  assert.equal(await csv.isVisible(), false, 'a cancelled run offers no series');
  page.assertNoErrors();
});

test('every element with the hidden attribute is out of the layout on every page', async () => {
  const page = await newPage(browser.context);
  for (const hash of ['#/runs', '#/new', '#/validations', '#/calibrations', '#/decision', '#/experiments']) {
    await openPage(page, server.base, hash);
    const shown = await page.evaluate(() => [...document.querySelectorAll('[hidden]')]
      .filter((el) => getComputedStyle(el).display !== 'none').map((el) => el.outerHTML.slice(0, 80)));
    assert.deepEqual(shown, [], hash);
  }
  page.assertNoErrors();
});

test('a word in a number field says "mass must be a number", once, next to the field', async () => {
  const page = await newPage(browser.context);
  await openPage(page, server.base, '#/new');
  await page.getByLabel('Edited below').check();
  const mass = page.locator('input[data-path="robot.mass_kg"]');
  await mass.fill('twenty');
  const answered = page.waitForResponse((r) => r.url().endsWith('/api/runs') && r.request().method() === 'POST');
  await page.getByRole('button', { name: 'Launch the run' }).click();
  const response = await answered;
  assert.equal(response.status(), 422);
  const { error } = await response.json();
  assert.equal(error.message, 'robot.mass_kg must be a number');
  assert.equal(error.details.path, 'robot.mass_kg');
  const shown = page.locator('.field-error[data-path="robot.mass_kg"]');
  await shown.waitFor();
  assert.equal(await shown.textContent(), 'mass must be a number');
  assert.equal(await mass.getAttribute('aria-invalid'), 'true');
  const text = await page.locator('#new-form').textContent();
  assert.doesNotMatch(text, /invalid type|expected f64/);
  assert.equal((text.match(/must be a number/g) || []).length, 1, 'said once');
  await fitsBothWidths(page, 'new-run-plain-error');
  page.assertNoErrors([/status of 422/]);
});

test('a skid-steer robot is not offered for an omni-only comparison, and runs differential when that mode is checked', async () => {
  const SKID = 'paperB-differential-square';
  const page = await newPage(browser.context);
  await openPage(page, server.base, '#/new');
  await page.getByLabel('Comparison (one path, several robots and modes)').check();
  const skid = page.locator(`input[name="robots"][value="${SKID}"]`);
  assert.equal(await page.locator('input[name="modes"][value="omni"]').isChecked(), true);
  assert.equal(await page.locator('input[name="modes"][value="differential"]').isChecked(), false);
  assert.equal(await skid.isDisabled(), true, 'omni only: the skid-steer robot cannot be picked');
  assert.match(await page.locator(`label[data-robot="${SKID}"]`).textContent(), /drives only differential/);
  // Holonomic robots stay on offer.
  assert.equal(await page.locator(`input[name="robots"][value="${OMNI}"]`).isDisabled(), false);
  await page.locator('input[name="modes"][value="differential"]').check();
  assert.equal(await skid.isDisabled(), false);
  await skid.check();
  const answered = page.waitForResponse((r) => r.url().endsWith('/api/comparisons') && r.request().method() === 'POST');
  await page.getByRole('button', { name: 'Launch the comparison' }).click();
  const response = await answered;
  assert.equal(response.status(), 202, await response.text());
  const created = await response.json();
  const c = await waitFor(server.base, `/api/comparisons/${created.id}`, (x) => !['queued', 'running'].includes(x.status), 120_000);
  const skidRows = c.rows.filter((r) => r.architecture === 'differential' || r.robot.includes('differential') || r.robot.includes('skid'));
  assert.ok(skidRows.length >= 1, JSON.stringify(c.rows));
  assert.ok(skidRows.every((r) => r.mode === 'differential'), JSON.stringify(skidRows));
  // Unchecking differential again takes the skid-steer robot out of the comparison.
  await page.locator('input[name="modes"][value="differential"]').uncheck();
  assert.equal(await skid.isChecked(), false);
  assert.equal(await skid.isDisabled(), true);
  page.assertNoErrors();
});

const RUN_PLOTS = ['plot-currents', 'plot-power', 'plot-energy', 'plot-wheel-speeds', 'plot-torques'];

/**
 * The run page's `run:drawn` mark (ms since navigation), waited for inside the page by a
 * PerformanceObserver (no polling: Playwright's selector engine, compiled in the page on
 * its first locator, took ~60 ms of the page's main thread, and each poll a round trip),
 * with what the page held when the observer saw it: the points each plot draws and
 * whether the energy note is written.
 */
async function drawnMark(page) {
  return page.evaluate((ids) => new Promise((resolve) => {
    const seen = () => {
      const mark = performance.getEntriesByName('run:drawn', 'mark')[0];
      if (!mark) return false;
      resolve({
        ms: mark.startTime,
        points: ids.map((id) => document.getElementById(id)?.uplot?.data?.[0]?.length ?? 0),
        note: Boolean(document.getElementById('energy-note')?.textContent),
      });
      return true;
    };
    if (seen()) return;
    const observer = new PerformanceObserver(() => { if (seen()) observer.disconnect(); });
    observer.observe({ type: 'mark' });
    setTimeout(() => { observer.disconnect(); resolve({ ms: NaN, points: [], note: false, timeout: true }); }, 30_000);
  }), RUN_PLOTS);
}

test('a 10 s run page transfers at most 400 kB (compressed, no full-resolution 17-column series), with its draw time recorded', async () => {
  const run = (await api(server.base, 'GET', `/api/runs/${doneRun}`)).json;
  assert.ok(run.summary.duration_s >= 9.9, `a 10 s run: ${run.summary.duration_s}`);
  // A cold browser: nothing cached from the other tests.
  const cold = await launchBrowser();
  try {
    const page = await newPage(cold.context);
    const started = Date.now();
    await page.goto(`${server.base}/#/runs/${doneRun}`);
    // Drawn: navigation to the frame after every plot has drawn its data and the energy
    // curve its note, as the page marks it (`run:drawn`). Until 2026-12-16 this was the
    // time when the test had seen each condition by polling, 0.1-0.6 s later on the
    // loaded test machine (Playwright's polling, and its scripts on the page's thread).
    const drawn = await drawnMark(page);
    assert.ok(drawn.points.length === RUN_PLOTS.length && drawn.points.every((n) => n > 0) && drawn.note, `everything drawn at the mark: ${JSON.stringify(drawn)}`);
    for (const id of RUN_PLOTS) await page.locator(`#${id} canvas`).first().waitFor({ timeout: 30_000 });
    await page.locator('#energy-note').waitFor();
    const drawnMs = drawn.ms;
    await page.locator('#run-path img, #run-path svg, #run-path .figure-note').first().waitFor({ timeout: 30_000 });
    await page.waitForLoadState('networkidle');
    const wallMs = Date.now() - started;
    const m = await page.evaluate(() => {
      const nav = performance.getEntriesByType('navigation')[0];
      const resources = performance.getEntriesByType('resource');
      const canvases = [...document.querySelectorAll('#run-plots canvas')].length;
      return {
        bytes: nav.transferSize + resources.reduce((a, r) => a + r.transferSize, 0),
        decoded: nav.decodedBodySize + resources.reduce((a, r) => a + r.decodedBodySize, 0),
        requests: resources.map((r) => ({ url: r.name.replace(location.origin, ''), transfer: r.transferSize, decoded: r.decodedBodySize, encoding: r.encodedBodySize < r.decodedBodySize, start: Math.round(r.startTime), wait: Math.round(r.responseStart - r.requestStart), dl: Math.round(r.responseEnd - r.responseStart) })),
        canvases,
        // The path figure (asked for once the plots are drawn): its answer's arrival.
        pathMs: Math.round(resources.find((r) => r.name.includes('/figures/path'))?.responseEnd ?? NaN),
      };
    });
    const series = m.requests.filter((r) => r.url.startsWith('/api/') && r.url.includes('/series?'));
    for (const r of series) {
      const q = new URL(r.url, 'http://x').searchParams;
      assert.ok(q.has('max_points'), `every series request downsampled (no full-resolution column): ${r.url}`);
    }
    const seriesUrls = series.map((r) => r.url);
    assert.equal(new Set(seriesUrls).size, seriesUrls.length, `no window fetched twice: ${seriesUrls.join(' ')}`);
    assert.ok(m.requests.filter((r) => r.decoded > 2000).every((r) => r.encoding || r.url.endsWith('.png')), `compressed: ${JSON.stringify(m.requests)}`);
    // Again in the same tab (files revalidated: 304 by ETag), the draw time of a revisit.
    await page.reload();
    const warm = await drawnMark(page);
    assert.ok(warm.points.length === RUN_PLOTS.length && warm.points.every((n) => n > 0) && warm.note, `everything drawn at the mark: ${JSON.stringify(warm)}`);
    const warmMs = warm.ms;
    // A user opening a run's link in the browser they already run: a new tab, nothing of
    // omnisim's in the HTTP cache (cleared), the browser's own start-up already paid.
    // Three times: the machine is noisy, and the median is reported.
    const newTabMs = [];
    for (let k = 0; k < 3; k++) {
      const tab = await newPage(cold.context);
      const cdp = await cold.context.newCDPSession(tab);
      await cdp.send('Network.clearBrowserCache');
      await tab.goto(`${server.base}/#/runs/${doneRun}`);
      const fresh = await drawnMark(tab);
      assert.ok(fresh.points.length === RUN_PLOTS.length && fresh.points.every((n) => n > 0) && fresh.note, `everything drawn at the mark: ${JSON.stringify(fresh)}`);
      // Nothing came from the cache: the files and answers were transferred again.
      const bytes = await tab.evaluate(() => performance.getEntriesByType('resource').reduce((a, r) => a + r.transferSize, 0));
      assert.ok(bytes > 0.8 * m.bytes, `a new tab with an empty cache transferred ${bytes} of ${m.bytes} bytes`);
      newTabMs.push(Math.round(fresh.ms));
      await tab.close();
    }
    const newTabMedian = [...newTabMs].sort((a, b) => a - b)[1];
    recordPerf('run_page_10s', { drawn_ms: Math.round(drawnMs), drawn_ms_revisit: Math.round(warmMs), drawn_ms_new_tab: newTabMs, drawn_ms_new_tab_median: newTabMedian, path_ms: m.pathMs, transferred_bytes: m.bytes, decoded_bytes: m.decoded, requests: m.requests.length, wall_ms: wallMs, budget_bytes: 400_000, target_ms: 500 });
    console.log(JSON.stringify(m.requests));
    assert.ok(m.bytes <= 400_000, `a 10 s run page transferred ${m.bytes} bytes`);
    // The energy curve still ends at the summary's energy (integrated over every sample).
    assert.match(await page.locator('#energy-note').textContent(), /over all 10,001 samples/);
    page.assertNoErrors();
  } finally {
    await cold.close();
  }
});

test('the decision page opens on inputs where rules fire, says what the margin is, and fits 420 px', async () => {
  const page = await newPage(browser.context);
  await openPage(page, server.base, '#/decision');
  await page.waitForFunction(() => document.querySelector('.decision-fuzzy')?.dataset.pending === 'false'
    && document.querySelector('.decision-result')?.dataset.inputs);
  const inputs = JSON.parse(await page.locator('.decision-result').getAttribute('data-inputs'));
  const d = (await api(server.base, 'POST', '/api/decisions', inputs)).json;
  assert.ok(d.rules.some((r) => r.strength > 0), `a rule fires at ${JSON.stringify(inputs)}`);
  assert.notEqual(d.recommendation, 'undecided');
  assert.ok(await page.locator('#decision-rules tbody tr.fired').count() >= 1);
  assert.equal(await page.locator('#decision-recommendation').getAttribute('data-recommendation'), d.recommendation);
  const because = await page.locator('.decision-result').textContent();
  const gap = Math.abs(d.omni_drive - d.differential_drive).toFixed(3);
  assert.ok(because.includes(`by ${gap}`), because);
  assert.match(because, new RegExp(`decision margin ${d.margin}`));
  await fitsBothWidths(page, 'decision');
  page.assertNoErrors();
});

test('Table 7 takes the baseline the user picks and names every row by its scenario', async () => {
  const MECANUM = 'paperC-mecanum-square';
  const created = await api(server.base, 'POST', '/api/runs', { scenario: MECANUM });
  await waitFor(server.base, `/api/runs/${created.json.id}`, (r) => r.status === 'done', 120_000);
  const omniV = await validationOf(doneRun);
  const mecanumV = await validationOf(created.json.id);
  const page = await newPage(browser.context);
  await openPage(page, server.base, '#/validations');
  await page.locator('#arch-form input[type=checkbox]').evaluateAll((boxes) => { for (const b of boxes) b.checked = false; });
  await page.locator(`#arch-${omniV.id}`).check();
  await page.locator(`#arch-${mecanumV.id}`).check();
  // The Mecanum one is the baseline, whatever the order of the boxes.
  await page.locator('#arch-baseline').selectOption(mecanumV.id);
  await page.locator('#build-architectures').click();
  await page.locator('#architectures-table').waitFor();
  const rowIds = await page.locator('#architectures-table tbody tr').evaluateAll((trs) => trs.map((tr) => tr.dataset.validationId));
  assert.deepEqual(rowIds, [mecanumV.id, omniV.id]);
  const report = (await api(server.base, 'GET', `/api/reports/architectures?validations=${mecanumV.id},${omniV.id}`)).json;
  const cellOf = (id, col) => page.locator(`#architectures-table tbody tr[data-validation-id="${id}"] [data-col="${col}"]`).textContent();
  assert.equal((await cellOf(mecanumV.id, 'reduction_measured_pct')).trim(), 'baseline');
  assert.equal(Number(await cellOf(omniV.id, 'reduction_measured_pct')).toFixed(1), report.rows[1].reduction_measured_pct.toFixed(1));
  assert.match(await cellOf(mecanumV.id, 'name'), new RegExp(MECANUM));
  assert.match(await cellOf(omniV.id, 'name'), new RegExp(OMNI));
  assert.match(await page.locator('#architectures-table caption').textContent(), /against mecanum/);
  await fitsBothWidths(page, 'validation-architectures-baseline');
  page.assertNoErrors();
});

test('the validation form tells runs apart and warns when the log is of another scenario', async () => {
  const run = (await api(server.base, 'GET', `/api/runs/${doneRun}`)).json;
  const response = await fetch(`${server.base}/api/experiments?name=other&scenario=paperC-mecanum-square`, { method: 'POST', headers: { 'Content-Type': 'text/csv' }, body: await logOf(doneRun) });
  const other = await response.json();
  assert.equal(response.status, 201, JSON.stringify(other));
  const page = await newPage(browser.context);
  await openPage(page, server.base, `#/validations?experiment=${other.id}&run=${doneRun}`);
  const option = await page.locator(`#val-run option[value="${doneRun}"]`).textContent();
  for (const part of [OMNI, run.result?.model || run.request.model, run.result?.friction || run.request.friction]) {
    assert.ok(part && option.includes(part), `${part} in “${option}”`);
  }
  assert.match(await page.locator('#val-mismatch').textContent(), /paperC-mecanum-square/);
  await fitsBothWidths(page, 'validation-form');
  page.assertNoErrors();
});

test('a comparison says its verdict in one sentence and every change as less or more', async () => {
  const MECANUM = 'paperC-mecanum-square';
  const created = await api(server.base, 'POST', '/api/comparisons', { scenario: OMNI, robots: [OMNI, MECANUM] });
  assert.equal(created.status, 202, created.text);
  const c = await waitFor(server.base, `/api/comparisons/${created.json.id}`, (x) => !['queued', 'running'].includes(x.status), 120_000);
  const page = await newPage(browser.context);
  await openPage(page, server.base, `#/comparisons/${c.id}`);
  await page.locator('#comparison-verdict').waitFor();
  const [first, second] = c.rows;
  const pct = ((first.total_mean_power_w - second.total_mean_power_w) / first.total_mean_power_w) * 100;
  const words = `${Math.abs(pct).toFixed(1)} % ${pct > 0 ? 'less' : 'more'}`;
  assert.equal((await page.locator('#comparison-verdict').textContent()).replace(/\u00a0/g, ' '),
    `${second.architecture} draws ${words} power than ${first.architecture} on this path.`);
  const cell = (runId, col, table) => page.locator(`#${table} tr[data-run-id="${runId}"] [data-col="${col}"]`).textContent();
  assert.equal((await cell(second.run_id, 'reduction_pct', 'architecture-table')).replace(/\u00a0/g, ' '), words);
  // The same words in the per-metric table, where a row's sign is never a bare "+".
  const power = (await cell(second.run_id, 'total_mean_power_w', 'reduction-table')).replace(/\u00a0/g, ' ');
  assert.equal(power, words);
  for (const text of await page.locator('#reduction-table tbody td[data-col]').allTextContents()) {
    assert.match(text.replace(/\u00a0/g, ' '), /^(baseline|the same|\d+\.\d % (less|more))$/, text);
  }
  // The run column is not clipped at 1440 px: its link lies inside the table's box.
  await page.setViewportSize({ width: 1440, height: 900 });
  const link = await page.locator('#architecture-table tbody tr a').first().boundingBox();
  const box = await page.locator('#architecture-table').evaluate((t) => t.parentElement.getBoundingClientRect().toJSON());
  assert.ok(link.x + link.width <= box.right + 0.5, `run link ${link.x + link.width} within ${box.right}`);
  await fitsBothWidths(page, 'comparison');
  page.assertNoErrors();
});

test('the runs list filters by part of a label and says when no run matches', async () => {
  await api(server.base, 'POST', '/api/runs', { scenario: OMNI, label: 'Floor tiles, morning' });
  await api(server.base, 'POST', '/api/runs', { scenario: OMNI, label: 'carpet' });
  const page = await newPage(browser.context);
  await openPage(page, server.base, '#/runs?label=TILES');
  await page.locator('#runs-table').waitFor();
  const labels = await page.locator('#runs-table tbody tr td:nth-child(3)').allTextContents();
  assert.ok(labels.length >= 1 && labels.every((t) => /Floor tiles, morning/.test(t)), labels.join(' | '));
  await openPage(page, server.base, '#/runs?label=no-such-label');
  const empty = await page.locator('#runs-list').textContent();
  assert.match(empty, /No run matches the label “no-such-label”/);
  assert.doesNotMatch(empty, /No runs yet/);
  await fitsBothWidths(page, 'runs-no-match');
  page.assertNoErrors();
});

test('a total-only log shows no empty per-motor table', async () => {
  const series = (await api(server.base, 'GET', `/api/runs/${doneRun}/series?format=json`)).json.data;
  const lines = ['t_s,total [A]'];
  for (let k = 0; k < series.t_s.length; k += 2) {
    lines.push(`${series.t_s[k].toFixed(4)},${(1.05 * [1, 2, 3, 4].reduce((a, m) => a + Math.abs(series[`i${m}`][k]), 0)).toFixed(5)}`);
  }
  const response = await fetch(`${server.base}/api/experiments?name=total-only`, { method: 'POST', headers: { 'Content-Type': 'text/csv' }, body: `${lines.join('\n')}\n` });
  const experiment = await response.json();
  assert.equal(response.status, 201, JSON.stringify(experiment));
  const v = await api(server.base, 'POST', '/api/validations', { run_id: doneRun, experiment_id: experiment.id });
  assert.equal(v.status, 201, v.text);
  assert.equal(v.json.motors.length, 0, 'compared on the total');
  const page = await newPage(browser.context);
  await openPage(page, server.base, `#/validations/${v.json.id}`);
  await page.locator('#balance-table').waitFor();
  assert.equal(await page.locator('#agreement-table').count(), 0);
  assert.match(await page.locator('#agreement-total-only').textContent(), /only a total current/);
  assert.equal(await page.locator('#balance-table tbody tr[data-motor="total"]').count(), 1);
  page.assertNoErrors();
});

test('the plots of a run page share their zoom, draw series with distinct dashes and export the window as PNG', async () => {
  const page = await newPage(browser.context);
  await openPage(page, server.base, `#/runs/${doneRun}`);
  const ids = ['plot-currents', 'plot-power', 'plot-energy', 'plot-wheel-speeds', 'plot-torques'];
  for (const id of ids) await page.locator(`#${id} canvas`).first().waitFor();
  await page.locator('#plot-power').getByRole('button', { name: 'Zoom in' }).click();
  await page.waitForFunction((list) => list.every((id) => document.getElementById(id).dataset.from !== undefined), ids);
  const windows = await page.evaluate((list) => list.map((id) => [Number(document.getElementById(id).dataset.from), Number(document.getElementById(id).dataset.to)]), ids);
  for (const w of windows) assert.deepEqual(w, windows[0], `every plot shows the same window: ${JSON.stringify(windows)}`);
  // Double-click on another plot: all back to the whole run.
  await page.locator('#plot-torques .u-over').dblclick();
  await page.waitForFunction((list) => list.every((id) => Number(document.getElementById(id).dataset.from) <= 0.0001), ids);
  // Four motor currents: four different dash patterns, so that coinciding lines stay visible.
  const dashes = await page.evaluate(async () => (await import('/lib/plot.js')).DASHES.slice(0, 4).map((d) => d.join(',')));
  assert.equal(new Set(dashes).size, 4);
  const download = page.waitForEvent('download');
  await page.locator('#plot-currents').getByRole('button', { name: 'PNG' }).click();
  const file = await download;
  assert.match(file.suggestedFilename(), /^plot-currents_0\.000-\d+\.\d{3}s\.png$/);
  page.assertNoErrors();
});
