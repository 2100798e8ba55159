#include "sim/recording.h"

#include <GeographicLib/LocalCartesian.hpp>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>

#include "can/candump_log.h"
#include "sim/frame_log.h"
#include "sim/sensor_suite.h"
#include "sim/vehicle_simulator.h"

namespace rimodo::sim {

namespace {

double WrapPi(double a) {
  a = std::fmod(a + M_PI, 2.0 * M_PI);
  if (a <= 0.0) a += 2.0 * M_PI;
  return a - M_PI;
}

}  // namespace

Expected<RecordingSummary> WriteRecording(const Scenario& scenario, const RecordingOptions& options,
                                          const dbc::Database& rimodo_dbc, const dbc::Database& vehicle_dbc,
                                          const std::filesystem::path& dir) {
  if (Status s = scenario.Check(); !s.ok()) return MakeError(s.message());
  if (Status s = options.sensors.Check(); !s.ok()) return MakeError(s.message());
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec) return MakeError("cannot create " + dir.string() + ": " + ec.message());

  const VehicleSimulator truth(scenario);
  SensorOptions so = options.sensors;
  if (scenario.rtk_receiver) so.gnss.rtk.enabled = true;  // the scenario's receiver
  FrameLog log(options.epoch_s);
  // Signed as the wheel gateway would (SecOC, the demo key): rimodo checks it with [security].
  if (Status s = log.SignWith(rimodo_dbc, dbc::kDemoSecOcKey); !s.ok()) return MakeError(s.message());
  RecordingSummary summary;
  summary.duration_s = truth.duration_s();
  summary.distance_m = truth.states().back().distance_m;
  auto stamp = [&](double t_s) { return log.Stamp(t_s); };
  auto push = [&](double t_s, const Expected<can::Frame>& f) { return log.Push(t_s, f); };

  // Every sensor, sample by sample over the whole drive (sensor_suite.h).
  SensorSuite::Options suite_options;
  suite_options.seed = options.seed;
  suite_options.sensors = so;
  suite_options.speedometer_message = options.speedometer_message;
  suite_options.speedometer_signal = options.speedometer_signal;
  suite_options.record_bias_trace = true;
  SensorSuite suite(scenario, suite_options, rimodo_dbc, vehicle_dbc);
  if (Status s = suite.Advance(truth.duration_s(), [&](double t) -> const TruthState& { return truth.At(t); }, push);
      !s.ok()) {
    return MakeError(s.message());
  }
  summary.true_bias_left_radps = suite.true_bias_radps(0);
  summary.true_bias_right_radps = suite.true_bias_radps(1);
  summary.true_radius_left_m = suite.true_radius_m(0);
  summary.true_radius_right_m = suite.true_radius_m(1);
  summary.gyro_scale_left = suite.gyro_scale(0);
  summary.gyro_scale_right = suite.gyro_scale(1);
  summary.speedometer_scale = suite.speedometer_scale();
  summary.speedometer_delay_s = suite.speedometer_delay_s();
  summary.compass_bias_deg = suite.compass_bias_deg();
  summary.gyro_samples_lost = suite.gyro_samples_lost();
  summary.gnss_multipath_events = suite.gnss_multipath_events();
  summary.gnss_outages = suite.gnss_outages();
  const std::vector<double>* bias_t[2] = {&suite.bias_trace_t(0), &suite.bias_trace_t(1)};
  const double true_radius[2] = {suite.true_radius_m(0), suite.true_radius_m(1)};

  if (Status s = log.Write(dir / "input.log", options.iface); !s.ok()) return MakeError(s.message());
  summary.frames = log.size();

  std::ofstream csv(dir / "truth.csv", std::ios::trunc);
  if (!csv) return MakeError("cannot create " + (dir / "truth.csv").string());
  csv << "t_s,x_m,y_m,yaw_rad,speed_mps,left_mps,right_mps,yaw_rate_radps,bias_l_radps,bias_r_radps,radius_l_m,"
         "radius_r_m,lat_deg,lon_deg\n";
  // The truth point on the Earth, through the same conversion the GNSS model uses, so that a frame
  // other than the scenario's ENU (rimodo's UTM local frame) can be scored against the truth.
  const GeographicLib::LocalCartesian enu(scenario.origin_lat_deg, scenario.origin_lon_deg, 0.0);
  size_t bias_i[2] = {0, 0};
  char line[320];
  for (int64_t k = 0; k * 0.01 <= truth.duration_s() + 1e-9; ++k) {
    const double t = static_cast<double>(k) * 0.01;
    const TruthState& st = truth.At(t);
    for (int w = 0; w < 2; ++w) {
      while (bias_i[w] + 1 < bias_t[w]->size() && (*bias_t[w])[bias_i[w] + 1] <= t) ++bias_i[w];
    }
    double lat, lon, h;
    enu.Reverse(st.x_m, st.y_m, 0.0, lat, lon, h);
    std::snprintf(line, sizeof(line), "%lld.%06lld,%.4f,%.4f,%.5f,%.4f,%.4f,%.4f,%.5f,%.6f,%.6f,%.5f,%.5f,%.9f,%.9f\n",
                  static_cast<long long>(stamp(t) / 1'000'000'000LL),
                  static_cast<long long>((stamp(t) % 1'000'000'000LL) / 1000), st.x_m, st.y_m, WrapPi(st.yaw_rad),
                  st.speed_mps, st.left_mps, st.right_mps, st.yaw_rate_radps,
                  suite.bias_trace(0).empty() ? 0.0 : suite.bias_trace(0)[bias_i[0]],
                  suite.bias_trace(1).empty() ? 0.0 : suite.bias_trace(1)[bias_i[1]], true_radius[0], true_radius[1], lat,
                  lon);
    csv << line;
  }
  csv.flush();
  if (!csv) return MakeError("write error on " + (dir / "truth.csv").string());
  if (Status s = WriteScenarioConfig(scenario, options, dir / "rimodo.toml"); !s.ok()) return MakeError(s.message());
  return summary;
}

Status WriteScenarioConfig(const Scenario& scenario, const RecordingOptions& options, const std::filesystem::path& path) {
  std::ofstream toml(path, std::ios::trunc);
  if (!toml) return MakeError("cannot create " + path.string());
  const bool e2o = scenario.vehicle == "e2o";
  char number[64];
  auto fmt = [&](double v) {
    std::snprintf(number, sizeof(number), "%.6g", v);
    return std::string(number);
  };
  toml << "# rimodo for the simulator's " << (e2o ? "Mahindra e2o" : "Clearpath Husky") << ", written by `rimodo sim --scenario "
       << scenario.name << "` (seed " << options.seed << ").\n"
       << "# Replay: rimodo replay --config rimodo.toml input.log -o out.log. Every key not here is\n"
       << "# deploy/rimodo.toml's default (it documents them all).\n\n"
       << "[can]\ninterfaces = [\"" << options.iface << "\"]\noutput_interface = \"" << options.iface << "\"\n\n"
       << "[vehicle]\ntrack_m = " << fmt(scenario.track_m) << "\n\n"
       << "# The nominal tyre radius: the true rolling radii differ per seed and rimodo finds them.\n"
       << "[wheels.left]\nradius_m = " << fmt(scenario.wheel_radius_m) << "\naxle_sign = 1\n\n"
       << "[wheels.right]\nradius_m = " << fmt(scenario.wheel_radius_m) << "\naxle_sign = -1\n\n"
       << "[sensor]\ngyro_rate_hz = " << fmt(options.sensors.gyro.rate_hz) << "\n";
  if (e2o) {
    // As tests/bench/e2o.toml, with which the README's e2o figures (e2o-rtk's too) were measured.
    toml << "\n# The simulated consumer receiver's slow error is 2-5 m (sim/sensor_models.h): its worst case.\n"
         << "[localization]\ngnss_bias_std_m = 5.0\n\n"
         << "# Its wheel gyros saturate above ~35 km/h and their x/y heading with them: the car's yaw-rate\n"
         << "# sensor's heading (the README's odom table: 0.24 % against 1.38 % of the distance).\n"
         << "[heading]\nsource = \"yaw_rate\"\n";
  }
  toml.flush();
  if (!toml) return MakeError("write error on " + path.string());
  return Status::Ok();
}

}  // namespace rimodo::sim
