// The closed loop on simulated time: plant, sensors, rimodo, controllers (closed_loop.h).
#include "service/simulation/closed_loop.h"

#include <gtest/gtest.h>

#include <fstream>
#include <sstream>
#include <unistd.h>

#include "service/simulation/sim_commands.h"
#include "sim/scenario.h"

namespace rimodo::service {
namespace {

ServiceConfig E2oConfig() {
  ServiceConfig c;
  const sim::Scenario car = *sim::FindScenario("e2o-urban");
  c.estimator.track_m = car.track_m;
  c.estimator.left.radius_m = c.estimator.right.radius_m = car.wheel_radius_m;
  c.estimator.wheel_accel_std_radps2 = 6.0;
  return c;
}

ClosedLoopResult Drive(ClosedLoopOptions o) {
  auto r = RunClosedLoop(o, E2oConfig(), ControlNodeOptions{});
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

TEST(ClosedLoop, GivesTheSameBusLogOnEveryRun) {
  const std::string dir = ::testing::TempDir() + "closed_loop_" + std::to_string(getpid());
  ClosedLoopOptions o;
  o.duration_s = 10.0;
  o.bus_log = dir + "_a.log";
  Drive(o);
  o.bus_log = dir + "_b.log";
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
  std::remove((dir + "_a.log").c_str());
  std::remove((dir + "_b.log").c_str());
}

TEST(ClosedLoop, FollowsTheLoopOnRimodosPose) {
  ClosedLoopOptions o;
  o.track_loop = true;
  o.duration_s = 140.0;
  const ClosedLoopResult r = Drive(o);
  EXPECT_TRUE(r.disengagements.empty());
  EXPECT_GT(r.distance_m, 240.0);  // the whole loop
  EXPECT_LT(r.final_speed_mps, 0.05);  // stopped at its end
  // The controller holds the car on the path as rimodo sees it; the true position is off by
  // rimodo's pose error (GNSS's slow error), which the control cannot see.
  EXPECT_LT(r.pose_cross_track_rms_m, 0.4);
  EXPECT_GT(r.cross_track_rms_m, r.pose_cross_track_rms_m);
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
  auto live = ParseInjections({"stale@3"}, {"brake", "nan"});
  ASSERT_FALSE(live);
  EXPECT_NE(live.error().find("one of brake, nan"), std::string::npos) << live.error();
}

}  // namespace
}  // namespace rimodo::service
