#include "sim/sensor_models.h"

#include <cmath>

namespace rimodo::sim {

Status SensorOptions::Check() const {
  if (!(gyro.rate_hz >= 100.0 && gyro.rate_hz <= 1000.0)) return MakeError("gyro.rate_hz: must be 100..1000");
  if (gyro.accel_every < 1) return MakeError("gyro.accel_every: must be >= 1");
  if (!(speedometer.scale_min <= speedometer.scale_max)) return MakeError("speedometer.scale_min: must be <= scale_max");
  if (!(speedometer.delay_min_s <= speedometer.delay_max_s)) return MakeError("speedometer.delay_min_s: must be <= delay_max_s");
  if (!(speedometer.rate_hz > 0.0)) return MakeError("speedometer.rate_hz: must be > 0");
  if (!(gnss.rate_hz > 0.0)) return MakeError("gnss.rate_hz: must be > 0");
  if (!(compass.rate_hz > 0.0)) return MakeError("compass.rate_hz: must be > 0");
  if (!(gyro.loss_probability >= 0.0 && gyro.loss_probability < 0.5)) return MakeError("gyro.loss_probability: must be in [0, 0.5)");
  return Status::Ok();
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

}  // namespace rimodo::sim
