#pragma once
// Short visual-inertial bundle adjustment after the linear alignment: the
// window's body states (pose, velocity at the camera times t_k + td), the
// biases and the landmarks are refined jointly with the reprojection and the
// preintegration residuals, gravity fixed as the world z. Its gauge (world
// position and yaw) is held by a prior on frame 0; roll, pitch, scale and the
// velocities move, which corrects the gravity direction and the scale that
// the linear alignment took from the SfM rotations and positions alone.
// ROS-free.

#include "td_vio/imu/imu_types.h"
#include "td_vio/imu/preintegration.h"
#include "td_vio/initialization/sfm.h"

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <map>
#include <memory>
#include <string>
#include <vector>

namespace td_vio {

struct RefinementOptions {
  int max_iterations = 10;
  // Wall-clock bound: none by default (deterministic offline runs and tests);
  // the live initialiser sets a bound (InitializerOptions::setLiveTimeLimits).
  double max_seconds = 1e6;
  double initial_trust_region = 1e12;  // Levenberg-Marquardt start (Ceres' default 1e4)
  double focal = 460.0;       // virtual focal [px] of the pixel values below
  double pixel_sigma = 1.5;   // [px] reprojection standard deviation (VINS-Mono)
  double huber_px = 1.5;      // [px] Huber threshold of the reprojection residual
  bool estimate_acc_bias = true;
  double acc_bias_prior = 0.1;   // [m/s^2] zero-mean prior of the accelerometer bias
  double gyro_bias_prior = 0.01; // [rad/s] prior around the aligned gyroscope bias
};

struct RefinementResult {
  double initial_cost = 0.0, final_cost = 0.0;
  int iterations = 0;
  double rms_px = 0.0;        // reprojection RMS after the refinement
  int observations = 0;
  bool converged = false;
};

// states[k]: body state at the camera time of frame k in a gravity-aligned
// world (g_w = (0, 0, |g|)), biases included (all frames share them on
// entry); points: metric world landmarks by id; frames: the observations
// (undistorted normalised coordinates); pre[k] between frames k and k + 1,
// linearised at the entry biases. Refined in place.
bool refineVisualInertial(std::vector<NavState>* states, std::map<int, Eigen::Vector3d>* points,
                          const std::vector<SfmFrame>& frames,
                          const std::vector<std::shared_ptr<const Preintegration>>& pre,
                          const Eigen::Matrix3d& R_b_c, const Eigen::Vector3d& p_b_c,
                          const Eigen::Vector3d& g_w, const RefinementOptions& options,
                          RefinementResult* result, std::string* why_not);

}  // namespace td_vio
