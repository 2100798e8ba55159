#include "estimator/heading_fusion.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

namespace rimodo::estimator {
namespace {

using Increment = HeadingFusion::Increment;

TEST(HeadingFusion, PassesOneSourceThroughWithItsOwnVariance) {
  HeadingFusion f;
  const Increment in{0, 0.01, 1e-8, 1e-4};
  const auto a = f.Fuse(&in, 1, 0.01);
  EXPECT_DOUBLE_EQ(a.dtheta_rad, 0.01);
  EXPECT_DOUBLE_EQ(a.weight[0], 1.0);
  EXPECT_DOUBLE_EQ(a.heading_var_rad2, 1e-8 + 1e-8);  // r + (2 * 0 + dS) dS
  const auto b = f.Fuse(&in, 1, 0.01);
  EXPECT_DOUBLE_EQ(b.heading_var_rad2, 1e-8 + (2.0 * 1e-4 + 1e-4) * 1e-4);  // the doubt adds up
  EXPECT_DOUBLE_EQ(f.doubt_rad(), 2e-4);
}

TEST(HeadingFusion, AveragesTwoEqualSourcesAndTheirDoubtShrinksByRootTwo) {
  HeadingFusion f;
  const Increment in[2] = {{1, 0.010, 0.0, 1e-4}, {2, 0.012, 0.0, 1e-4}};
  const auto s = f.Fuse(in, 2, 0.01);
  EXPECT_NEAR(s.dtheta_rad, 0.011, 1e-15);
  EXPECT_NEAR(s.doubt_rad, 1e-4 / std::sqrt(2.0), 1e-15);
}

TEST(HeadingFusion, WeighsBiasOverNoiseForALongHorizon) {
  // A quiet source with a bias doubt against a noisy one without: step by step the quiet one wins,
  // over 6000 steps (a minute at 100 Hz) the unbiased one does.
  const Increment in[2] = {{1, 0.0, 1e-12, 1e-6}, {2, 0.0, 1e-10, 0.0}};
  HeadingFusion::Options o;
  o.horizon_s = 0.01;
  HeadingFusion one_step(o);
  EXPECT_GT(one_step.Fuse(in, 2, 0.01).weight[1], 0.98);
  o.horizon_s = 60.0;
  HeadingFusion minute(o);
  EXPECT_LT(minute.Fuse(in, 2, 0.01).weight[1], 0.05);
}

TEST(HeadingFusion, WeighsTheSourceWithLessDoubtMore) {
  HeadingFusion f;
  // A calibrated yaw-rate sensor (0.1 mrad/s over 10 ms) against the wheel gyros' x/y (1 mrad/s).
  const Increment in[3] = {{0, 0.0, 0.0, 1e-6}, {1, 0.001, 0.0, 1e-5}, {2, 0.002, 1e-12, 0.0}};
  const auto s = f.Fuse(in, 3, 0.01);
  EXPECT_NEAR(s.weight[0] + s.weight[1] + s.weight[2], 1.0, 1e-12);
  EXPECT_GT(s.weight[0], 90.0 * s.weight[1]);
  EXPECT_LT(s.doubt_rad, 1e-6);
}

TEST(HeadingFusion, LearnsASourcesBiasAndScaleAgainstTheReferenceAndWeighsItByThem) {
  // Three sources with the same model doubt, through turns and straights. Source 1 reads 2 % more
  // than the reference and 5 mrad/s on top (an optimistic model); source 2 agrees. After a minute
  // both are known, and 1 has lost its weight in the turns and on the straights.
  HeadingFusion f;
  const double dt = 0.01;
  HeadingFusion::Step s;
  for (int i = 0; i < 6000; ++i) {
    const double w = 0.3 * std::sin(i * 0.003);
    const Increment in[3] = {{0, w * dt, 0.0, 1e-4 * dt}, {1, (1.02 * w + 0.005) * dt, 0.0, 1e-4 * dt}, {2, w * dt, 0.0, 1e-4 * dt}};
    s = f.Fuse(in, 3, dt);
  }
  const auto d1 = f.disagreement(1), d2 = f.disagreement(2);
  EXPECT_NEAR(d1.bias_radps, 0.005, 1e-4);
  EXPECT_NEAR(d1.scale, 0.02, 1e-3);
  EXPECT_NEAR(d2.bias_radps, 0.0, 1e-4);
  EXPECT_NEAR(d2.scale, 0.0, 1e-3);
  EXPECT_LT(d1.scale_std, 0.005);
  EXPECT_LT(s.weight[1], 0.02);
  EXPECT_GT(s.weight[2], 5.0 * s.weight[1]);
  // The reference out: the disagreement stays, so does the weight; source 2 carries the heading.
  const double w = 0.2;
  const Increment out[2] = {{1, (1.02 * w + 0.005) * dt, 0.0, 1e-4 * dt}, {2, w * dt, 0.0, 1e-4 * dt}};
  const auto o = f.Fuse(out, 2, dt);
  EXPECT_LT(o.weight[1], 0.02);
  EXPECT_NEAR(o.dtheta_rad, w * dt, 0.02 * 0.025 * dt);
}

TEST(HeadingFusion, GivesAnUncheckedSourceLittleWeightInItsFirstTurn) {
  // Before any turn, a source's scale against the reference is its prior (5 %): in the first turn a
  // 1 % scale doubt is no reason to split the turn with it.
  HeadingFusion f;
  const double dt = 0.01;
  const Increment in[2] = {{0, 0.3 * dt, 0.0, 0.01 * 0.3 * dt}, {1, 0.3 * dt, 0.0, 0.01 * 0.3 * dt}};
  EXPECT_LT(f.Fuse(in, 2, dt).weight[1], 0.1);
}

// The claim of the head: each source's error is a constant bias and scale (fully correlated over
// the drive), the weights move from step to step (the second source's scale doubt grows in turns),
// and the fused heading's std must still cover the error. The weights do not depend on the
// errors, so the error's true std is known in closed form: the claimed std must not be below it,
// and a Monte Carlo of the errors checks that closed form. Summing the fused doubt in quadrature,
// as white increments would, must claim far less (what the test exists to catch).
TEST(HeadingFusion, ItsStdCoversConstantSourceBiasesUnderChangingWeights) {
  const double dt = 0.01, sigma_a = 2e-4, sigma_b = 5e-4, scale_b = 0.01;
  const int steps = 6000;
  auto rate_at = [](int i) { return 0.3 * std::sin(i * 0.003); };  // turns and straights
  // The fused error is A b_a + B b_b + C k_b with these sums of the weights.
  double A = 0.0, B = 0.0, C = 0.0, claimed_var = 0.0, quadrature = 0.0;
  {
    HeadingFusion f;
    for (int i = 0; i < steps; ++i) {
      const double rate = rate_at(i);
      const Increment in[2] = {{1, rate * dt, 0.0, sigma_a * dt}, {2, rate * dt, 0.0, sigma_b * dt + scale_b * std::abs(rate) * dt}};
      const auto s = f.Fuse(in, 2, dt);
      A += s.weight[1] * dt;
      B += s.weight[2] * dt;
      C += s.weight[2] * rate * dt;
      claimed_var += s.heading_var_rad2;
      quadrature += s.doubt_rad * s.doubt_rad;
    }
  }
  const double true_std = std::sqrt(A * A * sigma_a * sigma_a + B * B * sigma_b * sigma_b + C * C * scale_b * scale_b);
  EXPECT_GE(std::sqrt(claimed_var), true_std);
  EXPECT_LT(std::sqrt(claimed_var), 1.5 * true_std);  // honest, not merely huge
  EXPECT_LT(std::sqrt(quadrature), true_std / 3.0);    // white increments would claim far too little
  // The closed form, against the errors themselves.
  std::mt19937 rng(7);
  std::normal_distribution<double> unit(0.0, 1.0);
  double sum_e2 = 0.0;
  const int trials = 200;
  for (int trial = 0; trial < trials; ++trial) {
    HeadingFusion f;
    const double bias_a = sigma_a * unit(rng), bias_b = sigma_b * unit(rng), k_b = scale_b * unit(rng);
    double e = 0.0;
    for (int i = 0; i < steps; ++i) {
      const double rate = rate_at(i);
      const Increment in[2] = {{1, (rate + bias_a) * dt, 0.0, sigma_a * dt},
                               {2, (rate * (1.0 + k_b) + bias_b) * dt, 0.0, sigma_b * dt + scale_b * std::abs(rate) * dt}};
      e += f.Fuse(in, 2, dt).dtheta_rad - rate * dt;
    }
    sum_e2 += e * e;
  }
  EXPECT_NEAR(std::sqrt(sum_e2 / trials), true_std, 0.15 * true_std);
}

}  // namespace
}  // namespace rimodo::estimator
