//! Interference among fingers, palm and object along a whole plan (the paper's virtual
//! prototype), with parry3d's shapes and queries.
//!
//! Every link is a capsule (its radius from the hand file), or, where the hand has them, the
//! model's shapes fixed in it ([`crate::hand::LinkShape`]: spheres, capsules, cylinders, boxes);
//! every semi-ball a sphere, the palm a box, the object its shape at its pose. The pairs that must not touch: bodies of different
//! fingers, any finger body and the palm, any finger body and the object, and the palm and the
//! object. A grasping finger's semi-ball and the object are the expected contact from the start of
//! `grasp` to the end of the release in `return`: there they may touch, and only a penetration
//! deeper than `contact_depth_m` is interference. A model's shapes on a finger's links are not
//! contacts: the semi-ball stands for the fingertip (an MJCF hand file puts it over the model's
//! fingertip pad), and any other shape of the finger in the object is interference.
//!
//! Between samples the joints move linearly (as a position controller at the plan's rate does)
//! and the object's pose is interpolated rigidly. No point of a finger then moves farther than
//! `sum_j |d theta_j| R_j` (`R_j`: the farthest any of its surface points is from joint `j`'s
//! axis), so the distance of two bodies on an interval is at least `(d_start + d_end - D) / 2` with
//! `D` the sum of both bodies' bounds. Where that bound could hide a smaller distance than the one
//! reported (by more than `resolution_m`), the interval is split and checked at its middle, until
//! it cannot: the reported minima are true to `resolution_m` over the continuous motion.

use glam::DVec3;

use crate::hand::Hand;
use crate::object::Object;
pub use crate::plan::report::{CheckOptions, CheckReport, InterferenceEvent, PairClearance};
use crate::plan::{phase_at, Plan, Sample};
use crate::trajectory::lerp4;

pub mod chain;
mod scene;
mod world;

pub use scene::segment_box_distance;
use scene::{aabb_gap, signed_distance, Geometry, Part, Scene};
pub use world::check_arm_world;

/// The body pairs that must not touch, with whether the pair is an expected contact.
fn pairs(scene: &Scene<'_>, grasping: &[bool]) -> Vec<(usize, usize, bool)> {
    let finger_of = |p: Part| match p {
        Part::Link(i, _) | Part::Tip(i) | Part::Shape(i, _) => Some(i),
        _ => None,
    };
    let mut out = Vec::new();
    for a in 0..scene.parts.len() {
        for b in a + 1..scene.parts.len() {
            let (pa, pb) = (scene.parts[a], scene.parts[b]);
            let (fa, fb) = (finger_of(pa), finger_of(pb));
            // Links of one finger are jointed to each other, and its knuckle (link 1) to the
            // palm.
            if fa.is_some() && fa == fb {
                continue;
            }
            let knuckle = |p: Part| match p {
                Part::Shape(i, n) => scene.hand.fingers[i].link_shapes[n].link == 1,
                _ => false,
            };
            if (knuckle(pa) && pb == Part::Palm) || (knuckle(pb) && pa == Part::Palm) {
                continue;
            }
            let contact = match (pa, pb) {
                (Part::Tip(i), Part::Object) => grasping.get(i).copied().unwrap_or(false),
                _ => false,
            };
            out.push((a, b, contact));
        }
    }
    out
}

/// The deepest interference of one posture of the hand (every finger's joints) with the object
/// centred at `object_centre`: what the re-planner checks at the key states before it samples a
/// whole motion. `touching` says whether the grasping fingers' tips are meant to be on the object.
pub fn check_posture(
    hand: &Hand,
    object: &Object,
    object_centre: DVec3,
    joints: &[[f64; 4]],
    grasping: &[bool],
    touching: bool,
    options: &CheckOptions,
) -> Option<InterferenceEvent> {
    let scene = Scene::new(hand, object);
    let mut geometry = Vec::new();
    scene.place(joints, object_centre, &mut geometry);
    let mut worst: Option<InterferenceEvent> = None;
    for (a, b, contact) in pairs(&scene, grasping) {
        let Some(d) = signed_distance(&geometry[a], &geometry[b], options.resolution_m) else {
            continue;
        };
        let limit = if contact && touching {
            options.contact_depth_m
        } else {
            options.tolerance_m
        };
        if d < -limit && worst.as_ref().is_none_or(|w| -d > w.depth_m) {
            worst = Some(InterferenceEvent {
                a: scene.names[a].clone(),
                b: scene.names[b].clone(),
                depth_m: -d,
                t: 0.0,
                phase: String::new(),
                first_t: 0.0,
            });
        }
    }
    worst
}

/// Pairs are followed exactly while they are within this distance (m); farther pairs are culled
/// by their bounding boxes and reported, if at all, by that lower bound.
pub const WATCH_RANGE_M: f64 = 0.01;

struct PairState {
    /// The smallest exact distance seen (m).
    min: f64,
    t: f64,
    /// The smallest lower bound seen, for pairs that never came within the watch range.
    min_bound: f64,
    interference: Option<InterferenceEvent>,
}

/// One instant of the motion: joints, object centre, and the value of every pair (an exact
/// signed distance, or a lower bound for culled pairs).
#[derive(Clone)]
struct Instant {
    t: f64,
    joints: Vec<[f64; 4]>,
    centre: DVec3,
    values: Vec<f64>,
}

struct Checker<'a> {
    scene: Scene<'a>,
    pairs: Vec<(usize, usize, bool)>,
    /// Per pair, the finger whose tip-object contact it is (`None`: the pair must not touch).
    contact_finger: Vec<Option<usize>>,
    options: CheckOptions,
    plan: &'a Plan,
    states: Vec<PairState>,
    geometry: Vec<Geometry>,
    queries: usize,
    refinements: usize,
    max_contact_depth: f64,
}

impl Checker<'_> {
    fn in_contact(&self, pair: usize, t: f64) -> bool {
        self.contact_finger[pair].is_some_and(|i| self.plan.may_touch(i, t, 1e-12))
    }

    /// Measures pair `p` between two placed bodies at time `t`: an exact signed distance near the
    /// pair's minimum (or near contact), a lower bound otherwise. Records minima and interference.
    fn record(&mut self, p: usize, t: f64, ga: &Geometry, gb: &Geometry) -> f64 {
        let (a, b, _) = self.pairs[p];
        let contact = self.in_contact(p, t);
        let gap = aabb_gap(ga.aabb(), gb.aabb());
        // Only distances near this pair's minimum (or near contact) need to be exact.
        let watch = if contact {
            0.0
        } else {
            self.states[p].min.min(WATCH_RANGE_M)
        };
        let horizon = watch + 2.0 * self.options.resolution_m.max(1e-3);
        if gap > horizon {
            let state = &mut self.states[p];
            state.min_bound = state.min_bound.min(gap);
            return gap;
        }
        self.queries += 1;
        let Some(d) = signed_distance(ga, gb, horizon) else {
            return horizon;
        };
        let depth_limit = if contact {
            self.max_contact_depth = self.max_contact_depth.max(-d);
            self.options.contact_depth_m
        } else {
            let state = &mut self.states[p];
            if d < state.min {
                state.min = d;
                state.t = t;
            }
            self.options.tolerance_m
        };
        if d < -depth_limit {
            let names = (self.scene.names[a].clone(), self.scene.names[b].clone());
            note_interference(&mut self.states[p], names, -d, t, self.plan);
        }
        d
    }

    /// The distance below which pair `p` must be measured exactly: its reported minimum (or the
    /// contact depth) less the resolution.
    fn threshold(&self, p: usize, t0: f64, t1: f64) -> f64 {
        let floor = if self.in_contact(p, t0) || self.in_contact(p, t1) {
            -self.options.contact_depth_m
        } else {
            self.states[p].min.min(WATCH_RANGE_M)
        };
        floor - self.options.resolution_m
    }

    /// Advances every pair to the next instant (conservative advancement): a pair whose lower
    /// bound over the interval, from the previous instant's value less both bodies' travel or from
    /// the bounding boxes, stays above its threshold is not measured; the others are measured
    /// exactly and, where the interval bound still falls short, the interval is bisected.
    fn step(
        &mut self,
        previous: Option<&Instant>,
        t: f64,
        joints: Vec<[f64; 4]>,
        centre: DVec3,
    ) -> Instant {
        let mut geometry = std::mem::take(&mut self.geometry);
        self.scene.place(&joints, centre, &mut geometry);
        let travel: Vec<f64> = match previous {
            None => vec![f64::INFINITY; self.scene.parts.len()],
            Some(before) => {
                let shift = (centre - before.centre).length();
                self.scene
                    .parts
                    .iter()
                    .map(|&part| self.scene.travel(part, &before.joints, &joints, shift))
                    .collect()
            }
        };
        // Each body's box once per instant, not once per pair it is in.
        let boxes: Vec<(DVec3, DVec3)> = geometry.iter().map(Geometry::aabb).collect();
        let mut values = vec![0.0; self.pairs.len()];
        let mut to_refine = Vec::new();
        for (p, value) in values.iter_mut().enumerate() {
            let (a, b, _) = self.pairs[p];
            let moved = travel[a] + travel[b];
            let before = previous.map_or(f64::NEG_INFINITY, |i| i.values[p]);
            let t0 = previous.map_or(t, |i| i.t);
            let threshold = self.threshold(p, t0, t);
            let interval_bound = |now: f64| match previous {
                None => now,
                Some(_) => 0.5 * (before + now - moved),
            };
            let gap = aabb_gap(boxes[a], boxes[b]);
            let cheap = gap.max(before - moved);
            if interval_bound(cheap) >= threshold {
                *value = cheap;
                let state = &mut self.states[p];
                state.min_bound = state.min_bound.min(cheap);
                continue;
            }
            let exact = self.record(p, t, &geometry[a], &geometry[b]);
            *value = exact;
            if previous.is_some() && interval_bound(exact) < threshold {
                to_refine.push(p);
            }
        }
        self.geometry = geometry;
        let current = Instant {
            t,
            joints,
            centre,
            values,
        };
        if let Some(before) = previous {
            for p in to_refine {
                // Ten halvings shrink any travel a thousandfold.
                self.refine_pair(p, before.point(p), current.point(p), 10);
            }
        }
        current
    }

    /// Whether pair `p` is certified between two states of the motion (time, joints, object
    /// centre, the pair's value): it cannot come closer inside than its reported minimum (or the
    /// contact depth) by more than the resolution.
    fn certified(&self, p: usize, from: &PairPoint, to: &PairPoint) -> bool {
        let (a, b, _) = self.pairs[p];
        let shift = (to.centre - from.centre).length();
        let travel = self
            .scene
            .travel(self.scene.parts[a], &from.joints, &to.joints, shift)
            + self
                .scene
                .travel(self.scene.parts[b], &from.joints, &to.joints, shift);
        0.5 * (from.value + to.value - travel) >= self.threshold(p, from.t, to.t)
    }

    /// Bisects the interval for pair `p` until every piece is certified (at most `depth` times).
    fn refine_pair(&mut self, p: usize, from: PairPoint, to: PairPoint, depth: u32) {
        if depth == 0 || self.certified(p, &from, &to) {
            return;
        }
        self.refinements += 1;
        let joints: Vec<[f64; 4]> = from
            .joints
            .iter()
            .zip(&to.joints)
            .map(|(x, y)| lerp4(x, y, 0.5))
            .collect();
        let centre = from.centre.lerp(to.centre, 0.5);
        let t = 0.5 * (from.t + to.t);
        let (a, b, _) = self.pairs[p];
        let ga = self.scene.body(self.scene.parts[a], &joints, centre);
        let gb = self.scene.body(self.scene.parts[b], &joints, centre);
        let value = self.record(p, t, &ga, &gb);
        let middle = PairPoint {
            t,
            joints,
            centre,
            value,
        };
        self.refine_pair(p, from, middle.clone(), depth - 1);
        self.refine_pair(p, middle, to, depth - 1);
    }
}

/// One pair's state at one instant of the motion.
#[derive(Clone)]
struct PairPoint {
    t: f64,
    joints: Vec<[f64; 4]>,
    centre: DVec3,
    value: f64,
}

impl Instant {
    fn point(&self, pair: usize) -> PairPoint {
        PairPoint {
            t: self.t,
            joints: self.joints.clone(),
            centre: self.centre,
            value: self.values[pair],
        }
    }
}

/// Checks a plan for interference along its whole motion: the hand and the object in the palm
/// frame; when the hand is on an arm (`plan.arm`), also the arm, the hand, the object and the
/// world's boxes in the world frame ([`check_arm_world`]).
///
/// ```
/// use handplan::{check::{check_plan, CheckOptions}, planner::plan, task::Task, Hand};
/// let hand = Hand::bh4();
/// let plan = plan(&Task::ball(), &hand).unwrap();
/// let report = check_plan(&plan, &hand, &CheckOptions::default());
/// assert!(report.clean && report.min_clearance_m > 0.0);
/// ```
pub fn check_plan(plan: &Plan, hand: &Hand, options: &CheckOptions) -> CheckReport {
    let mut report = check_hand(plan, hand, options);
    // A plan read back was validated, its arm model with it; one that is not is the caller's.
    if let Some(arm) = plan
        .arm
        .as_ref()
        .and_then(|a| crate::arm::Arm::from_model(&a.model, "the plan's arm").ok())
    {
        report.merge(check_arm_world(plan, hand, &arm, options));
    }
    report
}

/// The hand and the object in the palm frame.
fn check_hand(plan: &Plan, hand: &Hand, options: &CheckOptions) -> CheckReport {
    let scene = Scene::new(hand, &plan.object);
    // A finger with any contact span is one whose tip may meet the object; when, the spans say.
    let grasping: Vec<bool> = (0..hand.fingers.len())
        .map(|i| plan.contact_spans.get(i).is_some_and(|s| !s.is_empty()))
        .collect();
    let pairs = pairs(&scene, &grasping);
    let contact_finger = pairs
        .iter()
        .map(
            |&(a, b, contact)| match (contact, scene.parts[a], scene.parts[b]) {
                (true, Part::Tip(i), _) | (true, _, Part::Tip(i)) => Some(i),
                _ => None,
            },
        )
        .collect();
    let states = pairs
        .iter()
        .map(|_| PairState {
            min: f64::INFINITY,
            t: 0.0,
            min_bound: f64::INFINITY,
            interference: None,
        })
        .collect();
    let mut checker = Checker {
        scene,
        contact_finger,
        pairs,
        options: *options,
        plan,
        states,
        geometry: Vec::new(),
        queries: 0,
        refinements: 0,
        max_contact_depth: 0.0,
    };
    let centre = |s: &Sample| {
        DVec3::new(
            s.object_pose[0][3],
            s.object_pose[1][3],
            s.object_pose[2][3],
        )
    };
    let mut previous: Option<Instant> = None;
    for sample in &plan.samples {
        let joints = sample.fingers.iter().map(|f| f.joints_rad).collect();
        let current = checker.step(previous.as_ref(), sample.t, joints, centre(sample));
        previous = Some(current);
    }
    report(checker)
}

fn report(checker: Checker<'_>) -> CheckReport {
    let Checker {
        scene,
        pairs,
        options,
        plan,
        states,
        queries,
        refinements,
        max_contact_depth,
        ..
    } = checker;
    let mut clearances: Vec<PairClearance> = pairs
        .iter()
        .zip(&states)
        .filter(|(_, s)| s.min.is_finite())
        .map(|(&(a, b, _), s)| PairClearance {
            a: scene.names[a].clone(),
            b: scene.names[b].clone(),
            min_distance_m: s.min,
            t: s.t,
            phase: phase_at(&plan.phases, s.t).to_string(),
        })
        .collect();
    clearances.sort_by(|x, y| x.min_distance_m.total_cmp(&y.min_distance_m));
    // Pairs that never came within the watch range are at least their smallest bound apart.
    let min_clearance = clearances.first().map_or_else(
        || {
            states
                .iter()
                .zip(&pairs)
                .filter(|(_, p)| !p.2)
                .map(|(s, _)| s.min_bound)
                .fold(WATCH_RANGE_M, f64::min)
        },
        |c| c.min_distance_m,
    );
    clearances.truncate(options.closest_pairs);
    let interference: Vec<InterferenceEvent> =
        states.into_iter().filter_map(|s| s.interference).collect();
    CheckReport {
        clean: interference.is_empty(),
        min_clearance_m: min_clearance,
        pairs: clearances,
        interference,
        max_contact_depth_m: max_contact_depth,
        options,
        queries,
        refinements,
    }
}

fn note_interference(
    state: &mut PairState,
    (a, b): (String, String),
    depth: f64,
    t: f64,
    plan: &Plan,
) {
    match &mut state.interference {
        Some(event) => {
            // Refinement visits an interval after its end sample: keep the earliest start.
            event.first_t = event.first_t.min(t);
            if depth > event.depth_m {
                event.depth_m = depth;
                event.t = t;
                event.phase = phase_at(&plan.phases, t).to_string();
            }
        }
        None => {
            state.interference = Some(InterferenceEvent {
                a,
                b,
                depth_m: depth,
                t,
                phase: phase_at(&plan.phases, t).to_string(),
                first_t: t,
            });
        }
    }
}

#[cfg(test)]
mod tests;
