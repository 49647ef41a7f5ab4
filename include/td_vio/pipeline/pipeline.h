#pragma once
// Tracker -> initialiser -> estimator in one process, in time order, without
// ROS: the tracker and the estimator driver (estimator_driver.h) with its
// own initialiser; what td_vio_run and the regression tests drive. ROS-free.

#include "td_vio/estimator/estimator.h"
#include "td_vio/frontend/feature_tracker.h"
#include "td_vio/initialization/initializer.h"
#include "td_vio/io/euroc_csv.h"
#include "td_vio/pipeline/estimator_driver.h"

#include <cmath>
#include <deque>
#include <functional>
#include <memory>
#include <string>
#include <vector>

namespace td_vio {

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

class Pipeline {
 public:
  explicit Pipeline(const std::string& config_path);

  void setInitializer(InitializerFn init) { driver_.setInitializer(std::move(init)); }
  const InitializerFn& initializer() const { return driver_.initializer(); }
  // Replaces the estimator's options (before any data).
  void setEstimatorOptions(const EstimatorOptions& o) { driver_.setEstimatorOptions(o); }
  Estimator& estimator() { return driver_.estimator(); }
  const FeatureTracker& tracker() const { return *tracker_; }
  const PipelineStats& stats() const { return driver_.stats(); }
  // While not initialised: why the initialiser has not started yet.
  const std::string& initializerReason() const { return driver_.initializerReason(); }
  // Frames waiting for IMU or for the initialiser to take them.
  size_t framesQueued() const { return driver_.framesQueued(); }

  // A reading far older than the newest (the stream jumped back) restarts
  // everything and starts the new stream with it.
  ImuPushResult addImu(const ImuSample& s);
  // An image (tracked here) or an external front end's features.
  void addImage(const cv::Mat& image, double stamp);
  void addFeatures(const TrackedFrame& frame) { driver_.addFrame(frame); }
  // A frame from a tracker run elsewhere (e.g. in another thread, with the
  // same options): a restart resets as addImage does, unpublished frames are
  // only counted.
  void addTrackedFrame(const TrackedFrame& frame);

  // Estimates every queued frame the IMU covers; outputs in time order.
  std::vector<EstimatorOutput> poll();

 private:
  std::unique_ptr<FeatureTracker> tracker_;
  EstimatorDriver driver_;
};

}  // namespace td_vio
