//! The one error type of the core library.
//!
//! Every variant says what went wrong, with which finger, field or value, and how to fix it, so
//! that the command line can print it as it is.

use std::fmt;

/// A point in SI units, printed as `[x, y, z] m` in messages.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PointM(pub [f64; 3]);

impl fmt::Display for PointM {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let [x, y, z] = self.0;
        write!(f, "[{}, {}, {}] m", num(x), num(y), num(z))
    }
}

pub use crate::message::num;

/// A text given by the user (a name, a value), fit for a message: control characters escaped
/// (an ESC from a file must not reach the terminal) and long texts cut to their first 40
/// characters, with the length said.
pub fn shown(text: &str) -> String {
    const LIMIT: usize = 40;
    let count = text.chars().count();
    let mut out: String = text
        .chars()
        .take(LIMIT)
        .flat_map(|c| {
            if c.is_control() {
                c.escape_default().collect::<Vec<_>>()
            } else {
                vec![c]
            }
        })
        .collect();
    if count > LIMIT {
        out.push_str(&format!("... ({} bytes)", text.len()));
    }
    out
}

/// Everything that can go wrong in the core library.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum Error {
    /// A number given to the library is NaN or infinite.
    #[error(
        "{what} is {}, which is not a finite number; give finite values in SI units (m, rad)",
        num(*value)
    )]
    NonFinite {
        /// What the number is (e.g. `point.x`, `theta2`).
        what: String,
        /// The offending value.
        value: f64,
    },

    /// The point is farther from (or nearer to) the finger base than any posture of the finger
    /// allows, whatever the abduction and flexion of the first joints.
    #[error(
        "finger `{finger}`: point {point} (in the finger's base frame) is {} m from the finger \
         base, outside its reach [{}, {}] m; move the target into that shell around the base",
        num(*distance_m), num(*reach_min_m), num(*reach_max_m)
    )]
    PointOutOfReach {
        /// Finger name.
        finger: String,
        /// The target, in the finger's base frame.
        point: PointM,
        /// Distance of the target from the base origin.
        distance_m: f64,
        /// The nearest the semi-ball centre can come to the base origin.
        reach_min_m: f64,
        /// The farthest the semi-ball centre can reach from the base origin.
        reach_max_m: f64,
    },

    /// The point is at a reachable distance, but every posture that reaches it puts a joint
    /// outside its range.
    #[error(
        "finger `{finger}`: point {point} (in the finger's base frame) is reachable only with \
         {joint} = {} rad, outside its range [{}, {}] rad; move the target or widen the range in \
         the hand file",
        num(*value), num(*min), num(*max)
    )]
    JointLimit {
        /// Finger name.
        finger: String,
        /// The target, in the finger's base frame.
        point: PointM,
        /// The joint that leaves its range (`theta1` .. `theta4`) in the least-violating solution.
        joint: String,
        /// The value it would need.
        value: f64,
        /// The range's lower end.
        min: f64,
        /// The range's upper end.
        max: f64,
    },

    /// A hand description (a TOML hand file or values built in code) is invalid.
    #[error("{source_name}{}: field `{field}`: {reason}", line.map(|l| format!(":{l}")).unwrap_or_default())]
    InvalidHand {
        /// Where the description came from (a file name, or `built-in bh4`).
        source_name: String,
        /// The 1-based line of the offending field, when known.
        line: Option<usize>,
        /// The field, as a dotted path (`fingers[2].link_lengths_m`).
        field: String,
        /// What is wrong and how to fix it.
        reason: String,
    },

    /// An arm description (a DH table in TOML or values built in code) is invalid, or the arm
    /// lacks the structure an operation needs.
    #[error("{source_name}{}: field `{field}`: {reason}", line.map(|l| format!(":{l}")).unwrap_or_default())]
    InvalidArm {
        /// Where the description came from (a file name, or `built-in puma560`).
        source_name: String,
        /// The 1-based line of the offending field, when known.
        line: Option<usize>,
        /// The field, as a dotted path (`joints[2].d_m`).
        field: String,
        /// What is wrong and how to fix it.
        reason: String,
    },

    /// No configuration of the arm reaches the pose.
    #[error(
        "arm `{arm}`: the pose at {} (world frame) is out of reach: {reason}; move the target \
         nearer the arm's base",
        PointM(*position)
    )]
    PoseOutOfReach {
        /// Arm name.
        arm: String,
        /// The pose's position.
        position: [f64; 3],
        /// Why (which part of the arm cannot get there).
        reason: String,
    },

    /// A straight Cartesian line of the arm's tool cannot be followed.
    #[error(
        "arm `{arm}`: the straight line is blocked {:.1}% of the way along: {reason}; move its \
         ends or go there in joint space",
        fraction * 100.0
    )]
    ArmPathBlocked {
        /// Arm name.
        arm: String,
        /// How far along the line (0 to 1).
        fraction: f64,
        /// What blocks it.
        reason: String,
    },

    /// A finger was asked for by a name or index that the hand does not have.
    #[error(
        "unknown finger `{}`; this hand has {available} (give a name or a 0-based index)",
        shown(given)
    )]
    UnknownFinger {
        /// What was asked for.
        given: String,
        /// The fingers the hand has, comma separated.
        available: String,
    },

    /// A task description (a TOML task file or values built in code) is invalid.
    #[error("{source_name}{}: field `{field}`: {reason}", line.map(|l| format!(":{l}")).unwrap_or_default())]
    InvalidTask {
        /// Where the task came from (a file name).
        source_name: String,
        /// The 1-based line of the offending field, when known.
        line: Option<usize>,
        /// The field, as a dotted path (`object.radius_m`).
        field: String,
        /// What is wrong and how to fix it.
        reason: String,
    },

    /// A plan (a plan file read back, or values built in code) is invalid: the checks, the
    /// simulation and the viewer refuse it before they index it.
    #[error("{source_name}: field `{field}`: {reason}")]
    InvalidPlan {
        /// Where the plan came from (a file name).
        source_name: String,
        /// The field, as a path (`samples[3].fingers[0].joints_rad`).
        field: String,
        /// What is wrong and how to fix it.
        reason: String,
    },

    /// The task cannot be planned: a target out of reach, a limit exceeded along the motion.
    #[error("cannot plan: phase `{phase}`, finger `{finger}`, t = {time_s:.4} s: {reason}")]
    Infeasible {
        /// The phase (`grasp_synthesis`, `approach`, `grasp`, `operate`, `return`).
        phase: String,
        /// The finger concerned (or `all`).
        finger: String,
        /// The time in the plan (s); 0 for the key states.
        time_s: f64,
        /// What limit is exceeded, by how much, and what to change.
        reason: String,
    },

    /// Every candidate grasp interferes somewhere along the motion.
    #[error(
        "cannot plan without interference: all {candidates} candidate grasps interfere; the first: {}",
        events.iter().map(|e| format!("{} - {} by {:.4} m at t = {:.3} s ({})", e.a, e.b, e.depth_m, e.t, e.phase)).collect::<Vec<_>>().join("; ")
    )]
    Interference {
        /// How many candidates were tried.
        candidates: usize,
        /// The interfering pairs of the first candidate.
        events: Vec<crate::plan::report::InterferenceEvent>,
    },

    /// A finger rolling on the object cannot go on: a joint limit, a singular posture, the rim of
    /// its semi-ball, or a lost contact.
    #[error("finger `{finger}`: rolling on the object: {stop}")]
    RollStopped {
        /// Finger name.
        finger: String,
        /// Why it stopped.
        stop: crate::rolling::stop::RollStop,
    },

    /// A grasp contact given to the grasp-quality computations, or one of their options, is
    /// invalid (see [`crate::grasp::quality`]).
    #[error(
        "grasp quality: {}field `{field}` = {value}: {reason}",
        index.map(|i| format!("contact {i}: ")).unwrap_or_default()
    )]
    InvalidContact {
        /// The 0-based index of the contact, or `None` for an option of the whole computation
        /// (the cone edges, the torque reference, the disturbance).
        index: Option<usize>,
        /// The field (`normal`, `friction`, `options.torque_scale_m`).
        field: String,
        /// The offending value, as given.
        value: String,
        /// What is wrong and how to fix it.
        reason: String,
    },

    /// The Jacobian is too close to singular for a joint-increment step.
    #[error(
        "finger `{finger}`: the Jacobian is near-singular (reciprocal condition number {rcond:e}); \
         the posture is at full extension or the tip is on the abduction axis: step around it"
    )]
    NearSingular {
        /// Finger name.
        finger: String,
        /// Reciprocal of the Jacobian's condition number estimate (0 = singular).
        rcond: f64,
    },
}

impl Error {
    /// A stable machine-readable name of the variant (used in JSON error objects).
    pub fn kind(&self) -> &'static str {
        match self {
            Error::NonFinite { .. } => "non_finite",
            Error::PointOutOfReach { .. } => "point_out_of_reach",
            Error::JointLimit { .. } => "joint_limit",
            Error::InvalidHand { .. } => "invalid_hand",
            Error::InvalidArm { .. } => "invalid_arm",
            Error::PoseOutOfReach { .. } => "pose_out_of_reach",
            Error::ArmPathBlocked { .. } => "arm_path_blocked",
            Error::UnknownFinger { .. } => "unknown_finger",
            Error::NearSingular { .. } => "near_singular",
            Error::RollStopped { .. } => "roll_stopped",
            Error::InvalidTask { .. } => "invalid_task",
            Error::InvalidPlan { .. } => "invalid_plan",
            Error::Infeasible { .. } => "infeasible",
            Error::Interference { .. } => "interference",
            Error::InvalidContact { .. } => "invalid_contact",
        }
    }
}

/// The library's result type.
pub type Result<T, E = Error> = std::result::Result<T, E>;

/// Checks that every coordinate is finite, naming the first that is not.
pub(crate) fn ensure_finite(what: &str, values: &[f64]) -> Result<()> {
    if values.iter().all(|v| v.is_finite()) {
        return Ok(());
    }
    const AXES: [&str; 4] = ["x", "y", "z", "w"];
    for (i, &value) in values.iter().enumerate() {
        if !value.is_finite() {
            let what = if values.len() == 1 {
                what.to_string()
            } else if values.len() <= AXES.len() && what.contains("point") {
                format!("{what}.{}", AXES[i])
            } else {
                format!("{what}[{i}]")
            };
            return Err(Error::NonFinite { what, value });
        }
    }
    Ok(())
}
