// td_vio's Estimator: the checks that reset it when the estimate ran off,
// and the detection of a pause of the newest frame.
#include "td_vio/estimator/estimator.h"

#include "estimator_internal.h"

#include "td_vio/estimator/parameter_blocks.h"
#include "td_vio/math/so3.h"

#include <algorithm>
#include <cmath>
#include <iomanip>
#include <map>
#include <optional>
#include <sstream>
#include <vector>

namespace td_vio {

using Eigen::Matrix3d;
using Eigen::Quaterniond;
using Eigen::Vector3d;

namespace {
std::string fixed1(double v) {
  std::ostringstream ss;
  ss << std::fixed << std::setprecision(1) << v;
  return ss.str();
}
std::string shortest(double v) {
  std::ostringstream ss;
  ss << v;
  return ss.str();
}
}  // namespace

std::string Estimator::checkFailure(const NavState& before) const {
  const Frame& newest = *window_.back();
  const NavState x = stateOf(newest);
  if (x.ba.norm() > opt_.max_acc_bias) return "accelerometer bias estimate above " + fixed1(opt_.max_acc_bias) + " m/s^2";
  if (x.bg.norm() > opt_.max_gyr_bias) return "gyroscope bias estimate above " + fixed1(opt_.max_gyr_bias) + " rad/s";
  if ((x.p_w_b - before.p_w_b).norm() > opt_.max_position_jump)
    return "position jumped by more than " + shortest(opt_.max_position_jump) + " m in one frame";
  if (math::logQuat(before.q_w_b.conjugate() * x.q_w_b).norm() > opt_.max_rotation_jump_deg * M_PI / 180.0)
    return "rotation jumped by more than " + shortest(opt_.max_rotation_jump_deg) + " deg in one frame";
  if (!x.p_w_b.allFinite() || !x.v_w_b.allFinite()) return "state is not finite";
  // Beyond the initialiser's widest offset search (0.8 s): no sensor pair
  // td_vio expects is that far apart; the estimate ran off.
  if (std::abs(window_.back()->td()) > opt_.max_abs_td) return "time offset estimate beyond " + shortest(opt_.max_abs_td) + " s";
  // The estimate left the images behind (a burst of wrong IMU data, a
  // diverging solve): most landmarks stop fitting at once, or none of the
  // newest frame's many tracked features does. Bias and jump checks alone
  // let such a run drift off for metres without a word.
  if (fitted_in_solve_ >= opt_.diverged_min_landmarks && rejected_fitted_ > fitted_in_solve_ / 2) {
    std::ostringstream ss;
    ss << rejected_fitted_ << " of " << fitted_in_solve_ << " landmarks stopped fitting the estimate in one solve";
    return ss.str();
  }
  // The images stopped holding the estimate: for a while almost no landmark
  // fits although the tracker follows many features, and the window, on the
  // IMU alone, speeds up (a wrong accelerometer bias grows the velocity
  // without bound). Standing still and panning leaves as few landmarks (no
  // parallax to triangulate new ones) but not the speed.
  if (few_landmarks_since_ < newest.stamp - opt_.max_imu_only_time &&
      x.v_w_b.norm() > opt_.max_imu_only_speed) {
    std::ostringstream ss;
    ss.precision(3);
    ss << "only " << solve_landmarks_ << " landmarks fit the estimate for " << newest.stamp - few_landmarks_since_
       << " s while " << newest.obs.size() << " features are tracked, at " << x.v_w_b.norm() << " m/s";
    return ss.str();
  }
  // Only tracks the estimate has lost count: features that are not yet
  // triangulated for want of parallax (a pan while standing still, a pause)
  // are not a divergence.
  int fitting = 0, lost = 0;
  for (const auto& [id, xy] : newest.obs) {
    auto it = landmarks_.find(id);
    fitting += it != landmarks_.end() && it->second.triangulated;
    lost += rejected_ids_.count(id) > 0;
  }
  if (static_cast<int>(newest.obs.size()) >= opt_.lost_min_tracked && fitting < opt_.lost_max_fitting &&
      2 * lost >= static_cast<int>(newest.obs.size()) &&
      window_.size() >= static_cast<size_t>(opt_.num_keyframes)) {
    std::ostringstream ss;
    ss << "only " << fitting << " of the newest frame's " << newest.obs.size() << " tracked features fit the estimate";
    return ss.str();
  }
  return "";
}

void Estimator::recordNewestView() {
  const Frame& f = *window_.back();
  recent_views_.push_back(ViewRecord{f.stamp, f.obs, f.propagation->state.q_w_b, stateOf(f)});
  // Later frames compare with the newest record still_baseline old or older.
  while (recent_views_.size() > 1 && recent_views_[1].stamp <= f.stamp - opt_.still_baseline) recent_views_.pop_front();
}

bool Estimator::framePauses(const Frame& n) const {
  // The newest view still_baseline old: a recorded one, else (just after
  // initialisation, or without pause_recorded_views) a window frame, read
  // in place.
  struct Reference {
    double stamp;
    const std::map<int, Eigen::Vector2d>* obs;
    Quaterniond q_w_b_corrected;
    NavState state;
  };
  std::optional<Reference> r;
  for (auto it = recent_views_.rbegin(); it != recent_views_.rend() && opt_.pause_recorded_views && !r; ++it)
    if (it->stamp <= n.stamp - opt_.still_baseline) r = Reference{it->stamp, &it->obs, it->q_w_b_corrected, it->state};
  for (auto it = window_.rbegin(); it != window_.rend() && !r; ++it)
    if ((*it)->stamp <= n.stamp - opt_.still_baseline)
      r = Reference{(*it)->stamp, &(*it)->obs, (*it)->propagation->state.q_w_b, stateOf(**it)};
  if (!r) return false;
  const Quaterniond q_b_c = poseRotation(extrinsic_).normalized();
  const Matrix3d R_n_r = ((n.propagation->state.q_w_b * q_b_c).conjugate() * (r->q_w_b_corrected * q_b_c)).toRotationMatrix();
  std::vector<double> moved;
  for (const auto& [id, xy] : n.obs) {
    auto o = r->obs->find(id);
    if (o == r->obs->end()) continue;
    const Vector3d p = R_n_r * Vector3d(o->second.x(), o->second.y(), 1.0);
    if (p.z() <= 0.0) continue;
    moved.push_back((p.head<2>() / p.z() - xy).norm() * opt_.focal);
  }
  if (static_cast<int>(moved.size()) < opt_.min_still_features) return false;
  std::nth_element(moved.begin(), moved.begin() + moved.size() / 2, moved.end());
  if (moved[moved.size() / 2] > opt_.max_pause_motion_px) return false;
  // The IMU must agree: the lever arm of a pan moves the camera too, and so
  // does the slow start of a walk; only the second makes the accelerometer,
  // gravity and bias taken out, integrate to a velocity. The bound scales
  // with the accelerometer's noise, as the speed a still IMU integrates to
  // does (about 0.007 m/s over 0.3 s at acc_n 0.1).
  const NavState& x = r->state;
  Quaterniond q = x.q_w_b;
  Vector3d v = Vector3d::Zero();
  double worst = 0.0;
  double noise_var = 0.0;  // of |v|: three axes of acc_n * dt per reading
  const std::vector<ImuSample> s = imu_.between(r->stamp, n.stamp);
  for (size_t i = 1; i < s.size(); ++i) {
    const double dt = s[i].t - s[i - 1].t;
    noise_var += 3.0 * (opt_.noise.acc_n * dt) * (opt_.noise.acc_n * dt);
    const Quaterniond q1 = (q * math::expQuat(0.5 * (s[i - 1].gyr + s[i].gyr) * dt - x.bg * dt)).normalized();
    const Vector3d a = 0.5 * (q * (s[i - 1].acc - x.ba) + q1 * (s[i].acc - x.ba));
    v += (a - g_w_) * dt;
    q = q1;
    worst = std::max(worst, v.norm());
  }
  return worst <= (opt_.pause_recorded_views ? opt_.pause_velocity_sigmas * std::sqrt(noise_var) : opt_.max_pause_velocity);
}

}  // namespace td_vio
