#pragma once
// Private to the sources of td_vio's Estimator (src/estimator): the window
// frame and the wall clock its solves and marginalisations are timed with.

#include "td_vio/estimator/estimator.h"
#include "td_vio/estimator/parameter_blocks.h"
#include "td_vio/estimator/reprojection_factor.h"
#include "td_vio/imu/imu_buffer.h"
#include "td_vio/imu/preintegration.h"

#include <Eigen/Core>

#include <chrono>
#include <map>
#include <memory>
#include <vector>

namespace td_vio {

namespace estimator_internal {

inline double nowMs() {
  return 1e3 * std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

}  // namespace estimator_internal

// --- window frame

struct Estimator::Frame {
  double stamp = 0.0;
  bool keyframe = false;  // decided on arrival (parallax, tracked count)
  bool in_keyframe_zone = false;  // left the recent zone as a keyframe
  bool still = false;             // at rest: velocity held at zero
  double x[kFrameSize];  // p, q, v, td
  double b[kBiasSize];   // ba, bg
  // Where the solver keeps x and b during a solve (a copy), else x and b.
  double* solve_x = x;
  double* solve_b = b;
  double td() const { return x[kFrameTd]; }
  // From the previous window frame to this one; its readings (samples())
  // are what a dropped frame's merge starts from.
  std::shared_ptr<Preintegration> pre_from_previous;
  // The pose at the corrected time t_k + td_k, propagated through the IMU cache.
  std::shared_ptr<FramePropagation> propagation = std::make_shared<FramePropagation>();
  std::map<int, Eigen::Vector2d> obs;
};

}  // namespace td_vio
