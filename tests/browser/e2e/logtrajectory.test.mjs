// "Simulate this log" with every trajectory source the API has (issues 26 item 4, 29 item
// 3): a Husky-shaped log (velL/velR in m/s, no units row) runs the catalogue Husky from
// its wheel speeds with the unit stated in the form (no gear-ratio trick), a log's per-motor
// rpm at the motor goes through the gear ratio, a log's odometry is offered as a source,
// and a validation of a long log against a short run says how much it compared.
import assert from 'node:assert/strict';
import { after, before, test } from 'node:test';
import { api, launchBrowser, newPage, openPage, screenshot, startServer, waitFor } from '../harness.mjs';
import { formatNumber } from '../../../web/lib/format.js';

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

async function upload(name, csv) {
  const response = await fetch(`${server.base}/api/experiments?name=${encodeURIComponent(name)}`, {
    method: 'POST', headers: { 'Content-Type': 'text/csv' }, body: csv,
  });
  const body = await response.json();
  assert.equal(response.status, 201, JSON.stringify(body));
  return body;
}

/** Submits the form, returns the posted run request and the run once finished. */
async function simulate(page) {
  const answered = page.waitForResponse((r) => r.url().endsWith('/api/runs') && r.request().method() === 'POST');
  await page.locator('#simulate-log').click();
  const response = await answered;
  const body = JSON.parse(response.request().postData());
  assert.equal(response.status(), 202, await response.text());
  const { id } = await response.json();
  await page.locator(`#simulate-log-started[data-run-id="${id}"]`).waitFor();
  const run = await waitFor(server.base, `/api/runs/${id}`, (r) => ['done', 'failed'].includes(r.status), 60_000);
  assert.equal(run.status, 'done', JSON.stringify(run.error));
  return { body, run };
}

const middle = (run) => {
  const c = run.request.trajectory.commanded;
  return c[Math.floor(c.length / 2)];
};

test('a Husky log with velL/velR in m/s simulates the catalogue Husky from its wheel speeds', async () => {
  let csv = 'time,curL,curR,velL,velR\n';
  const [vLeft, vRight] = [0.4, 0.6];
  for (let k = 0; k <= 200; k++) csv += `${(k * 0.05).toFixed(2)},3.1,3.4,${vLeft},${vRight}\n`;
  const e = await upload('husky.csv', csv);
  assert.deepEqual(e.kept_columns, ['velL', 'velR']);
  const { json: husky } = await api(server.base, 'GET', '/api/robots/clearpath-husky');

  const page = await newPage(browser.context);
  await openPage(page, server.base, `#/experiments?id=${e.id}`);
  const form = page.locator('#simulate-log-form');
  await form.waitFor();
  // The catalogue robots are offered beside the scenarios' robots.
  const groups = await page.locator('#sim-log-robot optgroup').evaluateAll((gs) => gs.map((g) => g.label));
  assert.equal(groups.length, 2, groups.join(' | '));
  assert.match(groups[0], /Catalogue/);
  await page.locator('#sim-log-robot').selectOption('catalogue:clearpath-husky');
  // No twist in this log: its wheel speeds are the preselected source, one column per
  // motor group of the Husky (left, right), each on its side.
  assert.equal(await page.locator('#sim-log-source').inputValue(), 'motor_speeds');
  const sources = await page.locator('#sim-log-source option').evaluateAll((os) => os.map((o) => o.value));
  assert.deepEqual(sources, ['commanded_twist', 'motor_setpoints', 'motor_speeds'], 'no odometry in this log');
  assert.equal(await page.locator('#sim-log-columns select').count(), 2);
  assert.equal(await page.getByLabel('M1 (left)').inputValue(), 'velL');
  assert.equal(await page.getByLabel('M2 (right)').inputValue(), 'velR');
  assert.match(await page.locator('#sim-log-columns').textContent(), /no unit in the log/);

  // The log does not say its unit: the form asks, next to the unit control.
  await page.locator('#simulate-log').click();
  const error = page.locator('.field-error[data-path="trajectory.speed_unit"]');
  await error.waitFor();
  assert.match(await error.textContent(), /does not say the unit of velL, velR/);
  assert.equal(await page.locator('#sim-log-speed-unit').getAttribute('aria-invalid'), 'true');
  assert.equal(await page.locator('#sim-log-speed-unit').evaluate((el) => el.closest('.field').nextElementSibling?.classList.contains('field-error')), true);

  await page.locator('#sim-log-speed-unit').selectOption('m/s');
  await page.locator('#sim-log-model').selectOption('quasi_static');
  const { body, run } = await simulate(page);
  assert.equal(body.robot, 'clearpath-husky');
  assert.deepEqual(body.trajectory, { from_experiment: e.id, source: 'motor_speeds', columns: { M1: 'velL', M2: 'velR' }, speed_unit: 'm/s' });
  // The differential drive's twist: v = (vL + vR) / 2, ω = (vR − vL) / track.
  const track = 2 * husky.robot.layout.ly_m;
  const mid = middle(run);
  assert.ok(Math.abs(mid.vx_m_s - 0.5) < 1e-9, JSON.stringify(mid));
  assert.ok(Math.abs(mid.omega_rad_s - (vRight - vLeft) / track) < 1e-9, JSON.stringify(mid));
  assert.equal(run.summary.motors.length, 2);
  await screenshot(page, 'simulate-log-husky');
  page.assertNoErrors();
});

test('per-motor rpm at the motor go through the gear ratio; a log with odometry offers it', async () => {
  // A Robotino-like three-wheel log: motor speeds in rpm (header units), odometry twist,
  // and the commanded twist the lab recorded.
  const { json: robotino } = await api(server.base, 'GET', '/api/robots/festo-robotino');
  let csv = 'time,I1,I2,I3,n1 [rpm],n2 [rpm],n3 [rpm],odom_vx [m/s],odom_vy [m/s],odom_omega [rad/s],xsetspeed,ysetspeed,setvel,temp [degC]\n';
  // Pure rotation at 0.5 rad/s: every wheel turns at ω·R/r, the motor G times faster.
  const l = robotino.robot.layout;
  const wheelRate = (0.5 * l.mount_radius_m) / l.wheel_radius_m;
  const gear = 16;
  const motorRpm = (wheelRate * gear * 60) / (2 * Math.PI);
  for (let k = 0; k <= 100; k++) csv += `${(k * 0.05).toFixed(2)},1,1,1,${motorRpm},${motorRpm},${motorRpm},0.01,0,0.49,0,0,0.5,31\n`;
  const e = await upload('robotino.csv', csv);

  const page = await newPage(browser.context);
  await openPage(page, server.base, `#/experiments?id=${e.id}`);
  await page.locator('#sim-log-robot').selectOption('catalogue:festo-robotino');
  const sources = await page.locator('#sim-log-source option').evaluateAll((os) => os.map((o) => o.value));
  assert.deepEqual(sources, ['commanded_twist', 'odometry', 'motor_setpoints', 'motor_speeds']);
  // The commanded twist is preselected, with the lab's own column names.
  assert.equal(await page.locator('#sim-log-source').inputValue(), 'commanded_twist');
  assert.equal(await page.locator('#sim-log-vx').inputValue(), 'xsetspeed');
  assert.equal(await page.locator('#sim-log-omega').inputValue(), 'setvel');

  // Motor speeds in rpm, stated by the log: no unit to choose, at the motor, gear 16.
  await page.locator('#sim-log-source').selectOption('motor_speeds');
  assert.equal(await page.locator('#sim-log-columns select').count(), 3);
  for (const k of [1, 2, 3]) assert.equal(await page.locator(`#sim-log-M${k}`).inputValue(), `n${k} [rpm]`);
  assert.equal(await page.locator('#sim-log-speed-unit').isDisabled(), true);
  assert.match(await page.locator('#sim-log-speed-unit').textContent(), /as the log says \(rpm\)/);
  await page.locator('#sim-log-at').selectOption('motor');
  await page.locator('#sim-log-gear').fill(String(gear));
  await page.locator('#sim-log-model').selectOption('quasi_static');
  const first = await simulate(page);
  assert.deepEqual(first.body.trajectory, { from_experiment: e.id, source: 'motor_speeds', columns: { M1: 'n1 [rpm]', M2: 'n2 [rpm]', M3: 'n3 [rpm]' }, at: 'motor', gear_ratio: gear });
  const mid = middle(first.run);
  assert.ok(Math.abs(mid.omega_rad_s - 0.5) < 1e-6 && Math.abs(mid.vx_m_s) < 1e-6 && Math.abs(mid.vy_m_s) < 1e-6, JSON.stringify(mid));

  // The odometry's twist, as the commanded twist source with the odometry's columns.
  await page.locator('#sim-log-source').selectOption('odometry');
  assert.equal(await page.locator('#sim-log-vx').inputValue(), 'odom_vx [m/s]');
  assert.equal(await page.locator('#sim-log-omega').inputValue(), 'odom_omega [rad/s]');
  const odom = await simulate(page);
  assert.deepEqual(odom.body.trajectory, { from_experiment: e.id, source: 'commanded_twist', columns: { vx: 'odom_vx [m/s]', vy: 'odom_vy [m/s]', omega: 'odom_omega [rad/s]' } });
  const m = middle(odom.run);
  assert.ok(Math.abs(m.vx_m_s - 0.01) < 1e-9 && Math.abs(m.omega_rad_s - 0.49) < 1e-9, JSON.stringify(m));

  // A column that is not a speed: the form says so next to it for a per-motor source,
  // and the API's refusal of it as a twist lands next to that column's control too.
  await page.locator('#sim-log-source').selectOption('motor_setpoints');
  for (const k of [1, 2, 3]) await page.locator(`#sim-log-M${k}`).selectOption('temp [degC]');
  await page.locator('#sim-log-gear').fill('0');
  await page.locator('#simulate-log').click();
  await page.locator('.field-error[data-path="trajectory.columns.M1"]').waitFor();
  assert.match(await page.locator('.field-error[data-path="trajectory.columns.M1"]').textContent(), /temp \[degC\] is in degC, not a speed/i);
  assert.match(await page.locator('.field-error[data-path="trajectory.gear_ratio"]').textContent(), /gear ratio/);
  await page.locator('#sim-log-source').selectOption('commanded_twist');
  await page.locator('#sim-log-vx').selectOption('temp [degC]');
  const refused = page.waitForResponse((r) => r.url().endsWith('/api/runs') && r.request().method() === 'POST');
  await page.locator('#simulate-log').click();
  const answer = await refused;
  assert.equal(answer.status(), 422);
  const { error } = await answer.json();
  assert.equal(error.details.path, 'trajectory.columns.vx');
  const shown = page.locator('.field-error[data-path="trajectory.columns.vx"]');
  await shown.waitFor();
  assert.equal(await page.locator('#sim-log-vx').getAttribute('aria-invalid'), 'true');
  assert.equal(await page.locator('#sim-log-vx').evaluate((el) => el.closest('.field').nextElementSibling?.classList.contains('field-error')), true);
  page.assertNoErrors([/status of 422/]);
});

test('a validation of a 256 s log against a short run says "overlap X s of 256 s" and warns', async () => {
  let csv = 't,I1,I2,I3,I4\n';
  for (let k = 0; k <= 2560; k++) {
    const t = k * 0.1;
    const i = (1 + 0.3 * Math.sin(t)).toFixed(4);
    csv += `${t.toFixed(1)},${i},${i},${i},${i}\n`;
  }
  const e = await upload('long.csv', csv);
  assert.equal(e.duration_s, 256);
  const { json: created } = await api(server.base, 'POST', '/api/runs', { scenario: 'paperC-omni-square', label: 'e2e overlap' });
  const run = await waitFor(server.base, `/api/runs/${created.id}`, (r) => r.status === 'done');
  const { status, json: v } = await api(server.base, 'POST', '/api/validations', { run_id: created.id, experiment_id: e.id });
  assert.equal(status, 201, JSON.stringify(v));
  assert.ok(v.overlap_s < 0.8 * 256);

  const page = await newPage(browser.context);
  await openPage(page, server.base, `#/validations/${v.id}`);
  const card = page.locator('#validation-facts .card[data-key="overlap_s"] .value');
  await card.waitFor();
  const text = await card.textContent();
  const m = /^([\d.]+) s of 256 s$/.exec(text);
  assert.ok(m, text);
  assert.ok(Math.abs(Number(m[1]) - v.overlap_s) < 0.01 * v.overlap_s + 0.01, `${text} vs ${v.overlap_s}`);
  assert.ok(v.overlap_s <= run.summary.duration_s + 1e-9);
  const warning = page.locator('#overlap-warning');
  await warning.waitFor();
  const pct = Math.round((100 * v.overlap_s) / 256);
  assert.match(await warning.textContent(), new RegExp(`Only ${pct} % compared: overlap ${formatNumber(v.overlap_s, 4)} s of 256 s`));
  assert.match(await warning.textContent(), /below 80 %/);
  await screenshot(page, 'validation-overlap');

  // A log the run covers gets no such warning.
  let short = 't,I1,I2,I3,I4\n';
  for (let k = 0; k <= Math.floor(run.summary.duration_s * 10); k++) {
    const t = k * 0.1;
    short += `${t.toFixed(1)},1.1,1.2,1.3,${(1 + 0.1 * Math.sin(t)).toFixed(4)}\n`;
  }
  const s = await upload('short.csv', short);
  const { json: covered } = await api(server.base, 'POST', '/api/validations', { run_id: created.id, experiment_id: s.id });
  await openPage(page, server.base, `#/validations/${covered.id}`);
  await page.locator('#validation-facts .card[data-key="overlap_s"]').waitFor();
  assert.equal(await page.locator('#overlap-warning').count(), 0);
  page.assertNoErrors();
});
