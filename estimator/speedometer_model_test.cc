#include "estimator/speedometer_model.h"

#include <gtest/gtest.h>

#include <random>

namespace rimodo::estimator {
namespace {

TEST(ReadingInterval, ATruncatingCarsReadingCoversTheNextWholeKph) {
  const SpeedInterval in = ReadingInterval(30.0, SpeedometerRounding::kTruncate);
  EXPECT_DOUBLE_EQ(in.lo_mps, 30.0 / 3.6);
  EXPECT_DOUBLE_EQ(in.hi_mps, 31.0 / 3.6);
  EXPECT_DOUBLE_EQ(StepEdgeKph(30.0, SpeedometerRounding::kTruncate), 31.0);
}

TEST(ReadingInterval, ARoundingCarsReadingIsCentredButZeroStillMeansBelowOneKph) {
  const SpeedInterval in = ReadingInterval(30.0, SpeedometerRounding::kRound);
  EXPECT_DOUBLE_EQ(in.lo_mps, 29.5 / 3.6);
  EXPECT_DOUBLE_EQ(in.hi_mps, 30.5 / 3.6);
  EXPECT_DOUBLE_EQ(ReadingInterval(0.0, SpeedometerRounding::kRound).hi_mps, 1.0 / 3.6);
  EXPECT_DOUBLE_EQ(ReadingInterval(1.0, SpeedometerRounding::kRound).lo_mps, 1.0 / 3.6);
  EXPECT_DOUBLE_EQ(StepEdgeKph(0.0, SpeedometerRounding::kRound), 1.0);
  EXPECT_DOUBLE_EQ(StepEdgeKph(30.0, SpeedometerRounding::kRound), 30.5);
}

// A car whose speedometer reads 3 % high with 70 ms delay, accelerating and braking: every edge
// crossing, with the crossing time known to within the 20 ms period.
TEST(SpeedometerCalibration, FindsTheScaleAndTheDelayFromRisingAndFallingEdges) {
  const double k_true = 1.03, d_true = 0.07;
  SpeedometerCalibration cal({});
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(-0.5, 0.5);
  int edges = 0;
  for (int cycle = 0; cycle < 20; ++cycle) {
    for (double sgn : {1.0, -1.0}) {
      const double a = sgn * (0.5 + 0.05 * cycle);
      for (int kph = 10; kph <= 40; ++kph) {
        // The delayed speed crossed kph / k at t_e - d; the IMU speed at t_e is that plus a d.
        const double v_edge = kph / 3.6 / k_true + a * d_true;
        const double timing = u(rng) * 0.02 * a;  // the edge is known to within one period
        const TimeNs t = static_cast<TimeNs>((cycle * 1000 + edges) * 1e7);
        cal.AddEdge(t, kph, v_edge + timing, 0.003, a);
        ++edges;
      }
    }
  }
  EXPECT_NEAR(cal.scale(), k_true, 3 * cal.scale_std() + 1e-4);
  EXPECT_LT(cal.scale_std(), 0.001);
  EXPECT_NEAR(cal.delay_s(), d_true, 0.01);
}

TEST(SpeedometerCalibration, IgnoresEdgesAtCreepingSpeeds) {
  SpeedometerCalibration cal({});
  cal.AddEdge(0, 1.0, 0.2, 0.003, 0.1);
  EXPECT_EQ(cal.edges(), 0u);
  EXPECT_DOUBLE_EQ(cal.scale(), SpeedometerCalibration::Options{}.scale_prior);
}

}  // namespace
}  // namespace rimodo::estimator
