<library path="lib/libtd_vio_nodelets">
  <class name="td_vio/FeatureTrackerNodelet" type="td_vio::FeatureTrackerNodelet" base_class_type="nodelet::Nodelet">
    <description>Shi-Tomasi + KLT feature tracker on sensor_msgs/Image; publishes td_vio/FeatureFrame (zero-copy) and VINS-Mono's PointCloud.</description>
  </class>
</library>
