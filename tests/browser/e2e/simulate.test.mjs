// Simulating from the dashboard: a comparison launched from the new-run form (paper C
// omni vs Mecanum on the square) followed to the end through its progress bars, an API
// validation error shown next to the field it names, and a run page whose summary and
// plots match the API. Everything against the real binary; values compared with the API's.
import assert from 'node:assert/strict';
import { after, before, test } from 'node:test';
import { api, launchBrowser, newPage, openPage, recordPerf, screenshot, startServer, waitFor, waitReady } from '../harness.mjs';
import { formatNumber, formatReduction } from '../../../web/lib/format.js';

let server;
let browser;

before(async () => {
  server = await startServer();
  browser = await launchBrowser();
});

after(async () => {
  await browser?.close();
  await server?.stop();
});

const OMNI = 'paperC-omni-square';
const MECANUM = 'paperC-mecanum-square';

test('the bundled paper C scenarios exist under the names the form preselects', async () => {
  const { json } = await api(server.base, 'GET', '/api/scenarios');
  const names = json.map((s) => s.name);
  assert.ok(names.includes(OMNI) && names.includes(MECANUM), names.join(', '));
});

test('a comparison launched from the form is followed to 100 % and its page shows the API numbers', async () => {
  const page = await newPage(browser.context);
  await openPage(page, server.base, '#/new');
  await page.getByLabel('Comparison (one path, several robots and modes)').check();
  // The paper C omni vs Mecanum square is preselected.
  assert.equal(await page.locator('#new-form select[name="scenario"]').inputValue(), OMNI);
  assert.equal(await page.locator(`input[name="robots"][value="${OMNI}"]`).isChecked(), true);
  assert.equal(await page.locator(`input[name="robots"][value="${MECANUM}"]`).isChecked(), true);
  assert.equal(await page.locator('input[name="robots"]:checked').count(), 2);
  assert.equal(await page.locator('input[name="modes"][value="omni"]').isChecked(), true);
  await screenshot(page, 'new-run');

  // Watch every bar: record the highest value each one reaches.
  await page.evaluate(() => {
    window.maxBars = {};
    new MutationObserver(() => {
      for (const bar of document.querySelectorAll('#launch-progress [role="progressbar"]')) {
        const key = bar.closest('li').dataset.runId;
        window.maxBars[key] = Math.max(window.maxBars[key] ?? 0, Number(bar.getAttribute('aria-valuenow')));
      }
    }).observe(document.getElementById('launch-progress'), { subtree: true, childList: true, attributes: true });
  });
  const posted = page.waitForResponse((r) => r.url().endsWith('/api/comparisons') && r.request().method() === 'POST');
  const started = Date.now();
  await page.getByRole('button', { name: 'Launch the comparison' }).click();
  const created = await (await posted).json();
  assert.equal(created.runs.length, 2, 'one run per robot in omni mode');
  await page.locator('#open-result').waitFor({ timeout: 60_000 });
  const followedMs = Date.now() - started;
  const bars = page.locator('#launch-progress [role="progressbar"]');
  assert.equal(await bars.count(), 2);
  for (let k = 0; k < 2; k++) assert.equal(await bars.nth(k).getAttribute('aria-valuenow'), '100');
  const maxBars = await page.evaluate(() => window.maxBars);
  assert.deepEqual(Object.keys(maxBars).sort(), [...created.runs].sort());
  assert.ok(Object.values(maxBars).every((v) => v === 100), JSON.stringify(maxBars));
  assert.match(await page.locator('#launch-progress').textContent(), /All finished/);
  // The heading says they finished: "queued" would be stale (issue 29 item 10).
  assert.equal(await page.locator('#launch-heading').textContent(), '2 runs finished');
  recordPerf('comparison_from_form', { runs: created.runs.length, submit_to_all_done_ms: followedMs });

  await page.locator('#open-result').click();
  await page.waitForURL((u) => u.hash === `#/comparisons/${created.id}`);
  await waitReady(page);
  await page.locator('#plot-power-overlay canvas').first().waitFor();
  const { json: comparison } = await api(server.base, 'GET', `/api/comparisons/${created.id}`);
  assert.equal(comparison.status, 'done');
  const shown = await page.locator('#architecture-table tbody tr').evaluateAll((trs) => trs.map((tr) => ({
    run: tr.dataset.runId,
    cells: Object.fromEntries([...tr.querySelectorAll('td[data-col]')].map((td) => [td.dataset.col, td.textContent])),
  })));
  assert.equal(shown.length, comparison.rows.length);
  comparison.rows.forEach((row, k) => {
    const cells = shown[k].cells;
    assert.equal(shown[k].run, row.run_id);
    assert.equal(cells.robot, row.robot);
    assert.equal(cells.architecture, row.architecture);
    assert.equal(cells.mode, row.mode);
    for (const key of ['total_mean_power_w', 'energy_j', 'total_mean_abs_current_a', 'cost']) {
      assert.equal(cells[key], formatNumber(row[key], 4), `${row.robot} ${key}`);
      // And the text reads back to the API value at the shown precision.
      assert.ok(Math.abs(Number(cells[key]) - row[key]) <= Math.abs(row[key]) * 1e-3, `${key}: ${cells[key]} vs ${row[key]}`);
    }
    assert.equal(cells.reduction_pct, k === 0 ? 'baseline' : formatReduction(row.reduction_pct, 1));
  });
  // The Mecanum robot needs less power than the omni one on the square (paper C Table 7).
  assert.ok(comparison.rows[1].reduction_pct > 0, JSON.stringify(comparison.rows));
  // The overlay plot has one series per run.
  const legend = await page.locator('#plot-power-overlay .u-legend .u-series').count();
  assert.equal(legend, comparison.rows.length + 1, 'x and one entry per run');
  await screenshot(page, 'comparison');
  // No 404 is allowed: every figure the page shows exists.
  page.assertNoErrors();
});

test('an invalid field shows the API message next to that field, for runs and comparisons', async () => {
  const page = await newPage(browser.context);
  await openPage(page, server.base, '#/new');
  await page.getByLabel('Edited below').check();
  const mass = page.locator('input[data-path="robot.mass_kg"]');
  await mass.fill('-1');
  // The JSON view shows the same edit, and coming back keeps it.
  await page.getByRole('tab', { name: 'JSON' }).click();
  const robotJson = JSON.parse(await page.locator('textarea[data-doc="robot"]').inputValue());
  assert.equal(robotJson.mass_kg, -1);
  await page.getByRole('tab', { name: 'Form' }).click();
  assert.equal(await mass.inputValue(), '-1');

  async function submitAndCheck(route, path, buttonName) {
    const requested = page.waitForRequest((r) => r.url().endsWith(route) && r.method() === 'POST');
    await page.getByRole('button', { name: buttonName }).click();
    const body = JSON.parse((await requested).postData());
    const direct = await api(server.base, 'POST', route, body);
    assert.equal(direct.status, 422, direct.text);
    return { body, direct };
  }

  // A single run: robot.mass_kg.
  {
    const { direct } = await submitAndCheck('/api/runs', 'robot.mass_kg', 'Launch the run');
    const expected = direct.json.error.details.errors.find((e) => e.path === 'robot.mass_kg');
    assert.ok(expected, direct.text);
    const error = page.locator('.field-error[data-path="robot.mass_kg"]');
    await error.waitFor();
    // The API's message, with the field's label as its subject (issue 15: plain words).
    assert.equal(await error.textContent(), `mass ${expected.message}`);
    assert.equal(await mass.getAttribute('aria-invalid'), 'true');
    assert.equal(await mass.getAttribute('aria-describedby'), await error.getAttribute('id'));
    // It sits right after the field that holds the input.
    const nextToIt = await mass.evaluate((input) => input.closest('.field').nextElementSibling?.classList.contains('field-error'));
    assert.equal(nextToIt, true);
    assert.equal(await page.locator('.field-error').count(), 1);
  }

  // A comparison with the edited robot: a zero wheel radius comes back as
  // robots[2].layout.wheel_radius_m and lands on the edited robot's field.
  await mass.fill('23');
  await page.getByLabel('Comparison (one path, several robots and modes)').check();
  const radius = page.locator('input[data-path="robot.layout.wheel_radius_m"]');
  await radius.fill('0');
  {
    const { body, direct } = await submitAndCheck('/api/comparisons', 'robot.layout.wheel_radius_m', 'Launch the comparison');
    const edited = body.robots.findIndex((r) => typeof r === 'object');
    assert.equal(edited, 2, JSON.stringify(body.robots.map((r) => (typeof r === 'string' ? r : 'object'))));
    const expected = direct.json.error.details.errors.find((e) => e.path === `robots[${edited}].layout.wheel_radius_m`);
    assert.ok(expected, direct.text);
    const error = page.locator('.field-error').first();
    await error.waitFor();
    assert.equal(await error.textContent(), `wheel radius ${expected.message}`);
    assert.equal(await radius.getAttribute('aria-invalid'), 'true');
    assert.equal(await radius.getAttribute('aria-describedby'), await error.getAttribute('id'));
    assert.equal(await radius.evaluate((input) => input.closest('.field').nextElementSibling?.id), await error.getAttribute('id'));
  }
  await screenshot(page, 'new-run-error');
  page.assertNoErrors([/status of 422/]); // the two rejected POSTs are the point of this test
});

test('a run page shows the API summary, draws the plots and zooms with a windowed request', async () => {
  const { json: created } = await api(server.base, 'POST', '/api/runs', { scenario: MECANUM, label: 'e2e run page' });
  const run = await waitFor(server.base, `/api/runs/${created.id}`, (r) => r.status === 'done');
  const page = await newPage(browser.context);
  const started = Date.now();
  await openPage(page, server.base, `#/runs/${created.id}`);
  await page.locator('#plot-torques canvas').first().waitFor();
  const renderMs = Date.now() - started;
  assert.equal(await page.locator('#run-status-badge').textContent(), 'done');
  for (const plot of ['plot-currents', 'plot-power', 'plot-energy', 'plot-wheel-speeds', 'plot-torques']) {
    assert.ok(await page.locator(`#${plot} canvas`).count() > 0, `${plot} has a canvas`);
  }

  const table = await page.locator('#summary-table tr[data-motor]').evaluateAll((trs) => trs.map((tr) => ({
    motor: tr.dataset.motor,
    cells: Object.fromEntries([...tr.querySelectorAll('td[data-col]')].map((td) => [td.dataset.col, td.textContent])),
  })));
  const s = run.summary;
  assert.equal(table.length, s.motors.length + 1);
  const keys = ['mean_abs_current_a', 'rms_current_a', 'peak_current_a', 'charge_as', 'revolutions', 'mean_power_w', 'energy_j'];
  s.motors.forEach((m, k) => {
    assert.equal(table[k].motor, m.motor);
    for (const key of keys) assert.equal(table[k].cells[key], formatNumber(m[key], 4), `${m.motor} ${key}`);
  });
  const total = table[s.motors.length];
  for (const key of ['mean_abs_current_a', 'charge_as', 'mean_power_w', 'energy_j']) assert.equal(total.cells[key], formatNumber(s.total[key], 4), `total ${key}`);
  // The energy curve integrates the full-resolution power: its end equals the summary's energy.
  const note = await page.locator('#energy-note').textContent();
  const [browserEnergy, summaryEnergy] = [...note.matchAll(/([\d.]+)\u00a0J/g)].map((m) => Number(m[1]));
  assert.ok(Math.abs(browserEnergy - s.total.energy_j) <= s.total.energy_j * 1e-3, note);
  assert.equal(summaryEnergy, Number(formatNumber(s.total.energy_j, 4)));
  assert.match(await page.locator('#run-options dd[data-option="Scenario"]').textContent(), new RegExp(MECANUM));

  // Zoom in on the currents: a windowed request, and a timing in window.omnisimPerf.
  const windowed = page.waitForRequest((r) => r.url().includes(`/api/runs/${created.id}/series`) && r.url().includes('from_s=') && r.url().includes('to_s='));
  await page.locator('#plot-currents').getByRole('button', { name: 'Zoom in' }).click();
  const request = await windowed;
  const query = new URL(request.url()).searchParams;
  assert.ok(Number(query.get('to_s')) > Number(query.get('from_s')));
  assert.ok(Number(query.get('max_points')) >= 200);
  await page.waitForFunction(() => (window.omnisimPerf || []).some((e) => e.what === 'zoom' && e.plot === 'Motor currents'));
  const zoom = await page.evaluate(() => window.omnisimPerf.filter((e) => e.what === 'zoom' && e.plot === 'Motor currents').pop());
  const from = Number(await page.locator('#plot-currents').getAttribute('data-from'));
  const to = Number(await page.locator('#plot-currents').getAttribute('data-to'));
  assert.ok(to - from < s.duration_s * 0.6, `zoomed to [${from}, ${to}] of ${s.duration_s} s`);
  recordPerf('run_page', { samples: run.result?.samples, open_to_last_plot_ms: renderMs, zoom_fetch_ms: zoom.fetch_ms, zoom_redraw_ms: zoom.redraw_ms, zoom_total_ms: zoom.total_ms, zoom_points: zoom.points });
  await screenshot(page, 'run');
  page.assertNoErrors();
});

test('an unknown run and an unknown comparison show an error state', async () => {
  const page = await newPage(browser.context);
  await openPage(page, server.base, '#/runs/no-such-run');
  await page.getByRole('alert').filter({ hasText: 'There is no run no-such-run' }).waitFor();
  await openPage(page, server.base, '#/comparisons/no-such-comparison');
  await page.getByRole('alert').filter({ hasText: 'There is no comparison no-such-comparison' }).waitFor();
  page.assertNoErrors([/status of 404/]); // the two 404 answers are what is under test
});

test('a running run updates live to its summary, and a cancelled run says so', async () => {
  // 1 M samples (100 kHz on the 10 s square): long enough to be seen running.
  const { json: long } = await api(server.base, 'POST', '/api/runs', { scenario: OMNI, sample_hz: 100_000, label: 'e2e live' });
  const page = await newPage(browser.context);
  await openPage(page, server.base, `#/runs/${long.id}`);
  const status = await page.locator('#run-status-badge').textContent();
  if (status !== 'done') {
    // Seen while queued or running: a live bar, then the summary when the stream says done.
    assert.ok(['queued', 'running'].includes(status), status);
    assert.equal(await page.locator('#run-status [role="progressbar"]').count(), 1);
  }
  // A few seconds in a debug build; up to a minute and more with the machine's two cores
  // busy with other builds.
  await page.locator('#summary-table').waitFor({ timeout: 120_000 });
  await page.locator('#plot-energy canvas').first().waitFor({ timeout: 120_000 });
  assert.equal(await page.locator('#run-status-badge').textContent(), 'done');
  const { json: run } = await api(server.base, 'GET', `/api/runs/${long.id}`);
  assert.equal(await page.locator('#summary-table tr[data-motor="M1"] td[data-col="energy_j"]').textContent(), formatNumber(run.summary.motors[0].energy_j, 4));
  // A million samples: the energy curve is still integrated over every one (on the
  // server), and ends at the summary's energy.
  const longNote = await page.locator('#energy-note').textContent();
  assert.match(longNote, /over all 1,000,001 samples/);
  const [curveEnd, summaryEnd] = [...longNote.matchAll(/([\d.,]+)\u00a0J/g)].map((m) => m[1]);
  assert.equal(curveEnd, summaryEnd, longNote);
  assert.equal(summaryEnd, formatNumber(run.summary.total.energy_j, 4));
  recordPerf('run_page_live', { samples: run.result?.samples, seen_status: status });

  // A dynamic run of 300 s of driving and holding (tens of seconds to integrate here),
  // cancelled from its page: the model stops at its next sample and the page says so.
  const trajectory = {
    mode: 'omni', limits: { v_max_m_s: 0.5, a_max_m_s2: 1.0 },
    segments: [{ type: 'line', dx_m: 0.5, dy_m: 0.0 }, { type: 'hold', duration_s: 300.0 }],
  };
  const { json: doomed } = await api(server.base, 'POST', '/api/runs', { scenario: OMNI, trajectory, model: 'dynamic' });
  await openPage(page, server.base, `#/runs/${doomed.id}`);
  await waitFor(server.base, `/api/runs/${doomed.id}`, (r) => r.status === 'running' && r.progress > 0);
  const cancelButton = page.getByRole('button', { name: 'Cancel the run' });
  await cancelButton.click();
  await page.getByRole('alert').filter({ hasText: 'The run was cancelled' }).waitFor();
  assert.equal(await page.locator('#run-status-badge').textContent(), 'cancelled');
  assert.equal(await cancelButton.count(), 0, 'no cancel button once the run is final');
  assert.equal(await page.locator('#summary-table').count(), 0);
  const { json: cancelled } = await api(server.base, 'GET', `/api/runs/${doomed.id}`);
  assert.equal(cancelled.status, 'cancelled');
  // Its worker is free again at once, not when the integration would have ended.
  await waitFor(server.base, '/api/health', (hl) => hl.queue.running === 0, 10_000);
  page.assertNoErrors();
});

test('a two-motor dynamic run page names its motors, plots four wheel speeds and shows both energies', async () => {
  const { json: created } = await api(server.base, 'POST', '/api/runs',
    { scenario: 'example-skid2-field-square', model: 'dynamic', sample_hz: 200, label: 'e2e two motors' });
  const run = await waitFor(server.base, `/api/runs/${created.id}`, (r) => r.status === 'done');
  const page = await newPage(browser.context);
  await openPage(page, server.base, `#/runs/${created.id}`);
  await page.locator('#plot-torques canvas').first().waitFor();
  const rows = await page.locator('#summary-table tbody tr[data-motor] th').allTextContents();
  assert.deepEqual(rows, ['left (M1)', 'right (M2)']);
  assert.equal(run.summary.motors.length, 2);
  assert.equal(run.result.wheels, 4);
  // Wheel speeds are per wheel (w1..w4), currents per motor (i1, i2).
  const legend = async (id) => page.locator(`#${id}`).evaluate((el) => el.textContent);
  const wheels = await legend('plot-wheel-speeds');
  for (const w of ['w1', 'w4']) assert.ok(wheels.includes(w), wheels);
  const currents = await legend('plot-currents');
  assert.ok(currents.includes('left (M1)') && !currents.includes('M3'), currents);
  // Both energies, named apart: ∫U Σ|I| dt and the signed bus energy.
  const cards = await page.locator('#summary-cards').textContent();
  assert.ok(cards.includes('Energy U·∫Σ|I| dt') && cards.includes('Bus energy (signed)'), cards);
  assert.ok(run.summary.supply.bus_energy_j < run.summary.total.energy_j);
  // Powers too: the estimate U·Σ|I| and the real bus input power, each with its own value.
  const card = async (label) => page.locator('#summary-cards .card', { has: page.locator('.label', { hasText: label }) }).locator('.value').textContent();
  const estimate = await card('Mean power U·Σ mean|I|');
  const bus = await card('Mean input power (bus)');
  assert.ok(parseFloat(estimate) > 0 && parseFloat(bus) > 0, `${estimate} / ${bus}`);
  assert.ok(Math.abs(parseFloat(bus) - run.summary.supply.mean_input_power_w) <= 0.01 * Math.abs(run.summary.supply.mean_input_power_w) + 0.01, `${bus} vs ${run.summary.supply.mean_input_power_w}`);
  assert.notEqual(estimate, bus, 'the estimate and the bus power are not the same figure');
  page.assertNoErrors();
});

// Issue 26: a run starts from a catalogue robot; the form lists where each value comes
// from and draws its driven and passive wheels and its centre of mass before launching.
test('a run starts from a catalogue robot, its sources listed and its casters drawn', async () => {
  const page = await newPage(browser.context);
  await openPage(page, server.base, '#/new?scenario=paperB-differential-square');
  await page.getByLabel('Edited below').check();
  const { json: entry } = await api(server.base, 'GET', '/api/robots/turtlebot3-burger');
  await page.locator('#catalogue-robot').selectOption('turtlebot3-burger');
  await page.locator('#catalogue-sources').waitFor();
  assert.equal(await page.locator('#catalogue-sources tbody tr').count(), entry.sources.length);
  const drawing = page.locator('#edited-robot-drawing svg');
  assert.equal(await drawing.locator('g.wheel.passive').count(), 1);
  assert.equal(await drawing.locator('g.wheel:not(.passive)').count(), 2);
  assert.equal(await drawing.locator('g.com').count(), 1);
  assert.equal(await page.locator('input[data-path="robot.mass_kg"]').inputValue(), String(entry.robot.mass_kg));
  await screenshot(page, 'new-run-catalogue-robot');
  const answered = page.waitForResponse((r) => r.url().endsWith('/api/runs') && r.request().method() === 'POST');
  await page.getByRole('button', { name: 'Launch the run' }).click();
  const response = await answered;
  const body = JSON.parse(response.request().postData());
  assert.equal(body.robot.name, entry.robot.name);
  assert.equal(response.status(), 202, await response.text());
  const { id } = await response.json();
  // The page follows the run it launched.
  await page.locator(`#launch-progress li[data-run-id="${id}"]`).waitFor();
  const run = await waitFor(server.base, `/api/runs/${id}`, (r) => ['done', 'failed'].includes(r.status), 60_000);
  assert.equal(run.status, 'done', JSON.stringify(run.error));
  assert.equal(run.summary.motors.length, 2);
  page.assertNoErrors();
});
