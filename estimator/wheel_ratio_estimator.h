// The left/right rolling-radius ratio, estimated while driving from the wheel gyros' own yaw rate.
//
// With configured radii, the wheel speeds are v_l and v_r; the true ones are v_l (1 - e/2) and
// v_r (1 + e/2), e being the relative radius difference (right over left) not in the config. A
// differential drive's yaw rate is (v_r - v_l) / b (eq. (16)), so an independent yaw rate w_g (the
// wheel gyros' x/y axes see the car's rotation) gives the scalar linear measurement
//   b w_g - (v_r - v_l) = e (v_l + v_r) / 2 + n,
// estimated by a Kalman filter with a slow random walk on e. An error e turns dead reckoning's
// heading by e per track width driven: 0.1 % over 1 km with b = 1.3 m is 44 degrees, which is why it
// matters. The residual, normalised, also detects a slipping wheel or a wrong configured radius: the
// wheels then disagree with each other beyond their uncertainty (`disagree()`).
#pragma once

#include <optional>

#include "common/expected.h"
#include "estimator/measurements.h"

namespace rimodo::estimator {

class WheelRatioEstimator {
 public:
  struct Options {
    double prior_std = 0.03;             // +-3 % between two tyres of one axle
    double walk_per_sqrt_s = 1e-5;
    double min_speed_mps = 1.0;          // below, the measurement says little
    double slip_ratio_std = 0.005;       // unmodelled slip per sample, relative to speed
    double disagree_sigma = 6.0;         // residual beyond which the wheels disagree ...
    double disagree_time_s = 0.5;        // ... for this long
    Status Check() const;
  };
  // The options must pass Check(); the constructor does not check them: the owner
  // (OdometryEstimator::Options::Check) checks them once at start-up.
  explicit WheelRatioEstimator(const Options& options);

  // Both wheels' speeds (configured radii) and the independent yaw rate with its std.
  void Add(TimeNs t_ns, double left_mps, double right_mps, double yaw_rate_radps, double yaw_rate_std_radps,
           double track_m);

  double ratio_error() const { return e_; }           // e: right radius / left radius - 1, relative to config
  double ratio_error_std() const { return std::sqrt(p_); }
  bool disagree() const { return disagree_; }
  uint64_t updates() const { return updates_; }
  // Corrected wheel speeds.
  double CorrectLeft(double v) const { return v * (1.0 - 0.5 * e_); }
  double CorrectRight(double v) const { return v * (1.0 + 0.5 * e_); }

 private:
  Options options_;
  double e_ = 0.0, p_;
  std::optional<TimeNs> last_t_ns_;
  std::optional<TimeNs> disagree_since_ns_;
  bool disagree_ = false;
  uint64_t updates_ = 0;
};

}  // namespace rimodo::estimator
