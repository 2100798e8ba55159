#include <spdlog/spdlog.h>

#include "dbc/database.h"
#include "service/builtin_dbc.h"
#include "service/commands.h"
#include "sim/recording.h"
#include "sim/scenario.h"
#include "sim/wid_import.h"

namespace rimodo::service {

int RunSim(const std::string& scenario_name, const std::filesystem::path& out_dir, uint64_t seed,
           const std::string& iface, double gyro_rate_hz, int accel_every) {
  auto scenario = sim::FindScenario(scenario_name);
  if (!scenario) {
    spdlog::error("{}", scenario.error());
    return 2;
  }
  auto rimodo_dbc = dbc::Database::LoadString(BuiltinRimodoDbc(), "builtin:rimodo.dbc");
  auto vehicle_dbc = dbc::Database::LoadString(BuiltinVehicleDbc(), "builtin:e2o_dbw.dbc");
  if (!rimodo_dbc || !vehicle_dbc) {
    spdlog::error("built-in DBC: {}", !rimodo_dbc ? rimodo_dbc.error() : vehicle_dbc.error());
    return 1;
  }
  sim::RecordingOptions options;
  options.seed = seed;
  options.iface = iface;
  if (gyro_rate_hz > 0.0) options.sensors.gyro.rate_hz = gyro_rate_hz;
  options.sensors.gyro.accel_every = accel_every;
  auto summary = sim::WriteRecording(*scenario, options, *rimodo_dbc, *vehicle_dbc, out_dir);
  if (!summary) {
    spdlog::error("{}", summary.error());
    return 1;
  }
  spdlog::info("sim {}: {} (seed {}): {:.1f} s, {:.1f} m, {} frames ({} gyro samples lost) -> {}/input.log, {}/truth.csv",
               scenario->name, scenario->description, seed, summary->duration_s, summary->distance_m, summary->frames,
               summary->gyro_samples_lost, out_dir.string(), out_dir.string());
  return 0;
}

int RunSimFromWid(const std::filesystem::path& trial_dir, const std::filesystem::path& out_dir, uint64_t seed,
                  const std::string& iface) {
  auto rimodo_dbc = dbc::Database::LoadString(BuiltinRimodoDbc(), "builtin:rimodo.dbc");
  auto vehicle_dbc = dbc::Database::LoadString(BuiltinVehicleDbc(), "builtin:e2o_dbw.dbc");
  if (!rimodo_dbc || !vehicle_dbc) {
    spdlog::error("built-in DBC: {}", !rimodo_dbc ? rimodo_dbc.error() : vehicle_dbc.error());
    return 1;
  }
  sim::WidImportOptions options;
  options.seed = seed;
  options.iface = iface;
  auto summary = sim::ImportWid(trial_dir, options, *rimodo_dbc, *vehicle_dbc, out_dir);
  if (!summary) {
    spdlog::error("{}", summary.error());
    return 1;
  }
  spdlog::info("sim --from-wid {} (seed {}): {:.1f} s, {:.1f} m (RTK), {} frames; {} wheel samples, {} left out "
               "(corrupt or lost); speedometer x{:.4f} {:.0f} ms late; {} GNSS fixes ({} multipath, {} outages) -> "
               "{}/input.log, truth.csv, rimodo.toml",
               trial_dir.string(), seed, summary->duration_s, summary->distance_m, summary->frames, summary->samples,
               summary->samples_left_out, summary->speedometer_scale, summary->speedometer_delay_s * 1e3,
               summary->fixes, summary->gnss_multipath_events, summary->gnss_outages, out_dir.string());
  return 0;
}

}  // namespace rimodo::service
