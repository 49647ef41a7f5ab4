// td_vio_initialization_table: the initialiser's success table. Replays
// simulator outputs (one folder per start time, rendered with td 0), each with
// the image stamps relabelled to every offset in {0, +60, +120, -120, +180} ms,
// through the initialiser with the covariance weighting and the td search on,
// with the weighting off, with the search off, with the IMU covariance alone
// and without the visual-inertial refinement, and prints the success rate
// (scale < 5 %, gravity < 1 deg, velocity < 0.1 m/s, td within 10 ms) by td.
//
// Rolling-shutter folders are scored against the middle row's offset
// (td + readout / 2), the time the initialiser moves every observation to.
//
//   td_vio_initialization_table [-v] [--acc-bias] [--no-refine-acc-bias] [--no-refinement] [--methods LIST] [--spacing S] [--max-scale-sigma F] <sim folder>...
//
// --methods: comma-separated method numbers of the table (0 the default
// method, 1 unweighted, 2 no td search, 3 IMU covariance only, 4 the default
// without the visual-inertial refinement); all by default. Every method but 4
// ends with the refinement. --acc-bias: estimate the accelerometer bias in
// the linear alignment (off, as the initialiser's default);
// --no-refine-acc-bias: the refinement holds it instead of estimating it;
// --no-refinement: no method ends with the refinement (the table as it was
// before the refinement).

#include "td_vio/initialization/evaluation.h"

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

using namespace td_vio;

int main(int argc, char** argv) {
  bool verbose = false, acc_bias = InitializerOptions().estimate_acc_bias;
  bool refine_acc_bias = InitializerOptions().refinement.estimate_acc_bias, refine = true;
  std::vector<bool> run_method(5, true);
  double spacing = -1.0;
  std::vector<std::string> dirs;
  for (int i = 1; i < argc; ++i) {
    if (!std::strcmp(argv[i], "-v")) verbose = true;
    else if (!std::strcmp(argv[i], "--no-acc-bias")) acc_bias = false;
    else if (!std::strcmp(argv[i], "--acc-bias")) acc_bias = true;
    else if (!std::strcmp(argv[i], "--no-refine-acc-bias")) refine_acc_bias = false;
    else if (!std::strcmp(argv[i], "--no-refinement")) refine = false;
    else if (!std::strcmp(argv[i], "--methods") && i + 1 < argc) {
      std::fill(run_method.begin(), run_method.end(), false);
      for (const char* c = argv[++i]; *c; ++c)
        if (*c >= '0' && *c < '0' + static_cast<int>(run_method.size())) run_method[*c - '0'] = true;
    }
    else if (!std::strcmp(argv[i], "--spacing") && i + 1 < argc) spacing = std::atof(argv[++i]);
    else dirs.push_back(argv[i]);
  }
  if (dirs.empty()) {
    std::fprintf(stderr, "usage: %s [-v] [--acc-bias] [--methods 0,1,2,3] [--spacing S] <simulator output folder>...\n", argv[0]);
    return 2;
  }
  const std::vector<double> tds = {0.0, 0.06, 0.12, -0.12, 0.18};
  constexpr int kMethods = 5;
  const char* names[kMethods] = {"weighted + td search", "unweighted (L2) + td search",
                                 "weighted, no td search", "IMU covariance only + td search",
                                 "weighted + td search, no refinement"};
  int success[kMethods][5] = {}, total[5] = {};
  double ms_sum = 0.0, ms_max = 0.0, t_init_sum = 0.0;
  int ms_n = 0, n_init = 0, stationary_starts = 0, stationary_runs = 0, stationary_wrong = 0;
  for (const auto& dir : dirs) {
    InitRecording base;
    try {
      base = loadSimulatorRun(dir);
    } catch (const std::exception& e) {
      std::fprintf(stderr, "%s: %s\n", dir.c_str(), e.what());
      return 1;
    }
    // A start whose clip never moves (ground-truth speed below 5 cm/s) has
    // nothing to initialise from: it is reported apart, and only counts as
    // correct when every method refuses.
    double max_speed = 0.0;
    for (const auto& g : base.gt) max_speed = std::max(max_speed, g.x.v_w_b.norm());
    const bool stationary = max_speed < 0.05;
    InitializerOptions opt = InitializerOptions::load(base.config);
    opt.td_initial = 0.0;
    opt.estimate_acc_bias = acc_bias;
    opt.refinement.estimate_acc_bias = refine_acc_bias;
    opt.enable_refinement = refine;
    if (spacing >= 0.0) opt.min_frame_interval = spacing;
    // With a rolling shutter the initialiser's td is the middle row's offset.
    const double td_mid_row = opt.rolling_shutter ? 0.5 * opt.rolling_shutter_tr : 0.0;
    for (size_t t = 0; t < tds.size(); ++t) {
      const InitRecording rec = withExtraTimeOffset(base, tds[t] - base.td_true);
      if (!stationary) ++total[t];
      for (int m = 0; m < kMethods; ++m) {
        if (!run_method[m]) continue;
        InitializerOptions o = opt;
        o.model_visual_noise = (m != 3);
        o.enable_covariance_weighting = (m != 1);
        o.enable_td_search = (m != 2);
        o.enable_refinement = o.enable_refinement && (m != 4);
        ReplayOutcome r = replayInitializer(rec, o);
        const double td_scored = rec.td_true + td_mid_row;
        if (r.initialised) r.error = evaluateInitialState(r.state, rec.gt, td_scored);
        const bool ok = stationary ? !r.initialised : r.initialised && initSucceeded(r.error, td_scored);
        if (stationary) {
          stationary_wrong += !ok;
          ++stationary_runs;
        } else {
          success[m][t] += ok;
        }
        if (m == 0) {
          if (r.ms_max > 0) ms_sum += r.ms_mean, ms_max = std::max(ms_max, r.ms_max), ++ms_n;
          if (r.initialised) t_init_sum += r.t_init - rec.frames.front().stamp, ++n_init;
        }
        if (verbose)
          std::printf("%-40s td %+4.0f ms  %-28s %s  t %.2f s  scale %.3f  g %.2f deg  v %.3f m/s  td est %+.1f ms  %s\n",
                      dir.c_str(), tds[t] * 1e3, names[m], ok ? "OK  " : "FAIL",
                      r.initialised ? r.t_init - rec.frames.front().stamp : -1.0, r.error.scale,
                      r.error.gravity_deg, r.error.velocity, r.initialised ? r.state.td * 1e3 : NAN,
                      r.initialised ? "" : r.last_why_not.c_str());
      }
    }
    stationary_starts += stationary;
    std::fflush(stdout);
  }
  std::printf("\nInitialiser success rate by td (%zu starts in motion; scale < 5 %%, gravity < 1 deg, velocity < 0.1 m/s, td within 10 ms)\n",
              dirs.size() - stationary_starts);
  std::printf("%d start(s) never move (ground-truth speed < 5 cm/s): initialised wrongly in %d of %d runs (refusing is right)\n\n",
              stationary_starts, stationary_wrong, stationary_runs);
  std::printf("| method | td 0 | +60 ms | +120 ms | -120 ms | +180 ms |\n|---|---|---|---|---|---|\n");
  for (int m = 0; m < kMethods; ++m) {
    if (!run_method[m]) continue;
    std::printf("| %s |", names[m]);
    for (size_t t = 0; t < tds.size(); ++t)
      std::printf(" %.0f %% (%d/%d) |", 100.0 * success[m][t] / total[t], success[m][t], total[t]);
    std::printf("\n");
  }
  std::printf("\nattempt time (weighted + td search): mean %.1f ms, max %.1f ms; mean time to initialise %.2f s after the first frame\n",
              ms_n ? ms_sum / ms_n : 0.0, ms_max, n_init ? t_init_sum / n_init : 0.0);
  return 0;
}
