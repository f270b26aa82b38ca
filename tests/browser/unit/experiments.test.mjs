// The experiments page's pure helpers: roles, header units, mapping checks, the upload's
// meta and CSV error text.
import assert from 'node:assert/strict';
import { test } from 'node:test';
import {
  buildMeta, cleanMapping, currentChannels, describeCsvError, headerUnit, mappingProblems,
  readingOptions, roles, sameMapping,
} from '../../../web/lib/experiments.js';

test('the roles of a four-motor log', () => {
  assert.deepEqual(roles(), ['time', 'M1', 'M2', 'M3', 'M4', 'total', 'voltage']);
  assert.deepEqual(roles(2), ['time', 'M1', 'M2', 'total', 'voltage']);
});

test('units are read from headers as the parser writes them', () => {
  assert.equal(headerUnit('Zeit [ms]'), 'ms');
  assert.equal(headerUnit('Strom M1 [mA]'), 'mA');
  assert.equal(headerUnit('t (s)'), 's');
  assert.equal(headerUnit('time_ms'), 'ms');
  assert.equal(headerUnit('I1_mA'), 'mA');
  assert.equal(headerUnit('M3 A'), 'A');
  assert.equal(headerUnit('Kanal X'), '');
  assert.equal(headerUnit(''), '');
});

test('a mapping needs time and a current, each header once', () => {
  assert.deepEqual(cleanMapping({ time: 't', M1: '', M2: 'b' }), { time: 't', M2: 'b' });
  assert.deepEqual(mappingProblems({ time: 't', M1: 'a' }), []);
  assert.equal(mappingProblems({ M1: 'a' }).length, 1);
  assert.match(mappingProblems({ time: 't', voltage: 'u' })[0], /current/);
  assert.match(mappingProblems({ time: 't', M1: 'a', M2: 'a' })[0], /both M1 and M2/);
  // Issue 29 item 10: a sample rate stands in for the time column (row k at k / rate).
  assert.deepEqual(mappingProblems({ M1: 'a' }, { sampleHz: '100' }), []);
  assert.match(mappingProblems({ M1: 'a' }, { sampleHz: '' })[0], /time column, or give the sample rate/);
  assert.equal(mappingProblems({ M1: 'a' }, { sampleHz: '0' }).length, 1);
  assert.equal(sameMapping({ time: 't', M1: '' }, { time: 't' }), true);
  assert.equal(sameMapping({ time: 't', M1: 'a' }, { time: 't' }), false);
});

test('the meta part holds only what is set', () => {
  assert.deepEqual(buildMeta({ name: '  ', supplyV: '', columns: {} }), {});
  assert.deepEqual(buildMeta({ name: ' log ', robot: 'r', scenario: '', supplyV: '11,5', columns: { time: 't', M4: 'X', M1: '' }, timeUnit: 'ms', currentUnit: '' }),
    { name: 'log', robot: 'r', supply_v: 11.5, columns: { time: 't', M4: 'X' }, time_unit: 'ms' });
  assert.equal(buildMeta({ supplyV: 'abc' }).supply_v, undefined);
});

test('the current channels of a stored log, and a CSV error in words', () => {
  assert.deepEqual(currentChannels(['t_s', 'M1_a', 'M2_a', 'total_a', 'voltage_v']), ['M1_a', 'M2_a', 'total_a']);
  const text = describeCsvError({ message: 'not a number', details: { line: 6, column: 3, column_name: 'M2 [mA]', expected: 'a number' } });
  assert.equal(text, 'line 6, column 3 (“M2 [mA]”): not a number Expected: a number.');
  assert.equal(describeCsvError({ message: 'the file is empty', details: { line: 1, column: null } }), 'line 1: the file is empty');
  // The server's own message carries the location too: it is said once.
  assert.equal(describeCsvError({ message: 'line 1: the file is empty', details: { line: 1 } }), 'line 1: the file is empty');
  assert.equal(describeCsvError({ message: 'line 58, column 4: `x` is not a number', details: { line: 58, column: 4, column_name: 'M3' } }), 'line 58, column 4 (“M3”): `x` is not a number');
});


test('reading options: blanks left to detection, whole numbers ≥ 0 kept, anything else named by its field', () => {
  assert.deepEqual(readingOptions({ skipRows: '', headerRows: ' ' }), { options: {}, errors: [] });
  assert.deepEqual(readingOptions({ skipRows: '2', headerRows: '0' }), { options: { skip_rows: 2, header_rows: 0 }, errors: [] });
  for (const bad of ['-1', '1.5', 'two']) {
    const { options, errors } = readingOptions({ skipRows: bad, headerRows: bad });
    assert.deepEqual(options, {}, bad);
    assert.deepEqual(errors.map((e) => e.path), ['meta.skip_rows', 'meta.header_rows'], bad);
  }
  // The sample rate of a file without a time column: a number > 0, fractions allowed.
  assert.deepEqual(readingOptions({ sampleHz: ' 12.5 ' }), { options: { sample_hz: 12.5 }, errors: [] });
  for (const bad of ['0', '-5', 'fast']) {
    assert.deepEqual(readingOptions({ sampleHz: bad }).errors.map((e) => e.path), ['meta.sample_hz'], bad);
  }
});
