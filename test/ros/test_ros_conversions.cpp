// Image and feature message conversions of the ROS adapter.
#include "td_vio/ros/feature_conversions.h"
#include "td_vio/ros/image_conversions.h"

#include <gtest/gtest.h>
#include <sensor_msgs/image_encodings.h>

#include <limits>

using namespace td_vio;

namespace {

sensor_msgs::ImagePtr image(const std::string& encoding, int w, int h, int channels, uint8_t value) {
  sensor_msgs::ImagePtr m(new sensor_msgs::Image);
  m->encoding = encoding;
  m->width = w;
  m->height = h;
  m->step = w * channels;
  m->data.assign(static_cast<size_t>(m->step) * h, value);
  return m;
}

TrackedFrame sampleFrame() {
  TrackedFrame f;
  f.stamp = 12.5;
  for (int i = 0; i < 4; ++i) {
    f.ids.push_back(10 + i);
    f.xy.emplace_back(0.1 * i, -0.05 * i);
    f.uv.emplace_back(100.0 + i, 200.0 - i);
    f.velocity.emplace_back(0.01 * i, 0.02);
    f.track_len.push_back(i == 0 ? 1 : 3 + i);  // feature 10 is new
  }
  return f;
}

}  // namespace

TEST(ImageConversions, MonoIsSharedColourConvertedOthersRejected) {
  const auto mono = image("mono8", 752, 480, 1, 77);
  const cv::Mat m = ros_adapter::monoImage(mono);
  EXPECT_EQ(m.data, mono->data.data());  // no copy
  EXPECT_EQ(m.type(), CV_8UC1);
  EXPECT_EQ(ros_adapter::monoImage(image("8UC1", 752, 480, 1, 5)).at<uint8_t>(3, 3), 5);

  auto rgb = image("rgb8", 752, 480, 3, 0);
  for (size_t i = 0; i < rgb->data.size(); i += 3) rgb->data[i] = 255;  // pure red
  const cv::Mat g = ros_adapter::monoImage(rgb);
  EXPECT_EQ(g.type(), CV_8UC1);
  EXPECT_EQ(g.at<uint8_t>(10, 10), 76);  // 0.299 * 255
  auto bgr = image("bgr8", 752, 480, 3, 0);
  for (size_t i = 0; i < bgr->data.size(); i += 3) bgr->data[i] = 255;  // pure blue
  EXPECT_EQ(ros_adapter::monoImage(bgr).at<uint8_t>(10, 10), 29);  // 0.114 * 255

  try {
    ros_adapter::monoImage(image("mono16", 752, 480, 2, 0));
    FAIL();
  } catch (const ImageError& e) {
    EXPECT_NE(std::string(e.what()).find("'mono16'"), std::string::npos) << e.what();
  }
  EXPECT_THROW(ros_adapter::monoImage(image("32FC1", 752, 480, 4, 0)), ImageError);
  auto truncated = image("mono8", 752, 480, 1, 0);
  truncated->data.resize(1000);
  EXPECT_THROW(ros_adapter::monoImage(truncated), ImageError);
  auto bad_step = image("bgr8", 752, 480, 3, 0);
  bad_step->step = 752;
  EXPECT_THROW(ros_adapter::monoImage(bad_step), ImageError);
}

TEST(FeatureConversions, PointCloudHasTheVinsMonoLayout) {
  std_msgs::Header h;
  h.stamp = ros::Time(12.5);
  h.frame_id = "cam0";
  const auto cloud = ros_adapter::toPointCloud(sampleFrame(), h);
  EXPECT_EQ(cloud->header.frame_id, "world");
  EXPECT_EQ(cloud->header.stamp, h.stamp);
  ASSERT_EQ(cloud->points.size(), 3u);  // the new feature is left out
  ASSERT_EQ(cloud->channels.size(), 5u);
  EXPECT_EQ(cloud->channels[0].values[0], 11.0f);
  EXPECT_FLOAT_EQ(cloud->points[0].x, 0.1f);
  EXPECT_EQ(cloud->points[0].z, 1.0f);
  EXPECT_FLOAT_EQ(cloud->channels[1].values[0], 101.0f);
  EXPECT_FLOAT_EQ(cloud->channels[2].values[0], 199.0f);
  EXPECT_FLOAT_EQ(cloud->channels[3].values[2], 0.03f);
  EXPECT_FLOAT_EQ(cloud->channels[4].values[2], 0.02f);

  const TrackedFrame back = ros_adapter::fromPointCloud(*cloud);
  ASSERT_EQ(back.size(), 3u);
  EXPECT_EQ(back.ids[1], 12);
  EXPECT_NEAR(back.xy[1].x(), 0.2, 1e-7);
  EXPECT_NEAR(back.stamp, 12.5, 1e-9);
}

TEST(FeatureConversions, MalformedPointCloudsAreRejected) {
  std_msgs::Header h;
  auto cloud = ros_adapter::toPointCloud(sampleFrame(), h);
  auto missing = *cloud;
  missing.channels.resize(3);
  EXPECT_THROW(ros_adapter::fromPointCloud(missing), std::invalid_argument);
  auto short_channel = *cloud;
  short_channel.channels[2].values.pop_back();
  EXPECT_THROW(ros_adapter::fromPointCloud(short_channel), std::invalid_argument);
  auto nan = *cloud;
  nan.points[1].y = std::numeric_limits<float>::quiet_NaN();
  try {
    ros_adapter::fromPointCloud(nan);
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("point 1"), std::string::npos) << e.what();
  }
}

TEST(FeatureConversions, FeatureFrameRoundTrip) {
  std_msgs::Header h;
  h.stamp = ros::Time(12.5);
  TrackedFrame f = sampleFrame();
  f.restart = true;
  const auto msg = ros_adapter::toFeatureFrame(f, h);
  ASSERT_EQ(msg->ids.size(), 4u);
  EXPECT_TRUE(msg->restart);
  const TrackedFrame back = ros_adapter::fromFeatureFrame(*msg);
  ASSERT_EQ(back.size(), 4u);
  for (size_t i = 0; i < 4; ++i) {
    EXPECT_EQ(back.ids[i], f.ids[i]);
    EXPECT_EQ(back.track_len[i], f.track_len[i]);
    EXPECT_DOUBLE_EQ(back.xy[i].x(), f.xy[i].x());
    EXPECT_DOUBLE_EQ(back.velocity[i].y(), f.velocity[i].y());
  }
  FeatureFrame bad = *msg;
  bad.u.pop_back();
  EXPECT_THROW(ros_adapter::fromFeatureFrame(bad), std::invalid_argument);
}
