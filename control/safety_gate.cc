#include "control/safety_gate.h"

#include <algorithm>
#include <cmath>
#include <string>
#include <tuple>

namespace rimodo::control {

const char* ToString(Disengagement d) {
  switch (d) {
    case Disengagement::kNone: return "none";
    case Disengagement::kDriverBrake: return "driver brake";
    case Disengagement::kDriverAccelerator: return "driver accelerator";
    case Disengagement::kDriverSteering: return "driver steering";
    case Disengagement::kDbwFault: return "DBW fault";
    case Disengagement::kDbwStale: return "DBW state stale";
    case Disengagement::kInputStale: return "rimodo input stale";
    case Disengagement::kInputInvalid: return "rimodo input invalid";
    case Disengagement::kInputCorrupt: return "rimodo input corrupt (CRC/COUNTER)";
    case Disengagement::kNotANumber: return "not a number";
    case Disengagement::kCancel: return "driver cancel";
    case Disengagement::kRimodoFault: return "rimodo STATE fault";
    case Disengagement::kSourceNone: return "rimodo speed has no source";
    case Disengagement::kSpeedUncertain: return "rimodo speed too uncertain (SPEED_STD_MPS)";
    case Disengagement::kStatusStale: return "rimodo status stale";
    case Disengagement::kSetpointStale: return "set point stale";
    case Disengagement::kSourceDegraded: return "rimodo speed from one sensor only";
    case Disengagement::kRimodoDegraded: return "rimodo not running or its speed's inputs degraded (STATUS)";
    case Disengagement::kCount: break;
  }
  return "?";
}

Status SafetyGate::Options::Check() const {
  // The command limits are the planner's and the steering's: named by the keys that set them.
  for (auto [v, name] : {std::pair{max_input_age_s, "control.max_input_age_s"}, {max_dbw_age_s, "control.max_dbw_age_s"},
                         {ramp_decel_mps2, "control.ramp_decel_mps2"}, {max_accel_mps2, "cruise.max_accel_mps2"},
                         {max_decel_mps2, "cruise.max_decel_mps2"}, {max_steer_rad, "trajectory.max_steer_deg"},
                         {max_steer_rate_radps, "trajectory.max_steer_rate_degps"}}) {
    if (!(v > 0.0) || !std::isfinite(v)) return MakeError(std::string(name) + ": must be > 0, got " + std::to_string(v));
  }
  if (ramp_decel_mps2 > max_decel_mps2) return MakeError("control.ramp_decel_mps2: must be <= cruise.max_decel_mps2");
  // Bounded above too: beyond these the rule they set never fires (issue 16).
  for (auto [v, hi, name] : {std::tuple{max_speed_std_mps, 2.0, "control.max_speed_std_mps"},
                             {max_status_age_s, 5.0, "control.max_status_age_s"},
                             {degraded_max_speed_mps, 20.0, "control.degraded_max_speed_mps"}}) {
    if (!(v > 0.0 && v <= hi)) {
      return MakeError(std::string(name) + ": must be in (0, " + std::to_string(hi) + "], got " + std::to_string(v));
    }
  }
  return Status::Ok();
}

SafetyGate::SafetyGate(const Options& options) : options_(options) {}

namespace {
bool Defined(SpeedSource s) { return static_cast<int>(s) >= 0 && static_cast<int>(s) <= static_cast<int>(SpeedSource::kOneWheel); }
}  // namespace

SafetyGate::Verdict SafetyGate::Check(const SpeedInput& input, TimeNs now_ns) const {
  if (!input.e2e_ok) return Verdict::kCorrupt;
  if (!std::isfinite(input.speed_mps)) return Verdict::kNotANumber;
  if (input.from_rimodo && !std::isfinite(input.speed_std_mps)) return Verdict::kNotANumber;
  if (input.from_rimodo && (input.source == SpeedSource::kNone || !Defined(input.source))) return Verdict::kNoSource;
  if (!input.valid) return Verdict::kInvalid;
  if (static_cast<double>(now_ns - input.t_ns) * 1e-9 > options_.max_input_age_s) return Verdict::kStale;
  if (input.from_rimodo && input.speed_std_mps > options_.max_speed_std_mps) return Verdict::kUncertain;
  return Verdict::kOk;
}

const char* SafetyGate::ToString(Verdict v) {
  switch (v) {
    case Verdict::kOk: return "ok";
    case Verdict::kInvalid: return "input invalid";
    case Verdict::kStale: return "input stale";
    case Verdict::kNotANumber: return "input not a number";
    case Verdict::kCorrupt: return "input corrupt";
    case Verdict::kNoSource: return "input has no source";
    case Verdict::kUncertain: return "input too uncertain";
  }
  return "?";
}

SafetyGate::Decision SafetyGate::Evaluate(const DbwState& dbw, const SpeedInput& speed, const StatusInput& status,
                                          TimeNs now_ns) {
  const bool brake_edge = dbw.brake_pedal && !brake_was_pressed_;
  brake_was_pressed_ = dbw.brake_pedal;
  // The driver first, then the DBW ECU: these hand back at once.
  if (brake_edge) return {Action::kDisengage, Disengagement::kDriverBrake};
  if (dbw.accel_pedal) return {Action::kDisengage, Disengagement::kDriverAccelerator};
  if (dbw.steer_override) return {Action::kDisengage, Disengagement::kDriverSteering};
  if (dbw.fault) return {Action::kDisengage, Disengagement::kDbwFault};
  // Without a fresh DBW state nobody knows what the driver does: stop, as for bad input.
  if (!dbw.e2e_ok || static_cast<double>(now_ns - dbw.t_ns) * 1e-9 > options_.max_dbw_age_s) {
    return {Action::kRampDown, Disengagement::kDbwStale};
  }
  const Verdict v = Check(speed, now_ns);
  if (v == Verdict::kCorrupt) return {Action::kRampDown, Disengagement::kInputCorrupt};
  if (v == Verdict::kNotANumber) return {Action::kRampDown, Disengagement::kNotANumber};
  // rimodo says its output is wrong: hand back (a fault said in a status since gone stale too).
  const bool rimodo = speed.from_rimodo;
  const int state = static_cast<int>(status.state);
  const bool state_defined = state >= 0 && state <= static_cast<int>(RimodoState::kFault);
  if (rimodo && status.present && (status.state == RimodoState::kFault || !state_defined)) {
    return {Action::kDisengage, Disengagement::kRimodoFault};
  }
  switch (v) {
    case Verdict::kNoSource: return {Action::kDisengage, Disengagement::kSourceNone};
    case Verdict::kInvalid: return {Action::kRampDown, Disengagement::kInputInvalid};
    case Verdict::kStale: return {Action::kRampDown, Disengagement::kInputStale};
    case Verdict::kUncertain: return {Action::kRampDown, Disengagement::kSpeedUncertain};
    case Verdict::kOk:
    case Verdict::kCorrupt:
    case Verdict::kNotANumber: break;
  }
  if (!rimodo) return {};
  if (!status.present || static_cast<double>(now_ns - status.t_ns) * 1e-9 > options_.max_status_age_s) {
    return {Action::kRampDown, Disengagement::kStatusStale};
  }
  if (speed.source == SpeedSource::kSpeedometer || speed.source == SpeedSource::kOneWheel) {
    return {Action::kLimit, Disengagement::kSourceDegraded};
  }
  if (status.state == RimodoState::kInit || status.state == RimodoState::kCalibrating ||
      (status.state == RimodoState::kDegraded && status.speed_input_lost)) {
    return {Action::kLimit, Disengagement::kRimodoDegraded};
  }
  return {};
}

double SafetyGate::LimitAccel(double a) const {
  if (!std::isfinite(a)) return 0.0;
  return std::clamp(a, -options_.max_decel_mps2, options_.max_accel_mps2);
}

double SafetyGate::LimitSteer(double steer, double previous, double dt_s) const {
  const double prev = std::isfinite(previous) ? std::clamp(previous, -options_.max_steer_rad, options_.max_steer_rad) : 0.0;
  if (!std::isfinite(steer)) return prev;
  const double step = options_.max_steer_rate_radps * std::max(dt_s, 0.0);
  return std::clamp(std::clamp(steer, prev - step, prev + step), -options_.max_steer_rad, options_.max_steer_rad);
}

}  // namespace rimodo::control
