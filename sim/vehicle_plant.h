// A simulated car that obeys drive-by-wire commands, for the closed loop: a small electric car's
// longitudinal dynamics (control/longitudinal_model.h with the car's true parameters, not the
// controller's belief) behind an actuator delay, and a kinematic bicycle for steering (rear-axle
// reference, the steering angle following its command through a first-order lag and a rate
// limit). Integrated at step_s; keeps the recent states so that the sensors (sensor_suite.h) can
// sample the truth at their own instants.
#pragma once

#include <deque>

#include "common/expected.h"
#include "control/longitudinal_model.h"
#include "sim/vehicle_simulator.h"

namespace rimodo::sim {

class VehiclePlant {
 public:
  struct Options {
    control::LongitudinalModel::Options car = [] {
      control::LongitudinalModel::Options o;
      o.mass_kg = 950.0;  // the real car: a passenger and some luggage more than the controller's model
      o.cda_m2 = 0.70;
      return o;
    }();
    double wheelbase_m = 2.26;
    double track_m = 1.3;
    double actuator_delay_s = 0.1;
    double steer_lag_s = 0.15;
    double max_steer_rad = 0.6;
    double max_steer_rate_radps = 0.8;
    double step_s = 0.001;
    double history_s = 2.0;
    Status Check() const;
  };
  // The options must pass Check(); the constructor does not check them: the owner
  // (the simulation entry points: sim --closed-loop, sim --live) checks them once at start-up.
  VehiclePlant(const Options& options, double x_m, double y_m, double yaw_rad);

  // A command from t_s on (it acts actuator_delay_s later); enable false releases the pedals and
  // leaves the wheel where it is.
  void Command(double t_s, bool long_enable, const control::Pedals& pedals, bool steer_enable, double steer_rad);
  // Integrates up to t_s.
  void AdvanceTo(double t_s);
  const TruthState& state() const { return history_.back(); }
  // The state at or just before t_s (within the kept history; older gives the oldest kept).
  const TruthState& At(double t_s) const;
  double steer_rad() const { return steer_rad_; }

 private:
  struct Pending {
    double t_s;
    bool long_enable, steer_enable;
    control::Pedals pedals;
    double steer_rad;
  };
  Options options_;
  control::LongitudinalModel car_;
  std::deque<Pending> pending_;
  Pending active_{0.0, false, false, {}, 0.0};
  std::deque<TruthState> history_;
  double steer_rad_ = 0.0;
};

}  // namespace rimodo::sim
