// "Simulate this log": which kept columns each trajectory source takes, the motor groups
// a robot document has (MODEL.md 1), the request a choice makes, and the overlap said.
import assert from 'node:assert/strict';
import { test } from 'node:test';
import {
  buildLogTrajectory, classifyColumns, guessMotorColumns, guessSources, motorGroupsOf, overlapOf, speedUnitKind,
} from '../../../web/lib/logsources.js';

const experiment = (columns) => ({
  kept_columns: columns.map(([h]) => h),
  column_info: columns.map(([header, unit]) => ({ header, unit: unit ?? null, role: null })),
});

test('a Husky log offers its wheel speeds per side, with no twist to take', () => {
  const e = experiment([['velL'], ['velR']]);
  const g = guessSources(e);
  assert.deepEqual(g.motor_speeds, ['velL', 'velR']);
  assert.deepEqual(g.commanded_twist, {});
  assert.equal(g.odometry, null);
  assert.equal(g.preferred, 'motor_speeds');
  // The Husky's two motors are named left and right (per_side): velL goes to the left.
  const groups = motorGroupsOf({ layout: { type: 'skid_rect', motors: 'per_side' } });
  assert.deepEqual(groups, [{ name: 'left', label: 'M1' }, { name: 'right', label: 'M2' }]);
  assert.deepEqual(guessMotorColumns(['velR', 'velL'], groups), { M1: 'velL', M2: 'velR' });
});

test('Robotino set speeds are a commanded twist; bag topics split into command, odometry and joints', () => {
  const robotino = guessSources(experiment([['xsetspeed', 'm/s'], ['ysetspeed', 'm/s'], ['setvel', 'rad/s']]));
  assert.deepEqual(robotino.commanded_twist, { vx: 'xsetspeed', vy: 'ysetspeed', omega: 'setvel' });
  assert.equal(robotino.preferred, 'commanded_twist');
  const bag = experiment([
    ['/cmd_vel/linear/x'], ['/cmd_vel/angular/z'],
    ['/odom/twist/twist/linear/x'], ['/odom/twist/twist/angular/z'], ['/odom/pose/pose/position/x'],
    ['/joint_states/left_wheel/velocity'], ['/joint_states/right_wheel/velocity'],
  ]);
  const g = guessSources(bag);
  assert.deepEqual(g.commanded_twist, { vx: '/cmd_vel/linear/x', omega: '/cmd_vel/angular/z' });
  assert.deepEqual(g.odometry, { vx: '/odom/twist/twist/linear/x', omega: '/odom/twist/twist/angular/z' });
  assert.deepEqual(g.motor_speeds, ['/joint_states/left_wheel/velocity', '/joint_states/right_wheel/velocity']);
  const pose = classifyColumns(bag).find((c) => c.header.includes('pose'));
  assert.equal(pose.kind, null, 'a pose is not a velocity');
});

test('set-points are told from speeds; numbered columns go to their motor', () => {
  const e = experiment([['M1_set_rpm', 'rpm'], ['M2_set_rpm', 'rpm'], ['rpm1', 'rpm'], ['rpm2', 'rpm'], ['rpm3', 'rpm']]);
  const g = guessSources(e);
  assert.deepEqual(g.motor_setpoints, ['M1_set_rpm', 'M2_set_rpm']);
  assert.deepEqual(g.motor_speeds, ['rpm1', 'rpm2', 'rpm3']);
  assert.equal(g.preferred, 'motor_setpoints');
  const groups = motorGroupsOf({ layout: { type: 'omni_ring', count: 3 } });
  assert.deepEqual(guessMotorColumns(['rpm3', 'rpm1', 'rpm2'], groups), { M1: 'rpm1', M2: 'rpm2', M3: 'rpm3' });
});

test('motor groups: named groups, per-side shorthand, driven wheels of a wheel list (casters have no motor)', () => {
  assert.deepEqual(motorGroupsOf({ motors: [{ name: 'a', wheels: [0] }, { wheels: [1] }] }).map((g) => g.name), ['a', 'M2']);
  assert.equal(motorGroupsOf({ wheels: [{}, {}, { passive: 'caster' }] }).length, 2);
  assert.equal(motorGroupsOf({ layout: { type: 'mecanum_rect' } }).length, 4);
  assert.equal(motorGroupsOf({ layout: { type: 'omni_x' } }).length, 4);
  assert.equal(motorGroupsOf(null).length, 0);
});

test('speed units: tangential, angular, or not a speed', () => {
  assert.equal(speedUnitKind('m/s'), 'linear');
  assert.equal(speedUnitKind('[mm/s]'), 'linear');
  assert.equal(speedUnitKind('RPM'), 'angular');
  assert.equal(speedUnitKind('rad/s'), 'angular');
  assert.equal(speedUnitKind('A'), null);
  assert.equal(speedUnitKind(null), null);
});

test('the trajectory of a choice: a unit the log does not say must be stated, at and gear only where they matter', () => {
  const husky = buildLogTrajectory('E', { source: 'motor_speeds', columns: { M1: 'velL', M2: 'velR' }, units: { velL: null, velR: null } });
  assert.deepEqual(husky.errors.map((e) => e.path), ['trajectory.speed_unit']);
  const ok = buildLogTrajectory('E', { source: 'motor_speeds', columns: { M1: 'velL', M2: 'velR' }, units: {}, speedUnit: 'm/s', at: 'motor', gearRatio: '' });
  assert.deepEqual(ok.errors, []);
  assert.deepEqual(ok.trajectory, { from_experiment: 'E', source: 'motor_speeds', columns: { M1: 'velL', M2: 'velR' }, speed_unit: 'm/s' });
  const rpm = buildLogTrajectory('E', { source: 'motor_setpoints', columns: { M1: 'a', M2: 'b' }, units: { a: 'rpm', b: 'rpm' }, speedUnit: 'm/s', at: 'wheel', gearRatio: '16' });
  // The log's own unit wins: no speed_unit is sent.
  assert.deepEqual(rpm.trajectory, { from_experiment: 'E', source: 'motor_setpoints', columns: { M1: 'a', M2: 'b' }, at: 'wheel', gear_ratio: 16 });
  const missing = buildLogTrajectory('E', { source: 'motor_speeds', columns: { M1: 'a', M2: '' }, units: { a: 'rpm' }, gearRatio: 'x' });
  assert.deepEqual(missing.errors.map((e) => e.path), ['trajectory.columns.M2', 'trajectory.gear_ratio']);
  const notSpeed = buildLogTrajectory('E', { source: 'motor_speeds', columns: { M1: 'temp' }, units: { temp: 'degC' }, speedUnit: 'rpm' });
  assert.deepEqual(notSpeed.errors.map((e) => e.path), ['trajectory.columns.M1']);
  const odom = buildLogTrajectory('E', { source: 'odometry', columns: { vx: '/odom/twist/twist/linear/x', vy: '', omega: '' } });
  assert.deepEqual(odom.trajectory, { from_experiment: 'E', source: 'commanded_twist', columns: { vx: '/odom/twist/twist/linear/x' } });
  assert.equal(buildLogTrajectory('E', { source: 'commanded_twist', columns: { vx: '', vy: '', omega: '' } }).errors.length, 1);
});

test('the overlap is said against the longer of log and run, and short below 80 %', () => {
  const o = overlapOf(18, 256, 18);
  assert.equal(o.text, '18 s of 256 s');
  assert.ok(o.short);
  assert.ok(Math.abs(o.fraction - 18 / 256) < 1e-12);
  assert.equal(overlapOf(17.5, 18, 18).short, false);
  assert.equal(overlapOf(9.8, 10, null).text, '9.8 s of 10 s');
  assert.equal(overlapOf(3, null, undefined).text, '3 s');
});

import { isUnder, leafPaths, valueSource } from '../../../web/lib/robotsources.js';

test('every robot value has a source: URDF or its default, the catalogue entry, the scenario', () => {
  const robot = { mass_kg: 1.2, wheels: [{ x_m: 0.1, radius_m: 0.03 }], motor: { kt_nm_per_a: 0.01 } };
  assert.deepEqual(leafPaths(robot).map((l) => l.path), ['mass_kg', 'wheels[0].x_m', 'wheels[0].radius_m', 'motor.kt_nm_per_a']);
  const urdf = { file: 'r.urdf', toFill: ['motor', 'wheels[0].radius_m'] };
  assert.equal(valueSource('mass_kg', { urdf }).label, 'URDF');
  assert.equal(valueSource('motor.kt_nm_per_a', { urdf }).label, 'default');
  assert.equal(valueSource('wheels[0].radius_m', { urdf }).label, 'default');
  assert.ok(isUnder('wheels[0].x_m', 'wheels') && !isUnder('wheels_x', 'wheels'));
  const catalogue = { name: 'x', sources: [{ path: 'mass_kg', kind: 'manual', source: 'User manual' }] };
  assert.deepEqual(valueSource('mass_kg', { catalogue }), { kind: 'catalogue', label: 'manual', detail: 'User manual' });
  assert.equal(valueSource('motor.kt_nm_per_a', { catalogue }).label, 'default');
  assert.equal(valueSource('mass_kg', { scenario: 'paperC-omni-square' }).label, 'scenario');
});

test('units written after a header do not hide what the column is', async () => {
  const { bareName } = await import('../../../web/lib/logsources.js');
  assert.equal(bareName('n1 [rpm]'), 'n1');
  assert.equal(bareName('odom_vx (m/s)'), 'odom_vx');
  const g = guessSources(experiment([['n1 [rpm]', 'rpm'], ['n2 [rpm]', 'rpm'], ['odom_vx [m/s]', 'm/s'], ['velL [m/s]', 'm/s']]));
  assert.deepEqual(g.odometry, { vx: 'odom_vx [m/s]' });
  assert.deepEqual(guessMotorColumns(['n2 [rpm]', 'n1 [rpm]'], motorGroupsOf({ motors: [{}, {}] })), { M1: 'n1 [rpm]', M2: 'n2 [rpm]' });
  assert.deepEqual(guessMotorColumns(['velR [m/s]', 'velL [m/s]'], motorGroupsOf({ layout: { type: 'skid_rect', motors: 'per_side' } })), { M1: 'velL [m/s]', M2: 'velR [m/s]' });
});
