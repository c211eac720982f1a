//! Numerical position IK of a point on a body of a kinematic tree: a fingertip put on a target
//! by the joints of its chain, for fingers that are not the paper's (which has its exact
//! solver).
//!
//! Levenberg-Marquardt on the position error with the joints clamped to their ranges after
//! every step: `(J^T J + lambda I) dq = J^T e`, `lambda` shrunk after a step that helps and grown
//! after one that does not. It starts from the given posture and, where that fails, from the
//! middle of the ranges, then from seeded postures spread over them (multi-start), and returns
//! the first solution it finds; a start that crawls (three steps in a row that do not halve the
//! error) gives way to the next. With more joints than the three the point needs, the damped steps move the joints as
//! little as they can from where they start: the redundancy is resolved by staying near the
//! start (the range centre when no start is given).
//!
//! The chain is the joints between a root body (a finger's palm, [`TreeIkOptions::root_body`];
//! the world when none) and the point's body: joints above the root (a wrist) stay as given.
//! A joint that follows another by a coupling (URDF `<mimic>`, MJCF joint equality) is not a
//! variable: it takes its value from its leader, and its Jacobian column counts, by the chain
//! rule, towards its leader's.

use glam::DVec3;

use super::KinematicTree;
use crate::error::{Error, Result};

/// How the solver works.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TreeIkOptions {
    /// Success: the point within this distance (m) of the target.
    pub tolerance_m: f64,
    /// Steps per start.
    pub max_iterations: usize,
    /// Starts: the given posture, then seeded ones.
    pub max_starts: usize,
    /// The body the chain starts below (a finger's palm): the joints of it and of its
    /// ancestors stay as given. `None`: every joint from the world down.
    pub root_body: Option<usize>,
}

impl Default for TreeIkOptions {
    fn default() -> Self {
        TreeIkOptions {
            tolerance_m: 1e-10,
            max_iterations: 60,
            max_starts: 32,
            root_body: None,
        }
    }
}

/// A solution.
#[derive(Debug, Clone, PartialEq)]
pub struct TreeIkSolution {
    /// The whole joint vector (the joints off the chain as given).
    pub q: Vec<f64>,
    /// How far the point ends from the target (m).
    pub error_m: f64,
    /// Which start found it (0: the given posture).
    pub start: usize,
    /// Steps taken in that start.
    pub iterations: usize,
}

impl KinematicTree {
    /// Puts `point_in_body` (m, in body `body`'s frame) at `target` (world frame) by the joints
    /// of the body's chain, from the posture `q0` (the whole joint vector). Each call prepares
    /// the chain; [`KinematicTree::chain_ik`] prepares it once for many targets.
    ///
    /// Errors: [`Error::Infeasible`] (phase `ik`) naming the body and how near the point came,
    /// when no start reaches the target within the ranges.
    ///
    /// ```
    /// use handplan::tree::{ik::TreeIkOptions, mjcf::from_mjcf_str};
    /// let tree = from_mjcf_str(r#"<mujoco><compiler angle="radian"/><worldbody>
    ///   <body name="a"><joint name="j1" axis="0 0 1" range="-1.5 1.5"/>
    ///     <body name="b" pos="0.05 0 0"><joint name="j2" axis="0 1 0" range="-1.5 1.5"/>
    ///       <body name="c" pos="0.04 0 0"><joint name="j3" axis="0 1 0" range="-1.5 1.5"/>
    ///         <body name="tip" pos="0.03 0 0"/></body></body></body>
    ///   </worldbody></mujoco>"#, "finger.xml").unwrap();
    /// let tip = tree.body("tip").unwrap();
    /// let target = tree.body_poses(&[0.3, 0.4, 0.5]).unwrap()[tip].translation;
    /// let s = tree.point_ik(tip, Default::default(), target, &[0.0; 3], &TreeIkOptions::default()).unwrap();
    /// let reached = tree.body_poses(&s.q).unwrap()[tip].translation;
    /// assert!((reached - target).length() < 1e-10);
    /// ```
    pub fn point_ik(
        &self,
        body: usize,
        point_in_body: DVec3,
        target: DVec3,
        q0: &[f64],
        options: &TreeIkOptions,
    ) -> Result<TreeIkSolution> {
        crate::error::ensure_finite("target point", &target.to_array())?;
        let chain = self.chain_ik(options.root_body, body, point_in_body, q0)?;
        let start: Vec<f64> = chain.joints().iter().map(|&j| q0[j]).collect();
        let target_in_root = chain.world_from_root.inverse().transform_point(target);
        let found = chain.solve(target_in_root, &start, options)?;
        let mut q = q0.to_vec();
        for (&j, v) in chain.joints().iter().zip(&found.values) {
            q[j] = *v;
        }
        Ok(TreeIkSolution {
            q,
            error_m: found.error_m,
            start: found.start,
            iterations: found.iterations,
        })
    }

    /// The chain from `root` (a finger's palm; `None`: the world) down to `body`, prepared
    /// for the position IK of `point_in_body` (m, in `body`'s frame): its fixed placements
    /// compiled, its couplings resolved, its ranges read. The joints off the chain (a wrist
    /// above the root, a leader on another finger) are taken as in `q` (the whole joint vector).
    ///
    /// Errors: a body out of the tree, a `q` of the wrong length or not finite, a root that is
    /// not an ancestor of `body`.
    ///
    /// ```
    /// use handplan::tree::{ik::TreeIkOptions, mjcf::from_mjcf_str};
    /// let tree = from_mjcf_str(r#"<mujoco><compiler angle="radian"/><worldbody>
    ///   <body name="palm" pos="0 0 0.1">
    ///     <body name="a"><joint name="j1" axis="0 0 1" range="-2 2"/>
    ///       <body name="b" pos="0.05 0 0"><joint name="j2" axis="0 1 0" range="-1.5 1.5"/>
    ///         <body name="tip" pos="0.04 0 0"/></body></body></body>
    ///   </worldbody></mujoco>"#, "finger.xml").unwrap();
    /// let (palm, tip) = (tree.body("palm").unwrap(), tree.body("tip").unwrap());
    /// let finger = tree.chain_ik(Some(palm), tip, Default::default(), &[0.0; 2]).unwrap();
    /// // Targets in the palm's frame; the start and the solution are the chain's joints.
    /// let target = [0.0, 0.07, 0.02 * 3f64.sqrt()].into();
    /// let s = finger.solve(target, &[0.0, 0.0], &TreeIkOptions::default()).unwrap();
    /// // A quarter turn about z, the second link 60 deg up (a turn about y by -60 deg).
    /// assert!((s.values[0] - std::f64::consts::FRAC_PI_2).abs() < 1e-9);
    /// assert!((s.values[1] + std::f64::consts::FRAC_PI_3).abs() < 1e-9);
    /// ```
    pub fn chain_ik(
        &self,
        root: Option<usize>,
        body: usize,
        point_in_body: DVec3,
        q: &[f64],
    ) -> Result<ChainIk> {
        crate::error::ensure_finite("point in body", &point_in_body.to_array())?;
        if body >= self.bodies.len() {
            return Err(Error::InvalidHand {
                source_name: "kinematic tree".into(),
                line: None,
                field: "body".into(),
                reason: format!("is {body}; the tree has {} bodies", self.bodies.len()),
            });
        }
        self.check_joint_vector("q0", q)?;
        let path = self.path_to(body);
        let below = match root {
            None => 0,
            Some(root) => {
                path.iter()
                    .position(|&b| b == root)
                    .ok_or_else(|| Error::InvalidHand {
                        source_name: "kinematic tree".into(),
                        line: None,
                        field: "root_body".into(),
                        reason: format!(
                            "`{}` is not an ancestor of `{}`; name the finger's palm",
                            self.bodies.get(root).map_or("?", |b| b.name.as_str()),
                            self.bodies[body].name
                        ),
                    })?
                    + 1
            }
        };
        let world_from_root = self.fold_path(&path[..below], q);
        let links = self.compile_chain(&path[below..]);
        let plan = ChainPlan::new(self, &path[below..], q);
        let ranges = plan
            .variables
            .iter()
            .map(|&k| {
                self.joints[plan.chain[k]]
                    .range_rad
                    .map_or((-std::f64::consts::PI, std::f64::consts::PI), |r| {
                        (r.min, r.max)
                    })
            })
            .collect();
        Ok(ChainIk {
            body_name: self.bodies[body].name.clone(),
            point_in_body,
            world_from_root,
            links,
            plan,
            ranges,
        })
    }

    /// The bodies from the root down to `body`.
    pub(crate) fn path_to(&self, body: usize) -> Vec<usize> {
        let mut path = Vec::new();
        let mut current = Some(body);
        while let Some(b) = current {
            path.push(b);
            current = self.bodies[b].parent;
        }
        path.reverse();
        path
    }

    /// The frame of the path's last body (in the frame its first body hangs from) with the
    /// path's joints at `q`.
    fn fold_path(&self, path: &[usize], q: &[f64]) -> glamx::DPose3 {
        let mut frame = glamx::DPose3::IDENTITY;
        for &b in path {
            let body = &self.bodies[b];
            frame *= body.parent_from_body;
            for &j in &body.joints {
                let joint = &self.joints[j];
                let turn = glam::DQuat::from_axis_angle(joint.axis, q[j] - joint.reference_rad);
                frame *= glamx::DPose3::from_parts(joint.anchor_m - turn * joint.anchor_m, turn);
            }
        }
        frame
    }

    /// The path's bodies and joints as the solver walks them (in the frame the path hangs
    /// from): each body's fixed placement folded into the steps, one step per joint.
    fn compile_chain(&self, path: &[usize]) -> Vec<Link> {
        let mut links = Vec::new();
        let mut fixed = glamx::DPose3::IDENTITY;
        for &b in path {
            let body = &self.bodies[b];
            fixed *= body.parent_from_body;
            for &j in &body.joints {
                let joint = &self.joints[j];
                links.push(Link {
                    before: affine(&fixed),
                    axis: joint.axis,
                    anchor: joint.anchor_m,
                    reference: joint.reference_rad,
                });
                fixed = glamx::DPose3::IDENTITY;
            }
        }
        links.push(Link {
            before: affine(&fixed),
            axis: DVec3::ZERO,
            anchor: DVec3::ZERO,
            reference: 0.0,
        });
        links
    }
}

/// A finger's chain prepared for position IK ([`KinematicTree::chain_ik`]): solve it for as
/// many targets as you like, each in the root's frame.
#[derive(Debug, Clone)]
pub struct ChainIk {
    body_name: String,
    point_in_body: DVec3,
    world_from_root: glamx::DPose3,
    links: Vec<Link>,
    plan: ChainPlan,
    ranges: Values<(f64, f64)>,
}

/// A solution of a prepared chain.
#[derive(Debug, Clone, PartialEq)]
pub struct ChainIkSolution {
    /// The chain's joint values ([`ChainIk::joints`]' order), followers by their couplings.
    pub values: Vec<f64>,
    /// How far the point ends from the target (m).
    pub error_m: f64,
    /// Which start found it (0: the given posture).
    pub start: usize,
    /// Steps taken in that start.
    pub iterations: usize,
}

impl ChainIk {
    /// The chain's joints (indices into the tree's joints), root first.
    pub fn joints(&self) -> &[usize] {
        &self.plan.chain
    }

    /// The root's frame in the world with the joints above it as given when prepared.
    pub fn world_from_root(&self) -> glamx::DPose3 {
        self.world_from_root
    }

    /// Puts the point at `target` (m, in the root's frame), from `start` (the chain's joint
    /// values; a follower's is not read), within the joint ranges.
    ///
    /// Errors: a `start` of the wrong length or not finite, a target not finite;
    /// [`Error::Infeasible`] (phase `ik`) naming the body and how near the point came, when no
    /// start reaches the target within the ranges.
    pub fn solve(
        &self,
        target: DVec3,
        start: &[f64],
        options: &TreeIkOptions,
    ) -> Result<ChainIkSolution> {
        crate::error::ensure_finite("target point", &target.to_array())?;
        crate::error::ensure_finite("start", start)?;
        let plan = &self.plan;
        if start.len() != plan.chain.len() {
            return Err(Error::InvalidHand {
                source_name: "kinematic tree".into(),
                line: None,
                field: "start".into(),
                reason: format!(
                    "has {} values; the chain has {} joints",
                    start.len(),
                    plan.chain.len()
                ),
            });
        }
        let (links, ranges, point_in_body) = (&self.links, &self.ranges, self.point_in_body);
        let solution = |variables: &[f64], error_m: f64, start: usize, iterations: usize| {
            let mut values = Values::new();
            let mut factors = Values::new();
            plan.expand(variables, &mut values, &mut factors);
            ChainIkSolution {
                values: values.to_vec(),
                error_m,
                start,
                iterations,
            }
        };
        let mut evaluation = Evaluation::default();
        let mut trial_evaluation = Evaluation::default();
        let mut seed = 0x9e37_79b9_7f4a_7c15u64;
        let mut best = f64::INFINITY;
        for attempt in 0..options.max_starts.max(1) {
            let mut values: Values<f64> = plan
                .variables
                .iter()
                .enumerate()
                .map(|(k, &c)| {
                    let (lo, hi) = ranges[k];
                    // The given posture, then the middle of the ranges (a bent finger, away
                    // from the straight one's singularity), then seeded ones.
                    let v = match attempt {
                        0 => start[c],
                        1 => 0.5 * (lo + hi),
                        _ => lo + next_unit(&mut seed) * (hi - lo),
                    };
                    v.clamp(lo, hi)
                })
                .collect();
            let mut point = evaluation.at(plan, links, &values, point_in_body);
            let mut error = target - point;
            let mut lambda = 1e-6;
            let mut slow = 0;
            for iteration in 0..options.max_iterations {
                let e = error.length();
                best = best.min(e);
                if e <= options.tolerance_m {
                    return Ok(solution(&values, e, attempt, iteration));
                }
                let Some(step) = bounded_step(&evaluation.columns, error, lambda, &values, ranges)
                else {
                    break;
                };
                let trial: Values<f64> = values
                    .iter()
                    .zip(&step)
                    .zip(ranges)
                    .map(|((v, d), (lo, hi))| (v + d).clamp(*lo, *hi))
                    .collect();
                let trial_point = trial_evaluation.at(plan, links, &trial, point_in_body);
                let trial_error = target - trial_point;
                if trial_error.length() < e {
                    // Crawling (a joint held at its limit, or a local minimum off the
                    // target): another start will do better than more steps here.
                    let crawling = trial_error.length() > 0.5 * e && e > 1e5 * options.tolerance_m;
                    slow = if crawling { slow + 1 } else { 0 };
                    values = trial;
                    point = trial_point;
                    std::mem::swap(&mut evaluation, &mut trial_evaluation);
                    error = trial_error;
                    lambda = (lambda / 3.0).max(1e-12);
                    if slow >= 3 {
                        break;
                    }
                } else {
                    lambda *= 8.0;
                    if lambda > 1e3 {
                        break;
                    }
                }
            }
            let e = (target - point).length();
            best = best.min(e);
            if e <= options.tolerance_m {
                return Ok(solution(&values, e, attempt, options.max_iterations));
            }
        }
        let world = self.world_from_root.transform_point(target);
        Err(Error::Infeasible {
            phase: "ik".into(),
            finger: self.body_name.clone(),
            time_s: 0.0,
            reason: format!(
                "no posture within the joint ranges puts the point at [{:.4}, {:.4}, {:.4}] m \
                 (world frame): the nearest of {} starts came {:.3e} m away; move the target \
                 into the chain's reach",
                world.x,
                world.y,
                world.z,
                options.max_starts.max(1),
                best
            ),
        })
    }
}

/// Where a coupled chain joint's leader is.
#[derive(Debug, Clone, Copy)]
enum Leader {
    /// A joint of the chain (its position in the chain).
    Chain(usize),
    /// Off the chain (or none): its `x = leader - reference` as given.
    Held(f64),
}

/// One coupling of a chain joint.
#[derive(Debug, Clone, Copy)]
struct ChainCoupling {
    follower: usize,
    leader: Leader,
    follower_reference: f64,
    leader_reference: f64,
    polycoef: [f64; 5],
}

/// The chain's joints (tree indices, root first), which of them are the solver's variables
/// (positions in the chain) and how the others follow.
#[derive(Debug, Clone)]
struct ChainPlan {
    chain: Vec<usize>,
    variables: Values<usize>,
    couplings: Vec<ChainCoupling>,
}

impl ChainPlan {
    fn new(tree: &KinematicTree, moving: &[usize], q0: &[f64]) -> ChainPlan {
        let chain: Vec<usize> = moving
            .iter()
            .flat_map(|&b| tree.bodies[b].joints.iter().copied())
            .collect();
        let position = |j: usize| chain.iter().position(|&c| c == j);
        // In the tree's order, as `apply_couplings`: a follower of a follower after its leader.
        let couplings: Vec<ChainCoupling> = tree
            .couplings
            .iter()
            .filter_map(|c| {
                let follower = position(c.follower)?;
                let (leader, leader_reference) = match c.leader {
                    Some(l) => {
                        let reference = tree.joints[l].reference_rad;
                        match position(l) {
                            Some(p) => (Leader::Chain(p), reference),
                            None => (Leader::Held(q0[l] - reference), reference),
                        }
                    }
                    None => (Leader::Held(0.0), 0.0),
                };
                Some(ChainCoupling {
                    follower,
                    leader,
                    follower_reference: tree.joints[c.follower].reference_rad,
                    leader_reference,
                    polycoef: c.polycoef,
                })
            })
            .collect();
        let variables = (0..chain.len())
            .filter(|&k| !couplings.iter().any(|c| c.follower == k))
            .collect();
        ChainPlan {
            chain,
            variables,
            couplings,
        }
    }

    /// The chain's joint values from the variables', and for each chain joint the variable it
    /// moves with and `d joint / d variable` (`usize::MAX`: none).
    fn expand(
        &self,
        variables: &[f64],
        values: &mut Values<f64>,
        factors: &mut Values<(usize, f64)>,
    ) {
        values.clear();
        values.resize(self.chain.len(), 0.0);
        factors.clear();
        factors.resize(self.chain.len(), (usize::MAX, 0.0));
        for (k, (&c, &v)) in self.variables.iter().zip(variables).enumerate() {
            values[c] = v;
            factors[c] = (k, 1.0);
        }
        for c in &self.couplings {
            let (x, (variable, factor)) = match c.leader {
                Leader::Chain(p) => (values[p] - c.leader_reference, factors[p]),
                Leader::Held(x) => (x, (usize::MAX, 0.0)),
            };
            let [a0, a1, a2, a3, a4] = c.polycoef;
            values[c.follower] =
                c.follower_reference + a0 + x * (a1 + x * (a2 + x * (a3 + x * a4)));
            let slope = a1 + x * (2.0 * a2 + x * (3.0 * a3 + x * 4.0 * a4));
            factors[c.follower] = (variable, factor * slope);
        }
    }
}

/// The chain at one posture: its joint values, the point's Jacobian columns per chain joint,
/// and per variable (what the solver steps with).
#[derive(Default)]
struct Evaluation {
    values: Values<f64>,
    factors: Values<(usize, f64)>,
    joint_columns: Values<DVec3>,
    columns: Values<DVec3>,
}

impl Evaluation {
    /// The point at the variables' values; fills the columns.
    fn at(
        &mut self,
        plan: &ChainPlan,
        links: &[Link],
        variables: &[f64],
        point_in_body: DVec3,
    ) -> DVec3 {
        if plan.couplings.is_empty() {
            return chain_point(links, variables, point_in_body, &mut self.columns);
        }
        plan.expand(variables, &mut self.values, &mut self.factors);
        let point = chain_point(links, &self.values, point_in_body, &mut self.joint_columns);
        self.columns.clear();
        self.columns.resize(variables.len(), DVec3::ZERO);
        for (column, &(variable, factor)) in self.joint_columns.iter().zip(&self.factors) {
            if variable != usize::MAX {
                self.columns[variable] += factor * *column;
            }
        }
        point
    }
}

fn affine(pose: &glamx::DPose3) -> glam::DAffine3 {
    glam::DAffine3::from_rotation_translation(pose.rotation, pose.translation)
}

/// Up to this many chain joints live on the stack.
const STACK_JOINTS: usize = 8;

/// A chain's joint values, Jacobian columns or step.
type Values<T> = smallvec::SmallVec<[T; STACK_JOINTS]>;

/// One joint of a compiled chain: the fixed placement before it (as a matrix and a
/// translation: composing those needs no renormalisation, unlike quaternions), its axis and
/// anchor (in the frame after that placement) and its reference; the last link is only the
/// placement of the body carrying the point.
#[derive(Debug, Clone)]
struct Link {
    before: glam::DAffine3,
    axis: DVec3,
    anchor: DVec3,
    reference: f64,
}

/// The point fixed in the chain's last body at the joint `values` (world frame), and its
/// Jacobian columns (the chain's joints, root first) into `columns`: forward kinematics along
/// the chain only.
fn chain_point(
    links: &[Link],
    values: &[f64],
    point_in_body: DVec3,
    columns: &mut Values<DVec3>,
) -> DVec3 {
    let mut frame = glam::DAffine3::IDENTITY;
    let mut axes: Values<(DVec3, DVec3)> = Values::new();
    let (last, joints) = links
        .split_last()
        .expect("a compiled chain ends in its body");
    for (link, &value) in joints.iter().zip(values) {
        frame *= link.before;
        // The joint turns the frame about its axis through its anchor, which stays put.
        let anchor = frame.transform_point3(link.anchor);
        axes.push((frame.matrix3 * link.axis, anchor));
        frame.matrix3 *= glam::DMat3::from_axis_angle(link.axis, value - link.reference);
        frame.translation = anchor - frame.matrix3 * link.anchor;
    }
    let point = (frame * last.before).transform_point3(point_in_body);
    columns.clear();
    columns.extend(
        axes.iter()
            .map(|(axis, anchor)| axis.cross(point - *anchor)),
    );
    point
}

/// The damped step with the joints that sit at a limit and would be pushed past it held
/// (their columns dropped, an active set): clamping the whole step instead bends it, and near
/// the edge of the reach (a joint at its limit) the solver then crawls.
fn bounded_step(
    columns: &[DVec3],
    error: DVec3,
    lambda: f64,
    values: &[f64],
    ranges: &[(f64, f64)],
) -> Option<Values<f64>> {
    let pushed_out = |k: usize, d: f64| {
        let (lo, hi) = ranges[k];
        (values[k] <= lo && d < 0.0) || (values[k] >= hi && d > 0.0)
    };
    let step = damped_step(columns, error, lambda)?;
    if !step.iter().enumerate().any(|(k, d)| pushed_out(k, *d)) {
        return Some(step);
    }
    let mut held: Values<DVec3> = columns.iter().copied().collect();
    let mut step = step;
    loop {
        let mut changed = false;
        for (k, d) in step.iter().enumerate() {
            if pushed_out(k, *d) && held[k] != DVec3::ZERO {
                // A zero column gives a zero step for that joint (its row is lambda dq = 0).
                held[k] = DVec3::ZERO;
                changed = true;
            }
        }
        if !changed {
            return Some(step);
        }
        step = damped_step(&held, error, lambda)?;
    }
}

/// `(J^T J + lambda (1 + diag)) dq = J^T e` for the chain's columns (Marquardt's scaling), by
/// Cholesky; `None` when it fails.
fn damped_step(columns: &[DVec3], error: DVec3, lambda: f64) -> Option<Values<f64>> {
    let n = columns.len();
    if let [c0, c1, c2] = columns {
        // The fingers' usual three joints: the 3 x 3 normal equations in closed form.
        let jacobian = glam::DMat3::from_cols(*c0, *c1, *c2);
        let mut normal = jacobian.transpose() * jacobian;
        for k in 0..3 {
            let d = normal.col(k)[k];
            normal.col_mut(k)[k] = d + lambda * (1.0 + d);
        }
        let determinant = normal.determinant();
        if !(determinant.is_finite() && determinant > 0.0) {
            return None;
        }
        let step = normal.inverse() * (jacobian.transpose() * error);
        return Some(step.to_array().into_iter().collect());
    }
    if n > 3 {
        // More joints than the point needs: the same step through the 3 x 3 system in the
        // task's space, `dq = J^T (J J^T + mu I)^-1 e` (equal to `(J^T J + mu I)^-1 J^T e`),
        // the least joint motion that makes the damped step. `mu` scales with the columns'
        // mean size, as Marquardt's diagonal does.
        let mut outer = glam::DMat3::ZERO;
        for c in columns {
            outer += glam::DMat3::from_cols(*c * c.x, *c * c.y, *c * c.z);
        }
        let mu = lambda * (1.0 + (outer.x_axis.x + outer.y_axis.y + outer.z_axis.z) / n as f64);
        outer += glam::DMat3::from_diagonal(DVec3::splat(mu));
        let determinant = outer.determinant();
        if !(determinant.is_finite() && determinant > 0.0) {
            return None;
        }
        let w = outer.inverse() * error;
        return Some(columns.iter().map(|c| c.dot(w)).collect());
    }
    let mut a: smallvec::SmallVec<[f64; STACK_JOINTS * STACK_JOINTS]> =
        smallvec::smallvec![0.0; n * n];
    let mut y: Values<f64> = columns.iter().map(|c| c.dot(error)).collect();
    for i in 0..n {
        for k in 0..n {
            a[i * n + k] = columns[i].dot(columns[k]);
        }
        a[i * n + i] += lambda * (1.0 + a[i * n + i]);
    }
    // Cholesky in place (lower triangle).
    for i in 0..n {
        for k in 0..=i {
            let mut sum = a[i * n + k];
            for m in 0..k {
                sum -= a[i * n + m] * a[k * n + m];
            }
            if i == k {
                if sum <= 0.0 {
                    return None;
                }
                a[i * n + i] = sum.sqrt();
            } else {
                a[i * n + k] = sum / a[k * n + k];
            }
        }
    }
    // L y = b, then L^T x = y.
    for i in 0..n {
        for m in 0..i {
            y[i] -= a[i * n + m] * y[m];
        }
        y[i] /= a[i * n + i];
    }
    for i in (0..n).rev() {
        for m in i + 1..n {
            y[i] -= a[m * n + i] * y[m];
        }
        y[i] /= a[i * n + i];
    }
    Some(y)
}

fn next_unit(seed: &mut u64) -> f64 {
    *seed ^= *seed << 13;
    *seed ^= *seed >> 7;
    *seed ^= *seed << 17;
    (*seed >> 11) as f64 / (1u64 << 53) as f64
}

#[cfg(test)]
mod tests {
    use super::*;

    const FEATURES: &str = include_str!("../../tests/data/mjcf_features.xml");

    /// Targets made by forward kinematics of random postures within the ranges are reached
    /// (at least 99.9 %, the bar of issue 13), to 1e-10 m, by the feature model's two
    /// fingers: three joints (`a`), and three with an unlimited one (`b`).
    #[test]
    fn targets_from_random_postures_are_reached() {
        let tree = super::super::mjcf::from_mjcf_str(FEATURES, "features").unwrap();
        let mut seed = 42u64;
        for tip_name in ["a_tip", "b_tip"] {
            let tip = tree.body(tip_name).unwrap();
            let chain = tree.chain_of(tip);
            let (mut solved, trials) = (0, 2000);
            for _ in 0..trials {
                let mut q = vec![0.0; tree.joints.len()];
                for &j in &chain {
                    let (lo, hi) = tree.joints[j]
                        .range_rad
                        .map_or((-3.0, 3.0), |r| (r.min, r.max));
                    q[j] = lo + next_unit(&mut seed) * (hi - lo);
                }
                let target = tree.body_poses(&q).unwrap()[tip].translation;
                let start = vec![0.0; tree.joints.len()];
                if let Ok(s) =
                    tree.point_ik(tip, DVec3::ZERO, target, &start, &TreeIkOptions::default())
                {
                    let reached = tree.body_poses(&s.q).unwrap()[tip].translation;
                    assert!((reached - target).length() <= 1e-10);
                    for &j in &chain {
                        if let Some(r) = tree.joints[j].range_rad {
                            assert!(s.q[j] >= r.min && s.q[j] <= r.max);
                        }
                    }
                    solved += 1;
                }
            }
            println!("{tip_name}: {solved} of {trials}");
            assert!(
                solved * 1000 >= trials * 999,
                "{tip_name}: {solved} of {trials}"
            );
        }
    }

    /// The BH-4 as URDF: `theta4` a `<mimic>` of `theta3`. Targets from random coupled postures
    /// are reached by the three free joints, the coupling kept exactly; the Jacobian the solver
    /// steps with (a follower's column counted towards its leader) is the derivative of the
    /// tip along the coupled posture.
    #[test]
    fn a_coupled_finger_keeps_its_coupling() {
        let hand = crate::Hand::bh4();
        let tree =
            super::super::urdf::from_urdf_str(&super::super::urdf::hand_to_urdf(&hand), "bh4.urdf")
                .unwrap();
        let name = &super::super::urdf::finger_names(&hand)[1];
        let tip = tree.body(&format!("{name}_tip")).unwrap();
        let palm = tree.body("palm").unwrap();
        let (theta3, theta4) = (
            tree.joint(&format!("{name}_theta3")).unwrap(),
            tree.joint(&format!("{name}_theta4")).unwrap(),
        );
        let options = TreeIkOptions {
            root_body: Some(palm),
            ..TreeIkOptions::default()
        };
        let chain = tree.chain_of(tip);
        let mut seed = 5u64;
        let (mut solved, trials) = (0, 1000);
        for _ in 0..trials {
            let mut q = vec![0.0; tree.joints.len()];
            for &j in &chain {
                let r = tree.joints[j].range_rad.unwrap();
                q[j] = r.min + next_unit(&mut seed) * (r.max - r.min);
            }
            tree.apply_couplings(&mut q);
            let target = tree.body_poses(&q).unwrap()[tip].translation;
            let start = vec![0.0; tree.joints.len()];
            if let Ok(s) = tree.point_ik(tip, DVec3::ZERO, target, &start, &options) {
                let reached = tree.body_poses(&s.q).unwrap()[tip].translation;
                assert!((reached - target).length() <= 1e-10);
                let coupling = hand.fingers[1].finger.geometry().coupling;
                assert!((s.q[theta4] - coupling * s.q[theta3]).abs() < 1e-15);
                solved += 1;
            }
        }
        assert!(solved * 1000 >= trials * 999, "{solved} of {trials}");
        // The folded Jacobian against central differences of the coupled tip.
        let finger = tree
            .chain_ik(Some(palm), tip, DVec3::ZERO, &vec![0.0; tree.joints.len()])
            .unwrap();
        let (links, plan) = (&finger.links, &finger.plan);
        assert_eq!((plan.chain.len(), plan.variables.len()), (4, 3));
        let variables = [0.2, 1.1, 0.7];
        let mut evaluation = Evaluation::default();
        evaluation.at(plan, links, &variables, DVec3::ZERO);
        let h = 1e-6;
        for k in 0..3 {
            let (mut plus, mut minus) = (variables, variables);
            plus[k] += h;
            minus[k] -= h;
            let numeric = (Evaluation::default().at(plan, links, &plus, DVec3::ZERO)
                - Evaluation::default().at(plan, links, &minus, DVec3::ZERO))
                / (2.0 * h);
            assert!((numeric - evaluation.columns[k]).length() < 1e-8, "{k}");
        }
    }

    /// A wrist above the palm stays where it is given: the finger's chain starts below its
    /// root, and a root that is not an ancestor is an error naming it.
    #[test]
    fn the_joints_above_the_root_stay_as_given() {
        let tree = super::super::mjcf::from_mjcf_str(
            r#"<mujoco><compiler angle="radian"/><worldbody>
              <body name="forearm"><joint name="wrist" axis="1 0 0" range="-1 1"/>
                <body name="palm" pos="0 0 0.05">
                  <body name="a"><joint name="j1" axis="0 0 1" range="-1.5 1.5"/>
                    <body name="b" pos="0.05 0 0"><joint name="j2" axis="0 1 0" range="-1.5 1.5"/>
                      <body name="tip" pos="0.04 0 0"/></body></body></body>
                <body name="other"/></body>
            </worldbody></mujoco>"#,
            "wrist.xml",
        )
        .unwrap();
        let (tip, palm) = (tree.body("tip").unwrap(), tree.body("palm").unwrap());
        let q = [0.4, 0.3, -0.5];
        let target = tree.body_poses(&q).unwrap()[tip].translation;
        let options = TreeIkOptions {
            root_body: Some(palm),
            ..TreeIkOptions::default()
        };
        let s = tree
            .point_ik(tip, DVec3::ZERO, target, &[0.4, 0.0, 0.0], &options)
            .unwrap();
        assert_eq!(s.q[0], 0.4);
        assert!((tree.body_poses(&s.q).unwrap()[tip].translation - target).length() <= 1e-10);
        // With the wrist held elsewhere the same point is out of the finger's reach.
        assert!(tree
            .point_ik(tip, DVec3::ZERO, target, &[-0.9, 0.0, 0.0], &options)
            .is_err());
        let options = TreeIkOptions {
            root_body: tree.body("other"),
            ..TreeIkOptions::default()
        };
        let e = tree
            .point_ik(tip, DVec3::ZERO, target, &[0.0; 3], &options)
            .unwrap_err();
        assert!(
            e.to_string()
                .contains("`other` is not an ancestor of `tip`"),
            "{e}"
        );
    }

    #[test]
    fn a_start_of_the_wrong_length_is_an_error() {
        let tree = super::super::mjcf::from_mjcf_str(FEATURES, "features").unwrap();
        let tip = tree.body("a_tip").unwrap();
        let e = tree
            .point_ik(
                tip,
                DVec3::ZERO,
                DVec3::ZERO,
                &[0.0],
                &TreeIkOptions::default(),
            )
            .unwrap_err();
        assert!(e.to_string().contains("q0"), "{e}");
    }

    #[test]
    fn an_unreachable_target_names_the_body_and_the_gap() {
        let tree = super::super::mjcf::from_mjcf_str(FEATURES, "features").unwrap();
        let tip = tree.body("a_tip").unwrap();
        let far = DVec3::new(1.0, 1.0, 1.0);
        let e = tree
            .point_ik(
                tip,
                DVec3::ZERO,
                far,
                &vec![0.0; tree.joints.len()],
                &TreeIkOptions::default(),
            )
            .unwrap_err();
        let message = e.to_string();
        assert!(
            message.contains("a_tip") && message.contains("starts came"),
            "{message}"
        );
    }

    #[test]
    fn the_point_jacobian_is_the_derivative_of_the_point() {
        let tree = super::super::mjcf::from_mjcf_str(FEATURES, "features").unwrap();
        let tip = tree.body("b_tip").unwrap();
        let point = DVec3::new(0.003, -0.002, 0.01);
        let q: Vec<f64> = (0..tree.joints.len())
            .map(|j| 0.1 + 0.2 * j as f64)
            .collect();
        let (_, columns) = tree.point_jacobian(&q, tip, point).unwrap();
        let chain = tree.chain_of(tip);
        let h = 1e-6;
        for (k, &j) in chain.iter().enumerate() {
            let (mut plus, mut minus) = (q.clone(), q.clone());
            plus[j] += h;
            minus[j] -= h;
            let at = |q: &[f64]| tree.body_poses(q).unwrap()[tip].transform_point(point);
            let numeric = (at(&plus) - at(&minus)) / (2.0 * h);
            assert!((numeric - columns[k]).length() < 1e-8, "{j}");
        }
    }
}
