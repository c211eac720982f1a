//! How far a grasp can move the held ball with its fingers rolling: along an axis, the largest
//! rotation (about the ball's centre) before a finger would leave its joint range, come within
//! the stated margin of a singular posture, touch with the rim of its semi-ball, or a body
//! interfere; along a direction, the largest translation.
//!
//! The motion is rolled in increments (1 deg, 1 mm by default) from the grasped state, every
//! increment checked; the first that fails is bisected to the resolution (0.05 deg, 0.01 mm), so
//! that the angle reported is one that works and the angle a resolution beyond it does not (the
//! planner's operate, which rolls the same way, plans the one and refuses the other).

use glam::{DQuat, DVec3};
use glamx::DPose3;
use serde::{Deserialize, Serialize};

use crate::check::{check_posture, CheckOptions};
use crate::error::Error;
use crate::finger::FingerJoints;
use crate::hand::Hand;
use crate::object::Object;
use crate::rolling::{RollState, RollStop, RollingFinger};

/// How the reach is searched.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ReachOptions {
    /// The rotation increment (deg).
    pub step_deg: f64,
    /// The resolution of the reported angle (deg).
    pub resolution_deg: f64,
    /// The largest rotation searched (deg): beyond half a turn the other sense is shorter.
    pub max_angle_deg: f64,
    /// The translation increment (m).
    pub step_m: f64,
    /// The resolution of the reported translation (m).
    pub resolution_m: f64,
    /// The largest translation searched (m).
    pub max_translation_m: f64,
    /// Interference checked at every increment with these tolerances (`None`: not checked).
    pub check: Option<CheckOptions>,
}

impl Default for ReachOptions {
    fn default() -> Self {
        ReachOptions {
            step_deg: 1.0,
            resolution_deg: 0.05,
            max_angle_deg: 180.0,
            step_m: 1e-3,
            resolution_m: 1e-5,
            max_translation_m: 0.05,
            check: Some(CheckOptions::default()),
        }
    }
}

/// The grasped state a reach starts from: every finger's joints and which fingers hold the ball.
#[derive(Debug, Clone, PartialEq)]
pub struct Grasped {
    /// Every finger's joints, in the hand's order.
    pub joints: Vec<FingerJoints>,
    /// Per finger, whether it holds (and rolls on) the ball.
    pub holding: Vec<bool>,
}

impl Grasped {
    /// The state a plan's manipulation starts from: every finger's joints at the start of its
    /// first operating phase (the grasped state) and the fingers holding the ball there.
    pub fn at_start_of(plan: &crate::plan::Plan) -> Option<Grasped> {
        let (start, _) = plan.manipulation_span()?;
        let phase = plan.phases.iter().find(|p| p.kind.manipulates())?;
        let sample = plan.samples.iter().find(|s| s.t >= start - 1e-9)?;
        Some(Grasped {
            joints: sample.fingers.iter().map(|f| f.joints_rad).collect(),
            holding: phase.holding.clone(),
        })
    }
}

/// What ended a reach.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum ReachStop {
    /// A finger cannot roll farther.
    Finger {
        /// Its name.
        finger: String,
        /// Why.
        stop: RollStop,
    },
    /// Two bodies would interfere.
    Interference {
        /// First body.
        a: String,
        /// Second body.
        b: String,
        /// How deep (m).
        depth_m: f64,
    },
    /// Nothing stopped it within the search (the largest rotation or translation searched).
    SearchLimit,
}

impl ReachStop {
    /// A stable name of the reason: `joint_limit`, `full_extension`, `tip_over_axis`, `rim`,
    /// `contact_lost`, `interference`, `search_limit`.
    pub fn kind(&self) -> &'static str {
        match self {
            ReachStop::Finger { stop, .. } => stop.kind(),
            ReachStop::Interference { .. } => "interference",
            ReachStop::SearchLimit => "search_limit",
        }
    }
}

impl std::fmt::Display for ReachStop {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            ReachStop::Finger { finger, stop } => write!(f, "{finger}: {stop}"),
            ReachStop::Interference { a, b, depth_m } => {
                write!(f, "{a} and {b} interfere ({:.2} mm)", depth_m * 1e3)
            }
            ReachStop::SearchLimit => write!(f, "nothing stops it within the search"),
        }
    }
}

/// The reach of a grasp along one rotation axis.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct AxisReach {
    /// The axis (unit, palm frame); the rotation is positive about it.
    pub axis: [f64; 3],
    /// The largest rotation that rolls (deg).
    pub max_angle_deg: f64,
    /// What stops it.
    pub stop: ReachStop,
}

/// The reach of a grasp along one translation direction.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DirectionReach {
    /// The direction (unit, palm frame).
    pub direction: [f64; 3],
    /// The largest translation that rolls (m).
    pub max_translation_m: f64,
    /// What stops it.
    pub stop: ReachStop,
}

/// `n` directions spread evenly over the unit sphere (the Fibonacci lattice): every axis and its
/// opposite sense are near some point.
pub fn fibonacci_sphere(n: usize) -> Vec<DVec3> {
    let golden = std::f64::consts::PI * (3.0 - 5f64.sqrt());
    (0..n)
        .map(|k| {
            let z = 1.0 - (2.0 * k as f64 + 1.0) / n as f64;
            let r = (1.0 - z * z).max(0.0).sqrt();
            let a = golden * k as f64;
            DVec3::new(r * a.cos(), r * a.sin(), z)
        })
        .collect()
}

/// The fingers rolling on the ball, at one pose of the ball.
#[derive(Clone)]
struct Rolled {
    states: Vec<Option<RollState>>,
}

struct Searcher<'a> {
    hand: &'a Hand,
    object: &'a Object,
    radius: f64,
    grasped: &'a Grasped,
    options: &'a ReachOptions,
}

impl Searcher<'_> {
    fn start(&self) -> Rolled {
        let centre = self.object.center();
        Rolled {
            states: self
                .grasped
                .joints
                .iter()
                .zip(&self.grasped.holding)
                .map(|(q, &h)| h.then(|| RollState::new(*q, DPose3::from_translation(centre))))
                .collect(),
        }
    }

    /// Rolls `from` to the ball pose `to`; the rolled state, or why not.
    fn roll(&self, from: &Rolled, to: &DPose3) -> Result<Rolled, ReachStop> {
        let mut next = from.clone();
        for (i, state) in next.states.iter_mut().enumerate() {
            let Some(state) = state else { continue };
            let rolling = RollingFinger {
                hand: self.hand,
                index: i,
                ball_radius_m: self.radius,
                shape: None,
            };
            rolling
                .advance(state, to)
                .map_err(|e| self.finger_stop(i, e))?;
        }
        if let Some(check) = &self.options.check {
            let joints: Vec<FingerJoints> = next
                .states
                .iter()
                .zip(&self.grasped.joints)
                .map(|(s, rest)| s.as_ref().map_or(*rest, |s| s.joints))
                .collect();
            let event = check_posture(
                self.hand,
                self.object,
                to.translation,
                &joints,
                &self.grasped.holding,
                true,
                check,
            );
            if let Some(e) = event {
                return Err(ReachStop::Interference {
                    a: e.a,
                    b: e.b,
                    depth_m: e.depth_m,
                });
            }
        }
        Ok(next)
    }

    fn finger_stop(&self, index: usize, error: Error) -> ReachStop {
        let finger = self.hand.fingers[index].finger.name().to_string();
        let stop = match error {
            Error::RollStopped { stop, .. } => stop,
            // The contact Jacobian itself singular: the contact is lost.
            _ => RollStop::ContactLost { drift_m: f64::NAN },
        };
        ReachStop::Finger { finger, stop }
    }

    /// The largest parameter in `[0, max]` (increments `step`, resolution `resolution`) at which
    /// `pose(parameter)` rolls from the grasped state, and what stops it.
    fn search(
        &self,
        pose: impl Fn(f64) -> DPose3,
        step: f64,
        resolution: f64,
        max: f64,
    ) -> (f64, ReachStop) {
        let mut good = (0.0, self.start());
        loop {
            if good.0 >= max {
                return (good.0, ReachStop::SearchLimit);
            }
            let next = (good.0 + step).min(max);
            match self.roll(&good.1, &pose(next)) {
                Ok(rolled) => good = (next, rolled),
                Err(stop) => return self.bisect(&pose, good, (next, stop), resolution),
            }
        }
    }

    /// Narrows `good` (rolls) and `bad` (does not) to `resolution`.
    fn bisect(
        &self,
        pose: &impl Fn(f64) -> DPose3,
        mut good: (f64, Rolled),
        mut bad: (f64, ReachStop),
        resolution: f64,
    ) -> (f64, ReachStop) {
        while bad.0 - good.0 > resolution {
            let middle = 0.5 * (good.0 + bad.0);
            match self.roll(&good.1, &pose(middle)) {
                Ok(rolled) => good = (middle, rolled),
                Err(stop) => bad = (middle, stop),
            }
        }
        (good.0, bad.1)
    }
}

/// The reach of `grasped` on the ball `object` rotating about `axis` (palm frame, through the
/// ball's centre).
///
/// ```
/// use handplan::grasp::reach::{rotation_reach, Grasped, ReachOptions};
/// use handplan::{planner::plan, task::Task, Hand};
/// let hand = Hand::bh4();
/// let plan = plan(&Task::ball(), &hand).unwrap();
/// let grasped = Grasped::at_start_of(&plan).unwrap();
/// let z = [0.0, 0.0, 1.0].into();
/// let about_z = rotation_reach(&hand, &plan.object, &grasped, z, &ReachOptions::default());
/// // The demo turns the ball 10 deg about z; its grasp could turn it much farther, until the
/// // fingers straighten.
/// assert!(about_z.max_angle_deg > 20.0, "{about_z:?}");
/// assert_eq!(about_z.stop.kind(), "full_extension");
/// ```
pub fn rotation_reach(
    hand: &Hand,
    object: &Object,
    grasped: &Grasped,
    axis: DVec3,
    options: &ReachOptions,
) -> AxisReach {
    // The ball's (rolling is modelled on the ball only; the planner and the CLI ask for the
    // reach of a ball alone).
    let radius_m = object
        .ball_radius_m()
        .unwrap_or_else(|| object.bounding_radius_m());
    let searcher = Searcher {
        hand,
        object,
        radius: radius_m,
        grasped,
        options,
    };
    let centre = object.center();
    let axis = axis.normalize();
    let pose =
        |deg: f64| DPose3::from_parts(centre, DQuat::from_axis_angle(axis, deg.to_radians()));
    let (max_angle_deg, stop) = searcher.search(
        pose,
        options.step_deg,
        options.resolution_deg,
        options.max_angle_deg,
    );
    AxisReach {
        axis: axis.to_array(),
        max_angle_deg,
        stop,
    }
}

/// The reach of `grasped` translating the ball along `direction` (palm frame).
pub fn translation_reach(
    hand: &Hand,
    object: &Object,
    grasped: &Grasped,
    direction: DVec3,
    options: &ReachOptions,
) -> DirectionReach {
    // The ball's (rolling is modelled on the ball only; the planner and the CLI ask for the
    // reach of a ball alone).
    let radius_m = object
        .ball_radius_m()
        .unwrap_or_else(|| object.bounding_radius_m());
    let searcher = Searcher {
        hand,
        object,
        radius: radius_m,
        grasped,
        options,
    };
    let centre = object.center();
    let direction = direction.normalize();
    let pose = |m: f64| DPose3::from_translation(centre + m * direction);
    let (max_translation_m, stop) = searcher.search(
        pose,
        options.step_m,
        options.resolution_m,
        options.max_translation_m,
    );
    DirectionReach {
        direction: direction.to_array(),
        max_translation_m,
        stop,
    }
}

#[cfg(test)]
mod tests;
