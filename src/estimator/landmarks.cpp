// td_vio's Estimator: landmarks, triangulated from the window's camera poses
// at the corrected times and removed when they stop fitting the estimate.
#include "td_vio/estimator/estimator.h"

#include "estimator_internal.h"

#include "td_vio/estimator/parameter_blocks.h"

#include <Eigen/SVD>

#include <algorithm>
#include <cmath>
#include <map>
#include <set>
#include <utility>
#include <vector>

namespace td_vio {

using Eigen::Matrix3d;
using Eigen::Quaterniond;
using Eigen::Vector2d;
using Eigen::Vector3d;

void Estimator::triangulate() {
  std::map<int, std::vector<std::pair<const Frame*, Vector2d>>> obs;
  for (const auto& f : window_)
    for (const auto& [id, xy] : f->obs) obs[id].emplace_back(f.get(), xy);
  const Quaterniond q_b_c = poseRotation(extrinsic_).normalized();
  const Vector3d p_b_c = posePosition(extrinsic_);
  for (const auto& [id, list] : obs) {
    if (list.size() < 2) continue;
    Landmark& l = landmarks_[id];
    if (l.triangulated) continue;
    // Linear triangulation with the camera poses at the corrected times.
    Eigen::MatrixXd A(2 * list.size(), 4);
    std::vector<Matrix3d> R_c_w(list.size());
    std::vector<Vector3d> t_c_w(list.size());
    for (size_t i = 0; i < list.size(); ++i) {
      const PropagatedState& s = list[i].first->propagation->state;
      const Quaterniond q_w_c = s.q_w_b * q_b_c;
      const Vector3d p_w_c = s.p_w_b + s.q_w_b * p_b_c;
      R_c_w[i] = q_w_c.toRotationMatrix().transpose();
      t_c_w[i] = -R_c_w[i] * p_w_c;
      Eigen::Matrix<double, 3, 4> P;
      P << R_c_w[i], t_c_w[i];
      const Vector2d& xy = list[i].second;
      A.row(2 * i) = xy.x() * P.row(2) - P.row(0);
      A.row(2 * i + 1) = xy.y() * P.row(2) - P.row(1);
    }
    Eigen::JacobiSVD<Eigen::MatrixXd> svd(A, Eigen::ComputeFullV);
    const Eigen::Vector4d h = svd.matrixV().col(3);
    if (std::abs(h[3]) < 1e-12) continue;
    const Vector3d p = h.head<3>() / h[3];
    // Depth in front of every camera and a parallax angle of 1 deg or more.
    bool ok = true;
    double max_angle = 0.0;
    const Vector3d ray0 = (R_c_w[0].transpose() * Vector3d(list[0].second.x(), list[0].second.y(), 1)).normalized();
    for (size_t i = 0; i < list.size() && ok; ++i) {
      const Vector3d pc = R_c_w[i] * p + t_c_w[i];
      if (pc.z() < opt_.min_landmark_depth || pc.z() > opt_.max_landmark_depth) ok = false;
      const Vector3d ray = (R_c_w[i].transpose() * Vector3d(list[i].second.x(), list[i].second.y(), 1)).normalized();
      max_angle = std::max(max_angle, std::acos(std::min(1.0, ray.dot(ray0))));
    }
    if (!ok || max_angle < opt_.min_triangulation_angle_deg * M_PI / 180.0) continue;
    Eigen::Map<Vector3d>{l.p_w_f} = p;
    l.triangulated = true;
  }
}

void Estimator::rejectOutliers() {
  // Landmarks whose mean reprojection error exceeds 3 px (at 460 px focal) or
  // that fall behind a camera are removed with their observations.
  const Quaterniond q_b_c = poseRotation(extrinsic_).normalized();
  const Vector3d p_b_c = posePosition(extrinsic_);
  std::map<int, std::pair<double, int>> err;
  std::set<int> bad;
  for (const auto& f : window_) {
    const PropagatedState& s = f->propagation->state;
    for (const auto& [id, xy] : f->obs) {
      auto it = landmarks_.find(id);
      if (it == landmarks_.end() || !it->second.triangulated) continue;
      const Vector3d pc = q_b_c.conjugate() * (s.q_w_b.conjugate() * (Eigen::Map<const Vector3d>(it->second.p_w_f) - s.p_w_b) - p_b_c);
      if (pc.z() < opt_.outlier_min_depth) {
        bad.insert(id);
        continue;
      }
      auto& e = err[id];
      e.first += (pc.head<2>() / pc.z() - xy).norm() * opt_.focal;
      e.second += 1;
    }
  }
  for (const auto& [id, e] : err)
    if (e.first / e.second > opt_.outlier_reprojection_px) bad.insert(id);
  // The divergence check follows the solve's landmarks that fitted the
  // previous frame's solve. One triangulated for this solve from a poor
  // estimate (the first motion after a pause, with none in the window) and
  // rejected by it says the estimate is poor, not that it left the images
  // behind. (Triangulated landmarks seen in one window frame only are not in
  // the solve and not counted.)
  fitted_in_solve_ = rejected_fitted_ = 0;
  std::set<int> fitted;
  for (int id : solve_landmark_ids_) {
    const bool before = fitted_ids_.count(id) > 0;
    const bool rejected = bad.count(id) > 0;
    fitted_in_solve_ += before;
    rejected_fitted_ += before && rejected;
    if (!rejected) fitted.insert(id);
  }
  fitted_ids_ = std::move(fitted);
  rejected_ids_.insert(bad.begin(), bad.end());
  std::set<double*> from_prior;
  for (int id : bad) {
    auto it = landmarks_.find(id);
    if (it != landmarks_.end() && inPrior(it->second)) from_prior.insert(it->second.p_w_f);
  }
  marginalizeFromPrior(from_prior);
  for (int id : bad) {
    landmarks_.erase(id);
    for (auto& f : window_) f->obs.erase(id);
  }
}

}  // namespace td_vio
