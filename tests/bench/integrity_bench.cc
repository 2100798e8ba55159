// Integrity benchmark (make bench-integrity; issue 16): every fault of the injector
// (sim/fault_injector.h) on husky-loop, e2o-urban and long-cruise over 3 seeds, each drive simulated
// in process, the fault injected, the log replayed through the daemon's pipeline in process (as
// `rimodo replay` does) and RIMODO_SPEED scored against the truth. Prints a markdown table; with
// --check exits 1 if a target of the issue is missed (0 otherwise, whatever the table says);
// --check-safety only if a safety target is: a misleading speed frame or pose, a false alarm or
// less than 99.9 % availability on a clean drive, or a run that failed (make test runs it on one
// seed of e2o-urban: the detection times are the bench's to print, not a test's).
//
// Each run: the fault at --onset-s (20 s after the log's first frame: the Husky cruises at 1.5 m/s
// there, the e2o drives at 15-30 km/h), lasting --duration-s (10 s) unless the kind is one-shot. The
// configs are the ones a user would write: deploy/rimodo.toml for the Husky, tests/bench/e2o.toml
// for the e2o scenarios. A frame is scored at the time it was on the bus (the time of the input that
// made it due; for clock-step and future-stamp not its stamp, which is what the fault falsifies)
// against truth.csv's speed interpolated there. Where the bus is silent for longer than
// max_output_delay_ms, the daemon's timer is played (a replay has none): outputs go on.
//
// Definitions (per run; a row pools the seeds):
//   alarm        any of: RIMODO_SPEED VALID=0; RIMODO_STATUS STATE other than running (but degraded
//                with SPEED_FAULT none within 1.5 s of an input gyro sample flagged SATURATED: the
//                gyro's range, not a fault); a HEALTH_*
//                stale or invalid; WHEELS_DISAGREE or SPEEDO_DISAGREE set; DROPPED_FRAMES rising
//   detected     the first output frame from the first input frame the fault changed (not before
//                onset; a GNSS fault during one of the simulated receiver's own outages changes
//                nothing until it speaks again) to 1 s after the fault's end (for one-shot kinds
//                10 s + 1 s; the config fault: to the log's end) that raises an alarm the last frame
//                before it did not have (a fault on the receiver that finds its HEALTH_* already
//                stale is flagged: those count though the frame before had them); unless the fault hits the receiver (gnss, compass,
//                inputs), HEALTH_GNSS, HEALTH_HEADING and a degraded STATE while one of them is not
//                ok do not count (the simulated receiver has real outages). "detected after" is its
//                time minus that first changed frame's (the row shows the seeds' p95 by nearest rank, "never" if a
//                seed never detected it, and what raised the alarm first)
//   misleading   RIMODO_SPEED with VALID=1 and |SPEED_MPS - truth| > max(3 SPEED_STD_MPS, 0.05 m/s),
//                counted from onset + 0.3 s to the log's end
//   max |error|  the largest |SPEED_MPS - truth| while VALID=1, from onset to the log's end
//   availability the share of RIMODO_SPEED frames with VALID=1 from onset for the fault's duration
//                (10 s for one-shot kinds)
//   clean rows   no fault: from initialisation (the first VALID=1 frame with STATE running) on,
//                false alarms = alarms raised (but the receiver's, as above), misleading frames,
//                availability
//   config row   the e2o-urban drive replayed with the Husky's config (deploy/rimodo.toml: radius
//                0.165 m for 0.28 m, track 0.555 m for 1.3 m); onset = when the car first moves
//   gradual kinds gyro-drift, speedo-scale, speedo-stuck, yaw-rate-stuck and yaw-rate-drift:
//                "detected after" counts from when
//                their error first exceeds the checks' minimal detectable error (ObservableAfter;
//                an alarm before counts as 0 s); a run that stays below it owes no detection
//                (shown as "-"), its misleading frames count as any run's
// Targets (--check): 0 misleading frames in every row; detection p95 <= 0.3 s where the car moves at
// >= 2 m/s at onset (not husky-loop, which cruises at 1.5 m/s), for every kind but compass-stuck (a
// stuck compass cannot be told from a straight road until the car turns, and it does not touch the
// speed); clean drives: no false alarm and VALID=1 on >= 99.9 % of the frames after initialisation;
// the pose: no RIMODO_POSE with VALID=1 whose x or y error exceeds max(3 std, 0.1 m) (RIMODO_POSE_STD),
// scored as the speed is (from onset + 0.3 s; clean: from initialisation).
#include <CLI/CLI.hpp>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <deque>
#include <filesystem>
#include <limits>
#include <map>
#include <mutex>
#include <optional>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "can/candump_log.h"
#include "can/message_codec.h"
#include "estimator/odometry_estimator.h"
#include "service/node/config.h"
#include "service/node/databases.h"
#include "service/node/pipeline.h"
#include "service/tools/truth.h"
#include "sim/fault_injector.h"
#include "sim/recording.h"
#include "sim/scenario.h"

using namespace rimodo;

namespace {

constexpr double kGraceS = 0.3;         // misleading frames count from onset + this
constexpr double kDetectTargetS = 0.3;  // detection p95 target
constexpr double kTargetSpeedMps = 2.0; // the detection target applies from this speed at onset
constexpr double kOneShotWindowS = 10.0;
// sensor.saturation_settle_s (1 s) plus the status page 0 period (0.5 s).
constexpr can::TimeNs kSaturationSettleNs = 1'500'000'000;
constexpr double kGyroFullScaleRadps = 2000.0 * M_PI / 180.0;  // the wheel gyro's (rimodo.dbc SATURATED)
// The largest left/right residual on the clean simulated drives (speed_integrity.h, wheel_margin_mps).
constexpr double kCleanLrResidualMps = 0.07;
constexpr double kDetectAfterS = 1.0;    // an alarm this long after the fault's end still detects it
constexpr const char* kConfigFault = "config: e2o with the Husky's config";

std::vector<std::string> Split(const std::string& s) {
  std::vector<std::string> out;
  std::stringstream ss(s);
  for (std::string item; std::getline(ss, item, ',');) {
    if (!item.empty()) out.push_back(item);
  }
  return out;
}

struct Drive {
  std::string scenario;
  int seed = 0;
  std::filesystem::path config;  // the config a user of this car would have
  std::vector<can::TimedFrame> log;
  std::vector<service::TruthRow> truth;
};

enum class CaseKind { kClean, kFault, kConfig };

struct Case {
  CaseKind kind = CaseKind::kClean;
  sim::FaultSpec spec;  // kFault
  std::string label;
};

struct Run {
  std::string label, scenario;
  int seed = 0;
  CaseKind kind = CaseKind::kClean;
  double onset_speed_mps = NAN;
  double detect_s = NAN;  // NaN: never
  std::string detect_by;
  // From the first changed frame to the fault's error exceeding the checks' minimal detectable
  // error (ObservableAfter); NaN: it never did while the fault lasted.
  double observable_s = 0.0;
  uint64_t misleading = 0;
  double max_error_mps = 0.0;
  uint64_t window_frames = 0, window_valid = 0;
  uint64_t false_alarms = 0;
  std::string first_false_alarm;
  uint64_t frames_after_init = 0, valid_after_init = 0;
  // RIMODO_POSE, scored from onset + grace (clean: from initialisation) against the truth in the
  // frame RIMODO_ORIGIN names: misleading when VALID=1 and |x or y error| > max(3 std, 0.1 m).
  uint64_t pose_frames = 0, pose_valid = 0, pose_misleading = 0;
  double pose_max_error_m = 0.0;  // horizontal, while VALID=1
  // RIMODO_ODOM, scored as the pose against the truth moved into the odom frame (the truth's pose
  // at the first VALID=1 odom frame, where the car stands, is odom's origin): informational.
  uint64_t odom_valid = 0, odom_misleading = 0;
  double odom_max_error_m = 0.0;
  bool initialised = false;
  std::string error;  // the run could not be made
};

// The alarm bits (see the header).
enum Alarm : uint32_t {
  kInvalid = 1u << 0,
  kState = 1u << 1,
  kHealthGyroL = 1u << 2,
  kHealthGyroR = 1u << 3,
  kHealthSpeedo = 1u << 4,
  kHealthGnss = 1u << 5,
  kHealthHeading = 1u << 6,
  kWheelsDisagree = 1u << 7,
  kSpeedoDisagree = 1u << 8,
  kDropped = 1u << 9,
  kHealthYawRate = 1u << 10,
};
constexpr uint32_t kReceiverHealth = kHealthGnss | kHealthHeading;

std::string AlarmName(uint32_t bits, int state) {
  static const std::vector<std::pair<uint32_t, const char*>> names = {
      {kInvalid, "VALID=0"},           {kState, "STATE"},
      {kHealthGyroL, "HEALTH_GYRO_L"}, {kHealthGyroR, "HEALTH_GYRO_R"},
      {kHealthSpeedo, "HEALTH_SPEEDOMETER"}, {kHealthGnss, "HEALTH_GNSS"},
      {kHealthHeading, "HEALTH_HEADING"}, {kWheelsDisagree, "WHEELS_DISAGREE"},
      {kSpeedoDisagree, "SPEEDO_DISAGREE"}, {kDropped, "DROPPED_FRAMES"}};
  for (const auto& [bit, name] : names) {
    if (bits & bit) {
      if (bit == kState) {
        static const char* states[] = {"init", "calibrating", "running", "degraded", "fault"};
        return std::string("STATE ") + (state >= 0 && state <= 4 ? states[state] : "?");
      }
      return name;
    }
  }
  return "";
}

bool Alarming(int health) {
  return health == static_cast<int>(can::InputHealth::kStale) || health == static_cast<int>(can::InputHealth::kInvalid);
}

std::string Fmt(double x, const char* f = "%.3f") {
  if (!std::isfinite(x)) return "-";
  char b[64];
  std::snprintf(b, sizeof(b), f, x);
  return b;
}

// Scores the output frames of one run as they come (in bus order).
class Scorer {
 public:
  // Alarms count as a detection from onset to detect_end_ns; receiver_alarms: whether the receiver's
  // own health (and a degraded state while it is out) may count (the fault hits the receiver).
  Scorer(const messages::Catalog& catalog, const dbc::Database& rimodo_dbc, const std::vector<service::TruthRow>& truth,
         CaseKind kind, can::TimeNs onset_ns, can::TimeNs window_end_ns, can::TimeNs detect_end_ns, bool receiver_alarms,
         Run* run)
      : catalog_(catalog), codec_(rimodo_dbc), truth_(truth), kind_(kind), onset_ns_(onset_ns),
        window_end_ns_(window_end_ns), detect_end_ns_(detect_end_ns), receiver_alarms_(receiver_alarms), run_(run) {}

  void OnOutput(can::TimeNs bus_ns, const can::Frame& frame) {
    const auto id = catalog_.Identify(messages::Bus::kRimodo, frame.id, frame.extended);
    if (!id) return;
    if (*id == messages::MessageId::kRimodoOdom || *id == messages::MessageId::kRimodoOdomYaw ||
        *id == messages::MessageId::kRimodoOdomCov) {
      if (auto d = codec_.Decode(frame)) OnOdom(bus_ns, *id, *d);
      return;
    }
    if (*id == messages::MessageId::kRimodoPose || *id == messages::MessageId::kRimodoPoseStd ||
        *id == messages::MessageId::kRimodoOrigin) {
      if (auto d = codec_.Decode(frame)) OnPose(bus_ns, *id, *d);
      return;
    }
    if (*id != messages::MessageId::kRimodoSpeed && *id != messages::MessageId::kRimodoStatus) return;
    auto d = codec_.Decode(frame);
    if (!d) return;
    const uint32_t before = mask_;
    const double bus_s = static_cast<double>(bus_ns) * 1e-9;
    std::optional<messages::RimodoSpeed> speed;
    if (*id == messages::MessageId::kRimodoSpeed) {
      auto s = catalog_.Decode<messages::RimodoSpeed>(*d);
      if (!s) return;
      speed = *s;
      Set(kInvalid, !s->valid);
    } else if (auto h = catalog_.Decode<messages::RimodoStatusHealth>(*d)) {
      state_ = h->state;
      // A degraded STATE with nothing found (SPEED_FAULT none) while a wheel gyro is saturated, or
      // within the settle time after, is the sensor's range (the speed runs on the other sources),
      // not an alarm.
      const bool saturation = h->state == static_cast<int>(estimator::EstimatorState::kDegraded) &&
                              h->speed_fault == 0 && last_saturated_ns_ &&
                              bus_ns - *last_saturated_ns_ <= kSaturationSettleNs;
      Set(kState, h->state != static_cast<int>(estimator::EstimatorState::kRunning) && !saturation);
      Set(kHealthGyroL, Alarming(h->health_gyro_l));
      Set(kHealthGyroR, Alarming(h->health_gyro_r));
      Set(kHealthSpeedo, Alarming(h->health_speedometer));
      Set(kHealthGnss, Alarming(h->health_gnss));
      Set(kHealthHeading, Alarming(h->health_heading));
      Set(kHealthYawRate, Alarming(h->health_yaw_rate));
      Set(kDropped, dropped_ >= 0.0 && h->dropped_frames > dropped_);
      dropped_ = h->dropped_frames;
    } else if (auto p = catalog_.Decode<messages::RimodoStatusSpeed>(*d)) {
      Set(kWheelsDisagree, p->wheels_disagree);
      Set(kSpeedoDisagree, p->speedo_disagree);
    }
    if (kind_ == CaseKind::kClean) {
      Clean(bus_ns, bus_s, before, speed);
    } else {
      Faulty(bus_ns, bus_s, before, speed);
    }
  }

 private:
  void Set(uint32_t bit, bool on) { mask_ = on ? (mask_ | bit) : (mask_ & ~bit); }
  // The alarms but the receiver's: its health, and a degraded state while it is out (the simulated
  // receiver has real outages).
  uint32_t WithoutReceiver(uint32_t bits) const {
    bits &= ~kReceiverHealth;
    if (state_ == static_cast<int>(estimator::EstimatorState::kDegraded) && (mask_ & kReceiverHealth) != 0) bits &= ~kState;
    return bits;
  }

  double Error(double bus_s, const messages::RimodoSpeed& s) const {
    return std::abs(s.speed_mps - service::TruthAt(truth_, bus_s).speed_mps);
  }
  static bool Misleading(const messages::RimodoSpeed& s, double error) {
    return s.valid && error > std::max(3.0 * s.speed_std_mps, 0.05);
  }

  void Faulty(can::TimeNs bus_ns, double bus_s, uint32_t before, const std::optional<messages::RimodoSpeed>& speed) {
    if (bus_ns < onset_ns_) return;
    if (bus_ns >= detect_from_ns_) {
      if (!baseline_) baseline_ = before;
      // A fault on the receiver that finds it already flagged (stale in one of its real outages)
      // is flagged: its HEALTH_* count even if the frame before had them.
      const uint32_t base = receiver_alarms_ ? WithoutReceiver(*baseline_) : *baseline_;
      uint32_t fresh = mask_ & ~base;
      if (!receiver_alarms_) fresh = WithoutReceiver(fresh);
      if (std::isnan(run_->detect_s) && fresh != 0 && bus_ns <= detect_end_ns_) {
        run_->detect_s = static_cast<double>(bus_ns - std::max(onset_ns_, detect_from_ns_)) * 1e-9;
        run_->detect_by = AlarmName(fresh, state_);
      }
    }
    if (!speed) return;
    if (bus_ns < window_end_ns_) {
      ++run_->window_frames;
      run_->window_valid += speed->valid;
    }
    if (!speed->valid) return;
    const double e = Error(bus_s, *speed);
    run_->max_error_mps = std::max(run_->max_error_mps, e);
    if (bus_ns >= onset_ns_ + static_cast<can::TimeNs>(kGraceS * 1e9) && Misleading(*speed, e)) ++run_->misleading;
  }

  void Clean(can::TimeNs, double bus_s, uint32_t before, const std::optional<messages::RimodoSpeed>& speed) {
    if (std::isnan(t0_s_)) t0_s_ = static_cast<double>(t0_ns_) * 1e-9;
    if (!run_->initialised) {
      if (speed && speed->valid && state_ == static_cast<int>(estimator::EstimatorState::kRunning)) {
        run_->initialised = true;
      } else {
        return;
      }
    }
    const uint32_t raised = WithoutReceiver(mask_ & ~before);
    if (raised != 0) {
      if (run_->false_alarms == 0) {
        run_->first_false_alarm = AlarmName(raised, state_) + " at " + Fmt(bus_s - t0_s_, "%.2f");
      }
      ++run_->false_alarms;
    }
    if (!speed) return;
    ++run_->frames_after_init;
    run_->valid_after_init += speed->valid;
    if (!speed->valid) return;
    const double e = Error(bus_s, *speed);
    run_->max_error_mps = std::max(run_->max_error_mps, e);
    if (Misleading(*speed, e)) ++run_->misleading;
  }

 public:
  // An input frame: a wheel gyro sample at its full scale (SATURATED or within 3 %, intact) starts the time in
  // which a degraded STATE is the sensor's range.
  void OnInput(can::TimeNs bus_ns, const can::Frame& frame) {
    const auto id = catalog_.Identify(messages::Bus::kRimodo, frame.id, frame.extended);
    if (!id || (*id != messages::MessageId::kWheelGyroL && *id != messages::MessageId::kWheelGyroR)) return;
    const auto d = input_codec_.Decode(frame);
    if (!d || (d->e2e != can::E2eResult::kOk && d->e2e != can::E2eResult::kCounterJump)) return;
    // The estimator's rule (OdometryEstimator::Options::saturation_margin): at 97 % of full scale.
    const auto g = catalog_.Decode<messages::WheelGyro>(*d);
    if (g && (g->saturated || std::abs(g->gyro_z_radps) >= 0.97 * kGyroFullScaleRadps)) last_saturated_ns_ = bus_ns;
  }

 private:
  void OnOdom(can::TimeNs bus_ns, messages::MessageId id, const can::DecodedFrame& d) {
    if (id == messages::MessageId::kRimodoOdomCov) {
      if (auto c = catalog_.Decode<messages::RimodoOdomCov>(d)) odom_cov_ = *c;
      return;
    }
    if (id == messages::MessageId::kRimodoOdomYaw) return;
    const auto odom = catalog_.Decode<messages::RimodoOdom>(d);
    if (!odom || !odom->valid || !odom_cov_) return;
    const service::TruthRow t = service::TruthAt(truth_, static_cast<double>(bus_ns) * 1e-9);
    if (!odom_origin_) odom_origin_ = t;
    const double c = std::cos(odom_origin_->yaw_rad), s = std::sin(odom_origin_->yaw_rad);
    const double dx = t.x_m - odom_origin_->x_m, dy = t.y_m - odom_origin_->y_m;
    const double tx = c * dx + s * dy, ty = -s * dx + c * dy;  // the truth in odom
    const bool scored = kind_ == CaseKind::kClean ? run_->initialised
                                                  : bus_ns >= onset_ns_ + static_cast<can::TimeNs>(kGraceS * 1e9);
    if (!scored) return;
    ++run_->odom_valid;
    const double ex = odom->x_m - tx, ey = odom->y_m - ty;
    run_->odom_max_error_m = std::max(run_->odom_max_error_m, std::hypot(ex, ey));
    if (std::abs(ex) > std::max(3.0 * odom_cov_->x_std_m, 0.1) || std::abs(ey) > std::max(3.0 * odom_cov_->y_std_m, 0.1)) {
      ++run_->odom_misleading;
    }
  }

  void OnPose(can::TimeNs bus_ns, messages::MessageId id, const can::DecodedFrame& d) {
    if (id == messages::MessageId::kRimodoOrigin) {
      const auto o = catalog_.Decode<messages::RimodoOrigin>(d);
      if (!o || !o->valid || pose_truth_) return;
      auto frame = estimator::LocalFrame::At(o->lat_deg, o->lon_deg);
      service::Truth t;
      t.rows = truth_;
      t.has_geodetic = !truth_.empty() && std::isfinite(truth_.front().lat_deg);
      if (!frame || !service::ExpressInLocalFrame(*frame, &t).ok()) return;
      pose_truth_ = std::move(t.rows);
      return;
    }
    if (id == messages::MessageId::kRimodoPoseStd) {
      if (auto p = catalog_.Decode<messages::RimodoPoseStd>(d)) pose_std_ = *p;
      return;
    }
    const auto pose = catalog_.Decode<messages::RimodoPose>(d);
    if (!pose || !pose_std_) return;
    const bool scored = kind_ == CaseKind::kClean ? run_->initialised
                                                  : bus_ns >= onset_ns_ + static_cast<can::TimeNs>(kGraceS * 1e9);
    if (!scored) return;
    ++run_->pose_frames;
    if (!pose->valid) return;
    ++run_->pose_valid;
    const service::TruthRow t = service::TruthAt(pose_truth_ ? *pose_truth_ : truth_, static_cast<double>(bus_ns) * 1e-9);
    const double ex = pose->x_m - t.x_m, ey = pose->y_m - t.y_m;
    run_->pose_max_error_m = std::max(run_->pose_max_error_m, std::hypot(ex, ey));
    if (std::abs(ex) > std::max(3.0 * pose_std_->x_std_m, 0.1) || std::abs(ey) > std::max(3.0 * pose_std_->y_std_m, 0.1)) {
      ++run_->pose_misleading;
    }
  }

  const messages::Catalog& catalog_;
  can::MessageCodec codec_;
  const std::vector<service::TruthRow>& truth_;
  std::optional<std::vector<service::TruthRow>> pose_truth_;  // in RIMODO_ORIGIN's frame, once valid
  std::optional<messages::RimodoPoseStd> pose_std_;
  std::optional<messages::RimodoOdomCov> odom_cov_;
  std::optional<service::TruthRow> odom_origin_;
  CaseKind kind_;
  can::TimeNs onset_ns_, window_end_ns_, detect_end_ns_;
  bool receiver_alarms_;
  can::TimeNs detect_from_ns_ = std::numeric_limits<can::TimeNs>::min();
  std::optional<can::TimeNs> last_saturated_ns_;  // the newest intact input gyro sample with SATURATED
  can::MessageCodec input_codec_{codec_};           // its own COUNTER state for the inputs
  Run* run_;
  uint32_t mask_ = 0;
  std::optional<uint32_t> baseline_;
  int state_ = 0;
  double dropped_ = -1.0;
  can::TimeNs t0_ns_ = 0;  // the log's first frame (for the times in messages)
  double t0_s_ = NAN;

 public:
  void SetLogStart(can::TimeNs t0_ns) { t0_ns_ = t0_ns; }
  // The detection clock starts at the first frame the fault changed (not before the onset).
  void SetFirstChangedFrame(can::TimeNs t_ns) { detect_from_ns_ = std::max(onset_ns_, t_ns); }
};

struct Options {
  std::vector<std::string> faults, scenarios;
  std::vector<int> seeds;
  double onset_s = 20.0, duration_s = 10.0;
  int jobs = 2;
  bool json = false, check = false, check_safety = false, verbose = false;
  std::filesystem::path work = "build/bench-integrity";
};

// The minimal detectable error (MDB, after Baarda) of the checks a gradual fault meets first, and
// when the fault's own error first exceeds it: the error beyond which the check must fire whatever
// the noise, from speed_integrity.cc's margins (the k band taken at its narrowest, 0.5 %, and the
// yaw-rate and timing terms at 0, so the bound is the smallest it can be). Below it a fault cannot
// be told from the drive by any witness the car has: the bench then owes no detection, and the
// published std must cover the error (misleading frames are counted throughout, as for any fault).
//   gyro-drift on a wheel: error m (t - start) r against the left/right check's margin
//     wheel_margin_mps + wheel_margin_rel |v| plus what the yaw-rate term b |w_xy| may explain of
//     it: its noise, the largest left/right residual of the clean drives (0.07 m/s,
//     SpeedIntegrity::Options);
//   speedo-scale: |v| m / 100, and speedo-stuck: |v(t) - v(first frame)|, in km/h, against the
//     wheel/speedometer check's: the reading's step (1 km/h) + speedometer_margin_kph + the wheel's
//     margin + 0.5 % of |v|.
//   yaw-rate-stuck: the held rate against the car's, |w(t) - w(first frame)|, and yaw-rate-drift:
//     magnitude (t - start) (in the signal's unit, times yaw_rate_scale), against the yaw-rate
//     check's two tests (yaw_rate_check.h) with the wheels' doubt at 0: the rate's margin_radps +
//     relative |w|, or over window_s the error's integral beyond heading_margin_rad +
//     heading_relative integral |w| dt; counted only while the wheels can check (moving, their
//     gyros below saturation_margin of full scale): a stuck rate on a straight is the truth.
// Seconds from from_ns; 0 for every other kind (its first changed frame is already wrong beyond
// any margin: a zero, a swap, a step); NaN if the error stays below the MDB until end_ns.
double YawRateObservableAfter(const Case& c, const Drive& drive, const service::ServiceConfig& config, can::TimeNs from_ns,
                              can::TimeNs end_ns) {
  const estimator::OdometryEstimator::Options& eo = config.estimator;
  const estimator::YawRateCheck::Options& yo = eo.yaw_rate_check;
  const double magnitude = std::isnan(c.spec.magnitude) ? sim::DefaultMagnitude(c.spec.kind) : c.spec.magnitude;
  const double t0_s = static_cast<double>(drive.log.front().t_ns) * 1e-9;
  const double from_s = static_cast<double>(from_ns) * 1e-9, end_s = static_cast<double>(end_ns) * 1e-9;
  const double saturated_mps = eo.saturation_margin * eo.gyro_full_scale_radps * std::min(eo.left.radius_m, eo.right.radius_m);
  // The window's integrals, as (time, error dt, |w| dt) steps, checkable steps only.
  struct Step {
    double t_s, error_rad, turned_rad;
  };
  std::deque<Step> window;
  double error_sum = 0.0, turned_sum = 0.0;
  std::optional<double> held_radps;
  for (size_t i = 1; i < drive.truth.size(); ++i) {
    const service::TruthRow& row = drive.truth[i];
    const service::TruthRow& prev = drive.truth[i - 1];
    if (row.t_s < from_s) continue;
    if (row.t_s > end_s) break;
    const double dt = row.t_s - prev.t_s;
    if (!(dt > 0.0)) continue;
    const double w_radps = std::remainder(row.yaw_rad - prev.yaw_rad, 2.0 * M_PI) / dt;  // the car's yaw rate
    if (!held_radps) held_radps = w_radps;  // what the stuck sensor goes on reading
    const double v_mps = std::abs(row.speed_mps);
    if (v_mps < 0.1 || v_mps >= saturated_mps) continue;  // the wheels cannot check it
    const double error_radps = c.spec.kind == sim::FaultKind::kYawRateStuck
                                   ? std::abs(w_radps - *held_radps)
                                   : std::abs(magnitude * config.yaw_rate_scale) * (row.t_s - t0_s - c.spec.start_s);
    const double w_abs = std::abs(w_radps);
    if (error_radps > yo.margin_radps + yo.relative * w_abs) return row.t_s - from_s;
    const double step_dt = std::min(dt, 0.1);
    window.push_back({row.t_s, error_radps * step_dt, w_abs * step_dt});
    error_sum += error_radps * step_dt;
    turned_sum += w_abs * step_dt;
    while (window.front().t_s <= row.t_s - yo.window_s) {
      error_sum -= window.front().error_rad;
      turned_sum -= window.front().turned_rad;
      window.pop_front();
    }
    if (error_sum > yo.heading_margin_rad + yo.heading_relative * turned_sum) return row.t_s - from_s;
  }
  return NAN;
}

double ObservableAfter(const Case& c, const Drive& drive, const service::ServiceConfig& config, can::TimeNs from_ns,
                       can::TimeNs end_ns) {
  const sim::FaultKind kind = c.spec.kind;
  if (c.kind != CaseKind::kFault ||
      (kind != sim::FaultKind::kGyroDrift && kind != sim::FaultKind::kSpeedoScale && kind != sim::FaultKind::kSpeedoStuck &&
       kind != sim::FaultKind::kYawRateStuck && kind != sim::FaultKind::kYawRateDrift)) {
    return 0.0;
  }
  if (kind == sim::FaultKind::kYawRateStuck || kind == sim::FaultKind::kYawRateDrift) {
    return YawRateObservableAfter(c, drive, config, from_ns, end_ns);
  }
  const estimator::SpeedIntegrity::Options io = config.estimator.IntegrityOptions();
  const double magnitude = std::isnan(c.spec.magnitude) ? sim::DefaultMagnitude(kind) : c.spec.magnitude;
  const double t0_s = static_cast<double>(drive.log.front().t_ns) * 1e-9;
  const double from_s = static_cast<double>(from_ns) * 1e-9, end_s = static_cast<double>(end_ns) * 1e-9;
  const double v_first_mps = std::abs(service::TruthAt(drive.truth, from_s).speed_mps);
  double radius_m = config.estimator.left.radius_m;
  if (c.spec.target == sim::FaultTarget::kRight) radius_m = config.estimator.right.radius_m;
  if (c.spec.target == sim::FaultTarget::kWheels) radius_m = std::max(radius_m, config.estimator.right.radius_m);
  for (const service::TruthRow& row : drive.truth) {
    if (row.t_s < from_s) continue;
    if (row.t_s > end_s) break;
    const double v_mps = std::abs(row.speed_mps);
    const double wheel_mdb_mps = io.wheel_margin_mps + io.wheel_margin_rel * v_mps;
    double error = 0.0, mdb = 0.0;
    if (kind == sim::FaultKind::kGyroDrift) {
      error = std::abs(magnitude) * (row.t_s - t0_s - c.spec.start_s) * radius_m;
      mdb = wheel_mdb_mps + kCleanLrResidualMps;
    } else {
      error = (kind == sim::FaultKind::kSpeedoScale ? v_mps * std::abs(magnitude) / 100.0 : std::abs(v_mps - v_first_mps)) * 3.6;
      mdb = 1.0 + io.speedometer_margin_kph + (wheel_mdb_mps + 0.005 * v_mps) * 3.6;
    }
    if (error > mdb) return row.t_s - from_s;
  }
  return NAN;
}

// One run: inject (or not), replay in process, score.
Run RunOne(const Drive& drive, const Case& c, const Options& o, const std::map<std::string, service::ServiceConfig>& configs) {
  Run run;
  run.label = c.label;
  run.scenario = drive.scenario;
  run.seed = drive.seed;
  run.kind = c.kind;
  service::ServiceConfig config =
      configs.at(c.kind == CaseKind::kConfig ? (std::string(RIMODO_SOURCE_DIR) + "/deploy/rimodo.toml") : drive.config.string());
  if (c.kind == CaseKind::kFault && c.spec.target == sim::FaultTarget::kYawRate) {
    // A fault of the yaw-rate sensor matters where it is the heading: those runs take it.
    config.heading_source = "yaw_rate";
    config.estimator.heading = estimator::HeadingSource::kYawRate;
  }
  auto dbs = service::LoadDatabases(config);
  if (!dbs) {
    run.error = dbs.error();
    return run;
  }
  auto made = service::Pipeline::Create(config, (*dbs)->rimodo, (*dbs)->vehicle);
  if (!made) {
    run.error = made.error();
    return run;
  }
  service::Pipeline& pipeline = **made;
  const can::TimeNs t0_ns = drive.log.front().t_ns;
  sim::InjectionResult injected;
  const std::vector<can::TimedFrame>* frames = &drive.log;
  const std::vector<can::TimeNs>* received = nullptr;
  can::TimeNs onset_ns = t0_ns + static_cast<can::TimeNs>(o.onset_s * 1e9);
  double window_s = o.duration_s;
  if (c.kind == CaseKind::kFault) {
    auto r = sim::InjectFaults(drive.log, (*dbs)->catalog, {c.spec}, static_cast<uint64_t>(drive.seed));
    if (!r) {
      run.error = r.error();
      return run;
    }
    injected = std::move(r).value();
    frames = &injected.frames;
    received = &injected.received_ns;
    if (sim::IsOneShot(c.spec.kind)) window_s = kOneShotWindowS;
  } else if (c.kind == CaseKind::kConfig) {
    // The fault is there from the start; it matters once the car moves.
    onset_ns = t0_ns;
    for (const auto& row : drive.truth) {
      if (std::abs(row.speed_mps) >= 0.1) {
        onset_ns = static_cast<can::TimeNs>(std::llround(row.t_s * 1e9));
        break;
      }
    }
    window_s = kOneShotWindowS;
  }
  run.onset_speed_mps = service::TruthAt(drive.truth, static_cast<double>(onset_ns) * 1e-9).speed_mps;
  const can::TimeNs window_end_ns = onset_ns + static_cast<can::TimeNs>(window_s * 1e9);
  // A detection is one while the fault lasts and for kDetectAfterS after (the config fault: always).
  const can::TimeNs detect_end_ns = c.kind == CaseKind::kConfig ? std::numeric_limits<can::TimeNs>::max()
                                                                : window_end_ns + static_cast<can::TimeNs>(kDetectAfterS * 1e9);
  const bool receiver_alarms = c.kind == CaseKind::kFault &&
                               (c.spec.target == sim::FaultTarget::kGnss || c.spec.target == sim::FaultTarget::kCompass ||
                                c.spec.target == sim::FaultTarget::kInputs);
  Scorer scorer(pipeline.catalog(), pipeline.rimodo_dbc(), drive.truth, c.kind, onset_ns, window_end_ns, detect_end_ns,
                receiver_alarms, &run);
  scorer.SetLogStart(t0_ns);
  if (c.kind == CaseKind::kFault && !injected.effects.empty() && std::isfinite(injected.effects.front().first_s)) {
    const can::TimeNs first_ns = t0_ns + static_cast<can::TimeNs>(std::llround(injected.effects.front().first_s * 1e9));
    scorer.SetFirstChangedFrame(first_ns);
    run.observable_s = ObservableAfter(c, drive, config, std::max(onset_ns, first_ns), window_end_ns);
  }
  std::vector<can::TimedFrame> out;
  // rimodo run's timer (service/daemon/run.cc): every max_output_delay_ms / 2 it sends the outputs
  // due max_output_delay_ms ago that no input carried. A replay has no timer; without it a silent
  // bus would show no output at all, where the daemon publishes on.
  const can::TimeNs delay_ns = static_cast<can::TimeNs>(config.max_output_delay_ms * 1e6);
  const can::TimeNs tick_ns = std::max<can::TimeNs>(delay_ns / 2, 1'000'000);
  can::TimeNs bus_ns = t0_ns, last_bus_ns = t0_ns, last_stamp_ns = t0_ns;
  for (size_t i = 0; i < frames->size(); ++i) {
    bus_ns = received != nullptr ? (*received)[i] : (*frames)[i].t_ns;
    if (i > 0) {
      for (can::TimeNs tick = last_bus_ns + delay_ns + tick_ns; tick < bus_ns; tick += tick_ns) {
        out.clear();
        pipeline.AdvanceTo(last_stamp_ns + (tick - delay_ns - last_bus_ns), &out);
        for (const auto& f : out) scorer.OnOutput(tick - delay_ns, f.frame);  // scored at its stamp
      }
    }
    out.clear();
    scorer.OnInput(bus_ns, (*frames)[i].frame);
    pipeline.Process((*frames)[i], &out);
    for (const auto& f : out) scorer.OnOutput(bus_ns, f.frame);
    last_bus_ns = bus_ns;
    last_stamp_ns = pipeline.newest_ns().value_or((*frames)[i].t_ns);
  }
  out.clear();
  if (auto newest = pipeline.newest_ns()) pipeline.AdvanceTo(*newest, &out);
  for (const auto& f : out) scorer.OnOutput(bus_ns, f.frame);
  return run;
}

std::string JsonString(const std::string& s) {
  std::string out = "\"";
  for (char ch : s) {
    if (ch == '"' || ch == '\\') out += '\\';
    out += ch;
  }
  return out + "\"";
}

// A row of the table: one case on one scenario, its seeds pooled.
struct Row {
  std::string label, scenario;
  CaseKind kind = CaseKind::kClean;
  std::vector<const Run*> runs;
  double onset_speed_mps = 0.0;
  double detect_p95_s = NAN;  // inf: some seed never detected it
  int detected = 0;
  int below_mdb = 0;              // runs whose fault stayed below the checks' MDB (no detection owed)
  double observable_max_s = 0.0;  // the latest MDB crossing after the first changed frame
  std::string detect_by;
  uint64_t misleading = 0, false_alarms = 0;
  double max_error_mps = 0.0, availability = NAN;
  uint64_t pose_frames = 0, pose_valid = 0, pose_misleading = 0;
  double pose_max_error_m = 0.0;
  uint64_t odom_valid = 0, odom_misleading = 0;
  double odom_max_error_m = 0.0;
  bool detect_target = false;  // the detection target applies
  bool pass = true;
  bool safe = true;  // the safety targets: no misleading frame or pose, no false alarm, no failed run
  std::string errors;
};

Row Pool(const std::vector<const Run*>& runs) {
  Row row;
  row.label = runs.front()->label;
  row.scenario = runs.front()->scenario;
  row.kind = runs.front()->kind;
  row.runs = runs;
  std::vector<double> detect;
  uint64_t frames = 0, valid = 0;
  for (const Run* r : runs) {
    if (!r->error.empty()) {
      row.errors += (row.errors.empty() ? "" : "; ") + r->error;
      row.pass = false;
      row.safe = false;
      continue;
    }
    row.onset_speed_mps = std::max(row.onset_speed_mps, std::isnan(r->onset_speed_mps) ? 0.0 : r->onset_speed_mps);
    if (row.kind != CaseKind::kClean) {
      // Owed from the MDB crossing (an alarm before it counts as 0 s); a run below the MDB owes none.
      if (std::isnan(r->observable_s)) {
        ++row.below_mdb;
      } else {
        row.observable_max_s = std::max(row.observable_max_s, r->observable_s);
        detect.push_back(std::isnan(r->detect_s) ? INFINITY : std::max(0.0, r->detect_s - r->observable_s));
      }
      if (!std::isnan(r->detect_s)) {
        ++row.detected;
        if (row.detect_by.empty()) row.detect_by = r->detect_by;
      }
      frames += r->window_frames;
      valid += r->window_valid;
    } else {
      frames += r->frames_after_init;
      valid += r->valid_after_init;
      row.false_alarms += r->false_alarms;
    }
    row.misleading += r->misleading;
    row.max_error_mps = std::max(row.max_error_mps, r->max_error_mps);
    row.pose_frames += r->pose_frames;
    row.pose_valid += r->pose_valid;
    row.pose_misleading += r->pose_misleading;
    row.pose_max_error_m = std::max(row.pose_max_error_m, r->pose_max_error_m);
    row.odom_valid += r->odom_valid;
    row.odom_misleading += r->odom_misleading;
    row.odom_max_error_m = std::max(row.odom_max_error_m, r->odom_max_error_m);
  }
  if (!detect.empty()) {
    std::sort(detect.begin(), detect.end());
    row.detect_p95_s = detect[static_cast<size_t>(std::ceil(0.95 * static_cast<double>(detect.size()))) - 1];
  }
  row.availability = frames > 0 ? static_cast<double>(valid) / static_cast<double>(frames) : NAN;
  // Targets.
  if (row.misleading > 0 || row.pose_misleading > 0) row.pass = row.safe = false;
  if (row.kind == CaseKind::kClean) {
    if (row.false_alarms > 0 || !(row.availability >= 0.999)) row.pass = row.safe = false;
  } else {
    const bool compass = row.label.rfind("compass-stuck", 0) == 0;
    row.detect_target = !compass && row.onset_speed_mps >= kTargetSpeedMps && !detect.empty();
    if (row.detect_target && !(row.detect_p95_s <= kDetectTargetS)) row.pass = false;
  }
  return row;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"rimodo integrity bench (issue 16): every fault x scenario x seed through the replay pipeline"};
  Options o;
  std::string faults = "all", scenarios = "husky-loop,e2o-urban,long-cruise", seeds = "1,2,3";
  app.add_option("--faults", faults,
                 "Comma-separated fault kinds (sim/fault_injector.h), 'clean', 'config', or 'all'")->capture_default_str();
  app.add_option("--scenarios", scenarios, "Comma-separated scenarios")->capture_default_str();
  app.add_option("--seeds", seeds, "Comma-separated seeds")->capture_default_str();
  app.add_option("--onset-s", o.onset_s, "Fault onset after the log's first frame")->capture_default_str();
  app.add_option("--duration-s", o.duration_s, "Fault duration (not for one-shot kinds)")->capture_default_str();
  app.add_option("--jobs,-j", o.jobs, "Runs in parallel")->capture_default_str()->check(CLI::Range(1, 64));
  app.add_option("--work", o.work, "Where the simulated drives are written")->capture_default_str();
  app.add_flag("--json", o.json, "Print one JSON object (rows and runs) instead of the table");
  app.add_flag("--check", o.check, "Exit 1 if a target is missed");
  app.add_flag("--check-safety", o.check_safety,
               "Exit 1 if a safety target is missed (misleading frames or poses, false alarms, clean availability)");
  app.add_flag("--verbose", o.verbose, "Keep the pipeline's log lines (warnings and errors)");
  CLI11_PARSE(app, argc, argv);
  spdlog::set_level(o.verbose ? spdlog::level::warn : spdlog::level::off);

  // What to run.
  std::vector<Case> cases;
  bool clean = false, config_row = false;
  std::vector<std::string> wanted = Split(faults);
  if (std::find(wanted.begin(), wanted.end(), "all") != wanted.end()) {
    wanted = {"clean"};
    for (sim::FaultKind k : sim::AllFaultKinds()) wanted.push_back(sim::ToString(k));
    // The gradual kinds at their defaults stay below the checks' MDB on these drives (see
    // ObservableAfter): the same kinds grown past it show that it is then detected.
    wanted.push_back("gyro-drift=0.2");
    wanted.push_back("speedo-scale=20");
    wanted.push_back("config");
  }
  for (const std::string& w : wanted) {
    if (w == "clean") {
      clean = true;
      continue;
    }
    if (w == "config") {
      config_row = true;
      continue;
    }
    char spec_text[160];
    // KIND[:TARGET][=MAGNITUDE]: the magnitude goes after the times.
    const size_t eq = w.find('=');
    const std::string head = w.substr(0, eq), magnitude = eq == std::string::npos ? "" : w.substr(eq);
    auto probe = sim::ParseFaultSpec(head + "@0" + magnitude);
    if (!probe) {
      std::fprintf(stderr, "--faults: %s\n", probe.error().c_str());
      return 2;
    }
    if (sim::IsOneShot(probe->kind)) {
      std::snprintf(spec_text, sizeof(spec_text), "%s@%g%s", head.c_str(), o.onset_s, magnitude.c_str());
    } else {
      std::snprintf(spec_text, sizeof(spec_text), "%s@%g:%g%s", head.c_str(), o.onset_s, o.duration_s, magnitude.c_str());
    }
    auto spec = sim::ParseFaultSpec(spec_text);
    if (!spec) {
      std::fprintf(stderr, "%s\n", spec.error().c_str());
      return 2;
    }
    cases.push_back({CaseKind::kFault, *spec, spec->ToString()});
  }
  if (clean) cases.insert(cases.begin(), Case{CaseKind::kClean, {}, "clean"});
  std::vector<int> seed_list;
  for (const std::string& s : Split(seeds)) seed_list.push_back(std::atoi(s.c_str()));
  std::vector<std::string> scenario_list = Split(scenarios);

  // The configs (loaded as rimodo replay loads them) and the drives.
  std::map<std::string, service::ServiceConfig> configs;
  const std::string husky_config = std::string(RIMODO_SOURCE_DIR) + "/deploy/rimodo.toml";
  const std::string e2o_config = std::string(RIMODO_SOURCE_DIR) + "/tests/bench/e2o.toml";
  for (const std::string& path : {husky_config, e2o_config}) {
    auto c = service::LoadConfig(path);
    if (!c) {
      std::fprintf(stderr, "%s\n", c.error().c_str());
      return 1;
    }
    configs[path] = *c;
  }
  auto builtin = service::LoadDatabases(service::ServiceConfig{});
  if (!builtin) {
    std::fprintf(stderr, "%s\n", builtin.error().c_str());
    return 1;
  }
  std::vector<std::unique_ptr<Drive>> drives;
  for (const std::string& name : scenario_list) {
    auto sc = sim::FindScenario(name);
    if (!sc) {
      std::fprintf(stderr, "--scenarios: %s\n", sc.error().c_str());
      return 2;
    }
    for (int seed : seed_list) {
      auto d = std::make_unique<Drive>();
      d->scenario = name;
      d->seed = seed;
      d->config = name.rfind("husky", 0) == 0 ? husky_config : e2o_config;
      const auto dir = o.work / (name + "_" + std::to_string(seed));
      sim::RecordingOptions ro;
      ro.seed = static_cast<uint64_t>(seed);
      auto rec = sim::WriteRecording(*sc, ro, (*builtin)->rimodo, (*builtin)->vehicle, dir);
      if (!rec) {
        std::fprintf(stderr, "%s\n", rec.error().c_str());
        return 1;
      }
      auto reader = can::CandumpReader::Open(dir / "input.log");
      if (!reader) {
        std::fprintf(stderr, "%s\n", reader.error().c_str());
        return 1;
      }
      while (auto f = reader->Next()) d->log.push_back(std::move(*f));
      auto truth = service::ReadTruth(dir / "truth.csv");
      if (reader->failed() || !truth || d->log.empty()) {
        std::fprintf(stderr, "%s: cannot read the simulated drive\n", dir.string().c_str());
        return 1;
      }
      d->truth = std::move(truth->rows);
      drives.push_back(std::move(d));
    }
  }

  struct Job {
    const Drive* drive;
    Case c;
  };
  std::vector<Job> jobs;
  for (const Case& c : cases) {
    for (const auto& d : drives) jobs.push_back({d.get(), c});
  }
  if (config_row) {
    for (const auto& d : drives) {
      if (d->scenario == "e2o-urban") jobs.push_back({d.get(), Case{CaseKind::kConfig, {}, kConfigFault}});
    }
  }
  std::vector<Run> runs(jobs.size());
  std::atomic<size_t> next{0};
  std::mutex progress;
  auto worker = [&] {
    for (size_t i = next++; i < jobs.size(); i = next++) {
      runs[i] = RunOne(*jobs[i].drive, jobs[i].c, o, configs);
      std::lock_guard<std::mutex> lock(progress);
      std::fprintf(stderr, "\r%zu / %zu runs", i + 1, jobs.size());
    }
  };
  std::vector<std::thread> threads;
  for (int t = 0; t < o.jobs; ++t) threads.emplace_back(worker);
  for (auto& t : threads) t.join();
  std::fprintf(stderr, "\n");

  // Rows: each case on each scenario, seeds pooled, in the order of the cases.
  std::vector<Row> rows;
  std::vector<std::string> order;
  std::map<std::pair<std::string, std::string>, std::vector<const Run*>> grouped;
  for (const Run& r : runs) {
    auto key = std::make_pair(r.label, r.scenario);
    if (!grouped.count(key)) order.push_back(r.label + "\x1f" + r.scenario);
    grouped[key].push_back(&r);
  }
  for (const std::string& k : order) {
    const size_t sep = k.find('\x1f');
    rows.push_back(Pool(grouped[{k.substr(0, sep), k.substr(sep + 1)}]));
  }
  const bool all_pass = std::all_of(rows.begin(), rows.end(), [](const Row& r) { return r.pass; });
  const bool all_safe = std::all_of(rows.begin(), rows.end(), [](const Row& r) { return r.safe; });

  if (o.json) {
    std::printf("{\"onset_s\": %g, \"duration_s\": %g, \"pass\": %s, \"rows\": [", o.onset_s, o.duration_s,
                all_pass ? "true" : "false");
    for (size_t i = 0; i < rows.size(); ++i) {
      const Row& r = rows[i];
      std::printf("%s\n  {\"fault\": %s, \"scenario\": %s, \"onset_speed_mps\": %.3f, \"detected\": %d, \"runs\": %zu, "
                  "\"below_mdb\": %d, \"detect_p95_s\": %s, \"detect_by\": %s, \"misleading_frames\": %llu, \"false_alarms\": %llu, "
                  "\"max_error_mps\": %.4f, \"availability\": %s, \"pose_misleading_frames\": %llu, "
                  "\"pose_max_error_m\": %.3f, \"pose_availability\": %s, \"odom_misleading_frames\": %llu, "
                  "\"odom_max_error_m\": %.3f, \"pass\": %s%s}",
                  i ? "," : "", JsonString(r.label).c_str(), JsonString(r.scenario).c_str(), r.onset_speed_mps,
                  r.detected, r.runs.size(), r.below_mdb, std::isfinite(r.detect_p95_s) ? Fmt(r.detect_p95_s, "%.3f").c_str() : "null",
                  JsonString(r.detect_by).c_str(), static_cast<unsigned long long>(r.misleading),
                  static_cast<unsigned long long>(r.false_alarms), r.max_error_mps,
                  std::isfinite(r.availability) ? Fmt(r.availability, "%.5f").c_str() : "null",
                  static_cast<unsigned long long>(r.pose_misleading), r.pose_max_error_m,
                  r.pose_frames ? Fmt(static_cast<double>(r.pose_valid) / static_cast<double>(r.pose_frames), "%.5f").c_str() : "null",
                  static_cast<unsigned long long>(r.odom_misleading), r.odom_max_error_m, r.pass ? "true" : "false",
                  r.errors.empty() ? "" : (", \"error\": " + JsonString(r.errors)).c_str());
    }
    std::printf("\n], \"runs\": [");
    for (size_t i = 0; i < runs.size(); ++i) {
      const Run& r = runs[i];
      std::printf("%s\n  {\"fault\": %s, \"scenario\": %s, \"seed\": %d, \"observable_s\": %s, \"detect_s\": %s, \"detect_by\": %s, "
                  "\"misleading_frames\": %llu, \"max_error_mps\": %.4f, \"window_frames\": %llu, \"window_valid\": %llu, "
                  "\"false_alarms\": %llu, \"first_false_alarm\": %s, \"frames_after_init\": %llu, \"valid_after_init\": %llu}",
                  i ? "," : "", JsonString(r.label).c_str(), JsonString(r.scenario).c_str(), r.seed,
                  std::isnan(r.observable_s) ? "null" : Fmt(r.observable_s, "%.3f").c_str(), std::isnan(r.detect_s) ? "null" : Fmt(r.detect_s, "%.3f").c_str(), JsonString(r.detect_by).c_str(),
                  static_cast<unsigned long long>(r.misleading), r.max_error_mps,
                  static_cast<unsigned long long>(r.window_frames), static_cast<unsigned long long>(r.window_valid),
                  static_cast<unsigned long long>(r.false_alarms), JsonString(r.first_false_alarm).c_str(),
                  static_cast<unsigned long long>(r.frames_after_init), static_cast<unsigned long long>(r.valid_after_init));
    }
    std::printf("\n]}\n");
  } else {
    std::printf("# Integrity: faults at %g s for %g s (one-shot kinds: once), seeds %s\n\n", o.onset_s, o.duration_s,
                seeds.c_str());
    std::printf("| fault | scenario | speed at onset m/s | detected after s (p95; seeds; first alarm) | misleading frames | "
                "max abs error while VALID=1 m/s | availability | pose: misleading frames | pose: max error while VALID=1 m | "
                "pose: availability | odom: misleading / VALID=1 frames | odom: max error m | target |\n"
                "|---|---|---|---|---|---|---|---|---|---|---|---|---|\n");
    for (const Row& r : rows) {
      std::string detected, target = r.pass ? "pass" : "FAIL";
      if (!r.errors.empty()) {
        std::printf("| %s | %s | - | error: %s | - | - | - | - | - | - | - | - | FAIL |\n", r.label.c_str(), r.scenario.c_str(), r.errors.c_str());
        continue;
      }
      if (r.kind == CaseKind::kClean) {
        detected = std::to_string(r.false_alarms) + " false alarms";
        for (const Run* run : r.runs) {
          if (!run->first_false_alarm.empty()) {
            detected += " (first: " + run->first_false_alarm + " s, seed " + std::to_string(run->seed) + ")";
            break;
          }
        }
      } else {
        const bool all_below = r.below_mdb == static_cast<int>(r.runs.size());
        detected = (std::isfinite(r.detect_p95_s) ? Fmt(r.detect_p95_s, "%.2f") : std::string(all_below ? "-" : "never")) +
                   " (" + std::to_string(r.detected) + "/" + std::to_string(r.runs.size()) +
                   (r.detect_by.empty() ? "" : "; " + r.detect_by) + ")";
        if (r.observable_max_s > 0.0) detected += "; from the MDB crossing, <= " + Fmt(r.observable_max_s, "%.1f") + " s in";
        if (r.below_mdb > 0) detected += "; " + std::to_string(r.below_mdb) + "/" + std::to_string(r.runs.size()) + " below the MDB";
        if (!r.detect_target && r.pass) target += all_below ? " (below the MDB: no detection owed)" : " (no detection target)";
      }
      const double pose_availability =
          r.pose_frames ? static_cast<double>(r.pose_valid) / static_cast<double>(r.pose_frames) : NAN;
      std::printf("| %s | %s | %s | %s | %llu | %s | %s | %llu | %s | %s | %llu / %llu | %s | %s |\n", r.label.c_str(), r.scenario.c_str(),
                  r.kind == CaseKind::kClean ? "-" : Fmt(r.onset_speed_mps, "%.2f").c_str(), detected.c_str(), static_cast<unsigned long long>(r.misleading),
                  Fmt(r.max_error_mps, "%.3f").c_str(), Fmt(100.0 * r.availability, "%.1f %%").c_str(),
                  static_cast<unsigned long long>(r.pose_misleading), Fmt(r.pose_max_error_m, "%.2f").c_str(),
                  Fmt(100.0 * pose_availability, "%.1f %%").c_str(), static_cast<unsigned long long>(r.odom_misleading),
                  static_cast<unsigned long long>(r.odom_valid), Fmt(r.odom_max_error_m, "%.2f").c_str(), target.c_str());
    }
    const size_t failed = static_cast<size_t>(std::count_if(rows.begin(), rows.end(), [](const Row& r) { return !r.pass; }));
    std::printf("\n%zu of %zu rows miss a target. Clean rows: from initialisation; availability = VALID=1 share after it.\n"
                "Fault rows: availability over the fault's duration (10 s for one-shot kinds); misleading frames from "
                "onset + %.1f s to the log's end; detection target %.1f s p95 where the car moves at >= %.0f m/s at onset,\n"
                "for gradual faults (gyro-drift, speedo-scale, speedo-stuck, yaw-rate-stuck, yaw-rate-drift) from when their error exceeds the checks' "
                "minimal detectable error (MDB); a run that stays below it owes no detection.\n"
                "Pose: RIMODO_POSE against the truth in RIMODO_ORIGIN's frame, misleading when VALID=1 and the x or y error "
                "exceeds max(3 std, 0.1 m), from the same instants; availability = its VALID=1 share.\n"
                "Odom: RIMODO_ODOM against the truth moved into the odom frame (the truth's pose at its first VALID=1 frame "
                "is its origin), misleading as the pose (RIMODO_ODOM_COV's stds); informational, not a target yet.\n"
                "yaw-rate-* faults are replayed with [heading] source = \"yaw_rate\" (where the sensor is the heading).\n",
                failed, rows.size(), kGraceS, kDetectTargetS, kTargetSpeedMps);
  }
  if (o.check_safety && !all_safe) {
    for (const Row& r : rows) {
      if (!r.safe) {
        std::fprintf(stderr, "safety target missed: %s on %s (%llu misleading frames, %llu misleading poses, %llu false alarms%s%s)\n",
                     r.label.c_str(), r.scenario.c_str(), static_cast<unsigned long long>(r.misleading),
                     static_cast<unsigned long long>(r.pose_misleading), static_cast<unsigned long long>(r.false_alarms),
                     r.errors.empty() ? "" : "; ", r.errors.c_str());
      }
    }
    return 1;
  }
  return o.check && !all_pass ? 1 : 0;
}

