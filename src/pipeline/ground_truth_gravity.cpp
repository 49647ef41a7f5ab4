#include "td_vio/pipeline/ground_truth_gravity.h"

#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>

namespace td_vio {

void GroundTruthGravity::addImu(const ImuSample& s) {
  NavState x;
  if (!interpolateGroundTruth(gt_, s.t, &x)) return;
  g_sum_ += x.q_w_b * s.acc;
  ++readings_;
}

double GroundTruthGravity::alignZUp(std::vector<GroundTruthState>* gt) const {
  if (readings_ < kMinReadings) return 0.0;
  const Eigen::Vector3d up = g_sum_.normalized();
  const Eigen::Quaterniond q_align = Eigen::Quaterniond::FromTwoVectors(up, Eigen::Vector3d::UnitZ());
  const double angle = std::acos(std::min(1.0, up.z())) * 180.0 / M_PI;
  if (!(angle > kMaxTiltDeg)) return 0.0;
  for (GroundTruthState& g : *gt) {
    g.x.p_w_b = q_align * g.x.p_w_b;
    g.x.v_w_b = q_align * g.x.v_w_b;
    g.x.q_w_b = (q_align * g.x.q_w_b).normalized();
  }
  return angle;
}

}  // namespace td_vio
