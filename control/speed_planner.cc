#include "control/speed_planner.h"

#include <algorithm>
#include <cassert>
#include <cmath>
#include <string>

namespace rimodo::control {

Status SpeedPlanner::Options::Check() const {
  for (auto [v, name] : {std::pair{max_accel_mps2, "cruise.max_accel_mps2"}, {max_decel_mps2, "cruise.max_decel_mps2"},
                         {max_jerk_mps3, "cruise.max_jerk_mps3"}, {low_speed_jerk_mps3, "cruise.low_speed_jerk_mps3"},
                         {jerk_full_speed_mps, "cruise.jerk_full_speed_mps"}}) {
    if (!(v > 0.0) || !std::isfinite(v)) return MakeError(std::string(name) + ": must be > 0, got " + std::to_string(v));
  }
  return Status::Ok();
}

SpeedPlanner::SpeedPlanner(const Options& options) : options_(options) {}

double SpeedPlanner::JerkLimit(double v) const {
  const double f = std::clamp(std::abs(v) / options_.jerk_full_speed_mps, 0.0, 1.0);
  return options_.low_speed_jerk_mps3 + f * (options_.max_jerk_mps3 - options_.low_speed_jerk_mps3);
}

void SpeedPlanner::Reset(double speed_mps, double accel_mps2) {
  state_.speed_mps = std::max(0.0, speed_mps);
  state_.accel_mps2 = std::isfinite(accel_mps2) ? std::clamp(accel_mps2, -options_.max_decel_mps2, options_.max_accel_mps2) : 0.0;
}

const SpeedPlanner::State& SpeedPlanner::Step(double target_mps, double dt_s) {
  assert(dt_s > 0.0);
  const double target = std::max(0.0, target_mps);
  const double j = JerkLimit(state_.speed_mps);
  const double e = target - state_.speed_mps;
  // What is left once the present acceleration is ramped out at the jerk limit.
  const double a = state_.accel_mps2;
  const double e_rem = e - a * std::abs(a) / (2.0 * j);
  const double a_lim = e_rem >= 0.0 ? options_.max_accel_mps2 : options_.max_decel_mps2;
  const double a_des = std::copysign(std::min(a_lim, std::sqrt(2.0 * j * std::abs(e_rem))), e_rem);
  const double a_new = state_.accel_mps2 + std::clamp(a_des - state_.accel_mps2, -j * dt_s, j * dt_s);
  double v_new = state_.speed_mps + 0.5 * (state_.accel_mps2 + a_new) * dt_s;
  double a_out = a_new;
  // Arrived (or would pass it within the step, or is within a step's jerk of it): hold the target.
  if ((e >= 0.0 && v_new >= target) || (e < 0.0 && v_new <= target) ||
      (std::abs(target - v_new) < j * dt_s * dt_s && std::abs(a_new) <= j * dt_s)) {
    // The speed is held; what acceleration is left is ramped out at the jerk limit (a step or
    // two of at most j dt: a discretisation residue, not a speed change worth integrating).
    v_new = target;
    a_out = std::clamp(0.0, state_.accel_mps2 - j * dt_s, state_.accel_mps2 + j * dt_s);
  }
  state_.speed_mps = std::max(0.0, v_new);
  state_.accel_mps2 = state_.speed_mps == 0.0 && a_out < 0.0 ? 0.0 : a_out;
  return state_;
}

}  // namespace rimodo::control
