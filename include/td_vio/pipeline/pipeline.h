#pragma once
// Tracker -> initialiser -> estimator in one process, in time order, without
// ROS: what td_vio_run and the regression tests drive. ROS-free.

#include "td_vio/estimator/estimator.h"
#include "td_vio/frontend/feature_tracker.h"
#include "td_vio/initialization/initializer.h"
#include "td_vio/io/euroc_csv.h"
#include "td_vio/pipeline/imu_stream_monitor.h"

#include <cmath>
#include <deque>
#include <functional>
#include <memory>
#include <string>
#include <vector>

namespace td_vio {

// Why an initialiser has not started yet, and what it changed that is worth
// a message of its own (e.g. a widened offset search), each notice once.
struct InitializerReport {
  std::string why_not;
  std::vector<std::string> notices;
};

// Builds an initial state from buffered frames and IMU; false (with the
// report filled) when it cannot yet.
using InitializerFn = std::function<bool(const std::vector<TrackedFrame>& frames, const ImuBuffer& imu,
                                         InitialState* out, InitializerReport* report)>;

// Initial state from ground truth (benchmarks and tests of the estimator
// alone): the states of the last `frames` frames at their stamps, td from
// `td` (the configured offset, plus half the rolling-shutter readout). A
// window the ground truth holds still is handed over at rest (at_rest).
InitializerFn groundTruthInitializer(std::vector<GroundTruthState> gt, size_t frames, double td,
                                     const Eigen::Matrix3d& R_b_c, const Eigen::Vector3d& p_b_c,
                                     double g_norm);

// A start that is off as an uncertain initialisation would be: the metric
// scale, the attitude (a tilt of the whole window against gravity) and the
// time offset, handed over with a td prior of td_sigma. For showing that the
// estimator converges from such a start (td_vio_run --init-error).
struct InitialStateError {
  double scale = 0.0;        // relative: positions and velocities x (1 + scale) about frame 0
  double gravity_deg = 0.0;  // tilt about the world x axis
  double td = 0.0;           // [s] added to the offset
  double td_sigma = 0.05;    // [s] the prior handed over with it
};
void perturbInitialState(const InitialStateError& e, InitialState* state);
InitializerFn perturbedInitializer(InitializerFn init, const InitialStateError& e);

// Not asked before `delay_s` after the first frame it sees: a start in the
// middle of the motion, where a scale error means something (a window at
// rest has no scale to get wrong). td_vio_run --init-after.
InitializerFn delayedInitializer(InitializerFn init, double delay_s);

// Root-mean-square position error after SE(3) (Umeyama, no scale) alignment
// of the poses at the corrected times with ground truth at those times.
struct AteResult {
  double rmse = NAN;
  int matched = 0;
};
AteResult absoluteTrajectoryError(const std::vector<EstimatorOutput>& outputs, const std::vector<GroundTruthState>& gt);

// The paper's initialiser (SfM, time-offset search, uncertainty-aware
// alignment) fed incrementally with the pipeline's frames and IMU.
InitializerFn visualInertialInitializer(const InitializerOptions& options);

struct PipelineStats {
  int frames_in = 0;
  int frames_estimated = 0;
  int resets = 0;  // times the estimate started over (failure or stream jump)
  std::vector<std::string> reset_reasons;
  int frames_without_imu = 0;  // dropped: older than the first IMU reading
  int frames_not_newer = 0;    // dropped by the estimator: not after its newest frame (a repeated stamp)
  // What happened to the input that a user should hear about (gaps and
  // their outcome, time jumps, dropped frames), in order.
  std::vector<std::string> messages;
};

class Pipeline {
 public:
  explicit Pipeline(const std::string& config_path);

  void setInitializer(InitializerFn init) { init_ = std::move(init); }
  const InitializerFn& initializer() const { return init_; }
  // Replaces the estimator's options (before any data).
  void setEstimatorOptions(const EstimatorOptions& o) { estimator_ = std::make_unique<Estimator>(o); }
  Estimator& estimator() { return *estimator_; }
  const FeatureTracker& tracker() const { return *tracker_; }
  const PipelineStats& stats() const { return stats_; }
  // While not initialised: why the initialiser has not started yet.
  const std::string& initializerReason() const { return last_init_why_; }
  // Frames waiting for IMU or for the initialiser to take them.
  size_t framesQueued() const { return queue_.size(); }

  // A reading far older than the newest (the stream jumped back) restarts
  // everything and starts the new stream with it.
  ImuPushResult addImu(const ImuSample& s);
  // An image (tracked here) or an external front end's features.
  void addImage(const cv::Mat& image, double stamp);
  void addFeatures(const TrackedFrame& frame);
  // A frame from a tracker run elsewhere (e.g. in another thread, with the
  // same options): a restart resets as addImage does, unpublished frames are
  // only counted.
  void addTrackedFrame(const TrackedFrame& frame);

  // Estimates every queued frame the IMU covers; outputs in time order.
  std::vector<EstimatorOutput> poll();

 private:
  void note(const std::string& message) { stats_.messages.push_back(message); }
  // Starts over: frames and (with fresh_imu) the IMU buffer are dropped.
  void restart(const std::string& why, bool fresh_imu);

  std::unique_ptr<FeatureTracker> tracker_;
  std::unique_ptr<Estimator> estimator_;
  InitializerFn init_;
  std::deque<TrackedFrame> queue_;         // waiting for IMU
  std::vector<TrackedFrame> init_frames_;  // collected for the initialiser
  PipelineStats stats_;
  std::string last_init_why_;
  ImuStreamMonitor imu_monitor_;
};

}  // namespace td_vio
