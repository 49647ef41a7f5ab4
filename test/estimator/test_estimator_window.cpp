// The estimator's window on a small synthetic recording that moves along and
// about all axes: the window holds exactly the frames its sizes say,
// shrinking it marginalises exactly the excess, a dropped frame's merged
// preintegration is the one over the whole span (to second order; its
// covariance up to 4.5 % smaller), td holds through a featureless gap,
// landmark copies wait for their delay, and each failure check fires on
// input made to trip it (and never on clean input).
#include "td_vio/estimator/estimator.h"
#include "td_vio/math/so3.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <functional>
#include <map>
#include <random>
#include <set>
#include <string>

using namespace td_vio;
using Eigen::Quaterniond;
using Eigen::Vector2d;
using Eigen::Vector3d;

namespace {

// Smooth motion along and about every axis (different frequencies, so the
// window sees all directions), plus an optional constant drift velocity.
struct Motion {
  Vector3d drift = Vector3d::Zero();  // [m/s]
  Vector3d p(double t) const {
    return Vector3d(0.3 * std::sin(2.0 * t), 0.25 * std::sin(1.6 * t + 0.5), 0.15 * std::sin(2.4 * t + 1.0)) +
           drift * t;
  }
  Vector3d v(double t) const {
    return Vector3d(0.6 * std::cos(2.0 * t), 0.4 * std::cos(1.6 * t + 0.5), 0.36 * std::cos(2.4 * t + 1.0)) + drift;
  }
  Vector3d a(double t) const {
    return Vector3d(-1.2 * std::sin(2.0 * t), -0.64 * std::sin(1.6 * t + 0.5), -0.864 * std::sin(2.4 * t + 1.0));
  }
  Quaterniond q(double t) const {
    return math::expQuat(
        Vector3d(0.15 * std::sin(1.8 * t), 0.12 * std::sin(1.4 * t + 0.3), 0.2 * std::sin(1.1 * t + 0.7)));
  }
  // Body rate, by central differences of q.
  Vector3d omega(double t) const {
    const double h = 1e-5;
    return math::logQuat(q(t - h).conjugate() * q(t + h)) / (2.0 * h);
  }
  NavState state(double t) const {
    NavState x;
    x.p_w_b = p(t);
    x.v_w_b = v(t);
    x.q_w_b = q(t);
    return x;
  }
};

struct Recording {
  Motion motion;
  std::vector<ImuSample> imu;
  std::vector<TrackedFrame> frames;
  std::map<int, Vector3d> points;
};

const double kAccN = 0.02, kGyrN = 0.002;  // white noise per reading
const double kPixelNoise = 0.5;            // [px] at 460 px focal

// 200 Hz IMU (noise kAccN, kGyrN, no bias) over `duration` s and 20 Hz frames
// from 0.5 s (camera = body, looking up at points 2-5 m above) of the points
// within +-0.8 on the normalised plane, with kPixelNoise.
Recording recording(const Motion& motion = Motion(), double duration = 8.0, double density = 1.0,
                    double frame_offset = 0.0) {
  Recording r;
  r.motion = motion;
  std::mt19937 rng(7);
  std::normal_distribution<double> n(0.0, 1.0);
  const Vector3d g_w(0.0, 0.0, 9.81);
  for (int i = 0; 0.005 * i <= duration + 1e-9; ++i) {
    ImuSample s;
    s.t = 0.005 * i;
    s.acc = motion.q(s.t).conjugate() * (motion.a(s.t) + g_w) + kAccN * Vector3d(n(rng), n(rng), n(rng));
    s.gyr = motion.omega(s.t) + kGyrN * Vector3d(n(rng), n(rng), n(rng));
    r.imu.push_back(s);
  }
  std::uniform_real_distribution<double> u(0.0, 1.0);
  const Vector3d lo = Vector3d(-3.5, -3.5, 2.0) + (motion.drift * duration).cwiseMin(0.0);
  const Vector3d hi = Vector3d(3.5, 3.5, 5.0) + (motion.drift * duration).cwiseMax(0.0);
  const int num_points = static_cast<int>(density * 250 * (hi.x() - lo.x()) / 7.0);
  for (int i = 0; i < num_points; ++i)
    r.points[i] = lo + Vector3d(u(rng), u(rng), u(rng)).cwiseProduct(hi - lo);
  for (int k = 0; 0.5 + 0.05 * k <= duration - 0.5; ++k) {
    TrackedFrame f;
    f.stamp = 0.5 + 0.05 * k + frame_offset;
    const NavState x = motion.state(f.stamp);
    for (const auto& [id, p] : r.points) {
      const Vector3d pc = x.q_w_b.conjugate() * (p - x.p_w_b);
      if (pc.z() < 0.5) continue;
      const Vector2d xy = pc.head<2>() / pc.z();
      if (std::abs(xy.x()) > 0.8 || std::abs(xy.y()) > 0.8) continue;
      f.ids.push_back(id);
      f.xy.push_back(xy + kPixelNoise / 460.0 * Vector2d(n(rng), n(rng)));
    }
    r.frames.push_back(f);
  }
  return r;
}

EstimatorOptions windowOptions() {
  EstimatorOptions o;
  o.noise = ImuNoise{kAccN, kGyrN, 4e-4, 2e-5};
  o.num_threads = 1;
  o.max_solver_time = 10.0;  // iteration limits only: deterministic
  return o;
}

// What a run saw after each frame.
struct Step {
  FrameOutcome outcome;
  EstimatorOutput out;
  std::vector<WindowFrameState> window;
  std::string failure;
};

// Starts at the ground truth of the first `num_init` frames (their states,
// td 0 and the landmarks they see) and processes the frames after them;
// before(k, e) is called before frame k. Stops at the first failure.
std::vector<Step> run(const Recording& rec, const EstimatorOptions& opt, size_t num_init = 11,
                      const std::function<void(size_t, Estimator*)>& before = nullptr, InitialState* init = nullptr) {
  Estimator e(opt);
  for (const auto& s : rec.imu) e.addImu(s);
  InitialState st;
  if (init) st = *init;
  st.td_sigma = 0.05;
  const std::vector<TrackedFrame> first(rec.frames.begin(), rec.frames.begin() + num_init);
  for (const auto& f : first) {
    st.stamps.push_back(f.stamp);
    st.states.push_back(rec.motion.state(f.stamp));
    for (int id : f.ids) st.p_w_f[id] = rec.points.at(id);
  }
  e.initialize(st, first);
  EXPECT_TRUE(e.initialized()) << e.failureReason();
  std::vector<Step> steps;
  for (size_t k = num_init; k < rec.frames.size(); ++k) {
    if (before) before(k, &e);
    Step s;
    s.outcome = e.processFrame(rec.frames[k], &s.out);
    if (s.outcome == FrameOutcome::kWaitingForImu) break;
    s.window = e.window();
    s.failure = e.failureReason();
    steps.push_back(s);
    if (s.outcome != FrameOutcome::kEstimated) break;
  }
  return steps;
}

double positionError(const Recording& rec, const EstimatorOutput& o) {
  return (o.state.p_w_b - rec.motion.p(o.stamp)).norm();
}

}  // namespace

TEST(EstimatorWindow, HoldsItsSizesAndTracksTheTruth) {
  const Recording rec = recording();
  const EstimatorOptions opt = windowOptions();
  const std::vector<Step> steps = run(rec, opt);
  ASSERT_GT(steps.size(), 100u);
  const size_t size = opt.num_keyframes + opt.num_recent;
  std::map<double, bool> keyframe;  // each frame's flag when it joined
  int keyframes = 0, dropped = 0;
  double worst = 0.0;
  for (size_t k = 0; k < steps.size(); ++k) {
    const Step& s = steps[k];
    ASSERT_EQ(s.outcome, FrameOutcome::kEstimated) << s.out.stamp << ": " << s.failure;
    keyframe[s.out.stamp] = s.out.keyframe;
    keyframes += s.out.keyframe;
    // Started full (11 frames), the window stays at exactly 8 + 3.
    ASSERT_EQ(s.window.size(), size) << s.out.stamp;
    EXPECT_EQ(s.window.back().stamp, s.out.stamp);
    EXPECT_EQ(s.window.back().keyframe, s.out.keyframe);
    // Beyond the newest num_recent, only keyframes: the others were dropped.
    for (size_t i = 0; i < static_cast<size_t>(opt.num_keyframes); ++i) EXPECT_TRUE(s.window[i].keyframe) << i;
    // A frame that is not a keyframe is in the window for num_recent frames
    // (its own and the next two) and gone on the next.
    if (k >= 3 && !keyframe.at(steps[k - 3].out.stamp)) {
      ++dropped;
      for (size_t j = 1; j <= 2; ++j) {
        bool in = false;
        for (const auto& w : steps[k - 3 + j].window) in |= w.stamp == steps[k - 3].out.stamp;
        EXPECT_TRUE(in) << steps[k - 3].out.stamp;
      }
      for (const auto& w : s.window) EXPECT_NE(w.stamp, steps[k - 3].out.stamp);
    }
    worst = std::max(worst, positionError(rec, s.out));
  }
  std::printf("%zu frames: window %zu, %d keyframes, %d dropped; largest position error %.4f m, last %.4f m\n",
              steps.size(), steps.back().window.size(), keyframes, dropped, worst,
              positionError(rec, steps.back().out));
  // Both kinds occur (measured 54 keyframes and 75 dropped of 130: the
  // motion moves the image by a few pixels a frame, keyframe_parallax 10 px).
  EXPECT_GT(keyframes, 10);
  EXPECT_GT(dropped, 10);
  // Measured 0.018 m (the first frame held at the truth by the gauge prior).
  EXPECT_LT(worst, 0.03);
}

TEST(EstimatorWindow, ShrinkingMarginalisesExactlyTheExcess) {
  const Recording rec = recording(Motion(), 6.0);
  const EstimatorOptions opt = windowOptions();
  const size_t shrink_at = 11 + 40;  // frame index
  std::vector<WindowFrameState> before_shrink;
  const std::vector<Step> steps = run(rec, opt, 11, [&](size_t k, Estimator* e) {
    if (k != shrink_at) return;
    before_shrink = e->window();
    e->setWindowSizes(5, 2);
  });
  ASSERT_EQ(steps.size(), rec.frames.size() - 11);
  for (const Step& s : steps) ASSERT_EQ(s.outcome, FrameOutcome::kEstimated) << s.out.stamp << ": " << s.failure;
  const size_t at = shrink_at - 11;  // step of the first frame after the shrink
  ASSERT_EQ(before_shrink.size(), 11u);
  // Expected: frames 0-7 are in the keyframe zone, 8-10 recent. With the
  // new frame, 8 and 9 leave the recent zone of 2: each becomes a keyframe or
  // is dropped; then the oldest keyframes go until 5 are left.
  std::vector<double> kept_keyframes;
  for (size_t i = 0; i < 10; ++i)
    if (i < 8 || before_shrink[i].keyframe) kept_keyframes.push_back(before_shrink[i].stamp);
  std::vector<double> expected(kept_keyframes.end() - 5, kept_keyframes.end());
  expected.push_back(before_shrink[10].stamp);
  expected.push_back(steps[at].out.stamp);
  std::vector<double> got;
  for (const auto& w : steps[at].window) got.push_back(w.stamp);
  std::printf("window before the shrink: %.2f-%.2f s; after: ", before_shrink.front().stamp,
              before_shrink.back().stamp);
  for (double t : got) std::printf("%.2f ", t);
  std::printf("\n");
  EXPECT_EQ(got, expected);
  // Every later window holds exactly 5 + 2.
  for (size_t k = at; k < steps.size(); ++k) EXPECT_EQ(steps[k].window.size(), 7u) << steps[k].out.stamp;
  // No jump: the frame after the shrink moves from the one before it as the truth does.
  const Vector3d step_est = steps[at].out.state.p_w_b - steps[at - 1].out.state.p_w_b;
  const Vector3d step_true = rec.motion.p(steps[at].out.stamp) - rec.motion.p(steps[at - 1].out.stamp);
  double worst_after = 0.0;
  for (size_t k = at; k < steps.size(); ++k) worst_after = std::max(worst_after, positionError(rec, steps[k].out));
  std::printf("step over the shrink off the truth's by %.5f m; position error before %.4f m, largest after %.4f m\n",
              (step_est - step_true).norm(), positionError(rec, steps[at - 1].out), worst_after);
  // Measured 0.0016 m and 0.0087 m: bounds 3x and 1.7x (a jump from
  // marginalising wrongly would show at the centimetre level and more).
  EXPECT_LT((step_est - step_true).norm(), 0.005);
  EXPECT_LT(worst_after, 0.015);
}

TEST(EstimatorWindow, DroppedFramesMergedPreintegrationIsTheWholeSpans) {
  // Each time a frame is dropped, the IMU factor between its neighbours is
  // the two preintegrations' readings joined (the shared one once) and
  // integrated again from the earlier neighbour's biases at that moment.
  // Against one preintegration over the whole span (ImuBuffer::between).
  // The joined readings keep the one interpolated at the dropped frame's
  // stamp: an extra mid-point step on a straight line between two readings.
  // The deltas differ at second order in the step; the covariance is
  // smaller (each reading carries acc_n, gyr_n and a step passes it on in
  // proportion to its length): up to 4.5 % in the trace, also for stamps
  // meant to be on the IMU's grid, which in double seconds are not exactly. One preintegration over the
  // span instead was tried and left (BENCHMARKS.md, "Merged preintegration").
  for (const double offset : {0.0, 0.0013}) {
    const Recording rec = recording(Motion(), 6.0, 1.0, offset);
    ImuBuffer buf;
    for (const auto& s : rec.imu) buf.push(s);
    std::map<double, size_t> index_of;
    for (size_t k = 0; k < rec.frames.size(); ++k) index_of[rec.frames[k].stamp] = k;
    std::set<std::pair<double, double>> checked;
    int merges = 0;
    double worst_alpha = 0.0, worst_beta = 0.0, worst_gamma = 0.0, min_trace = 1.0, max_trace = 0.0;
    auto checkMerges = [&](const Estimator& e) {
      const std::vector<WindowFrameState> w = e.window();
      for (size_t i = 1; i < w.size(); ++i) {
        const std::pair<double, double> span(w[i - 1].stamp, w[i].stamp);
        if (index_of.at(span.second) == index_of.at(span.first) + 1 || !checked.insert(span).second) continue;
        const auto merged = e.preintegrationInto(i);
        ASSERT_NE(merged, nullptr) << span.first << "-" << span.second;
        const Preintegration whole(buf.between(span.first, span.second), w[i - 1].state.ba, w[i - 1].state.bg,
                                   e.options().noise);
        EXPECT_DOUBLE_EQ(merged->dt(), whole.dt());
        worst_alpha = std::max(worst_alpha, (merged->delta().alpha - whole.delta().alpha).norm());
        worst_beta = std::max(worst_beta, (merged->delta().beta - whole.delta().beta).norm());
        worst_gamma =
            std::max(worst_gamma, math::logQuat(merged->delta().gamma.conjugate() * whole.delta().gamma).norm());
        const double trace = merged->covariance().trace() / whole.covariance().trace();
        min_trace = std::min(min_trace, trace);
        max_trace = std::max(max_trace, trace);
        ++merges;
      }
    };
    // Called before each frame: the window as the previous frame left it.
    const std::vector<Step> steps = run(rec, windowOptions(), 11, [&](size_t, Estimator* e) { checkMerges(*e); });
    ASSERT_EQ(steps.size(), rec.frames.size() - 11);
    std::printf("frame stamps %.1f ms after the IMU's grid: %d merged spans; worst |d alpha| %.2e m, |d beta| %.2e "
                "m/s, |d gamma| %.2e rad; covariance trace ratio %.4f-%.4f\n",
                1e3 * offset, merges, worst_alpha, worst_beta, worst_gamma, min_trace, max_trace);
    EXPECT_GT(merges, 20);
    // Measured 1.5e-7 m, 2.6e-7 m/s, 4.7e-9 rad and trace ratios 0.955-0.969
    // off the grid (0.966-1.000 near it, deltas 1e-16): bounds about 10x on
    // the deltas; a merge that lost readings or took other biases is off by
    // far more.
    EXPECT_LT(worst_alpha, 2e-6);
    EXPECT_LT(worst_beta, 3e-6);
    EXPECT_LT(worst_gamma, 5e-8);
    EXPECT_GT(min_trace, 0.93);
    EXPECT_LE(max_trace, 1.0 + 1e-9);
  }
}

namespace {

// Runs a corrupted recording and reports the first failure: the outcome,
// the reason, and when.
struct Failure {
  bool fired = false;
  double stamp = 0.0;
  std::string reason;
  size_t frames = 0;
};

Failure firstFailure(const std::vector<Step>& steps) {
  Failure f;
  f.frames = steps.size();
  for (const Step& s : steps)
    if (s.outcome == FrameOutcome::kFailedAndReset) {
      f.fired = true;
      f.stamp = s.out.stamp;
      f.reason = s.failure;
    }
  return f;
}

void expectFailure(const char* what, const std::vector<Step>& steps, const std::string& words, double after) {
  const Failure f = firstFailure(steps);
  std::printf("%s: after %zu frames, at %.2f s: \"%s\"\n", what, f.frames, f.stamp, f.reason.c_str());
  ASSERT_TRUE(f.fired) << what;
  EXPECT_EQ(steps.back().outcome, FrameOutcome::kFailedAndReset);
  EXPECT_NE(f.reason.find(words), std::string::npos) << f.reason;
  EXPECT_GE(f.stamp, after - 1e-9) << "fired before the corruption";
}

// Adds da, dg to the readings in [t0, t1).
Recording corruptImu(Recording r, double t0, double t1, const Vector3d& da, const Vector3d& dg) {
  for (auto& s : r.imu)
    if (s.t >= t0 - 1e-9 && s.t < t1 - 1e-9) {
      s.acc += da;
      s.gyr += dg;
    }
  return r;
}


// Biases declared to wander fast (acc_w, gyr_w 0.5 per sqrt(s)): the window
// follows an offset that grows on the IMU as a bias, where with the
// recording's own values it stops fitting the landmarks first.
EstimatorOptions wanderingBiasOptions() {
  EstimatorOptions o = windowOptions();
  o.noise.acc_w = 0.5;
  o.noise.gyr_w = 0.5;
  return o;
}

// A 20 s recording with no frames between t and t + 11 s: after 10 s the
// window has no IMU factor (Preintegration dt >= 10 s), so the images alone
// place the first frame after the gap, away from what the IMU predicted.
Recording gapRecording(double t) {
  Recording r = recording(Motion(), 20.0);
  r.frames.erase(std::remove_if(r.frames.begin(), r.frames.end(),
                                [&](const TrackedFrame& f) { return f.stamp > t + 1e-9 && f.stamp < t + 11.0 - 1e-9; }),
                 r.frames.end());
  return r;
}

}  // namespace

TEST(EstimatorWindow, CleanInputNeverFails) {
  Motion fast;
  fast.drift = Vector3d(1.5, 0.0, 0.0);
  struct Case {
    const char* what;
    Recording rec;
    EstimatorOptions opt;
  };
  // (The plain recording with windowOptions(): HoldsItsSizesAndTracksTheTruth.)
  for (const Case& c : {Case{"clean, 1.5 m/s drift", recording(fast, 6.0), windowOptions()},
                        Case{"clean, wandering biases", recording(Motion(), 6.0), wanderingBiasOptions()}}) {
    const std::vector<Step> steps = run(c.rec, c.opt);
    const Failure f = firstFailure(steps);
    double worst = 0.0;
    for (const Step& s : steps) worst = std::max(worst, positionError(c.rec, s.out));
    std::printf("%s: %zu frames, failure \"%s\", largest position error %.4f m\n", c.what, steps.size(),
                f.reason.c_str(), worst);
    EXPECT_FALSE(f.fired) << f.reason;
    EXPECT_EQ(steps.size(), c.rec.frames.size() - 11);
  }
}

TEST(EstimatorWindow, TdHoldsThroughAFeaturelessGap) {
  // 2 s of frames without a single feature (a lens cap, a dark corridor)
  // while the IMU goes on: nothing observes td then, so the window's td_k
  // must stay where the images left them (the random walk ties them to each
  // other; no prior may pull them) and the estimate must go on after it.
  Recording rec = recording(Motion(), 8.0);
  const double gap_from = 3.0, gap_to = 5.0;
  for (TrackedFrame& f : rec.frames)
    if (f.stamp >= gap_from && f.stamp < gap_to) f.ids.clear(), f.xy.clear();
  const std::vector<Step> steps = run(rec, windowOptions());
  const Failure f = firstFailure(steps);
  ASSERT_FALSE(f.fired) << f.reason << " at " << f.stamp;
  ASSERT_EQ(steps.size(), rec.frames.size() - 11);
  double td_before = NAN, worst_in_gap = 0.0, worst_after = 0.0;
  for (const Step& s : steps) {
    if (s.out.stamp < gap_from) td_before = s.out.td;
    else if (s.out.stamp < gap_to) worst_in_gap = std::max(worst_in_gap, std::abs(s.out.td - td_before));
    else worst_after = std::max(worst_after, std::abs(s.out.td));  // the true td is 0
  }
  double worst_position = 0.0;
  for (const Step& s : steps)
    if (s.out.stamp >= gap_to + 1.0) worst_position = std::max(worst_position, positionError(rec, s.out));
  std::printf("featureless %.1f-%.1f s: td before %+.3f ms, moved by up to %.3f ms in the gap, |td| after up to "
              "%.3f ms; position error from 1 s after the gap up to %.4f m\n",
              gap_from, gap_to, 1e3 * td_before, 1e3 * worst_in_gap, 1e3 * worst_after, worst_position);
  // Measured 0.63 ms in the gap, 1.30 ms after it and 0.0107 m: bounds about
  // 2.4x. The random walk alone would let td wander sigma_o sqrt(2 s) = 3.5 ms.
  EXPECT_LT(worst_in_gap, 1.5e-3);
  EXPECT_LT(worst_after, 3e-3);
  EXPECT_LT(worst_position, 0.025);
}

TEST(EstimatorWindow, LandmarkCopiesStartAfterTheirDelay) {
  // landmark_copy_delay keeps copies out of the prior while a start's error
  // is still in the window: until the leaving keyframe is that late, every
  // estimate equals the run without copies, and from then on copies are made.
  const Recording rec = recording(Motion(), 6.0);
  const double started_at = rec.frames[10].stamp;  // the newest frame of the start
  const double delay = 2.0;
  EstimatorOptions off = windowOptions(), on = windowOptions(), on_at_once = windowOptions();
  off.marginalize_landmark_copies = false;
  on.marginalize_landmark_copies = on_at_once.marginalize_landmark_copies = true;
  on.landmark_copy_delay = delay;
  on_at_once.landmark_copy_delay = 0.0;
  const std::vector<Step> a = run(rec, off), b = run(rec, on), c = run(rec, on_at_once);
  ASSERT_EQ(a.size(), rec.frames.size() - 11);
  ASSERT_EQ(b.size(), a.size());
  ASSERT_EQ(c.size(), a.size());
  const auto differs = [](const Step& x, const Step& y) {
    return x.out.state.p_w_b != y.out.state.p_w_b || x.out.td != y.out.td;
  };
  // The oldest keyframe is older than the newest frame, so no estimate
  // before started_at + delay can hold a copy.
  double first_difference = INFINITY, first_difference_at_once = INFINITY;
  int equal_before = 0;
  for (size_t k = 0; k < a.size(); ++k) {
    if (a[k].out.stamp < started_at + delay) {
      EXPECT_FALSE(differs(a[k], b[k])) << "a copy before the delay, at " << a[k].out.stamp;
      ++equal_before;
    }
    if (differs(a[k], b[k])) first_difference = std::min(first_difference, a[k].out.stamp);
    if (differs(a[k], c[k])) first_difference_at_once = std::min(first_difference_at_once, a[k].out.stamp);
  }
  std::printf("landmark copies: %d estimates before the %.1f s delay equal the run without; first difference "
              "%.2f s after the start (%.2f s with no delay)\n",
              equal_before, delay, first_difference - started_at, first_difference_at_once - started_at);
  EXPECT_GT(equal_before, 20);
  // Copies begin once a keyframe at least `delay` after the start leaves,
  // the window's span after it: measured 1.05 s after the delay, and 1.05 s
  // after the start without one.
  EXPECT_GE(first_difference, started_at + delay);
  EXPECT_LT(first_difference, started_at + delay + 1.5);
  EXPECT_LT(first_difference_at_once, started_at + 1.5);
}

TEST(EstimatorWindow, EachFailureReasonFires) {
  const Recording rec = recording();
  const EstimatorOptions opt = windowOptions();
  const double t = 3.0;  // corruptions start here
  {
    // Offsets growing at 1 m/s^2 per s on each accelerometer axis, 0.5 rad/s
    // per s on the gyroscope's x.
    Recording a = rec, g = rec;
    for (auto& s : a.imu)
      if (s.t > t) s.acc += Vector3d(1.0, 1.0, 1.0) * (s.t - t);
    for (auto& s : g.imu)
      if (s.t > t) s.gyr.x() += 0.5 * (s.t - t);
    expectFailure("accelerometer offset growing", run(a, wanderingBiasOptions()), "accelerometer bias", t);
    expectFailure("gyroscope offset growing", run(g, wanderingBiasOptions()), "gyroscope bias", t);
  }
  {
    // The last second of the gap: 20 m/s^2 more along x (10 m predicted),
    // or 1.5 rad/s more about z (86 deg).
    const Recording gap = gapRecording(t);
    expectFailure("accelerometer offset in a gap",
                  run(corruptImu(gap, t + 10.0, t + 11.0, Vector3d(20.0, 0, 0), Vector3d::Zero()), opt),
                  "position jumped", t + 11.0);
    expectFailure("gyroscope offset in a gap",
                  run(corruptImu(gap, t + 10.0, t + 11.0, Vector3d::Zero(), Vector3d(0, 0, 1.5)), opt),
                  "rotation jumped", t + 11.0);
  }
  {
    // Handed over an offset beyond the check's 1 s (the images say 0).
    InitialState init;
    init.td = 1.2;
    expectFailure("offset beyond 1 s", run(rec, opt, 11, nullptr, &init), "time offset", 0.0);
  }
  {
    // One frame whose observations are shuffled among its features.
    Recording r = rec;
    for (auto& f : r.frames)
      if (std::abs(f.stamp - t) < 1e-9) {
        std::mt19937 rng(3);
        std::shuffle(f.xy.begin(), f.xy.end(), rng);
      }
    expectFailure("shuffled frame", run(r, opt), "stopped fitting", t);
  }
  {
    // At 1.5 m/s, every frame's features get new ids from t on: nothing can
    // be triangulated (each id is seen once), and the window goes on the IMU alone.
    Motion fast;
    fast.drift = Vector3d(1.5, 0.0, 0.0);
    Recording r = recording(fast);
    for (size_t k = 0; k < r.frames.size(); ++k)
      if (r.frames[k].stamp >= t - 1e-9)
        for (int& id : r.frames[k].ids) id += 100000 * static_cast<int>(k);
    expectFailure("untracked features", run(r, opt), "landmarks fit the estimate", t + opt.max_imu_only_time);
  }
  {
    // From t on, a tenth more of the features each frame read noise: the
    // estimate loses them a few at a time (never most of its landmarks in
    // one solve), until the newest frame's fit none.
    Recording r = rec;
    std::mt19937 rng(5);
    std::uniform_real_distribution<double> u(-0.8, 0.8);
    for (auto& f : r.frames) {
      if (f.stamp < t - 1e-9) continue;
      const double share = std::min(1.0, 0.1 * std::round((f.stamp - t) / 0.05 + 1.0));
      for (size_t i = 0; i < f.size(); ++i)
        if (f.ids[i] % 10 < 10 * share) f.xy[i] = Vector2d(u(rng), u(rng));
    }
    expectFailure("features turning to noise", run(r, opt), "tracked features fit", t);
  }
  // "state is not finite" is not tested: ImuBuffer rejects non-finite
  // readings, and the other checks catch a diverging solve first.
}
