// The Decision page (paper B): the fuzzy choice follows the sliders and shows what the API
// computes; the cost table of the modes equals POST /api/cost; the skid-steer's omni
// refusal is a message; the mode plan shows its segments and totals.
import assert from 'node:assert/strict';
import { after, before, test } from 'node:test';
import { api, launchBrowser, newPage, openPage, recordPerf, screenshot, startServer } from '../harness.mjs';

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

const INPUTS = ['precision', 'energy', 'maneuverability', 'time'];

/** What the page shows of the decision: inputs, outputs, recommendation, rules. */
async function shown(page) {
  return page.evaluate((names) => {
    const inputs = Object.fromEntries(names.map((n) => [n, Number(document.querySelector(`input[name="${n}-value"]`).value)]));
    const out = (o) => document.querySelector(`[data-output="${o}"]`).textContent;
    const rules = [...document.querySelectorAll('#decision-rules tbody tr')].map((tr) => ({
      id: Number(tr.querySelector('[data-col="id"]').textContent),
      text: tr.querySelector('[data-col="text"]').textContent,
      strength: tr.querySelector('.strength-value').textContent,
      fired: tr.classList.contains('fired'),
    }));
    return {
      inputs,
      differential: out('differential_drive'),
      omni: out('omni_drive'),
      recommendation: document.getElementById('decision-recommendation').dataset.recommendation,
      pending: document.querySelector('.decision-fuzzy').dataset.pending,
      decidedFor: JSON.parse(document.querySelector('.decision-result').dataset.inputs || 'null'),
      rules,
    };
  }, INPUTS);
}

/** Waits until the page's decision has settled for the inputs it shows. */
async function settled(page, predicate = () => true) {
  const until = Date.now() + 10_000;
  for (;;) {
    const s = await shown(page);
    if (s.pending === 'false' && predicate(s)) return s;
    if (Date.now() > until) throw new Error(`the decision did not settle: ${JSON.stringify(s)}`);
    await page.waitForTimeout(30);
  }
}

function assertMatchesApi(s, d, system) {
  assert.deepEqual(s.decidedFor, s.inputs, 'the result shown is for the inputs shown');
  const fmt = (v) => (v === null ? 'no rule fired' : v.toFixed(3));
  assert.equal(s.differential, fmt(d.differential_drive));
  assert.equal(s.omni, fmt(d.omni_drive));
  assert.equal(s.recommendation, d.recommendation);
  assert.equal(s.rules.length, d.rules.length);
  // Sorted by strength, and every rule's strength as the API computed it.
  const byId = new Map(d.rules.map((r) => [r.id, r.strength]));
  for (const r of s.rules) {
    assert.equal(r.strength, byId.get(r.id).toFixed(3), `rule ${r.id}`);
    assert.equal(r.fired, byId.get(r.id) > 0, `rule ${r.id} greyed iff it did not fire`);
  }
  for (let k = 1; k < s.rules.length; k++) assert.ok(Number(s.rules[k - 1].strength) >= Number(s.rules[k].strength), 'sorted by strength');
  // The text is the system's rule in words.
  for (const r of s.rules) {
    const rule = system.rules.find((x) => x.id === r.id);
    for (const clause of [...rule.if, ...rule.then]) {
      assert.ok(r.text.includes(`${clause.variable.replace(/_/g, ' ')} is ${clause.term.toLowerCase()}`), `${r.text} names ${clause.variable}`);
    }
    assert.match(r.text, /^IF .* THEN /);
  }
}

test('the sliders drive the fuzzy decision, which shows what POST /api/decisions returns', async () => {
  const page = await newPage(browser.context);
  const system = (await api(server.base, 'GET', '/api/decisions/system')).json;
  // The page opens on an example where rules fire (issue 15); this test starts at 0.5.
  await openPage(page, server.base, '#/decision?precision=0.5&energy=0.5&maneuverability=0.5&time=0.5');
  let s = await settled(page);
  // At 0.5 everywhere no rule fires (every term is 0 at 0.5): outputs undefined.
  let d = (await api(server.base, 'POST', '/api/decisions', s.inputs)).json;
  assertMatchesApi(s, d, system);
  assert.equal(s.recommendation, 'undecided');
  assert.equal(s.omni, 'no rule fired');
  assert.equal(await page.locator('svg.mf-chart').count(), 4 + 2, 'a membership chart per input and output');

  // Keyboard: maneuverability to the end (End key) → rule 7 fires fully, omni wins.
  const maneuver = page.getByRole('slider', { name: 'Maneuverability' });
  await maneuver.focus();
  const started = Date.now();
  await page.keyboard.press('End');
  s = await settled(page, (x) => x.inputs.maneuverability === 1 && x.recommendation !== 'undecided');
  recordPerf('decision_slider_to_recommendation', { ms: Date.now() - started });
  d = (await api(server.base, 'POST', '/api/decisions', s.inputs)).json;
  assertMatchesApi(s, d, system);
  assert.equal(s.recommendation, 'omni');
  const live = page.getByRole('status').filter({ hasText: 'Recommendation' });
  assert.match(await live.textContent(), /Omni drive/);

  // Arrow keys on precision: 0.5 + 20 steps of 0.01 = 0.7.
  await page.getByRole('slider', { name: 'Precision' }).focus();
  for (let k = 0; k < 20; k++) await page.keyboard.press('ArrowRight');
  s = await settled(page, (x) => Math.abs(x.inputs.precision - 0.7) < 1e-9);
  d = (await api(server.base, 'POST', '/api/decisions', s.inputs)).json;
  assertMatchesApi(s, d, system);

  // The number inputs: low maneuverability, high precision, energy and time → differential.
  for (const [n, v] of [['maneuverability', '0'], ['precision', '1'], ['energy', '0.9'], ['time', '0.95']]) {
    await page.getByLabel(`${n[0].toUpperCase()}${n.slice(1)} value`).fill(v);
  }
  s = await settled(page, (x) => x.inputs.time === 0.95 && x.recommendation === 'differential');
  d = (await api(server.base, 'POST', '/api/decisions', s.inputs)).json;
  assertMatchesApi(s, d, system);
  assert.equal(await page.getByRole('slider', { name: 'Time' }).inputValue(), '0.95', 'the slider follows the number');

  // Out of range: the API's 422 lands next to the field it names.
  await page.getByLabel('Energy value').fill('1.5');
  const error = page.locator('.field-error[data-path="energy"]');
  await error.waitFor();
  assert.match(await error.textContent(), /\[0, 1\]/);
  assert.equal(await page.getByLabel('Energy value').getAttribute('aria-invalid'), 'true');
  await page.getByLabel('Energy value').fill('0.9');
  await page.locator('.field-error').waitFor({ state: 'detached' });
  page.assertNoErrors([/422/]);
});

test('the cost of the modes on the paper B square equals POST /api/cost, and differential costs more', async () => {
  const page = await newPage(browser.context);
  const scenarios = (await api(server.base, 'GET', '/api/scenarios')).json.map((s) => s.name);
  const NAME = 'paperB-mecanum-square-omni';
  assert.ok(scenarios.includes(NAME), `scenarios: ${scenarios}`);
  await openPage(page, server.base, '#/decision');
  // Empty state before a scenario is chosen.
  await page.getByRole('status').filter({ hasText: 'Choose a scenario to compare' }).waitFor();
  await page.getByLabel('Scenario (robot and trajectory)').selectOption(NAME);
  await page.getByLabel('Rotation weight w_R').fill('0.1');
  const started = Date.now();
  await page.getByRole('button', { name: 'Run both modes and compare' }).click();
  await page.locator('#decision-cost-table tbody tr[data-mode="differential"]').waitFor({ timeout: 60_000 });
  recordPerf('decision_cost_comparison', { ms: Date.now() - started, scenario: NAME });

  const rows = await page.$$eval('#decision-cost-table tbody tr[data-run-id]', (trs) => trs.map((tr) => ({
    mode: tr.dataset.mode,
    runId: tr.dataset.runId,
    cost: tr.querySelector('[data-col="cost"]').textContent,
    energy: tr.querySelector('[data-col="energy_j"]').textContent,
    time: tr.querySelector('[data-col="duration_s"]').textContent,
    power: tr.querySelector('[data-col="mean_power_w"]').textContent,
    diff: tr.querySelector('[data-col="cost_diff_pct"]').textContent,
  })));
  assert.deepEqual(rows.map((r) => r.mode), ['omni', 'differential']);
  const weights = { current: 1, rotations: 0.1, time: 1 };
  const api_ = {};
  for (const r of rows) {
    const run = (await api(server.base, 'GET', `/api/runs/${r.runId}`)).json;
    assert.equal(run.status, 'done');
    assert.equal(run.request.mode, r.mode, 'the run drove the mode of its row');
    const cost = (await api(server.base, 'POST', '/api/cost', { run_id: r.runId, weights, form: 'integral' })).json;
    api_[r.mode] = cost.value;
    assertShown(r.cost, cost.value, `${r.mode} cost`);
    assertShown(r.energy, run.summary.total.energy_j, `${r.mode} energy`);
    assertShown(r.time, run.summary.duration_s, `${r.mode} time`);
    assertShown(r.power, run.summary.total.mean_power_w, `${r.mode} mean power`);
  }
  // Paper B's finding: on the square the differential mode costs more than the omni mode.
  assert.ok(api_.differential > api_.omni, `API: differential ${api_.differential} > omni ${api_.omni}`);
  const pct = ((api_.differential - api_.omni) / api_.omni) * 100;
  assert.equal(rows[1].diff.replace(/\u00a0/g, ' '), `+${pct.toFixed(1)} %`);
  assert.equal(await page.locator('.decision-verdict').getAttribute('data-cheapest'), 'omni');
  // The verdict reads once: "costs 37.9 % more", not "+37.9 % more" (issue 15).
  assert.equal((await page.locator('.decision-verdict').first().textContent()).replace(/\u00a0/g, ' '),
    `omni is the cheaper mode: differential costs ${pct.toFixed(1)} % more.`);
  const shownCosts = rows.map((r) => Number(r.cost));
  assert.ok(shownCosts[1] > shownCosts[0], 'the page shows the same ordering');

  // The mode plan for the same scenario: segments with their chosen mode and the totals.
  await page.getByLabel('Desired precision').fill('0.2');
  await page.getByLabel('Desired maneuverability').fill('0.9');
  await page.getByRole('button', { name: 'Plan the mode of each segment' }).click();
  await page.locator('#decision-plan-totals').waitFor();
  const segs = await page.$$eval('#decision-plan-segments tbody tr', (trs) => trs.map((tr) => tr.dataset.mode));
  assert.equal(segs.length, 4, 'the square has four segments');
  const plans = await page.$$eval('#decision-plan-totals tbody tr', (trs) => trs.map((tr) => ({ plan: tr.dataset.plan, cost: tr.querySelector('td').textContent })));
  const plan = (await api(server.base, 'POST', '/api/mode-plans', { scenario: NAME, precision: 0.2, maneuverability: 0.9, weights })).json;
  assert.deepEqual(segs, plan.segments.map((x) => x.mode));
  for (const p of plans) assertShown(p.cost, plan.plans[p.plan].cost, `${p.plan} plan cost`);
  // A decision that fires some rules, for the screenshot.
  await page.getByLabel('Precision value').fill('0.3');
  await page.getByLabel('Maneuverability value').fill('0.8');
  await settled(page, (x) => x.inputs.maneuverability === 0.8 && x.recommendation === 'omni');
  await screenshot(page, 'decision');
  page.assertNoErrors();
});

test('a skid-steer robot cannot drive the omni mode: the refusal is a message, the differential row is priced', async () => {
  const page = await newPage(browser.context);
  await openPage(page, server.base, '#/decision?scenario=paperB-differential-square');
  assert.equal(await page.getByLabel('Scenario (robot and trajectory)').inputValue(), 'paperB-differential-square');
  await page.getByRole('button', { name: 'Run both modes and compare' }).click();
  const refused = page.locator('#decision-cost-table tr[data-refused="true"][data-mode="omni"]');
  await refused.waitFor({ timeout: 60_000 });
  const direct = await api(server.base, 'POST', '/api/runs', { scenario: 'paperB-differential-square', mode: 'omni' });
  assert.equal(direct.status, 422);
  assert.ok((await refused.textContent()).includes(direct.json.error.message), 'the API\u2019s own message');
  const diff = page.locator('#decision-cost-table tr[data-mode="differential"][data-run-id]');
  await diff.waitFor();
  const runId = await diff.getAttribute('data-run-id');
  const cost = (await api(server.base, 'POST', '/api/cost', { run_id: runId, weights: { current: 1, rotations: 1, time: 1 }, form: 'integral' })).json;
  assertShown(await diff.locator('[data-col="cost"]').textContent(), cost.value, 'differential cost');

  // The mode planner refuses a non-holonomic robot: shown on the plan form.
  await page.getByRole('button', { name: 'Plan the mode of each segment' }).click();
  const msg = page.locator('.decision-plan-form .form-error');
  await msg.waitFor();
  assert.match(await msg.textContent(), /Mecanum or omni/);

  // A negative weight is the API's 422 next to that weight.
  await page.getByLabel('Time weight w_T').fill('-1');
  await page.getByRole('button', { name: 'Run both modes and compare' }).click();
  const err = page.locator('.field-error[data-path="weights.time"]');
  await err.waitFor();
  assert.match(await err.textContent(), /≥ 0/);
  await screenshot(page, 'decision-skid-steer');
  page.assertNoErrors([/422/]);
});

test('an API that is down is an error state, not a crash', async () => {
  const page = await newPage(browser.context);
  await page.route('**/api/scenarios', (route) => route.fulfill({ status: 503, contentType: 'application/json', body: JSON.stringify({ error: { code: 'shutting_down', message: 'the server is shutting down', details: {} } }) }));
  await page.route('**/api/decisions', (route) => route.abort('connectionrefused'));
  await openPage(page, server.base, '#/decision');
  await page.getByRole('alert').filter({ hasText: 'Could not load the scenarios' }).waitFor();
  await page.getByRole('alert').filter({ hasText: 'The decision could not be computed' }).waitFor();
  page.assertNoErrors([/503/, /ERR_CONNECTION_REFUSED|Failed to load resource/]);
});

/** The page's text equals `value` at the precision shown (its number of decimals). */
function assertShown(text, value, what) {
  const t = text.trim();
  const n = Number(t);
  assert.ok(Number.isFinite(n), `${what}: ${t} is a number`);
  const decimals = (t.split('.')[1] || '').length;
  assert.ok(Math.abs(n - value) <= 0.5 * 10 ** -decimals + 1e-12, `${what}: shown ${t}, API ${value}`);
}

test('a mode plan says per segment which criterion decided, marks a choice worse on energy and time, and can be reopened', async () => {
  const page = await newPage(browser.context);
  await openPage(page, server.base, '#/decision?scenario=paperB-mecanum-square-omni');
  await page.getByLabel('Desired precision').fill('0.5');
  await page.getByLabel('Desired maneuverability').fill('0.5');
  await page.getByRole('button', { name: 'Plan the mode of each segment' }).click();
  await page.locator('#decision-plan-totals').waitFor();
  const rows = await page.$$eval('#decision-plan-segments tbody tr', (trs) => trs.map((tr) => {
    const why = document.querySelector(`#decision-plan-reasons li[data-segment="${tr.dataset.segment}"]`);
    return { mode: tr.dataset.mode, worse: Boolean(tr.querySelector('.worse-both')), whyWorse: Boolean(why.querySelector('.worse-both')), decidedBy: why.dataset.decidedBy, why: why.textContent };
  }));
  const link = page.locator('#mode-plan-link');
  const id = (await link.getAttribute('href')).split('/').pop();
  const plan = (await api(server.base, 'GET', `/api/mode-plans/${id}`)).json;
  assert.equal(rows.length, plan.segments.length);
  plan.segments.forEach((s, k) => {
    const chosen = s[s.mode];
    const other = s[s.mode === 'omni' ? 'differential' : 'omni'];
    // The mark is the figures' own comparison, not the server's word alone.
    assert.equal(rows[k].worse, chosen.energy_j > other.energy_j && chosen.duration_s > other.duration_s, `segment ${k + 1}`);
    assert.equal(rows[k].whyWorse, rows[k].worse);
    assert.equal(rows[k].decidedBy, s.reason.decided_by.join(','));
    assert.match(rows[k].why, new RegExp(`rule ${s.reason.deciding_rule.id} `));
  });
  // The case: omni uses less energy and less time on some segment, differential is chosen.
  assert.ok(rows.some((r) => r.worse && r.mode === 'differential'), JSON.stringify(rows));
  assert.ok(await page.locator('.decision-plan-result .warnings li').filter({ hasText: 'more energy and more time' }).count() === 1);
  await screenshot(page, 'decision-plan-reasons');

  // Reopened from its link, and listed among the stored plans.
  await link.click();
  // The plan's own page, drawn (the decision page had a table of the same id).
  await page.waitForFunction((pid) => location.hash === `#/mode-plans/${pid}` && document.getElementById('main').dataset.page === 'mode-plan'
    && document.body.dataset.ready === 'true' && document.querySelector('#decision-plan-segments'), id);
  const reopened = await page.$$eval('#decision-plan-segments tbody tr', (trs) => trs.map((tr) => tr.dataset.mode));
  assert.deepEqual(reopened, plan.segments.map((s) => s.mode));
  await openPage(page, server.base, '#/mode-plans');
  await page.locator(`#mode-plans-table tr[data-plan-id="${id}"] a`).click();
  await page.waitForFunction((pid) => location.hash === `#/mode-plans/${pid}` && document.getElementById('main').dataset.page === 'mode-plan'
    && document.body.dataset.ready === 'true' && document.querySelector('#decision-plan-segments'), id);
  page.assertNoErrors();
});
