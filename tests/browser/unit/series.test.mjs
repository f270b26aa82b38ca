// How plots ask for downsampled windows of a series.
import assert from 'node:assert/strict';
import { test } from 'node:test';
import { panWindow, pointBudget, wheelZoom, windowQuery, zoomWindow } from '../../../web/lib/series.js';

test('the point budget follows the plot width within bounds', () => {
  assert.equal(pointBudget(800), 1600);
  assert.equal(pointBudget(10), 200);
  assert.equal(pointBudget(100_000), 8000);
  assert.equal(pointBudget(undefined), 1600);
});

test('a window request sends from_s/to_s only when zoomed, and always max_points', () => {
  const whole = windowQuery({ widthPx: 1000 });
  assert.equal(whole.get('max_points'), '2000');
  assert.equal(whole.has('from_s'), false);
  const covering = windowQuery({ fromS: -1, toS: 20, fullFromS: 0, fullToS: 10, widthPx: 1000 });
  assert.equal(covering.has('from_s'), false);
  const zoomed = windowQuery({ fromS: 4, toS: 2, fullFromS: 0, fullToS: 10, widthPx: 500 });
  assert.equal(zoomed.get('from_s'), '2.000000');
  assert.equal(zoomed.get('to_s'), '4.000000');
  assert.equal(zoomed.get('max_points'), '1000');
  assert.equal(zoomed.get('format'), 'json');
});

test('panning and zooming stay inside the series and keep the width', () => {
  assert.deepEqual(panWindow([2, 4], 0.5, [0, 10]), [3, 5]);
  assert.deepEqual(panWindow([8, 10], 0.5, [0, 10]), [8, 10]);
  assert.deepEqual(panWindow([0.5, 2.5], -0.5, [0, 10]), [0, 2]);
  assert.deepEqual(zoomWindow([2, 4], 0.5, [0, 10]), [2.5, 3.5]);
  assert.deepEqual(zoomWindow([2, 8], 4, [0, 10]), [0, 10]);
});

test('a wheel zoom keeps the time under the pointer where it is on the axis, and stays inside the series', () => {
  const full = [0, 10];
  const [lo, hi] = wheelZoom([2, 6], 3, 0.5, full);
  assert.deepEqual([lo, hi], [2.5, 4.5]);
  // The pointer's fraction of the window is the same before and after.
  assert.equal((3 - 2) / (6 - 2), (3 - lo) / (hi - lo));
  // Zooming out past the whole series gives the whole series; near an end it slides inside.
  assert.deepEqual(wheelZoom([0, 8], 4, 1.5, full), [0, 10]);
  const [a, b] = wheelZoom([0, 4], 0.5, 1.25, full);
  assert.equal(a, 0);
  assert.ok(Math.abs(b - 5) < 1e-12);
  // A pointer outside the window zooms about the centre.
  assert.deepEqual(wheelZoom([2, 6], 9, 0.5, full), [3, 5]);
});
