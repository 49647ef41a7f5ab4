// The start from rest on synthetic frames and IMU: a still sensor is
// recognised with the state it implies (gravity, gyroscope bias); features
// that move, an IMU that moves, a span too short or IMU that does not reach
// the frames are refused with the reason.
#include "td_vio/initialization/static_start.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

using namespace td_vio;
using Eigen::Vector2d;
using Eigen::Vector3d;

namespace {

constexpr double kFocal = 460.0;

// Frames every 0.2 s with 60 features; feature i moves by `drift_px` per
// frame (on the 460 px focal) along x.
std::deque<TrackedFrame> frames(int n, double drift_px, double t0 = 10.0) {
  std::deque<TrackedFrame> w;
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(-0.5, 0.5);
  std::vector<Vector2d> xy0(60);
  for (auto& p : xy0) p = Vector2d(u(rng), u(rng));
  for (int k = 0; k < n; ++k) {
    TrackedFrame f;
    f.stamp = t0 + 0.2 * k;
    for (int i = 0; i < 60; ++i) {
      f.ids.push_back(i);
      f.xy.push_back(xy0[i] + Vector2d(k * drift_px / kFocal, 0.0));
    }
    w.push_back(f);
  }
  return w;
}

// A still IMU at 200 Hz: specific force = R_b_w (0, 0, g) + ba with white
// noise, rate = bg with white noise; `shake` adds a 2 Hz sway of that
// amplitude [m/s^2] to the accelerometer.
ImuBuffer stillImu(const Eigen::Quaterniond& q_w_b, const Vector3d& ba, const Vector3d& bg, double shake = 0.0) {
  ImuBuffer b;
  std::mt19937 rng(7);
  std::normal_distribution<double> n(0.0, 1.0);
  for (int i = 0; i <= 200 * 4; ++i) {
    ImuSample s;
    s.t = 9.0 + 0.005 * i;
    s.acc = q_w_b.conjugate() * Vector3d(0, 0, 9.81) + ba + 0.05 * Vector3d(n(rng), n(rng), n(rng)) +
            Vector3d(shake * std::sin(2.0 * M_PI * 2.0 * s.t), 0.0, 0.0);
    s.gyr = bg + 0.004 * Vector3d(n(rng), n(rng), n(rng));
    b.push(s);
  }
  return b;
}

const Eigen::Quaterniond kTilted(Eigen::AngleAxisd(0.3, Vector3d::UnitX()) * Eigen::AngleAxisd(-0.2, Vector3d::UnitY()) *
                                 Eigen::AngleAxisd(1.0, Vector3d::UnitZ()));

}  // namespace

TEST(StaticStart, StillFramesAndImuGiveTheStateAtRest) {
  const std::deque<TrackedFrame> w = frames(4, 0.1);
  const Vector3d ba(0.0, 0.0, 0.05), bg(0.01, -0.02, 0.015);
  const ImuBuffer imu = stillImu(kTilted, kTilted.conjugate() * ba, bg);
  const StaticStartOptions opt;
  const StaticStartCheck c = checkStaticStart(w, imu, 0.0, kFocal, opt);
  ASSERT_TRUE(c.still) << c.why_not;
  EXPECT_EQ(c.first, 0u);
  EXPECT_NEAR(c.span, 0.6, 1e-9);
  EXPECT_NEAR(c.motion_px, 0.3, 1e-9);  // three frames of 0.1 px from the first
  EXPECT_EQ(c.common, 60);

  const InitialState st = staticInitialState(w, c, 0.01, 0.05, 9.81, Eigen::Matrix3d::Identity(), Vector3d::Zero());
  EXPECT_TRUE(st.at_rest);
  ASSERT_EQ(st.states.size(), 4u);
  EXPECT_EQ(st.stamps, std::vector<double>({10.0, 10.2, 10.4, 10.6}));
  EXPECT_DOUBLE_EQ(st.td, 0.01);
  EXPECT_DOUBLE_EQ(st.td_sigma, 0.05);
  EXPECT_TRUE(st.p_w_f.empty());
  for (const NavState& x : st.states) {
    EXPECT_EQ(x.p_w_b, Vector3d::Zero());
    EXPECT_EQ(x.v_w_b, Vector3d::Zero());
    // Roll and pitch from gravity (yaw is free, set to zero): the same up
    // direction in the body frame within the noise of 0.6 s of readings.
    const Vector3d up_est = x.q_w_b.conjugate() * Vector3d::UnitZ();
    const Vector3d up_true = kTilted.conjugate() * Vector3d::UnitZ();
    EXPECT_LT(std::acos(std::min(1.0, up_est.dot(up_true))), 1e-3);
    const Eigen::Matrix3d R = x.q_w_b.toRotationMatrix();
    EXPECT_NEAR(std::atan2(R(1, 0), R(0, 0)), 0.0, 1e-9);
    EXPECT_LT((x.bg - bg).norm(), 1e-3);
    // The bias along gravity is what the mean force has beyond g.
    EXPECT_NEAR(x.ba.dot(up_true), 0.05, 0.01);
  }
  // The gyroscope bias's sigma: 0.004 rad/s readings over 121 samples, and
  // the 1 px over 0.6 s (1/460/0.6 rad/s) the images would not have shown.
  const double expected = std::hypot(0.004 / std::sqrt(121.0), 1.0 / kFocal / 0.6);
  EXPECT_NEAR(st.bg_sigma, expected, 0.02 * expected);
  EXPECT_LT((st.states.front().bg - bg).cwiseAbs().maxCoeff(), 3.0 * st.bg_sigma);
}

TEST(StaticStart, MovingFeaturesAreNotRest) {
  // 1.5 px per frame: 0.3 s into the span the features have moved 1.5 px.
  const StaticStartCheck c =
      checkStaticStart(frames(4, 1.5), stillImu(kTilted, Vector3d::Zero(), Vector3d::Zero()), 0.0, kFocal, {});
  EXPECT_FALSE(c.still);
  EXPECT_NE(c.why_not.find("images still for 0 s"), std::string::npos) << c.why_not;
}

TEST(StaticStart, ASpanShorterThanTheMinimumIsNotRestYet) {
  const StaticStartCheck c =
      checkStaticStart(frames(2, 0.0), stillImu(kTilted, Vector3d::Zero(), Vector3d::Zero()), 0.0, kFocal, {});
  EXPECT_FALSE(c.still);
  EXPECT_NEAR(c.span, 0.2, 1e-9);
  EXPECT_NE(c.why_not.find("images still for 0.2 s"), std::string::npos) << c.why_not;
}

TEST(StaticStart, AnImuThatMovesUnderStillImagesIsNotRest) {
  // A scene that moves with the sensor (a vehicle's interior): the images
  // stand still, the accelerometer sways by 1 m/s^2.
  const StaticStartCheck c =
      checkStaticStart(frames(4, 0.0), stillImu(kTilted, Vector3d::Zero(), Vector3d::Zero(), 1.0), 0.0, kFocal, {});
  EXPECT_FALSE(c.still);
  EXPECT_GT(c.velocity_excursion, 0.1);  // 1 / (2 pi 2 Hz) = 0.08 m/s amplitude, 0.16 m/s peak to peak
  EXPECT_NE(c.why_not.find("the IMU moves"), std::string::npos) << c.why_not;
}

TEST(StaticStart, WaitsForImuAroundTheFrames) {
  // The IMU of stillImu ends at 13 s; frames up to 13.0 s need readings past it.
  const StaticStartCheck c = checkStaticStart(frames(4, 0.0, 12.4), stillImu(kTilted, Vector3d::Zero(), Vector3d::Zero()),
                                              0.0, kFocal, {});
  EXPECT_FALSE(c.still);
  EXPECT_NE(c.why_not.find("waiting for IMU"), std::string::npos) << c.why_not;
}

TEST(StaticStart, TooFewCommonFeaturesOrDisabledAreNotRest) {
  std::deque<TrackedFrame> w = frames(4, 0.0);
  for (auto& f : w) {
    f.ids.resize(8);
    f.xy.resize(8);
  }
  const ImuBuffer imu = stillImu(kTilted, Vector3d::Zero(), Vector3d::Zero());
  EXPECT_FALSE(checkStaticStart(w, imu, 0.0, kFocal, {}).still);
  StaticStartOptions off;
  off.enabled = false;
  const StaticStartCheck c = checkStaticStart(frames(4, 0.0), imu, 0.0, kFocal, off);
  EXPECT_FALSE(c.still);
  EXPECT_NE(c.why_not.find("disabled"), std::string::npos);
}
