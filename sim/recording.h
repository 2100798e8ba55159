// Records a simulated drive as the sensors would put it on CAN: DIR/input.log (candump -L) and
// DIR/truth.csv at 100 Hz, t_s on the log's clock: t_s,x_m,y_m,yaw_rad,speed_mps,left_mps,right_mps,
// yaw_rate_radps,bias_l_radps,bias_r_radps,radius_l_m,radius_r_m,lat_deg,lon_deg (the wheel gyros'
// true z bias and the wheels' true rolling radii, which rimodo never reads; the truth point in WGS84).
// x_m, y_m, yaw_rad are ENU about the scenario's origin (GeographicLib::LocalCartesian at height 0);
// lat_deg, lon_deg are that point through LocalCartesian::Reverse, as the GNSS model makes its fixes.
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>

#include "can/messages/messages.h"
#include "common/expected.h"
#include "dbc/database.h"
#include "sim/scenario.h"
#include "sim/sensor_models.h"

namespace rimodo::sim {

struct RecordingOptions {
  uint64_t seed = 1;
  std::string iface = "can0";            // interface name written in the log
  int64_t epoch_s = 1'700'000'000;       // log clock at the scenario's t = 0
  SensorOptions sensors;
  // Names in the vehicle's DBC of the speedometer.
  std::string speedometer_message = messages::kDefaultSpeedometerMessage;
  std::string speedometer_signal = messages::kDefaultSpeedometerSignal;
};

struct RecordingSummary {
  uint64_t frames = 0;
  uint64_t gyro_samples_lost = 0;
  double duration_s = 0.0;
  double distance_m = 0.0;
  // The true per-wheel gyro z bias drawn for this seed (for reports; rimodo never reads it).
  double true_bias_left_radps = 0.0;
  double true_bias_right_radps = 0.0;
  double true_radius_left_m = 0.0;
  double true_radius_right_m = 0.0;
  double gyro_scale_left = 1.0;   // the gyros' scale factors: rimodo sees radius / scale
  double gyro_scale_right = 1.0;
  double speedometer_scale = 1.0;
  double speedometer_delay_s = 0.0;
  double compass_bias_deg = 0.0;
  uint64_t gnss_multipath_events = 0;
  uint64_t gnss_outages = 0;
};

// Writes input.log, truth.csv and rimodo.toml (WriteScenarioConfig) into `dir` (created if needed).
Expected<RecordingSummary> WriteRecording(const Scenario& scenario, const RecordingOptions& options,
                                          const dbc::Database& rimodo_dbc, const dbc::Database& vehicle_dbc,
                                          const std::filesystem::path& dir);

// DIR/rimodo.toml: the config for this scenario's car, so that `rimodo replay --config
// DIR/rimodo.toml DIR/input.log` is right the first time: its interface, the nominal wheel radius
// and track (never the per-seed true radii: rimodo finds them), the gyro rate, and for the e2o the
// GNSS bias prior the benchmarks use (tests/bench/e2o.toml). Every other key is the default.
Status WriteScenarioConfig(const Scenario& scenario, const RecordingOptions& options, const std::filesystem::path& path);

}  // namespace rimodo::sim
