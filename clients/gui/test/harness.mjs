// Shared by the GUI test and the GUI benchmark: inspectord with a ws endpoint, the static
// server for the page, and Debian's Chromium under Playwright.
import {spawn} from 'node:child_process';
import {createServer} from 'node:net';
import {dirname, join, resolve} from 'node:path';
import {fileURLToPath} from 'node:url';
import {chromium} from 'playwright-core';

export const gui = resolve(dirname(fileURLToPath(import.meta.url)), '..');

export function arg(name, fallback) {
  const i = process.argv.indexOf(name);
  return i > 0 ? process.argv[i + 1] : fallback;
}

function freePort() {
  return new Promise((res, rej) => {
    const s = createServer();
    s.listen(0, '127.0.0.1', () => {
      const {port} = s.address();
      s.close(() => res(port));
    });
    s.on('error', rej);
  });
}

// Starts a child and resolves once its output matches `ready`.
function start(command, args, ready) {
  return new Promise((res, rej) => {
    const child = spawn(command, args, {stdio: ['ignore', 'pipe', 'pipe']});
    let seen = '';
    const timer = setTimeout(() => rej(new Error(`${command} not ready: ${seen}`)), 20000);
    const watch = (chunk) => {
      seen += chunk;
      if (ready.test(seen)) {
        clearTimeout(timer);
        res(child);
      }
    };
    child.stdout.on('data', watch);
    child.stderr.on('data', watch);
    child.on('exit', (code) => rej(new Error(`${command} exited (${code}): ${seen}`)));
  });
}

/** inspectord + static server + Chromium; `close()` stops all of them. */
export async function launch(bin) {
  const [tcp, ws, http] = await Promise.all([freePort(), freePort(), freePort()]);
  const env = {endpoint: `tcp://127.0.0.1:${tcp}`, ws: `ws://127.0.0.1:${ws}`, children: []};
  env.children.push(await start(join(bin, 'inspectord'),
                                ['--endpoint', env.endpoint, '--ws-endpoint', env.ws],
                                /inspectord ws on/));
  env.children.push(await start('/usr/bin/python3',
                                ['-m', 'http.server', String(http), '--bind', '127.0.0.1',
                                 '--directory', gui],
                                /Serving HTTP/));
  env.browser = await chromium.launch({
    executablePath: '/usr/bin/chromium',
    args: ['--no-sandbox', '--use-angle=swiftshader', '--enable-unsafe-swiftshader',
           '--disable-background-networking', '--disable-component-update', '--disable-sync',
           '--no-first-run', '--disable-quic'],
  });
  // Software GL: antialiasing off (?aa=0).
  env.url = `http://127.0.0.1:${http}/index.html?server=${env.ws}&aa=0`;
  env.close = async () => {
    if (env.browser) await env.browser.close();
    for (const c of env.children) c.kill('SIGTERM');
  };
  return env;
}

/** Loads a built-in scene from the page and waits until it is drawn. */
export async function loadScene(page, scene) {
  await page.selectOption('#scene', scene);
  await page.click('#load');
  await page.waitForFunction((s) => window.inspGui.world && window.inspGui.world.name === s &&
                                        window.inspGui.view.triangleCount ===
                                            window.inspGui.world.triangles,
                             scene, {timeout: 120000});
  return page.evaluate(() => window.inspGui.world);
}

/** Drags the orbit camera around for `moves` mouse moves. */
export async function orbit(page, moves = 60) {
  await page.mouse.move(700, 400);
  await page.mouse.down();
  for (let i = 0; i < moves; ++i) await page.mouse.move(700 + 5 * (i % 80), 400 + (i % 7), {steps: 2});
  await page.mouse.up();
}
