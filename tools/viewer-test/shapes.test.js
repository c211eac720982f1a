// Unit tests of the viewer's object shapes (sphere, cylinder, box): run with
//   node --test tools/viewer-test/
"use strict";

const test = require("node:test");
const assert = require("node:assert/strict");
const V = require("../../crates/handplan-cli/viewer/viewer.js");

const close = (a, b, eps = 1e-9, msg = "") =>
  assert.ok(Math.abs(a - b) <= eps, `${msg} expected ${b}, got ${a} (eps ${eps})`);
const closeVec = (a, b, eps = 1e-9, msg = "") =>
  a.forEach((x, i) => close(x, b[i], eps, `${msg}[${i}]`));

/** Two fingers, 11 samples translating the object up by 1 cm, with the given object. */
function planWith(object) {
  const finger = (name, tx) => ({
    name, link_lengths_m: [0.054, 0.0384, 0.0267], tip_radius_m: 0.012, link_radii_m: [0.01, 0.01, 0.01],
    palm_from_base: [[1, 0, 0, tx], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]],
  });
  const samples = Array.from({ length: 11 }, (_, i) => i / 10).map((t) => ({
    t,
    fingers: [{ joints_rad: [0, Math.PI / 2, 0, 0] }, { joints_rad: [0, Math.PI / 2, t, 0] }],
    object_pose: [[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0.09 + 0.01 * t], [0, 0, 0, 1]],
  }));
  return {
    format: "handplan.plan/2",
    hand: { name: "t", palm: { shape: "box", half_extents_m: [0.07, 0.07, 0.01], center_m: [0, 0, -0.01] },
      fingers: [finger("thumb", -0.05), finger("index", 0.05)] },
    object,
    phases: [{ name: "grasp", start_s: 0, end_s: 1 }],
    samples,
    checks: { pairs: [{ a: "thumb.tip", b: "object", min_distance_m: 0.004, t: 0.5 }] },
  };
}

const BOX = { shape: "box", size_m: [0.06, 0.04, 0.02], center_m: [0, 0, 0.09], rpy_rad: [0, 0, Math.PI / 2] };
const CYL = { shape: "cylinder", radius_m: 0.03, length_m: 0.1, center_m: [0, 0, 0.09], rpy_rad: [Math.PI / 2, 0, 0] };

test("a box and a cylinder plan build a model with the shape recognised", () => {
  for (const [object, kind, bound] of [[BOX, "box", Math.hypot(0.06, 0.04, 0.02) / 2], [CYL, "cylinder", Math.hypot(0.03, 0.05)]]) {
    const plan = planWith(object);
    assert.deepEqual(V.validatePlan(plan), { errors: [], warnings: [] }, kind);
    const m = V.buildModel(plan);
    assert.equal(m.objectShape.kind, kind);
    assert.equal(m.objectRadius, 0, `${kind}: no ball drawn`);
    close(m.objectShape.boundingRadius, bound, 1e-12, kind);
    assert.ok(m.bounds.radius >= bound, `${kind}: the bounds hold the object`);
    // The frame at a sample: the pose's translation, the object's own rotation on top.
    const s = V.stateAt(m, 1);
    const f = V.objectFrame(m.objectShape, s.objRot, s.objCenter);
    closeVec(f.c, [0, 0, 0.1], 1e-12);
    closeVec(f.R, m.objectShape.r0, 1e-12);
  }
  const sphere = V.buildModel(planWith({ shape: "sphere", radius_m: 0.035, center_m: [0, 0, 0.09] }));
  assert.equal(sphere.objectShape.kind, "sphere");
  assert.equal(sphere.objectRadius, 0.035);
});

test("broken object sizes warn and draw nothing, never throw", () => {
  for (const object of [
    { ...BOX, size_m: [0.06, -0.04, 0.02] }, { ...BOX, size_m: [0.06, 0.04] }, { ...BOX, size_m: undefined },
    { ...CYL, length_m: 0 }, { ...CYL, radius_m: "x" }, { shape: "sphere", radius_m: NaN },
    { shape: "torus", radius_m: 0.03 }, 7,
  ]) {
    const plan = planWith(object);
    const v = V.validatePlan(plan);
    assert.deepEqual(v.errors, []);
    assert.equal(v.warnings.length, 1, JSON.stringify(object));
    const m = V.buildModel(plan);
    assert.equal(m.objectShape, null);
    assert.equal(m.objectRadius, 0);
  }
});

test("rpyMatrix is Rz(yaw) Ry(pitch) Rx(roll)", () => {
  // Yaw 90 deg: x -> y; roll 90 deg: z -> -y; pitch 90 deg: z -> x.
  closeVec(V.m3Apply(V.rpyMatrix([0, 0, Math.PI / 2]), [1, 0, 0]), [0, 1, 0], 1e-12);
  closeVec(V.m3Apply(V.rpyMatrix([Math.PI / 2, 0, 0]), [0, 0, 1]), [0, -1, 0], 1e-12);
  closeVec(V.m3Apply(V.rpyMatrix([0, Math.PI / 2, 0]), [0, 0, 1]), [1, 0, 0], 1e-12);
  // Roll first, then yaw: z -> -y -> x.
  closeVec(V.m3Apply(V.rpyMatrix([Math.PI / 2, 0, Math.PI / 2]), [0, 0, 1]), [1, 0, 0], 1e-12);
});

test("nearest surface points and outward normals of a box and a cylinder", () => {
  const box = V.parseObject({ shape: "box", size_m: [0.06, 0.04, 0.02], center_m: [0, 0, 0] }).shape;
  let r = V.shapeSurfacePoint(box, [0.1, 0.01, 0]);
  closeVec(r.point, [0.03, 0.01, 0]); closeVec(r.normal, [1, 0, 0]);
  r = V.shapeSurfacePoint(box, [0.01, 0.005, -0.008]); // inside, nearest the -z face
  closeVec(r.point, [0.01, 0.005, -0.01]); closeVec(r.normal, [0, 0, -1]);
  r = V.shapeSurfacePoint(box, [0.04, 0.03, 0]); // off an edge
  closeVec(r.point, [0.03, 0.02, 0]); closeVec(r.normal, [Math.SQRT1_2, Math.SQRT1_2, 0]);
  const cyl = V.parseObject({ shape: "cylinder", radius_m: 0.03, length_m: 0.1 }).shape;
  r = V.shapeSurfacePoint(cyl, [0, 0.05, 0.01]);
  closeVec(r.point, [0, 0.03, 0.01]); closeVec(r.normal, [0, 1, 0]);
  r = V.shapeSurfacePoint(cyl, [0.01, 0, 0.045]); // inside, nearest the top face
  closeVec(r.point, [0.01, 0, 0.05]); closeVec(r.normal, [0, 0, 1]);
  // Placed and rotated: the cylinder's axis along palm y (roll 90 deg), centre (0, 0, 0.09).
  const rolled = V.parseObject(CYL).shape;
  const frame = V.objectFrame(rolled, [1, 0, 0, 0, 1, 0, 0, 0, 1], [0, 0, 0.09]);
  r = V.objectSurfacePoint(rolled, frame, [0, 0, 0.2]);
  closeVec(r.point, [0, 0, 0.12], 1e-12); closeVec(r.normal, [0, 0, 1], 1e-12);
  r = V.objectSurfacePoint(rolled, frame, [0, 0.08, 0.09]);
  closeVec(r.point, [0, 0.05, 0.09], 1e-12); closeVec(r.normal, [0, 1, 0], 1e-12);
});

test("objectOutline and convexHull2D", () => {
  const box = V.parseObject(BOX).shape;
  const frame = V.objectFrame(box, [1, 0, 0, 0, 1, 0, 0, 0, 1], [0, 0, 0.09]);
  const corners = V.objectOutline(box, frame);
  assert.equal(corners.length, 8);
  // Yaw 90 deg: the 6 cm edge runs along palm y.
  closeVec(corners[7], [-0.02, 0.03, 0.1], 1e-12);
  const cyl = V.parseObject(CYL).shape;
  assert.equal(V.objectOutline(cyl, V.objectFrame(cyl, [1, 0, 0, 0, 1, 0, 0, 0, 1], [0, 0, 0]), 16).length, 32);
  const hull = V.convexHull2D([[0, 0], [2, 0], [1, 1], [2, 2], [0, 2], [1, 0]]);
  assert.deepEqual(hull.map((p) => p.join(",")).sort(), ["0,0", "0,2", "2,0", "2,2"]);
});

// The model's link shapes (a hand built from a URDF or MJCF model): frames as handplan's
// Finger::link_frames, shapes read from the plan's hand.
test("link frames start at the joint points with x along the links", () => {
  const finger = {
    link_lengths_m: [0.054, 0.0384, 0.0267],
    palm_from_base: [[0, -1, 0, 0.05], [1, 0, 0, 0.02], [0, 0, 1, 0.015], [0, 0, 0, 1]],
  };
  const q = [0.3, 2.0, 0.5, 0.33];
  const pts = V.fingerPoints(finger, q);
  for (let k = 2; k <= 4; k++) {
    const f = V.linkFrame(finger, q, k);
    closeVec(f.c, pts[k - 2], 1e-12, `link ${k} origin`);
    const end = V.vAdd(f.c, V.m3Apply(f.R, [finger.link_lengths_m[k - 2], 0, 0]));
    closeVec(end, pts[k - 1], 1e-12, `link ${k} end`);
  }
  // Link 1 turns about the base's z with theta1 only.
  const f1 = V.linkFrame(finger, q, 1);
  closeVec(V.m3Apply(f1.R, [0, 0, 1]), [0, 0, 1], 1e-12, "link 1 z");
});

test("link shapes are read, placed, and the unreadable ones warned of", () => {
  const a4 = 0.0267;
  // A capsule along link 4 (its z turned onto the link's x), a box, a sphere, a cylinder.
  const along = [[0, 0, 1, a4 / 2], [0, 1, 0, 0], [-1, 0, 0, 0], [0, 0, 0, 1]];
  const at = (x) => [[1, 0, 0, x], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]];
  const warnings = [];
  const shapes = V.parseLinkShapes([
    { link: 4, shape: { type: "capsule", radius_m: 0.008, half_length_m: a4 / 2 }, link_from_shape: along },
    { link: 3, shape: { type: "box", half_extents_m: [0.01, 0.005, 0.004] }, link_from_shape: at(0.02) },
    { link: 2, shape: { type: "sphere", radius_m: 0.006 }, link_from_shape: at(0.01) },
    { link: 1, shape: { type: "cylinder", radius_m: 0.01, half_length_m: 0.005 }, link_from_shape: at(0) },
    { link: 5, shape: { type: "sphere", radius_m: 0.006 }, link_from_shape: at(0) },
    { link: 2, shape: { type: "cone", radius_m: 0.006 }, link_from_shape: at(0) },
  ], warnings);
  assert.deepEqual(shapes.map((x) => x.kind), ["capsule", "box", "sphere", "cylinder"]);
  assert.equal(warnings.length, 2);
  assert.ok(warnings[1].includes("cone"), warnings[1]);
  const finger = { link_lengths_m: [0.054, 0.0384, a4], palm_from_base: at(0.05) };
  const q = [0.2, 1.9, 0.4, 0.27];
  const pts = V.fingerPoints(finger, q);
  const frame = V.linkShapeFrame(finger, q, shapes[0]);
  const ends = [a4 / 2, -a4 / 2].map((h) => V.vAdd(frame.c, V.m3Apply(frame.R, [0, 0, h])));
  // The capsule's axis runs from the link's first joint point to the semi-ball centre.
  closeVec(ends[0], pts[3], 1e-12, "capsule's +z end at O4");
  closeVec(ends[1], pts[2], 1e-12, "capsule's -z end at O3");
  // A shape's part name in a check maps to its link.
  assert.deepEqual(V.parsePartName("index.link4#2", ["thumb", "index"]), { kind: "link", finger: 1, link: 4 });
});

test("a plan whose hand has link shapes builds and carries them", () => {
  const plan = planWith({ shape: "sphere", radius_m: 0.03, center_m: [0, 0, 0.09] });
  plan.hand.fingers[1].link_shapes = [
    { link: 3, shape: { type: "box", half_extents_m: [0.01, 0.005, 0.004] },
      link_from_shape: [[1, 0, 0, 0.02], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]] },
  ];
  const model = V.buildModel(plan);
  assert.equal(model.fingers[0].link_shapes.length, 0);
  assert.equal(model.fingers[1].link_shapes.length, 1);
  assert.equal(model.fingers[1].link_shapes[0].shape.kind, "box");
});
