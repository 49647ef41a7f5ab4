#pragma once
// Shared helpers of the initialiser tests: the simulator renders the tests read
// and ground-truth camera poses.
#include "td_vio/imu/imu_buffer.h"
#include "td_vio/initialization/evaluation.h"

#include <gtest/gtest.h>

#include <fstream>
#include <string>
#include <vector>

namespace td_vio {
namespace init_test {

// Rendered at test-build time from test/initialization/<name>.yaml.
inline std::string simDir(const std::string& name) { return std::string(TD_VIO_SIM_DATA) + "/" + name; }

inline std::vector<double> imageStamps(const std::string& dir) {
  std::vector<double> t;
  for (const auto& e : readEurocImageCsv(dir + "/mav0/cam0/data.csv")) t.push_back(e.stamp_ns * 1e-9);
  return t;
}

inline ImuBuffer loadImu(const std::string& dir) {
  ImuBuffer b;
  for (const auto& s : readEurocImuCsv(dir + "/mav0/imu0/data.csv")) b.push(s);
  return b;
}

}  // namespace init_test
}  // namespace td_vio
