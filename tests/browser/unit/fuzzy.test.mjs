// The Decision page's pure helpers: membership functions, rules in words, ranking.
import assert from 'node:assert/strict';
import { test } from 'node:test';
import { grade, membershipPolyline, parseInput, percentDifference, polylinePath, rankFirings, ruleText, valueToPx, words } from '../../../web/lib/fuzzy.js';

const LOW = { type: 'triangle', points: [0, 0, 0.5] };
const HIGH = { type: 'triangle', points: [0.5, 1, 1] };

test('grades of the paper B terms (MODEL.md 8) with their shoulders', () => {
  assert.equal(grade(LOW, 0), 1);
  assert.equal(grade(LOW, 0.25), 0.5);
  assert.equal(grade(LOW, 0.5), 0);
  assert.equal(grade(LOW, 0.8), 0);
  assert.equal(grade(HIGH, 0.5), 0);
  assert.equal(grade(HIGH, 0.75), 0.5);
  assert.equal(grade(HIGH, 1), 1);
  const trap = { type: 'trapezoid', points: [0.1, 0.2, 0.4, 0.8] };
  assert.equal(grade(trap, 0.05), 0);
  assert.ok(Math.abs(grade(trap, 0.15) - 0.5) < 1e-12);
  assert.equal(grade(trap, 0.3), 1);
  assert.ok(Math.abs(grade(trap, 0.6) - 0.5) < 1e-12);
  assert.ok(Number.isNaN(grade({ type: 'gauss', points: [] }, 0.5)));
});

test('polylines have the corners inside the universe, no duplicates', () => {
  assert.deepEqual(membershipPolyline(LOW, [0, 1]), [[0, 1], [0.5, 0], [1, 0]]);
  assert.deepEqual(membershipPolyline(HIGH, [0, 1]), [[0, 0], [0.5, 0], [1, 1]]);
  assert.deepEqual(membershipPolyline({ type: 'triangle', points: [0.2, 0.5, 0.8] }, [0, 1]),
    [[0, 0], [0.2, 0], [0.5, 1], [0.8, 0], [1, 0]]);
  // A vertical edge inside the universe keeps both of its grades.
  assert.deepEqual(membershipPolyline({ type: 'trapezoid', points: [0.3, 0.3, 0.6, 0.9] }, [0, 1]),
    [[0, 0], [0.3, 0], [0.3, 1], [0.6, 1], [0.9, 0], [1, 0]]);
  // Every corner's grade matches grade() away from vertical edges.
  for (const [x, y] of membershipPolyline({ type: 'triangle', points: [0.2, 0.5, 0.8] }, [0, 1])) assert.equal(grade({ type: 'triangle', points: [0.2, 0.5, 0.8] }, x), y);
});

test('SVG paths map the universe onto the box, μ = 1 at the top', () => {
  assert.equal(polylinePath([[0, 1], [0.5, 0], [1, 0]], [0, 1], 108, 48, 4), 'M4 4 L54 44 L104 44');
  assert.equal(valueToPx(0.5, [0, 1], 108, 4), 54);
  assert.equal(valueToPx(0, [0, 1], 108, 4), 4);
  assert.equal(valueToPx(2, [0, 4], 108, 4), 54);
});

test('rules read as sentences', () => {
  const rule = {
    id: 2, connective: 'and', weight: 1,
    if: [{ variable: 'precision', term: 'HIGH' }, { variable: 'maneuverability', term: 'LOW' }],
    then: [{ variable: 'differential_drive', term: 'HIGH' }, { variable: 'omni_drive', term: 'LOW' }],
  };
  assert.equal(ruleText(rule), 'IF precision is high AND maneuverability is low THEN differential drive is high, omni drive is low');
  assert.equal(ruleText({ ...rule, connective: 'or', weight: 0.5, if: [{ variable: 'time', term: 'LOW', not: true }, { variable: 'energy', term: 'HIGH' }] }),
    'IF time is not low OR energy is high THEN differential drive is high, omni drive is low (weight 0.5)');
  assert.equal(words('omni_drive'), 'omni drive');
});

test('firings rank strongest first, ties in rule order, unknown rules named by id', () => {
  const rules = [{ id: 1, if: [{ variable: 'a', term: 'LOW' }], then: [{ variable: 'b', term: 'HIGH' }] }];
  const ranked = rankFirings([{ id: 1, strength: 0 }, { id: 2, strength: 0.4 }, { id: 3, strength: 0.4 }, { id: 4, strength: 1 }], rules);
  assert.deepEqual(ranked.map((r) => r.id), [4, 2, 3, 1]);
  assert.deepEqual(ranked.map((r) => r.fired), [true, true, true, false]);
  assert.equal(ranked[3].text, 'IF a is low THEN b is high');
  assert.equal(ranked[0].text, 'rule 4');
});

test('percentage differences and input parsing', () => {
  assert.equal(percentDifference(150, 100), 50);
  assert.equal(percentDifference(75, 100), -25);
  assert.equal(percentDifference(1, 0), null);
  assert.equal(percentDifference(null, 3), null);
  assert.equal(parseInput('0.25'), 0.25);
  assert.equal(parseInput('1'), 1);
  assert.equal(parseInput('1.5'), null);
  assert.equal(parseInput(''), null);
  assert.equal(parseInput('abc'), null);
});
