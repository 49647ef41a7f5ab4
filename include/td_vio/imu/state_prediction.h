#pragma once
// A state moved on through the IMU: the estimator's prediction of a new frame
// and the IMU-rate pose between frames (imu_propagate) use the same formula.

#include "td_vio/imu/imu_types.h"
#include "td_vio/imu/midpoint_integration.h"

#include <Eigen/Core>

namespace td_vio {

// x_i, at the start of delta, moved on by delta (integrated at x_i's biases)
// under gravity reaction g_w: the state delta.dt later. Biases are kept.
NavState predictState(const NavState& x_i, const ImuDelta& delta, const Eigen::Vector3d& g_w);

}  // namespace td_vio
