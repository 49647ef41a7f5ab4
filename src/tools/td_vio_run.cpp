// td_vio_run: the offline runner. Reads a bag with the rosbag API and runs the
// tracker, initialiser and estimator in time order, as fast as possible and
// deterministically (solver iteration limit only, one solver thread), no ROS
// master. Reading and tracking run in a thread of their own, ahead of the
// estimator (as the tracker nodelet does beside the estimator's): the
// tracker does not depend on the estimate, so the result is the same as in
// one thread.
//
//   td_vio_run --config <VINS-Mono yaml> --bag <bag> --out <dir>
//              [--gt <tum | EuRoC state_groundtruth csv>] [--init initializer|ground-truth]
//              [--features] [--td-mode per-frame|single|off] [--realtime] [--loop N]
//              [--init-error S,G,T] [--init-after T] [--help]
//
// Inputs: imu_topic and image_topic from the YAML, or (with --features, or
// when the bag has no images) an external front end's VINS-Mono PointCloud on
// /feature_tracker/feature. Outputs in --out: vins_result_no_loop.csv
// (VINS-Mono format), trajectory.tum (body poses at the corrected times, for
// evo), td_bias.csv, timing.csv (with resident memory and queue sizes),
// summary.json (first estimate, coverage, resets, speed, ATE: run_summary.h).
// --loop N plays the bag N times with its own stamps, as `rosbag play -l`
// does: time jumps back at every loop and td_vio restarts (a long-run test).
//
// The command line is parsed in the ROS-free core (run_options.h), the bag
// read by the reader thread of bag_input.h; here: the estimator side
// (RunLoop) and the report (printReport, writeSummary).

#include "bag_input.h"

#include "td_vio/config/yaml_reader.h"
#include "td_vio/io/trajectory_writer.h"
#include "td_vio/pipeline/pipeline.h"
#include "td_vio/pipeline/run_options.h"
#include "td_vio/pipeline/run_summary.h"

#include <rosbag/bag.h>

#include <Eigen/Geometry>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <exception>
#include <fstream>
#include <optional>
#include <thread>

using namespace td_vio;

namespace {

int usageError(const std::string& why) {
  std::fprintf(stderr, "td_vio_run: %s\n%s", why.c_str(), runUsage());
  return 2;
}

// While not initialised, why not: at most once per this many seconds of data
// (deterministic, as the nodelet's throttled log is in wall time).
constexpr double kWaitingMessagePeriod = 2.0;  // [s]
// Dropped images (and feature messages) are named up to this many times.
constexpr size_t kDroppedInputsNamed = 5;

// --- the run loop (estimator side)

// What a run produced, for the report and summary.json.
struct RunResults {
  RunSummary summary;
  size_t frames_done = 0;  // images or feature messages taken, dropped ones included
  size_t bad_images = 0, bad_features = 0, bad_imu = 0;
  double data_s = 0.0;  // data time over all plays [s]
  double wall_s = NAN;  // wall time of the run loop [s]
  std::vector<double> solve_ms;  // per estimate
  double final_td_s = NAN;
  std::optional<EstimatorOutput> last;
  std::vector<AteResult> play_ate;  // per play (with ground truth)
};

// Inputs in bag order into the pipeline; estimates into the files and the
// results; progress, waiting reasons and the pipeline's messages on stderr.
class RunLoop {
 public:
  RunLoop(Pipeline* pipeline, TrajectoryWriter* writer, const std::vector<GroundTruthState>& gt,
          size_t frames_total, RunResults* results)
      : pipeline_(*pipeline), writer_(*writer), gt_(gt), frames_total_(frames_total), r_(*results) {}

  void consume(const Input& in) {
    tellMessages();
    switch (in.kind) {
      case Input::kImu:
        if (!accepted(pipeline_.addImu(in.imu))) ++r_.bad_imu;
        return;
      case Input::kEndOfPlay:
        endPlay();
        return;
      case Input::kFrame:
        pipeline_.addTrackedFrame(in.frame);
        break;
      case Input::kFeatures:
        pipeline_.addFeatures(in.frame);
        break;
      case Input::kBadImage:
        if (++r_.bad_images <= kDroppedInputsNamed)
          std::fprintf(stderr, "\ntd_vio_run: image dropped: %s\n", in.error.c_str());
        break;
      case Input::kBadFeatures:
        if (++r_.bad_features <= kDroppedInputsNamed)
          std::fprintf(stderr, "\ntd_vio_run: features dropped: %s\n", in.error.c_str());
        break;
      case Input::kEnd:
        break;
    }
    frameTaken(in.stamp);
  }

  // The pipeline's messages not printed yet.
  void tellMessages() {
    for (; said_ < pipeline_.stats().messages.size(); ++said_)
      std::fprintf(stderr, "\ntd_vio_run: %s\n", pipeline_.stats().messages[said_].c_str());
  }

 private:
  void frameTaken(double stamp) {
    ++r_.frames_done;
    last_t_ = stamp;
    if (std::isnan(first_t_)) first_t_ = last_t_;
    r_.summary.addImage(stamp);
    write(pipeline_.poll());
    if (!pipeline_.estimator().initialized() && !pipeline_.initializerReason().empty() &&
        stamp >= next_waiting_message_) {
      std::fprintf(stderr, "\ntd_vio_run: waiting for initialisation (%.1f s after the first image): %s\n",
                   stamp - first_t_, pipeline_.initializerReason().c_str());
      next_waiting_message_ = stamp + kWaitingMessagePeriod;
    }
    const size_t done = r_.frames_done;
    if (done % 20 == 0 || done == frames_total_) {
      const int width = 40, filled = static_cast<int>(width * done / frames_total_);
      std::fprintf(stderr, "\r[%s%s] %3zu%%  frame %zu/%zu", std::string(filled, '#').c_str(),
                   std::string(width - filled, '.').c_str(), 100 * done / frames_total_, done, frames_total_);
    }
  }

  void endPlay() {
    write(pipeline_.poll());
    r_.summary.endPlay();
    next_waiting_message_ = -1e300;
    if (!std::isnan(first_t_)) r_.data_s += last_t_ - first_t_;
    first_t_ = NAN;
    if (!gt_.empty()) r_.play_ate.push_back(absoluteTrajectoryError(play_, gt_));
    play_.clear();
  }

  void write(const std::vector<EstimatorOutput>& outs) {
    const auto& reasons = pipeline_.stats().reset_reasons;
    for (; resets_seen_ < reasons.size(); ++resets_seen_) r_.summary.addReset(reasons[resets_seen_]);
    for (const EstimatorOutput& o : outs) {
      r_.summary.addOutput(o);
      writer_.write(o, RunHealth{pipeline_.estimator().imu().size(), pipeline_.framesQueued()});
      play_.push_back(o);
      r_.solve_ms.push_back(o.solve_ms);
      r_.final_td_s = o.td;
      r_.last = o;
    }
  }

  Pipeline& pipeline_;
  TrajectoryWriter& writer_;
  const std::vector<GroundTruthState>& gt_;
  const size_t frames_total_;  // over all plays
  RunResults& r_;
  // Kept per play only (for its ATE): a long --loop run holds no more than
  // one play's outputs.
  std::vector<EstimatorOutput> play_;
  size_t resets_seen_ = 0;  // pipeline resets passed to the summary
  size_t said_ = 0;         // pipeline messages printed
  double first_t_ = NAN, last_t_ = NAN;  // this play's first and latest frame stamps
  double next_waiting_message_ = -1e300;  // data time of the next "waiting" line
};

// Reads and tracks in a thread of its own while this one estimates.
void runBag(const BagInput& in, const RunOptions& run, Pipeline* pipeline, TrajectoryWriter* writer,
            const std::vector<GroundTruthState>& gt, RunResults* results) {
  InputQueue inputs(4000);
  std::exception_ptr reader_error;
  std::thread reader([&]() { readBag(in, run.config_path, run.plays, &inputs, &reader_error); });
  // The reader is stopped and joined however this scope is left.
  struct JoinReader {
    InputQueue& q;
    std::thread& t;
    ~JoinReader() {
      q.close();
      if (t.joinable()) t.join();
    }
  } join_reader{inputs, reader};

  const auto wall0 = std::chrono::steady_clock::now();
  RunLoop loop(pipeline, writer, gt, in.frame_messages * run.plays, results);
  for (Input input = inputs.pop(); input.kind != Input::kEnd; input = inputs.pop()) loop.consume(input);
  if (reader_error) std::rethrow_exception(reader_error);
  loop.tellMessages();
  std::fprintf(stderr, "\n");
  results->wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
}

// --- the report and summary.json

// Solve time percentiles of sorted times [ms] (NaN without estimates).
double solveP50(const std::vector<double>& sorted) { return sorted.empty() ? NAN : sorted[sorted.size() / 2]; }
double solveP95(const std::vector<double>& sorted) {
  return sorted.empty() ? NAN : sorted[std::min(sorted.size() - 1, sorted.size() * 95 / 100)];
}

void printReport(const RunResults& r, const RunOptions& run, Pipeline& pipeline, const std::vector<double>& solve,
                 bool with_gt) {
  const RunSummary& summary = r.summary;
  const auto& st = pipeline.stats();
  std::printf("td_vio_run: %zu frames in, %d estimated, %d resets", r.frames_done, st.frames_estimated, st.resets);
  for (const auto& [why, n] : summary.resetReasons()) {
    if (n == 1)
      std::printf(" [%s]", why.c_str());
    else
      std::printf(" [%dx %s]", n, why.c_str());
  }
  if (std::isnan(summary.timeToFirstEstimate()))
    std::printf("\n  no estimate: %s", pipeline.initializerReason().empty() ? "no frame reached the estimator"
                                                                           : pipeline.initializerReason().c_str());
  else
    std::printf("\n  first estimate %.2f s after the first image; coverage %.3f (%.1f of %.1f s)",
                summary.timeToFirstEstimate(), summary.coverage(), summary.estimatedSpan(), summary.imageSpan());
  std::printf("\n  data %.1f s processed in %.1f s (%.1fx real time); solve p50 %.1f ms, p95 %.1f ms\n", r.data_s,
              r.wall_s, r.data_s / r.wall_s, solveP50(solve), solveP95(solve));
  if (!std::isnan(r.final_td_s)) std::printf("  final td %.1f ms\n", 1e3 * r.final_td_s);
  if (r.bad_images || r.bad_features || r.bad_imu)
    std::printf("  dropped input: %zu images, %zu feature messages, %zu IMU readings\n", r.bad_images, r.bad_features,
                r.bad_imu);
  if (with_gt) {
    if (run.plays == 1) {
      std::printf("  ATE (SE(3)-aligned, %d poses): %.3f m\n", r.play_ate[0].matched, r.play_ate[0].rmse);
    } else {
      // Every play starts a new world frame: aligned one by one.
      std::printf("  ATE per play (SE(3)-aligned) [m]:");
      for (const AteResult& a : r.play_ate) std::printf(" %.3f", a.rmse);
      std::printf("\n");
    }
  }
}

// summary.json: RunSummary's fields (run_summary.h) and the run's own, each
// key with its unit: data_s, wall_s, realtime_factor (data time / wall time),
// solve_p50_ms, solve_p95_ms, final_td_s, ate_m and ate_poses (with ground
// truth), waiting_reason (without an estimate).
void writeSummary(RunResults* r, Pipeline& pipeline, const std::vector<double>& solve, bool with_gt,
                  const std::string& out_dir) {
  RunSummary& summary = r->summary;
  summary.set("data_s", r->data_s);
  summary.set("wall_s", r->wall_s);
  summary.set("realtime_factor", r->wall_s > 0.0 ? r->data_s / r->wall_s : NAN);
  summary.set("solve_p50_ms", solveP50(solve));
  summary.set("solve_p95_ms", solveP95(solve));
  summary.set("final_td_s", r->final_td_s);
  if (with_gt && !r->play_ate.empty()) {
    summary.set("ate_m", r->play_ate.back().rmse);
    summary.set("ate_poses", r->play_ate.back().matched);
  }
  if (std::isnan(summary.timeToFirstEstimate())) summary.set("waiting_reason", pipeline.initializerReason());
  std::ofstream js(out_dir + "/summary.json");
  js << summary.json();
  if (!js) throw std::runtime_error(out_dir + "/summary.json: cannot write");
}

// The estimated extrinsic (estimate_extrinsic 1 or 2): extrinsic_parameter.csv and a line.
void writeExtrinsic(const EstimatorOutput& last, int estimate_extrinsic, TrajectoryWriter* writer) {
  writer->writeExtrinsic(last);
  const Eigen::AngleAxisd aa(last.R_b_c);
  std::printf("  extrinsic estimated (estimate_extrinsic %d): rotation %.2f deg about (%.3f %.3f %.3f), "
              "translation (%.4f %.4f %.4f) m, in extrinsic_parameter.csv\n",
              estimate_extrinsic, aa.angle() * 180.0 / M_PI, aa.axis().x(), aa.axis().y(), aa.axis().z(),
              last.p_b_c.x(), last.p_b_c.y(), last.p_b_c.z());
}

int runTdVio(const RunOptions& run) {
  const YamlReader yaml(run.config_path);
  const std::string imu_topic = yaml.text("imu_topic");
  const std::string image_topic = yaml.text("image_topic");
  const EstimatorOptions eo = runEstimatorOptions(run, EstimatorOptions::load(run.config_path));
  std::vector<GroundTruthState> gt;
  if (!run.ground_truth_path.empty()) gt = readGroundTruth(run.ground_truth_path);
  if (run.init == RunOptions::InitMode::kGroundTruth && gt.empty()) return usageError("--init ground-truth needs --gt");

  BagInput in;
  in.path = run.bag_path;
  in.bag.open(run.bag_path, rosbag::bagmode::Read);
  if (!gt.empty()) alignGroundTruthWithGravity(in.bag, imu_topic, &gt);

  Pipeline pipeline(run.config_path);
  pipeline.setEstimatorOptions(eo);
  pipeline.setInitializer(runInitializer(run, eo, gt));
  chooseTopics(run, imu_topic, image_topic, &in);

  TrajectoryWriter writer(run.out_dir);
  // Every estimator option this run starts with, thresholds without a YAML key included.
  pipeline.estimator().options().save(writer.directory() + "/estimator_options.yaml");
  RunResults results;
  runBag(in, run, &pipeline, &writer, gt, &results);

  std::vector<double> solve = results.solve_ms;
  std::sort(solve.begin(), solve.end());
  printReport(results, run, pipeline, solve, !gt.empty());
  if (results.last && pipeline.estimator().options().estimate_extrinsic != 0)
    writeExtrinsic(*results.last, pipeline.estimator().options().estimate_extrinsic, &writer);
  writeSummary(&results, pipeline, solve, !gt.empty(), run.out_dir);
  std::printf("  outputs in %s: vins_result_no_loop.csv trajectory.tum td_bias.csv timing.csv summary.json "
              "estimator_options.yaml\n",
              run.out_dir.c_str());
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  const RunArguments args = parseRunArguments(std::vector<std::string>(argv + 1, argv + argc));
  if (args.action == RunArguments::Action::kHelp) {
    std::printf("%s", runUsage());
    return 0;
  }
  if (args.action == RunArguments::Action::kError) return usageError(args.error);
  try {
    return runTdVio(args.options);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "td_vio_run: error: %s\n", e.what());
    return 1;
  }
}
