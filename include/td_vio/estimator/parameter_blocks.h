#pragma once
// Parameter block layouts of the sliding window and their manifolds.
//   frame:         [p_w_b (3), q_w_b (4, Eigen order x y z w), v_w_b (3), td_k (1)]
//                  tangent [dp, dtheta, dv, dtd] (right perturbation); [dp, dtheta, dv]
//                  when td is not estimated
//   bias:          [ba (3), bg (3)]
//   extrinsic:   [p_b_c (3), q_b_c (4)], tangent [dp, dtheta]
//   landmark:    [p_w_f (3)]
// A visual residual depends on pose, velocity and td (the pose at t_k + td_k
// is propagated with the velocity) but, as in the paper's Jacobian, not on
// the biases. One block for pose, velocity and td and another for the biases
// keep each landmark's Schur elimination, whose cost grows with the square of
// the blocks it touches, at one block per observation.
//
// Factors give their Jacobians w.r.t. the tangent space in the ambient
// columns, with the column of q.w left zero; PlusJacobian is the matching
// 0/1 selection, so Ceres' product J_ambient * PlusJacobian is exactly the
// tangent-space Jacobian.

#include <ceres/manifold.h>

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace td_vio {

constexpr int kFrameSize = 11;    // pose, velocity, td
constexpr int kFrameTangent = 10;
constexpr int kBiasSize = 6;
constexpr int kPoseSize = 7;
constexpr int kPoseTangent = 6;
// Ambient offsets in a frame block and in a bias block.
constexpr int kFrameP = 0, kFrameQ = 3, kFrameV = 7, kFrameTd = 10;
constexpr int kBiasA = 0, kBiasG = 3;

class PoseManifold : public ceres::Manifold {
 public:
  int AmbientSize() const override { return kPoseSize; }
  int TangentSize() const override { return kPoseTangent; }
  bool Plus(const double* x, const double* delta, double* x_plus_delta) const override;
  bool PlusJacobian(const double* x, double* jacobian) const override;
  bool Minus(const double* y, const double* x, double* y_minus_x) const override;
  bool MinusJacobian(const double* x, double* jacobian) const override;
};

// estimate_td false: td is held (tangent 9), as a constant block would be.
class FrameStateManifold : public ceres::Manifold {
 public:
  explicit FrameStateManifold(bool estimate_td = true) : estimate_td_(estimate_td) {}
  int AmbientSize() const override { return kFrameSize; }
  int TangentSize() const override { return estimate_td_ ? kFrameTangent : kFrameTangent - 1; }
  bool Plus(const double* x, const double* delta, double* x_plus_delta) const override;
  bool PlusJacobian(const double* x, double* jacobian) const override;
  bool Minus(const double* y, const double* x, double* y_minus_x) const override;
  bool MinusJacobian(const double* x, double* jacobian) const override;

 private:
  bool estimate_td_;
};

// Tangent size of a block by its ambient size (7: pose, 11: frame with td).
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
