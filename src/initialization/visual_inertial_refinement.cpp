#include "td_vio/initialization/visual_inertial_refinement.h"

#include "td_vio/estimator/imu_factor.h"
#include "td_vio/estimator/parameter_blocks.h"
#include "td_vio/math/so3.h"

#include <ceres/ceres.h>

#include <array>
#include <cmath>
#include <sstream>

namespace td_vio {

namespace {

// Reprojection of a world landmark into the camera of a frame block (pose
// only; velocity and td unused). Jacobians on the frame's tangent space in
// its ambient columns (parameter_blocks.h).
class InitReprojectionFactor : public ceres::SizedCostFunction<2, kFrameSize, 3> {
 public:
  InitReprojectionFactor(const Eigen::Vector2d& xy, const Eigen::Matrix3d& R_b_c,
                         const Eigen::Vector3d& p_b_c, double sqrt_info)
      : xy_(xy), R_c_b_(R_b_c.transpose()), p_b_c_(p_b_c), sqrt_info_(sqrt_info) {}

  bool Evaluate(double const* const* parameters, double* residuals, double** jacobians) const override {
    const Eigen::Vector3d p = posePosition(parameters[0]);
    const Eigen::Matrix3d R_w_b = poseRotation(parameters[0]).normalized().toRotationMatrix();
    const Eigen::Map<const Eigen::Vector3d> P(parameters[1]);
    const Eigen::Vector3d p_b = R_w_b.transpose() * (P - p);
    const Eigen::Vector3d p_c = R_c_b_ * (p_b - p_b_c_);
    const double z = p_c.z();
    if (!(z > 1e-6)) {
      // Behind the camera: a constant large residual without gradient.
      residuals[0] = residuals[1] = sqrt_info_ * 1.0;
      if (jacobians) {
        if (jacobians[0]) std::fill(jacobians[0], jacobians[0] + 2 * kFrameSize, 0.0);
        if (jacobians[1]) std::fill(jacobians[1], jacobians[1] + 6, 0.0);
      }
      return true;
    }
    Eigen::Map<Eigen::Vector2d> r(residuals);
    r = sqrt_info_ * (p_c.head<2>() / z - xy_);
    if (!jacobians) return true;
    Eigen::Matrix<double, 2, 3> D;
    D << 1.0 / z, 0.0, -p_c.x() / (z * z), 0.0, 1.0 / z, -p_c.y() / (z * z);
    D *= sqrt_info_;
    const Eigen::Matrix<double, 2, 3> DR = D * R_c_b_;
    if (jacobians[0]) {
      Eigen::Map<Eigen::Matrix<double, 2, kFrameSize, Eigen::RowMajor>> J(jacobians[0]);
      J.setZero();
      J.block<2, 3>(0, kFrameP) = -DR * R_w_b.transpose();
      // Right perturbation R_w_b Exp(dtheta): p_b -> p_b + [p_b]x dtheta.
      J.block<2, 3>(0, kFrameQ) = DR * math::skew(p_b);
    }
    if (jacobians[1]) {
      Eigen::Map<Eigen::Matrix<double, 2, 3, Eigen::RowMajor>> J(jacobians[1]);
      J = DR * R_w_b.transpose();
    }
    return true;
  }

 private:
  Eigen::Vector2d xy_;
  Eigen::Matrix3d R_c_b_;
  Eigen::Vector3d p_b_c_;
  double sqrt_info_;
};

// Gauge of the window: frame 0's position and world yaw held at their entry
// values (roll and pitch free, so that gravity can move in the body frames).
class GaugePriorFactor : public ceres::SizedCostFunction<4, kFrameSize> {
 public:
  GaugePriorFactor(const Eigen::Vector3d& p0, const Eigen::Quaterniond& q0, double w)
      : p0_(p0), q0_(q0), w_(w) {}

  bool Evaluate(double const* const* parameters, double* residuals, double** jacobians) const override {
    const Eigen::Vector3d p = posePosition(parameters[0]);
    const Eigen::Quaterniond q = poseRotation(parameters[0]).normalized();
    const Eigen::Matrix3d R0 = q0_.toRotationMatrix();
    // Rotation change in the world frame, its z component is the yaw change.
    const Eigen::Vector3d dtheta_w = R0 * math::logQuat(q0_.conjugate() * q);
    Eigen::Map<Eigen::Vector4d> r(residuals);
    r.head<3>() = w_ * (p - p0_);
    r(3) = w_ * dtheta_w.z();
    if (jacobians && jacobians[0]) {
      Eigen::Map<Eigen::Matrix<double, 4, kFrameSize, Eigen::RowMajor>> J(jacobians[0]);
      J.setZero();
      J.block<3, 3>(0, kFrameP) = w_ * Eigen::Matrix3d::Identity();
      // d(R0 Log(q0^-1 q Exp(d)))/dd ~ R0 Jr^-1; on the z row of the world frame.
      const Eigen::Matrix3d Jr_inv = math::rightJacobianInverse(math::logQuat(q0_.conjugate() * q));
      J.block<1, 3>(3, kFrameQ) = w_ * (R0 * Jr_inv).row(2);
    }
    return true;
  }

 private:
  Eigen::Vector3d p0_;
  Eigen::Quaterniond q0_;
  double w_;
};

// Gaussian prior on a bias block [ba, bg].
class BiasPriorFactor : public ceres::SizedCostFunction<6, kBiasSize> {
 public:
  BiasPriorFactor(const Eigen::Matrix<double, 6, 1>& mean, const Eigen::Matrix<double, 6, 1>& sqrt_info)
      : mean_(mean), w_(sqrt_info) {}
  bool Evaluate(double const* const* parameters, double* residuals, double** jacobians) const override {
    for (int i = 0; i < 6; ++i) residuals[i] = w_(i) * (parameters[0][i] - mean_(i));
    if (jacobians && jacobians[0]) {
      std::fill(jacobians[0], jacobians[0] + 36, 0.0);
      for (int i = 0; i < 6; ++i) jacobians[0][i * 6 + i] = w_(i);
    }
    return true;
  }

 private:
  Eigen::Matrix<double, 6, 1> mean_, w_;
};

// The states as the estimator's parameter blocks: xb[k] pose, velocity and
// td (0, held), bb[k] the biases.
void packStates(const std::vector<NavState>& states, std::vector<std::array<double, kFrameSize>>* xb,
                std::vector<std::array<double, kBiasSize>>* bb) {
  for (size_t k = 0; k < states.size(); ++k) {
    const NavState& x = states[k];
    Eigen::Map<Eigen::Vector3d>((*xb)[k].data() + kFrameP) = x.p_w_b;
    Eigen::Map<Eigen::Quaterniond>((*xb)[k].data() + kFrameQ) = x.q_w_b.normalized();
    Eigen::Map<Eigen::Vector3d>((*xb)[k].data() + kFrameV) = x.v_w_b;
    (*xb)[k][kFrameTd] = 0.0;
    Eigen::Map<Eigen::Vector3d>((*bb)[k].data() + kBiasA) = x.ba;
    Eigen::Map<Eigen::Vector3d>((*bb)[k].data() + kBiasG) = x.bg;
  }
}

void unpackStates(const std::vector<std::array<double, kFrameSize>>& xb,
                  const std::vector<std::array<double, kBiasSize>>& bb, std::vector<NavState>* states) {
  for (size_t k = 0; k < states->size(); ++k) {
    NavState& x = (*states)[k];
    x.p_w_b = Eigen::Map<const Eigen::Vector3d>(xb[k].data() + kFrameP);
    x.q_w_b = Eigen::Map<const Eigen::Quaterniond>(xb[k].data() + kFrameQ).normalized();
    x.v_w_b = Eigen::Map<const Eigen::Vector3d>(xb[k].data() + kFrameV);
    x.ba = Eigen::Map<const Eigen::Vector3d>(bb[k].data() + kBiasA);
    x.bg = Eigen::Map<const Eigen::Vector3d>(bb[k].data() + kBiasG);
  }
}

// Frames of the window that see each landmark of pts.
std::map<int, int> framesSeeing(const std::vector<SfmFrame>& frames, const std::map<int, std::array<double, 3>>& pts) {
  std::map<int, int> seen;
  for (size_t k = 0; k < frames.size(); ++k)
    for (size_t i = 0; i < frames[k].ids.size(); ++i)
      if (pts.count(frames[k].ids[i])) ++seen[frames[k].ids[i]];
  return seen;
}

// The reprojections of the landmarks seen in two frames or more; returns
// their number.
int addReprojections(const std::vector<SfmFrame>& frames, const std::map<int, int>& seen, const Eigen::Matrix3d& R_b_c,
                     const Eigen::Vector3d& p_b_c, double sqrt_info, ceres::LossFunction* huber,
                     std::vector<std::array<double, kFrameSize>>* xb, std::map<int, std::array<double, 3>>* pts,
                     ceres::Problem* problem) {
  int n_obs = 0;
  for (size_t k = 0; k < frames.size(); ++k)
    for (size_t i = 0; i < frames[k].ids.size(); ++i) {
      const auto it = pts->find(frames[k].ids[i]);
      if (it == pts->end() || seen.at(frames[k].ids[i]) < 2) continue;
      problem->AddResidualBlock(new InitReprojectionFactor(frames[k].xy[i], R_b_c, p_b_c, sqrt_info),
                                huber, (*xb)[k].data(), it->second.data());
      ++n_obs;
    }
  return n_obs;
}

// The gauge prior on frame 0 and the bias prior on its bias block.
void addPriors(const NavState& x0, const RefinementOptions& opt, double* xb0, double* bb0, ceres::Problem* problem) {
  problem->AddResidualBlock(new GaugePriorFactor(x0.p_w_b, x0.q_w_b.normalized(), 1e4), nullptr, xb0);
  Eigen::Matrix<double, 6, 1> mean, w;
  mean.head<3>().setZero();
  mean.tail<3>() = x0.bg;
  w.head<3>().setConstant(1.0 / opt.acc_bias_prior);
  w.tail<3>().setConstant(1.0 / opt.gyro_bias_prior);
  problem->AddResidualBlock(new BiasPriorFactor(mean, w), nullptr, bb0);
}

ceres::Solver::Options solverOptions(const RefinementOptions& opt) {
  ceres::Solver::Options so;
  so.linear_solver_type = ceres::DENSE_SCHUR;
  // Gauss-Newton steps from the start: the initial point is close, and a
  // damped start crawls along the weakly observed scale and accelerometer
  // bias (19 iterations instead of 5 on a V1_01 window).
  so.initial_trust_region_radius = opt.initial_trust_region;
  so.max_num_iterations = opt.max_iterations;
  so.max_solver_time_in_seconds = opt.max_seconds;
  so.function_tolerance = 1e-6;
  so.logging_type = ceres::SILENT;
  so.num_threads = 1;
  return so;
}

// Sum of the squared reprojection errors on the virtual focal, over the
// observations the refinement used.
double reprojectionSquares(const std::vector<NavState>& states, const std::map<int, Eigen::Vector3d>& points,
                           const std::vector<SfmFrame>& frames, const std::map<int, int>& seen,
                           const Eigen::Matrix3d& R_b_c, const Eigen::Vector3d& p_b_c, double focal) {
  double sq = 0.0;
  for (size_t k = 0; k < states.size(); ++k) {
    const NavState& x = states[k];
    for (size_t i = 0; i < frames[k].ids.size(); ++i) {
      const auto it = points.find(frames[k].ids[i]);
      if (it == points.end() || seen.at(frames[k].ids[i]) < 2) continue;
      const Eigen::Vector3d pc = R_b_c.transpose() * (x.q_w_b.conjugate() * (it->second - x.p_w_b) - p_b_c);
      const double e = pc.z() > 1e-6 ? focal * (pc.head<2>() / pc.z() - frames[k].xy[i]).norm() : focal;
      sq += e * e;
    }
  }
  return sq;
}

}  // namespace

bool refineVisualInertial(std::vector<NavState>* states, std::map<int, Eigen::Vector3d>* points,
                          const std::vector<SfmFrame>& frames,
                          const std::vector<std::shared_ptr<const Preintegration>>& pre,
                          const Eigen::Matrix3d& R_b_c, const Eigen::Vector3d& p_b_c,
                          const Eigen::Vector3d& g_w, const RefinementOptions& opt,
                          RefinementResult* res, std::string* why_not) {
  auto fail = [&](const std::string& s) {
    if (why_not) *why_not = s;
    return false;
  };
  const int K = static_cast<int>(states->size());
  if (K < 2 || static_cast<int>(frames.size()) != K || static_cast<int>(pre.size()) != K - 1)
    return fail("refinement: inconsistent window");

  std::vector<std::array<double, kFrameSize>> xb(K);
  std::vector<std::array<double, kBiasSize>> bb(K);
  packStates(*states, &xb, &bb);
  std::map<int, std::array<double, 3>> pts;
  for (const auto& kv : *points) pts[kv.first] = {kv.second.x(), kv.second.y(), kv.second.z()};

  ceres::Problem::Options po;
  po.manifold_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  ceres::Problem problem(po);
  FrameStateManifold frame_manifold(false);  // td held
  std::unique_ptr<ceres::Manifold> bias_manifold;
  if (!opt.estimate_acc_bias) bias_manifold.reset(new ceres::SubsetManifold(kBiasSize, {kBiasA, kBiasA + 1, kBiasA + 2}));
  for (int k = 0; k < K; ++k) {
    problem.AddParameterBlock(xb[k].data(), kFrameSize, &frame_manifold);
    problem.AddParameterBlock(bb[k].data(), kBiasSize);
    if (bias_manifold) problem.SetManifold(bb[k].data(), bias_manifold.get());
  }
  for (int k = 0; k + 1 < K; ++k)
    problem.AddResidualBlock(new ImuFactor(pre[k], g_w), nullptr, xb[k].data(), bb[k].data(),
                             xb[k + 1].data(), bb[k + 1].data());
  const double sqrt_info = opt.focal / opt.pixel_sigma;
  // One loss for all reprojections; the problem owns it once added.
  ceres::LossFunction* huber = new ceres::HuberLoss(opt.huber_px / opt.pixel_sigma);
  const std::map<int, int> seen = framesSeeing(frames, pts);
  const int n_obs = addReprojections(frames, seen, R_b_c, p_b_c, sqrt_info, huber, &xb, &pts, &problem);
  if (n_obs == 0) {
    delete huber;
    return fail("refinement: no observations");
  }
  addPriors((*states)[0], opt, xb[0].data(), bb[0].data(), &problem);

  ceres::Solver::Summary summary;
  ceres::Solve(solverOptions(opt), &problem, &summary);
  if (summary.termination_type == ceres::FAILURE || !std::isfinite(summary.final_cost))
    return fail("refinement: bundle adjustment failed");

  unpackStates(xb, bb, states);
  for (auto& kv : *points) {
    const auto& p = pts[kv.first];
    kv.second = Eigen::Vector3d(p[0], p[1], p[2]);
  }
  // Reprojection RMS on the virtual focal.
  const double sq = reprojectionSquares(*states, *points, frames, seen, R_b_c, p_b_c, opt.focal);
  if (res) {
    res->initial_cost = summary.initial_cost;
    res->final_cost = summary.final_cost;
    res->iterations = static_cast<int>(summary.iterations.size());
    res->observations = n_obs;
    res->rms_px = std::sqrt(sq / n_obs);
    res->converged = summary.termination_type == ceres::CONVERGENCE;
  }
  return true;
}

}  // namespace td_vio
