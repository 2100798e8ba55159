// The decoder's hot path: a message compiled once into a plan of precomputed byte offsets, shifts
// and masks, then decoded per frame without allocating.
//
//   const dbc::DecodePlan plan(message);            // once (the message must outlive the plan)
//   std::array<dbc::DecodedSignal, 64> out;          // or a vector of plan.signal_count() entries
//   dbc::DecodeFlags flags;
//   size_t n = plan.DecodeInto(payload, out, &flags);   // per frame: no allocation
//
// dbc::Decode(message, data) (codec.h) is the convenient form: same results, built on a plan.
//
// Encoding the same way: an EncodePlan writes each signal with one 8-byte load/store (plus a 9th
// byte for an unaligned 64-bit signal) instead of one bit at a time.
//
//   const dbc::EncodePlan tx(message);              // once
//   auto payload = tx.Encode({{"SPEED", 12.5}});     // dbc::Encode(message, values) is the same
#pragma once

#include <cstddef>
#include <cstdint>
#include <map>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <unordered_map>
#include <utility>
#include <vector>

#include "common/expected.h"

#include "dbc/codec.h"
#include "dbc/database.h"

namespace rimodo::dbc {

struct DecodeFlags {
  bool truncated = false;           // payload shorter than the message length
  bool unknown_multiplexor = false; // a multiplexor's value selects none of its signals
  int32_t first_unknown_multiplexor = -1;  // index into message.signals of the first such multiplexor
  uint64_t unknown_multiplexor_raw = 0;    // and its raw value
};

// Where a signal's bits are: an 8-byte window of a payload padded to 80 bytes, read or written
// with one load and shift (decode and encode share it, so they agree on every placement).
struct BitField {
  uint8_t first_byte = 0;    // first byte the 8-byte window starts at
  uint8_t shift = 0;         // Intel: right shift of the little-endian window
  uint8_t total = 0;         // Motorola: bit offset within first_byte + length (> 64: a 9th byte)
  uint8_t length = 0;
  bool big_endian = false;
  uint8_t bytes_needed = 0;  // payload bytes the signal needs (65 = never fits)
  uint64_t mask = 0;

  static BitField Of(const Signal& s);
  uint64_t Extract(const uint8_t* padded) const;
  void Insert(uint64_t raw, uint8_t* padded) const;  // `raw` beyond `length` bits is ignored
};

class DecodePlan {
 public:
  explicit DecodePlan(const Message& message);

  const Message& message() const { return *message_; }
  // Upper bound of the signals one frame decodes to (the size `out` needs to never drop any).
  size_t signal_count() const { return signals_.size(); }

  // Decodes `data` (any length; beyond 64 bytes is ignored) into `out`, in the message's signal
  // order; returns the number of entries written. Signals that do not fit the payload, or are not
  // selected by the multiplexor values present, are skipped. Never allocates.
  size_t DecodeInto(std::span<const uint8_t> data, std::span<DecodedSignal> out, DecodeFlags* flags = nullptr) const;

  // Everything in a DecodeResult (allocates; problems as text, like dbc::Decode).
  DecodeResult Decode(std::span<const uint8_t> data) const;

 private:
  enum class Kind : uint8_t { kUnsigned, kSigned, kFloat32, kFloat64 };
  struct SignalPlan : BitField {
    Kind kind = Kind::kUnsigned;
    bool never_active = false; // a broken or cyclic multiplexor chain
    bool has_children = false; // a multiplexor with selected signals: report unknown values
    int32_t multiplexor = -1;  // index of the selecting multiplexor signal, -1 = plain
    double factor = 1.0;
    double offset = 0.0;
    const Signal* signal = nullptr;
  };

  static uint64_t Extract(const SignalPlan& p, const uint8_t* padded) { return p.BitField::Extract(padded); }
  bool Active(size_t index, const uint8_t* padded, uint32_t available) const;
  bool KnownMultiplexorValue(size_t index, uint64_t raw) const;

  const Message* message_;
  std::vector<SignalPlan> signals_;
};

// A signal's raw value by its index in message.signals, for EncodePlan::EncodeRaw.
struct RawSignal {
  size_t index = 0;
  uint64_t raw = 0;
};

class EncodePlan {
 public:
  explicit EncodePlan(const Message& message);

  const Message& message() const { return *message_; }
  size_t signal_count() const { return signals_.size(); }
  // Index in message.signals of the first signal of this name.
  std::optional<size_t> Find(std::string_view signal_name) const;

  // Physical value -> raw bits of signal `index` (rounded; range, NaN and fit checked as dbc::Encode).
  Expected<uint64_t> ToRaw(size_t index, double value, const EncodeOptions& options = {}) const;
  // Writes the raw bits of signal `index` into `payload` (any length; bits outside it are dropped,
  // as InsertBits). Never allocates.
  void Insert(size_t index, uint64_t raw, std::span<uint8_t> payload) const;

  // Raw values into `payload` (message.length bytes, cleared first), in signal order: fails if a
  // signal is not selected by the given multiplexor values (those not given are 0). Sorts
  // `values` by index. Never allocates.
  Status EncodeRaw(std::span<RawSignal> values, std::span<uint8_t> payload) const;

  // dbc::EncodeInto through the plan: physical values of this message's signals (pointers into
  // message.signals) into payload[0, message.length), cleared first. Never allocates unless it
  // fails (the error's text). The daemon's outputs, once per frame.
  Status EncodeInto(std::span<const SignalValue> values, std::span<uint8_t> payload,
                    const EncodeOptions& options = {}) const;

  // What dbc::Encode does, through the plan: same bytes, same errors.
  Expected<std::vector<uint8_t>> Encode(const std::map<std::string, double>& values,
                                        const EncodeOptions& options = {}) const;

 private:
  struct SignalPlan : BitField {
    bool fits = false;         // the bits lie within message.length (SignalFits)
    bool never_active = false; // a broken or cyclic multiplexor chain
    int32_t multiplexor = -1;  // index of the selecting multiplexor signal, -1 = plain
  };
  const Message* message_;
  std::vector<SignalPlan> signals_;
  std::vector<std::pair<std::string_view, size_t>> by_name_;  // sorted; the first of a name
};

// Plans for every message of one or more databases, looked up by CAN id: a direct table for
// 11-bit ids (one load per frame, no hashing) and a sorted vector for 29-bit ones. With several
// databases the first that has an id decodes it. The databases must outlive it.
class DatabaseDecoder {
 public:
  explicit DatabaseDecoder(const Database& database);
  explicit DatabaseDecoder(std::span<const Database* const> databases);
  DatabaseDecoder(const DatabaseDecoder&) = delete;  // standard_ points into plans_
  DatabaseDecoder& operator=(const DatabaseDecoder&) = delete;

  // nullptr if no database has such a message.
  const DecodePlan* Find(uint32_t id, bool is_extended) const {
    if (!is_extended && id < kStandardIds) return standard_[id];
    return FindOther(Key(id, is_extended));
  }
  size_t max_signal_count() const { return max_signals_; }

 private:
  static constexpr uint32_t kStandardIds = 0x800;
  static uint64_t Key(uint32_t id, bool is_extended) { return (uint64_t{is_extended} << 32) | id; }
  const DecodePlan* FindOther(uint64_t key) const;
  std::vector<DecodePlan> plans_;  // never resized after construction
  std::vector<const DecodePlan*> standard_;  // kStandardIds entries
  // 29-bit ids (and out-of-range 11-bit ones), sorted by Key.
  std::vector<std::pair<uint64_t, const DecodePlan*>> other_;
  size_t max_signals_ = 0;
};

}  // namespace rimodo::dbc
