#pragma once
// Vision-only structure from motion over a window of tracked frames, after
// VINS-Mono's GlobalSFM: a frame pair with enough parallax and
// correspondences gives the relative pose from the essential matrix (5-point
// RANSAC), its features are triangulated, the other frames are registered by
// PnP and triangulated in turn, and a Ceres bundle adjustment refines all.
// Up to scale; ROS-free.

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <map>
#include <string>
#include <vector>

namespace td_vio {

// Observations of one frame: feature ids and undistorted normalised
// coordinates (z = 1 plane).
struct SfmFrame {
  std::vector<int> ids;
  std::vector<Eigen::Vector2d> xy;
};

struct SfmOptions {
  double focal = 460.0;             // virtual focal [px] the pixel thresholds refer to (VINS-Mono)
  double min_parallax_px = 30.0;    // mean parallax of the initial pair
  int min_correspondences = 12;     // of the initial pair (VINS-Mono: more than 20; 12 lets a 20-feature tracker start)
  int min_inliers = 10;             // essential-matrix inliers of the initial pair (VINS-Mono: more than 12)
  double ransac_threshold_px = 1.0; // 5-point RANSAC threshold
  int min_pnp_points = 10;          // triangulated points a frame must see to be registered
  double max_reprojection_px = 4.0; // points beyond this after BA are dropped
  double max_final_rms_px = 2.0;    // BA result rejected beyond this
  int max_ba_iterations = 10;       // of the second bundle-adjustment pass (half in the first)
  double max_ba_seconds = 1e6;      // per pass; wall clock, only set live (InitializerOptions::setLiveTimeLimits)
};

struct SfmResult {
  int pair_first = -1, pair_second = -1;  // frames of the initial pair
  // Camera poses in the frame of camera 0 (R_c0_ck, p_c0_ck), oldest first;
  // scale: |p_c0_c(K-1)| = 1.
  std::vector<Eigen::Quaterniond> q_c0_c;
  std::vector<Eigen::Vector3d> p_c0_c;
  std::map<int, Eigen::Vector3d> points;  // landmarks in camera-0 coordinates, by id
  double rms_px = 0.0;                    // reprojection RMS after BA on the virtual focal
  int inliers = 0;                        // observations kept
};

// Mean parallax [px on the virtual focal] and number of features common to a and b.
void pairParallax(const SfmFrame& a, const SfmFrame& b, double focal, double* parallax_px,
                  int* common);

// False with the reason in *why_not when no pair qualifies, a frame cannot be
// registered or the bundle adjustment does not converge to a small error.
bool solveSfm(const std::vector<SfmFrame>& frames, const SfmOptions& options, SfmResult* result,
              std::string* why_not);

}  // namespace td_vio
