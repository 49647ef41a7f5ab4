#include "td_vio/estimator/imu_factor.h"

#include "td_vio/estimator/parameter_blocks.h"
#include "td_vio/math/so3.h"

#include <Eigen/Cholesky>

namespace td_vio {

using Eigen::Matrix3d;
using Eigen::Quaterniond;
using Eigen::Vector3d;

namespace {

// Tangent-space Jacobian (15 columns: p, theta, v, ba, bg) into the ambient
// columns of a frame block (11; q.w and td zero) and a bias block (6).
void scatter(const Matrix15d& J, double* pose_vel, double* bias) {
  if (pose_vel) {
    Eigen::Map<Eigen::Matrix<double, 15, 11, Eigen::RowMajor>> A(pose_vel);
    A.leftCols<6>() = J.leftCols<6>();
    A.col(6).setZero();
    A.middleCols<3>(kFrameV) = J.middleCols<3>(kV);
    A.col(kFrameTd).setZero();
  }
  if (bias) {
    Eigen::Map<Eigen::Matrix<double, 15, 6, Eigen::RowMajor>> B(bias);
    B = J.rightCols<6>();
  }
}

}  // namespace

ImuFactor::ImuFactor(std::shared_ptr<const Preintegration> pre, const Vector3d& g_w)
    : pre_(std::move(pre)), g_w_(g_w) {
  // sqrt_info^T sqrt_info = P^-1. A tiny diagonal keeps P invertible when the
  // bias walk is zero.
  Matrix15d P = pre_->covariance() + Matrix15d::Identity() * 1e-14;
  sqrt_info_ = Eigen::LLT<Matrix15d>(P.inverse()).matrixL().transpose();
}

bool ImuFactor::Evaluate(double const* const* parameters, double* residuals, double** jacobians) const {
  const double* xi = parameters[0];
  const double* bi = parameters[1];
  const double* xj = parameters[2];
  const double* bj = parameters[3];
  const Vector3d p_i = posePosition(xi);
  const Quaterniond q_i = poseRotation(xi).normalized();
  const Vector3d p_j = posePosition(xj);
  const Quaterniond q_j = poseRotation(xj).normalized();
  const Vector3d v_i(xi + kFrameV), ba_i(bi + kBiasA), bg_i(bi + kBiasG);
  const Vector3d v_j(xj + kFrameV), ba_j(bj + kBiasA), bg_j(bj + kBiasG);

  const ImuDelta& d = pre_->delta();
  const double dt = d.dt;
  const Vector3d dba = ba_i - pre_->linearisedBa(), dbg = bg_i - pre_->linearisedBg();
  Vector3d alpha, beta;
  Quaterniond gamma;
  d.corrected(dba, dbg, &alpha, &beta, &gamma);

  const Matrix3d R_i_T = q_i.toRotationMatrix().transpose();
  const Vector3d dp_w = p_j - p_i - v_i * dt + 0.5 * g_w_ * dt * dt;
  const Vector3d dv_w = v_j - v_i + g_w_ * dt;
  const Quaterniond E = gamma.conjugate() * (q_i.conjugate() * q_j);
  Eigen::Map<Vector15d> r(residuals);
  r.segment<3>(kP) = R_i_T * dp_w - alpha;
  r.segment<3>(kTheta) = math::logQuat(E);
  r.segment<3>(kV) = R_i_T * dv_w - beta;
  r.segment<3>(kBa) = ba_j - ba_i;
  r.segment<3>(kBg) = bg_j - bg_i;
  const Vector3d r_theta = r.segment<3>(kTheta);
  r = sqrt_info_ * r;

  if (!jacobians) return true;
  const Matrix3d Jr_inv = math::rightJacobianInverse(r_theta);
  const Matrix3d R_ij = R_i_T * q_j.toRotationMatrix();

  if (jacobians[0] || jacobians[1]) {
    Matrix15d J = Matrix15d::Zero();  // tangent columns [p, theta, v, ba, bg] of frame i
    J.block<3, 3>(kP, kP) = -R_i_T;
    J.block<3, 3>(kP, kTheta) = math::skew(R_i_T * dp_w);
    J.block<3, 3>(kP, kV) = -R_i_T * dt;
    J.block<3, 3>(kP, kBa) = -d.J_bias.block<3, 3>(kP, 0);
    J.block<3, 3>(kP, kBg) = -d.J_bias.block<3, 3>(kP, 3);
    J.block<3, 3>(kTheta, kTheta) = -Jr_inv * R_ij.transpose();
    // gamma_c = gamma * Exp(J_theta_bg * dbg): its change moves E on the left.
    const Matrix3d& J_theta_bg = d.J_bias.block<3, 3>(kTheta, 3);
    J.block<3, 3>(kTheta, kBg) =
        -Jr_inv * E.toRotationMatrix().transpose() * math::rightJacobian(J_theta_bg * dbg) * J_theta_bg;
    J.block<3, 3>(kV, kTheta) = math::skew(R_i_T * dv_w);
    J.block<3, 3>(kV, kV) = -R_i_T;
    J.block<3, 3>(kV, kBa) = -d.J_bias.block<3, 3>(kV, 0);
    J.block<3, 3>(kV, kBg) = -d.J_bias.block<3, 3>(kV, 3);
    J.block<3, 3>(kBa, kBa) = -Matrix3d::Identity();
    J.block<3, 3>(kBg, kBg) = -Matrix3d::Identity();
    scatter(sqrt_info_ * J, jacobians[0], jacobians[1]);
  }
  if (jacobians[2] || jacobians[3]) {
    Matrix15d J = Matrix15d::Zero();
    J.block<3, 3>(kP, kP) = R_i_T;
    J.block<3, 3>(kTheta, kTheta) = Jr_inv;
    J.block<3, 3>(kV, kV) = R_i_T;
    J.block<3, 3>(kBa, kBa) = Matrix3d::Identity();
    J.block<3, 3>(kBg, kBg) = Matrix3d::Identity();
    scatter(sqrt_info_ * J, jacobians[2], jacobians[3]);
  }
  return true;
}

}  // namespace td_vio
