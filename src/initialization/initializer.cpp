#include "td_vio/initialization/initializer.h"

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

namespace {

double msSince(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}

// Sum of the body positions' distances from the first: the scale of a window.
double windowLength(const std::vector<NavState>& x) {
  double len = 0.0;
  for (const auto& s : x) len += (s.p_w_b - x[0].p_w_b).norm();
  return len;
}

SfmFrame toSfmFrame(const TrackedFrame& f) {
  SfmFrame s;
  s.ids = f.ids;
  s.xy = f.xy;
  return s;
}

// The aligned window in the gravity-aligned world: bodies at the camera times.
std::vector<NavState> alignedStates(const std::vector<AlignmentFrame>& af, const AlignmentResult& a,
                                    const Eigen::Matrix3d& R_w_c0, const Eigen::Vector3d& ba,
                                    const Eigen::Vector3d& bg, const Eigen::Vector3d& p_b_c) {
  std::vector<NavState> xc(af.size());
  for (size_t k = 0; k < af.size(); ++k) {
    NavState& x = xc[k];
    const Eigen::Matrix3d R_w_b = R_w_c0 * af[k].R_c0_b;
    x.q_w_b = Eigen::Quaterniond(R_w_b).normalized();
    x.p_w_b = R_w_c0 * (a.scale * af[k].p_c0_c - af[k].R_c0_b * p_b_c);
    x.v_w_b = R_w_b * a.v_b[k];
    x.ba = ba;
    x.bg = bg;
  }
  return xc;
}

// Why the window cannot be tried yet ("" when it can), with the check that
// stopped it in *stage.
std::string notReadyReason(const std::deque<TrackedFrame>& window, const ImuBuffer& imu,
                           const InitializerOptions& opt, std::string* stage) {
  const int K = static_cast<int>(window.size());
  if (K < opt.window_size) {
    *stage = "window";
    std::ostringstream ss;
    ss << "collecting frames (" << K << "/" << opt.window_size << ")";
    return ss.str();
  }
  const double margin = opt.imuSpanForAttempt();
  if (imu.empty() || imu.front().t > window.front().stamp - margin || imu.back().t < window.back().stamp + margin) {
    *stage = "imu";
    return "waiting for IMU to cover the window (+- the time-offset search range)";
  }
  return "";
}

// Vision-only SfM of the window (up to scale, in camera 0) into d->sfm, with
// the frames and stamps it was run on.
bool windowSfm(const std::deque<TrackedFrame>& window, const SfmOptions& opt, InitializerDiagnostics* d,
               std::vector<SfmFrame>* frames, std::vector<double>* stamps, std::string* why_not) {
  const auto t0 = std::chrono::steady_clock::now();
  for (const auto& f : window) frames->push_back(toSfmFrame(f)), stamps->push_back(f.stamp);
  const bool ok = solveSfm(*frames, opt, &d->sfm, why_not);
  d->ms_sfm = msSince(t0);
  return ok;
}

// Adds the frame pairs of this window not yet collected (each interval once)
// and forgets those older than span before its newest frame.
void collectRotationPairs(const std::vector<double>& stamps, const std::vector<Eigen::Quaterniond>& q_c0_c,
                          double span, std::deque<CameraRotationPair>* rotation_pairs) {
  for (const CameraRotationPair& p : consecutiveRotationPairs(stamps, q_c0_c))
    if (rotation_pairs->empty() || p.t0 >= rotation_pairs->back().t1 - 1e-9) rotation_pairs->push_back(p);
  while (rotation_pairs->front().t0 < stamps.back() - span) rotation_pairs->pop_front();
}

// The rotation calibration on the collected frame pairs at the offset at_td
// into d->extrinsic; true when the pairs determine the rotation.
bool calibrateOnPairs(const ImuBuffer& imu, const std::deque<CameraRotationPair>& rotation_pairs, double at_td,
                      const ExtrinsicRotationOptions& opt, InitializerDiagnostics* d, std::string* why_not) {
  const auto t = std::chrono::steady_clock::now();
  const std::vector<CameraRotationPair> pairs(rotation_pairs.begin(), rotation_pairs.end());
  const bool calibrated = calibrateExtrinsicRotation(imu, pairs, at_td, opt, &d->extrinsic, why_not);
  d->ms_extrinsic += msSince(t);
  return calibrated;
}

// The SfM body orientations (camera rotations through R_b_c) and camera positions.
std::vector<AlignmentFrame> alignmentFrames(const SfmResult& sfm, const Eigen::Matrix3d& R_b_c) {
  const int K = static_cast<int>(sfm.q_c0_c.size());
  std::vector<AlignmentFrame> af(K);
  for (int k = 0; k < K; ++k) {
    af[k].R_c0_b = sfm.q_c0_c[k].toRotationMatrix() * R_b_c.transpose();
    af[k].p_c0_c = sfm.p_c0_c[k];
  }
  return af;
}

// Preintegration between the camera times t_k + td.
std::vector<Preintegration> preintegrateWindow(const ImuBuffer& imu, const std::vector<double>& stamps, double td,
                                               const Eigen::Vector3d& ba, const Eigen::Vector3d& bg,
                                               const ImuNoise& noise) {
  const int K = static_cast<int>(stamps.size());
  std::vector<Preintegration> pre;
  pre.reserve(K - 1);
  for (int k = 0; k + 1 < K; ++k) {
    pre.emplace_back(imu.between(stamps[k] + td, stamps[k + 1] + td), ba, bg, noise);
  }
  return pre;
}

AlignmentOptions alignmentOptions(const InitializerOptions& opt) {
  AlignmentOptions ao;
  ao.covariance_weighting = opt.enable_covariance_weighting;
  ao.model_visual_noise = opt.model_visual_noise;
  ao.estimate_acc_bias = opt.estimate_acc_bias;
  ao.g_norm = opt.g_norm;
  return ao;
}

// Preintegration between the camera times t_k + td, gyroscope bias (added to
// *bg, the preintegrations relinearised at it), alignment into d->alignment.
bool alignWindow(const ImuBuffer& imu, const std::vector<double>& stamps, double td, const Eigen::Matrix3d& R_b_c,
                 const InitializerOptions& opt, InitializerDiagnostics* d, Eigen::Vector3d* bg,
                 std::vector<AlignmentFrame>* af, std::vector<Preintegration>* pre, std::string* why_not) {
  const auto t0 = std::chrono::steady_clock::now();
  const Eigen::Vector3d ba = Eigen::Vector3d::Zero();
  *af = alignmentFrames(d->sfm, R_b_c);
  *pre = preintegrateWindow(imu, stamps, td, ba, *bg, opt.noise);
  *bg += solveGyroBias(*af, *pre);
  for (auto& p : *pre) p.repropagate(ba, *bg);
  const bool ok = alignVisualInertial(*af, *pre, opt.p_b_c, alignmentOptions(opt), &d->alignment, why_not);
  d->ms_align = msSince(t0);
  return ok;
}

// The aligned window in the gravity-aligned world (z up): the bodies at the
// camera times and the landmarks p_c0_f of the SfM, metric.
void worldWindow(const std::vector<AlignmentFrame>& af, const AlignmentResult& a,
                 const std::map<int, Eigen::Vector3d>& p_c0_f, const Eigen::Vector3d& bg, const Eigen::Vector3d& p_b_c,
                 std::vector<NavState>* xc, std::map<int, Eigen::Vector3d>* p_w_f) {
  const Eigen::Matrix3d R_w_c0 = gravityAlignedRotation(a.g_c0, af[0].R_c0_b);
  *xc = alignedStates(af, a, R_w_c0, a.ba, bg, p_b_c);
  for (const auto& kv : p_c0_f) (*p_w_f)[kv.first] = R_w_c0 * (a.scale * kv.second);
}

// The visual-inertial refinement of the aligned window: *xc, *p_w_f and
// *scale become the refined ones when they fit the images. False (with the
// reason) when even the refined window is off the images.
bool refineAlignedWindow(const InitializerOptions& opt, const std::vector<SfmFrame>& frames,
                         std::vector<Preintegration> pre, const Eigen::Matrix3d& R_b_c, const Eigen::Vector3d& g_w,
                         double td, InitializerDiagnostics* d, std::vector<NavState>* xc,
                         std::map<int, Eigen::Vector3d>* p_w_f, double* scale, std::string* why_not) {
  const auto t0 = std::chrono::steady_clock::now();
  std::vector<std::shared_ptr<const Preintegration>> shared;
  shared.reserve(pre.size());
  for (auto& p : pre) shared.push_back(std::make_shared<const Preintegration>(std::move(p)));
  const double len0 = windowLength(*xc);
  std::vector<NavState> refined = *xc;
  std::map<int, Eigen::Vector3d> refined_points = *p_w_f;
  const bool ok = refineVisualInertial(&refined, &refined_points, frames, shared, R_b_c, opt.p_b_c, g_w,
                                       opt.refinement, &d->refinement, why_not);
  d->ms_refine = msSince(t0);
  // A refinement that fails or leaves the window off the images started too
  // far away: the aligned window (what VINS-Mono hands over) goes on, and
  // the estimator refines it with the next frames.
  if (ok && d->refinement.rms_px > opt.max_window_rms_px) {
    std::ostringstream ss;
    ss.precision(3);
    ss << "the aligned window does not fit the images: reprojection RMS " << d->refinement.rms_px
       << " px after the refinement (max " << opt.max_window_rms_px << "); offset " << td * 1e3 << " ms";
    *why_not = ss.str();
    return false;
  }
  d->refinement_used = ok && d->refinement.rms_px <= opt.max_refined_rms_px;
  if (d->refinement_used) {
    *xc = std::move(refined);
    *p_w_f = std::move(refined_points);
    if (len0 > 0.0) *scale *= windowLength(*xc) / len0;
  }
  return true;
}

// What the window hands over besides its states and landmarks
// (Initializer::setStatesAtImuTimes adds those).
InitialState windowInitialState(double td, double td_sigma, const std::vector<double>& stamps,
                                const Eigen::Vector3d& g_w, const Eigen::Matrix3d& R_b_c, const Eigen::Vector3d& p_b_c,
                                double scale) {
  InitialState st;
  st.td = td;
  st.td_sigma = td_sigma;
  st.stamps = stamps;
  st.g_w = g_w;
  st.R_b_c = R_b_c;
  st.p_b_c = p_b_c;
  st.scale = scale;
  return st;
}

}  // namespace

InitializerOptions InitializerOptions::load(const std::string& yaml_path) {
  InitializerOptions o;
  const ImuConfig imu = loadImuConfig(yaml_path);
  o.noise = imu.noise;
  o.g_norm = imu.g_norm;
  o.td_initial = imu.td;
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
    // A notice is news once: repeated until the next attempt, it is a reason.
    last_why_not_ = ok ? "" : why.rfind(kInitializerNotice, 0) == 0 ? why.substr(sizeof(kInitializerNotice) - 1) : why;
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
    ss << kInitializerNotice << "time offset beyond the +-" << 1e3 * from << " ms search range (best at "
       << 1e3 * d->td.td << " ms, its edge): searching +-" << 1e3 * opt_.td_search.range << " ms from now on";
    *why_not = ss.str();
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
