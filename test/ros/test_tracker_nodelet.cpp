// rostest: the FeatureTrackerNodelet in a manager, fed real EuRoC frames,
// including bad images, colour images and a stream jump.
#include "td_vio/FeatureFrame.h"
#include "td_vio/io/euroc_csv.h"

#include <cv_bridge/cv_bridge.h>
#include "wait_for.h"

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <ros/ros.h>
#include <sensor_msgs/Image.h>
#include <sensor_msgs/PointCloud.h>
#include <std_msgs/Bool.h>
#include <std_msgs/String.h>

#include <map>
#include <mutex>
#include <sstream>

using namespace td_vio;
using ros_test::waitFor;

namespace {

struct Received {
  std::mutex m;
  std::map<uint64_t, uint64_t> address_a, address_b;  // stamp_ns -> address
  std::map<uint64_t, FeatureFrame> frames;            // serialised copies, for content
  std::map<uint64_t, sensor_msgs::PointCloud> clouds;
  int images = 0, restarts = 0;
  std::string image_encoding;
  int image_width = 0;
};

void parseAddress(const std_msgs::String& s, std::map<uint64_t, uint64_t>* out, std::mutex* m) {
  std::istringstream in(s.data);
  uint64_t stamp, address;
  in >> stamp >> address;
  std::lock_guard<std::mutex> lock(*m);
  (*out)[stamp] = address;
}

}  // namespace

TEST(TrackerNodelet, ZeroCopyVinsOutputsBadInputAndRestart) {
  ros::NodeHandle nh;
  Received r;
  auto sa = nh.subscribe<std_msgs::String>("/probe_a/address", 1000,
                                           [&](const std_msgs::String::ConstPtr& s) { parseAddress(*s, &r.address_a, &r.m); });
  auto sb = nh.subscribe<std_msgs::String>("/probe_b/address", 1000,
                                           [&](const std_msgs::String::ConstPtr& s) { parseAddress(*s, &r.address_b, &r.m); });
  auto sf = nh.subscribe<FeatureFrame>("/feature_tracker/feature_frame", 1000, [&](const FeatureFrame::ConstPtr& f) {
    std::lock_guard<std::mutex> lock(r.m);
    r.frames[f->header.stamp.toNSec()] = *f;
  });
  auto sc = nh.subscribe<sensor_msgs::PointCloud>("/feature_tracker/feature", 1000,
                                                  [&](const sensor_msgs::PointCloud::ConstPtr& c) {
                                                    std::lock_guard<std::mutex> lock(r.m);
                                                    r.clouds[c->header.stamp.toNSec()] = *c;
                                                  });
  auto si = nh.subscribe<sensor_msgs::Image>("/feature_tracker/feature_img", 100, [&](const sensor_msgs::Image::ConstPtr& i) {
    std::lock_guard<std::mutex> lock(r.m);
    ++r.images;
    r.image_encoding = i->encoding;
    r.image_width = i->width;
  });
  auto sr = nh.subscribe<std_msgs::Bool>("/feature_tracker/restart", 10, [&](const std_msgs::Bool::ConstPtr& b) {
    std::lock_guard<std::mutex> lock(r.m);
    r.restarts += b->data;
  });
  ros::Publisher pub = nh.advertise<sensor_msgs::Image>("/cam0/image_raw", 200);
  ros::AsyncSpinner spinner(2);
  spinner.start();
  ASSERT_TRUE(waitFor([&] { return pub.getNumSubscribers() > 0 && sa.getNumPublishers() > 0 &&
                                   sb.getNumPublishers() > 0 && sc.getNumPublishers() > 0; }, 30.0));
  ros::WallDuration(0.5).sleep();

  const auto list = readEurocImageCsv(TD_VIO_SOURCE_DIR "/../shared/data/euroc_v101_micro/mav0/cam0/data.csv");
  auto send = [&](const cv::Mat& img, const std::string& encoding, uint64_t stamp_ns) {
    std_msgs::Header h;
    h.stamp.fromNSec(stamp_ns);
    h.frame_id = "cam0";
    pub.publish(cv_bridge::CvImage(h, encoding, img).toImageMsg());
    ros::WallDuration(0.01).sleep();
  };
  // Bad input first: wrong encoding and wrong size are dropped, the nodelet goes on.
  send(cv::Mat(480, 752, CV_16UC1, cv::Scalar(1000)), "mono16", list[0].stamp_ns - 100000000);
  send(cv::Mat(240, 320, CV_8UC1, cv::Scalar(0)), "mono8", list[0].stamp_ns - 50000000);
  for (size_t i = 0; i < list.size(); ++i) {
    cv::Mat img = cv::imread(list[i].path, cv::IMREAD_GRAYSCALE);
    ASSERT_FALSE(img.empty());
    if (i >= 40 && i < 50) {  // colour input is converted
      cv::Mat bgr;
      cv::cvtColor(img, bgr, cv::COLOR_GRAY2BGR);
      send(bgr, "bgr8", list[i].stamp_ns);
    } else {
      send(img, "mono8", list[i].stamp_ns);
    }
  }
  const uint64_t last_stamp = list.back().stamp_ns;
  ASSERT_TRUE(waitFor([&] {
    std::lock_guard<std::mutex> lock(r.m);
    return r.address_a.count(last_stamp) && r.address_b.count(last_stamp) && r.frames.count(last_stamp);
  }, 30.0)) << "the last frame did not arrive";

  {
    std::lock_guard<std::mutex> lock(r.m);
    // freq 10 on 20 Hz input: about half the frames are published, none of the bad ones.
    EXPECT_NEAR(r.frames.size(), 48u, 3u);
    EXPECT_EQ(r.frames.begin()->first, list[0].stamp_ns);
    // Zero copy: both probes in the manager got the very same message object.
    int compared = 0;
    for (const auto& [stamp, address] : r.address_a) {
      ASSERT_TRUE(r.address_b.count(stamp));
      EXPECT_EQ(address, r.address_b[stamp]) << "stamp " << stamp;
      ++compared;
    }
    EXPECT_EQ(compared, static_cast<int>(r.frames.size()));
    // VINS-Mono layout; the first frame yields no cloud.
    EXPECT_EQ(r.clouds.size(), r.frames.size() - 1);
    EXPECT_EQ(r.clouds.count(list[0].stamp_ns), 0u);
    for (const auto& [stamp, cloud] : r.clouds) {
      ASSERT_EQ(cloud.channels.size(), 5u);
      EXPECT_EQ(cloud.header.frame_id, "world");
      const FeatureFrame& f = r.frames.at(stamp);
      size_t tracked = 0;
      for (size_t k = 0; k < f.ids.size(); ++k) tracked += f.track_len[k] >= 2;
      ASSERT_EQ(cloud.points.size(), tracked);
      for (size_t k = 0; k < cloud.points.size(); ++k) {
        EXPECT_EQ(cloud.points[k].z, 1.0f);
        for (const auto& ch : cloud.channels) ASSERT_EQ(ch.values.size(), cloud.points.size());
      }
    }
    // Tracks continued through the colour frames: the last frame still has long tracks.
    const FeatureFrame& last = r.frames.at(last_stamp);
    size_t long_tracks = 0;
    for (uint32_t len : last.track_len) long_tracks += len >= 90;
    EXPECT_GE(long_tracks, 120u);
    EXPECT_GT(r.images, 0);
    EXPECT_EQ(r.image_encoding, "bgr8");
    EXPECT_EQ(r.image_width, 752);
    EXPECT_EQ(r.restarts, 0);
  }

  // Time going backwards restarts tracking and is announced.
  send(cv::imread(list[0].path, cv::IMREAD_GRAYSCALE), "mono8", list[10].stamp_ns);
  EXPECT_TRUE(waitFor([&] {
    std::lock_guard<std::mutex> lock(r.m);
    return r.restarts == 1;
  }, 10.0));
}

int main(int argc, char** argv) {
  ::testing::InitGoogleTest(&argc, argv);
  ros::init(argc, argv, "test_tracker_nodelet");
  return RUN_ALL_TESTS();
}
