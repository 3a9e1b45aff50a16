// The built page in headless Chromium (playwright-core): upload a session through #session-file,
// wait for #result-json, compare with the native CLI; plots drawn; a malformed file shows the
// CLI's message; the teaching demo draws its plots. Screenshots go to test-artifacts/.
import { test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import fs from 'node:fs';
import path from 'node:path';
import { createRequire } from 'node:module';
import { root, site, temp_dir, run_cli, cli_calibrate, json_differences, tolerance } from './support.mjs';
import { serve } from '../../web/serve.mjs';

const require = createRequire(import.meta.url);
const { chromium } = require(path.join(root, 'cmake/tools/node_modules/playwright-core'));
const artifacts = path.join(root, 'test-artifacts');
const dir = temp_dir('page');
let server, browser, page, session_file;
const page_errors = [];

before(async () => {
  fs.mkdirSync(artifacts, { recursive: true });
  server = await serve(site);
  browser = await chromium.launch({
    executablePath: process.env.HEC_CHROMIUM || '/usr/bin/chromium',
    args: ['--headless', '--no-sandbox', '--disable-gpu', '--disable-quic', '--no-first-run',
      '--disable-background-networking', '--disable-component-update', '--disable-sync',
      '--enable-unsafe-swiftshader'],  // playwright gives each launch a fresh, empty profile
  });
  page = await browser.newPage({ viewport: { width: 1400, height: 1300 } });
  page.on('pageerror', (e) => page_errors.push(String(e)));
  page.on('console', (m) => { if (m.type() === 'error') page_errors.push(m.text()); });
  await page.goto(server.url);
});

after(async () => {
  await browser?.close();
  await server?.close();
});

/** The session of the first test (simulated ALF2-like, 5 % spikes), made when a test runs alone. */
function review_session() {
  if (!session_file) {
    session_file = path.join(dir, 'alf2-spikes.json');
    const r = run_cli(['simulate', '--preset', 'alf2', '--seed', '2', '--spike-fraction', '0.05', '-o', session_file]);
    assert.equal(r.status, 0, r.stderr);
  }
  return session_file;
}

/** True when a canvas has pixels near the colour `hex` ('#7c3aed'). */
async function canvas_has_colour(selector, hex) {
  const want = [1, 3, 5].map((k) => parseInt(hex.slice(k, k + 2), 16));
  return page.$eval(selector, (c, want) => {
    const probe = document.createElement('canvas');
    probe.width = c.width; probe.height = c.height;
    const ctx = probe.getContext('2d');
    ctx.drawImage(c, 0, 0);
    const d = ctx.getImageData(0, 0, c.width, c.height).data;
    let n = 0;
    for (let i = 0; i < d.length; i += 4) if (want.every((v, k) => Math.abs(d[i + k] - v) < 30)) ++n;
    return n >= 5;
  }, want);
}

/** True when a canvas holds more than one colour (something was drawn). */
async function canvas_drawn(selector) {
  return page.$eval(selector, (c) => {
    const probe = document.createElement('canvas');
    probe.width = 64; probe.height = 64;
    const ctx = probe.getContext('2d');
    ctx.drawImage(c, 0, 0, 64, 64);
    const d = ctx.getImageData(0, 0, 64, 64).data;
    const first = d.slice(0, 4).join();
    for (let i = 4; i < d.length; i += 4) if (d.slice(i, i + 4).join() !== first) return true;
    return false;
  });
}

test('upload a session: #result-json equals hec calibrate --json, views drawn', async () => {
  const file = path.join(dir, 'alf2-spikes.json');
  const r = run_cli(['simulate', '--preset', 'alf2', '--seed', '2', '--spike-fraction', '0.05', '-o', file]);
  assert.equal(r.status, 0, r.stderr);
  await page.setInputFiles('#session-file', file);
  await page.waitForFunction(() => document.getElementById('result-json').textContent.length > 0, null, { timeout: 60000 });
  const shown = JSON.parse(await page.textContent('#result-json'));
  const { rel, floor } = tolerance.refined;
  assert.deepEqual(json_differences(shown, JSON.parse(cli_calibrate(file)), rel, floor), []);
  session_file = file;
  assert.equal(await page.isEnabled('#download-json'), true);
  assert.match(await page.textContent('#result-summary'), /hand_T_camera/);
  // The one-sigma uncertainty of the result is shown next to the transform.
  const sigma = await page.$$eval('#result-summary tr.uncertainty td', (td) => td.map((c) => c.textContent));
  assert.equal(sigma.length, 5);
  assert.ok(Math.abs(parseFloat(sigma[0]) - shown.uncertainty.rotation_deg) <= 1e-4 + 1e-3 * shown.uncertainty.rotation_deg, sigma[0]);
  assert.ok(Math.abs(parseFloat(sigma[1]) - shown.uncertainty.translation_xyz[0]) <= 1e-4 + 1e-3 * shown.uncertainty.translation_xyz[0], sigma[1]);
  // The verdict with its reasons at the top of the result, as in the JSON.
  assert.equal((await page.textContent('#verdict b')).trim(), `Verdict: ${shown.quality.verdict}`);
  const reasons = await page.$$eval('#verdict li', (li) => li.map((e) => e.textContent));
  assert.deepEqual(reasons, shown.quality.reasons);
  // The next-pose suggestion: the instruction hec next-pose prints, and the pose in the 3D view.
  const next = JSON.parse(run_cli(['next-pose', file, '--json']).stdout);
  await page.waitForFunction(() => document.querySelector('#next-pose-body .instruction'), null, { timeout: 60000 });
  assert.equal(await page.textContent('#next-pose-body .instruction'), next.instruction);
  const shown_next = await page.evaluate(() => window.hec_viewer.state.next_pose);
  assert.deepEqual(json_differences(shown_next.base_T_hand, next.base_T_hand, 1e-6, 1e-9), []);
  await page.waitForTimeout(300);
  for (const sel of ['#view-3d canvas', '#view-axes canvas', '#plot-rotation canvas', '#plot-translation canvas'])
    assert.ok(await canvas_drawn(sel), `${sel} is empty`);
  assert.equal(await page.$$eval('#plot-singular svg rect', (r) => r.length), shown.singular_values.length);
  await page.screenshot({ path: path.join(artifacts, 'web-review.png'), fullPage: true });
  const download = page.waitForEvent('download');
  await page.click('#download-json');
  const saved = path.join(dir, 'downloaded.json');
  await (await download).saveAs(saved);
  assert.deepEqual(json_differences(JSON.parse(fs.readFileSync(saved, 'utf8')), shown), []);
});

test('a stored result with a session of new frames: the check hec check makes, and the accuracy at the working point', async () => {
  const old = path.join(dir, 'check-old.json'), stored = path.join(dir, 'check-stored.json');
  const same = path.join(dir, 'check-same.json'), moved = path.join(dir, 'check-moved.json');
  for (const args of [['simulate', '--mode', 'cone', '--frames', '30', '--seed', '1', '-o', old],
    ['calibrate', old, '-o', stored], ['simulate', '--mode', 'cone', '--frames', '5', '--seed', '2', '-o', same],
    ['simulate', '--mode', 'cone', '--frames', '5', '--seed', '3', '--remount', '0.5,2', '-o', moved]])
    assert.equal(run_cli(args).status, 0, args.join(' '));
  const cli_moved = JSON.parse(run_cli(['check', stored, moved, '--json', '--point', '0,0,200']).stdout);
  assert.equal(cli_moved.consistent, false);
  await page.fill('#opt-point', '0,0,200');
  await page.dispatchEvent('#opt-point', 'change');
  await page.setInputFiles('#stored-file', stored);
  await page.setInputFiles('#session-file', moved);
  await page.waitForFunction(() => document.querySelector('#check-verdict'), null, { timeout: 60000 });
  assert.equal((await page.textContent('#check-verdict b')).trim(), cli_moved.sentence);
  assert.match(await page.getAttribute('#check-verdict', 'class'), /weak/);
  // The working point's accuracy in the result, as hec calibrate --point gives it.
  await page.waitForFunction(() => document.querySelector('#result-summary tr.point-uncertainty'), null, { timeout: 60000 });
  const shown = JSON.parse(await page.textContent('#result-json'));
  const cli_result = JSON.parse(cli_calibrate(moved, ['--point', '0,0,200']));
  assert.deepEqual(json_differences(shown.point_uncertainty, cli_result.point_uncertainty, 1e-6, 1e-9), []);
  assert.match(await page.textContent('#result-summary tr.point-uncertainty'), /\(0, 0, 200\) mm/);
  // The result shown kept as the stored one: a session of the same camera is consistent with it.
  await page.setInputFiles('#session-file', old);
  await page.waitForFunction(() => !document.getElementById('store-result').disabled, null, { timeout: 60000 });
  await page.click('#store-result');
  await page.setInputFiles('#session-file', same);
  await page.waitForFunction(() => document.querySelector('#check-verdict b')?.textContent.startsWith('consistent'),
    null, { timeout: 60000 });
  const cli_same = JSON.parse(run_cli(['check', stored, same, '--json', '--point', '0,0,200']).stdout);
  assert.equal(cli_same.consistent, true);
  await page.screenshot({ path: path.join(artifacts, 'web-check.png'), fullPage: true });
  // A file that is not a result: its name and the field.
  await page.evaluate(() => window.hec_viewer.set_stored('{"setup": "eye-in-hand"}', 'not-a-result.json'));
  await page.waitForFunction(() => document.querySelector('#check-error'), null, { timeout: 60000 });
  assert.match(await page.textContent('#check-error'), /^not-a-result\.json: stored result: hand_T_camera: /);
  // The page as the other tests expect it: no working point, no stored result.
  await page.fill('#opt-point', '');
  await page.evaluate(() => { window.hec_viewer.state.stored_text = null; window.hec_viewer.run_check(); });
});

test('a robot-stream session: the time offset with its sigma and the correlation curve', async () => {
  const file = path.join(dir, 'stream.json');
  const r = run_cli(['simulate', '--stream', '--duration', '12', '--time-offset', '-0.0427', '--seed', '3', '-o', file]);
  assert.equal(r.status, 0, r.stderr);
  await page.setInputFiles('#session-file', file);
  await page.waitForFunction(() => !document.getElementById('time-offset').hidden, null, { timeout: 60000 });
  const shown = JSON.parse(await page.textContent('#result-json'));
  const native = JSON.parse(cli_calibrate(file));
  const { rel, floor } = tolerance.refined;
  assert.deepEqual(json_differences(shown, native, rel, floor), []);
  const text = await page.textContent('#time-offset-value');
  assert.ok(text.includes(`${(native.time_offset.seconds * 1e3).toFixed(3)} ms`), text);
  assert.ok(Math.abs(native.time_offset.seconds + 0.0427) < 1e-3);
  await page.waitForTimeout(300);
  assert.ok(await canvas_drawn('#plot-time-offset canvas'), 'the correlation curve is empty');
  await page.screenshot({ path: path.join(artifacts, 'web-stream.png'), fullPage: true });
  // A session without a stream hides the card again.
  await page.setInputFiles('#session-file', session_file);
  await page.waitForFunction(() => document.getElementById('time-offset').hidden, null, { timeout: 60000 });
});

test('changing an option re-runs the solver with it, same numbers as the CLI with that option', async () => {
  const option_shown = (key, value) => page.waitForFunction(([k, v]) => {
    const t = document.getElementById('result-json').textContent;
    return t && JSON.parse(t).options[k] === v;
  }, [key, value], { timeout: 60000 });
  await page.uncheck('#opt-refine');
  await option_shown('refine', false);
  await page.selectOption('#opt-method', 'temporal');
  await option_shown('method', 'temporal');
  const shown = JSON.parse(await page.textContent('#result-json'));
  const { rel, floor } = tolerance.strict;
  const native = JSON.parse(cli_calibrate(session_file, ['--method', 'temporal', '--no-refine']));
  assert.deepEqual(json_differences(shown, native, rel, floor), []);
  await page.selectOption('#opt-method', 'robust');
  await option_shown('method', 'robust');
  await page.check('#opt-refine');
  await option_shown('refine', true);
});

test('the image criterion on real images: the same result as the CLI, the reprojection error per frame drawn', async () => {
  const imported = path.join(dir, 'visp.json'), detected = path.join(dir, 'visp-detected.json');
  let r = run_cli(['import', 'visp', path.join(root, 'tests/data/visp-franka-eye-in-hand'), '-o', imported]);
  assert.equal(r.status, 0, r.stderr);
  r = run_cli(['detect', imported, '-o', detected]);
  assert.equal(r.status, 0, r.stderr);
  await page.selectOption('#opt-criterion', 'image');
  await page.setInputFiles('#session-file', detected);
  await page.waitForFunction(() => {
    const t = document.getElementById('result-json').textContent;
    return t && JSON.parse(t).criterion === 'image';
  }, null, { timeout: 60000 });
  const shown = JSON.parse(await page.textContent('#result-json'));
  // (In the session's folder by its name: the input doctor's fix command lines name it as the page does.)
  const native_run = run_cli(['calibrate', 'visp-detected.json', '--json', '--criterion', 'image'], dir);
  assert.equal(native_run.status, 0, native_run.stderr);
  const native = JSON.parse(native_run.stdout);
  const { rel, floor } = tolerance.refined;
  // (The iteration count may differ by one or two: the last steps gain less than rounding.)
  delete shown.image.iterations;
  delete native.image.iterations;
  // The held-out check's medians come from 20 fold calibrations, whose last steps may differ by
  // rounding between the builds: compared to 1e-6.
  const held_out = native.image.robot_accuracy.held_out;
  assert.ok(held_out, 'the CLI reports the held-out check');
  assert.deepEqual(json_differences(shown.image.robot_accuracy.held_out, held_out, 1e-6, floor), []);
  delete shown.image.robot_accuracy.held_out;
  delete native.image.robot_accuracy.held_out;
  assert.deepEqual(json_differences(shown, native, rel, floor), []);
  await page.waitForSelector('#plot-reprojection canvas', { state: 'visible', timeout: 30000 });  // (drawn in steps)
  assert.equal(await canvas_drawn('#plot-reprojection canvas'), true);
  assert.match(await page.textContent('#reprojection-text'), new RegExp(`RMS over all corners ${native.image.rms_px.toPrecision(3)} px`));
  assert.match(await page.textContent('#criterion-line'), /Criterion: image, 432 corners in 8 frames/);
  // The hand corrections' held-out check, as the CLI made it.
  assert.match(await page.textContent('#criterion-line'),
    new RegExp(`Hand corrections ${held_out.chosen === 'exact' ? 'dropped' : 'kept'}[\\s\\S]*exact better in ${held_out.exact_better} of ${held_out.frames}`));
  // Back to the pose criterion: the plot goes.
  await page.selectOption('#opt-criterion', 'pose');
  await page.waitForFunction(() => JSON.parse(document.getElementById('result-json').textContent || '{}').criterion === 'pose',
    null, { timeout: 60000 });
  await page.waitForSelector('#reprojection', { state: 'hidden', timeout: 30000 });
  // A session without corners, the image criterion asked for: the pose criterion, and why.
  await page.selectOption('#opt-criterion', 'image');
  await page.setInputFiles('#session-file', review_session());
  await page.waitForFunction(() => /no frame has corners/.test(document.getElementById('result-summary').textContent),
    null, { timeout: 60000 });
  assert.equal(await page.isVisible('#reprojection'), false);
  await page.selectOption('#opt-criterion', 'pose');
  await page.waitForFunction(() => !document.getElementById('criterion-line'), null, { timeout: 60000 });
});

test('partial views of a ChArUco board: the image criterion on their corners by number, as the CLI, the plot drawn', async () => {
  // ROS-Industrial's ChArUco set (tests/data/ros-industrial-charuco), detected by the native tool:
  // frames keep the corners seen with their numbers (corner_ids); half of every frame's corners
  // are dropped, so that every frame is a partial view the page must read by number.
  const detected = path.join(dir, 'charuco-detected.json'), partial = path.join(dir, 'charuco-partial.json');
  const r = run_cli(['detect', path.join(root, 'tests/data/ros-industrial-charuco/session.json'), '-o', detected]);
  assert.equal(r.status, 0, r.stderr);
  const s = JSON.parse(fs.readFileSync(detected, 'utf8'));
  let corners = 0, frames = 0;
  for (const f of s.frames) {
    if (!f.corner_ids) continue;
    const keep = f.corner_ids.map((_, k) => k).filter((k) => k % 2 === 0);
    f.corner_ids = keep.map((k) => f.corner_ids[k]);
    f.corners = keep.map((k) => f.corners[k]);
    corners += keep.length;
    frames += 1;
  }
  fs.writeFileSync(partial, JSON.stringify(s));
  assert.ok(frames >= 15, `${frames} frames with corners`);
  await page.selectOption('#opt-criterion', 'image');
  await page.setInputFiles('#session-file', partial);
  await page.waitForFunction(() => {
    const t = document.getElementById('result-json').textContent;
    return t && JSON.parse(t).criterion === 'image' && JSON.parse(t).image.frames.length >= 15;
  }, null, { timeout: 60000 });
  const shown = JSON.parse(await page.textContent('#result-json'));
  const native_run = run_cli(['calibrate', 'charuco-partial.json', '--json', '--criterion', 'image'], dir);
  assert.equal(native_run.status, 0, native_run.stderr);
  const native = JSON.parse(native_run.stdout);
  assert.equal(shown.image.corners, native.image.corners);
  assert.ok(native.image.corners > 0.9 * corners && native.image.corners <= corners,
    `${native.image.corners} of the ${corners} corners kept`);  // (outlying ones are dropped)
  // X as the CLI gives it (the held-out checks' last steps may differ by rounding between builds).
  for (const k of ['q', 't']) {
    shown.base_T_camera[k].forEach((v, i) => assert.ok(Math.abs(v - native.base_T_camera[k][i]) < 1e-6,
      `base_T_camera.${k}[${i}]: page ${v}, CLI ${native.base_T_camera[k][i]}`));
  }
  await page.waitForSelector('#plot-reprojection canvas', { state: 'visible', timeout: 30000 });
  assert.equal(await canvas_drawn('#plot-reprojection canvas'), true);
  assert.match(await page.textContent('#criterion-line'),
    new RegExp(`Criterion: image, ${native.image.corners} corners in ${native.image.frames.length} frames`));
  await page.selectOption('#opt-criterion', 'pose');
  await page.waitForFunction(() => JSON.parse(document.getElementById('result-json').textContent || '{}').criterion === 'pose',
    null, { timeout: 60000 });
});

/** Waits for the page's error line to read as the CLI's message (`hec: ...` on stderr): a
 * previous test's error may still be up while the new file is read. */
async function error_shown(stderr) {
  const expected = stderr.replace(/^hec: /, '').replace(/\n$/, '');
  try {
    await page.waitForFunction((t) => { const e = document.getElementById('error'); return !e.hidden && e.textContent === t; },
      expected, { timeout: 30000 });
  } catch {
    // (The difference, not just the timeout.)
  }
  assert.equal(`hec: ${await page.textContent('#error')}\n`, stderr);
}

test('a malformed file shows the CLI message in the page', async () => {
  const name = 'broken.json';
  fs.writeFileSync(path.join(dir, name), '{"format": "hec-session", "version": 1, ');
  const native = run_cli(['calibrate', name, '--json'], dir);
  assert.notEqual(native.status, 0);
  await page.setInputFiles('#session-file', path.join(dir, name));
  await error_shown(native.stderr);
  assert.equal(await page.textContent('#result-json'), '');
  await page.screenshot({ path: path.join(artifacts, 'web-error.png') });
});

test('data that cannot be calibrated: the CLI reason, and a first step to record', async () => {
  const file = path.join(dir, 'parallel.json');
  assert.equal(run_cli(['simulate', '--mode', 'cone', '--cone-half-angle', '0', '--frames', '12', '-o', file]).status, 0);
  const native = run_cli(['calibrate', file, '--json']);
  assert.equal(native.status, 3);
  await page.setInputFiles('#session-file', file);
  await error_shown(native.stderr);
  await page.waitForFunction(() => document.querySelector('#next-pose-body .instruction'), null, { timeout: 30000 });
  const next = JSON.parse(run_cli(['next-pose', file, '--json']).stdout);
  assert.equal(next.basis, 'generic');
  assert.equal(await page.textContent('#next-pose-body .instruction'), next.instruction);
  // The axis sphere keeps the motions' axes: all on one line, which is why; it is marked in
  // purple and said under the sphere.
  await page.waitForTimeout(300);
  assert.ok(await canvas_drawn('#view-axes canvas'), 'the axis sphere is empty after the failure');
  const why = await page.textContent('#axes-why');
  assert.match(why, /^Why it failed: the camera rotation axes lie within [0-9.]+° of one axis/);
  assert.ok(Number(/within ([0-9.]+)°/.exec(why)[1]) < 0.5, why);
  assert.ok(await canvas_has_colour('#view-axes canvas', '#7c3aed'), 'the shared axis is not marked');
});

test('near-parallel axes: the condition number gets a warning of its own, the reason is marked on the sphere', async () => {
  const file = path.join(dir, 'narrow-cone.json');
  assert.equal(run_cli(['simulate', '--mode', 'cone', '--cone-half-angle', '0.5', '--frames', '12', '--seed', '3', '-o', file]).status, 0);
  const native = JSON.parse(cli_calibrate(file));
  const finding = native.quality.findings.find((f) => f.code === 'ill_conditioned');
  assert.ok(finding, `condition number ${native.condition_number} without the finding`);
  assert.ok(native.quality.findings.some((f) => f.code === 'parallel_axes'));
  await page.setInputFiles('#session-file', file);
  await page.waitForFunction(() => document.getElementById('session-name').textContent === 'narrow-cone.json'
    && document.querySelector('#condition-warning'), null, { timeout: 60000 });
  const warning = await page.textContent('#condition-warning');
  assert.ok(warning.includes(finding.text), warning);
  assert.ok(warning.startsWith(`Condition number ${Number(native.condition_number.toPrecision(3))}`), warning);
  // Not repeated among the verdict's notes.
  assert.ok(!(await page.textContent('#verdict')).includes(finding.text));
  // The sphere: the shared axis in purple, the spread said with the CLI's number.
  await page.waitForFunction(() => document.getElementById('axes-why').textContent.length > 0, null, { timeout: 10000 });
  const why = await page.textContent('#axes-why');
  const said = Number(/within ([0-9.e+-]+)°/.exec(why)[1]);
  assert.ok(why.startsWith('Why it is weak'), why);
  assert.ok(Math.abs(said - native.quality.axis_spread_deg) <= 0.05 * native.quality.axis_spread_deg, `${said} against ${native.quality.axis_spread_deg}`);
  await page.waitForTimeout(300);
  assert.ok(await canvas_has_colour('#view-axes canvas', '#7c3aed'), 'the shared axis is not marked');
  // A well-spread session has neither.
  await page.setInputFiles('#session-file', review_session());
  await page.waitForFunction(() => document.querySelector('#verdict') && !document.querySelector('#condition-warning')
    && document.getElementById('session-name').textContent === 'alf2-spikes.json', null, { timeout: 60000 });
  await page.waitForFunction(() => document.querySelector('#next-pose-body .instruction'), null, { timeout: 60000 });
  await page.waitForTimeout(300);
  assert.equal(await page.textContent('#axes-why'), '');
  assert.ok(!(await canvas_has_colour('#view-axes canvas', '#7c3aed')), 'purple marks on a well-spread session');
});

test('a bundled real example loads', async () => {
  await page.selectOption('#example', 'examples/visp-poses-eye-in-hand.json');
  // (The result of the test before stays until the example's replaces it: wait for the example's.)
  await page.waitForFunction(() => document.getElementById('session-name').textContent.includes('visp-poses-eye-in-hand')
    && document.getElementById('result-json').textContent.length > 0, null, { timeout: 30000 });
  const shown = JSON.parse(await page.textContent('#result-json'));
  assert.ok(shown.hand_T_camera);
  assert.equal(await page.isHidden('#error'), true);
});

test('a session with the robot poses exported inverted: the input check first, the CLI\'s fix, applied in the page', async () => {
  const examples_dir = path.join(root, 'web/examples');
  const name = 'moveit-robot-poses-inverted.json';
  const native = run_cli(['calibrate', name, '--json'], examples_dir);
  assert.equal(native.status, 3);
  const cause = JSON.parse(native.stdout).findings.find((f) => f.alarming);
  await page.selectOption('#example', `examples/${name}`);
  await page.waitForFunction(() => document.getElementById('session-name').textContent.includes('robot-poses-inverted')
    && document.querySelector('#input-findings'), null, { timeout: 30000 });
  // First on the page: the finding with its words and its fix, as the CLI prints them.
  const first = await page.$eval('#result-summary', (el) => el.firstElementChild.id);
  assert.equal(first, 'input-findings');
  const box = await page.textContent('#input-findings');
  assert.ok(box.includes(cause.summary), box);
  assert.ok(box.includes(cause.text), box);
  assert.equal(await page.textContent('#fix-command-0'), cause.fix);
  // No advice on motions for a misread session.
  assert.equal(await page.$('#next-pose-body .instruction'), null);
  await page.screenshot({ path: path.join(artifacts, 'web-input-check.png'), fullPage: true });
  // Applied here: the fixed session is analysed and gives the correct session's X.
  await page.click('#input-findings .apply-fix');
  await page.waitForFunction(() => document.getElementById('session-name').textContent === 'moveit-robot-poses-inverted-fixed.json'
    && document.getElementById('result-json').textContent.length > 0, null, { timeout: 60000 });
  const shown = JSON.parse(await page.textContent('#result-json'));
  const good = JSON.parse(cli_calibrate(path.join(examples_dir, 'moveit-eye-to-hand.json')));
  assert.deepEqual(json_differences(shown.base_T_camera, good.base_T_camera, 1e-9, 1e-12), []);
  assert.equal(await page.$('#input-findings .apply-fix'), null);
  assert.equal(await page.isVisible('#download-session'), true);
});

test('files that are not sessions (PNG, binary, not UTF-8): a message naming the file, the old result gone, no page error', async () => {
  await page.setInputFiles('#session-file', review_session());
  await page.waitForFunction(() => document.getElementById('result-json').textContent.length > 0, null, { timeout: 60000 });
  const png = Buffer.concat([Buffer.from([0x89, 0x50, 0x4e, 0x47, 0x0d, 0x0a, 0x1a, 0x0a]), Buffer.alloc(4000, 7)]);
  const random = Buffer.from(Array.from({ length: 5000 }, (_, i) => (i * 2654435761) % 251));  // holds zero bytes
  const latin1 = Buffer.from('{"format": "hec-session", "note": "caf\xe9"}', 'latin1');  // not UTF-8, no zero byte
  for (const [name, bytes, what] of [['image.png', png, /: a PNG image, not a session file/],
    ['data.bin', random, /: binary data \(a zero byte at offset \d+\)/], ['latin1.json', latin1, /: not UTF-8 text/]]) {
    fs.writeFileSync(path.join(dir, name), bytes);
    const t0 = Date.now();
    await page.setInputFiles('#session-file', path.join(dir, name));
    await page.waitForFunction((n) => document.getElementById('error').textContent.startsWith(`${n}:`), name, { timeout: 5000 });
    assert.ok(Date.now() - t0 < 2000, `${name}: the message took ${Date.now() - t0} ms`);
    assert.match(await page.textContent('#error'), what);
    assert.equal(await page.textContent('#result-json'), '', `${name}: an earlier result is still shown`);
    assert.equal(await page.textContent('#progress-text'), 'failed');
  }
  assert.deepEqual(page_errors, []);
});

test('an option out of range: the message names the field by its label, marks it, and keeps the result', async () => {
  await page.setInputFiles('#session-file', review_session());
  await page.waitForFunction(() => document.getElementById('result-json').textContent.length > 0, null, { timeout: 60000 });
  const before = await page.textContent('#result-json');
  await page.fill('#opt-min-angle', '200');
  await page.dispatchEvent('#opt-min-angle', 'change');
  await page.waitForSelector('#error:not([hidden])', { timeout: 5000 });
  assert.equal(await page.textContent('#error'), 'Min. angle [deg]: must lie in 0..180 (got 200)');
  assert.equal(await page.getAttribute('#opt-min-angle', 'aria-invalid'), 'true');
  assert.equal(await page.textContent('#result-json'), before);
  // (Each fill commits its field: the maximum first, so that no valid state comes in between.)
  await page.fill('#opt-max-angle', '100');
  await page.fill('#opt-min-angle', '120');
  await page.dispatchEvent('#opt-min-angle', 'change');
  await page.waitForFunction(() => document.getElementById('error').textContent.includes('must be below'), null, { timeout: 5000 });
  assert.equal(await page.textContent('#error'), 'Min. angle [deg]: must be below Max. angle [deg] (120 >= 100)');
  assert.equal(await page.textContent('#result-json'), before);
  await page.fill('#opt-min-angle', '10');
  await page.fill('#opt-max-angle', '170');
  await page.dispatchEvent('#opt-max-angle', 'change');
  await page.waitForFunction(() => {
    const t = document.getElementById('result-json').textContent;
    return document.getElementById('error').hidden && t && JSON.parse(t).options.max_angle_deg === 170;
  }, null, { timeout: 60000 });
  assert.equal(await page.getAttribute('#opt-min-angle', 'aria-invalid'), null);
});

test('numbers with significant digits: small values are never shown as 0', async () => {
  const sig = (v, d) => page.evaluate(async ([x, n]) => (await import('./views.js')).sig(x, n), [v, d]);
  assert.equal(await sig(1.23456e-4, 4), '0.0001235');
  assert.equal(await sig(3.21e-7, 3), '3.21e-7');
  assert.equal(await sig(0.0012, 3), '0.0012');
  assert.equal(await sig(0, 3), '0');
  assert.equal(await sig(123456.7, 4), '123500');
  assert.equal(await sig(2.5e6, 3), '2.50e+6');
  // A nearly noise-free session: its RMS and one-sigma rows show the small values themselves.
  const file = path.join(dir, 'quiet.json');
  assert.equal(run_cli(['simulate', '--frames', '20', '--seed', '5', '--camera-rotation-noise', '0.0001', '--camera-translation-noise', '0.0001',
    '--robot-rotation-noise', '0.0001', '--robot-translation-noise', '0.0001', '-o', file]).status, 0);
  await page.setInputFiles('#session-file', file);
  await page.waitForFunction(() => document.getElementById('session-name').textContent === 'quiet.json' &&
    document.getElementById('result-json').textContent.length > 0, null, { timeout: 60000 });
  const shown = JSON.parse(await page.textContent('#result-json'));
  assert.ok(shown.rotation_rms_deg > 0 && shown.rotation_rms_deg < 1e-3, String(shown.rotation_rms_deg));
  const cells = await page.$$eval('#result-summary tr', (rows) => Object.fromEntries(rows.map((r) => [r.cells[0]?.textContent, r.cells[1]?.textContent])));
  const rms = Number(cells['RMS rotation [deg]']);
  assert.ok(Math.abs(rms - shown.rotation_rms_deg) <= 1e-3 * shown.rotation_rms_deg, `${cells['RMS rotation [deg]']} vs ${shown.rotation_rms_deg}`);
  assert.ok(Number(cells['1 sigma rotation [deg]']) > 0, cells['1 sigma rotation [deg]']);
});

test('a phone (390x844) and a desktop (1440x900): one column below 900 px, nothing wider than the screen, the summary in view', async () => {
  for (const [width, height, tag] of [[390, 844, 'phone'], [1440, 900, 'desktop']]) {
    const p = await browser.newPage({ viewport: { width, height } });
    const errors = [];
    p.on('pageerror', (e) => errors.push(String(e)));
    await p.goto(server.url);
    await p.setInputFiles('#session-file', review_session());
    await p.waitForFunction(() => document.querySelector('#verdict'), null, { timeout: 60000 });
    await p.waitForTimeout(300);
    const m = await p.evaluate(() => {
      const box = (sel) => { const r = document.querySelector(sel).getBoundingClientRect(); return { left: r.left, right: r.right, width: r.width, top: r.top }; };
      return { scroll: document.documentElement.scrollWidth, inner: window.innerWidth, side: box('#review .side'), content: box('#review .content'),
        summary: box('#result-summary'), verdict: box('#verdict') };
    });
    assert.ok(m.scroll <= m.inner, `${tag}: the page is ${m.scroll} px wide in a ${m.inner} px window`);
    // The 3D views frame their scene in their own shape: all of it inside, filling a good part.
    await p.waitForFunction(() => document.querySelector('#next-pose-body .instruction'), null, { timeout: 60000 });
    for (const view of ['trajectory', 'axes']) {
      const e = await p.evaluate((v) => window.hec_viewer.views()[v].extent(), view);
      assert.ok(Math.max(e.x, e.y) <= 1 && Math.max(e.x, e.y) >= 0.5, `${tag} ${view}: extent ${JSON.stringify(e)}`);
    }
    assert.ok(m.summary.right <= width + 0.5, `${tag}: the summary ends at ${m.summary.right} px`);
    if (width < 900) {
      assert.ok(m.content.top >= m.side.top + 10 && Math.abs(m.content.left - m.side.left) < 1, `${tag}: not one column ${JSON.stringify(m)}`);
      assert.ok(m.summary.width > 300, `${tag}: summary only ${m.summary.width} px wide`);
    } else {
      assert.ok(m.content.left > m.side.right && m.summary.width > 800, `${tag}: not side by side ${JSON.stringify(m)}`);
    }
    await p.screenshot({ path: path.join(artifacts, `web-review-${tag}.png`), fullPage: true });
    assert.deepEqual(errors, [], tag);
    await p.close();
  }
});

test('the address holds the options and the example: a new page with it shows the same result', async () => {
  await page.selectOption('#example', 'sim:alf1');
  await page.waitForFunction(() => document.getElementById('session-name').textContent === 'simulated-alf1.json', null, { timeout: 60000 });
  await page.selectOption('#opt-method', 'best-pairs');
  await page.fill('#opt-min-angle', '15');
  await page.dispatchEvent('#opt-min-angle', 'change');
  const shown = (p) => p.waitForFunction(() => {
    const t = document.getElementById('result-json').textContent;
    return t && JSON.parse(t).options.min_angle_deg === 15 && JSON.parse(t).options.method === 'best-pairs';
  }, null, { timeout: 60000 });
  await shown(page);
  assert.equal(await page.textContent('#session-name'), 'simulated-alf1.json');
  const url = page.url();
  assert.match(url, /#.*example=sim%3Aalf1/);
  const first = await page.textContent('#result-json');
  const other = await browser.newPage({ viewport: { width: 1200, height: 900 } });
  await other.goto(url);
  await shown(other);
  assert.equal(await other.inputValue('#example'), 'sim:alf1');
  assert.equal(await other.inputValue('#opt-min-angle'), '15');
  assert.equal(await other.textContent('#result-json'), first);
  await other.close();
  // The tab and the demo's settings too; the tabs say which one is selected.
  const third = await browser.newPage({ viewport: { width: 1200, height: 900 } });
  await third.goto(`${server.url}#tab=demo&cone=12`);
  await third.waitForFunction(() => document.getElementById('demo').classList.contains('active'), null, { timeout: 10000 });
  assert.equal(await third.getAttribute('#tab-demo', 'aria-selected'), 'true');
  assert.equal(await third.getAttribute('#tab-review', 'aria-selected'), 'false');
  assert.equal(await third.inputValue('#cone-angle'), '12');
  await third.close();
  // Back to the defaults for the tests that follow.
  await page.selectOption('#opt-method', 'robust');
  await page.fill('#opt-min-angle', '10');
  await page.dispatchEvent('#opt-min-angle', 'change');
});

test('a simulated session shows the error of X against its ground truth; plots export as PNG and SVG', async () => {
  await page.selectOption('#opt-method', 'robust');
  await page.fill('#opt-min-angle', '10');
  await page.selectOption('#example', 'sim:alf2');
  await page.waitForFunction(() => document.getElementById('session-name').textContent === 'simulated-alf2.json' &&
    document.getElementById('truth-error'), null, { timeout: 60000 });
  const r = JSON.parse(await page.textContent('#result-json'));
  const truth = JSON.parse(await page.evaluate(() => window.hec_viewer.state.session_text)).ground_truth.hand_T_camera;
  const n = Math.hypot(...truth.q), dot = Math.abs(r.hand_T_camera.q.reduce((a, v, i) => a + v * truth.q[i], 0)) / n;
  const rot = 2 * Math.acos(Math.min(1, dot)) * 180 / Math.PI;
  const cells = await page.$$eval('#truth-error td', (td) => td.map((c) => c.textContent));
  assert.ok(Math.abs(parseFloat(cells[0]) - rot) <= 1e-3 * rot + 1e-9, `${cells[0]} vs ${rot}`);
  assert.ok(rot <= 3 * r.uncertainty.rotation_deg, `X is ${rot} deg off the truth, 1 sigma ${r.uncertainty.rotation_deg}`);
  for (const [plot, magic] of [['plot-rotation', '\x89PNG'], ['plot-singular', '<svg']]) {
    const saved = page.waitForEvent('download');
    await page.click(`button.export[data-plot="${plot}"]`);
    const d = await saved;
    const file = path.join(dir, d.suggestedFilename());
    await d.saveAs(file);
    assert.match(d.suggestedFilename(), new RegExp(`^simulated-alf2-${plot}\\.(png|svg)$`));
    assert.equal(fs.readFileSync(file, 'latin1').slice(0, magic.length), magic, `${plot} export`);
  }
});

test('a long run can be cancelled: no result, the page says so', async () => {
  const file = path.join(dir, 'large.json');
  assert.equal(run_cli(['simulate', '--frames', '10000', '--seed', '4', '-o', file]).status, 0);
  await page.setInputFiles('#session-file', file);
  await page.waitForFunction(() => !document.getElementById('cancel').disabled, null, { timeout: 30000 });
  await page.click('#cancel');
  assert.equal(await page.textContent('#progress-text'), 'cancelled');
  assert.equal(await page.textContent('#result-json'), '');
  assert.equal(await page.isDisabled('#cancel'), true);
  await page.waitForTimeout(500);
  assert.equal(await page.textContent('#result-json'), '', 'the cancelled run still delivered a result');
});

test('teaching demo: sweep plots and the current axes are drawn', async () => {
  await page.click('#tab-demo');
  await page.waitForFunction(() => document.getElementById('demo-status').textContent.startsWith('sweep done'), null, { timeout: 120000 });
  await page.waitForSelector('#demo-current table', { timeout: 30000 });
  for (const sel of ['#demo-plot-condition canvas', '#demo-plot-rotation canvas', '#demo-plot-translation canvas', '#demo-axes canvas'])
    assert.ok(await canvas_drawn(sel), `${sel} is empty`);
  // Both methods on the same data, dense near 0 degrees: the lesson in numbers.
  const sweep = await page.evaluate(() => window.hec_viewer.demo_sweep());
  const at = (a) => sweep.find((p) => p.cone_half_angle_deg === a).methods;
  assert.ok(at(0)['best-pairs'].failed && at(0).temporal.failed, 'parallel axes (0 deg) must not give a solution');
  assert.ok(at(0.5)['best-pairs'].condition_number > 3 * at(30)['best-pairs'].condition_number,
    `condition number at 0.5 deg ${at(0.5)['best-pairs'].condition_number} vs 30 deg ${at(30)['best-pairs'].condition_number}`);
  assert.ok(at(5).temporal.condition_number > at(5)['best-pairs'].condition_number, 'temporal order is worse conditioned than best pairs');
  assert.ok(at(30)['best-pairs'].rotation_sigma_deg > 0, 'the reported uncertainty is plotted');
  assert.match(await page.textContent('#demo-status'), /best pairs: no solution at 0°/);
  await page.fill('#cone-angle', '5');
  await page.dispatchEvent('#cone-angle', 'input');
  await page.waitForFunction(() => document.getElementById('demo-current').textContent.includes('5°'), null, { timeout: 30000 });
  await page.screenshot({ path: path.join(artifacts, 'web-demo.png'), fullPage: true });
  assert.deepEqual(page_errors, []);
});

test('teaching demo without noise and at 0 degrees: no page error, the failure marked, the page responsive', async () => {
  await page.fill('#noise', '0');
  await page.dispatchEvent('#noise', 'change');
  await page.waitForFunction(() => document.getElementById('demo-status').textContent.startsWith('sweep done'), null, { timeout: 120000 });
  assert.match(await page.textContent('#demo-status'), /no solution at 0°/);
  await page.fill('#cone-angle', '0');
  await page.dispatchEvent('#cone-angle', 'input');
  await page.waitForSelector('#demo-current .error', { timeout: 30000 });
  // The main thread stays free while the worker computes: a click is handled at once.
  const t0 = Date.now();
  await page.evaluate(() => new Promise((resolve) => setTimeout(resolve, 0)));
  assert.ok(Date.now() - t0 < 1000, `the page took ${Date.now() - t0} ms to respond`);
  assert.deepEqual(page_errors, []);
  await page.fill('#noise', '1');
  await page.dispatchEvent('#noise', 'change');
});
