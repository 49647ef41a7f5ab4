#include "td_vio/ros/imu_conversions.h"

#include "td_vio/ros/bag_topic.h"

namespace td_vio {
namespace ros_adapter {

ImuSample fromRos(const sensor_msgs::Imu& msg) {
  ImuSample s;
  s.t = msg.header.stamp.toSec();
  s.acc = Eigen::Vector3d(msg.linear_acceleration.x, msg.linear_acceleration.y,
                          msg.linear_acceleration.z);
  s.gyr = Eigen::Vector3d(msg.angular_velocity.x, msg.angular_velocity.y, msg.angular_velocity.z);
  return s;
}

std::vector<ImuSample> readImuFromBag(const std::string& bag_path, const std::string& topic) {
  return readTopicFromBag<sensor_msgs::Imu>(bag_path, topic, [](const sensor_msgs::Imu& m) { return fromRos(m); });
}

}  // namespace ros_adapter
}  // namespace td_vio
