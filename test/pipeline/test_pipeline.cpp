// The pipeline (tracker + estimator) on simulated flights from images,
// against ground truth: ATE after SE(3) alignment and the time offset.
#include "td_vio/pipeline/pipeline.h"

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>
#include <Eigen/Geometry>

#include <fstream>

using namespace td_vio;
using Eigen::Vector3d;

namespace {

struct RunResult {
  double ate = NAN;
  double td_rms_after_10s = NAN;
  int estimated = 0, resets = 0;
  double solve_p50 = NAN;
  // The prior's information along the gauge directions (yaw; x, y, z summed)
  // after every frame: at the prior's linearisation point and at the
  // current estimates (Estimator::priorGaugeInformation).
  std::vector<double> yaw_info_lin, yaw_info_now, pos_info_lin, pos_info_now;
};

RunResult run(const std::string& name, bool estimate_td, bool use_initializer = false,
              bool marginalize_ended_tracks = false) {
  const std::string dir = std::string(TD_VIO_SIM_DATA) + "/" + name;
  const std::string yaml = dir + "/vins_config.yaml";
  if (!std::ifstream(yaml)) {
    ADD_FAILURE() << "simulated data missing: " << dir;
    return {};
  }
  Pipeline pipeline(yaml);
  EstimatorOptions o = pipeline.estimator().options();
  EXPECT_TRUE(o.estimate_td);
  // Deterministic: iteration limit only, one thread.
  o.max_solver_time = 1e6;
  o.num_threads = 1;
  o.marginalize_ended_tracks = marginalize_ended_tracks;
  pipeline.setEstimatorOptions(o);
  const auto gt = readEurocGroundTruthCsv(dir + "/mav0/state_groundtruth_estimate0/data.csv");
  // Ground-truth start after take-off, with the configured td (0): the
  // estimator has to find the offset itself.
  if (use_initializer) {
    pipeline.setInitializer(visualInertialInitializer(InitializerOptions::load(yaml)));
  } else {
    pipeline.setInitializer(groundTruthInitializer(gt, 11, 0.0, o.R_b_c, o.p_b_c, o.g_norm));
  }
  if (!estimate_td) {
    EstimatorOptions off = o;
    off.estimate_td = false;
    pipeline.setEstimatorOptions(off);
  }
  const auto imu = readEurocImuCsv(dir + "/mav0/imu0/data.csv");
  const auto images = readEurocImageCsv(dir + "/mav0/cam0/data.csv");
  // With a rolling shutter the frame's one pose is at the middle row, tr/2
  // after the first row: that is the td to find.
  const double row_shift = o.rolling_shutter ? 0.5 * o.rolling_shutter_tr : 0.0;
  std::map<long long, double> true_td;
  for (const SimulatedFrameTime& ft : readSimulatorTdCsv(dir + "/td.csv")) true_td[ft.stamp_ns] = ft.td + row_shift;
  size_t next_imu = 0;
  std::vector<EstimatorOutput> outs;
  std::vector<Eigen::Matrix4d> gauge_lin, gauge_now;
  const double t_start = images.front().stamp_ns * 1e-9;
  for (const ImageEntry& e : images) {
    const double t = e.stamp_ns * 1e-9;
    while (next_imu < imu.size() && imu[next_imu].t < t + 0.4) pipeline.addImu(imu[next_imu++]);
    // Ground-truth initialisation needs motion: start 6 s in (after take-off).
    // The initialiser gets everything and waits for motion itself.
    if (!use_initializer && t < t_start + 6.0 && !pipeline.estimator().initialized()) continue;
    pipeline.addImage(cv::imread(e.path, cv::IMREAD_GRAYSCALE), t);
    for (const auto& o2 : pipeline.poll()) {
      outs.push_back(o2);
      const Eigen::Matrix4d lin = pipeline.estimator().priorGaugeInformation(true);
      const Eigen::Matrix4d now = pipeline.estimator().priorGaugeInformation(false);
      gauge_lin.push_back(lin);
      gauge_now.push_back(now);
    }
  }
  while (next_imu < imu.size()) pipeline.addImu(imu[next_imu++]);
  for (const auto& o2 : pipeline.poll()) outs.push_back(o2);

  RunResult r;
  for (size_t i = 0; i < gauge_lin.size(); ++i) {
    r.yaw_info_lin.push_back(gauge_lin[i](3, 3));
    r.yaw_info_now.push_back(gauge_now[i](3, 3));
    r.pos_info_lin.push_back(gauge_lin[i].topLeftCorner<3, 3>().trace());
    r.pos_info_now.push_back(gauge_now[i].topLeftCorner<3, 3>().trace());
  }
  r.estimated = static_cast<int>(outs.size());
  r.resets = pipeline.stats().resets;
  std::vector<double> solve;
  double td_sq = 0;
  int td_n = 0;
  for (size_t i = 0; i < outs.size(); ++i) {
    solve.push_back(outs[i].solve_ms);
    const long long ns = std::llround(outs[i].stamp * 1e9 / 1e6) * 1000000LL;
    auto it = true_td.lower_bound(ns - 1000000);
    if (outs[i].stamp - outs.front().stamp > 10.0 && it != true_td.end()) {
      td_sq += std::pow(outs[i].td - it->second, 2);
      ++td_n;
    }
  }
  if (outs.size() > 10) {
    // Body positions at the corrected times against ground truth there.
    r.ate = absoluteTrajectoryError(outs, gt).rmse;
    std::sort(solve.begin(), solve.end());
    r.solve_p50 = solve[solve.size() / 2];
  }
  if (td_n) r.td_rms_after_10s = std::sqrt(td_sq / td_n);
  double it = 0, ev = 0, lin = 0, lm = 0;
  for (const auto& o2 : outs) it += o2.iterations, ev += o2.evaluation_ms, lin += o2.linear_solver_ms, lm += o2.landmarks;
  if (!outs.empty())
    std::printf("  mean per solve: %.1f iterations, evaluation %.1f ms, linear solver %.1f ms, %.0f landmarks\n",
                it / outs.size(), ev / outs.size(), lin / outs.size(), lm / outs.size());
  std::printf("%s (estimate_td %d): %d frames estimated, %d resets, ATE %.3f m, td RMS error after 10 s %.1f ms, "
              "solve p50 %.1f ms, final td %.1f ms\n",
              name.c_str(), estimate_td, r.estimated, r.resets, r.ate, 1e3 * r.td_rms_after_10s, r.solve_p50,
              outs.empty() ? NAN : 1e3 * outs.back().td);
  return r;
}

// Measured (deterministic): ATE 0.007, 0.007 and 0.006 m, td RMS 0.7 ms;
// bounds at about 4x and 3x for compiler and platform differences.
constexpr double kMaxAte = 0.03, kMaxTdRms = 0.002;
constexpr double kMaxAteEndedTracks = 0.0065;
// Rolling shutter (ci_v1_03_rs30_td60, fast V1_03 segment): ATE 0.017 m, td
// RMS 1.2 ms; simulator seeds 1 and 2: 0.027 / 0.020 m, 1.8 / 1.1 ms. Without
// the row correction: 0.049 / 0.053 / 0.051 m and 9.0 / 2.5 / 3.3 ms.
constexpr double kMaxAteRollingShutter = 0.035, kMaxTdRmsRollingShutter = 0.003;

// The window's gauge (world position and yaw) is seen by no measurement:
// only the gauge prior of the first window holds it, and marginalising can
// pass that information on or lose it, never add to it. At the prior's
// linearisation point, its information along the gauge must therefore never
// grow (a factor whose Jacobian is not gauge-invariant adds some). At the
// current estimates it differs by what linearising the prior elsewhere
// invents: measured at most 0.15 % on the +60 ms flight; 1 % fails.
void expectNoInventedGaugeInformation(const RunResult& r) {
  ASSERT_GT(r.yaw_info_lin.size(), 100u);
  double worst = 0.0;
  for (size_t i = 0; i < r.yaw_info_lin.size(); ++i) {
    if (i > 0) {
      EXPECT_LE(r.pos_info_lin[i], r.pos_info_lin[i - 1] * (1 + 1e-6)) << "frame " << i;
      EXPECT_LE(r.yaw_info_lin[i], r.yaw_info_lin[i - 1] * (1 + 1e-6)) << "frame " << i;
    }
    worst = std::max(worst, std::abs(r.yaw_info_now[i] / r.yaw_info_lin[i] - 1.0));
  }
  std::printf("  gauge information of the prior: yaw %.3g -> %.3g, position %.3g -> %.3g; at the estimates within %.2f %%\n",
              r.yaw_info_lin.front(), r.yaw_info_lin.back(), r.pos_info_lin.front(), r.pos_info_lin.back(),
              100.0 * worst);
  EXPECT_LT(worst, 0.01);
}

}  // namespace

TEST(Pipeline, SimulatedFlightWithoutOffset) {
  const RunResult r = run("ci_v1_01_gs_td0", true);
  EXPECT_GT(r.estimated, 100);
  EXPECT_EQ(r.resets, 0);
  EXPECT_LT(r.ate, kMaxAte);
}

TEST(Pipeline, SimulatedFlightWith60msOffset) {
  const RunResult r = run("ci_v1_01_gs_tdp060", true);
  EXPECT_GT(r.estimated, 100);
  EXPECT_EQ(r.resets, 0);
  EXPECT_LT(r.ate, kMaxAte);
  EXPECT_LT(r.td_rms_after_10s, kMaxTdRms);
  expectNoInventedGaugeInformation(r);
}

// marginalize_ended_tracks: a track that ended leaves with its observations
// instead of losing them. Measured: ATE 0.005 m against 0.007 m without it,
// td RMS 0.6 / 0.7 ms; the bound is 30 % above, so losing what the ended
// tracks hold fails.
TEST(Pipeline, SimulatedFlightWithEndedTracksMarginalised) {
  const RunResult on = run("ci_v1_01_gs_tdp060", true, false, true);
  EXPECT_GT(on.estimated, 100);
  EXPECT_EQ(on.resets, 0);
  EXPECT_LT(on.ate, kMaxAteEndedTracks);
  EXPECT_LT(on.td_rms_after_10s, kMaxTdRms);
}

// The whole chain: the paper's initialiser finds scale, gravity and the 60 ms
// offset after take-off, then the estimator runs on.
TEST(Pipeline, SimulatedFlightWithInitializer) {
  const RunResult r = run("ci_v1_01_gs_tdp060", true, true);
  EXPECT_GT(r.estimated, 80);
  EXPECT_EQ(r.resets, 0);
  EXPECT_LT(r.ate, kMaxAte);
  EXPECT_LT(r.td_rms_after_10s, kMaxTdRms);
}

// Rolling shutter (30 ms readout, +60 ms) on a fast V1_03-like flight: the
// estimator moves each observation to the middle row's time, so td_k is the
// offset of the middle row, 60 + 15 ms (run() compares with that).
TEST(Pipeline, SimulatedRollingShutterFlight) {
  const RunResult r = run("ci_v1_03_rs30_td60", true);
  EXPECT_GT(r.estimated, 100);
  EXPECT_EQ(r.resets, 0);
  EXPECT_LT(r.ate, kMaxAteRollingShutter);
  EXPECT_LT(r.td_rms_after_10s, kMaxTdRmsRollingShutter);
}
