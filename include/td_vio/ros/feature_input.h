#pragma once
// Where the estimator and the initialiser take their features from. With no
// parameter, both of VINS-Mono's feature topics are watched: td_vio's own
// tracker (td_vio/FeatureFrame on /feature_tracker/feature_frame, shared
// without a copy) and /feature_tracker/feature (sensor_msgs/PointCloud in
// VINS-Mono's layout, from another front end or a feature bag). The first to
// arrive is used and the other subscription is closed. td_vio's tracker sends
// no PointCloud for the first image after a (re)start, so its own PointClouds
// (the same frames again) never win and are never used twice. The choice is
// logged and kept in the node's parameter ~feature_source (the topic in use).
// Parameters (optional): ~feature_topic alone: FeatureFrame on that topic only;
// ~use_point_cloud true: PointCloud only (on ~feature_topic, default
// /feature_tracker/feature); false: FeatureFrame only.

#include "td_vio/FeatureFrame.h"
#include "td_vio/frontend/feature_tracker.h"

#include <ros/ros.h>
#include <sensor_msgs/PointCloud.h>

#include <functional>
#include <mutex>
#include <string>

namespace td_vio {
namespace ros_adapter {

class FeatureInput {
 public:
  // frame: the features; image_stamp: the message's stamp (the image's).
  using Callback = std::function<void(const TrackedFrame& frame, const ros::Time& image_stamp)>;

  // who names the node in the log line that says which source is in use.
  void start(ros::NodeHandle& nh, const ros::NodeHandle& pnh, const std::string& who, Callback callback);
  // What start() subscribed to, for the node's first log line.
  const std::string& description() const { return description_; }

 private:
  enum class Source { kWaiting, kFeatureFrame, kPointCloud };
  void onFeatureFrame(const FeatureFrame::ConstPtr& msg);
  void onPointCloud(const sensor_msgs::PointCloudConstPtr& msg);
  bool choose(Source s, const std::string& topic);

  Callback callback_;
  ros::NodeHandle pnh_;
  std::string who_, description_, frame_topic_, cloud_topic_;
  std::mutex mutex_;
  Source source_ = Source::kWaiting;
  ros::Subscriber frame_sub_, cloud_sub_;
};

}  // namespace ros_adapter
}  // namespace td_vio
