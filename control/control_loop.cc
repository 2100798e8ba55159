#include "control/control_loop.h"

#include <algorithm>
#include <cmath>
#include <string>

namespace rimodo::control {

Status ControlLoop::Options::Check() const {
  if (Status s = cruise.Check(); !s.ok()) return s;
  if (Status s = gate.Check(); !s.ok()) return s;
  if (Status s = trajectory.Check(); !s.ok()) return s;
  if (!(set_speed_mps >= 0.0) || !std::isfinite(set_speed_mps)) return MakeError("control.set_speed_mps: must be >= 0");
  if (!(ramp_hold_s >= 0.0) || !std::isfinite(ramp_hold_s)) return MakeError("control.ramp_hold_s: must be >= 0");
  if (!(ramp_margin_s >= 0.0) || !std::isfinite(ramp_margin_s)) {
    return MakeError("ControlLoop::Options::ramp_margin_s (not a config key): must be >= 0");
  }
  // Bounded: beyond this a lost set point (and with it the driver's CANCEL) goes unnoticed.
  if (!(max_setpoint_age_s > 0.0 && max_setpoint_age_s <= 5.0)) {
    return MakeError("control.max_setpoint_age_s: must be in (0, 5], got " + std::to_string(max_setpoint_age_s));
  }
  return Status::Ok();
}

ControlLoop::ControlLoop(const Options& options, std::optional<Path> path)
    : options_(options), gate_(options.gate), cruise_(options.cruise), set_speed_mps_(options.set_speed_mps) {
  if (path) pursuit_.emplace(options.trajectory, std::move(*path));
}

void ControlLoop::SetPath(Path path) {
  pursuit_.emplace(options_.trajectory, std::move(path));
  path_done_ = false;
}

void ControlLoop::End(Disengagement why, ControlOutputs* out) {
  if (engaged_) {
    ++disengagements_[static_cast<size_t>(why)];
    out->disengaged = why;
  }
  engaged_ = false;
  ramping_ = false;
  limited_ = Disengagement::kNone;
  cruise_.Disengage();
  if (pursuit_) pursuit_->Reset();
  out->longitudinal = LongCommand{};
  out->steer = SteerCommand{};
}

ControlOutputs ControlLoop::Step(const ControlInputs& in, double dt_s) {
  ControlOutputs out;
  // The set speed: from CRUISE_SETPOINT when there is one; a not-a-number is refused, and so is
  // one too old to say what the driver wants now.
  bool nan_setpoint = false;
  const bool stale_setpoint =
      in.setpoint.present && static_cast<double>(in.now_ns - in.setpoint.t_ns) * 1e-9 > options_.max_setpoint_age_s;
  if (stale_setpoint) ++stale_setpoints_;
  if (in.setpoint.present && !stale_setpoint) {
    if (std::isfinite(in.setpoint.set_speed_mps) && in.setpoint.set_speed_mps >= 0.0) {
      set_speed_mps_ = in.setpoint.set_speed_mps;
    } else {
      nan_setpoint = true;
      ++rejected_setpoints_;
    }
  }
  const bool fresh_setpoint = in.setpoint.present && !stale_setpoint;
  const bool engage_edge = fresh_setpoint && in.setpoint.engage && !engage_was_;
  if (!stale_setpoint) engage_was_ = in.setpoint.present && in.setpoint.engage;
  const SafetyGate::Decision d = gate_.Evaluate(in.dbw, in.speed, in.status, in.now_ns);
  const bool speed_ok = gate_.Check(in.speed, in.now_ns) == SafetyGate::Verdict::kOk;
  if (speed_ok) last_good_speed_mps_ = in.speed.speed_mps;
  const bool may_run = d.action == SafetyGate::Action::kContinue || d.action == SafetyGate::Action::kLimit;

  if (!engaged_) {
    const bool want = engage_edge || (options_.auto_engage && engagements_ == 0);
    if (!want || !may_run || nan_setpoint || stale_setpoint) return out;
    engaged_ = true;
    ++engagements_;
    cruise_.Engage(in.speed.speed_mps, in.accel_mps2);
    steer_rad_ = 0.0;
    path_done_ = false;
  }
  // Engaged: the driver and the DBW ECU first.
  if (fresh_setpoint && in.setpoint.cancel) {
    End(Disengagement::kCancel, &out);
    return out;
  }
  if (d.action == SafetyGate::Action::kDisengage) {
    End(d.reason, &out);
    return out;
  }
  if (!ramping_ && (d.action == SafetyGate::Action::kRampDown || nan_setpoint || stale_setpoint)) {
    ramping_ = true;
    ramp_reason_ = d.action == SafetyGate::Action::kRampDown ? d.reason
                   : nan_setpoint                             ? Disengagement::kNotANumber
                                                              : Disengagement::kSetpointStale;
    ramp_speed_mps_ = last_good_speed_mps_;
    ramp_stopped_s_ = 0.0;
  }
  // Limited while rimodo is degraded (a ramp overrides it): counted on each entry (or change of reason).
  const Disengagement limited = !ramping_ && d.action == SafetyGate::Action::kLimit ? d.reason : Disengagement::kNone;
  if (limited != Disengagement::kNone && limited != limited_) ++limitations_[static_cast<size_t>(limited)];
  limited_ = limited;
  out.engaged = true;
  out.limited = limited;
  const LongitudinalModel& model = cruise_.model();
  if (ramping_) {
    // Open loop from the last good speed: decelerate at the ramp's rate, then hold.
    out.ramping = true;
    out.ramp_reason = ramp_reason_;
    ramp_speed_mps_ = std::max(0.0, ramp_speed_mps_ - options_.gate.ramp_decel_mps2 * dt_s);
    if (ramp_speed_mps_ == 0.0) ramp_stopped_s_ += dt_s;
    out.longitudinal.enable = true;
    out.longitudinal.state = CruiseState::kStopping;
    if (ramp_stopped_s_ <= options_.ramp_margin_s) {
      out.longitudinal.accel_mps2 = -options_.gate.ramp_decel_mps2;
      out.longitudinal.pedals = model.PedalsFor(-options_.gate.ramp_decel_mps2, ramp_speed_mps_);
    } else {
      out.longitudinal.pedals.brake_pct = options_.cruise.hold_brake_pct;
      if (ramp_stopped_s_ >= options_.ramp_margin_s + options_.ramp_hold_s) {
        const Disengagement why = ramp_reason_;
        End(why, &out);
        out.longitudinal.pedals.brake_pct = 0.0;
        return out;
      }
    }
  } else {
    double set = path_done_ ? 0.0 : set_speed_mps_;
    if (limited != Disengagement::kNone) set = std::min(set, options_.gate.degraded_max_speed_mps);
    out.longitudinal = cruise_.Step(in.speed.speed_mps, in.accel_mps2, set, dt_s);
  }
  out.longitudinal.accel_mps2 = gate_.LimitAccel(out.longitudinal.accel_mps2);
  // Steering: pure pursuit on the pose while it is valid and fresh; otherwise the wheel is held.
  if (pursuit_ && options_.steering) {
    const bool pose_ok = in.pose.valid && in.pose.pose.allFinite() &&
                         static_cast<double>(in.now_ns - in.pose.t_ns) * 1e-9 <= options_.gate.max_input_age_s;
    double steer = steer_rad_;
    if (pose_ok) {
      const PurePursuit::Output pp = pursuit_->Step(in.pose.pose, last_good_speed_mps_, dt_s);
      if (pp.done) path_done_ = true;  // the path's end: stop there (the cruise plans down to 0)
      if (!path_done_) {
        steer = pp.steer_rad;
        out.cross_track_m = pp.cross_track_m;
      }
    }
    steer_rad_ = gate_.LimitSteer(steer, steer_rad_, dt_s);
    out.steer.enable = true;
    out.steer.steer_rad = steer_rad_;
    out.steer.curvature_1pm = std::tan(steer_rad_) / options_.trajectory.wheelbase_m;
  }
  return out;
}

}  // namespace rimodo::control
