//! Holding under a disturbance (gravity): the largest multiple of a force at the centre that the
//! contacts can balance with bounded grip, and the least friction that holds.
//!
//! Each contact's force is a nonnegative combination of its friction-pyramid edges (the same
//! edges as the wrench space: `cone_edges` sides inscribed in the Coulomb cone, each with unit
//! normal component, so the weights sum to the normal force; a soft finger's edges carry
//! `+-torsional_friction_m` of torque about the normal per newton). The pyramid lies inside the
//! cone, so the answer is conservative: a grasp held here is held by the cone; with 8 edges the
//! tangential reach between edges is `cos(pi/8) = 92%` of the cone's.
//!
//! The LP: maximise `alpha` subject to
//! `sum_i f_i + alpha d = 0`, `sum_i (p_i - c) x f_i + tau_i n_i = 0` (the disturbance acts at the
//! centre `c`), `normal_i <= max_normal_n[i]`, edge weights and `alpha` nonnegative.

use glam::DVec3;
use serde::Serialize;

use super::lp::{maximise, LinearProgram, LpOutcome};
use super::wrench::{edges, invalid, validate, Edge};
use super::{Contact, WrenchSpaceOptions};
use crate::error::{Error, Result};

/// The largest `alpha` reported; a larger one (a zero or negligible disturbance) is capped here
/// and flagged [`Holding::unbounded`].
pub const ALPHA_CAP: f64 = 1e6;

/// [`least_friction`] searches `mu` in `[0, LEAST_FRICTION_MAX]`.
pub const LEAST_FRICTION_MAX: f64 = 10.0;

/// [`least_friction`]'s bisection stops when its bracket is this narrow.
pub const LEAST_FRICTION_TOLERANCE: f64 = 1e-6;

/// One contact's force at the optimum.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize)]
pub struct ContactForce {
    /// The force the finger applies to the object (N), in the contacts' frame.
    pub force_n: DVec3,
    /// Its component along the contact normal (N), at most the contact's `max_normal_n`.
    pub normal_n: f64,
    /// The torque about the normal (N m): soft fingers only, 0 for point contacts.
    pub torsion_nm: f64,
}

/// The result of [`holding`].
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Holding {
    /// The largest multiple of the disturbance the contacts balance: the grasp holds against
    /// the disturbance itself when `alpha >= 1`. 0 when they cannot balance any of it.
    pub alpha: f64,
    /// `alpha` was capped at [`ALPHA_CAP`] (no disturbance, or a negligible one).
    pub unbounded: bool,
    /// One optimal set of contact forces (a vertex of the LP: not unique in general), in contact
    /// order. They balance `alpha` times the disturbance.
    pub forces: Vec<ContactForce>,
}

/// The largest multiple `alpha` of the disturbance force `disturbance_n` (N, applied at
/// `options.centre`, e.g. `m g` along gravity) that the contacts balance, each pressing with at
/// most `max_normal_n[i]` newtons (0 = the finger does not press), with the contacts' own friction.
///
/// ```
/// use handplan::glam::DVec3;
/// use handplan::grasp::quality::{holding, Contact, WrenchSpaceOptions};
///
/// // A 35 mm ball squeezed at +-x with 5 N, mu = 0.5, against 2 N of weight: alpha = 2 mu F / W.
/// let r = 0.035;
/// let contacts = [
///     Contact::point(DVec3::new(r, 0.0, 0.0), DVec3::NEG_X, 0.5),
///     Contact::point(DVec3::new(-r, 0.0, 0.0), DVec3::X, 0.5),
/// ];
/// let options = WrenchSpaceOptions::new(DVec3::ZERO, r);
/// let held = holding(&contacts, &[5.0, 5.0], DVec3::new(0.0, 0.0, -2.0), &options)?;
/// assert!((held.alpha - 2.5).abs() < 1e-9);
/// # Ok::<(), handplan::Error>(())
/// ```
pub fn holding(
    contacts: &[Contact],
    max_normal_n: &[f64],
    disturbance_n: DVec3,
    options: &WrenchSpaceOptions,
) -> Result<Holding> {
    validate(contacts, options)?;
    validate_holding(contacts, max_normal_n, disturbance_n)?;
    solve(contacts, max_normal_n, disturbance_n, options, None)
}

/// The smallest Coulomb coefficient, the same at every contact (overriding theirs; a soft
/// finger's torsional coefficient is kept), at which the contacts hold the disturbance
/// (`alpha >= 1`, see [`holding`]): by bisection to [`LEAST_FRICTION_TOLERANCE`], returning the
/// upper end of the bracket (a coefficient that holds). `Some(0.0)` if the grasp holds without
/// friction; `None` if even [`LEAST_FRICTION_MAX`] does not hold.
///
/// ```
/// use handplan::glam::DVec3;
/// use handplan::grasp::quality::{least_friction, Contact, WrenchSpaceOptions};
///
/// let r = 0.035;
/// let contacts = [
///     Contact::point(DVec3::new(r, 0.0, 0.0), DVec3::NEG_X, 1.0),
///     Contact::point(DVec3::new(-r, 0.0, 0.0), DVec3::X, 1.0),
/// ];
/// let options = WrenchSpaceOptions::new(DVec3::ZERO, r);
/// // 2 mu F = W: mu = 2 / (2 * 5) = 0.2.
/// let mu = least_friction(&contacts, &[5.0, 5.0], DVec3::new(0.0, 0.0, -2.0), &options)?;
/// assert!((mu.unwrap() - 0.2).abs() < 2e-6);
/// # Ok::<(), handplan::Error>(())
/// ```
pub fn least_friction(
    contacts: &[Contact],
    max_normal_n: &[f64],
    disturbance_n: DVec3,
    options: &WrenchSpaceOptions,
) -> Result<Option<f64>> {
    validate(contacts, options)?;
    validate_holding(contacts, max_normal_n, disturbance_n)?;
    let holds = |mu: f64| -> Result<bool> {
        Ok(solve(contacts, max_normal_n, disturbance_n, options, Some(mu))?.alpha >= 1.0)
    };
    if holds(0.0)? {
        return Ok(Some(0.0));
    }
    if !holds(LEAST_FRICTION_MAX)? {
        return Ok(None);
    }
    let (mut low, mut high) = (0.0, LEAST_FRICTION_MAX);
    while high - low > LEAST_FRICTION_TOLERANCE {
        let middle = 0.5 * (low + high);
        if holds(middle)? {
            high = middle;
        } else {
            low = middle;
        }
    }
    Ok(Some(high))
}

fn validate_holding(
    contacts: &[Contact],
    max_normal_n: &[f64],
    disturbance_n: DVec3,
) -> Result<()> {
    if max_normal_n.len() != contacts.len() {
        return Err(invalid(
            None,
            "max_normal_n",
            &format!("{} values", max_normal_n.len()),
            &format!(
                "give one maximum normal force per contact ({})",
                contacts.len()
            ),
        ));
    }
    for (i, &f) in max_normal_n.iter().enumerate() {
        if !(f.is_finite() && f >= 0.0) {
            return Err(invalid(
                Some(i),
                "max_normal_n",
                &f.to_string(),
                "the largest normal force the finger applies must be finite and >= 0 N (0 = it \
                 does not press)",
            ));
        }
    }
    for (axis, value) in ["x", "y", "z"].iter().zip(disturbance_n.to_array()) {
        if !value.is_finite() {
            return Err(invalid(
                None,
                &format!("disturbance_n.{axis}"),
                &value.to_string(),
                "the disturbance force (N, e.g. m g along gravity) must be finite",
            ));
        }
    }
    Ok(())
}

/// The holding LP, with every contact's friction replaced by `friction` if given. Forces are
/// in units of the largest of the grips and the disturbance, so the LP is of order one.
fn solve(
    contacts: &[Contact],
    max_normal_n: &[f64],
    disturbance_n: DVec3,
    options: &WrenchSpaceOptions,
    friction: Option<f64>,
) -> Result<Holding> {
    let weight = disturbance_n.length();
    let unit = max_normal_n.iter().fold(weight, |m, &f| m.max(f));
    let mut all_edges: Vec<Edge> = Vec::new();
    let mut counts = Vec::with_capacity(contacts.len());
    for contact in contacts {
        let before = all_edges.len();
        edges(
            contact,
            options.cone_edges,
            friction.unwrap_or(contact.friction),
            &mut all_edges,
        );
        counts.push(all_edges.len() - before);
    }
    let zero = vec![ContactForce::default(); contacts.len()];
    // A zero or negligible disturbance: any multiple of it is held.
    if weight == 0.0 || !unit.is_finite() || weight / unit < 1e-300 {
        return Ok(Holding {
            alpha: ALPHA_CAP,
            unbounded: true,
            forces: zero,
        });
    }

    let variables = all_edges.len() + 1;
    let alpha_column = all_edges.len();
    let mut equalities = vec![0.0; 6 * variables];
    let mut column = 0;
    for (contact, &count) in contacts.iter().zip(&counts) {
        let lever = contact.point - options.centre;
        let normal = contact.normal.normalize();
        for edge in &all_edges[column..column + count] {
            let torque =
                (lever.cross(edge.force) + edge.torsion_m * normal) / options.torque_scale_m;
            for (k, value) in edge
                .force
                .to_array()
                .into_iter()
                .chain(torque.to_array())
                .enumerate()
            {
                equalities[k * variables + column] = value;
            }
            column += 1;
        }
    }
    let direction = disturbance_n / weight;
    for (k, value) in direction.to_array().into_iter().enumerate() {
        equalities[k * variables + alpha_column] = value;
    }
    let mut upper_rows = vec![0.0; contacts.len() * variables];
    let mut column = 0;
    for (i, &count) in counts.iter().enumerate() {
        upper_rows[i * variables + column..i * variables + column + count].fill(1.0);
        column += count;
    }
    let upper_rhs: Vec<f64> = max_normal_n.iter().map(|f| f / unit).collect();
    let mut objective = vec![0.0; variables];
    objective[alpha_column] = 1.0;
    let lp = LinearProgram {
        variables,
        objective: &objective,
        equalities: &equalities,
        equality_rhs: &[0.0; 6],
        upper_rows: &upper_rows,
        upper_rhs: &upper_rhs,
    };
    let outcome = maximise(&lp).map_err(|stalled| Error::Infeasible {
        phase: "grasp_quality".into(),
        finger: "all".into(),
        time_s: 0.0,
        reason: format!(
            "the holding LP did not converge in {} pivots (rounding on nearly degenerate \
             contacts); perturb the contacts slightly",
            stalled.pivots
        ),
    })?;
    let x = match outcome {
        LpOutcome::Optimal { x, .. } => x,
        // alpha = 0 with no force is always feasible, and the grips bound alpha: neither happens.
        LpOutcome::Infeasible | LpOutcome::Unbounded => {
            return Ok(Holding {
                alpha: 0.0,
                unbounded: false,
                forces: zero,
            })
        }
    };
    let mut alpha = x[alpha_column] * unit / weight;
    let mut shrink = 1.0;
    let unbounded = alpha.is_nan() || alpha > ALPHA_CAP;
    if unbounded {
        shrink = ALPHA_CAP / alpha;
        alpha = ALPHA_CAP;
    }
    let mut forces = Vec::with_capacity(contacts.len());
    let mut column = 0;
    for &count in &counts {
        let mut force = ContactForce::default();
        for (edge, &w) in all_edges[column..column + count].iter().zip(&x[column..]) {
            let newtons = w * unit * shrink;
            force.force_n += newtons * edge.force;
            force.normal_n += newtons;
            force.torsion_nm += newtons * edge.torsion_m;
        }
        forces.push(force);
        column += count;
    }
    Ok(Holding {
        alpha,
        unbounded,
        forces,
    })
}
