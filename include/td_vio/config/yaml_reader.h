#pragma once
// Typed access to an OpenCV FileStorage YAML (VINS-Mono's format) whose errors
// name the file and the key.

#include "td_vio/config/vins_config.h"

#include <opencv2/core.hpp>

#include <string>

namespace td_vio {

class YamlReader {
 public:
  explicit YamlReader(const std::string& path);

  const std::string& path() const { return path_; }
  bool has(const std::string& key) const;
  // Keys may be nested with a dot: "projection_parameters.fx".
  double number(const std::string& key) const;
  double number(const std::string& key, double fallback) const;
  int integer(const std::string& key) const;
  int integer(const std::string& key, int fallback) const;
  std::string text(const std::string& key) const;
  std::string text(const std::string& key, const std::string& fallback) const;
  // An !!opencv-matrix of the given size.
  cv::Mat matrix(const std::string& key, int rows, int cols) const;

 private:
  cv::FileNode node(const std::string& key) const;
  double toNumber(const cv::FileNode& node, const std::string& key) const;
  [[noreturn]] void fail(const std::string& key, const std::string& what) const;

  std::string path_;
  cv::FileStorage fs_;
};

}  // namespace td_vio
