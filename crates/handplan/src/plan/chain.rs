//! The plan of a hand of chain fingers ([`crate::tree::chain_hand::ChainHand`]: any joints,
//! any layout) grasping a ball, holding (or turning) it and letting it go, as plain data: its
//! file is the JSON of [`ChainPlan`] (`handplan.chain-plan/2`; version 1, without the turn, still
//! read). Every sample carries the model's whole joint vector, by the model's joint names, so
//! that any tool that reads the model (MuJoCo, Pinocchio) can replay it.

use serde::{Deserialize, Serialize};

use super::{CheckReport, Phase};
use crate::error::{Error, Result};

/// The `format` value of a chain plan file: version 2 adds the ball's turn ([`ChainPlan::turn`]).
pub const CHAIN_PLAN_FORMAT: &str = "handplan.chain-plan/2";

/// The format of the chain plans before the turn, still read.
pub const CHAIN_PLAN_FORMAT_V1: &str = "handplan.chain-plan/1";

/// The ball turned in the hand, its fingers rolling ([`crate::planner::chain_roll`]): about an
/// axis through its centre, by an angle, over the `turn` phase (a quintic time law).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ChainTurn {
    /// The axis (palm frame, unit).
    pub axis: [f64; 3],
    /// The angle (rad; positive about the axis by the right hand).
    pub angle_rad: f64,
}

/// The smallest share of the grip ([`ChainGraspReport::grip_shares`]) a finger takes: every
/// finger presses (a finger with none would hold by its servo's give alone).
pub const MIN_GRIP_SHARE: f64 = 0.3;

/// The ball the hand grasps.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ChainBall {
    /// Its centre (palm frame, m).
    pub center_m: [f64; 3],
    /// Its radius (m).
    pub radius_m: f64,
    /// Its mass (kg), for physics.
    pub mass_kg: f64,
    /// The Coulomb coefficient of the fingertips on it.
    pub friction: f64,
}

/// One finger of the plan.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ChainPlanFinger {
    /// The finger's name.
    pub name: String,
    /// The body its semi-ball is fixed in.
    pub tip_body: String,
    /// The semi-ball's centre in that body's frame (m).
    pub tip_point_m: [f64; 3],
    /// The semi-ball's radius (m).
    pub tip_radius_m: f64,
    /// The model's joints that move it, root first.
    pub joints: Vec<String>,
    /// Where it touches the ball: the unit direction from the ball's centre (palm frame).
    pub contact_normal: [f64; 3],
    /// Its joints' smallest distance to a limit at the grasp, as a share of the range (0.5:
    /// every joint at its centre).
    pub joint_margin: f64,
}

/// Why the grasp is the one it is.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ChainGraspReport {
    /// The contacts are force closure with the ball's friction.
    pub force_closure: bool,
    /// The Ferrari-Canny epsilon of their L1 wrench space (N per N of total normal force,
    /// torques over the ball's radius).
    pub epsilon_l1: f64,
    /// How much of the ball's weight the fingers balance pressing at most `grip_n` each,
    /// whichever way gravity points (the smallest over 26 directions; at least 1 to hold).
    pub holding_alpha: f64,
    /// The normal force per finger the holding figure assumes (N).
    pub grip_n: f64,
    /// Per finger, its share of the grip (mean 1): the inward normals weighted by them come as
    /// near to balancing as shares of at least [`MIN_GRIP_SHARE`] can, so that the grip
    /// squeezes the ball without pushing it.
    pub grip_shares: Vec<f64>,
    /// Per finger: how many of the contact candidates on the ball it reaches, of how many.
    pub reachable: Vec<[usize; 2]>,
    /// What was chosen and why, in words.
    pub notes: Vec<String>,
}

/// One instant of the plan.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ChainSample {
    /// Time (s).
    pub t: f64,
    /// Every joint of the model (rad), in `joint_names`' order.
    pub q_rad: Vec<f64>,
    /// Every finger's semi-ball centre (palm frame, m).
    pub tips_m: Vec<[f64; 3]>,
}

/// A grasp, hold and release of a ball by a hand of chain fingers.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ChainPlan {
    /// [`CHAIN_PLAN_FORMAT`].
    pub format: String,
    /// The hand's name.
    pub hand: String,
    /// The model's palm body (its frame is the palm frame).
    pub palm_body: String,
    /// The hand's model as MJCF (`KinematicTree::to_mjcf`: bodies, hinges, couplings, tendons,
    /// geoms), so that the plan file alone can be checked and simulated ([`ChainPlan::hand`]).
    pub model_mjcf: String,
    /// The palm's normal (palm frame, unit): the hand file's `palm_normal`, else the thinnest
    /// axis of the palm body's largest box on the ball's side, or, without one, the direction
    /// from the palm's origin to the ball.
    /// "Palm up" is gravity against it.
    pub palm_normal: [f64; 3],
    /// The model's joints, the order of every sample's `q_rad`.
    pub joint_names: Vec<String>,
    /// The fingers that grasp.
    pub fingers: Vec<ChainPlanFinger>,
    /// The ball.
    pub ball: ChainBall,
    /// `approach`, `grasp`, `hold`, `return`.
    pub phases: Vec<Phase>,
    /// The samples, at the plan's rate.
    pub samples: Vec<ChainSample>,
    /// The grasp's quality and the planner's reasons.
    pub grasp: ChainGraspReport,
    /// The interference check along the whole motion, when it was run.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub checks: Option<CheckReport>,
    /// The ball's turn in the `turn` phase, when the plan turns it (version 2); held still
    /// otherwise.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub turn: Option<ChainTurn>,
}

impl ChainPlan {
    /// The ball, the palm normal, the fingers and the phases as a reader relies on them.
    fn validate_header(&self, invalid: &dyn Fn(String, String) -> Error) -> Result<()> {
        let positive = |field: &str, v: f64| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(invalid(
                    field.into(),
                    format!("is {}; give a positive number", crate::error::num(v)),
                ))
            }
        };
        positive("ball.radius_m", self.ball.radius_m)?;
        positive("ball.mass_kg", self.ball.mass_kg)?;
        if !(self.ball.friction.is_finite() && self.ball.friction >= 0.0) {
            return Err(invalid(
                "ball.friction".into(),
                format!(
                    "is {}; give a coefficient >= 0",
                    crate::error::num(self.ball.friction)
                ),
            ));
        }
        if self.ball.center_m.iter().any(|v| !v.is_finite()) {
            return Err(invalid(
                "ball.center_m".into(),
                "has a value that is not a finite number".into(),
            ));
        }
        let normal = glam::DVec3::from_array(self.palm_normal);
        if !(normal.is_finite() && (normal.length() - 1.0).abs() < 1e-6) {
            return Err(invalid(
                "palm_normal".into(),
                "is not a unit vector; write the plan again with `handplan grasp`".into(),
            ));
        }
        for (i, f) in self.fingers.iter().enumerate() {
            positive(&format!("fingers[{i}].tip_radius_m"), f.tip_radius_m)?;
            if f.tip_point_m
                .iter()
                .chain(&f.contact_normal)
                .any(|v| !v.is_finite())
            {
                return Err(invalid(
                    format!("fingers[{i}]"),
                    "has a value that is not a finite number".into(),
                ));
            }
        }
        for (i, p) in self.phases.iter().enumerate() {
            if !(p.start_s.is_finite() && p.end_s.is_finite() && p.start_s <= p.end_s) {
                return Err(invalid(
                    format!("phases[{i}]"),
                    format!(
                        "runs from {} to {} s; give finite times, start before end",
                        crate::error::num(p.start_s),
                        crate::error::num(p.end_s)
                    ),
                ));
            }
        }
        Ok(())
    }

    /// The hand the plan was made with, rebuilt from the plan's model and fingers, and the plan
    /// with its joints in the rebuilt model's order (MJCF orders a URDF's joints depth first).
    ///
    /// Errors: a model that does not read, fingers it does not have, or joints other than the
    /// plan's.
    pub fn with_hand(mut self) -> Result<(ChainPlan, crate::tree::chain_hand::ChainHand)> {
        let tree = crate::tree::mjcf::from_mjcf_str(&self.model_mjcf, "the plan's model_mjcf")?;
        let fingers: Vec<crate::tree::paper_finger::TreeFingerSpec> = self
            .fingers
            .iter()
            .map(|f| crate::tree::paper_finger::TreeFingerSpec {
                name: f.name.clone(),
                tip_body: f.tip_body.clone(),
                tip_point_m: glam::DVec3::from_array(f.tip_point_m),
                tip_radius_m: f.tip_radius_m,
                coupling: None,
                link_radii_m: [0.0; 3],
            })
            .collect();
        let mut hand =
            crate::tree::chain_hand::ChainHand::new(tree, &self.hand, &self.palm_body, &fingers)?;
        hand.palm_normal = Some(glam::DVec3::from_array(self.palm_normal));
        // Where each of the model's joints is in the plan's samples.
        let from: Vec<usize> = hand
            .tree
            .joints
            .iter()
            .map(|j| self.joint_names.iter().position(|n| *n == j.name))
            .collect::<Option<_>>()
            .filter(|v: &Vec<usize>| v.len() == self.joint_names.len())
            .ok_or_else(|| Error::InvalidPlan {
                source_name: "chain plan".into(),
                field: "model_mjcf".into(),
                reason: "its joints are not the plan's joint_names; write the plan again with \
                         `handplan grasp`"
                    .into(),
            })?;
        for s in &mut self.samples {
            s.q_rad = from.iter().map(|&k| s.q_rad[k]).collect();
        }
        self.joint_names = hand.tree.joints.iter().map(|j| j.name.clone()).collect();
        Ok((self, hand))
    }

    /// Reads a chain plan file, checking its format and that every sample has every joint and
    /// finger.
    pub fn from_json_str(text: &str, source_name: &str) -> Result<ChainPlan> {
        let invalid = |field: String, reason: String| Error::InvalidPlan {
            source_name: source_name.to_string(),
            field,
            reason,
        };
        let plan: ChainPlan = serde_json::from_str(text).map_err(|e| {
            invalid(
                format!("line {} column {}", e.line(), e.column()),
                format!("{e}; write the file with `handplan grasp`"),
            )
        })?;
        if plan.format != CHAIN_PLAN_FORMAT && plan.format != CHAIN_PLAN_FORMAT_V1 {
            return Err(invalid(
                "format".into(),
                format!(
                    "is `{}`; this reader takes `{CHAIN_PLAN_FORMAT}` and \
                     `{CHAIN_PLAN_FORMAT_V1}`",
                    plan.format
                ),
            ));
        }
        if let Some(turn) = plan.turn {
            let axis = glam::DVec3::from_array(turn.axis);
            let unit = axis.is_finite() && (axis.length() - 1.0).abs() < 1e-6;
            if !(unit && turn.angle_rad.is_finite()) {
                return Err(invalid(
                    "turn".into(),
                    "needs a unit axis and a finite angle; write the plan again with `handplan \
                     grasp`"
                        .into(),
                ));
            }
            if !plan.phases.iter().any(|p| p.name == "turn") {
                return Err(invalid(
                    "phases".into(),
                    "have no `turn` phase for the plan's turn; write the plan again with \
                     `handplan grasp`"
                        .into(),
                ));
            }
        }
        plan.validate_header(&invalid)?;
        let mut previous = f64::NEG_INFINITY;
        for (k, s) in plan.samples.iter().enumerate() {
            if s.t <= previous {
                return Err(invalid(
                    format!("samples[{k}].t"),
                    format!(
                        "is {} after {}; sample times must increase",
                        crate::error::num(s.t),
                        crate::error::num(previous)
                    ),
                ));
            }
            previous = s.t;
            if s.q_rad.len() != plan.joint_names.len() || s.tips_m.len() != plan.fingers.len() {
                return Err(invalid(
                    format!("samples[{k}]"),
                    format!(
                        "has {} joints and {} tips; the plan has {} joints and {} fingers",
                        s.q_rad.len(),
                        s.tips_m.len(),
                        plan.joint_names.len(),
                        plan.fingers.len()
                    ),
                ));
            }
            if !s.t.is_finite()
                || s.q_rad.iter().any(|v| !v.is_finite())
                || s.tips_m.iter().flatten().any(|v| !v.is_finite())
            {
                return Err(invalid(
                    format!("samples[{k}]"),
                    "has a value that is not a finite number".into(),
                ));
            }
        }
        Ok(plan)
    }
}
