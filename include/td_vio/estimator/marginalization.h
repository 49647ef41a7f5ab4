#pragma once
// Marginalisation of window states into a Gaussian prior by the Schur
// complement (VINS-Mono's scheme). Factors touching the states to drop are
// linearised at the current values; the dropped blocks are eliminated and the
// remaining information becomes a linear prior on the kept blocks.

#include "td_vio/estimator/parameter_blocks.h"

#include <ceres/cost_function.h>
#include <ceres/loss_function.h>

#include <Eigen/Core>

#include <map>
#include <memory>
#include <set>
#include <vector>

namespace td_vio {

class Marginalization {
 public:
  // Takes the cost function; the loss stays owned by the caller until
  // marginalize() returns.
  void addFactor(std::unique_ptr<ceres::CostFunction> cost, const ceres::LossFunction* loss,
                 const std::vector<double*>& blocks, const std::set<double*>& drop);

  // Linearises and eliminates (tangent sizes by parameter_blocks.h).
  // Returns false when nothing is kept.
  bool marginalize();

  const std::vector<double*>& keptBlocks() const { return kept_; }
  const std::vector<int>& keptSizes() const { return kept_sizes_; }
  const std::vector<Eigen::VectorXd>& linearisationPoint() const { return x0_; }
  const Eigen::MatrixXd& jacobian() const { return J_; }
  const Eigen::VectorXd& residual() const { return r_; }
  bool involves(const double* block) const;

 private:
  struct Factor {
    std::shared_ptr<ceres::CostFunction> cost;
    const ceres::LossFunction* loss;
    std::vector<double*> blocks;
    std::set<double*> drop;
  };
  // The blocks of the factors: tangent sizes, which are dropped and kept,
  // and each one's first row in the normal equations (dropped ones first).
  struct BlockIndex {
    std::map<double*, int> size_of;
    std::vector<double*> dropped, kept;
    std::set<double*> drop_all;
    std::map<double*, int> index;
    int m = 0;  // dropped tangent coordinates
    int n = 0;  // kept tangent coordinates
  };
  BlockIndex indexBlocks() const;
  // Eliminates the dropped blocks that meet no other dropped block, one by
  // one, and removes them from H, g and x.
  void eliminateSeparately(BlockIndex* x, Eigen::MatrixXd* H, Eigen::VectorXd* g) const;

  std::vector<Factor> factors_;
  std::vector<double*> kept_;
  std::vector<int> kept_sizes_;
  std::vector<Eigen::VectorXd> x0_;
  Eigen::MatrixXd J_;
  Eigen::VectorXd r_;
};

// The prior: r = r0 + J (x - x0), with x - x0 on the pose manifold.
class MarginalizationFactor : public ceres::CostFunction {
 public:
  explicit MarginalizationFactor(std::shared_ptr<const Marginalization> m);
  bool Evaluate(double const* const* parameters, double* residuals, double** jacobians) const override;
  const Marginalization& info() const { return *m_; }

 private:
  std::shared_ptr<const Marginalization> m_;
};


}  // namespace td_vio
