#pragma once
// Priors on one frame block [p, q, v, td] (parameter_blocks.h) that seed or
// extend the marginalisation prior: the time offset of a frame, the
// accelerometer bias, a velocity of zero at rest, and the gauge of
// visual-inertial odometry (position and yaw) at the first window frame.

#include "td_vio/estimator/parameter_blocks.h"
#include "td_vio/math/so3.h"

#include <ceres/sized_cost_function.h>

#include <algorithm>

namespace td_vio {

// (td_k - mean) / sigma on the td entry of a frame block.
class FrameTdPrior : public ceres::SizedCostFunction<1, kFrameSize> {
 public:
  FrameTdPrior(double mean, double sigma) : mean_(mean), w_(1.0 / sigma) {}
  bool Evaluate(double const* const* p, double* r, double** J) const override {
    r[0] = w_ * (p[0][kFrameTd] - mean_);
    if (J && J[0]) {
      std::fill(J[0], J[0] + kFrameSize, 0.0);
      J[0][kFrameTd] = w_;
    }
    return true;
  }

 private:
  double mean_, w_;
};

// (x - mean) / sigma on three consecutive entries of a parameter block of
// kBlock values starting at kOffset (no manifold there: the Jacobian is the
// identity over sigma).
template <int kBlock, int kOffset>
class Vector3Prior : public ceres::SizedCostFunction<3, kBlock> {
 public:
  Vector3Prior(const Eigen::Vector3d& mean, double sigma) : mean_(mean), w_(1.0 / sigma) {}
  bool Evaluate(double const* const* p, double* r, double** J) const override {
    Eigen::Map<Eigen::Vector3d>{r} = w_ * (Eigen::Vector3d(p[0] + kOffset) - mean_);
    if (J && J[0]) {
      Eigen::Map<Eigen::Matrix<double, 3, kBlock, Eigen::RowMajor>> Jm(J[0]);
      Jm.setZero();
      Jm.template block<3, 3>(0, kOffset) = w_ * Eigen::Matrix3d::Identity();
    }
    return true;
  }

 private:
  Eigen::Vector3d mean_;
  double w_;
};

// The accelerometer bias near ba0 (the sensor's turn-on bias spread):
// without it a window with little rotation can trade an attitude error for
// a bias, the two being indistinguishable until the body turns.
using AccBiasPrior = Vector3Prior<kBiasSize, kBiasA>;
// The gyroscope bias where it was measured (at rest, the mean rate).
using GyroBiasPrior = Vector3Prior<kBiasSize, kBiasG>;

// The velocity of a frame block at zero: the body at rest (the images stand
// still), which the IMU alone cannot tell from a slow drift.
class ZeroVelocityPrior : public Vector3Prior<kFrameSize, kFrameV> {
 public:
  explicit ZeroVelocityPrior(double sigma) : Vector3Prior(Eigen::Vector3d::Zero(), sigma) {}
};

// The gauge (position and yaw, unobservable) held at a frame's values x0:
// r = [(p - p0) / sigma_p, z_w . R0 log(q0^-1 q) / sigma_yaw], the yaw being
// the world-z component of the rotation from q0 to q. Jacobians w.r.t. the
// frame's right perturbation.
class FrameGaugePrior : public ceres::SizedCostFunction<4, kFrameSize> {
 public:
  FrameGaugePrior(const double* x0, double sigma_p, double sigma_yaw)
      : p0_(x0 + kFrameP), q0_(Eigen::Map<const Eigen::Quaterniond>(x0 + kFrameQ).normalized()),
        w_p_(1.0 / sigma_p), w_yaw_(1.0 / sigma_yaw) {}
  bool Evaluate(double const* const* p, double* r, double** J) const override {
    const Eigen::Vector3d dtheta =
        math::logQuat(q0_.conjugate() * Eigen::Map<const Eigen::Quaterniond>(p[0] + kFrameQ).normalized());
    const Eigen::RowVector3d yaw_row = q0_.toRotationMatrix().row(2);  // world z of a rotation in q0's frame
    Eigen::Map<Eigen::Vector3d>{r} = w_p_ * (Eigen::Vector3d(p[0] + kFrameP) - p0_);
    r[3] = w_yaw_ * yaw_row.dot(dtheta);
    if (J && J[0]) {
      Eigen::Map<Eigen::Matrix<double, 4, kFrameSize, Eigen::RowMajor>> Jm(J[0]);
      Jm.setZero();
      Jm.block<3, 3>(0, kFrameP) = w_p_ * Eigen::Matrix3d::Identity();
      // d log(q0^-1 q exp(d)) / dd = Jr^-1; the identity at q = q0.
      Jm.block<1, 3>(3, kFrameQ) = w_yaw_ * yaw_row * math::rightJacobianInverse(dtheta);
    }
    return true;
  }

 private:
  Eigen::Vector3d p0_;
  Eigen::Quaterniond q0_;
  double w_p_, w_yaw_;
};

}  // namespace td_vio
