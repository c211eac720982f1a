//! The arm's part of a plan: the arm as data, the choices its planner made, and when the
//! object rests on a box of the world rather than in the hand.

use serde::{Deserialize, Serialize};

use crate::arm::ArmModel;

/// The arm of a plan of a hand on an arm.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PlanArm {
    /// The arm, its bodies and its mounts (the palm is its tool).
    pub model: ArmModel,
    /// The IK configuration kept along every straight line (`lun`, `rdf`, ...).
    pub config: String,
    /// The palm's turn about the vertical over the pick and the place (rad).
    pub yaw_rad: f64,
    /// The smallest distance (rad) of any arm joint from its range's ends.
    pub joint_margin_rad: f64,
    /// Where the object is picked up and put down (its centre, world frame, m).
    pub pick_m: [f64; 3],
    /// Where it is put down.
    pub place_m: [f64; 3],
    /// The time spans (s) in which the object rests on a box of the world (before the lift and
    /// after it is put down): there it may touch that box.
    pub resting_s: Vec<[f64; 2]>,
    /// Why this configuration and yaw, and what blocked the others.
    pub notes: Vec<String>,
}
