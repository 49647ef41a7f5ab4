<?xml version="1.0"?>
<package format="3">
  <name>td_vio</name>
  <version>0.1.0</version>
  <description>
    Monocular visual-inertial odometry with a per-frame camera-IMU time offset that also absorbs
    rolling-shutter readout; a drop-in replacement for VINS-Mono (same YAML, topics and files).
  </description>
  <maintainer email="td_vio@example.com">td_vio developers</maintainer>
  <license>GPLv3</license>

  <buildtool_depend>catkin</buildtool_depend>
  <build_depend>message_generation</build_depend>
  <exec_depend>message_runtime</exec_depend>

  <depend>eigen</depend>
  <depend>libceres-dev</depend>
  <depend>libopencv-dev</depend>
  <depend>roscpp</depend>
  <depend>rosbag</depend>
  <depend>sensor_msgs</depend>
  <depend>std_msgs</depend>
  <depend>nodelet</depend>
  <depend>pluginlib</depend>
  <depend>cv_bridge</depend>
  <depend>geometry_msgs</depend>
  <depend>nav_msgs</depend>
  <depend>visualization_msgs</depend>
  <depend>tf2_ros</depend>
  <depend>dynamic_reconfigure</depend>
  <exec_depend>rviz</exec_depend>

  <!-- Simulator and evaluation scripts (Python) -->
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-opencv</exec_depend>

  <test_depend>gtest</test_depend>
  <test_depend>python3-pytest</test_depend>
  <test_depend>rostest</test_depend>

  <export>
    <nodelet plugin="${prefix}/nodelet_plugins.xml"/>
    <nodelet plugin="${prefix}/nodelet_plugins_initialization.xml"/>
    <nodelet plugin="${prefix}/nodelet_plugins_estimator.xml"/>
  </export>
</package>
