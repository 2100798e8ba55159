// Every estimator Options struct refuses an invalid field with a message that starts with the
// config key that sets it (as deploy/rimodo.toml spells it), or says the field is set in code
// only; OdometryEstimator::Options::Check reaches every sub-options struct.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <string>

#include "estimator/dead_reckoning.h"
#include "estimator/gnss_speed_scale.h"
#include "estimator/localizer.h"
#include "estimator/odometry_estimator.h"
#include "estimator/odometry_preintegrator.h"
#include "estimator/pose_graph.h"
#include "estimator/pseudo_measurement_bias_filter.h"
#include "estimator/rate_kalman_filter.h"
#include "estimator/rls_rate_filter.h"
#include "estimator/speed_fusion.h"
#include "estimator/speedometer_model.h"
#include "estimator/spin_axis_leak.h"
#include "estimator/static_bias_estimator.h"
#include "estimator/wheel_ratio_estimator.h"
#include "estimator/zero_velocity_detector.h"

namespace rimodo::estimator {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// The message's subject is the key: "KEY: ...".
::testing::AssertionResult Names(const Status& s, const std::string& key) {
  if (s.ok()) return ::testing::AssertionFailure() << "accepted; expected an error naming " << key;
  if (s.message().rfind(key + ":", 0) == 0) return ::testing::AssertionSuccess();
  return ::testing::AssertionFailure() << "'" << s.message() << "' does not start with " << key << ":";
}

TEST(EstimatorOptions, TheDefaultsPassEveryCheck) {
  EXPECT_TRUE(OdometryEstimator::Options{}.Check().ok());
  EXPECT_TRUE(Localizer::Options{}.Check().ok());
  EXPECT_TRUE(SpinAxisLeak::Options{}.Check().ok());
  EXPECT_TRUE(DeadReckoning::Options{}.Check().ok());
  EXPECT_TRUE(PseudoMeasurementBiasFilter::Options{}.Check().ok());
}

TEST(StaticBiasEstimatorOptions, NameTheKey) {
  StaticBiasEstimator::Options o;
  o.window_s = kNaN;
  EXPECT_TRUE(Names(o.Check(), "bias.window_s"));
}

TEST(PseudoMeasurementBiasFilterOptions, NameTheKeyTheyComeFrom) {
  PseudoMeasurementBiasFilter::Options o;
  o.initial_bias_std_radps = 0.0;
  EXPECT_TRUE(Names(o.Check(), "sensor.gyro_zero_rate_level_radps"));
}

TEST(RlsRateFilterOptions, NameTheKey) {
  RlsRateFilter::Options o;
  o.forgetting_factor = 1.0;
  EXPECT_TRUE(Names(o.Check(), "filter.rls_forgetting_factor"));
}

TEST(ZeroVelocityDetectorOptions, NameTheKey) {
  ZeroVelocityDetector::Options o;
  o.max_gyro_std_radps = std::numeric_limits<double>::infinity();
  EXPECT_TRUE(Names(o.Check(), "zero_velocity.max_gyro_std_radps"));
}

TEST(RateKalmanFilterOptions, AGapShorterThanTheSamplePeriodNamesMaxSampleGap) {
  RateKalmanFilter::Options o;
  o.max_period_s = 0.5 * o.nominal_period_s;
  EXPECT_TRUE(Names(o.Check(), "estimator.max_sample_gap_s"));
}

TEST(SpeedometerCalibrationOptions, NameTheKey) {
  SpeedometerCalibration::Options o;
  o.delay_prior_s = 1.5;
  EXPECT_TRUE(Names(o.Check(), "speedometer.delay_prior_s"));
}

TEST(SpeedFusionOptions, NameTheKeyAndReachTheCalibration) {
  SpeedFusion::Options o;
  o.disagree_margin_kph = 0.0;
  EXPECT_TRUE(Names(o.Check(), "fusion.disagree_margin_kph"));
  o = {};
  o.calibration.scale_prior_std = -1.0;
  EXPECT_TRUE(Names(o.Check(), "speedometer.scale_prior_std"));
}

TEST(WheelRatioEstimatorOptions, NameTheKey) {
  WheelRatioEstimator::Options o;
  o.disagree_sigma = 0.0;
  EXPECT_TRUE(Names(o.Check(), "wheels.disagree_sigma"));
}

TEST(GnssSpeedScaleOptions, NameTheKey) {
  GnssSpeedScale::Options o;
  o.latency_s = -0.1;
  EXPECT_TRUE(Names(o.Check(), "gnss_speed.latency_s"));
}

TEST(OdometryPreintegratorOptions, SayTheFieldIsNotAConfigKey) {
  OdometryPreintegrator::Options o;
  o.min_std_m = 0.0;
  EXPECT_TRUE(Names(o.Check(), "OdometryPreintegrator::Options::min_std_m (not a config key)"));
}

TEST(PoseGraphOptions, NameTheKeyAsTheFileSpellsIt) {
  PoseGraph::Options o;
  o.compass_bias_prior_std_rad = 0.0;  // written in degrees in the file
  EXPECT_TRUE(Names(o.Check(), "localization.compass_bias_prior_std_deg"));
  o = {};
  o.max_iterations = 0;
  EXPECT_TRUE(Names(o.Check(), "localization.max_iterations"));
}

TEST(LocalizerOptions, NameTheDeclinationAsTheFileSpellsIt) {
  Localizer::Options o;
  o.compass_declination_rad = kNaN;
  EXPECT_TRUE(Names(o.Check(), "heading.compass_declination_deg"));
  o = {};
  o.compass_std_floor_rad = 0.0;
  EXPECT_TRUE(Names(o.Check(), "localization.compass_std_floor_deg"));
  o = {};
  o.min_node_spacing_s = o.max_node_gap_s;
  EXPECT_TRUE(Names(o.Check(), "localization.min_node_spacing_s"));
  o = {};
  o.graph.gnss_bias_time_s = 0.0;
  EXPECT_TRUE(Names(o.Check(), "localization.gnss_bias_time_s"));
}

TEST(DeadReckoningOptions, NameTheKeys) {
  DeadReckoning::Options o;
  o.track_m = 0.0;
  EXPECT_TRUE(Names(o.Check(), "vehicle.track_m"));
}

TEST(SpinAxisLeakOptions, SayTheFieldIsNotAConfigKey) {
  SpinAxisLeak::Options o;
  o.time_constant_s = -1.0;
  EXPECT_TRUE(Names(o.Check(), "SpinAxisLeak::Options::time_constant_s (not a config key)"));
}

// The owner's Check reaches every sub-options struct, so checking it once at start-up suffices.
TEST(OdometryEstimatorOptions, CheckReachesEverySubOptionsStruct) {
  auto with = [](auto&& set) {
    OdometryEstimator::Options o;
    set(o);
    return o.Check();
  };
  using O = OdometryEstimator::Options;
  EXPECT_TRUE(Names(with([](O& o) { o.bias.max_still_std_radps = 0.0; }), "bias.max_still_std_radps"));
  EXPECT_TRUE(Names(with([](O& o) { o.left.axle_sign = 0; }), "wheels.left.axle_sign"));
  EXPECT_TRUE(Names(with([](O& o) { o.right.radius_m = 3.0; }), "wheels.right.radius_m"));
  EXPECT_TRUE(Names(with([](O& o) { o.rls.forgetting_factor = 0.0; }), "filter.rls_forgetting_factor"));
  EXPECT_TRUE(Names(with([](O& o) { o.zero_velocity.window_s = 0.0; }), "zero_velocity.window_s"));
  EXPECT_TRUE(Names(with([](O& o) { o.localization.gate_chi2 = 0.0; }), "localization.gate_chi2"));
  EXPECT_TRUE(Names(with([](O& o) { o.localization.graph.window_s = kNaN; }), "localization.window_s"));
  EXPECT_TRUE(Names(with([](O& o) { o.localization.odometry.paper_ratio = 0.0; }),
                    "OdometryPreintegrator::Options::paper_ratio (not a config key)"));
  EXPECT_TRUE(Names(with([](O& o) { o.fusion.jerk_std_mps3 = 0.0; }), "fusion.jerk_std_mps3"));
  EXPECT_TRUE(Names(with([](O& o) { o.fusion.calibration.reading_period_s = 0.0; }), "speedometer.reading_period_s"));
  EXPECT_TRUE(Names(with([](O& o) { o.wheel_ratio.prior_std = 0.0; }), "wheels.ratio_prior_std"));
  EXPECT_TRUE(Names(with([](O& o) { o.gnss_speed.gate_sigma = 0.0; }), "gnss_speed.gate_sigma"));
  EXPECT_TRUE(Names(with([](O& o) { o.max_sample_gap_s = 0.001; }), "estimator.max_sample_gap_s"));  // below 1/200 Hz
  EXPECT_TRUE(Names(with([](O& o) { o.compass_declination_rad = kNaN; }), "heading.compass_declination_deg"));
  EXPECT_TRUE(Names(with([](O& o) { o.radius_scale_from_gnss_max_std = -1.0; }), "localization.radius_scale_max_std"));
  EXPECT_TRUE(Names(with([](O& o) { o.gyro_full_scale_radps = std::numeric_limits<double>::infinity(); }),
                    "sensor.gyro_full_scale_radps"));
  EXPECT_TRUE(Names(with([](O& o) { o.saturation_margin = 0.5; }), "sensor.saturation_margin"));
}

}  // namespace
}  // namespace rimodo::estimator
