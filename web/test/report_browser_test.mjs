// Loads a swarmpc report.html in headless Chromium with networking disabled and checks it:
// no console errors, no request leaves the page, a non-blank canvas, the right number of
// drones, the time slider moves them; saves a screenshot; optionally checks the file size and
// the frame rate during playback.
// Usage: node report_browser_test.mjs --chromium PATH --report report.html --drones N
//          [--screenshot out.png] [--max-bytes B] [--min-fps F] [--size 1280x800]
import { readdirSync, readFileSync, statSync } from 'node:fs';
import { pathToFileURL } from 'node:url';
import { chromium } from 'playwright-core';

function arg(name, fallback = undefined) {
  const i = process.argv.indexOf(`--${name}`);
  return i > 0 ? process.argv[i + 1] : fallback;
}
const reportPath = arg('report');
const drones = Number(arg('drones'));
const screenshot = arg('screenshot');
const maxBytes = arg('max-bytes') ? Number(arg('max-bytes')) : null;
const minFps = arg('min-fps') ? Number(arg('min-fps')) : null;
const [width, height] = arg('size', '1280x800').split('x').map(Number);
const failures = [];
// CPU time (user + system, ms) of the descendants of process rootPid (here: the browser this
// script launched and its children), by Chromium process type (browser, gpu-process, renderer,
// ...); Linux /proc only, else null. Frame rates on a shared machine follow its load; CPU time
// per frame much less so.
function cpuByType(rootPid) {
  try {
    const procs = new Map();
    for (const d of readdirSync('/proc')) {
      if (!/^\d+$/.test(d)) continue;
      try {
        const stat = readFileSync(`/proc/${d}/stat`, 'utf8');
        const f = stat.slice(stat.lastIndexOf(')') + 2).split(' ');
        const type = (readFileSync(`/proc/${d}/cmdline`, 'utf8').match(/--type=([a-z-]+)/) || [, 'browser'])[1];
        procs.set(Number(d), { ppid: Number(f[1]), ticks: Number(f[11]) + Number(f[12]), type });
      } catch {
        // The process ended meanwhile.
      }
    }
    const inTree = (pid) => {
      for (let p = pid; p > 1; p = procs.get(p)?.ppid ?? 0) if (p === rootPid) return true;
      return false;
    };
    const out = {};
    for (const [pid, p] of procs) if (pid !== rootPid && inTree(pid)) out[p.type] = (out[p.type] || 0) + (p.ticks * 1000) / 100; // USER_HZ = 100
    return out;
  } catch {
    return null;
  }
}
const check = (ok, what) => {
  console.log(`${ok ? 'ok  ' : 'FAIL'} ${what}`);
  if (!ok) failures.push(what);
};

const bytes = statSync(reportPath).size;
console.log(`report: ${reportPath} (${(bytes / 1e6).toFixed(2)} MB)`);
if (maxBytes !== null) check(bytes < maxBytes, `size ${bytes} B < ${maxBytes} B`);

const browser = await chromium.launch({
  executablePath: arg('chromium', '/usr/bin/chromium'),
  headless: true,
  args: [
    '--no-sandbox',
    // No network: every request would go to a proxy on a closed port.
    '--proxy-server=127.0.0.1:9',
    '--proxy-bypass-list=<-loopback>',
    '--disable-background-networking',
    '--disable-component-update',
    '--disable-domain-reliability',
    '--disable-sync',
    '--no-first-run',
    '--no-default-browser-check',
    // Software WebGL (SwiftShader): there is no GPU on the test machines.
    '--use-angle=swiftshader',
    '--enable-unsafe-swiftshader',
    '--ignore-gpu-blocklist',
    // Composite the page in software too: SwiftShader compositing costs more than it saves.
    '--disable-gpu-compositing',
    ...(process.env.SWARMPC_CHROMIUM_ARGS || '').split(' ').filter(Boolean),
  ],
});
let exitCode = 1;
try {
  const context = await browser.newContext({ viewport: { width, height }, deviceScaleFactor: 1 });
  const requests = [];
  await context.route('**/*', (route) => {
    const url = route.request().url();
    if (url.startsWith('file:')) return route.continue();
    requests.push(url);
    return route.abort();
  });
  const page = await context.newPage();
  const errors = [];
  page.on('console', (m) => {
    if (m.type() === 'error') errors.push(m.text());
  });
  page.on('pageerror', (e) => errors.push(String(e)));
  page.on('request', (r) => {
    if (!r.url().startsWith('file:') && !requests.includes(r.url())) requests.push(r.url());
  });

  const url = pathToFileURL(reportPath).href;
  const loadStart = Date.now();
  await page.goto(url, { waitUntil: 'load' });
  await page.waitForFunction(() => window.swarmpcReport && window.swarmpcReport.ready, null, { timeout: 30000 });
  // Let a few frames render.
  await page.waitForFunction(() => window.swarmpcReport.frames().frames > 3, null, { timeout: 30000 });
  console.log(`loaded and rendering in ${Date.now() - loadStart} ms`);

  const info = await page.evaluate(() => ({ ticks: swarmpcReport.ticks, agents: swarmpcReport.agents, drones: swarmpcReport.droneCount() }));
  check(info.drones === drones, `${drones} drones in the scene (got ${info.drones})`);
  check(info.agents === drones, `${drones} agents in the data (got ${info.agents})`);
  check(info.ticks > 1, `${info.ticks} ticks`);

  const stats = await page.evaluate(() => swarmpcReport.canvasStats());
  check(stats.width > 100 && stats.height > 100, `canvas ${stats.width}×${stats.height}`);
  check(stats.nonBackground > 0.02, `canvas not blank: ${(100 * stats.nonBackground).toFixed(1)} % drawn`);
  check(stats.colours >= 8, `canvas has ${stats.colours} colours`);

  // The slider moves the drones: start vs. the end of the run.
  const before = await page.evaluate(() => {
    swarmpcReport.moveSlider(0);
    return { positions: swarmpcReport.dronePositions(), tick: swarmpcReport.tick() };
  });
  const after = await page.evaluate((k) => {
    swarmpcReport.moveSlider(k);
    return { positions: swarmpcReport.dronePositions(), tick: swarmpcReport.tick(), label: document.getElementById('time').textContent };
  }, info.ticks - 1);
  let moved = 0;
  for (let i = 0; i < before.positions.length; ++i) {
    const [a, b] = [before.positions[i], after.positions[i]];
    moved = Math.max(moved, Math.hypot(a[0] - b[0], a[1] - b[1], a[2] - b[2]));
  }
  check(before.tick === 0 && after.tick === info.ticks - 1, `slider sets the time (tick ${after.tick}, ${after.label})`);
  check(moved > 0.3, `slider moves the drones (up to ${moved.toFixed(2)} m)`);

  // Screenshot mid-flight, with horizons.
  if (screenshot) {
    await page.evaluate((k) => swarmpcReport.setTick(k), Math.floor(info.ticks * 0.45));
    await page.waitForTimeout(300);
    await page.screenshot({ path: screenshot, fullPage: true });
    console.log(`screenshot: ${screenshot}`);
  }

  // Frame rate while playing at 1×.
  const seconds = 3;
  const cpu0 = cpuByType(process.pid);
  const fps = await page.evaluate(async (s) => {
    swarmpcReport.setTick(0);
    swarmpcReport.play(1);
    const f0 = swarmpcReport.frames(), t0 = performance.now();
    await new Promise((resolve) => setTimeout(resolve, s * 1000));
    const f1 = swarmpcReport.frames(), t1 = performance.now();
    const moving = swarmpcReport.playing() || swarmpcReport.tick() > 0;
    swarmpcReport.pause();
    const frames = f1.frames - f0.frames;
    return { fps: (1000 * frames) / (t1 - t0), renderMs: (f1.renderMs - f0.renderMs) / Math.max(1, frames), frames, moving };
  }, seconds);
  const cpu1 = cpu0 ? cpuByType(process.pid) : null;
  console.log(`playback: ${fps.fps.toFixed(1)} fps, ${fps.renderMs.toFixed(2)} ms per render call`);
  if (cpu0 && cpu1 && fps.frames > 0) {
    const per = (type) => ((cpu1[type] || 0) - (cpu0[type] || 0)) / fps.frames;
    const total = Object.keys(cpu1).reduce((sum, type) => sum + per(type), 0);
    console.log(`cpu: ${total.toFixed(1)} ms per frame, all browser processes (gpu process ${per('gpu-process').toFixed(1)}, renderer ${per('renderer').toFixed(1)})`);
  }
  check(fps.moving, 'playback advances the time');
  if (minFps !== null) check(fps.fps >= minFps, `frame rate ${fps.fps.toFixed(1)} ≥ ${minFps} fps`);

  check(errors.length === 0, `no console errors${errors.length ? ': ' + errors.slice(0, 5).join(' | ') : ''}`);
  check(requests.length === 0, `no network request${requests.length ? ': ' + requests.slice(0, 5).join(', ') : ''}`);
  exitCode = failures.length === 0 ? 0 : 1;
} catch (e) {
  console.log(`FAIL ${e.stack || e}`);
} finally {
  await browser.close();
}
console.log(`report browser test: ${exitCode === 0 ? 'passed' : 'FAILED'}`);
process.exit(exitCode);
