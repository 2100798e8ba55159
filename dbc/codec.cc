#include "dbc/codec.h"

#include "dbc/plan.h"

#include <algorithm>
#include <array>
#include <charconv>
#include <cmath>
#include <cstring>
#include <limits>

namespace rimodo::dbc {
namespace {

// The next less significant bit of a Motorola signal in Vector's sawtooth numbering.
uint32_t NextMotorolaBit(uint32_t bit) { return bit % 8 == 0 ? bit + 15 : bit - 1; }

uint64_t LowMask(uint32_t length) { return length >= 64 ? ~uint64_t{0} : (uint64_t{1} << length) - 1; }

std::string FormatDouble(double v) {
  std::array<char, 64> buf;
  const auto r = std::to_chars(buf.data(), buf.data() + buf.size(), v);
  return std::string(buf.data(), r.ptr);
}

std::string Name(const Message& m, const Signal& s) { return m.name + "." + s.name; }

bool IsFloat(const Signal& s) {
  return (s.value_type == ValueType::kFloat32 && s.length == 32) ||
         (s.value_type == ValueType::kFloat64 && s.length == 64);
}

}  // namespace

Expected<uint64_t> PhysicalToRaw(const Message& m, const Signal& s, double value, const EncodeOptions& options) {
  const bool clamp = options.range_policy == RangePolicy::kClamp;
  if (std::isnan(value)) return MakeError(Name(m, s) + ": value is NaN");
  if (s.has_range()) {
    // A few ulps of slack so that decoded bounds (raw * factor) pass.
    const double slack = 1e-12 * std::max({1.0, std::fabs(s.minimum), std::fabs(s.maximum)});
    if (value < s.minimum - slack || value > s.maximum + slack) {
      if (!clamp) {
        return MakeError(Name(m, s) + ": value " + FormatDouble(value) + " is outside [" +
                         FormatDouble(s.minimum) + ", " + FormatDouble(s.maximum) + "]");
      }
      value = std::clamp(value, s.minimum, s.maximum);
    }
  }
  if (s.factor == 0.0) return MakeError(Name(m, s) + ": factor is 0, cannot encode");
  const double scaled = (value - s.offset) / s.factor;

  if (IsFloat(s)) {
    if (s.length == 32) {
      constexpr double kMax = std::numeric_limits<float>::max();
      double v = scaled;
      if (std::isfinite(v) && std::fabs(v) > kMax) {
        if (!clamp) return MakeError(Name(m, s) + ": value " + FormatDouble(value) + " overflows float32");
        v = std::clamp(v, -kMax, kMax);
      }
      const float f = static_cast<float>(v);
      uint32_t bits = 0;
      std::memcpy(&bits, &f, sizeof(bits));
      return uint64_t{bits};
    }
    uint64_t bits = 0;
    std::memcpy(&bits, &scaled, sizeof(bits));
    return bits;
  }

  // Integer: round half away from zero (as std::llround), then check the raw range. The bounds
  // are powers of two, exact in double, so the comparisons are exact even for 64 bits.
  double rounded = std::round(scaled);
  const double low = s.is_signed ? -std::ldexp(1.0, static_cast<int>(s.length) - 1) : 0.0;
  const double high_excl = std::ldexp(1.0, static_cast<int>(s.length) - (s.is_signed ? 1 : 0));
  if (!(rounded >= low && rounded < high_excl)) {
    if (!clamp) {
      return MakeError(Name(m, s) + ": value " + FormatDouble(value) + " is outside the raw range of a " +
                       std::to_string(s.length) + "-bit " + (s.is_signed ? "signed" : "unsigned") + " signal");
    }
    if (rounded < low) {
      return s.is_signed ? (uint64_t{1} << (s.length - 1)) & LowMask(s.length) : uint64_t{0};
    }
    return s.is_signed ? LowMask(s.length - 1) : LowMask(s.length);
  }
  if (s.is_signed) {
    return static_cast<uint64_t>(static_cast<int64_t>(rounded)) & LowMask(s.length);
  }
  return static_cast<uint64_t>(rounded);
}


std::optional<double> DecodeResult::Get(std::string_view signal_name) const {
  for (const DecodedSignal& d : signals) {
    if (d.signal != nullptr && d.signal->name == signal_name) return d.value;
  }
  return std::nullopt;
}

uint64_t ExtractBits(std::span<const uint8_t> data, uint32_t start_bit, uint32_t length, ByteOrder order) {
  uint64_t raw = 0;
  length = std::min<uint32_t>(length, 64);
  uint64_t bit = start_bit;
  for (uint32_t k = 0; k < length; ++k) {
    const uint64_t byte = bit / 8;
    const uint64_t value = byte < data.size() ? (data[byte] >> (bit % 8)) & 1u : 0u;  // outside: 0
    if (order == ByteOrder::kLittleEndian) {
      raw |= value << k;
      ++bit;
    } else {
      raw = (raw << 1) | value;
      bit = NextMotorolaBit(static_cast<uint32_t>(bit));
    }
  }
  return raw;
}

void InsertBits(std::span<uint8_t> data, uint32_t start_bit, uint32_t length, ByteOrder order, uint64_t raw) {
  length = std::min<uint32_t>(length, 64);
  uint64_t bit = start_bit;
  for (uint32_t k = 0; k < length; ++k) {
    const uint32_t source = order == ByteOrder::kLittleEndian ? k : length - 1 - k;
    const uint64_t byte = bit / 8;
    if (byte < data.size()) {  // bits outside the payload are dropped
      const auto mask = static_cast<uint8_t>(1u << (bit % 8));
      if ((raw >> source) & 1u) {
        data[byte] |= mask;
      } else {
        data[byte] &= static_cast<uint8_t>(~mask);
      }
    }
    bit = order == ByteOrder::kLittleEndian ? bit + 1 : NextMotorolaBit(static_cast<uint32_t>(bit));
  }
}

bool SignalFits(const Signal& signal, uint32_t length_bytes) {
  if (signal.length == 0 || signal.length > 64) return false;
  const uint64_t limit = uint64_t{length_bytes} * 8;
  if (signal.byte_order == ByteOrder::kLittleEndian) {
    return uint64_t{signal.start_bit} + signal.length <= limit;
  }
  // Motorola bits run on from the start bit in the order that counts from byte 0's MSB, so the
  // last one is in byte (that position + length - 1) / 8.
  const uint64_t first = uint64_t{signal.start_bit / 8} * 8 + (7 - signal.start_bit % 8);
  return first + signal.length <= limit;
}

DecodeResult Decode(const Message& message, std::span<const uint8_t> data) {
  return DecodePlan(message).Decode(data);
}

Expected<std::vector<uint8_t>> Encode(const Message& message, const std::map<std::string, double>& values,
                                      const EncodeOptions& options) {
  return EncodePlan(message).Encode(values, options);
}

Status EncodeInto(const Message& message, std::span<const SignalValue> values, std::span<uint8_t> payload,
                  const EncodeOptions& options) {
  return EncodePlan(message).EncodeInto(values, payload, options);
}

uint32_t DlcToLength(uint8_t dlc) {
  static constexpr std::array<uint32_t, 16> kLengths = {0, 1, 2, 3, 4, 5, 6, 7, 8, 12, 16, 20, 24, 32, 48, 64};
  return kLengths[std::min<uint8_t>(dlc, 15)];
}

std::optional<uint8_t> LengthToDlc(uint32_t length) {
  for (uint8_t dlc = 0; dlc < 16; ++dlc) {
    if (DlcToLength(dlc) == length) return dlc;
  }
  return std::nullopt;
}

}  // namespace rimodo::dbc
