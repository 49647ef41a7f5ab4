cmake_minimum_required(VERSION 3.10)
project(td_vio CXX)

# Release with -O2 unless the user asks otherwise.
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
set(CMAKE_CXX_FLAGS_RELEASE "-O2 -DNDEBUG")
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
add_compile_options(-Wall -Wextra)

set(TD_VIO_CATKIN_DEPS roscpp rosbag sensor_msgs std_msgs geometry_msgs nav_msgs visualization_msgs
  nodelet pluginlib cv_bridge tf2_ros dynamic_reconfigure)
find_package(catkin REQUIRED COMPONENTS ${TD_VIO_CATKIN_DEPS} message_generation)
find_package(Eigen3 REQUIRED)
find_package(Ceres REQUIRED)
find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs video calib3d)
# td_vio_eval and td_vio_sim (setup.py) on the devel and install space's PYTHONPATH;
# catkin wants this before generate_messages() and the dynamic_reconfigure options.
catkin_python_setup()

add_message_files(DIRECTORY msg)
generate_messages(DEPENDENCIES std_msgs)
# Runtime settings of the estimator (before catkin_package).
generate_dynamic_reconfigure_options(cfg/Estimator.cfg)

catkin_package(
  INCLUDE_DIRS include
  # Every installed library: the ROS-free core, initialiser, estimator,
  # pipeline and output files; their ROS adapters; the nodelets.
  LIBRARIES td_vio_core td_vio_initialization td_vio_estimator td_vio_pipeline td_vio_output
            td_vio_ros td_vio_initialization_ros td_vio_estimator_ros
            td_vio_nodelets td_vio_initialization_nodelets td_vio_estimator_nodelets
  CATKIN_DEPENDS ${TD_VIO_CATKIN_DEPS} message_runtime
)

# --- ROS-free core: IMU, config, io (estimator, initialiser and tracker join it)
add_library(td_vio_core
  src/imu/midpoint_integration.cpp
  src/imu/state_prediction.cpp
  src/imu/preintegration.cpp
  src/imu/imu_buffer.cpp
  src/imu/propagation_cache.cpp
  src/camera/camera_model.cpp
  src/frontend/feature_tracker.cpp
  src/frontend/feature_detection.cpp
  src/frontend/feature_motion.cpp
  src/config/yaml_reader.cpp
  src/config/vins_config.cpp
  src/io/euroc_csv.cpp
)
target_include_directories(td_vio_core PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  ${EIGEN3_INCLUDE_DIR})
target_link_libraries(td_vio_core PUBLIC Ceres::ceres ${OpenCV_LIBS})

# --- ROS adapters: the only code that includes ROS headers
add_library(td_vio_ros
  src/ros/imu_conversions.cpp
  src/ros/feature_conversions.cpp
  src/ros/feature_input.cpp
  src/ros/image_conversions.cpp
  src/ros/nodelet_config.cpp
)
target_include_directories(td_vio_ros PUBLIC ${catkin_INCLUDE_DIRS} ${CATKIN_DEVEL_PREFIX}/${CATKIN_GLOBAL_INCLUDE_DESTINATION})
target_link_libraries(td_vio_ros PUBLIC td_vio_core ${catkin_LIBRARIES})
add_dependencies(td_vio_ros ${PROJECT_NAME}_generate_messages_cpp ${catkin_EXPORTED_TARGETS})

# Nodelets: thin adapters over the core classes (plugins in nodelet_plugins.xml)
add_library(td_vio_nodelets src/ros/feature_tracker_nodelet.cpp)
target_link_libraries(td_vio_nodelets td_vio_ros)

# --- Tools
add_executable(td_vio_imu_replay src/tools/imu_replay.cpp)
target_link_libraries(td_vio_imu_replay td_vio_core)

add_executable(td_vio_bench_propagation_cache src/benchmark/propagation_cache_benchmark.cpp)
target_link_libraries(td_vio_bench_propagation_cache td_vio_core)
target_compile_definitions(td_vio_bench_propagation_cache PRIVATE
  TD_VIO_DEFAULT_IMU="${CMAKE_CURRENT_SOURCE_DIR}/test/data/euroc_v1_01/imu0.csv")

add_executable(td_vio_bench_tracker src/benchmark/tracker_benchmark.cpp)
target_link_libraries(td_vio_bench_tracker td_vio_core)

install(TARGETS td_vio_core td_vio_ros td_vio_nodelets
  ARCHIVE DESTINATION ${CATKIN_PACKAGE_LIB_DESTINATION}
  LIBRARY DESTINATION ${CATKIN_PACKAGE_LIB_DESTINATION}
  RUNTIME DESTINATION ${CATKIN_GLOBAL_BIN_DESTINATION})
install(TARGETS td_vio_imu_replay td_vio_bench_propagation_cache td_vio_bench_tracker
  RUNTIME DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION})
install(DIRECTORY include/td_vio/ DESTINATION ${CATKIN_PACKAGE_INCLUDE_DESTINATION})
install(DIRECTORY config DESTINATION ${CATKIN_PACKAGE_SHARE_DESTINATION})
install(FILES nodelet_plugins.xml DESTINATION ${CATKIN_PACKAGE_SHARE_DESTINATION})

# --- Tests (catkin_make run_tests / colcon test)
if(CATKIN_ENABLE_TESTING)
  # Real data shipped with the package and, when present, the shared EuRoC data beside the repository.
  set(TD_VIO_TEST_DATA ${CMAKE_CURRENT_SOURCE_DIR}/test/data)
  set(TD_VIO_SOURCE_DIR ${CMAKE_CURRENT_SOURCE_DIR})
  macro(td_vio_gtest name)
    catkin_add_gtest(${name} ${ARGN})
    target_link_libraries(${name} td_vio_core gtest_main)
    target_compile_definitions(${name} PRIVATE
      TD_VIO_TEST_DATA="${TD_VIO_TEST_DATA}" TD_VIO_SOURCE_DIR="${TD_VIO_SOURCE_DIR}")
  endmacro()
  td_vio_gtest(test_midpoint_integration test/imu/test_midpoint_integration.cpp)
  td_vio_gtest(test_state_prediction test/imu/test_state_prediction.cpp)
  td_vio_gtest(test_preintegration test/imu/test_preintegration.cpp)
  td_vio_gtest(test_imu_buffer test/imu/test_imu_buffer.cpp)
  td_vio_gtest(test_propagation_cache test/imu/test_propagation_cache.cpp)
  td_vio_gtest(test_vins_config test/config/test_vins_config.cpp)
  td_vio_gtest(test_estimator_options test/estimator/test_estimator_options.cpp)
  target_link_libraries(test_estimator_options td_vio_estimator)
  td_vio_gtest(test_camera_model test/camera/test_camera_model.cpp)

  # Simulated data the tests read, rendered at build time of the tests.
  set(TD_VIO_SIM_DATA ${CMAKE_BINARY_DIR}/td_vio_sim)
  file(GLOB TD_VIO_SIM_SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/scripts/td_vio_sim/*.py)
  macro(td_vio_sim_dataset scenario)
    add_custom_command(OUTPUT ${TD_VIO_SIM_DATA}/${scenario}/td.csv
      COMMAND ${PYTHON_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/scripts/td_vio_simulate
              --scenario ${CMAKE_CURRENT_SOURCE_DIR}/config/sim/${scenario}.yaml --seed 0
              --out ${TD_VIO_SIM_DATA}/${scenario} --no-bag ${ARGN}
      DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/config/sim/${scenario}.yaml ${TD_VIO_SIM_SOURCES}
      COMMENT "td_vio: simulating ${scenario}")
    add_custom_target(td_vio_sim_${scenario} DEPENDS ${TD_VIO_SIM_DATA}/${scenario}/td.csv)
  endmacro()
  td_vio_sim_dataset(ci_v1_01_gs_td0)

  td_vio_gtest(test_feature_tracker test/frontend/test_feature_tracker.cpp)
  target_compile_definitions(test_feature_tracker PRIVATE TD_VIO_SIM_DATA="${TD_VIO_SIM_DATA}")
  add_dependencies(test_feature_tracker td_vio_sim_ci_v1_01_gs_td0)
  td_vio_gtest(test_euroc_csv test/io/test_euroc_csv.cpp)
  td_vio_gtest(test_imu_conversions test/ros/test_imu_conversions.cpp)
  target_link_libraries(test_imu_conversions td_vio_ros)
  td_vio_gtest(test_ros_conversions test/ros/test_ros_conversions.cpp)
  target_link_libraries(test_ros_conversions td_vio_ros)

  # rostest: the tracker nodelet with probes in one manager.
  find_package(rostest REQUIRED)
  add_library(td_vio_test_nodelets EXCLUDE_FROM_ALL test/ros/feature_frame_probe_nodelet.cpp)
  target_link_libraries(td_vio_test_nodelets td_vio_ros)
  set_target_properties(td_vio_test_nodelets PROPERTIES LIBRARY_OUTPUT_DIRECTORY ${CATKIN_DEVEL_PREFIX}/lib)
  add_rostest_gtest(test_tracker_nodelet test/ros/tracker_nodelet.test test/ros/test_tracker_nodelet.cpp)
  target_link_libraries(test_tracker_nodelet td_vio_ros)
  target_compile_definitions(test_tracker_nodelet PRIVATE TD_VIO_SOURCE_DIR="${TD_VIO_SOURCE_DIR}")
  add_dependencies(test_tracker_nodelet td_vio_test_nodelets td_vio_nodelets)
endif()

# Modules kept in their own CMake files (one owner each). Each defines its
# library (ROS-free core part and nodelets), tools and tests; the test helpers
# above (td_vio_gtest, td_vio_sim_dataset, TD_VIO_SIM_DATA) are available to them.
include(${CMAKE_CURRENT_SOURCE_DIR}/cmake/initialization.cmake)
include(${CMAKE_CURRENT_SOURCE_DIR}/cmake/estimator.cmake)
include(${CMAKE_CURRENT_SOURCE_DIR}/cmake/ros_product.cmake)
include(${CMAKE_CURRENT_SOURCE_DIR}/cmake/robustness.cmake)

# td_vio_run's ROS-free parts, in the pipeline library: its command line and
# the ground truth's rotation to gravity.
target_sources(td_vio_pipeline PRIVATE src/pipeline/run_options.cpp src/pipeline/ground_truth_gravity.cpp)
if(CATKIN_ENABLE_TESTING)
  td_vio_gtest(test_run_options test/pipeline/test_run_options.cpp)
  target_link_libraries(test_run_options td_vio_pipeline)
endif()
