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

}  // namespace

int main(int argc, char** argv) {
  std::map<std::string, std::string> args;
  for (int i = 1; i < argc; ++i) {
    if (std::strncmp(argv[i], "--", 2) != 0 || i + 1 >= argc) return usage("expected --key value pairs");
    args[argv[i] + 2] = argv[i + 1];
    ++i;
  }
  for (const char* key : {"config", "imu", "gt"})
    if (!args.count(key)) return usage((std::string("missing --") + key).c_str());

  try {
    const ImuConfig config = loadImuConfig(args["config"]);
    const std::vector<ImuSample> readings = readEurocImuCsv(args["imu"]);
    const std::vector<GroundTruthState> gt = readEurocGroundTruthCsv(args["gt"]);
    const Eigen::Vector3d g_w(0.0, 0.0, config.g_norm);

    ImuBuffer buffer;
    size_t rejected = 0, gaps = 0;
    for (const ImuSample& s : readings) {
      const ImuPushResult r = buffer.push(s);
      if (!accepted(r)) ++rejected;
      if (r == ImuPushResult::kAcceptedAfterGap) ++gaps;
    }

    std::printf("td_vio IMU core replay on real EuRoC data.\n"
                "The feature tracker, initialiser and estimator are not implemented yet: this run\n"
                "checks preintegration and propagation to t_k + td against ground truth only.\n\n");
    std::printf("config: %s (acc_n %g, gyr_n %g, acc_w %g, gyr_w %g, g_norm %g)\n",
                args["config"].c_str(), config.noise.acc_n, config.noise.gyr_n, config.noise.acc_w,
                config.noise.gyr_w, config.g_norm);
    std::printf("IMU: %zu readings over %.1f s (%zu rejected, %zu gaps > 0.1 s)\n", buffer.size(),
                buffer.back().t - buffer.front().t, rejected, gaps);

    std::ofstream residual_csv, propagation_csv;
    if (args.count("out")) {
      ::mkdir(args["out"].c_str(), 0755);
      residual_csv.open(args["out"] + "/preintegration_residuals.csv");
      propagation_csv.open(args["out"] + "/propagation_errors.csv");
      if (!residual_csv || !propagation_csv)
        throw std::runtime_error("cannot write to output folder " + args["out"]);
      residual_csv << "#t_start,t_end,dp_m,dtheta_rad,dv_mps,mahalanobis2_9\n";
      propagation_csv << "#t_k,td_s,dp_m,dtheta_rad\n";
    }

    // 1. Preintegration over every ground-truth interval, at the ground-truth biases.
    std::vector<double> err_p, err_theta, err_v, nees;
    size_t moving = 0;
    for (size_t k = 0; k + 1 < gt.size(); ++k) {
      const GroundTruthState &a = gt[k], &b = gt[k + 1];
      if (a.t < buffer.front().t || b.t > buffer.back().t) continue;
      const Preintegration pre(buffer.between(a.t, b.t), a.x.ba, a.x.bg, config.noise);
      const Vector15d r = pre.residual(a.x, b.x, g_w);
      const Eigen::Matrix<double, 9, 9> P = pre.covariance().topLeftCorner<9, 9>();
      const double m2 = r.head<9>().dot(P.ldlt().solve(r.head<9>()));
      err_p.push_back(r.segment<3>(kP).norm());
      err_theta.push_back(r.segment<3>(kTheta).norm());
      err_v.push_back(r.segment<3>(kV).norm());
      nees.push_back(m2 / 9.0);
      if (a.x.v_w_b.norm() > 0.1) ++moving;
      if (residual_csv)
        residual_csv << std::fixed << a.t << "," << b.t << "," << err_p.back() << "," << err_theta.back()
                     << "," << err_v.back() << "," << m2 << "\n";
    }
    std::printf("ground truth: %zu states, %zu intervals preintegrated (%zu while moving > 0.1 m/s)\n\n",
                gt.size(), err_p.size(), moving);
    std::printf("preintegration vs ground truth over one frame interval (median / p95):\n");
    std::printf("  position residual   %8.3f / %8.3f mm\n", 1e3 * percentile(err_p, 0.5), 1e3 * percentile(err_p, 0.95));
    std::printf("  rotation residual   %8.4f / %8.4f deg\n", kRadToDeg * percentile(err_theta, 0.5),
                kRadToDeg * percentile(err_theta, 0.95));
    std::printf("  velocity residual   %8.2f / %8.2f mm/s\n", 1e3 * percentile(err_v, 0.5), 1e3 * percentile(err_v, 0.95));
    std::printf("  squared Mahalanobis / 9 with the YAML noise: %.3f / %.3f\n\n", percentile(nees, 0.5),
                percentile(nees, 0.95));

    // 2. Pose at t_k + td from the state at t_k through the propagation cache,
    //    for offsets that land on other ground-truth states (both signs), and
    //    the error of ignoring the offset.
    const int offsets[] = {-2, -1, 1, 2};  // in ground-truth intervals
    std::map<int, std::vector<double>> prop_p, prop_theta, stale_p, stale_theta;
    uint64_t cache_steps = 0, naive_steps = 0, queries = 0;
    for (size_t k = 2; k + 2 < gt.size(); ++k) {
      const GroundTruthState& x = gt[k];
      if (x.t - 0.25 < buffer.front().t || x.t + 0.25 > buffer.back().t) continue;
      const std::vector<ImuSample> around = buffer.around(x.t, 0.25);
      PropagationCache cache(x.t, around, x.x.ba, x.x.bg);
      for (int o : offsets) {
        const GroundTruthState& y = gt[k + o];
        const double td = y.t - x.t;
        // An optimiser moves td by a few ms per iteration around its estimate.
        for (double jitter : {0.004, -0.002, 0.001, 0.0}) {
          const PropagatedState p = cache.propagate(x.x, td + jitter, g_w);
          integrateDirect(x.t, around, x.t + td + jitter, x.x.ba, x.x.bg, &naive_steps);
          ++queries;
          if (jitter != 0.0) continue;
          prop_p[o].push_back((p.p_w_b - y.x.p_w_b).norm());
          prop_theta[o].push_back(math::logQuat(p.q_w_b.conjugate() * y.x.q_w_b).norm());
          stale_p[o].push_back((x.x.p_w_b - y.x.p_w_b).norm());
          stale_theta[o].push_back(math::logQuat(x.x.q_w_b.conjugate() * y.x.q_w_b).norm());
          if (propagation_csv)
            propagation_csv << std::fixed << x.t << "," << td << "," << prop_p[o].back() << ","
                            << prop_theta[o].back() << "\n";
        }
      }
      cache_steps += cache.steps();
    }
    std::printf("pose at t_k + td propagated from the state at t_k vs ground truth (median / p95):\n");
    for (int o : offsets) {
      const double td_ms = 1e3 * (gt[1].t - gt[0].t) * o;
      std::printf("  td %+5.0f ms: %6.2f / %6.2f mm, %6.3f / %6.3f deg   (ignoring td: %6.1f mm, %5.2f deg)\n",
                  td_ms, 1e3 * percentile(prop_p[o], 0.5), 1e3 * percentile(prop_p[o], 0.95),
                  kRadToDeg * percentile(prop_theta[o], 0.5), kRadToDeg * percentile(prop_theta[o], 0.95),
                  1e3 * percentile(stale_p[o], 0.5), kRadToDeg * percentile(stale_theta[o], 0.5));
    }
    std::printf("propagation cache: %lu queries, %lu IMU steps (naive re-integration: %lu, %.1fx fewer)\n",
                static_cast<unsigned long>(queries), static_cast<unsigned long>(cache_steps),
                static_cast<unsigned long>(naive_steps),
                static_cast<double>(naive_steps) / std::max<uint64_t>(1, cache_steps));
    if (args.count("out")) std::printf("per-interval results written to %s\n", args["out"].c_str());
    return 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "td_vio_imu_replay: error: %s\n", e.what());
    return 1;
  }
}
