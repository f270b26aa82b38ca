// The dashboard as a lab tool (issue 15), second part: the validation's residual and
// scatter plots, the comparisons list, the upload preview plot, the edit form's choices
// and drawing, the served model description, keyboard legends and wheel zoom.
import assert from 'node:assert/strict';
import { after, before, test } from 'node:test';
import { api, launchBrowser, newPage, openPage, screenshot, startServer, waitFor } from '../harness.mjs';

const OMNI = 'paperC-omni-square';
let server;
let browser;
let doneRun;

before(async () => {
  server = await startServer();
  browser = await launchBrowser();
  const created = await api(server.base, 'POST', '/api/runs', { scenario: OMNI });
  assert.equal(created.status, 202, created.text);
  doneRun = created.json.id;
  await waitFor(server.base, `/api/runs/${doneRun}`, (r) => r.status === 'done', 120_000);
});

after(async () => {
  await browser?.close();
  await server?.stop();
});

/** A log of a run's own currents × GAIN with a small ripple, as a plain CSV. */
const GAIN = 1.05;
async function logOf(runId) {
  const series = await api(server.base, 'GET', `/api/runs/${runId}/series?format=json`);
  assert.equal(series.status, 200, series.text);
  const d = series.json.data;
  const lines = ['t_s,M1 [A],M2 [A],M3 [A],M4 [A]'];
  for (let k = 0; k < d.t_s.length; k += 2) {
    const cells = [d.t_s[k].toFixed(4)];
    for (let m = 1; m <= 4; m++) cells.push((d[`i${m}`][k] * GAIN + 0.01 * Math.sin(k / 5 + m)).toFixed(5));
    lines.push(cells.join(','));
  }
  return `${lines.join('\n')}\n`;
}

async function validationOf(runId) {
  const response = await fetch(`${server.base}/api/experiments?name=lab`, { method: 'POST', headers: { 'Content-Type': 'text/csv' }, body: await logOf(runId) });
  const experiment = await response.json();
  assert.equal(response.status, 201, JSON.stringify(experiment));
  const v = await api(server.base, 'POST', '/api/validations', { run_id: runId, experiment_id: experiment.id });
  assert.equal(v.status, 201, v.text);
  return v.json;
}

/** No page-wide horizontal scroll at 420 px and 1440 px; a screenshot of each. */
export async function fitsBothWidths(page, name) {
  for (const width of [420, 1440]) {
    await page.setViewportSize({ width, height: 900 });
    await page.waitForFunction((w) => window.innerWidth === w, width);
    await page.evaluate(() => new Promise((r) => requestAnimationFrame(() => requestAnimationFrame(r))));
    const { scroll, inner } = await page.evaluate(() => ({ scroll: document.scrollingElement.scrollWidth, inner: window.innerWidth }));
    assert.ok(scroll <= inner, `${name} at ${width} px: scrollWidth ${scroll} > innerWidth ${inner}`);
    if (width === 1440) {
      // Nothing clipped at 1440 px: no table needs its own scroll box there.
      const clipped = await page.evaluate(() => [...document.querySelectorAll('.table-scroll, table.data')]
        .filter((el) => el.scrollWidth > el.clientWidth + 1 && getComputedStyle(el).overflowX !== 'visible')
        .map((el) => `${el.id || el.querySelector('table')?.id || el.className}: ${el.scrollWidth} > ${el.clientWidth}`));
      assert.deepEqual(clipped, [], `${name} at 1440 px`);
    }
    await screenshot(page, `${name}-${width}`);
  }
  await page.setViewportSize({ width: 1280, height: 900 });
}

test('a validation shows the residual per motor in the overlays\' window and a measured-vs-simulated scatter with y = x and r', async () => {
  const v = await validationOf(doneRun);
  const page = await newPage(browser.context);
  await openPage(page, server.base, `#/validations/${v.id}`);
  await page.locator('#residual-plot canvas').first().waitFor();
  await page.locator('#overlay-M4 canvas').first().waitFor();

  // The residual is measured − simulated of the overlays, sample by sample, for each motor.
  const check = async () => page.evaluate(() => {
    const u = document.getElementById('residual-plot').uplot;
    const res = u.data;
    let worst = 0;
    const labels = u.series.slice(1).map((s) => s.label);
    for (let m = 1; m < res.length; m++) {
      const ov = document.getElementById(`overlay-${labels[m - 1]}`).uplot.data;
      if (ov[0].length !== res[0].length) return { mismatch: `${labels[m - 1]}: ${ov[0].length} vs ${res[0].length} samples` };
      for (let k = 0; k < ov[0].length; k++) {
        if (ov[0][k] !== res[0][k]) return { mismatch: `time ${k}` };
        worst = Math.max(worst, Math.abs(res[m][k] - (ov[1][k] - ov[2][k])));
      }
    }
    return { worst, labels, samples: res[0].length };
  });
  let r = await check();
  assert.equal(r.mismatch, undefined, r.mismatch);
  // One residual per motor, and the total's (the log has both).
  assert.deepEqual(r.labels, [...v.motors.map((m) => m.motor), 'total']);
  assert.ok(r.worst < 1e-12, `residual = measured − simulated: ${r.worst}`);

  // It follows a zoom of an overlay (one time window for the page), and is still measured −
  // simulated of the window the server sent it (the residual plot is wider: more points).
  const windows = [];
  page.on('response', (resp) => {
    if (resp.url().includes(`/api/validations/${v.id}/series`) && resp.url().includes('from_s=')) windows.push(resp.json());
  });
  await page.locator('#overlay-M2').getByRole('button', { name: 'Zoom in' }).click();
  const ids = ['overlay-M1', 'overlay-M2', 'overlay-M3', 'overlay-M4', 'overlay-total', 'residual-plot'];
  await page.waitForFunction((list) => list.every((id) => document.getElementById(id).dataset.from !== undefined
    && document.getElementById(id).dataset.from === document.getElementById('overlay-M2').dataset.from
    && document.getElementById(id).dataset.to === document.getElementById('overlay-M2').dataset.to), ids);
  const bodies = await Promise.all(windows);
  const drawn = await page.evaluate(() => {
    const u = document.getElementById('residual-plot').uplot;
    return { data: u.data, labels: u.series.slice(1).map((x) => x.label) };
  });
  const body = bodies.find((b) => b.data.t_s.length === drawn.data[0].length && b.data.t_s.every((t, k) => t === drawn.data[0][k]));
  assert.ok(body, `the residual's window among ${bodies.length} answers`);
  const from = Number(await page.locator('#residual-plot').getAttribute('data-from'));
  const to = Number(await page.locator('#residual-plot').getAttribute('data-to'));
  assert.ok(from > 0 && body.data.t_s[0] >= from - 1e-6 && body.data.t_s.at(-1) <= to + 1e-6, `a zoomed window ${from}..${to}`);
  drawn.labels.forEach((motor, k) => {
    const measured = body.data[`${motor}_measured_a`];
    const simulated = body.data[`${motor}_simulated_a`];
    for (let i = 0; i < measured.length; i++) {
      assert.ok(Math.abs(drawn.data[k + 1][i] - (measured[i] - simulated[i])) < 1e-12, `${motor} at ${body.data.t_s[i]} s`);
    }
  });

  // The scatter: equal axes, the y = x line on the diagonal, r per motor as the API has it.
  const scatter = await page.evaluate(() => {
    const line = document.getElementById('scatter-identity');
    const [x1, y1, x2, y2] = ['x1', 'y1', 'x2', 'y2'].map((a) => Number(line.getAttribute(a)));
    const motors = {};
    for (const g of document.querySelectorAll('#scatter-plot g[data-motor]')) {
      motors[g.dataset.motor] = [...g.querySelectorAll('circle')].map((c) => [Number(c.getAttribute('cx')), Number(c.getAttribute('cy'))]);
    }
    const rs = Object.fromEntries([...document.querySelectorAll('#scatter-r li')].map((li) => [li.dataset.motor, li.textContent]));
    return { x1, y1, x2, y2, motors, rs };
  });
  assert.ok(Math.abs((scatter.x2 - scatter.x1) + (scatter.y2 - scatter.y1)) < 0.2, `y = x is the diagonal: ${JSON.stringify(scatter)}`);
  for (const m of v.motors) {
    const pts = scatter.motors[m.motor];
    assert.ok(pts && pts.length > 100, `${m.motor}: ${pts?.length} points`);
    // The log is the simulated current × GAIN (+ 10 mA ripple): on equal axes the points lie on
    // a line of slope GAIN through the origin (pixel y grows downwards).
    const n = pts.length;
    const mx = pts.reduce((a, p) => a + p[0], 0) / n;
    const my = pts.reduce((a, p) => a + p[1], 0) / n;
    const sxy = pts.reduce((a, p) => a + (p[0] - mx) * (p[1] - my), 0);
    const sxx = pts.reduce((a, p) => a + (p[0] - mx) ** 2, 0);
    const slope = -sxy / sxx;
    assert.ok(Math.abs(slope - GAIN) < 0.03, `${m.motor}: slope ${slope} of measured against simulated`);
    assert.ok(m.pearson > 0.99, `${m.motor}: r ${m.pearson}`);
    assert.match(scatter.rs[m.motor], new RegExp(`r = ${m.pearson.toFixed(3)} \\(all aligned samples\\)`));
  }
  await fitsBothWidths(page, 'validation-residual-scatter');
  page.assertNoErrors();
});

test('the comparisons list names what each compared, its least-power row, and links to it', async () => {
  const MECANUM = 'paperC-mecanum-square';
  const page = await newPage(browser.context);
  await openPage(page, server.base, '#/comparisons');
  assert.equal(await page.getByRole('navigation').locator('[aria-current="page"]').textContent(), 'Comparisons');
  const created = [];
  for (const body of [{ scenario: OMNI, robots: [OMNI, MECANUM], label: 'square, both' }, { scenario: OMNI, robots: [MECANUM, OMNI] }]) {
    const c = await api(server.base, 'POST', '/api/comparisons', body);
    assert.equal(c.status, 202, c.text);
    created.push(await waitFor(server.base, `/api/comparisons/${c.json.id}`, (x) => !['queued', 'running'].includes(x.status), 120_000));
  }
  await page.reload();
  await page.locator('#comparisons-table').waitFor();
  const ids = await page.locator('#comparisons-table tbody tr').evaluateAll((trs) => trs.map((tr) => tr.dataset.comparisonId));
  assert.deepEqual(ids, [created[1].id, created[0].id], 'newest first');
  for (const c of created) {
    const tr = page.locator(`#comparisons-table tr[data-comparison-id="${c.id}"]`);
    assert.equal(await tr.getAttribute('data-status'), c.status);
    const best = c.rows.reduce((a, r) => (r.total_mean_power_w < a.total_mean_power_w ? r : a));
    assert.ok(c.rows.every((r) => r.total_mean_power_w >= best.total_mean_power_w));
    const cell = (await tr.locator('[data-col="least_power"]').textContent()).replace(/\u00a0/g, ' ');
    assert.ok(cell.startsWith(`${best.architecture}: `), cell);
    assert.ok(Math.abs(parseFloat(cell.split(': ')[1]) - best.total_mean_power_w) <= 0.0005 * best.total_mean_power_w + 1e-9, `${cell} vs ${best.total_mean_power_w}`);
    assert.equal(await tr.locator('[data-col="rows"]').textContent(), c.rows.map((r) => r.architecture).join(', '));
    assert.equal(await tr.locator('[data-col="differs"]').textContent(), c.differs.length ? `no: ${c.differs.join(', ')} differ`.replace('sample_hz', 'sample rate').replace('mode', 'driving mode').replace('friction', 'friction law') : 'yes');
  }
  assert.equal(await page.locator(`tr[data-comparison-id="${created[0].id}"] [data-col="label"]`).textContent(), 'square, both');
  await fitsBothWidths(page, 'comparisons-list');
  await page.locator(`tr[data-comparison-id="${created[0].id}"] a`).click();
  await page.waitForURL((url) => url.hash === `#/comparisons/${created[0].id}`);
  await page.locator('#comparison-verdict').waitFor();
  page.assertNoErrors();
});

test('the upload preview plots the whole log before storing, and reads a preamble with "Lines to skip" and "Header rows"', async () => {
  // 6000 samples at 1 kHz in mA after a preamble line as wide as the header.
  const N = 6000;
  const value = (k, m) => Math.round(1000 * m * Math.sin((2 * Math.PI * k) / 1500 + m) + (k === 4321 && m === 2 ? 2500 : 0));
  const lines = ['rig 7,mecanum,floor tiles,2026-05-01,ok', 'time [ms],M1 [mA],M2 [mA],M3 [mA],M4 [mA]'];
  for (let k = 0; k < N; k++) lines.push([k, 1, 2, 3, 4].map((m, j) => (j === 0 ? k : value(k, m))).join(','));
  const before = (await api(server.base, 'GET', '/api/experiments?limit=1000')).json.items.length;
  const page = await newPage(browser.context);
  await openPage(page, server.base, '#/experiments');
  // A bad option is refused next to its field, before anything is sent.
  await page.locator('#log-skip-rows').fill('-1');
  const previews = [];
  page.on('request', (r) => { if (r.url().includes('/api/experiments/preview')) previews.push(r); });
  await page.locator('#log-file').setInputFiles({ name: 'rig7.csv', mimeType: 'text/csv', buffer: Buffer.from(lines.join('\n')) });
  await page.locator('.field-error[data-path="meta.skip_rows"]').waitFor();
  assert.match(await page.locator('.field-error[data-path="meta.skip_rows"]').textContent(), /whole number/);
  assert.equal(previews.length, 0, 'nothing sent with a bad option');

  await page.locator('#log-skip-rows').fill('1');
  await page.locator('#log-header-rows').fill('1');
  await page.locator('#reread-log').click();
  await page.locator('#preview-currents canvas').first().waitFor();
  assert.equal(await page.locator('#role-M1').inputValue(), 'M1 [mA]', 'the names come from the line after the preamble');
  assert.equal(await page.locator('#role-time').inputValue(), 'time [ms]');
  const answer = await (await previews.at(-1).response()).json();
  assert.deepEqual(answer.header_rows, [lines[1].split(',')], 'one header row, the one after the skipped line');

  // The plot holds the log's own values in SI units (mA → A, ms → s), every channel's peak.
  const drawn = await page.evaluate(() => {
    const u = document.getElementById('preview-currents').uplot;
    return { data: u.data, labels: u.series.slice(1).map((s) => s.label), status: document.querySelector('#preview-currents .plot-status').textContent };
  });
  assert.deepEqual(drawn.labels, ['M1', 'M2', 'M3', 'M4']);
  assert.ok(drawn.data[0].length < N && drawn.data[0].length > 500, `downsampled: ${drawn.data[0].length}`);
  assert.match(drawn.status, /of 6,000 samples shown/);
  for (let i = 0; i < drawn.data[0].length; i++) {
    const k = Math.round(drawn.data[0][i] * 1000);
    assert.ok(Math.abs(drawn.data[0][i] - k / 1000) < 1e-9, `time ${drawn.data[0][i]} s is a sample's`);
    for (let m = 1; m <= 4; m++) assert.ok(Math.abs(drawn.data[m][i] - value(k, m) / 1000) < 1e-9, `M${m} at ${k} ms`);
  }
  for (let m = 1; m <= 4; m++) {
    const all = Array.from({ length: N }, (_, k) => value(k, m) / 1000);
    assert.ok(Math.abs(Math.max(...drawn.data[m]) - Math.max(...all)) < 1e-9, `M${m}'s maximum kept`);
    assert.ok(Math.abs(Math.min(...drawn.data[m]) - Math.min(...all)) < 1e-9, `M${m}'s minimum kept`);
  }
  // The spike of M2 at 4.321 s is in the plot.
  assert.ok(drawn.data[0].some((t, i) => Math.abs(t - 4.321) < 1e-9 && drawn.data[2][i] > 2), 'the one-sample spike is drawn');
  assert.equal((await api(server.base, 'GET', '/api/experiments?limit=1000')).json.items.length, before, 'nothing stored by the preview');
  await fitsBothWidths(page, 'upload-preview');

  // Stored with the same options: the server reads the names after the preamble too.
  await page.locator('#store-log').click();
  await page.waitForFunction(() => location.hash.startsWith('#/experiments?id='));
  const id = decodeURIComponent(new URL(page.url()).hash.split('id=')[1]);
  const stored = (await api(server.base, 'GET', `/api/experiments/${id}`)).json;
  assert.equal(stored.samples, N);
  assert.equal(stored.columns.M1, 'M1 [mA]');
  page.assertNoErrors();
});

test('"As shipped" draws the robot\'s wheels and rollers and the path; the edit form offers layout, segment and mode as selects', async () => {
  const MECANUM = 'paperC-mecanum-square';
  const scenario = (await api(server.base, 'GET', `/api/scenarios/${MECANUM}`)).json;
  const page = await newPage(browser.context);
  await openPage(page, server.base, `#/new?scenario=${MECANUM}`);
  await page.locator('#robot-drawing svg').waitFor();
  const wheels = await page.locator('#robot-drawing g.wheel').evaluateAll((gs) => gs.map((g) => ({
    motor: g.dataset.motor, x: Number(g.dataset.x), y: Number(g.dataset.y), gamma: Number(g.dataset.gammaDeg), beta: Number(g.dataset.betaDeg),
    rollers: [...g.querySelectorAll('line.roller')].map((l) => ['x1', 'y1', 'x2', 'y2'].map((a) => Number(l.getAttribute(a)))),
  })));
  // MODEL.md 1: M1 front-left (+lx, +ly), M2 front-right, M3 rear-left, M4 rear-right;
  // the Mecanum layout's rollers γ = (−45°, +45°, +45°, −45°), β = 0.
  const { lx_m: lx, ly_m: ly } = scenario.robot.layout;
  assert.deepEqual(wheels.map((w) => [w.motor, w.x, w.y, w.gamma, w.beta]),
    [['M1', lx, ly, -45, 0], ['M2', lx, -ly, 45, 0], ['M3', -lx, ly, 45, 0], ['M4', -lx, -ly, -45, 0]]);
  for (const w of wheels) {
    assert.ok(w.rollers.length >= 3, `${w.motor} draws its rollers`);
    // Screen (sx, sy) = (−y, −x): each roller line lies along u = cos γ · a + sin γ · d.
    const g = (w.gamma * Math.PI) / 180;
    const u = [Math.sin(g), Math.cos(g)]; // d = (1, 0), a = (0, 1) for β = 0
    for (const [x1, y1, x2, y2] of w.rollers) {
      const body = [-(y2 - y1), -(x2 - x1)];
      const cross = body[0] * u[1] - body[1] * u[0];
      assert.ok(Math.abs(cross) < 1e-9 * Math.hypot(...body) + 1e-12, `${w.motor}: roller along u`);
    }
  }
  // The path drawn spans what a run of the same trajectory drives (its x_m, y_m).
  const run = await api(server.base, 'POST', '/api/runs', { scenario: MECANUM });
  await waitFor(server.base, `/api/runs/${run.json.id}`, (r) => r.status === 'done', 120_000);
  const series = (await api(server.base, 'GET', `/api/runs/${run.json.id}/series?format=json&max_points=2000`)).json.data;
  const box = await page.locator('#path-drawing svg').evaluate((s) => ({ minX: Number(s.dataset.minX), maxX: Number(s.dataset.maxX), minY: Number(s.dataset.minY), maxY: Number(s.dataset.maxY) }));
  const near = (a, b, what) => assert.ok(Math.abs(a - b) < 1e-3, `${what}: drawn ${a}, driven ${b}`);
  near(box.minX, Math.min(...series.x_m), 'min x'); near(box.maxX, Math.max(...series.x_m), 'max x');
  near(box.minY, Math.min(...series.y_m), 'min y'); near(box.maxY, Math.max(...series.y_m), 'max y');
  assert.equal(await page.locator('#path-drawing circle.stop').count(), scenario.trajectory.segments.length);
  await fitsBothWidths(page, 'new-as-shipped-drawing');

  // Edited: the layout type, each segment's type and the mode are selects.
  await page.getByLabel('Edited below').check();
  const layoutType = page.locator('select[data-path="robot.layout.type"]');
  assert.deepEqual(await layoutType.locator('option').allTextContents(), ['mecanum_rect', 'skid_rect', 'omni_x', 'omni_ring']);
  assert.equal(await layoutType.inputValue(), 'mecanum_rect');
  assert.equal(await page.locator('select[data-path="trajectory.mode"]').inputValue(), 'omni');
  assert.equal(await page.locator('select[data-path="trajectory.segments[0].type"]').inputValue(), 'line');
  // Another layout brings its own fields; the wheels keep their distance from the centre.
  await layoutType.selectOption('omni_x');
  const mount = page.locator('input[data-path="robot.layout.mount_radius_m"]');
  await mount.waitFor();
  assert.ok(Math.abs(Number(await mount.inputValue()) - Math.hypot(lx, ly)) < 1e-12);
  assert.equal(await page.locator('input[data-path="robot.layout.lx_m"]').count(), 0);
  await page.locator('select[data-path="trajectory.segments[3].type"]').selectOption('rotate');
  assert.equal(await page.locator('input[data-path="trajectory.segments[3].angle_deg"]').count(), 1);
  const answered = page.waitForResponse((r) => r.url().endsWith('/api/runs') && r.request().method() === 'POST');
  await page.getByRole('button', { name: 'Launch the run' }).click();
  const response = await answered;
  assert.equal(response.status(), 202, await response.text());
  const sent = JSON.parse(response.request().postData());
  assert.equal(sent.robot.layout.type, 'omni_x');
  assert.deepEqual(sent.trajectory.segments[3], { type: 'rotate', angle_deg: 90 });
  page.assertNoErrors();
});

test('help texts link to the served model description, whose sections exist; no page names MODEL.md', async () => {
  const v = await validationOf(doneRun);
  const page = await newPage(browser.context);
  const links = new Set();
  for (const hash of ['#/runs', '#/new', `#/runs/${doneRun}`, '#/comparisons', '#/experiments', '#/validations', `#/validations/${v.id}`, '#/calibrations', '#/decision']) {
    await openPage(page, server.base, hash);
    const text = await page.locator('main').innerText();
    assert.doesNotMatch(text, /MODEL\.md/, `${hash} names a file the user does not have`);
    for (const href of await page.locator('main a.doc-link').evaluateAll((as) => as.map((a) => a.getAttribute('href')))) links.add(href);
  }
  assert.ok(links.size >= 6, [...links].join(' '));
  await page.goto(`${server.base}/docs/model`);
  for (const href of links) {
    assert.match(href, /^\/docs\/model#[\w-]+$/);
    const id = href.split('#')[1];
    assert.equal(await page.locator(`section[id="${id}"] h2`).count(), 1, `${href} has its section`);
  }
  // Every entry of the table of contents leads to a section.
  for (const href of await page.locator('.docs-toc a').evaluateAll((as) => as.map((a) => a.getAttribute('href')))) {
    assert.equal(await page.locator(`section${href}`).count(), 1, href);
  }
  await fitsBothWidths(page, 'docs-model');
  // And the dashboard's navigation leads there.
  await openPage(page, server.base, '#/runs');
  await page.getByRole('navigation').getByRole('link', { name: 'Model', exact: true }).click();
  await page.waitForURL((url) => url.pathname === '/docs/model');
  assert.equal(await page.locator('h1').textContent(), 'How the model works');
  page.assertNoErrors();
});

test('plots: legend entries are keyboard switches, the wheel zooms about the pointer for the whole page once the plot is clicked (and scrolls the page before), the cursor is synchronised', async () => {
  const page = await newPage(browser.context);
  await openPage(page, server.base, `#/runs/${doneRun}`);
  const ids = ['plot-currents', 'plot-power', 'plot-energy', 'plot-wheel-speeds', 'plot-torques'];
  for (const id of ids) await page.locator(`#${id} canvas`).first().waitFor();

  // Tab from the last toolbar button reaches the legend; Space and Enter toggle a series.
  const switches = page.locator('#plot-currents .u-legend [role="switch"]');
  assert.equal(await switches.count(), 4);
  await page.locator('#plot-currents').getByRole('button', { name: 'PNG' }).focus();
  await page.keyboard.press('Tab');
  const shown = (k) => page.evaluate((i) => document.getElementById('plot-currents').uplot.series[i].show, k);
  assert.equal(await page.evaluate(() => document.activeElement.getAttribute('role')), 'switch');
  assert.equal(await switches.nth(0).evaluate((el) => el === document.activeElement), true, 'the first series is next in the tab order');
  assert.equal(await switches.nth(0).getAttribute('aria-checked'), 'true');
  await page.keyboard.press(' ');
  assert.equal(await shown(1), false);
  assert.equal(await switches.nth(0).getAttribute('aria-checked'), 'false');
  await page.keyboard.press('Tab');
  await page.keyboard.press('Enter');
  assert.equal(await shown(2), false);
  await page.keyboard.press('Shift+Tab');
  await page.keyboard.press('Enter');
  assert.equal(await shown(1), true);
  assert.equal(await switches.nth(0).getAttribute('aria-checked'), 'true');
  // A mouse click on an entry is reflected the same way.
  await switches.nth(1).click();
  assert.equal(await shown(2), true);
  assert.equal(await switches.nth(1).getAttribute('aria-checked'), 'true');

  // The wheel over a plot not clicked scrolls the page (no zoom), and the plot says how
  // to zoom.
  await page.locator('#plot-power .u-over').scrollIntoViewIfNeeded();
  let over = await page.locator('#plot-power .u-over').boundingBox();
  await page.mouse.move(over.x + over.width * 0.5, over.y + over.height / 2);
  const scrollBefore = await page.evaluate(() => window.scrollY);
  const spanBefore = await page.evaluate(() => { const u = document.getElementById('plot-power').uplot; return [u.scales.x.min, u.scales.x.max]; });
  await page.mouse.wheel(0, 100);
  await page.waitForFunction((y) => window.scrollY > y, scrollBefore);
  assert.deepEqual(await page.evaluate(() => { const u = document.getElementById('plot-power').uplot; return [u.scales.x.min, u.scales.x.max]; }), spanBefore, 'no zoom');
  assert.equal(await page.locator('#plot-power .plot-status').textContent(), 'Click the plot, then the wheel zooms');

  // Clicked, one notch of the wheel over the power plot at a quarter of its width: the
  // window is 0.8 of the run, the time under the pointer stays under it, every plot follows.
  await page.locator('#plot-power .u-over').scrollIntoViewIfNeeded();
  over = await page.locator('#plot-power .u-over').boundingBox();
  await page.mouse.click(over.x + over.width * 0.25, over.y + over.height / 2);
  const before = await page.evaluate(() => { const u = document.getElementById('plot-power').uplot; return { at: u.posToVal(u.cursor.left, 'x'), min: u.scales.x.min, max: u.scales.x.max }; });
  const scrollClicked = await page.evaluate(() => window.scrollY);
  await page.mouse.wheel(0, -100);
  await page.waitForFunction((list) => list.every((id) => document.getElementById(id).dataset.from !== undefined
    && document.getElementById(id).dataset.from === document.getElementById('plot-power').dataset.from), ids);
  const from = Number(await page.locator('#plot-power').getAttribute('data-from'));
  const to = Number(await page.locator('#plot-power').getAttribute('data-to'));
  const span = before.max - before.min;
  assert.ok(Math.abs((to - from) - 0.8 * span) < 1e-9 * span, `${from}..${to} of ${before.min}..${before.max}`);
  assert.ok(Math.abs((before.at - from) / (to - from) - (before.at - before.min) / span) < 1e-9, 'the pointer keeps its place on the axis');
  const scales = await page.evaluate((list) => list.map((id) => { const u = document.getElementById(id).uplot; return [u.scales.x.min, u.scales.x.max]; }), ids);
  for (const s of scales) assert.deepEqual(s, [from, to]);
  assert.equal(await page.evaluate(() => window.scrollY), scrollClicked, 'the zooming wheel does not scroll the page');

  // The cursor over one plot shows at the same time on the others (uPlot cursor.sync).
  await page.locator('#plot-currents .u-over').scrollIntoViewIfNeeded();
  const cur = await page.locator('#plot-currents .u-over').boundingBox();
  await page.mouse.move(cur.x + cur.width * 0.6, cur.y + cur.height / 2);
  await page.waitForFunction((list) => list.every((id) => document.getElementById(id).uplot.cursor.left > 0), ids);
  const times = await page.evaluate((list) => list.map((id) => { const u = document.getElementById(id).uplot; return { t: u.posToVal(u.cursor.left, 'x'), px: (u.scales.x.max - u.scales.x.min) / u.over.clientWidth }; }), ids);
  for (const { t, px } of times) assert.ok(Math.abs(t - times[0].t) <= 1.5 * px, `cursor times ${JSON.stringify(times)}`);
  assert.ok(Math.abs(times[0].t - (from + 0.6 * (to - from))) <= 2 * times[0].px, 'at the pointer');
  page.assertNoErrors();
});

test('every page fits 420 px and 1440 px without page-wide scrolling (a screenshot of each)', async () => {
  const v = await validationOf(doneRun);
  const run = (await api(server.base, 'GET', `/api/runs/${doneRun}`)).json;
  const comparison = await api(server.base, 'POST', '/api/comparisons', { scenario: OMNI, robots: [OMNI, 'paperC-mecanum-square'] });
  const c = await waitFor(server.base, `/api/comparisons/${comparison.json.id}`, (x) => !['queued', 'running'].includes(x.status), 120_000);
  const calibration = await api(server.base, 'POST', '/api/calibrations', {
    model: 'quasi_static', objective: 'means',
    cases: [{ robot: OMNI, measured: { mean_abs_current_a: run.summary.motors.map((m) => 1.05 * m.mean_abs_current_a), uncertainty_a: 0.02 } }],
    parameters: [{ path: 'friction.mu_roller', min: 0, max: 0.3, start: 0.02 }],
  });
  assert.equal(calibration.status, 202, calibration.text);
  await waitFor(server.base, `/api/calibrations/${calibration.json.id}`, (x) => !['queued', 'running'].includes(x.status), 120_000);
  const sweep = await api(server.base, 'POST', '/api/sweeps', { base: { scenario: OMNI, sample_hz: 100 }, grid: { 'robot.mass_kg': [20, 30], supply_v: [12, 24] } });
  assert.equal(sweep.status, 202, sweep.text);
  await waitFor(server.base, `/api/sweeps/${sweep.json.id}?rows=false`, (x) => !['queued', 'running'].includes(x.status), 120_000);
  const pages = [
    ['runs', '#/runs', '#runs-table'],
    ['run', `#/runs/${doneRun}`, '#plot-torques canvas'],
    ['new', '#/new', '#robot-drawing svg'],
    ['comparisons', '#/comparisons', '#comparisons-table'],
    ['comparison-page', `#/comparisons/${c.id}`, '#comparison-verdict'],
    ['experiments', '#/experiments', '#experiments-table'],
    ['experiment', `#/experiments?id=${v.experiment_id}`, '#currents-plot canvas'],
    ['validations', '#/validations', '#validation-form'],
    ['validation', `#/validations/${v.id}`, '#scatter-plot'],
    ['calibrations', '#/calibrations', 'main form'],
    ['calibration', `#/calibrations/${calibration.json.id}`, '#cal-status'],
    ['decision', '#/decision', '.decision-result'],
    ['sweeps', '#/sweeps', '#sweeps-table'],
    ['sweep-new', '#/sweeps/new', '#sweep-form .sweep-row'],
    // Its results table (40 columns, up to 100 000 rows) scrolls in its own box by design
    // (.sweep-table-box, both ways); the page itself must not.
    ['sweep', `#/sweeps/${sweep.json.id}`, '#sweep-plot canvas'],
    ['not-found', '#/nowhere', '.error-state'],
  ];
  const page = await newPage(browser.context);
  for (const [name, hash, ready] of pages) {
    await page.goto(`${server.base}/`);
    await openPage(page, server.base, hash);
    await page.locator(ready).first().waitFor();
    await fitsBothWidths(page, `page-${name}`);
  }
  await page.goto(`${server.base}/docs/model`);
  await fitsBothWidths(page, 'page-docs-model');
  page.assertNoErrors();
});
