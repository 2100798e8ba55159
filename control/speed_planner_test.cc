#include "control/speed_planner.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

namespace rimodo::control {
namespace {

struct Trace {
  double max_speed = 0.0, min_accel = 0.0, max_accel = 0.0, max_jerk = 0.0, t_arrive = -1.0;
};

Trace Plan(SpeedPlanner& p, double target, double seconds, double dt = 0.02) {
  Trace tr;
  double prev_a = p.state().accel_mps2;
  for (int k = 1; k * dt <= seconds + 1e-9; ++k) {
    const auto& s = p.Step(target, dt);
    tr.max_speed = std::max(tr.max_speed, s.speed_mps);
    tr.min_accel = std::min(tr.min_accel, s.accel_mps2);
    tr.max_accel = std::max(tr.max_accel, s.accel_mps2);
    tr.max_jerk = std::max(tr.max_jerk, std::abs(s.accel_mps2 - prev_a) / dt);
    prev_a = s.accel_mps2;
    if (tr.t_arrive < 0.0 && std::abs(s.speed_mps - target) < 1e-9) tr.t_arrive = k * dt;
  }
  return tr;
}

TEST(SpeedPlanner, ReachesTheSetSpeedWithinTheAccelerationAndJerkLimitsWithoutOvershoot) {
  SpeedPlanner p({});
  p.Reset(0.0, 0.0);
  const Trace tr = Plan(p, 10.0, 30.0);
  EXPECT_LE(tr.max_speed, 10.0 + 1e-9);
  EXPECT_LE(tr.max_accel, 2.0 + 1e-9);
  EXPECT_LE(tr.max_jerk, 4.0 + 1e-6);
  EXPECT_GT(tr.t_arrive, 5.0);   // 10 m/s at <= 2 m/s^2 takes at least 5 s
  EXPECT_LT(tr.t_arrive, 10.0);
  EXPECT_DOUBLE_EQ(p.state().accel_mps2, 0.0);
}

TEST(SpeedPlanner, BrakesToAStopNoHarderThanTheDecelerationLimit) {
  SpeedPlanner::Options o;
  SpeedPlanner p(o);
  p.Reset(15.0, 0.0);
  const Trace tr = Plan(p, 0.0, 20.0);
  EXPECT_GE(tr.min_accel, -3.5 - 1e-9);
  EXPECT_LT(tr.min_accel, -3.0);  // it uses the limit on a long stop
  EXPECT_DOUBLE_EQ(p.state().speed_mps, 0.0);
  EXPECT_DOUBLE_EQ(p.state().accel_mps2, 0.0);
}

TEST(SpeedPlanner, UsesLessJerkAtWalkingSpeed) {
  SpeedPlanner p({});
  EXPECT_DOUBLE_EQ(p.JerkLimit(0.0), 1.0);
  EXPECT_DOUBLE_EQ(p.JerkLimit(8.0), 4.0);
  p.Reset(0.0, 0.0);
  const Trace tr = Plan(p, 2.0, 0.2);  // the first 0.2 s from standstill
  EXPECT_LE(tr.max_jerk, p.JerkLimit(0.5) + 1e-6);
}

TEST(SpeedPlanner, StartsFromTheCarsStateClampedToTheLimits) {
  SpeedPlanner p({});
  p.Reset(3.0, 9.0);
  EXPECT_DOUBLE_EQ(p.state().accel_mps2, 2.0);
  p.Reset(-1.0, std::nan(""));
  EXPECT_DOUBLE_EQ(p.state().speed_mps, 0.0);
  EXPECT_DOUBLE_EQ(p.state().accel_mps2, 0.0);
}

TEST(SpeedPlannerOptions, NameTheBadField) {
  SpeedPlanner::Options o;
  o.max_jerk_mps3 = -1.0;
  EXPECT_NE(o.Check().message().find("cruise.max_jerk_mps3"), std::string::npos);
}

}  // namespace
}  // namespace rimodo::control
