#pragma once
// The sliding-window estimator of td_vio (sections 3 and 4 of the paper): a
// window of keyframes plus the most recent frames, each with position,
// velocity, rotation, biases and its own camera-IMU time offset td_k, solved
// with Ceres. Keyframes leaving the window are marginalised into a prior;
// recent frames that are not keyframes drop their visual measurements and
// their IMU is merged into the next frame's preintegration. ROS-free.

#include "td_vio/estimator/marginalization.h"
#include "td_vio/estimator/reprojection_factor.h"
#include "td_vio/frontend/feature_tracker.h"
#include "td_vio/imu/imu_buffer.h"
#include "td_vio/imu/preintegration.h"
#include "td_vio/initialization/initial_state.h"

#include <ceres/loss_function.h>
#include <ceres/manifold.h>

#include <array>
#include <deque>
#include <limits>
#include <map>
#include <memory>
#include <set>
#include <string>
#include <vector>

namespace ceres {
class Problem;
}  // namespace ceres

namespace td_vio {

struct EstimatorOptions {
  int num_keyframes = 8;      // N_kf
  int num_recent = 3;         // N_nkf: newest frames, before they become keyframes or leave
  bool estimate_td = true;
  bool single_td = false;     // one td shared by the window (the paper's "Ours-fix")
  double sigma_o = 0.0025;    // td random walk [s/sqrt(s)] (BENCHMARKS.md: "The td random walk")
  double td_anchor_sigma = 0.02;   // prior left on td by a keyframe leaving the window [s]; YAML key, 0: none
  double td = 0.0;            // initial td when the initialiser gives none [s]
  bool rolling_shutter = false;
  double rolling_shutter_tr = 0.0;  // readout time: the middle row is tr/2 after the first
  double image_height = 0.0;        // [px]; with a rolling shutter, rows are moved to the middle row's time
  int estimate_extrinsic = 0;       // VINS-Mono: 0 fixed, 1 refine, 2 calibrate (refined here)
  Eigen::Matrix3d R_b_c = Eigen::Matrix3d::Identity();
  Eigen::Vector3d p_b_c = Eigen::Vector3d::Zero();
  ImuNoise noise;
  double g_norm = 9.81;
  int max_num_iterations = 8;
  double max_solver_time = 0.04;  // [s]
  double keyframe_parallax = 10.0;  // [px] on VINS-Mono's virtual 460 px focal length
  int min_tracked_for_keyframe = 20;
  double focal = 460.0;             // residual weight: focal / 1.5 on the normalised plane
  int num_threads = 2;
  // Landmarks kept in the marginalisation prior with the leaving keyframes'
  // observations of them (0: the leaving keyframe's observations are dropped).
  int prior_landmarks = 20;
  // Landmarks of tracks that ended leave with the oldest frame that saw them,
  // marginalised with their keyframe observations (false: those are dropped).
  // Off by default: it lowers the error on flights but lets td wander on
  // handheld pans (doc/estimator.md).
  bool marginalize_ended_tracks = false;
  // The leaving keyframe's other landmarks (not in the prior, not ended
  // tracks marginalised above) leave their information too: a copy of each
  // is marginalised with the keyframes' views of it, each view taken by the
  // prior at most once, while the window keeps the landmark and its views
  // (counted again there, as in VINS-Mono; doc/estimator.md). Only landmarks
  // the body's positions see at least landmark_copy_min_parallax apart [deg]:
  // a landmark seen while the body only turns has too poor a depth to
  // linearise at. Copies start landmark_copy_delay [s] after the start: a
  // copy counts its views twice, and taken while the start's own error is
  // still in the window it keeps that error in the prior (doc/estimator.md).
  bool marginalize_landmark_copies = true;
  double landmark_copy_min_parallax = 1.0;
  double landmark_copy_delay = 5.0;
  // Ceres' relative cost change that ends a solve before max_num_iterations.
  double function_tolerance = 1e-4;
  double initial_trust_region_radius = 1e9;  // Levenberg-Marquardt's first 1/damping
  // Failure: fewer landmarks than this in the solve for max_imu_only_time
  // while the tracker follows three times as many features and the speed
  // estimate is above max_imu_only_speed.
  int min_solve_landmarks = 8;
  double max_imu_only_time = 2.0;   // [s]
  double max_imu_only_speed = 1.0;  // [m/s]
  // Failure: estimates no sensor td_vio expects can produce (VINS-Mono's
  // failureDetection bounds; the offset beyond the initialiser's widest
  // search, 0.8 s).
  double max_acc_bias = 2.5;          // [m/s^2]
  double max_gyr_bias = 1.0;          // [rad/s]
  double max_position_jump = 5.0;     // [m] in one frame
  double max_rotation_jump_deg = 50.0;  // in one frame
  double max_abs_td = 1.0;            // [s]
  // Failure: more than half of at least diverged_min_landmarks landmarks
  // stop fitting in one solve; or, with the window full, fewer than
  // lost_max_fitting of the newest frame's lost_min_tracked (or more)
  // tracked features fit while half of them were rejected.
  int diverged_min_landmarks = 30;
  int lost_min_tracked = 50;
  int lost_max_fitting = 5;
  // Triangulation: depths kept, and the smallest angle between rays.
  double min_landmark_depth = 0.1;    // [m]
  double max_landmark_depth = 100.0;  // [m]
  double min_triangulation_angle_deg = 1.0;
  // Outliers: a landmark behind (or this near) a camera, or with a mean
  // reprojection error above outlier_reprojection_px (virtual focal).
  double outlier_min_depth = 0.05;    // [m]
  double outlier_reprojection_px = 3.0;
  // Reprojection residuals weighted by focal / reprojection_sigma_px (VINS-Mono's 1.5 px).
  double reprojection_sigma_px = 1.5;
  // Prior on the first window's accelerometer bias around the initialiser's
  // (0: none); YAML key acc_bias_prior_sigma.
  double acc_bias_prior_sigma = 0.2;  // [m/s^2]
  // Zero-velocity factors (zero_velocity_sigma) on frames at rest. Started
  // from rest (InitialState::at_rest): every frame whose features moved at
  // most max_still_motion_px (median, virtual focal) from the first window
  // frame's, until the first frame that moves. Later, a pause or a pan about
  // the IMU: a frame whose features, with the rotation from the frame
  // still_baseline earlier taken out, moved at most max_pause_motion_px
  // (no translation to triangulate from, and the IMU alone would drift),
  // when the IMU over that span, rotated into the world with the window's
  // biases and gravity taken out, integrates to at most max_pause_velocity.
  // Both need min_still_features common features.
  double max_still_motion_px = 1.0;
  double max_pause_motion_px = 1.0;
  double max_pause_velocity = 0.01;   // [m/s]
  double still_baseline = 0.3;        // [s]
  int min_still_features = 10;
  // A pause check that also holds the pauses of a well-tracked scene, off by
  // default until it holds on the held-out benches (BENCHMARKS.md, "Pauses
  // in a well-tracked scene"); YAML key pause_recorded_views. Without it the earlier frame is looked for in
  // the window only, and a pause makes no keyframes, so in a well-tracked
  // scene the window has none 0.3 s old and no pause is ever held. With it:
  // the frame is compared with a record of the frame that was the newest
  // still_baseline earlier; the IMU bound is pause_velocity_sigmas times
  // what the accelerometer's white noise (acc_n per reading, three axes)
  // integrates to over the span, in place of max_pause_velocity; and the
  // frame is checked when it joins the window, so its first solve holds it.
  bool pause_recorded_views = false;
  double pause_velocity_sigmas = 3.0;
  double zero_velocity_sigma = 0.01;  // [m/s]
  bool gauge_prior = true;  // hold the first frame's position and yaw (1 mm, 1 mrad) at initialisation
  // Started from rest, the images have said nothing about td yet, and the
  // first motion can pull the window's td into a wrong minimum (a start
  // 120 ms off went to -236 ms and reset). From the first frame that moves,
  // the window is solved from its own offset and from offsets spread over
  // +-onset_td_search_range, onset_td_search_step apart, around the one
  // handed over (not the window's, which the motion may have pulled); another
  // offset's solution replaces its own when its cost is lower by at least
  // onset_td_decisive_cost. Until two decisive searches in a row (costs that
  // differ by that much) end within onset_td_search_step of each other, for
  // at most onset_td_searches frames (0: never).
  int onset_td_searches = 20;
  double onset_td_search_range = 0.2;    // [s], the initialiser's first search range
  double onset_td_search_step = 0.04;    // [s]
  double onset_td_decisive_cost = 10.0;  // Ceres cost (half the robust chi-square)

  // VINS-Mono keys (estimate_td, td, rolling_shutter(_tr), estimate_extrinsic,
  // extrinsicRotation/Translation, acc_n.., g_norm, max_solver_time,
  // max_num_iterations, keyframe_parallax) plus td_vio's optional sigma_o,
  // num_keyframes, num_recent_frames, single_td, acc_bias_prior_sigma,
  // td_anchor_sigma, prior_landmarks, marginalize_ended_tracks,
  // onset_td_searches.
  static EstimatorOptions load(const std::string& yaml_path);
  // Iteration limits only and one solver thread: the same result on any
  // machine load (td_vio_run, the tests, the nodelet's ~deterministic).
  void setDeterministic() {
    max_solver_time = 1e6;
    num_threads = 1;
  }
  // Every field as the run uses it, in the YAML load reads (VINS-Mono's and
  // td_vio's keys under their names, the fields without a key under the
  // field's name); std::runtime_error naming the path when it cannot be written.
  void save(const std::string& yaml_path) const;
};

// Half width of the IMU span around a frame's stamp that the estimator
// needs for it with offset td (its propagation cache, and the offset's
// changes during a solve) [s].
double imuHalfSpanAroundFrame(double td);

struct EstimatorOutput {
  double stamp = 0.0;        // image stamp t_k (image clock; the state's IMU time)
  double td = 0.0;           // td_k
  NavState state;            // at IMU time t_k
  // Body pose at the corrected image time t_k + td_k, where the image was taken.
  double t_corrected = 0.0;
  Eigen::Vector3d p_w_b_corrected = Eigen::Vector3d::Zero();
  Eigen::Quaterniond q_w_b_corrected = Eigen::Quaterniond::Identity();
  Eigen::Vector3d v_w_b_corrected = Eigen::Vector3d::Zero();
  Eigen::Matrix3d R_b_c = Eigen::Matrix3d::Identity();
  Eigen::Vector3d p_b_c = Eigen::Vector3d::Zero();
  bool keyframe = false;
  int landmarks = 0;      // landmarks used in the solve
  double solve_ms = 0.0;
  double marginalization_ms = 0.0;
  int iterations = 0;           // solver iterations
  double evaluation_ms = 0.0;   // residual and Jacobian evaluation inside the solve
  double linear_solver_ms = 0.0;
};

// One frame of the window as the outside sees it (for drawing and for a pose graph).
struct WindowFrameState {
  double stamp = 0.0;
  double td = 0.0;
  NavState state;  // at IMU time stamp
  bool keyframe = false;
  bool at_rest = false;      // held at zero velocity (a start from rest, a pause)
  double t_corrected = 0.0;  // stamp + td: where the image was taken
  Eigen::Vector3d p_w_b_corrected = Eigen::Vector3d::Zero();
  Eigen::Quaterniond q_w_b_corrected = Eigen::Quaterniond::Identity();
  std::map<int, Eigen::Vector2d> observations;  // feature id -> normalised image point
};

// What Estimator::processFrame did with a frame.
enum class FrameOutcome {
  kNotInitialized,  // no window yet (initialize() first): the frame is not used
  kWaitingForImu,   // the IMU does not cover the frame yet: pass it again once more IMU is in
  kNotNewer,        // not after the window's newest frame (old or repeated): dropped, *out untouched
  kEstimated,       // in the window; *out holds its estimate
  // The estimate failed a check (a jump, biases, the offset): the estimator
  // reset itself (failureReason(), initialized() false); *out holds the
  // rejected estimate, not to be used.
  kFailedAndReset,
};
const char* toString(FrameOutcome outcome);

class Estimator {
 public:
  explicit Estimator(const EstimatorOptions& options);
  ~Estimator();

  // IMU readings in time order; rejected ones are reported, never stored.
  ImuPushResult addImu(const ImuSample& s);

  // Starts the window from an initial state; frames: the tracked frames of
  // the state's stamps (others are ignored).
  void initialize(const InitialState& init, const std::vector<TrackedFrame>& frames);

  // Processes one frame after initialisation (its stamp after the last one);
  // the outcome says whether *out holds an estimate to use.
  FrameOutcome processFrame(const TrackedFrame& frame, EstimatorOutput* out);

  bool initialized() const { return initialized_; }
  // Set when a failure made the estimator reset itself; cleared by initialize().
  const std::string& failureReason() const { return failure_; }
  void reset(const std::string& why);

  // Window sizes can change while running: shrinking marginalises the excess
  // on the next frame, growing lets the window fill.
  void setWindowSizes(int num_keyframes, int num_recent);
  void setSigmaO(double sigma_o) { opt_.sigma_o = sigma_o; }
  // Take effect on the next frame.
  void setEstimateTd(bool on) { opt_.estimate_td = on; }
  void setSolverLimits(int max_num_iterations, double max_solver_time);
  void setKeyframeParallax(double px) { opt_.keyframe_parallax = px; }
  const EstimatorOptions& options() const { return opt_; }
  const ImuBuffer& imu() const { return imu_; }
  size_t windowSize() const { return window_.size(); }
  // Landmarks currently in the window (world frame).
  std::map<int, Eigen::Vector3d> landmarks() const;
  // Oldest first.
  std::vector<WindowFrameState> window() const;
  // The information the marginalisation prior holds along the window's gauge
  // directions (a translation x, y, z of the world and a rotation about
  // gravity, in that order), which no measurement observes: J N, with N the
  // gauge directions at the prior's linearisation point (only what the gauge
  // prior of the first window put there) or at the current estimates (what
  // the solver sees; more is information the prior invented by being
  // linearised elsewhere). Zero without a prior.
  Eigen::Matrix4d priorGaugeInformation(bool at_linearisation_point) const;
  // The IMU preintegrated from window frame k - 1 to frame k (null for k 0
  // or without an IMU factor there); after a dropped frame, the merged one.
  std::shared_ptr<const Preintegration> preintegrationInto(size_t k) const;
  // Triangulated landmarks that left the window during the last processFrame.
  const std::vector<std::pair<int, Eigen::Vector3d>>& retiredLandmarks() const { return retired_; }

 private:
  struct Frame;  // estimator_internal.h
  struct Landmark {
    double p_w_f[3] = {0, 0, 0};
    bool triangulated = false;
    // The stamp of the newest keyframe whose view of it the prior took
    // (marginalize_landmark_copies).
    double in_prior_until = -std::numeric_limits<double>::infinity();
  };
  class PropagationUpdater;  // the rest: window_problem.cpp
  struct SolveLayout;
  struct WindowSnapshot;

  // Construction, the frame loop and its outputs (estimator.cpp).
  std::unique_ptr<Frame> makeFrame(const TrackedFrame& f, const NavState& x, double td);
  // The initial prior: gauge, the initialiser's td and the biases.
  void addInitialPrior(const InitialState& init);
  // Against the newest keyframe of the window, which f is not yet part of.
  bool isKeyframe(const Frame& f) const;
  // solveOverOffsets() while the onset search runs, else solve().
  void solveWindow(EstimatorOutput* out);
  void forgetUntrackedRejections(const TrackedFrame& t);
  NavState stateOf(const Frame& f) const;
  double sigmaO() const;
  void fillOutput(EstimatorOutput* out) const;

  // The Ceres problem of the window (window_problem.cpp).
  bool buildCache(Frame* f);
  void updatePropagation();
  void rebuildOutgrownCaches();
  // Returns the final cost.
  double solve(EstimatorOutput* out);
  // Observations of each feature id in the window.
  std::map<int, int> observationCounts() const;
  // The landmarks of the solve (solve_landmark_ids_) and the count the
  // failure check follows (few_landmarks_since_).
  void chooseSolveLandmarks(const std::map<int, int>& count);
  void layOutSolveStates(SolveLayout* layout);
  void addParameterBlocks(ceres::Problem* problem, SolveLayout* layout);
  void addPriorAndMotionResiduals(ceres::Problem* problem, SolveLayout* layout);
  // ext, landmark_at: the extrinsic's and the solve's landmarks' copies.
  void addReprojectionResiduals(ceres::Problem* problem, double* ext, const std::map<int, double*>& landmark_at);
  std::set<const double*> eliminatedLandmarks() const;
  void copyBack(const SolveLayout& layout);
  // solve() from offsets spread around the window's own (onset_td_searches);
  // returns the spread of the final costs.
  double solveOverOffsets(EstimatorOutput* out);
  WindowSnapshot takeSnapshot();
  void restoreSnapshot(const WindowSnapshot& s);
  // The window's offsets moved by shift from start's, and its landmarks triangulated there.
  void shiftOffsets(double shift, const WindowSnapshot& start);

  // Landmarks (landmarks.cpp).
  void triangulate();
  void rejectOutliers();

  // Failure and pauses (failure_check.cpp).
  // Whether a frame that joined the window pauses (see max_pause_motion_px).
  bool framePauses(const Frame& frame) const;
  // A frame as the pause check compares with it. Kept for still_baseline
  // after it was the newest, also once it left the window: in a pause no
  // frame is a keyframe, so the window holds none from the pause that is
  // still_baseline old.
  struct ViewRecord {
    double stamp = 0.0;
    std::map<int, Eigen::Vector2d> obs;
    Eigen::Quaterniond q_w_b_corrected;  // at t + td, when the features were seen
    NavState state;                      // at t
  };
  void recordNewestView();
  std::string checkFailure(const NavState& before) const;

  // Leaving the window (window_marginalization.cpp).
  void slideWindow(double* marg_ms);
  void marginalizeOldest();
  // The oldest frame's factors besides the prior: the IMU and td to the
  // next frame, the td anchor, zero velocity.
  void addOldestFrameFactors(Marginalization* m);
  // Returns the ended tracks whose landmarks m marginalises (marginalize_ended_tracks).
  std::set<int> addEndedTracks(Marginalization* m);
  // The oldest frame's observations of the landmarks the prior keeps
  // (prior_landmarks); returns those landmarks.
  std::set<int> addPriorLandmarkObservations(Marginalization* m, const std::set<int>& ended);
  // The oldest frame's landmarks, except those in skip, marginalised as copies
  // with the keyframes' views of them (marginalize_landmark_copies); copies
  // holds them until m is marginalised.
  void addLandmarkCopies(Marginalization* m, const std::set<int>& skip, std::deque<std::array<double, 3>>* copies);
  // seen_by's views of landmark id at p_w_f (the window's landmark or a copy),
  // marginalised with the oldest frame and p_w_f.
  void addViewsEliminated(Marginalization* m, int id, const std::vector<Frame*>& seen_by, double* p_w_f);
  void dropFrame(size_t index);
  void pruneLandmarks();
  bool inPrior(const Landmark& l) const;
  // Eliminates blocks (landmarks leaving the window) from the prior alone.
  void marginalizeFromPrior(const std::set<double*>& blocks);
  // Marginalises m into the new prior, or leaves the window without one
  // when m keeps nothing.
  void replacePrior(const std::shared_ptr<Marginalization>& m);

  EstimatorOptions opt_;
  ImuBuffer imu_;
  Eigen::Vector3d g_w_;
  bool initialized_ = false;
  double started_at_ = 0.0;  // the newest frame of the initial state [s]
  std::string failure_;
  std::deque<std::unique_ptr<Frame>> window_;
  std::deque<ViewRecord> recent_views_;  // the newest frames after their solve, oldest first
  std::map<int, Landmark> landmarks_;
  double extrinsic_[7];
  std::shared_ptr<Marginalization> prior_;
  std::unique_ptr<ceres::LossFunction> loss_;
  std::unique_ptr<ceres::Manifold> pose_manifold_;
  std::unique_ptr<ceres::Manifold> frame_manifold_;
  std::unique_ptr<ceres::Manifold> frame_manifold_fixed_td_;
  std::set<int> solve_landmark_ids_;  // the landmarks of the last solve
  int solve_landmarks_ = 0;           // their number
  // Landmarks that fitted the previous frame's solve (in it, not rejected),
  // and of the last solve's: how many had, and how many of those were rejected.
  std::set<int> fitted_ids_;
  int fitted_in_solve_ = 0;
  int rejected_fitted_ = 0;
  std::set<int> rejected_ids_;  // tracks rejected as outliers, while still tracked
  // Since when fewer than min_solve_landmarks landmarks are in the solve while
  // the newest frame tracks three times as many features (infinity: not so).
  double few_landmarks_since_ = std::numeric_limits<double>::infinity();
  std::vector<std::pair<int, Eigen::Vector3d>> retired_;
  bool holding_still_ = false;  // started at rest, no frame has moved yet
  int onset_searches_left_ = 0;  // solveOverOffsets calls still to come (started at rest)
  double onset_td_center_ = 0.0;  // the offset handed over at rest: the onset grid's centre
  double onset_td_chosen_ = NAN;  // the newest td after the last decisive onset search
};

}  // namespace td_vio
