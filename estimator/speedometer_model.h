// What a car's speedometer reading on CAN means, and the online calibration of its scale and delay
// against the wheel IMUs.
//
// A reading q (whole km/h, 0 below 1 km/h, never negative) says that k |v(t - d)| lies in
//   [q, q + 1) km/h          for a truncating car (most: the display must never read low),
//   [q - 1/2, q + 1/2) km/h  for a rounding car (0 still means below 1 km/h),
// where v is the wheel IMUs' speed, k the ratio of the speedometer's speed to it (the speedometer's
// own scale error times the true over the configured rolling radius) and d its delay. Which one the
// car does is config (`speedometer.rounding`). A wrong choice shows as an offset of half a km/h at
// every step edge: k comes out speed-dependent (k(v) = k + 0.5 km/h / v, +-7 % at 2 m/s, +-0.5 % at
// 30 km/h) and the edge residuals at low speed are biased; compare `k` at low and high speed to tell.
//
// Calibration (SpeedometerCalibration): the instants where the reading changes pin the speed to a
// step edge E (km/h): E / 3.6 = k |v(t_e - d)| ~= k |v(t_e)| - (k d) sign(v) a(t_e). With theta =
// [k, c = k d] this is linear, z = h theta, h = [|v|, -sign(v) a], and theta is estimated by a
// Kalman filter with a random walk on k (tyre wear, pressure, temperature). The edge time is known
// to within one reading period T, so the edge's noise is a T / sqrt(12) plus the IMU speed's noise.
// Rising and falling edges see opposite signs of a, which separates k from d.
#pragma once

#include <Eigen/Core>
#include <optional>

#include "common/expected.h"
#include "estimator/measurements.h"

namespace rimodo::estimator {

enum class SpeedometerRounding { kTruncate, kRound };

constexpr double kKphToMps = 1.0 / 3.6;

struct SpeedInterval {
  double lo_mps = 0.0, hi_mps = 0.0;  // on |k v|
};

// The interval of k |v(t - d)| that a reading q stands for.
inline SpeedInterval ReadingInterval(double q_kph, SpeedometerRounding rounding) {
  if (q_kph < 0.5) return {0.0, 1.0 * kKphToMps};
  if (rounding == SpeedometerRounding::kTruncate) return {q_kph * kKphToMps, (q_kph + 1.0) * kKphToMps};
  return {q_kph < 1.5 ? 1.0 * kKphToMps : (q_kph - 0.5) * kKphToMps, (q_kph + 0.5) * kKphToMps};
}

// The edge crossed when the reading steps between q and q + 1 (either way), in km/h.
inline double StepEdgeKph(double q_low_kph, SpeedometerRounding rounding) {
  if (rounding == SpeedometerRounding::kTruncate || q_low_kph < 0.5) return q_low_kph + 1.0;
  return q_low_kph + 0.5;
}

class SpeedometerCalibration {
 public:
  struct Options {
    double scale_prior = 1.02;             // cars read 0-4 % high
    double scale_prior_std = 0.03;
    double delay_prior_s = 0.05;
    double delay_prior_std_s = 0.05;
    double scale_walk_per_sqrt_s = 1e-5;   // slow drift of k
    double reading_period_s = 0.02;        // 50 Hz
    double min_speed_mps = 0.5;            // edges below this say little about a scale
    double max_edge_sigma = 5.0;           // an edge further out than this is an outlier (counted)
    Status Check() const;
  };
  // The options must pass Check(); the constructor does not check them: the owner
  // (SpeedFusion::Options::Check (from OdometryEstimator::Options::Check)) checks them once at start-up.
  explicit SpeedometerCalibration(const Options& options);

  // One step edge at t_ns: the reading changed across edge_kph while the wheel IMUs' speed was
  // v_mps (+- v_std) and the acceleration a_mps2. Returns the normalised residual before the update.
  double AddEdge(TimeNs t_ns, double edge_kph, double v_mps, double v_std_mps, double a_mps2);

  double scale() const { return theta_[0]; }                  // k
  double scale_std() const { return std::sqrt(P_(0, 0)); }
  double delay_s() const { return theta_[1] / theta_[0]; }    // d = c / k
  double delay_std_s() const { return std::sqrt(P_(1, 1)) / theta_[0]; }
  uint64_t edges() const { return edges_; }
  uint64_t outliers() const { return outliers_; }

 private:
  Options options_;
  Eigen::Vector2d theta_;
  Eigen::Matrix2d P_;
  std::optional<TimeNs> last_t_ns_;
  uint64_t edges_ = 0, outliers_ = 0;
  int consecutive_outliers_ = 0;
};

}  // namespace rimodo::estimator
