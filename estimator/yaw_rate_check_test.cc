#include "estimator/yaw_rate_check.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

namespace rimodo::estimator {
namespace {

constexpr TimeNs kStepNs = 10'000'000;  // the odometry's 100 Hz

TEST(YawRateCheck, AgreesWithTheWheelsThroughNoiseAndTurns) {
  YawRateCheck check({});
  std::mt19937 rng(1);
  std::normal_distribution<double> noise(0.0, 0.005);
  TimeNs t = 0;
  for (int i = 0; i < 6000; ++i, t += kStepNs) {
    const double w = 0.3 * std::sin(i * 0.002);  // turns up to 0.3 rad/s
    EXPECT_FALSE(check.Add(t, 1.02 * w + noise(rng), w + noise(rng), 0.002, 5.0));
  }
  EXPECT_FALSE(check.faulted());
  EXPECT_EQ(check.faults(), 0u);
  EXPECT_EQ(check.checks(), 6000u);
}

TEST(YawRateCheck, FaultsAStuckSensorAfterPersistSAndReturnsWhatItTurnedTheHeadingBy) {
  YawRateCheck::Options o;
  YawRateCheck check(o);
  TimeNs t = 0;
  for (int i = 0; i < 100; ++i, t += kStepNs) check.Add(t, 0.0, 0.0, 0.0, 0.0);
  // The car turns at 0.2 rad/s; the sensor is stuck at 0.
  std::optional<YawRateCheck::Missed> turned;
  int steps = 0;
  for (; !turned && steps < 200; ++steps, t += kStepNs) turned = check.Add(t, 0.0, 0.2, 0.0, 0.0);
  ASSERT_TRUE(turned);
  EXPECT_TRUE(check.faulted());
  EXPECT_EQ(check.faults(), 1u);
  // The headings part by heading_margin_rad + 10 % of the turn (0.2 t = 0.02 + 0.1 * 0.2 t: 0.11 s),
  // before the rate's persist_s.
  EXPECT_EQ(check.heading_faults(), 1u);
  EXPECT_LT(steps * 0.01, o.persist_s);
  EXPECT_NEAR(steps * 0.01, o.heading_margin_rad / (0.2 * (1.0 - o.heading_relative)), 0.011);
  EXPECT_NEAR(turned->heading_rad, -0.2 * steps * 0.01, 0.2 * 0.011) << "it missed 0.2 rad/s until found";
  EXPECT_EQ(turned->lateral_m, 0.0) << "speed 0: the car did not move on the wrong heading";
  // Still stuck: no second fault while faulted; agreeing again: believed again once the window has
  // let go of the disagreement and recover_s have passed since.
  for (int i = 0; i < 300; ++i, t += kStepNs) EXPECT_FALSE(check.Add(t, 0.0, 0.2, 0.0, 0.0));
  EXPECT_EQ(check.faults(), 1u);
  const int recover = static_cast<int>(std::lround(o.recover_s / 0.01));
  const int window = static_cast<int>(std::lround(o.window_s / 0.01));
  for (int i = 0; i < recover + 10; ++i, t += kStepNs) check.Add(t, 0.1, 0.1, 0.0, 0.0);
  EXPECT_TRUE(check.faulted()) << "recover_s of agreeing rates, but the window still holds the stuck seconds";
  for (int i = 0; i < window; ++i, t += kStepNs) check.Add(t, 0.1, 0.1, 0.0, 0.0);
  EXPECT_FALSE(check.faulted());
  EXPECT_EQ(check.recoveries(), 1u);
}

TEST(YawRateCheck, WidensItsMarginByTheTurnAndTheWheelsOwnDoubt) {
  YawRateCheck check({});
  TimeNs t = 0;
  // 0.5 rad/s against 0.55 for 2 s: 0.05 off, inside 0.05 + 15 % of 0.5; the headings 0.1 rad
  // apart, inside 0.03 + 10 % of the 1 rad turned.
  for (int i = 0; i < 200; ++i, t += kStepNs) EXPECT_FALSE(check.Add(t, 0.55, 0.5, 0.0, 0.0));
  // 0.06 off at no turn for 0.4 s: beyond 0.05, but inside it with the wheels' 0.02 doubt.
  for (int i = 0; i < 40; ++i, t += kStepNs) EXPECT_FALSE(check.Add(t, 0.06, 0.0, 0.02, 0.0));
  EXPECT_EQ(check.faults(), 0u);
  // A sign error in a 0.1 rad/s turn is found.
  bool found = false;
  for (int i = 0; i < 100; ++i, t += kStepNs) found |= check.Add(t, -0.1, 0.1, 0.0, 0.0).has_value();
  EXPECT_TRUE(found);
}

TEST(YawRateCheck, FaultsASlowDriftUnderTheRateMarginByTheHeadingsOverItsWindow) {
  // Driving straight; from 1 s the sensor's offset grows by 0.002 rad/s each second (an offset
  // drift): 0.05 rad/s, the rate's margin, only after 26 s, 0.6 rad of heading by then.
  YawRateCheck::Options o;
  YawRateCheck check(o);
  TimeNs t = 0;
  std::optional<YawRateCheck::Missed> turned;
  double at_s = 0.0, missed_rad = 0.0;
  for (int i = 0; i < 3000 && !turned; ++i, t += kStepNs) {
    at_s = i * 0.01;
    const double drift = std::max(0.0, at_s - 1.0) * 0.002;
    missed_rad += drift * 0.01;
    turned = check.Add(t, drift, 0.0, 0.0005, 0.0);  // the wheels' doubt of a converged ratio at 5 m/s
  }
  ASSERT_TRUE(turned);
  EXPECT_EQ(check.heading_faults(), 1u);
  EXPECT_LT(at_s, 8.0) << "found by the headings";
  EXPECT_LT((at_s - 1.0) * 0.002, 0.5 * o.margin_radps) << "the rate alone was far inside its margin";
  EXPECT_NEAR(turned->heading_rad, missed_rad, 0.2 * missed_rad) << "what the window saw is most of what it missed";
}

TEST(YawRateCheck, ReturnsTheSidewaysErrorTheCarDroveIntoOnTheSensorsWrongHeading) {
  // The drift of the test above at 8 m/s: by the time it is found, the heading it turned has moved
  // the pose sideways by integral v (integral drift dt) dt, which the caller adds to the position's
  // variance (without it, odom was 1.5 m off at a 0.3 m std on the simulated long cruise).
  YawRateCheck check({});
  TimeNs t = 0;
  std::optional<YawRateCheck::Missed> missed;
  double heading_rad = 0.0, lateral_m = 0.0;
  constexpr double kSpeedMps = 8.0;
  for (int i = 0; i < 3000 && !missed; ++i, t += kStepNs) {
    const double drift = std::max(0.0, i * 0.01 - 1.0) * 0.002;
    lateral_m += kSpeedMps * 0.01 * (heading_rad + 0.5 * drift * 0.01);
    heading_rad += drift * 0.01;
    missed = check.Add(t, drift, 0.0, 0.0005, -kSpeedMps);  // reversing: the speed's sign does not matter
  }
  ASSERT_TRUE(missed);
  EXPECT_GT(missed->lateral_m, 0.0) << "the same side as the heading's error";
  EXPECT_NEAR(missed->lateral_m, lateral_m, 0.25 * lateral_m) << "what the window saw is most of the sideways error";
  EXPECT_GT(missed->lateral_m, 0.2) << "tens of centimetres: a sideways error the std must carry";
}

TEST(YawRateCheck, RefusesOptionsThatCannotCheck) {
  YawRateCheck::Options o;
  o.margin_radps = 0.0;
  EXPECT_NE(o.Check().message().find("yaw_rate_check.margin_radps"), std::string::npos);
  o = {};
  o.relative = 1.0;
  EXPECT_NE(o.Check().message().find("yaw_rate_check.relative"), std::string::npos);
}

}  // namespace
}  // namespace rimodo::estimator
