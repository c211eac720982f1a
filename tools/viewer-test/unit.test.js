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
