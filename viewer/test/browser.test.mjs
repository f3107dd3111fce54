// Headless-browser test of `wingflock view`: Debian's Chromium driven by playwright-core (its
// executablePath; no browser is ever downloaded). Runs the CLI to make a paper run pair and a
// 10^4-UAV run, writes their replays, opens each from disk and checks that it shows a loading
// state, then loads without a console error with every UAV of the first frame in view, draws
// one mesh per shown UAV, moves them when the slider moves, seeks from a plot click, and saves
// screenshots.
//
// Environment: WINGFLOCK (the binary), WINGFLOCK_SOURCE_DIR (the source tree), CHROMIUM
// (default /usr/bin/chromium), WINGFLOCK_SCREENSHOTS (folder for the PNGs; default a temp one).
import { test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import { execFileSync } from 'node:child_process';
import { mkdtempSync, mkdirSync, rmSync, statSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { join, resolve } from 'node:path';
import { pathToFileURL } from 'node:url';
import { chromium } from 'playwright-core';

const wingflock = process.env.WINGFLOCK ?? resolve('build/release/wingflock');
const source = process.env.WINGFLOCK_SOURCE_DIR ?? resolve('.');
const work = mkdtempSync(join(tmpdir(), 'wingflock-view-'));
const shots = process.env.WINGFLOCK_SCREENSHOTS ?? join(work, 'screenshots'); // kept only when given
mkdirSync(shots, { recursive: true });

function cli(...args) {
  return execFileSync(wingflock, args, { encoding: 'utf8', stdio: ['ignore', 'pipe', 'pipe'] });
}

let browser;
const replays = {};

before(async () => {
  const case1 = join(source, 'scenarios/paper/case1.yaml');
  cli('run', case1, '--method', 'normal', '--seed', '7', '--out', join(work, 'normal'));
  cli('run', case1, '--method', 'proposed', '--seed', '7', '--out', join(work, 'proposed'));
  // 10^4 UAVs at the paper's density: the scale family grows the geometry with sqrt(N / 20).
  cli('run', join(source, 'scenarios/scale/case1.yaml'), '--n-uav', '10000', '--duration', '6',
    '--method', 'normal', '--seed', '3', '--out', join(work, 'big'),
    '--set', 'output.states_max_uav=10000', '--set', 'output.states_every=8');
  replays.pair = join(work, 'pair.html');
  cli('view', join(work, 'normal'), join(work, 'proposed'), '-o', replays.pair);
  replays.single = join(work, 'single.html');
  cli('view', join(work, 'normal'), '-o', replays.single);
  replays.big = join(work, 'big.html');
  cli('view', join(work, 'big'), '-o', replays.big);
  browser = await chromium.launch({
    executablePath: process.env.CHROMIUM ?? '/usr/bin/chromium',
    // WebGL without a GPU: Chromium's software rasteriser.
    args: ['--use-angle=swiftshader', '--enable-unsafe-swiftshader'],
  });
});

after(async () => {
  await browser?.close();
  rmSync(work, { recursive: true, force: true });
});

/** Opens a replay from disk; returns the page and the console errors seen so far. */
async function open(file) {
  const page = await browser.newPage({ viewport: { width: 1500, height: 850 } });
  const errors = [];
  page.on('console', (m) => { if (m.type() === 'error') errors.push(m.text()); });
  page.on('pageerror', (e) => errors.push(e.message));
  page.on('request', (r) => {
    if (!r.url().startsWith('file:') && !r.url().startsWith('data:') && !r.url().startsWith('blob:')) {
      errors.push(`network request: ${r.url()}`);
    }
  });
  await page.goto(pathToFileURL(file).href);
  await page.waitForFunction(() => window.wingflockReplay?.ready, null, { timeout: 60000 });
  return { page, errors };
}

const positions = (page, k) => page.evaluate((run) => window.wingflockReplay.uavPositions(run), k);

/** Largest distance any UAV moved between two position lists [m]. */
function moved(a, b) {
  return Math.max(...a.map((p, i) => Math.hypot(p[0] - b[i][0], p[1] - b[i][1], p[2] - b[i][2])));
}

/** Clicks the time slider at a fraction of its width, as a user would. */
async function clickSlider(page, fraction) {
  const box = await page.locator('#time').boundingBox();
  await page.mouse.click(box.x + box.width * fraction, box.y + box.height / 2);
}

/** Largest |coordinate| of pane k's UAVs on screen, in normalised device coordinates. */
async function farthestOnScreen(page, k) {
  const points = await page.evaluate((run) => window.wingflockReplay.uavOnScreen(run), k);
  return Math.max(...points.flat().map(Math.abs));
}

test('the page shows a loading state, then every UAV of the first frame within its pane', async () => {
  // What is on screen while the browser still reads the data: the page before its script runs.
  const still = await browser.newContext({ javaScriptEnabled: false, viewport: { width: 1500, height: 850 } });
  const before = await still.newPage();
  await before.goto(pathToFileURL(replays.pair).href);
  assert.ok(await before.locator('#loading').isVisible(), 'no loading state before the script runs');
  assert.match(await before.locator('#loading').innerText(), /Loading the replay/);
  await before.screenshot({ path: join(shots, 'replay-loading.png') });
  await still.close();

  for (const [name, panes] of [['pair', 2], ['single', 1], ['big', 1]]) {
    const { page, errors } = await open(replays[name]);
    assert.equal(await page.locator('#loading').count(), 0, `${name}: the loading state stays`);
    for (let k = 0; k < panes; ++k) {
      const far = await farthestOnScreen(page, k);
      assert.ok(far < 0.98, `${name}, pane ${k}: a UAV of the first frame drawn at ${far} (outside 1)`);
    }
    await page.check('#plan');
    for (let k = 0; k < panes; ++k) {
      const far = await farthestOnScreen(page, k);
      assert.ok(far < 0.98, `${name}, pane ${k}, plan view: a UAV drawn at ${far}`);
    }
    assert.deepEqual(errors, []);
    await page.close();
  }
});

test('two paper runs: a mesh per UAV in each pane, slider moves them, no errors', async () => {
  const { page, errors } = await open(replays.pair);
  for (const k of [0, 1]) {
    assert.equal(await page.evaluate((r) => window.wingflockReplay.shown(r), k), 20);
    assert.equal(await page.evaluate((r) => window.wingflockReplay.uavCount(r), k), 20);
  }
  const start = [await positions(page, 0), await positions(page, 1)];
  await clickSlider(page, 0.5);
  const t = await page.evaluate(() => window.wingflockReplay.replay.time);
  assert.ok(t > 30 && t < 50, `slider at half of 80 s gave t = ${t}`);
  for (const k of [0, 1]) {
    const d = moved(start[k], await positions(page, k));
    assert.ok(d > 100, `run ${k}: UAVs moved only ${d} m in ${t} s`);
  }
  await page.waitForTimeout(300);
  await page.screenshot({ path: join(shots, 'replay-pair.png') });
  assert.deepEqual(errors, []);
  await page.close();
});

test('a click on a plot seeks the replay; play advances the clock', async () => {
  const { page, errors } = await open(replays.single);
  const over = page.locator('[data-plot="e_q"]');
  const box = await over.boundingBox();
  await page.mouse.click(box.x + box.width * 0.25, box.y + box.height / 2);
  const t = await page.evaluate(() => window.wingflockReplay.replay.time);
  assert.ok(t > 15 && t < 25, `a click at a quarter of the e_q plot gave t = ${t}`);
  const slider = Number(await page.locator('#time').inputValue());
  assert.ok(Math.abs(slider - t) < 1e-6, 'the slider follows a seek');
  await page.click('#play');
  await page.waitForTimeout(700);
  const later = await page.evaluate(() => window.wingflockReplay.replay.time);
  assert.ok(later > t, `playing did not advance the clock (${t} -> ${later})`);
  await page.click('#play');
  await page.check('#plan');
  await page.check('#follow');
  await page.waitForTimeout(300);
  await page.screenshot({ path: join(shots, 'replay-plan.png') });
  assert.deepEqual(errors, []);
  await page.close();
});

test('10^4 UAVs: a stated sample of 1000 drawn, under 50 MB, plays', async () => {
  const bytes = statSync(replays.big).size;
  assert.ok(bytes < 50e6, `replay of 10^4 UAVs is ${bytes} bytes`);
  const { page, errors } = await open(replays.big);
  assert.equal(await page.evaluate(() => window.wingflockReplay.shown(0)), 1000);
  assert.equal(await page.evaluate(() => window.wingflockReplay.uavCount(0)), 1000);
  const hud = await page.locator('.hud').innerText();
  assert.match(hud, /showing 1000 of 10000 UAVs/);
  const start = await positions(page, 0);
  await clickSlider(page, 0.9);
  assert.ok(moved(start, await positions(page, 0)) > 10);
  // The work of one frame of playback: move everything to the next time, draw the pane.
  // Reported, not asserted (software WebGL here; headless Chromium also paces
  // requestAnimationFrame slowly, so a frame count would measure the pacing, not the page).
  const frameMs = await page.evaluate(() => {
    const { replay } = window.wingflockReplay;
    const start = performance.now();
    for (let k = 0; k < 30; ++k) {
      replay.seek((k / 30) * replay.duration);
      for (const pane of replay.panes) pane.render();
    }
    return (performance.now() - start) / 30;
  });
  console.log(`10^4-UAV replay (1000 drawn): ${frameMs.toFixed(1)} ms of work per frame (seek + draw)`);
  await page.click('#play');
  await page.waitForTimeout(500);
  await page.click('#play');
  await page.waitForTimeout(300);
  await page.screenshot({ path: join(shots, 'replay-10k.png') });
  assert.deepEqual(errors, []);
  await page.close();
});
