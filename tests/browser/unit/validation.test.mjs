// The validation page's pure helpers: request options, paper C's table rows, ids.
import assert from 'node:assert/strict';
import { test } from 'node:test';
import {
  addId, agreementRows, architectureRows, balanceRows, buildOptions, errorPct, overlayColumns, overlayMotors, parseIds, parseInput,
  evenIndices, pearson, residuals, scatterRange, sharedWindows,
} from '../../../web/lib/validation.js';
import { windowQuery } from '../../../web/lib/series.js';

test('the error is (measured − simulated) / measured', () => {
  assert.ok(Math.abs(errorPct(25.75, 17.88) - 30.563) < 1e-3);
  assert.equal(errorPct(0, 1), null);
  assert.equal(errorPct(null, 1), null);
});

test('options: blanks go to the server defaults, bad numbers name their field', () => {
  assert.equal(parseInput(''), undefined);
  assert.equal(parseInput('0,25'), 0.25);
  assert.ok(Number.isNaN(parseInput('x')));
  assert.deepEqual(buildOptions({ maxLagS: '0.5', filterWindowS: '0', supplyV: '' }),
    { options: { max_lag_s: 0.5, remove_offset: false, filter_window_s: 0 }, errors: [] });
  assert.deepEqual(buildOptions({ removeOffset: true, idleFromS: '0', idleToS: '0.2', supplyV: '12' }).options,
    { remove_offset: true, idle_window_s: [0, 0.2], supply_v: 12 });
  assert.deepEqual(buildOptions({ removeOffset: true }).options, { remove_offset: true });
  assert.equal(buildOptions({ removeOffset: true, idleFromS: '1', idleToS: '0.5' }).errors[0].path, 'options.idle_window_s');
  assert.equal(buildOptions({ removeOffset: true, idleFromS: '1' }).errors[0].path, 'options.idle_window_s');
  assert.equal(buildOptions({ supplyV: '0' }).errors[0].path, 'options.supply_v');
  assert.equal(buildOptions({ maxLagS: '-1' }).errors[0].path, 'options.max_lag_s');
  // The idle window is not sent without offset removal.
  assert.equal(buildOptions({ removeOffset: false, idleFromS: '0', idleToS: '1' }).options.idle_window_s, undefined);
});

const validation = {
  motors: [
    { motor: 'M1', rmse_a: 0.1, mae_a: 0.08, pearson: 0.9, bias_a: -0.01, measured_mean_abs_a: 0.5, simulated_mean_abs_a: 0.45, current_error_pct: 10, measured_power_w: 6, simulated_power_w: 5.4 },
    { motor: 'M2', rmse_a: 0.2, mae_a: 0.1, pearson: null, bias_a: 0, measured_mean_abs_a: 0.4, simulated_mean_abs_a: 0.5, current_error_pct: -25, measured_power_w: 4.8, simulated_power_w: 6 },
  ],
  total: { measured_mean_abs_a: 0.9, simulated_mean_abs_a: 0.95, current_error_pct: -5.5556, measured_power_w: 10.8, simulated_power_w: 11.4, power_error_pct: -5.5556 },
};

test('Tables 3-4 per motor, Tables 5-6 per motor with a total row', () => {
  assert.deepEqual(agreementRows(validation).map((r) => [r.motor, r.pearson]), [['M1', 0.9], ['M2', null]]);
  const rows = balanceRows(validation);
  assert.deepEqual(rows.map((r) => r.motor), ['M1', 'M2', 'total']);
  assert.ok(Math.abs(rows[0].power_error_pct - 10) < 1e-9, 'the motors’ power error is computed');
  assert.ok(Math.abs(rows[1].power_error_pct + 25) < 1e-9);
  assert.equal(rows[2].power_error_pct, -5.5556, 'the total’s is the API’s');
  assert.deepEqual(agreementRows(null), []);
});

test('Table 7 rows: the first is the baseline', () => {
  const rows = architectureRows({ rows: [
    { validation_id: 'a', architecture: 'mecanum', measured_w: 25.75, simulated_w: 24, deviation_pct: 6.8, reduction_measured_pct: 0, reduction_simulated_pct: 0 },
    { validation_id: 'b', architecture: 'omni', measured_w: 17.88, simulated_w: 17, deviation_pct: 4.9, reduction_measured_pct: 30.56, reduction_simulated_pct: 29.1 },
  ] });
  assert.equal(rows[0].reduction_measured_pct, null);
  assert.equal(rows[1].reduction_measured_pct, 30.56);
});

test('overlay columns and pasted ids', () => {
  assert.deepEqual(overlayColumns('M3'), ['M3_measured_a', 'M3_simulated_a']);
  assert.deepEqual(overlayMotors(['t_s', 'M1_measured_a', 'M1_simulated_a', 'M2_measured_a', 'total_measured_a', 'total_simulated_a']), ['M1', 'total']);
  assert.deepEqual(parseIds(' a, b\nc;a  '), ['a', 'b', 'c']);
  assert.deepEqual(addId(['a'], 'a'), ['a']);
  assert.deepEqual(addId(['a'], 'b'), ['a', 'b']);
});

test('runs are listed so that they can be told apart', async () => {
  const { runOptionLabel } = await import('../../../web/lib/validation.js');
  const a = { id: '01a27f43-aaaa', scenario: 'paperC-omni-square', label: 'floor A', created_at: '2026-12-16T14:00:01.123Z', request: { scenario: 'paperC-omni-square', model: 'dynamic' }, result: { model: 'dynamic', friction: 'contact' } };
  const b = { ...a, id: '01a27f43-bbbb', label: null, request: { scenario: 'paperC-omni-square' }, result: { model: 'quasi_static', friction: 'seed' } };
  const la = runOptionLabel(a);
  const lb = runOptionLabel(b);
  assert.notEqual(la, lb);
  for (const part of ['paperC-omni-square', 'dynamic', 'contact', '“floor A”', '2026-12-16 14:00:01 UTC', '01a27f43']) assert.ok(la.includes(part), `${part} in ${la}`);
  assert.ok(lb.includes('quasi_static') && lb.includes('seed'), lb);
  const inline = runOptionLabel({ id: 'x', request: { robot: { name: 'my bot' } }, result: {} });
  assert.ok(inline.startsWith('my bot'), inline);
});

test('a log of another robot or scenario than the run is warned about; a silent log is not', async () => {
  const { mismatchWarnings } = await import('../../../web/lib/validation.js');
  const run = { scenario: 'paperC-omni-square', request: { robot: { name: 'omni X' } } };
  assert.deepEqual(mismatchWarnings(run, { scenario: 'paperC-omni-square' }), []);
  assert.deepEqual(mismatchWarnings(run, {}), []);
  assert.equal(mismatchWarnings(run, { scenario: 'paperC-mecanum-square' }).length, 1);
  assert.match(mismatchWarnings(run, { robot: 'mecanum M' })[0], /mecanum M/);
  assert.deepEqual(mismatchWarnings(run, { robot: { name: 'omni X' } }), []);
});

test('Pearson r: ±1 on a line whatever its gain and offset, 0 for uncorrelated, null when constant', () => {
  const x = [0, 1, 2, 3, 4, 5];
  assert.ok(Math.abs(pearson(x, x.map((v) => 1.05 * v + 3)) - 1) < 1e-12);
  assert.ok(Math.abs(pearson(x, x.map((v) => -2 * v)) + 1) < 1e-12);
  // (x − 2.5) against (x − 2.5)²: symmetric about the mean, so uncorrelated.
  assert.ok(Math.abs(pearson(x, x.map((v) => (v - 2.5) ** 2))) < 1e-12);
  assert.equal(pearson(x, x.map(() => 2)), null);
  assert.equal(pearson([1], [2]), null);
  // Pairs with a missing member are left out, not counted as zero.
  assert.ok(Math.abs(pearson([0, 1, null, 3], [0, 2, 5, 6]) - 1) < 1e-12);
  // Symmetric in its arguments, and by hand: x = 1,2,3, y = 1,3,2 → r = 0.5.
  assert.ok(Math.abs(pearson([1, 2, 3], [1, 3, 2]) - 0.5) < 1e-12);
  assert.equal(pearson([1, 2, 3], [1, 3, 2]), pearson([1, 3, 2], [1, 2, 3]));
});

test('residual = measured − simulated, the scatter range square and padded, even thinning keeps the ends', () => {
  assert.deepEqual(residuals([1, 2, null], [0.5, 3, 1]), [0.5, -1, null]);
  assert.deepEqual(scatterRange([[0, 10], [5, -10]]), [-11, 11]);
  assert.deepEqual(scatterRange([[2, 2]]), [1, 3]);
  assert.deepEqual(evenIndices(3, 10), [0, 1, 2]);
  const idx = evenIndices(1001, 11);
  assert.equal(idx.length, 11);
  assert.equal(idx[0], 0);
  assert.equal(idx.at(-1), 1000);
  assert.ok(idx.every((v, k) => k === 0 || v - idx[k - 1] === 100));
});

test('the plots of one zoom share one request; a reset draws the first answer again without one', async () => {
  const fetched = [];
  const told = [];
  const first = { data: { t_s: [0, 10] } };
  const load = sharedWindows({
    query: (w) => windowQuery({ ...w, widthPx: 900 }),
    first,
    fetchWindow: (q, signal) => {
      fetched.push({ q, signal });
      return new Promise((resolve, reject) => {
        signal.addEventListener('abort', () => reject(new DOMException('aborted', 'AbortError')));
        setTimeout(() => resolve({ data: { t_s: [Number(new URLSearchParams(q).get('from_s'))] } }), 5);
      });
    },
    onAnswer: (body, window) => told.push([body, window]),
  });
  // The first draw of every plot: the answer already loaded.
  assert.equal(await load({}), first);
  assert.equal(fetched.length, 0);
  // Six plots ask for one window at once: one fetch, one answer for all, told once.
  const six = await Promise.all(Array.from({ length: 6 }, () => load({ fromS: 2.5, toS: 7.5, signal: new AbortController().signal })));
  assert.equal(fetched.length, 1);
  assert.match(fetched[0].q, /from_s=2\.500000&to_s=7\.500000/);
  assert.ok(six.every((b) => b === six[0]) && six[0].data.t_s[0] === 2.5);
  assert.deepEqual(told, [[six[0], [2.5, 7.5]]]);
  // A new window aborts the fetch of the one before; its callers see an AbortError.
  const old = load({ fromS: 3, toS: 4 });
  const next = load({ fromS: 5, toS: 6 });
  await assert.rejects(old, { name: 'AbortError' });
  assert.equal((await next).data.t_s[0], 5);
  assert.equal(fetched.length, 3);
  assert.ok(fetched[1].signal.aborted && !fetched[2].signal.aborted);
  // One caller's abort leaves the others of the same window waiting for the answer.
  const mine = new AbortController();
  const a = load({ fromS: 1, toS: 2, signal: mine.signal });
  const b = load({ fromS: 1, toS: 2 });
  mine.abort();
  await assert.rejects(a, { name: 'AbortError' });
  assert.equal((await b).data.t_s[0], 1);
  assert.equal(fetched.length, 4);
  // Reset: the first answer, no request, and the scatter is told to show it again.
  assert.equal(await load({}), first);
  assert.equal(fetched.length, 4);
  assert.deepEqual(told.at(-1), [first, null]);
});

test('a failed window is not kept: asked again, it is fetched again', async () => {
  let calls = 0;
  const load = sharedWindows({
    query: (w) => windowQuery({ ...w, widthPx: 900 }),
    first: { data: { t_s: [] } },
    fetchWindow: async () => {
      calls += 1;
      if (calls === 1) throw new Error('HTTP 503');
      return { data: { t_s: [1] } };
    },
  });
  await assert.rejects(load({ fromS: 1, toS: 2 }), /HTTP 503/);
  assert.deepEqual((await load({ fromS: 1, toS: 2 })).data.t_s, [1]);
  assert.equal(calls, 2);
});
