#pragma once
// Readers for the EuRoC ASL folder layout (mav0/imu0/data.csv and
// mav0/state_groundtruth_estimate0/data.csv). Stamps are integer nanoseconds
// in the files and seconds here.

#include "td_vio/imu/imu_types.h"

#include <stdexcept>
#include <string>
#include <vector>

namespace td_vio {

class DataError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

struct GroundTruthState {
  double t = 0.0;
  NavState x;
};

struct ImageEntry {
  long long stamp_ns = 0;
  std::string path;  // absolute or relative to the working directory
};

// mav0/cam0/data.csv: #timestamp [ns], filename; paths resolved against the
// data/ folder beside the csv.
std::vector<ImageEntry> readEurocImageCsv(const std::string& path);

// #timestamp [ns], w_x, w_y, w_z [rad/s], a_x, a_y, a_z [m/s^2]
std::vector<ImuSample> readEurocImuCsv(const std::string& path);

// #timestamp, p_x, p_y, p_z, q_w, q_x, q_y, q_z, v_x, v_y, v_z,
// bw_x, bw_y, bw_z, ba_x, ba_y, ba_z
std::vector<GroundTruthState> readEurocGroundTruthCsv(const std::string& path);

// TUM trajectory (t x y z qx qy qz qw). Velocity by central differences of
// the positions; biases zero (TUM carries none).
std::vector<GroundTruthState> readTumTrajectory(const std::string& path);

// td.csv of td_vio's simulator: per frame the recorded stamp, the true
// first-row and middle-row times, and the true td.
struct SimulatedFrameTime {
  long long stamp_ns = 0, first_row_ns = 0, mid_row_ns = 0;
  double td = 0.0;
};
std::vector<SimulatedFrameTime> readSimulatorTdCsv(const std::string& path);

// Ground-truth state at t by interpolation (linear, slerp); false outside.
bool interpolateGroundTruth(const std::vector<GroundTruthState>& gt, double t, NavState* x);

}  // namespace td_vio
