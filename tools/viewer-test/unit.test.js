// Unit tests of the viewer's pure functions (no DOM): run with
//   node --test tools/viewer-test/
"use strict";

const test = require("node:test");
const assert = require("node:assert/strict");
const V = require("../../crates/handplan-cli/viewer/viewer.js");

const close = (a, b, eps = 1e-9, msg = "") =>
  assert.ok(Math.abs(a - b) <= eps, `${msg} expected ${b}, got ${a} (eps ${eps})`);
const closeVec = (a, b, eps = 1e-9, msg = "") =>
  a.forEach((x, i) => close(x, b[i], eps, `${msg}[${i}]`));

function camera(view, extra = {}) {
  return V.fitCamera([0, 0, 0], 0.1, 800, 600, view) && {
    ...V.withView({ az: 0, el: 0, scale: 1000, target: [0, 0, 0], width: 800, height: 600 }, view),
    ...extra,
  };
}

// A finger whose base sits at (0.05, 0, 0) with x radially outward.
const FINGER = {
  link_lengths_m: [0.054, 0.0384, 0.0267],
  palm_from_base: [[1, 0, 0, 0.05], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]],
};

test("front view: +x goes right, +z goes up, +y goes away", () => {
  const cam = camera("front");
  closeVec(V.project(cam, [0, 0, 0]), [400, 300, 0]);
  closeVec(V.project(cam, [0.01, 0, 0]), [410, 300, 0]);
  closeVec(V.project(cam, [0, 0, 0.01]), [400, 290, 0]);
  const p = V.project(cam, [0, 0.01, 0]);
  closeVec(p.slice(0, 2), [400, 300]);
  assert.ok(p[2] < 0, "+y is farther from a front viewer");
});

test("side view: +y goes right, +z up, +x towards the viewer", () => {
  const cam = camera("side");
  closeVec(V.project(cam, [0, 0.01, 0]), [410, 300, 0]);
  closeVec(V.project(cam, [0, 0, 0.02]), [400, 280, 0]);
  closeVec(V.project(cam, [0.01, 0, 0]), [400, 300, 0.01]);
});

test("top view: +x right, +y up, +z towards the viewer", () => {
  const cam = camera("top");
  closeVec(V.project(cam, [0.01, 0, 0]), [410, 300, 0]);
  closeVec(V.project(cam, [0, 0.01, 0]), [400, 290, 0]);
  closeVec(V.project(cam, [0, 0, 0.01]), [400, 300, 0.01]);
});

test("target projects to the canvas centre", () => {
  const cam = camera("default", { target: [0.1, -0.2, 0.3] });
  closeVec(V.project(cam, [0.1, -0.2, 0.3]), [400, 300, 0]);
});

test("camera basis is orthonormal for any orbit", () => {
  let cam = camera("default");
  for (let i = 0; i < 20; i++) {
    cam = V.orbit(cam, 37 * i - 300, 11 * i - 90);
    const { right, up, eye } = V.cameraBasis(cam);
    close(V.vLen(right), 1, 1e-12);
    close(V.vLen(up), 1, 1e-12);
    close(V.vLen(eye), 1, 1e-12);
    close(V.vDot(right, up), 0, 1e-12);
    close(V.vDot(right, eye), 0, 1e-12);
    close(V.vDot(up, eye), 0, 1e-12);
    // Right-handed: right x up = eye (screen y is flipped, so this keeps mirror images out).
    closeVec(V.vCross(right, up), eye, 1e-12);
  }
});

test("orbit keeps distances (projection + depth is a rigid map)", () => {
  const pts = [[0, 0, 0], [0.05, 0.01, -0.02], [-0.03, 0.04, 0.09], [0.01, -0.07, 0.03]];
  let cam = camera("default");
  const dist3 = (cam, p, q) => {
    const a = V.project(cam, p);
    const b = V.project(cam, q);
    return Math.hypot((a[0] - b[0]) / cam.scale, (a[1] - b[1]) / cam.scale, a[2] - b[2]);
  };
  for (let k = 0; k < 10; k++) {
    cam = V.orbit(cam, 40, -25);
    for (let i = 0; i < pts.length; i++)
      for (let j = i + 1; j < pts.length; j++) close(dist3(cam, pts[i], pts[j]), V.vDist(pts[i], pts[j]), 1e-12);
  }
});

test("orbit clamps the elevation to the poles", () => {
  const cam = V.orbit(camera("default"), 0, 1e6);
  close(cam.el, Math.PI / 2, 1e-12);
  const low = V.orbit(camera("default"), 0, -1e6);
  close(low.el, -Math.PI / 2, 1e-12);
});

test("zoom scales offsets from the centre by the factor", () => {
  const cam = camera("default");
  const z = V.zoom(cam, 2.5);
  close(z.scale, cam.scale * 2.5, 1e-9);
  const p = [0.02, -0.01, 0.03];
  const a = V.project(cam, p);
  const b = V.project(z, p);
  close(b[0] - 400, 2.5 * (a[0] - 400), 1e-9);
  close(b[1] - 300, 2.5 * (a[1] - 300), 1e-9);
});

test("zoom about an anchor keeps the point under the anchor fixed", () => {
  const cam = camera("default");
  const p = [0.02, -0.01, 0.03];
  const [ax, ay] = V.project(cam, p);
  for (const f of [0.5, 1.7, 3]) {
    const b = V.project(V.zoom(cam, f, ax, ay), p);
    close(b[0], ax, 1e-9);
    close(b[1], ay, 1e-9);
  }
});

test("pan moves the scene with the mouse", () => {
  const cam = camera("default");
  const p = [0.01, 0.02, 0.03];
  const a = V.project(cam, p);
  const b = V.project(V.pan(cam, 15, -7), p);
  close(b[0] - a[0], 15, 1e-9);
  close(b[1] - a[1], -7, 1e-9);
});

test("fitCamera frames the scene box in every standard view", () => {
  // A hand-sized box; fitCamera gets the bounding sphere of its corners.
  const lo = [-0.07, -0.07, -0.024];
  const hi = [0.07, 0.07, 0.125];
  const corners = [];
  for (let i = 0; i < 8; i++) corners.push([i & 1 ? hi[0] : lo[0], i & 2 ? hi[1] : lo[1], i & 4 ? hi[2] : lo[2]]);
  const { center, radius } = V.boundingSphere(corners);
  for (const view of ["default", "front", "side", "top"]) {
    const cam = V.fitCamera(center, radius, 800, 600, view);
    closeVec(V.project(cam, center).slice(0, 2), [400, 300]);
    const ps = corners.map((c) => V.project(cam, c));
    for (const p of ps) assert.ok(p[0] >= 0 && p[0] <= 800 && p[1] >= 0 && p[1] <= 600, `${view}: ${p}`);
    // ...and uses a good part of the canvas.
    const h = Math.max(...ps.map((p) => p[1])) - Math.min(...ps.map((p) => p[1]));
    const w = Math.max(...ps.map((p) => p[0])) - Math.min(...ps.map((p) => p[0]));
    assert.ok(Math.max(w / 800, h / 600) > 0.5, `${view}: only ${w}x${h} px`);
  }
});

test("linear scale maps the domain ends to the plot box and inverts", () => {
  const x = V.linearScale(0, 20, 52, 1000);
  close(x(0), 52);
  close(x(20), 1000);
  close(x(10), 526);
  close(x.invert(52), 0);
  close(x.invert(1000), 20);
  // Angles: larger values go up (smaller y) in the plot box [top=20, bottom=200].
  const y = V.linearScale(-1, 2, 200, 20);
  close(y(-1), 200);
  close(y(2), 20);
  close(y.invert(y(0.37)), 0.37, 1e-12);
  // Degenerate domain goes to the middle instead of NaN.
  close(V.linearScale(1, 1, 0, 100)(1), 50);
});

test("nice ticks cover the data with 1-2-5 steps", () => {
  const a = V.niceTicks(0, 4, 5);
  assert.deepEqual(a.ticks, [0, 1, 2, 3, 4]);
  const b = V.niceTicks(0.13, 2.87, 5);
  close(b.step, 0.5);
  assert.ok(b.lo <= 0.13 && b.hi >= 2.87);
  assert.deepEqual(b.ticks, [0, 0.5, 1, 1.5, 2, 2.5, 3]);
  const c = V.niceTicks(-0.6, 0.6, 4);
  assert.ok(c.ticks.includes(0));
  for (const t of c.ticks) close(t / c.step, Math.round(t / c.step), 1e-9);
  for (const [lo, hi] of [[0, 1e-4], [3, 3000], [-7.3, -7.1], [0, 20]]) {
    const r = V.niceTicks(lo, hi, 5);
    assert.ok(r.ticks.length >= 2 && r.ticks.length <= 11, `${lo}..${hi}: ${r.ticks}`);
    assert.ok(r.lo <= lo && r.hi >= hi);
    assert.ok([1, 2, 5, 10].some((m) => Math.abs(r.step / Math.pow(10, Math.floor(Math.log10(r.step))) - m) < 1e-9));
  }
  // Flat data still gives a usable axis.
  const f = V.niceTicks(1.5707963, 1.5707963, 4);
  assert.ok(f.hi > f.lo && f.ticks.length >= 2);
});

test("FK: initial pose puts the tip at base + (0, 0, a2+a3+a4)", () => {
  const pts = V.fingerPoints(FINGER, [0, Math.PI / 2, 0, 0]);
  closeVec(pts[0], [0.05, 0, 0], 1e-12);
  closeVec(pts[1], [0.05, 0, 0.054], 1e-12);
  closeVec(pts[3], [0.05, 0, 0.054 + 0.0384 + 0.0267], 1e-12);
  // Any abduction t1 leaves a straight-up finger unchanged.
  closeVec(V.fingerPoints(FINGER, [0.4, Math.PI / 2, 0, 0])[3], pts[3], 1e-12);
});

test("FK: rotated base, link lengths kept, flexion in the t1 plane", () => {
  // Base at azimuth 90 deg: base x = palm y.
  const f = { ...FINGER, palm_from_base: [[0, -1, 0, 0], [1, 0, 0, 0.05], [0, 0, 1, 0], [0, 0, 0, 1]] };
  const q = [0, 0, 0, 0]; // flat: pointing along base x
  closeVec(V.fingerPoints(f, q)[3], [0, 0.05 + 0.1191, 0], 1e-12);
  const q2 = [0.3, 1.1, 0.4, 0.25];
  const p = V.fingerPoints(f, q2);
  close(V.vDist(p[0], p[1]), 0.054, 1e-12);
  close(V.vDist(p[1], p[2]), 0.0384, 1e-12);
  close(V.vDist(p[2], p[3]), 0.0267, 1e-12);
  // Flexion about one axis: all points lie in a vertical plane at azimuth t1 (in base frame).
  const b = V.fingerPoints(FINGER, q2).map((x) => [x[0] - 0.05, x[1], x[2]]);
  for (const x of b.slice(1)) close(Math.atan2(x[1], x[0]), 0.3, 1e-9);
});

test("decimateMinMax keeps first/last, bounds the count and keeps extremes", () => {
  const n = 20001;
  const vals = Array.from({ length: n }, (_, i) => Math.sin(i / 300) + (i === 12345 ? 5 : 0) - (i === 777 ? 4 : 0));
  const idx = V.decimateMinMax(n, 1000, (i) => vals[i]);
  assert.equal(idx[0], 0);
  assert.equal(idx[idx.length - 1], n - 1);
  assert.ok(idx.length <= 2 * 1000 + 2, `count ${idx.length}`);
  assert.ok(idx.includes(12345), "spike kept");
  assert.ok(idx.includes(777), "dip kept");
  for (let i = 1; i < idx.length; i++) assert.ok(idx[i] > idx[i - 1], "strictly increasing");
  // The decimated min/max equal the full ones.
  const dv = idx.map((i) => vals[i]);
  close(Math.max(...dv), Math.max(...vals));
  close(Math.min(...dv), Math.min(...vals));
  // Short series come back whole.
  assert.deepEqual(V.decimateMinMax(5, 1000, (i) => i), [0, 1, 2, 3, 4]);
  assert.deepEqual(V.decimateMinMax(0, 10, () => 0), []);
});

test("strideIndices keeps first/last and bounds the count", () => {
  const idx = V.strideIndices(20001, 2000);
  assert.equal(idx.length, 2000);
  assert.equal(idx[0], 0);
  assert.equal(idx[idx.length - 1], 20000);
  for (let i = 1; i < idx.length; i++) assert.ok(idx[i] > idx[i - 1]);
  assert.deepEqual(V.strideIndices(3, 2000), [0, 1, 2]);
});

test("phaseAt uses half-open phases and clamps outside", () => {
  const phases = [
    { name: "approach", start_s: 0, end_s: 1 },
    { name: "grasp", start_s: 1, end_s: 2 },
    { name: "operate", start_s: 2, end_s: 3 },
    { name: "return", start_s: 3, end_s: 4 },
  ];
  assert.equal(V.phaseAt(phases, 0), "approach");
  assert.equal(V.phaseAt(phases, 0.999), "approach");
  assert.equal(V.phaseAt(phases, 1), "grasp");
  assert.equal(V.phaseAt(phases, 2.5), "operate");
  assert.equal(V.phaseAt(phases, 4), "return");
  assert.equal(V.phaseAt(phases, 9), "return");
  assert.equal(V.phaseAt(phases, -1), "approach");
  assert.equal(V.phaseAt([], 1), "");
  assert.equal(V.phaseAt(undefined, 1), "");
});

test("sampleBlend brackets t", () => {
  const times = new Float64Array([0, 0.1, 0.2, 0.3]);
  assert.deepEqual(V.sampleBlend(times, -1), { i0: 0, i1: 1, f: 0 });
  const b = V.sampleBlend(times, 0.15);
  assert.equal(b.i0, 1);
  assert.equal(b.i1, 2);
  close(b.f, 0.5, 1e-9);
  const e = V.sampleBlend(times, 5);
  assert.equal(e.i0, 3);
  assert.equal(e.i1, 3);
});

test("closestSegmentPoints", () => {
  const r = V.closestSegmentPoints([0, 0, 0], [1, 0, 0], [0.5, 1, -1], [0.5, 1, 1]);
  close(r.dist, 1);
  closeVec(r.a, [0.5, 0, 0]);
  closeVec(r.b, [0.5, 1, 0]);
  // Point vs segment, clamped to an end.
  const q = V.closestSegmentPoints([2, 1, 0], [2, 1, 0], [0, 0, 0], [1, 0, 0]);
  closeVec(q.b, [1, 0, 0]);
  close(q.dist, Math.SQRT2);
  // Parallel segments.
  close(V.closestSegmentPoints([0, 0, 0], [1, 0, 0], [0, 2, 0], [1, 2, 0]).dist, 2);
});

test("parsePartName", () => {
  const names = ["thumb", "index", "middle", "ring"];
  assert.deepEqual(V.parsePartName("index.link3", names), { kind: "link", finger: 1, link: 3 });
  assert.deepEqual(V.parsePartName("ring.tip", names), { kind: "tip", finger: 3 });
  assert.deepEqual(V.parsePartName("palm", names), { kind: "palm" });
  assert.deepEqual(V.parsePartName("object", names), { kind: "object" });
  assert.equal(V.parsePartName("pinky.link2", names).kind, "unknown");
  assert.equal(V.parsePartName("index.link9", names).kind, "unknown");
  assert.equal(V.parsePartName(undefined, names).kind, "unknown");
});

function tinyPlan() {
  const finger = (name, tx) => ({
    name, link_lengths_m: [0.054, 0.0384, 0.0267], tip_radius_m: 0.012, link_radii_m: [0.01, 0.01, 0.01],
    palm_from_base: [[1, 0, 0, tx], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]],
  });
  const samples = Array.from({ length: 11 }, (_, i) => i / 10).map((t) => ({
    t,
    fingers: [{ joints_rad: [0, Math.PI / 2 + t, 0, 0] }, { joints_rad: [0, Math.PI / 2, t, 0] }],
    object_pose: [[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0.09 + 0.01 * t], [0, 0, 0, 1]],
  }));
  return {
    format: "handplan.plan/1",
    hand: { name: "t", palm: { shape: "box", half_extents_m: [0.07, 0.07, 0.01], center_m: [0, 0, -0.01] },
      fingers: [finger("thumb", -0.05), finger("index", 0.05)] },
    object: { shape: "sphere", radius_m: 0.035, center_m: [0, 0, 0.09] },
    phases: [{ name: "approach", start_s: 0, end_s: 0.5 }, { name: "grasp", start_s: 0.5, end_s: 1 }],
    rate_hz: 10,
    samples,
    checks: { pairs: [{ a: "thumb.link3", b: "index.link3", min_distance_m: 0.004, t: 0.5 }], unknown_field: 1 },
  };
}

test("validatePlan accepts a good plan and reports broken ones", () => {
  assert.deepEqual(V.validatePlan(tinyPlan()).errors, []);
  assert.ok(V.validatePlan(null).errors.length > 0);
  assert.ok(V.validatePlan([]).errors.length > 0);
  assert.ok(V.validatePlan({ format: "other" }).errors.length > 0);
  const p = tinyPlan();
  p.samples[1].fingers.pop();
  assert.match(V.validatePlan(p).errors[0], /samples\[1\]/);
  const q = tinyPlan();
  delete q.phases;
  assert.equal(V.validatePlan(q).errors.length, 0);
  assert.ok(V.validatePlan(q).warnings.length > 0);
});

test("buildModel + stateAt interpolate and fall back to FK tips", () => {
  const m = V.buildModel(tinyPlan());
  assert.equal(m.n, 11);
  assert.equal(m.events.length, 1);
  assert.equal(m.events[0].partA.kind, "link");
  const s = V.stateAt(m, 0.25);
  close(s.joints[0][1], Math.PI / 2 + 0.25, 1e-12);
  close(s.objCenter[2], 0.0925, 1e-12);
  // No tip_m in the samples: traces come from FK.
  closeVec(m.traces[1][0], [0.05, 0, 0.1191], 1e-12);
  assert.ok(m.bounds.radius > 0.05);
  assert.equal(V.activeEvents(m, 0.5).length, 1);
  assert.equal(V.activeEvents(m, 0).length, 0);
});

// --- handplan.plan/2: phases, schedule, quality --------------------------------

const NAMES4 = ["thumb", "index", "middle", "ring"];

/** The phase program of a gait: approach, grasp, strokes with rounds of re-placements between. */
function gaitPhases(strokes, replaceS = 1, strokeS = 2) {
  const out = [];
  let t = 0;
  const add = (name, kind, d, extra = {}) => { out.push({ name, kind, start_s: t, end_s: t + d, ...extra }); t += d; };
  add("approach", "approach", 2, { holding: [false, false, false, false] });
  add("grasp", "grasp", 1.5, { holding: [false, false, false, false] });
  for (let i = 0; i < strokes; i++) {
    if (i) for (const f of NAMES4) add(`re-place ${f}`, "replace", replaceS, { finger: f, holding: NAMES4.map((n) => n !== f), note: `${f} lifted` });
    add(`operate ${i + 1}`, "operate", strokeS, { holding: [true, true, true, true] });
  }
  add("return", "return", 2, { holding: [true, true, true, true] });
  return out;
}

test("phaseKind: the plan/2 kind, else from the name (plan/1)", () => {
  assert.equal(V.phaseKind({ name: "x", kind: "replace" }), "replace");
  assert.equal(V.phaseKind({ name: "grasp" }), "grasp");
  assert.equal(V.phaseKind({ name: "operate" }), "operate");
  assert.equal(V.phaseKind({ name: "operate 3" }), "operate");
  assert.equal(V.phaseKind({ name: "return" }), "return");
  assert.equal(V.phaseKind({ name: "approach" }), "approach");
  assert.equal(V.phaseKind({ name: "re-place index" }), "replace");
  // An unknown kind string falls back to the name; an unknown name is an approach (as in Rust).
  assert.equal(V.phaseKind({ name: "operate 2", kind: "wiggle" }), "operate");
  assert.equal(V.phaseKind({ name: "graspy" }), "approach");
  assert.equal(V.phaseKind(null), "approach");
});

test("normalizePhases keeps holding, the re-placed finger and the note", () => {
  const raw = [
    { name: "approach", start_s: 0, end_s: 1 },
    { name: "re-place index", start_s: 1, end_s: 2, kind: "replace", finger: "index", holding: [true, false, true, true], note: "why" },
    { name: "re-place pinky", start_s: 2, end_s: 3, kind: "replace", finger: "pinky", holding: [true, true] },
    { name: "operate 2", start_s: 3, end_s: 4, kind: "operate", finger: "index", holding: [1, true, true, true] },
    { name: "bad", start_s: "4", end_s: 5 },
    null,
  ];
  const p = V.normalizePhases(raw, NAMES4);
  assert.equal(p.length, 4);
  assert.deepEqual(p[0], { name: "approach", start_s: 0, end_s: 1, kind: "approach", holding: null, finger: "", lifted: -1, note: "" });
  assert.deepEqual(p[1].holding, [true, false, true, true]);
  assert.equal(p[1].lifted, 1);
  assert.equal(p[1].note, "why");
  // An unknown finger keeps its name for the label but marks nothing; a holding
  // list of the wrong length is ignored.
  assert.equal(p[2].finger, "pinky");
  assert.equal(p[2].lifted, -1);
  assert.equal(p[2].holding, null);
  // `finger` counts on replace phases only; holding is true only for true.
  assert.equal(p[3].finger, "");
  assert.deepEqual(p[3].holding, [false, true, true, true]);
  assert.deepEqual(V.normalizePhases(undefined, NAMES4), []);
});

test("phaseTitle names the lifted finger of a re-placement", () => {
  const [op, rp] = V.normalizePhases([
    { name: "operate 1", start_s: 0, end_s: 1, kind: "operate" },
    { name: "re-place index", start_s: 1, end_s: 2, kind: "replace", finger: "index" },
  ], NAMES4);
  assert.equal(V.phaseTitle(op), "operate 1");
  assert.equal(V.phaseTitle(rp), "re-place index (index lifted)");
  assert.equal(V.phaseTitle({ name: "re-place ?", kind: "replace", finger: "" }), "re-place ?");
  assert.equal(V.phaseTitle(null), "");
});

test("phaseIndexAt follows phaseAt's rules", () => {
  const p = V.normalizePhases(gaitPhases(2), NAMES4);
  assert.equal(V.phaseIndexAt(p, 0), 0);
  assert.equal(V.phaseIndexAt(p, 3.5), 2);
  assert.equal(V.phaseIndexAt(p, 5.5), 3);
  assert.equal(V.phaseIndexAt(p, 6.49), 3);
  assert.equal(V.phaseIndexAt(p, 6.5), 4);
  assert.equal(V.phaseIndexAt(p, 1e9), p.length - 1);
  assert.equal(V.phaseIndexAt(p, -1), 0);
  assert.equal(V.phaseIndexAt([], 1), -1);
  assert.equal(V.phaseAt(p, 6.6), "re-place index");
});

test("groupPhases: a round of re-placements is one run", () => {
  const p = V.normalizePhases(gaitPhases(3), NAMES4);
  const g = V.groupPhases(p);
  assert.deepEqual(g.map((x) => x.kind),
    ["approach", "grasp", "operate", "replace", "operate", "replace", "operate", "return"]);
  assert.deepEqual(g[3], { kind: "replace", first: 3, last: 6 });
  // The runs cover every phase once, in order.
  let next = 0;
  for (const x of g) { assert.equal(x.first, next); next = x.last + 1; }
  assert.equal(next, p.length);
  assert.deepEqual(V.groupPhases([]), []);
});

test("phaseShortNames: fingers, stroke numbers, a cut name", () => {
  const [rp] = V.normalizePhases([{ name: "re-place middle", kind: "replace", finger: "middle", start_s: 0, end_s: 1 }], NAMES4);
  assert.deepEqual(V.phaseShortNames(rp), ["re-place middle", "middle", "m"]);
  assert.deepEqual(V.phaseShortNames({ name: "operate 12", kind: "operate" }), ["operate 12", "op 12", "12"]);
  assert.deepEqual(V.phaseShortNames({ name: "approach", kind: "approach" }), ["approach", "appr\u2026"]);
  assert.deepEqual(V.phaseShortNames({ name: "grasp", kind: "grasp" }), ["grasp"]);
});

/** Invariants of phase band labels: inside their band less the padding, in order, no overlap. */
function checkLabels(labels, measure, pad = 3) {
  for (const l of labels) {
    const w = measure(l.text);
    assert.ok(l.xm - w / 2 >= l.x0 + pad - 1e-9 && l.xm + w / 2 <= l.x1 - pad + 1e-9, `"${l.text}" leaves [${l.x0}, ${l.x1}]`);
  }
  for (let i = 1; i < labels.length; i++) {
    const a = labels[i - 1];
    const b = labels[i];
    assert.ok(a.xm + measure(a.text) / 2 <= b.xm - measure(b.text) / 2, `"${a.text}" overlaps "${b.text}"`);
  }
}

test("phaseBandLabels: the four phases of a plan/1 file get their names", () => {
  const p = V.normalizePhases([
    { name: "approach", start_s: 0, end_s: 1 }, { name: "grasp", start_s: 1, end_s: 2 },
    { name: "operate", start_s: 2, end_s: 3 }, { name: "return", start_s: 3, end_s: 4 },
  ], NAMES4);
  const measure = (s) => 6 * s.length;
  const labels = V.phaseBandLabels(p, V.linearScale(0, 4, 52, 1000), measure);
  assert.deepEqual(labels.map((l) => l.text), ["approach", "grasp", "operate", "return"]);
  checkLabels(labels, measure);
});

test("phaseBandLabels with 34 phases: names, short names, group labels or none by width", () => {
  const p = V.normalizePhases(gaitPhases(7), NAMES4);
  assert.equal(p.length, 34);
  const measure = (s) => 6 * s.length;
  const at = (width) => {
    const labels = V.phaseBandLabels(p, V.linearScale(0, p[p.length - 1].end_s, 0, width), measure);
    checkLabels(labels, measure);
    return labels.map((l) => l.text);
  };
  // Wide: every phase has its full name.
  const wide = at(20000);
  assert.equal(wide.length, 34);
  assert.deepEqual(wide.slice(0, 4), ["approach", "grasp", "operate 1", "re-place thumb"]);
  // About a real chart (1200 px, 27.6 px per re-placement): short names.
  const mid = at(1200);
  assert.equal(mid.length, 34);
  assert.ok(mid.includes("t") || mid.includes("thumb"), mid.join(","));
  assert.ok(mid.includes("op 1") || mid.includes("operate 1"), mid.join(","));
  // Narrow (re-placements ~5.5 px): one label per round of re-placements.
  const narrow = at(240);
  assert.ok(narrow.filter((s) => /\u00d74$/.test(s)).length === 6, narrow.join(","));
  assert.ok(!narrow.includes("t"), narrow.join(","));
  // Tiny: labels only where something fits, maybe none.
  assert.ok(at(20).length <= 3);
});

test("phaseBandLabels: a single narrow phase stays unlabelled", () => {
  const p = V.normalizePhases([
    { name: "approach", start_s: 0, end_s: 10 }, { name: "grasp", start_s: 10, end_s: 10.05 },
    { name: "return", start_s: 10.05, end_s: 20 },
  ], NAMES4);
  const labels = V.phaseBandLabels(p, V.linearScale(0, 20, 0, 800), (s) => 6 * s.length);
  assert.deepEqual(labels.map((l) => l.text), ["approach", "return"]);
});

test("gripWeightsAt is piecewise linear and constant outside the keys", () => {
  const keys = [{ t: 1, weights: [0, 0] }, { t: 2, weights: [1, 1] }, { t: 3, weights: [1, 0] }];
  assert.deepEqual(V.gripWeightsAt(keys, 0), [0, 0]);
  closeVec(V.gripWeightsAt(keys, 1.25), [0.25, 0.25], 1e-12);
  assert.deepEqual(V.gripWeightsAt(keys, 2), [1, 1]);
  closeVec(V.gripWeightsAt(keys, 2.5), [1, 0.5], 1e-12);
  assert.deepEqual(V.gripWeightsAt(keys, 9), [1, 0]);
  // Two keys at one time: a step.
  assert.deepEqual(V.gripWeightsAt([{ t: 1, weights: [0] }, { t: 1, weights: [1] }], 1), [1]);
  assert.equal(V.gripWeightsAt([], 1), null);
  assert.equal(V.gripWeightsAt(undefined, 1), null);
});

test("inSpans and holdingAt: the phase's holding set, narrowed by the contact spans", () => {
  assert.ok(V.inSpans([[0, 1], [2, 3]], 2.5));
  assert.ok(V.inSpans([[0, 1]], 1));
  assert.ok(!V.inSpans([[0, 1], [2, 3]], 1.5));
  assert.ok(!V.inSpans(undefined, 1));
  const [rp] = V.normalizePhases([{ name: "re-place index", kind: "replace", finger: "index", start_s: 5, end_s: 6, holding: [true, false, true, true] }], NAMES4);
  const model = { fingers: NAMES4.map((name) => ({ name })), contactSpans: null };
  assert.deepEqual(V.holdingAt(model, rp, 5.5), [true, false, true, true]);
  model.contactSpans = [[[2, 10]], [[2, 5.15], [5.65, 10]], [[2, 5.4]], []];
  assert.deepEqual(V.holdingAt(model, rp, 5.5), [true, false, false, false]);
  assert.deepEqual(V.holdingAt(model, null, 5.5), [false, false, false, false]);
  assert.deepEqual(V.holdingAt(model, { holding: null }, 5.5), [false, false, false, false]);
});

test("fmtNum: three significant digits, exponents for extremes", () => {
  assert.equal(V.fmtNum(0.041234), "0.0412");
  assert.equal(V.fmtNum(2.37), "2.37");
  assert.equal(V.fmtNum(123456), "1.23e+5");
  assert.equal(V.fmtNum(2.31e-7), "2.31e-7");
  assert.equal(V.fmtNum(0), "0");
  assert.equal(V.fmtNum(-0.5), "-0.5");
  assert.equal(V.fmtNum(NaN), "?");
  assert.equal(V.fmtNum(null), "?");
});

const QUALITY = {
  epsilon_l1: 0.0412, volume_l1: 2.31e-7, force_closure: true, holding_alpha: 2.37, least_friction: 0.31,
  normal_forces_n: [1.84, 0.92, 1.07, 0.71], gravity_in_palm: [0, 0, -9.81],
};

test("qualityRows: every field of grasp.quality, the holding margin green", () => {
  const rows = V.qualityRows(QUALITY, NAMES4);
  const by = Object.fromEntries(rows.map((r) => [r.key, r]));
  assert.deepEqual(rows.map((r) => r.key), ["epsilon", "volume", "closure", "holding", "friction", "forces", "gravity"]);
  assert.equal(by.epsilon.text, "0.0412");
  assert.equal(by.volume.text, "2.31e-7");
  assert.deepEqual([by.closure.text, by.closure.cls], ["yes", "good"]);
  assert.deepEqual([by.holding.text, by.holding.cls], ["2.37 \u00d7 weight", "good"]);
  assert.equal(by.friction.text, "\u03bc = 0.31");
  assert.equal(by.forces.text, "thumb 1.84, index 0.92, middle 1.07, ring 0.71");
  assert.equal(by.gravity.text, "[0, 0, -9.81]");
});

test("qualityRows: a weak grasp is red, a partial object shows what it has", () => {
  const weak = V.qualityRows({ ...QUALITY, holding_alpha: 0.62, force_closure: false, epsilon_l1: -0.01, least_friction: null }, NAMES4);
  const by = Object.fromEntries(weak.map((r) => [r.key, r]));
  assert.deepEqual([by.holding.text, by.holding.cls], ["0.62 \u00d7 weight (does not hold)", "bad"]);
  assert.deepEqual([by.closure.text, by.closure.cls], ["no", "bad"]);
  assert.equal(by.epsilon.cls, "bad");
  assert.equal(by.friction.cls, "bad");
  assert.match(by.friction.text, /none/);
  // Exactly 1 holds.
  assert.equal(V.qualityRows({ holding_alpha: 1 }, NAMES4)[0].cls, "good");
  // Partial and broken fields are left out; extra forces get a generic name.
  const part = V.qualityRows({ holding_alpha: "3", force_closure: true, normal_forces_n: [1, "x", 2, 3, 4] }, NAMES4);
  assert.deepEqual(part.map((r) => r.key), ["closure", "forces"]);
  assert.equal(part[1].text, "thumb 1, index ?, middle 2, ring 3, finger4 4");
  assert.deepEqual(V.qualityRows(undefined, NAMES4), []);
  assert.deepEqual(V.qualityRows(null, NAMES4), []);
  assert.deepEqual(V.qualityRows([1, 2], NAMES4), []);
});

function tinyPlan2() {
  const p = tinyPlan();
  p.format = "handplan.plan/2";
  p.phases = [
    { name: "grasp", start_s: 0, end_s: 0.4, kind: "grasp", holding: [false, false] },
    { name: "re-place index", start_s: 0.4, end_s: 0.7, kind: "replace", finger: "index", holding: [true, false], note: "index rolled to its rim" },
    { name: "operate 2", start_s: 0.7, end_s: 1, kind: "operate", holding: [true, true] },
  ];
  p.contact_spans = [[[0, 1]], [[0, 0.45], [0.6, 1]]];
  p.grip = { force_n: 1.5, keys: [{ t: 0.3, weights: [0, 0] }, { t: 0.4, weights: [1, 1] }, { t: 0.45, weights: [1, 0] }, { t: "x", weights: [1, 1] }] };
  p.grasp = { id: 13, name: "precision sphere", quality: { holding_alpha: 1.5 } };
  p.checks.replanning = ["tried A: rejected", 7, "took B"];
  return p;
}

test("buildModel reads the plan/2 schedule and quality", () => {
  const p = tinyPlan2();
  assert.deepEqual(V.validatePlan(p), { errors: [], warnings: [] });
  const m = V.buildModel(p);
  assert.deepEqual(m.phases.map((x) => x.kind), ["grasp", "replace", "operate"]);
  assert.equal(m.phases[1].lifted, 1);
  assert.deepEqual(m.contactSpans, [[[0, 1]], [[0, 0.45], [0.6, 1]]]);
  assert.equal(m.gripKeys.length, 3, "the key with a bad time is dropped");
  assert.deepEqual(m.quality, { holding_alpha: 1.5 });
  assert.deepEqual(m.replanning, ["tried A: rejected", "took B"]);
  assert.equal(m.title, "t \u00b7 precision sphere");
  assert.deepEqual(V.holdingAt(m, m.phases[1], 0.5), [true, false]);
});

test("buildModel of a plan/1 file: kinds from names, no schedule", () => {
  const m = V.buildModel(tinyPlan());
  assert.deepEqual(m.phases.map((x) => x.kind), ["approach", "grasp"]);
  assert.ok(m.phases.every((x) => x.holding === null && x.lifted === -1 && x.note === ""));
  assert.equal(m.contactSpans, null);
  assert.deepEqual(m.gripKeys, []);
  assert.equal(m.quality, null);
  assert.deepEqual(m.replanning, []);
});

// --- The test tools: make_plan.py --gait and make_page.py ------------------------

const path = require("node:path");
const fs = require("node:fs");
const os = require("node:os");
const { execFileSync } = require("node:child_process");

function tmpDir() { return fs.mkdtempSync(path.join(os.tmpdir(), "viewer-unit-")); }

test("make_plan.py --gait writes a plan/2 gait the viewer reads", () => {
  const dir = tmpDir();
  try {
    const out = path.join(dir, "gait.json");
    execFileSync("python3", [path.join(__dirname, "make_plan.py"), out, "--gait", "--strokes", "3", "--rate", "20"]);
    const plan = JSON.parse(fs.readFileSync(out, "utf8"));
    assert.equal(plan.format, "handplan.plan/2");
    assert.deepEqual(V.validatePlan(plan).errors, []);
    const m = V.buildModel(plan);
    assert.equal(m.phases.length, 2 + 3 + 2 * 4 + 1);
    for (const p of m.phases) {
      assert.ok(p.holding, `${p.name} has no holding`);
      if (p.kind === "replace") {
        assert.ok(p.lifted >= 0, `${p.name}: lifted ${p.finger}`);
        assert.equal(p.holding.filter(Boolean).length, 3);
        assert.equal(p.holding[p.lifted], false);
        assert.ok(p.note.includes(p.finger));
      }
    }
    // The lifted finger's tip leaves the ball in its phase (no contact span), the others keep theirs.
    const rp = m.phases.find((p) => p.kind === "replace");
    const mid = (rp.start_s + rp.end_s) / 2;
    assert.ok(!V.inSpans(m.contactSpans[rp.lifted], mid));
    assert.ok(V.gripWeightsAt(m.gripKeys, mid)[rp.lifted] === 0);
    assert.ok(m.fingers.every((_, k) => k === rp.lifted || V.inSpans(m.contactSpans[k], mid)));
    assert.equal(V.qualityRows(m.quality, m.fingers.map((f) => f.name)).length, 7);
    assert.ok(m.replanning.length > 0);
  } finally {
    fs.rmSync(dir, { recursive: true, force: true });
  }
});

test("make_page.py escapes every < of the plan JSON as \\u003c", () => {
  const dir = tmpDir();
  try {
    const plan = tinyPlan2();
    const hostile = "</script><!--<script>x";
    plan.hand.name = hostile;
    plan.phases[1].note = "a < b, <!-- c -->";
    fs.writeFileSync(path.join(dir, "p.json"), JSON.stringify(plan));
    execFileSync("python3", [path.join(__dirname, "make_page.py"), path.join(dir, "p.json"), path.join(dir, "p.html")]);
    const html = fs.readFileSync(path.join(dir, "p.html"), "utf8");
    const open = 'id="plan-data">';
    const start = html.indexOf(open) + open.length;
    const data = html.slice(start, html.indexOf("</script>", start));
    assert.ok(!data.includes("<"), data.slice(0, 200));
    assert.ok(data.includes("\\u003c/script>\\u003c!--\\u003cscript>x"));
    // It reads back as the same plan.
    assert.deepEqual(JSON.parse(data), plan);
    // The page has exactly its two script elements.
    assert.equal(html.split("<script").length - 1, 2);
  } finally {
    fs.rmSync(dir, { recursive: true, force: true });
  }
});

test("buildModel lists the planner's warnings that the ball is not held still", () => {
  const p = tinyPlan();
  p.unsettled = [
    { phase: "operate", t: 0.7, reason: "free to turn" },
    { phase: "bad", t: "soon" },
    null,
  ];
  const m = V.buildModel(p);
  const u = m.events.filter((e) => e.kind === "unsettled");
  assert.equal(u.length, 1);
  assert.equal(u[0].t, 0.7);
  assert.equal(u[0].phase, "operate");
  assert.equal(u[0].reason, "free to turn");
  assert.equal(u[0].partA.kind, "object");
  assert.ok(V.activeEvents(m, 0.7).some((e) => e.kind === "unsettled"));
  // A plan without them has none.
  assert.equal(V.buildModel(tinyPlan()).events.filter((e) => e.kind === "unsettled").length, 0);
});

// The PUMA560 of the plan file's `arm.model` (standard DH, the Rust `Arm::puma560`).
const PUMA = {
  name: "puma560",
  links: [
    [0.0, Math.PI / 2, 0.67183], [0.4318, 0, 0], [0.0203, -Math.PI / 2, 0.15005],
    [0, Math.PI / 2, 0.4318], [0, -Math.PI / 2, 0], [0, 0, 0],
  ].map(([a, alpha, d]) => ({ a_m: a, alpha_rad: alpha, d_m: d, offset_rad: 0 })),
  link_radii_m: [0.1, 0.08, 0.08, 0.05, 0.04, 0.04, 0.04],
  world_from_base: [[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]],
  flange_from_tool: [[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0.1], [0, 0, 0, 1]],
};

test("arm frames: the PUMA560's flange at qz where the toolbox puts it, the palm 0.1 m out", () => {
  const f = V.armFrames(PUMA, [0, 0, 0, 0, 0, 0]);
  assert.equal(f.length, 8);
  closeVec(f[6].t, [0.4521, -0.15005, 1.10363], 1e-12);
  // The flange's z at qz points up; the tool sits 0.1 m along it.
  closeVec(f[7].t, [0.4521, -0.15005, 1.20363], 1e-12);
  const bodies = V.armBodies(PUMA, [0, 0, 0, 0, 0, 0]);
  assert.equal(bodies.length, 7);
  closeVec(bodies[0].a, [0, 0, 0]);
  closeVec(bodies[0].b, [0, 0, 0.67183], 1e-12);
  assert.equal(bodies[3].r, 0.05);
});

test("arm frames are rotations for any posture, and the waist turns everything about z", () => {
  const q = [0.3, 0.7, -2.0, 0.4, 0.9, -0.5];
  const f = V.armFrames(PUMA, q);
  for (const x of f) {
    const R = x.R;
    for (let i = 0; i < 3; i++) {
      for (let j = 0; j < 3; j++) {
        const dot = R[i] * R[j] + R[3 + i] * R[3 + j] + R[6 + i] * R[6 + j];
        close(dot, i === j ? 1 : 0, 1e-12);
      }
    }
  }
  const turned = V.armFrames(PUMA, [q[0] + 0.5, ...q.slice(1)])[7].t;
  const [x, y, z] = f[7].t;
  closeVec(turned, [x * Math.cos(0.5) - y * Math.sin(0.5), x * Math.sin(0.5) + y * Math.cos(0.5), z], 1e-12);
});

test("an arm's body and a world box are parts by name", () => {
  const world = ["puma560.link4", "table"];
  assert.deepEqual(V.parsePartName("puma560.link4", ["thumb"], world), { kind: "world", name: "puma560.link4" });
  assert.deepEqual(V.parsePartName("table", ["thumb"], world), { kind: "world", name: "table" });
  assert.deepEqual(V.parsePartName("thumb.tip", ["thumb"], world), { kind: "tip", finger: 0 });
  assert.equal(V.parsePartName("shelf", ["thumb"], world).kind, "unknown");
});
