// The replay page: one or two 3D panes on one clock, linked plots, and the controls.

import { loadPayload } from './data.js';
import { Pane } from './scene.js';
import { Plots, RUN_COLORS } from './plots.js';
import './style.css';

const SPEEDS = [0.25, 0.5, 1, 2, 4, 8, 16];

function element(tag, attributes = {}, text = '') {
  const e = document.createElement(tag);
  for (const [k, v] of Object.entries(attributes)) e.setAttribute(k, v);
  if (text) e.textContent = text;
  return e;
}

function format(value, digits) {
  return Number.isFinite(value) ? value.toFixed(digits) : '—';
}

class Replay {
  constructor(runs) {
    this.runs = runs;
    this.time = 0;
    this.playing = false;
    this.speed = 1;
    this.duration = Math.max(...runs.map((r) => r.duration));
    // The frame step of the finest run: what "one frame" means for the step buttons.
    this.frameStep = Math.min(
      ...runs.map((r) => (r.times.length > 1 ? r.times[1] - r.times[0] : r.duration || 1)));

    const panes = document.getElementById('panes');
    document.getElementById('loading')?.remove();  // drawn until the panes are built
    this.panes = runs.map((run, k) => {
      const box = element('div', { class: 'pane' });
      panes.appendChild(box);
      const pane = new Pane(box, run);
      const hud = element('div', { class: 'hud' });
      hud.style.borderColor = RUN_COLORS[k];
      box.appendChild(hud);
      pane.hud = hud;
      pane.onChange = () => { this.dirty = true; };
      return pane;
    });
    this.plots = new Plots(document.getElementById('plots'), runs, (t) => this.seek(t));
    this.buildControls();
    // Panes share the row: size each when its box changes (and now, with all of them placed).
    const observer = new ResizeObserver(() => {
      for (const p of this.panes) p.resize();
      this.dirty = true;
    });
    for (const p of this.panes) {
      p.resize();
      observer.observe(p.container);
    }
    this.seek(0);
    this.last = performance.now();
    requestAnimationFrame((now) => this.tick(now));
  }

  buildControls() {
    const bar = document.getElementById('controls');
    const button = (label, title, onClick) => {
      const b = element('button', { type: 'button', title }, label);
      b.addEventListener('click', onClick);
      bar.appendChild(b);
      return b;
    };
    button('|◀', 'Back to the start', () => this.seek(0));
    button('◀', 'One frame back (←)', () => this.stepFrames(-1));
    this.playButton = button('▶', 'Play / pause (space)', () => this.setPlaying(!this.playing));
    this.playButton.id = 'play';
    button('▶|', 'One frame forward (→)', () => this.stepFrames(1));

    const speed = element('select', { id: 'speed', title: 'Playback speed' });
    for (const s of SPEEDS) {
      const o = element('option', { value: String(s) }, `${s}×`);
      if (s === 1) o.selected = true;
      speed.appendChild(o);
    }
    speed.addEventListener('change', () => { this.speed = Number(speed.value); });
    bar.appendChild(speed);

    this.slider = element('input', {
      id: 'time', type: 'range', min: '0', max: String(this.duration), step: 'any', value: '0',
      title: 'Time' });
    this.slider.addEventListener('input', () => this.seek(Number(this.slider.value)));
    bar.appendChild(this.slider);
    this.clock = element('span', { id: 'clock' });
    bar.appendChild(this.clock);

    const toggle = (id, label, initial, apply) => {
      const box = element('label', { class: 'toggle' });
      const input = element('input', { type: 'checkbox', id });
      input.checked = initial;
      input.addEventListener('change', () => { apply(input.checked); this.dirty = true; this.seek(this.time); });
      box.appendChild(input);
      box.appendChild(document.createTextNode(label));
      bar.appendChild(box);
    };
    toggle('trails', 'trails', true, (on) => this.panes.forEach((p) => { p.options.trails = on; }));
    toggle('links', 'links', true, (on) => this.panes.forEach((p) => { p.options.links = on; }));
    toggle('follow', 'follow swarm', false, (on) => this.panes.forEach((p) => { p.options.follow = on; }));
    toggle('plan', 'plan view', false, (on) => this.panes.forEach((p) => p.setPlan(on)));

    window.addEventListener('keydown', (e) => {
      if (e.target instanceof HTMLInputElement && e.target.type !== 'range' && e.target.type !== 'checkbox') return;
      if (e.key === ' ') { e.preventDefault(); this.setPlaying(!this.playing); }
      if (e.key === 'ArrowRight') { e.preventDefault(); this.stepFrames(1); }
      if (e.key === 'ArrowLeft') { e.preventDefault(); this.stepFrames(-1); }
    });
  }

  setPlaying(playing) {
    if (playing && this.time >= this.duration) this.time = 0;
    this.playing = playing;
    this.playButton.textContent = playing ? '⏸' : '▶';
  }

  stepFrames(n) {
    this.setPlaying(false);
    const f = Math.round(this.time / this.frameStep) + n;
    this.seek(f * this.frameStep);
  }

  seek(t) {
    this.time = Math.min(Math.max(t, 0), this.duration);
    for (const pane of this.panes) pane.update(this.time);
    this.slider.value = String(this.time);
    this.plots.setTime(this.time);
    this.updateText();
    this.dirty = true;
  }

  updateText() {
    this.clock.textContent = `t = ${this.time.toFixed(2)} s / ${this.duration.toFixed(1)} s`;
    for (const pane of this.panes) {
      const run = pane.run;
      const lines = [
        run.label,
        run.shown < run.nUav
          ? `showing ${run.shown} of ${run.nUav} UAVs (an even sample; links among them only)`
          : `${run.nUav} UAVs`,
        `e_q ${format(run.seriesAt('e_q', this.time), 2)} m · e_h ${format(run.seriesAt('e_h', this.time), 2)} m · ` +
          `λ2 ${format(run.seriesAt('lambda2', this.time), 3)} · min sep ${format(run.seriesAt('min_separation', this.time), 2)} m`,
        `${pane.options.links ? `${pane.linkCount}${pane.linksTruncated ? '+ (capped)' : ''} links · ` : ''}` +
          `frame ${pane.at.i + 1} of ${run.times.length} · grid cell ${pane.gridCell} m`,
      ];
      pane.hud.textContent = lines.join('\n');
    }
  }

  tick(now) {
    const elapsed = Math.min((now - this.last) / 1000, 0.25);
    this.last = now;
    if (this.playing) {
      const t = this.time + elapsed * this.speed;
      if (t >= this.duration) this.setPlaying(false);
      this.seek(t);
    }
    if (this.dirty) {
      for (const pane of this.panes) pane.render();
      this.dirty = false;
    }
    requestAnimationFrame((n) => this.tick(n));
  }
}

function start() {
  const title = document.getElementById('title');
  try {
    const runs = loadPayload(document);
    title.textContent = `wingflock replay: ${runs.map((r) => r.label).join('  |  ')}`;
    const replay = new Replay(runs);
    // For tests and for the curious, from the console.
    window.wingflockReplay = {
      replay,
      seek: (t) => replay.seek(t),
      uavCount: (k) => replay.panes[k].scene.children.filter((o) => o.isMesh && o.name === 'uav').length,
      uavPositions: (k) => replay.panes[k].uavs.map((m) => [m.position.x, m.position.y, m.position.z]),
      // Where each UAV is drawn in pane k's view, in normalised device coordinates ([-1, 1]
      // across and up is inside the pane).
      uavOnScreen: (k) => {
        const pane = replay.panes[k];
        pane.camera.updateMatrixWorld();
        return pane.uavs.map((m) => { const p = m.position.clone().project(pane.camera); return [p.x, p.y]; });
      },
      shown: (k) => replay.runs[k].shown,
      duration: replay.duration,
      ready: true,
    };
  } catch (error) {
    title.textContent = `wingflock replay: cannot show this file: ${error.message}`;
    const loading = document.getElementById('loading');
    if (loading) {
      loading.classList.add('failed');
      loading.lastElementChild.textContent = `Cannot show this file: ${error.message}`;
    }
    throw error;
  }
}

// After a frame, so the loading state is on screen while the data is decoded and the scene built.
requestAnimationFrame(() => setTimeout(start, 0));
