// The car's own yaw-rate sensor (the ESC's, on the vehicle CAN; issue 17): its bias estimated
// while the car stands, its rate corrected by it. Beyond the paper, which takes its yaw from an INS.
//
//   w = g - b,   b = mean of g over the standstill samples (every standstill; the latest wins),
//   var(b) = min(prior^2, (sigma_n^2 + q^2 / 12) / n)   (n samples, q the signal's resolution)
//
// A step of the heading over dt is w dt with the variance (sigma_n^2 + q^2 / 12) dt T + var(b) dt^2,
// T the sample period: the white part averages over the step, the bias does not.
// Time is the samples'; nothing here reads a clock.
#pragma once

#include <cstdint>
#include <optional>

#include "common/expected.h"
#include "estimator/measurements.h"

namespace rimodo::estimator {

class YawRateSensor {
 public:
  struct Options {
    // A typical ESC yaw-rate sensor (Bosch SMI7xx class): noise 0.1 deg/s rms at the CAN rate,
    // zero-rate offset up to 0.5 deg/s before calibration. Named by their config keys.
    double noise_std_radps = 0.0017;   // vehicle.yaw_rate_noise_std_radps
    double bias_prior_std_radps = 0.0087;  // vehicle.yaw_rate_bias_std_radps
    double quantum_radps = 0.0;        // the signal's resolution (its DBC factor, in rad/s)
    double timeout_s = 0.1;            // older: no rate (vehicle.yaw_rate_timeout_s)
    int min_still_samples = 25;        // a standstill this long (0.5 s at 50 Hz) teaches the bias
    Status Check() const;
  };

  explicit YawRateSensor(const Options& options) : options_(options) {}

  // A sample, and whether the car stands (the wheels' zero-velocity detectors).
  void Add(const YawRateSample& sample, bool still);

  // The bias-corrected rate at now_ns (the newest sample's), none if older than timeout_s.
  std::optional<double> RateAt(TimeNs now_ns) const;
  // The variance of a heading step of dt_s (see the head).
  double StepVariance(double dt_s) const;
  double bias_radps() const { return bias_radps_; }
  double bias_std_radps() const;
  uint64_t samples() const { return samples_; }
  uint64_t bias_updates() const { return bias_updates_; }

 private:
  double WhiteVariance() const;

  Options options_;
  std::optional<YawRateSample> last_;
  double period_s_ = 0.02;  // the samples' period, learnt
  double bias_radps_ = 0.0;
  double bias_var_ = -1.0;  // < 0: the prior's
  // The standstill being accumulated.
  double still_sum_ = 0.0;
  int still_n_ = 0;
  uint64_t samples_ = 0, bias_updates_ = 0;
};

}  // namespace rimodo::estimator
