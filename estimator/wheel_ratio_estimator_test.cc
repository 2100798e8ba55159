#include "estimator/wheel_ratio_estimator.h"

#include <gtest/gtest.h>

#include <random>

namespace rimodo::estimator {
namespace {

// A right tyre 0.8 % larger than configured relative to the left: on a drive with straights and
// turns, the wheels' difference and the gyro's yaw rate tell the ratio apart.
TEST(WheelRatioEstimator, FindsTheLeftRightRadiusRatioFromTheGyroYawRate) {
  const double e_true = 0.008, b = 1.3;
  WheelRatioEstimator est({});
  std::mt19937 rng(5);
  std::normal_distribution<double> n(0.0, 1.0);
  for (int i = 0; i < 200 * 120; ++i) {
    const double t = i * 0.005;
    const double v = 8.0, yaw = std::fmod(t, 30.0) < 10.0 ? 0.3 : 0.0;
    // True wheel speeds, and what configured radii make of them.
    const double vl = v - 0.5 * b * yaw, vr = v + 0.5 * b * yaw;
    const double ml = vl / (1.0 - 0.5 * e_true) + 0.001 * n(rng), mr = vr / (1.0 + 0.5 * e_true) + 0.001 * n(rng);
    est.Add(static_cast<TimeNs>(t * 1e9), ml, mr, yaw + 0.0015 * n(rng), 0.0015, b);
  }
  EXPECT_NEAR(est.ratio_error(), e_true, 3 * est.ratio_error_std() + 2e-4);
  EXPECT_LT(est.ratio_error_std(), 5e-4);
  EXPECT_NEAR(est.CorrectRight(1.0) / est.CorrectLeft(1.0), 1.0 + e_true, 5e-4);
  EXPECT_FALSE(est.disagree());
}

TEST(WheelRatioEstimator, ReportsASpinningWheelAsDisagreement) {
  WheelRatioEstimator est({});
  for (int i = 0; i < 400; ++i) est.Add(static_cast<TimeNs>(i) * 5'000'000, 5.0, 5.0, 0.0, 0.0015, 1.3);
  EXPECT_FALSE(est.disagree());
  for (int i = 400; i < 600; ++i) est.Add(static_cast<TimeNs>(i) * 5'000'000, 5.0, 6.5, 0.0, 0.0015, 1.3);
  EXPECT_TRUE(est.disagree());
  EXPECT_LT(std::abs(est.ratio_error()), 0.01);  // the spin did not teach the ratio
}

TEST(WheelRatioEstimator, LearnsNothingWhenStandingOrCreeping) {
  WheelRatioEstimator est({});
  for (int i = 0; i < 400; ++i) est.Add(static_cast<TimeNs>(i) * 5'000'000, 0.2, 0.3, 0.0, 0.0015, 1.3);
  EXPECT_EQ(est.updates(), 0u);
}

}  // namespace
}  // namespace rimodo::estimator
