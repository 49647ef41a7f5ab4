// td_vio's EstimatorOptions from a VINS-Mono YAML: every key checked, errors
// naming the file and the key.
#include "td_vio/estimator/estimator.h"

#include "td_vio/config/vins_config.h"
#include "td_vio/config/yaml_reader.h"

#include <Eigen/SVD>
#include <opencv2/core/eigen.hpp>
#include <opencv2/core/persistence.hpp>

#include <cmath>
#include <stdexcept>

namespace td_vio {

using Eigen::Matrix3d;

EstimatorOptions EstimatorOptions::load(const std::string& yaml_path) {
  const YamlReader y(yaml_path);
  EstimatorOptions o;
  o.estimate_td = y.integer("estimate_td") != 0;
  o.td = y.number("td");
  o.rolling_shutter = y.integer("rolling_shutter", 0) != 0;
  o.rolling_shutter_tr = y.number("rolling_shutter_tr", 0.0);
  if (o.rolling_shutter) o.image_height = y.number("image_height");
  o.estimate_extrinsic = y.integer("estimate_extrinsic");
  if (o.estimate_extrinsic < 0 || o.estimate_extrinsic > 2)
    throw ConfigError(yaml_path + ": key 'estimate_extrinsic' must be 0, 1 or 2");
  if (o.estimate_extrinsic != 2 || y.has("extrinsicRotation")) {
    const cv::Mat R = y.matrix("extrinsicRotation", 3, 3), t = y.matrix("extrinsicTranslation", 3, 1);
    for (int r = 0; r < 3; ++r) {
      for (int c = 0; c < 3; ++c) o.R_b_c(r, c) = R.at<double>(r, c);
      o.p_b_c[r] = t.at<double>(r);
    }
    Eigen::JacobiSVD<Matrix3d> svd(o.R_b_c, Eigen::ComputeFullU | Eigen::ComputeFullV);
    if ((o.R_b_c.transpose() * o.R_b_c - Matrix3d::Identity()).norm() > 1e-3)
      throw ConfigError(yaml_path + ": key 'extrinsicRotation' is not a rotation matrix");
    o.R_b_c = svd.matrixU() * svd.matrixV().transpose();
  }
  const ImuConfig imu = loadImuConfig(yaml_path);
  o.noise = imu.noise;
  o.g_norm = imu.g_norm;
  o.max_solver_time = y.number("max_solver_time");
  o.max_num_iterations = y.integer("max_num_iterations");
  o.keyframe_parallax = y.number("keyframe_parallax");
  o.sigma_o = y.number("sigma_o", o.sigma_o);
  o.num_keyframes = y.integer("num_keyframes", o.num_keyframes);
  o.num_recent = y.integer("num_recent_frames", o.num_recent);
  o.single_td = y.integer("single_td", 0) != 0;
  o.prior_landmarks = y.integer("prior_landmarks", o.prior_landmarks);
  if (o.prior_landmarks < 0) throw ConfigError(yaml_path + ": key 'prior_landmarks' must be >= 0 (0: none)");
  o.onset_td_searches = y.integer("onset_td_searches", o.onset_td_searches);
  if (o.onset_td_searches < 0) throw ConfigError(yaml_path + ": key 'onset_td_searches' must be >= 0 (0: no search)");
  o.marginalize_ended_tracks = y.integer("marginalize_ended_tracks", o.marginalize_ended_tracks ? 1 : 0) != 0;
  o.marginalize_landmark_copies =
      y.integer("marginalize_landmark_copies", o.marginalize_landmark_copies ? 1 : 0) != 0;
  o.landmark_copy_min_parallax = y.number("landmark_copy_min_parallax", o.landmark_copy_min_parallax);
  if (!(o.landmark_copy_min_parallax >= 0.0) || !std::isfinite(o.landmark_copy_min_parallax))
    throw ConfigError(yaml_path + ": key 'landmark_copy_min_parallax' must be a finite number >= 0 [deg]");
  o.landmark_copy_delay = y.number("landmark_copy_delay", o.landmark_copy_delay);
  if (!(o.landmark_copy_delay >= 0.0) || !std::isfinite(o.landmark_copy_delay))
    throw ConfigError(yaml_path + ": key 'landmark_copy_delay' must be a finite number >= 0 [s]");
  o.pause_recorded_views = y.integer("pause_recorded_views", o.pause_recorded_views ? 1 : 0) != 0;
  o.function_tolerance = y.number("function_tolerance", o.function_tolerance);
  o.initial_trust_region_radius = y.number("initial_trust_region_radius", o.initial_trust_region_radius);
  o.gauge_prior = y.integer("gauge_prior", o.gauge_prior ? 1 : 0) != 0;
  o.acc_bias_prior_sigma = y.number("acc_bias_prior_sigma", o.acc_bias_prior_sigma);
  o.td_anchor_sigma = y.number("td_anchor_sigma", o.td_anchor_sigma);
  if (!(o.td_anchor_sigma >= 0.0) || !std::isfinite(o.td_anchor_sigma))
    throw ConfigError(yaml_path + ": key 'td_anchor_sigma' must be a finite number >= 0 (0: no anchor)");
  if (o.num_keyframes < 2 || o.num_recent < 1)
    throw ConfigError(yaml_path + ": num_keyframes must be >= 2 and num_recent_frames >= 1");
  if (!(o.sigma_o > 0)) throw ConfigError(yaml_path + ": key 'sigma_o' must be positive");
  if (o.max_num_iterations < 1) throw ConfigError(yaml_path + ": key 'max_num_iterations' must be >= 1");
  return o;
}

void EstimatorOptions::save(const std::string& yaml_path) const {
  cv::FileStorage fs(yaml_path, cv::FileStorage::WRITE);
  if (!fs.isOpened()) throw std::runtime_error(yaml_path + ": cannot be written");
  cv::Mat R, t;
  cv::eigen2cv(Eigen::Matrix3d(R_b_c), R);
  cv::eigen2cv(Eigen::Vector3d(p_b_c), t);
  auto flag = [](bool b) { return b ? 1 : 0; };
  fs.writeComment("td_vio estimator options of this run");
  // The keys load() reads.
  fs << "estimate_td" << flag(estimate_td) << "td" << td << "rolling_shutter" << flag(rolling_shutter)
     << "rolling_shutter_tr" << rolling_shutter_tr << "image_height" << image_height << "estimate_extrinsic"
     << estimate_extrinsic << "extrinsicRotation" << R << "extrinsicTranslation" << t << "acc_n" << noise.acc_n
     << "gyr_n" << noise.gyr_n << "acc_w" << noise.acc_w << "gyr_w" << noise.gyr_w << "g_norm" << g_norm
     << "max_solver_time" << max_solver_time << "max_num_iterations" << max_num_iterations << "keyframe_parallax"
     << keyframe_parallax << "sigma_o" << sigma_o << "num_keyframes" << num_keyframes << "num_recent_frames"
     << num_recent << "single_td" << flag(single_td) << "prior_landmarks" << prior_landmarks << "onset_td_searches"
     << onset_td_searches << "marginalize_ended_tracks" << flag(marginalize_ended_tracks)
     << "marginalize_landmark_copies" << flag(marginalize_landmark_copies) << "landmark_copy_min_parallax"
     << landmark_copy_min_parallax << "landmark_copy_delay" << landmark_copy_delay << "pause_recorded_views"
     << flag(pause_recorded_views) << "function_tolerance" << function_tolerance << "initial_trust_region_radius"
     << initial_trust_region_radius << "gauge_prior" << flag(gauge_prior) << "acc_bias_prior_sigma"
     << acc_bias_prior_sigma << "td_anchor_sigma" << td_anchor_sigma;
  // Fields without a YAML key, for the record.
  fs << "min_tracked_for_keyframe" << min_tracked_for_keyframe << "focal" << focal << "num_threads" << num_threads
     << "min_solve_landmarks" << min_solve_landmarks << "max_imu_only_time" << max_imu_only_time
     << "max_imu_only_speed" << max_imu_only_speed << "max_still_motion_px" << max_still_motion_px
     << "max_pause_motion_px" << max_pause_motion_px << "max_pause_velocity" << max_pause_velocity << "still_baseline"
     << still_baseline << "min_still_features" << min_still_features << "pause_velocity_sigmas"
     << pause_velocity_sigmas << "zero_velocity_sigma" << zero_velocity_sigma << "onset_td_search_range"
     << onset_td_search_range << "onset_td_search_step" << onset_td_search_step << "onset_td_decisive_cost"
     << onset_td_decisive_cost << "max_acc_bias" << max_acc_bias << "max_gyr_bias" << max_gyr_bias
     << "max_position_jump" << max_position_jump << "max_rotation_jump_deg" << max_rotation_jump_deg << "max_abs_td"
     << max_abs_td << "diverged_min_landmarks" << diverged_min_landmarks << "lost_min_tracked" << lost_min_tracked
     << "lost_max_fitting" << lost_max_fitting << "min_landmark_depth" << min_landmark_depth << "max_landmark_depth"
     << max_landmark_depth << "min_triangulation_angle_deg" << min_triangulation_angle_deg << "outlier_min_depth"
     << outlier_min_depth << "outlier_reprojection_px" << outlier_reprojection_px << "reprojection_sigma_px"
     << reprojection_sigma_px;
}

}  // namespace td_vio
