#include "td_vio/initialization/initializer.h"

#include "initializer_steps.h"

#include "td_vio/config/vins_config.h"
#include "td_vio/config/yaml_reader.h"
#include "td_vio/imu/propagation_cache.h"

#include <opencv2/core/eigen.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <map>
#include <memory>
#include <sstream>

namespace td_vio {

using namespace initializer_steps;

InitializerOptions InitializerOptions::load(const std::string& yaml_path) {
  InitializerOptions o;
  const ImuConfig imu = loadImuConfig(yaml_path);
  o.noise = imu.noise;
  o.g_norm = imu.g_norm;
  // The YAML's td is the first row's offset; td here is the middle row's.
  o.td_initial = imu.td + (imu.rolling_shutter ? 0.5 * imu.rolling_shutter_tr : 0.0);
  const YamlReader y(yaml_path);
  o.estimate_extrinsic = y.integer("estimate_extrinsic");
  if (o.estimate_extrinsic != 2 || y.has("extrinsicRotation"))
    cv::cv2eigen(y.matrix("extrinsicRotation", 3, 3), o.R_b_c);
  if (o.estimate_extrinsic != 2 || y.has("extrinsicTranslation"))
    cv::cv2eigen(y.matrix("extrinsicTranslation", 3, 1), o.p_b_c);
  o.rolling_shutter = imu.rolling_shutter;
  o.rolling_shutter_tr = imu.rolling_shutter_tr;
  if (o.rolling_shutter) o.image_height = y.number("image_height");
  o.static_start.enabled = y.integer("static_start", 1) != 0;
  return o;
}

Initializer::Initializer(const InitializerOptions& options)
    : opt_(options), R_b_c_(options.R_b_c), R_b_c_known_(options.estimate_extrinsic != 2) {}

void Initializer::reset() {
  window_.clear();
  imu_ = ImuBuffer();
  last_attempt_stamp_ = -1e300;
  last_why_not_.clear();
  notices_.clear();
  rotation_pairs_.clear();  // their IMU is gone
}

ImuPushResult Initializer::addImu(const ImuSample& s) { return imu_.push(s); }

void Initializer::addFrame(const TrackedFrame& frame) {
  if (frame.restart || (!window_.empty() && frame.stamp <= window_.back().stamp)) window_.clear();
  window_.push_back(frame);
  if (opt_.rolling_shutter) moveToMiddleRow(&window_.back(), opt_.rolling_shutter_tr, opt_.image_height);
  const size_t n = window_.size();
  if (n >= 3) {
    double par;
    int common;
    pairParallax(toSfmFrame(window_[n - 3]), toSfmFrame(window_[n - 1]), opt_.sfm.focal, &par, &common);
    const double gap = window_[n - 1].stamp - window_[n - 3].stamp;
    if ((par < opt_.keyframe_parallax_px && gap < opt_.max_keyframe_interval) ||
        window_[n - 2].stamp - window_[n - 3].stamp < opt_.min_frame_interval - 1e-3)
      window_.erase(window_.begin() + (n - 2));
  }
  while (static_cast<int>(window_.size()) > opt_.window_size) window_.pop_front();
  // Keep the IMU the window, the offset search and the rotation calibration
  // can still ask for.
  double oldest = window_.front().stamp;
  if (!rotation_pairs_.empty()) oldest = std::min(oldest, rotation_pairs_.front().t0);
  if (!imu_.empty()) imu_.dropBefore(oldest - opt_.td_search.range - 0.5);
}

bool Initializer::tryInitialize(InitialState* out, std::string* why_not, InitializerDiagnostics* diag) {
  if (diag) *diag = InitializerDiagnostics();
  // Standing still: the state is known without parallax (and the SfM could
  // not find any). Cheap, so tried on every frame.
  const StaticStartCheck rest = checkStaticStart(window_, imu_, opt_.td_initial, opt_.sfm.focal, opt_.static_start);
  // A start from rest needs the rotation: nothing at rest calibrates it, and
  // the estimator would start from the YAML's guess (estimate_extrinsic 1) or
  // from nothing (2).
  const bool rotation_ready = opt_.estimate_extrinsic == 0 || R_b_c_calibrated_;
  if (rest.still && rotation_ready) {
    if (diag) diag->rest = rest;
    *out = staticInitialState(window_, rest, opt_.td_initial, opt_.td_sigma_unobserved, opt_.g_norm, R_b_c_,
                              opt_.p_b_c);
    if (diag) diag->stage = "done";
    last_why_not_.clear();
    return true;
  }
  // A refused window is tried again only after min_attempt_interval of data;
  // until then the last attempt's reason stands.
  if (windowFull() && !last_why_not_.empty() &&
      window_.back().stamp - last_attempt_stamp_ < opt_.min_attempt_interval - 1e-6) {
    if (diag) diag->stage = "waiting";
    if (why_not) *why_not = last_why_not_;
    return false;
  }
  std::string why;
  bool ok = false;
  try {
    ok = attempt(out, &why, diag);
  } catch (const std::exception& e) {
    if (diag) diag->stage = "error";
    why = std::string("initialisation attempt failed: ") + e.what();
  }
  if (diag) diag->attempted = windowFull();
  if (diag) diag->rest = rest;
  if (!ok && !windowFull() && opt_.static_start.enabled)
    why += rotation_ready ? "; not at rest: " + rest.why_not
                          : "; no start from rest before the camera-IMU rotation is calibrated (estimate_extrinsic " +
                                std::to_string(opt_.estimate_extrinsic) + ")";
  if (windowFull()) {
    last_attempt_stamp_ = window_.back().stamp;
    // A notice is news once (takeNotices); repeated until the next attempt, it is a reason.
    last_why_not_ = ok ? "" : why;
  }
  if (why_not) *why_not = why;
  return ok;
}

double Initializer::accExcitation() const {
  const int K = static_cast<int>(window_.size());
  std::vector<Eigen::Vector3d> means;
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  for (int k = 0; k + 1 < K; ++k) {
    const auto s = imu_.between(window_[k].stamp, window_[k + 1].stamp);
    Eigen::Vector3d m = Eigen::Vector3d::Zero();
    for (const auto& x : s) m += x.acc;
    m /= static_cast<double>(s.size());
    means.push_back(m);
    sum += m;
  }
  const Eigen::Vector3d mean = sum / static_cast<double>(means.size());
  double var = 0.0;
  for (const auto& m : means) var += (m - mean).squaredNorm();
  return std::sqrt(var / means.size());
}

void Initializer::setStatesAtImuTimes(const std::vector<NavState>& at_camera_times,
                                      const std::map<int, Eigen::Vector3d>& p_w_f, InitialState* st) const {
  const double td = st->td;
  const int K = static_cast<int>(at_camera_times.size());
  st->states.resize(K);
  for (int k = 0; k < K; ++k) {
    NavState x = at_camera_times[k];
    // Moved to the IMU times t_k by integrating the IMU backwards over td.
    if (td != 0.0) {
      const double tc = st->stamps[k] + td;
      PropagationCache cache(tc, imu_.around(st->stamps[k] + 0.5 * td, 0.5 * std::abs(td) + 0.01), x.ba, x.bg);
      const PropagatedState ps = cache.propagate(x, -td, st->g_w);
      x.p_w_b = ps.p_w_b;
      x.v_w_b = ps.v_w_b;
      x.q_w_b = ps.q_w_b.normalized();
    }
    st->states[k] = x;
  }
  // Origin at body 0 (at t_0), yaw of body 0 zero after the move.
  const Eigen::Vector3d origin = st->states[0].p_w_b;
  const double yaw0 = std::atan2(st->states[0].q_w_b.toRotationMatrix()(1, 0),
                                 st->states[0].q_w_b.toRotationMatrix()(0, 0));
  const Eigen::Matrix3d R_fix = Eigen::AngleAxisd(-yaw0, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  for (auto& x : st->states) {
    x.p_w_b = R_fix * (x.p_w_b - origin);
    x.v_w_b = R_fix * x.v_w_b;
    x.q_w_b = Eigen::Quaterniond(R_fix * x.q_w_b.toRotationMatrix()).normalized();
  }
  for (const auto& kv : p_w_f) st->p_w_f[kv.first] = R_fix * (kv.second - origin);
}

bool Initializer::searchOffset(const std::vector<double>& stamps, const Eigen::Matrix3d& R_b_c,
                               InitializerDiagnostics* d, double* td, double* td_sigma, Eigen::Vector3d* bg,
                               std::string* why_not) {
  const auto t0 = std::chrono::steady_clock::now();
  const bool ok = searchTimeOffset(imu_, stamps, d->sfm.q_c0_c, R_b_c, opt_.td_search, &d->td, why_not);
  d->ms_td = msSince(t0);
  // Widened only while the cost still falls towards the edge (10 % below
  // anything 30 ms or more inside), not for the flat curve of a window
  // without rotation.
  if (!ok && d->td.at_edge && d->td.contrast >= 1.1 && opt_.td_search.range < opt_.td_search_max_range) {
    const double from = opt_.td_search.range;
    opt_.td_search.range = std::min(2.0 * from, opt_.td_search_max_range);
    std::ostringstream ss;
    ss << "time offset beyond the +-" << 1e3 * from << " ms search range (best at "
       << 1e3 * d->td.td << " ms, its edge): searching +-" << 1e3 * opt_.td_search.range << " ms from now on";
    *why_not = ss.str();
    notices_.push_back(*why_not);
    return false;
  }
  if (d->td.evaluations == 0) return false;  // the IMU does not cover the search yet
  if (ok) {
    *td = d->td.td;
    *td_sigma = std::max(d->td.sigma, opt_.td_sigma_min);
    *bg = d->td.bg;
  } else if (!d->td.at_edge && std::isfinite(d->td.sigma) && d->td.contrast >= opt_.td_weak_contrast) {
    // A weak minimum is still the best guess; the window refines it.
    *td = d->td.td;
    *td_sigma = std::max(d->td.sigma, opt_.td_sigma_weak);
    *bg = d->td.bg;
  }
  return true;
}

bool Initializer::attempt(InitialState* out, std::string* why_not, InitializerDiagnostics* diag) {
  const auto t_start = std::chrono::steady_clock::now();
  InitializerDiagnostics local;
  InitializerDiagnostics& d = diag ? *diag : local;
  d = InitializerDiagnostics();
  auto fail = [&](const std::string& stage, const std::string& s) {
    d.stage = stage;
    d.ms_total = msSince(t_start);
    if (why_not) *why_not = s;
    return false;
  };
  std::string stage;
  const std::string not_ready = notReadyReason(window_, imu_, opt_, &stage);
  if (!not_ready.empty()) return fail(stage, not_ready);

  // IMU excitation (diagnostics only: a weakly excited window starts with an
  // uncertain scale, which the estimator refines; VINS-Mono does not refuse either).
  d.acc_excitation = accExcitation();

  // Vision-only SfM (up to scale, in camera 0).
  std::vector<SfmFrame> frames;
  std::vector<double> stamps;
  std::string why;
  if (!windowSfm(window_, opt_.sfm, &d, &frames, &stamps, &why)) return fail("sfm", "SfM: " + why);

  // estimate_extrinsic 1 and 2: the camera-IMU rotation from the frame pairs
  // of this and the earlier windows (each interval once), at the YAML's td,
  // then again at the offset found with it. Until the pairs determine it, 1
  // goes on with the YAML's guess and 2 waits.
  Eigen::Matrix3d R_b_c = R_b_c_;
  const bool calibrating = opt_.estimate_extrinsic != 0 && !R_b_c_calibrated_;
  bool calibrated = false;
  if (calibrating) collectRotationPairs(stamps, d.sfm.q_c0_c, opt_.extrinsic_rotation_span, &rotation_pairs_);
  auto calibrateRotation = [&](double at_td) {
    std::string why_rotation;
    calibrated = calibrateOnPairs(imu_, rotation_pairs_, at_td, opt_.extrinsic_rotation, &d, &why_rotation);
    R_b_c = calibrated ? d.extrinsic.R_b_c : R_b_c_;
    if (!calibrated && !R_b_c_known_) why = why_rotation;
    return calibrated || R_b_c_known_;
  };
  if (calibrating && !calibrateRotation(opt_.td_initial)) return fail("extrinsic", why);

  // Time offset from the rotations (with the gyroscope bias).
  double td = opt_.td_initial;
  double td_sigma = opt_.td_sigma_unobserved;
  Eigen::Vector3d bg = Eigen::Vector3d::Zero();
  if (opt_.enable_td_search && !searchOffset(stamps, R_b_c, &d, &td, &td_sigma, &bg, &why)) return fail("td", why);
  d.td_used = td;
  d.td_sigma_used = td_sigma;
  if (calibrating && td != opt_.td_initial && !calibrateRotation(td)) return fail("extrinsic", why);

  // Preintegration between the camera times t_k + td, gyroscope bias, alignment.
  std::vector<AlignmentFrame> af;
  std::vector<Preintegration> pre;
  if (!alignWindow(imu_, stamps, td, R_b_c, opt_, &d, &bg, &af, &pre, &why)) return fail("alignment", why);

  // World frame: z up, gravity aligned. States at the camera times t_k + td.
  const Eigen::Vector3d g_w(0.0, 0.0, opt_.g_norm);
  std::vector<NavState> xc;
  std::map<int, Eigen::Vector3d> p_w_f;
  worldWindow(af, d.alignment, d.sfm.points, bg, opt_.p_b_c, &xc, &p_w_f);
  double scale = d.alignment.scale;
  if (opt_.enable_refinement &&
      !refineAlignedWindow(opt_, frames, std::move(pre), R_b_c, g_w, td, &d, &xc, &p_w_f, &scale, &why))
    return fail("refinement", why);

  InitialState st = windowInitialState(td, td_sigma, stamps, g_w, R_b_c, opt_.p_b_c, scale);
  setStatesAtImuTimes(xc, p_w_f, &st);
  d.stage = "done";
  d.ms_total = msSince(t_start);
  if (calibrated) {
    R_b_c_ = R_b_c;
    R_b_c_known_ = R_b_c_calibrated_ = true;
    rotation_pairs_.clear();
  }
  *out = std::move(st);
  return true;
}

}  // namespace td_vio
