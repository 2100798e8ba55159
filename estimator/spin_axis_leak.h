// How much of the wheel's spin leaks into the wheel gyro's x/y axes: a sensor whose z axis is
// tilted from the axle by a few degrees sees g_xy = m * omega + (the car's yaw rate, rotating with
// the wheel angle) + noise, where m (2-vector, about the tilt in radians) is fixed in the sensor.
// On a real car (WID: spin axis within ~5 deg of z) m * omega is metres per second of fake yaw at
// speed and ruins the x/y yaw rate. m is the least-squares fit of g_xy on omega with exponential
// forgetting: the yaw term rotates with the wheel and averages out over the revolutions of a window.
// An improvement on the paper, which assumes the sensor's z is the axle.
#pragma once

#include <Eigen/Core>
#include <cmath>

#include "common/expected.h"

namespace rimodo::estimator {

class SpinAxisLeak {
 public:
  struct Options {
    double time_constant_s = 20.0;   // the fit's memory
    double min_spin_radps2 = 100.0;  // sum of omega^2 (forgotten) before m is used: ~10 rad/s for 1 s
    double max_sample_dt_s = 0.05;   // a sample after a longer gap weighs (and forgets) this much
    Status Check() const {  // set in code only: no config key
      if (!(max_sample_dt_s > 0.0) || !std::isfinite(max_sample_dt_s)) {
        return MakeError("SpinAxisLeak::Options::max_sample_dt_s (not a config key): must be > 0");
      }
      if (!(time_constant_s > 0.0) || !std::isfinite(time_constant_s)) {
        return MakeError("SpinAxisLeak::Options::time_constant_s (not a config key): must be > 0");
      }
      if (!(min_spin_radps2 > 0.0) || !std::isfinite(min_spin_radps2)) {
        return MakeError("SpinAxisLeak::Options::min_spin_radps2 (not a config key): must be > 0");
      }
      return Status::Ok();
    }
  };
  SpinAxisLeak() = default;
  // The options must pass Check(); the owner checks them once at start-up.
  explicit SpinAxisLeak(const Options& options) : options_(options) {}

  // One sample: the bias-removed x/y rates and spin rate, dt_s since the previous one.
  void Update(const Eigen::Vector2d& gxy_radps, double omega_radps, double dt_s);
  // The leak per rad/s of spin (zero until the fit has seen enough spin).
  Eigen::Vector2d leak() const;
  // g_xy with the leak removed.
  Eigen::Vector2d Correct(const Eigen::Vector2d& gxy_radps, double omega_radps) const {
    return gxy_radps - leak() * omega_radps;
  }

 private:
  Options options_;
  Eigen::Vector2d s_xw_ = Eigen::Vector2d::Zero();
  double s_ww_ = 0.0;
};

}  // namespace rimodo::estimator
