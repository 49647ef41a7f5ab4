<!-- td_vio on EuRoC-format data, as VINS-Mono's euroc.launch:
       roslaunch td_vio euroc.launch config_path:=<absolute VINS-Mono yaml>
       rosbag play MH_01_easy.bag
     One nodelet manager runs the tracker, the initialiser and the estimator;
     features and the initial state pass between them without copies. -->
<launch>
  <arg name="config_path" default="$(find td_vio)/config/euroc/euroc_config.yaml"/>
  <!-- Accepted for VINS-Mono compatibility (its support files); td_vio needs none. -->
  <arg name="vins_path" default="$(find td_vio)/config/../"/>
  <!-- Overrides the YAML's output_path when set. -->
  <arg name="output_path" default=""/>
  <arg name="manager" default="td_vio_manager"/>
  <arg name="use_nodelets" default="true"/>

  <group if="$(arg use_nodelets)">
    <!-- required: a nodelet that cannot start (bad YAML) stops the launch. -->
    <node pkg="nodelet" type="nodelet" name="$(arg manager)" args="manager" output="screen" required="true">
      <param name="num_worker_threads" value="4"/>
    </node>
    <node pkg="nodelet" type="nodelet" name="feature_tracker"
          args="load td_vio/FeatureTrackerNodelet $(arg manager)" output="screen">
      <param name="config_file" value="$(arg config_path)"/>
    </node>
    <node pkg="nodelet" type="nodelet" name="td_vio_initializer"
          args="load td_vio/InitializerNodelet $(arg manager)" output="screen">
      <param name="config_file" value="$(arg config_path)"/>
    </node>
    <node pkg="nodelet" type="nodelet" name="vins_estimator"
          args="load td_vio/EstimatorNodelet $(arg manager)" output="screen">
      <param name="config_file" value="$(arg config_path)"/>
      <param name="output_path" value="$(arg output_path)" if="$(eval arg('output_path') != '')"/>
    </node>
  </group>

  <!-- The same graph as three processes (messages are then serialised);
       each required, as the manager is: one that cannot start stops the launch. -->
  <group unless="$(arg use_nodelets)">
    <node pkg="td_vio" type="feature_tracker_node" name="feature_tracker" output="screen" required="true">
      <param name="config_file" value="$(arg config_path)"/>
    </node>
    <node pkg="td_vio" type="initializer_node" name="td_vio_initializer" output="screen" required="true">
      <param name="config_file" value="$(arg config_path)"/>
    </node>
    <node pkg="td_vio" type="estimator_node" name="vins_estimator" output="screen" required="true">
      <param name="config_file" value="$(arg config_path)"/>
      <param name="output_path" value="$(arg output_path)" if="$(eval arg('output_path') != '')"/>
    </node>
  </group>
</launch>
