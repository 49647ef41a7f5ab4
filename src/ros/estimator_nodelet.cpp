// td_vio/EstimatorNodelet: a thin adapter over the core EstimatorDriver
// (estimator_driver.h), which td_vio_run drives as well.
// Subscribes to
//   IMU (imu_topic of the YAML), features (td_vio's tracker, zero-copy, or
//   VINS-Mono's PointCloud from any front end: feature_input.h), the
//   initialiser's state (~initial_state_topic) and /feature_tracker/restart,
// and publishes under its own name (vins_estimator in the launch files)
// VINS-Mono's topics: odometry, imu_propagate, path, camera_pose,
// camera_pose_visual, key_poses, point_cloud, history_cloud, keyframe_pose,
// keyframe_point, extrinsic, relo_relative_pose, plus td (td_k per frame).
// TF world -> body -> camera.
//
// Time convention: odometry, path, camera_pose, TF and the output files are
// stamped with the corrected image time t_k + td_k (IMU clock) and carry the
// pose at that time, where the image was taken. keyframe_pose and
// keyframe_point keep the recorded image stamp t_k (a pose graph pairs them
// with the image by stamp) and carry the pose at t_k + td_k as well.
//
// On a failure it logs why, asks the initialiser for a new state
// (~initializer_reset_topic) and keeps running. Files: vins_result_no_loop.csv,
// trajectory.tum, td_bias.csv, timing.csv in output_path (YAML, or
// ~output_path). dynamic_reconfigure (cfg/Estimator.cfg) changes sigma_o, the
// window sizes, estimate_td, solver limits and keyframe parallax on the next frame.
// ~deterministic (default false): iteration limits only and one solver
// thread, as td_vio_run: the same estimates on any machine load (tests).

#include "td_vio/EstimatorConfig.h"
#include "td_vio/InitialStateMsg.h"
#include "td_vio/config/yaml_reader.h"
#include "td_vio/estimator/estimator.h"
#include "td_vio/imu/state_prediction.h"
#include "td_vio/io/trajectory_writer.h"
#include "td_vio/pipeline/estimator_driver.h"
#include "td_vio/ros/estimator_messages.h"
#include "td_vio/ros/feature_conversions.h"
#include "td_vio/ros/feature_input.h"
#include "td_vio/ros/imu_conversions.h"
#include "td_vio/ros/initial_state_conversions.h"
#include "td_vio/ros/log_throttle.h"
#include "td_vio/ros/nodelet_config.h"

#include <dynamic_reconfigure/server.h>
#include <geometry_msgs/TransformStamped.h>
#include <nav_msgs/Path.h>
#include <nodelet/nodelet.h>
#include <pluginlib/class_list_macros.hpp>
#include <ros/ros.h>
#include <sensor_msgs/Imu.h>
#include <std_msgs/Bool.h>
#include <tf2_ros/transform_broadcaster.h>

#include <map>
#include <memory>
#include <mutex>

namespace td_vio {

namespace {

geometry_msgs::TransformStamped transform(double stamp, const std::string& parent, const std::string& child,
                                          const Eigen::Vector3d& p, const Eigen::Quaterniond& q) {
  geometry_msgs::TransformStamped t;
  t.header.stamp.fromSec(stamp);
  t.header.frame_id = parent;
  t.child_frame_id = child;
  t.transform.translation.x = p.x();
  t.transform.translation.y = p.y();
  t.transform.translation.z = p.z();
  const Eigen::Quaterniond qn = q.normalized();
  t.transform.rotation.w = qn.w();
  t.transform.rotation.x = qn.x();
  t.transform.rotation.y = qn.y();
  t.transform.rotation.z = qn.z();
  return t;
}

}  // namespace

class EstimatorNodelet : public nodelet::Nodelet {
 private:
  void onInit() override {
    ros::NodeHandle& nh = getNodeHandle();
    ros::NodeHandle& pnh = getPrivateNodeHandle();
    std::string imu_topic, output_path;
    const bool ok = ros_adapter::loadNodeletConfig(pnh, [&](const std::string& config) {
      options_ = EstimatorOptions::load(config);
      const YamlReader yaml(config);
      imu_topic = yaml.text("imu_topic");
      output_path = yaml.text("output_path");
      frustum_size_ = yaml.number("visualize_camera_size", 0.4);
    });
    if (!ok) return;
    pnh.param("output_path", output_path, output_path);
    pnh.param("deterministic", deterministic_, false);
    if (deterministic_) options_.setDeterministic();
    driver_ = std::make_unique<EstimatorDriver>(options_);
    try {
      writer_ = std::make_unique<TrajectoryWriter>(output_path);
    } catch (const std::exception& e) {
      NODELET_ERROR("%s: no output files will be written", e.what());
    }

    odometry_pub_ = pnh.advertise<nav_msgs::Odometry>("odometry", 100);
    imu_propagate_pub_ = pnh.advertise<nav_msgs::Odometry>("imu_propagate", 1000);
    path_pub_ = pnh.advertise<nav_msgs::Path>("path", 10);
    camera_pose_pub_ = pnh.advertise<nav_msgs::Odometry>("camera_pose", 100);
    camera_visual_pub_ = pnh.advertise<visualization_msgs::MarkerArray>("camera_pose_visual", 100);
    key_poses_pub_ = pnh.advertise<visualization_msgs::Marker>("key_poses", 100);
    point_cloud_pub_ = pnh.advertise<sensor_msgs::PointCloud>("point_cloud", 100);
    history_cloud_pub_ = pnh.advertise<sensor_msgs::PointCloud>("history_cloud", 100);
    keyframe_pose_pub_ = pnh.advertise<nav_msgs::Odometry>("keyframe_pose", 100);
    keyframe_point_pub_ = pnh.advertise<sensor_msgs::PointCloud>("keyframe_point", 100);
    extrinsic_pub_ = pnh.advertise<nav_msgs::Odometry>("extrinsic", 100);
    // No relocalisation in td_vio: advertised so that a pose graph finds the topic.
    relo_pub_ = pnh.advertise<nav_msgs::Odometry>("relo_relative_pose", 100);
    td_pub_ = pnh.advertise<TimeOffsetStamped>("td", 100);
    path_.header.frame_id = "world";

    std::string init_topic, reset_topic;
    pnh.param<std::string>("initial_state_topic", init_topic, "/td_vio_initializer/initial_state");
    pnh.param<std::string>("initializer_reset_topic", reset_topic, "/td_vio_initializer/reset");
    reset_pub_ = nh.advertise<std_msgs::Bool>(reset_topic, 10);

    reconfigure_ = std::make_unique<dynamic_reconfigure::Server<EstimatorConfig>>(reconfigure_mutex_, pnh);
    EstimatorConfig c;
    c.sigma_o = options_.sigma_o;
    c.num_keyframes = options_.num_keyframes;
    c.num_recent_frames = options_.num_recent;
    c.estimate_td = options_.estimate_td;
    c.max_solver_time = options_.max_solver_time;
    c.max_num_iterations = options_.max_num_iterations;
    c.keyframe_parallax = options_.keyframe_parallax;
    reconfigure_->updateConfig(c);  // the YAML's values are the start values
    reconfigure_->setCallback([this](EstimatorConfig& cfg, uint32_t) { onReconfigure(cfg); });

    imu_sub_ = nh.subscribe(imu_topic, 2000, &EstimatorNodelet::onImu, this, ros::TransportHints().tcpNoDelay());
    features_.start(nh, pnh, getName(), [this](const TrackedFrame& f, const ros::Time& stamp) { onFrame(f, stamp); });
    init_sub_ = nh.subscribe(init_topic, 1, &EstimatorNodelet::onInitialState, this);
    restart_sub_ = nh.subscribe("/feature_tracker/restart", 10, &EstimatorNodelet::onRestart, this);
    NODELET_INFO("estimator on %s and %s (initial state from %s): window %d + %d, td %s (sigma_o %g), output %s",
                 features_.description().c_str(), imu_topic.c_str(), init_topic.c_str(), options_.num_keyframes,
                 options_.num_recent, options_.estimate_td ? "per frame" : "fixed", options_.sigma_o,
                 writer_ ? writer_->directory().c_str() : "(none)");
  }

  void onReconfigure(const EstimatorConfig& c) {
    std::lock_guard<std::mutex> lock(mutex_);
    Estimator& estimator = driver_->estimator();
    estimator.setSigmaO(c.sigma_o);
    estimator.setWindowSizes(c.num_keyframes, c.num_recent_frames);
    estimator.setEstimateTd(c.estimate_td);
    estimator.setSolverLimits(c.max_num_iterations, deterministic_ ? options_.max_solver_time : c.max_solver_time);
    estimator.setKeyframeParallax(c.keyframe_parallax);
    NODELET_INFO("reconfigured: sigma_o %g, window %d + %d, td %s, %d iterations / %.0f ms, parallax %.1f px",
                 c.sigma_o, c.num_keyframes, c.num_recent_frames, c.estimate_td ? "estimated" : "fixed",
                 c.max_num_iterations, 1e3 * c.max_solver_time, c.keyframe_parallax);
  }

  void onImu(const sensor_msgs::ImuConstPtr& msg) {
    std::lock_guard<std::mutex> lock(mutex_);
    const ImuSample s = ros_adapter::fromRos(*msg);
    const ImuPushResult r = driver_->addImu(s);
    handleEvents();  // a jump back restarts before this reading is used
    if (!accepted(r)) {
      int skipped = 0;
      if (imu_log_.pass(toString(r), &skipped))
        NODELET_WARN("IMU reading at %.6f %s (%d more since the last report)", s.t, toString(r), skipped);
      return;
    }
    propagate(s);
    poll();
  }

  void onFrame(const TrackedFrame& f, const ros::Time& image_stamp) {
    std::lock_guard<std::mutex> lock(mutex_);
    driver_->addFrame(f);
    // Only the stamps of the driver's recent frames (none from before a jump back).
    image_stamps_.erase(image_stamps_.upper_bound(f.stamp), image_stamps_.end());
    image_stamps_[f.stamp] = image_stamp;
    image_stamps_.erase(image_stamps_.begin(), image_stamps_.lower_bound(driver_->oldestRecentStamp()));
    poll();
  }

  void onInitialState(const InitialStateMsg::ConstPtr& msg) {
    std::lock_guard<std::mutex> lock(mutex_);
    if (driver_->estimator().initialized()) return;
    try {
      driver_->offerInitialState(ros_adapter::fromInitialStateMsg(*msg));
    } catch (const std::invalid_argument& e) {
      NODELET_ERROR("initial state rejected: %s", e.what());
      requestInitialState();
      return;
    }
    poll();
  }

  void onRestart(const std_msgs::BoolConstPtr& msg) {
    if (!msg->data) return;
    std::lock_guard<std::mutex> lock(mutex_);
    driver_->restart("the image stream jumped (/feature_tracker/restart)");
    handleEvents();
  }

  void poll() {
    driver_->poll([this](const EstimatorOutput& out) { publish(out); });
    handleEvents();
  }

  // What the driver did, in the log and on the initialiser's reset topic.
  void handleEvents() {
    for (const DriverEvent& e : driver_->takeEvents()) {
      switch (e.kind) {
        case DriverEvent::Kind::kNotice:
          NODELET_WARN("%s", e.text.c_str());
          break;
        case DriverEvent::Kind::kRestart:
          NODELET_WARN("%s: resetting and initialising again", e.text.c_str());
          propagating_ = false;
          // The next initialisation starts a new world frame: the old path
          // does not continue in it (and is not kept without bound over restarts).
          path_.poses.clear();
          break;
        case DriverEvent::Kind::kStarted:
          NODELET_INFO("%s", e.text.c_str());
          break;
        case DriverEvent::Kind::kInitialStateRefused:
          NODELET_WARN("initial state not usable (%s): asking for another", e.text.c_str());
          break;
        case DriverEvent::Kind::kRequestInitialState:
          requestInitialState();
          break;
      }
    }
  }

  void requestInitialState() {
    std_msgs::Bool b;
    b.data = true;
    reset_pub_.publish(b);
  }

  // IMU-rate pose between frames (imu_propagate), from the newest estimate.
  void propagate(const ImuSample& s) {
    if (!propagating_ || s.t <= delta_.end.t) return;
    midpointStep(s, last_.state.ba, last_.state.bg, &delta_);
    const NavState x = predictState(last_.state, delta_, Eigen::Vector3d(0.0, 0.0, options_.g_norm));
    imu_propagate_pub_.publish(
        nav_msgs::Odometry::ConstPtr(ros_adapter::toOdometry(s.t, x.p_w_b, x.q_w_b, x.v_w_b, "body")));
  }

  void publish(const EstimatorOutput& out) {
    const double t = out.t_corrected;
    const Eigen::Quaterniond q_b_c(out.R_b_c);
    const Eigen::Vector3d p_w_c = out.p_w_b_corrected + out.q_w_b_corrected * out.p_b_c;
    const Eigen::Quaterniond q_w_c = out.q_w_b_corrected * q_b_c;

    odometry_pub_.publish(nav_msgs::Odometry::ConstPtr(
        ros_adapter::toOdometry(t, out.p_w_b_corrected, out.q_w_b_corrected, out.v_w_b_corrected, "body")));
    geometry_msgs::PoseStamped pose;
    pose.header.stamp.fromSec(t);
    pose.header.frame_id = "world";
    pose.pose.position.x = out.p_w_b_corrected.x();
    pose.pose.position.y = out.p_w_b_corrected.y();
    pose.pose.position.z = out.p_w_b_corrected.z();
    pose.pose.orientation.w = out.q_w_b_corrected.w();
    pose.pose.orientation.x = out.q_w_b_corrected.x();
    pose.pose.orientation.y = out.q_w_b_corrected.y();
    pose.pose.orientation.z = out.q_w_b_corrected.z();
    path_.header.stamp = pose.header.stamp;
    path_.poses.push_back(pose);
    if (path_pub_.getNumSubscribers() > 0) path_pub_.publish(path_);
    camera_pose_pub_.publish(nav_msgs::Odometry::ConstPtr(
        ros_adapter::toOdometry(t, p_w_c, q_w_c, out.v_w_b_corrected, "camera")));
    camera_visual_pub_.publish(
        visualization_msgs::MarkerArray::ConstPtr(ros_adapter::cameraFrustum(t, p_w_c, q_w_c, frustum_size_)));
    extrinsic_pub_.publish(nav_msgs::Odometry::ConstPtr(
        ros_adapter::toOdometry(t, out.p_b_c, q_b_c, Eigen::Vector3d::Zero(), "camera")));
    TimeOffsetStamped::Ptr td = ros_adapter::toTimeOffset(out.stamp, out.td, driver_->estimator().options().sigma_o);
    td->header.stamp = imageStamp(out.stamp);
    td_pub_.publish(TimeOffsetStamped::ConstPtr(td));
    tf_.sendTransform(transform(t, "world", "body", out.p_w_b_corrected, out.q_w_b_corrected));
    tf_.sendTransform(transform(t, "body", "camera", out.p_b_c, q_b_c));

    const std::vector<WindowFrameState> window = driver_->estimator().window();
    key_poses_pub_.publish(visualization_msgs::Marker::ConstPtr(ros_adapter::windowPoses(t, window)));
    const std::map<int, Eigen::Vector3d> landmarks = driver_->estimator().landmarks();
    if (point_cloud_pub_.getNumSubscribers() > 0) {
      std::vector<Eigen::Vector3d> pts;
      for (const auto& [id, p] : landmarks) pts.push_back(p);
      point_cloud_pub_.publish(sensor_msgs::PointCloud::ConstPtr(ros_adapter::landmarkCloud(t, pts)));
    }
    if (history_cloud_pub_.getNumSubscribers() > 0) {
      std::vector<Eigen::Vector3d> pts;
      for (const auto& [id, p] : driver_->estimator().retiredLandmarks()) pts.push_back(p);
      history_cloud_pub_.publish(sensor_msgs::PointCloud::ConstPtr(ros_adapter::landmarkCloud(t, pts)));
    }
    publishKeyframe(window, landmarks);
    if (writer_) {
      try {
        writer_->write(out, RunHealth{driver_->estimator().imu().size(), driver_->framesQueued()});
        if (driver_->estimator().options().estimate_extrinsic != 0) writer_->writeExtrinsic(out);
      } catch (const std::exception& e) {
        NODELET_ERROR_THROTTLE(10.0, "%s", e.what());
      }
    }

    // imu_propagate restarts from this state (IMU time t_k) over the readings after it.
    last_ = out;
    propagating_ = false;
    const ImuBuffer& imu = driver_->estimator().imu();
    if (!imu.empty() && imu.front().t <= out.stamp && imu.back().t >= out.stamp) {
      delta_ = ImuDelta::start(imu.interpolate(out.stamp));
      propagating_ = true;
      for (const ImuSample& s : imu.samples())
        if (s.t > out.stamp) midpointStep(s, out.state.ba, out.state.bg, &delta_);
    }
  }

  // The frame before the newest, once it is a keyframe: what a pose graph
  // takes (keyframe_pose, and keyframe_point with the frame's pixels).
  void publishKeyframe(const std::vector<WindowFrameState>& window, const std::map<int, Eigen::Vector3d>& landmarks) {
    if (window.size() < 2) return;
    const WindowFrameState& kf = window[window.size() - 2];
    if (!kf.keyframe || kf.stamp <= last_keyframe_stamp_) return;
    last_keyframe_stamp_ = kf.stamp;
    nav_msgs::Odometry::Ptr pose =
        ros_adapter::toOdometry(kf.stamp, kf.p_w_b_corrected, kf.q_w_b_corrected, kf.state.v_w_b, "body");
    pose->header.stamp = imageStamp(kf.stamp);
    keyframe_pose_pub_.publish(nav_msgs::Odometry::ConstPtr(pose));
    if (const TrackedFrame* f = driver_->recentFrame(kf.stamp)) {
      sensor_msgs::PointCloud::Ptr points = ros_adapter::keyframePoints(kf.stamp, kf, *f, landmarks);
      points->header.stamp = pose->header.stamp;
      keyframe_point_pub_.publish(sensor_msgs::PointCloud::ConstPtr(points));
    }
  }

  // The received stamp of the image at t (seconds), or t itself.
  ros::Time imageStamp(double t) const {
    auto it = image_stamps_.find(t);
    return it != image_stamps_.end() ? it->second : ros::Time(t);
  }

  EstimatorOptions options_;
  std::unique_ptr<EstimatorDriver> driver_;
  std::unique_ptr<TrajectoryWriter> writer_;
  std::mutex mutex_;
  boost::recursive_mutex reconfigure_mutex_;
  std::unique_ptr<dynamic_reconfigure::Server<EstimatorConfig>> reconfigure_;
  // Their images' stamps as received: messages stamped with an image's time
  // carry it to the nanosecond (a pose graph pairs them with the image by
  // stamp; through double seconds it moves by up to 0.1 us).
  std::map<double, ros::Time> image_stamps_;
  double last_keyframe_stamp_ = -1.0;
  double frustum_size_ = 0.4;
  bool deterministic_ = false;
  bool propagating_ = false;
  ros_adapter::KeyedThrottle imu_log_{2.0};
  EstimatorOutput last_;
  ImuDelta delta_;
  nav_msgs::Path path_;
  tf2_ros::TransformBroadcaster tf_;
  ros::Subscriber imu_sub_, init_sub_, restart_sub_;
  ros_adapter::FeatureInput features_;
  ros::Publisher odometry_pub_, imu_propagate_pub_, path_pub_, camera_pose_pub_, camera_visual_pub_, key_poses_pub_,
      point_cloud_pub_, history_cloud_pub_, keyframe_pose_pub_, keyframe_point_pub_, extrinsic_pub_, relo_pub_,
      td_pub_, reset_pub_;
};

}  // namespace td_vio

PLUGINLIB_EXPORT_CLASS(td_vio::EstimatorNodelet, nodelet::Nodelet)
