<library path="lib/libtd_vio_initialization_nodelets">
  <class name="td_vio/InitializerNodelet" type="td_vio::InitializerNodelet" base_class_type="nodelet::Nodelet">
    <description>Visual-inertial initialiser (SfM, time-offset search, uncertainty-aware alignment) on td_vio/FeatureFrame and sensor_msgs/Imu; publishes td_vio/InitialStateMsg (zero-copy, latched); ~reset starts again.</description>
  </class>
</library>
