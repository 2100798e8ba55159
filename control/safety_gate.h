// The safety gate between the controllers and the bus: what may be commanded, and when control
// must end. Rules (issue 9):
//   - the driver's brake (on its rising edge), accelerator or steering override, or a DBW fault:
//     disengage now (hand back);
//   - rimodo's input stale (older than max_input_age_s), invalid (VALID = 0) or corrupt (bad
//     COUNTER/CRC), or the DBW state stale: ramp down to a stop at ramp_decel_mps2, then disengage;
//   - not-a-number anywhere is rejected; no command leaves outside the limits.
// Pure: it judges the inputs it is given at the time it is given.
#pragma once

#include <cstdint>
#include <string>

#include "common/expected.h"

namespace rimodo::control {

using TimeNs = int64_t;

struct SpeedInput {
  TimeNs t_ns = 0;
  double speed_mps = 0.0;
  bool valid = false;   // RIMODO_SPEED.VALID
  bool e2e_ok = true;   // its CRC and COUNTER checked out
};

struct DbwState {
  TimeNs t_ns = 0;
  bool engaged = false, brake_pedal = false, accel_pedal = false, steer_override = false, fault = false;
  bool e2e_ok = true;
};

enum class Disengagement {
  kNone = 0,
  kDriverBrake,
  kDriverAccelerator,
  kDriverSteering,
  kDbwFault,
  kDbwStale,
  kInputStale,
  kInputInvalid,
  kInputCorrupt,
  kNotANumber,
  kCancel,  // the driver's CRUISE_SETPOINT.CANCEL
};
const char* ToString(Disengagement d);

class SafetyGate {
 public:
  struct Options {
    double max_input_age_s = 0.1;     // rimodo input older than this is stale
    double max_dbw_age_s = 0.1;
    double ramp_decel_mps2 = 2.0;     // the ramp down to a stop
    double max_accel_mps2 = 2.0;      // command limits
    double max_decel_mps2 = 3.5;
    double max_steer_rad = 0.6;
    double max_steer_rate_radps = 0.7;
    Status Check() const;
  };
  enum class Verdict { kOk, kInvalid, kStale, kNotANumber, kCorrupt };
  enum class Action { kContinue, kRampDown, kDisengage };
  struct Decision {
    Action action = Action::kContinue;
    Disengagement reason = Disengagement::kNone;
  };

  // The options must pass Check(); the constructor does not check them: the owner
  // (ControlLoop::Options::Check) checks them once at start-up.
  explicit SafetyGate(const Options& options);
  // rimodo's speed input at now_ns.
  Verdict Check(const SpeedInput& input, TimeNs now_ns) const;
  static const char* ToString(Verdict v);
  // The driver and the DBW ECU, then rimodo's input: what control must do now. The brake counts
  // on its rising edge only (a brake held while engaging does not disengage every step).
  Decision Evaluate(const DbwState& dbw, const SpeedInput& speed, TimeNs now_ns);
  // Clamps a command to the limits; NaN becomes the safe value (0 acceleration, the present angle).
  double LimitAccel(double accel_mps2) const;
  double LimitSteer(double steer_rad, double previous_rad, double dt_s) const;
  const Options& options() const { return options_; }

 private:
  Options options_;
  bool brake_was_pressed_ = false;
};

}  // namespace rimodo::control
