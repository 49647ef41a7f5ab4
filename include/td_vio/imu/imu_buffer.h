#pragma once
// Time-ordered IMU readings with the checks every input path needs: order,
// duplicates, non-finite values and gaps are reported, never stored silently.

#include "td_vio/imu/imu_types.h"

#include <deque>
#include <string>
#include <vector>

namespace td_vio {

enum class ImuPushResult {
  kAccepted,
  kAcceptedAfterGap,    // stored, but the time since the previous reading exceeds max_gap
  kRejectedOutOfOrder,  // older than the newest stored reading
  kRejectedDuplicate,   // same stamp as the newest stored reading
  kRejectedNonFinite,   // NaN or inf in the stamp or a value
};
const char* toString(ImuPushResult result);
inline bool accepted(ImuPushResult r) {
  return r == ImuPushResult::kAccepted || r == ImuPushResult::kAcceptedAfterGap;
}

class ImuBuffer {
 public:
  explicit ImuBuffer(double max_gap = 0.1) : max_gap_(max_gap) {}

  ImuPushResult push(const ImuSample& s);

  bool empty() const { return samples_.empty(); }
  size_t size() const { return samples_.size(); }
  const ImuSample& front() const { return samples_.front(); }
  const ImuSample& back() const { return samples_.back(); }
  const std::deque<ImuSample>& samples() const { return samples_; }

  // Reading at t, interpolated between its neighbours; std::out_of_range if
  // t is outside the stored span.
  ImuSample interpolate(double t) const;

  // Readings for integrating from t0 to t1 (t0 <= t1): interpolated readings
  // at both ends and the stored ones strictly between.
  std::vector<ImuSample> between(double t0, double t1) const;

  // Stored readings covering [t - half_span, t + half_span], including the
  // first one outside each end (for interpolation); std::out_of_range if the
  // buffer does not reach both ends.
  std::vector<ImuSample> around(double t, double half_span) const;

  // Drops readings before t, keeping the last one at or before t.
  void dropBefore(double t);

 private:
  double max_gap_;
  std::deque<ImuSample> samples_;
};

}  // namespace td_vio
