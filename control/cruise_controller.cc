#include "control/cruise_controller.h"

#include <algorithm>
#include <cassert>
#include <cmath>
#include <string>

namespace rimodo::control {

const char* ToString(CruiseState s) {
  switch (s) {
    case CruiseState::kOff: return "off";
    case CruiseState::kEngaged: return "engaged";
    case CruiseState::kStopping: return "stopping";
    case CruiseState::kStarting: return "starting";
  }
  return "?";
}

Status CruiseController::Options::Check() const {
  if (Status s = planner.Check(); !s.ok()) return s;
  if (Status s = model.Check(); !s.ok()) return s;
  if (gain_speeds_mps.empty()) return MakeError("cruise.gain_speeds_mps: needs at least one speed");
  if (kp.size() != gain_speeds_mps.size()) return MakeError("cruise.kp: one gain per entry of cruise.gain_speeds_mps");
  if (ki.size() != gain_speeds_mps.size()) return MakeError("cruise.ki: one gain per entry of cruise.gain_speeds_mps");
  for (size_t i = 0; i < gain_speeds_mps.size(); ++i) {
    if (!std::isfinite(gain_speeds_mps[i])) return MakeError("cruise.gain_speeds_mps: must be finite");
    if (i > 0 && !(gain_speeds_mps[i] > gain_speeds_mps[i - 1])) return MakeError("cruise.gain_speeds_mps: must be increasing");
  }
  for (size_t i = 0; i < kp.size(); ++i) {
    if (!(kp[i] >= 0.0) || !std::isfinite(kp[i])) return MakeError("cruise.kp: gains must be >= 0");
    if (!(ki[i] >= 0.0) || !std::isfinite(ki[i])) return MakeError("cruise.ki: gains must be >= 0");
  }
  for (auto [v, name] : {std::pair{speed_gain_per_s, "cruise.speed_gain_per_s"},
                         {integrator_limit_mps2, "cruise.integrator_limit_mps2"},
                         {stop_speed_mps, "CruiseController::Options::stop_speed_mps (not a config key)"},
                         {standstill_speed_mps, "CruiseController::Options::standstill_speed_mps (not a config key)"},
                         {hold_brake_pct, "cruise.hold_brake_pct"},
                         {start_speed_mps, "CruiseController::Options::start_speed_mps (not a config key)"}}) {
    if (!(v > 0.0) || !std::isfinite(v)) return MakeError(std::string(name) + ": must be > 0, got " + std::to_string(v));
  }
  if (hold_brake_pct > 100.0) return MakeError("cruise.hold_brake_pct: must be <= 100");
  return Status::Ok();
}

CruiseController::CruiseController(const Options& options)
    : options_(options), planner_(options.planner), model_(options.model) {
}

double CruiseController::Gain(const std::vector<double>& table, double v) const {
  const auto& x = options_.gain_speeds_mps;
  if (v <= x.front()) return table.front();
  if (v >= x.back()) return table.back();
  const size_t k = static_cast<size_t>(std::upper_bound(x.begin(), x.end(), v) - x.begin());
  const double f = (v - x[k - 1]) / (x[k] - x[k - 1]);
  return table[k - 1] + f * (table[k] - table[k - 1]);
}

void CruiseController::Engage(double speed_mps, double accel_mps2) {
  planner_.Reset(speed_mps, accel_mps2);
  integrator_ = 0.0;
  holding_ = false;
  state_ = CruiseState::kEngaged;
}

void CruiseController::Disengage() {
  state_ = CruiseState::kOff;
  integrator_ = 0.0;
  holding_ = false;
}

LongCommand CruiseController::Step(double v, double a, double set_speed_mps, double dt_s) {
  assert(dt_s > 0.0);
  LongCommand out;
  if (state_ == CruiseState::kOff) return out;
  const Options& o = options_;
  const double set = std::isfinite(set_speed_mps) ? std::max(0.0, set_speed_mps) : 0.0;
  // State machine.
  if (set <= o.stop_speed_mps && state_ != CruiseState::kStopping) {
    if (planner_.state().speed_mps <= o.stop_speed_mps || state_ == CruiseState::kStarting) state_ = CruiseState::kStopping;
  } else if (set > o.stop_speed_mps && state_ == CruiseState::kStopping) {
    state_ = CruiseState::kStarting;
    holding_ = false;
    planner_.Reset(std::max(0.0, v), 0.0);
    integrator_ = 0.0;
  }
  if (state_ == CruiseState::kStarting && v > o.start_speed_mps) state_ = CruiseState::kEngaged;
  if (state_ == CruiseState::kStopping && std::abs(v) < o.standstill_speed_mps && planner_.state().speed_mps <= 0.0) {
    holding_ = true;
  }
  out.enable = true;
  out.state = state_;
  if (holding_) {
    // At standstill the brake holds the car; the controller's state is kept clean for the start.
    integrator_ = 0.0;
    out.pedals.brake_pct = o.hold_brake_pct;
    out.accel_mps2 = 0.0;
    return out;
  }
  const SpeedPlanner::State& plan = planner_.Step(state_ == CruiseState::kStopping ? 0.0 : set, dt_s);
  out.plan_speed_mps = plan.speed_mps;
  const double a_max = o.planner.max_accel_mps2, a_min = -o.planner.max_decel_mps2;
  const double a_ref = std::clamp(plan.accel_mps2 + o.speed_gain_per_s * (plan.speed_mps - v), a_min, a_max);
  const double e_a = a_ref - a;
  const double kp = Gain(o.kp, v), ki = Gain(o.ki, v);
  double a_cmd = a_ref + kp * e_a + integrator_;
  const bool high = a_cmd >= a_max, low = a_cmd <= a_min;
  // Anti-windup: no integration further into a saturation.
  if (!(high && e_a > 0.0) && !(low && e_a < 0.0)) {
    integrator_ = std::clamp(integrator_ + ki * e_a * dt_s, -o.integrator_limit_mps2, o.integrator_limit_mps2);
  }
  a_cmd = std::clamp(a_ref + kp * e_a + integrator_, a_min, a_max);
  out.accel_mps2 = a_cmd;
  out.pedals = model_.PedalsFor(a_cmd, std::max(0.0, v));
  return out;
}

}  // namespace rimodo::control
