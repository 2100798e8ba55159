// The simulator's options (no config file: named as in the code, or by `rimodo sim`'s flag) refuse
// an invalid field naming it; VehiclePlant::Options::Check reaches the car's model.
#include <gtest/gtest.h>

#include <string>

#include "sim/scenario.h"
#include "sim/sensor_models.h"
#include "sim/vehicle_plant.h"

namespace rimodo::sim {
namespace {

::testing::AssertionResult Names(const Status& s, const std::string& key) {
  if (s.ok()) return ::testing::AssertionFailure() << "accepted; expected an error naming " << key;
  if (s.message().rfind(key + ":", 0) == 0) return ::testing::AssertionSuccess();
  return ::testing::AssertionFailure() << "'" << s.message() << "' does not start with " << key << ":";
}

TEST(VehiclePlantOptions, NameTheFieldAndReachTheCarsModel) {
  EXPECT_TRUE(VehiclePlant::Options{}.Check().ok());
  VehiclePlant::Options o;
  o.steer_lag_s = 0.0;
  EXPECT_TRUE(Names(o.Check(), "VehiclePlant::Options::steer_lag_s"));
  o = {};
  o.car.cda_m2 = 0.0;
  EXPECT_TRUE(Names(o.Check(), "VehiclePlant::Options::car: longitudinal.cda_m2"));
}

TEST(SensorOptions, NameTheFlagThatSetsTheGyroRate) {
  EXPECT_TRUE(SensorOptions{}.Check().ok());
  SensorOptions o;
  o.gyro.rate_hz = 50.0;
  EXPECT_TRUE(Names(o.Check(), "--gyro-rate-hz (gyro.rate_hz)"));
  o = {};
  o.gyro.accel_every = 0;
  EXPECT_TRUE(Names(o.Check(), "--accel-every (gyro.accel_every)"));
  o = {};
  o.gnss.tau_min_s = 0.0;
  EXPECT_TRUE(Names(o.Check(), "gnss.tau_min_s"));
  o = {};
  o.gnss.rtk.float_sigma_m = -1.0;
  EXPECT_TRUE(Names(o.Check(), "gnss.rtk.float_sigma_m"));
  o = {};
  o.gnss.rtk.float_min_s = 30.0;
  EXPECT_TRUE(Names(o.Check(), "gnss.rtk.float_min_s"));
}

TEST(Scenario, EveryBuiltInScenarioPassesItsCheck) {
  for (const std::string& name : ScenarioNames()) {
    auto s = FindScenario(name);
    ASSERT_TRUE(s) << name;
    EXPECT_TRUE(s->Check().ok()) << name << ": " << s->Check().message();
  }
}

TEST(Scenario, ABadFieldIsNamed) {
  Scenario s = *FindScenario("husky-short");
  s.decel_mps2 = 0.0;
  EXPECT_TRUE(Names(s.Check(), "scenario husky-short: decel_mps2"));
  s = *FindScenario("husky-short");
  s.cruise_speed_mps = 1e-4;  // would drive for days
  EXPECT_FALSE(s.Check().ok());
}

}  // namespace
}  // namespace rimodo::sim
