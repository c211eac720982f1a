//! The TOML hand file: parsing with source spans, so that every error names its line.

use std::ops::Range;

use glam::{DQuat, DVec3, EulerRot};
use glamx::DPose3;
use serde::Deserialize;
use toml::Spanned;

use crate::toml_path::{Exact, Triple};

use super::{pose_to_row_major, validate_palm, Hand, LinkShape, MountedFinger, Palm, ShapeModel};
use crate::error::{Error, Result};
use crate::finger::{Finger, FingerGeometry, JointDrive, JointRange};

/// The `format` value a hand file carries.
pub const HAND_FORMAT: &str = "handplan.hand/1";

/// Fields a finger may give itself or take from `[finger_defaults]`.
#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct SharedFields {
    link_lengths_m: Option<Spanned<Triple>>,
    tip_radius_m: Option<Spanned<f64>>,
    coupling: Option<Spanned<f64>>,
    joint_ranges_rad: Option<Spanned<Exact<Exact<f64, 2>, 4>>>,
    joint_ranges_deg: Option<Spanned<Exact<Exact<f64, 2>, 4>>>,
    link_radii_m: Option<Spanned<Triple>>,
    joint_stiffness_nm_per_rad: Option<Spanned<Exact<f64, 4>>>,
    joint_damping_nms_per_rad: Option<Spanned<Exact<f64, 4>>>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct FingerEntry {
    name: Spanned<String>,
    base_xyz_m: Spanned<Triple>,
    base_rpy_deg: Option<Spanned<Triple>>,
    base_rpy_rad: Option<Spanned<Triple>>,
    link_lengths_m: Option<Spanned<Triple>>,
    tip_radius_m: Option<Spanned<f64>>,
    coupling: Option<Spanned<f64>>,
    joint_ranges_rad: Option<Spanned<Exact<Exact<f64, 2>, 4>>>,
    joint_ranges_deg: Option<Spanned<Exact<Exact<f64, 2>, 4>>>,
    link_radii_m: Option<Spanned<Triple>>,
    joint_stiffness_nm_per_rad: Option<Spanned<Exact<f64, 4>>>,
    joint_damping_nms_per_rad: Option<Spanned<Exact<f64, 4>>>,
    #[serde(default)]
    link_shapes: Vec<Spanned<ShapeEntry>>,
}

/// `[[fingers.link_shapes]]`: a collision shape fixed in one of the finger's links, in place of
/// that link's capsule ([`crate::hand::LinkShape`]).
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct ShapeEntry {
    link: usize,
    shape: String,
    radius_m: Option<f64>,
    half_length_m: Option<f64>,
    half_extents_m: Option<Triple>,
    xyz_m: Option<Triple>,
    rpy_deg: Option<Triple>,
    rpy_rad: Option<Triple>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct HandFile {
    format: Spanned<String>,
    name: Spanned<String>,
    #[serde(default)]
    description: String,
    palm: Spanned<Palm>,
    #[serde(default)]
    finger_defaults: SharedFields,
    fingers: Spanned<Vec<FingerEntry>>,
}

struct Context<'a> {
    text: &'a str,
    source_name: &'a str,
}

impl Context<'_> {
    fn line_of(&self, span: &Range<usize>) -> usize {
        crate::toml_path::line_of(self.text, span.start)
    }

    fn error(&self, span: Option<&Range<usize>>, field: String, reason: String) -> Error {
        Error::InvalidHand {
            source_name: self.source_name.to_string(),
            line: span.map(|s| self.line_of(s)),
            field,
            reason,
        }
    }
}

/// A field taken from the finger, else from the defaults; with its span for messages.
fn pick<'a, T>(
    own: &'a Option<Spanned<T>>,
    default: &'a Option<Spanned<T>>,
) -> Option<&'a Spanned<T>> {
    own.as_ref().or(default.as_ref())
}

pub(super) fn parse(text: &str, source_name: &str) -> Result<Hand> {
    let cx = Context { text, source_name };
    let file: HandFile = toml::from_str(text).map_err(|e| {
        let located = crate::toml_path::locate(text, &e);
        Error::InvalidHand {
            source_name: source_name.to_string(),
            line: located.line,
            field: located.field,
            reason: located.reason,
        }
    })?;
    if file.format.get_ref() != HAND_FORMAT {
        return Err(cx.error(
            Some(&file.format.span()),
            "format".to_string(),
            format!(
                "is `{}`; this version of handplan reads `{HAND_FORMAT}`",
                file.format.get_ref()
            ),
        ));
    }
    if let Err((field, reason)) = validate_palm(file.palm.get_ref()) {
        return Err(cx.error(Some(&file.palm.span()), field, reason));
    }
    let defaults = &file.finger_defaults;
    let mut fingers = Vec::new();
    for (i, entry) in file.fingers.get_ref().iter().enumerate() {
        fingers.push(parse_finger(&cx, i, entry, defaults)?);
    }
    let hand = Hand {
        name: file.name.get_ref().clone(),
        description: file.description.clone(),
        palm: file.palm.into_inner(),
        fingers,
    };
    if hand.name.trim().is_empty() {
        return Err(cx.error(
            Some(&file.name.span()),
            "name".to_string(),
            "is empty; give the hand a name".to_string(),
        ));
    }
    hand.validate_names().map_err(|(field, reason)| {
        let span = field
            .strip_prefix("fingers[")
            .and_then(|rest| rest.split(']').next())
            .and_then(|i| i.parse::<usize>().ok())
            .and_then(|i| file.fingers.get_ref().get(i))
            .map(|entry| entry.name.span())
            .unwrap_or_else(|| file.fingers.span());
        cx.error(Some(&span), field, reason)
    })?;
    Ok(hand)
}

fn parse_finger(
    cx: &Context<'_>,
    index: usize,
    entry: &FingerEntry,
    defaults: &SharedFields,
) -> Result<MountedFinger> {
    let field = |name: &str| format!("fingers[{index}].{name}");
    let name_span = entry.name.span();
    let missing = |name: &str| {
        cx.error(
            Some(&name_span),
            field(name),
            "is missing; give it in this finger or in [finger_defaults]".to_string(),
        )
    };
    let link_lengths = pick(&entry.link_lengths_m, &defaults.link_lengths_m)
        .ok_or_else(|| missing("link_lengths_m"))?;
    let tip_radius =
        pick(&entry.tip_radius_m, &defaults.tip_radius_m).ok_or_else(|| missing("tip_radius_m"))?;
    let coupling = pick(&entry.coupling, &defaults.coupling).ok_or_else(|| missing("coupling"))?;
    let link_radii =
        pick(&entry.link_radii_m, &defaults.link_radii_m).ok_or_else(|| missing("link_radii_m"))?;

    // Optional: the default drive where neither the finger nor the defaults give one.
    let stiffness = pick(
        &entry.joint_stiffness_nm_per_rad,
        &defaults.joint_stiffness_nm_per_rad,
    );
    let damping = pick(
        &entry.joint_damping_nms_per_rad,
        &defaults.joint_damping_nms_per_rad,
    );

    // Ranges: in rad or deg, the finger's own first, never both at one level.
    let ranges = match (&entry.joint_ranges_rad, &entry.joint_ranges_deg) {
        (Some(_), Some(deg)) => {
            return Err(cx.error(
                Some(&deg.span()),
                field("joint_ranges_deg"),
                "both joint_ranges_rad and joint_ranges_deg are given; keep one".to_string(),
            ))
        }
        (Some(rad), None) => Some((rad, 1.0)),
        (None, Some(deg)) => Some((deg, 1f64.to_radians())),
        (None, None) => match (&defaults.joint_ranges_rad, &defaults.joint_ranges_deg) {
            (Some(_), Some(deg)) => {
                return Err(cx.error(
                    Some(&deg.span()),
                    "finger_defaults.joint_ranges_deg".to_string(),
                    "both joint_ranges_rad and joint_ranges_deg are given; keep one".to_string(),
                ))
            }
            (Some(rad), None) => Some((rad, 1.0)),
            (None, Some(deg)) => Some((deg, 1f64.to_radians())),
            (None, None) => None,
        },
    };
    let (ranges, scale) = ranges.ok_or_else(|| missing("joint_ranges_rad"))?;
    let joint_ranges_rad = ranges.get_ref().0.map(|Exact([lo, hi])| JointRange {
        min: lo * scale,
        max: hi * scale,
    });

    let geometry = FingerGeometry {
        link_lengths_m: link_lengths.get_ref().0,
        tip_radius_m: *tip_radius.get_ref(),
        coupling: *coupling.get_ref(),
        joint_ranges_rad,
        link_radii_m: link_radii.get_ref().0,
        drive: JointDrive {
            stiffness_nm_per_rad: stiffness
                .map_or(JointDrive::default().stiffness_nm_per_rad, |s| {
                    s.get_ref().0
                }),
            damping_nms_per_rad: damping
                .map_or(JointDrive::default().damping_nms_per_rad, |s| s.get_ref().0),
        },
    };
    let finger = Finger::new(entry.name.get_ref().clone(), geometry).map_err(|e| match e {
        Error::InvalidHand {
            field: bad, reason, ..
        } => {
            let span = match bad.as_str() {
                "link_lengths_m" => link_lengths.span(),
                "tip_radius_m" => tip_radius.span(),
                "coupling" => coupling.span(),
                "link_radii_m" => link_radii.span(),
                "joint_stiffness_nm_per_rad" => stiffness.map_or(name_span.clone(), Spanned::span),
                "joint_damping_nms_per_rad" => damping.map_or(name_span.clone(), Spanned::span),
                _ => ranges.span(),
            };
            cx.error(Some(&span), field(&bad), reason)
        }
        other => other,
    })?;

    let xyz = entry.base_xyz_m.get_ref().0;
    if xyz.iter().any(|v| !v.is_finite()) {
        return Err(cx.error(
            Some(&entry.base_xyz_m.span()),
            field("base_xyz_m"),
            format!("{xyz:?} is not finite"),
        ));
    }
    let rpy = match (&entry.base_rpy_rad, &entry.base_rpy_deg) {
        (Some(_), Some(deg)) => {
            return Err(cx.error(
                Some(&deg.span()),
                field("base_rpy_deg"),
                "both base_rpy_rad and base_rpy_deg are given; keep one".to_string(),
            ))
        }
        (Some(rad), None) => Some((rad.get_ref().0, rad.span())),
        (None, Some(deg)) => Some((deg.get_ref().0.map(f64::to_radians), deg.span())),
        (None, None) => None,
    };
    let rotation = match rpy {
        None => DQuat::IDENTITY,
        Some((angles, span)) => {
            if angles.iter().any(|v| !v.is_finite()) {
                return Err(cx.error(
                    Some(&span),
                    field("base_rpy"),
                    format!("{angles:?} is not finite"),
                ));
            }
            // URDF's convention: R = Rz(yaw) Ry(pitch) Rx(roll).
            let [roll, pitch, yaw] = angles;
            DQuat::from_euler(EulerRot::ZYX, yaw, pitch, roll)
        }
    };
    let mut link_shapes = Vec::with_capacity(entry.link_shapes.len());
    for (k, spanned) in entry.link_shapes.iter().enumerate() {
        let fail = |what: &str, reason: String| {
            cx.error(
                Some(&spanned.span()),
                field(&format!("link_shapes[{k}]{what}")),
                reason,
            )
        };
        let shape = link_shape(spanned.get_ref()).map_err(|(what, reason)| fail(&what, reason))?;
        if let Some((what, reason)) = shape.check() {
            return Err(fail(&format!(".{what}"), reason));
        }
        link_shapes.push(shape);
    }
    Ok(MountedFinger {
        finger,
        palm_from_base: DPose3::from_parts(DVec3::from_array(xyz), rotation),
        link_shapes,
    })
}

/// A `[[fingers.link_shapes]]` entry as a link shape; `Err((field suffix, reason))`.
fn link_shape(entry: &ShapeEntry) -> std::result::Result<LinkShape, (String, String)> {
    let need = |value: Option<f64>, name: &str| {
        value.ok_or_else(|| {
            (
                format!(".{name}"),
                format!("is missing; a {} needs it", entry.shape),
            )
        })
    };
    let shape = match entry.shape.as_str() {
        "sphere" => ShapeModel::Sphere {
            radius_m: need(entry.radius_m, "radius_m")?,
        },
        "capsule" => ShapeModel::Capsule {
            radius_m: need(entry.radius_m, "radius_m")?,
            half_length_m: need(entry.half_length_m, "half_length_m")?,
        },
        "cylinder" => ShapeModel::Cylinder {
            radius_m: need(entry.radius_m, "radius_m")?,
            half_length_m: need(entry.half_length_m, "half_length_m")?,
        },
        "box" => ShapeModel::Box {
            half_extents_m: entry.half_extents_m.as_ref().map(|t| t.0).ok_or_else(|| {
                (
                    ".half_extents_m".to_string(),
                    "is missing; a box needs it".to_string(),
                )
            })?,
        },
        other => {
            return Err((
                ".shape".into(),
                format!(
                    "is `{}`; give sphere, capsule, cylinder or box",
                    crate::error::shown(other)
                ),
            ))
        }
    };
    let xyz = entry.xyz_m.as_ref().map_or([0.0; 3], |t| t.0);
    let rpy = match (&entry.rpy_rad, &entry.rpy_deg) {
        (Some(_), Some(_)) => {
            return Err((
                ".rpy_deg".into(),
                "both rpy_rad and rpy_deg are given; keep one".into(),
            ))
        }
        (Some(rad), None) => rad.0,
        (None, Some(deg)) => deg.0.map(f64::to_radians),
        (None, None) => [0.0; 3],
    };
    if xyz.iter().chain(&rpy).any(|v| !v.is_finite()) {
        return Err((".xyz_m".into(), "is not finite".into()));
    }
    let [roll, pitch, yaw] = rpy;
    let pose = DPose3::from_parts(
        DVec3::from_array(xyz),
        DQuat::from_euler(EulerRot::ZYX, yaw, pitch, roll),
    );
    Ok(LinkShape {
        link: entry.link,
        shape,
        link_from_shape: pose_to_row_major(&pose),
    })
}
