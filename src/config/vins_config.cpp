#include "td_vio/config/vins_config.h"

#include <opencv2/core.hpp>

#include <cmath>

namespace td_vio {

namespace {

class YamlReader {
 public:
  explicit YamlReader(const std::string& path) : path_(path) {
    try {
      fs_.open(path, cv::FileStorage::READ);
    } catch (const cv::Exception& e) {
      throw ConfigError(path_ + ": cannot be parsed as OpenCV YAML: " + e.what());
    }
    if (!fs_.isOpened()) throw ConfigError(path_ + ": cannot open the configuration file");
  }

  double number(const std::string& key) const {
    const cv::FileNode node = fs_[key];
    if (node.empty() || node.isNone()) throw ConfigError(path_ + ": missing required key '" + key + "'");
    return toNumber(node, key);
  }

  double number(const std::string& key, double fallback) const {
    const cv::FileNode node = fs_[key];
    if (node.empty() || node.isNone()) return fallback;
    return toNumber(node, key);
  }

 private:
  double toNumber(const cv::FileNode& node, const std::string& key) const {
    if (!node.isReal() && !node.isInt())
      throw ConfigError(path_ + ": key '" + key + "' must be a number");
    const double v = static_cast<double>(node);
    if (!std::isfinite(v)) throw ConfigError(path_ + ": key '" + key + "' is not finite");
    return v;
  }

  std::string path_;
  cv::FileStorage fs_;
};

}  // namespace

ImuConfig loadImuConfig(const std::string& yaml_path) {
  const YamlReader yaml(yaml_path);
  ImuConfig c;
  c.noise.acc_n = yaml.number("acc_n");
  c.noise.gyr_n = yaml.number("gyr_n");
  c.noise.acc_w = yaml.number("acc_w");
  c.noise.gyr_w = yaml.number("gyr_w");
  c.g_norm = yaml.number("g_norm");
  c.td = yaml.number("td", 0.0);
  c.estimate_td = yaml.number("estimate_td", 0.0) != 0.0;
  c.rolling_shutter = yaml.number("rolling_shutter", 0.0) != 0.0;
  c.rolling_shutter_tr = yaml.number("rolling_shutter_tr", 0.0);
  for (const double n : {c.noise.acc_n, c.noise.gyr_n, c.noise.acc_w, c.noise.gyr_w})
    if (n < 0.0) throw ConfigError(yaml_path + ": IMU noise parameters must not be negative");
  if (c.g_norm <= 0.0) throw ConfigError(yaml_path + ": key 'g_norm' must be positive");
  return c;
}

}  // namespace td_vio
