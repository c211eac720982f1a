//! The bodies of the check: shapes placed by forward kinematics, and parry's queries on them.

use glam::DVec3;
use glamx::DPose3;
use parry3d_f64::query;
use parry3d_f64::shape::{Ball, Capsule, ConvexPolyhedron, Cuboid, Cylinder, Shape};

use crate::hand::{Hand, LinkShape, MountedFinger, Palm, ShapeModel};
use crate::object::Object;

/// What a body is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Part {
    /// Link 2, 3 or 4 (index 0, 1, 2) of a finger.
    Link(usize, usize),
    /// A finger's semi-ball.
    Tip(usize),
    /// One of a finger's model shapes (finger, index in its `link_shapes`).
    Shape(usize, usize),
    Palm,
    Object,
}

/// A body's shape at one instant, in the palm frame.
#[derive(Debug, Clone)]
pub(super) enum Geometry {
    Capsule(DVec3, DVec3, f64),
    Ball(DVec3, f64),
    Box(DVec3, DVec3),
    /// A cylinder (its pose puts parry's y axis along the cylinder's), half height, radius.
    Cylinder(DPose3, f64, f64),
    /// A box at a pose, half extents.
    OrientedBox(DPose3, DVec3),
    /// A convex hull at a pose (a model's collision mesh), and the largest distance of its
    /// vertices from the pose's origin.
    Hull(DPose3, std::sync::Arc<ConvexPolyhedron>, f64),
}

impl Geometry {
    pub(super) fn aabb(&self) -> (DVec3, DVec3) {
        match *self {
            Geometry::Capsule(a, b, r) => (a.min(b) - DVec3::splat(r), a.max(b) + DVec3::splat(r)),
            Geometry::Ball(c, r) => (c - DVec3::splat(r), c + DVec3::splat(r)),
            Geometry::Box(c, h) => (c - h, c + h),
            Geometry::Cylinder(..) | Geometry::OrientedBox(..) | Geometry::Hull(..) => self
                .with_shape(|pose, shape| {
                    let aabb = shape.compute_aabb(pose);
                    (aabb.mins, aabb.maxs)
                }),
        }
    }

    /// A ball that holds the shape: its centre and radius.
    fn bounding_ball(&self) -> (DVec3, f64) {
        match *self {
            Geometry::Capsule(a, b, r) => ((a + b) / 2.0, (b - a).length() / 2.0 + r),
            Geometry::Ball(c, r) => (c, r),
            Geometry::Box(c, h) => (c, h.length()),
            Geometry::Cylinder(pose, half_height, r) => (pose.translation, half_height.hypot(r)),
            Geometry::OrientedBox(pose, h) => (pose.translation, h.length()),
            Geometry::Hull(pose, _, radius) => (pose.translation, radius),
        }
    }

    /// parry's shape and its pose.
    pub(super) fn with_shape<T>(&self, f: impl FnOnce(&DPose3, &dyn Shape) -> T) -> T {
        match *self {
            Geometry::Capsule(a, b, r) => f(&DPose3::IDENTITY, &Capsule::new(a, b, r)),
            Geometry::Ball(c, r) => f(&DPose3::from_translation(c), &Ball::new(r)),
            Geometry::Box(c, h) => f(&DPose3::from_translation(c), &Cuboid::new(h)),
            Geometry::Cylinder(pose, half_height, r) => f(&pose, &Cylinder::new(half_height, r)),
            Geometry::OrientedBox(pose, h) => f(&pose, &Cuboid::new(h)),
            Geometry::Hull(pose, ref hull, _) => f(&pose, &**hull),
        }
    }
}

/// A lower bound on the distance of two boxes (0 when they overlap).
#[inline]
pub(super) fn aabb_gap(a: (DVec3, DVec3), b: (DVec3, DVec3)) -> f64 {
    let gap = (b.0 - a.1).max(a.0 - b.1).max(DVec3::ZERO);
    gap.length()
}

/// The signed distance of two bodies (negative: penetration depth), or `None` when they are
/// farther apart than `prediction`.
///
/// Capsules and balls (the fingers) in closed form: the distance of their core segments (a ball's
/// is a point) less both radii, which is also the penetration depth where they overlap (the
/// Minkowski difference of two segments is flat, so a core crossing is left by the sum of the
/// radii). Everything else through parry's GJK/EPA.
pub(super) fn signed_distance(a: &Geometry, b: &Geometry, prediction: f64) -> Option<f64> {
    let core = |g: &Geometry| match *g {
        Geometry::Capsule(p, q, r) => Some((p, q, r)),
        Geometry::Ball(c, r) => Some((c, c, r)),
        _ => None,
    };
    if let (Some((p1, q1, r1)), Some((p2, q2, r2))) = (core(a), core(b)) {
        let d = segment_distance(p1, q1, p2, q2) - r1 - r2;
        return (d <= prediction).then_some(d);
    }
    // A capsule or ball clear of a box (the palm): the core's distance to it less the radius.
    // Where the core reaches into the box, parry's EPA gives the depth.
    let boxed = |g: &Geometry| match *g {
        Geometry::Box(c, h) => Some((c, h)),
        _ => None,
    };
    let pair = match (core(a), boxed(b), core(b), boxed(a)) {
        (Some(s), Some(bx), _, _) | (_, _, Some(s), Some(bx)) => Some((s, bx)),
        _ => None,
    };
    if let Some(((p, q, r), (c, h))) = pair {
        let d = segment_box_distance(p - c, q - c, h);
        if d > 0.0 {
            let d = d - r;
            return (d <= prediction).then_some(d);
        }
    }
    // A hull's GJK scans all its vertices at every step (the Shadow's distal meshes have more
    // than a thousand): first the bounding balls, which cost nothing.
    if matches!(a, Geometry::Hull(..)) || matches!(b, Geometry::Hull(..)) {
        let ((ca, ra), (cb, rb)) = (a.bounding_ball(), b.bounding_ball());
        if ca.distance(cb) - ra - rb > prediction {
            return None;
        }
    }
    parry_distance(a, b, prediction)
}

/// parry's signed distance of two bodies (GJK/EPA), `None` beyond `prediction`.
fn parry_distance(a: &Geometry, b: &Geometry, prediction: f64) -> Option<f64> {
    a.with_shape(|pa, sa| {
        b.with_shape(|pb, sb| {
            // Capsules, balls and boxes are all supported by parry's dispatcher.
            query::contact(pa, sa, pb, sb, prediction)
                .ok()
                .flatten()
                .map(|c| c.dist)
        })
    })
}

/// The distance between the segments `p1 q1` and `p2 q2` (either may be a point): the closest
/// points by clamping the two segment parameters in turn (Ericson, Real-Time Collision Detection,
/// 5.1.9).
pub(super) fn segment_distance(p1: DVec3, q1: DVec3, p2: DVec3, q2: DVec3) -> f64 {
    // A core shorter than 1e-15 m is a point.
    const EPS: f64 = 1e-30;
    let d1 = q1 - p1;
    let d2 = q2 - p2;
    let r = p1 - p2;
    let a = d1.length_squared();
    let e = d2.length_squared();
    let f = d2.dot(r);
    let (s, t) = if a <= EPS && e <= EPS {
        (0.0, 0.0)
    } else if a <= EPS {
        (0.0, (f / e).clamp(0.0, 1.0))
    } else {
        let c = d1.dot(r);
        if e <= EPS {
            ((-c / a).clamp(0.0, 1.0), 0.0)
        } else {
            let b = d1.dot(d2);
            let denom = a * e - b * b;
            // Parallel segments: any s; 0 is as good.
            let mut s = if denom > 1e-14 * a * e {
                ((b * f - c * e) / denom).clamp(0.0, 1.0)
            } else {
                0.0
            };
            let mut t = (b * s + f) / e;
            if t < 0.0 {
                t = 0.0;
                s = (-c / a).clamp(0.0, 1.0);
            } else if t > 1.0 {
                t = 1.0;
                s = ((b - c) / a).clamp(0.0, 1.0);
            }
            (s, t)
        }
    };
    ((p1 + d1 * s) - (p2 + d2 * t)).length()
}

/// The distance from the segment `p q` to the box `[-h, h]` (both relative to the box's
/// centre); 0 where the segment touches or enters it. The squared distance along the segment is
/// convex and quadratic between the parameters where the segment crosses a face's plane, so its
/// minimum is at an end, at such a crossing, or at a piece's stationary point: all are tried.
///
/// ```
/// use handplan::check::segment_box_distance;
/// use handplan::glam::DVec3;
/// let h = DVec3::splat(1.0);
/// // A segment 2 m above the box's top face, parallel to it.
/// let d = segment_box_distance(DVec3::new(-3.0, 0.0, 3.0), DVec3::new(3.0, 0.0, 3.0), h);
/// assert!((d - 2.0).abs() < 1e-12);
/// ```
pub fn segment_box_distance(p: DVec3, q: DVec3, h: DVec3) -> f64 {
    let d = q - p;
    let squared = |t: f64| {
        let x = p + d * t;
        (x.abs() - h).max(DVec3::ZERO).length_squared()
    };
    let mut cuts = [0.0f64; 8];
    let mut n = 0;
    cuts[n] = 0.0;
    n += 1;
    for k in 0..3 {
        if d[k] != 0.0 {
            for plane in [h[k], -h[k]] {
                let t = (plane - p[k]) / d[k];
                if t > 0.0 && t < 1.0 {
                    cuts[n] = t;
                    n += 1;
                }
            }
        }
    }
    cuts[n] = 1.0;
    n += 1;
    let cuts = &mut cuts[..n];
    cuts.sort_by(f64::total_cmp);
    let mut best = f64::INFINITY;
    for w in cuts.windows(2) {
        let (t0, t1) = (w[0], w[1]);
        best = best.min(squared(t0)).min(squared(t1));
        // The piece's quadratic: the coordinates outside their slab at its middle.
        let mid = p + d * (0.5 * (t0 + t1));
        let (mut a, mut b) = (0.0, 0.0);
        for k in 0..3 {
            let face = if mid[k] > h[k] {
                h[k]
            } else if mid[k] < -h[k] {
                -h[k]
            } else {
                continue;
            };
            a += d[k] * d[k];
            b += d[k] * (p[k] - face);
        }
        if a > 0.0 {
            let t = (-b / a).clamp(t0, t1);
            best = best.min(squared(t));
        }
    }
    best.sqrt()
}

/// Whether the finger's link `link` (2, 3, 4) has model shapes, which replace its capsule.
fn has_shapes(m: &MountedFinger, link: usize) -> bool {
    m.link_shapes.iter().any(|s| s.link == link)
}

/// A model shape in the palm frame, its link's frame from `frames` (the finger's
/// [`link_frames`](crate::finger::Finger::link_frames) at its joints).
fn shape_geometry(m: &MountedFinger, frames: &[DPose3; 4], shape: &LinkShape) -> Geometry {
    placed_shape(
        &shape.shape,
        m.palm_from_base * frames[shape.link - 1] * shape.pose(),
    )
}

/// A shape (in its own frame: capsules and cylinders along its `z`) placed at `pose`.
pub(super) fn placed_shape(shape: &ShapeModel, pose: DPose3) -> Geometry {
    match *shape {
        ShapeModel::Sphere { radius_m } => Geometry::Ball(pose.translation, radius_m),
        ShapeModel::Capsule {
            radius_m,
            half_length_m,
        } => Geometry::Capsule(
            pose.transform_point(DVec3::Z * half_length_m),
            pose.transform_point(DVec3::Z * -half_length_m),
            radius_m,
        ),
        // parry's cylinder stands along its y axis; the shape's along its z.
        ShapeModel::Cylinder {
            radius_m,
            half_length_m,
        } => Geometry::Cylinder(
            pose * DPose3::from_rotation(glam::DQuat::from_rotation_x(std::f64::consts::FRAC_PI_2)),
            half_length_m,
            radius_m,
        ),
        ShapeModel::Box { half_extents_m } => {
            Geometry::OrientedBox(pose, DVec3::from_array(half_extents_m))
        }
    }
}

/// The bodies of the hand and the object, and how to place them at an instant.
pub(super) struct Scene<'a> {
    pub(super) hand: &'a Hand,
    pub(super) parts: Vec<Part>,
    pub(super) names: Vec<String>,
    /// `R_j` per finger: the farthest a surface point of the finger is from joint j's axis.
    pub(super) levers: Vec<[f64; 4]>,
    /// The object (its orientation is kept: only the ball turns in an operation).
    pub(super) object: Object,
}

impl<'a> Scene<'a> {
    pub(super) fn new(hand: &'a Hand, object: &Object) -> Scene<'a> {
        let mut parts = Vec::new();
        let mut names = Vec::new();
        let mut levers = Vec::new();
        for (i, m) in hand.fingers.iter().enumerate() {
            let g = m.finger.geometry();
            let name = m.finger.name();
            for k in 0..3 {
                if !has_shapes(m, k + 2) {
                    parts.push(Part::Link(i, k));
                    names.push(format!("{name}.link{}", k + 2));
                }
            }
            for (n, shape) in m.link_shapes.iter().enumerate() {
                parts.push(Part::Shape(i, n));
                let nth = m.link_shapes[..n]
                    .iter()
                    .filter(|s| s.link == shape.link)
                    .count();
                names.push(format!("{name}.link{}#{}", shape.link, nth + 1));
            }
            parts.push(Part::Tip(i));
            names.push(format!("{name}.tip"));
            let [a2, a3, a4] = g.link_lengths_m;
            // A point of a shape is within its link frame's offset and its bounding radius
            // of the link's first joint point.
            let shapes = m.link_shapes.iter().fold(0.0f64, |e, s| {
                e.max(s.pose().translation.length() + s.shape.bounding_radius_m())
            });
            let r = g
                .link_radii_m
                .iter()
                .fold(g.tip_radius_m, |m, &x| m.max(x))
                .max(shapes);
            levers.push([a2 + a3 + a4 + r, a2 + a3 + a4 + r, a3 + a4 + r, a4 + r]);
        }
        parts.push(Part::Palm);
        names.push("palm".to_string());
        parts.push(Part::Object);
        names.push("object".to_string());
        Scene {
            hand,
            parts,
            names,
            levers,
            object: *object,
        }
    }

    /// The object's geometry with its centre at `centre`.
    pub(super) fn object_at(&self, centre: DVec3) -> Geometry {
        let rotation = self.object.orientation();
        match self.object {
            Object::Sphere { radius_m, .. } => Geometry::Ball(centre, radius_m),
            Object::Cylinder {
                radius_m, length_m, ..
            } => Geometry::Cylinder(
                // parry's cylinder stands along its y axis; the object's along its z.
                DPose3::from_parts(
                    centre,
                    rotation * glam::DQuat::from_rotation_x(std::f64::consts::FRAC_PI_2),
                ),
                length_m / 2.0,
                radius_m,
            ),
            Object::Box { size_m, .. } => Geometry::OrientedBox(
                DPose3::from_parts(centre, rotation),
                DVec3::from_array(size_m) / 2.0,
            ),
        }
    }

    /// One body's geometry for the given joints and object centre.
    pub(super) fn body(&self, part: Part, joints: &[[f64; 4]], object_centre: DVec3) -> Geometry {
        let finger_points = |i: usize| {
            let m = &self.hand.fingers[i];
            (
                m.finger
                    .joint_points(&joints[i])
                    .map(|p| m.palm_from_base * p),
                m.finger.geometry(),
            )
        };
        match part {
            Part::Link(i, k) => {
                let (points, g) = finger_points(i);
                Geometry::Capsule(points[k], points[k + 1], g.link_radii_m[k])
            }
            Part::Tip(i) => {
                let (points, g) = finger_points(i);
                Geometry::Ball(points[3], g.tip_radius_m)
            }
            Part::Shape(i, n) => {
                let m = &self.hand.fingers[i];
                let frames = m.finger.link_frames(&joints[i]);
                shape_geometry(m, &frames, &m.link_shapes[n])
            }
            Part::Object => self.object_at(object_centre),
            Part::Palm => {
                let Palm::Box {
                    half_extents_m,
                    center_m,
                } = self.hand.palm;
                Geometry::Box(
                    DVec3::from_array(center_m),
                    DVec3::from_array(half_extents_m),
                )
            }
        }
    }

    /// Every body's geometry for the given joints and object centre.
    pub(super) fn place(&self, joints: &[[f64; 4]], object_centre: DVec3, out: &mut Vec<Geometry>) {
        out.clear();
        for (i, m) in self.hand.fingers.iter().enumerate() {
            let g = m.finger.geometry();
            let points = m
                .finger
                .joint_points(&joints[i])
                .map(|p| m.palm_from_base * p);
            for k in 0..3 {
                if !has_shapes(m, k + 2) {
                    out.push(Geometry::Capsule(
                        points[k],
                        points[k + 1],
                        g.link_radii_m[k],
                    ));
                }
            }
            if !m.link_shapes.is_empty() {
                let frames = m.finger.link_frames(&joints[i]);
                for shape in &m.link_shapes {
                    out.push(shape_geometry(m, &frames, shape));
                }
            }
            out.push(Geometry::Ball(points[3], g.tip_radius_m));
        }
        let Palm::Box {
            half_extents_m,
            center_m,
        } = self.hand.palm;
        out.push(Geometry::Box(
            DVec3::from_array(center_m),
            DVec3::from_array(half_extents_m),
        ));
        out.push(self.object_at(object_centre));
    }

    /// How far any point of body `part` can move between two instants.
    pub(super) fn travel(
        &self,
        part: Part,
        from: &[[f64; 4]],
        to: &[[f64; 4]],
        object_shift: f64,
    ) -> f64 {
        let finger = match part {
            Part::Link(i, _) | Part::Tip(i) | Part::Shape(i, _) => i,
            Part::Palm => return 0.0,
            Part::Object => return object_shift,
        };
        (0..4)
            .map(|j| (to[finger][j] - from[finger][j]).abs() * self.levers[finger][j])
            .sum()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        /// The bounding balls only leave out pairs parry finds beyond the prediction: a hull
        /// (a slab of a box, off its frame's origin) against a ball, a capsule and another hull
        /// anywhere near it gets parry's distance or, beyond the prediction, none.
        #[test]
        fn the_bounding_balls_leave_out_only_what_is_out_of_range(
            x in -0.06f64..0.06, y in -0.06f64..0.06, z in -0.06f64..0.06,
            angle in -3.0f64..3.0,
        ) {
            let corners: Vec<DVec3> = (0..8)
                .map(|k| {
                    DVec3::new(
                        0.01 + 0.02 * (k & 1) as f64,
                        -0.005 + 0.01 * ((k >> 1) & 1) as f64,
                        0.003 * ((k >> 2) & 1) as f64,
                    )
                })
                .collect();
            let radius = corners.iter().map(|p| p.length()).fold(0.0, f64::max);
            let hull = std::sync::Arc::new(ConvexPolyhedron::from_convex_hull(&corners).unwrap());
            let pose = DPose3::from_parts(
                DVec3::new(x, y, z),
                glam::DQuat::from_axis_angle(DVec3::new(1.0, 2.0, 3.0).normalize(), angle),
            );
            let a = Geometry::Hull(DPose3::IDENTITY, hull.clone(), radius);
            let others = [
                Geometry::Ball(DVec3::new(x, y, z), 0.008),
                Geometry::Capsule(DVec3::new(x, y, z), DVec3::new(x, y + 0.02, z), 0.004),
                Geometry::Hull(pose, hull, radius),
            ];
            let prediction = 0.01;
            for b in &others {
                let (culled, exact) = (
                    signed_distance(&a, b, prediction),
                    parry_distance(&a, b, prediction),
                );
                prop_assert_eq!(culled, exact);
            }
        }
    }
}
