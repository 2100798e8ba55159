// Ground truth of a scenario: the vehicle's pose, speed and wheel speeds over time, integrated at
// 1 kHz along the scenario's path, with either a trapezoidal speed profile (accelerate, cruise,
// brake to a stop exactly at the end of the path) or the scenario's timeline of speed legs.
#pragma once

#include <vector>

#include "sim/scenario.h"

namespace rimodo::sim {

struct TruthState {
  double t_s = 0.0;          // since the start of the scenario
  double x_m = 0.0;          // ENU, origin at the start
  double y_m = 0.0;
  double yaw_rad = 0.0;      // unwrapped
  double speed_mps = 0.0;
  double accel_mps2 = 0.0;
  double yaw_rate_radps = 0.0;
  double left_mps = 0.0;     // wheel contact-point speeds
  double right_mps = 0.0;
  double distance_m = 0.0;   // travelled (forward and backward both count)
};

class VehicleSimulator {
 public:
  // The scenario must pass Check(); the constructor does not check it: the caller (WriteRecording,
  // the simulation entry points) checks it once at start-up.
  explicit VehicleSimulator(const Scenario& scenario, double step_s = 0.001);
  // The whole drive, one state per step.
  const std::vector<TruthState>& states() const { return states_; }
  double step_s() const { return step_s_; }
  // State at time t_s (nearest step at or before it; clamped to the ends).
  const TruthState& At(double t_s) const;
  double duration_s() const { return states_.back().t_s; }

 private:
  double CurvatureAt(double s_m) const;
  Scenario scenario_;
  double step_s_;
  std::vector<TruthState> states_;
};

}  // namespace rimodo::sim
