#pragma once
// Shared helpers of the initialiser tests: the simulator renders the tests read
// and ground-truth camera poses.
#include "td_vio/imu/imu_buffer.h"
#include "td_vio/initialization/evaluation.h"
#include "td_vio/math/so3.h"

#include <gtest/gtest.h>
#include <Eigen/Geometry>

#include <fstream>
#include <random>
#include <string>
#include <vector>

namespace td_vio {
namespace init_test {

// Rendered at test-build time from test/initialization/<name>.yaml.
inline std::string simDir(const std::string& name) { return std::string(TD_VIO_SIM_DATA) + "/" + name; }

inline std::vector<double> imageStamps(const std::string& dir) {
  std::vector<double> t;
  for (const auto& e : readEurocImageCsv(dir + "/mav0/cam0/data.csv")) t.push_back(e.stamp_ns * 1e-9);
  return t;
}

inline ImuBuffer loadImu(const std::string& dir) {
  ImuBuffer b;
  for (const auto& s : readEurocImuCsv(dir + "/mav0/imu0/data.csv")) b.push(s);
  return b;
}

// EuRoC's cam0 to body rotation (R_b_c), as the renders use it.
inline const Eigen::Matrix3d& eurocRbc() {
  static const Eigen::Matrix3d R = (Eigen::Matrix3d() << 0.0148655429818, -0.999880929698, 0.00414029679422,
                                    0.999557249008, 0.0149672133247, 0.025715529948, -0.0257744366974,
                                    0.00375618835797, 0.999660727178).finished();
  return R;
}

// Camera k to camera 0 at the true capture times stamp + td, from ground
// truth, each with a random rotation of noise_deg per axis (none at 0; rng
// may then be null).
inline std::vector<Eigen::Quaterniond> cameraRotations(const std::vector<GroundTruthState>& gt,
                                                       const std::vector<double>& stamps, double td,
                                                       const Eigen::Matrix3d& R_b_c, double noise_deg,
                                                       std::mt19937* rng) {
  std::normal_distribution<double> n(0.0, noise_deg * M_PI / 180.0);
  std::vector<Eigen::Quaterniond> q;
  Eigen::Quaterniond q0;
  for (size_t k = 0; k < stamps.size(); ++k) {
    const Eigen::Quaterniond q_w_c = groundTruthAt(gt, stamps[k] + td).q_w_b * Eigen::Quaterniond(R_b_c);
    if (k == 0) q0 = q_w_c;
    Eigen::Quaterniond qk = q0.conjugate() * q_w_c;
    if (noise_deg > 0) qk = qk * math::expQuat(Eigen::Vector3d(n(*rng), n(*rng), n(*rng)));
    q.push_back(qk.normalized());
  }
  return q;
}

// The real EuRoC IMU and ground truth of V1_01 while the MAV stands still,
// and 11 image stamps 0.2 s apart from image 20 on.
struct StandingStill {
  ImuBuffer imu;
  std::vector<GroundTruthState> gt;
  std::vector<double> stamps;
};
inline StandingStill standingStill() {
  const std::string micro = TD_VIO_SOURCE_DIR "/../shared/data/euroc_v101_micro/mav0";
  StandingStill s;
  for (const auto& x : readEurocImuCsv(micro + "/imu0/data.csv")) s.imu.push(x);
  s.gt = readEurocGroundTruthCsv(micro + "/state_groundtruth_estimate0/data.csv");
  const auto images = readEurocImageCsv(micro + "/cam0/data.csv");
  EXPECT_GE(images.size(), 60u);
  for (int k = 0; k < 11 && 20 + 4 * k < static_cast<int>(images.size()); ++k)
    s.stamps.push_back(images[20 + 4 * k].stamp_ns * 1e-9);
  return s;
}

}  // namespace init_test
}  // namespace td_vio
