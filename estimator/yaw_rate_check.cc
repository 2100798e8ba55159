#include "estimator/yaw_rate_check.h"

#include <algorithm>
#include <cmath>
#include <string>

namespace rimodo::estimator {

Status YawRateCheck::Options::Check() const {
  auto positive = [](double v) { return v > 0.0 && std::isfinite(v); };
  if (!positive(margin_radps)) return MakeError("yaw_rate_check.margin_radps: must be > 0, got " + std::to_string(margin_radps));
  if (!(relative >= 0.0 && relative < 1.0)) return MakeError("yaw_rate_check.relative: must be in [0, 1), got " + std::to_string(relative));
  if (!positive(persist_s)) return MakeError("yaw_rate_check.persist_s: must be > 0, got " + std::to_string(persist_s));
  if (!positive(recover_s)) return MakeError("yaw_rate_check.recover_s: must be > 0, got " + std::to_string(recover_s));
  if (!positive(window_s)) return MakeError("yaw_rate_check.window_s: must be > 0, got " + std::to_string(window_s));
  if (!positive(heading_margin_rad)) {
    return MakeError("yaw_rate_check.heading_margin_rad: must be > 0, got " + std::to_string(heading_margin_rad));
  }
  if (!(heading_relative >= 0.0 && heading_relative < 1.0)) {
    return MakeError("yaw_rate_check.heading_relative: must be in [0, 1), got " + std::to_string(heading_relative));
  }
  return Status::Ok();
}

std::optional<double> YawRateCheck::Add(TimeNs t_ns, double sensor_radps, double wheels_radps, double wheels_margin_radps) {
  if (!std::isfinite(sensor_radps) || !std::isfinite(wheels_radps)) return std::nullopt;
  const double dt = last_t_ns_ ? std::clamp(static_cast<double>(t_ns - *last_t_ns_) * 1e-9, 0.0, 0.1) : 0.0;
  last_t_ns_ = t_ns;
  ++checks_;
  const double r = sensor_radps - wheels_radps;
  // The window's headings (see the head).
  const double wheels_margin = std::max(0.0, wheels_margin_radps);
  window_.push_back({t_ns, r * dt, std::abs(wheels_radps) * dt, wheels_margin * dt});
  window_residual_rad_ += r * dt;
  window_turned_rad_ += std::abs(wheels_radps) * dt;
  window_margin_rad_ += wheels_margin * dt;
  while (!window_.empty() && static_cast<double>(t_ns - window_.front().t_ns) * 1e-9 > options_.window_s) {
    window_residual_rad_ -= window_.front().residual_rad;
    window_turned_rad_ -= window_.front().turned_rad;
    window_margin_rad_ -= window_.front().margin_rad;
    window_.pop_front();
  }
  const bool heading_disagrees = std::abs(window_residual_rad_) >
      options_.heading_margin_rad + options_.heading_relative * window_turned_rad_ + window_margin_rad_;
  if (heading_disagrees && !faulted_) {
    faulted_ = true;
    ++faults_;
    ++heading_faults_;
    agree_since_ns_.reset();
    const double turned = window_residual_rad_;
    // The window starts afresh: the disagreement it held is returned once.
    window_.clear();
    window_residual_rad_ = window_turned_rad_ = window_margin_rad_ = 0.0;
    return turned;
  }
  const bool disagrees =
      std::abs(r) > options_.margin_radps + options_.relative * std::abs(wheels_radps) + wheels_margin;
  if (!disagrees && !heading_disagrees) {
    disagree_since_ns_.reset();
    disagree_rad_ = 0.0;
    if (!agree_since_ns_) agree_since_ns_ = t_ns;
    if (faulted_ && static_cast<double>(t_ns - *agree_since_ns_) * 1e-9 >= options_.recover_s) {
      faulted_ = false;
      ++recoveries_;
    }
    return std::nullopt;
  }
  agree_since_ns_.reset();
  if (!disagree_since_ns_) disagree_since_ns_ = t_ns;
  disagree_rad_ += r * dt;
  if (!faulted_ && static_cast<double>(t_ns - *disagree_since_ns_) * 1e-9 >= options_.persist_s) {
    faulted_ = true;
    ++faults_;
    return disagree_rad_;
  }
  return std::nullopt;
}

}  // namespace rimodo::estimator
