// The ROS adapter reads real IMU messages from the EuRoC calibration bag.
#include "td_vio/ros/imu_conversions.h"

#include <gtest/gtest.h>

#include <fstream>

using namespace td_vio;

TEST(ImuConversions, FromRosKeepsStampAndAxes) {
  sensor_msgs::Imu msg;
  msg.header.stamp = ros::Time(1403715273, 262142976);
  msg.linear_acceleration.x = 1.0;
  msg.linear_acceleration.y = 2.0;
  msg.linear_acceleration.z = 3.0;
  msg.angular_velocity.x = 0.1;
  msg.angular_velocity.y = 0.2;
  msg.angular_velocity.z = 0.3;
  const ImuSample s = ros_adapter::fromRos(msg);
  EXPECT_NEAR(s.t, 1403715273.262142976, 1e-6);
  EXPECT_EQ(s.acc, Eigen::Vector3d(1.0, 2.0, 3.0));
  EXPECT_EQ(s.gyr, Eigen::Vector3d(0.1, 0.2, 0.3));
}

TEST(ImuConversions, ReadsTheRealCalibrationBag) {
  const std::string bag = TD_VIO_SOURCE_DIR "/../shared/data/euroc_imu_april/april_c0.bag";
  if (!std::ifstream(bag)) GTEST_FAIL() << "shared EuRoC data not found at " << bag;
  const auto imu = ros_adapter::readImuFromBag(bag, "/imu0");
  // 71.6 s at 200 Hz.
  EXPECT_GT(imu.size(), 14000u);
  EXPECT_NEAR((imu.size() - 1) / (imu.back().t - imu.front().t), 200.0, 1.0);
  for (size_t i = 1; i < imu.size(); ++i) ASSERT_GT(imu[i].t, imu[i - 1].t);
  EXPECT_THROW(ros_adapter::readImuFromBag(bag, "/no_such_topic"), std::runtime_error);
  EXPECT_THROW(ros_adapter::readImuFromBag(bag, "/feature_tracker/feature"), std::runtime_error);
  EXPECT_THROW(ros_adapter::readImuFromBag("/nonexistent.bag", "/imu0"), std::runtime_error);
}
