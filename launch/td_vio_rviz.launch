<!-- rviz with td_vio's view (VINS-Mono's vins_rviz.launch):
       roslaunch td_vio td_vio_rviz.launch -->
<launch>
  <node pkg="rviz" type="rviz" name="td_vio_rviz" args="-d $(find td_vio)/rviz/td_vio.rviz" output="log"/>
</launch>
