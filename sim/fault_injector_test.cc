#include "sim/fault_injector.h"

#include <optional>
#include <gtest/gtest.h>

#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <map>

#include "can/candump_log.h"
#include "can/message_codec.h"
#include "dbc/database.h"

namespace rimodo::sim {
namespace {

using messages::MessageId;

constexpr can::TimeNs kT0Ns = 1'700'000'000'000'000'000LL;

// A small log of every input, 10 s long, with known values: gyros and accelerometers at 100 Hz
// (left z +9 rad/s, right z -9 rad/s, as the two sensors face opposite ways), the speedometer at
// 50 Hz (30 km/h), GNSS at 5 Hz, the compass at 10 Hz.
class FaultInjectorTest : public ::testing::Test {
 protected:
  void SetUp() override {
    auto r = dbc::Database::LoadFile(RIMODO_SOURCE_DIR "/dbc/rimodo.dbc");
    auto v = dbc::Database::LoadFile(RIMODO_SOURCE_DIR "/dbc/vehicles/e2o_dbw.dbc");
    ASSERT_TRUE(r && v);
    rimodo_ = std::move(r).value();
    vehicle_ = std::move(v).value();
    auto c = messages::Catalog::Bind(rimodo_, vehicle_);
    ASSERT_TRUE(c) << c.error();
    catalog_ = *c;
    can::MessageCodec tr(rimodo_), tv(vehicle_);
    auto push = [&](double t_s, const Expected<can::Frame>& f) {
      ASSERT_TRUE(f) << f.error();
      log_.push_back({kT0Ns + static_cast<can::TimeNs>(std::llround(t_s * 1e9)), "can0", *f});
    };
    for (int k = 0; k < 1000; ++k) {
      const double t = 0.01 * k;
      push(t, catalog_.Encode(messages::WheelGyro{messages::Side::kLeft, 0.1, 0.2, 9.0 + 0.001 * k, k % 8, false}, tr));
      push(t + 0.0001, catalog_.Encode(messages::WheelAccel{messages::Side::kLeft, 1.0, 2.0, 0.5, k % 8}, tr));
      push(t + 0.0002, catalog_.Encode(messages::WheelGyro{messages::Side::kRight, -0.1, -0.2, -9.0, k % 8, false}, tr));
      push(t + 0.0003, catalog_.Encode(messages::WheelAccel{messages::Side::kRight, -1.0, -2.0, -0.5, k % 8}, tr));
      if (k % 2 == 0) push(t + 0.003, catalog_.Encode(messages::Speedometer{30.0 + (k / 100)}, tv));
      if (k % 2 == 0) push(t + 0.005, catalog_.Encode(messages::YawRate{1.0 + 0.01 * (k % 7)}, tv));  // deg/s
      if (k % 10 == 0) push(t + 0.007, catalog_.Encode(messages::InsHeading{90.0 + 0.1 * k, 2.0}, tr));
      if (k % 20 == 0) {
        push(t + 0.011, catalog_.Encode(messages::GnssFix{22.3149 + 1e-6 * k, 87.3105}, tr));
        push(t + 0.0111, catalog_.Encode(messages::GnssStatus{3, 12, 2.5}, tr));
        push(t + 0.0112, catalog_.Encode(messages::GnssVel{8.0, 90.0, 0.2}, tr));
      }
    }
    std::stable_sort(log_.begin(), log_.end(), [](const auto& a, const auto& b) { return a.t_ns < b.t_ns; });
  }

  FaultSpec Spec(const std::string& text) {
    auto s = ParseFaultSpec(text);
    EXPECT_TRUE(s) << s.error();
    return s ? *s : FaultSpec{};
  }

  InjectionResult Inject(const std::vector<std::string>& specs, uint64_t seed = 1) {
    std::vector<FaultSpec> faults;
    for (const auto& s : specs) faults.push_back(Spec(s));
    auto r = InjectFaults(log_, catalog_, faults, seed);
    EXPECT_TRUE(r) << r.error();
    return r ? std::move(r).value() : InjectionResult{};
  }

  std::optional<MessageId> Id(const can::Frame& f) const {
    if (auto id = catalog_.Identify(messages::Bus::kRimodo, f.id, f.extended)) return id;
    return catalog_.Identify(messages::Bus::kVehicle, f.id, f.extended);
  }

  // Decodes every frame of `id` as T with a fresh receiver, with its time after the log's start.
  template <typename T>
  std::vector<std::pair<double, T>> Decoded(const std::vector<can::TimedFrame>& frames, MessageId id) {
    can::MessageCodec rx(catalog_.database(catalog_.bus(id)));
    std::vector<std::pair<double, T>> out;
    for (const auto& f : frames) {
      if (Id(f.frame) != id) continue;
      auto d = rx.Decode(f.frame);
      EXPECT_TRUE(d);
      if (!d || d->e2e == can::E2eResult::kBadCrc) continue;
      auto typed = catalog_.Decode<T>(*d);
      EXPECT_TRUE(typed);
      if (typed) out.emplace_back(static_cast<double>(f.t_ns - kT0Ns) * 1e-9, *typed);
    }
    return out;
  }

  // What a receiver makes of every frame, per message: how many were ok, had a bad CRC, a COUNTER
  // that jumped or repeated.
  struct Verdicts {
    int ok = 0, bad_crc = 0, jumps = 0, repeats = 0;
  };
  std::map<MessageId, Verdicts> Receive(const std::vector<can::TimedFrame>& frames) {
    can::MessageCodec rr(rimodo_), rv(vehicle_);
    std::map<MessageId, Verdicts> out;
    for (const auto& f : frames) {
      const auto id = Id(f.frame);
      if (!id) continue;
      auto d = (catalog_.bus(*id) == messages::Bus::kVehicle ? rv : rr).Decode(f.frame);
      EXPECT_TRUE(d);
      Verdicts& v = out[*id];
      if (d->e2e == can::E2eResult::kOk) ++v.ok;
      else if (d->e2e == can::E2eResult::kBadCrc) ++v.bad_crc;
      else if (d->e2e == can::E2eResult::kCounterJump && d->counter_gap == 0) ++v.repeats;
      else if (d->e2e == can::E2eResult::kCounterJump) ++v.jumps;
    }
    return out;
  }

  // Every frame passes E2E: correct CRC and a COUNTER sequence without a jump.
  void ExpectCleanSequences(const std::vector<can::TimedFrame>& frames) {
    for (const auto& [id, v] : Receive(frames)) {
      EXPECT_EQ(v.bad_crc, 0) << catalog_.name(id);
      EXPECT_EQ(v.jumps, 0) << catalog_.name(id);
      EXPECT_EQ(v.repeats, 0) << catalog_.name(id);
      EXPECT_GT(v.ok, 0) << catalog_.name(id);
    }
  }

  static bool InWindow(double t, double a, double b) { return t >= a && t < b; }

  dbc::Database rimodo_, vehicle_;
  messages::Catalog catalog_;
  std::vector<can::TimedFrame> log_;
};

TEST_F(FaultInjectorTest, ParsesKindTargetStartDurationAndMagnitude) {
  const FaultSpec s = Spec("gyro-noise:right@20.5:10=0.5");
  EXPECT_EQ(s.kind, FaultKind::kGyroNoise);
  EXPECT_EQ(s.target, FaultTarget::kRight);
  EXPECT_EQ(s.start_s, 20.5);
  EXPECT_EQ(s.duration_s, 10.0);
  EXPECT_EQ(s.magnitude, 0.5);
  EXPECT_EQ(s.ToString(), "gyro-noise:right@20.5:10=0.5");
  const FaultSpec d = Spec("gyro-zero@20");
  EXPECT_EQ(d.target, FaultTarget::kLeft);
  EXPECT_TRUE(std::isinf(d.duration_s));
  EXPECT_EQ(d.ToString(), "gyro-zero:left@20");
  EXPECT_EQ(Spec("gnss-jump@3:2").ToString(), "gnss-jump:gnss@3:2=50");
  EXPECT_EQ(Spec("silence:speedo@1:1").target, FaultTarget::kSpeedometer);
  // Every kind's name parses back to it.
  for (FaultKind k : AllFaultKinds()) {
    auto p = ParseFaultSpec(std::string(ToString(k)) + "@1");
    ASSERT_TRUE(p) << p.error();
    EXPECT_EQ(p->kind, k);
    EXPECT_EQ(p->target, DefaultTarget(k));
  }
}

TEST_F(FaultInjectorTest, ABadFaultSpecIsAUsageErrorThatNamesTheBadPart) {
  struct Case {
    const char* text;
    const char* says;
  };
  for (const Case& c : {Case{"gyro-zero", "expected KIND[:TARGET]@START"}, Case{"gyro-zeros@1", "unknown fault kind 'gyro-zeros'"},
                        Case{"gyro-zero:middle@1", "unknown target 'middle'"},
                        Case{"gyro-zero:speedo@1", "gyro-zero cannot hit 'speedo'"}, Case{"gyro-zero@-1", "START '-1'"},
                        Case{"gyro-zero@x", "START 'x'"}, Case{"gyro-zero@1:0", "DURATION '0'"},
                        Case{"clock-step@1:5", "clock-step happens once"}, Case{"gyro-zero@1=3", "takes no =MAGNITUDE"},
                        Case{"counter-jump@1=15", "MAGNITUDE 15"}, Case{"gyro-noise@1=abc", "MAGNITUDE 'abc'"}}) {
    auto p = ParseFaultSpec(c.text);
    ASSERT_FALSE(p) << c.text;
    EXPECT_EQ(p.kind(), ErrorKind::kUsage) << c.text;
    EXPECT_NE(p.error().find(std::string("--fault ") + c.text + ":"), std::string::npos) << p.error();
    EXPECT_NE(p.error().find(c.says), std::string::npos) << p.error();
  }
}

TEST_F(FaultInjectorTest, WithoutFaultsTheLogComesBackByteForByte) {
  const InjectionResult r = Inject({});
  ASSERT_EQ(r.frames.size(), log_.size());
  for (size_t i = 0; i < log_.size(); ++i) {
    EXPECT_EQ(r.frames[i].t_ns, log_[i].t_ns);
    EXPECT_TRUE(r.frames[i].frame == log_[i].frame);
  }
  ExpectCleanSequences(log_);
}

TEST_F(FaultInjectorTest, SwapsTheWheelsFramesAndReSignsThem) {
  const InjectionResult r = Inject({"swap-wheels@2:3"});
  EXPECT_EQ(r.effects.at(0).frames_changed, 4u * 300u);
  EXPECT_GT(r.frames_renumbered, 0u);
  ExpectCleanSequences(r.frames);
  for (const auto& [t, g] : Decoded<messages::WheelGyro>(r.frames, MessageId::kWheelGyroL)) {
    EXPECT_NEAR(g.gyro_z_radps, InWindow(t, 2.0, 5.0) ? -9.0 : 9.0 + 0.001 * std::round(t * 100), 0.002) << t;
  }
  for (const auto& [t, a] : Decoded<messages::WheelAccel>(r.frames, MessageId::kWheelAccelR)) {
    EXPECT_NEAR(a.acc_x_mps2, InWindow(t, 2.0, 5.0) ? 1.0 : -1.0, 0.01) << t;
  }
  EXPECT_EQ(Decoded<messages::WheelGyro>(r.frames, MessageId::kWheelGyroR).size(), 1000u);
}

TEST_F(FaultInjectorTest, AxleSignTurnsOneWheelsSensorRoundGyroZAndGravitysRotationRunBackwards) {
  const InjectionResult r = Inject({"axle-sign:right@1"});
  ExpectCleanSequences(r.frames);
  for (const auto& [t, g] : Decoded<messages::WheelGyro>(r.frames, MessageId::kWheelGyroR)) {
    const bool on = t >= 1.0;
    EXPECT_NEAR(g.gyro_z_radps, on ? 9.0 : -9.0, 1e-3) << t;
    EXPECT_NEAR(g.gyro_y_radps, on ? 0.2 : -0.2, 1e-3) << t;
    EXPECT_NEAR(g.gyro_x_radps, -0.1, 1e-3) << t;
  }
  for (const auto& [t, a] : Decoded<messages::WheelAccel>(r.frames, MessageId::kWheelAccelR)) {
    EXPECT_NEAR(a.acc_y_mps2, t >= 1.0 ? 2.0 : -2.0, 0.01) << t;
    EXPECT_NEAR(a.acc_x_mps2, -1.0, 0.01) << t;
  }
  // The other wheel is untouched.
  for (const auto& [t, g] : Decoded<messages::WheelGyro>(r.frames, MessageId::kWheelGyroL)) EXPECT_GT(g.gyro_z_radps, 8.9);
}

TEST_F(FaultInjectorTest, GyroZeroReadsZeroOnAllAxesForTheDurationOnly) {
  const InjectionResult r = Inject({"gyro-zero:left@2:1"});
  EXPECT_EQ(r.effects.at(0).frames_changed, 100u);
  EXPECT_NEAR(r.effects.at(0).first_s, 2.0, 1e-9);
  EXPECT_NEAR(r.effects.at(0).last_s, 2.99, 1e-9);
  ExpectCleanSequences(r.frames);
  for (const auto& [t, g] : Decoded<messages::WheelGyro>(r.frames, MessageId::kWheelGyroL)) {
    if (InWindow(t, 2.0, 3.0)) {
      EXPECT_EQ(g.gyro_x_radps, 0.0);
      EXPECT_EQ(g.gyro_y_radps, 0.0);
      EXPECT_EQ(g.gyro_z_radps, 0.0);
    } else {
      EXPECT_GT(g.gyro_z_radps, 8.9) << t;
    }
  }
}

TEST_F(FaultInjectorTest, GyroStuckHoldsItsValuesAtOnset) {
  const InjectionResult r = Inject({"gyro-stuck@5:2"});
  ExpectCleanSequences(r.frames);
  for (const auto& [t, g] : Decoded<messages::WheelGyro>(r.frames, MessageId::kWheelGyroL)) {
    EXPECT_NEAR(g.gyro_z_radps, InWindow(t, 5.0, 7.0) ? 9.5 : 9.0 + 0.001 * std::round(t * 100), 0.002) << t;
  }
}

TEST_F(FaultInjectorTest, GyroNoiseIsLargeWhiteNoiseAndTheSameForTheSameSeed) {
  const InjectionResult r = Inject({"gyro-noise@1:5=1.5"}, 7);
  ExpectCleanSequences(r.frames);
  double sum2 = 0.0;
  int n = 0;
  for (const auto& [t, g] : Decoded<messages::WheelGyro>(r.frames, MessageId::kWheelGyroL)) {
    if (!InWindow(t, 1.0, 6.0)) continue;
    const double e = g.gyro_z_radps - (9.0 + 0.001 * std::round(t * 100));
    sum2 += e * e;
    ++n;
  }
  ASSERT_EQ(n, 500);
  EXPECT_NEAR(std::sqrt(sum2 / n), 1.5, 0.2);
  const InjectionResult again = Inject({"gyro-noise@1:5=1.5"}, 7), other = Inject({"gyro-noise@1:5=1.5"}, 8);
  ASSERT_EQ(again.frames.size(), r.frames.size());
  bool same = true, differs = false;
  for (size_t i = 0; i < r.frames.size(); ++i) {
    same = same && r.frames[i].frame == again.frames[i].frame;
    differs = differs || !(r.frames[i].frame == other.frames[i].frame);
  }
  EXPECT_TRUE(same);
  EXPECT_TRUE(differs);
}

TEST_F(FaultInjectorTest, GyroDriftRampsGyroZsBias) {
  const InjectionResult r = Inject({"gyro-drift:right@2:4=0.05"});
  ExpectCleanSequences(r.frames);
  for (const auto& [t, g] : Decoded<messages::WheelGyro>(r.frames, MessageId::kWheelGyroR)) {
    const double ramp = InWindow(t, 2.0, 6.0) ? 0.05 * (std::round(t * 100) * 0.01 - 2.0) : 0.0;
    EXPECT_NEAR(g.gyro_z_radps, -9.0 + ramp, 0.002) << t;
  }
}

TEST_F(FaultInjectorTest, WheelSlipSpinsOneWheelFaster) {
  const InjectionResult r = Inject({"wheel-slip:left@2:1"});
  ExpectCleanSequences(r.frames);
  for (const auto& [t, g] : Decoded<messages::WheelGyro>(r.frames, MessageId::kWheelGyroL)) {
    const double v = 9.0 + 0.001 * std::round(t * 100);
    EXPECT_NEAR(g.gyro_z_radps, InWindow(t, 2.0, 3.0) ? 1.3 * v : v, 0.002) << t;
  }
}

TEST_F(FaultInjectorTest, SpeedoZeroStuckAndScaleChangeTheReadingInWholeKph) {
  for (const auto& [spec, want] : std::vector<std::pair<std::string, double>>{
           {"speedo-zero@2:3", 0.0}, {"speedo-stuck@2:3", 32.0}, {"speedo-scale@2:3=-10", -1.0}}) {
    const InjectionResult r = Inject({spec});
    EXPECT_EQ(r.effects.at(0).frames_changed, 150u) << spec;
    ExpectCleanSequences(r.frames);
    for (const auto& [t, s] : Decoded<messages::Speedometer>(r.frames, MessageId::kSpeedometer)) {
      const double reading = 30.0 + std::floor(t + 1e-6);
      const double expected = !InWindow(t, 2.0, 5.0) ? reading : want >= 0.0 ? want : std::floor(reading * 0.9);
      EXPECT_EQ(s.speed_kph, expected) << spec << " at " << t;
    }
  }
}

TEST_F(FaultInjectorTest, CounterJumpSkipsTheCounterWithACorrectCrcAndTheSamePayload) {
  const InjectionResult r = Inject({"counter-jump:left@2:1"});
  EXPECT_EQ(r.effects.at(0).frames_changed, 200u);  // gyro and accelerometer
  const auto v = Receive(r.frames);
  EXPECT_EQ(v.at(MessageId::kWheelGyroL).bad_crc, 0);
  // Every frame of the window jumps 4 ahead of the last; the first after it is back in step (100 x 4 = 0 mod 16).
  EXPECT_EQ(v.at(MessageId::kWheelGyroL).jumps, 100);
  EXPECT_EQ(v.at(MessageId::kWheelGyroR).jumps, 0);
  for (const auto& [t, g] : Decoded<messages::WheelGyro>(r.frames, MessageId::kWheelGyroL)) {
    EXPECT_NEAR(g.gyro_z_radps, 9.0 + 0.001 * std::round(t * 100), 0.002) << t;
  }
}

TEST_F(FaultInjectorTest, DuplicateSendsEveryFrameTwiceWithTheSameCounter) {
  const InjectionResult r = Inject({"duplicate:speedo@2:1"});
  EXPECT_EQ(r.effects.at(0).frames_added, 50u);
  EXPECT_EQ(r.frames.size(), log_.size() + 50);
  const auto v = Receive(r.frames);
  EXPECT_EQ(v.at(MessageId::kSpeedometer).repeats, 50);
  EXPECT_EQ(v.at(MessageId::kSpeedometer).jumps, 0);
  EXPECT_EQ(v.at(MessageId::kSpeedometer).bad_crc, 0);
  // The copy follows its original at once, with the same stamp and bytes.
  int pairs = 0;
  for (size_t i = 1; i < r.frames.size(); ++i) {
    if (r.frames[i].frame == r.frames[i - 1].frame && r.frames[i].t_ns == r.frames[i - 1].t_ns) ++pairs;
  }
  EXPECT_EQ(pairs, 50);
}

TEST_F(FaultInjectorTest, RandomPayloadIsRandomBytesThatAreNotReSigned) {
  const InjectionResult r = Inject({"random-payload@1:8"});
  int bad = 0, total = 0;
  for (const auto& [id, v] : Receive(r.frames)) {
    bad += v.bad_crc;
    total += v.ok + v.bad_crc + v.jumps + v.repeats;
  }
  const uint64_t changed = r.effects.at(0).frames_changed;
  EXPECT_GT(changed, 3000u);
  EXPECT_EQ(total, static_cast<int>(log_.size()));
  // About 1 in 256 random payloads passes CRC-8 by chance.
  EXPECT_GT(bad, static_cast<int>(changed * 0.98));
  EXPECT_LT(bad, static_cast<int>(changed));
}

TEST_F(FaultInjectorTest, ForgedPayloadIsRandomValuesWithACorrectCrcAndCounter) {
  const InjectionResult r = Inject({"forged-payload@2:2"});
  ExpectCleanSequences(r.frames);
  int far = 0;
  for (const auto& [t, g] : Decoded<messages::WheelGyro>(r.frames, MessageId::kWheelGyroL)) {
    if (InWindow(t, 2.0, 4.0)) far += std::abs(g.gyro_z_radps - 9.0) > 1.0;
  }
  EXPECT_GT(far, 180);  // uniform over +-41 rad/s
  for (const auto& [t, s] : Decoded<messages::GnssStatus>(r.frames, MessageId::kGnssStatus)) {
    EXPECT_LE(s.fix_type, 6);  // within the DBC's range
  }
}

TEST_F(FaultInjectorTest, BadCrcCorruptsTheCrcOfEveryFrameOfTheTarget) {
  const InjectionResult r = Inject({"bad-crc:gnss@2:2"});
  const auto v = Receive(r.frames);
  EXPECT_EQ(v.at(MessageId::kGnssFix).bad_crc, 10);
  EXPECT_EQ(v.at(MessageId::kGnssStatus).bad_crc, 10);
  EXPECT_EQ(v.at(MessageId::kGnssVel).bad_crc, 10);
  EXPECT_EQ(v.at(MessageId::kWheelGyroL).bad_crc, 0);
  EXPECT_EQ(r.effects.at(0).frames_changed, 30u);
}

TEST_F(FaultInjectorTest, FutureStampMovesOneFrameFarAheadAndKeepsItsPlaceInTheLog) {
  const InjectionResult r = Inject({"future-stamp@3"});
  EXPECT_EQ(r.effects.at(0).frames_restamped, 1u);
  ASSERT_EQ(r.frames.size(), log_.size());
  ASSERT_EQ(r.received_ns.size(), log_.size());
  int moved = 0;
  for (size_t i = 0; i < log_.size(); ++i) {
    EXPECT_TRUE(r.frames[i].frame == log_[i].frame);
    EXPECT_EQ(r.received_ns[i], log_[i].t_ns);
    if (r.frames[i].t_ns != log_[i].t_ns) {
      ++moved;
      EXPECT_EQ(r.frames[i].t_ns - log_[i].t_ns, 1000'000'000'000LL);
      EXPECT_EQ(log_[i].t_ns, kT0Ns + 3'000'000'000LL);  // the first frame at 3 s
    }
  }
  EXPECT_EQ(moved, 1);
}

TEST_F(FaultInjectorTest, SilenceDropsEveryFrameOfTheTargetAndTheCounterShowsTheGap) {
  const InjectionResult r = Inject({"silence@4:2"});
  EXPECT_EQ(r.frames.size() + r.effects.at(0).frames_dropped, log_.size());
  for (const auto& f : r.frames) {
    const double t = static_cast<double>(f.t_ns - kT0Ns) * 1e-9;
    EXPECT_FALSE(InWindow(t, 4.0, 6.0)) << t;
  }
  const auto v = Receive(r.frames);
  EXPECT_EQ(v.at(MessageId::kWheelGyroL).jumps, 1);
  EXPECT_EQ(v.at(MessageId::kSpeedometer).jumps, 1);
}

TEST_F(FaultInjectorTest, ClockStepMovesEveryStampFromOnsetOn) {
  const InjectionResult r = Inject({"clock-step@5=-100"});
  ASSERT_EQ(r.frames.size(), log_.size());
  for (size_t i = 0; i < log_.size(); ++i) {
    const bool after = log_[i].t_ns >= kT0Ns + 5'000'000'000LL;
    EXPECT_EQ(r.frames[i].t_ns - log_[i].t_ns, after ? -100'000'000'000LL : 0) << i;
    EXPECT_EQ(r.received_ns[i], log_[i].t_ns) << i;
  }
  ExpectCleanSequences(r.frames);
}

TEST_F(FaultInjectorTest, GnssJumpMovesEveryFixByTheMagnitude) {
  const InjectionResult r = Inject({"gnss-jump@2:2=80"});
  EXPECT_EQ(r.effects.at(0).frames_changed, 10u);
  ExpectCleanSequences(r.frames);
  const auto fixes = Decoded<messages::GnssFix>(r.frames, MessageId::kGnssFix);
  ASSERT_EQ(fixes.size(), 50u);
  for (size_t i = 0; i < fixes.size(); ++i) {
    const auto& [t, fix] = fixes[i];
    const double lat0 = 22.3149 + 1e-6 * 20 * static_cast<double>(i);
    const double north = (fix.lat_deg - lat0) * M_PI / 180.0 * 6'371'000.0;
    const double east = (fix.lon_deg - 87.3105) * M_PI / 180.0 * 6'371'000.0 * std::cos(lat0 * M_PI / 180.0);
    EXPECT_NEAR(std::hypot(north, east), InWindow(t, 2.0, 4.0) ? 80.0 : 0.0, 0.05) << t;
  }
}

TEST_F(FaultInjectorTest, GnssOutageDropsTheReceiversFramesOnly) {
  const InjectionResult r = Inject({"gnss-outage@2:2"});
  EXPECT_EQ(r.effects.at(0).frames_dropped, 30u);
  EXPECT_EQ(Decoded<messages::GnssFix>(r.frames, MessageId::kGnssFix).size(), 40u);
  EXPECT_EQ(Decoded<messages::WheelGyro>(r.frames, MessageId::kWheelGyroL).size(), 1000u);
}

TEST_F(FaultInjectorTest, CompassStuckHoldsTheHeadingAtOnset) {
  const InjectionResult r = Inject({"compass-stuck@2:3"});
  ExpectCleanSequences(r.frames);
  for (const auto& [t, h] : Decoded<messages::InsHeading>(r.frames, MessageId::kInsHeading)) {
    const double k = std::round((t - 0.007) * 100);
    EXPECT_NEAR(h.yaw_deg, InWindow(t, 2.0, 5.0) ? 110.0 : 90.0 + 0.1 * k, 0.006) << t;
  }
}

TEST_F(FaultInjectorTest, EveryKindChangesTheLogAndTwoFaultsCombine) {
  for (FaultKind k : AllFaultKinds()) {
    const std::string spec = std::string(ToString(k)) + "@2" + (IsOneShot(k) ? "" : ":3");
    const InjectionResult r = Inject({spec});
    const FaultEffect& e = r.effects.at(0);
    EXPECT_GT(e.frames_changed + e.frames_dropped + e.frames_added + e.frames_restamped, 0u) << spec;
    EXPECT_NE(r.Summary().find(e.spec + ": "), std::string::npos) << r.Summary();
  }
  const InjectionResult both = Inject({"gyro-zero:left@2:2", "swap-wheels@3:2"});
  ExpectCleanSequences(both.frames);
  // From 3 s to 4 s the zeroed left gyro goes out as the right one.
  for (const auto& [t, g] : Decoded<messages::WheelGyro>(both.frames, MessageId::kWheelGyroR)) {
    if (InWindow(t, 3.0, 4.0)) {
      EXPECT_EQ(g.gyro_z_radps, 0.0) << t;
    } else if (InWindow(t, 4.0, 5.0)) {
      EXPECT_GT(g.gyro_z_radps, 8.9) << t;
    }
  }
}

TEST_F(FaultInjectorTest, HoldsOrDriftsTheYawRateSensorWithItsSequenceWhole) {
  const InjectionResult stuck = Inject({"yaw-rate-stuck@2:3"});
  ExpectCleanSequences(stuck.frames);
  std::optional<double> held;
  size_t n = 0;
  for (const auto& [t, y] : Decoded<messages::YawRate>(stuck.frames, MessageId::kYawRate)) {
    if (!InWindow(t, 2.0, 5.0)) continue;
    if (!held) held = y.value;
    EXPECT_NEAR(y.value, *held, 1e-9) << t;
    ++n;
  }
  EXPECT_EQ(n, 150u);  // 50 Hz for 3 s
  const InjectionResult drift = Inject({"yaw-rate-drift@2:3=0.5"});
  ExpectCleanSequences(drift.frames);
  for (const auto& [t, y] : Decoded<messages::YawRate>(drift.frames, MessageId::kYawRate)) {
    const double k = std::round((t - 0.005) / 0.01);  // the frame's k in SetUp
    const double clean = 1.0 + 0.01 * std::fmod(k, 7.0);
    const double offset = InWindow(t, 2.0, 5.0) ? 0.5 * (t - 2.0) : 0.0;
    EXPECT_NEAR(y.value, clean + offset, 0.011) << t << ": 0.5 deg/s more each second of the fault, at the DBC's 0.01";
  }
}

TEST_F(FaultInjectorTest, AFaultAfterTheLogsEndIsAUsageError) {
  auto r = InjectFaults(log_, catalog_, {Spec("gyro-zero@20:1")}, 1);
  ASSERT_FALSE(r);
  EXPECT_EQ(r.kind(), ErrorKind::kUsage);
  EXPECT_NE(r.error().find("gyro-zero:left@20:1: starts after the log's end (9.9"), std::string::npos) << r.error();
}

TEST_F(FaultInjectorTest, InjectingIntoALogFileWritesWhatTheInjectorReturns) {
  const auto dir = std::filesystem::temp_directory_path() / ("rimodo_fault_injector_test_" + std::to_string(getpid()));
  std::filesystem::create_directories(dir);
  {
    auto w = can::CandumpWriter::Create(dir / "in.log");
    ASSERT_TRUE(w);
    for (const auto& f : log_) w->Write(f);
    ASSERT_TRUE(w->Close().ok());
  }
  auto r = InjectFaultsIntoLog(dir / "in.log", dir / "in.log", catalog_, {Spec("gyro-zero@2:1")}, 1);
  ASSERT_TRUE(r) << r.error();
  auto reader = can::CandumpReader::Open(dir / "in.log");
  ASSERT_TRUE(reader);
  size_t i = 0;
  while (auto f = reader->Next()) {
    ASSERT_LT(i, r->frames.size());
    EXPECT_TRUE(f->frame == r->frames[i].frame);
    EXPECT_EQ(f->t_ns, r->frames[i].t_ns);
    ++i;
  }
  EXPECT_EQ(i, r->frames.size());
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace rimodo::sim
