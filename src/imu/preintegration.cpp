#include "td_vio/imu/preintegration.h"

#include "td_vio/math/so3.h"

#include <sstream>
#include <stdexcept>

namespace td_vio {

using Eigen::Matrix3d;
using Eigen::Quaterniond;
using Eigen::Vector3d;

Preintegration::Preintegration(const ImuSample& first, const Vector3d& ba, const Vector3d& bg,
                               const ImuNoise& noise)
    : noise_(noise), ba_(ba), bg_(bg) {
  samples_.push_back(first);
  delta_ = ImuDelta::start(first);
}

namespace {
const ImuSample& firstReading(const std::vector<ImuSample>& readings) {
  if (readings.empty()) throw std::invalid_argument("Preintegration: no IMU readings");
  return readings.front();
}
}  // namespace

Preintegration::Preintegration(const std::vector<ImuSample>& readings, const Vector3d& ba, const Vector3d& bg,
                               const ImuNoise& noise)
    : Preintegration(firstReading(readings), ba, bg, noise) {
  for (size_t i = 1; i < readings.size(); ++i) push(readings[i]);
}

void Preintegration::push(const ImuSample& s) {
  if (s.t < samples_.back().t) {
    std::ostringstream msg;
    msg.precision(17);
    msg << "Preintegration: IMU reading at t=" << s.t << " is before the previous one at t="
        << samples_.back().t;
    throw std::invalid_argument(msg.str());
  }
  samples_.push_back(s);
  step(s);
}

void Preintegration::step(const ImuSample& s) {
  Matrix15d F;
  Matrix15x18d V;
  midpointStep(s, ba_, bg_, &delta_, &F, &V);

  // Noise of one reading: [acc, gyr]; noise of the bias walk per unit time.
  Eigen::Matrix<double, 6, 6> sigma_n = Eigen::Matrix<double, 6, 6>::Zero();
  sigma_n.block<3, 3>(0, 0) = Matrix3d::Identity() * noise_.acc_n * noise_.acc_n;
  sigma_n.block<3, 3>(3, 3) = Matrix3d::Identity() * noise_.gyr_n * noise_.gyr_n;
  Eigen::Matrix<double, 6, 6> sigma_w = Eigen::Matrix<double, 6, 6>::Zero();
  sigma_w.block<3, 3>(0, 0) = Matrix3d::Identity() * noise_.acc_w * noise_.acc_w;
  sigma_w.block<3, 3>(3, 3) = Matrix3d::Identity() * noise_.gyr_w * noise_.gyr_w;

  const Matrix15x6d G0 = V.block<15, 6>(0, 0);   // reading at the step's start
  const Matrix15x6d G1 = V.block<15, 6>(0, 6);   // reading at the step's end
  const Matrix15x6d Gw = V.block<15, 6>(0, 12);  // bias random walk
  // The start reading was the end reading of the previous step, so its noise
  // is already correlated with the state error (cov_state_noise_).
  const Matrix15d cross = F * cov_state_noise_ * G0.transpose();
  covariance_ = F * covariance_ * F.transpose() + cross + cross.transpose() +
                G0 * sigma_n * G0.transpose() + G1 * sigma_n * G1.transpose() +
                Gw * sigma_w * Gw.transpose();
  cov_state_noise_ = G1 * sigma_n;
}

void Preintegration::repropagate(const Vector3d& ba, const Vector3d& bg) {
  ba_ = ba;
  bg_ = bg;
  delta_ = ImuDelta::start(samples_.front());
  covariance_.setZero();
  cov_state_noise_.setZero();
  for (size_t i = 1; i < samples_.size(); ++i) step(samples_[i]);
}

bool Preintegration::needsRepropagation(const Vector3d& ba, const Vector3d& bg,
                                        const BiasValidity& validity) const {
  return (ba - ba_).norm() > validity.max_dba || (bg - bg_).norm() > validity.max_dbg;
}

void Preintegration::corrected(const Vector3d& ba, const Vector3d& bg, Vector3d* alpha,
                               Vector3d* beta, Quaterniond* gamma) const {
  delta_.corrected(ba - ba_, bg - bg_, alpha, beta, gamma);
}

Vector15d Preintegration::residual(const NavState& x_i, const NavState& x_j,
                                   const Vector3d& g_w) const {
  Vector3d alpha, beta;
  Quaterniond gamma;
  corrected(x_i.ba, x_i.bg, &alpha, &beta, &gamma);
  const double dt = delta_.dt;
  const Quaterniond q_b_w_i = x_i.q_w_b.conjugate();
  Vector15d r;
  r.segment<3>(kP) =
      q_b_w_i * (0.5 * g_w * dt * dt + x_j.p_w_b - x_i.p_w_b - x_i.v_w_b * dt) - alpha;
  r.segment<3>(kTheta) = math::logQuat(gamma.conjugate() * (q_b_w_i * x_j.q_w_b));
  r.segment<3>(kV) = q_b_w_i * (g_w * dt + x_j.v_w_b - x_i.v_w_b) - beta;
  r.segment<3>(kBa) = x_j.ba - x_i.ba;
  r.segment<3>(kBg) = x_j.bg - x_i.bg;
  return r;
}

}  // namespace td_vio
