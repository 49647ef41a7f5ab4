// Test nodelet: reports the address of every td_vio/FeatureFrame it receives
// on ~input, as "stamp_ns address feature_count" on ~address. Two probes in the
// tracker's manager seeing the same address prove the message was not copied.
#include "td_vio/FeatureFrame.h"

#include <nodelet/nodelet.h>
#include <pluginlib/class_list_macros.hpp>
#include <ros/ros.h>
#include <std_msgs/String.h>

#include <cstdint>
#include <sstream>

namespace td_vio {
namespace test {

class FeatureFrameProbe : public nodelet::Nodelet {
 private:
  void onInit() override {
    ros::NodeHandle& pnh = getPrivateNodeHandle();
    pub_ = pnh.advertise<std_msgs::String>("address", 1000);
    sub_ = pnh.subscribe<FeatureFrame>("input", 1000, [this](const FeatureFrame::ConstPtr& msg) {
      std::ostringstream s;
      s << msg->header.stamp.toNSec() << " " << reinterpret_cast<std::uintptr_t>(msg.get()) << " "
        << msg->ids.size();
      std_msgs::String out;
      out.data = s.str();
      pub_.publish(out);
    });
  }
  ros::Publisher pub_;
  ros::Subscriber sub_;
};

}  // namespace test
}  // namespace td_vio

PLUGINLIB_EXPORT_CLASS(td_vio::test::FeatureFrameProbe, nodelet::Nodelet)
