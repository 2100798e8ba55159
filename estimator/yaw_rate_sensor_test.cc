#include "estimator/yaw_rate_sensor.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

namespace rimodo::estimator {
namespace {

constexpr TimeNs kPeriodNs = 20'000'000;  // 50 Hz, an ESC's CAN rate

TEST(YawRateSensor, LearnsItsBiasWhileTheCarStandsAndCorrectsTheRateWithIt) {
  YawRateSensor::Options o;
  o.quantum_radps = 0.01 * M_PI / 180.0;
  YawRateSensor s(o);
  std::mt19937 rng(3);
  std::normal_distribution<double> n(0.0, o.noise_std_radps);
  const double bias = 0.0045;  // WID trial02's body sensor at the start
  TimeNs t = 0;
  for (int i = 0; i < 150; ++i, t += kPeriodNs) s.Add({t, bias + n(rng)}, true);  // 3 s still
  EXPECT_NEAR(s.bias_radps(), bias, 4.0 * o.noise_std_radps / std::sqrt(150.0));
  EXPECT_LT(s.bias_std_radps(), 0.0002);
  EXPECT_EQ(s.bias_updates(), 150u - 24u);
  // Driving a 0.2 rad/s turn: the bias is no longer learnt, and taken off.
  for (int i = 0; i < 50; ++i, t += kPeriodNs) s.Add({t, 0.2 + bias + n(rng)}, false);
  ASSERT_TRUE(s.RateAt(t - kPeriodNs));
  EXPECT_NEAR(*s.RateAt(t - kPeriodNs), 0.2, 4.0 * o.noise_std_radps);
  EXPECT_EQ(s.bias_updates(), 150u - 24u);
}

TEST(YawRateSensor, TakesNoShortPauseForAStandstillAndHasNoRateOnceSilent) {
  YawRateSensor::Options o;
  YawRateSensor s(o);
  TimeNs t = 0;
  for (int i = 0; i < 10; ++i, t += kPeriodNs) s.Add({t, 0.3}, true);  // 0.2 s "still" in a turn: no
  EXPECT_EQ(s.bias_updates(), 0u);
  EXPECT_DOUBLE_EQ(s.bias_std_radps(), o.bias_prior_std_radps);
  EXPECT_TRUE(s.RateAt(t));
  EXPECT_FALSE(s.RateAt(t + static_cast<TimeNs>(o.timeout_s * 1e9) + kPeriodNs));
}

TEST(YawRateSensor, CountsTheBiasUncertaintyOnceAStepAndTheNoiseAveraged) {
  YawRateSensor::Options o;
  YawRateSensor s(o);
  // Before any standstill: the prior's bias over 1 s is 0.0087 rad, the noise's sqrt(0.02) of its std.
  const double v = s.StepVariance(1.0);
  EXPECT_NEAR(v, o.bias_prior_std_radps * o.bias_prior_std_radps + o.noise_std_radps * o.noise_std_radps * 0.02, 1e-12);
  EXPECT_TRUE(o.Check().ok());
  o.noise_std_radps = 0.0;
  EXPECT_NE(o.Check().message().find("vehicle.yaw_rate_noise_std_radps"), std::string::npos);
}

}  // namespace
}  // namespace rimodo::estimator
