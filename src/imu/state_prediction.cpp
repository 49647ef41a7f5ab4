#include "td_vio/imu/state_prediction.h"

namespace td_vio {

NavState predictState(const NavState& x_i, const ImuDelta& delta, const Eigen::Vector3d& g_w) {
  NavState x = x_i;
  const double dt = delta.dt;
  const Eigen::Matrix3d R_w_i = x_i.q_w_b.toRotationMatrix();
  x.p_w_b = x_i.p_w_b + x_i.v_w_b * dt - 0.5 * g_w * dt * dt + R_w_i * delta.alpha;
  x.v_w_b = x_i.v_w_b - g_w * dt + R_w_i * delta.beta;
  x.q_w_b = (x_i.q_w_b * delta.gamma).normalized();
  return x;
}

}  // namespace td_vio
