// td_vio/InitializerNodelet: a thin adapter over the core Initializer.
// Subscribes to features (td_vio's tracker, zero-copy, or VINS-Mono's
// PointCloud from any front end: feature_input.h) and to the IMU; each frame
// joins the window once the IMU reaches past it by the offset search range,
// and then it attempts to initialise, logging why not at a throttled rate. On success it publishes, under the nodelet's name:
//   initial_state  td_vio/InitialStateMsg, latched, shared as a ConstPtr
// and waits until a reset request arrives on
//   reset          std_msgs/Bool (true: forget everything, initialise again)
// Parameters: ~config_file (VINS-Mono YAML: extrinsics, IMU noise, g_norm,
// td, imu_topic), ~feature_topic and ~use_point_cloud (feature_input.h),
// ~window_size, ~enable_td_search, ~enable_covariance_weighting (optional).

#include "td_vio/config/yaml_reader.h"
#include "td_vio/initialization/initializer.h"
#include "td_vio/pipeline/imu_stream_monitor.h"
#include "td_vio/ros/feature_input.h"
#include "td_vio/ros/imu_conversions.h"
#include "td_vio/ros/initial_state_conversions.h"
#include "td_vio/ros/nodelet_config.h"

#include <nodelet/nodelet.h>
#include <pluginlib/class_list_macros.hpp>
#include <ros/ros.h>
#include <sensor_msgs/Imu.h>
#include <std_msgs/Bool.h>

#include <cmath>
#include <deque>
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
      options_.setLiveTimeLimits();
      imu_topic = YamlReader(config).text("imu_topic");
    });
    if (!ok) return;
    pnh.param("window_size", options_.window_size, options_.window_size);
    pnh.param("enable_td_search", options_.enable_td_search, options_.enable_td_search);
    pnh.param("enable_covariance_weighting", options_.enable_covariance_weighting,
              options_.enable_covariance_weighting);
    init_ = std::make_unique<Initializer>(options_);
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
    const ImuSample s = ros_adapter::fromRos(*msg);
    const double newest = init_->imu().empty() ? NAN : init_->imu().back().t;
    ImuPushResult r = init_->addImu(s);
    std::string message;
    // Gaps are the estimator nodelet's to report (it sees the same stream);
    // here only a jump back matters: it starts a new stream.
    if (imu_monitor_.onImu(s, r, newest, false, &message)) {
      NODELET_WARN("%s: initialising from it", message.c_str());
      init_->reset();
      waiting_.clear();
      r = init_->addImu(s);
    }
    if (!accepted(r))
      NODELET_WARN_THROTTLE(2.0, "IMU reading at %.3f rejected (out of order, duplicate or not finite)",
                            msg->header.stamp.toSec());
    feedFrames();
  }

  void onFeatures(const TrackedFrame& frame) {
    std::lock_guard<std::mutex> lock(mutex_);
    if (done_) return;
    waiting_.push_back(frame);
    feedFrames();
  }

  // A frame joins the window once the IMU reaches past it by the offset search
  // range: an attempt then has every reading it can ask for (as the offline
  // runner does). Attempting on the newest frame instead would wait forever
  // while frames keep arriving faster than the margin.
  void feedFrames() {
    // Frames before the first IMU reading cannot be propagated from.
    while (!waiting_.empty() && !init_->imu().empty() &&
           waiting_.front().stamp < init_->imu().front().t) {
      if (frames_without_imu_++ == 0) NODELET_WARN("frames before the first IMU reading are dropped");
      waiting_.pop_front();
    }
    // The initialiser's own options: it widens the offset search for large offsets.
    const double imu_span_to_join = init_->options().imuSpanToJoin();
    while (!done_ && !waiting_.empty() && !init_->imu().empty() &&
           init_->imu().back().t >= waiting_.front().stamp + imu_span_to_join) {
      init_->addFrame(waiting_.front());
      waiting_.pop_front();
      attempt();  // a start from rest needs no full window
    }
    // Frames the IMU never reaches (IMU stopped) are not kept without bound.
    while (waiting_.size() > 200) waiting_.pop_front();
  }

  void attempt() {
    InitialState st;
    std::string why;
    InitializerDiagnostics d;
    if (!init_->tryInitialize(&st, &why, &d)) {
      const std::vector<std::string> notices = init_->takeNotices();
      for (const std::string& n : notices) NODELET_WARN("%s", n.c_str());
      if (notices.empty()) NODELET_INFO_THROTTLE(2.0, "not initialised yet: %s", why.c_str());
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
    init_->reset();
    done_ = false;
    waiting_.clear();
    NODELET_INFO("reset requested: initialising again");
  }

  InitializerOptions options_;
  std::unique_ptr<Initializer> init_;
  std::mutex mutex_;
  bool done_ = false;
  int frames_without_imu_ = 0;
  std::deque<TrackedFrame> waiting_;  // frames the IMU does not yet reach past
  ImuStreamMonitor imu_monitor_;
  ros::Publisher state_pub_;
  ros::Subscriber imu_sub_, reset_sub_;
  ros_adapter::FeatureInput features_;
};

}  // namespace td_vio

PLUGINLIB_EXPORT_CLASS(td_vio::InitializerNodelet, nodelet::Nodelet)
