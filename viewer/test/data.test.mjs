// The viewer's payload decoding and interpolation, without a browser.
import { test } from 'node:test';
import assert from 'node:assert/strict';
import { decodeFloats, frameAt, Run } from '../src/data.js';

const b64 = (values) => Buffer.from(new Float32Array(values).buffer).toString('base64');

test('decodeFloats reads little-endian float32', () => {
  assert.deepEqual(Array.from(decodeFloats(b64([1.5, -2, 0.25]))), [1.5, -2, 0.25]);
  assert.equal(decodeFloats('').length, 0);
});

test('frameAt finds the last frame at or before t', () => {
  const times = new Float32Array([0, 1, 2, 4]);
  assert.deepEqual([-1, 0, 0.5, 1, 3.9, 4, 9].map((t) => frameAt(times, t)), [0, 0, 0, 1, 2, 3, 3]);
});

function run() {
  return new Run({
    label: 'r', n_uav: 2, shown_uav: 2, r: 25, d: 20, uav_ids: [0, 1],
    frames: {
      t: b64([0, 2]),
      positions: b64([0, 0, 100, 10, 0, 100, /* t = 2 */ 4, 0, 100, 10, 8, 100]),
      headings: b64([3.0, 0, -3.0, 1]),
      mean: b64([5, 0, 100, 7, 4, 100]),
      leader: b64([0, 0, 100, 0, 2, 0, 100, 0]),
    },
    leader_path: b64([0, 0, 100]),
    series: { t: b64([0, 1]), e_q: b64([5, NaN]) },
    obstacles: [], bounds: { min: [0, 0, 100], max: [10, 8, 100] }, metrics: {},
  });
}

test('positions interpolate linearly between frames', () => {
  const r = run();
  const at = r.locate(0.5);
  assert.deepEqual([at.i, at.j, at.w], [0, 1, 0.25]);
  assert.deepEqual(r.uavPosition(0, at, [0, 0, 0]), [1, 0, 100]);
  assert.deepEqual(r.uavPosition(1, r.locate(5), [0, 0, 0]), [10, 8, 100]);
  assert.deepEqual(r.record(r.mean, 3, r.locate(1), [0, 0, 0]), [6, 2, 100]);
});

test('headings interpolate the short way round', () => {
  const r = run();
  const psi = r.uavHeading(0, r.locate(1)); // 3.0 -> -3.0 through pi, not through 0
  assert.ok(Math.abs(Math.abs(psi) - (3.0 + (2 * Math.PI - 6.0) / 2)) < 1e-6, `psi = ${psi}`);
  assert.ok(Math.abs(r.uavHeading(1, r.locate(1)) - 0.5) < 1e-6);
});

test('series read the nearest earlier sample; NaN stays NaN', () => {
  const r = run();
  assert.equal(r.seriesAt('e_q', 0.7), 5);
  assert.ok(Number.isNaN(r.seriesAt('e_q', 1.2)));
});
