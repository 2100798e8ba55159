// Frames <-> DBC messages for one bus: encodes physical values into frames with E2E COUNTER and
// CRC, decodes received frames and checks their CRC and COUNTER sequence.
#pragma once

#include <cstdint>
#include <map>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <unordered_map>

#include "can/frame.h"
#include "common/expected.h"
#include "dbc/codec.h"
#include "dbc/database.h"
#include "dbc/e2e.h"
#include "dbc/plan.h"

namespace rimodo::can {

enum class E2eResult {
  kUnprotected,  // the message has no E2E layout
  kOk,
  kBadCrc,
  kCounterJump,  // frames were lost (counter_gap > 1) or repeated (counter_gap == 0)
  kTooShort,
};

struct DecodedFrame {
  const dbc::Message* message = nullptr;
  dbc::DecodeResult result;
  E2eResult e2e = E2eResult::kUnprotected;
  int counter_gap = 1;  // COUNTER difference to the previous frame of this message, modulo 16
};

class MessageCodec {
 public:
  explicit MessageCodec(const dbc::Database& database);

  // Encodes physical values; protected messages get the next COUNTER and their CRC.
  Expected<Frame> Encode(std::string_view message_name, const std::map<std::string, double>& values,
                         const dbc::EncodeOptions& options = {});

  // The same, for a message of this database and its signals' values (dbc::EncodeInto): allocates
  // nothing unless it fails. The daemon's outputs go this way (messages::Catalog::Encode).
  Expected<Frame> Encode(const dbc::Message& message, std::span<const dbc::SignalValue> values,
                         const dbc::EncodeOptions& options = {});

  // Decodes a received frame. An error if the id is not in the database or the frame kind does not
  // match the message (the error names the frame).
  Expected<DecodedFrame> Decode(const Frame& frame);
  // The same into `out`, whose signal vector keeps its capacity from one frame to the next: once
  // it has held the largest message, a frame is decoded without allocating (but for the text of a
  // decode problem, an unknown multiplexor value). The pipeline's frame path goes this way.
  Status DecodeInto(const Frame& frame, DecodedFrame* out);

  const dbc::Database& database() const { return database_; }

 private:
  struct Tx {
    std::optional<dbc::EncodePlan> plan;  // compiled once per message, as Rx's
    std::optional<dbc::E2eLayout> e2e;
    uint8_t counter = 0;
  };
  struct Rx {
    std::optional<dbc::DecodePlan> plan;  // compiled once per message
    std::optional<dbc::E2eLayout> e2e;
    int last_counter = -1;
  };
  const dbc::Database& database_;
  std::unordered_map<const dbc::Message*, Tx> tx_;
  std::unordered_map<const dbc::Message*, Rx> rx_;
};

}  // namespace rimodo::can
