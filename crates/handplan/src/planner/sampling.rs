//! Sampling the four sub-processes at the control rate, finger by finger.

use glam::DVec3;
use glamx::DPose3;

use super::release::{self, along, Release};
use super::{phase_bounds, summarise};
use crate::error::{Error, Result};
use crate::finger::{Branch, FingerJoints, IkSolution};
use crate::grasp::{FingerTargets, GraspTargets};
use crate::hand::{pose_to_row_major, Hand};
use crate::motion::ContactModel;
use crate::plan::{FingerSample, Phase, PhaseSummary, Sample, RELEASE_SHARE};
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

/// Everything a finger's samples need that does not change along the plan.
struct FingerPath<'a> {
    hand: &'a Hand,
    index: usize,
    targets: &'a FingerTargets,
    /// The full operation.
    operated: DPose3,
    clearance: f64,
    contact: ContactModel,
    /// The ball at the grasp (palm frame).
    held_pose: DPose3,
    ball_radius_m: f64,
}

/// A finger walking the timeline: its path and what the samples so far left it with, so that
/// the timeline can be sampled a block of samples at a time (the memory of a long plan is its
/// samples, not its samples twice).
struct FingerCursor<'a> {
    path: FingerPath<'a>,
    initial: FingerJoints,
    /// The last posture solved (the reference of the next IK).
    previous: FingerJoints,
    /// How the finger leaves the ball, once decided (at the first sample of the release).
    release: Option<Release>,
    /// The released posture, once the back-off is done.
    released: Option<FingerJoints>,
    buffer: Vec<IkSolution>,
    /// Where the tip left `operate` and the ball's normal there: the release backs off along it.
    /// Rigidly carried contacts end at `T contact`; rolling ones wherever they rolled to.
    operated_tip: (DVec3, DVec3),
    /// The rolling finger, from the grasped state (`grasp`'s samples stop short of its end).
    rolled: RollState,
    /// The IK branch being tracked.
    branch: Branch,
}

fn phase_name(segment: Segment) -> &'static str {
    match segment {
        Segment::Approach => "approach",
        Segment::Grasp => "grasp",
        Segment::Operate => "operate",
        Segment::Release | Segment::Home => "return",
    }
}

impl<'a> FingerCursor<'a> {
    fn new(path: FingerPath<'a>) -> FingerCursor<'a> {
        let f = path.targets;
        let operated_tip = (
            path.operated * f.contact,
            path.operated.transform_vector(f.normal),
        );
        FingerCursor {
            initial: path.hand.fingers[path.index].finger.initial_joints(),
            previous: f.pregrasp_joints,
            release: None,
            released: None,
            buffer: Vec::with_capacity(4),
            operated_tip,
            rolled: RollState::new(f.contact_joints, path.held_pose),
            branch: f.branch,
            path,
        }
    }

    fn name(&self) -> &str {
        self.path.hand.fingers[self.path.index].finger.name()
    }

    /// Rolls on the ball to the pose `to`; the tip (palm frame).
    fn roll_to(&mut self, to: DPose3, t: f64) -> Result<DVec3> {
        let rolling = RollingFinger {
            hand: self.path.hand,
            index: self.path.index,
            ball_radius_m: self.path.ball_radius_m,
        };
        rolling
            .advance(&mut self.rolled, &to)
            .map_err(|e| Error::Infeasible {
                phase: "operate".into(),
                finger: self.name().into(),
                time_s: t,
                reason: match e {
                    Error::Infeasible { reason, .. } => reason,
                    Error::RollStopped { stop, .. } => format!("rolling on the ball: {stop}"),
                    other => format!("rolling on the ball: {other}"),
                },
            })
    }

    /// `operate`'s samples stop short of its end: the release starts with the rest of the roll.
    fn finish_operate(&mut self, t: f64) -> Result<()> {
        let to = self.path.operated * self.path.held_pose;
        if self.path.contact == ContactModel::Rolling && self.rolled.ball != to {
            let tip = self.roll_to(to, t)?;
            self.previous = self.rolled.joints;
            self.operated_tip = (tip, (tip - to.translation).normalize());
        }
        Ok(())
    }

    /// Exact IK on the finger's branch; where the path leaves that branch's piece (it can cross
    /// full extension into the neighbouring one) the nearest solution of any branch, and the
    /// speed check catches a jump.
    fn solve(&mut self, target: DVec3, segment: Segment, t: f64) -> Result<FingerSample> {
        let mounted = &self.path.hand.fingers[self.path.index];
        let finger = &mounted.finger;
        let in_base = mounted.palm_from_base.inverse_transform_point(target);
        let solution = match finger.inverse_on_branch(
            in_base,
            self.branch,
            Some(&self.previous),
            &mut self.buffer,
        ) {
            Ok(solution) => solution,
            Err(_) => {
                finger
                    .inverse_into(in_base, Some(&self.previous), &mut self.buffer)
                    .map_err(|e| Error::Infeasible {
                        phase: phase_name(segment).into(),
                        finger: finger.name().into(),
                        time_s: t,
                        reason: format!("the tip path leaves the workspace: {e}"),
                    })?;
                self.branch = self.buffer[0].branch;
                self.buffer[0]
            }
        };
        self.previous = solution.joints;
        Ok(FingerSample {
            joints_rad: solution.joints,
            tip_m: target.to_array(),
        })
    }

    /// How the finger leaves the ball (decided once, at the end of `operate`): backing off
    /// along the contact normal where the finger can reach that line on its branch, else
    /// escaping in joint space ([`release::escape`]).
    fn release(&mut self, t: f64) -> Result<Release> {
        if let Some(release) = &self.release {
            return Ok(release.clone());
        }
        self.finish_operate(t)?;
        let (tip, normal) = self.operated_tip;
        let end = tip + self.path.clearance * normal;
        let mounted = &self.path.hand.fingers[self.path.index];
        let finger = &mounted.finger;
        let reachable = [0.25, 0.5, 0.75, 1.0].iter().all(|&s| {
            let in_base = mounted
                .palm_from_base
                .inverse_transform_point(tip.lerp(end, s));
            finger
                .inverse_on_branch(in_base, self.branch, Some(&self.previous), &mut self.buffer)
                .is_ok()
        });
        let release = if reachable {
            Release::Line(tip, end)
        } else {
            let centre = mounted
                .palm_from_base
                .inverse_transform_point((self.path.operated * self.path.held_pose).translation);
            let path = release::escape(finger, &self.previous, centre, self.path.clearance)
                .map_err(|e| match e {
                    Error::Infeasible { reason, .. } => Error::Infeasible {
                        phase: "return".into(),
                        finger: finger.name().into(),
                        time_s: t,
                        reason,
                    },
                    other => other,
                })?;
            Release::Path(path)
        };
        self.release = Some(release.clone());
        Ok(release)
    }

    fn joint_sample(&self, joints: FingerJoints) -> FingerSample {
        FingerSample {
            joints_rad: joints,
            tip_m: self
                .path
                .hand
                .tip_in_palm(self.path.index, &joints)
                .to_array(),
        }
    }

    /// The finger's sample at time `t` of `segment`, path parameter `s`, with the object moved
    /// by `moved_from_held` from where it was held. Joint-space segments are interpolated, the
    /// Cartesian ones solved by exact IK on the finger's branch (the nearest solution to the
    /// previous sample), so that a branch change shows as a speed spike and fails the check.
    fn sample(
        &mut self,
        t: f64,
        segment: Segment,
        s: f64,
        moved_from_held: &DPose3,
    ) -> Result<FingerSample> {
        let f = self.path.targets;
        match segment {
            Segment::Approach => Ok(self.joint_sample(lerp4(&self.initial, &f.pregrasp_joints, s))),
            Segment::Grasp => self.solve(f.pregrasp.lerp(f.contact, s), segment, t),
            Segment::Operate if self.path.contact == ContactModel::Fixed => {
                self.solve(*moved_from_held * f.contact, segment, t)
            }
            Segment::Operate => {
                let to = *moved_from_held * self.path.held_pose;
                let tip = self.roll_to(to, t)?;
                self.previous = self.rolled.joints;
                self.operated_tip = (tip, (tip - to.translation).normalize());
                Ok(FingerSample {
                    joints_rad: self.rolled.joints,
                    tip_m: tip.to_array(),
                })
            }
            Segment::Release => match self.release(t)? {
                Release::Line(from, to) => self.solve(from.lerp(to, s), segment, t),
                Release::Path(path) => {
                    let joints = along(&path, s);
                    self.previous = joints;
                    Ok(self.joint_sample(joints))
                }
            },
            Segment::Home => {
                let from = match self.released {
                    Some(joints) => joints,
                    // The released posture: exact IK at the end of the back-off.
                    None => {
                        let joints = match self.release(t)? {
                            Release::Line(_, to) => self.solve(to, segment, t)?.joints_rad,
                            Release::Path(path) => path[path.len() - 1],
                        };
                        self.released = Some(joints);
                        joints
                    }
                };
                Ok(self.joint_sample(lerp4(&from, &self.initial, s)))
            }
        }
    }
}

/// A finger along the plan: walking it, or resting at its initial pose (a finger that does not
/// grasp).
enum FingerTrack<'a> {
    Moving(Box<FingerCursor<'a>>),
    Resting(FingerSample),
}

impl FingerTrack<'_> {
    /// The samples of one block of the timeline, or the first failure.
    fn block(
        &mut self,
        times: &[(f64, Segment, f64)],
        moved: &[DPose3],
    ) -> Result<Vec<FingerSample>> {
        match self {
            FingerTrack::Resting(rest) => Ok(vec![*rest; times.len()]),
            FingerTrack::Moving(cursor) => times
                .iter()
                .zip(moved)
                .map(|(&(t, segment, s), moved)| cursor.sample(t, segment, s, moved))
                .collect(),
        }
    }
}

/// How many samples are made at a time: the fingers' samples of one block wait for their
/// assembly into [`Sample`]s, so that a long plan is held once, not twice.
const BLOCK_SAMPLES: usize = 1 << 16;

pub(crate) type Sampled = (Vec<Sample>, Vec<Phase>, Vec<PhaseSummary>);

pub(crate) fn sample_plan(task: &Task, hand: &Hand, targets: &GraspTargets) -> Result<Sampled> {
    let phases = phase_bounds(task);
    let times = timeline(&phases, task.timing.rate_hz);
    let held_pose = DPose3::from_translation(task.object.center());
    let operation = task.operation;
    let operated = operation.transform();
    let moved_at = |segment: Segment, s: f64| match segment {
        Segment::Approach | Segment::Grasp => DPose3::IDENTITY,
        Segment::Operate => operation.transform_at(s),
        Segment::Release | Segment::Home => operated,
    };
    let ball_radius_m = match task.object {
        crate::object::Object::Sphere { radius_m, .. } => radius_m,
    };
    let mut tracks: Vec<FingerTrack> = (0..hand.fingers.len())
        .map(|i| match &targets.fingers[i] {
            None => {
                let rest = hand.fingers[i].finger.initial_joints();
                FingerTrack::Resting(FingerSample {
                    joints_rad: rest,
                    tip_m: hand.tip_in_palm(i, &rest).to_array(),
                })
            }
            Some(f) => FingerTrack::Moving(Box::new(FingerCursor::new(FingerPath {
                hand,
                index: i,
                targets: f,
                operated,
                clearance: task.grasp.pregrasp_clearance_m,
                contact: task.contact,
                held_pose,
                ball_radius_m,
            }))),
        })
        .collect();
    // The object rests before `operate` and after it: two poses, computed once.
    let held_rows = pose_to_row_major(&held_pose);
    let operated_rows = pose_to_row_major(&(operated * held_pose));
    let split = tracks.len() / 2;
    let mut samples = Vec::with_capacity(times.len());
    for block in times.chunks(BLOCK_SAMPLES) {
        let moved: Vec<DPose3> = block.iter().map(|&(_, g, s)| moved_at(g, s)).collect();
        // Fingers are independent: half of them on a second thread.
        let (first, second) = tracks.split_at_mut(split);
        let columns: Vec<Result<Vec<FingerSample>>> = std::thread::scope(|scope| {
            let helper = scope.spawn(|| {
                second
                    .iter_mut()
                    .map(|track| track.block(block, &moved))
                    .collect::<Vec<_>>()
            });
            let mut columns: Vec<_> = first
                .iter_mut()
                .map(|track| track.block(block, &moved))
                .collect();
            // A panic in the helper thread is a bug; re-raise it here.
            columns.extend(
                helper
                    .join()
                    .unwrap_or_else(|e| std::panic::resume_unwind(e)),
            );
            columns
        });
        // Every earlier block succeeded: the earliest failure of this one is the plan's.
        let mut earliest: Option<Error> = None;
        let mut ok_columns = Vec::with_capacity(columns.len());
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
        samples.extend(block.iter().zip(&moved).enumerate().map(
            |(k, (&(t, segment, _), moved))| Sample {
                t,
                fingers: ok_columns.iter().map(|c| c[k]).collect(),
                object_pose: match segment {
                    Segment::Approach | Segment::Grasp => held_rows,
                    Segment::Operate => pose_to_row_major(&(*moved * held_pose)),
                    Segment::Release | Segment::Home => operated_rows,
                },
            },
        ));
    }
    let summary = summarise(task, hand, &samples, &phases)?;
    Ok((samples, phases, summary))
}
