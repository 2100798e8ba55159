#include "sim/vehicle_simulator.h"

#include <algorithm>
#include <cassert>
#include <cmath>

namespace rimodo::sim {

namespace {

// Moves v towards target at the acceleration limits over dt.
double Approach(double v, double target, double accel, double decel, double dt) {
  const bool speeding_up = std::abs(target) > std::abs(v) && (v * target >= 0.0);
  const double step = (speeding_up ? accel : decel) * dt;
  if (std::abs(target - v) <= step) return target;
  return v + std::copysign(step, target - v);
}

}  // namespace

VehicleSimulator::VehicleSimulator(const Scenario& scenario, double step_s) : scenario_(scenario), step_s_(step_s) {
  const double length = scenario_.PathLength();
  const double b = scenario_.track_m;
  double timeline_s = 0.0;
  for (const auto& leg : scenario_.timeline) timeline_s += leg.duration_s;
  TruthState st;
  st.yaw_rad = scenario_.initial_yaw_rad;
  states_.push_back(st);
  double stopped_since = -1.0;
  double s_m = 0.0;  // signed position along the path
  while (true) {
    TruthState next = st;
    next.t_s = st.t_s + step_s_;
    double v = 0.0;
    if (scenario_.profile == Scenario::Profile::kDriveThePath) {
      // Still, then min(accelerating, cruise, braking to stop at the path end).
      if (next.t_s > scenario_.still_start_s && stopped_since < 0.0) {
        const double remaining = std::max(0.0, length - s_m);
        v = std::min({st.speed_mps + scenario_.accel_mps2 * step_s_, scenario_.cruise_speed_mps,
                      std::sqrt(2.0 * scenario_.decel_mps2 * remaining)});
        if (remaining < 1e-4 || (v < 1e-3 && s_m > 0.5 * length)) {
          v = 0.0;
          stopped_since = next.t_s;
        }
      }
    } else {
      double t_leg = 0.0, target = 0.0;
      for (const auto& leg : scenario_.timeline) {
        target = leg.target_mps;
        if (next.t_s < t_leg + leg.duration_s) break;
        t_leg += leg.duration_s;
      }
      if (target != 0.0 && scenario_.hold_ripple_mps > 0.0) {
        const double w = 2.0 * M_PI * next.t_s / scenario_.hold_ripple_period_s;
        target += scenario_.hold_ripple_mps * (0.7 * std::sin(w) + 0.3 * std::sin(2.71 * w + 1.0));
      }
      v = Approach(st.speed_mps, target, scenario_.accel_mps2, scenario_.decel_mps2, step_s_);
    }
    // Midpoint integration of the unicycle along the path's curvature (backwards in reverse).
    const double ds = 0.5 * (st.speed_mps + v) * step_s_;
    const double kappa = CurvatureAt(s_m + 0.5 * ds);
    const double dyaw = kappa * ds;
    next.x_m = st.x_m + ds * std::cos(st.yaw_rad + 0.5 * dyaw);
    next.y_m = st.y_m + ds * std::sin(st.yaw_rad + 0.5 * dyaw);
    next.yaw_rad = st.yaw_rad + dyaw;
    s_m += ds;
    next.distance_m = st.distance_m + std::abs(ds);
    next.speed_mps = v;
    next.accel_mps2 = (v - st.speed_mps) / step_s_;
    next.yaw_rate_radps = kappa * v;
    next.left_mps = v * (1.0 - 0.5 * b * kappa);
    next.right_mps = v * (1.0 + 0.5 * b * kappa);
    states_.push_back(next);
    st = next;
    if (scenario_.profile == Scenario::Profile::kDriveThePath) {
      if (stopped_since >= 0.0 && next.t_s - stopped_since >= scenario_.still_end_s) break;
    } else if (next.t_s >= timeline_s) {
      break;
    }
    assert(next.t_s < 36000.0);
  }
}

double VehicleSimulator::CurvatureAt(double s_m) const {
  if (s_m < 0.0) return scenario_.path.front().curvature_1pm;
  double start = 0.0;
  for (const auto& seg : scenario_.path) {
    if (s_m < start + seg.length_m) return seg.curvature_1pm;
    start += seg.length_m;
  }
  return scenario_.path.back().curvature_1pm;
}

const TruthState& VehicleSimulator::At(double t_s) const {
  const double idx = std::floor(t_s / step_s_ + 1e-9);
  const size_t i = static_cast<size_t>(std::clamp(idx, 0.0, static_cast<double>(states_.size() - 1)));
  return states_[i];
}

}  // namespace rimodo::sim
