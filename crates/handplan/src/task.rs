//! The task: which hand, which object, which grasp, what operation, what timing.
//!
//! Read from a TOML task file (`format = "handplan.task/1"`, see the README) or built in code.
//! Every value is checked here, with the file's line in the message, so that the planner sees only
//! sane numbers.

use std::ops::Range;

use serde::Deserialize;
use toml::Spanned;

use crate::error::num;
use crate::hand::MAX_EXTENT_M;
use crate::toml_path::Triple;

use crate::error::{Error, Result};
use crate::motion::{CompoundMotion, ContactModel};
use crate::object::Object;
use crate::taxonomy::{self, GraspType};

mod arm;
mod physics;

pub use arm::{ArmSource, ArmTask, DEFAULT_HOME_DEG};
pub use physics::{PhysicsSetup, PALM_DOWN};

/// The `format` value a task file carries.
pub const TASK_FORMAT: &str = "handplan.task/1";

/// The paper's task: a ball grasped in a planar precision grasp by the four fingers of the BH-4,
/// then turned and shifted in the hand (`tasks/ball.toml`).
pub const BALL_TASK_TOML: &str = include_str!("../../../tasks/ball.toml");

/// The paper's last experiment: the BH-4 on a PUMA560 picks the ball up from a table, turns it
/// in the hand and puts it down elsewhere (`tasks/pick-place.toml`).
pub const PICK_PLACE_TASK_TOML: &str = include_str!("../../../tasks/pick-place.toml");

/// Where the hand comes from.
#[derive(Debug, Clone, PartialEq)]
pub enum HandSource {
    /// A hand built into handplan (`bh4`).
    Builtin(String),
    /// A hand file, relative to the task file's folder unless absolute.
    File(String),
}

/// The grasp type: chosen by the experience method, or given.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum GraspSelection {
    /// Chosen from the object, the hand and the operation ([`taxonomy::choose`]).
    Auto,
    /// Given by the task.
    Given(GraspType),
}

/// The grasp section.
#[derive(Debug, Clone, PartialEq)]
pub struct GraspSpec {
    /// The grasp type.
    pub selection: GraspSelection,
    /// How far each semi-ball stands off the surface in the pre-grasp state (m).
    pub pregrasp_clearance_m: f64,
    /// The height (palm z, m) of the plane of the contacts; chosen by the planner when `None`.
    pub plane_height_m: Option<f64>,
    /// Azimuth (rad, about the palm z axis through the object's centre) of each finger's contact,
    /// in the hand's finger order; each finger's base azimuth when `None`.
    pub finger_azimuths_rad: Option<Vec<f64>>,
    /// The mean grip force of a pressing finger (N): the feed-forward squeeze on top of the
    /// position servos, in physics and in the holding test.
    pub grip_force_n: f64,
}

/// Phase durations, control rate, speed limit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Timing {
    /// Sub-process 1: initial -> pre-grasp (s).
    pub approach_s: f64,
    /// Sub-process 2: pre-grasp -> grasped (s).
    pub grasp_s: f64,
    /// Sub-process 3: grasped -> operated (s).
    pub operate_s: f64,
    /// Sub-process 4: operated -> release -> initial (s).
    pub return_s: f64,
    /// The control rate the plan is sampled at (Hz).
    pub rate_hz: f64,
    /// The largest joint speed allowed anywhere (rad/s).
    pub max_joint_speed_rad_s: f64,
    /// A gait's stroke: the ball turned by the rolling fingers between re-placements (s).
    pub stroke_s: f64,
    /// A gait's re-placement of one finger (unload, lift, transfer, touch down, load) (s).
    pub replace_s: f64,
}

impl Default for Timing {
    fn default() -> Self {
        Timing {
            approach_s: 1.0,
            grasp_s: 0.5,
            operate_s: 1.5,
            return_s: 1.0,
            rate_hz: 100.0,
            max_joint_speed_rad_s: 4.0,
            stroke_s: 1.0,
            replace_s: 1.0,
        }
    }
}

impl Timing {
    /// The whole plan's duration (s).
    pub fn total_s(&self) -> f64 {
        self.approach_s + self.grasp_s + self.operate_s + self.return_s
    }
}

/// A validated task.
#[derive(Debug, Clone, PartialEq)]
pub struct Task {
    /// The hand.
    pub hand: HandSource,
    /// The object at its initial pose.
    pub object: Object,
    /// The grasp.
    pub grasp: GraspSpec,
    /// The compound motion of the held object (eq. 10).
    pub operation: CompoundMotion,
    /// How the fingertips follow that motion (`[operation] contact`; default rolling).
    pub contact: ContactModel,
    /// The object's material and the palm's pose in the world, for physics.
    pub physics: PhysicsSetup,
    /// Timing.
    pub timing: Timing,
    /// The arm the hand is on, picking the object up and putting it down (`[arm]`); `None`:
    /// the palm stays where `[world]` puts it.
    pub arm: Option<ArmTask>,
    /// The table and the obstacles (`[[world.boxes]]`, world frame).
    pub world_boxes: Vec<crate::world::WorldBox>,
}

/// The largest translation (m, per axis) of an in-hand operation: a hand moves what it holds by
/// centimetres; 1e308 would make the rolling integrate without end.
pub const MAX_TRANSLATION_M: f64 = 1.0;

/// The farthest (m, per axis) the palm may be placed in the world.
pub const MAX_WORLD_EXTENT_M: f64 = 1000.0;

/// The most samples a plan may have (memory: about 1 KB each in JSON).
pub const MAX_SAMPLES: f64 = 2.0e6;

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct TaskFile {
    format: Spanned<String>,
    #[serde(default)]
    hand: Option<Spanned<String>>,
    object: Spanned<ObjectFile>,
    #[serde(default)]
    grasp: Option<Spanned<GraspFile>>,
    #[serde(default)]
    operation: Option<Spanned<OperationFile>>,
    #[serde(default)]
    timing: Option<Spanned<TimingFile>>,
    #[serde(default)]
    world: Option<Spanned<physics::WorldFile>>,
    #[serde(default)]
    arm: Option<Spanned<arm::ArmFile>>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct ObjectFile {
    shape: Spanned<String>,
    radius_m: Option<Spanned<f64>>,
    length_m: Option<Spanned<f64>>,
    size_m: Option<Spanned<Triple>>,
    center_m: Spanned<Triple>,
    rpy_deg: Option<Spanned<Triple>>,
    rpy_rad: Option<Spanned<Triple>>,
    mass_kg: Option<Spanned<f64>>,
    friction: Option<Spanned<f64>>,
    restitution: Option<Spanned<f64>>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct GraspFile {
    #[serde(rename = "type")]
    /// `auto`, a Cutkosky number or a name: read as any value, so that a wrong kind of value gets
    /// a message saying what to give.
    kind: Option<Spanned<toml::Value>>,
    pregrasp_clearance_m: Option<Spanned<f64>>,
    plane_height_m: Option<Spanned<f64>>,
    finger_azimuths_deg: Option<Spanned<Vec<f64>>>,
    finger_azimuths_rad: Option<Spanned<Vec<f64>>>,
    grip_force_n: Option<Spanned<f64>>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct OperationFile {
    translation_m: Option<Spanned<Triple>>,
    rotation_xyz_rad: Option<Spanned<Triple>>,
    rotation_xyz_deg: Option<Spanned<Triple>>,
    base_point_m: Option<Spanned<Triple>>,
    contact: Option<Spanned<String>>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct TimingFile {
    approach_s: Option<Spanned<f64>>,
    grasp_s: Option<Spanned<f64>>,
    operate_s: Option<Spanned<f64>>,
    return_s: Option<Spanned<f64>>,
    rate_hz: Option<Spanned<f64>>,
    max_joint_speed_rad_s: Option<Spanned<f64>>,
    stroke_s: Option<Spanned<f64>>,
    replace_s: Option<Spanned<f64>>,
}

struct Context<'a> {
    text: &'a str,
    source_name: &'a str,
}

impl Context<'_> {
    fn error(&self, span: Option<Range<usize>>, field: &str, reason: String) -> Error {
        let line = span.map(|s| crate::toml_path::line_of(self.text, s.start));
        Error::InvalidTask {
            source_name: self.source_name.to_string(),
            line,
            field: field.to_string(),
            reason,
        }
    }

    /// A number that must be finite and satisfy `ok`, else an error with `rule`.
    fn number(
        &self,
        value: Option<&Spanned<f64>>,
        field: &str,
        default: f64,
        ok: impl Fn(f64) -> bool,
        rule: &str,
    ) -> Result<f64> {
        let Some(v) = value else {
            return Ok(default);
        };
        let x = *v.get_ref();
        if !x.is_finite() || !ok(x) {
            return Err(self.error(Some(v.span()), field, format!("is {}; {rule}", num(x))));
        }
        Ok(x)
    }

    /// Three finite numbers, each at most `limit` in size (in the field's unit).
    fn vector(&self, value: &Spanned<Triple>, field: &str, limit: f64) -> Result<[f64; 3]> {
        let v = value.get_ref().0;
        if v.iter().any(|x| !(x.is_finite() && x.abs() <= limit)) {
            return Err(self.error(
                Some(value.span()),
                field,
                format!(
                    "is [{}, {}, {}]; give three finite numbers, each within [-{limit}, {limit}]",
                    num(v[0]),
                    num(v[1]),
                    num(v[2])
                ),
            ));
        }
        Ok(v)
    }
}

impl Task {
    /// The paper's ball task (`tasks/ball.toml`).
    pub fn ball() -> Task {
        // The embedded file is checked by this crate's tests; failing here is a build defect.
        Task::from_toml_str(BALL_TASK_TOML, "built-in ball task").expect("tasks/ball.toml is valid")
    }

    /// The pick-and-place of the BH-4 on the PUMA560 (`tasks/pick-place.toml`).
    pub fn pick_place() -> Task {
        // The embedded file is checked by this crate's tests; failing here is a build defect.
        Task::from_toml_str(PICK_PLACE_TASK_TOML, "built-in pick-and-place task")
            .expect("tasks/pick-place.toml is valid")
    }

    /// Parses and validates a task file; `source_name` names it in error messages.
    pub fn from_toml_str(text: &str, source_name: &str) -> Result<Task> {
        let cx = Context { text, source_name };
        let file: TaskFile = toml::from_str(text).map_err(|e| {
            let located = crate::toml_path::locate(text, &e);
            Error::InvalidTask {
                source_name: source_name.to_string(),
                line: located.line,
                field: located.field,
                reason: located.reason,
            }
        })?;
        if file.format.get_ref() != TASK_FORMAT {
            return Err(cx.error(
                Some(file.format.span()),
                "format",
                format!(
                    "is `{}`; this handplan reads `{TASK_FORMAT}`",
                    file.format.get_ref()
                ),
            ));
        }
        let hand = match &file.hand {
            None => HandSource::Builtin("bh4".to_string()),
            Some(h) if h.get_ref() == "bh4" => HandSource::Builtin("bh4".to_string()),
            Some(h) if h.get_ref().trim().is_empty() => {
                return Err(cx.error(
                    Some(h.span()),
                    "hand",
                    "is empty; give `bh4` or a hand file path".to_string(),
                ))
            }
            Some(h) => HandSource::File(h.get_ref().clone()),
        };
        let object = parse_object(&cx, &file.object)?;
        let grasp = parse_grasp(&cx, file.grasp.as_ref())?;
        let operation = parse_operation(&cx, file.operation.as_ref(), &object)?;
        let contact = parse_contact(&cx, file.operation.as_ref())?;
        let timing = parse_timing(&cx, file.timing.as_ref())?;
        let o = file.object.get_ref();
        let physics = physics::parse(
            &cx,
            physics::Material {
                mass_kg: o.mass_kg.as_ref(),
                friction: o.friction.as_ref(),
                restitution: o.restitution.as_ref(),
            },
            file.world.as_ref(),
        )?;
        let world_boxes = match &file.world {
            Some(w) => arm::parse_boxes(&cx, &w.get_ref().boxes)?,
            None => Vec::new(),
        };
        let arm = match &file.arm {
            Some(a) => {
                if let Some(w) = &file.world {
                    let w = w.get_ref();
                    let placed = [
                        ("world.palm_xyz_m", w.palm_xyz_m.as_ref()),
                        ("world.palm_rpy_deg", w.palm_rpy_deg.as_ref()),
                        ("world.palm_rpy_rad", w.palm_rpy_rad.as_ref()),
                    ];
                    if let Some((field, v)) = placed.iter().find_map(|(f, v)| v.map(|v| (f, v))) {
                        return Err(cx.error(
                            Some(v.span()),
                            field,
                            "places the palm, which the [arm] moves; remove it (the arm's \
                             pick_m and place_m say where the object is)"
                                .into(),
                        ));
                    }
                }
                Some(arm::parse_arm(&cx, a)?)
            }
            None => None,
        };
        Ok(Task {
            hand,
            object,
            grasp,
            operation,
            contact,
            physics,
            timing,
            arm,
            world_boxes,
        })
    }
}

fn parse_object(cx: &Context<'_>, object: &Spanned<ObjectFile>) -> Result<Object> {
    let o = object.get_ref();
    let shape = o.shape.get_ref().as_str();
    // A size every shape's fields share the rule of: positive, under a metre.
    let size = |value: Option<&Spanned<f64>>, field: &str, what: &str| -> Result<f64> {
        let value = value.ok_or_else(|| {
            cx.error(
                Some(object.span()),
                field,
                format!("is missing; a {shape} needs its {what}"),
            )
        })?;
        cx.number(
            Some(value),
            field,
            0.0,
            |r| r > 0.0 && r < 1.0,
            "give a size between 0 and 1 m",
        )
    };
    // Fields of the other shapes are an error, not silently ignored.
    let refuse = |present: bool, field: &str, span: Option<std::ops::Range<usize>>| {
        if present {
            Err(cx.error(
                span.or(Some(object.span())),
                field,
                format!("is not a field of a {shape}; remove it"),
            ))
        } else {
            Ok(())
        }
    };
    let center_m = cx.vector(&o.center_m, "object.center_m", MAX_EXTENT_M)?;
    let orientation = || -> Result<[f64; 3]> {
        match (&o.rpy_rad, &o.rpy_deg) {
            (Some(_), Some(deg)) => Err(cx.error(
                Some(deg.span()),
                "object.rpy_deg",
                "both rpy_rad and rpy_deg are given; keep one".to_string(),
            )),
            (Some(rad), None) => cx.vector(rad, "object.rpy_rad", 4.0 * std::f64::consts::PI),
            (None, Some(deg)) => Ok(cx
                .vector(deg, "object.rpy_deg", 720.0)?
                .map(f64::to_radians)),
            (None, None) => Ok([0.0; 3]),
        }
    };
    match shape {
        "sphere" => {
            refuse(
                o.length_m.is_some(),
                "object.length_m",
                o.length_m.as_ref().map(|v| v.span()),
            )?;
            refuse(
                o.size_m.is_some(),
                "object.size_m",
                o.size_m.as_ref().map(|v| v.span()),
            )?;
            let turned = o.rpy_deg.as_ref().or(o.rpy_rad.as_ref());
            refuse(turned.is_some(), "object.rpy_deg", turned.map(|v| v.span()))?;
            Ok(Object::Sphere {
                radius_m: size(o.radius_m.as_ref(), "object.radius_m", "radius")?,
                center_m,
            })
        }
        "cylinder" => {
            refuse(
                o.size_m.is_some(),
                "object.size_m",
                o.size_m.as_ref().map(|v| v.span()),
            )?;
            Ok(Object::Cylinder {
                radius_m: size(o.radius_m.as_ref(), "object.radius_m", "radius")?,
                length_m: size(o.length_m.as_ref(), "object.length_m", "length")?,
                center_m,
                rpy_rad: orientation()?,
            })
        }
        "box" => {
            refuse(
                o.radius_m.is_some(),
                "object.radius_m",
                o.radius_m.as_ref().map(|v| v.span()),
            )?;
            refuse(
                o.length_m.is_some(),
                "object.length_m",
                o.length_m.as_ref().map(|v| v.span()),
            )?;
            let sizes = o.size_m.as_ref().ok_or_else(|| {
                cx.error(
                    Some(object.span()),
                    "object.size_m",
                    "is missing; a box needs its three edge lengths".to_string(),
                )
            })?;
            let size_m = cx.vector(sizes, "object.size_m", 1.0)?;
            if size_m.iter().any(|&s| s <= 0.0) {
                return Err(cx.error(
                    Some(sizes.span()),
                    "object.size_m",
                    format!(
                        "is [{}, {}, {}]; give three edge lengths between 0 and 1 m",
                        num(size_m[0]),
                        num(size_m[1]),
                        num(size_m[2])
                    ),
                ));
            }
            Ok(Object::Box {
                size_m,
                center_m,
                rpy_rad: orientation()?,
            })
        }
        other => Err(cx.error(
            Some(o.shape.span()),
            "object.shape",
            format!("is `{other}`; handplan plans `sphere`, `cylinder` and `box`"),
        )),
    }
}

/// The largest mean grip force (N) a plan or a task may ask of a finger.
pub const MAX_GRIP_FORCE_N: f64 = 100.0;

/// The grip of a task that says none (N per finger, on average).
pub const DEFAULT_GRIP_FORCE_N: f64 = 1.0;

fn parse_grasp(cx: &Context<'_>, grasp: Option<&Spanned<GraspFile>>) -> Result<GraspSpec> {
    let mut spec = GraspSpec {
        selection: GraspSelection::Auto,
        pregrasp_clearance_m: 0.015,
        plane_height_m: None,
        finger_azimuths_rad: None,
        grip_force_n: DEFAULT_GRIP_FORCE_N,
    };
    let Some(grasp) = grasp else {
        return Ok(spec);
    };
    let g = grasp.get_ref();
    if let Some(kind) = &g.kind {
        let key = match kind.get_ref() {
            toml::Value::Integer(id) => id.to_string(),
            toml::Value::String(name) => name.clone(),
            other => {
                return Err(cx.error(
                    Some(kind.span()),
                    "grasp.type",
                    format!(
                        "is {} ({other}); give `auto`, a whole number 1-16 or a name such as \
                         \"precision sphere\" or \"tripod\"",
                        other.type_str()
                    ),
                ))
            }
        };
        spec.selection = if key.trim().eq_ignore_ascii_case("auto") {
            GraspSelection::Auto
        } else {
            let found = taxonomy::find(&key).ok_or_else(|| {
                cx.error(
                    Some(kind.span()),
                    "grasp.type",
                    format!(
                        "`{key}` is not in Cutkosky's taxonomy; give `auto`, a number 1-16 or a \
                         name such as `precision sphere` or `tripod`"
                    ),
                )
            })?;
            GraspSelection::Given(found)
        };
    }
    spec.pregrasp_clearance_m = cx.number(
        g.pregrasp_clearance_m.as_ref(),
        "grasp.pregrasp_clearance_m",
        spec.pregrasp_clearance_m,
        |c| (0.0..=0.1).contains(&c),
        "give a clearance between 0 and 0.1 m",
    )?;
    spec.grip_force_n = cx.number(
        g.grip_force_n.as_ref(),
        "grasp.grip_force_n",
        spec.grip_force_n,
        |f| (0.0..=MAX_GRIP_FORCE_N).contains(&f),
        "give a mean grip force per finger between 0 and 100 N",
    )?;
    if let Some(h) = &g.plane_height_m {
        spec.plane_height_m = Some(cx.number(
            Some(h),
            "grasp.plane_height_m",
            0.0,
            |h| h.abs() <= MAX_EXTENT_M,
            "give the plane's height in metres, within 10 m of the palm",
        )?);
    }
    let azimuths = match (&g.finger_azimuths_rad, &g.finger_azimuths_deg) {
        (Some(_), Some(deg)) => {
            return Err(cx.error(
                Some(deg.span()),
                "grasp.finger_azimuths_deg",
                "both finger_azimuths_rad and finger_azimuths_deg are given; keep one".to_string(),
            ))
        }
        (Some(rad), None) => Some((rad, 1.0, "grasp.finger_azimuths_rad")),
        (None, Some(deg)) => Some((deg, 1f64.to_radians(), "grasp.finger_azimuths_deg")),
        (None, None) => None,
    };
    if let Some((values, scale, field)) = azimuths {
        let turns = 2.0 * std::f64::consts::TAU;
        if let Some(a) = values
            .get_ref()
            .iter()
            .find(|a| !(a.is_finite() && (*a * scale).abs() <= turns))
        {
            return Err(cx.error(
                Some(values.span()),
                field,
                format!(
                    "holds {}, which is not a finite angle within two turns",
                    num(*a)
                ),
            ));
        }
        spec.finger_azimuths_rad = Some(values.get_ref().iter().map(|a| a * scale).collect());
    }
    Ok(spec)
}

fn parse_operation(
    cx: &Context<'_>,
    operation: Option<&Spanned<OperationFile>>,
    object: &Object,
) -> Result<CompoundMotion> {
    let mut motion = CompoundMotion {
        translation_m: [0.0; 3],
        rotation_xyz_rad: [0.0; 3],
        base_point_m: object.center().to_array(),
    };
    let Some(operation) = operation else {
        return Ok(motion);
    };
    let o = operation.get_ref();
    if let Some(t) = &o.translation_m {
        motion.translation_m = cx.vector(t, "operation.translation_m", MAX_TRANSLATION_M)?;
    }
    match (&o.rotation_xyz_rad, &o.rotation_xyz_deg) {
        (Some(_), Some(deg)) => {
            return Err(cx.error(
                Some(deg.span()),
                "operation.rotation_xyz_deg",
                "both rotation_xyz_rad and rotation_xyz_deg are given; keep one".to_string(),
            ))
        }
        (Some(rad), None) => {
            motion.rotation_xyz_rad =
                cx.vector(rad, "operation.rotation_xyz_rad", std::f64::consts::PI)?
        }
        (None, Some(deg)) => {
            motion.rotation_xyz_rad = cx
                .vector(deg, "operation.rotation_xyz_deg", 180.0)?
                .map(f64::to_radians)
        }
        (None, None) => {}
    }
    let limit = std::f64::consts::PI;
    if motion.rotation_xyz_rad.iter().any(|a| a.abs() > limit) {
        let span = o
            .rotation_xyz_rad
            .as_ref()
            .map(Spanned::span)
            .or(o.rotation_xyz_deg.as_ref().map(Spanned::span));
        return Err(cx.error(
            span,
            "operation.rotation_xyz",
            format!(
                "{:?} rad: each angle must lie within [-pi, pi] (180 deg)",
                motion.rotation_xyz_rad
            ),
        ));
    }
    if let Some(b) = &o.base_point_m {
        motion.base_point_m = cx.vector(b, "operation.base_point_m", MAX_EXTENT_M)?;
    }
    Ok(motion)
}

fn parse_contact(
    cx: &Context<'_>,
    operation: Option<&Spanned<OperationFile>>,
) -> Result<ContactModel> {
    let Some(contact) = operation.and_then(|o| o.get_ref().contact.as_ref()) else {
        return Ok(ContactModel::default());
    };
    match contact.get_ref().as_str() {
        "rolling" => Ok(ContactModel::Rolling),
        "fixed" => Ok(ContactModel::Fixed),
        other => Err(cx.error(
            Some(contact.span()),
            "operation.contact",
            format!(
                "{other:?} is not a contact model; use \"rolling\" (the tips roll on the object, \
                 the default) or \"fixed\" (the paper's eq. 11)"
            ),
        )),
    }
}

fn parse_timing(cx: &Context<'_>, timing: Option<&Spanned<TimingFile>>) -> Result<Timing> {
    let mut t = Timing::default();
    let Some(timing) = timing else {
        return Ok(t);
    };
    let f = timing.get_ref();
    let duration = |v: &Option<Spanned<f64>>, field: &str, default: f64| {
        cx.number(
            v.as_ref(),
            field,
            default,
            |d| d > 0.0 && d <= 600.0,
            "give a duration between 0 and 600 s",
        )
    };
    t.approach_s = duration(&f.approach_s, "timing.approach_s", t.approach_s)?;
    t.grasp_s = duration(&f.grasp_s, "timing.grasp_s", t.grasp_s)?;
    t.operate_s = duration(&f.operate_s, "timing.operate_s", t.operate_s)?;
    t.return_s = duration(&f.return_s, "timing.return_s", t.return_s)?;
    t.stroke_s = duration(&f.stroke_s, "timing.stroke_s", t.stroke_s)?;
    t.replace_s = duration(&f.replace_s, "timing.replace_s", t.replace_s)?;
    t.rate_hz = cx.number(
        f.rate_hz.as_ref(),
        "timing.rate_hz",
        t.rate_hz,
        |r| (1.0..=100_000.0).contains(&r),
        "give a control rate between 1 and 100000 Hz",
    )?;
    t.max_joint_speed_rad_s = cx.number(
        f.max_joint_speed_rad_s.as_ref(),
        "timing.max_joint_speed_rad_s",
        t.max_joint_speed_rad_s,
        |v| v > 0.0,
        "give a positive speed limit in rad/s",
    )?;
    if t.total_s() * t.rate_hz > MAX_SAMPLES {
        return Err(cx.error(
            f.rate_hz
                .as_ref()
                .map(Spanned::span)
                .or(Some(timing.span())),
            "timing.rate_hz",
            format!(
                "{} s at {} Hz is {:.0} samples, more than the {MAX_SAMPLES:.0} a plan may hold; \
                 lower the rate or shorten the phases",
                t.total_s(),
                t.rate_hz,
                t.total_s() * t.rate_hz
            ),
        ));
    }
    Ok(t)
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn the_ball_task_parses() {
        let task = Task::ball();
        assert_eq!(task.hand, HandSource::Builtin("bh4".into()));
        assert!(matches!(task.object, Object::Sphere { radius_m, .. } if radius_m > 0.02));
    }

    fn err_of(text: &str) -> String {
        Task::from_toml_str(text, "t.toml").unwrap_err().to_string()
    }

    #[test]
    fn cylinders_and_boxes_are_read_with_their_sizes_and_pose() {
        let tasks = concat!(env!("CARGO_MANIFEST_DIR"), "/../../tasks/");
        let read = |name: &str| {
            let path = format!("{tasks}{name}.toml");
            Task::from_toml_str(&std::fs::read_to_string(&path).unwrap(), &path).unwrap()
        };
        assert!(matches!(
            read("box").object,
            Object::Box {
                size_m: [0.05, 0.04, 0.06],
                ..
            }
        ));
        assert!(matches!(
            read("cylinder").object,
            Object::Cylinder {
                radius_m: 0.025,
                length_m: 0.08,
                ..
            }
        ));
        let bare = "format = \"handplan.task/1\"\n[object]\ncenter_m = [0.0, 0.0, 0.1]\n";
        let turned = Task::from_toml_str(
            &format!("{bare}shape = \"box\"\nsize_m = [0.05, 0.04, 0.06]\nrpy_deg = [0, 0, 90]\n"),
            "t.toml",
        )
        .unwrap();
        let x = turned.object.orientation() * glam::DVec3::X;
        assert!((x - glam::DVec3::Y).length() < 1e-12);
        // Bad sizes and fields of another shape are named.
        for (text, field) in [
            (
                "shape = \"box\"\nsize_m = [0.05, 0.0, 0.06]\n",
                "object.size_m",
            ),
            ("shape = \"box\"\n", "object.size_m"),
            (
                "shape = \"box\"\nsize_m = [0.05, 0.04, 0.06]\nradius_m = 0.02\n",
                "object.radius_m",
            ),
            ("shape = \"cylinder\"\nradius_m = 0.02\n", "object.length_m"),
            (
                "shape = \"cylinder\"\nradius_m = 0.02\nlength_m = -1\n",
                "object.length_m",
            ),
            (
                "shape = \"cylinder\"\nradius_m = 0.02\nlength_m = 0.1\nrpy_deg = [0, 0, 1e9]\n",
                "object.rpy_deg",
            ),
            (
                "shape = \"sphere\"\nradius_m = 0.02\nlength_m = 0.1\n",
                "object.length_m",
            ),
            (
                "shape = \"sphere\"\nradius_m = 0.02\nrpy_deg = [0, 0, 0]\n",
                "object.rpy_deg",
            ),
            ("shape = \"cone\"\n", "object.shape"),
        ] {
            let e = err_of(&format!("{bare}{text}"));
            assert!(e.contains(field), "{text}: {e}");
        }
    }

    #[test]
    fn bad_values_name_line_and_field() {
        let base = BALL_TASK_TOML;
        let bad = base.replacen("radius_m = ", "radius_m = -", 1);
        let line = bad
            .lines()
            .position(|l| l.contains("radius_m = -"))
            .unwrap()
            + 1;
        let e = err_of(&bad);
        assert!(
            e.starts_with(&format!("t.toml:{line}: field `object.radius_m`")),
            "{e}"
        );
        let e = err_of(&format!("{base}\n[extra]\nx = 1\n"));
        assert!(e.contains("extra"), "{e}");
        let e = err_of(&base.replacen("rate_hz = ", "rate_hz = -", 1));
        assert!(e.contains("timing.rate_hz"), "{e}");
        let e = err_of(&base.replacen("shape = \"sphere\"", "shape = \"cube\"", 1));
        assert!(e.contains("object.shape") && e.contains("cube"), "{e}");
        let e = err_of("format = \"handplan.task/1\"\n[object]\nshape = \"sphere\"\nradius_m = 0.03\ncenter_m = [0, 0]\n");
        assert!(e.contains("center_m") || e.contains("t.toml:5"), "{e}");
        let e = err_of(&base.replacen("type = ", "type = \"fist\" #", 1));
        assert!(e.contains("grasp.type") && e.contains("Cutkosky"), "{e}");
    }

    #[test]
    fn physics_setup_defaults_and_sections() {
        // The ball task spells out the defaults (right angles in degrees are exact).
        let defaults = PhysicsSetup::default();
        assert_eq!(Task::ball().physics, defaults);
        // Without the sections: exactly the defaults.
        let bare = "format = \"handplan.task/1\"\n[object]\nshape = \"sphere\"\nradius_m = 0.03\ncenter_m = [0.0, 0.0, 0.1]\n";
        assert_eq!(
            Task::from_toml_str(bare, "t.toml").unwrap().physics,
            defaults
        );
        let text = BALL_TASK_TOML
            .replacen("mass_kg = 0.1", "mass_kg = 0.25", 1)
            .replacen("friction = 1.0", "friction = 0.6", 1)
            .replacen("restitution = 0.0", "restitution = 0.1", 1)
            .replacen(
                "palm_xyz_m = [0.0, 0.0, 0.0]",
                "palm_xyz_m = [0.1, 0.2, 0.3]",
                1,
            )
            .replacen(
                "palm_rpy_deg = [180.0, 0.0, 0.0]",
                "palm_rpy_deg = [0, 0, 90]",
                1,
            );
        let task = Task::from_toml_str(&text, "t.toml").unwrap();
        let p = task.physics;
        assert_eq!(
            (p.object_mass_kg, p.object_friction, p.object_restitution),
            (0.25, 0.6, 0.1)
        );
        let pose = crate::hand::pose_from_row_major(&p.world_from_palm).unwrap();
        assert!((pose.translation - glam::DVec3::new(0.1, 0.2, 0.3)).length() < 1e-15);
        // Yaw 90 deg: the palm's x is the world's y.
        assert!((pose.transform_vector(glam::DVec3::X) - glam::DVec3::Y).length() < 1e-15);
    }

    #[test]
    fn bad_physics_values_name_line_field_and_fix() {
        let bad = BALL_TASK_TOML.replacen("mass_kg = 0.1", "mass_kg = -1.0", 1);
        let line = bad.lines().position(|l| l.contains("mass_kg")).unwrap() + 1;
        let e = err_of(&bad);
        assert!(
            e.starts_with(&format!("t.toml:{line}: field `object.mass_kg`")) && e.contains("kg"),
            "{e}"
        );
        let e = err_of(&BALL_TASK_TOML.replacen("restitution = 0.0", "restitution = 2.0", 1));
        assert!(
            e.contains("object.restitution") && e.contains("between 0"),
            "{e}"
        );
        let e = err_of(&BALL_TASK_TOML.replacen(
            "palm_rpy_deg = [180.0, 0.0, 0.0]",
            "palm_rpy_deg = [0, 0, 0]\npalm_rpy_rad = [0, 0, 0]",
            1,
        ));
        assert!(
            e.contains("world.palm_rpy_deg") && e.contains("keep one"),
            "{e}"
        );
        let e = err_of(&BALL_TASK_TOML.replacen("[world]", "[world]\npalm_pose = 1", 1));
        assert!(e.contains("palm_pose"), "{e}");
    }

    proptest! {
        /// The written-out palm rotation is the product Rz(yaw) Ry(pitch) Rx(roll), a rotation.
        #[test]
        fn palm_rpy_is_the_urdf_rotation(rpy in prop::array::uniform3(-4.0f64..4.0)) {
            let text = BALL_TASK_TOML.replacen(
                "palm_rpy_deg = [180.0, 0.0, 0.0]",
                &format!("palm_rpy_rad = [{:?}, {:?}, {:?}]", rpy[0], rpy[1], rpy[2]),
                1,
            );
            let m = Task::from_toml_str(&text, "t.toml").unwrap().physics.world_from_palm;
            let [roll, pitch, yaw] = rpy;
            let q = glam::DQuat::from_euler(glam::EulerRot::ZYX, yaw, pitch, roll);
            let expected = glam::DMat3::from_quat(q);
            for i in 0..3 {
                for j in 0..3 {
                    prop_assert!((m[i][j] - expected.col(j)[i]).abs() < 1e-14, "{m:?}");
                }
            }
            prop_assert!(crate::hand::pose_from_row_major(&m).is_some());
        }

        #[test]
        fn arbitrary_text_never_panics(text in "\\PC*") {
            let _ = Task::from_toml_str(&text, "fuzz.toml");
        }

        #[test]
        fn arbitrary_numbers_are_values_or_typed_errors(
            radius in prop_oneof![any::<f64>(), -1.0f64..1.0],
            rate in prop_oneof![any::<f64>(), Just(0.0), Just(1e9), 1.0f64..2000.0],
            speed in any::<f64>(),
            angle in any::<f64>(),
        ) {
            let text = format!(
                "format = \"handplan.task/1\"\n[object]\nshape = \"sphere\"\nradius_m = {radius:?}\ncenter_m = [0.0, 0.0, 0.12]\n[operation]\nrotation_xyz_rad = [0.0, 0.0, {angle:?}]\n[timing]\nrate_hz = {rate:?}\nmax_joint_speed_rad_s = {speed:?}\n"
            );
            match Task::from_toml_str(&text.replace("NaN", "nan"), "p.toml") {
                Ok(task) => {
                    prop_assert!(task.timing.rate_hz >= 1.0 && task.timing.max_joint_speed_rad_s > 0.0);
                }
                Err(e) => prop_assert!(matches!(e, Error::InvalidTask { .. }), "{e:?}"),
            }
        }
    }
}
