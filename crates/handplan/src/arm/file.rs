//! The TOML arm file: a 6R arm's standard DH table, its joint ranges and (optionally) its
//! mounts, every error naming its field and line. `models/puma560.toml` is the built-in arm
//! written out.

use glam::{DQuat, DVec3, EulerRot};
use glamx::DPose3;
use serde::Deserialize;
use toml::Spanned;

use super::{Arm, DhLink};
use crate::error::{num, Error, Result};
use crate::finger::JointRange;
use crate::toml_path::{Exact, Triple};

/// The `format` value an arm file carries.
pub const ARM_FORMAT: &str = "handplan.arm/1";

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct JointEntry {
    a_m: Spanned<f64>,
    alpha_deg: Spanned<f64>,
    d_m: Spanned<f64>,
    offset_deg: Option<Spanned<f64>>,
    range_deg: Spanned<Exact<f64, 2>>,
    /// The radius of the body this link moves (the capsule from its frame's origin to the
    /// previous one's).
    link_radius_m: Option<Spanned<f64>>,
}

#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct MountEntry {
    world_from_base_xyz_m: Option<Spanned<Triple>>,
    world_from_base_rpy_deg: Option<Spanned<Triple>>,
    flange_from_tool_xyz_m: Option<Spanned<Triple>>,
    flange_from_tool_rpy_deg: Option<Spanned<Triple>>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct ArmFile {
    format: Spanned<String>,
    name: Spanned<String>,
    #[serde(default)]
    #[allow(dead_code)]
    description: String,
    joints: Spanned<Vec<JointEntry>>,
    /// The radius of the body from the flange to the tool.
    tool_radius_m: Option<Spanned<f64>>,
    #[serde(default)]
    mount: MountEntry,
}

impl Arm {
    /// Parses an arm file (`format = "handplan.arm/1"`); `source_name` (a path) names it in
    /// errors.
    ///
    /// ```
    /// use handplan::arm::Arm;
    /// let text = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/../../models/puma560.toml")).unwrap();
    /// let arm = Arm::from_toml_str(&text, "models/puma560.toml").unwrap();
    /// assert_eq!(arm.forward(&[0.1; 6]), Arm::puma560().forward(&[0.1; 6]));
    /// ```
    pub fn from_toml_str(text: &str, source_name: &str) -> Result<Arm> {
        let error = |span: Option<std::ops::Range<usize>>, field: String, reason: String| {
            Error::InvalidArm {
                source_name: source_name.to_string(),
                line: span.map(|s| crate::toml_path::line_of(text, s.start)),
                field,
                reason,
            }
        };
        let file: ArmFile = toml::from_str(text).map_err(|e| {
            let located = crate::toml_path::locate(text, &e);
            Error::InvalidArm {
                source_name: source_name.to_string(),
                line: located.line,
                field: located.field,
                reason: located.reason,
            }
        })?;
        if file.format.get_ref() != ARM_FORMAT {
            return Err(error(
                Some(file.format.span()),
                "format".into(),
                format!(
                    "is `{}`; this version of handplan reads `{ARM_FORMAT}`",
                    file.format.get_ref()
                ),
            ));
        }
        let name = file.name.get_ref().trim();
        if name.is_empty() || name.chars().any(char::is_control) {
            return Err(error(
                Some(file.name.span()),
                "name".into(),
                "must be a non-empty name without control characters".into(),
            ));
        }
        let joints = file.joints.get_ref();
        if joints.len() != 6 {
            return Err(error(
                Some(file.joints.span()),
                "joints".into(),
                format!(
                    "has {} entries; a 6R arm needs six [[joints]] tables",
                    joints.len()
                ),
            ));
        }
        let finite = |value: &Spanned<f64>, field: String, limit: f64| {
            let v = *value.get_ref();
            if v.is_finite() && v.abs() <= limit {
                Ok(v)
            } else {
                Err(error(
                    Some(value.span()),
                    field,
                    format!(
                        "is {}; give a finite value of at most {limit} in size",
                        num(v)
                    ),
                ))
            }
        };
        let mut links = [DhLink {
            a_m: 0.0,
            alpha_rad: 0.0,
            d_m: 0.0,
            offset_rad: 0.0,
        }; 6];
        let mut ranges = [JointRange { min: 0.0, max: 0.0 }; 6];
        let mut radii = [super::DEFAULT_LINK_RADIUS_M; 7];
        let radius = |value: &Spanned<f64>, field: String| {
            let r = *value.get_ref();
            if r.is_finite() && (0.0..=1.0).contains(&r) {
                Ok(r)
            } else {
                Err(error(
                    Some(value.span()),
                    field,
                    format!("is {}; give a radius in m between 0 and 1", num(r)),
                ))
            }
        };
        if let Some(r) = &file.tool_radius_m {
            radii[6] = radius(r, "tool_radius_m".into())?;
        }
        for (i, joint) in joints.iter().enumerate() {
            if let Some(r) = &joint.link_radius_m {
                radii[i] = radius(r, format!("joints[{i}].link_radius_m"))?;
            }
            let field = |name: &str| format!("joints[{i}].{name}");
            links[i] = DhLink {
                a_m: finite(&joint.a_m, field("a_m"), 100.0)?,
                alpha_rad: finite(&joint.alpha_deg, field("alpha_deg"), 360.0)?.to_radians(),
                d_m: finite(&joint.d_m, field("d_m"), 100.0)?,
                offset_rad: match &joint.offset_deg {
                    Some(offset) => finite(offset, field("offset_deg"), 360.0)?.to_radians(),
                    None => 0.0,
                },
            };
            let [min, max] = joint.range_deg.get_ref().0;
            if !(min.is_finite() && max.is_finite() && min <= max && max - min <= 720.0) {
                return Err(error(
                    Some(joint.range_deg.span()),
                    field("range_deg"),
                    format!(
                        "is [{}, {}]; give finite [min, max] with min <= max, at most two turns \
                         wide",
                        num(min),
                        num(max)
                    ),
                ));
            }
            ranges[i] = JointRange {
                min: min.to_radians(),
                max: max.to_radians(),
            };
        }
        let pose = |xyz: &Option<Spanned<Triple>>,
                    rpy: &Option<Spanned<Triple>>,
                    prefix: &str|
         -> Result<DPose3> {
            let mut parts = [[0.0; 3]; 2];
            for (k, (value, suffix, limit)) in [(xyz, "xyz_m", 100.0), (rpy, "rpy_deg", 360.0)]
                .into_iter()
                .enumerate()
            {
                if let Some(value) = value {
                    let v = value.get_ref().0;
                    if v.iter().any(|c| !c.is_finite() || c.abs() > limit) {
                        return Err(error(
                            Some(value.span()),
                            format!("mount.{prefix}_{suffix}"),
                            format!("must be three finite numbers of at most {limit} in size"),
                        ));
                    }
                    parts[k] = v;
                }
            }
            let [roll, pitch, yaw] = parts[1].map(f64::to_radians);
            Ok(DPose3::from_parts(
                DVec3::from_array(parts[0]),
                DQuat::from_euler(EulerRot::ZYX, yaw, pitch, roll),
            ))
        };
        let m = &file.mount;
        let world_from_base = pose(
            &m.world_from_base_xyz_m,
            &m.world_from_base_rpy_deg,
            "world_from_base",
        )?;
        let flange_from_tool = pose(
            &m.flange_from_tool_xyz_m,
            &m.flange_from_tool_rpy_deg,
            "flange_from_tool",
        )?;
        Ok(Arm::new(source_name, name, links, ranges)?
            .with_link_radii(radii)?
            .with_mounts(world_from_base, flange_from_tool))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn puma_text() -> String {
        std::fs::read_to_string(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../../models/puma560.toml"
        ))
        .expect("models/puma560.toml")
    }

    #[test]
    fn the_puma560_file_is_the_built_in_arm() {
        let arm = Arm::from_toml_str(&puma_text(), "models/puma560.toml").unwrap();
        assert_eq!(arm.links(), Arm::puma560().links());
        assert_eq!(arm.joint_ranges_rad(), Arm::puma560().joint_ranges_rad());
        assert_eq!(arm.name(), "puma560");
        assert_eq!(arm.link_radii_m(), Arm::puma560().link_radii_m());
    }

    #[test]
    fn mounts_place_the_arm_and_its_tool() {
        let text = format!(
            "{}\n[mount]\nworld_from_base_xyz_m = [1.0, 0.0, 0.0]\nflange_from_tool_xyz_m = [0.0, 0.0, 0.1]\n",
            puma_text()
        );
        let arm = Arm::from_toml_str(&text, "mounted.toml").unwrap();
        let q = [0.2, 0.4, -1.0, 0.3, 0.5, 0.6];
        let flange = Arm::puma560().forward(&q);
        let expected = DPose3::from_translation(DVec3::X)
            * flange
            * DPose3::from_translation(DVec3::new(0.0, 0.0, 0.1));
        let tool = arm.forward(&q);
        assert!((tool.translation - expected.translation).length() < 1e-12);
        // And the inverse solves for the tool pose through both mounts.
        let solutions = arm.inverse(&tool).unwrap();
        assert!(solutions.iter().any(|s| s
            .joints
            .iter()
            .zip(&q)
            .all(|(a, b)| (a - b).abs() < 1e-9)));
    }

    #[test]
    fn bad_files_name_the_field_and_line() {
        let text = puma_text();
        let cases = [
            (
                text.replacen("d_m = 0.67183", "d_m = nan", 1),
                "joints[0].d_m",
            ),
            (
                text.replacen(
                    "range_deg = [-160.0, 160.0]",
                    "range_deg = [160.0, -160.0]",
                    1,
                ),
                "joints[0].range_deg",
            ),
            (
                text.replacen("range_deg = [-160.0, 160.0]", "range_deg = [-160.0]", 1),
                "joints[0].range_deg",
            ),
            (
                text.replacen("handplan.arm/1", "handplan.arm/9", 1),
                "format",
            ),
            (
                text.replacen("a_m = 0.4318", "a_m = \"long\"", 1),
                "joints[1].a_m",
            ),
            (
                text.replacen("alpha_deg = 90.0", "alpha = 90.0", 1),
                "joints[0]",
            ),
            (
                text.replacen("link_radius_m = 0.05", "link_radius_m = -0.05", 1),
                "joints[3].link_radius_m",
            ),
        ];
        for (bad, field) in cases {
            let e = Arm::from_toml_str(&bad, "arm.toml").unwrap_err();
            let message = e.to_string();
            assert!(message.contains(field), "{field}: {message}");
            assert!(message.starts_with("arm.toml:"), "{message}");
        }
        // Five joints.
        let cut = text.rfind("[[joints]]").unwrap();
        let e = Arm::from_toml_str(&text[..cut], "arm.toml").unwrap_err();
        assert!(e.to_string().contains("has 5 entries"), "{e}");
    }
}
