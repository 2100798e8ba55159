#include "can/input_monitor.h"

#include <algorithm>
#include <cmath>
#include <string>

namespace rimodo::can {

const char* ToString(InputHealth health) {
  switch (health) {
    case InputHealth::kAbsent: return "absent";
    case InputHealth::kOk: return "ok";
    case InputHealth::kStale: return "stale";
    case InputHealth::kInvalid: return "invalid";
  }
  return "?";
}

const char* ToString(FrameVerdict verdict) {
  switch (verdict) {
    case FrameVerdict::kOk: return "ok";
    case FrameVerdict::kCounterJump: return "counter jump";
    case FrameVerdict::kBadCrc: return "bad CRC";
    case FrameVerdict::kTooShort: return "too short";
    case FrameVerdict::kTooLong: return "too long";
    case FrameVerdict::kRepeated: return "repeated COUNTER";
    case FrameVerdict::kWrongSequence: return "wrong COUNTER sequence";
    case FrameVerdict::kSyncing: return "new COUNTER sequence not yet confirmed";
  }
  return "?";
}

std::optional<FrameVerdict> JudgeLength(const Frame& frame, const dbc::Message& message) {
  if (frame.len == message.length) return std::nullopt;
  return frame.len < message.length ? FrameVerdict::kTooShort : FrameVerdict::kTooLong;
}

FrameVerdict JudgeE2e(E2eResult e2e) {
  switch (e2e) {
    case E2eResult::kBadCrc: return FrameVerdict::kBadCrc;
    case E2eResult::kTooShort: return FrameVerdict::kTooShort;
    case E2eResult::kCounterJump: return FrameVerdict::kCounterJump;
    case E2eResult::kOk:
    case E2eResult::kUnprotected: break;
  }
  return FrameVerdict::kOk;
}

FrameVerdict Judge(const Frame& frame, const DecodedFrame& decoded) {
  if (decoded.message != nullptr) {
    if (auto v = JudgeLength(frame, *decoded.message)) return *v;
  }
  return JudgeE2e(decoded.e2e);
}

Status InputMonitorOptions::Check() const {
  // Bounded both ways: beyond the upper bounds a stale or corrupt input is never flagged.
  if (!(timeout_periods >= 1.0 && timeout_periods <= 100.0)) {
    return MakeError("health.timeout_periods: must be 1..100, got " + std::to_string(timeout_periods));
  }
  if (!(max_timeout_s >= 0.05 && max_timeout_s <= 10.0)) {
    return MakeError("health.max_timeout_s: must be 0.05..10 s, got " + std::to_string(max_timeout_s));
  }
  if (max_bad_frames < 1 || max_bad_frames > 100) {
    return MakeError("health.max_bad_frames: must be 1..100, got " + std::to_string(max_bad_frames));
  }
  if (max_delta_counter < 1 || max_delta_counter > 14) {
    return MakeError("health.max_delta_counter: must be 1..14 (the COUNTER wraps at 16), got " +
                     std::to_string(max_delta_counter));
  }
  if (sync_frames < 1 || sync_frames > 15) {
    return MakeError("health.sync_frames: must be 1..15, got " + std::to_string(sync_frames));
  }
  return Status::Ok();
}

InputMonitor::InputMonitor(size_t inputs, const InputMonitorOptions& options) : options_(options), inputs_(inputs) {}

void InputMonitor::SetPeriod(size_t input, double period_s) { inputs_[input].period_s = period_s; }

void InputMonitor::SetPeriodFromDbc(size_t input, const dbc::Message& message) {
  if (message.cycle_time_ms && *message.cycle_time_ms > 0.0) {
    inputs_[input].period_s = std::max(*message.cycle_time_ms * 1e-3, 1e-3);
  }
}

void InputMonitor::MarkBad(State& st) const { st.bad = std::min(st.bad + 1, 2 * options_.max_bad_frames); }

void InputMonitor::OnFrame(size_t input, FrameVerdict verdict, TimeNs t_ns) {
  State& st = inputs_[input];
  switch (verdict) {
    case FrameVerdict::kOk:
      ++st.counts.good;
      st.last_ns = t_ns;
      st.bad = std::max(0, st.bad - 1);
      return;
    case FrameVerdict::kCounterJump:
      // Frames were lost before this one: that counts against the input; this one is good, but
      // it does not also pay its own jump back.
      ++st.counts.counter_jumps;
      ++st.counts.good;
      MarkBad(st);
      st.last_ns = t_ns;
      return;
    case FrameVerdict::kBadCrc: ++st.counts.bad_crc; break;
    case FrameVerdict::kTooShort: ++st.counts.too_short; break;
    case FrameVerdict::kTooLong: ++st.counts.too_long; break;
    case FrameVerdict::kRepeated: ++st.counts.repeated; break;
    case FrameVerdict::kWrongSequence: ++st.counts.wrong_sequence; break;
    case FrameVerdict::kSyncing: ++st.counts.syncing; return;  // not a bad frame: not yet a good one
  }
  MarkBad(st);
}

FrameVerdict InputMonitor::Sequence(size_t input, FrameVerdict verdict, int counter_gap, TimeNs t_ns) {
  if (verdict != FrameVerdict::kOk && verdict != FrameVerdict::kCounterJump) return verdict;
  State& st = inputs_[input];
  // Absent, or silent for longer than the stale timeout: the COUNTER may have wrapped any number
  // of times, so this frame starts a new sequence (or goes on with the one being confirmed), used
  // from its sync_frames-th frame in a row with gap 1.
  const auto timeout_ns = static_cast<TimeNs>(options_.timeout_periods * st.period_s * 1e9);
  if (!st.last_ns || t_ns - *st.last_ns > timeout_ns) {
    const bool goes_on = st.init_left > 0 && t_ns - st.init_ns <= timeout_ns && t_ns >= st.init_ns &&
                         counter_gap == 1;
    st.init_left = goes_on ? st.init_left - 1 : options_.sync_frames - 1;
    st.init_ns = t_ns;
    st.sync_left = 0;
    return st.init_left == 0 ? FrameVerdict::kOk : FrameVerdict::kSyncing;
  }
  if (verdict == FrameVerdict::kOk && st.sync_left == 0) return FrameVerdict::kOk;  // gap 1 (or the first frame)
  if (counter_gap == 0) return FrameVerdict::kRepeated;
  if (counter_gap > options_.max_delta_counter) {
    st.sync_left = options_.sync_frames;
    return FrameVerdict::kWrongSequence;
  }
  if (st.sync_left > 0) {
    // Re-synchronising: only frames in sequence count, and they are not used until it is done.
    if (counter_gap == 1) --st.sync_left;
    else st.sync_left = options_.sync_frames;
    return st.sync_left == 0 ? FrameVerdict::kOk : FrameVerdict::kWrongSequence;
  }
  return FrameVerdict::kCounterJump;  // 2..max_delta_counter: frames lost, this one is good
}

void InputMonitor::OnMissingSignal(size_t input, FrameVerdict verdict) {
  State& st = inputs_[input];
  if (verdict == FrameVerdict::kCounterJump) {
    ++st.counts.counter_jumps;
    MarkBad(st);
  }
  ++st.counts.missing_signals;
  MarkBad(st);
}

InputHealth InputMonitor::Health(size_t input, TimeNs now_ns) const {
  const State& st = inputs_[input];
  if (st.bad >= options_.max_bad_frames) return InputHealth::kInvalid;
  if (!st.last_ns) return InputHealth::kAbsent;
  const double timeout_s =
      std::min(options_.timeout_periods * st.period_s, std::max(options_.max_timeout_s, 1.5 * st.period_s));
  if (static_cast<double>(now_ns - *st.last_ns) * 1e-9 > timeout_s) {
    return InputHealth::kStale;
  }
  return InputHealth::kOk;
}

}  // namespace rimodo::can
