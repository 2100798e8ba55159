// Driving scenarios: a path made of segments of constant curvature and a speed profile, for a
// vehicle with given wheels. The simulator turns one into ground truth and sensor data.
#pragma once

#include <string>
#include <string_view>
#include <vector>

#include "common/expected.h"

namespace rimodo::sim {

struct PathSegment {
  double length_m = 0.0;
  double curvature_1pm = 0.0;  // 1 / turn radius, positive = left turn
};

// One leg of a timeline profile: move towards target_mps (negative = reverse) at the acceleration
// limits, then hold it, for duration_s in all.
struct SpeedLeg {
  double duration_s = 0.0;
  double target_mps = 0.0;
};

struct Scenario {
  enum class Profile {
    kDriveThePath,  // still, accelerate to cruise, brake to stop exactly at the path's end, still
    kTimeline,      // follow `timeline`; the path is followed by distance (forward or back)
  };
  std::string name;
  std::string description;
  std::string vehicle = "husky";  // "husky" or "e2o": which car (DIR/rimodo.toml's comment, its GNSS prior)
  std::vector<PathSegment> path;
  Profile profile = Profile::kDriveThePath;
  std::vector<SpeedLeg> timeline;
  double cruise_speed_mps = 1.5;
  double accel_mps2 = 0.4;       // speeding up
  double decel_mps2 = 0.4;       // braking
  // A driver (or a cruise control on a road with grades) does not hold a speed exactly: on a
  // timeline leg with a non-zero target the speed wanders by up to +-hold_ripple_mps (two
  // incommensurate sines, the slower of period hold_ripple_period_s).
  double hold_ripple_mps = 0.0;
  double hold_ripple_period_s = 20.0;
  double still_start_s = 4.0;    // standstill before moving (the bias window needs it)
  double still_end_s = 3.0;
  double wheel_radius_m = 0.165; // nominal; the true rolling radii differ per seed (RecordingOptions)
  double track_m = 0.555;
  double initial_yaw_rad = 0.0;  // ENU, counter-clockwise from east
  // Where the local frame's origin lies on the Earth (for the GNSS sensor).
  double origin_lat_deg = 22.3149;  // IIT Kharagpur, where the paper's Husky drove
  double origin_lon_deg = 87.3105;
  // The car carries an RTK receiver (GnssModel::rtk) instead of a consumer one.
  bool rtk_receiver = false;

  double PathLength() const;
  Status Check() const;
};

// The built-in scenarios (ScenarioNames() lists them): husky-loop (the paper's ~250 m loop at
// 1.5 m/s), husky-short (the demo's ~90 m loop), husky-straight (12 m, for quick end-to-end tests),
// e2o-urban (small electric car, 0-50 km/h with stops and turns: the wheel gyro saturates above
// about 35 km/h), e2o-rtk (the same drive with an RTK receiver), standstill (60 s), reverse-parking (below 1 km/h and in reverse), long-cruise
// (10 min at a steady 30 km/h), hour-drive (an hour of e2o-urban's speed cycle: the throughput
// benchmark).
Expected<Scenario> FindScenario(std::string_view name);
std::vector<std::string> ScenarioNames();

}  // namespace rimodo::sim
