# rimodo_sim: vehicle and sensor simulator with ground truth; writes candump logs.
add_library(rimodo_sim scenario.cc vehicle_simulator.cc sensor_models.cc sensor_frames.cc sensor_suite.cc vehicle_plant.cc dbw_car.cc recording.cc frame_log.cc wid_import.cc
  fault_injector.cc)
target_link_libraries(rimodo_sim PUBLIC rimodo_common rimodo_dbc rimodo_can rimodo_messages rimodo_control Eigen3::Eigen ${GeographicLib_LIBRARIES})
target_include_directories(rimodo_sim SYSTEM PUBLIC ${GeographicLib_INCLUDE_DIRS})
rimodo_add_unit_test(sim_test SOURCES scenario_test.cc vehicle_simulator_test.cc wid_import_test.cc vehicle_plant_test.cc
  options_check_test.cc fault_injector_test.cc sensor_suite_test.cc sensor_models_test.cc LIBS rimodo_sim)
