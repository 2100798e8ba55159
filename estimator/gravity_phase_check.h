// A per-wheel redundancy check of a wheel gyro against the same wheel's rim accelerometer (issue 16):
// gravity is fixed in the world, so in the rim plane of the sensor it rotates backwards at the
// wheel's true spin. With theta = the integral of the gyro's bias-removed z rate, the rim-plane
// reading z = ax + i ay turned by exp(+i theta) is a steady phasor of magnitude about g (plus the
// car's own acceleration) when the gyro is right; its phase runs at (gyro rate - true rate)
// otherwise: a gyro reading 30 % more than the wheel turns, stuck at zero, or with a wrong scale.
// Real WID wheels (both sides, sensor axes): |phasor| 9.4-10.2 m/s^2, drifting 0.04-0.2 rad/s.
//
// The sensor-fixed terms (centripetal -omega^2 r_s on the radial axis, ~100 m/s^2 at 30 rad/s with
// r_s = 0.12 m; the tangential alpha r_s) are removed before demodulating: a slow least-squares fit
// of z in the sensor frame on (1, omega_gyro^2, exp(-i theta)) whose first two terms are taken out
// (gravity modelled, so that it does not leak into them after standing). When that fit leaves more
// than gravity could be (a gyro gone to zero or scaled spoils its omega^2 term), a faster plain mean
// of z, which needs no gyro, is taken out instead. The demodulated phasor is then low-passed, and its
// phase rate measured over at least window_s, stretched to whole turns of the gyro's angle so that
// what is left of the sensor-fixed terms (it turns once per gyro turn in the phasor) cancels.
//
// Pure: time comes only from the samples' stamps; fixed-size state, no allocation per sample.
//
// A voter of SpeedIntegrity through OdometryEstimator: a wheel whose every verdict disagrees for
// integrity.gravity_persist_s (0.3 s) is excluded. On clean drives 0.04-0.6 % of its verdicts
// disagree (around the ends of saturation, at steps of the acceleration), at most 0.135 s in a row
// on the bench's clean drives and 0.009 s on the WID trials once shocks hold the verdict.
#pragma once

#include <array>
#include <cmath>
#include <complex>
#include <cstddef>
#include <optional>

#include <Eigen/Core>

#include "common/expected.h"
#include "estimator/measurements.h"

namespace rimodo::estimator {

class GravityPhaseCheck {
 public:
  struct Options {
    // Below this spin (the gyro's, or the one the accelerometer shows), no verdict: a revolution is
    // too slow to separate gravity from the car's own acceleration.
    double min_rate_radps = 4.0;
    // The allowed phase rate: margin_radps + margin_rel * |omega|.
    double margin_radps = 0.3;
    double margin_rel = 0.03;
    // The phase rate is measured over at least this span (stretched to whole gyro revolutions).
    double window_s = 0.2;
    // The demodulated phasor must look like gravity (with the car's own acceleration): a magnitude
    // in [min_gravity_mps2, max_gravity_mps2]; a bigger one is a leftover of the sensor-fixed terms.
    double min_gravity_mps2 = 5.0;
    double max_gravity_mps2 = 20.0;
    // A gap (or a step back) longer than this in either stream restarts the check.
    double max_gap_s = 0.1;
    // Time constant of the sensor-frame fit of the fixed terms (gravity turns out of it).
    double mean_time_constant_s = 2.0;
    // Time constant of the demodulated phasor's low-pass.
    double phasor_time_constant_s = 0.05;
    // No verdict until the accelerometer side has run this long since a (re)start.
    double settle_s = 1.0;
    // A rim-plane reading this far from the fixed terms is a shock (a pothole, a kerb), not
    // gravity and the car's acceleration: no verdict for shock_hold_s after it, while it is in the
    // low-passed phasor and the span. WID trial02's right wheel read 96 m/s^2 at a bump and its
    // phasor ran 20 rad/s off for 0.21 s after.
    double shock_mps2 = 30.0;
    double shock_hold_s = 0.6;

    Status Check() const {  // set in code only: no config key
      auto positive = [](double v) { return v > 0.0 && std::isfinite(v); };
      auto non_negative = [](double v) { return v >= 0.0 && std::isfinite(v); };
      if (!positive(min_rate_radps)) {
        return MakeError("GravityPhaseCheck::Options::min_rate_radps (not a config key): must be > 0");
      }
      if (!non_negative(margin_radps)) {
        return MakeError("GravityPhaseCheck::Options::margin_radps (not a config key): must be >= 0");
      }
      if (!non_negative(margin_rel) || margin_rel >= 1.0) {
        return MakeError("GravityPhaseCheck::Options::margin_rel (not a config key): must be in [0, 1)");
      }
      if (!(margin_radps > 0.0 || margin_rel > 0.0)) {
        return MakeError("GravityPhaseCheck::Options::margin_radps (not a config key): must be > 0 when margin_rel is 0");
      }
      if (!positive(window_s) || window_s > kMaxWindowS) {
        return MakeError("GravityPhaseCheck::Options::window_s (not a config key): must be in (0, 1] s");
      }
      if (!positive(min_gravity_mps2)) {
        return MakeError("GravityPhaseCheck::Options::min_gravity_mps2 (not a config key): must be > 0");
      }
      if (!(max_gravity_mps2 > min_gravity_mps2) || !std::isfinite(max_gravity_mps2)) {
        return MakeError("GravityPhaseCheck::Options::max_gravity_mps2 (not a config key): must be > min_gravity_mps2");
      }
      if (!positive(max_gap_s)) {
        return MakeError("GravityPhaseCheck::Options::max_gap_s (not a config key): must be > 0");
      }
      if (!positive(mean_time_constant_s)) {
        return MakeError("GravityPhaseCheck::Options::mean_time_constant_s (not a config key): must be > 0");
      }
      if (!positive(phasor_time_constant_s)) {
        return MakeError("GravityPhaseCheck::Options::phasor_time_constant_s (not a config key): must be > 0");
      }
      if (!non_negative(settle_s)) {
        return MakeError("GravityPhaseCheck::Options::settle_s (not a config key): must be >= 0");
      }
      if (!(shock_mps2 > max_gravity_mps2) || !std::isfinite(shock_mps2)) {
        return MakeError("GravityPhaseCheck::Options::shock_mps2 (not a config key): must be > max_gravity_mps2");
      }
      if (!non_negative(shock_hold_s)) {
        return MakeError("GravityPhaseCheck::Options::shock_hold_s (not a config key): must be >= 0");
      }
      return Status::Ok();
    }
  };

  enum class Verdict { kUnknown, kAgree, kDisagree };

  GravityPhaseCheck() = default;
  // The options must pass Check(); the owner checks them once at start-up.
  explicit GravityPhaseCheck(const Options& options) : options_(options) {}

  // The gyro's bias-removed spin rate about its z axis (sensor axes), 100-1000 Hz.
  void AddGyro(TimeNs t_ns, double omega_z_radps);
  // The accelerometer's rim-plane axes (sensor x, y), ~100-200 Hz; either stream may come first.
  void AddAccel(TimeNs t_ns, double ax_mps2, double ay_mps2);
  // Forgets everything (as a gap does).
  void Reset();

  // As of the last accelerometer sample.
  Verdict verdict() const { return verdict_; }
  // Gyro rate minus the rate gravity turns at (rad/s, the gyro's sign) when there is a verdict.
  std::optional<double> rate_error_radps() const { return rate_error_radps_; }
  // The phasor's magnitude (m/s^2, corrected for its low-pass) when there is a verdict.
  std::optional<double> gravity_mps2() const { return gravity_mps2_; }
  // Restarts after a gap in either stream (or a step back in time).
  std::size_t restarts() const { return restarts_; }

  // The longest window_s: the ring of phase points (one per accelerometer sample, at most one per
  // 2.5 ms) holds 2.5 s, window_s plus a turn at min_rate_radps.
  static constexpr double kMaxWindowS = 1.0;

 private:
  struct GyroPoint {
    TimeNs t_ns = 0;
    double theta_rad = 0.0;
    double omega_radps = 0.0;
  };
  struct PhasePoint {
    TimeNs t_ns = 0;
    double theta_rad = 0.0;  // the gyro's angle
    double phase_rad = 0.0;  // the phasor's unwrapped phase
  };
  static constexpr std::size_t kGyroRing = 64;
  static constexpr std::size_t kPhaseRing = 1024;

  void ResetAccelSide();
  void RestartPhase();  // the low-passed phasor and the phase history
  // The gyro's angle and rate at t_ns, interpolated or extrapolated; none if the gyro is stale.
  bool GyroAt(TimeNs t_ns, double& theta_rad, double& omega_radps) const;
  // The verdict at `now`, the low-passed phasor's magnitude being `magnitude`.
  void Judge(const PhasePoint& now, double magnitude);

  Options options_;

  // Gyro side.
  std::array<GyroPoint, kGyroRing> gyro_{};
  std::size_t gyro_count_ = 0;  // points held (<= kGyroRing)
  std::size_t gyro_head_ = 0;   // index of the newest

  // Accelerometer side.
  bool have_accel_ = false;
  TimeNs last_accel_t_ns_ = 0;
  std::optional<TimeNs> last_shock_t_ns_;
  TimeNs accel_start_t_ns_ = 0;
  // The fit z ~ c + a * u + G exp(-i theta), u = omega^2, with forgetting: its normal equations.
  Eigen::Matrix3cd normal_ = Eigen::Matrix3cd::Zero();
  Eigen::Vector3cd rhs_ = Eigen::Vector3cd::Zero();
  std::complex<double> slope_{};  // the centripetal slope a as last fitted
  // The residual powers |z - fixed|^2 of the fit and of the plain mean (low-passed, same weights):
  // the smaller one is used (hysteresis), so that a gyro gone wrong does not spoil the fit's
  // centripetal term for the check of that very gyro.
  std::complex<double> mean_sum_{};
  double mean_weight_ = 0.0;
  double power_fit_ = 0.0, power_mean_ = 0.0, power_weight_ = 0.0;
  bool use_fit_ = true;
  // The low-passed demodulated phasor (weighted sums, so that it starts at its first samples).
  std::complex<double> q_sum_{};
  double q_weight_ = 0.0;
  double last_arg_rad_ = 0.0;
  double phase_rad_ = 0.0;
  bool have_phase_ = false;
  std::array<PhasePoint, kPhaseRing> phase_{};
  std::size_t phase_count_ = 0;
  std::size_t phase_head_ = 0;

  Verdict verdict_ = Verdict::kUnknown;
  std::optional<double> rate_error_radps_;
  std::optional<double> gravity_mps2_;
  std::size_t restarts_ = 0;
};

}  // namespace rimodo::estimator
