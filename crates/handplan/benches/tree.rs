//! The kinematic tree read from MJCF: forward kinematics of every body and the numerical
//! position IK of a fingertip (issue 13: be faster than Pinocchio's DLS, about 1.6 us for a
//! 3-joint finger), on the feature model's three-joint finger, targets from random postures;
//! and on the real Allegro hand's index finger (four joints, from its URDF in `examples/hands`).

use std::hint::black_box;

use criterion::{criterion_group, criterion_main, Criterion};
use handplan::glam::DVec3;
use handplan::tree::{ik::TreeIkOptions, mjcf::from_mjcf_str};

fn tree_kinematics(c: &mut Criterion) {
    let text = include_str!("../tests/data/mjcf_features.xml");
    let tree = from_mjcf_str(text, "mjcf_features.xml").expect("the model");
    let tip = tree.body("a_tip").expect("a_tip");
    let chain = tree.chain_of(tip);
    let mut seed = 7u64;
    let mut next = || {
        seed ^= seed << 13;
        seed ^= seed >> 7;
        seed ^= seed << 17;
        (seed >> 11) as f64 / (1u64 << 53) as f64
    };
    let postures: Vec<Vec<f64>> = (0..1000)
        .map(|_| {
            let mut q = vec![0.0; tree.joints.len()];
            for &j in &chain {
                let r = tree.joints[j].range_rad.expect("limited");
                q[j] = r.min + next() * (r.max - r.min);
            }
            q
        })
        .collect();
    let targets: Vec<DVec3> = postures
        .iter()
        .map(|q| tree.body_poses(q).expect("fk")[tip].translation)
        .collect();
    let start = vec![0.0; tree.joints.len()];
    let options = TreeIkOptions::default();
    let mut k = 0;
    c.bench_function("tree_fk_all_bodies", |b| {
        b.iter(|| {
            k = (k + 1) % postures.len();
            black_box(tree.body_poses(black_box(&postures[k])).expect("fk"))
        })
    });
    c.bench_function("tree_point_ik_3_joints", |b| {
        b.iter(|| {
            k = (k + 1) % targets.len();
            black_box(tree.point_ik(tip, DVec3::ZERO, black_box(targets[k]), &start, &options))
        })
    });
    let finger = tree
        .chain_ik(None, tip, DVec3::ZERO, &start)
        .expect("the finger");
    let chain_start = vec![0.0; finger.joints().len()];
    c.bench_function("tree_chain_ik_3_joints", |b| {
        b.iter(|| {
            k = (k + 1) % targets.len();
            black_box(finger.solve(black_box(targets[k]), &chain_start, &options))
        })
    });
}

/// The Allegro hand's index finger (its chain from the palm: abduction and three flexions, the
/// redundancy resolved by staying near the start), targets from 1,000 random postures, each
/// solved from the middle of the ranges; `tools/pinocchio_ik.py` times Pinocchio on the same.
fn allegro_ik(c: &mut Criterion) {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../examples/hands/allegro_hand/urdf/allegro_right_hand.urdf");
    let Ok(text) = std::fs::read_to_string(&path) else {
        eprintln!("{} is missing: no Allegro benchmark", path.display());
        return;
    };
    let tree = handplan::tree::urdf::from_urdf_str(&text, "allegro").expect("the Allegro");
    let tip = tree.body("link_3.0_tip").expect("the index tip");
    let palm = tree.body("palm_link").expect("the palm");
    let chain = tree.chain_of(tip);
    let centre: Vec<f64> = tree
        .joints
        .iter()
        .map(|j| j.range_rad.map_or(0.0, |r| 0.5 * (r.min + r.max)))
        .collect();
    let mut seed = 7u64;
    let mut next = || {
        seed ^= seed << 13;
        seed ^= seed >> 7;
        seed ^= seed << 17;
        (seed >> 11) as f64 / (1u64 << 53) as f64
    };
    let targets: Vec<DVec3> = (0..1000)
        .map(|_| {
            let mut q = centre.clone();
            for &j in &chain {
                let r = tree.joints[j].range_rad.expect("limited");
                q[j] = r.min + next() * (r.max - r.min);
            }
            tree.body_poses(&q).expect("fk")[tip].translation
        })
        .collect();
    // Prepared once, as a planner does; the palm is the world's frame here.
    let finger = tree
        .chain_ik(Some(palm), tip, DVec3::ZERO, &centre)
        .expect("the index finger");
    let start: Vec<f64> = finger.joints().iter().map(|&j| centre[j]).collect();
    let options = TreeIkOptions::default();
    let mut k = 0;
    c.bench_function("tree_point_ik_allegro_index", |b| {
        b.iter(|| {
            k = (k + 1) % targets.len();
            black_box(finger.solve(black_box(targets[k]), &start, &options))
        })
    });
}

criterion_group!(benches, tree_kinematics, allegro_ik);
criterion_main!(benches);
