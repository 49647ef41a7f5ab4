// VINS-Mono's YAML is read unchanged; bad files name the file and the key.
#include "td_vio/config/vins_config.h"

#include <gtest/gtest.h>

#include <cstdio>
#include <fstream>

using namespace td_vio;

namespace {
std::string writeTemp(const std::string& name, const std::string& text) {
  const std::string path = ::testing::TempDir() + name;
  std::ofstream(path) << text;
  return path;
}
}  // namespace

TEST(VinsConfig, ReadsTheEurocConfigUnchanged) {
  const ImuConfig c = loadImuConfig(TD_VIO_SOURCE_DIR "/config/euroc/euroc_config.yaml");
  EXPECT_DOUBLE_EQ(c.noise.acc_n, 0.08);
  EXPECT_DOUBLE_EQ(c.noise.gyr_n, 0.004);
  EXPECT_DOUBLE_EQ(c.noise.acc_w, 0.00004);
  EXPECT_DOUBLE_EQ(c.noise.gyr_w, 2.0e-6);
  EXPECT_DOUBLE_EQ(c.g_norm, 9.81007);
  EXPECT_FALSE(c.estimate_td);
  EXPECT_DOUBLE_EQ(c.td, 0.0);
}

TEST(VinsConfig, MissingKeyIsNamed) {
  const std::string path = writeTemp("no_gyr_w.yaml", "%YAML:1.0\nacc_n: 0.08\ngyr_n: 0.004\nacc_w: 0.001\ng_norm: 9.81\n");
  try {
    loadImuConfig(path);
    FAIL() << "expected ConfigError";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("gyr_w"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find(path), std::string::npos) << e.what();
  }
}

TEST(VinsConfig, WrongTypeAndMissingFileAreReported) {
  const std::string path = writeTemp("bad_type.yaml",
      "%YAML:1.0\nacc_n: \"loud\"\ngyr_n: 0.004\nacc_w: 0.001\ngyr_w: 1e-5\ng_norm: 9.81\n");
  try {
    loadImuConfig(path);
    FAIL() << "expected ConfigError";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("'acc_n' must be a number"), std::string::npos) << e.what();
  }
  EXPECT_THROW(loadImuConfig("/nonexistent/td_vio.yaml"), ConfigError);
  const std::string garbage = writeTemp("garbage.yaml", "%YAML:1.0\nacc_n: [unclosed\n");
  EXPECT_THROW(loadImuConfig(garbage), ConfigError);
}
