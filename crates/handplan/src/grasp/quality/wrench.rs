//! Contacts to primitive wrenches: validation, the tangent frame, the friction-pyramid edges, the
//! L-infinity (Minkowski-sum) point set.

use glam::DVec3;

use super::{Contact, Wrench, WrenchSpaceOptions};
use crate::error::{Error, Result};

/// How far the length of a contact normal may be from 1 (the normal is then normalised).
pub const NORMAL_TOLERANCE: f64 = 1e-6;

/// The fewest friction-pyramid edges per contact.
pub const MIN_CONE_EDGES: usize = 3;

/// The most friction-pyramid edges per contact (the hull's cost grows with them; 8, GraspIt's
/// choice, is within a few percent of the cone).
pub const MAX_CONE_EDGES: usize = 256;

/// The largest Coulomb (or torsional, per torque scale) coefficient accepted: above it the value
/// is not a friction coefficient but an error of units or of sign.
pub const MAX_FRICTION: f64 = 1e6;

/// The farthest a contact may be from the torque reference, in torque scales: farther, it is not
/// on the object, or the torque scale is in the wrong units.
pub const MAX_LEVER: f64 = 1e6;

/// One friction-pyramid edge of a contact: a force with unit normal component (one newton of
/// normal force) and the torque about the normal it carries per newton (soft fingers).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Edge {
    /// `n + mu (cos phi t1 + sin phi t2)` (N per N of normal force).
    pub force: DVec3,
    /// Torque about `n` (N m per N of normal force): `+-torsional_friction_m`, or 0.
    pub torsion_m: f64,
}

/// GraspIt!'s contact tangents (`Contact::Contact`): `t1 = n x X` (or `n x Z` when `n` is along
/// `X`), normalised; `t2 = n x t1`; so `(t1, t2, n)` is right-handed. `normal` must be unit.
pub fn tangent_frame(normal: DVec3) -> (DVec3, DVec3) {
    let t1 = if normal.x.abs() > 1.0 - 1e-12 {
        normal.cross(DVec3::Z)
    } else {
        normal.cross(DVec3::X)
    }
    .normalize();
    (t1, normal.cross(t1))
}

/// The edges of `contact`'s friction pyramid with `cone_edges` sides and Coulomb coefficient
/// `friction`: `cone_edges` of them for a point contact, `2 cone_edges` for a soft finger (each
/// side with `+torsion` then `-torsion`). The contact must be valid.
pub(crate) fn edges(contact: &Contact, cone_edges: usize, friction: f64, out: &mut Vec<Edge>) {
    let normal = contact.normal.normalize();
    let (t1, t2) = tangent_frame(normal);
    for k in 0..cone_edges {
        let phi = std::f64::consts::TAU * k as f64 / cone_edges as f64;
        let (sin, cos) = phi.sin_cos();
        let force = normal + friction * (cos * t1 + sin * t2);
        match contact.torsional_friction_m {
            Some(torsion) => {
                out.push(Edge {
                    force,
                    torsion_m: torsion,
                });
                out.push(Edge {
                    force,
                    torsion_m: -torsion,
                });
            }
            None => out.push(Edge {
                force,
                torsion_m: 0.0,
            }),
        }
    }
}

/// The wrench of `edge` at `contact`: `[f, ((p - c) x f + torsion n) / torque_scale]`.
pub(crate) fn edge_wrench(contact: &Contact, edge: &Edge, options: &WrenchSpaceOptions) -> Wrench {
    let lever = contact.point - options.centre;
    let torque = (lever.cross(edge.force) + edge.torsion_m * contact.normal.normalize())
        / options.torque_scale_m;
    [
        edge.force.x,
        edge.force.y,
        edge.force.z,
        torque.x,
        torque.y,
        torque.z,
    ]
}

/// How many primitive wrenches `contact` gives.
pub(crate) fn wrench_count(contact: &Contact, options: &WrenchSpaceOptions) -> usize {
    match contact.torsional_friction_m {
        Some(_) => 2 * options.cone_edges,
        None => options.cone_edges,
    }
}

/// Appends the primitive wrenches of one (valid) contact to `out`.
pub(crate) fn contact_wrenches(
    contact: &Contact,
    options: &WrenchSpaceOptions,
    edge_scratch: &mut Vec<Edge>,
    out: &mut Vec<Wrench>,
) {
    edge_scratch.clear();
    edges(contact, options.cone_edges, contact.friction, edge_scratch);
    out.extend(
        edge_scratch
            .iter()
            .map(|e| edge_wrench(contact, e, options)),
    );
}

/// The primitive wrenches of every contact, in contact order, each contact's in edge order
/// (`phi_k = 2 pi k / cone_edges`; a soft finger's `+torsion` before `-torsion`), after checking
/// the contacts and options.
pub fn primitive_wrenches(
    contacts: &[Contact],
    options: &WrenchSpaceOptions,
) -> Result<Vec<Wrench>> {
    validate(contacts, options)?;
    Ok(unchecked_wrenches(contacts, options))
}

pub(crate) fn unchecked_wrenches(
    contacts: &[Contact],
    options: &WrenchSpaceOptions,
) -> Vec<Wrench> {
    let total = contacts.iter().map(|c| wrench_count(c, options)).sum();
    let mut out = Vec::with_capacity(total);
    let mut scratch = Vec::with_capacity(2 * options.cone_edges);
    for contact in contacts {
        contact_wrenches(contact, options, &mut scratch, &mut out);
    }
    out
}

/// The points whose hull is GraspIt!'s L-infinity GWS (`minkowskiSum` in `gws.cpp`): every sum
/// that takes, from each contact, either nothing (the zero wrench) or one of its primitive
/// wrenches: `prod (edges_i + 1)` points. `None` if there would be more than `limit`.
pub(crate) fn minkowski_points(
    contacts: &[Contact],
    options: &WrenchSpaceOptions,
    limit: usize,
) -> Option<Vec<Wrench>> {
    let mut count = 1usize;
    for contact in contacts {
        count = count.checked_mul(wrench_count(contact, options) + 1)?;
        if count > limit {
            return None;
        }
    }
    let mut sums: Vec<Wrench> = Vec::with_capacity(count);
    sums.push([0.0; 6]);
    let mut scratch = Vec::new();
    let mut own = Vec::new();
    for contact in contacts {
        own.clear();
        own.push([0.0; 6]);
        contact_wrenches(contact, options, &mut scratch, &mut own);
        let before = sums.len();
        for w in &own[1..] {
            for s in 0..before {
                let sum = std::array::from_fn(|k| sums[s][k] + w[k]);
                sums.push(sum);
            }
        }
    }
    Some(sums)
}

/// Checks the options and every contact, naming the first invalid value.
pub(crate) fn validate(contacts: &[Contact], options: &WrenchSpaceOptions) -> Result<()> {
    validate_options(options)?;
    if contacts.is_empty() {
        return Err(invalid(
            None,
            "contacts",
            "[]",
            "no contacts: give at least one (a wrench space needs contacts to span it)",
        ));
    }
    for (i, contact) in contacts.iter().enumerate() {
        validate_contact(i, contact, options)?;
    }
    Ok(())
}

pub(crate) fn validate_options(options: &WrenchSpaceOptions) -> Result<()> {
    if !(MIN_CONE_EDGES..=MAX_CONE_EDGES).contains(&options.cone_edges) {
        return Err(invalid(
            None,
            "options.cone_edges",
            &options.cone_edges.to_string(),
            &format!(
                "a friction pyramid needs {MIN_CONE_EDGES} to {MAX_CONE_EDGES} edges (GraspIt! \
                 uses 8)"
            ),
        ));
    }
    for (axis, value) in ["x", "y", "z"].iter().zip(options.centre.to_array()) {
        if !value.is_finite() {
            return Err(invalid(
                None,
                &format!("options.centre.{axis}"),
                &value.to_string(),
                "the torque reference (the object's centre of mass, m) must be finite",
            ));
        }
    }
    let scale = options.torque_scale_m;
    if !(scale.is_finite() && scale > 0.0) {
        return Err(invalid(
            None,
            "options.torque_scale_m",
            &scale.to_string(),
            "the torque scale must be a positive length in m (GraspIt! uses the object's largest \
             radius from its centre of mass; a sphere's radius)",
        ));
    }
    Ok(())
}

fn validate_contact(i: usize, contact: &Contact, options: &WrenchSpaceOptions) -> Result<()> {
    let axes = ["x", "y", "z"];
    for (name, v) in [("point", contact.point), ("normal", contact.normal)] {
        for (axis, value) in axes.iter().zip(v.to_array()) {
            if !value.is_finite() {
                return Err(invalid(
                    Some(i),
                    &format!("{name}.{axis}"),
                    &value.to_string(),
                    "must be a finite number (SI units: m)",
                ));
            }
        }
    }
    let length = contact.normal.length();
    // Finite coordinates: the length is a number.
    if (length - 1.0).abs() > NORMAL_TOLERANCE {
        return Err(invalid(
            Some(i),
            "normal",
            &format!("{:?} (length {length})", contact.normal.to_array()),
            &format!(
                "the contact normal must be a unit vector (within {NORMAL_TOLERANCE}) pointing into \
                 the object, along which the finger pushes; normalise it"
            ),
        ));
    }
    if !(contact.friction.is_finite() && (0.0..=MAX_FRICTION).contains(&contact.friction)) {
        return Err(invalid(
            Some(i),
            "friction",
            &contact.friction.to_string(),
            &format!(
                "the Coulomb coefficient must be finite, in [0, {MAX_FRICTION}] (0 = frictionless)"
            ),
        ));
    }
    if let Some(torsion) = contact.torsional_friction_m {
        let limit = MAX_FRICTION * options.torque_scale_m;
        if !(torsion.is_finite() && (0.0..=limit).contains(&torsion)) {
            return Err(invalid(
                Some(i),
                "torsional_friction_m",
                &torsion.to_string(),
                &format!(
                    "the torsional coefficient (the largest torque about the normal per newton of \
                     normal force, m) must be finite, in [0, {limit}] ({MAX_FRICTION} torque \
                     scales); use None for a point contact"
                ),
            ));
        }
    }
    let lever = (contact.point - options.centre).length() / options.torque_scale_m;
    if lever.is_nan() || lever > MAX_LEVER {
        return Err(invalid(
            Some(i),
            "point",
            &format!("{:?}", contact.point.to_array()),
            &format!(
                "the contact is {lever} torque scales from the centre (at most {MAX_LEVER}): it is \
                 not on the object, or options.torque_scale_m is not in m"
            ),
        ));
    }
    Ok(())
}

pub(crate) fn invalid(index: Option<usize>, field: &str, value: &str, reason: &str) -> Error {
    Error::InvalidContact {
        index,
        field: field.to_string(),
        value: value.to_string(),
        reason: reason.to_string(),
    }
}
