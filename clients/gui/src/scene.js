// The 3D view: the mesh coloured per triangle, the tour, obstacles, the drone with its
// predicted trajectory and the photos taken. ENU metres, z up.
import * as THREE from 'three';
import {OrbitControls} from 'three/addons/controls/OrbitControls.js';

import {percentiles} from './stats.js';

// Per TriangleState (mission.proto), plus "no plan yet".
export const STATE = {UNOBSERVABLE: 0, TO_DO: 1, COVERED: 2, INFEASIBLE: 3, UNPLANNED: 4};
export const PALETTE = {
  [STATE.UNOBSERVABLE]: new THREE.Color(0x4a4f57),
  [STATE.TO_DO]: new THREE.Color(0xe0a030),
  [STATE.COVERED]: new THREE.Color(0x2fbf5a),
  [STATE.INFEASIBLE]: new THREE.Color(0xd8333a),
  [STATE.UNPLANNED]: new THREE.Color(0xb8bec8),
};

function stateOfColour(r, g, b) {
  let best = STATE.UNPLANNED;
  let bestDistance = Infinity;
  for (const [state, c] of Object.entries(PALETTE)) {
    const d = (c.r - r) ** 2 + (c.g - g) ** 2 + (c.b - b) ** 2;
    if (d < bestDistance) [best, bestDistance] = [Number(state), d];
  }
  return best;
}

function vec(v) {
  return new THREE.Vector3(v.x, v.y, v.z);
}

// A camera pose's viewing direction (pitch positive down).
function viewDirection(yaw, pitch) {
  return new THREE.Vector3(Math.cos(pitch) * Math.cos(yaw), Math.cos(pitch) * Math.sin(yaw),
                           -Math.sin(pitch));
}

export class MissionScene {
  constructor(container, {antialias = true} = {}) {
    this.container = container;
    this.renderer = new THREE.WebGLRenderer({antialias});
    this.renderer.setPixelRatio(window.devicePixelRatio);
    container.appendChild(this.renderer.domElement);
    this.scene = new THREE.Scene();
    this.scene.background = new THREE.Color(0x1c2027);
    this.camera = new THREE.PerspectiveCamera(50, 1, 0.05, 2000);
    this.camera.up.set(0, 0, 1);
    this.camera.position.set(15, -15, 12);
    this.controls = new OrbitControls(this.camera, this.renderer.domElement);
    this.controls.enableDamping = true;
    this.scene.add(new THREE.HemisphereLight(0xffffff, 0x404040, 1.6));
    const sun = new THREE.DirectionalLight(0xffffff, 1.4);
    sun.position.set(0.4, -0.6, 1);
    this.scene.add(sun);
    this.grid = new THREE.GridHelper(100, 50, 0x3a4150, 0x2a303a);
    this.grid.rotation.x = Math.PI / 2;  // the ground plane z = 0
    this.scene.add(this.grid);
    this.groups = {};
    for (const name of ['mesh', 'tour', 'obstacles', 'photos', 'drone', 'scan', 'fleet']) {
      this.groups[name] = new THREE.Group();
      this.scene.add(this.groups[name]);
    }
    this.drone = new THREE.Mesh(new THREE.SphereGeometry(0.375, 20, 12),
                                new THREE.MeshLambertMaterial({color: 0x49a6ff}));
    this.drone.visible = false;
    this.groups.drone.add(this.drone);
    this.predicted = new THREE.Line(new THREE.BufferGeometry(),
                                    new THREE.LineBasicMaterial({color: 0x7fd0ff}));
    this.groups.drone.add(this.predicted);
    this.photoDots = [];
    this.photoRays = [];
    this.frameTimes = [];
    new ResizeObserver(() => this.resize()).observe(container);
    this.resize();
    const loop = (t) => {
      if (this.lastFrame !== undefined) {
        this.frameTimes.push(t - this.lastFrame);
        if (this.frameTimes.length > 2000) this.frameTimes.shift();
      }
      this.lastFrame = t;
      this.controls.update();
      this.renderer.render(this.scene, this.camera);
      requestAnimationFrame(loop);
    };
    requestAnimationFrame(loop);
  }

  resize() {
    const w = Math.max(1, this.container.clientWidth);
    const h = Math.max(1, this.container.clientHeight);
    this.renderer.setSize(w, h);
    this.camera.aspect = w / h;
    this.camera.updateProjectionMatrix();
  }

  static clear(group) {
    for (const child of [...group.children]) {
      group.remove(child);
      child.traverse((o) => {
        if (o.geometry) o.geometry.dispose();
        if (o.material) o.material.dispose();
      });
    }
  }

  /** The mesh from World/Mesh: float32 vertices, uint32 triangles (little-endian bytes). */
  setMesh(reply) {
    MissionScene.clear(this.groups.mesh);
    const v = new Float32Array(reply.vertices.slice().buffer);
    const f = new Uint32Array(reply.triangles.slice().buffer);
    const n = f.length / 3;
    // One vertex per triangle corner, so each triangle has its own colour and flat normal.
    const positions = new Float32Array(9 * n);
    for (let i = 0; i < 3 * n; ++i) positions.set(v.subarray(3 * f[i], 3 * f[i] + 3), 3 * i);
    const geometry = new THREE.BufferGeometry();
    geometry.setAttribute('position', new THREE.BufferAttribute(positions, 3));
    geometry.setAttribute('color', new THREE.BufferAttribute(new Float32Array(9 * n), 3));
    geometry.computeVertexNormals();
    geometry.computeBoundingBox();
    this.mesh = new THREE.Mesh(geometry, new THREE.MeshLambertMaterial({
      vertexColors: true,
      side: THREE.DoubleSide,
    }));
    this.groups.mesh.add(this.mesh);
    this.triangleCount = n;
    this.setTriangleStates(new Uint8Array(n).fill(STATE.UNPLANNED));
    this.setObstacles(reply.known_obstacles, []);
    this.setPlan(null);
    this.resetMission();
    this.frame(geometry.boundingBox);
  }

  frame(box) {
    const centre = box.getCenter(new THREE.Vector3());
    const size = box.getSize(new THREE.Vector3()).length();
    this.controls.target.copy(centre);
    this.camera.position.copy(centre).add(new THREE.Vector3(0.8, -1.0, 0.6).multiplyScalar(0.75 * size));
    this.camera.far = Math.max(100, 20 * size);
    this.camera.updateProjectionMatrix();
    this.grid.position.set(centre.x, centre.y, 0);
    this.grid.scale.setScalar(Math.max(1, size / 50));
  }

  /** One TriangleState per triangle. */
  setTriangleStates(states) {
    if (!this.mesh || states.length !== this.triangleCount) return false;
    const colour = this.mesh.geometry.getAttribute('color');
    const a = colour.array;
    for (let t = 0; t < states.length; ++t) {
      const c = PALETTE[states[t]] || PALETTE[STATE.UNPLANNED];
      for (let k = 0; k < 3; ++k) {
        a[9 * t + 3 * k] = c.r;
        a[9 * t + 3 * k + 1] = c.g;
        a[9 * t + 3 * k + 2] = c.b;
      }
    }
    colour.needsUpdate = true;
    return true;
  }

  /** The state each triangle's colour in the scene stands for (read back from the buffer). */
  triangleStatesFromColours() {
    if (!this.mesh) return [];
    const a = this.mesh.geometry.getAttribute('color').array;
    const out = new Array(this.triangleCount);
    for (let t = 0; t < this.triangleCount; ++t) out[t] = stateOfColour(a[9 * t], a[9 * t + 1], a[9 * t + 2]);
    return out;
  }

  /** Renders once and counts the pixels that show each state's hue (covered: green). */
  renderedPixels() {
    this.renderer.render(this.scene, this.camera);
    const gl = this.renderer.getContext();
    const w = gl.drawingBufferWidth;
    const h = gl.drawingBufferHeight;
    const pixels = new Uint8Array(4 * w * h);
    gl.readPixels(0, 0, w, h, gl.RGBA, gl.UNSIGNED_BYTE, pixels);
    let green = 0;
    let orange = 0;
    for (let i = 0; i < pixels.length; i += 4) {
      const [r, g, b] = [pixels[i], pixels[i + 1], pixels[i + 2]];
      if (g > r + 40 && g > b + 40) ++green;
      if (r > g + 30 && g > b + 40) ++orange;
    }
    return {width: w, height: h, green, orange};
  }

  /** The plan (its JSON): tour edges (detours in a second colour) and viewpoints. */
  setPlan(plan) {
    MissionScene.clear(this.groups.tour);
    if (!plan) return;
    const straight = [];
    const detour = [];
    for (const e of plan.edges) {
      const into = e.detour ? detour : straight;
      for (let i = 0; i + 1 < e.path.length; ++i) into.push(...e.path[i], ...e.path[i + 1]);
    }
    for (const [points, colour] of [[straight, 0xd7dde8], [detour, 0xff7de9]]) {
      const g = new THREE.BufferGeometry();
      g.setAttribute('position', new THREE.Float32BufferAttribute(points, 3));
      this.groups.tour.add(new THREE.LineSegments(g, new THREE.LineBasicMaterial({color: colour})));
    }
    const cone = new THREE.ConeGeometry(0.18, 0.45, 10);
    cone.rotateZ(-Math.PI / 2);  // the apex along +x: the viewing direction
    const views = new THREE.InstancedMesh(cone, new THREE.MeshLambertMaterial({color: 0xffe066}),
                                          Math.max(1, plan.viewpoints.length));
    const m = new THREE.Matrix4();
    const q = new THREE.Quaternion();
    plan.viewpoints.forEach((v, i) => {
      const d = viewDirection(v.yaw_deg * Math.PI / 180, v.pitch_deg * Math.PI / 180);
      q.setFromUnitVectors(new THREE.Vector3(1, 0, 0), d);
      m.compose(new THREE.Vector3(...v.position), q, new THREE.Vector3(1, 1, 1));
      views.setMatrixAt(i, m);
    });
    views.count = plan.viewpoints.length;
    this.groups.tour.add(views);
    // Frame the mesh and the whole tour.
    const box = this.mesh.geometry.boundingBox.clone();
    for (const e of plan.edges) for (const p of e.path) box.expandByPoint(new THREE.Vector3(...p));
    this.frame(box);
  }

  /** Known obstacles solid, the simulated world's not yet known ones as wireframes. */
  setObstacles(known, truth) {
    MissionScene.clear(this.groups.obstacles);
    const same = (a, b) => ['x', 'y', 'z'].every((k) => Math.abs(a.centre[k] - b.centre[k]) < 1e-6);
    const add = (e, material) => {
      const s = new THREE.Mesh(new THREE.SphereGeometry(1, 24, 16), material);
      s.position.copy(vec(e.centre));
      s.scale.copy(vec(e.radii));
      s.rotation.set(e.rpy.x, e.rpy.y, e.rpy.z, 'ZYX');  // R = Rz(yaw) Ry(pitch) Rx(roll)
      this.groups.obstacles.add(s);
    };
    for (const e of known)
      add(e, new THREE.MeshLambertMaterial({color: 0xc04848, transparent: true, opacity: 0.75}));
    for (const e of truth.filter((t) => !known.some((k) => same(k, t))))
      add(e, new THREE.MeshBasicMaterial({color: 0x9098a8, wireframe: true}));
    this.knownObstacles = known.length;
    this.unknownObstacles = this.groups.obstacles.children.length - known.length;
  }

  /**
   * The latest range scan of a sensed mission: its returns (little-endian float32 x, y, z, as
   * RangeScan.points) as small dots; none clears it. Its count is `scanPoints`.
   */
  setScan(bytes) {
    MissionScene.clear(this.groups.scan);
    const n = bytes ? Math.floor(bytes.length / 12) : 0;
    this.scanPoints = n;
    if (n === 0) return;
    const data = new DataView(bytes.buffer, bytes.byteOffset, 12 * n);
    const xyz = new Float32Array(3 * n);
    for (let i = 0; i < 3 * n; ++i) xyz[i] = data.getFloat32(4 * i, true);
    const g = new THREE.BufferGeometry();
    g.setAttribute('position', new THREE.BufferAttribute(xyz, 3));
    this.groups.scan.add(new THREE.Points(
        g, new THREE.PointsMaterial({color: 0x3ad0c0, size: 3, sizeAttenuation: false})));
  }

  /**
   * A fleet's other drones (WatchReply.fleet_drones, but `self`, which setDrone draws): each one
   * flying as a sphere with its predicted path, its pad as a square; a lost one only its pad.
   * `fleetDrones` counts the spheres, `fleetPads` the pads.
   */
  setFleet(drones, self) {
    MissionScene.clear(this.groups.fleet);
    this.fleetDrones = 0;
    this.fleetPads = 0;
    for (const d of drones) {
      const pad = new THREE.Mesh(new THREE.PlaneGeometry(0.8, 0.8),
                                 new THREE.MeshBasicMaterial({color: 0x8a7cff, side: THREE.DoubleSide}));
      pad.position.copy(vec(d.pad)).setZ(0.01);
      this.groups.fleet.add(pad);
      ++this.fleetPads;
      if (d.drone === self || !d.known) continue;
      const sphere = new THREE.Mesh(new THREE.SphereGeometry(0.375, 16, 10),
                                    new THREE.MeshLambertMaterial({color: 0xb48cff}));
      sphere.position.copy(vec(d.position));
      sphere.userData = {drone: d.drone, flying: d.flying};
      this.groups.fleet.add(sphere);
      ++this.fleetDrones;
      if (d.predicted.length > 1) {
        this.groups.fleet.add(new THREE.Line(new THREE.BufferGeometry().setFromPoints(d.predicted.map(vec)),
                                             new THREE.LineBasicMaterial({color: 0xd2bcff})));
      }
    }
  }

  /** The other drones' spheres as drawn: {drone, flying, position}. */
  fleetShown() {
    return this.groups.fleet.children.filter((o) => o.userData && o.userData.drone !== undefined)
        .map((o) => ({...o.userData, position: {x: o.position.x, y: o.position.y, z: o.position.z}}));
  }

  resetMission() {
    MissionScene.clear(this.groups.fleet);
    this.fleetDrones = 0;
    this.fleetPads = 0;
    MissionScene.clear(this.groups.scan);
    this.scanPoints = 0;
    MissionScene.clear(this.groups.photos);
    this.photoDots = [];
    this.photoRays = [];
    this.drone.visible = false;
    this.predicted.geometry.dispose();
    this.predicted.geometry = new THREE.BufferGeometry();
  }

  setDrone(state, predicted) {
    this.drone.visible = true;
    this.drone.position.copy(vec(state.position));
    this.predicted.geometry.dispose();
    this.predicted.geometry = new THREE.BufferGeometry().setFromPoints(predicted.map(vec));
  }

  /** Photos as a dot with a short line along the camera's view (one draw call each). */
  addPhotos(photos) {
    if (photos.length === 0) return;
    for (const p of photos) {
      const at = vec(p.pose.position);
      const d = viewDirection(p.pose.yaw, p.pose.pitch).multiplyScalar(0.8).add(at);
      this.photoDots.push(at.x, at.y, at.z);
      this.photoRays.push(at.x, at.y, at.z, d.x, d.y, d.z);
    }
    MissionScene.clear(this.groups.photos);
    const g = new THREE.BufferGeometry();
    g.setAttribute('position', new THREE.Float32BufferAttribute(this.photoDots, 3));
    this.groups.photos.add(new THREE.Points(
        g, new THREE.PointsMaterial({color: 0xffffff, size: 4, sizeAttenuation: false})));
    const r = new THREE.BufferGeometry();
    r.setAttribute('position', new THREE.Float32BufferAttribute(this.photoRays, 3));
    this.groups.photos.add(
        new THREE.LineSegments(r, new THREE.LineBasicMaterial({color: 0xffffff})));
  }

  /** Frame intervals over the last frames (ms). */
  frameStats() {
    const {count, ...rest} = percentiles(this.frameTimes);
    return {frames: count, ...rest};
  }

  resetFrameStats() {
    this.frameTimes = [];
  }
}
