// Faults in the input streams, fed through the pipeline (tracker ->
// initialiser -> estimator) on the simulated 20 s V1_01 flight with +60 ms:
// each case injects one kind of fault and asserts what td_vio does with it
// (rejects, bridges, restarts, re-initialises) and that the estimate after it
// is still right. The clean run of the same flight is the reference.
#include "td_vio/pipeline/pipeline.h"

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>

#include <algorithm>
#include <cmath>
#include <functional>
#include <map>
#include <numeric>

using namespace td_vio;

namespace {

const std::string kFlight = std::string(TD_VIO_SIM_DATA) + "/ci_v1_01_gs_tdp060";

// One input in arrival order: an IMU reading or an image (with its stamp,
// which a fault may change independently of the arrival order).
struct Event {
  double arrival = 0.0;
  bool is_imu = true;
  ImuSample imu;
  int image = -1;  // index into the flight's images
  double stamp = 0.0;
};

struct Flight {
  std::vector<cv::Mat> images;
  std::vector<double> image_stamps;
  std::vector<ImuSample> imu;
  std::vector<GroundTruthState> gt;
  std::map<long long, double> true_td;  // by recorded image stamp [ns]
};

const Flight& flight() {
  static Flight f = [] {
    Flight fl;
    for (const ImageEntry& e : readEurocImageCsv(kFlight + "/mav0/cam0/data.csv")) {
      fl.images.push_back(cv::imread(e.path, cv::IMREAD_GRAYSCALE));
      fl.image_stamps.push_back(e.stamp_ns * 1e-9);
    }
    fl.imu = readEurocImuCsv(kFlight + "/mav0/imu0/data.csv");
    fl.gt = readEurocGroundTruthCsv(kFlight + "/mav0/state_groundtruth_estimate0/data.csv");
    for (const SimulatedFrameTime& t : readSimulatorTdCsv(kFlight + "/td.csv")) fl.true_td[t.stamp_ns] = t.td;
    return fl;
  }();
  return f;
}

double t0() { return flight().image_stamps.front(); }

// The clean input: IMU at its stamps, images 0.4 s late (a driver's queue;
// the initialiser's offset search needs IMU past the frame anyway).
std::vector<Event> cleanEvents() {
  std::vector<Event> ev;
  for (const ImuSample& s : flight().imu) {
    Event e;
    e.arrival = s.t;
    e.imu = s;
    ev.push_back(e);
  }
  for (size_t i = 0; i < flight().images.size(); ++i) {
    Event e;
    e.is_imu = false;
    e.image = static_cast<int>(i);
    e.stamp = flight().image_stamps[i];
    e.arrival = e.stamp + 0.4;
    ev.push_back(e);
  }
  std::stable_sort(ev.begin(), ev.end(), [](const Event& a, const Event& b) { return a.arrival < b.arrival; });
  return ev;
}

struct Result {
  std::vector<EstimatorOutput> outputs;
  PipelineStats stats;
  std::map<ImuPushResult, int> imu_results;
  int bad_images = 0;
  // Outputs after the last reset (one world frame).
  std::vector<EstimatorOutput> last_segment;
};

Result run(const std::vector<Event>& events, const std::function<void(Pipeline*)>& setup = {}) {
  const std::string yaml = kFlight + "/vins_config.yaml";
  Pipeline p(yaml);
  EstimatorOptions o = p.estimator().options();
  o.max_solver_time = 1e6;  // deterministic: iteration limit only
  o.num_threads = 1;
  p.setEstimatorOptions(o);
  InitializerOptions io = InitializerOptions::load(yaml);
  io.sfm.max_ba_seconds = 1e6;  // the bundle adjustment's time limit would make results depend on load
  p.setInitializer(visualInertialInitializer(io));
  if (setup) setup(&p);
  Result r;
  int resets_seen = 0;
  auto collect = [&]() {
    for (const EstimatorOutput& out : p.poll()) {
      if (p.stats().resets != resets_seen) {
        resets_seen = p.stats().resets;
        r.last_segment.clear();
      }
      r.outputs.push_back(out);
      r.last_segment.push_back(out);
    }
    if (p.stats().resets != resets_seen) {
      resets_seen = p.stats().resets;
      r.last_segment.clear();
    }
  };
  for (const Event& e : events) {
    if (e.is_imu) {
      ++r.imu_results[p.addImu(e.imu)];
      continue;
    }
    try {
      p.addImage(flight().images[e.image], e.stamp);
    } catch (const ImageError&) {
      ++r.bad_images;
    }
    collect();
  }
  collect();
  r.stats = p.stats();
  return r;
}

double ate(const std::vector<EstimatorOutput>& outs) { return absoluteTrajectoryError(outs, flight().gt).rmse; }

// True offset of the frame recorded at `stamp` in the clean flight.
double trueTd(double stamp) {
  auto it = flight().true_td.lower_bound(std::llround(stamp * 1e9) - 1000000);
  return it == flight().true_td.end() ? NAN : it->second;
}

void print(const char* name, const Result& r) {
  std::printf("%s: %zu outputs, %d resets", name, r.outputs.size(), r.stats.resets);
  for (const std::string& why : r.stats.reset_reasons) std::printf(" [%s]", why.c_str());
  for (const std::string& m : r.stats.messages) std::printf("\n    %s", m.c_str());
  std::printf("\n    ATE all %.4f m, last segment %.4f m (%zu poses), final td %.1f ms\n", ate(r.outputs),
              ate(r.last_segment), r.last_segment.size(), r.outputs.empty() ? NAN : 1e3 * r.outputs.back().td);
}

int timesSaid(const Result& r, const std::string& text) {
  int n = 0;
  for (const std::string& m : r.stats.messages) n += m.find(text) != std::string::npos;
  return n;
}

bool said(const Result& r, const std::string& text) { return timesSaid(r, text) > 0; }

// Measured (deterministic): clean ATE 0.006 m; the faults that keep the
// estimate going stay within 0.0065 m, so 0.03 m (as the pipeline tests)
// leaves room for compiler and platform differences.
constexpr double kMaxAte = 0.03;

const Result& clean() {
  static Result r = run(cleanEvents());
  return r;
}

}  // namespace

TEST(InputFaults, CleanFlightReference) {
  const Result& r = clean();
  print("clean", r);
  // 20 Hz images published at 10 Hz, initialised after about 4 s: 161 poses.
  ASSERT_GT(r.outputs.size(), 150u);
  EXPECT_EQ(r.stats.resets, 0);
  EXPECT_LT(ate(r.outputs), kMaxAte);
}

namespace {

std::vector<Event> without(std::vector<Event> ev, const std::function<bool(const Event&)>& drop) {
  ev.erase(std::remove_if(ev.begin(), ev.end(), drop), ev.end());
  return ev;
}

double rel(const Event& e) { return (e.is_imu ? e.imu.t : e.stamp) - t0(); }

}  // namespace

TEST(InputFaults, ImuOutOfOrderDuplicateAndNonFiniteReadingsAreDropped) {
  std::vector<Event> ev = cleanEvents();
  int swapped = 0, duplicated = 0, non_finite = 0, imu_seen = 0;
  std::vector<Event> faulty;
  for (size_t i = 0; i < ev.size(); ++i) {
    if (!ev[i].is_imu) {
      faulty.push_back(ev[i]);
      continue;
    }
    ++imu_seen;
    if (imu_seen % 50 == 0 && !faulty.empty() && faulty.back().is_imu) {
      // Arrives before its predecessor: the predecessor is then out of order.
      faulty.insert(faulty.end() - 1, ev[i]);
      ++swapped;
    } else if (imu_seen % 40 == 0) {
      faulty.push_back(ev[i]);
      faulty.push_back(ev[i]);
      ++duplicated;
    } else if (imu_seen % 97 == 0) {
      Event bad = ev[i];
      bad.imu.acc.y() = (non_finite % 2) ? NAN : INFINITY;
      faulty.push_back(bad);
      ++non_finite;
    } else {
      faulty.push_back(ev[i]);
    }
  }
  const Result r = run(faulty);
  print("IMU out of order / duplicate / NaN", r);
  EXPECT_EQ(r.imu_results.at(ImuPushResult::kRejectedOutOfOrder), swapped);
  EXPECT_EQ(r.imu_results.at(ImuPushResult::kRejectedDuplicate), duplicated);
  EXPECT_EQ(r.imu_results.at(ImuPushResult::kRejectedNonFinite), non_finite);
  EXPECT_EQ(r.stats.resets, 0);
  EXPECT_GT(r.outputs.size(), 0.95 * clean().outputs.size());
  EXPECT_LT(ate(r.outputs), kMaxAte);
}

TEST(InputFaults, ImuRateChangeIsFollowed) {
  // 200 Hz, then 100 Hz from 8 to 14 s, 50 Hz from 14 to 16 s, 200 Hz again.
  int k = 0;
  const Result r = run(without(cleanEvents(), [&](const Event& e) {
    if (!e.is_imu) return false;
    ++k;
    const double t = rel(e);
    return (t >= 8 && t < 14 && k % 2) || (t >= 14 && t < 16 && k % 4);
  }));
  print("IMU rate change", r);
  EXPECT_EQ(r.stats.resets, 0);
  EXPECT_GT(r.outputs.size(), 0.95 * clean().outputs.size());
  EXPECT_LT(ate(r.outputs), kMaxAte);
}

TEST(InputFaults, ImuGapOfHalfASecondIsReported) {
  const Result r = run(without(cleanEvents(), [](const Event& e) { return e.is_imu && rel(e) >= 12.0 && rel(e) < 12.5; }));
  print("IMU gap 0.5 s", r);
  // Bridged by interpolation (ATE 0.020 m measured: the half second of
  // missing motion is taken up by the images) or reset; either way it is said.
  const bool bridged = said(r, "IMU gap of 0.505 s (1403715286.198 -> 1403715286.703) bridged");
  const bool reset = said(r, "not bridged: the estimator reset");
  EXPECT_TRUE(bridged != reset);
  if (bridged) {
    EXPECT_EQ(r.stats.resets, 0);
    EXPECT_LT(ate(r.outputs), 0.05);
  } else {
    EXPECT_LT(ate(r.last_segment), kMaxAte);
  }
  EXPECT_GT(r.outputs.back().stamp - t0(), 19.0);  // still estimating at the end
}

TEST(InputFaults, DroppedFramesAndATwoSecondImageGap) {
  int k = 0;
  const Result r = run(without(cleanEvents(), [&](const Event& e) {
    if (e.is_imu) return false;
    return (++k % 3 == 0) || (rel(e) >= 12.0 && rel(e) < 14.0);
  }));
  print("dropped frames + 2 s image gap", r);
  // Every third frame missing is taken in stride; the 2 s gap restarts
  // tracking (VINS-Mono's rule: more than 1 s) and the estimate starts over.
  ASSERT_EQ(r.stats.resets, 1);
  EXPECT_EQ(r.stats.reset_reasons[0], "image stream jumped");
  EXPECT_TRUE(said(r, "image stream jumped (gap or time going back) at 1403715288"));
  EXPECT_GT(r.outputs.size() - r.last_segment.size(), 50u);  // estimated before the gap
  EXPECT_GT(r.last_segment.size(), 30u);                     // and again after it
  EXPECT_GT(r.last_segment.front().stamp - t0(), 14.0);
  EXPECT_LT(ate(r.last_segment), kMaxAte);
}

TEST(InputFaults, StreamsJumpingBackRestart) {
  std::vector<Event> ev = without(cleanEvents(), [](const Event& e) { return e.arrival - t0() > 14.0; });
  const std::vector<Event> again = cleanEvents();
  ev.insert(ev.end(), again.begin(), again.end());
  const Result r = run(ev);
  print("streams jump back at 14 s", r);
  // A looped bag: IMU and images go back 14 s. Everything restarts with the
  // new stream, which then initialises and runs as the clean flight does.
  ASSERT_EQ(r.stats.resets, 1);
  EXPECT_NE(r.stats.reset_reasons[0].find("IMU time jumped back by 14.19"), std::string::npos);
  // The tracker keeps its publish-rate average over the restart, so the
  // published frames may differ from the clean run's by one or two.
  EXPECT_NEAR(static_cast<double>(r.last_segment.size()), static_cast<double>(clean().outputs.size()), 3.0);
  EXPECT_LT(ate(r.last_segment), kMaxAte);
}

// An external front end that sends some feature messages twice (a PointCloud
// bag, td_vio_run --features): the repeat is not newer than the estimator's
// window, so it is dropped and counted, not output as an estimate.
TEST(InputFaults, RepeatedFeatureFramesAreDroppedNotEstimated) {
  const std::string yaml = kFlight + "/vins_config.yaml";
  Pipeline p(yaml);
  EstimatorOptions o = p.estimator().options();
  o.max_solver_time = 1e6;  // as run(): deterministic
  o.num_threads = 1;
  p.setEstimatorOptions(o);
  InitializerOptions io = InitializerOptions::load(yaml);
  io.sfm.max_ba_seconds = 1e6;
  p.setInitializer(visualInertialInitializer(io));
  // Tracked here, as td_vio_run's reader thread does, so that a frame can be sent again.
  FeatureTracker tracker(TrackerOptions::load(yaml), loadCamera(yaml));
  std::vector<EstimatorOutput> outs;
  int published = 0, repeated = 0;
  for (const Event& e : cleanEvents()) {
    if (e.is_imu) {
      p.addImu(e.imu);
      continue;
    }
    const TrackedFrame f = tracker.track(flight().images[e.image], e.stamp);
    p.addTrackedFrame(f);
    if (f.publish && p.estimator().initialized() && ++published % 10 == 0) {
      p.addFeatures(f);
      ++repeated;
    }
    for (const EstimatorOutput& out : p.poll()) outs.push_back(out);
  }
  for (const EstimatorOutput& out : p.poll()) outs.push_back(out);
  std::printf("repeated feature frames: %d repeated, %d dropped, %zu outputs\n", repeated,
              p.stats().frames_not_newer, outs.size());
  EXPECT_GT(repeated, 10);
  EXPECT_EQ(p.stats().frames_not_newer, repeated);
  EXPECT_EQ(p.stats().resets, 0);
  EXPECT_EQ(p.stats().frames_estimated, static_cast<int>(outs.size()));
  EXPECT_EQ(outs.size(), clean().outputs.size());
  for (size_t i = 1; i < outs.size(); ++i) EXPECT_GT(outs[i].stamp, outs[i - 1].stamp) << i;
  EXPECT_LT(ate(outs), kMaxAte);
}

TEST(InputFaults, ImagesBeforeAnyImu) {
  const Result r = run(without(cleanEvents(), [](const Event& e) { return e.is_imu && rel(e) < 3.0; }));
  print("images before IMU", r);
  // 3 s of published frames (10 Hz: 30, and the boundary one) come before
  // the first IMU reading and are dropped; the initialiser then starts from
  // the first frame it can propagate.
  EXPECT_NEAR(r.stats.frames_without_imu, 30, 1);
  EXPECT_TRUE(said(r, "frames before the first IMU reading are dropped"));
  EXPECT_EQ(r.stats.resets, 0);
  EXPECT_GT(r.outputs.size(), 140u);
  EXPECT_LT(ate(r.outputs), kMaxAte);
}

namespace {

// The flight with td jumping by `jump` at 12 s (the recorded stamps move the
// other way: recorded = capture - td).
Result runWithTdJump(double jump) {
  std::vector<Event> ev = cleanEvents();
  for (Event& e : ev)
    if (!e.is_imu && rel(e) >= 12.0) e.stamp -= jump;
  return run(ev);
}

// Outputs from `from` s (flight time) on whose td is not within 3 ms of the
// truth after the jump; counts the checked ones in *checked.
int tdMisses(const Result& r, double jump, double from, int* checked) {
  int misses = 0;
  *checked = 0;
  for (const EstimatorOutput& o : r.outputs) {
    if (o.stamp + jump - t0() < from) continue;
    ++*checked;
    if (std::abs(o.td - (trueTd(o.stamp + jump) + jump)) > 0.003) {
      ++misses;
      std::printf("  td %.1f ms at %.2f s\n", 1e3 * o.td, o.stamp + jump - t0());
    }
  }
  return misses;
}

}  // namespace

TEST(InputFaults, TimeOffsetJumpsAreFollowed) {
  // +40 ms and -100 ms (to a negative offset): the per-frame offset's random
  // walk follows within 1 s without a reset (measured: within 1.4 ms from
  // 13 s on), and the trajectory stays as good as the clean one.
  for (double jump : {0.040, -0.100}) {
    const Result r = runWithTdJump(jump);
    print(jump > 0 ? "td jumps 60 -> 100 ms at 12 s" : "td jumps 60 -> -40 ms at 12 s", r);
    EXPECT_EQ(r.stats.resets, 0);
    int checked = 0;
    EXPECT_EQ(tdMisses(r, jump, 13.0, &checked), 0);
    EXPECT_GT(checked, 60);
    EXPECT_LT(ate(r.outputs), kMaxAte);
  }
}

TEST(InputFaults, TimeOffsetJumpThatReordersFramesRestarts) {
  // +100 ms at 20 Hz: the next frame's recorded stamp is 50 ms before the
  // last one, so the image stream went back in time: tracking restarts, the
  // initialiser finds the new offset (160 ms) and the estimate goes on.
  const Result r = runWithTdJump(0.100);
  print("td jumps 60 -> 160 ms at 12 s", r);
  ASSERT_EQ(r.stats.resets, 1);
  EXPECT_EQ(r.stats.reset_reasons[0], "image stream jumped");
  int checked = 0;
  EXPECT_EQ(tdMisses(r, 0.100, 14.0, &checked), 0);
  EXPECT_GT(checked, 50);
  EXPECT_LT(ate(r.last_segment), kMaxAte);
}

TEST(InputFaults, TimeOffsetBeyondTheSearchRange) {
  // td 310 ms and -290 ms: outside the +-200 ms the initialiser searches by
  // default. The best offset lands on the edge of the range, which the
  // initialiser reports and widens (to +-400 ms) instead of clipping; it then
  // initialises with the right offset and the estimate is as good as at 60 ms.
  // The flight stands still at first: the start from rest (which has no
  // search) is off here.
  auto searchOnly = [](Pipeline* p) {
    InitializerOptions io = InitializerOptions::load(kFlight + "/vins_config.yaml");
    io.sfm.max_ba_seconds = 1e6;
    io.static_start.enabled = false;
    p->setInitializer(visualInertialInitializer(io));
  };
  for (double shift : {0.250, -0.350}) {
    std::vector<Event> ev = cleanEvents();
    for (Event& e : ev)
      if (!e.is_imu) e.stamp -= shift;
    const Result r = run(ev, searchOnly);
    print(shift > 0 ? "td 310 ms" : "td -290 ms", r);
    // Once: the attempts skipped until the next one repeat it only as their reason.
    EXPECT_EQ(timesSaid(r, "time offset beyond the +-200 ms search range"), 1) << shift;
    EXPECT_EQ(r.stats.resets, 0);
    ASSERT_GT(r.outputs.size(), 100u) << shift;
    int checked = 0;
    EXPECT_EQ(tdMisses(r, shift, 10.0, &checked), 0) << shift;
    EXPECT_GT(checked, 60);
    EXPECT_LT(ate(r.outputs), kMaxAte) << shift;
  }
}

// Offsets within the onset search's +-200 ms but 3-4 sigma outside the 50 ms
// prior a start from rest hands over with the YAML's td (0): without the
// search the first motion pulls td into a wrong minimum and the estimator
// resets (both cases); with it the window keeps the right offset.
TEST(InputFaults, TimeOffsetOutsideTheRestPriorFromRest) {
  for (double shift : {0.100, 0.140}) {
    std::vector<Event> ev = cleanEvents();
    for (Event& e : ev)
      if (!e.is_imu) e.stamp -= shift;
    const Result r = run(ev);
    print(shift > 0.12 ? "td 200 ms from rest" : "td 160 ms from rest", r);
    EXPECT_EQ(r.stats.resets, 0) << shift;
    ASSERT_GT(r.outputs.size(), 170u) << shift;
    int checked = 0;
    EXPECT_EQ(tdMisses(r, shift, 6.0, &checked), 0) << shift;
    EXPECT_GT(checked, 100) << shift;
    EXPECT_LT(ate(r.outputs), kMaxAte) << shift;
  }
}

// Offsets beyond the onset search from a start at rest: the window finds
// -290 ms on its own once the MAV moves; +310 ms fails the first motion (the
// landmarks do not fit) and, after that one reset, the offset search finds it.
TEST(InputFaults, TimeOffsetBeyondTheSearchRangeFromRest) {
  for (double shift : {0.250, -0.350}) {
    std::vector<Event> ev = cleanEvents();
    for (Event& e : ev)
      if (!e.is_imu) e.stamp -= shift;
    const Result r = run(ev);
    print(shift > 0 ? "td 310 ms from rest" : "td -290 ms from rest", r);
    EXPECT_LE(r.stats.resets, shift > 0 ? 1 : 0) << shift;
    ASSERT_GT(r.last_segment.size(), 100u) << shift;
    EXPECT_NEAR(r.last_segment.back().td, 0.06 + shift, 0.005) << shift;
    EXPECT_LT(ate(r.last_segment), kMaxAte) << shift;
  }
}
