// td_vio/FeatureTrackerNodelet: a thin adapter from sensor_msgs/Image to the
// core FeatureTracker. Publishes, under the nodelet's name (feature_tracker):
//   feature_frame  td_vio/FeatureFrame, shared as a ConstPtr (no copy in one manager)
//   feature        sensor_msgs/PointCloud in VINS-Mono's layout, when subscribed
//   feature_img    the image with the tracks drawn, when show_track is on
//   restart        std_msgs/Bool, on a stream jump
// Parameter: ~config_file, the VINS-Mono YAML.

#include "td_vio/config/yaml_reader.h"
#include "td_vio/frontend/feature_tracker.h"
#include "td_vio/ros/feature_conversions.h"
#include "td_vio/ros/image_conversions.h"
#include "td_vio/ros/log_throttle.h"
#include "td_vio/ros/nodelet_config.h"

#include <cv_bridge/cv_bridge.h>
#include <nodelet/nodelet.h>
#include <pluginlib/class_list_macros.hpp>
#include <ros/ros.h>
#include <sensor_msgs/Image.h>
#include <std_msgs/Bool.h>

#include <memory>

namespace td_vio {

class FeatureTrackerNodelet : public nodelet::Nodelet {
 private:
  void onInit() override {
    ros::NodeHandle& nh = getNodeHandle();
    ros::NodeHandle& pnh = getPrivateNodeHandle();
    const bool ok = ros_adapter::loadNodeletConfig(pnh, [this](const std::string& config) {
      image_topic_ = YamlReader(config).text("image_topic");
      tracker_ = std::make_unique<FeatureTracker>(TrackerOptions::load(config), loadCamera(config));
    });
    if (!ok) return;
    frame_pub_ = pnh.advertise<FeatureFrame>("feature_frame", 100);
    cloud_pub_ = pnh.advertise<sensor_msgs::PointCloud>("feature", 100);
    image_pub_ = pnh.advertise<sensor_msgs::Image>("feature_img", 10);
    restart_pub_ = pnh.advertise<std_msgs::Bool>("restart", 10);
    image_sub_ = nh.subscribe(image_topic_, 100, &FeatureTrackerNodelet::onImage, this);
    NODELET_INFO("tracking %s (%s camera %dx%d, max_cnt %d, freq %g)", image_topic_.c_str(),
                 tracker_->camera().modelType().c_str(), tracker_->camera().width(),
                 tracker_->camera().height(), tracker_->options().max_cnt, tracker_->options().freq);
  }

  void onImage(const sensor_msgs::ImageConstPtr& msg) {
    TrackedFrame f;
    try {
      f = tracker_->track(ros_adapter::monoImage(msg), msg->header.stamp.toSec());
    } catch (const ImageError& e) {
      int skipped = 0;
      if (error_log_.pass(e.what(), &skipped))
        NODELET_ERROR("%s: image at %.6f dropped: %s (%d more since the last report)", image_topic_.c_str(),
                      msg->header.stamp.toSec(), e.what(), skipped);
      return;
    }
    if (f.restart) {
      NODELET_WARN("%s: image stream jumped (gap > %g s or time going back); tracking restarted",
                   image_topic_.c_str(), tracker_->options().max_gap);
      std_msgs::Bool restart;
      restart.data = true;
      restart_pub_.publish(restart);
      cloud_started_ = false;
    }
    if (!f.publish) return;

    FeatureFrame::ConstPtr frame = ros_adapter::toFeatureFrame(f, msg->header);
    frame_pub_.publish(frame);
    // VINS-Mono sends nothing for the first image after a (re)start.
    if (cloud_started_ && cloud_pub_.getNumSubscribers() > 0)
      cloud_pub_.publish(sensor_msgs::PointCloud::ConstPtr(ros_adapter::toPointCloud(f, msg->header)));
    cloud_started_ = true;
    if (tracker_->options().show_track && image_pub_.getNumSubscribers() > 0)
      image_pub_.publish(cv_bridge::CvImage(msg->header, "bgr8", tracker_->drawTracks()).toImageMsg());
  }

  std::string image_topic_;
  std::unique_ptr<FeatureTracker> tracker_;
  ros::Subscriber image_sub_;
  ros::Publisher frame_pub_, cloud_pub_, image_pub_, restart_pub_;
  bool cloud_started_ = false;
  ros_adapter::KeyedThrottle error_log_{2.0};
};

}  // namespace td_vio

PLUGINLIB_EXPORT_CLASS(td_vio::FeatureTrackerNodelet, nodelet::Nodelet)
