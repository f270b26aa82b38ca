// "New robot" from a URDF file on the run form (issue 26 item 5, issue 29 item 11): the file
// goes to POST /api/robots/from-urdf, the robot it answers is loaded into the form and
// drawn from above, what URDF could not say and the guesses are listed, every value says
// where it comes from, the run launches; xacro is refused next to the file control.
import assert from 'node:assert/strict';
import { after, before, test } from 'node:test';
import { launchBrowser, newPage, openPage, screenshot, startServer, waitFor } from '../harness.mjs';
import { leafPaths, isUnder } from '../../../web/lib/robotsources.js';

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

/** A two-wheel robot on a caster in the shape of TurtleBot3 Burger's description. */
const wheel = (side, y) => `
  <joint name="wheel_${side}_joint" type="continuous">
    <parent link="base_link"/><child link="wheel_${side}_link"/>
    <origin xyz="0.0 ${y} 0.023" rpy="-1.57 0 0"/><axis xyz="0 0 1"/>
  </joint>
  <link name="wheel_${side}_link">
    <collision><origin xyz="0 0 0" rpy="0 0 0"/><geometry><cylinder length="0.018" radius="0.033"/></geometry></collision>
    <inertial><origin xyz="0 0 0"/><mass value="0.0285"/><inertia ixx="1.1e-05" ixy="0" ixz="0" iyy="1.1e-05" iyz="0" izz="2.1e-05"/></inertial>
  </link>`;
const URDF = `<?xml version="1.0" ?>
<robot name="burger_like">
  <link name="base_footprint"/>
  <joint name="base_joint" type="fixed"><parent link="base_footprint"/><child link="base_link"/><origin xyz="0 0 0.010" rpy="0 0 0"/></joint>
  <link name="base_link">
    <collision><origin xyz="-0.032 0 0.070" rpy="0 0 0"/><geometry><box size="0.140 0.140 0.143"/></geometry></collision>
    <inertial><origin xyz="0 0 0" rpy="0 0 0"/><mass value="0.8257"/><inertia ixx="2.2e-03" ixy="0" ixz="0" iyy="2.1e-03" iyz="0" izz="2.0e-03"/></inertial>
  </link>${wheel('left', 0.08)}${wheel('right', -0.08)}
  <joint name="caster_back_joint" type="fixed"><parent link="base_link"/><child link="caster_back_link"/><origin xyz="-0.081 0 -0.004" rpy="-1.57 0 0"/></joint>
  <link name="caster_back_link">
    <collision><origin xyz="0 0.001 0" rpy="0 0 0"/><geometry><box size="0.030 0.009 0.020"/></geometry></collision>
    <inertial><origin xyz="0 0 0"/><mass value="0.005"/><inertia ixx="0.001" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.001"/></inertial>
  </link>
</robot>
`;
const XACRO = `<?xml version="1.0"?>
<robot name="macro" xmlns:xacro="http://www.ros.org/wiki/xacro">
  <xacro:property name="wheel_radius" value="0.033"/>
  <link name="base_link"/>
</robot>
`;

async function importDirect(text) {
  const response = await fetch(`${server.base}/api/robots/from-urdf`, { method: 'POST', headers: { 'Content-Type': 'application/xml' }, body: text });
  return { status: response.status, json: await response.json() };
}

test('a URDF file loads its robot into the run form with every value sourced, drawn and runnable', async () => {
  const direct = await importDirect(URDF);
  assert.equal(direct.status, 200, JSON.stringify(direct.json));
  const { robot, to_fill: toFill, guesses } = direct.json;
  assert.ok(toFill.length > 0, 'URDF cannot say the motor: there is something to fill in');

  const page = await newPage(browser.context);
  await openPage(page, server.base, '#/new?scenario=paperB-differential-square');
  await page.getByLabel('Edited below').check();
  const posted = page.waitForResponse((r) => r.url().endsWith('/api/robots/from-urdf') && r.request().method() === 'POST');
  await page.getByLabel('New robot from a URDF file').setInputFiles({ name: 'burger_like.urdf', mimeType: 'application/xml', buffer: Buffer.from(URDF) });
  // The page's import answers what the API answers for the file as it is.
  assert.deepEqual(await (await posted).json(), direct.json);
  await page.locator('#urdf-import').waitFor();
  // The robot the API answered is the one in the form.
  assert.equal(await page.locator('input[data-path="robot.mass_kg"]').inputValue(), String(robot.mass_kg));
  assert.equal(await page.locator('input[data-path="robot.wheels[0].radius_m"]').inputValue(), String(robot.wheels[0].radius_m));
  // What URDF could not say, and what the import guessed.
  assert.deepEqual(await page.locator('#urdf-to-fill li').evaluateAll((li) => li.map((x) => x.dataset.path)), toFill);
  assert.equal(await page.locator('#urdf-guesses li').count(), guesses.length);
  // Every value with its source: the defaults are exactly the to_fill paths.
  const rows = await page.locator('#urdf-sources tbody tr').evaluateAll((trs) => trs.map((tr) => [tr.dataset.path, tr.dataset.source]));
  const leaves = leafPaths(robot);
  assert.equal(rows.length, leaves.length);
  for (const [path, source] of rows) {
    assert.equal(source, toFill.some((p) => isUnder(path, p)) ? 'default' : 'URDF', path);
  }
  assert.ok(rows.some(([, s]) => s === 'URDF') && rows.some(([, s]) => s === 'default'));
  // And beside each field of the form.
  assert.equal(await page.locator('input[data-path="robot.mass_kg"]').evaluate((el) => el.closest('.control').querySelector('.value-source').textContent), 'URDF');
  // The top view draws the imported robot: its driven wheels and its caster.
  const drawing = page.locator('#edited-robot-drawing svg');
  const passive = robot.wheels.filter((w) => w.passive).length;
  assert.equal(passive, 1);
  assert.equal(await drawing.locator('g.wheel.passive').count(), passive);
  assert.equal(await drawing.locator('g.wheel:not(.passive)').count(), robot.wheels.length - passive);
  await screenshot(page, 'new-run-urdf');

  const answered = page.waitForResponse((r) => r.url().endsWith('/api/runs') && r.request().method() === 'POST');
  await page.getByRole('button', { name: 'Launch the run' }).click();
  const response = await answered;
  assert.equal(response.status(), 202, await response.text());
  assert.deepEqual(JSON.parse(response.request().postData()).robot, robot);
  const { id } = await response.json();
  const run = await waitFor(server.base, `/api/runs/${id}`, (r) => ['done', 'failed'].includes(r.status), 60_000);
  assert.equal(run.status, 'done', JSON.stringify(run.error));
  page.assertNoErrors();
});

test('a xacro file is refused next to the file control, saying how to expand it', async () => {
  const direct = await importDirect(XACRO);
  assert.equal(direct.status, 422);
  const page = await newPage(browser.context);
  await openPage(page, server.base, '#/new');
  await page.getByLabel('Edited below').check();
  const massBefore = await page.locator('input[data-path="robot.mass_kg"]').inputValue();
  const input = page.getByLabel('New robot from a URDF file');
  await input.setInputFiles({ name: 'robot.urdf.xacro', mimeType: 'application/xml', buffer: Buffer.from(XACRO) });
  const error = page.locator('.field-error[data-path="urdf"]');
  await error.waitFor();
  const text = await error.textContent();
  assert.ok(text.includes(direct.json.error.message), text);
  assert.match(text, /xacro/);
  assert.equal(await input.getAttribute('aria-invalid'), 'true');
  assert.equal(await input.evaluate((el) => el.closest('.field').nextElementSibling?.classList.contains('field-error')), true);
  // The robot being edited is kept.
  assert.equal(await page.locator('input[data-path="robot.mass_kg"]').inputValue(), massBefore);
  assert.equal(await page.locator('#urdf-import').count(), 0);
  page.assertNoErrors([/status of 422/]);
});
