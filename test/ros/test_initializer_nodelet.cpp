// rostest: the InitializerNodelet in a manager, fed real IMU and real AprilGrid
// features with every image stamp 60 ms early (april_c+60.bag) as
// FeatureFrame and sensor_msgs/Imu; it must publish an initial state with td
// near +60 ms, and publish again after a reset request.
#include "td_vio/InitialStateMsg.h"
#include "td_vio/ros/feature_conversions.h"
#include "td_vio/ros/initial_state_conversions.h"

#include "wait_for.h"

#include <gtest/gtest.h>
#include <ros/ros.h>
#include <rosbag/bag.h>
#include <rosbag/view.h>
#include <sensor_msgs/Imu.h>
#include <std_msgs/Bool.h>

#include <fstream>
#include <functional>
#include <mutex>
#include <vector>

using namespace td_vio;
using ros_test::waitFor;

namespace {

const std::string kBag = TD_VIO_SOURCE_DIR "/../shared/data/euroc_imu_april/april_c+60.bag";

struct Stream {
  std::vector<sensor_msgs::Imu> imu;
  std::vector<TrackedFrame> frames;
};

}  // namespace

TEST(InitializerNodelet, InitialisesWithTheOffsetAndAgainAfterReset) {
  if (!std::ifstream(kBag)) GTEST_FAIL() << "shared data not found: " << kBag;
  Stream s;
  {
    rosbag::Bag bag(kBag, rosbag::bagmode::Read);
    for (const rosbag::MessageInstance& m : rosbag::View(bag, rosbag::TopicQuery("/imu0")))
      s.imu.push_back(*m.instantiate<sensor_msgs::Imu>());
  }
  s.frames = ros_adapter::readFeaturesFromBag(kBag, "/feature_tracker/feature");
  ASSERT_GT(s.frames.size(), 400u);

  ros::NodeHandle nh;
  std::mutex m;
  std::vector<InitialStateMsg::ConstPtr> got;
  auto sub = nh.subscribe<InitialStateMsg>("/initializer/initial_state", 10, [&](const InitialStateMsg::ConstPtr& msg) {
    std::lock_guard<std::mutex> lock(m);
    got.push_back(msg);
  });
  ros::Publisher imu_pub = nh.advertise<sensor_msgs::Imu>("/imu0", 5000);
  ros::Publisher frame_pub = nh.advertise<FeatureFrame>("/feature_tracker/feature_frame", 500);
  ros::Publisher reset_pub = nh.advertise<std_msgs::Bool>("/initializer/reset", 10);
  ros::AsyncSpinner spinner(1);
  spinner.start();
  ASSERT_TRUE(waitFor([&] {
    return imu_pub.getNumSubscribers() > 0 && frame_pub.getNumSubscribers() > 0 && reset_pub.getNumSubscribers() > 0 &&
           sub.getNumPublishers() > 0;
  }, 20.0));

  // Plays the image clock up to `until` in real time, IMU first.
  size_t next_imu = 0, next_frame = 0;
  auto play = [&](double until, const std::function<bool()>& stop) {
    while (next_frame < s.frames.size() && s.frames[next_frame].stamp < until && !stop()) {
      const TrackedFrame& f = s.frames[next_frame++];
      while (next_imu < s.imu.size() && s.imu[next_imu].header.stamp.toSec() <= f.stamp + 0.3)
        imu_pub.publish(s.imu[next_imu++]);
      std_msgs::Header h;
      h.stamp.fromSec(f.stamp);
      h.frame_id = "cam0";
      frame_pub.publish(FeatureFrame::ConstPtr(ros_adapter::toFeatureFrame(f, h)));
      ros::WallDuration(0.05).sleep();  // real time (20 Hz features)
    }
  };
  auto count = [&] {
    std::lock_guard<std::mutex> lock(m);
    return got.size();
  };
  const double t0 = s.frames.front().stamp;
  play(t0 + 10.0, [&] { return count() >= 1; });
  ASSERT_TRUE(waitFor([&] { return count() >= 1; }, 10.0)) << "no initial state within 10 s of data";
  InitialStateMsg::ConstPtr first;
  {
    std::lock_guard<std::mutex> lock(m);
    first = got[0];
  }
  const InitialState st = ros_adapter::fromInitialStateMsg(*first);
  // Same goals as the core test on this bag: td within 10 ms, window of K frames.
  EXPECT_NEAR(st.td, 0.060, 0.010);
  // The offset search saw the offset: its own sigma (2-6 ms), not the wide prior of an unseen one.
  EXPECT_GE(st.td_sigma, 0.002);
  EXPECT_LT(st.td_sigma, 0.02);
  EXPECT_EQ(st.states.size(), 11u);
  EXPECT_GT(st.scale, 0.0);
  EXPECT_GT(st.p_w_f.size(), 20u);
  EXPECT_EQ(first->header.frame_id, "world");
  EXPECT_DOUBLE_EQ(first->header.stamp.toSec(), st.stamps.back());
  EXPECT_LT(st.stamps.back() - t0, 5.0);

  // Initialised: more data changes nothing until a reset.
  const double t_first = st.stamps.back();
  play(t_first + 3.0, [] { return false; });
  ros::WallDuration(0.5).sleep();
  EXPECT_EQ(count(), 1u);
  std_msgs::Bool reset;
  reset.data = true;
  reset_pub.publish(reset);
  ros::WallDuration(0.3).sleep();
  play(t_first + 13.0, [&] { return count() >= 2; });
  ASSERT_TRUE(waitFor([&] { return count() >= 2; }, 10.0)) << "no initial state after the reset";
  std::lock_guard<std::mutex> lock(m);
  const InitialState again = ros_adapter::fromInitialStateMsg(*got[1]);
  EXPECT_GT(again.stamps.front(), t_first);  // a new window, after the reset
  EXPECT_NEAR(again.td, 0.060, 0.010);
}

int main(int argc, char** argv) {
  ::testing::InitGoogleTest(&argc, argv);
  ros::init(argc, argv, "test_initializer_nodelet");
  return RUN_ALL_TESTS();
}
