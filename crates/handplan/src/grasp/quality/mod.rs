//! Grasp quality: wrench spaces of frictional contacts, force closure, the Ferrari-Canny epsilon
//! and volume metrics (L1 and L-infinity), leave-one-out margins for finger gaiting, and holding
//! against a disturbance such as gravity.
//!
//! Pure math: no I/O, no clock, no global state, no panics. Invalid input is an
//! [`Error::InvalidContact`] naming the contact (or `None` for an
//! option or the disturbance), the field, the value and the fix. Two limits are
//! [`Error::Infeasible`] (phase `grasp_quality`): an L-infinity
//! space of more than [`MAX_MINKOWSKI_POINTS`] points, and an LP that does not converge in its
//! pivot bound (not expected: it guards rounding).
//!
//! # Conventions
//!
//! * Units SI (m, N). Points, normals, the centre and forces in any one frame the caller chooses
//!   (object frame or palm frame: any one frame, the same for all).
//! * A [`Contact`]'s normal is unit (within [`wrench::NORMAL_TOLERANCE`] = 1e-6, then
//!   normalised) and points **into** the object: the direction the finger pushes.
//! * Friction pyramid, as GraspIt!: the tangents of its `Contact` constructor (`t1 = n x X`, or
//!   `n x Z` when `n` is along `X`; `t2 = n x t1`), `cone_edges` edges (default 8, as
//!   `PointContact::setUpFrictionEdges`), edge forces `n + mu (cos phi_k t1 + sin phi_k t2)`
//!   with `phi_k = 2 pi k / cone_edges` (`Contact::wrenchFromFrictionEdge`). Each has a unit
//!   normal component (one newton of normal force), so the L1 wrench space bounds the **sum of
//!   the normal forces** by 1, as GraspIt!'s. The edges lie on the cone: the pyramid is
//!   inscribed, conservative.
//! * Primitive wrench `[f, (p - c) x f / torque_scale_m]`, force then torque, with `c` the torque
//!   reference (the object's centre of mass) and `torque_scale_m` as GraspIt!'s division of the
//!   torque by the object's `getMaxRadius()` in `wrenchFromFrictionEdge` (for a sphere its
//!   radius), which makes torques commensurate with forces. Epsilon is then in newtons per newton
//!   of total normal force.
//! * Soft fingers (`torsional_friction_m = Some(gamma)`): each pyramid edge twice, with torque
//!   `+gamma n` and `-gamma n` about the normal: the decoupled linear soft-finger model
//!   `|f_t| <= mu f_n`, `|tau_n| <= gamma f_n` (Murray, Li and Sastry 1994, sec. 5.2).
//!   **GraspIt! differs**: its `SoftContact` samples a friction *ellipsoid* coupling the two
//!   (`(f_t / mu)^2 + (tau_n / (mu e))^2 <= f_n^2`, 20 edges at five latitudes), which is more
//!   conservative when friction and torsion are both near their limits.
//! * Coincident contacts (same point and normal) are legal: a degenerate grasp, not an error.
//!
//! # Metrics
//!
//! * [`epsilon_l1`]: GraspIt!'s `QualEpsilon` on its L1 GWS: the hull of the union of all
//!   primitive wrenches, and the smallest facet offset `min_f b_f` (`n_f . w <= b_f` inside).
//!   Positive: the radius of the largest origin-centred ball in the hull, i.e. the largest
//!   disturbance wrench (any direction) the grasp resists with unit total normal force.
//!   Zero: the origin is on the boundary (not force closure). Negative: the origin is outside,
//!   and `-epsilon` is the farthest it lies beyond any facet's hyperplane, a lower bound on its
//!   distance to the hull (not a distance: adding contacts can make it more negative).
//!   **GraspIt! differs**: it returns -1 for every non-force-closure grasp. A force-closure grasp
//!   builds only the hull near the inscribed ball ([`hull::nearest_facet_offset`]), any other the
//!   whole hull.
//! * [`volume_l1`]: the hull's six-dimensional volume (GraspIt!'s `QualVolume`).
//! * [`epsilon_linf`]: GraspIt!'s L-infinity GWS (`LInfGWS::build`): the hull of the Minkowski
//!   sum, over contacts, of each contact's primitive wrenches **and the zero wrench** (GraspIt!'s
//!   `minkowskiSum` recurses with "no contribution from this contact" too), i.e. every normal
//!   force at most 1 separately. The origin is then always in the hull: epsilon is 0 without
//!   force closure, never negative. It costs `prod (edges_i + 1)` points (9^4 = 6561 for four
//!   8-edge contacts); more than [`MAX_MINKOWSKI_POINTS`] is refused.
//! * Degenerate wrench sets (spanning fewer than six dimensions, see [`hull::FLAT_TOLERANCE`]):
//!   epsilon and volume are 0 (GraspIt!'s Qhull call fails there and it reports no hull).
//! * [`force_closure`]: origin strictly inside the hull of the primitive wrenches, by rank and an
//!   LP instead of the hull (much cheaper): rank 6 and
//!   `max t' s.t. W lambda = 0, sum lambda = 1, lambda_i >= t' / m` above
//!   [`FORCE_CLOSURE_TOLERANCE`]. It agrees with `epsilon_l1 > 0` away from the boundary
//!   (`|epsilon_l1|` above about 1e-9).
//!
//! The hull is exact to rounding (about 1e-12 here; checked against Qhull to 1e-9 on 1,100
//! grasps). GraspIt! calls Qhull with `Qx C-0.0001`, pre-merging facets whose centrums are
//! within 1e-4, so its epsilon may differ from this one by up to that much.
//!
//! [`holding`](holding()) and [`least_friction`] answer "does it hold against gravity", with
//! per-finger grip limits.

use glam::DVec3;
use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};

mod holding;
pub mod hull;
mod lp;
pub mod wrench;

#[cfg(test)]
mod tests;

pub use holding::{
    holding, least_friction, ContactForce, Holding, ALPHA_CAP, LEAST_FRICTION_MAX,
    LEAST_FRICTION_TOLERANCE,
};
pub use wrench::{primitive_wrenches, tangent_frame};

use hull::{convex_hull, nearest_facet_offset, Hull};
use lp::{maximise, LinearProgram, LpOutcome};
use wrench::{minkowski_points, unchecked_wrenches, validate, wrench_count};

/// A wrench: force (N) then torque divided by the torque scale (N), `[fx, fy, fz, tx, ty, tz]`.
pub type Wrench = [f64; 6];

/// The L-infinity GWS refuses to build a hull of more Minkowski-sum points than this.
pub const MAX_MINKOWSKI_POINTS: usize = 200_000;

/// [`force_closure`] needs the LP's `t'` (`m` times the smallest weight of a convex combination
/// of the `m` primitive wrenches that sums to zero; 1 when the origin is their centroid) above
/// this, and the wrenches' rank 6 at [`hull::FLAT_TOLERANCE`].
pub const FORCE_CLOSURE_TOLERANCE: f64 = 1e-9;

/// One contact between a fingertip and the object.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Contact {
    /// Where the finger touches the object (m).
    pub point: DVec3,
    /// Unit, pointing into the object: the direction the finger pushes.
    pub normal: DVec3,
    /// The Coulomb coefficient `mu` (0 = frictionless).
    pub friction: f64,
    /// Soft finger: the torsional coefficient (m), the largest torque about the normal per newton
    /// of normal force. `None`: a point contact with friction.
    pub torsional_friction_m: Option<f64>,
}

impl Contact {
    /// A point contact with friction.
    pub fn point(point: DVec3, normal: DVec3, friction: f64) -> Contact {
        Contact {
            point,
            normal,
            friction,
            torsional_friction_m: None,
        }
    }

    /// A soft-finger contact: friction and torsion about the normal.
    pub fn soft(point: DVec3, normal: DVec3, friction: f64, torsional_friction_m: f64) -> Contact {
        Contact {
            point,
            normal,
            friction,
            torsional_friction_m: Some(torsional_friction_m),
        }
    }
}

/// How contacts become wrenches.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct WrenchSpaceOptions {
    /// Edges of each friction pyramid (3 to [`wrench::MAX_CONE_EDGES`]; GraspIt! uses 8).
    pub cone_edges: usize,
    /// The torque reference: the object's centre of mass (m).
    pub centre: DVec3,
    /// Torques are divided by this length (m): GraspIt! uses the object's `getMaxRadius()`, its
    /// largest radius; for a sphere, its radius.
    pub torque_scale_m: f64,
}

impl WrenchSpaceOptions {
    /// Eight-edge pyramids, torques about `centre` divided by `torque_scale_m`.
    pub fn new(centre: DVec3, torque_scale_m: f64) -> WrenchSpaceOptions {
        WrenchSpaceOptions {
            cone_edges: 8,
            centre,
            torque_scale_m,
        }
    }
}

/// The metrics of one grasp.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Quality {
    /// Ferrari-Canny epsilon of the L1 GWS (signed; see the [module docs](self)).
    pub epsilon_l1: f64,
    /// Volume of the L1 GWS.
    pub volume_l1: f64,
    /// Epsilon of the L-infinity GWS, when asked for (it is costlier).
    pub epsilon_linf: Option<f64>,
    /// Force closure, by the LP ([`force_closure`]).
    pub force_closure: bool,
}

/// The grasp without each of its contacts in turn (finger gaiting: which finger may lift).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct LeaveOneOut {
    /// `epsilon_l1[i]`: the L1 epsilon of the other contacts (0 when there are none).
    pub epsilon_l1: Vec<f64>,
    /// `force_closure[i]`: whether the other contacts are force closure.
    pub force_closure: Vec<bool>,
}

/// Whether the contacts are force closure: the origin strictly inside the hull of their
/// primitive wrenches (any wrench can be resisted), by a rank test and a small LP.
///
/// ```
/// use handplan::glam::DVec3;
/// use handplan::grasp::quality::{force_closure, Contact, WrenchSpaceOptions};
///
/// // Three contacts 120 degrees apart on a ball's equator.
/// let ring = |mu: f64| -> Vec<Contact> {
///     (0..3)
///         .map(|k| {
///             let a = k as f64 * 2.0 * std::f64::consts::PI / 3.0;
///             let out = DVec3::new(a.cos(), a.sin(), 0.0);
///             Contact::point(0.035 * out, -out, mu)
///         })
///         .collect()
/// };
/// let options = WrenchSpaceOptions::new(DVec3::ZERO, 0.035);
/// assert!(force_closure(&ring(0.5), &options)?);
/// assert!(!force_closure(&ring(0.0), &options)?);
/// # Ok::<(), handplan::Error>(())
/// ```
pub fn force_closure(contacts: &[Contact], options: &WrenchSpaceOptions) -> Result<bool> {
    validate(contacts, options)?;
    wrenches_force_closure(&unchecked_wrenches(contacts, options))
}

/// The Ferrari-Canny epsilon of the L1 grasp wrench space (signed: positive is force closure,
/// see the [module docs](self)); 0 for a degenerate wrench set.
///
/// ```
/// use handplan::glam::DVec3;
/// use handplan::grasp::quality::{epsilon_l1, Contact, WrenchSpaceOptions};
///
/// let r = 0.035;
/// let contacts: Vec<Contact> = [180.0f64, 60.0, 0.0, -60.0]
///     .iter()
///     .map(|az| {
///         let (a, e) = (az.to_radians(), 7.5f64.to_radians());
///         let out = DVec3::new(e.cos() * a.cos(), e.cos() * a.sin(), e.sin());
///         Contact::point(r * out, -out, 1.0)
///     })
///     .collect();
/// let epsilon = epsilon_l1(&contacts, &WrenchSpaceOptions::new(DVec3::ZERO, r))?;
/// assert!(epsilon > 0.05);
/// # Ok::<(), handplan::Error>(())
/// ```
pub fn epsilon_l1(contacts: &[Contact], options: &WrenchSpaceOptions) -> Result<f64> {
    validate(contacts, options)?;
    let wrenches = unchecked_wrenches(contacts, options);
    let closure = wrenches_force_closure(&wrenches)?;
    wrenches_epsilon(&wrenches, closure)
}

/// The six-dimensional volume of the L1 grasp wrench space; 0 for a degenerate wrench set.
pub fn volume_l1(contacts: &[Contact], options: &WrenchSpaceOptions) -> Result<f64> {
    validate(contacts, options)?;
    Ok(match convex_hull(&unchecked_wrenches(contacts, options))? {
        Hull::Full(hull) => hull.volume(),
        Hull::Degenerate { .. } => 0.0,
    })
}

/// The epsilon of GraspIt!'s L-infinity grasp wrench space (each normal force at most 1; the
/// Minkowski sum of every contact's wrenches and zero); 0 for a degenerate set. More than
/// [`MAX_MINKOWSKI_POINTS`] points is an [`Error::Infeasible`].
pub fn epsilon_linf(contacts: &[Contact], options: &WrenchSpaceOptions) -> Result<f64> {
    validate(contacts, options)?;
    let Some(points) = minkowski_points(contacts, options, MAX_MINKOWSKI_POINTS) else {
        let count: f64 = contacts
            .iter()
            .map(|c| (wrench_count(c, options) + 1) as f64)
            .product();
        return Err(Error::Infeasible {
            phase: "grasp_quality".into(),
            finger: "all".into(),
            time_s: 0.0,
            reason: format!(
                "the L-infinity wrench space of {} contacts has {count:e} Minkowski-sum points \
                 (at most {MAX_MINKOWSKI_POINTS}); use fewer cone edges or contacts, or epsilon_l1",
                contacts.len()
            ),
        });
    };
    // The zero wrench is among the points: without force closure the origin is on the boundary.
    if !wrenches_force_closure(&unchecked_wrenches(contacts, options))? {
        return Ok(0.0);
    }
    Ok(nearest_facet_offset(&points)?.unwrap_or(0.0))
}

/// Every metric of the grasp, the L-infinity epsilon only if `include_linf`.
pub fn quality(
    contacts: &[Contact],
    options: &WrenchSpaceOptions,
    include_linf: bool,
) -> Result<Quality> {
    validate(contacts, options)?;
    let wrenches = unchecked_wrenches(contacts, options);
    let (epsilon_l1, volume_l1) = match convex_hull(&wrenches)? {
        Hull::Full(hull) => (hull.min_offset(), hull.volume()),
        Hull::Degenerate { .. } => (0.0, 0.0),
    };
    let epsilon_linf = if include_linf {
        Some(epsilon_linf(contacts, options)?)
    } else {
        None
    };
    Ok(Quality {
        epsilon_l1,
        volume_l1,
        epsilon_linf,
        force_closure: wrenches_force_closure(&wrenches)?,
    })
}

/// The L1 epsilon and force closure of the grasp without contact `i`, for every `i`, in contact
/// order.
///
/// ```
/// use handplan::glam::DVec3;
/// use handplan::grasp::quality::{leave_one_out, Contact, WrenchSpaceOptions};
///
/// // Four contacts on the equator, mu = 0.5: any three of them still hold.
/// let contacts: Vec<Contact> = (0..4)
///     .map(|k| {
///         let a = k as f64 * std::f64::consts::FRAC_PI_2;
///         let out = DVec3::new(a.cos(), a.sin(), 0.0);
///         Contact::point(0.035 * out, -out, 0.5)
///     })
///     .collect();
/// let without = leave_one_out(&contacts, &WrenchSpaceOptions::new(DVec3::ZERO, 0.035))?;
/// assert!(without.force_closure.iter().all(|&fc| fc));
/// assert!(without.epsilon_l1.iter().all(|&e| e > 0.0));
/// # Ok::<(), handplan::Error>(())
/// ```
pub fn leave_one_out(contacts: &[Contact], options: &WrenchSpaceOptions) -> Result<LeaveOneOut> {
    validate(contacts, options)?;
    let wrenches = unchecked_wrenches(contacts, options);
    let mut starts = Vec::with_capacity(contacts.len() + 1);
    starts.push(0);
    for contact in contacts {
        starts.push(starts[starts.len() - 1] + wrench_count(contact, options));
    }
    let mut result = LeaveOneOut {
        epsilon_l1: Vec::with_capacity(contacts.len()),
        force_closure: Vec::with_capacity(contacts.len()),
    };
    let mut others = Vec::with_capacity(wrenches.len());
    for i in 0..contacts.len() {
        others.clear();
        others.extend_from_slice(&wrenches[..starts[i]]);
        others.extend_from_slice(&wrenches[starts[i + 1]..]);
        let closure = wrenches_force_closure(&others)?;
        result.epsilon_l1.push(wrenches_epsilon(&others, closure)?);
        result.force_closure.push(closure);
    }
    Ok(result)
}

/// The L1 epsilon of a set of wrenches (0 when degenerate or empty): with force closure only the
/// hull near its inscribed ball is built ([`nearest_facet_offset`]), without it the whole hull
/// (the negative value needs every facet).
fn wrenches_epsilon(wrenches: &[Wrench], force_closure: bool) -> Result<f64> {
    if force_closure {
        return Ok(nearest_facet_offset(wrenches)?.unwrap_or(0.0));
    }
    Ok(match convex_hull(wrenches)? {
        Hull::Full(hull) => hull.min_offset(),
        Hull::Degenerate { .. } => 0.0,
    })
}

/// Force closure of a set of (finite) wrenches: rank 6 and the LP's `t'` above tolerance.
fn wrenches_force_closure(wrenches: &[Wrench]) -> Result<bool> {
    let m = wrenches.len();
    if m < 7 {
        return Ok(false);
    }
    let extent = wrenches
        .iter()
        .flatten()
        .fold(0.0f64, |e, w| e.max(w.abs()));
    if !(extent > 0.0 && extent.is_finite()) {
        return Ok(false);
    }
    let scale = 2f64.powi(extent.log2().ceil() as i32);
    if rank(wrenches, scale) < 6 {
        return Ok(false);
    }
    // Variables mu_1..mu_m >= 0 and t' >= 0, with lambda_i = mu_i + t' / m.
    let variables = m + 1;
    let mut equalities = vec![0.0; 7 * variables];
    for (i, w) in wrenches.iter().enumerate() {
        for k in 0..6 {
            let value = w[k] / scale;
            equalities[k * variables + i] = value;
            equalities[k * variables + m] += value / m as f64;
        }
        equalities[6 * variables + i] = 1.0;
    }
    equalities[6 * variables + m] = 1.0;
    let mut objective = vec![0.0; variables];
    objective[m] = 1.0;
    let lp = LinearProgram {
        variables,
        objective: &objective,
        equalities: &equalities,
        equality_rhs: &[0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0],
        upper_rows: &[],
        upper_rhs: &[],
    };
    match maximise(&lp) {
        Ok(LpOutcome::Optimal { value, .. }) => Ok(value > FORCE_CLOSURE_TOLERANCE),
        Ok(LpOutcome::Infeasible | LpOutcome::Unbounded) => Ok(false),
        Err(stalled) => Err(Error::Infeasible {
            phase: "grasp_quality".into(),
            finger: "all".into(),
            time_s: 0.0,
            reason: format!(
                "the force-closure LP did not converge in {} pivots (rounding on nearly \
                 degenerate contacts); perturb the contacts slightly",
                stalled.pivots
            ),
        }),
    }
}

/// The rank of the wrenches (scaled by `1 / scale`), by elimination with complete pivoting at
/// [`hull::FLAT_TOLERANCE`].
fn rank(wrenches: &[Wrench], scale: f64) -> usize {
    let mut rows: Vec<Wrench> = wrenches.iter().map(|w| w.map(|c| c / scale)).collect();
    let mut columns = [0, 1, 2, 3, 4, 5];
    for k in 0..6 {
        let (mut pr, mut pc, mut best) = (k, k, 0.0);
        for (r, row) in rows.iter().enumerate().skip(k) {
            for c in k..6 {
                if row[columns[c]].abs() > best {
                    (pr, pc, best) = (r, c, row[columns[c]].abs());
                }
            }
        }
        if best <= hull::FLAT_TOLERANCE {
            return k;
        }
        rows.swap(k, pr);
        columns.swap(k, pc);
        let pivot_row = rows[k];
        let pivot = pivot_row[columns[k]];
        for row in rows.iter_mut().skip(k + 1) {
            let factor = row[columns[k]] / pivot;
            if factor != 0.0 {
                for &c in &columns[k..] {
                    row[c] -= factor * pivot_row[c];
                }
            }
        }
    }
    6
}
