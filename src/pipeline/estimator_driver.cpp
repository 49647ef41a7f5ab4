#include "td_vio/pipeline/estimator_driver.h"

#include <cmath>
#include <cstdio>
#include <utility>

namespace td_vio {

namespace {

std::string startedText(const InitialState& init, size_t window_size) {
  char buf[160];
  std::snprintf(buf, sizeof(buf), "estimating from %.3f: td %+.1f ms, %zu frames in the window", init.stamps.back(),
                1e3 * init.td, window_size);
  return buf;
}

}  // namespace

EstimatorDriver::EstimatorDriver(const EstimatorOptions& options)
    : estimator_(std::make_unique<Estimator>(options)) {}

void EstimatorDriver::notice(const std::string& text) {
  stats_.messages.push_back(text);
  emit(DriverEvent::Kind::kNotice, text);
}

ImuPushResult EstimatorDriver::addImu(const ImuSample& s) {
  const double newest = estimator_->imu().empty() ? NAN : estimator_->imu().back().t;
  ImuPushResult r = estimator_->addImu(s);
  std::string message;
  const bool jumped = imu_monitor_.onImu(s, r, newest, estimator_->initialized(), &message);
  if (jumped) {
    // Said once, by the restart's event; listed among the messages as well.
    stats_.messages.push_back(message);
    restart(message, true);
    r = estimator_->addImu(s);
  } else if (!message.empty()) {
    notice(message);
  }
  return r;
}

void EstimatorDriver::addFrame(const TrackedFrame& frame) {
  ++stats_.frames_in;
  queue_.push_back(frame);
  recent_.push_back(frame);
  while (recent_.size() > kRecentFrames) recent_.pop_front();
}

void EstimatorDriver::offerInitialState(const InitialState& state) {
  if (estimator_->initialized()) return;
  offered_ = state;
}

void EstimatorDriver::restart(const std::string& why, bool fresh_imu) {
  if (estimator_->initialized()) {
    ++stats_.resets;
    stats_.reset_reasons.push_back(why);
  }
  if (fresh_imu)
    estimator_ = std::make_unique<Estimator>(estimator_->options());
  else
    estimator_->reset(why);
  init_frames_.clear();
  queue_.clear();
  recent_.clear();
  offered_.reset();
  emit(DriverEvent::Kind::kRestart, why);
  if (!init_) emit(DriverEvent::Kind::kRequestInitialState, "");
}

std::vector<EstimatorOutput> EstimatorDriver::poll() {
  std::vector<EstimatorOutput> outputs;
  poll([&outputs](const EstimatorOutput& out) { outputs.push_back(out); });
  return outputs;
}

void EstimatorDriver::poll(const OutputSink& sink) {
  if (!init_ && offered_ && !estimator_->initialized()) startFromOffer();
  while (!queue_.empty()) {
    if (estimator_->initialized()) {
      if (!estimateFront(sink)) break;
    } else if (init_) {
      if (!feedInitializer()) break;
    } else {
      // The frames wait in recent_ for an initial state from elsewhere.
      queue_.clear();
    }
  }
}

std::vector<DriverEvent> EstimatorDriver::takeEvents() {
  std::vector<DriverEvent> events;
  events.swap(events_);
  return events;
}

const TrackedFrame* EstimatorDriver::recentFrame(double stamp) const {
  for (const TrackedFrame& f : recent_)
    if (f.stamp == stamp) return &f;
  return nullptr;
}

bool EstimatorDriver::feedInitializer() {
  const ImuBuffer& imu = estimator_->imu();
  if (imu.empty()) {
    // Images before any IMU: kept for a while (the IMU driver may start
    // later), not without bound.
    if (queue_.size() > kRecentFrames) {
      ++stats_.frames_without_imu;
      queue_.pop_front();
    }
    return false;
  }
  if (queue_.front().stamp < imu.front().t) {
    if (stats_.frames_without_imu++ == 0) notice("frames before the first IMU reading are dropped");
    queue_.pop_front();
    return true;
  }
  // The initialiser needs IMU past the frame as well.
  if (imu.back().t < queue_.front().stamp + kImuPastFrameForInitializer) return false;
  init_frames_.push_back(queue_.front());
  queue_.pop_front();
  if (init_frames_.size() > kInitializerFrames) init_frames_.erase(init_frames_.begin());
  InitialState init;
  InitializerReport report;
  const bool ready = init_(init_frames_, imu, &init, &report);
  for (const std::string& n : report.notices) notice(n);
  if (!ready) {
    last_init_why_ = report.why_not;
    return true;
  }
  estimator_->initialize(init, init_frames_);
  if (estimator_->initialized()) {
    init_frames_.clear();
    last_init_why_.clear();
    emit(DriverEvent::Kind::kStarted, startedText(init, estimator_->windowSize()));
  } else {
    last_init_why_ = "estimator refused the initial state: " + estimator_->failureReason();
    emit(DriverEvent::Kind::kInitialStateRefused, estimator_->failureReason());
  }
  return true;
}

void EstimatorDriver::startFromOffer() {
  if (recent_.empty()) return;
  if (offered_->stamps.empty()) {
    offered_.reset();
    emit(DriverEvent::Kind::kInitialStateRefused, "it holds no frame");
    emit(DriverEvent::Kind::kRequestInitialState, "");
    return;
  }
  const double last_stamp = offered_->stamps.back();
  if (recent_.back().stamp < last_stamp) return;  // its frames are still coming
  const InitialState init = std::move(*offered_);
  offered_.reset();
  estimator_->initialize(init, std::vector<TrackedFrame>(recent_.begin(), recent_.end()));
  if (!estimator_->initialized()) {
    emit(DriverEvent::Kind::kInitialStateRefused, estimator_->failureReason());
    emit(DriverEvent::Kind::kRequestInitialState, "");
    return;
  }
  emit(DriverEvent::Kind::kStarted, startedText(init, estimator_->windowSize()));
  queue_.clear();
  for (const TrackedFrame& f : recent_)
    if (f.stamp > last_stamp) queue_.push_back(f);
}

bool EstimatorDriver::estimateFront(const OutputSink& sink) {
  EstimatorOutput out;
  const FrameOutcome outcome = estimator_->processFrame(queue_.front(), &out);
  if (outcome == FrameOutcome::kWaitingForImu || outcome == FrameOutcome::kNotInitialized) return false;
  const double stamp = queue_.front().stamp;
  queue_.pop_front();
  std::string message;
  if (imu_monitor_.onFrame(stamp, estimator_->initialized(), estimator_->failureReason(), &message)) notice(message);
  switch (outcome) {
    case FrameOutcome::kFailedAndReset:
      // The estimator reset itself; the frames after this one start anew.
      ++stats_.resets;
      stats_.reset_reasons.push_back(estimator_->failureReason());
      emit(DriverEvent::Kind::kRestart, "estimator failure: " + estimator_->failureReason());
      if (!init_) emit(DriverEvent::Kind::kRequestInitialState, "");
      break;
    case FrameOutcome::kNotNewer:
      ++stats_.frames_not_newer;
      break;
    default:
      ++stats_.frames_estimated;
      sink(out);
  }
  return true;
}

}  // namespace td_vio
