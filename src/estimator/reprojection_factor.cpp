#include "td_vio/estimator/reprojection_factor.h"

#include "td_vio/estimator/parameter_blocks.h"
#include "td_vio/math/so3.h"

#include <algorithm>

namespace td_vio {

using Eigen::Matrix3d;
using Eigen::Quaterniond;
using Eigen::Vector3d;

void FramePropagation::update(const double* s, const double* b, const Vector3d& g_w) {
  const double* td = s + kFrameTd;
  NavState x;
  x.p_w_b = posePosition(s);
  x.q_w_b = poseRotation(s).normalized();
  x.v_w_b = Vector3d(s + kFrameV);
  x.ba = Vector3d(b + kBiasA);
  x.bg = Vector3d(b + kBiasG);
  // An offset the solver pushes past the cached readings is held at their
  // edge for this evaluation (the window rebuilds the cache between solves).
  const double t_k = cache->frameTime();
  const double margin = 1e-4;
  const double td_safe = std::min(std::max(*td, cache->firstTime() - t_k + margin), cache->lastTime() - t_k - margin);
  state = cache->propagate(x, td_safe, g_w);
}

ReprojectionFactor::ReprojectionFactor(const Eigen::Vector2d& xy, std::shared_ptr<const FramePropagation> frame,
                                       double sqrt_info)
    : xy_(xy), frame_(std::move(frame)), sqrt_info_(sqrt_info) {}

bool ReprojectionFactor::Evaluate(double const* const* parameters, double* residuals, double** jacobians) const {
  const PropagatedState& s = frame_->state;
  const Vector3d p_b_c = posePosition(parameters[1]);
  const Quaterniond q_b_c = poseRotation(parameters[1]).normalized();
  Eigen::Map<const Vector3d> p_w_f(parameters[2]);

  const Matrix3d R_b_w = s.q_w_b.toRotationMatrix().transpose();
  const Matrix3d R_c_b = q_b_c.toRotationMatrix().transpose();
  const Vector3d f_b = R_b_w * (p_w_f - s.p_w_b);
  const Vector3d f_c = R_c_b * (f_b - p_b_c);
  Eigen::Map<Eigen::Vector2d> r(residuals);
  const double z = f_c.z();
  if (!(std::abs(z) > 1e-9)) {
    r.setZero();
    if (jacobians) {
      const int sizes[3] = {11, 7, 3};
      for (int i = 0; i < 3; ++i)
        if (jacobians[i]) std::fill(jacobians[i], jacobians[i] + 2 * sizes[i], 0.0);
    }
    return true;
  }
  r = sqrt_info_ * (f_c.head<2>() / z - xy_);
  if (!jacobians) return true;

  Eigen::Matrix<double, 2, 3> J_proj;
  J_proj << 1.0 / z, 0.0, -f_c.x() / (z * z), 0.0, 1.0 / z, -f_c.y() / (z * z);
  J_proj *= sqrt_info_;
  // d f_c / d (propagated p, theta, v): v does not enter.
  Eigen::Matrix<double, 3, 9> J_fc_prop = Eigen::Matrix<double, 3, 9>::Zero();
  J_fc_prop.block<3, 3>(0, 0) = -R_c_b * R_b_w;
  J_fc_prop.block<3, 3>(0, 3) = R_c_b * math::skew(f_b);
  const Eigen::Matrix<double, 2, 9> J_r_prop = J_proj * J_fc_prop;

  if (jacobians[0]) {
    const Eigen::Matrix<double, 2, 9> J_r_state = J_r_prop * s.J_state.leftCols<9>();  // p, theta, v
    Eigen::Map<Eigen::Matrix<double, 2, 11, Eigen::RowMajor>> J(jacobians[0]);
    J.leftCols<6>() = J_r_state.leftCols<6>();
    J.col(6).setZero();
    J.middleCols<3>(kFrameV) = J_r_state.rightCols<3>();
    J.col(kFrameTd) = J_r_prop * s.J_td;
  }
  if (jacobians[1]) {
    Eigen::Map<Eigen::Matrix<double, 2, 7, Eigen::RowMajor>> J(jacobians[1]);
    J.setZero();
    J.leftCols<3>() = J_proj * (-R_c_b);
    J.middleCols<3>(3) = J_proj * math::skew(f_c);
  }
  if (jacobians[2]) {
    Eigen::Map<Eigen::Matrix<double, 2, 3, Eigen::RowMajor>> J(jacobians[2]);
    J = J_proj * R_c_b * R_b_w;
  }
  return true;
}

}  // namespace td_vio
