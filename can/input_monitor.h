// Input health, one rule set for every node that reads CAN (rimodo run's Pipeline, rimodo
// control's ControlNode): what a received frame is worth (its length against the DBC, then its
// E2E CRC and COUNTER), and per input whether it is absent, fresh, stale or invalid, with counts.
//
// The rules (opendbc's): a frame of another length than the DBC's, or with a bad CRC, is dropped
// and counts against its input (+1); a COUNTER jump (frames lost or repeated upstream) counts
// against it too, but the frame itself is intact; an intact frame counts for it (-1, floor 0,
// except right after a jump: it does not pay its own jump back). An input is invalid while its
// net count is >= max_bad_frames, stale when its newest good frame is older than timeout_periods
// of its cycle time (the DBC's GenMsgCycleTime) or max_timeout_s (the shorter, but at least 1.5
// cycles), absent before its first good frame.
//
// The COUNTER after AUTOSAR E2E profile 1's receiver (Sequence()): a repeated COUNTER (gap 0, the
// same frame again) is discarded; a gap of 2..max_delta_counter (frames lost) is used; a larger
// gap is a wrong sequence: that frame and every one after it are discarded until sync_frames in a
// row have come with gap 1. The first frame of an input, and the first after it went stale, starts
// a new sequence (its COUNTER cannot be compared with one from more than a counter cycle ago), and
// the sequence is used from its sync_frames-th frame in a row with gap 1 (kSyncing before: E2E
// state machine's INIT, MinOkStateInit). So one random frame that happens to fit the CRC (CRC-8:
// 1 in 256) is never believed on its own: between good frames it is a wrong sequence, and after a
// silence it is the start of a sequence that does not go on.
#pragma once

#include <cstddef>
#include <cstdint>
#include <optional>
#include <vector>

#include "can/frame.h"
#include "can/message_codec.h"
#include "common/expected.h"
#include "dbc/database.h"

namespace rimodo::can {

enum class InputHealth { kAbsent = 0, kOk = 1, kStale = 2, kInvalid = 3 };  // as RIMODO_STATUS HEALTH_*
const char* ToString(InputHealth health);

// What a received frame of a known message is worth.
enum class FrameVerdict { kOk, kCounterJump, kBadCrc, kTooShort, kTooLong, kRepeated, kWrongSequence,
                          kSyncing };
const char* ToString(FrameVerdict verdict);
// Before decoding: a frame whose length is not the DBC's cannot be trusted to mean its signals.
std::optional<FrameVerdict> JudgeLength(const Frame& frame, const dbc::Message& message);
// After decoding: the E2E verdict (an unprotected message is kOk).
FrameVerdict JudgeE2e(E2eResult e2e);
// Both: the whole verdict on a decoded frame.
FrameVerdict Judge(const Frame& frame, const DecodedFrame& decoded);
// The frame may be used: intact, even if frames were lost before it.
inline bool Usable(FrameVerdict v) { return v == FrameVerdict::kOk || v == FrameVerdict::kCounterJump; }

struct InputMonitorOptions {
  double timeout_periods = 10.0;  // [health] timeout_periods
  // Stale no later than this after the newest good frame, whatever the cycle time (but never
  // before 1.5 cycles): a 5 Hz GNSS was stale only after 2 s of silence with timeout_periods 10.
  // The COUNTER's new-sequence rule keeps the cycle-based timeout (its wrap is in cycles).
  double max_timeout_s = 0.3;     // [health] max_timeout_s
  int max_bad_frames = 5;         // [health] max_bad_frames
  int max_delta_counter = 2;      // [health] max_delta_counter: the largest COUNTER gap used (2: one frame lost)
  int sync_frames = 2;            // [health] sync_frames: frames in sequence that end a wrong sequence
  Status Check() const;
};

struct InputCounts {
  uint64_t good = 0, counter_jumps = 0, bad_crc = 0, too_short = 0, too_long = 0, missing_signals = 0;
  uint64_t repeated = 0, wrong_sequence = 0, syncing = 0;  // discarded by the COUNTER rules
};

class InputMonitor {
 public:
  // `inputs` inputs, numbered 0..inputs-1 by the caller; options must pass Check().
  InputMonitor(size_t inputs, const InputMonitorOptions& options);

  // The input's cycle time (default 100 ms), e.g. from the DBC's GenMsgCycleTime.
  void SetPeriod(size_t input, double period_s);
  void SetPeriodFromDbc(size_t input, const dbc::Message& message);
  // The COUNTER rules on a frame the E2E check judged `verdict` with COUNTER difference
  // `counter_gap` to the input's previous frame: kOk / kCounterJump (use it) or kRepeated /
  // kWrongSequence (discard it; pass that verdict to OnFrame). Other verdicts pass through.
  FrameVerdict Sequence(size_t input, FrameVerdict verdict, int counter_gap, TimeNs t_ns);
  // A frame judged `verdict` that was used (Usable) or dropped (the rest) at t_ns.
  void OnFrame(size_t input, FrameVerdict verdict, TimeNs t_ns);
  // A frame judged `verdict` (Usable) that lacked a signal the node needs: dropped, counts against
  // the input (and so does the jump before it, if there was one).
  void OnMissingSignal(size_t input, FrameVerdict verdict);

  InputHealth Health(size_t input, TimeNs now_ns) const;
  const InputCounts& counts(size_t input) const { return inputs_[input].counts; }
  size_t size() const { return inputs_.size(); }

 private:
  struct State {
    std::optional<TimeNs> last_ns;
    double period_s = 0.1;
    int bad = 0;
    int sync_left = 0;  // frames in sequence still needed after a wrong sequence
    int init_left = 0;  // frames in sequence still needed in a new sequence (absent or stale before)
    TimeNs init_ns = 0; // the newest frame of that new sequence
    InputCounts counts;
  };
  void MarkBad(State& st) const;
  InputMonitorOptions options_;
  std::vector<State> inputs_;
};

}  // namespace rimodo::can
