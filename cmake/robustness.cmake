# Robustness: faults in the input streams through the pipeline, on the
# simulated 20 s flight with +60 ms.
if(CATKIN_ENABLE_TESTING)
  td_vio_gtest(test_input_faults test/robustness/test_input_faults.cpp)
  target_link_libraries(test_input_faults td_vio_pipeline)
  target_compile_definitions(test_input_faults PRIVATE TD_VIO_SIM_DATA="${TD_VIO_SIM_DATA}")
  add_dependencies(test_input_faults td_vio_sim_ci_v1_01_gs_tdp060)
endif()
