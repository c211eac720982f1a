//! The benchmark targets, shared by `kinematics.rs` and the peer benchmark `bench/peer-k` (which
//! includes this file by path), so that both measure the same 10,000 targets.

use handplan::finger::FingerJoints;
use handplan::glam::DVec3;
use handplan::Hand;

/// 10,000 random postures inside the BH-4 ranges (a fixed-seed LCG, so every run is the same)
/// and their tips.
pub fn targets(hand: &Hand) -> Vec<(FingerJoints, DVec3)> {
    let finger = &hand.fingers[1].finger;
    let ranges = finger.geometry().joint_ranges_rad;
    let mut state: u64 = 0x2545_f491_4f6c_dd1d;
    let mut uniform = move || {
        state = state
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        (state >> 11) as f64 / (1u64 << 53) as f64
    };
    (0..10_000)
        .map(|_| {
            let mut actuated = [0.0; 3];
            for (j, a) in actuated.iter_mut().enumerate() {
                *a = ranges[j].min + uniform() * ranges[j].width();
            }
            let joints = finger.coupled(actuated);
            (joints, finger.forward(&joints))
        })
        .collect()
}
