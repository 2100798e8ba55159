#include "sim/recording.h"

#include <GeographicLib/LocalCartesian.hpp>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <random>

#include "can/candump_log.h"
#include "sim/frame_log.h"
#include "can/message_codec.h"
#include "sim/vehicle_simulator.h"

namespace rimodo::sim {

namespace {

constexpr double kGravity = 9.80665;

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
  const SensorOptions& so = options.sensors;
  can::MessageCodec codec(rimodo_dbc);
  can::MessageCodec vehicle_codec(vehicle_dbc);
  FrameLog log(options.epoch_s);
  RecordingSummary summary;
  summary.duration_s = truth.duration_s();
  summary.distance_m = truth.states().back().distance_m;
  auto stamp = [&](double t_s) { return log.Stamp(t_s); };
  auto push = [&](double t_s, const Expected<can::Frame>& f) { return log.Push(t_s, f); };

  // Wheel gyros and accelerometers. Per wheel and seed: the true rolling radius, turn-on bias,
  // scale error and misalignment; then per sample a bias random walk, white noise and saturation.
  const char* gyro_msgs[2] = {"WHEEL_GYRO_L", "WHEEL_GYRO_R"};
  const char* accel_msgs[2] = {"WHEEL_ACCEL_L", "WHEEL_ACCEL_R"};
  const double noise_std = so.gyro.noise_std_radps();
  std::vector<double> bias_trace[2];  // gyro z bias at every sample, for truth.csv
  std::vector<double> bias_t[2];
  double true_radius[2];
  for (int w = 0; w < 2; ++w) {
    std::mt19937_64 rng(StreamSeed(options.seed, 10 + w));
    std::normal_distribution<double> unit(0.0, 1.0);
    std::uniform_real_distribution<double> uni(0.0, 1.0);
    auto sym = [&](double max) { return max * (2.0 * uni(rng) - 1.0); };
    double bias[3];
    for (double& b : bias) b = sym(so.gyro.turn_on_bias_max_radps);
    const double scale = 1.0 + sym(so.gyro.scale_error_max);
    const double misalign = sym(so.gyro.misalignment_max_rad);  // axle axis tilted towards the car's z
    true_radius[w] = scenario.wheel_radius_m * (1.0 + sym(so.wheels.radius_error_max));
    (w == 0 ? summary.true_bias_left_radps : summary.true_bias_right_radps) = bias[2];
    (w == 0 ? summary.true_radius_left_m : summary.true_radius_right_m) = true_radius[w];
    (w == 0 ? summary.gyro_scale_left : summary.gyro_scale_right) = scale;
    const double period = 1.0 / so.gyro.rate_hz;
    const double phase = w == 0 ? 0.0 : 0.37 * period;  // the two sensors are not synchronised
    double wheel_angle = uni(rng) * 2.0 * M_PI;
    double prev_t = 0.0;
    uint32_t sample = 0;
    for (double t = phase; t <= truth.duration_s(); t = phase + (++sample) * period) {
      const TruthState& st = truth.At(t);
      const double v_ground = w == 0 ? st.left_mps : st.right_mps;
      // Longitudinal slip: the wheel turns a little faster than the ground under traction.
      const double slip = so.wheels.slip_per_mps2 * st.accel_mps2;
      const double omega = v_ground * (1.0 + slip) / true_radius[w];  // spin about the axle, + forward
      wheel_angle += omega * (t - prev_t);
      prev_t = t;
      for (double& b : bias) b += so.gyro.bias_walk_radps_sqrt_s * std::sqrt(period) * unit(rng);
      bias_trace[w].push_back(bias[2]);
      bias_t[w].push_back(t);
      // Sensor axes: z out of the wheel (left: +y of the car, right: -y), x/y in the rim plane and
      // rotating with it; the car's yaw rate appears on x/y rotated by the wheel angle.
      const double axle_sign = w == 0 ? 1.0 : -1.0;
      double g[3] = {st.yaw_rate_radps * std::cos(wheel_angle), -st.yaw_rate_radps * std::sin(wheel_angle),
                     scale * axle_sign * omega + misalign * st.yaw_rate_radps};
      bool saturated = false;
      for (int i = 0; i < 3; ++i) {
        g[i] += bias[i] + noise_std * unit(rng);
        g[i] = std::round(g[i] / so.gyro.lsb_radps) * so.gyro.lsb_radps;  // the sensor's own LSB
        if (std::abs(g[i]) >= so.gyro.full_scale_radps) {
          g[i] = std::copysign(so.gyro.full_scale_radps, g[i]);
          saturated = true;
        }
      }
      const double jitter = so.gyro.timing_jitter_s * (uni(rng) - 0.5);
      if (uni(rng) < so.gyro.loss_probability) {
        ++summary.gyro_samples_lost;
        continue;  // lost on the radio link: the gateway sends nothing, SAMPLE_COUNTER jumps
      }
      const double counter = static_cast<double>(sample % 8);
      Status s = push(t + jitter, codec.Encode(gyro_msgs[w], {{"GYRO_X", g[0]}, {"GYRO_Y", g[1]}, {"GYRO_Z", g[2]},
                                                              {"SAMPLE_COUNTER", counter}, {"SATURATED", saturated ? 1.0 : 0.0}},
                                               {dbc::RangePolicy::kClamp}));
      if (!s.ok()) return MakeError(s.message());
      if (sample % static_cast<uint32_t>(so.gyro.accel_every) != 0) continue;
      // Accelerometer at sensor_radius from the axle: centripetal and tangential terms plus gravity
      // rotating with the wheel, saturating at +-16 g.
      const double rs = so.gyro.sensor_radius_m;
      const double fs = so.gyro.accel_full_scale_mps2;
      auto clamp_fs = [&](double a) { return std::clamp(a, -fs, fs); };
      const double ax = clamp_fs(-omega * omega * rs + kGravity * std::sin(wheel_angle) + so.gyro.accel_noise_mps2 * unit(rng));
      const double ay = clamp_fs(st.accel_mps2 / true_radius[w] * rs + kGravity * std::cos(wheel_angle) +
                                 so.gyro.accel_noise_mps2 * unit(rng));
      const double az = clamp_fs(so.gyro.accel_noise_mps2 * unit(rng));
      s = push(t + jitter + 50e-6, codec.Encode(accel_msgs[w], {{"ACC_X", ax}, {"ACC_Y", ay}, {"ACC_Z", az},
                                                               {"SAMPLE_COUNTER", counter}},
                                                {dbc::RangePolicy::kClamp}));
      if (!s.ok()) return MakeError(s.message());
    }
  }

  // Speedometer: the car's reading of a delayed speed, scaled high, truncated (or rounded) to whole
  // km/h, 0 below 1 km/h, never negative.
  {
    std::mt19937_64 rng(StreamSeed(options.seed, 40));
    std::uniform_real_distribution<double> uni(0.0, 1.0);
    const SpeedometerModel& m = so.speedometer;
    const double scale = m.scale_min + (m.scale_max - m.scale_min) * uni(rng);
    const double delay = m.delay_min_s + (m.delay_max_s - m.delay_min_s) * uni(rng);
    summary.speedometer_scale = scale;
    summary.speedometer_delay_s = delay;
    const double period = 1.0 / m.rate_hz;
    for (uint32_t k = 0;; ++k) {
      const double t = 0.003 + k * period;
      if (t > truth.duration_s()) break;
      const double kph = SpeedometerKph(m, truth.At(std::max(0.0, t - delay)).speed_mps, scale);
      Status s = push(t, vehicle_codec.Encode(options.speedometer_message, {{options.speedometer_signal, kph}}));
      if (!s.ok()) return MakeError(s.message());
    }
  }

  // GNSS: truth plus a correlated error, multipath jumps and outages, as WGS84 about the scenario's
  // origin; GNSS_STATUS right after each fix, then its Doppler velocity (GNSS_VEL).
  {
    const GnssModel& m = so.gnss;
    GnssErrorProcess error(m, options.seed);
    GnssVelocityNoise velocity(m, options.seed);
    GeographicLib::LocalCartesian local(scenario.origin_lat_deg, scenario.origin_lon_deg, 0.0);
    const double period = 1.0 / m.rate_hz;
    for (uint32_t k = 0;; ++k) {
      const double t = 0.011 + k * period;
      if (t > truth.duration_s()) break;
      const TruthState& st = truth.At(t);
      const auto e = error.Step(t, period);
      if (!e) continue;  // an outage: the receiver sends nothing
      double lat, lon, h;
      local.Reverse(st.x_m + e->first, st.y_m + e->second, 0.0, lat, lon, h);
      Status s = push(t, codec.Encode("GNSS_FIX", {{"LAT_DEG", lat}, {"LON_DEG", lon}}));
      if (!s.ok()) return MakeError(s.message());
      s = push(t + 0.0005, codec.Encode("GNSS_STATUS", {{"FIX_TYPE", 3.0},
                                                        {"NUM_SATS", static_cast<double>(m.num_sats)},
                                                        {"H_ACC_M", m.reported_h_acc_m}}));
      if (!s.ok()) return MakeError(s.message());
      if (m.velocity) {
        const auto [speed, course_deg] = velocity.Step(st.speed_mps, st.yaw_rad);
        s = push(t + 0.001, codec.Encode("GNSS_VEL", {{"SPEED_MPS", speed}, {"COURSE_DEG", course_deg},
                                                     {"S_ACC_MPS", m.reported_speed_acc_mps}}));
        if (!s.ok()) return MakeError(s.message());
      }
    }
    summary.gnss_multipath_events = error.multipath_events();
    summary.gnss_outages = error.outages();
  }

  // Compass: heading clockwise from north, with a per-seed bias and white noise.
  {
    std::mt19937_64 rng(StreamSeed(options.seed, 30));
    std::normal_distribution<double> unit(0.0, 1.0);
    std::uniform_real_distribution<double> uni(0.0, 1.0);
    const double bias_deg = so.compass.bias_max_deg * (2.0 * uni(rng) - 1.0);
    summary.compass_bias_deg = bias_deg;
    const double period = 1.0 / so.compass.rate_hz;
    for (uint32_t k = 0;; ++k) {
      const double t = 0.007 + k * period;
      if (t > truth.duration_s()) break;
      const TruthState& st = truth.At(t);
      double heading_deg = 90.0 - st.yaw_rad * 180.0 / M_PI + bias_deg + so.compass.noise_std_deg * unit(rng);
      heading_deg = std::fmod(heading_deg, 360.0);
      if (heading_deg < 0.0) heading_deg += 360.0;
      heading_deg = std::min(heading_deg, 359.99);
      Status s = push(t, codec.Encode("INS_HEADING", {{"YAW_DEG", heading_deg}, {"YAW_ACC_DEG", so.compass.reported_acc_deg}}));
      if (!s.ok()) return MakeError(s.message());
    }
  }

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
      while (bias_i[w] + 1 < bias_t[w].size() && bias_t[w][bias_i[w] + 1] <= t) ++bias_i[w];
    }
    double lat, lon, h;
    enu.Reverse(st.x_m, st.y_m, 0.0, lat, lon, h);
    std::snprintf(line, sizeof(line), "%lld.%06lld,%.4f,%.4f,%.5f,%.4f,%.4f,%.4f,%.5f,%.6f,%.6f,%.5f,%.5f,%.9f,%.9f\n",
                  static_cast<long long>(stamp(t) / 1'000'000'000LL),
                  static_cast<long long>((stamp(t) % 1'000'000'000LL) / 1000), st.x_m, st.y_m, WrapPi(st.yaw_rad),
                  st.speed_mps, st.left_mps, st.right_mps, st.yaw_rate_radps,
                  bias_trace[0].empty() ? 0.0 : bias_trace[0][bias_i[0]],
                  bias_trace[1].empty() ? 0.0 : bias_trace[1][bias_i[1]], true_radius[0], true_radius[1], lat, lon);
    csv << line;
  }
  csv.flush();
  if (!csv) return MakeError("write error on " + (dir / "truth.csv").string());
  return summary;
}

}  // namespace rimodo::sim
