// The estimator driver and the initialiser feed on a real stream (the EuRoC
// calibration flight's IMU and AprilGrid features, image stamps 60 ms early):
// an initial state from elsewhere used once its frames are here, whenever it
// arrives; a refused state and restarts ask for another; an IMU jump back
// starts a fresh stream. The feed lets a frame join only once the IMU reaches
// past it.
#include "td_vio/pipeline/estimator_driver.h"
#include "td_vio/pipeline/initializer_feed.h"
#include "td_vio/ros/imu_conversions.h"
#include "td_vio/ros/initial_state_conversions.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <optional>

using namespace td_vio;

namespace {

const std::string kBag = TD_VIO_SOURCE_DIR "/../shared/data/euroc_imu_april/april_c+60.bag";
const std::string kConfig = TD_VIO_SOURCE_DIR "/config/euroc/euroc_config_td.yaml";

// The bag's stream in time order: before each frame the IMU up to 0.3 s past it.
struct Stream {
  std::vector<ImuSample> imu;
  std::vector<TrackedFrame> frames;
  std::vector<size_t> imu_before;  // per frame: readings to push before it
};

const Stream& stream() {
  static const Stream s = [] {
    Stream s;
    s.imu = ros_adapter::readImuFromBag(kBag, "/imu0");
    s.frames = ros_adapter::readFeaturesFromBag(kBag, "/feature_tracker/feature");
    size_t n = 0;
    for (const TrackedFrame& f : s.frames) {
      while (n < s.imu.size() && s.imu[n].t <= f.stamp + 0.3) ++n;
      s.imu_before.push_back(n);
    }
    return s;
  }();
  return s;
}

EstimatorOptions deterministicOptions() {
  EstimatorOptions o = EstimatorOptions::load(kConfig);
  o.setDeterministic();
  return o;
}

bool has(const std::vector<DriverEvent>& events, DriverEvent::Kind kind) {
  return std::any_of(events.begin(), events.end(), [&](const DriverEvent& e) { return e.kind == kind; });
}

// Plays frames [0, until) into the driver (and the feed, when given), with
// the IMU before each; offers the feed's state `delay` frames after it came.
struct Played {
  std::vector<EstimatorOutput> outputs;
  std::vector<DriverEvent> events;
  double state_stamp = NAN;  // newest frame of the state used
};

Played play(EstimatorDriver* driver, InitializerFeed* feed, size_t until, size_t delay) {
  const Stream& s = stream();
  Played r;
  size_t next_imu = 0;
  std::optional<InitialState> pending;
  size_t pending_since = 0;
  for (size_t k = 0; k < until && k < s.frames.size(); ++k) {
    for (; next_imu < s.imu_before[k]; ++next_imu) {
      driver->addImu(s.imu[next_imu]);
      bool new_stream = false;
      std::string message;
      if (feed) feed->addImu(s.imu[next_imu], &new_stream, &message);
    }
    driver->addFrame(s.frames[k]);
    if (feed && !pending && std::isnan(r.state_stamp)) {
      feed->addFrame(s.frames[k]);
      InitialState st;
      InitializerReport report;
      if (feed->poll(&st, &report)) pending = st, pending_since = k;
    }
    if (pending && k >= pending_since + delay) {
      r.state_stamp = pending->stamps.back();
      driver->offerInitialState(*pending);
      pending.reset();
    }
    for (const EstimatorOutput& o : driver->poll()) r.outputs.push_back(o);
    for (DriverEvent& e : driver->takeEvents()) r.events.push_back(std::move(e));
  }
  return r;
}

bool sameEstimates(const std::vector<EstimatorOutput>& a, const std::vector<EstimatorOutput>& b) {
  if (a.size() != b.size()) return false;
  for (size_t i = 0; i < a.size(); ++i)
    if (a[i].stamp != b[i].stamp || a[i].p_w_b_corrected != b[i].p_w_b_corrected || a[i].td != b[i].td) return false;
  return true;
}

}  // namespace

TEST(EstimatorDriver, StartsFromAStateFromElsewhereOnceItsFramesAreHere) {
  if (!std::ifstream(kBag)) GTEST_FAIL() << "shared data not found: " << kBag;
  const InitializerOptions io = InitializerOptions::load(kConfig);
  EstimatorDriver now(deterministicOptions()), late(deterministicOptions());
  InitializerFeed feed_now(io), feed_late(io);
  // 10 s of the flight; the state handed over at once, or 20 frames (1 s) later.
  const Played a = play(&now, &feed_now, 200, 0);
  const Played b = play(&late, &feed_late, 200, 20);
  ASSERT_TRUE(now.estimator().initialized());
  ASSERT_TRUE(has(a.events, DriverEvent::Kind::kStarted));
  EXPECT_FALSE(has(a.events, DriverEvent::Kind::kRequestInitialState));
  // The estimates start with the frame after the state's newest and miss none.
  ASSERT_GT(a.outputs.size(), 100u);
  const auto& frames = stream().frames;
  const auto first = std::upper_bound(frames.begin(), frames.end(), a.state_stamp,
                                      [](double t, const TrackedFrame& f) { return t < f.stamp; });
  EXPECT_EQ(a.outputs.front().stamp, first->stamp);
  EXPECT_EQ(a.outputs.size(), static_cast<size_t>(frames.begin() + 200 - first));
  // A state that arrives late gives the same estimates.
  EXPECT_EQ(b.state_stamp, a.state_stamp);
  EXPECT_TRUE(sameEstimates(a.outputs, b.outputs)) << a.outputs.size() << " vs " << b.outputs.size() << " estimates";
  EXPECT_EQ(now.stats().frames_estimated, static_cast<int>(a.outputs.size()));
}

TEST(EstimatorDriver, RefusedStateAsksForAnother) {
  if (!std::ifstream(kBag)) GTEST_FAIL() << "shared data not found: " << kBag;
  EstimatorDriver driver(deterministicOptions());
  InitializerFeed feed(InitializerOptions::load(kConfig));
  const Played r = play(&driver, &feed, 100, 0);
  ASSERT_FALSE(std::isnan(r.state_stamp));
  // Restarted, then a state whose frames the driver never received.
  driver.restart("test");
  ASSERT_TRUE(has(driver.takeEvents(), DriverEvent::Kind::kRestart));
  InitialState st;
  st.stamps = {stream().frames[100].stamp + 1e-3, stream().frames[101].stamp + 1e-3};
  st.states.resize(2);
  driver.offerInitialState(st);
  for (size_t k = 100; k < 104; ++k) driver.addFrame(stream().frames[k]);
  driver.poll();
  const std::vector<DriverEvent> events = driver.takeEvents();
  EXPECT_TRUE(has(events, DriverEvent::Kind::kInitialStateRefused));
  EXPECT_TRUE(has(events, DriverEvent::Kind::kRequestInitialState));
  EXPECT_FALSE(driver.estimator().initialized());
  EXPECT_EQ(driver.framesQueued(), 0u);  // waiting for a state, not for IMU
}

TEST(EstimatorDriver, RestartAsksForANewStateAndForgetsTheFrames) {
  if (!std::ifstream(kBag)) GTEST_FAIL() << "shared data not found: " << kBag;
  EstimatorDriver driver(deterministicOptions());
  InitializerFeed feed(InitializerOptions::load(kConfig));
  play(&driver, &feed, 100, 0);
  ASSERT_TRUE(driver.estimator().initialized());
  const double seen = stream().frames[99].stamp;
  ASSERT_NE(driver.recentFrame(seen), nullptr);
  driver.restart("the image stream jumped");
  const std::vector<DriverEvent> events = driver.takeEvents();
  ASSERT_EQ(events.size(), 2u);
  EXPECT_EQ(events[0].kind, DriverEvent::Kind::kRestart);
  EXPECT_EQ(events[0].text, "the image stream jumped");
  EXPECT_EQ(events[1].kind, DriverEvent::Kind::kRequestInitialState);
  EXPECT_FALSE(driver.estimator().initialized());
  EXPECT_EQ(driver.recentFrame(seen), nullptr);
  EXPECT_EQ(driver.stats().resets, 1);
  ASSERT_EQ(driver.stats().reset_reasons.size(), 1u);
  EXPECT_EQ(driver.stats().reset_reasons[0], "the image stream jumped");
  EXPECT_FALSE(driver.estimator().imu().empty());  // the IMU is kept
}

TEST(EstimatorDriver, ImuJumpBackStartsAFreshStream) {
  if (!std::ifstream(kBag)) GTEST_FAIL() << "shared data not found: " << kBag;
  EstimatorDriver driver(deterministicOptions());
  InitializerFeed feed(InitializerOptions::load(kConfig));
  play(&driver, &feed, 100, 0);
  ASSERT_TRUE(driver.estimator().initialized());
  ImuSample back = stream().imu.front();  // the stream starts again (a looped bag)
  EXPECT_TRUE(accepted(driver.addImu(back)));
  EXPECT_FALSE(driver.estimator().initialized());
  EXPECT_EQ(driver.estimator().imu().size(), 1u);
  EXPECT_EQ(driver.stats().resets, 1);
  ASSERT_FALSE(driver.stats().messages.empty());
  EXPECT_NE(driver.stats().messages.back().find("jumped back"), std::string::npos) << driver.stats().messages.back();
  const std::vector<DriverEvent> events = driver.takeEvents();
  EXPECT_TRUE(has(events, DriverEvent::Kind::kRestart));
  EXPECT_TRUE(has(events, DriverEvent::Kind::kRequestInitialState));
}

TEST(InitializerFeed, FramesJoinOnceTheImuReachesPastThem) {
  if (!std::ifstream(kBag)) GTEST_FAIL() << "shared data not found: " << kBag;
  const InitializerOptions io = InitializerOptions::load(kConfig);
  InitializerFeed feed(io);
  const Stream& s = stream();
  const double span = io.imuSpanToJoin();
  InitialState st;
  InitializerReport report;
  // Frames before any IMU wait; with IMU from frame 5 on, frames 0-4 are dropped, said once.
  for (size_t k = 0; k < 8; ++k) feed.addFrame(s.frames[k]);
  size_t n = 0;
  while (s.imu[n + 1].t <= s.frames[5].stamp) ++n;
  ASSERT_GT(s.imu[n].t, s.frames[4].stamp);
  bool new_stream = false;
  std::string message;
  for (; s.imu[n].t < s.frames[7].stamp + span - 1e-3; ++n) feed.addImu(s.imu[n], &new_stream, &message);
  EXPECT_FALSE(feed.poll(&st, &report));
  ASSERT_EQ(report.notices.size(), 1u);
  EXPECT_EQ(report.notices[0], "frames before the first IMU reading are dropped");
  // Frames 5 and 6 joined; 7 waits for IMU past it.
  ASSERT_FALSE(feed.initializer().window().empty());
  EXPECT_EQ(feed.initializer().window().front().stamp, s.frames[5].stamp);
  EXPECT_EQ(feed.initializer().window().back().stamp, s.frames[6].stamp);
  for (; s.imu[n].t <= s.frames[7].stamp + span; ++n) feed.addImu(s.imu[n], &new_stream, &message);
  EXPECT_FALSE(feed.poll(&st, &report));
  EXPECT_TRUE(report.notices.empty());
  EXPECT_EQ(feed.initializer().window().back().stamp, s.frames[7].stamp);
  // A reading far older than the newest: a new stream, nothing kept.
  for (; s.imu[n].t < s.imu.front().t + 1.5; ++n) feed.addImu(s.imu[n], &new_stream, &message);
  ASSERT_FALSE(new_stream);
  feed.addImu(s.imu.front(), &new_stream, &message);
  EXPECT_TRUE(new_stream);
  EXPECT_NE(message.find("jumped back"), std::string::npos) << message;
  EXPECT_EQ(feed.initializer().windowSize(), 0u);
  EXPECT_EQ(feed.initializer().imu().size(), 1u);
}
