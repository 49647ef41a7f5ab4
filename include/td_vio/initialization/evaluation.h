#pragma once
// Replaying recorded or simulated data through the initialiser and scoring
// the result against ground truth; shared by the tests, the benchmark and the
// success-table tool. ROS-free.

#include "td_vio/frontend/feature_tracker.h"
#include "td_vio/imu/imu_types.h"
#include "td_vio/initialization/initializer.h"
#include "td_vio/io/euroc_csv.h"

#include <string>
#include <vector>

namespace td_vio {

// One recording: the published frames of the tracker (image clock), IMU and
// ground-truth body states (IMU clock) and the true offset.
struct InitRecording {
  std::vector<TrackedFrame> frames;
  std::vector<ImuSample> imu;
  std::vector<GroundTruthState> gt;  // empty when there is none
  double td_true = 0.0;
  std::string config;                // VINS-Mono YAML of the recording
};

// A td_vio simulator output folder (mav0/, td.csv, vins_config.yaml): the
// images go through the real FeatureTracker configured by vins_config.yaml.
InitRecording loadSimulatorRun(const std::string& dir);

// The same recording with every image stamp moved by -extra_td, i.e. the
// true offset becomes td_true + extra_td (the simulator's stamp = true time - td).
InitRecording withExtraTimeOffset(const InitRecording& rec, double extra_td);

// TUM trajectory (t x y z qx qy qz qw) as ground truth with zero velocity
// and biases; DataError when unreadable or empty.
std::vector<GroundTruthState> readTumPoses(const std::string& path);

// Ground truth at t (linear in position and velocity, slerp in rotation);
// std::out_of_range outside.
NavState groundTruthAt(const std::vector<GroundTruthState>& gt, double t);

struct InitError {
  double scale = 0.0;        // |s_est / s_true - 1| from the window's displacements
  double gravity_deg = 0.0;  // largest angle between estimated and true gravity in the body frames
  double velocity = 0.0;     // largest body-frame velocity error over the window [m/s]
  double td = 0.0;           // |td_est - td_true| [s]
};
InitError evaluateInitialState(const InitialState& s, const std::vector<GroundTruthState>& gt,
                               double td_true);

// A start counts as a success when scale < 5 %, gravity < 1 deg, velocity
// < 0.1 m/s and td within 10 ms, at every offset (0 included: a search that
// wanders off a true 0 is as wrong as one that misses +60 ms).
bool initSucceeded(const InitError& e);

struct ReplayOutcome {
  bool initialised = false;
  InitialState state;
  InitError error;
  double t_init = 0.0;        // image stamp of the newest frame at success
  int attempts = 0;
  double ms_mean = 0.0, ms_max = 0.0;  // per attempt that reached SfM
  std::string last_why_not;
  InitializerDiagnostics diagnostics;  // of the accepted attempt
};

// Feeds the recording in time order (IMU up to each frame's stamp plus the
// search range, then the frame) and attempts after every frame from t_begin
// on until the first success or t_end.
ReplayOutcome replayInitializer(const InitRecording& rec, const InitializerOptions& options,
                                double t_begin = -1e300, double t_end = 1e300);

}  // namespace td_vio
