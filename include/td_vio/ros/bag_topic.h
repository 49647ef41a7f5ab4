#pragma once
// Every message of one topic of a bag, converted: for the tools and tests that
// read recorded IMU and features. ROS adapter.

#include <ros/message_traits.h>
#include <rosbag/bag.h>
#include <rosbag/view.h>

#include <stdexcept>
#include <string>
#include <vector>

namespace td_vio {
namespace ros_adapter {

// std::runtime_error naming the bag when it cannot be opened, the topic is
// empty or it holds another message type.
template <typename Msg, typename Convert>
auto readTopicFromBag(const std::string& bag_path, const std::string& topic, Convert convert)
    -> std::vector<decltype(convert(std::declval<const Msg&>()))> {
  rosbag::Bag bag;
  try {
    bag.open(bag_path, rosbag::bagmode::Read);
  } catch (const rosbag::BagException& e) {
    throw std::runtime_error(bag_path + ": cannot open bag: " + e.what());
  }
  rosbag::View view(bag, rosbag::TopicQuery(topic));
  if (view.size() == 0) throw std::runtime_error(bag_path + ": no messages on topic '" + topic + "'");
  std::vector<decltype(convert(std::declval<const Msg&>()))> out;
  out.reserve(view.size());
  for (const rosbag::MessageInstance& m : view) {
    const typename Msg::ConstPtr msg = m.instantiate<Msg>();
    if (!msg)
      throw std::runtime_error(bag_path + ": topic '" + topic + "' holds " + m.getDataType() + ", expected " +
                               ros::message_traits::DataType<Msg>::value());
    out.push_back(convert(*msg));
  }
  return out;
}

}  // namespace ros_adapter
}  // namespace td_vio
