#include "td_vio/initialization/time_offset_search.h"

#include "td_vio/math/so3.h"

#include <Eigen/Cholesky>

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>
#include <string>

namespace td_vio {

GyroDelta integrateGyro(const ImuBuffer& imu, double t0, double t1, const Eigen::Vector3d& bg) {
  GyroDelta d;
  const std::vector<ImuSample> s = imu.between(t0, t1);
  for (size_t i = 1; i < s.size(); ++i) {
    const double dt = s[i].t - s[i - 1].t;
    if (dt <= 0.0) continue;
    const Eigen::Vector3d theta = (0.5 * (s[i - 1].gyr + s[i].gyr) - bg) * dt;
    const Eigen::Quaterniond dq = math::expQuat(theta);
    // q(bg + e) = q Exp(J e): d/d(bg) of the step is -Jr(theta) dt.
    d.J_bg = dq.toRotationMatrix().transpose() * d.J_bg - math::rightJacobian(theta) * dt;
    d.q = (d.q * dq).normalized();
  }
  return d;
}

RotationAlignment::RotationAlignment(const ImuBuffer& imu, std::vector<double> stamps,
                                     std::vector<Eigen::Quaterniond> q_c0_c,
                                     const Eigen::Matrix3d& R_b_c, int max_pair_gap)
    : imu_(imu), stamps_(std::move(stamps)) {
  const Eigen::Quaterniond q_b_c(R_b_c);
  const int K = static_cast<int>(stamps_.size());
  for (int i = 0; i < K; ++i)
    for (int j = i + 1; j < K && j <= i + max_pair_gap; ++j) {
      pairs_.emplace_back(i, j);
      q_b_vis_.push_back((q_b_c * q_c0_c[i].conjugate() * q_c0_c[j] * q_b_c.conjugate()).normalized());
    }
}

double RotationAlignment::cost(double td, const Eigen::Vector3d& bg0, int iterations,
                               Eigen::Vector3d* bg_out) const {
  const int K = static_cast<int>(stamps_.size());
  Eigen::Vector3d bg = bg0;
  std::vector<GyroDelta> d(K - 1);
  double c = 0.0;
  for (int it = 0; it <= iterations; ++it) {
    for (int k = 0; k + 1 < K; ++k) d[k] = integrateGyro(imu_, stamps_[k] + td, stamps_[k + 1] + td, bg);
    Eigen::Matrix3d H = Eigen::Matrix3d::Zero();
    Eigen::Vector3d g = Eigen::Vector3d::Zero();
    c = 0.0;
    for (size_t p = 0; p < pairs_.size(); ++p) {
      Eigen::Quaterniond q = Eigen::Quaterniond::Identity();
      Eigen::Matrix3d J = Eigen::Matrix3d::Zero();
      for (int k = pairs_[p].first; k < pairs_[p].second; ++k) {
        J = d[k].q.toRotationMatrix().transpose() * J + d[k].J_bg;
        q = q * d[k].q;
      }
      const Eigen::Vector3d r = math::logQuat(q.conjugate() * q_b_vis_[p]);
      c += r.squaredNorm();
      H += J.transpose() * J;
      g += J.transpose() * r;
    }
    if (it == iterations) break;
    bg += H.ldlt().solve(g);
  }
  if (bg_out) *bg_out = bg;
  return c;
}

bool searchTimeOffset(const ImuBuffer& imu, const std::vector<double>& stamps,
                      const std::vector<Eigen::Quaterniond>& q_c0_c, const Eigen::Matrix3d& R_b_c,
                      const TimeOffsetOptions& opt, TimeOffsetResult* res, std::string* why_not) {
  *res = TimeOffsetResult();
  auto fail = [&](const std::string& s) {
    if (why_not) *why_not = s;
    return false;
  };
  if (stamps.size() < 3 || stamps.size() != q_c0_c.size()) return fail("too few frames for the time-offset search");
  const double margin = opt.range + opt.coarse_step;
  if (imu.empty() || imu.front().t > stamps.front() - margin || imu.back().t < stamps.back() + margin)
    return fail("IMU does not cover the window +- the time-offset search range yet");
  const RotationAlignment ra(imu, stamps, q_c0_c, R_b_c, opt.max_pair_gap);
  const Eigen::Vector3d zero = Eigen::Vector3d::Zero();

  const int n = static_cast<int>(std::round(opt.range / opt.coarse_step));
  int best = 0;
  double best_cost = std::numeric_limits<double>::infinity();
  for (int i = -n; i <= n; ++i) {
    const double td = i * opt.coarse_step;
    const double c = ra.cost(td, zero, opt.bias_iterations);
    res->grid_td.push_back(td);
    res->grid_cost.push_back(c);
    if (c < best_cost) best_cost = c, best = i;
  }
  res->evaluations = 2 * n + 1;

  // Golden section on the bracket around the best node.
  const double phi = 0.5 * (std::sqrt(5.0) - 1.0);
  double a = (best - 1) * opt.coarse_step, b = (best + 1) * opt.coarse_step;
  double x1 = b - phi * (b - a), x2 = a + phi * (b - a);
  double f1 = ra.cost(x1, zero, opt.bias_iterations), f2 = ra.cost(x2, zero, opt.bias_iterations);
  res->evaluations += 2;
  while (b - a > opt.tolerance) {
    if (f1 < f2) {
      b = x2, x2 = x1, f2 = f1;
      x1 = b - phi * (b - a);
      f1 = ra.cost(x1, zero, opt.bias_iterations);
    } else {
      a = x1, x1 = x2, f1 = f2;
      x2 = a + phi * (b - a);
      f2 = ra.cost(x2, zero, opt.bias_iterations);
    }
    ++res->evaluations;
  }
  res->td = 0.5 * (a + b);
  res->cost = ra.cost(res->td, zero, opt.bias_iterations, &res->bg);

  // Uncertainty from the curvature: var(td) = 2 sigma_r^2 / C''.
  const double h = 0.005;
  const double cm = ra.cost(res->td - h, res->bg, 1), cp = ra.cost(res->td + h, res->bg, 1);
  res->evaluations += 3;
  const double curvature = (cm + cp - 2.0 * res->cost) / (h * h);
  const int dof = std::max(1, ra.residualCount() - 4);
  const double var_r = res->cost / dof;
  res->rms_rad = std::sqrt(res->cost / ra.residualCount());
  res->sigma = curvature > 0.0 ? std::sqrt(2.0 * var_r / curvature) : std::numeric_limits<double>::infinity();
  const bool at_edge = res->at_edge = std::abs(best) == n;
  // Distinct minimum: every offset 30 ms or more away must cost clearly more
  // (a flat curve when the rotation does not change, or a second minimum).
  res->contrast = std::numeric_limits<double>::infinity();
  for (int i = -n; i <= n; ++i)
    if (std::abs(i - best) * opt.coarse_step >= 0.03 - 1e-9)
      res->contrast = std::min(res->contrast, res->grid_cost[i + n] / std::max(best_cost, 1e-300));
  if (at_edge || !(res->sigma <= opt.max_sigma) || !(res->contrast >= opt.min_contrast)) {
    std::ostringstream ss;
    ss.precision(3);
    ss << "time offset not observable: best td " << res->td * 1e3 << " ms"
       << (at_edge ? " at the edge of the search range" : "") << ", sigma " << res->sigma * 1e3
       << " ms (max " << opt.max_sigma * 1e3 << " ms), contrast " << res->contrast << " (min "
       << opt.min_contrast << ")" << (at_edge ? "" : "; rotate the camera more");
    return fail(ss.str());
  }
  return true;
}

}  // namespace td_vio
