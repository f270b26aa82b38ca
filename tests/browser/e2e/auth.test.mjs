// A server with access tokens (issue 16): the dashboard asks for the token once on the
// first 401, keeps it for the session (a reload does not ask again), and its writes pass
// the Origin check with it; a wrong token is asked for again.
import assert from 'node:assert/strict';
import { after, before, test } from 'node:test';
import { launchBrowser, newPage, screenshot, startServer, waitReady } from '../harness.mjs';

const WRITER = '0123456789abcdef-writer';
let server;
let browser;

before(async () => {
  server = await startServer({ extraArgs: ['--tokens', `lab:write:${WRITER}`] });
  browser = await launchBrowser();
});

after(async () => {
  await browser?.close();
  await server?.stop();
});

async function answerDialog(page, token) {
  const dialog = page.locator('dialog.token-dialog[open]');
  await dialog.waitFor({ timeout: 20_000 });
  await dialog.locator('input[type=password]').fill(token);
  await dialog.getByRole('button', { name: 'Use token' }).click();
}

test('the dashboard asks for the token once, keeps it for the session and can write', async () => {
  const page = await newPage(browser.context);
  await page.goto(`${server.base}/#/runs`);
  // A wrong token first: the same request is refused again and the dialog comes back.
  await answerDialog(page, 'not-the-token-of-this-server');
  await answerDialog(page, WRITER);
  await waitReady(page);
  await screenshot(page, 'auth-runs-after-token');
  assert.equal(await page.evaluate(() => sessionStorage.getItem('omnisim.token')), WRITER);
  // A reload in the same session does not ask again.
  await page.reload();
  await waitReady(page);
  assert.equal(await page.locator('dialog.token-dialog').count(), 0);
  // A write from the page: same origin, token sent, accepted.
  const status = await page.evaluate(async () => {
    const res = await fetch('/api/runs', {
      method: 'POST',
      headers: { 'Content-Type': 'application/json' },
      body: JSON.stringify({ scenario: 'paperC-omni-square', sample_hz: 50 }),
    });
    return res.status;
  });
  assert.equal(status, 202);
  // Without the browser's token the API still refuses.
  const bare = await fetch(`${server.base}/api/runs`);
  assert.equal(bare.status, 401);
  await page.close();
});
