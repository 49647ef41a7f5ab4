// InitialState <-> InitialStateMsg: what the initialiser nodelet hands the
// estimator nodelet arrives unchanged, and a message with a bad sigma is
// refused with the field's name.
#include "td_vio/ros/initial_state_conversions.h"

#include <gtest/gtest.h>

#include <limits>
#include <stdexcept>

using namespace td_vio;

namespace {

InitialState sampleState() {
  InitialState s;
  s.td = 0.012;
  s.td_sigma = 0.05;
  s.stamps = {1.0, 1.1};
  s.states.resize(2);
  s.states[1].p_w_b = Eigen::Vector3d(0.1, 0.2, 0.3);
  s.states[1].bg = Eigen::Vector3d(0.01, -0.02, 0.03);
  s.at_rest = true;
  s.bg_sigma = 0.004;
  return s;
}

}  // namespace

TEST(InitialStateConversions, RoundTripKeepsTheRestFlagAndTheGyroBiasSigma) {
  std_msgs::Header h;
  const InitialState back = ros_adapter::fromInitialStateMsg(*ros_adapter::toInitialStateMsg(sampleState(), h));
  EXPECT_TRUE(back.at_rest);
  EXPECT_DOUBLE_EQ(back.bg_sigma, 0.004);
  EXPECT_DOUBLE_EQ(back.td, 0.012);
  ASSERT_EQ(back.states.size(), 2u);
  EXPECT_EQ(back.states[1].p_w_b, Eigen::Vector3d(0.1, 0.2, 0.3));
  EXPECT_EQ(back.states[1].bg, Eigen::Vector3d(0.01, -0.02, 0.03));
}

TEST(InitialStateConversions, NegativeOrNonFiniteGyroBiasSigmaIsRefused) {
  std_msgs::Header h;
  for (const double bad : {-1e-3, std::numeric_limits<double>::quiet_NaN(), std::numeric_limits<double>::infinity()}) {
    InitialStateMsg::Ptr m = ros_adapter::toInitialStateMsg(sampleState(), h);
    m->bg_sigma = bad;
    try {
      ros_adapter::fromInitialStateMsg(*m);
      ADD_FAILURE() << "accepted bg_sigma " << bad;
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find("bg_sigma"), std::string::npos) << e.what();
    }
  }
}
