#include "control/cruise_controller.h"

#include <gtest/gtest.h>

#include <cmath>
#include <deque>
#include <random>

namespace rimodo::control {
namespace {

// A car that is not quite the controller's model (10 % heavier, more drag) with a 100 ms actuator
// delay, stepped at 50 Hz; its speed and acceleration measured with a little noise.
struct Car {
  LongitudinalModel truth{[] {
    LongitudinalModel::Options o;
    o.mass_kg = 990.0;
    o.cda_m2 = 0.75;
    return o;
  }()};
  std::deque<Pedals> actuator = std::deque<Pedals>(5);
  double v = 0.0, a = 0.0;
  std::mt19937 rng{3};
  std::normal_distribution<double> n{0.0, 1.0};
  void Step(const Pedals& p, double dt) {
    actuator.push_back(p);
    const Pedals now = actuator.front();
    actuator.pop_front();
    a = truth.Acceleration(now, v);
    v = std::max(0.0, v + a * dt);
  }
  double measured_v() { return v + 0.005 * n(rng); }
  double measured_a() { return a + 0.05 * n(rng); }
};

constexpr double kDt = 0.02;

TEST(CruiseController, HoldsTwoMetresPerSecondOnACarHeavierThanItsModel) {
  CruiseController c({});
  Car car;
  c.Engage(0.0, 0.0);
  double se = 0.0, peak = 0.0, a_min = 0.0, a_max = 0.0;
  int n = 0;
  for (int k = 0; k < 60 * 50; ++k) {
    const LongCommand cmd = c.Step(car.measured_v(), car.measured_a(), 2.0, kDt);
    a_min = std::min(a_min, cmd.accel_mps2);
    a_max = std::max(a_max, cmd.accel_mps2);
    car.Step(cmd.pedals, kDt);
    if (k * kDt >= 20.0) {
      se += (car.v - 2.0) * (car.v - 2.0);
      peak = std::max(peak, std::abs(car.v - 2.0));
      ++n;
    }
  }
  EXPECT_LT(std::sqrt(se / n), 0.02);
  EXPECT_LT(peak, 0.05);
  EXPECT_GT(c.integrator_mps2(), 0.0);  // the heavier car needs more than the model's throttle
  EXPECT_GE(a_min, -3.5);
  EXPECT_LE(a_max, 2.0);
}

TEST(CruiseController, StopsHoldsTheBrakeAndStartsAgain) {
  CruiseController c({});
  Car car;
  c.Engage(0.0, 0.0);
  auto run = [&](double set, double seconds) {
    LongCommand cmd;
    for (int k = 0; k < seconds * 50; ++k) {
      cmd = c.Step(car.measured_v(), car.measured_a(), set, kDt);
      car.Step(cmd.pedals, kDt);
    }
    return cmd;
  };
  run(2.0, 15.0);
  EXPECT_EQ(c.state(), CruiseState::kEngaged);
  LongCommand cmd = run(0.0, 10.0);
  EXPECT_EQ(c.state(), CruiseState::kStopping);
  EXPECT_LT(car.v, 0.01);
  EXPECT_DOUBLE_EQ(cmd.pedals.brake_pct, 30.0);  // held
  EXPECT_DOUBLE_EQ(cmd.pedals.throttle_pct, 0.0);
  cmd = run(2.0, 0.1);
  EXPECT_EQ(cmd.state, CruiseState::kStarting);
  run(2.0, 15.0);
  EXPECT_EQ(c.state(), CruiseState::kEngaged);
  EXPECT_NEAR(car.v, 2.0, 0.05);
}

TEST(CruiseController, CommandsNothingWhileOff) {
  CruiseController c({});
  const LongCommand cmd = c.Step(5.0, 0.0, 10.0, kDt);
  EXPECT_FALSE(cmd.enable);
  EXPECT_EQ(cmd.state, CruiseState::kOff);
  EXPECT_DOUBLE_EQ(cmd.pedals.throttle_pct, 0.0);
  c.Engage(5.0, 0.0);
  EXPECT_TRUE(c.Step(5.0, 0.0, 10.0, kDt).enable);
  c.Disengage();
  EXPECT_FALSE(c.Step(5.0, 0.0, 10.0, kDt).enable);
}

TEST(CruiseController, TakesANotANumberSetSpeedAsStop) {
  CruiseController c({});
  c.Engage(0.05, 0.0);
  const LongCommand cmd = c.Step(0.0, 0.0, std::nan(""), kDt);
  EXPECT_EQ(cmd.state, CruiseState::kStopping);
  EXPECT_LT(cmd.plan_speed_mps, 0.05);  // planning down to 0
}

TEST(CruiseControllerOptions, NameTheBadField) {
  CruiseController::Options o;
  o.kp = {0.5};
  EXPECT_NE(o.Check().message().find("cruise.kp"), std::string::npos);
  o = {};
  o.hold_brake_pct = 150.0;
  EXPECT_NE(o.Check().message().find("cruise.hold_brake_pct"), std::string::npos);
}

}  // namespace
}  // namespace rimodo::control
