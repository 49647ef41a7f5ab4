#pragma once
// Coarse camera-IMU time offset before the alignment: the td that best aligns
// the visual relative rotations of the window with the gyroscope's, with the
// gyroscope bias solved per candidate by linear least squares. A grid over
// [-range, range] then a golden-section refinement around the best node.
// ROS-free.

#include "td_vio/imu/imu_buffer.h"

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <vector>

namespace td_vio {

// Rotation of the gyroscope readings between t0 and t1 (mid-point, body at t0
// <- body at t1) at bias bg, and its Jacobian w.r.t. bg (right perturbation).
struct GyroDelta {
  Eigen::Quaterniond q = Eigen::Quaterniond::Identity();
  Eigen::Matrix3d J_bg = Eigen::Matrix3d::Zero();
};
GyroDelta integrateGyro(const ImuBuffer& imu, double t0, double t1, const Eigen::Vector3d& bg);

struct TimeOffsetOptions {
  double range = 0.2;          // [s] search over [-range, range]
  double coarse_step = 0.01;   // [s] grid step
  double tolerance = 5e-4;     // [s] golden-section stop
  int max_pair_gap = 3;        // rotations compared between frames k and k + 1 .. k + max_pair_gap
  double max_sigma = 0.006;    // [s] refused when the offset's standard deviation is larger
  int bias_iterations = 2;     // Gauss-Newton steps of the bias per candidate
  // Offsets 30 ms or more from the best must cost this many times more.
  double min_contrast = 3.0;
};

struct TimeOffsetResult {
  double td = 0.0;
  Eigen::Vector3d bg = Eigen::Vector3d::Zero();
  double cost = 0.0;        // sum of squared rotation residuals [rad^2] at td
  double sigma = 0.0;       // standard deviation of td from the cost curvature [s]
  double rms_rad = 0.0;     // rotation residual RMS at td
  double contrast = 0.0;    // lowest cost 30 ms or more away / cost at the best node
  bool at_edge = false;     // the best grid node is the first or last: the offset may lie beyond
  int evaluations = 0;
  std::vector<double> grid_td, grid_cost;  // the coarse curve, for diagnostics
};

class RotationAlignment {
 public:
  // stamps: image stamps (image clock); q_c0_c: camera orientations from SfM
  // (camera k to camera 0); R_b_c: camera to body.
  RotationAlignment(const ImuBuffer& imu, std::vector<double> stamps,
                    std::vector<Eigen::Quaterniond> q_c0_c, const Eigen::Matrix3d& R_b_c,
                    int max_pair_gap);

  // Sum of squared rotation residuals at offset td after solving the gyro
  // bias (returned in *bg if given), starting from bg0.
  double cost(double td, const Eigen::Vector3d& bg0, int iterations, Eigen::Vector3d* bg = nullptr) const;
  int residualCount() const { return 3 * static_cast<int>(pairs_.size()); }

 private:
  const ImuBuffer& imu_;
  std::vector<double> stamps_;
  std::vector<Eigen::Quaterniond> q_b_vis_;  // body-frame visual rotation of each pair
  std::vector<std::pair<int, int>> pairs_;
};

// False when the IMU does not cover the search or the offset is not
// observable (sigma above max_sigma); *result is filled in either case.
bool searchTimeOffset(const ImuBuffer& imu, const std::vector<double>& stamps,
                      const std::vector<Eigen::Quaterniond>& q_c0_c, const Eigen::Matrix3d& R_b_c,
                      const TimeOffsetOptions& options, TimeOffsetResult* result, std::string* why_not);

}  // namespace td_vio
