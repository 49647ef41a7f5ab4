#pragma once
// Ground truth in a frame that is not gravity-aligned (e.g. a calibration
// target's) is rotated so that z is up, as td_vio's world frame is: gravity
// is the mean of R_w_b * acc over the sequence, where the true accelerations
// average out. ROS-free.

#include "td_vio/imu/imu_types.h"
#include "td_vio/io/euroc_csv.h"

#include <Eigen/Core>

#include <vector>

namespace td_vio {

class GroundTruthGravity {
 public:
  // Fewer readings within the ground truth than this decide nothing.
  static constexpr int kMinReadings = 101;
  // A frame closer to gravity-aligned than this is left as it is.
  static constexpr double kMaxTiltDeg = 1.0;  // [deg]

  explicit GroundTruthGravity(const std::vector<GroundTruthState>& gt) : gt_(gt) {}
  // A reading in time order; ignored outside the ground truth's span.
  void addImu(const ImuSample& s);
  int readings() const { return readings_; }
  // Rotates *gt (positions, velocities, orientations) so that the measured
  // gravity points along +z; returns the tilt it removed [deg], or 0 when
  // it left *gt as it was (too few readings, or within kMaxTiltDeg).
  double alignZUp(std::vector<GroundTruthState>* gt) const;

 private:
  const std::vector<GroundTruthState>& gt_;
  Eigen::Vector3d g_sum_ = Eigen::Vector3d::Zero();  // sum of R_w_b * acc [m/s^2]
  int readings_ = 0;
};

}  // namespace td_vio
