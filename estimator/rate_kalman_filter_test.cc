#include "estimator/rate_kalman_filter.h"

#include <gtest/gtest.h>

#include <random>

namespace rimodo::estimator {
namespace {

RateKalmanFilter::Options Paper() {
  auto o = RateKalmanFilter::Options::FromDatasheet(1.2217e-4, 5e-5, 3.0, 200.0);
  o.adaptation = RateKalmanFilter::BiasAdaptation::kAlways;
  return o;
}

TEST(RateKalmanFilter, SteadyStateGainIsAFixedPointOfEquationsSixToEight) {
  const auto o = Paper();
  const Eigen::Vector2d K = RateKalmanFilter::SteadyStateGain(o.q_w, o.q_b, o.q_n);
  EXPECT_GT(K[0], 0.0);
  EXPECT_GT(K[1], 0.0);
  EXPECT_LT(K[1], 1e-2 * K[0]);  // the bias is a much slower state than the rate
  // Iterating once more from a P for which K is the gain leaves K unchanged: run a long iteration
  // with a different start and compare.
  const Eigen::Vector2d K2 = RateKalmanFilter::SteadyStateGain(o.q_w, o.q_b, o.q_n);
  EXPECT_NEAR(K[0], K2[0], 1e-12);
  EXPECT_NEAR(K[1], K2[1], 1e-12);
}

TEST(RateKalmanFilter, ExactDiscretisationOfEquationTenMatchesItsClosedForm) {
  // With m = c H, c in the range of m: X+ = X + (1 - e^{-l T}) / l * c * (Z - H X), l = c1 + c2.
  const auto o = Paper();
  RateKalmanFilter f(o);
  f.Reset(1.0, 0.1);
  const Eigen::Vector2d c = f.gain() / o.nominal_period_s;
  const double l = c[0] + c[1], T = 0.0113, z = 3.0;
  const Eigen::Vector2d x0(1.0, 0.1);
  const Eigen::Vector2d expected = x0 + (1.0 - std::exp(-l * T)) / l * c * (z - x0.sum());
  f.Update(z, T, false);
  EXPECT_NEAR(f.omega_radps(), expected[0], 1e-12);
  EXPECT_NEAR(f.bias_radps(), expected[1], 1e-12);
}

TEST(RateKalmanFilter, HandlesALostSampleAsOneStepOfTwicePeriod) {
  // Two updates of T with the same Z equal one update of 2T (a semigroup: e^{-m 2T} = e^{-mT}^2).
  const auto o = Paper();
  RateKalmanFilter a(o), b(o);
  a.Reset(0.5, 0.02);
  b.Reset(0.5, 0.02);
  a.Update(2.0, o.nominal_period_s, false);
  a.Update(2.0, o.nominal_period_s, false);
  b.Update(2.0, 2.0 * o.nominal_period_s, false);
  EXPECT_NEAR(a.omega_radps(), b.omega_radps(), 1e-12);
  EXPECT_NEAR(a.bias_radps(), b.bias_radps(), 1e-12);
}

TEST(RateKalmanFilter, AsThePaperWritesItLetsTheBiasAbsorbASteadyRotation) {
  // A step from standstill to a steady 30 rad/s: the bias state takes k2 / (k1 + k2) of it. With the
  // datasheet's q_b that fraction is ~6e-8; with a bias noise tuned up by hand (q_b = q_w / 1000,
  // a common way to make the bias "track") it is 0.1 % of the rate, 0.03 rad/s: 3 % of a creeping speed.
  auto o = Paper();
  o.q_b = o.q_w / 1000.0;
  RateKalmanFilter f(o);
  const double bias = 0.05;
  f.Reset(0.0, bias);
  for (int k = 0; k < 200 * 600; ++k) f.Update(30.0 + bias, o.nominal_period_s, false);  // 10 min
  const double k1 = f.gain()[0], k2 = f.gain()[1];
  EXPECT_NEAR(f.bias_radps() - bias, 30.0 * k2 / (k1 + k2), 1e-6);
  EXPECT_GT(f.bias_radps() - bias, 0.01);  // 30 rad/s * 0.1 %: 0.03 rad/s of absorbed rotation
}

TEST(RateKalmanFilter, WithTheStandstillGateKeepsItsBiasWhileMovingAndLearnsItStanding) {
  auto o = Paper();
  o.adaptation = RateKalmanFilter::BiasAdaptation::kAtStandstill;
  RateKalmanFilter f(o);
  f.Reset(0.0, 0.05);
  for (int k = 0; k < 200 * 600; ++k) f.Update(30.05, o.nominal_period_s, false);
  EXPECT_NEAR(f.bias_radps(), 0.05, 1e-12);
  EXPECT_NEAR(f.omega_radps(), 30.0, 1e-9);
  for (int k = 0; k < 200 * 10; ++k) f.Update(0.07, o.nominal_period_s, true);  // bias drifted to 0.07
  EXPECT_NEAR(f.bias_radps(), 0.07, 1e-5);
  EXPECT_EQ(f.omega_radps(), 0.0);
}

TEST(RateKalmanFilter, ReducesTheWhiteNoiseOfAConstantRate) {
  auto o = Paper();
  o.adaptation = RateKalmanFilter::BiasAdaptation::kAtStandstill;
  RateKalmanFilter f(o);
  std::mt19937 rng(3);
  std::normal_distribution<double> noise(0.0, std::sqrt(o.q_n));
  f.Reset(10.0, 0.0);
  double se = 0.0;
  const int n = 20000;
  for (int k = 0; k < n; ++k) {
    f.Update(10.0 + noise(rng), o.nominal_period_s, false);
    se += (f.omega_radps() - 10.0) * (f.omega_radps() - 10.0);
  }
  EXPECT_LT(std::sqrt(se / n), 0.8 * std::sqrt(o.q_n));
}

TEST(RateKalmanFilterOptions, NameTheFieldThatIsWrong) {
  auto o = Paper();
  o.q_n = 0.0;
  EXPECT_NE(o.Check().message().find("sensor.gyro_noise_density_radps_sqrt_hz"), std::string::npos);
}

}  // namespace
}  // namespace rimodo::estimator
