#include "sim/scenario.h"

#include <cmath>

namespace rimodo::sim {

namespace {

// A rounded rectangle: straights a and b joined by quarter turns of radius r, turning left.
std::vector<PathSegment> RoundedRectangle(double a_m, double b_m, double r_m) {
  const double quarter = 0.5 * M_PI * r_m;
  std::vector<PathSegment> p;
  for (int i = 0; i < 2; ++i) {
    p.push_back({a_m, 0.0});
    p.push_back({quarter, 1.0 / r_m});
    p.push_back({b_m, 0.0});
    p.push_back({quarter, 1.0 / r_m});
  }
  return p;
}

Scenario Husky() {
  Scenario s;
  s.wheel_radius_m = 0.165;  // Clearpath Husky: 330 mm wheels
  s.track_m = 0.555;
  return s;
}

Scenario E2o() {
  Scenario s;
  s.vehicle = "e2o";
  s.wheel_radius_m = 0.28;  // Mahindra e2o: 155/70 R13 tyres
  s.track_m = 1.3;
  s.accel_mps2 = 1.5;
  s.decel_mps2 = 2.0;
  return s;
}

constexpr double kKph = 1.0 / 3.6;

// e2o-urban's speed cycle in town (142 s: 0-50 km/h with stops), also hour-drive's.
const std::vector<SpeedLeg>& UrbanCycle() {
  static const std::vector<SpeedLeg> cycle = {
      {15.0, 30 * kKph}, {6.0, 15 * kKph},  {12.0, 30 * kKph}, {8.0, 0.0},  {6.0, 0.0},        {25.0, 50 * kKph},
      {10.0, 20 * kKph}, {15.0, 40 * kKph}, {10.0, 0.0},       {5.0, 0.0},  {20.0, 25 * kKph}, {10.0, 0.0}};
  return cycle;
}

}  // namespace

double Scenario::PathLength() const {
  double l = 0.0;
  for (const auto& seg : path) l += seg.length_m;
  return l;
}

Status Scenario::Check() const {
  // Scenarios are built in (no config file): the fields are named as in Scenario.
  const std::string at = "scenario " + name + ": ";
  if (path.empty()) return MakeError(at + "path: empty");
  for (const auto& seg : path) {
    if (!(seg.length_m > 0.0) || !std::isfinite(seg.length_m)) return MakeError(at + "path: a segment's length_m must be > 0");
    if (!std::isfinite(seg.curvature_1pm)) return MakeError(at + "path: a segment's curvature_1pm must be finite");
  }
  for (auto [v, field] : {std::pair{cruise_speed_mps, "cruise_speed_mps"}, {accel_mps2, "accel_mps2"}, {decel_mps2, "decel_mps2"},
                          {wheel_radius_m, "wheel_radius_m"}, {track_m, "track_m"},
                          {hold_ripple_period_s, "hold_ripple_period_s"}}) {
    if (!(v > 0.0) || !std::isfinite(v)) return MakeError(at + field + ": must be > 0, got " + std::to_string(v));
  }
  for (auto [v, field] : {std::pair{hold_ripple_mps, "hold_ripple_mps"}, {still_start_s, "still_start_s"},
                          {still_end_s, "still_end_s"}}) {
    if (!(v >= 0.0) || !std::isfinite(v)) return MakeError(at + field + ": must be >= 0, got " + std::to_string(v));
  }
  if (!std::isfinite(initial_yaw_rad)) return MakeError(at + "initial_yaw_rad: must be finite");
  if (!(origin_lat_deg >= -90.0 && origin_lat_deg <= 90.0)) return MakeError(at + "origin_lat_deg: must be -90..90");
  if (!(origin_lon_deg >= -180.0 && origin_lon_deg <= 180.0)) return MakeError(at + "origin_lon_deg: must be -180..180");
  // The simulator integrates at most 10 h (vehicle_simulator.cc).
  double duration_s = 0.0;
  if (profile == Profile::kTimeline) {
    if (timeline.empty()) return MakeError(at + "timeline: empty");
    for (const SpeedLeg& leg : timeline) {
      if (!(leg.duration_s > 0.0) || !std::isfinite(leg.duration_s)) return MakeError(at + "timeline: a leg's duration_s must be > 0");
      if (!std::isfinite(leg.target_mps)) return MakeError(at + "timeline: a leg's target_mps must be finite");
      duration_s += leg.duration_s;
    }
  } else {
    duration_s = still_start_s + PathLength() / cruise_speed_mps + cruise_speed_mps / accel_mps2 +
                 cruise_speed_mps / decel_mps2 + still_end_s;
  }
  if (!(duration_s < 30000.0)) return MakeError(at + "lasts " + std::to_string(duration_s) + " s: at most 30000 s");
  return Status::Ok();
}

namespace {

// e2o-urban's drive (FindScenario names it, and its RTK twin).
Scenario E2oUrban() {
  Scenario s = E2o();
  s.name = "e2o-urban";
  s.description = "Mahindra e2o in town: 0-50 km/h with stops and four turns (wheel gyro saturates above ~35 km/h)";
  s.hold_ripple_mps = 0.3;
  s.profile = Scenario::Profile::kTimeline;
  s.path = {{150.0, 0.0}, {0.5 * M_PI * 12.0, 1.0 / 12.0}, {250.0, 0.0}, {0.5 * M_PI * 15.0, -1.0 / 15.0},
            {300.0, 0.0}, {0.5 * M_PI * 10.0, 1.0 / 10.0}, {200.0, 0.0}, {0.5 * M_PI * 10.0, 1.0 / 10.0},
            {2000.0, 0.0}};
  s.timeline.push_back({5.0, 0.0});
  for (const SpeedLeg& leg : UrbanCycle()) s.timeline.push_back(leg);
  s.timeline.push_back({4.0, 0.0});
  s.still_start_s = 5.0;
  return s;
}

}  // namespace

Expected<Scenario> FindScenario(std::string_view name) {
  if (name == "husky-loop") {
    Scenario s = Husky();
    s.name = "husky-loop";
    s.description = "Clearpath Husky, closed loop of about 250 m (70 m x 40 m, 6 m corners) at 1.5 m/s";
    s.path = RoundedRectangle(70.0, 40.0, 6.0);
    s.cruise_speed_mps = 1.5;
    return s;
  }
  if (name == "husky-short") {
    Scenario s = Husky();
    s.name = "husky-short";
    s.description = "Clearpath Husky, closed loop of about 88 m (20 m x 12 m, 4 m corners) at 1.8 m/s";
    s.path = RoundedRectangle(20.0, 12.0, 4.0);
    s.cruise_speed_mps = 1.8;
    s.still_start_s = 4.0;
    s.still_end_s = 2.0;
    return s;
  }
  if (name == "husky-straight") {
    Scenario s = Husky();
    s.name = "husky-straight";
    s.description = "Clearpath Husky, 12 m straight at 1.5 m/s (a quick end-to-end check)";
    s.path = {{12.0, 0.0}};
    s.cruise_speed_mps = 1.5;
    s.still_start_s = 3.0;
    s.still_end_s = 1.0;
    return s;
  }
  if (name == "e2o-urban") return E2oUrban();
  if (name == "e2o-rtk") {
    Scenario s = E2oUrban();
    s.name = "e2o-rtk";
    s.description = "e2o-urban's drive with an RTK receiver (cm when fixed, dm in float after slips and outages)";
    s.rtk_receiver = true;
    return s;
  }
  if (name == "standstill") {
    Scenario s = Husky();
    s.name = "standstill";
    s.description = "60 s standing still (bias estimation, the paper's histogram)";
    s.profile = Scenario::Profile::kTimeline;
    s.path = {{1.0, 0.0}};
    s.timeline = {{60.0, 0.0}};
    s.still_start_s = 60.0;
    return s;
  }
  if (name == "reverse-parking") {
    Scenario s = E2o();
    s.name = "reverse-parking";
    s.description = "e2o parking: creeping below 1 km/h, reversing into a bay and out again";
    s.profile = Scenario::Profile::kTimeline;
    s.accel_mps2 = 0.3;
    s.decel_mps2 = 0.5;
    s.path = {{4.0, 0.0}, {0.5 * M_PI * 5.0, 1.0 / 5.0}, {10.0, 0.0}};
    s.timeline = {{5.0, 0.0},  {14.0, 0.25}, {4.0, 0.0},  {30.0, -0.22}, {4.0, 0.0},
                  {20.0, 0.2}, {4.0, 0.0},   {10.0, -0.15}, {5.0, 0.0}};
    s.still_start_s = 5.0;
    return s;
  }
  if (name == "long-cruise") {
    Scenario s = E2o();
    s.name = "long-cruise";
    s.description = "e2o, 10 minutes at about 30 km/h (+-1 km/h, as a driver holds it) on a wide loop (the bias must not absorb the rotation)";
    s.hold_ripple_mps = 0.3;
    s.profile = Scenario::Profile::kTimeline;
    s.path = RoundedRectangle(1200.0, 300.0, 60.0);
    s.path.push_back({10000.0, 0.0});
    s.timeline = {{5.0, 0.0}, {600.0, 30 * kKph}, {10.0, 0.0}, {5.0, 0.0}};
    s.still_start_s = 5.0;
    return s;
  }
  if (name == "hour-drive") {
    Scenario s = E2o();
    s.name = "hour-drive";
    s.description = "e2o, one hour in town: the e2o-urban speed cycle (0-50 km/h, stops) 22 times round a 3 km loop (the throughput benchmark's drive)";
    s.hold_ripple_mps = 0.3;
    s.profile = Scenario::Profile::kTimeline;
    for (int lap = 0; lap < 12; ++lap) {
      for (const auto& seg : RoundedRectangle(1200.0, 300.0, 60.0)) s.path.push_back(seg);
    }
    s.timeline.push_back({5.0, 0.0});
    for (int i = 0; i < 22; ++i) {
      for (const SpeedLeg& leg : UrbanCycle()) s.timeline.push_back(leg);
      s.timeline.push_back({21.6, 0.0});  // 163.6 s a cycle with the stop
    }
    s.timeline.push_back({5.0, 0.0});  // 3609 s in all
    s.still_start_s = 5.0;
    return s;
  }
  std::string names;
  for (const auto& n : ScenarioNames()) names += (names.empty() ? "" : ", ") + n;
  return MakeError("unknown scenario '" + std::string(name) + "' (known: " + names + ")");
}

std::vector<std::string> ScenarioNames() {
  return {"husky-loop", "husky-short", "husky-straight", "e2o-urban", "e2o-rtk", "standstill", "reverse-parking", "long-cruise",
          "hour-drive"};
}

}  // namespace rimodo::sim
