// The page: connects to inspectord's ws:// endpoint (?server=ws://HOST:PORT, default
// ws://127.0.0.1:5556; ?aa=0 turns antialiasing off for software GL), opens a world of the
// server's (World/List) or creates one from a scene or an uploaded mesh, plans, starts a mission
// the server simulates (or attaches to one a client flies, e.g. insp-sim) and shows it live.
import {readGeoHome, readPlannerOptions} from './plan_form.js';
import {CoveragePlot} from './plot.js';
import {loadApi, Rpc, ZwsSocket} from './rpc.js';
import {MissionScene, STATE} from './scene.js';
import {percentiles} from './stats.js';

const $ = (id) => document.getElementById(id);
const params = new URLSearchParams(location.search);
const serverUrl = params.get('server') || 'ws://127.0.0.1:5556';
const POLL_MS = Number(params.get('poll_ms') || 100);
// Bytes per message for mesh uploads. Larger browser messages stall in libzmq 4.3.4's ws
// transport: one of 186 KB never arrived, and 64 KiB parts stalled once in a few tries.
const UPLOAD_PART = 32 * 1024;
// Planner/Export's formats, as files.
const EXPORT_EXTENSION = {qgc: 'plan', wpl: 'waypoints', csv: 'csv'};

const view = new MissionScene($('view'), {antialias: params.get('aa') !== '0'});
const plot = new CoveragePlot($('plot'));
let rpc = null;
let world = null;     // WorldInfo of what is drawn
let worlds = [];      // WorldInfo of the worlds listed (World/List)
let plan = null;      // {plan_id, json, reply}: reply (PlanReply) and plan_id null for a
                      // mission's plan the page did not make
let watching = null;  // {session, photos, version, timeline, stop}
const watchTimes = [];  // round trips of the last Watch calls (ms)


// For tests and the console: what the page shows.
window.inspGui = {
  view,
  get world() { return world; },
  get worlds() { return worlds; },
  get plan() { return plan; },
  get session() { return watching && watching.session; },
  triangleStates: () => view.triangleStatesFromColours(),
  renderedPixels: () => view.renderedPixels(),
  frameStats: () => view.frameStats(),
  watchStats: () => percentiles(watchTimes),
  last: null,
};

function showError(err) {
  $('error').textContent = err ? String(err.message || err) : '';
  if (err) console.error(err.stack || String(err));
}

// Runs an action from a button: disables it meanwhile, shows errors, never throws.
function action(button, run) {
  $(button).addEventListener('click', async () => {
    $(button).disabled = true;
    showError(null);
    try {
      await run();
    } catch (err) {
      showError(err);
    } finally {
      $(button).disabled = false;
      updateButtons();
    }
  });
}

function updateButtons() {
  $('plan').disabled = !rpc || !world;
  $('start').disabled = !rpc || !world;
  $('export').disabled = !rpc || !plan || !plan.plan_id;
  $('stop').disabled = !watching || !watching.simulated || watching.done;
}

// Elapsed seconds shown while a long call runs; what the element said before if it fails.
async function withTicker(element, label, promise) {
  const before = element.textContent;
  const t0 = performance.now();
  const timer = setInterval(() => {
    element.textContent = `${label}… ${((performance.now() - t0) / 1000).toFixed(0)} s`;
  }, 500);
  try {
    return await promise;
  } catch (err) {
    element.textContent = before;
    throw err;
  } finally {
    clearInterval(timer);
  }
}

// A viewer may look at every world the server lists (ws_viewers_see_all_worlds), but plan and
// fly only its own and the shared ones: another client's private world answers NOT_FOUND, in
// the words of an unknown one. Rethrows `err`, explained when the world is still listed.
async function rethrowExplained(err) {
  if (err.code === 'NOT_FOUND' && world) {
    await refreshWorlds();
    if (worlds.some((w) => w.world_id === world.world_id)) {
      err.message += `\nworld #${world.world_id} is another client's private world: this ` +
          'page may view it but not plan or fly it (create it here, or have its owner create ' +
          'it shared)';
    }
  }
  throw err;
}

function describeWorld(info) {
  $('world-info').textContent =
      `${info.name} #${info.world_id}: ${info.triangles} triangles, ` +
      `${info.surface_area_m2.toFixed(1)} m²${info.closed ? ', closed' : ''}, ` +
      `${info.known_obstacles} obstacles known${info.shared ? ', shared' : ''}` +
      (info.warnings.length ? `\n${info.warnings.join('\n')}` : '');
}

async function showWorld(info) {
  stopWatching();
  world = info;
  plan = null;
  describeWorld(info);
  $('worlds').value = String(info.world_id);  // '' (none picked) when it is not listed
  $('plan-info').textContent = '';
  const mesh = await rpc.call('/insp.v1.World/Mesh', {world_id: info.world_id}, {timeoutMs: 60000});
  view.setMesh(mesh);
  plot.reset();
}

// What Planner/Plan answered (`reply`), or the plan of a mission the page attached to.
function showPlan(json, reply = null) {
  plan = {plan_id: reply ? reply.plan_id : null, json, reply};
  $('plan-info').textContent = reply
      ? `plan ${reply.plan_id}: ${reply.viewpoints} viewpoints, ` +
        `tour ${reply.tour_length_m.toFixed(1)} m\n` +
        `M_gp ${reply.observable_triangles} triangles ` +
        `(${reply.coverage_mesh_pct.toFixed(1)} % of the area), ` +
        `${reply.unobservable_triangles} unobservable; ${reply.planning_time_s.toFixed(1)} s`
      : `the mission's plan: ${json.viewpoints.length} viewpoints, ` +
        `tour ${json.tour_length_m.toFixed(1)} m\n` +
        `M_gp ${json.m_gp.length} triangles (${json.coverage_mesh_pct.toFixed(1)} % of the area)`;
  view.setPlan(json);
  const states = new Uint8Array(world.triangles).fill(STATE.UNOBSERVABLE);
  for (const t of json.m_gp) states[t] = STATE.TO_DO;
  view.setTriangleStates(states);
}

async function connect() {
  try {
    const root = await loadApi(window.protobuf);
    const socket = await new ZwsSocket(serverUrl).open();
    rpc = new Rpc(root, socket);
    socket.onclose = () => {
      $('status').textContent = `disconnected from ${serverUrl}`;
      $('status').className = 'status bad';
      rpc = null;
      updateButtons();
    };
    const health = await rpc.call('/insp.v1.Health/Check', {});
    $('status').textContent = `connected to ${serverUrl} (API v${health.api_version})`;
    $('status').className = 'status ok';
    await refreshWorlds();
    try {
      await showWorld(await rpc.call('/insp.v1.World/Info', {}));
    } catch (err) {
      if (err.code !== 'FAILED_PRECONDITION') throw err;  // no world loaded yet
    }
    await refreshMissions();
  } catch (err) {
    $('status').textContent = `not connected: ${err.message}`;
    $('status').className = 'status bad';
  }
  updateButtons();
}

// The worlds this page may see (its own, the shared ones and, as a viewer, other clients'),
// oldest first.
async function refreshWorlds() {
  worlds = (await rpc.call('/insp.v1.World/List', {})).worlds;
  const select = $('worlds');
  const chosen = select.value;  // kept when still listed
  select.length = 1;
  for (const w of worlds) {
    const option = document.createElement('option');
    option.value = String(w.world_id);
    option.textContent = `${w.name} #${w.world_id}: ${w.triangles} triangles` +
        `${w.shared ? ', shared' : ''}`;
    select.appendChild(option);
  }
  const listed = (id) => worlds.some((w) => String(w.world_id) === id);
  const drawn = world ? String(world.world_id) : '';
  select.value = listed(chosen) ? chosen : listed(drawn) ? drawn : '';
}

// World/Create from `source` (CreateWorldRequest's scene or mesh), listed and drawn.
async function createWorld(source, label, timeoutMs) {
  const info = await withTicker($('world-info'), label, rpc.call('/insp.v1.World/Create', {
    ...source,
    shared: $('shared').checked,
  }, {timeoutMs}));
  await refreshWorlds();
  await showWorld(info);
}

action('refresh-worlds', refreshWorlds);

action('open-world', async () => {
  const id = $('worlds').value;
  if (!id) throw new Error('pick a world to open');
  await showWorld(await rpc.call('/insp.v1.World/Info', {world_id: id}));
});

action('load', async () => {
  const scene = {scene: $('scene').value, obstacles_known: $('obstacles-known').checked};
  await createWorld({scene}, 'loading', 120000);
});

action('upload', async () => {
  const file = $('mesh-file').files[0];
  if (!file) throw new Error('choose a mesh file first');
  const dot = file.name.lastIndexOf('.');
  const format = dot >= 0 ? file.name.slice(dot + 1).toLowerCase() : '';
  const data = new Uint8Array(await file.arrayBuffer());
  const request = {format, units: $('units').value, up_axis: 'auto', name: file.name};
  if (data.length <= UPLOAD_PART) {
    request.data = data;
  } else {  // in parts: larger WebSocket messages do not reach libzmq's ws transport whole
    request.upload_id = `gui-${Date.now().toString(36)}-${Math.random().toString(36).slice(2, 8)}`;
    for (let offset = 0; offset < data.length; offset += UPLOAD_PART) {
      $('world-info').textContent =
          `sending ${file.name}… ${Math.round((100 * offset) / data.length)} %`;
      await rpc.call('/insp.v1.World/UploadPart', {
        upload_id: request.upload_id,
        offset,
        data: data.subarray(offset, offset + UPLOAD_PART),
      });
    }
  }
  await createWorld({mesh: request}, `loading ${file.name}`, 300000);
});

action('plan', async () => {
  const options = readPlannerOptions($('plan-panel'));  // before anything is sent
  const request = {world_id: world.world_id, options};
  const reply = await withTicker($('plan-info'), 'planning',
                                 rpc.call('/insp.v1.Planner/Plan', request, {timeoutMs: 3600000})
                                     .catch(rethrowExplained));
  showPlan(JSON.parse(reply.plan_json), reply);
});

// The export as a file the browser saves.
action('export', async () => {
  const format = $('export-format').value;
  const home = readGeoHome($('home-lat'), $('home-lon'), $('home-alt'));
  const reply = await rpc.call('/insp.v1.Planner/Export', {plan_id: plan.plan_id, format, ...home});
  const link = document.createElement('a');
  link.href = URL.createObjectURL(new Blob([reply.text], {type: 'text/plain'}));
  link.download = `insp-plan-${plan.plan_id}.${EXPORT_EXTENSION[format]}`;
  document.body.appendChild(link);
  link.click();
  link.remove();
  setTimeout(() => URL.revokeObjectURL(link.href), 60000);  // once the browser has read it
});

// On the page's plan, if it has one (else the server plans the world with default options).
action('start', async () => {
  const flown = plan && plan.plan_id ? plan : null;
  const started = await withTicker($('mission-state'), 'starting',
                                   rpc.call('/insp.v1.Mission/Start', {
                                     method: $('method').value,
                                     plan_id: flown ? flown.plan_id : 0,
                                     world_id: world ? world.world_id : 0,
                                     simulate: true,
                                     speed: Number($('speed').value),
                                   }, {timeoutMs: 3600000}).catch(rethrowExplained));
  await watch(started.session, flown);
  await refreshMissions();
});

action('stop', async () => {
  if (watching) await rpc.call('/insp.v1.Mission/Stop', {}, {session: watching.session});
});

action('refresh', refreshMissions);

action('attach', async () => {
  const session = $('missions').value;
  if (!session) throw new Error('pick a mission to attach to');
  await watch(session);
  await refreshWorlds();  // the mission's world may be new to the list
});

async function refreshMissions() {
  const list = await rpc.call('/insp.v1.Mission/List', {});
  const select = $('missions');
  const chosen = select.value;  // kept when still listed
  select.length = 1;
  for (const m of list.missions) {
    const option = document.createElement('option');
    option.value = m.session;
    option.textContent = `${m.scene} ${m.method}${m.simulated ? ' (server)' : ''} ` +
        `${m.coverage_gp_pct.toFixed(0)} % ${m.state || (m.done ? 'done' : '')}`;
    select.appendChild(option);
  }
  select.value = list.missions.some((m) => m.session === chosen) ? chosen : '';
}

function stopWatching() {
  if (watching) watching.stop = true;
  watching = null;
  updateButtons();
}

// `planned`: the page's plan the mission was started on (null: attached to one).
async function watch(session, planned = null) {
  stopWatching();
  const w = {session, photos: 0, version: 0, timeline: 0, stop: false, done: false};
  const first = await rpc.call('/insp.v1.Mission/Watch', {with_plan: true}, {session});
  if (!world || first.world_id !== world.world_id) {
    await showWorld(await rpc.call('/insp.v1.World/Info', {world_id: first.world_id}));
    if (String(world.world_id) !== String(first.world_id))
      throw new Error('that mission flies a world that is no longer loaded on the server');
  }
  showPlan(JSON.parse(first.plan_json), planned && planned.reply);
  view.resetMission();
  plot.reset();
  window.inspGui.last = null;  // what the page shows is this mission's from now on
  watching = w;
  w.simulated = first.simulated;
  updateButtons();
  const poll = async () => {
    while (!w.stop && rpc) {
      const t0 = performance.now();
      let r;
      try {
        r = await rpc.call('/insp.v1.Mission/Watch', {
          photos_seen: w.photos,
          triangles_version: w.version,
          timeline_seen: w.timeline,
        }, {session});
      } catch (err) {
        showError(err);
        break;
      }
      watchTimes.push(performance.now() - t0);
      if (watchTimes.length > 1000) watchTimes.shift();
      if (w.stop) break;
      show(w, r);
      if (r.done) break;
      await new Promise((resolve) => setTimeout(resolve, Math.max(0, POLL_MS - (performance.now() - t0))));
    }
    w.done = true;
    updateButtons();
  };
  poll();
}

// "drone 1 of 2 (fleet 3f2a…): drone 0 flying, sortie 2 of 3 · …" for a fleet's sortie.
function fleetText(r) {
  const others = r.fleet_drones.map((d) => {
    const what = !d.known ? 'lost' : d.flying ? 'flying' : 'on its pad';
    return `drone ${d.drone} ${what}, ${d.sorties_flown} of ${d.sorties_flown + d.sorties_left} sorties`;
  });
  return `drone ${r.drone} of ${r.fleet_drones.length} (fleet ${r.fleet.slice(0, 8)}): ` +
      others.join(' · ');
}

function show(w, r) {
  window.inspGui.last = r;
  if (r.triangle_states.length) view.setTriangleStates(r.triangle_states);
  w.version = r.triangles_version;
  view.addPhotos(r.new_photos);
  w.photos += r.new_photos.length;
  plot.add(r.new_timeline);
  w.timeline = r.timeline;
  // Learned obstacles add up, and a sensed one's refit changes its shape: redrawn on either.
  const obstacles = JSON.stringify([r.known_obstacles.map((e) => [e.centre, e.radii, e.rpy]),
                                    r.truth_obstacles.length]);
  if (obstacles !== w.obstacles) {
    view.setObstacles(r.known_obstacles, r.truth_obstacles);
    w.obstacles = obstacles;
  }
  if (r.time_s > 0 || r.photos > 0) view.setDrone(r.state, r.predicted);
  if (r.scan_points.length || view.scanPoints) view.setScan(r.scan_points);
  // A reply made while the fleet re-plans has no fleet_drones: the last ones stay shown.
  if (r.fleet_drones.length) {
    view.setFleet(r.fleet_drones, r.drone);
    $('fleet').textContent = fleetText(r);
  } else if (!r.fleet) {
    $('fleet').textContent = '—';
  }
  $('coverage').textContent = `${r.coverage_gp_pct.toFixed(1)} %`;
  $('coverage-feasible').textContent = `${r.coverage_feasible_pct.toFixed(1)} %`;
  $('segment').textContent = `${Math.min(r.segment + 1, r.segments)} of ${r.segments}`;
  $('elapsed').textContent = `${r.time_s.toFixed(1)} s`;
  $('solve').textContent = `${(1000 * r.solve_time_s).toFixed(1)} ms`;
  $('photos').textContent = String(r.photos);
  $('obstacles').textContent = `${view.knownObstacles} / ${view.unknownObstacles}`;
  $('scan').textContent = view.scanPoints ? `${view.scanPoints} returns shown` : '—';
  $('mission-state').textContent = r.done ? `done: ${r.end}` : `flying (${r.method})`;
}

connect();
