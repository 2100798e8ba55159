#include "service/node/config_keys.h"

#include <climits>
#include <cmath>
#include <sstream>

namespace rimodo::service {

bool KeyRange::Contains(double v) const {
  if (!std::isfinite(v)) return false;
  if (sign) return v == -1.0 || v == 1.0;
  return (min_open ? v > min : v >= min) && (max_open ? v < max : v <= max);
}

std::string KeyRange::ToString() const {
  std::ostringstream os;
  os.precision(15);
  const bool has_min = std::isfinite(min), has_max = std::isfinite(max);
  if (sign) {
    os << "-1 or +1";
  } else if (has_min && has_max && !min_open && !max_open) {
    os << min << ".." << max;
  } else if (has_min && has_max) {
    os << "in " << (min_open ? "(" : "[") << min << ", " << max << (max_open ? ")" : "]");
  } else if (has_min) {
    os << (min_open ? "> " : ">= ") << min;
  } else if (has_max) {
    os << (max_open ? "< " : "<= ") << max;
  } else {
    os << "finite";
  }
  return os.str();
}

bool ConfigKey::numeric() const {
  ServiceConfig c;
  const FieldRef f = ref(c);
  return std::holds_alternative<int*>(f) || std::holds_alternative<size_t*>(f) || std::holds_alternative<double*>(f) ||
         std::holds_alternative<std::vector<double>*>(f);
}

namespace {

using R = KeyRange;
constexpr double kIntMax = INT_MAX;

// KEY(key, member of ServiceConfig, unit, range): the member's name is the table's field column.
#define KEY(key, member, unit, range) ConfigKey{key, #member, unit, range, "", [](ServiceConfig& c) -> FieldRef { return &c.member; }}
#define DEG(key, member, unit, range) \
  ConfigKey{key, #member, unit, range, "", [](ServiceConfig& c) -> FieldRef { return &c.member; }, true}
#define CHOICE(key, member, choices) ConfigKey{key, #member, "", R{}, choices, [](ServiceConfig& c) -> FieldRef { return &c.member; }}

const ConfigKey kKeys[] = {
    // [can]
    KEY("can.interfaces", interfaces, "", R{}),
    KEY("can.output_interface", output_interface, "", R{}),
    KEY("can.send_queue_capacity", send_queue_capacity, "frames", R::Closed(1, 100000)),
    KEY("can.receive_buffer_bytes", receive_buffer_bytes, "bytes", R::Closed(4096, kIntMax)),
    KEY("can.hardware_timestamps", hardware_timestamps, "", R{}),
    KEY("can.link_check_ms", link_check_ms, "ms", R::Closed(10, 10000)),
    KEY("can.reopen_backoff_max_ms", reopen_backoff_max_ms, "ms", R::Closed(100, 600000)),
    // [dbc]
    KEY("dbc.rimodo", rimodo_dbc, "", R{}),
    KEY("dbc.vehicle", vehicle_dbc, "", R{}),
    // [vehicle], [wheels]
    KEY("vehicle.speedometer_message", speedometer_message, "", R{}),
    KEY("vehicle.speedometer_signal", speedometer_signal, "", R{}),
    KEY("vehicle.yaw_rate_message", yaw_rate_message, "", R{}),
    KEY("vehicle.yaw_rate_signal", yaw_rate_signal, "", R{}),
    KEY("vehicle.yaw_rate_scale", yaw_rate_scale, "rad/s per signal unit", (R{1e-6, 10.0, true, true})),
    KEY("vehicle.yaw_rate_sign", yaw_rate_sign, "", R::Sign()),
    KEY("vehicle.yaw_rate_noise_std_radps", estimator.yaw_rate.noise_std_radps, "rad/s", R::PositiveAtMost(1.0)),
    KEY("vehicle.yaw_rate_bias_std_radps", estimator.yaw_rate.bias_prior_std_radps, "rad/s", R::PositiveAtMost(1.0)),
    KEY("vehicle.yaw_rate_timeout_s", estimator.yaw_rate.timeout_s, "s", R::PositiveAtMost(1.0)),
    KEY("vehicle.yaw_rate_latency_s", estimator.yaw_rate.latency_s, "s", R::Closed(0.0, 0.5)),
    KEY("vehicle.track_m", estimator.track_m, "m", R::Positive()),
    KEY("wheels.left.radius_m", estimator.left.radius_m, "m", (R{0.01, 2.0, true, true})),
    KEY("wheels.left.axle_sign", estimator.left.axle_sign, "", R::Sign()),
    KEY("wheels.right.radius_m", estimator.right.radius_m, "m", (R{0.01, 2.0, true, true})),
    KEY("wheels.right.axle_sign", estimator.right.axle_sign, "", R::Sign()),
    KEY("wheels.radius_rel_std", estimator.radius_rel_std, "", R::Positive()),
    KEY("wheels.ratio_prior_std", estimator.wheel_ratio.prior_std, "", R::Positive()),
    KEY("wheels.disagree_sigma", estimator.wheel_ratio.disagree_sigma, "", R::PositiveAtMost(20.0)),
    KEY("wheels.disagree_time_s", estimator.wheel_ratio.disagree_time_s, "s", R::PositiveAtMost(10.0)),
    KEY("wheels.slip_std_per_mps2", estimator.slip_std_per_mps2, "1/(m/s^2)", R::Closed(0.0, 0.05)),
    // [sensor]
    KEY("sensor.gyro_rate_hz", estimator.gyro_rate_hz, "Hz", R::Positive()),
    KEY("sensor.gyro_noise_density_radps_sqrt_hz", estimator.gyro_noise_density_radps_sqrt_hz, "rad/s/sqrt(Hz)", R::Positive()),
    KEY("sensor.gyro_bias_walk_radps_sqrt_s", estimator.gyro_bias_walk_radps_sqrt_s, "rad/s/sqrt(s)", R::Positive()),
    KEY("sensor.gyro_zero_rate_level_radps", estimator.gyro_zero_rate_level_radps, "rad/s", R::Positive()),
    KEY("sensor.gyro_full_scale_radps", estimator.gyro_full_scale_radps, "rad/s", R::Positive()),
    KEY("sensor.saturation_margin", estimator.saturation_margin, "", (R{0.5, 1.0, true, false})),
    // [speedometer]
    CHOICE("speedometer.rounding", speedometer_rounding, "truncate, round"),
    KEY("speedometer.scale_prior", estimator.fusion.calibration.scale_prior, "", R::Positive()),
    KEY("speedometer.scale_prior_std", estimator.fusion.calibration.scale_prior_std, "", R::Positive()),
    KEY("speedometer.delay_prior_s", estimator.fusion.calibration.delay_prior_s, "s", R::Closed(0.0, 1.0)),
    KEY("speedometer.delay_prior_std_s", estimator.fusion.calibration.delay_prior_std_s, "s", R::Positive()),
    KEY("speedometer.scale_walk_per_sqrt_s", estimator.fusion.calibration.scale_walk_per_sqrt_s, "1/sqrt(s)", R::Positive()),
    KEY("speedometer.reading_period_s", estimator.fusion.calibration.reading_period_s, "s", R::Positive()),
    // [fusion]
    KEY("fusion.jerk_std_mps3", estimator.fusion.jerk_std_mps3, "m/s^3", R::Positive()),
    KEY("fusion.zero_velocity_std_mps", estimator.fusion.zero_velocity_std_mps, "m/s", R::Positive()),
    KEY("fusion.reentry_time_constant_s", estimator.fusion.reentry_time_constant_s, "s", R::Positive()),
    KEY("fusion.disagree_margin_kph", estimator.fusion.disagree_margin_kph, "km/h", R::PositiveAtMost(20.0)),
    KEY("fusion.disagree_time_s", estimator.fusion.disagree_time_s, "s", R::PositiveAtMost(10.0)),
    // [integrity]: the redundancy checks (estimator/speed_integrity.h); bounded above, since
    // margins that wide would let any fault through.
    KEY("integrity.wheel_margin_mps", estimator.integrity.wheel_margin_mps, "m/s", R::Closed(0.01, 1.0)),
    KEY("integrity.wheel_margin_rel", estimator.integrity.wheel_margin_rel, "", R::Closed(0.0, 0.3)),
    KEY("integrity.lr_persist_s", estimator.integrity.lr_persist_s, "s", R::Closed(0.0, 1.0)),
    KEY("integrity.speedometer_margin_kph", estimator.integrity.speedometer_margin_kph, "km/h", R::Closed(0.0, 10.0)),
    KEY("integrity.gnss_margin_mps", estimator.integrity.gnss_margin_mps, "m/s", R::Closed(0.01, 3.0)),
    KEY("integrity.max_wheel_accel_mps2", estimator.integrity.max_wheel_accel_mps2, "m/s^2", R::Closed(5.0, 200.0)),
    KEY("integrity.recover_s", estimator.integrity.recover_s, "s", R::Closed(0.1, 60.0)),
    KEY("integrity.calibration_quiet_s", estimator.integrity.calibration_quiet_s, "s", R::Closed(0.0, 600.0)),
    KEY("integrity.max_valid_std_mps", estimator.integrity.max_valid_std_mps, "m/s", R::Closed(0.05, 6.0)),
    KEY("integrity.gravity_persist_s", estimator.integrity.gravity_persist_s, "s", R::Closed(0.01, 10.0)),
    KEY("integrity.command_window_s", estimator.integrity.command_window_s, "s", R::Closed(0.2, 1.0)),
    KEY("integrity.command_delay_s", estimator.integrity.command_delay_s, "s", R::Closed(0.0, 1.0)),
    KEY("integrity.command_margin_mps2", estimator.integrity.command_margin_mps2, "m/s^2", R::Closed(0.3, 5.0)),
    KEY("integrity.frozen_samples", estimator.integrity.frozen_samples, "samples", R::Closed(3, 10000)),
    KEY("integrity.startup_speed_mps", estimator.integrity.startup_speed_mps, "m/s", R::Closed(0.1, 10.0)),
    KEY("integrity.startup_moving_s", estimator.integrity.startup_moving_s, "s", R::Closed(0.1, 60.0)),
    KEY("estimator.restart_gap_s", estimator.restart_gap_s, "s", R::Closed(0.2, 10.0)),
    KEY("estimator.restart_settle_s", estimator.restart_settle_s, "s", R::Closed(0.0, 10.0)),
    KEY("sensor.saturation_settle_s", estimator.saturation_settle_s, "s", R::Closed(0.0, 10.0)),
    // [localization]
    KEY("localization.enabled", estimator.localization_enabled, "", R{}),
    KEY("localization.window_s", estimator.localization.graph.window_s, "s", R::Finite()),
    KEY("localization.max_iterations", estimator.localization.graph.max_iterations, "", R::Closed(1, kIntMax)),
    KEY("localization.batch_max_iterations", estimator.localization.graph.batch_max_iterations, "", R::Closed(1, kIntMax)),
    CHOICE("localization.gnss_loss", gnss_loss, "cauchy, huber, none"),
    KEY("localization.gnss_loss_scale", estimator.localization.graph.gnss_loss_scale, "sigma", R::Positive()),
    KEY("localization.gnss_white_std_m", estimator.localization.gnss_white_std_m, "m", R::Positive()),
    KEY("localization.gnss_bias_std_m", estimator.localization.graph.gnss_bias_std_m, "m", R::Positive()),
    KEY("localization.gnss_bias_time_s", estimator.localization.graph.gnss_bias_time_s, "s", R::Positive()),
    KEY("localization.antenna_x_m", estimator.localization.graph.antenna_x_m, "m", R::Closed(-10.0, 10.0)),
    KEY("localization.antenna_y_m", estimator.localization.graph.antenna_y_m, "m", R::Closed(-10.0, 10.0)),
    KEY("localization.gate_chi2", estimator.localization.gate_chi2, "", R::PositiveAtMost(1000.0)),
    KEY("localization.gate_reacquire_fixes", estimator.localization.gate_reacquire_fixes, "fixes", R::Closed(1, kIntMax)),
    KEY("localization.gate_dispute_fixes", estimator.localization.gate_dispute_fixes, "fixes", R::Closed(1, 1000)),
    // Below the localizer's max_node_gap_s (1 s), the interval of odometry-only nodes.
    KEY("localization.min_node_spacing_s", estimator.localization.min_node_spacing_s, "s", (R{0.0, 1.0, true, true})),
    CHOICE("localization.odometry_noise", odometry_noise, "propagated, paper"),
    KEY("localization.use_compass", estimator.localization.use_compass, "", R{}),
    KEY("localization.align_distance_m", estimator.localization.align_distance_m, "m", R::NonNegative()),
    KEY("localization.use_gnss_course", estimator.localization.use_gnss_course, "", R{}),
    KEY("localization.course_min_speed_mps", estimator.localization.course_min_speed_mps, "m/s", R::Positive()),
    KEY("localization.course_lever_arm_m", estimator.localization.course_lever_arm_m, "m", R::NonNegative()),
    DEG("localization.compass_std_floor_deg", estimator.localization.compass_std_floor_rad, "deg", R::Positive()),
    DEG("localization.compass_bias_prior_std_deg", estimator.localization.graph.compass_bias_prior_std_rad, "deg", R::Positive()),
    KEY("localization.scale_prior_std", estimator.localization.graph.scale_prior_std, "", R::Positive()),
    KEY("localization.scale_walk_per_sqrt_s", estimator.localization.graph.scale_walk_per_sqrt_s, "1/sqrt(s)", R::NonNegative()),
    KEY("localization.covariance_period_s", estimator.localization.covariance_period_s, "s", R::Positive()),
    KEY("localization.radius_scale_from_gnss", estimator.radius_scale_from_gnss, "", R{}),
    KEY("localization.radius_scale_max_std", estimator.radius_scale_from_gnss_max_std, "", R::NonNegative()),
    KEY("localization.solver_thread", solver_thread, "", R{}),
    KEY("localization.solve_period_s", estimator.localization.solve_period_s, "s", R::NonNegative()),
    // [gnss_speed]
    KEY("gnss_speed.enabled", estimator.radius_scale_from_gnss_speed, "", R{}),
    KEY("gnss_speed.latency_s", estimator.gnss_speed.latency_s, "s", (R{0.0, 1.0, false, true})),
    KEY("gnss_speed.min_speed_mps", estimator.gnss_speed.min_speed_mps, "m/s", R::Positive()),
    KEY("gnss_speed.max_accel_mps2", estimator.gnss_speed.max_accel_mps2, "m/s^2", R::Positive()),
    KEY("gnss_speed.max_yaw_rate_radps", estimator.gnss_speed.max_yaw_rate_radps, "rad/s", R::Positive()),
    KEY("gnss_speed.walk_per_sqrt_s", estimator.gnss_speed.walk_per_sqrt_s, "1/sqrt(s)", R::Positive()),
    KEY("gnss_speed.gate_sigma", estimator.gnss_speed.gate_sigma, "sigma", R::Positive()),
    // [filter]
    CHOICE("filter.kind", filter_kind, "kalman, rls, raw"),
    CHOICE("filter.bias_adaptation", bias_adaptation, "standstill, always"),
    KEY("filter.wheel_accel_std_radps2", estimator.wheel_accel_std_radps2, "rad/s^2", R::Positive()),
    KEY("filter.rls_forgetting_factor", estimator.rls.forgetting_factor, "", (R{0.0, 1.0, true, true})),
    // [heading]
    CHOICE("heading.source", heading_source, "wheels, compass, wheel_gyro, yaw_rate, fused"),
    DEG("heading.compass_declination_deg", estimator.compass_declination_rad, "deg", R::Finite()),
    // [zero_velocity]
    KEY("zero_velocity.window_s", estimator.zero_velocity.window_s, "s", R::Positive()),
    KEY("zero_velocity.max_accel_std_mps2", estimator.zero_velocity.max_accel_std_mps2, "m/s^2", R::Positive()),
    KEY("zero_velocity.max_gyro_std_radps", estimator.zero_velocity.max_gyro_std_radps, "rad/s", R::Positive()),
    // [bias]
    CHOICE("bias.method", bias_method, "mean, paper"),
    KEY("bias.window_s", estimator.bias.window_s, "s", R::Positive()),
    KEY("bias.max_still_std_radps", estimator.bias.max_still_std_radps, "rad/s", R::Positive()),
    // [estimator]
    KEY("estimator.distance_noise_ratio", estimator.distance_noise_ratio, "", R::Positive()),
    KEY("estimator.wheel_timeout_s", estimator.wheel_timeout_s, "s", R::PositiveAtMost(1.0)),
    KEY("estimator.speedometer_timeout_s", estimator.speedometer_timeout_s, "s", R::PositiveAtMost(5.0)),
    // Also above the gyro's sample period, 1 / sensor.gyro_rate_hz.
    KEY("estimator.max_sample_gap_s", estimator.max_sample_gap_s, "s", R::Positive()),
    // [output]
    KEY("output.speed_rate_hz", speed_rate_hz, "Hz", R::Closed(0.1, 1000.0)),
    KEY("output.pose_rate_hz", pose_rate_hz, "Hz", R::Closed(0.1, 1000.0)),
    KEY("output.status_rate_hz", status_rate_hz, "Hz", R::Closed(0.1, 1000.0)),
    KEY("output.max_output_delay_ms", max_output_delay_ms, "ms", R::Closed(1.0, 1000.0)),
    // [health]
    KEY("health.timeout_periods", timeout_periods, "cycle times", R::Closed(1.0, 100.0)),
    KEY("health.max_timeout_s", max_timeout_s, "s", R::Closed(0.05, 10.0)),
    KEY("health.max_bad_frames", max_bad_frames, "frames", R::Closed(1, 100)),
    KEY("health.max_delta_counter", max_delta_counter, "", R::Closed(1, 14)),
    KEY("health.sync_frames", sync_frames, "frames", R::Closed(1, 15)),
    // [log]
    CHOICE("log.level", log_level, "trace, debug, info, warn, error, off"),
    // [control]: rimodo control
    KEY("control.set_speed_mps", control.set_speed_mps, "m/s", R::NonNegative()),
    CHOICE("control.speed_source", control_speed_source, "rimodo, speedometer"),
    KEY("control.path_csv", control_path_csv, "", R{}),
    KEY("control.rate_hz", control_rate_hz, "Hz", R::Closed(1.0, 1000.0)),
    CHOICE("control.pose_frame", control_pose_frame, "odom, map"),
    CHOICE("control.path_frame", control_path_frame, "map, start"),
    KEY("control.reanchor_interval_s", control_anchor.min_interval_s, "s", R::NonNegative()),
    KEY("control.reanchor_tau_s", control_anchor.blend_tau_s, "s", R::Positive()),
    KEY("control.reanchor_max_shift_mps", control_anchor.max_shift_mps, "m/s", R::Positive()),
    KEY("control.reanchor_max_turn_radps", control_anchor.max_turn_radps, "rad/s", R::Positive()),
    KEY("control.max_input_age_s", control.gate.max_input_age_s, "s", R::Positive()),
    KEY("control.max_dbw_age_s", control.gate.max_dbw_age_s, "s", R::Positive()),
    // Also at most cruise.max_decel_mps2.
    KEY("control.ramp_decel_mps2", control.gate.ramp_decel_mps2, "m/s^2", R::Positive()),
    KEY("control.ramp_hold_s", control.ramp_hold_s, "s", R::NonNegative()),
    KEY("control.max_setpoint_age_s", control.max_setpoint_age_s, "s", R::PositiveAtMost(5.0)),
    KEY("control.max_status_age_s", control.gate.max_status_age_s, "s", R::PositiveAtMost(5.0)),
    KEY("control.max_speed_std_mps", control.gate.max_speed_std_mps, "m/s", R::PositiveAtMost(2.0)),
    KEY("control.degraded_max_speed_mps", control.gate.degraded_max_speed_mps, "m/s", R::PositiveAtMost(20.0)),
    // [cruise]
    KEY("cruise.max_accel_mps2", control.cruise.planner.max_accel_mps2, "m/s^2", R::Positive()),
    KEY("cruise.max_decel_mps2", control.cruise.planner.max_decel_mps2, "m/s^2", R::Positive()),
    KEY("cruise.max_jerk_mps3", control.cruise.planner.max_jerk_mps3, "m/s^3", R::Positive()),
    KEY("cruise.low_speed_jerk_mps3", control.cruise.planner.low_speed_jerk_mps3, "m/s^3", R::Positive()),
    KEY("cruise.jerk_full_speed_mps", control.cruise.planner.jerk_full_speed_mps, "m/s", R::Positive()),
    KEY("cruise.speed_gain_per_s", control.cruise.speed_gain_per_s, "1/s", R::Positive()),
    // Strictly increasing; cruise.kp and cruise.ki hold one gain per entry.
    KEY("cruise.gain_speeds_mps", control.cruise.gain_speeds_mps, "m/s", R::Finite()),
    KEY("cruise.kp", control.cruise.kp, "1/s", R::NonNegative()),
    KEY("cruise.ki", control.cruise.ki, "1/s^2", R::NonNegative()),
    KEY("cruise.integrator_limit_mps2", control.cruise.integrator_limit_mps2, "m/s^2", R::Positive()),
    KEY("cruise.hold_brake_pct", control.cruise.hold_brake_pct, "%", (R{0.0, 100.0, true, false})),
    // [longitudinal]
    KEY("longitudinal.mass_kg", control.cruise.model.mass_kg, "kg", R::Positive()),
    KEY("longitudinal.cda_m2", control.cruise.model.cda_m2, "m^2", R::Positive()),
    KEY("longitudinal.rolling_coefficient", control.cruise.model.rolling_coefficient, "", R::NonNegative()),
    KEY("longitudinal.motor_power_w", control.cruise.model.motor_power_w, "W", R::Positive()),
    KEY("longitudinal.regen_fade_mps", control.cruise.model.regen_fade_mps, "m/s", R::Positive()),
    // Pedal maps: pct from 0 and forces strictly increasing, one force per pct; the throttle's last
    // force > 0, the brake's first 0.
    KEY("longitudinal.throttle_pct", control.cruise.model.throttle.pct, "%", R::Closed(0.0, 100.0)),
    KEY("longitudinal.throttle_force_n", control.cruise.model.throttle.force_n, "N", R::Finite()),
    KEY("longitudinal.brake_pct", control.cruise.model.brake.pct, "%", R::Closed(0.0, 100.0)),
    KEY("longitudinal.brake_force_n", control.cruise.model.brake.force_n, "N", R::NonNegative()),
    // [trajectory]
    KEY("trajectory.wheelbase_m", control.trajectory.wheelbase_m, "m", R::Positive()),
    KEY("trajectory.lookahead_min_m", control.trajectory.lookahead_min_m, "m", R::Positive()),
    KEY("trajectory.lookahead_time_s", control.trajectory.lookahead_time_s, "s", R::NonNegative()),
    // Also at least trajectory.lookahead_min_m.
    KEY("trajectory.lookahead_max_m", control.trajectory.lookahead_max_m, "m", R::Positive()),
    DEG("trajectory.max_steer_deg", control.trajectory.max_steer_rad, "deg", R::Positive()),
    DEG("trajectory.max_steer_rate_degps", control.trajectory.max_steer_rate_radps, "deg/s", R::Positive()),
    // [security]
    KEY("security.key_file", security_key_file, "", R{}),
    KEY("security.require", security_require, "", R{}),
    KEY("security.sign", security_sign, "", R{}),
    KEY("security.freshness_file", security_freshness_file, "", R{}),
};

#undef KEY
#undef DEG
#undef CHOICE

}  // namespace

std::span<const ConfigKey> ConfigKeys() { return kKeys; }

const ConfigKey* FindConfigKey(std::string_view key) {
  for (const ConfigKey& k : kKeys) {
    if (k.key == key) return &k;
  }
  return nullptr;
}

}  // namespace rimodo::service
