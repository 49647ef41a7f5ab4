// td_vio's Estimator: frames leaving the window. Frames beyond the recent zone
// become keyframes or are dropped (their IMU merged into the next frame's);
// keyframes beyond num_keyframes are marginalised into the prior, and
// landmarks the window no longer sees leave it.
#include "td_vio/estimator/estimator.h"

#include "estimator_internal.h"

#include "td_vio/estimator/imu_factor.h"
#include "td_vio/estimator/parameter_blocks.h"
#include "td_vio/estimator/prior_factors.h"
#include "td_vio/estimator/time_offset_factor.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <deque>
#include <map>
#include <set>
#include <utility>
#include <vector>

namespace td_vio {

using estimator_internal::nowMs;
using Eigen::Vector3d;

void Estimator::slideWindow(double* marg_ms) {
  const double t0 = nowMs();
  // Frames beyond the recent zone become keyframes or leave.
  for (;;) {
    size_t promoted = 0;
    while (promoted < window_.size() && window_[promoted]->in_keyframe_zone) ++promoted;
    const size_t recent = window_.size() - promoted;
    if (recent <= static_cast<size_t>(opt_.num_recent)) break;
    Frame* f = window_[promoted].get();
    if (f->keyframe) {
      f->in_keyframe_zone = true;
    } else {
      dropFrame(promoted);
    }
  }
  for (;;) {
    size_t keyframes = 0;
    while (keyframes < window_.size() && window_[keyframes]->in_keyframe_zone) ++keyframes;
    if (keyframes <= static_cast<size_t>(opt_.num_keyframes)) break;
    updatePropagation();
    marginalizeOldest();
  }
  if (marg_ms) *marg_ms = nowMs() - t0;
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
  addOldestFrameFactors(m.get());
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
  // eliminate them: each adds 3 to the reduced system). For the others, with
  // marginalize_landmark_copies, a copy of the landmark is marginalised with
  // the keyframes' views of it, and the window keeps the landmark with its
  // views (counted again there, as in VINS-Mono). A landmark leaves the prior
  // when the window no longer sees it.
  std::set<int> ended;
  if (opt_.marginalize_ended_tracks && window_.size() > 1) ended = addEndedTracks(m.get());
  std::set<int> taken = ended;
  if (opt_.prior_landmarks > 0 && window_.size() > 1) {
    const std::set<int> held = addPriorLandmarkObservations(m.get(), ended);
    taken.insert(held.begin(), held.end());
  }
  std::deque<std::array<double, 3>> copies;  // alive until m is marginalised
  if (opt_.marginalize_landmark_copies && window_.size() > 1) addLandmarkCopies(m.get(), taken, &copies);
  replacePrior(m);
  window_.pop_front();
  if (!window_.empty()) {
    window_.front()->pre_from_previous.reset();
  }
  for (auto& f : window_)
    for (int id : ended) f->obs.erase(id);
  pruneLandmarks();
}

void Estimator::addOldestFrameFactors(Marginalization* m) {
  Frame* f0 = window_[0].get();
  if (window_.size() > 1) {
    Frame* f1 = window_[1].get();
    if (f1->pre_from_previous && f1->pre_from_previous->dt() < 10.0)
      m->addFactor(std::make_unique<ImuFactor>(f1->pre_from_previous, g_w_), nullptr, {f0->x, f0->b, f1->x, f1->b},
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
}

std::set<int> Estimator::addEndedTracks(Marginalization* m) {
  Frame* f0 = window_[0].get();
  std::set<int> ended;
  const Frame& newest = *window_.back();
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
    addViewsEliminated(m, id, seen_by, it->second.p_w_f);
    ended.insert(id);
  }
  return ended;
}

void Estimator::addLandmarkCopies(Marginalization* m, const std::set<int>& skip,
                                  std::deque<std::array<double, 3>>* copies) {
  Frame* f0 = window_[0].get();
  if (f0->stamp < started_at_ + opt_.landmark_copy_delay) return;
  const double min_parallax = opt_.landmark_copy_min_parallax * M_PI / 180.0;
  for (const auto& [id, xy] : f0->obs) {
    if (skip.count(id)) continue;
    auto it = landmarks_.find(id);
    if (it == landmarks_.end() || !it->second.triangulated || inPrior(it->second)) continue;
    Landmark& l = it->second;
    // The leaving keyframe's view, and the keyframes' views the prior has not
    // taken yet: a later marginalisation of the same track adds only those.
    std::vector<Frame*> seen_by;
    for (auto& f : window_)
      if (f->keyframe && f->obs.count(id) && (f.get() == f0 || f->stamp > l.in_prior_until))
        seen_by.push_back(f.get());
    if (seen_by.size() < 2) continue;
    // The angle the body's positions subtend at the landmark: a track seen
    // while the body only turns (a pan in place, where the lever arm alone
    // moves the camera) gives a depth too poor to linearise at.
    const Vector3d p_w_f(l.p_w_f);
    const Vector3d ray0 = (p_w_f - posePosition(f0->x)).normalized();
    double parallax = 0.0;
    for (const Frame* f : seen_by)
      parallax = std::max(parallax, std::acos(std::min(1.0, ray0.dot((p_w_f - posePosition(f->x)).normalized()))));
    if (parallax < min_parallax) continue;
    l.in_prior_until = seen_by.back()->stamp;
    copies->push_back({l.p_w_f[0], l.p_w_f[1], l.p_w_f[2]});
    addViewsEliminated(m, id, seen_by, copies->back().data());
  }
}

void Estimator::addViewsEliminated(Marginalization* m, int id, const std::vector<Frame*>& seen_by, double* p_w_f) {
  Frame* f0 = window_[0].get();
  const double w = opt_.focal / opt_.reprojection_sigma_px;
  for (Frame* f : seen_by)
    m->addFactor(std::make_unique<ReprojectionFactor>(f->obs.at(id), f->propagation, w), loss_.get(),
                 {f->x, extrinsic_, p_w_f}, {f0->x, p_w_f});
}

std::set<int> Estimator::addPriorLandmarkObservations(Marginalization* m, const std::set<int>& ended) {
  Frame* f0 = window_[0].get();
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
  const double w = opt_.focal / opt_.reprojection_sigma_px;
  for (int id : held_in_prior)
    m->addFactor(std::make_unique<ReprojectionFactor>(f0->obs.at(id), f0->propagation, w), loss_.get(),
                 {f0->x, extrinsic_, landmarks_.at(id).p_w_f}, {f0->x});
  return std::set<int>(held_in_prior.begin(), held_in_prior.end());
}

void Estimator::dropFrame(size_t index) {
  Frame* f = window_[index].get();
  // If the prior still holds the frame's states, eliminate them from it alone.
  if (prior_ && (prior_->involves(f->x) || prior_->involves(f->b))) {
    auto m = std::make_shared<Marginalization>();
    std::set<double*> drop = {f->x, f->b};
    m->addFactor(std::make_unique<MarginalizationFactor>(prior_), nullptr, prior_->keptBlocks(), drop);
    replacePrior(m);
  }
  // Its IMU joins the next frame's preintegration.
  if (index + 1 < window_.size()) {
    Frame* next = window_[index + 1].get();
    if (f->pre_from_previous && next->pre_from_previous && index > 0) {
      // The readings the two preintegrations kept, the shared one once.
      std::vector<ImuSample> merged = f->pre_from_previous->samples();
      const std::vector<ImuSample>& after = next->pre_from_previous->samples();
      merged.insert(merged.end(), after.begin() + 1, after.end());
      const NavState prev = stateOf(*window_[index - 1]);
      next->pre_from_previous = std::make_shared<Preintegration>(merged, prev.ba, prev.bg, opt_.noise);
    } else {
      next->pre_from_previous.reset();
    }
  }
  window_.erase(window_.begin() + index);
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

bool Estimator::inPrior(const Landmark& l) const { return prior_ && prior_->involves(l.p_w_f); }

void Estimator::marginalizeFromPrior(const std::set<double*>& blocks) {
  if (!prior_ || blocks.empty()) return;
  std::set<double*> drop;
  for (double* b : blocks)
    if (prior_->involves(b)) drop.insert(b);
  if (drop.empty()) return;
  auto m = std::make_shared<Marginalization>();
  m->addFactor(std::make_unique<MarginalizationFactor>(prior_), nullptr, prior_->keptBlocks(), drop);
  replacePrior(m);
}

void Estimator::replacePrior(const std::shared_ptr<Marginalization>& m) {
  if (m->marginalize()) prior_ = m;
  else prior_.reset();
}

}  // namespace td_vio
