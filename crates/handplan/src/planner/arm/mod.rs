//! A hand on an arm (issue 14): the arm picks the object up from the box it rests on, the hand
//! operates it, the arm puts it down elsewhere. One plan of both, at the control rate.
//!
//! The hand's plan is made first, as for a hand alone, with gravity as it is when the palm faces
//! down over the pick ([`crate::arm::pick::palm_over`]; the palm's yaw does not change it). The
//! arm's motion ([`crate::arm::pick::pick_place_options`]) is then woven into it: the hand's
//! timeline is paused while the arm moves, and the arm stands still while the hand moves.
//!
//! | phase | arm | hand | the object |
//! |---|---|---|---|
//! | `arm to pre-grasp` | joint space from home | initial posture | rests on its box |
//! | `approach` | still, the palm `approach_m` above the grasp | to its pre-grasp | rests |
//! | `arm approach` | straight down to the grasp pose | pre-grasp | rests |
//! | `grasp` | still | closes (Cartesian) | rests, then gripped |
//! | `lift` | straight up `lift_m` | holds | held |
//! | `operate`, gait phases | still | operates | moved in the hand |
//! | `carry`, `lower` | straight over the place (or in joint space), straight down | holds | held |
//! | `unload` | still | the grip lets go, the fingers stay | rests on its box |
//! | `release` | still | lets go, backs off | rests on its box |
//! | `retract` | straight up | open | rests |
//! | `return` | still | back to its initial posture | rests |
//! | `arm home` | joint space home | initial | rests |
//!
//! Every straight line keeps the IK configuration and the singularity margins; joint speeds stay
//! within `joint_speed_rad_s` and their accelerations within `joint_acceleration_rad_s2` (each
//! phase's duration is stretched until they do). With the check, the whole system is checked (the hand in its palm frame, the arm, the hand, the object
//! and the world's boxes in the world frame, [`crate::check::check_plan`]); a motion that
//! interferes is re-planned with the next yaw and configuration, the reason recorded.

use glam::{DQuat, DVec3};
use glamx::DPose3;

use super::PlanOptions;
use crate::arm::path::LineLimits;
use crate::arm::pick::{palm_over, pick_place_options, ArmPickPlan, ArmSegment};
use crate::arm::{bh4_on_puma560, joint_distance, Arm, ArmJoints};
use crate::check::check_plan;
use crate::error::{Error, Result};
use crate::hand::{pose_from_row_major, pose_to_row_major, Hand, RowMajor4};
use crate::object::Object;
use crate::plan::{
    Checks, GripKey, Phase, PhaseKind, PhaseSummary, Plan, PlanArm, Sample, PLAN_FORMAT_ARM,
    RELEASE_SHARE,
};
use crate::task::{ArmTask, Task};
use crate::trajectory::{quintic, QUINTIC_PEAK_ACCELERATION, QUINTIC_PEAK_RATE};
use crate::world::{resting_on, RESTING_TOLERANCE_M};

/// How many of the arm's yaws and configurations (best joint margin first) the re-planner tries
/// against interference before it gives up.
pub const ARM_CANDIDATES: usize = 8;

/// The shortest an arm phase lasts (s).
pub const MIN_ARM_PHASE_S: f64 = 0.3;

/// How long (s) the grip takes to let go of the object put down, before the fingers back off.
pub const UNLOAD_S: f64 = 0.3;

/// The arm with the task's palm mount: the task's `[arm] palm_xyz_m` / `palm_rpy_deg`, else the
/// arm file's own tool, else the built-in pairing's ([`bh4_on_puma560`]).
pub fn mounted_arm(arm: &Arm, task: &ArmTask) -> Arm {
    let tool = match task.flange_from_palm {
        Some(pose) => pose,
        None if arm.flange_from_tool() != DPose3::IDENTITY => arm.flange_from_tool(),
        None => bh4_on_puma560(),
    };
    arm.clone().with_mounts(arm.world_from_base(), tool)
}

/// Plans `task` (which has an `[arm]`) with `hand` on `arm`: see the module's table.
///
/// Errors: the task's own errors as [`super::plan_with`] gives them; [`Error::InvalidTask`]
/// when the object does not rest on a box at the pick or the place or a box stands in the arm's
/// pedestal; the arm planner's [`Error::PoseOutOfReach`] and [`Error::ArmPathBlocked`];
/// [`Error::Interference`] when no candidate is clean.
pub fn plan_on_arm(task: &Task, hand: &Hand, arm: &Arm, options: &PlanOptions) -> Result<Plan> {
    let Some(arm_task) = task.arm.as_ref() else {
        return Err(task_error(
            "arm",
            "is missing; a task planned on an arm needs an [arm] section".into(),
        ));
    };
    let arm = mounted_arm(arm, arm_task);
    check_world_fits(task, &arm)?;
    let centre = task.object.center();
    let mut hand_task = task.clone();
    hand_task.physics.world_from_palm =
        pose_to_row_major(&palm_over(arm_task.pick_place.pick_m, centre, 0.0));
    let hand_plan = super::plan_with(&hand_task, hand, options)?;
    let at_release = release_index(&hand_plan);
    let placed_in_palm = object_centre(&hand_plan.samples[at_release].object_pose);
    check_resting(
        task,
        placed_in_palm,
        "arm.place_m",
        arm_task.pick_place.place_m,
    )?;
    let candidates = pick_place_options(
        &arm,
        [centre, placed_in_palm],
        &arm_task.pick_place,
        &LineLimits::default(),
    )?;
    let mut notes: Vec<String> = candidates[0].notes.clone();
    let mut first_events = None;
    let mut tried = 0;
    for (k, candidate) in candidates.iter().take(ARM_CANDIDATES).enumerate() {
        let mut plan = weave(&hand_plan, &arm, arm_task, candidate, task)?;
        let Some(check_options) = options.check else {
            if let Some(a) = plan.arm.as_mut() {
                a.notes = notes;
            }
            return Ok(plan);
        };
        let report = check_plan(&plan, hand, &check_options);
        let label = format!(
            "arm candidate {} (configuration {}, yaw {:.0} deg)",
            k + 1,
            candidate.config,
            candidate.yaw_rad.to_degrees()
        );
        if report.clean {
            notes.push(format!("{label}: clean"));
            let mut replanning = hand_plan
                .checks
                .as_ref()
                .map(|c| c.replanning.clone())
                .unwrap_or_default();
            replanning.extend(notes.iter().skip(candidates[0].notes.len()).cloned());
            if let Some(a) = plan.arm.as_mut() {
                a.notes = notes;
            }
            plan.checks = Some(Checks {
                interference: report,
                replanning,
                physics: None,
            });
            return Ok(plan);
        }
        if let Some(event) = report.deepest() {
            notes.push(format!(
                "{label}: rejected, {} and {} interfere {:.1} mm deep at t = {:.2} s ({})",
                event.a,
                event.b,
                event.depth_m * 1e3,
                event.t,
                event.phase
            ));
        }
        // The error names the first candidate's interference, as the hand's re-planner does.
        first_events.get_or_insert(report.interference);
        tried = k + 1;
    }
    match first_events {
        Some(events) => Err(Error::Interference {
            candidates: tried,
            events,
        }),
        None => Err(task_error("arm", "no arm candidate to try".into())),
    }
}

fn task_error(field: &str, reason: String) -> Error {
    Error::InvalidTask {
        source_name: "task".into(),
        line: None,
        field: field.into(),
        reason,
    }
}

fn object_centre(rows: &RowMajor4) -> DVec3 {
    DVec3::new(rows[0][3], rows[1][3], rows[2][3])
}

/// Half the object's height (m) when its orientation in the world is `rotation`.
fn half_height_m(object: &Object, rotation: DQuat) -> f64 {
    let up_in_object = rotation.inverse() * DVec3::Z;
    match *object {
        Object::Sphere { radius_m, .. } => radius_m,
        Object::Box { size_m, .. } => {
            (up_in_object.abs() * DVec3::from_array(size_m) / 2.0).element_sum()
        }
        Object::Cylinder {
            radius_m, length_m, ..
        } => {
            let along = up_in_object.z.abs();
            along * length_m / 2.0 + radius_m * (1.0 - along * along).max(0.0).sqrt()
        }
    }
}

/// The object must rest on a box at the pick, and no box may stand in the arm's pedestal (the
/// place is checked once the hand's plan says where the object ends in the palm; its
/// orientation is the task's at both, as only the ball turns in the hand).
fn check_world_fits(task: &Task, arm: &Arm) -> Result<()> {
    let Some(arm_task) = &task.arm else {
        return Ok(());
    };
    let pedestal = arm.bodies(&arm_task.pick_place.home)[0];
    for b in &task.world_boxes {
        let centre = DVec3::from_array(b.center_m);
        let [p, q] = pedestal.ends_m.map(|e| e - centre);
        let gap = crate::check::segment_box_distance(p, q, b.half_extents_m()) - pedestal.radius_m;
        if gap < 0.0 {
            return Err(task_error(
                "world.boxes",
                format!(
                    "`{}` stands in the arm's pedestal (its capsule of radius {:.3} m from {} to \
                     {}, world frame); move the box or the arm's base",
                    b.name,
                    pedestal.radius_m,
                    show(pedestal.ends_m[0]),
                    show(pedestal.ends_m[1])
                ),
            ));
        }
    }
    check_resting(
        task,
        task.object.center(),
        "arm.pick_m",
        arm_task.pick_place.pick_m,
    )?;
    Ok(())
}

fn show(p: DVec3) -> String {
    format!("({:.3}, {:.3}, {:.3}) m", p.x, p.y, p.z)
}

/// The object, held at `at_in_palm` (palm frame) with its centre at `point` (the task's `field`),
/// rests on a box's top.
fn check_resting(task: &Task, at_in_palm: DVec3, field: &str, point: DVec3) -> Result<()> {
    let palm = palm_over(point, at_in_palm, 0.0);
    let half = half_height_m(&task.object, palm.rotation * task.object.orientation());
    let bottom = point - DVec3::Z * half;
    if task.world_boxes.is_empty() {
        return Err(task_error(
            "world.boxes",
            "is empty; the arm picks the object up from a box it rests on: add a \
             [[world.boxes]] table under arm.pick_m"
                .into(),
        ));
    }
    if resting_on(&task.world_boxes, bottom, RESTING_TOLERANCE_M).is_some() {
        return Ok(());
    }
    let under = task
        .world_boxes
        .iter()
        .filter(|b| b.covers(bottom, 0.0) && b.top_m() <= bottom.z + RESTING_TOLERANCE_M)
        .max_by(|a, b| a.top_m().total_cmp(&b.top_m()));
    let reason = match under {
        Some(b) => format!(
            "puts the {}'s lowest point at z = {:.4} m, not on `{}` (its top at z = {:.4} m); set \
             its z to {:.4}",
            task.object.shape_name(),
            bottom.z,
            b.name,
            b.top_m(),
            point.z - bottom.z + b.top_m()
        ),
        None => format!(
            "puts the {} over no box of the world (its lowest point at {}); move it over the \
             table",
            task.object.shape_name(),
            show(bottom)
        ),
    };
    Err(task_error(field, reason))
}

/// The index of the hand plan's sample at the start of its release (the first of `return`).
fn release_index(plan: &Plan) -> usize {
    let start = plan
        .span_of(PhaseKind::Return)
        .map_or(f64::INFINITY, |s| s.0);
    plan.samples
        .iter()
        .position(|s| s.t >= start - 1e-9)
        .unwrap_or(plan.samples.len() - 1)
}

/// The last sample at or before `t`.
fn sample_at_or_before(plan: &Plan, t: f64) -> usize {
    plan.samples
        .partition_point(|s| s.t <= t + 1e-9)
        .saturating_sub(1)
}

/// A pause of the hand's timeline while the arm moves.
struct Pause {
    /// The hand's sample the arm moves after (its posture is kept).
    after: usize,
    name: &'static str,
    /// The arm's postures at the pause's samples (the last its end).
    arm: Vec<ArmJoints>,
    /// Whether the hand holds the object.
    held: bool,
    /// When it starts on the combined timeline (s), once woven.
    start_s: f64,
}

/// The arm's postures along a segment at the plan's rate, timed so that no joint exceeds
/// `speed` and the palm no more than `line_speed` along a line.
fn timed(segment: &ArmSegment, arm: &Arm, rate: f64, limits: &ArmTask) -> Vec<ArmJoints> {
    let (speed, line_speed, acceleration) = (
        limits.joint_speed_rad_s,
        limits.line_speed_m_s,
        limits.joint_acceleration_rad_s2,
    );
    let q = &segment.joints;
    let steps = q.len().saturating_sub(1).max(1);
    let largest_step = q
        .windows(2)
        .map(|w| joint_distance(&w[0], &w[1]))
        .fold(0.0, f64::max);
    let length = match (q.first(), q.last()) {
        (Some(a), Some(b)) if segment.cartesian => {
            (arm.forward(b).translation - arm.forward(a).translation).length()
        }
        _ => 0.0,
    };
    // The path's bend: the largest second difference of its postures.
    let largest_bend = q
        .windows(3)
        .map(|w| {
            (0..6)
                .map(|j| (w[2][j] - 2.0 * w[1][j] + w[0][j]).abs())
                .fold(0.0, f64::max)
        })
        .fold(0.0, f64::max);
    let n_steps = steps as f64;
    // Per unit of the path parameter s: the joints' largest rate q'(s) and bend q''(s).
    let (rate_s, bend_s) = (largest_step * n_steps, largest_bend * n_steps * n_steps);
    // The time law's peak rate times the path's steepest stretch, over the allowed speed; and
    // q'' = q'(s) s'' + q''(s) s'^2 at the law's peaks, over the allowed acceleration.
    let duration = (QUINTIC_PEAK_RATE * rate_s / speed)
        .max(QUINTIC_PEAK_RATE * length / line_speed)
        .max(
            ((QUINTIC_PEAK_ACCELERATION * rate_s + QUINTIC_PEAK_RATE.powi(2) * bend_s)
                / acceleration)
                .sqrt(),
        )
        .max(MIN_ARM_PHASE_S);
    let n = (duration * rate - 1e-9).ceil().max(1.0) as usize;
    let ends = match (q.first(), q.last()) {
        (Some(a), Some(b)) if segment.cartesian => arm
            .config_of(a)
            .ok()
            .map(|c| (c, arm.forward(a), arm.forward(b))),
        _ => None,
    };
    (1..=n)
        .map(|k| {
            let s = quintic(k as f64 / n as f64);
            let along = s * steps as f64;
            let i = (along.floor() as usize).min(steps - 1).min(q.len() - 1);
            let (a, b) = (q[i], q[(i + 1).min(q.len() - 1)]);
            let w = along - i as f64;
            let near: ArmJoints = std::array::from_fn(|j| a[j] + (b[j] - a[j]) * w);
            // On a straight line, the pose on the line solved exactly (the line's postures,
            // checked for singularities and ranges every few mm, only pick the solution):
            // joints interpolated between those postures would bend the path at each.
            match ends {
                Some((config, from, to)) => {
                    let pose = DPose3::from_parts(
                        from.translation.lerp(to.translation, s),
                        from.rotation.slerp(to.rotation, s),
                    );
                    arm.inverse(&pose)
                        .ok()
                        .and_then(|solutions| {
                            solutions
                                .into_iter()
                                .filter(|x| x.config == config)
                                .map(|x| x.joints)
                                .min_by(|x, y| {
                                    joint_distance(x, &near).total_cmp(&joint_distance(y, &near))
                                })
                        })
                        .filter(|x| joint_distance(x, &near) < 0.1)
                        .unwrap_or(near)
                }
                None => near,
            }
        })
        .collect()
}

/// The combined plan of `hand_plan` and one arm candidate.
fn weave(
    hand_plan: &Plan,
    arm: &Arm,
    arm_task: &ArmTask,
    candidate: &ArmPickPlan,
    task: &Task,
) -> Result<Plan> {
    let rate = hand_plan.rate_hz;
    let period = 1.0 / rate;
    let segment = |name: &str| {
        candidate
            .segments
            .iter()
            .find(|s| s.name == name)
            .ok_or_else(|| task_error("arm", format!("the arm's plan has no `{name}` segment")))
    };
    let time = |s: &ArmSegment| timed(s, arm, rate, arm_task);
    let end_of = |kind: PhaseKind| hand_plan.span_of(kind).map(|s| s.1);
    let (Some(approach_end), Some(grasp_end)) =
        (end_of(PhaseKind::Approach), end_of(PhaseKind::Grasp))
    else {
        return Err(task_error(
            "arm",
            "the hand's plan has no approach or grasp".into(),
        ));
    };
    let back = hand_plan
        .span_of(PhaseKind::Return)
        .ok_or_else(|| task_error("arm", "the hand's plan has no return".into()))?;
    let released_at = back.0 + RELEASE_SHARE * (back.1 - back.0);
    let last = hand_plan.samples.len() - 1;
    let at_return = release_index(hand_plan);
    let lower = time(segment("lower")?);
    // The grip lets go before the fingers back off: a finger that slides off the ball while it
    // still presses rolls it away across the table (rapier showed 18 mm).
    let placed_posture = lower.last().copied().unwrap_or(arm_task.pick_place.home);
    let unload = vec![placed_posture; ((UNLOAD_S * rate).round() as usize).max(1)];
    let pauses = vec![
        (0, "arm to pre-grasp", time(segment("to_pregrasp")?), false),
        (
            sample_at_or_before(hand_plan, approach_end),
            "arm approach",
            time(segment("approach")?),
            false,
        ),
        (
            sample_at_or_before(hand_plan, grasp_end),
            "lift",
            time(segment("lift")?),
            true,
        ),
        (at_return, "carry", time(segment("carry")?), true),
        (at_return, "lower", lower, true),
        (at_return, "unload", unload, false),
        (
            sample_at_or_before(hand_plan, released_at),
            "retract",
            time(segment("retract")?),
            false,
        ),
        (last, "arm home", time(segment("home")?), false),
    ];
    let mut pauses: Vec<Pause> = pauses
        .into_iter()
        .map(|(after, name, arm, held)| Pause {
            after,
            name,
            arm,
            held,
            start_s: 0.0,
        })
        .collect();
    let home = arm_task.pick_place.home;
    // In order of the sample each follows, so each starts after all the pauses before it.
    let mut elapsed = 0.0;
    for pause in &mut pauses {
        pause.start_s = hand_plan.samples[pause.after].t + elapsed;
        elapsed += pause.arm.len() as f64 * period;
    }

    // The combined timeline: hand samples shifted by the pauses before them.
    let shift_before = |hand_index: usize| -> f64 {
        pauses
            .iter()
            .filter(|p| p.after < hand_index)
            .map(|p| p.arm.len() as f64 * period)
            .sum()
    };
    // The hand time `tau` on the combined timeline. A time at (or just after) the sample a pause
    // follows is that pause's start (`after`: its end), so that the hand's phases end where the
    // arm's begin.
    let map_time = |tau: f64, after: bool| -> f64 {
        let index = sample_at_or_before(hand_plan, tau);
        let paused = pauses.iter().any(|p| p.after == index);
        if paused {
            hand_plan.samples[index].t + shift_before(index + usize::from(after))
        } else {
            tau + shift_before(index + 1)
        }
    };

    let grasp_pose = arm.forward(&segment("approach")?.joints.last().copied().unwrap_or(home));
    let pick_object = grasp_pose
        * pose_from_row_major(
            &hand_plan.samples[sample_at_or_before(hand_plan, grasp_end)].object_pose,
        )
        .unwrap_or(DPose3::IDENTITY);
    let place_pose = arm.forward(&segment("lower")?.joints.last().copied().unwrap_or(home));
    let place_object = place_pose
        * pose_from_row_major(&hand_plan.samples[at_return].object_pose)
            .unwrap_or(DPose3::IDENTITY);

    let mut samples: Vec<Sample> = Vec::with_capacity(hand_plan.samples.len() * 3);
    let mut phases: Vec<Phase> = Vec::new();
    let mut arm_now = home;
    let mut held = false;
    let mut placed = false;
    let mut resting = Vec::new();
    let mut rest_start = Some(0.0);
    let grasping: Vec<bool> = hand_plan.contacts_m.iter().map(Option::is_some).collect();
    let resting_rows = |arm_q: &ArmJoints, placed: bool| {
        let palm = arm.forward(arm_q);
        let world = if placed { place_object } else { pick_object };
        pose_to_row_major(&(palm.inverse() * world))
    };
    for (i, hand_sample) in hand_plan.samples.iter().enumerate() {
        let t = hand_sample.t + shift_before(i);
        let mut sample = hand_sample.clone();
        sample.t = t;
        sample.arm_rad = Some(arm_now);
        if !held {
            sample.object_pose = resting_rows(&arm_now, placed);
        }
        samples.push(sample);
        for pause in pauses.iter().filter(|p| p.after == i) {
            let start = pause.start_s;
            if pause.held && !held {
                held = true;
                if let Some(s) = rest_start.take() {
                    resting.push([s, start]);
                }
            }
            for (k, q) in pause.arm.iter().enumerate() {
                let mut s = hand_sample.clone();
                s.t = start + (k + 1) as f64 * period;
                s.arm_rad = Some(*q);
                if !pause.held {
                    s.object_pose = resting_rows(q, placed);
                }
                samples.push(s);
            }
            let end = samples.last().map_or(start, |s| s.t);
            if pause.name == "lower" {
                held = false;
                placed = true;
                rest_start = Some(end);
            }
            phases.push(Phase {
                name: pause.name.to_string(),
                start_s: start,
                end_s: end,
                kind: if pause.name == "unload" {
                    PhaseKind::Return
                } else {
                    PhaseKind::Arm
                },
                // Unloading, the fingers still touch the object; the box holds it.
                holding: grasping
                    .iter()
                    .map(|&g| g && (pause.held || pause.name == "unload"))
                    .collect(),
                finger: None,
                note: arm_note(pause.name, candidate),
            });
            arm_now = pause.arm.last().copied().unwrap_or(arm_now);
        }
    }
    if let Some(s) = rest_start {
        resting.push([s, samples.last().map_or(s, |x| x.t)]);
    }

    // The hand's phases on the combined timeline, `return` split at the end of the release.
    for phase in &hand_plan.phases {
        let pieces: Vec<(String, f64, f64)> = if phase.kind == PhaseKind::Return {
            vec![
                ("release".into(), phase.start_s, released_at),
                (phase.name.clone(), released_at, phase.end_s),
            ]
        } else {
            vec![(phase.name.clone(), phase.start_s, phase.end_s)]
        };
        for (k, (name, a, b)) in pieces.into_iter().enumerate() {
            let mut p = phase.clone();
            // After the release the hand no longer holds the object: it rests on its box.
            if phase.kind == PhaseKind::Return && k == 1 {
                p.holding = vec![false; p.holding.len()];
            }
            p.name = name;
            p.start_s = map_time(a, true);
            p.end_s = map_time(b, false);
            phases.push(p);
        }
    }
    phases.sort_by(|a, b| a.start_s.total_cmp(&b.start_s));

    let mut plan = hand_plan.clone();
    plan.format = PLAN_FORMAT_ARM.to_string();
    plan.samples = samples;
    plan.contact_spans = hand_plan
        .contact_spans
        .iter()
        .map(|spans| {
            spans
                .iter()
                .map(|[a, b]| [map_time(*a, true), map_time(*b, false)])
                .collect()
        })
        .collect();
    plan.grip.keys = retimed_keys(hand_plan, &pauses, &map_time, period);
    plan.unsettled = hand_plan
        .unsettled
        .iter()
        .map(|u| {
            let mut u = u.clone();
            u.t = map_time(u.t, false);
            u
        })
        .collect();
    plan.summary = summaries(&phases, &plan.samples, &hand_plan.summary, arm);
    plan.phases = phases;
    plan.physics.world_from_palm = pose_to_row_major(&grasp_pose);
    plan.arm = Some(PlanArm {
        model: arm.to_model(),
        config: candidate.config.clone(),
        yaw_rad: candidate.yaw_rad,
        joint_margin_rad: candidate.joint_margin_rad,
        pick_m: arm_task.pick_place.pick_m.to_array(),
        place_m: arm_task.pick_place.place_m.to_array(),
        resting_s: resting,
        notes: Vec::new(),
    });
    plan.world = task.world_boxes.clone();
    plan.checks = None;
    Ok(plan)
}

fn arm_note(name: &str, candidate: &ArmPickPlan) -> String {
    let config = &candidate.config;
    match name {
        "arm to pre-grasp" => format!(
            "joint space from home to the palm above the grasp, facing down at yaw {:.0} deg, \
             configuration {config}",
            candidate.yaw_rad.to_degrees()
        ),
        "arm to home" | "arm home" => "joint space home".into(),
        "unload" => "the grip lets go of the object put down, the fingers keep their posture, \
                     before they back off"
            .into(),
        _ => format!("a straight line of the palm in configuration {config}"),
    }
}

/// The grip keys on the combined timeline, held constant through every pause.
fn retimed_keys(
    hand_plan: &Plan,
    pauses: &[Pause],
    map_time: &dyn Fn(f64, bool) -> f64,
    period: f64,
) -> Vec<GripKey> {
    let fingers = hand_plan.hand.fingers.len();
    let mut keys: Vec<GripKey> = hand_plan
        .grip
        .keys
        .iter()
        .map(|k| GripKey {
            t: map_time(k.t, false),
            weights: k.weights.clone(),
        })
        .collect();
    for pause in pauses {
        let tau = hand_plan.samples[pause.after].t;
        let weights = hand_plan.grip.weights_at(tau, fingers);
        let start = pause.start_s;
        let end = start + pause.arm.len() as f64 * period;
        keys.push(GripKey {
            t: start,
            weights: weights.clone(),
        });
        if pause.name == "unload" {
            // Let go over the unload: no grip from its end on.
            let zero = vec![0.0; weights.len()];
            keys.retain(|k| k.t <= start + 1e-9);
            keys.push(GripKey {
                t: end,
                weights: zero,
            });
            break;
        }
        keys.push(GripKey { t: end, weights });
    }
    keys.sort_by(|a, b| a.t.total_cmp(&b.t));
    keys
}

/// Per phase: the hand's figures for the hand's phases, the arm's for the arm's.
fn summaries(
    phases: &[Phase],
    samples: &[Sample],
    hand: &[PhaseSummary],
    arm: &Arm,
) -> Vec<PhaseSummary> {
    let ranges = arm.joint_ranges_rad();
    phases
        .iter()
        .map(|p| {
            if p.kind != PhaseKind::Arm && p.name != "unload" {
                if let Some(h) = hand.iter().find(|h| h.name == p.name) {
                    return PhaseSummary {
                        duration_s: p.end_s - p.start_s,
                        ..h.clone()
                    };
                }
            }
            let inside: Vec<&Sample> = samples
                .iter()
                .filter(|s| s.t >= p.start_s - 1e-9 && s.t <= p.end_s + 1e-9)
                .collect();
            let speed = inside
                .windows(2)
                .filter_map(|w| {
                    let (a, b) = (w[0].arm_rad?, w[1].arm_rad?);
                    let dt = w[1].t - w[0].t;
                    (dt > 0.0).then(|| (0..6).map(|j| (b[j] - a[j]).abs() / dt).fold(0.0, f64::max))
                })
                .fold(0.0, f64::max);
            let margin = inside
                .iter()
                .filter_map(|s| s.arm_rad)
                .flat_map(|q| (0..6).map(move |j| (q[j] - ranges[j].min).min(ranges[j].max - q[j])))
                .fold(f64::INFINITY, f64::min);
            PhaseSummary {
                name: p.name.clone(),
                duration_s: p.end_s - p.start_s,
                max_joint_speed_rad_s: speed,
                min_joint_margin_rad: if margin.is_finite() { margin } else { 0.0 },
            }
        })
        .collect()
}

#[cfg(test)]
mod tests;
