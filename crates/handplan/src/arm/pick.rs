//! The arm's part of a pick-and-place (issue 14): where the hand's palm must be to hold the object
//! where its grasp was planned, and the arm's motion from home to the pick, over to the place and
//! back.
//!
//! The palm faces down (its normal, the side the fingers extend to, along the world's -z), so the
//! object at `object_in_palm` (palm frame, the task's object centre) sits at the pick point when
//! the palm is at `pick - R_palm object_in_palm`; the palm's turn about the vertical (its yaw) is
//! free, and so is the arm's IK configuration. The motion: joint space from home to the
//! pre-grasp pose (the palm `approach_m` above the grasp pose); a straight Cartesian line down to
//! the grasp pose (the hand closes there); up `lift_m`; a straight line over to above the place
//! point; down to the place pose (the hand opens there); up `lift_m`; joint space home. Every
//! Cartesian line keeps its IK configuration and the singularity margins of [`LineLimits`]; the
//! planner takes the yaw and configuration that carry all of it with the largest joint margin,
//! and says which and why.

use glam::{DQuat, DVec3};
use glamx::DPose3;
use serde::Serialize;

use super::path::LineLimits;
use super::{joint_distance, Arm, ArmConfig, ArmJoints};
use crate::error::{Error, Result};

/// Where the object is picked and placed (world frame), and how the arm moves to and from it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PickPlace {
    /// The object's centre where it is picked up (m).
    pub pick_m: DVec3,
    /// The object's centre where it is put down (m).
    pub place_m: DVec3,
    /// How far above the grasp pose (m) the palm starts its straight approach, and ends its
    /// retreat.
    pub approach_m: f64,
    /// How far (m) the object is lifted before it is carried, and the palm raised after it is
    /// put down.
    pub lift_m: f64,
    /// The arm's posture before and after.
    pub home: ArmJoints,
    /// How many palm yaws (evenly over a turn) are tried.
    pub yaws: usize,
    /// How the object is carried from above the pick to above the place.
    pub carry: Carry,
}

/// How the arm carries the object from above the pick to above the place.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Carry {
    /// The palm along a straight line, its orientation kept (the default).
    #[default]
    Line,
    /// The joints interpolated from the lifted posture to the one over the place in the same
    /// configuration: shorter in time for long carries; the palm's path is then a curve (the
    /// check follows it like any other motion).
    Joints,
}

/// One part of the arm's motion.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ArmSegment {
    /// `to_pregrasp`, `approach`, `lift`, `carry`, `lower`, `retract`, `home`.
    pub name: &'static str,
    /// Whether the tool moves on a straight line (else the joints are interpolated).
    pub cartesian: bool,
    /// The arm's joints along it (rad), from its first posture to its last.
    pub joints: Vec<ArmJoints>,
}

/// The arm's pick-and-place.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ArmPickPlan {
    /// The IK configuration kept through every straight line.
    pub config: String,
    /// The palm's turn about the vertical (rad).
    pub yaw_rad: f64,
    /// The smallest distance (rad) of any joint from its range's ends along the motion.
    pub joint_margin_rad: f64,
    /// Why this configuration and yaw, and what the others ran into.
    pub notes: Vec<String>,
    /// The motion, in order.
    pub segments: Vec<ArmSegment>,
}

/// The palm's pose that holds the object, centred at `object_in_palm` in the palm frame, with
/// its centre at `centre` (world), the palm facing down and turned by `yaw` about the vertical.
pub fn palm_over(centre: DVec3, object_in_palm: DVec3, yaw: f64) -> DPose3 {
    // Rz(yaw) Rx(pi): the palm normal (z) down, its x turned by the yaw.
    let rotation = DQuat::from_rotation_z(yaw) * DQuat::from_rotation_x(std::f64::consts::PI);
    DPose3::from_parts(centre - rotation * object_in_palm, rotation)
}

/// Plans the arm's part of `task`. `arm`'s tool must be the palm (its `flange_from_tool`, as
/// [`super::bh4_on_puma560`]); `object_in_palm` is where the hand's grasp holds the object (the
/// task's object centre).
///
/// Errors: [`Error::PoseOutOfReach`] when no yaw puts the palm over the pick or the place point
/// within the arm's reach and ranges, and [`Error::ArmPathBlocked`] (with what stopped the last
/// yaw and configuration tried) when none carries the whole motion.
pub fn plan_pick_place(
    arm: &Arm,
    object_in_palm: DVec3,
    task: &PickPlace,
    limits: &LineLimits,
) -> Result<ArmPickPlan> {
    let mut options = pick_place_options(arm, [object_in_palm; 2], task, limits)?;
    Ok(options.swap_remove(0))
}

/// Every yaw and configuration that carries the whole pick-and-place, the largest joint margin
/// first (never empty: else the error of [`plan_pick_place`]); the first one's notes say why it
/// was preferred and what blocked the others. `objects_in_palm` is where the hand holds the
/// object's centre (palm frame) when it is picked up and when it is put down (the hand may have
/// moved it in between).
pub fn pick_place_options(
    arm: &Arm,
    objects_in_palm: [DVec3; 2],
    task: &PickPlace,
    limits: &LineLimits,
) -> Result<Vec<ArmPickPlan>> {
    for (what, v) in [("pick_m", task.pick_m), ("place_m", task.place_m)] {
        crate::error::ensure_finite(what, &v.to_array())?;
    }
    for v in objects_in_palm {
        crate::error::ensure_finite("object_in_palm", &v.to_array())?;
    }
    let [object_in_palm, placed_in_palm] = objects_in_palm;
    crate::error::ensure_finite("home", &task.home)?;
    let up = DVec3::Z;
    let mut found: Vec<ArmPickPlan> = Vec::new();
    let mut notes = Vec::new();
    let mut reached_pick = false;
    let mut reached_place = false;
    let mut last_block: Option<Error> = None;
    for k in 0..task.yaws.max(1) {
        let yaw =
            -std::f64::consts::PI + std::f64::consts::TAU * k as f64 / task.yaws.max(1) as f64;
        let grasp = palm_over(task.pick_m, object_in_palm, yaw);
        let place = palm_over(task.place_m, placed_in_palm, yaw);
        let shifted =
            |pose: DPose3, by: DVec3| DPose3::from_parts(pose.translation + by, pose.rotation);
        let pregrasp = shifted(grasp, up * task.approach_m);
        let lifted = shifted(grasp, up * task.lift_m);
        let over_place = shifted(place, up * task.lift_m);
        let retreat = shifted(place, up * task.approach_m);
        let Ok(at_pregrasp) = arm.inverse(&pregrasp) else {
            continue;
        };
        reached_pick |= arm.inverse(&grasp).is_ok();
        reached_place |= arm.inverse(&place).is_ok();
        for start in at_pregrasp.iter().filter(|s| s.within_ranges) {
            let config = start.config;
            let attempt = (|| -> Result<Vec<ArmSegment>> {
                let line = |from: &ArmJoints, to: &DPose3, name: &'static str| {
                    arm.cartesian_line(from, to, limits)
                        .map(|l| ArmSegment {
                            name,
                            cartesian: true,
                            joints: l.joints,
                        })
                        .map_err(|e| match e {
                            Error::ArmPathBlocked {
                                arm,
                                fraction,
                                reason,
                            } => Error::ArmPathBlocked {
                                arm,
                                fraction,
                                reason: format!("{name}: {reason}"),
                            },
                            other => other,
                        })
                };
                let last = |s: &ArmSegment| *s.joints.last().unwrap_or(&start.joints);
                let approach = line(&start.joints, &grasp, "approach")?;
                let lift = line(&last(&approach), &lifted, "lift")?;
                let carry = match task.carry {
                    Carry::Line => line(&last(&lift), &over_place, "carry")?,
                    Carry::Joints => {
                        let from = last(&lift);
                        let to = arm
                            .inverse(&over_place)?
                            .into_iter()
                            .filter(|s| s.config == config && s.within_ranges)
                            .map(|s| s.joints)
                            .min_by(|a, b| {
                                joint_distance(a, &from).total_cmp(&joint_distance(b, &from))
                            })
                            .ok_or_else(|| Error::ArmPathBlocked {
                                arm: arm.name().to_string(),
                                fraction: 1.0,
                                reason: format!(
                                    "carry: configuration {} does not reach over the place point \
                                     within the joint ranges",
                                    config.code()
                                ),
                            })?;
                        ArmSegment {
                            name: "carry",
                            cartesian: false,
                            joints: vec![from, to],
                        }
                    }
                };
                let lower = line(&last(&carry), &place, "lower")?;
                let retract = line(&last(&lower), &retreat, "retract")?;
                let to_pregrasp = ArmSegment {
                    name: "to_pregrasp",
                    cartesian: false,
                    joints: vec![task.home, start.joints],
                };
                let home = ArmSegment {
                    name: "home",
                    cartesian: false,
                    joints: vec![last(&retract), task.home],
                };
                Ok(vec![
                    to_pregrasp,
                    approach,
                    lift,
                    carry,
                    lower,
                    retract,
                    home,
                ])
            })();
            match attempt {
                Ok(segments) => {
                    let margin = segments
                        .iter()
                        .flat_map(|s| s.joints.iter())
                        .map(|q| joint_margin(arm, q))
                        .fold(f64::INFINITY, f64::min);
                    found.push(ArmPickPlan {
                        config: config.code(),
                        yaw_rad: yaw,
                        joint_margin_rad: margin,
                        notes: Vec::new(),
                        segments,
                    });
                }
                Err(e) => {
                    notes.push(format!(
                        "yaw {:.0} deg, configuration {}: {e}",
                        yaw.to_degrees(),
                        config.code()
                    ));
                    last_block = Some(e);
                }
            }
        }
    }
    // The largest margin first; among equals, the earlier yaw (a stable order).
    found.sort_by(|a, b| b.joint_margin_rad.total_cmp(&a.joint_margin_rad));
    match found.first_mut() {
        Some(plan) => {
            plan.notes.insert(
                0,
                format!(
                    "configuration {} at yaw {:.0} deg: the largest joint margin ({:.3} rad) of \
                     those that carry the whole motion; {} other choices were blocked",
                    plan.config,
                    plan.yaw_rad.to_degrees(),
                    plan.joint_margin_rad,
                    notes.len()
                ),
            );
            plan.notes.extend(notes);
            Ok(found)
        }
        None if !reached_pick || !reached_place => {
            let (what, at) = if !reached_pick {
                ("pick", task.pick_m)
            } else {
                ("place", task.place_m)
            };
            Err(Error::PoseOutOfReach {
                arm: arm.name().to_string(),
                position: at.to_array(),
                reason: format!(
                    "no palm yaw of {} puts the palm over the {what} point within the arm's reach \
                     and joint ranges; move the {what} point nearer the arm",
                    task.yaws.max(1)
                ),
            })
        }
        None => Err(last_block.unwrap_or_else(|| Error::ArmPathBlocked {
            arm: arm.name().to_string(),
            fraction: 0.0,
            reason: "no configuration reaches the pre-grasp pose within the joint ranges".into(),
        })),
    }
}

fn joint_margin(arm: &Arm, q: &ArmJoints) -> f64 {
    arm.joint_ranges_rad()
        .iter()
        .zip(q)
        .map(|(r, &x)| (x - r.min).min(r.max - x))
        .fold(f64::INFINITY, f64::min)
}

/// The configuration a plan keeps, parsed back (for tests and reports).
pub fn config_of_plan(arm: &Arm, plan: &ArmPickPlan) -> Result<ArmConfig> {
    let q = plan
        .segments
        .iter()
        .find(|s| s.cartesian)
        .and_then(|s| s.joints.first())
        .ok_or_else(|| Error::ArmPathBlocked {
            arm: arm.name().to_string(),
            fraction: 0.0,
            reason: "the plan has no straight line".into(),
        })?;
    arm.config_of(q)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::arm::bh4_on_puma560;
    use std::f64::consts::{FRAC_PI_4, PI};

    fn puma_with_hand() -> Arm {
        Arm::puma560().with_mounts(DPose3::IDENTITY, bh4_on_puma560())
    }

    fn task() -> PickPlace {
        PickPlace {
            pick_m: DVec3::new(0.45, -0.25, 0.1),
            place_m: DVec3::new(0.45, 0.2, 0.1),
            approach_m: 0.08,
            lift_m: 0.1,
            home: [0.0, FRAC_PI_4, -PI, 0.0, FRAC_PI_4, 0.0],
            yaws: 24,
            carry: Carry::Line,
        }
    }

    /// The demo ball 115 mm over the palm: the palm is put over the pick point facing down, every
    /// straight line keeps the tool on it, and the grasp, lift and place poses hold the object
    /// where they should.
    #[test]
    fn a_pick_and_place_is_planned_over_the_table() {
        let arm = puma_with_hand();
        let object = DVec3::new(0.0, 0.0, 0.115);
        let t = task();
        let plan = plan_pick_place(&arm, object, &t, &LineLimits::default()).unwrap();
        let names: Vec<&str> = plan.segments.iter().map(|s| s.name).collect();
        assert_eq!(
            names,
            [
                "to_pregrasp",
                "approach",
                "lift",
                "carry",
                "lower",
                "retract",
                "home"
            ]
        );
        assert!(plan.joint_margin_rad > 0.0, "{plan:?}");
        assert!(plan.notes[0].contains(&plan.config), "{:?}", plan.notes);
        let held_at = |q: &ArmJoints| {
            let palm = arm.forward(q);
            (palm.transform_point(object), palm.rotation * DVec3::Z)
        };
        let end = |name: &str| {
            *plan
                .segments
                .iter()
                .find(|s| s.name == name)
                .unwrap()
                .joints
                .last()
                .unwrap()
        };
        let (at_grasp, normal) = held_at(&end("approach"));
        assert!((at_grasp - t.pick_m).length() < 1e-9, "{at_grasp}");
        assert!(
            (normal - (-DVec3::Z)).length() < 1e-9,
            "the palm faces down: {normal}"
        );
        let (at_place, _) = held_at(&end("lower"));
        assert!((at_place - t.place_m).length() < 1e-9, "{at_place}");
        let (lifted, _) = held_at(&end("lift"));
        assert!((lifted - (t.pick_m + DVec3::Z * t.lift_m)).length() < 1e-9);
        // The straight lines are straight: every posture of the carry holds the object on the
        // segment from above the pick to above the place.
        let carry = plan.segments.iter().find(|s| s.name == "carry").unwrap();
        let (a, b) = (
            t.pick_m + DVec3::Z * t.lift_m,
            t.place_m + DVec3::Z * t.lift_m,
        );
        for q in &carry.joints {
            let (p, _) = held_at(q);
            let s = ((p - a).dot(b - a) / (b - a).length_squared()).clamp(0.0, 1.0);
            assert!((p - a.lerp(b, s)).length() < 1e-9, "{p}");
        }
        // One configuration throughout.
        let config = config_of_plan(&arm, &plan).unwrap();
        for s in plan.segments.iter().filter(|s| s.cartesian) {
            for q in &s.joints {
                assert_eq!(arm.config_of(q).unwrap(), config);
            }
        }
    }

    /// A place point out of the arm's reach is refused naming it; a carry line across the waist
    /// axis (the shoulder singularity) is refused in every yaw and configuration, saying where.
    #[test]
    fn unreachable_places_and_singular_carries_are_refused_with_the_reason() {
        let arm = puma_with_hand();
        let object = DVec3::new(0.0, 0.0, 0.115);
        let far = PickPlace {
            place_m: DVec3::new(2.0, 0.0, 0.1),
            ..task()
        };
        match plan_pick_place(&arm, object, &far, &LineLimits::default()) {
            Err(Error::PoseOutOfReach { reason, .. }) => {
                assert!(reason.contains("place"), "{reason}")
            }
            other => panic!("expected out of reach, got {other:?}"),
        }
        // Over the waist axis: the wrist centre (straight above the object, the palm facing
        // down) would pass over the base, where the shoulder is singular.
        let across = PickPlace {
            pick_m: DVec3::new(0.2, 0.2, 0.0),
            place_m: DVec3::new(-0.2, -0.2, 0.0),
            ..task()
        };
        match plan_pick_place(&arm, object, &across, &LineLimits::default()) {
            Err(Error::ArmPathBlocked {
                reason, fraction, ..
            }) => {
                assert!(
                    reason.contains("carry") && reason.contains("shoulder singularity"),
                    "{reason}"
                );
                assert!(fraction > 0.0 && fraction < 0.5, "{fraction}");
            }
            other => panic!("expected the carry to be refused, got {other:?}"),
        }
        let nan = PickPlace {
            pick_m: DVec3::new(f64::NAN, 0.0, 0.1),
            ..task()
        };
        assert!(plan_pick_place(&arm, object, &nan, &LineLimits::default()).is_err());
    }
}
