#pragma once
// How far the tracked features moved between two frames: the cue for a
// camera at rest (a still image stream), for the initialiser's start from
// rest and the estimator's zero-velocity factors. ROS-free.

#include "td_vio/frontend/feature_tracker.h"

#include <Eigen/Core>

#include <map>

namespace td_vio {

using FeatureObservations = std::map<int, Eigen::Vector2d>;  // id -> normalised image point

FeatureObservations observationsOf(const TrackedFrame& f);

// Median displacement of the features common to a and b, in pixels on the
// focal length `focal` (VINS-Mono's virtual 460 px); NaN when none is common.
double medianFeatureMotionPx(const FeatureObservations& a, const FeatureObservations& b, double focal, int* common);

}  // namespace td_vio
