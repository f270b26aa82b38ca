// Issue 29 item 10: "the experiments page scrolls sideways at 390 px". With stored
// content (several logs with long names, a validation and a calibration of them), the
// experiments list, an experiment's page, the validation's and the calibration's pages
// fit a 390 px wide viewport: the document does not scroll sideways and no element
// sticks out of the viewport (wide tables scroll inside their own box).
import assert from 'node:assert/strict';
import { after, before, test } from 'node:test';
import { api, launchBrowser, newPage, openPage, screenshot, startServer, waitFor } from '../harness.mjs';

let server;
let browser;
const ids = { experiments: [] };

// Names as labs give them: long, and without spaces to break at.
const NAMES = [
  'Robotino_field-test_2024-05-17_hall-B_square-path_fullspeed_run07_unsigned-currents.csv',
  'festo-robotino-3-logging-session-with-an-extremely-long-file-name-from-the-lab-pc.csv',
  'kurz.csv',
];

before(async () => {
  server = await startServer();
  browser = await launchBrowser();
  const run = await api(server.base, 'POST', '/api/runs', { scenario: 'paperC-omni-square', sample_hz: 100 });
  assert.equal(run.status, 202, run.text);
  ids.run = run.json.id;
  await waitFor(server.base, `/api/runs/${ids.run}`, (r) => r.status === 'done', 120_000);
  const series = await api(server.base, 'GET', `/api/runs/${ids.run}/series?format=json`);
  const d = series.json.data;
  const lines = ['time_s,M1 [A],M2 [A],M3 [A],M4 [A],a_column_with_a_very_long_header_name_that_is_not_a_current [m/s]'];
  for (let k = 0; k < d.t_s.length; k += 2) lines.push([d.t_s[k], d.i1[k] * 1.05, d.i2[k], d.i3[k], d.i4[k], 0.1].join(','));
  for (const name of NAMES) {
    const r = await fetch(`${server.base}/api/experiments?name=${encodeURIComponent(name)}&robot=${encodeURIComponent('Festo Robotino 3 (our lab copy, wheels replaced in March)')}`, {
      method: 'POST', headers: { 'Content-Type': 'text/csv' }, body: `${lines.join('\n')}\n`,
    });
    const body = await r.json();
    assert.equal(r.status, 201, JSON.stringify(body));
    ids.experiments.push(body.id);
  }
  const v = await api(server.base, 'POST', '/api/validations', { run_id: ids.run, experiment_id: ids.experiments[0] });
  assert.equal(v.status, 201, v.text);
  ids.validation = v.json.id;
  const scenario = (await api(server.base, 'GET', '/api/scenarios/paperC-omni-square')).json;
  const c = await api(server.base, 'POST', '/api/calibrations', {
    friction: 'contact', objective: 'means',
    cases: [{ robot: 'paperC-omni-square', sample_hz: 100, measured: { mean_abs_current_a: [0.58, 0.5, 0.48, 0.6], uncertainty_a: 0.0108 } },
      { experiment_id: ids.experiments[1], robot: 'paperC-omni-square', trajectory: scenario.trajectory, sample_hz: 100,
        label: 'the_second_log_of_the_hall_B_session_with_the_replaced_wheels_and_a_long_label' }],
    parameters: [{ path: 'friction.mu_roller', min: 0, max: 0.3, start: 0.04 }],
    options: { max_iterations: 5 },
  });
  assert.equal(c.status, 202, c.text);
  ids.calibration = c.json.id;
  await waitFor(server.base, `/api/calibrations/${ids.calibration}`, (r) => ['done', 'failed'].includes(r.status), 120_000);
});

after(async () => {
  await browser?.close();
  await server?.stop();
});

/** What sticks out sideways: the document's overflow and every element past the right edge
 * that no scrolling (or clipping) box of its own holds. */
function sideways(page) {
  return page.evaluate(() => {
    const width = window.innerWidth;
    const doc = document.scrollingElement;
    const held = (el) => {
      for (let p = el.parentElement; p && p !== document.body; p = p.parentElement) {
        const o = getComputedStyle(p).overflowX;
        if (o === 'auto' || o === 'scroll' || o === 'hidden' || o === 'clip') return true;
      }
      return false;
    };
    const out = [];
    for (const el of document.body.querySelectorAll('*')) {
      const r = el.getBoundingClientRect();
      // Nothing drawn, or wholly off screen on purpose (the skip link until focused).
      if (!r.width || !r.height || r.right <= 0) continue;
      if ((r.right > width + 1 || r.left < -1) && !held(el)) {
        out.push(`${el.tagName.toLowerCase()}${el.id ? `#${el.id}` : ''}${el.className && typeof el.className === 'string' ? `.${el.className.split(' ').join('.')}` : ''} [${Math.round(r.left)}, ${Math.round(r.right)}]`);
      }
    }
    return { scrollWidth: doc.scrollWidth, innerWidth: width, out: out.slice(0, 12) };
  });
}

test('at 390 px the experiments pages fit the width with long names, validations and calibrations stored', async () => {
  const page = await newPage(browser.context);
  await page.setViewportSize({ width: 390, height: 844 });
  const pages = [
    ['experiments', '#/experiments'],
    ['experiment', `#/experiments?id=${ids.experiments[0]}`],
    ['validation', `#/validations/${ids.validation}`],
    ['calibration', `#/calibrations/${ids.calibration}`],
  ];
  const failures = [];
  for (const [what, hash] of pages) {
    await openPage(page, server.base, '#/runs');
    await openPage(page, server.base, hash);
    await page.waitForTimeout(1500); // plots and tables drawn
    if (what === 'experiment') assert.ok((await page.textContent('main')).includes(NAMES[0]), 'the log is shown');
    const seen = await sideways(page);
    await screenshot(page, `narrow-390-${what}`);
    if (seen.scrollWidth > seen.innerWidth || seen.out.length) failures.push(`${what}: ${JSON.stringify(seen)}`);
  }
  // The list shows the long names (not hidden to make them fit).
  await openPage(page, server.base, '#/runs');
  await openPage(page, server.base, '#/experiments');
  const text = await page.textContent('main');
  assert.ok(text.includes(NAMES[0]) || text.includes(NAMES[0].replace(/\.csv$/, '')), 'the long name is listed');
  assert.deepEqual(failures, []);
  page.assertNoErrors();
  await page.close();
});
