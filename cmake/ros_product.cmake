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
target_link_libraries(td_vio_estimator_nodelets td_vio_estimator_ros td_vio_output td_vio_initialization_ros td_vio_pipeline)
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

# roslaunch with an exit code (1 when a required node died), on the PATH as roslaunch is.
catkin_install_python(PROGRAMS src/tools/td_vio_launch DESTINATION ${CATKIN_GLOBAL_BIN_DESTINATION})
install(TARGETS td_vio_output td_vio_estimator_ros td_vio_estimator_nodelets
  ARCHIVE DESTINATION ${CATKIN_PACKAGE_LIB_DESTINATION}
  LIBRARY DESTINATION ${CATKIN_PACKAGE_LIB_DESTINATION})
install(FILES nodelet_plugins_estimator.xml DESTINATION ${CATKIN_PACKAGE_SHARE_DESTINATION})
install(DIRECTORY launch rviz cfg DESTINATION ${CATKIN_PACKAGE_SHARE_DESTINATION})

if(CATKIN_ENABLE_TESTING)
  # A simulated 20 s bag (+60 ms offset) for rosbag play.
  set(TD_VIO_SIM_BAG ${TD_VIO_SIM_DATA}/ci_v1_01_gs_tdp060_bag)
  add_custom_command(OUTPUT ${TD_VIO_SIM_BAG}/sim.bag
    COMMAND ${PYTHON_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/scripts/td_vio_simulate
            --scenario ${CMAKE_CURRENT_SOURCE_DIR}/config/sim/ci_v1_01_gs_tdp060.yaml --seed 0
            --out ${TD_VIO_SIM_BAG} --quiet
    DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/config/sim/ci_v1_01_gs_tdp060.yaml ${TD_VIO_SIM_SOURCES}
    COMMENT "td_vio: simulating ci_v1_01_gs_tdp060 as a bag")
  add_custom_target(td_vio_sim_bag_ci_v1_01_gs_tdp060 DEPENDS ${TD_VIO_SIM_BAG}/sim.bag)
  set(TD_VIO_ROS_TEST_DEPS td_vio_sim_bag_ci_v1_01_gs_tdp060 td_vio_nodelets td_vio_initialization_nodelets
      td_vio_estimator_nodelets td_vio_test_nodelets)
  # Built by the tests target too, so that colcon test (ctest) finds them.
  add_dependencies(tests ${TD_VIO_ROS_TEST_DEPS})

  # A rostest of test/ros/<name>.test with its arguments written into a small
  # wrapper launch file in the build tree: rostest names its targets and
  # result files after the arguments, and with paths in them the names grow
  # beyond what the file system takes.
  function(td_vio_rostest name)
    cmake_parse_arguments(_t "" "" "ARGS;DEPENDENCIES" ${ARGN})
    set(_args "")
    foreach(kv ${_t_ARGS})
      string(REPLACE ":=" ";" _kv "${kv}")
      list(GET _kv 0 _key)
      list(GET _kv 1 _value)
      string(APPEND _args "    <arg name=\"${_key}\" value=\"${_value}\"/>\n")
    endforeach()
    set(_wrapper ${PROJECT_BINARY_DIR}/rostest/${name}.test)
    # The generated messages' Python path made explicit: colcon's test
    # environment (catkin's cached env) leaves PYTHONPATH empty.
    set(_py ${CATKIN_DEVEL_PREFIX}/${CATKIN_GLOBAL_PYTHON_DESTINATION})
    file(WRITE ${_wrapper}
      "<launch>\n  <env name=\"PYTHONPATH\" value=\"${_py}:$(optenv PYTHONPATH)\"/>\n"
      "  <include file=\"${CMAKE_CURRENT_SOURCE_DIR}/test/ros/${name}.test\">\n${_args}  </include>\n</launch>\n")
    add_rostest(${_wrapper} DEPENDENCIES ${_t_DEPENDENCIES})
  endfunction()

  # The rostest nodes, installed too: in an install space (colcon) roslaunch
  # looks for a node's executable in lib/td_vio, not in the sources.
  install(PROGRAMS test/ros/rostest_euroc_launch.py test/ros/rostest_reconfigure.py test/ros/rostest_rviz.py
                   test/ros/rostest_fault_recovery.py test/ros/rostest_input_faults.py test/ros/vio_launch_checks.py
                   test/ros/rostest_april_feature_bag.py
          DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION})

  # rostest: euroc.launch with rosbag play: odometry, TF at t_k + td_k, ATE, files.
  td_vio_rostest(euroc_launch
    ARGS data:=${TD_VIO_SIM_BAG} output_path:=${CMAKE_BINARY_DIR}/test_output/euroc_launch
    DEPENDENCIES ${TD_VIO_ROS_TEST_DEPS})
  # euroc.launch unchanged on the real April feature bag (PointCloud from another front end).
  td_vio_rostest(april_feature_bag
    ARGS shared_data:=${TD_VIO_SOURCE_DIR}/../shared/data output_path:=${CMAKE_BINARY_DIR}/test_output/april_feature_bag
    DEPENDENCIES ${TD_VIO_ROS_TEST_DEPS})
  # The same with use_nodelets:=false: three plain nodes.
  td_vio_rostest(euroc_launch_plain
    ARGS data:=${TD_VIO_SIM_BAG} output_path:=${CMAKE_BINARY_DIR}/test_output/euroc_launch_plain
    DEPENDENCIES ${TD_VIO_ROS_TEST_DEPS} feature_tracker_node initializer_node estimator_node)
endif()

if(CATKIN_ENABLE_TESTING)
  # rostest: one recorded stream through the initialiser and estimator
  # nodelets and through the offline composition: the same estimates.
  add_rostest_gtest(test_nodelets_match_runner test/ros/nodelets_match_runner.test
                    test/ros/test_nodelets_match_runner.cpp)
  target_link_libraries(test_nodelets_match_runner td_vio_pipeline td_vio_initialization_ros)
  target_compile_definitions(test_nodelets_match_runner PRIVATE TD_VIO_SOURCE_DIR="${TD_VIO_SOURCE_DIR}")
  add_dependencies(test_nodelets_match_runner td_vio_initialization_nodelets td_vio_estimator_nodelets)
endif()

if(CATKIN_ENABLE_TESTING)
  # rostest: dynamic_reconfigure shrinks and grows the window mid-run.
  td_vio_rostest(reconfigure
    ARGS data:=${TD_VIO_SIM_BAG} output_path:=${CMAKE_BINARY_DIR}/test_output/reconfigure
    DEPENDENCIES ${TD_VIO_ROS_TEST_DEPS})
endif()

if(CATKIN_ENABLE_TESTING)
  # rostest: rviz/td_vio.rviz under Xvfb; screenshots kept in test_output/rviz.
  td_vio_rostest(rviz
    ARGS data:=${TD_VIO_SIM_BAG} output_dir:=${CMAKE_BINARY_DIR}/test_output/rviz
    DEPENDENCIES ${TD_VIO_ROS_TEST_DEPS})
endif()

if(CATKIN_ENABLE_TESTING)
  # A rostest on a copy of the simulated bag that test/ros/<script> (with the
  # remaining arguments) makes with a fault in it, played through euroc.launch.
  macro(td_vio_fault_bag_rostest name bag script)
    set(_bag ${TD_VIO_SIM_DATA}/${bag})
    add_custom_command(OUTPUT ${_bag}
      COMMAND ${PYTHON_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/test/ros/${script} ${TD_VIO_SIM_BAG}/sim.bag ${_bag} ${ARGN}
      DEPENDS ${TD_VIO_SIM_BAG}/sim.bag ${CMAKE_CURRENT_SOURCE_DIR}/test/ros/${script}
      COMMENT "td_vio: ${bag}")
    add_custom_target(td_vio_${name}_bag DEPENDS ${_bag})
    # Ordered after the bag it copies: a file dependency alone lets make -j2
    # read the simulated bag while it is still being written.
    add_dependencies(td_vio_${name}_bag td_vio_sim_bag_ci_v1_01_gs_tdp060)
    add_dependencies(tests td_vio_${name}_bag)
    td_vio_rostest(${name}
      ARGS data:=${TD_VIO_SIM_BAG} fault_bag:=${_bag} output_path:=${CMAKE_BINARY_DIR}/test_output/${name}
      DEPENDENCIES ${TD_VIO_ROS_TEST_DEPS} td_vio_${name}_bag)
  endmacro()
  # A burst of wrong IMU data mid-flight; detected, re-initialised, accurate again.
  td_vio_fault_bag_rostest(fault_recovery ci_v1_01_gs_tdp060_imu_burst.bag make_fault_bag.py --start 10.0 --duration 0.5)
  # Bad input (late IMU, colour / 16-bit / wrong-size images, duplicate, NaN
  # and reordered IMU) and a loop back to the bag's start.
  td_vio_fault_bag_rostest(input_faults ci_v1_01_gs_tdp060_input_faults.bag make_input_fault_bag.py)
endif()
