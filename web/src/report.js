// swarmpc report.html: the 3D replay (three.js), the metrics table and the plots. Reads the
// run from the page's <script id="swarmpc-data" type="application/json"> block; makes no
// network request. A test hook lives at window.swarmpcReport.
import * as THREE from 'three';
import { OrbitControls } from 'three/examples/jsm/controls/OrbitControls.js';
import { Plot, lineLayer, finiteRange, hull2d } from './plots.js';

// ---------- data -------------------------------------------------------------------------------
function bytes(b64) {
  const bin = atob(b64);
  const out = new Uint8Array(bin.length);
  for (let i = 0; i < bin.length; ++i) out[i] = bin.charCodeAt(i);
  return out;
}
const f32 = (b64) => new Float32Array(bytes(b64).buffer);

const data = JSON.parse(document.getElementById('swarmpc-data').textContent);
const N = data.agents.length;
const K = data.ticks;
const time = f32(data.time);
const pos = f32(data.position); // [K][N][3]
const speed = f32(data.speed);
const rotorFraction = f32(data.rotor_fraction);
const saturated = bytes(data.saturated);
const minAgent = f32(data.min_agent_clearance);
const minObstacle = f32(data.min_obstacle_clearance);
const stepWall = f32(data.step_wall_ms);
const solveMax = f32(data.solve_ms_max);
const H = data.horizon_steps;
const horizonQ = new Int8Array(bytes(data.horizon).buffer);
const horizonLen = bytes(data.horizon_length);
const t0 = K > 0 ? time[0] : 0;
const tEnd = K > 0 ? time[K - 1] : 0;
const dt = data.scenario.dt || 0.1;

// ---------- page -------------------------------------------------------------------------------
const $ = (id) => document.getElementById(id);
document.title = `swarmpc: ${data.scenario.name}`;
$('title').textContent = data.scenario.name;
$('subtitle').textContent =
  `${data.scenario.controller} controller · ${N} drone${N === 1 ? '' : 's'} · ` +
  `${data.scenario.vehicle} · ${(tEnd - t0 + dt).toFixed(1)} s`;
$('description').textContent = data.scenario.description || '';

function metricsTable() {
  const m = data.metrics || {};
  const num = (v, unit = '', digits = 3) =>
    v === null || v === undefined ? 'n/a' : typeof v === 'number' ? `${+v.toFixed(digits)}${unit}` : String(v);
  const st = (s) => (s ? `${num(s.p50, '', 2)} / ${num(s.p95, '', 2)} / ${num(s.max, '', 2)}` : 'n/a');
  const rows = [
    ['reached goal', `${m.reached ?? '?'} / ${m.agents ?? N}${m.all_reached ? ' (all)' : ''}`],
    ['makespan', num(m.makespan_s, ' s', 2)],
    ['collisions', num(m.collisions, '', 0), m.collisions > 0 ? 'bad' : 'good'],
    ['min agent clearance', num(m.min_agent_clearance_m, ' m')],
    ['min obstacle clearance', num(m.min_obstacle_clearance_m, ' m')],
    ['solver failures', num(m.solver_failures, '', 0), m.solver_failures > 0 ? 'bad' : ''],
    ['solve time p50 / p95 / max', st(m.solve_time_ms) + ' ms'],
    ['step wall p50 / p95 / max', st(m.step_wall_ms) + ' ms'],
    ['solves', num(m.solve_time_ms?.count, '', 0)],
    ['saturated commands', num(m.saturated_commands, '', 0)],
    ['simulated / wall', `${num(m.sim_time_s, ' s', 1)} / ${num(m.wall_time_s, ' s', 2)}`],
    ['real-time factor', num(m.real_time_factor, '', 2)],
    ['seed', num(m.seed, '', 0)],
  ];
  const table = $('metrics');
  for (const [k, v, cls] of rows) {
    const tr = table.insertRow();
    tr.insertCell().textContent = k;
    const td = tr.insertCell();
    td.textContent = v;
    if (cls) td.className = cls;
  }
  if (N > 12) $('agents-details').open = false;
  const agents = $('agents');
  const results = new Map((m.agent_results || []).map((a) => [a.name, a]));
  data.agents.forEach((a) => {
    const r = results.get(a.name) || {};
    const tr = agents.insertRow();
    const sw = tr.insertCell();
    sw.innerHTML = `<span class="swatch" style="background:${a.color}"></span>`;
    tr.insertCell().textContent = a.name;
    tr.insertCell().textContent = r.reached ? 'yes' : r.reached === false ? 'no' : '?';
    tr.insertCell().textContent = num(r.arrival_time_s, ' s', 2);
    tr.insertCell().textContent = num(r.final_distance_m, ' m');
  });
}
metricsTable();

// ---------- 3D scene ---------------------------------------------------------------------------
const viewport = $('viewport');
// Software rasterisers (SwiftShader, llvmpipe: headless browsers, machines without a GPU) pay
// dearly for multisampling: they render without it.
function softwareGl() {
  try {
    const gl = document.createElement('canvas').getContext('webgl');
    const ext = gl && gl.getExtension('WEBGL_debug_renderer_info');
    const name = ext ? gl.getParameter(ext.UNMASKED_RENDERER_WEBGL) : '';
    gl?.getExtension('WEBGL_lose_context')?.loseContext();
    return /swiftshader|llvmpipe|software/i.test(name);
  } catch {
    return false;
  }
}
const software = softwareGl();
const renderer = new THREE.WebGLRenderer({ canvas: $('scene'), antialias: !software });
renderer.setPixelRatio(software ? 1 : Math.min(window.devicePixelRatio || 1, 2));
const scene = new THREE.Scene();
scene.background = new THREE.Color(0xf4f5f7);
const camera = new THREE.PerspectiveCamera(40, 1, 0.05, 2000);
camera.up.set(0, 0, 1);
scene.add(new THREE.HemisphereLight(0xffffff, 0x8890a0, 2.0));
const sun = new THREE.DirectionalLight(0xffffff, 1.2);
sun.position.set(0.4, -0.6, 1.0);
scene.add(sun);

// Extent of everything drawn.
const box = new THREE.Box3();
for (let i = 0; i < pos.length; i += 3) box.expandByPoint(new THREE.Vector3(pos[i], pos[i + 1], pos[i + 2]));
for (const a of data.agents) {
  box.expandByPoint(new THREE.Vector3(...a.start));
  box.expandByPoint(new THREE.Vector3(...a.goal));
}
for (const o of data.world.obstacles) for (const v of o.vertices) box.expandByPoint(new THREE.Vector3(...v));
if (box.isEmpty()) box.set(new THREE.Vector3(-1, -1, 0), new THREE.Vector3(1, 1, 1));
const floorZ = Math.min(box.min.z, data.world.bounds_min[2]);
const centre = box.getCenter(new THREE.Vector3());
const size = box.getSize(new THREE.Vector3());
const span = Math.max(size.x, size.y, size.z, 2);

// Floor grid at the bottom of the flight volume.
{
  const gridSize = Math.ceil((Math.max(size.x, size.y) + 4) / 2) * 2;
  const grid = new THREE.GridHelper(gridSize, gridSize, 0xb8bcc6, 0xdcdfe5);
  grid.rotation.x = Math.PI / 2;
  grid.position.set(Math.round(centre.x), Math.round(centre.y), floorZ);
  scene.add(grid);
  const axes = new THREE.AxesHelper(1);
  axes.position.set(0, 0, floorZ + 0.001);
  scene.add(axes);
}

// Obstacles: convex polytopes as solids with their edges.
// Lambert shading: cheap per pixel, which software rasterisers need.
const obstacleMaterial = new THREE.MeshLambertMaterial({
  color: 0x7a889c, transparent: true, opacity: 0.88,
  polygonOffset: true, polygonOffsetFactor: 1, polygonOffsetUnits: 1,
});
for (const o of data.world.obstacles) {
  const tri = [];
  for (const f of o.faces) {
    for (let k = 1; k + 1 < f.length; ++k) tri.push(...o.vertices[f[0]], ...o.vertices[f[k]], ...o.vertices[f[k + 1]]);
  }
  const g = new THREE.BufferGeometry();
  g.setAttribute('position', new THREE.Float32BufferAttribute(tri, 3));
  g.computeVertexNormals();
  const mesh = new THREE.Mesh(g, obstacleMaterial);
  mesh.name = 'obstacle';
  scene.add(mesh);
  scene.add(new THREE.LineSegments(new THREE.EdgesGeometry(g, 20), new THREE.LineBasicMaterial({ color: 0x3c4452 })));
}

function shapeGeometry(shape) {
  if (shape.type === 'prism') {
    const g = new THREE.CylinderGeometry(shape.radius, shape.radius, 2 * shape.half_height, shape.sides, 1);
    g.rotateX(Math.PI / 2);
    return g;
  }
  const g = new THREE.SphereGeometry(1, 20, 14);
  if (shape.type === 'ellipsoid') g.scale(...shape.radii);
  else g.scale(shape.radius, shape.radius, shape.radius);
  return g;
}

// Drones, goals, trails and horizons. Instanced meshes and merged line buffers keep the draw
// calls few (about one per drone, for its trail), which software renderers need.
const droneGroup = new THREE.Group();
droneGroup.name = 'drones';
scene.add(droneGroup);
const colors = data.agents.map((a) => new THREE.Color(a.color));
const dronePositionsNow = data.agents.map(() => new THREE.Vector3());
const matrix = new THREE.Matrix4();
const coreMesh = new THREE.InstancedMesh(new THREE.SphereGeometry(1, 12, 8), new THREE.MeshLambertMaterial(), Math.max(1, N));
coreMesh.count = N;
coreMesh.name = 'drone-cores';
coreMesh.frustumCulled = false;
const coreScale = data.agents.map((a) => {
  const r = a.shape.type === 'sphere' ? a.shape.radius : 0.2;
  return Math.max(0.04, Math.min(0.1, r * 0.35));
});
colors.forEach((c, i) => coreMesh.setColorAt(i, c));
droneGroup.add(coreMesh);
// Safety shapes: one instanced mesh per distinct shape.
const hullMeshes = [];
{
  const byShape = new Map();
  data.agents.forEach((a, i) => {
    const key = JSON.stringify(a.shape);
    if (!byShape.has(key)) byShape.set(key, { shape: a.shape, agents: [] });
    byShape.get(key).agents.push(i);
  });
  for (const { shape, agents } of byShape.values()) {
    const mesh = new THREE.InstancedMesh(
      shapeGeometry(shape),
      new THREE.MeshLambertMaterial({ transparent: true, opacity: 0.28, depthWrite: false }),
      agents.length,
    );
    mesh.name = 'drone-shapes';
    mesh.frustumCulled = false;
    agents.forEach((i, j) => mesh.setColorAt(j, colors[i]));
    hullMeshes.push({ mesh, agents });
    droneGroup.add(mesh);
  }
}
{
  const goals = new THREE.InstancedMesh(new THREE.OctahedronGeometry(0.12), new THREE.MeshBasicMaterial({ wireframe: true }), Math.max(1, N));
  goals.count = N;
  data.agents.forEach((a, i) => {
    goals.setMatrixAt(i, matrix.makeTranslation(a.goal[0], a.goal[1], a.goal[2]));
    goals.setColorAt(i, colors[i]);
  });
  scene.add(goals);
}
const trails = data.agents.map((a, i) => {
  const trailPositions = new Float32Array(K * 3);
  for (let k = 0; k < K; ++k) for (let c = 0; c < 3; ++c) trailPositions[3 * k + c] = pos[(k * N + i) * 3 + c];
  const g = new THREE.BufferGeometry();
  g.setAttribute('position', new THREE.BufferAttribute(trailPositions, 3));
  const trail = new THREE.Line(g, new THREE.LineBasicMaterial({ color: colors[i], transparent: true, opacity: 0.75 }));
  trail.frustumCulled = false;
  scene.add(trail);
  return trail;
});
// Predicted horizons: all drones in one segment buffer and one point buffer.
const horizonSegments = new Float32Array(Math.max(1, N * H * 2 * 3));
const horizonSegmentColors = new Float32Array(horizonSegments.length);
const horizonPoints = new Float32Array(Math.max(1, N * H * 3));
const horizonPointColors = new Float32Array(horizonPoints.length);
for (let i = 0; i < N; ++i) {
  const dim = colors[i].clone().multiplyScalar(0.75);
  for (let s = 0; s < 2 * H; ++s) dim.toArray(horizonSegmentColors, (i * 2 * H + s) * 3);
  for (let s = 0; s < H; ++s) colors[i].toArray(horizonPointColors, (i * H + s) * 3);
}
const horizonLineGeometry = new THREE.BufferGeometry();
horizonLineGeometry.setAttribute('position', new THREE.BufferAttribute(horizonSegments, 3));
horizonLineGeometry.setAttribute('color', new THREE.BufferAttribute(horizonSegmentColors, 3));
const horizonLines = new THREE.LineSegments(horizonLineGeometry, new THREE.LineBasicMaterial({ vertexColors: true }));
horizonLines.frustumCulled = false;
const horizonDotGeometry = new THREE.BufferGeometry();
horizonDotGeometry.setAttribute('position', new THREE.BufferAttribute(horizonPoints, 3));
horizonDotGeometry.setAttribute('color', new THREE.BufferAttribute(horizonPointColors, 3));
const horizonDots = new THREE.Points(horizonDotGeometry, new THREE.PointsMaterial({ vertexColors: true, size: 4, sizeAttenuation: false }));
horizonDots.frustumCulled = false;
scene.add(horizonLines, horizonDots);

// ---------- camera -----------------------------------------------------------------------------
const controls = new OrbitControls(camera, renderer.domElement);
controls.enableDamping = true;
controls.dampingFactor = 0.12;
function setView(kind) {
  const target = new THREE.Vector3(centre.x, centre.y, (floorZ + box.max.z) / 2);
  const d = span * 1.05;
  if (kind === 'top') camera.position.set(target.x, target.y - 0.001 * d, target.z + d * 1.9);
  else if (kind === 'side') camera.position.set(target.x, target.y - d * 1.8, target.z + 0.05 * d);
  else camera.position.set(target.x + 0.75 * d, target.y - 1.05 * d, target.z + 0.75 * d);
  controls.target.copy(target);
  controls.update();
}
setView('3d');

function resize() {
  const w = viewport.clientWidth, h = viewport.clientHeight;
  renderer.setSize(w, h, false);
  camera.aspect = w / Math.max(1, h);
  camera.updateProjectionMatrix();
}
new ResizeObserver(resize).observe(viewport);
resize();

// ---------- plots ------------------------------------------------------------------------------
const times = Array.from(time);
const plots = [];
function timePlot(id, opts, layers) {
  const p = new Plot($(id), { xlim: [t0, Math.max(tEnd, t0 + dt)], ...opts });
  for (const l of layers) p.add(l);
  plots.push(p);
  return p;
}
{
  // Top view.
  let [x0, x1] = finiteRange([pos.filter((_, i) => i % 3 === 0)]);
  let [y0, y1] = finiteRange([pos.filter((_, i) => i % 3 === 1)]);
  for (const o of data.world.obstacles) for (const v of o.vertices) {
    x0 = Math.min(x0, v[0]); x1 = Math.max(x1, v[0]); y0 = Math.min(y0, v[1]); y1 = Math.max(y1, v[1]);
  }
  for (const a of data.agents) for (const p of [a.start, a.goal]) {
    x0 = Math.min(x0, p[0]); x1 = Math.max(x1, p[0]); y0 = Math.min(y0, p[1]); y1 = Math.max(y1, p[1]);
  }
  if (!isFinite(x0)) [x0, x1, y0, y1] = [-1, 1, -1, 1];
  const pad = 0.06 * Math.max(x1 - x0, y1 - y0) + 0.3;
  const top = new Plot($('plot-top'), {
    title: 'Top view', xlabel: 'x [m]', ylabel: 'y [m]', xlim: [x0 - pad, x1 + pad], ylim: [y0 - pad, y1 + pad], equal: true,
  });
  top.add((ctx, X, Y) => {
    for (const o of data.world.obstacles) {
      const h = hull2d(o.vertices.map((v) => [v[0], v[1]]));
      ctx.beginPath();
      h.forEach((p, k) => (k ? ctx.lineTo(X(p[0]), Y(p[1])) : ctx.moveTo(X(p[0]), Y(p[1]))));
      ctx.closePath();
      ctx.fillStyle = 'rgba(115,128,148,0.55)';
      ctx.fill();
      ctx.strokeStyle = '#414a58';
      ctx.lineWidth = 1;
      ctx.stroke();
    }
  });
  data.agents.forEach((a, i) => {
    top.add((ctx, X, Y) => {
      ctx.strokeStyle = a.color;
      ctx.lineWidth = 1.4;
      ctx.beginPath();
      for (let k = 0; k < K; ++k) {
        const b = (k * N + i) * 3;
        if (k) ctx.lineTo(X(pos[b]), Y(pos[b + 1]));
        else ctx.moveTo(X(pos[b]), Y(pos[b + 1]));
      }
      ctx.stroke();
      ctx.beginPath();
      ctx.arc(X(a.start[0]), Y(a.start[1]), 3.5, 0, 2 * Math.PI);
      ctx.stroke();
      const gx = X(a.goal[0]), gy = Y(a.goal[1]);
      ctx.beginPath();
      ctx.moveTo(gx - 4, gy - 4);
      ctx.lineTo(gx + 4, gy + 4);
      ctx.moveTo(gx - 4, gy + 4);
      ctx.lineTo(gx + 4, gy - 4);
      ctx.stroke();
    });
  });
  top.isTop = true;
  plots.push(top);

  // Minimum clearance with the collision line.
  const [c0, c1] = finiteRange([minAgent, minObstacle], 0, 0.5);
  const legend = [];
  const layers = [lineLayer([t0, tEnd + dt], [0, 0], '#d62728', { width: 1.2, dash: [6, 4] })];
  if (N > 1) {
    layers.push(lineLayer(times, minAgent, '#1f77b4'));
    legend.push({ label: 'between drones', color: '#1f77b4' });
  }
  if (data.world.obstacles.length) {
    layers.push(lineLayer(times, minObstacle, '#ff7f0e'));
    legend.push({ label: 'to obstacles', color: '#ff7f0e' });
  }
  legend.push({ label: 'collision', color: '#d62728', dash: [6, 4] });
  const cpad = 0.06 * (c1 - c0);
  timePlot('plot-clearance', { title: 'Minimum clearance', xlabel: 'time [s]', ylabel: 'clearance [m]', ylim: [c0 - cpad, c1 + cpad], legend }, layers);

  // Solve time per step.
  const [, s1] = finiteRange([stepWall, solveMax], 0, 0.1);
  timePlot('plot-solve', {
    title: 'Solve time per step', xlabel: 'time [s]', ylabel: 'time [ms]', ylim: [0, s1 * 1.08],
    legend: [{ label: 'step (all drones)', color: '#555' }, { label: 'slowest solve', color: '#2ca02c' }],
  }, [lineLayer(times, stepWall, '#555', { width: 1 }), lineLayer(times, solveMax, '#2ca02c', { width: 1.2 })]);

  // Speeds.
  const [, v1] = finiteRange([speed], 0, 0.5);
  timePlot('plot-speed', { title: 'Speeds', xlabel: 'time [s]', ylabel: '‖v‖ [m/s]', ylim: [0, v1 * 1.08] },
    data.agents.map((a, i) => lineLayer(times, speed, a.color, { width: 1.1, stride: N, offset: i, count: K })));

  // Rotor saturation: the fastest rotor of the swarm and the share of saturated drones.
  const maxFrac = new Float32Array(K), satShare = new Float32Array(K);
  for (let k = 0; k < K; ++k) {
    let m = 0, s = 0;
    for (let i = 0; i < N; ++i) {
      m = Math.max(m, rotorFraction[k * N + i]);
      s += saturated[k * N + i];
    }
    maxFrac[k] = m;
    satShare[k] = N ? s / N : 0;
  }
  timePlot('plot-rotors', {
    title: 'Rotor saturation', xlabel: 'time [s]', ylabel: 'fraction', ylim: [0, 1.08],
    legend: [{ label: 'fastest rotor / Ω max', color: '#9467bd' }, { label: 'drones saturated', color: '#d62728' }],
  }, [lineLayer(times, maxFrac, '#9467bd', { width: 1.3 }), lineLayer(times, satShare, '#d62728', { width: 1.3 })]);
}
function layoutPlots() {
  for (const p of plots) p.layout();
}
layoutPlots();
window.addEventListener('resize', () => {
  layoutPlots();
  lastPlotTick = -1;
  applyTick();
});

// ---------- playback ---------------------------------------------------------------------------
const slider = $('slider');
slider.max = String(Math.max(0, K - 1));
slider.step = 'any';
let tick = 0; // fractional tick index
let playing = false;
let speedFactor = 1;
let lastPlotTick = -1;
const tmp = new THREE.Vector3();

function dronePosition(i, k, out) {
  const k0 = Math.max(0, Math.min(K - 1, Math.floor(k)));
  const k1 = Math.min(K - 1, k0 + 1);
  const a = k - k0;
  const b0 = (k0 * N + i) * 3, b1 = (k1 * N + i) * 3;
  return out.set(
    pos[b0] + a * (pos[b1] - pos[b0]),
    pos[b0 + 1] + a * (pos[b1 + 1] - pos[b0 + 1]),
    pos[b0 + 2] + a * (pos[b1 + 2] - pos[b0 + 2]),
  );
}

function applyTick() {
  if (K === 0) return;
  const k = Math.round(tick) === K - 1 ? K - 1 : Math.floor(tick);
  const showTrails = $('show-trails').checked, showHorizons = $('show-horizons').checked;
  const showShapes = $('show-shapes').checked;
  for (let i = 0; i < N; ++i) {
    const p = dronePosition(i, tick, dronePositionsNow[i]);
    matrix.makeScale(coreScale[i], coreScale[i], coreScale[i]).setPosition(p);
    coreMesh.setMatrixAt(i, matrix);
    trails[i].visible = showTrails;
    trails[i].geometry.setDrawRange(0, k + 1);
    // Horizon: segments from the drone through its predicted points; unused ones collapse.
    const len = Math.min(H, horizonLen[k * N + i]);
    const b = (k * N + i) * 3;
    let x = pos[b], y = pos[b + 1], z = pos[b + 2];
    for (let s = 0; s < H; ++s) {
      const seg = (i * H + s) * 6;
      horizonSegments[seg] = x;
      horizonSegments[seg + 1] = y;
      horizonSegments[seg + 2] = z;
      if (s < len) {
        const q = ((k * N + i) * H + s) * 3;
        x += horizonQ[q] / 100;
        y += horizonQ[q + 1] / 100;
        z += horizonQ[q + 2] / 100;
      }
      horizonSegments[seg + 3] = x;
      horizonSegments[seg + 4] = y;
      horizonSegments[seg + 5] = z;
      const pt = (i * H + s) * 3;
      horizonPoints[pt] = x;
      horizonPoints[pt + 1] = y;
      horizonPoints[pt + 2] = z;
    }
  }
  coreMesh.instanceMatrix.needsUpdate = true;
  for (const { mesh, agents } of hullMeshes) {
    agents.forEach((i, j) => mesh.setMatrixAt(j, matrix.makeTranslation(dronePositionsNow[i].x, dronePositionsNow[i].y, dronePositionsNow[i].z)));
    mesh.instanceMatrix.needsUpdate = true;
    mesh.visible = showShapes;
  }
  horizonLineGeometry.attributes.position.needsUpdate = true;
  horizonDotGeometry.attributes.position.needsUpdate = true;
  horizonLines.visible = horizonDots.visible = showHorizons && H > 0;
  const t = t0 + tick * dt;
  slider.value = String(tick);
  $('time').textContent = `${t.toFixed(2)} s / ${tEnd.toFixed(1)} s`;
  if (Math.abs(tick - lastPlotTick) >= 1 || !playing) {
    lastPlotTick = tick;
    for (const p of plots) {
      if (p.isTop) {
        p.show(null, (ctx, X, Y) => {
          for (let i = 0; i < N; ++i) {
            dronePosition(i, tick, tmp);
            ctx.fillStyle = data.agents[i].color;
            ctx.beginPath();
            ctx.arc(X(tmp.x), Y(tmp.y), 4, 0, 2 * Math.PI);
            ctx.fill();
          }
        });
      } else {
        p.show(t);
      }
    }
  }
}

function setPlaying(p) {
  playing = p && K > 1;
  $('play').textContent = playing ? '❚❚ Pause' : '▶ Play';
}
$('play').addEventListener('click', () => {
  if (!playing && tick >= K - 1) tick = 0;
  setPlaying(!playing);
});
$('speed').addEventListener('change', (e) => (speedFactor = parseFloat(e.target.value)));
slider.addEventListener('input', () => {
  tick = parseFloat(slider.value);
  setPlaying(false);
  applyTick();
});
for (const id of ['show-trails', 'show-horizons', 'show-shapes']) $(id).addEventListener('change', applyTick);
for (const v of ['3d', 'top', 'side']) $(`view-${v}`).addEventListener('click', () => setView(v));
window.addEventListener('keydown', (e) => {
  if (e.target.tagName === 'INPUT' || e.target.tagName === 'SELECT') return;
  if (e.code === 'Space') {
    e.preventDefault();
    $('play').click();
  } else if (e.code === 'ArrowRight') {
    tick = Math.min(K - 1, Math.floor(tick) + 1);
    applyTick();
  } else if (e.code === 'ArrowLeft') {
    tick = Math.max(0, Math.ceil(tick) - 1);
    applyTick();
  }
});

let frames = 0;
let lastNow = performance.now();
let renderMs = 0;
function frame(now) {
  const elapsed = Math.min(0.25, (now - lastNow) / 1000);
  lastNow = now;
  if (playing) {
    tick += (elapsed * speedFactor) / dt;
    if (tick >= K - 1) {
      tick = K - 1;
      setPlaying(false);
    }
    applyTick();
  }
  controls.update();
  const start = performance.now();
  renderer.render(scene, camera);
  renderMs += performance.now() - start;
  ++frames;
  requestAnimationFrame(frame);
}
applyTick();
requestAnimationFrame(frame);

// ---------- test hook --------------------------------------------------------------------------
window.swarmpcReport = {
  ready: true,
  scene,
  renderer,
  software,
  ticks: K,
  agents: N,
  /** Drones drawn: instances of the drone bodies in the scene graph. */
  droneCount: () => {
    let n = 0;
    scene.traverse((o) => {
      if (o.name === 'drone-cores') n += o.count;
    });
    return n;
  },
  setTick(k) {
    tick = Math.max(0, Math.min(K - 1, k));
    setPlaying(false);
    applyTick();
  },
  moveSlider(value) {
    slider.value = String(value);
    slider.dispatchEvent(new Event('input'));
  },
  play(factor = 1) {
    speedFactor = factor;
    if (tick >= K - 1) tick = 0;
    setPlaying(true);
  },
  pause: () => setPlaying(false),
  playing: () => playing,
  tick: () => tick,
  /** Drone positions as drawn (read back from the instance matrices). */
  dronePositions: () =>
    Array.from({ length: N }, (_, i) => {
      coreMesh.getMatrixAt(i, matrix);
      return new THREE.Vector3().setFromMatrixPosition(matrix).toArray();
    }),
  frames: () => ({ frames, renderMs }),
  /** Renders now and samples the canvas: share of pixels unlike the background, distinct colours. */
  canvasStats() {
    renderer.render(scene, camera);
    const c = document.createElement('canvas');
    c.width = 96;
    c.height = 64;
    const ctx = c.getContext('2d');
    ctx.drawImage(renderer.domElement, 0, 0, c.width, c.height);
    const px = ctx.getImageData(0, 0, c.width, c.height).data;
    const bg = [0xf4, 0xf5, 0xf7];
    let differing = 0;
    const colours = new Set();
    for (let p = 0; p < px.length; p += 4) {
      if (Math.abs(px[p] - bg[0]) + Math.abs(px[p + 1] - bg[1]) + Math.abs(px[p + 2] - bg[2]) > 24) ++differing;
      colours.add((px[p] >> 4) * 256 + (px[p + 1] >> 4) * 16 + (px[p + 2] >> 4));
    }
    return { width: renderer.domElement.width, height: renderer.domElement.height, nonBackground: differing / (px.length / 4), colours: colours.size };
  },
};
document.body.dataset.ready = '1';
