#include "sim/sensor_suite.h"

#include <algorithm>
#include <cmath>

namespace rimodo::sim {
namespace {
constexpr double kGravity = 9.80665;
messages::Side SideOf(int w) { return w == 0 ? messages::Side::kLeft : messages::Side::kRight; }
}  // namespace

// The draws in the order the recorder always made them, per stream: a wheel's turn-on bias (x, y,
// z), scale, misalignment, radius, wheel angle; the speedometer's scale then delay; the compass's
// bias. Streams are independent, so interleaving the sensors in time changes no sample.
SensorSuite::SensorSuite(const Scenario& scenario, const Options& options, const dbc::Database& rimodo_dbc,
                         const dbc::Database& vehicle_dbc)
    : options_(options),
      frames_(rimodo_dbc, vehicle_dbc, options.speedometer_message, options.speedometer_signal),
      speedo_rng_(StreamSeed(options.seed, 40)),
      gnss_error_(options.sensors.gnss, options.seed),
      gnss_velocity_(options.sensors.gnss, options.seed),
      local_(scenario.origin_lat_deg, scenario.origin_lon_deg, 0.0),
      compass_rng_(StreamSeed(options.seed, 30)) {
  const SensorOptions& so = options_.sensors;
  for (int w = 0; w < 2; ++w) {
    Wheel& wh = wheels_[w];
    wh.rng.seed(StreamSeed(options.seed, 10 + static_cast<uint64_t>(w)));
    std::uniform_real_distribution<double> uni(0.0, 1.0);
    auto sym = [&](double max) { return max * (2.0 * uni(wh.rng) - 1.0); };
    for (double& b : wh.bias) b = sym(so.gyro.turn_on_bias_max_radps);
    wh.initial_bias_z = wh.bias[2];
    wh.scale = 1.0 + sym(so.gyro.scale_error_max);
    wh.misalign = sym(so.gyro.misalignment_max_rad);  // axle axis tilted towards the car's z
    wh.radius_m = scenario.wheel_radius_m * (1.0 + sym(so.wheels.radius_error_max));
    wh.period = 1.0 / so.gyro.rate_hz;
    wh.phase = w == 0 ? 0.0 : 0.37 * wh.period;  // the two sensors are not synchronised
    wh.wheel_angle = uni(wh.rng) * 2.0 * M_PI;
  }
  std::uniform_real_distribution<double> uni(0.0, 1.0);
  const SpeedometerModel& m = so.speedometer;
  speedo_scale_ = m.scale_min + (m.scale_max - m.scale_min) * uni(speedo_rng_);
  speedo_delay_s_ = m.delay_min_s + (m.delay_max_s - m.delay_min_s) * uni(speedo_rng_);
  compass_bias_deg_ = so.compass.bias_max_deg * (2.0 * uni(compass_rng_) - 1.0);
  // The yaw-rate sensor's own stream: its turn-on offset, then its scale.
  yaw_rate_.rng.seed(StreamSeed(options.seed, 50));
  const YawRateModel& y = so.yaw_rate;
  yaw_rate_.turn_on_bias_degps =
      std::clamp(y.turn_on_bias_std_degps * yaw_rate_.unit(yaw_rate_.rng), -y.offset_max_degps, y.offset_max_degps);
  yaw_rate_.bias_degps = yaw_rate_.turn_on_bias_degps;
  yaw_rate_.scale = 1.0 + y.scale_error_max * (2.0 * uni(yaw_rate_.rng) - 1.0);
}

// Per sample: a bias random walk, white noise, the sensor's LSB and saturation; lost on the radio
// link at the loss rate (then its accelerometer sample too).
Status SensorSuite::WheelSample(int w, const TruthState& st, double t, const Sink& sink) {
  const SensorOptions& so = options_.sensors;
  Wheel& wh = wheels_[w];
  std::normal_distribution<double>& unit = wh.unit;
  std::uniform_real_distribution<double> uni(0.0, 1.0);
  const double noise_std = so.gyro.noise_std_radps();
  const double v_ground = w == 0 ? st.left_mps : st.right_mps;
  // Longitudinal slip: the wheel turns a little faster than the ground under traction.
  const double slip = so.wheels.slip_per_mps2 * st.accel_mps2;
  const double omega = v_ground * (1.0 + slip) / wh.radius_m;  // spin about the axle, + forward
  wh.wheel_angle += omega * (t - wh.prev_t);
  wh.prev_t = t;
  for (double& b : wh.bias) b += so.gyro.bias_walk_radps_sqrt_s * std::sqrt(wh.period) * unit(wh.rng);
  if (options_.record_bias_trace) {
    wh.bias_trace.push_back(wh.bias[2]);
    wh.bias_t.push_back(t);
  }
  // Sensor axes: z out of the wheel (left: +y of the car, right: -y), x/y in the rim plane and
  // rotating with it; the car's yaw rate appears on x/y rotated by the wheel angle.
  const double axle_sign = w == 0 ? 1.0 : -1.0;
  double g[3] = {st.yaw_rate_radps * std::cos(wh.wheel_angle), -st.yaw_rate_radps * std::sin(wh.wheel_angle),
                 wh.scale * axle_sign * omega + wh.misalign * st.yaw_rate_radps};
  bool saturated = false;
  for (int i = 0; i < 3; ++i) {
    g[i] += wh.bias[static_cast<size_t>(i)] + noise_std * unit(wh.rng);
    g[i] = std::round(g[i] / so.gyro.lsb_radps) * so.gyro.lsb_radps;  // the sensor's own LSB
    if (std::abs(g[i]) >= so.gyro.full_scale_radps) {
      g[i] = std::copysign(so.gyro.full_scale_radps, g[i]);
      saturated = true;
    }
  }
  const double jitter = so.gyro.timing_jitter_s * (uni(wh.rng) - 0.5);
  if (uni(wh.rng) < so.gyro.loss_probability) {
    ++gyro_lost_;
    return Status::Ok();  // lost on the radio link: the gateway sends nothing, SAMPLE_COUNTER jumps
  }
  const int counter = static_cast<int>(wh.sample % 8);
  Status s = sink(t + jitter, frames_.Gyro({SideOf(w), g[0], g[1], g[2], counter, saturated}));
  if (!s.ok()) return s;
  if (wh.sample % static_cast<uint32_t>(so.gyro.accel_every) != 0) return Status::Ok();
  // Accelerometer at sensor_radius from the axle: centripetal and tangential terms plus gravity
  // rotating with the wheel, saturating at +-16 g.
  const double rs = so.gyro.sensor_radius_m;
  const double fs = so.gyro.accel_full_scale_mps2;
  auto clamp_fs = [&](double a) { return std::clamp(a, -fs, fs); };
  // In the sensor's axes the wheel turns by axle_sign * wheel_angle (the right gyro's z reads -omega).
  const double ax = clamp_fs(-omega * omega * rs + kGravity * std::sin(axle_sign * wh.wheel_angle) +
                             so.gyro.accel_noise_mps2 * unit(wh.rng));
  const double ay = clamp_fs(axle_sign * st.accel_mps2 / wh.radius_m * rs + kGravity * std::cos(axle_sign * wh.wheel_angle) +
                             so.gyro.accel_noise_mps2 * unit(wh.rng));
  const double az = clamp_fs(so.gyro.accel_noise_mps2 * unit(wh.rng));
  return sink(t + jitter + 50e-6, frames_.Accel({SideOf(w), ax, ay, az, counter}));
}

Status SensorSuite::Advance(double t_until, const TruthAt& truth, const Sink& sink) {
  const SensorOptions& so = options_.sensors;
  for (int w = 0; w < 2; ++w) {
    Wheel& wh = wheels_[w];
    for (double t = wh.phase + wh.sample * wh.period; t <= t_until; t = wh.phase + (++wh.sample) * wh.period) {
      if (Status s = WheelSample(w, truth(t), t, sink); !s.ok()) return s;
    }
  }
  // Speedometer: the car's reading of a delayed speed, scaled high, truncated (or rounded) to whole
  // km/h, 0 below 1 km/h, never negative.
  const SpeedometerModel& m = so.speedometer;
  const double speedo_period = 1.0 / m.rate_hz;
  for (double t = 0.003 + speedo_k_ * speedo_period; t <= t_until; t = 0.003 + (++speedo_k_) * speedo_period) {
    const double kph = SpeedometerKph(m, truth(std::max(0.0, t - speedo_delay_s_)).speed_mps, speedo_scale_);
    if (Status s = sink(t, frames_.Speedometer(kph)); !s.ok()) return s;
  }
  // GNSS: truth plus a correlated error, multipath jumps and outages, as WGS84 about the scenario's
  // origin; GNSS_STATUS right after each fix, then its Doppler velocity (GNSS_VEL).
  const GnssModel& g = so.gnss;
  const double period = 1.0 / g.rate_hz;
  for (double t = 0.011 + gnss_k_ * period; t <= t_until; t = 0.011 + (++gnss_k_) * period) {
    const TruthState& st = truth(t);
    const auto e = gnss_error_.Step(t, period);
    if (!e) continue;  // an outage: the receiver sends nothing
    double lat, lon, h;
    // The antenna's position: the rear axle's plus its lever arm turned by the yaw.
    const double c = std::cos(st.yaw_rad), s = std::sin(st.yaw_rad);
    const double ax = st.x_m + c * g.antenna_x_m - s * g.antenna_y_m, ay = st.y_m + s * g.antenna_x_m + c * g.antenna_y_m;
    local_.Reverse(ax + e->east_m, ay + e->north_m, 0.0, lat, lon, h);
    std::optional<std::pair<double, double>> velocity;
    if (g.velocity) velocity = gnss_velocity_.Step(st.speed_mps, st.yaw_rad);
    if (Status s = frames_.GnssEpoch(t, lat, lon, g, *e, velocity, sink); !s.ok()) return s;
  }
  // Compass: heading clockwise from north, with a per-seed bias and white noise.
  const double cperiod = 1.0 / so.compass.rate_hz;
  for (double t = 0.007 + compass_k_ * cperiod; t <= t_until; t = 0.007 + (++compass_k_) * cperiod) {
    const TruthState& st = truth(t);
    double heading_deg = 90.0 - st.yaw_rad * 180.0 / M_PI + compass_bias_deg_ + so.compass.noise_std_deg * compass_unit_(compass_rng_);
    heading_deg = std::fmod(heading_deg, 360.0);
    if (heading_deg < 0.0) heading_deg += 360.0;
    heading_deg = std::min(heading_deg, 359.99);
    if (Status s = sink(t, frames_.Heading({heading_deg, so.compass.reported_acc_deg})); !s.ok()) return s;
  }
  // The yaw-rate sensor (YawRateModel): the truth latency_s before the frame, scaled, with its
  // offset (turn-on plus a Gauss-Markov drift, exactly discretised) and white noise, saturated.
  const YawRateModel& y = so.yaw_rate;
  if (y.enabled) {
    const double yperiod = 1.0 / y.rate_hz;
    const double phi = std::exp(-yperiod / y.bias_tau_s);
    const double drift_std_degps = y.bias_drift_degph / 3600.0;
    for (double t = 0.013 + yaw_rate_.k * yperiod; t <= t_until; t = 0.013 + (++yaw_rate_.k) * yperiod) {
      const TruthState& st = truth(std::max(0.0, t - y.latency_s));
      yaw_rate_.drift_degps =
          phi * yaw_rate_.drift_degps + drift_std_degps * std::sqrt(1.0 - phi * phi) * yaw_rate_.unit(yaw_rate_.rng);
      yaw_rate_.bias_degps = yaw_rate_.turn_on_bias_degps + yaw_rate_.drift_degps;
      const double degps = yaw_rate_.scale * st.yaw_rate_radps * 180.0 / M_PI + yaw_rate_.bias_degps +
                           y.noise_std_degps() * yaw_rate_.unit(yaw_rate_.rng);
      if (Status s = sink(t, frames_.YawRate(std::clamp(degps, -y.full_scale_degps, y.full_scale_degps))); !s.ok()) return s;
    }
  }
  return Status::Ok();
}

}  // namespace rimodo::sim
