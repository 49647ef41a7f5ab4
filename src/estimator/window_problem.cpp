// td_vio's Estimator: the Ceres problem of the window. The states are copied
// into one buffer in a fixed layout, the problem is built over the copies,
// solved and copied back; the frames' propagation follows the solver through
// PropagationUpdater. Also the frames' propagation caches and the onset
// search over offsets (solveOverOffsets).
#include "td_vio/estimator/estimator.h"

#include "estimator_internal.h"

#include "td_vio/estimator/imu_factor.h"
#include "td_vio/estimator/parameter_blocks.h"
#include "td_vio/estimator/prior_factors.h"
#include "td_vio/estimator/time_offset_factor.h"

#include <ceres/ceres.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <map>
#include <set>
#include <vector>

namespace td_vio {

using estimator_internal::nowMs;

namespace {

// A frame's propagation cache spans its stamp +- (|td| + kImuSpanMargin),
// at most kMaxImuHalfSpan: the offset's changes during a solve stay inside.
constexpr double kImuSpanMargin = 0.08;   // [s]
constexpr double kMaxImuHalfSpan = 0.35;  // [s]

ceres::Solver::Options solverOptions(const EstimatorOptions& opt) {
  ceres::Solver::Options so;
  so.linear_solver_type = ceres::DENSE_SCHUR;
  so.trust_region_strategy_type = ceres::LEVENBERG_MARQUARDT;
  so.max_num_iterations = opt.max_num_iterations;
  // With the landmarks in the prior the window converges in 3-4 iterations;
  // the rest only move poorly observed landmark depths (mm-level poses).
  so.function_tolerance = opt.function_tolerance;
  // Levenberg-Marquardt starts with little damping: the prior holds the
  // gauge, and damping only slows the window along its weakly curved
  // directions (BENCHMARKS.md, "Solver damping").
  so.initial_trust_region_radius = opt.initial_trust_region_radius;
  so.max_solver_time_in_seconds = opt.max_solver_time;
  so.num_threads = opt.num_threads;
  so.minimizer_progress_to_stdout = false;
  so.logging_type = ceres::SILENT;
  return so;
}

// Whether the frames' caches can span their offsets x[kFrameTd] moved by shift.
bool cachesSpan(const std::vector<std::array<double, kFrameSize>>& x, double shift) {
  bool spanned = true;
  for (const auto& xk : x) spanned = spanned && std::abs(xk[kFrameTd] + shift) + kImuSpanMargin <= kMaxImuHalfSpan;
  return spanned;
}

}  // namespace

// The frames' propagation at the solver's current values, before each
// evaluation at a new point.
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

// The solve works on copies of the states in one buffer, laid out in window
// order (frames, extrinsic, the prior's landmarks, the others by id). Ceres
// orders blocks within an elimination group by address, so this keeps the
// arithmetic, and the result, independent of where the heap put the states.
struct Estimator::SolveLayout {
  std::vector<double*> blocks;  // the states, in layout order
  std::vector<int> sizes;
  std::map<const double*, size_t> offset;  // of each state's copy in buffer
  size_t total = 0;
  std::vector<double> buffer;

  void place(double* p, int n) {
    if (offset.count(p)) return;
    offset[p] = total;
    blocks.push_back(p);
    sizes.push_back(n);
    total += n;
  }
  // The copy of state p.
  double* at(const double* p) { return buffer.data() + offset.at(p); }
};

// The window's states, as solveOverOffsets() keeps them and restores them
// between candidate offsets.
struct Estimator::WindowSnapshot {
  std::vector<std::array<double, kFrameSize>> x;
  std::vector<std::array<double, kBiasSize>> b;
  std::vector<std::pair<Landmark*, Landmark>> landmarks;
  std::array<double, 7> extrinsic;
};

// --- propagation caches

double imuHalfSpanAroundFrame(double td) {
  return std::min(kMaxImuHalfSpan, std::max(0.1, std::abs(td) + kImuSpanMargin));
}

bool Estimator::buildCache(Frame* f) {
  // Readings around t_k wide enough for the offset and its changes in a solve.
  const double half_span = imuHalfSpanAroundFrame(f->td());
  if (imu_.empty() || imu_.front().t > f->stamp - half_span || imu_.back().t < f->stamp + half_span) return false;
  const NavState x = stateOf(*f);
  f->propagation->cache = std::make_shared<PropagationCache>(f->stamp, imu_.around(f->stamp, half_span), x.ba, x.bg);
  return true;
}

void Estimator::updatePropagation() {
  for (auto& f : window_) f->propagation->update(f->solve_x, f->solve_b, g_w_);
}

void Estimator::rebuildOutgrownCaches() {
  for (auto& w : window_) {
    const double margin = 0.02;
    const PropagationCache& c = *w->propagation->cache;
    if (w->stamp + w->td() < c.firstTime() + margin || w->stamp + w->td() > c.lastTime() - margin) buildCache(w.get());
  }
  updatePropagation();
}

// --- the solve

double Estimator::solve(EstimatorOutput* out) {
  // count and landmark_at live as long as the solve, as they always have:
  // with marginalize_ended_tracks, Marginalization eliminates landmarks in
  // the order of their addresses, so the heap's history shows in the result.
  const std::map<int, int> count = observationCounts();
  chooseSolveLandmarks(count);
  SolveLayout layout;
  layOutSolveStates(&layout);

  ceres::Problem::Options po;
  po.cost_function_ownership = ceres::TAKE_OWNERSHIP;
  po.loss_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  po.manifold_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  PropagationUpdater updater(this);
  po.evaluation_callback = &updater;
  ceres::Problem problem(po);
  addParameterBlocks(&problem, &layout);
  addPriorAndMotionResiduals(&problem, &layout);
  std::map<int, double*> landmark_at;  // used landmarks' copies in the buffer
  for (int id : solve_landmark_ids_) landmark_at.emplace_hint(landmark_at.end(), id, layout.at(landmarks_.at(id).p_w_f));
  addReprojectionResiduals(&problem, layout.at(extrinsic_), landmark_at);

  ceres::Solver::Options so = solverOptions(opt_);
  // Only landmarks are eliminated. The automatic ordering also picks bias
  // blocks (they have few neighbours), and the mixed block sizes then leave
  // the Schur eliminator without any fixed size (d,d,d instead of 2,3,d).
  // Landmarks held by the prior share its residual and are not eliminated.
  const std::set<const double*> eliminate = eliminatedLandmarks();
  auto ordering = std::make_shared<ceres::ParameterBlockOrdering>();
  for (double* b : layout.blocks)
    if (problem.HasParameterBlock(layout.at(b))) ordering->AddElementToGroup(layout.at(b), eliminate.count(b) ? 0 : 1);
  so.linear_solver_ordering = ordering;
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
  copyBack(layout);
  return summary.final_cost;
}

std::map<int, int> Estimator::observationCounts() const {
  std::map<int, int> count;
  for (const auto& f : window_)
    for (const auto& [id, xy] : f->obs) ++count[id];
  return count;
}

void Estimator::chooseSolveLandmarks(const std::map<int, int>& count) {
  // Visual factors: triangulated landmarks seen at least twice, or held by
  // the prior (which already constrains them).
  std::set<int>& used = solve_landmark_ids_;
  used.clear();
  for (const auto& f : window_)
    for (const auto& [id, xy] : f->obs) {
      auto it = landmarks_.find(id);
      if (it == landmarks_.end() || !it->second.triangulated) continue;
      if (count.at(id) < 2 && !inPrior(it->second)) continue;
      used.insert(id);
    }
  solve_landmarks_ = static_cast<int>(used.size());
  const Frame& newest = *window_.back();
  const bool few = solve_landmarks_ < opt_.min_solve_landmarks &&
                   static_cast<int>(newest.obs.size()) >= 3 * opt_.min_solve_landmarks;
  if (!few) few_landmarks_since_ = std::numeric_limits<double>::infinity();
  else if (!std::isfinite(few_landmarks_since_)) few_landmarks_since_ = newest.stamp;
}

void Estimator::layOutSolveStates(SolveLayout* layout) {
  for (auto& f : window_) {
    layout->place(f->x, kFrameSize);
    layout->place(f->b, kBiasSize);
  }
  layout->place(extrinsic_, 7);
  for (auto& [id, l] : landmarks_)
    if (inPrior(l)) layout->place(l.p_w_f, 3);
  if (prior_)
    for (size_t i = 0; i < prior_->keptBlocks().size(); ++i) layout->place(prior_->keptBlocks()[i], prior_->keptSizes()[i]);
  for (int id : solve_landmark_ids_) layout->place(landmarks_.at(id).p_w_f, 3);
  layout->buffer.resize(layout->total);
  const std::vector<double*>& blocks = layout->blocks;
  for (size_t i = 0; i < blocks.size(); ++i)
    std::copy(blocks[i], blocks[i] + layout->sizes[i], layout->buffer.data() + layout->offset.at(blocks[i]));
  for (auto& f : window_) {
    f->solve_x = layout->at(f->x);
    f->solve_b = layout->at(f->b);
  }
}

void Estimator::addParameterBlocks(ceres::Problem* problem, SolveLayout* layout) {
  for (auto& f : window_) {
    problem->AddParameterBlock(f->solve_x, kFrameSize, opt_.estimate_td ? frame_manifold_.get() : frame_manifold_fixed_td_.get());
    problem->AddParameterBlock(f->solve_b, kBiasSize);
  }
  double* ext = layout->at(extrinsic_);
  problem->AddParameterBlock(ext, 7, pose_manifold_.get());
  if (opt_.estimate_extrinsic == 0) problem->SetParameterBlockConstant(ext);
}

void Estimator::addPriorAndMotionResiduals(ceres::Problem* problem, SolveLayout* layout) {
  if (prior_) {
    std::vector<double*> kept;
    for (double* b : prior_->keptBlocks()) kept.push_back(layout->at(b));
    problem->AddResidualBlock(new MarginalizationFactor(prior_), nullptr, kept);
  }
  for (size_t k = 1; k < window_.size(); ++k) {
    Frame* a = window_[k - 1].get();
    Frame* b = window_[k].get();
    if (b->pre_from_previous && b->pre_from_previous->dt() < 10.0) {
      const NavState xa = stateOf(*a);
      if (b->pre_from_previous->needsRepropagation(xa.ba, xa.bg)) b->pre_from_previous->repropagate(xa.ba, xa.bg);
      problem->AddResidualBlock(new ImuFactor(b->pre_from_previous, g_w_), nullptr, a->solve_x, a->solve_b, b->solve_x, b->solve_b);
    }
    if (opt_.estimate_td)
      problem->AddResidualBlock(new TimeOffsetFactor(b->stamp - a->stamp, sigmaO()), nullptr, a->solve_x, b->solve_x);
  }
  for (auto& f : window_)
    if (f->still) problem->AddResidualBlock(new ZeroVelocityPrior(opt_.zero_velocity_sigma), nullptr, f->solve_x);
}

void Estimator::addReprojectionResiduals(ceres::Problem* problem, double* ext, const std::map<int, double*>& landmark_at) {
  const double w = opt_.focal / opt_.reprojection_sigma_px;
  for (const auto& f : window_)
    for (const auto& [id, xy] : f->obs) {
      auto it = landmark_at.find(id);
      if (it != landmark_at.end())
        problem->AddResidualBlock(new ReprojectionFactor(xy, f->propagation, w), loss_.get(), f->solve_x, ext, it->second);
    }
}

std::set<const double*> Estimator::eliminatedLandmarks() const {
  std::set<const double*> eliminate;
  for (int id : solve_landmark_ids_) {
    const Landmark& l = landmarks_.at(id);
    if (!inPrior(l)) eliminate.insert(l.p_w_f);
  }
  return eliminate;
}

void Estimator::copyBack(const SolveLayout& layout) {
  for (size_t i = 0; i < layout.blocks.size(); ++i) {
    const double* src = layout.buffer.data() + layout.offset.at(layout.blocks[i]);
    std::copy(src, src + layout.sizes[i], layout.blocks[i]);
  }
  for (auto& f : window_) {
    f->solve_x = f->x;
    f->solve_b = f->b;
  }
  updatePropagation();
}

// --- the onset search over offsets

double Estimator::solveOverOffsets(EstimatorOutput* out) {
  const WindowSnapshot start = takeSnapshot();
  WindowSnapshot best, own;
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
    if (i > 0 && !cachesSpan(start.x, shift)) continue;
    restoreSnapshot(start);
    if (i > 0) shiftOffsets(shift, start);
    const double cost = solve(&o);
    worst_cost = std::max(worst_cost, cost);
    if (i == 0) {
      own_cost = cost;
      own = takeSnapshot();
      own_out = o;
    }
    if (cost < best_cost) {
      best_cost = cost;
      best = takeSnapshot();
      if (out) *out = o;
    }
  }
  // Another offset replaces the window's own only on decisive evidence: a
  // lower cost by a few hundredths moves td for nothing.
  if (best_cost > own_cost - opt_.onset_td_decisive_cost) {
    best = own;
    if (out) *out = own_out;
  }
  restoreSnapshot(best);
  rebuildOutgrownCaches();
  return worst_cost - best_cost;
}

Estimator::WindowSnapshot Estimator::takeSnapshot() {
  WindowSnapshot s;
  for (const auto& f : window_) {
    s.x.emplace_back();
    std::copy(f->x, f->x + kFrameSize, s.x.back().begin());
    s.b.emplace_back();
    std::copy(f->b, f->b + kBiasSize, s.b.back().begin());
  }
  for (auto& [id, l] : landmarks_) s.landmarks.emplace_back(&l, l);
  std::copy(extrinsic_, extrinsic_ + 7, s.extrinsic.begin());
  return s;
}

void Estimator::restoreSnapshot(const WindowSnapshot& s) {
  for (size_t k = 0; k < window_.size(); ++k) {
    std::copy(s.x[k].begin(), s.x[k].end(), window_[k]->x);
    std::copy(s.b[k].begin(), s.b[k].end(), window_[k]->b);
  }
  for (const auto& [l, v] : s.landmarks) *l = v;
  std::copy(s.extrinsic.begin(), s.extrinsic.end(), extrinsic_);
}

void Estimator::shiftOffsets(double shift, const WindowSnapshot& start) {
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

}  // namespace td_vio
