// Issue 27 item 5: the energy-optimal plans page. Two robots on one path: each one's least
// energy, time, T* and the trapezoid as the API answers them, the saving in words, the
// fronts of both on one plot and their speed profiles.
import assert from 'node:assert/strict';
import { after, before, test } from 'node:test';
import { readFile } from 'node:fs/promises';
import { api, launchBrowser, newPage, openPage, screenshot, startServer, waitFor, waitReady } from '../harness.mjs';
import { formatNumber } from '../../../web/lib/format.js';
import { frontsWithTStar, interpolate, markIndices, pairData, profileCsv, unionGrid } from '../../../web/lib/plans.js';
import { frontData, savingText } from '../../../web/pages/plans.js';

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

test('two robots planned on one path: the API\'s figures, the saving in words, both fronts and T*s', async () => {
  const page = await newPage(browser.context);
  await openPage(page, server.base, '#/plans');
  assert.equal(await page.getByRole('navigation').locator('[aria-current="page"]').textContent(), 'Plans');
  await page.locator('#plan-path').selectOption('paperC-omni-square');
  await page.locator('#plan-time').fill('12');
  await page.locator('#plan-front-points').fill('6');
  for (const box of await page.locator('input[name="robots"]').all()) {
    const value = await box.getAttribute('value');
    if (['paperC-omni-square', 'paperC-mecanum-square'].includes(value)) await box.check();
    else await box.uncheck();
  }
  await page.locator('#plan-launch').click();
  await page.locator('#plan-table tbody tr').nth(1).waitFor({ timeout: 60_000 });
  await page.locator('#plan-front-plot canvas').first().waitFor();
  await page.locator('#plan-speed-plot canvas').first().waitFor();
  await waitReady(page);
  const { json: scenario } = await api(server.base, 'GET', '/api/scenarios/paperC-omni-square');
  for (const robot of ['paperC-omni-square', 'paperC-mecanum-square']) {
    const { status, json: plan } = await api(server.base, 'POST', '/api/plans/energy',
      { scenario: robot, path: scenario.trajectory, time_s: 12, front: { points: 6 }, sample_hz: 200, dynamic_check: false });
    assert.equal(status, 201);
    const row = page.locator(`#plan-table tr[data-robot="${robot}"]`);
    assert.equal(await row.locator('[data-col="energy_j"]').textContent(), formatNumber(plan.energy_j, 4));
    assert.equal(await row.locator('[data-col="t_star_s"]').textContent(), formatNumber(plan.t_star_s, 4));
    assert.equal(await row.locator('[data-col="baseline"]').textContent(), formatNumber(plan.baseline.energy_j, 4));
    assert.equal(await row.locator('[data-col="saving"]').textContent(), savingText(plan));
    assert.match(savingText(plan), /less energy than the trapezoid at the same 12 s|as much energy/);
    assert.ok(plan.energy_j <= plan.baseline.energy_j * (1 + 1e-6));
  }
  // Both fronts on one plot, every point of each drawn.
  const drawn = await page.evaluate(() => {
    const u = document.getElementById('plan-front').uplot;
    return u.series.slice(1).map((s, k) => ({
      points: u.data[k + 1].filter((y) => y != null).length,
      undrawn: u.data[k + 1].map((y, i) => (y != null && (i < s.idxs[0] || i > s.idxs[1]) ? 1 : 0)).reduce((a, b) => a + b, 0),
    }));
  });
  // Both fronts, then each robot's T* as a point of its own.
  assert.deepEqual(drawn.map((d) => d.points), [6, 6, 1, 1]);
  assert.deepEqual(drawn.map((d) => d.undrawn), [0, 0, 0, 0]);
  const tstar = await page.locator('#plan-tstar').textContent();
  assert.match(tstar, /paperC-omni-square: T\* = [\d.]+ s/);
  assert.match(tstar, /paperC-mecanum-square: T\* = [\d.]+ s/);
  await screenshot(page, 'plans');
  page.assertNoErrors();
});

test('the page helpers: the saving in words and fronts on one x', () => {
  assert.equal(savingText({ saving_pct: 12.04, time_s: 9.6 }), `${formatNumber(12.04, 2)} % less energy than the trapezoid at the same ${formatNumber(9.6, 3)} s`);
  assert.match(savingText({ saving_pct: 12.04, time_s: 9.6 }), /^12 % less energy than the trapezoid at the same 9\.6 s$/);
  assert.match(savingText({ saving_pct: -3, time_s: 11 }), /^3 % more energy/);
  assert.match(savingText({ saving_pct: 0, time_s: 10 }), /^as much energy/);
  const d = frontData([{ front: [{ time_s: 2, energy_j: 5 }, { time_s: 1, energy_j: 6 }] }, { front: [{ time_s: 1.5, energy_j: 4 }] }]);
  assert.deepEqual(d.x, [1, 1.5, 2]);
  assert.deepEqual(d.ys, [[6, null, 5], [null, 4, null]]);
});

/** Two robots planned on paper C's square through the API, as the form would. */
async function planBoth(base, time_s = 12) {
  const { json: scenario } = await api(base, 'GET', '/api/scenarios/paperC-omni-square');
  const plans = {};
  for (const robot of ['paperC-omni-square', 'paperC-mecanum-square']) {
    const { status, json, text } = await api(base, 'POST', '/api/plans/energy',
      { scenario: robot, path: scenario.trajectory, time_s, front: { points: 5 }, sample_hz: 200, dynamic_check: false });
    assert.equal(status, 201, text);
    plans[robot] = json;
  }
  return plans;
}

test('a stored plan\'s page: speed against the trapezoid, the path with the heading, per-motor current and power, every robot\'s front, CSV and simulate', async () => {
  const plans = await planBoth(server.base);
  const plan = plans['paperC-mecanum-square'];
  const other = plans['paperC-omni-square'];
  const page = await newPage(browser.context);
  await openPage(page, server.base, `#/plans/${plan.id}`);
  assert.equal(await page.getByRole('navigation').locator('[aria-current="page"]').textContent(), 'Plans');
  await page.locator('#plan-fronts canvas').first().waitFor();
  assert.equal(await page.locator('#plan-saving').textContent(), `${savingText(plan)}.`);
  assert.match(await page.locator('#plan-saving').textContent(), /less energy than the trapezoid at the same 12 s\.$/);
  assert.equal(await page.locator('#plan-figures [data-col="energy_j"]').textContent(), `${formatNumber(plan.energy_j, 4)} J`);
  assert.equal(await page.locator('#plan-figures [data-col="baseline"]').textContent(), `${formatNumber(plan.baseline.energy_j, 4)} J`);
  assert.equal(await page.locator('#plan-figures [data-col="t_star_s"]').textContent(), `${formatNumber(plan.t_star_s, 4)} s`);
  assert.equal(await page.locator('#plan-robot').textContent(), plan.robot.name);
  // The heading decision: on paper C's 1 m sides holding the heading beats facing each side.
  assert.deepEqual(plan.heading.modes, ['omni', 'omni', 'omni', 'omni']);
  assert.match(await page.locator('#plan-figures [data-col="heading"]').textContent(), /^0: held, 1: held, 2: held, 3: held \(the path's\); \d+ tried$/);

  const drawn = (id) => page.evaluate((el) => {
    const u = document.getElementById(el).uplot;
    return { labels: u.series.slice(1).map((s) => s.label), data: u.data };
  }, id);
  // Speed: the optimum and the trapezoid, each the API's profile on the common grid.
  const speed = await drawn('plan-speed-vs-trapezoid');
  assert.deepEqual(speed.labels, ['optimal', 'trapezoid (section 6)']);
  const expected = pairData(plan.profiles, (p) => [p.speed_m_s]);
  assert.deepEqual(speed.data[0], expected.x);
  assert.deepEqual(speed.data.slice(1), expected.ys);
  // The trapezoid is the section-6 one (the fastest, cruising at v_max = 0.5 m/s) slowed to
  // the plan's time: it cruises at 0.5 · T_fastest / T; the optimum never exceeds v_max.
  const peak = (ys) => Math.max(...ys.filter((y) => y != null));
  const cruise = (0.5 * plan.fastest_s) / plan.time_s;
  assert.ok(Math.abs(peak(speed.data[2]) - cruise) < 1e-6, `trapezoid peak ${peak(speed.data[2])} vs ${cruise}`);
  assert.ok(peak(speed.data[1]) <= 0.5 + 1e-9);
  assert.notDeepEqual(speed.data[1], speed.data[2], 'the two profiles differ');
  // Current and power: every motor on both profiles.
  for (const [id, what, col] of [['plan-current', 'current', 'current_a'], ['plan-power', 'power', 'power_w']]) {
    const d = await drawn(id);
    const motors = plan.profiles.motors;
    assert.deepEqual(d.labels, [...motors.map((m) => `${m} ${what} optimal`), ...motors.map((m) => `${m} ${what} trapezoid`)]);
    assert.deepEqual(d.data.slice(1), pairData(plan.profiles, (p) => p[col]).ys);
  }
  // The path from above: the heading arrows point along θ of the plan at their instants.
  const arrows = await page.locator('#plan-path-figure line.heading').evaluateAll((ls) => ls.map((l) => ({
    t: Number(l.dataset.t), theta: Number(l.dataset.theta),
    dir: Math.atan2(-(Number(l.getAttribute('y2')) - Number(l.getAttribute('y1'))), Number(l.getAttribute('x2')) - Number(l.getAttribute('x1'))),
  })));
  assert.ok(arrows.length >= 8, `${arrows.length} heading arrows`);
  const p = plan.profiles.plan;
  for (const a of arrows) {
    const i = p.t_s.indexOf(a.t);
    assert.ok(i >= 0, `an arrow at t = ${a.t} s, not a sample`);
    assert.equal(a.theta, p.theta_rad[i]);
    assert.ok(Math.abs(Math.atan2(Math.sin(a.dir - a.theta), Math.cos(a.dir - a.theta))) < 1e-6, `arrow ${a.dir} vs θ ${a.theta}`);
  }
  assert.equal(await page.locator('#plan-path-figure polyline.plan-track').count(), 1);
  assert.equal(await page.locator('#plan-path-figure polyline.baseline-track').count(), 1);
  // Every robot planned on this path: both fronts, each T* a point at its T*.
  const fronts = await drawn('plan-fronts');
  const names = [plan.robot.name, other.robot.name];
  assert.deepEqual(fronts.labels, [...names, ...names.map((n) => `${n} T*`)]);
  for (const [k, q] of [[0, plan], [1, other]]) {
    assert.equal(fronts.data[k + 1].filter((y) => y != null).length, q.front.length);
    const marks = fronts.data[k + 3].map((y, i) => (y == null ? null : fronts.data[0][i])).filter((x) => x != null);
    assert.deepEqual(marks, [q.t_star_s]);
  }
  const tstar = await page.locator('#plan-fronts-tstar').textContent();
  for (const q of [plan, other]) assert.ok(tstar.includes(`${q.robot.name}: T* = ${formatNumber(q.t_star_s, 4)} s`), tstar);
  // No sideways scroll on a phone or a wide screen.
  for (const width of [390, 1440]) {
    await page.setViewportSize({ width, height: 900 });
    await page.waitForTimeout(200);
    const { scroll, inner } = await page.evaluate(() => ({ scroll: document.scrollingElement.scrollWidth, inner: innerWidth }));
    assert.ok(scroll <= inner, `plan page at ${width} px: scrollWidth ${scroll} > ${inner}`);
    await screenshot(page, `plan-${width}`);
  }
  // The profile as CSV: one line per commanded sample.
  const download = page.waitForEvent('download');
  await page.locator('#plan-csv').click();
  const file = await download;
  const csv = await readFile(await file.path(), 'utf8');
  assert.equal(csv, profileCsv(plan.trajectory));
  const lines = csv.trim().split('\n');
  assert.equal(lines[0], 't_s,vx_m_s,vy_m_s,omega_rad_s');
  assert.equal(lines.length, plan.trajectory.commanded.length + 1);
  // "Simulate this profile": a run of the profile as it is, opened on its page.
  await page.locator('#plan-simulate').click();
  await page.waitForFunction(() => /^#\/runs\/[^/]+$/.test(location.hash));
  const runId = await page.evaluate(() => location.hash.split('/')[2]);
  const run = await waitFor(server.base, `/api/runs/${runId}`, (r) => ['done', 'failed', 'cancelled'].includes(r.status));
  assert.equal(run.status, 'done', JSON.stringify(run.error));
  // The same quasi-static run the plan was evaluated with: its U·Σ|I| is the plan's
  // papers' estimate.
  const e = run.summary.total.energy_j;
  assert.ok(Math.abs(e - plan.papers_estimate_j) <= 1e-3 * plan.papers_estimate_j, `run ${e} J vs plan ${plan.papers_estimate_j} J`);
  page.assertNoErrors();
});

test('#/plans lists the stored plans, each a link to its page', async () => {
  const { json: list } = await api(server.base, 'GET', '/api/plans/energy?limit=100');
  assert.ok(list.items.length >= 2);
  const page = await newPage(browser.context);
  await openPage(page, server.base, '#/plans');
  await page.locator('#plan-list-table tbody tr').first().waitFor();
  const ids = await page.locator('#plan-list-table tbody tr').evaluateAll((rows) => rows.map((r) => r.dataset.id));
  assert.deepEqual(ids, list.items.map((i) => i.id));
  const first = list.items[0];
  await page.locator(`#plan-list-table tr[data-id="${first.id}"] a`).click();
  await page.waitForFunction((id) => location.hash === `#/plans/${id}`, first.id);
  await waitReady(page);
  await page.locator('#plan-saving').waitFor();
  for (const width of [390, 1440]) {
    await page.setViewportSize({ width, height: 900 });
    await openPage(page, server.base, '#/plans');
    await page.locator('#plan-list-table').waitFor();
    const { scroll, inner } = await page.evaluate(() => ({ scroll: document.scrollingElement.scrollWidth, inner: innerWidth }));
    assert.ok(scroll <= inner, `#/plans at ${width} px: scrollWidth ${scroll} > ${inner}`);
  }
  page.assertNoErrors();
});

test('a running plan\'s page follows its progress and cancels it', async () => {
  const { status, json } = await api(server.base, 'POST', '/api/plans/energy?wait=false',
    { scenario: 'paperC-omni-square', front: { points: 200 }, sample_hz: 1000 });
  assert.equal(status, 202);
  const page = await newPage(browser.context);
  await openPage(page, server.base, `#/plans/${json.id}`);
  await page.locator('#plan-progress-text').waitFor();
  await page.waitForFunction(() => /running: \d+ %/.test(document.getElementById('plan-progress-text')?.textContent || ''), null, { timeout: 30_000 });
  await page.locator('#plan-cancel').click();
  await page.getByText('The plan was cancelled').waitFor({ timeout: 10_000 });
  const { json: view } = await api(server.base, 'GET', `/api/plans/energy/${json.id}`);
  assert.equal(view.status, 'cancelled');
  // An unknown plan says so.
  await openPage(page, server.base, '#/plans/nope');
  await page.getByText('There is no energy plan nope.').waitFor();
  page.assertNoErrors([/404/]);
});

test('the plan helpers: grids, interpolation, fronts with T*, CSV, evenly spaced marks', () => {
  assert.deepEqual(unionGrid([0, 1, 2], [0, 0.5, 2]), [0, 0.5, 1, 2]);
  assert.equal(interpolate([0, 1], [0, 10], 0.25), 2.5);
  assert.equal(interpolate([0, 1], [0, 10], 5), 10);
  const d = pairData({ plan: { t_s: [0, 1], v: [0, 2] }, baseline: { t_s: [0, 0.5, 1], v: [0, 1, 0] } }, (p) => [p.v]);
  assert.deepEqual(d.x, [0, 0.5, 1]);
  assert.deepEqual(d.ys, [[0, 1, 2], [0, 1, 0]]);
  const f = frontsWithTStar([{ t_star_s: 3, front: [{ time_s: 1, energy_j: 9 }, { time_s: 3, energy_j: 5 }] }]);
  assert.deepEqual(f.x, [1, 3, 3]);
  assert.deepEqual(f.ys, [[9, 5, null], [null, null, 5]]);
  assert.equal(profileCsv({ commanded: [{ t_s: 0, vx_m_s: 0 }, { t_s: 0.1, vx_m_s: 0.2, vy_m_s: 0, omega_rad_s: 0 }] }), 't_s,vx_m_s,vy_m_s,omega_rad_s\n0,0,0,0\n0.1,0.2,0,0\n');
  assert.deepEqual(markIndices([0, 1, 2, 3, 4], 3), [0, 2, 4]);
});
