// The replay payload written by `wingflock view` (docs/replay.md): JSON with base64
// little-endian float32 arrays. This module decodes it and answers "where is everything at
// time t" by linear interpolation between recorded frames.

/** Decodes a base64 string of little-endian float32 values. */
export function decodeFloats(base64) {
  const bytes = Uint8Array.from(atob(base64), (c) => c.charCodeAt(0));
  return new Float32Array(bytes.buffer);
}

/** Index i of the last frame with times[i] <= t (0 before the first), by bisection. */
export function frameAt(times, t) {
  let lo = 0;
  let hi = times.length - 1;
  if (t >= times[hi]) return hi;
  while (hi - lo > 1) {
    const mid = (lo + hi) >> 1;
    if (times[mid] <= t) lo = mid;
    else hi = mid;
  }
  return lo;
}

/** Shortest signed angle from a to b [rad]. */
function angleDelta(a, b) {
  let d = (b - a) % (2 * Math.PI);
  if (d > Math.PI) d -= 2 * Math.PI;
  if (d < -Math.PI) d += 2 * Math.PI;
  return d;
}

/** One run of the payload, decoded. */
export class Run {
  constructor(raw) {
    this.raw = raw;
    this.label = raw.label;
    this.nUav = raw.n_uav;
    this.shown = raw.shown_uav;
    this.radius = raw.r;
    this.spacing = raw.d;
    this.times = decodeFloats(raw.frames.t);
    this.positions = decodeFloats(raw.frames.positions); // [frame][uav][x, y, h]
    this.headings = decodeFloats(raw.frames.headings); // [frame][uav] psi
    this.mean = decodeFloats(raw.frames.mean); // [frame][x, y, h], over all UAVs
    this.leader = decodeFloats(raw.frames.leader); // [frame][x, y, h, psi]
    this.leaderPath = decodeFloats(raw.leader_path); // [point][x, y, h]
    this.series = {};
    for (const [name, values] of Object.entries(raw.series)) {
      this.series[name] = decodeFloats(values);
    }
    this.obstacles = raw.obstacles;
    this.bounds = raw.bounds;
    this.metrics = raw.metrics;
    this.duration = this.times[this.times.length - 1];
  }

  /** Frame index and interpolation weight at time t. */
  locate(t) {
    const i = frameAt(this.times, t);
    if (i + 1 >= this.times.length) return { i, j: i, w: 0 };
    const span = this.times[i + 1] - this.times[i];
    const w = span > 0 ? Math.min(Math.max((t - this.times[i]) / span, 0), 1) : 0;
    return { i, j: i + 1, w };
  }

  /** Position of shown UAV k at (i, j, w) into out[0..2]. */
  uavPosition(k, at, out) {
    const a = (at.i * this.shown + k) * 3;
    const b = (at.j * this.shown + k) * 3;
    for (let c = 0; c < 3; ++c) {
      out[c] = this.positions[a + c] + at.w * (this.positions[b + c] - this.positions[a + c]);
    }
    return out;
  }

  uavHeading(k, at) {
    const a = this.headings[at.i * this.shown + k];
    const b = this.headings[at.j * this.shown + k];
    return a + at.w * angleDelta(a, b);
  }

  /** Interpolates a per-frame record of `width` floats (mean: 3, leader: 4). */
  record(array, width, at, out) {
    for (let c = 0; c < width; ++c) {
      const a = array[at.i * width + c];
      const b = array[at.j * width + c];
      out[c] = c === 3 ? a + at.w * angleDelta(a, b) : a + at.w * (b - a);
    }
    return out;
  }

  /** Value of a time series at t (nearest earlier sample); NaN where undefined. */
  seriesAt(name, t) {
    const i = frameAt(this.series.t, t);
    return this.series[name][i];
  }
}

/** Reads the payload embedded in the page. */
export function loadPayload(doc) {
  const node = doc.getElementById('wingflock-data');
  const payload = JSON.parse(node.textContent);
  if (payload.format !== 'wingflock-replay' || payload.version !== 1) {
    throw new Error(`unsupported replay payload ${payload.format} v${payload.version}`);
  }
  return payload.runs.map((raw) => new Run(raw));
}
