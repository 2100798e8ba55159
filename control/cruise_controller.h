// Cruise control on rimodo's speed: set speed -> speed plan (speed_planner.h) -> acceleration
// target -> PI on the acceleration error with the plan's acceleration as feedforward -> pedals
// through the car's longitudinal model (longitudinal_model.h).
//
//   a_ref = a_plan + k_v (v_plan - v)                 the plan, corrected by the speed error
//   e_a   = a_ref - a                                 a: the measured acceleration
//   a_cmd = clamp(a_ref + k_p(v) e_a + I, -a_dec, a_acc),   I += k_i(v) e_a dt
// k_p, k_i scheduled by speed (piecewise linear); the integrator is clamped to +-integrator_limit
// and frozen while a_cmd saturates in the direction e_a pushes (anti-windup). States:
//   off -> engaged (Engage)   engaged -> stopping (set speed ~0 and the plan reaches it)
//   stopping -> standstill hold (brake held) -> starting (set speed > 0) -> engaged (moving)
// The safety gate (safety_gate.h) decides when to disengage or ramp down; this class only
// controls.
#pragma once

#include <vector>

#include "common/expected.h"
#include "control/longitudinal_model.h"
#include "control/speed_planner.h"

namespace rimodo::control {

enum class CruiseState { kOff = 0, kEngaged = 1, kStopping = 2, kStarting = 3 };  // DBW_LONG_CMD.STATE
const char* ToString(CruiseState s);

struct LongCommand {
  bool enable = false;
  CruiseState state = CruiseState::kOff;
  double accel_mps2 = 0.0;  // the acceleration target a_cmd
  Pedals pedals;
  double plan_speed_mps = 0.0;
};

class CruiseController {
 public:
  struct Options {
    SpeedPlanner::Options planner;
    LongitudinalModel::Options model;
    double speed_gain_per_s = 1.0;                       // k_v
    std::vector<double> gain_speeds_mps{0.0, 5.0, 15.0};  // breakpoints of k_p, k_i
    std::vector<double> kp{0.5, 0.4, 0.3};
    std::vector<double> ki{0.6, 0.5, 0.4};               // per s
    double integrator_limit_mps2 = 1.0;
    double stop_speed_mps = 0.1;        // a set speed at or below this means stop
    double standstill_speed_mps = 0.05; // measured below this (while stopping): standstill
    double hold_brake_pct = 30.0;       // at standstill
    double start_speed_mps = 0.3;       // starting ends above this
    Status Check() const;
  };
  // The options must pass Check(); the constructor does not check them: the owner
  // (ControlLoop::Options::Check) checks them once at start-up.
  explicit CruiseController(const Options& options);

  // Engages from the car's present speed and acceleration (the plan starts there).
  void Engage(double speed_mps, double accel_mps2);
  void Disengage();
  // One control step of dt_s: the measured speed and acceleration, the set speed.
  LongCommand Step(double speed_mps, double accel_mps2, double set_speed_mps, double dt_s);
  CruiseState state() const { return state_; }
  double integrator_mps2() const { return integrator_; }
  const LongitudinalModel& model() const { return model_; }

 private:
  double Gain(const std::vector<double>& table, double speed_mps) const;
  Options options_;
  SpeedPlanner planner_;
  LongitudinalModel model_;
  CruiseState state_ = CruiseState::kOff;
  double integrator_ = 0.0;
  bool holding_ = false;  // stopped: the brake holds the car
};

}  // namespace rimodo::control
