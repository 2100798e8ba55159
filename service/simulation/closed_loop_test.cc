// The closed loop on simulated time: plant, sensors, rimodo, controllers (closed_loop.h).
#include "service/simulation/closed_loop.h"

#include <algorithm>
#include <gtest/gtest.h>

#include <cstdio>
#include <fstream>
#include <sstream>
#include <unistd.h>

#include "service/simulation/sim_commands.h"
#include "estimator/speed_integrity.h"
#include "sim/scenario.h"

namespace rimodo::service {
namespace {

ClosedLoopResult Drive(ClosedLoopOptions o, ControlNodeOptions control = {}) {
  auto r = RunClosedLoop(o, SimulatedE2oConfig(), control);
  EXPECT_TRUE(r) << (r ? "" : r.error());
  return r ? *r : ClosedLoopResult{};
}

TEST(ClosedLoop, CruisesOnRimodosSpeedFarCloserToTheSetSpeedThanOnTheSpeedometer) {
  ClosedLoopOptions o;
  o.duration_s = 40.0;
  const ClosedLoopResult rimodo = Drive(o);
  o.speed_source = ControlNodeOptions::SpeedSource::kSpeedometer;
  const ClosedLoopResult speedo = Drive(o);
  EXPECT_TRUE(rimodo.engaged_at_end);
  EXPECT_TRUE(rimodo.disengagements.empty());
  EXPECT_LT(rimodo.speed_rms_error_mps, 0.05);
  EXPECT_LT(rimodo.speed_rms_error_mps, 0.5 * speedo.speed_rms_error_mps)
      << rimodo.speed_rms_error_mps << " vs " << speedo.speed_rms_error_mps;
  EXPECT_NEAR(rimodo.distance_m, 2.0 * 40.0, 10.0);
}

TEST(ClosedLoop, HandsBackTheMomentTheDriverBrakes) {
  ClosedLoopOptions o;
  o.duration_s = 30.0;
  o.brake_at_s = 20.0;
  const ClosedLoopResult r = Drive(o);
  ASSERT_EQ(r.disengagements.size(), 1u);
  EXPECT_EQ(r.disengagements[0].reason, control::Disengagement::kDriverBrake);
  EXPECT_NEAR(r.disengagements[0].t_s, 20.0, 0.05);  // the next 50 Hz step
  EXPECT_FALSE(r.engaged_at_end);
}

TEST(ClosedLoop, StopsAtABoundedDecelerationAndDisengagesOnStaleCorruptOrNotANumberInput) {
  struct Case {
    double ClosedLoopOptions::*fault;
    control::Disengagement reason;
  };
  for (const Case& c : {Case{&ClosedLoopOptions::stale_speed_at_s, control::Disengagement::kInputStale},
                        Case{&ClosedLoopOptions::bad_crc_at_s, control::Disengagement::kInputCorrupt},
                        Case{&ClosedLoopOptions::nan_setpoint_at_s, control::Disengagement::kNotANumber}}) {
    ClosedLoopOptions o;
    o.duration_s = 30.0;
    o.*c.fault = 20.0;
    const ClosedLoopResult r = Drive(o);
    ASSERT_EQ(r.disengagements.size(), 1u) << control::ToString(c.reason);
    EXPECT_EQ(r.disengagements[0].reason, c.reason);
    // Stopped within the ramp's time (2 m/s at 2 m/s^2, plus detection and actuator delay) ...
    EXPECT_GE(r.stopped_after_s, 0.0) << control::ToString(c.reason);
    EXPECT_LT(r.stopped_after_s, 2.0) << control::ToString(c.reason);
    EXPECT_GT(r.min_accel_after_fault_mps2, -2.6) << control::ToString(c.reason);  // the ramp's 2 m/s^2, not a slam
    // ... and handed back after holding the brake, not before standing still.
    EXPECT_GT(r.disengagements[0].t_s, 20.0 + r.stopped_after_s);
    EXPECT_FALSE(r.engaged_at_end);
    EXPECT_DOUBLE_EQ(r.final_speed_mps, 0.0);
  }
}

// Bits of the result's masks.
template <typename E>
bool Has(uint32_t mask, E value) {
  return (mask >> static_cast<int>(value)) & 1u;
}
std::string Describe(const ClosedLoopResult& r) {
  std::string s = "sources " + std::to_string(r.rimodo_sources_after_fault) + " speed faults " +
                  std::to_string(r.rimodo_speed_faults_after_fault) + " states " + std::to_string(r.rimodo_states_after_fault) +
                  " limited " + std::to_string(r.limited_after_fault) + " ramped " + std::to_string(r.ramped_after_fault) +
                  " max speed " + std::to_string(r.max_speed_after_fault_mps) + " final " + std::to_string(r.final_speed_mps) +
                  " rms after " + std::to_string(r.speed_rms_error_after_fault_mps) + " misleading " +
                  std::to_string(r.misleading_frames_after_fault) + " of " + std::to_string(r.valid_frames_after_fault);
  for (const ClosedLoopEvent& e : r.disengagements) s += std::string("; ") + control::ToString(e.reason) + " at " + std::to_string(e.t_s);
  return s;
}

// Issue 16: the car's sensors faulty in the loop. The left and right wheels' frames swapped 15 s
// after engaging: both wheels' speeds step to the other sign, both are out at once and rimodo's
// speed comes from the speedometer alone (control: limited, the cruise on it); once the GNSS
// course confirms the sign is wrong rimodo withdraws the speed (SOURCE none, STATE fault) and
// control hands back. Never a misleading frame, never faster than the set speed.
TEST(ClosedLoop, SwappedWheelFramesMidDriveEndWithTheControllerHandingBack) {
  ClosedLoopOptions o;
  o.duration_s = 30.0;
  o.sensor_faults = {*sim::ParseFaultSpec("swap-wheels@15")};
  const ClosedLoopResult r = Drive(o);
  SCOPED_TRACE(Describe(r));
  EXPECT_TRUE(Has(r.rimodo_speed_faults_after_fault, estimator::SpeedFault::kBothWheels));
  EXPECT_TRUE(Has(r.rimodo_sources_after_fault, control::SpeedSource::kSpeedometer));
  EXPECT_TRUE(Has(r.limited_after_fault, control::Disengagement::kSourceDegraded));
  ASSERT_EQ(r.disengagements.size(), 1u);
  const control::Disengagement why = r.disengagements[0].reason;
  EXPECT_TRUE(why == control::Disengagement::kSourceNone || why == control::Disengagement::kRimodoFault)
      << control::ToString(why);
  EXPECT_GT(r.disengagements[0].t_s, 15.0);
  EXPECT_LT(r.disengagements[0].t_s, 27.0);
  EXPECT_FALSE(r.engaged_at_end);
  EXPECT_LT(r.max_speed_after_fault_mps, o.set_speed_mps + 0.3);
  EXPECT_LT(r.speed_rms_error_after_fault_mps, 0.2);  // on the 1 km/h speedometer meanwhile
  EXPECT_EQ(r.misleading_frames_after_fault, 0u);
}

// The same from the start: both wheels are out the moment the car moves (the speedometer alone is
// not trusted before the start-up check has passed), so control hands back at once and the car
// never drives. (The start-up check's "left/right wheel frames swapped?" needs 3 s above 2 m/s,
// which only a driver could give it here.)
TEST(ClosedLoop, SwappedWheelFramesFromTheStartNeverLetTheControllerDrive) {
  ClosedLoopOptions o;
  o.duration_s = 10.0;
  o.sensor_faults = {*sim::ParseFaultSpec("swap-wheels@0")};
  const ClosedLoopResult r = Drive(o);
  SCOPED_TRACE(Describe(r));
  EXPECT_TRUE(Has(r.rimodo_speed_faults_after_fault, estimator::SpeedFault::kBothWheels));
  ASSERT_FALSE(r.disengagements.empty());
  EXPECT_LT(r.disengagements[0].t_s, 1.0);
  EXPECT_FALSE(r.engaged_at_end);
  EXPECT_LT(r.distance_m, 0.5);
  EXPECT_EQ(r.misleading_frames_after_fault, 0u);
}

// The left gyro reads 0 rad/s 15 s after engaging: the left wheel is out at once and the speed
// stays available from the right wheel and the speedometer (SOURCE one_wheel_fused, VALID=1 with
// an honest std: issue 16's "one wheel lost"). That source is still cross-checked (a wheel against
// the speedometer), so by design control neither caps nor ramps down: it keeps the set speed.
TEST(ClosedLoop, TheCarMovesAsTheControllerCommandsInEveryWindowRimodoCompares) {
  // From standstill to 8 m/s and cruising: the car lags its commands (actuator delay, mass and drag
  // its controller does not know), within integrity.command_margin_mps2.
  ClosedLoopOptions o;
  o.duration_s = 30.0;
  o.set_speed_mps = 8.0;
  const ClosedLoopResult r = Drive(o);
  SCOPED_TRACE(Describe(r));
  std::printf("command windows compared %llu, outvoted %llu\n", static_cast<unsigned long long>(r.rimodo_command_checks),
              static_cast<unsigned long long>(r.rimodo_command_outvoted));
  EXPECT_GT(r.rimodo_command_checks, 1000u);  // 50 Hz above 2 m/s for most of the 30 s
  EXPECT_EQ(r.rimodo_command_outvoted, 0u);
}

TEST(ClosedLoop, ALeftGyroReadingZeroMidDriveLeavesTheCruiseOnTheOtherWheel) {
  ClosedLoopOptions o;
  o.duration_s = 40.0;
  o.sensor_faults = {*sim::ParseFaultSpec("gyro-zero:left@15")};
  const ClosedLoopResult r = Drive(o);
  SCOPED_TRACE(Describe(r));
  EXPECT_TRUE(Has(r.rimodo_speed_faults_after_fault, estimator::SpeedFault::kLeftWheel));
  EXPECT_FALSE(Has(r.rimodo_speed_faults_after_fault, estimator::SpeedFault::kRightWheel));
  EXPECT_TRUE(Has(r.rimodo_sources_after_fault, control::SpeedSource::kOneWheelFused));
  EXPECT_FALSE(Has(r.rimodo_sources_after_fault, control::SpeedSource::kNone));
  EXPECT_FALSE(Has(r.rimodo_states_after_fault, control::RimodoState::kFault));
  EXPECT_TRUE(r.disengagements.empty());
  EXPECT_TRUE(r.engaged_at_end);
  EXPECT_EQ(r.ramped_after_fault, 0u);
  EXPECT_LT(r.speed_rms_error_after_fault_mps, 0.05);
  EXPECT_LT(r.max_speed_after_fault_mps, o.set_speed_mps + 0.2);
  // Available: VALID=1 on nearly every frame from 0.3 s after the fault (25 s at 100 Hz), none misleading.
  EXPECT_GT(r.valid_frames_after_fault, 2400u);
  EXPECT_EQ(r.misleading_frames_after_fault, 0u);
}

TEST(ClosedLoop, GivesTheSameBusLogOnEveryRun) {
  const std::string dir = ::testing::TempDir() + "closed_loop_" + std::to_string(getpid());
  ClosedLoopOptions o;
  o.duration_s = 10.0;
  o.bus_log = dir + "_a.log";
  Drive(o);
  o.bus_log = dir + "_b.log";
  o.truth_csv = dir + "_truth.csv";  // for `rimodo eval --truth` on the bus log
  Drive(o);
  auto slurp = [](const std::string& p) {
    std::ifstream in(p);
    std::stringstream ss;
    ss << in.rdbuf();
    return ss.str();
  };
  const std::string a = slurp(dir + "_a.log"), b = slurp(dir + "_b.log");
  EXPECT_GT(a.size(), 100000u);
  EXPECT_EQ(a, b);
  EXPECT_NE(a.find(" 220#"), std::string::npos);  // DBW_LONG_CMD (0x220) on the bus
  const std::string truth = slurp(dir + "_truth.csv");
  EXPECT_EQ(truth.rfind("t_s,x_m,y_m,yaw_rad,speed_mps,lat_deg,lon_deg\n", 0), 0u);
  const double rows = static_cast<double>(std::count(truth.begin(), truth.end(), '\n')) - 1.0;
  EXPECT_NEAR(rows, 100.0 * (o.standstill_s + o.duration_s), 2.0) << "100 Hz over the whole drive";
  std::remove((dir + "_a.log").c_str());
  std::remove((dir + "_b.log").c_str());
  std::remove((dir + "_truth.csv").c_str());
}

TEST(ClosedLoop, FollowsTheLoopFromItsStartOnTheOdomPoseFarCloserThanAWgs84PathOnTheMapPose) {
  ClosedLoopOptions o;
  o.track = "husky-loop";
  o.duration_s = 140.0;
  const ClosedLoopResult odom = Drive(o);
  EXPECT_TRUE(odom.disengagements.empty());
  EXPECT_GT(odom.distance_m, 240.0);  // the whole loop
  EXPECT_LT(odom.final_speed_mps, 0.05);  // stopped at its end
  EXPECT_EQ(odom.reanchors, 0u) << "a path from the start is placed once";
  // On the odom pose the true position is off by the dead reckoning's drift only (0.17-0.26 m RMS
  // over seeds 1-3, 0.26 on this one; 0.34 m before the courses below 3 m/s, the heading error
  // they see taken back and the sensor's latency); the controller's own error (the pose against
  // the path) is a tenth of a metre.
  EXPECT_LT(odom.cross_track_rms_m, 0.32);
  EXPECT_LT(odom.pose_cross_track_rms_m, 0.15);
  // The same loop in WGS84 on RIMODO_POSE: the receiver's slow 2-5 m error moves the car.
  o.track_frame = ClosedLoopOptions::TrackFrame::kWgs84;
  ControlNodeOptions map;
  map.pose_frame = ControlNodeOptions::PoseFrame::kMap;
  const ClosedLoopResult on_map = Drive(o, map);
  EXPECT_TRUE(on_map.disengagements.empty());
  EXPECT_LT(on_map.pose_cross_track_rms_m, 0.4);
  EXPECT_GT(on_map.cross_track_rms_m, 3.0 * odom.cross_track_rms_m);
  // In WGS84 on the odom pose the path is re-anchored (at most once a second) and smoothly: the
  // truth's lateral jerk near a re-anchoring is no larger than anywhere else on the drive.
  const ClosedLoopResult reanchored = Drive(o);
  EXPECT_GT(reanchored.reanchors, 50u);
  EXPECT_LE(reanchored.reanchors, 146u);
  EXPECT_LE(reanchored.reanchor_jerk_max_mps3, reanchored.lateral_jerk_max_mps3);
  EXPECT_LT(reanchored.lateral_jerk_max_mps3, 0.5 * on_map.lateral_jerk_max_mps3) << "the map pose's corrections jerk";
}

TEST(ClosedLoopCli, ParsesTheInjectedFaultsAndRefusesWhatTheModeCannotInject) {
  auto all = ParseInjections({"brake@20", "crc@3.5"}, {"brake", "stale", "crc", "nan"});
  ASSERT_TRUE(all) << all.error();
  EXPECT_DOUBLE_EQ(all->brake_s, 20.0);
  EXPECT_DOUBLE_EQ(all->crc_s, 3.5);
  EXPECT_LT(all->stale_s, 0.0);
  for (const char* bad : {"brake", "brake@", "brake@x", "brake@-1", "slip@2"}) {
    auto r = ParseInjections({bad}, {"brake", "stale", "crc", "nan"});
    ASSERT_FALSE(r) << bad;
    EXPECT_EQ(r.kind(), ErrorKind::kUsage) << bad << ": a bad command line";
  }
  auto live = ParseInjections({"stale@3"}, LiveInjectCauses());
  ASSERT_FALSE(live);
  EXPECT_NE(live.error().find("one of brake, nan, swap-wheels"), std::string::npos) << live.error();
}

TEST(ClosedLoopCli, ParsesTheSensorFaultsTheCarCanInjectFrameByFrame) {
  auto r = ParseInjections({"swap-wheels@15", "gyro-zero:left@15:5", "nan@20"}, LiveInjectCauses());
  ASSERT_TRUE(r) << r.error();
  ASSERT_EQ(r->sensor_faults.size(), 2u);
  EXPECT_EQ(r->sensor_faults[0].ToString(), "swap-wheels:wheels@15");
  EXPECT_EQ(r->sensor_faults[1].kind, sim::FaultKind::kGyroZero);
  EXPECT_EQ(r->sensor_faults[1].target, sim::FaultTarget::kLeft);
  EXPECT_DOUBLE_EQ(r->sensor_faults[1].start_s, 15.0);
  EXPECT_DOUBLE_EQ(r->sensor_faults[1].duration_s, 5.0);
  EXPECT_DOUBLE_EQ(r->nan_s, 20.0);
  // A kind only the log injector has, a target the kind cannot hit, a sensor fault where none is allowed.
  for (const auto& [bad, allowed] : {std::pair{"gyro-noise@3", LiveInjectCauses()},
                                     std::pair{"gyro-zero:speedo@3", LiveInjectCauses()},
                                     std::pair{"swap-wheels@3", std::vector<std::string>{"brake", "nan"}}}) {
    auto e = ParseInjections({bad}, allowed);
    ASSERT_FALSE(e) << bad;
    EXPECT_EQ(e.kind(), ErrorKind::kUsage) << bad;
    EXPECT_NE(e.error().find(bad), std::string::npos) << e.error();
  }
}

}  // namespace
}  // namespace rimodo::service
