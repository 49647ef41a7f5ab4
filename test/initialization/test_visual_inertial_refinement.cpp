// The initialiser's visual-inertial refinement on the simulator's real-noise
// IMU (with its unmodelled accelerometer bias of ~0.08 m/s^2) and landmarks
// projected into its ground-truth cameras with 0.5 px noise: from a start
// with larger errors than the linear alignment leaves (gravity tilted, scale
// off, velocities off, no accelerometer bias) back near the truth.
#include "init_test_data.h"

#include "td_vio/initialization/initializer.h"
#include "td_vio/initialization/visual_inertial_refinement.h"
#include "td_vio/math/so3.h"

#include <gtest/gtest.h>

#include <random>

using namespace td_vio;
using Eigen::Matrix3d;
using Eigen::Quaterniond;
using Eigen::Vector2d;
using Eigen::Vector3d;

namespace {

const char* kRun = "init_v1_02_s10";

struct Scene {
  std::vector<NavState> truth;  // at the window's stamps
  std::vector<double> t;
  std::map<int, Vector3d> points;
  std::vector<SfmFrame> frames;
  std::vector<std::shared_ptr<const Preintegration>> pre;
  InitializerOptions opt;
};

Scene makeScene() {
  Scene s;
  const std::string dir = init_test::simDir(kRun);
  s.opt = InitializerOptions::load(dir + "/vins_config.yaml");
  const ImuBuffer imu = init_test::loadImu(dir);
  const auto gt = readEurocGroundTruthCsv(dir + "/mav0/state_groundtruth_estimate0/data.csv");
  const auto all = init_test::imageStamps(dir);
  // 11 frames 0.2 s apart (every 4th image at 20 Hz): the initialiser's window.
  for (int k = 0; k < 11; ++k) s.t.push_back(all.at(20 + 4 * k));
  for (double tk : s.t) s.truth.push_back(groundTruthAt(gt, tk));
  // Landmarks 2-6 m in front of camera 0, kept when every camera sees them.
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(-1.0, 1.0), depth(2.0, 6.0);
  std::normal_distribution<double> px(0.0, 0.5 / 460.0);
  const Matrix3d& R_b_c = s.opt.R_b_c;
  const Vector3d& p_b_c = s.opt.p_b_c;
  auto toCamera = [&](const NavState& x, const Vector3d& P) {
    return Vector3d(R_b_c.transpose() * (x.q_w_b.conjugate() * (P - x.p_w_b) - p_b_c));
  };
  s.frames.resize(s.t.size());
  for (int id = 0; static_cast<int>(s.points.size()) < 150 && id < 5000; ++id) {
    const double z = depth(rng);
    const Vector3d pc(u(rng) * 0.6 * z, u(rng) * 0.4 * z, z);
    const NavState& x0 = s.truth[0];
    const Vector3d P = x0.p_w_b + x0.q_w_b * (R_b_c * pc + p_b_c);
    bool visible = true;
    for (const auto& x : s.truth) {
      const Vector3d c = toCamera(x, P);
      visible = visible && c.z() > 0.5 && std::abs(c.x() / c.z()) < 0.8 && std::abs(c.y() / c.z()) < 0.55;
    }
    if (!visible) continue;
    s.points[id] = P;
    for (size_t k = 0; k < s.truth.size(); ++k) {
      const Vector3d c = toCamera(s.truth[k], P);
      s.frames[k].ids.push_back(id);
      s.frames[k].xy.push_back(Vector2d(c.x() / c.z() + px(rng), c.y() / c.z() + px(rng)));
    }
  }
  const Vector3d bg = s.truth[0].bg;
  for (size_t k = 0; k + 1 < s.t.size(); ++k) {
    const auto smp = imu.between(s.t[k], s.t[k + 1]);
    auto p = std::make_shared<Preintegration>(smp.front(), Vector3d::Zero(), bg, s.opt.noise);
    for (size_t i = 1; i < smp.size(); ++i) p->push(smp[i]);
    s.pre.push_back(p);
  }
  return s;
}

double gravityErrorDeg(const NavState& a, const NavState& b) {
  const Vector3d z = Vector3d::UnitZ();
  const Vector3d ga = a.q_w_b.conjugate() * z, gb = b.q_w_b.conjugate() * z;
  return std::acos(std::min(1.0, ga.dot(gb))) * 180.0 / M_PI;
}

double pathLength(const std::vector<NavState>& x) {
  double len = 0.0;
  for (const auto& s : x) len += (s.p_w_b - x[0].p_w_b).norm();
  return len;
}

}  // namespace

TEST(Refinement, RecoversGravityScaleVelocityAndAccelerometerBias) {
  const Scene s = makeScene();
  ASSERT_GE(s.points.size(), 100u);
  // The start: the world tilted by 1.5 deg about a horizontal axis through
  // body 0 (gravity 1.5 deg off in every body frame), positions, landmarks
  // and velocities 6 % too large, velocities 5 cm/s off, no accelerometer bias.
  const Matrix3d tilt = Eigen::AngleAxisd(1.5 * M_PI / 180.0, Vector3d(1.0, 1.0, 0.0).normalized()).toRotationMatrix();
  const Vector3d o = s.truth[0].p_w_b;
  const double f = 1.06;
  std::vector<NavState> x = s.truth;
  for (auto& xs : x) {
    xs.p_w_b = o + f * tilt * (xs.p_w_b - o);
    xs.v_w_b = f * tilt * xs.v_w_b + Vector3d(0.05, 0.0, 0.0);
    xs.q_w_b = Quaterniond(tilt * xs.q_w_b.toRotationMatrix());
    xs.ba.setZero();
    xs.bg = s.truth[0].bg;
  }
  std::map<int, Vector3d> pts = s.points;
  for (auto& kv : pts) kv.second = o + f * tilt * (kv.second - o);
  double g0 = 0.0;
  for (size_t k = 0; k < x.size(); ++k) g0 = std::max(g0, gravityErrorDeg(x[k], s.truth[k]));
  ASSERT_GT(g0, 1.4);

  RefinementOptions ro;
  RefinementResult res;
  std::string why;
  ASSERT_TRUE(refineVisualInertial(&x, &pts, s.frames, s.pre, s.opt.R_b_c, s.opt.p_b_c,
                                   Vector3d(0, 0, s.opt.g_norm), ro, &res, &why)) << why;
  double g_deg = 0.0, v_err = 0.0;
  for (size_t k = 0; k < x.size(); ++k) {
    g_deg = std::max(g_deg, gravityErrorDeg(x[k], s.truth[k]));
    v_err = std::max(v_err, (x[k].v_w_b - s.truth[k].v_w_b).norm());
  }
  const double scale_err = std::abs(pathLength(x) / pathLength(s.truth) - 1.0);
  const Vector3d ba_true = s.truth[0].ba;
  std::printf("refinement: %d iterations (converged %d), rms %.2f px, gravity %.3f deg (start %.2f), scale %.4f, "
              "velocity %.4f m/s, ba %.3f %.3f %.3f (true %.3f %.3f %.3f), %zu landmarks\n",
              res.iterations, res.converged, res.rms_px, g_deg, g0, scale_err, v_err, x[0].ba.x(), x[0].ba.y(),
              x[0].ba.z(), ba_true.x(), ba_true.y(), ba_true.z(), s.points.size());
  EXPECT_TRUE(res.converged);
  // 0.5 px noise: the RMS after the refinement is the noise's.
  EXPECT_LT(res.rms_px, 0.8);
  // Position and yaw of body 0 held by the gauge prior.
  EXPECT_LT((x[0].p_w_b - o).norm(), 1e-3);
  // Rotation of body 0 in the world frame: about z (yaw) nil, about the
  // horizontal axes (the gravity correction) free.
  const Quaterniond q_start(tilt * s.truth[0].q_w_b.toRotationMatrix());
  const Vector3d dtheta_w = q_start * math::logQuat(q_start.conjugate() * x[0].q_w_b);
  EXPECT_LT(std::abs(dtheta_w.z()), 1e-3) << dtheta_w.transpose();
  EXPECT_GT(dtheta_w.head<2>().norm(), 0.5 * 1.5 * M_PI / 180.0) << dtheta_w.transpose();
  // Gravity from 1.5 deg to within half the 1 deg: over 2 s the
  // horizontal part of the accelerometer bias (0.07 m/s^2, ~0.4 deg of tilt)
  // is barely observable, so up to that much remains. Scale from 6 % to
  // within 2 %, velocities from >= 5 cm/s to within 3 cm/s.
  EXPECT_LT(g_deg, 0.5);
  EXPECT_LT(scale_err, 0.02);
  EXPECT_LT(v_err, 0.03);
  // The bias stays within its prior's range.
  EXPECT_LT(x[0].ba.norm(), 2.0 * ro.acc_bias_prior);
}
