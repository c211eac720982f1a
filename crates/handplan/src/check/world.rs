//! The whole system of a hand on an arm, in the world frame: the arm's bodies (capsules on its
//! DH frames), the hand (its palm and fingers carried by the arm), the object and the world's
//! boxes (the table, the obstacles).
//!
//! The pairs: every arm body and every hand body with every box; the object with every box (the
//! box it rests on at the pick or the place is its expected contact: only a penetration deeper
//! than `contact_depth_m` interferes); every arm body with the object; the arm's pedestal, upper
//! arm, elbow and forearm with every hand body, its wrist and tool with the fingers (the tool
//! holds the palm). Not checked: the arm's bodies with each other (the PUMA's joint ranges keep
//! them apart).
//!
//! Sound between samples as [`super::check_plan`] is: the joints of arm and fingers move
//! linearly, the object's world pose is interpolated, and no point moves farther than the
//! joints' increments times their levers ([`Arm::levers`], the hand's reach added to the tool),
//! plus the fingers' own travel; an interval whose bound could hide a closer approach is split.

use glam::{DQuat, DVec3};
use glamx::DPose3;

use super::scene::{aabb_gap, signed_distance, Geometry, Part, Scene};
use super::WATCH_RANGE_M;
use crate::arm::{Arm, ArmJoints, ARM_BODY_NAMES};
use crate::hand::{pose_from_row_major, Hand, Palm};
use crate::object::Object;
use crate::plan::report::{CheckOptions, CheckReport, InterferenceEvent, PairClearance};
use crate::plan::{phase_at, Plan};
use crate::trajectory::lerp4;
use crate::world::{resting_on, RESTING_TOLERANCE_M};

/// A body of the system.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Body {
    Arm(usize),
    /// A body of the hand (never [`Part::Object`]).
    Hand(Part),
    Object,
    Box(usize),
}

/// One instant: the arm's and the fingers' joints and the object's pose in the world.
#[derive(Clone)]
struct State {
    t: f64,
    arm: ArmJoints,
    fingers: Vec<[f64; 4]>,
    object: DPose3,
}

impl State {
    fn lerp(&self, to: &State, s: f64) -> State {
        State {
            t: self.t + (to.t - self.t) * s,
            arm: std::array::from_fn(|j| self.arm[j] + (to.arm[j] - self.arm[j]) * s),
            fingers: self
                .fingers
                .iter()
                .zip(&to.fingers)
                .map(|(a, b)| lerp4(a, b, s))
                .collect(),
            object: DPose3::from_parts(
                self.object.translation.lerp(to.object.translation, s),
                self.object.rotation.slerp(to.object.rotation, s),
            ),
        }
    }
}

struct System<'a> {
    arm: &'a Arm,
    scene: Scene<'a>,
    object: Object,
    boxes: Vec<Geometry>,
    bodies: Vec<Body>,
    names: Vec<String>,
    /// `(a, b, contact)`: the pair's bodies, and whether it is the object on the box it rests on.
    pairs: Vec<(usize, usize, bool)>,
    /// `levers[i][k]`: per radian of arm joint `i`, how far a point of arm body `k` moves
    /// (`k = 6`: the tool with the hand and the object it carries).
    levers: [[f64; 7]; 6],
}

impl System<'_> {
    fn geometry(&self, body: Body, state: &State, palm: &DPose3) -> Geometry {
        match body {
            Body::Arm(k) => {
                let b = self.arm.bodies(&state.arm)[k];
                Geometry::Capsule(b.ends_m[0], b.ends_m[1], b.radius_m)
            }
            Body::Hand(part) => to_world(&self.scene.body(part, &state.fingers, DVec3::ZERO), palm),
            Body::Object => object_geometry(&self.object, &state.object),
            Body::Box(i) => self.boxes[i].clone(),
        }
    }

    /// How far the points of two bodies can move towards each other between two states, at
    /// most. Two bodies on the arm move together with the joints before the nearer one's frame
    /// (a rigid motion of both keeps their distance), so only the joints between them count:
    /// the forearm and the palm it carries are apart by the wrist's motion alone.
    fn pair_travel(&self, a: Body, b: Body, from: &State, to: &State) -> f64 {
        // The arm body whose frame carries a body (the hand: the tool's).
        let carrier = |body: Body| match body {
            Body::Arm(k) => Some(k),
            Body::Hand(_) => Some(6),
            _ => None,
        };
        let own = |body: Body| match body {
            Body::Hand(part) => self.scene.travel(part, &from.fingers, &to.fingers, 0.0),
            _ => 0.0,
        };
        match (carrier(a), carrier(b)) {
            (Some(ka), Some(kb)) => {
                let (near, far) = (ka.min(kb), ka.max(kb));
                let between: f64 = (near + 1..(far + 1).min(6))
                    .map(|i| (to.arm[i] - from.arm[i]).abs() * self.levers[i][far])
                    .sum();
                between + own(a) + own(b)
            }
            _ => self.travel(a, from, to) + self.travel(b, from, to),
        }
    }

    /// How far any point of `body` moves between two states, at most.
    fn travel(&self, body: Body, from: &State, to: &State) -> f64 {
        let arm_travel = |k: usize| -> f64 {
            (0..6)
                .filter(|&i| i <= k)
                .map(|i| (to.arm[i] - from.arm[i]).abs() * self.levers[i][k])
                .sum()
        };
        match body {
            Body::Arm(k) => arm_travel(k),
            Body::Hand(part) => {
                arm_travel(6) + self.scene.travel(part, &from.fingers, &to.fingers, 0.0)
            }
            Body::Object => {
                let turn = crate::arm::rotation_angle(from.object.rotation, to.object.rotation);
                (to.object.translation - from.object.translation).length()
                    + turn * self.object.bounding_radius_m()
            }
            Body::Box(_) => 0.0,
        }
    }
}

fn to_world(g: &Geometry, palm: &DPose3) -> Geometry {
    match *g {
        Geometry::Capsule(a, b, r) => {
            Geometry::Capsule(palm.transform_point(a), palm.transform_point(b), r)
        }
        Geometry::Ball(c, r) => Geometry::Ball(palm.transform_point(c), r),
        Geometry::Box(c, h) => Geometry::OrientedBox(
            DPose3::from_parts(palm.transform_point(c), palm.rotation),
            h,
        ),
        Geometry::Cylinder(pose, hh, r) => Geometry::Cylinder(*palm * pose, hh, r),
        Geometry::OrientedBox(pose, h) => Geometry::OrientedBox(*palm * pose, h),
        Geometry::Hull(pose, ref hull, radius) => {
            Geometry::Hull(*palm * pose, hull.clone(), radius)
        }
    }
}

fn object_geometry(object: &Object, world_from_object: &DPose3) -> Geometry {
    match *object {
        Object::Sphere { radius_m, .. } => Geometry::Ball(world_from_object.translation, radius_m),
        Object::Cylinder {
            radius_m, length_m, ..
        } => Geometry::Cylinder(
            // parry's cylinder stands along its y axis; the object's along its z.
            *world_from_object
                * DPose3::from_rotation(DQuat::from_rotation_x(std::f64::consts::FRAC_PI_2)),
            length_m / 2.0,
            radius_m,
        ),
        Object::Box { size_m, .. } => {
            Geometry::OrientedBox(*world_from_object, DVec3::from_array(size_m) / 2.0)
        }
    }
}

/// The farthest (m) a point of the hand (any posture) or of the object it holds can be from
/// the palm frame's origin.
fn hand_reach(hand: &Hand, object: &Object) -> f64 {
    let fingers = hand
        .fingers
        .iter()
        .map(|m| {
            let g = m.finger.geometry();
            let radius = g.link_radii_m.iter().fold(g.tip_radius_m, |a, &b| a.max(b));
            m.palm_from_base.translation.length() + g.link_lengths_m.iter().sum::<f64>() + radius
        })
        .fold(0.0, f64::max);
    let Palm::Box {
        half_extents_m,
        center_m,
    } = hand.palm;
    let palm =
        DVec3::from_array(center_m).abs().length() + DVec3::from_array(half_extents_m).length();
    fingers
        .max(palm)
        .max(object.center().length() + object.bounding_radius_m())
}

/// Checks the arm, the hand, the object and the world's boxes of a plan of a hand on an arm
/// (`plan.arm`, samples with `arm_rad`) along its whole motion. A plan without an arm gives a
/// clean report with nothing checked.
pub fn check_arm_world(plan: &Plan, hand: &Hand, arm: &Arm, options: &CheckOptions) -> CheckReport {
    let scene = Scene::new(hand, &plan.object);
    let mut bodies: Vec<Body> = (0..7).map(Body::Arm).collect();
    let mut names: Vec<String> = ARM_BODY_NAMES
        .iter()
        .map(|n| format!("{}.{n}", arm.name()))
        .collect();
    for (part, name) in scene.parts.iter().zip(&scene.names) {
        if *part != Part::Object {
            bodies.push(Body::Hand(*part));
            names.push(name.clone());
        }
    }
    bodies.push(Body::Object);
    names.push("object".into());
    // The boxes the object rests on where it is picked up and put down (the first and last
    // samples): its expected contacts.
    let resting_boxes: Vec<usize> = [plan.samples.first(), plan.samples.last()]
        .into_iter()
        .flatten()
        .filter_map(|s| {
            let world = arm.forward(&s.arm_rad?) * pose_from_row_major(&s.object_pose)?;
            let (lowest, _) = object_geometry(&plan.object, &world).aabb();
            let bottom = DVec3::new(world.translation.x, world.translation.y, lowest.z);
            resting_on(&plan.world, bottom, RESTING_TOLERANCE_M)
        })
        .collect();
    let mut boxes = Vec::new();
    for (i, b) in plan.world.iter().enumerate() {
        bodies.push(Body::Box(i));
        names.push(b.name.clone());
        boxes.push(Geometry::Box(
            DVec3::from_array(b.center_m),
            b.half_extents_m(),
        ));
    }
    let mut pairs = Vec::new();
    for a in 0..bodies.len() {
        for b in a + 1..bodies.len() {
            let wanted = match (bodies[a], bodies[b]) {
                (Body::Box(_), Body::Box(_)) => None,
                (Body::Object, Body::Box(i)) => Some(resting_boxes.contains(&i)),
                (_, Body::Box(_)) => Some(false),
                (Body::Arm(_), Body::Object) => Some(false),
                (Body::Arm(k), Body::Hand(part)) => {
                    let finger = matches!(part, Part::Link(..) | Part::Tip(_) | Part::Shape(..));
                    (k < 4 || finger).then_some(false)
                }
                _ => None,
            };
            if let Some(contact) = wanted {
                pairs.push((a, b, contact));
            }
        }
    }
    let system = System {
        arm,
        scene,
        object: plan.object,
        boxes,
        bodies,
        names,
        pairs,
        levers: arm.levers(hand_reach(hand, &plan.object)),
    };
    let mut checker = Checker {
        system: &system,
        options: *options,
        plan,
        min: vec![f64::INFINITY; system.pairs.len()],
        min_t: vec![0.0; system.pairs.len()],
        events: vec![None; system.pairs.len()],
        max_contact_depth: 0.0,
        queries: 0,
        refinements: 0,
    };
    let mut previous: Option<(State, Vec<f64>)> = None;
    for sample in &plan.samples {
        let (Some(q), Some(object_in_palm)) =
            (sample.arm_rad, pose_from_row_major(&sample.object_pose))
        else {
            continue;
        };
        let palm = arm.forward(&q);
        let state = State {
            t: sample.t,
            arm: q,
            fingers: sample.fingers.iter().map(|f| f.joints_rad).collect(),
            object: palm * object_in_palm,
        };
        let values = checker.measure_all(&state, &palm);
        if let Some((before, before_values)) = &previous {
            for p in 0..system.pairs.len() {
                checker.refine(p, before, before_values[p], &state, values[p], 12);
            }
        }
        previous = Some((state, values));
    }
    checker.report()
}

struct Checker<'a> {
    system: &'a System<'a>,
    options: CheckOptions,
    plan: &'a Plan,
    min: Vec<f64>,
    min_t: Vec<f64>,
    events: Vec<Option<InterferenceEvent>>,
    max_contact_depth: f64,
    queries: usize,
    refinements: usize,
}

impl Checker<'_> {
    /// The floor below which pair `p` must be measured exactly: its minimum so far (or the
    /// contact depth), less the resolution.
    fn threshold(&self, p: usize) -> f64 {
        let floor = if self.system.pairs[p].2 {
            -self.options.contact_depth_m
        } else {
            self.min[p].min(WATCH_RANGE_M)
        };
        floor - self.options.resolution_m
    }

    /// Pair `p`'s signed distance at `state`, or a lower bound of it when it is far.
    fn measure(&mut self, p: usize, t: f64, ga: &Geometry, gb: &Geometry) -> f64 {
        self.measure_boxed(p, t, (ga, gb), (ga.aabb(), gb.aabb()))
    }

    /// [`Checker::measure`] with the bodies' bounding boxes already known.
    fn measure_boxed(
        &mut self,
        p: usize,
        t: f64,
        (ga, gb): (&Geometry, &Geometry),
        (box_a, box_b): ((DVec3, DVec3), (DVec3, DVec3)),
    ) -> f64 {
        let (a, b, contact) = self.system.pairs[p];
        let gap = aabb_gap(box_a, box_b);
        let horizon = self.threshold(p).max(0.0) + 2.0 * self.options.resolution_m.max(1e-3);
        if gap > horizon {
            return gap;
        }
        self.queries += 1;
        let Some(d) = signed_distance(ga, gb, horizon) else {
            return horizon;
        };
        let limit = if contact {
            self.max_contact_depth = self.max_contact_depth.max(-d);
            self.options.contact_depth_m
        } else {
            if d < self.min[p] {
                self.min[p] = d;
                self.min_t[p] = t;
            }
            self.options.tolerance_m
        };
        if d < -limit {
            let phase = phase_at(&self.plan.phases, t).to_string();
            let event = self.events[p].get_or_insert_with(|| InterferenceEvent {
                a: self.system.names[a].clone(),
                b: self.system.names[b].clone(),
                depth_m: -d,
                t,
                phase: phase.clone(),
                first_t: t,
            });
            event.first_t = event.first_t.min(t);
            if -d > event.depth_m {
                event.depth_m = -d;
                event.t = t;
                event.phase = phase;
            }
        }
        d
    }

    fn measure_all(&mut self, state: &State, palm: &DPose3) -> Vec<f64> {
        let system = self.system;
        // Every body once: the arm's chain and the hand's fingers are each computed once.
        let arm = system.arm.bodies(&state.arm);
        let mut in_palm = Vec::new();
        system
            .scene
            .place(&state.fingers, DVec3::ZERO, &mut in_palm);
        let geometry: Vec<Geometry> = system
            .bodies
            .iter()
            .map(|&b| match b {
                Body::Arm(k) => {
                    Geometry::Capsule(arm[k].ends_m[0], arm[k].ends_m[1], arm[k].radius_m)
                }
                Body::Hand(part) => match system.scene.parts.iter().position(|&p| p == part) {
                    Some(i) => to_world(&in_palm[i], palm),
                    None => system.geometry(b, state, palm),
                },
                _ => system.geometry(b, state, palm),
            })
            .collect();
        let boxes: Vec<(DVec3, DVec3)> = geometry.iter().map(Geometry::aabb).collect();
        (0..system.pairs.len())
            .map(|p| {
                let (a, b, _) = system.pairs[p];
                self.measure_boxed(
                    p,
                    state.t,
                    (&geometry[a], &geometry[b]),
                    (boxes[a], boxes[b]),
                )
            })
            .collect()
    }

    /// Splits the interval between two states for pair `p` until its lower bound over every
    /// piece stays above the pair's threshold (at most `depth` halvings).
    fn refine(&mut self, p: usize, from: &State, d0: f64, to: &State, d1: f64, depth: u32) {
        let system = self.system;
        let (a, b, _) = system.pairs[p];
        let moved = system.pair_travel(system.bodies[a], system.bodies[b], from, to);
        if 0.5 * (d0 + d1 - moved) >= self.threshold(p) || depth == 0 {
            return;
        }
        self.refinements += 1;
        let middle = from.lerp(to, 0.5);
        let palm = system.arm.forward(&middle.arm);
        let ga = system.geometry(system.bodies[a], &middle, &palm);
        let gb = system.geometry(system.bodies[b], &middle, &palm);
        let dm = self.measure(p, middle.t, &ga, &gb);
        self.refine(p, from, d0, &middle, dm, depth - 1);
        self.refine(p, &middle, dm, to, d1, depth - 1);
    }

    fn report(self) -> CheckReport {
        let system = self.system;
        let mut pairs: Vec<PairClearance> = system
            .pairs
            .iter()
            .enumerate()
            .filter(|(p, pair)| !pair.2 && self.min[*p].is_finite())
            .map(|(p, &(a, b, _))| PairClearance {
                a: system.names[a].clone(),
                b: system.names[b].clone(),
                min_distance_m: self.min[p],
                t: self.min_t[p],
                phase: phase_at(&self.plan.phases, self.min_t[p]).to_string(),
            })
            .collect();
        pairs.sort_by(|x, y| x.min_distance_m.total_cmp(&y.min_distance_m));
        let min_clearance_m = pairs.first().map_or(WATCH_RANGE_M, |c| c.min_distance_m);
        pairs.truncate(self.options.closest_pairs);
        let interference: Vec<InterferenceEvent> = self.events.into_iter().flatten().collect();
        CheckReport {
            clean: interference.is_empty(),
            min_clearance_m,
            pairs,
            interference,
            max_contact_depth_m: self.max_contact_depth,
            options: self.options,
            queries: self.queries,
            refinements: self.refinements,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::super::scene::segment_distance;
    use crate::arm::{bh4_on_puma560, Arm};
    use glamx::DPose3;

    /// What the pair bound rests on: the joints up to an arm body's own move it and every body
    /// after it rigidly, so the distance between two bodies of the arm changes only with the
    /// joints between them.
    #[test]
    fn joints_before_a_body_keep_its_distance_to_the_bodies_after_it() {
        let arm = Arm::puma560().with_mounts(DPose3::IDENTITY, bh4_on_puma560());
        let q = [0.3, 0.5, -1.2, 0.4, 0.8, -0.2];
        let distance = |q: &[f64; 6], a: usize, b: usize| {
            let bodies = arm.bodies(q);
            let (x, y) = (bodies[a].ends_m, bodies[b].ends_m);
            segment_distance(x[0], x[1], y[0], y[1])
        };
        for near in 0..6 {
            for far in near + 1..7 {
                let mut moved = q;
                for (i, x) in moved.iter_mut().enumerate().take(near + 1) {
                    *x += 0.3 + 0.1 * i as f64;
                }
                let (before, after) = (distance(&q, near, far), distance(&moved, near, far));
                assert!(
                    (before - after).abs() < 1e-12,
                    "{near} {far}: {before} {after}"
                );
            }
        }
        // A joint between them does move one against the other: the wrist bend swings the palm
        // about the wrist centre, nearer to or farther from the upper arm.
        let palm_to_upper_arm = |q: &[f64; 6]| {
            let bodies = arm.bodies(q);
            let (x, palm) = (bodies[1].ends_m, bodies[6].ends_m[1]);
            segment_distance(x[0], x[1], palm, palm)
        };
        let mut wrist = q;
        wrist[4] += 0.5;
        assert!((palm_to_upper_arm(&q) - palm_to_upper_arm(&wrist)).abs() > 1e-3);
    }
}
