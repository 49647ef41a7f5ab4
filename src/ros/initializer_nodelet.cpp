// td_vio/InitializerNodelet: a thin adapter over the core InitializerFeed
// (initializer_feed.h), which td_vio_run's initialiser uses as well.
// Subscribes to features (td_vio's tracker, zero-copy, or VINS-Mono's
// PointCloud from any front end: feature_input.h) and to the IMU; each frame
// joins the window once the IMU reaches past it by the offset search range,
// and then it attempts to initialise, logging why not at a throttled rate.
// On success it publishes, under the nodelet's name:
//   initial_state  td_vio/InitialStateMsg, latched, shared as a ConstPtr
// and waits until a reset request arrives on
//   reset          std_msgs/Bool (true: forget everything, initialise again)
// Parameters: ~config_file (VINS-Mono YAML: extrinsics, IMU noise, g_norm,
// td, imu_topic), ~feature_topic and ~use_point_cloud (feature_input.h),
// ~window_size, ~enable_td_search, ~enable_covariance_weighting (optional),
// ~deterministic (iteration limits only, as td_vio_run: for tests).

#include "td_vio/config/yaml_reader.h"
#include "td_vio/pipeline/initializer_feed.h"
#include "td_vio/ros/feature_input.h"
#include "td_vio/ros/imu_conversions.h"
#include "td_vio/ros/initial_state_conversions.h"
#include "td_vio/ros/nodelet_config.h"

#include <nodelet/nodelet.h>
#include <pluginlib/class_list_macros.hpp>
#include <ros/ros.h>
#include <sensor_msgs/Imu.h>
#include <std_msgs/Bool.h>

#include <memory>
#include <mutex>

namespace td_vio {

class InitializerNodelet : public nodelet::Nodelet {
 private:
  void onInit() override {
    ros::NodeHandle& nh = getNodeHandle();
    ros::NodeHandle& pnh = getPrivateNodeHandle();
    std::string imu_topic;
    const bool ok = ros_adapter::loadNodeletConfig(pnh, [&](const std::string& config) {
      options_ = InitializerOptions::load(config);
      imu_topic = YamlReader(config).text("imu_topic");
    });
    if (!ok) return;
    bool deterministic = false;
    pnh.param("deterministic", deterministic, false);
    if (!deterministic) options_.setLiveTimeLimits();
    pnh.param("window_size", options_.window_size, options_.window_size);
    pnh.param("enable_td_search", options_.enable_td_search, options_.enable_td_search);
    pnh.param("enable_covariance_weighting", options_.enable_covariance_weighting,
              options_.enable_covariance_weighting);
    feed_ = std::make_unique<InitializerFeed>(options_);
    state_pub_ = pnh.advertise<InitialStateMsg>("initial_state", 1, true);
    reset_sub_ = pnh.subscribe("reset", 10, &InitializerNodelet::onReset, this);
    imu_sub_ = nh.subscribe(imu_topic, 2000, &InitializerNodelet::onImu, this, ros::TransportHints().tcpNoDelay());
    features_.start(nh, pnh, getName(), [this](const TrackedFrame& f, const ros::Time&) { onFeatures(f); });
    NODELET_INFO("initialiser on %s and %s: window %d, td search %s (+-%.0f ms), covariance weighting %s",
                 features_.description().c_str(), imu_topic.c_str(), options_.window_size,
                 options_.enable_td_search ? "on" : "off", 1e3 * options_.td_search.range,
                 options_.enable_covariance_weighting ? "on" : "off");
  }

  void onImu(const sensor_msgs::ImuConstPtr& msg) {
    std::lock_guard<std::mutex> lock(mutex_);
    if (done_) return;
    bool new_stream = false;
    std::string message;
    const ImuPushResult r = feed_->addImu(ros_adapter::fromRos(*msg), &new_stream, &message);
    if (new_stream) NODELET_WARN("%s: initialising from it", message.c_str());
    if (!accepted(r))
      NODELET_WARN_THROTTLE(2.0, "IMU reading at %.3f rejected (out of order, duplicate or not finite)",
                            msg->header.stamp.toSec());
    attempt();
  }

  void onFeatures(const TrackedFrame& frame) {
    std::lock_guard<std::mutex> lock(mutex_);
    if (done_) return;
    feed_->addFrame(frame);
    attempt();
  }

  void attempt() {
    InitialState st;
    InitializerReport report;
    InitializerDiagnostics d;
    const bool ready = feed_->poll(&st, &report, &d);
    for (const std::string& n : report.notices) NODELET_WARN("%s", n.c_str());
    if (!ready) {
      if (report.notices.empty()) NODELET_INFO_THROTTLE(2.0, "not initialised yet: %s", report.why_not.c_str());
      return;
    }
    std_msgs::Header h;
    h.stamp.fromSec(st.stamps.back());
    h.frame_id = "world";
    state_pub_.publish(InitialStateMsg::ConstPtr(ros_adapter::toInitialStateMsg(st, h)));
    done_ = true;
    if (st.at_rest) {
      NODELET_INFO("initialised at rest at %.3f: %zu still frames over %.2f s, td %+.1f ms (sigma %.0f ms)",
                   st.stamps.back(), st.stamps.size(), d.rest.span, 1e3 * st.td, 1e3 * st.td_sigma);
      return;
    }
    NODELET_INFO("initialised at %.3f: td %+.1f ms, scale %.3f, |v| %.2f m/s, %zu landmarks (%.1f ms)",
                 st.stamps.back(), 1e3 * st.td, st.scale, st.states.back().v_w_b.norm(), st.p_w_f.size(),
                 d.ms_total);
  }

  void onReset(const std_msgs::BoolConstPtr& msg) {
    if (!msg->data) return;
    std::lock_guard<std::mutex> lock(mutex_);
    feed_->reset();
    done_ = false;
    NODELET_INFO("reset requested: initialising again");
  }

  InitializerOptions options_;
  std::unique_ptr<InitializerFeed> feed_;
  std::mutex mutex_;
  bool done_ = false;
  ros::Publisher state_pub_;
  ros::Subscriber imu_sub_, reset_sub_;
  ros_adapter::FeatureInput features_;
};

}  // namespace td_vio

PLUGINLIB_EXPORT_CLASS(td_vio::InitializerNodelet, nodelet::Nodelet)
