#include "td_vio/config/yaml_reader.h"

#include <cmath>
#include <sstream>

namespace td_vio {

YamlReader::YamlReader(const std::string& path) : path_(path) {
  try {
    fs_.open(path, cv::FileStorage::READ);
  } catch (const cv::Exception& e) {
    throw ConfigError(path_ + ": cannot be parsed as OpenCV YAML: " + e.what());
  }
  if (!fs_.isOpened()) throw ConfigError(path_ + ": cannot open the configuration file");
}

cv::FileNode YamlReader::node(const std::string& key) const {
  std::stringstream ss(key);
  std::string part;
  cv::FileNode n = fs_.root();
  while (std::getline(ss, part, '.')) {
    if (!n.isMap()) return cv::FileNode();
    n = n[part];
    if (n.empty() || n.isNone()) return cv::FileNode();
  }
  return n;
}

void YamlReader::fail(const std::string& key, const std::string& what) const {
  throw ConfigError(path_ + ": key '" + key + "' " + what);
}

bool YamlReader::has(const std::string& key) const {
  const cv::FileNode n = node(key);
  return !(n.empty() || n.isNone());
}

double YamlReader::toNumber(const cv::FileNode& n, const std::string& key) const {
  if (!n.isReal() && !n.isInt()) fail(key, "must be a number");
  const double v = static_cast<double>(n);
  if (!std::isfinite(v)) fail(key, "is not finite");
  return v;
}

double YamlReader::number(const std::string& key) const {
  if (!has(key)) throw ConfigError(path_ + ": missing required key '" + key + "'");
  return toNumber(node(key), key);
}

double YamlReader::number(const std::string& key, double fallback) const {
  return has(key) ? toNumber(node(key), key) : fallback;
}

int YamlReader::integer(const std::string& key) const {
  const double v = number(key);
  if (v != std::floor(v)) fail(key, "must be an integer");
  return static_cast<int>(v);
}

int YamlReader::integer(const std::string& key, int fallback) const {
  return has(key) ? integer(key) : fallback;
}

std::string YamlReader::text(const std::string& key) const {
  if (!has(key)) throw ConfigError(path_ + ": missing required key '" + key + "'");
  const cv::FileNode n = node(key);
  if (!n.isString()) fail(key, "must be a string");
  return static_cast<std::string>(n);
}

std::string YamlReader::text(const std::string& key, const std::string& fallback) const {
  return has(key) ? text(key) : fallback;
}

cv::Mat YamlReader::matrix(const std::string& key, int rows, int cols) const {
  if (!has(key)) throw ConfigError(path_ + ": missing required key '" + key + "'");
  cv::Mat m;
  try {
    node(key) >> m;
  } catch (const cv::Exception&) {
    fail(key, "must be an !!opencv-matrix");
  }
  if (m.rows != rows || m.cols != cols)
    fail(key, "must be a " + std::to_string(rows) + "x" + std::to_string(cols) + " matrix");
  m.convertTo(m, CV_64F);
  for (int r = 0; r < rows; ++r)
    for (int c = 0; c < cols; ++c)
      if (!std::isfinite(m.at<double>(r, c))) fail(key, "holds a non-finite value");
  return m;
}

}  // namespace td_vio
