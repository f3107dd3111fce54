// One 3D pane of the replay: the swarm of one run over a ground grid, in the run's own
// coordinates (x east, y north, h up; three.js is set z-up to match).

import * as THREE from 'three';
import { OrbitControls } from 'three/examples/jsm/controls/OrbitControls.js';

const UAV_COLOR = 0x1f3b73;
const LEADER_COLOR = 0xd62728;
const MEAN_COLOR = 0x1f77b4;
const LINK_COLOR = 0x7f8c9a;
const OBSTACLE_COLOR = 0x8c8c8c;
const MAX_LINKS = 200000;

/** 1, 2 or 5 times a power of ten, the smallest such >= x. */
function niceStep(x) {
  const p = 10 ** Math.floor(Math.log10(x));
  for (const m of [1, 2, 5, 10]) if (m * p >= x) return m * p;
  return 10 * p;
}

/** A flat triangle in the xy plane pointing along +x, `length` long. */
function triangleGeometry(length) {
  const g = new THREE.BufferGeometry();
  const l = length;
  const v = new Float32Array([l * 0.6, 0, 0, -l * 0.4, l * 0.35, 0, -l * 0.4, -l * 0.35, 0]);
  g.setAttribute('position', new THREE.BufferAttribute(v, 3));
  return g;
}

function textSprite(text, worldHeight) {
  const canvas = document.createElement('canvas');
  const ctx = canvas.getContext('2d');
  const px = 48;
  ctx.font = `${px}px sans-serif`;
  canvas.width = Math.ceil(ctx.measureText(text).width) + 8;
  canvas.height = px + 12;
  ctx.font = `${px}px sans-serif`;
  ctx.fillStyle = '#444';
  ctx.textBaseline = 'middle';
  ctx.fillText(text, 4, canvas.height / 2);
  const texture = new THREE.CanvasTexture(canvas);
  const sprite = new THREE.Sprite(new THREE.SpriteMaterial({ map: texture, depthTest: false }));
  sprite.scale.set((worldHeight * canvas.width) / canvas.height, worldHeight, 1);
  return sprite;
}

/** Sends the first `floats` values of a dynamic attribute to the GPU, not its whole capacity. */
function upload(attribute, floats) {
  attribute.clearUpdateRanges();
  attribute.addUpdateRange(0, Math.max(floats, 1));
  attribute.needsUpdate = true;
}

function lineFrom(points, color, width = 1) {
  const g = new THREE.BufferGeometry();
  g.setAttribute('position', new THREE.BufferAttribute(points, 3));
  return new THREE.Line(g, new THREE.LineBasicMaterial({ color, linewidth: width }));
}

export class Pane {
  /** @param {HTMLElement} container  @param {import('./data.js').Run} run */
  constructor(container, run) {
    this.container = container;
    this.run = run;
    this.options = { trails: true, links: true, follow: false, plan: false, trailFrames: 40 };

    this.renderer = new THREE.WebGLRenderer({ antialias: true, preserveDrawingBuffer: true });
    this.renderer.setPixelRatio(window.devicePixelRatio);
    this.renderer.setClearColor(0xf7f7f4);
    container.appendChild(this.renderer.domElement);

    this.scene = new THREE.Scene();
    this.scene.add(new THREE.AmbientLight(0xffffff, 0.8));
    const sun = new THREE.DirectionalLight(0xffffff, 0.6);
    sun.position.set(1, -1, 2);
    this.scene.add(sun);

    const b = run.bounds;
    this.center = new THREE.Vector3(
      (b.min[0] + b.max[0]) / 2, (b.min[1] + b.max[1]) / 2, (b.min[2] + b.max[2]) / 2);
    this.extent = Math.max(b.max[0] - b.min[0], b.max[1] - b.min[1], b.max[2] - b.min[2], 50);

    this.buildGround();
    this.buildObstacles();
    this.buildPaths();
    this.buildSwarm();
    this.buildCameras();
    this.resize();
  }

  buildGround() {
    this.gridCell = niceStep((this.extent * 1.3) / 12);
    const divisions = 2 * Math.ceil((this.extent * 1.3) / this.gridCell / 2);
    const grid = new THREE.GridHelper(divisions * this.gridCell, divisions, 0xb0b0b0, 0xdcdcdc);
    grid.rotation.x = Math.PI / 2; // GridHelper lies in xz; ours is the xy ground plane
    const cx = Math.round(this.center.x / this.gridCell) * this.gridCell;
    const cy = Math.round(this.center.y / this.gridCell) * this.gridCell;
    grid.position.set(cx, cy, 0);
    grid.name = 'ground';
    this.scene.add(grid);
    // Metre labels along the south and west edges of the grid.
    const half = (divisions * this.gridCell) / 2;
    const labelHeight = this.gridCell * 0.35;
    const every = Math.max(1, Math.round(divisions / 6));
    for (let k = 0; k <= divisions; k += every) {
      const x = cx - half + k * this.gridCell;
      const sx = textSprite(`${Math.round(x)} m`, labelHeight);
      sx.position.set(x, cy - half - labelHeight, 0);
      this.scene.add(sx);
      const y = cy - half + k * this.gridCell;
      const sy = textSprite(`${Math.round(y)} m`, labelHeight);
      sy.position.set(cx - half - labelHeight * 3, y, 0);
      this.scene.add(sy);
    }
  }

  buildObstacles() {
    const b = this.run.bounds;
    const material = new THREE.MeshLambertMaterial({
      color: OBSTACLE_COLOR, transparent: true, opacity: 0.55 });
    const edges = new THREE.LineBasicMaterial({ color: 0x555555 });
    for (const o of this.run.obstacles) {
      let mesh;
      if (o.type === 'cylinder') {
        const bottom = o.bottom ?? 0;
        const top = o.top ?? Math.max(b.max[2] * 1.3, bottom + 10);
        const geometry = new THREE.CylinderGeometry(o.radius, o.radius, top - bottom, 48, 1);
        mesh = new THREE.Mesh(geometry, material);
        mesh.rotation.x = Math.PI / 2; // three's cylinders stand along y; ours along h
        mesh.position.set(o.x, o.y, (top + bottom) / 2);
        mesh.add(new THREE.LineSegments(new THREE.EdgesGeometry(geometry, 30), edges));
      } else {
        const geometry = new THREE.SphereGeometry(o.radius, 32, 16);
        mesh = new THREE.Mesh(geometry, material);
        mesh.position.set(o.x, o.y, o.h);
      }
      mesh.name = 'obstacle';
      this.scene.add(mesh);
    }
  }

  buildPaths() {
    const run = this.run;
    this.scene.add(lineFrom(run.leaderPath, LEADER_COLOR));
    const mean = new THREE.Line(new THREE.BufferGeometry(), new THREE.LineBasicMaterial({ color: MEAN_COLOR }));
    mean.geometry.setAttribute('position', new THREE.BufferAttribute(run.mean, 3));
    mean.name = 'mean-path';
    this.meanPath = mean;
    this.scene.add(mean);

    const size = Math.max(run.spacing * 0.45, this.extent / 250);
    this.leaderMesh = new THREE.Mesh(
      triangleGeometry(size * 1.6),
      new THREE.MeshBasicMaterial({ color: LEADER_COLOR, side: THREE.DoubleSide }));
    this.leaderMesh.name = 'leader';
    this.scene.add(this.leaderMesh);
    this.meanMarker = new THREE.Mesh(
      new THREE.SphereGeometry(size * 0.3, 12, 8), new THREE.MeshBasicMaterial({ color: MEAN_COLOR }));
    this.scene.add(this.meanMarker);
  }

  buildSwarm() {
    const run = this.run;
    const size = Math.max(run.spacing * 0.45, this.extent / 250);
    const geometry = triangleGeometry(size);
    const material = new THREE.MeshBasicMaterial({ color: UAV_COLOR, side: THREE.DoubleSide });
    this.uavs = [];
    for (let k = 0; k < run.shown; ++k) {
      const mesh = new THREE.Mesh(geometry, material);
      mesh.name = 'uav';
      mesh.userData.uav = run.raw.uav_ids[k];
      mesh.matrixAutoUpdate = true;
      this.uavs.push(mesh);
      this.scene.add(mesh);
    }

    const trailVertices = run.shown * (this.options.trailFrames - 1) * 2;
    this.trails = new THREE.LineSegments(
      new THREE.BufferGeometry(), new THREE.LineBasicMaterial({ color: 0x6b8cc7, transparent: true, opacity: 0.6 }));
    this.trails.geometry.setAttribute('position', new THREE.BufferAttribute(new Float32Array(trailVertices * 3), 3));
    this.trails.frustumCulled = false;
    this.scene.add(this.trails);

    const maxLinks = Math.min(MAX_LINKS, (run.shown * (run.shown - 1)) / 2);
    this.maxLinks = maxLinks;
    this.links = new THREE.LineSegments(
      new THREE.BufferGeometry(), new THREE.LineBasicMaterial({ color: LINK_COLOR, transparent: true, opacity: 0.5 }));
    this.links.geometry.setAttribute('position', new THREE.BufferAttribute(new Float32Array(Math.max(maxLinks, 1) * 6), 3));
    this.links.frustumCulled = false;
    this.scene.add(this.links);
    this.linkCount = 0;
    this.linksTruncated = false;
    this.scratch = new Float32Array(run.shown * 3);
  }

  buildCameras() {
    const far = this.extent * 50;
    this.perspective = new THREE.PerspectiveCamera(45, 1, this.extent / 2000, far);
    this.perspective.up.set(0, 0, 1);
    this.perspective.position.set(
      this.center.x - this.extent * 0.35, this.center.y - this.extent * 0.75, this.center.z + this.extent * 0.5);
    this.orbit = new OrbitControls(this.perspective, this.renderer.domElement);
    this.orbit.target.copy(this.center);
    this.orbit.update();

    // Until the user moves a camera, each resize frames the whole scene anew.
    this.framed = true;
    this.orbit.addEventListener('start', () => { this.framed = false; });

    this.ortho = new THREE.OrthographicCamera(-1, 1, 1, -1, -far, far);
    this.ortho.up.set(0, 1, 0);
    this.ortho.position.set(this.center.x, this.center.y, this.center.z + this.extent);
    this.ortho.lookAt(this.center.x, this.center.y, 0);
    this.planControls = new OrbitControls(this.ortho, this.renderer.domElement);
    this.planControls.enableRotate = false;
    this.planControls.screenSpacePanning = true;
    this.planControls.target.set(this.center.x, this.center.y, 0);
    this.planControls.enabled = false;
    this.planControls.addEventListener('start', () => { this.planFramed = false; });
    this.planFramed = true;
    this.planHalfHeight = this.extent * 0.6;

    this.onChange = () => {};
    for (const c of [this.orbit, this.planControls]) c.addEventListener('change', () => this.onChange());
  }

  /**
   * Moves the perspective camera along its line of sight to the nearest distance at which
   * every corner of the run's bounds (the swarm at every frame, the leader's path) lies in
   * the view, with a margin. A corner v from the target, seen from distance d along the unit
   * w, is at depth d - v.w, and in view while |v.right| and |v.up| stay within depth times
   * the tangents of the half angles.
   */
  frameAll() {
    const camera = this.perspective;
    const target = this.orbit.target;
    const w = camera.position.clone().sub(target).normalize();
    const right = new THREE.Vector3().crossVectors(camera.up, w).normalize();
    const up = new THREE.Vector3().crossVectors(w, right);
    const margin = 0.9;
    const tanV = Math.tan((camera.fov * Math.PI) / 360) * margin;
    const tanH = tanV * camera.aspect;
    const b = this.run.bounds;
    let d = this.extent / 100;
    for (const x of [b.min[0], b.max[0]]) for (const y of [b.min[1], b.max[1]]) for (const z of [b.min[2], b.max[2]]) {
      const v = new THREE.Vector3(x, y, z).sub(target);
      d = Math.max(d, v.dot(w) + Math.abs(v.dot(right)) / tanH, v.dot(w) + Math.abs(v.dot(up)) / tanV);
    }
    camera.position.copy(target).addScaledVector(w, d);
    this.orbit.update();
  }

  get camera() {
    return this.options.plan ? this.ortho : this.perspective;
  }

  setPlan(plan) {
    this.options.plan = plan;
    this.orbit.enabled = !plan;
    this.planControls.enabled = plan;
    this.resize();
  }

  resize() {
    const w = Math.max(this.container.clientWidth, 10);
    const h = Math.max(this.container.clientHeight, 10);
    this.renderer.setSize(w, h, false);
    this.renderer.domElement.style.width = '100%';
    this.renderer.domElement.style.height = '100%';
    this.perspective.aspect = w / h;
    // At least 60 degrees across, so a narrow pane (two runs side by side) still shows the scene.
    const across = Math.tan(Math.PI / 6) / this.perspective.aspect;
    this.perspective.fov = Math.max(45, (2 * Math.atan(across) * 180) / Math.PI);
    this.perspective.updateProjectionMatrix();
    if (this.framed) this.frameAll();
    if (this.planFramed) {
      const b = this.run.bounds;
      const halfX = (b.max[0] - b.min[0]) / 2, halfY = (b.max[1] - b.min[1]) / 2;
      this.planHalfHeight = Math.max(halfY, (halfX * h) / w, 10) * 1.1;
    }
    const hh = this.planHalfHeight;
    this.ortho.left = (-hh * w) / h;
    this.ortho.right = (hh * w) / h;
    this.ortho.top = hh;
    this.ortho.bottom = -hh;
    this.ortho.updateProjectionMatrix();
  }

  /** Moves everything to time t. */
  update(t) {
    const run = this.run;
    const at = run.locate(t);
    this.at = at;
    const p = [0, 0, 0];
    for (let k = 0; k < run.shown; ++k) {
      run.uavPosition(k, at, p);
      this.scratch[3 * k] = p[0];
      this.scratch[3 * k + 1] = p[1];
      this.scratch[3 * k + 2] = p[2];
      const mesh = this.uavs[k];
      mesh.visible = Number.isFinite(p[0]);  // NaN: the UAV was lost (failures)
      mesh.position.set(p[0], p[1], p[2]);
      mesh.rotation.z = run.uavHeading(k, at);
    }
    const leader = run.record(run.leader, 4, at, [0, 0, 0, 0]);
    this.leaderMesh.position.set(leader[0], leader[1], leader[2]);
    this.leaderMesh.rotation.z = leader[3];
    const mean = run.record(run.mean, 3, at, [0, 0, 0]);
    this.meanMarker.position.set(mean[0], mean[1], mean[2]);
    this.meanPath.geometry.setDrawRange(0, at.i + 1);

    this.updateTrails(at);
    this.updateLinks();
    if (this.options.follow) this.follow(new THREE.Vector3(mean[0], mean[1], mean[2]));
  }

  updateTrails(at) {
    const run = this.run;
    this.trails.visible = this.options.trails;
    if (!this.options.trails) return;
    const frames = this.options.trailFrames;
    const first = Math.max(0, at.i - frames + 1);
    const buffer = this.trails.geometry.attributes.position.array;
    let n = 0;
    for (let k = 0; k < run.shown; ++k) {
      for (let f = first; f < at.i; ++f) {
        const a = (f * run.shown + k) * 3;
        const b = ((f + 1) * run.shown + k) * 3;
        if (!Number.isFinite(run.positions[b])) break;  // lost from frame f + 1 on
        buffer[n++] = run.positions[a]; buffer[n++] = run.positions[a + 1]; buffer[n++] = run.positions[a + 2];
        buffer[n++] = run.positions[b]; buffer[n++] = run.positions[b + 1]; buffer[n++] = run.positions[b + 2];
      }
    }
    this.trails.geometry.setDrawRange(0, n / 3);
    upload(this.trails.geometry.attributes.position, n);
  }

  /** Links of the current step among the shown UAVs: pairs within r, by a uniform grid. */
  updateLinks() {
    this.links.visible = this.options.links;
    if (!this.options.links) return;
    const run = this.run;
    const r = run.radius;
    const q = this.scratch;
    const n = run.shown;
    // Integer cell coordinates from the sample's bounding box, one numeric key per cell.
    const lo = [Infinity, Infinity, Infinity];
    const hi = [-Infinity, -Infinity, -Infinity];
    const flying = [];  // the shown UAVs not lost
    for (let k = 0; k < n; ++k) if (Number.isFinite(q[3 * k])) flying.push(k);
    for (const k of flying) {
      for (let c = 0; c < 3; ++c) {
        lo[c] = Math.min(lo[c], q[3 * k + c]);
        hi[c] = Math.max(hi[c], q[3 * k + c]);
      }
    }
    const dims = hi.map((h, c) => Math.floor((h - lo[c]) / r) + 3);
    const cellOf = (k, c) => Math.floor((q[3 * k + c] - lo[c]) / r) + 1;
    const key = (x, y, z) => (x * dims[1] + y) * dims[2] + z;
    const cells = new Map();
    for (const k of flying) {
      const c = key(cellOf(k, 0), cellOf(k, 1), cellOf(k, 2));
      const list = cells.get(c);
      if (list) list.push(k);
      else cells.set(c, [k]);
    }
    const buffer = this.links.geometry.attributes.position.array;
    let count = 0;
    this.linksTruncated = false;
    const r2 = r * r;
    outer: for (const k of flying) {
      const cx = cellOf(k, 0), cy = cellOf(k, 1), cz = cellOf(k, 2);
      for (let dx = -1; dx <= 1; ++dx) for (let dy = -1; dy <= 1; ++dy) for (let dz = -1; dz <= 1; ++dz) {
        const list = cells.get(key(cx + dx, cy + dy, cz + dz));
        if (!list) continue;
        for (const m of list) {
          if (m <= k) continue;
          const ex = q[3 * m] - q[3 * k], ey = q[3 * m + 1] - q[3 * k + 1], ez = q[3 * m + 2] - q[3 * k + 2];
          if (ex * ex + ey * ey + ez * ez > r2) continue;
          if (count >= this.maxLinks) { this.linksTruncated = true; break outer; }
          const at = count * 6;
          buffer[at] = q[3 * k]; buffer[at + 1] = q[3 * k + 1]; buffer[at + 2] = q[3 * k + 2];
          buffer[at + 3] = q[3 * m]; buffer[at + 4] = q[3 * m + 1]; buffer[at + 5] = q[3 * m + 2];
          ++count;
        }
      }
    }
    this.linkCount = count;
    this.links.geometry.setDrawRange(0, count * 2);
    upload(this.links.geometry.attributes.position, count * 6);
  }

  /** Keeps the camera's offset from the swarm mean, so the swarm stays in view. */
  follow(mean) {
    const controls = this.options.plan ? this.planControls : this.orbit;
    const target = this.options.plan ? new THREE.Vector3(mean.x, mean.y, 0) : mean;
    const shift = target.clone().sub(controls.target);
    controls.target.add(shift);
    controls.object.position.add(shift);
    controls.update();
  }

  render() {
    this.renderer.render(this.scene, this.camera);
  }
}
