// The section 4.4 cache: equality with direct integration in any query order,
// invalidation on bias changes, accuracy against the true trajectory for
// positive and negative offsets, and the Jacobians against central differences.
#include "td_vio/imu/propagation_cache.h"
#include "td_vio/math/so3.h"
#include "trajectory_fixture.h"

#include <gtest/gtest.h>

#include <random>

using namespace td_vio;
using Eigen::Matrix3d;
using Eigen::Quaterniond;
using Eigen::Vector3d;

namespace {

double maxDifference(const ImuDelta& a, const ImuDelta& b) {
  double m = (a.alpha - b.alpha).cwiseAbs().maxCoeff();
  m = std::max(m, (a.beta - b.beta).cwiseAbs().maxCoeff());
  m = std::max(m, math::logQuat(a.gamma.conjugate() * b.gamma).cwiseAbs().maxCoeff());
  m = std::max(m, (a.J_bias - b.J_bias).cwiseAbs().maxCoeff());
  m = std::max(m, std::abs(a.dt - b.dt));
  return m;
}

struct Fixture {
  test_support::SmoothTrajectory traj{21};
  Vector3d ba{0.08, -0.12, 0.05}, bg{0.006, -0.004, 0.01};
  // Frame time off the 200 Hz grid, as image stamps are.
  double t_k = 2.0123;
  std::vector<ImuSample> samples = traj.samples(1.7, 2.3, 200.0, ba, bg);
};

}  // namespace

TEST(PropagationCache, EveryQueryEqualsDirectIntegrationInRandomOrder) {
  Fixture f;
  PropagationCache cache(f.t_k, f.samples, f.ba, f.bg);
  std::mt19937 rng(1);
  std::uniform_real_distribution<double> td(-0.150, 0.150);
  std::vector<double> queries;
  for (int i = 0; i < 300; ++i) queries.push_back(td(rng));
  // Exact reading times and t_k itself are edge cases of the map lookup.
  queries.push_back(0.0);
  queries.push_back(f.samples[70].t - f.t_k);
  queries.push_back(f.samples[50].t - f.t_k);
  std::shuffle(queries.begin(), queries.end(), rng);
  for (double q : queries) {
    const ImuDelta cached = cache.delta(f.t_k + q);
    const ImuDelta direct = integrateDirect(f.t_k, f.samples, f.t_k + q, f.ba, f.bg);
    ASSERT_LT(maxDifference(cached, direct), 1e-9) << "td = " << q;
    EXPECT_NEAR(cached.dt, q, 1e-12);
  }
  // Every reading within +-150 ms of t_k is stored once, plus t_k itself.
  EXPECT_LE(cache.entries(), 62u);
  EXPECT_GE(cache.entries(), 55u);
}

TEST(PropagationCache, RepeatedQueriesCostOneFractionalStep) {
  Fixture f;
  PropagationCache cache(f.t_k, f.samples, f.ba, f.bg);
  cache.delta(f.t_k + 0.0731);
  const uint64_t after_first = cache.steps();
  EXPECT_EQ(after_first, 16u);  // 15 readings in (t_k, t_k + 73.1 ms] plus the fraction
  cache.delta(f.t_k + 0.0735);
  EXPECT_EQ(cache.steps(), after_first + 1);
  cache.delta(f.t_k + 0.0735);  // same time again (every residual of a frame): nothing to integrate
  EXPECT_EQ(cache.steps(), after_first + 1);
  cache.delta(f.t_k + 0.0802);  // one more reading, then the fraction
  EXPECT_EQ(cache.steps(), after_first + 3);
  cache.delta(f.t_k - 0.0311);  // backwards: 6 readings, then the fraction
  EXPECT_EQ(cache.steps(), after_first + 10);
}

TEST(PropagationCache, EntriesSurviveSmallBiasChangesAndDropOnLargeOnes) {
  Fixture f;
  PropagationCache cache(f.t_k, f.samples, f.ba, f.bg);
  for (double q : {-0.1, 0.1}) cache.delta(f.t_k + q);
  const size_t full = cache.entries();
  ASSERT_GT(full, 30u);

  EXPECT_FALSE(cache.setBias(f.ba + Vector3d(0.05, 0, 0), f.bg + Vector3d(0, 0.005, 0)));
  EXPECT_EQ(cache.entries(), full);

  const Vector3d ba2 = f.ba + Vector3d(0.3, 0, 0), bg2 = f.bg + Vector3d(0, 0.02, 0);
  EXPECT_TRUE(cache.setBias(ba2, bg2));
  EXPECT_EQ(cache.entries(), 1u);
  for (double q : {-0.12, 0.04, 0.11}) {
    EXPECT_LT(maxDifference(cache.delta(f.t_k + q),
                            integrateDirect(f.t_k, f.samples, f.t_k + q, ba2, bg2)), 1e-9);
  }
}

TEST(PropagationCache, PropagatedStateMatchesTheTrajectoryForBothSigns) {
  Fixture f;
  PropagationCache cache(f.t_k, f.samples, f.ba, f.bg);
  const NavState x_k = f.traj.state(f.t_k, f.ba, f.bg);
  for (double td : {-0.15, -0.06, -0.0173, 0.0, 0.0089, 0.06, 0.15}) {
    const PropagatedState s = cache.propagate(x_k, td, f.traj.g_w());
    const double t = f.t_k + td;
    // Mid-point at 200 Hz: ~1e-5 m over 150 ms on this motion.
    EXPECT_LT((s.p_w_b - f.traj.p(t)).norm(), 5e-5) << td;
    EXPECT_LT((s.v_w_b - f.traj.v(t)).norm(), 5e-4) << td;
    EXPECT_LT(math::logQuat(s.q_w_b.conjugate() * f.traj.q(t)).norm(), 1e-5) << td;
    EXPECT_LT((s.omega_b - f.traj.omega_b(t)).norm(), 2e-3) << td;  // linear interpolation of the rate
  }
}

TEST(PropagationCache, JacobiansMatchCentralDifferences) {
  Fixture f;
  PropagationCache cache(f.t_k, f.samples, f.ba, f.bg);
  const NavState x_k = f.traj.state(f.t_k, f.ba, f.bg);
  auto error = [](const PropagatedState& a, const PropagatedState& b) {
    Eigen::Matrix<double, 9, 1> e;
    e.segment<3>(0) = a.p_w_b - b.p_w_b;
    e.segment<3>(3) = math::logQuat(b.q_w_b.conjugate() * a.q_w_b);
    e.segment<3>(6) = a.v_w_b - b.v_w_b;
    return e;
  };
  for (double td : {-0.1234, -0.0417, 0.0052, 0.0866, 0.1391}) {
    const PropagatedState s = cache.propagate(x_k, td, f.traj.g_w());
    const double eps = 1e-6;
    Eigen::Matrix<double, 9, 15> J_num;
    for (int j = 0; j < 15; ++j) {
      auto shifted = [&](double sign) {
        NavState x = x_k;
        const double e = sign * eps;
        if (j < 3) x.p_w_b[j] += e;
        else if (j < 6) x.q_w_b = x.q_w_b * math::expQuat(Vector3d::Unit(j - 3) * e);
        else if (j < 9) x.v_w_b[j - 6] += e;
        else if (j < 12) x.ba[j - 9] += e;
        else x.bg[j - 12] += e;
        return cache.propagate(x, td, f.traj.g_w());
      };
      J_num.col(j) = (error(shifted(1), s) - error(shifted(-1), s)) / (2 * eps);
    }
    EXPECT_LT((s.J_state - J_num).cwiseAbs().maxCoeff(), 1e-6) << "td " << td << "\n"
                                                              << s.J_state << "\n\n" << J_num;
    const Eigen::Matrix<double, 9, 1> J_td_num =
        (error(cache.propagate(x_k, td + eps, f.traj.g_w()), s) -
         error(cache.propagate(x_k, td - eps, f.traj.g_w()), s)) / (2 * eps);
    EXPECT_LT((s.J_td - J_td_num).cwiseAbs().maxCoeff(), 1e-6) << "td " << td << "\n"
                                                             << s.J_td.transpose() << "\n"
                                                             << J_td_num.transpose();
  }
}

// The bias columns use the first-order model; against a full re-integration
// at perturbed biases they hold to the model's second-order error.
TEST(PropagationCache, BiasJacobiansMatchReintegration) {
  Fixture f;
  const NavState x_k = f.traj.state(f.t_k, f.ba, f.bg);
  for (double td : {-0.09, 0.11}) {
    PropagationCache cache(f.t_k, f.samples, f.ba, f.bg);
    const PropagatedState s = cache.propagate(x_k, td, f.traj.g_w());
    const double eps = 1e-5;
    for (int j = 9; j < 15; ++j) {
      auto reintegrated = [&](double sign) {
        NavState x = x_k;
        (j < 12 ? x.ba[j - 9] : x.bg[j - 12]) += sign * eps;
        PropagationCache fresh(f.t_k, f.samples, x.ba, x.bg);
        return fresh.propagate(x, td, f.traj.g_w());
      };
      const PropagatedState p = reintegrated(1), m = reintegrated(-1);
      Eigen::Matrix<double, 9, 1> col;
      col.segment<3>(0) = (p.p_w_b - m.p_w_b) / (2 * eps);
      col.segment<3>(3) = (math::logQuat(s.q_w_b.conjugate() * p.q_w_b) -
                           math::logQuat(s.q_w_b.conjugate() * m.q_w_b)) / (2 * eps);
      col.segment<3>(6) = (p.v_w_b - m.v_w_b) / (2 * eps);
      EXPECT_LT((s.J_state.col(j) - col).cwiseAbs().maxCoeff(), 1e-6) << "td " << td << " col " << j;
    }
  }
}

TEST(PropagationCache, QueriesOutsideTheReadingsAreRejected) {
  Fixture f;
  PropagationCache cache(f.t_k, f.samples, f.ba, f.bg);
  EXPECT_THROW(cache.delta(f.t_k + 0.5), std::out_of_range);
  EXPECT_THROW(cache.delta(f.t_k - 0.5), std::out_of_range);
  EXPECT_THROW(PropagationCache(3.0, f.samples, f.ba, f.bg), std::out_of_range);
  std::vector<ImuSample> unordered = f.samples;
  std::swap(unordered[3], unordered[4]);
  EXPECT_THROW(PropagationCache(f.t_k, unordered, f.ba, f.bg), std::invalid_argument);
}
