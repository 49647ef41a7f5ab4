// The pipeline (tracker + estimator) on simulated flights from images,
// against ground truth: ATE after SE(3) alignment and the time offset.
#include "td_vio/pipeline/pipeline.h"

#include <gtest/gtest.h>
#include <opencv2/core/persistence.hpp>
#include <opencv2/imgcodecs.hpp>
#include <Eigen/Geometry>

#include <fstream>
#include <functional>
#include <regex>
#include <sstream>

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
  Eigen::Matrix3d R_b_c = Eigen::Matrix3d::Identity();  // the last estimate's extrinsics
  Eigen::Vector3d p_b_c = Eigen::Vector3d::Zero();
};

// adjust: changes to the YAML's estimator options.
RunResult run(const std::string& name, bool estimate_td, bool use_initializer = false,
              const std::function<void(EstimatorOptions*)>& adjust = {}, const std::string& yaml_override = "") {
  const std::string dir = std::string(TD_VIO_SIM_DATA) + "/" + name;
  const std::string yaml = yaml_override.empty() ? dir + "/vins_config.yaml" : yaml_override;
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
  if (adjust) adjust(&o);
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
  if (!outs.empty()) r.R_b_c = outs.back().R_b_c, r.p_b_c = outs.back().p_b_c;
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

// Measured (deterministic): ATE 0.005, 0.005 and 0.007 m (without landmark
// copies 0.007, 0.007 and 0.007), td RMS 0.3-0.5 ms; bounds at about 3x and
// 4x for compiler and platform differences.
constexpr double kMaxAte = 0.02, kMaxTdRms = 0.002;
constexpr double kMaxAteEndedTracks = 0.0065;
// Landmark copies (from 5 s after the start): ATE 0.0055 m with, 0.0071 m
// without (td RMS 0.26 / 0.49 ms); without them either bound fails.
constexpr double kMaxAteLandmarkCopies = 0.0065, kLandmarkCopiesAteRatio = 0.9;
// Rolling shutter (ci_v1_03_rs30_td60, fast V1_03 segment): ATE 0.016 m, td
// RMS 0.9 ms (0.017 m, 1.2 ms without landmark copies; simulator seeds 1 and
// 2 without them: 0.027 / 0.020 m, 1.8 / 1.1 ms). Without the row
// correction: 0.049 / 0.053 / 0.051 m and 9.0 / 2.5 / 3.3 ms.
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
  const RunResult on =
      run("ci_v1_01_gs_tdp060", true, false, [](EstimatorOptions* o) { o->marginalize_ended_tracks = true; });
  EXPECT_GT(on.estimated, 100);
  EXPECT_EQ(on.resets, 0);
  EXPECT_LT(on.ate, kMaxAteEndedTracks);
  EXPECT_LT(on.td_rms_after_10s, kMaxTdRms);
}

// marginalize_landmark_copies (the default): the leaving keyframe's views of
// the landmarks the window keeps go into the prior instead of being dropped.
TEST(Pipeline, SimulatedFlightWithLandmarkCopiesMarginalised) {
  const RunResult on = run("ci_v1_01_gs_tdp060", true);
  const RunResult off =
      run("ci_v1_01_gs_tdp060", true, false, [](EstimatorOptions* o) { o->marginalize_landmark_copies = false; });
  std::printf("  ATE with landmark copies marginalised %.4f m, without %.4f m; td RMS %.2f / %.2f ms\n", on.ate,
              off.ate, 1e3 * on.td_rms_after_10s, 1e3 * off.td_rms_after_10s);
  EXPECT_EQ(on.resets, 0);
  EXPECT_LT(on.ate, kMaxAteLandmarkCopies);
  EXPECT_LT(on.ate, kLandmarkCopiesAteRatio * off.ate);
  EXPECT_LT(on.td_rms_after_10s, kMaxTdRms);
  // The copies' views are counted twice, yet they must not tell the prior
  // where the world is or how it is turned about gravity.
  expectNoInventedGaugeInformation(on);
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

namespace {

const char kExtrinsicFlight[] = "ci_v1_01_gs_tdp060";

// The flight's YAML with estimate_extrinsic `mode`, the rotation turned by
// rot_deg and the translation moved by trans_m (each about / along a fixed
// oblique axis), or the rotation left out (estimate_extrinsic 2).
std::string perturbedExtrinsicYaml(int mode, double rot_deg, double trans_m, bool drop_rotation,
                                   const std::string& out_name) {
  const std::string dir = std::string(TD_VIO_SIM_DATA) + "/" + kExtrinsicFlight;
  std::ifstream in(dir + "/vins_config.yaml");
  std::stringstream ss;
  ss << in.rdbuf();
  std::string text = ss.str();
  cv::FileStorage fs(dir + "/vins_config.yaml", cv::FileStorage::READ);
  cv::Mat R, t;
  fs["extrinsicRotation"] >> R;
  fs["extrinsicTranslation"] >> t;
  Eigen::Matrix3d R_b_c;
  Eigen::Vector3d p_b_c;
  for (int i = 0; i < 3; ++i) {
    p_b_c[i] = t.at<double>(i);
    for (int j = 0; j < 3; ++j) R_b_c(i, j) = R.at<double>(i, j);
  }
  R_b_c = R_b_c * Eigen::AngleAxisd(rot_deg * M_PI / 180.0, Vector3d(1, 2, -1).normalized()).toRotationMatrix();
  p_b_c += trans_m * Vector3d(1, -1, 1).normalized();
  auto matrix = [](const std::string& key, const double* v, int rows, int cols) {
    std::ostringstream m;
    m.precision(12);
    m << key << ": !!opencv-matrix\n   rows: " << rows << "\n   cols: " << cols << "\n   dt: d\n   data: [";
    for (int i = 0; i < rows * cols; ++i) m << (i ? ", " : "") << v[i];
    m << "]";
    return m.str();
  };
  const Eigen::Matrix<double, 3, 3, Eigen::RowMajor> R_rows = R_b_c;
  const std::regex block_R("extrinsicRotation: !!opencv-matrix[^\\]]*\\]");
  const std::regex block_t("extrinsicTranslation: !!opencv-matrix[^\\]]*\\]");
  text = std::regex_replace(text, block_R, drop_rotation ? "" : matrix("extrinsicRotation", R_rows.data(), 3, 3));
  text = std::regex_replace(text, block_t, matrix("extrinsicTranslation", p_b_c.data(), 3, 1));
  text = std::regex_replace(text, std::regex("estimate_extrinsic: \\d"), "estimate_extrinsic: " + std::to_string(mode));
  const std::string path = ::testing::TempDir() + out_name + ".yaml";
  std::ofstream(path) << text;
  return path;
}

Eigen::Matrix3d trueRotation() {
  cv::FileStorage fs(std::string(TD_VIO_SIM_DATA) + "/" + kExtrinsicFlight + "/vins_config.yaml", cv::FileStorage::READ);
  cv::Mat R;
  fs["extrinsicRotation"] >> R;
  Eigen::Matrix3d m;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) m(i, j) = R.at<double>(i, j);
  return m;
}

Vector3d trueTranslation() {
  cv::FileStorage fs(std::string(TD_VIO_SIM_DATA) + "/" + kExtrinsicFlight + "/vins_config.yaml", cv::FileStorage::READ);
  cv::Mat t;
  fs["extrinsicTranslation"] >> t;
  return Vector3d(t.at<double>(0), t.at<double>(1), t.at<double>(2));
}

double rotationErrorDeg(const Eigen::Matrix3d& a, const Eigen::Matrix3d& b) {
  return Eigen::AngleAxisd(a.transpose() * b).angle() * 180.0 / M_PI;
}

}  // namespace

// estimate_extrinsic 1 from a guess 5 deg and 3 cm off, and 2 with no
// rotation at all (calibrated from the first windows' rotations against the
// gyroscope) and the translation 3 cm off: the whole chain from the
// initialiser on, against the same run with the exact extrinsics held fixed.
// Measured: rotation 0.03 / 0.02 deg off, translation 1.7 / 1.2 mm, ATE
// 0.0101 / 0.0097 m against 0.0069 m (1.46x / 1.41x: both start at take-off,
// 161 / 130 frames estimated, where the exact run starts from rest, 205).
// Without landmark copies: 0.07 / 0.05 deg, 3.7 / 2.6 mm, 0.0106 / 0.0096 m
// against 0.0071 m.
// Starting from rest with the 5 deg guess instead gave 0.84 deg and 3.1x.
TEST(Pipeline, ExtrinsicsRefinedAndCalibratedOnline) {
  const RunResult exact = run(kExtrinsicFlight, true, true);
  const Eigen::Matrix3d R_true = trueRotation();
  const Vector3d p_true = trueTranslation();
  for (int mode : {1, 2}) {
    const std::string yaml = perturbedExtrinsicYaml(mode, mode == 1 ? 5.0 : 0.0, 0.03, mode == 2,
                                                    "extrinsic_mode" + std::to_string(mode));
    const RunResult r = run(kExtrinsicFlight, true, true, {}, yaml);
    const double rot_err = rotationErrorDeg(r.R_b_c, R_true), trans_err = (r.p_b_c - p_true).norm();
    std::printf("  estimate_extrinsic %d: rotation error %.2f deg, translation error %.1f mm, ATE %.4f m "
                "(exact extrinsics %.4f m)\n",
                mode, rot_err, 1e3 * trans_err, r.ate, exact.ate);
    EXPECT_GT(r.estimated, 115) << "mode " << mode;
    EXPECT_EQ(r.resets, 0) << "mode " << mode;
    EXPECT_LT(rot_err, 0.5) << "mode " << mode;
    EXPECT_LT(trans_err, 0.01) << "mode " << mode;
    EXPECT_LT(r.ate, 1.8 * exact.ate) << "mode " << mode;
  }
}
