// Vision-only SfM: exact synthetic observations, noisy ones with outliers, and
// the simulator's images through the real FeatureTracker against ground truth.
#include "init_test_data.h"

#include "td_vio/initialization/sfm.h"
#include "td_vio/math/so3.h"

#include <gtest/gtest.h>

#include <random>

using namespace td_vio;
using Eigen::Matrix3d;
using Eigen::Quaterniond;
using Eigen::Vector2d;
using Eigen::Vector3d;

namespace {

struct Truth {
  std::vector<Quaterniond> q_w_c;
  std::vector<Vector3d> p_w_c;
  std::vector<Vector3d> points;
};

// A camera moving sideways and forward past a box of points, turning slowly
// (`travel` scales the path: 0 turns in place).
std::vector<SfmFrame> syntheticFrames(int K, double px_noise, double outlier_rate, Truth* truth,
                                      std::mt19937* rng, double travel = 1.0) {
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::normal_distribution<double> n(0.0, px_noise / 460.0);
  for (int i = 0; i < 150; ++i) truth->points.emplace_back(3.0 * u(*rng), 2.0 * u(*rng), 6.0 + 3.0 * u(*rng));
  std::vector<SfmFrame> frames(K);
  for (int k = 0; k < K; ++k) {
    const double s = k / double(K - 1);
    truth->q_w_c.push_back(Quaterniond(Eigen::AngleAxisd(0.25 * s, Vector3d(0.1, 1.0, 0.2).normalized())));
    truth->p_w_c.push_back(travel * Vector3d(1.2 * s, 0.2 * std::sin(3 * s), 0.3 * s));
    for (size_t i = 0; i < truth->points.size(); ++i) {
      const Vector3d pc = truth->q_w_c[k].conjugate() * (truth->points[i] - truth->p_w_c[k]);
      if (pc.z() < 0.5) continue;
      Vector2d xy = pc.head<2>() / pc.z() + Vector2d(n(*rng), n(*rng));
      if (rng && std::abs(u(*rng)) < outlier_rate) xy += Vector2d(u(*rng), u(*rng)) * 0.05;
      frames[k].ids.push_back(static_cast<int>(i));
      frames[k].xy.push_back(xy);
    }
  }
  return frames;
}

// Largest errors of the result against truth after the similarity that maps
// camera 0 and the unit baseline of the reconstruction onto the truth.
void poseErrors(const SfmResult& r, const Truth& t, double* rot_deg, double* pos_rel) {
  const int K = static_cast<int>(r.q_c0_c.size());
  const Quaterniond q_w_c0 = t.q_w_c[0];
  const double scale = (t.p_w_c[K - 1] - t.p_w_c[0]).norm();
  *rot_deg = 0.0;
  *pos_rel = 0.0;
  for (int k = 0; k < K; ++k) {
    const Quaterniond q_true = q_w_c0.conjugate() * t.q_w_c[k];
    *rot_deg = std::max(*rot_deg, math::logQuat(q_true.conjugate() * r.q_c0_c[k]).norm() * 180 / M_PI);
    const Vector3d p_true = q_w_c0.conjugate() * (t.p_w_c[k] - t.p_w_c[0]) / scale;
    *pos_rel = std::max(*pos_rel, (p_true - r.p_c0_c[k]).norm());
  }
}

}  // namespace

TEST(Sfm, ExactObservationsGiveTheExactReconstruction) {
  std::mt19937 rng(1);
  Truth truth;
  const auto frames = syntheticFrames(11, 0.0, 0.0, &truth, &rng);
  SfmResult r;
  std::string why;
  ASSERT_TRUE(solveSfm(frames, SfmOptions(), &r, &why)) << why;
  double rot, pos;
  poseErrors(r, truth, &rot, &pos);
  // Noise-free: only the solver tolerances remain.
  EXPECT_LT(rot, 1e-4);
  EXPECT_LT(pos, 1e-5);
  EXPECT_LT(r.rms_px, 1e-3);
  EXPECT_GT(r.points.size(), 100u);
}

TEST(Sfm, NoisyObservationsWithOutliers) {
  std::mt19937 rng(2);
  Truth truth;
  const auto frames = syntheticFrames(11, 0.5, 0.03, &truth, &rng);
  SfmResult r;
  std::string why;
  ASSERT_TRUE(solveSfm(frames, SfmOptions(), &r, &why)) << why;
  double rot, pos;
  poseErrors(r, truth, &rot, &pos);
  // 0.5 px noise on ~150 points at 6 m depth: positions within 2-3 % of the
  // 1.2 m baseline; through the rotation-translation ambiguity of a 50 deg
  // view that is 0.03 * 1.2 / 6 rad = 0.3 deg of rotation at most.
  EXPECT_LT(rot, 0.3);
  EXPECT_LT(pos, 0.03);
  EXPECT_LT(r.rms_px, 1.0);
}

TEST(Sfm, RefusesWithoutParallax) {
  std::mt19937 rng(3);
  Truth truth;
  auto frames = syntheticFrames(11, 0.3, 0.0, &truth, &rng);
  for (auto& f : frames) f = frames[0];  // standing still
  SfmResult r;
  std::string why;
  EXPECT_FALSE(solveSfm(frames, SfmOptions(), &r, &why));
  EXPECT_NE(why.find("parallax"), std::string::npos) << why;
}

TEST(Sfm, SaysWhenTheParallaxComesFromTurning) {
  // Turning 14 deg in place: about 100 px of parallax, but no baseline. The
  // reason must say that the pose failed, not that the parallax is missing.
  std::mt19937 rng(4);
  Truth truth;
  const auto frames = syntheticFrames(11, 0.3, 0.0, &truth, &rng, 0.0);
  double parallax;
  int common;
  pairParallax(frames.front(), frames.back(), 460.0, &parallax, &common);
  ASSERT_GT(parallax, 60.0);
  SfmResult r;
  std::string why;
  EXPECT_FALSE(solveSfm(frames, SfmOptions(), &r, &why));
  EXPECT_NE(why.find("no relative pose"), std::string::npos) << why;
  EXPECT_NE(why.find("turned more than it moved"), std::string::npos) << why;
}

// Simulated images through the real tracker: SfM against the ground truth.
TEST(Sfm, SimulatedImagesThroughTheTrackerMatchGroundTruth) {
  const InitRecording rec = loadSimulatorRun(init_test::simDir("init_v1_02_s10"));
  const InitializerOptions opt = InitializerOptions::load(rec.config);
  ASSERT_GE(rec.frames.size(), 40u);
  for (size_t first : {0u, 15u, 29u}) {
    std::vector<SfmFrame> frames;
    Truth truth;
    for (size_t k = first; k < first + 11; ++k) {
      SfmFrame f;
      f.ids = rec.frames[k].ids;
      f.xy = rec.frames[k].xy;
      frames.push_back(f);
      const NavState x = groundTruthAt(rec.gt, rec.frames[k].stamp);
      truth.q_w_c.push_back(x.q_w_b * Quaterniond(opt.R_b_c));
      truth.p_w_c.push_back(x.p_w_b + x.q_w_b * opt.p_b_c);
    }
    SfmResult r;
    std::string why;
    ASSERT_TRUE(solveSfm(frames, SfmOptions(), &r, &why)) << why;
    double rot, pos;
    poseErrors(r, truth, &rot, &pos);
    std::printf("frames %zu..%zu: rotation error %.3f deg, position error %.4f of the baseline, RMS %.2f px, %zu points\n",
                first, first + 10, rot, pos, r.rms_px, r.points.size());
    // Tracker noise ~0.3 px on a 1 s window in a room: rotations within
    // 0.3 deg, positions within 3 % of the window's baseline.
    EXPECT_LT(rot, 0.3);
    EXPECT_LT(pos, 0.03);
  }
}
