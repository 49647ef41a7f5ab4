#pragma once
// Camera-IMU rotation from the motion (estimate_extrinsic 1 and 2): the hand-eye
// equation q_bi_bj * q_b_c = q_b_c * q_ci_cj over pairs of consecutive frames,
// with the camera rotations of the SfM windows and the gyroscope's between the
// camera times t + td. A linear solution of the stacked quaternion equations
// (as VINS-Mono's CalibrationExRotation) starts a robust least squares over
// the rotation and the gyroscope bias. The rotation is accepted only when its
// standard deviation along the least determined direction is small: motion
// about one axis leaves the rotation about that axis open.
// ROS-free.

#include "td_vio/imu/imu_buffer.h"

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <string>
#include <vector>

namespace td_vio {

struct ExtrinsicRotationOptions {
  // Refused when the least determined direction is wider: the estimator
  // refines a rotation a few degrees off (estimate_extrinsic 1), not one
  // about an axis the motion did not turn about.
  double max_sigma = 0.026;    // [rad] (1.5 deg)
  double huber_rad = 0.0087;   // [rad] robust loss: pairs off by more count linearly
  int max_iterations = 20;
};

// The camera's rotation between two frames (image-clock stamps t0 < t1):
// camera at t1 to camera at t0. Pairs that share no interval have independent
// errors; pairs that do (k, k + 2 beside k, k + 1) make the residuals' spread
// understate the error.
struct CameraRotationPair {
  double t0 = 0.0, t1 = 0.0;
  Eigen::Quaterniond q_c0_c1 = Eigen::Quaterniond::Identity();
};

// The pairs of consecutive frames of a window (q_c0_c: camera k to camera 0).
std::vector<CameraRotationPair> consecutiveRotationPairs(const std::vector<double>& stamps,
                                                         const std::vector<Eigen::Quaterniond>& q_c0_c);

struct ExtrinsicRotationResult {
  Eigen::Matrix3d R_b_c = Eigen::Matrix3d::Identity();  // camera to body
  Eigen::Vector3d bg = Eigen::Vector3d::Zero();         // gyroscope bias solved with it
  double sigma = 0.0;    // [rad] standard deviation along the least determined direction
  double rms_rad = 0.0;  // rotation residual RMS over the pairs
  int pairs = 0;
};

// td: the offset at which the gyroscope is read (IMU time = stamp + td).
bool calibrateExtrinsicRotation(const ImuBuffer& imu, const std::vector<CameraRotationPair>& pairs, double td,
                                const ExtrinsicRotationOptions& opt, ExtrinsicRotationResult* res,
                                std::string* why_not);

}  // namespace td_vio
