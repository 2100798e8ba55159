#include "estimator/yaw_rate_sensor.h"

#include <gtest/gtest.h>

#include <cmath>
#include <optional>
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

namespace rimodo::estimator {
namespace {

// A drive at 8 m/s: straights and left turns, the sensor reading (1 + k) w + b with a bias that
// moved since the last standstill, the receiver's course (5 Hz, 0.01 rad noise) along the way.
TEST(YawRateSensor, TracksItsBiasAndScaleAgainstTheGnssCourseWhileDriving) {
  YawRateSensor::Options o;
  YawRateSensor s(o);
  std::mt19937 rng(7);
  std::normal_distribution<double> n(0.0, o.noise_std_radps), course_noise(0.0, 0.01);
  const double bias0 = 0.003, bias = 0.0034, k = 0.004;
  TimeNs t = 0;
  for (int i = 0; i < 250; ++i, t += kPeriodNs) s.Add({t, bias0 + n(rng)}, true);  // 5 s still
  EXPECT_NEAR(s.bias_radps(), bias0, 0.0005);
  double yaw = 0.4;  // the true heading (ENU), unknown to the sensor
  double max_bias_step = 0.0, max_scale_step = 0.0;
  for (int i = 0; i < 50 * 600; ++i, t += kPeriodNs) {
    const double sec = i * 0.02;
    const double w = std::fmod(sec, 60.0) < 10.0 ? 0.157 : 0.0;  // a quarter turn in 10 s every minute
    yaw += w * 0.02;
    s.Add({t, (1.0 + k) * w + bias + n(rng)}, false);
    if (i % 10 == 0) {
      const double b = s.bias_radps(), sc = s.scale_error();
      s.AddCourse({t, 8.0, 0.05, std::remainder(yaw + course_noise(rng), 2.0 * M_PI)});
      // The correction comes in small steps: the rate changes by micro-rad/s, no jump.
      max_bias_step = std::max(max_bias_step, std::abs(s.bias_radps() - b));
      max_scale_step = std::max(max_scale_step, std::abs(s.scale_error() - sc));
    }
  }
  EXPECT_GT(s.courses_used(), 2000u) << "courses in turns are left out";
  EXPECT_LT(s.courses_used(), 3000u);
  EXPECT_EQ(s.courses_refused(), 0u);
  EXPECT_NEAR(s.bias_radps(), bias, 3.0 * s.bias_std_radps() + 1e-5);
  EXPECT_LT(s.bias_std_radps(), 1e-4);
  EXPECT_NEAR(s.scale_error(), k, 3.0 * s.scale_std() + 1e-4);
  EXPECT_LT(s.scale_std(), 0.002);
  // The heading itself never jumps (c is not fed back); its rate changes at a course by the bias's
  // step plus the scale's on a rate of at most course_max_turn_radps.
  EXPECT_LT(max_bias_step, 1e-4) << "rad/s in one course";
  EXPECT_LT(max_bias_step + max_scale_step * o.course_max_turn_radps, 1e-3) << "rad/s in one course";
}

TEST(YawRateSensor, AccumulatesTheBiasDoubtOverTheWholeDriveNotAsIfEachStepHadItsOwnBias) {
  YawRateSensor::Options o;
  YawRateSensor s(o);
  TimeNs t = 0;
  for (int i = 0; i < 250; ++i, t += kPeriodNs) s.Add({t, 0.0}, true);  // 5 s still
  const double sigma_b = s.bias_std_radps();
  ASSERT_GT(sigma_b, 0.0);
  // 100 s straight at 50 steps a second: the bias's doubt is sigma_b * 100 s in the heading.
  double var = 0.0, per_step = 0.0;
  for (int i = 0; i < 5000; ++i) {
    var += s.TakeHeadingStep(0.02, 0.0);
    per_step += s.StepVariance(0.02);
  }
  const double white = o.noise_std_radps * o.noise_std_radps * 0.02 * 100.0;
  EXPECT_NEAR(var, sigma_b * sigma_b * 100.0 * 100.0 + white, 1e-9 * var);
  EXPECT_NEAR(s.heading_error_bound_rad(), sigma_b * 100.0, 1e-12);
  // Step by step (the graph's factors) the bias would count 5000 times less.
  EXPECT_LT(per_step - white, 1e-3 * (var - white));
  // A turn adds the scale's doubt on the angle turned: pi/2 at the 1 % prior, 15.7 mrad.
  const double before = s.heading_error_bound_rad();
  s.TakeHeadingStep(0.0, 0.5 * M_PI);
  EXPECT_NEAR(s.heading_error_bound_rad() - before, o.scale_prior_std * 0.5 * M_PI, 1e-12);
}

// The bias moved by 0.3 mrad/s since the standstill; the courses (8 m/s, 5 Hz, 0.01 rad) see the
// heading error it gathers. Each drive steps the sensor's own heading (TakeHeadingStep) as the
// dead reckoning does.
TEST(YawRateSensor, SeesTheHeadingErrorItsBiasGatheredAndNeverMoreThanItsOwnDoubtAllows) {
  for (const bool stepped : {true, false}) {
    YawRateSensor s({});
    std::mt19937 rng(11);
    std::normal_distribution<double> n(0.0, 0.0017), course_noise(0.0, 0.01);
    TimeNs t = 0;
    for (int i = 0; i < 250; ++i, t += kPeriodNs) s.Add({t, 0.002 + n(rng)}, true);
    const double yaw0 = 0.7;  // the true heading, unknown to the sensor
    double psi = 0.0;         // the sensor's heading as a dead reckoning integrates it
    std::optional<double> err_at_first;
    for (int i = 0; i < 50 * 30; ++i, t += kPeriodNs) {
      s.Add({t, 0.0023 + n(rng)}, false);
      const double w = *s.RateAt(t);
      psi += w * 0.02;
      if (stepped) s.TakeHeadingStep(0.02, w * 0.02);
      if (i % 10 == 0) {
        s.AddCourse({t, 8.0, 0.05, std::remainder(yaw0 + course_noise(rng), 2.0 * M_PI)});
        if (!err_at_first) err_at_first = psi;  // the first course's instant: e counts from there
      }
    }
    const double truth = psi - *err_at_first;  // the true heading stays yaw0
    if (stepped) {
      ASSERT_GT(std::abs(truth), 0.005) << "the bias gathered a visible error";
      EXPECT_NEAR(s.HeadingError(), truth, 0.0025);  // 7.9 mrad gathered, 6.6 seen (seed 11)
      EXPECT_LE(std::abs(s.HeadingError()), 3.0 * s.heading_error_bound_rad());
    } else {
      EXPECT_EQ(s.HeadingError(), 0.0) << "no doubt accumulated, so no course may turn the heading";
    }
  }
}

TEST(YawRateSensor, StartsAgainAfter25RefusedCoursesAndGivesTheNewStartItsOwn25) {
  YawRateSensor s({});
  TimeNs t = 0;
  for (int i = 0; i < 100; ++i, t += kPeriodNs) s.Add({t, 0.0}, true);
  auto drive = [&](int courses, double course) {
    for (int i = 0; i < 10 * courses; ++i, t += kPeriodNs) {
      s.Add({t, 0.0}, false);
      if (i % 10 == 0) s.AddCourse({t, 8.0, 0.05, course});
    }
  };
  drive(20, 0.0);
  const uint64_t used = s.courses_used();
  drive(25, 1.0);  // the course parts from the heading for good: 25 refused, then a new start
  EXPECT_EQ(s.courses_refused(), 25u);
  EXPECT_EQ(s.courses_used(), used);
  drive(1, 1.0);  // places the new start
  EXPECT_EQ(s.courses_used(), used);
  drive(1, 3.0);  // an outlier right after the new start: refused, and not a second start
  drive(9, 1.0);
  EXPECT_EQ(s.courses_refused(), 26u);
  EXPECT_EQ(s.courses_used(), used + 9) << "the courses after the outlier are used, none spent on a new start";
}

TEST(YawRateSensor, RefusesACourseThatDisagreesWithItsHeadingAndIgnoresSlowOrTurningOnes) {
  YawRateSensor s({});
  TimeNs t = 0;
  for (int i = 0; i < 100; ++i, t += kPeriodNs) s.Add({t, 0.0}, true);
  for (int i = 0; i < 500; ++i, t += kPeriodNs) {
    s.Add({t, 0.0}, false);
    if (i % 10 == 0) s.AddCourse({t, 8.0, 0.05, i == 250 ? 1.0 : 0.0});  // one course 1 rad off
  }
  EXPECT_EQ(s.courses_refused(), 1u);
  EXPECT_NEAR(s.bias_radps(), 0.0, 1e-6);
  const uint64_t used = s.courses_used();
  s.AddCourse({t, 0.5, 0.05, 0.0});  // too slow: the course says little
  s.Add({t += kPeriodNs, 0.3}, false);
  s.AddCourse({t, 8.0, 0.05, 0.0});  // in a turn
  s.AddCourse({t, 8.0, 0.05, NAN});  // no course
  EXPECT_EQ(s.courses_used(), used);
}

}  // namespace
}  // namespace rimodo::estimator
