// A td_vio nodelet as a plain node, for users who prefer separate processes:
// the same class, loaded in-process under the node's name with its
// remappings and private parameters. TD_VIO_NODELET names the class,
// TD_VIO_NODE_NAME the default node name.

#include <nodelet/loader.h>
#include <ros/ros.h>

int main(int argc, char** argv) {
  ros::init(argc, argv, TD_VIO_NODE_NAME);
  nodelet::Loader loader;
  nodelet::M_string remappings(ros::names::getRemappings());
  nodelet::V_string args(argv + 1, argv + argc);
  if (!loader.load(ros::this_node::getName(), TD_VIO_NODELET, remappings, args)) {
    ROS_FATAL("could not load the nodelet %s", TD_VIO_NODELET);
    return 1;
  }
  ros::spin();
  return 0;
}
