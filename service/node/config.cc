#include "service/node/config.h"

#include <toml++/toml.h>

#include <cmath>
#include <fstream>

#include <set>
#include <sstream>

namespace rimodo::service {

namespace {

// Reads typed values out of a TOML table, remembering which keys were used so that the rest can be
// reported as unknown.
class Reader {
 public:
  Reader(const toml::table& root, std::string source) : root_(root), source_(std::move(source)) {}

  template <typename T>
  void Get(const char* section, const char* key, T* out) {
    const std::string full = std::string(section) + "." + key;
    used_.insert(full);
    const toml::node* node = root_.at_path(full).node();
    if (node == nullptr) return;
    if constexpr (std::is_same_v<T, std::string>) {
      if (auto v = node->value<std::string>()) *out = *v; else Fail(full, "a string", *node);
    } else if constexpr (std::is_same_v<T, bool>) {
      if (auto v = node->value<bool>()) *out = *v; else Fail(full, "true or false", *node);
    } else if constexpr (std::is_floating_point_v<T>) {
      if (auto v = node->value<double>()) *out = *v; else Fail(full, "a number", *node);
    } else if constexpr (std::is_integral_v<T>) {
      if (auto v = node->value<int64_t>()) *out = static_cast<T>(*v); else Fail(full, "an integer", *node);
    } else if constexpr (std::is_same_v<T, std::vector<double>>) {
      const toml::array* arr = node->as_array();
      if (arr == nullptr) return Fail(full, "an array of numbers", *node);
      out->clear();
      for (const auto& el : *arr) {
        if (auto v = el.value<double>()) out->push_back(*v); else return Fail(full, "an array of numbers", el);
      }
    } else {
      static_assert(std::is_same_v<T, std::vector<std::string>>);
      const toml::array* arr = node->as_array();
      if (arr == nullptr) return Fail(full, "an array of strings", *node);
      out->clear();
      for (const auto& el : *arr) {
        if (auto v = el.value<std::string>()) out->push_back(*v); else return Fail(full, "an array of strings", el);
      }
    }
  }

  // Every key in the file that no Get() asked for.
  void CheckUnknown() {
    for (const auto& [section, node] : root_) {
      const toml::table* t = node.as_table();
      if (t == nullptr) {
        Unknown(std::string(section.str()), node);
        continue;
      }
      for (const auto& [key, sub] : *t) {
        const std::string full = std::string(section.str()) + "." + std::string(key.str());
        if (const toml::table* st = sub.as_table()) {
          for (const auto& [k2, n2] : *st) {
            const std::string f2 = full + "." + std::string(k2.str());
            if (!used_.count(f2)) Unknown(f2, n2);
          }
        } else if (!used_.count(full)) {
          Unknown(full, sub);
        }
      }
    }
  }

  const std::string& error() const { return error_; }

 private:
  void Fail(const std::string& key, const char* expected, const toml::node& node) {
    if (!error_.empty()) return;
    std::ostringstream os;
    os << source_ << ":" << node.source().begin.line << ": " << key << " must be " << expected;
    error_ = os.str();
  }
  void Unknown(const std::string& key, const toml::node& node) {
    if (!error_.empty()) return;
    std::ostringstream os;
    os << source_ << ":" << node.source().begin.line << ": unknown key " << key;
    error_ = os.str();
  }
  const toml::table& root_;
  std::string source_;
  std::set<std::string> used_;
  std::string error_;
};

}  // namespace

Status ServiceConfig::Check() const {
  if (interfaces.empty()) return MakeError("can.interfaces: at least one interface is needed");
  for (const auto& i : interfaces) {
    if (i.empty() || i.size() > 15) return MakeError("can.interfaces: '" + i + "' is not an interface name");
  }
  if (output_interface.empty() || output_interface.size() > 15) return MakeError("can.output_interface: not an interface name");
  if (send_queue_capacity < 1 || send_queue_capacity > 100000) return MakeError("can.send_queue_capacity: must be 1..100000");
  if (receive_buffer_bytes < 4096) return MakeError("can.receive_buffer_bytes: must be at least 4096");
  if (!(max_output_delay_ms >= 1.0 && max_output_delay_ms <= 1000.0)) {
    return MakeError("output.max_output_delay_ms: must be 1..1000");
  }
  if (link_check_ms < 10 || link_check_ms > 10000) return MakeError("can.link_check_ms: must be 10..10000");
  if (reopen_backoff_max_ms < 100 || reopen_backoff_max_ms > 600000) {
    return MakeError("can.reopen_backoff_max_ms: must be 100..600000");
  }
  if (speedometer_message.empty()) return MakeError("vehicle.speedometer_message: must not be empty");
  if (speedometer_signal.empty()) return MakeError("vehicle.speedometer_signal: must not be empty");
  for (auto [v, name] : {std::pair{speed_rate_hz, "output.speed_rate_hz"}, {pose_rate_hz, "output.pose_rate_hz"},
                         {status_rate_hz, "output.status_rate_hz"}}) {
    if (!(v >= 0.1 && v <= 1000.0)) return MakeError(std::string(name) + ": must be 0.1..1000 Hz, got " + std::to_string(v));
  }
  if (!(timeout_periods >= 1.0)) return MakeError("health.timeout_periods: must be >= 1");
  if (max_bad_frames < 1) return MakeError("health.max_bad_frames: must be >= 1");
  static const std::set<std::string> levels{"trace", "debug", "info", "warn", "error", "off"};
  if (!levels.count(log_level)) return MakeError("log.level: must be one of trace, debug, info, warn, error, off");
  if (control_speed_source != "rimodo" && control_speed_source != "speedometer") {
    return MakeError("control.speed_source: '" + control_speed_source + "' is not one of rimodo, speedometer");
  }
  if (!(control_rate_hz >= 1.0 && control_rate_hz <= 1000.0)) return MakeError("control.rate_hz: must be 1..1000");
  if (Status s = control.Check(); !s.ok()) return s;
  return estimator.Check();
}

// ParseConfig without the error's kind: every error it returns is the config's (ParseConfig says so).
static Expected<ServiceConfig> ParseConfigText(std::string_view toml_text, const std::string& source_name) {
  // Debian's toml++ is built with exceptions: the parse error is caught here and returned.
  toml::table root;
  try {
    root = toml::parse(toml_text, source_name);
  } catch (const toml::parse_error& err) {
    std::ostringstream os;
    os << source_name << ":" << err.source().begin.line << ":" << err.source().begin.column << ": "
       << err.description();
    return MakeError(os.str());
  }
  ServiceConfig c;
  c.source = source_name;
  Reader r(root, source_name);
  auto& e = c.estimator;
  r.Get("can", "interfaces", &c.interfaces);
  r.Get("can", "output_interface", &c.output_interface);
  r.Get("can", "send_queue_capacity", &c.send_queue_capacity);
  r.Get("can", "receive_buffer_bytes", &c.receive_buffer_bytes);
  r.Get("can", "hardware_timestamps", &c.hardware_timestamps);
  r.Get("can", "link_check_ms", &c.link_check_ms);
  r.Get("can", "reopen_backoff_max_ms", &c.reopen_backoff_max_ms);
  r.Get("dbc", "rimodo", &c.rimodo_dbc);
  r.Get("dbc", "vehicle", &c.vehicle_dbc);
  r.Get("vehicle", "speedometer_message", &c.speedometer_message);
  r.Get("vehicle", "speedometer_signal", &c.speedometer_signal);
  r.Get("vehicle", "track_m", &e.track_m);
  r.Get("wheels.left", "radius_m", &e.left.radius_m);
  r.Get("wheels.left", "axle_sign", &e.left.axle_sign);
  r.Get("wheels.right", "radius_m", &e.right.radius_m);
  r.Get("wheels.right", "axle_sign", &e.right.axle_sign);
  r.Get("wheels", "radius_rel_std", &e.radius_rel_std);
  r.Get("sensor", "gyro_rate_hz", &e.gyro_rate_hz);
  r.Get("sensor", "gyro_noise_density_radps_sqrt_hz", &e.gyro_noise_density_radps_sqrt_hz);
  r.Get("sensor", "gyro_bias_walk_radps_sqrt_s", &e.gyro_bias_walk_radps_sqrt_s);
  r.Get("sensor", "gyro_zero_rate_level_radps", &e.gyro_zero_rate_level_radps);
  r.Get("filter", "kind", &c.filter_kind);
  r.Get("filter", "bias_adaptation", &c.bias_adaptation);
  r.Get("filter", "wheel_accel_std_radps2", &e.wheel_accel_std_radps2);
  r.Get("filter", "rls_forgetting_factor", &e.rls.forgetting_factor);
  r.Get("bias", "method", &c.bias_method);
  r.Get("heading", "source", &c.heading_source);
  double declination_deg = 0.0;
  r.Get("heading", "compass_declination_deg", &declination_deg);
  e.compass_declination_rad = declination_deg * M_PI / 180.0;
  r.Get("zero_velocity", "window_s", &e.zero_velocity.window_s);
  r.Get("zero_velocity", "max_accel_std_mps2", &e.zero_velocity.max_accel_std_mps2);
  r.Get("zero_velocity", "max_gyro_std_radps", &e.zero_velocity.max_gyro_std_radps);
  r.Get("bias", "window_s", &e.bias.window_s);
  r.Get("bias", "max_still_std_radps", &e.bias.max_still_std_radps);
  r.Get("estimator", "distance_noise_ratio", &e.distance_noise_ratio);
  r.Get("estimator", "wheel_timeout_s", &e.wheel_timeout_s);
  r.Get("estimator", "speedometer_timeout_s", &e.speedometer_timeout_s);
  r.Get("estimator", "max_sample_gap_s", &e.max_sample_gap_s);
  e.fusion.speedometer_timeout_s = e.speedometer_timeout_s;
  r.Get("sensor", "gyro_full_scale_radps", &e.gyro_full_scale_radps);
  r.Get("sensor", "saturation_margin", &e.saturation_margin);
  r.Get("speedometer", "rounding", &c.speedometer_rounding);
  auto& cal = e.fusion.calibration;
  r.Get("speedometer", "scale_prior", &cal.scale_prior);
  r.Get("speedometer", "scale_prior_std", &cal.scale_prior_std);
  r.Get("speedometer", "delay_prior_s", &cal.delay_prior_s);
  r.Get("speedometer", "delay_prior_std_s", &cal.delay_prior_std_s);
  r.Get("speedometer", "scale_walk_per_sqrt_s", &cal.scale_walk_per_sqrt_s);
  r.Get("speedometer", "reading_period_s", &cal.reading_period_s);
  r.Get("fusion", "jerk_std_mps3", &e.fusion.jerk_std_mps3);
  r.Get("fusion", "zero_velocity_std_mps", &e.fusion.zero_velocity_std_mps);
  r.Get("fusion", "reentry_time_constant_s", &e.fusion.reentry_time_constant_s);
  r.Get("fusion", "disagree_margin_kph", &e.fusion.disagree_margin_kph);
  r.Get("fusion", "disagree_time_s", &e.fusion.disagree_time_s);
  r.Get("wheels", "ratio_prior_std", &e.wheel_ratio.prior_std);
  r.Get("wheels", "disagree_sigma", &e.wheel_ratio.disagree_sigma);
  r.Get("wheels", "disagree_time_s", &e.wheel_ratio.disagree_time_s);
  auto& loc = e.localization;
  r.Get("localization", "enabled", &e.localization_enabled);
  r.Get("localization", "window_s", &loc.graph.window_s);
  r.Get("localization", "max_iterations", &loc.graph.max_iterations);
  r.Get("localization", "batch_max_iterations", &loc.graph.batch_max_iterations);
  r.Get("localization", "gnss_loss", &c.gnss_loss);
  r.Get("localization", "gnss_loss_scale", &loc.graph.gnss_loss_scale);
  r.Get("localization", "gnss_white_std_m", &loc.gnss_white_std_m);
  r.Get("localization", "gnss_bias_std_m", &loc.graph.gnss_bias_std_m);
  r.Get("localization", "gnss_bias_time_s", &loc.graph.gnss_bias_time_s);
  r.Get("localization", "gate_chi2", &loc.gate_chi2);
  r.Get("localization", "gate_reacquire_fixes", &loc.gate_reacquire_fixes);
  r.Get("localization", "min_node_spacing_s", &loc.min_node_spacing_s);
  r.Get("localization", "odometry_noise", &c.odometry_noise);
  r.Get("localization", "use_compass", &loc.use_compass);
  double compass_floor_deg = loc.compass_std_floor_rad * 180.0 / M_PI;
  r.Get("localization", "compass_std_floor_deg", &compass_floor_deg);
  loc.compass_std_floor_rad = compass_floor_deg * M_PI / 180.0;
  double cb_prior_deg = loc.graph.compass_bias_prior_std_rad * 180.0 / M_PI;
  r.Get("localization", "compass_bias_prior_std_deg", &cb_prior_deg);
  loc.graph.compass_bias_prior_std_rad = cb_prior_deg * M_PI / 180.0;
  r.Get("localization", "scale_prior_std", &loc.graph.scale_prior_std);
  r.Get("localization", "scale_walk_per_sqrt_s", &loc.graph.scale_walk_per_sqrt_s);
  r.Get("localization", "covariance_period_s", &loc.covariance_period_s);
  r.Get("localization", "radius_scale_from_gnss", &e.radius_scale_from_gnss);
  r.Get("localization", "radius_scale_max_std", &e.radius_scale_from_gnss_max_std);
  r.Get("gnss_speed", "enabled", &e.radius_scale_from_gnss_speed);
  r.Get("gnss_speed", "latency_s", &e.gnss_speed.latency_s);
  r.Get("gnss_speed", "min_speed_mps", &e.gnss_speed.min_speed_mps);
  r.Get("gnss_speed", "max_accel_mps2", &e.gnss_speed.max_accel_mps2);
  r.Get("gnss_speed", "max_yaw_rate_radps", &e.gnss_speed.max_yaw_rate_radps);
  r.Get("gnss_speed", "walk_per_sqrt_s", &e.gnss_speed.walk_per_sqrt_s);
  r.Get("gnss_speed", "gate_sigma", &e.gnss_speed.gate_sigma);
  r.Get("localization", "solver_thread", &c.solver_thread);
  r.Get("localization", "solve_period_s", &loc.solve_period_s);
  r.Get("localization", "align_distance_m", &loc.align_distance_m);
  r.Get("localization", "use_gnss_course", &loc.use_gnss_course);
  r.Get("localization", "course_min_speed_mps", &loc.course_min_speed_mps);
  r.Get("localization", "course_lever_arm_m", &loc.course_lever_arm_m);
  r.Get("output", "speed_rate_hz", &c.speed_rate_hz);
  r.Get("output", "pose_rate_hz", &c.pose_rate_hz);
  r.Get("output", "status_rate_hz", &c.status_rate_hz);
  r.Get("output", "max_output_delay_ms", &c.max_output_delay_ms);
  r.Get("health", "timeout_periods", &c.timeout_periods);
  r.Get("health", "max_bad_frames", &c.max_bad_frames);
  r.Get("log", "level", &c.log_level);
  // The controllers (`rimodo control`).
  control::ControlLoop::Options& k = c.control;
  r.Get("control", "set_speed_mps", &k.set_speed_mps);
  r.Get("control", "speed_source", &c.control_speed_source);
  r.Get("control", "path_csv", &c.control_path_csv);
  r.Get("control", "rate_hz", &c.control_rate_hz);
  r.Get("control", "max_input_age_s", &k.gate.max_input_age_s);
  r.Get("control", "max_dbw_age_s", &k.gate.max_dbw_age_s);
  r.Get("control", "ramp_decel_mps2", &k.gate.ramp_decel_mps2);
  r.Get("control", "ramp_hold_s", &k.ramp_hold_s);
  r.Get("cruise", "max_accel_mps2", &k.cruise.planner.max_accel_mps2);
  r.Get("cruise", "max_decel_mps2", &k.cruise.planner.max_decel_mps2);
  r.Get("cruise", "max_jerk_mps3", &k.cruise.planner.max_jerk_mps3);
  r.Get("cruise", "low_speed_jerk_mps3", &k.cruise.planner.low_speed_jerk_mps3);
  r.Get("cruise", "jerk_full_speed_mps", &k.cruise.planner.jerk_full_speed_mps);
  r.Get("cruise", "speed_gain_per_s", &k.cruise.speed_gain_per_s);
  r.Get("cruise", "gain_speeds_mps", &k.cruise.gain_speeds_mps);
  r.Get("cruise", "kp", &k.cruise.kp);
  r.Get("cruise", "ki", &k.cruise.ki);
  r.Get("cruise", "integrator_limit_mps2", &k.cruise.integrator_limit_mps2);
  r.Get("cruise", "hold_brake_pct", &k.cruise.hold_brake_pct);
  control::LongitudinalModel::Options& m = k.cruise.model;
  r.Get("longitudinal", "mass_kg", &m.mass_kg);
  r.Get("longitudinal", "cda_m2", &m.cda_m2);
  r.Get("longitudinal", "rolling_coefficient", &m.rolling_coefficient);
  r.Get("longitudinal", "motor_power_w", &m.motor_power_w);
  r.Get("longitudinal", "regen_fade_mps", &m.regen_fade_mps);
  r.Get("longitudinal", "throttle_pct", &m.throttle.pct);
  r.Get("longitudinal", "throttle_force_n", &m.throttle.force_n);
  r.Get("longitudinal", "brake_pct", &m.brake.pct);
  r.Get("longitudinal", "brake_force_n", &m.brake.force_n);
  control::PurePursuit::Options& t = k.trajectory;
  r.Get("trajectory", "wheelbase_m", &t.wheelbase_m);
  r.Get("trajectory", "lookahead_min_m", &t.lookahead_min_m);
  r.Get("trajectory", "lookahead_time_s", &t.lookahead_time_s);
  r.Get("trajectory", "lookahead_max_m", &t.lookahead_max_m);
  double steer_deg = t.max_steer_rad * 180.0 / M_PI, steer_rate_degps = t.max_steer_rate_radps * 180.0 / M_PI;
  r.Get("trajectory", "max_steer_deg", &steer_deg);
  r.Get("trajectory", "max_steer_rate_degps", &steer_rate_degps);
  t.max_steer_rad = k.gate.max_steer_rad = steer_deg * M_PI / 180.0;
  t.max_steer_rate_radps = k.gate.max_steer_rate_radps = steer_rate_degps * M_PI / 180.0;
  k.gate.max_accel_mps2 = k.cruise.planner.max_accel_mps2;
  k.gate.max_decel_mps2 = k.cruise.planner.max_decel_mps2;
  r.CheckUnknown();
  if (!r.error().empty()) return MakeError(r.error());
  // Enumerations: the text must be one of the names.
  auto pick = [&](const std::string& key, const std::string& value, auto&& table, auto* out) -> Status {
    std::string names;
    for (const auto& [name, v] : table) {
      if (value == name) {
        *out = v;
        return Status::Ok();
      }
      names += (names.empty() ? "" : ", ") + std::string(name);
    }
    return MakeError(source_name + ": " + key + ": '" + value + "' is not one of " + names);
  };
  using estimator::BiasMethod;
  using estimator::HeadingSource;
  using estimator::RateFilterKind;
  using Adapt = estimator::RateKalmanFilter::BiasAdaptation;
  const std::pair<const char*, RateFilterKind> kinds[] = {{"kalman", RateFilterKind::kKalman}, {"rls", RateFilterKind::kRls},
                                                          {"raw", RateFilterKind::kRaw}};
  const std::pair<const char*, Adapt> adapts[] = {{"standstill", Adapt::kAtStandstill}, {"always", Adapt::kAlways}};
  const std::pair<const char*, BiasMethod> methods[] = {{"mean", BiasMethod::kMean}, {"paper", BiasMethod::kPaper}};
  const std::pair<const char*, HeadingSource> headings[] = {
      {"wheels", HeadingSource::kWheels}, {"compass", HeadingSource::kCompass}, {"wheel_gyro", HeadingSource::kWheelGyro}};
  const std::pair<const char*, estimator::RobustLoss> losses[] = {
      {"cauchy", estimator::RobustLoss::kCauchy}, {"huber", estimator::RobustLoss::kHuber}, {"none", estimator::RobustLoss::kNone}};
  const std::pair<const char*, estimator::OdometryNoise> noises[] = {
      {"propagated", estimator::OdometryNoise::kPropagated}, {"paper", estimator::OdometryNoise::kPaperTenPercent}};
  const std::pair<const char*, estimator::SpeedometerRounding> roundings[] = {
      {"truncate", estimator::SpeedometerRounding::kTruncate}, {"round", estimator::SpeedometerRounding::kRound}};
  for (Status st : {pick("filter.kind", c.filter_kind, kinds, &e.rate_filter),
                    pick("filter.bias_adaptation", c.bias_adaptation, adapts, &e.bias_adaptation),
                    pick("localization.gnss_loss", c.gnss_loss, losses, &e.localization.graph.gnss_loss),
                    pick("localization.odometry_noise", c.odometry_noise, noises, &e.localization.odometry.noise),
                    pick("bias.method", c.bias_method, methods, &e.bias_method),
                    pick("heading.source", c.heading_source, headings, &e.heading),
                    pick("speedometer.rounding", c.speedometer_rounding, roundings, &e.fusion.rounding)}) {
    if (!st.ok()) return MakeError(st.message());
  }
  if (Status s = c.Check(); !s.ok()) return MakeError(source_name + ": " + s.message());
  return c;
}

Expected<ServiceConfig> ParseConfig(std::string_view toml_text, const std::string& source_name) {
  auto c = ParseConfigText(toml_text, source_name);
  if (!c) return MakeError(ErrorKind::kConfig, c.error());
  return c;
}

Expected<ServiceConfig> LoadConfig(const std::filesystem::path& path) {
  std::ifstream in(path);
  if (!in) return MakeError("cannot read config " + path.string());
  std::stringstream ss;
  ss << in.rdbuf();
  return ParseConfig(ss.str(), path.string());
}

}  // namespace rimodo::service
