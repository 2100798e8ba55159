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

TEST(InputMonitor, ASlowInputIsStaleAfterMaxTimeoutSButNeverBeforeOneAndAHalfCycles) {
  InputMonitor m(2, {});  // timeout_periods 10, max_timeout_s 0.3
  m.SetPeriod(0, 0.200);  // a 5 Hz GNSS: 10 cycles would be 2 s
  m.SetPeriod(1, 0.500);  // 2 Hz: 1.5 cycles are longer than max_timeout_s
  m.OnFrame(0, FrameVerdict::kOk, 1000 * kMs);
  m.OnFrame(1, FrameVerdict::kOk, 1000 * kMs);
  EXPECT_EQ(m.Health(0, 1299 * kMs), InputHealth::kOk);  // one fix late by half a cycle
  EXPECT_EQ(m.Health(0, 1301 * kMs), InputHealth::kStale);
  EXPECT_EQ(m.Health(1, 1749 * kMs), InputHealth::kOk);
  EXPECT_EQ(m.Health(1, 1751 * kMs), InputHealth::kStale);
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
  EXPECT_NE(InputMonitorOptions{.max_timeout_s = 1e9}.Check().message().find("health.max_timeout_s"), std::string::npos);
  EXPECT_FALSE(InputMonitorOptions{.max_bad_frames = 1000000}.Check().ok());
  EXPECT_NE(InputMonitorOptions{.max_delta_counter = 15}.Check().message().find("health.max_delta_counter"),
            std::string::npos);
  EXPECT_NE(InputMonitorOptions{.sync_frames = 0}.Check().message().find("health.sync_frames"), std::string::npos);
}

// A frame through the COUNTER rules and then to OnFrame, as the nodes do.
FrameVerdict Feed(InputMonitor& m, FrameVerdict verdict, int gap, TimeNs t_ns) {
  const FrameVerdict v = m.Sequence(0, verdict, gap, t_ns);
  m.OnFrame(0, v, t_ns);
  return v;
}

TEST(InputMonitor, ANewInputIsUsedFromItsSecondFrameInSequence) {
  InputMonitor m(1, {.sync_frames = 2});
  m.SetPeriod(0, 0.010);
  EXPECT_EQ(Feed(m, FrameVerdict::kOk, 1, 0), FrameVerdict::kSyncing);
  EXPECT_FALSE(Usable(FrameVerdict::kSyncing));
  EXPECT_EQ(m.Health(0, 0), InputHealth::kAbsent);
  EXPECT_EQ(Feed(m, FrameVerdict::kOk, 1, 10 * kMs), FrameVerdict::kOk);
  EXPECT_EQ(m.counts(0).syncing, 1u);
  EXPECT_EQ(m.Health(0, 10 * kMs), InputHealth::kOk);
}

TEST(InputMonitor, WithOneSyncFrameANewInputIsUsedAtOnce) {
  InputMonitor m(1, {.sync_frames = 1});
  m.SetPeriod(0, 0.010);
  EXPECT_EQ(Feed(m, FrameVerdict::kOk, 1, 0), FrameVerdict::kOk);
}

TEST(InputMonitor, ARepeatedCounterIsDiscardedAndOneLostFrameIsTolerated) {
  InputMonitor m(1, {});
  m.SetPeriod(0, 0.010);
  Feed(m, FrameVerdict::kOk, 1, 0);
  EXPECT_EQ(Feed(m, FrameVerdict::kOk, 1, 10 * kMs), FrameVerdict::kOk);
  EXPECT_EQ(Feed(m, FrameVerdict::kCounterJump, 0, 20 * kMs), FrameVerdict::kRepeated);
  EXPECT_FALSE(Usable(FrameVerdict::kRepeated));
  EXPECT_EQ(Feed(m, FrameVerdict::kCounterJump, 2, 30 * kMs), FrameVerdict::kCounterJump);  // one lost: used
  EXPECT_EQ(Feed(m, FrameVerdict::kOk, 1, 40 * kMs), FrameVerdict::kOk);
}

TEST(InputMonitor, AJumpBeyondMaxDeltaCounterDiscardsFramesUntilTheSequenceIsGoodAgain) {
  InputMonitor m(1, {.max_delta_counter = 2, .sync_frames = 2});
  m.SetPeriod(0, 0.010);
  Feed(m, FrameVerdict::kOk, 1, 0);
  EXPECT_EQ(Feed(m, FrameVerdict::kOk, 1, 10 * kMs), FrameVerdict::kOk);
  EXPECT_EQ(Feed(m, FrameVerdict::kCounterJump, 5, 20 * kMs), FrameVerdict::kWrongSequence);
  EXPECT_EQ(Feed(m, FrameVerdict::kOk, 1, 30 * kMs), FrameVerdict::kWrongSequence);   // one in sequence
  EXPECT_EQ(Feed(m, FrameVerdict::kCounterJump, 3, 40 * kMs), FrameVerdict::kWrongSequence);  // starts over
  EXPECT_EQ(Feed(m, FrameVerdict::kOk, 1, 50 * kMs), FrameVerdict::kWrongSequence);
  EXPECT_EQ(Feed(m, FrameVerdict::kOk, 1, 60 * kMs), FrameVerdict::kOk);  // two in sequence: good again
  EXPECT_EQ(m.counts(0).wrong_sequence, 4u);
}

TEST(InputMonitor, TheFirstFrameAfterTheInputWentStaleStartsANewSequence) {
  InputMonitor m(1, {.sync_frames = 2});
  m.SetPeriod(0, 0.010);
  Feed(m, FrameVerdict::kOk, 1, 0);
  Feed(m, FrameVerdict::kOk, 1, 10 * kMs);
  // 2 s of silence: the COUNTER wrapped many times, its gap means nothing; the new sequence is
  // used from its second frame.
  EXPECT_EQ(Feed(m, FrameVerdict::kCounterJump, 7, 2000 * kMs), FrameVerdict::kSyncing);
  EXPECT_EQ(Feed(m, FrameVerdict::kOk, 1, 2010 * kMs), FrameVerdict::kOk);
  EXPECT_EQ(Feed(m, FrameVerdict::kCounterJump, 0, 2020 * kMs), FrameVerdict::kRepeated);
}

TEST(InputMonitor, LoneFramesThatFitTheCrcAfterASilenceAreNeverUsed) {
  // Random payloads: about 1 in 256 fits a CRC-8, with a random COUNTER, far apart.
  InputMonitor m(1, {.sync_frames = 2});
  m.SetPeriod(0, 0.010);
  Feed(m, FrameVerdict::kOk, 1, 0);
  Feed(m, FrameVerdict::kOk, 1, 10 * kMs);
  const int gaps[] = {1, 5, 1, 9, 1, 1};
  for (int i = 0; i < 6; ++i) {
    EXPECT_EQ(Feed(m, FrameVerdict::kCounterJump, gaps[i], (1000 + 1300 * i) * kMs), FrameVerdict::kSyncing) << i;
  }
  // Two in a row that fit, but out of sequence: still not used.
  EXPECT_EQ(Feed(m, FrameVerdict::kCounterJump, 1, 9000 * kMs), FrameVerdict::kSyncing);
  EXPECT_EQ(Feed(m, FrameVerdict::kCounterJump, 6, 9010 * kMs), FrameVerdict::kSyncing);
  EXPECT_EQ(m.Health(0, 9010 * kMs), InputHealth::kStale);
}

TEST(InputMonitor, CorruptFramesPassTheCounterRulesUnchanged) {
  InputMonitor m(1, {});
  EXPECT_EQ(m.Sequence(0, FrameVerdict::kBadCrc, 0, 0), FrameVerdict::kBadCrc);
  EXPECT_EQ(m.Sequence(0, FrameVerdict::kTooShort, 1, 0), FrameVerdict::kTooShort);
}

}  // namespace
}  // namespace rimodo::can
