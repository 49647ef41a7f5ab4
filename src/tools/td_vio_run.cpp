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
// summary.json (first estimate, coverage, resets, speed, ATE).
// --loop N plays the bag N times with its own stamps, as `rosbag play -l`
// does: time jumps back at every loop and td_vio restarts (a long-run test).

#include "td_vio/config/yaml_reader.h"
#include "td_vio/io/trajectory_writer.h"
#include "td_vio/pipeline/pipeline.h"
#include "td_vio/pipeline/run_summary.h"
#include "td_vio/ros/feature_conversions.h"
#include "td_vio/ros/image_conversions.h"
#include "td_vio/ros/imu_conversions.h"

#include <rosbag/bag.h>
#include <rosbag/view.h>
#include <sensor_msgs/Image.h>
#include <sensor_msgs/Imu.h>
#include <sensor_msgs/PointCloud.h>

#include <Eigen/Geometry>

#include <algorithm>
#include <condition_variable>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <deque>
#include <exception>
#include <fstream>
#include <map>
#include <mutex>
#include <optional>
#include <thread>

using namespace td_vio;

namespace {

const char kUsage[] =
    "usage: td_vio_run --config <VINS-Mono yaml> --bag <bag> --out <dir> [--gt <tum|csv>]\n"
    "                  [--init initializer|ground-truth] [--features] [--td-mode per-frame|single|off] [--realtime]\n"
    "                  [--loop N] [--init-error S,G,T] [--init-after T] [--help]\n"
    "\n"
    "Runs td_vio's tracker, initialiser and estimator on a bag, deterministically (solver iteration\n"
    "limits only; --realtime applies max_solver_time and two solver threads instead).\n"
    "  --config    VINS-Mono YAML (imu_topic, image_topic, camera, IMU noise, extrinsics, td)\n"
    "  --bag       bag with imu_topic and image_topic, or /feature_tracker/feature (PointCloud)\n"
    "  --out       folder for vins_result_no_loop.csv, trajectory.tum, td_bias.csv, timing.csv, summary.json\n"
    "  --gt        ground truth (TUM or EuRoC state_groundtruth_estimate0/data.csv): prints the ATE\n"
    "  --init      initializer (default) or ground-truth (needs --gt)\n"
    "  --features  read /feature_tracker/feature even when the bag has images\n"
    "  --td-mode   per-frame (default), single (one td for the window) or off\n"
    "  --loop N    play the bag N times, as rosbag play -l does\n"
    "  --init-error S,G,T  start off by a relative scale S, a tilt of G deg against gravity and T s\n"
    "              of time offset (with a 50 ms td prior): how the estimator converges from it\n"
    "  --init-after T  ask the initialiser only from T s after the first image (a start in motion)\n"
    "  --help      this text\n";

int usage(const std::string& why) {
  std::fprintf(stderr, "td_vio_run: %s\n%s", why.c_str(), kUsage);
  return 2;
}

// While not initialised, why not: at most once per this many seconds of data
// (deterministic, as the nodelet's throttled log is in wall time).
constexpr double kWaitingMessagePeriod = 2.0;  // [s]

// One input for the estimator thread, in bag order.
struct Input {
  enum Kind { kImu, kFrame, kFeatures, kBadImage, kBadFeatures, kEndOfPlay, kEnd };
  Kind kind = kEnd;
  ImuSample imu;
  TrackedFrame frame;
  double stamp = NAN;  // of a frame or of a dropped message
  std::string error;   // why it was dropped
};

// Bounded queue between the reader/tracker thread and the estimator thread.
class InputQueue {
 public:
  explicit InputQueue(size_t capacity) : capacity_(capacity) {}
  // Blocks while full; false once closed (the consumer gave up).
  bool push(Input in) {
    std::unique_lock<std::mutex> lock(mutex_);
    not_full_.wait(lock, [&] { return queue_.size() < capacity_ || closed_; });
    if (closed_) return false;
    queue_.push_back(std::move(in));
    not_empty_.notify_one();
    return true;
  }
  Input pop() {
    std::unique_lock<std::mutex> lock(mutex_);
    not_empty_.wait(lock, [&] { return !queue_.empty(); });
    Input in = std::move(queue_.front());
    queue_.pop_front();
    not_full_.notify_one();
    return in;
  }
  void close() {
    std::lock_guard<std::mutex> lock(mutex_);
    closed_ = true;
    not_full_.notify_all();
  }

 private:
  size_t capacity_;
  std::mutex mutex_;
  std::condition_variable not_full_, not_empty_;
  std::deque<Input> queue_;
  bool closed_ = false;
};

bool endsWith(const std::string& s, const std::string& suffix) {
  return s.size() >= suffix.size() && s.compare(s.size() - suffix.size(), suffix.size(), suffix) == 0;
}

}  // namespace

int main(int argc, char** argv) {
  std::map<std::string, std::string> args;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--help" || a == "-h") {
      std::printf("%s", kUsage);
      return 0;
    }
    if (a == "--features" || a == "--realtime") {
      args[a.substr(2)] = "1";
    } else if (a.rfind("--", 0) == 0 && i + 1 < argc) {
      args[a.substr(2)] = argv[++i];
    } else {
      return usage("unexpected argument '" + a + "'");
    }
  }
  for (const char* key : {"config", "bag", "out"})
    if (!args.count(key)) return usage(std::string("missing --") + key);

  try {
    const std::string config = args["config"];
    const YamlReader yaml(config);
    const std::string imu_topic = yaml.text("imu_topic");
    const std::string image_topic = yaml.text("image_topic");
    EstimatorOptions eo = EstimatorOptions::load(config);
    if (!args.count("realtime")) {
      // Deterministic: the same result on any machine load.
      eo.max_solver_time = 1e6;
      eo.num_threads = 1;
    }
    int loops = 1;
    if (args.count("loop")) {
      try {
        loops = std::stoi(args["loop"]);
      } catch (const std::exception&) {
        loops = 0;
      }
      if (loops < 1) return usage("--loop must be a positive number of plays");
    }
    const std::string td_mode = args.count("td-mode") ? args["td-mode"] : "per-frame";
    if (td_mode == "single") eo.single_td = true;
    else if (td_mode == "off") eo.estimate_td = false;
    else if (td_mode != "per-frame") return usage("--td-mode must be per-frame, single or off");

    std::vector<GroundTruthState> gt;
    if (args.count("gt"))
      gt = endsWith(args["gt"], ".csv") ? readEurocGroundTruthCsv(args["gt"]) : readTumTrajectory(args["gt"]);
    const std::string init = args.count("init") ? args["init"] : "initializer";
    if (init != "ground-truth" && init != "initializer") return usage("--init must be initializer or ground-truth");
    if (init == "ground-truth" && gt.empty()) return usage("--init ground-truth needs --gt");
    InitialStateError init_error;
    if (args.count("init-error")) {
      char tail = 0;
      if (std::sscanf(args["init-error"].c_str(), "%lf,%lf,%lf%c", &init_error.scale, &init_error.gravity_deg,
                      &init_error.td, &tail) != 3)
        return usage("--init-error takes scale,gravity_deg,td_s (e.g. 0.05,1,0.04)");
    }
    double init_after = 0.0;
    if (args.count("init-after")) {
      char* end = nullptr;
      init_after = std::strtod(args["init-after"].c_str(), &end);
      if (end == args["init-after"].c_str() || *end != 0 || !std::isfinite(init_after) || init_after < 0.0)
        return usage("--init-after takes a number of seconds >= 0");
    }

    rosbag::Bag bag;
    bag.open(args["bag"], rosbag::bagmode::Read);
    if (!gt.empty()) {
      // Ground truth in a frame that is not gravity-aligned (e.g. a calibration
      // target's) is rotated so that z is up: gravity is the mean of R_w_b * acc
      // over the sequence, where the true accelerations average out.
      Eigen::Vector3d g_sum = Eigen::Vector3d::Zero();
      int n = 0;
      for (const rosbag::MessageInstance& m : rosbag::View(bag, rosbag::TopicQuery(imu_topic))) {
        sensor_msgs::Imu::ConstPtr imu = m.instantiate<sensor_msgs::Imu>();
        if (!imu) continue;
        const ImuSample s = ros_adapter::fromRos(*imu);
        NavState x;
        if (!interpolateGroundTruth(gt, s.t, &x)) continue;
        g_sum += x.q_w_b * s.acc;
        ++n;
      }
      if (n > 100) {
        const Eigen::Vector3d up = g_sum.normalized();
        const Eigen::Quaterniond q_align = Eigen::Quaterniond::FromTwoVectors(up, Eigen::Vector3d::UnitZ());
        const double angle = std::acos(std::min(1.0, up.z())) * 180.0 / M_PI;
        if (angle > 1.0) {
          std::printf("td_vio_run: ground truth frame is %.1f deg from gravity-aligned; rotating it (z up)\n", angle);
          for (GroundTruthState& g : gt) {
            g.x.p_w_b = q_align * g.x.p_w_b;
            g.x.v_w_b = q_align * g.x.v_w_b;
            g.x.q_w_b = (q_align * g.x.q_w_b).normalized();
          }
        }
      }
    }

    Pipeline pipeline(config);
    pipeline.setEstimatorOptions(eo);
    // The configured td plus half the rolling-shutter readout: the middle row.
    const double td0 = eo.td + (eo.rolling_shutter ? 0.5 * eo.rolling_shutter_tr : 0.0);
    if (init == "ground-truth") {
      pipeline.setInitializer(groundTruthInitializer(gt, eo.num_keyframes + eo.num_recent, td0, eo.R_b_c, eo.p_b_c, eo.g_norm));
    } else {
      InitializerOptions io = InitializerOptions::load(config);
      io.td_initial = td0;
      if (args.count("realtime")) io.setLiveTimeLimits();
      pipeline.setInitializer(visualInertialInitializer(io));
    }
    if (args.count("init-error")) pipeline.setInitializer(perturbedInitializer(pipeline.initializer(), init_error));
    if (args.count("init-after")) pipeline.setInitializer(delayedInitializer(pipeline.initializer(), init_after));

    const std::string feature_topic = "/feature_tracker/feature";
    bool use_features = args.count("features") > 0;
    {
      rosbag::View images(bag, rosbag::TopicQuery(image_topic));
      if (images.size() == 0) use_features = true;
    }
    const std::string frame_topic = use_features ? feature_topic : image_topic;
    rosbag::View view(bag, rosbag::TopicQuery(std::vector<std::string>{imu_topic, frame_topic}));
    size_t n_imu = 0, n_frames = 0;
    {
      rosbag::View iv(bag, rosbag::TopicQuery(imu_topic)), fv(bag, rosbag::TopicQuery(frame_topic));
      n_imu = iv.size();
      n_frames = fv.size();
    }
    if (n_imu == 0) throw std::runtime_error(args["bag"] + ": no messages on imu_topic '" + imu_topic + "'");
    if (n_frames == 0) throw std::runtime_error(args["bag"] + ": no messages on '" + frame_topic + "'");

    const std::string out = args["out"];
    TrajectoryWriter writer(out);
    // Kept per play only (for its ATE): a long --loop run holds no more
    // than one play's outputs.
    std::vector<EstimatorOutput> play;
    std::vector<AteResult> play_ate;
    std::vector<double> solve;
    double final_td = NAN;
    std::optional<EstimatorOutput> last;
    RunSummary summary;
    size_t resets_seen = 0;
    auto write = [&](const std::vector<EstimatorOutput>& outs) {
      const auto& reasons = pipeline.stats().reset_reasons;
      for (; resets_seen < reasons.size(); ++resets_seen) summary.addReset(reasons[resets_seen]);
      for (const EstimatorOutput& o : outs) {
        summary.addOutput(o);
        writer.write(o, RunHealth{pipeline.estimator().imu().size(), pipeline.framesQueued()});
        play.push_back(o);
        solve.push_back(o.solve_ms);
        final_td = o.td;
        last = o;
      }
    };

    // Reader/tracker thread: bag order, images tracked, bad messages marked.
    InputQueue inputs(4000);
    std::exception_ptr reader_error;
    std::thread reader([&]() {
      try {
        FeatureTracker tracker(TrackerOptions::load(config), loadCamera(config));
        for (int loop = 0; loop < loops; ++loop) {
          for (const rosbag::MessageInstance& m : view) {
            Input in;
            if (m.getTopic() == imu_topic) {
              sensor_msgs::Imu::ConstPtr imu = m.instantiate<sensor_msgs::Imu>();
              if (!imu)
                throw std::runtime_error("'" + imu_topic + "' holds " + m.getDataType() + ", expected sensor_msgs/Imu");
              in.kind = Input::kImu;
              in.imu = ros_adapter::fromRos(*imu);
            } else if (use_features) {
              sensor_msgs::PointCloud::ConstPtr cloud = m.instantiate<sensor_msgs::PointCloud>();
              if (!cloud)
                throw std::runtime_error("'" + frame_topic + "' holds " + m.getDataType() + ", expected sensor_msgs/PointCloud");
              in.stamp = cloud->header.stamp.toSec();
              try {
                in.frame = ros_adapter::fromPointCloud(*cloud);
                in.kind = Input::kFeatures;
              } catch (const std::invalid_argument& e) {
                in.kind = Input::kBadFeatures;
                in.error = e.what();
              }
            } else {
              sensor_msgs::Image::ConstPtr img = m.instantiate<sensor_msgs::Image>();
              if (!img)
                throw std::runtime_error("'" + frame_topic + "' holds " + m.getDataType() + ", expected sensor_msgs/Image");
              in.stamp = img->header.stamp.toSec();
              try {
                in.frame = tracker.track(ros_adapter::monoImage(img), in.stamp);
                in.kind = Input::kFrame;
              } catch (const ImageError& e) {
                in.kind = Input::kBadImage;
                in.error = e.what();
              }
            }
            if (!inputs.push(std::move(in))) return;
          }
          Input end_of_play;
          end_of_play.kind = Input::kEndOfPlay;
          if (!inputs.push(std::move(end_of_play))) return;
        }
      } catch (...) {
        reader_error = std::current_exception();
      }
      inputs.push(Input());  // kEnd
    });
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
    size_t done = 0, bad_images = 0, bad_features = 0, bad_imu = 0;
    double first_t = NAN, last_t = NAN, data_s = 0.0;  // data_s: over all plays
    size_t said = 0;  // pipeline messages printed so far
    double next_waiting_message = -1e300;  // data time of the next "waiting" line
    auto tell = [&]() {
      for (; said < pipeline.stats().messages.size(); ++said)
        std::fprintf(stderr, "\ntd_vio_run: %s\n", pipeline.stats().messages[said].c_str());
    };
    for (Input in = inputs.pop(); in.kind != Input::kEnd; in = inputs.pop()) {
      tell();
      switch (in.kind) {
        case Input::kImu:
          if (!accepted(pipeline.addImu(in.imu))) ++bad_imu;
          continue;
        case Input::kEndOfPlay:
          write(pipeline.poll());
          summary.endPlay();
          next_waiting_message = -1e300;
          if (!std::isnan(first_t)) data_s += last_t - first_t;
          first_t = NAN;
          if (!gt.empty()) play_ate.push_back(absoluteTrajectoryError(play, gt));
          play.clear();
          continue;
        case Input::kFrame:
          pipeline.addTrackedFrame(in.frame);
          break;
        case Input::kFeatures:
          pipeline.addFeatures(in.frame);
          break;
        case Input::kBadImage:
          if (++bad_images <= 5) std::fprintf(stderr, "\ntd_vio_run: image dropped: %s\n", in.error.c_str());
          break;
        case Input::kBadFeatures:
          if (++bad_features <= 5) std::fprintf(stderr, "\ntd_vio_run: features dropped: %s\n", in.error.c_str());
          break;
        case Input::kEnd:
          break;
      }
      ++done;
      last_t = in.stamp;
      if (std::isnan(first_t)) first_t = last_t;
      summary.addImage(in.stamp);
      write(pipeline.poll());
      if (!pipeline.estimator().initialized() && !pipeline.initializerReason().empty() &&
          in.stamp >= next_waiting_message) {
        std::fprintf(stderr, "\ntd_vio_run: waiting for initialisation (%.1f s after the first image): %s\n",
                     in.stamp - first_t, pipeline.initializerReason().c_str());
        next_waiting_message = in.stamp + kWaitingMessagePeriod;
      }
      if (done % 20 == 0 || done == n_frames * loops) {
        const int width = 40, filled = static_cast<int>(width * done / (n_frames * loops));
        std::fprintf(stderr, "\r[%s%s] %3zu%%  frame %zu/%zu", std::string(filled, '#').c_str(),
                     std::string(width - filled, '.').c_str(), 100 * done / (n_frames * loops), done, n_frames * loops);
      }
    }
    if (reader_error) std::rethrow_exception(reader_error);
    tell();
    std::fprintf(stderr, "\n");
    const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();

    std::sort(solve.begin(), solve.end());
    const auto& st = pipeline.stats();
    std::printf("td_vio_run: %zu frames in, %d estimated, %d resets", done, st.frames_estimated, st.resets);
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
                  summary.timeToFirstEstimate(), summary.coverage(), summary.estimatedSpan(), summary.imageSpan());    std::printf("\n  data %.1f s processed in %.1f s (%.1fx real time); solve p50 %.1f ms, p95 %.1f ms\n",
                data_s, wall, data_s / wall, solve.empty() ? NAN : solve[solve.size() / 2],
                solve.empty() ? NAN : solve[std::min(solve.size() - 1, solve.size() * 95 / 100)]);
    if (!std::isnan(final_td)) std::printf("  final td %.1f ms\n", 1e3 * final_td);
    if (bad_images || bad_features || bad_imu)
      std::printf("  dropped input: %zu images, %zu feature messages, %zu IMU readings\n", bad_images, bad_features, bad_imu);
    if (!gt.empty()) {
      if (loops == 1) {
        std::printf("  ATE (SE(3)-aligned, %d poses): %.3f m\n", play_ate[0].matched, play_ate[0].rmse);
      } else {
        // Every play starts a new world frame: aligned one by one.
        std::printf("  ATE per play (SE(3)-aligned) [m]:");
        for (const AteResult& a : play_ate) std::printf(" %.3f", a.rmse);
        std::printf("\n");
      }
    }
    summary.set("data_s", data_s);
    summary.set("wall_s", wall);
    summary.set("realtime_factor", wall > 0.0 ? data_s / wall : NAN);
    summary.set("solve_p50_ms", solve.empty() ? NAN : solve[solve.size() / 2]);
    summary.set("solve_p95_ms", solve.empty() ? NAN : solve[std::min(solve.size() - 1, solve.size() * 95 / 100)]);
    summary.set("final_td_s", final_td);
    if (!gt.empty() && !play_ate.empty()) {
      summary.set("ate_m", play_ate.back().rmse);
      summary.set("ate_poses", play_ate.back().matched);
    }
    if (std::isnan(summary.timeToFirstEstimate())) summary.set("waiting_reason", pipeline.initializerReason());
    if (last && pipeline.estimator().options().estimate_extrinsic != 0) {
      writer.writeExtrinsic(*last);
      const Eigen::AngleAxisd aa(last->R_b_c);
      std::printf("  extrinsic estimated (estimate_extrinsic %d): rotation %.2f deg about (%.3f %.3f %.3f), "
                  "translation (%.4f %.4f %.4f) m, in extrinsic_parameter.csv\n",
                  pipeline.estimator().options().estimate_extrinsic, aa.angle() * 180.0 / M_PI, aa.axis().x(),
                  aa.axis().y(), aa.axis().z(), last->p_b_c.x(), last->p_b_c.y(), last->p_b_c.z());
    }
    {
      std::ofstream js(out + "/summary.json");
      js << summary.json();
      if (!js) throw std::runtime_error(out + "/summary.json: cannot write");
    }
    std::printf("  outputs in %s: vins_result_no_loop.csv trajectory.tum td_bias.csv timing.csv summary.json\n", out.c_str());
    return 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "td_vio_run: error: %s\n", e.what());
    return 1;
  }
}
