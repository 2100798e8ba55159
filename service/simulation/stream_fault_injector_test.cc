// The fault injector's wheel faults frame by frame (stream_fault_injector.h).
#include "service/simulation/stream_fault_injector.h"

#include <gtest/gtest.h>

#include "service/node/databases.h"

namespace rimodo::service {
namespace {

using messages::MessageId;
using messages::Side;

class StreamFaults : public ::testing::Test {
 protected:
  std::unique_ptr<Databases> dbs = std::move(LoadDatabases(ServiceConfig{}, {.require_dbw = true})).value();
  const messages::Catalog& catalog = dbs->catalog;
  can::MessageCodec tx{dbs->rimodo}, rx{dbs->rimodo};

  // The car's gyro frame of one wheel: GYRO_Z `z`, its own COUNTER sequence (tx's).
  can::Frame Gyro(Side side, double z) {
    return *catalog.Encode(messages::WheelGyro{side, 0.1, 0.2, z, 0, false}, tx);
  }
  StreamFaultInjector Make(const std::vector<std::string>& specs) {
    std::vector<sim::FaultSpec> faults;
    for (const std::string& s : specs) faults.push_back(*sim::ParseFaultSpec(s));
    return std::move(StreamFaultInjector::Create(catalog, faults)).value();
  }
  // What rimodo decodes: the message, GYRO_Z and the E2E verdict with its COUNTER step.
  struct Seen {
    MessageId id;
    double z;
    can::E2eResult e2e;
    int gap;
  };
  Seen Receive(const can::Frame& f) {
    auto d = rx.Decode(f);
    EXPECT_TRUE(d);
    if (!d) return {MessageId::kWheelGyroL, NAN, can::E2eResult::kBadCrc, -1};
    auto g = catalog.Decode<messages::WheelGyro>(*d);
    return {*catalog.Identify(d->message), g ? g->gyro_z_radps : NAN, d->e2e, d->counter_gap};
  }
};

TEST_F(StreamFaults, SwapsTheWheelsFramesFromItsStartWithTheirCountersInSequence) {
  StreamFaultInjector inj = Make({"swap-wheels@1"});
  for (int k = 0; k < 400; ++k) {  // 200 Hz for 2 s: left at +5 rad/s, right at -5 (mirrored)
    const double t = k / 200.0;
    for (Side side : {Side::kLeft, Side::kRight}) {
      const can::Frame sent = Gyro(side, side == Side::kLeft ? 5.0 : -5.0);
      const can::Frame out = inj.Apply(t, sent);
      const Seen seen = Receive(out);
      const bool swapped = t >= 1.0;
      const MessageId own = side == Side::kLeft ? MessageId::kWheelGyroL : MessageId::kWheelGyroR;
      const MessageId other = side == Side::kLeft ? MessageId::kWheelGyroR : MessageId::kWheelGyroL;
      EXPECT_EQ(seen.id, swapped ? other : own) << t;
      EXPECT_NEAR(seen.z, side == Side::kLeft ? 5.0 : -5.0, 1e-3) << t;  // the values travel with the frame
      if (!swapped) {
        EXPECT_EQ(out.data, sent.data) << t;  // untouched before
      }
      // Re-signed and renumbered: rimodo cannot tell by E2E (the first frame of each message: no step).
      if (k > 0) {
        EXPECT_EQ(seen.e2e, can::E2eResult::kOk) << t;
        EXPECT_EQ(seen.gap, 1) << t;
      }
    }
  }
  EXPECT_EQ(inj.frames_changed(), 400u);
}

TEST_F(StreamFaults, ZeroesOneWheelsGyroAndKeepsTheGapOfALostSample) {
  StreamFaultInjector inj = Make({"gyro-zero:left@1:0.5"});
  for (int k = 0; k < 400; ++k) {
    const double t = k / 200.0;
    const can::Frame left = Gyro(Side::kLeft, 5.0);
    if (k == 250) continue;  // this left sample is lost on the way (its COUNTER was spent)
    const Seen l = Receive(inj.Apply(t, left));
    const Seen r = Receive(inj.Apply(t, Gyro(Side::kRight, -5.0)));
    EXPECT_NEAR(l.z, t >= 1.0 && t < 1.5 ? 0.0 : 5.0, 1e-3) << t;
    EXPECT_NEAR(r.z, -5.0, 1e-3) << t;
    if (k > 0) {
      EXPECT_EQ(l.gap, k == 251 ? 2 : 1) << t;
      EXPECT_EQ(l.e2e, k == 251 ? can::E2eResult::kCounterJump : can::E2eResult::kOk) << t;
      EXPECT_EQ(r.e2e, can::E2eResult::kOk) << t;
    }
  }
  EXPECT_EQ(inj.frames_changed(), 99u);  // 100 samples in [1, 1.5) s, one lost
  EXPECT_GT(inj.frames_renumbered(), 0u);  // after the fault: the sequence runs on
}

TEST_F(StreamFaults, HoldsAStuckGyroAndFlipsAnAxleSign) {
  StreamFaultInjector inj = Make({"gyro-stuck:right@0.1", "axle-sign:left@0.1"});
  for (int k = 0; k < 100; ++k) {
    const double t = k / 200.0;
    const Seen l = Receive(inj.Apply(t, Gyro(Side::kLeft, 1.0 + t)));
    const Seen r = Receive(inj.Apply(t, Gyro(Side::kRight, -1.0 - t)));
    EXPECT_NEAR(l.z, t >= 0.1 ? -(1.0 + t) : 1.0 + t, 1e-3) << t;
    EXPECT_NEAR(r.z, t >= 0.1 ? -1.1 : -1.0 - t, 1e-3) << t;
  }
}

TEST_F(StreamFaults, RefusesAFaultItCannotApplyFrameByFrame) {
  auto r = StreamFaultInjector::Create(catalog, {*sim::ParseFaultSpec("speedo-zero@3")});
  ASSERT_FALSE(r);
  EXPECT_EQ(r.kind(), ErrorKind::kUsage);
  EXPECT_NE(r.error().find("speedo-zero"), std::string::npos) << r.error();
}

}  // namespace
}  // namespace rimodo::service
