#pragma once
// What a run of the pipeline achieved, as a user judges it: when the first
// estimate came (after the first image), how much of the image span carries
// an estimate, the resets and their reasons. Printed by td_vio_run and
// written as summary.json for the evaluation tools. ROS-free.

#include "td_vio/estimator/estimator.h"

#include <cmath>
#include <string>
#include <utility>
#include <vector>

namespace td_vio {

class RunSummary {
 public:
  // Estimates further apart than this (image clock) leave a hole in the
  // coverage: the estimator was not running in between (a reset, a gap).
  static constexpr double kCoverageGap = 0.5;  // [s]

  void addImage(double stamp);
  void addOutput(const EstimatorOutput& out);
  void addReset(const std::string& why);
  // A new play of the same data (td_vio_run --loop): spans are summed per play.
  void endPlay();

  int imagesIn() const { return images_in_; }
  int estimated() const { return estimated_; }
  int resets() const { return static_cast<int>(reset_reasons_.size()); }
  // Seconds from the first image to the first estimate's image (NaN: none).
  double timeToFirstEstimate() const { return first_estimate_delay_; }
  // Span with estimates / image span, over all plays (0 when nothing was estimated).
  double coverage() const;
  double imageSpan() const { return image_span_total_ + currentImageSpan(); }
  double estimatedSpan() const { return estimated_span_total_ + estimated_span_; }
  // Each reason once, in order of first appearance, with its count.
  std::vector<std::pair<std::string, int>> resetReasons() const;

  // Extra numbers for summary.json (speed, final td, ATE), written as given.
  void set(const std::string& key, double value);
  void set(const std::string& key, const std::string& value);
  // summary.json: every field above plus those set; NaN as null. Keys say
  // their unit (_s seconds, _ms milliseconds, _m metres); without one they
  // are counts (images_in, estimated, resets, ate_poses) or ratios
  // (coverage: estimated span / image span; realtime_factor: data time /
  // wall time). Scripts read these keys: add new ones, do not rename.
  std::string json() const;

 private:
  double currentImageSpan() const { return std::isnan(first_image_) ? 0.0 : last_image_ - first_image_; }

  int images_in_ = 0, estimated_ = 0;
  double first_image_ = NAN, last_image_ = NAN;
  double first_estimate_delay_ = NAN;
  double last_estimate_ = NAN, estimated_span_ = 0.0;
  double image_span_total_ = 0.0, estimated_span_total_ = 0.0;
  std::vector<std::string> reset_reasons_;
  std::vector<std::pair<std::string, std::string>> extra_;  // key, JSON value
};

}  // namespace td_vio
