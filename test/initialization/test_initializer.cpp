// The whole initialiser on simulated images through the real FeatureTracker:
// every offset of the table, the InitialState timing contract (states
// at t_k, camera at t_k + td by IMU propagation), the start from rest during
// the stationary start of EuRoC V1_01 (and the wait through it without it),
// a rolling shutter, refusals and reset.
#include "init_test_data.h"

#include "td_vio/imu/propagation_cache.h"
#include "td_vio/initialization/initializer.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

using namespace td_vio;
using Eigen::Quaterniond;
using Eigen::Vector2d;
using Eigen::Vector3d;

namespace {

const InitRecording& flight() {
  static const InitRecording rec = loadSimulatorRun(init_test::simDir("init_v1_02_s10"));
  return rec;
}

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.empty() ? NAN : v[v.size() / 2];
}

}  // namespace

// The offsets, with the stamps relabelled (stamp = true time - td).
TEST(Initializer, SimulatedFlightInitialisesForEveryOffset) {
  const InitRecording& base = flight();
  const InitializerOptions opt = InitializerOptions::load(base.config);
  for (double td : {0.0, 0.06, 0.12, -0.12, 0.18}) {
    const InitRecording rec = withExtraTimeOffset(base, td);
    const ReplayOutcome r = replayInitializer(rec, opt);
    ASSERT_TRUE(r.initialised) << "td " << td << ": " << r.last_why_not;
    std::printf("td %+.3f: after %.2f s, scale err %.3f, gravity %.2f deg, velocity %.3f m/s, td est %+.4f, %.1f ms per attempt\n",
                td, r.t_init - rec.frames.front().stamp, r.error.scale, r.error.gravity_deg,
                r.error.velocity, r.state.td, r.ms_max);
    // The success criterion.
    EXPECT_TRUE(initSucceeded(r.error))
        << "scale " << r.error.scale << " gravity " << r.error.gravity_deg << " v " << r.error.velocity
        << " td " << r.error.td;
    // In flight from the first frame: the first full window (11 frames 0.2 s
    // apart, plus up to 0.2 s while the IMU covers the offset search) suffices.
    EXPECT_LT(r.t_init - rec.frames.front().stamp, 2.5);
    const InitialState& s = r.state;
    ASSERT_EQ(s.states.size(), 11u);
    ASSERT_EQ(s.stamps.size(), 11u);
    EXPECT_NEAR(s.g_w.z(), 9.81, 1e-9);
    EXPECT_LT(s.states[0].p_w_b.norm(), 1e-9);  // origin at body 0
    const Eigen::Matrix3d R0 = s.states[0].q_w_b.toRotationMatrix();
    EXPECT_NEAR(std::atan2(R0(1, 0), R0(0, 0)), 0.0, 1e-9);  // yaw of body 0 zero
    EXPECT_GT(s.p_w_f.size(), 100u);
    // Gyro bias against the simulator's true bias (0.08 rad/s scale): 3 mrad/s.
    EXPECT_LT((s.states[0].bg - groundTruthAt(rec.gt, s.stamps[0]).bg).norm(), 3e-3);
  }
}

// The estimator projects landmarks with the pose at t_k + td propagated from
// states[k]: that must reproject the features of frame k; the states used
// as they are (no td) must not.
TEST(Initializer, StatesAtImuTimesReprojectWithTheOffset) {
  const InitRecording rec = withExtraTimeOffset(flight(), 0.12);
  const InitializerOptions opt = InitializerOptions::load(rec.config);
  const ReplayOutcome r = replayInitializer(rec, opt);
  ASSERT_TRUE(r.initialised) << r.last_why_not;
  const InitialState& s = r.state;
  ImuBuffer imu;
  for (const auto& x : rec.imu) imu.push(x);
  std::map<double, const TrackedFrame*> by_stamp;
  for (const auto& f : rec.frames) by_stamp[f.stamp] = &f;
  std::vector<double> err_td, err_none;
  for (size_t k = 0; k < s.states.size(); ++k) {
    const TrackedFrame& f = *by_stamp.at(s.stamps[k]);
    PropagationCache cache(s.stamps[k], imu.around(s.stamps[k] + 0.5 * s.td, 0.5 * std::abs(s.td) + 0.02),
                           s.states[k].ba, s.states[k].bg);
    const PropagatedState ps = cache.propagate(s.states[k], s.td, s.g_w);
    for (size_t i = 0; i < f.ids.size(); ++i) {
      auto it = s.p_w_f.find(f.ids[i]);
      if (it == s.p_w_f.end()) continue;
      auto project = [&](const Quaterniond& q_w_b, const Vector3d& p_w_b) {
        const Vector3d pb = q_w_b.conjugate() * (it->second - p_w_b);
        const Vector3d pc = s.R_b_c.transpose() * (pb - s.p_b_c);
        return 460.0 * (pc.head<2>() / pc.z() - f.xy[i]).norm();
      };
      err_td.push_back(project(ps.q_w_b, ps.p_w_b));
      err_none.push_back(project(s.states[k].q_w_b, s.states[k].p_w_b));
    }
  }
  ASSERT_GT(err_td.size(), 500u);
  std::printf("median reprojection error: %.2f px with the offset, %.2f px without\n", median(err_td),
              median(err_none));
  // SfM residuals are ~0.3 px; the back-and-forth integration over 120 ms
  // with the initial biases adds little: well below 1 px.
  EXPECT_LT(median(err_td), 1.0);
  EXPECT_GT(median(err_none), 5.0 * median(err_td));
}

namespace {

double takeOffTime(const InitRecording& rec) {  // the first time the true speed exceeds 0.1 m/s
  for (const auto& g : rec.gt)
    if (g.x.v_w_b.norm() > 0.1) return g.t;
  return NAN;
}

}  // namespace

// V1_01 stands still for ~3 s of this clip, then takes off: the initialiser
// starts from rest as soon as 0.4 s of frames and IMU stand still, with the
// state a still sensor gives (gravity, gyroscope bias, zero velocity).
TEST(Initializer, StartsFromRestBeforeTheTakeOffOfV1_01) {
  const InitRecording rec = loadSimulatorRun(init_test::simDir("init_v1_01_takeoff"));
  const InitializerOptions opt = InitializerOptions::load(rec.config);
  ASSERT_TRUE(opt.static_start.enabled);
  Initializer init(opt);
  size_t i = 0;
  InitialState st;
  InitializerDiagnostics d;
  double t_done = NAN;
  std::string why;
  for (const auto& f : rec.frames) {
    while (i < rec.imu.size() && rec.imu[i].t <= f.stamp + 0.3) init.addImu(rec.imu[i++]);
    init.addFrame(f);
    if (init.tryInitialize(&st, &why, &d)) {
      t_done = f.stamp;
      break;
    }
  }
  ASSERT_TRUE(std::isfinite(t_done)) << why;
  const double t0 = rec.frames.front().stamp;
  std::printf("take-off at %.2f s of the clip, started from rest at %.2f s (%zu frames over %.2f s, "
              "features moved %.2f px, IMU velocity %.4f m/s, angle %.4f rad)\n",
              takeOffTime(rec) - t0, t_done - t0, st.stamps.size(), d.rest.span, d.rest.motion_px,
              d.rest.velocity_excursion, d.rest.angle_excursion);
  EXPECT_TRUE(st.at_rest);
  // The first three frames the initialiser keeps (>= 0.2 s apart) span the 0.4 s.
  EXPECT_LT(t_done - t0, 1.0);
  EXPECT_LT(t_done, takeOffTime(rec) - 1.0);
  EXPECT_GE(d.rest.span, opt.static_start.min_span - 1e-3);
  EXPECT_TRUE(st.p_w_f.empty());
  ASSERT_GE(st.states.size(), 3u);
  ASSERT_EQ(st.states.size(), st.stamps.size());
  EXPECT_DOUBLE_EQ(st.td, opt.td_initial);
  EXPECT_DOUBLE_EQ(st.td_sigma, opt.td_sigma_unobserved);  // a still sensor says nothing about the offset
  for (size_t k = 0; k < st.states.size(); ++k) {
    const NavState& x = st.states[k];
    const NavState g = groundTruthAt(rec.gt, st.stamps[k]);
    EXPECT_LT(x.p_w_b.norm(), 1e-12);
    EXPECT_LT(x.v_w_b.norm(), 1e-12);
    // Gravity in the body frame against the truth; the simulated turn-on
    // accelerometer bias tilts it by up to |ba| / g (0.1 / 9.81 = 0.6 deg).
    const Vector3d up_est = x.q_w_b.conjugate() * Vector3d::UnitZ();
    const Vector3d up_true = g.q_w_b.conjugate() * Vector3d::UnitZ();
    EXPECT_LT(std::acos(std::min(1.0, up_est.dot(up_true))) * 180.0 / M_PI, 1.0);
    // Gyroscope bias: the mean rate of a still gyro (0.4 s of 200 Hz noise).
    EXPECT_LT((x.bg - g.bg).norm(), 3e-3);
  }
}

// With the start from rest off, the initialiser waits through the stand
// (no parallax) and initialises once the MAV flies.
TEST(Initializer, WithoutStaticStartWaitsThroughTheStationaryStartOfV1_01) {
  const InitRecording rec = loadSimulatorRun(init_test::simDir("init_v1_01_takeoff"));
  InitializerOptions opt = InitializerOptions::load(rec.config);
  opt.static_start.enabled = false;
  Initializer init(opt);
  size_t i = 0;
  int refusals = 0;
  bool done = false;
  InitialState st;
  double t_done = 0.0;
  std::string why;
  for (const auto& f : rec.frames) {
    while (i < rec.imu.size() && rec.imu[i].t <= f.stamp + 0.3) init.addImu(rec.imu[i++]);
    init.addFrame(f);
    if (!init.windowFull()) continue;
    if (init.tryInitialize(&st, &why)) {
      done = true;
      t_done = f.stamp;
      break;
    }
    ++refusals;
    const double speed = groundTruthAt(rec.gt, f.stamp).v_w_b.norm();
    // While standing still the refusal names the missing parallax.
    if (speed < 0.01) {
      EXPECT_NE(why.find("parallax"), std::string::npos) << why;
    }
  }
  ASSERT_TRUE(done) << why;
  EXPECT_GT(refusals, 5);
  std::printf("take-off at %.2f s of the clip, initialised at %.2f s after %d refusals\n",
              takeOffTime(rec) - rec.frames.front().stamp, t_done - rec.frames.front().stamp, refusals);
  EXPECT_FALSE(st.at_rest);
  EXPECT_GT(t_done, takeOffTime(rec));
  const InitError e = evaluateInitialState(st, rec.gt, rec.td_true);
  EXPECT_TRUE(initSucceeded(e))
      << "scale " << e.scale << " gravity " << e.gravity_deg << " v " << e.velocity << " td " << e.td;
}

// A rolling-shutter phone-like case (30 ms readout, +60 ms offset, fast V1_03
// flight): with each observation moved to the middle row's time the window
// fits one pose per image, and td is the middle row's offset; without the
// correction the distorted SfM leaves the scale too uncertain to accept.
TEST(Initializer, RollingShutterFlightWithRowCorrection) {
  const InitRecording rec = loadSimulatorRun(init_test::simDir("ci_v1_03_rs30_td60"));
  InitializerOptions opt = InitializerOptions::load(rec.config);
  ASSERT_TRUE(opt.rolling_shutter);
  ASSERT_NEAR(opt.rolling_shutter_tr, 0.030, 1e-9);
  const double t_end = rec.frames.front().stamp + 12.0;
  const ReplayOutcome r = replayInitializer(rec, opt, -1e300, t_end);
  ASSERT_TRUE(r.initialised) << r.last_why_not;
  const double td_mid = rec.td_true + 0.5 * opt.rolling_shutter_tr;
  const InitError e = evaluateInitialState(r.state, rec.gt, td_mid);
  std::printf("rolling shutter: after %.2f s, scale err %.3f, gravity %.2f deg, velocity %.3f m/s, td %+.4f (middle row %+.4f)\n",
              r.t_init - rec.frames.front().stamp, e.scale, e.gravity_deg, e.velocity, r.state.td, td_mid);
  EXPECT_TRUE(initSucceeded(e)) << "scale " << e.scale << " gravity " << e.gravity_deg << " v "
                                        << e.velocity << " td " << e.td;

  opt.rolling_shutter = false;
  const ReplayOutcome plain = replayInitializer(rec, opt, -1e300, t_end);
  const bool plain_ok = plain.initialised && initSucceeded(evaluateInitialState(plain.state, rec.gt, td_mid));
  EXPECT_FALSE(plain_ok) << "the row correction is not needed on this flight: the test no longer shows it";
}

TEST(Initializer, RefusesWithTooFewCorrespondencesAndResets) {
  const InitRecording& rec = flight();
  InitializerOptions opt = InitializerOptions::load(rec.config);
  Initializer init(opt);
  size_t i = 0;
  for (size_t n = 0; n < 30; ++n) {  // 3 s at 10 Hz: 11 frames 0.2 s apart and more
    TrackedFrame f = rec.frames[n];
    f.ids.resize(10), f.xy.resize(10), f.uv.resize(10), f.velocity.resize(10), f.track_len.resize(10);
    while (i < rec.imu.size() && rec.imu[i].t <= f.stamp + 0.3) init.addImu(rec.imu[i++]);
    init.addFrame(f);
  }
  ASSERT_TRUE(init.windowFull());
  InitialState st;
  std::string why;
  EXPECT_FALSE(init.tryInitialize(&st, &why));
  // 10 features per frame: no frame pair has VINS-Mono's 20 correspondences.
  EXPECT_NE(why.find("SfM: no frame pair"), std::string::npos) << why;
  init.reset();
  EXPECT_EQ(init.windowSize(), 0u);
  EXPECT_TRUE(init.imu().empty());
  EXPECT_FALSE(init.tryInitialize(&st, &why));
  EXPECT_NE(why.find("collecting frames"), std::string::npos) << why;
}

// A restart of the tracker empties the window.
TEST(Initializer, TrackerRestartEmptiesTheWindow) {
  const InitRecording& rec = flight();
  Initializer init(InitializerOptions::load(rec.config));
  for (size_t n = 0; n < 10; n += 2) init.addFrame(rec.frames[n]);  // 0.2 s apart: all kept
  EXPECT_EQ(init.windowSize(), 5u);
  TrackedFrame f = rec.frames[10];
  f.restart = true;
  init.addFrame(f);
  EXPECT_EQ(init.windowSize(), 1u);
  init.addFrame(rec.frames[2]);  // time going back
  EXPECT_EQ(init.windowSize(), 1u);
}

// The success table's criterion scores td at every offset: a start whose td
// wandered 15 ms off a true 0 is a failure like one 15 ms off +60 ms.
TEST(Initializer, SuccessCriterionScoresTdAtZeroOffsetToo) {
  InitError e;
  e.scale = 0.01, e.gravity_deg = 0.2, e.velocity = 0.02, e.td = 0.002;
  EXPECT_TRUE(initSucceeded(e));
  e.td = 0.015;
  EXPECT_FALSE(initSucceeded(e));
  e.td = 0.002, e.scale = 0.06;
  EXPECT_FALSE(initSucceeded(e));
}

// V1_03 at -120 ms: the first attempt's offset search is inconclusive, and
// the window aligned at the YAML's td (0) passes VINS-Mono's gates (positive
// scale, |g| within 1 m/s^2) with a scale 3 % of the truth and gravity 37 deg
// off. Even refined, it stays 141 px off the images: it is refused, and a
// later attempt, whose search sees the offset, hands over the right state.
TEST(Initializer, RefusesAWindowAlignedAtAWrongOffset) {
  const InitRecording rec = loadSimulatorRun(init_test::simDir("init_v1_03_s34_tdm120"));
  InitializerOptions opt = InitializerOptions::load(rec.config);
  opt.td_initial = 0.0;
  const ReplayOutcome r = replayInitializer(rec, opt);
  ASSERT_TRUE(r.initialised) << r.last_why_not;
  const InitError e = evaluateInitialState(r.state, rec.gt, rec.td_true);
  std::printf("initialised %.2f s after the first frame: td %.1f ms (true %.1f), scale error %.3f, gravity %.2f deg\n",
              r.t_init - rec.frames.front().stamp, 1e3 * r.state.td, 1e3 * rec.td_true, e.scale, e.gravity_deg);
  EXPECT_TRUE(initSucceeded(e));
  EXPECT_NEAR(r.state.td, rec.td_true, 0.01);
  EXPECT_LT(r.diagnostics.refinement.rms_px, opt.max_window_rms_px);
  EXPECT_LT(r.t_init - rec.frames.front().stamp, 4.0);
}

// The IMU a frame needs before it joins covers what an attempt asks for, and
// both follow the offset search (its range, widened at run time) or the fixed
// offset when the search is off.
TEST(Initializer, ImuSpanToJoinCoversTheAttemptsSpan) {
  InitializerOptions o;
  o.td_search.range = 0.2;
  o.td_search.coarse_step = 0.01;
  EXPECT_DOUBLE_EQ(o.tdSearchSpan(), 0.21);
  EXPECT_DOUBLE_EQ(o.imuSpanForAttempt(), 0.21 + 0.02);
  EXPECT_DOUBLE_EQ(o.imuSpanToJoin(), 0.21 + 0.03);
  o.td_search.range = 0.4;
  EXPECT_DOUBLE_EQ(o.imuSpanToJoin(), 0.41 + 0.03);
  o.enable_td_search = false;
  o.td_initial = -0.06;
  EXPECT_DOUBLE_EQ(o.imuSpanForAttempt(), 0.06 + 0.02);
  EXPECT_DOUBLE_EQ(o.imuSpanToJoin(), 0.06 + 0.03);
  EXPECT_GT(o.imuSpanToJoin(), o.imuSpanForAttempt());
}
