//! Why a rolling finger stops: a leaf of the crate (the error type names it), so that the error
//! module and the rolling one do not import each other.

use crate::message::num;

/// How close (reciprocal condition number of the finger's Jacobian) a rolling finger may come to
/// a singular posture: at full extension (`theta3 = 0`) or with its tip over the abduction axis
/// the finger cannot press in every direction, and the rolling's joint rates grow without bound.
/// On the BH-4 0.05 is `|theta3|` of about 0.06 rad (3.4 deg).
pub const ROLL_SINGULAR_RCOND: f64 = 0.05;

/// The largest angle between link 4's axis and the inward contact normal while rolling (80 deg):
/// beyond it the contact leaves the semi-ball's face for its rim (at 90 deg) and the link.
pub const ROLL_RIM_ANGLE_DEG: f64 = 80.0;

/// Why a finger cannot roll any farther.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum RollStop {
    /// A joint reaches the end of its range.
    JointLimit {
        /// Which joint (0-based: theta1 .. theta4).
        joint: usize,
        /// The angle it would take (rad).
        value_rad: f64,
        /// The end of the range it passes (rad).
        limit_rad: f64,
    },
    /// The finger straightens to full extension (`theta3` near 0): nearer than
    /// [`ROLL_SINGULAR_RCOND`] to the singular posture.
    FullExtension {
        /// `theta3` there (rad).
        theta3_rad: f64,
        /// The Jacobian's reciprocal condition number there.
        rcond: f64,
    },
    /// The tip comes over the abduction axis (`theta1` undefined): nearer than
    /// [`ROLL_SINGULAR_RCOND`] to that singular posture.
    TipOverAxis {
        /// The tip's distance from the abduction axis (m).
        radial_m: f64,
        /// The Jacobian's reciprocal condition number there.
        rcond: f64,
    },
    /// The contact leaves the semi-ball's face: link 4 turns more than [`ROLL_RIM_ANGLE_DEG`]
    /// away from the inward contact normal.
    Rim {
        /// The angle between link 4's axis and the inward normal (deg).
        angle_deg: f64,
    },
    /// The semi-ball cannot follow the ball (a singular contact the margins did not catch).
    ContactLost {
        /// How far the integration drifted off the contact sphere (m).
        drift_m: f64,
    },
}

impl std::fmt::Display for RollStop {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match *self {
            RollStop::JointLimit {
                joint,
                value_rad,
                limit_rad,
            } => write!(
                f,
                "theta{} would reach {} rad, past the end of its range at {} rad",
                joint + 1,
                num(value_rad),
                num(limit_rad)
            ),
            RollStop::FullExtension { theta3_rad, rcond } => write!(
                f,
                "the finger reaches full extension (theta3 = {:.3} rad, Jacobian rcond {:.3} < \
                 {ROLL_SINGULAR_RCOND})",
                theta3_rad, rcond
            ),
            RollStop::TipOverAxis { radial_m, rcond } => write!(
                f,
                "the tip comes over the abduction axis ({:.1} mm from it, Jacobian rcond {:.3} < \
                 {ROLL_SINGULAR_RCOND})",
                radial_m * 1e3,
                rcond
            ),
            RollStop::Rim { angle_deg } => write!(
                f,
                "the contact reaches the rim of the semi-ball (link 4 {angle_deg:.1} deg from the \
                 contact normal, more than {ROLL_RIM_ANGLE_DEG})"
            ),
            RollStop::ContactLost { drift_m } => write!(
                f,
                "the semi-ball cannot follow the ball (it drifted {drift_m:.1e} m off the surface)"
            ),
        }
    }
}

impl RollStop {
    /// A stable name of the kind of stop (`joint_limit`, `full_extension`, ...).
    pub fn kind(&self) -> &'static str {
        match self {
            RollStop::JointLimit { .. } => "joint_limit",
            RollStop::FullExtension { .. } => "full_extension",
            RollStop::TipOverAxis { .. } => "tip_over_axis",
            RollStop::Rim { .. } => "rim",
            RollStop::ContactLost { .. } => "contact_lost",
        }
    }
}
