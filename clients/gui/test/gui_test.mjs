// The browser GUI end to end, in Debian's Chromium driven by Playwright: inspectord (ws
// endpoint), the page from a static server, pick `cube`, plan, start a simulated mission,
// wait for 100 % coverage in the page, then check the scene's triangle colours against the
// server's coverage report as the C++ client `insp mission report --json` prints it, that
// the rendered frame shows the covered colour, and save a screenshot. Then the aircraft
// (20k+ triangles) is loaded and drawn whole; its frame times are printed. On the way: the page
// attaches to an insp-sim mission (same checks) and uploads a mesh file.
//
// Usage: node test/gui_test.mjs --bin BUILD/bin [--out DIR]   (exit code 0 = passed)
import {execFileSync, spawn} from 'node:child_process';
import {mkdirSync} from 'node:fs';
import {join, resolve} from 'node:path';

import {arg, gui, launch, loadScene, orbit} from './harness.mjs';

const bin = resolve(arg('--bin', join(gui, '../../build/bin')));
const out = resolve(arg('--out', join(bin, '../gui-test')));
mkdirSync(out, {recursive: true});

let failures = 0;
function check(ok, what) {
  console.log(`${ok ? 'ok  ' : 'FAIL'} ${what}`);
  if (!ok) ++failures;
}

// The scene's triangle colours against the server's report of the page's mission, as the C++
// client prints it (`insp mission report --json`).
async function checkColoursAgainstReport(page, endpoint, triangles) {
  const session = await page.evaluate(() => window.inspGui.session);
  const report = JSON.parse(execFileSync(join(bin, 'insp'),
                                         ['mission', 'report', '--server', endpoint, session,
                                          '--json']).toString());
  const colours = await page.evaluate(() => window.inspGui.triangleStates());
  const covered = new Set(report.covered);
  const infeasible = new Set(report.infeasible.map((t) => t.triangle));
  const [TO_DO, COVERED, INFEASIBLE] = [1, 2, 3];
  let mismatches = 0;
  colours.forEach((state, t) => {
    const expected = covered.has(t) ? COVERED : infeasible.has(t) ? INFEASIBLE : null;
    if (expected !== null ? state !== expected : state === COVERED || state === INFEASIBLE)
      ++mismatches;
  });
  check(colours.length === triangles && mismatches === 0,
        `triangle colours match the server's report: ${covered.size} covered, ` +
        `${infeasible.size} infeasible, ${mismatches} mismatches of ${colours.length}`);
  check(!colours.includes(TO_DO) && report.coverage_feasible_pct >= 100 - 1e-9,
        `no triangle is left "to do" (server: ${report.coverage_feasible_pct} % of the feasible set)`);
}

let env;
let page;
async function main() {
  env = await launch(bin);
  const {endpoint} = env;
  page = await env.browser.newPage({viewport: {width: 1280, height: 800}});
  const errors = [];
  page.on('pageerror', (e) => errors.push(String(e)));
  page.on('console', (m) => m.type() === 'error' && errors.push(m.text()));
  await page.goto(env.url);
  await page.waitForSelector('#status.ok', {timeout: 20000});
  console.log(`page connected to inspectord over ZWS2.0 (${await page.textContent('#status')})`);

  // cube: load, plan, fly flat out.
  const cube = await loadScene(page, 'cube');
  check(await page.evaluate(() => window.inspGui.view.triangleCount) === cube.triangles,
        `the page draws all ${cube.triangles} triangles of the cube`);
  await page.click('#plan');
  await page.waitForFunction(() => window.inspGui.plan !== null, null, {timeout: 120000});
  await page.selectOption('#method', 'ONLINE');
  await page.selectOption('#speed', '0');
  await page.click('#start');
  await page.waitForFunction(() => window.inspGui.last && window.inspGui.last.done, null,
                             {timeout: 300000});
  const coverageText = await page.textContent('#coverage');
  const stateText = await page.textContent('#mission-state');
  check(coverageText === '100.0 %', `the page shows coverage ${coverageText} (100.0 %)`);
  check(stateText === 'done: complete', `the page shows "${stateText}"`);
  check(errors.length === 0, `no page errors (${errors.join('; ')})`);

  await checkColoursAgainstReport(page, endpoint, cube.triangles);
  const pixels = await page.evaluate(() => window.inspGui.renderedPixels());
  check(pixels.green > 0.005 * pixels.width * pixels.height && pixels.orange === 0,
        `the rendered frame shows covered triangles (${pixels.green} green pixels, ` +
        `${pixels.orange} "to do" pixels of ${pixels.width}×${pixels.height})`);
  await page.screenshot({path: join(out, 'cube-covered.png')});
  console.log(`screenshot: ${join(out, 'cube-covered.png')}`);

  // Attach to a mission a client flies: insp-sim on cube-clutter over tcp.
  const sim = spawn(join(bin, 'insp-sim'), ['--server', endpoint, '--scene', 'cube-clutter',
                                            '--method', 'online', '--quiet'], {stdio: 'inherit'});
  const simDone = new Promise((res) => sim.on('exit', res));
  const attached = await (async () => {
    for (let i = 0; i < 100; ++i) {
      await page.click('#refresh');
      await page.waitForSelector('#refresh:not([disabled])');
      const value = await page.evaluate(() => {
        const o = [...document.querySelectorAll('#missions option')]
                      .find((x) => x.textContent.startsWith('cube-clutter online '));
        return o ? o.value : '';
      });
      if (value) return value;
      await new Promise((res) => setTimeout(res, 200));
    }
    return '';
  })();
  check(attached !== '', 'the insp-sim mission is listed in the page');
  await page.selectOption('#missions', attached);
  await page.click('#attach');
  await page.waitForFunction((s) => window.inspGui.session === s && window.inspGui.last &&
                                        window.inspGui.last.done, attached, {timeout: 300000});
  check(await simDone === 0, 'insp-sim completed its mission');
  check(await page.textContent('#coverage') === '100.0 %',
        `the attached mission shows ${await page.textContent('#coverage')}`);
  await checkColoursAgainstReport(page, endpoint,
                                  await page.evaluate(() => window.inspGui.world.triangles));
  await page.screenshot({path: join(out, 'cube-clutter-attached.png')});

  // Upload a mesh file from the page: what the server loaded is what `insp world info` reads.
  const file = process.env.UPLOAD || '/usr/share/assimp/models/PLY/Wuson.ply';
  const local = JSON.parse(execFileSync(join(bin, 'insp'), ['world', 'info', file, '--json']));
  const before = await page.evaluate(() => window.inspGui.world.world_id);
  await page.setInputFiles('#mesh-file', file);
  await page.click('#upload');
  await page.waitForFunction((id) => window.inspGui.world.world_id !== id &&
                                         window.inspGui.view.triangleCount ===
                                             window.inspGui.world.triangles,
                             before, {timeout: 60000});
  const uploaded = await page.evaluate(() => window.inspGui.world);
  check(uploaded.triangles === local.triangles &&
            Math.abs(uploaded.surface_area_m2 - local.area_m2) < 1e-6 * local.area_m2,
        `an uploaded mesh is loaded and drawn: ${uploaded.triangles} triangles, ` +
        `${uploaded.surface_area_m2.toFixed(3)} m² (insp world info: ${local.triangles}, ` +
        `${local.area_m2.toFixed(3)} m²)`);

  // Aircraft size: the whole mesh drawn; frame times while orbiting.
  const aircraft = await loadScene(page, 'aircraft');
  check(aircraft.triangles >= 20000,
        `the page draws all ${aircraft.triangles} triangles of the aircraft`);
  await orbit(page);
  const frames = await page.evaluate(() => window.inspGui.frameStats());
  console.log(`aircraft frame interval (software GL): median ${frames.median_ms.toFixed(1)} ms, ` +
              `p95 ${frames.p95_ms.toFixed(1)} ms over ${frames.frames} frames`);
  await page.screenshot({path: join(out, 'aircraft.png')});
  check(errors.length === 0, `no page errors (${errors.join('; ')})`);
}

try {
  await main();
} catch (err) {
  console.log(`FAIL ${err.stack || err}`);
  ++failures;
  if (page) {  // what the page showed
    const shown = await page.evaluate(() => ({
      error: document.getElementById('error').textContent,
      state: document.getElementById('mission-state').textContent,
      coverage: document.getElementById('coverage').textContent,
      plan: document.getElementById('plan-info').textContent,
    })).catch(() => ({}));
    console.log('page:', JSON.stringify(shown));
    await page.screenshot({path: join(out, 'failure.png')}).catch(() => {});
  }
} finally {
  if (env) await env.close();
}
console.log(failures === 0 ? 'gui test passed' : `gui test: ${failures} failed`);
process.exit(failures === 0 ? 0 : 1);
