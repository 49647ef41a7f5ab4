#include "td_vio/camera/camera_model.h"

#include "td_vio/config/yaml_reader.h"

#include <Eigen/LU>

#include <cmath>

namespace td_vio {

using Eigen::Matrix2d;
using Eigen::Vector2d;
using Eigen::Vector3d;

bool CameraModel::lift(const Vector2d& uv, Vector2d* xy, Matrix2d* J) const {
  const Vector3d ray = liftRay(uv);
  if (!(ray.z() > 1e-12) || !ray.allFinite()) return false;
  *xy = ray.head<2>() / ray.z();
  if (J) {
    // Inverse function theorem on uv(xy) = project(x, y, 1).
    Vector2d uv_back;
    Eigen::Matrix<double, 2, 3> Jp;
    if (!project(Vector3d(xy->x(), xy->y(), 1.0), &uv_back, &Jp)) return false;
    *J = Jp.leftCols<2>().inverse();
  }
  return true;
}

// --- radial-tangential

Vector2d RadTan::distort(const Vector2d& p, Matrix2d* J) const {
  const double x = p.x(), y = p.y();
  const double r2 = x * x + y * y;
  const double radial = 1.0 + k1 * r2 + k2 * r2 * r2;
  const Vector2d d(x * radial + 2.0 * p1 * x * y + p2 * (r2 + 2.0 * x * x),
                   y * radial + p1 * (r2 + 2.0 * y * y) + 2.0 * p2 * x * y);
  if (J) {
    const double dradial = 2.0 * k1 + 4.0 * k2 * r2;  // d(radial)/d(r2) * 2
    (*J)(0, 0) = radial + dradial * x * x + 2.0 * p1 * y + 6.0 * p2 * x;
    (*J)(0, 1) = dradial * x * y + 2.0 * p1 * x + 2.0 * p2 * y;
    (*J)(1, 0) = dradial * x * y + 2.0 * p1 * x + 2.0 * p2 * y;
    (*J)(1, 1) = radial + dradial * y * y + 6.0 * p1 * y + 2.0 * p2 * x;
  }
  return d;
}

Vector2d RadTan::undistort(const Vector2d& p_d) const {
  Vector2d p = p_d;
  for (int it = 0; it < 30; ++it) {
    Matrix2d J;
    const Vector2d e = distort(p, &J) - p_d;
    if (e.squaredNorm() < 1e-26) break;
    p -= J.inverse() * e;
  }
  return p;
}

// --- PINHOLE

bool PinholeCamera::project(const Vector3d& P, Vector2d* uv, Eigen::Matrix<double, 2, 3>* J) const {
  if (!(P.z() > 1e-9)) return false;
  const Vector2d xy = P.head<2>() / P.z();
  Matrix2d Jd;
  const Vector2d d = dist_.distort(xy, J ? &Jd : nullptr);
  *uv = Vector2d(fx_ * d.x() + cx_, fy_ * d.y() + cy_);
  if (J) {
    Eigen::Matrix<double, 2, 3> Jxy;
    Jxy << 1.0 / P.z(), 0.0, -P.x() / (P.z() * P.z()), 0.0, 1.0 / P.z(), -P.y() / (P.z() * P.z());
    *J = Eigen::DiagonalMatrix<double, 2>(fx_, fy_) * Jd * Jxy;
  }
  return true;
}

Vector3d PinholeCamera::liftRay(const Vector2d& uv) const {
  const Vector2d xy = dist_.undistort(Vector2d((uv.x() - cx_) / fx_, (uv.y() - cy_) / fy_));
  return Vector3d(xy.x(), xy.y(), 1.0);
}

// --- KANNALA_BRANDT

double KannalaBrandtCamera::r(double t, double* dr) const {
  const double t2 = t * t;
  if (dr) *dr = 1.0 + t2 * (3.0 * k2_ + t2 * (5.0 * k3_ + t2 * (7.0 * k4_ + t2 * 9.0 * k5_)));
  return t * (1.0 + t2 * (k2_ + t2 * (k3_ + t2 * (k4_ + t2 * k5_))));
}

bool KannalaBrandtCamera::project(const Vector3d& P, Vector2d* uv, Eigen::Matrix<double, 2, 3>* J) const {
  const double rho = std::hypot(P.x(), P.y());
  const double n2 = P.squaredNorm();
  if (!(n2 > 1e-18)) return false;
  if (rho < 1e-9 * std::sqrt(n2)) {
    // On the axis r(theta)/rho -> 1/z: locally a pinhole.
    if (!(P.z() > 0.0)) return false;
    *uv = Vector2d(mu_ * P.x() / P.z() + u0_, mv_ * P.y() / P.z() + v0_);
    if (J) *J << mu_ / P.z(), 0.0, 0.0, 0.0, mv_ / P.z(), 0.0;
    return true;
  }
  const double theta = std::atan2(rho, P.z());
  double dr;
  const double rt = r(theta, &dr);
  const double s = rt / rho;  // pixel radius per unit of rho
  *uv = Vector2d(mu_ * s * P.x() + u0_, mv_ * s * P.y() + v0_);
  if (J) {
    // theta = atan2(rho, z): d(theta)/dP = (z x / rho, z y / rho, -rho) / |P|^2.
    const Vector3d dtheta(P.z() * P.x() / (rho * n2), P.z() * P.y() / (rho * n2), -rho / n2);
    const Vector3d drho(P.x() / rho, P.y() / rho, 0.0);
    const Vector3d ds = (dr * dtheta * rho - rt * drho) / (rho * rho);
    J->row(0) = mu_ * (s * Vector3d::UnitX() + P.x() * ds).transpose();
    J->row(1) = mv_ * (s * Vector3d::UnitY() + P.y() * ds).transpose();
  }
  return true;
}

Vector3d KannalaBrandtCamera::liftRay(const Vector2d& uv) const {
  const Vector2d m((uv.x() - u0_) / mu_, (uv.y() - v0_) / mv_);
  const double rd = m.norm();
  if (rd < 1e-12) return Vector3d(m.x(), m.y(), 1.0);
  double theta = rd;  // Newton on r(theta) = rd
  for (int it = 0; it < 30; ++it) {
    double dr;
    const double e = r(theta, &dr) - rd;
    if (std::abs(e) < 1e-14) break;
    theta -= e / dr;
  }
  const double c = m.x() / rd, s = m.y() / rd;
  return Vector3d(std::sin(theta) * c, std::sin(theta) * s, std::cos(theta));
}

// --- MEI

bool MeiCamera::project(const Vector3d& P, Vector2d* uv, Eigen::Matrix<double, 2, 3>* J) const {
  const double n = P.norm();
  const double D = P.z() + xi_ * n;
  if (!(n > 1e-12) || !(D > 1e-9 * n)) return false;
  const Vector2d m(P.x() / D, P.y() / D);
  Matrix2d Jd;
  const Vector2d d = dist_.distort(m, J ? &Jd : nullptr);
  *uv = Vector2d(gamma1_ * d.x() + u0_, gamma2_ * d.y() + v0_);
  if (J) {
    const Vector3d dD = xi_ * P / n + Vector3d::UnitZ();
    Eigen::Matrix<double, 2, 3> Jm;
    Jm.row(0) = (Vector3d::UnitX() / D - P.x() / (D * D) * dD).transpose();
    Jm.row(1) = (Vector3d::UnitY() / D - P.y() / (D * D) * dD).transpose();
    *J = Eigen::DiagonalMatrix<double, 2>(gamma1_, gamma2_) * Jd * Jm;
  }
  return true;
}

Vector3d MeiCamera::liftRay(const Vector2d& uv) const {
  const Vector2d m = dist_.undistort(Vector2d((uv.x() - u0_) / gamma1_, (uv.y() - v0_) / gamma2_));
  const double r2 = m.squaredNorm();
  const double lambda = (xi_ + std::sqrt(1.0 + (1.0 - xi_ * xi_) * r2)) / (1.0 + r2);
  return Vector3d(lambda * m.x(), lambda * m.y(), lambda - xi_);
}

// --- loading

std::unique_ptr<CameraModel> loadCamera(const std::string& yaml_path) {
  const YamlReader y(yaml_path);
  const std::string type = y.text("model_type");
  const int w = y.integer("image_width"), h = y.integer("image_height");
  if (w <= 0 || h <= 0) throw ConfigError(yaml_path + ": image_width and image_height must be positive");
  auto radtan = [&]() {
    RadTan d;
    d.k1 = y.number("distortion_parameters.k1");
    d.k2 = y.number("distortion_parameters.k2");
    d.p1 = y.number("distortion_parameters.p1");
    d.p2 = y.number("distortion_parameters.p2");
    return d;
  };
  auto positive = [&](const std::string& key) {
    const double v = y.number(key);
    if (!(v > 0.0)) throw ConfigError(yaml_path + ": key '" + key + "' must be positive");
    return v;
  };
  if (type == "PINHOLE") {
    const RadTan d = radtan();
    return std::make_unique<PinholeCamera>(w, h, positive("projection_parameters.fx"),
                                           positive("projection_parameters.fy"),
                                           y.number("projection_parameters.cx"),
                                           y.number("projection_parameters.cy"), d);
  }
  if (type == "KANNALA_BRANDT") {
    return std::make_unique<KannalaBrandtCamera>(
        w, h, y.number("projection_parameters.k2"), y.number("projection_parameters.k3"),
        y.number("projection_parameters.k4"), y.number("projection_parameters.k5"),
        positive("projection_parameters.mu"), positive("projection_parameters.mv"),
        y.number("projection_parameters.u0"), y.number("projection_parameters.v0"));
  }
  if (type == "MEI") {
    const double xi = y.number("mirror_parameters.xi");
    const RadTan d = radtan();
    return std::make_unique<MeiCamera>(w, h, xi, d, positive("projection_parameters.gamma1"),
                                       positive("projection_parameters.gamma2"),
                                       y.number("projection_parameters.u0"),
                                       y.number("projection_parameters.v0"));
  }
  throw ConfigError(yaml_path + ": key 'model_type' is '" + type +
                    "'; known models are PINHOLE, KANNALA_BRANDT and MEI");
}

}  // namespace td_vio
