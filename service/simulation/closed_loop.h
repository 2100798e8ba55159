// The whole loop in one process on simulated time: the plant (sim/vehicle_plant.h) -> its sensors
// (sim/sensor_suite.h) as CAN frames -> rimodo's pipeline -> RIMODO_SPEED / RIMODO_POSE -> the
// controllers (control_node.h) -> DBW_LONG_CMD / DBW_STEER_CMD -> the plant, with a DBW ECU that
// reports the driver and a driver's set point. Deterministic (one seed, one result), for tests
// and the control benchmark; `rimodo sim --closed-loop` runs it. Faults can be injected.
#pragma once

#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "common/expected.h"
#include "control/safety_gate.h"
#include "service/node/config.h"
#include "service/node/control_node.h"

namespace rimodo::service {

struct ClosedLoopOptions {
  uint64_t seed = 1;
  double duration_s = 60.0;       // of driving, after the standstill the bias needs
  double standstill_s = 5.0;      // before engaging
  double set_speed_mps = 2.0;
  ControlNodeOptions::SpeedSource speed_source = ControlNodeOptions::SpeedSource::kRimodo;
  // Follow the husky-style loop (sim scenario husky-loop's path) with RIMODO_POSE; else straight on.
  bool track_loop = false;
  // Faults, at these times after engaging (negative: none).
  double brake_at_s = -1.0;          // the driver presses the brake
  double stale_speed_at_s = -1.0;    // RIMODO_SPEED stops reaching the controller
  double bad_crc_at_s = -1.0;        // RIMODO_SPEED arrives with a bad CRC from then on
  double nan_setpoint_at_s = -1.0;   // CRUISE_SETPOINT carries a not-a-number set speed
  std::filesystem::path bus_log;     // if set: every frame on the bus, candump -L
};

struct ClosedLoopEvent {
  double t_s;  // since engaging
  control::Disengagement reason;
};

struct ClosedLoopResult {
  // Steady-state speed against the set speed (from settle_s after engaging to the end).
  double speed_rms_error_mps = 0.0, speed_peak_error_mps = 0.0;
  double oscillation_amplitude_mps = 0.0, oscillation_period_s = 0.0;  // half peak-to-peak; mean up-crossing period
  double pedal_activity_pct_per_s = 0.0;  // sum |d throttle| + |d brake| per second
  uint64_t pedal_switches = 0;            // throttle <-> brake changes
  // track_loop only: the car's true position against the path (what the issue scores), and the
  // pose the controller saw against the path (what the controller can do: the difference is
  // rimodo's pose error, GNSS's slow error above all).
  double cross_track_rms_m = 0.0, cross_track_max_m = 0.0;
  double pose_cross_track_rms_m = 0.0, pose_cross_track_max_m = 0.0;
  double distance_m = 0.0;
  std::vector<ClosedLoopEvent> disengagements;
  bool engaged_at_end = false;
  double final_speed_mps = 0.0;
  double stopped_after_s = -1.0;    // after the first fault: time until the car stood still
  double min_accel_after_fault_mps2 = 0.0;  // the hardest true deceleration from then on
  uint64_t frames = 0;
};

Expected<ClosedLoopResult> RunClosedLoop(const ClosedLoopOptions& options, const ServiceConfig& config,
                                         const ControlNodeOptions& control);

}  // namespace rimodo::service
