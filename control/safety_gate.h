// The safety gate between the controllers and the bus: what may be commanded, and when control
// must end. Rules (issues 9 and 16), in this order:
//   - the driver's brake (on its rising edge), accelerator or steering override, or a DBW fault:
//     disengage now (hand back);
//   - the DBW state stale or corrupt: ramp down to a stop at ramp_decel_mps2, then disengage;
//   - rimodo's speed corrupt (bad CRC, or a protected message without E2E) or not a number: ramp
//     down;
//   - rimodo says its output is wrong: RIMODO_STATUS STATE fault, or RIMODO_SPEED.SOURCE none (or
//     a value the DBC does not define): hand back at once. The open-loop ramp would start from a
//     speed rimodo no longer vouches for, and nothing it publishes tells when the car stands;
//   - the speed invalid (VALID = 0), stale (older than max_input_age_s), uncertain
//     (SPEED_STD_MPS above max_speed_std_mps), or RIMODO_STATUS absent or older than
//     max_status_age_s: ramp down;
//   - rimodo degraded: the speed from one sensor only (SOURCE speedometer or one_wheel: nothing
//     cross-checks it), STATE init or calibrating, or STATE degraded with one of the speed's own
//     inputs lost (HEALTH_GYRO_L/R or HEALTH_SPEEDOMETER stale or invalid): limited, the set speed
//     capped at degraded_max_speed_mps (the cruise keeps its closed loop on that speed; engaging
//     is allowed, within the cap). A STATE degraded by GNSS or the heading alone concerns the pose
//     (RIMODO_POSE.VALID and its age govern the steering), not the speed: no cap;
//   - not-a-number anywhere is rejected; no command leaves outside the limits.
// The SOURCE, SPEED_STD_MPS and STATUS rules apply to rimodo's speed only (not to the speedometer
// of the comparison run: SpeedInput::from_rimodo). The COUNTER rule of the inputs (AUTOSAR E2E
// profile 1, MaxDeltaCounter) is the input monitor's (can/input_monitor.h), which the control node
// applies before a frame's values reach the gate.
// Pure: it judges the inputs it is given at the time it is given.
#pragma once

#include <cstdint>
#include <string>

#include "common/expected.h"

namespace rimodo::control {

using TimeNs = int64_t;

// RIMODO_SPEED.SOURCE as the DBC's value table numbers it (estimator::SpeedSource; the control
// node asserts they agree).
enum class SpeedSource { kNone = 0, kWheelImu = 1, kSpeedometer = 2, kFused = 3, kOneWheelFused = 4, kOneWheel = 5 };
// RIMODO_STATUS page 0 STATE (estimator::EstimatorState).
enum class RimodoState { kInit = 0, kCalibrating = 1, kRunning = 2, kDegraded = 3, kFault = 4 };

struct SpeedInput {
  TimeNs t_ns = 0;
  double speed_mps = 0.0;
  bool valid = false;   // RIMODO_SPEED.VALID
  bool e2e_ok = true;   // its CRC checked out and it was protected
  // RIMODO_SPEED.SOURCE and SPEED_STD_MPS; a raw SOURCE outside the table is kept as its number
  // (and handed back on). Judged only while from_rimodo.
  SpeedSource source = SpeedSource::kNone;
  double speed_std_mps = 0.0;
  bool from_rimodo = true;  // false: the car's speedometer (the comparison run), no SOURCE/STD/STATUS
};

// RIMODO_STATUS page 0, the newest intact one.
struct StatusInput {
  TimeNs t_ns = 0;
  RimodoState state = RimodoState::kInit;  // a raw STATE outside the table is kept as its number
  bool speed_input_lost = false;           // HEALTH_GYRO_L, _R or HEALTH_SPEEDOMETER stale or invalid
  bool present = false;                    // one has been received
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
  // Issue 16: what rimodo itself says, and the set point's age.
  kRimodoFault,      // RIMODO_STATUS STATE fault: hand back
  kSourceNone,       // RIMODO_SPEED.SOURCE none (or undefined): hand back
  kSpeedUncertain,   // SPEED_STD_MPS above max_speed_std_mps: ramp down
  kStatusStale,      // RIMODO_STATUS absent or older than max_status_age_s: ramp down
  kSetpointStale,    // CRUISE_SETPOINT older than max_setpoint_age_s: ramp down
  kSourceDegraded,   // SOURCE speedometer or one_wheel: limited (not a disengagement)
  kRimodoDegraded,   // STATE init or calibrating, or degraded in the speed's inputs: limited (not a disengagement)
  kCount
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
    // Issue 16.
    double max_speed_std_mps = 0.3;       // RIMODO_SPEED.SPEED_STD_MPS above this: ramp down
    double max_status_age_s = 0.5;        // RIMODO_STATUS (100 ms) older than this: ramp down
    double degraded_max_speed_mps = 5.0;  // the set speed's cap while rimodo is degraded
    Status Check() const;
  };
  enum class Verdict { kOk, kInvalid, kStale, kNotANumber, kCorrupt, kNoSource, kUncertain };
  enum class Action { kContinue, kLimit, kRampDown, kDisengage };
  struct Decision {
    Action action = Action::kContinue;
    Disengagement reason = Disengagement::kNone;
  };

  // The options must pass Check(); the constructor does not check them: the owner
  // (ControlLoop::Options::Check) checks them once at start-up.
  explicit SafetyGate(const Options& options);
  // rimodo's speed input at now_ns: whether its value may be used (a degraded SOURCE may).
  Verdict Check(const SpeedInput& input, TimeNs now_ns) const;
  static const char* ToString(Verdict v);
  // The driver and the DBW ECU, then rimodo's speed and status: what control must do now (kLimit:
  // go on with the set speed capped). The brake counts on its rising edge only (a brake held
  // while engaging does not disengage every step).
  Decision Evaluate(const DbwState& dbw, const SpeedInput& speed, const StatusInput& status, TimeNs now_ns);
  // Clamps a command to the limits; NaN becomes the safe value (0 acceleration, the present angle).
  double LimitAccel(double accel_mps2) const;
  double LimitSteer(double steer_rad, double previous_rad, double dt_s) const;
  const Options& options() const { return options_; }

 private:
  Options options_;
  bool brake_was_pressed_ = false;
};

}  // namespace rimodo::control
