#include "estimator/speed_fusion.h"

#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <random>

namespace rimodo::estimator {
namespace {

constexpr TimeNs kMs = 1'000'000;

// A seeded drive fed to the fusion: wheels at 200 Hz (noise 3 mm/s, optional outage), a truncating
// speedometer at 50 Hz reading 2 % high with 50 ms delay. Returns the largest output step.
struct Drive {
  std::function<double(double)> speed;   // true speed at t
  std::function<bool(double)> wheels_on = [](double) { return true; };
  double k = 1.02, delay = 0.05;
  bool speedometer = true;
  double max_step = 0.0, max_err = 0.0;
  void Run(SpeedFusion& f, double until_s, double err_from_s = 0.0) {
    std::mt19937 rng(11);
    std::normal_distribution<double> n(0.0, 0.003);
    double prev = NAN;
    for (TimeNs t = 0; t <= static_cast<TimeNs>(until_s * 1e9); t += 5 * kMs) {
      const double ts = ToSeconds(t);
      if (speedometer && t % (20 * kMs) == 0) {
        const double shown = std::abs(speed(std::max(0.0, ts - delay))) * 3.6 * k;
        f.AddSpeedometer(t, shown < 1.0 ? 0.0 : std::floor(shown));
      }
      if (wheels_on(ts)) f.AddWheels(t + kMs, speed(ts + 0.001) + n(rng), 0.003 * 0.003, SpeedFusion::Wheels::kBoth);
      if (!f.initialized()) continue;
      const double out = f.speed_mps();
      if (std::isfinite(prev)) max_step = std::max(max_step, std::abs(out - prev) - std::abs(speed(ts) - speed(ts - 0.005)));
      if (ts >= err_from_s) max_err = std::max(max_err, std::abs(out - speed(ts)));
      prev = out;
    }
  }
};

TEST(SpeedFusion, UsesAQuantisedReadingAsAnIntervalWhenItIsTheOnlyInput) {
  SpeedFusion f({});
  // 7 km/h shown, for a long time: the speed lies in [7, 8) km/h / k.
  for (TimeNs t = 0; t < 5'000 * kMs; t += 20 * kMs) f.AddSpeedometer(t, 7.0);
  const double k = f.calibration().scale();
  EXPECT_GT(f.speed_mps(), 7.0 / 3.6 / k);
  EXPECT_LT(f.speed_mps(), 8.0 / 3.6 / k);
  EXPECT_NEAR(f.speed_mps(), 7.5 / 3.6 / k, 0.05);
  EXPECT_GT(f.speed_std_mps(), 0.02);  // honest: it cannot know better than the interval
}

TEST(SpeedFusion, FollowsTheWheelsAndLearnsTheSpeedometerScaleAtItsStepEdges) {
  SpeedFusion f({});
  Drive d;
  d.k = 1.031;
  d.speed = [](double t) { return 8.0 + 2.0 * std::sin(2.0 * M_PI * t / 20.0); };
  d.Run(f, 120.0, 1.0);
  EXPECT_LT(d.max_err, 0.02);
  EXPECT_GT(f.calibration().edges(), 50u);
  EXPECT_NEAR(f.calibration().scale(), 1.031, 0.002);
  EXPECT_NEAR(f.calibration().delay_s(), 0.05, 0.02);
  EXPECT_FALSE(f.speedometer_disagree());
}

TEST(SpeedFusion, RidesOnTheSpeedometerDuringAWheelOutageAndSlidesBackWithoutAStep) {
  SpeedFusion f({});
  Drive d;
  d.speed = [](double t) { return 9.0 + 1.0 * std::sin(2.0 * M_PI * t / 15.0); };
  d.wheels_on = [](double t) { return t < 60.0 || t > 70.0; };  // 10 s saturated
  d.Run(f, 80.0, 1.0);
  EXPECT_LT(d.max_err, 0.3);   // the speedometer's quantisation while the wheels were out
  EXPECT_LT(d.max_step, 0.05); // no jump going out or coming back
  EXPECT_LT(std::abs(f.speed_mps() - d.speed(80.0)), 0.02);
}

TEST(SpeedFusion, PredictsItsOutputBetweenSpeedometerReadingsInsteadOfHoldingIt) {
  SpeedFusion f({});
  Drive d;
  d.speed = [](double t) { return 4.0 + 0.5 * t; };                 // a steady 0.5 m/s^2
  d.wheels_on = [](double t) { return t < 10.0; };                   // then saturated: speedometer only
  d.Run(f, 12.0);
  // The last reading came at 12.00 s; the output 5, 10 and 15 ms later goes on rising at ~0.5 m/s^2.
  const TimeNs t0 = f.t_ns();
  double prev = f.OutputAt(t0).speed_mps;
  for (int i = 1; i <= 3; ++i) {
    const double now = f.OutputAt(t0 + i * 5 * kMs).speed_mps;
    EXPECT_NEAR(now - prev, 0.5 * 0.005, 0.0015) << "at +" << 5 * i << " ms";
    prev = now;
  }
  // and never further than max_extrapolation_s past the last measurement.
  EXPECT_EQ(f.OutputAt(t0 + 5'000 * kMs).t_ns, t0 + 100 * kMs);
}

TEST(SpeedFusion, KeepsTheWheelsSignInReverseWhereTheSpeedometerShowsOnlyZero) {
  SpeedFusion f({});
  Drive d;
  d.speed = [](double t) { return t < 2.0 ? 0.0 : -0.22; };
  d.Run(f, 10.0, 3.0);
  EXPECT_NEAR(f.speed_mps(), -0.22, 0.01);
  EXPECT_LT(d.max_err, 0.02);
}

TEST(SpeedFusion, WidensItsStdByAContaminationAndLetsTheSourcesLeftPullTheStateBack) {
  // 6 m/s, wheels only; then the state is told it carries 0.2 m/s of an excluded source's error.
  SpeedFusion f({});
  Drive d;
  d.speedometer = false;
  d.speed = [](double) { return 6.0; };
  d.Run(f, 5.0);
  const double std_before = f.speed_std_mps();
  f.AddContamination(0.2 * 0.2);
  EXPECT_NEAR(f.speed_std_mps(), std::hypot(std_before, 0.2), 1e-9);
  // The same wheel measurement 0.1 m/s away moves a contaminated state most of the way (an
  // uncontaminated one, a few percent: its std is mm/s against the wheels' 3 mm/s noise).
  SpeedFusion g({});
  d.Run(g, 5.0);
  const double x = f.filter_speed_mps(), y = g.filter_speed_mps();
  f.AddWheels(5'006 * kMs, x + 0.1, 0.003 * 0.003, SpeedFusion::Wheels::kBoth);
  g.AddWheels(5'006 * kMs, y + 0.1, 0.003 * 0.003, SpeedFusion::Wheels::kBoth);
  EXPECT_GT(f.filter_speed_mps() - x, 0.09);
  EXPECT_LT(g.filter_speed_mps() - y, 0.5 * (f.filter_speed_mps() - x));
  EXPECT_LT(f.speed_std_mps(), 0.01);  // and its std is the measurement's again
}

TEST(SpeedFusion, GoesOnWithTheWheelsAloneWhenTheSpeedometerIsLost) {
  SpeedFusion f({});
  Drive d;
  d.speedometer = false;
  d.speed = [](double t) { return 5.0 + t * 0.1; };
  d.Run(f, 20.0, 0.5);
  EXPECT_LT(d.max_err, 0.02);
  EXPECT_FALSE(f.speedometer_fresh(20'000 * kMs));
  EXPECT_EQ(f.wheels_used(20'001 * kMs, 0.05), SpeedFusion::Wheels::kBoth);
}

TEST(SpeedFusion, ReportsAWrongRadiusAsDisagreementWithTheSpeedometer) {
  SpeedFusion f({});
  Drive d;
  d.k = 1.25;  // as if the configured radius were 20 % too small
  d.speed = [](double) { return 8.0; };
  d.Run(f, 10.0);
  EXPECT_TRUE(f.speedometer_disagree());
}

}  // namespace
}  // namespace rimodo::estimator
