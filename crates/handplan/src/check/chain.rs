//! Interference of a hand of chain fingers ([`ChainHand`]) with itself, its palm and a ball, on
//! the model's own collision geoms (spheres, capsules, cylinders, boxes; meshes and ellipsoids
//! are not read and are named in [`ChainScene::notes`]).
//!
//! The parts: every colliding primitive geom of the model, each fingertip's semi-ball (a
//! model's sphere that is the semi-ball itself is not counted twice) and the ball. The pairs
//! that must not touch: parts of different fingers; a finger's part and a part of the palm
//! (every body that no finger of the hand moves: the palm, a wrist, a finger left out), except
//! where one body is the other's parent (jointed to it, as MuJoCo leaves such pairs out); any
//! part and the ball, except a semi-ball, whose touching the ball is the contact (only pressing
//! deeper than `contact_depth_m` interferes); and pairs that already overlap at the hand's rest
//! posture (a knuckle housed in the palm: the model's design), named in [`ChainScene::notes`].
//!
//! Between samples the joints move linearly. A point of a part then moves at most
//! `sum_j |dq_j| R_j`, with `R_j` a posture-free bound on its distance from joint `j`'s anchor
//! (the lengths of the fixed offsets and anchors between them, by the triangle inequality), so
//! a pair's distance on an interval is at least `(d_start + d_end - D) / 2`; where that could
//! hide interference or a smaller distance than the one reported (by more than
//! `resolution_m`), the interval is halved, as [`check_plan`](super::check_plan) does.

use glam::DVec3;
use glamx::DPose3;
use parry3d_f64::shape::ConvexPolyhedron;

use super::scene::{placed_shape, signed_distance, Geometry};
use crate::hand::ShapeModel;
use crate::plan::chain::ChainPlan;
use crate::plan::{phase_at, CheckOptions, CheckReport, InterferenceEvent, PairClearance};
use crate::tree::chain_hand::ChainHand;
use crate::tree::GeomShape;

/// How far a model sphere may be from the semi-ball (centre and radius, m) and be it.
const SEMI_BALL_TOLERANCE_M: f64 = 1e-6;

/// Distances beyond this (m) are not computed exactly.
const WATCH_RANGE_M: f64 = 0.01;

/// How often an interval may be halved.
const MAX_DEPTH: usize = 16;

/// Who a part belongs to.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Owner {
    /// The palm and every body no finger of the hand moves.
    Palm,
    /// A finger's link.
    Finger(usize),
    /// A finger's semi-ball.
    Tip(usize),
    /// The ball.
    Ball,
}

#[derive(Debug, Clone)]
struct Part {
    name: String,
    /// `None`: the ball.
    body: Option<usize>,
    body_from_shape: DPose3,
    shape: PartShape,
    owner: Owner,
    /// `(joint, R)`: the joints that move the part and the bound on its points' distance
    /// from each joint's anchor (m).
    levers: Vec<(usize, f64)>,
}

/// A part's shape: a primitive, or a collision mesh's convex hull (in parry's form, shared
/// by every placement) with the largest distance of its vertices from its frame's origin.
#[derive(Debug, Clone)]
enum PartShape {
    Primitive(ShapeModel),
    Hull(std::sync::Arc<ConvexPolyhedron>, f64),
}

impl PartShape {
    fn placed(&self, pose: DPose3) -> Geometry {
        match self {
            PartShape::Primitive(shape) => placed_shape(shape, pose),
            PartShape::Hull(hull, radius) => Geometry::Hull(pose, hull.clone(), *radius),
        }
    }

    fn bounding_radius_m(&self) -> f64 {
        match self {
            PartShape::Primitive(shape) => shape.bounding_radius_m(),
            PartShape::Hull(_, radius) => *radius,
        }
    }
}

/// The parts of a chain hand and a ball, and the pairs that must not touch.
#[derive(Debug, Clone)]
pub struct ChainScene<'a> {
    hand: &'a ChainHand,
    parts: Vec<Part>,
    /// `(a, b, contact)`: contact pairs are a semi-ball and the ball.
    pairs: Vec<(usize, usize, bool)>,
    /// The model's geoms the check does not use, and why.
    pub notes: Vec<String>,
}

/// The worst of one posture.
#[derive(Debug, Clone, PartialEq)]
pub struct PostureClearance {
    /// The smallest distance of a pair that must not touch, other than with the ball (m;
    /// negative: overlap); 0.01 m when every pair is farther.
    pub min_distance_m: f64,
    /// The pair's names.
    pub pair: (String, String),
    /// The same for the pairs of a finger's shape (not its semi-ball) and the ball.
    pub ball_distance_m: f64,
    /// That pair's names.
    pub ball_pair: (String, String),
    /// The deepest a semi-ball presses into the ball (m; 0 when none does).
    pub contact_depth_m: f64,
}

impl<'a> ChainScene<'a> {
    /// The scene of `hand` with a ball of radius `ball_radius_m`.
    pub fn new(hand: &'a ChainHand, ball_radius_m: f64) -> ChainScene<'a> {
        let tree = &hand.tree;
        let mut parts = Vec::new();
        let mut notes = Vec::new();
        let owner_name = |owner: Option<usize>| {
            owner.map_or("palm".to_string(), |f| hand.fingers[f].name.clone())
        };
        let mut counts = vec![0usize; tree.bodies.len()];
        let (mut meshes, mut ellipsoids) = (Vec::new(), Vec::new());
        for geom in tree.geoms.iter().filter(|g| g.collides) {
            let owner = hand.owner[geom.body];
            let shape = match (&geom.shape, geom.shape.primitive()) {
                (_, Some(shape)) => PartShape::Primitive(shape),
                (GeomShape::Hull { points_m, .. }, None) => {
                    let Some(hull) = ConvexPolyhedron::from_convex_hull(points_m) else {
                        meshes.push(format!("`{}`", tree.bodies[geom.body].name));
                        continue;
                    };
                    let radius = points_m.iter().map(|p| p.length()).fold(0.0, f64::max);
                    PartShape::Hull(std::sync::Arc::new(hull), radius)
                }
                (GeomShape::Mesh { .. }, None) => {
                    meshes.push(format!("`{}`", tree.bodies[geom.body].name));
                    continue;
                }
                _ => {
                    ellipsoids.push(format!("`{}`", tree.bodies[geom.body].name));
                    continue;
                }
            };
            if let (Some(f), PartShape::Primitive(ShapeModel::Sphere { radius_m })) =
                (owner, &shape)
            {
                let finger = &hand.fingers[f];
                if geom.body == finger.tip_body
                    && (geom.body_from_geom.translation - finger.tip_point_m).length()
                        < SEMI_BALL_TOLERANCE_M
                    && (radius_m - finger.tip_radius_m).abs() < SEMI_BALL_TOLERANCE_M
                {
                    continue;
                }
            }
            // A hull on a fingertip's body is its pad (the Shadow's distal phalanges): meeting
            // the ball is its contact, checked against the contact depth as the semi-ball is.
            let pad = matches!(shape, PartShape::Hull(..))
                && owner.is_some_and(|f| hand.fingers[f].tip_body == geom.body);
            counts[geom.body] += 1;
            parts.push(Part {
                name: format!(
                    "{}.{}#{}",
                    owner_name(owner),
                    tree.bodies[geom.body].name,
                    counts[geom.body]
                ),
                body: Some(geom.body),
                body_from_shape: geom.body_from_geom,
                shape,
                owner: match owner {
                    Some(f) if pad => Owner::Tip(f),
                    Some(f) => Owner::Finger(f),
                    None => Owner::Palm,
                },
                levers: Vec::new(),
            });
        }
        for (kind, bodies) in [
            ("mesh geoms (their vertices are not read, or flat)", meshes),
            ("ellipsoids", ellipsoids),
        ] {
            if !bodies.is_empty() {
                notes.push(format!(
                    "{} {kind} are not checked: on {}",
                    bodies.len(),
                    bodies.join(", ")
                ));
            }
        }
        for (i, f) in hand.fingers.iter().enumerate() {
            parts.push(Part {
                name: format!("{}.tip", f.name),
                body: Some(f.tip_body),
                body_from_shape: DPose3::from_translation(f.tip_point_m),
                shape: PartShape::Primitive(ShapeModel::Sphere {
                    radius_m: f.tip_radius_m,
                }),
                owner: Owner::Tip(i),
                levers: Vec::new(),
            });
        }
        parts.push(Part {
            name: "object".into(),
            body: None,
            body_from_shape: DPose3::IDENTITY,
            shape: PartShape::Primitive(ShapeModel::Sphere {
                radius_m: ball_radius_m,
            }),
            owner: Owner::Ball,
            levers: Vec::new(),
        });
        for part in &mut parts {
            part.levers = levers(hand, part);
        }
        let finger_of = |o: Owner| match o {
            Owner::Finger(i) | Owner::Tip(i) => Some(i),
            _ => None,
        };
        let adjacent = |a: &Part, b: &Part| match (a.body, b.body) {
            (Some(x), Some(y)) => {
                tree.bodies[x].parent == Some(y) || tree.bodies[y].parent == Some(x)
            }
            _ => false,
        };
        let mut pairs = Vec::new();
        for a in 0..parts.len() {
            for b in a + 1..parts.len() {
                let (pa, pb) = (&parts[a], &parts[b]);
                let (fa, fb) = (finger_of(pa.owner), finger_of(pb.owner));
                let skip = match (pa.owner, pb.owner) {
                    (Owner::Palm, Owner::Palm) => true,
                    (Owner::Ball, _) | (_, Owner::Ball) => false,
                    _ => (fa.is_some() && fa == fb) || adjacent(pa, pb),
                };
                if skip {
                    continue;
                }
                let contact = matches!(
                    (pa.owner, pb.owner),
                    (Owner::Tip(_), Owner::Ball) | (Owner::Ball, Owner::Tip(_))
                );
                pairs.push((a, b, contact));
            }
        }
        let mut scene = ChainScene {
            hand,
            parts,
            pairs,
            notes,
        };
        // Pairs that overlap at the rest posture are the model's design (a knuckle housed in
        // the palm): left out, as a model's contact exclusions would.
        let placed = scene.place(&hand.rest_q, DVec3::splat(1e3));
        let parts = &scene.parts;
        let mut kept = Vec::with_capacity(scene.pairs.len());
        for &(a, b, contact) in &scene.pairs {
            let housed = parts[a].owner != Owner::Ball
                && parts[b].owner != Owner::Ball
                && signed_distance(&placed[a], &placed[b], 0.0).is_some_and(|d| d < 0.0);
            if housed {
                scene.notes.push(format!(
                    "`{}` and `{}` overlap at the rest posture (the model's design): the pair \
                     is not checked",
                    parts[a].name, parts[b].name
                ));
            } else {
                kept.push((a, b, contact));
            }
        }
        scene.pairs = kept;
        scene
    }

    /// Every part placed (palm frame) at posture `q` with the ball centred at `ball_center`.
    fn place(&self, q: &[f64], ball_center: DVec3) -> Vec<Geometry> {
        let poses = self
            .hand
            .body_poses_in_palm(q)
            .unwrap_or_else(|_| vec![DPose3::IDENTITY; self.hand.tree.bodies.len()]);
        self.parts
            .iter()
            .map(|p| {
                let pose = match p.body {
                    Some(b) => poses[b] * p.body_from_shape,
                    None => DPose3::from_translation(ball_center),
                };
                p.shape.placed(pose)
            })
            .collect()
    }

    /// How far (m) a ball centred at `ball_center` is from the palm's parts (every body no
    /// finger of the hand moves, at the rest posture); 1 cm when farther.
    pub fn palm_distance(&self, ball_center: DVec3) -> f64 {
        let placed = self.place(&self.hand.rest_q, ball_center);
        let ball = self.parts.len() - 1;
        self.parts
            .iter()
            .enumerate()
            .filter(|(_, p)| p.owner == Owner::Palm)
            .filter_map(|(k, _)| signed_distance(&placed[k], &placed[ball], WATCH_RANGE_M))
            .fold(WATCH_RANGE_M, f64::min)
    }

    /// The smallest distance of the pairs that must not touch at posture `q` (pairs farther
    /// than 1 cm count as 1 cm), and the deepest contact. With `alone`, just the pairs of that
    /// finger's parts with the palm and the ball (the other fingers may be anywhere).
    pub fn posture(&self, q: &[f64], ball_center: DVec3, alone: Option<usize>) -> PostureClearance {
        let placed = self.place(q, ball_center);
        let mut out = PostureClearance {
            min_distance_m: WATCH_RANGE_M,
            pair: (String::new(), String::new()),
            ball_distance_m: WATCH_RANGE_M,
            ball_pair: (String::new(), String::new()),
            contact_depth_m: 0.0,
        };
        let of_finger =
            |p: &Part, f: usize| matches!(p.owner, Owner::Finger(i) | Owner::Tip(i) if i == f);
        for &(a, b, contact) in &self.pairs {
            if let Some(f) = alone {
                let (pa, pb) = (&self.parts[a], &self.parts[b]);
                let other = |p: &Part| matches!(p.owner, Owner::Palm | Owner::Ball);
                if !((of_finger(pa, f) && other(pb)) || (of_finger(pb, f) && other(pa))) {
                    continue;
                }
            }
            let Some(d) = signed_distance(&placed[a], &placed[b], WATCH_RANGE_M) else {
                continue;
            };
            let ball = self.parts[a].owner == Owner::Ball || self.parts[b].owner == Owner::Ball;
            if contact {
                out.contact_depth_m = out.contact_depth_m.max(-d);
            } else if ball {
                if d < out.ball_distance_m {
                    out.ball_distance_m = d;
                    out.ball_pair = (self.parts[a].name.clone(), self.parts[b].name.clone());
                }
            } else if d < out.min_distance_m {
                out.min_distance_m = d;
                out.pair = (self.parts[a].name.clone(), self.parts[b].name.clone());
            }
        }
        out
    }
}

/// The part's levers: for each joint that moves it (below the palm), a bound on the distance
/// of its points from the joint's anchor.
fn levers(hand: &ChainHand, part: &Part) -> Vec<(usize, f64)> {
    let Some(body) = part.body else {
        return Vec::new();
    };
    let tree = &hand.tree;
    let radius = part.body_from_shape.translation.length() + part.shape.bounding_radius_m();
    // The bodies from just below the palm down to the part's.
    let mut path = Vec::new();
    let mut current = Some(body);
    while let Some(b) = current {
        if b == hand.palm_body {
            break;
        }
        path.push(b);
        current = tree.bodies[b].parent;
    }
    if current.is_none() {
        // Not below the palm: the palm's, still.
        return Vec::new();
    }
    path.reverse();
    let mut out = Vec::new();
    for (k, &b) in path.iter().enumerate() {
        for (n, &j) in tree.bodies[b].joints.iter().enumerate() {
            // From joint j's anchor to a point of the part: the rest of its body's joints,
            // then every body below with its offset and joints.
            let mut bound = radius + tree.joints[j].anchor_m.length();
            for &later in &tree.bodies[b].joints[n + 1..] {
                bound += 2.0 * tree.joints[later].anchor_m.length();
            }
            for &below in &path[k + 1..] {
                bound += tree.bodies[below].parent_from_body.translation.length();
                for &jj in &tree.bodies[below].joints {
                    bound += 2.0 * tree.joints[jj].anchor_m.length();
                }
            }
            out.push((j, bound));
        }
    }
    out
}

#[derive(Debug, Clone)]
struct PairState {
    min: f64,
    t: f64,
    interference: Option<InterferenceEvent>,
}

/// Interference along a whole chain plan: the closest pairs, every interfering pair, the
/// deepest contact, sound between samples to `options.resolution_m`.
pub fn check_chain_plan(plan: &ChainPlan, hand: &ChainHand, options: &CheckOptions) -> CheckReport {
    let scene = ChainScene::new(hand, plan.ball.radius_m);
    let centre = DVec3::from_array(plan.ball.center_m);
    let mut states: Vec<PairState> = scene
        .pairs
        .iter()
        .map(|_| PairState {
            min: f64::INFINITY,
            t: 0.0,
            interference: None,
        })
        .collect();
    let (mut queries, mut refinements, mut max_contact) = (0usize, 0usize, 0.0f64);
    let mut measure = |q: &[f64], t: f64, which: &[usize], states: &mut [PairState]| {
        let placed = scene.place(q, centre);
        let mut d = vec![f64::INFINITY; scene.pairs.len()];
        for &p in which {
            let (a, b, contact) = scene.pairs[p];
            queries += 1;
            let Some(dist) = signed_distance(&placed[a], &placed[b], WATCH_RANGE_M) else {
                continue;
            };
            d[p] = dist;
            let state = &mut states[p];
            let limit = if contact {
                max_contact = max_contact.max(-dist);
                -options.contact_depth_m
            } else {
                if dist < state.min {
                    state.min = dist;
                    state.t = t;
                }
                -options.tolerance_m
            };
            if dist < limit {
                let depth = -dist;
                let phase = phase_at(&plan.phases, t).to_string();
                match &mut state.interference {
                    Some(e) => {
                        e.first_t = e.first_t.min(t);
                        if depth > e.depth_m {
                            (e.depth_m, e.t, e.phase) = (depth, t, phase);
                        }
                    }
                    None => {
                        state.interference = Some(InterferenceEvent {
                            a: scene.parts[a].name.clone(),
                            b: scene.parts[b].name.clone(),
                            depth_m: depth,
                            t,
                            phase,
                            first_t: t,
                        })
                    }
                }
            }
        }
        d
    };
    let all: Vec<usize> = (0..scene.pairs.len()).collect();
    let Some(first) = plan.samples.first() else {
        return report(&scene, plan, states, options, 0, 0, 0.0);
    };
    let mut previous = (
        first.t,
        first.q_rad.clone(),
        measure(&first.q_rad, first.t, &all, &mut states),
    );
    for sample in &plan.samples[1..] {
        let end = measure(&sample.q_rad, sample.t, &all, &mut states);
        // Halve the intervals where a pair could come closer between the ends than reported.
        let mut stack = vec![(
            previous.0,
            previous.1.clone(),
            previous.2.clone(),
            sample.t,
            sample.q_rad.clone(),
            end.clone(),
            all.clone(),
            0usize,
        )];
        while let Some((t0, q0, d0, t1, q1, d1, which, depth)) = stack.pop() {
            let travel: Vec<f64> = scene
                .parts
                .iter()
                .map(|p| {
                    p.levers
                        .iter()
                        .map(|&(j, r)| (q1[j] - q0[j]).abs() * r)
                        .sum()
                })
                .collect();
            let needs: Vec<usize> = which
                .iter()
                .copied()
                .filter(|&p| {
                    let (a, b, contact) = scene.pairs[p];
                    let reach = travel[a] + travel[b];
                    let (e0, e1) = (d0[p].min(WATCH_RANGE_M), d1[p].min(WATCH_RANGE_M));
                    let bound = (e0 + e1 - reach) / 2.0;
                    let floor = if contact {
                        -options.contact_depth_m
                    } else {
                        states[p].min.min(0.0)
                    };
                    reach > options.resolution_m && bound < floor - options.resolution_m
                })
                .collect();
            if needs.is_empty() || depth >= MAX_DEPTH {
                continue;
            }
            refinements += 1;
            let tm = 0.5 * (t0 + t1);
            let qm: Vec<f64> = q0.iter().zip(&q1).map(|(a, b)| 0.5 * (a + b)).collect();
            let dm = measure(&qm, tm, &needs, &mut states);
            stack.push((
                t0,
                q0,
                d0,
                tm,
                qm.clone(),
                dm.clone(),
                needs.clone(),
                depth + 1,
            ));
            stack.push((tm, qm, dm, t1, q1, d1, needs, depth + 1));
        }
        previous = (sample.t, sample.q_rad.clone(), end);
    }
    report(
        &scene,
        plan,
        states,
        options,
        queries,
        refinements,
        max_contact,
    )
}

fn report(
    scene: &ChainScene<'_>,
    plan: &ChainPlan,
    states: Vec<PairState>,
    options: &CheckOptions,
    queries: usize,
    refinements: usize,
    max_contact: f64,
) -> CheckReport {
    let mut pairs: Vec<PairClearance> = scene
        .pairs
        .iter()
        .zip(&states)
        .filter(|(p, s)| !p.2 && s.min.is_finite())
        .map(|(&(a, b, _), s)| PairClearance {
            a: scene.parts[a].name.clone(),
            b: scene.parts[b].name.clone(),
            min_distance_m: s.min,
            t: s.t,
            phase: phase_at(&plan.phases, s.t).to_string(),
        })
        .collect();
    pairs.sort_by(|x, y| x.min_distance_m.total_cmp(&y.min_distance_m));
    let min_clearance = pairs.first().map_or(WATCH_RANGE_M, |p| p.min_distance_m);
    pairs.truncate(options.closest_pairs);
    let interference: Vec<InterferenceEvent> =
        states.into_iter().filter_map(|s| s.interference).collect();
    CheckReport {
        clean: interference.is_empty(),
        min_clearance_m: min_clearance,
        pairs,
        interference,
        max_contact_depth_m: max_contact,
        options: *options,
        queries,
        refinements,
    }
}

#[cfg(test)]
mod tests {
    use proptest::prelude::*;

    use super::*;
    use crate::plan::chain::{ChainBall, ChainGraspReport, ChainSample, CHAIN_PLAN_FORMAT};
    use crate::tree::mjcf::from_mjcf_str;
    use crate::tree::paper_finger::TreeFingerSpec;

    /// Two fingers of boxes and capsules that can swing into each other and into a ball between
    /// them, on a palm box.
    const HAND: &str = r#"<mujoco><compiler angle="radian"/><worldbody>
      <body name="palm"><geom type="box" size="0.05 0.03 0.005" pos="0 0 -0.005"/>
        <body name="a1" pos="-0.03 0 0"><joint name="a1" axis="0 1 0" range="-1.2 1.2"/>
          <geom type="capsule" size="0.008 0.02" pos="0 0 0.025"/>
          <body name="a2" pos="0 0 0.05"><joint name="a2" axis="1 0 0" range="-1 1"/>
            <geom type="box" size="0.007 0.009 0.015" pos="0 0 0.015"/>
            <body name="atip" pos="0 0 0.035"/></body></body>
        <body name="b1" pos="0.03 0 0"><joint name="b1" axis="0 1 0" range="-1.2 1.2"/>
          <geom type="cylinder" size="0.008 0.02" pos="0 0 0.025"/>
          <body name="b2" pos="0 0 0.05"><joint name="b2" axis="0 1 0" range="-1.5 1.5"/>
            <geom type="capsule" size="0.007 0.015" pos="0 0 0.015"/>
            <body name="btip" pos="0 0 0.035"/></body></body>
      </body></worldbody></mujoco>"#;

    /// Finger `n` of the two: its tip an 8 mm semi-ball at the tip body's origin.
    fn spec(n: &str) -> TreeFingerSpec {
        TreeFingerSpec {
            name: n.into(),
            tip_body: format!("{n}tip"),
            tip_point_m: DVec3::ZERO,
            tip_radius_m: 0.008,
            coupling: None,
            link_radii_m: [0.0; 3],
        }
    }

    fn hand() -> ChainHand {
        let tree = from_mjcf_str(HAND, "two.xml").unwrap();
        ChainHand::new(tree, "two", "palm", &[spec("a"), spec("b")]).unwrap()
    }

    fn plan(hand: &ChainHand, q0: Vec<f64>, q1: Vec<f64>) -> ChainPlan {
        let sample = |t: f64, q: Vec<f64>| ChainSample {
            t,
            tips_m: (0..2)
                .map(|f| hand.tip_in_palm(f, &q).unwrap().to_array())
                .collect(),
            q_rad: q,
        };
        ChainPlan {
            format: CHAIN_PLAN_FORMAT.into(),
            hand: "two".into(),
            palm_body: "palm".into(),
            model_mjcf: String::new(),
            palm_normal: [0.0, 0.0, 1.0],
            joint_names: hand.tree.joints.iter().map(|j| j.name.clone()).collect(),
            fingers: Vec::new(),
            ball: ChainBall {
                center_m: [0.0, 0.0, 0.07],
                radius_m: 0.015,
                mass_kg: 0.1,
                friction: 1.0,
            },
            phases: Vec::new(),
            samples: vec![sample(0.0, q0), sample(0.01, q1)],
            grasp: ChainGraspReport {
                force_closure: false,
                epsilon_l1: 0.0,
                holding_alpha: 0.0,
                grip_n: 0.0,
                grip_shares: Vec::new(),
                reachable: Vec::new(),
                notes: Vec::new(),
            },
            checks: None,
            turn: None,
        }
    }

    /// `HAND` with the box of `a2` given as a mesh of its eight corners (inline, as handplan
    /// writes hulls), and `atip` carrying a pad: a hull reaching `pad_m` past the semi-ball's
    /// surface along the tip body's z.
    fn meshed_hand(pad_m: f64) -> ChainHand {
        let corners: Vec<String> = (0..8)
            .map(|k| {
                let sign = |bit: usize| if k >> bit & 1 == 1 { 1.0 } else { -1.0 };
                format!(
                    "{} {} {}",
                    0.007 * sign(0),
                    0.009 * sign(1),
                    0.015 * sign(2)
                )
            })
            .collect();
        let reach = 0.008 + pad_m;
        let pad = format!("-0.003 -0.003 0 0.003 -0.003 0 0 0.003 0 0 0 {reach}");
        let xml = HAND
            .replace(
                "<compiler angle=\"radian\"/>",
                &format!(
                    "<compiler angle=\"radian\"/><asset><mesh name=\"block\" vertex=\"{}\"/>\
                     <mesh name=\"pad\" vertex=\"{pad}\"/></asset>",
                    corners.join(" ")
                ),
            )
            .replace(
                "<geom type=\"box\" size=\"0.007 0.009 0.015\" pos=\"0 0 0.015\"/>",
                "<geom type=\"mesh\" mesh=\"block\" pos=\"0 0 0.015\"/>",
            )
            .replace(
                "<body name=\"atip\" pos=\"0 0 0.035\"/>",
                "<body name=\"atip\" pos=\"0 0 0.035\"><geom type=\"mesh\" mesh=\"pad\"/></body>",
            );
        let tree = from_mjcf_str(&xml, "meshed.xml").unwrap();
        assert!(matches!(
            tree.geoms
                .iter()
                .find(|g| g.body == tree.body("a2").unwrap())
                .unwrap()
                .shape,
            GeomShape::Hull { .. }
        ));
        ChainHand::new(tree, "two", "palm", &[spec("a"), spec("b")]).unwrap()
    }

    /// A box given as its corners' hull is checked as the box is: the same clearances, pair by
    /// pair, over random postures.
    #[test]
    fn a_hull_is_checked_as_the_primitive_it_is() {
        let (plain, meshed) = (hand(), meshed_hand(-0.004));
        let (a, b) = (
            ChainScene::new(&plain, 0.015),
            ChainScene::new(&meshed, 0.015),
        );
        let centre = DVec3::new(0.0, 0.0, 0.07);
        let mut seed = 7u64;
        let mut next = || {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            (seed >> 11) as f64 / (1u64 << 53) as f64
        };
        let mut close = 0;
        for _ in 0..300 {
            let q: Vec<f64> = (0..4).map(|_| 2.4 * next() - 1.2).collect();
            let (p, m) = (a.posture(&q, centre, None), b.posture(&q, centre, None));
            assert!(
                (p.min_distance_m - m.min_distance_m).abs() < 1e-7
                    && (p.ball_distance_m - m.ball_distance_m).abs() < 1e-7,
                "{q:?}: box {p:?}, hull {m:?}"
            );
            close += usize::from(p.min_distance_m < 0.005);
        }
        assert!(
            close > 10,
            "the postures must bring the parts near: {close}"
        );
    }

    /// A pad hull on a fingertip's body meets the ball as its contact: its depth counts as
    /// the semi-ball's, so a pad reaching past the semi-ball sinks in where the semi-ball only
    /// touches.
    #[test]
    fn a_pad_past_the_semi_ball_is_its_contact_depth() {
        for (pad, wanted) in [(0.001, 0.001), (-0.001, 0.0)] {
            let hand = meshed_hand(pad);
            let scene = ChainScene::new(&hand, 0.015);
            let q = vec![0.0; 4];
            let tip = hand.tip_in_palm(0, &q).unwrap();
            // The ball touching the semi-ball along the tip body's z (the palm's z here).
            let centre = tip + DVec3::Z * (0.015 + 0.008);
            let c = scene.posture(&q, centre, None);
            assert!(
                (c.contact_depth_m - wanted).abs() < 1e-6,
                "pad {pad}: {c:?}"
            );
            assert!(
                c.ball_distance_m > 0.0,
                "a pad is not a link in the ball: {c:?}"
            );
        }
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(64))]

        /// Between two samples the check reports the closest approach of the continuous motion
        /// to its resolution (where it comes no deeper than 2 mm), and sees any interference
        /// the motion has: against 400 postures along the interval.
        #[test]
        fn the_check_is_sound_between_samples(
            a in prop::array::uniform4(-1.0f64..1.0),
            b in prop::array::uniform4(-1.0f64..1.0),
        ) {
            let hand = hand();
            let plan = plan(&hand, a.to_vec(), b.to_vec());
            let options = CheckOptions::default();
            let report = check_chain_plan(&plan, &hand, &options);
            let scene = ChainScene::new(&hand, plan.ball.radius_m);
            let centre = DVec3::from_array(plan.ball.center_m);
            let mut truth = f64::INFINITY;
            for k in 0..=400 {
                let s = k as f64 / 400.0;
                let q: Vec<f64> = a.iter().zip(&b).map(|(x, y)| x + (y - x) * s).collect();
                let c = scene.posture(&q, centre, None);
                truth = truth.min(c.min_distance_m).min(c.ball_distance_m);
            }
            // Depths of deep overlaps are parry's EPA's, which is not continuous there (a
            // capsule's core across a cylinder's axis reads 16 mm, then 0, then 16 mm again,
            // 2.5 mrad apart): the closest approach is held to the resolution where the motion
            // stays within 2 mm of touching; any overlap must be seen either way.
            if truth < WATCH_RANGE_M - options.resolution_m && truth > -0.002 {
                prop_assert!(report.min_clearance_m <= truth + options.resolution_m,
                    "reported {} but the motion comes to {}", report.min_clearance_m, truth);
                // Each reported distance is measured at some instant; 400 postures miss the
                // motion's minimum by at most what two parts travel between two of them (no
                // point of this hand is 0.12 m from a joint).
                let spacing: f64 = a.iter().zip(&b).map(|(x, y)| (y - x).abs()).sum::<f64>()
                    * 0.12 * 2.0 / 400.0;
                prop_assert!(report.min_clearance_m >= truth - spacing - 1e-9,
                    "reported {} below the truth {}", report.min_clearance_m, truth);
            }
            if truth < -options.resolution_m {
                prop_assert!(!report.clean, "the motion interferes by {}", -truth);
            }
        }
    }
}
