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

// A rounding car steps at q + 0.5 km/h; configured as truncating, rimodo takes that edge for q + 1.
// The fitted scale then depends on the speed (k + 0.5 km/h / v): comparing k from low and high speed
// edges tells the two apart, as speedometer_model.h says.
double ScaleFromEdges(SpeedometerRounding car, SpeedometerRounding configured, int kph_from, int kph_to) {
  const double k_true = 1.03, d_true = 0.05;
  SpeedometerCalibration cal({});
  int n = 0;
  for (int cycle = 0; cycle < 10; ++cycle) {
    for (double a : {0.8, -0.8}) {
      for (int q = kph_from; q < kph_to; ++q) {
        const double true_edge_kph = StepEdgeKph(q, car);
        const double v_edge = true_edge_kph / 3.6 / k_true + a * d_true;
        cal.AddEdge(static_cast<TimeNs>(n++) * 100'000'000, StepEdgeKph(q, configured), v_edge, 0.003, a);
      }
    }
  }
  return cal.scale();
}

TEST(SpeedometerCalibration, AWrongRoundingChoiceShowsAsAScaleThatDependsOnSpeed) {
  using R = SpeedometerRounding;
  const double right_low = ScaleFromEdges(R::kRound, R::kRound, 5, 9);
  const double right_high = ScaleFromEdges(R::kRound, R::kRound, 40, 50);
  EXPECT_NEAR(right_low, right_high, 0.002);
  const double wrong_low = ScaleFromEdges(R::kRound, R::kTruncate, 5, 9);
  const double wrong_high = ScaleFromEdges(R::kRound, R::kTruncate, 40, 50);
  EXPECT_GT(wrong_low - wrong_high, 0.04);  // ~ 1.03 * 0.5 / 7 - 1.03 * 0.5 / 45
  EXPECT_GT(wrong_high, right_high);
}

TEST(SpeedometerCalibration, IgnoresEdgesAtCreepingSpeeds) {
  SpeedometerCalibration cal({});
  cal.AddEdge(0, 1.0, 0.2, 0.003, 0.1);
  EXPECT_EQ(cal.edges(), 0u);
  EXPECT_DOUBLE_EQ(cal.scale(), SpeedometerCalibration::Options{}.scale_prior);
}

}  // namespace
}  // namespace rimodo::estimator
