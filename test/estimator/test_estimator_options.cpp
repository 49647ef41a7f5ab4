// The estimator options a run used are written beside its outputs
// (EstimatorOptions::save) in the YAML EstimatorOptions::load reads: loading
// the written file gives the same options back.
#include "td_vio/config/vins_config.h"
#include "td_vio/estimator/estimator.h"

#include <gtest/gtest.h>

#include <fstream>
#include <sstream>

using namespace td_vio;

TEST(EstimatorOptions, SavedOptionsLoadBackUnchanged) {
  EstimatorOptions o = EstimatorOptions::load(TD_VIO_SOURCE_DIR "/config/euroc/euroc_config.yaml");
  // Values that differ from the file and from the defaults.
  o.sigma_o = 0.004;
  o.num_keyframes = 6;
  o.num_recent = 2;
  o.pause_recorded_views = true;
  o.td_anchor_sigma = 0.0;
  o.rolling_shutter = true;
  o.rolling_shutter_tr = 0.03;
  o.image_height = 480;
  o.p_b_c = Eigen::Vector3d(0.01, -0.02, 0.03);
  o.single_td = true;
  o.prior_landmarks = 15;
  o.onset_td_searches = 7;
  o.marginalize_ended_tracks = true;
  o.marginalize_landmark_copies = false;  // the default is on
  o.landmark_copy_min_parallax = 2.5;
  o.landmark_copy_delay = 3.0;
  o.function_tolerance = 1e-5;
  o.initial_trust_region_radius = 1e6;
  o.gauge_prior = false;
  o.acc_bias_prior_sigma = 0.3;
  const std::string path = ::testing::TempDir() + "estimator_options.yaml";
  o.save(path);
  const EstimatorOptions l = EstimatorOptions::load(path);
  EXPECT_EQ(l.estimate_td, o.estimate_td);
  EXPECT_DOUBLE_EQ(l.td, o.td);
  EXPECT_EQ(l.rolling_shutter, o.rolling_shutter);
  EXPECT_DOUBLE_EQ(l.rolling_shutter_tr, o.rolling_shutter_tr);
  EXPECT_DOUBLE_EQ(l.image_height, o.image_height);
  EXPECT_EQ(l.estimate_extrinsic, o.estimate_extrinsic);
  EXPECT_LT((l.R_b_c - o.R_b_c).norm(), 1e-12);
  EXPECT_LT((l.p_b_c - o.p_b_c).norm(), 1e-12);
  EXPECT_DOUBLE_EQ(l.noise.acc_n, o.noise.acc_n);
  EXPECT_DOUBLE_EQ(l.noise.gyr_n, o.noise.gyr_n);
  EXPECT_DOUBLE_EQ(l.noise.acc_w, o.noise.acc_w);
  EXPECT_DOUBLE_EQ(l.noise.gyr_w, o.noise.gyr_w);
  EXPECT_DOUBLE_EQ(l.g_norm, o.g_norm);
  EXPECT_DOUBLE_EQ(l.max_solver_time, o.max_solver_time);
  EXPECT_EQ(l.max_num_iterations, o.max_num_iterations);
  EXPECT_DOUBLE_EQ(l.keyframe_parallax, o.keyframe_parallax);
  EXPECT_DOUBLE_EQ(l.sigma_o, o.sigma_o);
  EXPECT_EQ(l.num_keyframes, o.num_keyframes);
  EXPECT_EQ(l.num_recent, o.num_recent);
  EXPECT_EQ(l.single_td, o.single_td);
  EXPECT_EQ(l.prior_landmarks, o.prior_landmarks);
  EXPECT_EQ(l.onset_td_searches, o.onset_td_searches);
  EXPECT_EQ(l.marginalize_ended_tracks, o.marginalize_ended_tracks);
  EXPECT_EQ(l.marginalize_landmark_copies, o.marginalize_landmark_copies);
  EXPECT_DOUBLE_EQ(l.landmark_copy_min_parallax, o.landmark_copy_min_parallax);
  EXPECT_DOUBLE_EQ(l.landmark_copy_delay, o.landmark_copy_delay);
  EXPECT_EQ(l.pause_recorded_views, o.pause_recorded_views);
  EXPECT_DOUBLE_EQ(l.function_tolerance, o.function_tolerance);
  EXPECT_DOUBLE_EQ(l.initial_trust_region_radius, o.initial_trust_region_radius);
  EXPECT_EQ(l.gauge_prior, o.gauge_prior);
  EXPECT_DOUBLE_EQ(l.acc_bias_prior_sigma, o.acc_bias_prior_sigma);
  EXPECT_DOUBLE_EQ(l.td_anchor_sigma, o.td_anchor_sigma);

  // The fields without a YAML key are in the file for the record.
  std::ifstream f(path);
  std::stringstream text;
  text << f.rdbuf();
  for (const char* key : {"max_pause_velocity", "pause_velocity_sigmas", "zero_velocity_sigma", "still_baseline",
                          "min_solve_landmarks", "onset_td_decisive_cost", "focal", "max_acc_bias",
                          "lost_min_tracked", "outlier_reprojection_px", "reprojection_sigma_px"})
    EXPECT_NE(text.str().find(std::string(key) + ":"), std::string::npos) << key;
}

TEST(EstimatorOptions, UnwritablePathIsNamed) {
  const std::string path = "/nonexistent-directory/estimator_options.yaml";
  try {
    EstimatorOptions().save(path);
    FAIL() << "expected an error";
  } catch (const std::exception& e) {
    EXPECT_NE(std::string(e.what()).find(path), std::string::npos) << e.what();
  }
}
