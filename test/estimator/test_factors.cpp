// Every factor's analytic Jacobian blocks against central differences on the
// tangent spaces, and the marginalisation prior against a direct solution.
#include "td_vio/estimator/imu_factor.h"
#include "td_vio/estimator/marginalization.h"
#include "td_vio/estimator/parameter_blocks.h"
#include "td_vio/estimator/prior_factors.h"
#include "td_vio/estimator/reprojection_factor.h"
#include "td_vio/estimator/time_offset_factor.h"
#include "td_vio/math/so3.h"
#include "../imu/trajectory_fixture.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <random>
#include <set>

using namespace td_vio;
using Eigen::MatrixXd;
using Eigen::Quaterniond;
using Eigen::Vector3d;
using Eigen::VectorXd;

namespace {

// Max |analytic - numeric| over all blocks, relative to the Jacobian's size.
double jacobianError(const ceres::CostFunction& cost, std::vector<std::vector<double>> blocks,
                     std::string* report) {
  const auto& sizes = cost.parameter_block_sizes();
  const int nr = cost.num_residuals();
  std::vector<const double*> params;
  for (auto& b : blocks) params.push_back(b.data());
  std::vector<std::vector<double>> J(blocks.size());
  std::vector<double*> jp;
  for (size_t i = 0; i < blocks.size(); ++i) {
    J[i].assign(nr * sizes[i], 0.0);
    jp.push_back(J[i].data());
  }
  VectorXd r0(nr);
  cost.Evaluate(params.data(), r0.data(), jp.data());
  PoseManifold pose_manifold;
  FrameStateManifold frame_manifold;
  double worst = 0.0;
  for (size_t i = 0; i < blocks.size(); ++i) {
    const int t = tangentSize(sizes[i]);
    Eigen::Map<Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>> Ja(J[i].data(), nr, sizes[i]);
    MatrixXd Jn(nr, t);
    for (int k = 0; k < t; ++k) {
      VectorXd rp(nr), rm(nr);
      for (double sign : {1.0, -1.0}) {
        std::vector<double> saved = blocks[i];
        const double eps = 1e-6;
        if (sizes[i] == kPoseSize || sizes[i] == kFrameSize) {
          std::vector<double> delta(t, 0.0);
          delta[k] = sign * eps;
          (sizes[i] == kPoseSize ? static_cast<const ceres::Manifold&>(pose_manifold) : frame_manifold)
              .Plus(saved.data(), delta.data(), blocks[i].data());
        } else {
          blocks[i][k] += sign * eps;
        }
        std::vector<const double*> p2;
        for (auto& b : blocks) p2.push_back(b.data());
        cost.Evaluate(p2.data(), (sign > 0 ? rp : rm).data(), nullptr);
        blocks[i] = saved;
      }
      Jn.col(k) = (rp - rm) / 2e-6;
    }
    MatrixXd Jt(nr, t);
    for (int c = 0; c < t; ++c) Jt.col(c) = Ja.col(ambientColumn(sizes[i], c));
    const double err = (Jt - Jn).cwiseAbs().maxCoeff() / std::max(1.0, Jn.cwiseAbs().maxCoeff());
    if (err > worst && report) {
      std::ostringstream s;
      s << "block " << i << "\nanalytic\n" << Jt << "\nnumeric\n" << Jn;
      *report = s.str();
    }
    worst = std::max(worst, err);
    if (sizes[i] == kPoseSize || sizes[i] == kFrameSize) {
      // The q.w column carries nothing (PlusJacobian selects the others).
      EXPECT_EQ(Ja.col(6).cwiseAbs().maxCoeff(), 0.0);
    }
  }
  return worst;
}

std::vector<double> poseBlock(const Vector3d& p, const Quaterniond& q) {
  return {p.x(), p.y(), p.z(), q.x(), q.y(), q.z(), q.w()};
}

std::vector<double> poseVelBlock(const Vector3d& p, const Quaterniond& q, const Vector3d& v, double td = 0.0) {
  return {p.x(), p.y(), p.z(), q.x(), q.y(), q.z(), q.w(), v.x(), v.y(), v.z(), td};
}

std::vector<double> biasBlock(const Vector3d& ba, const Vector3d& bg) {
  return {ba.x(), ba.y(), ba.z(), bg.x(), bg.y(), bg.z()};
}

// Standard normal draws from a fixed seed.
struct NormalDraws {
  explicit NormalDraws(unsigned seed) : rng(seed) {}
  double operator()() { return n01(rng); }
  MatrixXd matrix(int r, int c) {
    MatrixXd m(r, c);
    for (int i = 0; i < r; ++i)
      for (int j = 0; j < c; ++j) m(i, j) = n01(rng);
    return m;
  }
  std::mt19937 rng;
  std::normal_distribution<double> n01;
};

}  // namespace

TEST(ImuFactor, JacobiansMatchCentralDifferences) {
  test_support::SmoothTrajectory traj(31);
  const Vector3d ba(0.1, -0.05, 0.2), bg(0.01, 0.02, -0.015);
  const auto samples = traj.samples(1.0, 1.1, 200.0, ba, bg);
  auto pre = std::make_shared<Preintegration>(samples.front(), ba, bg, ImuNoise());
  for (size_t i = 1; i < samples.size(); ++i) pre->push(samples[i]);
  ImuFactor factor(pre, traj.g_w());
  // Evaluate away from the truth and away from the linearisation biases.
  const NavState xi = traj.state(1.0), xj = traj.state(1.1);
  const Vector3d bai = ba + Vector3d(0.02, 0.01, -0.03), bgi = bg + Vector3d(0.003, -0.002, 0.001);
  const std::vector<std::vector<double>> blocks = {
      poseVelBlock(xi.p_w_b + Vector3d(0.01, 0, 0), xi.q_w_b * math::expQuat(Vector3d(0.01, 0.02, 0)),
                   xi.v_w_b + Vector3d(0, 0, 0.05)),
      biasBlock(bai, bgi),
      poseVelBlock(xj.p_w_b, xj.q_w_b * math::expQuat(Vector3d(0, -0.01, 0.02)), xj.v_w_b),
      biasBlock(ba, bg)};
  std::string report;
  EXPECT_LT(jacobianError(factor, blocks, &report), 1e-5) << report;

  // At the truth (and linearisation biases) the whitened residual is small:
  // the 200 Hz discretisation error is a few micro-units against sigmas of
  // ~1e-3, so each whitened component is well below 1.
  std::vector<std::vector<double>> truth = {poseVelBlock(xi.p_w_b, xi.q_w_b, xi.v_w_b), biasBlock(ba, bg),
                                            poseVelBlock(xj.p_w_b, xj.q_w_b, xj.v_w_b), biasBlock(ba, bg)};
  std::vector<const double*> p;
  for (auto& b : truth) p.push_back(b.data());
  Eigen::Matrix<double, 15, 1> r;
  factor.Evaluate(p.data(), r.data(), nullptr);
  EXPECT_LT(r.cwiseAbs().maxCoeff(), 0.5) << r.transpose();
}

TEST(ReprojectionFactor, JacobiansMatchCentralDifferencesForBothSignsOfTd) {
  test_support::SmoothTrajectory traj(32);
  const Vector3d ba(0.05, 0.02, -0.1), bg(0.004, -0.01, 0.006);
  const double t_k = 2.0037;
  const auto samples = traj.samples(1.6, 2.4, 200.0, ba, bg);
  const Quaterniond q_b_c = math::expQuat(Vector3d(-1.2, 1.2, -1.2));
  const Vector3d p_b_c(0.02, -0.06, 0.01);
  for (double td : {-0.087, 0.0, 0.061}) {
    auto frame = std::make_shared<FramePropagation>();
    frame->cache = std::make_shared<PropagationCache>(t_k, samples, ba, bg);
    const NavState x = traj.state(t_k, ba, bg);
    // A landmark 3 m in front of the camera at the corrected time.
    const Quaterniond q_w_c = traj.q(t_k + td) * q_b_c;
    const Vector3d p_w_c = traj.p(t_k + td) + traj.q(t_k + td) * p_b_c;
    const Vector3d p_w_f = p_w_c + q_w_c * Vector3d(0.4, -0.3, 3.0);
    std::vector<double> bias = biasBlock(ba, bg);
    std::vector<std::vector<double>> blocks = {
        poseVelBlock(x.p_w_b, x.q_w_b, x.v_w_b, td),
        poseBlock(p_b_c, q_b_c),
        {p_w_f.x(), p_w_f.y(), p_w_f.z()}};
    // The evaluation callback's job: propagate for the current values before
    // each evaluation. Wrap the factor so each (perturbed) evaluation does it.
    class Wrapped : public ceres::SizedCostFunction<2, 11, 7, 3> {
     public:
      Wrapped(std::shared_ptr<FramePropagation> f, const double* bias, Vector3d g)
          : f_(f), bias_(bias), g_(g), inner_(Eigen::Vector2d(0.1, -0.08), f, 300.0) {}
      bool Evaluate(double const* const* p, double* r, double** J) const override {
        f_->update(p[0], bias_, g_);
        return inner_.Evaluate(p, r, J);
      }
      std::shared_ptr<FramePropagation> f_;
      const double* bias_;
      Vector3d g_;
      ReprojectionFactor inner_;
    } wrapped(frame, bias.data(), traj.g_w());
    std::string report;
    EXPECT_LT(jacobianError(wrapped, blocks, &report), 1e-5) << "td " << td << "\n" << report;
    // At the true pose the residual vanishes for the true observation.
    frame->update(blocks[0].data(), bias.data(), traj.g_w());
    ReprojectionFactor exact(Eigen::Vector2d(0.4 / 3.0, -0.1), frame, 300.0);
    std::vector<const double*> p;
    for (auto& b : blocks) p.push_back(b.data());
    Eigen::Vector2d r;
    exact.Evaluate(p.data(), r.data(), nullptr);
    // 300 * (propagation error ~2e-5 m / 3 m): well below 0.01.
    EXPECT_LT(r.norm(), 0.01) << "td " << td;
  }
}

TEST(TimeOffsetFactor, JacobiansAndWeight) {
  TimeOffsetFactor f(0.05, 0.005);
  const auto a = poseVelBlock(Vector3d(1, 2, 3), Quaterniond::Identity(), Vector3d(0.1, 0, 0), 0.031);
  const auto b = poseVelBlock(Vector3d(1, 2, 4), Quaterniond::Identity(), Vector3d(0.1, 0, 0), 0.034);
  std::string report;
  EXPECT_LT(jacobianError(f, {a, b}, &report), 1e-9) << report;
  double r;
  const double* p[2] = {a.data(), b.data()};
  f.Evaluate(p, &r, nullptr);
  EXPECT_NEAR(r, 0.003 / (0.005 * std::sqrt(0.05)), 1e-12);
}

TEST(FrameTdPrior, JacobianAndWeight) {
  FrameTdPrior f(0.060, 0.02);
  const auto x = poseVelBlock(Vector3d(1, 2, 3), Quaterniond(0.9, 0.1, -0.3, 0.2).normalized(), Vector3d(0.4, -0.2, 0.1),
                              0.071);
  std::string report;
  EXPECT_LT(jacobianError(f, {x}, &report), 1e-9) << report;
  double r;
  const double* p[1] = {x.data()};
  f.Evaluate(p, &r, nullptr);
  EXPECT_NEAR(r, 0.011 / 0.02, 1e-12);
}

TEST(AccBiasPrior, JacobianAndWeight) {
  AccBiasPrior f(Vector3d(0.1, -0.2, 0.05), 0.2);
  const std::vector<double> b = {0.3, -0.1, 0.05, 0.01, 0.02, -0.03};
  std::string report;
  EXPECT_LT(jacobianError(f, {b}, &report), 1e-9) << report;
  double r[3];
  const double* p[1] = {b.data()};
  f.Evaluate(p, r, nullptr);
  EXPECT_NEAR(r[0], 0.2 / 0.2, 1e-12);
  EXPECT_NEAR(r[1], 0.1 / 0.2, 1e-12);
  EXPECT_NEAR(r[2], 0.0, 1e-12);
}

TEST(ZeroVelocityPrior, JacobianAndWeight) {
  ZeroVelocityPrior f(0.01);
  const auto x = poseVelBlock(Vector3d(1, 2, 3), Quaterniond(0.9, 0.1, -0.3, 0.2).normalized(),
                              Vector3d(0.02, -0.01, 0.005), 0.03);
  std::string report;
  EXPECT_LT(jacobianError(f, {x}, &report), 1e-9) << report;
  double r[3];
  const double* p[1] = {x.data()};
  f.Evaluate(p, r, nullptr);
  EXPECT_NEAR(r[0], 2.0, 1e-12);
  EXPECT_NEAR(r[1], -1.0, 1e-12);
  EXPECT_NEAR(r[2], 0.5, 1e-12);
}

// At its own linearisation point and away from it (position, and a rotation
// of about 30 deg, where the yaw row's Jr^-1 matters).
TEST(FrameGaugePrior, JacobiansMatchCentralDifferences) {
  const Quaterniond q0 = Quaterniond(0.8, 0.2, -0.1, 0.5).normalized();
  const auto x0 = poseVelBlock(Vector3d(0.5, -1, 2), q0, Vector3d(0.3, 0.1, -0.2), 0.02);
  FrameGaugePrior f(x0.data(), 1e-3, 1e-3);
  const Quaterniond q1 = q0 * math::expQuat(Vector3d(0.3, -0.2, 0.4));
  const auto x1 = poseVelBlock(Vector3d(0.7, -0.9, 2.1), q1, Vector3d(-0.1, 0.2, 0.0), 0.05);
  for (const auto& x : {x0, x1}) {
    std::string report;
    EXPECT_LT(jacobianError(f, {x}, &report), 1e-7) << report;
  }
  // Residual: zero at x0; a pure rotation about world z reads as that yaw.
  double r[4];
  const double* p0[1] = {x0.data()};
  f.Evaluate(p0, r, nullptr);
  EXPECT_LT(Eigen::Map<Eigen::Vector4d>(r).norm(), 1e-12);
  const Quaterniond q_yaw = Quaterniond(Eigen::AngleAxisd(0.01, Vector3d::UnitZ())) * q0;
  const auto xy = poseVelBlock(Vector3d(0.5, -1, 2), q_yaw, Vector3d(0.3, 0.1, -0.2), 0.02);
  const double* py[1] = {xy.data()};
  f.Evaluate(py, r, nullptr);
  EXPECT_NEAR(r[3], 0.01 / 1e-3, 1e-6);
  EXPECT_LT(Eigen::Map<Vector3d>(r).norm(), 1e-12);
}

// Linear Gaussian chain x0 - x1 - x2 (scalars) with priors: marginalising x0
// must leave exactly the information the full problem has on (x1, x2).
TEST(Marginalization, SchurComplementMatchesTheFullProblem) {
  struct Diff : ceres::SizedCostFunction<1, 1, 1> {
    Diff(double m, double w) : m_(m), w_(w) {}
    bool Evaluate(double const* const* p, double* r, double** J) const override {
      r[0] = w_ * (p[1][0] - p[0][0] - m_);
      if (J) {
        if (J[0]) J[0][0] = -w_;
        if (J[1]) J[1][0] = w_;
      }
      return true;
    }
    double m_, w_;
  };
  double x0 = 0.3, x1 = 1.2, x2 = 2.9;
  Marginalization m;
  m.addFactor(std::make_unique<ScalarPriorFactor>(0.0, 0.1), nullptr, {&x0}, {&x0});
  m.addFactor(std::make_unique<Diff>(1.0, 2.0), nullptr, {&x0, &x1}, {&x0});
  m.addFactor(std::make_unique<Diff>(2.0, 3.0), nullptr, {&x1, &x2}, {});
  ASSERT_TRUE(m.marginalize());
  ASSERT_EQ(m.keptBlocks().size(), 2u);
  // Information of the full problem on (x1, x2) after eliminating x0:
  // H = J^T J with rows [10 0 0], [-2 2 0], [0 -3 3].
  Eigen::Matrix3d H;
  H << 100 + 4, -4, 0, -4, 4 + 9, -9, 0, -9, 9;
  Eigen::Vector3d g;  // J^T r at the current values
  const double r1 = 10 * x0, r2 = 2 * (x1 - x0 - 1.0), r3 = 3 * (x2 - x1 - 2.0);
  g << 10 * r1 - 2 * r2, 2 * r2 - 3 * r3, 3 * r3;
  const Eigen::Matrix2d A = H.bottomRightCorner<2, 2>() - H.block<2, 1>(1, 0) * H.block<1, 2>(0, 1) / H(0, 0);
  const Eigen::Vector2d b = g.tail<2>() - H.block<2, 1>(1, 0) * g(0) / H(0, 0);
  const Eigen::MatrixXd J = m.jacobian();
  EXPECT_LT((J.transpose() * J - A).norm(), 1e-9);
  EXPECT_LT((J.transpose() * m.residual() - b).norm(), 1e-9);

  // The prior factor: its Jacobian blocks and its residual moving linearly.
  auto shared = std::make_shared<Marginalization>(m);
  MarginalizationFactor prior(shared);
  std::string report;
  EXPECT_LT(jacobianError(prior, {{1.5}, {2.2}}, &report), 1e-9) << report;
}

// r = sum_k A_k x_k + c over any blocks (Euclidean sizes).
class LinearFactor : public ceres::CostFunction {
 public:
  LinearFactor(std::vector<MatrixXd> A, VectorXd c) : A_(std::move(A)), c_(std::move(c)) {
    for (const MatrixXd& a : A_) mutable_parameter_block_sizes()->push_back(static_cast<int>(a.cols()));
    set_num_residuals(static_cast<int>(c_.size()));
  }
  bool Evaluate(double const* const* p, double* r, double** J) const override {
    Eigen::Map<VectorXd> res(r, c_.size());
    res = c_;
    for (size_t k = 0; k < A_.size(); ++k) {
      res += A_[k] * Eigen::Map<const VectorXd>(p[k], A_[k].cols());
      if (J && J[k])
        Eigen::Map<Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>(J[k], A_[k].rows(),
                                                                                            A_[k].cols()) = A_[k];
    }
    return true;
  }

 private:
  std::vector<MatrixXd> A_;
  VectorXd c_;
};

// The window's shape: a leaving frame, landmarks that meet only frames (each
// eliminated on its own), two landmarks an old prior ties together (eliminated
// with the frame), kept frames. The prior must hold exactly the information
// of the full problem on the kept blocks.
TEST(Marginalization, LandmarksEliminatedOneByOneMatchTheFullProblem) {
  NormalDraws draw(3);
  auto random = [&](int r, int c) { return draw.matrix(r, c); };
  std::vector<VectorXd> values;
  values.push_back(random(2, 1));  // 0: the leaving frame
  for (int k = 0; k < 3; ++k) values.push_back(random(2, 1));  // 1-3: kept frames
  for (int l = 0; l < 6; ++l) values.push_back(random(3, 1));  // 4-9: landmarks
  std::vector<double*> block;
  for (VectorXd& v : values) block.push_back(v.data());
  struct Term {
    std::vector<int> blocks;
    int rows;
  };
  std::vector<Term> terms = {{{0}, 2}, {{0, 1}, 2}, {{1, 2}, 2}, {{2, 3}, 2}, {{4, 8, 1, 2}, 8}};
  for (int l = 4; l < 10; ++l)
    for (int f = 0; f < 4; ++f)
      if (f == 0 || (l + f) % 2 == 0) terms.push_back({{f, l}, 2});
  const std::set<int> dropped = {0, 4, 5, 6, 8};  // the frame, landmarks 4-6 and 8 (8 tied to 4 by the old prior)
  Marginalization m;
  const int total = 2 * 4 + 3 * 6;
  auto offset = [](int b) { return b < 4 ? 2 * b : 8 + 3 * (b - 4); };
  MatrixXd H = MatrixXd::Zero(total, total);
  VectorXd g = VectorXd::Zero(total);
  for (const Term& t : terms) {
    std::vector<MatrixXd> A;
    std::vector<double*> blocks;
    std::set<double*> drop;
    MatrixXd J = MatrixXd::Zero(t.rows, total);
    for (int b : t.blocks) {
      A.push_back(random(t.rows, static_cast<int>(values[b].size())));
      J.middleCols(offset(b), values[b].size()) = A.back();
      blocks.push_back(block[b]);
      if (dropped.count(b)) drop.insert(block[b]);
    }
    const VectorXd c = random(t.rows, 1);
    VectorXd r = c;
    for (size_t k = 0; k < A.size(); ++k) r += A[k] * values[t.blocks[k]];
    H += J.transpose() * J;
    g += J.transpose() * r;
    m.addFactor(std::make_unique<LinearFactor>(A, c), nullptr, blocks, drop);
  }
  ASSERT_TRUE(m.marginalize());
  // Dense Schur complement, kept blocks in the order the prior keeps them.
  std::vector<int> d_idx, k_idx;
  for (int b = 0; b < 10; ++b)
    if (dropped.count(b))
      for (int c = 0; c < values[b].size(); ++c) d_idx.push_back(offset(b) + c);
  for (double* kb : m.keptBlocks()) {
    const int b = static_cast<int>(std::find(block.begin(), block.end(), kb) - block.begin());
    ASSERT_FALSE(dropped.count(b));
    for (int c = 0; c < values[b].size(); ++c) k_idx.push_back(offset(b) + c);
  }
  ASSERT_EQ(k_idx.size() + d_idx.size(), static_cast<size_t>(total));
  const MatrixXd Hdd_inv = MatrixXd(H(d_idx, d_idx)).inverse();
  const MatrixXd A = H(k_idx, k_idx) - H(k_idx, d_idx) * Hdd_inv * H(d_idx, k_idx);
  const VectorXd b = g(k_idx) - H(k_idx, d_idx) * Hdd_inv * g(d_idx);
  const MatrixXd J = m.jacobian();
  EXPECT_LT((J.transpose() * J - A).norm(), 1e-8 * A.norm());
  EXPECT_LT((J.transpose() * m.residual() - b).norm(), 1e-8 * b.norm());
}

// The prior must not depend on where the blocks live: a landmark's array is
// allocated anew in every run, and a result that followed the addresses
// would differ from run to run.
TEST(Marginalization, ResultDoesNotDependOnBlockAddresses) {
  NormalDraws draw(5);
  auto random = [&](int r, int c) { return draw.matrix(r, c); };
  // Blocks 0-3: frames (2-dim; 0 leaves), 4-11: landmarks (3-dim) of tracks
  // that end, each seen by the leaving frame and two kept ones, so each is
  // eliminated on its own and several update the same frame blocks.
  const int frames = 4, landmarks = 8;
  struct Term {
    std::vector<int> blocks;
    std::vector<MatrixXd> A;
    VectorXd c;
  };
  std::vector<Term> terms;
  auto add = [&](std::vector<int> blocks) {
    Term t{blocks, {}, random(2, 1)};
    for (int b : blocks) t.A.push_back(random(2, b < frames ? 2 : 3));
    terms.push_back(t);
  };
  add({0});
  for (int f = 0; f + 1 < frames; ++f) add({f, f + 1});
  for (int l = 0; l < landmarks; ++l)
    for (int f : {0, 1 + l % 3, 1 + (l + 1) % 3}) add({f, frames + l});
  std::vector<double> frame_values(2 * frames), landmark_values(3 * landmarks);
  for (double& v : frame_values) v = draw();
  for (double& v : landmark_values) v = draw();

  // reversed: landmark l's array at slot landmarks - 1 - l, so the blocks'
  // address order is the other way round.
  auto prior = [&](bool reversed, MatrixXd* J, VectorXd* r) {
    std::vector<double> frame_store = frame_values, landmark_store(3 * landmarks);
    std::vector<double*> block;
    for (int f = 0; f < frames; ++f) block.push_back(frame_store.data() + 2 * f);
    for (int l = 0; l < landmarks; ++l) {
      double* at = landmark_store.data() + 3 * (reversed ? landmarks - 1 - l : l);
      std::copy(landmark_values.begin() + 3 * l, landmark_values.begin() + 3 * l + 3, at);
      block.push_back(at);
    }
    Marginalization m;
    for (const Term& t : terms) {
      std::vector<double*> blocks;
      std::set<double*> drop;
      for (int b : t.blocks) {
        blocks.push_back(block[b]);
        if (b == 0 || b >= frames) drop.insert(block[b]);
      }
      m.addFactor(std::make_unique<LinearFactor>(t.A, t.c), nullptr, blocks, drop);
    }
    ASSERT_TRUE(m.marginalize());
    ASSERT_EQ(m.keptBlocks(), std::vector<double*>(block.begin() + 1, block.begin() + frames));
    *J = m.jacobian();
    *r = m.residual();
  };
  MatrixXd J_forward, J_reversed;
  VectorXd r_forward, r_reversed;
  prior(false, &J_forward, &r_forward);
  prior(true, &J_reversed, &r_reversed);
  ASSERT_EQ(J_forward.rows(), J_reversed.rows());
  EXPECT_TRUE((J_forward.array() == J_reversed.array()).all()) << (J_forward - J_reversed).norm();
  EXPECT_TRUE((r_forward.array() == r_reversed.array()).all()) << (r_forward - r_reversed).norm();
}

TEST(PoseManifold, PlusMinusRoundTrip) {
  PoseManifold m;
  const std::vector<double> x = poseBlock(Vector3d(1, 2, 3), math::expQuat(Vector3d(0.3, -0.2, 0.9)));
  const double delta[6] = {0.1, -0.2, 0.05, 0.02, -0.03, 0.04};
  double y[7], back[6];
  m.Plus(x.data(), delta, y);
  m.Minus(y, x.data(), back);
  for (int i = 0; i < 6; ++i) EXPECT_NEAR(back[i], delta[i], 1e-12);
  // Right perturbation: q_y = q_x * Exp(dtheta).
  const Quaterniond qx(x[6], x[3], x[4], x[5]), qy(y[6], y[3], y[4], y[5]);
  EXPECT_LT(math::logQuat((qx * math::expQuat(Vector3d(0.02, -0.03, 0.04))).conjugate() * qy).norm(), 1e-12);
}
