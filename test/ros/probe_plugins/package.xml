<?xml version="1.0"?>
<!-- Test only: declares td_vio's probe nodelets (library td_vio_test_nodelets,
     built by td_vio's tests) to pluginlib, so that td_vio itself exports no test
     plugin. Found only where a rostest puts this directory on ROS_PACKAGE_PATH;
     catkin and colcon do not look inside td_vio for packages. -->
<package format="2">
  <name>td_vio_test_probes</name>
  <version>0.1.0</version>
  <description>Probe nodelets for td_vio's rostests.</description>
  <maintainer email="td_vio@example.com">td_vio developers</maintainer>
  <license>GPLv3</license>
  <buildtool_depend>catkin</buildtool_depend>
  <exec_depend>nodelet</exec_depend>
  <export>
    <nodelet plugin="${prefix}/nodelet_plugins.xml"/>
  </export>
</package>
