#include "estimator/wheel_ratio_estimator.h"

#include <cmath>
#include <string>

namespace rimodo::estimator {

Status WheelRatioEstimator::Options::Check() const {
  for (auto [v, name] : {std::pair{prior_std, "wheels.ratio_prior_std"}, {walk_per_sqrt_s, "WheelRatioEstimator::Options::walk_per_sqrt_s (not a config key)"},
                         {min_speed_mps, "WheelRatioEstimator::Options::min_speed_mps (not a config key)"}, {slip_ratio_std, "WheelRatioEstimator::Options::slip_ratio_std (not a config key)"},
                         {disagree_sigma, "wheels.disagree_sigma"}, {disagree_time_s, "wheels.disagree_time_s"}}) {
    if (!(v > 0.0) || !std::isfinite(v)) return MakeError(std::string(name) + ": must be > 0, got " + std::to_string(v));
  }
  // Safety bounds: beyond them the left/right check would never fire (detection disabled).
  if (disagree_sigma > 20.0) {
    return MakeError("wheels.disagree_sigma: must be <= 20 (a wider gate disables the left/right check), got " +
                     std::to_string(disagree_sigma));
  }
  if (disagree_time_s > 10.0) {
    return MakeError("wheels.disagree_time_s: must be <= 10 s (a longer wait disables the left/right check), got " +
                     std::to_string(disagree_time_s));
  }
  return Status::Ok();
}

WheelRatioEstimator::WheelRatioEstimator(const Options& options)
    : options_(options), p_(options.prior_std * options.prior_std) {
}

void WheelRatioEstimator::Add(TimeNs t_ns, double left_mps, double right_mps, double yaw_rate_radps,
                              double yaw_rate_std_radps, double track_m) {
  const double v = 0.5 * (left_mps + right_mps);
  if (std::abs(v) < options_.min_speed_mps || !std::isfinite(yaw_rate_radps)) {
    disagree_since_ns_.reset();
    return;
  }
  if (last_t_ns_) {
    const double dt = std::clamp(ToSeconds(t_ns - *last_t_ns_), 0.0, 1.0);
    p_ += options_.walk_per_sqrt_s * options_.walk_per_sqrt_s * dt;
  }
  last_t_ns_ = t_ns;
  // z = b w_g - (v_r - v_l) = e v + n
  const double z = track_m * yaw_rate_radps - (right_mps - left_mps);
  const double r = track_m * track_m * yaw_rate_std_radps * yaw_rate_std_radps +
                   2.0 * (options_.slip_ratio_std * v) * (options_.slip_ratio_std * v);
  const double innovation = z - e_ * v;
  const double s = v * v * p_ + r;
  const bool outlier = std::abs(innovation) > options_.disagree_sigma * std::sqrt(s);
  if (outlier) {
    if (!disagree_since_ns_) disagree_since_ns_ = t_ns;
    if (ToSeconds(t_ns - *disagree_since_ns_) >= options_.disagree_time_s) disagree_ = true;
  } else {
    disagree_since_ns_.reset();
    disagree_ = false;
  }
  if (outlier && updates_ > 200) return;  // a slipping wheel does not teach the ratio
  const double k = p_ * v / s;
  e_ += k * innovation;
  p_ *= (1.0 - k * v);
  ++updates_;
}

}  // namespace rimodo::estimator
