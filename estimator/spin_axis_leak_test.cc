#include "estimator/spin_axis_leak.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

namespace rimodo::estimator {
namespace {

// A wheel at 120 Hz whose sensor is tilted 4 deg from the axle, rolling at omega with the car
// turning at yaw_rate: the x/y axes see the tilt's share of the spin plus the rotating yaw rate.
struct TiltedWheel {
  Eigen::Vector2d m{std::sin(4.0 * M_PI / 180.0) * std::cos(0.7), std::sin(4.0 * M_PI / 180.0) * std::sin(0.7)};
  double angle = 0.0;
  std::mt19937 rng{7};
  std::normal_distribution<double> noise{0.0, 0.01};
  Eigen::Vector2d Sample(double omega, double yaw_rate, double dt) {
    angle += omega * dt;
    return m * omega + yaw_rate * Eigen::Vector2d(std::cos(angle), -std::sin(angle)) +
           Eigen::Vector2d(noise(rng), noise(rng));
  }
};

// A minute of driving at 20-60 km/h on a 0.29 m wheel, turning both ways.
void DriveAMinute(SpinAxisLeak& leak, TiltedWheel& wheel) {
  const double dt = 1.0 / 120.0;
  for (int k = 0; k < 120 * 60; ++k) {
    const double t = k * dt;
    const double omega = 15.0 + 8.0 * std::sin(0.2 * t);
    leak.Update(wheel.Sample(omega, 0.3 * std::sin(0.05 * t), dt), omega, dt);
  }
}

TEST(SpinAxisLeak, LearnsTheTiltAndLeavesTheYawRate) {
  SpinAxisLeak leak;
  TiltedWheel wheel;
  const double dt = 1.0 / 120.0;
  DriveAMinute(leak, wheel);
  EXPECT_NEAR(leak.leak().x(), wheel.m.x(), 0.002);
  EXPECT_NEAR(leak.leak().y(), wheel.m.y(), 0.002);
  // At 20 rad/s the tilt alone fakes |m| * 20 = 1.4 rad/s of yaw; corrected, a 0.2 rad/s turn is 0.2.
  const Eigen::Vector2d g = wheel.Sample(20.0, 0.2, dt);
  EXPECT_GT(g.norm(), 1.0);
  EXPECT_NEAR(leak.Correct(g, 20.0).norm(), 0.2, 0.05);
}

TEST(SpinAxisLeak, OneSampleAfterASilenceWeighsAsOneSampleNotAsTheGap) {
  SpinAxisLeak leak;
  TiltedWheel wheel;
  DriveAMinute(leak, wheel);
  // 10 s of silence, then a sample in a hard turn (0.5 rad/s of yaw in x/y): the fit keeps the tilt.
  leak.Update(wheel.Sample(20.0, 0.5, 10.0), 20.0, 10.0);
  EXPECT_NEAR(leak.leak().x(), wheel.m.x(), 0.003);
  EXPECT_NEAR(leak.leak().y(), wheel.m.y(), 0.003);
}

TEST(SpinAxisLeak, IsZeroUntilItHasSeenEnoughSpinAndWithAnAlignedSensor) {
  SpinAxisLeak leak;
  EXPECT_EQ(leak.leak(), Eigen::Vector2d::Zero());
  leak.Update(Eigen::Vector2d(0.07, 0.0), 1.0, 0.1);  // a second of slow rolling is not enough
  EXPECT_EQ(leak.leak(), Eigen::Vector2d::Zero());
  SpinAxisLeak aligned;
  TiltedWheel wheel;
  wheel.m.setZero();
  for (int k = 0; k < 120 * 30; ++k) aligned.Update(wheel.Sample(20.0, 0.1, 1.0 / 120.0), 20.0, 1.0 / 120.0);
  EXPECT_LT(aligned.leak().norm(), 0.002);
}

TEST(SpinAxisLeak, FollowsTheSpinBackwardsToo) {
  SpinAxisLeak leak;
  TiltedWheel wheel;
  for (int k = 0; k < 120 * 30; ++k) leak.Update(wheel.Sample(-12.0, 0.0, 1.0 / 120.0), -12.0, 1.0 / 120.0);
  EXPECT_NEAR((leak.leak() - wheel.m).norm(), 0.0, 0.002);
}

}  // namespace
}  // namespace rimodo::estimator
