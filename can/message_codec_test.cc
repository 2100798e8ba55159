#include "can/message_codec.h"

#include <gtest/gtest.h>

namespace rimodo::can {
namespace {

constexpr const char* kDbc = R"(VERSION ""
BU_: A B
BO_ 256 PROTECTED: 8 A
 SG_ CRC : 0|8@1+ (1,0) [0|255] "" B
 SG_ COUNTER : 8|4@1+ (1,0) [0|15] "" B
 SG_ VALUE : 16|16@1- (0.01,0) [-300|300] "" B
BO_ 257 PLAIN: 2 A
 SG_ VALUE : 0|16@1+ (1,0) [0|65535] "" B
BA_DEF_ BO_ "E2EDataID" INT 0 65535;
BA_ "E2EDataID" BO_ 256 256;
)";

class MessageCodecTest : public ::testing::Test {
 protected:
  MessageCodecTest() : db_(dbc::Database::LoadString(kDbc, "test.dbc").value()) {}
  // VALUE of a PROTECTED frame, decoded by a codec of its own.
  std::optional<double> rx_value(const Frame& f) {
    MessageCodec rx(db_);
    auto d = rx.Decode(f);
    return d ? d->result.Get("VALUE") : std::nullopt;
  }
  dbc::Database db_;
};

TEST_F(MessageCodecTest, RoundTripsAProtectedMessageAndCountsUp) {
  MessageCodec tx(db_), rx(db_);
  for (int i = 0; i < 20; ++i) {
    auto f = tx.Encode("PROTECTED", {{"VALUE", 1.5 * i}});
    ASSERT_TRUE(f) << f.error();
    EXPECT_EQ(f->data[1] & 0xF, i % 16);
    auto d = rx.Decode(*f);
    ASSERT_TRUE(d) << d.error();
    EXPECT_EQ(d->e2e, E2eResult::kOk) << i;
    EXPECT_NEAR(*d->result.Get("VALUE"), 1.5 * i, 1e-9);
  }
}

TEST_F(MessageCodecTest, FlagsACorruptPayloadAsABadCrc) {
  MessageCodec tx(db_), rx(db_);
  auto f = tx.Encode("PROTECTED", {{"VALUE", 2.0}});
  ASSERT_TRUE(f);
  f->data[3] ^= 0x01;
  EXPECT_EQ(rx.Decode(*f)->e2e, E2eResult::kBadCrc);
}

TEST_F(MessageCodecTest, ReportsTheGapWhenFramesAreLost) {
  MessageCodec tx(db_), rx(db_);
  ASSERT_EQ(rx.Decode(tx.Encode("PROTECTED", {}).value())->e2e, E2eResult::kOk);
  (void)tx.Encode("PROTECTED", {});
  (void)tx.Encode("PROTECTED", {});
  auto d = rx.Decode(tx.Encode("PROTECTED", {}).value());
  EXPECT_EQ(d->e2e, E2eResult::kCounterJump);
  EXPECT_EQ(d->counter_gap, 3);
}

TEST_F(MessageCodecTest, LeavesUnprotectedMessagesAlone) {
  MessageCodec tx(db_), rx(db_);
  auto f = tx.Encode("PLAIN", {{"VALUE", 513}});
  ASSERT_TRUE(f);
  EXPECT_EQ(f->len, 2);
  EXPECT_EQ(f->data[0], 0x01);
  EXPECT_EQ(f->data[1], 0x02);
  EXPECT_EQ(rx.Decode(*f)->e2e, E2eResult::kUnprotected);
}

TEST_F(MessageCodecTest, NamesTheFrameWhoseIdIsUnknown) {
  MessageCodec rx(db_);
  Frame f;
  f.id = 0x7AB;
  f.len = 1;
  auto d = rx.Decode(f);
  ASSERT_FALSE(d);
  EXPECT_NE(d.error().find("7AB#00"), std::string::npos) << d.error();
}

TEST_F(MessageCodecTest, EncodesBySignalTheFramesItEncodesByNameAndRefusesWhatItRefuses) {
  // The allocation-free form (the daemon's outputs) and the by-name form give the same frames,
  // COUNTER and CRC included, and the same refusals.
  MessageCodec by_name(db_), by_signal(db_);
  const dbc::Message& m = *db_.FindMessage("PROTECTED");
  const dbc::Signal* value = m.FindSignal("VALUE");
  for (double v : {0.0, -1.25, 299.99, 7.0}) {
    auto a = by_name.Encode("PROTECTED", {{"VALUE", v}});
    const dbc::SignalValue given[] = {{value, v}};
    auto b = by_signal.Encode(m, given);
    ASSERT_TRUE(a && b);
    EXPECT_EQ(*a, *b) << v;
  }
  const dbc::SignalValue out_of_range[] = {{value, 400.0}};
  EXPECT_FALSE(by_signal.Encode(m, out_of_range));
  EXPECT_FALSE(by_name.Encode("PROTECTED", {{"VALUE", 400.0}}));
  auto clamped = by_signal.Encode(m, out_of_range, {dbc::RangePolicy::kClamp});
  ASSERT_TRUE(clamped);
  EXPECT_NEAR(*rx_value(*clamped), 300.0, 1e-9);
  const dbc::Message& plain = *db_.FindMessage("PLAIN");
  const dbc::SignalValue of_another_message[] = {{value, 1.0}};
  EXPECT_FALSE(by_signal.Encode(plain, of_another_message));
}

TEST_F(MessageCodecTest, DecodesIntoAReusedFrameWhatDecodeGives) {
  MessageCodec tx(db_), rx(db_), rx_into(db_);
  DecodedFrame into;
  for (int i = 0; i < 6; ++i) {
    auto f = i == 3 ? tx.Encode("PLAIN", {{"VALUE", 9}}) : tx.Encode("PROTECTED", {{"VALUE", 0.5 * i}});
    ASSERT_TRUE(f);
    if (i == 4) f->data[2] ^= 0x10;  // a bad CRC
    auto d = rx.Decode(*f);
    ASSERT_TRUE(d);
    ASSERT_TRUE(rx_into.DecodeInto(*f, &into).ok());
    EXPECT_EQ(into.message, d->message);
    EXPECT_EQ(into.e2e, d->e2e) << i;
    EXPECT_EQ(into.counter_gap, d->counter_gap) << i;
    ASSERT_EQ(into.result.signals.size(), d->result.signals.size());
    for (size_t k = 0; k < into.result.signals.size(); ++k) {
      EXPECT_EQ(into.result.signals[k].signal, d->result.signals[k].signal);
      EXPECT_EQ(into.result.signals[k].value, d->result.signals[k].value);
    }
  }
  Frame unknown;
  unknown.id = 0x7FF;
  EXPECT_FALSE(rx_into.DecodeInto(unknown, &into).ok());
}

}  // namespace
}  // namespace rimodo::can
