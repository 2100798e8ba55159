#include "estimator/gravity_phase_check.h"

#include <algorithm>
#include <Eigen/Dense>
#include <cassert>

namespace rimodo::estimator {
namespace {

constexpr double kTwoPi = 2.0 * M_PI;
// The fit's regressor omega^2, scaled to order 1 at speed; its ridge (of the weight), for standing
// (1 and exp(-i theta) are then one) and a steady spin (1 and omega^2 are then one).
constexpr double kSpinSquaredScale = 1e-3;
constexpr double kRidge = 1e-4;
constexpr double kRidgeOfWindow = 3e-4;
// The weight of the centripetal slope's last value (of the fit's weight), and the fit's weight (of
// mean_time_constant_s) before there is a verdict: a car pulling away needs a good part of a turn.
constexpr double kSlopeHold = 1e-2;
constexpr double kSettleWeight = 0.4;
// Phase points closer than this are not stored (a 1 kHz accelerometer would empty the ring's span).
constexpr TimeNs kMinPhaseSpacingNs = 2'500'000;
// The gyro's angle is rebased by whole turns beyond this (rad), to keep its precision.
constexpr double kRebaseRad = 1e4;
// A span is stretched to whole gyro turns only if the gyro turned at least this much over window_s.
constexpr double kMinTurnToAlignRad = 0.5;

// The residual powers that choose between the fit and the plain mean: their low-pass (s), and how
// much smaller the other must be to switch.
constexpr double kSelectTimeConstantS = 0.5;
constexpr double kSwitchRatio = 0.8;
// The plain mean's time constant, of mean_time_constant_s.
constexpr double kFallbackShare = 0.25;

double square(double a) { return a * a; }

double WrapPi(double a) { return std::remainder(a, kTwoPi); }

}  // namespace

void GravityPhaseCheck::Reset() {
  gyro_count_ = 0;
  gyro_head_ = 0;
  ResetAccelSide();
}

void GravityPhaseCheck::ResetAccelSide() {
  have_accel_ = false;
  last_accel_t_ns_ = 0;
  accel_start_t_ns_ = 0;
  last_shock_t_ns_.reset();
  normal_.setZero();
  rhs_.setZero();
  slope_ = 0.0;
  mean_sum_ = {};
  mean_weight_ = 0.0;
  power_fit_ = power_mean_ = power_weight_ = 0.0;
  use_fit_ = true;
  RestartPhase();
  verdict_ = Verdict::kUnknown;
  rate_error_radps_.reset();
  gravity_mps2_.reset();
}

void GravityPhaseCheck::RestartPhase() {
  q_sum_ = {};
  q_weight_ = 0.0;
  last_arg_rad_ = 0.0;
  phase_rad_ = 0.0;
  have_phase_ = false;
  phase_count_ = 0;
  phase_head_ = 0;
}

void GravityPhaseCheck::AddGyro(TimeNs t_ns, double omega) {
  if (!std::isfinite(omega)) return;
  if (gyro_count_ > 0) {
    const GyroPoint& last = gyro_[gyro_head_];
    if (t_ns == last.t_ns) return;  // a repeated stamp adds nothing
    if (t_ns < last.t_ns || ToSeconds(t_ns - last.t_ns) > options_.max_gap_s) {
      ++restarts_;
      Reset();
    }
  }
  GyroPoint p{t_ns, 0.0, omega};
  if (gyro_count_ > 0) {
    const GyroPoint& last = gyro_[gyro_head_];
    p.theta_rad = last.theta_rad + 0.5 * (last.omega_radps + omega) * ToSeconds(t_ns - last.t_ns);
  }
  gyro_head_ = (gyro_head_ + 1) % kGyroRing;
  gyro_[gyro_head_] = p;
  gyro_count_ = std::min(gyro_count_ + 1, kGyroRing);
  if (std::abs(p.theta_rad) > kRebaseRad) {  // whole turns: the phasor does not see them
    const double shift = kTwoPi * std::round(p.theta_rad / kTwoPi);
    for (GyroPoint& g : gyro_) g.theta_rad -= shift;
    for (PhasePoint& ph : phase_) ph.theta_rad -= shift;
  }
}

bool GravityPhaseCheck::GyroAt(TimeNs t_ns, double& theta, double& omega) const {
  if (gyro_count_ == 0) return false;
  const GyroPoint& newest = gyro_[gyro_head_];
  if (t_ns >= newest.t_ns) {
    const double dt = ToSeconds(t_ns - newest.t_ns);
    if (dt > options_.max_gap_s) return false;  // the gyro has gone quiet
    theta = newest.theta_rad + newest.omega_radps * dt;
    omega = newest.omega_radps;
    return true;
  }
  // Walk back to the pair around t_ns.
  std::size_t newer = gyro_head_;
  for (std::size_t n = 1; n < gyro_count_; ++n) {
    const std::size_t older = (newer + kGyroRing - 1) % kGyroRing;
    const GyroPoint& a = gyro_[older];
    const GyroPoint& b = gyro_[newer];
    if (a.t_ns <= t_ns) {
      const double tau = ToSeconds(t_ns - a.t_ns);
      const double span = ToSeconds(b.t_ns - a.t_ns);
      omega = a.omega_radps + (b.omega_radps - a.omega_radps) * tau / span;
      theta = a.theta_rad + 0.5 * (a.omega_radps + omega) * tau;  // as AddGyro integrates
      return true;
    }
    newer = older;
  }
  const GyroPoint& oldest = gyro_[newer];
  const double dt = ToSeconds(oldest.t_ns - t_ns);
  if (dt > options_.max_gap_s) return false;  // an accelerometer sample far behind the gyro
  theta = oldest.theta_rad - oldest.omega_radps * dt;
  omega = oldest.omega_radps;
  return true;
}

void GravityPhaseCheck::AddAccel(TimeNs t_ns, double ax, double ay) {
  if (!std::isfinite(ax) || !std::isfinite(ay)) return;
  if (have_accel_) {
    if (t_ns == last_accel_t_ns_) return;
    if (t_ns < last_accel_t_ns_ || ToSeconds(t_ns - last_accel_t_ns_) > options_.max_gap_s) {
      ++restarts_;
      ResetAccelSide();
    }
  }
  double theta = 0.0, omega = 0.0;
  if (!GyroAt(t_ns, theta, omega)) {  // no gyro (yet, or any more): nothing to compare with
    if (have_accel_) ++restarts_;
    ResetAccelSide();
    return;
  }
  if (!have_accel_) {  // the first sample only starts the clock: the sums weigh by the time step
    have_accel_ = true;
    last_accel_t_ns_ = t_ns;
    accel_start_t_ns_ = t_ns;
    return;
  }
  const double dt = ToSeconds(t_ns - last_accel_t_ns_);
  last_accel_t_ns_ = t_ns;
  const std::complex<double> z(ax, ay);

  // The sensor-fixed terms and gravity together: z ~ c + a * u + G exp(-i theta), u = omega^2 (the
  // centripetal term follows the spin squared, whatever the gyro's scale), least squares with
  // forgetting. With gravity in the model, the fixed terms come out clean from a fraction of a
  // turn on, even after standing (when a plain mean takes gravity for a fixed term).
  // Samples of a slow spin weigh less: standing, gravity and the fixed terms are one, and a car
  // pulling away changes both (its acceleration turns with gravity, alpha r_s is fixed).
  const double keep_m = std::exp(-dt / options_.mean_time_constant_s);
  const double spin = std::min(1.0, std::abs(omega) / options_.min_rate_radps);
  const double w = dt * spin * spin;
  const Eigen::Vector3cd x(1.0, omega * omega * kSpinSquaredScale, std::polar(1.0, -theta));
  normal_ = keep_m * normal_ + w * (x.conjugate() * x.transpose());
  rhs_ = keep_m * rhs_ + w * (x.conjugate() * z);
  std::complex<double> fit = 0.0;  // standing since a restart: the fixed terms are small
  if (normal_(0, 0).real() > 0.0) {
    // Relative (collinear regressors) and absolute (too little spin of late: the fit fades to 0).
    const double ridge = kRidge * normal_(0, 0).real() + kRidgeOfWindow * options_.mean_time_constant_s;
    // The centripetal slope is learnt only while the spin changes: cruising, it would drift to
    // whatever splits the mean with the constant, and be wrong when the car brakes. So it is held
    // (a prior at its last value) where the data say nothing.
    const double hold = kSlopeHold * normal_(0, 0).real();
    Eigen::Matrix3cd m = normal_ + ridge * Eigen::Matrix3cd::Identity();
    m(1, 1) += hold;
    Eigen::Vector3cd r = rhs_;
    r(1) += hold * slope_;
    const Eigen::Vector3cd beta = m.ldlt().solve(r);
    slope_ = beta(1);
    fit = beta(0) + beta(1) * x(1);
  }
  // The plain mean, which needs no gyro; faster, to follow the centripetal term's changes.
  const double keep_f = std::exp(-dt / (kFallbackShare * options_.mean_time_constant_s));
  mean_sum_ = keep_f * mean_sum_ + dt * z;
  mean_weight_ = keep_f * mean_weight_ + dt;
  const std::complex<double> mean_z = mean_sum_ / mean_weight_;
  // The fit follows the centripetal term as the wheel speeds up, but only as far as the gyro is
  // right: a gyro gone to zero at 30 rad/s would leave ~100 m/s^2 of it in the phasor. The plain
  // mean needs no gyro. Whichever leaves less power (gravity's and the car's, plus what it missed).
  const double keep_s = std::exp(-dt / kSelectTimeConstantS);
  power_fit_ = keep_s * power_fit_ + dt * std::norm(z - fit);
  power_mean_ = keep_s * power_mean_ + dt * std::norm(z - mean_z);
  power_weight_ = keep_s * power_weight_ + dt;
  // The plain mean only when the fit leaves more than gravity and the car's acceleration could be
  // (standing, the mean takes gravity in; the fit is right whenever the gyro is).
  const double most = square(options_.max_gravity_mps2) * power_weight_;
  if (use_fit_ ? power_fit_ > most && power_mean_ < kSwitchRatio * power_fit_
               : power_fit_ < kSwitchRatio * kSwitchRatio * most || power_fit_ < kSwitchRatio * power_mean_) {
    use_fit_ = !use_fit_;
    RestartPhase();  // the phasor jumps: a span across the switch would measure the jump
  }
  const std::complex<double> fixed = use_fit_ ? fit : mean_z;

  // A shock is far from both (the fit alone would call a scaled gyro's centripetal error one).
  if (std::min(std::abs(z - fit), std::abs(z - mean_z)) > options_.shock_mps2) last_shock_t_ns_ = t_ns;

  // Demodulate with the gyro's angle and low-pass: steady if the gyro turns as gravity does.
  const std::complex<double> p = (z - fixed) * std::polar(1.0, theta);
  const double keep_p = std::exp(-dt / options_.phasor_time_constant_s);
  q_sum_ = keep_p * q_sum_ + dt * p;
  q_weight_ = keep_p * q_weight_ + dt;
  const std::complex<double> q = q_sum_ / q_weight_;
  const double arg = std::arg(q);
  phase_rad_ = have_phase_ ? phase_rad_ + WrapPi(arg - last_arg_rad_) : arg;
  last_arg_rad_ = arg;
  have_phase_ = true;

  const PhasePoint now{t_ns, theta, phase_rad_};
  Judge(now, std::abs(q));
  if (phase_count_ == 0 || t_ns - phase_[phase_head_].t_ns >= kMinPhaseSpacingNs) {
    phase_head_ = (phase_head_ + 1) % kPhaseRing;
    phase_[phase_head_] = now;
    phase_count_ = std::min(phase_count_ + 1, kPhaseRing);
  }
}

void GravityPhaseCheck::Judge(const PhasePoint& now, double magnitude) {
  verdict_ = Verdict::kUnknown;
  rate_error_radps_.reset();
  gravity_mps2_.reset();
  if (ToSeconds(now.t_ns - accel_start_t_ns_) < options_.settle_s) return;
  if (last_shock_t_ns_ && ToSeconds(now.t_ns - *last_shock_t_ns_) < options_.shock_hold_s) return;
  if (use_fit_ && normal_(0, 0).real() < kSettleWeight * options_.mean_time_constant_s) return;

  // The newest stored point at least window_s old.
  std::size_t idx = phase_head_;
  std::size_t n = 0;
  for (; n < phase_count_; ++n, idx = (idx + kPhaseRing - 1) % kPhaseRing) {
    if (ToSeconds(now.t_ns - phase_[idx].t_ns) >= options_.window_s) break;
  }
  if (n == phase_count_) return;  // not window_s of history yet
  TimeNs ref_t = phase_[idx].t_ns;
  double ref_theta = phase_[idx].theta_rad;
  double ref_phase = phase_[idx].phase_rad;

  // Stretch the span to a whole number of gyro turns: what the fit left of the sensor-fixed terms
  // turns once per gyro turn in the phasor, and its ripple then cancels from the difference.
  const double turned = std::abs(now.theta_rad - ref_theta);
  if (turned >= kMinTurnToAlignRad) {
    const double target = kTwoPi * std::ceil(turned / kTwoPi);
    std::size_t newer = idx;
    double newer_turned = turned;
    for (std::size_t m = n + 1; m < phase_count_; ++m) {
      const std::size_t older = (newer + kPhaseRing - 1) % kPhaseRing;
      const double older_turned = std::abs(now.theta_rad - phase_[older].theta_rad);
      if (older_turned >= target) {
        const PhasePoint& a = phase_[older];
        const PhasePoint& b = phase_[newer];
        const double f = older_turned > newer_turned ? (target - newer_turned) / (older_turned - newer_turned) : 0.0;
        ref_t = b.t_ns - static_cast<TimeNs>(f * static_cast<double>(b.t_ns - a.t_ns));
        ref_theta = b.theta_rad + f * (a.theta_rad - b.theta_rad);
        ref_phase = b.phase_rad + f * (a.phase_rad - b.phase_rad);
        break;
      }
      newer = older;
      newer_turned = older_turned;
    }
    // Not found: the ring does not reach back a whole turn; the plain window is used.
  }

  const double span_s = ToSeconds(now.t_ns - ref_t);
  assert(span_s > 0.0);
  const double rate_error = (now.phase_rad - ref_phase) / span_s;  // gyro rate - gravity's rate
  const double gyro_rate = (now.theta_rad - ref_theta) / span_s;
  const double accel_rate = gyro_rate - rate_error;
  const double omega_ref = std::max(std::abs(gyro_rate), std::abs(accel_rate));
  if (omega_ref < options_.min_rate_radps) return;
  // A phasor turning at rate_error comes out of the low-pass smaller by |1 + i rate_error tau|.
  const double gravity = magnitude * std::hypot(1.0, rate_error * options_.phasor_time_constant_s);
  if (gravity < options_.min_gravity_mps2 || gravity > options_.max_gravity_mps2) return;
  rate_error_radps_ = rate_error;
  gravity_mps2_ = gravity;
  const double allowed = options_.margin_radps + options_.margin_rel * omega_ref;
  verdict_ = std::abs(rate_error) <= allowed ? Verdict::kAgree : Verdict::kDisagree;
}

}  // namespace rimodo::estimator
