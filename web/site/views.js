// Views of a calibration: 3D scenes (three.js, with a plain canvas fallback when WebGL is not
// available), per-frame plots (uPlot) and the singular-value chart (SVG).
import * as THREE from 'three';
import { OrbitControls } from './vendor/OrbitControls.js';
import uPlot from 'uplot';

// Markers on white: every colour at least 3:1 contrast (the grey of motions outside the angle range too).
export const colours = { hand: '#6b7280', camera: '#2563eb', pre: '#d97706', sel: '#dc2626', inl: '#16a34a', out: '#64748b', next: '#f97316',
  why: '#7c3aed' };

// ---- rotation display helpers (formatting of the solver's quaternion, no solving here) ----
/** Rotation matrix of a unit quaternion [w, x, y, z] (Hamilton), row-major 3x3. */
export function quat_to_matrix([w, x, y, z]) {
  return [[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
          [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
          [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]];
}
/** Axis and angle (degrees, in [0, 180]) of a unit quaternion. */
export function quat_to_axis_angle(q) {
  let [w, x, y, z] = q;
  if (w < 0) [w, x, y, z] = [-w, -x, -y, -z];
  const s = Math.hypot(x, y, z);
  const angle = 2 * Math.atan2(s, w) * 180 / Math.PI;
  return s < 1e-15 ? { axis: [1, 0, 0], angle: 0 } : { axis: [x / s, y / s, z / s], angle };
}
/** Roll, pitch, yaw in degrees with R = Rz(yaw) Ry(pitch) Rx(roll) (as hec::Quat::from_euler_rpy). */
export function matrix_to_rpy(R) {
  const d = 180 / Math.PI;
  const pitch = Math.asin(Math.max(-1, Math.min(1, -R[2][0])));
  return [Math.atan2(R[2][1], R[2][2]) * d, pitch * d, Math.atan2(R[1][0], R[0][0]) * d];
}

// ---- 3D scenes ------------------------------------------------------------------------------
// A scene is {lines: [{points: [[x,y,z]...], colour}], points: [{p: [x,y,z], colour}],
//             triads: [{pose: {q, t}, size}], unit_sphere: bool}.

function webgl_available() {
  try {
    const c = document.createElement('canvas');
    return !!(c.getContext('webgl2') || c.getContext('webgl'));
  } catch { return false; }
}
const use_webgl = webgl_available();

function scene_bounds(scene) {
  // The unit sphere with its reference axes (1.3 long) is framed as a whole.
  if (scene.unit_sphere) return { centre: [0, 0, 0], radius: 1.3, unit_sphere: true };
  const all = [];
  for (const l of scene.lines) all.push(...l.points);
  for (const p of scene.points) all.push(p.p);
  for (const t of scene.triads) if (!t.outside_bounds) all.push(t.pose.t);
  if (!all.length) return { centre: [0, 0, 0], radius: 1 };
  const lo = [0, 1, 2].map((k) => Math.min(...all.map((p) => p[k])));
  const hi = [0, 1, 2].map((k) => Math.max(...all.map((p) => p[k])));
  const centre = lo.map((v, k) => (v + hi[k]) / 2);
  const radius = Math.max(1e-9, Math.hypot(hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]) / 2);
  return { centre, radius };
}

function triad_lines(pose, size) {
  const R = quat_to_matrix(pose.q), t = pose.t;
  return [0, 1, 2].map((k) => ({
    points: [t, [t[0] + R[0][k] * size, t[1] + R[1][k] * size, t[2] + R[2][k] * size]],
    colour: ['#dc2626', '#16a34a', '#2563eb'][k], width: 3,
  }));
}

/** Lines of a scene part with its triads drawn as lines. */
function part_lines(part) {
  const lines = [...(part.lines || [])];
  for (const t of part.triads || []) lines.push(...triad_lines(t.pose, t.size));
  return lines;
}

/**
 * A 3D view in `container`; call .set(scene) to show data and .set_overlay(part) to lay lines
 * and points over it (the next pose) without rebuilding the scene. The camera frames the scene's
 * bounds in the view's shape, again on resize, until the user turns or zooms; a double click
 * frames it again.
 */
export class View3D {
  constructor(container) {
    this.container = container;
    this.scene_data = null;
    this.overlay_data = { lines: [], points: [], triads: [] };
    this.overlay_lines = [];
    this.user_moved = false;
    if (use_webgl) this.init_three(); else this.init_canvas();
    container.addEventListener('dblclick', () => { this.user_moved = false; this.fit(); this.render(); });
    new ResizeObserver(() => this.resize()).observe(container);
  }
  init_three() {
    this.renderer = new THREE.WebGLRenderer({ antialias: true, preserveDrawingBuffer: true });
    this.renderer.setPixelRatio(window.devicePixelRatio);
    this.renderer.setClearColor(0xffffff);
    this.container.appendChild(this.renderer.domElement);
    this.scene = new THREE.Scene();
    this.camera = new THREE.PerspectiveCamera(45, 1, 0.001, 1e7);
    this.controls = new OrbitControls(this.camera, this.renderer.domElement);
    this.controls.addEventListener('change', () => this.render());
    this.controls.addEventListener('start', () => { this.user_moved = true; });
    this.group = new THREE.Group();
    this.overlay = new THREE.Group();
    this.scene.add(this.group, this.overlay);
    this.resize();
  }
  init_canvas() {
    this.canvas = document.createElement('canvas');
    this.container.appendChild(this.canvas);
    this.yaw = 0.6; this.pitch = 0.4;
    let drag = null;
    this.canvas.addEventListener('pointerdown', (e) => { drag = [e.clientX, e.clientY]; this.user_moved = true; });
    window.addEventListener('pointerup', () => { drag = null; });
    this.canvas.addEventListener('pointermove', (e) => {
      if (!drag) return;
      this.yaw += (e.clientX - drag[0]) * 0.01; this.pitch += (e.clientY - drag[1]) * 0.01;
      drag = [e.clientX, e.clientY];
      this.render();
    });
    this.resize();
  }
  resize() {
    const w = Math.max(50, this.container.clientWidth), h = Math.max(50, this.container.clientHeight);
    if (this.renderer) {
      this.renderer.setSize(w, h);
      this.camera.aspect = w / h;
      if (!this.user_moved) this.fit();
      this.camera.updateProjectionMatrix();
    } else {
      this.canvas.width = w * devicePixelRatio; this.canvas.height = h * devicePixelRatio;
      this.canvas.style.width = `${w}px`; this.canvas.style.height = `${h}px`;
    }
    this.render();
  }
  set(scene) {
    this.scene_data = scene;
    this.lines = part_lines(scene);
    this.bounds = scene_bounds(scene);
    this.user_moved = false;
    if (this.renderer) {
      build_group(this.group, scene, this.lines, this.bounds);
      this.fit();
    }
    this.set_overlay({});  // an overlay belongs to the scene it was laid on
  }
  /** Lines, points and triads over the scene, in its bounds (replacing the earlier overlay). */
  set_overlay(part) {
    this.overlay_data = { lines: [], points: [], triads: [], ...part };
    this.overlay_lines = part_lines(this.overlay_data);
    if (this.renderer && this.bounds) build_group(this.overlay, this.overlay_data, this.overlay_lines, this.bounds);
    this.render();
  }
  /**
   * The camera at a fixed viewing direction, far enough for the scene's bounding sphere to fit
   * the narrower of the two fields of view (a phone's tall view is narrow across).
   */
  fit() {
    if (!this.renderer || !this.bounds) return;
    const { centre, radius } = this.bounds;
    const vfov = this.camera.fov * Math.PI / 180, hfov = 2 * Math.atan(Math.tan(vfov / 2) * this.camera.aspect);
    const distance = 1.08 * radius / Math.sin(Math.min(vfov, hfov) / 2);
    const d = [1.6, -1.9, 1.3], n = Math.hypot(...d);
    this.controls.target.set(...centre);
    this.camera.position.set(...centre.map((c, k) => c + distance * d[k] / n));
    this.camera.up.set(0, 0, 1);
    this.camera.near = distance / 100; this.camera.far = distance * 100;
    this.camera.updateProjectionMatrix();
    this.controls.update();
  }
  /**
   * The largest |x| and |y| of the scene's points and lines in normalised view coordinates
   * (-1..1 is inside the view): how well the scene is framed.
   */
  extent() {
    const framed = { ...this.scene_data, triads: this.scene_data.triads.filter((t) => !t.outside_bounds) };
    const pts = [...part_lines(framed), ...this.overlay_lines].flatMap((l) => l.points)
      .concat([...framed.points, ...this.overlay_data.points].map((p) => p.p));
    let x = 0, y = 0;
    for (const p of pts) {
      let u, v;
      if (this.renderer) {
        const q = new THREE.Vector3(...p).project(this.camera);
        [u, v] = [q.x, q.y];
      } else {
        const [a, b] = this.project_canvas(p);
        [u, v] = [2 * a / this.canvas.width - 1, 1 - 2 * b / this.canvas.height];
      }
      x = Math.max(x, Math.abs(u)); y = Math.max(y, Math.abs(v));
    }
    return { x, y };
  }
  project_canvas(p) {
    const W = this.canvas.width, H = this.canvas.height, { centre, radius } = this.bounds;
    const cy = Math.cos(this.yaw), sy = Math.sin(this.yaw), cp = Math.cos(this.pitch), sp = Math.sin(this.pitch);
    const k = Math.min(W, H) / (2.4 * radius);
    const x = p[0] - centre[0], y = p[1] - centre[1], z = p[2] - centre[2];
    const u = cy * x - sy * y, v = sy * x + cy * y;
    return [W / 2 + k * u, H / 2 - k * (cp * z - sp * v)];
  }
  render() {
    if (this.renderer) { this.renderer.render(this.scene, this.camera); return; }
    const ctx = this.canvas.getContext('2d');
    const W = this.canvas.width, H = this.canvas.height;
    ctx.fillStyle = '#fff'; ctx.fillRect(0, 0, W, H);
    if (!this.scene_data) return;
    const k = Math.min(W, H) / (2.4 * this.bounds.radius);
    if (this.scene_data.unit_sphere) {
      ctx.strokeStyle = '#cbd5e1'; ctx.beginPath(); ctx.arc(W / 2, H / 2, k, 0, 2 * Math.PI); ctx.stroke();
    }
    for (const l of [...this.lines, ...this.overlay_lines]) {
      ctx.strokeStyle = l.colour; ctx.lineWidth = (l.width || 1) * devicePixelRatio; ctx.beginPath();
      l.points.forEach((p, i) => { const [a, b] = this.project_canvas(p); if (i) ctx.lineTo(a, b); else ctx.moveTo(a, b); });
      ctx.stroke();
    }
    for (const p of [...this.scene_data.points, ...this.overlay_data.points]) {
      const [a, b] = this.project_canvas(p.p);
      ctx.fillStyle = p.colour; ctx.fillRect(a - 2, b - 2, 4, 4);
    }
  }
}

/** Fills a three.js group with a scene part: its lines, its points, a grid and the unit sphere. */
function build_group(group, part, lines, bounds) {
  for (const c of [...group.children]) {
    group.remove(c);
    c.geometry?.dispose();
    c.material?.dispose();
  }
  for (const l of lines) {
    const g = new THREE.BufferGeometry().setFromPoints(l.points.map((p) => new THREE.Vector3(...p)));
    group.add(new THREE.Line(g, new THREE.LineBasicMaterial({ color: l.colour })));
  }
  const points = part.points || [];
  if (points.length) {
    const pos = new Float32Array(points.length * 3), col = new Float32Array(points.length * 3);
    const c = new THREE.Color();
    points.forEach((p, i) => { pos.set(p.p, 3 * i); c.set(p.colour); col.set([c.r, c.g, c.b], 3 * i); });
    const g = new THREE.BufferGeometry();
    g.setAttribute('position', new THREE.BufferAttribute(pos, 3));
    g.setAttribute('color', new THREE.BufferAttribute(col, 3));
    const size = bounds.unit_sphere ? 0.08 : bounds.radius * 0.025;
    group.add(new THREE.Points(g, new THREE.PointsMaterial({ size, vertexColors: true })));
  }
  if (part.grid) {
    // A grid of part.grid.step in the plane z = const below the scene, for scale.
    const { step, centre, z } = part.grid, n = 10;
    const grid = new THREE.GridHelper(step * n, n, 0x94a3b8, 0xd5d9e2);
    grid.rotation.x = Math.PI / 2;
    grid.position.set(centre[0], centre[1], z);
    group.add(grid);
  }
  if (part.unit_sphere) {
    group.add(new THREE.Mesh(new THREE.SphereGeometry(1, 24, 16),
      new THREE.MeshBasicMaterial({ color: 0x94a3b8, wireframe: true, transparent: true, opacity: 0.25 })));
  }
}

function compose(a, b) {
  const Ra = quat_to_matrix(a.q), Rb = quat_to_matrix(b.q);
  const R = Ra.map((row) => [0, 1, 2].map((j) => row[0] * Rb[0][j] + row[1] * Rb[1][j] + row[2] * Rb[2][j]));
  const t = [0, 1, 2].map((i) => Ra[i][0] * b.t[0] + Ra[i][1] * b.t[1] + Ra[i][2] * b.t[2] + a.t[i]);
  return { R, t };
}

/** Scene of the hand and camera (or target) trajectories with the calibrated frame and a grid. */
export function trajectory_scene(views) {
  const hand = views.base_T_hand.map((p) => p.t);
  const moving = (views.base_T_camera || views.base_T_target).map((p) => p.t);
  const bounds = scene_bounds({ lines: [{ points: hand }, { points: moving }], points: [], triads: [] });
  const size = bounds.radius * 0.15;
  // The robot base (may lie far from the path: not used for framing the view), the calibrated
  // camera frame along the path (eye-in-hand) or the fixed camera (eye-to-hand).
  const triads = [{ pose: { q: [1, 0, 0, 0], t: [0, 0, 0] }, size: size * 2, outside_bounds: true }];
  const cams = views.base_T_camera || [];
  const step = Math.max(1, Math.ceil(cams.length / 12));
  for (let i = 0; i < cams.length; i += step) triads.push({ pose: cams[i], size });
  if (views.setup === 'eye-to-hand') triads.push({ pose: views.X, size: size * 2 });
  const lines = [{ points: hand, colour: colours.hand }, { points: moving, colour: colours.camera }];
  const points = [...hand.map((p) => ({ p, colour: colours.hand })), ...moving.map((p) => ({ p, colour: colours.camera }))];
  // Scale: a grid of a round step (1, 2 or 5 times a power of ten) about a fifth of the scene.
  const raw = bounds.radius / 2.5, p10 = 10 ** Math.floor(Math.log10(raw));
  const grid_step = [1, 2, 5, 10].map((k) => k * p10).find((v) => v >= raw);
  const z = [...hand, ...moving].reduce((m, p) => Math.min(m, p[2]), Infinity);
  return { lines, points, triads, grid: { step: grid_step, centre: bounds.centre, z }, size };
}

/** The next pose to record (`next`, hec next-pose's JSON) over a trajectory scene, in orange:
 * the hand there, the camera (or target) there, and the way from the current hand pose. */
export function next_pose_overlay(views, scene, next) {
  if (!next?.base_T_hand) return { lines: [], points: [], triads: [] };
  const hand = views.base_T_hand.map((p) => p.t), size = scene.size;
  const h = next.base_T_hand;
  const other = compose(h, views.setup === 'eye-in-hand' ? views.X : views.Y);
  return {
    triads: [{ pose: h, size: size * 1.5 }],
    lines: [
      { points: [hand[hand.length - 1], h.t], colour: colours.next, width: 2 },
      { points: [h.t, other.t], colour: colours.next, width: 2 },
      // The camera's (or target's) z axis at the next pose.
      { points: [other.t, other.t.map((v, i) => v + other.R[i][2] * size)], colour: colours.next, width: 3 },
    ],
    points: [{ p: h.t, colour: colours.next }, { p: other.t, colour: colours.next }],
  };
}

/** Motion status bits (bindings.cpp): 1 pre-selected, 2 selected, 4 inlier. */
export function status_colour(bits) {
  if (bits & 4) return colours.inl;
  if (bits & 2) return colours.sel;
  if (bits & 1) return colours.pre;
  return colours.out;
}

/** Points of a circle on the unit sphere at `angle_deg` around the unit vector `c`. */
function sphere_circle(c, angle_deg, n = 72) {
  const a = angle_deg * Math.PI / 180;
  // Two unit vectors perpendicular to c.
  const helper = Math.abs(c[0]) < 0.9 ? [1, 0, 0] : [0, 1, 0];
  const cross = (p, q) => [p[1] * q[2] - p[2] * q[1], p[2] * q[0] - p[0] * q[2], p[0] * q[1] - p[1] * q[0]];
  const norm = (p) => { const l = Math.hypot(...p); return p.map((v) => v / l); };
  const u = norm(cross(c, helper)), v = cross(c, u);
  return Array.from({ length: n + 1 }, (_, k) => {
    const phi = 2 * Math.PI * k / n;
    return [0, 1, 2].map((i) => c[i] * Math.cos(a) + (u[i] * Math.cos(phi) + v[i] * Math.sin(phi)) * Math.sin(a));
  });
}

/**
 * Scene of the camera rotation axes of the relative motions on the unit sphere. With `spread`
 * ({principal_camera_axis, spread_deg}: the axes are near-parallel), the reason is marked in
 * purple: the axis they share and the circles within which they lie (around both its signs).
 */
export function axes_scene(views, spread) {
  // Drawn in the order: outside the range, pre-selected, inliers, and on top the selected
  // motions RANSAC rejected (few, and the ones to see).
  const order = (bits) => (bits & 4 ? 2 : bits & 2 ? 3 : bits & 1 ? 1 : 0);
  const ms = [...views.motions].sort((a, b) => order(a[4]) - order(b[4]));
  const points = ms.map((m) => ({ p: m[2], colour: status_colour(m[4]) }));
  // Reference axes of the camera frame: x, y, z.
  const lines = [[1, 0, 0, '#b91c1c'], [0, 1, 0, '#15803d'], [0, 0, 1, '#1d4ed8']].map(([x, y, z, colour]) => (
    { points: [[0, 0, 0], [1.3 * x, 1.3 * y, 1.3 * z]], colour, width: 2 }));
  if (spread) {
    const p = spread.principal_camera_axis, minus = p.map((v) => -v);
    lines.push({ points: [minus.map((v) => 1.25 * v), p.map((v) => 1.25 * v)], colour: colours.why, width: 3 });
    // At least 3 degrees wide, so that exactly parallel axes still show a ring.
    const ring = Math.max(3, spread.spread_deg);
    lines.push({ points: sphere_circle(p, ring), colour: colours.why, width: 2 });
    lines.push({ points: sphere_circle(minus, ring), colour: colours.why, width: 2 });
  }
  return { lines, points, triads: [], unit_sphere: true };
}

/** The suggested next motion's camera rotation axis (orange, both signs) over an axes scene. */
export function next_axis_overlay(next) {
  const a = next?.camera_rotation_axis;
  if (!a) return { lines: [], points: [], triads: [] };
  const minus = a.map((v) => -v);
  return { lines: [{ points: [minus, a], colour: colours.next, width: 2 }], triads: [],
    points: [{ p: a, colour: colours.next }, { p: minus, colour: colours.next }] };
}

/**
 * Why the axes cannot (or can barely) determine X, in words for the sphere's caption, or '':
 * `spread` as for axes_scene, `failure` the kind of a calibration failure (or null), `counts`
 * {in_range, total, min_deg, max_deg} of the relative motions.
 */
export function axes_why_text(spread, failure, counts) {
  if ((failure === 'too_few_motions' || failure === 'too_few_frames') && counts)
    return `Only ${counts.in_range} of ${counts.total} relative motions rotate the camera by ${counts.min_deg}..${counts.max_deg}° `
      + '(the angle range): too few to calibrate. Record frames further apart, or widen the range.';
  if (!spread) return '';
  const p = spread.principal_camera_axis.map((v) => v.toFixed(2)).join(', ');
  const l = spread.least_camera_axis ? ` Rotate about a perpendicular axis, e.g. the camera's (${spread.least_camera_axis.map((v) => v.toFixed(2)).join(', ')}).` : '';
  return `Why${failure ? ' it failed' : ' it is weak'}: the camera rotation axes lie within ${sig(spread.spread_deg, 2)}° of one axis `
    + `(purple), (${p}) in the camera frame. Rotations about one axis leave the rotation about it and the translation `
    + `along it undetermined (Schmidt et al. 2003, section 4).${l}`;
}

// ---- plots -----------------------------------------------------------------------------------

/**
 * v with `digits` significant digits: plain between 1e-4 and 1e6, else in exponent form, so a
 * small non-zero value never shows as 0 and nearby ticks never repeat.
 */
export function sig(v, digits = 4) {
  if (v === null || v === undefined) return '—';
  if (!Number.isFinite(v)) return String(v);
  if (v === 0) return '0';
  const a = Math.abs(v);
  if (a >= 1e-4 && a < 1e6) return String(Number(v.toPrecision(digits)));
  return v.toExponential(digits - 1);
}

/**
 * A uPlot line plot. opts: xlabel, ylabel (with units), log (a log y axis: values <= 0 have no
 * place on it and are left out; with no positive value, or one below 1e-10, the axis is linear),
 * marker_x (a dashed vertical line), height.
 */
export function line_plot(el, x, ys, series, opts = {}) {
  el.replaceChildren();
  const width = Math.max(280, el.clientWidth || 400);
  let log = !!opts.log;
  if (log) {
    // uPlot's log axis breaks on values below about 1e-10 (rounding-level errors of noise-free
    // data): such a plot is drawn linear instead.
    const positive = ys.flat().filter((v) => v !== null && v > 0);
    log = positive.length > 0 && positive.reduce((a, b) => Math.min(a, b)) >= 1e-10;
    if (log) ys = ys.map((y) => y.map((v) => (v !== null && v > 0 ? v : null)));
  }
  const ticks = (u, vals) => vals.map((v) => sig(v, 3));
  const plot = new uPlot({
    width, height: opts.height || 220,
    scales: { x: { time: false }, y: log ? { distr: 3 } : {} },
    axes: [{ label: opts.xlabel, values: ticks }, { label: opts.ylabel, size: 64, values: ticks }],
    series: [{ label: opts.xlabel || 'x', value: (u, v) => sig(v, 4) }, ...series.map((s) => ({
      label: s.label, stroke: s.stroke, width: s.points_only ? 0 : 1.5, value: (u, v) => sig(v, 4), dash: s.dash,
      points: s.points_only ? { show: true, size: 9, fill: s.stroke, stroke: s.stroke } : { show: !!s.show_points, size: 4 },
      spanGaps: !s.points_only,
    }))],
    hooks: opts.marker_x === undefined ? {} : { draw: [(u) => {
      const cx = u.valToPos(opts.marker_x, 'x', true);
      u.ctx.save(); u.ctx.strokeStyle = '#94a3b8'; u.ctx.setLineDash([4, 4]); u.ctx.beginPath();
      u.ctx.moveTo(cx, u.bbox.top); u.ctx.lineTo(cx, u.bbox.top + u.bbox.height); u.ctx.stroke(); u.ctx.restore();
    }] },
  }, [x, ...ys], el);
  return plot;
}

/** Per-frame error plots (rotation and translation, like Schmidt et al. 2003, Fig. 2). */
export function frame_error_plots(result, rot_el, trans_el) {
  const fe = result.frame_errors || [];
  const x = fe.map((e) => e.index);
  const ok = (f) => fe.map((e) => (e.rejected ? null : f(e)));
  const bad = (f) => fe.map((e) => (e.rejected ? f(e) : null));
  const unit = result.length_unit;
  line_plot(rot_el, x, [ok((e) => e.difference_norm), bad((e) => e.difference_norm)],
    [{ label: '|q diff|', stroke: colours.camera, show_points: true }, { label: 'rejected', stroke: colours.sel, points_only: true }],
    { xlabel: 'frame', ylabel: '|q_meas - q_pred|' });
  line_plot(trans_el, x, [ok((e) => e.translation), bad((e) => e.translation)],
    [{ label: `translation [${unit}]`, stroke: colours.camera, show_points: true }, { label: 'rejected', stroke: colours.sel, points_only: true }],
    { xlabel: 'frame', ylabel: `error [${unit}]` });
}

/**
 * The image criterion's fit: each frame's RMS reprojection error (pixels), frames whose corners
 * do not fit (above 3 robust scales) marked, the robust scale as a line.
 */
export function reprojection_plot(result, el) {
  const frames = result.image?.frames || [];
  const x = frames.map((f) => f.index);
  const fits = frames.map((f) => (f.inconsistent ? null : f.rms_px));
  const off = frames.map((f) => (f.inconsistent ? f.rms_px : null));
  const scale = frames.map(() => 3 * result.image.robust_scale_px);
  line_plot(el, x, [fits, off, scale],
    [{ label: 'RMS [px]', stroke: colours.camera, show_points: true }, { label: 'does not fit', stroke: colours.sel, points_only: true },
      { label: '3 robust scales', stroke: '#94a3b8' }],
    { xlabel: 'frame', ylabel: 'reprojection error [px]' });
}

/** Bar chart (SVG, log scale) of the singular values with the condition number. */
export function singular_value_chart(el, sv, condition) {
  const W = 420, H = 220, left = 50, bottom = 30, top = 24;
  const ns = 'http://www.w3.org/2000/svg';
  const svg = document.createElementNS(ns, 'svg');
  svg.setAttribute('viewBox', `0 0 ${W} ${H}`);
  svg.setAttribute('width', '100%');
  const add = (tag, attrs, text) => {
    const e = document.createElementNS(ns, tag);
    for (const [k, v] of Object.entries(attrs)) e.setAttribute(k, v);
    if (text !== undefined) e.textContent = text;
    svg.appendChild(e);
    return e;
  };
  const vals = sv.map((v) => Math.max(v, 1e-16));
  const hi = Math.ceil(Math.log10(Math.max(...vals))), lo = Math.floor(Math.log10(Math.min(...vals)));
  const span = Math.max(1, hi - lo);
  const y = (v) => top + (H - top - bottom) * (hi - Math.log10(v)) / span;
  for (let e = lo; e <= hi; ++e) {
    add('line', { x1: left, x2: W - 10, y1: y(10 ** e), y2: y(10 ** e), stroke: '#e5e7eb' });
    add('text', { x: left - 6, y: y(10 ** e) + 4, 'text-anchor': 'end' }, `1e${e}`);
  }
  const bw = (W - left - 20) / Math.max(1, vals.length);
  vals.forEach((v, i) => {
    const x0 = left + 5 + i * bw;
    add('rect', { x: x0, y: y(v), width: bw * 0.7, height: H - bottom - y(v), fill: i < 6 ? colours.camera : '#94a3b8' });
    add('text', { x: x0 + bw * 0.35, y: H - bottom + 14, 'text-anchor': 'middle' }, `σ${i + 1}`);
  });
  add('text', { x: left, y: 14 }, `condition number σ1/σ6 = ${condition.toPrecision(4)}; σ7, σ8 ≈ 0 when well posed`);
  el.replaceChildren(svg);
}
