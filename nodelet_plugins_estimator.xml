<library path="lib/libtd_vio_estimator_nodelets">
  <class name="td_vio/EstimatorNodelet" type="td_vio::EstimatorNodelet" base_class_type="nodelet::Nodelet">
    <description>Sliding-window estimator with a per-frame camera-IMU time offset on td_vio/FeatureFrame (zero-copy) and sensor_msgs/Imu; publishes VINS-Mono's /vins_estimator topics and TF at the corrected image time.</description>
  </class>
</library>
