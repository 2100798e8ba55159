// rimodo's configuration: one TOML file (see deploy/rimodo.toml, every key commented). Loaded and
// checked once at start-up; an error names the file and the key. The keys, the fields they set,
// their units and ranges are one table: config_keys.h.
#pragma once

#include <array>
#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "can/input_monitor.h"
#include "can/messages/messages.h"
#include "common/expected.h"
#include "control/control_loop.h"
#include "control/path_anchor.h"
#include "estimator/odometry_estimator.h"

namespace rimodo::service {

struct ServiceConfig {
  // [can]
  std::vector<std::string> interfaces{"can0"};
  std::string output_interface = "can0";
  size_t send_queue_capacity = 256;
  int receive_buffer_bytes = 1 << 20;
  bool hardware_timestamps = false;  // the controller's receive stamp where the driver gives one
  int link_check_ms = 200;           // how often each interface's state is polled
  int reopen_backoff_max_ms = 5000;  // a deleted interface is retried every 100 ms doubling to this
  // [dbc]: empty = the copy built into the binary
  std::string rimodo_dbc;
  std::string vehicle_dbc;
  // [vehicle]
  std::string speedometer_message = messages::kDefaultSpeedometerMessage;
  std::string speedometer_signal = messages::kDefaultSpeedometerSignal;
  // The car's yaw-rate sensor (optional; used when the DBC has the message): its signal's value
  // times yaw_rate_scale times yaw_rate_sign is the yaw rate in rad/s, counter-clockwise positive
  // (the default: a signal in deg/s, counter-clockwise positive). Its resolution is the DBC's.
  std::string yaw_rate_message = messages::kDefaultYawRateMessage;
  std::string yaw_rate_signal = messages::kDefaultYawRateSignal;
  double yaw_rate_scale = M_PI / 180.0;
  int yaw_rate_sign = 1;
  // [output]
  double speed_rate_hz = 100.0;
  double pose_rate_hz = 50.0;
  double status_rate_hz = 10.0;
  // An output due goes out with the next input frame; if none comes within this delay (inputs
  // paused or stopped), the daemon's timer sends it.
  double max_output_delay_ms = 25.0;
  // [health]
  double timeout_periods = 10.0;   // an input is stale after this many of its cycle times
  double max_timeout_s = 0.3;      // ... or this long, the shorter (at least 1.5 cycle times)
  int max_bad_frames = 5;          // an input is invalid after this many bad CRCs / counters (net)
  int max_delta_counter = 2;       // E2E profile 1: the largest COUNTER gap used (2: one lost frame)
  int sync_frames = 2;             // frames in sequence that end a wrong COUNTER sequence
  // The [health] rules as the input monitor takes them (rimodo run and rimodo control).
  can::InputMonitorOptions HealthOptions() const {
    return {.timeout_periods = timeout_periods, .max_timeout_s = max_timeout_s, .max_bad_frames = max_bad_frames,
            .max_delta_counter = max_delta_counter, .sync_frames = sync_frames};
  }
  // [log]
  std::string log_level = "info";
  // [vehicle], [wheels.*], [sensor], [bias], [estimator]
  estimator::OdometryEstimator::Options estimator;

  // Enumerations as written in the file (checked and converted by ParseConfig).
  std::string filter_kind = "kalman";            // [filter] kind
  std::string bias_adaptation = "standstill";    // [filter] bias_adaptation
  std::string bias_method = "mean";              // [bias] method
  std::string heading_source = "wheel_gyro";     // [heading] source
  std::string speedometer_rounding = "truncate"; // [speedometer] rounding
  std::string gnss_loss = "cauchy";              // [localization] gnss_loss
  std::string odometry_noise = "propagated";     // [localization] odometry_noise
  // [localization] solver_thread: `rimodo run` solves the fixed-lag smoother on its own thread
  // (replay always solves inline, so it stays deterministic).
  bool solver_thread = true;

  // [control], [cruise], [longitudinal], [trajectory]: `rimodo control`, the controllers' daemon.
  control::ControlLoop::Options control;
  std::string control_speed_source = "rimodo";  // [control] speed_source: rimodo or speedometer
  std::string control_path_csv;                 // [control] path_csv: waypoints x_m,y_m in rimodo's frame; "" = no steering
  double control_rate_hz = 50.0;                // [control] rate_hz
  std::string control_pose_frame = "odom";      // [control] pose_frame: odom (RIMODO_ODOM) or map (RIMODO_POSE)
  std::string control_path_frame = "map";       // [control] path_frame: an x_m,y_m path's frame: map or start
  control::PathAnchor::Options control_anchor;  // [control] reanchor_*: a map path's anchoring in odom

  // [security]: SecOC (dbc/secoc.h) on the messages rimodo.dbc marks SecOC = 1.
  //   key_file: "" no key (outputs not signed, authenticators ignored); "demo" the public demo
  //   key the simulator signs with (benches and demos only: a warning); "credential:NAME" the
  //   file NAME in $CREDENTIALS_DIRECTORY (systemd LoadCredential=); else a file of 32 hex digits
  //   that only its owner may read (mode 0600 or 0400), relative to the config's directory.
  std::string security_key_file;
  bool security_require = false;  // drop frames of authenticated messages that are not authentic
  bool security_sign = true;      // with a key, sign rimodo's authenticated outputs
  std::string security_freshness_file;  // where `rimodo run` keeps its freshness across restarts ("" none)
  std::optional<std::array<uint8_t, 16>> security_key;  // loaded from security_key_file by LoadConfig

  std::filesystem::path source;  // the file it was loaded from ("" = defaults)

  // Every field, the estimator's and the controllers' options included; the error names the
  // config key (config_keys.h). ParseConfig calls it; so must anyone who fills one in code.
  Status Check() const;
};

// Loads and checks a config file. Unknown keys are errors (a typo must not silently fall back to a
// default).
Expected<ServiceConfig> LoadConfig(const std::filesystem::path& path);
Expected<ServiceConfig> ParseConfig(std::string_view toml_text, const std::string& source_name);
// security.key_file's key (ServiceConfig above): nullopt for "", the demo key for "demo", else
// the file's, refused if others may read it. Relative paths from `config_dir`.
Expected<std::optional<std::array<uint8_t, 16>>> LoadSecOcKey(const std::string& key_file,
                                                                const std::filesystem::path& config_dir);

}  // namespace rimodo::service
