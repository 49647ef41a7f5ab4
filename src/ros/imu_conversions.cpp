#include "td_vio/ros/imu_conversions.h"

#include <rosbag/bag.h>
#include <rosbag/view.h>

#include <stdexcept>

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
  rosbag::Bag bag;
  try {
    bag.open(bag_path, rosbag::bagmode::Read);
  } catch (const rosbag::BagException& e) {
    throw std::runtime_error(bag_path + ": cannot open bag: " + e.what());
  }
  rosbag::View view(bag, rosbag::TopicQuery(topic));
  if (view.size() == 0) throw std::runtime_error(bag_path + ": no messages on topic '" + topic + "'");
  std::vector<ImuSample> out;
  out.reserve(view.size());
  for (const rosbag::MessageInstance& m : view) {
    sensor_msgs::Imu::ConstPtr imu = m.instantiate<sensor_msgs::Imu>();
    if (!imu)
      throw std::runtime_error(bag_path + ": topic '" + topic + "' holds " + m.getDataType() +
                               ", expected sensor_msgs/Imu");
    out.push_back(fromRos(*imu));
  }
  return out;
}

}  // namespace ros_adapter
}  // namespace td_vio
