#pragma once
// Log throttling per kind of problem. ROS's *_THROTTLE macros throttle per
// call site, so a second kind of bad input (another encoding, a duplicate
// after a NaN) within the period would go unsaid.

#include <chrono>
#include <map>
#include <string>

namespace td_vio {
namespace ros_adapter {

class KeyedThrottle {
 public:
  explicit KeyedThrottle(double period_s) : period_(period_s) {}

  // True when `key` was not let through within the period. *skipped: how
  // many of this key were held back since it last passed.
  bool pass(const std::string& key, int* skipped) {
    const auto now = std::chrono::steady_clock::now();
    Entry& e = entries_[key];
    if (e.passed && std::chrono::duration<double>(now - e.last).count() < period_) {
      ++e.skipped;
      return false;
    }
    *skipped = e.skipped;
    e = Entry{true, now, 0};
    return true;
  }

 private:
  struct Entry {
    bool passed = false;
    std::chrono::steady_clock::time_point last;
    int skipped = 0;
  };
  double period_;
  std::map<std::string, Entry> entries_;
};

}  // namespace ros_adapter
}  // namespace td_vio
