#pragma once
// Camera models of VINS-Mono's YAML (PINHOLE, KANNALA_BRANDT, MEI): projection
// of a point in the camera frame to pixels, lifting of a pixel to a ray, and
// both Jacobians. ROS-free.

#include <Eigen/Core>

#include <memory>
#include <string>

namespace td_vio {

class CameraModel {
 public:
  CameraModel(int width, int height) : width_(width), height_(height) {}
  virtual ~CameraModel() = default;

  virtual std::string modelType() const = 0;
  int width() const { return width_; }
  int height() const { return height_; }

  // Pixel of the point p_c (camera frame); false when the model cannot image it.
  // J: d(uv)/d(p_c).
  virtual bool project(const Eigen::Vector3d& p_c, Eigen::Vector2d* uv,
                       Eigen::Matrix<double, 2, 3>* J = nullptr) const = 0;

  // Ray through a pixel (not unit length), undistorted.
  virtual Eigen::Vector3d liftRay(const Eigen::Vector2d& uv) const = 0;

  // Undistorted normalised coordinates (x/z, y/z) of a pixel, and
  // J = d(xy)/d(uv); false when the ray does not point forward (z <= 0).
  bool lift(const Eigen::Vector2d& uv, Eigen::Vector2d* xy, Eigen::Matrix2d* J = nullptr) const;

 private:
  int width_, height_;
};

// Reads model_type, image_width, image_height and the model's parameters
// from a VINS-Mono YAML; throws ConfigError naming the file and key.
std::unique_ptr<CameraModel> loadCamera(const std::string& yaml_path);

// Radial-tangential distortion on the normalised plane (PINHOLE and MEI).
struct RadTan {
  double k1 = 0.0, k2 = 0.0, p1 = 0.0, p2 = 0.0;
  Eigen::Vector2d distort(const Eigen::Vector2d& xy, Eigen::Matrix2d* J = nullptr) const;
  // Inverse by Gauss-Newton from the distorted point.
  Eigen::Vector2d undistort(const Eigen::Vector2d& xy_d) const;
};

class PinholeCamera : public CameraModel {
 public:
  PinholeCamera(int width, int height, double fx, double fy, double cx, double cy, const RadTan& d)
      : CameraModel(width, height), fx_(fx), fy_(fy), cx_(cx), cy_(cy), dist_(d) {}
  std::string modelType() const override { return "PINHOLE"; }
  bool project(const Eigen::Vector3d& p_c, Eigen::Vector2d* uv,
               Eigen::Matrix<double, 2, 3>* J = nullptr) const override;
  Eigen::Vector3d liftRay(const Eigen::Vector2d& uv) const override;

 private:
  double fx_, fy_, cx_, cy_;
  RadTan dist_;
};

// Equidistant fisheye: r(theta) = theta + k2 theta^3 + k3 theta^5 + k4 theta^7 + k5 theta^9.
class KannalaBrandtCamera : public CameraModel {
 public:
  KannalaBrandtCamera(int width, int height, double k2, double k3, double k4, double k5, double mu,
                      double mv, double u0, double v0)
      : CameraModel(width, height), k2_(k2), k3_(k3), k4_(k4), k5_(k5), mu_(mu), mv_(mv), u0_(u0), v0_(v0) {}
  std::string modelType() const override { return "KANNALA_BRANDT"; }
  bool project(const Eigen::Vector3d& p_c, Eigen::Vector2d* uv,
               Eigen::Matrix<double, 2, 3>* J = nullptr) const override;
  Eigen::Vector3d liftRay(const Eigen::Vector2d& uv) const override;

 private:
  double r(double theta, double* dr = nullptr) const;
  double k2_, k3_, k4_, k5_, mu_, mv_, u0_, v0_;
};

// Unified (Mei) omnidirectional model: unit sphere, shift by xi, radial-tangential.
class MeiCamera : public CameraModel {
 public:
  MeiCamera(int width, int height, double xi, const RadTan& d, double gamma1, double gamma2,
            double u0, double v0)
      : CameraModel(width, height), xi_(xi), dist_(d), gamma1_(gamma1), gamma2_(gamma2), u0_(u0), v0_(v0) {}
  std::string modelType() const override { return "MEI"; }
  bool project(const Eigen::Vector3d& p_c, Eigen::Vector2d* uv,
               Eigen::Matrix<double, 2, 3>* J = nullptr) const override;
  Eigen::Vector3d liftRay(const Eigen::Vector2d& uv) const override;

 private:
  double xi_;
  RadTan dist_;
  double gamma1_, gamma2_, u0_, v0_;
};

}  // namespace td_vio
