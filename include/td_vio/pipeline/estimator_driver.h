#pragma once
// IMU and tracked frames in, estimates out, with everything between them:
// the frame queue, the wait for an initial state, restarts (a failure, an
// image stream jump, an IMU stream jump back) and the caps on what is kept.
// The one driver behind td_vio_run (Pipeline) and the estimator nodelet,
// which only convert and publish. ROS-free.
//
// The initial state comes either from an initialiser the driver asks itself
// (setInitializer: offline, in time order) or from one that runs elsewhere
// (offerInitialState: the initialiser nodelet), which the driver asks for a
// new state through a kRequestInitialState event.

#include "td_vio/estimator/estimator.h"
#include "td_vio/pipeline/imu_stream_monitor.h"

#include <cmath>
#include <deque>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

namespace td_vio {

// Why an initialiser has not started yet, and what it changed that is worth
// a message of its own (e.g. a widened offset search), each notice once.
struct InitializerReport {
  std::string why_not;
  std::vector<std::string> notices;
};

// Builds an initial state from buffered frames and IMU; false (with the
// report filled) when it cannot yet.
using InitializerFn = std::function<bool(const std::vector<TrackedFrame>& frames, const ImuBuffer& imu,
                                         InitialState* out, InitializerReport* report)>;

struct PipelineStats {
  int frames_in = 0;
  int frames_estimated = 0;
  int resets = 0;  // times the estimate started over (failure or stream jump)
  std::vector<std::string> reset_reasons;
  int frames_without_imu = 0;  // dropped: older than the first IMU reading
  int frames_not_newer = 0;    // dropped by the estimator: not after its newest frame (a repeated stamp)
  // What happened to the input that a user should hear about (gaps and
  // their outcome, time jumps, dropped frames), in order.
  std::vector<std::string> messages;
};

// What the driver did that its owner reports or acts on, in order.
struct DriverEvent {
  enum class Kind {
    kNotice,                // about the input (a gap, dropped frames): text
    kRestart,               // the estimate starts over: text says why
    kStarted,               // estimating from an initial state: text describes it
    kInitialStateRefused,   // the estimator could not start from it: text says why
    kRequestInitialState,   // (external initialiser) a new initial state is needed
  };
  Kind kind;
  std::string text;
};

class EstimatorDriver {
 public:
  // Frames received lately, kept for an initial state from elsewhere (more
  // than an initialiser's window) and for a keyframe's pixels; also the most
  // frames queued before any IMU arrived.
  static constexpr size_t kRecentFrames = 100;
  // The newest frames the own initialiser is given.
  static constexpr size_t kInitializerFrames = 60;
  // A frame goes to the own initialiser once the IMU reaches this far past it.
  static constexpr double kImuPastFrameForInitializer = 0.3;  // [s]

  explicit EstimatorDriver(const EstimatorOptions& options);

  // An initialiser asked in poll() as frames arrive; without one, initial
  // states come through offerInitialState().
  void setInitializer(InitializerFn init) { init_ = std::move(init); }
  const InitializerFn& initializer() const { return init_; }
  // Replaces the estimator's options (before any data).
  void setEstimatorOptions(const EstimatorOptions& o) { estimator_ = std::make_unique<Estimator>(o); }

  // A reading far older than the newest (the stream jumped back) restarts
  // everything with a fresh IMU buffer and starts the new stream with it.
  ImuPushResult addImu(const ImuSample& s);
  void addFrame(const TrackedFrame& frame);
  // Starts over, keeping the IMU (e.g. the image stream jumped).
  void restart(const std::string& why) { restart(why, false); }
  // A message about the input for the owner to pass on: into
  // stats().messages and a kNotice event.
  void notice(const std::string& text);
  // An initial state from an initialiser elsewhere, used once its frames are here.
  void offerInitialState(const InitialState& state);

  // Estimates every queued frame the IMU covers; outputs in time order.
  std::vector<EstimatorOutput> poll();
  // The same, each output handed over as soon as it is estimated (the
  // window and the landmarks are still those of its frame then).
  using OutputSink = std::function<void(const EstimatorOutput&)>;
  void poll(const OutputSink& sink);
  // Events since the last call.
  std::vector<DriverEvent> takeEvents();

  Estimator& estimator() { return *estimator_; }
  const Estimator& estimator() const { return *estimator_; }
  const PipelineStats& stats() const { return stats_; }
  // While not initialised: why the initialiser has not started yet.
  const std::string& initializerReason() const { return last_init_why_; }
  // Frames waiting for IMU or for the initialiser to take them.
  size_t framesQueued() const { return queue_.size(); }
  // A frame received lately (the pixels of a keyframe), or null.
  const TrackedFrame* recentFrame(double stamp) const;
  double oldestRecentStamp() const { return recent_.empty() ? NAN : recent_.front().stamp; }

 private:
  void emit(DriverEvent::Kind kind, const std::string& text) { events_.push_back({kind, text}); }
  void restart(const std::string& why, bool fresh_imu);
  // Own initialiser: the front frame joins it once the IMU reaches past it;
  // false when the loop waits for more IMU.
  bool feedInitializer();
  // External initialiser: starts from the offered state once its frames are here.
  void startFromOffer();
  // The estimator on the front frame; false when it waits for IMU.
  bool estimateFront(const OutputSink& sink);

  std::unique_ptr<Estimator> estimator_;
  InitializerFn init_;
  std::deque<TrackedFrame> queue_;          // waiting for IMU (or the initialiser)
  std::deque<TrackedFrame> recent_;         // received lately
  std::vector<TrackedFrame> init_frames_;   // collected for the own initialiser
  std::optional<InitialState> offered_;     // from an initialiser elsewhere
  PipelineStats stats_;
  std::string last_init_why_;
  std::vector<DriverEvent> events_;
  ImuStreamMonitor imu_monitor_;
};

}  // namespace td_vio
