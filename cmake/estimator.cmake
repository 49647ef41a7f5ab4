# Estimator: the Ceres sliding window (core, ROS-free), its factors and tests.
add_library(td_vio_estimator
  src/estimator/parameter_blocks.cpp
  src/estimator/imu_factor.cpp
  src/estimator/reprojection_factor.cpp
  src/estimator/marginalization.cpp
  src/estimator/estimator.cpp
  src/estimator/estimator_options.cpp
  src/estimator/window_problem.cpp
  src/estimator/window_marginalization.cpp
  src/estimator/landmarks.cpp
  src/estimator/failure_check.cpp
)
target_link_libraries(td_vio_estimator PUBLIC td_vio_core)
install(TARGETS td_vio_estimator
  ARCHIVE DESTINATION ${CATKIN_PACKAGE_LIB_DESTINATION}
  LIBRARY DESTINATION ${CATKIN_PACKAGE_LIB_DESTINATION})

if(CATKIN_ENABLE_TESTING)
  td_vio_gtest(test_estimator_factors test/estimator/test_factors.cpp)
  target_link_libraries(test_estimator_factors td_vio_estimator)
  td_vio_gtest(test_estimator_at_rest test/estimator/test_estimator_at_rest.cpp)
  target_link_libraries(test_estimator_at_rest td_vio_estimator)
  td_vio_gtest(test_estimator_window test/estimator/test_estimator_window.cpp)
  target_link_libraries(test_estimator_window td_vio_estimator)
endif()

# Pipeline (tracker -> initialiser -> estimator), ROS-free.
add_library(td_vio_pipeline src/pipeline/estimator_driver.cpp src/pipeline/initializer_feed.cpp src/pipeline/pipeline.cpp src/pipeline/run_summary.cpp)
target_link_libraries(td_vio_pipeline PUBLIC td_vio_estimator td_vio_initialization)
install(TARGETS td_vio_pipeline
  ARCHIVE DESTINATION ${CATKIN_PACKAGE_LIB_DESTINATION}
  LIBRARY DESTINATION ${CATKIN_PACKAGE_LIB_DESTINATION})

if(CATKIN_ENABLE_TESTING)
  td_vio_sim_dataset(ci_v1_01_gs_tdp060)
  td_vio_gtest(test_run_summary test/pipeline/test_run_summary.cpp)
  target_link_libraries(test_run_summary td_vio_pipeline)
  td_vio_gtest(test_initializer_wrappers test/pipeline/test_initializer_wrappers.cpp)
  target_link_libraries(test_initializer_wrappers td_vio_pipeline)
  # The driver and the initialiser feed on the real April feature bag (read with rosbag).
  td_vio_gtest(test_estimator_driver test/pipeline/test_estimator_driver.cpp)
  target_link_libraries(test_estimator_driver td_vio_pipeline td_vio_initialization_ros)
  td_vio_gtest(test_pipeline test/pipeline/test_pipeline.cpp)
  target_link_libraries(test_pipeline td_vio_pipeline)
  target_compile_definitions(test_pipeline PRIVATE TD_VIO_SIM_DATA="${TD_VIO_SIM_DATA}")
  # ci_v1_03_rs30_td60 (rolling shutter) is rendered by the initialiser's tests.
  add_dependencies(test_pipeline td_vio_sim_ci_v1_01_gs_td0 td_vio_sim_ci_v1_01_gs_tdp060 td_vio_sim_ci_v1_03_rs30_td60)
endif()

# The offline runner (reads bags: ROS layer).
add_executable(td_vio_run src/tools/td_vio_run.cpp src/tools/bag_input.cpp)
target_link_libraries(td_vio_run td_vio_pipeline td_vio_ros)
install(TARGETS td_vio_run RUNTIME DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION})

if(CATKIN_ENABLE_TESTING)
  td_vio_gtest(test_runner_real_data test/pipeline/test_runner_real_data.cpp)
  target_compile_definitions(test_runner_real_data PRIVATE TD_VIO_RUN="$<TARGET_FILE:td_vio_run>")
  add_dependencies(test_runner_real_data td_vio_run)
endif()
