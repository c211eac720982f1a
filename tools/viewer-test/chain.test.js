// Unit tests of the chain plans' viewer (viewer-chain.js), loaded after viewer.js as the page
// loads them: run with
//   node --test tools/viewer-test/
"use strict";

const test = require("node:test");
const assert = require("node:assert/strict");
const fs = require("node:fs");
const path = require("node:path");
const vm = require("node:vm");

const dir = path.join(__dirname, "..", "..", "crates", "handplan-cli", "viewer");
const source = ["viewer.js", "viewer-chain.js"].map((f) => fs.readFileSync(path.join(dir, f), "utf8")).join("\n");
const sandbox = { module: { exports: {} }, console };
vm.runInNewContext(source, sandbox);
const V = sandbox.module.exports;
// Arrays made in the sandbox are of its realm: compare their plain copies.
const plain = (x) => JSON.parse(JSON.stringify(x));

// A body turned 90 deg about z and moved; a box on it; a semi-ball at its tip.
const ROT_Z = [0, -1, 0, 1, 0, 0, 0, 0, 1];
function view(extra = {}) {
  return {
    format: V.CHAIN_VIEW_FORMAT,
    hand: "test",
    palm_normal: [0, 0, 1],
    bodies: ["palm", "tip"],
    fingers: [{ name: "f", joints: ["j"], tip_body: 1, tip_point_m: [0.01, 0, 0], tip_radius_m: 0.005 }],
    parts: [{ name: "box", body: 1, finger: 0, points_m: [[0, 0, 0], [0.01, 0, 0], [0, 0.01, 0], [0.01, 0.01, 0]] }],
    ball: { center_m: [0, 0, 0.05], radius_m: 0.02 },
    turn: { axis: [0, 0, 1], angle_rad: Math.PI / 2 },
    phases: [{ name: "turn", kind: "operate", start_s: 0, end_s: 1, note: "" }],
    samples: [
      { t: 0, poses: [1, 0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0], joints_rad: [[0]], ball_turn_rad: 0 },
      { t: 1, poses: [1, 0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, ...ROT_Z, 0.02, 0, 0], joints_rad: [[1]], ball_turn_rad: Math.PI / 2 },
    ],
    ...extra,
  };
}

test("a pose is a row-major rotation then a translation", () => {
  const p = V.chainApply([...ROT_Z, 0.02, 0, 0], [0.01, 0, 0]);
  assert.deepEqual(plain(p.map((x) => Math.round(x * 1e9) / 1e9)), [0.02, 0.01, 0]);
});

test("the view frame's z is the palm normal and the frame is a rotation", () => {
  for (const n of [[1, 0, 0], [0, 0, -1], [0.3, -0.4, 0.866]]) {
    const R = V.chainViewRotation(n);
    const len = Math.hypot(...n);
    R[2].forEach((x, k) => assert.ok(Math.abs(x - n[k] / len) < 1e-12));
    for (let a = 0; a < 3; a++) {
      for (let b = 0; b < 3; b++) {
        const dot = R[a].reduce((s, x, k) => s + x * R[b][k], 0);
        assert.ok(Math.abs(dot - (a === b ? 1 : 0)) < 1e-12, `${a}.${b} = ${dot}`);
      }
    }
    // Right-handed: the determinant is +1.
    const c = V.vCross(R[0], R[1]);
    assert.ok(Math.abs(V.vDot(c, R[2]) - 1) < 1e-12);
  }
});

test("Rodrigues turns a point about the axis", () => {
  const p = V.chainRotate([0, 0, 2], Math.PI / 2, [1, 0, 0]);
  [0, 1, 0].forEach((x, k) => assert.ok(Math.abs(p[k] - x) < 1e-12));
});

test("a frame draws every part, every semi-ball and the ball, farthest first", () => {
  const model = V.buildChainModel(view());
  const P = (p) => [p[0] * 1000, -p[1] * 1000, p[2]];
  const items = V.chainFrameItems(model, 1, P, 1000);
  assert.deepEqual(plain(items.map((i) => i.kind).sort()), ["ball", "disc", "hull"]);
  for (let k = 1; k < items.length; k++) assert.ok(items[k - 1].depth <= items[k].depth);
  // The semi-ball at the tip of the turned body: [0.02, 0.01, 0].
  const disc = items.find((i) => i.kind === "disc");
  assert.ok(Math.abs(disc.c[0] - 20) < 1e-9 && Math.abs(disc.c[1] + 10) < 1e-9, `${disc.c}`);
  assert.equal(disc.r, 5);
  // The ball's mark at +x turned a quarter about z is at +y.
  const ball = items.find((i) => i.kind === "ball");
  assert.ok(ball.marks.some((m) => Math.abs(m[0]) < 1e-9 && Math.abs(m[1] + 20) < 1e-9), JSON.stringify(ball.marks));
});

test("the nearest sample is shown, and bad data is named", () => {
  const model = V.buildChainModel(view());
  assert.equal(V.chainSampleAt(model, 0.4), 0);
  assert.equal(V.chainSampleAt(model, 0.6), 1);
  assert.deepEqual(plain(V.validateChainView(view())), []);
  const bad = view({ parts: [{ name: "x", body: 7, finger: 0, points_m: [[0, 0, 0]] }] });
  assert.match(V.validateChainView(bad).join(";"), /parts\[0\]\.body/);
  const short = view();
  short.samples[1].poses = [1, 2, 3];
  assert.match(V.validateChainView(short).join(";"), /samples\[1\]\.poses/);
  assert.match(V.validateChainView(view({ samples: [] })).join(";"), /samples/);
});
