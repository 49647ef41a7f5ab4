#include "td_vio/imu/imu_buffer.h"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <stdexcept>

namespace td_vio {

namespace {

bool finite(const ImuSample& s) {
  return std::isfinite(s.t) && s.acc.allFinite() && s.gyr.allFinite();
}

struct ByTime {
  bool operator()(double t, const ImuSample& s) const { return t < s.t; }
  bool operator()(const ImuSample& s, double t) const { return s.t < t; }
};

std::string spanError(const char* what, double t0, double t1, const std::deque<ImuSample>& s) {
  std::ostringstream msg;
  msg.precision(17);
  msg << "ImuBuffer::" << what << ": requested [" << t0 << ", " << t1 << "] but IMU covers ";
  if (s.empty())
    msg << "nothing";
  else
    msg << "[" << s.front().t << ", " << s.back().t << "]";
  return msg.str();
}

}  // namespace

const char* toString(ImuPushResult result) {
  switch (result) {
    case ImuPushResult::kAccepted: return "accepted";
    case ImuPushResult::kAcceptedAfterGap: return "accepted after a gap";
    case ImuPushResult::kRejectedOutOfOrder: return "rejected: out of order";
    case ImuPushResult::kRejectedDuplicate: return "rejected: duplicate stamp";
    case ImuPushResult::kRejectedNonFinite: return "rejected: NaN or inf";
  }
  return "unknown";
}

ImuPushResult ImuBuffer::push(const ImuSample& s) {
  if (!finite(s)) return ImuPushResult::kRejectedNonFinite;
  if (!samples_.empty()) {
    const double last = samples_.back().t;
    if (s.t == last) return ImuPushResult::kRejectedDuplicate;
    if (s.t < last) return ImuPushResult::kRejectedOutOfOrder;
    samples_.push_back(s);
    return s.t - last > max_gap_ ? ImuPushResult::kAcceptedAfterGap : ImuPushResult::kAccepted;
  }
  samples_.push_back(s);
  return ImuPushResult::kAccepted;
}

ImuSample ImuBuffer::interpolate(double t) const {
  if (samples_.empty() || t < samples_.front().t || t > samples_.back().t)
    throw std::out_of_range(spanError("interpolate", t, t, samples_));
  auto hi = std::lower_bound(samples_.begin(), samples_.end(), t, ByTime());
  if (hi->t == t) return *hi;
  return interpolateSample(*(hi - 1), *hi, t);
}

std::vector<ImuSample> ImuBuffer::between(double t0, double t1) const {
  if (t1 < t0) throw std::invalid_argument("ImuBuffer::between: t1 is before t0");
  std::vector<ImuSample> out;
  out.push_back(interpolate(t0));
  auto it = std::upper_bound(samples_.begin(), samples_.end(), t0, ByTime());
  for (; it != samples_.end() && it->t < t1; ++it) out.push_back(*it);
  out.push_back(interpolate(t1));
  return out;
}

std::vector<ImuSample> ImuBuffer::around(double t, double half_span) const {
  const double t0 = t - half_span, t1 = t + half_span;
  if (samples_.empty() || samples_.front().t > t0 || samples_.back().t < t1)
    throw std::out_of_range(spanError("around", t0, t1, samples_));
  auto lo = std::upper_bound(samples_.begin(), samples_.end(), t0, ByTime());
  if (lo != samples_.begin()) --lo;
  auto hi = std::lower_bound(samples_.begin(), samples_.end(), t1, ByTime());
  if (hi != samples_.end()) ++hi;
  return std::vector<ImuSample>(lo, hi);
}

void ImuBuffer::dropBefore(double t) {
  auto it = std::upper_bound(samples_.begin(), samples_.end(), t, ByTime());
  if (it == samples_.begin()) return;
  samples_.erase(samples_.begin(), it - 1);
}

}  // namespace td_vio
