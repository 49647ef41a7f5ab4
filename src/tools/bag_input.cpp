#include "bag_input.h"

#include "td_vio/pipeline/ground_truth_gravity.h"
#include "td_vio/ros/feature_conversions.h"
#include "td_vio/ros/image_conversions.h"
#include "td_vio/ros/imu_conversions.h"

#include <rosbag/view.h>
#include <sensor_msgs/Image.h>
#include <sensor_msgs/Imu.h>
#include <sensor_msgs/PointCloud.h>

#include <cstdio>
#include <stdexcept>

namespace td_vio {

namespace {

const char kFeatureTopic[] = "/feature_tracker/feature";

bool endsWith(const std::string& s, const std::string& suffix) {
  return s.size() >= suffix.size() && s.compare(s.size() - suffix.size(), suffix.size(), suffix) == 0;
}

// One message as the estimator thread takes it: bag order, images tracked,
// bad messages marked.
Input readMessage(const rosbag::MessageInstance& m, const BagInput& in, FeatureTracker* tracker) {
  Input out;
  if (m.getTopic() == in.imu_topic) {
    sensor_msgs::Imu::ConstPtr imu = m.instantiate<sensor_msgs::Imu>();
    if (!imu) throw std::runtime_error("'" + in.imu_topic + "' holds " + m.getDataType() + ", expected sensor_msgs/Imu");
    out.kind = Input::kImu;
    out.imu = ros_adapter::fromRos(*imu);
  } else if (in.use_features) {
    sensor_msgs::PointCloud::ConstPtr cloud = m.instantiate<sensor_msgs::PointCloud>();
    if (!cloud)
      throw std::runtime_error("'" + in.frame_topic + "' holds " + m.getDataType() + ", expected sensor_msgs/PointCloud");
    out.stamp = cloud->header.stamp.toSec();
    try {
      out.frame = ros_adapter::fromPointCloud(*cloud);
      out.kind = Input::kFeatures;
    } catch (const std::invalid_argument& e) {
      out.kind = Input::kBadFeatures;
      out.error = e.what();
    }
  } else {
    sensor_msgs::Image::ConstPtr img = m.instantiate<sensor_msgs::Image>();
    if (!img) throw std::runtime_error("'" + in.frame_topic + "' holds " + m.getDataType() + ", expected sensor_msgs/Image");
    out.stamp = img->header.stamp.toSec();
    try {
      out.frame = tracker->track(ros_adapter::monoImage(img), out.stamp);
      out.kind = Input::kFrame;
    } catch (const ImageError& e) {
      out.kind = Input::kBadImage;
      out.error = e.what();
    }
  }
  return out;
}

}  // namespace

bool InputQueue::push(Input in) {
  std::unique_lock<std::mutex> lock(mutex_);
  not_full_.wait(lock, [&] { return queue_.size() < capacity_ || closed_; });
  if (closed_) return false;
  queue_.push_back(std::move(in));
  not_empty_.notify_one();
  return true;
}

Input InputQueue::pop() {
  std::unique_lock<std::mutex> lock(mutex_);
  not_empty_.wait(lock, [&] { return !queue_.empty(); });
  Input in = std::move(queue_.front());
  queue_.pop_front();
  not_full_.notify_one();
  return in;
}

void InputQueue::close() {
  std::lock_guard<std::mutex> lock(mutex_);
  closed_ = true;
  not_full_.notify_all();
}

void chooseTopics(const RunOptions& run, const std::string& imu_topic, const std::string& image_topic,
                  BagInput* in) {
  in->imu_topic = imu_topic;
  in->use_features = run.force_features || rosbag::View(in->bag, rosbag::TopicQuery(image_topic)).size() == 0;
  in->frame_topic = in->use_features ? kFeatureTopic : image_topic;
  in->imu_messages = rosbag::View(in->bag, rosbag::TopicQuery(imu_topic)).size();
  in->frame_messages = rosbag::View(in->bag, rosbag::TopicQuery(in->frame_topic)).size();
  if (in->imu_messages == 0) throw std::runtime_error(in->path + ": no messages on imu_topic '" + imu_topic + "'");
  if (in->frame_messages == 0) throw std::runtime_error(in->path + ": no messages on '" + in->frame_topic + "'");
}

std::vector<GroundTruthState> readGroundTruth(const std::string& path) {
  return endsWith(path, ".csv") ? readEurocGroundTruthCsv(path) : readTumTrajectory(path);
}

void alignGroundTruthWithGravity(rosbag::Bag& bag, const std::string& imu_topic, std::vector<GroundTruthState>* gt) {
  GroundTruthGravity gravity(*gt);
  for (const rosbag::MessageInstance& m : rosbag::View(bag, rosbag::TopicQuery(imu_topic))) {
    sensor_msgs::Imu::ConstPtr imu = m.instantiate<sensor_msgs::Imu>();
    if (imu) gravity.addImu(ros_adapter::fromRos(*imu));
  }
  const double tilt_deg = gravity.alignZUp(gt);
  if (tilt_deg > 0.0)
    std::printf("td_vio_run: ground truth frame is %.1f deg from gravity-aligned; rotating it (z up)\n", tilt_deg);
}

void readBag(const BagInput& in, const std::string& config_path, int plays, InputQueue* inputs,
             std::exception_ptr* error) {
  try {
    FeatureTracker tracker(TrackerOptions::load(config_path), loadCamera(config_path));
    rosbag::View view(in.bag, rosbag::TopicQuery(std::vector<std::string>{in.imu_topic, in.frame_topic}));
    for (int play = 0; play < plays; ++play) {
      for (const rosbag::MessageInstance& m : view)
        if (!inputs->push(readMessage(m, in, &tracker))) return;
      Input end_of_play;
      end_of_play.kind = Input::kEndOfPlay;
      if (!inputs->push(std::move(end_of_play))) return;
    }
  } catch (...) {
    *error = std::current_exception();
  }
  inputs->push(Input());  // kEnd
}

}  // namespace td_vio
