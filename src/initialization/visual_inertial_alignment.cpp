#include "td_vio/initialization/visual_inertial_alignment.h"

#include "td_vio/math/so3.h"

#include <Eigen/Cholesky>

#include <cmath>
#include <sstream>

namespace td_vio {

namespace {

// Scale is solved as s / 100 for a better conditioned system (as VINS-Mono).
constexpr double kScaleFactor = 100.0;

// Inverse of the [alpha, beta] block of the preintegration covariance, or the
// identity without weighting.
// var_alpha, var_beta: isotropic variance added for the visual part of the
// residuals (the SfM positions and rotations), 0 for the IMU alone.
Eigen::Matrix<double, 6, 6> pairWeight(const Preintegration& p, bool weighted, double var_alpha,
                                       double var_beta) {
  if (!weighted) return Eigen::Matrix<double, 6, 6>::Identity();
  const Matrix15d& C = p.covariance();
  Eigen::Matrix<double, 6, 6> S;
  const int idx[6] = {kP, kP + 1, kP + 2, kV, kV + 1, kV + 2};
  for (int i = 0; i < 6; ++i)
    for (int j = 0; j < 6; ++j) S(i, j) = C(idx[i], idx[j]);
  S.topLeftCorner<3, 3>() += var_alpha * Eigen::Matrix3d::Identity();
  S.bottomRightCorner<3, 3>() += var_beta * Eigen::Matrix3d::Identity();
  S += 1e-12 * Eigen::Matrix<double, 6, 6>::Identity();
  Eigen::Matrix<double, 6, 6> W = S.ldlt().solve(Eigen::Matrix<double, 6, 6>::Identity());
  return 0.5 * (W + W.transpose());
}

void tangentBasis(const Eigen::Vector3d& g0, Eigen::Vector3d* b1, Eigen::Vector3d* b2) {
  const Eigen::Vector3d a = g0.normalized();
  Eigen::Vector3d tmp(0, 0, 1);
  if ((a - tmp).norm() < 1e-3 || (a + tmp).norm() < 1e-3) tmp = Eigen::Vector3d(1, 0, 0);
  *b1 = (tmp - a * a.dot(tmp)).normalized();
  *b2 = a.cross(*b1);
}

// One solve of the linear system and what the next solve needs from it.
struct LinearSolution {
  Eigen::VectorXd x;              // [v_0 .. v_K-1, gravity block, (ba), s / 100]
  double cost = 0.0;              // weighted cost
  double scale_var_raw = 0.0;     // variance of the scale unknown (s / 100)
  int n_unknowns = 0;
  double var_a = 0.0, var_b = 0.0;  // visual variances of the alpha and beta rows the residuals show
};

// Directions of the gravity block's unknowns: g_c0 itself (the identity) in
// the free solve, the tangent plane at g0 in the refinement.
Eigen::Matrix<double, 3, Eigen::Dynamic> gravityBlock(bool tangent, const Eigen::Vector3d& g0) {
  const int ng = tangent ? 2 : 3;
  Eigen::Matrix<double, 3, Eigen::Dynamic> G(3, ng);
  if (tangent) {
    Eigen::Vector3d b1, b2;
    tangentBasis(g0, &b1, &b2);
    G.col(0) = b1;
    G.col(1) = b2;
  } else {
    G = Eigen::Matrix3d::Identity();
  }
  return G;
}

// The [alpha, beta] rows of frame pair (i, i + 1) on its local unknowns
// [v_i, v_j, gravity block, (ba), s]; nb: 3 with the accelerometer bias, else 0.
void pairRows(const std::vector<AlignmentFrame>& frames, const Preintegration& pre_i, int i,
              const Eigen::Vector3d& p_b_c, bool tangent, const Eigen::Vector3d& g0,
              const Eigen::Matrix<double, 3, Eigen::Dynamic>& G, int nb, Eigen::MatrixXd* A_out,
              Eigen::Matrix<double, 6, 1>* b_out) {
  const Eigen::Matrix3d I = Eigen::Matrix3d::Identity();
  const int ng = static_cast<int>(G.cols());
  const int ne = ng + nb;
  const int j = i + 1;
  const double dt = pre_i.dt();
  const Eigen::Matrix3d Ri_t = frames[i].R_c0_b.transpose();
  const Eigen::Matrix3d& Rj = frames[j].R_c0_b;
  // Local unknowns [v_i, v_j, gravity block, s]
  Eigen::MatrixXd& A = *A_out;
  Eigen::Matrix<double, 6, 1>& b = *b_out;
  A = Eigen::MatrixXd::Zero(6, 6 + ne + 1);
  A.block<3, 3>(0, 0) = -dt * I;
  A.block(0, 6, 3, ng) = 0.5 * dt * dt * Ri_t * G;
  A.block<3, 1>(0, 6 + ne) = Ri_t * (frames[j].p_c0_c - frames[i].p_c0_c) / kScaleFactor;
  if (nb) {
    // alpha(ba) = alpha + J_alpha_ba ba (linearised at ba = 0), likewise beta.
    A.block<3, 3>(0, 6 + ng) = -pre_i.delta().J_bias.block<3, 3>(kP, 0);
    A.block<3, 3>(3, 6 + ng) = -pre_i.delta().J_bias.block<3, 3>(kV, 0);
  }
  b.head<3>() = pre_i.delta().alpha + Ri_t * Rj * p_b_c - p_b_c;
  A.block<3, 3>(3, 0) = -I;
  A.block<3, 3>(3, 3) = Ri_t * Rj;
  A.block(3, 6, 3, ng) = dt * Ri_t * G;
  b.tail<3>() = pre_i.delta().beta;
  if (tangent) {
    b.head<3>() -= 0.5 * dt * dt * Ri_t * g0;
    b.tail<3>() -= dt * Ri_t * g0;
  }
}

// Adds pair i's weighted normal equations (h, r on its local unknowns) to
// the global system H, g.
void scatterPair(int i, int K, int ne, const Eigen::MatrixXd& h, const Eigen::VectorXd& r, Eigen::MatrixXd* H,
                 Eigen::VectorXd* g) {
  std::vector<int> map(6 + ne + 1);
  for (int c = 0; c < 3; ++c) map[c] = 3 * i + c, map[3 + c] = 3 * (i + 1) + c;
  for (int c = 0; c < ne + 1; ++c) map[6 + c] = 3 * K + c;
  for (int r1 = 0; r1 < 6 + ne + 1; ++r1) {
    (*g)(map[r1]) += r(r1);
    for (int c1 = 0; c1 < 6 + ne + 1; ++c1) (*H)(map[r1], map[c1]) += h(r1, c1);
  }
}

// The weighted cost of sol->x and the visual variances its residuals show.
void residualStatistics(const std::vector<Preintegration>& pre, const std::vector<Eigen::MatrixXd>& As,
                        const std::vector<Eigen::Matrix<double, 6, 1>>& bs,
                        const std::vector<Eigen::Matrix<double, 6, 6>>& Ws, int ne, LinearSolution* sol) {
  const int K = static_cast<int>(pre.size()) + 1;
  const Eigen::VectorXd& x = sol->x;
  double c = 0.0;
  // Residual sums for the visual-noise estimate: squared alpha and beta
  // residuals and the IMU covariance traces.
  double ea2 = 0.0, eb2 = 0.0, tra = 0.0, trb = 0.0;
  for (int i = 0; i + 1 < K; ++i) {
    Eigen::VectorXd xl(6 + ne + 1);
    xl.head<3>() = x.segment<3>(3 * i);
    xl.segment<3>(3) = x.segment<3>(3 * (i + 1));
    xl.tail(ne + 1) = x.tail(ne + 1);
    const Eigen::Matrix<double, 6, 1> e = As[i] * xl - bs[i];
    c += e.dot(Ws[i] * e);
    ea2 += e.head<3>().squaredNorm();
    eb2 += e.tail<3>().squaredNorm();
    const Matrix15d& C = pre[i].covariance();
    tra += C.block<3, 3>(kP, kP).trace();
    trb += C.block<3, 3>(kV, kV).trace();
  }
  // Moment estimate of the visual variances with the degrees-of-freedom correction.
  const double m = 6.0 * (K - 1), dof_factor = m / std::max(1.0, m - (3.0 * K + ne + 1));
  sol->var_a = std::max(0.0, (dof_factor * ea2 - tra) / (3.0 * (K - 1)));
  sol->var_b = std::max(0.0, (dof_factor * eb2 - trb) / (3.0 * (K - 1)));
  sol->cost = c;
}

// The weighted linear least squares, free (g_c0) or on the tangent plane at
// g0 (with the accelerometer bias when estimate_ba); var_a, var_b: the visual
// variances of the weighting. False when the solution is not finite.
bool solveLinearSystem(const std::vector<AlignmentFrame>& frames, const std::vector<Preintegration>& pre,
                       const Eigen::Vector3d& p_b_c, const AlignmentOptions& opt, bool estimate_ba, double var_a,
                       double var_b, bool tangent, const Eigen::Vector3d& g0, LinearSolution* sol) {
  const int K = static_cast<int>(frames.size());
  const int ng = tangent ? 2 : 3;
  const int nb = (tangent && estimate_ba) ? 3 : 0;  // accelerometer bias, refinement only
  const int ne = ng + nb;
  const int n = 3 * K + ne + 1;
  Eigen::MatrixXd H = Eigen::MatrixXd::Zero(n, n);
  Eigen::VectorXd g = Eigen::VectorXd::Zero(n);
  const Eigen::Matrix<double, 3, Eigen::Dynamic> G = gravityBlock(tangent, g0);
  std::vector<Eigen::MatrixXd> As;
  std::vector<Eigen::Matrix<double, 6, 1>> bs;
  std::vector<Eigen::Matrix<double, 6, 6>> Ws;
  for (int i = 0; i + 1 < K; ++i) {
    Eigen::MatrixXd A;
    Eigen::Matrix<double, 6, 1> b;
    pairRows(frames, pre[i], i, p_b_c, tangent, g0, G, nb, &A, &b);
    const Eigen::Matrix<double, 6, 6> W = pairWeight(pre[i], opt.covariance_weighting, var_a, var_b);
    const Eigen::MatrixXd AtW = A.transpose() * W;
    const Eigen::MatrixXd h = AtW * A;
    const Eigen::VectorXd r = AtW * b;
    // Scatter into the global system.
    scatterPair(i, K, ne, h, r, &H, &g);
    As.push_back(A);
    bs.push_back(b);
    Ws.push_back(W);
  }
  if (nb) H.block<3, 3>(3 * K + ng, 3 * K + ng) += Eigen::Matrix3d::Identity() / (opt.acc_bias_prior * opt.acc_bias_prior);
  const Eigen::LDLT<Eigen::MatrixXd> ldlt(H);
  sol->x = ldlt.solve(g);
  // Variance of the scale unknown (s / 100) for the uncertainty gate.
  Eigen::VectorXd e_s = Eigen::VectorXd::Zero(n);
  e_s(n - 1) = 1.0;
  sol->scale_var_raw = ldlt.solve(e_s)(n - 1);
  sol->n_unknowns = n;
  residualStatistics(pre, As, bs, Ws, ne, sol);
  return sol->x.allFinite();
}

}  // namespace

Eigen::Vector3d solveGyroBias(const std::vector<AlignmentFrame>& frames,
                              const std::vector<Preintegration>& pre) {
  Eigen::Matrix3d A = Eigen::Matrix3d::Zero();
  Eigen::Vector3d b = Eigen::Vector3d::Zero();
  for (size_t k = 0; k + 1 < frames.size(); ++k) {
    const Eigen::Quaterniond q_ij(frames[k].R_c0_b.transpose() * frames[k + 1].R_c0_b);
    const Eigen::Matrix3d J = pre[k].delta().J_bias.block<3, 3>(kTheta, 3);
    // gamma(bg + d) = gamma Exp(J d) = q_ij  ->  J d = Log(gamma^-1 q_ij)
    const Eigen::Vector3d r = math::logQuat(pre[k].delta().gamma.conjugate() * q_ij);
    A += J.transpose() * J;
    b += J.transpose() * r;
  }
  return A.ldlt().solve(b);
}

bool alignVisualInertial(const std::vector<AlignmentFrame>& frames,
                         const std::vector<Preintegration>& pre, const Eigen::Vector3d& p_b_c,
                         const AlignmentOptions& opt, AlignmentResult* res, std::string* why_not) {
  auto fail = [&](const std::string& s) {
    if (why_not) *why_not = s;
    return false;
  };
  const int K = static_cast<int>(frames.size());
  if (K < 3 || static_cast<int>(pre.size()) != K - 1) return fail("alignment needs >= 3 frames and K - 1 preintegrations");

  // Unknowns [v_0 .. v_K-1 (each in its body frame), gravity block, s / 100].
  // gravity block: g_c0 (3) in the free solve, w (2) on the tangent plane in the refinement.
  // The accelerometer bias needs the weighting (its prior is in the same units).
  const bool estimate_ba = opt.estimate_acc_bias && opt.covariance_weighting;
  double var_a = 0.0, var_b = 0.0;  // visual variances of the alpha and beta rows
  LinearSolution sol;
  auto solve = [&](bool tangent, const Eigen::Vector3d& g0) {
    return solveLinearSystem(frames, pre, p_b_c, opt, estimate_ba, var_a, var_b, tangent, g0, &sol);
  };

  if (!solve(false, Eigen::Vector3d::Zero())) return fail("alignment: singular system");
  if (opt.covariance_weighting && opt.model_visual_noise) {
    // Feasible generalised least squares: re-weight with the IMU covariance
    // plus the visual variances the residuals show, a few times.
    for (int it = 0; it < opt.visual_noise_iterations; ++it) {
      var_a = sol.var_a, var_b = sol.var_b;
      if (!solve(false, Eigen::Vector3d::Zero())) return fail("alignment: singular system");
    }
    var_a = sol.var_a, var_b = sol.var_b;
  }
  res->var_alpha_visual = var_a;
  res->var_beta_visual = var_b;
  const Eigen::VectorXd& x = sol.x;
  Eigen::Vector3d g = x.segment<3>(3 * K);
  const double s0 = x(3 * K + 3) / kScaleFactor;
  res->g_norm_unconstrained = g.norm();
  if (std::abs(g.norm() - opt.g_norm) > opt.max_g_norm_error || s0 <= 0.0) {
    std::ostringstream ss;
    ss.precision(3);
    ss << "alignment: |g| " << g.norm() << " (expected " << opt.g_norm << "), scale " << s0;
    return fail(ss.str());
  }
  // Refinement with |g| fixed.
  g = g.normalized() * opt.g_norm;
  for (int it = 0; it < opt.refine_iterations; ++it) {
    if (!solve(true, g)) return fail("alignment: singular system in the gravity refinement");
    Eigen::Vector3d b1, b2;
    tangentBasis(g, &b1, &b2);
    g = (g + b1 * x(3 * K) + b2 * x(3 * K + 1)).normalized() * opt.g_norm;
  }
  const int ne_refined = 2 + (estimate_ba ? 3 : 0);
  const double s = x(3 * K + ne_refined) / kScaleFactor;
  res->ba = estimate_ba ? Eigen::Vector3d(x.segment<3>(3 * K + 2)) : Eigen::Vector3d::Zero();
  if (!(s > 0.0)) return fail("alignment: scale not positive after the gravity refinement");
  res->scale = s;
  // Standard deviation of the scale: the inverse normal matrix, times the
  // residual's chi-square per degree of freedom when that exceeds one (or
  // always, without the weighting, whose units are arbitrary).
  const double dof = std::max(1.0, 6.0 * (K - 1) - sol.n_unknowns);
  const double chi2 = sol.cost / dof;
  const double f = opt.covariance_weighting ? std::max(1.0, chi2) : chi2;
  res->scale_sigma = std::sqrt(std::max(0.0, sol.scale_var_raw * f)) / kScaleFactor;
  res->g_c0 = g;
  res->cost = sol.cost;
  res->v_b.resize(K);
  for (int k = 0; k < K; ++k) res->v_b[k] = x.segment<3>(3 * k);
  return true;
}

Eigen::Matrix3d gravityAlignedRotation(const Eigen::Vector3d& g_c0, const Eigen::Matrix3d& R_c0_b0) {
  const Eigen::Matrix3d R0 =
      Eigen::Quaterniond::FromTwoVectors(g_c0.normalized(), Eigen::Vector3d::UnitZ()).toRotationMatrix();
  const Eigen::Matrix3d R_w_b0 = R0 * R_c0_b0;
  // Yaw of the body x axis (ZYX convention), removed about z.
  const double yaw = std::atan2(R_w_b0(1, 0), R_w_b0(0, 0));
  return Eigen::AngleAxisd(-yaw, Eigen::Vector3d::UnitZ()).toRotationMatrix() * R0;
}

}  // namespace td_vio
