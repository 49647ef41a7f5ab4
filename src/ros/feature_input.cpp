#include "td_vio/ros/feature_input.h"

#include "td_vio/ros/feature_conversions.h"

#include <stdexcept>

namespace td_vio {
namespace ros_adapter {

void FeatureInput::start(ros::NodeHandle& nh, const ros::NodeHandle& pnh, const std::string& who,
                         Callback callback) {
  callback_ = std::move(callback);
  pnh_ = pnh;
  who_ = who;
  std::string topic;
  const bool topic_set = pnh.getParam("feature_topic", topic);
  bool use_point_cloud = false;
  const bool kind_set = pnh.getParam("use_point_cloud", use_point_cloud);
  if (kind_set && use_point_cloud) {
    cloud_topic_ = topic_set ? topic : "/feature_tracker/feature";
  } else if (kind_set || topic_set) {
    frame_topic_ = topic_set ? topic : "/feature_tracker/feature_frame";
  } else {
    frame_topic_ = "/feature_tracker/feature_frame";
    cloud_topic_ = "/feature_tracker/feature";
  }
  if (!frame_topic_.empty())
    frame_sub_ = nh.subscribe(frame_topic_, 100, &FeatureInput::onFeatureFrame, this);
  if (!cloud_topic_.empty()) cloud_sub_ = nh.subscribe(cloud_topic_, 100, &FeatureInput::onPointCloud, this);
  if (frame_topic_.empty())
    description_ = cloud_topic_ + " (PointCloud)";
  else if (cloud_topic_.empty())
    description_ = frame_topic_ + " (td_vio's tracker)";
  else
    description_ = frame_topic_ + " (td_vio's tracker) or " + cloud_topic_ + " (PointCloud), whichever comes first";
}

bool FeatureInput::choose(Source s, const std::string& topic) {
  std::lock_guard<std::mutex> lock(mutex_);
  if (source_ == s) return true;
  if (source_ != Source::kWaiting) return false;  // the other source was first
  source_ = s;
  pnh_.setParam("feature_source", topic);
  if (s == Source::kFeatureFrame) {
    if (!cloud_topic_.empty())
      ROS_INFO("%s: features from td_vio's tracker on %s (%s, the same frames as a PointCloud, is not used)",
               who_.c_str(), topic.c_str(), cloud_topic_.c_str());
    cloud_sub_.shutdown();
  } else {
    if (!frame_topic_.empty())
      ROS_INFO("%s: features from %s (PointCloud, another front end); td_vio's tracker sends nothing on %s",
               who_.c_str(), topic.c_str(), frame_topic_.c_str());
    frame_sub_.shutdown();
  }
  return true;
}

void FeatureInput::onFeatureFrame(const FeatureFrame::ConstPtr& msg) {
  if (!choose(Source::kFeatureFrame, frame_topic_)) return;
  callback_(fromFeatureFrame(*msg), msg->header.stamp);
}

void FeatureInput::onPointCloud(const sensor_msgs::PointCloudConstPtr& msg) {
  TrackedFrame f;
  try {
    f = fromPointCloud(*msg);
  } catch (const std::invalid_argument& e) {
    ROS_ERROR_THROTTLE(2.0, "%s: features at %.6f on %s dropped: %s", who_.c_str(), msg->header.stamp.toSec(),
                       cloud_topic_.c_str(), e.what());
    return;
  }
  if (!choose(Source::kPointCloud, cloud_topic_)) return;
  callback_(f, msg->header.stamp);
}

}  // namespace ros_adapter
}  // namespace td_vio
