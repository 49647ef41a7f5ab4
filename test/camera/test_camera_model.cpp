// Camera models: round trips over the whole image, Jacobians against central
// differences, and configuration errors that name the key.
#include "td_vio/camera/camera_model.h"
#include "td_vio/config/vins_config.h"

#include <gtest/gtest.h>

#include <fstream>
#include <random>

using namespace td_vio;
using Eigen::Vector2d;
using Eigen::Vector3d;

namespace {

std::string writeYaml(const std::string& name, const std::string& body) {
  const std::string path = ::testing::TempDir() + name;
  std::ofstream(path) << "%YAML:1.0\n" << body;
  return path;
}

// VINS-Mono's EuRoC camera, a 190 deg equidistant fisheye (a TUM-VI-like
// calibration) and a MEI camera.
const char* kKannalaBrandt =
    "model_type: KANNALA_BRANDT\ncamera_name: camera\nimage_width: 512\nimage_height: 512\n"
    "projection_parameters:\n   k2: 0.0034823894022493434\n   k3: 0.0007150348452162257\n"
    "   k4: -0.0020532361418706202\n   k5: 0.00020293673591811182\n   mu: 190.97847715128717\n"
    "   mv: 190.9733070521226\n   u0: 254.93170605935475\n   v0: 256.8974428996504\n";
// xi < 1 keeps every pixel of the image inside the model's valid region.
const char* kMei =
    "model_type: MEI\ncamera_name: camera\nimage_width: 752\nimage_height: 480\n"
    "mirror_parameters:\n   xi: 0.9512\n"
    "distortion_parameters:\n   k1: -0.1021\n   k2: 0.0496\n   p1: 0.00031\n   p2: -0.00022\n"
    "projection_parameters:\n   gamma1: 895.2\n   gamma2: 894.6\n   u0: 376.3\n   v0: 240.9\n";

class AllModels : public ::testing::TestWithParam<std::string> {
 protected:
  std::unique_ptr<CameraModel> camera() const {
    if (GetParam() == "PINHOLE") return loadCamera(TD_VIO_SOURCE_DIR "/config/euroc/euroc_config.yaml");
    if (GetParam() == "KANNALA_BRANDT") return loadCamera(writeYaml("kb.yaml", kKannalaBrandt));
    return loadCamera(writeYaml("mei.yaml", kMei));
  }
};

}  // namespace

TEST_P(AllModels, LiftThenProjectReturnsEveryPixel) {
  const auto cam = camera();
  EXPECT_EQ(cam->modelType(), GetParam());
  double worst = 0.0;
  int checked = 0;
  for (int v = 0; v <= cam->height(); v += 4) {
    for (int u = 0; u <= cam->width(); u += 4) {
      const Vector2d uv(u, v);
      const Vector3d ray = cam->liftRay(uv);
      Vector2d back;
      ASSERT_TRUE(cam->project(ray, &back)) << uv.transpose();
      worst = std::max(worst, (back - uv).norm());
      ++checked;
    }
  }
  // Both directions are solved to 1e-13 on the normalised plane.
  EXPECT_LT(worst, 1e-6) << "pixels checked: " << checked;
}

TEST_P(AllModels, ProjectThenLiftReturnsTheRay) {
  const auto cam = camera();
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  int n = 0;
  while (n < 500) {
    const Vector2d uv(u(rng) * cam->width(), u(rng) * cam->height());
    const Vector3d p_c = cam->liftRay(uv).normalized() * (0.5 + 10.0 * u(rng));
    Vector2d px;
    ASSERT_TRUE(cam->project(p_c, &px));
    EXPECT_LT((cam->liftRay(px).normalized() - p_c.normalized()).norm(), 1e-9);
    ++n;
  }
}

TEST_P(AllModels, JacobiansMatchCentralDifferences) {
  const auto cam = camera();
  std::mt19937 rng(4);
  std::uniform_real_distribution<double> u(0.05, 0.95);
  for (int i = 0; i < 200; ++i) {
    const Vector2d uv(u(rng) * cam->width(), u(rng) * cam->height());
    const Vector3d p_c = cam->liftRay(uv).normalized() * 3.0;
    Vector2d px;
    Eigen::Matrix<double, 2, 3> J;
    ASSERT_TRUE(cam->project(p_c, &px, &J));
    const double eps = 1e-6;
    Eigen::Matrix<double, 2, 3> J_num;
    for (int j = 0; j < 3; ++j) {
      Vector2d a, b;
      cam->project(p_c + eps * Vector3d::Unit(j), &a);
      cam->project(p_c - eps * Vector3d::Unit(j), &b);
      J_num.col(j) = (a - b) / (2 * eps);
    }
    // Pixels per metre at 3 m are ~100; 1e-5 relative agreement.
    EXPECT_LT((J - J_num).norm(), 1e-5 * J.norm()) << uv.transpose();

    Vector2d xy;
    Eigen::Matrix2d J_lift;
    if (!cam->lift(uv, &xy, &J_lift)) continue;  // rays behind the image plane (fisheye rim)
    const double h = 1e-4;
    Eigen::Matrix2d J_lift_num;
    for (int j = 0; j < 2; ++j) {
      Vector2d a, b;
      ASSERT_TRUE(cam->lift(uv + h * Vector2d::Unit(j), &a));
      ASSERT_TRUE(cam->lift(uv - h * Vector2d::Unit(j), &b));
      J_lift_num.col(j) = (a - b) / (2 * h);
    }
    EXPECT_LT((J_lift - J_lift_num).norm(), 1e-6 * J_lift.norm() + 1e-10) << uv.transpose();
  }
}

INSTANTIATE_TEST_SUITE_P(VinsModels, AllModels, ::testing::Values("PINHOLE", "KANNALA_BRANDT", "MEI"));

TEST(CameraModel, EurocPinholeMatchesItsCalibration) {
  const auto cam = loadCamera(TD_VIO_SOURCE_DIR "/config/euroc/euroc_config.yaml");
  EXPECT_EQ(cam->width(), 752);
  EXPECT_EQ(cam->height(), 480);
  // The principal point lifts to the optical axis.
  Vector2d xy;
  ASSERT_TRUE(cam->lift(Vector2d(363.0, 248.1), &xy));
  EXPECT_LT(xy.norm(), 1e-12);
  // Barrel distortion (k1 < 0): a corner pixel lifts further out than without it.
  ASSERT_TRUE(cam->lift(Vector2d(0.0, 0.0), &xy));
  EXPECT_GT(xy.norm(), Vector2d(363.0 / 461.6, 248.1 / 460.3).norm());
}

TEST(CameraModel, ErrorsNameTheKey) {
  auto expectError = [](const std::string& body, const std::string& needle) {
    const std::string path = writeYaml("bad_camera.yaml", body);
    try {
      loadCamera(path);
      ADD_FAILURE() << "expected ConfigError for " << needle;
    } catch (const ConfigError& e) {
      EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find(path), std::string::npos) << e.what();
    }
  };
  expectError("model_type: SCARAMUZZA\nimage_width: 752\nimage_height: 480\n", "SCARAMUZZA");
  expectError("image_width: 752\nimage_height: 480\n", "'model_type'");
  expectError("model_type: PINHOLE\nimage_width: 752\nimage_height: 480\n"
              "distortion_parameters:\n   k1: 0\n   k2: 0\n   p1: 0\n   p2: 0\n"
              "projection_parameters:\n   fx: 460\n   fy: 460\n   cx: 376\n",
              "'projection_parameters.cy'");
  expectError("model_type: MEI\nimage_width: 752\nimage_height: 480\n", "'mirror_parameters.xi'");
  expectError("model_type: PINHOLE\nimage_height: 480\n", "'image_width'");
}
