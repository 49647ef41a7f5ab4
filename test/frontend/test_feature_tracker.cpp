// The feature tracker on real EuRoC frames, on simulated frames checked
// against ground truth, and on bad input.
#include "td_vio/config/yaml_reader.h"
#include "td_vio/frontend/feature_tracker.h"
#include "td_vio/io/euroc_csv.h"
#include "td_vio/math/so3.h"

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>

#include <algorithm>
#include <fstream>
#include <map>
#include <set>
#include <sstream>

using namespace td_vio;
using Eigen::Matrix3d;
using Eigen::Quaterniond;
using Eigen::Vector2d;
using Eigen::Vector3d;

namespace {

const std::string kEurocConfig = TD_VIO_SOURCE_DIR "/config/euroc/euroc_config.yaml";
const std::string kEurocMicro = TD_VIO_SOURCE_DIR "/../shared/data/euroc_v101_micro/mav0/cam0/data.csv";

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.empty() ? NAN : v[v.size() / 2];
}

}  // namespace

// The MAV stands still in all 95 frames: good features survive the whole clip.
TEST(FeatureTracker, RealEurocStaticFramesKeepTheirTracks) {
  if (!std::ifstream(kEurocMicro)) GTEST_FAIL() << "shared EuRoC data not found at " << kEurocMicro;
  FeatureTracker tracker(TrackerOptions::load(kEurocConfig), loadCamera(kEurocConfig));
  const auto images = readEurocImageCsv(kEurocMicro);
  ASSERT_EQ(images.size(), 95u);
  std::set<int> first_ids;
  std::map<int, int> seen;
  std::map<int, Vector2d> first_uv;
  TrackedFrame last;
  for (size_t i = 0; i < images.size(); ++i) {
    const cv::Mat img = cv::imread(images[i].path, cv::IMREAD_UNCHANGED);
    ASSERT_FALSE(img.empty()) << images[i].path;
    last = tracker.track(img, images[i].stamp_ns * 1e-9);
    if (i == 0)
      for (size_t k = 0; k < last.size(); ++k) {
        first_ids.insert(last.ids[k]);
        first_uv[last.ids[k]] = last.uv[k];
      }
    for (int id : last.ids) ++seen[id];
  }
  EXPECT_EQ(first_ids.size(), 150u);
  int survived = 0;
  std::vector<Vector2d> shift;
  for (size_t k = 0; k < last.size(); ++k)
    if (first_ids.count(last.ids[k])) {
      ++survived;
      EXPECT_EQ(last.track_len[k], 95);
      shift.push_back(last.uv[k] - first_uv[last.ids[k]]);
    }
  EXPECT_GE(survived, 120) << "of " << first_ids.size();
  // The standing MAV turns by ~0.2 deg over the clip (ground truth), which
  // moves the whole image by ~2 px; tracks must move together, not wander.
  std::vector<double> sx, sy, spread;
  for (const auto& d : shift) sx.push_back(d.x()), sy.push_back(d.y());
  const Vector2d common(median(sx), median(sy));
  for (const auto& d : shift) spread.push_back((d - common).norm());
  std::printf("real EuRoC clip: %d of %zu features tracked through all 95 frames; common shift %.2f px, "
              "median deviation from it %.2f px\n", survived, first_ids.size(), common.norm(), median(spread));
  EXPECT_LT(median(spread), 0.5);
}

// Simulated V1_01-like flight, global shutter: tracks agree with the true
// relative pose. Sampson distance below 1 px for at least 98 % of tracks
// between consecutive published frames.
TEST(FeatureTracker, SimulatedFlightSatisfiesTrueEpipolarGeometry) {
  const std::string dir = TD_VIO_SIM_DATA "/ci_v1_01_gs_td0";
  const std::string yaml = dir + "/vins_config.yaml";
  if (!std::ifstream(yaml)) GTEST_FAIL() << "simulated data missing: " << dir;
  std::shared_ptr<const CameraModel> camera = loadCamera(yaml);
  FeatureTracker tracker(TrackerOptions::load(yaml), camera);
  const auto images = readEurocImageCsv(dir + "/mav0/cam0/data.csv");
  const auto gt = readTumTrajectory(dir + "/groundtruth.tum");
  // True capture time of each frame (global shutter: all rows at once).
  std::map<long long, double> capture;
  for (const SimulatedFrameTime& ft : readSimulatorTdCsv(dir + "/td.csv")) capture[ft.stamp_ns] = ft.first_row_ns * 1e-9;
  const YamlReader y(yaml);
  cv::Mat R = y.matrix("extrinsicRotation", 3, 3), t = y.matrix("extrinsicTranslation", 3, 1);
  Matrix3d R_b_c;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) R_b_c(r, c) = R.at<double>(r, c);
  const Vector3d p_b_c(t.at<double>(0), t.at<double>(1), t.at<double>(2));
  const double focal = 458.654;

  struct View {
    Matrix3d R_w_c;
    Vector3d p_w_c;
    std::map<int, Vector2d> xy;
  };
  bool have_prev = false;
  View prev;
  int good = 0, total = 0;
  std::vector<double> counts, lengths;
  std::map<int, int> final_length;
  for (const ImageEntry& e : images) {
    const cv::Mat img = cv::imread(e.path, cv::IMREAD_UNCHANGED);
    ASSERT_FALSE(img.empty()) << e.path;
    const TrackedFrame f = tracker.track(img, e.stamp_ns * 1e-9);
    for (size_t k = 0; k < f.size(); ++k) final_length[f.ids[k]] = f.track_len[k];
    if (!f.publish) continue;
    ASSERT_TRUE(capture.count(e.stamp_ns));
    NavState x;
    ASSERT_TRUE(interpolateGroundTruth(gt, capture[e.stamp_ns], &x));
    View v;
    v.R_w_c = x.q_w_b.toRotationMatrix() * R_b_c;
    v.p_w_c = x.p_w_b + x.q_w_b * p_b_c;
    for (size_t k = 0; k < f.size(); ++k) v.xy[f.ids[k]] = f.xy[k];
    counts.push_back(f.size());
    if (have_prev && (v.p_w_c - prev.p_w_c).norm() > 0.02) {
      // E maps frame prev to frame cur: x_cur^T [t]x R x_prev = 0.
      const Matrix3d R_cur_prev = v.R_w_c.transpose() * prev.R_w_c;
      const Vector3d t_cur_prev = v.R_w_c.transpose() * (prev.p_w_c - v.p_w_c);
      const Matrix3d E = math::skew(t_cur_prev.normalized()) * R_cur_prev;
      for (const auto& [id, xy] : v.xy) {
        auto it = prev.xy.find(id);
        if (it == prev.xy.end()) continue;
        const Vector3d a(it->second.x(), it->second.y(), 1.0), b(xy.x(), xy.y(), 1.0);
        const Vector3d Ea = E * a, Etb = E.transpose() * b;
        const double num = b.dot(Ea);
        const double sampson = std::abs(num) / std::sqrt(Ea.head<2>().squaredNorm() + Etb.head<2>().squaredNorm());
        ++total;
        if (sampson * focal < 1.0) ++good;
      }
    }
    prev = v;
    have_prev = true;
  }
  for (const auto& [id, len] : final_length) lengths.push_back(len);
  ASSERT_GT(total, 5000);
  const double inlier_rate = static_cast<double>(good) / total;
  std::printf("simulated flight: %d track pairs, %.2f %% within 1 px of the true epipolar line; "
              "median %.0f features per published frame, median track length %.0f frames\n",
              total, 100.0 * inlier_rate, median(counts), median(lengths));
  EXPECT_GE(inlier_rate, 0.98);
  EXPECT_GE(median(lengths), 10.0);
  EXPECT_GE(median(counts), 135.0);  // about max_cnt = 150 where texture allows
}

TEST(FeatureTracker, BadImagesAreRejectedWithoutLosingTracks) {
  FeatureTracker tracker(TrackerOptions::load(kEurocConfig), loadCamera(kEurocConfig));
  const auto images = readEurocImageCsv(kEurocMicro);
  const cv::Mat img0 = cv::imread(images[0].path, cv::IMREAD_UNCHANGED);
  const TrackedFrame f0 = tracker.track(img0, 1.0);
  ASSERT_GT(f0.size(), 100u);
  auto expectError = [&](const cv::Mat& bad, double stamp, const std::string& needle) {
    try {
      tracker.track(bad, stamp);
      ADD_FAILURE() << "expected ImageError: " << needle;
    } catch (const ImageError& e) {
      EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
    }
  };
  expectError(cv::Mat(480, 640, CV_8UC1, cv::Scalar(0)), 1.05, "640x480");
  expectError(cv::Mat(480, 752, CV_16UC1, cv::Scalar(0)), 1.05, "16UC1");
  expectError(cv::Mat(), 1.05, "empty");
  expectError(img0, 1.0, "repeats");
  const cv::Mat img1 = cv::imread(images[1].path, cv::IMREAD_UNCHANGED);
  const TrackedFrame f1 = tracker.track(img1, 1.05);
  EXPECT_FALSE(f1.restart);
  int continued = 0;
  for (size_t k = 0; k < f1.size(); ++k) continued += f1.track_len[k] == 2;
  EXPECT_GT(continued, 100);
}

TEST(FeatureTracker, StreamJumpsRestartTracking) {
  FeatureTracker tracker(TrackerOptions::load(kEurocConfig), loadCamera(kEurocConfig));
  const auto images = readEurocImageCsv(kEurocMicro);
  const cv::Mat img = cv::imread(images[0].path, cv::IMREAD_UNCHANGED);
  tracker.track(img, 10.0);
  EXPECT_FALSE(tracker.track(img, 10.05).restart);
  const TrackedFrame gap = tracker.track(img, 11.2);  // > 1 s gap
  EXPECT_TRUE(gap.restart);
  for (int len : gap.track_len) EXPECT_EQ(len, 1);
  tracker.track(img, 11.25);
  const TrackedFrame back = tracker.track(img, 11.0);  // time went backwards
  EXPECT_TRUE(back.restart);
  EXPECT_TRUE(back.publish);
}

TEST(FeatureTracker, PublishRateFollowsFreq) {
  TrackerOptions opt = TrackerOptions::load(kEurocConfig);
  ASSERT_DOUBLE_EQ(opt.freq, 10.0);
  FeatureTracker tracker(opt, loadCamera(kEurocConfig));
  const auto images = readEurocImageCsv(kEurocMicro);
  int published = 0;
  for (size_t i = 0; i < images.size(); ++i) {
    const cv::Mat img = cv::imread(images[i].path, cv::IMREAD_UNCHANGED);
    published += tracker.track(img, images[i].stamp_ns * 1e-9).publish;
  }
  // 95 frames at 20 Hz = 4.7 s: about 10 Hz of them.
  EXPECT_NEAR(published, 48, 2);
}

TEST(FeatureTracker, OptionsErrorsNameTheKey) {
  const std::string path = ::testing::TempDir() + "tracker.yaml";
  std::ofstream(path) << "%YAML:1.0\nmax_cnt: 150\nmin_dist: 30\nfreq: 10\nshow_track: 1\nequalize: 1\nfisheye: 0\n";
  try {
    TrackerOptions::load(path);
    FAIL();
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("'F_threshold'"), std::string::npos) << e.what();
  }
}

TEST(FeatureTracker, FisheyeMaskKeepsFeaturesInside) {
  TrackerOptions opt = TrackerOptions::load(kEurocConfig);
  opt.fisheye = true;  // no mask image given: the inscribed circle
  FeatureTracker circle(opt, loadCamera(kEurocConfig));
  const auto images = readEurocImageCsv(kEurocMicro);
  const cv::Mat img = cv::imread(images[0].path, cv::IMREAD_UNCHANGED);
  const TrackedFrame f = circle.track(img, 1.0);
  ASSERT_GT(f.size(), 50u);
  for (const auto& uv : f.uv) EXPECT_LT((uv - Vector2d(376, 240)).norm(), 230.0 + 1.0);

  // A mask image: only the left half is usable.
  cv::Mat mask(480, 752, CV_8UC1, cv::Scalar(0));
  mask(cv::Rect(0, 0, 376, 480)).setTo(255);
  opt.fisheye_mask_path = ::testing::TempDir() + "left_half_mask.png";
  ASSERT_TRUE(cv::imwrite(opt.fisheye_mask_path, mask));
  FeatureTracker left(opt, loadCamera(kEurocConfig));
  const TrackedFrame g = left.track(img, 1.0);
  ASSERT_GT(g.size(), 30u);
  for (const auto& uv : g.uv) EXPECT_LT(uv.x(), 376.0);

  opt.fisheye_mask_path = ::testing::TempDir() + "missing_mask.png";
  EXPECT_THROW(FeatureTracker(opt, loadCamera(kEurocConfig)), ConfigError);
}
