#include "td_vio/initialization/extrinsic_rotation_calibration.h"

#include "td_vio/initialization/time_offset_search.h"

#include <ceres/ceres.h>
#include <Eigen/Eigenvalues>
#include <Eigen/SVD>

#include <cmath>
#include <memory>
#include <sstream>

namespace td_vio {
namespace {

using Eigen::Matrix3d;
using Eigen::Matrix4d;
using Eigen::Quaterniond;
using Eigen::Vector3d;

// p * q = left(p) [w x y z]' = right(q) [w x y z]' of p.
Matrix4d leftProduct(const Quaterniond& p) {
  Matrix4d m;
  m << p.w(), -p.x(), -p.y(), -p.z(),
       p.x(), p.w(), -p.z(), p.y(),
       p.y(), p.z(), p.w(), -p.x(),
       p.z(), -p.y(), p.x(), p.w();
  return m;
}

Matrix4d rightProduct(const Quaterniond& q) {
  Matrix4d m;
  m << q.w(), -q.x(), -q.y(), -q.z(),
       q.x(), q.w(), q.z(), -q.y(),
       q.y(), -q.z(), q.w(), q.x(),
       q.z(), q.y(), -q.x(), q.w();
  return m;
}

struct RotationPair {
  Quaterniond q_bi_bj;  // gyroscope, at bias zero
  Matrix3d J_bg;        // q_bi_bj(bg) = q_bi_bj * Exp(J_bg bg)
  Quaterniond q_ci_cj;  // SfM
};

// Rotation residual of one pair: Log(q_bi_bj(bg)^-1 q_b_c q_ci_cj q_b_c^-1).
struct HandEyeResidual {
  explicit HandEyeResidual(const RotationPair& p) : p_(p) {}

  template <typename T>
  bool operator()(const T* q_b_c_raw, const T* bg_raw, T* r) const {
    const Eigen::Map<const Eigen::Quaternion<T>> q_b_c(q_b_c_raw);
    const Eigen::Matrix<T, 3, 1> dtheta = p_.J_bg.cast<T>() * Eigen::Map<const Eigen::Matrix<T, 3, 1>>(bg_raw);
    Eigen::Quaternion<T> dq(T(1), T(0.5) * dtheta.x(), T(0.5) * dtheta.y(), T(0.5) * dtheta.z());
    dq.normalize();
    const Eigen::Quaternion<T> q_gyro = p_.q_bi_bj.cast<T>() * dq;
    const Eigen::Quaternion<T> e = q_gyro.conjugate() * q_b_c * p_.q_ci_cj.cast<T>() * q_b_c.conjugate();
    const T s = e.w() < T(0) ? T(-2) : T(2);
    for (int i = 0; i < 3; ++i) r[i] = s * e.vec()[i];
    return true;
  }

  RotationPair p_;
};

}  // namespace

std::vector<CameraRotationPair> consecutiveRotationPairs(const std::vector<double>& stamps,
                                                         const std::vector<Quaterniond>& q_c0_c) {
  std::vector<CameraRotationPair> pairs;
  for (size_t k = 0; k + 1 < stamps.size() && k + 1 < q_c0_c.size(); ++k) {
    CameraRotationPair p;
    p.t0 = stamps[k];
    p.t1 = stamps[k + 1];
    p.q_c0_c1 = (q_c0_c[k].conjugate() * q_c0_c[k + 1]).normalized();
    pairs.push_back(p);
  }
  return pairs;
}

bool calibrateExtrinsicRotation(const ImuBuffer& imu, const std::vector<CameraRotationPair>& camera_pairs,
                                double td, const ExtrinsicRotationOptions& opt, ExtrinsicRotationResult* res,
                                std::string* why_not) {
  *res = ExtrinsicRotationResult();
  auto fail = [&](const std::string& s) {
    if (why_not) *why_not = s;
    return false;
  };
  if (camera_pairs.size() < 3) return fail("too few frame pairs for the camera-IMU rotation");
  for (const CameraRotationPair& c : camera_pairs)
    if (imu.empty() || imu.front().t > c.t0 + td || imu.back().t < c.t1 + td)
      return fail("IMU does not cover the frames of the camera-IMU rotation yet");

  std::vector<RotationPair> pairs;
  for (const CameraRotationPair& c : camera_pairs) {
    const GyroDelta g = integrateGyro(imu, c.t0 + td, c.t1 + td, Vector3d::Zero());
    pairs.push_back(RotationPair{g.q, g.J_bg, c.q_c0_c1});
  }
  const int P = static_cast<int>(pairs.size());

  // Linear start: the null vector of the stacked (left(q_b) - right(q_c)).
  Eigen::MatrixXd A(4 * P, 4);
  for (int p = 0; p < P; ++p)
    A.block<4, 4>(4 * p, 0) = leftProduct(pairs[p].q_bi_bj) - rightProduct(pairs[p].q_ci_cj);
  const Eigen::JacobiSVD<Eigen::MatrixXd> svd(A, Eigen::ComputeFullV);
  const Eigen::Vector4d x = svd.matrixV().col(3);
  Quaterniond q_b_c(x(0), x(1), x(2), x(3));
  q_b_c.normalize();

  // Rotation and gyroscope bias together, robust to pairs the SfM got wrong.
  double bg[3] = {0.0, 0.0, 0.0};
  ceres::Problem::Options po;
  po.manifold_ownership = ceres::TAKE_OWNERSHIP;
  ceres::Problem problem(po);
  problem.AddParameterBlock(q_b_c.coeffs().data(), 4, new ceres::EigenQuaternionManifold);
  problem.AddParameterBlock(bg, 3);
  for (const RotationPair& p : pairs)
    problem.AddResidualBlock(new ceres::AutoDiffCostFunction<HandEyeResidual, 3, 4, 3>(new HandEyeResidual(p)),
                             new ceres::HuberLoss(opt.huber_rad), q_b_c.coeffs().data(), bg);
  ceres::Solver::Options so;
  so.linear_solver_type = ceres::DENSE_QR;
  so.max_num_iterations = opt.max_iterations;
  so.num_threads = 1;
  ceres::Solver::Summary summary;
  ceres::Solve(so, &problem, &summary);
  q_b_c.normalize();

  // Information of the rotation (the bias marginalised), scaled by the
  // residuals' own spread: its weakest direction is what the motion left open.
  std::vector<double> residuals;
  ceres::CRSMatrix jac;
  ceres::Problem::EvaluateOptions eo;
  eo.apply_loss_function = false;
  problem.Evaluate(eo, nullptr, &residuals, nullptr, &jac);
  Eigen::MatrixXd J = Eigen::MatrixXd::Zero(jac.num_rows, jac.num_cols);
  for (int r = 0; r < jac.num_rows; ++r)
    for (int i = jac.rows[r]; i < jac.rows[r + 1]; ++i) J(r, jac.cols[i]) = jac.values[i];
  double ss = 0.0;
  for (double v : residuals) ss += v * v;
  const int n = static_cast<int>(residuals.size());
  res->rms_rad = std::sqrt(ss / (n / 3));
  res->pairs = P;
  res->R_b_c = q_b_c.toRotationMatrix();
  res->bg = Vector3d(bg[0], bg[1], bg[2]);
  const Eigen::Matrix<double, 6, 6> H = (J.transpose() * J).topLeftCorner<6, 6>();
  const Matrix3d H_rot = H.topLeftCorner<3, 3>() -
                         H.topRightCorner<3, 3>() * H.bottomRightCorner<3, 3>().ldlt().solve(H.bottomLeftCorner<3, 3>());
  const double var = n > 6 ? ss / (n - 6) : INFINITY;
  const double lambda_min = Eigen::SelfAdjointEigenSolver<Matrix3d>(H_rot).eigenvalues()(0);
  res->sigma = lambda_min > 0.0 ? std::sqrt(var / lambda_min) : INFINITY;
  if (!(res->sigma <= opt.max_sigma)) {
    std::ostringstream s;
    s.precision(2);
    s << "camera-IMU rotation not determined yet: " << res->sigma * 180.0 / M_PI << " deg along its weakest direction"
      << " (max " << opt.max_sigma * 180.0 / M_PI << "); rotate the camera about more than one axis";
    return fail(s.str());
  }
  return true;
}

}  // namespace td_vio
