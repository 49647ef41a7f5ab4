#pragma once
// For the rostests' gtest nodes: waits in wall time for a condition on what
// the graph sent.

#include <ros/ros.h>

#include <functional>

namespace td_vio {
namespace ros_test {

// Polls `done` every 20 ms until it holds or `seconds` have passed; its last value.
inline bool waitFor(const std::function<bool()>& done, double seconds) {
  const ros::WallTime end = ros::WallTime::now() + ros::WallDuration(seconds);
  while (ros::ok() && ros::WallTime::now() < end) {
    if (done()) return true;
    ros::WallDuration(0.02).sleep();
  }
  return done();
}

}  // namespace ros_test
}  // namespace td_vio
