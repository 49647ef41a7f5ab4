// The initialiser on real data: EuRoC's calibration run with real 200 Hz IMU
// and real AprilGrid corners, with the true timing (td 0) and with every image
// stamp 60 ms early (td +0.060). Scale against gt.tum (body poses in the target
// frame from PnP on the corners; not gravity-aligned, so only the scale and td
// are judged).
#include "td_vio/initialization/evaluation.h"
#include "td_vio/ros/imu_conversions.h"
#include "td_vio/ros/initial_state_conversions.h"

#include <gtest/gtest.h>

#include <fstream>

using namespace td_vio;

namespace {

const std::string kApril = TD_VIO_SOURCE_DIR "/../shared/data/euroc_imu_april/";
const std::string kConfig = TD_VIO_SOURCE_DIR "/config/euroc/euroc_config.yaml";

InitRecording loadApril(const std::string& bag, double td_true) {
  InitRecording rec;
  rec.frames = ros_adapter::readFeaturesFromBag(kApril + bag, "/feature_tracker/feature");
  rec.imu = ros_adapter::readImuFromBag(kApril + bag, "/imu0");
  rec.gt = readTumPoses(kApril + "gt.tum");
  rec.td_true = td_true;
  rec.config = kConfig;
  return rec;
}

void checkBag(const std::string& bag, double td_true) {
  if (!std::ifstream(kApril + bag)) GTEST_FAIL() << "shared data not found: " << kApril + bag;
  const InitRecording rec = loadApril(bag, td_true);
  ASSERT_GT(rec.frames.size(), 1000u);
  const InitializerOptions opt = InitializerOptions::load(kConfig);
  const ReplayOutcome r = replayInitializer(rec, opt);
  ASSERT_TRUE(r.initialised) << r.last_why_not;
  const double after = r.t_init - rec.frames.front().stamp;
  std::printf("%s: initialised %.2f s after the first frame (%d attempts, max %.1f ms), td %+.1f ms, scale error %.2f %%\n",
              bag.c_str(), after, r.attempts, r.ms_max, r.state.td * 1e3, 100 * r.error.scale);
  // The goals: within the first 5 s of motion (the run moves from its
  // first frame), scale within 5 % of gt.tum, td within 10 ms.
  EXPECT_LT(after, 5.0);
  EXPECT_LT(r.error.scale, 0.05);
  EXPECT_NEAR(r.state.td, td_true, 0.010);
  EXPECT_EQ(r.state.states.size(), static_cast<size_t>(opt.window_size));
}

}  // namespace

TEST(InitializerApril, TrueTiming) { checkBag("april_c0.bag", 0.0); }
TEST(InitializerApril, ImageStampsSixtyMillisecondsEarly) { checkBag("april_c+60.bag", 0.060); }
