// td_vio_initialization_table: the initialiser's success table. Replays
// simulator outputs (one folder per start) through the initialiser with the
// covariance weighting and the td search on, with the weighting off, with the
// search off, with the IMU covariance alone and without the visual-inertial
// refinement, and prints the success rate (scale < 5 %, gravity < 1 deg,
// velocity < 0.1 m/s, td within 10 ms) by td.
//
// By default every folder (rendered with td 0) is replayed with its image
// stamps relabelled to each offset in {0, +60, +120, -120, +180} ms: the same
// images and IMU under every column. --as-rendered replays each folder once at
// the offset it was rendered with, so that every column is its own set of
// renders (src/tools/initialization_render_starts.sh --independent), and
// splits the columns by shutter.
//
// Rolling-shutter folders are scored against the middle row's offset
// (td + readout / 2), the time the initialiser moves every observation to.
//
//   td_vio_initialization_table [-v] [--as-rendered] [--acc-bias] [--no-refine-acc-bias] [--no-refinement] [--methods LIST] [--spacing S] <sim folder>...
//
// --methods: method numbers of the table (0 the default method, 1 unweighted,
// 2 no td search, 3 IMU covariance only, 4 the default without the
// visual-inertial refinement); all by default. Every method but 4 ends with
// the refinement. --acc-bias: estimate the accelerometer bias in the linear
// alignment (off, as the initialiser's default); --no-refine-acc-bias: the
// refinement holds it instead of estimating it; --no-refinement: no method
// ends with the refinement (the table as it was before the refinement).

#include "td_vio/initialization/evaluation.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <map>
#include <string>
#include <utility>
#include <vector>

using namespace td_vio;

namespace {

constexpr int kMethods = 5;
const char* const kMethodNames[kMethods] = {"weighted + td search", "unweighted (L2) + td search",
                                            "weighted, no td search", "IMU covariance only + td search",
                                            "weighted + td search, no refinement"};

// A column of the table: rolling shutter or not, and the offset [ms] of its
// runs (the camera clock's; rolling-shutter runs are scored at the middle row).
using Column = std::pair<bool, long>;

std::string columnLabel(const Column& c, bool show_shutter) {
  char buf[64];
  const char* shutter = show_shutter ? (c.first ? "RS " : "GS ") : "";
  if (c.second == 0) std::snprintf(buf, sizeof(buf), "%std 0", shutter);
  else std::snprintf(buf, sizeof(buf), "%s%+ld ms", shutter, c.second);
  return buf;
}

// The options of the command line and the folders to replay.
struct TableOptions {
  bool verbose = false, as_rendered = false, acc_bias = InitializerOptions().estimate_acc_bias;
  bool refine_acc_bias = InitializerOptions().refinement.estimate_acc_bias, refine = true;
  std::vector<bool> run_method = std::vector<bool>(kMethods, true);
  double spacing = -1.0;
  std::vector<std::string> dirs;
};

// 0 when there is a folder to replay, -1 after --help, else the exit code
// after printing why.
int parseArguments(int argc, char** argv, TableOptions& options) {
  const auto usage = [&](FILE* to) {
    std::fprintf(to, "usage: %s [-v] [--as-rendered] [--acc-bias | --no-acc-bias] [--no-refine-acc-bias] "
                     "[--no-refinement] [--methods 01234] [--spacing S] <simulator output folder>...\n", argv[0]);
  };
  for (int i = 1; i < argc; ++i) {
    if (!std::strcmp(argv[i], "--help") || !std::strcmp(argv[i], "-h")) {
      usage(stdout);
      return -1;
    }
    if (!std::strcmp(argv[i], "-v")) options.verbose = true;
    else if (!std::strcmp(argv[i], "--as-rendered")) options.as_rendered = true;
    else if (!std::strcmp(argv[i], "--no-acc-bias")) options.acc_bias = false;
    else if (!std::strcmp(argv[i], "--acc-bias")) options.acc_bias = true;
    else if (!std::strcmp(argv[i], "--no-refine-acc-bias")) options.refine_acc_bias = false;
    else if (!std::strcmp(argv[i], "--no-refinement")) options.refine = false;
    else if (!std::strcmp(argv[i], "--methods") && i + 1 < argc) {
      std::fill(options.run_method.begin(), options.run_method.end(), false);
      for (const char* c = argv[++i]; *c; ++c)
        if (*c >= '0' && *c < '0' + kMethods) options.run_method[*c - '0'] = true;
    }
    else if (!std::strcmp(argv[i], "--spacing") && i + 1 < argc) options.spacing = std::atof(argv[++i]);
    else if (argv[i][0] == '-') {
      std::fprintf(stderr, "%s: unknown option %s\n", argv[0], argv[i]);
      return 2;
    }
    else options.dirs.push_back(argv[i]);
  }
  if (options.dirs.empty()) {
    usage(stderr);
    return 2;
  }
  return 0;
}

// The offsets [s] every folder is relabelled to, without --as-rendered.
const double kRelabelTds[] = {0.0, 0.06, 0.12, -0.12, 0.18};

struct Counts {
  int success[kMethods] = {};
  int total = 0;
};

// Everything the table and its summary lines are printed from.
struct Tally {
  std::map<Column, Counts> columns;  // global shutter first, then by offset
  double ms_sum = 0.0, ms_max = 0.0, t_init_sum = 0.0;
  int ms_n = 0, n_init = 0, moving_starts = 0, stationary_starts = 0, stationary_runs = 0, stationary_wrong = 0;
  bool any_rolling = false;
};

// The initialiser's options for one start folder, from its configuration and the command line.
InitializerOptions startOptions(const InitRecording& base, const TableOptions& options) {
  InitializerOptions opt = InitializerOptions::load(base.config);
  opt.td_initial = 0.0;
  opt.estimate_acc_bias = options.acc_bias;
  opt.refinement.estimate_acc_bias = options.refine_acc_bias;
  opt.enable_refinement = options.refine;
  if (options.spacing >= 0.0) opt.min_frame_interval = options.spacing;
  return opt;
}

void printRun(const std::string& dir, const InitRecording& rec, int m, bool ok, const ReplayOutcome& r) {
  std::printf("%-40s td %+4.0f ms  %-36s %s  t %.2f s  scale %.3f  g %.2f deg  v %.3f m/s  td est %+.1f ms"
              "  scale sigma %.1f %%  td contrast %.2f sigma %.1f ms  window rms %.2f px (refined: %s)  %s\n",
              dir.c_str(), rec.td_true * 1e3, kMethodNames[m], ok ? "OK  " : "FAIL",
              r.initialised ? r.t_init - rec.frames.front().stamp : -1.0, r.error.scale,
              r.error.gravity_deg, r.error.velocity, r.initialised ? r.state.td * 1e3 : NAN,
              100.0 * r.diagnostics.alignment.scale_sigma / std::max(1e-12, r.diagnostics.alignment.scale),
              r.diagnostics.td.contrast, 1e3 * r.diagnostics.td.sigma, r.diagnostics.refinement.rms_px,
              r.diagnostics.refinement_used ? "kept" : "not kept",
              r.initialised ? "" : r.last_why_not.c_str());
}

// Replays one recording with method m, scores it into counts (its column) and tally.
void replayMethod(int m, const std::string& dir, const InitRecording& rec, const InitializerOptions& opt,
                  double td_mid_row, bool stationary, bool verbose, Counts& counts, Tally& tally) {
  InitializerOptions o = opt;
  o.model_visual_noise = (m != 3);
  o.enable_covariance_weighting = (m != 1);
  o.enable_td_search = (m != 2);
  o.enable_refinement = o.enable_refinement && (m != 4);
  ReplayOutcome r = replayInitializer(rec, o);
  const double td_scored = rec.td_true + td_mid_row;
  if (r.initialised) r.error = evaluateInitialState(r.state, rec.gt, td_scored);
  const bool ok = stationary ? !r.initialised || r.state.at_rest : r.initialised && initSucceeded(r.error);
  if (stationary) {
    tally.stationary_wrong += !ok;
    ++tally.stationary_runs;
  } else {
    counts.success[m] += ok;
  }
  if (m == 0) {
    if (r.ms_max > 0) tally.ms_sum += r.ms_mean, tally.ms_max = std::max(tally.ms_max, r.ms_max), ++tally.ms_n;
    if (r.initialised) tally.t_init_sum += r.t_init - rec.frames.front().stamp, ++tally.n_init;
  }
  if (verbose) printRun(dir, rec, m, ok, r);
}

// Every selected method on every recording made of one start folder.
void replayStart(const std::string& dir, const InitRecording& base, const TableOptions& options, Tally& tally) {
  // A start whose clip never moves (ground-truth speed below 5 cm/s) is
  // reported apart: correct when a method refuses or starts at rest, wrong
  // when it hands over a state in motion.
  double max_speed = 0.0;
  for (const auto& g : base.gt) max_speed = std::max(max_speed, g.x.v_w_b.norm());
  const bool stationary = max_speed < 0.05;
  const InitializerOptions opt = startOptions(base, options);
  tally.any_rolling = tally.any_rolling || opt.rolling_shutter;
  // With a rolling shutter the initialiser's td is the middle row's offset.
  const double td_mid_row = opt.rolling_shutter ? 0.5 * opt.rolling_shutter_tr : 0.0;
  std::vector<InitRecording> recs;
  if (options.as_rendered) recs.push_back(base);
  else
    for (double td : kRelabelTds) recs.push_back(withExtraTimeOffset(base, td - base.td_true));
  for (const InitRecording& rec : recs) {
    const Column col{opt.rolling_shutter, std::lround(rec.td_true * 1e3)};
    Counts& counts = tally.columns[col];
    if (!stationary) ++counts.total;
    for (int m = 0; m < kMethods; ++m)
      if (options.run_method[m]) replayMethod(m, dir, rec, opt, td_mid_row, stationary, options.verbose, counts, tally);
  }
  tally.stationary_starts += stationary;
  tally.moving_starts += !stationary;
}

void printTable(const TableOptions& options, const Tally& tally) {
  std::printf("\nInitialiser success rate by td (%d start folder(s) in motion, %s; scale < 5 %%, gravity < 1 deg, "
              "velocity < 0.1 m/s, td within 10 ms at every offset)\n",
              tally.moving_starts, options.as_rendered ? "each replayed at its rendered offset" : "each relabelled to every offset");
  std::printf("%d start(s) never move (ground-truth speed < 5 cm/s): handed over in motion in %d of %d runs (refusing or a start at rest is right)\n\n",
              tally.stationary_starts, tally.stationary_wrong, tally.stationary_runs);
  std::printf("| method |");
  for (const auto& c : tally.columns) std::printf(" %s |", columnLabel(c.first, tally.any_rolling).c_str());
  std::printf("\n|---|");
  for (size_t i = 0; i < tally.columns.size(); ++i) std::printf("---|");
  std::printf("\n");
  for (int m = 0; m < kMethods; ++m) {
    if (!options.run_method[m]) continue;
    std::printf("| %s |", kMethodNames[m]);
    for (const auto& [c, n] : tally.columns) {
      if (n.total == 0) std::printf(" - |");
      else std::printf(" %.0f %% (%d/%d) |", 100.0 * n.success[m] / n.total, n.success[m], n.total);
    }
    std::printf("\n");
  }
  std::printf("\nattempt time (weighted + td search): mean %.1f ms, max %.1f ms; mean time to initialise %.2f s after the first frame\n",
              tally.ms_n ? tally.ms_sum / tally.ms_n : 0.0, tally.ms_max, tally.n_init ? tally.t_init_sum / tally.n_init : 0.0);
}

}  // namespace

int main(int argc, char** argv) {
  TableOptions options;
  if (const int code = parseArguments(argc, argv, options)) return code < 0 ? 0 : code;
  Tally tally;
  for (const auto& dir : options.dirs) {
    InitRecording base;
    try {
      base = loadSimulatorRun(dir);
    } catch (const std::exception& e) {
      std::fprintf(stderr, "%s: %s\n", dir.c_str(), e.what());
      return 1;
    }
    replayStart(dir, base, options, tally);
    std::fflush(stdout);
  }
  printTable(options, tally);
  return 0;
}
