#pragma once
// The steps of Initializer::attempt on a window (initializer.cpp): the
// vision-only SfM, the frame pairs of the camera-IMU rotation, the
// visual-inertial alignment, the window in the gravity-aligned world, its
// refinement and what it hands over. Internal to the initialiser.

#include "td_vio/initialization/initializer.h"

#include <chrono>
#include <deque>
#include <map>
#include <string>
#include <vector>

namespace td_vio {
namespace initializer_steps {

// Milliseconds since t0 (the diagnostics' stage times).
double msSince(std::chrono::steady_clock::time_point t0);

// Sum of the body positions' distances from the first: the scale of a window.
double windowLength(const std::vector<NavState>& x);

// A tracked frame's observations as the SfM takes them.
SfmFrame toSfmFrame(const TrackedFrame& f);

// The aligned window in the gravity-aligned world: bodies at the camera times.
std::vector<NavState> alignedStates(const std::vector<AlignmentFrame>& af, const AlignmentResult& a,
                                    const Eigen::Matrix3d& R_w_c0, const Eigen::Vector3d& ba,
                                    const Eigen::Vector3d& bg, const Eigen::Vector3d& p_b_c);

// Why the window cannot be tried yet ("" when it can), with the check that
// stopped it in *stage.
std::string notReadyReason(const std::deque<TrackedFrame>& window, const ImuBuffer& imu,
                           const InitializerOptions& opt, std::string* stage);

// Vision-only SfM of the window (up to scale, in camera 0) into d->sfm, with
// the frames and stamps it was run on.
bool windowSfm(const std::deque<TrackedFrame>& window, const SfmOptions& opt, InitializerDiagnostics* d,
               std::vector<SfmFrame>* frames, std::vector<double>* stamps, std::string* why_not);

// Adds the frame pairs of this window not yet collected (each interval once)
// and forgets those older than span before its newest frame.
void collectRotationPairs(const std::vector<double>& stamps, const std::vector<Eigen::Quaterniond>& q_c0_c,
                          double span, std::deque<CameraRotationPair>* rotation_pairs);

// The rotation calibration on the collected frame pairs at the offset at_td
// into d->extrinsic; true when the pairs determine the rotation.
bool calibrateOnPairs(const ImuBuffer& imu, const std::deque<CameraRotationPair>& rotation_pairs, double at_td,
                      const ExtrinsicRotationOptions& opt, InitializerDiagnostics* d, std::string* why_not);

// The SfM body orientations (camera rotations through R_b_c) and camera positions.
std::vector<AlignmentFrame> alignmentFrames(const SfmResult& sfm, const Eigen::Matrix3d& R_b_c);

// Preintegration between the camera times t_k + td.
std::vector<Preintegration> preintegrateWindow(const ImuBuffer& imu, const std::vector<double>& stamps, double td,
                                               const Eigen::Vector3d& ba, const Eigen::Vector3d& bg,
                                               const ImuNoise& noise);

// The alignment's options from the initialiser's.
AlignmentOptions alignmentOptions(const InitializerOptions& opt);

// Preintegration between the camera times t_k + td, gyroscope bias (added to
// *bg, the preintegrations relinearised at it), alignment into d->alignment.
bool alignWindow(const ImuBuffer& imu, const std::vector<double>& stamps, double td, const Eigen::Matrix3d& R_b_c,
                 const InitializerOptions& opt, InitializerDiagnostics* d, Eigen::Vector3d* bg,
                 std::vector<AlignmentFrame>* af, std::vector<Preintegration>* pre, std::string* why_not);

// The aligned window in the gravity-aligned world (z up): the bodies at the
// camera times and the landmarks p_c0_f of the SfM, metric.
void worldWindow(const std::vector<AlignmentFrame>& af, const AlignmentResult& a,
                 const std::map<int, Eigen::Vector3d>& p_c0_f, const Eigen::Vector3d& bg, const Eigen::Vector3d& p_b_c,
                 std::vector<NavState>* xc, std::map<int, Eigen::Vector3d>* p_w_f);

// The visual-inertial refinement of the aligned window: *xc, *p_w_f and
// *scale become the refined ones when they fit the images. False (with the
// reason) when even the refined window is off the images.
bool refineAlignedWindow(const InitializerOptions& opt, const std::vector<SfmFrame>& frames,
                         std::vector<Preintegration> pre, const Eigen::Matrix3d& R_b_c, const Eigen::Vector3d& g_w,
                         double td, InitializerDiagnostics* d, std::vector<NavState>* xc,
                         std::map<int, Eigen::Vector3d>* p_w_f, double* scale, std::string* why_not);

// What the window hands over besides its states and landmarks
// (Initializer::setStatesAtImuTimes adds those).
InitialState windowInitialState(double td, double td_sigma, const std::vector<double>& stamps,
                                const Eigen::Vector3d& g_w, const Eigen::Matrix3d& R_b_c, const Eigen::Vector3d& p_b_c,
                                double scale);

}  // namespace initializer_steps
}  // namespace td_vio
