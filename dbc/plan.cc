#include "dbc/plan.h"

#include <algorithm>
#include <array>
#include <bit>
#include <cstring>
#include <string>

namespace rimodo::dbc {
namespace {

constexpr uint32_t kMaxPayload = 64;
constexpr size_t kPadded = kMaxPayload + 16;  // room for the 9th byte of a load at byte 63

bool IsMultiplexedRole(MuxRole r) { return r == MuxRole::kMultiplexed || r == MuxRole::kMultiplexedMultiplexor; }
bool IsMultiplexorRole(MuxRole r) { return r == MuxRole::kMultiplexor || r == MuxRole::kMultiplexedMultiplexor; }

// Byte-order loads and stores of an 8-byte window (memcpy + bswap: one instruction each).
uint64_t LoadLittle(const uint8_t* p) {
  uint64_t v = 0;
  std::memcpy(&v, p, sizeof(v));
  if constexpr (std::endian::native == std::endian::big) v = __builtin_bswap64(v);
  return v;
}

uint64_t LoadBig(const uint8_t* p) {
  uint64_t v = 0;
  std::memcpy(&v, p, sizeof(v));
  if constexpr (std::endian::native == std::endian::little) v = __builtin_bswap64(v);
  return v;
}

void StoreLittle(uint64_t v, uint8_t* p) {
  if constexpr (std::endian::native == std::endian::big) v = __builtin_bswap64(v);
  std::memcpy(p, &v, sizeof(v));
}

void StoreBig(uint64_t v, uint8_t* p) {
  if constexpr (std::endian::native == std::endian::little) v = __builtin_bswap64(v);
  std::memcpy(p, &v, sizeof(v));
}

// The multiplexor chain of every signal as indexes (-1 = plain), and which chains never end in a
// plain signal (broken or cyclic: such a signal is never present). Shared by both plans.
template <typename Plan>
void ResolveMultiplexors(const Message& message, std::vector<Plan>& plans) {
  const std::vector<Signal>& sigs = message.signals;
  for (size_t i = 0; i < sigs.size(); ++i) {
    const Signal& s = sigs[i];
    if (!IsMultiplexedRole(s.mux_role)) continue;
    const Signal* mux = message.FindSignal(s.multiplexor);
    if (mux == nullptr || mux == &s || s.multiplexor.empty()) {
      plans[i].never_active = true;
    } else {
      plans[i].multiplexor = static_cast<int32_t>(mux - sigs.data());
    }
  }
  for (size_t i = 0; i < plans.size(); ++i) {
    size_t current = i;
    size_t steps = 0;
    while (!plans[current].never_active && plans[current].multiplexor >= 0 && steps <= plans.size()) {
      current = static_cast<size_t>(plans[current].multiplexor);
      ++steps;
    }
    if (plans[current].never_active || steps > plans.size()) plans[i].never_active = true;
  }
}

std::string Name(const Message& m, const Signal& s) { return m.name + "." + s.name; }

}  // namespace

BitField BitField::Of(const Signal& s) {
  BitField p;
  const uint32_t length = std::clamp<uint32_t>(s.length, 1, 64);
  p.length = static_cast<uint8_t>(length);
  p.mask = length >= 64 ? ~uint64_t{0} : (uint64_t{1} << length) - 1;
  uint64_t last_bit = 0;  // in the byte order's own contiguous numbering
  uint64_t first_bit = 0;
  if (s.byte_order == ByteOrder::kLittleEndian) {
    first_bit = s.start_bit;
    last_bit = uint64_t{s.start_bit} + length - 1;
    p.shift = static_cast<uint8_t>(s.start_bit % 8);
  } else {
    p.big_endian = true;
    first_bit = uint64_t{s.start_bit / 8} * 8 + (7 - s.start_bit % 8);  // the MSB, counted from byte 0's MSB
    last_bit = first_bit + length - 1;
    p.total = static_cast<uint8_t>(first_bit % 8 + length);
  }
  const bool fits = s.length >= 1 && s.length <= 64 && last_bit < uint64_t{kMaxPayload} * 8;
  p.bytes_needed = fits ? static_cast<uint8_t>(last_bit / 8 + 1) : kMaxPayload + 1;
  p.first_byte = fits ? static_cast<uint8_t>(first_bit / 8) : 0;
  return p;
}

uint64_t BitField::Extract(const uint8_t* padded) const {
  const uint8_t* at = padded + first_byte;
  if (!big_endian) {
    uint64_t w = LoadLittle(at) >> shift;
    if (shift + length > 64) w |= uint64_t{at[8]} << (64 - shift);
    return w & mask;
  }
  const uint64_t w = LoadBig(at);
  if (total <= 64) return (w >> (64 - total)) & mask;
  return ((w << (total - 64)) | (uint64_t{at[8]} >> (72 - total))) & mask;
}

void BitField::Insert(uint64_t raw, uint8_t* padded) const {
  raw &= mask;
  uint8_t* at = padded + first_byte;
  if (!big_endian) {
    StoreLittle((LoadLittle(at) & ~(mask << shift)) | (raw << shift), at);
    if (shift + length > 64) {  // the top `shift + length - 64` bits go to the 9th byte
      const auto spill = static_cast<uint8_t>(mask >> (64 - shift));
      at[8] = static_cast<uint8_t>((at[8] & ~spill) | (raw >> (64 - shift)));
    }
    return;
  }
  if (total <= 64) {
    const uint32_t pos = 64u - total;
    StoreBig((LoadBig(at) & ~(mask << pos)) | (raw << pos), at);
    return;
  }
  // 9 bytes: the high `length - (total - 64)` bits end the window, the low `total - 64` bits
  // start the 9th byte (its most significant bits).
  const uint32_t low = total - 64u;
  StoreBig((LoadBig(at) & ~(mask >> low)) | (raw >> low), at);
  const auto low_mask = static_cast<uint8_t>(((1u << low) - 1) << (8 - low));
  at[8] = static_cast<uint8_t>((at[8] & ~low_mask) | ((raw << (8 - low)) & low_mask));
}

DecodePlan::DecodePlan(const Message& message) : message_(&message) {
  const std::vector<Signal>& sigs = message.signals;
  signals_.resize(sigs.size());
  for (size_t i = 0; i < sigs.size(); ++i) {
    const Signal& s = sigs[i];
    SignalPlan& p = signals_[i];
    static_cast<BitField&>(p) = BitField::Of(s);
    p.signal = &s;
    p.factor = s.factor;
    p.offset = s.offset;
    if (s.value_type == ValueType::kFloat32 && s.length == 32) {
      p.kind = Kind::kFloat32;
    } else if (s.value_type == ValueType::kFloat64 && s.length == 64) {
      p.kind = Kind::kFloat64;
    } else {
      p.kind = s.is_signed ? Kind::kSigned : Kind::kUnsigned;
    }
  }
  ResolveMultiplexors(message, signals_);
  for (size_t i = 0; i < signals_.size(); ++i) {
    if (signals_[i].multiplexor >= 0 && IsMultiplexorRole(sigs[static_cast<size_t>(signals_[i].multiplexor)].mux_role)) {
      signals_[static_cast<size_t>(signals_[i].multiplexor)].has_children = true;
    }
  }
}

bool DecodePlan::Active(size_t index, const uint8_t* padded, uint32_t available) const {
  const SignalPlan* current = &signals_[index];
  if (current->never_active) return false;
  while (current->multiplexor >= 0) {
    const SignalPlan& mux = signals_[static_cast<size_t>(current->multiplexor)];
    if (mux.bytes_needed > available || !current->signal->SelectedBy(Extract(mux, padded))) return false;
    current = &mux;
  }
  return true;
}

bool DecodePlan::KnownMultiplexorValue(size_t index, uint64_t raw) const {
  for (const SignalPlan& child : signals_) {
    if (child.multiplexor == static_cast<int32_t>(index) && child.signal->SelectedBy(raw)) return true;
  }
  return false;
}

size_t DecodePlan::DecodeInto(std::span<const uint8_t> data, std::span<DecodedSignal> out, DecodeFlags* flags) const {
  uint8_t padded[kPadded];
  const auto available = static_cast<uint32_t>(std::min<size_t>(data.size(), kMaxPayload));
  if (available > 0) std::memcpy(padded, data.data(), available);
  std::memset(padded + available, 0, kPadded - available);
  if (flags != nullptr) *flags = DecodeFlags{.truncated = data.size() < message_->length};

  size_t n = 0;
  for (size_t i = 0; i < signals_.size() && n < out.size(); ++i) {
    const SignalPlan& p = signals_[i];
    if (p.bytes_needed > available) continue;
    if ((p.multiplexor >= 0 || p.never_active) && !Active(i, padded, available)) continue;
    const uint64_t bits = Extract(p, padded);
    DecodedSignal& d = out[n++];
    d.signal = p.signal;
    d.raw = static_cast<int64_t>(bits);
    switch (p.kind) {
      case Kind::kUnsigned:
        d.value = static_cast<double>(bits) * p.factor + p.offset;
        break;
      case Kind::kSigned: {
        const uint32_t shift = 64u - p.length;
        d.raw = static_cast<int64_t>(bits << shift) >> shift;  // sign extension
        d.value = static_cast<double>(d.raw) * p.factor + p.offset;
        break;
      }
      case Kind::kFloat32: {
        const auto b = static_cast<uint32_t>(bits);
        float f = 0.0f;
        std::memcpy(&f, &b, sizeof(f));
        d.value = static_cast<double>(f) * p.factor + p.offset;
        break;
      }
      case Kind::kFloat64: {
        double f = 0.0;
        std::memcpy(&f, &bits, sizeof(f));
        d.value = f * p.factor + p.offset;
        break;
      }
    }
    if (p.has_children && flags != nullptr && !flags->unknown_multiplexor && !KnownMultiplexorValue(i, bits)) {
      flags->unknown_multiplexor = true;
      flags->first_unknown_multiplexor = static_cast<int32_t>(i);
      flags->unknown_multiplexor_raw = bits;
    }
  }
  return n;
}

DecodeResult DecodePlan::Decode(std::span<const uint8_t> data) const {
  DecodeResult result;
  result.signals.resize(signals_.size());
  DecodeFlags flags;
  result.signals.resize(DecodeInto(data, result.signals, &flags));
  result.truncated = flags.truncated;
  if (flags.unknown_multiplexor) {  // rare: find every multiplexor with an unknown value
    for (const DecodedSignal& d : result.signals) {
      const auto index = static_cast<size_t>(d.signal - message_->signals.data());
      if (signals_[index].has_children && !KnownMultiplexorValue(index, static_cast<uint64_t>(d.raw) & signals_[index].mask)) {
        result.problems.push_back("unknown multiplexor value " +
                                  std::to_string(static_cast<uint64_t>(d.raw) & signals_[index].mask) + " for " +
                                  d.signal->name);
      }
    }
  }
  return result;
}

EncodePlan::EncodePlan(const Message& message) : message_(&message) {
  const std::vector<Signal>& sigs = message.signals;
  signals_.resize(sigs.size());
  by_name_.reserve(sigs.size());
  for (size_t i = 0; i < sigs.size(); ++i) {
    static_cast<BitField&>(signals_[i]) = BitField::Of(sigs[i]);
    signals_[i].fits = SignalFits(sigs[i], message.length);
    by_name_.emplace_back(sigs[i].name, i);
  }
  ResolveMultiplexors(message, signals_);
  // Sorted by name, then index: the first of a duplicated name is found, as Message::FindSignal.
  std::sort(by_name_.begin(), by_name_.end());
}

std::optional<size_t> EncodePlan::Find(std::string_view signal_name) const {
  auto it = std::lower_bound(by_name_.begin(), by_name_.end(), signal_name,
                             [](const auto& entry, std::string_view name) { return entry.first < name; });
  if (it == by_name_.end() || it->first != signal_name) return std::nullopt;
  return it->second;
}

Expected<uint64_t> EncodePlan::ToRaw(size_t index, double value, const EncodeOptions& options) const {
  const Signal& s = message_->signals[index];
  if (!signals_[index].fits) {
    return MakeError(Name(*message_, s) + ": signal does not fit in the " + std::to_string(message_->length) +
                     "-byte message");
  }
  return PhysicalToRaw(*message_, s, value, options);
}

void EncodePlan::Insert(size_t index, uint64_t raw, std::span<uint8_t> payload) const {
  const SignalPlan& p = signals_[index];
  if (p.bytes_needed > kMaxPayload) {  // beyond 64 bytes: only the bits that land in the payload
    const Signal& s = message_->signals[index];
    InsertBits(payload, s.start_bit, s.length, s.byte_order, raw);
    return;
  }
  uint8_t padded[kPadded] = {};
  const size_t size = std::min<size_t>(payload.size(), kMaxPayload);
  if (size > 0) std::memcpy(padded, payload.data(), size);
  p.Insert(raw, padded);
  if (size > 0) std::memcpy(payload.data(), padded, size);
}

Status EncodePlan::EncodeRaw(std::span<RawSignal> values, std::span<uint8_t> payload) const {
  auto by_index = [](const RawSignal& a, const RawSignal& b) { return a.index < b.index; };
  if (!std::is_sorted(values.begin(), values.end(), by_index)) std::sort(values.begin(), values.end(), by_index);
  // The raw value of a multiplexor: given, else 0 (values is sorted by index).
  auto raw_of = [&](size_t index) -> uint64_t {
    auto it = std::lower_bound(values.begin(), values.end(), index,
                               [](const RawSignal& v, size_t i) { return v.index < i; });
    return it != values.end() && it->index == index ? it->raw : 0;
  };
  for (const RawSignal& v : values) {
    const SignalPlan* current = &signals_[v.index];
    if (current->multiplexor < 0 && !current->never_active) continue;  // plain: always present
    bool active = !current->never_active;
    while (active && current->multiplexor >= 0) {
      const auto mux = static_cast<size_t>(current->multiplexor);
      active = message_->signals[static_cast<size_t>(current - signals_.data())].SelectedBy(raw_of(mux));
      current = &signals_[mux];
    }
    if (!active) {
      return MakeError(Name(*message_, message_->signals[v.index]) +
                       ": signal is not selected by the given multiplexor value(s)");
    }
  }
  // Only the bytes the payload keeps, and the 9 a window past its end may touch, are cleared:
  // what a signal writes beyond the payload is dropped with them.
  const size_t size = std::min<size_t>(payload.size(), kMaxPayload);
  uint8_t padded[kPadded];
  std::memset(padded, 0, std::min(size + 9 + 8, kPadded));
  for (const RawSignal& v : values) {
    const SignalPlan& p = signals_[v.index];
    if (p.bytes_needed <= std::min<size_t>(size + 8, kMaxPayload)) p.Insert(v.raw, padded);
  }
  if (size > 0) std::memcpy(payload.data(), padded, size);
  if (payload.size() > size) std::memset(payload.data() + size, 0, payload.size() - size);
  for (const RawSignal& v : values) {  // rare: a signal reaching beyond 64 bytes, bit by bit
    if (signals_[v.index].bytes_needed > kMaxPayload) Insert(v.index, v.raw, payload);
  }
  return Status::Ok();
}

Status EncodePlan::EncodeInto(std::span<const SignalValue> values, std::span<uint8_t> payload,
                              const EncodeOptions& options) const {
  const Message& m = *message_;
  if (payload.size() < m.length) {
    return MakeError(m.name + ": a " + std::to_string(payload.size()) + "-byte buffer for a " + std::to_string(m.length) +
                     "-byte message");
  }
  // A frame has at most 64 bytes, so at most 512 signals.
  constexpr size_t kMaxSignals = 512;
  if (values.size() > kMaxSignals) return MakeError(m.name + ": more than 512 signals to encode");
  std::array<RawSignal, kMaxSignals> raws;
  for (size_t i = 0; i < values.size(); ++i) {
    const Signal* s = values[i].signal;
    if (s < m.signals.data() || s >= m.signals.data() + m.signals.size()) {
      return MakeError(m.name + " has no signal " + (s != nullptr ? s->name : std::string("(null)")));
    }
    const auto index = static_cast<size_t>(s - m.signals.data());
    Expected<uint64_t> raw = ToRaw(index, values[i].value, options);
    if (!raw) return MakeError(raw.error());
    raws[i] = RawSignal{index, *raw};
  }
  return EncodeRaw(std::span<RawSignal>(raws.data(), values.size()), payload.first(m.length));
}

Expected<std::vector<uint8_t>> EncodePlan::Encode(const std::map<std::string, double>& values,
                                                  const EncodeOptions& options) const {
  // Up to 64 values on the stack: encoding a frame allocates only its payload.
  std::array<RawSignal, 64> fixed;
  std::vector<RawSignal> more;
  std::span<RawSignal> raws(fixed.data(), std::min(values.size(), fixed.size()));
  if (values.size() > fixed.size()) {
    more.resize(values.size());
    raws = more;
  }
  size_t n = 0;
  for (const auto& [name, value] : values) {
    const std::optional<size_t> index = Find(name);
    if (!index) return MakeError(message_->name + " has no signal " + name);
    Expected<uint64_t> raw = ToRaw(*index, value, options);
    if (!raw) return MakeError(raw.error());
    raws[n++] = RawSignal{*index, *raw};
  }
  std::vector<uint8_t> payload(message_->length, 0);
  if (Status st = EncodeRaw(raws.first(n), payload); !st.ok()) return MakeError(st.message());
  return payload;
}

DatabaseDecoder::DatabaseDecoder(const Database& database) : DatabaseDecoder(std::span<const Database* const>(
                                                                 std::array<const Database*, 1>{&database})) {}

DatabaseDecoder::DatabaseDecoder(std::span<const Database* const> databases) : standard_(kStandardIds, nullptr) {
  size_t count = 0;
  for (const Database* db : databases) count += db->messages().size();
  plans_.reserve(count);  // never reallocated: standard_ and other_ point into it
  for (const Database* db : databases) {
    for (const Message& m : db->messages()) {
      // A duplicate id: the first message wins, as Database::FindMessage and the first database.
      if (Find(m.id, m.is_extended) != nullptr) continue;
      const DecodePlan* plan = &plans_.emplace_back(m);
      max_signals_ = std::max(max_signals_, m.signals.size());
      if (!m.is_extended && m.id < kStandardIds) {
        standard_[m.id] = plan;
      } else {
        const uint64_t key = Key(m.id, m.is_extended);
        other_.insert(std::lower_bound(other_.begin(), other_.end(), std::pair(key, plan),
                                       [](const auto& a, const auto& b) { return a.first < b.first; }),
                      {key, plan});
      }
    }
  }
}

const DecodePlan* DatabaseDecoder::FindOther(uint64_t key) const {
  auto it = std::lower_bound(other_.begin(), other_.end(), key, [](const auto& e, uint64_t k) { return e.first < k; });
  return it != other_.end() && it->first == key ? it->second : nullptr;
}

}  // namespace rimodo::dbc
