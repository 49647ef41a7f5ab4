#include "td_vio/pipeline/pipeline.h"

#include "td_vio/pipeline/initializer_feed.h"

#include <algorithm>
#include <memory>
#include <sstream>

#include "td_vio/math/so3.h"
#include <cmath>

#include <Eigen/Geometry>

namespace td_vio {

using Eigen::Quaterniond;
using Eigen::Vector3d;

namespace {
// Still in the ground truth: slower than motion-capture noise lets a body
// at rest appear (a few mm/s) and turned by less than a degree.
constexpr double kGroundTruthStillSpeed = 0.01;            // [m/s]
constexpr double kGroundTruthStillAngle = M_PI / 180.0;    // [rad]
}  // namespace

InitializerFn groundTruthInitializer(std::vector<GroundTruthState> gt, size_t frames, double td,
                                     const Eigen::Matrix3d& R_b_c, const Eigen::Vector3d& p_b_c, double g_norm) {
  return [gt = std::move(gt), frames, td, R_b_c, p_b_c, g_norm](const std::vector<TrackedFrame>& buffered,
                                                                 const ImuBuffer& imu, InitialState* out,
                                                                 InitializerReport* report) {
    if (buffered.size() < frames) {
      report->why_not = "collecting frames";
      return false;
    }
    auto at = [&](double t, NavState* x) { return interpolateGroundTruth(gt, t, x); };
    InitialState init;
    init.td = td;
    init.R_b_c = R_b_c;
    init.p_b_c = p_b_c;
    init.g_w = Vector3d(0, 0, g_norm);
    for (size_t k = buffered.size() - frames; k < buffered.size(); ++k) {
      NavState x;
      if (!at(buffered[k].stamp, &x)) {
        report->why_not = "no ground truth at the frame time";
        return false;
      }
      init.stamps.push_back(buffered[k].stamp);
      init.states.push_back(x);
    }
    // Ground truth without biases (e.g. a TUM file): the gyroscope bias from
    // the ground-truth rotations, as an initialiser would find it (two
    // Gauss-Newton passes on Log(gamma(bg)^-1 R_k^T R_k+1) = 0).
    bool has_bias = false;
    for (const NavState& x : init.states) has_bias |= x.bg.norm() > 0.0 || x.ba.norm() > 0.0;
    if (!has_bias) {
      Vector3d bg = Vector3d::Zero();
      for (int pass = 0; pass < 2; ++pass) {
        Eigen::Matrix3d H = Eigen::Matrix3d::Zero();
        Vector3d g = Vector3d::Zero();
        for (size_t k = 0; k + 1 < init.states.size(); ++k) {
          if (imu.empty() || imu.front().t > init.stamps[k] || imu.back().t < init.stamps[k + 1]) continue;
          const Preintegration pre(imu.between(init.stamps[k], init.stamps[k + 1]), Vector3d::Zero(), bg, ImuNoise());
          const Eigen::Quaterniond q_ij = init.states[k].q_w_b.conjugate() * init.states[k + 1].q_w_b;
          const Vector3d r = math::logQuat(pre.delta().gamma.conjugate() * q_ij);
          const Eigen::Matrix3d J = pre.delta().J_bias.block<3, 3>(kTheta, 3);
          H += J.transpose() * J;
          g += J.transpose() * r;
        }
        if (H.determinant() <= 0.0) break;
        bg += H.ldlt().solve(g);
      }
      for (NavState& x : init.states) x.bg = bg;
    }
    // A window the ground truth holds still is handed over as a start from
    // rest would be: without the flag the estimator has neither parallax nor
    // a zero velocity to hold it, and drifts on the IMU alone.
    init.at_rest = true;
    for (const NavState& x : init.states)
      init.at_rest &= x.v_w_b.norm() < kGroundTruthStillSpeed &&
                      x.q_w_b.angularDistance(init.states.front().q_w_b) < kGroundTruthStillAngle;
    *out = init;
    return true;
  };
}

void perturbInitialState(const InitialStateError& e, InitialState* st) {
  if (st->states.empty()) return;
  const Eigen::Matrix3d R_tilt = Eigen::AngleAxisd(e.gravity_deg * M_PI / 180.0, Vector3d::UnitX()).toRotationMatrix();
  const Vector3d origin = st->states.front().p_w_b;
  for (NavState& x : st->states) {
    x.p_w_b = origin + R_tilt * ((1.0 + e.scale) * (x.p_w_b - origin));
    x.v_w_b = R_tilt * ((1.0 + e.scale) * x.v_w_b);
    x.q_w_b = Quaterniond(R_tilt * x.q_w_b.toRotationMatrix()).normalized();
  }
  for (auto& [id, p] : st->p_w_f) p = origin + R_tilt * ((1.0 + e.scale) * (p - origin));
  st->td += e.td;
  st->td_sigma = e.td_sigma;
}

InitializerFn perturbedInitializer(InitializerFn init, const InitialStateError& e) {
  return [init = std::move(init), e](const std::vector<TrackedFrame>& frames, const ImuBuffer& imu, InitialState* out,
                                     InitializerReport* report) {
    if (!init(frames, imu, out, report)) return false;
    perturbInitialState(e, out);
    return true;
  };
}

InitializerFn delayedInitializer(InitializerFn init, double delay_s) {
  auto first_stamp = std::make_shared<double>(NAN);
  return [init = std::move(init), delay_s, first_stamp](const std::vector<TrackedFrame>& frames, const ImuBuffer& imu,
                                                        InitialState* out, InitializerReport* report) {
    if (frames.empty()) return init(frames, imu, out, report);
    if (!std::isfinite(*first_stamp) || frames.front().stamp < *first_stamp) *first_stamp = frames.front().stamp;
    const double waited = frames.back().stamp - *first_stamp;
    if (waited < delay_s) {
      std::ostringstream ss;
      ss.precision(3);
      ss << "not before " << delay_s << " s after the first image (--init-after), now " << waited << " s";
      report->why_not = ss.str();
      return false;
    }
    return init(frames, imu, out, report);
  };
}

InitializerFn visualInertialInitializer(const InitializerOptions& options) {
  auto feed = std::make_shared<InitializerFeed>(options);
  auto fed_frames = std::make_shared<double>(-1e300);
  auto fed_imu = std::make_shared<double>(-1e300);
  return [feed, fed_frames, fed_imu](const std::vector<TrackedFrame>& frames, const ImuBuffer& imu,
                                     InitialState* out, InitializerReport* report) {
    // A new stream: the IMU jumped back (by the monitor's rule, on which the
    // pipeline restarted its buffer) or the frames went back. Start from nothing.
    if ((!imu.empty() && ImuStreamMonitor::isJumpBack(imu.back().t, *fed_imu)) ||
        (!frames.empty() && frames.back().stamp < *fed_frames)) {
      feed->reset();
      *fed_frames = *fed_imu = -1e300;
    }
    bool new_stream = false;
    std::string message;
    for (const ImuSample& s : imu.samples())
      if (s.t > *fed_imu) {
        feed->addImu(s, &new_stream, &message);
        *fed_imu = s.t;
      }
    for (const TrackedFrame& f : frames)
      if (f.stamp > *fed_frames) {
        feed->addFrame(f);
        *fed_frames = f.stamp;
      }
    return feed->poll(out, report);
  };
}

Pipeline::Pipeline(const std::string& config_path)
    : tracker_(std::make_unique<FeatureTracker>(TrackerOptions::load(config_path), loadCamera(config_path))),
      driver_(EstimatorOptions::load(config_path)) {}

// The driver's events say nothing offline that its stats and messages do not.
ImuPushResult Pipeline::addImu(const ImuSample& s) {
  const ImuPushResult r = driver_.addImu(s);
  driver_.takeEvents();
  return r;
}

void Pipeline::addImage(const cv::Mat& image, double stamp) { addTrackedFrame(tracker_->track(image, stamp)); }

void Pipeline::addTrackedFrame(const TrackedFrame& f) {
  if (f.restart) {
    driver_.notice("image stream jumped (gap or time going back) at " + std::to_string(f.stamp) +
                   ": tracking restarted");
    driver_.restart("image stream jumped");
  }
  if (f.publish) driver_.addFrame(f);
}

std::vector<EstimatorOutput> Pipeline::poll() {
  std::vector<EstimatorOutput> outputs = driver_.poll();
  driver_.takeEvents();
  return outputs;
}

AteResult absoluteTrajectoryError(const std::vector<EstimatorOutput>& outputs,
                                  const std::vector<GroundTruthState>& gt) {
  AteResult r;
  std::vector<Vector3d> est, ref;
  for (const EstimatorOutput& o : outputs) {
    NavState x;
    if (!interpolateGroundTruth(gt, o.t_corrected, &x)) continue;
    est.push_back(o.p_w_b_corrected);
    ref.push_back(x.p_w_b);
  }
  r.matched = static_cast<int>(est.size());
  if (est.size() < 3) return r;
  Eigen::Matrix3Xd E(3, est.size()), R(3, ref.size());
  for (size_t i = 0; i < est.size(); ++i) E.col(i) = est[i], R.col(i) = ref[i];
  const Eigen::Matrix4d T = Eigen::umeyama(E, R, false);
  const Eigen::Matrix3Xd aligned = (T.topLeftCorner<3, 3>() * E).colwise() + T.topRightCorner<3, 1>();
  r.rmse = std::sqrt((aligned - R).colwise().squaredNorm().mean());
  return r;
}

}  // namespace td_vio
