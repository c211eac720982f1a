// handplan viewer: draws a handplan.plan/3, /2 or /1 grasp plan in a self-contained page (/3: the
// hand on an arm, with the arm and the world's boxes).
//
// The Rust side inlines this file into template.html, next to viewer.css and
// the plan JSON, so the page works from disk with no network. Everything is
// plain ES2020 without libraries.
//
// The file has two halves:
//   1. Pure functions (vector math, camera/projection, chart scales, forward
//      kinematics, decimation, plan validation and precomputation). They touch
//      no DOM so node can load this file and unit-test them
//      (tools/viewer-test/unit.test.js).
//   2. The DOM viewer, started only when a document exists.
//
// Note: this file must never contain the literal template placeholders or a
// closing script tag, because it is pasted verbatim inside a script element of
// the template (tools/viewer-test/make_page.py checks this).

"use strict";

// ---------------------------------------------------------------------------
// Small vector helpers. Points are plain [x, y, z] arrays: the scene has only
// a few dozen primitives per frame, so clarity beats typed-array tricks here.
// ---------------------------------------------------------------------------

function vAdd(a, b) { return [a[0] + b[0], a[1] + b[1], a[2] + b[2]]; }
function vSub(a, b) { return [a[0] - b[0], a[1] - b[1], a[2] - b[2]]; }
function vScale(a, s) { return [a[0] * s, a[1] * s, a[2] * s]; }
function vDot(a, b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }
function vCross(a, b) {
  return [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]];
}
function vLen(a) { return Math.sqrt(vDot(a, a)); }
function vDist(a, b) { return vLen(vSub(a, b)); }
function vLerp(a, b, f) {
  return [a[0] + (b[0] - a[0]) * f, a[1] + (b[1] - a[1]) * f, a[2] + (b[2] - a[2]) * f];
}
function clamp(x, lo, hi) { return x < lo ? lo : x > hi ? hi : x; }

/** Apply a row-major 4x4 rigid transform (array of 4 rows) to a point. */
function mat4ApplyPoint(m, p) {
  return [
    m[0][0] * p[0] + m[0][1] * p[1] + m[0][2] * p[2] + m[0][3],
    m[1][0] * p[0] + m[1][1] * p[1] + m[1][2] * p[2] + m[1][3],
    m[2][0] * p[0] + m[2][1] * p[1] + m[2][2] * p[2] + m[2][3],
  ];
}

// ---------------------------------------------------------------------------
// Forward kinematics (see the plan format: joints [t1, t2, t3, t4]; t1 is the
// abduction about the base z axis, t2..t4 flex in the plane it selects).
// ---------------------------------------------------------------------------

// --- The arm (handplan.plan/3): standard DH, link i = Rz(q + offset) Tz(d) Tx(a) Rx(alpha) ---

/** The arm's bodies, as the Rust `ARM_BODY_NAMES`. */
const ARM_BODY_NAMES = ["pedestal", "link2", "link3", "link4", "link5", "link6", "tool"];

/** A rigid transform as {R (row-major 3x3), t}. */
function rigidFromRows(m) {
  return { R: [m[0][0], m[0][1], m[0][2], m[1][0], m[1][1], m[1][2], m[2][0], m[2][1], m[2][2]], t: [m[0][3], m[1][3], m[2][3]] };
}
function rigidMul(a, b) {
  return { R: m3Mul(a.R, b.R), t: vAdd(m3Apply(a.R, b.t), a.t) };
}
function rigidApply(x, p) { return vAdd(m3Apply(x.R, p), x.t); }

/**
 * Every frame of a DH arm in the world, [base, 1..5, flange, tool], as the
 * Rust `Arm::frames`: `arm` is the plan's `arm.model`.
 */
function armFrames(arm, q) {
  const frames = [rigidFromRows(arm.world_from_base)];
  for (let i = 0; i < 6; i++) {
    const l = arm.links[i];
    const th = q[i] + (l.offset_rad || 0);
    const ct = Math.cos(th), st = Math.sin(th), ca = Math.cos(l.alpha_rad), sa = Math.sin(l.alpha_rad);
    const link = {
      R: [ct, -st * ca, st * sa, st, ct * ca, -ct * sa, 0, sa, ca],
      t: [l.a_m * ct, l.a_m * st, l.d_m],
    };
    frames.push(rigidMul(frames[frames.length - 1], link));
  }
  frames.push(rigidMul(frames[6], rigidFromRows(arm.flange_from_tool)));
  return frames;
}

/** The arm's bodies as world capsules {a, b, r}: frame k's origin to frame k+1's. */
function armBodies(arm, q) {
  const f = armFrames(arm, q);
  const out = [];
  for (let k = 0; k < 7; k++) out.push({ a: f[k].t, b: f[k + 1].t, r: arm.link_radii_m[k] });
  return out;
}

/** The eight corners and six faces of a world box {center_m, size_m}. */
function worldBoxGeometry(box) {
  return boxGeometry({ center_m: box.center_m, half_extents_m: box.size_m.map((x) => x / 2) });
}


/** Link direction in the finger base frame for flexion angle phi. */
function linkDir(t1, phi) {
  const c = Math.cos(phi);
  return [c * Math.cos(t1), c * Math.sin(t1), Math.sin(phi)];
}

/**
 * Joint points O1..O4 of a finger in the palm frame. O4 is the centre of the
 * semi-ball fingertip. `finger` is a plan finger (link_lengths_m,
 * palm_from_base); `joints` is [t1, t2, t3, t4] (any indexable of 4 numbers).
 */
function fingerPoints(finger, joints) {
  const [a2, a3, a4] = finger.link_lengths_m;
  const t1 = joints[0];
  const p2 = joints[1];
  const p3 = p2 + joints[2];
  const p4 = p3 + joints[3];
  const o1 = [0, 0, 0];
  const o2 = vAdd(o1, vScale(linkDir(t1, p2), a2));
  const o3 = vAdd(o2, vScale(linkDir(t1, p3), a3));
  const o4 = vAdd(o3, vScale(linkDir(t1, p4), a4));
  const m = finger.palm_from_base;
  return [o1, o2, o3, o4].map((p) => mat4ApplyPoint(m, p));
}

/**
 * The frame of link `link` (1-4) of a finger at `joints`, in the palm frame, as handplan's
 * `Finger::link_frames`: link 1 at the base turned by theta1 about z; link k at its first
 * joint point, x along the link, turned about -y by the flexions before it. {R (row-major
 * 3x3), c}.
 */
function linkFrame(finger, joints, link) {
  const [a2, a3] = finger.link_lengths_m;
  const t1 = joints[0];
  const elevation = [0, joints[1], joints[1] + joints[2], joints[1] + joints[2] + joints[3]][link - 1];
  const start = [[0, 0, 0], [0, 0, 0], vScale(linkDir(t1, joints[1]), a2),
    vAdd(vScale(linkDir(t1, joints[1]), a2), vScale(linkDir(t1, joints[1] + joints[2]), a3))][link - 1];
  const c1 = Math.cos(t1), s1 = Math.sin(t1);
  const ce = Math.cos(elevation), se = Math.sin(elevation);
  // Rz(t1) Ry(-elevation).
  const inBase = [c1 * ce, -s1, -c1 * se, s1 * ce, c1, -s1 * se, se, 0, ce];
  const m = finger.palm_from_base;
  const palmR = [m[0][0], m[0][1], m[0][2], m[1][0], m[1][1], m[1][2], m[2][0], m[2][1], m[2][2]];
  return { R: m3Mul(palmR, inBase), c: mat4ApplyPoint(m, start) };
}

/**
 * A finger's model shapes (`link_shapes` of the plan's hand): each {link, kind, shape (as
 * parseObject's, for boxes and cylinders), radius, half (capsules), pose {R, c} in the link's
 * frame}. Shapes the viewer cannot read are left out with a warning.
 */
function parseLinkShapes(list, warnings = []) {
  if (!Array.isArray(list)) return [];
  const out = [];
  const pos = (x) => isNum(x) && x > 0;
  list.forEach((e, n) => {
    const shape = e && e.shape;
    const m = e && e.link_from_shape;
    if (!e || ![1, 2, 3, 4].includes(e.link) || !shape || !isMat4(m)) {
      warnings.push(`link_shapes[${n}] is not a link shape; not drawn`);
      return;
    }
    const pose = {
      R: [m[0][0], m[0][1], m[0][2], m[1][0], m[1][1], m[1][2], m[2][0], m[2][1], m[2][2]],
      c: [m[0][3], m[1][3], m[2][3]],
    };
    const identity = [1, 0, 0, 0, 1, 0, 0, 0, 1];
    if (shape.type === "sphere" && pos(shape.radius_m)) {
      out.push({ link: e.link, kind: "sphere", radius: shape.radius_m, pose });
    } else if (shape.type === "capsule" && pos(shape.radius_m) && pos(shape.half_length_m)) {
      out.push({ link: e.link, kind: "capsule", radius: shape.radius_m, half: shape.half_length_m, pose });
    } else if (shape.type === "cylinder" && pos(shape.radius_m) && pos(shape.half_length_m)) {
      const length = 2 * shape.half_length_m;
      out.push({ link: e.link, kind: "cylinder", pose, shape: {
        kind: "cylinder", radius: shape.radius_m, length, r0: identity,
        boundingRadius: Math.hypot(shape.radius_m, length / 2) } });
    } else if (shape.type === "box" && isVec(shape.half_extents_m, 3) && shape.half_extents_m.every(pos)) {
      const half = shape.half_extents_m.slice();
      out.push({ link: e.link, kind: "box", pose, shape: {
        kind: "box", half, size: half.map((x) => 2 * x), r0: identity,
        boundingRadius: Math.hypot(half[0], half[1], half[2]) } });
    } else {
      warnings.push(`link_shapes[${n}] (${JSON.stringify(shape.type)}) is unknown to this viewer; not drawn`);
    }
  });
  return out;
}

/** A link shape's frame in the palm frame at `joints`. */
function linkShapeFrame(finger, joints, shape) {
  const link = linkFrame(finger, joints, shape.link);
  return { R: m3Mul(link.R, shape.pose.R), c: vAdd(link.c, m3Apply(link.R, shape.pose.c)) };
}

// ---------------------------------------------------------------------------
// Camera: orthographic orbit camera around a target point.
//
// The palm frame is drawn with +z up on screen (fingers point along +z at the
// initial pose), so the camera is described by an azimuth `az` about z and an
// elevation `el` above the xy plane. `eye` is the unit vector from the target
// towards the viewer; `depth` grows towards the viewer (painter's order draws
// ascending depth, far first).
//   front: looking along +y (eye at -y), screen right = +x, up = +z
//   side:  looking along -x (eye at +x), screen right = +y, up = +z
//   top:   looking along -z (eye at +z), screen right = +x, up = +y
// ---------------------------------------------------------------------------

const DEG = Math.PI / 180;

const STANDARD_VIEWS = {
  front: { az: -90 * DEG, el: 0 },
  side: { az: 0, el: 0 },
  top: { az: -90 * DEG, el: 90 * DEG },
  // A 3/4 view from the front-right and above: shows all four fingers and the
  // ball without fingers hiding behind each other.
  default: { az: -62 * DEG, el: 24 * DEG },
};

/** Orthonormal camera basis {right, up, eye} for a camera. */
function cameraBasis(cam) {
  const ca = Math.cos(cam.az);
  const sa = Math.sin(cam.az);
  const ce = Math.cos(cam.el);
  const se = Math.sin(cam.el);
  return {
    right: [-sa, ca, 0],
    up: [-se * ca, -se * sa, ce],
    eye: [ce * ca, ce * sa, se],
  };
}

/**
 * Build a projector for a camera: p -> [screenX, screenY, depth], screen in
 * CSS pixels with y down, depth in metres towards the viewer. The basis is
 * computed once so projecting thousands of trace points per frame is cheap.
 */
function makeProjector(cam) {
  const { right, up, eye } = cameraBasis(cam);
  const cx = cam.width / 2;
  const cy = cam.height / 2;
  const s = cam.scale;
  const [tx, ty, tz] = cam.target;
  return function project(p) {
    const dx = p[0] - tx;
    const dy = p[1] - ty;
    const dz = p[2] - tz;
    return [
      cx + s * (dx * right[0] + dy * right[1] + dz * right[2]),
      cy - s * (dx * up[0] + dy * up[1] + dz * up[2]),
      dx * eye[0] + dy * eye[1] + dz * eye[2],
    ];
  };
}

function project(cam, p) { return makeProjector(cam)(p); }

/** A camera for one of STANDARD_VIEWS keeping target/scale/size of `cam`. */
function withView(cam, name) {
  const v = STANDARD_VIEWS[name] || STANDARD_VIEWS.default;
  return { ...cam, az: v.az, el: v.el };
}

/**
 * Orbit by a mouse drag of (dx, dy) CSS pixels. Elevation is clamped to the
 * poles so the view never flips upside down (which disorients more than it
 * helps with a hand that has a clear "up").
 */
function orbit(cam, dx, dy, radPerPx = 0.008) {
  return {
    ...cam,
    az: cam.az - dx * radPerPx,
    el: clamp(cam.el + dy * radPerPx, -90 * DEG, 90 * DEG),
  };
}

/**
 * Zoom by `factor` keeping the scene point under the screen anchor (ax, ay)
 * fixed, so wheel zoom goes where the mouse points. Without an anchor it
 * zooms about the canvas centre.
 */
function zoom(cam, factor, ax, ay) {
  const scale = clamp(cam.scale * factor, 1e-3, 1e9);
  const f = scale / cam.scale;
  if (ax === undefined || ay === undefined) return { ...cam, scale };
  const { right, up } = cameraBasis(cam);
  const ox = (ax - cam.width / 2) / cam.scale;
  const oy = -(ay - cam.height / 2) / cam.scale;
  const k = 1 - 1 / f;
  const target = vAdd(cam.target, vAdd(vScale(right, ox * k), vScale(up, oy * k)));
  return { ...cam, scale, target };
}

/** Pan by a drag of (dx, dy) CSS pixels: the scene follows the mouse. */
function pan(cam, dx, dy) {
  const { right, up } = cameraBasis(cam);
  const target = vSub(cam.target, vSub(vScale(right, dx / cam.scale), vScale(up, dy / cam.scale)));
  return { ...cam, target };
}

/**
 * Camera that fits a bounding sphere (centre, radius) into width x height
 * with a margin, for a named view.
 */
function fitCamera(center, radius, width, height, view = "default") {
  const r = radius > 0 ? radius : 0.1;
  // The AABB half-diagonal overestimates the projected size in most views,
  // so the margin can be small.
  const scale = (1.1 * Math.min(width, height)) / (2 * r);
  return withView({ az: 0, el: 0, scale, target: center.slice(), width, height }, view);
}

/** Bounding sphere (centre of the AABB, half its diagonal) of points. */
function boundingSphere(points) {
  if (points.length === 0) return { center: [0, 0, 0], radius: 0.1 };
  const lo = [Infinity, Infinity, Infinity];
  const hi = [-Infinity, -Infinity, -Infinity];
  for (const p of points) {
    for (let k = 0; k < 3; k++) {
      if (p[k] < lo[k]) lo[k] = p[k];
      if (p[k] > hi[k]) hi[k] = p[k];
    }
  }
  const center = vScale(vAdd(lo, hi), 0.5);
  return { center, radius: Math.max(vDist(lo, hi) / 2, 1e-3) };
}

// ---------------------------------------------------------------------------
// Chart scales.
// ---------------------------------------------------------------------------

/** Linear map domain [d0, d1] -> range [r0, r1], with .invert. */
function linearScale(d0, d1, r0, r1) {
  // A degenerate domain (a joint that never moves) maps to the range middle
  // instead of dividing by zero.
  const span = d1 - d0;
  const f = (x) => (span === 0 ? (r0 + r1) / 2 : r0 + ((x - d0) / span) * (r1 - r0));
  f.invert = (y) => (r1 === r0 ? d0 : d0 + ((y - r0) / (r1 - r0)) * span);
  f.domain = [d0, d1];
  f.range = [r0, r1];
  return f;
}

/** A "nice" step (1, 2 or 5 times a power of ten) close to span / count. */
function niceStep(span, count) {
  if (!(span > 0) || !(count > 0)) return 1;
  const raw = span / count;
  const pow = Math.pow(10, Math.floor(Math.log10(raw)));
  const m = raw / pow;
  // Geometric-midpoint thresholds pick the nearest of 1, 2, 5, 10, so the
  // tick count stays close to `count` instead of always rounding the step up.
  const nice = m >= Math.sqrt(50) ? 10 : m >= Math.sqrt(10) ? 5 : m >= Math.SQRT2 ? 2 : 1;
  return nice * pow;
}

/**
 * Nice ticks covering [lo, hi]: returns {lo, hi, step, ticks} where lo/hi are
 * widened to multiples of step, so axes end on a labelled value.
 */
function niceTicks(lo, hi, count = 5) {
  if (!(hi > lo)) {
    // Flat data: open a small window around the value so the line is visible.
    const c = Number.isFinite(lo) ? lo : 0;
    const pad = Math.abs(c) > 1e-9 ? Math.abs(c) * 0.1 : 0.1;
    lo = c - pad;
    hi = c + pad;
  }
  const step = niceStep(hi - lo, count);
  // Round to the step's precision so 0.30000000000000004 prints as 0.3 and
  // the axis ends are exactly the first and last tick.
  const digits = Math.min(20, Math.max(0, -Math.floor(Math.log10(step)) + 1));
  const round = (v) => Number(v.toFixed(digits));
  const kLo = Math.floor(lo / step + 1e-9);
  const kHi = Math.ceil(hi / step - 1e-9);
  const ticks = [];
  for (let k = kLo; k <= kHi; k++) ticks.push(round(k * step));
  return { lo: ticks[0], hi: ticks[ticks.length - 1], step: round(step), ticks };
}

// ---------------------------------------------------------------------------
// Decimation. A 20 s plan at 1 kHz has 20,001 samples per series; drawing all
// of them every frame would blow the 16 ms budget, and a screen cannot show
// more than a couple of points per pixel column anyway.
// ---------------------------------------------------------------------------

/**
 * Min/max decimation for charts: split indices 0..n-1 into `buckets` equal
 * runs and keep, per run, the index of its minimum and of its maximum (in
 * index order), plus the first and last index. Peaks survive, unlike plain
 * striding. Returns an ascending array of at most 2*buckets + 2 indices.
 */
function decimateMinMax(n, buckets, valueAt) {
  if (n <= 0) return [];
  buckets = Math.max(1, Math.floor(buckets));
  if (n <= 2 * buckets + 2) return Array.from({ length: n }, (_, i) => i);
  const out = [0];
  for (let b = 0; b < buckets; b++) {
    const start = Math.floor((b * n) / buckets);
    const end = Math.floor(((b + 1) * n) / buckets);
    let iMin = start;
    let iMax = start;
    let vMin = valueAt(start);
    let vMax = vMin;
    for (let i = start + 1; i < end; i++) {
      const v = valueAt(i);
      if (v < vMin) { vMin = v; iMin = i; }
      if (v > vMax) { vMax = v; iMax = i; }
    }
    const a = Math.min(iMin, iMax);
    const c = Math.max(iMin, iMax);
    if (a > out[out.length - 1]) out.push(a);
    if (c > out[out.length - 1]) out.push(c);
  }
  if (out[out.length - 1] !== n - 1) out.push(n - 1);
  return out;
}

/**
 * Stride decimation for 3D traces (min/max per column has no meaning for a
 * curve in space): about maxPoints evenly spaced indices, first and last kept.
 */
function strideIndices(n, maxPoints) {
  if (n <= 0) return [];
  maxPoints = Math.max(2, Math.floor(maxPoints));
  if (n <= maxPoints) return Array.from({ length: n }, (_, i) => i);
  const step = (n - 1) / (maxPoints - 1);
  const out = [];
  for (let k = 0; k < maxPoints; k++) out.push(Math.round(k * step));
  return out;
}

// ---------------------------------------------------------------------------
// Time look-ups.
// ---------------------------------------------------------------------------

/** Largest index i with times[i] <= t (clamped to the array). */
function indexAtOrBefore(times, t) {
  const n = times.length;
  if (n === 0 || t <= times[0]) return 0;
  if (t >= times[n - 1]) return n - 1;
  let lo = 0;
  let hi = n - 1;
  while (hi - lo > 1) {
    const mid = (lo + hi) >> 1;
    if (times[mid] <= t) lo = mid;
    else hi = mid;
  }
  return lo;
}

/** Bracketing samples and blend factor for time t: {i0, i1, f}. */
function sampleBlend(times, t) {
  const i0 = indexAtOrBefore(times, t);
  const i1 = Math.min(i0 + 1, times.length - 1);
  const dt = times[i1] - times[i0];
  const f = dt > 0 ? clamp((t - times[i0]) / dt, 0, 1) : 0;
  return { i0, i1, f };
}

/**
 * Name of the phase containing t. Phases are half-open [start, end) so a
 * boundary belongs to the phase that starts there; the last phase also owns
 * its end, and times outside the plan clamp to the first/last phase.
 */
function phaseAt(phases, t) {
  const i = phaseIndexAt(phases, t);
  return i < 0 ? "" : phases[i].name;
}

/** Index of the phase containing t (the rules of phaseAt), -1 without phases. */
function phaseIndexAt(phases, t) {
  if (!Array.isArray(phases) || phases.length === 0) return -1;
  for (let i = 0; i < phases.length; i++) {
    const p = phases[i];
    if (t >= p.start_s && t < p.end_s) return i;
  }
  if (t < phases[0].start_s) return 0;
  return phases.length - 1;
}

// ---------------------------------------------------------------------------
// Phases of handplan.plan/2: kinds, holding fingers, the re-placed finger.
// A gait has many phases (approach, grasp, operate 1, re-place thumb, ...,
// operate 7, return); a handplan.plan/1 file has the four named ones only.
// ---------------------------------------------------------------------------

const PHASE_KINDS = ["approach", "grasp", "operate", "replace", "return"];

/**
 * The kind of a phase: its `kind` (plan/2), else from its name as the Rust
 * side reads plan/1 files ("grasp", "operate", "return", anything else
 * "approach"), with "operate N" and "re-place X" understood too.
 */
function phaseKind(p) {
  if (p && PHASE_KINDS.includes(p.kind)) return p.kind;
  const name = String((p && p.name) || "").trim().toLowerCase();
  if (/^re-?place\b/.test(name)) return "replace";
  for (const k of ["grasp", "operate", "return"]) {
    if (name === k || name.startsWith(`${k} `)) return k;
  }
  return "approach";
}

/**
 * The plan's phases as the viewer reads them: {name, start_s, end_s, kind,
 * holding (bool per finger, or null when the plan does not say), finger (the
 * re-placed finger's name, "" if none), lifted (its index, -1 if none or
 * unknown), note ("" if none)}. Phases without numeric times are dropped.
 */
function normalizePhases(phases, fingerNames) {
  if (!Array.isArray(phases)) return [];
  return phases.filter((p) => p && isNum(p.start_s) && isNum(p.end_s)).map((p) => {
    const kind = phaseKind(p);
    const finger = kind === "replace" && typeof p.finger === "string" ? p.finger : "";
    const holding = Array.isArray(p.holding) && p.holding.length === fingerNames.length
      ? p.holding.map((h) => h === true) : null;
    return {
      name: String(p.name), start_s: p.start_s, end_s: p.end_s, kind, holding, finger,
      lifted: finger ? fingerNames.indexOf(finger) : -1,
      note: typeof p.note === "string" ? p.note : "",
    };
  });
}

/** What #phase-label says: the name, and for a re-placement the lifted finger. */
function phaseTitle(p) {
  if (!p) return "";
  return p.kind === "replace" && p.finger ? `${p.name} (${p.finger} lifted)` : p.name;
}

/**
 * Runs of consecutive phases of one kind, as {kind, first, last} (indices,
 * inclusive): the re-placements of one gait round form one run.
 */
function groupPhases(phases) {
  const groups = [];
  phases.forEach((p, i) => {
    const g = groups[groups.length - 1];
    if (g && g.kind === p.kind && g.last === i - 1) g.last = i;
    else groups.push({ kind: p.kind, first: i, last: i });
  });
  return groups;
}

/**
 * Shorter names for a band too narrow for the full one, longest first:
 * "re-place index" -> "index", "i"; "operate 3" -> "op 3", "3"; any other
 * long name cut to four letters ("approach" -> "appr\u2026").
 */
function phaseShortNames(p) {
  const out = [p.name];
  const m = /^operate\s+(\S+)$/.exec(p.name);
  if (p.kind === "replace" && p.finger) out.push(p.finger, p.finger.slice(0, 1));
  else if (m) out.push(`op ${m[1]}`, m[1]);
  else if (p.name.length > 5) out.push(`${p.name.slice(0, 4)}\u2026`);
  return out;
}

/** The text over a run of several phases that have no room for their own. */
function groupLabels(g) {
  const n = g.last - g.first + 1;
  const word = g.kind === "replace" ? "re-place" : g.kind;
  return [`${word} \u00d7${n}`, `\u00d7${n}`];
}

/**
 * Labels of the chart's phase bands: [{text, xm, x0, x1}] centred at xm, each
 * inside its band [x0, x1] less `pad` px on each side, so labels never overlap
 * and a band too narrow for any of its names stays unlabelled. A run of
 * phases of one kind (the re-placements of a round) whose members do not all
 * fit is labelled once over the run ("re-place x4") when that fits.
 * `x` maps seconds to px, `measure(text)` gives a text width in px.
 */
function phaseBandLabels(phases, x, measure, pad = 3) {
  const out = [];
  const fit = (texts, x0, x1) => texts.find((s) => measure(s) <= x1 - x0 - 2 * pad);
  const label = (text, x0, x1) => ({ text, xm: (x0 + x1) / 2, x0, x1 });
  for (const g of groupPhases(phases)) {
    const own = [];
    for (let i = g.first; i <= g.last; i++) {
      const x0 = x(phases[i].start_s);
      const x1 = x(phases[i].end_s);
      const text = fit(phaseShortNames(phases[i]), x0, x1);
      if (text) own.push(label(text, x0, x1));
    }
    if (own.length === g.last - g.first + 1 || g.first === g.last) {
      out.push(...own);
      continue;
    }
    const x0 = x(phases[g.first].start_s);
    const x1 = x(phases[g.last].end_s);
    const text = fit(groupLabels(g), x0, x1);
    if (text) out.push(label(text, x0, x1));
    else out.push(...own);
  }
  return out;
}

/** Whether t lies in one of the [start, end] spans. */
function inSpans(spans, t) {
  return Array.isArray(spans) && spans.some((s) => t >= s[0] && t <= s[1]);
}

/**
 * The grip weights per finger at t, piecewise linear between the keys and
 * constant outside them (as the Rust GripSchedule::weights_at); null without
 * keys.
 */
function gripWeightsAt(keys, t) {
  if (!Array.isArray(keys) || keys.length === 0) return null;
  let k = 0;
  while (k < keys.length && keys[k].t <= t) k++;
  if (k === 0) return keys[0].weights.slice();
  if (k >= keys.length) return keys[keys.length - 1].weights.slice();
  const a = keys[k - 1];
  const b = keys[k];
  const f = clamp((t - a.t) / Math.max(b.t - a.t, 1e-12), 0, 1);
  return a.weights.map((w, i) => w + (b.weights[i] - w) * f);
}

/**
 * The fingers that hold the ball at t, as a bool per finger: the phase's
 * holding set, narrowed by the contact spans when the plan has them (a
 * finger holds only while its tip may touch). All false without a set.
 */
function holdingAt(model, phase, t) {
  return model.fingers.map((_, k) =>
    !!(phase && phase.holding && phase.holding[k]) && (!model.contactSpans || inSpans(model.contactSpans[k], t)));
}

// ---------------------------------------------------------------------------
// Geometry used for the checks overlay.
// ---------------------------------------------------------------------------

/**
 * Closest points between segments [p1, q1] and [p2, q2] (either may be a
 * point). Returns {a, b, dist}. Standard clamped solution (Ericson, RTCD 5.1.9).
 */
function closestSegmentPoints(p1, q1, p2, q2) {
  const d1 = vSub(q1, p1);
  const d2 = vSub(q2, p2);
  const r = vSub(p1, p2);
  const a = vDot(d1, d1);
  const e = vDot(d2, d2);
  const f = vDot(d2, r);
  const EPS = 1e-15;
  let s;
  let t;
  if (a <= EPS && e <= EPS) {
    s = 0; t = 0;
  } else if (a <= EPS) {
    s = 0; t = clamp(f / e, 0, 1);
  } else {
    const c = vDot(d1, r);
    if (e <= EPS) {
      t = 0; s = clamp(-c / a, 0, 1);
    } else {
      const b = vDot(d1, d2);
      const denom = a * e - b * b;
      s = denom > EPS ? clamp((b * f - c * e) / denom, 0, 1) : 0;
      t = (b * s + f) / e;
      if (t < 0) { t = 0; s = clamp(-c / a, 0, 1); }
      else if (t > 1) { t = 1; s = clamp((b - c) / a, 0, 1); }
    }
  }
  const ca = vAdd(p1, vScale(d1, s));
  const cb = vAdd(p2, vScale(d2, t));
  return { a: ca, b: cb, dist: vDist(ca, cb) };
}

/**
 * Parse a checks part name such as "index.link3", "thumb.tip", "palm",
 * "object". Returns {kind: "link"|"tip"|"palm"|"object"|"unknown", finger, link}.
 * Unknown names are kept (listed, not drawn) so new Rust-side names never
 * break the page.
 */
function parsePartName(name, fingerNames, worldNames = []) {
  const s = String(name || "").trim();
  const lower = s.toLowerCase();
  if (lower === "palm") return { kind: "palm" };
  if (lower === "object" || lower === "ball" || lower === "obj") return { kind: "object" };
  const dot = s.indexOf(".");
  if (dot > 0) {
    const finger = fingerNames.indexOf(s.slice(0, dot));
    const rest = s.slice(dot + 1).toLowerCase();
    if (finger >= 0) {
      // A link, or one of its model shapes (`link4#2`).
      const m = /^link\s*([1234])(?:#\d+)?$/.exec(rest);
      if (m) return { kind: "link", finger, link: Number(m[1]) };
      if (rest === "tip" || rest === "fingertip") return { kind: "tip", finger };
    }
  }
  // The arm's bodies (`puma560.link4`) and the world's boxes (`table`), by name.
  if (worldNames.includes(s)) return { kind: "world", name: s };
  return { kind: "unknown" };
}

/** Palm box corners and faces (axis-aligned in the palm frame). */
function boxGeometry(palm) {
  const c = palm.center_m || [0, 0, 0];
  const h = palm.half_extents_m;
  const corners = [];
  for (let i = 0; i < 8; i++) {
    corners.push([
      c[0] + (i & 1 ? h[0] : -h[0]),
      c[1] + (i & 2 ? h[1] : -h[1]),
      c[2] + (i & 4 ? h[2] : -h[2]),
    ]);
  }
  // Faces as corner indices in cyclic order, with outward normals.
  const faces = [
    { idx: [0, 2, 6, 4], n: [-1, 0, 0] },
    { idx: [1, 5, 7, 3], n: [1, 0, 0] },
    { idx: [0, 4, 5, 1], n: [0, -1, 0] },
    { idx: [2, 3, 7, 6], n: [0, 1, 0] },
    { idx: [0, 1, 3, 2], n: [0, 0, -1] },
    { idx: [4, 6, 7, 5], n: [0, 0, 1] },
  ];
  const edges = [
    [0, 1], [2, 3], [4, 5], [6, 7],
    [0, 2], [1, 3], [4, 6], [5, 7],
    [0, 4], [1, 5], [2, 6], [3, 7],
  ];
  return { corners, faces, edges };
}

// ---------------------------------------------------------------------------
// Object shapes: sphere, cylinder (axis along the object frame's z) and box
// (edges along the object frame's axes). 3x3 rotations are flat row-major
// arrays of 9, like the model's objRot.
// ---------------------------------------------------------------------------

/** R = Rz(yaw) Ry(pitch) Rx(roll) (URDF) of [roll, pitch, yaw], flat row-major. */
function rpyMatrix(rpy) {
  const [r, p, y] = rpy;
  const cr = Math.cos(r), sr = Math.sin(r);
  const cp = Math.cos(p), sp = Math.sin(p);
  const cy = Math.cos(y), sy = Math.sin(y);
  return [
    cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr,
    sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr,
    -sp, cp * sr, cp * cr,
  ];
}

function m3Mul(a, b) {
  const out = new Array(9);
  for (let r = 0; r < 3; r++) {
    for (let c = 0; c < 3; c++) {
      out[r * 3 + c] = a[r * 3] * b[c] + a[r * 3 + 1] * b[3 + c] + a[r * 3 + 2] * b[6 + c];
    }
  }
  return out;
}
/** m v */
function m3Apply(m, v) {
  return [
    m[0] * v[0] + m[1] * v[1] + m[2] * v[2],
    m[3] * v[0] + m[4] * v[1] + m[5] * v[2],
    m[6] * v[0] + m[7] * v[1] + m[8] * v[2],
  ];
}
/** m^T v (the inverse of a rotation). */
function m3ApplyT(m, v) {
  return [
    m[0] * v[0] + m[3] * v[1] + m[6] * v[2],
    m[1] * v[0] + m[4] * v[1] + m[7] * v[2],
    m[2] * v[0] + m[5] * v[1] + m[8] * v[2],
  ];
}

/**
 * The object's frame at a sample: a sample's object_pose starts at the
 * identity rotation, the object's own orientation r0 comes on top of it.
 * Returns {R, c}: palm_from_object's rotation (flat) and translation.
 */
function objectFrame(shape, objRot, objCenter) {
  return { R: m3Mul(objRot, shape.r0), c: objCenter };
}

function objectToPalm(frame, p) { return vAdd(frame.c, m3Apply(frame.R, p)); }

/**
 * Nearest surface point and outward unit normal (object frame) of a shape to
 * a point p (object frame, centre at the origin), inside or out. On an edge or
 * inside at equal depths, one of the faces' normals.
 */
function shapeSurfacePoint(shape, p) {
  const sgn = (x) => (x < 0 ? -1 : 1);
  const fromOutside = (s, fallback) => {
    const d = vSub(p, s);
    const l = vLen(d);
    return { point: s, normal: l > 0 ? vScale(d, 1 / l) : fallback };
  };
  if (shape.kind === "sphere") {
    const l = vLen(p);
    const n = l > 0 ? vScale(p, 1 / l) : [0, 0, 1];
    return { point: vScale(n, shape.radius), normal: n };
  }
  if (shape.kind === "cylinder") {
    const R = shape.radius;
    const H = shape.length / 2;
    const rho = Math.hypot(p[0], p[1]);
    const u = rho > 0 ? [p[0] / rho, p[1] / rho, 0] : [1, 0, 0];
    const dr = rho - R;
    const dz = Math.abs(p[2]) - H;
    const axial = [0, 0, sgn(p[2])];
    if (dr > 0 || dz > 0) {
      const rr = Math.min(rho, R);
      const s = [u[0] * rr, u[1] * rr, clamp(p[2], -H, H)];
      return fromOutside(s, dr >= dz ? u : axial);
    }
    if (dr >= dz) return { point: [u[0] * R, u[1] * R, p[2]], normal: u };
    return { point: [p[0], p[1], axial[2] * H], normal: axial };
  }
  // Box.
  const h = shape.half;
  const q = [Math.abs(p[0]) - h[0], Math.abs(p[1]) - h[1], Math.abs(p[2]) - h[2]];
  let axis = 0;
  if (q[1] > q[axis]) axis = 1;
  if (q[2] > q[axis]) axis = 2;
  const face = [0, 0, 0];
  face[axis] = sgn(p[axis]);
  if (q[axis] > 0) {
    return fromOutside([clamp(p[0], -h[0], h[0]), clamp(p[1], -h[1], h[1]), clamp(p[2], -h[2], h[2])], face);
  }
  const s = p.slice();
  s[axis] = face[axis] * h[axis];
  return { point: s, normal: face };
}

/** Nearest surface point and outward normal (palm frame) of the placed object to p (palm frame). */
function objectSurfacePoint(shape, frame, p) {
  const local = shapeSurfacePoint(shape, m3ApplyT(frame.R, vSub(p, frame.c)));
  return { point: objectToPalm(frame, local.point), normal: m3Apply(frame.R, local.normal) };
}

/**
 * Outline points of a box or cylinder in the palm frame: a box's 8 corners
 * (indexed like boxGeometry's, so its faces and edges apply), a cylinder's
 * two end circles of `segments` points each (bottom, z = -L/2, first).
 */
function objectOutline(shape, frame, segments = 32) {
  const pts = [];
  if (shape.kind === "box") {
    const h = shape.half;
    for (let i = 0; i < 8; i++) {
      pts.push(objectToPalm(frame, [i & 1 ? h[0] : -h[0], i & 2 ? h[1] : -h[1], i & 4 ? h[2] : -h[2]]));
    }
  } else if (shape.kind === "cylinder") {
    const H = shape.length / 2;
    for (const z of [-H, H]) {
      for (let i = 0; i < segments; i++) {
        const a = (2 * Math.PI * i) / segments;
        pts.push(objectToPalm(frame, [shape.radius * Math.cos(a), shape.radius * Math.sin(a), z]));
      }
    }
  }
  return pts;
}

/** Convex hull (Andrew's monotone chain) of 2-D points [x, y, ...]: the hull's points in order. */
function convexHull2D(points) {
  const p = points.slice().sort((a, b) => a[0] - b[0] || a[1] - b[1]);
  if (p.length < 3) return p;
  const cross = (o, a, b) => (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0]);
  const lower = [];
  for (const q of p) {
    while (lower.length >= 2 && cross(lower[lower.length - 2], lower[lower.length - 1], q) <= 0) lower.pop();
    lower.push(q);
  }
  const upper = [];
  for (let i = p.length - 1; i >= 0; i--) {
    const q = p[i];
    while (upper.length >= 2 && cross(upper[upper.length - 2], upper[upper.length - 1], q) <= 0) upper.pop();
    upper.push(q);
  }
  lower.pop();
  upper.pop();
  return lower.concat(upper);
}

// ---------------------------------------------------------------------------
// Plan validation and precomputation.
// ---------------------------------------------------------------------------

function isNum(x) { return typeof x === "number" && Number.isFinite(x); }
function isVec(x, n) { return Array.isArray(x) && x.length === n && x.every(isNum); }
function isMat4(m) { return Array.isArray(m) && m.length >= 3 && m.slice(0, 3).every((r) => isVec(r, 4)); }

/**
 * The plan's object as a shape the viewer draws: {shape, warnings}, shape
 * {kind: "sphere", radius} | {kind: "cylinder", radius, length} |
 * {kind: "box", size, half}, each with r0 (the object's own orientation,
 * Rz(yaw) Ry(pitch) Rx(roll) of rpy_rad, flat row-major 3x3; identity for a
 * sphere) and boundingRadius (the smallest ball about the centre holding it).
 * A missing object gives no shape and no warning; a broken one (an unknown
 * shape, sizes that are not positive numbers) no shape and a warning. Never throws.
 */
function parseObject(obj) {
  const warnings = [];
  if (obj === undefined || obj === null) return { shape: null, warnings };
  if (typeof obj !== "object" || Array.isArray(obj)) {
    warnings.push("object is not an object; not drawn");
    return { shape: null, warnings };
  }
  const pos = (x) => isNum(x) && x > 0;
  const kind = obj.shape === undefined ? "sphere" : obj.shape;
  const identity = [1, 0, 0, 0, 1, 0, 0, 0, 1];
  let r0 = identity;
  if (kind === "cylinder" || kind === "box") {
    if (isVec(obj.rpy_rad, 3)) r0 = rpyMatrix(obj.rpy_rad);
    else if (obj.rpy_rad !== undefined) warnings.push(`object.rpy_rad must be 3 numbers; ${kind} drawn unrotated`);
  }
  let shape = null;
  if (kind === "sphere") {
    if (pos(obj.radius_m)) shape = { kind, radius: obj.radius_m, boundingRadius: obj.radius_m };
    else warnings.push("object (sphere) needs a positive radius_m; not drawn");
  } else if (kind === "cylinder") {
    if (pos(obj.radius_m) && pos(obj.length_m)) {
      shape = { kind, radius: obj.radius_m, length: obj.length_m, boundingRadius: Math.hypot(obj.radius_m, obj.length_m / 2) };
    } else {
      warnings.push("object (cylinder) needs a positive radius_m and length_m; not drawn");
    }
  } else if (kind === "box") {
    if (isVec(obj.size_m, 3) && obj.size_m.every(pos)) {
      const size = obj.size_m.slice();
      shape = { kind, size, half: size.map((x) => x / 2), boundingRadius: Math.hypot(size[0], size[1], size[2]) / 2 };
    } else {
      warnings.push("object (box) needs size_m of 3 positive numbers; not drawn");
    }
  } else {
    warnings.push(`object shape ${JSON.stringify(kind)} is unknown to this viewer; not drawn`);
  }
  if (shape) shape.r0 = r0;
  return { shape, warnings };
}

/**
 * Check the parts of a plan the viewer needs. Returns {errors, warnings}.
 * Optional parts (palm, object, contacts, phases, checks) only warn, so a
 * partial plan still shows what it has.
 */
function validatePlan(plan) {
  const errors = [];
  const warnings = [];
  if (plan === null || typeof plan !== "object" || Array.isArray(plan)) {
    return { errors: ["the plan is not a JSON object"], warnings };
  }
  if (typeof plan.format !== "string" || !plan.format.startsWith("handplan.plan/")) {
    errors.push(`unknown format ${JSON.stringify(plan.format)} (expected "handplan.plan/2")`);
  } else if (!["handplan.plan/1", "handplan.plan/2", "handplan.plan/3"].includes(plan.format)) {
    warnings.push(`format ${plan.format} is newer than this viewer (handplan.plan/3)`);
  }
  const fingers = plan.hand && plan.hand.fingers;
  if (!Array.isArray(fingers) || fingers.length === 0) {
    errors.push("hand.fingers is missing or empty");
  } else {
    fingers.forEach((f, i) => {
      const who = `hand.fingers[${i}]`;
      if (!f || typeof f !== "object") { errors.push(`${who} is not an object`); return; }
      if (!isVec(f.link_lengths_m, 3)) errors.push(`${who}.link_lengths_m must be 3 numbers`);
      if (!isMat4(f.palm_from_base)) errors.push(`${who}.palm_from_base must be a 4x4 matrix`);
    });
  }
  const nf = Array.isArray(fingers) ? fingers.length : 0;
  if (!Array.isArray(plan.samples) || plan.samples.length === 0) {
    errors.push("samples is missing or empty");
  } else if (nf > 0) {
    for (let i = 0; i < plan.samples.length; i++) {
      const s = plan.samples[i];
      const bad = (msg) => errors.push(`samples[${i}]: ${msg}`);
      if (!s || !isNum(s.t)) { bad("t must be a number"); break; }
      if (i > 0 && s.t < plan.samples[i - 1].t) { bad("times must not decrease"); break; }
      if (!Array.isArray(s.fingers) || s.fingers.length !== nf) { bad(`needs ${nf} fingers`); break; }
      if (!s.fingers.every((f) => f && isVec(f.joints_rad, 4))) { bad("joints_rad must be 4 numbers"); break; }
    }
  }
  const palm = plan.hand && plan.hand.palm;
  if (palm && !isVec(palm.half_extents_m, 3)) warnings.push("palm has no half_extents_m; not drawn");
  warnings.push(...parseObject(plan.object).warnings);
  if (!Array.isArray(plan.phases) || plan.phases.length === 0) warnings.push("plan has no phases");
  return { errors, warnings };
}

/**
 * Turn a validated plan into flat typed arrays the viewer reads every frame,
 * so a frame never walks the JSON object graph. Also collects the decimated
 * traces and the scene bounds once.
 */
function buildModel(plan, opts = {}) {
  const maxTrace = opts.maxTracePoints || 2000;
  const fingers = plan.hand.fingers.map((f, i) => ({
    name: typeof f.name === "string" ? f.name : `finger${i}`,
    link_lengths_m: f.link_lengths_m,
    palm_from_base: f.palm_from_base,
    tip_radius_m: isNum(f.tip_radius_m) ? f.tip_radius_m : 0.01,
    link_radii_m: isVec(f.link_radii_m, 3) ? f.link_radii_m : [0.008, 0.008, 0.008],
    joint_ranges_rad: Array.isArray(f.joint_ranges_rad) ? f.joint_ranges_rad : null,
    link_shapes: parseLinkShapes(f.link_shapes),
  }));
  const nf = fingers.length;
  const n = plan.samples.length;
  const times = new Float64Array(n);
  const joints = fingers.map(() => new Float64Array(n * 4));
  const tips = fingers.map(() => new Float64Array(n * 3));
  const objPos = new Float64Array(n * 3);
  const objRot = new Float64Array(n * 9);
  const obj = plan.object && typeof plan.object === "object" ? plan.object : null;
  const objCenter0 = obj && isVec(obj.center_m, 3) ? obj.center_m : [0, 0, 0];
  for (let i = 0; i < n; i++) {
    const s = plan.samples[i];
    times[i] = s.t;
    for (let k = 0; k < nf; k++) {
      const sf = s.fingers[k];
      const q = sf.joints_rad;
      joints[k].set(q, i * 4);
      // tip_m is optional per sample: fall back to our own FK so traces exist.
      const tip = isVec(sf.tip_m, 3) ? sf.tip_m : fingerPoints(fingers[k], q)[3];
      tips[k].set(tip, i * 3);
    }
    const m = s.object_pose;
    if (isMat4(m)) {
      objPos[i * 3] = m[0][3]; objPos[i * 3 + 1] = m[1][3]; objPos[i * 3 + 2] = m[2][3];
      for (let r = 0; r < 3; r++) for (let c = 0; c < 3; c++) objRot[i * 9 + r * 3 + c] = m[r][c];
    } else {
      objPos.set(objCenter0, i * 3);
      objRot[i * 9] = objRot[i * 9 + 4] = objRot[i * 9 + 8] = 1;
    }
  }
  // The arm (handplan.plan/3): its model and every sample's joints; the world's boxes.
  const armModel = plan.arm && plan.arm.model && Array.isArray(plan.arm.model.links) &&
    plan.arm.model.links.length === 6 && isMat4(plan.arm.model.world_from_base) &&
    isMat4(plan.arm.model.flange_from_tool) && isVec(plan.arm.model.link_radii_m, 7)
    ? plan.arm.model : null;
  const armQ = armModel && plan.samples.every((x) => isVec(x.arm_rad, 6)) ? new Float64Array(n * 6) : null;
  if (armQ) plan.samples.forEach((x, i) => armQ.set(x.arm_rad, i * 6));
  const arm = armQ ? armModel : null;
  const world = Array.isArray(plan.world)
    ? plan.world.filter((b) => b && isVec(b.center_m, 3) && isVec(b.size_m, 3)) : [];
  const traceIdx = strideIndices(n, maxTrace);
  const traces = tips.map((tp) => traceIdx.map((i) => [tp[i * 3], tp[i * 3 + 1], tp[i * 3 + 2]]));
  const traceTimes = traceIdx.map((i) => times[i]);

  const names = fingers.map((f) => f.name);
  const phases = normalizePhases(plan.phases, names);
  const pointList = (arr) => (Array.isArray(arr) ? arr.filter((p) => isVec(p, 3)) : []);
  const palm = plan.hand.palm && isVec(plan.hand.palm.half_extents_m, 3) ? plan.hand.palm : null;
  // objectRadius is the ball's radius (0 for the other shapes, which are
  // drawn from objectShape); the bounds use the shape's bounding radius.
  const objectShape = parseObject(plan.object).shape;
  const objectRadius = objectShape && objectShape.kind === "sphere" ? objectShape.radius : 0;
  const objectBound = objectShape ? objectShape.boundingRadius : 0;

  // Scene bounds for the default camera: palm, bases, traces, object path.
  const pts = [];
  if (palm) pts.push(...boxGeometry(palm).corners);
  fingers.forEach((f, k) => {
    pts.push(mat4ApplyPoint(f.palm_from_base, [0, 0, 0]));
    for (const p of traces[k]) pts.push(p);
    pts.push(...fingerPoints(f, [0, Math.PI / 2, 0, 0]));
  });
  for (const i of strideIndices(n, 200)) {
    const c = [objPos[i * 3], objPos[i * 3 + 1], objPos[i * 3 + 2]];
    for (let k = 0; k < 3; k++) {
      const d = [0, 0, 0];
      d[k] = objectBound;
      pts.push(vAdd(c, d), vSub(c, d));
    }
  }
  const bounds = boundingSphere(pts);
  // The world view's bounds: the boxes, the arm's bodies along the motion.
  let worldBounds = null;
  if (arm) {
    const wp = [];
    for (const b of world) wp.push(...worldBoxGeometry(b).corners);
    for (const i of strideIndices(n, 60)) {
      for (const body of armBodies(arm, Array.from(armQ.subarray(i * 6, i * 6 + 6)))) wp.push(body.a, body.b);
    }
    worldBounds = boundingSphere(wp);
  }

  const checks = plan.checks && typeof plan.checks === "object" ? plan.checks : null;
  const worldNames = [
    ...(arm ? ARM_BODY_NAMES.map((b) => `${arm.name}.${b}`) : []),
    ...world.map((b) => String(b.name)),
  ];
  const events = [];
  if (checks) {
    const add = (list, kind) => {
      if (!Array.isArray(list)) return;
      for (const e of list) {
        if (!e || typeof e !== "object") continue;
        events.push({
          kind,
          a: String(e.a), b: String(e.b),
          partA: parsePartName(e.a, names, worldNames), partB: parsePartName(e.b, names, worldNames),
          t: isNum(e.t) ? e.t : null,
          value: kind === "pair" ? e.min_distance_m : e.depth_m,
          phase: typeof e.phase === "string" ? e.phase : "",
        });
      }
    };
    add(checks.pairs, "pair");
    add(checks.interference, "interference");
  }
  // Where the planner warns that the grasp does not hold the ball still (plan.unsettled).
  if (Array.isArray(plan.unsettled)) {
    for (const u of plan.unsettled) {
      if (!u || typeof u !== "object" || !isNum(u.t)) continue;
      events.push({
        kind: "unsettled",
        a: "object", b: "",
        partA: { kind: "object" }, partB: { kind: "unknown" },
        t: u.t,
        value: null,
        phase: typeof u.phase === "string" ? u.phase : "",
        reason: typeof u.reason === "string" ? u.reason : "",
      });
    }
  }

  // plan/2 schedule: when each tip may touch, and the grip weights over time.
  const contactSpans = Array.isArray(plan.contact_spans) && plan.contact_spans.length === nf
    ? plan.contact_spans.map((l) => (Array.isArray(l) ? l.filter((s) => isVec(s, 2)) : []))
    : null;
  const grip = plan.grip && typeof plan.grip === "object" ? plan.grip : null;
  const gripKeys = grip && Array.isArray(grip.keys)
    ? grip.keys.filter((k) => k && isNum(k.t) && isVec(k.weights, nf)) : [];
  const grasp = plan.grasp && typeof plan.grasp === "object" ? plan.grasp : null;
  const quality = grasp && grasp.quality && typeof grasp.quality === "object" ? grasp.quality : null;
  const replanning = checks && Array.isArray(checks.replanning)
    ? checks.replanning.filter((x) => typeof x === "string") : [];

  return {
    fingers, n, times, joints, tips, objPos, objRot, traces, traceTimes, phases,
    palm, objectRadius, objectShape, bounds, checks, events, arm, armQ, world, worldBounds, contactSpans, gripKeys, quality, replanning,
    contacts: pointList(plan.contacts_m),
    pregrasp: pointList(plan.pregrasp_m),
    t0: times[0], t1: times[n - 1],
    rateHz: isNum(plan.rate_hz) ? plan.rate_hz : null,
    // The grasp's name is grasp.name in the Rust plan, grasp.type.name in
    // older synthetic ones.
    title: [plan.hand.name, grasp && (grasp.name || (grasp.type && grasp.type.name))]
      .filter((x) => typeof x === "string" && x).join(" \u00b7 "),
  };
}

/** Interpolated state at time t: joints per finger, object centre and rotation. */
function stateAt(model, t) {
  const { i0, i1, f } = sampleBlend(model.times, t);
  const joints = model.joints.map((q) => {
    const out = [0, 0, 0, 0];
    for (let j = 0; j < 4; j++) out[j] = q[i0 * 4 + j] + (q[i1 * 4 + j] - q[i0 * 4 + j]) * f;
    return out;
  });
  const p = model.objPos;
  const objCenter = vLerp([p[i0 * 3], p[i0 * 3 + 1], p[i0 * 3 + 2]], [p[i1 * 3], p[i1 * 3 + 1], p[i1 * 3 + 2]], f);
  // Rotation is only used for a surface marker: the nearest sample is enough.
  const ir = f < 0.5 ? i0 : i1;
  const objRot = Array.from(model.objRot.subarray(ir * 9, ir * 9 + 9));
  let arm = null;
  if (model.armQ) {
    const a = model.armQ;
    arm = [0, 0, 0, 0, 0, 0].map((_, j) => a[i0 * 6 + j] + (a[i1 * 6 + j] - a[i0 * 6 + j]) * f);
  }
  return { t, i: f < 0.5 ? i0 : i1, joints, objCenter, objRot, arm };
}

/** Window around a check's time in which it is shown as "active". */
function checkWindow(model) {
  const dur = model.t1 - model.t0;
  // Two sample intervals at least, so a coarse plan still lights the check up
  // on the frames around it.
  const dt = dur / Math.max(1, model.n - 1);
  return Math.max(0.015 * dur, 2 * dt);
}

/** Events (closest pairs, interference) active at time t. */
function activeEvents(model, t) {
  const w = checkWindow(model);
  return model.events.filter((e) => e.t !== null && Math.abs(t - e.t) <= w);
}

// ---------------------------------------------------------------------------
// Formatting.
// ---------------------------------------------------------------------------

function fmtTime(t) { return `${t.toFixed(3)} s`; }
function fmtMm(m) { return isNum(m) ? `${(m * 1000).toFixed(1)} mm` : "?"; }

/** Three significant digits; exponent form for very large or small values. */
function fmtNum(x) {
  if (!isNum(x)) return "?";
  const a = Math.abs(x);
  if (a !== 0 && (a >= 1e4 || a < 1e-3)) return x.toExponential(2);
  return String(Number(x.toPrecision(3)));
}

/**
 * Rows of the grasp-quality table from plan.grasp.quality: [{key, label,
 * text, cls}] with cls "good", "bad" or "". Fields that are missing or not
 * numbers are left out, so a partial object still shows what it has; null
 * (or a non-object) gives no rows.
 */
function qualityRows(q, fingerNames) {
  if (!q || typeof q !== "object" || Array.isArray(q)) return [];
  const rows = [];
  const row = (key, label, text, cls = "") => rows.push({ key, label, text, cls });
  if (isNum(q.epsilon_l1)) row("epsilon", "epsilon (L1)", fmtNum(q.epsilon_l1), q.epsilon_l1 > 0 ? "" : "bad");
  if (isNum(q.volume_l1)) row("volume", "volume (L1)", fmtNum(q.volume_l1));
  if (typeof q.force_closure === "boolean") {
    row("closure", "force closure", q.force_closure ? "yes" : "no", q.force_closure ? "good" : "bad");
  }
  if (isNum(q.holding_alpha)) {
    // alpha >= 1: the grasp holds the ball's weight under the task's gravity.
    const holds = q.holding_alpha >= 1;
    row("holding", "holding margin", `${fmtNum(q.holding_alpha)} \u00d7 weight${holds ? "" : " (does not hold)"}`,
      holds ? "good" : "bad");
  }
  if (isNum(q.least_friction)) row("friction", "least friction", `\u03bc = ${fmtNum(q.least_friction)}`);
  else if (q.least_friction === null) row("friction", "least friction", "none holds (up to the search limit)", "bad");
  if (Array.isArray(q.normal_forces_n) && q.normal_forces_n.some(isNum)) {
    const parts = q.normal_forces_n.map((f, k) =>
      `${fingerNames[k] !== undefined ? fingerNames[k] : `finger${k}`} ${isNum(f) ? fmtNum(f) : "?"}`);
    row("forces", "normal forces (N)", parts.join(", "));
  }
  if (isVec(q.gravity_in_palm, 3)) {
    row("gravity", "gravity in palm", `[${q.gravity_in_palm.map(fmtNum).join(", ")}]`);
  }
  return rows;
}

// ===========================================================================
// DOM viewer.
// ===========================================================================

const FINGER_COLORS = ["#d9822b", "#2a9d8f", "#5b6fd6", "#c2417f", "#7a9a2e", "#8d6e63"];
// The first four are a finger's theta1..theta4; an arm's q5 and q6 take the last two.
const JOINT_COLORS = ["#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b"];
const HILITE = { pair: "#f4b400", interference: "#e53935", unsettled: "#8e24aa" };
// The finger lifted in a re-placement (a colour no finger or check uses), and
// the contact markers of the fingers that hold the ball.
const LIFTED = "#8e24aa";
const CONTACT = "#1b7f3b";
// Phase bands of the chart by kind; the re-placements of a round alternate
// two tones so their boundaries show without a line across the plot.
const KIND_BAND = {
  approach: "#eceef2", grasp: "#dfe9f8", operate: "#dcf0e1", replace: ["#efdff5", "#e3c9ee"], return: "#eceef2",
};
const KIND_TINT = { replace: "rgba(142,36,170,0.07)" };

/** Mix a #rrggbb colour towards white (f > 0) or black (f < 0). */
function shade(hex, f) {
  const n = parseInt(hex.slice(1), 16);
  const ch = [(n >> 16) & 255, (n >> 8) & 255, n & 255].map((c) =>
    Math.round(f >= 0 ? c + (255 - c) * f : c * (1 + f)));
  return `rgb(${ch[0]},${ch[1]},${ch[2]})`;
}

/** Sizes a canvas's pixels to its box at the device's pixel ratio; returns its CSS size. */
function sizeCanvas(canvas, ctx) {
  const rect = canvas.getBoundingClientRect();
  const dpr = window.devicePixelRatio || 1;
  const w = Math.max(1, Math.round(rect.width));
  const h = Math.max(1, Math.round(rect.height));
  if (canvas.width !== Math.round(w * dpr) || canvas.height !== Math.round(h * dpr)) {
    canvas.width = Math.round(w * dpr);
    canvas.height = Math.round(h * dpr);
  }
  ctx.setTransform(dpr, 0, 0, dpr, 0, 0);
  return { w, h };
}

/**
 * Play and pause (`playBtn`, at `speedSel`'s speed) from `clock.t0` to `clock.t1`: `clock.get()`
 * and `clock.set(t)` read and set the time, `draw()` draws it. Shared by both viewers.
 */
function makePlayback(playBtn, speedSel, clock, draw) {
  let playing = false;
  let lastTick = 0;
  function setPlaying(on) {
    playing = on;
    playBtn.textContent = on ? "Pause" : "Play";
    playBtn.setAttribute("aria-pressed", String(on));
    if (on) {
      if (clock.get() >= clock.t1) clock.set(clock.t0); // play at the end restarts
      lastTick = performance.now();
      requestAnimationFrame(tick);
    }
  }
  function tick(now) {
    if (!playing) return;
    const dt = Math.max(0, (now - lastTick) / 1000);
    lastTick = now;
    // Cap a step so a hidden tab coming back does not jump to the end.
    clock.set(Math.min(clock.t1, clock.get() + Math.min(dt, 0.1) * Number(speedSel.value || 1)));
    draw();
    if (clock.get() >= clock.t1) setPlaying(false);
    else requestAnimationFrame(tick);
  }
  playBtn.addEventListener("click", () => setPlaying(!playing));
  return { setPlaying, isPlaying: () => playing };
}

/**
 * Orbit (drag), pan (shift, right or middle drag) and zoom (wheel, towards the pointer) of the
 * camera of `canvas`: `camera()` reads it, `setCamera(c)` sets it and asks for a redraw.
 */
function attachCameraControls(canvas, camera, setCamera) {
  let drag = null;
  canvas.addEventListener("pointerdown", (ev) => {
    drag = { x: ev.clientX, y: ev.clientY, pan: ev.button === 2 || ev.shiftKey || ev.button === 1 };
    canvas.setPointerCapture(ev.pointerId);
    ev.preventDefault();
  });
  canvas.addEventListener("pointermove", (ev) => {
    if (!drag) return;
    const dx = ev.clientX - drag.x;
    const dy = ev.clientY - drag.y;
    drag.x = ev.clientX;
    drag.y = ev.clientY;
    setCamera(drag.pan ? pan(camera(), dx, dy) : orbit(camera(), dx, dy));
  });
  const endDrag = () => { drag = null; };
  canvas.addEventListener("pointerup", endDrag);
  canvas.addEventListener("pointercancel", endDrag);
  canvas.addEventListener("contextmenu", (ev) => ev.preventDefault());
  canvas.addEventListener("wheel", (ev) => {
    ev.preventDefault();
    const rect = canvas.getBoundingClientRect();
    // deltaY is in pixels or lines depending on the device; the exponent keeps
    // zoom multiplicative and symmetric for in/out.
    const unit = ev.deltaMode === 1 ? 16 : ev.deltaMode === 2 ? 400 : 1;
    const factor = Math.exp(-ev.deltaY * unit * 0.0015);
    setCamera(zoom(camera(), factor, ev.clientX - rect.left, ev.clientY - rect.top));
  }, { passive: false });
}

function startViewer() {
  const $ = (id) => document.getElementById(id);
  const messageEl = $("message");

  function fail(text) {
    // A broken plan is a user-facing condition, not a page bug: show it in the
    // page and keep the console clean.
    messageEl.textContent = text;
    messageEl.hidden = false;
    document.body.classList.add("has-error");
    window.handplanViewer = { ready: false, error: text, seek() {}, frameTimeMs: () => 0, phaseAt: () => "" };
  }

  // --- Load the plan ------------------------------------------------------
  const dataEl = $("plan-data");
  const raw = dataEl ? dataEl.textContent.trim() : "";
  // An unreplaced placeholder is a comment-looking string; check its shape
  // without spelling it out (see the note at the top of this file).
  if (raw === "" || (raw.startsWith("/*") && raw.endsWith("*/"))) {
    fail("This page contains no plan data. Generate it with the handplan tool, which embeds the plan JSON.");
    return;
  }
  let plan;
  try {
    plan = JSON.parse(raw);
  } catch (err) {
    fail(`The embedded plan JSON is malformed: ${err.message}`);
    return;
  }
  // A chain hand's plan (handplan grasp): its own viewer (viewer-chain.js, in the same page).
  if (plan && plan.format === "handplan.chain-view/1" && typeof startChainViewer === "function") {
    startChainViewer(plan);
    return;
  }
  const { errors, warnings } = validatePlan(plan);
  if (errors.length > 0) {
    fail(`The embedded plan cannot be shown:\n  \u2022 ${errors.slice(0, 8).join("\n  \u2022 ")}`);
    return;
  }
  let model;
  try {
    model = buildModel(plan);
  } catch (err) {
    fail(`The embedded plan cannot be shown: ${err.message}`);
    return;
  }
  plan = null; // the typed arrays hold everything; let the big JSON graph go

  // --- DOM handles ----------------------------------------------------------
  const sceneCanvas = $("scene");
  const chartCanvas = $("chart");
  const sceneCtx = sceneCanvas.getContext("2d");
  const chartCtx = chartCanvas.getContext("2d");
  const slider = $("time-slider");
  const playBtn = $("play");
  const speedSel = $("speed");
  const timeLabel = $("time-label");
  const phaseLabel = $("phase-label");

  $("plan-title").textContent = model.title || "plan";
  $("plan-info").textContent =
    `${model.fingers.length} fingers \u00b7 ${model.n} samples` +
    (model.rateHz ? ` @ ${model.rateHz} Hz` : "") +
    ` \u00b7 ${(model.t1 - model.t0).toFixed(2)} s`;
  if (warnings.length) {
    const w = $("warnings");
    w.textContent = warnings.join("; ");
    w.hidden = false;
  }

  slider.min = String(model.t0);
  slider.max = String(model.t1);
  slider.step = "any";

  // --- State ----------------------------------------------------------------
  let cam = null; // set by resize()
  let view = "default";
  let time = model.t0;
  let lastFrameMs = 0;
  let redrawPending = false;
  let chartLayer = null; // offscreen canvas with the static chart
  let chartGeom = null;
  let shownPhase = -2; // index of the phase the labels show (-2: none yet)
  let marks = null; // sceneMarks of the last frame

  // --- Legend & checks panel -------------------------------------------------
  const legend = $("legend");
  model.fingers.forEach((f, k) => {
    const item = document.createElement("span");
    item.className = "legend-item";
    const sw = document.createElement("i");
    sw.style.background = FINGER_COLORS[k % FINGER_COLORS.length];
    item.append(sw, document.createTextNode(f.name));
    legend.append(item);
  });
  const jointLegend = $("joint-legend");
  // A finger's theta1..4; on an arm its q1..6 share the colours.
  JOINT_COLORS.slice(0, model.arm ? 6 : 4).forEach((c, j) => {
    const item = document.createElement("span");
    item.className = "legend-item";
    const sw = document.createElement("i");
    sw.style.background = c;
    const name = j >= 4 ? `q${j + 1}` : model.arm ? `t${j + 1} q${j + 1}` : `t${j + 1}`;
    item.append(sw, document.createTextNode(name));
    jointLegend.append(item);
  });

  // The key names the holding and lifted marks only for plans that have them.
  $("key-gait").hidden = !model.phases.some((p) => p.holding || p.kind === "replace");

  const eventEls = [];
  buildChecksPanel();

  /** An element with a class and a text. */
  function el(tag, cls, text) {
    const e = document.createElement(tag);
    if (cls) e.className = cls;
    if (text !== undefined) e.textContent = text;
    return e;
  }

  /**
   * The current phase at the top of the panel: its name and kind, who holds
   * the ball, and the planner's note. Filled by showPhase on a phase change.
   */
  function buildPhaseBox(panel) {
    const box = el("section", "phase-box");
    box.id = "phase-box";
    box.append(el("h2", "", "Phase"));
    for (const id of ["phase-kind", "phase-holding", "phase-note"]) {
      const line = el("p", id);
      line.id = id;
      box.append(line);
    }
    panel.append(box);
  }

  function showPhase(i) {
    const p = model.phases[i];
    const kindEl = $("phase-kind");
    const holdEl = $("phase-holding");
    const noteEl = $("phase-note");
    if (!p) {
      kindEl.textContent = "this plan has no phases";
      holdEl.hidden = noteEl.hidden = true;
      return;
    }
    // The kind only when the name does not say it already.
    const kind = phaseKind({ name: p.name }) === p.kind ? "" : ` \u00b7 ${p.kind}`;
    kindEl.textContent = `${p.name}${kind} \u00b7 ${fmtTime(p.start_s)} \u2013 ${fmtTime(p.end_s)}`;
    if (p.holding) {
      const who = model.fingers.filter((_, k) => p.holding[k]).map((f) => f.name);
      holdEl.textContent = `held by: ${who.length ? who.join(", ") : "none"}` +
        (p.finger ? ` \u00b7 lifted: ${p.finger}` : "");
    }
    holdEl.hidden = !p.holding;
    noteEl.textContent = p.note;
    noteEl.hidden = !p.note;
  }

  /** The grasp quality (plan.grasp.quality) as a two-column table. */
  function buildQualityBox(panel) {
    const rows = qualityRows(model.quality, model.fingers.map((f) => f.name));
    if (!rows.length) return;
    const box = el("section", "quality");
    box.id = "quality";
    const table = el("table", "kv");
    for (const r of rows) {
      const tr = el("tr");
      tr.id = `quality-${r.key}`;
      tr.append(el("th", "", r.label), el("td", r.cls, r.text));
      table.append(tr);
    }
    box.append(el("h2", "", "Grasp quality"), table);
    panel.append(box);
  }

  /** What the re-planner tried (checks.replanning), folded away. */
  function buildReplanning(panel) {
    if (!model.replanning.length) return;
    const d = el("details", "replanning");
    d.id = "replanning";
    d.append(el("summary", "", `re-planning (${model.replanning.length})`));
    const list = el("ul");
    for (const line of model.replanning) list.append(el("li", "", line));
    d.append(list);
    panel.append(d);
  }

  function buildChecksPanel() {
    const panel = $("checks");
    const c = model.checks;
    panel.textContent = "";
    buildPhaseBox(panel);
    buildQualityBox(panel);
    const h = document.createElement("h2");
    h.textContent = "Checks";
    panel.append(h);
    if (!c) {
      const p = document.createElement("p");
      p.className = "muted";
      p.textContent = "This plan has no checks.";
      panel.append(p);
      return;
    }
    const summary = document.createElement("p");
    const parts = [];
    if (typeof c.clean === "boolean") parts.push(c.clean ? "clean" : "NOT clean");
    if (isNum(c.min_clearance_m)) parts.push(`min clearance ${fmtMm(c.min_clearance_m)}`);
    summary.textContent = parts.join(" \u00b7 ") || "checks present";
    summary.className = c.clean === false ? "bad" : c.clean === true ? "good" : "";
    panel.append(summary);

    const list = document.createElement("ul");
    list.className = "events";
    model.events.forEach((e) => {
      const li = document.createElement("li");
      li.className = `event ${e.kind}`;
      const btn = document.createElement("button");
      btn.type = "button";
      const what = e.kind === "pair" ? `closest ${fmtMm(e.value)}` : `interference ${fmtMm(e.value)} deep`;
      const head = e.kind === "unsettled" ? "ball not held still" : `${e.a} \u2194 ${e.b}: ${what}`;
      btn.textContent = head +
        (e.t !== null ? ` @ ${fmtTime(e.t)}` : "") + (e.phase ? ` (${e.phase})` : "");
      if (e.reason) btn.title = e.reason;
      if (!e.reason) btn.title = e.t !== null ? "Go to this time" : "";
      btn.disabled = e.t === null;
      btn.addEventListener("click", () => { setPlaying(false); seek(e.t); });
      li.append(btn);
      list.append(li);
      eventEls.push(li);
    });
    if (model.events.length) panel.append(list);
    if (Array.isArray(c.interference) && c.interference.length === 0) {
      const p = document.createElement("p");
      p.className = "good";
      p.textContent = "no interference";
      panel.append(p);
    }
    if (c.physics && typeof c.physics === "object") {
      const p = document.createElement("p");
      p.id = "physics-verdict";
      const held = c.physics.held;
      p.className = held === true ? "good" : held === false ? "bad" : "";
      const verdict = typeof c.physics.verdict === "string" ? c.physics.verdict
        : held === true ? "held" : held === false ? "not held" : "no verdict";
      p.textContent = `physics: ${verdict}`;
      panel.append(p);
    }
    buildReplanning(panel);
  }

  // --- Sizing -----------------------------------------------------------------
  function resize() {
    const s = sizeCanvas(sceneCanvas, sceneCtx);
    if (!cam) {
      const b = viewBounds();
      cam = fitCamera(b.center, b.radius, s.w, s.h, view);
    }
    else cam = { ...cam, width: s.w, height: s.h };
    const c = sizeCanvas(chartCanvas, chartCtx);
    buildChartLayer(c.w, c.h);
    drawNow();
  }

  // A plan of a hand on an arm opens in the world view (the arm, the table); the button
  // switches to the palm frame and back.
  let worldShown = Boolean(model.arm);
  function showWorld() { return worldShown && Boolean(model.arm); }
  function viewBounds() { return showWorld() && model.worldBounds ? model.worldBounds : model.bounds; }

  // --- Scene drawing ------------------------------------------------------------
  /**
   * What the phase marks in the scene at t: the lifted finger of a
   * re-placement (-1 if none), the fingers holding the ball and their grip
   * weights (null without a grip schedule).
   */
  function sceneMarks(phase, t) {
    return {
      lifted: phase && phase.kind === "replace" ? phase.lifted : -1,
      holding: holdingAt(model, phase, t),
      weights: gripWeightsAt(model.gripKeys, t),
    };
  }

  function drawScene(state, marks) {
    const ctx = sceneCtx;
    const W = cam.width;
    const H = cam.height;
    ctx.clearRect(0, 0, W, H);
    ctx.fillStyle = "#f7f8fa";
    ctx.fillRect(0, 0, W, H);
    // In the world view (a hand on an arm) everything of the hand is drawn through the palm's
    // pose; `basis` is the camera's in the palm frame, for the palm's and the ball's shading.
    const Pw = makeProjector(cam);
    let P = Pw;
    let basis = cameraBasis(cam);
    const worldView = showWorld();
    let palmPose = null;
    if (worldView) {
      palmPose = armFrames(model.arm, state.arm)[7];
      P = (p) => Pw(rigidApply(palmPose, p));
      basis = {
        right: m3ApplyT(palmPose.R, basis.right),
        up: m3ApplyT(palmPose.R, basis.up),
        eye: m3ApplyT(palmPose.R, basis.eye),
      };
    }
    const s = cam.scale;
    const active = activeEvents(model, state.t);
    const hiliteOf = new Map(); // "finger:link" / "finger:tip" / "palm" / "object" -> colour
    const keyOf = (part) =>
      part.kind === "link" ? `${part.finger}:${part.link}` :
      part.kind === "tip" ? `${part.finger}:tip` :
      part.kind === "world" ? `world:${part.name}` : part.kind;
    for (const e of active) {
      const col = HILITE[e.kind];
      for (const part of [e.partA, e.partB]) {
        const k = keyOf(part);
        // Interference wins over a closest-pair highlight on the same part.
        if (!hiliteOf.has(k) || e.kind === "interference") hiliteOf.set(k, col);
      }
    }

    // Geometry at this instant (palm frame).
    const fingerPts = model.fingers.map((f, k) => fingerPoints(f, state.joints[k]));

    // Collect depth-sorted primitives: capsules, fingertip spheres, the ball.
    const items = [];
    model.fingers.forEach((f, k) => {
      const pts = fingerPts[k];
      const color = FINGER_COLORS[k % FINGER_COLORS.length];
      const lifted = k === marks.lifted;
      for (let l = 0; l < 3; l++) {
        // A link with the model's shapes is drawn as them.
        if (f.link_shapes.some((sh) => sh.link === l + 2)) continue;
        const a = P(pts[l]);
        const b = P(pts[l + 1]);
        items.push({
          kind: "capsule", a, b, r: f.link_radii_m[l] * s, depth: (a[2] + b[2]) / 2,
          color, hilite: hiliteOf.get(`${k}:${l + 2}`), lifted,
        });
      }
      for (const sh of f.link_shapes) {
        const frame = linkShapeFrame(f, state.joints[k], sh);
        const hilite = hiliteOf.get(`${k}:${sh.link}`);
        if (sh.kind === "sphere") {
          const c = P(frame.c);
          items.push({ kind: "sphere", c, r: sh.radius * s, depth: c[2], color, hilite, lifted });
        } else if (sh.kind === "capsule") {
          const a = P(objectToPalm(frame, [0, 0, sh.half]));
          const b = P(objectToPalm(frame, [0, 0, -sh.half]));
          items.push({ kind: "capsule", a, b, r: sh.radius * s, depth: (a[2] + b[2]) / 2, color, hilite, lifted });
        } else {
          const c = P(frame.c);
          items.push({ kind: "object", shape: sh.shape, c, depth: c[2], color, hilite, frame });
        }
      }
      const c = P(pts[3]);
      items.push({
        kind: "sphere", c, r: f.tip_radius_m * s, depth: c[2], color,
        hilite: hiliteOf.get(`${k}:tip`) || hiliteOf.get(`${k}:4`), lifted,
      });
    });
    if (model.objectRadius > 0) {
      const c = P(state.objCenter);
      items.push({
        kind: "ball", c, r: model.objectRadius * s, depth: c[2], color: "#9fb7cc",
        hilite: hiliteOf.get("object"), rot: state.objRot, center: state.objCenter,
      });
    } else if (model.objectShape) {
      const c = P(state.objCenter);
      items.push({
        kind: "object", c, depth: c[2], color: "#9fb7cc", hilite: hiliteOf.get("object"),
        frame: objectFrame(model.objectShape, state.objRot, state.objCenter),
      });
    }
    if (worldView) {
      const bodies = armBodies(model.arm, state.arm);
      bodies.forEach((b, k) => {
        const a = Pw(b.a);
        const e = Pw(b.b);
        items.push({
          kind: "capsule", a, b: e, r: b.r * s, depth: (a[2] + e[2]) / 2, color: "#8d939c",
          hilite: hiliteOf.get(`world:${model.arm.name}.${ARM_BODY_NAMES[k]}`), lifted: false,
        });
      });
    }
    items.sort((x, y) => x.depth - y.depth);
    if (worldView) {
      const worldBasis = cameraBasis(cam);
      for (const box of model.world) drawWorldBox(ctx, Pw, worldBasis, box, hiliteOf.get(`world:${box.name}`));
    }

    // Painter's order with one exception: the palm is a large flat box under
    // the fingers, and sorting it by its centre would paint it over fingers on
    // the far side. Everything else sits on the +z side of the palm, so the
    // palm is behind all of it exactly when the viewer looks from +z.
    const palmFirst = basis.eye[2] >= 0;
    if (model.palm && palmFirst) drawPalm(ctx, P, basis, hiliteOf.get("palm"));
    for (const it of items) {
      if (it.kind === "capsule") drawCapsule(ctx, it);
      else if (it.kind === "sphere") drawTip(ctx, it);
      else if (it.kind === "ball") drawBall(ctx, it, P, basis);
      else drawObject(ctx, it, P, basis);
    }
    if (model.palm && !palmFirst) drawPalm(ctx, P, basis, hiliteOf.get("palm"));

    // Overlays drawn last so they stay readable: traces, targets, axes.
    // The traces are the tips' paths in the palm frame: drawn in the palm view only.
    if (!worldView) drawTraces(ctx, P, state.t);
    drawTargets(ctx, P);
    drawAxes(ctx, P);
    drawCheckOverlay(ctx, P, active, fingerPts, state);
    drawContactMarks(ctx, P, marks, fingerPts, state);
    if (marks.lifted >= 0) drawLiftedLabel(ctx, P(fingerPts[marks.lifted][3]), model.fingers[marks.lifted].tip_radius_m * s);
  }

  /**
   * A small dot where each holding finger's tip meets the ball (the tip
   * surface point towards the ball centre), larger the more it grips.
   */
  function drawContactMarks(ctx, P, marks, fingerPts, state) {
    const shape = model.objectShape;
    if (!shape) return;
    const frame = shape.kind === "sphere" ? null : objectFrame(shape, state.objRot, state.objCenter);
    marks.holding.forEach((on, k) => {
      if (!on) return;
      const tip = fingerPts[k][3];
      // Into the object: towards the ball's centre, against the outward
      // normal of the box or cylinder face nearest the tip.
      const d = frame ? vScale(objectSurfacePoint(shape, frame, tip).normal, -1) : vSub(state.objCenter, tip);
      const len = vLen(d) || 1;
      const c = P(vAdd(tip, vScale(d, model.fingers[k].tip_radius_m / len)));
      const w = marks.weights ? clamp(marks.weights[k], 0, 1) : 1;
      ctx.beginPath();
      ctx.arc(c[0], c[1], 2.5 + 2 * w, 0, 2 * Math.PI);
      ctx.fillStyle = CONTACT;
      ctx.fill();
      ctx.lineWidth = 1.5;
      ctx.strokeStyle = "#fff";
      ctx.stroke();
    });
  }

  function drawLiftedLabel(ctx, c, r) {
    const x = c[0] + r + 4;
    const y = c[1] - r - 4;
    ctx.font = "bold 12px system-ui, sans-serif";
    ctx.lineWidth = 3;
    ctx.strokeStyle = "rgba(255,255,255,0.9)";
    ctx.strokeText("lifted", x, y);
    ctx.fillStyle = LIFTED;
    ctx.fillText("lifted", x, y);
  }

  function drawPalm(ctx, P, basis, hilite) {
    const g = boxGeometry(model.palm);
    const sc = g.corners.map(P);
    const light = [0.3, -0.5, 0.8];
    const ll = vLen(light);
    for (const face of g.faces) {
      // Back faces of a convex box are fully hidden: skip them.
      if (vDot(face.n, basis.eye) <= 1e-9) continue;
      const lum = 0.62 + 0.33 * Math.max(0, vDot(face.n, light) / ll);
      const v = Math.round(lum * 225);
      ctx.beginPath();
      face.idx.forEach((ci, j) => (j ? ctx.lineTo(sc[ci][0], sc[ci][1]) : ctx.moveTo(sc[ci][0], sc[ci][1])));
      ctx.closePath();
      ctx.fillStyle = `rgb(${v},${v},${Math.min(255, v + 8)})`;
      ctx.fill();
    }
    ctx.lineWidth = hilite ? 2.5 : 1.2;
    ctx.strokeStyle = hilite || "#5c6470";
    ctx.beginPath();
    for (const [i, j] of g.edges) {
      ctx.moveTo(sc[i][0], sc[i][1]);
      ctx.lineTo(sc[j][0], sc[j][1]);
    }
    ctx.globalAlpha = 0.85;
    ctx.stroke();
    ctx.globalAlpha = 1;
  }

  /** A box of the world (the table, an obstacle): shaded visible faces, its edges. */
  function drawWorldBox(ctx, P, basis, box, hilite) {
    const g = worldBoxGeometry(box);
    const sc = g.corners.map(P);
    const light = [0.3, -0.5, 0.8];
    const ll = vLen(light);
    for (const face of g.faces) {
      if (vDot(face.n, basis.eye) <= 1e-9) continue;
      const lum = 0.55 + 0.3 * Math.max(0, vDot(face.n, light) / ll);
      ctx.beginPath();
      face.idx.forEach((ci, j) => (j ? ctx.lineTo(sc[ci][0], sc[ci][1]) : ctx.moveTo(sc[ci][0], sc[ci][1])));
      ctx.closePath();
      ctx.fillStyle = `rgb(${Math.round(lum * 222)},${Math.round(lum * 200)},${Math.round(lum * 170)})`;
      ctx.fill();
    }
    ctx.lineWidth = hilite ? 2.5 : 1;
    ctx.strokeStyle = hilite || "#7a6a55";
    ctx.beginPath();
    for (const [i, j] of g.edges) {
      ctx.moveTo(sc[i][0], sc[i][1]);
      ctx.lineTo(sc[j][0], sc[j][1]);
    }
    ctx.stroke();
  }

  function drawCapsule(ctx, it) {
    // An orthographic capsule projects to a thick segment with round caps.
    const w = Math.max(1, 2 * it.r);
    ctx.lineCap = "round";
    ctx.beginPath();
    ctx.moveTo(it.a[0], it.a[1]);
    ctx.lineTo(it.b[0], it.b[1]);
    // A lifted finger: a dashed outline (in the check colour if a check
    // highlights it) around a translucent body.
    if (it.lifted) ctx.setLineDash([6, 4]);
    ctx.strokeStyle = it.hilite || (it.lifted ? LIFTED : shade(it.color, -0.45));
    ctx.lineWidth = w + (it.hilite || it.lifted ? 5 : 2);
    ctx.stroke();
    ctx.setLineDash([]);
    if (it.lifted) ctx.globalAlpha = 0.4;
    ctx.strokeStyle = shade(it.color, 0.15);
    ctx.lineWidth = w;
    ctx.stroke();
    ctx.globalAlpha = 1;
    // A thin light stripe offset up-left fakes a cylinder highlight.
    const off = 0.3 * it.r;
    ctx.beginPath();
    ctx.moveTo(it.a[0] - off, it.a[1] - off);
    ctx.lineTo(it.b[0] - off, it.b[1] - off);
    ctx.strokeStyle = "rgba(255,255,255,0.35)";
    ctx.lineWidth = Math.max(1, 0.5 * it.r);
    ctx.stroke();
  }

  function drawSphere(ctx, c, r, color, hilite, alpha) {
    r = Math.max(r, 1);
    const g = ctx.createRadialGradient(c[0] - 0.35 * r, c[1] - 0.35 * r, 0.1 * r, c[0], c[1], r);
    g.addColorStop(0, shade(color, 0.6));
    g.addColorStop(0.7, color);
    g.addColorStop(1, shade(color, -0.35));
    ctx.globalAlpha = alpha;
    ctx.beginPath();
    ctx.arc(c[0], c[1], r, 0, 2 * Math.PI);
    ctx.fillStyle = g;
    ctx.fill();
    ctx.globalAlpha = 1;
    ctx.lineWidth = hilite ? 4 : 1;
    ctx.strokeStyle = hilite || shade(color, -0.5);
    ctx.stroke();
  }

  function drawTip(ctx, it) {
    if (!it.lifted) {
      drawSphere(ctx, it.c, it.r, it.color, it.hilite, 1);
      return;
    }
    drawSphere(ctx, it.c, it.r, it.color, it.hilite, 0.4);
    ctx.setLineDash([5, 3]);
    ctx.lineWidth = 2.5;
    ctx.strokeStyle = it.hilite || LIFTED;
    ctx.beginPath();
    ctx.arc(it.c[0], it.c[1], Math.max(it.r, 1) + 2, 0, 2 * Math.PI);
    ctx.stroke();
    ctx.setLineDash([]);
  }

  function drawBall(ctx, it, P, basis) {
    // Slightly translucent so contacts and fingers behind it stay readable.
    drawSphere(ctx, it.c, it.r, it.color, it.hilite, 0.82);
    // Mark the object's x axis on its surface so rotations are visible.
    const R = it.rot;
    const ax = [R[0], R[3], R[6]];
    const m = P(vAdd(it.center, vScale(ax, model.objectRadius)));
    const front = vDot(ax, basis.eye) >= 0;
    ctx.beginPath();
    ctx.arc(m[0], m[1], Math.max(2, it.r * 0.08), 0, 2 * Math.PI);
    ctx.fillStyle = front ? "#34495e" : "rgba(52,73,94,0.3)";
    ctx.fill();
  }

  /** A box (shaded visible faces) or a cylinder (its silhouette and end caps). */
  function drawObject(ctx, it, P, basis) {
    const shape = it.shape || model.objectShape;
    const pts = objectOutline(shape, it.frame, 32);
    const sc = pts.map(P);
    const path = (idx, close) => {
      ctx.beginPath();
      idx.forEach((i, j) => (j ? ctx.lineTo(sc[i][0], sc[i][1]) : ctx.moveTo(sc[i][0], sc[i][1])));
      if (close) ctx.closePath();
    };
    const dark = shade(it.color, -0.5);
    const light = [0.3, -0.5, 0.8];
    const ll = vLen(light);
    const hull = convexHull2D(sc);
    // Slightly translucent, like the ball, so contacts behind it stay readable.
    ctx.globalAlpha = 0.82;
    if (shape.kind === "box") {
      const g = boxGeometry({ half_extents_m: [1, 1, 1] });
      const hidden = [];
      for (const face of g.faces) {
        const n = m3Apply(it.frame.R, face.n);
        if (vDot(n, basis.eye) <= 1e-9) { hidden.push(face); continue; }
        path(face.idx, true);
        ctx.fillStyle = shade(it.color, 0.45 * Math.max(0, vDot(n, light) / ll) - 0.15);
        ctx.fill();
      }
      ctx.globalAlpha = 1;
      // Visible edges solid, hidden ones faint.
      const isHidden = (i, j) => hidden.length > 0 && g.faces.every((f) =>
        !(f.idx.includes(i) && f.idx.includes(j)) || hidden.includes(f));
      ctx.lineWidth = 1;
      ctx.lineCap = "round";
      for (const back of [true, false]) {
        ctx.beginPath();
        for (const [i, j] of g.edges) {
          if (isHidden(i, j) !== back) continue;
          ctx.moveTo(sc[i][0], sc[i][1]);
          ctx.lineTo(sc[j][0], sc[j][1]);
        }
        ctx.strokeStyle = back ? "rgba(60,80,100,0.25)" : dark;
        ctx.stroke();
      }
    } else {
      const n = pts.length / 2;
      const ring = (k) => Array.from({ length: n }, (_, i) => k * n + i);
      ctx.beginPath();
      hull.forEach((q, j) => (j ? ctx.lineTo(q[0], q[1]) : ctx.moveTo(q[0], q[1])));
      ctx.closePath();
      ctx.fillStyle = it.color;
      ctx.fill();
      // The end cap facing the viewer, lighter; the other one faint.
      const axis = m3Apply(it.frame.R, [0, 0, 1]);
      const front = vDot(axis, basis.eye) >= 0 ? 1 : 0;
      path(ring(front), true);
      ctx.fillStyle = shade(it.color, 0.3);
      ctx.fill();
      ctx.globalAlpha = 1;
      ctx.lineWidth = 1;
      path(ring(1 - front), true);
      ctx.strokeStyle = "rgba(60,80,100,0.25)";
      ctx.stroke();
      path(ring(front), true);
      ctx.strokeStyle = dark;
      ctx.stroke();
    }
    ctx.globalAlpha = 1;
    // The silhouette: the check colour when a check highlights the object.
    if (hull.length >= 3) {
      ctx.beginPath();
      hull.forEach((q, j) => (j ? ctx.lineTo(q[0], q[1]) : ctx.moveTo(q[0], q[1])));
      ctx.closePath();
      ctx.lineWidth = it.hilite ? 4 : 1;
      ctx.strokeStyle = it.hilite || dark;
      ctx.stroke();
    }
  }

  function drawTraces(ctx, P, t) {
    // The part already travelled is drawn stronger than the part to come.
    const split = indexAtOrBefore(model.traceTimes, t);
    ctx.lineJoin = "round";
    ctx.lineCap = "round";
    model.traces.forEach((tr, k) => {
      if (tr.length < 2) return;
      const color = FINGER_COLORS[k % FINGER_COLORS.length];
      const pts = tr.map(P);
      ctx.strokeStyle = color;
      ctx.globalAlpha = 0.35;
      ctx.lineWidth = 1.2;
      ctx.beginPath();
      ctx.moveTo(pts[0][0], pts[0][1]);
      for (let i = 1; i < pts.length; i++) ctx.lineTo(pts[i][0], pts[i][1]);
      ctx.stroke();
      ctx.globalAlpha = 0.9;
      ctx.lineWidth = 2;
      ctx.beginPath();
      ctx.moveTo(pts[0][0], pts[0][1]);
      for (let i = 1; i <= split; i++) ctx.lineTo(pts[i][0], pts[i][1]);
      ctx.stroke();
    });
    ctx.globalAlpha = 1;
  }

  function drawTargets(ctx, P) {
    // Contacts: filled diamonds; pre-grasp targets: hollow circles.
    model.contacts.forEach((p, k) => {
      const c = P(p);
      const r = 5;
      ctx.beginPath();
      ctx.moveTo(c[0], c[1] - r); ctx.lineTo(c[0] + r, c[1]);
      ctx.lineTo(c[0], c[1] + r); ctx.lineTo(c[0] - r, c[1]);
      ctx.closePath();
      ctx.fillStyle = FINGER_COLORS[k % FINGER_COLORS.length];
      ctx.fill();
      ctx.lineWidth = 1.5;
      ctx.strokeStyle = "#fff";
      ctx.stroke();
    });
    model.pregrasp.forEach((p, k) => {
      const c = P(p);
      ctx.beginPath();
      ctx.arc(c[0], c[1], 4, 0, 2 * Math.PI);
      ctx.lineWidth = 2;
      ctx.strokeStyle = FINGER_COLORS[k % FINGER_COLORS.length];
      ctx.stroke();
    });
  }

  function drawAxes(ctx, P) {
    const L = model.palm ? 0.6 * Math.max(...model.palm.half_extents_m) : 0.04;
    const o = P([0, 0, 0]);
    const axes = [
      [[L, 0, 0], "#d62728", "x"],
      [[0, L, 0], "#2ca02c", "y"],
      [[0, 0, L], "#1f5fd6", "z"],
    ];
    ctx.lineWidth = 2.5;
    ctx.lineCap = "round";
    ctx.font = "bold 12px system-ui, sans-serif";
    for (const [v, color, label] of axes) {
      const e = P(v);
      ctx.strokeStyle = color;
      ctx.beginPath();
      ctx.moveTo(o[0], o[1]);
      ctx.lineTo(e[0], e[1]);
      ctx.stroke();
      ctx.fillStyle = color;
      ctx.fillText(label, e[0] + 3, e[1] - 3);
    }
  }

  /** Axis segment (and radius) of a named part at this instant, if drawable. */
  function partSegment(part, fingerPts, state) {
    if (part.kind === "link") {
      const pts = fingerPts[part.finger];
      return { p: pts[part.link - 2], q: pts[part.link - 1], r: model.fingers[part.finger].link_radii_m[part.link - 2] };
    }
    if (part.kind === "tip") {
      const c = fingerPts[part.finger][3];
      return { p: c, q: c, r: model.fingers[part.finger].tip_radius_m };
    }
    if (part.kind === "object" && model.objectRadius > 0) {
      return { p: state.objCenter, q: state.objCenter, r: model.objectRadius };
    }
    // A box or cylinder: resolved against the other part (objectSegmentTowards).
    if (part.kind === "object" && model.objectShape) return { object: true };
    return null;
  }

  /**
   * A box's or cylinder's point nearest another part's axis segment, as a
   * zero-radius segment: alternating projections between the segment and the
   * object's surface (a few steps are plenty for a drawn line).
   */
  function objectSegmentTowards(other, state) {
    const shape = model.objectShape;
    const frame = objectFrame(shape, state.objRot, state.objCenter);
    let s = state.objCenter;
    for (let i = 0; i < 4; i++) {
      const cp = closestSegmentPoints(other.p, other.q, s, s);
      s = objectSurfacePoint(shape, frame, cp.a).point;
    }
    return { p: s, q: s, r: 0 };
  }

  function drawCheckOverlay(ctx, P, active, fingerPts, state) {
    ctx.font = "12px system-ui, sans-serif";
    for (const e of active) {
      let A = partSegment(e.partA, fingerPts, state);
      let B = partSegment(e.partB, fingerPts, state);
      if (!A || !B || (A.object && B.object)) continue;
      if (A.object) A = objectSegmentTowards(B, state);
      if (B.object) B = objectSegmentTowards(A, state);
      // Connect the surfaces, not the axes: move each closest axis point by
      // its radius towards the other part.
      const cp = closestSegmentPoints(A.p, A.q, B.p, B.q);
      const d = vSub(cp.b, cp.a);
      const len = vLen(d) || 1;
      const pa = P(vAdd(cp.a, vScale(d, A.r / len)));
      const pb = P(vSub(cp.b, vScale(d, B.r / len)));
      ctx.strokeStyle = HILITE[e.kind];
      ctx.lineWidth = 2;
      ctx.setLineDash([4, 3]);
      ctx.beginPath();
      ctx.moveTo(pa[0], pa[1]);
      ctx.lineTo(pb[0], pb[1]);
      ctx.stroke();
      ctx.setLineDash([]);
      const label = e.kind === "pair" ? fmtMm(e.value) : `${fmtMm(e.value)} deep`;
      const mx = (pa[0] + pb[0]) / 2 + 6;
      const my = (pa[1] + pb[1]) / 2 - 6;
      ctx.lineWidth = 3;
      ctx.strokeStyle = "rgba(255,255,255,0.9)";
      ctx.strokeText(label, mx, my);
      ctx.fillStyle = e.kind === "pair" ? "#8a6500" : "#b71c1c";
      ctx.fillText(label, mx, my);
    }
  }

  // --- Chart -------------------------------------------------------------------
  function buildChartLayer(W, H) {
    const dpr = window.devicePixelRatio || 1;
    const layer = document.createElement("canvas");
    layer.width = Math.round(W * dpr);
    layer.height = Math.round(H * dpr);
    const ctx = layer.getContext("2d");
    ctx.setTransform(dpr, 0, 0, dpr, 0, 0);
    const m = { left: 52, right: 12, top: 24, bottom: 22 };
    const plot = { x0: m.left, x1: Math.max(m.left + 10, W - m.right), y0: m.top, y1: Math.max(m.top + 10, H - m.bottom) };
    const x = linearScale(model.t0, model.t1 > model.t0 ? model.t1 : model.t0 + 1, plot.x0, plot.x1);
    // One row per finger, and one for the arm's six joints when the hand is on an arm.
    const series = model.fingers.map((f, k) => ({
      name: f.name, color: FINGER_COLORS[k % FINGER_COLORS.length], q: model.joints[k], stride: 4,
    }));
    if (model.arm) {
      series.push({ name: `${model.arm.name} (arm): q1..q6`, color: "#5c6470", q: model.armQ, stride: 6 });
    }
    const nf = series.length;
    const rowH = (plot.y1 - plot.y0) / nf;
    // Rows are separated enough that the top and bottom tick labels of
    // neighbouring rows (11 px text) never overlap.
    const gap = 14;

    ctx.fillStyle = "#ffffff";
    ctx.fillRect(0, 0, W, H);
    ctx.font = "11px system-ui, sans-serif";
    ctx.textBaseline = "middle";

    const buckets = Math.max(50, Math.round(plot.x1 - plot.x0));
    const rows = series.map((f, k) => ({
      top: plot.y0 + k * rowH + (k ? gap / 2 : 0),
      bot: plot.y0 + (k + 1) * rowH - (k < nf - 1 ? gap / 2 : 0),
    }));
    rows.forEach((r, k) => {
      ctx.fillStyle = k % 2 ? "#f6f7f9" : "#fbfcfd";
      ctx.fillRect(plot.x0, r.top, plot.x1 - plot.x0, r.bot - r.top);
    });
    // Re-placements tint the plot under the curves: in a gait they are most
    // of the phases, and the tint tells them from the strokes at a glance.
    for (const p of model.phases) {
      if (!KIND_TINT[p.kind]) continue;
      ctx.fillStyle = KIND_TINT[p.kind];
      ctx.fillRect(x(p.start_s), plot.y0, x(p.end_s) - x(p.start_s), plot.y1 - plot.y0);
    }
    series.forEach((f, k) => {
      const { top, bot } = rows[k];
      const { q, stride } = f;
      let lo = Infinity;
      let hi = -Infinity;
      for (let i = 0; i < q.length; i++) {
        if (q[i] < lo) lo = q[i];
        if (q[i] > hi) hi = q[i];
      }
      const nt = niceTicks(lo, hi, Math.max(2, Math.min(4, Math.floor((bot - top) / 18))));
      const y = linearScale(nt.lo, nt.hi, bot, top);
      ctx.strokeStyle = "#e3e6ea";
      ctx.lineWidth = 1;
      ctx.fillStyle = "#666";
      ctx.textAlign = "right";
      for (const tv of nt.ticks) {
        const yy = Math.round(y(tv)) + 0.5;
        ctx.beginPath();
        ctx.moveTo(plot.x0, yy);
        ctx.lineTo(plot.x1, yy);
        ctx.stroke();
        ctx.fillText(String(tv), plot.x0 - 4, yy);
      }
      // Joint curves, min/max decimated to about two points per pixel column.
      for (let j = 0; j < stride; j++) {
        const idx = decimateMinMax(model.n, buckets, (i) => q[i * stride + j]);
        ctx.strokeStyle = JOINT_COLORS[j % JOINT_COLORS.length];
        ctx.lineWidth = 1.4;
        ctx.beginPath();
        idx.forEach((i, n) => {
          const px = x(model.times[i]);
          const py = y(q[i * stride + j]);
          if (n) ctx.lineTo(px, py); else ctx.moveTo(px, py);
        });
        ctx.stroke();
      }
      ctx.textAlign = "left";
      ctx.fillStyle = f.color;
      ctx.font = "bold 11px system-ui, sans-serif";
      ctx.fillText(f.name, plot.x0 + 4, top + 8);
      ctx.font = "11px system-ui, sans-serif";
    });

    const strip = { y0: 2, y1: plot.y0 - 8 };
    const labels = drawPhaseStrip(ctx, plot, strip, x);

    // Check events as small triangles on the top edge.
    for (const e of model.events) {
      if (e.t === null) continue;
      const xx = x(e.t);
      ctx.fillStyle = HILITE[e.kind];
      ctx.beginPath();
      ctx.moveTo(xx - 4, plot.y0 - 6);
      ctx.lineTo(xx + 4, plot.y0 - 6);
      ctx.lineTo(xx, plot.y0);
      ctx.closePath();
      ctx.fill();
    }

    // Time axis.
    const tt = niceTicks(model.t0, model.t1, Math.max(2, Math.floor((plot.x1 - plot.x0) / 80)));
    ctx.fillStyle = "#666";
    ctx.textBaseline = "top";
    for (const tv of tt.ticks) {
      if (tv < model.t0 - 1e-9 || tv > model.t1 + 1e-9) continue;
      const xx = x(tv);
      ctx.fillRect(Math.round(xx), plot.y1, 1, 4);
      ctx.fillText(`${tv}`, xx, plot.y1 + 6);
    }
    ctx.textAlign = "left";
    ctx.fillText("t (s)", 4, plot.y1 + 6);
    ctx.save();
    ctx.translate(12, (plot.y0 + plot.y1) / 2);
    ctx.rotate(-Math.PI / 2);
    ctx.textAlign = "center";
    ctx.fillText("joint angle (rad)", 0, 0);
    ctx.restore();

    chartLayer = layer;
    chartGeom = { W, H, plot, x, strip, labels };
  }

  /**
   * The phases as a strip of bands above the plot, shaded by kind, with the
   * labels that fit (phaseBandLabels). Dashed lines cross the plot only where
   * the kind changes, so 30 re-placements do not hatch the curves.
   */
  function drawPhaseStrip(ctx, plot, strip, x) {
    let tone = 0;
    model.phases.forEach((p, i) => {
      const prev = model.phases[i - 1];
      tone = prev && prev.kind === p.kind ? 1 - tone : 0;
      const band = KIND_BAND[p.kind];
      ctx.fillStyle = Array.isArray(band) ? band[tone] : band;
      const x0 = x(p.start_s);
      const x1 = x(p.end_s);
      // A 1 px gap between bands keeps neighbours of one tone apart.
      ctx.fillRect(x0 + 0.5, strip.y0, Math.max(1, x1 - x0 - 1), strip.y1 - strip.y0);
    });
    ctx.strokeStyle = "#8a8f98";
    ctx.lineWidth = 1;
    ctx.setLineDash([3, 3]);
    const bounds = new Set();
    for (const g of groupPhases(model.phases)) {
      bounds.add(model.phases[g.first].start_s);
      bounds.add(model.phases[g.last].end_s);
    }
    for (const b of bounds) {
      const xx = Math.round(x(b)) + 0.5;
      ctx.beginPath();
      ctx.moveTo(xx, strip.y1);
      ctx.lineTo(xx, plot.y1);
      ctx.stroke();
    }
    ctx.setLineDash([]);
    ctx.font = "11px system-ui, sans-serif";
    ctx.textAlign = "center";
    ctx.textBaseline = "middle";
    ctx.fillStyle = "#333";
    const labels = phaseBandLabels(model.phases, x, (text) => ctx.measureText(text).width);
    for (const l of labels) ctx.fillText(l.text, l.xm, (strip.y0 + strip.y1) / 2 + 0.5);
    return labels.map((l) => {
      const w = ctx.measureText(l.text).width;
      return { text: l.text, left: l.xm - w / 2, right: l.xm + w / 2, x0: l.x0, x1: l.x1 };
    });
  }

  function drawChart(t, phase) {
    if (!chartLayer) return;
    const ctx = chartCtx;
    const { W, H, plot, x, strip } = chartGeom;
    ctx.clearRect(0, 0, W, H);
    ctx.drawImage(chartLayer, 0, 0, W, H);
    if (phase) {
      // The current phase's band is outlined in the strip.
      const x0 = Math.round(x(phase.start_s)) + 0.5;
      const x1 = Math.round(x(phase.end_s)) - 0.5;
      ctx.strokeStyle = phase.kind === "replace" ? LIFTED : "#1f4fa8";
      ctx.lineWidth = 1.5;
      ctx.strokeRect(x0, strip.y0 + 0.5, Math.max(1, x1 - x0), strip.y1 - strip.y0 - 1);
    }
    const xx = Math.round(x(t)) + 0.5;
    ctx.strokeStyle = "#e53935";
    ctx.lineWidth = 1.5;
    ctx.beginPath();
    ctx.moveTo(xx, plot.y0 - 4);
    ctx.lineTo(xx, plot.y1);
    ctx.stroke();
  }

  // --- Frame --------------------------------------------------------------------
  function drawNow() {
    redrawPending = false;
    if (!cam) return;
    const start = performance.now();
    const state = stateAt(model, time);
    const pi = phaseIndexAt(model.phases, time);
    const phase = pi >= 0 ? model.phases[pi] : null;
    marks = sceneMarks(phase, time);
    drawScene(state, marks);
    drawChart(time, phase);
    timeLabel.textContent = `${fmtTime(time - model.t0)} / ${fmtTime(model.t1 - model.t0)}`;
    if (pi !== shownPhase) {
      // Text and panel change only when the phase does, not every frame.
      shownPhase = pi;
      phaseLabel.textContent = phaseTitle(phase) || "\u2014";
      phaseLabel.dataset.phase = phase ? phase.name : "";
      phaseLabel.dataset.kind = phase ? phase.kind : "";
      showPhase(pi);
    }
    if (document.activeElement !== slider || player.isPlaying()) slider.value = String(time);
    const active = new Set(activeEvents(model, time));
    model.events.forEach((e, i) => eventEls[i] && eventEls[i].classList.toggle("active", active.has(e)));
    lastFrameMs = performance.now() - start;
  }

  function requestRedraw() {
    if (redrawPending) return;
    redrawPending = true;
    requestAnimationFrame(drawNow);
  }

  function seek(t) {
    const v = Number(t);
    time = clamp(Number.isFinite(v) ? v : model.t0, model.t0, model.t1);
    // Draw synchronously so the caller (slider, tests) sees this very frame.
    drawNow();
    return lastFrameMs;
  }

  // --- Playback -------------------------------------------------------------------
  const player = makePlayback(playBtn, speedSel, {
    t0: model.t0, t1: model.t1, get: () => time, set: (t) => { time = t; },
  }, drawNow);
  const setPlaying = player.setPlaying;
  slider.addEventListener("input", () => { setPlaying(false); seek(parseFloat(slider.value)); });

  // --- Camera interaction ------------------------------------------------------------
  function setView(name) {
    view = name;
    const b = viewBounds();
    cam = fitCamera(b.center, b.radius, cam.width, cam.height, name);
    requestRedraw();
  }
  const frameBtn = $("view-frame");
  if (frameBtn && model.arm) {
    frameBtn.hidden = false;
    const label = () => { frameBtn.textContent = worldShown ? "palm frame" : "world (arm)"; };
    label();
    frameBtn.addEventListener("click", () => {
      worldShown = !worldShown;
      label();
      setView(view);
    });
  }
  $("view-reset").addEventListener("click", () => setView("default"));
  $("view-front").addEventListener("click", () => setView("front"));
  $("view-side").addEventListener("click", () => setView("side"));
  $("view-top").addEventListener("click", () => setView("top"));

  attachCameraControls(sceneCanvas, () => cam, (c) => { cam = c; requestRedraw(); });

  // --- Chart interaction: click or drag to seek -------------------------------------------
  let chartDrag = false;
  function chartSeek(ev) {
    if (!chartGeom) return;
    const rect = chartCanvas.getBoundingClientRect();
    const px = clamp(ev.clientX - rect.left, chartGeom.plot.x0, chartGeom.plot.x1);
    setPlaying(false);
    seek(chartGeom.x.invert(px));
  }
  chartCanvas.addEventListener("pointerdown", (ev) => {
    chartDrag = true;
    chartCanvas.setPointerCapture(ev.pointerId);
    chartSeek(ev);
  });
  chartCanvas.addEventListener("pointermove", (ev) => { if (chartDrag) chartSeek(ev); });
  chartCanvas.addEventListener("pointerup", () => { chartDrag = false; });
  chartCanvas.addEventListener("pointercancel", () => { chartDrag = false; });

  // --- Keyboard: space plays/pauses, arrows step one sample -------------------------------
  document.addEventListener("keydown", (ev) => {
    const tag = ev.target && ev.target.tagName;
    if (tag === "SELECT" || tag === "BUTTON" || (tag === "INPUT" && ev.target !== slider)) return;
    if (ev.key === " ") {
      ev.preventDefault();
      setPlaying(!player.isPlaying());
    } else if ((ev.key === "ArrowLeft" || ev.key === "ArrowRight") && ev.target !== slider) {
      const dt = model.rateHz ? 1 / model.rateHz : (model.t1 - model.t0) / Math.max(1, model.n - 1);
      setPlaying(false);
      seek(time + (ev.key === "ArrowRight" ? dt : -dt) * (ev.shiftKey ? 10 : 1));
    }
  });

  if (typeof ResizeObserver !== "undefined") {
    new ResizeObserver(() => resize()).observe(sceneCanvas.parentElement);
  }
  window.addEventListener("resize", resize);
  resize();

  window.handplanViewer = {
    ready: true,
    // Time from navigation start until the viewer was drawn (parse included).
    startupMs: performance.now(),
    seek,
    frameTimeMs: () => lastFrameMs,
    phaseAt: (t) => phaseAt(model.phases, Number(t)),
    // The phase labels drawn on the chart: [{text, left, right, x0, x1}] in px.
    chartLabels: () => (chartGeom ? chartGeom.labels : []),
    // The last frame's phase marks by finger name: {lifted, holding}.
    sceneMarks: () => ({
      lifted: marks && marks.lifted >= 0 ? model.fingers[marks.lifted].name : null,
      holding: marks ? model.fingers.filter((_, k) => marks.holding[k]).map((f) => f.name) : [],
    }),
    time: () => time,
    duration: () => model.t1 - model.t0,
    activeChecks: () => activeEvents(model, time).map((e) => `${e.kind}:${e.a}|${e.b}`),
    setView,
    play: () => setPlaying(true),
    pause: () => setPlaying(false),
  };
}

if (typeof document !== "undefined") {
  if (document.readyState === "loading") document.addEventListener("DOMContentLoaded", startViewer);
  else startViewer();
}

if (typeof module !== "undefined") {
  module.exports = {
    vAdd, vSub, vScale, vDot, vCross, vLen, vDist, mat4ApplyPoint,
    linkDir, fingerPoints, linkFrame, parseLinkShapes, linkShapeFrame, armFrames, armBodies, worldBoxGeometry, rigidApply, ARM_BODY_NAMES,
    STANDARD_VIEWS, cameraBasis, makeProjector, project, withView, orbit, zoom, pan,
    fitCamera, boundingSphere,
    linearScale, niceStep, niceTicks,
    decimateMinMax, strideIndices,
    indexAtOrBefore, sampleBlend, phaseAt, phaseIndexAt,
    PHASE_KINDS, phaseKind, normalizePhases, phaseTitle, groupPhases, phaseShortNames, phaseBandLabels,
    inSpans, gripWeightsAt, holdingAt, fmtNum, qualityRows,
    closestSegmentPoints, parsePartName, boxGeometry,
    rpyMatrix, m3Mul, m3Apply, objectFrame, shapeSurfacePoint, objectSurfacePoint, objectOutline, convexHull2D,
    parseObject,
    validatePlan, buildModel, stateAt, activeEvents, checkWindow,
  };
}
