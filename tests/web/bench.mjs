// Benchmark (not a test): the wasm solver against the native library on the same session, side
// by side, both in-process: wasm time is the calibrate() call in node (parse, calibrate, result
// JSON); native time is the same three steps timed inside `hec_bench --probe session FILE`.
//   node tests/web/bench.mjs [--frames 100] [--runs 40]
// (Enough calls that V8 moves the hot code out of its baseline tier; with 5 the wasm side reads
// 2-3x slower.)
import fs from 'node:fs';
import path from 'node:path';
import { execFileSync } from 'node:child_process';
import { load_wasm, temp_dir, run_cli, cli } from './support.mjs';

const arg = (name, def) => { const i = process.argv.indexOf(name); return i > 0 ? Number(process.argv[i + 1]) : def; };
const frames = arg('--frames', 100), runs = arg('--runs', 40);
const median = (v) => [...v].sort((a, b) => a - b)[Math.floor(v.length / 2)];
const time = (f) => { const t = process.hrtime.bigint(); f(); return Number(process.hrtime.bigint() - t) / 1e6; };

const dir = temp_dir('bench');
const file = path.join(dir, `session-${frames}.json`);
const sim = run_cli(['simulate', '--frames', String(frames), '--seed', '1', '--spike-fraction', '0.05', '-o', file]);
if (sim.status !== 0) { console.error(sim.stderr); process.exit(1); }
const text = fs.readFileSync(file, 'utf8');

const hec = await load_wasm();
const wasm_ms = [];
for (let k = 0; k < 3; ++k) hec.calibrate(text, '{}');  // warm-up (JIT)
for (let k = 0; k < runs; ++k) wasm_ms.push(time(() => hec.calibrate(text, '{}')));
const bench = path.join(path.dirname(cli), 'hec_bench');
const probe = execFileSync(bench, ['--probe', 'session', file], { encoding: 'utf8' });
const native = Number(/time_s (\S+)/.exec(probe)[1]) * 1e3, wasm = median(wasm_ms);
console.log(`session: ${frames} frames (${file})`);
console.log(`native in-process:    ${native.toFixed(2)} ms (hec_bench --probe session: parse, calibrate, result JSON)`);
console.log(`wasm calibrate():     ${wasm.toFixed(2)} ms`);
console.log(`wasm / native:        ${(wasm / native).toFixed(2)} (goal: at most 1.5)`);
