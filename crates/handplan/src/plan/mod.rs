//! The plan: a complete, timed motion of every joint, and what was chosen and checked on the
//! way, as plain data. The planner ([`crate::planner`]) makes it, the checks ([`crate::check`])
//! and the simulation read it, the plan file is its JSON (`handplan.plan/2`; `handplan.plan/1`
//! files still read), read back by [`Plan::from_json_str`].

use serde::{Deserialize, Serialize};

use crate::finger::FingerJoints;
use crate::hand::{HandModel, RowMajor4};
use crate::motion::ContactModel;
use crate::object::Object;
use crate::task::PhysicsSetup;

mod arm;
pub mod chain;
pub mod report;
pub mod schedule;
mod validate;

pub use arm::PlanArm;

pub use report::{CheckOptions, CheckReport, InterferenceEvent, PairClearance};
pub use schedule::{GripKey, GripSchedule, PhaseKind};
pub use validate::{
    MAX_GRIP_FORCE_N, PLAN_JOINT_TOLERANCE_RAD, PLAN_RATE_RANGE_HZ, PLAN_TIP_TOLERANCE_M,
};

/// The `format` value of a plan file as written now.
pub const PLAN_FORMAT: &str = "handplan.plan/2";

/// The `format` value of a plan of a hand on an arm (`handplan.plan/2` with the arm's joints in
/// every sample, `arm` and `world`); a plan without an arm is written as `handplan.plan/2`.
pub const PLAN_FORMAT_ARM: &str = "handplan.plan/3";

/// The `format` value of the first plan files (four phases, no grip schedule), still read.
pub const PLAN_FORMAT_V1: &str = "handplan.plan/1";

/// The phase names, in order.
pub const PHASE_NAMES: [&str; 4] = ["approach", "grasp", "operate", "return"];

/// The share of the return phase spent backing off the object before the joint-space return.
pub const RELEASE_SHARE: f64 = 0.3;

/// One phase: its time span, what it does and which fingers hold the object in it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Phase {
    /// `approach`, `grasp`, `operate`, `return`; in a gait `operate 2`, `re-place index`, ...
    pub name: String,
    /// Start (s).
    pub start_s: f64,
    /// End (s).
    pub end_s: f64,
    /// What the phase does.
    #[serde(default)]
    pub kind: PhaseKind,
    /// Per finger, whether it holds the object during the phase (in contact and gripping).
    #[serde(default)]
    pub holding: Vec<bool>,
    /// The finger a `replace` phase lifts and puts down.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub finger: Option<String>,
    /// Why the planner made this phase as it is (which finger, where it lands, what holds).
    #[serde(default, skip_serializing_if = "String::is_empty")]
    pub note: String,
}

/// One finger at one sample.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct FingerSample {
    /// `[theta1, theta2, theta3, theta4]` (rad).
    pub joints_rad: FingerJoints,
    /// The semi-ball centre (palm frame, m).
    pub tip_m: [f64; 3],
}

/// The fingers of one sample, stored inline for hands of up to four fingers (a plan at 1 kHz has
/// thousands of samples; one heap allocation each would cost more than their IK).
pub type SampleFingers = smallvec::SmallVec<[FingerSample; 4]>;

/// The hand and the object at one instant.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Sample {
    /// Time (s).
    pub t: f64,
    /// Every finger, in the hand's order.
    pub fingers: SampleFingers,
    /// The object's pose (palm frame), row-major 4x4.
    pub object_pose: RowMajor4,
    /// The arm's joints (rad), when the hand is on an arm.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub arm_rad: Option<crate::arm::ArmJoints>,
}

/// The chosen grasp type.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GraspChoice {
    /// Cutkosky's number.
    pub id: u8,
    /// Cutkosky's name.
    pub name: String,
    /// Why: `auto` (experience method) or `given` (by the task).
    pub chosen_by: String,
    /// Which fingers hold the object.
    pub fingers: Vec<String>,
    /// The elevation of the contact plane above the ball's equator (rad); 0 for a cylinder or a
    /// box (their plane is `plane_height_m`).
    pub plane_elevation_rad: f64,
    /// The height of the contact plane (palm z, m).
    pub plane_height_m: f64,
    /// How well the grasp holds (plans written before this field have none).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub quality: Option<GraspQuality>,
    /// How far the grasp could turn the ball about the operation's axis in one stroke (deg),
    /// when the task turns it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub reach_deg: Option<f64>,
    /// How far (deg) the synthesised grasp was rolled back about the operation's axis before it
    /// was taken, so that one stroke reaches the whole rotation (none: taken as synthesised).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rolled_back_deg: Option<f64>,
    /// The fingers whose contact was moved towards the operation's axis, in that order: one a
    /// gait from the grasp as synthesised could not lift, or one that holds the ball on the axis
    /// while that one lifts; each touches where it rolls through the whole turn (empty: none).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub moved_to_axis: Vec<String>,
}

/// How well a grasp holds the ball, at its grasped state: the grasp-quality metrics and the
/// holding test under the task's gravity, friction and grip ([`crate::grasp::holds`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GraspQuality {
    /// Ferrari-Canny epsilon of the L1 grasp wrench space (8-edge pyramids, torques over the
    /// ball's radius; <= 0: not force closure).
    pub epsilon_l1: f64,
    /// The volume of that wrench space.
    pub volume_l1: f64,
    /// Whether the contacts are force closure.
    pub force_closure: bool,
    /// The largest multiple of the ball's weight (along the task's gravity) the grip holds: the
    /// grasp holds when it is at least 1.
    pub holding_alpha: f64,
    /// The least friction coefficient at which the grip holds the weight (`None`: not even 10).
    pub least_friction: Option<f64>,
    /// Per finger, its normal force in the holding optimum (N; 0 for a finger not grasping).
    pub normal_forces_n: Vec<f64>,
    /// Per finger, its share of the grip (N): the most it presses in the holding test.
    pub grip_n: Vec<f64>,
    /// Gravity in the palm frame (m/s^2), from the task's palm pose.
    pub gravity_in_palm: [f64; 3],
}

/// The operation as it was planned.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Operation {
    /// `T` of eq. 10 about the base point, row-major.
    pub matrix: RowMajor4,
    /// `[dx, dy, dz]` (m).
    pub translation_m: [f64; 3],
    /// `[theta_x, theta_y, theta_z]` (rad).
    pub rotation_xyz_rad: [f64; 3],
    /// The base point (m).
    pub base_point_m: [f64; 3],
    /// How the fingertips followed the object (`rolling` or `fixed`; plans written before this
    /// field existed were `fixed`).
    #[serde(default = "fixed_contact")]
    pub contact: ContactModel,
}

fn fixed_contact() -> ContactModel {
    ContactModel::Fixed
}

/// Per-phase figures for the summary table.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PhaseSummary {
    /// Phase name.
    pub name: String,
    /// Duration (s).
    pub duration_s: f64,
    /// The fastest joint speed in the phase (rad/s), from sample differences.
    pub max_joint_speed_rad_s: f64,
    /// The smallest distance of any joint from its limits (rad).
    pub min_joint_margin_rad: f64,
}

/// A complete plan: what `handplan plan` writes.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Plan {
    /// `handplan.plan/1`.
    pub format: String,
    /// The hand used.
    pub hand: HandModel,
    /// The object at its initial pose.
    pub object: Object,
    /// The grasp.
    pub grasp: GraspChoice,
    /// Contact targets (palm frame, m), one per finger; `null` for a finger that does not grasp.
    pub contacts_m: Vec<Option<[f64; 3]>>,
    /// Pre-grasp targets, likewise.
    pub pregrasp_m: Vec<Option<[f64; 3]>>,
    /// The operation.
    pub operation: Operation,
    /// The object's material and the palm's pose in the world the plan is to hold under (plans
    /// written before this field read as the defaults).
    #[serde(default)]
    pub physics: PhysicsSetup,
    /// The phases, in time order (the paper's four, or more in a gait).
    pub phases: Vec<Phase>,
    /// Per finger, the time spans `[start, end]` (s) in which its tip may touch the object: the
    /// interference check allows contact there only.
    #[serde(default)]
    pub contact_spans: Vec<Vec<[f64; 2]>>,
    /// How the fingers grip over time (for physics).
    #[serde(default)]
    pub grip: GripSchedule,
    /// The sampling rate (Hz).
    pub rate_hz: f64,
    /// Per-phase summary.
    pub summary: Vec<PhaseSummary>,
    /// The samples, in time order.
    pub samples: Vec<Sample>,
    /// The checks made on the plan (interference; physics when simulated).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub checks: Option<Checks>,
    /// Where the fingers holding the object are not expected to hold it still under the task's
    /// gravity ([`crate::grasp::settle`]): the first such instant of each phase (empty: held
    /// still throughout). Physics drops the ball at most of them.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub unsettled: Vec<Unsettled>,
    /// The arm the hand is on (`handplan.plan/3`): its model, the choices made, when the object
    /// rests on the table.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub arm: Option<PlanArm>,
    /// The table and the obstacles (world frame).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub world: Vec<crate::world::WorldBox>,
}

/// The checks section of a plan file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Checks {
    /// Interference along the whole motion.
    #[serde(flatten)]
    pub interference: CheckReport,
    /// What the re-planner tried and why it rejected or took each candidate.
    pub replanning: Vec<String>,
    /// The physics check's report, when the plan was simulated (`handplan simulate`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub physics: Option<serde_json::Value>,
}

/// An instant where the grasp is not expected to hold the object still.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Unsettled {
    /// The phase.
    pub phase: String,
    /// The time (s).
    pub t: f64,
    /// Why: how far the object settles, or that it is free to turn.
    pub reason: String,
}

/// The name of the phase holding time `t` (the last phase for its end time).
pub fn phase_at(phases: &[Phase], t: f64) -> &str {
    phases
        .iter()
        .find(|p| t >= p.start_s && t < p.end_s)
        .or(phases.last())
        .map_or("", |p| p.name.as_str())
}
