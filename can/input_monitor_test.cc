#include "can/input_monitor.h"

#include <gtest/gtest.h>

namespace rimodo::can {
namespace {

constexpr TimeNs kMs = 1'000'000;

TEST(InputMonitor, AnInputIsAbsentUntilItsFirstGoodFrameThenOkThenStaleAfterTenCycles) {
  InputMonitor m(2, {});
  m.SetPeriod(0, 0.010);
  EXPECT_EQ(m.Health(0, 0), InputHealth::kAbsent);
  m.OnFrame(0, FrameVerdict::kOk, 1000 * kMs);
  EXPECT_EQ(m.Health(0, 1099 * kMs), InputHealth::kOk);
  EXPECT_EQ(m.Health(0, 1101 * kMs), InputHealth::kStale);
  EXPECT_EQ(m.Health(1, 1101 * kMs), InputHealth::kAbsent);
}

TEST(InputMonitor, FiveNetBadFramesMakeAnInputInvalidAndGoodOnesHealIt) {
  InputMonitor m(1, {.timeout_periods = 10.0, .max_bad_frames = 5});
  m.OnFrame(0, FrameVerdict::kOk, 0);
  for (int i = 0; i < 4; ++i) m.OnFrame(0, FrameVerdict::kBadCrc, 0);
  EXPECT_EQ(m.Health(0, 0), InputHealth::kOk);
  m.OnFrame(0, FrameVerdict::kTooLong, 0);
  EXPECT_EQ(m.Health(0, 0), InputHealth::kInvalid);
  m.OnFrame(0, FrameVerdict::kOk, 0);
  EXPECT_EQ(m.Health(0, 0), InputHealth::kOk);
  EXPECT_EQ(m.counts(0).bad_crc, 4u);
  EXPECT_EQ(m.counts(0).too_long, 1u);
  EXPECT_EQ(m.counts(0).good, 2u);
}

TEST(InputMonitor, AFrameAfterACounterJumpIsUsedButDoesNotPayItsOwnJumpBack) {
  InputMonitor m(1, {});
  for (int i = 0; i < 5; ++i) m.OnFrame(0, FrameVerdict::kCounterJump, i * kMs);
  EXPECT_EQ(m.Health(0, 5 * kMs), InputHealth::kInvalid);  // five jumps: invalid (they used to cancel out)
  EXPECT_EQ(m.counts(0).counter_jumps, 5u);
  EXPECT_EQ(m.counts(0).good, 5u);
}

TEST(InputMonitor, AMissingSignalCountsAgainstTheInputAndSoDoesTheJumpBeforeIt) {
  InputMonitor m(1, {.timeout_periods = 10.0, .max_bad_frames = 2});
  m.OnMissingSignal(0, FrameVerdict::kCounterJump);
  EXPECT_EQ(m.Health(0, 0), InputHealth::kInvalid);
  EXPECT_EQ(m.counts(0).missing_signals, 1u);
  EXPECT_EQ(m.counts(0).counter_jumps, 1u);
}

TEST(InputMonitor, TheVerdictOnAFrameIsItsLengthFirstThenItsE2e) {
  dbc::Message msg;
  msg.length = 8;
  Frame f;
  f.len = 7;
  EXPECT_EQ(JudgeLength(f, msg), FrameVerdict::kTooShort);
  f.len = 12;
  EXPECT_EQ(JudgeLength(f, msg), FrameVerdict::kTooLong);
  f.len = 8;
  EXPECT_FALSE(JudgeLength(f, msg).has_value());
  DecodedFrame d;
  d.message = &msg;
  d.e2e = E2eResult::kBadCrc;
  EXPECT_EQ(Judge(f, d), FrameVerdict::kBadCrc);
  d.e2e = E2eResult::kUnprotected;
  EXPECT_EQ(Judge(f, d), FrameVerdict::kOk);
  d.e2e = E2eResult::kCounterJump;
  EXPECT_EQ(Judge(f, d), FrameVerdict::kCounterJump);
  EXPECT_TRUE(Usable(FrameVerdict::kCounterJump));
  EXPECT_FALSE(Usable(FrameVerdict::kBadCrc));
  f.len = 7;
  EXPECT_EQ(Judge(f, d), FrameVerdict::kTooShort);
}

TEST(InputMonitorOptions, ATimeoutOrBadFrameLimitOutsideItsSafeRangeIsRefusedByItsKey) {
  EXPECT_NE(InputMonitorOptions{.timeout_periods = 0.0}.Check().message().find("health.timeout_periods"), std::string::npos);
  EXPECT_NE(InputMonitorOptions{.max_bad_frames = 0}.Check().message().find("health.max_bad_frames"), std::string::npos);
  EXPECT_TRUE(InputMonitorOptions{}.Check().ok());
  // Bounded above too: a timeout or a bad-frame limit that large would never flag an input.
  EXPECT_FALSE(InputMonitorOptions{.timeout_periods = 1e9}.Check().ok());
  EXPECT_FALSE(InputMonitorOptions{.max_bad_frames = 1000000}.Check().ok());
  EXPECT_NE(InputMonitorOptions{.max_delta_counter = 15}.Check().message().find("health.max_delta_counter"),
            std::string::npos);
  EXPECT_NE(InputMonitorOptions{.sync_frames = 0}.Check().message().find("health.sync_frames"), std::string::npos);
}

TEST(InputMonitor, ARepeatedCounterIsDiscardedAndOneLostFrameIsTolerated) {
  InputMonitor m(1, {});
  m.SetPeriod(0, 0.010);
  EXPECT_EQ(m.Sequence(0, FrameVerdict::kOk, 1, 0), FrameVerdict::kOk);
  EXPECT_EQ(m.Sequence(0, FrameVerdict::kCounterJump, 0, 10 * kMs), FrameVerdict::kRepeated);
  EXPECT_FALSE(Usable(FrameVerdict::kRepeated));
  EXPECT_EQ(m.Sequence(0, FrameVerdict::kCounterJump, 2, 20 * kMs), FrameVerdict::kCounterJump);  // one lost: used
  EXPECT_EQ(m.Sequence(0, FrameVerdict::kOk, 1, 30 * kMs), FrameVerdict::kOk);
}

TEST(InputMonitor, AJumpBeyondMaxDeltaCounterDiscardsFramesUntilTheSequenceIsGoodAgain) {
  InputMonitor m(1, {.max_delta_counter = 2, .sync_frames = 2});
  m.SetPeriod(0, 0.010);
  EXPECT_EQ(m.Sequence(0, FrameVerdict::kOk, 1, 0), FrameVerdict::kOk);
  EXPECT_EQ(m.Sequence(0, FrameVerdict::kCounterJump, 5, 10 * kMs), FrameVerdict::kWrongSequence);
  EXPECT_EQ(m.Sequence(0, FrameVerdict::kOk, 1, 20 * kMs), FrameVerdict::kWrongSequence);   // one in sequence
  EXPECT_EQ(m.Sequence(0, FrameVerdict::kCounterJump, 3, 30 * kMs), FrameVerdict::kWrongSequence);  // starts over
  EXPECT_EQ(m.Sequence(0, FrameVerdict::kOk, 1, 40 * kMs), FrameVerdict::kWrongSequence);
  EXPECT_EQ(m.Sequence(0, FrameVerdict::kOk, 1, 50 * kMs), FrameVerdict::kOk);  // two in sequence: good again
  m.OnFrame(0, FrameVerdict::kWrongSequence, 60 * kMs);
  EXPECT_EQ(m.counts(0).wrong_sequence, 1u);
}

TEST(InputMonitor, TheFirstFrameAfterTheInputWentStaleStartsANewSequence) {
  InputMonitor m(1, {});
  m.SetPeriod(0, 0.010);
  m.OnFrame(0, m.Sequence(0, FrameVerdict::kOk, 1, 0), 0);
  // 2 s of silence: the COUNTER wrapped many times, its gap means nothing.
  EXPECT_EQ(m.Sequence(0, FrameVerdict::kCounterJump, 7, 2000 * kMs), FrameVerdict::kOk);
  m.OnFrame(0, FrameVerdict::kOk, 2000 * kMs);
  EXPECT_EQ(m.Sequence(0, FrameVerdict::kCounterJump, 0, 2010 * kMs), FrameVerdict::kRepeated);
}

TEST(InputMonitor, CorruptFramesPassTheCounterRulesUnchanged) {
  InputMonitor m(1, {});
  EXPECT_EQ(m.Sequence(0, FrameVerdict::kBadCrc, 0, 0), FrameVerdict::kBadCrc);
  EXPECT_EQ(m.Sequence(0, FrameVerdict::kTooShort, 1, 0), FrameVerdict::kTooShort);
}

}  // namespace
}  // namespace rimodo::can
