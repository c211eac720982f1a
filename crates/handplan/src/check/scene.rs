//! The bodies of the check: shapes placed by forward kinematics, and parry's queries on them.

use glam::DVec3;
use glamx::DPose3;
use parry3d_f64::query;
use parry3d_f64::shape::{Ball, Capsule, Cuboid, Cylinder, Shape};

use crate::hand::{Hand, Palm};
use crate::object::Object;

/// What a body is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Part {
    /// Link 2, 3 or 4 (index 0, 1, 2) of a finger.
    Link(usize, usize),
    /// A finger's semi-ball.
    Tip(usize),
    Palm,
    Object,
}

/// A body's shape at one instant, in the palm frame.
#[derive(Debug, Clone, Copy)]
pub(super) enum Geometry {
    Capsule(DVec3, DVec3, f64),
    Ball(DVec3, f64),
    Box(DVec3, DVec3),
    /// A cylinder (its pose puts parry's y axis along the cylinder's), half height, radius.
    Cylinder(DPose3, f64, f64),
    /// A box at a pose, half extents.
    OrientedBox(DPose3, DVec3),
}

impl Geometry {
    pub(super) fn aabb(&self) -> (DVec3, DVec3) {
        match *self {
            Geometry::Capsule(a, b, r) => (a.min(b) - DVec3::splat(r), a.max(b) + DVec3::splat(r)),
            Geometry::Ball(c, r) => (c - DVec3::splat(r), c + DVec3::splat(r)),
            Geometry::Box(c, h) => (c - h, c + h),
            Geometry::Cylinder(..) | Geometry::OrientedBox(..) => self.with_shape(|pose, shape| {
                let aabb = shape.compute_aabb(pose);
                (aabb.mins, aabb.maxs)
            }),
        }
    }

    /// parry's shape and its pose.
    fn with_shape<T>(&self, f: impl FnOnce(&DPose3, &dyn Shape) -> T) -> T {
        match *self {
            Geometry::Capsule(a, b, r) => f(&DPose3::IDENTITY, &Capsule::new(a, b, r)),
            Geometry::Ball(c, r) => f(&DPose3::from_translation(c), &Ball::new(r)),
            Geometry::Box(c, h) => f(&DPose3::from_translation(c), &Cuboid::new(h)),
            Geometry::Cylinder(pose, half_height, r) => f(&pose, &Cylinder::new(half_height, r)),
            Geometry::OrientedBox(pose, h) => f(&pose, &Cuboid::new(h)),
        }
    }
}

/// A lower bound on the distance of two boxes (0 when they overlap).
pub(super) fn aabb_gap(a: (DVec3, DVec3), b: (DVec3, DVec3)) -> f64 {
    let gap = (b.0 - a.1).max(a.0 - b.1).max(DVec3::ZERO);
    gap.length()
}

/// The signed distance of two bodies (negative: penetration depth), or `None` when they are
/// farther apart than `prediction`.
pub(super) fn signed_distance(a: &Geometry, b: &Geometry, prediction: f64) -> Option<f64> {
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
                parts.push(Part::Link(i, k));
                names.push(format!("{name}.link{}", k + 2));
            }
            parts.push(Part::Tip(i));
            names.push(format!("{name}.tip"));
            let [a2, a3, a4] = g.link_lengths_m;
            let r = g.link_radii_m.iter().fold(g.tip_radius_m, |m, &x| m.max(x));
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
                out.push(Geometry::Capsule(
                    points[k],
                    points[k + 1],
                    g.link_radii_m[k],
                ));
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
            Part::Link(i, _) | Part::Tip(i) => i,
            Part::Palm => return 0.0,
            Part::Object => return object_shift,
        };
        (0..4)
            .map(|j| (to[finger][j] - from[finger][j]).abs() * self.levers[finger][j])
            .sum()
    }
}
