#pragma once
// Start from rest: when the images and the IMU show the sensor standing
// still (a phone before the user walks, a drone on the ground before it takes
// off), the state is known without any motion: position and velocity zero,
// roll and pitch from the accelerometer's mean (gravity), the gyroscope bias
// from the gyroscope's mean. The estimator starts from it at once and holds
// the velocity at zero while the images stay still; scale and landmarks come
// from the first motion, as in a filter. VINS-Mono waits for parallax instead.
// ROS-free.

#include "td_vio/frontend/feature_tracker.h"
#include "td_vio/imu/imu_buffer.h"
#include "td_vio/initialization/initial_state.h"

#include <deque>
#include <string>

namespace td_vio {

struct StaticStartOptions {
  bool enabled = true;  // YAML key static_start (td_vio's, optional)
  // Still for at least this long: the newest frames over this span.
  double min_span = 0.4;  // [s]
  // Median feature motion between the span's first frame and every later
  // one, on the virtual 460 px focal; the estimator holds the velocity at
  // zero while the newest frame stays within it of the first window frame.
  double max_motion_px = 1.0;
  int min_common = 10;  // features tracked over the whole span
  // IMU over the span: the largest velocity and angle the readings minus
  // their mean integrate to. Vibration (a drone's rotors) integrates to
  // almost nothing; a sensor that starts to move while its images stand
  // still (a scene moving with it) does not. The images are the finer cue
  // (1 px is 2 mrad, or 7 mm at 3 m); these only veto an IMU that moves.
  double max_velocity_excursion = 0.05;  // [m/s]
  double max_angle_excursion = 0.01;     // [rad]
};

struct StaticStartCheck {
  bool still = false;
  std::string why_not;     // when not still
  size_t first = 0;        // index of the span's first frame in the window
  double span = 0.0;       // [s]
  double motion_px = 0.0;  // largest median feature motion over the span
  int common = 0;          // fewest features common with the span's first frame
  double velocity_excursion = 0.0, angle_excursion = 0.0;  // [m/s], [rad]
  Eigen::Vector3d acc_mean = Eigen::Vector3d::Zero(), gyr_mean = Eigen::Vector3d::Zero();
  // Standard deviation of gyr_mean as the gyroscope bias [rad/s]: the
  // readings' scatter over their number, and the rotation the images allow
  // (max_motion_px over the span).
  double gyr_mean_sigma = 0.0;
};

// Whether the newest frames of `window` (oldest first, image clock) and the
// IMU around them (at image time + td) show the sensor at rest.
StaticStartCheck checkStaticStart(const std::deque<TrackedFrame>& window, const ImuBuffer& imu, double td,
                                  double focal, const StaticStartOptions& options);

// The state at rest for the frames window[check.first..]: every body at the
// origin, velocity zero, gravity-aligned from the mean specific force (yaw
// zero), gyroscope bias the mean rate, accelerometer bias the part of the
// mean specific force along gravity that exceeds g_norm, with the measured
// gyroscope bias's sigma (check.gyr_mean_sigma) as its prior. No landmarks.
InitialState staticInitialState(const std::deque<TrackedFrame>& window, const StaticStartCheck& check, double td,
                                double td_sigma, double g_norm, const Eigen::Matrix3d& R_b_c,
                                const Eigen::Vector3d& p_b_c);

}  // namespace td_vio
