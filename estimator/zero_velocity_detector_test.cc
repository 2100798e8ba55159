#include "estimator/zero_velocity_detector.h"

#include <gtest/gtest.h>

#include <cmath>

namespace rimodo::estimator {
namespace {

using S = ZeroVelocityDetector::Speedometer;
constexpr TimeNs kPeriodNs = 5'000'000;  // 200 Hz

void Feed(ZeroVelocityDetector& d, double seconds, double omega_radps, bool with_accel, TimeNs* t) {
  double angle = 0.0;
  for (int k = 0; k < seconds * 200; ++k, *t += kPeriodNs) {
    angle += omega_radps * 0.005;
    d.AddGyro(*t, 0.05 + omega_radps);
    if (with_accel) d.AddAccel(*t, Eigen::Vector3d(9.81 * std::sin(angle), 9.81 * std::cos(angle), 0.0));
  }
}

TEST(ZeroVelocityDetector, SaysStillForAStillWheel) {
  ZeroVelocityDetector d({});
  TimeNs t = 0;
  Feed(d, 1.0, 0.0, true, &t);
  EXPECT_TRUE(d.Standstill(t, S::kAbsent));
  EXPECT_TRUE(d.Standstill(t, S::kZero));
  EXPECT_FALSE(d.Standstill(t, S::kMoving));
}

TEST(ZeroVelocityDetector, SeesASteadyRollThroughTheRotatingGravity) {
  ZeroVelocityDetector d({});
  TimeNs t = 0;
  Feed(d, 1.0, 0.6, true, &t);  // 0.1 m/s on a Husky wheel: the gyro alone looks steady
  EXPECT_FALSE(d.Standstill(t, S::kZero));
}

TEST(ZeroVelocityDetector, WithoutAnAccelerometerNeedsTheSpeedometer) {
  ZeroVelocityDetector d({});
  TimeNs t = 0;
  Feed(d, 1.0, 9.0, false, &t);  // steady 1.5 m/s: low gyro spread
  EXPECT_FALSE(d.Standstill(t, S::kAbsent));
  EXPECT_FALSE(d.Standstill(t, S::kMoving));
  TimeNs t2 = 0;
  ZeroVelocityDetector still({});
  Feed(still, 1.0, 0.0, false, &t2);
  EXPECT_TRUE(still.Standstill(t2, S::kZero));
  EXPECT_FALSE(still.Standstill(t2, S::kAbsent));
}

TEST(ZeroVelocityDetector, GivesTheSameAnswersAfterAnHourOfDrivingAndStopping) {
  // The spread is kept as running sums: after 720 000 samples of driving at large rates and
  // stopping, a stop must still look like one and a slow roll must not (no drift in the sums).
  ZeroVelocityDetector d({});
  TimeNs t = 0;
  for (int cycle = 0; cycle < 60; ++cycle) {
    Feed(d, 50.0, 30.0 + cycle, true, &t);  // 50 s at 30+ rad/s (about 30 km/h on an e2o)
    EXPECT_FALSE(d.Standstill(t, S::kZero)) << "cycle " << cycle;
    Feed(d, 10.0, 0.0, true, &t);
    EXPECT_TRUE(d.Standstill(t, S::kZero)) << "cycle " << cycle;
  }
  Feed(d, 1.0, 0.6, true, &t);
  EXPECT_FALSE(d.Standstill(t, S::kZero));
}

}  // namespace
}  // namespace rimodo::estimator
