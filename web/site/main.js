// The hec viewer page: opens a session (file input, drag and drop, bundled examples), runs the
// solver in a Web Worker (hec.wasm) and shows the result, its views and the teaching demo.
import { View3D, trajectory_scene, next_pose_overlay, axes_scene, next_axis_overlay, axes_why_text, frame_error_plots,
  reprojection_plot, singular_value_chart, line_plot, quat_to_matrix, quat_to_axis_angle, matrix_to_rpy, colours, sig } from './views.js';

const $ = (id) => document.getElementById(id);

// ---- a worker that can be restarted to cancel a long run ----------------------------------
// A worker restarted while the one before it still loads hec.js can fail to load it (the browser
// drops the shared request with the terminated worker): a worker that fails before it is ready
// is started again, up to three times, with the requests it was given.
class Solver {
  constructor() { this.next_id = 1; this.pending = new Map(); this.start(); }
  start() {
    this.worker = new Worker('worker.js');
    this.ready = false;
    this.attempts = (this.attempts || 0) + 1;
    this.worker.onmessage = (e) => {
      if (e.data.type === 'ready') { this.ready = true; this.attempts = 0; return; }
      const p = this.pending.get(e.data.id);
      if (!p) return;
      if (e.data.type === 'progress') p.on_progress?.(e.data);
      else { this.pending.delete(e.data.id); p.resolve(e.data.data); }
    };
    this.worker.onerror = (e) => {
      if (!this.ready && this.attempts < 3) {
        this.worker.terminate();
        setTimeout(() => {
          this.start();
          for (const [id, p] of this.pending) this.worker.postMessage({ ...p.message, id });
        }, 50 * this.attempts);
        return;
      }
      for (const p of this.pending.values()) p.resolve(JSON.stringify({ error: `solver worker failed: ${e.message}`, kind: 'internal' }));
      this.pending.clear();
    };
  }
  /** Stops whatever runs (terminates the worker) and starts a fresh one. */
  cancel() {
    if (!this.pending.size) return;
    this.worker.terminate();
    for (const p of this.pending.values()) p.resolve(null);
    this.pending.clear();
    this.attempts = 0;
    this.start();
  }
  run(message, on_progress) {
    const id = this.next_id++;
    return new Promise((resolve) => {
      this.pending.set(id, { resolve, on_progress, message });
      this.worker.postMessage({ ...message, id });
    });
  }
}

const review_solver = new Solver();
const demo_solver = new Solver();
const current_solver = new Solver();
const check_solver = new Solver();

// ---- review tab ---------------------------------------------------------------------------
const state = { session_text: null, session_name: '', result_text: '', views: null, next_pose: null, next_pose_text: '',
  scene: null, shown: 0, stored_text: null, stored_name: '' };
let views3d = null, views_axes = null;

const large_text = 100 * 1024;

/** A fresh macrotask: the page paints and answers input between the steps of drawing a result. */
const next_task = () => new Promise((resolve) => setTimeout(resolve, 0));

function show_error(message) {
  const el = $('error');
  el.textContent = message;
  el.hidden = !message;
}

function set_progress(stage, fraction, running = false) {
  $('progress').value = fraction;
  $('progress-text').textContent = stage;
  $('cancel').disabled = !running;
}

// The numeric options: input id, the option's name in the wasm API. Limits come from the inputs.
const numeric_options = [
  ['opt-min-angle', 'min_angle_deg'], ['opt-max-angle', 'max_angle_deg'], ['opt-pair-fraction', 'pair_fraction'],
  ['opt-pair-count', 'pair_count'], ['opt-ransac-rot', 'ransac_rotation_threshold_deg'],
  ['opt-ransac-trans', 'ransac_translation_threshold'],
];
/** The text of the label that holds an input ("Min. angle [deg]"). */
const label_of = (id) => $(id).closest('label').firstChild.textContent.trim();

/**
 * The options as the wasm API takes them, or {error, field} naming the field by its label when
 * a value is outside the input's range (the field is marked; nothing runs).
 */
function read_options() {
  for (const [id] of numeric_options) { $(id).classList.remove('invalid'); $(id).removeAttribute('aria-invalid'); }
  const bad = (id, why) => {
    $(id).classList.add('invalid');
    $(id).setAttribute('aria-invalid', 'true');
    return { error: `${label_of(id)}: ${why}`, field: id };
  };
  const options = { method: $('opt-method').value, refine: $('opt-refine').checked, criterion: $('opt-criterion').value,
    refine_intrinsics: $('opt-refine-intrinsics').checked, session_name: state.session_name || 'SESSION.json' };
  const point = $('opt-point').value.trim();
  if (point) options.point = point;
  for (const [id, key] of numeric_options) {
    const el = $(id), text = el.value.trim();
    if (text === '' && el.validity.badInput) return bad(id, 'not a number');
    if (text === '') { options[key] = null; continue; }
    const v = Number(text), lo = el.min === '' ? -Infinity : Number(el.min), hi = el.max === '' ? Infinity : Number(el.max);
    if (!Number.isFinite(v)) return bad(id, `"${text}" is not a number`);
    if (v < lo || v > hi) return bad(id, hi === Infinity ? `must be at least ${lo} (got ${text})` : `must lie in ${lo}..${hi} (got ${text})`);
    if (el.step === '1' && !Number.isInteger(v)) return bad(id, `must be a whole number (got ${text})`);
    options[key] = v;
  }
  if (options.min_angle_deg !== null && options.max_angle_deg !== null && !(options.min_angle_deg < options.max_angle_deg))
    return bad('opt-min-angle', `must be below ${label_of('opt-max-angle')} (${options.min_angle_deg} >= ${options.max_angle_deg})`);
  return options;
}

/** An error of the wasm API about an option, with the field's label instead of the key. */
function option_error_text(message) {
  let out = message;
  for (const [id, key] of [...numeric_options, ['opt-point', 'point']]) out = out.replaceAll(`options.${key}`, label_of(id));
  return out;
}

const fmt = (v, d = 6) => (Number.isFinite(v) ? v.toFixed(d) : String(v));
/** A list of frame indices, the first `shown` of them and how many there are in all. */
const index_list = (a, shown = 12) => (a.length === 0 ? 'none'
  : a.length <= shown ? a.join(', ') : `${a.slice(0, shown).join(', ')}, … (${a.length} in all)`);

const esc = (t) => String(t).replace(/[&<>"]/g, (c) => ({ '&': '&amp;', '<': '&lt;', '>': '&gt;', '"': '&quot;' })[c]);

// What the input doctor found (hec.diagnose): the first thing said about a session whose poses
// are misread, with the `hec fix` command and a button that applies the fix here.
function input_findings_html(findings) {
  const doctor = (findings || []).filter((f) => f.fix || f.code === 'input_unchecked');
  if (!doctor.length) return '';
  const alarming = doctor.some((f) => f.alarming);
  const items = doctor.map((f, k) => {
    const others = (f.other_fixes || []).map((c) => `<li><code>${esc(c)}</code></li>`).join('');
    const fix = f.fix ? `<p class="fix">Fix: <code id="fix-command-${k}">${esc(f.fix)}</code>
        <button class="apply-fix" data-finding="${k}">Apply this fix here</button></p>` : '';
    return `<li class="${f.alarming ? 'alarm' : 'note'}" data-code="${esc(f.code)}"><b>${esc(f.summary || f.code)}</b>
      <p>${esc(f.text)}</p>${fix}${others ? `<p class="fix">The data cannot tell it from:</p><ul>${others}</ul>` : ''}</li>`;
  }).join('');
  return `<div id="input-findings" class="verdict ${alarming ? 'weak' : 'good'}" role="${alarming ? 'alert' : 'note'}">
    <b>${alarming ? 'The input looks misread' : 'Input check'}</b><ul class="reasons">${items}</ul></div>`;
}

/** Applies a finding's fix to the open session (as `hec fix` would) and analyses the result. */
async function apply_fix(finding) {
  if (!finding?.fix_options) return;
  const text = await review_solver.run({ type: 'fix_session', session: state.session_text, fix_options: finding.fix_options });
  if (text === null) return;
  const parsed = JSON.parse(text);
  if (parsed.error) { show_error(parsed.error); return; }
  state.fixed_from = state.session_name;
  open_session(text, state.session_name.replace(/\.json$/i, '') + '-fixed.json');
}

/** The findings' apply buttons inside `el`, bound to `findings`. */
function bind_fix_buttons(el, findings) {
  const doctor = (findings || []).filter((f) => f.fix || f.code === 'input_unchecked');
  for (const b of el.querySelectorAll('.apply-fix')) b.addEventListener('click', () => apply_fix(doctor[Number(b.dataset.finding)]));
}

// The verdict (hec.quality) with its reasons and notes, at the top of the result.
function verdict_html(q, u) {
  if (!q) return '';
  // The condition number has its own warning (condition_html), the input doctor's findings theirs
  // (input_findings_html); the banner has the rest.
  const doctor = (f) => f.fix || f.code === 'input_unchecked';
  const notes_shown = q.findings.filter((f) => !f.alarming && f.code !== 'ill_conditioned' && !doctor(f)).map((f) => f.text);
  const tol = `tolerance ${q.tolerance.rotation_deg}°, ${q.tolerance.translation} ${u}`;
  const three = q.three_sigma ? `; 3σ ${q.three_sigma.rotation_deg.toPrecision(3)}°, ${q.three_sigma.translation.toPrecision(3)} ${u}` : '';
  const alarms = q.findings.filter((f) => f.alarming && !doctor(f)).map((f) => f.text);
  const reasons = alarms.length ? `<ul class="reasons">${alarms.map((r) => `<li>${esc(r)}</li>`).join('')}</ul>` : '';
  const notes = notes_shown.length ? `<p class="notes">${notes_shown.map(esc).join('<br>')}</p>` : '';
  return `<div id="verdict" class="verdict ${q.verdict}"><b>Verdict: ${q.verdict}</b> (${tol}${three})${reasons}${notes}</div>`;
}

/** A warning of its own when the linear solve is ill-conditioned (hec.quality's ill_conditioned). */
// Which criterion the result was refined on: the image fit's RMS, or why an image criterion
// asked for was not used.
function criterion_html(r) {
  const c = r.criterion_choice;
  const choice = c
    ? ` Chosen by auto: frames left out are predicted to ${sig(c.image_px, 3)} px (image) and
      ${sig(c.pose_px, 3)} px (pose), median over ${c.frames} frames.`
    : '';
  const h = r.image && r.image.robot_accuracy && r.image.robot_accuracy.held_out;
  const hand = h
    ? ` Hand corrections ${h.chosen === 'exact' ? 'dropped' : 'kept'}: frames left out are predicted to
      ${sig(h.exact_px, 3)} px with exact hand poses and ${sig(h.corrections_px, 3)} px with corrections
      (exact better in ${h.exact_better} of ${h.frames}, sign test p = ${sig(h.p_value, 2)}).`
    : '';
  if (r.image)
    return `<p id="criterion-line" class="hint">Criterion: image, ${r.image.corners} corners in ${r.image.frames.length} frames,
      RMS ${sig(r.image.rms_px, 3)} px (robust scale ${sig(r.image.robust_scale_px, 3)} px).${hand}${choice}</p>`;
  if (r.criterion_note) return `<p id="criterion-line" class="hint">Criterion: pose; ${esc(r.criterion_note)}.</p>`;
  if (c) return `<p id="criterion-line" class="hint">Criterion: pose.${choice}</p>`;
  return '';
}

function condition_html(r) {
  const f = r.quality?.findings.find((x) => x.code === 'ill_conditioned');
  if (!f) return '';
  return `<div id="condition-warning" class="verdict weak" role="note"><b>Condition number ${sig(r.condition_number, 3)}</b>: ${esc(f.text)}</div>`;
}

/** The axes' spread when hec.quality finds them near-parallel (for marking it on the sphere), or null. */
function parallel_spread(r) {
  const q = r.quality;
  if (!q?.findings.some((f) => f.code === 'parallel_axes')) return null;
  return { principal_camera_axis: q.principal_camera_axis, spread_deg: q.axis_spread_deg };
}

/** The error of the result's X against the session's ground truth (views.truth_X), or ''. */
function truth_html(r, views) {
  const b = views?.truth_X;
  if (!b) return '';
  const a = r[r.hand_T_camera ? 'hand_T_camera' : 'base_T_camera'];
  const nb = Math.hypot(...b.q), dot = Math.abs(a.q.reduce((s, v, i) => s + v * b.q[i], 0)) / (Math.hypot(...a.q) * nb);
  const rot = 2 * Math.acos(Math.min(1, dot)) * 180 / Math.PI, trans = Math.hypot(...a.t.map((v, i) => v - b.t[i]));
  const u = r.length_unit, sigma = r.uncertainty;
  const of_sigma = (e, s) => (s ? ` (${sig(e / s, 2)} σ)` : '');
  return `<tr id="truth-error"><th>error against the ground truth</th><td>${sig(rot)}°${of_sigma(rot, sigma?.rotation_deg)}</td>
      <td>${sig(trans)} ${u}${of_sigma(trans, sigma?.translation)}</td></tr>`;
}

function summary_html(r, views) {
  const xname = r.hand_T_camera ? 'hand_T_camera' : 'base_T_camera';
  const X = r[xname], u = r.length_unit;
  const q = X.q[0] < 0 ? X.q.map((c) => -c) : X.q;
  const R = quat_to_matrix(q), aa = quat_to_axis_angle(q), rpy = matrix_to_rpy(R);
  const M = [...R.map((row, i) => [...row, X.t[i]]), [0, 0, 0, 1]];
  const cells = (vals, d) => vals.map((v) => `<td>${fmt(v, d)}</td>`).join('');
  return `${input_findings_html(r.quality?.findings)}${verdict_html(r.quality, u)}${condition_html(r)}${criterion_html(r)}<div class="summary">
    <div><h4>${xname} (${u})</h4><table>
      <tr><th>quaternion w x y z</th>${cells(q, 9)}</tr>
      <tr><th>axis</th>${cells(aa.axis, 6)}<td></td></tr>
      <tr><th>angle [deg]</th><td>${fmt(aa.angle, 6)}</td></tr>
      <tr><th>roll pitch yaw [deg]</th>${cells(rpy, 4)}<td></td></tr>
      <tr><th>translation [${u}]</th>${cells(X.t, 4)}<td></td></tr>${uncertainty_rows(r.uncertainty, u)}${point_rows(r.point_uncertainty, u)}${truth_html(r, views)}</table></div>
    <div><h4>4x4 matrix</h4><table>${M.map((row) => `<tr>${cells(row, 6)}</tr>`).join('')}</table></div>
    <div><h4>Frames and motions</h4><table>
      <tr><th>frames used</th><td>${r.frames_used}</td></tr>
      <tr><th>rejected (pose spikes)</th><td class="list">${index_list(r.frames_rejected)}</td></tr>
      <tr><th>skipped (no camera pose)</th><td class="list">${index_list(r.frames_skipped)}</td></tr>
      <tr><th>motions total / in range</th><td>${r.motions_total} / ${r.motions_preselected}</td></tr>
      <tr><th>pairs / motions selected</th><td>${r.pairs_selected} / ${r.motions_selected}</td></tr>
      <tr><th>inlier motions</th><td>${r.motions_inlier}</td></tr>
      <tr><th>condition number</th><td>${r.condition_number.toPrecision(5)}</td></tr>
      <tr><th>RMS rotation [deg]</th><td>${sig(r.rotation_rms_deg)}</td></tr>
      <tr><th>RMS translation [${u}]</th><td>${sig(r.translation_rms)}</td></tr></table></div>
  </div>`;
}

// The accuracy at the working points asked for (--point).
function point_rows(points, u) {
  return (points || []).map((p) => `
      <tr class="point-uncertainty"><th>1 sigma at (${p.point.join(', ')}) ${u}</th>${p.sigma_xyz.map((v) => `<td>${sig(v)}</td>`).join('')}<td>radius ${sig(p.sigma)}</td></tr>`).join('');
}

// One-sigma uncertainty of the unknown (present when refinement ran).
function uncertainty_rows(unc, u) {
  if (!unc) return '';
  return `
      <tr class="uncertainty"><th>1 sigma rotation [deg]</th><td>${sig(unc.rotation_deg)}</td></tr>
      <tr class="uncertainty"><th>1 sigma translation [${u}]</th>${unc.translation_xyz.map((v) => `<td>${sig(v)}</td>`).join('')}<td>length ${sig(unc.translation)}</td></tr>`;
}

// The next-pose suggestion as text, and as poses in the 3D view.
function next_pose_html(n) {
  const u = n.length_unit;
  const sigma = (s) => (s ? `${sig(s.rotation_deg)}° / ${sig(s.translation)} ${u}` : 'not known yet');
  const generic = n.basis === 'generic' ? `<p class="hint">Generic first step: ${esc(n.generic_reason)}</p>` : '';
  const fulcrum = n.fulcrum ? `<tr><th>trocar point (${n.fulcrum.source === 'option' ? 'given' : 'found in the session'})</th>
      <td>${n.fulcrum.point.map((v) => v.toFixed(1)).join(', ')} ${u}</td></tr>` : '';
  return `<p class="instruction">${esc(n.instruction)}</p>${generic}<table>
      <tr><th>1σ now</th><td>${sigma(n.current_uncertainty)}</td></tr>
      <tr><th>1σ predicted after it</th><td>${sigma(n.predicted_uncertainty)}</td></tr>
      <tr><th>base_T_hand t</th><td>${n.base_T_hand.t.map((v) => v.toFixed(2)).join(', ')} ${u}</td></tr>
      <tr><th>base_T_hand q (w x y z)</th><td>${n.base_T_hand.q.map((v) => v.toFixed(6)).join(', ')}</td></tr>${fulcrum}</table>`;
}

function show_next_pose(text) {
  const n = JSON.parse(text);
  state.next_pose_text = n.error ? '' : text;
  if (n.error) {
    $('next-pose-body').innerHTML = `<p class="error">${esc(n.error)}</p>`;
    state.next_pose = null;
  } else {
    $('next-pose-body').innerHTML = next_pose_html(n);
    state.next_pose = n;
  }
  if (state.views && state.scene) {
    views3d.set_overlay(next_pose_overlay(state.views, state.scene, state.next_pose));
    views_axes.set_overlay(next_axis_overlay(state.next_pose));
  }
}

// A session with a robot stream: the offset found, with its one sigma, and the correlation curve.
function show_time_offset(views) {
  const t = views.time_offset;
  $('time-offset').hidden = !t;
  if (!t) return;
  const sigma = t.uncertainty === null ? '' : ` ± ${(t.uncertainty * 1e3).toFixed(3)} ms (1σ)`;
  const how = t.estimated
    ? `estimated: ${(t.coarse_seconds * 1e3).toFixed(1)} ms from the angular speeds (rank correlation ${t.correlation_peak.toFixed(3)}), then refined`
    : 'given';
  const uncovered = t.frames_uncovered.length ? `; frames outside the robot stream: ${t.frames_uncovered.join(', ')}` : '';
  $('time-offset-body').innerHTML = `<p id="time-offset-value"><b>${(t.seconds * 1e3).toFixed(3)} ms</b>${sigma}: the image
    stamped t shows the robot at t + offset. ${how}; ${t.robot_stream_poses} robot poses${esc(uncovered)}.</p>`;
  if (t.curve_offsets.length)
    line_plot($('plot-time-offset'), t.curve_offsets.map((d) => d * 1e3), [t.curve_correlation],
      [{ label: 'rank correlation', stroke: '#2563eb' }], { xlabel: 'offset [ms]', ylabel: 'correlation', marker_x: t.seconds * 1e3 });
  else $('plot-time-offset').replaceChildren();
}

/**
 * Shows a result: the summary first, then each view in a task of its own, so that drawing a
 * large session does not hold the page. Returns false when a newer result or a clear came first.
 */
async function show_result(result_text, views) {
  const shown = ++state.shown;
  const current = async () => { await next_task(); return shown === state.shown; };
  const r = JSON.parse(result_text);
  state.views = views;
  state.result_text = result_text;
  // A large text is laid out only when the user opens it (2 MB of text in view holds the page for
  // a quarter of a second).
  $('result-json').textContent = result_text;
  $('result-json-box').open = result_text.length < large_text;
  $('result-json-size').textContent = `(${sig(result_text.length / 1024, 3)} kB)`;
  $('download-json').disabled = false;
  $('store-result').disabled = false;
  $('result-summary').innerHTML = summary_html(r, views);
  bind_fix_buttons($('result-summary'), r.quality?.findings);
  if (!await current()) return false;
  views3d ??= new View3D($('view-3d'));
  if (!await current()) return false;
  const scene = trajectory_scene(views);
  state.scene = scene;
  views3d.set(scene);
  $('view-3d-scale').textContent = `Grid squares: ${sig(scene.grid.step, 3)} ${r.length_unit}.`;
  if (!await current()) return false;
  views_axes ??= new View3D($('view-axes'));
  if (!await current()) return false;
  const spread = parallel_spread(r);
  views_axes.set(axes_scene(views, spread));
  $('axes-why').textContent = axes_why_text(spread, null, null);
  if (!await current()) return false;
  frame_error_plots(r, $('plot-rotation'), $('plot-translation'));
  $('reprojection').hidden = !r.image;
  if (r.image) {
    reprojection_plot(r, $('plot-reprojection'));
    const off = r.image.frames.filter((f) => f.inconsistent).map((f) => f.index);
    $('reprojection-text').textContent = `RMS over all corners ${sig(r.image.rms_px, 3)} px; ` +
      (off.length ? `frames whose corners do not fit: ${off.join(', ')}.` : 'every frame fits within 3 robust scales.');
  }
  singular_value_chart($('plot-singular'), r.singular_values, r.condition_number);
  show_time_offset(views);
  return true;
}

function clear_result() {
  ++state.shown;  // a result still being drawn stops
  state.result_text = '';
  state.views = null;
  state.scene = null;
  state.next_pose = null;
  state.next_pose_text = '';
  $('next-pose-body').innerHTML = '<p class="hint">No suggestion without a result.</p>';
  $('result-json').textContent = '';
  $('result-json-size').textContent = '';
  $('download-json').disabled = true;
  $('store-result').disabled = true;
  // No stale views of an earlier session next to an error.
  const empty = { lines: [], points: [], triads: [] };
  views3d?.set(empty);
  views_axes?.set({ ...empty, unit_sphere: true });
  $('view-3d-scale').textContent = '';
  $('axes-why').textContent = '';
  for (const id of ['plot-rotation', 'plot-translation', 'plot-singular', 'plot-time-offset', 'plot-reprojection'])
    $(id).replaceChildren();
  $('reprojection').hidden = true;
  $('time-offset').hidden = true;
}

/** The spread of a failed session's axes when it explains the failure (near-parallel), or null. */
function failure_spread(out) {
  const s = out.views?.axes_spread;
  return s?.near_parallel && out.failure === 'degenerate' ? s : null;
}
function failure_counts(out) {
  const [min_deg, max_deg] = out.views.angle_range_deg;
  return { in_range: out.views.motions_in_range, total: out.views.motions_total, min_deg, max_deg };
}

async function run_review() {
  if (state.session_text === null) return;
  const options = read_options();
  if (options.error) {
    // The previous result stays: it is still the result of the valid options.
    show_error(options.error);
    set_progress('options not valid', 0);
    return;
  }
  review_solver.cancel();
  show_error('');
  set_progress('starting', 0, true);
  save_url_state();
  const t0 = performance.now();
  const text = await review_solver.run(
    { type: 'analyse', session: state.session_text, options },
    (p) => set_progress(p.stage, p.fraction, true));
  if (text === null) return;  // cancelled by a newer run
  const out = JSON.parse(text);
  if (out.error) {
    clear_result();
    set_progress('failed', 0);
    // A misread session that cannot be solved: the likely cause first, with its fix.
    const misread = (out.findings || []).some((f) => f.alarming && f.fix);
    $('result-summary').innerHTML = `${input_findings_html(out.findings)}<p class="hint">No result.</p>`;
    bind_fix_buttons($('result-summary'), out.findings);
    // As the CLI prints it: session errors name the file.
    show_error(out.kind === 'session' ? `${state.session_name}: ${out.error}` : option_error_text(out.error));
    if (misread) return;  // no advice on motions that are not the robot's
    // Data that cannot be calibrated still shows its motions' axes (they show why) and gets
    // advice on what to record.
    if (out.kind === 'calibration' && out.views?.motions?.length) {
      views_axes ??= new View3D($('view-axes'));
      const spread = failure_spread(out);
      views_axes.set(axes_scene(out.views, spread));
      $('axes-why').textContent = axes_why_text(spread, out.failure, failure_counts(out));
    }
    if (out.kind === 'calibration') {
      const next = await review_solver.run({ type: 'next_pose', session: state.session_text, options });
      if (next !== null && !JSON.parse(next).error) $('next-pose-body').innerHTML = next_pose_html(JSON.parse(next));
    }
    return;
  }
  set_progress(`done in ${((performance.now() - t0) / 1000).toFixed(2)} s`, 1);
  if (!await show_result(out.result, out.views)) return;  // a newer run took over
  $('next-pose-body').innerHTML = '<p class="hint">computing the next pose…</p>';
  const next = await review_solver.run({ type: 'next_pose', session: state.session_text, options });
  if (next === null) return;  // cancelled by a newer run
  show_next_pose(next);
}

// ---- the check of a stored calibration against the session (hec check) ----------------------
function check_html(c) {
  const u = c.length_unit, x = c.setup === 'eye-in-hand' ? 'hand_T_camera' : 'base_T_camera';
  const change = c.change ? `<tr><th>change of ${x}</th><td>${sig(c.change.rotation_deg, 3)}° (1σ ${sig(c.change.rotation_sigma_deg)})</td>
      <td>${sig(c.change.translation, 3)} ${u} (1σ ${sig(c.change.translation_sigma)})</td></tr>` : '';
  const points = (c.point_uncertainty || []).map((p) => `<tr><th>at (${p.point.join(', ')}) ${u}</th>
      <td>stored 1σ ${sig(p.sigma)} ${u}</td><td>${p.change === null ? '' : `moved ${sig(p.change)} ${u} (1σ ${sig(p.change_sigma)})`}</td></tr>`).join('');
  const dof = Array.isArray(c.degrees_of_freedom) ? `F(${c.degrees_of_freedom.join(', ')})` : `chi-square(${c.degrees_of_freedom})`;
  return `<div id="check-verdict" class="verdict ${c.consistent ? 'good' : 'weak'}"><b>${esc(c.sentence)}</b></div>
    <table><tr><th>test</th><td>${c.test}: ${dof} = ${sig(c.statistic, 3)}</td><td>p = ${sig(c.p_value, 2)} (alpha ${c.alpha})</td></tr>
      ${change}${points}
      <tr><th>frames used</th><td>${c.frames_used}</td><td>rejected as spikes: ${index_list(c.frames_rejected)}</td></tr></table>
    ${c.stored_derived ? `<p class="hint">An older stored result: ${esc(c.stored_derived)}.</p>` : ''}`;
}

async function run_check() {
  check_solver.cancel();
  if (state.stored_text === null || state.session_text === null) { $('check').hidden = true; return; }
  const point = $('opt-point').value.trim();
  $('check').hidden = false;
  $('check-body').innerHTML = '<p class="hint">checking…</p>';
  const text = await check_solver.run({ type: 'check', stored: state.stored_text, session: state.session_text,
    options: point ? { point } : {} });
  if (text === null) return;  // a newer check took over
  const c = JSON.parse(text);
  $('check-body').innerHTML = c.error
    ? `<p id="check-error" class="error">${esc(c.error.startsWith('stored result') ? `${state.stored_name}: ${c.error}` : c.error)}</p>`
    : check_html(c);
}

function set_stored(text, name) {
  state.stored_text = text;
  state.stored_name = name;
  $('stored-name').textContent = `Stored: ${name}`;
  run_check();
}

function open_session(text, name) {
  state.session_text = text;
  state.session_name = name;
  $('session-name').textContent = name;
  $('download-session').hidden = !name.endsWith('-fixed.json');
  // Nothing of the previous session stays on screen while this one is analysed.
  clear_result();
  $('result-summary').innerHTML = `<p class="hint">Analysing ${esc(name)}…</p>`;
  run_review();
  run_check();
}

/** A file that is not a session: the message, and no result of an earlier one. */
function refuse_file(name, why) {
  review_solver.cancel();
  state.session_text = null;
  state.session_name = name;
  $('session-name').textContent = name;
  clear_result();
  $('result-summary').innerHTML = '<p class="hint">No result.</p>';
  set_progress('failed', 0);
  show_error(`${name}: ${why}`);
}

async function open_example(value) {
  if (!value) return;
  $('session-file').value = '';  // the file input no longer names what is shown
  if (value.startsWith('sim:')) {
    const presets = {
      alf1: { preset: 'alf1', seed: 1 },
      alf2: { preset: 'alf2', seed: 2 },
      large: { mode: 'endoscope', frames: 1000, seed: 3, spike_fraction: 0.05 },
    };
    set_progress('simulating', 0);
    const text = await review_solver.run({ type: 'simulate', simulation: presets[value.slice(4)] });
    if (text === null) return;
    const parsed = JSON.parse(text);
    if (parsed.error) { show_error(parsed.error); return; }
    open_session(text, `simulated-${value.slice(4)}.json`);
  } else {
    try {
      const response = await fetch(value);
      if (!response.ok) throw new Error(`HTTP ${response.status}`);
      open_session(await response.text(), value.split('/').pop());
    } catch (e) {
      show_error(`${value}: cannot load the example (${e.message})`);
    }
  }
}

// Larger files are refused before reading (a session of 100000 frames is about 40 MB).
const max_session_bytes = 512 * 1024 * 1024;

/** The text of `bytes`, or why they cannot be a session file (JSON text): {text} or {why}. */
function session_text_of(bytes) {
  const starts = (...sig_bytes) => sig_bytes.every((b, i) => bytes[i] === b);
  if (starts(0x89, 0x50, 0x4e, 0x47)) return { why: 'a PNG image, not a session file (JSON text)' };
  if (starts(0xff, 0xd8, 0xff)) return { why: 'a JPEG image, not a session file (JSON text)' };
  if (starts(0x50, 0x4b, 0x03, 0x04)) return { why: 'a ZIP archive, not a session file (JSON text)' };
  const nul = bytes.subarray(0, 1 << 20).indexOf(0);
  if (nul >= 0) return { why: `binary data (a zero byte at offset ${nul}), not a session file (JSON text)` };
  try {
    return { text: new TextDecoder('utf-8', { fatal: true }).decode(bytes) };
  } catch {
    return { why: 'not UTF-8 text, so not a session file (JSON text)' };
  }
}

function read_file(file) {
  $('example').value = '';  // the example list no longer names what is shown
  if (file.size > max_session_bytes) {
    refuse_file(file.name, `${Math.round(file.size / 2 ** 20)} MB is more than the viewer reads (${max_session_bytes / 2 ** 20} MB); calibrate it with the hec tool`);
    return;
  }
  const reader = new FileReader();
  reader.onload = () => {
    const { text, why } = session_text_of(new Uint8Array(reader.result));
    if (why) refuse_file(file.name, why);
    else open_session(text, file.name);
  };
  reader.onerror = () => refuse_file(file.name, `cannot read the file (${reader.error?.message || 'unknown error'})`);
  reader.readAsArrayBuffer(file);
}

$('session-file').addEventListener('change', (e) => { if (e.target.files[0]) read_file(e.target.files[0]); });
$('stored-file').addEventListener('change', (e) => {
  const file = e.target.files[0];
  if (!file) return;
  const reader = new FileReader();
  reader.onload = () => set_stored(String(reader.result), file.name);
  reader.readAsText(file);
});
$('store-result').addEventListener('click', () => {
  if (state.result_text) set_stored(state.result_text, `the result of ${state.session_name}`);
});
$('opt-point').addEventListener('change', run_check);
const drop = $('drop-zone');
drop.addEventListener('dragover', (e) => { e.preventDefault(); drop.classList.add('over'); });
drop.addEventListener('dragleave', () => drop.classList.remove('over'));
drop.addEventListener('drop', (e) => {
  e.preventDefault();
  drop.classList.remove('over');
  if (e.dataTransfer.files[0]) read_file(e.dataTransfer.files[0]);
});
$('example').addEventListener('change', (e) => { open_example(e.target.value); save_url_state(); });
for (const el of $('options').querySelectorAll('input, select')) el.addEventListener('change', run_review);
$('download-session').addEventListener('click', () => {
  download_blob(new Blob([state.session_text], { type: 'application/json' }), state.session_name);
});
$('download-json').addEventListener('click', () => {
  download_blob(new Blob([state.result_text], { type: 'application/json' }),
    state.session_name.replace(/\.json$/i, '') + '.result.json');
});

$('cancel').addEventListener('click', () => {
  review_solver.cancel();
  clear_result();
  $('result-summary').innerHTML = '<p class="hint">Cancelled: no result.</p>';
  set_progress('cancelled', 0);
});

// ---- plots as images ------------------------------------------------------------------------
function download(href, name) {
  const a = document.createElement('a');
  a.href = href;
  a.download = name;
  a.click();
}
function download_blob(blob, name) {
  const url = URL.createObjectURL(blob);
  download(url, name);
  setTimeout(() => URL.revokeObjectURL(url), 1000);
}
for (const button of document.querySelectorAll('button.export')) {
  button.addEventListener('click', () => {
    const el = $(button.dataset.plot), base = (state.session_name || 'hec').replace(/\.json$/i, '');
    const svg = el.querySelector('svg'), canvas = el.querySelector('canvas');
    if (svg) {
      const text = new XMLSerializer().serializeToString(svg);
      download_blob(new Blob([text], { type: 'image/svg+xml' }), `${base}-${button.dataset.plot}.svg`);
    } else if (canvas) {
      download(canvas.toDataURL('image/png'), `${base}-${button.dataset.plot}.png`);
    }
  });
}

// ---- the page's state in its address (#key=value&...): shared links reopen the same view ------
const url_fields = { method: 'opt-method', crit: 'opt-criterion', min: 'opt-min-angle', max: 'opt-max-angle', pf: 'opt-pair-fraction',
  pc: 'opt-pair-count', rr: 'opt-ransac-rot', rt: 'opt-ransac-trans', cone: 'cone-angle', noise: 'noise', frames: 'demo-frames' };

function save_url_state() {
  const q = new URLSearchParams();
  const active = document.querySelector('.tab.active').dataset.tab;
  if (active !== 'review') q.set('tab', active);
  if ($('example').value) q.set('example', $('example').value);
  for (const [key, id] of Object.entries(url_fields)) if ($(id).value !== $(id).defaultValue) q.set(key, $(id).value);
  if (!$('opt-refine').checked) q.set('refine', '0');
  if ($('opt-refine-intrinsics').checked) q.set('intrinsics', '1');
  const demo_method = document.querySelector('input[name=demo-method]:checked').value;
  if (demo_method !== 'best-pairs') q.set('demo_method', demo_method);
  history.replaceState(null, '', q.size ? `#${q}` : location.pathname + location.search);
}

function load_url_state() {
  const q = new URLSearchParams(location.hash.slice(1));
  for (const [key, id] of Object.entries(url_fields)) if (q.has(key)) $(id).value = q.get(key);
  if (q.get('refine') === '0') $('opt-refine').checked = false;
  if (q.get('intrinsics') === '1') $('opt-refine-intrinsics').checked = true;
  const dm = document.querySelector(`input[name=demo-method][value="${q.get('demo_method')}"]`);
  if (dm) dm.checked = true;
  $('cone-angle-value').textContent = $('cone-angle').value;
  $('noise-value').textContent = $('noise').value;
  const example = q.get('example');
  if (example && [...$('example').options].some((o) => o.value === example)) {
    $('example').value = example;
    open_example(example);
  }
  if (q.get('tab') === 'demo') $('tab-demo').click();
}
for (const id of ['cone-angle', 'noise', 'demo-frames']) $(id).addEventListener('change', save_url_state);
for (const el of document.querySelectorAll('input[name=demo-method]')) el.addEventListener('change', save_url_state);

// ---- tabs ---------------------------------------------------------------------------------
for (const tab of document.querySelectorAll('.tab')) {
  tab.addEventListener('click', () => {
    for (const t of document.querySelectorAll('.tab')) {
      t.classList.toggle('active', t === tab);
      t.setAttribute('aria-selected', String(t === tab));
      t.tabIndex = t === tab ? 0 : -1;
    }
    for (const p of document.querySelectorAll('.panel')) p.classList.toggle('active', p.id === tab.dataset.tab);
    if (tab.dataset.tab === 'demo') start_demo();
    save_url_state();
  });
}

// ---- teaching demo: axis parallelism ------------------------------------------------------
// Dense near 0 degrees, where the condition number rises steeply (it is finite down to a
// fraction of a degree and infinite at 0).
const sweep_angles = [0, 0.25, 0.5, 1, 1.5, 2, 3, 4, 5, 7.5, 10, 15, 20, 30, 45, 60, 90];
const sweep_methods = [['best-pairs', 'best pairs', colours.camera], ['temporal', 'temporal order', colours.pre]];
let demo_axes = null, sweep = [], demo_started = false, current_timer = null;

function demo_settings() {
  const noise = Number($('noise').value);
  const method = document.querySelector('input[name=demo-method]:checked').value;
  const frames = Math.min(200, Math.max(6, Math.round(Number($('demo-frames').value) || 30)));
  return {
    simulation: {
      mode: 'cone', frames, seed: 7,
      camera_rotation_noise_deg: 0.03 * noise, camera_translation_noise: 0.1 * noise,
      robot_rotation_noise_deg: 0.02 * noise, robot_translation_noise: 0.1 * noise,
    },
    options: { method, min_angle_deg: 1, max_angle_deg: 179 },
  };
}

/**
 * One quantity of the sweep against the cone angle, a series per method, failures as points on
 * the plot's top edge (a log plot has no place for "no solution").
 */
function sweep_plot(el, pts, value, ylabel, extra = []) {
  const x = pts.map((p) => p.cone_half_angle_deg);
  const ys = sweep_methods.map(([m]) => pts.map((p) => value(p.methods[m]) ?? null));
  const finite = [...ys, ...extra.map((e) => pts.map(e.value))].flat().filter((v) => v !== null && v > 0);
  const top = finite.length ? Math.max(...finite) * 3 : 1;
  const series = sweep_methods.map(([, label, stroke]) => ({ label, stroke, show_points: true }));
  for (const e of extra) { ys.push(pts.map(e.value)); series.push(e.series); }
  for (const [m, label, stroke] of sweep_methods) {
    ys.push(pts.map((p) => (p.methods[m].failed ? top : null)));
    series.push({ label: `no solution (${label})`, stroke, points_only: true });
  }
  line_plot(el, x, ys, series, { xlabel: 'cone half-angle [deg]', ylabel, log: true, marker_x: Number($('cone-angle').value) });
}

function draw_sweep() {
  const pts = [...sweep].sort((a, b) => a.cone_half_angle_deg - b.cone_half_angle_deg);
  sweep_plot($('demo-plot-condition'), pts, (r) => r.condition_number, 'condition number σ1/σ6');
  const sigma = (key) => ({ value: (p) => p.methods['best-pairs'][key] ?? null,
    series: { label: 'reported 1σ (best pairs)', stroke: '#64748b', dash: [5, 4] } });
  sweep_plot($('demo-plot-rotation'), pts, (r) => r.rotation_error_deg, 'rotation error [deg]', [sigma('rotation_sigma_deg')]);
  sweep_plot($('demo-plot-translation'), pts, (r) => r.translation_error, 'translation error [mm]', [sigma('translation_sigma')]);
}

async function run_sweep() {
  demo_solver.cancel();
  sweep = [];
  const { simulation, options } = demo_settings();
  $('demo-frame-count').textContent = simulation.frames;
  $('demo-motion-count').textContent = simulation.frames * (simulation.frames - 1) / 2;
  $('demo-status').textContent = 'sweeping the cone angle…';
  const done = await demo_solver.run(
    { type: 'demo', angles: sweep_angles, methods: sweep_methods.map(([m]) => m), simulation, options }, (p) => {
      sweep.push(JSON.parse(p.point));
      $('demo-status').textContent = `sweep ${Math.round(p.fraction * 100)} %`;
      draw_sweep();
    });
  if (done === null) return;
  $('demo-status').textContent = 'sweep done';
  for (const [m, label] of sweep_methods) {
    const failed = sweep.filter((p) => p.methods[m].failed).map((p) => `${p.cone_half_angle_deg}°`);
    if (failed.length) $('demo-status').textContent += `; ${label}: no solution at ${failed.join(', ')} (axes parallel: cannot calibrate)`;
  }
}

async function run_current() {
  const { simulation, options } = demo_settings();
  simulation.cone_half_angle_deg = Number($('cone-angle').value);
  current_solver.cancel();
  const session = await current_solver.run({ type: 'simulate', simulation });
  if (session === null) return;
  const analysed = await current_solver.run({ type: 'analyse', session, options });
  if (analysed === null) return;
  const out = JSON.parse(analysed);
  demo_axes ??= new View3D($('demo-axes'));
  if (out.error) {
    // The axes still show why: near-parallel, marked in purple.
    const spread = failure_spread(out);
    $('demo-current').innerHTML = `<p class="error">${esc(out.error)}</p><p class="hint">${esc(axes_why_text(spread, out.failure, null))}</p>`;
    demo_axes.set(out.views?.motions ? axes_scene(out.views, spread) : { lines: [], points: [], triads: [], unit_sphere: true });
    return;
  }
  const r = JSON.parse(out.result), truth = JSON.parse(session).ground_truth.hand_T_camera;
  demo_axes.set(axes_scene(out.views));
  const aa = quat_to_axis_angle(r.hand_T_camera.q);
  const ta = quat_to_axis_angle(truth.q);
  $('demo-current').innerHTML = `<table>
    <tr><td>cone half-angle</td><td>${simulation.cone_half_angle_deg}°</td></tr>
    <tr><td>condition number</td><td>${r.condition_number.toPrecision(4)}</td></tr>
    <tr><td>rotation angle (est. / true)</td><td>${aa.angle.toFixed(3)}° / ${ta.angle.toFixed(3)}°</td></tr>
    <tr><td>translation error [mm]</td><td>${Math.hypot(...r.hand_T_camera.t.map((v, i) => v - truth.t[i])).toFixed(3)}</td></tr>
    <tr><td>motions selected / inliers</td><td>${r.motions_selected} / ${r.motions_inlier}</td></tr></table>`;
}

function start_demo() {
  if (demo_started) return;
  demo_started = true;
  run_sweep();
  run_current();
}

$('cone-angle').addEventListener('input', () => {
  $('cone-angle-value').textContent = $('cone-angle').value;
  if (sweep.length) draw_sweep();
  clearTimeout(current_timer);
  current_timer = setTimeout(run_current, 120);
});
$('noise').addEventListener('input', () => { $('noise-value').textContent = $('noise').value; });
for (const el of [$('noise'), $('demo-frames'), ...document.querySelectorAll('input[name=demo-method]')]) {
  el.addEventListener('change', () => { run_sweep(); run_current(); });
}

// The 3D views' WebGL set-up takes 0.1-0.2 s without a GPU: done while the page waits for a
// file, one view per task, instead of while a result is drawn.
setTimeout(() => {
  views3d ??= new View3D($('view-3d'));
  setTimeout(() => { views_axes ??= new View3D($('view-axes')); }, 0);
}, 0);

// Test hook: the page state for automated checks.
window.hec_viewer = { state, open_session, set_stored, run_check, demo_sweep: () => sweep, views: () => ({ trajectory: views3d, axes: views_axes, demo: demo_axes }) };
load_url_state();
