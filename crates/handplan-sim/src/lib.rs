//! # handplan-sim
//!
//! Physics validation of a [`handplan::plan::Plan`]: does the hand really hold and move the ball?
//!
//! * [`simulate`] replays a plan on the hand with rapier3d-f64: every finger a chain of four
//!   revolute joints in one reduced-coordinates multibody rooted on the fixed palm, each joint driven
//!   by a force-based position motor (N m/rad, N m s/rad) towards the plan's joints (linearly
//!   interpolated between samples), `theta4`'s target being `coupling * theta3`; the ball a dynamic
//!   sphere under gravity. It reports whether the ball is held, the object pose error against the
//!   plan, the grip forces, every interference (finger-finger, finger-palm) and the rotation that
//!   the compliant contacts actually achieved. See [`SimReport`].
//! * [`mjcf::export`] writes the same hand (and ball) as a MuJoCo MJCF model, for the cross-check
//!   of `tools/mujoco_replay.py`.
//!
//! Units are SI everywhere except where a field's name says `_mm` or `_deg`.

#![warn(missing_docs)]

pub mod chain;
mod feedback;
pub mod mjcf;
mod world;

use std::time::Instant;

use glam::{DMat3, DMat4, DQuat, DVec3};
use handplan::grasp::grip::balanced_grip;
use handplan::hand::RowMajor4;
use handplan::plan::schedule::phase_at_time;
use handplan::plan::{PhaseKind, Plan};
use handplan::{Hand, JointDrive};
use rapier3d_f64::glamx::DPose3;
use serde::{Deserialize, Serialize};

pub use world::{BodyRole, SimWorld};

/// Errors of [`simulate`].
#[derive(Debug, thiserror::Error)]
pub enum SimError {
    /// The plan and the hand disagree, or the plan is empty.
    #[error("invalid plan: {0}")]
    InvalidPlan(String),
    /// An option is out of its domain.
    #[error("invalid option `{field}`: {reason}")]
    InvalidOption {
        /// The option's name.
        field: String,
        /// Why.
        reason: String,
    },
    /// The simulation produced a non-finite state.
    #[error("the simulation diverged at t = {time_s} s: {reason}")]
    Diverged {
        /// Simulated time (s).
        time_s: f64,
        /// What was non-finite.
        reason: String,
    },
}

/// Simulation settings. [`SimOptions::default`] gives the values the issue asks for.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct SimOptions {
    /// Physics step (s). Default 1 ms.
    pub dt_s: f64,
    /// Position-motor stiffness of every joint (N m/rad), overriding the hand file's
    /// `joint_stiffness_nm_per_rad`. Default `None`: the hand's (10 on the BH-4).
    pub stiffness_nm_per_rad: Option<f64>,
    /// Position-motor damping of every joint (N m s/rad), overriding the hand file's
    /// `joint_damping_nms_per_rad`. Default `None`: the hand's (0.1 on the BH-4).
    pub damping_nms_per_rad: Option<f64>,
    /// Largest torque a motor may apply (N m). Default: unbounded.
    pub max_torque_nm: Option<f64>,
    /// Ball mass (kg). Default 0.1.
    pub ball_mass_kg: f64,
    /// Ball friction coefficient (the pair uses the smaller of ball and finger). Default 1.0.
    pub ball_friction: f64,
    /// Finger (link and tip) friction coefficient. Default 1.0.
    pub finger_friction: f64,
    /// Ball restitution. Default 0.
    pub ball_restitution: f64,
    /// Whether the ball exists at all (false: the fingers move in empty space, for interference
    /// checks). Default true.
    pub with_ball: bool,
    /// Density of the finger links (kg/m^3), from their capsules and tip spheres. Default 1000.
    pub link_density_kg_m3: f64,
    /// |g| (m/s^2), along world -z. Default 9.81.
    pub gravity_m_s2: f64,
    /// The palm's pose in the world, row-major 4x4. Default: palm facing down (palm +z is world
    /// -z: a rotation of 180 deg about x), so that gravity pulls the ball out of the hand.
    pub world_from_palm: RowMajor4,
    /// The ball is held by a kinematic support (it stays at its planned pose) until this time (s);
    /// `None`: the end of the `grasp` phase.
    pub support_until_s: Option<f64>,
    /// Stop after this phase (`approach`, `grasp`, `operate`, `return`). Default `return` (the whole
    /// plan).
    pub until_phase: String,
    /// A grasping tip's semi-ball surface may leave the ball's surface by at most this (m) while the
    /// ball is held. Default 4 mm.
    pub contact_tolerance_m: f64,
    /// The ball must end the manipulation within this distance (m) of its planned position:
    /// held means the operation was done, not only that the ball is still in the hand.
    /// Default 1 mm.
    pub final_position_tolerance_m: f64,
    /// ... and within this angle (deg) of its planned orientation. Default 1 deg.
    pub final_rotation_tolerance_deg: f64,
    /// The ball has fallen when its centre is this far (m) from the planned one. Default 20 mm.
    pub fall_distance_m: f64,
    /// Rapier's `length_unit`. Default 0.1 (objects of about 10 cm).
    pub length_unit: f64,
    /// Rapier's solver iterations per step. Default 4.
    pub solver_iterations: usize,
    /// Keep the per-sample series in the report. Default true.
    pub keep_series: bool,
    /// Contact softness: natural frequency (Hz) of rapier's soft contact constraints. Default 300:
    /// rapier's own default (30 Hz, damping ratio 10, made for piles) lets the tips sink 1-1.5 mm
    /// into the ball under a 1 N grip; 300 Hz with ratio 1 keeps it near 0.02-0.07 mm.
    pub contact_frequency_hz: f64,
    /// Contact softness: damping ratio. Default 1 (rapier's default is 10).
    pub contact_damping_ratio: f64,
    /// Give each motor the plan's joint velocity as its velocity target, so that the damping acts
    /// on the velocity error (PD tracking) instead of braking the motion. Default true.
    pub velocity_feedforward: bool,
    /// The grip: every grasping finger pushes its semi-ball towards the planned ball centre with
    /// this force (N), the joint torque `J^T f` a grasp controller adds to its position servo. It
    /// ramps in over the last 20% of `grasp`, holds through `operate` and ramps out over the first
    /// 20% of `return`. Default 1 N.
    pub grip_force_n: f64,
    /// Ball-pose feedback: start every stroke from the ball's measured pose, as a hand that
    /// senses it would (see `feedback.rs`); the plan runs open loop without it. Default false.
    pub pose_feedback: bool,
    /// Grip force feedback: regulate each finger's grip on its measured contact normal force
    /// (`feedback::GripRegulator`), as a hand with fingertip force sensing would; without it the
    /// grip is feed-forward on the position servo. Default false.
    pub grip_feedback: bool,
}

impl Default for SimOptions {
    fn default() -> Self {
        SimOptions {
            dt_s: 1e-3,
            stiffness_nm_per_rad: None,
            damping_nms_per_rad: None,
            max_torque_nm: None,
            ball_mass_kg: 0.1,
            ball_friction: 1.0,
            finger_friction: 1.0,
            ball_restitution: 0.0,
            with_ball: true,
            link_density_kg_m3: 1000.0,
            gravity_m_s2: 9.81,
            world_from_palm: PALM_DOWN,
            support_until_s: None,
            until_phase: "return".to_string(),
            contact_tolerance_m: 4e-3,
            final_position_tolerance_m: 1e-3,
            final_rotation_tolerance_deg: 1.0,
            fall_distance_m: 0.02,
            length_unit: 0.1,
            solver_iterations: 4,
            keep_series: true,
            contact_frequency_hz: 300.0,
            contact_damping_ratio: 1.0,
            velocity_feedforward: true,
            grip_force_n: 1.0,
            pose_feedback: false,
            grip_feedback: false,
        }
    }
}

impl SimOptions {
    /// The defaults with the plan's physics setup (from its task): the object's mass, friction
    /// and restitution, and the palm's pose in the world.
    ///
    /// ```
    /// use handplan::{planner::plan, task::Task, Hand};
    /// use handplan_sim::SimOptions;
    /// let mut task = Task::ball();
    /// task.physics.object_mass_kg = 0.05;
    /// let o = SimOptions::for_plan(&plan(&task, &Hand::bh4()).unwrap());
    /// assert_eq!(o.ball_mass_kg, 0.05);
    /// assert_eq!(o.world_from_palm, handplan_sim::PALM_DOWN);
    /// ```
    pub fn for_plan(plan: &Plan) -> SimOptions {
        let setup = &plan.physics;
        SimOptions {
            ball_mass_kg: setup.object_mass_kg,
            ball_friction: setup.object_friction,
            ball_restitution: setup.object_restitution,
            world_from_palm: setup.world_from_palm,
            grip_force_n: plan.grip.force_n,
            ..SimOptions::default()
        }
    }

    /// Every finger's joint drives: the hand file's, with this run's overrides applied.
    ///
    /// ```
    /// use handplan::Hand;
    /// use handplan_sim::SimOptions;
    /// let hand = Hand::bh4();
    /// let stiff = SimOptions { stiffness_nm_per_rad: Some(20.0), ..Default::default() };
    /// let drives = stiff.drives(&hand);
    /// assert_eq!(drives[0].stiffness_nm_per_rad, [20.0; 4]);
    /// assert_eq!(drives[0].damping_nms_per_rad, [0.1; 4]);
    /// ```
    pub fn drives(&self, hand: &Hand) -> Vec<JointDrive> {
        hand.fingers
            .iter()
            .map(|m| {
                let mut d = m.finger.geometry().drive;
                if let Some(k) = self.stiffness_nm_per_rad {
                    d.stiffness_nm_per_rad = [k; 4];
                }
                if let Some(b) = self.damping_nms_per_rad {
                    d.damping_nms_per_rad = [b; 4];
                }
                d
            })
            .collect()
    }
}

/// The palm facing down: 180 deg about world x (the task's default, [`handplan::task::PALM_DOWN`]).
pub use handplan::task::PALM_DOWN;

/// The palm facing sideways: its normal (+z) along world +x, fingers pointing sideways, gravity
/// along the palm's -x (in the contact plane of a grasp around the palm normal).
pub const PALM_SIDEWAYS: RowMajor4 = [
    [0.0, 0.0, 1.0, 0.0],
    [0.0, 1.0, 0.0, 0.0],
    [-1.0, 0.0, 0.0, 0.0],
    [0.0, 0.0, 0.0, 1.0],
];

/// The palm facing up (identity).
pub const PALM_UP: RowMajor4 = [
    [1.0, 0.0, 0.0, 0.0],
    [0.0, 1.0, 0.0, 0.0],
    [0.0, 0.0, 1.0, 0.0],
    [0.0, 0.0, 0.0, 1.0],
];

/// The object pose error at one plan sample.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PoseErrorSample {
    /// Time (s).
    pub t: f64,
    /// |simulated - planned| ball centre (mm), palm frame.
    pub position_mm: f64,
    /// Angle of the rotation from the planned to the simulated orientation (deg).
    pub rotation_deg: f64,
}

/// Grip forces of one finger on the ball in one phase.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FingerForces {
    /// Finger name.
    pub finger: String,
    /// Whether the plan uses this finger to grasp.
    pub grasping: bool,
    /// Steady normal force (N): the median over the last 80% of the phase of the per-step sum of
    /// normal contact impulses / dt (the median filters the solver's step-to-step noise).
    pub normal_n: f64,
    /// Steady friction force (N), likewise from the tangent impulses.
    pub friction_n: f64,
    /// Friction / normal of the steady values (0 when there is no normal force).
    pub friction_ratio: f64,
    /// Share of the phase's steps (last 80%) in which this finger touched the ball.
    pub contact_share: f64,
}

/// One finger's contact force on the ball over time: the mean over the physics steps since the
/// previous plan sample, at every plan sample simulated (what `handplan plot` draws).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ForceSeries {
    /// Finger name.
    pub finger: String,
    /// Plan sample times (s).
    pub t: Vec<f64>,
    /// Normal force (N).
    pub normal_n: Vec<f64>,
    /// Friction force magnitude (N).
    pub friction_n: Vec<f64>,
}

/// The grip in one phase.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PhaseForces {
    /// `grasp` or `operate`.
    pub phase: String,
    /// Every finger.
    pub fingers: Vec<FingerForces>,
}

/// A contact that should not happen: finger-finger, finger-palm or finger-world (a box of the
/// world: the table, an obstacle).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Interference {
    /// `finger-finger`, `finger-palm` or `finger-world`.
    pub kind: String,
    /// The two bodies, e.g. `["thumb/link4", "middle/link4"]`.
    pub pair: [String; 2],
    /// First and last time in contact (s).
    pub first_s: f64,
    /// Last time in contact (s).
    pub last_s: f64,
    /// Deepest penetration seen (mm, >= 0).
    pub max_depth_mm: f64,
    /// Time of the deepest penetration (s).
    pub max_depth_at_s: f64,
    /// Steps in contact.
    pub steps: usize,
}

/// Commanded vs achieved object rotation over `operate`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RotationCheck {
    /// The plan's rotation of the object from the start to the end of `operate` (deg).
    pub commanded_deg: f64,
    /// The simulated one (deg), same definition.
    pub achieved_deg: f64,
    /// commanded - achieved (deg): what the compliant contacts lost by rolling and slipping.
    pub gap_deg: f64,
    /// The plan's translation of the object over `operate` (mm).
    pub commanded_translation_mm: f64,
    /// The simulated one (mm).
    pub achieved_translation_mm: f64,
}

/// What [`simulate`] found.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SimReport {
    /// The ball stayed in the hand through `grasp` and `operate` (every grasping tip within
    /// `contact_tolerance_m` of its surface once the support is gone, never fallen) and ended
    /// `operate` within `final_position_tolerance_m` of the planned position; a hand on an arm
    /// also held it through the carry to the end of `lower` and put it down within
    /// [`PLACE_TOLERANCE_M`] of the place point.
    pub held: bool,
    /// Why `held` is false (empty when it is true).
    pub held_failures: Vec<String>,
    /// When the kinematic support let the ball go (s).
    pub support_released_s: f64,
    /// |simulated - planned| ball position at the end of `operate` (mm).
    pub final_position_error_mm: f64,
    /// |simulated - planned| ball orientation at the end of `operate` (deg).
    pub final_rotation_error_deg: f64,
    /// The largest position error during `grasp` + `operate` (mm).
    pub max_position_error_mm: f64,
    /// The largest rotation error during `grasp` + `operate` (deg).
    pub max_rotation_error_deg: f64,
    /// The largest distance of a grasping tip's surface from the ball's surface while unsupported
    /// and in `grasp` or `operate` (mm; negative: pressed in).
    pub max_tip_gap_mm: f64,
    /// The smallest such distance (mm; negative: the deepest penetration of a tip into the ball).
    pub min_tip_gap_mm: f64,
    /// Every finger's tip-to-ball surface distance at the end of `operate` (mm).
    pub final_tip_gaps_mm: Vec<f64>,
    /// Every finger's tip-centre distance from its planned position at the end of `operate` (mm):
    /// the finger's compliance under the grip load.
    pub final_tip_tracking_mm: Vec<f64>,
    /// The pose error at every plan sample that was simulated (empty without `keep_series`).
    pub pose_error: Vec<PoseErrorSample>,
    /// Grip forces in `grasp` and `operate`.
    pub forces: Vec<PhaseForces>,
    /// Every finger's force on the ball at every plan sample (empty without `keep_series`).
    pub force_series: Vec<ForceSeries>,
    /// Finger-finger, finger-palm and finger-world-box contacts.
    pub interference: Vec<Interference>,
    /// Commanded vs achieved rotation over `operate`.
    pub rotation: Option<RotationCheck>,
    /// The largest |commanded - achieved| joint angle during `grasp` + `operate` (deg).
    pub max_joint_tracking_error_deg: f64,
    /// One line: held or not, and the main numbers.
    pub verdict: String,
    /// Wall-clock time of the simulation (s). Not written into files (a plan simulated twice
    /// is the same file); the command line prints it.
    #[serde(skip_serializing)]
    pub wall_time_s: f64,
    /// Simulated time (s).
    pub simulated_s: f64,
    /// Physics steps taken.
    pub steps: usize,
    /// The strokes rolled from the measured ball ([`SimOptions::pose_feedback`]; 0 without).
    pub feedback_strokes: usize,
    /// A hand on an arm: how far (mm) the object's centre is from the plan's place point once
    /// the hand has let it go and backed off (the end of `release`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub placement_error_mm: Option<f64>,
    /// The same at the simulation's last step: the object left on its box rolls on (rapier has
    /// no rolling resistance), so this drifts from the placement.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub placement_error_at_end_mm: Option<f64>,
}

/// Above this turn rate (rad/s) of the palm while the arm carries the object, the verdict says
/// that the rotating frame's forces were left out.
pub const CARRIED_TURN_RATE_RAD_S: f64 = 0.05;

/// How far (m) a hand on an arm may put the object down from its place point.
pub const PLACE_TOLERANCE_M: f64 = 0.002;

/// A row-major 4x4 as (rotation, translation).
pub(crate) fn split_pose(rows: &RowMajor4) -> (DQuat, DVec3) {
    let m = DMat4::from_cols_array_2d(rows).transpose();
    let r = DMat3::from_mat4(m);
    (DQuat::from_mat3(&r).normalize(), m.w_axis.truncate())
}

/// The most physics steps one simulation may take (about an hour of wall time at the demo's
/// speed): a step size that would need more is refused before anything runs.
pub const MAX_STEPS: usize = 20_000_000;

/// The physics step sizes (s) a simulation accepts: below 10 us the steps are wasted, above
/// 10 ms the fingers' servos and contacts are not resolved at all.
pub const STEP_RANGE_S: (f64, f64) = (1e-5, 1e-2);

fn check_options(o: &SimOptions) -> Result<(), SimError> {
    let bad = |field: &str, reason: &str| {
        Err(SimError::InvalidOption {
            field: field.into(),
            reason: reason.into(),
        })
    };
    let (shortest, longest) = STEP_RANGE_S;
    if !(o.dt_s >= shortest && o.dt_s <= longest) {
        return bad(
            "dt_s",
            &format!(
                "{} s is outside [{shortest}, {longest}] s: shorter steps are wasted, longer \
                 ones do not resolve the servos and contacts",
                handplan::error::num(o.dt_s)
            ),
        );
    }
    use handplan::error::num;
    // (field, value, strictly positive?, largest accepted): far beyond any hand, near enough
    // that the engine's numbers stay finite.
    let ranges = [
        ("ball_mass_kg", o.ball_mass_kg, true, 1e3),
        ("link_density_kg_m3", o.link_density_kg_m3, true, 1e5),
        ("length_unit", o.length_unit, true, 1e3),
        ("contact_tolerance_m", o.contact_tolerance_m, true, 1.0),
        (
            "final_position_tolerance_m",
            o.final_position_tolerance_m,
            true,
            1.0,
        ),
        ("fall_distance_m", o.fall_distance_m, true, 10.0),
        ("contact_frequency_hz", o.contact_frequency_hz, true, 1e6),
        ("contact_damping_ratio", o.contact_damping_ratio, true, 1e3),
        (
            "stiffness_nm_per_rad",
            o.stiffness_nm_per_rad.unwrap_or(0.0),
            false,
            handplan::finger::MAX_STIFFNESS_NM_PER_RAD,
        ),
        (
            "damping_nms_per_rad",
            o.damping_nms_per_rad.unwrap_or(0.0),
            false,
            handplan::finger::MAX_DAMPING_NMS_PER_RAD,
        ),
        ("ball_friction", o.ball_friction, false, 10.0),
        ("finger_friction", o.finger_friction, false, 10.0),
        ("ball_restitution", o.ball_restitution, false, 1.0),
        ("gravity_m_s2", o.gravity_m_s2, false, 1e3),
        ("grip_force_n", o.grip_force_n, false, 1e3),
    ];
    for (name, v, positive, max) in ranges {
        let low_ok = if positive { v > 0.0 } else { v >= 0.0 };
        if !(v.is_finite() && low_ok && v <= max) {
            let low = if positive { "> 0" } else { ">= 0" };
            return bad(
                name,
                &format!("{} must be finite, {low} and at most {}", num(v), num(max)),
            );
        }
    }
    if handplan::hand::pose_from_row_major(&o.world_from_palm).is_none() {
        return bad("world_from_palm", "not a rigid transform");
    }
    if !handplan::plan::PHASE_NAMES.contains(&o.until_phase.as_str()) {
        return bad("until_phase", "must be approach, grasp, operate or return");
    }
    if o.solver_iterations == 0 {
        return bad("solver_iterations", "must be >= 1");
    }
    Ok(())
}

fn check_plan(plan: &Plan, hand: &Hand) -> Result<(), SimError> {
    let invalid = |s: String| Err(SimError::InvalidPlan(s));
    if plan.samples.len() < 2 {
        return invalid("fewer than two samples".into());
    }
    for (i, s) in plan.samples.iter().enumerate() {
        if s.fingers.len() != hand.fingers.len() {
            return invalid(format!(
                "sample {i} has {} fingers, the hand {}",
                s.fingers.len(),
                hand.fingers.len()
            ));
        }
        if i > 0 && s.t.partial_cmp(&plan.samples[i - 1].t) != Some(std::cmp::Ordering::Greater) {
            return invalid(format!("sample times are not increasing at sample {i}"));
        }
    }
    if plan.span_of(PhaseKind::Grasp).is_none() || plan.manipulation_span().is_none() {
        return invalid("no `grasp` phase or no phase that operates the object".into());
    }
    Ok(())
}

/// The span of the phases of a kind named as `until_phase` is (`approach`, `grasp`, `operate`,
/// `return`): from the first such phase's start to the last one's end, `operate` spanning the
/// whole manipulation (every stroke and re-placement of a gait).
fn phase_span(plan: &Plan, name: &str) -> (f64, f64) {
    let kind = match name {
        "approach" => PhaseKind::Approach,
        "grasp" => PhaseKind::Grasp,
        "operate" => return plan.manipulation_span().unwrap_or((0.0, 0.0)),
        _ => PhaseKind::Return,
    };
    let mut of_kind = plan.phases.iter().filter(|p| p.kind == kind);
    match (
        of_kind.next(),
        plan.phases.iter().rev().find(|p| p.kind == kind),
    ) {
        (Some(first), Some(last)) => (first.start_s, last.end_s),
        _ => (0.0, 0.0),
    }
}

/// Which fingers hold the object at `t`, by the phase that holds `t`.
fn holding_at(plan: &Plan, t: f64, fingers: usize) -> Vec<bool> {
    phase_at_time(&plan.phases, t).map_or_else(|| vec![false; fingers], |p| p.holding.clone())
}

fn median(values: &mut [f64]) -> f64 {
    if values.is_empty() {
        return 0.0;
    }
    values.sort_by(f64::total_cmp);
    let n = values.len();
    if n % 2 == 1 {
        values[n / 2]
    } else {
        0.5 * (values[n / 2 - 1] + values[n / 2])
    }
}

/// Joint velocity targets at time `t`: the slope of the plan's segment that holds `t` (zero
/// outside the plan).
pub fn joint_rates_at(plan: &Plan, t: f64) -> Vec<[f64; 4]> {
    let s = &plan.samples;
    let k = s.partition_point(|x| x.t <= t);
    if k == 0 || k >= s.len() {
        return vec![[0.0; 4]; s[0].fingers.len()];
    }
    let (a, b) = (&s[k - 1], &s[k]);
    let dt = b.t - a.t;
    a.fingers
        .iter()
        .zip(&b.fingers)
        .map(|(fa, fb)| std::array::from_fn(|j| (fb.joints_rad[j] - fa.joints_rad[j]) / dt))
        .collect()
}

/// The arm of a plan of a hand on an arm (`None` for a hand alone).
pub(crate) fn plan_arm(plan: &Plan) -> Result<Option<handplan::arm::Arm>, SimError> {
    plan.arm
        .as_ref()
        .map(|a| {
            handplan::arm::Arm::from_model(&a.model, "the plan's arm")
                .map_err(|e| SimError::InvalidPlan(e.to_string()))
        })
        .transpose()
}

/// For a hand on an arm simulated in the palm's frame (`world_from_palm` is where the
/// simulation holds the palm): where the real world is in the simulation's frame at `t`, so
/// that the palm is where the arm puts it. The identity without an arm.
pub(crate) fn arm_frame(plan: &Plan, world_from_palm: DPose3, t: f64) -> Result<DPose3, SimError> {
    let Some(arm) = plan_arm(plan)? else {
        return Ok(DPose3::IDENTITY);
    };
    Ok(match arm_joints_at(plan, t) {
        Some(q) => world_from_palm * arm.forward(&q).inverse(),
        None => DPose3::IDENTITY,
    })
}

/// The arm's joints at time `t`, linearly interpolated between samples (`None` without an arm).
pub fn arm_joints_at(plan: &Plan, t: f64) -> Option<handplan::arm::ArmJoints> {
    let s = &plan.samples;
    let k = s.partition_point(|x| x.t <= t);
    let (a, b) = (&s[k.saturating_sub(1)], &s[k.min(s.len() - 1)]);
    let (qa, qb) = (a.arm_rad?, b.arm_rad?);
    let w = if b.t > a.t {
        ((t - a.t) / (b.t - a.t)).clamp(0.0, 1.0)
    } else {
        0.0
    };
    Some(std::array::from_fn(|j| qa[j] + (qb[j] - qa[j]) * w))
}

/// Joint targets at time `t`: the plan's joints linearly interpolated between samples.
pub fn joints_at(plan: &Plan, t: f64) -> Vec<[f64; 4]> {
    let s = &plan.samples;
    let k = s.partition_point(|x| x.t <= t);
    if k == 0 {
        return s[0].fingers.iter().map(|f| f.joints_rad).collect();
    }
    if k >= s.len() {
        return s[s.len() - 1]
            .fingers
            .iter()
            .map(|f| f.joints_rad)
            .collect();
    }
    let (a, b) = (&s[k - 1], &s[k]);
    let w = ((t - a.t) / (b.t - a.t)).clamp(0.0, 1.0);
    a.fingers
        .iter()
        .zip(&b.fingers)
        .map(|(fa, fb)| handplan::trajectory::lerp4(&fa.joints_rad, &fb.joints_rad, w))
        .collect()
}

/// The grip force of every finger at `t` (palm frame): along the inward surface normal at the
/// planned semi-ball centre (on the ball: towards the planned ball centre), for the fingers the plan's grip schedule
/// weighs at `t`; `magnitude` is the mean of a fully pressing finger, the shares from
/// [`balanced_grip`] (the closest to the weights that squeezes without pushing).
fn grip_forces_at(plan: &Plan, t: f64, magnitude: f64) -> Vec<DVec3> {
    let s = &plan.samples;
    let k = s.partition_point(|x| x.t <= t).clamp(1, s.len()) - 1;
    let sample = &s[k];
    let (rotation, centre) = split_pose(&sample.object_pose);
    let pose = DPose3::from_parts(centre, rotation);
    let weights = plan.grip.weights_at(t, sample.fingers.len());
    let inward: Vec<DVec3> = sample
        .fingers
        .iter()
        .zip(&weights)
        .map(|(f, &w)| {
            if w > 0.0 && plan.object.is_sphere() {
                (centre - DVec3::from_array(f.tip_m)).normalize_or_zero()
            } else if w > 0.0 {
                -plan
                    .object
                    .surface_normal(&pose, DVec3::from_array(f.tip_m))
            } else {
                DVec3::ZERO
            }
        })
        .collect();
    let shares = balanced_grip(&inward, &weights);
    inward
        .iter()
        .zip(shares)
        .map(|(u, a)| *u * (a * magnitude))
        .collect()
}

/// Per-step record of the grip of every finger.
struct StepForces {
    t: f64,
    normal: Vec<f64>,
    friction: Vec<f64>,
}

/// Simulates `plan` on `hand`; see the crate documentation and [`SimReport`].
pub fn simulate(plan: &Plan, hand: &Hand, options: &SimOptions) -> Result<SimReport, SimError> {
    let started = Instant::now();
    check_options(options)?;
    check_plan(plan, hand)?;
    let (grasp_start, grasp_end) = phase_span(plan, "grasp");
    let (operate_start, operate_end) = phase_span(plan, "operate");
    let end_time = phase_span(plan, &options.until_phase)
        .1
        .min(plan.samples.last().map_or(0.0, |s| s.t));
    let arm = plan_arm(plan)?;
    // On an arm the object rests on its box, supported (kinematically where it lies in the
    // world) until the grasp closes, as a hand alone's; it is held from the grasp to the end
    // of the lower.
    let support_until = options.support_until_s.unwrap_or(grasp_end);
    // A hand on an arm puts the object down: where it is when the release ends, and the place.
    let released_by = plan.arm.as_ref().and_then(|a| {
        plan.phases
            .iter()
            .find(|p| p.name == "release")
            .map(|p| (p.end_s, DVec3::from_array(a.place_m)))
    });
    let mut placement_error_mm: Option<f64> = None;
    let mut carried_turn_rate = 0.0f64;
    let held_end = match &arm {
        Some(_) => plan
            .phases
            .iter()
            .find(|p| p.name == "lower")
            .map_or(operate_end, |p| p.end_s),
        None => operate_end,
    };
    // The fingers that hold the object at some time: the ones whose grip forces are reported.
    let grasping: Vec<bool> = (0..hand.fingers.len())
        .map(|i| plan.phases.iter().any(|p| p.holding.get(i) == Some(&true)))
        .collect();

    let mut world = SimWorld::build(plan, hand, options)?;
    let world_from_palm_sim = world.world_from_palm();
    let dt = options.dt_s;
    let steps_needed = ((end_time - plan.samples[0].t) / dt).round().max(0.0);
    if steps_needed > MAX_STEPS as f64 {
        return Err(SimError::InvalidOption {
            field: "dt_s".into(),
            reason: format!(
                "{dt} s steps over the plan's {:.3} s are {steps_needed:.0} steps, more than the \
                 {MAX_STEPS} a simulation may take; give a larger step",
                end_time - plan.samples[0].t
            ),
        });
    }
    let n_steps = steps_needed as usize;
    let t0 = plan.samples[0].t;

    let mut pose_error = Vec::new();
    let mut next_sample = 1usize; // sample 0 is the initial state
    let mut held_failures: Vec<String> = Vec::new();
    let mut fallen_at: Option<f64> = None;
    let mut max_gap = f64::NEG_INFINITY;
    let mut min_gap = f64::INFINITY;
    let mut final_gaps = Vec::new();
    let mut final_tracking = Vec::new();
    let mut gap_failure: Option<(f64, usize, f64)> = None;
    let mut max_pos_err = 0.0f64;
    let mut max_rot_err = 0.0f64;
    let mut max_track = 0.0f64;
    let mut final_error_mm = f64::NAN;
    let mut final_rotation_error_deg = f64::NAN;
    let mut step_forces: Vec<StepForces> = Vec::new();
    let mut interference: Vec<Interference> = Vec::new();
    let mut operate_start_pose: Option<(DQuat, DVec3)> = None;
    let mut operate_end_pose: Option<(DQuat, DVec3)> = None;
    let mut released = false;
    let mut steps = 0usize;
    let mut force_series: Vec<ForceSeries> = hand
        .fingers
        .iter()
        .map(|m| ForceSeries {
            finger: m.finger.name().to_string(),
            t: Vec::new(),
            normal_n: Vec::new(),
            friction_n: Vec::new(),
        })
        .collect();
    // Sums since the previous plan sample, and their step count.
    let mut force_sums = vec![(0.0f64, 0.0f64); hand.fingers.len()];
    let mut force_steps = 0usize;
    let mut grip_was_on = false;
    // With feedback the grip follows the contact forces felt in the step before.
    let mut grip_regulator = options
        .grip_feedback
        .then(|| feedback::GripRegulator::new(hand.fingers.len()));
    let mut felt_n = vec![0.0f64; hand.fingers.len()];
    // What runs: the plan, or with pose feedback a copy whose strokes are rolled from the
    // measured ball as each begins.
    let mut executed = std::borrow::Cow::Borrowed(plan);
    let mut strokes = plan
        .phases
        .iter()
        .enumerate()
        .filter(|(_, p)| p.kind == PhaseKind::Operate)
        .map(|(k, p)| (k, p.start_s))
        .collect::<Vec<_>>()
        .into_iter()
        .peekable();
    let mut feedback_strokes = 0usize;

    for step in 1..=n_steps {
        let t = t0 + step as f64 * dt;
        if options.pose_feedback && world.has_ball() {
            while let Some(&(phase, start)) = strokes.peek() {
                if start > t {
                    break;
                }
                strokes.next();
                let (rotation, centre) = world.ball_pose_in_palm();
                if feedback::correct_stroke(
                    executed.to_mut(),
                    hand,
                    phase,
                    handplan::glamx::DPose3::from_parts(centre, rotation),
                    &world.joint_angles(),
                ) {
                    feedback_strokes += 1;
                }
            }
        }
        let plan: &Plan = &executed;
        // Targets for this step: the plan at the step's end.
        let targets = joints_at(plan, t);
        let rates = if options.velocity_feedforward {
            joint_rates_at(plan, t)
        } else {
            vec![[0.0; 4]; targets.len()]
        };
        world.set_targets(&targets, &rates);
        let gripping = plan
            .grip
            .weights_at(t, hand.fingers.len())
            .iter()
            .any(|&w| w > 0.0);
        if gripping || grip_was_on {
            let mut forces = grip_forces_at(plan, t, options.grip_force_n);
            if let Some(regulator) = grip_regulator.as_mut() {
                regulator.regulate(&mut forces, &felt_n, dt, options.grip_force_n);
            }
            world.set_grip_forces(&forces);
            grip_was_on = gripping;
        }
        if !released && t > support_until + 1e-12 {
            world.release_ball();
            released = true;
        }
        if let Some(a) = &arm {
            // The palm's acceleration over one plan period (the joints are linear between
            // samples: a shorter difference would see their kinks as spikes).
            let h = 1.0 / plan.rate_hz;
            let at = |t: f64| arm_joints_at(plan, t).map(|q| a.forward(&q));
            if let (Some(now), Some(before), Some(after)) = (at(t), at(t - h), at(t + h)) {
                let acceleration =
                    (after.translation - 2.0 * now.translation + before.translation) / (h * h);
                // The reduction leaves out the rotating frame's forces: say so where the palm
                // turns while it carries the object (a joint-space carry).
                if t > grasp_end && t <= held_end {
                    let rate =
                        handplan::arm::rotation_angle(before.rotation, after.rotation) / (2.0 * h);
                    carried_turn_rate = carried_turn_rate.max(rate);
                }
                let sim_from_world = world_from_palm_sim * now.inverse();
                let g = DVec3::new(0.0, 0.0, -options.gravity_m_s2) - acceleration;
                world.move_world(sim_from_world, sim_from_world.rotation * g);
            }
        }
        world.step();
        steps += 1;
        if let (Some(place), None, Some(ball)) = (
            released_by
                .filter(|&(end, _)| t >= end - 1e-12)
                .map(|(_, p)| p),
            placement_error_mm,
            world.ball_pose_in_world(),
        ) {
            placement_error_mm = Some((ball.translation - place).length() * 1e3);
        }

        // Contacts: grip forces and interference.
        let contacts = world.contacts();
        felt_n.clone_from(&contacts.ball_normal);
        for (sum, (n, f)) in force_sums
            .iter_mut()
            .zip(contacts.ball_normal.iter().zip(&contacts.ball_friction))
        {
            sum.0 += n;
            sum.1 += f;
        }
        force_steps += 1;
        if t > grasp_start && t <= operate_end + 1e-9 {
            step_forces.push(StepForces {
                t,
                normal: contacts.ball_normal.clone(),
                friction: contacts.ball_friction.clone(),
            });
        }
        for c in &contacts.interference {
            match interference.iter_mut().find(|i| i.pair == c.pair) {
                Some(i) => {
                    i.last_s = t;
                    i.steps += 1;
                    if c.depth_m * 1e3 > i.max_depth_mm {
                        i.max_depth_mm = c.depth_m * 1e3;
                        i.max_depth_at_s = t;
                    }
                }
                None => interference.push(Interference {
                    kind: c.kind.to_string(),
                    pair: c.pair.clone(),
                    first_s: t,
                    last_s: t,
                    max_depth_mm: c.depth_m.max(0.0) * 1e3,
                    max_depth_at_s: t,
                    steps: 1,
                }),
            }
        }

        // Divergence guard.
        let (ball_q, ball_p) = world.ball_pose_in_palm();
        if !ball_p.is_finite() || !ball_q.is_finite() {
            return Err(SimError::Diverged {
                time_s: t,
                reason: "ball pose".into(),
            });
        }

        // At plan samples: pose error, tracking, tip gaps (no pose error without a ball).
        while world.has_ball()
            && next_sample < plan.samples.len()
            && plan.samples[next_sample].t <= t + 0.5 * dt
        {
            let sample = &plan.samples[next_sample];
            next_sample += 1;
            let (plan_q, plan_p) = split_pose(&sample.object_pose);
            let pos_err = (ball_p - plan_p).length();
            let rot_err = (plan_q.inverse() * ball_q).normalize();
            let rot_err_deg = (2.0 * rot_err.w.abs().min(1.0).acos()).to_degrees();
            let in_held = sample.t >= grasp_start - 1e-9 && sample.t <= held_end + 1e-9;
            if options.keep_series {
                let steps_seen = force_steps.max(1) as f64;
                for (series, sum) in force_series.iter_mut().zip(&force_sums) {
                    series.t.push(sample.t);
                    series.normal_n.push(sum.0 / steps_seen);
                    series.friction_n.push(sum.1 / steps_seen);
                }
                force_sums.iter_mut().for_each(|s| *s = (0.0, 0.0));
                force_steps = 0;
                pose_error.push(PoseErrorSample {
                    t: sample.t,
                    position_mm: pos_err * 1e3,
                    rotation_deg: rot_err_deg,
                });
            }
            if in_held {
                max_pos_err = max_pos_err.max(pos_err);
                max_rot_err = max_rot_err.max(rot_err_deg);
                let achieved = world.joint_angles();
                for (fa, fs) in achieved.iter().zip(&sample.fingers) {
                    for (q, planned) in fa.iter().zip(&fs.joints_rad) {
                        max_track = max_track.max((q - planned).abs());
                    }
                }
                if released && options.with_ball {
                    if pos_err > options.fall_distance_m && fallen_at.is_none() {
                        fallen_at = Some(sample.t);
                    }
                    let tips = world.tip_centres_in_palm();
                    let holding = holding_at(plan, sample.t, tips.len());
                    for (i, tip) in tips.iter().enumerate() {
                        if !holding[i] {
                            continue;
                        }
                        let r_tip = hand.fingers[i].finger.geometry().tip_radius_m;
                        let gap = plan
                            .object
                            .surface_distance(&DPose3::from_parts(ball_p, ball_q), *tip)
                            - r_tip;
                        max_gap = max_gap.max(gap);
                        min_gap = min_gap.min(gap);
                        if gap > options.contact_tolerance_m && gap_failure.is_none() {
                            gap_failure = Some((sample.t, i, gap));
                        }
                    }
                }
            }
            if (sample.t - operate_start).abs() < 0.5 / plan.rate_hz {
                operate_start_pose = Some((ball_q, ball_p));
            }
            if (sample.t - operate_end).abs() < 0.5 / plan.rate_hz {
                operate_end_pose = Some((ball_q, ball_p));
                final_error_mm = pos_err * 1e3;
                final_rotation_error_deg = rot_err_deg;
                let tips = world.tip_centres_in_palm();
                final_gaps = tips
                    .iter()
                    .enumerate()
                    .map(|(i, tip)| {
                        let r_tip = hand.fingers[i].finger.geometry().tip_radius_m;
                        (plan
                            .object
                            .surface_distance(&DPose3::from_parts(ball_p, ball_q), *tip)
                            - r_tip)
                            * 1e3
                    })
                    .collect();
                final_tracking = tips
                    .iter()
                    .zip(&sample.fingers)
                    .map(|(tip, f)| (*tip - DVec3::from_array(f.tip_m)).length() * 1e3)
                    .collect();
            }
        }
    }

    // Placed? The object's centre once the hand let go, against the place point.
    let placement_error_at_end_mm = match (&plan.arm, world.ball_pose_in_world()) {
        (Some(a), Some(ball)) if end_time + 1e-9 >= held_end => {
            Some((ball.translation - DVec3::from_array(a.place_m)).length() * 1e3)
        }
        _ => None,
    };
    if plan.arm.is_some() && end_time + 1e-9 >= held_end {
        match placement_error_mm {
            Some(mm) if mm > PLACE_TOLERANCE_M * 1e3 => held_failures.push(format!(
                "the {} is put down {mm:.1} mm from the place point (tolerance {:.0} mm)",
                plan.object.shape_name(),
                PLACE_TOLERANCE_M * 1e3
            )),
            Some(_) => {}
            None => held_failures.push(
                "the simulation ended before the hand had let the object go (the end of \
                 `release`)"
                    .into(),
            ),
        }
    }

    // Held?
    if !options.with_ball {
        held_failures.push("there is no ball (with_ball = false)".into());
    }
    if end_time + 1e-9 < operate_end {
        held_failures.push(format!(
            "the simulation stopped at {end_time} s, before the end of operate ({operate_end} s)"
        ));
    }
    if let Some(t) = fallen_at {
        held_failures.push(format!(
            "the ball fell: more than {:.0} mm from its planned position at t = {t:.3} s",
            options.fall_distance_m * 1e3
        ));
    }
    if let Some((t, i, gap)) = gap_failure {
        held_failures.push(format!(
            "{}'s tip left the ball: {:.1} mm from its surface at t = {t:.3} s (tolerance {:.1} mm)",
            hand.fingers[i].finger.name(),
            gap * 1e3,
            options.contact_tolerance_m * 1e3
        ));
    }
    if options.with_ball
        && final_error_mm.is_finite()
        && final_error_mm > options.final_position_tolerance_m * 1e3
    {
        held_failures.push(format!(
            "the ball ends operate {final_error_mm:.2} mm from its planned position (tolerance \
             {:.1} mm)",
            options.final_position_tolerance_m * 1e3
        ));
    }
    if options.with_ball
        && final_rotation_error_deg.is_finite()
        && final_rotation_error_deg > options.final_rotation_tolerance_deg
    {
        held_failures.push(format!(
            "the ball ends the operation {final_rotation_error_deg:.2} deg from its planned \
             orientation (tolerance {} deg): the operation was not done",
            options.final_rotation_tolerance_deg
        ));
    }
    if options.with_ball && !final_error_mm.is_finite() {
        held_failures.push(format!(
            "no physics step reached the end of operate ({operate_end} s): with steps of {} s \
             the simulation took {steps} step(s); give a smaller step",
            options.dt_s
        ));
    }
    if !grasping.iter().any(|&g| g) {
        held_failures.push("the plan grasps with no finger".into());
    }
    let held = held_failures.is_empty();

    // Forces: medians over the last 80% of each phase.
    let mut forces = Vec::new();
    for (name, (start, end)) in [
        ("grasp", (grasp_start, grasp_end)),
        ("operate", (operate_start, operate_end)),
    ] {
        let from = start + 0.2 * (end - start);
        let window: Vec<&StepForces> = step_forces
            .iter()
            .filter(|s| s.t >= from && s.t <= end + 1e-9)
            .collect();
        let fingers = (0..hand.fingers.len())
            .map(|i| {
                let mut normal: Vec<f64> = window.iter().map(|s| s.normal[i]).collect();
                let mut friction: Vec<f64> = window.iter().map(|s| s.friction[i]).collect();
                let touching = normal.iter().filter(|&&n| n > 0.0).count();
                let normal_n = median(&mut normal);
                let friction_n = median(&mut friction);
                FingerForces {
                    finger: hand.fingers[i].finger.name().to_string(),
                    grasping: grasping[i],
                    normal_n,
                    friction_n,
                    friction_ratio: if normal_n > 0.0 {
                        friction_n / normal_n
                    } else {
                        0.0
                    },
                    contact_share: if window.is_empty() {
                        0.0
                    } else {
                        touching as f64 / window.len() as f64
                    },
                }
            })
            .collect();
        forces.push(PhaseForces {
            phase: name.to_string(),
            fingers,
        });
    }

    // Commanded vs achieved rotation over operate.
    let rotation = match (operate_start_pose, operate_end_pose) {
        (Some((qa, pa)), Some((qb, pb))) => {
            let find = |t: f64| {
                plan.samples
                    .iter()
                    .min_by(|a, b| (a.t - t).abs().total_cmp(&(b.t - t).abs()))
                    .map(|s| split_pose(&s.object_pose))
                    .unwrap()
            };
            let (pqa, ppa) = find(operate_start);
            let (pqb, ppb) = find(operate_end);
            let angle = |q: DQuat| (2.0 * q.normalize().w.abs().min(1.0).acos()).to_degrees();
            let commanded = angle(pqb * pqa.inverse());
            let achieved = angle(qb * qa.inverse());
            Some(RotationCheck {
                commanded_deg: commanded,
                achieved_deg: achieved,
                gap_deg: commanded - achieved,
                commanded_translation_mm: (ppb - ppa).length() * 1e3,
                achieved_translation_mm: (pb - pa).length() * 1e3,
            })
        }
        _ => None,
    };

    let finger_finger = interference
        .iter()
        .filter(|i| i.kind == "finger-finger")
        .count();
    let finger_palm = interference
        .iter()
        .filter(|i| i.kind == "finger-palm")
        .count();
    let grip: Vec<String> = forces
        .iter()
        .find(|p| p.phase == "operate")
        .map(|p| {
            p.fingers
                .iter()
                .filter(|f| f.grasping)
                .map(|f| format!("{} {:.2}", f.finger, f.normal_n))
                .collect()
        })
        .unwrap_or_default();
    let verdict = format!(
        "{}: final position error {:.2} mm (max {:.2} mm, {:.2} deg), operate grip normal [{}] N, \
         rotation {} deg, {} finger-finger and {} finger-palm contact pair(s){}",
        if held { "HELD" } else { "NOT HELD" },
        final_error_mm,
        max_pos_err * 1e3,
        max_rot_err,
        grip.join(", "),
        rotation.as_ref().map_or("n/a".to_string(), |r| format!(
            "{:.2} of {:.2}",
            r.achieved_deg, r.commanded_deg
        )),
        finger_finger,
        finger_palm,
        if held {
            String::new()
        } else {
            format!("; {}", held_failures.join("; "))
        }
    );
    let finger_world = interference
        .iter()
        .filter(|i| i.kind == "finger-world")
        .count();
    let verdict = if finger_world > 0 {
        format!("{verdict}; {finger_world} finger-world-box contact pair(s)")
    } else {
        verdict
    };
    let verdict = match (placement_error_mm, placement_error_at_end_mm) {
        (Some(mm), Some(end)) => format!(
            "{verdict}; put down {mm:.2} mm from the place point ({end:.2} mm at the end, rolled \
             on)"
        ),
        (Some(mm), None) => format!("{verdict}; put down {mm:.2} mm from the place point"),
        _ => verdict,
    };
    let verdict = if carried_turn_rate > CARRIED_TURN_RATE_RAD_S {
        format!(
            "{verdict} (the palm turns up to {carried_turn_rate:.2} rad/s while the arm carries the \
             object: the simulation, in the palm's frame, leaves out the rotating frame's forces)"
        )
    } else {
        verdict
    };
    let verdict =
        match (options.pose_feedback, options.grip_feedback) {
            (true, grip) => format!(
            "{verdict} (ball-pose feedback: {feedback_strokes} stroke(s) rolled from the measured \
             ball{})",
            if grip { "; the grip on the measured contact forces" } else { "" }
        ),
            (false, true) => format!("{verdict} (the grip on the measured contact forces)"),
            (false, false) => verdict,
        };

    Ok(SimReport {
        held,
        held_failures,
        support_released_s: support_until,
        final_position_error_mm: final_error_mm,
        final_rotation_error_deg,
        max_position_error_mm: max_pos_err * 1e3,
        max_rotation_error_deg: max_rot_err,
        max_tip_gap_mm: if max_gap.is_finite() {
            max_gap * 1e3
        } else {
            f64::NAN
        },
        min_tip_gap_mm: if min_gap.is_finite() {
            min_gap * 1e3
        } else {
            f64::NAN
        },
        final_tip_gaps_mm: final_gaps,
        final_tip_tracking_mm: final_tracking,
        pose_error,
        forces,
        force_series: if options.keep_series {
            force_series
        } else {
            Vec::new()
        },
        interference,
        rotation,
        max_joint_tracking_error_deg: max_track.to_degrees(),
        verdict,
        wall_time_s: started.elapsed().as_secs_f64(),
        placement_error_mm,
        placement_error_at_end_mm,
        simulated_s: steps as f64 * dt,
        steps,
        feedback_strokes,
    })
}

#[cfg(test)]
mod unit_tests {
    use super::*;

    use handplan::{planner::plan, task::Task};

    /// The multibody's joint frames reproduce the paper's kinematics (finger::joint_points).
    #[test]
    fn multibody_matches_the_kinematics() {
        let hand = Hand::bh4();
        let plan = plan(&Task::ball(), &hand).unwrap();
        // A posture away from zero in every joint.
        let mut p = plan.clone();
        let k = p.samples.len() / 2;
        p.samples[0] = p.samples[k].clone();
        let world = SimWorld::build(&p, &hand, &SimOptions::default()).unwrap();
        for (i, m) in hand.fingers.iter().enumerate() {
            let q = p.samples[0].fingers[i].joints_rad;
            let q = [q[0], q[1], q[2], m.finger.geometry().coupling * q[2]];
            let pts = m.finger.joint_points(&q);
            let expected_tip = m.palm_from_base * pts[3];
            let tip = world.tip_centres_in_palm()[i];
            assert!(
                (tip - expected_tip).length() < 1e-9,
                "finger {i}: {tip} vs {expected_tip}"
            );
            let o3 = world.link_pose_in_palm(i, 4).translation;
            assert!((o3 - m.palm_from_base * pts[2]).length() < 1e-9);
            let angles = world.joint_angles()[i];
            for j in 0..4 {
                assert!((angles[j] - q[j]).abs() < 1e-12);
            }
        }
    }
}
