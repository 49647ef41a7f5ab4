// EuRoC ASL csv readers on the real V1_01_easy data shipped with td_vio, and on bad files.
#include "td_vio/io/euroc_csv.h"

#include <gtest/gtest.h>

#include <fstream>

using namespace td_vio;

TEST(EurocCsv, ReadsRealImuAndGroundTruth) {
  const auto imu = readEurocImuCsv(TD_VIO_TEST_DATA "/euroc_v1_01/imu0.csv");
  ASSERT_EQ(imu.size(), 29120u);
  EXPECT_NEAR(imu.back().t - imu.front().t, 145.6, 0.01);
  // First row of V1_01_easy imu0/data.csv.
  EXPECT_NEAR(imu.front().t, 1403715273.262143, 1e-6);
  EXPECT_DOUBLE_EQ(imu.front().acc.x(), 9.0874956666666655);
  EXPECT_DOUBLE_EQ(imu.front().gyr.z(), 0.07749261878854824);
  // At rest the accelerometer reads about |g|.
  EXPECT_NEAR(imu.front().acc.norm(), 9.81, 0.1);

  const auto gt = readEurocGroundTruthCsv(TD_VIO_TEST_DATA "/euroc_v1_01/state_groundtruth.csv");
  ASSERT_EQ(gt.size(), 2895u);
  EXPECT_NEAR(gt.front().x.p_w_b.x(), 0.878895, 1e-9);
  EXPECT_NEAR(gt.front().x.q_w_b.w(), 0.069433, 1e-3);
  EXPECT_NEAR(gt.front().x.ba.y(), 0.0659796, 1e-9);
}

TEST(EurocCsv, BadRowsNameFileAndLine) {
  const std::string path = ::testing::TempDir() + "bad_imu.csv";
  std::ofstream(path) << "#timestamp,wx,wy,wz,ax,ay,az\n"
                         "1000,0,0,0,0,0,9.8\n"
                         "2000,0,0,0,0,nan,9.8\n";
  try {
    readEurocImuCsv(path);
    FAIL() << "expected DataError";
  } catch (const DataError& e) {
    EXPECT_NE(std::string(e.what()).find(path + ":3"), std::string::npos) << e.what();
  }
  std::ofstream(path) << "1000,0,0,0,0,0,9.8\n900,0,0,0,0,0,9.8\n";
  EXPECT_THROW(readEurocImuCsv(path), DataError);
  std::ofstream(path) << "1000,0,0,0,0,9.8\n";
  EXPECT_THROW(readEurocImuCsv(path), DataError);
  EXPECT_THROW(readEurocImuCsv("/nonexistent/imu.csv"), DataError);
}

TEST(EurocCsv, SimulatorTdCsv) {
  const std::string path = ::testing::TempDir() + "td.csv";
  std::ofstream(path) << "#frame,stamp_ns,t_first_row_ns,t_mid_row_ns,td_s\n"
                         "0,1000,61000,76000,0.060\n1,51000,111000,126000,0.060\n";
  const auto f = readSimulatorTdCsv(path);
  ASSERT_EQ(f.size(), 2u);
  EXPECT_EQ(f[1].stamp_ns, 51000);
  EXPECT_EQ(f[1].mid_row_ns, 126000);
  EXPECT_DOUBLE_EQ(f[0].td, 0.060);
  std::ofstream(path) << "0,1000,oops\n";
  EXPECT_THROW(readSimulatorTdCsv(path), DataError);
}
