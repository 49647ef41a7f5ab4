#include "td_vio/estimator/parameter_blocks.h"

#include "td_vio/math/so3.h"

#include <algorithm>

namespace td_vio {

namespace {

void posePlus(const double* x, const double* delta, double* out) {
  Eigen::Map<const Eigen::Vector3d> p(x), dp(delta), dtheta(delta + 3);
  Eigen::Map<const Eigen::Quaterniond> q(x + 3);
  Eigen::Map<Eigen::Vector3d> p_out(out);
  Eigen::Map<Eigen::Quaterniond> q_out(out + 3);
  p_out = p + dp;
  q_out = (q * math::expQuat(dtheta)).normalized();
}

void poseMinus(const double* y, const double* x, double* out) {
  Eigen::Map<const Eigen::Vector3d> py(y), px(x);
  Eigen::Map<const Eigen::Quaterniond> qy(y + 3), qx(x + 3);
  Eigen::Map<Eigen::Vector3d> dp(out), dtheta(out + 3);
  dp = py - px;
  dtheta = math::logQuat(qx.conjugate() * qy);
}

// Selection matrices: tangent j <-> ambient ambientColumn(j).
void selection(int ambient, int tangent, double* J, bool plus) {
  const int rows = plus ? ambient : tangent, cols = plus ? tangent : ambient;
  std::fill(J, J + rows * cols, 0.0);
  for (int j = 0; j < tangent; ++j) {
    const int a = ambientColumn(ambient, j);
    if (plus) J[a * cols + j] = 1.0;
    else J[j * cols + a] = 1.0;
  }
}

}  // namespace

void blockMinus(const double* y, const double* x, int ambient, double* out) {
  if (ambient == kPoseSize) {
    poseMinus(y, x, out);
  } else if (ambient == kFrameSize) {
    poseMinus(y, x, out);
    for (int i = kFrameV; i < kFrameSize; ++i) out[i - 1] = y[i] - x[i];
  } else {
    for (int i = 0; i < ambient; ++i) out[i] = y[i] - x[i];
  }
}

bool PoseManifold::Plus(const double* x, const double* delta, double* out) const {
  posePlus(x, delta, out);
  return true;
}
bool PoseManifold::PlusJacobian(const double*, double* J) const {
  selection(kPoseSize, kPoseTangent, J, true);
  return true;
}
bool PoseManifold::Minus(const double* y, const double* x, double* out) const {
  poseMinus(y, x, out);
  return true;
}
bool PoseManifold::MinusJacobian(const double*, double* J) const {
  selection(kPoseSize, kPoseTangent, J, false);
  return true;
}

bool FrameStateManifold::Plus(const double* x, const double* delta, double* out) const {
  posePlus(x, delta, out);
  for (int i = kFrameV; i < kFrameTd; ++i) out[i] = x[i] + delta[i - 1];
  out[kFrameTd] = x[kFrameTd] + (estimate_td_ ? delta[kFrameTd - 1] : 0.0);
  return true;
}
bool FrameStateManifold::PlusJacobian(const double*, double* J) const {
  selection(kFrameSize, TangentSize(), J, true);
  return true;
}
bool FrameStateManifold::Minus(const double* y, const double* x, double* out) const {
  double full[kFrameTangent];
  blockMinus(y, x, kFrameSize, full);
  std::copy(full, full + TangentSize(), out);
  return true;
}
bool FrameStateManifold::MinusJacobian(const double*, double* J) const {
  selection(kFrameSize, TangentSize(), J, false);
  return true;
}

}  // namespace td_vio
