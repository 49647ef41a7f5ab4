#pragma once
// Plain IMU data types of the ROS-free core.

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace td_vio {

// One IMU reading in the IMU (body) frame, stamped in the IMU clock [s].
struct ImuSample {
  double t = 0.0;
  Eigen::Vector3d acc = Eigen::Vector3d::Zero();  // specific force [m/s^2]
  Eigen::Vector3d gyr = Eigen::Vector3d::Zero();  // angular rate [rad/s]
};

// Linear interpolation of a reading at time t between a and b (a.t != b.t);
// the boundary samples at image times are made this way.
inline ImuSample interpolateSample(const ImuSample& a, const ImuSample& b, double t) {
  const double s = (t - a.t) / (b.t - a.t);
  ImuSample out;
  out.t = t;
  out.acc = a.acc + s * (b.acc - a.acc);
  out.gyr = a.gyr + s * (b.gyr - a.gyr);
  return out;
}

// Noise parameters with VINS-Mono's meaning, so its YAML values keep their
// tuning: acc_n/gyr_n are the standard deviations of one sample's white noise,
// acc_w/gyr_w the standard deviations of the bias derivative, so one step of
// length dt moves a bias by N(0, (w * dt)^2).
struct ImuNoise {
  double acc_n = 0.08;
  double gyr_n = 0.004;
  double acc_w = 4.0e-5;
  double gyr_w = 2.0e-6;
};

// Navigation state of the body (IMU) frame at one time.
struct NavState {
  Eigen::Vector3d p_w_b = Eigen::Vector3d::Zero();
  Eigen::Vector3d v_w_b = Eigen::Vector3d::Zero();
  Eigen::Quaterniond q_w_b = Eigen::Quaterniond::Identity();
  Eigen::Vector3d ba = Eigen::Vector3d::Zero();
  Eigen::Vector3d bg = Eigen::Vector3d::Zero();
};

// Beyond these bias changes a first-order correction of the preintegrated
// deltas is no longer trusted and the integration is redone (VINS-Mono's values).
struct BiasValidity {
  double max_dba = 0.10;   // [m/s^2]
  double max_dbg = 0.01;   // [rad/s]
};

}  // namespace td_vio
