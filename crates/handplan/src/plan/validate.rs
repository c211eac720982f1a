//! Reading a plan back: the text to a [`Plan`] with every fault named by its field path, then one
//! validation that every command reading a plan shares (check, simulate, view, plot), so that
//! none of them indexes or draws a plan that another would refuse.

use glam::DVec3;
use serde::Deserialize;

use super::{Plan, PLAN_FORMAT, PLAN_FORMAT_ARM, PLAN_FORMAT_V1};
use crate::error::{num, shown, Error, Result};
use crate::finger::JOINT_NAMES;
use crate::hand::{pose_from_row_major, Hand, MAX_EXTENT_M};
use crate::object::Object;

/// How far (rad) a joint of a plan read back may lie outside its range: rounding only.
pub const PLAN_JOINT_TOLERANCE_RAD: f64 = 1e-6;

/// How far (m) a sample's `tip_m` may lie from the forward kinematics of its joints.
pub const PLAN_TIP_TOLERANCE_M: f64 = 1e-6;

pub use crate::task::MAX_GRIP_FORCE_N;

/// The control rates (Hz) a plan may have, as in a task file.
pub const PLAN_RATE_RANGE_HZ: (f64, f64) = (1.0, 100_000.0);

impl Plan {
    /// Reads a plan file's text (`source_name` names it in messages): JSON of the `handplan.plan/1`
    /// format, each field of the right kind (an error names its path, such as
    /// `samples[3].fingers[0].joints_rad`), then [`Plan::validate`]. Returns the plan and the
    /// hand it embeds.
    ///
    /// ```
    /// use handplan::{plan::Plan, planner::plan, task::Task, Hand};
    /// let written = serde_json::to_string(&plan(&Task::ball(), &Hand::bh4()).unwrap()).unwrap();
    /// let (read, hand) = Plan::from_json_str(&written, "plan.json").unwrap();
    /// assert_eq!(hand.fingers.len(), read.samples[0].fingers.len());
    /// let broken = written.replacen("\"rate_hz\":100.0", "\"rate_hz\":-100.0", 1);
    /// let error = Plan::from_json_str(&broken, "plan.json").unwrap_err();
    /// assert!(error.to_string().contains("rate_hz"), "{error}");
    /// ```
    pub fn from_json_str(text: &str, source_name: &str) -> Result<(Plan, Hand)> {
        let invalid = |field: String, reason: String| Error::InvalidPlan {
            source_name: source_name.to_string(),
            field,
            reason,
        };
        if !text.trim_start().starts_with('{') {
            return Err(invalid(
                "(document)".into(),
                "is not a JSON object; give a plan file written by `handplan plan` (its `format` \
                 is `handplan.plan/1`)"
                    .into(),
            ));
        }
        // The format first, so that another file gets a message about what it is, not about
        // its first field that a plan lacks.
        #[derive(Deserialize)]
        struct Head {
            format: Option<serde_json::Value>,
        }
        let head: Head = serde_json::from_str(text).map_err(|e| {
            invalid(
                "(document)".into(),
                format!(
                    "line {}: not JSON ({e}); give a plan file written by `handplan plan`",
                    e.line()
                ),
            )
        })?;
        match head.format {
            Some(serde_json::Value::String(f))
                if f == PLAN_FORMAT || f == PLAN_FORMAT_V1 || f == PLAN_FORMAT_ARM => {}
            Some(serde_json::Value::String(f))
                if f == super::chain::CHAIN_PLAN_FORMAT
                    || f == super::chain::CHAIN_PLAN_FORMAT_V1 =>
            {
                return Err(invalid(
                    "format".into(),
                    format!(
                        "is `{f}`, a chain hand's grasp (`handplan grasp`): `check`, `view`, \
                         `plot` and `simulate --plan` read it; this reader takes `handplan plan`'s \
                         plans"
                    ),
                ))
            }
            other => {
                return Err(invalid(
                    "format".into(),
                    format!(
                        "is {}; give a `{PLAN_FORMAT}` (or `{PLAN_FORMAT_ARM}`, \
                         `{PLAN_FORMAT_V1}`) file written by `handplan plan`",
                        other.map_or("missing".to_string(), |f| shown(&f.to_string()))
                    ),
                ))
            }
        }
        let mut deserializer = serde_json::Deserializer::from_str(text);
        let mut plan: Plan = serde_path_to_error::deserialize(&mut deserializer).map_err(|e| {
            let path = e.path().to_string();
            let inner = e.into_inner();
            invalid(
                if path == "." {
                    "(document)".into()
                } else {
                    path
                },
                format!("line {}: {inner}", inner.line()),
            )
        })?;
        plan.upgrade();
        let hand = plan.validate(source_name)?;
        Ok((plan, hand))
    }

    /// Checks that a plan is consistent with itself and with the hand it embeds, and returns
    /// that hand: the hand model valid; the object's size, the rate, the phases, the targets
    /// and the physics setup in range; every sample at an increasing time inside the phases,
    /// with one finger per hand finger, each joint inside its range (by
    /// [`PLAN_JOINT_TOLERANCE_RAD`]), each `tip_m` the forward kinematics of its joints (to
    /// [`PLAN_TIP_TOLERANCE_M`]) and a rigid object pose. The error names the first fault.
    pub fn validate(&self, source_name: &str) -> Result<Hand> {
        let invalid = |field: String, reason: String| Error::InvalidPlan {
            source_name: source_name.to_string(),
            field,
            reason,
        };
        let pair = |(field, reason): (String, String)| invalid(field, reason);
        let hand = Hand::from_model(&self.hand, "from the plan file").map_err(|e| match e {
            Error::InvalidHand { field, reason, .. } => invalid(format!("hand.{field}"), reason),
            other => other,
        })?;
        let fingers = hand.fingers.len();

        let size = |field: &str, value: f64| {
            if value.is_finite() && value > 0.0 && value < 1.0 {
                Ok(())
            } else {
                Err(invalid(
                    format!("object.{field}"),
                    format!(
                        "is {} m; an object's sizes lie between 0 and 1 m",
                        num(value)
                    ),
                ))
            }
        };
        let center_m = match self.object {
            Object::Sphere { radius_m, center_m } => {
                size("radius_m", radius_m)?;
                center_m
            }
            Object::Cylinder {
                radius_m,
                length_m,
                center_m,
                rpy_rad,
            } => {
                size("radius_m", radius_m)?;
                size("length_m", length_m)?;
                finite_within("object.rpy_rad", &rpy_rad, 4.0 * std::f64::consts::PI)
                    .map_err(pair)?;
                center_m
            }
            Object::Box {
                size_m,
                center_m,
                rpy_rad,
            } => {
                for (k, s) in size_m.iter().enumerate() {
                    size(&format!("size_m[{k}]"), *s)?;
                }
                finite_within("object.rpy_rad", &rpy_rad, 4.0 * std::f64::consts::PI)
                    .map_err(pair)?;
                center_m
            }
        };
        finite_within("object.center_m", &center_m, MAX_EXTENT_M).map_err(pair)?;

        let (low, high) = PLAN_RATE_RANGE_HZ;
        if !(self.rate_hz.is_finite() && self.rate_hz >= low && self.rate_hz <= high) {
            return Err(invalid(
                "rate_hz".into(),
                format!(
                    "is {} Hz; a plan's control rate lies between {low} and {high} Hz",
                    num(self.rate_hz)
                ),
            ));
        }

        self.validate_phases().map_err(pair)?;

        for (name, list) in [
            ("contacts_m", &self.contacts_m),
            ("pregrasp_m", &self.pregrasp_m),
        ] {
            if list.len() != fingers {
                return Err(invalid(
                    name.into(),
                    format!("has {} entries for a hand of {fingers} fingers", list.len()),
                ));
            }
            for (i, point) in list.iter().enumerate() {
                if let Some(p) = point {
                    finite_within(&format!("{name}[{i}]"), p, MAX_EXTENT_M).map_err(pair)?;
                }
            }
        }
        for (i, name) in self.grasp.fingers.iter().enumerate() {
            if !hand.fingers.iter().any(|m| m.finger.name() == name) {
                return Err(invalid(
                    format!("grasp.fingers[{i}]"),
                    format!("`{}` is not a finger of the plan's hand", shown(name)),
                ));
            }
        }
        for (field, value) in [
            ("grasp.plane_elevation_rad", self.grasp.plane_elevation_rad),
            ("grasp.plane_height_m", self.grasp.plane_height_m),
        ] {
            finite_within(field, &[value], MAX_EXTENT_M).map_err(pair)?;
        }
        if pose_from_row_major(&self.operation.matrix).is_none() {
            return Err(invalid(
                "operation.matrix".into(),
                "is not a rigid transform (rotation orthonormal with det +1, last row 0 0 0 1)"
                    .into(),
            ));
        }
        self.validate_physics().map_err(pair)?;
        self.validate_schedule(fingers).map_err(pair)?;
        self.validate_samples(&hand).map_err(pair)?;
        self.validate_arm(source_name).map_err(pair)?;
        Ok(hand)
    }

    /// The arm's model valid, the world's boxes sane, and every sample with the arm's joints
    /// (inside their ranges) exactly when the plan has an arm.
    fn validate_arm(&self, source_name: &str) -> std::result::Result<(), (String, String)> {
        for (i, b) in self.world.iter().enumerate() {
            finite_within(&format!("world[{i}].center_m"), &b.center_m, 100.0)?;
            finite_within(&format!("world[{i}].size_m"), &b.size_m, 100.0)?;
            if b.size_m.iter().any(|&s| s <= 0.0) {
                return Err((
                    format!("world[{i}].size_m"),
                    "give three sizes > 0 (m)".into(),
                ));
            }
        }
        let Some(plan_arm) = &self.arm else {
            return match self.samples.iter().position(|s| s.arm_rad.is_some()) {
                Some(k) => Err((
                    format!("samples[{k}].arm_rad"),
                    "is given, but the plan has no `arm`".into(),
                )),
                None => Ok(()),
            };
        };
        let arm =
            crate::arm::Arm::from_model(&plan_arm.model, source_name).map_err(|e| match e {
                Error::InvalidArm { field, reason, .. } => (format!("arm.model.{field}"), reason),
                other => ("arm.model".into(), other.to_string()),
            })?;
        finite_within("arm.pick_m", &plan_arm.pick_m, 100.0)?;
        finite_within("arm.place_m", &plan_arm.place_m, 100.0)?;
        for (j, span) in plan_arm.resting_s.iter().enumerate() {
            if !(span[0].is_finite() && span[1].is_finite() && span[0] <= span[1]) {
                return Err((
                    format!("arm.resting_s[{j}]"),
                    format!("[{}, {}] is not a time span", num(span[0]), num(span[1])),
                ));
            }
        }
        for (k, s) in self.samples.iter().enumerate() {
            let Some(q) = s.arm_rad else {
                return Err((
                    format!("samples[{k}].arm_rad"),
                    "is missing; a plan with an arm gives its joints in every sample".into(),
                ));
            };
            for (j, (x, range)) in q.iter().zip(arm.joint_ranges_rad()).enumerate() {
                if !(x.is_finite() && range.violation(*x) <= PLAN_JOINT_TOLERANCE_RAD) {
                    return Err((
                        format!("samples[{k}].arm_rad[{j}]"),
                        format!(
                            "q{} = {} rad is outside its range [{}, {}] rad",
                            j + 1,
                            num(*x),
                            num(range.min),
                            num(range.max)
                        ),
                    ));
                }
            }
        }
        Ok(())
    }

    fn validate_phases(&self) -> std::result::Result<(), (String, String)> {
        if self.phases.is_empty() {
            return Err(("phases".into(), "is empty; a plan has its phases".into()));
        }
        let mut previous_end: Option<f64> = None;
        for (k, p) in self.phases.iter().enumerate() {
            if p.name.trim().is_empty() {
                return Err((format!("phases[{k}].name"), "is empty".into()));
            }
            if !(p.start_s.is_finite() && p.end_s.is_finite() && p.end_s > p.start_s) {
                return Err((
                    format!("phases[{k}]"),
                    format!(
                        "runs from {} s to {} s; a phase ends after it starts",
                        num(p.start_s),
                        num(p.end_s)
                    ),
                ));
            }
            if let Some(end) = previous_end {
                if (p.start_s - end).abs() > 1e-9 {
                    return Err((
                        format!("phases[{k}].start_s"),
                        format!(
                            "is {} s; it must start where the phase before ends ({} s)",
                            num(p.start_s),
                            num(end)
                        ),
                    ));
                }
            }
            previous_end = Some(p.end_s);
        }
        Ok(())
    }

    fn validate_schedule(&self, fingers: usize) -> std::result::Result<(), (String, String)> {
        let expected = if self.arm.is_some() {
            PLAN_FORMAT_ARM
        } else {
            PLAN_FORMAT
        };
        if self.format != expected {
            return Err((
                "format".into(),
                format!(
                    "is `{}`; a plan {} an arm is `{expected}`",
                    shown(&self.format),
                    if self.arm.is_some() {
                        "with"
                    } else {
                        "without"
                    }
                ),
            ));
        }
        for (k, p) in self.phases.iter().enumerate() {
            if p.holding.len() != fingers {
                return Err((
                    format!("phases[{k}].holding"),
                    format!(
                        "has {} entries for a hand of {fingers} fingers",
                        p.holding.len()
                    ),
                ));
            }
        }
        if self.contact_spans.len() != fingers {
            return Err((
                "contact_spans".into(),
                format!(
                    "has {} entries for a hand of {fingers} fingers",
                    self.contact_spans.len()
                ),
            ));
        }
        for (i, spans) in self.contact_spans.iter().enumerate() {
            for (j, [a, b]) in spans.iter().enumerate() {
                if !(a.is_finite() && b.is_finite() && a <= b) {
                    return Err((
                        format!("contact_spans[{i}][{j}]"),
                        format!("[{}, {}] is not a time span", num(*a), num(*b)),
                    ));
                }
            }
        }
        let force = self.grip.force_n;
        if !(force.is_finite() && (0.0..=MAX_GRIP_FORCE_N).contains(&force)) {
            return Err((
                "grip.force_n".into(),
                format!(
                    "is {} N; give a grip between 0 and {MAX_GRIP_FORCE_N} N",
                    num(force)
                ),
            ));
        }
        let mut previous = f64::NEG_INFINITY;
        for (k, key) in self.grip.keys.iter().enumerate() {
            if !(key.t.is_finite() && key.t >= previous) {
                return Err((
                    format!("grip.keys[{k}].t"),
                    format!("is {}; key times must not decrease", num(key.t)),
                ));
            }
            previous = key.t;
            if key.weights.len() != fingers
                || key
                    .weights
                    .iter()
                    .any(|w| !(w.is_finite() && (0.0..=1.0).contains(w)))
            {
                return Err((
                    format!("grip.keys[{k}].weights"),
                    format!("give {fingers} weights, each in [0, 1]"),
                ));
            }
        }
        Ok(())
    }

    fn validate_physics(&self) -> std::result::Result<(), (String, String)> {
        let p = &self.physics;
        let checks = [
            (
                "physics.object_mass_kg",
                p.object_mass_kg,
                p.object_mass_kg > 0.0 && p.object_mass_kg <= 1000.0,
                "a mass in kg, > 0 and at most 1000",
            ),
            (
                "physics.object_friction",
                p.object_friction,
                (0.0..=10.0).contains(&p.object_friction),
                "a Coulomb coefficient between 0 and 10",
            ),
            (
                "physics.object_restitution",
                p.object_restitution,
                (0.0..=1.0).contains(&p.object_restitution),
                "a restitution between 0 and 1",
            ),
        ];
        for (field, value, ok, rule) in checks {
            if !(value.is_finite() && ok) {
                return Err((field.into(), format!("is {}; give {rule}", num(value))));
            }
        }
        if pose_from_row_major(&p.world_from_palm).is_none() {
            return Err((
                "physics.world_from_palm".into(),
                "is not a rigid transform".into(),
            ));
        }
        Ok(())
    }

    fn validate_samples(&self, hand: &Hand) -> std::result::Result<(), (String, String)> {
        if self.samples.is_empty() {
            return Err(("samples".into(), "is empty".into()));
        }
        let fingers = hand.fingers.len();
        let first = self.phases[0].start_s - 1e-9;
        let last = self.phases[self.phases.len() - 1].end_s + 1e-9;
        let mut previous = f64::NEG_INFINITY;
        for (k, s) in self.samples.iter().enumerate() {
            if !(s.t.is_finite() && s.t > previous) {
                return Err((
                    format!("samples[{k}].t"),
                    format!(
                        "is {}, not after {}: times must increase",
                        num(s.t),
                        num(previous)
                    ),
                ));
            }
            if s.t < first || s.t > last {
                return Err((
                    format!("samples[{k}].t"),
                    format!(
                        "is {} s, outside the phases ({} to {} s)",
                        num(s.t),
                        num(first),
                        num(last)
                    ),
                ));
            }
            previous = s.t;
            if s.fingers.len() != fingers {
                return Err((
                    format!("samples[{k}].fingers"),
                    format!("has {} fingers for a hand of {fingers}", s.fingers.len()),
                ));
            }
            for (i, (f, mounted)) in s.fingers.iter().zip(&hand.fingers).enumerate() {
                let ranges = &mounted.finger.geometry().joint_ranges_rad;
                for (j, (q, range)) in f.joints_rad.iter().zip(ranges).enumerate() {
                    if !(q.is_finite() && range.violation(*q) <= PLAN_JOINT_TOLERANCE_RAD) {
                        return Err((
                            format!("samples[{k}].fingers[{i}].joints_rad[{j}]"),
                            format!(
                                "{} = {} rad is outside its range [{}, {}] rad",
                                JOINT_NAMES[j],
                                num(*q),
                                num(range.min),
                                num(range.max)
                            ),
                        ));
                    }
                }
                let tip = DVec3::from_array(f.tip_m);
                let expected = hand.tip_in_palm(i, &f.joints_rad);
                if !(tip.is_finite() && tip.distance(expected) <= PLAN_TIP_TOLERANCE_M) {
                    return Err((
                        format!("samples[{k}].fingers[{i}].tip_m"),
                        format!(
                            "is {}, not the forward kinematics of its joints ({})",
                            crate::error::PointM(f.tip_m),
                            crate::error::PointM(expected.to_array())
                        ),
                    ));
                }
            }
            if pose_from_row_major(&s.object_pose).is_none() {
                return Err((
                    format!("samples[{k}].object_pose"),
                    "is not a rigid transform".into(),
                ));
            }
        }
        Ok(())
    }
}

/// Every value finite and within `limit` in size.
fn finite_within(
    field: &str,
    values: &[f64],
    limit: f64,
) -> std::result::Result<(), (String, String)> {
    match values.iter().find(|v| !(v.is_finite() && v.abs() <= limit)) {
        None => Ok(()),
        Some(v) => Err((
            field.to_string(),
            format!("holds {}; give finite values within {limit}", num(*v)),
        )),
    }
}
