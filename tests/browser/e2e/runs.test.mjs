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
  const energy = await rows.nth(0).locator('td').nth(6).textContent();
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
