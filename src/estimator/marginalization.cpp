#include "td_vio/estimator/marginalization.h"

#include "td_vio/estimator/parameter_blocks.h"

#include <Eigen/Eigenvalues>

#include <algorithm>

namespace td_vio {

void Marginalization::addFactor(std::unique_ptr<ceres::CostFunction> cost, const ceres::LossFunction* loss,
                                const std::vector<double*>& blocks, const std::set<double*>& drop) {
  factors_.push_back({std::shared_ptr<ceres::CostFunction>(std::move(cost)), loss, blocks, drop});
}

bool Marginalization::involves(const double* block) const {
  return std::find(kept_.begin(), kept_.end(), block) != kept_.end();
}


bool Marginalization::marginalize() {
  // Index the blocks: dropped ones first, then kept, in tangent coordinates.
  std::map<double*, int> size_of;
  std::vector<double*> dropped, kept;
  for (const Factor& f : factors_) {
    const std::vector<int32_t>& sizes = f.cost->parameter_block_sizes();
    for (size_t i = 0; i < f.blocks.size(); ++i) {
      double* b = f.blocks[i];
      if (size_of.count(b)) continue;
      size_of[b] = sizes[i];
      (f.drop.count(b) ? dropped : kept).push_back(b);
    }
  }
  // A block dropped by any factor is dropped everywhere.
  std::set<double*> drop_all;
  for (const Factor& f : factors_) drop_all.insert(f.drop.begin(), f.drop.end());
  kept.erase(std::remove_if(kept.begin(), kept.end(), [&](double* b) { return drop_all.count(b) > 0; }), kept.end());
  for (double* b : drop_all)
    if (size_of.count(b) && std::find(dropped.begin(), dropped.end(), b) == dropped.end()) dropped.push_back(b);

  std::map<double*, int> index;
  int m = 0;
  for (double* b : dropped) {
    index[b] = m;
    m += tangentSize(size_of[b]);
  }
  int n = 0;
  for (double* b : kept) {
    index[b] = m + n;
    n += tangentSize(size_of[b]);
  }
  if (n == 0) return false;

  Eigen::MatrixXd H = Eigen::MatrixXd::Zero(m + n, m + n);
  Eigen::VectorXd g = Eigen::VectorXd::Zero(m + n);
  for (const Factor& f : factors_) {
    const std::vector<int32_t>& sizes = f.cost->parameter_block_sizes();
    const int nr = f.cost->num_residuals();
    Eigen::VectorXd r(nr);
    std::vector<Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>> J(f.blocks.size());
    std::vector<double*> jac_ptrs(f.blocks.size());
    for (size_t i = 0; i < f.blocks.size(); ++i) {
      J[i].resize(nr, sizes[i]);
      jac_ptrs[i] = J[i].data();
    }
    std::vector<const double*> params(f.blocks.begin(), f.blocks.end());
    if (!f.cost->Evaluate(params.data(), r.data(), jac_ptrs.data())) continue;
    if (f.loss) {
      // Robust loss as a reweighting of residual and Jacobian (Triggs correction).
      double rho[3];
      const double sq = r.squaredNorm();
      f.loss->Evaluate(sq, rho);
      const double sqrt_rho1 = std::sqrt(std::max(rho[1], 0.0));
      double residual_scale, alpha_sq;
      if (sq == 0.0 || rho[2] <= 0.0) {
        residual_scale = sqrt_rho1;
        alpha_sq = 0.0;
      } else {
        const double D = 1.0 + 2.0 * sq * rho[2] / rho[1];
        const double alpha = 1.0 - std::sqrt(std::max(D, 0.0));
        residual_scale = sqrt_rho1 / (1 - alpha);
        alpha_sq = alpha / sq;
      }
      for (size_t i = 0; i < f.blocks.size(); ++i)
        J[i] = sqrt_rho1 * (J[i] - alpha_sq * r * (r.transpose() * J[i]));
      r *= residual_scale;
    }
    for (size_t i = 0; i < f.blocks.size(); ++i) {
      const int ti = tangentSize(sizes[i]);
      Eigen::MatrixXd Ji(nr, ti);
      for (int c = 0; c < ti; ++c) Ji.col(c) = J[i].col(ambientColumn(sizes[i], c));
      const int ii = index[f.blocks[i]];
      for (size_t j = i; j < f.blocks.size(); ++j) {
        const int tj = tangentSize(sizes[j]);
        Eigen::MatrixXd Jj(nr, tj);
        for (int c = 0; c < tj; ++c) Jj.col(c) = J[j].col(ambientColumn(sizes[j], c));
        const int jj = index[f.blocks[j]];
        const Eigen::MatrixXd Hij = Ji.transpose() * Jj;
        H.block(ii, jj, ti, tj) += Hij;
        if (j != i) H.block(jj, ii, tj, ti) += Hij.transpose();
      }
      g.segment(ii, ti) += Ji.transpose() * r;
    }
  }

  // Schur complement onto the kept blocks.
  Eigen::MatrixXd A = H.bottomRightCorner(n, n);
  Eigen::VectorXd b = g.tail(n);
  if (m > 0) {
    const Eigen::MatrixXd Hmm = 0.5 * (H.topLeftCorner(m, m) + H.topLeftCorner(m, m).transpose());
    Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(Hmm);
    const Eigen::VectorXd inv = (es.eigenvalues().array() > 1e-8).select(es.eigenvalues().array().inverse(), 0);
    const Eigen::MatrixXd Hmm_inv = es.eigenvectors() * inv.asDiagonal() * es.eigenvectors().transpose();
    const Eigen::MatrixXd Hrm = H.bottomLeftCorner(n, m);
    A -= Hrm * Hmm_inv * Hrm.transpose();
    b -= Hrm * Hmm_inv * g.head(m);
  }
  // A = J^T J with J = sqrt(S) V^T; r0 chosen so that J^T r0 = b.
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(0.5 * (A + A.transpose()));
  const double eps = 1e-8;
  const Eigen::VectorXd S = (es.eigenvalues().array() > eps).select(es.eigenvalues().array(), 0);
  const Eigen::VectorXd S_inv = (es.eigenvalues().array() > eps).select(es.eigenvalues().array().inverse(), 0);
  J_ = S.cwiseSqrt().asDiagonal() * es.eigenvectors().transpose();
  r_ = S_inv.cwiseSqrt().asDiagonal() * es.eigenvectors().transpose() * b;

  kept_ = kept;
  kept_sizes_.clear();
  x0_.clear();
  for (double* blk : kept) {
    kept_sizes_.push_back(size_of[blk]);
    x0_.push_back(Eigen::Map<const Eigen::VectorXd>(blk, size_of[blk]));
  }
  factors_.clear();
  return true;
}

MarginalizationFactor::MarginalizationFactor(std::shared_ptr<const Marginalization> m) : m_(std::move(m)) {
  for (int s : m_->keptSizes()) mutable_parameter_block_sizes()->push_back(s);
  set_num_residuals(static_cast<int>(m_->residual().size()));
}

bool MarginalizationFactor::Evaluate(double const* const* parameters, double* residuals, double** jacobians) const {
  const int nr = static_cast<int>(m_->residual().size());
  Eigen::VectorXd dx(m_->jacobian().cols());
  int offset = 0;
  for (size_t i = 0; i < m_->keptSizes().size(); ++i) {
    const int s = m_->keptSizes()[i];
    blockMinus(parameters[i], m_->linearisationPoint()[i].data(), s, dx.data() + offset);
    offset += tangentSize(s);
  }
  Eigen::Map<Eigen::VectorXd>(residuals, nr) = m_->residual() + m_->jacobian() * dx;
  if (jacobians) {
    offset = 0;
    for (size_t i = 0; i < m_->keptSizes().size(); ++i) {
      const int s = m_->keptSizes()[i], t = tangentSize(s);
      if (jacobians[i]) {
        Eigen::Map<Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>> J(jacobians[i], nr, s);
        J.setZero();
        for (int c = 0; c < t; ++c) J.col(ambientColumn(s, c)) = m_->jacobian().col(offset + c);
      }
      offset += t;
    }
  }
  return true;
}

}  // namespace td_vio
