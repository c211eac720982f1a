//! Analytic inverse kinematics of a PUMA-like arm: a waist, a shoulder and an elbow whose axes
//! are parallel (the shoulder offset `d2 + d3` to the side), then a spherical wrist.
//!
//! Derived from the DH chain, not copied from a printed table. With `theta = q + offset`:
//! the wrist centre `p` is the flange pose with link 6's fixed part (`Tz(d6) Tx(a6) Rx(alpha6)`)
//! taken off. In frame 1 it lies at the height `d2 + d3` along z1, which gives the waist angle
//! (two ways: shoulder right or left); in the plane of frame 1 it is a two-link arm of lengths
//! `a2` and `L = hypot(a3, d4)`, which gives shoulder and elbow (two ways: elbow up or down); and
//! the wrist's `Rz(theta4) Rx(90 deg) Rz(theta5) Rx(-90 deg) Rz(theta6)` is
//! `Rz(theta4) Ry(-theta5) Rz(theta6)`, ZYZ Euler angles of `R03^T R` (two ways: wrist flipped
//! or not). The configurations are named as Robotics Toolbox's `ikine_a` names them (`l`/`r`,
//! `u`/`d`, `n`/`f`), so that its users find the same solution under the same name.

use std::f64::consts::{FRAC_PI_2, PI, TAU};
use std::fmt;

use glam::{DMat3, DQuat, DVec3};
use glamx::DPose3;
use serde::{Deserialize, Serialize};

use super::{Arm, ArmJoints};
use crate::error::{num, Error, Result};

/// Which side of the waist axis the shoulder is on.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Shoulder {
    /// `l`: the left-arm configuration.
    Left,
    /// `r`: the right-arm configuration.
    Right,
}

/// Whether the elbow is above or below the line from the shoulder to the wrist.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Elbow {
    /// `u`: elbow up.
    Up,
    /// `d`: elbow down.
    Down,
}

/// Which of the two wrist solutions (`theta5` of either sign, `theta4` and `theta6` half a turn
/// apart).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Wrist {
    /// `n`: not flipped.
    NotFlipped,
    /// `f`: flipped.
    Flipped,
}

/// One of the (up to) eight configurations.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct ArmConfig {
    /// Shoulder left or right.
    pub shoulder: Shoulder,
    /// Elbow up or down.
    pub elbow: Elbow,
    /// Wrist flipped or not.
    pub wrist: Wrist,
}

impl ArmConfig {
    /// All eight, in the order `lun, luf, ldn, ldf, run, ruf, rdn, rdf`.
    pub const ALL: [ArmConfig; 8] = [
        ArmConfig::new(Shoulder::Left, Elbow::Up, Wrist::NotFlipped),
        ArmConfig::new(Shoulder::Left, Elbow::Up, Wrist::Flipped),
        ArmConfig::new(Shoulder::Left, Elbow::Down, Wrist::NotFlipped),
        ArmConfig::new(Shoulder::Left, Elbow::Down, Wrist::Flipped),
        ArmConfig::new(Shoulder::Right, Elbow::Up, Wrist::NotFlipped),
        ArmConfig::new(Shoulder::Right, Elbow::Up, Wrist::Flipped),
        ArmConfig::new(Shoulder::Right, Elbow::Down, Wrist::NotFlipped),
        ArmConfig::new(Shoulder::Right, Elbow::Down, Wrist::Flipped),
    ];

    /// A configuration from its three choices.
    pub const fn new(shoulder: Shoulder, elbow: Elbow, wrist: Wrist) -> ArmConfig {
        ArmConfig {
            shoulder,
            elbow,
            wrist,
        }
    }

    /// The three-letter code of Robotics Toolbox's `ikine_a` (`lun`, `rdf`, ...).
    pub fn code(&self) -> String {
        let s = match self.shoulder {
            Shoulder::Left => 'l',
            Shoulder::Right => 'r',
        };
        let e = match self.elbow {
            Elbow::Up => 'u',
            Elbow::Down => 'd',
        };
        let w = match self.wrist {
            Wrist::NotFlipped => 'n',
            Wrist::Flipped => 'f',
        };
        [s, e, w].iter().collect()
    }
}

impl fmt::Display for ArmConfig {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let s = match self.shoulder {
            Shoulder::Left => "left",
            Shoulder::Right => "right",
        };
        let e = match self.elbow {
            Elbow::Up => "up",
            Elbow::Down => "down",
        };
        let w = match self.wrist {
            Wrist::NotFlipped => "not flipped",
            Wrist::Flipped => "flipped",
        };
        write!(f, "{} (shoulder {s}, elbow {e}, wrist {w})", self.code())
    }
}

/// How far a solution is from the arm's three singularities (0 = on it).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SingularityMargins {
    /// Wrist: `|sin theta5|` (0 when the axes of joints 4 and 6 line up).
    pub wrist: f64,
    /// Elbow: `|sin|` of the angle between link 2 and the elbow-to-wrist line (0 at full
    /// extension or folded back).
    pub elbow: f64,
    /// Shoulder: the wrist centre's distance (m) from the waist axis, in the arm's plane (0 when
    /// it is on the axis and the waist angle is undetermined).
    pub shoulder_m: f64,
}

/// One inverse-kinematics solution.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ArmIkSolution {
    /// Its configuration.
    pub config: ArmConfig,
    /// The joint angles (rad), each put into its range by whole turns where one fits.
    pub joints: ArmJoints,
    /// Whether every joint is within its range.
    pub within_ranges: bool,
    /// Its distances from the singularities.
    pub margins: SingularityMargins,
}

/// How far (m, rad) a DH parameter may be from the PUMA structure's value.
const STRUCTURE_TOLERANCE: f64 = 1e-9;

/// Below this the wrist is taken as singular and `theta4` as 0 (as the toolbox does).
const WRIST_SINGULAR: f64 = 1e-12;

impl Arm {
    /// Whether the analytic solver applies: the PUMA structure (`a1 = 0`, `alpha = 90, 0, -90,
    /// 90, -90 deg` for links 1-5, `a4 = a5 = d5 = 0`); else the first parameter that breaks it.
    pub fn check_puma_structure(&self) -> Result<()> {
        let l = &self.links;
        let required = [
            ("joints[0].a_m", l[0].a_m, 0.0),
            ("joints[0].alpha", l[0].alpha_rad, FRAC_PI_2),
            ("joints[1].alpha", l[1].alpha_rad, 0.0),
            ("joints[2].alpha", l[2].alpha_rad, -FRAC_PI_2),
            ("joints[3].a_m", l[3].a_m, 0.0),
            ("joints[3].alpha", l[3].alpha_rad, FRAC_PI_2),
            ("joints[4].a_m", l[4].a_m, 0.0),
            ("joints[4].d_m", l[4].d_m, 0.0),
            ("joints[4].alpha", l[4].alpha_rad, -FRAC_PI_2),
        ];
        for (field, value, expected) in required {
            if (value - expected).abs() > STRUCTURE_TOLERANCE {
                return Err(Error::InvalidArm {
                    source_name: self.name.clone(),
                    line: None,
                    field: field.to_string(),
                    reason: format!(
                        "is {}, but the analytic inverse kinematics needs {} (a PUMA-like arm: \
                         waist, parallel shoulder and elbow, spherical wrist)",
                        num(value),
                        num(expected)
                    ),
                });
            }
        }
        if l[1].a_m <= 0.0 || l[2].a_m.hypot(l[3].d_m) <= 0.0 {
            return Err(Error::InvalidArm {
                source_name: self.name.clone(),
                line: None,
                field: "joints[1].a_m".into(),
                reason: "the upper arm (a2) and forearm (hypot(a3, d4)) must have length".into(),
            });
        }
        Ok(())
    }

    /// Every configuration that reaches the tool pose `world_from_tool`, in
    /// [`ArmConfig::ALL`]'s order; each reproduces the pose to 1e-10 m and rad (tested on 10,000
    /// random poses rather than checked per call, which would double the cost; at the wrist
    /// singularity, where only `theta4 + theta6` is determined, `theta4` is 0). Solutions outside
    /// the joint ranges are included, marked (`within_ranges`), for the caller to choose.
    ///
    /// Errors: [`Error::InvalidArm`] for an arm without the PUMA structure,
    /// [`Error::NonFinite`] for a pose with NaN, [`Error::PoseOutOfReach`] where no
    /// configuration reaches.
    ///
    /// ```
    /// use handplan::arm::Arm;
    /// let puma = Arm::puma560();
    /// let q = [0.3, 0.9, -2.1, 0.4, 0.7, -0.2];
    /// let solutions = puma.inverse(&puma.forward(&q)).unwrap();
    /// assert_eq!(solutions.len(), 8);
    /// let found = solutions.iter().any(|s| {
    ///     s.joints.iter().zip(&q).all(|(a, b)| (a - b).abs() < 1e-9)
    /// });
    /// assert!(found);
    /// ```
    pub fn inverse(&self, world_from_tool: &DPose3) -> Result<Vec<ArmIkSolution>> {
        self.check_puma_structure()?;
        let t = world_from_tool;
        crate::error::ensure_finite("pose.translation", &t.translation.to_array())?;
        crate::error::ensure_finite("pose.rotation", &t.rotation.to_array())?;
        let flange = if self.mounted {
            self.world_from_base.inverse() * *t * self.flange_from_tool.inverse()
        } else {
            *t
        };
        let l = &self.links;
        let (ca6, sa6) = self.twists[5];
        // Link 6's fixed part, Tz(d6) Tx(a6) Rx(alpha6), taken off: the wrist frame.
        let wrist = if l[5].a_m == 0.0 && l[5].d_m == 0.0 && sa6 == 0.0 && ca6 == 1.0 {
            flange
        } else {
            let fixed = DPose3::from_parts(
                DVec3::new(l[5].a_m, 0.0, l[5].d_m),
                DQuat::from_mat3(&DMat3::from_cols(
                    DVec3::X,
                    DVec3::new(0.0, ca6, sa6),
                    DVec3::new(0.0, -sa6, ca6),
                )),
            );
            flange * fixed.inverse()
        };
        let p = wrist.translation;
        let wrist_rotation = DMat3::from_quat(wrist.rotation);
        let (a2, a3, d4) = (l[1].a_m, l[2].a_m, l[3].d_m);
        let lateral = l[1].d_m + l[2].d_m;
        let height = p.z - l[0].d_m;
        let r = p.x.hypot(p.y);
        if r < lateral.abs() || r == 0.0 {
            return Err(self.out_of_reach(
                t,
                format!(
                    "the wrist centre is {r:.4} m from the waist axis, nearer than the shoulder \
                     offset of {:.4} m",
                    lateral.abs()
                ),
            ));
        }
        let forearm = a3.hypot(d4);
        let forearm_angle = d4.atan2(a3);
        let mut solutions = Vec::with_capacity(8);
        let mut elbow_miss = None;
        // Sines and cosines of sums of angles are taken from their parts' (no trigonometry
        // beyond the angles themselves): the heading of the wrist centre and the shoulder
        // offset's angle.
        let (heading, side) = (p.y.atan2(p.x), (lateral / r).asin());
        let (sh, ch) = (p.y / r, p.x / r);
        let (ss, cs) = (lateral / r, (1.0 - (lateral / r).powi(2)).max(0.0).sqrt());
        let (sb, cb) = (d4 / forearm, a3 / forearm);
        for shoulder in [Shoulder::Left, Shoulder::Right] {
            let (waist, s1, c1) = match shoulder {
                Shoulder::Right => (heading + side, sh * cs + ch * ss, ch * cs - sh * ss),
                Shoulder::Left => (
                    heading + PI - side,
                    -(sh * cs - ch * ss),
                    -(ch * cs + sh * ss),
                ),
            };
            let along = p.x * c1 + p.y * s1;
            let reach = along.hypot(height);
            let cos_psi = (a2 * a2 - forearm * forearm + reach * reach) / (2.0 * a2 * reach);
            if !(-1.0..=1.0).contains(&cos_psi) {
                elbow_miss = Some(reach);
                continue;
            }
            let psi = cos_psi.acos();
            let sin_psi = (1.0 - cos_psi * cos_psi).max(0.0).sqrt();
            let elevation = height.atan2(along);
            let (se, ce) = (height / reach, along / reach);
            for elbow in [Elbow::Up, Elbow::Down] {
                let mut sign = if elbow == Elbow::Up { 1.0 } else { -1.0 };
                if shoulder == Shoulder::Left {
                    sign = -sign;
                }
                let upper = elevation + sign * psi;
                let (s2, c2) = (
                    se * cos_psi + sign * ce * sin_psi,
                    ce * cos_psi - sign * se * sin_psi,
                );
                // The wrist centre seen from the elbow, in link 2's frame: forearm * (cos, sin) of
                // the elbow angle.
                let (elbow_y, elbow_x) = (c2 * height - s2 * along, c2 * along + s2 * height - a2);
                let elbow_angle = elbow_y.atan2(elbow_x);
                let fore = elbow_angle - forearm_angle;
                let n = elbow_x.hypot(elbow_y);
                let (se3, ce3) = (elbow_y / n, elbow_x / n);
                let (s3, c3) = (se3 * cb - ce3 * sb, ce3 * cb + se3 * sb);
                let rotation = self.link_at(0, s1, c1).0
                    * self.link_at(1, s2, c2).0
                    * self.link_at(2, s3, c3).0;
                let m = rotation.transpose() * wrist_rotation;
                let (phi, theta, psi6) = zyz(&m);
                // The flipped wrist: theta5 of the other sign, theta4 and theta6 half a turn on
                // (the same posture at the singularity, where theta4 is 0 either way).
                let singular = theta.abs() < WRIST_SINGULAR || (PI - theta.abs()) < WRIST_SINGULAR;
                let flipped = if singular {
                    (phi, theta, psi6)
                } else {
                    (phi + PI, -theta, psi6 + PI)
                };
                let wrist_margin = m.z_axis.x.hypot(m.z_axis.y);
                for (wrist_config, (phi, theta, psi6)) in [
                    (Wrist::NotFlipped, (phi, theta, psi6)),
                    (Wrist::Flipped, flipped),
                ] {
                    let thetas = [waist, upper, fore, phi, -theta, psi6];
                    let raw: ArmJoints = std::array::from_fn(|j| thetas[j] - l[j].offset_rad);
                    let (joints, within_ranges) = self.fit_ranges(raw);
                    solutions.push(ArmIkSolution {
                        config: ArmConfig {
                            shoulder,
                            elbow,
                            wrist: wrist_config,
                        },
                        joints,
                        within_ranges,
                        margins: SingularityMargins {
                            wrist: wrist_margin,
                            elbow: se3.abs(),
                            shoulder_m: along.abs(),
                        },
                    });
                }
            }
        }
        if solutions.is_empty() {
            let reason = match elbow_miss {
                Some(reach) => format!(
                    "the wrist centre is {reach:.4} m from the shoulder, outside the arm's reach \
                     [{:.4}, {:.4}] m",
                    (a2 - forearm).abs(),
                    a2 + forearm
                ),
                None => "no configuration reproduces the pose".to_string(),
            };
            return Err(self.out_of_reach(t, reason));
        }
        Ok(solutions)
    }

    fn out_of_reach(&self, pose: &DPose3, reason: String) -> Error {
        Error::PoseOutOfReach {
            arm: self.name.clone(),
            position: pose.translation.to_array(),
            reason,
        }
    }

    /// Each joint by whole turns into its range where one fits (the principal value first, else
    /// the fitting one nearest it); whether all fit.
    fn fit_ranges(&self, raw: ArmJoints) -> (ArmJoints, bool) {
        let mut all = true;
        let joints = std::array::from_fn(|j| {
            let principal = wrap(raw[j]);
            let range = self.joint_ranges_rad[j];
            let fits = |q: f64| q >= range.min && q <= range.max;
            if fits(principal) {
                return principal;
            }
            match [
                principal - TAU,
                principal + TAU,
                principal - 2.0 * TAU,
                principal + 2.0 * TAU,
            ]
            .into_iter()
            .find(|q| fits(*q))
            {
                Some(q) => q,
                None => {
                    all = false;
                    principal
                }
            }
        });
        (joints, all)
    }
}

/// An angle in `(-pi, pi]`.
pub(crate) fn wrap(angle: f64) -> f64 {
    if angle > -PI && angle <= PI {
        return angle;
    }
    let wrapped = angle.rem_euclid(TAU);
    if wrapped > PI {
        wrapped - TAU
    } else {
        wrapped
    }
}

/// ZYZ Euler angles `(phi, theta, psi)` of `m = Rz(phi) Ry(theta) Rz(psi)` with `theta` in
/// `[0, pi]`; at the singularity (`theta` 0 or pi) `phi = 0`.
fn zyz(m: &DMat3) -> (f64, f64, f64) {
    // Column-major: m.z_axis.x is row 0, column 2.
    let (r00, r10) = (m.x_axis.x, m.x_axis.y);
    let (r01, r11) = (m.y_axis.x, m.y_axis.y);
    let (r02, r12, r22) = (m.z_axis.x, m.z_axis.y, m.z_axis.z);
    // sin(theta) >= 0, and (cos phi, sin phi) from the third column without trigonometry.
    let sin_theta = r02.hypot(r12);
    let (phi, sp, cp) = if r02.abs() < WRIST_SINGULAR && r12.abs() < WRIST_SINGULAR {
        (0.0, 0.0, 1.0)
    } else {
        (r12.atan2(r02), r12 / sin_theta, r02 / sin_theta)
    };
    let theta = (cp * r02 + sp * r12).atan2(r22);
    let psi = (-sp * r00 + cp * r10).atan2(-sp * r01 + cp * r11);
    (phi, theta, psi)
}

#[cfg(test)]
mod tests {
    use super::*;

    use crate::arm::rotation_angle;

    #[test]
    fn zyz_recomposes_its_rotation_and_so_does_its_pair() {
        for (a, b, c) in [(0.3, 0.8, -1.2), (-2.0, 2.5, 0.4), (1.0, -0.7, 3.0)] {
            let m =
                DMat3::from_rotation_z(a) * DMat3::from_rotation_y(b) * DMat3::from_rotation_z(c);
            let (phi, theta, psi) = zyz(&m);
            // And the other solution of the pair, as the flipped wrist takes it.
            for (phi, theta, psi) in [(phi, theta, psi), (phi + PI, -theta, psi + PI)] {
                let back = DMat3::from_rotation_z(phi)
                    * DMat3::from_rotation_y(theta)
                    * DMat3::from_rotation_z(psi);
                assert!(back.abs_diff_eq(m, 1e-12));
            }
            assert!(theta >= 0.0);
        }
    }

    #[test]
    fn every_configuration_of_random_poses_is_found_and_reproduces_the_pose() {
        let puma = Arm::puma560();
        let mut seed = 0x2545_f491_4f6c_dd1du64;
        let mut next = || {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            (seed >> 11) as f64 / (1u64 << 53) as f64
        };
        for _ in 0..10_000 {
            let r = puma.joint_ranges_rad();
            let q: ArmJoints = std::array::from_fn(|j| r[j].min + next() * (r[j].max - r[j].min));
            let pose = puma.forward(&q);
            let solutions = puma
                .inverse(&pose)
                .expect("a posture's own pose is reachable");
            // The posture that made the pose is among them (up to whole turns).
            let found = solutions.iter().any(|s| {
                s.joints
                    .iter()
                    .zip(&q)
                    .all(|(a, b)| wrap(a - b).abs() < 1e-8)
            });
            assert!(found, "{q:?}: {solutions:?}");
            for s in &solutions {
                let reached = puma.forward(&s.joints);
                assert!((reached.translation - pose.translation).length() < 1e-10);
                assert!(
                    rotation_angle(reached.rotation, pose.rotation) < 1e-10
                        || s.margins.wrist < 1e-6
                );
                assert_eq!(s.within_ranges, puma.within_ranges(&s.joints));
            }
        }
    }

    #[test]
    fn poses_out_of_reach_and_other_arms_are_refused_with_the_reason() {
        let puma = Arm::puma560();
        let far = DPose3::from_translation(DVec3::new(2.0, 0.0, 0.7));
        let e = puma.inverse(&far).unwrap_err();
        assert!(e.to_string().contains("outside the arm's reach"), "{e}");
        let on_axis = DPose3::from_translation(DVec3::new(0.0, 0.01, 1.0));
        let e = puma.inverse(&on_axis).unwrap_err();
        assert!(
            e.to_string().contains("nearer than the shoulder offset"),
            "{e}"
        );
        let nan = DPose3::from_translation(DVec3::new(f64::NAN, 0.0, 1.0));
        assert!(matches!(puma.inverse(&nan), Err(Error::NonFinite { .. })));
        let mut links = *puma.links();
        links[4].a_m = 0.05;
        let bent = Arm::new("bent.toml", "bent", links, *puma.joint_ranges_rad()).unwrap();
        let e = bent.inverse(&far).unwrap_err();
        assert!(e.to_string().contains("joints[4].a_m"), "{e}");
    }

    #[test]
    fn singularity_margins_vanish_at_the_singular_postures() {
        let puma = Arm::puma560();
        // qz has theta5 = 0: the wrist is singular.
        let solutions = puma.inverse(&puma.forward(&[0.0; 6])).unwrap();
        assert!(solutions.iter().any(|s| s.margins.wrist < 1e-9));
        // Elbow nearly stretched: the forearm in line with the upper arm at theta3 = -atan2(d4, a3).
        let stretched = [
            0.2,
            0.5,
            1e-7 - puma.links()[3].d_m.atan2(puma.links()[2].a_m),
            0.3,
            0.6,
            0.1,
        ];
        let solutions = puma.inverse(&puma.forward(&stretched)).unwrap();
        assert!(solutions.iter().all(|s| s.margins.elbow < 1e-3));
        // Away from all three, every margin is sizeable.
        let solutions = puma
            .inverse(&puma.forward(&[0.3, 0.9, -2.1, 0.4, 0.7, -0.2]))
            .unwrap();
        assert!(solutions
            .iter()
            .all(|s| s.margins.wrist > 0.1 && s.margins.elbow > 0.1 && s.margins.shoulder_m > 0.1));
    }
}
