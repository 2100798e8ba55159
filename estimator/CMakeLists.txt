# rimodo_estimator: the math. Typed, timestamped measurements in; estimates out.
# Knows nothing of CAN, DBC or Asio (tests/layering.cmake checks the includes).
add_library(rimodo_estimator
  static_bias_estimator.cc
  pseudo_measurement_bias_filter.cc
  rate_kalman_filter.cc
  rls_rate_filter.cc
  zero_velocity_detector.cc
  spin_axis_leak.cc
  gravity_phase_check.cc
  wheel_odometry.cc
  speedometer_model.cc
  speed_fusion.cc
  yaw_rate_sensor.cc yaw_rate_check.cc
  speed_integrity.cc
  wheel_ratio_estimator.cc
  gnss_speed_scale.cc
  local_frame.cc
  odometry_preintegrator.cc
  chain_solver.cc
  pose_graph.cc
  localizer_solver.cc
  localizer.cc
  heading_fusion.cc
  odometry_estimator.cc)
target_link_libraries(rimodo_estimator PUBLIC rimodo_common Eigen3::Eigen Ceres::ceres ${GeographicLib_LIBRARIES})
target_include_directories(rimodo_estimator SYSTEM PUBLIC ${GeographicLib_INCLUDE_DIRS})
rimodo_add_unit_test(estimator_test
  SOURCES static_bias_estimator_test.cc pseudo_measurement_bias_filter_test.cc rate_kalman_filter_test.cc
          rls_rate_filter_test.cc zero_velocity_detector_test.cc wheel_odometry_test.cc dead_reckoning_test.cc
          odometry_estimator_test.cc interval_update_test.cc speedometer_model_test.cc speed_fusion_test.cc speed_integrity_test.cc yaw_rate_sensor_test.cc yaw_rate_check_test.cc
          wheel_ratio_estimator_test.cc local_frame_test.cc localizer_test.cc odometry_preintegrator_test.cc
          pose_graph_test.cc pose_graph_factors_test.cc chain_solver_test.cc spin_axis_leak_test.cc gnss_speed_scale_test.cc options_check_test.cc
          gravity_phase_check_test.cc heading_fusion_test.cc
  LIBS rimodo_estimator)
