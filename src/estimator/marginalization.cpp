#include "td_vio/estimator/marginalization.h"

#include "td_vio/estimator/parameter_blocks.h"

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>

#include <algorithm>
#include <cmath>
#include <map>
#include <set>

namespace td_vio {

void Marginalization::addFactor(std::unique_ptr<ceres::CostFunction> cost, const ceres::LossFunction* loss,
                                const std::vector<double*>& blocks, const std::set<double*>& drop) {
  factors_.push_back({std::shared_ptr<ceres::CostFunction>(std::move(cost)), loss, blocks, drop});
}

bool Marginalization::involves(const double* block) const {
  return std::find(kept_.begin(), kept_.end(), block) != kept_.end();
}


namespace {

using RowMajorMatrix = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

// Pseudo-inverse of the symmetric part of H: directions without information
// (eigenvalues up to 1e-8) are left out instead of blowing up.
Eigen::MatrixXd symmetricPseudoInverse(const Eigen::MatrixXd& H) {
  const Eigen::MatrixXd H_sym = 0.5 * (H + H.transpose());
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(H_sym);
  const Eigen::VectorXd inv = (es.eigenvalues().array() > 1e-8).select(es.eigenvalues().array().inverse(), 0);
  return es.eigenvectors() * inv.asDiagonal() * es.eigenvectors().transpose();
}

// Robust loss as a reweighting of residual and Jacobian (Triggs correction).
void applyRobustLoss(const ceres::LossFunction& loss, Eigen::VectorXd* r, std::vector<RowMajorMatrix>* J) {
  double rho[3];
  const double sq = r->squaredNorm();
  loss.Evaluate(sq, rho);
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
  for (RowMajorMatrix& Ji : *J) Ji = sqrt_rho1 * (Ji - alpha_sq * *r * (r->transpose() * Ji));
  *r *= residual_scale;
}

// Adds one factor's J^T J and J^T r, in tangent coordinates, at the blocks'
// rows in H and g. A factor that cannot be evaluated adds nothing.
void addToNormalEquations(const ceres::CostFunction& cost, const ceres::LossFunction* loss,
                          const std::vector<double*>& blocks, const std::map<double*, int>& index, Eigen::MatrixXd* H,
                          Eigen::VectorXd* g) {
  const std::vector<int32_t>& sizes = cost.parameter_block_sizes();
  const int nr = cost.num_residuals();
  Eigen::VectorXd r(nr);
  std::vector<RowMajorMatrix> J(blocks.size());
  std::vector<double*> jac_ptrs(blocks.size());
  for (size_t i = 0; i < blocks.size(); ++i) {
    J[i].resize(nr, sizes[i]);
    jac_ptrs[i] = J[i].data();
  }
  std::vector<const double*> params(blocks.begin(), blocks.end());
  if (!cost.Evaluate(params.data(), r.data(), jac_ptrs.data())) return;
  if (loss) applyRobustLoss(*loss, &r, &J);
  for (size_t i = 0; i < blocks.size(); ++i) {
    const int ti = tangentSize(sizes[i]);
    Eigen::MatrixXd Ji(nr, ti);
    for (int c = 0; c < ti; ++c) Ji.col(c) = J[i].col(ambientColumn(sizes[i], c));
    const int ii = index.at(blocks[i]);
    for (size_t j = i; j < blocks.size(); ++j) {
      const int tj = tangentSize(sizes[j]);
      Eigen::MatrixXd Jj(nr, tj);
      for (int c = 0; c < tj; ++c) Jj.col(c) = J[j].col(ambientColumn(sizes[j], c));
      const int jj = index.at(blocks[j]);
      const Eigen::MatrixXd Hij = Ji.transpose() * Jj;
      H->block(ii, jj, ti, tj) += Hij;
      if (j != i) H->block(jj, ii, tj, ti) += Hij.transpose();
    }
    g->segment(ii, ti) += Ji.transpose() * r;
  }
}

// The prior's J and r0 with J^T J = A and J^T r0 = b, from a pivoted
// Cholesky factor A = P^T L D L^T P (J = sqrt(D) L^T P): A is only
// semi-definite (a frame that the prior meets only through landmarks holds
// no information on its velocity at td 0), and pivots below eps are the
// directions without information. Rounding leaves such pivots slightly
// negative (Eigen then reports a numerical issue); they are zeroed too. The
// eigen-decomposition gives the same at about ten times the cost; it stays
// for a factor that is not finite.
void factorInformation(const Eigen::MatrixXd& A, const Eigen::VectorXd& b, Eigen::MatrixXd* J, Eigen::VectorXd* r) {
  const double eps = 1e-8;
  const Eigen::MatrixXd A_sym = 0.5 * (A + A.transpose());
  Eigen::LDLT<Eigen::MatrixXd> ldlt(A_sym);
  if (ldlt.matrixLDLT().allFinite()) {
    const Eigen::VectorXd d = ldlt.vectorD();
    const Eigen::VectorXd d_sqrt = (d.array() > eps).select(d.array().sqrt(), 0);
    const Eigen::VectorXd d_isqrt = (d.array() > eps).select(d.array().sqrt().inverse(), 0);
    const Eigen::MatrixXd PtL = ldlt.transpositionsP().transpose() * Eigen::MatrixXd(ldlt.matrixL());
    *J = d_sqrt.asDiagonal() * PtL.transpose();
    const Eigen::VectorXd Pb = ldlt.transpositionsP() * b;
    *r = d_isqrt.asDiagonal() * ldlt.matrixL().solve(Pb);
  } else {
    Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(A_sym);
    const Eigen::VectorXd S = (es.eigenvalues().array() > eps).select(es.eigenvalues().array(), 0);
    const Eigen::VectorXd S_inv = (es.eigenvalues().array() > eps).select(es.eigenvalues().array().inverse(), 0);
    *J = S.cwiseSqrt().asDiagonal() * es.eigenvectors().transpose();
    *r = S_inv.cwiseSqrt().asDiagonal() * es.eigenvectors().transpose() * b;
  }
}

}  // namespace

Marginalization::BlockIndex Marginalization::indexBlocks() const {
  // Dropped blocks first, then kept, in tangent coordinates.
  BlockIndex x;
  for (const Factor& f : factors_) {
    const std::vector<int32_t>& sizes = f.cost->parameter_block_sizes();
    for (size_t i = 0; i < f.blocks.size(); ++i) {
      double* b = f.blocks[i];
      if (x.size_of.count(b)) continue;
      x.size_of[b] = sizes[i];
      (f.drop.count(b) ? x.dropped : x.kept).push_back(b);
    }
  }
  // A block dropped by any factor is dropped everywhere.
  for (const Factor& f : factors_) x.drop_all.insert(f.drop.begin(), f.drop.end());
  x.kept.erase(std::remove_if(x.kept.begin(), x.kept.end(), [&](double* b) { return x.drop_all.count(b) > 0; }),
               x.kept.end());
  // In the factors' order, not the addresses': the elimination order below
  // follows this one, and addresses change from run to run.
  for (const Factor& f : factors_)
    for (double* b : f.blocks)
      if (x.drop_all.count(b) && std::find(x.dropped.begin(), x.dropped.end(), b) == x.dropped.end())
        x.dropped.push_back(b);
  for (double* b : x.dropped) {
    x.index[b] = x.m;
    x.m += tangentSize(x.size_of[b]);
  }
  for (double* b : x.kept) {
    x.index[b] = x.m + x.n;
    x.n += tangentSize(x.size_of[b]);
  }
  return x;
}

void Marginalization::eliminateSeparately(BlockIndex* x, Eigen::MatrixXd* H, Eigen::VectorXd* g) const {
  // Dropped blocks that no factor ties to another of them (the landmarks of
  // tracks leaving with a frame: each meets only frames) are eliminated one
  // by one over the blocks they meet, so the cost grows with their number,
  // not its cube; the frame and whatever the old prior couples follow densely.
  std::map<double*, std::set<double*>> neighbours;  // blocks sharing a factor
  for (const Factor& f : factors_)
    for (double* b : f.blocks)
      if (x->drop_all.count(b)) neighbours[b].insert(f.blocks.begin(), f.blocks.end());
  std::vector<double*> order(x->dropped);
  std::stable_sort(order.begin(), order.end(),
                   [&](double* a, double* b) { return neighbours[a].size() < neighbours[b].size(); });
  std::vector<double*> separate;  // in that order: their updates of H round in it
  std::set<double*> excluded;
  for (double* b : order) {
    if (excluded.count(b)) continue;
    separate.push_back(b);
    for (double* other : neighbours[b])
      if (other != b && x->drop_all.count(other)) excluded.insert(other);
  }
  if (separate.empty()) return;
  for (double* blk : separate) {
    const int bi = x->index[blk], t = tangentSize(x->size_of[blk]);
    const Eigen::MatrixXd Hbb_inv = symmetricPseudoInverse(H->block(bi, bi, t, t));
    std::vector<std::pair<int, int>> around;  // (index, tangent size) of the neighbours
    for (double* o : neighbours[blk])
      if (o != blk) around.emplace_back(x->index[o], tangentSize(x->size_of[o]));
    std::vector<Eigen::MatrixXd> K(around.size());  // H_ob Hbb^-1
    for (size_t i = 0; i < around.size(); ++i) K[i] = H->block(around[i].first, bi, around[i].second, t) * Hbb_inv;
    for (size_t i = 0; i < around.size(); ++i) {
      const auto [oi, ti] = around[i];
      for (size_t j = 0; j < around.size(); ++j) {
        const auto [oj, tj] = around[j];
        H->block(oi, oj, ti, tj).noalias() -= K[i] * H->block(bi, oj, t, tj);
      }
      g->segment(oi, ti).noalias() -= K[i] * g->segment(bi, t);
    }
  }
  // The eliminated rows and columns leave H and g; x->m counts the dropped
  // tangent coordinates still to eliminate.
  const int size = x->m + x->n;
  std::vector<int> rest;
  int m_rest = 0;
  std::vector<bool> eliminated(size, false);
  for (double* blk : separate)
    for (int c = 0; c < tangentSize(x->size_of[blk]); ++c) eliminated[x->index[blk] + c] = true;
  for (int i = 0; i < size; ++i)
    if (!eliminated[i]) {
      rest.push_back(i);
      m_rest += i < x->m ? 1 : 0;
    }
  Eigen::MatrixXd H_rest = (*H)(rest, rest);
  Eigen::VectorXd g_rest = (*g)(rest);
  *H = std::move(H_rest);
  *g = std::move(g_rest);
  x->m = m_rest;
}

bool Marginalization::marginalize() {
  BlockIndex x = indexBlocks();
  const int n = x.n;
  if (n == 0) return false;

  Eigen::MatrixXd H = Eigen::MatrixXd::Zero(x.m + n, x.m + n);
  Eigen::VectorXd g = Eigen::VectorXd::Zero(x.m + n);
  for (const Factor& f : factors_) addToNormalEquations(*f.cost, f.loss, f.blocks, x.index, &H, &g);
  eliminateSeparately(&x, &H, &g);

  // Schur complement onto the kept blocks.
  const int m = x.m;
  Eigen::MatrixXd A = H.bottomRightCorner(n, n);
  Eigen::VectorXd b = g.tail(n);
  if (m > 0) {
    const Eigen::MatrixXd Hmm_inv = symmetricPseudoInverse(H.topLeftCorner(m, m));
    const Eigen::MatrixXd Hrm = H.bottomLeftCorner(n, m);
    A -= Hrm * Hmm_inv * Hrm.transpose();
    b -= Hrm * Hmm_inv * g.head(m);
  }
  factorInformation(A, b, &J_, &r_);

  kept_ = x.kept;
  kept_sizes_.clear();
  x0_.clear();
  for (double* blk : x.kept) {
    kept_sizes_.push_back(x.size_of[blk]);
    x0_.push_back(Eigen::Map<const Eigen::VectorXd>(blk, x.size_of[blk]));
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
