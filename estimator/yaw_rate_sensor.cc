#include "estimator/yaw_rate_sensor.h"

#include <algorithm>
#include <cmath>
#include <string>

namespace rimodo::estimator {

Status YawRateSensor::Options::Check() const {
  // Beyond 1 rad/s a sensor says nothing of a car's turn.
  auto positive = [](double v) { return v > 0.0 && v <= 1.0 && std::isfinite(v); };
  if (!positive(noise_std_radps)) {
    return MakeError("vehicle.yaw_rate_noise_std_radps: must be in (0, 1], got " + std::to_string(noise_std_radps));
  }
  if (!positive(bias_prior_std_radps)) {
    return MakeError("vehicle.yaw_rate_bias_std_radps: must be in (0, 1], got " + std::to_string(bias_prior_std_radps));
  }
  if (!(quantum_radps >= 0.0) || !std::isfinite(quantum_radps)) {
    return MakeError("vehicle.yaw_rate_signal: its resolution must be >= 0 rad/s, got " + std::to_string(quantum_radps));
  }
  if (!positive(timeout_s)) return MakeError("vehicle.yaw_rate_timeout_s: must be in (0, 1], got " + std::to_string(timeout_s));
  if (min_still_samples < 1) return MakeError("min_still_samples: must be >= 1");
  return Status::Ok();
}

double YawRateSensor::WhiteVariance() const {
  return options_.noise_std_radps * options_.noise_std_radps + options_.quantum_radps * options_.quantum_radps / 12.0;
}

void YawRateSensor::Add(const YawRateSample& sample, bool still) {
  if (!std::isfinite(sample.yaw_rate_radps)) return;
  if (last_ && sample.t_ns <= last_->t_ns) return;  // out of order or repeated: the newest stands
  if (last_) {
    const double dt = static_cast<double>(sample.t_ns - last_->t_ns) * 1e-9;
    if (dt < 0.5) period_s_ += 0.05 * (dt - period_s_);
  }
  last_ = sample;
  ++samples_;
  if (still) {
    still_sum_ += sample.yaw_rate_radps;
    ++still_n_;
    if (still_n_ >= options_.min_still_samples) {
      // The standstill's mean so far is the bias (a car that stands does not turn).
      bias_radps_ = still_sum_ / still_n_;
      bias_var_ = std::min(options_.bias_prior_std_radps * options_.bias_prior_std_radps, WhiteVariance() / still_n_);
      ++bias_updates_;
    }
  } else {
    still_sum_ = 0.0;
    still_n_ = 0;
  }
}

std::optional<double> YawRateSensor::RateAt(TimeNs now_ns) const {
  if (!last_ || static_cast<double>(now_ns - last_->t_ns) * 1e-9 > options_.timeout_s) return std::nullopt;
  return last_->yaw_rate_radps - bias_radps_;
}

double YawRateSensor::bias_std_radps() const {
  return bias_var_ < 0.0 ? options_.bias_prior_std_radps : std::sqrt(bias_var_);
}

double YawRateSensor::StepVariance(double dt_s) const {
  const double b = bias_std_radps();
  return WhiteVariance() * dt_s * period_s_ + b * b * dt_s * dt_s;
}

}  // namespace rimodo::estimator
