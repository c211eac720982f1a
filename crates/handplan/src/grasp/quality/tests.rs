use glam::{DQuat, DVec3};
use proptest::prelude::*;

use super::hull::{convex_hull, Hull};
use super::*;
use crate::error::Error;

const R: f64 = 0.035;

/// A contact on the ball of radius `R` at the origin, pushing towards its centre.
fn on_ball(azimuth_deg: f64, elevation_deg: f64, friction: f64) -> Contact {
    let (a, e) = (azimuth_deg.to_radians(), elevation_deg.to_radians());
    let out = DVec3::new(e.cos() * a.cos(), e.cos() * a.sin(), e.sin());
    Contact::point(R * out, -out, friction)
}

fn soft(contact: Contact, torsion_m: f64) -> Contact {
    Contact {
        torsional_friction_m: Some(torsion_m),
        ..contact
    }
}

fn options() -> WrenchSpaceOptions {
    WrenchSpaceOptions::new(DVec3::ZERO, R)
}

/// The BH-4 demo grasp: azimuths 180, 60, 0, -60 deg, 7.5 deg above the equator, mu = 1.
fn demo() -> Vec<Contact> {
    [180.0, 60.0, 0.0, -60.0]
        .iter()
        .map(|&a| on_ball(a, 7.5, 1.0))
        .collect()
}

/// The full hull's smallest offset (the reference the lazy epsilon must equal).
fn full_hull_epsilon(contacts: &[Contact], options: &WrenchSpaceOptions) -> f64 {
    match convex_hull(&primitive_wrenches(contacts, options).unwrap()).unwrap() {
        Hull::Full(hull) => hull.min_offset(),
        Hull::Degenerate { .. } => 0.0,
    }
}

#[test]
fn wrenches_follow_graspit_edges_and_scaling() {
    let contact = Contact::point(DVec3::new(0.0, 0.0, 2.0 * R), DVec3::NEG_Z, 0.5);
    let wrenches = primitive_wrenches(&[contact], &options()).unwrap();
    assert_eq!(wrenches.len(), 8);
    let (t1, t2) = tangent_frame(DVec3::NEG_Z);
    // GraspIt!'s frame: t1 = n x X, t2 = n x t1; (t1, t2, n) right-handed.
    assert!((t1 - DVec3::NEG_Z.cross(DVec3::X)).length() < 1e-15);
    assert!((t1.cross(t2) - DVec3::NEG_Z).length() < 1e-15);
    for (k, w) in wrenches.iter().enumerate() {
        let phi = std::f64::consts::TAU * k as f64 / 8.0;
        let f = DVec3::NEG_Z + 0.5 * (phi.cos() * t1 + phi.sin() * t2);
        let torque = DVec3::new(0.0, 0.0, 2.0 * R).cross(f) / R;
        let expected = [f.x, f.y, f.z, torque.x, torque.y, torque.z];
        for (a, b) in w.iter().zip(expected) {
            assert!((a - b).abs() < 1e-15);
        }
        // Unit normal component: one newton of normal force per edge.
        assert!((DVec3::new(w[0], w[1], w[2]).dot(DVec3::NEG_Z) - 1.0).abs() < 1e-15);
    }
    // A normal along X takes t1 = n x Z.
    let (t1, _) = tangent_frame(DVec3::X);
    assert!((t1 - DVec3::X.cross(DVec3::Z)).length() < 1e-15);
    // Soft fingers: each edge twice, +- gamma n / scale about the normal.
    let soft = primitive_wrenches(&[soft(contact, 0.01)], &options()).unwrap();
    assert_eq!(soft.len(), 16);
    for k in 0..8 {
        assert!((soft[2 * k][5] - (wrenches[k][5] - 0.01 / R)).abs() < 1e-12);
        assert!((soft[2 * k + 1][5] - (wrenches[k][5] + 0.01 / R)).abs() < 1e-12);
    }
}

/// Two antipodal frictional point contacts cannot resist a torque about the line joining them:
/// every primitive wrench has zero torque about it (forces through that axis or parallel to
/// it), so the wrenches span five dimensions.
#[test]
fn two_antipodal_point_contacts_are_not_force_closure() {
    let contacts = [on_ball(0.0, 0.0, 0.8), on_ball(180.0, 0.0, 0.8)];
    let wrenches = primitive_wrenches(&contacts, &options()).unwrap();
    assert!(wrenches.iter().all(|w| w[3].abs() < 1e-15));
    assert!(!force_closure(&contacts, &options()).unwrap());
    assert_eq!(epsilon_l1(&contacts, &options()).unwrap(), 0.0);
    assert_eq!(volume_l1(&contacts, &options()).unwrap(), 0.0);
}

/// With torsion about their normals the same two contacts resist that torque too: a squeeze
/// gives internal force inside both cones, and the wrenches span all six dimensions.
#[test]
fn two_antipodal_soft_fingers_are_force_closure() {
    let contacts = [
        soft(on_ball(0.0, 0.0, 0.8), 0.3 * R),
        soft(on_ball(180.0, 0.0, 0.8), 0.3 * R),
    ];
    assert!(force_closure(&contacts, &options()).unwrap());
    let epsilon = epsilon_l1(&contacts, &options()).unwrap();
    assert!(epsilon > 0.0, "{epsilon}");
    assert!((epsilon - full_hull_epsilon(&contacts, &options())).abs() < 1e-12);
}

/// Three contacts 120 deg apart on the equator: equal normal forces cancel (internal forces
/// strictly inside the cones when mu > 0) and three non-collinear contacts' friction spans
/// every wrench: force closure. Frictionless, the three forces through the centre span three
/// dimensions only.
#[test]
fn three_contacts_on_the_equator_need_friction() {
    let ring = |mu| [0.0, 120.0, 240.0].map(|a| on_ball(a, 0.0, mu));
    assert!(force_closure(&ring(0.5), &options()).unwrap());
    assert!(epsilon_l1(&ring(0.5), &options()).unwrap() > 0.0);
    assert!(!force_closure(&ring(0.0), &options()).unwrap());
    assert_eq!(epsilon_l1(&ring(0.0), &options()).unwrap(), 0.0);
}

/// Frictionless contacts on a ball push through its centre: no torque at all, whatever their
/// number (frictionless force closure needs seven contacts and a shape with lever arms).
#[test]
fn frictionless_contacts_on_a_ball_are_never_force_closure() {
    let tetrahedron = [
        on_ball(0.0, 90.0, 0.0),
        on_ball(0.0, -19.47, 0.0),
        on_ball(120.0, -19.47, 0.0),
        on_ball(240.0, -19.47, 0.0),
    ];
    assert!(!force_closure(&tetrahedron, &options()).unwrap());
    assert_eq!(epsilon_l1(&tetrahedron, &options()).unwrap(), 0.0);
    // Twelve contacts (an icosahedron's vertices).
    let mut icosahedron = vec![on_ball(0.0, 90.0, 0.0), on_ball(0.0, -90.0, 0.0)];
    for k in 0..5 {
        icosahedron.push(on_ball(72.0 * k as f64, 26.57, 0.0));
        icosahedron.push(on_ball(72.0 * k as f64 + 36.0, -26.57, 0.0));
    }
    assert!(!force_closure(&icosahedron, &options()).unwrap());
    assert_eq!(epsilon_l1(&icosahedron, &options()).unwrap(), 0.0);
    // With friction the tetrahedron holds: its normals sum to zero (internal forces inside the
    // cones) and four non-coplanar contacts span every wrench.
    let rough = tetrahedron.map(|c| Contact { friction: 0.5, ..c });
    assert!(force_closure(&rough, &options()).unwrap());
}

#[test]
fn the_demo_grasp_is_force_closure_and_every_metric_agrees() {
    let contacts = demo();
    let q = quality(&contacts, &options(), true).unwrap();
    assert!(q.force_closure);
    assert!(q.epsilon_l1 > 0.0);
    assert!((q.epsilon_l1 - epsilon_l1(&contacts, &options()).unwrap()).abs() < 1e-12);
    assert!((q.volume_l1 - volume_l1(&contacts, &options()).unwrap()).abs() < 1e-12);
    // The L-infinity space contains the L1 one and lies in n times it.
    let linf = q.epsilon_linf.unwrap();
    assert!(
        linf >= q.epsilon_l1 && linf <= 4.0 * q.epsilon_l1,
        "{linf} {}",
        q.epsilon_l1
    );
    // Leave-one-out is the epsilon of each three-contact subset.
    let without = leave_one_out(&contacts, &options()).unwrap();
    for i in 0..4 {
        let mut others = contacts.clone();
        others.remove(i);
        let direct = epsilon_l1(&others, &options()).unwrap();
        assert!((without.epsilon_l1[i] - direct).abs() < 1e-12);
        assert_eq!(
            without.force_closure[i],
            force_closure(&others, &options()).unwrap()
        );
        assert!(without.epsilon_l1[i] <= q.epsilon_l1 + 1e-12);
    }
}

#[test]
fn a_single_contact_left_out_leaves_nothing() {
    let without = leave_one_out(&[on_ball(0.0, 0.0, 1.0)], &options()).unwrap();
    assert_eq!(without.epsilon_l1, vec![0.0]);
    assert_eq!(without.force_closure, vec![false]);
}

/// Coincident contacts are legal: the duplicate adds no wrench the hull does not have.
#[test]
fn a_coincident_contact_changes_nothing() {
    let mut contacts = demo();
    let epsilon = epsilon_l1(&contacts, &options()).unwrap();
    let volume = volume_l1(&contacts, &options()).unwrap();
    contacts.push(contacts[1]);
    assert!((epsilon_l1(&contacts, &options()).unwrap() - epsilon).abs() < 1e-12);
    assert!((volume_l1(&contacts, &options()).unwrap() - volume).abs() < 1e-9 * volume);
    // Two contacts only, coincident: a degenerate grasp, not an error.
    let pair = [on_ball(30.0, 10.0, 0.5), on_ball(30.0, 10.0, 0.5)];
    assert_eq!(epsilon_l1(&pair, &options()).unwrap(), 0.0);
}

/// The metrics do not depend on where the grasp is, nor on turns about X (GraspIt!'s tangent
/// rule `t1 = n x X` turns with them); a soft finger without torsion is a point contact.
#[test]
fn invariances() {
    let contacts = demo();
    let epsilon = epsilon_l1(&contacts, &options()).unwrap();
    let shift = DVec3::new(0.3, -0.2, 0.115);
    let moved: Vec<Contact> = contacts
        .iter()
        .map(|c| Contact {
            point: c.point + shift,
            ..*c
        })
        .collect();
    let moved_options = WrenchSpaceOptions::new(shift, R);
    assert!((epsilon_l1(&moved, &moved_options).unwrap() - epsilon).abs() < 1e-12);
    let turn = DQuat::from_rotation_x(0.7);
    let turned: Vec<Contact> = contacts
        .iter()
        .map(|c| Contact {
            point: turn * c.point,
            normal: turn * c.normal,
            ..*c
        })
        .collect();
    assert!((epsilon_l1(&turned, &options()).unwrap() - epsilon).abs() < 1e-12);
    let untwisted: Vec<Contact> = contacts.iter().map(|&c| soft(c, 0.0)).collect();
    assert!((epsilon_l1(&untwisted, &options()).unwrap() - epsilon).abs() < 1e-12);
}

#[test]
fn holding_a_ball_squeezed_sideways_needs_friction() {
    let squeeze = |mu| [on_ball(0.0, 0.0, mu), on_ball(180.0, 0.0, mu)];
    let weight = DVec3::new(0.0, 0.0, -2.0);
    // Vertical is a pyramid edge here (t2 = -+Z), so the pyramid reaches the cone: 2 mu F / W.
    for mu in [0.1, 0.5, 1.0] {
        let held = holding(&squeeze(mu), &[5.0, 3.0], weight, &options()).unwrap();
        // Only the smaller grip can be matched by the other side: F = 3 N.
        let expected = 2.0 * mu * 3.0 / 2.0;
        assert!((held.alpha - expected).abs() < 1e-9, "{mu}: {}", held.alpha);
        assert!(!held.unbounded);
        assert_balanced(&squeeze(mu), &held, weight, &[5.0, 3.0]);
    }
    let frictionless = holding(&squeeze(0.0), &[5.0, 5.0], weight, &options()).unwrap();
    assert!(frictionless.alpha.abs() < 1e-9);
    let mu = least_friction(&squeeze(0.3), &[5.0, 5.0], weight, &options()).unwrap();
    assert!((mu.unwrap() - 0.2).abs() <= 2.0 * LEAST_FRICTION_TOLERANCE);
    // A weak grip never holds, even at mu = 10.
    let weak = least_friction(&squeeze(0.3), &[0.01, 0.01], weight, &options()).unwrap();
    assert_eq!(weak, None);
}

#[test]
fn contacts_below_hold_without_friction() {
    // Three contacts 45 deg below the equator push up and in: 3 F sin 45 balances W.
    let cradle = [0.0, 120.0, 240.0].map(|a| on_ball(a, -45.0, 0.0));
    let weight = DVec3::new(0.0, 0.0, -1.0);
    let held = holding(&cradle, &[2.0; 3], weight, &options()).unwrap();
    assert!((held.alpha - 3.0 * 2.0 * 45f64.to_radians().sin()).abs() < 1e-9);
    assert_balanced(&cradle, &held, weight, &[2.0; 3]);
    assert_eq!(
        least_friction(&cradle, &[2.0; 3], weight, &options()).unwrap(),
        Some(0.0)
    );
}

/// Two frictionless fingers pushing up under one end of a bar: their forces can match the
/// weight (force balance alone would hold 2F / W), but both push at x = 0.1 while the weight
/// acts at x = 0, a torque nothing balances. A third finger under the other end holds it.
#[test]
fn torque_balance_matters() {
    let up = |x: f64, y: f64| Contact::point(DVec3::new(x, y, -0.02), DVec3::Z, 0.0);
    let options = WrenchSpaceOptions::new(DVec3::ZERO, 0.1);
    let weight = DVec3::new(0.0, 0.0, -1.0);
    let one_end = [up(0.1, -0.03), up(0.1, 0.03)];
    let held = holding(&one_end, &[5.0, 5.0], weight, &options).unwrap();
    assert!(held.alpha.abs() < 1e-9, "{}", held.alpha);
    let both_ends = [up(0.1, -0.03), up(0.1, 0.03), up(-0.1, 0.0)];
    let held = holding(&both_ends, &[5.0; 3], weight, &options).unwrap();
    // The lone finger carries half the load at most 5 N: alpha = 10 N / W.
    assert!((held.alpha - 10.0).abs() < 1e-9, "{}", held.alpha);
    assert_balanced(&both_ends, &held, weight, &[5.0; 3]);
}

#[test]
fn no_disturbance_is_held_without_bound() {
    let held = holding(&demo(), &[1.0; 4], DVec3::ZERO, &options()).unwrap();
    assert!(held.unbounded && held.alpha == ALPHA_CAP);
    let tiny = holding(&demo(), &[1.0; 4], DVec3::new(0.0, 0.0, -1e-12), &options()).unwrap();
    assert!(tiny.unbounded && tiny.alpha == ALPHA_CAP);
    assert_balanced(&demo(), &tiny, DVec3::new(0.0, 0.0, -1e-12), &[1.0; 4]);
}

/// The forces returned balance `alpha` times the disturbance, in force and torque, within the
/// grips and inside the friction cones.
fn assert_balanced(contacts: &[Contact], held: &Holding, disturbance: DVec3, grips: &[f64]) {
    let mut force = held.alpha * disturbance;
    let mut torque = DVec3::ZERO;
    for ((c, f), &grip) in contacts.iter().zip(&held.forces).zip(grips) {
        force += f.force_n;
        torque += c.point.cross(f.force_n) + f.torsion_nm * c.normal;
        assert!(f.normal_n <= grip + 1e-9);
        assert!((f.force_n.dot(c.normal) - f.normal_n).abs() < 1e-9);
        let tangential = (f.force_n - f.normal_n * c.normal).length();
        assert!(tangential <= c.friction * f.normal_n + 1e-9);
    }
    let scale = 1.0 + held.alpha * disturbance.length();
    assert!(force.length() < 1e-9 * scale, "{force}");
    assert!(torque.length() < 1e-9 * scale, "{torque}");
}

/// Every invalid value is a named [`Error::InvalidContact`].
#[test]
fn invalid_values_are_named() {
    let good = on_ball(0.0, 0.0, 0.5);
    let cases: Vec<(Vec<Contact>, WrenchSpaceOptions, Option<usize>, &str)> = vec![
        (vec![], options(), None, "contacts"),
        (
            vec![good],
            WrenchSpaceOptions {
                cone_edges: 2,
                ..options()
            },
            None,
            "options.cone_edges",
        ),
        (
            vec![good],
            WrenchSpaceOptions {
                cone_edges: 0,
                ..options()
            },
            None,
            "options.cone_edges",
        ),
        (
            vec![good],
            WrenchSpaceOptions {
                torque_scale_m: 0.0,
                ..options()
            },
            None,
            "options.torque_scale_m",
        ),
        (
            vec![good],
            WrenchSpaceOptions {
                centre: DVec3::new(0.0, f64::NAN, 0.0),
                ..options()
            },
            None,
            "options.centre.y",
        ),
        (
            vec![
                good,
                Contact {
                    point: DVec3::new(f64::INFINITY, 0.0, 0.0),
                    ..good
                },
            ],
            options(),
            Some(1),
            "point.x",
        ),
        (
            vec![Contact {
                normal: DVec3::new(0.0, 0.0, 1.001),
                ..good
            }],
            options(),
            Some(0),
            "normal",
        ),
        (
            vec![Contact {
                normal: DVec3::ZERO,
                ..good
            }],
            options(),
            Some(0),
            "normal",
        ),
        (
            vec![Contact {
                friction: -0.1,
                ..good
            }],
            options(),
            Some(0),
            "friction",
        ),
        (
            vec![Contact {
                friction: f64::NAN,
                ..good
            }],
            options(),
            Some(0),
            "friction",
        ),
        (
            vec![soft(good, -0.01)],
            options(),
            Some(0),
            "torsional_friction_m",
        ),
        (
            vec![Contact {
                point: DVec3::new(1e5, 0.0, 0.0),
                ..good
            }],
            options(),
            Some(0),
            "point",
        ),
    ];
    for (contacts, options, index, field) in cases {
        for result in [
            epsilon_l1(&contacts, &options).map(|_| ()),
            force_closure(&contacts, &options).map(|_| ()),
            primitive_wrenches(&contacts, &options).map(|_| ()),
            leave_one_out(&contacts, &options).map(|_| ()),
            epsilon_linf(&contacts, &options).map(|_| ()),
        ] {
            match result {
                Err(e @ Error::InvalidContact { .. }) => {
                    let Error::InvalidContact {
                        index: i, field: f, ..
                    } = &e
                    else {
                        unreachable!()
                    };
                    assert_eq!((*i, f.as_str()), (index, field), "{e}");
                    assert_eq!(e.kind(), "invalid_contact");
                    assert!(e.to_string().contains(field));
                }
                other => panic!("{field}: {other:?}"),
            }
        }
    }
    // Holding's own inputs.
    let two = [good, on_ball(180.0, 0.0, 0.5)];
    let weight = DVec3::new(0.0, 0.0, -1.0);
    for (grips, disturbance, field) in [
        (vec![1.0], weight, "max_normal_n"),
        (vec![1.0, -1.0], weight, "max_normal_n"),
        (vec![1.0, f64::NAN], weight, "max_normal_n"),
        (
            vec![1.0, 1.0],
            DVec3::new(0.0, 0.0, f64::NEG_INFINITY),
            "disturbance_n.z",
        ),
    ] {
        for result in [
            holding(&two, &grips, disturbance, &options()).map(|_| ()),
            least_friction(&two, &grips, disturbance, &options()).map(|_| ()),
        ] {
            match result {
                Err(Error::InvalidContact { field: f, .. }) => assert_eq!(f, field),
                other => panic!("{field}: {other:?}"),
            }
        }
    }
}

/// A random grasp: 2 to 5 contacts, on the ball or at random points with random normals,
/// friction in [0, 1.2] (some exactly 0), some soft; 4 or 8 pyramid edges.
fn grasp() -> impl Strategy<Value = (Vec<Contact>, WrenchSpaceOptions)> {
    let contact = (
        -180.0f64..180.0,
        -90.0f64..90.0,
        prop_oneof![Just(0.0), 0.0f64..1.2],
        prop::option::weighted(0.2, 0.0f64..0.3),
        prop::option::weighted(0.3, prop::array::uniform3(-1.0f64..1.0)),
    )
        .prop_map(|(azimuth, elevation, friction, torsion, scatter)| {
            let mut c = on_ball(azimuth, elevation, friction);
            if let Some(s) = scatter {
                // Off the ball: a point within 1.5 R, a normal tilted at random.
                let v = DVec3::from_array(s);
                c.point = R * 1.5 * v;
                c.normal = (c.normal + v).try_normalize().unwrap_or(DVec3::Z);
            }
            c.torsional_friction_m = torsion.map(|t| t * R);
            c
        });
    (
        prop::collection::vec(contact, 2..=5),
        prop_oneof![Just(4usize), Just(8usize)],
    )
        .prop_map(|(contacts, cone_edges)| {
            (
                contacts,
                WrenchSpaceOptions {
                    cone_edges,
                    ..options()
                },
            )
        })
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(2000))]

    /// Force closure by the LP agrees with the sign of epsilon (away from the boundary), and the
    /// lazy epsilon of force-closure grasps equals the full hull's.
    #[test]
    fn force_closure_agrees_with_epsilon((contacts, options) in grasp()) {
        let closure = force_closure(&contacts, &options).unwrap();
        let full = full_hull_epsilon(&contacts, &options);
        if full.abs() > 1e-9 {
            prop_assert_eq!(closure, full > 0.0, "epsilon {}", full);
        }
        let epsilon = epsilon_l1(&contacts, &options).unwrap();
        if full.abs() > 1e-9 {
            prop_assert!((epsilon - full).abs() < 1e-11, "lazy {} full {}", epsilon, full);
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(200))]

    /// More friction or one more contact never shrinks the wrench space: the epsilon of a
    /// force-closure grasp never falls, the volume never. (A negative epsilon may: it is not a
    /// distance, and a larger hull can have a facet the origin is farther beyond.)
    #[test]
    fn more_friction_or_contacts_never_hurt(
        (contacts, options) in grasp(),
        extra in 0.0f64..0.5,
        added in (-180.0f64..180.0, -90.0f64..90.0),
    ) {
        let epsilon = epsilon_l1(&contacts, &options).unwrap();
        let volume = volume_l1(&contacts, &options).unwrap();
        let rougher: Vec<Contact> =
            contacts.iter().map(|c| Contact { friction: c.friction + extra, ..*c }).collect();
        prop_assert!(volume_l1(&rougher, &options).unwrap() >= volume * (1.0 - 1e-9) - 1e-15);
        let mut more = contacts.clone();
        more.push(on_ball(added.0, added.1, 0.5));
        prop_assert!(volume_l1(&more, &options).unwrap() >= volume * (1.0 - 1e-9) - 1e-15);
        if epsilon > 0.0 {
            prop_assert!(epsilon_l1(&rougher, &options).unwrap() >= epsilon - 1e-12);
            prop_assert!(epsilon_l1(&more, &options).unwrap() >= epsilon - 1e-12);
        }
    }

    /// Random invalid values: a typed error, never a panic or a NaN.
    #[test]
    fn invalid_input_is_an_error_never_a_panic(
        value in prop_oneof![
            Just(f64::NAN), Just(f64::INFINITY), Just(f64::NEG_INFINITY), -1e300f64..-1e-300
        ],
        field in 0usize..6,
        edges in 0usize..3,
    ) {
        let mut contacts = demo();
        let mut options = WrenchSpaceOptions { cone_edges: 8 - 3 * edges, ..options() };
        // A negative coordinate is fine: there, a huge one (off the object, not unit).
        let coordinate = if value.is_finite() { value.signum() * 1e10 } else { value };
        match field {
            0 => contacts[2].point.y = coordinate,
            1 => contacts[1].normal.x = coordinate,
            2 => contacts[3].friction = value,
            3 => contacts[0].torsional_friction_m = Some(value),
            4 => options.torque_scale_m = value,
            _ => options.centre.z = coordinate,
        }
        if edges == 2 {
            options.cone_edges = 2;
        }
        for result in [
            epsilon_l1(&contacts, &options),
            volume_l1(&contacts, &options),
            epsilon_linf(&contacts, &options),
            holding(&contacts, &[1.0; 4], DVec3::NEG_Z, &options).map(|h| h.alpha),
        ] {
            prop_assert!(matches!(result, Err(Error::InvalidContact { .. })), "{:?}", result);
        }
    }

    /// Valid random input never gives a NaN.
    #[test]
    fn valid_input_gives_numbers((contacts, options) in grasp()) {
        let q = quality(&contacts, &options, false).unwrap();
        prop_assert!(q.epsilon_l1.is_finite() && q.volume_l1.is_finite() && q.volume_l1 >= 0.0);
        let grips = vec![2.0; contacts.len()];
        let held = holding(&contacts, &grips, DVec3::new(0.0, 0.0, -1.0), &options).unwrap();
        prop_assert!(held.alpha.is_finite() && held.alpha >= 0.0);
        for f in &held.forces {
            prop_assert!(f.force_n.is_finite() && f.normal_n.is_finite());
        }
    }
}
