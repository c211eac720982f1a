//! The MJCF hand file (`format = "handplan.mjcf-hand/1"`): a small TOML beside an MJCF model (key
//! `mjcf`) or a URDF model (key `urdf`, instead) that says what the model does not: which body is the palm and its shape, which bodies carry
//! the fingertips and where, the tips' radii, and the planning coupling where the model has
//! none (where a fixed tendon drives the last two joints, its equal split is taken, with a note).
//! The command line reads the MJCF file it names (relative to it) and builds the hand with
//! [`KinematicTree::paper_hand`](super::KinematicTree::paper_hand): the model's colliding geoms on
//! the fingers' links become their collision shapes; `link_radii_m` (optional) gives the capsules
//! of the links that have none. Put the tip (`tip_point_m`, `tip_radius_m`) over the model's
//! fingertip pad: the semi-ball is the contact, and any other shape of the finger in the object
//! is interference.
//!
//! ```toml
//! format = "handplan.mjcf-hand/1"
//! name = "allegro-right"
//! mjcf = "right_hand.xml"
//! palm_body = "palm"
//! palm_normal = [1.0, 0.0, 0.0]   # optional: towards where the fingers close (handplan grasp)
//! [palm]   # optional: the palm body's largest unrotated collision box where it is left out
//! shape = "box"
//! half_extents_m = [0.02, 0.056, 0.047]
//! center_m = [-0.009, 0.0, -0.047]
//! [[fingers]]
//! name = "index"
//! tip_body = "ff_tip"
//! tip_point_m = [0.0, 0.0, 0.0267]
//! tip_radius_m = 0.012
//! coupling = 0.6667   # the Allegro's joints are free: plan with the BH-4's coupling
//! ```

use glam::DVec3;
use serde::Deserialize;

use super::paper_finger::TreeFingerSpec;
use crate::error::{num, Error, Result};
use crate::hand::Palm;
use crate::toml_path::Triple;

/// The `format` value an MJCF hand file carries.
pub const MJCF_HAND_FORMAT: &str = "handplan.mjcf-hand/1";

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct FingerEntry {
    name: String,
    tip_body: String,
    tip_point_m: Triple,
    tip_radius_m: f64,
    coupling: Option<f64>,
    link_radii_m: Option<Triple>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct File {
    format: String,
    name: String,
    #[serde(default)]
    #[allow(dead_code)]
    description: String,
    mjcf: Option<String>,
    urdf: Option<String>,
    palm_body: String,
    palm: Option<Palm>,
    palm_normal: Option<Triple>,
    tolerance_m: Option<f64>,
    fingers: Vec<FingerEntry>,
}

/// An MJCF hand file read.
#[derive(Debug, Clone, PartialEq)]
pub struct MjcfHandFile {
    /// The hand's name.
    pub name: String,
    /// The model's path, relative to the hand file's folder unless absolute.
    pub mjcf: String,
    /// Whether the model is URDF (the file's `urdf` key) rather than MJCF (`mjcf`).
    pub urdf: bool,
    /// The body whose frame is the palm frame.
    pub palm_body: String,
    /// The palm's shape in that frame; `None`: the model's (its palm body's largest unrotated
    /// collision box, [`KinematicTree::palm_box`](super::KinematicTree::palm_box)).
    pub palm: Option<Palm>,
    /// The palm's normal in the palm frame (unit), towards where the fingers close: "palm up"
    /// is gravity against it. `None`: the thinnest axis of the palm body's largest box.
    pub palm_normal: Option<DVec3>,
    /// The tolerance (m, and as a sine for directions) of the paper's structure.
    pub tolerance_m: f64,
    /// The fingers.
    pub fingers: Vec<TreeFingerSpec>,
}

/// Whether `text` is an MJCF hand file (its `format`), as opposed to a hand file.
pub fn is_mjcf_hand(text: &str) -> bool {
    #[derive(Deserialize)]
    struct Format {
        format: Option<String>,
    }
    // Only the one key matters here; the rest is read by the right parser.
    let first = text
        .lines()
        .find(|l| l.trim_start().starts_with("format"))
        .unwrap_or("");
    toml::from_str::<Format>(first)
        .ok()
        .and_then(|f| f.format)
        .is_some_and(|f| f == MJCF_HAND_FORMAT)
}

/// Parses an MJCF hand file; `source_name` names it in errors.
pub fn parse_mjcf_hand(text: &str, source_name: &str) -> Result<MjcfHandFile> {
    let invalid = |field: String, reason: String| Error::InvalidHand {
        source_name: source_name.to_string(),
        line: None,
        field,
        reason,
    };
    let file: File = toml::from_str(text).map_err(|e| {
        let located = crate::toml_path::locate(text, &e);
        Error::InvalidHand {
            source_name: source_name.to_string(),
            line: located.line,
            field: located.field,
            reason: located.reason,
        }
    })?;
    if file.format != MJCF_HAND_FORMAT {
        return Err(invalid(
            "format".into(),
            format!(
                "is `{}`; this reader takes `{MJCF_HAND_FORMAT}`",
                file.format
            ),
        ));
    }
    let (model, urdf) =
        match (&file.mjcf, &file.urdf) {
            (Some(m), None) => (m.clone(), false),
            (None, Some(u)) => (u.clone(), true),
            (Some(_), Some(_)) => {
                return Err(invalid(
                    "urdf".into(),
                    "both mjcf and urdf are given; name one model file".into(),
                ))
            }
            (None, None) => return Err(invalid(
                "mjcf".into(),
                "is missing; name the model file (`mjcf = \"hand.xml\"` or `urdf = \"hand.urdf\"`)"
                    .into(),
            )),
        };
    if model.trim().is_empty() {
        return Err(invalid(
            if urdf { "urdf" } else { "mjcf" }.into(),
            "is empty; name the model file".into(),
        ));
    }
    if file.fingers.is_empty() {
        return Err(invalid(
            "fingers".into(),
            "is empty; give each finger a [[fingers]] table".into(),
        ));
    }
    let tolerance_m = file.tolerance_m.unwrap_or(1e-6);
    if !(tolerance_m > 0.0 && tolerance_m <= 1e-2) {
        return Err(invalid(
            "tolerance_m".into(),
            format!("is {}; give a value in (0, 0.01]", num(tolerance_m)),
        ));
    }
    let palm_normal = match file.palm_normal {
        None => None,
        Some(t) => {
            let v = DVec3::from_array(t.0);
            Some(v.try_normalize().filter(|_| v.is_finite()).ok_or_else(|| {
                invalid(
                    "palm_normal".into(),
                    format!(
                        "is [{}, {}, {}]; give a finite direction that is not zero (palm frame)",
                        num(v.x),
                        num(v.y),
                        num(v.z)
                    ),
                )
            })?)
        }
    };
    let mut fingers = Vec::with_capacity(file.fingers.len());
    for (i, f) in file.fingers.into_iter().enumerate() {
        let field = |name: &str| format!("fingers[{i}].{name}");
        let point = f.tip_point_m.0;
        if point.iter().any(|c| !c.is_finite() || c.abs() > 1.0) {
            return Err(invalid(
                field("tip_point_m"),
                "must be three finite numbers of at most 1 m".into(),
            ));
        }
        if !(f.tip_radius_m.is_finite() && f.tip_radius_m > 0.0 && f.tip_radius_m <= 0.1) {
            return Err(invalid(
                field("tip_radius_m"),
                format!("is {}; give a radius in (0, 0.1] m", num(f.tip_radius_m)),
            ));
        }
        if let Some(c) = f.coupling {
            if !(c.is_finite() && c.abs() <= 10.0) {
                return Err(invalid(
                    field("coupling"),
                    format!("is {}; give a finite ratio of at most 10", num(c)),
                ));
            }
        }
        let radii = f.link_radii_m.map_or([f.tip_radius_m * 0.8; 3], |r| r.0);
        if radii
            .iter()
            .any(|r| !(r.is_finite() && *r > 0.0 && *r <= 0.1))
        {
            return Err(invalid(
                field("link_radii_m"),
                "must be three radii in (0, 0.1] m".into(),
            ));
        }
        fingers.push(TreeFingerSpec {
            name: f.name,
            tip_body: f.tip_body,
            tip_point_m: DVec3::from_array(point),
            tip_radius_m: f.tip_radius_m,
            coupling: f.coupling,
            link_radii_m: radii,
        });
    }
    Ok(MjcfHandFile {
        name: file.name,
        mjcf: model,
        urdf,
        palm_body: file.palm_body,
        palm: file.palm,
        palm_normal,
        tolerance_m,
        fingers,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    const DOC: &str = r#"format = "handplan.mjcf-hand/1"
name = "allegro-right"
mjcf = "right_hand.xml"
palm_body = "palm"
palm_normal = [1.0, 0.0, 0.0]
[palm]
shape = "box"
half_extents_m = [0.02, 0.056, 0.047]
center_m = [-0.009, 0.0, -0.047]
[[fingers]]
name = "index"
tip_body = "ff_tip"
tip_point_m = [0.0, 0.0, 0.0267]
tip_radius_m = 0.012
coupling = 0.6667
"#;

    #[test]
    fn the_documented_file_reads_and_bad_values_name_their_field() {
        assert!(is_mjcf_hand(DOC));
        assert!(!is_mjcf_hand(crate::hand::BH4_TOML));
        let file = parse_mjcf_hand(DOC, "allegro.toml").unwrap();
        assert_eq!(file.fingers.len(), 1);
        assert_eq!(file.fingers[0].coupling, Some(0.6667));
        assert_eq!(file.palm_normal, Some(DVec3::X));
        for (bad, field) in [
            (
                DOC.replace("tip_radius_m = 0.012", "tip_radius_m = -1"),
                "fingers[0].tip_radius_m",
            ),
            (
                DOC.replace("coupling = 0.6667", "coupling = 1e9"),
                "fingers[0].coupling",
            ),
            (
                DOC.replace("mjcf = \"right_hand.xml\"", "mjcf = \"\""),
                "mjcf",
            ),
            (
                DOC.replace("tip_body = \"ff_tip\"", "tip_bod = \"ff_tip\""),
                "tip_bod",
            ),
            (
                DOC.replace(
                    "palm_normal = [1.0, 0.0, 0.0]",
                    "palm_normal = [0.0, 0.0, 0.0]",
                ),
                "palm_normal",
            ),
        ] {
            let e = parse_mjcf_hand(&bad, "allegro.toml").unwrap_err();
            assert!(e.to_string().contains(field), "{field}: {e}");
        }
    }
}
