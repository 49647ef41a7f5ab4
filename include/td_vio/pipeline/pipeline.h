#pragma once
// Tracker -> initialiser -> estimator in one process, in time order, without
// ROS: what td_vio_run and the regression tests drive. ROS-free.

#include "td_vio/estimator/estimator.h"
#include "td_vio/frontend/feature_tracker.h"
#include "td_vio/initialization/initializer.h"
#include "td_vio/io/euroc_csv.h"

#include <cmath>
#include <deque>
#include <functional>
#include <memory>
#include <string>
#include <vector>

namespace td_vio {

// Builds an initial state from buffered frames and IMU; false (with a reason)
// when it cannot yet.
using InitializerFn = std::function<bool(const std::vector<TrackedFrame>& frames, const ImuBuffer& imu,
                                         InitialState* out, std::string* why_not)>;

// Initial state from ground truth (benchmarks and tests of the estimator
// alone): the states of the last `frames` frames at their stamps, td from
// `td` (the configured offset, plus half the rolling-shutter readout).
InitializerFn groundTruthInitializer(std::vector<GroundTruthState> gt, size_t frames, double td,
                                     const Eigen::Matrix3d& R_b_c, const Eigen::Vector3d& p_b_c,
                                     double g_norm);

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
  int resets = 0;
  std::vector<std::string> reset_reasons;
  std::vector<double> tracker_ms;
};

class Pipeline {
 public:
  explicit Pipeline(const std::string& config_path);

  void setInitializer(InitializerFn init) { init_ = std::move(init); }
  // Replaces the estimator's options (before any data).
  void setEstimatorOptions(const EstimatorOptions& o) { estimator_ = std::make_unique<Estimator>(o); }
  Estimator& estimator() { return *estimator_; }
  const FeatureTracker& tracker() const { return *tracker_; }
  const PipelineStats& stats() const { return stats_; }

  ImuPushResult addImu(const ImuSample& s);
  // An image (tracked here) or an external front end's features.
  void addImage(const cv::Mat& image, double stamp);
  void addFeatures(const TrackedFrame& frame);

  // Estimates every queued frame the IMU covers; outputs in time order.
  std::vector<EstimatorOutput> poll();

 private:
  std::unique_ptr<FeatureTracker> tracker_;
  std::unique_ptr<Estimator> estimator_;
  InitializerFn init_;
  std::deque<TrackedFrame> queue_;         // waiting for IMU
  std::vector<TrackedFrame> init_frames_;  // collected for the initialiser
  PipelineStats stats_;
  std::string last_init_why_;
};

}  // namespace td_vio
