// The car's own yaw-rate sensor (the ESC's, on the vehicle CAN; issue 17): its bias estimated
// while the car stands, its rate corrected by it. Beyond the paper, which takes its yaw from an INS.
//
//   w = g - b,   b = mean of g over the standstill samples (every standstill; the latest wins),
//   var(b) = min(prior^2, (sigma_n^2 + q^2 / 12) / n)   (n samples, q the signal's resolution)
//
// A step of the heading over dt is w dt with the variance (sigma_n^2 + q^2 / 12) dt T + var(b) dt^2,
// T the sample period: the white part averages over the step, the bias does not.
//
// While the car drives at speed the bias, and the scale, are also tracked against the GNSS course
// (issue 17: "its bias estimated at standstill and against the GNSS course"; the scale is beyond
// it), by a three-state Kalman filter on the sensor's own integrated heading psi:
//   g = (1 + k) w + b,   rate = (g - b^) / (1 + k^),   psi' = rate,
//   x = [c, db, dk],  c = psi - course (the unknown start heading, then the drift),
//   db = b - b^, dk = k - k^:   c' = db + dk w,  db, dk random walks,
//   z = wrap(psi - course) = c + v,   var(v) = max(course_std_floor_rad, speed_acc / speed)^2,
// predicted over the interval between two courses with F = [1 dt dpsi; 0 1 0; 0 0 1] (dpsi the
// heading turned in it), courses taken only below course_max_turn_radps (in a turn the antenna's
// course and the axle's heading part). After each update b^ += db, k^ += dk and their means
// reset to 0 (error state), the covariance kept: the rate changes by micro-rad/s, so the odom
// frame stays continuous. Innovations beyond course_gate_sigma are refused and counted
// (multipath, a skid).
//
// The heading the sensor has turned owes its error to the white noise and to the bias's and the
// scale's errors, which do not average: over a time T they add up to e = integral(db dt + dk dpsi).
// The heading's std takes them at their worst (fully correlated): S = integral(sigma_b dt +
// sigma_k |dpsi|), var += 2 S dS + dS^2 per step (TakeHeadingStep), so a bias known to 0.1 mrad/s
// adds 10 mrad over 100 s, not the 1 mrad that step-by-step white increments would give.
// The filter also keeps c0, the value of c at the first course (a fourth state, never predicted):
// c - c0 is then the heading error the sensor gathered since, seen by the courses. HeadingError()
// gives it (clamped to 3 S: no course moves the heading beyond what the sensor's own doubt
// allows), and the dead reckoning takes it back at course_heading_rate_radps at most, so the odom
// heading never steps (beyond the paper; robot_localization's odom is likewise continuous, not
// fixed).
// Time is the samples'; nothing here reads a clock.
#pragma once

#include <Eigen/Core>
#include <cmath>
#include <cstdint>
#include <optional>

#include "common/expected.h"
#include "estimator/measurements.h"

namespace rimodo::estimator {

class YawRateSensor {
 public:
  struct Options {
    // A typical ESC yaw-rate sensor (Bosch SMI7xx class): noise 0.1 deg/s rms at the CAN rate,
    // zero-rate offset up to 0.5 deg/s before calibration. Named by their config keys.
    double noise_std_radps = 0.0017;   // vehicle.yaw_rate_noise_std_radps
    double bias_prior_std_radps = 0.0087;  // vehicle.yaw_rate_bias_std_radps
    double quantum_radps = 0.0;        // the signal's resolution (its DBC factor, in rad/s)
    double timeout_s = 0.1;            // older: no rate (vehicle.yaw_rate_timeout_s)
    // How late its frames come after the turn they measure (its filter and the CAN cycle;
    // vehicle.yaw_rate_latency_s): the heading is led by latency_s * rate (the simulator's 20 ms).
    double latency_s = 0.02;
    int min_still_samples = 25;        // a standstill this long (0.5 s at 50 Hz) teaches the bias
    // Against the GNSS course: above this speed, below this turn rate (the antenna's course and
    // the axle's heading part in a turn), with this floor on the course's std.
    bool use_gnss_course = true;
    double bias_walk_radps_sqrt_s = 2e-5;
    double scale_prior_std = 0.01;          // the sensor's scale error before any course (1 %)
    double scale_walk_per_sqrt_s = 1e-6;
    double course_min_speed_mps = 1.0;
    double course_max_turn_radps = 0.05;
    double course_std_floor_rad = 0.01;
    double course_gate_sigma = 4.0;
    // The fastest the heading error seen by the courses is taken back into the dead reckoning.
    double course_heading_rate_radps = 0.002;
    Status Check() const;
  };

  explicit YawRateSensor(const Options& options);

  // A sample, and whether the car stands (the wheels' zero-velocity detectors).
  void Add(const YawRateSample& sample, bool still);
  // The receiver's course over ground (GNSS_VEL), for the bias while driving (see the head).
  void AddCourse(const GnssVelocity& velocity);

  // The bias-corrected rate at now_ns (the newest sample's), none if older than timeout_s.
  std::optional<double> RateAt(TimeNs now_ns) const;
  // The variance of a heading step of dt_s with the bias and scale taken per step (the pose
  // graph's between factors, whose fixes bound the heading anyway).
  double StepVariance(double dt_s) const;
  // A step of a dead reckoning that follows the sensor, dt_s long and turning dtheta_rad: the
  // variance to add to its heading, with the bias's and the scale's errors accumulated (see the
  // head). Call once per step; it keeps S.
  double TakeHeadingStep(double dt_s, double dtheta_rad);
  // What TakeHeadingStep adds up, without taking it (the fused heading, odometry_estimator.h): the
  // white variance of a step of dt_s, and its bias's and scale's doubt dS = sigma_b dt + sigma_k |dpsi|.
  double WhiteStepVariance(double dt_s) const { return WhiteVariance() * dt_s * period_s_; }
  double StepDoubt(double dt_s, double dtheta_rad) const {
    return bias_std_radps() * dt_s + scale_std() * std::abs(dtheta_rad);
  }
  // The heading error the courses have seen since the first (psi - psi_true, rad; see the head).
  double HeadingError() const;
  double heading_error_bound_rad() const { return sys_std_rad_; }  // S
  const Options& options() const { return options_; }
  double bias_radps() const { return bias_radps_; }
  double scale_error() const { return scale_; }  // k^: the sensor reads (1 + k^) times the turn
  double scale_std() const { return std::sqrt(P_(2, 2)); }
  double bias_std_radps() const;
  uint64_t samples() const { return samples_; }
  uint64_t bias_updates() const { return bias_updates_; }
  uint64_t courses_used() const { return courses_used_; }
  uint64_t courses_refused() const { return courses_refused_; }
  // The last refused course's disagreement with the sensor's heading (rad): a heading that
  // follows the sensor may be this far off (a drift under the wheels' check, or where the wheels
  // cannot check it: saturated gyros), so its variance should be at least its square.
  double last_refused_innovation_rad() const { return last_refused_nu_rad_; }

 private:
  double WhiteVariance() const;

  Options options_;
  std::optional<YawRateSample> last_;
  double period_s_ = 0.02;  // the samples' period, learnt
  double bias_radps_ = 0.0;
  double scale_ = 0.0;      // k^
  // The standstill being accumulated.
  double still_sum_ = 0.0;
  int still_n_ = 0;
  uint64_t samples_ = 0, bias_updates_ = 0;
  // The filter's covariance of [c, db, dk] (db's and dk's rows hold the standstill's and the
  // priors' before any course), the integrated heading, the heading turned since the last course,
  // and c.
  // c0's row and column are the fourth.
  Eigen::Matrix4d P_ = Eigen::Matrix4d::Zero();
  double c0_rad_ = 0.0;
  double banked_error_rad_ = 0.0;  // c - c0 of the runs before a restart
  double sys_std_rad_ = 0.0;       // S
  double last_refused_nu_rad_ = 0.0;
  double psi_rad_ = 0.0, dpsi_rad_ = 0.0;
  bool course_started_ = false;
  double c_rad_ = 0.0;
  TimeNs course_t_ns_ = 0;
  uint64_t courses_used_ = 0, courses_refused_ = 0, refused_in_row_ = 0;
};

}  // namespace rimodo::estimator
