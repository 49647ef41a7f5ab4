#pragma once
// td_vio_run's command line: what it asks for, how it is parsed (with the
// usage text) and what it sets in the estimator and initialiser. ROS-free,
// so that the parsing is tested without a bag.

#include "td_vio/estimator/estimator.h"
#include "td_vio/pipeline/pipeline.h"

#include <optional>
#include <string>
#include <vector>

namespace td_vio {

struct RunOptions {
  enum class InitMode { kInitializer, kGroundTruth };
  enum class TdMode { kPerFrame, kSingle, kOff };

  std::string config_path;        // --config: VINS-Mono YAML
  std::string bag_path;           // --bag
  std::string out_dir;            // --out
  std::string ground_truth_path;  // --gt (TUM, or EuRoC csv by its .csv ending); "" without
  InitMode init = InitMode::kInitializer;  // --init
  bool force_features = false;    // --features: the PointCloud topic even when the bag has images
  TdMode td_mode = TdMode::kPerFrame;      // --td-mode
  bool realtime = false;          // --realtime: wall-clock solver limits, two solver threads
  int plays = 1;                  // --loop N
  std::optional<InitialStateError> init_error;  // --init-error S,G,T
  std::optional<double> init_after_s;           // --init-after T [s]
};

struct RunArguments {
  enum class Action { kRun, kHelp, kError };
  Action action = Action::kError;
  RunOptions options;  // kRun
  std::string error;   // kError: what is wrong, naming the argument
};

// The arguments after the program name. The first problem met is the error.
RunArguments parseRunArguments(const std::vector<std::string>& args);

// `td_vio_run --help`.
const char* runUsage();

// The YAML's estimator options as the run asks for them: deterministic
// (iteration limits only, one solver thread) unless realtime, and the td mode.
EstimatorOptions runEstimatorOptions(const RunOptions& run, const EstimatorOptions& from_yaml);

// The initial td of a run: the configured offset plus half the
// rolling-shutter readout (the middle row's time) [s].
double runInitialTd(const EstimatorOptions& eo);

// The initialiser the run asks for: the visual-inertial one from the YAML
// (wall-clock limits with realtime) or ground truth (needs gt), then
// perturbed (--init-error) and delayed (--init-after).
InitializerFn runInitializer(const RunOptions& run, const EstimatorOptions& eo,
                             const std::vector<GroundTruthState>& gt);

}  // namespace td_vio
