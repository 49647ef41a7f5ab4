#include "td_vio/frontend/feature_motion.h"

#include <algorithm>
#include <cmath>
#include <vector>

namespace td_vio {

FeatureObservations observationsOf(const TrackedFrame& f) {
  FeatureObservations o;
  for (size_t i = 0; i < f.size(); ++i) o[f.ids[i]] = f.xy[i];
  return o;
}

double medianFeatureMotionPx(const FeatureObservations& a, const FeatureObservations& b, double focal, int* common) {
  std::vector<double> d;
  for (const auto& [id, xy] : b) {
    auto it = a.find(id);
    if (it != a.end()) d.push_back((xy - it->second).norm() * focal);
  }
  if (common) *common = static_cast<int>(d.size());
  if (d.empty()) return NAN;
  std::nth_element(d.begin(), d.begin() + d.size() / 2, d.end());
  return d[d.size() / 2];
}

}  // namespace td_vio
