#pragma once
// The initialiser (paper section 5): collects a window of K frames and the
// IMU, runs vision-only SfM, a coarse camera-IMU time-offset search on the
// rotations, the gyroscope bias, the uncertainty-aware visual-inertial
// alignment and a short visual-inertial bundle adjustment of the window;
// hands an InitialState with its time-offset uncertainty to the estimator.
// A sensor standing still starts at once from rest instead (static_start.h).
// It refuses (with the reason, retrying on later frames) only what the
// estimator could not start from: no SfM, a non-positive scale, |g| far from
// g_norm, a window that does not fit the images. An uncertain offset or
// scale is handed over, not waited out: the sliding window converges from
// it. ROS-free.

#include "td_vio/frontend/feature_tracker.h"
#include "td_vio/imu/imu_buffer.h"
#include "td_vio/initialization/extrinsic_rotation_calibration.h"
#include "td_vio/initialization/initial_state.h"
#include "td_vio/initialization/sfm.h"
#include "td_vio/initialization/static_start.h"
#include "td_vio/initialization/time_offset_search.h"
#include "td_vio/initialization/visual_inertial_alignment.h"
#include "td_vio/initialization/visual_inertial_refinement.h"

#include <cmath>
#include <deque>
#include <map>
#include <string>
#include <utility>
#include <vector>

namespace td_vio {

struct InitializerOptions {
  int window_size = 11;                // K frames (VINS-Mono's WINDOW_SIZE 10 + 1)
  // A new frame makes the previous newest frame redundant (it is dropped, as
  // VINS-Mono's second-newest marginalisation) when the parallax between the
  // new frame and the one before is below keyframe_parallax_px and they are
  // closer than max_keyframe_interval.
  double keyframe_parallax_px = 10.0;  // on the 460 px virtual focal
  double max_keyframe_interval = 0.3;  // [s]
  // Frames closer than this to the one before are dropped the same way: the
  // window spans at least (K - 1) * min_frame_interval, for the scale.
  double min_frame_interval = 0.2;     // [s]
  // An attempt at most this often in data time (after a refusal): bounds the
  // cost while waiting, deterministically. VINS-Mono retries every 0.1 s.
  double min_attempt_interval = 0.2;   // [s]
  SfmOptions sfm;                      // min_parallax_px (30 px), min_correspondences, ...
  // Before the SfM window is full or has parallax: a start from rest when
  // the newest frames and the IMU stand still (static_start.h).
  StaticStartOptions static_start;
  bool enable_td_search = true;
  TimeOffsetOptions td_search;         // range +-0.2 s, coarse step, refinement
  // An offset on the edge of the search range may lie beyond it: the range
  // doubles for the next attempts, up to this (offsets larger than the
  // model expects are found, not clipped).
  double td_search_max_range = 0.8;    // [s]
  double td_initial = 0.0;             // [s] used when the search is off or inconclusive
  // Standard deviation of the offset handed to the estimator as td_k's prior:
  // the search's own sigma (at least td_sigma_min) when it found a distinct
  // minimum; td_sigma_weak when its minimum is weak (contrast at least
  // td_weak_contrast, below td_search.min_contrast); td_sigma_unobserved
  // around td_initial when the curve is flat or the search is off.
  double td_sigma_min = 0.002;         // [s]
  double td_weak_contrast = 1.2;
  double td_sigma_weak = 0.02;         // [s]
  double td_sigma_unobserved = 0.05;   // [s]
  bool enable_covariance_weighting = true;
  bool model_visual_noise = true;      // see AlignmentOptions::model_visual_noise
  bool estimate_acc_bias = false;      // see AlignmentOptions::estimate_acc_bias
  // The refined window is kept when its reprojection RMS (on the virtual
  // focal) is at most this, else the aligned one is handed over (SfM's own
  // bound is max_final_rms_px).
  double max_refined_rms_px = 5.0;
  // A window that even the refinement leaves this far off the images was
  // aligned at a wrong offset or scale: it is refused, not handed over.
  // Aligned 120 ms off with an inconclusive search, such windows had
  // 141-173 px, a scale 2-3 % of the truth and gravity 34-42 deg off; windows
  // the estimator went on from had up to 22 px on EuRoC flights and up to
  // 77 px on slow handheld starts (BENCHMARKS.md).
  double max_window_rms_px = 100.0;
  // After the alignment: a short visual-inertial bundle adjustment of the
  // window (poses, velocities, biases, landmarks; gravity and td held).
  bool enable_refinement = true;
  RefinementOptions refinement;
  // Rolling shutter (rolling_shutter, rolling_shutter_tr, image_height of the
  // YAML): each observation is moved along its image velocity to the middle
  // row's time, so that one pose per image fits the SfM; td is then the
  // middle row's offset.
  bool rolling_shutter = false;
  double rolling_shutter_tr = 0.0;  // [s] readout of the whole frame
  double image_height = 0.0;        // [px]
  ImuNoise noise;
  double g_norm = 9.81;
  Eigen::Matrix3d R_b_c = Eigen::Matrix3d::Identity();  // camera to body
  Eigen::Vector3d p_b_c = Eigen::Vector3d::Zero();
  // VINS-Mono's estimate_extrinsic. 1: R_b_c is a guess; once the frame
  // pairs of the windows determine the rotation (extrinsic_rotation_calibration.h)
  // the calibrated one replaces it. 2: R_b_c is not known; no window is
  // handed over before it is calibrated. With either, no start from rest
  // before the rotation is calibrated (as VINS-Mono, which starts in motion).
  // The estimator refines both.
  int estimate_extrinsic = 0;
  ExtrinsicRotationOptions extrinsic_rotation;
  // The frame pairs of this much data (and its IMU) are kept for the
  // calibration: one window rarely turns about every axis.
  double extrinsic_rotation_span = 30.0;  // [s]

  // Extrinsics (estimate_extrinsic, extrinsicRotation, extrinsicTranslation;
  // with estimate_extrinsic 2 both matrices may be absent: the rotation is
  // then calibrated, the translation starts at zero), IMU noise, g_norm, td
  // and the rolling shutter from a VINS-Mono YAML; the rest keeps its defaults.
  static InitializerOptions load(const std::string& yaml_path);

  // How far past a frame the offset search reaches [s]: its range plus one
  // coarse step, or the fixed offset when the search is off.
  double tdSearchSpan() const {
    return enable_td_search ? td_search.range + td_search.coarse_step : std::abs(td_initial);
  }
  // The IMU an attempt needs before the window's oldest frame and past its
  // newest [s]: the search span plus 20 ms for the readings the states are
  // moved over (t_k + td -> t_k, 10 ms beyond td) and interpolated from.
  double imuSpanForAttempt() const { return tdSearchSpan() + kImuMarginForAttempt; }
  // A frame joins the window once the IMU reaches this far past it [s]
  // (every feeder: the pipeline, the nodelet): 10 ms more than an attempt
  // needs, so that the attempt on the window a frame completes finds its IMU
  // with two readings (200 Hz) to spare instead of none.
  double imuSpanToJoin() const { return tdSearchSpan() + kImuMarginToJoin; }
  static constexpr double kImuMarginForAttempt = 0.02;  // [s]
  static constexpr double kImuMarginToJoin = 0.03;      // [s]
  // Wall-clock bounds for a live system (the nodelet, td_vio_run --realtime):
  // SfM bundle adjustment 30 ms per pass, refinement 50 ms. Offline runs and
  // tests keep iteration limits only, so that their results do not depend
  // on the machine's load.
  void setLiveTimeLimits() {
    sfm.max_ba_seconds = 0.03;
    refinement.max_seconds = 0.05;
  }
};

// What one attempt found, for logs and benchmarks.
struct InitializerDiagnostics {
  SfmResult sfm;
  TimeOffsetResult td;
  ExtrinsicRotationResult extrinsic;  // estimate_extrinsic 1 and 2, until the rotation is calibrated
  AlignmentResult alignment;
  RefinementResult refinement;
  StaticStartCheck rest;        // the start-from-rest check of this call
  double acc_excitation = 0.0;  // std of the per-interval mean specific force [m/s^2]
  bool refinement_used = false;  // false: the refinement failed or did not fit, the aligned window was handed over
  double td_used = 0.0, td_sigma_used = 0.0;  // the offset handed over and its prior sigma [s]
  bool attempted = false;       // false: no new attempt yet (min_attempt_interval), reason of the last one
  double ms_sfm = 0.0, ms_extrinsic = 0.0, ms_td = 0.0, ms_align = 0.0, ms_refine = 0.0, ms_total = 0.0;
  std::string stage;  // where the attempt stopped ("done" on success)
};

class Initializer {
 public:
  explicit Initializer(const InitializerOptions& options);

  // A published frame of the tracker. A restart or a stamp not after the
  // newest one empties the window.
  void addFrame(const TrackedFrame& frame);
  // What the buffer did with the reading (rejected: order, duplicate, non-finite).
  ImuPushResult addImu(const ImuSample& s);

  bool windowFull() const { return static_cast<int>(window_.size()) >= opt_.window_size; }
  size_t windowSize() const { return window_.size(); }
  const std::deque<TrackedFrame>& window() const { return window_; }
  const ImuBuffer& imu() const { return imu_; }

  // One attempt on the current window. On failure *why_not says why; the
  // window keeps sliding with new frames and the next call retries.
  bool tryInitialize(InitialState* out, std::string* why_not, InitializerDiagnostics* diag = nullptr);

  void reset();
  const InitializerOptions& options() const { return opt_; }
  // Why the last attempt on a full window was refused ("" after a success).
  const std::string& lastRefusal() const { return last_why_not_; }
  // What the attempts since the last call changed that is worth a log line
  // of its own, not just a retry (e.g. a widened offset search); each once.
  std::vector<std::string> takeNotices() { return std::exchange(notices_, {}); }

 private:
  bool attempt(InitialState* out, std::string* why_not, InitializerDiagnostics* diag);
  // The offset search on the SfM rotations (d->sfm): td, its sigma and the
  // gyroscope bias when it found a minimum (strong or weak; else they stay as
  // they are). False when the attempt stops: the search range was widened, or
  // the IMU does not cover the search yet (why_not).
  bool searchOffset(const std::vector<double>& stamps, const Eigen::Matrix3d& R_b_c, InitializerDiagnostics* d,
                    double* td, double* td_sigma, Eigen::Vector3d* bg, std::string* why_not);
  // Spread of the mean specific force between the window's frames [m/s^2].
  double accExcitation() const;
  // st's states from the window's bodies at the camera times t_k + td
  // (st->td, st->stamps, st->g_w set): moved to the IMU times t_k, and with
  // p_w_f put where body 0 is the origin and has no yaw.
  void setStatesAtImuTimes(const std::vector<NavState>& at_camera_times, const std::map<int, Eigen::Vector3d>& p_w_f,
                           InitialState* st) const;

  InitializerOptions opt_;
  std::deque<TrackedFrame> window_;
  ImuBuffer imu_;
  double last_attempt_stamp_ = -1e300;  // newest frame of the last attempt
  std::string last_why_not_;
  std::vector<std::string> notices_;
  // The camera-IMU rotation: the YAML's, or calibrated once and kept (it is
  // the rig's, not the window's) from the first window handed over with it.
  Eigen::Matrix3d R_b_c_;
  bool R_b_c_known_;
  bool R_b_c_calibrated_ = false;
  std::deque<CameraRotationPair> rotation_pairs_;  // until calibrated, in time order
};

}  // namespace td_vio
