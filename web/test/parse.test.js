// node --test web/test: the page's parsing of its forms and messages (web/js/parse.js).
import assert from 'node:assert/strict';
import {test} from 'node:test';

import {amountGrams, amountOutcome, describe, fieldNumber, ResultLog, serveOutcome, speeds,
  tiltDegrees, wholeNumbers} from '../js/parse.js';

test('whole numbers: spaces and commas; the bad ones are named', () => {
  assert.deepEqual(wholeNumbers(' 3, 12 7 ', 'ids'), [3, 12, 7]);
  assert.deepEqual(wholeNumbers('', 'ids'), []);
  assert.throws(() => wholeNumbers('3, -1, 2.5, x', 'ids'),
                {message: 'ids: not whole numbers >= 0: -1, 2.5, x'});
});

test('a field is a finite number; empty is none', () => {
  assert.equal(fieldNumber(' 0.25 ', 'max distance'), 0.25);
  for (const text of ['', '  ', 'abc', 'Infinity', 'NaN']) {
    assert.throws(() => fieldNumber(text, 'max distance'),
                  {message: 'max distance: not a number'});
  }
});

test('an amount is positive grams', () => {
  assert.equal(amountGrams('80'), 80);
  for (const text of ['0', '-5', '', 'abc', 'Infinity']) {
    assert.throws(() => amountGrams(text),
                  {message: 'the amount must be a positive number of grams'});
  }
});

test('a pour report reads as one line, other results as their reason', () => {
  assert.equal(describe({reason: 'refused: 600 g is more than the bottle holds now'}),
               'refused: 600 g is more than the bottle holds now');
  assert.equal(describe({robot_poured_g: 79.6, human_poured_g: 81.2, robot_spilled_g: 0,
                         duration_ratio: 1.02, duration_ratio_bound: 1.5,
                         deviation_median_mm: 3.1}),
               'robot poured 79.6 g (the person 81.2 g), spilled 0 g, duration ratio 1.02 ' +
               '(bound 1.5), deviation 3.1 mm');
  assert.equal(amountOutcome({success: false, reason: 'fault: scale', final: false}).line,
               'failed: fault: scale (the arm is on its way back)');
  assert.equal(amountOutcome({success: true, reason: 'poured 80.2 g', final: true}).line,
               'success: poured 80.2 g');
});

test('tilt and speed of poses', () => {
  const half = Math.SQRT1_2;
  assert.ok(Math.abs(tiltDegrees({x: 0, y: 0, z: 0, w: 1})) < 1e-9);
  assert.ok(Math.abs(tiltDegrees({x: half, y: 0, z: 0, w: half}) - 90) < 1e-9);
  const at = (x) => ({position: {x, y: 0, z: 0}});
  assert.deepEqual(speeds([at(0), at(0.1), at(0.3), at(0.6)], [0, 1, 2, 3]),
                   [0, 0.15, 0.25, 0]);
});

test('the result of a call is the first of its service after it began', async () => {
  const log = new ResultLog(50);
  log.add(JSON.stringify({service: '/pour', reason: 'old'}), 100);
  const waiting = log.wait('/pour', 200);
  log.add(JSON.stringify({service: '/pourHumanly', reason: 'other'}), 210);
  log.add(JSON.stringify({service: '/pour', reason: 'new'}), 220);
  assert.equal((await waiting).reason, 'new');
  assert.equal(await log.wait('/smooth', 0), null);          // none came within 50 ms
  assert.throws(() => log.add('{not json', 300), SyntaxError);
});

test('a serve result: its reason and each order, a missing gram count as a dash', () => {
  const {text, line} = serveOutcome({success: false, reason: "order 1 failed: pick: no plan",
    rows: [{order: 0, slot: 'front', status: 'served', poured: 59.54, amount: 60},
           {order: 1, slot: 'back', status: 'failed', poured: null, amount: 40}]});
  assert.equal(text, 'not served: order 1 failed: pick: no plan');
  assert.equal(line, 'not served: order 1 failed: pick: no plan; #0 front served 59.5 of ' +
                     '60.0 g; #1 back failed - of 40.0 g');
  assert.equal(serveOutcome({success: true, reason: '', rows: []}).line, 'served');
});
