// td_vio's Estimator: construction, initialisation, the frame loop
// and what it hands out. The Ceres problem of the window is in
// window_problem.cpp, what leaves the window in window_marginalization.cpp,
// landmarks in landmarks.cpp, failures and pauses in failure_check.cpp, the
// options from the YAML in estimator_options.cpp.
#include "td_vio/estimator/estimator.h"

#include "estimator_internal.h"

#include "td_vio/estimator/parameter_blocks.h"
#include "td_vio/estimator/prior_factors.h"
#include "td_vio/frontend/feature_motion.h"
#include "td_vio/imu/state_prediction.h"

#include <ceres/ceres.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <set>

namespace td_vio {

using Eigen::Matrix3d;
using Eigen::Quaterniond;
using Eigen::Vector2d;
using Eigen::Vector3d;

Estimator::Estimator(const EstimatorOptions& options)
    : opt_(options), imu_(0.1), g_w_(0.0, 0.0, options.g_norm), loss_(new ceres::CauchyLoss(1.0)),
      pose_manifold_(new PoseManifold), frame_manifold_(new FrameStateManifold(true)),
      frame_manifold_fixed_td_(new FrameStateManifold(false)) {
  reset("");
}

Estimator::~Estimator() = default;

ImuPushResult Estimator::addImu(const ImuSample& s) { return imu_.push(s); }

void Estimator::reset(const std::string& why) {
  window_.clear();
  recent_views_.clear();
  landmarks_.clear();
  prior_.reset();
  rejected_ids_.clear();
  fitted_ids_.clear();
  fitted_in_solve_ = rejected_fitted_ = 0;
  few_landmarks_since_ = std::numeric_limits<double>::infinity();
  holding_still_ = false;
  onset_searches_left_ = 0;
  initialized_ = false;
  failure_ = why;
  Eigen::Map<Vector3d>{extrinsic_} = opt_.p_b_c;
  Eigen::Map<Quaterniond>{extrinsic_ + 3} = Quaterniond(opt_.R_b_c).normalized();
}

void Estimator::setWindowSizes(int num_keyframes, int num_recent) {
  opt_.num_keyframes = std::max(2, num_keyframes);
  opt_.num_recent = std::max(1, num_recent);
}

void Estimator::setSolverLimits(int max_num_iterations, double max_solver_time) {
  opt_.max_num_iterations = std::max(1, max_num_iterations);
  opt_.max_solver_time = std::max(1e-3, max_solver_time);
}

double Estimator::sigmaO() const {
  // "Single td" ties the window's offsets together: one value, as one shared
  // variable would be, without breaking the per-frame block layout.
  return opt_.single_td ? 1e-7 : opt_.sigma_o;
}

NavState Estimator::stateOf(const Frame& f) const {
  NavState x;
  x.p_w_b = posePosition(f.x);
  x.q_w_b = poseRotation(f.x).normalized();
  x.v_w_b = Vector3d(f.x + kFrameV);
  x.ba = Vector3d(f.b + kBiasA);
  x.bg = Vector3d(f.b + kBiasG);
  return x;
}

std::unique_ptr<Estimator::Frame> Estimator::makeFrame(const TrackedFrame& t, const NavState& x, double td) {
  auto f = std::make_unique<Frame>();
  f->stamp = t.stamp;
  Eigen::Map<Vector3d>{f->x + kFrameP} = x.p_w_b;
  Eigen::Map<Quaterniond>{f->x + kFrameQ} = x.q_w_b.normalized();
  Eigen::Map<Vector3d>{f->x + kFrameV} = x.v_w_b;
  Eigen::Map<Vector3d>{f->b + kBiasA} = x.ba;
  Eigen::Map<Vector3d>{f->b + kBiasG} = x.bg;
  f->x[kFrameTd] = td;
  // Rolling shutter: td_k puts the frame's one pose at the middle row.
  TrackedFrame rows;
  if (opt_.rolling_shutter) {
    rows = t;
    moveToMiddleRow(&rows, opt_.rolling_shutter_tr, opt_.image_height);
  }
  const TrackedFrame& obs = opt_.rolling_shutter ? rows : t;
  for (size_t i = 0; i < obs.size(); ++i) f->obs[obs.ids[i]] = obs.xy[i];
  return f;
}


void Estimator::initialize(const InitialState& init, const std::vector<TrackedFrame>& frames) {
  reset("");
  std::map<double, const TrackedFrame*> by_stamp;
  for (const TrackedFrame& t : frames) by_stamp[t.stamp] = &t;
  const size_t n = init.states.size();
  const size_t keep = std::min(n, static_cast<size_t>(opt_.num_keyframes + opt_.num_recent));
  for (size_t k = n - keep; k < n; ++k) {
    auto it = by_stamp.find(init.stamps[k]);
    if (it == by_stamp.end()) continue;
    auto f = makeFrame(*it->second, init.states[k], init.td);
    if (!window_.empty()) {
      const NavState prev = stateOf(*window_.back());
      f->pre_from_previous = std::make_shared<Preintegration>(imu_.between(window_.back()->stamp, f->stamp), prev.ba,
                                                              prev.bg, opt_.noise);
    }
    if (!buildCache(f.get())) continue;
    window_.push_back(std::move(f));
  }
  // The newest num_recent frames start in the recent zone, the others as keyframes.
  for (size_t k = 0; k < window_.size(); ++k) {
    const bool recent = k + opt_.num_recent >= window_.size();
    window_[k]->keyframe = true;
    window_[k]->in_keyframe_zone = !recent;
    window_[k]->still = init.at_rest;
  }
  holding_still_ = init.at_rest;
  onset_searches_left_ = init.at_rest && opt_.estimate_td ? opt_.onset_td_searches : 0;
  onset_td_center_ = init.td;
  onset_td_chosen_ = NAN;
  Eigen::Map<Vector3d>{extrinsic_} = init.p_b_c;
  Eigen::Map<Quaterniond>{extrinsic_ + 3} = Quaterniond(init.R_b_c).normalized();
  for (const auto& [id, p] : init.p_w_f) {
    Landmark& l = landmarks_[id];
    Eigen::Map<Vector3d>{l.p_w_f} = p;
    l.triangulated = true;
  }
  initialized_ = window_.size() >= 2;
  started_at_ = window_.empty() ? 0.0 : window_.back()->stamp;
  if (initialized_) {
    updatePropagation();
    triangulate();
    addInitialPrior(init);
  } else {
    failure_ = "initial state has fewer than 2 frames with IMU around them";
  }
}

void Estimator::addInitialPrior(const InitialState& init) {
  // Until keyframes leave, nothing but damping would hold the gauge; the
  // prior carries it on through the landmarks it keeps.
  // The initialiser's offset enters as a prior on the first frame's td_k
  // with its uncertainty: a wide one when the search could not see it.
  // The accelerometer bias starts near the initialiser's (held at zero
  // there) within the sensor's turn-on spread. A gyroscope bias measured
  // at rest keeps its sigma: without it the first motion, while the window
  // is still held at zero velocity, can be explained as a tilt of gravity
  // through the bias.
  const bool td_prior = opt_.estimate_td && init.td_sigma > 0.0 && std::isfinite(init.td_sigma);
  const bool ba_prior = opt_.acc_bias_prior_sigma > 0.0;
  const bool bg_prior = init.bg_sigma > 0.0 && std::isfinite(init.bg_sigma);
  if (!opt_.gauge_prior && !td_prior && !ba_prior && !bg_prior) return;
  auto m = std::make_shared<Marginalization>();
  Frame* f0 = window_.front().get();
  if (opt_.gauge_prior) m->addFactor(std::make_unique<FrameGaugePrior>(f0->x, 1e-3, 1e-3), nullptr, {f0->x}, {});
  if (td_prior) m->addFactor(std::make_unique<FrameTdPrior>(init.td, init.td_sigma), nullptr, {f0->x}, {});
  if (ba_prior)
    m->addFactor(std::make_unique<AccBiasPrior>(stateOf(*window_.front()).ba, opt_.acc_bias_prior_sigma), nullptr,
                 {f0->b}, {});
  if (bg_prior)
    m->addFactor(std::make_unique<GyroBiasPrior>(stateOf(*window_.front()).bg, init.bg_sigma), nullptr, {f0->b}, {});
  // The window has no prior yet (reset by initialize()).
  replacePrior(m);
}

const char* toString(FrameOutcome outcome) {
  switch (outcome) {
    case FrameOutcome::kNotInitialized: return "not initialised";
    case FrameOutcome::kWaitingForImu: return "waiting for IMU";
    case FrameOutcome::kNotNewer: return "not newer than the window";
    case FrameOutcome::kEstimated: return "estimated";
    case FrameOutcome::kFailedAndReset: return "failed, estimator reset";
  }
  return "unknown";
}

FrameOutcome Estimator::processFrame(const TrackedFrame& t, EstimatorOutput* out) {
  if (!initialized_) return FrameOutcome::kNotInitialized;
  retired_.clear();
  Frame* last = window_.back().get();
  if (!(t.stamp > last->stamp)) return FrameOutcome::kNotNewer;
  const double td = last->td();
  // Before the first motion of a start from rest, room for the offsets the
  // onset search may try.
  const double half_span =
      imuHalfSpanAroundFrame(onset_searches_left_ > 0 ? std::abs(td) + opt_.onset_td_search_range : td);
  if (imu_.empty() || imu_.back().t < t.stamp + half_span) return FrameOutcome::kWaitingForImu;

  // Predict the new state from the last one through the IMU.
  const NavState xl = stateOf(*last);
  auto pre = std::make_shared<Preintegration>(imu_.between(last->stamp, t.stamp), xl.ba, xl.bg, opt_.noise);
  const NavState x = predictState(xl, pre->delta(), g_w_);
  auto f = makeFrame(t, x, td);
  f->pre_from_previous = pre;
  if (!buildCache(f.get())) return FrameOutcome::kWaitingForImu;  // nor reaches back far enough around it
  if (holding_still_) {
    int common = 0;
    const double moved = medianFeatureMotionPx(window_.front()->obs, f->obs, opt_.focal, &common);
    f->still = common >= opt_.min_still_features && moved <= opt_.max_still_motion_px;
    holding_still_ = f->still;
  }
  f->keyframe = isKeyframe(*f);
  window_.push_back(std::move(f));

  // Rebuild caches an offset has outgrown (and propagate every frame).
  rebuildOutgrownCaches();
  if (opt_.pause_recorded_views && !window_.back()->still) window_.back()->still = framePauses(*window_.back());
  triangulate();
  EstimatorOutput local;
  EstimatorOutput* o = out ? out : &local;
  solveWindow(o);
  rejectOutliers();
  const std::string why = checkFailure(x);
  if (!why.empty()) {
    fillOutput(o);
    reset(why);
    return FrameOutcome::kFailedAndReset;
  }
  fillOutput(o);
  if (opt_.pause_recorded_views) {
    recordNewestView();
  } else if (!window_.back()->still) {
    window_.back()->still = framePauses(*window_.back());
  }
  forgetUntrackedRejections(t);
  slideWindow(&o->marginalization_ms);
  // IMU older than the window (with room for negative offsets) is not needed again.
  imu_.dropBefore(window_.front()->stamp - 0.4);
  return FrameOutcome::kEstimated;
}

bool Estimator::isKeyframe(const Frame& f) const {
  // Keyframe if it moved the image enough since the last keyframe, or tracking thinned out.
  const Frame* last_kf = nullptr;
  for (auto it = window_.rbegin(); it != window_.rend(); ++it)
    if ((*it)->keyframe) {
      last_kf = it->get();
      break;
    }
  int common = 0;
  double parallax = 0.0;
  if (last_kf)
    for (const auto& [id, xy] : f.obs) {
      auto o = last_kf->obs.find(id);
      if (o == last_kf->obs.end()) continue;
      ++common;
      parallax += (xy - o->second).norm() * opt_.focal;
    }
  return !last_kf || common < opt_.min_tracked_for_keyframe ||
         parallax / std::max(common, 1) >= opt_.keyframe_parallax;
}

void Estimator::solveWindow(EstimatorOutput* out) {
  if (onset_searches_left_ > 0 && !window_.back()->still) {
    --onset_searches_left_;
    // Done once two decisive frames in a row chose the same offset: the first
    // frames of a motion can discriminate and still favour a wrong basin.
    if (solveOverOffsets(out) >= opt_.onset_td_decisive_cost) {
      const double chosen = window_.back()->x[kFrameTd];
      if (std::abs(chosen - onset_td_chosen_) < opt_.onset_td_search_step) onset_searches_left_ = 0;
      onset_td_chosen_ = chosen;
    }
  } else {
    solve(out);
  }
}

void Estimator::forgetUntrackedRejections(const TrackedFrame& t) {
  // Rejected tracks are remembered while the tracker still follows them.
  const std::set<int> tracked(t.ids.begin(), t.ids.end());
  for (auto it = rejected_ids_.begin(); it != rejected_ids_.end();)
    it = tracked.count(*it) ? std::next(it) : rejected_ids_.erase(it);
}

void Estimator::fillOutput(EstimatorOutput* out) const {
  const Frame& f = *window_.back();
  out->stamp = f.stamp;
  out->td = f.td();
  out->state = stateOf(f);
  const PropagatedState& s = f.propagation->state;
  out->t_corrected = s.t;
  out->p_w_b_corrected = s.p_w_b;
  out->q_w_b_corrected = s.q_w_b;
  out->v_w_b_corrected = s.v_w_b;
  out->p_b_c = posePosition(extrinsic_);
  out->R_b_c = poseRotation(extrinsic_).normalized().toRotationMatrix();
  out->keyframe = f.keyframe;
}

std::vector<WindowFrameState> Estimator::window() const {
  std::vector<WindowFrameState> out;
  for (const auto& f : window_) {
    WindowFrameState w;
    w.stamp = f->stamp;
    w.td = f->td();
    w.state = stateOf(*f);
    w.keyframe = f->keyframe;
    w.at_rest = f->still;
    w.t_corrected = f->propagation->state.t;
    w.p_w_b_corrected = f->propagation->state.p_w_b;
    w.q_w_b_corrected = f->propagation->state.q_w_b;
    w.observations = f->obs;
    out.push_back(std::move(w));
  }
  return out;
}

std::shared_ptr<const Preintegration> Estimator::preintegrationInto(size_t k) const {
  return k > 0 && k < window_.size() ? window_[k]->pre_from_previous : nullptr;
}

Eigen::Matrix4d Estimator::priorGaugeInformation(bool at_linearisation_point) const {
  if (!prior_) return Eigen::Matrix4d::Zero();
  std::set<const double*> frames, landmarks;
  for (const auto& f : window_) frames.insert(f->x);
  for (const auto& [id, l] : landmarks_) landmarks.insert(l.p_w_f);
  const Marginalization& m = *prior_;
  const Eigen::Vector3d e_z = Eigen::Vector3d::UnitZ();  // gravity's axis in the world
  Eigen::MatrixXd N = Eigen::MatrixXd::Zero(m.jacobian().cols(), 4);
  int row = 0;
  for (size_t i = 0; i < m.keptBlocks().size(); ++i) {
    const double* b = m.keptBlocks()[i];
    const int ambient = m.keptSizes()[i];
    const double* x = at_linearisation_point ? m.linearisationPoint()[i].data() : b;
    if (frames.count(b)) {
      // p, v turn with the world; q = q_w_b exp(dtheta): dtheta = R_w_b^T e_z.
      const Vector3d p(x + kFrameP), v(x + kFrameV);
      const Matrix3d R_w_b = Eigen::Map<const Quaterniond>(x + kFrameQ).normalized().toRotationMatrix();
      N.block<3, 3>(row, 0).setIdentity();
      N.block<3, 1>(row, 3) = e_z.cross(p);
      N.block<3, 1>(row + 3, 3) = R_w_b.transpose() * e_z;
      N.block<3, 1>(row + 6, 3) = e_z.cross(v);
    } else if (landmarks.count(b)) {
      const Vector3d p(x);
      N.block<3, 3>(row, 0).setIdentity();
      N.block<3, 1>(row, 3) = e_z.cross(p);
    }  // biases, the extrinsic and td do not change with the world frame
    row += tangentSize(ambient);
  }
  const Eigen::MatrixXd JN = m.jacobian() * N;
  return JN.transpose() * JN;
}

std::map<int, Eigen::Vector3d> Estimator::landmarks() const {
  std::map<int, Eigen::Vector3d> out;
  for (const auto& [id, l] : landmarks_)
    if (l.triangulated) out[id] = Eigen::Map<const Vector3d>(l.p_w_f);
  return out;
}

}  // namespace td_vio
