#pragma once
// Pose at the corrected image time t_k + td_k by IMU propagation from the state
// at t_k, with the paper's section 4.4 cache: an ordered map (red-black tree)
// from IMU reading time t_i to the integral from t_k to t_i. The integral does
// not depend on the pose or velocity at t_k, so entries survive every
// optimisation iteration; a new td_k costs the readings not yet visited plus
// one fractional step.
//
// Negative offsets integrate backwards from t_k (dt < 0) rather than forwards
// from frame k-1: the visual factor of frame k then depends on frame k's state
// alone, whatever the sign of td_k, and the same mid-point scheme and
// Jacobians apply.

#include "td_vio/imu/imu_types.h"
#include "td_vio/imu/midpoint_integration.h"

#include <cstdint>
#include <map>
#include <vector>

namespace td_vio {

struct PropagatedState {
  double t = 0.0;   // t_k + td
  double td = 0.0;
  Eigen::Vector3d p_w_b = Eigen::Vector3d::Zero();
  Eigen::Vector3d v_w_b = Eigen::Vector3d::Zero();
  Eigen::Quaterniond q_w_b = Eigen::Quaterniond::Identity();
  Eigen::Vector3d omega_b = Eigen::Vector3d::Zero();  // bias-corrected rate at t
  // Rows [p, theta, v] of the propagated state (theta: right perturbation at t)
  // w.r.t. the error state at t_k, columns by ImuStateIndex.
  Eigen::Matrix<double, 9, 15> J_state = Eigen::Matrix<double, 9, 15>::Zero();
  Eigen::Matrix<double, 9, 1> J_td = Eigen::Matrix<double, 9, 1>::Zero();
};

class PropagationCache {
 public:
  // samples: time-ordered raw readings strictly covering every time that will
  // be queried (e.g. ImuBuffer::around(t_k, 0.25)). ba, bg: linearisation biases.
  PropagationCache(double t_k, std::vector<ImuSample> samples, const Eigen::Vector3d& ba,
                   const Eigen::Vector3d& bg, const BiasValidity& validity = BiasValidity());

  // Moves the biases the queries are evaluated at. Beyond first-order validity
  // the entries are dropped and integration restarts at the new biases;
  // returns true then.
  bool setBias(const Eigen::Vector3d& ba, const Eigen::Vector3d& bg);

  // Integral from t_k to t at the linearisation biases (std::out_of_range
  // outside the readings).
  ImuDelta delta(double t);

  // State at t_k + td from the state at t_k (whose biases are passed to
  // setBias first), with Jacobians w.r.t. x_k and td.
  // g_w: gravity reaction (0, 0, |g|).
  PropagatedState propagate(const NavState& x_k, double td, const Eigen::Vector3d& g_w);

  double frameTime() const { return t_k_; }
  size_t entries() const { return entries_.size(); }
  uint64_t steps() const { return steps_; }
  double firstTime() const { return samples_.front().t; }
  double lastTime() const { return samples_.back().t; }

 private:
  // Integral to the reading time at or before t (after t when t < t_k), and
  // the neighbouring reading on the far side of t.
  void lookup(double t, ImuDelta* base, ImuSample* next);
  void reset(const Eigen::Vector3d& ba, const Eigen::Vector3d& bg);

  // Integral to t with its derivative w.r.t. t. Every visual residual of a
  // frame asks for the same t within one evaluation, so the last one is kept.
  struct AtTime {
    double t = 0.0;
    ImuDelta d;
    Eigen::Vector3d dalpha_dt, dbeta_dt, dtheta_dt;  // dtheta_dt: right rate at t
    Eigen::Vector3d gyr_t;                           // raw rate reading at t
  };
  const AtTime& evaluate(double t);

  double t_k_;
  std::vector<ImuSample> samples_;
  Eigen::Vector3d ba_, bg_;
  BiasValidity validity_;
  std::map<double, ImuDelta> entries_;
  AtTime last_;
  bool last_valid_ = false;
  uint64_t steps_ = 0;
};

// The naive alternative the cache replaces: integrate from t_k to t through
// the readings every time. Same arithmetic as the cache, so both agree to
// rounding. Adds the steps taken to *steps if given.
ImuDelta integrateDirect(double t_k, const std::vector<ImuSample>& samples, double t,
                         const Eigen::Vector3d& ba, const Eigen::Vector3d& bg,
                         uint64_t* steps = nullptr);

}  // namespace td_vio
