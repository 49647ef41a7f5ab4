// The coarse time-offset search on rotations: ground-truth camera rotations
// of the simulator (exact, then with noise) against its real-noise gyroscope,
// for offsets across the +-200 ms range, and the refusal when standing still
// (real EuRoC IMU).
#include "init_test_data.h"

#include "td_vio/initialization/time_offset_search.h"
#include "td_vio/math/so3.h"

#include <gtest/gtest.h>

#include <random>

using namespace td_vio;
using Eigen::Matrix3d;
using Eigen::Quaterniond;
using Eigen::Vector3d;

namespace {

const Matrix3d& kRbc = init_test::eurocRbc();

std::vector<Quaterniond> cameraRotations(const std::vector<GroundTruthState>& gt, const std::vector<double>& stamps,
                                         double td, double noise_deg, std::mt19937* rng) {
  return init_test::cameraRotations(gt, stamps, td, kRbc, noise_deg, rng);
}

// Stamps of 11 frames at 10 Hz from image `first`, in the image clock of a
// recording with offset td (stamp = true time - td).
std::vector<double> stampsWithOffset(const std::vector<double>& true_times, int first, double td) {
  std::vector<double> s;
  for (int k = 0; k < 11; ++k) s.push_back(true_times.at(first + 2 * k) - td);
  return s;
}

}  // namespace

TEST(GyroIntegration, BiasJacobianMatchesFiniteDifferences) {
  const std::string dir = init_test::simDir("init_v1_02_s10");
  const ImuBuffer imu = init_test::loadImu(dir);
  const double t0 = imu.front().t + 1.0, t1 = t0 + 0.3;
  const Vector3d bg(0.01, -0.02, 0.005), d(1e-4, -2e-4, 1.5e-4);
  const GyroDelta a = integrateGyro(imu, t0, t1, bg), b = integrateGyro(imu, t0, t1, bg + d);
  const Vector3d predicted = a.J_bg * d;
  const Vector3d actual = math::logQuat(a.q.conjugate() * b.q);
  // First order: the remainder is O(|d|^2 * t) ~ 1e-8 rad.
  EXPECT_LT((predicted - actual).norm(), 1e-7) << predicted.transpose() << " vs " << actual.transpose();
}

TEST(TimeOffsetSearch, ExactRotationsGiveTheOffsetAndGyroBias) {
  const std::string dir = init_test::simDir("init_v1_02_s10");
  const ImuBuffer imu = init_test::loadImu(dir);
  const auto gt = readEurocGroundTruthCsv(dir + "/mav0/state_groundtruth_estimate0/data.csv");
  const auto times = init_test::imageStamps(dir);  // td 0: stamps are true times
  for (double td : {0.0, 0.06, 0.12, -0.12, 0.18, -0.19}) {
    const auto stamps = stampsWithOffset(times, 40, td);
    const auto q = cameraRotations(gt, stamps, td, 0.0, nullptr);
    TimeOffsetResult r;
    std::string why;
    ASSERT_TRUE(searchTimeOffset(imu, stamps, q, kRbc, TimeOffsetOptions(), &r, &why)) << td << ": " << why;
    // Exact rotations, gyroscope with EuRoC-like noise (0.004 rad/s per
    // sample): the minimum is within a millisecond, the bias within 2 mrad/s.
    EXPECT_NEAR(r.td, td, 1e-3);
    EXPECT_LT((r.bg - gt.front().x.bg).norm(), 2e-3) << r.bg.transpose();
    EXPECT_LT(r.sigma, 2e-3);
  }
}

TEST(TimeOffsetSearch, NoisyRotationsStayWithinFiveMilliseconds) {
  const std::string dir = init_test::simDir("init_v1_02_s10");
  const ImuBuffer imu = init_test::loadImu(dir);
  const auto gt = readEurocGroundTruthCsv(dir + "/mav0/state_groundtruth_estimate0/data.csv");
  const auto times = init_test::imageStamps(dir);
  std::mt19937 rng(5);
  int n = 0;
  for (double td : {0.0, 0.12, -0.12, 0.18}) {
    for (int first : {0, 25, 50}) {
      const auto stamps = stampsWithOffset(times, first + 5, td);
      // 0.1 deg per frame: what the SfM of the tests shows on simulated images.
      const auto q = cameraRotations(gt, stamps, td, 0.1, &rng);
      TimeOffsetResult r;
      std::string why;
      ASSERT_TRUE(searchTimeOffset(imu, stamps, q, kRbc, TimeOffsetOptions(), &r, &why)) << why;
      EXPECT_NEAR(r.td, td, 5e-3) << "first " << first;
      // The reported sigma is honest: the error is within 3 sigma (+ 1 ms).
      EXPECT_LT(std::abs(r.td - td), 3 * r.sigma + 1e-3) << "sigma " << r.sigma;
      ++n;
    }
  }
  EXPECT_EQ(n, 12);
}

// Real EuRoC IMU while the MAV stands still: no rotation, no offset to find.
TEST(TimeOffsetSearch, RefusesWhenStandingStill) {
  const init_test::StandingStill still = init_test::standingStill();
  const ImuBuffer& imu = still.imu;
  const std::vector<double>& stamps = still.stamps;
  const auto& gt = still.gt;
  std::mt19937 rng(9);
  const auto q = cameraRotations(gt, stamps, 0.0, 0.05, &rng);
  TimeOffsetResult r;
  std::string why;
  EXPECT_FALSE(searchTimeOffset(imu, stamps, q, kRbc, TimeOffsetOptions(), &r, &why));
  EXPECT_NE(why.find("not observable"), std::string::npos) << why << " td " << r.td << " sigma " << r.sigma << " rms " << r.rms_rad;
}
