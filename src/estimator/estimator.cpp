#include "td_vio/estimator/estimator.h"

#include "td_vio/config/yaml_reader.h"
#include "td_vio/estimator/imu_factor.h"
#include "td_vio/estimator/parameter_blocks.h"
#include "td_vio/estimator/prior_factors.h"
#include "td_vio/estimator/time_offset_factor.h"
#include "td_vio/frontend/feature_motion.h"
#include "td_vio/math/so3.h"

#include <ceres/ceres.h>
#include <Eigen/SVD>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <limits>
#include <set>
#include <sstream>

namespace td_vio {

using Eigen::Matrix3d;
using Eigen::Quaterniond;
using Eigen::Vector2d;
using Eigen::Vector3d;

namespace {

double nowMs() {
  return 1e3 * std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

// A frame's propagation cache spans its stamp +- (|td| + kImuSpanMargin),
// at most kMaxImuHalfSpan: the offset's changes during a solve stay inside.
constexpr double kImuSpanMargin = 0.08;   // [s]
constexpr double kMaxImuHalfSpan = 0.35;  // [s]

}  // namespace

// --- options

EstimatorOptions EstimatorOptions::load(const std::string& yaml_path) {
  const YamlReader y(yaml_path);
  EstimatorOptions o;
  o.estimate_td = y.integer("estimate_td") != 0;
  o.td = y.number("td");
  o.rolling_shutter = y.integer("rolling_shutter", 0) != 0;
  o.rolling_shutter_tr = y.number("rolling_shutter_tr", 0.0);
  if (o.rolling_shutter) o.image_height = y.number("image_height");
  o.estimate_extrinsic = y.integer("estimate_extrinsic");
  if (o.estimate_extrinsic < 0 || o.estimate_extrinsic > 2)
    throw ConfigError(yaml_path + ": key 'estimate_extrinsic' must be 0, 1 or 2");
  if (o.estimate_extrinsic != 2 || y.has("extrinsicRotation")) {
    const cv::Mat R = y.matrix("extrinsicRotation", 3, 3), t = y.matrix("extrinsicTranslation", 3, 1);
    for (int r = 0; r < 3; ++r) {
      for (int c = 0; c < 3; ++c) o.R_b_c(r, c) = R.at<double>(r, c);
      o.p_b_c[r] = t.at<double>(r);
    }
    Eigen::JacobiSVD<Matrix3d> svd(o.R_b_c, Eigen::ComputeFullU | Eigen::ComputeFullV);
    if ((o.R_b_c.transpose() * o.R_b_c - Matrix3d::Identity()).norm() > 1e-3)
      throw ConfigError(yaml_path + ": key 'extrinsicRotation' is not a rotation matrix");
    o.R_b_c = svd.matrixU() * svd.matrixV().transpose();
  }
  const ImuConfig imu = loadImuConfig(yaml_path);
  o.noise = imu.noise;
  o.g_norm = imu.g_norm;
  o.max_solver_time = y.number("max_solver_time");
  o.max_num_iterations = y.integer("max_num_iterations");
  o.keyframe_parallax = y.number("keyframe_parallax");
  o.sigma_o = y.number("sigma_o", o.sigma_o);
  o.num_keyframes = y.integer("num_keyframes", o.num_keyframes);
  o.num_recent = y.integer("num_recent_frames", o.num_recent);
  o.single_td = y.integer("single_td", 0) != 0;
  o.prior_landmarks = y.integer("prior_landmarks", o.prior_landmarks);
  if (o.prior_landmarks < 0) throw ConfigError(yaml_path + ": key 'prior_landmarks' must be >= 0 (0: none)");
  o.onset_td_searches = y.integer("onset_td_searches", o.onset_td_searches);
  if (o.onset_td_searches < 0) throw ConfigError(yaml_path + ": key 'onset_td_searches' must be >= 0 (0: no search)");
  o.marginalize_ended_tracks = y.integer("marginalize_ended_tracks", o.marginalize_ended_tracks ? 1 : 0) != 0;
  o.function_tolerance = y.number("function_tolerance", o.function_tolerance);
  o.initial_trust_region_radius = y.number("initial_trust_region_radius", o.initial_trust_region_radius);
  o.gauge_prior = y.integer("gauge_prior", o.gauge_prior ? 1 : 0) != 0;
  o.acc_bias_prior_sigma = y.number("acc_bias_prior_sigma", o.acc_bias_prior_sigma);
  o.td_anchor_sigma = y.number("td_anchor_sigma", o.td_anchor_sigma);
  if (!(o.td_anchor_sigma >= 0.0) || !std::isfinite(o.td_anchor_sigma))
    throw ConfigError(yaml_path + ": key 'td_anchor_sigma' must be a finite number >= 0 (0: no anchor)");
  if (o.num_keyframes < 2 || o.num_recent < 1)
    throw ConfigError(yaml_path + ": num_keyframes must be >= 2 and num_recent_frames >= 1");
  if (!(o.sigma_o > 0)) throw ConfigError(yaml_path + ": key 'sigma_o' must be positive");
  if (o.max_num_iterations < 1) throw ConfigError(yaml_path + ": key 'max_num_iterations' must be >= 1");
  return o;
}

// --- window frame

struct Estimator::Frame {
  double stamp = 0.0;
  bool keyframe = false;  // decided on arrival (parallax, tracked count)
  bool promoted = false;  // left the recent zone as a keyframe
  bool still = false;     // at rest: velocity held at zero
  double x[kFrameSize];  // p, q, v, td
  double b[kBiasSize];   // ba, bg
  double* sx = x;        // where the solver keeps x and b during a solve
  double* sb = b;
  double td() const { return x[kFrameTd]; }
  std::shared_ptr<Preintegration> pre_in;  // from the previous window frame to this one
  std::vector<ImuSample> imu_in;           // its readings, kept for merging
  std::shared_ptr<FramePropagation> prop = std::make_shared<FramePropagation>();
  std::map<int, Vector2d> obs;
};

class Estimator::PropagationUpdater : public ceres::EvaluationCallback {
 public:
  explicit PropagationUpdater(Estimator* e) : e_(e) {}
  void PrepareForEvaluation(bool, bool new_evaluation_point) override {
    if (new_evaluation_point || !done_) e_->updatePropagation();
    done_ = true;
  }

 private:
  Estimator* e_;
  bool done_ = false;
};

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
  landmarks_.clear();
  prior_.reset();
  rejected_ids_.clear();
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

double imuHalfSpanAroundFrame(double td) {
  return std::min(kMaxImuHalfSpan, std::max(0.1, std::abs(td) + kImuSpanMargin));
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

bool Estimator::buildCache(Frame* f) {
  // Readings around t_k wide enough for the offset and its changes in a solve.
  const double half_span = imuHalfSpanAroundFrame(f->td());
  if (imu_.empty() || imu_.front().t > f->stamp - half_span || imu_.back().t < f->stamp + half_span) return false;
  const NavState x = stateOf(*f);
  f->prop->cache = std::make_shared<PropagationCache>(f->stamp, imu_.around(f->stamp, half_span), x.ba, x.bg);
  return true;
}

void Estimator::updatePropagation() {
  for (auto& f : window_) f->prop->update(f->sx, f->sb, g_w_);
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
      f->imu_in = imu_.between(window_.back()->stamp, f->stamp);
      const NavState prev = stateOf(*window_.back());
      f->pre_in = std::make_shared<Preintegration>(f->imu_in.front(), prev.ba, prev.bg, opt_.noise);
      for (size_t i = 1; i < f->imu_in.size(); ++i) f->pre_in->push(f->imu_in[i]);
    }
    if (!buildCache(f.get())) continue;
    window_.push_back(std::move(f));
  }
  // The newest num_recent frames start in the recent zone, the others as keyframes.
  for (size_t k = 0; k < window_.size(); ++k) {
    const bool recent = k + opt_.num_recent >= window_.size();
    window_[k]->keyframe = true;
    window_[k]->promoted = !recent;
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
  if (initialized_) {
    updatePropagation();
    triangulate();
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
    if (opt_.gauge_prior || td_prior || ba_prior || bg_prior) {
      auto m = std::make_shared<Marginalization>();
      Frame* f0 = window_.front().get();
      if (opt_.gauge_prior) m->addFactor(std::make_unique<FrameGaugePrior>(f0->x, 1e-3, 1e-3), nullptr, {f0->x}, {});
      if (td_prior) m->addFactor(std::make_unique<FrameTdPrior>(init.td, init.td_sigma), nullptr, {f0->x}, {});
      if (ba_prior)
        m->addFactor(std::make_unique<AccBiasPrior>(stateOf(*window_.front()).ba, opt_.acc_bias_prior_sigma), nullptr,
                     {f0->b}, {});
      if (bg_prior)
        m->addFactor(std::make_unique<GyroBiasPrior>(stateOf(*window_.front()).bg, init.bg_sigma), nullptr, {f0->b}, {});
      if (m->marginalize()) prior_ = m;
    }
  } else {
    failure_ = "initial state has fewer than 2 frames with IMU around them";
  }
}

void Estimator::triangulate() {
  std::map<int, std::vector<std::pair<const Frame*, Vector2d>>> obs;
  for (const auto& f : window_)
    for (const auto& [id, xy] : f->obs) obs[id].emplace_back(f.get(), xy);
  const Quaterniond q_b_c = poseRotation(extrinsic_).normalized();
  const Vector3d p_b_c = posePosition(extrinsic_);
  for (const auto& [id, list] : obs) {
    if (list.size() < 2) continue;
    Landmark& l = landmarks_[id];
    if (l.triangulated) continue;
    // Linear triangulation with the camera poses at the corrected times.
    Eigen::MatrixXd A(2 * list.size(), 4);
    std::vector<Matrix3d> R_c_w(list.size());
    std::vector<Vector3d> t_c_w(list.size());
    for (size_t i = 0; i < list.size(); ++i) {
      const PropagatedState& s = list[i].first->prop->state;
      const Quaterniond q_w_c = s.q_w_b * q_b_c;
      const Vector3d p_w_c = s.p_w_b + s.q_w_b * p_b_c;
      R_c_w[i] = q_w_c.toRotationMatrix().transpose();
      t_c_w[i] = -R_c_w[i] * p_w_c;
      Eigen::Matrix<double, 3, 4> P;
      P << R_c_w[i], t_c_w[i];
      const Vector2d& xy = list[i].second;
      A.row(2 * i) = xy.x() * P.row(2) - P.row(0);
      A.row(2 * i + 1) = xy.y() * P.row(2) - P.row(1);
    }
    Eigen::JacobiSVD<Eigen::MatrixXd> svd(A, Eigen::ComputeFullV);
    const Eigen::Vector4d h = svd.matrixV().col(3);
    if (std::abs(h[3]) < 1e-12) continue;
    const Vector3d p = h.head<3>() / h[3];
    // Depth in front of every camera and a parallax angle of 1 deg or more.
    bool ok = true;
    double max_angle = 0.0;
    const Vector3d ray0 = (R_c_w[0].transpose() * Vector3d(list[0].second.x(), list[0].second.y(), 1)).normalized();
    for (size_t i = 0; i < list.size() && ok; ++i) {
      const Vector3d pc = R_c_w[i] * p + t_c_w[i];
      if (pc.z() < 0.1 || pc.z() > 100.0) ok = false;
      const Vector3d ray = (R_c_w[i].transpose() * Vector3d(list[i].second.x(), list[i].second.y(), 1)).normalized();
      max_angle = std::max(max_angle, std::acos(std::min(1.0, ray.dot(ray0))));
    }
    if (!ok || max_angle < 1.0 * M_PI / 180.0) continue;
    Eigen::Map<Vector3d>{l.p_w_f} = p;
    l.triangulated = true;
  }
}

double Estimator::solve(EstimatorOutput* out) {
  // Visual factors: triangulated landmarks seen at least twice, or held by
  // the prior (which already constrains them).
  std::map<int, int> count;
  for (const auto& f : window_)
    for (const auto& [id, xy] : f->obs) ++count[id];
  std::set<int>& used = solve_landmark_ids_;
  used.clear();
  for (const auto& f : window_)
    for (const auto& [id, xy] : f->obs) {
      auto it = landmarks_.find(id);
      if (it == landmarks_.end() || !it->second.triangulated) continue;
      if (count[id] < 2 && !inPrior(it->second)) continue;
      used.insert(id);
    }
  solve_landmarks_ = static_cast<int>(used.size());
  {
    const Frame& newest = *window_.back();
    const bool few = solve_landmarks_ < opt_.min_solve_landmarks &&
                     static_cast<int>(newest.obs.size()) >= 3 * opt_.min_solve_landmarks;
    if (!few) few_landmarks_since_ = std::numeric_limits<double>::infinity();
    else if (!std::isfinite(few_landmarks_since_)) few_landmarks_since_ = newest.stamp;
  }

  // The solve works on copies of the states in one buffer, laid out in window
  // order (frames, extrinsic, the prior's landmarks, the others by id). Ceres
  // orders blocks within an elimination group by address, so this keeps the
  // arithmetic, and the result, independent of where the heap put the states.
  std::vector<double*> blocks;
  std::vector<int> sizes;
  std::map<const double*, size_t> offset;
  size_t total = 0;
  auto place = [&](double* p, int n) {
    if (offset.count(p)) return;
    offset[p] = total;
    blocks.push_back(p);
    sizes.push_back(n);
    total += n;
  };
  for (auto& f : window_) {
    place(f->x, kFrameSize);
    place(f->b, kBiasSize);
  }
  place(extrinsic_, 7);
  for (auto& [id, l] : landmarks_)
    if (inPrior(l)) place(l.p_w_f, 3);
  if (prior_)
    for (size_t i = 0; i < prior_->keptBlocks().size(); ++i) place(prior_->keptBlocks()[i], prior_->keptSizes()[i]);
  for (int id : used) place(landmarks_.at(id).p_w_f, 3);
  std::vector<double> buffer(total);
  for (size_t i = 0; i < blocks.size(); ++i) std::copy(blocks[i], blocks[i] + sizes[i], buffer.data() + offset[blocks[i]]);
  auto at = [&](const double* p) { return buffer.data() + offset.at(p); };
  for (auto& f : window_) {
    f->sx = at(f->x);
    f->sb = at(f->b);
  }

  ceres::Problem::Options po;
  po.cost_function_ownership = ceres::TAKE_OWNERSHIP;
  po.loss_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  po.manifold_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  PropagationUpdater updater(this);
  po.evaluation_callback = &updater;
  ceres::Problem problem(po);

  for (auto& f : window_) {
    problem.AddParameterBlock(f->sx, kFrameSize, opt_.estimate_td ? frame_manifold_.get() : frame_manifold_fixed_td_.get());
    problem.AddParameterBlock(f->sb, kBiasSize);
  }
  double* ext = at(extrinsic_);
  problem.AddParameterBlock(ext, 7, pose_manifold_.get());
  if (opt_.estimate_extrinsic == 0) problem.SetParameterBlockConstant(ext);

  if (prior_) {
    std::vector<double*> kept;
    for (double* b : prior_->keptBlocks()) kept.push_back(at(b));
    problem.AddResidualBlock(new MarginalizationFactor(prior_), nullptr, kept);
  }
  for (size_t k = 1; k < window_.size(); ++k) {
    Frame* a = window_[k - 1].get();
    Frame* b = window_[k].get();
    if (b->pre_in && b->pre_in->dt() < 10.0) {
      const NavState xa = stateOf(*a);
      if (b->pre_in->needsRepropagation(xa.ba, xa.bg)) b->pre_in->repropagate(xa.ba, xa.bg);
      problem.AddResidualBlock(new ImuFactor(b->pre_in, g_w_), nullptr, a->sx, a->sb, b->sx, b->sb);
    }
    if (opt_.estimate_td)
      problem.AddResidualBlock(new TimeOffsetFactor(b->stamp - a->stamp, sigmaO()), nullptr, a->sx, b->sx);
  }
  for (auto& f : window_)
    if (f->still) problem.AddResidualBlock(new ZeroVelocityPrior(opt_.zero_velocity_sigma), nullptr, f->sx);
  const double w = opt_.focal / 1.5;
  std::map<int, double*> landmark_at;  // used landmarks' copies in the buffer
  for (int id : used) landmark_at.emplace_hint(landmark_at.end(), id, at(landmarks_.at(id).p_w_f));
  for (const auto& f : window_)
    for (const auto& [id, xy] : f->obs) {
      auto it = landmark_at.find(id);
      if (it != landmark_at.end())
        problem.AddResidualBlock(new ReprojectionFactor(xy, f->prop, w), loss_.get(), f->sx, ext, it->second);
    }

  ceres::Solver::Options so;
  so.linear_solver_type = ceres::DENSE_SCHUR;
  // Only landmarks are eliminated. The automatic ordering also picks bias
  // blocks (they have few neighbours), and the mixed block sizes then leave
  // the Schur eliminator without any fixed size (d,d,d instead of 2,3,d).
  // Landmarks held by the prior share its residual and are not eliminated.
  std::set<const double*> eliminate;
  for (int id : used) {
    const Landmark& l = landmarks_.at(id);
    if (!inPrior(l)) eliminate.insert(l.p_w_f);
  }
  auto ordering = std::make_shared<ceres::ParameterBlockOrdering>();
  for (double* b : blocks)
    if (problem.HasParameterBlock(at(b))) ordering->AddElementToGroup(at(b), eliminate.count(b) ? 0 : 1);
  so.linear_solver_ordering = ordering;
  so.trust_region_strategy_type = ceres::LEVENBERG_MARQUARDT;
  so.max_num_iterations = opt_.max_num_iterations;
  // With the landmarks in the prior the window converges in 3-4 iterations;
  // the rest only move poorly observed landmark depths (mm-level poses).
  so.function_tolerance = opt_.function_tolerance;
  // Levenberg-Marquardt starts with little damping: the prior holds the
  // gauge, and damping only slows the window along its weakly curved
  // directions (a radius of 1e6 grows 3x per step and left 10 % of the
  // april_c+60 solves at the iteration limit, still descending; Ceres'
  // default 1e4 is worse). At 1e14 (no damping at all) the simulated +60 ms
  // flight lost track once.
  so.initial_trust_region_radius = opt_.initial_trust_region_radius;
  so.max_solver_time_in_seconds = opt_.max_solver_time;
  so.num_threads = opt_.num_threads;
  so.minimizer_progress_to_stdout = false;
  so.logging_type = ceres::SILENT;
  ceres::Solver::Summary summary;
  const double t0 = nowMs();
  ceres::Solve(so, &problem, &summary);
  if (out) {
    out->solve_ms = nowMs() - t0;
    out->landmarks = solve_landmarks_;
    out->iterations = static_cast<int>(summary.iterations.size());
    out->evaluation_ms = 1e3 * (summary.residual_evaluation_time_in_seconds + summary.jacobian_evaluation_time_in_seconds);
    out->linear_solver_ms = 1e3 * summary.linear_solver_time_in_seconds;
  }
  for (size_t i = 0; i < blocks.size(); ++i) {
    const double* src = buffer.data() + offset[blocks[i]];
    std::copy(src, src + sizes[i], blocks[i]);
  }
  for (auto& f : window_) {
    f->sx = f->x;
    f->sb = f->b;
  }
  updatePropagation();
  return summary.final_cost;
}

void Estimator::rebuildOutgrownCaches() {
  for (auto& w : window_) {
    const double margin = 0.02;
    const PropagationCache& c = *w->prop->cache;
    if (w->stamp + w->td() < c.firstTime() + margin || w->stamp + w->td() > c.lastTime() - margin) buildCache(w.get());
  }
  updatePropagation();
}

double Estimator::solveOverOffsets(EstimatorOutput* out) {
  struct Snapshot {
    std::vector<std::array<double, kFrameSize>> x;
    std::vector<std::array<double, kBiasSize>> b;
    std::vector<std::pair<Landmark*, Landmark>> landmarks;
    std::array<double, 7> extrinsic;
  };
  auto take = [&]() {
    Snapshot s;
    for (const auto& f : window_) {
      s.x.emplace_back();
      std::copy(f->x, f->x + kFrameSize, s.x.back().begin());
      s.b.emplace_back();
      std::copy(f->b, f->b + kBiasSize, s.b.back().begin());
    }
    for (auto& [id, l] : landmarks_) s.landmarks.emplace_back(&l, l);
    std::copy(extrinsic_, extrinsic_ + 7, s.extrinsic.begin());
    return s;
  };
  auto restore = [&](const Snapshot& s) {
    for (size_t k = 0; k < window_.size(); ++k) {
      std::copy(s.x[k].begin(), s.x[k].end(), window_[k]->x);
      std::copy(s.b[k].begin(), s.b[k].end(), window_[k]->b);
    }
    for (const auto& [l, v] : s.landmarks) *l = v;
    std::copy(s.extrinsic.begin(), s.extrinsic.end(), extrinsic_);
  };
  const Snapshot start = take();
  Snapshot best, own;
  EstimatorOutput own_out;
  double own_cost = 0.0;
  double best_cost = std::numeric_limits<double>::infinity();
  double worst_cost = -std::numeric_limits<double>::infinity();
  const int n = static_cast<int>(std::floor(opt_.onset_td_search_range / opt_.onset_td_search_step + 1e-9));
  EstimatorOutput o;
  // The window's own offset (the plain solve) first, then the grid around
  // the offset handed over, outwards: around the handed-over one, not the
  // window's, which the first motion may already have pulled away towards
  // a wrong minimum (and the right offset out of a grid that followed it).
  for (int i = 0; i <= 2 * n + 1; ++i) {
    const double candidate = onset_td_center_ + (i % 2 ? 1 : -1) * (i / 2) * opt_.onset_td_search_step;
    const double shift = i == 0 ? 0.0 : candidate - window_.back()->x[kFrameTd];
    if (i > 0 && std::abs(shift) < 1e-6) continue;  // the plain solve's
    // An offset the caches cannot span is not tried.
    bool spanned = true;
    for (const auto& x : start.x) spanned = spanned && std::abs(x[kFrameTd] + shift) + kImuSpanMargin <= kMaxImuHalfSpan;
    if (i > 0 && !spanned) continue;
    restore(start);
    if (i > 0) {
      for (auto& f : window_) f->x[kFrameTd] += shift;
      rebuildOutgrownCaches();
      // The window's landmarks were triangulated at its own offset: each is
      // triangulated again at this one, and the same set takes part in every
      // candidate's solve (one that does not triangulate here keeps its point).
      for (const auto& [l, v] : start.landmarks)
        if (!inPrior(*l)) l->triangulated = false;
      triangulate();
      for (const auto& [l, v] : start.landmarks)
        if (l->triangulated != v.triangulated) *l = v;
    }
    const double cost = solve(&o);
    worst_cost = std::max(worst_cost, cost);
    if (i == 0) {
      own_cost = cost;
      own = take();
      own_out = o;
    }
    if (cost < best_cost) {
      best_cost = cost;
      best = take();
      if (out) *out = o;
    }
  }
  // Another offset replaces the window's own only on decisive evidence: a
  // lower cost by a few hundredths moves td for nothing.
  if (best_cost > own_cost - opt_.onset_td_decisive_cost) {
    best = own;
    if (out) *out = own_out;
  }
  restore(best);
  rebuildOutgrownCaches();
  return worst_cost - best_cost;
}

void Estimator::rejectOutliers() {
  // Landmarks whose mean reprojection error exceeds 3 px (at 460 px focal) or
  // that fall behind a camera are removed with their observations.
  const Quaterniond q_b_c = poseRotation(extrinsic_).normalized();
  const Vector3d p_b_c = posePosition(extrinsic_);
  std::map<int, std::pair<double, int>> err;
  std::set<int> bad;
  for (const auto& f : window_) {
    const PropagatedState& s = f->prop->state;
    for (const auto& [id, xy] : f->obs) {
      auto it = landmarks_.find(id);
      if (it == landmarks_.end() || !it->second.triangulated) continue;
      const Vector3d pc = q_b_c.conjugate() * (s.q_w_b.conjugate() * (Eigen::Map<const Vector3d>(it->second.p_w_f) - s.p_w_b) - p_b_c);
      if (pc.z() < 0.05) {
        bad.insert(id);
        continue;
      }
      auto& e = err[id];
      e.first += (pc.head<2>() / pc.z() - xy).norm() * opt_.focal;
      e.second += 1;
    }
  }
  for (const auto& [id, e] : err)
    if (e.first / e.second > 3.0) bad.insert(id);
  // Counted among the solve's landmarks: the divergence check compares the two.
  rejected_landmarks_ = 0;
  for (int id : bad) rejected_landmarks_ += solve_landmark_ids_.count(id) ? 1 : 0;
  rejected_ids_.insert(bad.begin(), bad.end());
  std::set<double*> from_prior;
  for (int id : bad) {
    auto it = landmarks_.find(id);
    if (it != landmarks_.end() && inPrior(it->second)) from_prior.insert(it->second.p_w_f);
  }
  marginalizeFromPrior(from_prior);
  for (int id : bad) {
    landmarks_.erase(id);
    for (auto& f : window_) f->obs.erase(id);
  }
}

bool Estimator::newestPauses() const {
  const Frame& n = *window_.back();
  const Frame* r = nullptr;
  for (auto it = window_.rbegin(); it != window_.rend(); ++it)
    if ((*it)->stamp <= n.stamp - opt_.still_baseline) {
      r = it->get();
      break;
    }
  if (!r) return false;
  const Quaterniond q_b_c = poseRotation(extrinsic_).normalized();
  const Matrix3d R_n_r = ((n.prop->state.q_w_b * q_b_c).conjugate() * (r->prop->state.q_w_b * q_b_c)).toRotationMatrix();
  std::vector<double> moved;
  for (const auto& [id, xy] : n.obs) {
    auto o = r->obs.find(id);
    if (o == r->obs.end()) continue;
    const Vector3d p = R_n_r * Vector3d(o->second.x(), o->second.y(), 1.0);
    if (p.z() <= 0.0) continue;
    moved.push_back((p.head<2>() / p.z() - xy).norm() * opt_.focal);
  }
  if (static_cast<int>(moved.size()) < opt_.min_still_features) return false;
  std::nth_element(moved.begin(), moved.begin() + moved.size() / 2, moved.end());
  if (moved[moved.size() / 2] > opt_.max_pause_motion_px) return false;
  // The IMU must agree: the lever arm of a pan moves the camera too, and so
  // does the slow start of a walk; only the second makes the accelerometer,
  // gravity and bias taken out, integrate to a velocity.
  const NavState x = stateOf(*r);
  Quaterniond q = x.q_w_b;
  Vector3d v = Vector3d::Zero();
  double worst = 0.0;
  const std::vector<ImuSample> s = imu_.between(r->stamp, n.stamp);
  for (size_t i = 1; i < s.size(); ++i) {
    const double dt = s[i].t - s[i - 1].t;
    const Quaterniond q1 = (q * math::expQuat(0.5 * (s[i - 1].gyr + s[i].gyr) * dt - x.bg * dt)).normalized();
    const Vector3d a = 0.5 * (q * (s[i - 1].acc - x.ba) + q1 * (s[i].acc - x.ba));
    v += (a - g_w_) * dt;
    q = q1;
    worst = std::max(worst, v.norm());
  }
  return worst <= opt_.max_pause_velocity;
}

bool Estimator::inPrior(const Landmark& l) const { return prior_ && prior_->involves(l.p_w_f); }

void Estimator::marginalizeFromPrior(const std::set<double*>& blocks) {
  if (!prior_ || blocks.empty()) return;
  std::set<double*> drop;
  for (double* b : blocks)
    if (prior_->involves(b)) drop.insert(b);
  if (drop.empty()) return;
  auto m = std::make_shared<Marginalization>();
  m->addFactor(std::make_unique<MarginalizationFactor>(prior_), nullptr, prior_->keptBlocks(), drop);
  if (m->marginalize()) prior_ = m;
  else prior_.reset();
}

std::string Estimator::checkFailure(const NavState& before) const {
  const Frame& newest = *window_.back();
  const NavState x = stateOf(newest);
  if (x.ba.norm() > 2.5) return "accelerometer bias estimate above 2.5 m/s^2";
  if (x.bg.norm() > 1.0) return "gyroscope bias estimate above 1.0 rad/s";
  if ((x.p_w_b - before.p_w_b).norm() > 5.0) return "position jumped by more than 5 m in one frame";
  if (math::logQuat(before.q_w_b.conjugate() * x.q_w_b).norm() > 50.0 * M_PI / 180.0)
    return "rotation jumped by more than 50 deg in one frame";
  if (!x.p_w_b.allFinite() || !x.v_w_b.allFinite()) return "state is not finite";
  // Beyond the initialiser's widest offset search (0.8 s): no sensor pair
  // td_vio expects is that far apart; the estimate ran off.
  if (std::abs(window_.back()->td()) > 1.0) return "time offset estimate beyond 1 s";
  // The estimate left the images behind (a burst of wrong IMU data, a
  // diverging solve): most landmarks stop fitting at once, or none of the
  // newest frame's many tracked features does. Bias and jump checks alone
  // let such a run drift off for metres without a word.
  if (solve_landmarks_ >= 30 && rejected_landmarks_ > solve_landmarks_ / 2) {
    std::ostringstream ss;
    ss << rejected_landmarks_ << " of " << solve_landmarks_ << " landmarks stopped fitting the estimate in one solve";
    return ss.str();
  }
  // The images stopped holding the estimate: for a while almost no landmark
  // fits although the tracker follows many features, and the window, on the
  // IMU alone, speeds up (a wrong accelerometer bias grows the velocity
  // without bound). Standing still and panning leaves as few landmarks (no
  // parallax to triangulate new ones) but not the speed.
  if (few_landmarks_since_ < newest.stamp - opt_.max_imu_only_time &&
      x.v_w_b.norm() > opt_.max_imu_only_speed) {
    std::ostringstream ss;
    ss.precision(3);
    ss << "only " << solve_landmarks_ << " landmarks fit the estimate for " << newest.stamp - few_landmarks_since_
       << " s while " << newest.obs.size() << " features are tracked, at " << x.v_w_b.norm() << " m/s";
    return ss.str();
  }
  // Only tracks the estimate has lost count: features that are not yet
  // triangulated for want of parallax (a pan while standing still, a pause)
  // are not a divergence.
  int fitting = 0, lost = 0;
  for (const auto& [id, xy] : newest.obs) {
    auto it = landmarks_.find(id);
    fitting += it != landmarks_.end() && it->second.triangulated;
    lost += rejected_ids_.count(id) > 0;
  }
  if (newest.obs.size() >= 50 && fitting < 5 && 2 * lost >= static_cast<int>(newest.obs.size()) &&
      window_.size() >= static_cast<size_t>(opt_.num_keyframes)) {
    std::ostringstream ss;
    ss << "only " << fitting << " of the newest frame's " << newest.obs.size() << " tracked features fit the estimate";
    return ss.str();
  }
  return "";
}

void Estimator::marginalizeOldest() {
  Frame* f0 = window_[0].get();
  auto m = std::make_shared<Marginalization>();
  std::set<double*> drop0 = {f0->x, f0->b};
  if (prior_) {
    std::set<double*> drop;
    for (double* b : prior_->keptBlocks())
      if (drop0.count(b)) drop.insert(b);
    m->addFactor(std::make_unique<MarginalizationFactor>(prior_), nullptr, prior_->keptBlocks(), drop);
  }
  if (window_.size() > 1) {
    Frame* f1 = window_[1].get();
    if (f1->pre_in && f1->pre_in->dt() < 10.0)
      m->addFactor(std::make_unique<ImuFactor>(f1->pre_in, g_w_), nullptr, {f0->x, f0->b, f1->x, f1->b},
                   {f0->x, f0->b});
    if (opt_.estimate_td)
      m->addFactor(std::make_unique<TimeOffsetFactor>(f1->stamp - f0->stamp, sigmaO()), nullptr, {f0->x, f1->x},
                   {f0->x});
  }
  // What the dropped observations said about the time offset is kept as a
  // prior of td_anchor_sigma on the next frame's td. It has no measurement of
  // its own behind it, but without it a start 40 ms off converges 2-5x worse
  // on a handheld clip (doc/estimator.md): only the window's own images then
  // hold the offset.
  if (opt_.estimate_td && opt_.td_anchor_sigma > 0.0 && window_.size() > 1) {
    Frame* f1 = window_[1].get();
    m->addFactor(std::make_unique<FrameTdPrior>(f1->td(), opt_.td_anchor_sigma), nullptr, {f1->x}, {});
  }
  if (f0->still)
    m->addFactor(std::make_unique<ZeroVelocityPrior>(opt_.zero_velocity_sigma), nullptr, {f0->x}, {f0->x});
  // What the leaving frame saw (doc/estimator.md). With
  // marginalize_ended_tracks, a track that ended (the newest frame no longer
  // sees it), which gets no new observation, leaves with the oldest frame that
  // saw it: its landmark is marginalised with all its observations in the
  // window's keyframes, so what it said about the poses, scale and offsets is
  // kept and counted once; otherwise those are dropped. A track that goes on keeps
  // its landmark in the window; the leaving frame's observation of it is
  // marginalised with the landmark kept in the prior, for the landmarks the
  // prior already holds and up to prior_landmarks with the longest tracks
  // (the prior's residual ties them together, so the Schur step cannot
  // eliminate them: each adds 3 to the reduced system), and dropped for the
  // others. A landmark leaves the prior when the window no longer sees it.
  std::set<int> ended;
  if (opt_.marginalize_ended_tracks && window_.size() > 1) {
    const Frame& newest = *window_.back();
    const double w = opt_.focal / 1.5;
    for (const auto& [id, xy] : f0->obs) {
      if (newest.obs.count(id)) continue;
      auto it = landmarks_.find(id);
      if (it == landmarks_.end() || !it->second.triangulated) continue;
      // Keyframes only: a frame that is not one is dropped soon, and its
      // states would have to be eliminated from the prior again.
      std::vector<Frame*> seen_by;
      for (auto& f : window_)
        if (f->keyframe && f->obs.count(id)) seen_by.push_back(f.get());
      if (seen_by.size() < 2 && !inPrior(it->second)) continue;
      double* p_w_f = it->second.p_w_f;
      for (Frame* f : seen_by)
        m->addFactor(std::make_unique<ReprojectionFactor>(f->obs.at(id), f->prop, w), loss_.get(),
                     {f->x, extrinsic_, p_w_f}, {f0->x, p_w_f});
      ended.insert(id);
    }
  }
  if (opt_.prior_landmarks > 0 && window_.size() > 1) {
    std::map<int, int> later;  // observations after the oldest frame
    for (size_t k = 1; k < window_.size(); ++k)
      for (const auto& [id, xy] : window_[k]->obs) ++later[id];
    std::vector<std::pair<int, int>> fresh;  // (-later count, id)
    std::vector<int> held_in_prior;  // landmarks whose observation here is marginalised
    int held = 0;
    for (const auto& [id, l] : landmarks_) held += inPrior(l) ? 1 : 0;
    for (const auto& [id, xy] : f0->obs) {
      auto it = landmarks_.find(id);
      if (it == landmarks_.end() || !it->second.triangulated || later[id] == 0 || ended.count(id)) continue;
      if (inPrior(it->second)) held_in_prior.push_back(id);
      else if (later[id] >= 2) fresh.emplace_back(-later[id], id);
    }
    std::sort(fresh.begin(), fresh.end());
    for (size_t i = 0; i < fresh.size() && held < opt_.prior_landmarks; ++i, ++held) held_in_prior.push_back(fresh[i].second);
    const double w = opt_.focal / 1.5;
    for (int id : held_in_prior)
      m->addFactor(std::make_unique<ReprojectionFactor>(f0->obs.at(id), f0->prop, w), loss_.get(),
                   {f0->x, extrinsic_, landmarks_.at(id).p_w_f}, {f0->x});
  }
  if (m->marginalize()) {
    prior_ = m;
  } else {
    prior_.reset();
  }
  window_.pop_front();
  if (!window_.empty()) {
    window_.front()->pre_in.reset();
    window_.front()->imu_in.clear();
  }
  for (auto& f : window_)
    for (int id : ended) f->obs.erase(id);
  pruneLandmarks();
}

void Estimator::pruneLandmarks() {
  std::set<int> seen;
  for (const auto& f : window_)
    for (const auto& [id, xy] : f->obs) seen.insert(id);
  std::set<double*> unseen;
  for (auto& [id, l] : landmarks_)
    if (!seen.count(id) && inPrior(l)) unseen.insert(l.p_w_f);
  marginalizeFromPrior(unseen);
  for (auto it = landmarks_.begin(); it != landmarks_.end();) {
    if (seen.count(it->first)) {
      ++it;
      continue;
    }
    if (it->second.triangulated) retired_.emplace_back(it->first, Eigen::Map<const Vector3d>(it->second.p_w_f));
    it = landmarks_.erase(it);
  }
}

void Estimator::dropFrame(size_t index) {
  Frame* f = window_[index].get();
  // If the prior still holds the frame's states, eliminate them from it alone.
  if (prior_ && (prior_->involves(f->x) || prior_->involves(f->b))) {
    auto m = std::make_shared<Marginalization>();
    std::set<double*> drop = {f->x, f->b};
    m->addFactor(std::make_unique<MarginalizationFactor>(prior_), nullptr, prior_->keptBlocks(), drop);
    if (m->marginalize()) prior_ = m;
    else prior_.reset();
  }
  // Its IMU joins the next frame's preintegration.
  if (index + 1 < window_.size()) {
    Frame* next = window_[index + 1].get();
    if (f->pre_in && next->pre_in && index > 0) {
      std::vector<ImuSample> merged = f->imu_in;
      merged.insert(merged.end(), next->imu_in.begin() + 1, next->imu_in.end());
      const NavState prev = stateOf(*window_[index - 1]);
      auto pre = std::make_shared<Preintegration>(merged.front(), prev.ba, prev.bg, opt_.noise);
      for (size_t i = 1; i < merged.size(); ++i) pre->push(merged[i]);
      next->pre_in = pre;
      next->imu_in = std::move(merged);
    } else {
      next->pre_in.reset();
      next->imu_in.clear();
    }
  }
  window_.erase(window_.begin() + index);
  pruneLandmarks();
}

void Estimator::slideWindow(double* marg_ms) {
  const double t0 = nowMs();
  // Frames beyond the recent zone become keyframes or leave.
  for (;;) {
    size_t promoted = 0;
    while (promoted < window_.size() && window_[promoted]->promoted) ++promoted;
    const size_t recent = window_.size() - promoted;
    if (recent <= static_cast<size_t>(opt_.num_recent)) break;
    Frame* f = window_[promoted].get();
    if (f->keyframe) {
      f->promoted = true;
    } else {
      dropFrame(promoted);
    }
  }
  for (;;) {
    size_t keyframes = 0;
    while (keyframes < window_.size() && window_[keyframes]->promoted) ++keyframes;
    if (keyframes <= static_cast<size_t>(opt_.num_keyframes)) break;
    updatePropagation();
    marginalizeOldest();
  }
  if (marg_ms) *marg_ms = nowMs() - t0;
}

void Estimator::fillOutput(EstimatorOutput* out) const {
  const Frame& f = *window_.back();
  out->stamp = f.stamp;
  out->td = f.td();
  out->state = stateOf(f);
  const PropagatedState& s = f.prop->state;
  out->t_corrected = s.t;
  out->p_w_b_corrected = s.p_w_b;
  out->q_w_b_corrected = s.q_w_b;
  out->v_w_b_corrected = s.v_w_b;
  out->p_b_c = posePosition(extrinsic_);
  out->R_b_c = poseRotation(extrinsic_).normalized().toRotationMatrix();
  out->keyframe = f.keyframe;
}

bool Estimator::processFrame(const TrackedFrame& t, EstimatorOutput* out) {
  if (!initialized_) return false;
  retired_.clear();
  Frame* last = window_.back().get();
  if (!(t.stamp > last->stamp)) return true;  // old or repeated frame: nothing to do
  const double td = last->td();
  // Before the first motion of a start from rest, room for the offsets the
  // onset search may try.
  const double half_span =
      imuHalfSpanAroundFrame(onset_searches_left_ > 0 ? std::abs(td) + opt_.onset_td_search_range : td);
  if (imu_.empty() || imu_.back().t < t.stamp + half_span) return false;

  // Predict the new state from the last one through the IMU.
  const NavState xl = stateOf(*last);
  std::vector<ImuSample> readings = imu_.between(last->stamp, t.stamp);
  auto pre = std::make_shared<Preintegration>(readings.front(), xl.ba, xl.bg, opt_.noise);
  for (size_t i = 1; i < readings.size(); ++i) pre->push(readings[i]);
  NavState x = xl;
  const double dt = pre->dt();
  const Matrix3d R = xl.q_w_b.toRotationMatrix();
  x.p_w_b = xl.p_w_b + xl.v_w_b * dt - 0.5 * g_w_ * dt * dt + R * pre->delta().alpha;
  x.v_w_b = xl.v_w_b - g_w_ * dt + R * pre->delta().beta;
  x.q_w_b = (xl.q_w_b * pre->delta().gamma).normalized();
  auto f = makeFrame(t, x, td);
  f->pre_in = pre;
  f->imu_in = std::move(readings);
  if (!buildCache(f.get())) return false;
  if (holding_still_) {
    int common = 0;
    const double moved = medianFeatureMotionPx(window_.front()->obs, f->obs, opt_.focal, &common);
    f->still = common >= opt_.min_still_features && moved <= opt_.max_still_motion_px;
    holding_still_ = f->still;
  }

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
    for (const auto& [id, xy] : f->obs) {
      auto o = last_kf->obs.find(id);
      if (o == last_kf->obs.end()) continue;
      ++common;
      parallax += (xy - o->second).norm() * opt_.focal;
    }
  f->keyframe = !last_kf || common < opt_.min_tracked_for_keyframe ||
                parallax / std::max(common, 1) >= opt_.keyframe_parallax;
  window_.push_back(std::move(f));

  // Rebuild caches an offset has outgrown.
  rebuildOutgrownCaches();
  triangulate();
  EstimatorOutput local;
  EstimatorOutput* o = out ? out : &local;
  if (onset_searches_left_ > 0 && !window_.back()->still) {
    --onset_searches_left_;
    // Done once two decisive frames in a row chose the same offset: the first
    // frames of a motion can discriminate and still favour a wrong basin.
    if (solveOverOffsets(o) >= opt_.onset_td_decisive_cost) {
      const double chosen = window_.back()->x[kFrameTd];
      if (std::abs(chosen - onset_td_chosen_) < opt_.onset_td_search_step) onset_searches_left_ = 0;
      onset_td_chosen_ = chosen;
    }
  } else {
    solve(o);
  }
  rejectOutliers();
  const std::string why = checkFailure(x);
  if (!why.empty()) {
    fillOutput(o);
    reset(why);
    return true;
  }
  fillOutput(o);
  if (!window_.back()->still) window_.back()->still = newestPauses();
  // Rejected tracks are remembered while the tracker still follows them.
  {
    const std::set<int> tracked(t.ids.begin(), t.ids.end());
    for (auto it = rejected_ids_.begin(); it != rejected_ids_.end();)
      it = tracked.count(*it) ? std::next(it) : rejected_ids_.erase(it);
  }
  slideWindow(&o->marginalization_ms);
  // IMU older than the window (with room for negative offsets) is not needed again.
  imu_.dropBefore(window_.front()->stamp - 0.4);
  return true;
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
    w.t_corrected = f->prop->state.t;
    w.p_w_b_corrected = f->prop->state.p_w_b;
    w.q_w_b_corrected = f->prop->state.q_w_b;
    w.observations = f->obs;
    out.push_back(std::move(w));
  }
  return out;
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
