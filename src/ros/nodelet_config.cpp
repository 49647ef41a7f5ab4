#include "td_vio/ros/nodelet_config.h"

#include <ros/ros.h>

#include <exception>

namespace td_vio {
namespace ros_adapter {

bool loadNodeletConfig(const ros::NodeHandle& pnh, const std::function<void(const std::string&)>& load) {
  std::string config;
  if (!pnh.getParam("config_file", config)) {
    ROS_FATAL("parameter %s/config_file (the VINS-Mono YAML) is not set", pnh.getNamespace().c_str());
    ros::requestShutdown();
    return false;
  }
  try {
    load(config);
  } catch (const std::exception& e) {
    ROS_FATAL("%s: %s", pnh.getNamespace().c_str(), e.what());
    ros::requestShutdown();
    return false;
  }
  return true;
}

}  // namespace ros_adapter
}  // namespace td_vio
