//! What a plan says besides the joints: which kind each phase is and which fingers hold the
//! object in it, when each fingertip may touch the object, and how hard each finger grips over
//! time. `handplan.plan/2` writes them; a `handplan.plan/1` file read back gets them derived from
//! its four phases ([`Plan::upgrade`]), so that every reader sees one model.

use serde::{Deserialize, Serialize};

use super::{Phase, Plan, PLAN_FORMAT, PLAN_FORMAT_V1, RELEASE_SHARE};

/// What a phase does.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PhaseKind {
    /// Initial -> pre-grasp, in joint space (sub-process 1).
    #[default]
    Approach,
    /// Pre-grasp -> grasped along Cartesian lines (sub-process 2).
    Grasp,
    /// The object moved by the fingers in contact (sub-process 3; a stroke of a gait).
    Operate,
    /// One finger lifted off the object and put down elsewhere while the others hold it.
    Replace,
    /// Release and back to the initial pose (sub-process 4).
    Return,
    /// The arm moves the hand (to the pick, along a straight line, home); the fingers keep
    /// their posture, holding the object or not as the phase's `holding` says.
    Arm,
}

impl PhaseKind {
    /// The kind of a `handplan.plan/1` phase, from its name.
    pub fn of_v1_name(name: &str) -> PhaseKind {
        match name {
            "grasp" => PhaseKind::Grasp,
            "operate" => PhaseKind::Operate,
            "return" => PhaseKind::Return,
            _ => PhaseKind::Approach,
        }
    }

    /// Whether the object is being manipulated in the hand (operated, or held while a finger is
    /// re-placed).
    pub fn manipulates(self) -> bool {
        matches!(self, PhaseKind::Operate | PhaseKind::Replace)
    }
}

/// The grip at one instant: each finger's weight in `[0, 1]` of its share of the grip force
/// (0: not pressing; a lifting finger is unloaded to 0 before it moves). Between keys the weights
/// are linear; before the first and after the last they stay.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GripKey {
    /// Time (s).
    pub t: f64,
    /// Per finger, in the hand's order.
    pub weights: Vec<f64>,
}

/// How the fingers grip over time: a feed-forward force along each finger's inward normal on
/// top of its position servo (what a grasp controller adds; no force sensing). The fingers
/// pressing share `force_n` per finger on average, the shares balanced so that the grip
/// squeezes without pushing, each scaled by its weight.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GripSchedule {
    /// The mean grip force of a pressing finger (N).
    pub force_n: f64,
    /// The weights over time, in time order.
    pub keys: Vec<GripKey>,
}

impl Default for GripSchedule {
    fn default() -> Self {
        GripSchedule {
            force_n: DEFAULT_GRIP_FORCE_N,
            keys: Vec::new(),
        }
    }
}

pub use crate::task::DEFAULT_GRIP_FORCE_N;

/// The shares of a re-placement phase: unload (the finger's grip ramps down), lift (its tip
/// leaves the ball), transfer (joint space to above where it lands), touch (down onto the ball),
/// load (its grip ramps up).
pub const REPLACE_PARTS: [f64; 5] = [0.15, 0.2, 0.3, 0.2, 0.15];

/// The share of `grasp` (at its end) over which the grip ramps in, and of the release (at the
/// start of `return`) over which it ramps out.
pub const GRIP_RAMP_SHARE: f64 = 0.2;

impl GripSchedule {
    /// The weights at time `t` (zeros for `fingers` fingers before any key).
    pub fn weights_at(&self, t: f64, fingers: usize) -> Vec<f64> {
        let keys = &self.keys;
        let k = keys.partition_point(|key| key.t <= t);
        match (k, keys.len()) {
            (_, 0) => vec![0.0; fingers],
            (0, _) => keys[0].weights.clone(),
            (k, n) if k >= n => keys[n - 1].weights.clone(),
            (k, _) => {
                let (a, b) = (&keys[k - 1], &keys[k]);
                let w = ((t - a.t) / (b.t - a.t).max(1e-12)).clamp(0.0, 1.0);
                a.weights
                    .iter()
                    .zip(&b.weights)
                    .map(|(x, y)| x + (y - x) * w)
                    .collect()
            }
        }
    }
}

impl Plan {
    /// The span of the manipulation: from the start of the first operating phase to the end of
    /// the last operating or re-placing one (`None` without any).
    pub fn manipulation_span(&self) -> Option<(f64, f64)> {
        let first = self.phases.iter().find(|p| p.kind.manipulates())?;
        let last = self.phases.iter().rev().find(|p| p.kind.manipulates())?;
        Some((first.start_s, last.end_s))
    }

    /// The span of the first phase of `kind`.
    pub fn span_of(&self, kind: PhaseKind) -> Option<(f64, f64)> {
        self.phases
            .iter()
            .find(|p| p.kind == kind)
            .map(|p| (p.start_s, p.end_s))
    }

    /// Whether finger `finger`'s tip may touch the object at time `t` (within `slack` s).
    pub fn may_touch(&self, finger: usize, t: f64, slack: f64) -> bool {
        self.contact_spans
            .get(finger)
            .is_some_and(|spans| spans.iter().any(|[a, b]| t >= a - slack && t <= b + slack))
    }

    /// Brings a plan read from a `handplan.plan/1` file to the current model: phase kinds from
    /// the names, the grasping fingers holding the object from `grasp` to `return`, their tips
    /// allowed on it from the start of `grasp` to the end of the release, the grip ramped in
    /// over the last fifth of `grasp` and out over the first fifth of `return` (what
    /// handplan-sim did with such plans). A current plan is left as it is.
    pub fn upgrade(&mut self) {
        if self.format != PLAN_FORMAT_V1 {
            return;
        }
        self.format = PLAN_FORMAT.to_string();
        self.derive_four_phase_schedule(self.grip.force_n);
    }

    /// The schedule of the paper's four phases (`approach`, `grasp`, `operate`, `return`, by
    /// name): their kinds from the names, then [`Plan::derive_schedule`].
    pub fn derive_four_phase_schedule(&mut self, grip_force_n: f64) {
        for phase in &mut self.phases {
            phase.kind = PhaseKind::of_v1_name(&phase.name);
        }
        self.derive_schedule(grip_force_n);
    }

    /// The holding sets, contact spans and grip schedule that the phases imply, for the fingers
    /// that have a contact (`contacts_m`): nobody holds in `approach` and `grasp`, every
    /// grasping finger in `operate` and `return`, all but the re-placed one in a `replace`. A tip
    /// may touch the object from the start of `grasp` to the end of the release, except from
    /// the end of each of its unloads to the start of its touch-down. The grip ramps in over the
    /// last fifth of `grasp`, a re-placed finger's down over its unload and up over its load,
    /// and everything out over the first fifth of `return`. `grip_force_n` is the mean grip of a
    /// pressing finger.
    pub fn derive_schedule(&mut self, grip_force_n: f64) {
        let grasping: Vec<bool> = self.contacts_m.iter().map(Option::is_some).collect();
        let index_of = |name: &Option<String>| {
            name.as_ref()
                .and_then(|n| self.hand.fingers.iter().position(|f| &f.name == n))
        };
        let replaced: Vec<Option<usize>> = self
            .phases
            .iter()
            .map(|p| {
                (p.kind == PhaseKind::Replace)
                    .then(|| index_of(&p.finger))
                    .flatten()
            })
            .collect();
        for (phase, lifted) in self.phases.iter_mut().zip(&replaced) {
            phase.holding = match phase.kind {
                PhaseKind::Approach | PhaseKind::Grasp => vec![false; grasping.len()],
                PhaseKind::Replace => grasping
                    .iter()
                    .enumerate()
                    .map(|(i, &g)| g && Some(i) != *lifted)
                    .collect(),
                _ => grasping.clone(),
            };
        }
        let span = |kind: PhaseKind| {
            self.phases
                .iter()
                .find(|p| p.kind == kind)
                .map(|p| (p.start_s, p.end_s))
        };
        let (Some(grasp), Some(back)) = (span(PhaseKind::Grasp), span(PhaseKind::Return)) else {
            return;
        };
        let release_end = back.0 + RELEASE_SHARE * (back.1 - back.0);
        let on: Vec<f64> = grasping.iter().map(|&g| f64::from(u8::from(g))).collect();
        let key = |t: f64, weights: Vec<f64>| GripKey { t, weights };
        let mut spans: Vec<Vec<[f64; 2]>> = grasping
            .iter()
            .map(|&g| if g { vec![[grasp.0, 0.0]] } else { Vec::new() })
            .collect();
        let mut keys = vec![
            key(
                grasp.1 - GRIP_RAMP_SHARE * (grasp.1 - grasp.0),
                vec![0.0; on.len()],
            ),
            key(grasp.1, on.clone()),
        ];
        for (phase, lifted) in self.phases.iter().zip(&replaced) {
            let Some(f) = *lifted else { continue };
            let at = |share: f64| phase.start_s + share * (phase.end_s - phase.start_s);
            let [unload, lift, transfer, touch, _] = REPLACE_PARTS;
            let unloaded = at(unload);
            let touching = at(unload + lift + transfer);
            let loading = at(unload + lift + transfer + touch);
            if let Some(open) = spans[f].last_mut() {
                open[1] = unloaded;
            }
            spans[f].push([touching, 0.0]);
            let mut off = on.clone();
            off[f] = 0.0;
            keys.push(key(phase.start_s, on.clone()));
            keys.push(key(unloaded, off.clone()));
            keys.push(key(loading, off));
            keys.push(key(phase.end_s, on.clone()));
        }
        for finger in &mut spans {
            if let Some(open) = finger.last_mut() {
                open[1] = release_end;
            }
        }
        keys.push(key(back.0, on));
        keys.push(key(
            back.0 + GRIP_RAMP_SHARE * (back.1 - back.0),
            vec![0.0; grasping.len()],
        ));
        self.contact_spans = spans;
        self.grip = GripSchedule {
            force_n: grip_force_n,
            keys,
        };
    }
}

/// The phase holding time `t`, if any (the last one for its end time).
pub fn phase_at_time(phases: &[Phase], t: f64) -> Option<&Phase> {
    phases
        .iter()
        .find(|p| t >= p.start_s && t < p.end_s)
        .or_else(|| phases.last().filter(|p| (t - p.end_s).abs() < 1e-9))
}
