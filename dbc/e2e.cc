#include "dbc/e2e.h"

#include <array>

#include "dbc/codec.h"

namespace rimodo::dbc {
namespace {

bool IsPlainUnsignedInteger(const Signal& s) {
  return s.mux_role == MuxRole::kPlain && !s.is_signed && s.value_type == ValueType::kInteger;
}

}  // namespace

namespace {

// CRC-8 SAE J1850 (polynomial 0x1D), one table lookup per byte instead of eight shifts: every
// frame in and out is checked, at up to a million frames a second in a replay.
constexpr std::array<uint8_t, 256> MakeCrc8Table() {
  std::array<uint8_t, 256> t{};
  for (int i = 0; i < 256; ++i) {
    uint8_t crc = static_cast<uint8_t>(i);
    for (int bit = 0; bit < 8; ++bit) {
      crc = (crc & 0x80) ? static_cast<uint8_t>((crc << 1) ^ 0x1D) : static_cast<uint8_t>(crc << 1);
    }
    t[static_cast<size_t>(i)] = crc;
  }
  return t;
}
constexpr std::array<uint8_t, 256> kCrc8Table = MakeCrc8Table();

}  // namespace

uint8_t Crc8J1850Update(uint8_t crc, std::span<const uint8_t> bytes) {
  for (const uint8_t byte : bytes) crc = kCrc8Table[crc ^ byte];
  return crc;
}

uint8_t E2eCrc(uint16_t data_id, std::span<const uint8_t> payload, uint32_t crc_byte_index) {
  const uint8_t id_bytes[2] = {static_cast<uint8_t>(data_id & 0xFF), static_cast<uint8_t>(data_id >> 8)};
  uint8_t crc = Crc8J1850Update(0xFF, id_bytes);
  if (crc_byte_index < payload.size()) {
    crc = Crc8J1850Update(crc, payload.first(crc_byte_index));
    crc = Crc8J1850Update(crc, payload.subspan(crc_byte_index + 1));
  } else {
    crc = Crc8J1850Update(crc, payload);
  }
  return crc ^ 0xFF;
}

std::optional<E2eLayout> FindE2eLayout(const Message& message) {
  const std::optional<int64_t> data_id = message.IntAttribute("E2EDataID");
  if (!data_id || *data_id < 0 || *data_id > 0xFFFF) return std::nullopt;
  const Signal* crc = message.FindSignal("CRC");
  const Signal* counter = message.FindSignal("COUNTER");
  if (crc == nullptr || counter == nullptr) return std::nullopt;
  if (!IsPlainUnsignedInteger(*crc) || crc->length != 8 || crc->start_bit % 8 != 0 ||
      crc->byte_order != ByteOrder::kLittleEndian || !SignalFits(*crc, message.length)) {
    return std::nullopt;
  }
  if (!IsPlainUnsignedInteger(*counter) || counter->length != 4 || !SignalFits(*counter, message.length)) {
    return std::nullopt;
  }
  E2eLayout layout;
  layout.data_id = static_cast<uint16_t>(*data_id);
  layout.crc = crc;
  layout.counter = counter;
  layout.length = message.length;
  return layout;
}

void E2eProtect(const E2eLayout& layout, std::span<uint8_t> payload, uint8_t counter) {
  if (layout.crc == nullptr || layout.counter == nullptr || payload.size() < layout.length) return;
  if (layout.length > 0) payload = payload.first(layout.length);
  InsertBits(payload, layout.counter->start_bit, layout.counter->length, layout.counter->byte_order,
             counter & 0xFu);
  const uint32_t crc_byte = layout.crc->start_bit / 8;
  if (crc_byte >= payload.size()) return;
  payload[crc_byte] = E2eCrc(layout.data_id, payload, crc_byte);  // last: covers the counter
}

E2eCheck E2eVerify(const E2eLayout& layout, std::span<const uint8_t> payload) {
  if (layout.crc == nullptr || payload.size() < layout.length) return E2eCheck::kTooShort;
  if (layout.length > 0) payload = payload.first(layout.length);
  const uint32_t crc_byte = layout.crc->start_bit / 8;
  if (crc_byte >= payload.size()) return E2eCheck::kTooShort;
  return payload[crc_byte] == E2eCrc(layout.data_id, payload, crc_byte) ? E2eCheck::kOk : E2eCheck::kBadCrc;
}

}  // namespace rimodo::dbc
