// The browser GUI's frame intervals and Watch round trips (Debian's Chromium, Playwright):
// per scene (cube; aircraft, 31k triangles), the mesh alone while the camera orbits, then a
// live server-simulated mission (real time) while the camera orbits, each with and
// without antialiasing, all in one run. Writes JSON; prints one line per case.
//
// Usage: node bench/gui_frame_bench.mjs --bin build/bin --json gui_bench.json
//          [--scenes cube,aircraft] [--seconds 20]
// Needs clients/gui's npm packages (deploy/install-deps.sh). In headless Chromium the WebGL is
// software (SwiftShader) on the CPU the server also uses: a real GPU is much faster.
import {writeFileSync} from 'node:fs';
import {join, resolve} from 'node:path';

import {arg, gui, launch, loadScene, orbit} from '../clients/gui/test/harness.mjs';

const bin = resolve(arg('--bin', join(gui, '../../build/bin')));
const jsonPath = arg('--json', 'gui_bench.json');
const scenes = arg('--scenes', 'cube,aircraft').split(',');
const seconds = Number(arg('--seconds', '20'));

async function measure(page, during) {
  await page.evaluate(() => window.inspGui.view.resetFrameStats());
  const until = Date.now() + 1000 * seconds;
  while (Date.now() < until) await orbit(page, 20);
  const frames = await page.evaluate(() => window.inspGui.frameStats());
  const watch = await page.evaluate(() => window.inspGui.watchStats());
  return {during, frames, watch};
}

const env = await launch(bin);
const cases = [];
try {
  for (const scene of scenes) {
    for (const antialias of [false, true]) {
      const page = await env.browser.newPage({viewport: {width: 1280, height: 800}});
      await page.goto(env.url.replace('&aa=0', antialias ? '' : '&aa=0'));
      await page.waitForSelector('#status.ok', {timeout: 20000});
      const world = await loadScene(page, scene);
      const idle = await measure(page, 'mesh only');
      await page.click('#plan');
      await page.waitForFunction(() => window.inspGui.plan !== null, null, {timeout: 1800000});
      await page.selectOption('#speed', '1');
      await page.click('#start');
      await page.waitForFunction(() => window.inspGui.last && window.inspGui.last.time_s > 0, null,
                                 {timeout: 600000});
      const live = await measure(page, 'live mission');
      if (await page.isEnabled('#stop')) await page.click('#stop');
      for (const m of [idle, live]) {
        const c = {scene, triangles: world.triangles, antialias, ...m};
        cases.push(c);
        console.log(`${scene} (${world.triangles} triangles) ${m.during}, antialias ${antialias}: ` +
                    `frame median ${m.frames.median_ms.toFixed(1)} ms, p95 ${m.frames.p95_ms.toFixed(1)}, ` +
                    `p99 ${m.frames.p99_ms.toFixed(1)}, max ${m.frames.max_ms.toFixed(1)} (${m.frames.frames} frames)` +
                    (m.watch.count ? `; Watch median ${m.watch.median_ms.toFixed(1)} ms, p95 ${m.watch.p95_ms.toFixed(1)}` : ''));
      }
      await page.close();
    }
  }
} finally {
  await env.close();
}
writeFileSync(jsonPath, JSON.stringify({benchmark: 'gui_frames', seconds_per_case: seconds,
                                        renderer: 'headless Chromium, SwiftShader (software GL)',
                                        viewport: [1280, 800], cases}, null, 2));
console.log(`wrote ${jsonPath}`);
