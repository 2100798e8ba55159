#include "sim/vehicle_plant.h"

#include <gtest/gtest.h>

#include <cmath>

namespace rimodo::sim {
namespace {

TEST(VehiclePlant, ObeysTheThrottleOnlyAfterTheActuatorDelay) {
  VehiclePlant car({}, 0.0, 0.0, 0.0);
  car.Command(0.0, true, {60.0, 0.0}, false, 0.0);
  car.AdvanceTo(0.095);
  EXPECT_DOUBLE_EQ(car.state().speed_mps, 0.0);
  car.AdvanceTo(1.1);
  EXPECT_GT(car.state().speed_mps, 1.0);
  EXPECT_GT(car.state().accel_mps2, 0.5);
  EXPECT_NEAR(car.state().x_m, car.state().distance_m, 1e-9);  // straight ahead, east
}

TEST(VehiclePlant, TurnsOnTheBicycleModelsCircle) {
  VehiclePlant car({}, 0.0, 0.0, 0.0);
  car.Command(0.0, true, control::Pedals{}, true, 0.2);
  // Up to speed first (throttle), then hold it roughly and measure the yaw rate.
  car.Command(0.0, true, {40.0, 0.0}, true, 0.2);
  car.AdvanceTo(10.0);
  const TruthState& s = car.state();
  EXPECT_NEAR(car.steer_rad(), 0.2, 1e-6);
  EXPECT_NEAR(s.yaw_rate_radps, s.speed_mps * std::tan(0.2) / 2.26, 1e-9);
  EXPECT_NEAR(s.right_mps - s.left_mps, 1.3 * s.yaw_rate_radps, 1e-9);
}

TEST(VehiclePlant, BrakesToAStopAndStaysThere) {
  VehiclePlant car({}, 0.0, 0.0, 0.0);
  car.Command(0.0, true, {80.0, 0.0}, false, 0.0);
  car.Command(3.0, true, {0.0, 60.0}, false, 0.0);
  car.AdvanceTo(8.0);
  EXPECT_DOUBLE_EQ(car.state().speed_mps, 0.0);
  const double x = car.state().x_m;
  car.AdvanceTo(9.0);
  EXPECT_DOUBLE_EQ(car.state().x_m, x);
}

TEST(VehiclePlant, KeepsItsRecentStatesForTheSensors) {
  VehiclePlant car({}, 0.0, 0.0, 0.0);
  car.Command(0.0, true, {60.0, 0.0}, false, 0.0);
  car.AdvanceTo(3.0);
  EXPECT_NEAR(car.At(2.5).t_s, 2.5, 1e-9);
  EXPECT_LT(car.At(2.5).speed_mps, car.At(2.9).speed_mps);
  EXPECT_NEAR(car.At(0.1).t_s, car.At(0.0).t_s, 1e-9);  // older than the history: the oldest kept
  EXPECT_NEAR(car.At(99.0).t_s, 3.0, 1e-9);             // the newest
}

}  // namespace
}  // namespace rimodo::sim
