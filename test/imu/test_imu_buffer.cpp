// Input checks and interval extraction of the IMU buffer.
#include "td_vio/imu/imu_buffer.h"

#include <gtest/gtest.h>

#include <limits>

using namespace td_vio;
using Eigen::Vector3d;

namespace {
ImuSample at(double t, double value = 0.0) {
  return ImuSample{t, Vector3d(value, 0.0, 9.81), Vector3d(0.0, value, 0.0)};
}
}  // namespace

TEST(ImuBuffer, ReportsOrderDuplicatesNonFiniteAndGaps) {
  ImuBuffer buffer(0.1);
  EXPECT_EQ(buffer.push(at(1.000)), ImuPushResult::kAccepted);
  EXPECT_EQ(buffer.push(at(1.005)), ImuPushResult::kAccepted);
  EXPECT_EQ(buffer.push(at(1.005)), ImuPushResult::kRejectedDuplicate);
  EXPECT_EQ(buffer.push(at(1.002)), ImuPushResult::kRejectedOutOfOrder);
  ImuSample nan = at(1.010);
  nan.gyr.y() = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(buffer.push(nan), ImuPushResult::kRejectedNonFinite);
  ImuSample inf = at(std::numeric_limits<double>::infinity());
  EXPECT_EQ(buffer.push(inf), ImuPushResult::kRejectedNonFinite);
  EXPECT_EQ(buffer.push(at(1.600)), ImuPushResult::kAcceptedAfterGap);
  EXPECT_EQ(buffer.size(), 3u);  // rejected readings are not stored
  EXPECT_STREQ(toString(ImuPushResult::kRejectedOutOfOrder), "rejected: out of order");
}

TEST(ImuBuffer, BetweenInterpolatesBothEnds) {
  ImuBuffer buffer;
  for (int i = 0; i <= 20; ++i) buffer.push(at(i * 0.005, i));
  const std::vector<ImuSample> s = buffer.between(0.0123, 0.0301);
  ASSERT_EQ(s.size(), 6u);  // 0.0123, 0.015, 0.020, 0.025, 0.030, 0.0301
  EXPECT_DOUBLE_EQ(s.front().t, 0.0123);
  EXPECT_NEAR(s.front().acc.x(), 0.0123 / 0.005, 1e-12);
  EXPECT_DOUBLE_EQ(s.back().t, 0.0301);
  EXPECT_NEAR(s.back().gyr.y(), 0.0301 / 0.005, 1e-12);
  EXPECT_DOUBLE_EQ(s[1].t, 0.015);
  EXPECT_THROW(buffer.between(0.05, 0.2), std::out_of_range);
  EXPECT_THROW(buffer.between(0.05, 0.04), std::invalid_argument);
}

TEST(ImuBuffer, AroundCoversTheSpanAndDropBeforeKeepsOneReading) {
  ImuBuffer buffer;
  for (int i = 0; i <= 200; ++i) buffer.push(at(i * 0.005));
  const std::vector<ImuSample> s = buffer.around(0.5012, 0.2);
  EXPECT_LE(s.front().t, 0.3012);
  EXPECT_GE(s.back().t, 0.7012);
  EXPECT_GT(s.front().t, 0.3012 - 0.005);
  EXPECT_THROW(buffer.around(0.9, 0.2), std::out_of_range);
  buffer.dropBefore(0.5012);
  EXPECT_DOUBLE_EQ(buffer.front().t, 0.5);
  EXPECT_NO_THROW(buffer.interpolate(0.5012));
}
