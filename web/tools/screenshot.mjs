// Screenshot of a swarmpc report.html in headless Chromium (no network), at a chosen moment.
// Usage: node screenshot.mjs REPORT.html OUT.png [--at 0.6] [--size 1280x900] [--chromium PATH]
import { chromium } from 'playwright-core';
import { pathToFileURL } from 'node:url';

const [report, out] = process.argv.slice(2);
const arg = (name, fallback) => {
  const i = process.argv.indexOf(`--${name}`);
  return i > 0 ? process.argv[i + 1] : fallback;
};
const at = Number(arg('at', '0.6'));
const [width, height] = arg('size', '1280x900').split('x').map(Number);
const browser = await chromium.launch({
  executablePath: arg('chromium', '/usr/bin/chromium'),
  headless: true,
  args: ['--no-sandbox', '--proxy-server=127.0.0.1:9', '--use-angle=swiftshader', '--enable-unsafe-swiftshader',
    '--ignore-gpu-blocklist', '--disable-gpu-compositing'],
});
try {
  const page = await (await browser.newContext({ viewport: { width, height }, deviceScaleFactor: 1 })).newPage();
  await page.route('**/*', (r) => (r.request().url().startsWith('file:') ? r.continue() : r.abort()));
  await page.goto(pathToFileURL(report).href);
  await page.waitForFunction(() => window.swarmpcReport && window.swarmpcReport.ready);
  await page.evaluate((f) => swarmpcReport.setTick(Math.round(f * (swarmpcReport.ticks - 1))), at);
  await page.waitForTimeout(500);
  await page.screenshot({ path: out });
  console.log(`screenshot: ${out}`);
} finally {
  await browser.close();
}
