// The sweep pages' pure helpers: the grid editor's values and run count, the request
// body, and the plot's points from a results table.
import assert from 'node:assert/strict';
import { test } from 'node:test';
import {
  axisLabel, baseNumberProblems, distinctValues, formFromRequest, gridProblems, groupablePaths, numericPaths, parseValues, plannedRuns, plannedText, scatterData, seriesLabel,
  suggestedPaths, sweepBody, unitOfPath,
} from '../../../web/lib/sweeps.js';

test('values are split at commas: numbers stay numbers, words stay text, blanks go', () => {
  assert.deepEqual(parseValues('20, 25 ,30'), [20, 25, 30]);
  assert.deepEqual(parseValues('1e-3, -0.5, .25, +2'), [0.001, -0.5, 0.25, 2]);
  assert.deepEqual(parseValues('quasi_static, dynamic,'), ['quasi_static', 'dynamic']);
  assert.deepEqual(parseValues('true,false'), [true, false]);
  // Not a number: kept as typed, so the API names it (grid.PATH[k]).
  assert.deepEqual(parseValues('20, heavy, 0x10, 1,5'), [20, 'heavy', '0x10', 1, 5]);
  assert.deepEqual(parseValues(''), []);
});

test('the planned run count is the product of the rows’ value counts', () => {
  const rows = [{ path: 'robot.mass_kg', values: '20, 25, 30' }, { path: 'supply_v', values: '12, 24' }, { path: ' ', values: '1, 2, 3, 4' }];
  const planned = plannedRuns(rows);
  assert.deepEqual(planned, { sizes: [3, 2], runs: 6 });
  assert.equal(plannedText(planned), '3 × 2 = 6 runs');
  assert.equal(plannedText(plannedRuns([{ path: 'supply_v', values: '12' }])), '1 run');
  assert.equal(plannedRuns([{ path: 'supply_v', values: '' }]).runs, 0);
  // Issue 29 item 10: words for a number's path are not runs.
  const words = plannedRuns([{ path: 'robot.mass_kg', values: 'a, b' }]);
  assert.deepEqual(words, { sizes: [0], runs: 0, notNumbers: [{ path: 'robot.mass_kg', value: 'a' }] });
  assert.equal(plannedText(words), 'mass_kg must be a number (not “a”): no runs planned until it is.');
  assert.deepEqual(plannedRuns([{ path: 'model', values: 'quasi_static, dynamic' }]), { sizes: [2], runs: 2 });
  const big = plannedRuns([{ path: 'a', values: Array(1000).fill(1).join(',') }, { path: 'b', values: Array(101).fill(1).join(',') }]);
  assert.equal(big.runs, 101_000);
  assert.match(plannedText(big), /more than the 100,000/);
});

test('rows without a path, a path given twice and an empty grid are named before sending', () => {
  const problems = gridProblems([
    { key: 1, path: 'robot.mass_kg', values: '20' },
    { key: 2, path: '', values: '12' },
    { key: 3, path: 'robot.mass_kg', values: '30' },
    { key: 4, path: '', values: '' },
  ]);
  assert.deepEqual(problems.map((p) => p.path), ['grid.#2', 'grid.#3']);
  assert.deepEqual(gridProblems([{ key: 1, path: '', values: '' }]).map((p) => p.path), ['grid']);
  assert.deepEqual(gridProblems([{ key: 5, path: 'supply_v', lo: 10, hi: 12 }], 'random.ranges'), []);
});

test('the body keeps the rows’ order and only the overrides given', () => {
  const body = sweepBody({
    scenario: 'paperC-omni-square',
    overrides: { model: undefined, supply_v: 24, sample_hz: '' },
    rows: [{ path: 'supply_v', values: '12, 24' }, { path: 'robot.mass_kg', values: '20, -1' }, { path: '', values: '' }],
    label: 'x',
  });
  assert.equal(JSON.stringify(body), '{"base":{"scenario":"paperC-omni-square","supply_v":24},"grid":{"supply_v":[12,24],"robot.mass_kg":[20,-1]},"label":"x"}');
  const random = sweepBody({ scenario: 's', mode: 'random', random: { n: 50, seed: 3, ranges: [{ path: 'robot.mass_kg', lo: 20, hi: 30 }] }, storeSeries: true });
  assert.deepEqual(random, { base: { scenario: 's' }, random: { n: 50, seed: 3, ranges: { 'robot.mass_kg': [20, 30] } }, store_series: true });
});

test('suggested paths are the documents’ fields, the common ones first, and none the documents lack', () => {
  const robot = { name: 'r', mass_kg: 23, layout: { type: 'omni_x', wheel_radius_m: 0.05 }, motor: { resistance_ohm: 0.94 } };
  const trajectory = { limits: { v_max_m_s: 0.5 }, segments: [{ type: 'line', dx_m: 1 }] };
  const paths = suggestedPaths(robot, trajectory);
  assert.deepEqual(paths.slice(0, 6), ['robot.mass_kg', 'supply_v', 'robot.layout.wheel_radius_m', 'robot.motor.resistance_ohm', 'trajectory.limits.v_max_m_s', 'sample_hz']);
  assert.ok(paths.includes('trajectory.segments[0].dx_m'));
  assert.ok(!paths.includes('robot.name'));
  assert.ok(!paths.includes('robot.friction.mu_roller'), 'the robot has no friction block');
  const wheelByWheel = suggestedPaths({ mass_kg: 10, wheels: [{ radius_m: 0.1 }] }, {});
  assert.ok(wheelByWheel.includes('robot.wheels[0].radius_m'));
  assert.ok(!wheelByWheel.includes('robot.layout.wheel_radius_m'));
});

test('units come from the names', () => {
  assert.equal(axisLabel('total.energy_j'), 'total.energy_j [J]');
  assert.equal(axisLabel('robot.mass_kg'), 'robot.mass_kg [kg]');
  assert.equal(axisLabel('cost.value'), 'cost.value [–]');
  assert.equal(unitOfPath('robot.motor.resistance_ohm'), 'Ω');
  assert.equal(unitOfPath('robot.motor.kt_nm_per_a'), '');
  assert.equal(unitOfPath('trajectory.limits.v_max_m_s'), 'm/s');
  assert.equal(seriesLabel('supply_v', 12), 'supply_v = 12 V');
  assert.equal(seriesLabel('model', 'dynamic'), 'model = dynamic');
});

const TABLE = {
  columns: ['run_id', 'status', 'robot.mass_kg', 'supply_v', 'duration_s', 'total.energy_j'],
  rows: [
    ['a', 'done', 30, 12, 9, 130],
    ['b', 'done', 30, 24, 9, 131],
    ['c', 'done', 20, 12, 9, 100],
    ['d', 'failed', 20, 24, null, null],
    ['e', 'done', 25, 12, 9, 115],
    ['f', 'done', 25, 24, 9, 116],
  ],
};

test('the plot has one series per value of the other parameter, each point at its own x, failed rows left out', () => {
  const paths = ['robot.mass_kg', 'supply_v'];
  assert.deepEqual(numericPaths(TABLE, paths), paths);
  assert.deepEqual(distinctValues(TABLE, 'supply_v'), [12, 24]);
  assert.deepEqual(groupablePaths(TABLE, paths, 'robot.mass_kg'), ['supply_v']);
  const d = scatterData(TABLE, { x: 'robot.mass_kg', y: 'total.energy_j', by: 'supply_v' });
  assert.deepEqual(d.labels, ['supply_v = 12 V', 'supply_v = 24 V']);
  assert.equal(d.plotted, 5);
  assert.deepEqual(d.left, { failed: 1 });
  // x sorted; every row's (x, y) is in its series and nowhere else.
  assert.deepEqual(d.x, [...d.x].sort((p, q) => p - q));
  const pairs = d.ys.map((ys) => ys.map((y, k) => (y === null ? null : [d.x[k], y])).filter(Boolean));
  assert.deepEqual(pairs[0].sort(), [[20, 100], [25, 115], [30, 130]].sort());
  assert.deepEqual(pairs[1].sort(), [[25, 116], [30, 131]].sort());
  for (let k = 0; k < d.x.length; k++) assert.equal(d.ys.filter((ys) => ys[k] !== null).length, 1);
  const one = scatterData(TABLE, { x: 'supply_v', y: 'duration_s' });
  assert.equal(one.ys.length, 1);
  assert.deepEqual(one.ys[0], [9, 9, 9, 9, 9]);
});

test('an earlier request fills the form again, and the form sends it back the same', () => {
  const request = {
    base: { scenario: 'paperC-omni-square', sample_hz: 100, robot: { mass_kg: 23 } },
    grid: { 'robot.mass_kg': [20, 25.5], model: ['quasi_static', 'dynamic'], 'trajectory.segments[0]': [{ type: 'line', dx_m: 1 }] },
    random: null, label: 'again', store_series: true,
  };
  const f = formFromRequest(request);
  assert.deepEqual(f.overrides, { sample_hz: 100 });
  assert.deepEqual(f.extraBase, { robot: { mass_kg: 23 } });
  assert.deepEqual(f.rows, [{ path: 'robot.mass_kg', values: '20, 25.5' }, { path: 'model', values: 'quasi_static, dynamic' }]);
  assert.deepEqual(f.dropped, ['trajectory.segments[0]']);
  const body = sweepBody({ scenario: f.scenario, overrides: f.overrides, extraBase: f.extraBase, rows: f.rows, label: f.label, storeSeries: f.storeSeries });
  assert.deepEqual(body, {
    base: { robot: { mass_kg: 23 }, scenario: 'paperC-omni-square', sample_hz: 100 },
    grid: { 'robot.mass_kg': [20, 25.5], model: ['quasi_static', 'dynamic'] },
    label: 'again', store_series: true,
  });
  const r = formFromRequest({ base: { scenario: 's' }, grid: null, random: { n: 7, seed: 2, ranges: { supply_v: [10, 14] } } });
  assert.equal(r.mode, 'random');
  assert.deepEqual(r.random, { n: 7, seed: 2, ranges: [{ path: 'supply_v', lo: 10, hi: 14 }] });
});

test('issue 29: a number path with text values is said in words at its row', () => {
  const problems = gridProblems([
    { key: 1, path: 'robot.mass_kg', values: '20, a, 30' },
    { key: 2, path: 'model', values: 'quasi_static, dynamic' },
    { key: 3, path: 'supply_v', values: '12, 24' },
  ]);
  assert.deepEqual(problems.map((p) => p.path), ['grid.robot.mass_kg']);
  assert.match(problems[0].message, /^mass_kg must be a number \(not “a”\)/);
});

test('issue 29 item 10: the base run\'s numbers that are not numbers are said in words at their field', () => {
  assert.deepEqual(baseNumberProblems({ supply_v: '12', sample_hz: '' }), []);
  const problems = baseNumberProblems({ supply_v: '', sample_hz: 'abc' }, { sample_hz: 'The sample rate' });
  assert.deepEqual(problems, [{ path: 'base.sample_hz', message: 'The sample rate must be a number (not “abc”)' }]);
});
