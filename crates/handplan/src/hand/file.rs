//! The TOML hand file: parsing with source spans, so that every error names its line.

use std::ops::Range;

use glam::{DQuat, DVec3, EulerRot};
use glamx::DPose3;
use serde::Deserialize;
use toml::Spanned;

use crate::toml_path::{Exact, Triple};

use super::{validate_palm, Hand, MountedFinger, Palm};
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
    Ok(MountedFinger {
        finger,
        palm_from_base: DPose3::from_parts(DVec3::from_array(xyz), rotation),
        link_shapes: Vec::new(),
    })
}
