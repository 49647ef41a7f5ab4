#pragma once
// sensor_msgs/Image -> 8-bit mono cv::Mat for the tracker.

#include <sensor_msgs/Image.h>

#include <opencv2/core.hpp>

namespace td_vio {
namespace ros_adapter {

// mono8 and 8UC1 are shared without a copy (the Mat keeps the message alive);
// rgb8, bgr8, rgba8 and bgra8 are converted. Anything else, or a buffer that
// does not match width, height and step, throws td_vio::ImageError naming it.
cv::Mat monoImage(const sensor_msgs::ImageConstPtr& msg);

}  // namespace ros_adapter
}  // namespace td_vio
