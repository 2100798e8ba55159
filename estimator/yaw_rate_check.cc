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

double YawRateCheck::WindowLateral(int64_t index) const {
  double heading_rad = 0.0, lateral_m = 0.0;
  for (int64_t i = index - kBins + 1; i <= index; ++i) {
    const Bin& b = window_[static_cast<size_t>(((i % kBins) + kBins) % kBins)];
    if (b.index != i) continue;  // empty (nothing compared in it) or stale
    lateral_m += b.lateral_m + b.distance_m * heading_rad;
    heading_rad += b.residual_rad;
  }
  return lateral_m;
}

std::optional<YawRateCheck::Missed> YawRateCheck::Add(TimeNs t_ns, double sensor_radps, double wheels_radps,
                                                      double wheels_margin_radps, double speed_mps) {
  if (!std::isfinite(sensor_radps) || !std::isfinite(wheels_radps)) return std::nullopt;
  const double v_mps = std::isfinite(speed_mps) ? std::abs(speed_mps) : 0.0;
  const double dt = last_t_ns_ ? std::clamp(static_cast<double>(t_ns - *last_t_ns_) * 1e-9, 0.0, 0.1) : 0.0;
  last_t_ns_ = t_ns;
  ++checks_;
  const double r = sensor_radps - wheels_radps;
  // The window's headings (see the head).
  const double wheels_margin = std::max(0.0, wheels_margin_radps);
  const double bin_ns = options_.window_s * 1e9 / kBins;
  const int64_t index = static_cast<int64_t>(std::floor(static_cast<double>(t_ns) / bin_ns));
  Bin& bin = window_[static_cast<size_t>(((index % kBins) + kBins) % kBins)];
  if (bin.index != index) bin = Bin{index};
  // The bin's own residual so far, before this step's: the step drives on it (and half of its own).
  bin.lateral_m += v_mps * dt * (bin.residual_rad + 0.5 * r * dt);
  bin.distance_m += v_mps * dt;
  bin.residual_rad += r * dt;
  bin.turned_rad += std::abs(wheels_radps) * dt;
  bin.margin_rad += wheels_margin * dt;
  double residual = 0.0, turned_in_window = 0.0, margin = 0.0;
  for (const Bin& b : window_) {
    if (b.index < 0 || b.index <= index - kBins) continue;  // empty, or older than the window
    residual += b.residual_rad;
    turned_in_window += b.turned_rad;
    margin += b.margin_rad;
  }
  const bool heading_disagrees =
      std::abs(residual) > options_.heading_margin_rad + options_.heading_relative * turned_in_window + margin;
  if (heading_disagrees && !faulted_) {
    faulted_ = true;
    ++faults_;
    ++heading_faults_;
    agree_since_ns_.reset();
    const Missed missed{residual, WindowLateral(index)};
    // The window starts afresh: the disagreement it held is returned once.
    ClearWindow();
    return missed;
  }
  const bool disagrees =
      std::abs(r) > options_.margin_radps + options_.relative * std::abs(wheels_radps) + wheels_margin;
  if (!disagrees && !heading_disagrees) {
    disagree_since_ns_.reset();
    disagree_rad_ = 0.0;
    disagree_lateral_m_ = 0.0;
    if (!agree_since_ns_) agree_since_ns_ = t_ns;
    if (faulted_ && static_cast<double>(t_ns - *agree_since_ns_) * 1e-9 >= options_.recover_s) {
      faulted_ = false;
      ++recoveries_;
    }
    return std::nullopt;
  }
  agree_since_ns_.reset();
  if (!disagree_since_ns_) disagree_since_ns_ = t_ns;
  disagree_lateral_m_ += v_mps * dt * (disagree_rad_ + 0.5 * r * dt);
  disagree_rad_ += r * dt;
  if (!faulted_ && static_cast<double>(t_ns - *disagree_since_ns_) * 1e-9 >= options_.persist_s) {
    faulted_ = true;
    ++faults_;
    // The larger of the disagreement's and the window's (which also holds what came before it,
    // under the margin).
    const double window_lateral_m = WindowLateral(index);
    return Missed{std::abs(residual) > std::abs(disagree_rad_) ? residual : disagree_rad_,
                  std::abs(window_lateral_m) > std::abs(disagree_lateral_m_) ? window_lateral_m : disagree_lateral_m_};
  }
  return std::nullopt;
}

}  // namespace rimodo::estimator
