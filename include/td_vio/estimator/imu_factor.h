#pragma once
// Inertial residual of eq. (3) between consecutive window frames i and j,
// whitened by the preintegration covariance. Blocks: frame i (pose, velocity,
// td: no Jacobian on td), bias i, frame j, bias j. Jacobians are analytic, on the tangent spaces.

#include "td_vio/imu/preintegration.h"

#include <ceres/sized_cost_function.h>

#include <memory>

namespace td_vio {

class ImuFactor : public ceres::SizedCostFunction<15, 11, 6, 11, 6> {
 public:
  // The preintegration stays owned by the window; g_w = (0, 0, |g|).
  ImuFactor(std::shared_ptr<const Preintegration> pre, const Eigen::Vector3d& g_w);
  bool Evaluate(double const* const* parameters, double* residuals, double** jacobians) const override;

 private:
  std::shared_ptr<const Preintegration> pre_;
  Eigen::Vector3d g_w_;
  Matrix15d sqrt_info_;
};

}  // namespace td_vio
