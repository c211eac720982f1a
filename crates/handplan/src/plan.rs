//! The four sub-processes of the paper, sampled at the control rate: a complete, timed motion of
//! every joint.
//!
//! 1. `approach`: initial -> pre-grasp, in joint space (quintic).
//! 2. `grasp`: pre-grasp -> grasped, each semi-ball centre on a straight line to its contact;
//!    joints from exact IK on the finger's branch at every sample.
//! 3. `operate`: grasped -> operated, every contact moved rigidly with the object (eq. 11) along
//!    the object's interpolated compound motion (eq. 10).
//! 4. `return`: release (each tip backs off along its contact normal by the pre-grasp clearance,
//!    so that nothing sweeps through the ball), then joint space back to the initial pose.

use glam::DVec3;
use glamx::DPose3;
use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::finger::{FingerJoints, JOINT_NAMES};
use crate::grasp::{self, FingerTargets, GraspTargets};
use crate::hand::{pose_to_row_major, Hand, HandModel, RowMajor4};
use crate::motion::CompoundMotion;
use crate::object::Object;
use crate::task::{GraspSelection, Task};
use crate::taxonomy::{self, GraspRequest};
use crate::trajectory::{lerp4, quintic, sample_times};

/// The `format` value of a plan file.
pub const PLAN_FORMAT: &str = "handplan.plan/1";

/// The phase names, in order.
pub const PHASE_NAMES: [&str; 4] = ["approach", "grasp", "operate", "return"];

/// The share of the return phase spent backing off the object before the joint-space return.
pub const RELEASE_SHARE: f64 = 0.3;

/// One phase's time span.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Phase {
    /// `approach`, `grasp`, `operate` or `return`.
    pub name: String,
    /// Start (s).
    pub start_s: f64,
    /// End (s).
    pub end_s: f64,
}

/// One finger at one sample.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct FingerSample {
    /// `[theta1, theta2, theta3, theta4]` (rad).
    pub joints_rad: FingerJoints,
    /// The semi-ball centre (palm frame, m).
    pub tip_m: [f64; 3],
}

/// The hand and the object at one instant.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Sample {
    /// Time (s).
    pub t: f64,
    /// Every finger, in the hand's order.
    pub fingers: Vec<FingerSample>,
    /// The object's pose (palm frame), row-major 4x4.
    pub object_pose: RowMajor4,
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
    /// The elevation of the contact plane above the ball's equator (rad).
    pub plane_elevation_rad: f64,
    /// The height of the contact plane (palm z, m).
    pub plane_height_m: f64,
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
    /// The four phases.
    pub phases: Vec<Phase>,
    /// The sampling rate (Hz).
    pub rate_hz: f64,
    /// Per-phase summary.
    pub summary: Vec<PhaseSummary>,
    /// The samples, in time order.
    pub samples: Vec<Sample>,
}

/// Plans `task` on `hand`: grasp choice, synthesis, the four phases, every sample checked.
///
/// ```
/// use handplan::{plan::plan, task::Task, Hand};
/// let plan = plan(&Task::ball(), &Hand::bh4()).unwrap();
/// assert_eq!(plan.phases.len(), 4);
/// assert!(plan.samples.windows(2).all(|w| w[0].t < w[1].t));
/// ```
pub fn plan(task: &Task, hand: &Hand) -> Result<Plan> {
    let (grasp_type, chosen_by) = match task.grasp.selection {
        GraspSelection::Given(g) => (g, "given"),
        GraspSelection::Auto => {
            let request = GraspRequest {
                shape: task.object.shape_class(),
                size_m: task.object.size_m(),
                hand_fingers: hand.fingers.len(),
                in_hand_motion: true,
            };
            let chosen = taxonomy::choose(&request).map_err(|reason| Error::Infeasible {
                phase: "grasp_choice".into(),
                finger: "all".into(),
                time_s: 0.0,
                reason,
            })?;
            (chosen, "auto")
        }
    };
    let used = grasp::participating_fingers(hand, &grasp_type)?;
    let candidates = grasp::candidates(hand, &task.object, &task.grasp, &used)?;
    // Re-plan over the free choice of contact plane: the first that carries the whole motion.
    let mut first_error = None;
    for targets in &candidates {
        match sample_plan(task, hand, targets) {
            Ok((samples, phases)) => {
                let choice = GraspChoice {
                    id: grasp_type.id,
                    name: grasp_type.name.to_string(),
                    chosen_by: chosen_by.to_string(),
                    fingers: hand
                        .fingers
                        .iter()
                        .zip(&used)
                        .filter(|(_, &u)| u)
                        .map(|(m, _)| m.finger.name().to_string())
                        .collect(),
                    plane_elevation_rad: targets.elevation_rad,
                    plane_height_m: targets.plane_height_m,
                };
                return Ok(assemble(task, hand, targets, choice, samples, phases));
            }
            Err(e) => {
                first_error.get_or_insert(e);
            }
        }
    }
    Err(first_error.unwrap_or_else(|| Error::Infeasible {
        phase: "grasp_synthesis".into(),
        finger: "all".into(),
        time_s: 0.0,
        reason: "no candidate grasp".into(),
    }))
}

fn phase_bounds(task: &Task) -> Vec<Phase> {
    let t = &task.timing;
    let durations = [t.approach_s, t.grasp_s, t.operate_s, t.return_s];
    let mut start = 0.0;
    PHASE_NAMES
        .iter()
        .zip(durations)
        .map(|(name, d)| {
            let phase = Phase {
                name: name.to_string(),
                start_s: start,
                end_s: start + d,
            };
            start += d;
            phase
        })
        .collect()
}

/// The state of every finger along a Cartesian path, by exact IK on the finger's branch.
struct CartesianTracker<'a> {
    hand: &'a Hand,
    targets: &'a GraspTargets,
    /// Fingers that do not grasp stay here.
    resting: Vec<FingerSample>,
    previous: Vec<FingerJoints>,
    buffer: Vec<crate::finger::IkSolution>,
}

impl CartesianTracker<'_> {
    /// Every finger at time `t`: the grasping ones at `point(targets)` by IK, the others at rest.
    fn track_all(
        &mut self,
        phase: &str,
        t: f64,
        point: impl Fn(&FingerTargets) -> DVec3,
    ) -> Result<Vec<FingerSample>> {
        let targets = self.targets;
        (0..self.resting.len())
            .map(|i| match &targets.fingers[i] {
                None => Ok(self.resting[i]),
                Some(f) => self.track(i, point(f), phase, t),
            })
            .collect()
    }

    fn track(&mut self, finger: usize, target: DVec3, phase: &str, t: f64) -> Result<FingerSample> {
        let mounted = &self.hand.fingers[finger];
        let in_base = mounted.palm_from_base.inverse_transform_point(target);
        let reference = self.previous[finger];
        mounted
            .finger
            .inverse_into(in_base, Some(&reference), &mut self.buffer)
            .map_err(|e| Error::Infeasible {
                phase: phase.into(),
                finger: mounted.finger.name().into(),
                time_s: t,
                reason: format!("the tip path leaves the workspace: {e}"),
            })?;
        let joints = self.buffer[0].joints;
        self.previous[finger] = joints;
        Ok(FingerSample {
            joints_rad: joints,
            tip_m: target.to_array(),
        })
    }
}

type Sampled = (Vec<Sample>, Vec<Phase>);

fn sample_plan(task: &Task, hand: &Hand, targets: &GraspTargets) -> Result<Sampled> {
    let phases = phase_bounds(task);
    let rate = task.timing.rate_hz;
    let initial = hand.initial_joints();
    let held_pose = DPose3::from_translation(task.object.center());
    let held_matrix = pose_to_row_major(&held_pose);
    let operation = task.operation;
    let finger_count = hand.fingers.len();
    let pregrasp_joints: Vec<FingerJoints> = targets
        .fingers
        .iter()
        .zip(&initial)
        .map(|(f, rest)| f.map_or(*rest, |f| f.pregrasp_joints))
        .collect();
    let total_samples = (task.timing.total_s() * rate).ceil() as usize + 2;
    let mut samples = Vec::with_capacity(total_samples);
    let joint_sample = |i: usize, joints: FingerJoints| FingerSample {
        joints_rad: joints,
        tip_m: hand.tip_in_palm(i, &joints).to_array(),
    };

    // 1. approach: joint space.
    let approach = &phases[0];
    for t in sample_times(approach.start_s, approach.end_s, rate, false) {
        let s = quintic((t - approach.start_s) / (approach.end_s - approach.start_s));
        let fingers = (0..finger_count)
            .map(|i| joint_sample(i, lerp4(&initial[i], &pregrasp_joints[i], s)))
            .collect::<Vec<_>>();
        samples.push(Sample {
            t,
            fingers,
            object_pose: held_matrix,
        });
    }

    // 2. grasp: straight lines in Cartesian space.
    let mut tracker = CartesianTracker {
        hand,
        targets,
        resting: (0..finger_count)
            .map(|i| joint_sample(i, initial[i]))
            .collect(),
        previous: pregrasp_joints.clone(),
        buffer: Vec::with_capacity(4),
    };
    let grasp_phase = &phases[1];
    for t in sample_times(grasp_phase.start_s, grasp_phase.end_s, rate, false) {
        let s = quintic((t - grasp_phase.start_s) / (grasp_phase.end_s - grasp_phase.start_s));
        let fingers = tracker.track_all("grasp", t, |f| f.pregrasp.lerp(f.contact, s))?;
        samples.push(Sample {
            t,
            fingers,
            object_pose: held_matrix,
        });
    }

    // 3. operate: contacts carried rigidly by the object's interpolated motion (eq. 11).
    let operate = &phases[2];
    for t in sample_times(operate.start_s, operate.end_s, rate, false) {
        let s = quintic((t - operate.start_s) / (operate.end_s - operate.start_s));
        let moved_from_held = operation.transform_at(s);
        let fingers = tracker.track_all("operate", t, |f| moved_from_held * f.contact)?;
        samples.push(Sample {
            t,
            fingers,
            object_pose: pose_to_row_major(&(moved_from_held * held_pose)),
        });
    }

    // 4. return: back off along the moved normals, then joint space to the initial pose.
    let moved_from_held = operation.transform();
    let operated_pose = pose_to_row_major(&(moved_from_held * held_pose));
    let back = &phases[3];
    let release_end = back.start_s + RELEASE_SHARE * (back.end_s - back.start_s);
    let clearance = task.grasp.pregrasp_clearance_m;
    let backed_off = |f: &FingerTargets, s: f64| {
        moved_from_held * f.contact + s * clearance * moved_from_held.transform_vector(f.normal)
    };
    for t in sample_times(back.start_s, release_end, rate, false) {
        let s = quintic((t - back.start_s) / (release_end - back.start_s));
        let fingers = tracker.track_all("return", t, |f| backed_off(f, s))?;
        samples.push(Sample {
            t,
            fingers,
            object_pose: operated_pose,
        });
    }
    // The released posture: exact IK at the end of the back-off.
    let released: Vec<FingerJoints> = tracker
        .track_all("return", release_end, |f| backed_off(f, 1.0))?
        .iter()
        .map(|f| f.joints_rad)
        .collect();
    for t in sample_times(release_end, back.end_s, rate, true) {
        let s = quintic((t - release_end) / (back.end_s - release_end));
        let fingers = (0..finger_count)
            .map(|i| joint_sample(i, lerp4(&released[i], &initial[i], s)))
            .collect();
        samples.push(Sample {
            t,
            fingers,
            object_pose: operated_pose,
        });
    }

    check_speeds(task, hand, &samples, &phases)?;
    Ok((samples, phases))
}

/// The fastest joint between two consecutive samples: `(finger, joint, speed in rad/s)`.
fn fastest_joint(a: &Sample, b: &Sample) -> (usize, usize, f64) {
    let dt = b.t - a.t;
    let mut fastest = (0, 0, 0.0);
    for (i, (fa, fb)) in a.fingers.iter().zip(&b.fingers).enumerate() {
        for (j, (qa, qb)) in fa.joints_rad.iter().zip(&fb.joints_rad).enumerate() {
            let speed = (qb - qa).abs() / dt;
            if speed > fastest.2 {
                fastest = (i, j, speed);
            }
        }
    }
    fastest
}

/// Every sample-to-sample joint speed against the limit: a branch jump or a speed spike fails the
/// plan here, naming the phase, the finger, the joint and the time.
fn check_speeds(task: &Task, hand: &Hand, samples: &[Sample], phases: &[Phase]) -> Result<()> {
    let limit = task.timing.max_joint_speed_rad_s;
    for pair in samples.windows(2) {
        let (finger, joint, speed) = fastest_joint(&pair[0], &pair[1]);
        if speed > limit {
            let phase = phase_at(phases, pair[1].t);
            return Err(Error::Infeasible {
                phase: phase.to_string(),
                finger: hand.fingers[finger].finger.name().to_string(),
                time_s: pair[1].t,
                reason: format!(
                    "{} moves at {speed:.3} rad/s, above the limit of {limit} rad/s (a branch \
                     jump or a fast phase); lengthen `timing.{phase}_s` or raise \
                     `timing.max_joint_speed_rad_s`",
                    JOINT_NAMES[joint]
                ),
            });
        }
    }
    Ok(())
}

/// The name of the phase holding time `t` (the last phase for its end time).
pub fn phase_at(phases: &[Phase], t: f64) -> &str {
    phases
        .iter()
        .find(|p| t >= p.start_s && t < p.end_s)
        .or(phases.last())
        .map_or("", |p| p.name.as_str())
}

fn assemble(
    task: &Task,
    hand: &Hand,
    targets: &GraspTargets,
    grasp: GraspChoice,
    samples: Vec<Sample>,
    phases: Vec<Phase>,
) -> Plan {
    let summary = phases
        .iter()
        .map(|phase| {
            let inside: Vec<&Sample> = samples
                .iter()
                .filter(|s| s.t >= phase.start_s - 1e-12 && s.t <= phase.end_s + 1e-12)
                .collect();
            let max_speed = inside
                .windows(2)
                .map(|pair| fastest_joint(pair[0], pair[1]).2)
                .fold(0.0, f64::max);
            let margin = inside
                .iter()
                .flat_map(|s| s.fingers.iter().enumerate())
                .map(|(i, f)| grasp::joint_margin(hand, i, &f.joints_rad))
                .fold(f64::INFINITY, f64::min);
            PhaseSummary {
                name: phase.name.clone(),
                duration_s: phase.end_s - phase.start_s,
                max_joint_speed_rad_s: max_speed,
                min_joint_margin_rad: margin,
            }
        })
        .collect();
    let op: CompoundMotion = task.operation;
    Plan {
        format: PLAN_FORMAT.to_string(),
        hand: hand.to_model(),
        object: task.object,
        grasp,
        contacts_m: targets
            .fingers
            .iter()
            .map(|f| f.map(|f| f.contact.to_array()))
            .collect(),
        pregrasp_m: targets
            .fingers
            .iter()
            .map(|f| f.map(|f| f.pregrasp.to_array()))
            .collect(),
        operation: Operation {
            matrix: pose_to_row_major(&op.transform()),
            translation_m: op.translation_m,
            rotation_xyz_rad: op.rotation_xyz_rad,
            base_point_m: op.base_point_m,
        },
        phases,
        rate_hz: task.timing.rate_hz,
        summary,
        samples,
    }
}

#[cfg(test)]
mod tests;
