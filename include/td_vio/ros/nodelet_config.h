#pragma once
// The start of every td_vio nodelet: the ~config_file parameter (the VINS-Mono
// YAML) and loading the options from it.

#include <ros/node_handle.h>

#include <functional>
#include <string>

namespace td_vio {
namespace ros_adapter {

// Reads ~config_file from the private node handle and calls load(path). A
// missing parameter, or an exception from load (a missing key, a bad value:
// its message names file and key), is logged as fatal with the nodelet's
// namespace, ROS is asked to shut down, and false is returned.
bool loadNodeletConfig(const ros::NodeHandle& pnh, const std::function<void(const std::string&)>& load);

}  // namespace ros_adapter
}  // namespace td_vio
