#pragma once
// SO(3) helpers shared by the IMU core and the estimator. Rotations use Hamilton
// quaternions and right perturbations, q = q_hat * Exp(dtheta), as in the paper.

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <cmath>

namespace td_vio {
namespace math {

inline Eigen::Matrix3d skew(const Eigen::Vector3d& v) {
  Eigen::Matrix3d m;
  m << 0.0, -v.z(), v.y(), v.z(), 0.0, -v.x(), -v.y(), v.x(), 0.0;
  return m;
}

// Exact exponential map; the Taylor branch keeps it accurate for the tiny
// angles of one 5 ms IMU step.
inline Eigen::Quaterniond expQuat(const Eigen::Vector3d& theta) {
  const double angle = theta.norm();
  const double half = 0.5 * angle;
  double w, k;
  if (angle < 1e-5) {
    const double a2 = angle * angle;
    w = 1.0 - a2 / 8.0;
    k = 0.5 - a2 / 48.0;
  } else {
    w = std::cos(half);
    k = std::sin(half) / angle;
  }
  return Eigen::Quaterniond(w, k * theta.x(), k * theta.y(), k * theta.z());
}

inline Eigen::Vector3d logQuat(const Eigen::Quaterniond& q_in) {
  Eigen::Quaterniond q = q_in.normalized();
  if (q.w() < 0.0) q.coeffs() = -q.coeffs();  // shortest rotation
  const Eigen::Vector3d v = q.vec();
  const double s = v.norm();
  if (s < 1e-10) return 2.0 * v / q.w();
  return 2.0 * std::atan2(s, q.w()) * v / s;
}

// Right Jacobian: Exp(theta + d) ~= Exp(theta) * Exp(Jr(theta) * d).
inline Eigen::Matrix3d rightJacobian(const Eigen::Vector3d& theta) {
  const double angle = theta.norm();
  const Eigen::Matrix3d K = skew(theta);
  if (angle < 1e-5) return Eigen::Matrix3d::Identity() - 0.5 * K + K * K / 6.0;
  const double a2 = angle * angle;
  return Eigen::Matrix3d::Identity() - (1.0 - std::cos(angle)) / a2 * K +
         (angle - std::sin(angle)) / (a2 * angle) * K * K;
}

inline Eigen::Matrix3d rightJacobianInverse(const Eigen::Vector3d& theta) {
  const double angle = theta.norm();
  const Eigen::Matrix3d K = skew(theta);
  if (angle < 1e-5) return Eigen::Matrix3d::Identity() + 0.5 * K + K * K / 12.0;
  const double a2 = angle * angle;
  return Eigen::Matrix3d::Identity() + 0.5 * K +
         (1.0 / a2 - (1.0 + std::cos(angle)) / (2.0 * angle * std::sin(angle))) * K * K;
}

}  // namespace math
}  // namespace td_vio
