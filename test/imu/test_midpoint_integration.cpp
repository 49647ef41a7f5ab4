// The linearisation of one mid-point step (F, V, J_bias) against central
// differences of the step itself.
#include "td_vio/imu/midpoint_integration.h"
#include "td_vio/math/so3.h"
#include "trajectory_fixture.h"

#include <gtest/gtest.h>

using namespace td_vio;
using Eigen::Vector3d;

namespace {

// Applies an error-state perturbation to a delta (theta on the right).
ImuDelta perturbed(const ImuDelta& d, const Vector15d& e) {
  ImuDelta out = d;
  out.alpha += e.segment<3>(kP);
  out.gamma = (d.gamma * math::expQuat(e.segment<3>(kTheta))).normalized();
  out.beta += e.segment<3>(kV);
  return out;
}

Vector15d difference(const ImuDelta& a, const ImuDelta& b, const Vector3d& dba, const Vector3d& dbg) {
  Vector15d e;
  e.segment<3>(kP) = a.alpha - b.alpha;
  e.segment<3>(kTheta) = math::logQuat(b.gamma.conjugate() * a.gamma);
  e.segment<3>(kV) = a.beta - b.beta;
  e.segment<3>(kBa) = dba;
  e.segment<3>(kBg) = dbg;
  return e;
}

class MidpointStep : public ::testing::TestWithParam<double> {};

}  // namespace

// dt > 0 (forward) and dt < 0 (backward from t_k for negative offsets).
TEST_P(MidpointStep, JacobiansMatchCentralDifferences) {
  const double dt = GetParam();
  test_support::SmoothTrajectory traj(3);
  const Vector3d ba(0.1, -0.05, 0.2), bg(0.01, 0.02, -0.015);
  const double t0 = 0.7;
  // A delta that has already integrated a while, so R0 != I and beta != 0.
  ImuDelta d0 = ImuDelta::start(traj.sample(t0 - 0.1 * (dt > 0 ? 1 : -1), ba, bg));
  for (int i = 1; i <= 20; ++i) midpointStep(traj.sample(d0.end.t + (dt > 0 ? 0.005 : -0.005), ba, bg), ba, bg, &d0);
  const ImuSample s1 = traj.sample(d0.end.t + dt, ba, bg);

  ImuDelta d = d0;
  Matrix15d F;
  Matrix15x18d V;
  midpointStep(s1, ba, bg, &d, &F, &V);

  const double eps = 1e-6;
  Matrix15d F_num;
  for (int j = 0; j < 15; ++j) {
    Vector15d e = Vector15d::Zero();
    e[j] = eps;
    ImuDelta dp = perturbed(d0, e), dm = perturbed(d0, -e);
    const Vector3d dba_p = e.segment<3>(kBa), dbg_p = e.segment<3>(kBg);
    midpointStep(s1, ba + dba_p, bg + dbg_p, &dp);
    midpointStep(s1, ba - dba_p, bg - dbg_p, &dm);
    // Bias error state: the step keeps the bias, so it maps to itself.
    F_num.col(j) = (difference(dp, d, dba_p, dbg_p) - difference(dm, d, -dba_p, -dbg_p)) / (2 * eps);
  }
  EXPECT_LT((F - F_num).cwiseAbs().maxCoeff(), 1e-8) << "F\n" << F << "\nnumeric\n" << F_num;

  // Noise Jacobian: perturb the readings at both ends.
  Matrix15x18d V_num = Matrix15x18d::Zero();
  for (int j = 0; j < 12; ++j) {
    auto run = [&](double sign) {
      ImuDelta x = d0;
      ImuSample s = s1;
      const int block = j / 3, axis = j % 3;
      Vector3d* target = block == 0 ? &x.end.acc : block == 1 ? &x.end.gyr : block == 2 ? &s.acc : &s.gyr;
      (*target)[axis] += sign * eps;
      midpointStep(s, ba, bg, &x);
      return difference(x, d, Vector3d::Zero(), Vector3d::Zero());
    };
    V_num.col(j) = (run(1.0) - run(-1.0)) / (2 * eps);
  }
  EXPECT_LT((V.leftCols<12>() - V_num.leftCols<12>()).cwiseAbs().maxCoeff(), 1e-8)
      << "V\n" << V << "\nnumeric\n" << V_num;
  // Bias walk enters the bias rows only, scaled by |dt| per the VINS-Mono noise model.
  EXPECT_NEAR(V(kBa, 12), dt, 1e-15);
  EXPECT_NEAR(V(kBg + 2, 17), dt, 1e-15);

  // J_bias is F applied to the previous J_bias.
  EXPECT_LT((d.J_bias - F * d0.J_bias).cwiseAbs().maxCoeff(), 1e-12);
}

INSTANTIATE_TEST_SUITE_P(BothDirections, MidpointStep, ::testing::Values(0.005, -0.005, 0.0031, -0.0017));
