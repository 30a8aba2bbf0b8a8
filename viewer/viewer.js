// aerotow's 3D replay: reads the data block that aerotow.report.replay inlines into the page
// (<script id="aerotow-data" type="application/json">), draws the team and plays it back.
// World frame z up, metres, as in the log. Bundled with three.js by `npm run build` (build.sh).
import * as THREE from "three";
import { OrbitControls } from "three/examples/jsm/controls/OrbitControls.js";

const SPEEDS = [0.25, 0.5, 1, 2, 4];
const CAMERAS = ["orbit", "follow", "side", "top"];

function decode(data) {
  // base64 of little-endian uint16, frame-major (frames x channels); value = lo + q * scale
  const bin = atob(data.values);
  const bytes = new Uint8Array(bin.length);
  for (let i = 0; i < bin.length; i++) bytes[i] = bin.charCodeAt(i);
  const q = new Uint16Array(bytes.buffer);
  const C = data.channels.length;
  const out = new Float32Array(q.length);
  for (let f = 0; f < data.frames; f++) {
    for (let c = 0; c < C; c++) {
      const k = f * C + c;
      out[k] = data.lo[c] + q[k] * data.scale[c];
    }
  }
  return out;
}

function escapeHtml(s) {
  return String(s).replace(/[&<>"']/g, (c) => `&#${c.charCodeAt(0)};`);
}

function params() {
  const p = new URLSearchParams(window.location.search);
  const num = (k) => (p.has(k) && Number.isFinite(parseFloat(p.get(k))) ? parseFloat(p.get(k)) : null);
  return {
    t: num("t"),
    paused: p.has("paused") ? p.get("paused") === "1" || p.get("paused") === "true" : null,
    camera: CAMERAS.includes(p.get("camera")) ? p.get("camera") : "orbit",
    speed: SPEEDS.includes(num("speed")) ? num("speed") : 1,
  };
}

function softwareRenderer() {
  // a probe context: with a software rasteriser (SwiftShader, llvmpipe) skip antialiasing,
  // which costs more there than everything else drawn
  try {
    const gl = document.createElement("canvas").getContext("webgl2");
    const ext = gl && gl.getExtension("WEBGL_debug_renderer_info");
    const name = ext ? gl.getParameter(ext.UNMASKED_RENDERER_WEBGL) : "";
    return /swiftshader|llvmpipe|software/i.test(String(name));
  } catch (e) {
    return false;
  }
}

function tensionColor(value, max, out) {
  // 0 N blue -> max red (HSL hue 0.66 -> 0)
  const s = Math.min(Math.max(value / max, 0), 1);
  return out.setHSL(0.66 * (1 - s), 0.9, 0.45);
}

function quadGlyph(radius, color) {
  const g = new THREE.Group();
  const body = new THREE.Mesh(
    new THREE.BoxGeometry(0.4 * radius, 0.4 * radius, 0.16 * radius),
    new THREE.MeshLambertMaterial({ color }),
  );
  g.add(body);
  const armMat = new THREE.MeshLambertMaterial({ color: 0x333333 });
  for (let k = 0; k < 2; k++) {
    const arm = new THREE.Mesh(new THREE.BoxGeometry(1.6 * radius, 0.06 * radius, 0.05 * radius), armMat);
    arm.rotation.z = Math.PI / 4 + (k * Math.PI) / 2;
    g.add(arm);
  }
  const rotorMat = new THREE.MeshLambertMaterial({ color, transparent: true, opacity: 0.55 });
  const rotorGeo = new THREE.CylinderGeometry(0.3 * radius, 0.3 * radius, 0.02 * radius, 20);
  for (let k = 0; k < 4; k++) {
    const a = Math.PI / 4 + (k * Math.PI) / 2;
    const r = new THREE.Mesh(rotorGeo, rotorMat);
    r.rotation.x = Math.PI / 2; // cylinder axis along body z
    r.position.set(0.8 * radius * Math.cos(a), 0.8 * radius * Math.sin(a), 0.06 * radius);
    g.add(r);
  }
  // the sphere of radius R that bounds the robot (collision limits use it)
  const shell = new THREE.Mesh(
    new THREE.SphereGeometry(radius, 16, 12),
    new THREE.MeshBasicMaterial({ color, transparent: true, opacity: 0.08, depthWrite: false }),
  );
  g.add(shell);
  return g;
}

function plateGeometry(outline) {
  // triangle fan over the ordered outline (body frame, relative to the centre of mass)
  const c = [0, 0, 0];
  for (const p of outline) for (let k = 0; k < 3; k++) c[k] += p[k] / outline.length;
  const pos = [];
  for (let i = 0; i < outline.length; i++) {
    const a = outline[i];
    const b = outline[(i + 1) % outline.length];
    pos.push(...c, ...a, ...b);
  }
  const geo = new THREE.BufferGeometry();
  geo.setAttribute("position", new THREE.Float32BufferAttribute(pos, 3));
  geo.computeVertexNormals();
  return geo;
}

function main() {
  const D = JSON.parse(document.getElementById("aerotow-data").textContent);
  const V = decode(D);
  const C = D.channels.length;
  const ch = Object.fromEntries(D.channels.map((name, i) => [name, i]));
  const n = D.n;
  const tEnd = D.t0 + (D.frames - 1) * D.dt;
  const P = params();
  const soft = softwareRenderer();

  const root = document.getElementById("replay");
  const canvasBox = root.querySelector(".viewport");
  const renderer = new THREE.WebGLRenderer({ antialias: !soft, powerPreference: "high-performance" });
  renderer.setPixelRatio(soft ? 1 : Math.min(window.devicePixelRatio || 1, 2));
  canvasBox.appendChild(renderer.domElement);
  const scene = new THREE.Scene();
  scene.background = new THREE.Color(0xf4f6f8);
  scene.add(new THREE.HemisphereLight(0xffffff, 0x8899aa, 2.2));
  const sun = new THREE.DirectionalLight(0xffffff, 1.4);
  sun.position.set(3, -4, 8);
  scene.add(sun);

  // extent of everything that moves (and the room), for the floor and the cameras
  const box = new THREE.Box3();
  const extend = (x, y, z) => box.expandByPoint(new THREE.Vector3(x, y, z));
  for (let f = 0; f < D.frames; f += 5) {
    extend(V[f * C + ch.payload_x], V[f * C + ch.payload_y], V[f * C + ch.payload_z]);
    for (let i = 0; i < n; i++)
      extend(V[f * C + ch[`robot${i}_x`]], V[f * C + ch[`robot${i}_y`]], V[f * C + ch[`robot${i}_z`]]);
  }
  extend(box.min.x, box.min.y, 0);
  if (D.room) {
    extend(...D.room.min);
    extend(...D.room.max);
  }
  const center = box.getCenter(new THREE.Vector3());
  const size = box.getSize(new THREE.Vector3());
  const span = Math.max(size.x, size.y, size.z, 2);

  // floor: a grid of 0.5 m over the extent, and the room's edges when known
  const gridSize = Math.ceil((Math.max(size.x, size.y) + 2) / 1) * 1;
  const grid = new THREE.GridHelper(gridSize, gridSize * 2, 0x9aa4ae, 0xd0d6dc);
  grid.rotation.x = Math.PI / 2; // GridHelper lies in x-z; the world is z up
  grid.position.set(center.x, center.y, 0);
  scene.add(grid);
  if (D.room) {
    const rmin = new THREE.Vector3(...D.room.min);
    const rmax = new THREE.Vector3(...D.room.max);
    const rbox = new THREE.Box3(rmin, rmax);
    scene.add(new THREE.Box3Helper(rbox, 0x556677));
  }
  for (const ob of D.obstacles || []) {
    const m = new THREE.Mesh(
      new THREE.BoxGeometry(...ob.size),
      new THREE.MeshLambertMaterial({ color: 0xc04040, transparent: true, opacity: 0.7 }),
    );
    m.position.set(...ob.center);
    scene.add(m);
    const e = new THREE.LineSegments(
      new THREE.EdgesGeometry(m.geometry),
      new THREE.LineBasicMaterial({ color: 0x803030 }),
    );
    e.position.copy(m.position);
    scene.add(e);
  }

  // the payload's path (static), the plate with its attachment points, and the commanded ghost
  const path = [];
  for (let f = 0; f < D.frames; f += 2)
    path.push(V[f * C + ch.payload_x], V[f * C + ch.payload_y], V[f * C + ch.payload_z]);
  const pathGeo = new THREE.BufferGeometry();
  pathGeo.setAttribute("position", new THREE.Float32BufferAttribute(path, 3));
  scene.add(new THREE.Line(pathGeo, new THREE.LineBasicMaterial({ color: 0x7fa7d0 })));

  const payload = new THREE.Group();
  const plateGeo = plateGeometry(D.outline);
  payload.add(
    new THREE.Mesh(plateGeo, new THREE.MeshLambertMaterial({ color: D.colors.payload, side: THREE.DoubleSide })),
  );
  const attGeo = new THREE.SphereGeometry(0.025, 10, 8);
  const attMat = new THREE.MeshLambertMaterial({ color: 0x222222 });
  for (const a of D.attachments) {
    const s = new THREE.Mesh(attGeo, attMat);
    s.position.set(...a);
    payload.add(s);
  }
  scene.add(payload);
  let ghost = null;
  if (D.has_ref) {
    ghost = new THREE.Group();
    ghost.add(
      new THREE.Mesh(
        plateGeo,
        new THREE.MeshBasicMaterial({ color: 0x20a060, transparent: true, opacity: 0.18, side: THREE.DoubleSide, depthWrite: false }),
      ),
    );
    ghost.add(
      new THREE.LineLoop(
        new THREE.BufferGeometry().setFromPoints(D.outline.map((p) => new THREE.Vector3(...p))),
        new THREE.LineBasicMaterial({ color: 0x20a060 }),
      ),
    );
    scene.add(ghost);
  }

  const robots = [];
  const cables = [];
  for (let i = 0; i < n; i++) {
    const g = quadGlyph(D.radius[i], D.colors.robot);
    scene.add(g);
    robots.push(g);
    const geo = new THREE.BufferGeometry();
    geo.setAttribute("position", new THREE.Float32BufferAttribute(new Float32Array(6), 3));
    const solid = new THREE.Line(geo, new THREE.LineBasicMaterial({ color: 0x3355cc }));
    const dashed = new THREE.Line(geo, new THREE.LineDashedMaterial({ color: 0x888888, dashSize: 0.05, gapSize: 0.04 }));
    scene.add(solid, dashed);
    cables.push({ geo, solid, dashed });
  }

  const camera = new THREE.PerspectiveCamera(45, 16 / 10, 0.05, 200);
  camera.up.set(0, 0, 1);
  const controls = new OrbitControls(camera, renderer.domElement);
  controls.enableDamping = false;

  // state
  const S = {
    t: P.t === null ? D.t0 : Math.min(Math.max(P.t, D.t0), tEnd),
    playing: P.paused === null ? D.autoplay !== false : !P.paused,
    speed: P.speed,
    camera: P.camera,
    frames: 0,
    fps: 0,
    dirty: true,
  };

  // UI
  const slider = root.querySelector(".slider");
  slider.min = String(D.t0);
  slider.max = String(tEnd);
  slider.step = String(D.dt);
  const playBtn = root.querySelector(".play");
  const speedSel = root.querySelector(".speed");
  const camSel = root.querySelector(".camera");
  const overlay = root.querySelector(".overlay");
  const status = root.querySelector(".title");
  for (const s of SPEEDS) speedSel.add(new Option(`${s}x`, String(s), false, s === S.speed));
  for (const c of CAMERAS) camSel.add(new Option(c, c, false, c === S.camera));
  const marks = root.querySelector(".marks");
  const frac = (t) => (100 * (t - D.t0)) / Math.max(tEnd - D.t0, 1e-9);
  for (const ph of D.phases || []) {
    const b = document.createElement("div");
    b.className = `phase ${ph.kind}`;
    b.style.left = `${frac(ph.t0)}%`;
    b.style.width = `${Math.max(frac(ph.t1) - frac(ph.t0), 0.2)}%`;
    b.title = `${ph.label}: ${ph.t0.toFixed(2)}-${ph.t1.toFixed(2)} s`;
    marks.appendChild(b);
  }
  for (const ev of D.events || []) {
    const m = document.createElement("div");
    m.className = `mark ${ev.kind}`;
    m.style.left = `${frac(ev.t)}%`;
    if (ev.t_end !== undefined) m.style.width = `${Math.max(frac(ev.t_end) - frac(ev.t), 0.3)}%`;
    m.title = `${ev.label} (t = ${ev.t.toFixed(2)} s)`;
    m.addEventListener("click", () => setTime(ev.t));
    marks.appendChild(m);
  }

  const value = (name, f0, f1, a) => {
    const c = ch[name];
    return V[f0 * C + c] * (1 - a) + V[f1 * C + c] * a;
  };
  const quat = (prefix, f0, f1, a, out) => {
    const q0 = [0, 1, 2, 3].map((k) => V[f0 * C + ch[prefix + ["qx", "qy", "qz", "qw"][k]]]);
    const q1 = [0, 1, 2, 3].map((k) => V[f1 * C + ch[prefix + ["qx", "qy", "qz", "qw"][k]]]);
    const sgn = q0[0] * q1[0] + q0[1] * q1[1] + q0[2] * q1[2] + q0[3] * q1[3] < 0 ? -1 : 1;
    out.set(...q0.map((v, k) => v * (1 - a) + sgn * q1[k] * a));
    return out.normalize();
  };
  const hasRobotQuat = ch.robot0_qw !== undefined;
  const tmpColor = new THREE.Color();
  const att = new THREE.Vector3();
  const last = new THREE.Vector3();
  const payloadPos = new THREE.Vector3();

  function currentPhase(t) {
    for (const ph of D.phases || []) if (t >= ph.t0 && t < ph.t1) return ph.label;
    return "";
  }

  function update() {
    const x = (S.t - D.t0) / D.dt;
    const f0 = Math.min(Math.max(Math.floor(x), 0), D.frames - 1);
    const f1 = Math.min(f0 + 1, D.frames - 1);
    const a = Math.min(Math.max(x - f0, 0), 1);
    const near = a < 0.5 ? f0 : f1;
    last.copy(payloadPos);
    payloadPos.set(value("payload_x", f0, f1, a), value("payload_y", f0, f1, a), value("payload_z", f0, f1, a));
    payload.position.copy(payloadPos);
    quat("payload_", f0, f1, a, payload.quaternion);
    payload.updateMatrixWorld(true);
    if (ghost) {
      ghost.position.set(value("payload_ref_x", f0, f1, a), value("payload_ref_y", f0, f1, a), value("payload_ref_z", f0, f1, a));
      quat("payload_ref_", f0, f1, a, ghost.quaternion);
    }
    const rows = [];
    for (let i = 0; i < n; i++) {
      const r = robots[i];
      r.position.set(value(`robot${i}_x`, f0, f1, a), value(`robot${i}_y`, f0, f1, a), value(`robot${i}_z`, f0, f1, a));
      if (hasRobotQuat) quat(`robot${i}_`, f0, f1, a, r.quaternion);
      att.set(...D.attachments[i]).applyMatrix4(payload.matrixWorld);
      const c = cables[i];
      const p = c.geo.attributes.position;
      p.setXYZ(0, r.position.x, r.position.y, r.position.z);
      p.setXYZ(1, att.x, att.y, att.z);
      p.needsUpdate = true;
      c.geo.computeBoundingSphere();
      const tension = value(`tension${i}`, f0, f1, a);
      const taut = V[near * C + ch[`taut${i}`]] > 0.5;
      c.solid.visible = taut;
      c.dashed.visible = !taut;
      if (!taut) c.dashed.computeLineDistances();
      c.solid.material.color.copy(tensionColor(tension, D.tension_scale, tmpColor));
      rows.push(
        `<span style="color:#${tmpColor.getHexString()}">&#9632;</span> cable ${i}: ${tension.toFixed(3)} N ${taut ? "taut" : "<b>slack</b>"}`,
      );
    }
    if (S.camera === "follow") {
      // keep the camera's offset from the payload
      const d = payloadPos.clone().sub(last);
      camera.position.add(d);
      controls.target.add(d);
      controls.update();
    }
    let err = "";
    if (ch.position_error !== undefined) {
      err = `<br>payload error ${(1000 * value("position_error", f0, f1, a)).toFixed(1)} mm, ${((180 / Math.PI) * value("orientation_error", f0, f1, a)).toFixed(2)} deg`;
    }
    const ph = currentPhase(S.t);
    overlay.innerHTML = `<b>t = ${S.t.toFixed(2)} s</b> / ${tEnd.toFixed(2)} s${ph ? ` &middot; ${ph}` : ""}<br>` + rows.join("<br>") + err;
    status.innerHTML =
      `${escapeHtml(D.title)}<br>cable colour: 0 N <span class="cbar"></span> ${D.tension_scale.toFixed(2)} N (m g); dashed: slack<br>` +
      `<span class="fps">${S.playing ? `${S.fps.toFixed(0)} fps` : "paused"}</span>${soft ? " (software WebGL)" : ""}`;
    slider.value = String(S.t);
  }

  function setCamera(mode) {
    S.camera = mode;
    camSel.value = mode;
    const target = mode === "follow" ? payloadPos.clone() : center.clone();
    const d = 2.0 * span;
    if (mode === "side") camera.position.set(target.x, target.y - d, target.z + 0.1 * d);
    else if (mode === "top") camera.position.set(target.x, target.y - 0.01 * d, target.z + 1.3 * d);
    else if (mode === "follow") camera.position.set(target.x + 0.8 * span, target.y - 1.3 * span, target.z + 0.7 * span);
    else camera.position.set(target.x + 0.9 * d * 0.6, target.y - 0.9 * d * 0.8, target.z + 0.55 * d);
    controls.target.copy(target);
    controls.update();
    S.dirty = true;
  }

  function setTime(t) {
    S.t = Math.min(Math.max(t, D.t0), tEnd);
    S.dirty = true;
  }

  function resize() {
    const w = canvasBox.clientWidth;
    const h = canvasBox.clientHeight;
    renderer.setSize(w, h, true);
    camera.aspect = w / Math.max(h, 1);
    camera.updateProjectionMatrix();
    S.dirty = true;
  }

  playBtn.addEventListener("click", () => {
    S.playing = !S.playing;
    playBtn.textContent = S.playing ? "pause" : "play";
    S.dirty = true;
  });
  slider.addEventListener("input", () => setTime(parseFloat(slider.value)));
  speedSel.addEventListener("change", () => (S.speed = parseFloat(speedSel.value)));
  camSel.addEventListener("change", () => setCamera(camSel.value));
  controls.addEventListener("change", () => (S.dirty = true));
  window.addEventListener("resize", resize);
  window.addEventListener("keydown", (e) => {
    if (e.key === " ") playBtn.click();
  });

  playBtn.textContent = S.playing ? "pause" : "play";
  resize();
  update();
  setCamera(S.camera);

  let prev = performance.now();
  let fpsStart = prev;
  let fpsFrames = 0;
  function frame(now) {
    const dt = Math.min((now - prev) / 1000, 0.1);
    prev = now;
    if (S.playing) {
      let t = S.t + dt * S.speed;
      if (t > tEnd) t = D.t0; // loop
      S.t = t;
      S.dirty = true;
    }
    if (S.dirty) {
      update();
      renderer.render(scene, camera);
      S.frames++;
      fpsFrames++;
      S.dirty = false;
    }
    if (now - fpsStart >= 1000) {
      S.fps = (1000 * fpsFrames) / (now - fpsStart);
      fpsStart = now;
      fpsFrames = 0;
    }
    requestAnimationFrame(frame);
  }
  requestAnimationFrame(frame);

  // for tests, benchmarks and the console: the state, the camera and a projection to pixels
  window.aerotowReplay = {
    state: S,
    camera,
    renderer,
    setTime,
    setCamera,
    tEnd,
    software: soft,
    matrices() {
      camera.updateMatrixWorld(true);
      return {
        projection: camera.projectionMatrix.toArray(),
        view: camera.matrixWorldInverse.toArray(),
        canvas: renderer.domElement.getBoundingClientRect().toJSON(),
      };
    },
    drawn() {
      // what the scene shows now: positions (m) and quaternions (x, y, z, w) of the objects
      const pose = (o) => [...o.position.toArray(), ...o.quaternion.toArray()];
      return {
        t: S.t,
        payload: pose(payload),
        ghost: ghost ? pose(ghost) : null,
        robots: robots.map(pose),
        slack: cables.map((c) => c.dashed.visible),
      };
    },
    project(x, y, z) {
      const v = new THREE.Vector3(x, y, z).project(camera);
      const r = renderer.domElement.getBoundingClientRect();
      return [r.left + ((v.x + 1) / 2) * r.width, r.top + ((1 - v.y) / 2) * r.height];
    },
  };
  document.body.dataset.ready = "1";
}

main();
