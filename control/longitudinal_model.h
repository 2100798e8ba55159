// A small electric car's longitudinal dynamics, written once for both directions:
//   forward (the simulator's plant): pedals -> force -> acceleration,
//     m a = F_drive(throttle, v) - F_brake(brake) - F_regen(v) - 1/2 rho CdA v|v| - Crr m g sgn(v) - m g sin(slope)
//   inverse (the cruise controller's feedforward): acceleration target -> throttle or brake.
// F_drive follows the throttle map (pedal % -> wheel force), its positive part capped by the
// motor's power (F <= P / v above the base speed), its negative part at the pedal's low end the
// regenerative braking of a one-pedal EV, fading out below regen_fade_mps; the brake map turns
// pedal % into friction force. Maps are piecewise linear and strictly increasing from 0 %: the
// config's "feedforward pedal maps".
#pragma once

#include <vector>

#include "common/expected.h"

namespace rimodo::control {

struct PedalMap {
  std::vector<double> pct;      // 0 .. 100, strictly increasing, starting at 0
  std::vector<double> force_n;  // at each pct, strictly increasing (the throttle's may start below 0: regen)
  double Force(double pct) const;    // interpolated, clamped to the map
  double Pedal(double force) const;  // the inverse, clamped to the map
  // Named by the keys of the two arrays (longitudinal.throttle_pct, longitudinal.throttle_force_n).
  Status Check(const char* pct_key, const char* force_key) const;
};

struct Pedals {
  double throttle_pct = 0.0;
  double brake_pct = 0.0;
};

class LongitudinalModel {
 public:
  struct Options {
    double mass_kg = 900.0;                 // Mahindra e2o class, with a driver
    double cda_m2 = 0.65;                   // drag area
    double air_density_kgpm3 = 1.2;
    double rolling_coefficient = 0.012;
    double motor_power_w = 19000.0;         // peak: caps the drive force above the base speed
    double regen_fade_mps = 2.0;            // regeneration fades out below this speed
    PedalMap throttle{{0.0, 10.0, 100.0}, {-300.0, 0.0, 2200.0}};  // 0-10 %: one-pedal regen
    PedalMap brake{{0.0, 20.0, 100.0}, {0.0, 2500.0, 9000.0}};
    Status Check() const;
  };
  // The options must pass Check(); the constructor does not check them: the owner
  // (CruiseController::Options::Check, or sim::VehiclePlant::Options::Check for the simulated car) checks them once at start-up.
  explicit LongitudinalModel(const Options& options);

  // Resistance to motion at v (drag, rolling), N, signed with the motion.
  double ResistanceN(double speed_mps) const;
  // The motor's force at v for a throttle position (negative: regenerating).
  double DriveForceN(double throttle_pct, double speed_mps) const;
  // Forward: the acceleration the pedals give at v on a slope (rad, positive uphill).
  double Acceleration(const Pedals& pedals, double speed_mps, double slope_rad = 0.0) const;
  // Inverse: the pedals that give accel_mps2 at v on level ground; throttle and brake are never
  // both pressed. Beyond the car's reach the pedal saturates at 100 %.
  Pedals PedalsFor(double accel_mps2, double speed_mps) const;
  const Options& options() const { return options_; }

 private:
  Options options_;
};

}  // namespace rimodo::control
