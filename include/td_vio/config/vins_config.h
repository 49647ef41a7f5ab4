#pragma once
// Reading VINS-Mono's YAML (OpenCV FileStorage, %YAML:1.0) unchanged. Every
// missing or mistyped key is reported with the file and key name.

#include "td_vio/imu/imu_types.h"

#include <stdexcept>
#include <string>

namespace td_vio {

class ConfigError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

struct ImuConfig {
  ImuNoise noise;
  double g_norm = 9.81007;
  double td = 0.0;          // initial offset: image clock + td = IMU clock [s]
  bool estimate_td = false;
  bool rolling_shutter = false;
  double rolling_shutter_tr = 0.0;  // readout time of one frame [s]
};

// Loads the IMU keys (acc_n, gyr_n, acc_w, gyr_w, g_norm required; td,
// estimate_td, rolling_shutter, rolling_shutter_tr optional).
ImuConfig loadImuConfig(const std::string& yaml_path);

}  // namespace td_vio
