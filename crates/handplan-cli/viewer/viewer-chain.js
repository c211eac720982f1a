// handplan viewer, chain plans: draws a handplan.chain-view/1 page (a chain hand's grasp from
// `handplan grasp`, its poses computed by the Rust side) with the helpers of viewer.js, which
// is pasted before this file in the same script element.
//
// Every colliding shape of the model is a set of outline points in its body's frame (a hull's
// vertices); a frame fills the convex hull of each shape's projected points, farther shapes
// first, as `grasp --picture` draws it. The scene is shown with the palm normal up.
//
// As viewer.js: no template placeholders and no closing script tag in this file.

"use strict";

const CHAIN_VIEW_FORMAT = "handplan.chain-view/1";
const CHAIN_PALM_COLOR = "#a9adb3";
const CHAIN_BALL_COLOR = "#f4a73b";

/** A rotation (rows) taking palm-frame vectors to the view frame, whose z is the palm normal. */
function chainViewRotation(normal) {
  const n = isVec(normal, 3) && vLen(normal) > 1e-9 ? vScale(normal, 1 / vLen(normal)) : [0, 0, 1];
  let across = null;
  for (const a of [[1, 0, 0], [0, 1, 0]]) {
    const v = vSub(a, vScale(n, vDot(n, a)));
    if (vLen(v) > 0.1) { across = vScale(v, 1 / vLen(v)); break; }
  }
  return [across, vCross(n, across), n];
}

/** Validates a chain view's data; returns a list of what is wrong (empty: fine). */
function validateChainView(view) {
  const errors = [];
  if (!view || typeof view !== "object") return ["the data is not an object"];
  const bodies = Array.isArray(view.bodies) ? view.bodies.length : 0;
  if (!bodies) errors.push("`bodies` is empty");
  if (!Array.isArray(view.fingers) || !view.fingers.length) errors.push("`fingers` is empty");
  if (!Array.isArray(view.samples) || !view.samples.length) errors.push("`samples` is empty");
  if (!Array.isArray(view.parts)) errors.push("`parts` is missing");
  if (!view.ball || !isVec(view.ball.center_m, 3) || !isNum(view.ball.radius_m)) errors.push("`ball` is not a ball");
  if (errors.length) return errors;
  view.samples.forEach((s, i) => {
    if (errors.length > 8) return;
    if (!isNum(s.t)) errors.push(`samples[${i}].t is not a number`);
    if (!Array.isArray(s.poses) || s.poses.length !== 12 * bodies) errors.push(`samples[${i}].poses has not 12 numbers per body`);
    if (i > 0 && s.t < view.samples[i - 1].t) errors.push(`samples[${i}].t goes back in time`);
  });
  view.parts.forEach((p, i) => {
    if (!(Number.isInteger(p.body) && p.body >= 0 && p.body < bodies)) errors.push(`parts[${i}].body is not a body`);
    if (!Array.isArray(p.points_m) || !p.points_m.every((q) => isVec(q, 3))) errors.push(`parts[${i}].points_m are not points`);
  });
  view.fingers.forEach((f, i) => {
    if (!(Number.isInteger(f.tip_body) && f.tip_body < bodies) || !isVec(f.tip_point_m, 3) || !isNum(f.tip_radius_m)) {
      errors.push(`fingers[${i}] has no semi-ball`);
    }
  });
  return errors;
}

/** The precomputed model of a chain view: typed arrays of poses, joints, phases, bounds. */
function buildChainModel(view) {
  const n = view.samples.length;
  const nb = view.bodies.length;
  const times = new Float64Array(n);
  const poses = new Float64Array(n * nb * 12);
  const turn = new Float64Array(n);
  const fingers = view.fingers.map((f, k) => ({
    name: typeof f.name === "string" ? f.name : `finger${k}`,
    joints: Array.isArray(f.joints) ? f.joints : [],
    tipBody: f.tip_body, tipPoint: f.tip_point_m, tipRadius: f.tip_radius_m,
  }));
  const joints = fingers.map(() => []);
  view.samples.forEach((s, i) => {
    times[i] = s.t;
    poses.set(s.poses, i * nb * 12);
    turn[i] = isNum(s.ball_turn_rad) ? s.ball_turn_rad : 0;
    fingers.forEach((_, k) => {
      const q = Array.isArray(s.joints_rad) && Array.isArray(s.joints_rad[k]) ? s.joints_rad[k] : [];
      q.forEach((v, j) => { (joints[k][j] = joints[k][j] || new Float64Array(n))[i] = v; });
    });
  });
  const R = chainViewRotation(view.palm_normal);
  const toView = (p) => [vDot(R[0], p), vDot(R[1], p), vDot(R[2], p)];
  const parts = view.parts.map((p) => ({ name: String(p.name || ""), body: p.body, finger: Number.isInteger(p.finger) ? p.finger : -1, points: p.points_m }));
  const ball = { center: view.ball.center_m, radius: view.ball.radius_m };
  const axis = view.turn && isVec(view.turn.axis, 3) ? view.turn.axis : [0, 0, 1];
  const phases = normalizePhases(view.phases, fingers.map((f) => f.name));
  // Bounds: the ball and the fingers' parts at a few samples, in the view frame (a model's
  // forearm would make the hand small).
  const pts = [];
  for (let k = 0; k < 3; k++) {
    const d = [0, 0, 0];
    d[k] = ball.radius;
    pts.push(toView(vAdd(ball.center, d)), toView(vSub(ball.center, d)));
  }
  for (const i of strideIndices(n, 12)) {
    for (const part of parts.filter((p) => p.finger >= 0)) {
      const pose = poses.subarray((i * nb + part.body) * 12, (i * nb + part.body) * 12 + 12);
      for (const q of part.points.filter((_, j) => j % 7 === 0)) pts.push(toView(chainApply(pose, q)));
    }
  }
  const checks = view.checks && typeof view.checks === "object" ? view.checks : null;
  return {
    fingers, parts, ball, axis, phases, times, poses, turn, joints, n, nb, toView,
    bounds: (() => { const b = boundingSphere(pts); return { center: b.center, radius: 1.2 * b.radius }; })(),
    checks,
    notes: Array.isArray(view.notes) ? view.notes.filter((x) => typeof x === "string") : [],
    t0: times[0], t1: times[n - 1],
    title: typeof view.hand === "string" ? view.hand : "chain plan",
  };
}

/** A pose (row-major rotation, then translation: 12 numbers) applied to a point. */
function chainApply(m, p) {
  return [
    m[0] * p[0] + m[1] * p[1] + m[2] * p[2] + m[9],
    m[3] * p[0] + m[4] * p[1] + m[5] * p[2] + m[10],
    m[6] * p[0] + m[7] * p[1] + m[8] * p[2] + m[11],
  ];
}

/** Rodrigues: `p` turned by `angle` about the unit `axis`. */
function chainRotate(axis, angle, p) {
  const c = Math.cos(angle);
  const s = Math.sin(angle);
  const k = vScale(axis, 1 / (vLen(axis) || 1));
  return vAdd(vAdd(vScale(p, c), vScale(vCross(k, p), s)), vScale(k, vDot(k, p) * (1 - c)));
}

/** The nearest sample's index at time t (poses are not blended: a rotation would shear). */
function chainSampleAt(model, t) {
  const { i0, i1, f } = sampleBlend(model.times, t);
  return f < 0.5 ? i0 : i1;
}

/**
 * Everything drawn at sample i, projected by P (view-frame points): filled silhouettes with
 * their depth, the semi-balls and the ball with its surface marks, farthest first.
 */
function chainFrameItems(model, i, P, scale) {
  const items = [];
  const at = (body) => model.poses.subarray((i * model.nb + body) * 12, (i * model.nb + body) * 12 + 12);
  for (const part of model.parts) {
    const pose = at(part.body);
    const screen = part.points.map((q) => P(model.toView(chainApply(pose, q))));
    const depth = screen.reduce((d, s) => d + s[2], 0) / Math.max(1, screen.length);
    items.push({ kind: "hull", outline: convexHull2D(screen), depth, finger: part.finger, name: part.name });
  }
  model.fingers.forEach((f, k) => {
    const c = P(model.toView(chainApply(at(f.tipBody), f.tipPoint)));
    items.push({ kind: "disc", c, r: f.tipRadius * scale, depth: c[2], finger: k, name: `${f.name}.tip` });
  });
  const c = P(model.toView(model.ball.center));
  // Six marks fixed in the ball, turned as the plan turns it.
  const marks = [[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1]].map((d) => {
    const p = vAdd(model.ball.center, chainRotate(model.axis, model.turn[i], vScale(d, model.ball.radius)));
    return P(model.toView(p));
  });
  items.push({ kind: "ball", c, r: model.ball.radius * scale, depth: c[2], marks, name: "object" });
  items.sort((a, b) => a.depth - b.depth);
  return items;
}

function startChainViewer(view) {
  const $ = (id) => document.getElementById(id);
  const fail = (text) => {
    $("message").textContent = text;
    $("message").hidden = false;
    document.body.classList.add("has-error");
    window.handplanViewer = { ready: false, error: text, seek() {}, frameTimeMs: () => 0, phaseAt: () => "" };
  };
  const errors = validateChainView(view);
  if (errors.length) {
    fail(`The embedded chain plan cannot be shown:\n  \u2022 ${errors.slice(0, 8).join("\n  \u2022 ")}`);
    return;
  }
  const model = buildChainModel(view);
  const scene = $("scene");
  const chart = $("chart");
  const sctx = scene.getContext("2d");
  const cctx = chart.getContext("2d");
  const slider = $("time-slider");
  const playBtn = $("play");
  const speedSel = $("speed");
  const fingerColor = (k) => (k >= 0 ? FINGER_COLORS[k % FINGER_COLORS.length] : CHAIN_PALM_COLOR);

  $("plan-title").textContent = model.title;
  $("plan-info").textContent = `${model.fingers.length} fingers \u00b7 ${model.n} samples \u00b7 ${(model.t1 - model.t0).toFixed(2)} s \u00b7 ${model.parts.length} shapes`;
  for (const [k, f] of model.fingers.entries()) {
    const item = document.createElement("span");
    item.className = "legend-item";
    const sw = document.createElement("i");
    sw.style.background = fingerColor(k);
    item.append(sw, document.createTextNode(f.name));
    $("legend").append(item);
  }
  $("joint-legend").textContent = "each finger's joints (rad) in its colour";
  $("view-frame").hidden = true;
  // The paper viewer's key (its targets, its gait marks) does not apply here.
  for (const key of document.querySelectorAll(".key")) key.hidden = true;
  slider.min = String(model.t0);
  slider.max = String(model.t1);
  slider.step = "any";

  // The side panel: the phase, the check, the planner's notes (why this grasp).
  const panel = $("checks");
  panel.textContent = "";
  const add = (tag, cls, text, parent = panel) => {
    const e = document.createElement(tag);
    if (cls) e.className = cls;
    if (text !== undefined) e.textContent = text;
    parent.append(e);
    return e;
  };
  add("h2", "", "Phase");
  const phaseKindEl = add("p", "phase-kind");
  phaseKindEl.id = "phase-kind";
  const phaseNoteEl = add("p", "phase-note");
  phaseNoteEl.id = "phase-note";
  add("h2", "", "Checks");
  const c = model.checks;
  if (c) {
    const summary = add("p", c.clean ? "good" : "bad",
      `${c.clean ? "clean" : "NOT clean"}${isNum(c.min_clearance_m) ? ` \u00b7 min clearance ${fmtMm(c.min_clearance_m)}` : ""}`);
    summary.id = "check-summary";
    const list = add("ul", "events");
    for (const e of Array.isArray(c.interference) ? c.interference : []) {
      const li = add("li", "event interference", undefined, list);
      const b = add("button", "", `${e.a} \u2194 ${e.b}: ${fmtMm(e.depth_m)} deep${isNum(e.t) ? ` @ ${fmtTime(e.t)}` : ""}`, li);
      b.type = "button";
      b.addEventListener("click", () => { setPlaying(false); seek(e.t); });
    }
  } else {
    add("p", "muted", "This plan has no checks.");
  }
  if (model.notes.length) {
    const d = add("details", "replanning");
    d.open = true;
    add("summary", "", `the planner's notes (${model.notes.length})`, d);
    const ul = add("ul", "", undefined, d);
    for (const line of model.notes) add("li", "", line, ul);
  }

  let cam = null;
  let view3 = "default";
  let time = model.t0;
  let lastFrameMs = 0;
  let shownPhase = -2;
  let lastItems = [];

  function drawScene(i) {
    const W = cam.width;
    const H = cam.height;
    sctx.fillStyle = "#f7f8fa";
    sctx.fillRect(0, 0, W, H);
    const P = makeProjector(cam);
    const items = chainFrameItems(model, i, P, cam.scale);
    for (const it of items) {
      if (it.kind === "hull") {
        if (it.outline.length < 3) continue;
        sctx.beginPath();
        it.outline.forEach((p, j) => (j ? sctx.lineTo(p[0], p[1]) : sctx.moveTo(p[0], p[1])));
        sctx.closePath();
        // Nearer shapes (larger depth) deeper in colour, farther ones paler.
        sctx.fillStyle = shade(fingerColor(it.finger), clamp(0.35 - 3 * it.depth, 0.05, 0.7));
        sctx.fill();
        sctx.strokeStyle = shade(fingerColor(it.finger), -0.35);
        sctx.lineWidth = 1;
        sctx.stroke();
      } else if (it.kind === "disc") {
        sctx.beginPath();
        sctx.arc(it.c[0], it.c[1], Math.max(1, it.r), 0, 2 * Math.PI);
        sctx.fillStyle = shade(fingerColor(it.finger), 0.2);
        sctx.fill();
        sctx.strokeStyle = shade(fingerColor(it.finger), -0.4);
        sctx.stroke();
      } else {
        sctx.globalAlpha = 0.85;
        sctx.beginPath();
        sctx.arc(it.c[0], it.c[1], Math.max(1, it.r), 0, 2 * Math.PI);
        sctx.fillStyle = CHAIN_BALL_COLOR;
        sctx.fill();
        sctx.globalAlpha = 1;
        sctx.strokeStyle = shade(CHAIN_BALL_COLOR, -0.4);
        sctx.stroke();
        // The marks on the near side show how the ball has turned.
        for (const m of it.marks) {
          if (m[2] < it.c[2]) continue;
          sctx.beginPath();
          sctx.arc(m[0], m[1], 3, 0, 2 * Math.PI);
          sctx.fillStyle = "#7a3e00";
          sctx.fill();
        }
      }
    }
    lastItems = items;
  }

  let chartGeom = null;
  function drawChart(t) {
    const { w, h } = { w: chart.clientWidth, h: chart.clientHeight };
    cctx.clearRect(0, 0, w, h);
    const plot = { x0: 48, x1: w - 12, y0: 10, y1: h - 22 };
    let lo = Infinity;
    let hi = -Infinity;
    for (const fj of model.joints) for (const s of fj) for (const v of s || []) { lo = Math.min(lo, v); hi = Math.max(hi, v); }
    const ticks = niceTicks(lo, hi, 4);
    const x = linearScale(model.t0, model.t1, plot.x0, plot.x1);
    const y = linearScale(ticks.lo, ticks.hi, plot.y1, plot.y0);
    cctx.font = "11px sans-serif";
    model.phases.forEach((p, k) => {
      const a = x(Math.max(p.start_s, model.t0));
      const b = x(Math.min(p.end_s, model.t1));
      cctx.fillStyle = k % 2 ? "rgba(0,0,0,0.04)" : "rgba(0,0,0,0)";
      cctx.fillRect(a, plot.y0, b - a, plot.y1 - plot.y0);
      cctx.fillStyle = "#666";
      if (b - a > cctx.measureText(p.name).width + 4) cctx.fillText(p.name, a + 3, plot.y0 + 11);
    });
    for (const tick of ticks.ticks) {
      cctx.fillStyle = "#666";
      cctx.fillText(fmtNum(tick), 4, y(tick) + 4);
    }
    model.joints.forEach((fj, k) => {
      cctx.strokeStyle = fingerColor(k);
      cctx.lineWidth = 1.5;
      for (const s of fj) {
        if (!s) continue;
        cctx.beginPath();
        for (const i of strideIndices(model.n, 1500)) {
          const px = x(model.times[i]);
          const py = y(s[i]);
          if (i === 0) cctx.moveTo(px, py); else cctx.lineTo(px, py);
        }
        cctx.stroke();
      }
    });
    cctx.strokeStyle = "#222";
    cctx.beginPath();
    cctx.moveTo(x(t), plot.y0);
    cctx.lineTo(x(t), plot.y1);
    cctx.stroke();
    cctx.fillStyle = "#666";
    cctx.fillText(fmtTime(t), Math.min(x(t) + 3, w - 60), plot.y1 + 14);
    chartGeom = { plot, x };
  }

  function drawNow() {
    if (!cam) return;
    const start = performance.now();
    const i = chainSampleAt(model, time);
    drawScene(i);
    drawChart(time);
    $("time-label").textContent = `${fmtTime(time - model.t0)} / ${fmtTime(model.t1 - model.t0)}`;
    const pi = phaseIndexAt(model.phases, time);
    if (pi !== shownPhase) {
      shownPhase = pi;
      const p = pi >= 0 ? model.phases[pi] : null;
      const label = $("phase-label");
      label.textContent = p ? p.name : "\u2014";
      label.dataset.phase = p ? p.name : "";
      label.dataset.kind = p ? p.kind : "";
      phaseKindEl.textContent = p ? `${p.name} \u00b7 ${fmtTime(p.start_s)} \u2013 ${fmtTime(p.end_s)}` : "";
      phaseNoteEl.textContent = p && p.note ? p.note : "";
    }
    if (document.activeElement !== slider || player.isPlaying()) slider.value = String(time);
    lastFrameMs = performance.now() - start;
  }

  function seek(t) {
    const v = Number(t);
    time = clamp(Number.isFinite(v) ? v : model.t0, model.t0, model.t1);
    drawNow();
    return lastFrameMs;
  }

  const player = makePlayback(playBtn, speedSel, {
    t0: model.t0, t1: model.t1, get: () => time, set: (t) => { time = t; },
  }, drawNow);
  const setPlaying = player.setPlaying;

  function resize() {
    const s = sizeCanvas(scene, sctx);
    cam = cam ? { ...cam, width: s.w, height: s.h } : fitCamera(model.bounds.center, model.bounds.radius, s.w, s.h, view3);
    sizeCanvas(chart, cctx);
    drawNow();
  }
  function setView(name) {
    view3 = name;
    cam = fitCamera(model.bounds.center, model.bounds.radius, cam.width, cam.height, name);
    drawNow();
  }

  slider.addEventListener("input", () => { setPlaying(false); seek(parseFloat(slider.value)); });
  for (const name of ["reset", "front", "side", "top"]) {
    $(`view-${name}`).addEventListener("click", () => setView(name === "reset" ? "default" : name));
  }
  attachCameraControls(scene, () => cam, (c) => { cam = c; requestAnimationFrame(drawNow); });
  chart.addEventListener("pointerdown", (ev) => {
    if (!chartGeom) return;
    const rect = chart.getBoundingClientRect();
    const px = clamp(ev.clientX - rect.left, chartGeom.plot.x0, chartGeom.plot.x1);
    setPlaying(false);
    seek(chartGeom.x.invert(px));
  });
  document.addEventListener("keydown", (ev) => {
    const tag = ev.target && ev.target.tagName;
    if (tag === "SELECT" || tag === "BUTTON" || (tag === "INPUT" && ev.target !== slider)) return;
    if (ev.key === " ") { ev.preventDefault(); setPlaying(!player.isPlaying()); }
  });
  if (typeof ResizeObserver !== "undefined") new ResizeObserver(() => resize()).observe(scene.parentElement);
  window.addEventListener("resize", resize);
  resize();

  window.handplanViewer = {
    ready: true,
    kind: "chain",
    startupMs: performance.now(),
    seek,
    frameTimeMs: () => lastFrameMs,
    phaseAt: (t) => phaseAt(model.phases, Number(t)),
    time: () => time,
    duration: () => model.t1 - model.t0,
    // What the last frame drew: [{kind, name}] farthest first.
    drawn: () => lastItems.map((it) => ({ kind: it.kind, name: it.name })),
    setView,
    play: () => setPlaying(true),
    pause: () => setPlaying(false),
  };
}

if (typeof module !== "undefined") {
  Object.assign(module.exports, {
    CHAIN_VIEW_FORMAT, chainViewRotation, validateChainView, buildChainModel, chainApply, chainRotate,
    chainSampleAt, chainFrameItems,
  });
}
