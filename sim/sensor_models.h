// Sensor models of the simulator: wheel-rim gyros and accelerometers, the car's 1 km/h
// speedometer, a consumer GNSS receiver and a compass. Each draws from its own seeded stream so a
// seed gives the same data every time.
#pragma once

#include <cstdint>
#include <optional>
#include <random>

#include "common/expected.h"
#include "sim/vehicle_simulator.h"

namespace rimodo::sim {

// The wheel IMU: a Pololu MinIMU-9 v5, whose gyro and accelerometer are an ST LSM6DS33. Figures
// from the LSM6DS33 datasheet (DocID026899 Rev 7, table 3) at FS = +-2000 dps:
//   sensitivity G_So            70 mdps/LSB          -> quantisation 1.2217e-3 rad/s
//   zero-rate level G_TyOff     +-10 dps             -> turn-on bias, uniform in +-0.1745 rad/s
//   rate noise density Rn       7 mdps/sqrt(Hz)      -> 1.2217e-4 rad/s/sqrt(Hz)
//   sensitivity tolerance       (not given for FS 2000; +-1 % assumed as the issue states)
//   accelerometer FS            +-16 g, 0.488 mg/LSB
// Not in the datasheet, assumed: a bias random walk of 5e-5 rad/s/sqrt(s) and 0.5 deg axis
// misalignment. Output: 200 Hz frames, 1 % lost on the radio link, 0.2 ms timestamp jitter.
struct GyroModel {
  double rate_hz = 200.0;
  double noise_density_radps_sqrt_hz = 7e-3 * M_PI / 180.0;
  double lsb_radps = 70e-3 * M_PI / 180.0;
  double turn_on_bias_max_radps = 10.0 * M_PI / 180.0;
  double bias_walk_radps_sqrt_s = 5e-5;
  double scale_error_max = 0.01;
  double misalignment_max_rad = 0.5 * M_PI / 180.0;
  double full_scale_radps = 2000.0 * M_PI / 180.0;  // 34.9 rad/s
  double timing_jitter_s = 0.0002;
  double loss_probability = 0.01;
  double sensor_radius_m = 0.12;           // sensor distance from the axle (for the accelerometer)
  double accel_full_scale_mps2 = 16.0 * 9.80665;
  double accel_noise_mps2 = 0.02;
  int accel_every = 1;                     // an accelerometer frame with every accel_every-th gyro sample
  // Per-sample white noise for a sample period: the noise density times the square root of the
  // bandwidth, taken as half the output rate.
  double noise_std_radps() const { return noise_density_radps_sqrt_hz * std::sqrt(0.5 * rate_hz); }
};

// The rolling radius differs from the nominal (per wheel, uniform in +-radius_error_max) and the
// wheels slip a little under acceleration (longitudinal slip = slip_per_mps2 * accel).
struct WheelModel {
  double radius_error_max = 0.02;
  double slip_per_mps2 = 0.003;
};

struct SpeedometerModel {
  enum class Rounding { kTruncate, kRound };
  double rate_hz = 50.0;
  double scale_min = 1.00, scale_max = 1.04;   // reads 0-4 % high (drawn per seed)
  double delay_min_s = 0.02, delay_max_s = 0.10;
  Rounding rounding = Rounding::kTruncate;
  double max_kph = 90.0;
};

// An RTK receiver with a base station (u-blox ZED-F9P class; its data sheet, UBX-17051259: RTK
// horizontal accuracy 0.01 m + 1 ppm CEP, convergence under 10 s). It switches between
//   RTK fixed (FIX_TYPE 6): white noise of fixed_white_std_m per axis, reported h_acc 0.014 m;
//   RTK float (FIX_TYPE 5), after a cycle slip (trees, a bridge) or an outage: a decimetre error,
//     first-order Gauss-Markov (float_sigma_m, float_tau_s), drawn anew each time, plus white noise;
//     the data sheet gives no float figure: decimetres is the class's behaviour;
//   outages (nothing sent), after which the receiver is in float until it re-converges.
// When enabled it replaces the consumer model (no multipath jumps: an RTK receiver that loses its
// fix reports float, the error the receiver admits).
struct RtkModel {
  bool enabled = false;
  double fixed_white_std_m = 0.01;
  double fixed_reported_h_acc_m = 0.014;
  double float_sigma_m = 0.25, float_tau_s = 20.0, float_white_std_m = 0.03;
  double float_reported_h_acc_m = 0.40;
  double slip_rate_hz = 1.0 / 120.0;           // fixed -> float
  double float_min_s = 5.0, float_max_s = 20.0;  // how long a float episode lasts
  double outage_rate_hz = 1.0 / 150.0;
  double outage_min_s = 3.0, outage_max_s = 12.0;
};

// First-order Gauss-Markov error (sigma, tau drawn per seed) plus white noise; multipath jumps of
// 10-30 m lasting a few seconds; outages. Or an RTK receiver (rtk.enabled).
struct GnssModel {
  double rate_hz = 5.0;
  double sigma_min_m = 2.0, sigma_max_m = 5.0;
  double tau_min_s = 30.0, tau_max_s = 100.0;
  double white_std_m = 0.3;
  double multipath_rate_hz = 1.0 / 120.0;
  double multipath_min_m = 10.0, multipath_max_m = 30.0;
  double multipath_min_s = 2.0, multipath_max_s = 8.0;
  double outage_rate_hz = 1.0 / 300.0;
  double outage_min_s = 5.0, outage_max_s = 20.0;
  double reported_h_acc_m = 3.0;
  int num_sats = 9;
  // The antenna in the body frame (x forward, y left of the rear axle): the fixes are its position.
  double antenna_x_m = 0.0, antenna_y_m = 0.0;
  // Velocity from carrier Doppler (GNSS_VEL): white noise per fix (u-blox M8/F9 class).
  bool velocity = true;
  double speed_std_mps = 0.05;
  double reported_speed_acc_mps = 0.05;
  RtkModel rtk;
};

struct CompassModel {
  double rate_hz = 50.0;
  double noise_std_deg = 2.0;
  double bias_max_deg = 4.0;   // drawn per seed, uniform in +-
  double reported_acc_deg = 2.0;
};

// The car's own yaw-rate sensor (the ESC's), on the vehicle bus as YAW_RATE (e2o_dbw.dbc). Figures:
//   - the ESP yaw-rate and lateral-G sensor of Hyundai's 2011 shop manual ("Yaw-rate and lateral G
//     sensor", specification table): range at least +-100 deg/s (typ. 111), non-linearity +-1 %,
//     offset within life and temperature 3.75 deg/s, upper cut-off at least 45 Hz (typ. 60);
//   - for what that table does not give, the rate-grade MEMS gyro class (A. Norouzpour-Shirazi,
//     "Interface circuits and systems for inertial sensors", IEEE Sensors 2013 tutorial, grade
//     table): bias drift 10-1000 deg/h, scale factor 0.1-1 %; and automotive gyro ICs' noise
//     density, 0.004-0.02 deg/s/sqrt(Hz) (Ersa, "Automotive gyroscope" selection guide, 2025).
// Taken here: a turn-on offset drawn per seed (normal, 0.2 deg/s std: a sensor whose offset is
// compensated at the ESC's own standstills, clipped at the 3.75 deg/s of the table), bias drift at
// the rate grade's best (10 deg/h as a first-order Gauss-Markov with a 300 s correlation time),
// 0.01 deg/s/sqrt(Hz) noise, a scale error uniform in +-0.5 %, saturation at 100 deg/s. On CAN:
// 50 Hz (the DBC's cycle time), the DBC's 0.01 deg/s resolution (the encoder rounds), 20 ms
// latency (the sensor's filter and the ESC's cycle).
struct YawRateModel {
  bool enabled = true;
  double rate_hz = 50.0;
  double latency_s = 0.02;
  double noise_density_degps_sqrt_hz = 0.01;
  double turn_on_bias_std_degps = 0.2;
  double offset_max_degps = 3.75;
  double bias_drift_degph = 10.0;
  double bias_tau_s = 300.0;
  double scale_error_max = 0.005;
  double full_scale_degps = 100.0;
  double noise_std_degps() const { return noise_density_degps_sqrt_hz * std::sqrt(0.5 * rate_hz); }
};

struct SensorOptions {
  GyroModel gyro;
  YawRateModel yaw_rate;
  WheelModel wheels;
  SpeedometerModel speedometer;
  GnssModel gnss;
  CompassModel compass;
  Status Check() const;
};

// Independent, reproducible random streams per sensor from one seed (splitmix64 of seed and stream).
uint64_t StreamSeed(uint64_t seed, uint64_t stream);

// What the car's speedometer shows for a (delayed) speed: |v| scaled high, truncated (or rounded)
// to whole km/h, capped, 0 below 1 km/h.
double SpeedometerKph(const SpeedometerModel& m, double speed_mps, double scale);

// First-order Gauss-Markov process in 2-D, exactly discretised.
class GaussMarkov2d {
 public:
  GaussMarkov2d(double std_m, double tau_s, uint64_t seed);
  // Advances by dt_s and returns the error (east, north).
  std::pair<double, double> Step(double dt_s);

 private:
  double std_m_, tau_s_;
  double e_ = 0.0, n_ = 0.0;
  bool started_ = false;
  std::mt19937_64 rng_;
  std::normal_distribution<double> unit_{0.0, 1.0};
};

// A consumer receiver's position error, fix after fix: the Gauss-Markov part (sigma and tau drawn
// per seed), multipath jumps and outages at the model's rates, white noise. The simulator and the
// WID importer share it, so that both degrade a true position the same way.
struct GnssError {
  double east_m = 0.0, north_m = 0.0;
  int fix_type = 3;            // what GNSS_STATUS says: 3 a 3-D fix, 5 RTK float, 6 RTK fixed
  double reported_h_acc_m = 3.0;
};

class GnssErrorProcess {
 public:
  GnssErrorProcess(const GnssModel& model, uint64_t seed);
  // The error of the fix at t_s, period_s after the previous one, with the mode the receiver
  // reports; nullopt inside an outage (the receiver sends nothing).
  std::optional<GnssError> Step(double t_s, double period_s);
  uint64_t multipath_events() const { return multipath_events_; }
  uint64_t outages() const { return outages_; }
  uint64_t float_episodes() const { return float_episodes_; }

 private:
  double Between(double a, double b) { return a + (b - a) * uni_(rng_); }
  std::optional<GnssError> RtkStep(double t_s, double period_s);
  GnssModel m_;
  std::mt19937_64 rng_;
  std::normal_distribution<double> unit_{0.0, 1.0};
  std::uniform_real_distribution<double> uni_{0.0, 1.0};
  GaussMarkov2d error_;
  double multipath_until_ = -1.0, mp_e_ = 0.0, mp_n_ = 0.0, outage_until_ = -1.0;
  uint64_t multipath_events_ = 0, outages_ = 0;
  // RTK: float until this time (the receiver starts converged), its Gauss-Markov error.
  double float_until_ = -1.0, float_e_ = 0.0, float_n_ = 0.0;
  uint64_t float_episodes_ = 0;
};

// The receiver's Doppler velocity, fix after fix: the true horizontal speed and course with white
// noise (its own random stream). Returns (speed_mps >= 0, course_deg clockwise from north in
// [0, 360)).
class GnssVelocityNoise {
 public:
  GnssVelocityNoise(const GnssModel& model, uint64_t seed);
  std::pair<double, double> Step(double speed_mps, double yaw_enu_rad);

 private:
  GnssModel m_;
  std::mt19937_64 rng_;
  std::normal_distribution<double> unit_{0.0, 1.0};
};

}  // namespace rimodo::sim
