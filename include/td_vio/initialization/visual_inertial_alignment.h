#pragma once
// Visual-inertial alignment of an up-to-scale visual reconstruction with IMU
// preintegration (paper section 5): gyroscope bias from the rotations, then
// the weighted linear least squares for the frame velocities, gravity in the
// first camera frame and the metric scale, each frame pair's [alpha, beta]
// residual weighted by the inverse of its preintegration covariance (plain L2
// as in VINS-Mono when the weighting is off), then gravity refined on its
// 2-DoF tangent space with |g| fixed. ROS-free.

#include "td_vio/imu/preintegration.h"

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <string>
#include <vector>

namespace td_vio {

// One window frame from the visual reconstruction, in the frame of camera 0.
struct AlignmentFrame {
  Eigen::Matrix3d R_c0_b = Eigen::Matrix3d::Identity();  // body orientation: R_c0_c * R_c_b
  Eigen::Vector3d p_c0_c = Eigen::Vector3d::Zero();      // camera position, up to scale
};

struct AlignmentOptions {
  bool covariance_weighting = true;  // the paper's Mahalanobis norm; false: plain L2
  // With the weighting: add to each pair's IMU covariance an isotropic
  // variance for the visual part of its alpha and beta rows (SfM position and
  // rotation errors), estimated from the residuals (feasible GLS). Off: the
  // IMU covariance alone, exactly as the paper.
  bool model_visual_noise = true;
  int visual_noise_iterations = 2;
  // With the weighting: solve the accelerometer bias in the gravity
  // refinement too, with a zero-mean prior of acc_bias_prior [m/s^2]. Off by
  // default: on 1-2 s windows it trades gravity accuracy for little (see
  // BENCHMARKS.md); the estimator refines the bias.
  bool estimate_acc_bias = false;
  double acc_bias_prior = 0.2;
  double g_norm = 9.81;
  int refine_iterations = 4;
  double max_g_norm_error = 1.0;     // [m/s^2] of the unconstrained solve (as VINS-Mono)
};

struct AlignmentResult {
  std::vector<Eigen::Vector3d> v_b;  // velocity of body k in body frame k
  Eigen::Vector3d g_c0 = Eigen::Vector3d::Zero();  // gravity reaction in camera-0 frame, |g| fixed
  double scale = 0.0;                // metric scale of the visual positions
  Eigen::Vector3d ba = Eigen::Vector3d::Zero();  // accelerometer bias (zero unless estimated)
  double scale_sigma = 0.0;          // standard deviation of the scale from the solve
  double g_norm_unconstrained = 0.0; // |g| of the solve before refinement
  double cost = 0.0;                 // weighted cost of the refined solution
  double var_alpha_visual = 0.0;     // [m^2] visual variance added to the alpha rows
  double var_beta_visual = 0.0;      // [m^2/s^2] and to the beta rows
};

// Gyroscope bias correction from the visual body rotations and the
// preintegrated ones (linear least squares on the gamma Jacobians):
// returns the change to add to the preintegrations' linearisation bias.
Eigen::Vector3d solveGyroBias(const std::vector<AlignmentFrame>& frames,
                              const std::vector<Preintegration>& pre);

// pre[k]: preintegration between frames k and k + 1 (frames.size() - 1 of
// them); p_b_c: camera position in the body frame. False with a reason when
// the scale is not positive or |g| is far from g_norm.
bool alignVisualInertial(const std::vector<AlignmentFrame>& frames,
                         const std::vector<Preintegration>& pre, const Eigen::Vector3d& p_b_c,
                         const AlignmentOptions& options, AlignmentResult* result, std::string* why_not);

// Rotation R_w_c0 that maps g_c0 onto +z and leaves the yaw of R_c0_b0 zero in w.
Eigen::Matrix3d gravityAlignedRotation(const Eigen::Vector3d& g_c0, const Eigen::Matrix3d& R_c0_b0);

}  // namespace td_vio
