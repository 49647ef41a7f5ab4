#pragma once
// The initialiser's output <-> td_vio/InitialStateMsg, and reading a feature
// bag (VINS-Mono PointCloud) for replaying the initialiser.

#include "td_vio/InitialStateMsg.h"
#include "td_vio/frontend/feature_tracker.h"
#include "td_vio/initialization/initial_state.h"

#include <std_msgs/Header.h>

#include <string>
#include <vector>

namespace td_vio {
namespace ros_adapter {

InitialStateMsg::Ptr toInitialStateMsg(const InitialState& s, const std_msgs::Header& header);

// std::invalid_argument naming the field when the array sizes disagree or a
// value is not finite.
InitialState fromInitialStateMsg(const InitialStateMsg& msg);

// Every sensor_msgs/PointCloud on `topic` (VINS-Mono layout) as a tracked
// frame, in bag order; std::runtime_error naming the bag and topic.
std::vector<TrackedFrame> readFeaturesFromBag(const std::string& bag_path, const std::string& topic);

}  // namespace ros_adapter
}  // namespace td_vio
