// The SfM bundle adjustment (sfm_internal.h): Ceres over the angle-axis
// rotations, translations and points, with one outlier-dropping re-solve.
#include "sfm_internal.h"

#include <ceres/ceres.h>
#include <ceres/rotation.h>

#include <algorithm>

namespace td_vio {
namespace sfm_internal {

namespace {

// Rotation as angle-axis: all camera blocks have size 3, for Ceres' fixed-size
// Schur eliminator.
struct ReprojectionCost {
  ReprojectionCost(const Eigen::Vector2d& xy, double focal) : xy_(xy), f_(focal) {}
  template <typename T>
  bool operator()(const T* aa, const T* t, const T* p, T* r) const {
    T pc[3];
    ceres::AngleAxisRotatePoint(aa, p, pc);
    pc[0] += t[0], pc[1] += t[1], pc[2] += t[2];
    r[0] = (pc[0] / pc[2] - T(xy_.x())) * T(f_);
    r[1] = (pc[1] / pc[2] - T(xy_.y())) * T(f_);
    return true;
  }
  Eigen::Vector2d xy_;
  double f_;
};

// Rotation of an angle-axis vector (the bundle adjustment's camera blocks).
Eigen::Quaterniond angleAxisRotation(const Eigen::Vector3d& aa) {
  const double a = aa.norm();
  return a < 1e-12 ? Eigen::Quaterniond::Identity() : Eigen::Quaterniond(Eigen::AngleAxisd(a, aa / a));
}

// Untriangulates the points that reproject beyond max_reprojection_px (or
// behind a camera) in any frame; returns their number.
int dropReprojectionOutliers(const std::vector<Eigen::Vector3d>& qv, const std::vector<Pose>& poses,
                             const SfmOptions& opt, std::map<int, Track>* tracks) {
  int dropped = 0;
  for (auto& kv : *tracks) {
    Track& tr = kv.second;
    if (!tr.triangulated) continue;
    for (const auto& o : tr.obs) {
      const Eigen::Vector3d pc = angleAxisRotation(qv[o.first]) * tr.p + poses[o.first].t;
      if (tr.triangulated && (pc.z() < 1e-3 || opt.focal * (pc.head<2>() / pc.z() - o.second).norm() >
                                                   opt.max_reprojection_px))
        tr.triangulated = false, ++dropped;
    }
  }
  return dropped;
}

// One bundle-adjustment pass over the triangulated points (frame l fixed);
// false with the reason when there is nothing to solve or Ceres fails.
bool bundleAdjustmentPass(int l, int r, int max_iterations, const SfmOptions& opt, std::vector<Eigen::Vector3d>* qv,
                          std::vector<Pose>* poses, std::map<int, Track>* tracks, bool* converged,
                          std::string* why_not) {
  const int K = static_cast<int>(poses->size());
  ceres::Problem problem;
  for (int k = 0; k < K; ++k) {
    problem.AddParameterBlock((*qv)[k].data(), 3);
    problem.AddParameterBlock((*poses)[k].t.data(), 3);
  }
  int n_obs = 0;
  for (auto& kv : *tracks) {
    Track& tr = kv.second;
    if (!tr.triangulated) continue;
    for (const auto& o : tr.obs) {
      problem.AddResidualBlock(
          new ceres::AutoDiffCostFunction<ReprojectionCost, 2, 3, 3, 3>(
              new ReprojectionCost(o.second, opt.focal)),
          new ceres::HuberLoss(1.0), (*qv)[o.first].data(), (*poses)[o.first].t.data(), tr.p.data());
      ++n_obs;
    }
  }
  if (n_obs == 0) {
    *why_not = "no triangulated features";
    return false;
  }
  // Gauge: frame l fixed; the baseline to frame r keeps its length, its direction is free.
  problem.SetParameterBlockConstant((*qv)[l].data());
  problem.SetParameterBlockConstant((*poses)[l].t.data());
  problem.SetManifold((*poses)[r].t.data(), new ceres::SphereManifold<3>);
  ceres::Solver::Options so;
  so.linear_solver_type = ceres::DENSE_SCHUR;
  so.max_num_iterations = max_iterations;
  so.max_solver_time_in_seconds = opt.max_ba_seconds;
  so.function_tolerance = 1e-5;
  so.logging_type = ceres::SILENT;
  so.num_threads = 1;
  ceres::Solver::Summary summary;
  ceres::Solve(so, &problem, &summary);
  if (summary.termination_type == ceres::FAILURE) {
    *why_not = "bundle adjustment failed";
    return false;
  }
  *converged = summary.termination_type == ceres::CONVERGENCE;
  return true;
}

}  // namespace

// Bundle adjustment, twice: the second pass without the points the first
// one shows beyond max_reprojection_px (outliers the tracker let through);
// skipped when there are none and the first pass converged.
bool bundleAdjust(int l, int r, const SfmOptions& opt, std::vector<Pose>* poses, std::map<int, Track>* tracks,
                  std::string* why_not) {
  const int K = static_cast<int>(poses->size());
  std::vector<Eigen::Vector3d> qv(K);  // angle-axis of R_c_w
  for (int k = 0; k < K; ++k) {
    const Eigen::AngleAxisd aa((*poses)[k].q);
    qv[k] = aa.angle() * aa.axis();
  }
  bool first_pass_converged = false;
  for (int pass = 0; pass < 2; ++pass) {
    if (pass == 1) {
      const int dropped = dropReprojectionOutliers(qv, *poses, opt, tracks);
      if (dropped == 0 && first_pass_converged) break;  // nothing to re-solve
    }
    // The first pass only has to expose the outliers.
    const int max_iterations = pass == 0 ? std::max(1, opt.max_ba_iterations / 2) : opt.max_ba_iterations;
    if (!bundleAdjustmentPass(l, r, max_iterations, opt, &qv, poses, tracks, &first_pass_converged, why_not))
      return false;
  }
  for (int k = 0; k < K; ++k) (*poses)[k].q = angleAxisRotation(qv[k]).normalized();
  return true;
}

}  // namespace sfm_internal
}  // namespace td_vio
