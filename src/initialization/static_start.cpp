#include "td_vio/initialization/static_start.h"

#include "td_vio/estimator/estimator.h"
#include "td_vio/frontend/feature_motion.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>
#include <vector>

namespace td_vio {

namespace {

// Largest excursion of the integral of v(sample) minus its mean over the
// span: the velocity (accelerometer) or angle (gyroscope) the sensor would
// have gained from the span's start if the mean were gravity and bias.
// Vibration integrates to almost nothing, a start of motion does not.
template <class Get>
double integratedExcursion(const std::vector<ImuSample>& s, Get get, Eigen::Vector3d* mean) {
  Eigen::Vector3d area = Eigen::Vector3d::Zero();
  for (size_t i = 1; i < s.size(); ++i) area += 0.5 * (get(s[i]) + get(s[i - 1])) * (s[i].t - s[i - 1].t);
  const double T = s.back().t - s.front().t;
  *mean = T > 0.0 ? Eigen::Vector3d(area / T) : get(s.front());
  Eigen::Vector3d integral = Eigen::Vector3d::Zero();
  double worst = 0.0;
  for (size_t i = 1; i < s.size(); ++i) {
    integral += (0.5 * (get(s[i]) + get(s[i - 1])) - *mean) * (s[i].t - s[i - 1].t);
    worst = std::max(worst, integral.norm());
  }
  return worst;
}

}  // namespace

StaticStartCheck checkStaticStart(const std::deque<TrackedFrame>& window, const ImuBuffer& imu, double td,
                                  double focal, const StaticStartOptions& opt) {
  StaticStartCheck c;
  const size_t n = window.size();
  if (!opt.enabled) {
    c.why_not = "start from rest disabled";
    return c;
  }
  if (n < 2) {
    c.why_not = "fewer than 2 frames";
    return c;
  }
  std::vector<FeatureObservations> obs;
  obs.reserve(n);
  for (const auto& f : window) obs.push_back(observationsOf(f));
  // The longest run of newest frames that all stay within max_motion_px of
  // the run's first frame and of each other.
  size_t first = n - 1;
  double worst = 0.0;
  int fewest = std::numeric_limits<int>::max();
  for (size_t j = n - 1; j-- > 0;) {
    double w = worst;
    int f = fewest;
    bool ok = true;
    for (size_t i = j + 1; i < n && ok; ++i) {
      int common = 0;
      const double m = medianFeatureMotionPx(obs[j], obs[i], focal, &common);
      ok = common >= opt.min_common && m <= opt.max_motion_px;
      w = std::max(w, m);
      f = std::min(f, common);
    }
    if (!ok) break;
    first = j;
    worst = w;
    fewest = f;
  }
  c.first = first;
  c.span = window.back().stamp - window[first].stamp;
  c.motion_px = worst;
  c.common = first + 1 < n ? fewest : 0;
  std::ostringstream ss;
  ss.precision(3);
  if (c.span < opt.min_span - 1e-3) {  // frame stamps are not exact multiples
    ss << "images still for " << c.span << " s (at least " << opt.min_span << " s of features moving at most "
       << opt.max_motion_px << " px)";
    c.why_not = ss.str();
    return c;
  }
  // The estimator's propagation caches need the IMU beyond the frames.
  const double half = imuHalfSpanAroundFrame(td) + 0.02;
  if (imu.empty() || imu.front().t > window[first].stamp - half || imu.back().t < window.back().stamp + half) {
    c.why_not = "waiting for IMU around the still frames";
    return c;
  }
  const std::vector<ImuSample> s = imu.between(window[first].stamp + td, window.back().stamp + td);
  c.velocity_excursion = integratedExcursion(s, [](const ImuSample& x) { return x.acc; }, &c.acc_mean);
  c.angle_excursion = integratedExcursion(s, [](const ImuSample& x) { return x.gyr; }, &c.gyr_mean);
  // The mean rate is the bias up to the readings' noise over their number
  // and a rotation the images would not have shown (max_motion_px over the
  // span: the bound the check guarantees, not the motion it happened to see).
  double scatter = 0.0;
  for (const ImuSample& x : s) scatter += (x.gyr - c.gyr_mean).squaredNorm() / 3.0;
  const double noise = s.size() > 1 ? std::sqrt(scatter / (s.size() - 1) / s.size()) : 0.0;
  const double unseen = opt.max_motion_px / focal / c.span;
  c.gyr_mean_sigma = std::hypot(noise, unseen);
  if (c.velocity_excursion > opt.max_velocity_excursion || c.angle_excursion > opt.max_angle_excursion) {
    ss << "images still but the IMU moves (velocity " << c.velocity_excursion << " m/s, max "
       << opt.max_velocity_excursion << "; angle " << c.angle_excursion << " rad, max " << opt.max_angle_excursion
       << ")";
    c.why_not = ss.str();
    return c;
  }
  c.still = true;
  return c;
}

InitialState staticInitialState(const std::deque<TrackedFrame>& window, const StaticStartCheck& check, double td,
                                double td_sigma, double g_norm, const Eigen::Matrix3d& R_b_c,
                                const Eigen::Vector3d& p_b_c) {
  InitialState st;
  st.td = td;
  st.td_sigma = td_sigma;
  st.g_w = Eigen::Vector3d(0.0, 0.0, g_norm);
  st.R_b_c = R_b_c;
  st.p_b_c = p_b_c;
  st.at_rest = true;
  const Eigen::Vector3d up_b = check.acc_mean.normalized();
  NavState x;
  const Eigen::Matrix3d R = Eigen::Quaterniond::FromTwoVectors(up_b, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  const double yaw = std::atan2(R(1, 0), R(0, 0));
  x.q_w_b = Eigen::Quaterniond(Eigen::AngleAxisd(-yaw, Eigen::Vector3d::UnitZ()).toRotationMatrix() * R).normalized();
  x.ba = (check.acc_mean.norm() - g_norm) * up_b;
  x.bg = check.gyr_mean;
  st.bg_sigma = check.gyr_mean_sigma;
  for (size_t k = check.first; k < window.size(); ++k) {
    st.stamps.push_back(window[k].stamp);
    st.states.push_back(x);
  }
  return st;
}

}  // namespace td_vio
