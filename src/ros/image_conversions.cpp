#include "td_vio/ros/image_conversions.h"

#include "td_vio/frontend/feature_tracker.h"

#include <cv_bridge/cv_bridge.h>
#include <opencv2/imgproc.hpp>
#include <sensor_msgs/image_encodings.h>

namespace td_vio {
namespace ros_adapter {

cv::Mat monoImage(const sensor_msgs::ImageConstPtr& msg) {
  namespace enc = sensor_msgs::image_encodings;
  const std::string& e = msg->encoding;
  int channels;
  if (e == enc::MONO8 || e == enc::TYPE_8UC1) channels = 1;
  else if (e == enc::RGB8 || e == enc::BGR8) channels = 3;
  else if (e == enc::RGBA8 || e == enc::BGRA8) channels = 4;
  else
    throw ImageError("image encoding '" + e + "' is not supported; expected mono8, 8UC1, rgb8, bgr8, rgba8 or bgra8");
  if (msg->width == 0 || msg->height == 0) throw ImageError("image is empty (0 width or height)");
  if (msg->step < msg->width * channels || msg->data.size() < static_cast<size_t>(msg->step) * msg->height)
    throw ImageError("image buffer (" + std::to_string(msg->data.size()) + " bytes, step " +
                     std::to_string(msg->step) + ") does not hold " + std::to_string(msg->width) + "x" +
                     std::to_string(msg->height) + " " + e + " pixels");
  if (channels == 1) {
    // cv_bridge refuses to share 8UC1 as mono8 only by name; both are one byte per pixel.
    return cv_bridge::toCvShare(msg)->image;
  }
  cv::Mat mono;
  const cv::Mat colour = cv_bridge::toCvShare(msg)->image;
  const int code = e == enc::RGB8 ? cv::COLOR_RGB2GRAY
                 : e == enc::BGR8 ? cv::COLOR_BGR2GRAY
                 : e == enc::RGBA8 ? cv::COLOR_RGBA2GRAY : cv::COLOR_BGRA2GRAY;
  cv::cvtColor(colour, mono, code);
  return mono;
}

}  // namespace ros_adapter
}  // namespace td_vio
