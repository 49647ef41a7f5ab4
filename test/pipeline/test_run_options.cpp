// td_vio_run's command line (run_options.h): defaults, every option, --help,
// and bad arguments, each with an error that names the problem; the options
// it sets in the estimator. And the ground truth's rotation to z up
// (ground_truth_gravity.h).
#include "td_vio/pipeline/ground_truth_gravity.h"
#include "td_vio/pipeline/run_options.h"

#include <gtest/gtest.h>
#include <Eigen/Geometry>

using namespace td_vio;

namespace {

const std::vector<std::string> kRequired = {"--config", "c.yaml", "--bag", "b.bag", "--out", "o"};

RunArguments parse(std::vector<std::string> extra) {
  std::vector<std::string> args = kRequired;
  args.insert(args.end(), extra.begin(), extra.end());
  return parseRunArguments(args);
}

// The error of parsing kRequired + extra ("" when it parsed).
std::string errorOf(std::vector<std::string> extra) {
  const RunArguments r = parse(std::move(extra));
  return r.action == RunArguments::Action::kError ? r.error : "";
}

}  // namespace

TEST(RunOptions, RequiredOnlyGivesTheDefaults) {
  const RunArguments r = parse({});
  ASSERT_EQ(r.action, RunArguments::Action::kRun) << r.error;
  const RunOptions& o = r.options;
  EXPECT_EQ(o.config_path, "c.yaml");
  EXPECT_EQ(o.bag_path, "b.bag");
  EXPECT_EQ(o.out_dir, "o");
  EXPECT_EQ(o.ground_truth_path, "");
  EXPECT_EQ(o.init, RunOptions::InitMode::kInitializer);
  EXPECT_EQ(o.td_mode, RunOptions::TdMode::kPerFrame);
  EXPECT_FALSE(o.force_features);
  EXPECT_FALSE(o.realtime);
  EXPECT_EQ(o.plays, 1);
  EXPECT_FALSE(o.init_error.has_value());
  EXPECT_FALSE(o.init_after_s.has_value());
}

TEST(RunOptions, EveryOption) {
  const RunArguments r = parse({"--gt", "gt.tum", "--init", "ground-truth", "--features", "--td-mode", "single",
                                "--realtime", "--loop", "3", "--init-error", "0.05,1,0.04", "--init-after", "2.5"});
  ASSERT_EQ(r.action, RunArguments::Action::kRun) << r.error;
  const RunOptions& o = r.options;
  EXPECT_EQ(o.ground_truth_path, "gt.tum");
  EXPECT_EQ(o.init, RunOptions::InitMode::kGroundTruth);
  EXPECT_TRUE(o.force_features);
  EXPECT_EQ(o.td_mode, RunOptions::TdMode::kSingle);
  EXPECT_TRUE(o.realtime);
  EXPECT_EQ(o.plays, 3);
  ASSERT_TRUE(o.init_error.has_value());
  EXPECT_DOUBLE_EQ(o.init_error->scale, 0.05);
  EXPECT_DOUBLE_EQ(o.init_error->gravity_deg, 1.0);
  EXPECT_DOUBLE_EQ(o.init_error->td, 0.04);
  ASSERT_TRUE(o.init_after_s.has_value());
  EXPECT_DOUBLE_EQ(*o.init_after_s, 2.5);
  EXPECT_EQ(parse({"--td-mode", "off"}).options.td_mode, RunOptions::TdMode::kOff);
}

TEST(RunOptions, HelpWinsOverMissingArguments) {
  EXPECT_EQ(parseRunArguments({"--help"}).action, RunArguments::Action::kHelp);
  EXPECT_EQ(parseRunArguments({"-h"}).action, RunArguments::Action::kHelp);
  EXPECT_EQ(parse({"--help"}).action, RunArguments::Action::kHelp);
  const std::string usage = runUsage();
  EXPECT_EQ(usage.rfind("usage: td_vio_run --config", 0), 0u) << usage;
  for (const char* option : {"--bag", "--out", "--gt", "--init", "--features", "--td-mode", "--realtime", "--loop",
                             "--init-error", "--init-after", "summary.json"})
    EXPECT_NE(usage.find(option), std::string::npos) << option;
}

TEST(RunOptions, BadArgumentsAreNamed) {
  EXPECT_EQ(parseRunArguments({}).error, "missing --config");
  EXPECT_EQ(parseRunArguments({"--config", "c.yaml", "--out", "o"}).error, "missing --bag");
  EXPECT_EQ(parseRunArguments({"--config", "c.yaml", "--bag", "b.bag"}).error, "missing --out");
  EXPECT_EQ(errorOf({"stray"}), "unexpected argument 'stray'");
  EXPECT_EQ(errorOf({"--tdmode", "off"}), "unknown option '--tdmode'");
  EXPECT_EQ(errorOf({"--gt"}), "--gt needs a value");
  for (const char* loops : {"0", "-2", "two", "2x", ""})
    EXPECT_EQ(errorOf({"--loop", loops}), "--loop must be a positive number of plays") << loops;
  EXPECT_EQ(errorOf({"--td-mode", "sometimes"}), "--td-mode must be per-frame, single or off");
  EXPECT_EQ(errorOf({"--init", "vins"}), "--init must be initializer or ground-truth");
  EXPECT_EQ(errorOf({"--init", "ground-truth"}), "--init ground-truth needs --gt");
  for (const char* e : {"0.05,1", "0.05,1,0.04,7", "a,b,c", "0.05;1;0.04"})
    EXPECT_EQ(errorOf({"--init-error", e}), "--init-error takes scale,gravity_deg,td_s (e.g. 0.05,1,0.04)") << e;
  for (const char* t : {"-1", "soon", "nan", "inf", "1s"})
    EXPECT_EQ(errorOf({"--init-after", t}), "--init-after takes a number of seconds >= 0") << t;
}

TEST(RunOptions, EstimatorOptionsForTheRun) {
  EstimatorOptions yaml;
  yaml.max_solver_time = 0.04;
  yaml.num_threads = 2;
  RunOptions run;
  // Deterministic unless realtime: iteration limits only, one thread.
  EstimatorOptions eo = runEstimatorOptions(run, yaml);
  EXPECT_EQ(eo.max_solver_time, 1e6);
  EXPECT_EQ(eo.num_threads, 1);
  EXPECT_TRUE(eo.estimate_td);
  EXPECT_FALSE(eo.single_td);
  run.realtime = true;
  run.td_mode = RunOptions::TdMode::kSingle;
  eo = runEstimatorOptions(run, yaml);
  EXPECT_EQ(eo.max_solver_time, 0.04);
  EXPECT_EQ(eo.num_threads, 2);
  EXPECT_TRUE(eo.single_td);
  run.td_mode = RunOptions::TdMode::kOff;
  EXPECT_FALSE(runEstimatorOptions(run, yaml).estimate_td);

  yaml.td = 0.01;
  EXPECT_DOUBLE_EQ(runInitialTd(yaml), 0.01);
  yaml.rolling_shutter = true;
  yaml.rolling_shutter_tr = 0.03;
  EXPECT_DOUBLE_EQ(runInitialTd(yaml), 0.01 + 0.015);  // the middle row
}

// A body at rest in a frame tilted by 30 deg: the accelerometer reads
// gravity, the ground truth is rotated back to z up.
TEST(GroundTruthGravity, RotatesATiltedFrameToZUp) {
  const Eigen::Quaterniond q_tilt(Eigen::AngleAxisd(30.0 * M_PI / 180.0, Eigen::Vector3d::UnitX()));
  std::vector<GroundTruthState> gt(2);
  gt[0].t = 0.0;
  gt[1].t = 10.0;
  for (GroundTruthState& g : gt) {
    g.x.q_w_b = q_tilt;
    g.x.p_w_b = q_tilt * Eigen::Vector3d(0.0, 0.0, 1.0);
  }
  GroundTruthGravity gravity(gt);
  ImuSample s;
  s.acc = Eigen::Vector3d(0.0, 0.0, 9.81);  // body frame = z-up world before the tilt
  for (int i = 0; i < GroundTruthGravity::kMinReadings; ++i) {
    s.t = 0.05 * i;
    gravity.addImu(s);
  }
  s.t = 20.0;  // outside the ground truth: not counted
  gravity.addImu(s);
  EXPECT_EQ(gravity.readings(), GroundTruthGravity::kMinReadings);
  EXPECT_NEAR(gravity.alignZUp(&gt), 30.0, 1e-9);
  for (const GroundTruthState& g : gt) {
    EXPECT_NEAR(g.x.p_w_b.z(), 1.0, 1e-9);
    EXPECT_NEAR(g.x.q_w_b.angularDistance(Eigen::Quaterniond::Identity()), 0.0, 1e-9);
  }
}

TEST(GroundTruthGravity, LeavesAnAlignedFrameOrTooFewReadingsAlone) {
  std::vector<GroundTruthState> gt(2);
  gt[1].t = 10.0;
  GroundTruthGravity few(gt);
  ImuSample s;
  s.acc = Eigen::Vector3d(1.0, 0.0, 9.81);  // 5.8 deg off, but too few readings
  for (int i = 0; i < GroundTruthGravity::kMinReadings - 1; ++i) {
    s.t = 0.05 * i;
    few.addImu(s);
  }
  EXPECT_EQ(few.alignZUp(&gt), 0.0);
  GroundTruthGravity aligned(gt);
  s.acc = Eigen::Vector3d(0.1, 0.0, 9.81);  // 0.6 deg: within kMaxTiltDeg
  for (int i = 0; i < GroundTruthGravity::kMinReadings; ++i) {
    s.t = 0.05 * i;
    aligned.addImu(s);
  }
  EXPECT_EQ(aligned.alignZUp(&gt), 0.0);
  EXPECT_EQ(gt[0].x.q_w_b.coeffs(), Eigen::Quaterniond::Identity().coeffs());
}
