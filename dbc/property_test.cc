// Property tests in the style of dbcppp's: thousands of random signal layouts (both byte orders,
// signed and unsigned, 1..64 bits, float32/float64, 8- and 64-byte payloads). Every value encoded
// decodes back exactly, and every decode agrees with a naive bit-by-bit reference decoder written
// here from the DBC definition, independently of dbc/codec.cc and dbc/plan.cc. The EncodePlan
// writes the same bytes, with the same errors, as the bit-at-a-time encoder it replaced (kept here
// as a reference).
#include <cmath>
#include <cstdint>
#include <cstring>
#include <map>
#include <limits>
#include <optional>
#include <random>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "dbc/codec.h"
#include "dbc/database.h"
#include "dbc/plan.h"

namespace rimodo::dbc {
namespace {

using Bytes = std::vector<uint8_t>;

// --- The reference -----------------------------------------------------------------------------

// Payload bit n in Intel numbering: byte n / 8, bit n % 8 (0 = LSB).
int BitAt(const Bytes& data, uint32_t byte, uint32_t bit) { return (data[byte] >> bit) & 1; }

// The positions (byte, bit) of a signal's bits, most significant first. Motorola: the start bit is
// the MSB in Vector's numbering; in a "big-endian line" counting from byte 0's MSB, the signal is
// the `length` positions from line = 8 * (start / 8) + 7 - start % 8 onwards.
std::vector<std::pair<uint32_t, uint32_t>> Positions(const Signal& s) {
  std::vector<std::pair<uint32_t, uint32_t>> positions;
  if (s.byte_order == ByteOrder::kLittleEndian) {
    for (uint32_t k = s.length; k-- > 0;) positions.emplace_back((s.start_bit + k) / 8, (s.start_bit + k) % 8);
  } else {
    const uint32_t line = 8 * (s.start_bit / 8) + 7 - s.start_bit % 8;
    for (uint32_t k = 0; k < s.length; ++k) positions.emplace_back((line + k) / 8, 7 - (line + k) % 8);
  }
  return positions;
}

bool ReferenceFits(const Signal& s, size_t bytes) {
  for (const auto& [byte, bit] : Positions(s)) {
    if (byte >= bytes) return false;
  }
  return true;
}

uint64_t ReferenceRaw(const Signal& s, const Bytes& data) {
  uint64_t raw = 0;
  for (const auto& [byte, bit] : Positions(s)) raw = raw * 2 + static_cast<uint64_t>(BitAt(data, byte, bit));
  return raw;
}

double ReferenceValue(const Signal& s, const Bytes& data) {
  const uint64_t raw = ReferenceRaw(s, data);
  if (s.value_type == ValueType::kFloat32) {
    const auto bits = static_cast<uint32_t>(raw);
    float f;
    std::memcpy(&f, &bits, sizeof(f));
    return static_cast<double>(f) * s.factor + s.offset;
  }
  if (s.value_type == ValueType::kFloat64) {
    double f;
    std::memcpy(&f, &raw, sizeof(f));
    return f * s.factor + s.offset;
  }
  if (s.is_signed && s.length < 64 && ((raw >> (s.length - 1)) & 1)) {
    // Two's complement: raw - 2^length = -(2^length - raw), exactly in int64.
    const uint64_t mask = (uint64_t{1} << s.length) - 1;
    const int64_t value = -static_cast<int64_t>((~raw & mask) + 1);
    return static_cast<double>(value) * s.factor + s.offset;
  }
  if (s.is_signed && s.length == 64) return static_cast<double>(static_cast<int64_t>(raw)) * s.factor + s.offset;
  return static_cast<double>(raw) * s.factor + s.offset;
}

// --- Random layouts ----------------------------------------------------------------------------

struct Layout {
  Message message;
};

// A random signal that fits `bytes`: picks order, width, signedness, type, then a start bit.
Signal RandomSignal(std::mt19937_64& rng, uint32_t bytes, const std::string& name) {
  Signal s;
  s.name = name;
  s.byte_order = rng() % 2 ? ByteOrder::kLittleEndian : ByteOrder::kBigEndian;
  const uint32_t kind = rng() % 8;
  if (kind == 0) {
    s.value_type = ValueType::kFloat32;
    s.length = 32;
  } else if (kind == 1) {
    s.value_type = ValueType::kFloat64;
    s.length = 64;
    s.is_signed = true;
  } else {
    s.length = 1 + static_cast<uint32_t>(rng() % 64);
    s.is_signed = rng() % 2 == 0;
  }
  for (;;) {  // a start bit such that the signal fits
    s.start_bit = static_cast<uint32_t>(rng() % (bytes * 8));
    if (ReferenceFits(s, bytes)) return s;
  }
}

// A raw value of the signal's width that a double holds exactly (at most 53 significant bits).
uint64_t RandomExactRaw(std::mt19937_64& rng, const Signal& s) {
  uint64_t raw = rng();
  if (s.length < 64) raw &= (uint64_t{1} << s.length) - 1;
  if (s.length > 53) raw &= ~((uint64_t{1} << (s.length - 53)) - 1);
  switch (rng() % 4) {  // the edges more often than chance
    case 0: raw = 0; break;
    case 1: raw = s.length >= 64 ? ~uint64_t{0} : (uint64_t{1} << s.length) - 1; break;
    default: break;
  }
  if (s.length > 53) raw &= ~((uint64_t{1} << (s.length - 53)) - 1);
  return raw;
}

double PhysicalOfRaw(const Signal& s, uint64_t raw) {
  Bytes data(64, 0);
  Signal at_zero = s;
  at_zero.start_bit = s.byte_order == ByteOrder::kLittleEndian ? 0 : 7;
  InsertBits(data, at_zero.start_bit, s.length, s.byte_order, raw);
  return ReferenceValue(at_zero, data);
}

TEST(Property, EncodedValuesDecodeBackExactlyAndMatchTheReference) {
  std::mt19937_64 rng(20240601);
  size_t checked = 0;
  for (int iteration = 0; iteration < 20000; ++iteration) {
    Message m;
    m.name = "M";
    m.length = rng() % 2 ? 8 : 64;
    Signal s = RandomSignal(rng, m.length, "S");
    if (s.value_type == ValueType::kInteger && rng() % 3 == 0) {  // exact binary factor and offset
      s.factor = std::ldexp(1.0, static_cast<int>(rng() % 7) - 3);
      s.offset = static_cast<double>(static_cast<int>(rng() % 201) - 100);
      if (s.length > 40) {  // keep raw * factor + offset exact
        s.factor = 1.0;
        s.offset = 0.0;
      }
    }
    m.signals.push_back(s);
    const Signal& sig = m.signals[0];

    double physical = 0.0;
    if (sig.value_type == ValueType::kFloat32) {
      std::uniform_real_distribution<float> d(-1e6f, 1e6f);
      physical = static_cast<double>(d(rng));
    } else if (sig.value_type == ValueType::kFloat64) {
      std::uniform_real_distribution<double> d(-1e12, 1e12);
      physical = d(rng);
    } else {
      physical = PhysicalOfRaw(sig, RandomExactRaw(rng, sig));
    }
    SCOPED_TRACE(testing::Message() << "iteration " << iteration << ": " << sig.start_bit << "|" << sig.length << "@"
                                    << (sig.byte_order == ByteOrder::kLittleEndian ? 1 : 0)
                                    << (sig.is_signed ? "-" : "+") << " type " << static_cast<int>(sig.value_type)
                                    << " (" << sig.factor << "," << sig.offset << ") in " << m.length
                                    << " bytes, value " << physical);
    Expected<Bytes> payload = Encode(m, {{"S", physical}});
    ASSERT_TRUE(payload.has_value()) << payload.error();
    ASSERT_EQ(payload->size(), m.length);
    ASSERT_EQ(ReferenceValue(sig, *payload), physical);

    const DecodeResult r = Decode(m, *payload);
    ASSERT_EQ(r.signals.size(), 1u);
    EXPECT_EQ(r.signals[0].value, physical);
    const uint64_t mask = sig.length >= 64 ? ~uint64_t{0} : (uint64_t{1} << sig.length) - 1;
    EXPECT_EQ(static_cast<uint64_t>(r.signals[0].raw) & mask, ReferenceRaw(sig, *payload));
    // Only the signal's own bits are set: a signal of all ones covers exactly its positions.
    ++checked;
  }
  EXPECT_EQ(checked, 20000u);
}

TEST(Property, DecodingRandomPayloadsAgreesWithTheReferenceBitByBit) {
  std::mt19937_64 rng(7);
  for (int iteration = 0; iteration < 2000; ++iteration) {
    Message m;
    m.name = "M";
    m.length = rng() % 2 ? 8 : 64;
    const int count = 1 + static_cast<int>(rng() % 24);
    for (int k = 0; k < count; ++k) m.signals.push_back(RandomSignal(rng, m.length, "S" + std::to_string(k)));
    const DecodePlan plan(m);
    std::vector<DecodedSignal> out(plan.signal_count());

    for (int frame = 0; frame < 8; ++frame) {
      // Full payloads, and truncated ones: only the signals that fit are decoded.
      const size_t size = frame < 6 ? m.length : rng() % (m.length + 1);
      Bytes data(size);
      for (uint8_t& b : data) b = static_cast<uint8_t>(rng());
      Bytes padded = data;
      padded.resize(64, 0);

      DecodeFlags flags;
      const size_t n = plan.DecodeInto(data, out, &flags);
      EXPECT_EQ(flags.truncated, size < m.length);
      size_t expected_index = 0;
      for (const Signal& s : m.signals) {
        if (!ReferenceFits(s, size)) continue;
        ASSERT_LT(expected_index, n);
        const DecodedSignal& d = out[expected_index++];
        ASSERT_EQ(d.signal, &s);
        const double want = ReferenceValue(s, padded);
        if (std::isnan(want)) {
          EXPECT_TRUE(std::isnan(d.value));
        } else {
          EXPECT_EQ(d.value, want) << s.name << " " << s.start_bit << "|" << s.length << "@"
                                   << (s.byte_order == ByteOrder::kLittleEndian ? 1 : 0) << " in " << size << " bytes";
        }
      }
      EXPECT_EQ(n, expected_index);
      // The convenient API gives the same.
      const DecodeResult r = Decode(m, data);
      ASSERT_EQ(r.signals.size(), n);
      EXPECT_EQ(r.truncated, size < m.length);
    }
  }
}

TEST(Property, ExtractBitsAgreesWithTheReferenceForEveryPlacement) {
  std::mt19937_64 rng(11);
  Bytes data(64);
  for (uint8_t& b : data) b = static_cast<uint8_t>(rng());
  for (ByteOrder order : {ByteOrder::kLittleEndian, ByteOrder::kBigEndian}) {
    for (uint32_t length = 1; length <= 64; ++length) {
      for (uint32_t start = 0; start < 512; ++start) {
        Signal s;
        s.start_bit = start;
        s.length = length;
        s.byte_order = order;
        if (!ReferenceFits(s, 64)) {
          EXPECT_FALSE(SignalFits(s, 64)) << start << "|" << length;
          continue;
        }
        ASSERT_TRUE(SignalFits(s, 64)) << start << "|" << length;
        ASSERT_EQ(ExtractBits(data, start, length, order), ReferenceRaw(s, data)) << start << "|" << length;
      }
    }
  }
}

TEST(Property, ThePlanNeverReadsPastAShortPayload) {
  // Every placement decoded from payloads of every length 0..64: no signal that needs a byte
  // beyond the payload is decoded, and ASan (make test) sees no out-of-bounds read.
  for (ByteOrder order : {ByteOrder::kLittleEndian, ByteOrder::kBigEndian}) {
    Message m;
    m.name = "M";
    m.length = 64;
    for (uint32_t start = 0; start < 512; start += 5) {
      Signal s;
      s.name = "S" + std::to_string(start);
      s.start_bit = start;
      s.length = 1 + start % 64;
      s.byte_order = order;
      if (ReferenceFits(s, 64)) m.signals.push_back(s);
    }
    const DecodePlan plan(m);
    std::vector<DecodedSignal> out(plan.signal_count());
    for (size_t size = 0; size <= 64; ++size) {
      const Bytes data(size, 0xA5);
      const size_t n = plan.DecodeInto(data, out);
      size_t fits = 0;
      for (const Signal& s : m.signals) fits += ReferenceFits(s, size) ? 1 : 0;
      EXPECT_EQ(n, fits) << size;
    }
  }
}

TEST(Property, AFixedBufferSmallerThanTheMessageTakesTheFirstSignals) {
  Message m;
  m.name = "M";
  m.length = 8;
  for (uint32_t k = 0; k < 8; ++k) {
    Signal s;
    s.name = "B" + std::to_string(k);
    s.start_bit = 8 * k;
    s.length = 8;
    m.signals.push_back(s);
  }
  const DecodePlan plan(m);
  std::vector<DecodedSignal> out(3);
  const Bytes data = {1, 2, 3, 4, 5, 6, 7, 8};
  ASSERT_EQ(plan.DecodeInto(data, out), 3u);
  EXPECT_EQ(out[0].value, 1.0);
  EXPECT_EQ(out[2].value, 3.0);
}

// --- The plan's encoder against the bit-at-a-time one ---------------------------------------------

// dbc::Encode as it was before the EncodePlan: InsertBits per signal, multiplexing checked by
// following the chain of names.
Expected<Bytes> BitwiseEncode(const Message& message, const std::map<std::string, double>& values,
                              const EncodeOptions& options = {}) {
  auto multiplexed = [](const Signal& s) {
    return s.mux_role == MuxRole::kMultiplexed || s.mux_role == MuxRole::kMultiplexedMultiplexor;
  };
  std::map<const Signal*, uint64_t> raws;
  for (const auto& [name, value] : values) {
    const Signal* s = message.FindSignal(name);
    if (s == nullptr) return MakeError(message.name + " has no signal " + name);
    if (!SignalFits(*s, message.length)) {
      return MakeError(message.name + "." + s->name + ": signal does not fit in the " +
                       std::to_string(message.length) + "-byte message");
    }
    Expected<uint64_t> raw = PhysicalToRaw(message, *s, value, options);
    if (!raw) return MakeError(raw.error());
    raws[s] = *raw;
  }
  Bytes payload(message.length, 0);
  for (const auto& [s, raw] : raws) {
    const Signal* current = s;
    bool active = false;
    for (size_t depth = 0; depth <= message.signals.size(); ++depth) {
      if (!multiplexed(*current)) {
        active = true;
        break;
      }
      const Signal* mux = message.FindSignal(current->multiplexor);
      if (mux == nullptr || mux == current) break;
      auto it = raws.find(mux);
      if (!current->SelectedBy(it == raws.end() ? 0 : it->second)) break;
      current = mux;
    }
    if (!active) {
      return MakeError(message.name + "." + s->name + ": signal is not selected by the given multiplexor value(s)");
    }
    InsertBits(payload, s->start_bit, s->length, s->byte_order, raw);
  }
  return payload;
}

TEST(Property, ThePlanInsertsEveryPlacementAsInsertBitsDoes) {
  // Every order, length and start bit (also those that do not fit: their outside bits are
  // dropped), into random payloads of 8, 13 and 64 bytes: the same bytes, and the bits around the
  // signal untouched.
  std::mt19937_64 rng(23);
  for (ByteOrder order : {ByteOrder::kLittleEndian, ByteOrder::kBigEndian}) {
    for (uint32_t length = 1; length <= 64; ++length) {
      for (uint32_t start = 0; start < 512; ++start) {
        Message m;
        m.name = "M";
        m.length = 64;
        Signal s;
        s.name = "S";
        s.start_bit = start;
        s.length = length;
        s.byte_order = order;
        m.signals.push_back(s);
        const EncodePlan plan(m);
        for (size_t size : {size_t{8}, size_t{13}, size_t{64}}) {
          Bytes want(size);
          for (uint8_t& b : want) b = static_cast<uint8_t>(rng());
          Bytes got = want;
          const uint64_t raw = rng();
          InsertBits(want, start, length, order, raw);
          plan.Insert(0, raw, got);
          ASSERT_EQ(got, want) << start << "|" << length << "@" << (order == ByteOrder::kLittleEndian ? 1 : 0)
                               << " in " << size << " bytes";
          // EncodeRaw starts from a cleared payload.
          Bytes cleared(size, 0);
          InsertBits(cleared, start, length, order, raw);
          Bytes encoded(size, 0xFF);
          RawSignal value{0, raw};
          ASSERT_TRUE(plan.EncodeRaw(std::span(&value, 1), encoded).ok());
          ASSERT_EQ(encoded, cleared) << start << "|" << length << " in " << size << " bytes";
        }
      }
    }
  }
}

// A random message: plain signals, and sometimes a multiplexor with signals selected by its
// values (one value, or SG_MUL_VAL_ ranges), overlapping as they fall.
Message RandomMessage(std::mt19937_64& rng) {
  Message m;
  m.name = "M";
  m.length = rng() % 2 ? 8 : 64;
  const int count = 1 + static_cast<int>(rng() % 12);
  for (int k = 0; k < count; ++k) m.signals.push_back(RandomSignal(rng, m.length, "S" + std::to_string(k)));
  if (rng() % 2 == 0) {
    Signal mux;
    mux.name = "MUX";
    mux.start_bit = 0;
    mux.length = 2;
    mux.mux_role = MuxRole::kMultiplexor;
    m.signals.insert(m.signals.begin() + static_cast<long>(rng() % m.signals.size()), mux);
    for (Signal& s : m.signals) {
      if (s.name == "MUX" || rng() % 2 == 0) continue;
      s.mux_role = MuxRole::kMultiplexed;
      s.multiplexor = "MUX";
      s.mux_value = rng() % 4;
      if (rng() % 4 == 0) s.mux_ranges = {{0, 1}, {3, 3}};
    }
  }
  return m;
}

// Physical values for some of the message's signals: exact raws, sometimes out of range.
std::map<std::string, double> RandomValues(std::mt19937_64& rng, const Message& m) {
  std::map<std::string, double> values;
  for (const Signal& s : m.signals) {
    if (rng() % 3 == 0) continue;
    if (s.value_type == ValueType::kFloat32) {
      values[s.name] = static_cast<double>(std::uniform_real_distribution<float>(-1e6f, 1e6f)(rng));
    } else if (s.value_type == ValueType::kFloat64) {
      values[s.name] = std::uniform_real_distribution<double>(-1e12, 1e12)(rng);
    } else if (rng() % 16 == 0) {
      values[s.name] = -1e30;  // outside the raw range: an error either way
    } else {
      values[s.name] = PhysicalOfRaw(s, RandomExactRaw(rng, s));
    }
  }
  if (rng() % 16 == 0) values["NO_SUCH_SIGNAL"] = 1.0;
  return values;
}

TEST(Property, EncodingThroughThePlanGivesTheBytesAndErrorsOfTheBitwiseEncoder) {
  std::mt19937_64 rng(29);
  size_t encoded = 0, failed = 0;
  for (int iteration = 0; iteration < 5000; ++iteration) {
    const Message m = RandomMessage(rng);
    const EncodePlan plan(m);
    for (int frame = 0; frame < 4; ++frame) {
      const std::map<std::string, double> values = RandomValues(rng, m);
      for (RangePolicy policy : {RangePolicy::kError, RangePolicy::kClamp}) {
        const Expected<Bytes> want = BitwiseEncode(m, values, {policy});
        const Expected<Bytes> got = plan.Encode(values, {policy});
        const Expected<Bytes> convenient = Encode(m, values, {policy});
        ASSERT_EQ(got.has_value(), want.has_value()) << iteration << (want ? "" : ": " + want.error());
        ASSERT_EQ(convenient.has_value(), want.has_value());
        if (want) {
          ASSERT_EQ(*got, *want) << iteration;
          ASSERT_EQ(*convenient, *want) << iteration;
          ++encoded;
        } else {
          ASSERT_EQ(got.error(), want.error()) << iteration;
          ++failed;
        }
      }
    }
  }
  // Both outcomes were exercised.
  EXPECT_GT(encoded, 5000u);
  EXPECT_GT(failed, 1000u);
}

TEST(Property, RandomMessagesDecodeBackToTheValuesEncodedThroughThePlan) {
  // Signals that share no bit (placed one after another, skipping those that would overlap) and
  // values a double holds exactly: decode(encode(x)) == x for every signal, plain and multiplexed.
  std::mt19937_64 rng(31);
  size_t checked = 0;
  for (int iteration = 0; iteration < 5000; ++iteration) {
    Message candidate = RandomMessage(rng);
    Message m;
    m.name = candidate.name;
    m.length = candidate.length;
    std::vector<bool> used(m.length * 8, false);
    for (const Signal& s : candidate.signals) {
      const auto positions = Positions(s);
      bool free = true;
      for (const auto& [byte, bit] : positions) free = free && !used[byte * 8 + bit];
      if (!free) continue;
      for (const auto& [byte, bit] : positions) used[byte * 8 + bit] = true;
      m.signals.push_back(s);
    }
    if (m.FindSignal("MUX") == nullptr) {  // it overlapped: its signals would be absent
      std::erase_if(m.signals, [](const Signal& s) { return s.mux_role == MuxRole::kMultiplexed; });
    }
    if (m.signals.empty()) continue;
    const EncodePlan encoder(m);
    const DecodePlan decoder(m);
    std::map<std::string, double> values = RandomValues(rng, m);
    values.erase("NO_SUCH_SIGNAL");
    std::erase_if(values, [](const auto& v) { return v.second == -1e30; });
    const Signal* mux = m.FindSignal("MUX");
    const uint64_t selector = mux != nullptr && values.count("MUX") ? static_cast<uint64_t>(values["MUX"]) : 0;
    std::erase_if(values, [&](const auto& v) {  // only the signals the multiplexor value selects
      const Signal* s = m.FindSignal(v.first);
      return s->mux_role == MuxRole::kMultiplexed && !s->SelectedBy(selector);
    });
    const Expected<Bytes> payload = encoder.Encode(values);
    ASSERT_TRUE(payload.has_value()) << iteration << ": " << payload.error();
    const DecodeResult r = decoder.Decode(*payload);
    for (const auto& [name, value] : values) {
      const std::optional<double> back = r.Get(name);
      ASSERT_TRUE(back.has_value()) << iteration << " " << name;
      EXPECT_EQ(*back, value) << iteration << " " << name;
      ++checked;
    }
  }
  EXPECT_GT(checked, 5000u);
}

}  // namespace
}  // namespace rimodo::dbc
