//! The plan, read from its JSON and validated: every error names the field and the fix.

use plotters::style::RGBColor;
use serde_json::Value;

use super::PALETTE;

/// The plan formats read (the current one, a hand on an arm's, and the first).
const FORMATS: [&str; 3] = [
    handplan::plan::PLAN_FORMAT,
    handplan::plan::PLAN_FORMAT_ARM,
    handplan::plan::PLAN_FORMAT_V1,
];
/// The hint given with every plan-file error.
const FIX: &str = "give a plan file written by `handplan plan`";

#[derive(Debug)]
pub(super) struct Phase {
    pub(super) name: String,
    pub(super) start: f64,
    pub(super) end: f64,
}

#[derive(Debug)]
pub(super) struct Force {
    pub(super) finger: String,
    pub(super) t: Vec<f64>,
    pub(super) normal: Vec<f64>,
    pub(super) friction: Option<Vec<f64>>,
}

#[derive(Debug)]
pub(super) struct Plan {
    pub(super) hand: String,
    pub(super) fingers: Vec<String>,
    pub(super) phases: Vec<Phase>,
    pub(super) t: Vec<f64>,
    /// `[finger][joint][sample]`, rad.
    pub(super) joints: Vec<Vec<Vec<f64>>>,
    /// `[finger][axis][sample]`, m, palm frame.
    pub(super) tips: Vec<[Vec<f64>; 3]>,
    pub(super) contacts: Option<Vec<[f64; 3]>>,
    pub(super) pregrasp: Option<Vec<[f64; 3]>>,
    pub(super) forces: Vec<Force>,
    /// A hand on an arm: the arm's name and `[joint][sample]` (rad).
    pub(super) arm: Option<(String, Vec<Vec<f64>>)>,
}

fn missing(path: &str) -> String {
    format!("plan file: field `{path}` is missing; {FIX}")
}

fn kind(v: &Value) -> &'static str {
    match v {
        Value::Null => "null",
        Value::Bool(_) => "a boolean",
        Value::Number(_) => "a number",
        Value::String(_) => "a string",
        Value::Array(_) => "an array",
        Value::Object(_) => "an object",
    }
}

fn wrong(path: &str, want: &str, got: &Value) -> String {
    format!(
        "plan file: field `{path}` must be {want}, not {}; {FIX}",
        kind(got)
    )
}

fn field<'a>(v: &'a Value, key: &str, path: &str) -> Result<&'a Value, String> {
    v.get(key).ok_or_else(|| missing(path))
}

fn array<'a>(v: &'a Value, path: &str) -> Result<&'a [Value], String> {
    v.as_array()
        .map(Vec::as_slice)
        .ok_or_else(|| wrong(path, "an array", v))
}

fn number(v: &Value, path: &str) -> Result<f64, String> {
    v.as_f64().ok_or_else(|| wrong(path, "a number", v))
}

fn string(v: &Value, path: &str) -> Result<String, String> {
    v.as_str()
        .map(str::to_owned)
        .ok_or_else(|| wrong(path, "a string", v))
}

fn numbers(v: &Value, path: &str) -> Result<Vec<f64>, String> {
    array(v, path)?
        .iter()
        .enumerate()
        .map(|(i, x)| number(x, &format!("{path}[{i}]")))
        .collect()
}

fn point(v: &Value, path: &str) -> Result<[f64; 3], String> {
    let xs = numbers(v, path)?;
    <[f64; 3]>::try_from(xs.as_slice()).map_err(|_| {
        format!(
            "plan file: field `{path}` must be [x, y, z] in m, not {} numbers; {FIX}",
            xs.len()
        )
    })
}

/// An optional `[[x, y, z], ...]` with one point per finger.
fn points_per_finger(plan: &Value, key: &str, n: usize) -> Result<Option<Vec<[f64; 3]>>, String> {
    let Some(v) = plan.get(key) else {
        return Ok(None);
    };
    let items = array(v, key)?;
    if items.len() != n {
        return Err(format!(
            "plan file: field `{key}` has {} points but `hand.fingers` has {n} fingers; give one \
             point per finger",
            items.len()
        ));
    }
    items
        .iter()
        .enumerate()
        .map(|(i, p)| point(p, &format!("{key}[{i}]")))
        .collect::<Result<Vec<_>, _>>()
        .map(Some)
}

impl Plan {
    pub(super) fn parse(v: &Value) -> Result<Plan, String> {
        if !v.is_object() {
            return Err(format!(
                "plan file: must be a JSON object, not {}; {FIX}",
                kind(v)
            ));
        }
        let format = string(field(v, "format", "format")?, "format")?;
        if !FORMATS.contains(&format.as_str()) {
            return Err(format!(
                "plan file: field `format` is `{format}`, not `{}`; {FIX}",
                FORMATS.join("` or `")
            ));
        }

        let hand = field(v, "hand", "hand")?;
        let hand_name = hand
            .get("name")
            .and_then(Value::as_str)
            .unwrap_or("hand")
            .to_owned();
        let finger_list = array(field(hand, "fingers", "hand.fingers")?, "hand.fingers")?;
        if finger_list.is_empty() {
            return Err(format!("plan file: field `hand.fingers` is empty; {FIX}"));
        }
        let fingers = finger_list
            .iter()
            .enumerate()
            .map(|(i, f)| {
                let path = format!("hand.fingers[{i}].name");
                string(f.get("name").ok_or_else(|| missing(&path))?, &path)
            })
            .collect::<Result<Vec<_>, _>>()?;
        let n = fingers.len();

        let mut phases = Vec::new();
        if let Some(list) = v.get("phases") {
            for (i, p) in array(list, "phases")?.iter().enumerate() {
                let at = |k: &str| format!("phases[{i}].{k}");
                let name = string(field(p, "name", &at("name"))?, &at("name"))?;
                let start = number(field(p, "start_s", &at("start_s"))?, &at("start_s"))?;
                let end = number(field(p, "end_s", &at("end_s"))?, &at("end_s"))?;
                if end < start {
                    return Err(format!(
                        "plan file: field `phases[{i}]` ends ({end} s) before it starts \
                         ({start} s); give end_s >= start_s"
                    ));
                }
                phases.push(Phase { name, start, end });
            }
        }

        let samples = array(field(v, "samples", "samples")?, "samples")?;
        if samples.is_empty() {
            return Err(
                "plan file: field `samples` is empty: there is no motion to plot; give a \
                 handplan.plan/1 file with at least one sample"
                    .to_string(),
            );
        }
        let mut t = Vec::with_capacity(samples.len());
        let mut joints: Vec<Vec<Vec<f64>>> = vec![Vec::new(); n];
        let mut tips: Vec<[Vec<f64>; 3]> = (0..n).map(|_| Default::default()).collect();
        for (i, s) in samples.iter().enumerate() {
            let at = format!("samples[{i}]");
            let ti = number(field(s, "t", &format!("{at}.t"))?, &format!("{at}.t"))?;
            if let Some(&prev) = t.last() {
                if ti < prev {
                    return Err(format!(
                        "plan file: field `{at}.t` ({ti} s) is before the previous sample's \
                         ({prev} s); give samples in time order"
                    ));
                }
            }
            t.push(ti);
            let fs = array(
                field(s, "fingers", &format!("{at}.fingers"))?,
                &format!("{at}.fingers"),
            )?;
            if fs.len() != n {
                return Err(format!(
                    "plan file: field `{at}.fingers` has {} entries but `hand.fingers` has {n}; \
                     give one entry per finger",
                    fs.len()
                ));
            }
            for (k, f) in fs.iter().enumerate() {
                let jp = format!("{at}.fingers[{k}].joints_rad");
                let q = numbers(field(f, "joints_rad", &jp)?, &jp)?;
                if i == 0 {
                    if q.is_empty() {
                        return Err(format!("plan file: field `{jp}` is empty; {FIX}"));
                    }
                    joints[k] = vec![Vec::with_capacity(samples.len()); q.len()];
                } else if q.len() != joints[k].len() {
                    return Err(format!(
                        "plan file: field `{jp}` has {} angles but `samples[0]` has {} for this \
                         finger; give the same joints in every sample",
                        q.len(),
                        joints[k].len()
                    ));
                }
                for (j, a) in q.into_iter().enumerate() {
                    joints[k][j].push(a);
                }
                let tp = format!("{at}.fingers[{k}].tip_m");
                let p = point(field(f, "tip_m", &tp)?, &tp)?;
                for (axis, c) in p.into_iter().enumerate() {
                    tips[k][axis].push(c);
                }
            }
        }

        let arm = match v.get("arm").filter(|a| !a.is_null()) {
            None => None,
            Some(a) => {
                let name = string(
                    field(field(a, "model", "arm.model")?, "name", "arm.model.name")?,
                    "arm.model.name",
                )?;
                let mut q: Vec<Vec<f64>> =
                    (0..6).map(|_| Vec::with_capacity(samples.len())).collect();
                for (i, s) in samples.iter().enumerate() {
                    let path = format!("samples[{i}].arm_rad");
                    let row = numbers(field(s, "arm_rad", &path)?, &path)?;
                    if row.len() != 6 {
                        return Err(format!(
                            "plan file: field `{path}` has {} angles; an arm has six; {FIX}",
                            row.len()
                        ));
                    }
                    for (j, x) in row.into_iter().enumerate() {
                        q[j].push(x);
                    }
                }
                Some((name, q))
            }
        };
        let contacts = points_per_finger(v, "contacts_m", n)?;
        let pregrasp = points_per_finger(v, "pregrasp_m", n)?;

        let mut forces = Vec::new();
        if let Some(list) = v
            .get("checks")
            .and_then(|c| c.get("physics"))
            .and_then(|p| p.get("force_series"))
        {
            let base = "checks.physics.force_series";
            for (i, f) in array(list, base)?.iter().enumerate() {
                let at = |k: &str| format!("{base}[{i}].{k}");
                let finger = string(field(f, "finger", &at("finger"))?, &at("finger"))?;
                let ft = numbers(field(f, "t", &at("t"))?, &at("t"))?;
                let normal = numbers(field(f, "normal_n", &at("normal_n"))?, &at("normal_n"))?;
                let friction = match f.get("friction_n") {
                    Some(x) => Some(numbers(x, &at("friction_n"))?),
                    None => None,
                };
                for (name, len) in [
                    ("normal_n", Some(normal.len())),
                    ("friction_n", friction.as_ref().map(Vec::len)),
                ] {
                    if let Some(len) = len.filter(|&l| l != ft.len()) {
                        return Err(format!(
                            "plan file: field `{}` has {len} values but `{}` has {}; give one \
                             force per time",
                            at(name),
                            at("t"),
                            ft.len()
                        ));
                    }
                }
                if ft.windows(2).any(|w| w[1] < w[0]) {
                    return Err(format!(
                        "plan file: field `{}` goes back in time; give times in order",
                        at("t")
                    ));
                }
                if !ft.is_empty() {
                    forces.push(Force {
                        finger,
                        t: ft,
                        normal,
                        friction,
                    });
                }
            }
        }

        Ok(Plan {
            hand: hand_name,
            fingers,
            phases,
            t,
            joints,
            tips,
            contacts,
            pregrasp,
            forces,
            arm,
        })
    }

    pub(super) fn time_range(&self) -> (f64, f64) {
        let mut lo = self.t[0];
        let mut hi = self.t[self.t.len() - 1];
        for p in &self.phases {
            lo = lo.min(p.start);
            hi = hi.max(p.end);
        }
        widen((lo, hi), 0.5)
    }

    pub(super) fn colour_of(&self, finger: &str, fallback: usize) -> RGBColor {
        let k = self
            .fingers
            .iter()
            .position(|f| f == finger)
            .unwrap_or(fallback);
        PALETTE[k % PALETTE.len()]
    }
}

/// A range widened by `half` on each side when it is empty (a constant series).
pub(super) fn widen((lo, hi): (f64, f64), half: f64) -> (f64, f64) {
    if hi - lo <= 1e-12 {
        (lo - half, hi + half)
    } else {
        (lo, hi)
    }
}

impl Plan {
    /// A chain plan (`handplan grasp`) as the figures draw it: each finger's chain of the
    /// model's joints (root first, followers too), its semi-ball centre's path, the semi-ball
    /// centres at the contacts as the contact targets and where they are when the `grasp` phase
    /// starts as the pre-grasp targets.
    pub(super) fn from_chain(plan: &handplan::plan::chain::ChainPlan) -> Result<Plan, String> {
        const CHAIN_FIX: &str = "give a plan file written by `handplan grasp`";
        let fingers: Vec<String> = plan.fingers.iter().map(|f| f.name.clone()).collect();
        let n = fingers.len();
        let columns = plan
            .fingers
            .iter()
            .enumerate()
            .map(|(k, f)| {
                f.joints
                    .iter()
                    .map(|name| {
                        plan.joint_names
                            .iter()
                            .position(|j| j == name)
                            .ok_or_else(|| {
                                format!(
                                    "plan file: field `fingers[{k}].joints` names `{name}`, which \
                                 `joint_names` does not have; {CHAIN_FIX}"
                                )
                            })
                    })
                    .collect::<Result<Vec<usize>, String>>()
            })
            .collect::<Result<Vec<_>, String>>()?;
        if plan.samples.is_empty() {
            return Err(format!(
                "plan file: field `samples` is empty: there is no motion to plot; {CHAIN_FIX}"
            ));
        }
        let mut t = Vec::with_capacity(plan.samples.len());
        let mut joints: Vec<Vec<Vec<f64>>> = columns
            .iter()
            .map(|c| vec![Vec::with_capacity(plan.samples.len()); c.len()])
            .collect();
        let mut tips: Vec<[Vec<f64>; 3]> = (0..n).map(|_| Default::default()).collect();
        for (i, s) in plan.samples.iter().enumerate() {
            t.push(s.t);
            for (k, finger_columns) in columns.iter().enumerate() {
                for (j, &c) in finger_columns.iter().enumerate() {
                    let value = s.q_rad.get(c).ok_or_else(|| {
                        format!(
                            "plan file: field `samples[{i}].q_rad` has {} values, `joint_names` \
                             {}; {CHAIN_FIX}",
                            s.q_rad.len(),
                            plan.joint_names.len()
                        )
                    })?;
                    joints[k][j].push(*value);
                }
                let tip = s.tips_m.get(k).ok_or_else(|| {
                    format!(
                        "plan file: field `samples[{i}].tips_m` has {} points for {n} fingers; \
                         {CHAIN_FIX}",
                        s.tips_m.len()
                    )
                })?;
                for (axis, c) in tip.iter().enumerate() {
                    tips[k][axis].push(*c);
                }
            }
        }
        let center = plan.ball.center_m;
        let contacts = plan
            .fingers
            .iter()
            .map(|f| {
                let reach = plan.ball.radius_m + f.tip_radius_m;
                std::array::from_fn(|a| center[a] + reach * f.contact_normal[a])
            })
            .collect();
        let pregrasp = plan
            .phases
            .iter()
            .find(|p| p.name == "grasp")
            .and_then(|grasp| plan.samples.iter().rfind(|s| s.t <= grasp.start_s))
            .map(|s| s.tips_m.clone());
        Ok(Plan {
            hand: plan.hand.clone(),
            fingers,
            phases: plan
                .phases
                .iter()
                .map(|p| Phase {
                    name: p.name.clone(),
                    start: p.start_s,
                    end: p.end_s,
                })
                .collect(),
            t,
            joints,
            tips,
            contacts: Some(contacts),
            pregrasp: pregrasp.filter(|p| p.len() == n),
            forces: Vec::new(),
            arm: None,
        })
    }
}
