// Peer benchmark: Pinocchio's damped least squares on a real finger, the targets handplan's
// criterion bench `tree_point_ik_allegro_index` solves (crates/handplan/benches/tree.rs: the
// same xorshift64 from seed 7, one draw per chain joint in chain order, uniform in the ranges).
// See README.md; `bash bench/peer-pinocchio/run` builds and runs it.
//
//   ik URDF FRAME [COUNT] [PASSES]
#include <algorithm>
#include <chrono>
#include <cstdint>
#include <cstdio>
#include <string>
#include <vector>

#include <pinocchio/algorithm/frames.hpp>
#include <pinocchio/algorithm/jacobian.hpp>
#include <pinocchio/algorithm/joint-configuration.hpp>
#include <pinocchio/algorithm/kinematics.hpp>
#include <pinocchio/algorithm/model.hpp>
#include <pinocchio/parsers/urdf.hpp>

namespace pin = pinocchio;

struct Xorshift {
  uint64_t seed;
  double next() {
    seed ^= seed << 13;
    seed ^= seed >> 7;
    seed ^= seed << 17;
    return double(seed >> 11) / double(uint64_t(1) << 53);
  }
};

struct Result {
  bool reached;
  bool in_range;
  double error;
};

// DLS as in Pinocchio's inverse-kinematics example, on the position only: dq = J^T (J J^T +
// damp I)^-1 e, a full step, up to `iterations`; `clamp` puts q back into the limits each step.
static Result solve(const pin::Model& model, pin::Data& data, pin::FrameIndex frame,
                    const Eigen::Vector3d& target, const Eigen::VectorXd& start, bool clamp,
                    int iterations) {
  const double tolerance = 1e-10, damp = 1e-6;
  Eigen::VectorXd q = start;
  pin::Data::Matrix6x J(6, model.nv);
  J.setZero();
  Eigen::Vector3d e;
  for (int it = 0; it < iterations; ++it) {
    pin::computeJointJacobians(model, data, q);
    pin::updateFramePlacement(model, data, frame);
    e = target - data.oMf[frame].translation();
    if (e.norm() < tolerance) break;
    pin::getFrameJacobian(model, data, frame, pin::LOCAL_WORLD_ALIGNED, J);
    auto Jp = J.topRows<3>();
    Eigen::Matrix3d JJt = Jp * Jp.transpose();
    JJt.diagonal().array() += damp;
    Eigen::VectorXd dq = Jp.transpose() * JJt.ldlt().solve(e);
    q = pin::integrate(model, q, dq);
    if (clamp) q = q.cwiseMax(model.lowerPositionLimit).cwiseMin(model.upperPositionLimit);
  }
  pin::forwardKinematics(model, data, q);
  pin::updateFramePlacement(model, data, frame);
  double error = (target - data.oMf[frame].translation()).norm();
  bool in_range = ((q - model.lowerPositionLimit).array() >= -1e-12).all() &&
                  ((model.upperPositionLimit - q).array() >= -1e-12).all();
  return {error < tolerance, in_range, error};
}

int main(int argc, char** argv) {
  if (argc < 3) {
    std::fprintf(stderr, "usage: ik URDF FRAME [COUNT] [PASSES]\n");
    return 2;
  }
  const std::string urdf = argv[1], frame_name = argv[2];
  const int count = argc > 3 ? std::stoi(argv[3]) : 1000;
  const int passes = argc > 4 ? std::stoi(argv[4]) : 30;
  pin::Model hand;
  pin::urdf::buildModel(urdf, hand);
  pin::FrameIndex hand_frame = hand.getFrameId(frame_name, pin::BODY);
  if (hand_frame >= hand.frames.size()) {
    std::fprintf(stderr, "no frame %s\n", frame_name.c_str());
    return 2;
  }
  // The finger alone, as a careful user would solve it: every joint off its chain locked.
  const auto& support = hand.supports[hand.frames[hand_frame].parentJoint];
  std::vector<pin::JointIndex> locked;
  for (pin::JointIndex j = 1; j < pin::JointIndex(hand.njoints); ++j)
    if (std::find(support.begin(), support.end(), j) == support.end()) locked.push_back(j);
  Eigen::VectorXd hand_centre = 0.5 * (hand.lowerPositionLimit + hand.upperPositionLimit);
  pin::Model model = pin::buildReducedModel(hand, locked, hand_centre);
  pin::Data data(model);
  pin::FrameIndex frame = model.getFrameId(frame_name, pin::BODY);
  const Eigen::VectorXd lo = model.lowerPositionLimit, hi = model.upperPositionLimit;
  const Eigen::VectorXd centre = 0.5 * (lo + hi);
  Xorshift rng{7};
  std::vector<Eigen::Vector3d> targets;
  for (int k = 0; k < count; ++k) {
    Eigen::VectorXd q = centre;
    for (int j = 0; j < model.nq; ++j) q[j] = lo[j] + rng.next() * (hi[j] - lo[j]);
    pin::forwardKinematics(model, data, q);
    pin::updateFramePlacement(model, data, frame);
    targets.push_back(data.oMf[frame].translation());
  }
  std::printf("%s, frame %s: %d joints on the chain, %d targets, %d passes\n", urdf.c_str(),
              frame_name.c_str(), model.nq, count, passes);
  std::printf("| method | reached (1e-10 m) | within the limits | median per solve |\n");
  std::printf("|---|---|---|---|\n");
  for (int variant = 0; variant < 4; ++variant) {
    bool clamp = variant % 2 == 1;
    int iterations = variant < 2 ? 100 : 1000;
    int reached = 0, in_range = 0;
    for (const auto& t : targets) {
      Result r = solve(model, data, frame, t, centre, clamp, iterations);
      reached += r.reached;
      in_range += r.reached && r.in_range;
    }
    std::vector<double> per_solve;
    for (int p = 0; p < passes; ++p) {
      auto t0 = std::chrono::steady_clock::now();
      for (const auto& t : targets) {
        volatile Result r = solve(model, data, frame, t, centre, clamp, iterations);
        (void)r;
      }
      auto t1 = std::chrono::steady_clock::now();
      per_solve.push_back(std::chrono::duration<double, std::micro>(t1 - t0).count() / count);
    }
    std::sort(per_solve.begin(), per_solve.end());
    std::printf("| Pinocchio DLS%s, %d steps | %.2f %% | %.2f %% | %.2f us |\n",
                clamp ? " clamped to the limits" : "", iterations, 100.0 * reached / count,
                100.0 * in_range / count, per_solve[per_solve.size() / 2]);
  }
  return 0;
}
