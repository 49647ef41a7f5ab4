#pragma once
// Parameter block layouts of the sliding window and their manifolds.
//   frame state: [p_w_b (3), q_w_b (4, Eigen order x y z w), v_w_b (3), ba (3), bg (3)]
//                tangent [dp, dtheta, dv, dba, dbg] in ImuStateIndex order (right perturbation)
//   td:          [td_k]
//   extrinsic:   [p_b_c (3), q_b_c (4)], tangent [dp, dtheta]
//   landmark:    [p_w_f (3)]
// Pose, velocity and biases share one block so that each visual residual
// touches few blocks: the Schur elimination's cost grows with the square of
// the blocks per landmark.
//
// Factors give their Jacobians w.r.t. the tangent space in the ambient
// columns, with the column of q.w left zero; PlusJacobian is the matching
// 0/1 selection, so Ceres' product J_ambient * PlusJacobian is exactly the
// tangent-space Jacobian.

#include <ceres/manifold.h>

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace td_vio {

constexpr int kFrameSize = 16;
constexpr int kFrameTangent = 15;
constexpr int kPoseSize = 7;
constexpr int kPoseTangent = 6;
// Ambient offsets in a frame state block.
constexpr int kFrameP = 0, kFrameQ = 3, kFrameV = 7, kFrameBa = 10, kFrameBg = 13;

class PoseManifold : public ceres::Manifold {
 public:
  int AmbientSize() const override { return kPoseSize; }
  int TangentSize() const override { return kPoseTangent; }
  bool Plus(const double* x, const double* delta, double* x_plus_delta) const override;
  bool PlusJacobian(const double* x, double* jacobian) const override;
  bool Minus(const double* y, const double* x, double* y_minus_x) const override;
  bool MinusJacobian(const double* x, double* jacobian) const override;
};

class FrameStateManifold : public ceres::Manifold {
 public:
  int AmbientSize() const override { return kFrameSize; }
  int TangentSize() const override { return kFrameTangent; }
  bool Plus(const double* x, const double* delta, double* x_plus_delta) const override;
  bool PlusJacobian(const double* x, double* jacobian) const override;
  bool Minus(const double* y, const double* x, double* y_minus_x) const override;
  bool MinusJacobian(const double* x, double* jacobian) const override;
};

// Tangent size of a block by its ambient size (7: pose, 16: frame state).
inline int tangentSize(int ambient) { return ambient == kPoseSize ? kPoseTangent : ambient == kFrameSize ? kFrameTangent : ambient; }
// Ambient column of tangent column j.
inline int ambientColumn(int ambient, int j) { return (ambient == kPoseSize || ambient == kFrameSize) && j >= 6 ? j + 1 : j; }
// y - x on the block's manifold.
void blockMinus(const double* y, const double* x, int ambient, double* out);

inline Eigen::Map<const Eigen::Vector3d> posePosition(const double* pose) {
  return Eigen::Map<const Eigen::Vector3d>(pose);
}
inline Eigen::Map<const Eigen::Quaterniond> poseRotation(const double* pose) {
  return Eigen::Map<const Eigen::Quaterniond>(pose + 3);
}

}  // namespace td_vio
