// Imports one trial of WID (the Wheel Inertial Dataset: a Skoda Roomster with IMUs on its wheels
// and an RTK reference; ../shared/data/wid/README.md) into what rimodo consumes, as `rimodo sim`
// does for a scenario: DIR/input.log (candump -L, dbc/rimodo.dbc), DIR/truth.csv (the simulator's
// truth columns that the RTK reference gives: t_s,x_m,y_m,yaw_rad,speed_mps,lat_deg,lon_deg) and
// DIR/rimodo.toml (this car's config: the tyre's nominal radius, never the radii meta.json fitted).
//
// The rear wheels' hub sensors go out at their real sample instants; a sample the conversion marked
// corrupt (flag 1, interpolated) or lost (flag 2) is left out, not invented, so SAMPLE_COUNTER jumps
// there. What the dataset lacks is synthesised, seeded: the car's speedometer from the RTK speed
// (SpeedometerModel: a +1..+3 % scale, delayed, truncated to 1 km/h, 50 Hz) and a consumer GNSS from
// the RTK fix (GnssErrorProcess, the simulator's error model, at the fixes' 5 Hz).
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>

#include "can/messages/messages.h"
#include "common/expected.h"
#include "dbc/database.h"
#include "sim/sensor_models.h"

namespace rimodo::sim {

struct WidImportOptions {
  uint64_t seed = 1;
  std::string iface = "can0";
  int64_t epoch_s = 1'700'000'000;  // log clock at the trial's t_s = 0
  SpeedometerModel speedometer = [] {
    SpeedometerModel m;
    m.scale_min = 1.01;  // a car's speedometer reads 1-3 % high
    m.scale_max = 1.03;
    return m;
  }();
  GnssModel gnss;
  std::string speedometer_message = messages::kDefaultSpeedometerMessage;
  std::string speedometer_signal = messages::kDefaultSpeedometerSignal;
  // The car, from its specification (not from the dataset's fit): 185/60 R15 tyres, rear track.
  double nominal_radius_m = 0.30;
  double nominal_track_m = 1.46;
  // The ESC's yaw rate on CAN lags the sensor by this much (filtering and the bus cycle).
  double yaw_rate_latency_s = 0.02;
};

struct WidImportSummary {
  double duration_s = 0.0;
  double distance_m = 0.0;          // the RTK path
  uint64_t frames = 0;
  uint64_t samples = 0;             // wheel rows
  uint64_t samples_left_out = 0;    // per wheel: corrupt or lost (flag 1 or 2), summed
  uint64_t fixes = 0;
  uint64_t yaw_rate_frames = 0;     // from body.csv, when the trial has one
  double speedometer_scale = 1.0;
  double speedometer_delay_s = 0.0;
  uint64_t gnss_multipath_events = 0;
  uint64_t gnss_outages = 0;
};

Expected<WidImportSummary> ImportWid(const std::filesystem::path& trial_dir, const WidImportOptions& options,
                                     const dbc::Database& rimodo_dbc, const dbc::Database& vehicle_dbc,
                                     const std::filesystem::path& out_dir);

}  // namespace rimodo::sim
