// Benchmark (not a test): how long the viewer holds the page's main thread while it shows a
// session. Opens simulated sessions of several sizes in headless Chromium and records the
// longest main-thread task (PerformanceObserver 'longtask', tasks over 50 ms) from choosing the
// file until the next-pose suggestion is shown; the median over fresh pages per size. With
// several --site folders (e.g. an older build), each size is measured on every site in turn,
// in the same run.
//   node tests/web/bench_page.mjs [--frames 100,2000,10000] [--runs 5] [--site DIR ...]
// Headless Chromium draws with SwiftShader (software WebGL): absolute times are those of a
// machine without a GPU.
import path from 'node:path';
import { createRequire } from 'node:module';
import { root, site as default_site, temp_dir, run_cli } from './support.mjs';
import { serve } from '../../web/serve.mjs';

const args = process.argv.slice(2);
const value = (name, def) => { const i = args.indexOf(name); return i >= 0 ? args[i + 1] : def; };
const sizes = value('--frames', '100,2000,10000').split(',').map(Number);
const runs = Number(value('--runs', '5'));
const sites = args.flatMap((a, i) => (a === '--site' ? [path.resolve(args[i + 1])] : []));
if (!sites.length) sites.push(default_site);
const median = (v) => [...v].sort((a, b) => a - b)[Math.floor(v.length / 2)];

const require = createRequire(import.meta.url);
const { chromium } = require(path.join(root, 'cmake/tools/node_modules/playwright-core'));
const browser = await chromium.launch({
  executablePath: process.env.HEC_CHROMIUM || '/usr/bin/chromium',
  args: ['--headless', '--no-sandbox', '--disable-gpu', '--enable-unsafe-swiftshader'],
});
const servers = await Promise.all(sites.map((s) => serve(s)));
const dir = temp_dir('bench-page');

/** The longest main-thread task (ms) while `file` is opened and shown, in a fresh page. */
async function longest_task(url, file) {
  const page = await browser.newPage({ viewport: { width: 1440, height: 900 } });
  await page.goto(url);
  await page.waitForTimeout(500);  // the page's own start-up is not counted
  await page.evaluate(() => {
    window.bench_tasks = [];
    new PerformanceObserver((l) => { for (const e of l.getEntries()) window.bench_tasks.push(e.duration); })
      .observe({ entryTypes: ['longtask'] });
  });
  await page.setInputFiles('#session-file', file);
  await page.waitForFunction(() => document.querySelector('#next-pose-body .instruction, #next-pose-body .error'),
    null, { timeout: 300000 });
  await page.waitForTimeout(500);
  const tasks = await page.evaluate(() => window.bench_tasks);
  await page.close();
  return Math.max(0, ...tasks);
}

console.log(`longest main-thread task while a session is shown, median of ${runs} fresh pages [ms]`);
console.log(`| frames | ${sites.map((s) => path.relative(root, s) || s).join(' | ')} |`);
console.log(`|---:|${sites.map(() => '---:').join('|')}|`);
for (const frames of sizes) {
  const file = path.join(dir, `session-${frames}.json`);
  const sim = run_cli(['simulate', '--mode', 'endoscope', '--frames', String(frames), '--seed', '3',
    '--spike-fraction', '0.05', '-o', file]);
  if (sim.status !== 0) { console.error(sim.stderr); process.exit(1); }
  const times = sites.map(() => []);
  for (let k = 0; k < runs; ++k)
    for (const [i, s] of servers.entries()) times[i].push(await longest_task(s.url, file));
  console.log(`| ${frames} | ${times.map((t) => median(t).toFixed(0)).join(' | ')} |`);
}
await browser.close();
for (const s of servers) await s.close();
