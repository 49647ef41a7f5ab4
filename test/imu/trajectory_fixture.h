#pragma once
// A smooth trajectory with closed-form derivatives, and the IMU readings it
// produces, for testing the IMU core against exact values.

#include "td_vio/imu/imu_types.h"
#include "td_vio/math/so3.h"

#include <cmath>
#include <random>
#include <vector>

namespace td_vio {
namespace test_support {

// p_w_b(t) and R_w_b(t) = R0 * Exp(phi(t)) as sums of sinusoids; amplitudes in
// the range of a drone in a room (up to ~1.5 m/s, ~1.5 rad/s).
class SmoothTrajectory {
 public:
  explicit SmoothTrajectory(unsigned seed, double g = 9.81) : g_w_(0.0, 0.0, g) {
    std::mt19937 rng(seed);
    std::uniform_real_distribution<double> u(-1.0, 1.0);
    for (int i = 0; i < 3; ++i) {
      for (int h = 0; h < kHarmonics; ++h) {
        pos_amp_[i][h] = 0.5 * u(rng);
        pos_freq_[i][h] = 1.0 + 1.5 * (u(rng) + 1.0);
        pos_phase_[i][h] = 3.0 * u(rng);
        rot_amp_[i][h] = 0.3 * u(rng);
        rot_freq_[i][h] = 1.0 + 1.0 * (u(rng) + 1.0);
        rot_phase_[i][h] = 3.0 * u(rng);
      }
    }
    R0_ = math::expQuat(Eigen::Vector3d(u(rng), u(rng), u(rng))).toRotationMatrix();
  }

  Eigen::Vector3d p(double t) const { return series(pos_amp_, pos_freq_, pos_phase_, t, 0); }
  Eigen::Vector3d v(double t) const { return series(pos_amp_, pos_freq_, pos_phase_, t, 1); }
  Eigen::Vector3d a(double t) const { return series(pos_amp_, pos_freq_, pos_phase_, t, 2); }
  Eigen::Matrix3d R(double t) const {
    return R0_ * math::expQuat(series(rot_amp_, rot_freq_, rot_phase_, t, 0)).toRotationMatrix();
  }
  Eigen::Quaterniond q(double t) const { return Eigen::Quaterniond(R(t)); }
  // Body rate of R0 * Exp(phi): Jr(phi) * dphi/dt.
  Eigen::Vector3d omega_b(double t) const {
    const Eigen::Vector3d phi = series(rot_amp_, rot_freq_, rot_phase_, t, 0);
    return math::rightJacobian(phi) * series(rot_amp_, rot_freq_, rot_phase_, t, 1);
  }
  const Eigen::Vector3d& g_w() const { return g_w_; }

  ImuSample sample(double t, const Eigen::Vector3d& ba = Eigen::Vector3d::Zero(),
                   const Eigen::Vector3d& bg = Eigen::Vector3d::Zero()) const {
    ImuSample s;
    s.t = t;
    s.acc = R(t).transpose() * (a(t) + g_w_) + ba;
    s.gyr = omega_b(t) + bg;
    return s;
  }

  std::vector<ImuSample> samples(double t0, double t1, double rate,
                                 const Eigen::Vector3d& ba = Eigen::Vector3d::Zero(),
                                 const Eigen::Vector3d& bg = Eigen::Vector3d::Zero()) const {
    std::vector<ImuSample> out;
    const long n = std::lround((t1 - t0) * rate);
    for (long i = 0; i <= n; ++i) out.push_back(sample(t0 + i / rate, ba, bg));
    return out;
  }

  NavState state(double t, const Eigen::Vector3d& ba = Eigen::Vector3d::Zero(),
                 const Eigen::Vector3d& bg = Eigen::Vector3d::Zero()) const {
    NavState x;
    x.p_w_b = p(t);
    x.v_w_b = v(t);
    x.q_w_b = q(t);
    x.ba = ba;
    x.bg = bg;
    return x;
  }

 private:
  static constexpr int kHarmonics = 3;
  using Table = double[3][kHarmonics];
  static Eigen::Vector3d series(const Table& amp, const Table& freq, const Table& phase, double t,
                                int derivative) {
    Eigen::Vector3d out = Eigen::Vector3d::Zero();
    for (int i = 0; i < 3; ++i)
      for (int h = 0; h < kHarmonics; ++h) {
        const double w = freq[i][h], x = w * t + phase[i][h];
        switch (derivative) {
          case 0: out[i] += amp[i][h] * std::sin(x); break;
          case 1: out[i] += amp[i][h] * w * std::cos(x); break;
          default: out[i] -= amp[i][h] * w * w * std::sin(x); break;
        }
      }
    return out;
  }

  Eigen::Vector3d g_w_;
  Eigen::Matrix3d R0_;
  Table pos_amp_, pos_freq_, pos_phase_, rot_amp_, rot_freq_, rot_phase_;
};

}  // namespace test_support
}  // namespace td_vio
