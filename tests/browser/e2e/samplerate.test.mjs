// Issue 29 item 10: "the sample-rate error appears under the wrong column". Every form with
// a sample-rate field (the new run and comparison form, the sweep form's base run and a
// grid row varying sample_hz, the log upload's reading options) is given bad rates (0, -5,
// "abc" where the field takes text, 1e-300, above the limit): the error shows right under
// the sample-rate field itself (or, for a grid row, under its Values), and the field is
// marked aria-invalid with aria-describedby naming that message. A log without a time
// column read at a sample rate is not held back by "Choose the time column".
import assert from 'node:assert/strict';
import { after, before, test } from 'node:test';
import { launchBrowser, newPage, openPage, startServer } from '../harness.mjs';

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

/** `hash`, rendered anew (opening the hash the page is on would keep its state). */
async function fresh(page, hash) {
  await openPage(page, server.base, '#/runs');
  await openPage(page, server.base, hash);
}

/** Where the errors of the page are, relative to the field `selector`. */
function errorsAround(page, selector) {
  return page.evaluate((selector) => {
    const input = document.querySelector(selector);
    const home = input.closest('.field');
    const describedBy = input.getAttribute('aria-describedby');
    const errors = [...document.querySelectorAll('.field-error, .form-error, .upload-error')]
      .filter((e) => e.offsetParent !== null || e.getClientRects().length)
      .map((e) => ({ text: e.textContent, underField: e.previousElementSibling === home, id: e.id, role: e.getAttribute('role'), mapping: !!e.closest('#mapping-problems') }));
    return { invalid: input.getAttribute('aria-invalid'), describedBy, described: describedBy ? document.getElementById(describedBy)?.textContent : null, errors };
  }, selector);
}

function assertUnderField(seen, what) {
  assert.equal(seen.invalid, 'true', `${what}: the field is marked invalid: ${JSON.stringify(seen)}`);
  const under = seen.errors.filter((e) => e.underField);
  assert.equal(under.length, 1, `${what}: one error right under the field: ${JSON.stringify(seen)}`);
  assert.equal(seen.describedBy, under[0].id, `${what}: aria-describedby names it: ${JSON.stringify(seen)}`);
  assert.equal(under[0].role, 'alert', what);
  assert.match(under[0].text, /sample rate|sample_hz|Hz/i, `${what}: it is about the rate: ${under[0].text}`);
  // (The column mapping's own hint, "or give the sample rate above", is not the rate's error.)
  const elsewhere = seen.errors.filter((e) => !e.underField && !e.mapping && /sample|Hz|rate/i.test(e.text));
  assert.deepEqual(elsewhere, [], `${what}: not said elsewhere too`);
}

test('the new run and comparison form: a bad sample rate is said under its field', async () => {
  const page = await newPage(browser.context);
  for (const kind of ['single', 'comparison']) {
    for (const value of ['0', '-5', '1e-300', '1e9']) {
      await fresh(page, '#/new');
      if (kind === 'comparison') await page.check('input[name=kind][value=comparison]');
      await page.fill('input[name=sample_hz]', value);
      await page.click('form button[type=submit].primary');
      await page.waitForSelector('input[name=sample_hz][aria-invalid=true]');
      assertUnderField(await errorsAround(page, 'input[name=sample_hz]'), `${kind} ${value}`);
    }
  }
  page.assertNoErrors([/422|Unprocessable/]);
  await page.close();
});

test('the sweep form: the base sample rate and a grid row of rates are said where they are typed', async () => {
  const page = await newPage(browser.context);
  for (const value of ['0', '-5', 'abc', '1e-300', '1e9']) {
    await fresh(page, '#/sweeps/new');
    await page.fill('input[name=sample_hz]', value);
    await page.fill('.sweep-values >> nth=0', '20, 25');
    await page.click('#sweep-submit');
    await page.waitForSelector('input[name=sample_hz][aria-invalid=true]');
    const seen = await errorsAround(page, 'input[name=sample_hz]');
    assertUnderField(seen, `base ${value}`);
    if (value === 'abc') {
      const said = seen.errors.find((e) => e.underField).text;
      assert.match(said, /must be a number \(not “abc”\)/, said);
      assert.doesNotMatch(said, /invalid type/, said);
    }
  }
  // A grid row varying the rate: its error under that row's Values, not its Path.
  for (const value of ['abc', '0', '1e9']) {
    await fresh(page, '#/sweeps/new');
    await page.fill('.sweep-path >> nth=0', 'sample_hz');
    await page.fill('.sweep-values >> nth=0', `100, ${value}`);
    await page.click('#sweep-submit');
    await page.waitForSelector('.sweep-values[aria-invalid=true]');
    const seen = await errorsAround(page, '.sweep-values');
    assertUnderField(seen, `grid ${value}`);
    const path = await page.$eval('.sweep-path', (el) => el.getAttribute('aria-invalid'));
    assert.equal(path, null, `grid ${value}: the Path field is not the one marked`);
  }
  page.assertNoErrors([/422|Unprocessable/]);
  await page.close();
});

test('the log upload: a bad sample rate is said under its field, a good one stands in for the time column', async () => {
  const page = await newPage(browser.context);
  const csv = 'i1,i2,i3,i4\n1,2,3,4\n1.1,2,3,4\n1.2,2,3,4\n1.3,2,3,4\n';
  const choose = async () => {
    await fresh(page, '#/experiments');
    await page.setInputFiles('#log-file', { name: 'arduino.csv', mimeType: 'text/csv', buffer: Buffer.from(csv) });
    await page.waitForSelector('#preview-form');
  };
  // 0 and -5 the page refuses itself; 1e-300 and 1e9 the server (422 at meta.sample_hz).
  for (const value of ['0', '-5', '1e-300', '1e9']) {
    await choose();
    await page.fill('#log-sample-hz', value);
    await page.click('#reread-log');
    await page.waitForSelector('#log-sample-hz[aria-invalid=true]');
    assertUnderField(await errorsAround(page, '#log-sample-hz'), `upload ${value}`);
    assert.equal(await page.$('#upload-error'), null, `upload ${value}: not in the box above the preview`);
  }
  await choose();
  await page.fill('#log-sample-hz', '50');
  await page.click('#reread-log');
  await page.waitForFunction(() => /60\s*ms/.test(document.querySelector('#preview-facts')?.textContent || ''));
  const problems = await page.$eval('#mapping-problems', (el) => el.textContent);
  assert.doesNotMatch(problems, /time column/, `a sample rate stands in for the time column: ${problems}`);
  const storing = page.waitForResponse((r) => r.request().method() === 'POST' && new URL(r.url()).pathname === '/api/experiments');
  await page.click('#store-log');
  const answer = await storing;
  assert.equal(answer.status(), 201, await answer.text());
  const e = await answer.json();
  assert.equal(e.samples, 4, JSON.stringify(e));
  assert.ok(Math.abs(e.duration_s - 0.06) < 1e-9, JSON.stringify(e));
  page.assertNoErrors([/422|Unprocessable/]);
  await page.close();
});
