// The wheels' rolling-radius scale from the GNSS receiver's Doppler speed.
//
// The wheel speed at the configured radius r is v_w = r omega; the car's true speed is s v_w, s being
// the true radius over the configured one (a few % off: tyre, pressure, load, wear). A receiver's
// Doppler speed z is that true speed plus white noise of a few cm/s, so each fix gives the scalar
// linear measurement
//   z = s v_w(t_z) + n,   n ~ N(0, sigma_z^2 + sigma_v^2),
// estimated by a Kalman filter on s with a slow random walk. This is not in the paper (its radius
// is measured by hand); it replaces the GNSS *position* route to s (the factor graph's scale
// variable, localizer.h), whose errors are correlated over tens of seconds: in two minutes of
// driving positions pin s to ~1 %, Doppler to ~0.1 % (make bench-wid). The wheel speed is taken at
// the fix's instant (interpolated, less a configured receiver latency); fixes while the car
// accelerates hard or turns sharply are left out, since there a latency error or the antenna's lever
// arm would bias s, and so are fixes beyond a chi-square gate (counted).
#pragma once

#include <array>
#include <cstdint>
#include <optional>

#include "common/expected.h"
#include "estimator/measurements.h"

namespace rimodo::estimator {

class GnssSpeedScale {
 public:
  struct Options {
    double prior_std = 0.03;            // the nominal radius's relative uncertainty
    double walk_per_sqrt_s = 1e-5;      // tyre temperature, pressure
    double min_speed_mps = 1.5;         // below, the Doppler noise dominates
    double max_accel_mps2 = 1.0;        // above, a latency error would bias s
    double max_yaw_rate_radps = 0.1;    // above, the antenna's lever arm would bias s
    double latency_s = 0.0;             // receiver: the fix's instant is its frame's time less this
    double min_speed_acc_mps = 0.03;    // floor on the receiver's reported accuracy
    double gate_sigma = 4.0;            // residual beyond this many sigmas: rejected
    Status Check() const;
  };
  // The options must pass Check(); the constructor does not check them: the owner
  // (OdometryEstimator::Options::Check) checks them once at start-up.
  explicit GnssSpeedScale(const Options& options);

  // The mean wheel speed at the configured radii (left/right corrected) and the yaw rate, as the
  // wheel samples come.
  void AddWheels(TimeNs t_ns, double speed_mps, double yaw_rate_radps);
  // Returns whether the fix updated s.
  bool Add(const GnssVelocity& v);

  double scale() const { return s_; }
  double scale_std() const;
  uint64_t updates() const { return updates_; }
  uint64_t rejected() const { return rejected_; }  // beyond the gate
  uint64_t skipped() const { return skipped_; }    // slow, accelerating, turning, or no wheels at the instant

 private:
  struct Sample {
    TimeNs t_ns;
    double v, yaw_rate;
  };
  // The wheel speed at t_ns and the acceleration and yaw rate about it; nullopt outside the history.
  struct AtInstant {
    double v, accel, yaw_rate;
  };
  std::optional<AtInstant> WheelsAt(TimeNs t_ns) const;
  const Sample& At(size_t k) const { return ring_[(head_ + kSize - count_ + k) % kSize]; }

  static constexpr size_t kSize = 128;  // at >= 10 ms spacing: 1.28 s of history
  static constexpr TimeNs kSpacingNs = 10'000'000;
  static constexpr TimeNs kHoldNs = 20'000'000;
  Options options_;
  double s_ = 1.0, p_;
  std::optional<TimeNs> last_update_ns_;
  std::array<Sample, kSize> ring_{};
  size_t head_ = 0, count_ = 0;
  uint64_t updates_ = 0, rejected_ = 0, skipped_ = 0;
};

}  // namespace rimodo::estimator
