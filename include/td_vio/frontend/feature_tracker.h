#pragma once
// The front end: Shi-Tomasi corners tracked by pyramidal KLT, outliers removed
// by RANSAC on the fundamental matrix, a minimum-distance mask that keeps the
// longest tracks, top-up to max_cnt. Semantics and YAML keys as VINS-Mono's
// feature_tracker, without its globals. ROS-free.

#include "td_vio/camera/camera_model.h"

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include <memory>
#include <string>
#include <vector>

namespace td_vio {

struct TrackerOptions {
  int max_cnt = 150;         // features kept per frame
  int min_dist = 30;         // [px] between features
  double freq = 10.0;        // [Hz] publish rate; 0 = every frame
  double F_threshold = 1.0;  // [px] RANSAC threshold on a virtual 460 px pinhole
  bool equalize = true;      // CLAHE before tracking
  bool fisheye = false;      // apply fisheye_mask
  bool show_track = false;
  std::string fisheye_mask_path;  // 8-bit image, non-zero = usable; empty: a circle
  int klt_window = 21;
  int klt_levels = 3;
  double max_gap = 1.0;      // [s] a larger gap (or time going back) restarts tracking

  // Keys max_cnt, min_dist, freq, F_threshold, show_track, equalize, fisheye
  // (required, as in VINS-Mono), fisheye_mask (optional, relative to the YAML).
  static TrackerOptions load(const std::string& yaml_path);
};

// What the tracker reports for one image.
struct TrackedFrame {
  // Image stamp [s], also the frame's identity: copied unchanged into every
  // state and message that refers to the frame (never computed again), so
  // frames, initial states and window states are matched by exact equality
  // and kept in maps keyed by it.
  double stamp = 0.0;
  bool publish = false;  // selected by the freq rule (VINS-Mono's PUB_THIS_FRAME)
  bool restart = false;  // the stream jumped: tracking started again with this image
  std::vector<int> ids;
  std::vector<Eigen::Vector2d> xy;        // undistorted normalised coordinates
  std::vector<Eigen::Vector2d> uv;        // pixels
  std::vector<Eigen::Vector2d> velocity;  // of xy, per second
  std::vector<int> track_len;             // frames this feature has been seen in, >= 1

  size_t size() const { return ids.size(); }
};

// Rolling shutter: row v of an image is read (v / height - 1/2) * readout
// after its middle row. Moves every point back along its image velocity to
// the middle row's time (first order, as VINS-Mono's estimator), so that one
// pose per image, at the middle row, fits. No-op when readout or height is 0.
void moveToMiddleRow(TrackedFrame* f, double readout, double height);

class ImageError : public std::invalid_argument {
 public:
  using std::invalid_argument::invalid_argument;
};

class FeatureTracker {
 public:
  FeatureTracker(const TrackerOptions& options, std::shared_ptr<const CameraModel> camera);

  // image: CV_8UC1 of the camera's size (ImageError otherwise, state untouched).
  TrackedFrame track(const cv::Mat& image, double stamp);

  // Forgets all tracks; the next image starts afresh.
  void reset();

  // The last image with the tracks drawn (colour by track length), for show_track.
  cv::Mat drawTracks() const;

  // Wall time of each stage in the last track() call [ms], for benchmarks.
  struct StageTimes {
    double equalize = 0, pyramid = 0, klt = 0, ransac = 0, mask = 0, detect = 0, lift = 0;
  };
  const StageTimes& lastStageTimes() const { return times_; }

  const TrackerOptions& options() const { return opt_; }
  const CameraModel& camera() const { return *camera_; }

 private:
  bool publishThisFrame(double stamp);
  void rejectWithF();
  void setMask();
  void detect(const cv::Mat& img);
  // detect()'s steps: Shi-Tomasi scores in the tiles the mask leaves free
  // (eig_), their local maxima above the threshold (best first), and those
  // at least min_dist apart as new tracks.
  struct Corner {
    float score;
    int x, y;
  };
  static constexpr int kDetectTile = 32;  // [px]
  std::vector<cv::Rect> scoreFreeTiles(const cv::Mat& img);
  std::vector<Corner> cornerCandidates(const std::vector<cv::Rect>& tiles, float threshold) const;
  void addSpacedCorners(const std::vector<Corner>& candidates, int wanted);
  // track()'s steps: the input check (ImageError), KLT from the previous
  // pyramid, and the lifted observations with their velocities.
  void checkImage(const cv::Mat& image, double stamp) const;
  void followTracks(const std::vector<cv::Mat>& pyramid);
  void fillObservations(double stamp, TrackedFrame* out);
  template <typename T>
  void keep(std::vector<T>* v, const std::vector<unsigned char>& status);
  void keepAll(const std::vector<unsigned char>& status);

  TrackerOptions opt_;
  std::shared_ptr<const CameraModel> camera_;
  cv::Mat base_mask_;  // fisheye mask or all 255
  cv::Mat mask_;
  cv::Mat eig_;                        // Shi-Tomasi scores, only free tiles filled
  std::vector<cv::Mat> prev_pyramid_;  // KLT pyramid of the previous image
  cv::Mat cur_img_;
  std::vector<cv::Point2f> prev_pts_, cur_pts_;
  std::vector<int> ids_, track_cnt_;
  std::vector<Eigen::Vector2d> prev_xy_by_slot_;  // normalised coords of prev_pts_
  std::vector<int> prev_ids_;
  StageTimes times_;
  double prev_stamp_ = 0.0;
  bool has_prev_ = false;
  int next_id_ = 0;
  // Publish-rate control.
  double first_stamp_ = 0.0;
  int pub_count_ = 0;
};

}  // namespace td_vio
