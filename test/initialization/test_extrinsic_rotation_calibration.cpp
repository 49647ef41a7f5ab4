// The camera-IMU rotation from a window's rotations (estimate_extrinsic 2):
// ground-truth camera rotations of the simulator with SfM-like noise against
// its noisy, biased gyroscope, for EuRoC's rotation and a phone-like one 90
// deg away; refusals when the window turns about one axis or stands still.
#include "init_test_data.h"

#include "td_vio/initialization/extrinsic_rotation_calibration.h"
#include "td_vio/math/so3.h"

#include <gtest/gtest.h>

#include <random>

using namespace td_vio;
using Eigen::AngleAxisd;
using Eigen::Matrix3d;
using Eigen::Quaterniond;
using Eigen::Vector3d;

namespace {

const Matrix3d& kRbcEuroc = init_test::eurocRbc();

double angleDeg(const Matrix3d& a, const Matrix3d& b) {
  return AngleAxisd(a.transpose() * b).angle() * 180.0 / M_PI;
}

using init_test::cameraRotations;

}  // namespace

TEST(ExtrinsicRotation, NoisyRotationsGiveTheRotationAndGyroBias) {
  const std::string dir = init_test::simDir("init_v1_02_s10");
  const ImuBuffer imu = init_test::loadImu(dir);
  const auto gt = readEurocGroundTruthCsv(dir + "/mav0/state_groundtruth_estimate0/data.csv");
  const auto times = init_test::imageStamps(dir);
  const Matrix3d phone = kRbcEuroc * AngleAxisd(M_PI / 2, Vector3d::UnitZ()).toRotationMatrix() *
                         AngleAxisd(0.2, Vector3d::UnitX()).toRotationMatrix();
  std::mt19937 rng(3);
  int n = 0;
  double worst = 0.0;
  for (const Matrix3d& R_true : {kRbcEuroc, phone}) {
    for (double td : {0.0, 0.06}) {
      for (int first : {5, 30, 55}) {
        // 11 frames, 0.2 s apart, stamped on the image clock (true time - td).
        std::vector<double> stamps;
        for (int k = 0; k < 11; ++k) stamps.push_back(times.at(first + 2 * k) - td);
        // 0.1 deg per frame: what the SfM of the tests shows on simulated images.
        const auto q = cameraRotations(gt, stamps, td, R_true, 0.1, &rng);
        ExtrinsicRotationResult r;
        std::string why;
        if (!calibrateExtrinsicRotation(imu, consecutiveRotationPairs(stamps, q), td, ExtrinsicRotationOptions(), &r, &why)) {
          EXPECT_NE(why.find("not determined"), std::string::npos) << why;
          continue;
        }
        const double err = angleDeg(r.R_b_c, R_true);
        worst = std::max(worst, err);
        // The reported sigma is honest: the error is within 3 sigma.
        EXPECT_LT(err, 3.0 * r.sigma * 180.0 / M_PI) << "first " << first << " td " << td << " sigma " << r.sigma;
        EXPECT_LT((r.bg - gt.front().x.bg).norm(), 0.025) << r.bg.transpose();
        ++n;
      }
    }
  }
  std::printf("  %d of 12 windows accepted, largest rotation error %.2f deg\n", n, worst);
  // Measured: 6 of 12 accepted (sigma 0.8-1.5 deg), errors up to 2.9 deg;
  // the refused ones had sigma 1.5-2.3 deg.
  EXPECT_GE(n, 5);
  EXPECT_LT(worst, 3.5);
}

// One window of a flight that mostly yaws leaves the rotation open by degrees;
// the pairs of successive windows (as the initialiser keeps them) narrow it.
TEST(ExtrinsicRotation, SuccessiveWindowsNarrowTheRotation) {
  const std::string dir = init_test::simDir("init_v1_02_s10");
  const ImuBuffer imu = init_test::loadImu(dir);
  const auto gt = readEurocGroundTruthCsv(dir + "/mav0/state_groundtruth_estimate0/data.csv");
  const auto times = init_test::imageStamps(dir);
  std::mt19937 rng(11);
  std::vector<CameraRotationPair> all;
  double widest_single = 0.0;
  for (int first : {5, 25, 45, 65}) {
    std::vector<double> stamps;
    for (int k = 0; k < 11; ++k) stamps.push_back(times.at(first + 2 * k));
    const auto pairs = consecutiveRotationPairs(stamps, cameraRotations(gt, stamps, 0.0, kRbcEuroc, 0.1, &rng));
    ExtrinsicRotationResult r;
    std::string why;
    calibrateExtrinsicRotation(imu, pairs, 0.0, ExtrinsicRotationOptions(), &r, &why);
    widest_single = std::max(widest_single, r.sigma);
    all.insert(all.end(), pairs.begin(), pairs.end());
  }
  ExtrinsicRotationResult r;
  std::string why;
  ASSERT_TRUE(calibrateExtrinsicRotation(imu, all, 0.0, ExtrinsicRotationOptions(), &r, &why)) << why;
  const double err = angleDeg(r.R_b_c, kRbcEuroc);
  std::printf("  4 windows: sigma %.2f deg (single windows up to %.2f), error %.2f deg\n", r.sigma * 180.0 / M_PI,
              widest_single * 180.0 / M_PI, err);
  EXPECT_LT(r.sigma, 0.6 * widest_single);
  EXPECT_LT(err, 3.0 * r.sigma * 180.0 / M_PI);
  EXPECT_EQ(r.pairs, 40);
}

// A window turning about one body axis leaves the rotation about it open.
TEST(ExtrinsicRotation, RefusesAWindowTurningAboutOneAxis) {
  const Vector3d axis = Vector3d(0.2, -0.3, 1.0).normalized();
  auto theta = [](double t) { return 0.4 * (1.0 - std::cos(2.0 * t)); };
  ImuBuffer imu;
  for (int i = 0; i <= 800; ++i) {
    const double t = 100.0 + 0.005 * i;
    ImuSample s;
    s.t = t;
    s.gyr = axis * 0.8 * std::sin(2.0 * (t - 100.0));
    s.acc = Vector3d(0.0, 0.0, 9.81);
    imu.push(s);
  }
  std::vector<double> stamps;
  std::vector<Quaterniond> q;
  for (int k = 0; k < 11; ++k) {
    stamps.push_back(100.5 + 0.2 * k);
    const Matrix3d R_b0_bk = AngleAxisd(theta(stamps.back() - 100.0) - theta(0.5), axis).toRotationMatrix();
    q.push_back(Quaterniond(kRbcEuroc.transpose() * R_b0_bk * kRbcEuroc));
  }
  ExtrinsicRotationResult r;
  std::string why;
  EXPECT_FALSE(calibrateExtrinsicRotation(imu, consecutiveRotationPairs(stamps, q), 0.0, ExtrinsicRotationOptions(), &r, &why));
  EXPECT_NE(why.find("more than one axis"), std::string::npos) << why;
}

// Real EuRoC IMU while the MAV stands still: nothing to calibrate from.
TEST(ExtrinsicRotation, RefusesWhenStandingStill) {
  const init_test::StandingStill still = init_test::standingStill();
  const ImuBuffer& imu = still.imu;
  const std::vector<double>& stamps = still.stamps;
  const auto& gt = still.gt;
  std::mt19937 rng(9);
  const auto q = cameraRotations(gt, stamps, 0.0, kRbcEuroc, 0.05, &rng);
  ExtrinsicRotationResult r;
  std::string why;
  EXPECT_FALSE(calibrateExtrinsicRotation(imu, consecutiveRotationPairs(stamps, q), 0.0, ExtrinsicRotationOptions(), &r, &why));
  EXPECT_NE(why.find("not determined"), std::string::npos) << why;
}

TEST(ExtrinsicRotation, WaitsForTheImu) {
  ImuBuffer imu;
  ImuSample s;
  s.t = 10.0;
  s.acc = Vector3d(0.0, 0.0, 9.81);
  imu.push(s);
  s.t = 10.5;
  imu.push(s);
  const std::vector<double> stamps = {10.0, 10.2, 10.4, 10.6};
  const std::vector<Quaterniond> q(4, Quaterniond::Identity());
  ExtrinsicRotationResult r;
  std::string why;
  EXPECT_FALSE(calibrateExtrinsicRotation(imu, consecutiveRotationPairs(stamps, q), 0.0, ExtrinsicRotationOptions(), &r, &why));
  EXPECT_NE(why.find("IMU does not cover"), std::string::npos) << why;
}
