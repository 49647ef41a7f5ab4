#include "td_vio/imu/midpoint_integration.h"

#include "td_vio/math/so3.h"

namespace td_vio {

using Eigen::Matrix3d;
using Eigen::Quaterniond;
using Eigen::Vector3d;

void ImuDelta::corrected(const Vector3d& dba, const Vector3d& dbg, Vector3d* alpha_c,
                         Vector3d* beta_c, Quaterniond* gamma_c) const {
  *alpha_c = alpha + J_bias.block<3, 3>(kP, 0) * dba + J_bias.block<3, 3>(kP, 3) * dbg;
  *beta_c = beta + J_bias.block<3, 3>(kV, 0) * dba + J_bias.block<3, 3>(kV, 3) * dbg;
  *gamma_c = (gamma * math::expQuat(J_bias.block<3, 3>(kTheta, 3) * dbg)).normalized();
}

void midpointStep(const ImuSample& s1, const Vector3d& ba, const Vector3d& bg, ImuDelta* d,
                  Matrix15d* F, Matrix15x18d* V) {
  const ImuSample& s0 = d->end;
  const double dt = s1.t - s0.t;
  const Matrix3d R0 = d->gamma.toRotationMatrix();
  const Vector3d w = 0.5 * (s0.gyr + s1.gyr) - bg;
  const Vector3d w_dt = w * dt;
  const Quaterniond dq = math::expQuat(w_dt);
  const Matrix3d dR = dq.toRotationMatrix();
  const Matrix3d R1 = R0 * dR;
  const Vector3d a0 = s0.acc - ba;
  const Vector3d a1 = s1.acc - ba;
  const Vector3d a_mid = 0.5 * (R0 * a0 + R1 * a1);

  // Linearisation (exact derivatives of this step, not the small-angle forms),
  // also valid for dt < 0.
  const Matrix3d Jr = math::rightJacobian(w_dt);
  const Matrix3d R0_a0x = R0 * math::skew(a0);
  const Matrix3d R1_a1x = R1 * math::skew(a1);
  const Matrix3d da_dtheta = -0.5 * (R0_a0x + R1_a1x * dR.transpose());
  const Matrix3d da_dba = -0.5 * (R0 + R1);
  const Matrix3d da_dbg = 0.5 * R1_a1x * Jr * dt;

  Matrix15d Fs = Matrix15d::Identity();
  Fs.block<3, 3>(kP, kTheta) = 0.5 * dt * dt * da_dtheta;
  Fs.block<3, 3>(kP, kV) = Matrix3d::Identity() * dt;
  Fs.block<3, 3>(kP, kBa) = 0.5 * dt * dt * da_dba;
  Fs.block<3, 3>(kP, kBg) = 0.5 * dt * dt * da_dbg;
  Fs.block<3, 3>(kTheta, kTheta) = dR.transpose();
  Fs.block<3, 3>(kTheta, kBg) = -Jr * dt;
  Fs.block<3, 3>(kV, kTheta) = dt * da_dtheta;
  Fs.block<3, 3>(kV, kBa) = dt * da_dba;
  Fs.block<3, 3>(kV, kBg) = dt * da_dbg;

  if (V) {
    // A gyro noise n at either end acts like a bias change of -n/2.
    const Matrix3d da_dng = -0.5 * da_dbg;
    V->setZero();
    V->block<3, 3>(kP, 0) = 0.25 * dt * dt * R0;
    V->block<3, 3>(kP, 3) = 0.5 * dt * dt * da_dng;
    V->block<3, 3>(kP, 6) = 0.25 * dt * dt * R1;
    V->block<3, 3>(kP, 9) = 0.5 * dt * dt * da_dng;
    V->block<3, 3>(kTheta, 3) = 0.5 * Jr * dt;
    V->block<3, 3>(kTheta, 9) = 0.5 * Jr * dt;
    V->block<3, 3>(kV, 0) = 0.5 * dt * R0;
    V->block<3, 3>(kV, 3) = dt * da_dng;
    V->block<3, 3>(kV, 6) = 0.5 * dt * R1;
    V->block<3, 3>(kV, 9) = dt * da_dng;
    V->block<3, 3>(kBa, 12) = Matrix3d::Identity() * dt;
    V->block<3, 3>(kBg, 15) = Matrix3d::Identity() * dt;
  }

  d->alpha += d->beta * dt + 0.5 * a_mid * dt * dt;
  d->beta += a_mid * dt;
  d->gamma = (d->gamma * dq).normalized();
  d->dt += dt;
  d->J_bias = Fs * d->J_bias;
  d->end = s1;
  if (F) *F = Fs;
}

}  // namespace td_vio
