#pragma once
// What the initialiser hands to the estimator: a gravity-aligned window of
// states, landmarks and a time-offset estimate. The contract between
// core/initialization and core/estimator. ROS-free.

#include "td_vio/imu/imu_types.h"

#include <Eigen/Core>

#include <map>
#include <vector>

namespace td_vio {

struct InitialState {
  // Time offset, VINS-Mono convention: image clock + td = IMU clock [s]. The
  // image stamped t_k was taken at IMU time t_k + td.
  double td = 0.0;
  // Its standard deviation: the prior the estimator puts on the first frame's
  // td_k (a search that could not see the offset hands over a wide one).
  double td_sigma = 0.05;
  // Image stamps of the window frames, oldest first (image clock).
  std::vector<double> stamps;
  // Body (IMU) state at IMU time stamps[k] (the paper's t_k: the recorded
  // stamp used as IMU time; the camera observes at stamps[k] + td).
  // World frame: z up, gravity-aligned, yaw of states[0] zero; metric.
  std::vector<NavState> states;
  // Gravity reaction in the world frame: (0, 0, |g|).
  Eigen::Vector3d g_w = Eigen::Vector3d(0.0, 0.0, 9.81);
  // Triangulated landmarks in the world frame, by feature id.
  std::map<int, Eigen::Vector3d> p_w_f;
  // Camera-IMU extrinsics used (camera to body).
  Eigen::Matrix3d R_b_c = Eigen::Matrix3d::Identity();
  Eigen::Vector3d p_b_c = Eigen::Vector3d::Zero();
  double scale = 1.0;  // metric scale applied to the visual reconstruction
  // The window stood still (static_start.h): no landmarks yet; the estimator
  // holds the velocity at zero while the images stay still.
  bool at_rest = false;
  // Standard deviation of the states' gyroscope bias when it was measured
  // (at rest: the mean rate); the estimator's prior on the first frame's.
  // 0: not measured, no prior.
  double bg_sigma = 0.0;
};

}  // namespace td_vio
