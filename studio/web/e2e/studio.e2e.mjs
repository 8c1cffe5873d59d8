// End-to-end test of `matgraph serve` in a real browser: Debian's Chromium, headless, driven by
// playwright-core. Usage: node e2e/studio.e2e.mjs MATGRAPH_BINARY [SCREENSHOT.png] [RESULTS.csv]
// Makes its own material (`matgraph create` on the bundled photo), starts the server, and checks: a
// non-blank sheet, the light drag changing the object (and the frames per second it delivers), a slider
// changing the sheet, a map file rewritten on disk showing up, a brush stroke landing in the saved map.
import { spawn, execFileSync } from 'node:child_process';
import fs from 'node:fs';
import os from 'node:os';
import path from 'node:path';
import { fileURLToPath } from 'node:url';
import { chromium } from 'playwright-core';

const here = path.dirname(fileURLToPath(import.meta.url));
const repo = path.resolve(here, '../../..');
const [bin, screenshot, resultsCsv] = process.argv.slice(2);
if (!bin) throw new Error('usage: node e2e/studio.e2e.mjs MATGRAPH_BINARY [SCREENSHOT.png] [RESULTS.csv]');

let failures = 0;
function check(ok, what) {
  console.log(`${ok ? 'ok  ' : 'FAIL'} ${what}`);
  if (!ok) failures += 1;
}

// Reads `read()` every 100 ms until `ok` holds of its value or `ms` pass; gives the last value read. Under a
// sanitizer on a loaded machine the server answers an edit in seconds, so a test waits for the state it
// asks for rather than reading it once.
async function until(read, ok, ms = 20000) {
  let v = await read();
  for (const end = Date.now() + ms; !ok(v) && Date.now() < end; v = await read())
    await new Promise((r) => setTimeout(r, 100));
  return v;
}

// Whether the element's pixels come to differ from `before` within `ms`: the first new frame after an edit
// may be one already on its way for an earlier edit (under a sanitizer on a loaded machine, frames take
// 100 ms and more).
async function pixelsChangeFrom(locator, before, ms = 15000) {
  return !before.equals(await until(() => locator.screenshot(), (shot) => !before.equals(shot), ms));
}

const tmp = fs.mkdtempSync(path.join(os.tmpdir(), 'matgraph-e2e-'));
const mat = path.join(tmp, 'mat');
execFileSync(bin, ['create', path.join(repo, 'samples/photos/rusty_metal.png'), '-o', mat], { stdio: 'inherit' });

// A refresh answered before a slider's newest value reached the server, delivered after it, leaves the
// slider where it was moved: /api/state answers are held, the number field is set to `first` (a refresh
// follows, held) and to `last`; once `serverHas()` says the server holds `last`, the held answer goes
// through and the field must still show `last`. (A refresh still being fetched when the holding ends is
// not held: nothing would release it.)
async function olderAnswerKeepsTheSlider(page, field, first, last, serverHas, what) {
  const held = [];
  let holding = true;
  await page.route('**/api/state', async (route) => {
    const response = await route.fetch();
    if (holding) await new Promise((r) => held.push(r));
    await route.fulfill({ response });
  });
  await field.fill(String(first));
  check(await until(async () => held.length, (k) => k >= 1), `a refresh followed the ${what} edit`);
  await field.fill(String(last));
  check(await until(serverHas, (yes) => yes), `the newest ${what} value reached the server`);
  held.shift()();
  await page.waitForTimeout(500);
  const shown = await field.inputValue();
  check(Number(shown) === last, `an older answer does not move a ${what} slider back (it shows ${shown})`);
  holding = false;
  held.splice(0).forEach((r) => r());
  await page.unroute('**/api/state');
}

// Starts `matgraph serve SOURCE` and resolves with the URL it prints.
function startServer(source) {
  const proc = spawn(bin, ['serve', source, '--port', '0'], { stdio: ['ignore', 'pipe', 'inherit'] });
  return new Promise((resolve, reject) => {
    let out = '';
    proc.stdout.on('data', (d) => {
      out += d;
      const m = out.match(/studio: (http:\S+)/);
      if (m) resolve({ proc, url: m[1], origin: new URL(m[1]).origin, token: new URL(m[1]).searchParams.get('token') });
    });
    proc.on('exit', (code) => reject(new Error(`matgraph serve ${source} exited (${code})`)));
    setTimeout(() => reject(new Error('no URL from matgraph serve')), 30000);
  });
}
async function stopServer(s) {
  if (!s || s.proc.exitCode !== null) return;
  const exited = new Promise((r) => s.proc.on('exit', r));
  s.proc.kill('SIGTERM');
  await exited;
}
const served = await startServer(mat);
const { url, origin, token } = served;
let graphServed = null;

const results = [];
let context = null;
try {
  // A new, empty profile each run (Playwright's persistent context is how it takes a --user-data-dir).
  context = await chromium.launchPersistentContext(fs.mkdtempSync(path.join(tmp, 'chromium-')), {
    executablePath: process.env.CHROMIUM || '/usr/bin/chromium',
    headless: true,
    viewport: { width: 1400, height: 1000 },
    args: ['--headless', '--no-sandbox', '--disable-gpu', '--disable-quic', '--no-first-run',
      '--disable-background-networking', '--disable-component-update', '--disable-sync',
      '--disable-renderer-backgrounding', '--disable-background-timer-throttling', '--disable-backgrounding-occluded-windows'],
  });
  const page = await context.newPage();
  page.on('pageerror', (e) => check(false, `page error: ${e.message}`));
  await page.goto(url);
  const shown = () => page.evaluate(() => window.__studio.lastFrame);
  const waitNewFrame = async (after, ms = 10000) => {
    await page.waitForFunction((n) => window.__studio.lastFrame > n, after, { timeout: ms });
  };
  await page.waitForSelector('[data-testid=sheet]', { timeout: 20000 });
  await page.waitForSelector('[data-testid=object]');

  // A non-blank sheet: many distinct pixel values in the image the page shows.
  const distinct = await page.evaluate(() => {
    const img = document.querySelector('[data-testid=sheet]');
    const c = document.createElement('canvas');
    c.width = img.naturalWidth;
    c.height = img.naturalHeight;
    const g = c.getContext('2d');
    g.drawImage(img, 0, 0);
    const d = g.getImageData(0, 0, c.width, c.height).data;
    const seen = new Set();
    for (let i = 0; i < d.length; i += 4 * 7) seen.add((d[i] << 16) | (d[i + 1] << 8) | d[i + 2]);
    return { n: seen.size, w: c.width, h: c.height };
  });
  check(distinct.n > 200 && distinct.w > 500, `sheet is not blank (${distinct.n} colours, ${distinct.w}x${distinct.h})`);

  // Drag the light across the object for three seconds: a pointer event every 16 ms (60 Hz),
  // dispatched in the page (as a hand would make them); count the frames the page shows meanwhile.
  const before = await page.locator('[data-testid=object]').screenshot();
  const drag = await page.evaluate(async (ms) => {
    const el = document.querySelector('[data-testid=object-view]');
    const r = el.getBoundingClientRect();
    const at = (a) => ({ clientX: r.left + r.width * (0.5 + 0.35 * Math.cos(a)), clientY: r.top + r.height * (0.5 - 0.35 * Math.sin(a)),
      bubbles: true, pointerId: 1, pointerType: 'mouse', buttons: 1 });
    const f0 = window.__studio.framesShown, a0 = window.__studio.framesAnnounced;
    const s0 = window.__studio.serverMs.length;
    const t0 = performance.now();
    el.dispatchEvent(new PointerEvent('pointerdown', at(0)));
    let moves = 0;
    let draftWidth = 0;  // the object image's width while dragging (a draft is half size)
    await new Promise((done) => {
      const step = () => {
        const t = performance.now() - t0;
        el.dispatchEvent(new PointerEvent('pointermove', at((t / ms) * Math.PI * 2)));
        moves += 1;
        const img = document.querySelector('[data-testid=object]');
        if (img && t > ms / 2) draftWidth = draftWidth || img.naturalWidth;
        if (t < ms) setTimeout(step, 16);
        else done();
      };
      setTimeout(step, 16);
    });
    el.dispatchEvent(new PointerEvent('pointerup', at(Math.PI * 2)));
    const median = (v) => (v.length ? v.slice().sort((x, y) => x - y)[Math.floor(v.length / 2)] : 0);
    const server = window.__studio.serverMs.slice(s0);
    return { frames: window.__studio.framesShown - f0, announced: window.__studio.framesAnnounced - a0,
      seconds: (performance.now() - t0) / 1000, moves, draftWidth,
      renderMs: median(server.map((x) => x[0])), encodeMs: median(server.map((x) => x[1])) };
  }, 3000);
  const fps = drag.frames / drag.seconds;
  results.push(['light_drag_fps', fps.toFixed(1)], ['light_drag_frames', drag.frames],
    ['light_drag_seconds', drag.seconds.toFixed(2)], ['light_drag_pointer_moves', drag.moves],
    ['light_drag_frames_announced', drag.announced], ['light_drag_server_render_ms', drag.renderMs.toFixed(1)],
    ['light_drag_server_encode_ms', drag.encodeMs.toFixed(1)]);
  console.log(`light drag: ${drag.frames} frames shown in ${drag.seconds.toFixed(2)} s (${drag.moves} pointer moves, ${drag.announced} frames announced by the server, median render ${drag.renderMs.toFixed(1)} ms + encode ${drag.encodeMs.toFixed(1)} ms) = ${fps.toFixed(1)} frames/s`);
  const dragFrames = drag.frames;
  check(await pixelsChangeFrom(page.locator('[data-testid=object]'), before), 'dragging the light changes the object');
  check(dragFrames > 5, `the drag delivered frames (${dragFrames})`);
  check(drag.draftWidth > 0 && drag.draftWidth < 512, `frames while dragging are drafts (object ${drag.draftWidth} px)`);
  const whole = await page.waitForFunction(() => document.querySelector('[data-testid=object]').naturalWidth >= 512,
    null, { timeout: 10000 }).then(() => true, () => false);
  check(whole, 'letting go of the light renders the object whole again (512 px)');

  // The hemisphere widget moves the light too.
  let n = await shown();
  const hemi = await page.locator('[data-testid=hemisphere]').boundingBox();
  await page.mouse.click(hemi.x + hemi.width * 0.8, hemi.y + hemi.height * 0.2);
  await waitNewFrame(n);
  const st = await (await fetch(`${origin}/api/state`, { headers: { Authorization: `Bearer ${token}` } })).json();
  check(st.light.azimuth > 20 && st.light.elevation > 20, `hemisphere click moved the light (az ${st.light.azimuth.toFixed(0)}, el ${st.light.elevation.toFixed(0)})`);

  // A slider generated from the declarations: specular_scale changes the sheet.
  const sheetPixels = () => page.locator('[data-testid=sheet]').screenshot();
  const sheetChangesFrom = (before) => pixelsChangeFrom(page.locator('[data-testid=sheet]'), before);
  let sheetBefore = await sheetPixels();
  n = await shown();
  await page.locator('[data-testid="material.specular_scale"]').fill('4');
  await waitNewFrame(n);
  check(await sheetChangesFrom(sheetBefore), 'moving the specular_scale slider changes the sheet');

  // The material's sliders hold their moved value as a graph's do (by the studio parameters' revision).
  const mstate = async () => (await fetch(`${origin}/api/state`, { headers: { Authorization: `Bearer ${token}` } })).json();
  await olderAnswerKeepsTheSlider(page, page.locator('[data-testid="material.specular_scale"] + input[type=number]').first(),
    3, 2.5, async () => (await mstate()).params.material.specular_scale === 2.5, 'material');

  // A map rewritten on disk (temporary file + rename, as a paint program saves) shows up.
  const doc = JSON.parse(fs.readFileSync(path.join(mat, 'material.json'), 'utf8'));
  const diffuse = path.join(mat, doc.maps.diffuse.file);
  sheetBefore = await sheetPixels();
  n = await shown();
  // Another valid image of the same size: the height map, as a grey diffuse.
  fs.copyFileSync(path.join(mat, doc.maps.height.file), path.join(mat, '.incoming.png'));
  const t1 = Date.now();
  fs.renameSync(path.join(mat, '.incoming.png'), diffuse);
  await waitNewFrame(n);
  results.push(['file_saved_to_frame_shown_ms', Date.now() - t1]);
  check(await sheetChangesFrom(sheetBefore), 'a map file rewritten on disk shows in the sheet');

  // A brush stroke on the disc lands in the saved map.
  const specFile = path.join(mat, doc.maps.specular[0].file);
  const mapBefore = fs.readFileSync(specFile);
  await page.locator('[data-testid=brush-color]').evaluate((el) => {
    const set = Object.getOwnPropertyDescriptor(HTMLInputElement.prototype, 'value').set;
    set.call(el, '#00ff00');
    el.dispatchEvent(new Event('input', { bubbles: true }));
  });
  const disc = await page.locator('[data-testid=paint-disc]').boundingBox();
  n = await shown();
  await page.mouse.move(disc.x + disc.width * 0.3, disc.y + disc.height * 0.5);
  await page.mouse.down();
  for (let i = 0; i <= 20; i += 1) await page.mouse.move(disc.x + disc.width * (0.3 + 0.4 * i / 20), disc.y + disc.height * 0.5);
  await page.mouse.up();
  await waitNewFrame(n);
  // The frame seen may be an earlier one still on its way (a loaded machine); the save follows the stroke's
  // request, so wait for the file itself (up to 20 s) rather than read it once.
  const mapAfter = await until(() => fs.readFileSync(specFile), (m) => !mapBefore.equals(m));
  check(!mapBefore.equals(mapAfter), 'the stroke was saved into the specular map file');
  // The saved map holds green where the stroke went (decoded by the browser from the file's bytes).
  const green = await page.evaluate(async (b64) => {
    const img = new Image();
    img.src = `data:image/png;base64,${b64}`;
    await img.decode();
    const c = document.createElement('canvas');
    c.width = img.naturalWidth;
    c.height = img.naturalHeight;
    const g = c.getContext('2d');
    g.drawImage(img, 0, 0);
    return Array.from(g.getImageData(c.width >> 1, c.height >> 1, 1, 1).data.slice(0, 3));
  }, mapAfter.toString('base64'));
  check(green[1] > 200 && green[0] < 60 && green[2] < 60, `the map is green under the stroke (${green.join(',')})`);

  if (screenshot) {
    await page.screenshot({ path: screenshot, fullPage: true });
    console.log(`screenshot: ${screenshot}`);
  }
  await stopServer(served);

  // ---- A served graph: the bundled single-photo flow, edited in the page.
  fs.cpSync(path.join(repo, 'samples/graphs'), path.join(tmp, 'graphs'), { recursive: true });
  fs.mkdirSync(path.join(tmp, 'photos'));
  fs.copyFileSync(path.join(repo, 'samples/photos/rusty_metal.png'), path.join(tmp, 'photos/rusty_metal.png'));
  const graphFile = path.join(tmp, 'graphs/single_photo.json');
  graphServed = await startServer(graphFile);
  const gpage = await context.newPage();
  gpage.on('pageerror', (e) => check(false, `graph page error: ${e.message}`));
  await gpage.goto(graphServed.url);
  await gpage.waitForSelector('[data-testid=sheet]', { timeout: 30000 });
  await gpage.waitForSelector('[data-testid=node-depth]', { timeout: 10000 });
  const gstate = async () => (await fetch(`${graphServed.origin}/api/state`,
    { headers: { Authorization: `Bearer ${graphServed.token}` } })).json();
  const gshown = () => gpage.evaluate(() => window.__studio.lastFrame);
  const gwait = (after) => gpage.waitForFunction((k) => window.__studio.lastFrame > k, after, { timeout: 30000 });
  const nodeCount = await gpage.locator('.react-flow__node').count();
  check(nodeCount === 7, `the graph's seven nodes are drawn (${nodeCount})`);
  check(await gpage.locator('.react-flow__edge').count() >= 10, 'its connections are drawn');

  // The depth slider, generated from value.float's declaration, drives the height and the material.
  const objBefore = await gpage.locator('[data-testid=object]').screenshot();
  let k = await gshown();
  await gpage.locator('[data-testid="depth.value"]').first().fill('0.06');
  await gwait(k);
  check(await pixelsChangeFrom(gpage.locator('[data-testid=object]'), objBefore), 'the graph\'s depth slider changes the object');
  check((await gstate()).graph.document.nodes.depth.params.value === 0.06, 'the slider edited the graph');

  // Two parameters moved while the first one's request is held: the second value of the first waits its
  // turn instead of being replaced by the other parameter's.
  const numberOf = (id) => gpage.locator(`[data-testid="${id}"] + input[type=number]`).first();
  const params = async () => (await gstate()).graph.document.nodes;
  let releaseParam;
  const paramHeld = new Promise((r) => { releaseParam = r; });
  await gpage.route('**/api/param', async (route) => { await paramHeld; await route.continue(); }, { times: 1 });
  await numberOf('depth.value').fill('0.07');
  await numberOf('depth.value').fill('0.08');
  await numberOf('diffuse.out_white').fill('0.7');
  releaseParam();
  // The queue sends depth's last value before out_white's: once out_white is in, depth must be too (one
  // slot for both dropped depth's 0.08, and the server kept 0.07 while the page showed 0.08).
  const sent = await until(params, (n) => n.diffuse.params.out_white === 0.7);
  check(sent.diffuse.params.out_white === 0.7 && sent.depth.params.value === 0.08,
        `two parameters moved at once both reach the server with their last values (depth ${sent.depth.params.value}, `
        + `out_white ${sent.diffuse.params.out_white})`);

  await olderAnswerKeepsTheSlider(gpage, numberOf('depth.value'), 0.09, 0.1,
    async () => (await params()).depth.params.value === 0.1, 'graph');

  // Add a node from the menu, then connect it by dragging from its output to the material's depth.
  await gpage.locator('[data-testid=add-type]').selectOption('value.float');
  await gpage.locator('[data-testid=add-node]').click();
  await gpage.waitForSelector('[data-testid=node-value_float]', { timeout: 10000 });
  const handle = (node, id) => gpage.locator(`.react-flow__handle[data-nodeid="${node}"][data-handleid="${id}"]`);
  // The whole graph panel in the window (pointer events outside it reach nothing), then fitted to it. A
  // short page cannot scroll the panel to the top of the window (how long the page is depends on what the
  // inspector shows), so the window grows until the panel's bottom is in it.
  const panelInWindow = async () => {
    for (let tries = 0; tries < 3; tries += 1) {
      await gpage.locator('[data-testid=graph]').evaluate((el) => el.scrollIntoView({ block: 'start' }));
      const panel = await gpage.locator('[data-testid=graph]').boundingBox();
      const size = gpage.viewportSize();
      if (!panel || panel.y + panel.height <= size.height) return;
      await gpage.setViewportSize({ width: size.width, height: Math.ceil(panel.y + panel.height + 40) });
    }
  };
  await panelInWindow();
  await gpage.locator('.react-flow__controls-fitview').click();
  // The cards settle after the fit (a late evaluation can change their status lines, a message above can
  // move the page): drag only once both handles have stood still for 300 ms in view.
  const boxes = async () => [await handle('value_float', 'out:value').boundingBox(), await handle('material', 'in:depth').boundingBox()];
  // Inside the window and inside the graph panel: on a loaded machine the fit can run before the new card
  // is measured and leave it outside the view (one run dragged from y 1019 in a 1000-px window); then it is
  // fitted again.
  const panelBox = async () => gpage.locator('[data-testid=graph]').boundingBox();
  const inView = (b, p) => b && p && b.y >= Math.max(0, p.y) && b.x >= p.x && b.x + b.width <= p.x + p.width
    && b.y + b.height <= Math.min(gpage.viewportSize().height, p.y + p.height);
  let [from, to] = await boxes();
  for (const end = Date.now() + 10000; Date.now() < end;) {
    await gpage.waitForTimeout(300);
    let [f, t] = await boxes();
    let p = await panelBox();
    if (!inView(f, p) || !inView(t, p)) {
      await panelInWindow();
      await gpage.locator('.react-flow__controls-fitview').click();
      await gpage.waitForTimeout(300);
      [f, t] = await boxes();
      p = await panelBox();
    }
    const still = inView(f, p) && inView(t, p) && from && to
      && Math.abs(f.x - from.x) + Math.abs(f.y - from.y) + Math.abs(t.x - to.x) + Math.abs(t.y - to.y) < 0.5;
    [from, to] = [f, t];
    if (still) break;
  }
  const depthSource = async () => (await gstate()).graph.document.nodes.material.inputs.depth;
  k = await gshown();
  await gpage.mouse.move(from.x + from.width / 2, from.y + from.height / 2);
  await gpage.mouse.down();
  for (let i = 1; i <= 10; i += 1)
    await gpage.mouse.move(from.x + (to.x - from.x) * i / 10 + 2, from.y + (to.y - from.y) * i / 10 + 2);
  // Rest on the target for a moment: the handle under the pointer is found on a pointer move, and a loaded
  // page may take a frame to see the last one.
  await gpage.mouse.move(to.x + to.width / 2 + 1, to.y + to.height / 2);
  await gpage.mouse.move(to.x + to.width / 2, to.y + to.height / 2);
  await gpage.waitForTimeout(150);
  await gpage.mouse.up();
  const connected = await until(depthSource, (d) => d === 'value_float.value');
  check(connected === 'value_float.value', `dragging a connection connected value_float to material.depth (${connected}; `
    + `dragged from ${Math.round(from.x)},${Math.round(from.y)} to ${Math.round(to.x)},${Math.round(to.y)}; `
    + `panel ${JSON.stringify(await panelBox())}, window ${JSON.stringify(gpage.viewportSize())})`);
  await gwait(k).catch(() => {});

  // Undo restores the old connection; save writes the graph file (redo first: the new node stays).
  await gpage.locator('[data-testid=undo]').click();
  const undone = await until(depthSource, (d) => d === 'depth.value');
  check(undone === 'depth.value', `undo restored the connection (${undone})`);
  await gpage.locator('[data-testid=redo]').click();
  await until(depthSource, (d) => d === 'value_float.value');
  await gpage.locator('[data-testid=save]').click();
  const readSaved = async () => JSON.parse(fs.readFileSync(graphFile, 'utf8'));
  const saved = await until(readSaved, (f) => f.nodes.value_float && f.nodes.material.inputs.depth === 'value_float.value');
  check(saved.nodes.value_float && saved.nodes.material.inputs.depth === 'value_float.value',
    `save wrote the edited graph to its file (material.depth ${saved.nodes.material.inputs.depth}, value_float `
    + `${saved.nodes.value_float ? 'saved' : 'missing'}; the page says "${await gpage.locator('.error').first().textContent().catch(() => '')}")`);
  check(saved.description !== undefined, 'save kept the keys matgraph does not interpret');
  if (screenshot) {
    const shot = screenshot.replace(/\.png$/, '_graph.png');
    await gpage.screenshot({ path: shot, fullPage: true });
    console.log(`screenshot: ${shot}`);
  }
} finally {
  if (context) await context.close();
  await stopServer(served);
  await stopServer(graphServed);
  fs.rmSync(tmp, { recursive: true, force: true });
}
if (resultsCsv) fs.writeFileSync(resultsCsv, ['metric,value', ...results.map((r) => r.join(','))].join('\n') + '\n');
if (failures) {
  console.log(`${failures} check(s) failed`);
  process.exit(1);
}
console.log('all checks passed');
