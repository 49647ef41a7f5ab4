#pragma once
// Tracker output <-> ROS messages: td_vio's FeatureFrame and VINS-Mono's
// sensor_msgs/PointCloud layout on /feature_tracker/feature.

#include "td_vio/FeatureFrame.h"
#include "td_vio/frontend/feature_tracker.h"

#include <sensor_msgs/PointCloud.h>

#include <stdexcept>

namespace td_vio {
namespace ros_adapter {

FeatureFrame::Ptr toFeatureFrame(const TrackedFrame& f, const std_msgs::Header& header);
TrackedFrame fromFeatureFrame(const FeatureFrame& msg);

// VINS-Mono layout: frame_id "world", points (x, y, 1), channels by position
// [id, u, v, velocity_x, velocity_y]; only features seen in two images or more.
sensor_msgs::PointCloud::Ptr toPointCloud(const TrackedFrame& f, const std_msgs::Header& header);

// Reads the VINS-Mono layout from any front end; std::invalid_argument names
// what is wrong (channel count or sizes, non-finite values).
TrackedFrame fromPointCloud(const sensor_msgs::PointCloud& msg);

}  // namespace ros_adapter
}  // namespace td_vio
