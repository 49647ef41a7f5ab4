#pragma once
// Mid-point IMU preintegration between two image times (alpha, beta, gamma),
// its covariance and its bias Jacobians, after VINS-Mono's IntegrationBase but
// with the correlation of a reading shared by two consecutive steps kept.

#include "td_vio/imu/imu_types.h"
#include "td_vio/imu/midpoint_integration.h"

#include <vector>

namespace td_vio {

class Preintegration {
 public:
  // first: the reading at the start time (interpolated at the image time).
  Preintegration(const ImuSample& first, const Eigen::Vector3d& ba, const Eigen::Vector3d& bg,
                 const ImuNoise& noise);
  // Over all readings, from the first (std::invalid_argument when empty).
  Preintegration(const std::vector<ImuSample>& readings, const Eigen::Vector3d& ba, const Eigen::Vector3d& bg,
                 const ImuNoise& noise);

  // Adds a reading; its time must not be before the last one (std::invalid_argument).
  void push(const ImuSample& s);

  // Integrates the kept readings again at new linearisation biases.
  void repropagate(const Eigen::Vector3d& ba, const Eigen::Vector3d& bg);

  // True when (ba, bg) is too far from the linearisation point for first order.
  bool needsRepropagation(const Eigen::Vector3d& ba, const Eigen::Vector3d& bg,
                          const BiasValidity& validity = BiasValidity()) const;

  // Deltas at (ba, bg) by first-order correction.
  void corrected(const Eigen::Vector3d& ba, const Eigen::Vector3d& bg, Eigen::Vector3d* alpha,
                 Eigen::Vector3d* beta, Eigen::Quaterniond* gamma) const;

  // Inertial residual of eq. (3) between the states at the start and end
  // times: [p, theta, v, ba, bg] in the body frame at the start.
  // g_w is the gravity reaction, (0, 0, |g|): an accelerometer at rest reads R_b_w * g_w.
  Vector15d residual(const NavState& x_i, const NavState& x_j, const Eigen::Vector3d& g_w) const;

  const ImuDelta& delta() const { return delta_; }
  const Matrix15d& covariance() const { return covariance_; }
  double dt() const { return delta_.dt; }
  const Eigen::Vector3d& linearisedBa() const { return ba_; }
  const Eigen::Vector3d& linearisedBg() const { return bg_; }
  const std::vector<ImuSample>& samples() const { return samples_; }

 private:
  void step(const ImuSample& s);

  ImuNoise noise_;
  Eigen::Vector3d ba_, bg_;
  std::vector<ImuSample> samples_;
  ImuDelta delta_;
  Matrix15d covariance_ = Matrix15d::Zero();
  // Covariance of the state error with the noise of the last reading, which
  // the next step uses again.
  Matrix15x6d cov_state_noise_ = Matrix15x6d::Zero();
};

}  // namespace td_vio
