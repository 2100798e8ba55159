#include "sim/vehicle_plant.h"

#include <algorithm>
#include <cmath>
#include <string>

namespace rimodo::sim {

Status VehiclePlant::Options::Check() const {
  // The simulated car has no config file: its fields are named as in the code.
  if (Status s = car.Check(); !s.ok()) return MakeError("VehiclePlant::Options::car: " + s.message());
  for (auto [v, name] : {std::pair{wheelbase_m, "VehiclePlant::Options::wheelbase_m"}, {track_m, "VehiclePlant::Options::track_m"},
                         {steer_lag_s, "VehiclePlant::Options::steer_lag_s"}, {max_steer_rad, "VehiclePlant::Options::max_steer_rad"},
                         {max_steer_rate_radps, "VehiclePlant::Options::max_steer_rate_radps"},
                         {step_s, "VehiclePlant::Options::step_s"}, {history_s, "VehiclePlant::Options::history_s"}}) {
    if (!(v > 0.0) || !std::isfinite(v)) return MakeError(std::string(name) + ": must be > 0, got " + std::to_string(v));
  }
  if (!(actuator_delay_s >= 0.0) || !std::isfinite(actuator_delay_s)) {
    return MakeError("VehiclePlant::Options::actuator_delay_s: must be >= 0");
  }
  return Status::Ok();
}

VehiclePlant::VehiclePlant(const Options& options, double x_m, double y_m, double yaw_rad)
    : options_(options), car_(options.car) {
  TruthState s;
  s.x_m = x_m;
  s.y_m = y_m;
  s.yaw_rad = yaw_rad;
  history_.push_back(s);
}

void VehiclePlant::Command(double t_s, bool long_enable, const control::Pedals& pedals, bool steer_enable,
                           double steer_rad) {
  pending_.push_back({t_s + options_.actuator_delay_s, long_enable, steer_enable, pedals, steer_rad});
}

void VehiclePlant::AdvanceTo(double t_s) {
  const Options& o = options_;
  const double dt = o.step_s;
  while (history_.back().t_s + 0.5 * dt < t_s) {
    TruthState s = history_.back();
    const double t = s.t_s + dt;
    while (!pending_.empty() && pending_.front().t_s <= t) {
      active_ = pending_.front();
      pending_.pop_front();
    }
    const control::Pedals pedals = active_.long_enable ? active_.pedals : control::Pedals{};
    // Longitudinal: the car's model; semi-implicit Euler; it does not roll backwards off a stop.
    const double a = car_.Acceleration(pedals, s.speed_mps);
    double v = s.speed_mps + a * dt;
    if (s.speed_mps > 0.0 && v < 0.0) v = 0.0;
    if (s.speed_mps == 0.0 && v < 0.0) v = 0.0;  // level ground: no creeping backwards
    // Steering: first-order lag toward the command, rate- and angle-limited.
    if (active_.steer_enable) {
      const double want = std::clamp(active_.steer_rad, -o.max_steer_rad, o.max_steer_rad);
      const double rate = std::clamp((want - steer_rad_) / o.steer_lag_s, -o.max_steer_rate_radps, o.max_steer_rate_radps);
      steer_rad_ += rate * dt;
    }
    const double v_mid = 0.5 * (s.speed_mps + v);
    const double yaw_rate = v_mid * std::tan(steer_rad_) / o.wheelbase_m;
    const double yaw_mid = s.yaw_rad + 0.5 * yaw_rate * dt;
    s.x_m += v_mid * std::cos(yaw_mid) * dt;
    s.y_m += v_mid * std::sin(yaw_mid) * dt;
    s.yaw_rad += yaw_rate * dt;
    s.distance_m += std::abs(v_mid) * dt;
    s.t_s = t;
    s.speed_mps = v;
    s.accel_mps2 = (v - history_.back().speed_mps) / dt;
    s.yaw_rate_radps = v * std::tan(steer_rad_) / o.wheelbase_m;
    s.left_mps = v - 0.5 * o.track_m * s.yaw_rate_radps;
    s.right_mps = v + 0.5 * o.track_m * s.yaw_rate_radps;
    history_.push_back(s);
    while (history_.size() > 2 && history_.back().t_s - history_.front().t_s > o.history_s) history_.pop_front();
  }
}

const TruthState& VehiclePlant::At(double t_s) const {
  // history_ is at step_s spacing: index directly from the oldest kept.
  const double k = std::floor((t_s - history_.front().t_s) / options_.step_s + 1e-6);
  if (k <= 0.0) return history_.front();
  const size_t i = static_cast<size_t>(k);
  return i >= history_.size() ? history_.back() : history_[i];
}

}  // namespace rimodo::sim
