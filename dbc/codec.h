// Signal codec: raw bits <-> physical values for one message.
#pragma once

#include <cstdint>
#include <map>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "common/expected.h"
#include "dbc/database.h"

namespace rimodo::dbc {

struct DecodedSignal {
  const Signal* signal = nullptr;
  int64_t raw = 0;      // raw integer (sign-extended when signed; an unsigned 64-bit raw is its
                        // bit pattern); for floats the bit pattern
  double value = 0.0;   // physical = raw * factor + offset (floats: float value * factor + offset)
};

struct DecodeResult {
  std::vector<DecodedSignal> signals;  // only the signals active for the multiplexor values present
  bool truncated = false;              // data shorter than message length: signals that did not fit are absent
  std::vector<std::string> problems;   // e.g. "unknown multiplexor value 7 for MUX"

  // Physical value of a decoded signal, or nullopt if it was not decoded.
  std::optional<double> Get(std::string_view signal_name) const;
};

// Decodes `data` (0..64 bytes) as `message`. Never fails: what cannot be decoded is reported.
DecodeResult Decode(const Message& message, std::span<const uint8_t> data);

enum class RangePolicy { kError, kClamp };

struct EncodeOptions {
  RangePolicy range_policy = RangePolicy::kError;
};

// Encodes physical values into a payload of message.length bytes. Signals not given are 0 raw
// (for multiplexed signals only those matching the given multiplexor value may be given). Values
// are rounded to the nearest raw step; out of [minimum, maximum] or out of the raw range is an error
// or clamped per options. Unknown signal names are an error. Built on an EncodePlan (plan.h):
// keep one to encode a message many times.
Expected<std::vector<uint8_t>> Encode(const Message& message, const std::map<std::string, double>& values,
                                      const EncodeOptions& options = {});

// Physical value -> raw bit pattern of `signal` (of `message`, for the error text): rounded to
// the nearest raw step; NaN, out of [minimum, maximum] or of the raw range is an error or clamped.
// Does not check that the signal fits the message (Encode does).
Expected<uint64_t> PhysicalToRaw(const Message& message, const Signal& signal, double value,
                                 const EncodeOptions& options = {});

// A signal of a message (a pointer into its signals) and the physical value to send.
struct SignalValue {
  const Signal* signal = nullptr;
  double value = 0.0;
};

// Encode's rules and errors, without allocating unless it fails (the error's text): `values`
// (each signal at most once) into payload[0, message.length), which is zeroed first; the payload
// must hold message.length bytes. The daemon's outputs go through this once per frame.
Status EncodeInto(const Message& message, std::span<const SignalValue> values, std::span<uint8_t> payload,
                  const EncodeOptions& options = {});

// Low-level bit access, exposed for tests and the E2E helpers.
uint64_t ExtractBits(std::span<const uint8_t> data, uint32_t start_bit, uint32_t length, ByteOrder order);
void InsertBits(std::span<uint8_t> data, uint32_t start_bit, uint32_t length, ByteOrder order, uint64_t raw);
// True if the signal's bits lie within `length_bytes`.
bool SignalFits(const Signal& signal, uint32_t length_bytes);

// CAN FD DLC <-> payload length (0..8 identity, then 12,16,20,24,32,48,64).
uint32_t DlcToLength(uint8_t dlc);
std::optional<uint8_t> LengthToDlc(uint32_t length);  // nullopt if not a valid FD length

}  // namespace rimodo::dbc
