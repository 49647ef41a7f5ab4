// Test nodelets: report the address of every td_vio/FeatureFrame (or
// td_vio/InitialStateMsg) they receive on ~input, as "stamp_ns address size"
// on ~address. Two probes in the publisher's manager seeing the same address
// prove the message was not copied.
#include "td_vio/FeatureFrame.h"
#include "td_vio/InitialStateMsg.h"

#include <nodelet/nodelet.h>
#include <pluginlib/class_list_macros.hpp>
#include <ros/ros.h>
#include <std_msgs/String.h>

#include <cstdint>
#include <sstream>

namespace td_vio {
namespace test {

inline size_t probeSize(const FeatureFrame& m) { return m.ids.size(); }
inline size_t probeSize(const InitialStateMsg& m) { return m.stamps.size(); }

template <class Message>
class MessageProbe : public nodelet::Nodelet {
 private:
  void onInit() override {
    ros::NodeHandle& pnh = getPrivateNodeHandle();
    pub_ = pnh.advertise<std_msgs::String>("address", 1000, true);
    sub_ = pnh.subscribe<Message>("input", 1000, [this](const typename Message::ConstPtr& msg) {
      std::ostringstream s;
      s << msg->header.stamp.toNSec() << " " << reinterpret_cast<std::uintptr_t>(msg.get()) << " "
        << probeSize(*msg);
      std_msgs::String out;
      out.data = s.str();
      pub_.publish(out);
    });
  }
  ros::Publisher pub_;
  ros::Subscriber sub_;
};

class FeatureFrameProbe : public MessageProbe<FeatureFrame> {};
class InitialStateProbe : public MessageProbe<InitialStateMsg> {};

}  // namespace test
}  // namespace td_vio

PLUGINLIB_EXPORT_CLASS(td_vio::test::FeatureFrameProbe, nodelet::Nodelet)
PLUGINLIB_EXPORT_CLASS(td_vio::test::InitialStateProbe, nodelet::Nodelet)
