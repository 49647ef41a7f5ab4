#include "td_vio/config/vins_config.h"

#include "td_vio/config/yaml_reader.h"

namespace td_vio {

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
