// The steps of Initializer::attempt (initializer_steps.h).
#include "initializer_steps.h"

#include <algorithm>
#include <cmath>
#include <memory>
#include <sstream>

namespace td_vio {
namespace initializer_steps {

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

}  // namespace initializer_steps
}  // namespace td_vio
