#pragma once
// How frames and IMU reach the initialiser, for td_vio_run's initialiser and
// the initialiser nodelet alike: readings go straight in (a jump back in time
// starts a new stream); a frame joins the window once the IMU reaches past
// it by the offset search's span (InitializerOptions::imuSpanToJoin), so
// that the attempt that follows it has every reading it can ask for.
// Attempting on the newest frame instead would wait forever while frames
// keep arriving faster than that span. ROS-free.

#include "td_vio/initialization/initializer.h"
#include "td_vio/pipeline/estimator_driver.h"
#include "td_vio/pipeline/imu_stream_monitor.h"

#include <deque>
#include <string>

namespace td_vio {

class InitializerFeed {
 public:
  // Frames the IMU never reaches past (it stopped) are not kept without bound.
  static constexpr size_t kMaxWaitingFrames = 200;

  explicit InitializerFeed(const InitializerOptions& options) : init_(options) {}

  // A reading far older than the newest starts a new stream: everything
  // before it is forgotten (*new_stream true, *message says so).
  ImuPushResult addImu(const ImuSample& s, bool* new_stream, std::string* message);
  void addFrame(const TrackedFrame& frame) { waiting_.push_back(frame); }

  // Lets every frame the IMU now reaches past join the window, each
  // followed by an attempt (a start from rest needs no full window). True
  // with *out on success, after which the window starts anew; else
  // *report says why not (notices: worth a message of their own). diag:
  // what the successful attempt found.
  bool poll(InitialState* out, InitializerReport* report, InitializerDiagnostics* diag = nullptr);

  // Forgets everything: frames, IMU and the window.
  void reset();
  const Initializer& initializer() const { return init_; }

 private:
  Initializer init_;
  std::deque<TrackedFrame> waiting_;  // frames the IMU does not yet reach past
  int frames_without_imu_ = 0;
  ImuStreamMonitor imu_monitor_;
};

}  // namespace td_vio
