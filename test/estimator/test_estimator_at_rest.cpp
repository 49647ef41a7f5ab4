// The estimator started from rest (InitialState::at_rest) on a still sensor
// with a consumer-grade noisy IMU and still images: the zero-velocity factors
// hold it in place; the same data without them drifts on the IMU alone.
// Then the images start to move and the estimator lets go.
#include "td_vio/estimator/estimator.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <map>
#include <random>

using namespace td_vio;
using Eigen::Vector2d;
using Eigen::Vector3d;

namespace {

struct StillRecording {
  std::vector<ImuSample> imu;
  std::vector<TrackedFrame> frames;
};

// 200 Hz IMU of a level sensor (white noise of the YAML's acc_n 0.1 and
// gyr_n 0.01 per reading) and 20 Hz frames of 60 points 2-4 m away (camera =
// body). At rest until `moves_from`, then accelerating along x at 0.5 m/s^2;
// with `stops`, for 1 s, then braking for 1 s to a pause 0.5 m further.
StillRecording stillRecording(double moves_from = 1e9, bool stops = false) {
  StillRecording r;
  std::mt19937 rng(11);
  std::normal_distribution<double> n(0.0, 1.0);
  const double accel = 0.5;
  auto accel_at = [&](double t) {
    if (t <= moves_from) return 0.0;
    if (!stops || t <= moves_from + 1.0) return accel;
    return t <= moves_from + 2.0 ? -accel : 0.0;
  };
  auto x_at = [&](double t) {
    const double tau = std::min(t - moves_from, stops ? 1.0 : 1e9);
    if (tau <= 0.0) return 0.0;
    const double braking = stops ? std::clamp(t - moves_from - 1.0, 0.0, 1.0) : 0.0;
    return 0.5 * accel * tau * tau + accel * braking - 0.5 * accel * braking * braking;
  };
  for (int i = 0; i <= 200 * 8; ++i) {
    ImuSample s;
    s.t = 0.005 * i;
    s.acc = Vector3d(accel_at(s.t), 0, 9.81) + 0.1 * Vector3d(n(rng), n(rng), n(rng));
    s.gyr = 0.01 * Vector3d(n(rng), n(rng), n(rng));
    r.imu.push_back(s);
  }
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::vector<Vector3d> points(60);
  for (auto& p : points) {
    const double z = 3.0 + u(rng);
    p = Vector3d(0.5 * z * u(rng), 0.5 * z * u(rng), z);
  }
  for (int k = 0; k < 120; ++k) {
    TrackedFrame f;
    f.stamp = 0.5 + 0.05 * k;
    const Vector3d p_w_b(x_at(f.stamp), 0.0, 0.0);
    for (int i = 0; i < 60; ++i) {
      const Vector3d pc = points[i] - p_w_b;
      f.ids.push_back(i);
      f.xy.push_back(pc.head<2>() / pc.z());
    }
    r.frames.push_back(f);
  }
  return r;
}

EstimatorOptions consumerImuOptions() {
  EstimatorOptions o;
  o.noise = ImuNoise{0.1, 0.01, 0.001, 1e-4};
  o.num_threads = 1;
  o.max_solver_time = 10.0;  // iteration limits only: deterministic
  return o;
}

struct RunResult {
  std::vector<EstimatorOutput> newest;  // after each frame
  std::map<double, bool> at_rest;       // each frame's flag, read when it is the newest
};

// Runs the recording from a start at rest on its first three frames, with
// the gyroscope bias (zero) handed over at bg_sigma (0: no prior).
RunResult run(const StillRecording& rec, const EstimatorOptions& opt, double bg_sigma = 0.0) {
  Estimator e(opt);
  for (const auto& s : rec.imu) e.addImu(s);
  InitialState st;
  st.at_rest = true;
  st.td_sigma = 0.05;
  st.bg_sigma = bg_sigma;
  const std::vector<TrackedFrame> first(rec.frames.begin(), rec.frames.begin() + 3);
  for (const auto& f : first) {
    st.stamps.push_back(f.stamp);
    st.states.emplace_back();
  }
  e.initialize(st, first);
  EXPECT_TRUE(e.initialized()) << e.failureReason();
  RunResult r;
  for (size_t k = 3; k < rec.frames.size(); ++k) {
    EstimatorOutput o;
    const FrameOutcome outcome = e.processFrame(rec.frames[k], &o);
    if (outcome == FrameOutcome::kWaitingForImu || outcome == FrameOutcome::kNotInitialized) break;
    EXPECT_EQ(outcome, FrameOutcome::kEstimated) << toString(outcome) << ": " << e.failureReason();
    EXPECT_TRUE(e.initialized()) << e.failureReason();
    r.newest.push_back(o);
    r.at_rest[o.stamp] = e.window().back().at_rest;
  }
  return r;
}

}  // namespace

TEST(EstimatorAtRest, ZeroVelocityHoldsAStillSensorInPlace) {
  const StillRecording rec = stillRecording();
  const RunResult held = run(rec, consumerImuOptions());
  EstimatorOptions off = consumerImuOptions();
  off.zero_velocity_sigma = 1e6;  // the factor weighs nothing
  const RunResult free = run(rec, off);
  ASSERT_GT(held.newest.size(), 100u);
  ASSERT_EQ(held.newest.size(), free.newest.size());
  for (const auto& [t, rest] : held.at_rest) EXPECT_TRUE(rest) << t;
  const NavState& h = held.newest.back().state;
  const NavState& f = free.newest.back().state;
  std::printf("after %.1f s at rest: held %.4f m, %.4f m/s; without zero velocity %.4f m, %.4f m/s\n",
              held.newest.back().stamp - rec.frames.front().stamp, h.p_w_b.norm(), h.v_w_b.norm(), f.p_w_b.norm(),
              f.v_w_b.norm());
  // 6 s of white noise alone (0.1 m/s^2 per reading at 200 Hz) moves a free
  // IMU by centimetres; held, the window stays within millimetres.
  EXPECT_LT(h.p_w_b.norm(), 0.005);
  EXPECT_LT(h.v_w_b.norm(), 0.005);
  EXPECT_GT(f.p_w_b.norm(), 5.0 * h.p_w_b.norm());
}

TEST(EstimatorAtRest, LetsGoOnceTheImagesMove) {
  // The sensor accelerates from 2.025 s on: held before, not after (neither
  // as the start's rest nor as a pause), and it follows the motion.
  const StillRecording rec = stillRecording(2.025);
  const RunResult r = run(rec, consumerImuOptions());
  ASSERT_GT(r.newest.size(), 100u);
  int held = 0, moving = 0;
  // The first 0.2 s of the motion move the points by less than 1 px
  // (x = 0.25 t^2: 1 cm, 1.5 px at 3 m after 0.2 s) and still read as rest.
  for (const auto& [t, rest] : r.at_rest) {
    if (t <= 2.025) {
      EXPECT_TRUE(rest) << t;
    }
    if (t > 2.025 + 0.2) {
      EXPECT_FALSE(rest) << t;
    }
    held += t <= 2.025;
    moving += t > 2.025 + 0.2;
  }
  EXPECT_GT(held, 20);
  EXPECT_GT(moving, 80);
  // x = 0.25 (t - 2.025)^2: 2.66 m at 5.29 s.
  const EstimatorOutput& last = r.newest.back();
  const double x_true = 0.25 * (last.stamp - 2.025) * (last.stamp - 2.025);
  std::printf("at %.2f s: x %.3f m (true %.3f m), v %.3f m/s (true %.3f m/s)\n", last.stamp, last.state.p_w_b.x(),
              x_true, last.state.v_w_b.x(), 0.5 * (last.stamp - 2.025));
  EXPECT_NEAR(last.state.p_w_b.x(), x_true, 0.05 * x_true);
}

TEST(EstimatorAtRest, MeasuredGyroBiasHoldsThroughTheFirstMotion) {
  // The first 0.2 s of the motion are held at zero velocity (see above)
  // while the accelerometer reads 0.5 m/s^2: the window can explain that
  // as a tilt of gravity, made through the gyroscope bias. The bias the
  // start from rest measured (its sigma as the static start computes it for
  // these frames: 0.01 rad/s over 21 readings and 1 px over 0.1 s at 460 px)
  // keeps the bias where it was.
  const StillRecording rec = stillRecording(2.025);
  const double bg_sigma = std::hypot(0.01 / std::sqrt(21.0), 1.0 / 460.0 / 0.1);
  auto largestBias = [](const RunResult& r) {
    double worst = 0.0;
    for (const EstimatorOutput& o : r.newest) worst = std::max(worst, o.state.bg.norm());
    return worst;
  };
  const double with_prior = largestBias(run(rec, consumerImuOptions(), bg_sigma));
  const double without = largestBias(run(rec, consumerImuOptions()));
  std::printf("largest gyroscope bias estimate (true 0): %.4f rad/s with the measured prior, %.4f without\n",
              with_prior, without);
  // Measured 0.020 rad/s (within the prior's 0.022) against 0.067 without;
  // bounds 25 % above and half of the unheld run's.
  EXPECT_LT(with_prior, 0.025);
  EXPECT_LT(with_prior, 0.5 * without);
}

TEST(EstimatorAtRest, HoldsAPauseAfterMotion) {
  // From rest, 2 s of motion (0.5 m, up to 0.5 m/s), then 2.95 s standing
  // still with 60 well-tracked points: no frame of the pause is a keyframe,
  // so the frame the check compares with (0.3 s earlier) has left the
  // window. Over those 0.3 s this IMU's white noise alone integrates to
  // about 0.007 m/s, so a fixed bound of 0.01 m/s misses many frames.
  const double moves_from = 1.5, stops_at = 3.5;
  const StillRecording rec = stillRecording(moves_from, true);
  EstimatorOptions opt = consumerImuOptions();
  opt.pause_recorded_views = true;
  const RunResult r = run(rec, opt);
  ASSERT_GT(r.newest.size(), 100u);
  int pause = 0, held = 0;
  for (const auto& [t, rest] : r.at_rest) {
    if (t > moves_from + 0.2 && t < stops_at) {
      EXPECT_FALSE(rest) << t;
    }
    // The check compares with the frame 0.3 s earlier, which must be still.
    if (t > stops_at + 0.35) {
      ++pause;
      held += rest;
    }
  }
  Vector3d p_first = Vector3d::Zero(), p_last = Vector3d::Zero();
  double span = 0.0;
  for (const EstimatorOutput& o : r.newest) {
    if (o.stamp <= stops_at + 0.35) continue;
    if (p_first.isZero()) p_first = o.state.p_w_b;
    p_last = o.state.p_w_b;
    span = std::max(span, (o.state.p_w_b - p_first).norm());
  }
  std::printf("pause: %d of %d frames held at zero velocity; position moved %.4f m (at most), %.4f m at the end; x %.4f m "
              "(true 0.5)\n", held, pause, span, (p_last - p_first).norm(), p_last.x());
  ASSERT_GT(pause, 45);
  EXPECT_GE(held, 0.9 * pause);
  // Measured 0.010 m (the landmarks of the keyframes before the pause hold
  // the position; so they do without the zero-velocity factors).
  EXPECT_LT(span, 0.015);
  EXPECT_NEAR(p_last.x(), 0.5, 0.025);
}
