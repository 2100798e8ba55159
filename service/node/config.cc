#include "service/node/config.h"

#include <toml++/toml.h>

#include <sys/stat.h>

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <set>
#include <sstream>
#include <variant>

#include "dbc/secoc.h"
#include "service/node/config_keys.h"

namespace rimodo::service {

namespace {

// Reads typed values out of a TOML table, remembering which keys were used so that the rest can be
// reported as unknown.
class Reader {
 public:
  Reader(const toml::table& root, std::string source) : root_(root), source_(std::move(source)) {}

  // Reads one key of the table into its field (a key absent from the file keeps the default),
  // checking its type and its range.
  void Read(const ConfigKey& k, ServiceConfig& c) {
    const std::string full(k.key);
    used_.insert(full);
    const toml::node* node = root_.at_path(full).node();
    const FieldRef field = k.ref(c);
    if (k.degrees) {
      // Written in degrees, held in radians (an absent key goes through the same conversion).
      double* rad = std::get<double*>(field);
      double deg = *rad * 180.0 / M_PI;
      if (node != nullptr) {
        if (auto v = node->value<double>()) {
          if (!InRange(k, *v, *node)) return;
          deg = *v;
        } else {
          return Fail(full, "a number", *node);
        }
      }
      *rad = deg * M_PI / 180.0;
      return;
    }
    if (node == nullptr) return;
    std::visit([&](auto* out) { Get(k, *node, out); }, field);
  }

  // Every key in the file that no Read() asked for.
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
  void Get(const ConfigKey& k, const toml::node& node, bool* out) {
    if (auto v = node.value<bool>()) *out = *v; else Fail(std::string(k.key), "true or false", node);
  }
  void Get(const ConfigKey& k, const toml::node& node, double* out) {
    if (auto v = node.value<double>()) {
      if (InRange(k, *v, node)) *out = *v;
    } else {
      Fail(std::string(k.key), "a number", node);
    }
  }
  template <typename Int>
  void Get(const ConfigKey& k, const toml::node& node, Int* out) {
    if (auto v = node.value<int64_t>()) {
      if (InRange(k, static_cast<double>(*v), node)) *out = static_cast<Int>(*v);
    } else {
      Fail(std::string(k.key), "an integer", node);
    }
  }
  void Get(const ConfigKey& k, const toml::node& node, std::vector<double>* out) {
    const std::string full(k.key);
    const toml::array* arr = node.as_array();
    if (arr == nullptr) return Fail(full, "an array of numbers", node);
    std::vector<double> values;
    for (const auto& el : *arr) {
      auto v = el.value<double>();
      if (!v) return Fail(full, "an array of numbers", el);
      if (!InRange(k, *v, el, true)) return;
      values.push_back(*v);
    }
    *out = std::move(values);
  }
  void Get(const ConfigKey& k, const toml::node& node, std::string* out) {
    auto v = node.value<std::string>();
    if (!v) return Fail(std::string(k.key), "a string", node);
    if (!k.choices.empty() && !IsChoice(*v, k.choices)) {
      return Error(node, std::string(k.key) + ": '" + *v + "' is not one of " + std::string(k.choices));
    }
    *out = *v;
  }
  void Get(const ConfigKey& k, const toml::node& node, std::vector<std::string>* out) {
    const std::string full(k.key);
    const toml::array* arr = node.as_array();
    if (arr == nullptr) return Fail(full, "an array of strings", node);
    out->clear();
    for (const auto& el : *arr) {
      if (auto v = el.value<std::string>()) out->push_back(*v); else return Fail(full, "an array of strings", el);
    }
  }
  static bool IsChoice(const std::string& value, std::string_view choices) {
    while (!choices.empty()) {
      const size_t comma = choices.find(", ");
      if (choices.substr(0, comma) == value) return true;
      choices = comma == std::string_view::npos ? std::string_view() : choices.substr(comma + 2);
    }
    return false;
  }
  bool InRange(const ConfigKey& k, double v, const toml::node& node, bool element = false) {
    if (k.range.Contains(v)) return true;
    std::ostringstream os;
    os.precision(15);
    os << k.key << ": " << (element ? "each value " : "") << "must be " << k.range.ToString();
    const bool bounded = k.range.sign || std::isfinite(k.range.min) || std::isfinite(k.range.max);
    if (bounded && !k.unit.empty()) os << " " << k.unit;
    os << ", got " << v;
    Error(node, os.str());
    return false;
  }
  void Error(const toml::node& node, const std::string& what) {
    if (!error_.empty()) return;
    std::ostringstream os;
    os << source_ << ":" << node.source().begin.line << ": " << what;
    error_ = os.str();
  }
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
  if (yaw_rate_message.empty()) return MakeError("vehicle.yaw_rate_message: must not be empty");
  if (yaw_rate_signal.empty()) return MakeError("vehicle.yaw_rate_signal: must not be empty");
  if (!(yaw_rate_scale > 1e-6 && yaw_rate_scale < 10.0)) {
    return MakeError("vehicle.yaw_rate_scale: must be in (1e-06, 10) rad/s per signal unit, got " + std::to_string(yaw_rate_scale));
  }
  if (yaw_rate_sign != 1 && yaw_rate_sign != -1) return MakeError("vehicle.yaw_rate_sign: must be 1 or -1, got " + std::to_string(yaw_rate_sign));
  for (auto [v, name] : {std::pair{speed_rate_hz, "output.speed_rate_hz"}, {pose_rate_hz, "output.pose_rate_hz"},
                         {status_rate_hz, "output.status_rate_hz"}}) {
    if (!(v >= 0.1 && v <= 1000.0)) return MakeError(std::string(name) + ": must be 0.1..1000 Hz, got " + std::to_string(v));
  }
  // Safety bounds: beyond them a stale or corrupt input is never flagged (detection disabled).
  if (!(timeout_periods >= 1.0 && timeout_periods <= 100.0)) return MakeError("health.timeout_periods: must be 1..100");
  if (max_bad_frames < 1 || max_bad_frames > 100) return MakeError("health.max_bad_frames: must be 1..100");
  if (Status s = HealthOptions().Check(); !s.ok()) return s;
  static const std::set<std::string> levels{"trace", "debug", "info", "warn", "error", "off"};
  if (!levels.count(log_level)) return MakeError("log.level: must be one of trace, debug, info, warn, error, off");
  if (control_speed_source != "rimodo" && control_speed_source != "speedometer") {
    return MakeError("control.speed_source: '" + control_speed_source + "' is not one of rimodo, speedometer");
  }
  if (!(control_rate_hz >= 1.0 && control_rate_hz <= 1000.0)) return MakeError("control.rate_hz: must be 1..1000");
  if (control_pose_frame != "odom" && control_pose_frame != "map") {
    return MakeError("control.pose_frame: '" + control_pose_frame + "' is not one of odom, map");
  }
  if (control_path_frame != "map" && control_path_frame != "start") {
    return MakeError("control.path_frame: '" + control_path_frame + "' is not one of map, start");
  }
  if (Status s = control_anchor.Check(); !s.ok()) return s;
  if (Status s = control.Check(); !s.ok()) return s;
  if (security_require && security_key_file.empty()) {
    return MakeError("security.require: needs security.key_file (no key, nothing can be authenticated)");
  }
  return estimator.Check();
}

Expected<std::optional<std::array<uint8_t, 16>>> LoadSecOcKey(const std::string& key_file,
                                                                const std::filesystem::path& config_dir) {
  using Key = std::optional<std::array<uint8_t, 16>>;
  if (key_file.empty()) return Key();
  if (key_file == "demo") return Key(dbc::kDemoSecOcKey);
  std::filesystem::path path;
  if (key_file.rfind("credential:", 0) == 0) {
    const char* dir = std::getenv("CREDENTIALS_DIRECTORY");
    if (dir == nullptr) {
      return MakeError(ErrorKind::kConfig, "security.key_file: '" + key_file +
                                               "' names a systemd credential but CREDENTIALS_DIRECTORY is not set "
                                               "(LoadCredential= in the unit)");
    }
    path = std::filesystem::path(dir) / key_file.substr(11);
  } else {
    path = std::filesystem::path(key_file);
    if (path.is_relative()) path = config_dir / path;
  }
  struct stat st {};
  if (::stat(path.c_str(), &st) != 0) {
    return MakeError(ErrorKind::kConfig, "security.key_file: cannot read " + path.string() + ": " + std::strerror(errno));
  }
  if (!S_ISREG(st.st_mode)) return MakeError(ErrorKind::kConfig, "security.key_file: " + path.string() + " is not a file");
  if ((st.st_mode & 077) != 0) {
    char mode[8];
    std::snprintf(mode, sizeof mode, "%04o", static_cast<unsigned>(st.st_mode & 07777));
    return MakeError(ErrorKind::kConfig, "security.key_file: " + path.string() + " has mode " + mode +
                                             ": others may read the key (chmod 600 it)");
  }
  std::ifstream in(path);
  std::stringstream text;
  text << in.rdbuf();
  if (!in && !in.eof()) return MakeError(ErrorKind::kConfig, "security.key_file: cannot read " + path.string());
  auto key = dbc::ParseSecOcKey(text.str().substr(0, 256));
  if (!key) return MakeError(ErrorKind::kConfig, "security.key_file: " + path.string() + ": " + key.error());
  return Key(*key);
}

// ParseConfig without the error's kind: every error it returns is the config's (ParseConfig says so).
static Expected<ServiceConfig> ParseConfigText(std::string_view toml_text, const std::string& source_name) {
  // Debian's toml++ 3.2.0 reaches TOML_UNREACHABLE (undefined behaviour; found by config_fuzzer)
  // in its whitespace check on code points U+00A1..U+049A, such as 'Æ' after a key. rimodo's
  // keys, names and paths are ASCII: any other byte is refused before toml++ sees it.
  for (size_t i = 0, line = 1; i < toml_text.size(); ++i) {
    const auto c = static_cast<unsigned char>(toml_text[i]);
    if (c == '\n') ++line;
    if (c >= 0x80) {
      return MakeError(source_name + ":" + std::to_string(line) +
                       ": a non-ASCII character; the config is ASCII (write it as \\uXXXX in a string)");
    }
  }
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
  for (const ConfigKey& key : ConfigKeys()) r.Read(key, c);
  // Fields set from another's key.
  auto& e = c.estimator;
  e.fusion.speedometer_timeout_s = e.speedometer_timeout_s;
  control::ControlLoop::Options& k = c.control;
  k.gate.max_steer_rad = k.trajectory.max_steer_rad;
  k.gate.max_steer_rate_radps = k.trajectory.max_steer_rate_radps;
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
      {"wheels", HeadingSource::kWheels}, {"compass", HeadingSource::kCompass}, {"wheel_gyro", HeadingSource::kWheelGyro},
      {"yaw_rate", HeadingSource::kYawRate}, {"fused", HeadingSource::kFused}};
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
  auto config = ParseConfig(ss.str(), path.string());
  if (!config) return config;
  auto key = LoadSecOcKey(config->security_key_file, path.parent_path());
  if (!key) return MakeError(ErrorKind::kConfig, path.string() + ": " + key.error());
  config->security_key = *key;
  return config;
}

}  // namespace rimodo::service
