# td_vio initialiser: vision-only SfM, time-offset search, uncertainty-aware
# visual-inertial alignment (core, ROS-free), its nodelet, tools and tests.
add_library(td_vio_initialization
  src/initialization/sfm.cpp
  src/initialization/sfm_bundle_adjustment.cpp
  src/initialization/time_offset_search.cpp
  src/initialization/extrinsic_rotation_calibration.cpp
  src/initialization/visual_inertial_alignment.cpp
  src/initialization/visual_inertial_refinement.cpp
  src/initialization/static_start.cpp
  src/initialization/initializer.cpp
  src/initialization/initializer_steps.cpp
  src/initialization/evaluation.cpp
)
# The refinement uses the estimator's preintegration factor and parameter blocks.
target_link_libraries(td_vio_initialization PUBLIC td_vio_core td_vio_estimator)

add_executable(td_vio_initialization_table src/tools/initialization_success_table.cpp)
target_link_libraries(td_vio_initialization_table td_vio_initialization)

# ROS adapters of the initialiser (message conversions, feature bags) and its nodelet.
add_library(td_vio_initialization_ros src/ros/initial_state_conversions.cpp)
target_link_libraries(td_vio_initialization_ros PUBLIC td_vio_ros td_vio_initialization)
add_dependencies(td_vio_initialization_ros ${PROJECT_NAME}_generate_messages_cpp)

add_library(td_vio_initialization_nodelets src/ros/initializer_nodelet.cpp)
target_link_libraries(td_vio_initialization_nodelets td_vio_initialization_ros td_vio_pipeline)
add_dependencies(td_vio_initialization_nodelets ${PROJECT_NAME}_generate_messages_cpp)

add_executable(td_vio_bench_initializer src/benchmark/initializer_benchmark.cpp)
target_link_libraries(td_vio_bench_initializer td_vio_initialization_ros)
target_compile_definitions(td_vio_bench_initializer PRIVATE
  TD_VIO_DEFAULT_BAG="${CMAKE_CURRENT_SOURCE_DIR}/../shared/data/euroc_imu_april/april_c+60.bag"
  TD_VIO_DEFAULT_CONFIG="${CMAKE_CURRENT_SOURCE_DIR}/config/euroc/euroc_config.yaml")

install(TARGETS td_vio_initialization td_vio_initialization_ros td_vio_initialization_nodelets
  ARCHIVE DESTINATION ${CATKIN_PACKAGE_LIB_DESTINATION}
  LIBRARY DESTINATION ${CATKIN_PACKAGE_LIB_DESTINATION})
install(TARGETS td_vio_initialization_table td_vio_bench_initializer
  RUNTIME DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION})
install(FILES nodelet_plugins_initialization.xml DESTINATION ${CATKIN_PACKAGE_SHARE_DESTINATION})

if(CATKIN_ENABLE_TESTING)
  # Renders of the initialiser's own scenarios (test/initialization/<name>.yaml).
  macro(td_vio_init_sim_dataset scenario)
    add_custom_command(OUTPUT ${TD_VIO_SIM_DATA}/${scenario}/td.csv
      COMMAND ${PYTHON_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/scripts/td_vio_simulate
              --scenario ${CMAKE_CURRENT_SOURCE_DIR}/test/initialization/${scenario}.yaml --seed 0
              --out ${TD_VIO_SIM_DATA}/${scenario} --no-bag ${ARGN}
      DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test/initialization/${scenario}.yaml ${TD_VIO_SIM_SOURCES}
      COMMENT "td_vio: simulating ${scenario}")
    add_custom_target(td_vio_sim_${scenario} DEPENDS ${TD_VIO_SIM_DATA}/${scenario}/td.csv)
  endmacro()
  td_vio_init_sim_dataset(init_v1_02_s10)
  td_vio_init_sim_dataset(init_v1_01_takeoff)
  td_vio_init_sim_dataset(init_v1_03_s34_tdm120 --seed 79)

  macro(td_vio_init_gtest name)
    td_vio_gtest(${name} ${ARGN})
    target_link_libraries(${name} td_vio_initialization)
    target_compile_definitions(${name} PRIVATE TD_VIO_SIM_DATA="${TD_VIO_SIM_DATA}")
    add_dependencies(${name} td_vio_sim_init_v1_02_s10 td_vio_sim_init_v1_01_takeoff)
  endmacro()
  td_vio_init_gtest(test_init_sfm test/initialization/test_sfm.cpp)
  td_vio_init_gtest(test_init_alignment test/initialization/test_visual_inertial_alignment.cpp)
  td_vio_init_gtest(test_init_time_offset test/initialization/test_time_offset_search.cpp)
  td_vio_init_gtest(test_init_extrinsic_rotation test/initialization/test_extrinsic_rotation_calibration.cpp)
  td_vio_init_gtest(test_init_refinement test/initialization/test_visual_inertial_refinement.cpp)
  td_vio_init_gtest(test_init_static_start test/initialization/test_static_start.cpp)
  td_vio_init_gtest(test_init_initializer test/initialization/test_initializer.cpp)
  td_vio_sim_dataset(ci_v1_03_rs30_td60)
  add_dependencies(test_init_initializer td_vio_sim_ci_v1_03_rs30_td60 td_vio_sim_init_v1_03_s34_tdm120)
  td_vio_init_gtest(test_init_april test/initialization/test_initializer_april.cpp)
  target_link_libraries(test_init_april td_vio_initialization_ros)
  td_vio_gtest(test_initial_state_conversions test/ros/test_initial_state_conversions.cpp)
  target_link_libraries(test_initial_state_conversions td_vio_initialization_ros)

  # rostest: the initialiser nodelet in a manager, fed a real feature bag.
  find_package(rostest REQUIRED)
  add_rostest_gtest(test_initializer_nodelet test/ros/initializer_nodelet.test test/ros/test_initializer_nodelet.cpp)
  target_link_libraries(test_initializer_nodelet td_vio_initialization_ros)
  target_compile_definitions(test_initializer_nodelet PRIVATE TD_VIO_SOURCE_DIR="${TD_VIO_SOURCE_DIR}")
  add_dependencies(test_initializer_nodelet td_vio_initialization_nodelets)
endif()
