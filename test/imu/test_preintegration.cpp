// Preintegration against closed-form motion, exact deltas of a smooth
// trajectory, a Monte-Carlo covariance and finite-difference bias Jacobians.
#include "td_vio/imu/preintegration.h"
#include "td_vio/math/so3.h"
#include "trajectory_fixture.h"

#include <gtest/gtest.h>

#include <random>

using namespace td_vio;
using Eigen::Matrix3d;
using Eigen::Quaterniond;
using Eigen::Vector3d;

namespace {

Preintegration integrate(const std::vector<ImuSample>& s, const Vector3d& ba, const Vector3d& bg,
                         const ImuNoise& noise = ImuNoise()) {
  Preintegration pre(s.front(), ba, bg, noise);
  for (size_t i = 1; i < s.size(); ++i) pre.push(s[i]);
  return pre;
}

// Exact deltas of the trajectory between t0 and t1 (eq. 2 solved for them).
void exactDeltas(const test_support::SmoothTrajectory& traj, double t0, double t1, Vector3d* alpha,
                 Vector3d* beta, Quaterniond* gamma) {
  const double dt = t1 - t0;
  const Matrix3d R_b_w = traj.R(t0).transpose();
  *alpha = R_b_w * (traj.p(t1) - traj.p(t0) - traj.v(t0) * dt + 0.5 * traj.g_w() * dt * dt);
  *beta = R_b_w * (traj.v(t1) - traj.v(t0) + traj.g_w() * dt);
  *gamma = Quaterniond(R_b_w * traj.R(t1));
}

}  // namespace

// Constant body rate w and constant specific force f in the body frame have
// closed-form deltas: gamma = Exp(w t), beta = (int_0^t Exp(w s) ds) f,
// alpha = (int_0^t int_0^s Exp(w u) du ds) f.
TEST(Preintegration, ConstantRateAndAccelerationClosedForm) {
  const Vector3d w(0.3, -0.8, 0.5), f(1.0, -2.0, 9.0);
  const double T = 1.0, rate = 200.0;
  std::vector<ImuSample> s;
  for (int i = 0; i <= 200; ++i) s.push_back({i / rate, f, w});
  const Preintegration pre = integrate(s, Vector3d::Zero(), Vector3d::Zero());

  const double n = w.norm(), th = n * T;
  const Matrix3d K = math::skew(w / n);
  const Matrix3d I = Matrix3d::Identity();
  const Matrix3d int1 = T * I + (1 - std::cos(th)) / n * K + (T - std::sin(th) / n) * K * K;
  const Matrix3d int2 = 0.5 * T * T * I + (T - std::sin(th) / n) / n * K +
                        (0.5 * T * T - (1 - std::cos(th)) / (n * n)) * K * K;
  // Rotation is exact for a constant rate; the trapezoid on R(t) f errs by at
  // most T * dt^2 * |w|^2 * |f| / 12 ~ 2.1e-5 here.
  EXPECT_LT(math::logQuat(pre.delta().gamma.conjugate() * math::expQuat(w * T)).norm(), 1e-12);
  EXPECT_LT((pre.delta().beta - int1 * f).norm(), 3e-5);
  EXPECT_LT((pre.delta().alpha - int2 * f).norm(), 3e-5);
  EXPECT_NEAR(pre.dt(), T, 1e-12);
}

// Second-order convergence to the exact deltas of a smooth trajectory: the
// error at 4 kHz is ~400x smaller than at 200 Hz.
TEST(Preintegration, ConvergesToExactDeltasOfSmoothTrajectory) {
  for (unsigned seed : {1u, 2u, 3u}) {
    test_support::SmoothTrajectory traj(seed);
    const Vector3d ba(0.05, -0.1, 0.08), bg(0.004, -0.002, 0.003);
    const double t0 = 0.3, t1 = 0.35;  // one 20 Hz frame interval
    Vector3d alpha, beta;
    Quaterniond gamma;
    exactDeltas(traj, t0, t1, &alpha, &beta, &gamma);
    double err[2];
    int k = 0;
    for (double rate : {200.0, 4000.0}) {
      const Preintegration pre = integrate(traj.samples(t0, t1, rate, ba, bg), ba, bg);
      err[k++] = (pre.delta().alpha - alpha).norm() + (pre.delta().beta - beta).norm() +
                 math::logQuat(gamma.conjugate() * pre.delta().gamma).norm();
    }
    EXPECT_LT(err[0], 2e-4) << "seed " << seed;
    EXPECT_LT(err[1], err[0] / 100.0) << "seed " << seed;
  }
}

TEST(Preintegration, ResidualVanishesOnTheTrueTrajectory) {
  test_support::SmoothTrajectory traj(7);
  const Vector3d ba(0.1, 0.0, -0.1), bg(0.01, 0.0, 0.0);
  const double t0 = 1.0, t1 = 1.05;
  const Preintegration pre = integrate(traj.samples(t0, t1, 4000.0, ba, bg), ba, bg);
  const Vector15d r = pre.residual(traj.state(t0, ba, bg), traj.state(t1, ba, bg), traj.g_w());
  EXPECT_LT(r.norm(), 1e-6) << r.transpose();
  // A 1 cm position error at t1 shows up one to one.
  NavState x1 = traj.state(t1, ba, bg);
  x1.p_w_b.x() += 0.01;
  EXPECT_NEAR(pre.residual(traj.state(t0, ba, bg), x1, traj.g_w()).segment<3>(kP).norm(), 0.01, 1e-6);
}

// The 15x15 covariance against the sample covariance of the deltas under the
// noise the model assumes: white noise per reading (shared by two steps) and
// a bias random walk per step.
TEST(Preintegration, CovarianceMatchesMonteCarlo) {
  test_support::SmoothTrajectory traj(11);
  ImuNoise noise;
  noise.acc_n = 0.08;
  noise.gyr_n = 0.004;
  noise.acc_w = 0.5;   // inflated so that the bias walk visibly feeds alpha, beta
  noise.gyr_w = 0.05;
  const double t0 = 0.2, t1 = 0.4, rate = 200.0;  // 40 steps
  const std::vector<ImuSample> clean = traj.samples(t0, t1, rate);
  const Preintegration pre = integrate(clean, Vector3d::Zero(), Vector3d::Zero(), noise);

  std::mt19937 rng(42);
  std::normal_distribution<double> n01(0.0, 1.0);
  auto randn = [&]() { return Vector3d(n01(rng), n01(rng), n01(rng)); };
  const int runs = 4000;
  std::vector<Vector15d> errors;
  errors.reserve(runs);
  for (int r = 0; r < runs; ++r) {
    Vector3d ba = Vector3d::Zero(), bg = Vector3d::Zero();
    std::vector<ImuSample> noisy = clean;
    for (size_t i = 0; i < noisy.size(); ++i) {
      if (i > 0) {
        const double dt = noisy[i].t - noisy[i - 1].t;
        ba += noise.acc_w * dt * randn();
        bg += noise.gyr_w * dt * randn();
      }
      noisy[i].acc += ba + noise.acc_n * randn();
      noisy[i].gyr += bg + noise.gyr_n * randn();
    }
    ImuDelta d = ImuDelta::start(noisy.front());
    for (size_t i = 1; i < noisy.size(); ++i) midpointStep(noisy[i], Vector3d::Zero(), Vector3d::Zero(), &d);
    Vector15d e;
    e.segment<3>(kP) = d.alpha - pre.delta().alpha;
    e.segment<3>(kTheta) = math::logQuat(pre.delta().gamma.conjugate() * d.gamma);
    e.segment<3>(kV) = d.beta - pre.delta().beta;
    // Error convention of the model: computed minus true, and for the biases
    // linearisation minus true (the linearisation bias stays zero).
    e.segment<3>(kBa) = -ba;
    e.segment<3>(kBg) = -bg;
    errors.push_back(e);
  }
  Vector15d mean = Vector15d::Zero();
  for (const auto& e : errors) mean += e / runs;
  Matrix15d mc = Matrix15d::Zero();
  for (const auto& e : errors) mc += (e - mean) * (e - mean).transpose() / (runs - 1);

  // With 4000 runs a variance is estimated to sqrt(2/4000) = 2.2 %; 10 % is
  // more than 4 sigma. Whitened by the model, the sample covariance must be
  // identity to ~1/sqrt(4000) = 1.6 % per entry, off-diagonals included.
  const Matrix15d& P = pre.covariance();
  for (int i = 0; i < 15; ++i)
    EXPECT_NEAR(mc(i, i) / P(i, i), 1.0, 0.10) << "diagonal " << i;
  Eigen::LLT<Matrix15d> llt(P);
  ASSERT_EQ(llt.info(), Eigen::Success);
  const Matrix15d L = llt.matrixL();
  const Matrix15d W = L.triangularView<Eigen::Lower>().solve(
      L.triangularView<Eigen::Lower>().solve(mc).transpose());
  EXPECT_LT((W - Matrix15d::Identity()).cwiseAbs().maxCoeff(), 0.10) << W;
}

TEST(Preintegration, BiasJacobiansMatchFiniteDifferences) {
  test_support::SmoothTrajectory traj(5);
  const Vector3d ba(0.1, -0.2, 0.05), bg(0.01, 0.005, -0.02);
  const std::vector<ImuSample> s = traj.samples(0.5, 0.6, 200.0, ba, bg);
  const Preintegration pre = integrate(s, ba, bg);
  const double eps = 1e-6;
  Matrix15x6d J_num = Matrix15x6d::Zero();
  for (int j = 0; j < 6; ++j) {
    Vector3d dba = Vector3d::Zero(), dbg = Vector3d::Zero();
    (j < 3 ? dba : dbg)[j % 3] = eps;
    const Preintegration p = integrate(s, ba + dba, bg + dbg);
    const Preintegration m = integrate(s, ba - dba, bg - dbg);
    J_num.block<3, 1>(kP, j) = (p.delta().alpha - m.delta().alpha) / (2 * eps);
    J_num.block<3, 1>(kTheta, j) = (math::logQuat(pre.delta().gamma.conjugate() * p.delta().gamma) -
                                    math::logQuat(pre.delta().gamma.conjugate() * m.delta().gamma)) /
                                   (2 * eps);
    J_num.block<3, 1>(kV, j) = (p.delta().beta - m.delta().beta) / (2 * eps);
    J_num(kBa + j, j) = 1.0;
  }
  EXPECT_LT((pre.delta().J_bias - J_num).cwiseAbs().maxCoeff(), 1e-7)
      << pre.delta().J_bias << "\n\n" << J_num;
}

TEST(Preintegration, FirstOrderCorrectionAndRepropagation) {
  test_support::SmoothTrajectory traj(9);
  const Vector3d ba(0.1, -0.2, 0.05), bg(0.01, 0.005, -0.02);
  const std::vector<ImuSample> s = traj.samples(0.5, 0.55, 200.0, ba, bg);
  Preintegration pre = integrate(s, Vector3d::Zero(), Vector3d::Zero());
  const Preintegration exact = integrate(s, ba, bg);

  // Small change: first order absorbs it (errors quadratic in the change).
  const Vector3d dba(0.02, -0.01, 0.01), dbg(0.002, -0.001, 0.003);
  Preintegration near = integrate(s, ba - dba, bg - dbg);
  EXPECT_FALSE(near.needsRepropagation(ba, bg));
  Vector3d alpha, beta;
  Quaterniond gamma;
  near.corrected(ba, bg, &alpha, &beta, &gamma);
  const double err_corrected = (alpha - exact.delta().alpha).norm() + (beta - exact.delta().beta).norm() +
                               math::logQuat(gamma.conjugate() * exact.delta().gamma).norm();
  const double err_plain = (near.delta().alpha - exact.delta().alpha).norm() +
                           (near.delta().beta - exact.delta().beta).norm() +
                           math::logQuat(near.delta().gamma.conjugate() * exact.delta().gamma).norm();
  EXPECT_LT(err_corrected, err_plain / 100.0);

  // Far change (|dbg| = 0.02 > 0.01): repropagation reproduces a fresh integration.
  EXPECT_TRUE(pre.needsRepropagation(ba, bg));
  pre.repropagate(ba, bg);
  EXPECT_FALSE(pre.needsRepropagation(ba, bg));
  EXPECT_LT((pre.delta().alpha - exact.delta().alpha).norm(), 1e-15);
  EXPECT_LT((pre.covariance() - exact.covariance()).norm(), 1e-18);
}

TEST(Preintegration, RejectsReadingsGoingBackInTime) {
  Preintegration pre(ImuSample{1.0, Vector3d(0, 0, 9.81), Vector3d::Zero()}, Vector3d::Zero(),
                     Vector3d::Zero(), ImuNoise());
  pre.push(ImuSample{1.005, Vector3d(0, 0, 9.81), Vector3d::Zero()});
  EXPECT_THROW(pre.push(ImuSample{1.001, Vector3d(0, 0, 9.81), Vector3d::Zero()}), std::invalid_argument);
  EXPECT_NEAR(pre.dt(), 0.005, 1e-15);  // the bad reading left no trace
}

TEST(Preintegration, OverReadingsEqualsReadingByReading) {
  // The constructor from all readings (what the estimator and the
  // initialiser use) integrates exactly as the first reading plus push.
  const test_support::SmoothTrajectory traj(13);
  const Vector3d ba(0.02, -0.01, 0.03), bg(0.001, 0.002, -0.001);
  const std::vector<ImuSample> s = traj.samples(0.5, 0.75, 200.0, ba, bg);
  const Preintegration one_by_one = integrate(s, ba, bg);
  const Preintegration all(s, ba, bg, ImuNoise());
  EXPECT_EQ(all.delta().alpha, one_by_one.delta().alpha);
  EXPECT_EQ(all.delta().beta, one_by_one.delta().beta);
  EXPECT_EQ(all.delta().gamma.coeffs(), one_by_one.delta().gamma.coeffs());
  EXPECT_EQ(all.covariance(), one_by_one.covariance());
  EXPECT_THROW(Preintegration(std::vector<ImuSample>(), ba, bg, ImuNoise()), std::invalid_argument);
}
