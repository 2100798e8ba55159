#include "dbc/secoc.h"

#include <gtest/gtest.h>

#include <random>
#include <vector>

namespace rimodo::dbc {
namespace {

std::vector<uint8_t> Hex(std::string_view hex) {
  std::vector<uint8_t> out;
  for (size_t i = 0; i + 1 < hex.size(); i += 2) out.push_back(static_cast<uint8_t>(std::stoi(std::string(hex.substr(i, 2)), nullptr, 16)));
  return out;
}

const SecOcKey kRfcKey = *ParseSecOcKey("2b7e1516 28aed2a6 abf71588 09cf4f3c");

Cmac MakeCmac(const SecOcKey& key) {
  auto cmac = Cmac::Create(key);
  EXPECT_TRUE(cmac) << cmac.error();
  return std::move(*cmac);
}

// RFC 4493 section 4, examples 1-4: the CMAC is AES-128-CMAC, not something like it.
TEST(Cmac, GivesTheFourTestVectorsOfRfc4493) {
  auto cmac = Cmac::Create(kRfcKey);
  ASSERT_TRUE(cmac) << cmac.error();
  const std::vector<uint8_t> m = Hex(
      "6bc1bee22e409f96e93d7e117393172aae2d8a571e03ac9c9eb76fac45af8e5130c81c46a35ce411e5fbc1191a0a52ef"
      "f69f2445df4f9b17ad2b417be66c3710");
  const struct {
    size_t length;
    const char* mac;
  } cases[] = {{0, "bb1d6929e95937287fa37d129b756746"},
               {16, "070a16b46b4d4144f79bdd9dd04a287c"},
               {40, "dfa66747de9ae63030ca32611497c827"},
               {64, "51f0bebf7e3b9d92fc49741779363cfe"}};
  for (const auto& c : cases) {
    const auto mac = cmac->Compute({std::span<const uint8_t>(m.data(), c.length)});
    EXPECT_EQ(std::vector<uint8_t>(mac.begin(), mac.end()), Hex(c.mac)) << c.length << " bytes";
  }
  // Split into parts, the same MAC (the authenticator is data ID || payload || freshness).
  const auto whole = cmac->Compute({std::span<const uint8_t>(m.data(), 40)});
  const auto parts = cmac->Compute({std::span<const uint8_t>(m.data(), 2), std::span<const uint8_t>(m.data() + 2, 30),
                                    std::span<const uint8_t>(m.data() + 32, 8)});
  EXPECT_EQ(whole, parts);
}

TEST(SecOcKey, IsReadAs32HexDigitsAndAnythingElseIsAConfigErrorThatSaysWhy) {
  EXPECT_TRUE(ParseSecOcKey("000102030405060708090a0b0c0d0e0f\n"));
  EXPECT_EQ((*ParseSecOcKey("000102030405060708090A0B0C0D0E0F"))[15], 0x0F);
  auto short_key = ParseSecOcKey("0001");
  ASSERT_FALSE(short_key);
  EXPECT_EQ(short_key.kind(), ErrorKind::kConfig);
  EXPECT_NE(short_key.error().find("found 4"), std::string::npos) << short_key.error();
  EXPECT_FALSE(ParseSecOcKey("000102030405060708090a0b0c0d0e0f00"));
  EXPECT_FALSE(ParseSecOcKey("zz0102030405060708090a0b0c0d0e0f"));
}

class SignedStream : public ::testing::Test {
 protected:
  SecOcLayout layout_;
  SecOcSigner signer_{MakeCmac(kRfcKey), layout_};
  SecOcVerifier verifier_{MakeCmac(kRfcKey), SecOcLayout{}};
  std::vector<uint8_t> payload_ = {0x10, 0x20, 0x30, 0x40, 0x50, 0x60, 0x70, 0x80};
};

TEST_F(SignedStream, AcceptsEachSignedFrameOnceAndRefusesItsReplay) {
  std::vector<SecOcSigner::Signed> sent;
  for (int k = 0; k < 100; ++k) {
    payload_[0] = static_cast<uint8_t>(k);
    sent.push_back(*signer_.Sign(0x0110, payload_));
    EXPECT_EQ(verifier_.Verify(0x0110, payload_, sent.back().freshness, sent.back().mac), SecOcVerdict::kAuthentic)
        << k;
    EXPECT_LT(sent.back().mac, 1u << 24);
  }
  payload_[0] = 50;
  EXPECT_EQ(verifier_.Verify(0x0110, payload_, sent[50].freshness, sent[50].mac), SecOcVerdict::kReplayed);
  payload_[0] = 99;
  EXPECT_EQ(verifier_.Verify(0x0110, payload_, sent[99].freshness, sent[99].mac), SecOcVerdict::kReplayed);
  EXPECT_EQ(verifier_.counters().authentic, 100u);
  EXPECT_EQ(verifier_.counters().replayed, 2u);
  EXPECT_EQ(verifier_.latest().at(0x0110), sent.back().freshness);
}

TEST_F(SignedStream, RefusesAChangedPayloadAChangedDataIdAnotherKeyAndEveryOneBitChangeOfTheMac) {
  const auto s = *signer_.Sign(0x0110, payload_);
  auto changed = payload_;
  changed[3] ^= 0x01;  // a doubled GYRO_Z with its CRC recomputed would be such a change
  EXPECT_EQ(verifier_.Verify(0x0110, changed, s.freshness, s.mac), SecOcVerdict::kBadMac);
  EXPECT_EQ(verifier_.Verify(0x0111, payload_, s.freshness, s.mac), SecOcVerdict::kBadMac);
  for (int bit = 0; bit < 24; ++bit) {
    EXPECT_EQ(verifier_.Verify(0x0110, payload_, s.freshness, s.mac ^ (uint64_t{1} << bit)), SecOcVerdict::kBadMac)
        << bit;
  }
  SecOcKey other = kRfcKey;
  other[0] ^= 0x80;
  SecOcSigner forger(MakeCmac(other), layout_, s.freshness);
  const auto forged = *forger.Sign(0x0110, payload_);
  EXPECT_EQ(verifier_.Verify(0x0110, payload_, forged.freshness, forged.mac), SecOcVerdict::kBadMac);
  // None of those moved the freshness: the genuine frame is still accepted.
  EXPECT_EQ(verifier_.Verify(0x0110, payload_, s.freshness, s.mac), SecOcVerdict::kAuthentic);
  EXPECT_EQ(verifier_.counters().bad_mac, 27u);
}

TEST_F(SignedStream, TakesGapsFromLostFramesAndASignerThatRanOutRefusesToSign) {
  SecOcSigner::Signed s{};
  for (int k = 0; k < 500; ++k) s = *signer_.Sign(0x0110, payload_);  // 499 lost on the way
  EXPECT_EQ(verifier_.Verify(0x0110, payload_, s.freshness, s.mac), SecOcVerdict::kAuthentic);
  SecOcLayout narrow;
  narrow.freshness_bits = 16;
  SecOcSigner nearly_out(MakeCmac(kRfcKey), narrow, 0xFFFF);
  EXPECT_TRUE(nearly_out.Sign(0x0110, payload_));
  auto out = nearly_out.Sign(0x0110, payload_);
  ASSERT_FALSE(out);
  EXPECT_NE(out.error().find("a new key is due"), std::string::npos) << out.error();
}

TEST_F(SignedStream, AfterARestartFromThePersistedFreshnessAFrameRecordedBeforeIsStillAReplay) {
  SecOcSigner::Signed old{};
  for (int k = 0; k < 20; ++k) {
    old = *signer_.Sign(0x0300, payload_);
    ASSERT_EQ(verifier_.Verify(0x0300, payload_, old.freshness, old.mac), SecOcVerdict::kAuthentic);
  }
  SecOcVerifier restarted(MakeCmac(kRfcKey), SecOcLayout{});
  for (const auto& [id, latest] : verifier_.latest()) restarted.Restore(id, latest);
  EXPECT_EQ(restarted.Verify(0x0300, payload_, old.freshness, old.mac), SecOcVerdict::kReplayed);
  const auto next = *signer_.Sign(0x0300, payload_);
  EXPECT_EQ(restarted.Verify(0x0300, payload_, next.freshness, next.mac), SecOcVerdict::kAuthentic);
}

TEST(SecOcLayout, NamesTheFieldOutsideItsRange) {
  SecOcLayout l;
  l.mac_bits = 16;
  EXPECT_NE(l.Check().message().find("security.mac_bits"), std::string::npos);
  l = SecOcLayout{};
  l.freshness_bits = 8;
  EXPECT_NE(l.Check().message().find("security.freshness_bits"), std::string::npos);
}

}  // namespace
}  // namespace rimodo::dbc
