#include "td_vio/initialization/evaluation.h"

#include "td_vio/config/yaml_reader.h"

#include <opencv2/imgcodecs.hpp>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <sstream>
#include <stdexcept>

namespace td_vio {

InitRecording loadSimulatorRun(const std::string& dir) {
  InitRecording rec;
  rec.config = dir + "/vins_config.yaml";
  FeatureTracker tracker(TrackerOptions::load(rec.config), loadCamera(rec.config));
  for (const auto& e : readEurocImageCsv(dir + "/mav0/cam0/data.csv")) {
    const cv::Mat img = cv::imread(e.path, cv::IMREAD_UNCHANGED);
    if (img.empty()) throw DataError("cannot read image " + e.path);
    TrackedFrame f = tracker.track(img, e.stamp_ns * 1e-9);
    if (f.publish) rec.frames.push_back(std::move(f));
  }
  rec.imu = readEurocImuCsv(dir + "/mav0/imu0/data.csv");
  rec.gt = readEurocGroundTruthCsv(dir + "/mav0/state_groundtruth_estimate0/data.csv");
  std::ifstream td(dir + "/td.csv");
  if (!td) throw DataError("cannot read " + dir + "/td.csv");
  std::string line;
  while (std::getline(td, line)) {
    if (line.empty() || line[0] == '#') continue;
    std::replace(line.begin(), line.end(), ',', ' ');
    std::istringstream ss(line);
    long long frame, stamp, first, mid;
    ss >> frame >> stamp >> first >> mid >> rec.td_true;
    break;
  }
  return rec;
}

InitRecording withExtraTimeOffset(const InitRecording& rec, double extra_td) {
  InitRecording out = rec;
  for (auto& f : out.frames) f.stamp -= extra_td;
  out.td_true += extra_td;
  return out;
}

std::vector<GroundTruthState> readTumPoses(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw DataError("cannot read " + path);
  std::vector<GroundTruthState> out;
  std::string line;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#') continue;
    std::istringstream ss(line);
    GroundTruthState g;
    double qx, qy, qz, qw;
    if (!(ss >> g.t >> g.x.p_w_b.x() >> g.x.p_w_b.y() >> g.x.p_w_b.z() >> qx >> qy >> qz >> qw))
      throw DataError(path + ": bad line '" + line + "'");
    g.x.q_w_b = Eigen::Quaterniond(qw, qx, qy, qz).normalized();
    out.push_back(g);
  }
  if (out.empty()) throw DataError(path + ": no poses");
  return out;
}

NavState groundTruthAt(const std::vector<GroundTruthState>& gt, double t) {
  if (gt.empty() || t < gt.front().t || t > gt.back().t) throw std::out_of_range("ground truth does not cover t");
  auto hi = std::lower_bound(gt.begin(), gt.end(), t,
                             [](const GroundTruthState& g, double x) { return g.t < x; });
  if (hi == gt.begin()) return gt.front().x;
  const auto lo = hi - 1;
  const double s = (t - lo->t) / (hi->t - lo->t);
  NavState x = lo->x;
  x.p_w_b = lo->x.p_w_b + s * (hi->x.p_w_b - lo->x.p_w_b);
  x.v_w_b = lo->x.v_w_b + s * (hi->x.v_w_b - lo->x.v_w_b);
  x.q_w_b = lo->x.q_w_b.slerp(s, hi->x.q_w_b);
  x.ba = lo->x.ba + s * (hi->x.ba - lo->x.ba);
  x.bg = lo->x.bg + s * (hi->x.bg - lo->x.bg);
  return x;
}

InitError evaluateInitialState(const InitialState& s, const std::vector<GroundTruthState>& gt,
                               double td_true) {
  InitError e;
  const size_t K = s.states.size();
  std::vector<NavState> g(K);
  for (size_t k = 0; k < K; ++k) g[k] = groundTruthAt(gt, s.stamps[k]);
  double len_est = 0.0, len_gt = 0.0;
  const Eigen::Vector3d z = Eigen::Vector3d::UnitZ();
  for (size_t k = 0; k < K; ++k) {
    len_est += (s.states[k].p_w_b - s.states[0].p_w_b).norm();
    len_gt += (g[k].p_w_b - g[0].p_w_b).norm();
    const Eigen::Vector3d ge = s.states[k].q_w_b.conjugate() * z, gg = g[k].q_w_b.conjugate() * z;
    e.gravity_deg = std::max(e.gravity_deg, std::acos(std::min(1.0, ge.dot(gg))) * 180.0 / M_PI);
    const Eigen::Vector3d ve = s.states[k].q_w_b.conjugate() * s.states[k].v_w_b;
    const Eigen::Vector3d vg = g[k].q_w_b.conjugate() * g[k].v_w_b;
    e.velocity = std::max(e.velocity, (ve - vg).norm());
  }
  e.scale = len_gt > 0.0 ? std::abs(len_est / len_gt - 1.0) : INFINITY;
  e.td = std::abs(s.td - td_true);
  return e;
}

bool initSucceeded(const InitError& e) {
  return e.scale < 0.05 && e.gravity_deg < 1.0 && e.velocity < 0.1 && e.td < 0.010;
}

ReplayOutcome replayInitializer(const InitRecording& rec, const InitializerOptions& options,
                                double t_begin, double t_end) {
  ReplayOutcome out;
  Initializer init(options);
  size_t i = 0;
  double ms_sum = 0.0;
  int timed = 0;
  for (const auto& f : rec.frames) {
    if (f.stamp < t_begin - 10.0) continue;
    if (f.stamp > t_end) break;
    // IMU past the frame by the search range, which the initialiser may widen.
    const double lead = init.options().td_search.range + init.options().td_search.coarse_step + 0.05;
    while (i < rec.imu.size() && rec.imu[i].t <= f.stamp + lead) init.addImu(rec.imu[i++]);
    init.addFrame(f);
    if (f.stamp < t_begin || !init.windowFull()) continue;
    InitialState st;
    InitializerDiagnostics d;
    ++out.attempts;
    const bool ok = init.tryInitialize(&st, &out.last_why_not, &d);
    if (d.stage != "window" && d.stage != "features" && d.stage != "imu" && d.stage != "excitation") {
      ms_sum += d.ms_total;
      ++timed;
      out.ms_max = std::max(out.ms_max, d.ms_total);
    }
    if (ok) {
      out.initialised = true;
      out.state = st;
      out.t_init = f.stamp;
      out.diagnostics = d;
      if (!rec.gt.empty()) out.error = evaluateInitialState(st, rec.gt, rec.td_true);
      break;
    }
  }
  out.ms_mean = timed ? ms_sum / timed : 0.0;
  return out;
}

}  // namespace td_vio
