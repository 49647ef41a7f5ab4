#include "td_vio/imu/propagation_cache.h"

#include "td_vio/math/so3.h"

#include <algorithm>
#include <sstream>
#include <stdexcept>

namespace td_vio {

using Eigen::Matrix3d;
using Eigen::Quaterniond;
using Eigen::Vector3d;

namespace {

struct ByTime {
  bool operator()(double t, const ImuSample& s) const { return t < s.t; }
  bool operator()(const ImuSample& s, double t) const { return s.t < t; }
};

void checkCovered(const std::vector<ImuSample>& samples, double t, const char* what) {
  if (samples.size() < 2 || !(t > samples.front().t && t < samples.back().t)) {
    std::ostringstream msg;
    msg.precision(17);
    msg << what << ": time " << t << " is outside the IMU readings ";
    if (samples.empty())
      msg << "(none)";
    else
      msg << "[" << samples.front().t << ", " << samples.back().t << "]";
    throw std::out_of_range(msg.str());
  }
}

ImuSample sampleAt(const std::vector<ImuSample>& samples, double t) {
  auto hi = std::lower_bound(samples.begin(), samples.end(), t, ByTime());
  if (hi->t == t) return *hi;
  return interpolateSample(*(hi - 1), *hi, t);
}

}  // namespace

PropagationCache::PropagationCache(double t_k, std::vector<ImuSample> samples, const Vector3d& ba,
                                   const Vector3d& bg, const BiasValidity& validity)
    : t_k_(t_k), samples_(std::move(samples)), validity_(validity) {
  for (size_t i = 1; i < samples_.size(); ++i)
    if (!(samples_[i].t > samples_[i - 1].t))
      throw std::invalid_argument("PropagationCache: IMU readings are not strictly time-ordered");
  checkCovered(samples_, t_k_, "PropagationCache");
  reset(ba, bg);
}

void PropagationCache::reset(const Vector3d& ba, const Vector3d& bg) {
  ba_ = ba;
  bg_ = bg;
  entries_.clear();
  entries_.emplace(t_k_, ImuDelta::start(sampleAt(samples_, t_k_)));
  last_valid_ = false;
}

bool PropagationCache::setBias(const Vector3d& ba, const Vector3d& bg) {
  if ((ba - ba_).norm() <= validity_.max_dba && (bg - bg_).norm() <= validity_.max_dbg)
    return false;
  reset(ba, bg);
  return true;
}

void PropagationCache::lookup(double t, ImuDelta* base, ImuSample* next) {
  checkCovered(samples_, t, "PropagationCache::delta");
  if (t >= t_k_) {
    auto it = std::prev(entries_.upper_bound(t));  // greatest stored time <= t
    ImuDelta d = it->second;
    auto s = std::upper_bound(samples_.begin(), samples_.end(), d.end.t, ByTime());
    for (; s->t <= t; ++s) {  // ends before samples_.end(): t < last reading
      midpointStep(*s, ba_, bg_, &d);
      ++steps_;
      it = entries_.emplace_hint(std::next(it), s->t, d);
    }
    *base = d;
    *next = *s;
  } else {
    auto it = entries_.lower_bound(t);  // least stored time >= t
    ImuDelta d = it->second;
    auto s = std::lower_bound(samples_.begin(), samples_.end(), d.end.t, ByTime());
    for (--s; s->t >= t; --s) {  // stops after samples_.begin(): t > first reading
      midpointStep(*s, ba_, bg_, &d);
      ++steps_;
      it = entries_.emplace_hint(it, s->t, d);
    }
    *base = d;
    *next = *s;
  }
}

ImuDelta PropagationCache::delta(double t) { return evaluate(t).d; }

const PropagationCache::AtTime& PropagationCache::evaluate(double t) {
  if (last_valid_ && last_.t == t) return last_;
  ImuDelta base;
  ImuSample next;
  lookup(t, &base, &next);

  // Fractional step from the reading at t_i to t, and its derivative w.r.t. t
  // (exact for the mid-point scheme, so the optimiser sees a consistent slope).
  const ImuSample& s_i = base.end;
  const double h = t - s_i.t;
  const double span = next.t - s_i.t;
  const Vector3d gyr_rate = (next.gyr - s_i.gyr) / span;
  const Vector3d acc_rate = (next.acc - s_i.acc) / span;
  AtTime& out = last_;
  out.t = t;
  out.d = base;
  const ImuSample s_t = h != 0.0 ? interpolateSample(s_i, next, t) : s_i;
  if (h != 0.0) {
    midpointStep(s_t, ba_, bg_, &out.d);
    ++steps_;
  }
  const Vector3d w = 0.5 * (s_i.gyr + s_t.gyr) - bg_;
  const Matrix3d dR = math::expQuat(w * h).toRotationMatrix();
  out.dtheta_dt = math::rightJacobian(w * h) * (w + 0.5 * h * gyr_rate);
  const Matrix3d R_i = base.gamma.toRotationMatrix();
  const Matrix3d R_t = R_i * dR;
  const Vector3d a0 = s_i.acc - ba_, a1 = s_t.acc - ba_;
  const Vector3d a_mid = 0.5 * (R_i * a0 + R_t * a1);
  const Vector3d da_mid = 0.5 * R_t * (math::skew(out.dtheta_dt) * a1 + acc_rate);
  out.dbeta_dt = a_mid + h * da_mid;
  out.dalpha_dt = base.beta + a_mid * h + 0.5 * h * h * da_mid;
  out.gyr_t = s_t.gyr;
  last_valid_ = true;
  return out;
}

PropagatedState PropagationCache::propagate(const NavState& x_k, double td, const Vector3d& g_w) {
  setBias(x_k.ba, x_k.bg);
  const double t = t_k_ + td;
  const AtTime& e = evaluate(t);
  const ImuDelta& d = e.d;

  Vector3d alpha, beta;
  Quaterniond gamma;
  const Vector3d dbg = x_k.bg - bg_;
  d.corrected(x_k.ba - ba_, dbg, &alpha, &beta, &gamma);
  const Matrix3d R_w_k = x_k.q_w_b.toRotationMatrix();

  PropagatedState out;
  out.t = t;
  out.td = td;
  out.p_w_b = x_k.p_w_b + x_k.v_w_b * td - 0.5 * g_w * td * td + R_w_k * alpha;
  out.v_w_b = x_k.v_w_b - g_w * td + R_w_k * beta;
  out.q_w_b = (x_k.q_w_b * gamma).normalized();
  out.omega_b = e.gyr_t - x_k.bg;

  auto& J = out.J_state;
  J.block<3, 3>(0, kP).setIdentity();
  J.block<3, 3>(0, kTheta) = -R_w_k * math::skew(alpha);
  J.block<3, 3>(0, kV) = Matrix3d::Identity() * td;
  J.block<3, 3>(0, kBa) = R_w_k * d.J_bias.block<3, 3>(kP, 0);
  J.block<3, 3>(0, kBg) = R_w_k * d.J_bias.block<3, 3>(kP, 3);
  J.block<3, 3>(3, kTheta) = gamma.toRotationMatrix().transpose();
  J.block<3, 3>(3, kBg) = d.J_bias.block<3, 3>(kTheta, 3);
  J.block<3, 3>(6, kTheta) = -R_w_k * math::skew(beta);
  J.block<3, 3>(6, kV).setIdentity();
  J.block<3, 3>(6, kBa) = R_w_k * d.J_bias.block<3, 3>(kV, 0);
  J.block<3, 3>(6, kBg) = R_w_k * d.J_bias.block<3, 3>(kV, 3);

  // The bias correction rotates the rate into the corrected end frame.
  const Matrix3d R_corr = math::expQuat(d.J_bias.block<3, 3>(kTheta, 3) * dbg).toRotationMatrix();
  out.J_td.segment<3>(0) = x_k.v_w_b - g_w * td + R_w_k * e.dalpha_dt;
  out.J_td.segment<3>(3) = R_corr.transpose() * e.dtheta_dt;
  out.J_td.segment<3>(6) = -g_w + R_w_k * e.dbeta_dt;
  return out;
}

ImuDelta integrateDirect(double t_k, const std::vector<ImuSample>& samples, double t,
                         const Vector3d& ba, const Vector3d& bg, uint64_t* steps) {
  checkCovered(samples, t_k, "integrateDirect");
  checkCovered(samples, t, "integrateDirect");
  ImuDelta d = ImuDelta::start(sampleAt(samples, t_k));
  uint64_t n = 0;
  if (t >= t_k) {
    auto s = std::upper_bound(samples.begin(), samples.end(), t_k, ByTime());
    for (; s->t <= t; ++s, ++n) midpointStep(*s, ba, bg, &d);
    if (t != d.end.t) {
      midpointStep(interpolateSample(d.end, *s, t), ba, bg, &d);
      ++n;
    }
  } else {
    auto s = std::lower_bound(samples.begin(), samples.end(), t_k, ByTime());
    for (--s; s->t >= t; --s, ++n) midpointStep(*s, ba, bg, &d);
    if (t != d.end.t) {
      midpointStep(interpolateSample(d.end, *s, t), ba, bg, &d);
      ++n;
    }
  }
  if (steps) *steps += n;
  return d;
}

}  // namespace td_vio
