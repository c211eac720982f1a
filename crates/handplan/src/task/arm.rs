//! The task's arm and world (issue 14): `[arm]` puts the hand on an arm that picks the object up
//! from where it rests, lets the hand operate it and puts it down elsewhere; `[[world.boxes]]`
//! are the table and the obstacles.

use glam::{DQuat, DVec3, EulerRot};
use glamx::DPose3;
use serde::Deserialize;
use toml::Spanned;

use super::Context;
use crate::arm::pick::{Carry, PickPlace};
use crate::error::{num, Result};
use crate::toml_path::{Exact, Triple};
use crate::world::WorldBox;

/// Where the arm comes from.
#[derive(Debug, Clone, PartialEq)]
pub enum ArmSource {
    /// An arm built into handplan (`puma560`).
    Builtin(String),
    /// An arm file (`handplan.arm/1`), relative to the task file's folder unless absolute.
    File(String),
}

/// The task's `[arm]` section, validated.
#[derive(Debug, Clone, PartialEq)]
pub struct ArmTask {
    /// The arm.
    pub source: ArmSource,
    /// Where the palm sits on the flange; `None`: the arm file's tool, or the built-in pairing's
    /// mount ([`crate::arm::bh4_on_puma560`]) when the file has none.
    pub flange_from_palm: Option<DPose3>,
    /// Pick, place, approach and lift, home, the yaws tried.
    pub pick_place: PickPlace,
    /// The fastest an arm joint moves in joint space (rad/s).
    pub joint_speed_rad_s: f64,
    /// The fastest the palm moves along a straight line (m/s).
    pub line_speed_m_s: f64,
    /// The largest acceleration of an arm joint (rad/s^2).
    pub joint_acceleration_rad_s2: f64,
}

/// The PUMA560's home in the demo: the upper arm and the forearm folded up, the wrist bent so
/// that the palm faces forward and down.
pub const DEFAULT_HOME_DEG: [f64; 6] = [0.0, 45.0, -180.0, 0.0, 45.0, 0.0];

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct ArmFile {
    model: Option<Spanned<String>>,
    palm_xyz_m: Option<Spanned<Triple>>,
    palm_rpy_deg: Option<Spanned<Triple>>,
    pick_m: Spanned<Triple>,
    place_m: Spanned<Triple>,
    approach_m: Option<Spanned<f64>>,
    lift_m: Option<Spanned<f64>>,
    home_deg: Option<Spanned<Exact<f64, 6>>>,
    yaws: Option<Spanned<i64>>,
    joint_speed_rad_s: Option<Spanned<f64>>,
    line_speed_m_s: Option<Spanned<f64>>,
    joint_acceleration_rad_s2: Option<Spanned<f64>>,
    carry: Option<Spanned<String>>,
}

/// One `[[world.boxes]]` entry.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct BoxFile {
    name: Spanned<String>,
    center_m: Spanned<Triple>,
    size_m: Spanned<Triple>,
}

pub(super) fn parse_arm(cx: &Context<'_>, arm: &Spanned<ArmFile>) -> Result<ArmTask> {
    let a = arm.get_ref();
    let source = match &a.model {
        None => ArmSource::Builtin("puma560".into()),
        Some(m) if m.get_ref() == "puma560" => ArmSource::Builtin("puma560".into()),
        Some(m) if m.get_ref().trim().is_empty() => {
            return Err(cx.error(
                Some(m.span()),
                "arm.model",
                "is empty; give `puma560` or an arm file path".into(),
            ))
        }
        Some(m) => ArmSource::File(m.get_ref().clone()),
    };
    let flange_from_palm = match (&a.palm_xyz_m, &a.palm_rpy_deg) {
        (None, None) => None,
        (xyz, rpy) => {
            let xyz = match xyz {
                Some(v) => cx.vector(v, "arm.palm_xyz_m", 10.0)?,
                None => [0.0; 3],
            };
            let [roll, pitch, yaw] = match rpy {
                Some(v) => cx.vector(v, "arm.palm_rpy_deg", 720.0)?,
                None => [0.0; 3],
            }
            .map(f64::to_radians);
            Some(DPose3::from_parts(
                DVec3::from_array(xyz),
                DQuat::from_euler(EulerRot::ZYX, yaw, pitch, roll),
            ))
        }
    };
    let pick_m = DVec3::from_array(cx.vector(&a.pick_m, "arm.pick_m", 100.0)?);
    let place_m = DVec3::from_array(cx.vector(&a.place_m, "arm.place_m", 100.0)?);
    let approach_m = cx.number(
        a.approach_m.as_ref(),
        "arm.approach_m",
        0.08,
        |d| (0.005..=1.0).contains(&d),
        "give how far above the grasp the straight approach starts, 0.005 to 1 m",
    )?;
    let lift_m = cx.number(
        a.lift_m.as_ref(),
        "arm.lift_m",
        0.1,
        |d| (0.005..=1.0).contains(&d),
        "give how high the object is lifted before it is carried, 0.005 to 1 m",
    )?;
    let home_deg = match &a.home_deg {
        Some(h) => {
            let v = h.get_ref().0;
            if let Some(x) = v.iter().find(|x| !(x.is_finite() && x.abs() <= 720.0)) {
                return Err(cx.error(
                    Some(h.span()),
                    "arm.home_deg",
                    format!(
                        "has {}; give six finite joint angles in degrees, each within \
                         [-720, 720]",
                        num(*x)
                    ),
                ));
            }
            v
        }
        None => DEFAULT_HOME_DEG,
    };
    let yaws = match &a.yaws {
        None => 24,
        Some(y) => {
            let n = *y.get_ref();
            if !(1..=360).contains(&n) {
                return Err(cx.error(
                    Some(y.span()),
                    "arm.yaws",
                    format!("is {n}; give how many palm yaws to try, 1 to 360"),
                ));
            }
            n as usize
        }
    };
    let joint_speed_rad_s = cx.number(
        a.joint_speed_rad_s.as_ref(),
        "arm.joint_speed_rad_s",
        1.0,
        |v| v > 0.0 && v <= 10.0,
        "give the fastest an arm joint may move, > 0 and at most 10 rad/s",
    )?;
    let line_speed_m_s = cx.number(
        a.line_speed_m_s.as_ref(),
        "arm.line_speed_m_s",
        0.15,
        |v| v > 0.0 && v <= 2.0,
        "give the fastest the palm may move along a line, > 0 and at most 2 m/s",
    )?;
    let joint_acceleration_rad_s2 = cx.number(
        a.joint_acceleration_rad_s2.as_ref(),
        "arm.joint_acceleration_rad_s2",
        5.0,
        |v| v > 0.0 && v <= 100.0,
        "give the largest acceleration of an arm joint, > 0 and at most 100 rad/s^2",
    )?;
    let carry = match &a.carry {
        None => Carry::Line,
        Some(c) => match c.get_ref().as_str() {
            "line" => Carry::Line,
            "joints" => Carry::Joints,
            other => {
                return Err(cx.error(
                    Some(c.span()),
                    "arm.carry",
                    format!(
                        "is `{}`; give `line` (the palm straight over) or `joints` (the joints \
                         interpolated)",
                        crate::error::shown(other)
                    ),
                ))
            }
        },
    };
    Ok(ArmTask {
        source,
        flange_from_palm,
        pick_place: PickPlace {
            pick_m,
            place_m,
            approach_m,
            lift_m,
            home: home_deg.map(f64::to_radians),
            yaws,
            carry,
        },
        joint_speed_rad_s,
        line_speed_m_s,
        joint_acceleration_rad_s2,
    })
}

pub(super) fn parse_boxes(cx: &Context<'_>, boxes: &[Spanned<BoxFile>]) -> Result<Vec<WorldBox>> {
    let mut out: Vec<WorldBox> = Vec::new();
    for (i, entry) in boxes.iter().enumerate() {
        let b = entry.get_ref();
        let field = |f: &str| format!("world.boxes[{i}].{f}");
        let name = b.name.get_ref().trim();
        if name.is_empty() || name.chars().any(char::is_control) {
            return Err(cx.error(
                Some(b.name.span()),
                &field("name"),
                "must be a non-empty name without control characters".into(),
            ));
        }
        if out.iter().any(|o| o.name == name) {
            return Err(cx.error(
                Some(b.name.span()),
                &field("name"),
                format!("`{name}` names two boxes; give each its own name"),
            ));
        }
        let center_m = cx.vector(&b.center_m, &field("center_m"), 100.0)?;
        let size_m = cx.vector(&b.size_m, &field("size_m"), 100.0)?;
        if size_m.iter().any(|&s| s <= 0.0) {
            return Err(cx.error(
                Some(b.size_m.span()),
                &field("size_m"),
                format!(
                    "is [{}, {}, {}]; give three sizes > 0 (m)",
                    num(size_m[0]),
                    num(size_m[1]),
                    num(size_m[2])
                ),
            ));
        }
        out.push(WorldBox {
            name: name.to_string(),
            center_m,
            size_m,
        });
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use crate::task::{ArmSource, Task, PICK_PLACE_TASK_TOML};

    #[test]
    fn the_pick_and_place_task_reads() {
        let task = Task::pick_place();
        let arm = task.arm.as_ref().unwrap();
        assert_eq!(arm.source, ArmSource::Builtin("puma560".into()));
        assert_eq!(arm.pick_place.yaws, 24);
        assert!((arm.pick_place.home[1] - 45f64.to_radians()).abs() < 1e-15);
        assert_eq!(task.world_boxes.len(), 1);
        assert_eq!(task.world_boxes[0].name, "table");
        assert!((task.world_boxes[0].top_m() - 0.2).abs() < 1e-15);
    }

    /// Each bad value names its field and line and says what to give.
    #[test]
    fn bad_arm_and_world_values_name_the_field() {
        let text = PICK_PLACE_TASK_TOML;
        let cases = [
            (text.replace("lift_m = 0.1", "lift_m = -0.1"), "arm.lift_m"),
            (
                text.replace(
                    "home_deg = [0.0, 45.0, -180.0, 0.0, 45.0, 0.0]",
                    "home_deg = [0.0, 45.0]",
                ),
                "arm.home_deg",
            ),
            (
                text.replace("pick_m = [0.45, -0.25, 0.235]", "pick_m = [nan, 0.0, 0.2]"),
                "arm.pick_m",
            ),
            (text.replace("model = \"puma560\"", "model = \"\""), "arm.model"),
            (
                text.replace("line_speed_m_s = 0.25", "line_speed_m_s = 0"),
                "arm.line_speed_m_s",
            ),
            (
                text.replace("size_m = [0.4, 0.9, 0.2]", "size_m = [0.4, -0.9, 0.2]"),
                "world.boxes[0].size_m",
            ),
            (
                format!("{text}\n[[world.boxes]]\nname = \"table\"\ncenter_m = [0, 0, 0]\nsize_m = [1, 1, 1]\n"),
                "world.boxes[1].name",
            ),
            (
                text.replace("[world]\n", "[world]\npalm_xyz_m = [0.0, 0.0, 0.5]\n"),
                "world.palm_xyz_m",
            ),
            (
                text.replace("approach_m = 0.08", "approach_m = 0.08\nyaws = 0"),
                "arm.yaws",
            ),
            (
                text.replace("approach_m = 0.08", "approach_m = 0.08\ncarry = \"teleport\""),
                "arm.carry",
            ),
        ];
        for (bad, field) in cases {
            let e = Task::from_toml_str(&bad, "pick.toml")
                .unwrap_err()
                .to_string();
            assert!(e.contains(field), "{field}: {e}");
            assert!(e.starts_with("pick.toml"), "{e}");
        }
    }
}
