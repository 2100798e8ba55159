// The estimator's front door: typed measurements in, speed / wheels / pose / state out.
//
// Pipeline:
//   1. each wheel's gyro bias from a still window at start: the mean (default) or the paper's
//      pseudo-measurement Kalman filter, eqs. (1)-(3);
//   2. each wheel's axle rate filtered by the paper's steady-state Kalman filter on [omega, b],
//      eqs. (4)-(12), with the bias adapting only at zero velocity (default), or by the paper's RLS,
//      eqs. (13)-(14); wheel speed v = r s omega^;
//   3. vehicle speed and yaw rate from the two wheels; dead reckoning by eq. (16) with the heading
//      from the wheel difference, the compass (the paper's choice) or the wheel gyros' x/y axes,
//      all three kept so they can be compared, one published;
//   4. the vehicle speed fuses the wheels with the car's 1 km/h speedometer (speed_fusion.h): the
//      quantised reading as an interval, its step edges, its scale and delay calibrated online, the
//      speedometer alone while the gyros saturate or are lost, the gyros alone below 1 km/h and in
//      reverse; the left/right radius ratio is estimated from the wheel gyros' yaw rate
//      (wheel_ratio_estimator.h) and corrects the wheel speeds.
// Every output is stamped with the time of the newest measurement that made it.
#pragma once

#include <Eigen/Core>
#include <array>
#include <limits>
#include <optional>

#include "common/expected.h"
#include "estimator/dead_reckoning.h"
#include "estimator/gnss_speed_scale.h"
#include "estimator/gravity_phase_check.h"
#include "estimator/local_frame.h"
#include "estimator/heading_fusion.h"
#include "estimator/localizer.h"
#include "estimator/measurements.h"
#include "estimator/pseudo_measurement_bias_filter.h"
#include "estimator/rate_kalman_filter.h"
#include "estimator/rls_rate_filter.h"
#include "estimator/speed_fusion.h"
#include "estimator/speed_integrity.h"
#include "estimator/spin_axis_leak.h"
#include "estimator/static_bias_estimator.h"
#include "estimator/wheel_odometry.h"
#include "estimator/wheel_ratio_estimator.h"
#include "estimator/yaw_rate_check.h"
#include "estimator/yaw_rate_sensor.h"
#include "estimator/zero_velocity_detector.h"

namespace rimodo::estimator {

// What the published speed is made of (RIMODO_SPEED.SOURCE).
enum class SpeedSource {
  kNone = 0,
  kWheelImu = 1,       // both wheels, no speedometer
  kSpeedometer = 2,    // speedometer only (gyros saturated or lost)
  kFused = 3,          // both wheels and the speedometer
  kOneWheelFused = 4,  // one wheel (with a yaw-rate correction) and the speedometer
  kOneWheel = 5,       // one wheel only
};
enum class EstimatorState { kInit = 0, kCalibrating = 1, kRunning = 2, kDegraded = 3, kFault = 4 };
enum class RateFilterKind { kKalman, kRls, kRaw };
// kYawRate: the car's own yaw-rate sensor (yaw_rate_sensor.h), beyond the paper. kFused: the
// yaw-rate sensor, the wheel gyros' x/y and the wheel difference combined (heading_fusion.h).
enum class HeadingSource { kWheels = 0, kCompass = 1, kWheelGyro = 2, kYawRate = 3, kFused = 4 };
inline constexpr int kHeadingSources = 5;
enum class BiasMethod { kMean, kPaper };

struct SpeedEstimate {
  TimeNs t_ns = 0;
  double speed_mps = 0.0;
  double accel_mps2 = 0.0;
  double speed_std_mps = 0.0;
  double accel_std_mps2 = 0.0;
  SpeedSource source = SpeedSource::kNone;
  bool valid = false;
};

struct WheelsEstimate {
  TimeNs t_ns = 0;
  double left_mps = 0.0;
  double right_mps = 0.0;
  double yaw_rate_radps = 0.0;
  bool valid = false;
};

struct PoseEstimate {
  TimeNs t_ns = 0;
  Eigen::Vector3d pose = Eigen::Vector3d::Zero();  // x_m east, y_m north, yaw_rad from east
  Eigen::Matrix3d covariance = Eigen::Matrix3d::Zero();
  double distance_m = 0.0;
  bool valid = false;
};

struct WheelCalibration {
  double gyro_bias_z_radps = 0.0;
  double radius_m = 0.0;  // configured, times the radius scale and the left/right ratio
  bool bias_ready = false;
  bool saturated = false;
};

// The online calibration of the speed fusion and what disagrees.
struct SpeedCalibration {
  double speedometer_scale = 1.0;      // k: speedometer speed / wheel IMU speed
  double speedometer_scale_std = 0.0;
  double speedometer_delay_s = 0.0;
  uint64_t speedometer_edges = 0;
  double wheel_ratio_error = 0.0;      // e: right / left radius - 1, relative to the config
  double wheel_ratio_error_std = 0.0;
  bool wheels_disagree = false;        // a slipping wheel, or a wrong radius on one side
  bool speedometer_disagree = false;   // the wheels and the speedometer beyond their uncertainty
};

class OdometryEstimator {
 public:
  struct Options {
    StaticBiasEstimator::Options bias;
    BiasMethod bias_method = BiasMethod::kMean;
    WheelOptions left{0.165, +1};
    WheelOptions right{0.165, -1};
    double track_m = 0.555;
    // The wheel gyros' x/y heading's errors that do not average over a drive (the x/y axes'
    // offsets and scale): the odom heading's std accumulates them as the yaw-rate sensor's do
    // (yaw_rate_sensor.h: S = integral(sigma_b dt + sigma_k |dpsi|)). Not config keys.
    double xy_heading_bias_std_radps = 2e-4;
    double xy_heading_scale_std = 0.01;
    // The wheel difference's heading errors that do not average, for the fused heading: the
    // radius ratio's (its estimator's std, times v / track) and the effective track's scale
    // (WID's Roomster: 1.46 m nominal, 1.483 m fitted). Not a config key.
    double track_rel_std = 0.02;
    // The fused heading (heading_fusion.h): its weights minimise the drift over a 60 s GNSS outage
    // (issue 17's), checked against the yaw-rate sensor over 5 s. Not config keys.
    HeadingFusion::Options heading_fusion;
    // The speed's error correlation time for the graph's distances (AddGraphStep) and the dead
    // reckoning's distance doubt, and the rolling radius's scale doubt that the dead reckoning
    // (odom) accumulates over a drive (StepDeadReckoningSources). Not config keys.
    double speed_error_time_s = 1.0;
    double distance_scale_std = 0.002;
    // The gyro's datasheet figures (LSM6DS33 at +-2000 dps) and its output rate.
    double gyro_rate_hz = 200.0;
    double gyro_noise_density_radps_sqrt_hz = 1.2217e-4;  // 7 mdps/sqrt(Hz)
    double gyro_bias_walk_radps_sqrt_s = 5e-5;
    double gyro_zero_rate_level_radps = 0.1745;            // +-10 dps
    double wheel_accel_std_radps2 = 3.0;                   // the vehicle's dynamics, for q_w
    RateFilterKind rate_filter = RateFilterKind::kKalman;
    RateKalmanFilter::BiasAdaptation bias_adaptation = RateKalmanFilter::BiasAdaptation::kAtStandstill;
    RlsRateFilter::Options rls;
    ZeroVelocityDetector::Options zero_velocity;
    HeadingSource heading = HeadingSource::kWheelGyro;
    YawRateSensor::Options yaw_rate;  // the car's yaw-rate sensor, when it has one on CAN
    YawRateCheck::Options yaw_rate_check;  // ... checked against the wheels
    double compass_declination_rad = 0.0;
    double radius_rel_std = 0.02;             // relative uncertainty of the nominal rolling radius
    double distance_noise_ratio = 0.01;       // dead-reckoning distance noise per metre
    double wheel_timeout_s = 0.05;            // a wheel older than this is not used
    double speedometer_timeout_s = 0.2;
    double max_sample_gap_s = 0.2;            // longer gaps are not integrated (counted instead)
    double initial_yaw_std_rad = M_PI;        // without a compass at start
    double gyro_full_scale_radps = 2000.0 * M_PI / 180.0;
    double saturation_margin = 0.97;          // |omega| above this fraction of full scale counts as saturated
    // After saturation a wheel's speed is off by up to 0.7 % for about a second (measured on the
    // e2o drives, beyond the published std): it is used again only after this.
    double saturation_settle_s = 1.0;
    // Longitudinal slip: a wheel pulling or braking at a m/s^2 rolls up to this share of the
    // speed per m/s^2 off the car's speed (a tyre's slip stiffness: ~0.3 %/(m/s^2) on a driven
    // wheel). Not modelled by the paper; the published std carries slip_std_per_mps2 |a| |v|.
    double slip_std_per_mps2 = 0.003;
    SpeedFusion::Options fusion;
    // The redundancy checks (speed_integrity.h); its track, scale range and rounding are taken
    // from track_m and fusion.
    SpeedIntegrity::Options integrity;
    // Inputs silent this long (or a clock step): the speed starts again from the next samples and
    // is not VALID for restart_settle_s.
    double restart_gap_s = 1.0;
    double restart_settle_s = 0.3;
    SpeedIntegrity::Options IntegrityOptions() const;
    WheelRatioEstimator::Options wheel_ratio;
    // GNSS + compass localisation (localizer.h): off, Pose() is the dead reckoning.
    bool localization_enabled = true;
    Localizer::Options localization;
    // Once the graph's wheel scale (GNSS positions) or the Doppler speed's (gnss_speed_scale.h) is
    // this certain, the more certain of the two becomes the speed's radius scale.
    double radius_scale_from_gnss_max_std = 0.005;
    bool radius_scale_from_gnss = true;
    bool radius_scale_from_gnss_speed = true;
    GnssSpeedScale::Options gnss_speed;  // its prior_std is radius_rel_std
    // Names the failing field by its config key. Covers every sub-options struct; the owner (the
    // service's config, the Pipeline) calls it once at start-up.
    Status Check() const;
    double gyro_noise_std_radps() const;      // per sample: density * sqrt(rate / 2)
    RateKalmanFilter::Options RateFilterOptions() const;
  };

  explicit OdometryEstimator(const Options& options);

  void Add(const WheelGyroSample& sample);
  void Add(const WheelAccelSample& sample);
  void Add(const SpeedometerReading& reading);
  void Add(const GnssFix& fix);
  void Add(const GnssVelocity& velocity);
  // The drive-by-wire command's acceleration: a witness of the speed's change for the redundancy
  // checks only (speed_integrity.h, C).
  void Add(const AccelerationCommand& command) { integrity_.AddCommand(command); }
  void Add(const HeadingMeasurement& heading);
  // The car's yaw-rate sensor: its bias learnt at standstill; HeadingSource::kYawRate.
  void Add(const YawRateSample& sample);
  const YawRateSensor& yaw_rate_sensor() const { return yaw_rate_; }
  const YawRateCheck& yaw_rate_check() const { return yaw_rate_check_; }
  const WheelRatioEstimator& wheel_ratio() const { return wheel_ratio_; }

  SpeedEstimate Speed(TimeNs now_ns) const;
  WheelsEstimate Wheels(TimeNs now_ns) const;
  PoseEstimate Pose(TimeNs now_ns) const;  // with the configured heading source
  PoseEstimate Pose(TimeNs now_ns, HeadingSource source) const;
  // The odom frame (REP-105, issue 17): the dead reckoning of OdomSource() from (0, 0, 0) at the
  // start, continuous (no fix or compass sample moves it), its covariance growing with distance.
  PoseEstimate Odom(TimeNs now_ns) const;
  HeadingSource OdomSource() const;
  // The map pose of the odom frame's origin, T_map_odom = T_map_base (+) T_odom_base^-1, while the
  // map pose is VALID (none without the localisation or before its frame).
  std::optional<Eigen::Vector3d> MapFromOdom(TimeNs now_ns) const;
  EstimatorState State(TimeNs now_ns) const;
  WheelCalibration Calibration(Wheel wheel) const;
  SpeedCalibration SpeedCalibrationState() const;
  // The GNSS hook: the wheels' true scale relative to the configured radii (and its std).
  void SetRadiusScale(double scale, double scale_std);
  uint64_t integration_gaps() const { return integration_gaps_; }
  const std::optional<GnssFix>& first_fix() const { return first_fix_; }
  // The frame of Pose(): UTM about the first fix (local_frame.h), none before it (or without the
  // localisation: Pose() is then the dead reckoning from the start point).
  const std::optional<LocalFrame>& frame() const { return localizer_.frame(); }
  const Localizer& localizer() const { return localizer_; }
  const GnssSpeedScale& gnss_speed_scale() const { return gnss_speed_; }
  // The redundancy checks: which sources are believed, the fault, the start-up check.
  const SpeedIntegrity& integrity() const { return integrity_; }
  uint64_t restarts() const { return restarts_; }
  // The localizer's solver off this thread (localization.solve_inline false): the queued work, the
  // options of a solver like the inline one, and the solution back (localizer.h).
  LocalizerWork TakeLocalizerWork() { return localizer_.TakeWork(); }
  LocalizerSolver::Options localizer_solver_options() const { return localizer_.solver_options(); }
  void ApplyLocalizerSolution(const LocalizerSolution& solution) { localizer_.ApplySolution(solution); }
  // The yaw rate seen by the wheel gyros' x/y axes (mean of the fresh wheels), if any.
  std::optional<double> wheel_gyro_yaw_rate_radps() const { return gyro_yaw_rate_; }
  // The fused heading's last step: the weight of the yaw-rate sensor, the wheel gyros' x/y and the
  // wheel difference (0 for a source that was not in).
  const std::array<double, HeadingFusion::kMaxSources>& fused_heading_weights() const { return fused_weight_; }

 private:
  struct WheelState {
    std::optional<TimeNs> last_t_ns;
    double speed_mps = 0.0;
    double pending_ds_m = 0.0;
    double pending_dt_s = 0.0;
    bool pending = false;
    bool saturated = false;
    bool still = false;
    double raw_speed_mps = 0.0;        // configured radius, before the left/right correction
    double speed_var_mps2 = 0.0;
    double gyro_yaw_rate_radps = 0.0;  // unsigned magnitude from x/y
    bool excluded = false;             // the integrity checks do not believe it
    Eigen::Vector3d last_rate_radps = Eigen::Vector3d::Constant(std::numeric_limits<double>::quiet_NaN());
    int repeats = 0;                   // samples in a row with last_rate_radps exactly
    std::optional<TimeNs> unsaturated_t_ns;  // when it last came out of saturation
  };
  const WheelOptions& WheelOpts(Wheel w) const { return w == Wheel::kLeft ? options_.left : options_.right; }
  bool Fresh(const WheelState& w, TimeNs now_ns) const;
  Eigen::Vector3d StaticBiasStd(int i) const;
  void StartRunning();
  void StartWheel(int i);
  void UpdateVehicleSpeed(TimeNs t_ns);
  void StepDeadReckoning(TimeNs t_ns);
  void StepDeadReckoningSources(TimeNs t_ns);
  PoseEstimate DeadReckoned(const DeadReckoning& dr, TimeNs now_ns) const;  // Pose(source) and Odom()
  // A gyro-heading step (the wheel gyros' or the yaw-rate sensor's) for the graph, or a skip when
  // the odometry is not believed.
  void AddGraphStep(TimeNs t_ns, double dt_s, double ds_m, double dtheta_rad, const Eigen::Matrix2d& Q, bool believed);
  ZeroVelocityDetector::Speedometer SpeedometerState(TimeNs t_ns) const;
  std::optional<double> CompassYawRate(TimeNs t_ns) const;
  void ApplyGnssRadiusScale();

  Options options_;
  std::array<StaticBiasEstimator, 2> bias_mean_;
  std::array<PseudoMeasurementBiasFilter, 2> bias_paper_;
  std::array<bool, 2> started_{false, false};
  std::array<Eigen::Vector3d, 2> static_bias_{Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero()};
  std::array<SpinAxisLeak, 2> spin_leak_;
  // Each wheel's gyro against its rim accelerometer's turning gravity (beyond the paper), and the
  // first disagreeing verdict since the last agreeing one.
  std::array<GravityPhaseCheck, 2> gravity_;
  std::array<std::optional<TimeNs>, 2> gravity_disagree_since_;
  std::array<RateKalmanFilter, 2> kf_;
  std::array<RlsRateFilter, 2> rls_;
  std::array<ZeroVelocityDetector, 2> zero_velocity_;
  std::array<WheelState, 2> wheels_;
  std::array<DeadReckoning, kHeadingSources> dead_reckoning_;  // by HeadingSource
  YawRateSensor yaw_rate_;
  YawRateCheck yaw_rate_check_;
  DeadReckoning odom_;                           // the odom frame (Odom())
  bool running_ = false;
  TimeNs pose_t_ns_ = 0;
  std::optional<SpeedometerReading> speedometer_;
  std::optional<HeadingMeasurement> heading_;
  std::optional<double> compass_yaw_rate_radps_;  // low-passed difference of the compass
  std::optional<TimeNs> compass_rate_since_ns_;   // ... in a row since
  double last_wheel_residual_mps_ = 0.0;          // the left/right residual while both wheels were in
  double one_wheel_unresolved_mps_ = 0.0;         // the one-wheel correction whose sign is unknown
  SpeedFusion fusion_;
  SpeedIntegrity integrity_;
  std::optional<TimeNs> settled_after_ns_;  // after a restart: not VALID before this
  uint64_t restarts_ = 0;
  WheelRatioEstimator wheel_ratio_;
  double radius_scale_ = 1.0, radius_scale_std_ = 0.0;
  GnssSpeedScale gnss_speed_;
  std::optional<GnssFix> first_fix_;
  Localizer localizer_;
  std::optional<double> last_yaw_rate_radps_;  // the rate of the last step on the sensor
  double course_heading_taken_rad_ = 0.0;  // of the yaw-rate sensor's HeadingError(), into its dead reckoning
  double xy_heading_doubt_rad_ = 0.0;      // S of the wheel gyros' x/y heading
  HeadingFusion fused_heading_{options_.heading_fusion};  // HeadingSource::kFused
  std::array<double, 2> fused_sensor_doubt_{};  // the yaw-rate sensor's doubt: all of it, and weighted by its weight
  double fused_course_taken_rad_ = 0.0;         // of the sensor's HeadingError(), into the fused heading
  std::array<double, HeadingFusion::kMaxSources> fused_weight_{};  // the last step's a_i: yaw-rate, x/y, wheels
  double distance_doubt_m_ = 0.0;          // D of the dead reckoning's distance (StepDeadReckoningSources)
  double unknown_turn_rad_ = 0.0;          // w_max T while no source says how the car turned
  double unknown_reach_m_ = 0.0, unknown_gap_turn_rad_ = 0.0;  // a gap not integrated, for the next step
  std::optional<double> gyro_yaw_rate_;
  uint64_t integration_gaps_ = 0;
};

}  // namespace rimodo::estimator
