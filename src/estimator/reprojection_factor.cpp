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
  R_b_w = state.q_w_b.toRotationMatrix().transpose();
}

ReprojectionFactor::ReprojectionFactor(const Eigen::Vector2d& xy, std::shared_ptr<const FramePropagation> frame,
                                       double sqrt_info)
    : xy_(xy), frame_(std::move(frame)), sqrt_info_(sqrt_info) {}

bool ReprojectionFactor::Evaluate(double const* const* parameters, double* residuals, double** jacobians) const {
  const PropagatedState& s = frame_->state;
  const Vector3d p_b_c = posePosition(parameters[1]);
  const Quaterniond q_b_c = poseRotation(parameters[1]).normalized();
  Eigen::Map<const Vector3d> p_w_f(parameters[2]);

  const Matrix3d& R_b_w = frame_->R_b_w;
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
  const double inv_z = 1.0 / z;
  r = sqrt_info_ * (f_c.head<2>() * inv_z - xy_);
  if (!jacobians) return true;

  // d r / d f_c, then through the camera: d f_c = R_c_b (d f_b), and
  // d f_b = -R_b_w d p_prop + [f_b]x d theta_prop + R_b_w d p_w_f.
  Eigen::Matrix<double, 2, 3> J_proj;
  J_proj << inv_z, 0.0, -f_c.x() * inv_z * inv_z, 0.0, inv_z, -f_c.y() * inv_z * inv_z;
  J_proj *= sqrt_info_;
  const Eigen::Matrix<double, 2, 3> J_fb = J_proj.lazyProduct(R_c_b);
  const Eigen::Matrix<double, 2, 3> J_pw = J_fb.lazyProduct(R_b_w);  // = d r / d p_w_f = -d r / d p_prop

  if (jacobians[0]) {
    // Propagated p and theta w.r.t. the frame's tangent [dp, dtheta, dv] and td.
    const Eigen::Matrix<double, 2, 3> J_th = J_fb.lazyProduct(math::skew(f_b));
    Eigen::Map<Eigen::Matrix<double, 2, 11, Eigen::RowMajor>> J(jacobians[0]);
    const Eigen::Matrix<double, 2, 9> J9 =
        J_th.lazyProduct(s.J_state.block<3, 9>(3, 0)) - J_pw.lazyProduct(s.J_state.block<3, 9>(0, 0));
    J.leftCols<6>() = J9.leftCols<6>();
    J.col(6).setZero();
    J.middleCols<3>(kFrameV) = J9.rightCols<3>();
    J.col(kFrameTd) = J_th * s.J_td.segment<3>(3) - J_pw * s.J_td.segment<3>(0);
  }
  if (jacobians[1]) {
    Eigen::Map<Eigen::Matrix<double, 2, 7, Eigen::RowMajor>> J(jacobians[1]);
    J.col(6).setZero();
    J.leftCols<3>() = -J_fb;
    J.middleCols<3>(3) = J_proj.lazyProduct(math::skew(f_c));
  }
  if (jacobians[2]) {
    Eigen::Map<Eigen::Matrix<double, 2, 3, Eigen::RowMajor>> J(jacobians[2]);
    J = J_pw;
  }
  return true;
}

}  // namespace td_vio
