#include "can/secoc_gate.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <string>
#include <vector>

#include "dbc/database.h"
#include "dbc/e2e.h"

namespace rimodo::can {
namespace {

const dbc::SecOcKey kKey = *dbc::ParseSecOcKey("000102030405060708090a0b0c0d0e0f");

dbc::Cmac MakeCmac(const dbc::SecOcKey& key) {
  auto cmac = dbc::Cmac::Create(key);
  EXPECT_TRUE(cmac) << cmac.error();
  return std::move(*cmac);
}

class SecOcOnTheRimodoDbc : public ::testing::Test {
 protected:
  void SetUp() override {
    auto db = dbc::Database::LoadFile(std::filesystem::path(RIMODO_SOURCE_DIR) / "dbc" / "rimodo.dbc");
    ASSERT_TRUE(db) << db.error();
    db_ = std::move(*db);
    auto directory = dbc::SecOcDirectory::Build(db_);
    ASSERT_TRUE(directory) << directory.error();
    directory_ = std::move(*directory);
  }

  // A WHEEL_GYRO_L frame (id 0x110) with E2E made right, GYRO_Z raw `z`.
  TimedFrame Gyro(int64_t t_ms, int16_t z, uint8_t counter) {
    const dbc::Message* m = db_.FindMessage(0x110, false);
    std::vector<uint8_t> payload(8, 0);
    payload[6] = static_cast<uint8_t>(z);
    payload[7] = static_cast<uint8_t>(z >> 8);
    dbc::E2eProtect(*dbc::FindE2eLayout(*m), payload, counter);
    TimedFrame tf;
    tf.t_ns = t_ms * 1'000'000;
    tf.iface = "can0";
    EXPECT_TRUE(MakeFrame(0x110, false, false, payload, &tf.frame));
    return tf;
  }
  TimedFrame AuthOf(SecOcFrameSigner& signer, const TimedFrame& data) {
    auto auth = signer.AuthFor(data.frame);
    EXPECT_TRUE(auth && auth->has_value());
    return TimedFrame{data.t_ns, data.iface, **auth};
  }
  // Offers each frame; returns GYRO_Z of every frame let through (authenticated or not authenticated at all).
  std::vector<int> Through(SecOcGate& gate, const std::vector<TimedFrame>& frames) {
    std::vector<int> z;
    std::vector<TimedFrame> released;
    for (const TimedFrame& f : frames) {
      released.clear();
      if (gate.Offer(f, &released) == SecOcGate::Route::kNotAuthenticated) released.push_back(f);
      for (const TimedFrame& r : released) z.push_back(static_cast<int16_t>(r.frame.data[6] | r.frame.data[7] << 8));
    }
    return z;
  }

  dbc::Database db_;
  dbc::SecOcDirectory directory_;
};

TEST_F(SecOcOnTheRimodoDbc, AuthenticatesTheWheelGatewaysAndRimodosControlMessagesNotTheGnss) {
  EXPECT_EQ(directory_.layout().freshness_bits, 32);
  EXPECT_EQ(directory_.layout().mac_bits, 24);
  for (uint32_t id : {0x110u, 0x111u, 0x112u, 0x113u, 0x300u, 0x301u, 0x304u, 0x305u, 0x306u, 0x307u, 0x309u}) {
    EXPECT_NE(directory_.ForData(id, false), nullptr) << std::hex << id;
  }
  for (uint32_t id : {0x120u, 0x121u, 0x122u, 0x123u, 0x302u}) EXPECT_EQ(directory_.ForData(id, false), nullptr) << std::hex << id;
  EXPECT_EQ(directory_.ForData(0x110, false)->auth->name, "WHEEL_GATEWAY_AUTH");
  EXPECT_EQ(directory_.ForData(0x300, false)->auth->name, "RIMODO_AUTH");
}

TEST_F(SecOcOnTheRimodoDbc, LetsTheGenuineFramesThroughAndNotOneOfTwoForgedFramesPerGenuineOne) {
  // Issue 18's attack: two forged frames per real one, GYRO_Z doubled, CRC and COUNTER right.
  SecOcFrameSigner gateway(directory_, MakeCmac(kKey));
  SecOcGate gate(directory_, MakeCmac(kKey), {});
  std::vector<TimedFrame> bus;
  std::vector<int> genuine;
  uint8_t counter = 0;
  for (int k = 0; k < 50; ++k) {
    const int16_t z = static_cast<int16_t>(1000 + k);
    const TimedFrame real = Gyro(10 * k, z, counter++);
    genuine.push_back(z);
    if (k % 3 == 1) {
      // The forger's frame slipped in between the genuine frame and its authenticator.
      bus.push_back(real);
      bus.push_back(Gyro(10 * k, static_cast<int16_t>(2 * z), counter++));
      bus.push_back(AuthOf(gateway, real));
    } else {
      bus.push_back(real);
      bus.push_back(AuthOf(gateway, real));
      bus.push_back(Gyro(10 * k + 3, static_cast<int16_t>(2 * z), counter++));
      bus.push_back(Gyro(10 * k + 6, static_cast<int16_t>(2 * z), counter++));
    }
  }
  EXPECT_EQ(Through(gate, bus), genuine);
  EXPECT_EQ(gate.counters().authentic, 50u);
  EXPECT_EQ(gate.counters().bad_mac, 0u);
  EXPECT_GE(gate.counters().unauthenticated, 80u);
}

TEST_F(SecOcOnTheRimodoDbc, RefusesARecordedFrameAndItsAuthenticatorPlayedAgain) {
  SecOcFrameSigner gateway(directory_, MakeCmac(kKey));
  SecOcGate gate(directory_, MakeCmac(kKey), {});
  const TimedFrame first = Gyro(0, 500, 0);
  const TimedFrame first_auth = AuthOf(gateway, first);
  const TimedFrame second = Gyro(10, 600, 1);
  const TimedFrame second_auth = AuthOf(gateway, second);
  EXPECT_EQ(Through(gate, {first, first_auth, second, second_auth, first, first_auth}), (std::vector<int>{500, 600}));
  EXPECT_EQ(gate.counters().replayed, 1u);
}

TEST_F(SecOcOnTheRimodoDbc, RefusesFramesSignedWithAnotherKeyAndAuthenticatorsOfNoKnownMessage) {
  dbc::SecOcKey other = kKey;
  other[5] ^= 1;
  SecOcFrameSigner forger(directory_, MakeCmac(other));
  SecOcGate gate(directory_, MakeCmac(kKey), {});
  const TimedFrame f = Gyro(0, 500, 0);
  EXPECT_TRUE(Through(gate, {f, AuthOf(forger, f)}).empty());
  EXPECT_EQ(gate.counters().bad_mac, 1u);
  TimedFrame stray = AuthOf(forger, f);
  stray.frame.data[0] = 0x7E;  // AUTH_PDU of no message
  std::vector<TimedFrame> released;
  EXPECT_EQ(gate.Offer(stray, &released), SecOcGate::Route::kAuthFrame);
  stray.frame.len = 7;
  EXPECT_EQ(gate.Offer(stray, &released), SecOcGate::Route::kAuthFrame);
  EXPECT_TRUE(released.empty());
  EXPECT_EQ(gate.counters().bad_auth_frame, 2u);
}

TEST(SecOcDirectory, NamesTheMessageThatIsAuthenticatedWithoutAnAuthenticatorMessage) {
  auto db = dbc::Database::LoadString(
      "BU_: GW\nBO_ 16 DATA: 8 GW\n SG_ X : 0|8@1+ (1,0) [0|0] \"\" GW\n"
      "BA_DEF_ BO_ \"SecOC\" INT 0 1;\nBA_DEF_ BO_ \"E2EDataID\" INT 0 65535;\n"
      "BA_ \"SecOC\" BO_ 16 1;\nBA_ \"E2EDataID\" BO_ 16 16;\n",
      "t.dbc");
  ASSERT_TRUE(db);
  auto directory = dbc::SecOcDirectory::Build(*db);
  ASSERT_FALSE(directory);
  EXPECT_EQ(directory.kind(), ErrorKind::kConfig);
  EXPECT_NE(directory.error().find("DATA"), std::string::npos) << directory.error();
  EXPECT_NE(directory.error().find("GW_AUTH"), std::string::npos) << directory.error();
}

}  // namespace
}  // namespace rimodo::can
