// Gyroscope bias and the weighted visual-inertial alignment, on the simulator's
// real-noise IMU: exact (noise-free) synthetic visual poses built from the
// preintegrated deltas, noisy ones, and ground-truth camera poses.
#include "init_test_data.h"

#include "td_vio/initialization/visual_inertial_alignment.h"
#include "td_vio/math/so3.h"

#include <gtest/gtest.h>

#include <random>

using namespace td_vio;
using Eigen::Matrix3d;
using Eigen::Quaterniond;
using Eigen::Vector3d;

namespace {

const char* kRun = "init_v1_02_s10";

std::vector<Preintegration> preintegrate(const ImuBuffer& imu, const std::vector<double>& t,
                                         const Vector3d& bg, const ImuNoise& noise = ImuNoise()) {
  std::vector<Preintegration> pre;
  for (size_t k = 0; k + 1 < t.size(); ++k) {
    const auto s = imu.between(t[k], t[k + 1]);
    Preintegration p(s.front(), Vector3d::Zero(), bg, noise);
    for (size_t i = 1; i < s.size(); ++i) p.push(s[i]);
    pre.push_back(std::move(p));
  }
  return pre;
}

// Window stamps: K frames every `step` images from image `first`.
std::vector<double> windowStamps(const std::string& dir, int first, int K, int step) {
  const auto all = init_test::imageStamps(dir);
  std::vector<double> t;
  for (int k = 0; k < K; ++k) t.push_back(all.at(first + k * step));
  return t;
}

// Body states in the camera-0 frame that satisfy eq. (8) exactly for the given
// deltas (with optional extra noise on them), then the up-to-scale frames.
struct Synthetic {
  std::vector<AlignmentFrame> frames;
  std::vector<Vector3d> v_b;
  Vector3d g_c0;
  double scale;
};
Synthetic synthesise(const std::vector<Preintegration>& pre, const Vector3d& p_b_c, double scale,
                     std::mt19937* rng = nullptr, double noise_scale = 0.0) {
  const int K = static_cast<int>(pre.size()) + 1;
  Synthetic s;
  s.scale = scale;
  s.g_c0 = Vector3d(1.0, -2.0, 9.5).normalized() * 9.81;
  Matrix3d R = Eigen::AngleAxisd(0.3, Vector3d(0.2, 1.0, 0.1).normalized()).toRotationMatrix();
  Vector3d p = Vector3d(0.1, 0.2, -0.3), v = Vector3d(0.4, -0.2, 0.1);  // body, in c0
  std::normal_distribution<double> n01;
  for (int k = 0; k < K; ++k) {
    AlignmentFrame f;
    f.R_c0_b = R;
    f.p_c0_c = (p + R * p_b_c) / scale;
    s.frames.push_back(f);
    s.v_b.push_back(R.transpose() * v);
    if (k + 1 == K) break;
    const ImuDelta& d = pre[k].delta();
    Eigen::Matrix<double, 6, 1> e = Eigen::Matrix<double, 6, 1>::Zero();
    if (rng) {
      // Noise drawn from the pair's [alpha, beta] covariance.
      Eigen::Matrix<double, 6, 6> S;
      const int idx[6] = {kP, kP + 1, kP + 2, kV, kV + 1, kV + 2};
      for (int i = 0; i < 6; ++i)
        for (int j = 0; j < 6; ++j) S(i, j) = pre[k].covariance()(idx[i], idx[j]);
      const Eigen::Matrix<double, 6, 6> L = S.llt().matrixL();
      Eigen::Matrix<double, 6, 1> z;
      for (int i = 0; i < 6; ++i) z(i) = n01(*rng);
      e = noise_scale * L * z;
    }
    const double dt = d.dt;
    const Vector3d p1 = p + v * dt - 0.5 * s.g_c0 * dt * dt + R * (d.alpha + e.head<3>());
    const Vector3d v1 = v - s.g_c0 * dt + R * (d.beta + e.tail<3>());
    R = R * d.gamma.toRotationMatrix();
    p = p1;
    v = v1;
  }
  return s;
}

}  // namespace

// Visual rotations from the gyroscope at a known bias: the linear solve finds it.
TEST(GyroBias, RecoversTheBiasOfTheVisualRotations) {
  const std::string dir = init_test::simDir(kRun);
  const ImuBuffer imu = init_test::loadImu(dir);
  const auto t = windowStamps(dir, 20, 11, 2);
  const Vector3d bg_true(0.01, -0.02, 0.015);
  const auto pre_true = preintegrate(imu, t, bg_true);
  const Synthetic s = synthesise(pre_true, Vector3d::Zero(), 1.0);
  const auto pre0 = preintegrate(imu, t, Vector3d::Zero());
  const Vector3d bg = solveGyroBias(s.frames, pre0);
  // First order in a 0.02 rad/s change over 0.1 s intervals: second-order terms ~1e-5 rad/s.
  EXPECT_LT((bg - bg_true).norm(), 1e-4) << bg.transpose();
}

// Exact poses: both the weighted and the plain solve recover everything.
TEST(Alignment, NoiseFreeSyntheticPosesAreRecoveredExactly) {
  const std::string dir = init_test::simDir(kRun);
  const ImuBuffer imu = init_test::loadImu(dir);
  const auto t = windowStamps(dir, 20, 11, 2);
  const auto pre = preintegrate(imu, t, Vector3d::Zero());
  const Vector3d p_b_c(-0.02, -0.06, 0.01);
  const Synthetic s = synthesise(pre, p_b_c, 2.7);
  for (bool weighted : {true, false}) {
    AlignmentOptions o;
    o.covariance_weighting = weighted;
    AlignmentResult r;
    std::string why;
    ASSERT_TRUE(alignVisualInertial(s.frames, pre, p_b_c, o, &r, &why)) << why;
    // Consistent data: only the linear solve's rounding and the tangent-plane
    // linearisation (converged in 4 iterations) remain.
    EXPECT_NEAR(r.scale, 2.7, 2.7 * 1e-6) << weighted;
    EXPECT_LT((r.g_c0 - s.g_c0).norm(), 1e-6) << weighted;
    for (size_t k = 0; k < s.v_b.size(); ++k) EXPECT_LT((r.v_b[k] - s.v_b[k]).norm(), 1e-6) << weighted << " " << k;
  }
}

// Noise drawn from the preintegration covariance, on uneven intervals (some
// frames 50 ms apart, some 400 ms, as the keyframe selection makes them): the
// paper's weighted least squares (the best linear unbiased estimate for that
// noise) gives a smaller scale and gravity error than the plain L2 of VINS-Mono.
TEST(Alignment, CovarianceWeightingBeatsPlainL2OnUnevenIntervals) {
  const std::string dir = init_test::simDir(kRun);
  const ImuBuffer imu = init_test::loadImu(dir);
  const auto all = init_test::imageStamps(dir);
  std::vector<double> t;
  const int steps[10] = {1, 8, 1, 1, 8, 1, 1, 8, 1, 8};
  int idx = 10;
  t.push_back(all[idx]);
  for (int s : steps) t.push_back(all[idx += s]);
  const auto pre = preintegrate(imu, t, Vector3d::Zero());
  std::mt19937 rng(7);
  double err_w = 0.0, err_u = 0.0, gerr_w = 0.0, gerr_u = 0.0;
  const int trials = 400;
  for (int i = 0; i < trials; ++i) {
    const Synthetic s = synthesise(pre, Vector3d::Zero(), 1.0, &rng, 10.0);
    for (bool weighted : {true, false}) {
      AlignmentOptions o;
      o.covariance_weighting = weighted;
      o.model_visual_noise = false;  // the noise is the IMU's alone here
      o.estimate_acc_bias = false;   // the paper's unknowns only
      o.max_g_norm_error = 1e9;
      AlignmentResult r;
      std::string why;
      ASSERT_TRUE(alignVisualInertial(s.frames, pre, Vector3d::Zero(), o, &r, &why)) << why;
      const double e = std::pow(r.scale - 1.0, 2);
      const double ge = std::pow(std::acos(std::min(1.0, r.g_c0.normalized().dot(s.g_c0.normalized()))), 2);
      (weighted ? err_w : err_u) += e;
      (weighted ? gerr_w : gerr_u) += ge;
    }
  }
  // The weighting changes the relative weight of alpha and beta rows and of
  // short and long intervals: over 400 paired trials the weighted mean squared
  // errors are ~15 % lower (seeded, so deterministic; 8 % is the margin kept).
  EXPECT_LT(err_w, 0.92 * err_u) << "scale MSE weighted " << err_w / trials << " plain " << err_u / trials;
  EXPECT_LT(gerr_w, 0.92 * gerr_u) << "gravity MSE weighted " << gerr_w / trials << " plain " << gerr_u / trials;
}

// Ground-truth camera poses of the simulator with its real-noise IMU (and its
// small, unmodelled accelerometer bias of ~0.08 m/s^2).
TEST(Alignment, GroundTruthCameraPosesGiveMetricScaleAndGravity) {
  const std::string dir = init_test::simDir(kRun);
  const ImuBuffer imu = init_test::loadImu(dir);
  const auto gt = readEurocGroundTruthCsv(dir + "/mav0/state_groundtruth_estimate0/data.csv");
  const auto t = windowStamps(dir, 20, 11, 2);
  const Matrix3d R_b_c = Eigen::AngleAxisd(M_PI / 2, Vector3d::UnitZ()).toRotationMatrix();
  const Vector3d p_b_c(-0.02, -0.06, 0.01);
  const NavState x0 = groundTruthAt(gt, t[0]);
  const Matrix3d R_w_c0 = x0.q_w_b.toRotationMatrix() * R_b_c;
  const Vector3d p_w_c0 = x0.p_w_b + x0.q_w_b * p_b_c;
  const double true_scale = 3.0;
  std::vector<AlignmentFrame> frames;
  for (double tk : t) {
    const NavState x = groundTruthAt(gt, tk);
    AlignmentFrame f;
    f.R_c0_b = R_w_c0.transpose() * x.q_w_b.toRotationMatrix();
    f.p_c0_c = R_w_c0.transpose() * (x.p_w_b + x.q_w_b * p_b_c - p_w_c0) / true_scale;
    frames.push_back(f);
  }
  auto pre = preintegrate(imu, t, Vector3d::Zero());
  const Vector3d bg = solveGyroBias(frames, pre);
  EXPECT_LT((bg - x0.bg).norm(), 2e-3) << bg.transpose() << " vs " << x0.bg.transpose();
  for (auto& p : pre) p.repropagate(Vector3d::Zero(), bg);
  for (bool weighted : {true, false}) {
    AlignmentOptions o;
    o.covariance_weighting = weighted;
    AlignmentResult r;
    std::string why;
    ASSERT_TRUE(alignVisualInertial(frames, pre, p_b_c, o, &r, &why)) << why;
    const Vector3d g_true = R_w_c0.transpose() * Vector3d(0, 0, 9.81);
    const double g_deg = std::acos(std::min(1.0, r.g_c0.normalized().dot(g_true.normalized()))) * 180 / M_PI;
    double v_err = 0.0;
    for (size_t k = 0; k < t.size(); ++k) {
      const NavState x = groundTruthAt(gt, t[k]);
      v_err = std::max(v_err, (r.v_b[k] - x.q_w_b.conjugate() * x.v_w_b).norm());
    }
    std::printf("weighted %d: scale %.4f (true %.1f) gravity %.3f deg, velocity %.4f m/s\n", weighted,
                r.scale, true_scale, g_deg, v_err);
    // The unmodelled accelerometer bias (0.08 m/s^2) tilts gravity by up to
    // ~0.5 deg and moves velocities by a few cm/s over the 1 s window; the
    // weighted solve keeps the scale within 2 %, the plain one within the
    // issue's 5 %.
    EXPECT_NEAR(r.scale, true_scale, (weighted ? 0.02 : 0.05) * true_scale);
    EXPECT_LT(g_deg, 0.6);
    EXPECT_LT(v_err, weighted ? 0.05 : 0.1);
  }
}
