// Redundancy checks on the sources of the speed (issue 16): which of the left wheel, the right
// wheel, the speedometer and the GNSS Doppler speed may be believed, and whether the published
// speed may be VALID at all. Beyond the paper, which trusts its sensors.
//
// Sources and what each says of the car's speed v at the centre of the rear axle:
//   L, R: a wheel's speed v_w = v -+ (b / 2) w (w the yaw rate), signed;
//   S:    the speedometer reading q: k |v(t - d)| in I(q) (speedometer_model.h), unsigned;
//   G:    the GNSS Doppler speed |v| (+- its s_acc), signed when the compass is fresh: the velocity's
//         course against the heading says forward or reverse;
//   C:    the drive-by-wire command's acceleration a_c while the car follows it: the change of v
//         over a window, v(t) - v(t - W) ~ integral of a_c over [t - W - d, t - d] (d its lag).
// Pairwise agreement, each with its own margin:
//   (LR)  | |v_r - v_l| - b |w_xy| | <= m_abs + m_rel |v|, |w_xy| the yaw rate the wheel gyros'
//         x/y axes see (either wheel's: the one that explains the difference best, so that one bad
//         wheel cannot hide behind its own axes);
//   (wS)  k |v_w(t - d) -+ (b/2) w_xy| within I(q) widened by the margin, for any k in its range;
//   (wG)  |v_w(t_g) -+ (b/2) w_xy| within |v_g| +- (margin + 3 s_acc);
//   (SG)  the GNSS speed through k inside I(q) widened by both margins;
//   (wC)  |(v_w(t) - v_w(t - W)) - integral of a_c| <= command_margin_mps2 W + the wheel's margin
//         and the change of its (b/2) w_xy; (SC) the same for the speedometer, plus a step of
//         its resolution. C carries no speed: it only breaks ties (one wheel left against the
//         speedometer: which one moves as commanded), and an outvoted C is no speed fault (the car
//         on a hill, a driver's foot).
// A wheel whose speed steps faster than any car accelerates is out at once (a frame stream that
// changed its source: a swap, a gyro reading 0).
// Voting: the largest sets of sources that all agree pairwise are found (four sources: sixteen
// subsets); a source in every largest set is kept, the others are excluded at once and come back
// only after agreeing for `recover_s`. With two or more sources present and none kept that can
// carry the speed (a wheel or the speedometer), nothing agrees: kNoAgreement, VALID=0.
// Sign: with a signed GNSS speed, wheels whose speed has the other sign for `sign_epochs` epochs
// in a row are excluded (kWheelSign): the speedometer is blind to it.
// Start-up check (the configuration against the data): before the first `startup_moving_s` above
// `startup_speed_mps` with all present sources agreeing (and the sign confirmed when a signed
// GNSS speed exists), a disagreement that names a configuration error is a fault that stays:
// "left/right wheel frames swapped?", "wheels.left.axle_sign wrong?", "radius 70 % off: config
// for another vehicle?".
// Time is the measurements'; nothing here reads a clock.
#pragma once

#include <array>
#include <cstdint>
#include <optional>
#include <string>

#include "common/expected.h"
#include "estimator/measurements.h"
#include "estimator/speedometer_model.h"

namespace rimodo::estimator {

// What the integrity checks found, most severe last (RIMODO_STATUS FAULT).
enum class SpeedFault : uint8_t {
  kNone = 0,
  kLeftWheel = 1,        // the left wheel disagrees with the others: excluded
  kRightWheel = 2,
  kBothWheels = 3,       // both wheels disagree with the speedometer and GNSS: excluded
  kSpeedometer = 4,      // the speedometer disagrees with the wheels: excluded
  kGnssSpeed = 5,        // the GNSS speed disagrees: not used for the checks
  kWheelSign = 6,        // the wheels' sign disagrees with the GNSS course
  kNoAgreement = 7,      // no two sources agree: VALID=0
  kConfiguration = 8,    // the start-up check found the configuration wrong for this car: VALID=0
};
const char* ToString(SpeedFault fault);

class SpeedIntegrity {
 public:
  struct Options {
    double track_m = 0.555;                // from vehicle.track_m
    // Clean simulated drives (husky-loop, e2o-urban, long-cruise): the LR residual stays <= 0.07 m/s
    // but for 15 ms after a step in the yaw rate; on the real WID drives 0.08 + 1 % excluded a
    // wheel 7 and 20 times (trial02, trial04), 0.12 + 2 % once and twice.
    double wheel_margin_mps = 0.12;        // [integrity] wheel_margin_mps (LR, wS, wG)
    double wheel_margin_rel = 0.02;        // [integrity] wheel_margin_rel, of |v|
    double lr_persist_s = 0.025;           // [integrity] lr_persist_s: how long an LR disagreement lasts to count
    double speedometer_margin_kph = 1.5;   // [integrity] speedometer_margin_kph, beyond the interval
    double gnss_margin_mps = 0.3;          // [integrity] gnss_margin_mps, plus 3 s_acc
    double max_wheel_accel_mps2 = 40.0;    // [integrity] max_wheel_accel_mps2: faster is a step, not a car
    double max_scale_error = 0.10;         // the speedometer's k within 1 +- this (fusion.max_scale_error)
    double recover_s = 2.0;                // [integrity] recover_s
    // The calibrations (the x/y spin leak, the left/right ratio, the speedometer's k and delay, the
    // radius scale from the GNSS speed) learn only after this long with every source agreeing: a
    // fault's values, even the few that passed the vote, would stay in them long after it ended
    // (forged payloads on e2o: the x/y leak fit learned them, and the ratio then drifted 0.8 %).
    double calibration_quiet_s = 5.0;      // [integrity] calibration_quiet_s
    // The result's own plausibility: a speed whose std is wider than this says nothing a controller
    // can use: not VALID (forged payloads on e2o, in the 30 ms before the vote had them: 61 m/s
    // with VALID=1 at a std of 6.55 m/s, the field's end). The acceleration is no such test: the
    // estimate reads 20 m/s^2 for a sample at a step of the yaw rate (clean e2o) or a bump (WID).
    double max_valid_std_mps = 2.0;        // [integrity] max_valid_std_mps
    // A moving wheel's gyro whose three axes repeat exactly for this many samples in a row is
    // frozen (a stuck sensor, gateway or buffer), not a wheel: the simulated gyros repeat at most 6
    // times, the WID car's twice (both while standing, where no check is made).
    int frozen_samples = 20;               // [integrity] frozen_samples
    // A wheel's gyro whose rim accelerometer's gravity turns otherwise, with no agreeing verdict
    // for this long, is excluded (estimator/gravity_phase_check.h).
    double gravity_persist_s = 0.3;        // [integrity] gravity_persist_s
    // The commanded acceleration (C): the window, its lag behind the command (actuator and
    // powertrain: the simulated car's 0.1 s delay and its response), and the margin for what the
    // command does not know (a grade: 1.5 m/s^2 is 15 %, the drag, the controller's model).
    double command_window_s = 1.0;         // [integrity] command_window_s
    double command_delay_s = 0.3;          // [integrity] command_delay_s
    double command_margin_mps2 = 1.5;      // [integrity] command_margin_mps2
    double command_min_speed_mps = 2.0;    // below, a stopping car cannot follow a braking command
    int sign_epochs = 2;                   // GNSS epochs of the other sign that exclude the wheels
    double sign_min_speed_mps = 1.5;       // GNSS speed above which its sign is believed
    double startup_speed_mps = 2.0;        // the start-up check's speed
    double startup_moving_s = 3.0;         // ... and how long above it with all agreeing
    SpeedometerRounding rounding = SpeedometerRounding::kTruncate;
    Status Check() const;
  };

  explicit SpeedIntegrity(const Options& options);

  // A wheel's speed (the configured radius, its scale and left/right correction applied), the same
  // at the configured radius alone (for the step check: the corrections move in steps of their
  // own), and the yaw-rate magnitude its x/y axes see. Returns whether the wheel may be used now.
  bool AddWheel(TimeNs t_ns, Wheel wheel, double v_mps, double raw_v_mps, double yaw_rate_mag_radps);
  // The wheel is saturated or lost: not a source until it speaks again.
  void DropWheel(Wheel wheel);
  // The wheel's gyro stream is frozen (its owner counts the repeats): excluded at once, back after
  // agreeing for recover_s once it moves again.
  void WheelFrozen(Wheel wheel);
  // The wheel's gyro does not turn as its rim accelerometer's gravity does: excluded at once, as
  // frozen.
  void WheelDisagreesWithItsAccelerometer(Wheel wheel);
  // The wheel stepped into saturation faster than a car accelerates (its owner sees the
  // saturated samples this class does not): excluded at once, as a step.
  void WheelStepped(Wheel wheel);
  // A speedometer reading, with the calibration the fusion holds (k, its std, the delay). Returns
  // whether the fusion may take it.
  bool AddSpeedometer(TimeNs t_ns, double speed_kph, double k, double k_std, double delay_s);
  void AddGnssSpeed(const GnssVelocity& v);
  void AddHeading(const HeadingMeasurement& h);
  void AddCommand(const AccelerationCommand& c);

  bool wheel_ok(Wheel wheel) const { return !excluded_[static_cast<int>(wheel)]; }
  bool speedometer_ok() const { return !excluded_[kS]; }
  // The commanded acceleration is followed (long enough for a window) and agrees with what is kept.
  bool command_ok() const { return present_[kC] && !excluded_[kC]; }
  // The published speed may be VALID (no fault that takes it away).
  // Before the start-up check has passed, both wheels or the speedometer excluded may as well be
  // the configuration's fault (a radius, an axle_sign): not trusted then. One wheel out while the
  // other agrees with the speedometer is no configuration's shape.
  bool speed_trusted() const {
    return fault_ != SpeedFault::kNoAgreement && fault_ != SpeedFault::kConfiguration &&
           fault_ != SpeedFault::kWheelSign &&
           (startup_verified_ || (fault_ != SpeedFault::kBothWheels && fault_ != SpeedFault::kSpeedometer));
  }
  // How far the two wheels are from agreeing (| |v_r - v_l| - b |w_xy| |, 0 unless both are fresh
  // and in use): half of it is what their mean may be off by, so the published std holds it.
  double wheel_residual_mps(TimeNs now_ns) const;
  SpeedFault fault() const { return fault_; }
  // The calibrations may learn from the sources now: no fault, nothing excluded, and none for the
  // last calibration_quiet_s (a saturated or lost wheel is no fault: it is simply not a source).
  bool calibration_ok(TimeNs t_ns) const {
    return fault_ == SpeedFault::kNone &&
           (!disturbed_ns_ || t_ns - *disturbed_ns_ >= static_cast<TimeNs>(options_.calibration_quiet_s * 1e9));
  }
  // The start-up check: passed, and, if it failed, why (a sentence naming the likely cause).
  bool startup_verified() const { return startup_verified_; }
  const std::string& configuration_error() const { return configuration_error_; }
  struct Counters {
    uint64_t evaluations = 0, exclusions = 0, wheel_steps = 0, frozen = 0, gravity = 0, speedometer_steps = 0, sign_faults = 0, no_agreement = 0;
    uint64_t command_checks = 0;    // commands compared with a source's change of speed
    uint64_t command_outvoted = 0;  // the car did not move as commanded while the others agreed (not in exclusions)
  };
  const Counters& counters() const { return counters_; }

 private:
  enum Source { kL = 0, kR = 1, kS = 2, kG = 3, kC = 4, kSources = 5 };
  enum class Pair : uint8_t { kUnknown, kAgree, kDisagree };
  struct History {
    std::array<std::pair<TimeNs, double>, 256> v{};  // (t, v) every >= 5 ms: >= 1.28 s
    size_t size = 0, head = 0;
    void Add(TimeNs t, double v_mps);
    std::optional<double> At(TimeNs t) const;  // linear between samples; nullopt outside
  };
  struct WheelState {
    std::optional<TimeNs> t_ns;
    double v_mps = 0.0, raw_v_mps = 0.0, yaw_mag_radps = 0.0;
    bool present = false;
    History history;
    History yaw_history;  // yaw_mag_radps, for the command's window
  };
  Pair& pair(int a, int b) { return pairs_[a < b ? a * kSources + b : b * kSources + a]; }
  Pair pair(int a, int b) const { return pairs_[a < b ? a * kSources + b : b * kSources + a]; }
  double WheelMargin(double v_mps) const { return options_.wheel_margin_mps + options_.wheel_margin_rel * std::abs(v_mps); }
  double YawMag() const;
  void Evaluate(TimeNs t_ns);
  void StartupCheck(TimeNs t_ns, bool all_agree);
  // A source out now, whatever the vote says (a step, a frozen gyro); back after agreeing recover_s.
  void ExcludeAtOnce(int source);
  void ConfigurationFault(const std::string& why);

  Options options_;
  std::array<WheelState, 2> wheels_;
  std::array<bool, kSources> present_{};
  std::array<bool, kSources> excluded_{};
  // Out only because the vote was a tie (it is in some largest agreeing set, not all): back as soon
  // as the vote keeps it; a source in no largest set was outvoted and waits recover_s.
  std::array<bool, kSources> ambiguous_{};
  std::array<std::optional<TimeNs>, kSources> agree_since_;  // for the way back
  std::array<Pair, kSources * kSources> pairs_{};
  std::array<TimeNs, kSources * kSources> pair_t_ns_{};
  std::optional<TimeNs> speedometer_t_ns_, gnss_t_ns_;
  History speedometer_history_;  // the readings (km/h) at their stamps
  // The command: its integral (m/s) at each command's stamp, the last one, and since when it is
  // followed without a break.
  History command_integral_;
  std::optional<TimeNs> command_t_ns_, command_followed_since_;
  double command_accel_mps2_ = 0.0, command_integral_mps_ = 0.0;
  std::optional<HeadingMeasurement> heading_;
  int wrong_sign_epochs_ = 0;
  // A wheel whose speed stepped to the other sign (a swap, a flipped sensor) stays out until its
  // sign is back or a signed GNSS speed confirms the new one: the speedometer cannot tell.
  std::array<int, 2> sign_doubt_{0, 0};   // the sign before the step; 0: no doubt
  std::array<int, 2> wheel_sign_epochs_{0, 0};  // signed GNSS epochs in a row that confirm the wheel's sign
  bool sign_excluded_ = false;
  int sign_confirmations_ = 0;
  std::array<int, 2> wheel_sign_{0, 0};  // each wheel's sign against the last signed GNSS epoch: +1 same, -1 other
  double last_reading_lo_mps_ = 0.0, last_reading_hi_mps_ = 0.0, last_k_lo_ = 1.0, last_k_hi_ = 1.0;
  double last_gnss_mps_ = 0.0;
  double startup_bad_s_ = 0.0;
  bool signed_gnss_seen_ = false;
  double startup_moving_s_ = 0.0;
  std::optional<TimeNs> last_eval_ns_;
  std::optional<TimeNs> disturbed_ns_;  // the last evaluation with a fault or a source excluded
  std::optional<TimeNs> lr_disagree_since_;
  double lr_residual_mps_ = 0.0;
  TimeNs lr_residual_t_ns_ = 0;
  std::optional<std::pair<TimeNs, double>> last_reading_;  // for the speedometer's own step check
  bool startup_verified_ = false;
  std::string configuration_error_;
  SpeedFault fault_ = SpeedFault::kNone;
  Counters counters_;
};

}  // namespace rimodo::estimator
