#pragma once
// What the IMU stream does that the estimator cannot take silently, shared by
// the offline pipeline and the estimator nodelet: a gap (bridged or not: the
// frames after it decide, and the message says which) and a jump back in time
// (a looped bag, a restarted driver), which restarts everything as an image
// stream jump does. ROS-free.

#include "td_vio/imu/imu_buffer.h"

#include <cstdio>
#include <string>

namespace td_vio {

class ImuStreamMonitor {
 public:
  // Readings this much older than the newest one are a new stream, not a
  // reordering (VINS-Mono's threshold for its image restart).
  static constexpr double kJumpBack = 1.0;  // [s]
  // A reading at t that arrives after one at newest_before: the start of a
  // new stream (not a reordering)? Also for feeders without a push result.
  static bool isJumpBack(double t, double newest_before) { return t < newest_before - kJumpBack; }

  // Call with the result of pushing s and the newest stamp before the push
  // (NaN when there was none). True: the stream jumped back; the owner
  // restarts (fresh IMU buffer) and pushes s again. *message says what
  // happened whenever it is worth a log line.
  bool onImu(const ImuSample& s, ImuPushResult r, double newest_before, bool initialized, std::string* message) {
    message->clear();
    if (r == ImuPushResult::kRejectedOutOfOrder && isJumpBack(s.t, newest_before)) {
      *message = format("IMU time jumped back by %.3f s (%.3f -> %.3f): a new stream", newest_before - s.t,
                        newest_before, s.t);
      gap_pending_ = false;
      return true;
    }
    if (r == ImuPushResult::kAcceptedAfterGap) {
      gap_from_ = newest_before;
      gap_to_ = s.t;
      gap_pending_ = true;
      gap_while_initialized_ = initialized;
      if (!initialized) {
        *message = format("IMU gap of %.3f s (%.3f -> %.3f) before initialisation: frames across it cannot "
                          "initialise",
                          gap_to_ - gap_from_, gap_from_, gap_to_);
        gap_pending_ = false;
      }
    }
    return false;
  }

  // Call after the estimator processed the frame at `stamp`. Once a frame
  // after a gap has been estimated, *message says whether the gap was
  // bridged or made the estimator reset (and why); true then.
  bool onFrame(double stamp, bool initialized, const std::string& failure, std::string* message) {
    message->clear();
    if (!gap_pending_ || !gap_while_initialized_) return false;
    if (initialized && stamp < gap_to_) return false;
    gap_pending_ = false;
    if (initialized)
      *message = format("IMU gap of %.3f s (%.3f -> %.3f) bridged: the estimate continued across it",
                        gap_to_ - gap_from_, gap_from_, gap_to_);
    else
      *message = format("IMU gap of %.3f s (%.3f -> %.3f) not bridged: the estimator reset (%s)",
                        gap_to_ - gap_from_, gap_from_, gap_to_, failure.c_str());
    return true;
  }

 private:
  template <typename... Args>
  static std::string format(const char* fmt, Args... args) {
    char buf[256];
    std::snprintf(buf, sizeof(buf), fmt, args...);
    return buf;
  }

  bool gap_pending_ = false;
  bool gap_while_initialized_ = false;
  double gap_from_ = 0.0, gap_to_ = 0.0;
};

}  // namespace td_vio
