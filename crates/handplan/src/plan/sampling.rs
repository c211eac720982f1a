//! Sampling the four sub-processes at the control rate, finger by finger.

use glam::DVec3;
use glamx::DPose3;

use super::{phase_bounds, summarise, FingerSample, Phase, PhaseSummary, Sample, RELEASE_SHARE};
use crate::error::{Error, Result};
use crate::finger::FingerJoints;
use crate::grasp::{FingerTargets, GraspTargets};
use crate::hand::{pose_to_row_major, Hand};
use crate::motion::ContactModel;
use crate::rolling::{RollState, RollingFinger};
use crate::task::Task;
use crate::trajectory::{lerp4, quintic, sample_times};

/// What a sample time belongs to, and how far along its segment it is.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Segment {
    /// Joint space, initial -> pre-grasp.
    Approach,
    /// Straight tip lines, pre-grasp -> contact.
    Grasp,
    /// Contacts carried by the object's motion.
    Operate,
    /// Backing off along the moved contact normals.
    Release,
    /// Joint space, released -> initial.
    Home,
}

/// Sample times with their segment and path parameter `s` (quintic in the segment's time).
fn timeline(phases: &[Phase], rate: f64) -> Vec<(f64, Segment, f64)> {
    let back = &phases[3];
    let release_end = back.start_s + RELEASE_SHARE * (back.end_s - back.start_s);
    let segments = [
        (Segment::Approach, phases[0].start_s, phases[0].end_s, false),
        (Segment::Grasp, phases[1].start_s, phases[1].end_s, false),
        (Segment::Operate, phases[2].start_s, phases[2].end_s, false),
        (Segment::Release, back.start_s, release_end, false),
        (Segment::Home, release_end, back.end_s, true),
    ];
    let mut times = Vec::new();
    for (segment, start, end, last) in segments {
        for t in sample_times(start, end, rate, last) {
            times.push((t, segment, quintic((t - start) / (end - start))));
        }
    }
    times
}

/// Everything a finger's column needs.
struct FingerPath<'a> {
    hand: &'a Hand,
    index: usize,
    targets: &'a FingerTargets,
    /// The object's motion at each sample of the timeline (identity before `operate`).
    moved_from_held: &'a [DPose3],
    /// The full operation.
    operated: DPose3,
    clearance: f64,
    contact: ContactModel,
    /// The ball at the grasp (palm frame).
    held_pose: DPose3,
    ball_radius_m: f64,
}

impl FingerPath<'_> {
    /// The finger's samples along the whole timeline: joint-space segments interpolated, the
    /// Cartesian ones by exact IK on the finger's branch (the nearest solution to the previous
    /// sample), so that a branch change would show as a speed spike and fail the check.
    fn column(&self, times: &[(f64, Segment, f64)]) -> Result<Vec<FingerSample>> {
        let mounted = &self.hand.fingers[self.index];
        let finger = &mounted.finger;
        let f = self.targets;
        let initial = finger.initial_joints();
        let mut previous = f.pregrasp_joints;
        let mut released: Option<FingerJoints> = None;
        let mut buffer = Vec::with_capacity(4);
        let mut out = Vec::with_capacity(times.len());
        let phase_name = |segment: Segment| match segment {
            Segment::Approach => "approach",
            Segment::Grasp => "grasp",
            Segment::Operate => "operate",
            Segment::Release | Segment::Home => "return",
        };
        // Where the tip left `operate` and the ball's normal there: the release backs off along
        // it. Rigidly carried contacts end at `T contact`; rolling ones wherever they rolled to.
        let mut operated_tip = (
            self.operated * f.contact,
            self.operated.transform_vector(f.normal),
        );
        let rolling = RollingFinger {
            hand: self.hand,
            index: self.index,
            ball_radius_m: self.ball_radius_m,
        };
        // The rolling finger, from the grasped state (`grasp`'s samples stop short of its end).
        let mut rolled = RollState::new(f.contact_joints, self.held_pose);
        let roll_to = |state: &mut RollState, to: DPose3, t: f64| -> Result<DVec3> {
            rolling.advance(state, &to).map_err(|e| Error::Infeasible {
                phase: "operate".into(),
                finger: finger.name().into(),
                time_s: t,
                reason: match e {
                    Error::Infeasible { reason, .. } => reason,
                    other => format!("rolling on the ball: {other}"),
                },
            })
        };
        // `operate`'s samples stop short of its end: the release starts with the rest of the roll.
        let finish_operate = |state: &mut RollState,
                              previous: &mut FingerJoints,
                              operated_tip: &mut (DVec3, DVec3),
                              t: f64|
         -> Result<()> {
            let to = self.operated * self.held_pose;
            if self.contact == ContactModel::Rolling && state.ball != to {
                let tip = roll_to(state, to, t)?;
                *previous = state.joints;
                *operated_tip = (tip, (tip - to.translation).normalize());
            }
            Ok(())
        };
        let mut branch = f.branch;
        let mut solve = |target: DVec3, segment: Segment, t: f64, previous: &mut FingerJoints| {
            let in_base = mounted.palm_from_base.inverse_transform_point(target);
            // Exact IK on the finger's branch; where the path leaves that branch's piece (it can
            // cross full extension into the neighbouring one) the nearest solution of any branch,
            // and the speed check catches a jump.
            let solution =
                match finger.inverse_on_branch(in_base, branch, Some(previous), &mut buffer) {
                    Ok(solution) => solution,
                    Err(_) => {
                        finger
                            .inverse_into(in_base, Some(previous), &mut buffer)
                            .map_err(|e| Error::Infeasible {
                                phase: phase_name(segment).into(),
                                finger: finger.name().into(),
                                time_s: t,
                                reason: format!("the tip path leaves the workspace: {e}"),
                            })?;
                        branch = buffer[0].branch;
                        buffer[0]
                    }
                };
            *previous = solution.joints;
            Ok::<_, Error>(FingerSample {
                joints_rad: solution.joints,
                tip_m: target.to_array(),
            })
        };
        let joint_sample = |joints: FingerJoints| FingerSample {
            joints_rad: joints,
            tip_m: self.hand.tip_in_palm(self.index, &joints).to_array(),
        };
        for (k, &(t, segment, s)) in times.iter().enumerate() {
            out.push(match segment {
                Segment::Approach => joint_sample(lerp4(&initial, &f.pregrasp_joints, s)),
                Segment::Grasp => solve(f.pregrasp.lerp(f.contact, s), segment, t, &mut previous)?,
                Segment::Operate if self.contact == ContactModel::Fixed => solve(
                    self.moved_from_held[k] * f.contact,
                    segment,
                    t,
                    &mut previous,
                )?,
                Segment::Operate => {
                    let to = self.moved_from_held[k] * self.held_pose;
                    let tip = roll_to(&mut rolled, to, t)?;
                    previous = rolled.joints;
                    operated_tip = (tip, (tip - to.translation).normalize());
                    FingerSample {
                        joints_rad: rolled.joints,
                        tip_m: tip.to_array(),
                    }
                }
                Segment::Release => {
                    finish_operate(&mut rolled, &mut previous, &mut operated_tip, t)?;
                    let (tip, normal) = operated_tip;
                    solve(tip + s * self.clearance * normal, segment, t, &mut previous)?
                }
                Segment::Home => {
                    let from = match released {
                        Some(joints) => joints,
                        // The released posture: exact IK at the end of the back-off.
                        None => {
                            finish_operate(&mut rolled, &mut previous, &mut operated_tip, t)?;
                            let (tip, normal) = operated_tip;
                            let target = tip + self.clearance * normal;
                            let joints = solve(target, segment, t, &mut previous)?.joints_rad;
                            released = Some(joints);
                            joints
                        }
                    };
                    joint_sample(lerp4(&from, &initial, s))
                }
            });
        }
        Ok(out)
    }
}

pub(super) type Sampled = (Vec<Sample>, Vec<Phase>, Vec<PhaseSummary>);

pub(super) fn sample_plan(task: &Task, hand: &Hand, targets: &GraspTargets) -> Result<Sampled> {
    let phases = phase_bounds(task);
    let times = timeline(&phases, task.timing.rate_hz);
    let held_pose = DPose3::from_translation(task.object.center());
    let operation = task.operation;
    let operated = operation.transform();
    let moved_from_held: Vec<DPose3> = times
        .iter()
        .map(|&(_, segment, s)| match segment {
            Segment::Approach | Segment::Grasp => DPose3::IDENTITY,
            Segment::Operate => operation.transform_at(s),
            Segment::Release | Segment::Home => operated,
        })
        .collect();

    // Fingers are independent: half of them on a second thread.
    let column = |i: usize| -> Result<Vec<FingerSample>> {
        match &targets.fingers[i] {
            None => {
                let rest = hand.fingers[i].finger.initial_joints();
                let sample = FingerSample {
                    joints_rad: rest,
                    tip_m: hand.tip_in_palm(i, &rest).to_array(),
                };
                Ok(vec![sample; times.len()])
            }
            Some(f) => FingerPath {
                hand,
                index: i,
                targets: f,
                moved_from_held: &moved_from_held,
                operated,
                clearance: task.grasp.pregrasp_clearance_m,
                contact: task.contact,
                held_pose,
                ball_radius_m: match task.object {
                    crate::object::Object::Sphere { radius_m, .. } => radius_m,
                },
            }
            .column(&times),
        }
    };
    let count = hand.fingers.len();
    let split = count / 2;
    let columns: Vec<Result<Vec<FingerSample>>> = std::thread::scope(|scope| {
        let second = scope.spawn(|| (split..count).map(column).collect::<Vec<_>>());
        let mut first: Vec<_> = (0..split).map(column).collect();
        // A panic in the helper thread is a bug; re-raise it here.
        first.extend(
            second
                .join()
                .unwrap_or_else(|e| std::panic::resume_unwind(e)),
        );
        first
    });
    // The earliest failure is the one to report.
    let mut earliest: Option<Error> = None;
    let mut ok_columns = Vec::with_capacity(count);
    for c in columns {
        match c {
            Ok(c) => ok_columns.push(c),
            Err(e) => {
                let time = |e: &Error| match e {
                    Error::Infeasible { time_s, .. } => *time_s,
                    _ => f64::INFINITY,
                };
                if earliest.as_ref().is_none_or(|best| time(&e) < time(best)) {
                    earliest = Some(e);
                }
            }
        }
    }
    if let Some(e) = earliest {
        return Err(e);
    }
    // The object rests before `operate` and after it: two poses, computed once.
    let held_rows = pose_to_row_major(&held_pose);
    let operated_rows = pose_to_row_major(&(operated * held_pose));
    let assemble = || -> Vec<Sample> {
        times
            .iter()
            .enumerate()
            .map(|(k, &(t, segment, _))| Sample {
                t,
                fingers: ok_columns.iter().map(|c| c[k]).collect(),
                object_pose: match segment {
                    Segment::Approach | Segment::Grasp => held_rows,
                    Segment::Operate => pose_to_row_major(&(moved_from_held[k] * held_pose)),
                    Segment::Release | Segment::Home => operated_rows,
                },
            })
            .collect()
    };
    let sample_times: Vec<f64> = times.iter().map(|&(t, _, _)| t).collect();
    // The samples are assembled while the speeds and margins are checked.
    let summary = summarise(task, hand, &sample_times, &ok_columns, &phases);
    let samples = assemble();
    Ok((samples, phases, summary?))
}
