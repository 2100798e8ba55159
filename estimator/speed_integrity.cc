#include "estimator/speed_integrity.h"

#include <algorithm>
#include <cassert>
#include <cmath>
#include <cstdio>

namespace rimodo::estimator {

namespace {
constexpr double kWheelFreshS = 0.1;      // a wheel silent longer is not a source (the estimator's timeout is tighter)
constexpr double kSpeedometerFreshS = 0.25;
constexpr double kGnssFreshS = 0.6;
constexpr double kPairLifeLrS = 0.05;     // how long a pair's verdict stands without a new one
constexpr double kPairLifeSpeedometerS = 0.12;
constexpr double kPairLifeGnssS = 0.6;
constexpr double kPairLifeCommandS = 0.1;  // commands come at 50 Hz
constexpr double kCommandFreshS = 0.1;
constexpr double kStartupBadS = 0.5;      // a configuration-like disagreement this long at start-up is a fault
constexpr double kStartupNoSignS = 10.0;  // without a signed GNSS speed the start-up check passes after this

double Seconds(TimeNs a, TimeNs b) { return static_cast<double>(a - b) * 1e-9; }
}  // namespace

const char* ToString(SpeedFault fault) {
  switch (fault) {
    case SpeedFault::kNone: return "none";
    case SpeedFault::kLeftWheel: return "left wheel excluded";
    case SpeedFault::kRightWheel: return "right wheel excluded";
    case SpeedFault::kBothWheels: return "both wheels excluded";
    case SpeedFault::kSpeedometer: return "speedometer excluded";
    case SpeedFault::kGnssSpeed: return "GNSS speed excluded";
    case SpeedFault::kWheelSign: return "wheel speed sign against the GNSS course";
    case SpeedFault::kNoAgreement: return "no two speed sources agree";
    case SpeedFault::kConfiguration: return "configuration does not fit the data";
  }
  return "?";
}

Status SpeedIntegrity::Options::Check() const {
  auto in = [](double v, double lo, double hi, const char* name) -> Status {
    if (!(v >= lo && v <= hi)) {
      return MakeError(std::string(name) + ": must be " + std::to_string(lo) + ".." + std::to_string(hi) + ", got " +
                       std::to_string(v));
    }
    return Status::Ok();
  };
  // Bounded above: margins that wide would let any fault through (detection disabled).
  for (const Status& s : {in(track_m, 1e-3, 10.0, "vehicle.track_m"),
                          in(wheel_margin_mps, 0.01, 1.0, "integrity.wheel_margin_mps"),
                          in(wheel_margin_rel, 0.0, 0.3, "integrity.wheel_margin_rel"),
                          in(lr_persist_s, 0.0, 1.0, "integrity.lr_persist_s"),
                          in(speedometer_margin_kph, 0.0, 10.0, "integrity.speedometer_margin_kph"),
                          in(gnss_margin_mps, 0.01, 3.0, "integrity.gnss_margin_mps"),
                          in(max_wheel_accel_mps2, 5.0, 200.0, "integrity.max_wheel_accel_mps2"),
                          in(max_scale_error, 0.0, 0.5, "fusion.max_scale_error"),
                          in(recover_s, 0.1, 60.0, "integrity.recover_s"),
                          in(calibration_quiet_s, 0.0, 600.0, "integrity.calibration_quiet_s"),
                          in(max_valid_std_mps, 0.05, 6.0, "integrity.max_valid_std_mps"),
                          in(frozen_samples, 3, 10000, "integrity.frozen_samples"),
                          in(gravity_persist_s, 0.01, 10.0, "integrity.gravity_persist_s"),
                          in(command_window_s, 0.2, 1.0, "integrity.command_window_s"),
                          in(command_delay_s, 0.0, 1.0, "integrity.command_delay_s"),
                          in(command_margin_mps2, 0.3, 5.0, "integrity.command_margin_mps2"),
                          in(command_min_speed_mps, 0.5, 20.0, "integrity.command_min_speed_mps (not a config key)"),
                          in(sign_epochs, 1, 50, "integrity.sign_epochs (not a config key)"),
                          in(sign_min_speed_mps, 0.1, 10.0, "integrity.sign_min_speed_mps (not a config key)"),
                          in(startup_speed_mps, 0.1, 10.0, "integrity.startup_speed_mps"),
                          in(startup_moving_s, 0.1, 60.0, "integrity.startup_moving_s")}) {
    if (!s.ok()) return s;
  }
  return Status::Ok();
}

SpeedIntegrity::SpeedIntegrity(const Options& options) : options_(options) {}

void SpeedIntegrity::History::Add(TimeNs t, double v_mps) {
  if (size > 0) {
    const auto& last = v[(head + v.size() - 1) % v.size()];
    if (t - last.first < 5'000'000) return;  // >= 5 ms apart: 256 points hold >= 1.28 s
  }
  v[head] = {t, v_mps};
  head = (head + 1) % v.size();
  size = std::min(size + 1, v.size());
}

std::optional<double> SpeedIntegrity::History::At(TimeNs t) const {
  if (size == 0) return std::nullopt;
  const size_t n = v.size();
  const auto& newest = v[(head + n - 1) % n];
  if (t >= newest.first) return t - newest.first <= 50'000'000 ? std::optional<double>(newest.second) : std::nullopt;
  for (size_t k = 1; k < size; ++k) {
    const auto& b = v[(head + n - k) % n];
    const auto& a = v[(head + n - k - 1) % n];
    if (t >= a.first && t <= b.first) {
      const double f = b.first == a.first ? 0.0 : static_cast<double>(t - a.first) / static_cast<double>(b.first - a.first);
      return a.second + f * (b.second - a.second);
    }
  }
  return std::nullopt;  // older than the history
}

double SpeedIntegrity::YawMag() const {
  double m = 0.0;
  for (const auto& w : wheels_) {
    if (w.present) m = std::max(m, w.yaw_mag_radps);
  }
  return m;
}

void SpeedIntegrity::ExcludeAtOnce(int i) {
  if (!excluded_[i]) ++counters_.exclusions;
  excluded_[i] = true;
  ambiguous_[i] = false;
  agree_since_[i].reset();
}

void SpeedIntegrity::WheelFrozen(Wheel wheel) {
  const int i = static_cast<int>(wheel);
  if (!excluded_[i]) ++counters_.frozen;
  ExcludeAtOnce(i);
}

void SpeedIntegrity::WheelStepped(Wheel wheel) {
  ExcludeAtOnce(static_cast<int>(wheel));
  ++counters_.wheel_steps;
}

void SpeedIntegrity::WheelDisagreesWithItsAccelerometer(Wheel wheel) {
  const int i = static_cast<int>(wheel);
  if (!excluded_[i]) ++counters_.gravity;
  ExcludeAtOnce(i);
}

bool SpeedIntegrity::AddWheel(TimeNs t_ns, Wheel wheel, double v_mps, double raw_v_mps, double yaw_rate_mag_radps) {
  const int i = static_cast<int>(wheel);
  WheelState& w = wheels_[i];
  if (w.t_ns && t_ns <= *w.t_ns) return !excluded_[i];
  if (w.t_ns && w.present) {
    // A speed that steps faster than a car can accelerate (or a locked wheel decelerate) is not a
    // wheel any more: a stream that changed its source, a sensor that reads 0. A step in the yaw
    // rate its x/y axes see moves it by up to (b / 2) of that step.
    const double dt = Seconds(t_ns, *w.t_ns);
    const double yaw_step = 0.5 * options_.track_m * std::abs(yaw_rate_mag_radps - w.yaw_mag_radps);
    if (dt <= 0.2 && std::abs(raw_v_mps - w.raw_v_mps) > options_.max_wheel_accel_mps2 * dt + 0.05 + yaw_step) {
      ExcludeAtOnce(i);
      ++counters_.wheel_steps;
      if (raw_v_mps * w.raw_v_mps < 0.0 && std::min(std::abs(raw_v_mps), std::abs(w.raw_v_mps)) > 0.5) {
        sign_doubt_[i] = w.raw_v_mps > 0.0 ? 1 : -1;
        wheel_sign_epochs_[i] = 0;
      }
    }
  }
  if (sign_doubt_[i] != 0 && std::abs(raw_v_mps) > 0.5 && (raw_v_mps > 0.0) == (sign_doubt_[i] > 0)) sign_doubt_[i] = 0;
  w.t_ns = t_ns;
  w.v_mps = v_mps;
  w.raw_v_mps = raw_v_mps;
  w.yaw_mag_radps = yaw_rate_mag_radps;
  w.present = true;
  w.history.Add(t_ns, v_mps);
  w.yaw_history.Add(t_ns, yaw_rate_mag_radps);
  const WheelState& o = wheels_[1 - i];
  if (o.present && o.t_ns && Seconds(t_ns, *o.t_ns) <= kPairLifeLrS) {
    // (LR): the wheels' difference against the yaw rate their x/y axes see, by the wheel whose
    // axes explain it best.
    const double diff = std::abs(wheels_[1].v_mps - wheels_[0].v_mps);
    const double b = options_.track_m;
    const double resid = std::min(std::abs(diff - b * w.yaw_mag_radps), std::abs(diff - b * o.yaw_mag_radps));
    lr_residual_mps_ = resid;
    lr_residual_t_ns_ = t_ns;
    const double v_mean = 0.5 * (std::abs(w.v_mps) + std::abs(o.v_mps));
    // A disagreement counts once it has lasted lr_persist_s: a step in the yaw rate reaches the
    // wheels' speeds and their x/y axes a sample or two apart.
    if (resid <= WheelMargin(v_mean)) {
      lr_disagree_since_.reset();
      pair(kL, kR) = Pair::kAgree;
    } else {
      if (!lr_disagree_since_) lr_disagree_since_ = t_ns;
      pair(kL, kR) = Seconds(t_ns, *lr_disagree_since_) >= options_.lr_persist_s ? Pair::kDisagree : Pair::kUnknown;
    }
    pair_t_ns_[kL * kSources + kR] = t_ns;
  }
  Evaluate(t_ns);
  return !excluded_[i];
}

double SpeedIntegrity::wheel_residual_mps(TimeNs now_ns) const {
  if (excluded_[kL] || excluded_[kR] || Seconds(now_ns, lr_residual_t_ns_) > kPairLifeLrS) return 0.0;
  return lr_residual_mps_;
}

void SpeedIntegrity::DropWheel(Wheel wheel) { wheels_[static_cast<int>(wheel)].present = false; }

bool SpeedIntegrity::AddSpeedometer(TimeNs t_ns, double speed_kph, double k, double k_std, double delay_s) {
  if (!std::isfinite(speed_kph) || speed_kph < 0.0) return false;
  speedometer_t_ns_ = t_ns;
  const double q = std::round(speed_kph);
  if (last_reading_ && t_ns > last_reading_->first && Seconds(t_ns, last_reading_->first) <= 0.5) {
    // The speedometer's own step check: a reading that jumps further than a car accelerates (plus
    // a step of its resolution) is not a speedometer (a forged or corrupt stream).
    const double dt = Seconds(t_ns, last_reading_->first);
    if (std::abs(q - last_reading_->second) > options_.max_wheel_accel_mps2 * dt / kKphToMps + 1.5) {
      ExcludeAtOnce(kS);
      ++counters_.speedometer_steps;
    }
  }
  last_reading_ = {t_ns, q};
  speedometer_history_.Add(t_ns, q);
  const SpeedInterval in = ReadingInterval(q, options_.rounding);
  const double m = options_.speedometer_margin_kph * kKphToMps;
  const double lo = in.lo_mps - m, hi = in.hi_mps + m;
  // k anywhere within its calibrated range, itself within what a speedometer and tyre can make.
  const double k_min = 1.0 - options_.max_scale_error, k_max = 1.0 + options_.max_scale_error;
  double k_lo = std::max(k_min, k - 3.0 * k_std - 0.005), k_hi = std::min(k_max, k + 3.0 * k_std + 0.005);
  if (k_lo > k_hi) k_lo = k_min, k_hi = k_max;
  const double c = 0.5 * options_.track_m * YawMag();
  const TimeNs t_seen = t_ns - static_cast<TimeNs>(std::max(0.0, delay_s) * 1e9);
  for (int i = 0; i < 2; ++i) {
    const WheelState& w = wheels_[i];
    if (!w.present) continue;
    const auto v = w.history.At(t_seen);
    if (!v) continue;
    // What the wheel says the speedometer could show, its timing blurred by 30 ms either side.
    const auto v_before = w.history.At(t_seen - 30'000'000), v_after = w.history.At(t_seen + 30'000'000);
    const double blur = v_before && v_after ? std::abs(*v_after - *v_before) : 0.0;
    const double s_lo = k_lo * std::max(0.0, std::abs(*v) - c - blur - WheelMargin(*v));
    const double s_hi = k_hi * (std::abs(*v) + c + blur + WheelMargin(*v));
    pair(i, kS) = s_hi >= lo && s_lo <= hi ? Pair::kAgree : Pair::kDisagree;
    pair_t_ns_[i * kSources + kS] = t_ns;
  }
  last_reading_lo_mps_ = lo;
  last_reading_hi_mps_ = hi;
  last_k_lo_ = k_lo;
  last_k_hi_ = k_hi;
  Evaluate(t_ns);
  return !excluded_[kS];
}

void SpeedIntegrity::AddHeading(const HeadingMeasurement& h) { heading_ = h; }

void SpeedIntegrity::AddGnssSpeed(const GnssVelocity& g) {
  if (!std::isfinite(g.speed_mps) || !std::isfinite(g.speed_acc_mps) || g.speed_mps < 0.0) return;
  gnss_t_ns_ = g.t_ns;
  const double m = options_.gnss_margin_mps + 3.0 * g.speed_acc_mps;
  const double c = 0.5 * options_.track_m * YawMag();
  // The sign: the velocity's course against the compass heading (forward or reverse).
  int sign = 0;
  if (heading_ && std::isfinite(g.course_rad) && Seconds(g.t_ns, heading_->t_ns) <= 0.25 &&
      g.speed_mps >= options_.sign_min_speed_mps) {
    const double cosine = std::cos(g.course_rad - heading_->yaw_rad);
    if (std::abs(cosine) > 0.7) sign = cosine > 0.0 ? 1 : -1;
  }
  int wrong = 0, right = 0;
  for (int i = 0; i < 2; ++i) {
    const WheelState& w = wheels_[i];
    if (!w.present) continue;
    const auto v = w.history.At(g.t_ns);
    if (!v) continue;
    bool agree = std::abs(std::abs(*v) - g.speed_mps) <= m + c + WheelMargin(*v);
    wheel_sign_[i] = 0;
    if (sign != 0 && std::abs(*v) > 0.5) {
      // Signed: a wheel going the other way disagrees whatever its magnitude.
      wheel_sign_[i] = (*v > 0.0) == (sign > 0) ? 1 : -1;
      wheel_sign_epochs_[i] = wheel_sign_[i] > 0 ? wheel_sign_epochs_[i] + 1 : 0;
      if (wheel_sign_epochs_[i] >= options_.sign_epochs) sign_doubt_[i] = 0;
      ++(wheel_sign_[i] > 0 ? right : wrong);
      agree = agree && wheel_sign_[i] > 0;
    }
    pair(i, kG) = agree ? Pair::kAgree : Pair::kDisagree;
    pair_t_ns_[i * kSources + kG] = g.t_ns;
  }
  last_gnss_mps_ = g.speed_mps;
  if (sign != 0) signed_gnss_seen_ = true;
  if (wrong > 0 && right == 0) {
    ++wrong_sign_epochs_;
    sign_confirmations_ = 0;
  } else if (right > 0 && wrong == 0) {
    wrong_sign_epochs_ = 0;
    ++sign_confirmations_;
  }
  if (wrong_sign_epochs_ >= options_.sign_epochs && !sign_excluded_) {
    sign_excluded_ = true;
    ++counters_.sign_faults;
  } else if (sign_excluded_ && sign_confirmations_ >= 2 * options_.sign_epochs) {
    sign_excluded_ = false;
  }
  if (speedometer_t_ns_ && Seconds(g.t_ns, *speedometer_t_ns_) <= kSpeedometerFreshS) {
    // (SG): the GNSS speed through k inside the last reading's interval.
    const double s_lo = last_k_lo_ * std::max(0.0, g.speed_mps - m), s_hi = last_k_hi_ * (g.speed_mps + m);
    pair(kS, kG) = s_hi >= last_reading_lo_mps_ && s_lo <= last_reading_hi_mps_ ? Pair::kAgree : Pair::kDisagree;
    pair_t_ns_[kS * kSources + kG] = g.t_ns;
  }
  Evaluate(g.t_ns);
}

void SpeedIntegrity::AddCommand(const AccelerationCommand& c) {
  if (!std::isfinite(c.accel_mps2) || (command_t_ns_ && c.t_ns <= *command_t_ns_)) return;
  if (command_t_ns_) {
    const double dt = Seconds(c.t_ns, *command_t_ns_);
    if (dt > kCommandFreshS) command_followed_since_.reset();  // a silence breaks the window
    command_integral_mps_ += command_accel_mps2_ * dt;          // each command holds until the next
  }
  command_t_ns_ = c.t_ns;
  command_accel_mps2_ = c.accel_mps2;
  command_integral_.Add(c.t_ns, command_integral_mps_);
  if (!c.followed) {
    command_followed_since_.reset();
    Evaluate(c.t_ns);
    return;
  }
  if (!command_followed_since_) command_followed_since_ = c.t_ns;
  const double window_s = options_.command_window_s;
  if (Seconds(c.t_ns, *command_followed_since_) < window_s + options_.command_delay_s) return;
  auto ns = [](double s) { return static_cast<TimeNs>(std::llround(s * 1e9)); };
  const TimeNs t1 = c.t_ns, t0 = t1 - ns(window_s);
  const auto i1 = command_integral_.At(t1 - ns(options_.command_delay_s));
  const auto i0 = command_integral_.At(t0 - ns(options_.command_delay_s));
  if (!i1 || !i0) return;
  const double dv_command = *i1 - *i0;  // the change the command asks for over the window
  const double margin = options_.command_margin_mps2 * window_s;
  const double v_min = options_.command_min_speed_mps;
  bool compared = false;
  for (int i = 0; i < 2; ++i) {
    const WheelState& w = wheels_[i];
    if (!w.present) continue;
    const auto v1 = w.history.At(t1), v0 = w.history.At(t0);
    const auto y1 = w.yaw_history.At(t1), y0 = w.yaw_history.At(t0);
    if (!v1 || !v0 || !y1 || !y0) continue;
    // Forward only (the command's sign in reverse is the DBW kit's business).
    if (*v1 < v_min || *v0 < v_min) continue;
    const double yaw_change = 0.5 * options_.track_m * (*y1 + *y0);  // the (b/2) w part may have come or gone
    const bool agree = std::abs((*v1 - *v0) - dv_command) <= margin + yaw_change + WheelMargin(*v1);
    pair(i, kC) = agree ? Pair::kAgree : Pair::kDisagree;
    pair_t_ns_[i * kSources + kC] = t1;
    compared = true;
  }
  if (speedometer_t_ns_ && Seconds(t1, *speedometer_t_ns_) <= kSpeedometerFreshS) {
    // The readings lag the car by the speedometer's delay as the car lags the command: both are
    // within the command's margin at the accelerations a car makes.
    const auto q1 = speedometer_history_.At(t1), q0 = speedometer_history_.At(t0);
    if (q1 && q0 && *q1 * kKphToMps >= v_min && *q0 * kKphToMps >= v_min) {
      const double dv = (*q1 - *q0) * kKphToMps / last_k_lo_;
      const double step = 1.0 * kKphToMps / last_k_lo_;  // each end within a step of its resolution
      const bool agree = std::abs(dv - dv_command) <= margin + step;
      pair(kS, kC) = agree ? Pair::kAgree : Pair::kDisagree;
      pair_t_ns_[kS * kSources + kC] = t1;
      compared = true;
    }
  }
  if (compared) ++counters_.command_checks;
  Evaluate(t1);
}

void SpeedIntegrity::Evaluate(TimeNs t_ns) {
  ++counters_.evaluations;
  for (int i = 0; i < 2; ++i) {
    WheelState& w = wheels_[i];
    if (w.present && (!w.t_ns || Seconds(t_ns, *w.t_ns) > kWheelFreshS)) w.present = false;
    present_[i] = w.present;
  }
  present_[kS] = speedometer_t_ns_ && Seconds(t_ns, *speedometer_t_ns_) <= kSpeedometerFreshS;
  present_[kG] = gnss_t_ns_ && Seconds(t_ns, *gnss_t_ns_) <= kGnssFreshS;
  present_[kC] = command_followed_since_ && command_t_ns_ && Seconds(t_ns, *command_t_ns_) <= kCommandFreshS &&
                 Seconds(t_ns, *command_followed_since_) >= options_.command_window_s + options_.command_delay_s;
  // Verdicts expire: a pair not compared lately says nothing.
  for (int a = 0; a < kSources; ++a) {
    for (int b = a + 1; b < kSources; ++b) {
      const double life = (a == kL && b == kR) ? kPairLifeLrS
                          : b == kC           ? kPairLifeCommandS
                          : b == kG           ? kPairLifeGnssS
                                              : kPairLifeSpeedometerS;
      if (pair(a, b) != Pair::kUnknown && Seconds(t_ns, pair_t_ns_[a * kSources + b]) > life) pair(a, b) = Pair::kUnknown;
    }
  }
  // The largest sets of present sources that agree pairwise; keep what is in all of them.
  size_t best = 0;
  unsigned kept = 0, any = 0;  // in all largest sets, in some
  // A source out by its own check (a step, a frozen gyro, its accelerometer) or outvoted does not
  // vote: it cannot tie with the source it disagrees with (a stuck speedometer, outvoted while the
  // command showed the car braking, would tie with the wheel again once the car cruises).
  unsigned present_mask = 0, out_mask = 0;
  for (int s = 0; s < kSources; ++s) {
    present_mask |= present_[s] ? 1u << s : 0u;
    out_mask |= present_[s] && excluded_[s] && !ambiguous_[s] ? 1u << s : 0u;
  }
  // But with no source left to carry the speed among the voters (every wheel and the speedometer
  // out: a clock step, forged frames), all present vote, or none could ever come back.
  constexpr unsigned kCarriers = (1u << kL) | (1u << kR) | (1u << kS);
  if ((present_mask & ~out_mask & kCarriers) == 0) out_mask = 0;
  const unsigned vote_mask = present_mask & ~out_mask;
  for (unsigned set = vote_mask;; set = (set - 1) & vote_mask) {
    bool consistent = true;
    for (int a = 0; a < kSources && consistent; ++a) {
      for (int b = a + 1; b < kSources && consistent; ++b) {
        if ((set >> a & 1u) && (set >> b & 1u) && pair(a, b) == Pair::kDisagree) consistent = false;
      }
    }
    if (consistent) {
      const size_t n = static_cast<size_t>(__builtin_popcount(set));
      if (n > best) {
        best = n;
        kept = any = set;
      } else if (n == best) {
        kept &= set;
        any |= set;
      }
    }
    if (set == 0) break;
  }
  // A source that does not vote is kept (on its way back) only while it agrees with all kept.
  for (int s = 0; s < kSources; ++s) {
    if (!(out_mask >> s & 1u) || kept == 0) continue;
    bool agrees = true;
    for (int b = 0; b < kSources && agrees; ++b) {
      if ((kept >> b & 1u) && pair(std::min(s, b), std::max(s, b)) == Pair::kDisagree) agrees = false;
    }
    if (agrees) kept |= 1u << s;
  }
  if (sign_excluded_) kept &= ~((1u << kL) | (1u << kR));
  for (int s = 0; s < kSources; ++s) {
    if (!present_[s]) continue;
    if (!(kept >> s & 1u)) {
      if (!excluded_[s]) {
        ++(s == kC ? counters_.command_outvoted : counters_.exclusions);
        ambiguous_[s] = (any >> s & 1u) != 0;
      } else if (!(any >> s & 1u)) {
        ambiguous_[s] = false;  // now outvoted
      }
      excluded_[s] = true;
      agree_since_[s].reset();
    } else if (excluded_[s] && ambiguous_[s] && !(s < 2 && sign_doubt_[s] != 0)) {
      excluded_[s] = false;  // the tie is resolved in its favour
      ambiguous_[s] = false;
    } else if (excluded_[s] && s < 2 && sign_doubt_[s] != 0) {
      agree_since_[s].reset();  // its magnitude agrees, its sign is in doubt
    } else if (excluded_[s]) {
      if (!agree_since_[s]) agree_since_[s] = t_ns;
      if (Seconds(t_ns, *agree_since_[s]) >= options_.recover_s) {
        excluded_[s] = false;
        agree_since_[s].reset();
      }
    }
  }
  const bool carriers_present = present_[kL] || present_[kR] || present_[kS];
  const bool carrier_kept = (present_[kL] && !excluded_[kL]) || (present_[kR] && !excluded_[kR]) ||
                            (present_[kS] && !excluded_[kS]);
  // The command is no speed source: its being outvoted (a hill, a driver's foot) is no fault.
  const unsigned speed_sources = ~(1u << kC);
  const bool all_agree = (kept & speed_sources) == (present_mask & speed_sources) && !excluded_[kL] &&
                         !excluded_[kR] && !excluded_[kS];
  if (fault_ != SpeedFault::kConfiguration) {
    const SpeedFault before = fault_;
    if (carriers_present && !carrier_kept) fault_ = SpeedFault::kNoAgreement;
    else if (sign_excluded_) fault_ = SpeedFault::kWheelSign;
    else if (excluded_[kL] && excluded_[kR]) fault_ = SpeedFault::kBothWheels;
    else if (excluded_[kL]) fault_ = SpeedFault::kLeftWheel;
    else if (excluded_[kR]) fault_ = SpeedFault::kRightWheel;
    else if (excluded_[kS]) fault_ = SpeedFault::kSpeedometer;
    else if (excluded_[kG]) fault_ = SpeedFault::kGnssSpeed;
    else fault_ = SpeedFault::kNone;
    if (fault_ == SpeedFault::kNoAgreement && before != SpeedFault::kNoAgreement) ++counters_.no_agreement;
  }
  bool any_excluded = fault_ != SpeedFault::kNone;
  for (int s = 0; s < kSources; ++s) any_excluded |= s != kC && present_[s] && excluded_[s];
  if (any_excluded) disturbed_ns_ = t_ns;
  StartupCheck(t_ns, all_agree);
  last_eval_ns_ = t_ns;
}

void SpeedIntegrity::ConfigurationFault(const std::string& why) {
  fault_ = SpeedFault::kConfiguration;
  configuration_error_ = why;
}

void SpeedIntegrity::StartupCheck(TimeNs t_ns, bool all_agree) {
  if (startup_verified_ || fault_ == SpeedFault::kConfiguration || !last_eval_ns_) return;
  const double dt = std::clamp(Seconds(t_ns, *last_eval_ns_), 0.0, 0.1);
  double v = 0.0, n = 0.0;
  for (const auto& w : wheels_) {
    if (w.present) v += std::abs(w.v_mps), n += 1.0;
  }
  if (n == 0.0) return;
  v /= n;
  if (v < options_.startup_speed_mps) return;
  // What a wrong configuration looks like, each held for kStartupBadS above the check's speed.
  const WheelState &l = wheels_[kL], &r = wheels_[kR];
  std::string why;
  if (sign_excluded_) {
    why = "the wheels' speed has the other sign than the GNSS course says: left/right wheel frames swapped "
          "(or both wheels.*.axle_sign wrong)?";
  } else if (l.present && r.present && pair(kL, kR) == Pair::kDisagree && l.v_mps * r.v_mps < 0.0 &&
             std::abs(l.v_mps + r.v_mps) < 0.3 * std::abs(l.v_mps - r.v_mps)) {
    const char* side = wheel_sign_[kL] < 0 ? "left" : wheel_sign_[kR] < 0 ? "right" : nullptr;
    why = side ? std::string("the wheels turn opposite ways: wheels.") + side + ".axle_sign wrong?"
               : "the wheels turn opposite ways: wheels.left.axle_sign or wheels.right.axle_sign wrong?";
  } else if (l.present && r.present && pair(kL, kR) == Pair::kAgree &&
             ((pair(kL, kS) == Pair::kDisagree && pair(kR, kS) == Pair::kDisagree) ||
              (pair(kL, kG) == Pair::kDisagree && pair(kR, kG) == Pair::kDisagree))) {
    // Both wheels against the speedometer (its interval's middle through k = 1) or the GNSS: the
    // radius is off by the ratio.
    const bool by_speedometer = pair(kL, kS) == Pair::kDisagree && pair(kR, kS) == Pair::kDisagree;
    const double ref = by_speedometer ? 0.5 * (last_reading_lo_mps_ + last_reading_hi_mps_) : last_gnss_mps_;
    char buf[200];
    if (ref > 0.3) {
      std::snprintf(buf, sizeof(buf), "the wheels read %.0f %% %s than the %s: radius %.0f %% off, config for another "
                    "vehicle?", std::abs(v / ref - 1.0) * 100.0, v > ref ? "more" : "less",
                    by_speedometer ? "speedometer" : "GNSS speed", std::abs(v / ref - 1.0) * 100.0);
    } else {
      std::snprintf(buf, sizeof(buf), "the wheels say %.1f m/s, the %s about 0: radius off, config for another "
                    "vehicle?", v, by_speedometer ? "speedometer" : "GNSS speed");
    }
    why = buf;
  }
  if (!why.empty()) {
    startup_bad_s_ += dt;
    if (startup_bad_s_ >= kStartupBadS) ConfigurationFault(why);
    return;
  }
  if (!all_agree) return;
  startup_moving_s_ += dt;
  const bool sign_ok = sign_confirmations_ >= options_.sign_epochs || (!signed_gnss_seen_ && startup_moving_s_ >= kStartupNoSignS);
  if (startup_moving_s_ >= options_.startup_moving_s && sign_ok) startup_verified_ = true;
}

}  // namespace rimodo::estimator
