// The runs page: the list matches the API, filters by label, deletes.
import assert from 'node:assert/strict';
import { after, before, test } from 'node:test';
import { api, launchBrowser, newPage, openPage, screenshot, startServer, waitFor } from '../harness.mjs';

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

async function createRun(body) {
  const created = await api(server.base, 'POST', '/api/runs', body);
  assert.equal(created.status, 202, created.text);
  return waitFor(server.base, `/api/runs/${created.json.id}`, (run) => run.status === 'done');
}

test('the list shows each run with its energy and power, filters by label and deletes', async () => {
  const a = await createRun({ scenario: 'paperC-omni-square', label: 'omni' });
  const b = await createRun({ scenario: 'paperC-mecanum-square', label: 'mecanum' });
  const page = await newPage(browser.context);
  await openPage(page, server.base, '#/runs');
  const rows = page.locator('#runs-table tbody tr');
  assert.equal(await rows.count(), 2);
  // Newest first, as the API lists them.
  assert.equal(await rows.nth(0).getAttribute('data-run-id'), b.id);
  const energy = await rows.nth(0).locator('td').nth(7).textContent();
  assert.equal(energy.replace(/\s/g, ' '), `${Number(b.summary.total.energy_j.toPrecision(4))} J`);
  assert.equal(await rows.nth(0).locator('[role=progressbar]').getAttribute('aria-valuenow'), '100');
  await screenshot(page, 'runs');

  await page.getByLabel('Label').fill('omni');
  await page.getByRole('button', { name: 'Filter' }).click();
  await page.waitForFunction(() => document.querySelectorAll('#runs-table tbody tr').length === 1);
  assert.equal(await page.locator('#runs-table tbody tr').getAttribute('data-run-id'), a.id);

  page.once('dialog', (dialog) => dialog.accept());
  await page.getByRole('button', { name: `Delete run ${a.id}` }).click();
  await page.waitForFunction(() => document.querySelectorAll('#runs-table tbody tr').length === 0);
  assert.equal((await api(server.base, 'GET', `/api/runs/${a.id}`)).status, 404);
  assert.equal((await api(server.base, 'GET', `/api/runs/${b.id}`)).status, 200);
  page.assertNoErrors();
});

test('sweep runs are hidden until asked for, and ticked runs are compared side by side', async () => {
  const own = await createRun({ scenario: 'paperC-omni-square', label: 'mine', sample_hz: 50 });
  const heavy = await createRun({ scenario: 'paperC-omni-square', label: 'heavier', sample_hz: 50, robot_overrides: { mass_kg: 30 } });
  const sweep = await api(server.base, 'POST', '/api/sweeps', {
    base: { scenario: 'paperC-omni-square', sample_hz: 50 }, grid: { supply_v: [12, 18, 24] },
  });
  assert.equal(sweep.status, 202, sweep.text);
  await waitFor(server.base, `/api/sweeps/${sweep.json.id}?rows=false`, (s) => s.queued === 0 && s.running === 0);
  const page = await newPage(browser.context);
  await openPage(page, server.base, '#/runs');
  // The user's own runs only: the sweep's three are not listed.
  const ids = async () => page.locator('#runs-table tbody tr').evaluateAll((rows) => rows.map((r) => r.dataset.runId));
  await page.waitForFunction(() => document.querySelectorAll('#runs-table tbody tr').length > 0);
  const listed = await ids();
  assert.ok(listed.includes(own.id) && listed.includes(heavy.id), listed.join(' '));
  const sweepRuns = (await api(server.base, 'GET', '/api/runs?sweeps=only&limit=500')).json.items.map((r) => r.id);
  assert.equal(sweepRuns.length, 3);
  assert.ok(sweepRuns.every((id) => !listed.includes(id)), 'no sweep run in the default list');
  // The filter shows them, each marked with a link to its sweep.
  await page.getByLabel('Show the runs of sweeps').check();
  await page.getByRole('button', { name: 'Filter' }).click();
  await page.waitForFunction((n) => document.querySelectorAll('#runs-table tbody tr').length >= n, listed.length + 3);
  const all = await ids();
  assert.ok(sweepRuns.every((id) => all.includes(id)));
  assert.equal(await page.locator(`#runs-table tr[data-run-id="${sweepRuns[0]}"] a[href="#/sweeps/${sweep.json.id}"]`).count(), 1);

  // Tick two runs and compare them.
  const compare = page.getByRole('button', { name: /Compare selected/ });
  assert.equal(await compare.isDisabled(), true);
  await page.getByLabel(`Select run ${own.id} to compare`).check();
  assert.equal(await compare.isDisabled(), true, 'one run is not a comparison');
  await page.getByLabel(`Select run ${heavy.id} to compare`).check();
  await compare.click();
  await page.waitForFunction(() => document.body.dataset.ready === 'true' && document.querySelector('#compare-table'));
  const heads = await page.locator('#compare-table thead th[data-run-id]').evaluateAll((th) => th.map((t) => t.dataset.runId));
  assert.deepEqual(heads, [own.id, heavy.id]);
  // Each run's energy as the API gives it, and the heavier robot's change against the first.
  const energyRow = page.locator('#compare-table tr[data-figure^="Energy"] td');
  const cells = (await energyRow.allTextContents()).map((t) => t.replace(/\s/g, ' '));
  assert.equal(cells[0], `${Number(own.summary.total.energy_j.toPrecision(4))}`);
  const change = ((heavy.summary.total.energy_j - own.summary.total.energy_j) / own.summary.total.energy_j) * 100;
  assert.ok(change > 0, 'a heavier robot draws more energy on the same path');
  assert.ok(cells[1].startsWith(`${Number(heavy.summary.total.energy_j.toPrecision(4))} (+${change.toFixed(1)} %`), cells[1]);
  // The one setting that differs is named, the label too.
  const differ = await page.locator('#settings-differ tbody tr').evaluateAll((rows) => rows.map((r) => r.dataset.path));
  assert.ok(differ.includes('robot.mass_kg') && differ.includes('label'), differ.join(' '));
  assert.ok(!differ.includes('scenario'), differ.join(' '));
  // Both overlaid plots draw both runs.
  for (const id of ['compare-power', 'compare-energy']) {
    await page.locator(`#${id} canvas, #${id} svg`).first().waitFor();
  }
  await screenshot(page, 'runs-compare');
  page.assertNoErrors();
});
