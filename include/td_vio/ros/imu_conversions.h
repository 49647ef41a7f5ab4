#pragma once
// ROS <-> core conversions for IMU data. The only place IMU messages are read.

#include "td_vio/imu/imu_types.h"

#include <sensor_msgs/Imu.h>

#include <string>
#include <vector>

namespace td_vio {
namespace ros_adapter {

ImuSample fromRos(const sensor_msgs::Imu& msg);

// All readings on `topic` of a bag, in bag order. Throws std::runtime_error
// naming the bag and topic when the topic is absent or holds another type.
std::vector<ImuSample> readImuFromBag(const std::string& bag_path, const std::string& topic);

}  // namespace ros_adapter
}  // namespace td_vio
