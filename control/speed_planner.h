// The cruise controller's speed planner: from the current plan (speed, acceleration) toward a set
// speed with bounded acceleration (+max_accel / -max_decel) and bounded jerk, arriving without
// overshoot. The acceleration it wants is the largest from which the jerk limit can still bring
// the acceleration to zero by the time the speed error is gone, counting what ramping the present
// acceleration a out at the limit still adds:
//   a_des = sgn(e') min(a_lim, sqrt(2 j |e'|)),   e' = (v_set - v_plan) - a |a| / (2 j),
// and the plan's acceleration moves toward a_des by at most j dt per step. The jerk limit is
// scheduled by speed (openpilot rate-limits at 4 m/s^3; a small car at walking speed wants less).
#pragma once

#include "common/expected.h"

namespace rimodo::control {

class SpeedPlanner {
 public:
  struct Options {
    double max_accel_mps2 = 2.0;
    double max_decel_mps2 = 3.5;
    double max_jerk_mps3 = 4.0;            // at and above jerk_full_speed_mps
    double low_speed_jerk_mps3 = 1.0;      // at standstill, linear in between
    double jerk_full_speed_mps = 8.0;
    Status Check() const;
  };
  struct State {
    double speed_mps = 0.0;
    double accel_mps2 = 0.0;
  };
  // The options must pass Check(); the constructor does not check them: the owner
  // (CruiseController::Options::Check) checks them once at start-up.
  explicit SpeedPlanner(const Options& options);

  // Starts the plan where the car is (engagement): its speed, its acceleration within the limits.
  void Reset(double speed_mps, double accel_mps2);
  // Advances the plan by dt_s toward target_mps (>= 0).
  const State& Step(double target_mps, double dt_s);
  const State& state() const { return state_; }
  double JerkLimit(double speed_mps) const;

 private:
  Options options_;
  State state_;
};

}  // namespace rimodo::control
