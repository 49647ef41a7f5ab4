// Replays the propagation queries of a sliding-window optimisation on the real
// EuRoC V1_01_easy IMU record and compares the section 4.4 cache with naive
// re-integration from t_k: IMU steps and time, and their ratio.
//
//   td_vio_bench_propagation_cache [imu0.csv] [--frames N] [--obs M]
//
// Pattern: 20 Hz frames, a window of 11 frames, 10 solver iterations per new
// frame, every frame's td moving by a few ms per iteration around the offset.
// Per frame and iteration, either one query (a naive implementation that
// re-integrates once per frame and iteration) or 2 * M queries (M visual
// residuals evaluated for cost and Jacobian, as Ceres calls them).

#include "td_vio/imu/imu_buffer.h"
#include "td_vio/imu/propagation_cache.h"
#include "td_vio/io/euroc_csv.h"

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <deque>
#include <memory>
#include <random>
#include <string>

using namespace td_vio;

namespace {

struct Result {
  uint64_t steps = 0;
  double seconds = 0.0;
  double checksum = 0.0;  // keeps the work observable
};

Result run(const ImuBuffer& buffer, double t_first, int frames, double td0, int queries_per_iter,
           bool use_cache) {
  const int window = 11, iterations = 10;
  const Eigen::Vector3d ba(0.0, 0.0, 0.0), bg(0.0, 0.0, 0.0), g_w(0.0, 0.0, 9.81);
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> jitter(-0.004, 0.004);
  struct Frame {
    double t;
    std::vector<ImuSample> samples;
    std::unique_ptr<PropagationCache> cache;
  };
  std::deque<Frame> win;
  Result r;
  NavState x;
  const auto start = std::chrono::steady_clock::now();
  for (int f = 0; f < frames; ++f) {
    Frame fr;
    fr.t = t_first + 0.05 * f + 0.0013;  // image stamps off the IMU grid
    fr.samples = buffer.around(fr.t, 0.25);
    if (use_cache) fr.cache.reset(new PropagationCache(fr.t, fr.samples, ba, bg));
    win.push_back(std::move(fr));
    if (static_cast<int>(win.size()) > window) {
      if (use_cache) r.steps += win.front().cache->steps();
      win.pop_front();
    }
    for (int it = 0; it < iterations; ++it) {
      for (Frame& w : win) {
        const double td = td0 + jitter(rng);
        for (int q = 0; q < queries_per_iter; ++q) {
          if (use_cache) {
            r.checksum += w.cache->propagate(x, td, g_w).p_w_b.x();
          } else {
            r.checksum += integrateDirect(w.t, w.samples, w.t + td, ba, bg, &r.steps).alpha.x();
          }
        }
      }
    }
  }
  if (use_cache)
    for (Frame& w : win) r.steps += w.cache->steps();
  r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return r;
}

}  // namespace

int main(int argc, char** argv) {
  std::string imu_path = TD_VIO_DEFAULT_IMU;
  int frames = 200, obs = 30;
  for (int i = 1; i < argc; ++i) {
    if (!std::strcmp(argv[i], "--frames") && i + 1 < argc) frames = std::atoi(argv[++i]);
    else if (!std::strcmp(argv[i], "--obs") && i + 1 < argc) obs = std::atoi(argv[++i]);
    else imu_path = argv[i];
  }
  ImuBuffer buffer;
  try {
    for (const ImuSample& s : readEurocImuCsv(imu_path)) buffer.push(s);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "td_vio_bench_propagation_cache: %s\n", e.what());
    return 1;
  }
  const double t_first = buffer.front().t + 40.0;  // in flight
  std::printf("propagation cache vs naive re-integration, real EuRoC V1_01_easy IMU (200 Hz)\n");
  std::printf("%d frames at 20 Hz, window 11, 10 iterations per frame, td +-4 ms per iteration\n\n", frames);
  std::printf("%-8s %-26s %12s %12s %7s %10s %10s %7s\n", "td [ms]", "queries per frame+iter", "naive steps",
              "cache steps", "ratio", "naive [ms]", "cache [ms]", "ratio");
  for (int per_iter : {1, 2 * obs}) {
    for (double td0 : {-0.060, 0.030, 0.060, 0.120}) {
      // Best of 3 runs (noisy machines); one run of the slow per-residual naive case.
      Result naive, cache;
      naive.seconds = cache.seconds = 1e30;
      for (int rep = 0; rep < (per_iter == 1 ? 3 : 1); ++rep) {
        Result n = run(buffer, t_first, frames, td0, per_iter, false);
        Result c = run(buffer, t_first, frames, td0, per_iter, true);
        if (n.seconds < naive.seconds) naive = n;
        if (c.seconds < cache.seconds) cache = c;
      }
      char label[64];
      std::snprintf(label, sizeof(label), per_iter == 1 ? "1 (per frame)" : "%d (%d residuals x 2)", per_iter, obs);
      std::printf("%+8.0f %-26s %12lu %12lu %6.1fx %10.2f %10.2f %6.1fx\n", 1e3 * td0, label,
                  static_cast<unsigned long>(naive.steps), static_cast<unsigned long>(cache.steps),
                  static_cast<double>(naive.steps) / cache.steps, 1e3 * naive.seconds, 1e3 * cache.seconds,
                  naive.seconds / cache.seconds);
    }
  }
  return 0;
}
