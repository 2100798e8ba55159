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
#include "sim/fault_injector.h"

namespace rimodo::service {

struct ClosedLoopOptions {
  uint64_t seed = 1;
  double duration_s = 60.0;       // of driving, after the standstill the bias needs
  double standstill_s = 5.0;      // before engaging
  double set_speed_mps = 2.0;
  ControlNodeOptions::SpeedSource speed_source = ControlNodeOptions::SpeedSource::kRimodo;
  // Follow a scenario's path (husky-loop: the husky-style loop; e2o-urban: the town drive's turns,
  // as far as its speed cycle goes), on the pose ControlNodeOptions::pose_frame names; "": straight on.
  std::string track;
  // How the path is given: relative to the car's pose at engagement (PathFrame::kStart), or in
  // WGS84 (moved into rimodo's map frame when RIMODO_ORIGIN names it; PathFrame::kMap).
  enum class TrackFrame { kStart, kWgs84 } track_frame = TrackFrame::kStart;
  // Faults, at these times after engaging (negative: none).
  double brake_at_s = -1.0;          // the driver presses the brake
  double stale_speed_at_s = -1.0;    // RIMODO_SPEED stops reaching the controller
  double bad_crc_at_s = -1.0;        // RIMODO_SPEED arrives with a bad CRC from then on
  double nan_setpoint_at_s = -1.0;   // CRUISE_SETPOINT carries a not-a-number set speed
  // The car's sensors' faults (stream_fault_injector.h: the wheels' value faults), START after engaging.
  std::vector<sim::FaultSpec> sensor_faults;
  std::filesystem::path bus_log;     // if set: every frame on the bus, candump -L
  // If set: the plant's truth at 100 Hz, as sim/recording.h's truth.csv (t_s,x_m,y_m,yaw_rad,
  // speed_mps,lat_deg,lon_deg), for `rimodo eval --truth` on the bus log.
  std::filesystem::path truth_csv;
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
  // The truth's lateral jerk (d/dt of speed x yaw rate, 50 Hz) while scored: its largest, and its
  // largest within 2 s after a re-anchoring of the path (reanchors: how many were taken).
  double lateral_jerk_max_mps3 = 0.0, reanchor_jerk_max_mps3 = 0.0;
  uint64_t reanchors = 0;
  double distance_m = 0.0;
  // rimodo's check of the speed's change against DBW_LONG_CMD: windows compared, and how often the
  // car did not move as commanded while the other sources agreed.
  uint64_t rimodo_command_checks = 0, rimodo_command_outvoted = 0;
  std::vector<ClosedLoopEvent> disengagements;
  bool engaged_at_end = false;
  double final_speed_mps = 0.0;
  double stopped_after_s = -1.0;    // after the first fault: time until the car stood still
  double min_accel_after_fault_mps2 = 0.0;  // the hardest true deceleration from then on
  double max_speed_after_fault_mps = 0.0;   // the fastest the car went from then on
  // From 2 s after the first fault (the exclusion's transient past) while control is engaged: the
  // true speed against the set speed.
  double speed_rms_error_after_fault_mps = 0.0;
  // RIMODO_SPEED frames with VALID=1 and |SPEED_MPS - truth| > max(3 SPEED_STD_MPS, 0.05 m/s) later
  // than 0.3 s after the first fault (issue 16's misleading frames), and how many were VALID=1.
  uint64_t misleading_frames_after_fault = 0, valid_frames_after_fault = 0;
  // What rimodo said after the first fault: the SOURCEs of RIMODO_SPEED (a bit per value), the
  // integrity checks' findings (RIMODO_STATUS SPEED_FAULT, a bit per value) and its STATEs.
  uint32_t rimodo_sources_after_fault = 0, rimodo_speed_faults_after_fault = 0, rimodo_states_after_fault = 0;
  // What control did after it: the reasons it limited for and ramped down for (a bit per Disengagement).
  uint32_t limited_after_fault = 0, ramped_after_fault = 0;
  uint64_t frames = 0;
};

// The simulated e2o's config (sim/scenario.cc's car, as tests/bench/e2o.toml configures it), with
// its ESC yaw-rate sensor (sim/sensor_models.h YawRateModel) for the heading.
ServiceConfig SimulatedE2oConfig();

Expected<ClosedLoopResult> RunClosedLoop(const ClosedLoopOptions& options, const ServiceConfig& config,
                                         const ControlNodeOptions& control);

}  // namespace rimodo::service
