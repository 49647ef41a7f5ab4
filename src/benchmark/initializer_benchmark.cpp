// td_vio_bench_initializer: wall time of one initialisation attempt (SfM, time
// offset search, alignment, refinement) on real data: the April-grid bag with real IMU,
// replayed frame by frame with an attempt after every frame, as the nodelet
// does. Prints the distribution per stage over all attempts that ran SfM.
//
//   td_vio_bench_initializer [feature bag] [VINS-Mono YAML] [seconds of data]

#include "td_vio/initialization/initializer.h"
#include "td_vio/ros/imu_conversions.h"
#include "td_vio/ros/initial_state_conversions.h"

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

using namespace td_vio;

namespace {

struct Stat {
  std::vector<double> v;
  void add(double x) { v.push_back(x); }
  void print(const char* name) {
    if (v.empty()) return;
    std::sort(v.begin(), v.end());
    double sum = 0.0;
    for (double x : v) sum += x;
    std::printf("| %s | %.1f | %.1f | %.1f | %.1f |\n", name, sum / v.size(), v[v.size() / 2],
                v[std::min(v.size() - 1, static_cast<size_t>(0.95 * v.size()))], v.back());
  }
};

}  // namespace

int main(int argc, char** argv) {
  const std::string bag = argc > 1 ? argv[1] : TD_VIO_DEFAULT_BAG;
  const std::string config = argc > 2 ? argv[2] : TD_VIO_DEFAULT_CONFIG;
  const double seconds = argc > 3 ? std::atof(argv[3]) : 30.0;
  std::vector<TrackedFrame> frames;
  std::vector<ImuSample> imu;
  InitializerOptions opt;
  try {
    frames = ros_adapter::readFeaturesFromBag(bag, "/feature_tracker/feature");
    imu = ros_adapter::readImuFromBag(bag, "/imu0");
    opt = InitializerOptions::load(config);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "%s\n", e.what());
    return 1;
  }
  Stat total, sfm, td, align, refine;
  int attempts = 0, successes = 0;
  Initializer init(opt);
  size_t i = 0;
  const double t0 = frames.front().stamp;
  for (const auto& f : frames) {
    if (f.stamp - t0 > seconds) break;
    while (i < imu.size() && imu[i].t <= f.stamp + 0.3) init.addImu(imu[i++]);
    init.addFrame(f);
    if (!init.windowFull()) continue;
    InitialState st;
    std::string why;
    InitializerDiagnostics d;
    const bool ok = init.tryInitialize(&st, &why, &d);
    if (d.ms_sfm == 0.0) continue;  // refused before SfM (window, features, IMU, excitation)
    ++attempts;
    successes += ok;
    total.add(d.ms_total);
    sfm.add(d.ms_sfm);
    if (d.ms_td > 0) td.add(d.ms_td);
    if (d.ms_align > 0) align.add(d.ms_align);
    if (d.ms_refine > 0) refine.add(d.ms_refine);
  }
  std::printf("%s: %d attempts over %.0f s of data (window %d, td search +-%.0f ms), %d succeeded\n\n",
              bag.c_str(), attempts, seconds, opt.window_size, 1e3 * opt.td_search.range, successes);
  std::printf("| stage [ms] | mean | median | p95 | max |\n|---|---|---|---|---|\n");
  sfm.print("SfM (essential matrix, PnP, 2-pass BA)");
  td.print("time-offset search");
  align.print("preintegration + alignment");
  refine.print("visual-inertial refinement");
  total.print("whole attempt");
  return 0;
}
