#pragma once
// Shared by the SfM sources (sfm.cpp, sfm_bundle_adjustment.cpp): the frame
// poses and feature tracks, and the bundle adjustment that refines them.

#include "td_vio/initialization/sfm.h"

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <map>
#include <string>
#include <utility>
#include <vector>

namespace td_vio {
namespace sfm_internal {

// World (camera of the initial pair's first frame) to camera k: x_c = R x_w + t.
struct Pose {
  bool known = false;
  Eigen::Quaterniond q = Eigen::Quaterniond::Identity();
  Eigen::Vector3d t = Eigen::Vector3d::Zero();
};

struct Track {
  std::vector<std::pair<int, Eigen::Vector2d>> obs;  // (frame, xy)
  bool triangulated = false;
  Eigen::Vector3d p = Eigen::Vector3d::Zero();
};

// Refines the poses and the triangulated points in place (frame l fixed, the
// baseline to r keeps its length), dropping outliers; false with the reason.
bool bundleAdjust(int l, int r, const SfmOptions& opt, std::vector<Pose>* poses, std::map<int, Track>* tracks,
                  std::string* why_not);

}  // namespace sfm_internal
}  // namespace td_vio
