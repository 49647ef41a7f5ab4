// predictState: a known state moved on through the IMU readings of a smooth
// trajectory lands on the trajectory's state at the end of the readings.
#include "td_vio/imu/state_prediction.h"
#include "td_vio/math/so3.h"
#include "trajectory_fixture.h"

#include <gtest/gtest.h>

using namespace td_vio;
using Eigen::Vector3d;

TEST(StatePrediction, FollowsTheTrajectoryThroughItsReadings) {
  test_support::SmoothTrajectory traj(5);
  const Vector3d ba(0.05, -0.1, 0.08), bg(0.004, -0.002, 0.01);
  const double t0 = 0.4, t1 = 1.4;
  const std::vector<ImuSample> readings = traj.samples(t0, t1, 1000.0, ba, bg);
  ImuDelta d = ImuDelta::start(readings.front());
  for (size_t i = 1; i < readings.size(); ++i) midpointStep(readings[i], ba, bg, &d);
  ASSERT_NEAR(d.dt, t1 - t0, 1e-9);

  const NavState x = predictState(traj.state(t0, ba, bg), d, traj.g_w());
  const NavState truth = traj.state(t1, ba, bg);
  const double dp = (x.p_w_b - truth.p_w_b).norm(), dv = (x.v_w_b - truth.v_w_b).norm();
  const double dq = math::logQuat(truth.q_w_b.conjugate() * x.q_w_b).norm();
  // What remains is the mid-point rule's own error over 1 s at 1 kHz,
  // measured 3.3e-6 m, 3.5e-6 m/s and 2.3e-7 rad; bounds 3-4x that. A wrong
  // term (velocity, gravity, the rotation of alpha) is off by centimetres.
  EXPECT_LT(dp, 1e-5) << dp;
  EXPECT_LT(dv, 1e-5) << dv;
  EXPECT_LT(dq, 1e-6) << dq;
  EXPECT_NEAR(x.q_w_b.norm(), 1.0, 1e-12);
  EXPECT_EQ(x.ba, ba);
  EXPECT_EQ(x.bg, bg);
  // Without the gravity term the position would be off by g t^2 / 2.
  const NavState no_gravity = predictState(traj.state(t0, ba, bg), d, Vector3d::Zero());
  EXPECT_GT((no_gravity.p_w_b - truth.p_w_b).norm(), 4.0);
}
