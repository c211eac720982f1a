//! A chain plan (`handplan.chain-plan/2`: a hand of any fingers grasping, holding or turning,
//! and letting go of a ball) replayed in rapier on the hand's own model, as `tools/mujoco_chain_hold.py` does
//! it in MuJoCo: is the ball really held?
//!
//! The scene is built in the palm frame. Each grasping finger is a chain of multibody links
//! rooted at the fixed palm, one per hinged body of the model (a jointless body below it, such
//! as a URDF's fixed tip link, rides on it), each hinge a revolute joint about the model's axis
//! through its anchor with the model's range and a force-based position motor (`kp`, `kv`)
//! following the plan's joints, linearly interpolated between samples. Every body no grasping
//! finger moves (the palm, a wrist, a finger left out) is fixed where the plan's first sample
//! puts it. The model's primitive collision geoms and each fingertip's semi-ball are the
//! colliders; the hand's colliders touch only the ball (their clearance from each other is
//! handplan's check). The ball is held at its planned place until the end of `grasp`, then let
//! go; the grip is each finger's share of `grip_n` pushing its semi-ball towards the ball's
//! planned centre, applied at the semi-ball's centre (the `J^T f` of a grasp controller), ramped
//! in over the last 20 % of `grasp` and out over the first 20 % of `return`.

use std::f64::consts::PI;

use glam::{DQuat, DVec3};
use handplan::plan::chain::ChainPlan;
use handplan::tree::chain_hand::ChainHand;
use rapier3d_f64::glamx::DPose3;
use rapier3d_f64::prelude::*;
use serde::Serialize;

use crate::SimError;

/// Which way gravity pulls, relative to the plan's palm normal.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum PalmFacing {
    /// Gravity against the palm normal: the ball lies over the palm.
    Up,
    /// Along it: the ball must be held against falling out.
    Down,
    /// Across it.
    Sideways,
}

impl PalmFacing {
    /// `up`, `down`, `sideways`.
    pub fn name(self) -> &'static str {
        match self {
            PalmFacing::Up => "up",
            PalmFacing::Down => "down",
            PalmFacing::Sideways => "sideways",
        }
    }
}

/// How the replay runs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ChainSimOptions {
    /// Which way the palm faces.
    pub palm: PalmFacing,
    /// |g| (m/s^2).
    pub gravity_m_s2: f64,
    /// The grip: the mean normal force of a finger (N).
    pub grip_n: f64,
    /// The fingers' joint servos: stiffness (N m/rad) ...
    pub kp_nm_per_rad: f64,
    /// ... and damping (N m s/rad).
    pub kv_nms_per_rad: f64,
    /// The physics step (s).
    pub dt_s: f64,
}

impl Default for ChainSimOptions {
    fn default() -> Self {
        ChainSimOptions {
            palm: PalmFacing::Up,
            gravity_m_s2: 9.81,
            grip_n: 2.0,
            kp_nm_per_rad: 5.0,
            kv_nms_per_rad: 0.05,
            dt_s: 1e-3,
        }
    }
}

/// What happened to the ball.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ChainHold {
    /// The ball stayed within 10 mm of its planned place throughout `turn` and `hold` and
    /// ended `hold` within 5 mm (the thresholds of `tools/mujoco_chain_hold.py`), and a turned
    /// ball within [`TURN_TOLERANCE_DEG`] of its turned orientation.
    pub held: bool,
    /// Why not, when not.
    pub why: String,
    /// The largest offset from the planned place over `hold` (mm).
    pub max_offset_mm: f64,
    /// The offset at the end of `hold` (mm).
    pub final_offset_mm: f64,
    /// How far the ball turned from its release to the end of `hold` (deg).
    pub turn_deg: f64,
    /// Where the plan turns the ball: how far (deg) it ended from the turned orientation (more
    /// than [`TURN_TOLERANCE_DEG`] is not held).
    pub turn_error_deg: Option<f64>,
    /// The farthest a simulated semi-ball centre was from the plan's at the start of `hold`
    /// (mm): the servos' give under the grip (and, were the model built wrong, much more).
    pub tip_error_mm: f64,
    /// Wall time over simulated time.
    pub real_time_factor: f64,
}

/// A semi-ball's mass where a link has nothing else (kg), and every link's least inertia
/// (kg m^2): a model whose link has only a mesh (the Shadow's distal phalanges) gives it none.
const LINK_MASS_KG: f64 = 0.005;
const LINK_INERTIA: f64 = 1e-7;

/// A plan that turns the ball must end within this of the turned orientation (deg).
pub const TURN_TOLERANCE_DEG: f64 = 1.0;

/// The plan's `hold` is held when the ball stays within this of its place (m) ...
const HOLD_DISTANCE_M: f64 = 0.010;
/// ... and ends within this (m).
const END_DISTANCE_M: f64 = 0.005;

/// Replays `plan` on `hand` (the hand it was planned with).
///
/// Errors: a plan without the four phases or samples, a plan of another hand (its joints or
/// fingers differ), a finger body with more than one hinge (not supported yet).
pub fn simulate_chain(
    plan: &ChainPlan,
    hand: &ChainHand,
    options: &ChainSimOptions,
) -> Result<ChainHold, SimError> {
    let started = std::time::Instant::now();
    for (field, value, ok) in [
        (
            "dt_s",
            options.dt_s,
            (crate::STEP_RANGE_S.0..=crate::STEP_RANGE_S.1).contains(&options.dt_s),
        ),
        (
            "kp_nm_per_rad",
            options.kp_nm_per_rad,
            options.kp_nm_per_rad > 0.0
                && options.kp_nm_per_rad <= handplan::finger::MAX_STIFFNESS_NM_PER_RAD,
        ),
        (
            "kv_nms_per_rad",
            options.kv_nms_per_rad,
            options.kv_nms_per_rad >= 0.0
                && options.kv_nms_per_rad <= handplan::finger::MAX_DAMPING_NMS_PER_RAD,
        ),
        ("grip_n", options.grip_n, options.grip_n >= 0.0),
        (
            "gravity_m_s2",
            options.gravity_m_s2,
            options.gravity_m_s2 >= 0.0,
        ),
    ] {
        if !(value.is_finite() && ok) {
            return Err(SimError::InvalidOption {
                field: field.into(),
                reason: format!(
                    "is {}; give a finite value (dt_s in [1e-5, 1e-2] s, kp in (0, 1e6], kv in [0, 1e4], the rest >= 0)",
                    handplan::error::num(value)
                ),
            });
        }
    }
    let tree = &hand.tree;
    if plan.joint_names.len() != tree.joints.len()
        || plan
            .joint_names
            .iter()
            .zip(&tree.joints)
            .any(|(a, b)| *a != b.name)
        || plan.fingers.len() != hand.fingers.len()
    {
        return Err(SimError::InvalidPlan(format!(
            "the plan is of the hand `{}` with {} joints and {} fingers; this hand `{}` has {} \
             and {}",
            plan.hand,
            plan.joint_names.len(),
            plan.fingers.len(),
            hand.name,
            tree.joints.len(),
            hand.fingers.len()
        )));
    }
    let phase = |name: &str| {
        plan.phases
            .iter()
            .find(|p| p.name == name)
            .map(|p| (p.start_s, p.end_s))
            .ok_or_else(|| SimError::InvalidPlan(format!("the plan has no `{name}` phase")))
    };
    let (grasp0, grasp1) = phase("grasp")?;
    let (hold0, _) = phase("hold")?;
    let (return0, return1) = phase("return")?;
    // A plan that turns the ball is watched from the start of its turn.
    let watch0 = plan
        .turn
        .and(phase("turn").ok())
        .map_or(hold0, |(t0, _)| t0);
    let (Some(first), true) = (plan.samples.first(), plan.samples.len() >= 2) else {
        return Err(SimError::InvalidPlan(
            "the plan has fewer than two samples".into(),
        ));
    };
    let palm_poses = hand
        .body_poses_in_palm(&first.q_rad)
        .map_err(|e| SimError::InvalidPlan(e.to_string()))?;

    let mut world = PhysicsWorld::new();
    let normal = DVec3::from_array(plan.palm_normal);
    let toward_palm = -normal;
    let down = match options.palm {
        PalmFacing::Up => toward_palm,
        PalmFacing::Down => -toward_palm,
        PalmFacing::Sideways => {
            let other = if toward_palm.x.abs() < 0.9 {
                DVec3::X
            } else {
                DVec3::Y
            };
            toward_palm.cross(other).normalize()
        }
    };
    world.gravity = down * options.gravity_m_s2;
    let p = &mut world.integration_parameters;
    p.dt = options.dt_s;
    p.length_unit = 0.1;
    p.friction_model = FrictionModel::Coulomb;
    p.num_solver_iterations = 8;
    p.contact_softness = SpringCoefficients::new(300.0, 1.0);
    p.static_contact_softness = SpringCoefficients::new(600.0, 1.0);

    let hand_group = Group::GROUP_1;
    let ball_group = Group::GROUP_2;
    let hand_collider = |c: ColliderBuilder| {
        c.friction(plan.ball.friction)
            .friction_combine_rule(CoefficientCombineRule::Min)
            .density(1000.0)
            .collision_groups(InteractionGroups::new(
                hand_group,
                ball_group,
                InteractionTestMode::And,
            ))
    };
    let palm = world.insert_body(RigidBodyBuilder::fixed().can_sleep(false));

    // Each body's rapier body and its frame in that body: a hinged finger body is its own link,
    // a jointless one rides on its parent's, the rest are fixed in the palm.
    let mut link_of: Vec<Option<(RigidBodyHandle, DPose3)>> = vec![None; tree.bodies.len()];
    let mut joints: Vec<(usize, MultibodyJointHandle)> = Vec::new();
    let mut order: Vec<usize> = (0..tree.bodies.len()).collect();
    order.sort_by_key(|&b| depth(hand, b));
    for &b in &order {
        let body = &tree.bodies[b];
        let moved = hand.owner[b].is_some();
        if !moved {
            link_of[b] = Some((palm, palm_poses[b]));
            continue;
        }
        let parent = body.parent.and_then(|p| link_of[p]);
        let Some((parent_link, parent_in_link)) = parent else {
            return Err(SimError::InvalidPlan(format!(
                "the body `{}` hangs from no body of the model",
                body.name
            )));
        };
        match body.joints[..] {
            [] => link_of[b] = Some((parent_link, parent_in_link * body.parent_from_body)),
            [j] => {
                let joint = &tree.joints[j];
                let rb = world.insert_body(
                    RigidBodyBuilder::dynamic()
                        .pose(palm_poses[b])
                        .can_sleep(false)
                        .additional_mass_properties(MassProperties::new(
                            DVec3::ZERO,
                            LINK_MASS_KG,
                            DVec3::splat(LINK_INERTIA),
                        )),
                );
                // The hinge's frame: x along its axis, at its anchor (in the body's frame).
                let axis_frame = DPose3::from_parts(
                    joint.anchor_m,
                    DQuat::from_rotation_arc(DVec3::X, joint.axis.normalize()),
                );
                let frame1 = parent_in_link * body.parent_from_body * axis_frame;
                let (lo, hi) = joint.range_rad.map_or((-PI, PI), |r| {
                    (r.min - joint.reference_rad, r.max - joint.reference_rad)
                });
                let built = GenericJointBuilder::new(JointAxesMask::LOCKED_REVOLUTE_AXES)
                    .local_frame1(frame1)
                    .local_frame2(axis_frame)
                    .limits(JointAxis::AngX, [lo, hi])
                    .motor_model(JointAxis::AngX, MotorModel::ForceBased)
                    .motor_position(
                        JointAxis::AngX,
                        first.q_rad[j] - joint.reference_rad,
                        options.kp_nm_per_rad,
                        options.kv_nms_per_rad,
                    )
                    .contacts_enabled(false)
                    .build();
                let handle = world
                    .multibody_joints
                    .insert(parent_link, rb, built, true)
                    .ok_or_else(|| SimError::InvalidPlan("multibody joint refused".into()))?;
                joints.push((j, handle));
                link_of[b] = Some((rb, DPose3::IDENTITY));
            }
            _ => {
                return Err(SimError::InvalidPlan(format!(
                    "the body `{}` has {} hinges; a finger body with more than one is not \
                     simulated yet",
                    body.name,
                    body.joints.len()
                )))
            }
        }
    }
    // The colliders: the model's primitive geoms and meshes' convex hulls (as MuJoCo collides
    // with a mesh), and the semi-balls.
    for geom in tree.geoms.iter().filter(|g| g.collides) {
        let Some((rb, body_in_link)) = link_of[geom.body] else {
            continue;
        };
        let pose = body_in_link * geom.body_from_geom;
        let collider = match (&geom.shape, geom.shape.primitive()) {
            (_, Some(shape)) => crate::world::placed_collider(&shape, pose),
            (handplan::tree::GeomShape::Hull { points_m, .. }, None) => {
                match ColliderBuilder::convex_hull(points_m) {
                    Some(hull) => hull.position(pose),
                    None => continue,
                }
            }
            _ => continue,
        };
        world.insert_collider(hand_collider(collider), Some(rb));
    }
    let mut tips = Vec::with_capacity(hand.fingers.len());
    for f in &hand.fingers {
        let Some((rb, body_in_link)) = link_of[f.tip_body] else {
            return Err(SimError::InvalidPlan(format!("no link for `{}`", f.name)));
        };
        let centre = body_in_link.transform_point(f.tip_point_m);
        world.insert_collider(
            hand_collider(ColliderBuilder::ball(f.tip_radius_m).translation(centre)),
            Some(rb),
        );
        tips.push((rb, centre));
    }
    // The initial posture.
    set_displacements(&mut world, &joints, tree, &first.q_rad);

    let center = DVec3::from_array(plan.ball.center_m);
    let ball = world.insert_body(
        RigidBodyBuilder::kinematic_position_based()
            .translation(center)
            .can_sleep(false),
    );
    world.insert_collider(
        ColliderBuilder::ball(plan.ball.radius_m)
            .mass(plan.ball.mass_kg)
            .friction(plan.ball.friction)
            .friction_combine_rule(CoefficientCombineRule::Min)
            .collision_groups(InteractionGroups::new(
                ball_group,
                Group::ALL,
                InteractionTestMode::And,
            )),
        Some(ball),
    );

    let shares = if plan.grasp.grip_shares.len() == tips.len() {
        plan.grasp.grip_shares.clone()
    } else {
        vec![1.0; tips.len()]
    };
    let grip_level = |t: f64| {
        let ramp_in = grasp1 - 0.2 * (grasp1 - grasp0);
        let ramp_out = return0 + 0.2 * (return1 - return0);
        if t < ramp_in || t > ramp_out {
            0.0
        } else if t < grasp1 {
            (t - ramp_in) / (grasp1 - ramp_in)
        } else if t <= return0 {
            1.0
        } else {
            1.0 - (t - return0) / (ramp_out - return0)
        }
    };
    let times: Vec<f64> = plan.samples.iter().map(|s| s.t).collect();
    let end = return0;
    let steps = (end / options.dt_s).round() as usize;
    let (mut released, mut released_at) = (false, DQuat::IDENTITY);
    let (mut max_offset, mut final_offset, mut turn) = (0.0f64, 0.0f64, 0.0f64);
    let mut final_rotation = DQuat::IDENTITY;
    let (mut held, mut why) = (true, String::new());
    let mut tip_error: Option<f64> = None;
    let hold_sample = plan.samples.iter().find(|s| s.t >= hold0).unwrap_or(first);
    let mut q = vec![0.0; tree.joints.len()];
    for step in 0..steps {
        let t = step as f64 * options.dt_s;
        interpolate(plan, &times, t + options.dt_s, &mut q);
        for &(j, handle) in &joints {
            if let Some((mb, link)) = world.multibody_joints.get_mut(handle) {
                if let Some(link) = mb.link_mut(link) {
                    link.joint.data.set_motor(
                        JointAxis::AngX,
                        q[j] - tree.joints[j].reference_rad,
                        0.0,
                        options.kp_nm_per_rad,
                        options.kv_nms_per_rad,
                    );
                }
            }
        }
        let level = grip_level(t) * options.grip_n;
        for ((rb, centre), share) in tips.iter().zip(&shares) {
            if let Some(body) = world.bodies.get_mut(*rb) {
                body.reset_forces(false);
                body.reset_torques(false);
                let point = *body.position() * *centre;
                let inward = (center - point).normalize_or_zero();
                if level > 0.0 {
                    body.add_force_at_point(inward * level * share, point, true);
                }
            }
        }
        if !released && t >= grasp1 {
            if let Some(b) = world.bodies.get_mut(ball) {
                b.set_body_type(RigidBodyType::Dynamic, true);
                b.set_linvel(DVec3::ZERO, true);
                b.set_angvel(DVec3::ZERO, true);
                released_at = b.position().rotation;
            }
            released = true;
        }
        world.step();
        let now = t + options.dt_s;
        if released && now >= watch0 {
            if tip_error.is_none() && now >= hold0 {
                let error = tips
                    .iter()
                    .zip(&hold_sample.tips_m)
                    .filter_map(|((rb, centre), planned)| {
                        let body = world.bodies.get(*rb)?;
                        Some((*body.position() * *centre - DVec3::from_array(*planned)).length())
                    })
                    .fold(0.0, f64::max);
                tip_error = Some(error);
            }
            let Some(b) = world.bodies.get(ball) else {
                break;
            };
            let offset = (b.position().translation - center).length();
            if !offset.is_finite() {
                (held, why) = (false, format!("the simulation diverged at t = {now:.3} s"));
                break;
            }
            max_offset = max_offset.max(offset);
            final_offset = offset;
            turn = turn.max(
                b.position()
                    .rotation
                    .angle_between(released_at)
                    .to_degrees(),
            );
            final_rotation = b.position().rotation * released_at.inverse();
            if held && offset > HOLD_DISTANCE_M {
                (held, why) = (
                    false,
                    format!(
                        "the ball left its place by {:.1} mm at t = {now:.3} s",
                        offset * 1e3
                    ),
                );
            }
        }
    }
    if held && final_offset > END_DISTANCE_M {
        (held, why) = (
            false,
            format!(
                "the ball ended the hold {:.1} mm off its place",
                final_offset * 1e3
            ),
        );
    }
    // The turn the plan asks for (palm frame: the simulation's palm is the world's frame).
    let turn_error_deg = plan.turn.map(|t| {
        let planned = DQuat::from_axis_angle(DVec3::from_array(t.axis), t.angle_rad);
        final_rotation.angle_between(planned).to_degrees()
    });
    if let Some(error) = turn_error_deg {
        if held && error > TURN_TOLERANCE_DEG {
            (held, why) = (
                false,
                format!(
                    "the ball ended {error:.2} deg from the turned orientation the plan asks for \
                     (tolerance {TURN_TOLERANCE_DEG} deg)"
                ),
            );
        }
    }
    Ok(ChainHold {
        held,
        why,
        turn_error_deg,
        max_offset_mm: max_offset * 1e3,
        final_offset_mm: final_offset * 1e3,
        turn_deg: turn,
        tip_error_mm: tip_error.unwrap_or(f64::NAN) * 1e3,
        real_time_factor: started.elapsed().as_secs_f64() / end.max(1e-9),
    })
}

/// How many bodies lie above `b`.
fn depth(hand: &ChainHand, b: usize) -> usize {
    let mut n = 0;
    let mut current = hand.tree.bodies[b].parent;
    while let Some(p) = current {
        n += 1;
        current = hand.tree.bodies[p].parent;
    }
    n
}

/// The plan's joints at time `t`, linearly interpolated between samples.
fn interpolate(plan: &ChainPlan, times: &[f64], t: f64, q: &mut [f64]) {
    let k = times.partition_point(|&s| s <= t).clamp(1, times.len() - 1) - 1;
    let (a, b) = (&plan.samples[k], &plan.samples[k + 1]);
    let s = ((t - a.t) / (b.t - a.t).max(1e-12)).clamp(0.0, 1.0);
    for (i, v) in q.iter_mut().enumerate() {
        *v = a.q_rad[i] + (b.q_rad[i] - a.q_rad[i]) * s;
    }
}

/// Puts every hinge at `q` before the first step.
fn set_displacements(
    world: &mut PhysicsWorld,
    joints: &[(usize, MultibodyJointHandle)],
    tree: &handplan::tree::KinematicTree,
    q: &[f64],
) {
    let mut roots: Vec<MultibodyJointHandle> = Vec::new();
    for &(j, handle) in joints {
        let Some((mb, link)) = world.multibody_joints.get_mut(handle) else {
            continue;
        };
        mb.forward_kinematics(&world.bodies, true);
        let Some(id) = mb.link(link).map(|l| l.assembly_id()) else {
            continue;
        };
        let mut disp = vec![0.0; mb.ndofs()];
        disp[id] = q[j] - tree.joints[j].reference_rad;
        mb.apply_displacements(&disp);
        roots.push(handle);
    }
    for handle in roots {
        if let Some((mb, _)) = world.multibody_joints.get_mut(handle) {
            mb.forward_kinematics(&world.bodies, true);
            mb.update_rigid_bodies(&mut world.bodies, true);
        }
    }
}
