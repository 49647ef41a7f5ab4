# The ROS product: output files, the estimator nodelet, plain nodes, launch
# files, rviz config and the tests of the whole graph.

# Output files (ROS-free), shared by td_vio_run and the estimator nodelet.
add_library(td_vio_output src/io/trajectory_writer.cpp)
target_link_libraries(td_vio_output PUBLIC td_vio_estimator)
target_link_libraries(td_vio_run td_vio_output)

# Estimator output -> VINS-Mono's messages, and the estimator nodelet.
add_library(td_vio_estimator_ros src/ros/estimator_messages.cpp)
target_link_libraries(td_vio_estimator_ros PUBLIC td_vio_ros td_vio_estimator)
add_dependencies(td_vio_estimator_ros ${PROJECT_NAME}_generate_messages_cpp)

add_library(td_vio_estimator_nodelets src/ros/estimator_nodelet.cpp)
target_link_libraries(td_vio_estimator_nodelets td_vio_estimator_ros td_vio_output td_vio_initialization_ros)
add_dependencies(td_vio_estimator_nodelets ${PROJECT_NAME}_generate_messages_cpp ${PROJECT_NAME}_gencfg)

# Plain nodes: each loads one nodelet in its own process.
macro(td_vio_node name nodelet_class)
  add_executable(${name} src/ros/nodelet_node.cpp)
  target_link_libraries(${name} ${catkin_LIBRARIES})
  target_include_directories(${name} PRIVATE ${catkin_INCLUDE_DIRS})
  target_compile_definitions(${name} PRIVATE TD_VIO_NODELET="${nodelet_class}" TD_VIO_NODE_NAME="${name}")
  install(TARGETS ${name} RUNTIME DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION})
endmacro()
td_vio_node(feature_tracker_node td_vio/FeatureTrackerNodelet)
td_vio_node(initializer_node td_vio/InitializerNodelet)
td_vio_node(estimator_node td_vio/EstimatorNodelet)

install(TARGETS td_vio_output td_vio_estimator_ros td_vio_estimator_nodelets
  ARCHIVE DESTINATION ${CATKIN_PACKAGE_LIB_DESTINATION}
  LIBRARY DESTINATION ${CATKIN_PACKAGE_LIB_DESTINATION})
install(FILES nodelet_plugins_estimator.xml DESTINATION ${CATKIN_PACKAGE_SHARE_DESTINATION})
install(DIRECTORY launch rviz cfg DESTINATION ${CATKIN_PACKAGE_SHARE_DESTINATION})
