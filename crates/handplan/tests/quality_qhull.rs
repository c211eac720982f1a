//! The Qhull cross-check of the grasp-quality hull: 1,000 random L1 grasps and 100 L-infinity
//! ones (their wrench sets and handplan's epsilon and volume written to a JSON file), hulled by
//! Qhull (scipy, tools/quality_qhull.py), epsilon and volume compared to 1e-9. The L-infinity
//! cases compare the full hull of the Minkowski-sum points (epsilon and volume) and also
//! `epsilon_linf`, which builds only the part near the origin.
//!
//! Needs `pip install -r tools/requirements-quality.txt` (python3 with scipy, numpy; or set
//! HANDPLAN_PYTHON to that interpreter). Run: `cargo test --release -p handplan --test
//! quality_qhull -- --ignored --nocapture`.

mod common {
    pub mod python;
}
use common::python::run_tool;

use handplan::glam::DVec3;
use handplan::grasp::quality::hull::{convex_hull, Hull};
use handplan::grasp::quality::{
    epsilon_l1, epsilon_linf, primitive_wrenches, volume_l1, Contact, Wrench, WrenchSpaceOptions,
};
use serde_json::json;

/// Absolute agreement of epsilon and volume (wrenches are of order one: unit normal forces,
/// torques over the object's radius).
const TOLERANCE: f64 = 1e-9;

/// SplitMix64: a seeded generator, so that a failure reproduces.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }

    fn uniform(&mut self, low: f64, high: f64) -> f64 {
        low + (high - low) * (self.next() >> 11) as f64 / (1u64 << 53) as f64
    }

    fn below(&mut self, n: usize) -> usize {
        (self.next() % n as u64) as usize
    }

    fn unit(&mut self) -> DVec3 {
        loop {
            let v = DVec3::new(
                self.uniform(-1.0, 1.0),
                self.uniform(-1.0, 1.0),
                self.uniform(-1.0, 1.0),
            );
            if v.length() > 0.1 && v.length() <= 1.0 {
                return v.normalize();
            }
        }
    }
}

/// A random grasp: `count` contacts on a random ball (normals to its centre, torque about it,
/// scaled by its radius) or at random points with random normals; friction in [0, 1.2] (a tenth
/// exactly 0), a fifth of the contacts soft.
fn random_grasp(
    rng: &mut Rng,
    count: usize,
    cone_edges: usize,
) -> (Vec<Contact>, WrenchSpaceOptions) {
    let on_ball = rng.below(3) > 0;
    let centre = DVec3::new(
        rng.uniform(-0.1, 0.1),
        rng.uniform(-0.1, 0.1),
        rng.uniform(-0.1, 0.1),
    );
    let radius = rng.uniform(0.01, 0.1);
    let contacts = (0..count)
        .map(|_| {
            let (point, normal) = if on_ball {
                let out = rng.unit();
                (centre + radius * out, -out)
            } else {
                (
                    centre + radius * rng.uniform(0.2, 1.5) * rng.unit(),
                    rng.unit(),
                )
            };
            let friction = if rng.below(10) == 0 {
                0.0
            } else {
                rng.uniform(0.0, 1.2)
            };
            let torsion = (rng.below(5) == 0).then(|| rng.uniform(0.0, 0.3) * radius);
            Contact {
                point,
                normal,
                friction,
                torsional_friction_m: torsion,
            }
        })
        .collect();
    let options = WrenchSpaceOptions {
        cone_edges,
        centre,
        torque_scale_m: radius,
    };
    (contacts, options)
}

fn measure(points: &[Wrench]) -> (f64, f64, bool) {
    match convex_hull(points).expect("finite wrenches") {
        Hull::Full(hull) => (hull.min_offset(), hull.volume(), false),
        Hull::Degenerate { .. } => (0.0, 0.0, true),
    }
}

/// The L-infinity point set by its definition: every sum of one wrench or nothing per contact.
fn minkowski(contacts: &[Contact], options: &WrenchSpaceOptions) -> Vec<Wrench> {
    let mut sums = vec![[0.0; 6]];
    for contact in contacts {
        let own = primitive_wrenches(std::slice::from_ref(contact), options).unwrap();
        let mut next = sums.clone();
        for s in &sums {
            for w in &own {
                next.push(std::array::from_fn(|k| s[k] + w[k]));
            }
        }
        sums = next;
    }
    sums
}

#[test]
#[ignore = "needs python3 with scipy (tools/requirements-quality.txt)"]
fn epsilon_and_volume_agree_with_qhull() {
    let mut rng = Rng(0x005e_ed0f_9a5b);
    let mut cases = Vec::new();
    let mut ours = Vec::new();
    for i in 0..1000 {
        let count = 2 + rng.below(4);
        let edges = if rng.below(2) == 0 { 4 } else { 8 };
        let (contacts, options) = random_grasp(&mut rng, count, edges);
        let wrenches = primitive_wrenches(&contacts, &options).unwrap();
        let (_, _, degenerate) = measure(&wrenches);
        // The public metrics (the epsilon of a force-closure grasp is found lazily).
        let epsilon = epsilon_l1(&contacts, &options).unwrap();
        let volume = volume_l1(&contacts, &options).unwrap();
        cases.push(json!({
            "name": format!("l1 #{i}: {count} x {edges}"),
            "points": wrenches,
            "epsilon": epsilon,
            "volume": volume,
        }));
        ours.push((epsilon, volume, degenerate));
    }
    for i in 0..100 {
        let count = 2 + rng.below(2);
        let (contacts, options) = random_grasp(&mut rng, count, 4);
        let points = minkowski(&contacts, &options);
        let (epsilon, volume, degenerate) = measure(&points);
        let api = epsilon_linf(&contacts, &options).unwrap();
        assert!(
            (api - epsilon).abs() <= TOLERANCE,
            "linf #{i}: epsilon_linf {api} vs hull {epsilon}"
        );
        cases.push(json!({
            "name": format!("linf #{i}: {count} x 4"),
            "points": points,
            "epsilon": epsilon,
            "volume": volume,
        }));
        ours.push((epsilon, volume, degenerate));
    }

    let dir = std::env::temp_dir().join(format!("handplan-quality-qhull-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("cases.json");
    std::fs::write(
        &path,
        serde_json::to_string(&json!({ "cases": cases })).unwrap(),
    )
    .unwrap();
    let qhull = run_tool("quality_qhull.py", [&path]);
    let results = qhull["results"].as_array().unwrap();
    assert_eq!(results.len(), cases.len());

    let (mut worst_epsilon, mut worst_volume, mut worst_relative) = (0.0f64, 0.0f64, 0.0f64);
    let (mut force_closure, mut degenerate) = (0, 0);
    for ((case, (epsilon, volume, flat)), q) in cases.iter().zip(&ours).zip(results) {
        let name = case["name"].as_str().unwrap();
        let q_epsilon = q["epsilon"].as_f64().unwrap();
        let q_volume = q["volume"].as_f64().unwrap();
        let q_flat = q["degenerate"].as_bool().unwrap();
        assert_eq!(
            *flat, q_flat,
            "{name}: degenerate: handplan {flat}, qhull {q_flat}"
        );
        let de = (epsilon - q_epsilon).abs();
        let dv = (volume - q_volume).abs();
        assert!(
            de <= TOLERANCE,
            "{name}: epsilon {epsilon} vs qhull {q_epsilon} ({de:e})"
        );
        assert!(
            dv <= TOLERANCE,
            "{name}: volume {volume} vs qhull {q_volume} ({dv:e})"
        );
        worst_epsilon = worst_epsilon.max(de);
        worst_volume = worst_volume.max(dv);
        if q_volume > 0.0 {
            worst_relative = worst_relative.max(dv / q_volume);
        }
        force_closure += usize::from(*epsilon > 0.0);
        degenerate += usize::from(*flat);
    }
    println!(
        "{} cases ({force_closure} with epsilon > 0, {degenerate} degenerate): largest difference \
         epsilon {worst_epsilon:e}, volume {worst_volume:e} (relative {worst_relative:e})",
        cases.len()
    );
    let _ = std::fs::remove_dir_all(&dir);
}
