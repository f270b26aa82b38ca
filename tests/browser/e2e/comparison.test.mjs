// Comparison rows that can't mislead (issue 15 item 1, issue 14 item 2): each row shows
// the model, friction law, driving mode and sample rate its run used; rows that are all
// alike say so above the table; rows that differ get a notice naming what differs; a row
// whose friction law fell back (an omni robot under `seed`) says so in the row.
import assert from 'node:assert/strict';
import { after, before, test } from 'node:test';
import { api, launchBrowser, newPage, openPage, screenshot, startServer, waitFor } from '../harness.mjs';
import { formatNumber } from '../../../web/lib/format.js';

let server;
let browser;
const OMNI = 'paperC-omni-square';
const MECANUM = 'paperC-mecanum-square';

before(async () => {
  server = await startServer();
  browser = await launchBrowser();
});

after(async () => {
  await browser?.close();
  await server?.stop();
});

async function comparison(body) {
  const created = await api(server.base, 'POST', '/api/comparisons', body);
  assert.equal(created.status, 202, created.text);
  return waitFor(server.base, `/api/comparisons/${created.json.id}`, (c) => !['queued', 'running'].includes(c.status), 60_000);
}

async function shownRows(page) {
  return page.locator('#architecture-table tbody tr').evaluateAll((trs) => trs.map((tr) => ({
    run: tr.dataset.runId,
    cells: Object.fromEntries([...tr.querySelectorAll('td[data-col]')].map((td) => [td.dataset.col, td.textContent])),
    fallback: tr.querySelector('td[data-col="friction"]').classList.contains('fallback'),
  })));
}

test('rows under one model and one law show their settings, and the page says they are alike', async () => {
  const c = await comparison({ scenario: OMNI, robots: [OMNI, MECANUM], friction: 'contact', sample_hz: 200 });
  assert.equal(c.status, 'done');
  const page = await newPage(browser.context);
  await openPage(page, server.base, `#/comparisons/${c.id}`);
  const heads = await page.locator('#architecture-table thead th').allTextContents();
  for (const h of ['Mode', 'Model', 'Friction law', 'Sample rate [Hz]']) assert.ok(heads.includes(h), heads.join(' | '));
  const rows = await shownRows(page);
  assert.equal(rows.length, c.rows.length);
  for (const [k, row] of c.rows.entries()) {
    // What each row says is what its run really used (the run's own result).
    const { json: run } = await api(server.base, 'GET', `/api/runs/${row.run_id}`);
    assert.equal(rows[k].run, row.run_id);
    assert.equal(rows[k].cells.model, run.result.model === 'quasi_static' ? 'quasi-static' : run.result.model);
    assert.equal(rows[k].cells.friction, run.result.friction);
    assert.equal(rows[k].cells.sample_hz, formatNumber(run.result.sample_hz, 6));
    assert.equal(rows[k].cells.mode, row.mode);
    assert.equal(rows[k].fallback, false);
  }
  assert.equal(rows[0].cells.friction, 'contact');
  assert.equal(rows[0].cells.sample_hz, '200');
  assert.equal(await page.locator('#comparison-differs').count(), 0);
  assert.match(await page.locator('#comparison-same').textContent(), /same model \(quasi-static\), friction law \(contact\), driving mode \(omni\) and sample rate \(200 Hz\)/);
  page.assertNoErrors();
});

test('rows that differ get a notice above the table, and a friction fall-back is said in its row', async () => {
  // Under `seed`, the omni robot falls back to `contact`; the Mecanum one keeps `seed`.
  const c = await comparison({ scenario: OMNI, robots: [OMNI, MECANUM], friction: 'seed', sample_hz: 200 });
  assert.equal(c.status, 'done');
  assert.deepEqual(c.differs, ['friction']);
  const page = await newPage(browser.context);
  await openPage(page, server.base, `#/comparisons/${c.id}`);
  const notice = page.locator('#comparison-differs');
  await notice.waitFor();
  // The notice sits above the table.
  const order = await page.evaluate(() => {
    const n = document.getElementById('comparison-differs');
    const t = document.getElementById('architecture-table');
    return Boolean(n.compareDocumentPosition(t) & Node.DOCUMENT_POSITION_FOLLOWING);
  });
  assert.ok(order, 'the notice comes before the table');
  const text = await notice.textContent();
  assert.match(text, /not like for like/);
  assert.match(text, /friction law \((contact, seed|seed, contact)\)/);
  const rows = await shownRows(page);
  const omni = c.rows.findIndex((r) => r.architecture === 'omni');
  const mecanum = c.rows.findIndex((r) => r.architecture === 'mecanum');
  assert.equal(rows[omni].fallback, true);
  assert.match(rows[omni].cells.friction, /^contact \(fell back from seed\)$/);
  assert.equal(rows[mecanum].fallback, false);
  assert.equal(rows[mecanum].cells.friction, 'seed');
  assert.ok(text.includes(c.rows[omni].friction_note), 'the server’s reason is shown');
  await screenshot(page, 'comparison-differs');
  // The wider table scrolls in its own box: no page-wide sideways scroll at 420 px.
  for (const width of [420, 1440]) {
    await page.setViewportSize({ width, height: 900 });
    await page.waitForTimeout(150);
    const { scroll, inner } = await page.evaluate(() => ({ scroll: document.scrollingElement.scrollWidth, inner: innerWidth }));
    assert.ok(scroll <= inner, `comparison at ${width} px: scrollWidth ${scroll} > ${inner}`);
    await screenshot(page, `comparison-differs-${width}`);
  }
  page.assertNoErrors();
});
