#include "estimator/odometry_preintegrator.h"

#include <gtest/gtest.h>

namespace rimodo::estimator {
namespace {

constexpr TimeNs kMs = 1'000'000;

TEST(OdometryPreintegrator, SplitsTheStepThatSpansAFixLinearlyAtItsTimeStamp) {
  OdometryPreintegrator p({});
  p.Start(0);
  const Eigen::Matrix2d Q = Eigen::Vector2d(1e-6, 1e-6).asDiagonal();
  p.Add(10 * kMs, 0.10, 0.0, Q);
  p.Add(20 * kMs, 0.10, 0.0, Q);
  // A fix at 14 ms: 40 % of the second step belongs before it.
  const OdometryIncrement a = p.Cut(14 * kMs);
  EXPECT_EQ(a.t1_ns, 14 * kMs);
  EXPECT_NEAR(a.delta[0], 0.14, 1e-12);
  p.Add(30 * kMs, 0.10, 0.0, Q);
  const OdometryIncrement b = p.Cut(30 * kMs);
  EXPECT_EQ(b.t0_ns, 14 * kMs);
  EXPECT_NEAR(b.delta[0], 0.16, 1e-12);  // the rest of the split step and the next one
  EXPECT_NEAR(a.delta[0] + b.delta[0], 0.30, 1e-12);
}

TEST(OdometryPreintegrator, IntegratesEquationSixteenInTheFirstNodesFrame) {
  OdometryPreintegrator p({});
  p.Start(0);
  const Eigen::Matrix2d Q = Eigen::Vector2d(1e-6, 1e-8).asDiagonal();
  // A quarter circle of radius 10 m in 1000 steps.
  const int n = 1000;
  const double dth = (M_PI / 2) / n, ds = 10.0 * (M_PI / 2) / n;
  for (int i = 1; i <= n; ++i) p.Add(static_cast<TimeNs>(i) * kMs, ds, dth, Q);
  const OdometryIncrement inc = p.Cut(n * kMs);
  EXPECT_NEAR(inc.delta[0], 10.0, 1e-4);
  EXPECT_NEAR(inc.delta[1], 10.0, 1e-4);
  EXPECT_NEAR(inc.delta[2], M_PI / 2, 1e-12);
  // The propagated covariance grows along the arc: the lateral error from the heading noise.
  EXPECT_GT(inc.covariance(0, 0), 0.0);
  EXPECT_GT(inc.covariance(2, 2), n * 1e-8 * 0.99);
}

TEST(OdometryPreintegrator, MotionNobodyMeasuredWidensTheIncrementButDoesNotMoveIt) {
  OdometryPreintegrator p(OdometryPreintegrator::Options{});
  const Eigen::Matrix2d Q = Eigen::Vector2d(1e-6, 1e-6).asDiagonal();
  p.Start(0);
  p.Add(10 * kMs, 0.10, 0.0, Q);
  const OdometryIncrement before = p.Current();
  p.AddUnknownMotion(100.0, 1.0);
  const OdometryIncrement after = p.Current();
  EXPECT_NEAR((after.delta - before.delta).norm(), 0.0, 1e-12);
  EXPECT_NEAR(after.covariance(0, 0) - before.covariance(0, 0), 100.0, 1e-9);
  EXPECT_NEAR(after.covariance(1, 1) - before.covariance(1, 1), 100.0, 1e-9);
  EXPECT_NEAR(after.covariance(2, 2) - before.covariance(2, 2), 1.0, 1e-9);
  // Driving on with an unknown heading: the lateral position becomes unknown too.
  p.Add(1010 * kMs, 10.0, 0.0, Q);
  EXPECT_GT(p.Current().covariance(1, 1), 100.0 + 50.0);
}

TEST(OdometryPreintegrator, GivesThePapersTenPercentRuleWhenAskedTo) {
  OdometryPreintegrator::Options o;
  o.noise = OdometryNoise::kPaperTenPercent;
  OdometryPreintegrator p(o);
  p.Start(0);
  p.Add(100 * kMs, 2.0, 0.1, Eigen::Matrix2d::Zero());
  const OdometryIncrement inc = p.Cut(100 * kMs);
  EXPECT_NEAR(std::sqrt(inc.covariance(0, 0)), 0.1 * std::abs(inc.delta[0]), 1e-12);
  EXPECT_NEAR(std::sqrt(inc.covariance(2, 2)), 0.1 * 0.1, 1e-12);
  EXPECT_NEAR(std::sqrt(inc.covariance(1, 1)), std::max(0.1 * std::abs(inc.delta[1]), o.min_std_m), 1e-12);
}

}  // namespace
}  // namespace rimodo::estimator
