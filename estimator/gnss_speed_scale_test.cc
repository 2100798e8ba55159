#include "estimator/gnss_speed_scale.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

namespace rimodo::estimator {
namespace {

constexpr double kTrueScale = 0.975;  // the tyre rolls 2.5 % smaller than configured

// A drive that speeds up from 3 to 9 m/s at 0.5 m/s^2 and brakes back at 3 m/s^2, over and over; wheels at 100 Hz at the configured radius
// (v / s), a receiver at 5 Hz with 0.05 m/s Doppler noise, its frames `late_s` after the instant.
struct Drive {
  double late_s = 0.0;
  double speed(double t) const {
    const double u = std::fmod(t, 14.0);
    return u < 12.0 ? 3.0 + 0.5 * u : 9.0 - 3.0 * (u - 12.0);
  }
};

void DriveThrough(GnssSpeedScale& est, const Drive& d, double duration_s, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> n(0.0, 1.0);
  for (int i = 0; i <= static_cast<int>(duration_s * 100); ++i) {
    const double t = i * 0.01;
    est.AddWheels(static_cast<TimeNs>(std::llround(t * 1e9)), d.speed(t) / kTrueScale, 0.0);
    const double t_fix = t - d.late_s;
    if (i % 20 == 0 && t_fix > 0.0) {
      est.Add(GnssVelocity{static_cast<TimeNs>(std::llround(t * 1e9)), d.speed(t_fix) + 0.05 * n(rng), 0.05});
    }
  }
}

TEST(GnssSpeedScale, FindsTheRollingRadiusScaleFromTheDopplerSpeedInTwoMinutes) {
  GnssSpeedScale est({});
  DriveThrough(est, Drive{}, 120.0, 3);
  EXPECT_GT(est.updates(), 500u);
  EXPECT_LT(est.scale_std(), 0.0005);
  EXPECT_NEAR(est.scale(), kTrueScale, 3.0 * est.scale_std());
}

TEST(GnssSpeedScale, TakesTheWheelSpeedAtTheFixInstantLessTheReceiverLatency) {
  // The fix describes the car 0.3 s before its frame while the car speeds up: without the latency
  // the wheel speed it is compared to is 0.15 m/s too high (the gate on acceleration, 1 m/s^2,
  // lets a 0.5 m/s^2 ramp through).
  Drive late{0.3};
  GnssSpeedScale::Options with_latency;
  with_latency.latency_s = 0.3;
  GnssSpeedScale right(with_latency), wrong({});
  DriveThrough(right, late, 120.0, 4);
  DriveThrough(wrong, late, 120.0, 4);
  EXPECT_NEAR(right.scale(), kTrueScale, 3.0 * right.scale_std());
  EXPECT_LT(wrong.scale(), kTrueScale - 0.01);
}

TEST(GnssSpeedScale, LeavesOutFixesWhenSlowAcceleratingOrTurning) {
  GnssSpeedScale est({});
  for (int i = 0; i < 1000; ++i) {
    const double t = i * 0.01;
    const auto t_ns = static_cast<TimeNs>(std::llround(t * 1e9));
    // 0-1 s creeping, 1-5 s accelerating at 2 m/s^2, 5-10 s turning at 0.3 rad/s.
    const double v = t < 1.0 ? 0.5 : t < 5.0 ? 0.5 + 2.0 * (t - 1.0) : 8.5;
    est.AddWheels(t_ns, v, t < 5.0 ? 0.0 : 0.3);
    if (i % 20 == 10) est.Add(GnssVelocity{t_ns, v * kTrueScale, 0.05});
  }
  EXPECT_EQ(est.updates(), 0u);
  EXPECT_EQ(est.skipped(), 50u);
  EXPECT_DOUBLE_EQ(est.scale(), 1.0);
}

TEST(GnssSpeedScale, RejectsADopplerOutlierAndCountsIt) {
  GnssSpeedScale est({});
  DriveThrough(est, Drive{}, 30.0, 5);
  const double before = est.scale();
  const auto t_ns = static_cast<TimeNs>(std::llround(30.0 * 1e9));
  EXPECT_FALSE(est.Add(GnssVelocity{t_ns, Drive{}.speed(30.0) + 3.0, 0.05}));
  EXPECT_EQ(est.rejected(), 1u);
  EXPECT_DOUBLE_EQ(est.scale(), before);
}

TEST(GnssSpeedScale, IgnoresAFixOutsideTheWheelHistoryOrNotFinite) {
  GnssSpeedScale est({});
  EXPECT_FALSE(est.Add(GnssVelocity{1'000'000'000, 5.0, 0.05}));  // no wheels yet
  DriveThrough(est, Drive{}, 5.0, 6);
  const uint64_t updates = est.updates();
  EXPECT_FALSE(est.Add(GnssVelocity{60'000'000'000, 5.0, 0.05}));  // after the newest wheel sample
  EXPECT_FALSE(est.Add(GnssVelocity{4'000'000'000, std::nan(""), 0.05}));
  EXPECT_EQ(est.updates(), updates);
}

TEST(GnssSpeedScale, OptionsNameTheBadField) {
  GnssSpeedScale::Options o;
  o.min_speed_mps = 0.0;
  EXPECT_NE(o.Check().message().find("gnss_speed.min_speed_mps"), std::string::npos);
  o = {};
  o.latency_s = -0.1;
  EXPECT_NE(o.Check().message().find("gnss_speed.latency_s"), std::string::npos);
}

}  // namespace
}  // namespace rimodo::estimator
