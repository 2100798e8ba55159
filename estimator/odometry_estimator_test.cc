#include "estimator/odometry_estimator.h"

#include <gtest/gtest.h>

#include <functional>
#include <optional>
#include <random>

namespace rimodo::estimator {
namespace {

constexpr TimeNs kPeriodNs = 10'000'000;  // 100 Hz per wheel

// Seeded synthetic drive: 3 s still, then straight, 2 m/s^2 up to 1.5 m/s, to 13 s (a car cannot step
// its speed: the integrity checks take a step for a fault). Ground truth is known exactly.
class StraightDrive : public ::testing::Test {
 protected:
  static constexpr double kRadius = 0.165;
  static constexpr double kBiasL = 0.012, kBiasR = -0.007;
  double TrueSpeed(double t) const { return t < 3.0 ? 0.0 : std::min(1.5, 2.0 * (t - 3.0)); }
  static constexpr double kDistance13s = 0.5625 + 1.5 * 9.25;  // the ramp, then 9.25 s at 1.5 m/s

  void Run(OdometryEstimator& est, double until_s, bool drop_right_after_8s = false) {
    std::mt19937 rng(42);
    std::normal_distribution<double> noise(0.0, 0.005);
    for (TimeNs t = 0; t <= static_cast<TimeNs>(until_s * 1e9); t += kPeriodNs) {
      const double v = TrueSpeed(ToSeconds(t));
      const double omega = v / kRadius;
      WheelGyroSample l{t, Wheel::kLeft, Eigen::Vector3d(noise(rng), noise(rng), omega + kBiasL + noise(rng)), false};
      WheelGyroSample r{t + kPeriodNs / 2, Wheel::kRight,
                        Eigen::Vector3d(noise(rng), noise(rng), -omega + kBiasR + noise(rng)), false};
      est.Add(l);
      if (!(drop_right_after_8s && ToSeconds(t) > 8.0)) est.Add(r);
    }
  }
};

TEST_F(StraightDrive, EstimatesBiasAndTravelsTheTrueDistance) {
  OdometryEstimator::Options o;
  OdometryEstimator est(o);
  est.Add(HeadingMeasurement{0, M_PI / 2, 0.02});  // heading north
  Run(est, 13.0);
  EXPECT_NEAR(est.Calibration(Wheel::kLeft).gyro_bias_z_radps, kBiasL, 0.002);
  EXPECT_NEAR(est.Calibration(Wheel::kRight).gyro_bias_z_radps, kBiasR, 0.002);
  const TimeNs now = static_cast<TimeNs>(13.0 * 1e9);
  const PoseEstimate pose = est.Pose(now);
  ASSERT_TRUE(pose.valid);
  EXPECT_NEAR(pose.pose.y(), kDistance13s, 0.15);  // bias error 0.002 rad/s would give 0.0033 m/s
  EXPECT_NEAR(pose.pose.x(), 0.0, 0.3);
  const SpeedEstimate speed = est.Speed(now);
  ASSERT_TRUE(speed.valid);
  EXPECT_EQ(speed.source, SpeedSource::kWheelImu);
  EXPECT_NEAR(speed.speed_mps, 1.5, 4 * speed.speed_std_mps);
  EXPECT_EQ(est.State(now), EstimatorState::kRunning);
}

TEST_F(StraightDrive, StartsTheOdomFrameAtZeroAndCarriesNoneOfTheStartHeadingsUncertainty) {
  OdometryEstimator::Options o;
  o.heading = HeadingSource::kWheels;
  OdometryEstimator est(o);
  est.Add(HeadingMeasurement{0, M_PI / 2, 0.05});  // heading north, 3 deg uncertain
  Run(est, 13.0);
  const TimeNs now = static_cast<TimeNs>(13.0 * 1e9);
  const PoseEstimate dr = est.Pose(now), odom = est.Odom(now);
  ASSERT_TRUE(odom.valid);
  // The same path, turned from north into the start's x axis.
  EXPECT_NEAR(odom.pose.x(), dr.pose.y(), 1e-9);
  EXPECT_NEAR(odom.pose.y(), -dr.pose.x(), 1e-9);
  EXPECT_NEAR(odom.pose.z(), dr.pose.z() - M_PI / 2, 1e-9);
  EXPECT_NEAR(odom.distance_m, kDistance13s, 0.15);
  // Its covariance grows with the distance only: across the path, the start heading's 0.05 rad
  // over 14 m (0.7 m) is in the dead reckoning's and not in the odom's.
  EXPECT_GT(odom.covariance(1, 1), 0.0);
  EXPECT_LT(std::sqrt(odom.covariance(1, 1)), 0.5 * std::sqrt(dr.covariance(0, 0)));
  EXPECT_NEAR(std::sqrt(odom.covariance(2, 2)), std::sqrt(dr.covariance(2, 2) - 0.05 * 0.05), 1e-9);
  EXPECT_FALSE(est.MapFromOdom(now));  // no localisation fix, no map
}

TEST_F(StraightDrive, IsCalibratingUntilBothWheelsHaveABias) {
  OdometryEstimator est({});
  Run(est, 1.0);
  EXPECT_EQ(est.State(static_cast<TimeNs>(1.0e9)), EstimatorState::kCalibrating);
  EXPECT_FALSE(est.Speed(static_cast<TimeNs>(1.0e9)).valid);
}

TEST_F(StraightDrive, IsDegradedAndKeepsASpeedWhenOneWheelFallsSilent) {
  OdometryEstimator est({});
  Run(est, 10.0, /*drop_right_after_8s=*/true);
  const TimeNs now = static_cast<TimeNs>(10.0e9);
  EXPECT_EQ(est.State(now), EstimatorState::kDegraded);
  const SpeedEstimate speed = est.Speed(now);
  ASSERT_TRUE(speed.valid);
  EXPECT_NEAR(speed.speed_mps, 1.5, 0.05);
  EXPECT_FALSE(est.Wheels(now).valid);
}

TEST(OdometryEstimator, FallsBackToTheSpeedometerWithoutGyros) {
  OdometryEstimator est({});
  est.Add(SpeedometerReading{1'000'000'000, 7.0});
  const SpeedEstimate s = est.Speed(1'050'000'000);
  ASSERT_TRUE(s.valid);
  EXPECT_EQ(s.source, SpeedSource::kSpeedometer);
  // 7 km/h on a truncating speedometer: [7, 8) km/h over the scale's prior.
  const double k = OdometryEstimator::Options{}.fusion.calibration.scale_prior;
  EXPECT_NEAR(s.speed_mps, 7.5 / 3.6 / k, 1e-9);
  EXPECT_FALSE(est.Speed(2'000'000'000).valid);  // stale speedometer, no gyro: nothing to say
}

TEST(OdometryEstimatorOptions, NameTheFieldThatIsWrong) {
  OdometryEstimator::Options o;
  o.track_m = -1.0;
  EXPECT_NE(o.Check().message().find("vehicle.track_m"), std::string::npos);
}

}  // namespace
}  // namespace rimodo::estimator

namespace rimodo::estimator {
namespace {

// A car (r = 0.28 m) that stands 3 s, then drives at 9 m/s; wheels at 200 Hz with accelerometers
// (so the standstill is seen), a truncating speedometer 2 % high at 50 Hz. Hooks to cut inputs.
struct CarDrive {
  static constexpr double kRadius = 0.28;
  std::function<double(double)> speed = [](double t) { return t < 3.0 ? 0.0 : std::min(9.0, 2.0 * (t - 3.0)); };
  std::function<bool(double)> left_on = [](double) { return true; };
  std::function<bool(double)> right_on = [](double) { return true; };
  std::function<bool(double)> speedometer_on = [](double) { return true; };
  std::function<bool(double)> saturated = [](double) { return false; };
  std::function<bool(double)> left_frozen = [](double) { return false; };  // the left gyro repeats its last sample
  std::function<double(double)> left_gyro_scale = [](double) { return 1.0; };  // the left gyro's z reads this much of its spin
  std::function<double(double)> yaw_rate = [](double) { return 0.0; };  // the car's turn: the wheels part by it
  bool gnss_velocity = false;  // a receiver's Doppler speed at 5 Hz, 0.05 m/s noise
  bool gnss_course = false;    // ... and its course (the true yaw, 0.01 rad noise)
  double true_yaw_rad = 0.0;   // the integral of yaw_rate
  OdometryEstimator::Options Options() const {
    OdometryEstimator::Options o;
    o.left.radius_m = o.right.radius_m = kRadius;
    o.track_m = 1.3;
    return o;
  }
  std::optional<Eigen::Vector3d> last_left;
  double wheel_angle = 0.0;
  std::array<double, 2> turn_angle{};  // each wheel's own angle, for the turn's x/y pickup
  void Run(OdometryEstimator& est, double from_s, double until_s) {
    std::mt19937 rng(7);
    std::normal_distribution<double> n(0.0, 1e-3);
    // Stamps on the 5 ms grid (a from_s like 12.205 is 12204999999.99... ns as a double).
    for (TimeNs t = std::llround(from_s * 200.0) * 5'000'000; t <= std::llround(until_s * 200.0) * 5'000'000; t += 5'000'000) {
      const double ts = ToSeconds(t), v = speed(ts), omega = v / kRadius;
      wheel_angle += omega * 0.005;  // the integral of the spin (a frozen gyro does not stop the wheel)
      const double angle = wheel_angle;
      true_yaw_rad += yaw_rate(ts) * 0.005;
      if (gnss_velocity && t % 200'000'000 == 0) {
        GnssVelocity gv{t + 1'000'000, std::abs(v) + 0.05 * n(rng) * 1e3, 0.05};
        if (gnss_course) gv.course_rad = std::remainder(true_yaw_rad + 10.0 * n(rng), 2.0 * M_PI);
        est.Add(gv);
      }
      if (t % 20'000'000 == 0 && speedometer_on(ts)) {
        const double shown = std::abs(v) * 3.6 * 1.02;
        est.Add(SpeedometerReading{t, shown < 1.0 ? 0.0 : std::floor(shown)});
      }
      for (int w = 0; w < 2; ++w) {
        if (!(w == 0 ? left_on(ts) : right_on(ts))) continue;
        const TimeNs tw = t + w * 2'000'000;
        const bool sat = saturated(ts);
        // Gravity turns with the sensor's z angle: the right wheel's gyro reads -omega.
        const double theta = (w == 0 ? 1.0 : -1.0) * angle;
        est.Add(WheelAccelSample{tw, static_cast<Wheel>(w),
                                 Eigen::Vector3d(9.81 * std::sin(theta) + 0.02 * n(rng), 9.81 * std::cos(theta), 0.0)});
        // In a turn each wheel rolls at v -+ yaw track / 2 and its x/y axes see the yaw rate.
        const double yaw = yaw_rate(ts), v_w = v + (w == 0 ? -0.5 : 0.5) * 1.3 * yaw;
        turn_angle[w] += v_w / kRadius * 0.005;
        const double gz_w = sat ? 34.9 : (yaw == 0.0 ? omega : v_w / kRadius);
        Eigen::Vector3d g(yaw * std::cos(turn_angle[w]) + n(rng), -yaw * std::sin(turn_angle[w]) + n(rng),
                          (w == 0 ? left_gyro_scale(ts) : -1.0) * gz_w + 0.01 + n(rng));
        if (w == 0 && left_frozen(ts) && last_left) g = *last_left;
        if (w == 0) last_left = g;
        est.Add(WheelGyroSample{tw, static_cast<Wheel>(w), g, sat});
      }
    }
  }
};

TEST(OdometryEstimatorFusion, PublishesZeroAtTheStartWhileTheBiasIsEstimated) {
  CarDrive d;
  OdometryEstimator est(d.Options());
  d.Run(est, 0.0, 2.5);
  const SpeedEstimate s = est.Speed(2'500'000'000);
  ASSERT_TRUE(s.valid);
  EXPECT_NEAR(s.speed_mps, 0.0, 0.01);  // not the speedometer's 0.14 m/s midpoint
}

TEST(OdometryEstimatorFusion, FusesBothWheelsWithTheSpeedometer) {
  CarDrive d;
  OdometryEstimator est(d.Options());
  d.Run(est, 0.0, 20.0);
  const SpeedEstimate s = est.Speed(20'000'000'000);
  ASSERT_TRUE(s.valid);
  EXPECT_EQ(s.source, SpeedSource::kFused);
  EXPECT_NEAR(s.speed_mps, 9.0, 0.02);
  EXPECT_GT(est.SpeedCalibrationState().speedometer_edges, 10u);
  EXPECT_NEAR(est.SpeedCalibrationState().speedometer_scale, 1.02, 0.005);
}

TEST(OdometryEstimatorFusion, TakesTheRollingRadiusFromTheGnssDopplerSpeed) {
  // Configured 3 % too large: the wheels (and the speedometer's scale relative to them) say 9.27
  // m/s until the receiver's speed tells the radius.
  CarDrive d;
  OdometryEstimator::Options o = d.Options();
  o.left.radius_m = o.right.radius_m = 1.03 * CarDrive::kRadius;
  {
    OdometryEstimator est(o);
    d.Run(est, 0.0, 30.0);
    EXPECT_NEAR(est.Speed(30'000'000'000).speed_mps, 9.27, 0.03);
  }
  d.gnss_velocity = true;
  OdometryEstimator est(o);
  d.Run(est, 0.0, 30.0);
  const SpeedEstimate s = est.Speed(30'000'000'000);
  ASSERT_TRUE(s.valid);
  EXPECT_NEAR(s.speed_mps, 9.0, 0.02);
  EXPECT_GT(est.gnss_speed_scale().updates(), 50u);
  EXPECT_NEAR(est.Calibration(Wheel::kLeft).radius_m, CarDrive::kRadius, 0.002);
}

TEST(OdometryEstimatorFusion, FollowsTheSpeedometerWhileTheGyrosSaturate) {
  CarDrive d;
  d.saturated = [](double t) { return t > 15.0 && t < 20.0; };
  OdometryEstimator est(d.Options());
  d.Run(est, 0.0, 18.0);
  const SpeedEstimate s = est.Speed(18'000'000'000);
  ASSERT_TRUE(s.valid);
  EXPECT_EQ(s.source, SpeedSource::kSpeedometer);
  EXPECT_NEAR(s.speed_mps, 9.0, 0.15);  // inside the 1 km/h step, scale calibrated before
  EXPECT_TRUE(est.Calibration(Wheel::kLeft).saturated);
  d.Run(est, 18.005, 25.0);
  EXPECT_EQ(est.Speed(25'000'000'000).source, SpeedSource::kFused);
  EXPECT_NEAR(est.Speed(25'000'000'000).speed_mps, 9.0, 0.02);
}

TEST(OdometryEstimatorFusion, FlagsAGyroThatJumpsIntoSaturationNotAWheelThatAcceleratesIntoIt) {
  {  // 2 m/s^2 to 10 m/s: 33.9 rad/s, the saturation margin, at 9.5 m/s
    CarDrive d;
    d.speed = [](double t) { return t < 3.0 ? 0.0 : std::min(10.0, 2.0 * (t - 3.0)); };
    OdometryEstimator est(d.Options());
    d.Run(est, 0.0, 9.0);
    EXPECT_TRUE(est.Calibration(Wheel::kLeft).saturated);
    EXPECT_EQ(est.integrity().counters().wheel_steps, 0u);
    EXPECT_EQ(est.integrity().fault(), SpeedFault::kNone);
  }
  {  // cruising at 9 m/s (32.1 rad/s), the left gyro reads 10 % more from 12 s: into the margin at once
    CarDrive d;
    d.left_gyro_scale = [](double t) { return t >= 12.0 ? 1.1 : 1.0; };
    OdometryEstimator est(d.Options());
    d.Run(est, 0.0, 12.1);
    EXPECT_TRUE(est.Calibration(Wheel::kLeft).saturated);
    EXPECT_EQ(est.integrity().counters().wheel_steps, 1u);
    EXPECT_FALSE(est.integrity().wheel_ok(Wheel::kLeft));
    EXPECT_EQ(est.integrity().fault(), SpeedFault::kLeftWheel);
    EXPECT_TRUE(est.Speed(12'100'000'000).valid);
  }
}

TEST(OdometryEstimatorFusion, GoesOnWithOneWheelAndSaysSo) {
  CarDrive d;
  d.right_on = [](double t) { return t < 15.0; };
  OdometryEstimator est(d.Options());
  d.Run(est, 0.0, 20.0);
  const SpeedEstimate s = est.Speed(20'000'000'000);
  ASSERT_TRUE(s.valid);
  EXPECT_EQ(s.source, SpeedSource::kOneWheelFused);
  EXPECT_NEAR(s.speed_mps, 9.0, 0.03);
}

TEST(OdometryEstimatorFusion, GoesOnWithTheWheelsWhenTheSpeedometerIsLost) {
  CarDrive d;
  d.speedometer_on = [](double t) { return t < 15.0; };
  OdometryEstimator est(d.Options());
  d.Run(est, 0.0, 20.0);
  const SpeedEstimate s = est.Speed(20'000'000'000);
  ASSERT_TRUE(s.valid);
  EXPECT_EQ(s.source, SpeedSource::kWheelImu);
  EXPECT_NEAR(s.speed_mps, 9.0, 0.02);
}

// The car stands 3 s, then drives a 0.1 rad/s left circle at 9 m/s for 20 s (the wheels part by
// it); the yaw-rate sensor (50 Hz, 0.01 deg/s steps) reads 0.005 rad/s high. Returns the heading's
// integral at 20 s.
double DriveACircleWithABiasedYawRateSensor(CarDrive& d, OdometryEstimator::Options& o, std::optional<OdometryEstimator>& est,
                                            HeadingSource source) {
  const double bias = 0.005, turn = 0.1;
  auto rate = [turn](double t) { return t < 3.0 ? 0.0 : turn * std::min(1.0, (t - 3.0) / 4.5); };  // the turn grows with the speed
  d.yaw_rate = rate;
  o = d.Options();
  o.heading = source;
  o.yaw_rate.quantum_radps = 0.01 * M_PI / 180.0;
  est.emplace(o);
  for (double t = 0.0; t < 20.0; t += 0.02) {
    d.Run(*est, t, t + 0.015);
    const double q = o.yaw_rate.quantum_radps;
    est->Add(YawRateSample{static_cast<TimeNs>(std::llround((t + 0.017) * 1e9)), std::round((rate(t) + bias) / q) * q});
  }
  return turn * (20.0 - 7.5) + 0.5 * turn * 4.5;  // 0.1 rad/s from 7.5 s, ramping in over 3-7.5 s
}

TEST(OdometryEstimatorYawRate, TakesTheHeadingFromTheCarsYawRateSensorWithItsStandstillBiasRemoved) {
  CarDrive d;
  OdometryEstimator::Options o;
  std::optional<OdometryEstimator> opt;
  const double expected = DriveACircleWithABiasedYawRateSensor(d, o, opt, HeadingSource::kYawRate);
  OdometryEstimator& est = *opt;
  EXPECT_NEAR(est.yaw_rate_sensor().bias_radps(), 0.005, 0.0002);
  const PoseEstimate p = est.Pose(20'000'000'000);
  ASSERT_TRUE(p.valid);
  EXPECT_NEAR(p.pose.z(), WrapAngle(expected), 0.01);
  EXPECT_GT(std::sqrt(p.covariance(2, 2)), 0.0);
  EXPECT_GT(est.yaw_rate_check().checks(), 1000u) << "checked against the wheels";
  EXPECT_EQ(est.yaw_rate_check().faults(), 0u);
  // Silent: the heading goes on with the wheel gyros' steps.
  d.Run(est, 20.0, 21.0);
  EXPECT_FALSE(est.yaw_rate_sensor().RateAt(21'000'000'000));
  EXPECT_TRUE(est.Pose(21'000'000'000).valid);
}

TEST(OdometryEstimatorYawRate, FaultsAStuckYawRateSensorAgainstTheWheelsAndHeadsOnTheirGyrosWithTheMissedTurnInTheStd) {
  // The car stands 3 s, drives straight (the radius ratio learns), turns left at 0.1 rad/s from
  // 12 s; from 18 s the sensor repeats 0 (stuck) while the car goes on turning. On the sensor's
  // heading and on the fused one.
  for (HeadingSource source : {HeadingSource::kYawRate, HeadingSource::kFused}) {
    SCOPED_TRACE(static_cast<int>(source));
    CarDrive d;
    const double turn = 0.1;
    auto rate = [&](double t) { return t < 12.0 ? 0.0 : turn * std::min(1.0, (t - 12.0) / 2.0); };
    d.yaw_rate = rate;
    OdometryEstimator::Options o = d.Options();
    o.heading = source;
    OdometryEstimator est(o);
    for (double t = 0.0; t < 26.0; t += 0.02) {
      d.Run(est, t, t + 0.015);
      est.Add(YawRateSample{static_cast<TimeNs>(std::llround((t + 0.017) * 1e9)), t < 18.0 ? rate(t) : 0.0});
      if (t > 17.0 && t < 17.9) {
        EXPECT_EQ(est.yaw_rate_check().faults(), 0u) << t << ": a sound sensor in the turn agrees";
      }
    }
    EXPECT_EQ(est.yaw_rate_check().faults(), 1u);
    EXPECT_TRUE(est.yaw_rate_check().faulted());
    const double expected = turn * (26.0 - 14.0) + 0.5 * turn * 2.0;
    for (const PoseEstimate& p : {est.Pose(26'000'000'000), est.Odom(26'000'000'000)}) {
      ASSERT_TRUE(p.valid);
      const double err = std::abs(WrapAngle(p.pose.z() - WrapAngle(expected)));
      // It missed about 0.05 rad (persist_s of the turn) before it was caught; then the wheel gyros' steps.
      EXPECT_GT(err, 0.02);
      EXPECT_LT(err, 0.15);
      EXPECT_LT(err, 3.0 * std::sqrt(p.covariance(2, 2))) << "the std covers what it missed";
    }
  }
}

TEST(OdometryEstimatorYawRate, KeepsOdomValidOnTheYawRateSensorWhileBothGyrosSaturateButNotOnTheWheelGyros) {
  // Straight at 9 m/s, then at 1 m/s^2 to 11 m/s: both gyros saturate at 9.5 m/s (the e2o above
  // ~35 km/h). The distance is the speedometer-calibrated speed's and the heading the sensor's, so
  // odom stays VALID; on the wheel gyros' heading, from saturated wheels, it does not.
  for (HeadingSource source : {HeadingSource::kYawRate, HeadingSource::kWheelGyro}) {
    CarDrive d;
    d.speed = [](double t) {
      if (t < 3.0) return 0.0;
      if (t < 12.0) return std::min(9.0, 2.0 * (t - 3.0));
      return std::min(11.0, 9.0 + (t - 12.0));
    };
    OdometryEstimator::Options o = d.Options();
    o.heading = source;
    OdometryEstimator est(o);
    for (double t = 0.0; t < 18.0; t += 0.02) {
      d.Run(est, t, t + 0.015);
      est.Add(YawRateSample{static_cast<TimeNs>(std::llround((t + 0.017) * 1e9)), 0.0});
    }
    const TimeNs now = 18'000'000'000;
    ASSERT_TRUE(est.Calibration(Wheel::kLeft).saturated);
    ASSERT_TRUE(est.Speed(now).valid);
    const PoseEstimate odom = est.Odom(now);
    if (source == HeadingSource::kYawRate) {
      ASSERT_TRUE(odom.valid);
      EXPECT_LT(std::abs(odom.pose.y()), 3.0 * std::sqrt(odom.covariance(1, 1)));
      EXPECT_FALSE(est.Pose(now, HeadingSource::kWheelGyro).valid);
    } else {
      EXPECT_FALSE(odom.valid);
    }
  }
}

TEST(OdometryEstimatorFusedHeading, FollowsTheYawRateSensorInTurnsAndCarriesOnWithTheOthersWhenItFallsSilent) {
  // The circle above, on the fused heading.
  CarDrive d;
  OdometryEstimator::Options o;
  std::optional<OdometryEstimator> opt;
  const double expected = DriveACircleWithABiasedYawRateSensor(d, o, opt, HeadingSource::kFused);
  OdometryEstimator& est = *opt;
  const double turn = 0.1;
  // In the turn the sensor, checked at start-up and calibrated, weighs most; the others are in.
  const auto& w = est.fused_heading_weights();
  EXPECT_GT(w[0], 0.5);
  EXPECT_NEAR(w[0] + w[1] + w[2], 1.0, 1e-9);
  for (const PoseEstimate& p : {est.Pose(20'000'000'000), est.Odom(20'000'000'000)}) {
    ASSERT_TRUE(p.valid);
    const double err = std::abs(WrapAngle(p.pose.z() - WrapAngle(expected)));
    EXPECT_LT(err, 0.01);
    EXPECT_LT(err, 3.0 * std::sqrt(p.covariance(2, 2)));
  }
  // Silent: the fused heading goes on with the wheel gyros' and the wheels' steps, still turning.
  d.Run(est, 20.0, 21.0);
  EXPECT_EQ(est.fused_heading_weights()[0], 0.0);
  EXPECT_GT(est.fused_heading_weights()[1] + est.fused_heading_weights()[2], 0.999);
  const PoseEstimate p = est.Odom(21'000'000'000);
  ASSERT_TRUE(p.valid);
  const double err = std::abs(WrapAngle(p.pose.z() - WrapAngle(expected + turn * 1.0)));
  EXPECT_LT(err, 0.02);
  EXPECT_LT(err, 3.0 * std::sqrt(p.covariance(2, 2)));
}

TEST(OdometryEstimatorYawRate, FaultsASlowlyDriftingYawRateSensorByTheHeadingsAndKeepsTheOdomHeadingWithinItsStd) {
  // Straight at 9 m/s; from 12 s the sensor's offset drifts by 0.002 rad/s each second, under the
  // rate check's 0.05 rad/s margin for 25 s.
  CarDrive d;
  OdometryEstimator::Options o = d.Options();
  o.heading = HeadingSource::kYawRate;
  OdometryEstimator est(o);
  double faulted_at = -1.0;
  for (double t = 0.0; t < 30.0; t += 0.02) {
    d.Run(est, t, t + 0.015);
    est.Add(YawRateSample{static_cast<TimeNs>(std::llround((t + 0.017) * 1e9)), std::max(0.0, t - 12.0) * 0.002});
    if (faulted_at < 0.0 && est.yaw_rate_check().faulted()) faulted_at = t;
  }
  EXPECT_EQ(est.yaw_rate_check().faults(), 1u);
  EXPECT_EQ(est.yaw_rate_check().heading_faults(), 1u);
  EXPECT_GT(faulted_at, 12.0);
  EXPECT_LT(faulted_at, 19.0) << "found by the headings, long before the rate's margin";
  for (const PoseEstimate& p : {est.Pose(30'000'000'000), est.Odom(30'000'000'000)}) {
    ASSERT_TRUE(p.valid);
    const double err = std::abs(WrapAngle(p.pose.z()));
    EXPECT_LT(err, 0.1);
    EXPECT_LT(err, 3.0 * std::sqrt(p.covariance(2, 2))) << "the std covers what the drift turned";
  }
}

TEST(OdometryEstimatorWheelGyroHeading, OdomHeadingStdGathersTheXyAxesScaleAndOffsetDoubtOverTheDrive) {
  // A quarter turn in 10 s from 10 s at 9 m/s, then straight to 40 s, on the wheel gyros' x/y heading:
  // their scale doubt (1 %) on pi/2 and their offset doubt (2e-4 rad/s) over the drive do not
  // average (the integrity bench's clean husky loop had 5628 of 9021 odom frames beyond 3 sigma
  // with white steps alone).
  CarDrive d;
  auto rate = [](double t) { return t >= 10.0 && t < 20.0 ? M_PI / 20.0 : 0.0; };
  d.yaw_rate = rate;
  OdometryEstimator::Options o = d.Options();
  OdometryEstimator est(o);
  d.Run(est, 0.0, 40.0);
  const PoseEstimate p = est.Odom(40'000'000'000);
  ASSERT_TRUE(p.valid);
  const double moving_s = 40.0 - 3.0;  // it stood the first 3 s
  const double floor = o.xy_heading_scale_std * 0.5 * M_PI + o.xy_heading_bias_std_radps * 0.9 * moving_s;
  EXPECT_GT(std::sqrt(p.covariance(2, 2)), floor);
  EXPECT_LT(std::sqrt(p.covariance(2, 2)), 2.0 * floor + 0.01);
  EXPECT_LT(std::abs(WrapAngle(p.pose.z() - M_PI / 2.0)), 3.0 * std::sqrt(p.covariance(2, 2)));
}

TEST(OdometryEstimatorOdom, AlongTrackStdGathersTheRadiusScaleDoubtOverTheDistanceAndMoreWhileTheSpeedIsTheFusions) {
  // Straight at 9 m/s to 40 s (about 320 m): the rolling radius's scale doubt (0.2 %) is the same
  // in every step, so odom's along-track std is at least 0.2 % of the distance (it was 5 mm after
  // 50 m on the husky loop while a zeroed gyro had left it 6-20 cm off). With the gyros saturated
  // from 10 to 20 s, the distance is the fused speed's, whose error lasts: more doubt.
  auto along_std = [](bool saturate) {
    CarDrive d;
    if (saturate) d.saturated = [](double t) { return t >= 10.0 && t < 20.0; };
    OdometryEstimator::Options o = d.Options();
    OdometryEstimator est(o);
    d.Run(est, 0.0, 40.0);
    const PoseEstimate p = est.Odom(40'000'000'000);
    EXPECT_TRUE(p.valid);
    return std::pair{std::sqrt(p.covariance(0, 0)), p.distance_m};
  };
  const auto [clean_std, distance] = along_std(false);
  const auto [saturated_std, distance_saturated] = along_std(true);
  EXPECT_GT(distance, 300.0);
  EXPECT_GT(clean_std, 0.002 * distance);
  EXPECT_LT(clean_std, 0.004 * distance + 0.05) << "but not much more: the doubt is the radius's";
  EXPECT_GT(saturated_std, clean_std) << "the fused speed's error adds while it is the distance";
  (void)distance_saturated;
}

TEST(OdometryEstimatorOdom, TakesAGapInTheWheelsAsUnknownMotionSoNoFrameAfterItClaimsToKnowWhereTheCarWent) {
  // Both wheels silent from 15 to 25 s at 9 m/s: 90 m the odom cannot integrate. Before, it went on
  // from where the wheels stopped at its old std (the e2o with all inputs silenced: 341 m off, VALID).
  CarDrive d;
  d.left_on = d.right_on = [](double t) { return t < 15.0 || t >= 25.0; };
  OdometryEstimator est(d.Options());
  d.Run(est, 0.0, 30.0);
  EXPECT_GT(est.integration_gaps(), 0u);
  const PoseEstimate p = est.Odom(30'000'000'000);
  EXPECT_GT(std::sqrt(p.covariance(0, 0)), 90.0) << "the missed 90 m are within its std";
  EXPECT_GT(std::sqrt(p.covariance(2, 2)), 5.0) << "and any turn";
}

TEST(OdometryEstimatorYawRate, OdomTakesBackTheHeadingErrorTheCoursesSeeAndItsStdCoversWhatIsLeft) {
  // The car stands 3 s, drives at 9 m/s, turns left a quarter circle in 10 s from 15 s, then goes
  // straight to 60 s. The sensor reads 0.5 % more than the turn and its offset moved by 0.3 mrad/s
  // since the standstill: 7.9 mrad from the turn and 16 mrad from the offset by the end.
  auto run = [](bool courses) {
    CarDrive d;
    auto rate = [](double t) { return t >= 15.0 && t < 25.0 ? 0.25 * M_PI / 10.0 * 2.0 : 0.0; };
    d.yaw_rate = rate;
    d.gnss_velocity = true;
    d.gnss_course = courses;
    OdometryEstimator::Options o = d.Options();
    o.heading = HeadingSource::kYawRate;
    OdometryEstimator est(o);
    for (double t = 0.0; t < 60.0; t += 0.02) {
      d.Run(est, t, t + 0.015);
      const double offset = t < 3.0 ? 0.004 : 0.0043;
      est.Add(YawRateSample{static_cast<TimeNs>(std::llround((t + 0.017) * 1e9)), 1.005 * rate(t) + offset});
    }
    const PoseEstimate p = est.Odom(60'000'000'000);
    EXPECT_TRUE(p.valid);
    const double err = std::abs(WrapAngle(p.pose.z() - WrapAngle(d.true_yaw_rad)));
    EXPECT_LT(err, 3.0 * std::sqrt(p.covariance(2, 2))) << (courses ? "with" : "without") << " courses: the std covers it";
    return err;
  };
  const double without = run(false), with = run(true);
  EXPECT_GT(without, 0.02);   // 24.6 mrad, std 29.6 (a std of 3 mrad before the doubt accumulated)
  EXPECT_LT(with, 0.2 * without);  // 0.9 mrad
}

TEST(OdometryEstimatorFusion, FallsBackToTheSpeedometerWhenBothWheelsAreLost) {
  CarDrive d;
  d.left_on = d.right_on = [](double t) { return t < 15.0; };
  OdometryEstimator est(d.Options());
  d.Run(est, 0.0, 20.0);
  const SpeedEstimate s = est.Speed(20'000'000'000);
  ASSERT_TRUE(s.valid);
  EXPECT_EQ(s.source, SpeedSource::kSpeedometer);
  EXPECT_NEAR(s.speed_mps, 9.0, 0.15);
  EXPECT_GT(s.speed_std_mps, 0.03);  // and says it is worse
}

TEST(OdometryEstimatorFusion, ExcludesAGyroThatFreezesWhileMovingEvenAtTheRightValueAndGoesOnWithOneWheel) {
  // Frozen at 9 m/s cruise: its value is right until the car slows, which is too late to notice.
  CarDrive d;
  d.left_frozen = [](double t) { return t >= 12.0 && t < 16.0; };
  OdometryEstimator est(d.Options());
  d.Run(est, 0.0, 11.995);
  EXPECT_TRUE(est.integrity().wheel_ok(Wheel::kLeft));
  d.Run(est, 12.0, 12.2);  // 20 repeats at 200 Hz: 0.1 s
  EXPECT_FALSE(est.integrity().wheel_ok(Wheel::kLeft));
  EXPECT_EQ(est.integrity().counters().frozen, 1u);
  const SpeedEstimate s = est.Speed(12'200'000'000);
  ASSERT_TRUE(s.valid);
  EXPECT_EQ(s.source, SpeedSource::kOneWheelFused);
  EXPECT_NEAR(s.speed_mps, 9.0, 0.03);
  EXPECT_FALSE(est.Odom(12'200'000'000).valid);  // the frozen wheel moved it before it was found
  d.Run(est, 12.205, 20.0);  // moving again at 16 s, back after agreeing for recover_s
  EXPECT_TRUE(est.integrity().wheel_ok(Wheel::kLeft));
  EXPECT_TRUE(est.Odom(20'000'000'000).valid);
  EXPECT_EQ(est.Speed(20'000'000'000).source, SpeedSource::kFused);
}

TEST(OdometryEstimatorFusion, ExcludesALoneWheelWhoseGyroScaleDriftsWithinTheSpeedometersToleranceByItsAccelerometer) {
  // The right wheel silent from 8 s; the left gyro's scale drifts from 1 to 1.08 over 12-14.7 s at
  // 6 m/s (21 rad/s): too slow for the step check. The speedometer's interval disagrees with it,
  // but two sources that disagree are a tie; only the left rim's gravity can tell which is wrong.
  auto run = [](double gravity_persist_s, double& max_err_valid_mps, uint64_t& gravity_exclusions, SpeedSource& source,
                double& valid_share) {
    CarDrive d;
    d.speed = [](double t) { return t < 3.0 ? 0.0 : std::min(6.0, 2.0 * (t - 3.0)); };
    d.right_on = [](double t) { return t < 8.0; };
    d.left_gyro_scale = [](double t) { return 1.0 + 0.03 * std::clamp(t - 12.0, 0.0, 8.0 / 3.0); };
    OdometryEstimator::Options o = d.Options();
    o.integrity.gravity_persist_s = gravity_persist_s;
    OdometryEstimator est(o);
    d.Run(est, 0.0, 11.995);
    EXPECT_TRUE(est.integrity().wheel_ok(Wheel::kLeft));
    max_err_valid_mps = 0.0;
    int valid = 0, frames = 0;
    for (double t = 12.0; t < 20.0; t += 0.1) {
      d.Run(est, t, t + 0.095);
      const SpeedEstimate s = est.Speed(static_cast<TimeNs>(std::llround((t + 0.095) * 1e9)));
      if (s.valid) max_err_valid_mps = std::max(max_err_valid_mps, std::abs(s.speed_mps - 6.0) - 3.0 * s.speed_std_mps);
      ++frames;
      valid += s.valid ? 1 : 0;
    }
    gravity_exclusions = est.integrity().counters().gravity;
    source = est.Speed(20'000'000'000).source;
    valid_share = static_cast<double>(valid) / frames;
  };
  double err = 0.0, err_without = 0.0;
  uint64_t n = 0, n_without = 0;
  SpeedSource source{}, source_without{};
  double share = 0.0, share_without = 0.0;
  run(0.3, err, n, source, share);
  run(1e3 / 100.0, err_without, n_without, source_without, share_without);  // the longest persistence allowed: never in 8 s
  std::printf("scale drift 1 -> 1.08: worst |error| - 3 std while VALID %.3f m/s with the check (%llu exclusions), "
              "%.3f m/s without; VALID %.0f %% of 12-20 s\n", err, static_cast<unsigned long long>(n), err_without, 100.0 * share);
  EXPECT_EQ(n, 1u);
  EXPECT_EQ(source, SpeedSource::kSpeedometer);
  EXPECT_LE(err, 0.0);  // within 3 std wherever VALID
  EXPECT_GE(share, 0.95);  // the speedometer carries on at once: the excluded wheel did not vote
  EXPECT_EQ(n_without, 0u);
  EXPECT_GT(err_without, 0.0);  // without it, the drifted gyro is believed beyond its std
}

TEST(OdometryEstimatorFusion, DoesNotCallAQuietGyroFrozenWhileTheCarStands) {
  CarDrive d;
  d.speed = [](double t) { return t < 12.0 ? 0.0 : 2.0; };
  d.left_frozen = [](double t) { return t >= 6.0 && t < 10.0; };
  OdometryEstimator est(d.Options());
  d.Run(est, 0.0, 11.0);
  EXPECT_TRUE(est.integrity().wheel_ok(Wheel::kLeft));
  EXPECT_EQ(est.integrity().counters().frozen, 0u);
}

TEST(OdometryEstimatorFusion, LearnsNoSpeedometerEdgeWhileASourceIsOutAndForCalibrationQuietSAfter) {
  // Accelerating slowly: an edge of the speedometer every 0.55 s.
  CarDrive d;
  d.speed = [](double t) { return t < 3.0 ? 0.0 : std::min(20.0, 0.5 * (t - 3.0)); };
  d.left_frozen = [](double t) { return t >= 10.0 && t < 12.0; };
  OdometryEstimator::Options o = d.Options();
  o.integrity.calibration_quiet_s = 5.0;
  OdometryEstimator est(o);
  d.Run(est, 0.0, 10.0);
  const uint64_t before = est.SpeedCalibrationState().speedometer_edges;
  EXPECT_GT(before, 5u);
  // Out at 10.1 s, back at 14 s (moving at 12 s, then recover_s), quiet until 19 s.
  d.Run(est, 10.005, 18.5);
  EXPECT_FALSE(est.integrity().calibration_ok(18'500'000'000));
  EXPECT_EQ(est.SpeedCalibrationState().speedometer_edges, before);
  d.Run(est, 18.505, 22.0);
  EXPECT_TRUE(est.integrity().calibration_ok(22'000'000'000));
  EXPECT_GT(est.SpeedCalibrationState().speedometer_edges, before);
}

TEST(OdometryEstimatorFusion, IsNotValidWhenItsStdIsWiderThanMaxValidStd) {
  CarDrive d;
  OdometryEstimator::Options o = d.Options();
  OdometryEstimator est(o);
  d.Run(est, 0.0, 14.0);
  const SpeedEstimate s = est.Speed(14'000'000'000);
  EXPECT_TRUE(s.valid);
  o.integrity.max_valid_std_mps = 0.8 * s.speed_std_mps;
  OdometryEstimator strict(o);
  d.Run(strict, 0.0, 14.0);
  const SpeedEstimate t = strict.Speed(14'000'000'000);
  EXPECT_DOUBLE_EQ(t.speed_std_mps, s.speed_std_mps);
  EXPECT_FALSE(t.valid);
}

}  // namespace
}  // namespace rimodo::estimator
