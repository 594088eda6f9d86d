// The HeadForge viewer page: the model's glb drawn by three.js, posed by FAP sliders, viseme and
// expression buttons, the URL hash (#open_jaw=1000,raise_l_cornerlip=300; #fap=talk.fap) and
// .fap streams.  Data come from model.js (window.HEADFORGE_MODEL: the glb as base64 and the FAP
// table) and streams.js (window.HEADFORGE_STREAMS: .fap texts by file name), so file:// works.
// window.headforge is the page's API (tests drive it).
import * as THREE from "three";
import { GLTFLoader } from "three/addons/loaders/GLTFLoader.js";
import { OrbitControls } from "three/addons/controls/OrbitControls.js";
import { copyPose, formatValues, neutralPose, outerFlags, parseValues, targetWeights, recordAmplitude } from "./params.js";
import { parseFap, streamPose } from "./fapstream.js";
import { GROUPS, fapGroup, sliderRange } from "./groups.js";

// performance.now() counts from the navigation's start: timings include loading model.js
const timings = { scriptStart: performance.now() };
const MODEL = window.HEADFORGE_MODEL;
const STREAMS = window.HEADFORGE_STREAMS || {};
const meta = MODEL.meta;
const $ = (id) => document.getElementById(id);
const api = { firstFrameMs: null, timings };
window.headforge = api;

function status(msg, bad = false) {
  const el = $("status");
  el.textContent = msg;
  el.className = bad ? "bad" : "";
}

// ---------------------------------------------------------------- three.js scene
const view = $("view");
const renderer = new THREE.WebGLRenderer({ antialias: true, preserveDrawingBuffer: true });
renderer.setPixelRatio(1);
renderer.setClearColor(0xffffff);
view.appendChild(renderer.domElement);
const scene = new THREE.Scene();
scene.add(new THREE.HemisphereLight(0xffffff, 0x505050, 1.5));
const key = new THREE.DirectionalLight(0xffffff, 1.8);
const camera = new THREE.PerspectiveCamera(30, 1, 0.001, 10);   // FOV_Y_DEG of headmodel.camera
camera.add(key);
key.position.set(-0.4, 0.5, 0.2);   // above-left of the camera, like headmodel.render's key light
scene.add(camera);
const controls = new OrbitControls(camera, renderer.domElement);
controls.addEventListener("change", () => requestRender());

let root = null;
const morphMeshes = [];     // {mesh, records, outer, weights}
const drivenNodes = [];     // {node, drives, vrml}
let pose = neutralPose();
let neutralBox = null;

function decodeBase64(b64) {
  const bin = atob(b64);
  const out = new Uint8Array(bin.length);
  for (let i = 0; i < bin.length; i++) out[i] = bin.charCodeAt(i);
  return out.buffer;
}

function collect(object) {
  object.traverse((o) => {
    const hf = o.userData && o.userData.headforge;
    if (!hf) return;
    if (o.isMesh && hf.targets && o.morphTargetInfluences) {
      morphMeshes.push({ mesh: o, records: hf.targets, outer: outerFlags(hf.targets),
                         weights: new Float64Array(hf.targets.length) });
    }
    if (hf.drives) drivenNodes.push({ node: o, drives: hf.drives, vrml: hf.vrml });
  });
}

// a driven node's TRS: neutral rotation, then each drive's rotation in order; VRML's centre
// folded into the translation (T + C - R.S.C), as headmodel/formats/gltf.py records it
const _axis = new THREE.Vector3(), _q = new THREE.Quaternion();
function driveNode({ node, drives, vrml }) {
  const rot = new THREE.Quaternion().setFromAxisAngle(_axis.set(...vrml.rotation.slice(0, 3)).normalize(), vrml.rotation[3]);
  if (!isFinite(rot.x)) rot.identity();
  const t = new THREE.Vector3(...vrml.translation);
  const s = new THREE.Vector3(...vrml.scale);
  for (const d of drives) {
    const a = recordAmplitude(meta, d, pose) * d.perUnit;
    if (d.field === "rotation") rot.multiply(_q.setFromAxisAngle(_axis.set(...d.axis), a));
    else if (d.field === "translation") t.addScaledVector(_axis.set(...d.direction), a);
    else s.addScaledVector(_axis.set(...d.direction), a);
  }
  const c = new THREE.Vector3(...vrml.center);
  node.quaternion.copy(rot);
  node.scale.copy(s);
  node.position.copy(t.add(c).sub(c.clone().multiply(s).applyQuaternion(rot)));
}

function applyPose() {
  for (const m of morphMeshes) {
    targetWeights(meta, m.records, m.outer, pose, m.weights);
    for (let i = 0; i < m.weights.length; i++) m.mesh.morphTargetInfluences[i] = m.weights[i];
  }
  drivenNodes.forEach(driveNode);
  if (root) root.updateMatrixWorld(true);
  updateFeaturePoints();
  requestRender();
}

// ---------------------------------------------------------------- camera presets
// headmodel.camera.camera_preset: look at the box centre from the preset direction, at the
// smallest distance where all 8 corners fit the frame less a 6 % margin
const YAW = 35 * Math.PI / 180, ELEV = 10 * Math.PI / 180;
const PRESETS = {
  front: [[0, 0, 1], [0, 1, 0]], side: [[1, 0, 0], [0, 1, 0]], right: [[-1, 0, 0], [0, 1, 0]],
  three_quarter: [[Math.sin(YAW) * Math.cos(ELEV), Math.sin(ELEV), Math.cos(YAW) * Math.cos(ELEV)], [0, 1, 0]],
};

function presetCamera(name, box, width, height) {
  const [dir, up] = PRESETS[name].map((a) => new THREE.Vector3(...a));
  const target = box.getCenter(new THREE.Vector3());
  const fwd = dir.clone().negate();
  const right = new THREE.Vector3().crossVectors(fwd, up).normalize();
  const down = new THREE.Vector3().crossVectors(fwd, right);
  const f = height / (2 * Math.tan(15 * Math.PI / 180));
  const halfW = width / 2 * 0.94, halfH = height / 2 * 0.94;
  let need = -Infinity, minZ = Infinity;
  for (const x of [box.min.x, box.max.x]) for (const y of [box.min.y, box.max.y]) for (const z of [box.min.z, box.max.z]) {
    const p = new THREE.Vector3(x, y, z).sub(target);
    const cx = p.dot(right), cy = p.dot(down), cz = p.dot(fwd);
    need = Math.max(need, Math.max(f * Math.abs(cx) / halfW, f * Math.abs(cy) / halfH) - cz);
    minZ = Math.min(minZ, cz);
  }
  const radius = Math.max(box.min.distanceTo(box.max) / 2, 1e-9);
  const d = Math.max(need, -minZ + 0.05 * radius, radius * 1.05);
  return { eye: target.clone().addScaledVector(dir, d), target, up, near: Math.max(d - 3 * radius, 0.01 * d), far: d + 3 * radius };
}

function placeCamera({ eye, target, up, near, far }) {
  camera.position.copy(eye);
  camera.up.copy(up);
  camera.near = near; camera.far = far;
  camera.lookAt(target);
  camera.updateProjectionMatrix();
  controls.target.copy(target);
  controls.update();
  requestRender();
}

function setView(name) {
  const el = renderer.domElement;
  placeCamera(presetCamera(name, neutralBox, el.width, el.height));
}

// ---------------------------------------------------------------- feature-point overlay
let fpPoints = null;
const fpSpecs = [];
function buildFeaturePoints() {
  for (const fp of meta.featurePoints || []) {
    const mesh = root.getObjectByName(fp.node);
    const m = mesh && (mesh.isMesh ? mesh : mesh.children.find((c) => c.isMesh));
    if (m) fpSpecs.push({ mesh: m, verts: fp.verts, w: fp.w });
  }
  const geo = new THREE.BufferGeometry();
  geo.setAttribute("position", new THREE.BufferAttribute(new Float32Array(3 * fpSpecs.length), 3));
  fpPoints = new THREE.Points(geo, new THREE.PointsMaterial({ color: 0xe01010, size: 6, sizeAttenuation: false, depthTest: false }));
  fpPoints.renderOrder = 10;
  fpPoints.visible = false;
  scene.add(fpPoints);
}

// morphed positions on the CPU (the GPU's morphs are not read back): base + sum w_i target_i
const _p = new THREE.Vector3();
function morphedVertex(mesh, v, out) {
  const g = mesh.geometry;
  out.fromBufferAttribute(g.attributes.position, v);
  const targets = g.morphAttributes.position || [];
  const inf = mesh.morphTargetInfluences || [];
  for (let i = 0; i < targets.length; i++) {
    if (inf[i]) out.addScaledVector(_p.fromBufferAttribute(targets[i], v), inf[i]);
  }
  return out.applyMatrix4(mesh.matrixWorld);
}

function updateFeaturePoints() {
  if (!fpPoints || !fpPoints.visible) return;
  const pos = fpPoints.geometry.attributes.position;
  const acc = new THREE.Vector3(), tmp = new THREE.Vector3();
  fpSpecs.forEach((s, k) => {
    acc.set(0, 0, 0);
    s.verts.forEach((v, j) => acc.addScaledVector(morphedVertex(s.mesh, v, tmp), s.w[j]));
    pos.setXYZ(k, acc.x, acc.y, acc.z);
  });
  pos.needsUpdate = true;
}

// ---------------------------------------------------------------- rendering
let renderQueued = false;
let lastFrameTimes = [];
function requestRender() {
  if (renderQueued) return;
  renderQueued = true;
  requestAnimationFrame(draw);
}

function draw(now) {
  renderQueued = false;
  if (player.playing) advancePlayer(now);
  renderer.render(scene, camera);
  if (api.firstFrameMs === null && root) {
    api.firstFrameMs = timings.firstFrame = performance.now();
    status(`${MODEL.name}: first frame after ${api.firstFrameMs.toFixed(0)} ms`);
  }
  lastFrameTimes.push(now);
  if (lastFrameTimes.length > 30) lastFrameTimes.shift();
  if (player.playing) requestRender();
}

function setSize(width, height) {
  renderer.setSize(width, height);
  camera.aspect = width / height;
  camera.updateProjectionMatrix();
  requestRender();
}

function fitToWindow() {
  const r = view.getBoundingClientRect();
  setSize(Math.max(64, Math.floor(r.width)), Math.max(64, Math.floor(r.height)));
}

// ---------------------------------------------------------------- sliders and buttons
const sliders = {};   // FAP number -> {input, label}
function modelFaps() {
  const borders = {};
  const note = (n, a, b) => { const r = borders[n] || [0, 0]; borders[n] = [Math.min(r[0], a, b), Math.max(r[1], a, b)]; };
  for (const m of morphMeshes) for (const r of m.records) if ("fap" in r) note(r.fap, r.start, r.end);
  const driven = new Set();
  for (const d of drivenNodes) for (const r of d.drives) if ("fap" in r) driven.add(r.fap);
  const out = [];
  for (const f of meta.faps) {
    if (f.n < 3 || !(f.n in borders || driven.has(f.n))) continue;
    out.push({ fap: f, range: sliderRange(f, borders[f.n]) });
  }
  return out;
}

function buildSliders() {
  const box = $("faps");
  const byGroup = {};
  for (const item of modelFaps()) (byGroup[fapGroup(item.fap.name)] ||= []).push(item);
  for (const g of GROUPS) {
    if (!byGroup[g]) continue;
    const det = document.createElement("details");
    det.open = g === "jaw" || g === "lips";
    det.innerHTML = `<summary>${g} (${byGroup[g].length})</summary>`;
    for (const { fap, range } of byGroup[g]) {
      const row = document.createElement("label");
      row.className = "slider";
      row.title = fap.desc;
      const input = Object.assign(document.createElement("input"), { type: "range", min: range[0], max: range[1], step: 1, value: 0 });
      input.id = "fap-" + fap.name;
      input.dataset.fap = fap.n;
      const out = document.createElement("span");
      out.className = "value";
      row.append(Object.assign(document.createElement("span"), { className: "name", textContent: `${fap.n} ${fap.name}` }), input, out);
      input.addEventListener("input", () => { stopPlayer(); pose.low[fap.n - 1] = Number(input.value); syncLabels(); applyPose(); writeHash(); });
      sliders[fap.n] = { input, out, unit: fap.unit };
      det.appendChild(row);
    }
    box.appendChild(det);
  }
}

function buildButtons() {
  const hasV = new Set(), hasE = new Set();
  for (const m of morphMeshes) for (const r of m.records) { if ("viseme" in r) hasV.add(r.viseme); if ("expression" in r) hasE.add(r.expression); }
  const mk = (parent, names, has, onClick) => names.forEach((n, i) => {
    if (!i) return;
    const b = Object.assign(document.createElement("button"), { textContent: n, disabled: !has.has(n) });
    b.id = parent.id + "-" + n;
    b.addEventListener("click", () => onClick(i));
    parent.appendChild(b);
  });
  mk($("visemes"), meta.visemes, hasV, (i) => { stopPlayer(); pose.viseme = [i, 0, Number($("viseme-intensity").value)]; syncLabels(); applyPose(); writeHash(); });
  mk($("expressions"), meta.expressions, hasE, (i) => { stopPlayer(); pose.expression = [i, Number($("expression-intensity").value), 0, 0]; syncLabels(); applyPose(); writeHash(); });
  for (const [id, idx, field] of [["viseme-intensity", 2, "viseme"], ["expression-intensity", 1, "expression"]]) {
    $(id).addEventListener("input", () => { if (pose[field][0]) { pose[field][idx] = Number($(id).value); syncLabels(); applyPose(); writeHash(); } });
  }
}

function syncLabels() {
  for (const [n, s] of Object.entries(sliders)) {
    const v = pose.low[n - 1];
    s.input.value = v;
    s.out.textContent = `${+v.toFixed(1)} ${s.unit}`;
  }
  const v = pose.viseme, e = pose.expression;
  $("viseme-now").textContent = v[0] ? `${meta.visemes[v[0]]} ${Math.round(v[2])}/63` + (v[1] ? ` + ${meta.visemes[v[1]]}` : "") : "none";
  $("expression-now").textContent = e[0] || e[2] ? `${meta.expressions[e[0]]} ${Math.round(e[1])}/63` + (e[3] ? ` + ${meta.expressions[e[2]]} ${Math.round(e[3])}` : "") : "neutral";
}

function setPose(p) { pose = copyPose(p); syncLabels(); applyPose(); }

// ---------------------------------------------------------------- URL hash
let writingHash = false;
function writeHash() {
  if (player.stream) return;
  writingHash = true;
  history.replaceState(null, "", "#" + formatValues(meta, pose));
  writingHash = false;
}

async function readHash() {
  const text = location.hash.replace(/^#/, "");
  try {
    const items = decodeURIComponent(text).split(/[,&]/).map((s) => s.trim());
    const fapItem = items.find((s) => s.startsWith("fap="));
    const viewItem = items.find((s) => s.startsWith("view="));
    setPose(parseValues(meta, text));
    if (viewItem) setView(viewItem.slice(5));
    if (fapItem) await loadStreamByName(fapItem.slice(4));
  } catch (e) {
    status(`#${text}: ${e.message}`, true);
  }
}

// ---------------------------------------------------------------- playback
const player = { stream: null, playing: false, frame: 0, startTime: 0, startFrame: 0 };

function loadStream(text, name) {
  const s = parseFap(text, name);
  if (!s.nFrames) throw new Error(`${name}: the stream has no frames`);
  player.stream = s; player.frame = 0; player.playing = false;
  const t = $("time");
  t.max = s.nFrames - 1; t.value = 0; t.disabled = false;
  $("play").disabled = false;
  $("stream-name").textContent = `${name}: ${s.nFrames} frames at ${s.fps} fps (${(s.nFrames / s.fps).toFixed(2)} s)`;
  showFrame(0);
  return s;
}

async function loadStreamByName(name) {
  let text = STREAMS[name];
  if (text === undefined) {
    const r = await fetch(name);      // works when served; file:// pages use streams.js
    if (!r.ok) throw new Error(`${name}: ${r.status} ${r.statusText}`);
    text = await r.text();
  }
  loadStream(text, name);
  play();
}

function showFrame(i) {
  const s = player.stream;
  player.frame = Math.max(0, Math.min(s.nFrames - 1, i));
  pose = copyPose(streamPose(s, player.frame));
  $("time").value = player.frame;
  $("frame-now").textContent = `frame ${player.frame} / ${s.nFrames - 1}, ${(player.frame / s.fps).toFixed(2)} s`;
  syncLabels();
  applyPose();
}

function advancePlayer(now) {
  const s = player.stream;
  const f = player.startFrame + Math.floor((now - player.startTime) * s.fps / 1000);
  if (f >= s.nFrames - 1) { showFrame(s.nFrames - 1); stopPlayer(); return; }
  if (f !== player.frame) showFrame(f);
  const dt = lastFrameTimes.length > 1 ? (lastFrameTimes[lastFrameTimes.length - 1] - lastFrameTimes[0]) / (lastFrameTimes.length - 1) : 0;
  if (dt) $("fps-now").textContent = `drawing ${(1000 / dt).toFixed(0)} fps`;
}

function play() {
  if (!player.stream) return;
  if (player.frame >= player.stream.nFrames - 1) showFrame(0);
  player.playing = true; player.startTime = performance.now(); player.startFrame = player.frame;
  $("play").textContent = "pause";
  requestRender();
}

function stopPlayer() {
  player.playing = false;
  $("play").textContent = "play";
}

async function openFile(file) {
  const text = await file.text();
  try {
    if (/\.fap$/i.test(file.name)) { loadStream(text, file.name); play(); return; }
    if (location.protocol.startsWith("http")) {       // `headforge view --serve` turns scripts into streams
      const r = await fetch("script", { method: "POST", body: text });
      const body = await r.text();
      if (!r.ok) throw new Error(body);
      loadStream(body, file.name); play(); return;
    }
    throw new Error(`${file.name}: a script plays in the model's own timing, which the page gets from ` +
                    "`headforge view MODEL --serve` (or `headforge view MODEL --script FILE -o DIR`); drop a .fap here");
  } catch (e) { status(e.message, true); }
}

// ---------------------------------------------------------------- wiring
function wire() {
  $("reset").addEventListener("click", () => { stopPlayer(); player.stream = null; $("time").disabled = true; $("play").disabled = true; setPose(neutralPose()); writeHash(); });
  $("play").addEventListener("click", () => (player.playing ? stopPlayer() : play()));
  $("time").addEventListener("input", () => { stopPlayer(); showFrame(Number($("time").value)); });
  $("file").addEventListener("change", (e) => e.target.files[0] && openFile(e.target.files[0]));
  window.addEventListener("dragover", (e) => e.preventDefault());
  window.addEventListener("drop", (e) => { e.preventDefault(); if (e.dataTransfer.files[0]) openFile(e.dataTransfer.files[0]); });
  for (const v of ["front", "side", "three_quarter"]) $("view-" + v).addEventListener("click", () => setView(v));
  $("wireframe").addEventListener("change", (e) => {
    root.traverse((o) => { if (o.isMesh) for (const m of [].concat(o.material)) m.wireframe = e.target.checked; });
    requestRender();
  });
  $("points").addEventListener("change", (e) => { fpPoints.visible = e.target.checked; updateFeaturePoints(); requestRender(); });
  $("screenshot").addEventListener("click", () => {
    renderer.render(scene, camera);
    const a = Object.assign(document.createElement("a"), { href: renderer.domElement.toDataURL("image/png"), download: `${MODEL.name}.png` });
    a.click();
  });
  window.addEventListener("hashchange", () => { if (!writingHash) readHash(); });
  window.addEventListener("resize", fitToWindow);
}

// the API tests and scripts drive
Object.assign(api, {
  meta,
  setPose: (text) => setPose(parseValues(meta, text)),
  pose: () => formatValues(meta, pose),
  weights: (mesh = "Face") => Array.from((morphMeshes.find((m) => m.mesh.name === mesh) || morphMeshes[0]).weights),
  setView, setSize,
  // eye, target, up in metres (the glb's units)
  setCamera: (eye, target, up) => placeCamera({ eye: new THREE.Vector3(...eye), target: new THREE.Vector3(...target),
                                                up: new THREE.Vector3(...up), near: 0.01, far: 5 }),
  // a node's world matrix, row-major 4x4, metres
  nodeWorld: (name) => { const o = root.getObjectByName(name); o.updateWorldMatrix(true, false); return o.matrixWorld.clone().transpose().toArray(); },
  // draw only the meshes named (a mesh or its node), e.g. ["Face"]; [] draws all again
  only: (names) => {
    root.traverse((o) => { if (o.isMesh) o.visible = !names.length || names.includes(o.name) || names.includes(o.parent && o.parent.name); });
    requestRender();
  },
  setBackground: (hex) => { renderer.setClearColor(hex); requestRender(); },
  loadFap: (text, name = "stream.fap") => { loadStream(text, name); },
  play, pause: stopPlayer, seek: (i) => showFrame(i),
  player: () => ({ frame: player.frame, nFrames: player.stream ? player.stream.nFrames : 0, playing: player.playing,
                   fps: player.stream ? player.stream.fps : 0 }),
  // resolves after the next frame is drawn
  drawn: () => new Promise((res) => { requestRender(); requestAnimationFrame(() => requestAnimationFrame(res)); }),
});

api.ready = new Promise((resolve, reject) => {
  const glb = decodeBase64(MODEL.glb);
  timings.decoded = performance.now();
  new GLTFLoader().parse(glb, "", (gltf) => {
    timings.parsed = performance.now();
    root = gltf.scene;
    scene.add(root);
    collect(root);
    root.updateMatrixWorld(true);
    neutralBox = new THREE.Box3().setFromObject(root);
    buildFeaturePoints();
    buildSliders();
    buildButtons();
    wire();
    fitToWindow();
    setView("front");
    readHash().then(() => { requestRender(); resolve(true); });
  }, (e) => { status(`cannot read the model: ${e.message || e}`, true); reject(e); });
});
