// What every page owes its readers: a heading, a label on every control, buttons and
// links with names, and text contrast of at least 4.5:1 (WCAG AA) on what is shown.
import assert from 'node:assert/strict';
import { after, before, test } from 'node:test';
import { api, launchBrowser, newPage, openPage, startServer, waitFor } from '../harness.mjs';

let server;
let browser;
let runId;
let sweepId;

before(async () => {
  server = await startServer();
  browser = await launchBrowser();
  const created = await api(server.base, 'POST', '/api/runs', { scenario: 'paperC-mecanum-square' });
  runId = created.json.id;
  await waitFor(server.base, `/api/runs/${runId}`, (run) => run.status === 'done');
  const sweep = await api(server.base, 'POST', '/api/sweeps', { base: { scenario: 'paperC-omni-square', sample_hz: 100 }, grid: { 'robot.mass_kg': [20, 30], supply_v: [12, 24] } });
  sweepId = sweep.json.id;
  await waitFor(server.base, `/api/sweeps/${sweepId}?rows=false`, (s) => s.status === 'done');
});

after(async () => {
  await browser?.close();
  await server?.stop();
});

/** Runs in the page: the problems found, as strings. */
function audit() {
  const problems = [];
  const visible = (el) => el.getClientRects().length > 0 && getComputedStyle(el).visibility !== 'hidden';
  if (!document.querySelector('main h1')) problems.push('no h1 in main');
  for (const el of document.querySelectorAll('input, select, textarea')) {
    if (el.type === 'hidden' || (!visible(el) && el.type !== 'file')) continue;
    const named = el.labels?.length || el.getAttribute('aria-label') || el.getAttribute('aria-labelledby') || el.title;
    if (!named) problems.push(`unlabelled ${el.tagName.toLowerCase()} ${el.name || el.id || el.outerHTML.slice(0, 80)}`);
  }
  for (const el of document.querySelectorAll('button, a[href]')) {
    if (!visible(el)) continue;
    const name = (el.textContent || '').trim() || el.getAttribute('aria-label') || el.title || el.querySelector('img[alt]')?.alt;
    if (!name) problems.push(`nameless ${el.tagName.toLowerCase()} ${el.outerHTML.slice(0, 80)}`);
  }
  const rgb = (s) => (s.match(/[\d.]+/g) || []).map(Number);
  const luminance = ([r, g, b]) => {
    const f = (c) => { c /= 255; return c <= 0.03928 ? c / 12.92 : ((c + 0.055) / 1.055) ** 2.4; };
    return 0.2126 * f(r) + 0.7152 * f(g) + 0.0722 * f(b);
  };
  const background = (el) => {
    for (let e = el; e; e = e.parentElement) {
      const c = rgb(getComputedStyle(e).backgroundColor);
      if (c.length === 3 || (c.length === 4 && c[3] > 0.9)) return c.slice(0, 3);
    }
    return [255, 255, 255];
  };
  let checked = 0;
  for (const el of document.querySelectorAll('main *, header *')) {
    if (!visible(el) || el.closest('.plot-area, svg, canvas')) continue;
    const text = [...el.childNodes].filter((n) => n.nodeType === 3 && n.textContent.trim()).length;
    if (!text) continue;
    const style = getComputedStyle(el);
    if (el.closest('button:disabled, [aria-disabled="true"]')) continue;
    const fg = rgb(style.color).slice(0, 3);
    const l1 = luminance(fg);
    const l2 = luminance(background(el));
    const ratio = (Math.max(l1, l2) + 0.05) / (Math.min(l1, l2) + 0.05);
    checked++;
    if (ratio < 4.5) problems.push(`contrast ${ratio.toFixed(2)}:1 for "${el.textContent.trim().slice(0, 40)}"`);
  }
  return { problems, checked };
}

for (const hash of ['#/runs', '#/new', '#/sweeps', '#/sweeps/new', '#/experiments', '#/validations', '#/decision', 'RUN', 'SWEEP', 'NOPAGE']) {
  test(`page ${hash}: headings, labels, names and contrast`, async () => {
    const page = await newPage(browser.context);
    const target = hash === 'RUN' ? `#/runs/${runId}` : hash === 'SWEEP' ? `#/sweeps/${sweepId}` : hash === 'NOPAGE' ? '#/nowhere' : hash;
    await openPage(page, server.base, target);
    const { problems, checked } = await page.evaluate(audit);
    const allowed = hash === 'NOPAGE' ? problems.filter((p) => p !== 'no h1 in main') : problems;
    assert.deepEqual(allowed, [], `${target}: ${allowed.join('\n')}`);
    assert.ok(checked > 0, 'some text was checked');
  });
}

test('a sweep page while it runs: progress, live counts, Cancel and the results so far pass the audit', async () => {
  // 2000 runs of 200 000 samples: still running seconds after it is queued, even in
  // release (as e2e/sweeps.test.mjs); cancelled at the end so it frees the workers.
  const created = await api(server.base, 'POST', '/api/sweeps', {
    base: { scenario: 'paperC-omni-square', sample_hz: 20_000 }, grid: { supply_v: Array.from({ length: 2000 }, (_, k) => 10 + k * 0.005) }, label: 'a11y running',
  });
  assert.equal(created.status, 202, created.text);
  const { id } = created.json;
  try {
    const page = await newPage(browser.context);
    await openPage(page, server.base, `#/sweeps/${id}`);
    await page.locator('#sweep-progress').waitFor();
    await page.locator('#sweep-cancel').waitFor();
    let { problems, checked } = await page.evaluate(audit);
    assert.deepEqual(problems, [], `running sweep: ${problems.join('\n')}`);
    assert.ok(checked > 0);
    // The progress bar has an accessible name and value.
    const bar = page.locator('[role="progressbar"]').first();
    assert.ok(await bar.getAttribute('aria-label'), 'the progress bar is named');
    assert.ok(await bar.getAttribute('aria-valuenow') !== null);
    // The results so far: a table of rows, some not done yet.
    await page.locator('#sweep-partial').click();
    await page.locator('#sweep-table').waitFor({ timeout: 30_000 });
    ({ problems, checked } = await page.evaluate(audit));
    assert.deepEqual(problems, [], `running sweep, results so far: ${problems.join('\n')}`);
    const s = await api(server.base, 'GET', `/api/sweeps/${id}?rows=false`);
    assert.ok(['queued', 'running'].includes(s.json.status), `still running when audited: ${s.json.status}`);
    page.assertNoErrors();
  } finally {
    await api(server.base, 'POST', `/api/sweeps/${id}/cancel`, {});
  }
});

test('the navigation and a form work from the keyboard alone', async () => {
  const page = await newPage(browser.context);
  await openPage(page, server.base, '#/runs');
  // Tab from the top: the skip link first, then the brand and the pages.
  await page.keyboard.press('Tab');
  assert.equal(await page.evaluate(() => document.activeElement.textContent), 'Skip to content');
  let reached = false;
  for (let k = 0; k < 10 && !reached; k++) {
    await page.keyboard.press('Tab');
    reached = await page.evaluate(() => document.activeElement.textContent === 'Decision');
  }
  assert.ok(reached, 'Tab reaches the Decision link');
  await page.keyboard.press('Enter');
  await page.waitForURL((url) => url.hash === '#/decision');
});

// Issues 26 and 29: "Simulate this log" with its per-motor speed controls, and the run
// form with a robot imported from a URDF file (its sources and badges), pass the audit;
// the log form works from the keyboard.
test('the simulate-this-log form and a URDF-imported robot pass the audit', async () => {
  let csv = 'time,curL,curR,velL,velR\n';
  for (let k = 0; k <= 40; k++) csv += `${(k * 0.05).toFixed(2)},3.1,3.4,0.4,0.6\n`;
  const response = await fetch(`${server.base}/api/experiments?name=a11y-husky.csv`, { method: 'POST', headers: { 'Content-Type': 'text/csv' }, body: csv });
  const e = await response.json();
  assert.equal(response.status, 201, JSON.stringify(e));
  const page = await newPage(browser.context);
  await openPage(page, server.base, `#/experiments?id=${e.id}`);
  await page.locator('#sim-log-robot').selectOption('catalogue:clearpath-husky');
  await page.locator('#sim-log-speed-options').waitFor();
  let { problems } = await page.evaluate(audit);
  assert.deepEqual(problems, [], `simulate this log: ${problems.join('\n')}`);
  // From the keyboard: focus the unit, choose m/s with the arrow keys, submit with Enter.
  await page.locator('#sim-log-speed-unit').focus();
  await page.keyboard.press('ArrowDown');
  assert.equal(await page.locator('#sim-log-speed-unit').inputValue(), 'm/s');
  await page.locator('#simulate-log').focus();
  const posted = page.waitForResponse((r) => r.url().endsWith('/api/runs') && r.request().method() === 'POST');
  await page.keyboard.press('Enter');
  assert.equal((await posted).status(), 202);
  await page.locator('#simulate-log-started').waitFor();

  const urdf = `<?xml version="1.0"?><robot name="a11y"><link name="base_link"><inertial><mass value="2"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial></link>${
    [['left', 0.1], ['right', -0.1]].map(([side, y]) => `<joint name="wheel_${side}_joint" type="continuous"><parent link="base_link"/><child link="wheel_${side}"/><origin xyz="0 ${y} 0" rpy="-1.5708 0 0"/><axis xyz="0 0 1"/></joint><link name="wheel_${side}"><collision><geometry><cylinder length="0.02" radius="0.04"/></geometry></collision><inertial><mass value="0.1"/><inertia ixx="0.0001" ixy="0" ixz="0" iyy="0.0001" iyz="0" izz="0.0001"/></inertial></link>`).join('')
  }<joint name="caster_joint" type="fixed"><parent link="base_link"/><child link="caster"/><origin xyz="-0.1 0 -0.03"/></joint><link name="caster"><collision><geometry><sphere radius="0.01"/></geometry></collision></link></robot>`;
  await openPage(page, server.base, '#/new');
  await page.getByLabel('Edited below').check();
  await page.getByLabel('New robot from a URDF file').setInputFiles({ name: 'a11y.urdf', mimeType: 'application/xml', buffer: Buffer.from(urdf) });
  await page.locator('#urdf-import').waitFor();
  await page.locator('#urdf-sources summary').click();
  ({ problems } = await page.evaluate(audit));
  assert.deepEqual(problems, [], `URDF import: ${problems.join('\n')}`);
  page.assertNoErrors();
});
