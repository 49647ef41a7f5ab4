// td_vio's EstimatorOptions from a VINS-Mono YAML: every key checked, errors
// naming the file and the key.
#include "td_vio/estimator/estimator.h"

#include "td_vio/config/vins_config.h"
#include "td_vio/config/yaml_reader.h"

#include <Eigen/SVD>

#include <cmath>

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

}  // namespace td_vio
