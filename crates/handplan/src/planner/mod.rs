//! The planner: the four sub-processes of the paper, sampled at the control rate, with the grasp
//! chosen and re-planned until the checks pass: a [`Plan`].
//!
//! 1. `approach`: initial -> pre-grasp, in joint space (quintic).
//! 2. `grasp`: pre-grasp -> grasped, each semi-ball centre on a straight line to its contact;
//!    joints from exact IK on the finger's branch at every sample.
//! 3. `operate`: grasped -> operated, every contact moved rigidly with the object (eq. 11) along
//!    the object's interpolated compound motion (eq. 10).
//! 4. `return`: release (each tip backs off along its contact normal by the pre-grasp clearance,
//!    so that nothing sweeps through the ball), then joint space back to the initial pose.

use crate::check::{check_plan, CheckOptions, InterferenceEvent};
use crate::error::{Error, Result};
use crate::finger::{FingerJoints, JOINT_NAMES};
use crate::grasp::holds::{grasp_quality, holding_alpha, lift_holding_alpha, HoldSetup};
use crate::grasp::reach::{rotation_reach, Grasped, ReachOptions};
use crate::grasp::{self, FingerTargets, GraspTargets};
use crate::hand::{pose_to_row_major, Hand};
use crate::motion::CompoundMotion;
use crate::motion::ContactModel;
use crate::plan::{
    phase_at, Checks, GraspChoice, GripSchedule, Operation, Phase, PhaseKind, PhaseSummary, Plan,
    Sample, Unsettled, PHASE_NAMES, PLAN_FORMAT,
};
use crate::task::{GraspSelection, Task};
use crate::taxonomy::{self, GraspRequest};

/// How to plan.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlanOptions {
    /// Check interference along the whole motion and re-plan until a candidate is clean;
    /// `None` plans kinematically only.
    pub check: Option<CheckOptions>,
    /// What a gait's lift must leave: the fingers that stay holding the ball, their grip
    /// balanced ([`LiftTest::Balanced`], the default). The others are for comparison and
    /// negative controls.
    pub lift_test: LiftTest,
}

impl Default for PlanOptions {
    fn default() -> Self {
        PlanOptions {
            check: Some(CheckOptions::default()),
            lift_test: LiftTest::Balanced,
        }
    }
}

/// The test a gait's lift must pass: what the fingers that stay must do.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum LiftTest {
    /// Hold the ball under the task's gravity and balance their grip without friction
    /// ([`crate::grasp::holds::lift_holding_alpha`]).
    #[default]
    Balanced,
    /// Hold it by the wrench test alone ([`crate::grasp::holds::holding_alpha`]), friction
    /// allowed to carry an unbalanced grip: physics drops some of these plans.
    WrenchOnly,
    /// Nothing: every lift allowed (a negative control).
    Unchecked,
}

/// The re-planner's last resort: a pre-grasp clearance wider by this (m), so that the fingers
/// approach from farther out.
pub const EXTRA_CLEARANCE_M: f64 = 0.01;

/// Azimuth shifts (deg) the re-planner tries, after the task's own azimuths.
pub const AZIMUTH_SHIFTS_DEG: [f64; 5] = [0.0, 10.0, -10.0, 20.0, -20.0];

/// Plans `task` on `hand` with the default options: grasp choice, synthesis, the four phases,
/// every sample checked against the joint ranges and speed limit, interference checked along
/// the whole motion, re-planning until clean.
///
/// ```
/// use handplan::{planner::plan, task::Task, Hand};
/// let plan = plan(&Task::ball(), &Hand::bh4()).unwrap();
/// assert_eq!(plan.phases.len(), 4);
/// assert!(plan.samples.windows(2).all(|w| w[0].t < w[1].t));
/// assert!(plan.checks.as_ref().unwrap().interference.clean);
/// ```
pub fn plan(task: &Task, hand: &Hand) -> Result<Plan> {
    plan_with(task, hand, &PlanOptions::default())
}

/// A cylinder or a box is moved by translations, the semi-balls rolling on its surface (a
/// finger's last link turns as the finger follows the object, so rigidly carried contacts would
/// slip): the task with `contact = rolling`, or the reason a rotation cannot be planned (rolling
/// while the object turns is modelled on the ball only).
fn translation_task(task: &Task) -> Result<Task> {
    let (_, angle_deg) = gait::rotation_of(task);
    if angle_deg > 1e-9 {
        return Err(Error::Infeasible {
            phase: "operation".into(),
            finger: "all".into(),
            time_s: 0.0,
            reason: format!(
                "the operation turns the {} by {angle_deg:.2} deg; a cylinder or a box is moved by \
                 translations only (the fingertips rolling on it while it turns is modelled on the \
                 ball); set operation.rotation_xyz_deg to [0, 0, 0]",
                task.object.shape_name()
            ),
        });
    }
    let mut rolling = task.clone();
    rolling.contact = ContactModel::Rolling;
    Ok(rolling)
}

/// [`plan`] with options.
///
/// The re-planner walks the free choices in order: the contact plane's elevation (best joint
/// margin first), then the finger azimuths shifted together by [`AZIMUTH_SHIFTS_DEG`], then (when
/// checking) all of that again with a pre-grasp clearance wider by [`EXTRA_CLEARANCE_M`]. A
/// candidate is taken when it carries the whole motion within the limits and (when checking)
/// without interference; what was rejected and why is in the plan's `checks.replanning`.
pub fn plan_with(task: &Task, hand: &Hand, options: &PlanOptions) -> Result<Plan> {
    let translated_only;
    let task = if task.object.is_sphere() {
        task
    } else {
        translated_only = translation_task(task)?;
        &translated_only
    };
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
    let used = grasp::participating_fingers(hand, &grasp_type, task.object.center())?;
    let base_azimuths = grasp::azimuths(hand, task.object.center(), &task.grasp)?;
    let setup = HoldSetup::of_task(task);
    let (axis, angle_deg) = gait::rotation_of(task);
    let turns = angle_deg > 1e-9;
    let mut notes = Vec::new();
    let mut first_error = None;
    let mut first_interference: Option<Vec<InterferenceEvent>> = None;
    let mut best_refused: Option<(f64, String)> = None;
    let mut tried = 0usize;
    // Only interference makes a wider pre-grasp clearance worth trying.
    let given = task.grasp.pregrasp_clearance_m;
    let clearances = if options.check.is_some() {
        vec![given, (given + EXTRA_CLEARANCE_M).min(0.1)]
    } else {
        vec![given]
    };
    for clearance in clearances {
        let mut varied = task.clone();
        varied.grasp.pregrasp_clearance_m = clearance;
        for shift_deg in AZIMUTH_SHIFTS_DEG {
            let mut spec = varied.grasp.clone();
            let shift = shift_deg.to_radians();
            spec.finger_azimuths_rad = Some(base_azimuths.iter().map(|a| a + shift).collect());
            let candidates = match grasp::candidates(hand, &task.object, &spec, &used) {
                Ok(c) => c,
                Err(e) => {
                    notes.push(format!(
                        "azimuths shifted by {shift_deg} deg: no reachable grasp ({e})"
                    ));
                    first_error.get_or_insert(e);
                    continue;
                }
            };
            let mut scored = candidates
                .into_iter()
                .map(|targets| score(&varied, hand, &setup, targets, turns.then_some(axis)))
                .collect::<Result<Vec<_>>>()?;
            if turns && varied.contact == ContactModel::Rolling {
                // Grasps the operation's angle does not fit forwards: rolled back first where
                // it fits both ways (rolling contacts only: eq. 11 carries the contacts
                // rigidly, and a rolled-back grasp would be carried rigidly from elsewhere).
                let mut rolled_back = Vec::new();
                for c in &scored {
                    if c.reach_deg >= angle_deg + SINGLE_STROKE_MARGIN_DEG {
                        continue;
                    }
                    let backwards = reach_about(&varied, hand, &c.targets, -axis, 180.0);
                    // One stroke where it fits both ways; else a gait's first stroke from as
                    // far back as the grasp reaches.
                    let back_deg = preroll::roll_back_for(
                        angle_deg,
                        c.reach_deg,
                        backwards,
                        PRE_ROLL_MARGIN_DEG,
                    )
                    .unwrap_or(backwards - PRE_ROLL_MARGIN_DEG);
                    if back_deg <= 0.0 {
                        continue;
                    }
                    let Some(p) = preroll::pre_rolled(
                        hand,
                        &task.object,
                        &c.targets,
                        axis,
                        back_deg,
                        clearance,
                    ) else {
                        continue;
                    };
                    let mut rolled = score(&varied, hand, &setup, p.targets, Some(axis))?;
                    rolled.back_deg = p.back_deg;
                    rolled_back.push(rolled);
                }
                scored.extend(rolled_back);
            }
            // Holding first, then one stroke over a gait, then holding to spare, then the joint
            // margin (the candidates came in that order).
            scored.sort_by(|a, b| {
                let holds = |c: &Scored| c.alpha >= MIN_GRASP_ALPHA;
                let single = |c: &Scored| c.reach_deg >= angle_deg + SINGLE_STROKE_MARGIN_DEG;
                holds(b)
                    .cmp(&holds(a))
                    .then(single(b).cmp(&single(a)))
                    .then(
                        b.alpha
                            .min(ALPHA_ENOUGH)
                            .total_cmp(&a.alpha.min(ALPHA_ENOUGH)),
                    )
                    // Among gaits, the longer first stroke.
                    .then(if single(a) || single(b) {
                        std::cmp::Ordering::Equal
                    } else {
                        b.reach_deg.total_cmp(&a.reach_deg)
                    })
                    .then(
                        b.targets
                            .joint_margin_rad
                            .total_cmp(&a.targets.joint_margin_rad),
                    )
            });
            // A candidate whose gait cannot lift a finger is followed at once by the same grasp
            // with that finger moved towards the axis, where it rolls through the whole turn.
            let mut queue: std::collections::VecDeque<Scored> = scored.into();
            while let Some(candidate) = queue.pop_front() {
                let candidate = &candidate;
                let targets = &candidate.targets;
                tried += 1;
                let label = format!(
                    "contact plane {:.1} deg above the equator, azimuths shifted by {shift_deg} deg, \
                     pre-grasp clearance {clearance} m{}{}",
                    targets.elevation_rad.to_degrees(),
                    if candidate.back_deg > 0.0 {
                        format!(
                            ", rolled back {:.1} deg about the operation's axis",
                            candidate.back_deg
                        )
                    } else {
                        String::new()
                    },
                    candidate
                        .moved
                        .iter()
                        .map(|&k| format!(
                            ", {} moved towards the axis",
                            hand.fingers[k].finger.name()
                        ))
                        .collect::<String>()
                );
                if candidate.alpha < MIN_GRASP_ALPHA {
                    let quality = grasp_quality(&setup, hand, &candidate.contact_joints())?;
                    let why = format!(
                        "holds only {:.2} times the object's weight under the task's gravity \
                         (friction {}, grip {} N per finger{})",
                        candidate.alpha,
                        setup.friction,
                        setup.grip_force_n,
                        quality
                            .least_friction
                            .map_or(", not even with friction 10".to_string(), |mu| format!(
                                "; it would hold with friction {mu:.2}"
                            ))
                    );
                    notes.push(format!("{label}: rejected, {why}"));
                    if best_refused
                        .as_ref()
                        .is_none_or(|(a, _)| candidate.alpha > *a)
                    {
                        best_refused = Some((candidate.alpha, why));
                    }
                    continue;
                }
                if let Some(check) = &options.check {
                    // The key states first: a candidate that interferes there is not sampled at all.
                    if let Some(event) = key_state_interference(&varied, hand, targets, check) {
                        notes.push(format!(
                            "{label}: rejected, interference at the {} state: {} - {} by {:.4} m",
                            event.phase, event.a, event.b, event.depth_m
                        ));
                        // A finger moved towards the axis is a second try at a grasp whose gait
                        // failed: that failure, not the try's interference, is what to report.
                        if candidate.moved.is_empty() {
                            first_interference.get_or_insert(vec![event]);
                        }
                        continue;
                    }
                }
                // One stroke where the grasp reaches; a gait (rolling contacts) beyond.
                let one_stroke = !turns
                    || varied.contact == ContactModel::Fixed
                    || candidate.reach_deg >= angle_deg + SINGLE_STROKE_MARGIN_DEG;
                let mut gait_notes = Vec::new();
                let mut program = if one_stroke {
                    sampling::four_phases(&varied)
                } else {
                    let holds =
                        |joints: &[Option<crate::finger::FingerJoints>]| match options.lift_test {
                            LiftTest::Balanced => lift_holding_alpha(&setup, hand, joints),
                            LiftTest::WrenchOnly => holding_alpha(&setup, hand, joints),
                            LiftTest::Unchecked => Ok(f64::INFINITY),
                        };
                    match gait::plan_gait(&gait::GaitInput {
                        task: &varied,
                        hand,
                        targets,
                        holds: &holds,
                    }) {
                        Ok(g) => {
                            gait_notes = g.notes;
                            g.program
                        }
                        Err(failure) => {
                            let e = failure.error;
                            notes.push(format!(
                                "{label}: reaches {:.1} deg of {angle_deg:.1} in one stroke; \
                                 rejected, {e}",
                                candidate.reach_deg
                            ));
                            first_error.get_or_insert(e);
                            let retry = failure.unliftable.and_then(|stuck| {
                                pivot::next_move(&pivot::Retry {
                                    hand,
                                    object: &task.object,
                                    targets,
                                    moved: &candidate.moved,
                                    stuck,
                                    axis,
                                    total_deg: angle_deg,
                                    clearance_m: clearance,
                                })
                            });
                            if let Some((k, moved)) = retry {
                                let mut variant = score(&varied, hand, &setup, moved, Some(axis))?;
                                variant.back_deg = candidate.back_deg;
                                variant.moved = candidate.moved.clone();
                                variant.moved.push(k);
                                queue.push_front(variant);
                            }
                            continue;
                        }
                    }
                };
                let sampled = if one_stroke {
                    sample_program(&varied, hand, targets, &program)
                } else {
                    sample_gait(&varied, hand, targets, &mut program)
                };
                let sampled = match sampled {
                    Ok(sampled) => sampled,
                    Err(e) => {
                        notes.push(format!("{label}: rejected, {e}"));
                        first_error.get_or_insert(e);
                        continue;
                    }
                };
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
                    quality: Some(grasp_quality(&setup, hand, &candidate.contact_joints())?),
                    // The whole reach of the grasp taken (its score searched only as far as the
                    // operation).
                    reach_deg: turns.then(|| {
                        if one_stroke {
                            reach_about(&varied, hand, targets, axis, 180.0)
                        } else {
                            candidate.reach_deg
                        }
                    }),
                    rolled_back_deg: (candidate.back_deg > 0.0).then_some(candidate.back_deg),
                    moved_to_axis: candidate
                        .moved
                        .iter()
                        .map(|&k| hand.fingers[k].finger.name().to_string())
                        .collect(),
                };
                let mut plan = assemble(&varied, hand, targets, choice, sampled);
                let taken = format!(
                    "{label}: holds {:.2} times the object's weight; {}",
                    candidate.alpha,
                    if one_stroke {
                        "the operation in one stroke".to_string()
                    } else {
                        format!(
                            "reaches {:.1} deg of {angle_deg:.1} in one stroke: a gait",
                            candidate.reach_deg
                        )
                    }
                );
                // Where the grasp does not hold the ball still, the plan says so (searching on
                // for a candidate that does would cost every gait several times its time, and
                // on the demo's half turn none does).
                plan.unsettled = unsettled_along(&plan, hand, &setup);
                let Some(check) = &options.check else {
                    return Ok(plan);
                };
                let report = check_plan(&plan, hand, check);
                if report.clean {
                    notes.push(format!("{taken}; taken, clean"));
                    notes.extend(gait_notes);
                    plan.checks = Some(Checks {
                        interference: report,
                        replanning: notes,
                        physics: None,
                    });
                    return Ok(plan);
                }
                let worst = report
                    .deepest()
                    .map(|e| {
                        format!(
                            "{} - {} by {:.4} m at t = {:.3} s ({})",
                            e.a, e.b, e.depth_m, e.t, e.phase
                        )
                    })
                    .unwrap_or_default();
                notes.push(format!("{taken}; rejected, interference {worst}"));
                if candidate.moved.is_empty() {
                    first_interference.get_or_insert(report.interference);
                }
            }
        }
    }
    if let Some(events) = first_interference {
        return Err(Error::Interference {
            candidates: tried,
            events,
        });
    }
    if let (None, Some((_, why))) = (&first_error, &best_refused) {
        return Err(Error::Infeasible {
            phase: "grasp_choice".into(),
            finger: "all".into(),
            time_s: 0.0,
            reason: format!(
                "no candidate grasp holds the ball where the task puts the palm: the best {why}; \
                 grip harder (grasp.grip_force_n), raise the friction, or turn the palm"
            ),
        });
    }
    Err(first_error.unwrap_or_else(|| Error::Infeasible {
        phase: "grasp_synthesis".into(),
        finger: "all".into(),
        time_s: 0.0,
        reason: "no candidate grasp".into(),
    }))
}

/// The least multiple of the ball's weight a grasp must hold under the task's gravity to be
/// planned at all (the holding test of [`crate::grasp::holds`]).
pub const MIN_GRASP_ALPHA: f64 = 1.0;

/// Beyond this multiple of its weight, more holding does not rank a grasp higher (the joint
/// margin decides).
pub const ALPHA_ENOUGH: f64 = 2.0;

/// A grasp does the operation in one stroke when it can roll this much farther (deg).
pub const SINGLE_STROKE_MARGIN_DEG: f64 = 0.1;

/// How much reach (deg) a grasp rolled back for the operation keeps at either end of its stroke.
pub const PRE_ROLL_MARGIN_DEG: f64 = 2.0;

/// A candidate grasp with what ranks it.
struct Scored {
    /// How far (deg) the synthesised grasp was rolled back about the operation's axis (0: as
    /// synthesised).
    back_deg: f64,
    targets: GraspTargets,
    /// How many times the ball's weight it holds.
    alpha: f64,
    /// How far it rolls the ball about the operation's axis (deg; infinite when the task does
    /// not turn it).
    reach_deg: f64,
    /// The fingers moved towards the operation's axis ([`pivot`]), in the order they were.
    moved: Vec<usize>,
}

fn score(
    task: &Task,
    hand: &Hand,
    setup: &HoldSetup,
    targets: GraspTargets,
    axis: Option<glam::DVec3>,
) -> Result<Scored> {
    let joints: Vec<Option<crate::finger::FingerJoints>> = targets
        .fingers
        .iter()
        .map(|f| f.map(|f| f.contact_joints))
        .collect();
    // Ranked by the holding test alone; the whole quality (epsilon, volume, least friction)
    // only for the grasp taken, ten times the cost.
    let alpha = holding_alpha(setup, hand, &joints)?;
    // Searched only as far as ranking needs: whether one stroke does the operation.
    let up_to = gait::rotation_of(task).1 + SINGLE_STROKE_MARGIN_DEG + REACH_SEARCH_SLACK_DEG;
    let reach_deg = axis.map_or(f64::INFINITY, |axis| {
        reach_about(task, hand, &targets, axis, up_to)
    });
    Ok(Scored {
        back_deg: 0.0,
        alpha,
        targets,
        reach_deg,
        moved: Vec::new(),
    })
}

impl Scored {
    /// The fingers' joints at the grasp (`None`: not grasping).
    fn contact_joints(&self) -> Vec<Option<FingerJoints>> {
        self.targets
            .fingers
            .iter()
            .map(|f| f.map(|f| f.contact_joints))
            .collect()
    }
}

/// How far past the operation's angle (deg) a candidate's reach is searched when it is scored.
const REACH_SEARCH_SLACK_DEG: f64 = 0.5;

/// How far (deg) the grasp `targets` rolls the ball about `axis`, searched up to `up_to_deg`
/// (the reach, without the interference check: the plan's check comes after).
fn reach_about(
    task: &Task,
    hand: &Hand,
    targets: &GraspTargets,
    axis: glam::DVec3,
    up_to_deg: f64,
) -> f64 {
    let grasped = Grasped {
        joints: targets
            .fingers
            .iter()
            .zip(hand.initial_joints())
            .map(|(f, rest)| f.map_or(rest, |f| f.contact_joints))
            .collect(),
        holding: targets.fingers.iter().map(Option::is_some).collect(),
    };
    let defaults = ReachOptions::default();
    let options = ReachOptions {
        check: None,
        max_angle_deg: up_to_deg.min(defaults.max_angle_deg),
        ..defaults
    };
    rotation_reach(hand, &task.object, &grasped, axis, &options).max_angle_deg
}

/// The deepest interference at the pre-grasp or the grasped state, if any (its `phase` names the
/// state).
fn key_state_interference(
    task: &Task,
    hand: &Hand,
    targets: &GraspTargets,
    check: &CheckOptions,
) -> Option<InterferenceEvent> {
    let grasping: Vec<bool> = targets.fingers.iter().map(Option::is_some).collect();
    let initial = hand.initial_joints();
    let state = |pick: fn(&FingerTargets) -> FingerJoints| -> Vec<FingerJoints> {
        targets
            .fingers
            .iter()
            .zip(&initial)
            .map(|(f, rest)| f.as_ref().map_or(*rest, pick))
            .collect()
    };
    let centre = task.object.center();
    let states = [
        ("pre-grasp", state(|f| f.pregrasp_joints), false),
        ("grasped", state(|f| f.contact_joints), true),
    ];
    for (name, joints, touching) in states {
        let event = crate::check::check_posture(
            hand,
            &task.object,
            centre,
            &joints,
            &grasping,
            touching,
            check,
        );
        if let Some(e) = event {
            let time = if touching {
                phases_start(task, 2)
            } else {
                phases_start(task, 1)
            };
            return Some(InterferenceEvent {
                phase: format!("{name} state"),
                t: time,
                first_t: time,
                ..e
            });
        }
    }
    None
}

/// The start time of phase `index` (0 approach .. 3 return).
fn phases_start(task: &Task, index: usize) -> f64 {
    phase_bounds(task)[index].start_s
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
                kind: PhaseKind::of_v1_name(name),
                holding: Vec::new(),
                finger: None,
                note: String::new(),
            };
            start += d;
            phase
        })
        .collect()
}

/// The fastest joint between samples `before` and `after`: `(finger, joint, speed in rad/s)`.
fn fastest_joint(before: &Sample, after: &Sample) -> (usize, usize, f64) {
    let dt = after.t - before.t;
    let mut fastest = (0, 0, 0.0);
    for (i, (a, b)) in before.fingers.iter().zip(&after.fingers).enumerate() {
        for (j, (qa, qb)) in a.joints_rad.iter().zip(&b.joints_rad).enumerate() {
            let speed = (qb - qa).abs() / dt;
            if speed > fastest.2 {
                fastest = (i, j, speed);
            }
        }
    }
    fastest
}

/// One pass over the samples: every sample-to-sample joint speed against the limit (a branch
/// jump or a speed spike fails the plan here, naming the phase, the finger, the joint and the
/// time), and each phase's fastest joint and smallest margin to the joint limits.
fn summarise(
    task: &Task,
    hand: &Hand,
    samples: &[Sample],
    phases: &[Phase],
) -> Result<Vec<PhaseSummary>> {
    let limit = task.timing.max_joint_speed_rad_s;
    let mut summary: Vec<PhaseSummary> = phases
        .iter()
        .map(|p| PhaseSummary {
            name: p.name.clone(),
            duration_s: p.end_s - p.start_s,
            max_joint_speed_rad_s: 0.0,
            min_joint_margin_rad: f64::INFINITY,
        })
        .collect();
    // The phases that hold time t (a boundary sample belongs to both of its phases).
    let holding = |t: f64| {
        phases
            .iter()
            .enumerate()
            .filter(move |(_, p)| t >= p.start_s - 1e-12 && t <= p.end_s + 1e-12)
            .map(|(k, _)| k)
    };
    for (k, sample) in samples.iter().enumerate() {
        let t = sample.t;
        let margin = sample
            .fingers
            .iter()
            .enumerate()
            .map(|(i, f)| grasp::joint_margin(hand, i, &f.joints_rad))
            .fold(f64::INFINITY, f64::min);
        for p in holding(t) {
            summary[p].min_joint_margin_rad = summary[p].min_joint_margin_rad.min(margin);
        }
        if k == 0 {
            continue;
        }
        let before = samples[k - 1].t;
        let (finger, joint, speed) = fastest_joint(&samples[k - 1], sample);
        if speed > limit {
            let phase = phase_at(phases, t);
            // The timing field that sets the phase's duration.
            let field = match crate::plan::schedule::phase_at_time(phases, t).map(|p| p.kind) {
                Some(PhaseKind::Replace) => "replace_s",
                Some(PhaseKind::Operate) if phase != "operate" => "stroke_s",
                Some(PhaseKind::Approach) => "approach_s",
                Some(PhaseKind::Grasp) => "grasp_s",
                Some(PhaseKind::Operate) => "operate_s",
                _ => "return_s",
            };
            return Err(Error::Infeasible {
                phase: phase.to_string(),
                finger: hand.fingers[finger].finger.name().to_string(),
                time_s: t,
                reason: format!(
                    "{} moves at {speed:.3} rad/s, above the limit of {limit} rad/s (a branch \
                     jump or a fast phase); lengthen `timing.{field}` or raise \
                     `timing.max_joint_speed_rad_s`",
                    JOINT_NAMES[joint]
                ),
            });
        }
        // The step belongs to the phases holding both of its ends.
        for p in holding(t) {
            if before >= phases[p].start_s - 1e-12 {
                summary[p].max_joint_speed_rad_s = summary[p].max_joint_speed_rad_s.max(speed);
            }
        }
    }
    Ok(summary)
}

fn assemble(
    task: &Task,
    hand: &Hand,
    targets: &GraspTargets,
    grasp: GraspChoice,
    (samples, phases, summary): Sampled,
) -> Plan {
    let op: CompoundMotion = task.operation;
    let mut plan = Plan {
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
            contact: task.contact,
        },
        physics: task.physics,
        phases,
        rate_hz: task.timing.rate_hz,
        summary,
        samples,
        checks: None,
        unsettled: Vec::new(),
        contact_spans: Vec::new(),
        grip: GripSchedule::default(),
        arm: None,
        world: Vec::new(),
    };
    plan.derive_schedule(task.grasp.grip_force_n);
    plan
}

/// How often (samples) [`unsettled_along`] looks at a phase.
const SETTLE_EVERY: usize = 5;

/// The most instants of one phase [`unsettled_along`] looks at.
const SETTLE_LOOKS: usize = 200;

/// The first instant of each phase in which the object is held (the strokes and the
/// re-placements) where the fingers holding it do not hold it still
/// ([`crate::grasp::settle::settle`]), looked at every [`SETTLE_EVERY`] samples (at most
/// [`SETTLE_LOOKS`] instants) and at the phase's last.
fn unsettled_along(plan: &Plan, hand: &Hand, setup: &HoldSetup) -> Vec<Unsettled> {
    let mut found = Vec::new();
    for phase in plan
        .phases
        .iter()
        .filter(|p| matches!(p.kind, PhaseKind::Operate | PhaseKind::Replace))
    {
        let inside: Vec<&Sample> = plan
            .samples
            .iter()
            .filter(|s| s.t >= phase.start_s - 1e-12 && s.t <= phase.end_s + 1e-12)
            .collect();
        let last = inside.len().saturating_sub(1);
        // A long phase at a high rate is looked at in at most SETTLE_LOOKS instants.
        let every = SETTLE_EVERY.max(inside.len() / SETTLE_LOOKS);
        for (k, sample) in inside.iter().enumerate() {
            if k % every != 0 && k != last {
                continue;
            }
            let joints: Vec<Option<FingerJoints>> = sample
                .fingers
                .iter()
                .zip(&phase.holding)
                .map(|(f, &holds)| holds.then_some(f.joints_rad))
                .collect();
            let mut at = *setup;
            if let Some(pose) = crate::hand::pose_from_row_major(&sample.object_pose) {
                at.centre = pose.translation;
            }
            if let Some(reason) = crate::grasp::settle::settle(&at, hand, &joints).why_not() {
                found.push(Unsettled {
                    phase: phase.name.clone(),
                    t: sample.t,
                    reason,
                });
                break;
            }
        }
    }
    found
}

pub mod arm;
pub mod chain;
pub mod chain_choice;
pub mod chain_roll;
mod clearway;
mod gait;
mod pivot;
mod preroll;
mod release;
mod sampling;

#[cfg(test)]
pub(crate) use sampling::sample_plan;
use sampling::{sample_gait, sample_program, Sampled};

#[cfg(test)]
mod tests;
