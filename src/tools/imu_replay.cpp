// td_vio_imu_replay: runs the IMU core on a real EuRoC IMU record against its
// ground truth (state, velocity and biases), and prints how well the
// preintegration and the pose at t_k + td agree with it.
//
//   td_vio_imu_replay --config <VINS-Mono yaml> --imu <mav0/imu0/data.csv>
//                     --gt <mav0/state_groundtruth_estimate0/data.csv> [--out <dir>]

#include "td_vio/config/vins_config.h"
#include "td_vio/imu/imu_buffer.h"
#include "td_vio/imu/preintegration.h"
#include "td_vio/imu/propagation_cache.h"
#include "td_vio/io/euroc_csv.h"
#include "td_vio/math/so3.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <iostream>
#include <map>
#include <string>
#include <sys/stat.h>
#include <vector>

using namespace td_vio;

namespace {

constexpr double kRadToDeg = 180.0 / M_PI;

double percentile(std::vector<double> v, double p) {
  if (v.empty()) return NAN;
  std::sort(v.begin(), v.end());
  const size_t i = std::min(v.size() - 1, static_cast<size_t>(p * (v.size() - 1) + 0.5));
  return v[i];
}

int usage(const char* why) {
  std::fprintf(stderr,
               "td_vio_imu_replay: %s\n"
               "usage: td_vio_imu_replay --config <VINS-Mono yaml> --imu <imu0/data.csv> "
               "--gt <state_groundtruth_estimate0/data.csv> [--out <dir>]\n",
               why);
  return 2;
}

using Arguments = std::map<std::string, std::string>;

// 0 when every required option is there, else the exit code of the usage error.
int parseArguments(int argc, char** argv, Arguments& args) {
  for (int i = 1; i < argc; ++i) {
    if (std::strncmp(argv[i], "--", 2) != 0 || i + 1 >= argc) return usage("expected --key value pairs");
    args[argv[i] + 2] = argv[i + 1];
    ++i;
  }
  for (const char* key : {"config", "imu", "gt"})
    if (!args.count(key)) return usage((std::string("missing --") + key).c_str());
  return 0;
}

struct PushCounts {
  size_t rejected = 0, gaps = 0;
};

PushCounts pushReadings(const std::vector<ImuSample>& readings, ImuBuffer& buffer) {
  PushCounts counts;
  for (const ImuSample& s : readings) {
    const ImuPushResult r = buffer.push(s);
    if (!accepted(r)) ++counts.rejected;
    if (r == ImuPushResult::kAcceptedAfterGap) ++counts.gaps;
  }
  return counts;
}

void printHeader(const std::string& config_path, const ImuConfig& config, const ImuBuffer& buffer,
                 const PushCounts& pushed) {
  std::printf("td_vio IMU core replay on real EuRoC data: preintegration and propagation to t_k + td\n"
              "against ground truth (the IMU alone; td_vio_run runs the whole pipeline).\n\n");
  std::printf("config: %s (acc_n %g, gyr_n %g, acc_w %g, gyr_w %g, g_norm %g)\n",
              config_path.c_str(), config.noise.acc_n, config.noise.gyr_n, config.noise.acc_w,
              config.noise.gyr_w, config.g_norm);
  std::printf("IMU: %zu readings over %.1f s (%zu rejected, %zu gaps > 0.1 s)\n", buffer.size(),
              buffer.back().t - buffer.front().t, pushed.rejected, pushed.gaps);
}

void openOutputFiles(const std::string& out, std::ofstream& residual_csv, std::ofstream& propagation_csv) {
  ::mkdir(out.c_str(), 0755);
  residual_csv.open(out + "/preintegration_residuals.csv");
  propagation_csv.open(out + "/propagation_errors.csv");
  if (!residual_csv || !propagation_csv)
    throw std::runtime_error("cannot write to output folder " + out);
  residual_csv << "#t_start,t_end,dp_m,dtheta_rad,dv_mps,mahalanobis2_9\n";
  propagation_csv << "#t_k,td_s,dp_m,dtheta_rad\n";
}

struct PreintegrationErrors {
  std::vector<double> p, theta, v, nees;
  size_t moving = 0;
};

// Appends one row per interval to residual_csv while it is good.
PreintegrationErrors preintegrateIntervals(const std::vector<GroundTruthState>& gt, const ImuBuffer& buffer,
                                           const ImuNoise& noise, const Eigen::Vector3d& g_w,
                                           std::ofstream& residual_csv) {
  PreintegrationErrors e;
  for (size_t k = 0; k + 1 < gt.size(); ++k) {
    const GroundTruthState &a = gt[k], &b = gt[k + 1];
    if (a.t < buffer.front().t || b.t > buffer.back().t) continue;
    const Preintegration pre(buffer.between(a.t, b.t), a.x.ba, a.x.bg, noise);
    const Vector15d r = pre.residual(a.x, b.x, g_w);
    const Eigen::Matrix<double, 9, 9> P = pre.covariance().topLeftCorner<9, 9>();
    const double m2 = r.head<9>().dot(P.ldlt().solve(r.head<9>()));
    e.p.push_back(r.segment<3>(kP).norm());
    e.theta.push_back(r.segment<3>(kTheta).norm());
    e.v.push_back(r.segment<3>(kV).norm());
    e.nees.push_back(m2 / 9.0);
    if (a.x.v_w_b.norm() > 0.1) ++e.moving;
    if (residual_csv)
      residual_csv << std::fixed << a.t << "," << b.t << "," << e.p.back() << "," << e.theta.back()
                   << "," << e.v.back() << "," << m2 << "\n";
  }
  return e;
}

void printPreintegrationErrors(size_t gt_states, const PreintegrationErrors& e) {
  std::printf("ground truth: %zu states, %zu intervals preintegrated (%zu while moving > 0.1 m/s)\n\n",
              gt_states, e.p.size(), e.moving);
  std::printf("preintegration vs ground truth over one frame interval (median / p95):\n");
  std::printf("  position residual   %8.3f / %8.3f mm\n", 1e3 * percentile(e.p, 0.5), 1e3 * percentile(e.p, 0.95));
  std::printf("  rotation residual   %8.4f / %8.4f deg\n", kRadToDeg * percentile(e.theta, 0.5),
              kRadToDeg * percentile(e.theta, 0.95));
  std::printf("  velocity residual   %8.2f / %8.2f mm/s\n", 1e3 * percentile(e.v, 0.5), 1e3 * percentile(e.v, 0.95));
  std::printf("  squared Mahalanobis / 9 with the YAML noise: %.3f / %.3f\n\n", percentile(e.nees, 0.5),
              percentile(e.nees, 0.95));
}

const int kOffsets[] = {-2, -1, 1, 2};  // in ground-truth intervals

struct PropagationErrors {
  std::map<int, std::vector<double>> p, theta, stale_p, stale_theta;
  uint64_t cache_steps = 0, naive_steps = 0, queries = 0;
};

// Appends one row per offset and state to propagation_csv while it is good.
PropagationErrors propagateToOffsets(const std::vector<GroundTruthState>& gt, const ImuBuffer& buffer,
                                     const Eigen::Vector3d& g_w, std::ofstream& propagation_csv) {
  PropagationErrors e;
  for (size_t k = 2; k + 2 < gt.size(); ++k) {
    const GroundTruthState& x = gt[k];
    if (x.t - 0.25 < buffer.front().t || x.t + 0.25 > buffer.back().t) continue;
    const std::vector<ImuSample> around = buffer.around(x.t, 0.25);
    PropagationCache cache(x.t, around, x.x.ba, x.x.bg);
    for (int o : kOffsets) {
      const GroundTruthState& y = gt[k + o];
      const double td = y.t - x.t;
      // An optimiser moves td by a few ms per iteration around its estimate.
      for (double jitter : {0.004, -0.002, 0.001, 0.0}) {
        const PropagatedState p = cache.propagate(x.x, td + jitter, g_w);
        integrateDirect(x.t, around, x.t + td + jitter, x.x.ba, x.x.bg, &e.naive_steps);
        ++e.queries;
        if (jitter != 0.0) continue;
        e.p[o].push_back((p.p_w_b - y.x.p_w_b).norm());
        e.theta[o].push_back(math::logQuat(p.q_w_b.conjugate() * y.x.q_w_b).norm());
        e.stale_p[o].push_back((x.x.p_w_b - y.x.p_w_b).norm());
        e.stale_theta[o].push_back(math::logQuat(x.x.q_w_b.conjugate() * y.x.q_w_b).norm());
        if (propagation_csv)
          propagation_csv << std::fixed << x.t << "," << td << "," << e.p[o].back() << ","
                          << e.theta[o].back() << "\n";
      }
    }
    e.cache_steps += cache.steps();
  }
  return e;
}

// Not const: operator[] gives an offset without samples an empty vector (NaN).
void printPropagationErrors(const std::vector<GroundTruthState>& gt, PropagationErrors& e) {
  std::printf("pose at t_k + td propagated from the state at t_k vs ground truth (median / p95):\n");
  for (int o : kOffsets) {
    const double td_ms = 1e3 * (gt[1].t - gt[0].t) * o;
    std::printf("  td %+5.0f ms: %6.2f / %6.2f mm, %6.3f / %6.3f deg   (ignoring td: %6.1f mm, %5.2f deg)\n",
                td_ms, 1e3 * percentile(e.p[o], 0.5), 1e3 * percentile(e.p[o], 0.95),
                kRadToDeg * percentile(e.theta[o], 0.5), kRadToDeg * percentile(e.theta[o], 0.95),
                1e3 * percentile(e.stale_p[o], 0.5), kRadToDeg * percentile(e.stale_theta[o], 0.5));
  }
  std::printf("propagation cache: %lu queries, %lu IMU steps (naive re-integration: %lu, %.1fx fewer)\n",
              static_cast<unsigned long>(e.queries), static_cast<unsigned long>(e.cache_steps),
              static_cast<unsigned long>(e.naive_steps),
              static_cast<double>(e.naive_steps) / std::max<uint64_t>(1, e.cache_steps));
}

}  // namespace

int main(int argc, char** argv) {
  Arguments args;
  if (const int code = parseArguments(argc, argv, args)) return code;

  try {
    const ImuConfig config = loadImuConfig(args["config"]);
    const std::vector<ImuSample> readings = readEurocImuCsv(args["imu"]);
    const std::vector<GroundTruthState> gt = readEurocGroundTruthCsv(args["gt"]);
    const Eigen::Vector3d g_w(0.0, 0.0, config.g_norm);

    ImuBuffer buffer;
    const PushCounts pushed = pushReadings(readings, buffer);
    printHeader(args["config"], config, buffer, pushed);

    std::ofstream residual_csv, propagation_csv;
    if (args.count("out")) openOutputFiles(args["out"], residual_csv, propagation_csv);

    // 1. Preintegration over every ground-truth interval, at the ground-truth biases.
    const PreintegrationErrors preintegration = preintegrateIntervals(gt, buffer, config.noise, g_w, residual_csv);
    printPreintegrationErrors(gt.size(), preintegration);

    // 2. Pose at t_k + td from the state at t_k through the propagation cache,
    //    for offsets that land on other ground-truth states (both signs), and
    //    the error of ignoring the offset.
    PropagationErrors propagation = propagateToOffsets(gt, buffer, g_w, propagation_csv);
    printPropagationErrors(gt, propagation);
    if (args.count("out")) std::printf("per-interval results written to %s\n", args["out"].c_str());
    return 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "td_vio_imu_replay: error: %s\n", e.what());
    return 1;
  }
}
