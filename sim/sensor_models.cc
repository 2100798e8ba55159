#include "sim/sensor_models.h"

#include <cmath>
#include <string>

namespace rimodo::sim {

Status SensorOptions::Check() const {
  // Two fields come from `rimodo sim`'s options; the rest are set in code, named as in the models.
  if (!(gyro.rate_hz >= 100.0 && gyro.rate_hz <= 1000.0)) return MakeError("--gyro-rate-hz (gyro.rate_hz): must be 100..1000");
  if (gyro.accel_every < 1) return MakeError("--accel-every (gyro.accel_every): must be >= 1");
  if (!(gyro.loss_probability >= 0.0 && gyro.loss_probability < 0.5)) return MakeError("gyro.loss_probability: must be in [0, 0.5)");
  for (auto [v, field] : {std::pair{gyro.noise_density_radps_sqrt_hz, "gyro.noise_density_radps_sqrt_hz"},
                          {gyro.lsb_radps, "gyro.lsb_radps"}, {gyro.full_scale_radps, "gyro.full_scale_radps"},
                          {gyro.accel_full_scale_mps2, "gyro.accel_full_scale_mps2"},
                          {speedometer.rate_hz, "speedometer.rate_hz"}, {speedometer.max_kph, "speedometer.max_kph"},
                          {gnss.rate_hz, "gnss.rate_hz"}, {compass.rate_hz, "compass.rate_hz"},
                          {yaw_rate.rate_hz, "yaw_rate.rate_hz"}, {yaw_rate.full_scale_degps, "yaw_rate.full_scale_degps"},
                          {yaw_rate.bias_tau_s, "yaw_rate.bias_tau_s"}, {yaw_rate.offset_max_degps, "yaw_rate.offset_max_degps"}}) {
    if (!(v > 0.0) || !std::isfinite(v)) return MakeError(std::string(field) + ": must be > 0, got " + std::to_string(v));
  }
  for (auto [v, field] : {std::pair{yaw_rate.latency_s, "yaw_rate.latency_s"},
                          {yaw_rate.noise_density_degps_sqrt_hz, "yaw_rate.noise_density_degps_sqrt_hz"},
                          {yaw_rate.turn_on_bias_std_degps, "yaw_rate.turn_on_bias_std_degps"},
                          {yaw_rate.bias_drift_degph, "yaw_rate.bias_drift_degph"},
                          {yaw_rate.scale_error_max, "yaw_rate.scale_error_max"}}) {
    if (!(v >= 0.0) || !std::isfinite(v)) return MakeError(std::string(field) + ": must be >= 0, got " + std::to_string(v));
  }
  if (!(speedometer.scale_min <= speedometer.scale_max)) return MakeError("speedometer.scale_min: must be <= speedometer.scale_max");
  if (!(speedometer.delay_min_s <= speedometer.delay_max_s)) return MakeError("speedometer.delay_min_s: must be <= speedometer.delay_max_s");
  if (!(gnss.sigma_min_m <= gnss.sigma_max_m)) return MakeError("gnss.sigma_min_m: must be <= gnss.sigma_max_m");
  if (!(gnss.tau_min_s > 0.0 && gnss.tau_min_s <= gnss.tau_max_s)) return MakeError("gnss.tau_min_s: must be > 0 and <= gnss.tau_max_s");
  const RtkModel& r = gnss.rtk;
  for (auto [v, field] : {std::pair{r.fixed_white_std_m, "gnss.rtk.fixed_white_std_m"},
                          {r.fixed_reported_h_acc_m, "gnss.rtk.fixed_reported_h_acc_m"},
                          {r.float_sigma_m, "gnss.rtk.float_sigma_m"}, {r.float_tau_s, "gnss.rtk.float_tau_s"},
                          {r.float_white_std_m, "gnss.rtk.float_white_std_m"},
                          {r.float_reported_h_acc_m, "gnss.rtk.float_reported_h_acc_m"}}) {
    if (!(v > 0.0) || !std::isfinite(v)) return MakeError(std::string(field) + ": must be > 0, got " + std::to_string(v));
  }
  if (!(r.float_min_s > 0.0 && r.float_min_s <= r.float_max_s)) return MakeError("gnss.rtk.float_min_s: must be > 0 and <= gnss.rtk.float_max_s");
  if (!(r.outage_min_s > 0.0 && r.outage_min_s <= r.outage_max_s)) return MakeError("gnss.rtk.outage_min_s: must be > 0 and <= gnss.rtk.outage_max_s");
  if (!(r.slip_rate_hz >= 0.0 && r.outage_rate_hz >= 0.0)) return MakeError("gnss.rtk.slip_rate_hz, outage_rate_hz: must be >= 0");
  return Status::Ok();
}

uint64_t StreamSeed(uint64_t seed, uint64_t stream) {
  uint64_t z = seed + 0x9E3779B97F4A7C15ULL * (stream + 1);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
  return z ^ (z >> 31);
}

double SpeedometerKph(const SpeedometerModel& m, double speed_mps, double scale) {
  const double shown = std::abs(speed_mps) * 3.6 * scale;
  double kph = m.rounding == SpeedometerModel::Rounding::kTruncate ? std::floor(shown) : std::round(shown);
  kph = std::min(kph, m.max_kph);
  if (shown < 1.0) kph = 0.0;
  return kph;
}

// The draws in the order the simulator always made them (g++ evaluated its call arguments right to
// left: tau, sigma, then per fix the Gauss-Markov step, multipath, outage, white noise north then
// east), so its logs stay the same.
GnssErrorProcess::GnssErrorProcess(const GnssModel& model, uint64_t seed)
    : m_(model),
      rng_(StreamSeed(seed, 21)),
      error_([&] {
        const double tau = Between(m_.tau_min_s, m_.tau_max_s);
        const double sigma = Between(m_.sigma_min_m, m_.sigma_max_m);
        return GaussMarkov2d(sigma, tau, StreamSeed(seed, 20));
      }()) {}

std::optional<GnssError> GnssErrorProcess::Step(double t, double period) {
  if (m_.rtk.enabled) return RtkStep(t, period);
  const auto [ee, en] = error_.Step(period);
  if (t > multipath_until_ && uni_(rng_) < m_.multipath_rate_hz * period) {
    multipath_until_ = t + Between(m_.multipath_min_s, m_.multipath_max_s);
    const double dist = Between(m_.multipath_min_m, m_.multipath_max_m), dir = Between(0.0, 2.0 * M_PI);
    mp_e_ = dist * std::cos(dir);
    mp_n_ = dist * std::sin(dir);
    ++multipath_events_;
  }
  if (t > outage_until_ && uni_(rng_) < m_.outage_rate_hz * period) {
    outage_until_ = t + Between(m_.outage_min_s, m_.outage_max_s);
    ++outages_;
  }
  if (t <= outage_until_) return std::nullopt;
  const bool mp = t <= multipath_until_;
  const double white_n = m_.white_std_m * unit_(rng_);
  const double white_e = m_.white_std_m * unit_(rng_);
  return GnssError{ee + (mp ? mp_e_ : 0.0) + white_e, en + (mp ? mp_n_ : 0.0) + white_n, 3, m_.reported_h_acc_m};
}

// RTK: its own draws (the consumer model's stream order is kept for the consumer logs). An outage
// or a cycle slip starts a float episode with a new decimetre error; in float the error wanders
// (Gauss-Markov), in fixed it is white at the centimetre.
std::optional<GnssError> GnssErrorProcess::RtkStep(double t, double period) {
  const RtkModel& r = m_.rtk;
  auto start_float = [&](double from_t) {
    float_until_ = from_t + Between(r.float_min_s, r.float_max_s);
    float_e_ = r.float_sigma_m * unit_(rng_);
    float_n_ = r.float_sigma_m * unit_(rng_);
    ++float_episodes_;
  };
  if (t > outage_until_ && uni_(rng_) < r.outage_rate_hz * period) {
    outage_until_ = t + Between(r.outage_min_s, r.outage_max_s);
    ++outages_;
    start_float(outage_until_);  // it re-converges after the sky comes back
  }
  if (t <= outage_until_) return std::nullopt;
  if (t > float_until_ && uni_(rng_) < r.slip_rate_hz * period) start_float(t);
  GnssError e;
  if (t <= float_until_) {
    const double phi = std::exp(-period / r.float_tau_s), q = r.float_sigma_m * std::sqrt(1.0 - phi * phi);
    float_e_ = phi * float_e_ + q * unit_(rng_);
    float_n_ = phi * float_n_ + q * unit_(rng_);
    e.east_m = float_e_ + r.float_white_std_m * unit_(rng_);
    e.north_m = float_n_ + r.float_white_std_m * unit_(rng_);
    e.fix_type = 5;
    e.reported_h_acc_m = r.float_reported_h_acc_m;
  } else {
    e.east_m = r.fixed_white_std_m * unit_(rng_);
    e.north_m = r.fixed_white_std_m * unit_(rng_);
    e.fix_type = 6;
    e.reported_h_acc_m = r.fixed_reported_h_acc_m;
  }
  return e;
}

GaussMarkov2d::GaussMarkov2d(double std_m, double tau_s, uint64_t seed) : std_m_(std_m), tau_s_(tau_s), rng_(seed) {}

std::pair<double, double> GaussMarkov2d::Step(double dt_s) {
  if (!started_) {
    started_ = true;
    e_ = std_m_ * unit_(rng_);
    n_ = std_m_ * unit_(rng_);
    return {e_, n_};
  }
  // Exact discretisation of de/dt = -e / tau + w, stationary std std_m.
  const double phi = std::exp(-dt_s / tau_s_);
  const double q = std_m_ * std::sqrt(1.0 - phi * phi);
  e_ = phi * e_ + q * unit_(rng_);
  n_ = phi * n_ + q * unit_(rng_);
  return {e_, n_};
}

GnssVelocityNoise::GnssVelocityNoise(const GnssModel& model, uint64_t seed) : m_(model), rng_(StreamSeed(seed, 22)) {}

std::pair<double, double> GnssVelocityNoise::Step(double speed_mps, double yaw_enu_rad) {
  // Driving backwards the velocity points behind the car.
  const double course_enu = speed_mps < 0.0 ? yaw_enu_rad + M_PI : yaw_enu_rad;
  const double ve = std::abs(speed_mps) * std::cos(course_enu) + m_.speed_std_mps * unit_(rng_);
  const double vn = std::abs(speed_mps) * std::sin(course_enu) + m_.speed_std_mps * unit_(rng_);
  double course_deg = 90.0 - std::atan2(vn, ve) * 180.0 / M_PI;
  course_deg = std::fmod(course_deg + 360.0, 360.0);
  return {std::hypot(ve, vn), course_deg};
}

}  // namespace rimodo::sim
