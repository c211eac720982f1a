//! One finger of the BH-4 kind: four revolute joints, the last coupled to the third.
//!
//! Frame and angles follow the paper (IMECE2007-41683, Fig. 1) exactly. In the finger's base frame
//! `B` (the paper's `O0`), `theta1` turns the finger about `z0` (abduction), `theta2` is the angle of
//! the first link above the `x0 y0` plane, and `theta3`, `theta4` are the relative angles of the
//! second and third links, with `theta4 = coupling * theta3` (eq. 5; 2/3 on the BH-4). The finger is
//! fully extended and vertical at `theta2 = pi/2, theta3 = theta4 = 0`. Which way it curls follows
//! from the joint ranges alone.
//!
//! * [`Finger::forward`] is eqs. 1-3.
//! * [`Finger::inverse`] is eqs. 4-7, done so that no solution is lost: eq. 4's `arctg(py/px)` is
//!   read with a signed `p_xy` (both signs are branches, the paper's `M = +-1`), eq. 6 is solved on
//!   every monotone piece of the reach function over the `theta3` range (so both roots `+-theta3`
//!   appear where the range allows), and eq. 7 becomes one `atan2`.
//! * [`Finger::jacobian`] and [`Finger::increment`] turn a small Cartesian step of the tip into joint
//!   increments (the paper's sub-processes 2 and 3).

use glam::{DMat3, DQuat, DVec3};
use glamx::DPose3;
use serde::{Deserialize, Serialize};

use crate::error::{ensure_finite, num, Error, PointM, Result};

mod inverse;
mod reach;

pub(crate) use reach::sin_cos;
use reach::{Deficit, ReachPiece};

/// The names of the four joints, in order.
pub const JOINT_NAMES: [&str; 4] = ["theta1", "theta2", "theta3", "theta4"];

/// How far outside a joint range (rad) a solution may fall and still count as inside: rounding
/// of a target computed from joints exactly at a limit.
pub const ANGLE_TOLERANCE_RAD: f64 = 1e-12;

/// How far outside the reach shell (m) a target may lie and still be solved, at the nearest point.
pub const REACH_TOLERANCE_M: f64 = 1e-13;

/// A target this close (m) to the abduction axis `z0` leaves `theta1` free (its rounding would
/// otherwise pick an arbitrary direction); the reference's `theta1`, or 0, is kept.
pub const AXIS_TOLERANCE_M: f64 = 1e-13;

/// Below this reciprocal condition number the Jacobian step is refused as near-singular.
pub const SINGULAR_RCOND: f64 = 1e-6;

/// The longest link a finger may have (m): far beyond any hand, near enough that the geometry and
/// the physics stay in range.
pub const MAX_LINK_LENGTH_M: f64 = 10.0;

/// The largest semi-ball or link radius (m).
pub const MAX_RADIUS_M: f64 = 1.0;

/// The largest coupling ratio `|theta4 / theta3|`: a human finger's is about 2/3, and eq. 6's
/// reach function gains a monotone piece per half turn of `theta4`, so a ratio of 1e14 would
/// build tables without end.
pub const MAX_COUPLING: f64 = 10.0;

/// The stiffest joint servo (N m/rad) a hand file may give.
pub const MAX_STIFFNESS_NM_PER_RAD: f64 = 1e6;

/// The most damping (N m s/rad) a hand file may give.
pub const MAX_DAMPING_NMS_PER_RAD: f64 = 1e4;

/// Joint angles of one finger, `[theta1, theta2, theta3, theta4]`, in radians.
pub type FingerJoints = [f64; 4];

/// The three actuated joint angles `[theta1, theta2, theta3]`; `theta4` follows by coupling.
pub type ActuatedJoints = [f64; 3];

/// A closed interval of joint angle, in radians. Serialised as `[min, max]`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(from = "[f64; 2]", into = "[f64; 2]")]
pub struct JointRange {
    /// Lower end.
    pub min: f64,
    /// Upper end.
    pub max: f64,
}

impl From<[f64; 2]> for JointRange {
    fn from([min, max]: [f64; 2]) -> Self {
        JointRange { min, max }
    }
}

impl From<JointRange> for [f64; 2] {
    fn from(range: JointRange) -> Self {
        [range.min, range.max]
    }
}

impl JointRange {
    /// Whether `angle` lies in the range, allowing [`ANGLE_TOLERANCE_RAD`] at both ends.
    #[inline]
    pub fn contains(&self, angle: f64) -> bool {
        angle >= self.min - ANGLE_TOLERANCE_RAD && angle <= self.max + ANGLE_TOLERANCE_RAD
    }

    /// How far `angle` lies outside the range (0 inside).
    #[inline]
    pub fn violation(&self, angle: f64) -> f64 {
        (self.min - angle).max(angle - self.max).max(0.0)
    }

    /// The representative `angle + 2 pi n` that lies in the range, if any: an angle from `atan2`
    /// is only known modulo a turn.
    #[inline]
    pub fn wrap_into(&self, angle: f64) -> Option<f64> {
        use std::f64::consts::TAU;
        if self.contains(angle) {
            return Some(angle);
        }
        let turns = ((self.min - ANGLE_TOLERANCE_RAD - angle) / TAU).ceil();
        let wrapped = angle + turns * TAU;
        self.contains(wrapped).then_some(wrapped)
    }

    /// Width of the range.
    pub fn width(&self) -> f64 {
        self.max - self.min
    }
}

/// The dimensions and limits of one finger: plain data, validated by [`Finger::new`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FingerGeometry {
    /// Link lengths `[a2, a3, a4]` (m); `a4` ends at the semi-ball centre `O4`.
    pub link_lengths_m: [f64; 3],
    /// Radius of the semi-ball fingertip (m).
    pub tip_radius_m: f64,
    /// `theta4 = coupling * theta3` (eq. 5; 2/3 on the BH-4).
    pub coupling: f64,
    /// Ranges of `theta1..theta4` (rad), in the paper's angle definitions.
    pub joint_ranges_rad: [JointRange; 4],
    /// Radii of the collision capsules of links 2, 3, 4 (m).
    pub link_radii_m: [f64; 3],
    /// How the joints are driven (for physics; kinematics ignores it).
    pub drive: JointDrive,
}

/// The joint drives of one finger: a position servo per joint, `tau = k (q* - q) + b (q*' - q')`
/// (`theta4`'s target being `coupling * theta3`'s). Used by physics (handplan-sim, the MJCF
/// export); the kinematics ignores it.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct JointDrive {
    /// Stiffness `k` of `theta1..theta4` (N m/rad).
    pub stiffness_nm_per_rad: [f64; 4],
    /// Damping `b` of `theta1..theta4` (N m s/rad).
    pub damping_nms_per_rad: [f64; 4],
}

impl Default for JointDrive {
    /// 10 N m/rad and 0.1 N m s/rad on every joint: a small servo-driven finger.
    fn default() -> Self {
        JointDrive {
            stiffness_nm_per_rad: [DEFAULT_STIFFNESS_NM_PER_RAD; 4],
            damping_nms_per_rad: [DEFAULT_DAMPING_NMS_PER_RAD; 4],
        }
    }
}

/// The default joint stiffness (N m/rad).
pub const DEFAULT_STIFFNESS_NM_PER_RAD: f64 = 10.0;

/// The default joint damping (N m s/rad).
pub const DEFAULT_DAMPING_NMS_PER_RAD: f64 = 0.1;

/// Which solution of the inverse kinematics a posture is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct Branch {
    /// The paper's `M` of eq. 7: `+1` when the tip lies on the `theta1` side of the abduction axis
    /// (`p_xy >= 0`), `-1` when the finger is curled past the axis (`p_xy < 0`).
    pub m: i8,
    /// Index of the monotone piece of the reach function (over the `theta3` range, in increasing
    /// `theta3`) that holds `theta3`. On the BH-4: 0 is the hyperextended side (`theta3 <= 0`), 1
    /// the flexed side.
    pub theta3_piece: u8,
}

/// One inverse-kinematics solution.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct IkSolution {
    /// The joint angles, `theta4 = coupling * theta3`, all inside their ranges.
    pub joints: FingerJoints,
    /// Which branch it is.
    pub branch: Branch,
    /// Distance between the forward kinematics of `joints` and the target (m).
    pub error_m: f64,
}

/// The finger's pose in its plane (see [`Finger::chain`]).
struct Chain {
    /// `(sin, cos)` of `theta1`.
    abduction: (f64, f64),
    /// The tip's distance from `z0` (signed `p_xy`) and its height.
    radial: f64,
    height: f64,
    /// `(sin, cos)` of `theta2 + theta3`, then of `theta2 + theta3 + theta4`.
    distal: (f64, f64, f64, f64),
}

/// A finger with validated geometry and its inverse-kinematics tables.
///
/// ```
/// use handplan::finger::{Finger, FingerGeometry, JointRange};
/// let geometry = FingerGeometry {
///     link_lengths_m: [0.054, 0.0384, 0.0267],
///     tip_radius_m: 0.012,
///     coupling: 2.0 / 3.0,
///     joint_ranges_rad: [
///         JointRange { min: -0.47, max: 0.47 },
///         JointRange { min: 1.37, max: 3.18 },
///         JointRange { min: -0.17, max: 1.71 },
///         JointRange { min: -0.23, max: 1.62 },
///     ],
///     link_radii_m: [0.01, 0.01, 0.01],
///     drive: Default::default(),
/// };
/// let finger = Finger::new("index", geometry).unwrap();
/// let joints = finger.coupled([0.1, 1.9, 0.6]);
/// let tip = finger.forward(&joints);
/// let solutions = finger.inverse(tip, Some(&joints)).unwrap();
/// assert!((solutions[0].joints[2] - 0.6).abs() < 1e-9);
/// assert!(solutions[0].error_m < 1e-12);
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct Finger {
    name: String,
    geometry: FingerGeometry,
    /// `a2 + a3 + a4`: the reach of the straight finger.
    straight_reach_m: f64,
    /// Eq. 6 as a deficit function of `theta3`.
    deficit: Deficit,
    /// Its monotone pieces over the `theta3` range, tabulated.
    pieces: Vec<ReachPiece>,
    reach_min_m: f64,
    reach_max_m: f64,
}

impl Finger {
    /// Validates the geometry and builds the finger.
    ///
    /// Errors name the field: non-positive or non-finite link lengths, negative radii, a coupling
    /// that is not finite, an empty or non-finite joint range.
    pub fn new(name: impl Into<String>, geometry: FingerGeometry) -> Result<Finger> {
        let name = name.into();
        validate_geometry(&name, &geometry)?;
        let [a2, a3, a4] = geometry.link_lengths_m;
        let k = geometry.coupling;
        let deficit = Deficit::new(geometry.link_lengths_m, k);
        let pieces = reach::build_pieces(&deficit, geometry.joint_ranges_rad[2]);
        let mut finger = Finger {
            name,
            straight_reach_m: a2 + a3 + a4,
            deficit,
            pieces,
            geometry,
            reach_min_m: 0.0,
            reach_max_m: 0.0,
        };
        let (mut deficit_lo, mut deficit_hi) = (f64::INFINITY, f64::NEG_INFINITY);
        for piece in &finger.pieces {
            let (lo, hi) = piece.v_range();
            deficit_lo = deficit_lo.min(lo);
            deficit_hi = deficit_hi.max(hi);
        }
        finger.reach_max_m = finger.distance_for_deficit(deficit_lo);
        finger.reach_min_m = finger.distance_for_deficit(deficit_hi);
        Ok(finger)
    }

    /// The finger's name.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// The finger's geometry, as validated.
    pub fn geometry(&self) -> &FingerGeometry {
        &self.geometry
    }

    /// The interval `[min, max]` of distances (m) from the base origin that the semi-ball centre
    /// can take inside the `theta3` range.
    pub fn reach_m(&self) -> (f64, f64) {
        (self.reach_min_m, self.reach_max_m)
    }

    /// The full joint vector for actuated joints `[theta1, theta2, theta3]`.
    pub fn coupled(&self, actuated: ActuatedJoints) -> FingerJoints {
        let [t1, t2, t3] = actuated;
        [t1, t2, t3, self.geometry.coupling * t3]
    }

    /// The initial pose of the paper: fully extended and vertical (`theta2 = pi/2`), clamped into
    /// the ranges for hands whose ranges exclude it.
    pub fn initial_joints(&self) -> FingerJoints {
        let r = &self.geometry.joint_ranges_rad;
        let t1 = 0.0f64.clamp(r[0].min, r[0].max);
        let t2 = std::f64::consts::FRAC_PI_2.clamp(r[1].min, r[1].max);
        let t3 = 0.0f64.clamp(r[2].min, r[2].max);
        self.coupled([t1, t2, t3])
    }

    /// Whether all four joints lie in their ranges (with [`ANGLE_TOLERANCE_RAD`]).
    pub fn within_ranges(&self, joints: &FingerJoints) -> bool {
        joints
            .iter()
            .zip(&self.geometry.joint_ranges_rad)
            .all(|(&angle, range)| range.contains(angle))
    }

    /// Forward kinematics (eqs. 1-3): the semi-ball centre `O4` in the base frame, for any four
    /// joint angles (the coupling is not imposed here; use [`Finger::coupled`]).
    pub fn forward(&self, joints: &FingerJoints) -> DVec3 {
        let c = self.chain(joints);
        DVec3::new(c.radial * c.abduction.1, c.radial * c.abduction.0, c.height)
    }

    /// Eqs. 1-3 in the finger plane: the trigonometry shared by FK and the Jacobian.
    #[inline]
    fn chain(&self, joints: &FingerJoints) -> Chain {
        let [a2, a3, a4] = self.geometry.link_lengths_m;
        let [t1, t2, t3, t4] = *joints;
        let (s2, c2) = sin_cos(t2);
        let (s23, c23) = sin_cos(t2 + t3);
        let (s234, c234) = sin_cos(t2 + t3 + t4);
        Chain {
            abduction: sin_cos(t1),
            radial: a4 * c234 + a3 * c23 + a2 * c2,
            height: a4 * s234 + a3 * s23 + a2 * s2,
            distal: (s23, c23, s234, c234),
        }
    }

    /// The joint points `[O1, O2, O3, O4]` in the base frame: the base (the `theta1`/`theta2` axes
    /// meet at the origin), the ends of links 2 and 3, and the semi-ball centre.
    pub fn joint_points(&self, joints: &FingerJoints) -> [DVec3; 4] {
        let [a2, a3, a4] = self.geometry.link_lengths_m;
        let [t1, t2, t3, t4] = *joints;
        let (s1, c1) = sin_cos(t1);
        let direction = |elevation: f64| {
            let (s, c) = sin_cos(elevation);
            DVec3::new(c * c1, c * s1, s)
        };
        let o2 = a2 * direction(t2);
        let o3 = o2 + a3 * direction(t2 + t3);
        let o4 = o3 + a4 * direction(t2 + t3 + t4);
        [DVec3::ZERO, o2, o3, o4]
    }

    /// The frames of links 1 to 4 in the base frame: link 1 (the knuckle, turned by `theta1`
    /// alone) at the origin with its `x` radial in the finger's plane and `z` along the
    /// abduction axis; link `k` = 2, 3, 4 at its first joint point (`O1`, `O2`, `O3`) with `x`
    /// along the link (to `O2`, `O3`, `O4`), `y` against the flexion axis (the flexions turn
    /// about `-y`, as `theta2` does in the paper) and `z` completing. Shapes fixed in the links
    /// ([`crate::hand::LinkShape`]) move with these.
    ///
    /// ```
    /// use handplan::Hand;
    /// let hand = Hand::bh4();
    /// let finger = &hand.fingers[1].finger;
    /// let q = [0.2, 2.0, 0.5, 0.33];
    /// let (frames, points) = (finger.link_frames(&q), finger.joint_points(&q));
    /// let a4 = finger.geometry().link_lengths_m[2];
    /// let tip = frames[3].transform_point(handplan::glam::DVec3::X * a4);
    /// assert!((tip - points[3]).length() < 1e-15);
    /// ```
    pub fn link_frames(&self, joints: &FingerJoints) -> [DPose3; 4] {
        let [t1, t2, t3, t4] = *joints;
        let points = self.joint_points(joints);
        let turn = DQuat::from_rotation_z(t1);
        let link = |start: DVec3, elevation: f64| {
            DPose3::from_parts(start, turn * DQuat::from_rotation_y(-elevation))
        };
        [
            DPose3::from_parts(DVec3::ZERO, turn),
            link(points[0], t2),
            link(points[1], t2 + t3),
            link(points[2], t2 + t3 + t4),
        ]
    }

    /// [`Finger::forward`], [`Finger::jacobian`] and [`Finger::angular_jacobian`] at once, from
    /// one evaluation of the chain (the rolling contact needs all three at every step).
    pub(crate) fn tip_and_jacobians(&self, joints: &FingerJoints) -> (DVec3, DMat3, DMat3) {
        let chain = self.chain(joints);
        let (s1, c1) = chain.abduction;
        let tip = DVec3::new(chain.radial * c1, chain.radial * s1, chain.height);
        (tip, self.jacobian_of(&chain), self.angular_of((s1, c1)))
    }

    /// [`Finger::tip_and_jacobians`] and link 4's unit axis (from the middle of the finger towards
    /// the semi-ball), from the same evaluation of the chain.
    pub(crate) fn tip_jacobians_and_axis(
        &self,
        joints: &FingerJoints,
    ) -> (DVec3, DMat3, DMat3, DVec3) {
        let chain = self.chain(joints);
        let (s1, c1) = chain.abduction;
        let tip = DVec3::new(chain.radial * c1, chain.radial * s1, chain.height);
        let (_, _, s234, c234) = chain.distal;
        let axis = DVec3::new(c234 * c1, c234 * s1, s234);
        (
            tip,
            self.jacobian_of(&chain),
            self.angular_of((s1, c1)),
            axis,
        )
    }

    /// The angular Jacobian from `(sin, cos)` of `theta1`.
    fn angular_of(&self, (s1, c1): (f64, f64)) -> DMat3 {
        let flexion = DVec3::new(s1, -c1, 0.0);
        DMat3::from_cols(DVec3::Z, flexion, (1.0 + self.geometry.coupling) * flexion)
    }

    /// The coupled Jacobian `d tip / d [theta1, theta2, theta3]` (base frame, m/rad), with
    /// `theta4 = coupling * theta3` following. Column `j` is the tip velocity per unit rate of
    /// actuated joint `j`.
    pub fn jacobian(&self, joints: &FingerJoints) -> DMat3 {
        self.jacobian_of(&self.chain(joints))
    }

    fn jacobian_of(&self, chain: &Chain) -> DMat3 {
        let [_, a3, a4] = self.geometry.link_lengths_m;
        let k = self.geometry.coupling;
        let Chain {
            abduction: (s1, c1),
            radial,
            height,
            distal: (s23, c23, s234, c234),
        } = *chain;
        // d(radial, height)/d theta3 with theta4 = k theta3 moving along.
        let radial_t3 = -(1.0 + k) * a4 * s234 - a3 * s23;
        let height_t3 = (1.0 + k) * a4 * c234 + a3 * c23;
        DMat3::from_cols(
            DVec3::new(-radial * s1, radial * c1, 0.0),
            DVec3::new(-height * c1, -height * s1, radial),
            DVec3::new(radial_t3 * c1, radial_t3 * s1, height_t3),
        )
    }

    /// The coupled angular Jacobian of link 4: its angular velocity (base frame, rad/s) is
    /// `angular_jacobian * [theta1', theta2', theta3']`, with `theta4 = coupling * theta3`
    /// following. `theta1` turns about `z0`; `theta2..theta4` turn about the flexion axis
    /// `(sin theta1, -cos theta1, 0)`, the one that takes the finger plane's radial direction
    /// towards `+z0` for positive angles.
    ///
    /// Together with [`Finger::jacobian`] it gives the velocity of any point fixed to the
    /// semi-ball, which rolling contact needs: `v = J v_tip + omega x (point - tip)`.
    ///
    /// ```
    /// use handplan::Hand;
    /// let finger = &Hand::bh4().fingers[1].finger;
    /// let w = finger.angular_jacobian(&[0.2, 1.8, 0.6, 0.4]);
    /// // theta1 turns link 4 about z0.
    /// assert_eq!(w.x_axis, handplan::glam::DVec3::Z);
    /// ```
    pub fn angular_jacobian(&self, joints: &FingerJoints) -> DMat3 {
        self.angular_of(sin_cos(joints[0]))
    }

    /// The reciprocal condition number of the Jacobian at `joints` (Frobenius estimate, in
    /// `[0, 1]`; 0 at a singular posture).
    pub fn jacobian_rcond(&self, joints: &FingerJoints) -> f64 {
        rcond(&self.jacobian(joints))
    }

    /// Joint increments `[d theta1, d theta2, d theta3]` that move the tip by `tip_step` (base
    /// frame) to first order: `J^-1 tip_step`, the paper's "increment values of the joints
    /// corresponding to the increments of track interpolation".
    ///
    /// Errors: [`Error::NearSingular`] where the reciprocal condition number is below
    /// [`SINGULAR_RCOND`] (full extension, or the tip on the abduction axis).
    pub fn increment(&self, joints: &FingerJoints, tip_step: DVec3) -> Result<ActuatedJoints> {
        ensure_finite("joints", joints)?;
        ensure_finite("tip step", &tip_step.to_array())?;
        let jacobian = self.jacobian(joints);
        let rcond = rcond(&jacobian);
        if rcond.is_nan() || rcond < SINGULAR_RCOND {
            return Err(Error::NearSingular {
                finger: self.name.clone(),
                rcond,
            });
        }
        Ok((jacobian.inverse() * tip_step).to_array())
    }

    fn out_of_reach(&self, target: DVec3, distance: f64) -> Error {
        Error::PointOutOfReach {
            finger: self.name.clone(),
            point: PointM(target.to_array()),
            distance_m: distance,
            reach_min_m: self.reach_min_m,
            reach_max_m: self.reach_max_m,
        }
    }

    fn distance_for_deficit(&self, deficit: f64) -> f64 {
        (self.straight_reach_m.powi(2) - deficit * deficit)
            .max(0.0)
            .sqrt()
    }
}

/// Reciprocal condition number estimate `1 / (|J|_F |J^-1|_F)` of a 3x3 matrix.
pub(crate) fn rcond(matrix: &DMat3) -> f64 {
    inverse_with_rcond(matrix).1
}

/// The inverse of a 3x3 matrix with [`rcond`]'s estimate, computing the inverse once (`None`
/// and 0 when the matrix is singular).
pub(crate) fn inverse_with_rcond(matrix: &DMat3) -> (Option<DMat3>, f64) {
    let frobenius = |m: &DMat3| {
        (m.x_axis.length_squared() + m.y_axis.length_squared() + m.z_axis.length_squared()).sqrt()
    };
    let det = matrix.determinant();
    if det == 0.0 || !det.is_finite() {
        return (None, 0.0);
    }
    let inverse = matrix.inverse();
    // 3 = the condition number of the identity in this norm, so that rcond is 1 at best.
    (
        Some(inverse),
        3.0 / (frobenius(matrix) * frobenius(&inverse)),
    )
}

fn validate_geometry(name: &str, g: &FingerGeometry) -> Result<()> {
    let invalid = |field: &str, reason: String| Error::InvalidHand {
        source_name: format!("finger `{name}`"),
        line: None,
        field: field.to_string(),
        reason,
    };
    for (i, &a) in g.link_lengths_m.iter().enumerate() {
        if !(a.is_finite() && a > 0.0 && a <= MAX_LINK_LENGTH_M) {
            return Err(invalid(
                "link_lengths_m",
                format!(
                    "a{} = {} m; link lengths must be finite, positive and at most \
                     {MAX_LINK_LENGTH_M} m",
                    i + 2,
                    num(a)
                ),
            ));
        }
    }
    if !(g.tip_radius_m.is_finite() && (0.0..=MAX_RADIUS_M).contains(&g.tip_radius_m)) {
        return Err(invalid(
            "tip_radius_m",
            format!(
                "{} m; must be finite, >= 0 and at most {MAX_RADIUS_M} m",
                num(g.tip_radius_m)
            ),
        ));
    }
    for (i, &r) in g.link_radii_m.iter().enumerate() {
        if !(r.is_finite() && (0.0..=MAX_RADIUS_M).contains(&r)) {
            return Err(invalid(
                "link_radii_m",
                format!(
                    "link {} radius {} m; must be finite, >= 0 and at most {MAX_RADIUS_M} m",
                    i + 2,
                    num(r)
                ),
            ));
        }
    }
    let drive = [
        (
            "joint_stiffness_nm_per_rad",
            &g.drive.stiffness_nm_per_rad,
            MAX_STIFFNESS_NM_PER_RAD,
        ),
        (
            "joint_damping_nms_per_rad",
            &g.drive.damping_nms_per_rad,
            MAX_DAMPING_NMS_PER_RAD,
        ),
    ];
    for (field, values, max) in drive {
        if let Some((j, v)) = values
            .iter()
            .enumerate()
            .find(|(_, v)| !(v.is_finite() && (0.0..=max).contains(*v)))
        {
            return Err(invalid(
                field,
                format!(
                    "{} = {}; must be finite, >= 0 and at most {}",
                    JOINT_NAMES[j],
                    num(*v),
                    num(max)
                ),
            ));
        }
    }
    if !(g.coupling.is_finite() && g.coupling.abs() <= MAX_COUPLING) {
        return Err(invalid(
            "coupling",
            format!(
                "{}; the coupling ratio theta4/theta3 must be a finite number within \
                 [-{MAX_COUPLING}, {MAX_COUPLING}] (2/3 on the BH-4)",
                num(g.coupling)
            ),
        ));
    }
    for (i, range) in g.joint_ranges_rad.iter().enumerate() {
        if !(range.min.is_finite() && range.max.is_finite()) {
            return Err(invalid(
                "joint_ranges_rad",
                format!(
                    "{} range [{}, {}] is not finite",
                    JOINT_NAMES[i], range.min, range.max
                ),
            ));
        }
        if range.min > range.max {
            return Err(invalid(
                "joint_ranges_rad",
                format!(
                    "{} range [{}, {}] is empty; give [min, max] with min <= max",
                    JOINT_NAMES[i], range.min, range.max
                ),
            ));
        }
        if range.width() > 4.0 * std::f64::consts::PI {
            return Err(invalid(
                "joint_ranges_rad",
                format!(
                    "{} range [{}, {}] is wider than two turns; give it within [-2 pi, 2 pi]",
                    JOINT_NAMES[i], range.min, range.max
                ),
            ));
        }
    }
    // theta4 = k theta3 must be able to sit in its range somewhere in theta3's range.
    let (t3, t4) = (g.joint_ranges_rad[2], g.joint_ranges_rad[3]);
    let (lo, hi) = {
        let (a, b) = (g.coupling * t3.min, g.coupling * t3.max);
        (a.min(b), a.max(b))
    };
    if hi < t4.min - ANGLE_TOLERANCE_RAD || lo > t4.max + ANGLE_TOLERANCE_RAD {
        return Err(invalid(
            "joint_ranges_rad",
            format!(
                "with coupling {} theta4 spans [{lo}, {hi}] rad over theta3's range, which misses \
                 theta4's range [{}, {}]: no posture is possible",
                g.coupling, t4.min, t4.max
            ),
        ));
    }
    Ok(())
}

#[cfg(test)]
mod tests;
