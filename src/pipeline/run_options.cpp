#include "td_vio/pipeline/run_options.h"

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <iterator>
#include <map>

namespace td_vio {

namespace {

const char kUsage[] =
    "usage: td_vio_run --config <VINS-Mono yaml> --bag <bag> --out <dir> [--gt <tum|csv>]\n"
    "                  [--init initializer|ground-truth] [--features] [--td-mode per-frame|single|off] [--realtime]\n"
    "                  [--loop N] [--init-error S,G,T] [--init-after T] [--help]\n"
    "\n"
    "Runs td_vio's tracker, initialiser and estimator on a bag, deterministically (solver iteration\n"
    "limits only; --realtime applies max_solver_time and two solver threads instead).\n"
    "  --config    VINS-Mono YAML (imu_topic, image_topic, camera, IMU noise, extrinsics, td)\n"
    "  --bag       bag with imu_topic and image_topic, or /feature_tracker/feature (PointCloud)\n"
    "  --out       folder for vins_result_no_loop.csv, trajectory.tum, td_bias.csv, timing.csv, summary.json,\n"
    "              estimator_options.yaml (every estimator option the run starts with)\n"
    "  --gt        ground truth (TUM or EuRoC state_groundtruth_estimate0/data.csv): prints the ATE\n"
    "  --init      initializer (default) or ground-truth (needs --gt)\n"
    "  --features  read /feature_tracker/feature even when the bag has images\n"
    "  --td-mode   per-frame (default), single (one td for the window) or off\n"
    "  --loop N    play the bag N times, as rosbag play -l does\n"
    "  --init-error S,G,T  start off by a relative scale S, a tilt of G deg against gravity and T s\n"
    "              of time offset (with a 50 ms td prior): how the estimator converges from it\n"
    "  --init-after T  ask the initialiser only from T s after the first image (a start in motion)\n"
    "  --help      this text\n";

const char* const kFlags[] = {"features", "realtime"};
const char* const kValueOptions[] = {"config", "bag", "out", "gt", "init", "td-mode", "loop", "init-error", "init-after"};

bool isOneOf(const std::string& name, const char* const* names, size_t n) {
  for (size_t i = 0; i < n; ++i)
    if (name == names[i]) return true;
  return false;
}

RunArguments error(const std::string& why) {
  RunArguments r;
  r.action = RunArguments::Action::kError;
  r.error = why;
  return r;
}

// A whole decimal integer (no trailing characters).
bool parseInt(const std::string& s, int* value) {
  char* end = nullptr;
  const long v = std::strtol(s.c_str(), &end, 10);
  if (end == s.c_str() || *end != 0 || v < -1000000000L || v > 1000000000L) return false;
  *value = static_cast<int>(v);
  return true;
}

}  // namespace

const char* runUsage() { return kUsage; }

RunArguments parseRunArguments(const std::vector<std::string>& argv) {
  std::map<std::string, std::string> args;
  for (size_t i = 0; i < argv.size(); ++i) {
    const std::string& a = argv[i];
    if (a == "--help" || a == "-h") {
      RunArguments r;
      r.action = RunArguments::Action::kHelp;
      return r;
    }
    if (a.rfind("--", 0) != 0) return error("unexpected argument '" + a + "'");
    const std::string name = a.substr(2);
    if (isOneOf(name, kFlags, std::size(kFlags))) {
      args[name] = "1";
    } else if (isOneOf(name, kValueOptions, std::size(kValueOptions))) {
      if (i + 1 >= argv.size()) return error(a + " needs a value");
      args[name] = argv[++i];
    } else {
      return error("unknown option '" + a + "'");
    }
  }
  for (const char* key : {"config", "bag", "out"})
    if (!args.count(key)) return error(std::string("missing --") + key);

  RunArguments r;
  r.action = RunArguments::Action::kRun;
  RunOptions& o = r.options;
  o.config_path = args["config"];
  o.bag_path = args["bag"];
  o.out_dir = args["out"];
  o.realtime = args.count("realtime") > 0;
  o.force_features = args.count("features") > 0;
  if (args.count("loop") && (!parseInt(args["loop"], &o.plays) || o.plays < 1))
    return error("--loop must be a positive number of plays");
  const std::string td_mode = args.count("td-mode") ? args["td-mode"] : "per-frame";
  if (td_mode == "single")
    o.td_mode = RunOptions::TdMode::kSingle;
  else if (td_mode == "off")
    o.td_mode = RunOptions::TdMode::kOff;
  else if (td_mode != "per-frame")
    return error("--td-mode must be per-frame, single or off");
  if (args.count("gt")) o.ground_truth_path = args["gt"];
  const std::string init = args.count("init") ? args["init"] : "initializer";
  if (init == "ground-truth")
    o.init = RunOptions::InitMode::kGroundTruth;
  else if (init != "initializer")
    return error("--init must be initializer or ground-truth");
  if (o.init == RunOptions::InitMode::kGroundTruth && o.ground_truth_path.empty())
    return error("--init ground-truth needs --gt");
  if (args.count("init-error")) {
    InitialStateError e;
    char tail = 0;
    if (std::sscanf(args["init-error"].c_str(), "%lf,%lf,%lf%c", &e.scale, &e.gravity_deg, &e.td, &tail) != 3)
      return error("--init-error takes scale,gravity_deg,td_s (e.g. 0.05,1,0.04)");
    o.init_error = e;
  }
  if (args.count("init-after")) {
    const std::string& s = args["init-after"];
    char* end = nullptr;
    const double t = std::strtod(s.c_str(), &end);
    if (end == s.c_str() || *end != 0 || !std::isfinite(t) || t < 0.0)
      return error("--init-after takes a number of seconds >= 0");
    o.init_after_s = t;
  }
  return r;
}

EstimatorOptions runEstimatorOptions(const RunOptions& run, const EstimatorOptions& from_yaml) {
  EstimatorOptions eo = from_yaml;
  if (!run.realtime) eo.setDeterministic();
  if (run.td_mode == RunOptions::TdMode::kSingle) eo.single_td = true;
  if (run.td_mode == RunOptions::TdMode::kOff) eo.estimate_td = false;
  return eo;
}

double runInitialTd(const EstimatorOptions& eo) {
  return eo.td + (eo.rolling_shutter ? 0.5 * eo.rolling_shutter_tr : 0.0);
}

InitializerFn runInitializer(const RunOptions& run, const EstimatorOptions& eo,
                             const std::vector<GroundTruthState>& gt) {
  InitializerFn init;
  if (run.init == RunOptions::InitMode::kGroundTruth) {
    init = groundTruthInitializer(gt, eo.num_keyframes + eo.num_recent, runInitialTd(eo), eo.R_b_c, eo.p_b_c,
                                  eo.g_norm);
  } else {
    InitializerOptions io = InitializerOptions::load(run.config_path);
    if (run.realtime) io.setLiveTimeLimits();
    init = visualInertialInitializer(io);
  }
  if (run.init_error) init = perturbedInitializer(std::move(init), *run.init_error);
  if (run.init_after_s) init = delayedInitializer(std::move(init), *run.init_after_s);
  return init;
}

}  // namespace td_vio
