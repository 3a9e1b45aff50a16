// Shared helpers of the browser-build tests: the wasm module, the native CLI, JSON comparison.
import fs from 'node:fs';
import os from 'node:os';
import path from 'node:path';
import { execFileSync, spawnSync } from 'node:child_process';
import { createRequire } from 'node:module';
import { fileURLToPath } from 'node:url';

export const root = path.resolve(path.dirname(fileURLToPath(import.meta.url)), '../..');
/** The built site (hec.js, hec.wasm, index.html): HEC_SITE or build-web/site. */
export const site = path.resolve(process.env.HEC_SITE || path.join(root, 'build-web/site'));
/** The native command-line tool: HEC_CLI or build/bin/hec. */
export const cli = path.resolve(process.env.HEC_CLI || path.join(root, 'build/bin/hec'));

/** Loads hec.wasm through its Emscripten factory. */
export async function load_wasm() {
  const require = createRequire(import.meta.url);
  const factory = require(path.join(site, 'hec.js'));
  return factory({ wasmBinary: fs.readFileSync(path.join(site, 'hec.wasm')) });
}

/** A fresh temporary folder. */
export function temp_dir(tag) {
  return fs.mkdtempSync(path.join(os.tmpdir(), `hec-web-${tag}-`));
}

/** Runs the native CLI; returns {status, stdout, stderr}. */
export function run_cli(args, cwd) {
  if (!fs.existsSync(cli)) throw new Error(`native CLI ${cli} not found (build it with make build, or set HEC_CLI)`);
  const r = spawnSync(cli, args, { cwd, encoding: 'utf8', maxBuffer: 1 << 28 });
  return { status: r.status, stdout: r.stdout, stderr: r.stderr };
}

/** `hec calibrate FILE --json [flags]` -> the JSON text (throws on failure). */
export function cli_calibrate(file, flags = []) {
  return execFileSync(cli, ['calibrate', file, '--json', ...flags], { encoding: 'utf8', maxBuffer: 1 << 28 });
}

/** CLI flags for the page's options object (bindings.cpp parse_options). */
export function cli_flags(options) {
  const f = [];
  if (options.method) f.push('--method', options.method);
  if (options.min_angle_deg != null) f.push('--min-angle', String(options.min_angle_deg));
  if (options.max_angle_deg != null) f.push('--max-angle', String(options.max_angle_deg));
  if (options.pair_fraction != null) f.push('--pair-fraction', String(options.pair_fraction));
  if (options.pair_count != null) f.push('--pair-count', String(options.pair_count));
  if (options.ransac_rotation_threshold_deg != null) f.push('--ransac-rotation', String(options.ransac_rotation_threshold_deg));
  if (options.ransac_translation_threshold != null) f.push('--ransac-translation', String(options.ransac_translation_threshold));
  if (options.refine === false) f.push('--no-refine');
  if (options.criterion) f.push('--criterion', options.criterion);
  if (options.refine_intrinsics) f.push('--refine-intrinsics');
  return f;
}

/**
 * Differences between two JSON values: same keys and array lengths, equal strings and booleans,
 * numbers within `rel` relative (of the larger magnitude; absolute below `floor`). [] = same.
 */
export function json_differences(a, b, rel = 1e-9, floor = 1e-12, where = '$') {
  if (typeof a === 'number' && typeof b === 'number') {
    const d = Math.abs(a - b);
    return d <= Math.max(rel * Math.max(Math.abs(a), Math.abs(b)), floor) ? [] : [`${where}: ${a} vs ${b}`];
  }
  if (Array.isArray(a) && Array.isArray(b)) {
    if (a.length !== b.length) return [`${where}: length ${a.length} vs ${b.length}`];
    return a.flatMap((v, i) => json_differences(v, b[i], rel, floor, `${where}[${i}]`));
  }
  if (a && b && typeof a === 'object' && typeof b === 'object' && !Array.isArray(a) && !Array.isArray(b)) {
    const keys = new Set([...Object.keys(a), ...Object.keys(b)]);
    return [...keys].flatMap((k) => (k in a && k in b ? json_differences(a[k], b[k], rel, floor, `${where}.${k}`)
      : [`${where}.${k}: only in ${k in a ? 'first' : 'second'}`]));
  }
  return a === b ? [] : [`${where}: ${JSON.stringify(a)} vs ${JSON.stringify(b)}`];
}

/**
 * Tolerances of wasm vs native: 1e-9 relative everywhere. Without the non-linear refinement the
 * two agree to about 1e-12. With it, the transforms agree to about 1e-12 as well (the refinement
 * ends with Gauss-Newton steps that settle on the minimum to rounding, whatever the libm), but
 * the per-frame errors are small differences of large poses (0.5 mm out of 500 mm) and inherit
 * those 1e-12 as about 1e-9 relative; differences below 1e-8 (deg or session length unit) count
 * as equal there.
 */
export const tolerance = { strict: { rel: 1e-9, floor: 1e-12 }, refined: { rel: 1e-9, floor: 1e-8 } };
/** The tolerance for a calibration run with `options`. */
export const tolerance_for = (options = {}) => (options.refine === false ? tolerance.strict : tolerance.refined);

/** Malformed sessions, each with what is wrong (for error-message tests). */
export function malformed_sessions() {
  const good = { format: 'hec-session', version: 1, length_unit: 'mm', setup: 'eye-in-hand',
    frames: [{ index: 0, base_T_hand: { q: [1, 0, 0, 0], t: [0, 0, 0] }, camera_T_target: { q: [1, 0, 0, 0], t: [0, 0, 500] } }] };
  const edit = (f) => { const s = structuredClone(good); f(s); return JSON.stringify(s); };
  return {
    'not-json.json': 'this is not JSON {',
    'truncated.json': JSON.stringify(good).slice(0, 60),
    'wrong-format.json': edit((s) => { s.format = 'something-else'; }),
    'bad-quaternion.json': edit((s) => { s.frames[0].base_T_hand.q = [2, 0, 0, 0]; }),
    'missing-pose.json': edit((s) => { delete s.frames[0].base_T_hand; }),
    'bad-unit.json': edit((s) => { s.length_unit = 'furlong'; }),
  };
}
