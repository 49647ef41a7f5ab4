// Regression test of td_vio_run on the real EuRoC calibration bags (real IMU,
// real AprilGrid detections as VINS-Mono features): ATE against the PnP
// ground truth and the time offset, with and without a 60 ms shift. The
// estimator starts from the ground-truth pose (td 0, gyroscope bias fitted),
// so that this test follows the estimator alone.
#include "td_vio/io/euroc_csv.h"

#include <gtest/gtest.h>
#include <Eigen/Geometry>

#include <algorithm>
#include <cstdlib>
#include <fstream>
#include <sstream>

using namespace td_vio;

namespace {

const std::string kData = TD_VIO_SOURCE_DIR "/../shared/data/euroc_imu_april";

struct Result {
  double ate = NAN, td_median_err = NAN, td_p95_err = NAN;
  size_t poses = 0;
};

double percentile(std::vector<double> v, double p) {
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, static_cast<size_t>(p * v.size()))];
}

Result run(const std::string& bag, double true_td) {
  const std::string out = ::testing::TempDir() + "td_vio_run_" + std::to_string(static_cast<int>(1e3 * true_td));
  const std::string cmd = std::string(TD_VIO_RUN) + " --config " TD_VIO_SOURCE_DIR "/config/euroc/euroc_config_td.yaml --bag " +
                          kData + "/" + bag + " --out " + out + " --gt " + kData + "/gt.tum --init ground-truth 2>/dev/null";
  Result r;
  if (std::system(cmd.c_str()) != 0) {
    ADD_FAILURE() << "td_vio_run failed: " << cmd;
    return r;
  }
  const auto est = readTumTrajectory(out + "/trajectory.tum");
  const auto gt = readTumTrajectory(kData + "/gt.tum");
  // SE(3) alignment is independent of the ground truth's world frame.
  std::vector<Eigen::Vector3d> a, b;
  for (const auto& e : est) {
    NavState x;
    if (interpolateGroundTruth(gt, e.t, &x)) a.push_back(e.x.p_w_b), b.push_back(x.p_w_b);
  }
  Eigen::Matrix3Xd A(3, a.size()), B(3, b.size());
  for (size_t i = 0; i < a.size(); ++i) A.col(i) = a[i], B.col(i) = b[i];
  const Eigen::Matrix4d T = Eigen::umeyama(A, B, false);
  r.ate = std::sqrt((((T.topLeftCorner<3, 3>() * A).colwise() + T.topRightCorner<3, 1>()) - B).colwise().squaredNorm().mean());
  r.poses = a.size();

  std::ifstream tdb(out + "/td_bias.csv");
  std::string line;
  std::vector<double> err;
  double t0 = NAN;
  while (std::getline(tdb, line)) {
    if (line.empty() || line[0] == '#') continue;
    std::istringstream ss(line);
    double stamp, tc, td;
    char c;
    ss >> stamp >> c >> tc >> c >> td;
    if (std::isnan(t0)) t0 = stamp;
    if (stamp > t0 + 10.0) err.push_back(std::abs(td - true_td));
  }
  r.td_median_err = percentile(err, 0.5);
  r.td_p95_err = percentile(err, 0.95);

  // vins_result_no_loop.csv: VINS-Mono's 11 values and a trailing comma per row.
  std::ifstream vins(out + "/vins_result_no_loop.csv");
  size_t rows = 0;
  while (std::getline(vins, line)) {
    ++rows;
    EXPECT_EQ(std::count(line.begin(), line.end(), ','), 11) << line;
    EXPECT_EQ(line.back(), ',');
  }
  EXPECT_EQ(rows, est.size());
  std::printf("%s: %zu poses, ATE %.3f m, td error after 10 s: median %.1f ms, p95 %.1f ms\n", bag.c_str(), r.poses,
              r.ate, 1e3 * r.td_median_err, 1e3 * r.td_p95_err);
  return r;
}

}  // namespace

TEST(RunnerRealData, AprilBagsWithAndWithoutOffset) {
  if (!std::ifstream(kData + "/april_c0.bag")) GTEST_FAIL() << "shared EuRoC data not found at " << kData;
  const Result c0 = run("april_c0.bag", 0.0);
  const Result c60 = run("april_c+60.bag", 0.060);
  // The run is deterministic (iteration limit, one thread); measured on the
  // reference machine: 0.014 m and 0.015 m, td errors median 0.8 ms, p95
  // 3.5 ms. Changes of the solver's floating-point order moved the ATE by up
  // to 0.006 m; the bounds leave about twice that for differences across
  // machines and compilers.
  EXPECT_GT(c0.poses, 1300u);  // the 1.1 s without features is survived without a reset
  EXPECT_GT(c60.poses, 1300u);
  EXPECT_LT(c0.ate, 0.027);
  EXPECT_LT(c60.ate, 0.027);
  EXPECT_LT(c0.td_median_err, 0.002);
  EXPECT_LT(c60.td_median_err, 0.002);
  EXPECT_LT(c0.td_p95_err, 0.006);
  EXPECT_LT(c60.td_p95_err, 0.006);
}
