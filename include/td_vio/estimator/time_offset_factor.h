#pragma once
// Gaussian random walk of the time offset between consecutive window frames
// (section 4.2): (td_j - td_i) / (sigma_o * sqrt(t_j - t_i)).

#include <ceres/sized_cost_function.h>

#include <algorithm>
#include <cmath>

namespace td_vio {

// Blocks: the two frames' blocks (td is their last entry).
class TimeOffsetFactor : public ceres::SizedCostFunction<1, 11, 11> {
 public:
  // dt: t_j - t_i [s]; sigma_o: random-walk density [s / sqrt(s)].
  TimeOffsetFactor(double dt, double sigma_o) : weight_(1.0 / (sigma_o * std::sqrt(std::max(dt, 1e-6)))) {}
  bool Evaluate(double const* const* parameters, double* residuals, double** jacobians) const override {
    residuals[0] = weight_ * (parameters[1][10] - parameters[0][10]);
    for (int i = 0; i < 2; ++i)
      if (jacobians && jacobians[i]) {
        std::fill(jacobians[i], jacobians[i] + 11, 0.0);
        jacobians[i][10] = i == 0 ? -weight_ : weight_;
      }
    return true;
  }

 private:
  double weight_;
};

// A prior on one scalar (td of the first frame, or a fixed value in "single td" mode).
class ScalarPriorFactor : public ceres::SizedCostFunction<1, 1> {
 public:
  ScalarPriorFactor(double mean, double sigma) : mean_(mean), weight_(1.0 / sigma) {}
  bool Evaluate(double const* const* parameters, double* residuals, double** jacobians) const override {
    residuals[0] = weight_ * (parameters[0][0] - mean_);
    if (jacobians && jacobians[0]) jacobians[0][0] = weight_;
    return true;
  }

 private:
  double mean_, weight_;
};

}  // namespace td_vio
