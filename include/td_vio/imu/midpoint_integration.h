#pragma once
// One mid-point integration step of the IMU deltas and its linearisation, shared
// by the preintegration between frames and the propagation cache.

#include "td_vio/imu/imu_types.h"

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace td_vio {

// Error-state layout used by the IMU core and the IMU factor: position,
// rotation (right perturbation), velocity, accelerometer and gyroscope bias.
enum ImuStateIndex : int { kP = 0, kTheta = 3, kV = 6, kBa = 9, kBg = 12 };
constexpr int kImuStateDim = 15;
constexpr int kImuNoiseDim = 18;  // n_a0, n_g0, n_a1, n_g1, n_ba, n_bg

using Matrix15d = Eigen::Matrix<double, 15, 15>;
using Matrix15x18d = Eigen::Matrix<double, 15, 18>;
using Matrix15x6d = Eigen::Matrix<double, 15, 6>;
using Vector15d = Eigen::Matrix<double, 15, 1>;

// Integral of the IMU readings from a start time t0 to an end time t, in the
// body frame at t0. It does not depend on the pose or velocity at t0.
// dt is signed: negative when integrating backwards from t0.
struct ImuDelta {
  double dt = 0.0;
  Eigen::Vector3d alpha = Eigen::Vector3d::Zero();  // double integral of acceleration
  Eigen::Vector3d beta = Eigen::Vector3d::Zero();   // integral of acceleration
  Eigen::Quaterniond gamma = Eigen::Quaterniond::Identity();  // rotation b_t0 <- b_t
  // d(delta)/d(ba, bg) at the linearisation biases; rows by ImuStateIndex,
  // the bias rows stay identity.
  Matrix15x6d J_bias = Matrix15x6d::Zero();
  ImuSample end;  // reading at the end time, where the next step starts

  static ImuDelta start(const ImuSample& s0) {
    ImuDelta d;
    d.J_bias.block<6, 6>(kBa, 0).setIdentity();
    d.end = s0;
    return d;
  }

  // Deltas at other biases by first-order correction.
  void corrected(const Eigen::Vector3d& dba, const Eigen::Vector3d& dbg, Eigen::Vector3d* alpha_c,
                 Eigen::Vector3d* beta_c, Eigen::Quaterniond* gamma_c) const;
};

// Advances d from d.end to s1 (s1.t may be before d.end.t). If F is given, it
// receives d(new error)/d(old error); if V, d(new error)/d(noise). d.J_bias is
// always propagated.
void midpointStep(const ImuSample& s1, const Eigen::Vector3d& ba, const Eigen::Vector3d& bg,
                  ImuDelta* d, Matrix15d* F = nullptr, Matrix15x18d* V = nullptr);

}  // namespace td_vio
