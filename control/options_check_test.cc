// Every controller Options struct refuses an invalid field with a message that starts with the
// config key that sets it (as deploy/rimodo-control.toml spells it), or says the field is set in
// code only; ControlLoop::Options::Check reaches the controllers and the gate.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <string>

#include "control/control_loop.h"
#include "control/cruise_controller.h"
#include "control/longitudinal_model.h"
#include "control/pure_pursuit.h"
#include "control/safety_gate.h"
#include "control/speed_planner.h"

namespace rimodo::control {
namespace {

::testing::AssertionResult Names(const Status& s, const std::string& key) {
  if (s.ok()) return ::testing::AssertionFailure() << "accepted; expected an error naming " << key;
  if (s.message().rfind(key + ":", 0) == 0) return ::testing::AssertionSuccess();
  return ::testing::AssertionFailure() << "'" << s.message() << "' does not start with " << key << ":";
}

TEST(ControlOptions, TheDefaultsPassEveryCheck) { EXPECT_TRUE(ControlLoop::Options{}.Check().ok()); }

TEST(SpeedPlannerOptions, NameTheKey) {
  SpeedPlanner::Options o;
  o.low_speed_jerk_mps3 = 0.0;
  EXPECT_TRUE(Names(o.Check(), "cruise.low_speed_jerk_mps3"));
}

TEST(LongitudinalModelOptions, NameTheArrayThatIsWrong) {
  LongitudinalModel::Options o;
  o.throttle.force_n = {-300.0, 0.0};
  EXPECT_TRUE(Names(o.Check(), "longitudinal.throttle_force_n"));
  o = {};
  o.throttle.pct.back() = 120.0;
  EXPECT_TRUE(Names(o.Check(), "longitudinal.throttle_pct"));
  o = {};
  o.brake.force_n.front() = 10.0;
  EXPECT_TRUE(Names(o.Check(), "longitudinal.brake_force_n"));
  o = {};
  o.air_density_kgpm3 = 0.0;
  EXPECT_TRUE(Names(o.Check(), "LongitudinalModel::Options::air_density_kgpm3 (not a config key)"));
}

TEST(CruiseControllerOptions, NameEachGainArrayOnItsOwn) {
  CruiseController::Options o;
  o.ki = {0.6, 0.5};
  EXPECT_TRUE(Names(o.Check(), "cruise.ki"));
  o = {};
  o.kp.back() = std::numeric_limits<double>::infinity();
  EXPECT_TRUE(Names(o.Check(), "cruise.kp"));
  o = {};
  o.gain_speeds_mps = {0.0, 5.0, 5.0};
  EXPECT_TRUE(Names(o.Check(), "cruise.gain_speeds_mps"));
}

TEST(SafetyGateOptions, NameTheKeysItsLimitsComeFrom) {
  SafetyGate::Options o;
  o.max_steer_rad = 0.0;  // trajectory.max_steer_deg
  EXPECT_TRUE(Names(o.Check(), "trajectory.max_steer_deg"));
  o = {};
  o.max_decel_mps2 = -1.0;  // cruise.max_decel_mps2
  EXPECT_TRUE(Names(o.Check(), "cruise.max_decel_mps2"));
}

TEST(PurePursuitOptions, NameTheSteeringLimitAsTheFileSpellsIt) {
  PurePursuit::Options o;
  o.max_steer_rate_radps = 0.0;
  EXPECT_TRUE(Names(o.Check(), "trajectory.max_steer_rate_degps"));
  o = {};
  o.lookahead_time_s = std::nan("");
  EXPECT_TRUE(Names(o.Check(), "trajectory.lookahead_time_s"));
}

TEST(ControlLoopOptions, CheckReachesTheControllersAndTheGate) {
  auto with = [](auto&& set) {
    ControlLoop::Options o;
    set(o);
    return o.Check();
  };
  using O = ControlLoop::Options;
  EXPECT_TRUE(Names(with([](O& o) { o.cruise.planner.max_jerk_mps3 = 0.0; }), "cruise.max_jerk_mps3"));
  EXPECT_TRUE(Names(with([](O& o) { o.cruise.model.mass_kg = 0.0; }), "longitudinal.mass_kg"));
  EXPECT_TRUE(Names(with([](O& o) { o.cruise.integrator_limit_mps2 = 0.0; }), "cruise.integrator_limit_mps2"));
  EXPECT_TRUE(Names(with([](O& o) { o.gate.max_dbw_age_s = 0.0; }), "control.max_dbw_age_s"));
  EXPECT_TRUE(Names(with([](O& o) { o.trajectory.wheelbase_m = 0.0; }), "trajectory.wheelbase_m"));
  EXPECT_TRUE(Names(with([](O& o) { o.ramp_hold_s = std::numeric_limits<double>::infinity(); }), "control.ramp_hold_s"));
  EXPECT_TRUE(Names(with([](O& o) { o.set_speed_mps = -1.0; }), "control.set_speed_mps"));
}

}  // namespace
}  // namespace rimodo::control
