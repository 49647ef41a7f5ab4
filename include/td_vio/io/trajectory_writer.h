#pragma once
// The estimator's output files, shared by the offline runner and the ROS
// estimator: VINS-Mono's vins_result_no_loop.csv, a TUM trajectory for evo,
// td_k and biases per frame, and per-frame timing. ROS-free.
//
// Every row is stamped with the corrected image time t_k + td_k (IMU clock),
// where the written pose is; VINS-Mono writes the recorded stamp instead.

#include "td_vio/estimator/estimator.h"

#include <fstream>
#include <string>

namespace td_vio {

// What a long run watches for growth, written beside each frame's timing
// (with the process's resident memory).
struct RunHealth {
  size_t imu_buffered = 0;   // IMU readings the estimator holds
  size_t frames_queued = 0;  // frames waiting for IMU or initialisation
};

// Resident set size of this process [MB] (Linux /proc/self/statm); NaN
// where it cannot be read.
double residentMemoryMb();

class TrajectoryWriter {
 public:
  // Creates `dir` (and its parents) when missing; a leading ~ is the home
  // directory; std::runtime_error naming
  // the path when it cannot be created or a file cannot be opened.
  explicit TrajectoryWriter(const std::string& dir);

  // Appends one frame to every file and flushes, so that a run stopped by a
  // signal keeps everything written so far.
  void write(const EstimatorOutput& o, const RunHealth& health = RunHealth());
  // extrinsic_parameter.csv, as VINS-Mono writes it when it estimates the
  // extrinsics: the camera-IMU rotation and translation of `o`
  // (extrinsicRotation, extrinsicTranslation; OpenCV YAML), replaced on each call.
  void writeExtrinsic(const EstimatorOutput& o) const;

  const std::string& directory() const { return dir_; }

 private:
  std::string dir_;
  std::ofstream vins_, tum_, td_bias_, timing_;
};

}  // namespace td_vio
