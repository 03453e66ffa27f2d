// End-to-end test of the SPLICE browser editor in real headless Chromium.
//
//   node editor.e2e.mjs --url 'http://127.0.0.1:PORT/?token=TOKEN' --out DIR [--timeout 90000] [--showcase]
//                       [--import FILE.obj --import-parts N]
//
// Loads the editor, clicks a part on the canvas (the page maps the clicked face to its
// part), drags the gizmo's X arrow (one drag must make exactly one history entry),
// undoes it through the Undo button, loads the bundled chair as a reference and clicks
// the interpolation slider twice (one history entry, the part moves towards the
// reference's), toggles the attention view (the mesh's colours change, and come back),
// and checks the shape through the page's own state (window.splice.state, which mirrors
// GET /api/state). With --import, it then imports FILE through the Import mesh control
// (split parts into their pieces, a 0.5 s fit), accepts the "unsaved edits" prompt, and
// checks that the new session shows N parts and no history. Screenshots go to DIR. Prints
// one JSON line with the results; exits 0 on success, 1 on a failed check, 2 on timeout.
// --showcase adds a copy and a rotate for a documentation screenshot (showcase.png).
// --expect-preview: the server has a preview decoder; the drag's mesh must show as a
// preview first and then as the final mesh.

import fs from 'node:fs';
import os from 'node:os';
import path from 'node:path';
import { chromium } from 'playwright-core';

const args = Object.fromEntries(process.argv.slice(2).reduce((pairs, arg, i, all) => {
  if (arg.startsWith('--')) pairs.push([arg.slice(2), all[i + 1] && !all[i + 1].startsWith('--') ? all[i + 1] : true]);
  return pairs;
}, []));
const url = args.url;
const out = args.out || fs.mkdtempSync(path.join(os.tmpdir(), 'splice-e2e-'));
const timeout = Number(args.timeout || 90000);
const stepTimeout = Math.min(30000, timeout);
const executablePath = process.env.CHROMIUM || '/usr/bin/chromium';
if (!url) {
  console.error('usage: node editor.e2e.mjs --url URL --out DIR');
  process.exit(1);
}
fs.mkdirSync(out, { recursive: true });

const hardStop = setTimeout(() => {
  console.error(`e2e: gave up after ${timeout} ms`);
  process.exit(2);
}, timeout);

const results = { ok: false, steps: [], screenshots: [], timings: {} };
const step = (name, detail = {}) => results.steps.push({ name, ...detail });

function check(condition, message) {
  if (!condition) throw new Error(`check failed: ${message}`);
}

async function waitForVersion(page, version) {
  // The state and the final mesh on screen both at `version`, and nothing in flight.
  await page.waitForFunction(
    (v) => document.body.dataset.version === String(v) && document.body.dataset.meshVersion === String(v)
      && document.body.dataset.meshQuality === 'final' && document.body.dataset.busy === '0',
    version,
    { timeout: stepTimeout },
  );
}

async function shot(page, name) {
  const file = path.join(out, name);
  await page.screenshot({ path: file, timeout: stepTimeout });
  results.screenshots.push(file);
}

async function waitIdle(page) {
  await page.waitForFunction(() => document.body.dataset.busy === '0', null, { timeout: stepTimeout });
}

async function clickSlider(page, fraction) {
  // A click on a range input moves its thumb there and fires input + change, as a release does.
  const box = await page.locator('#interp-t').boundingBox();
  check(box, 'the interpolation slider is on screen');
  await page.mouse.click(box.x + fraction * box.width, box.y + box.height / 2);
}

async function dragGizmo(page, axis, dx, dy) {
  const handle = await page.evaluate((a) => window.splice.viewer.pixelOfGizmoHandle(a), axis);
  check(handle, `gizmo handle ${axis} found on screen`);
  await page.mouse.move(handle.x, handle.y);
  await page.mouse.down();
  for (let k = 1; k <= 10; k++) await page.mouse.move(handle.x + (dx * k) / 10, handle.y + (dy * k) / 10);
  const released = Date.now();
  await page.mouse.up();
  return released;
}

const userDataDir = fs.mkdtempSync(path.join(os.tmpdir(), 'splice-chromium-'));
let context;
try {
  context = await chromium.launchPersistentContext(userDataDir, {
    executablePath,
    headless: true,
    viewport: { width: 1280, height: 800 },
    timeout: stepTimeout,
    args: [
      '--no-sandbox', '--disable-gpu', '--disable-quic', '--no-first-run', '--disable-background-networking',
      '--disable-component-update', '--disable-sync',
    ],
  });
  const page = context.pages()[0] || await context.newPage();
  page.setDefaultTimeout(stepTimeout);
  const consoleErrors = [];
  page.on('pageerror', (error) => consoleErrors.push(String(error)));
  page.on('console', (message) => { if (message.type() === 'error') consoleErrors.push(message.text()); });

  const loadStart = Date.now();
  await page.goto(url, { timeout: stepTimeout });
  await waitForVersion(page, 0);
  results.timings.first_mesh_ms = Date.now() - loadStart;
  const initial = await page.evaluate(() => window.splice.state);
  check(initial.history.cursor === 0, 'a fresh session has no edits');
  step('loaded', { parts: initial.parts.length });

  // Select the chair's back by clicking it on the canvas.
  const target = initial.parts.findIndex((p) => p.label === 'back');
  check(target >= 0, 'the sample has a part labelled back');
  const pixel = await page.evaluate((i) => window.splice.viewer.pixelOfPart(i), target);
  check(pixel, 'the back is visible');
  await page.mouse.click(pixel.x, pixel.y);
  await page.waitForFunction((i) => document.getElementById('selection-label').dataset.part === String(i), target);
  const label = await page.textContent('#selection-label');
  check(label.includes('back'), `selection label names the back (got ${label})`);
  step('selected', { part: target, label });

  // Drag the gizmo's X arrow: one drag, one history entry.
  const previewsBefore = await page.evaluate(() => Number(document.body.dataset.previews || 0));
  const released = await dragGizmo(page, 'X', 90, 0);
  await page.waitForFunction(() => document.body.dataset.meshVersion === '1', null, { timeout: stepTimeout, polling: 5 });
  results.timings.release_to_first_mesh_ms = Date.now() - released;
  await waitForVersion(page, 1);
  results.timings.release_to_mesh_ms = Date.now() - released;
  if (args['expect-preview']) {
    const previews = await page.evaluate(() => Number(document.body.dataset.previews || 0));
    check(previews === previewsBefore + 1, `the drag showed one preview before the final mesh (${previews - previewsBefore})`);
  }
  const moved = await page.evaluate(() => window.splice.state);
  check(moved.history.entries.length === 1, `one drag made one history entry (got ${moved.history.entries.length})`);
  check(moved.history.entries[0].op === 'move', `the entry is a move (got ${moved.history.entries[0].op})`);
  const offset = moved.history.entries[0].params.offset;
  check(Math.abs(offset[0]) > 1e-3 && Math.abs(offset[1]) < 1e-9 && Math.abs(offset[2]) < 1e-9, `moved along x only (${offset})`);
  check(Math.abs(moved.parts[target].center[0] - initial.parts[target].center[0] - offset[0]) < 1e-9, 'the part centre moved by the offset');
  check((await page.locator('#history li').count()) === 2, 'the history list shows the original and the move');
  step('moved', { offset });
  await shot(page, 'editor-moved.png');

  // Undo through the button.
  await page.click('#undo');
  await waitForVersion(page, 2);
  const undone = await page.evaluate(() => window.splice.state);
  check(undone.history.cursor === 0 && undone.history.can_redo, 'undo went back to the original and can redo');
  check(JSON.stringify(undone.parts[target].center) === JSON.stringify(initial.parts[target].center), 'the part is back where it was');
  const server = await page.evaluate(async () => {
    const token = new URLSearchParams(window.location.search).get('token');
    return (await fetch('/api/state', { headers: { 'X-Splice-Token': token } })).json();
  });
  check(server.history.cursor === 0 && server.version === 2, 'the server agrees');
  check((await page.getAttribute('#history', 'data-cursor')) === '0', 'the history list shows cursor 0');
  step('undone');
  await shot(page, 'editor-undone.png');

  // The interpolation slider: the back towards the bundled chair's back, pose included.
  await page.fill('#source-spec', 'sample:chair');
  await page.click('#source-load');
  await page.waitForFunction(() => [...document.querySelectorAll('#interp-source option')].some((o) => o.value === 'sample-chair'));
  await page.selectOption('#interp-source', 'sample-chair');
  await page.check('#interp-pose');
  const reference = (await page.evaluate(() => window.splice.state.sources.find((s) => s.name === 'sample-chair')));
  check(reference.parts[target].label === 'back', 'the reference has its back at the same index');
  const before = await page.evaluate(() => window.splice.viewer.colorSum());
  await clickSlider(page, 0.8);
  await waitForVersion(page, 3);
  const first = await page.evaluate(() => window.splice.state);
  check(first.history.entries.length === 1 && first.history.entries[0].op === 'interpolate', `one interpolate entry (got ${first.history.entries.map((e) => e.op)})`);
  const t1 = first.history.entries[0].params.t;
  check(t1 > 0.6 && t1 < 0.95, `t follows the click (${t1})`);
  check(JSON.stringify(first.history.entries[0].params.towards) === JSON.stringify([target]), 'towards the part with the same label');
  check(Math.abs(first.parts[target].center[2] - initial.parts[target].center[2]) > 1e-3, 'the back moved towards the reference');
  check((await page.evaluate(() => window.splice.viewer.colorSum())) !== before, 'the mesh on screen changed');
  await clickSlider(page, 0.3);
  await waitForVersion(page, 4);
  const second = await page.evaluate(() => window.splice.state);
  check(second.history.entries.length === 1 && second.history.cursor === 1, 'a second release replaces the slider\'s edit');
  check(second.history.entries[0].params.t < t1, `the entry now has the new t (${second.history.entries[0].params.t})`);
  check((await page.textContent('#interp-value')).startsWith('t = 0.'), 'the slider shows t');
  step('interpolated', { t: [t1, second.history.entries[0].params.t] });

  // The attention view: the back's attention as a heat map, and back to part colours.
  const partColours = await page.evaluate(() => window.splice.viewer.colorSum());
  await page.check('#attention-toggle');
  await page.waitForFunction((i) => document.body.dataset.attention === String(i), target);
  await waitIdle(page);
  const heat = await page.evaluate(() => window.splice.viewer.colorSum());
  check(heat !== partColours, 'the attention view recoloured the mesh');
  check(await page.isVisible('#attention-legend'), 'the colour scale is shown');
  check((await page.textContent('#attention-title')).includes('back'), 'the legend names the part');
  await shot(page, 'editor-attention.png');
  await page.uncheck('#attention-toggle');
  await page.waitForFunction(() => document.body.dataset.attention === '');
  check((await page.evaluate(() => window.splice.viewer.colorSum())) === partColours, 'toggling off restores the part colours');
  step('attention', { part: target });

  if (args.import) {
    // Import a mesh file: a new session replaces this one (which has unsaved edits, so the page asks first).
    const wanted = Number(args['import-parts']);
    const dialogs = [];
    page.once('dialog', (dialog) => { dialogs.push(dialog.message()); dialog.accept(); });
    const before = await page.evaluate(() => window.splice.state.version);
    await page.setInputFiles('#import-file', args.import);
    await page.check('#import-split');
    await page.fill('#import-fit', '0.5');
    await page.evaluate(() => {
      // Record what the status line says while the import runs.
      window.statusTexts = [];
      const status = document.getElementById('status');
      new MutationObserver(() => window.statusTexts.push(status.textContent)).observe(status, { childList: true, characterData: true, subtree: true });
    });
    await page.click('#import');
    await page.waitForFunction((v) => Number(document.body.dataset.version) > v, before);
    const version = await page.evaluate(() => window.splice.state.version);
    await waitForVersion(page, version);
    const imported = await page.evaluate(() => window.splice.state);
    check(dialogs.length === 1 && dialogs[0].includes('unsaved'), `the page asked before dropping unsaved edits (${dialogs})`);
    check(imported.parts.length === wanted, `the imported shape has ${wanted} parts (got ${imported.parts.length})`);
    check((await page.locator('#parts li').count()) === wanted, 'the parts list shows them');
    check((await page.textContent('#shape-name')).includes(`${wanted} parts`), 'the header counts them');
    check((await page.getAttribute('#import-note', 'data-parts')) === String(wanted), 'the import note counts them');
    const note = await page.textContent('#import-note');
    check(/fitted \d+ steps in [0-9.]+ s(, judged its mesh in [0-9.]+ s)? \(loss/.test(note), `the import note gives the fit's seconds (${note})`);
    check(imported.history.entries.length === 0 && !imported.unsaved, 'a new session: no history, saved');
    const stem = path.basename(args.import).replace(/\.[^.]+$/, '');
    check(imported.session_path.endsWith(`${stem}.session.npz`), `saved as ${stem}.session.npz (${imported.session_path})`);
    check(imported.sources.some((s) => s.name === 'original'), 'the import is the new original');
    const texts = await page.evaluate(() => window.statusTexts);
    check(texts.some((t) => t.startsWith(`importing ${path.basename(args.import)}: encoding and fitting`)), `the status line showed the import (${texts.slice(0, 3)})`);
    check((await page.textContent('#status')).includes('faces'), 'the status line is back to the mesh');
    step('imported', { parts: imported.parts.length, session: imported.session_path });
    await shot(page, 'editor-imported.png');
  }

  if (args.showcase) {
    // A few more edits through the UI, for the documentation screenshot (showcase.png).
    let version = 2;
    const selectInList = async (index) => {
      await page.click(`#parts li[data-part="${index}"]`);
      await page.waitForFunction((i) => document.getElementById('selection-label').dataset.part === String(i), index);
    };
    await selectInList(target);
    await page.click('#mode-rotate');
    await dragGizmo(page, 'X', Number(args.tiltX || 0), Number(args.tiltY || 30));
    await waitForVersion(page, ++version);
    const seat = initial.parts.findIndex((p) => p.label === 'seat');
    await selectInList(seat);
    await page.selectOption('#op-select', 'copy');
    await page.fill('#op-params input[data-param="offset"]', '0,-0.25,0');
    await page.click('#op-apply');
    await waitForVersion(page, ++version);
    await page.click('#mode-translate');
    await page.mouse.move(5, 5);
    await shot(page, 'showcase.png');
    step('showcase', { history: (await page.evaluate(() => window.splice.state.history.entries.map((e) => e.op))) });
  }

  check(consoleErrors.length === 0, `no errors in the page: ${consoleErrors.join(' | ')}`);
  results.ok = true;
} catch (error) {
  results.error = String(error && error.stack ? error.stack : error);
} finally {
  if (context) await context.close().catch(() => {});
  fs.rmSync(userDataDir, { recursive: true, force: true });
  clearTimeout(hardStop);
}
console.log(JSON.stringify(results));
process.exit(results.ok ? 0 : 1);
