#pragma once
// Visual residual at the corrected image time t_k + td_k (sections 4.1, 4.3):
// the landmark p_w_f projected with the body pose at t_k + td_k, which comes
// from IMU propagation of frame k's state (p, q, v, biases) over td_k.
// Blocks: frame k (pose, velocity, td_k), extrinsic (p_b_c, q_b_c), p_w_f. The biases
// enter the propagation at their current values without a Jacobian (the
// paper's 0_{3x6}: over |td| of 0.1 s their effect is below 0.5 td^2 |dba|).
//
// Landmarks are world points (as in the paper) rather than VINS-Mono's
// inverse depths: with a per-frame td an inverse depth would tie every
// observation to its anchor frame's pose, velocity and td as well, while a
// world point keeps each visual residual local to one frame, which the Schur
// complement handles at 3 parameters per landmark.

#include "td_vio/imu/propagation_cache.h"

#include <ceres/sized_cost_function.h>

#include <memory>

namespace td_vio {

// Frame k's propagated state for the current parameter values, written once
// per evaluation (EvaluationCallback) and read by all of the frame's residuals.
struct FramePropagation {
  std::shared_ptr<PropagationCache> cache;
  PropagatedState state;
  Eigen::Matrix3d R_b_w = Eigen::Matrix3d::Identity();  // state.q_w_b^-1, shared by the frame's residuals
  // Recomputes `state` from the parameter blocks' current values.
  void update(const double* frame, const double* bias, const Eigen::Vector3d& g_w);
};

class ReprojectionFactor : public ceres::SizedCostFunction<2, 11, 7, 3> {
 public:
  // xy: measured undistorted normalised coordinates; sqrt_info: 1/sigma on
  // the normalised plane (VINS-Mono: focal / 1.5 px).
  ReprojectionFactor(const Eigen::Vector2d& xy, std::shared_ptr<const FramePropagation> frame,
                     double sqrt_info);
  bool Evaluate(double const* const* parameters, double* residuals, double** jacobians) const override;

 private:
  Eigen::Vector2d xy_;
  std::shared_ptr<const FramePropagation> frame_;
  double sqrt_info_;
};

}  // namespace td_vio
