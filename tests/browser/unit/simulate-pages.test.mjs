// The pure helpers of the new-run, run and comparison pages.
import assert from 'node:assert/strict';
import { test } from 'node:test';
import { comparisonPathToForm, describe, getPath, labelOfKey, mapErrorPaths, parseNumberText, setPath, splitPath, unitOfParam } from '../../../web/lib/robotform.js';
import { interpolateAt, mergeSeries } from '../../../web/lib/comparisonplot.js';
import { equalAspectBox, motorColumns, motorName, windowOf } from '../../../web/lib/runview.js';

test('document fields get their unit from the name, compound units included', () => {
  assert.equal(unitOfParam('mass_kg'), 'kg');
  assert.equal(unitOfParam('wheel_radius_m'), 'm');
  assert.equal(unitOfParam('supply_v'), 'V');
  assert.equal(unitOfParam('kt_nm_per_a'), 'N·m/A');
  assert.equal(unitOfParam('ke_v_s_per_rad'), 'V·s/rad');
  assert.equal(unitOfParam('viscous_nm_s_per_rad'), 'N·m·s/rad');
  assert.equal(unitOfParam('resistance_ohm'), 'Ω');
  assert.equal(unitOfParam('inductance_h'), 'H');
  assert.equal(unitOfParam('rotor_inertia_kgm2'), 'kg·m²');
  assert.equal(unitOfParam('alpha_max_rad_s2'), 'rad/s²');
  assert.equal(unitOfParam('a_max_m_s2'), 'm/s²');
  assert.equal(unitOfParam('omega_max_rad_s'), 'rad/s');
  assert.equal(unitOfParam('mu_roller'), '');
  assert.equal(labelOfKey('wheel_radius_m'), 'wheel radius');
  assert.equal(labelOfKey('kt_nm_per_a'), 'kt');
  assert.equal(labelOfKey('mu_roller'), 'mu roller');
  assert.equal(labelOfKey(0), '#1');
});

test('a document becomes fields named by their JSON path', () => {
  const robot = { mass_kg: 23, layout: { type: 'mecanum_rect', wheel_radius_m: 0.05 }, wheels: [{ radius_m: 0.1 }] };
  const tree = describe(robot, 'robot');
  const leaves = [];
  const walk = (n) => (n.kind === 'group' ? n.children.forEach(walk) : leaves.push([n.path, n.kind, n.unit]));
  walk(tree);
  assert.deepEqual(leaves, [
    ['robot.mass_kg', 'number', 'kg'],
    ['robot.layout.type', 'string', ''],
    ['robot.layout.wheel_radius_m', 'number', 'm'],
    ['robot.wheels[0].radius_m', 'number', 'm'],
  ]);
  assert.deepEqual(splitPath('robot.wheels[2].radius_m'), ['robot', 'wheels', 2, 'radius_m']);
  const root = { robot: structuredClone(robot) };
  setPath(root, 'robot.wheels[0].radius_m', 0);
  assert.equal(getPath(root, 'robot.wheels[0].radius_m'), 0);
  assert.equal(getPath(root, 'robot.nothing.here'), undefined);
  assert.equal(robot.wheels[0].radius_m, 0.1, 'the original is untouched');
});

test('number text is a number when it reads as one, else left for the API to name', () => {
  assert.equal(parseNumberText(' -1 '), -1);
  assert.equal(parseNumberText('0.05'), 0.05);
  assert.equal(parseNumberText('1e3'), 1000);
  assert.equal(parseNumberText(''), null);
  assert.equal(parseNumberText('abc'), 'abc');
});

test('a comparison error on the edited robot maps onto the form fields', () => {
  assert.equal(comparisonPathToForm('robots[2].layout.wheel_radius_m', 2), 'robot.layout.wheel_radius_m');
  assert.equal(comparisonPathToForm('robots[2]', 2), 'robot');
  assert.equal(comparisonPathToForm('robots[1].mass_kg', 2), 'robots[1].mass_kg');
  assert.equal(comparisonPathToForm('robots[20].mass_kg', 2), 'robots[20].mass_kg');
  assert.equal(comparisonPathToForm('trajectory.segments[0]', 2), 'trajectory.segments[0]');
  assert.equal(comparisonPathToForm('robots[0].mass_kg', -1), 'robots[0].mass_kg');
  const mapped = mapErrorPaths({ code: 'invalid_field', message: 'm', details: { path: 'robots[1].mass_kg', errors: [{ path: 'robots[1].mass_kg', message: 'x' }, { message: 'y' }] } },
    (p) => comparisonPathToForm(p, 1));
  assert.equal(mapped.details.path, 'robot.mass_kg');
  assert.deepEqual(mapped.details.errors, [{ path: 'robot.mass_kg', message: 'x' }, { path: undefined, message: 'y' }]);
});

test('runs with their own time stamps merge onto one axis without flat-lining past their end', () => {
  const a = { x: [0, 1, 2], y: [0, 10, 20] };
  const b = { x: [0, 0.5, 1.5], y: [5, 5, 7] };
  const { x, ys } = mergeSeries([a, b]);
  assert.deepEqual(x, [0, 0.5, 1, 1.5, 2]);
  assert.deepEqual(ys[0], [0, 5, 10, 15, 20]);
  assert.deepEqual(ys[1], [5, 5, 6, 7, null]);
  assert.deepEqual(interpolateAt([1], [3], [0, 1, 2]), [null, 3, null]);
  assert.deepEqual(interpolateAt([], [], [0]), [null]);
  assert.deepEqual(interpolateAt([0, 1], [null, 2], [0.5]), [null]);
});

test('the path view box has equal scale and a margin', () => {
  const box = equalAspectBox([0, 1, 1, 0], [0, 0, 1, 1]);
  assert.ok(Math.abs(box.width - box.height) < 1e-12);
  assert.ok(box.minX < 0 && box.minX + box.width > 1);
  const line = equalAspectBox([0, 2], [0, 0]);
  assert.ok(line.width > 2 && line.height > 0);
  assert.deepEqual(equalAspectBox([], []), { minX: -0.5, minY: -0.5, width: 1, height: 1 });
});

test('windows of an in-memory series are cut, thinned and keep their last sample', () => {
  const x = Array.from({ length: 101 }, (_, k) => k / 10);
  const y = x.map((t) => t * 2);
  const whole = windowOf(x, [y], { maxPoints: 10 });
  assert.ok(whole.x.length <= 12);
  assert.equal(whole.x[0], 0);
  assert.equal(whole.x[whole.x.length - 1], 10);
  const part = windowOf(x, [y], { fromS: 2, toS: 3, maxPoints: 1000 });
  assert.equal(part.x.length, 11);
  assert.equal(part.x[0], 2);
  assert.equal(part.ys[0][10], 6);
  assert.deepEqual(windowOf(x, [y], { fromS: 20, toS: 30 }), { x: [], ys: [[]] });
  assert.deepEqual(motorColumns('i', 3), ['i1', 'i2', 'i3']);
});

test('motors are labelled by their group name with the position, or by the position alone', () => {
  assert.equal(motorName({ motor: 'M1', name: 'left' }, 0), 'left (M1)');
  assert.equal(motorName({ motor: 'M2', name: 'M2' }, 1), 'M2');
  assert.equal(motorName({ motor: 'M3' }, 2), 'M3');
  assert.equal(motorName(undefined, 5), 'M6');
});

test('compare runs: the settings that differ are told apart from those every run shares', async () => {
  const { flatten, settingsDiff } = await import('../../../web/lib/runcompare.js');
  const flat = flatten({ scenario: 's', robot: { mass_kg: 20, wheels: [{ x_m: 1 }, { x_m: -1 }] }, trajectory: { t_s: [0, 1] } });
  assert.deepEqual([...flat.entries()], [['scenario', 's'], ['robot.mass_kg', 20], ['robot.wheels[0].x_m', 1], ['robot.wheels[1].x_m', -1], ['trajectory.t_s', [0, 1]]]);
  const { differ, same } = settingsDiff([
    { scenario: 's', robot: { mass_kg: 20 }, trajectory: { t_s: [0, 1] } },
    { scenario: 's', robot: { mass_kg: 30 }, trajectory: { t_s: [0, 1] }, label: 'heavy' },
  ]);
  assert.deepEqual(differ, [{ path: 'label', values: [undefined, 'heavy'] }, { path: 'robot.mass_kg', values: [20, 30] }]);
  assert.deepEqual(same.map((s) => s.path), ['scenario', 'trajectory.t_s']);
});
