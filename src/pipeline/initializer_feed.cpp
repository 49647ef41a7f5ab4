#include "td_vio/pipeline/initializer_feed.h"

#include <cmath>

namespace td_vio {

ImuPushResult InitializerFeed::addImu(const ImuSample& s, bool* new_stream, std::string* message) {
  const double newest = init_.imu().empty() ? NAN : init_.imu().back().t;
  ImuPushResult r = init_.addImu(s);
  // Gaps are the estimator's to report (it sees the same stream); here only
  // a jump back matters.
  *new_stream = imu_monitor_.onImu(s, r, newest, false, message);
  if (*new_stream) {
    reset();
    r = init_.addImu(s);
  } else {
    message->clear();
  }
  return r;
}

bool InitializerFeed::poll(InitialState* out, InitializerReport* report, InitializerDiagnostics* diag) {
  report->notices.clear();
  // Frames before the first IMU reading cannot be propagated from.
  while (!waiting_.empty() && !init_.imu().empty() && waiting_.front().stamp < init_.imu().front().t) {
    if (frames_without_imu_++ == 0) report->notices.push_back("frames before the first IMU reading are dropped");
    waiting_.pop_front();
  }
  // The initialiser's own options: it widens the offset search for large offsets.
  bool attempted = false;
  while (!waiting_.empty() && !init_.imu().empty() &&
         init_.imu().back().t >= waiting_.front().stamp + init_.options().imuSpanToJoin()) {
    init_.addFrame(waiting_.front());
    waiting_.pop_front();
    attempted = true;
    if (init_.tryInitialize(out, &report->why_not, diag)) {
      init_.reset();  // the frames still waiting stay for a next window
      return true;
    }
    for (std::string& n : init_.takeNotices()) report->notices.push_back(std::move(n));
  }
  while (waiting_.size() > kMaxWaitingFrames) waiting_.pop_front();
  if (!attempted) {  // nothing new to try: the last attempt's reason stands
    const InitializerOptions& o = init_.options();
    if (!init_.windowFull())
      report->why_not =
          "collecting frames (" + std::to_string(init_.windowSize()) + "/" + std::to_string(o.window_size) + ")";
    else
      report->why_not = init_.lastRefusal().empty() ? "waiting for IMU past the newest frame" : init_.lastRefusal();
  }
  return false;
}

void InitializerFeed::reset() {
  init_.reset();
  waiting_.clear();
}

}  // namespace td_vio
