// The wasm API (web/bindings.cpp) against the native CLI on the same sessions: same numbers to
// 1e-9 relative, same error messages; and against simulated ground truth.
import { test } from 'node:test';
import assert from 'node:assert/strict';
import fs from 'node:fs';
import path from 'node:path';
import { root, load_wasm, temp_dir, run_cli, cli_calibrate, cli_flags, json_differences, malformed_sessions, tolerance_for } from './support.mjs';

const hec = await load_wasm();
const dir = temp_dir('api');
const examples = fs.readdirSync(path.join(root, 'web/examples')).filter((f) => f.endsWith('.json'))
  .map((f) => path.join(root, 'web/examples', f));

function wasm_result(text, options = {}) {
  const out = hec.calibrate(text, JSON.stringify(options));
  const parsed = JSON.parse(out);
  assert.equal(parsed.error, undefined, `wasm calibrate failed: ${parsed.error}`);
  return parsed;
}

function same_as_cli(file, options = {}) {
  const native = JSON.parse(cli_calibrate(file, cli_flags(options)));
  const wasm = wasm_result(fs.readFileSync(file, 'utf8'), options);
  const { rel, floor } = tolerance_for(options);
  assert.deepEqual(json_differences(wasm, native, rel, floor), [], `${path.basename(file)} ${JSON.stringify(options)}`);
  return wasm;
}

// The examples that calibrate (the misread one is the input doctor's: below).
const calibratable = examples.filter((f) => !f.includes('inverted'));

test('bundled examples (real data) give the same result as hec calibrate --json', () => {
  assert.ok(calibratable.length >= 2, 'web/examples holds the real data sets');
  for (const f of calibratable) {
    same_as_cli(f);
    same_as_cli(f, { refine: false });
  }
});

test('a misread session: the same findings and fix as the CLI, and fix_session writes what hec fix writes', () => {
  const file = examples.find((f) => f.includes('robot-poses-inverted'));
  assert.ok(file, 'the misread example is bundled');
  const native = run_cli(['calibrate', file, '--json']);
  assert.equal(native.status, 3, native.stderr);
  const native_error = JSON.parse(native.stdout);
  const out = JSON.parse(hec.analyse(fs.readFileSync(file, 'utf8'), JSON.stringify({ session_name: file }), undefined));
  assert.equal(out.kind, 'calibration');
  assert.equal(`hec: ${out.error}\n`, native.stderr.replace(/; the likely cause.*$/s, '\n'));
  assert.deepEqual(json_differences(out.findings, native_error.findings), []);
  const cause = out.findings.find((f) => f.alarming);
  assert.equal(cause.code, 'robot_poses_inverted');
  assert.ok(cause.fix.startsWith(`hec fix ${file} -o `));
  // The fix here and by the CLI: the same session, and it calibrates to the correct example's X.
  const fixed = JSON.parse(hec.fix_session(fs.readFileSync(file, 'utf8'), JSON.stringify(cause.fix_options)));
  const cli_fixed = path.join(dir, 'fixed.json');
  assert.equal(run_cli(['fix', file, '-o', cli_fixed, ...cause.fix_options]).status, 0);
  assert.deepEqual(json_differences(fixed, JSON.parse(fs.readFileSync(cli_fixed, 'utf8'))), []);
  const good = JSON.parse(cli_calibrate(examples.find((f) => f.endsWith('moveit-eye-to-hand.json'))));
  const again = wasm_result(JSON.stringify(fixed));
  assert.deepEqual(json_differences(again.base_T_camera, good.base_T_camera, 1e-9, 1e-12), []);
  // No pose advice for a misread session: next_pose names the cause.
  const next = JSON.parse(hec.next_pose(fs.readFileSync(file, 'utf8'), '{}', '{}'));
  assert.match(next.error, /^no next pose: .*the likely cause: the robot poses look inverted/);
  assert.equal(next.findings[0].code, 'robot_poses_inverted');
  // What fix_session refuses, named.
  assert.match(JSON.parse(hec.fix_session(fs.readFileSync(file, 'utf8'), '["--invert-everything"]')).error,
    /--invert-everything: not an option of hec fix/);
  assert.match(JSON.parse(hec.fix_session(fs.readFileSync(file, 'utf8'), '"--invert-robot"')).error, /expected a list/);
});

test('check: a stored result against new frames, as hec check --json gives it; errors named', () => {
  const old = path.join(dir, 'check-old.json'), stored = path.join(dir, 'check-stored.json');
  const moved = path.join(dir, 'check-moved.json');
  for (const args of [['simulate', '--mode', 'cone', '--frames', '30', '--seed', '1', '-o', old],
    ['calibrate', old, '-o', stored],
    ['simulate', '--mode', 'cone', '--frames', '6', '--seed', '3', '--remount', '0.2,1', '-o', moved]])
    assert.equal(run_cli(args).status, 0, args.join(' '));
  const native = run_cli(['check', stored, moved, '--json', '--point', '0,0,200', '--point', '10,0,150']);
  const wasm = JSON.parse(hec.check(fs.readFileSync(stored, 'utf8'), fs.readFileSync(moved, 'utf8'),
    '{"point": ["0,0,200", [10, 0, 150]]}'));
  assert.equal(wasm.error, undefined, wasm.error);
  assert.deepEqual(json_differences(wasm, JSON.parse(native.stdout), 1e-6, 1e-9), []);
  assert.match(JSON.parse(hec.check('{}', fs.readFileSync(moved, 'utf8'), '{}')).error, /^stored result: setup: /);
  assert.match(JSON.parse(hec.check(fs.readFileSync(stored, 'utf8'), fs.readFileSync(moved, 'utf8'), '{"alpha": 2}')).error,
    /^options\.alpha: must lie in \(0, 1\)/);
  assert.match(JSON.parse(hec.check(fs.readFileSync(stored, 'utf8'), fs.readFileSync(moved, 'utf8'), '{"point": "1,2"}')).error,
    /^options\.point: expected a point X,Y,Z/);
});

test('one request for every front end: the page takes every option hec calibrate takes, with the same result', () => {
  const fields = JSON.parse(hec.request_fields());
  const help = run_cli(['calibrate', '--help']).stdout;
  const images = path.join(dir, 'visp-detected.json'), raw = path.join(dir, 'visp-raw.json');
  assert.equal(run_cli(['import', 'visp', path.join(root, 'tests/data/visp-franka-eye-in-hand'), '-o', raw]).status, 0);
  assert.equal(run_cli(['detect', raw, '-o', images]).status, 0);
  const stream = path.join(dir, 'stream-fields.json');
  assert.equal(run_cli(['simulate', '--stream', '--duration', '10', '--seed', '3', '-o', stream]).status, 0);
  let compared = 0;
  for (const f of fields) {
    if (!f.flag) continue;
    assert.ok(help.includes(f.flag), f.flag);
    const file = ['time_offset', 'max_offset', 'max_gap'].includes(f.key) ? stream : images;
    const value = JSON.parse(f.sample);
    const word = typeof value === 'string' ? value : JSON.stringify(value);
    const image = ['robot_accuracy', 'refine_intrinsics'].includes(f.key);
    // (A tolerance at the working points needs a point.)
    const at_point = f.key === 'point_tolerance';
    const flags = [...(f.value === '' ? [f.flag] : [f.flag, word]), ...(image ? ['--criterion', 'image'] : []),
      ...(at_point ? ['--point', '0,0,200', '--point', '10,0,150'] : [])];
    const native = run_cli(['calibrate', file, '--json', ...flags]);
    assert.equal(native.status, 0, `${f.key}: ${native.stderr}`);
    const options = { [f.key]: value, session_name: file, ...(image ? { criterion: 'image' } : {}),
      ...(at_point ? { point: ['0,0,200', [10, 0, 150]] } : {}) };
    const wasm = JSON.parse(hec.calibrate(fs.readFileSync(file, 'utf8'), JSON.stringify(options)));
    assert.equal(wasm.error, undefined, `${f.key}: ${wasm.error}`);
    // (The image criterion's refinement stops at a relative decrease of its cost, not on the
    // minimum to rounding as the pose criterion's does: native and wasm libm agree there to 1e-7.)
    // (criterion auto runs that refinement too, on the frames left out in turn; refine_intrinsics
    // runs it twice, the robot's accuracy estimated between, which doubles the difference.)
    const { rel, floor } = f.key === 'refine_intrinsics' ? { rel: 1e-6, floor: 1e-7 }
      : image || f.key === 'criterion' ? { rel: 1e-7, floor: 1e-7 } : tolerance_for(options);
    const a = JSON.parse(native.stdout);
    if (a.image) { delete a.image.iterations; delete wasm.image.iterations; }
    assert.deepEqual(json_differences(wasm, a, rel, floor), [], f.key);
    ++compared;
  }
  assert.equal(compared, fields.filter((f) => f.flag).length);
  // A key that is no field is named.
  assert.match(JSON.parse(hec.calibrate(fs.readFileSync(images, 'utf8'), '{"min_angle": 5}')).error,
    /^options\.min_angle: not a field/);
});

test('a native simulated session gives the same result in wasm, for every CLI option', () => {
  const file = path.join(dir, 'alf2.json');
  const r = run_cli(['simulate', '--preset', 'alf2', '--seed', '2', '--spike-fraction', '0.05', '-o', file]);
  assert.equal(r.status, 0, r.stderr);
  same_as_cli(file);
  same_as_cli(file, { refine: false });
  same_as_cli(file, { method: 'temporal', refine: false });
  same_as_cli(file, { method: 'best-pairs', pair_count: 200, refine: false });
  same_as_cli(file, { method: 'all-pairs', min_angle_deg: 20, max_angle_deg: 120, refine: false });
  same_as_cli(file, { ransac_rotation_threshold_deg: 0.5, ransac_translation_threshold: 2, pair_fraction: 0.2, refine: false });
  same_as_cli(file, { method: 'temporal' });
});

test('the wasm simulator writes the same session as hec simulate', () => {
  const file = path.join(dir, 'alf1.json');
  const r = run_cli(['simulate', '--preset', 'alf1', '--seed', '5', '-o', file]);
  assert.equal(r.status, 0, r.stderr);
  const native = JSON.parse(fs.readFileSync(file, 'utf8'));
  const wasm = JSON.parse(hec.simulate(JSON.stringify({ preset: 'alf1', seed: 5 })));
  assert.deepEqual(json_differences(wasm.frames, native.frames), []);
  assert.deepEqual(json_differences(wasm.ground_truth, native.ground_truth), []);
});

test('calibration of a wasm-simulated session recovers the ground truth', () => {
  const text = hec.simulate(JSON.stringify({ preset: 'alf2', seed: 3 }));
  const truth = JSON.parse(text).ground_truth.hand_T_camera;
  const r = wasm_result(text);
  const q = r.hand_T_camera.q, dot = Math.abs(q.reduce((s, v, i) => s + v * truth.q[i], 0));
  const angle_deg = 2 * Math.acos(Math.min(1, dot)) * 180 / Math.PI;
  const dt = Math.hypot(...r.hand_T_camera.t.map((v, i) => v - truth.t[i]));
  assert.ok(angle_deg < 0.1, `rotation error ${angle_deg} deg`);
  assert.ok(dt < 1.0, `translation error ${dt} mm`);
});

test('malformed sessions give the CLI message, as {"error"}', () => {
  for (const [name, text] of Object.entries(malformed_sessions())) {
    fs.writeFileSync(path.join(dir, name), text);
    const native = run_cli(['calibrate', name, '--json'], dir);
    assert.notEqual(native.status, 0, `${name}: the CLI accepted it`);
    const out = JSON.parse(hec.calibrate(text, '{}'));
    assert.equal(out.kind, 'session', name);
    assert.equal(`hec: ${name}: ${out.error}\n`, native.stderr, name);
  }
});

test('text that is not valid UTF-8 (lone surrogates) gives {"error"}, never a C++ exception', () => {
  // The parser's message quotes the bytes it read; they must not make writing the error throw.
  for (const text of ['\ud800\ud800{', '{"format": "\ud800', '\udfff', '{"a": "\ud800\ud800"}']) {
    for (const call of [() => hec.analyse(text, '{}', undefined), () => hec.calibrate(text, '{}'), () => hec.next_pose(text, '{}', '{}')]) {
      const out = JSON.parse(call());
      assert.equal(out.kind, 'session', JSON.stringify(out));
      assert.ok(out.error.length > 0);
    }
  }
});

test('degenerate data (parallel rotation axes) gives the CLI message', () => {
  const name = 'parallel.json';
  const text = hec.simulate(JSON.stringify({ mode: 'cone', frames: 20, cone_half_angle_deg: 0,
    camera_rotation_noise_deg: 0, robot_rotation_noise_deg: 0, camera_translation_noise: 0, robot_translation_noise: 0 }));
  fs.writeFileSync(path.join(dir, name), text);
  const native = run_cli(['calibrate', name, '--json'], dir);
  assert.notEqual(native.status, 0);
  const out = JSON.parse(hec.calibrate(text, '{}'));
  assert.equal(out.kind, 'calibration');
  assert.equal(`hec: ${out.error}\n`, native.stderr);
  // analyse: the same message, and the motions' axes for the sphere: all parallel to one axis.
  const a = JSON.parse(hec.analyse(text, '{}', undefined));
  assert.equal(a.error, out.error);
  assert.equal(a.views.motions.length, 20 * 19 / 2);
  const first = a.views.motions[0][2];
  for (const m of a.views.motions) {
    const dot = Math.abs(m[2][0] * first[0] + m[2][1] * first[1] + m[2][2] * first[2]);
    assert.ok(dot > 1 - 1e-9, `axis ${m[2]} is not parallel to ${first}`);
  }
  // Why, for the sphere: the kind of failure and the spread of the axes in the angle range.
  assert.equal(a.failure, 'degenerate');
  assert.deepEqual(a.views.angle_range_deg, [10, 170]);
  const in_range = a.views.motions.filter((m) => m[3] >= 10 && m[3] <= 170);
  assert.equal(a.views.motions_in_range, in_range.length);
  assert.ok(in_range.length > 0);
  const s = a.views.axes_spread;
  assert.ok(s.spread_deg < 1e-4, `spread ${s.spread_deg}`);
  assert.equal(s.near_parallel, true);
  const p = s.principal_camera_axis, l = s.least_camera_axis;
  assert.ok(Math.abs(Math.abs(p[0] * first[0] + p[1] * first[1] + p[2] * first[2]) - 1) < 1e-9, `principal ${p} against ${first}`);
  assert.ok(Math.abs(l[0] * first[0] + l[1] * first[1] + l[2] * first[2]) < 1e-9, `left-out ${l} not perpendicular`);
  // Motions too small for the angle range: too few, counted.
  const spread_out = hec.simulate(JSON.stringify({ preset: 'alf1' }));
  const small = JSON.parse(hec.analyse(spread_out, JSON.stringify({ min_angle_deg: 178, max_angle_deg: 179 }), undefined));
  assert.equal(small.failure, 'too_few_motions', small.error);
  assert.equal(small.views.motions_in_range, small.views.motions.filter((m) => m[3] >= 178 && m[3] <= 179).length);
  assert.deepEqual(small.views.angle_range_deg, [178, 179]);
});

test('bad options are reported, not ignored', () => {
  const text = hec.simulate(JSON.stringify({ preset: 'alf1' }));
  for (const [opts, field] of [[{ method: 'magic' }, 'options.method'], [{ min_angle_deg: 50, max_angle_deg: 10 }, 'options.min_angle_deg'],
    [{ refine: 'yes' }, 'options.refine'], [{ pair_count: -3 }, 'options.pair_count']]) {
    const out = JSON.parse(hec.calibrate(text, JSON.stringify(opts)));
    assert.ok(out.error?.startsWith(field), `${JSON.stringify(opts)} -> ${JSON.stringify(out)}`);
  }
  assert.match(JSON.parse(hec.calibrate(text, 'nope')).error, /^options/);
});

test('analyse returns the CLI text plus views that agree with it', () => {
  const text = hec.simulate(JSON.stringify({ preset: 'alf2', seed: 4, spike_fraction: 0.05 }));
  let calls = 0, last = -1;
  const out = JSON.parse(hec.analyse(text, '{}', (stage, fraction) => { calls += 1; assert.equal(typeof stage, 'string'); last = fraction; }));
  assert.equal(out.error, undefined, out.error);
  assert.equal(out.result, hec.calibrate(text, '{}'));
  const r = JSON.parse(out.result), v = out.views;
  assert.ok(calls > 0 && last >= 0 && last <= 1, 'progress was reported');
  assert.equal(v.base_T_hand.length, JSON.parse(text).frames.length);
  assert.deepEqual(v.singular_values, r.singular_values);
  const selected = v.motions.filter((m) => m[4] & 2).length;
  assert.equal(selected, r.motions_selected);
  assert.equal(v.motions.filter((m) => m[4] & 4).length <= r.motions_inlier, true);
  for (const m of v.motions) assert.ok(Math.abs(Math.hypot(...m[2]) - 1) < 1e-9, 'rotation axes are unit vectors');
});

test('next_pose gives what hec next-pose --json prints, for simulated and real sessions', () => {
  const file = path.join(dir, 'next.json');
  const r = run_cli(['simulate', '--frames', '20', '--seed', '4', '-o', file]);
  assert.equal(r.status, 0, r.stderr);
  for (const f of [file, ...calibratable]) {
    const native = run_cli(['next-pose', f, '--json']);
    assert.equal(native.status, 0, native.stderr);
    const out = JSON.parse(hec.next_pose(fs.readFileSync(f, 'utf8'), '{}', '{}'));
    assert.equal(out.error, undefined, `${path.basename(f)}: ${out.error}`);
    assert.deepEqual(json_differences(out, JSON.parse(native.stdout), 1e-6, 1e-9), [], path.basename(f));
  }
  // Options as the CLI's: a given trocar point, a step limit.
  const native = run_cli(['next-pose', file, '--json', '--fulcrum', '600,0,300', '--max-step', '10,20']);
  const out = JSON.parse(hec.next_pose(fs.readFileSync(file, 'utf8'), JSON.stringify({ fulcrum: [600, 0, 300], max_step: { rotation_deg: 10, translation: 20 } }), '{}'));
  assert.deepEqual(json_differences(out, JSON.parse(native.stdout), 1e-6, 1e-9), []);
  assert.equal(out.fulcrum.source, 'option');
  // Bad options and sessions: {"error"}.
  assert.match(JSON.parse(hec.next_pose(fs.readFileSync(file, 'utf8'), '{"fulcrum": [1, 2]}', '{}')).error, /guidance.fulcrum/);
  assert.equal(JSON.parse(hec.next_pose('{"format": 1}', '{}', '{}')).kind, 'session');
});

test('a robot-stream session: the same time offset and result as hec calibrate, the correlation curve in the views', () => {
  const file = path.join(dir, 'stream.json');
  const r = run_cli(['simulate', '--stream', '--duration', '12', '--time-offset', '0.0613', '--seed', '6', '-o', file]);
  assert.equal(r.status, 0, r.stderr);
  const wasm = same_as_cli(file);
  assert.ok(Math.abs(wasm.time_offset.seconds - 0.0613) < 1e-3, `offset ${wasm.time_offset.seconds}`);
  const out = JSON.parse(hec.analyse(fs.readFileSync(file, 'utf8'), '{}', null));
  assert.equal(out.error, undefined, out.error);
  const t = out.views.time_offset;
  assert.equal(t.seconds, JSON.parse(out.result).time_offset.seconds);
  assert.equal(t.curve_offsets.length, t.curve_correlation.length);
  // The curve peaks near the offset found.
  let best = 0;
  t.curve_correlation.forEach((c, i) => { if (c !== null && c > t.curve_correlation[best]) best = i; });
  assert.ok(Math.abs(t.curve_offsets[best] - t.seconds) < 0.01, `peak at ${t.curve_offsets[best]}`);
  // A given offset, as --time-offset.
  const given = JSON.parse(hec.calibrate(fs.readFileSync(file, 'utf8'), JSON.stringify({ time_offset: 0.05 })));
  assert.equal(given.time_offset.seconds, 0.05);
  assert.equal(given.time_offset.estimated, false);
  assert.match(JSON.parse(hec.calibrate(fs.readFileSync(file, 'utf8'), JSON.stringify({ time_offset: 'soon' }))).error, /time_offset/);
});

test('numbers are read correctly rounded (the wasm strtod is fast_float): every double as JavaScript reads it', () => {
  // Hard cases for decimal-to-binary conversion, then random doubles over the whole exponent
  // range written with 17 digits and with the shortest round-trip text. They go into the ground
  // truth's translation, which the views echo back (views.truth_X): each must come back as the
  // same double JavaScript's own (correctly rounded) parser makes of the text.
  const hard = ['0.1', '-0.0', '0.0', '1e23', '8.589973e9', '2.675', '1.0000000000000002', '0.30000000000000004',
    '0.1000000000000000055511151231257827021181583404541015625', '2.2250738585072011e-308', '2.2250738585072014e-308',
    '4.9406564584124654e-324', '5e-324', '2.4703282292062328e-324', '1.7976931348623157e308', '9007199254740993',
    '123456789012345678901234567890', '7.2057594037927933e16', '1E-5', '-1.5e+300', '3.14159265358979323846264338327950288'];
  let seed = 12345;
  const random = () => { seed = (seed * 1103515245 + 12345) % 2147483648; return seed / 2147483648; };
  const texts = [...hard];
  for (let k = 0; k < 120; ++k) {
    const v = (random() < 0.5 ? -1 : 1) * (1 + random()) * 10 ** Math.floor(600 * random() - 300);
    texts.push(k % 2 ? v.toPrecision(17) : String(v));
  }
  const session = JSON.parse(hec.simulate(JSON.stringify({ preset: 'alf1' })));
  for (let k = 0; k < texts.length; k += 3) {
    const t = [texts[k], texts[k + 1] ?? '1', texts[k + 2] ?? '2'];
    session.ground_truth.hand_T_camera.t = ['@0', '@1', '@2'];
    const text = JSON.stringify(session).replace(/"@(\d)"/g, (_, i) => t[Number(i)]);
    const out = JSON.parse(hec.analyse(text, '{}', undefined));
    assert.equal(out.error, undefined, `${t}: ${out.error}`);
    out.views.truth_X.t.forEach((v, i) => assert.ok(Object.is(v, Number(t[i])), `${t[i]} read as ${v}, not ${Number(t[i])}`));
  }
});
