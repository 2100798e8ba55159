#include "estimator/gnss_speed_scale.h"

#include <algorithm>
#include <cmath>
#include <string>

namespace rimodo::estimator {

Status GnssSpeedScale::Options::Check() const {
  for (auto [v, name] : {std::pair{prior_std, "wheels.radius_rel_std"}, {walk_per_sqrt_s, "gnss_speed.walk_per_sqrt_s"},
                         {min_speed_mps, "gnss_speed.min_speed_mps"}, {max_accel_mps2, "gnss_speed.max_accel_mps2"},
                         {max_yaw_rate_radps, "gnss_speed.max_yaw_rate_radps"},
                         {min_speed_acc_mps, "GnssSpeedScale::Options::min_speed_acc_mps (not a config key)"}, {gate_sigma, "gnss_speed.gate_sigma"}}) {
    if (!(v > 0.0) || !std::isfinite(v)) return MakeError(std::string(name) + ": must be > 0, got " + std::to_string(v));
  }
  if (!(latency_s >= 0.0 && latency_s < 1.0)) {
    return MakeError("gnss_speed.latency_s: must be in [0, 1) s, got " + std::to_string(latency_s));
  }
  return Status::Ok();
}

GnssSpeedScale::GnssSpeedScale(const Options& options) : options_(options), p_(options.prior_std * options.prior_std) {
}

double GnssSpeedScale::scale_std() const { return std::sqrt(p_); }

void GnssSpeedScale::AddWheels(TimeNs t_ns, double speed_mps, double yaw_rate_radps) {
  if (!std::isfinite(speed_mps) || !std::isfinite(yaw_rate_radps)) return;
  if (count_ > 0) {
    const Sample& newest = At(count_ - 1);
    if (t_ns <= newest.t_ns) return;                 // out of order: the history stays sorted
    if (t_ns - newest.t_ns < kSpacingNs) return;      // decimated to the spacing
  }
  ring_[head_] = Sample{t_ns, speed_mps, yaw_rate_radps};
  head_ = (head_ + 1) % kSize;
  count_ = std::min(count_ + 1, kSize);
}

std::optional<GnssSpeedScale::AtInstant> GnssSpeedScale::WheelsAt(TimeNs t_ns) const {
  if (count_ < 2 || t_ns < At(0).t_ns) return std::nullopt;
  // A fix's frame usually comes a few ms after the last wheel sample before it: hold the newest
  // speed for up to kHoldNs (the acceleration gate bounds what that costs: 1 m/s^2 x 20 ms).
  const Sample& newest = At(count_ - 1);
  if (t_ns > newest.t_ns + kHoldNs) return std::nullopt;
  size_t k = 1;
  while (k + 1 < count_ && At(k).t_ns < t_ns) ++k;
  const Sample &a = At(k - 1), &b = At(k);
  if (b.t_ns - a.t_ns > 10 * kSpacingNs) return std::nullopt;  // a gap in the wheels
  const double f = std::min(1.0, static_cast<double>(t_ns - a.t_ns) / static_cast<double>(b.t_ns - a.t_ns));
  AtInstant out{a.v + f * (b.v - a.v), 0.0, std::max(std::abs(a.yaw_rate), std::abs(b.yaw_rate))};
  // The acceleration over +-0.1 s about the instant (what history there is).
  constexpr TimeNs kHalf = 100'000'000;
  size_t lo = k - 1, hi = k;
  while (lo > 0 && At(lo - 1).t_ns >= t_ns - kHalf) --lo;
  while (hi + 1 < count_ && At(hi + 1).t_ns <= t_ns + kHalf) ++hi;
  const double span_s = ToSeconds(At(hi).t_ns - At(lo).t_ns);
  if (span_s < 0.05) return std::nullopt;
  out.accel = (At(hi).v - At(lo).v) / span_s;
  return out;
}

bool GnssSpeedScale::Add(const GnssVelocity& fix) {
  if (!std::isfinite(fix.speed_mps) || !std::isfinite(fix.speed_acc_mps)) {
    ++skipped_;
    return false;
  }
  const TimeNs t_ns = fix.t_ns - static_cast<TimeNs>(std::llround(options_.latency_s * 1e9));
  const auto w = WheelsAt(t_ns);
  // Reverse: the Doppler speed is unsigned, the wheels' is not; only forward driving is used.
  if (!w || w->v < options_.min_speed_mps || std::abs(w->accel) > options_.max_accel_mps2 ||
      w->yaw_rate > options_.max_yaw_rate_radps) {
    ++skipped_;
    return false;
  }
  if (last_update_ns_) {
    const double dt = std::clamp(ToSeconds(t_ns - *last_update_ns_), 0.0, 3600.0);
    p_ += options_.walk_per_sqrt_s * options_.walk_per_sqrt_s * dt;
  }
  // z = s v_w + n: H = v_w, R = sigma_z^2 (the wheels' own noise, ~1 mm/s, is far below).
  const double sz = std::max(fix.speed_acc_mps, options_.min_speed_acc_mps);
  const double h = w->v, r = sz * sz;
  const double innovation = fix.speed_mps - s_ * h;
  const double S = h * p_ * h + r;
  if (innovation * innovation > options_.gate_sigma * options_.gate_sigma * S) {
    ++rejected_;
    return false;
  }
  const double k = p_ * h / S;
  s_ += k * innovation;
  p_ = (1.0 - k * h) * p_;
  last_update_ns_ = t_ns;
  ++updates_;
  return true;
}

}  // namespace rimodo::estimator
