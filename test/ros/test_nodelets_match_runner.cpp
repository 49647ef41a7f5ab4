// rostest: one recorded stream (real IMU and real AprilGrid features with
// every image stamp 60 ms early: the first 20 s of april_c+60.bag) through
// the initialiser and estimator nodelets in a manager, and through the
// offline composition that td_vio_run drives (Pipeline) in this process. Both
// run the one driver (EstimatorDriver, InitializerFeed) with iteration limits
// only (~deterministic), so the estimates must be the same to the bit.
#include "td_vio/FeatureFrame.h"
#include "td_vio/pipeline/pipeline.h"
#include "td_vio/ros/feature_conversions.h"
#include "td_vio/ros/imu_conversions.h"
#include "td_vio/ros/initial_state_conversions.h"

#include "wait_for.h"

#include <gtest/gtest.h>
#include <nav_msgs/Odometry.h>
#include <ros/ros.h>
#include <rosbag/bag.h>
#include <rosbag/view.h>
#include <sensor_msgs/Imu.h>

#include <fstream>
#include <functional>
#include <mutex>
#include <vector>

using namespace td_vio;
using ros_test::waitFor;

namespace {

const std::string kBag = TD_VIO_SOURCE_DIR "/../shared/data/euroc_imu_april/april_c+60.bag";
constexpr double kSpan = 20.0;  // [s] of the bag played

// The stream in the order both compositions get it: before each frame the
// IMU up to 0.3 s past it (as a bag holds them, IMU a little ahead).
struct Input {
  bool is_frame = false;
  sensor_msgs::Imu imu;
  FeatureFrame::ConstPtr frame;
};

std::vector<Input> loadStream() {
  std::vector<sensor_msgs::Imu> imu;
  {
    rosbag::Bag bag(kBag, rosbag::bagmode::Read);
    for (const rosbag::MessageInstance& m : rosbag::View(bag, rosbag::TopicQuery("/imu0")))
      imu.push_back(*m.instantiate<sensor_msgs::Imu>());
  }
  const std::vector<TrackedFrame> frames = ros_adapter::readFeaturesFromBag(kBag, "/feature_tracker/feature");
  std::vector<Input> stream;
  size_t next_imu = 0;
  for (const TrackedFrame& f : frames) {
    if (f.stamp > frames.front().stamp + kSpan) break;
    for (; next_imu < imu.size() && imu[next_imu].header.stamp.toSec() <= f.stamp + 0.3; ++next_imu)
      stream.push_back(Input{false, imu[next_imu], nullptr});
    std_msgs::Header h;
    h.stamp.fromSec(f.stamp);
    h.frame_id = "cam0";
    stream.push_back(Input{true, {}, ros_adapter::toFeatureFrame(f, h)});
  }
  return stream;
}

struct Estimate {
  ros::Time stamp;
  Eigen::Vector3d p, v;
  Eigen::Quaterniond q;
};

std::vector<Estimate> runOffline(const std::string& config, const std::vector<Input>& stream) {
  Pipeline pipeline(config);
  EstimatorOptions eo = EstimatorOptions::load(config);
  eo.setDeterministic();
  pipeline.setEstimatorOptions(eo);
  pipeline.setInitializer(visualInertialInitializer(InitializerOptions::load(config)));
  std::vector<Estimate> estimates;
  for (const Input& in : stream) {
    if (!in.is_frame) {
      pipeline.addImu(ros_adapter::fromRos(in.imu));
      continue;
    }
    // The frame as the nodelets receive it: through the message.
    pipeline.addFeatures(ros_adapter::fromFeatureFrame(*in.frame));
    for (const EstimatorOutput& o : pipeline.poll()) {
      Estimate e;
      e.stamp.fromSec(o.t_corrected);
      e.p = o.p_w_b_corrected;
      e.q = o.q_w_b_corrected.normalized();  // as the odometry message carries it
      e.v = o.v_w_b_corrected;
      estimates.push_back(e);
    }
  }
  return estimates;
}

}  // namespace

TEST(NodeletsMatchRunner, SameEstimatesToTheBit) {
  if (!std::ifstream(kBag)) GTEST_FAIL() << "shared data not found: " << kBag;
  ros::NodeHandle pnh("~");
  std::string config;
  ASSERT_TRUE(pnh.getParam("config_file", config)) << "~config_file not set";
  const std::vector<Input> stream = loadStream();
  const std::vector<Estimate> offline = runOffline(config, stream);
  // 20 s at 20 Hz with a start about 2.5 s in.
  ASSERT_GT(offline.size(), 300u);

  ros::NodeHandle nh;
  std::mutex m;
  std::vector<Estimate> live;
  auto sub = nh.subscribe<nav_msgs::Odometry>(
      "/estimator/odometry", 2000, [&](const nav_msgs::Odometry::ConstPtr& msg) {
        const auto& pose = msg->pose.pose;
        const auto& v = msg->twist.twist.linear;
        std::lock_guard<std::mutex> lock(m);
        live.push_back(Estimate{msg->header.stamp, Eigen::Vector3d(pose.position.x, pose.position.y, pose.position.z),
                                Eigen::Vector3d(v.x, v.y, v.z),
                                Eigen::Quaterniond(pose.orientation.w, pose.orientation.x, pose.orientation.y,
                                                   pose.orientation.z)});
      });
  ros::Publisher imu_pub = nh.advertise<sensor_msgs::Imu>("/imu0", 5000);
  ros::Publisher frame_pub = nh.advertise<FeatureFrame>("/feature_tracker/feature_frame", 500);
  ros::AsyncSpinner spinner(1);
  spinner.start();
  // One connection per process: the manager's, for both nodelets.
  ASSERT_TRUE(waitFor([&] {
    return imu_pub.getNumSubscribers() > 0 && frame_pub.getNumSubscribers() > 0 && sub.getNumPublishers() > 0;
  }, 20.0));
  ros::WallDuration(1.0).sleep();  // both nodelets loaded
  for (const Input& in : stream) {
    if (!in.is_frame) {
      imu_pub.publish(in.imu);
      continue;
    }
    frame_pub.publish(in.frame);
    ros::WallDuration(0.05).sleep();  // real time (20 Hz features)
  }
  auto count = [&] {
    std::lock_guard<std::mutex> lock(m);
    return live.size();
  };
  waitFor([&] { return count() >= offline.size(); }, 20.0);
  ros::WallDuration(1.0).sleep();  // nothing more may come

  std::lock_guard<std::mutex> lock(m);
  ASSERT_EQ(live.size(), offline.size());
  size_t same = 0, named = 0;
  for (size_t i = 0; i < live.size(); ++i) {
    const Estimate &a = live[i], &b = offline[i];
    const bool equal = a.stamp == b.stamp && a.p == b.p && a.v == b.v && a.q.coeffs() == b.q.coeffs();
    if (!equal && named++ < 3)
      ADD_FAILURE() << "estimate " << i << " at " << b.stamp << " (nodelets " << a.stamp << "): position "
                    << (a.p - b.p).norm() << " m, velocity " << (a.v - b.v).norm() << " m/s, rotation "
                    << a.q.angularDistance(b.q) << " rad apart";
    same += equal;
  }
  EXPECT_EQ(same, live.size()) << "estimates that differ between the nodelets and the offline composition";
  std::printf("nodelets and offline composition: %zu of %zu estimates identical, first at %.3f\n", same, live.size(),
              offline.front().stamp.toSec());
}

int main(int argc, char** argv) {
  ::testing::InitGoogleTest(&argc, argv);
  ros::init(argc, argv, "test_nodelets_match_runner");
  return RUN_ALL_TESTS();
}
