// The initialisers the offline runner composes for benchmarks: the
// ground-truth start (a still window handed over at rest) and the delayed
// start (td_vio_run --init-after).
#include "td_vio/pipeline/pipeline.h"

#include <gtest/gtest.h>
#include <Eigen/Geometry>

using namespace td_vio;
using Eigen::Vector3d;

namespace {

constexpr double kFrameInterval = 0.1;  // [s]

// Ground truth at 100 Hz: still until t_move, then 0.5 m/s along x.
std::vector<GroundTruthState> groundTruth(double t_move, double t_end) {
  std::vector<GroundTruthState> gt;
  for (int k = 0; k * 0.01 <= t_end + 1e-9; ++k) {
    const double t = k * 0.01;
    GroundTruthState g;
    g.t = t;
    g.x.p_w_b = Vector3d(t > t_move ? 0.5 * (t - t_move) : 0.0, 0.0, 0.0);
    g.x.v_w_b = Vector3d(t > t_move ? 0.5 : 0.0, 0.0, 0.0);
    gt.push_back(g);
  }
  return gt;
}

std::vector<TrackedFrame> framesUntil(double t_end) {
  std::vector<TrackedFrame> frames;
  for (int k = 0; k * kFrameInterval <= t_end + 1e-9; ++k) {
    TrackedFrame f;
    f.stamp = k * kFrameInterval;
    frames.push_back(f);
  }
  return frames;
}

bool initialize(const InitializerFn& init, double t_end, InitialState* out, std::string* why) {
  ImuBuffer imu;
  InitializerReport report;
  const bool ok = init(framesUntil(t_end), imu, out, &report);
  *why = report.why_not;
  return ok;
}

}  // namespace

TEST(GroundTruthInitializer, StillWindowIsHandedOverAtRest) {
  const InitializerFn init = groundTruthInitializer(groundTruth(5.0, 10.0), 11, 0.0, Eigen::Matrix3d::Identity(),
                                                    Vector3d::Zero(), 9.81);
  InitialState st;
  std::string why;
  ASSERT_TRUE(initialize(init, 2.0, &st, &why)) << why;
  EXPECT_EQ(st.states.size(), 11u);
  EXPECT_TRUE(st.at_rest);
  // A window that ends in motion is not at rest.
  ASSERT_TRUE(initialize(init, 5.5, &st, &why)) << why;
  EXPECT_FALSE(st.at_rest);
  EXPECT_NEAR(st.states.back().v_w_b.x(), 0.5, 1e-9);
}

TEST(GroundTruthInitializer, WaitsForAFullWindow) {
  const InitializerFn init = groundTruthInitializer(groundTruth(5.0, 10.0), 11, 0.0, Eigen::Matrix3d::Identity(),
                                                    Vector3d::Zero(), 9.81);
  InitialState st;
  std::string why;
  EXPECT_FALSE(initialize(init, 0.5, &st, &why));
  EXPECT_EQ(why, "collecting frames");
}

TEST(DelayedInitializer, AsksOnlyAfterTheDelayAndSaysWhy) {
  const InitializerFn init = delayedInitializer(
      groundTruthInitializer(groundTruth(5.0, 10.0), 11, 0.0, Eigen::Matrix3d::Identity(), Vector3d::Zero(), 9.81),
      6.0);
  InitialState st;
  std::string why;
  EXPECT_FALSE(initialize(init, 5.9, &st, &why));
  EXPECT_NE(why.find("not before 6 s after the first image (--init-after)"), std::string::npos) << why;
  ASSERT_TRUE(initialize(init, 6.0, &st, &why)) << why;
  EXPECT_NEAR(st.stamps.back(), 6.0, 1e-9);
  EXPECT_FALSE(st.at_rest);
}
