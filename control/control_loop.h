// The controllers behind their safety gate, one step at a time: what `rimodo control` (and the
// closed-loop simulation) runs at 50 Hz. Inputs are what the CAN side decoded, with their times;
// outputs are the longitudinal and steering commands and, when control ends, why.
//   engage:     CRUISE_SETPOINT.ENGAGE's rising edge (or auto_engage once the inputs are good);
//   hand back:  the gate's driver / DBW-fault causes and CANCEL: commands disabled at once;
//   ramp down:  stale / invalid / corrupt / uncertain rimodo input, a stale RIMODO_STATUS or DBW
//               state, a not-a-number set speed, a CRUISE_SETPOINT older than max_setpoint_age_s
//               (the driver's wish is unknown, and so is whether CANCEL was sent: stop rather than
//               hold the old set speed): decelerate at ramp_decel_mps2 from the last good speed
//               (open loop: the speed is not to be trusted), hold the brake once stopped, then
//               disengage;
//   limited:    rimodo degraded (safety_gate.h): the set speed capped at degraded_max_speed_mps,
//               the reason in ControlOutputs::limited, each entry counted (limitations()).
// Every reason is a Disengagement; each hand back or ramp's end is counted by its reason.
#pragma once

#include <Eigen/Core>
#include <array>
#include <optional>

#include "common/expected.h"
#include "control/cruise_controller.h"
#include "control/path.h"
#include "control/pure_pursuit.h"
#include "control/safety_gate.h"

namespace rimodo::control {

struct PoseInput {
  TimeNs t_ns = 0;
  Eigen::Vector3d pose = Eigen::Vector3d::Zero();  // x_m, y_m, yaw_rad in rimodo's local frame
  bool valid = false;
};

struct SetpointInput {
  TimeNs t_ns = 0;
  double set_speed_mps = 0.0;
  bool engage = false, cancel = false;
  bool present = false;  // a CRUISE_SETPOINT has been received
};

struct ControlInputs {
  TimeNs now_ns = 0;
  SpeedInput speed;
  double accel_mps2 = 0.0;
  PoseInput pose;
  DbwState dbw;
  SetpointInput setpoint;
  StatusInput status;  // RIMODO_STATUS page 0
};

struct SteerCommand {
  bool enable = false;
  double steer_rad = 0.0;
  double curvature_1pm = 0.0;
};

struct ControlOutputs {
  LongCommand longitudinal;
  SteerCommand steer;
  bool engaged = false;
  bool ramping = false;
  Disengagement disengaged = Disengagement::kNone;  // this step's, if control ended now
  Disengagement ramp_reason = Disengagement::kNone;  // while ramping: why
  Disengagement limited = Disengagement::kNone;      // while engaged and limited: why
  double cross_track_m = 0.0;
};

class ControlLoop {
 public:
  struct Options {
    CruiseController::Options cruise;
    SafetyGate::Options gate;
    PurePursuit::Options trajectory;
    double set_speed_mps = 0.0;     // without CRUISE_SETPOINT
    bool auto_engage = false;       // engage once the inputs are good (simulation, benches)
    bool steering = true;           // follow the path (if one is given)
    double ramp_hold_s = 1.0;       // brake held this long at the ramp's end before disengaging
    // The open-loop ramp keeps decelerating this long past its own zero (the stale input's age and
    // the actuator's delay), so the hold brake never meets a moving car.
    double ramp_margin_s = 0.5;
    // A CRUISE_SETPOINT (100 ms) older than this, once one was received: ramp down; no engaging.
    double max_setpoint_age_s = 0.5;
    Status Check() const;
  };
  // The options must pass Check(); the constructor does not check them: the owner
  // (the service's config (ServiceConfig::Check) or the closed loop) checks them once at start-up.
  ControlLoop(const Options& options, std::optional<Path> path);

  ControlOutputs Step(const ControlInputs& in, double dt_s);
  // A path to follow from now on (its frame: rimodo's, known once RIMODO_ORIGIN is).
  void SetPath(Path path);
  bool engaged() const { return engaged_; }
  const SafetyGate& gate() const { return gate_; }
  uint64_t engagements() const { return engagements_; }
  uint64_t disengagements(Disengagement d) const { return disengagements_[static_cast<size_t>(d)]; }
  // How often the commands became limited for this reason (while engaged).
  uint64_t limitations(Disengagement d) const { return limitations_[static_cast<size_t>(d)]; }
  uint64_t rejected_setpoints() const { return rejected_setpoints_; }
  uint64_t stale_setpoints() const { return stale_setpoints_; }  // steps with a stale set point

 private:
  void End(Disengagement why, ControlOutputs* out);
  Options options_;
  SafetyGate gate_;
  CruiseController cruise_;
  std::optional<PurePursuit> pursuit_;
  bool engaged_ = false, engage_was_ = false;
  double set_speed_mps_;
  // Ramp-down state.
  bool ramping_ = false;
  Disengagement ramp_reason_ = Disengagement::kNone;
  double ramp_speed_mps_ = 0.0, ramp_stopped_s_ = 0.0;
  double last_good_speed_mps_ = 0.0;
  double steer_rad_ = 0.0;
  bool path_done_ = false;  // at the path's end: stop there, whatever the set point says
  Disengagement limited_ = Disengagement::kNone;
  uint64_t engagements_ = 0, rejected_setpoints_ = 0, stale_setpoints_ = 0;
  static constexpr size_t kReasons = static_cast<size_t>(Disengagement::kCount);
  std::array<uint64_t, kReasons> disengagements_{}, limitations_{};
};

}  // namespace rimodo::control
