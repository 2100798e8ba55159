#include "control/safety_gate.h"

#include <algorithm>
#include <cmath>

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
  return Status::Ok();
}

SafetyGate::SafetyGate(const Options& options) : options_(options) {}

SafetyGate::Verdict SafetyGate::Check(const SpeedInput& input, TimeNs now_ns) const {
  if (!input.e2e_ok) return Verdict::kCorrupt;
  if (!std::isfinite(input.speed_mps)) return Verdict::kNotANumber;
  if (!input.valid) return Verdict::kInvalid;
  if (static_cast<double>(now_ns - input.t_ns) * 1e-9 > options_.max_input_age_s) return Verdict::kStale;
  return Verdict::kOk;
}

const char* SafetyGate::ToString(Verdict v) {
  switch (v) {
    case Verdict::kOk: return "ok";
    case Verdict::kInvalid: return "input invalid";
    case Verdict::kStale: return "input stale";
    case Verdict::kNotANumber: return "input not a number";
    case Verdict::kCorrupt: return "input corrupt";
  }
  return "?";
}

SafetyGate::Decision SafetyGate::Evaluate(const DbwState& dbw, const SpeedInput& speed, TimeNs now_ns) {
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
  switch (Check(speed, now_ns)) {
    case Verdict::kOk: return {};
    case Verdict::kStale: return {Action::kRampDown, Disengagement::kInputStale};
    case Verdict::kInvalid: return {Action::kRampDown, Disengagement::kInputInvalid};
    case Verdict::kCorrupt: return {Action::kRampDown, Disengagement::kInputCorrupt};
    case Verdict::kNotANumber: return {Action::kRampDown, Disengagement::kNotANumber};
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
