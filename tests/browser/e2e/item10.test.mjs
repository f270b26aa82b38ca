// Issue 29 item 10, the points re-checked in a browser that no test held: the comparison
// table fits its box at 1440 and 1920 px with no header or cell cut short (the verdict
// column read "baselin"), and words typed for a number's path in the sweep form are not
// counted as runs ("a, b" counted as 2) but said, in words, at the row's values.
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

test('the comparison table fits its box at 1440 and 1920 px, no header or cell cut short', async () => {
  const created = await api(server.base, 'POST', '/api/comparisons', {
    scenario: 'paperC-omni-square', robots: ['paperC-omni-square', 'paperC-mecanum-square'], modes: ['omni', 'differential'], sample_hz: 100,
  });
  assert.equal(created.status, 202, created.text);
  await waitFor(server.base, `/api/comparisons/${created.json.id}`, (c) => !['queued', 'running'].includes(c.status), 120_000);
  const page = await newPage(browser.context);
  for (const width of [1440, 1920]) {
    await page.setViewportSize({ width, height: 1000 });
    await openPage(page, server.base, '#/runs');
    await openPage(page, server.base, `#/comparisons/${created.json.id}`);
    await page.locator('#architecture-table tbody tr').first().waitFor();
    const seen = await page.evaluate(() => {
      const table = document.querySelector('#architecture-table');
      const box = table.closest('.table-scroll') || table.parentElement;
      const cut = [...table.querySelectorAll('th, td')]
        .filter((c) => c.scrollWidth > c.clientWidth + 1)
        .map((c) => `${c.tagName} “${c.textContent}”: ${c.scrollWidth} > ${c.clientWidth}`);
      const t = table.getBoundingClientRect();
      const b = box.getBoundingClientRect();
      return { table: Math.round(t.width), box: Math.round(b.width), overflow: box.scrollWidth - box.clientWidth, cut,
        headers: [...table.querySelectorAll('thead th')].map((th) => th.textContent), page: document.scrollingElement.scrollWidth - innerWidth };
    });
    await screenshot(page, `comparison-table-${width}`);
    assert.ok(seen.table <= seen.box && seen.overflow <= 0, `at ${width} px the table (${seen.table} px) fits its box (${seen.box} px): ${JSON.stringify(seen)}`);
    assert.deepEqual(seen.cut, [], `at ${width} px`);
    assert.ok(seen.page <= 0, `no page-wide scroll at ${width} px`);
  }
  page.assertNoErrors();
  await page.close();
});

test('words for a number\'s path are not runs: "a, b" for the mass plans none and is said at its values', async () => {
  const page = await newPage(browser.context);
  const posted = [];
  page.on('request', (r) => { if (r.method() === 'POST' && new URL(r.url()).pathname === '/api/sweeps') posted.push(r.url()); });
  await openPage(page, server.base, '#/sweeps/new');
  await page.fill('.sweep-path >> nth=0', 'robot.mass_kg');
  await page.fill('.sweep-values >> nth=0', 'a, b');
  const planned = await page.locator('#sweep-planned').textContent();
  assert.doesNotMatch(planned, /2 runs/, planned);
  assert.match(planned, /mass_kg must be a number \(not “a”\)/, planned);
  assert.equal(await page.getAttribute('#sweep-planned', 'data-runs'), '0');
  assert.equal(await page.locator('.sweep-count').first().textContent(), '0 values');
  await page.click('#sweep-submit');
  await page.waitForSelector('.sweep-values[aria-invalid=true]');
  const said = await page.evaluate(() => {
    const values = document.querySelector('.sweep-values');
    return document.getElementById(values.getAttribute('aria-describedby'))?.textContent;
  });
  assert.match(said, /^mass_kg must be a number \(not “a”\)/, said);
  assert.deepEqual(posted, [], 'nothing sent');
  // A word for a path that takes words still counts.
  await page.fill('.sweep-path >> nth=0', 'model');
  await page.fill('.sweep-values >> nth=0', 'quasi_static, dynamic');
  assert.equal(await page.locator('#sweep-planned').textContent(), '2 runs');
  page.assertNoErrors();
  await page.close();
});
